"""The wavelength march with inelastic scattering against closed forms and exact bookkeeping.

References: the Gaussian chlorophyll emission (lambda_0 = 685 nm, sigma = 10.6 nm, Mobley 1994
via HydroLight), the Walrafen four-Gaussian Raman band and the slab escape kernel E_2 of an
isotropic source, all integrated here with scipy.integrate.quad, independently of the solver's
band matrices.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.special import expn
from scipy.stats import norm

from solver import Scene, solve
from solver.balance import spectral_closure

CHL_PEAK, CHL_SIGMA = 685.0, 10.6
# Walrafen's Raman band (Light and Water Table 5.3): amplitude, centre and FWHM in cm^-1
RAMAN_LINES = ((0.41, 3250.0, 210.0), (0.39, 3425.0, 175.0), (0.10, 3530.0, 140.0),
               (0.10, 3625.0, 140.0))


def _slab(extents, *, absorption, absorbers, irradiance, fluorescence, nz=100,
          thickness=1.0, directions=302):
    """Non-scattering slab lit by a vertical beam; band i spans extents[i] = (lower, upper) nm."""
    lower, upper = np.asarray(extents, dtype=float).T
    return Scene.from_dict({
        "grid": {"size": [1.0, 1.0, thickness], "shape": [1, 1, nz]},
        "spectrum": {"wavelengths": (0.5 * (lower + upper)).tolist(),
                     "widths": (upper - lower).tolist()},
        "medium": {"model": "custom", "absorption": absorption, "scattering": 0.0,
                   "absorbers": absorbers},
        "fluorescence": fluorescence,
        "source": [{"type": "beam", "face": "z+", "direction": [0.0, 0.0, -1.0],
                    "irradiance": irradiance}],
        "boundary": {"x-": "periodic", "x+": "periodic", "y-": "periodic", "y+": "periodic"},
        "quadrature": {"type": "lebedev", "directions": directions},
        "solver": {"tolerance": 1e-11},
    })


def _touching(edges):
    """Extents of touching bands from their edges [nm]."""
    return list(zip(edges[:-1], edges[1:], strict=True))


def _chl_band_power(edges, excitation_centre):
    """Power re-emitted per band per W absorbed (yield 1) for power spread evenly over a band
    centred on ``excitation_centre``: <lambda'> int_band h(lambda) / lambda d lambda."""
    def h(lam):
        return norm.pdf(lam, CHL_PEAK, CHL_SIGMA)

    return np.array([excitation_centre * quad(lambda x: h(x) / x, lo, hi, epsabs=0,
                                              epsrel=1e-12)[0]
                     for lo, hi in zip(edges[:-1], edges[1:], strict=True)])


def test_chlorophyll_emission_per_band_and_photon_count_follow_the_gaussian():
    """Power handed to each band = Gamma A <lambda'> int h/lambda; photons = Gamma x absorbed."""
    # band 0 spans 420-460 nm, inside the 370-690 nm excitation window
    edges = np.array([420.0, 460.0, 540.0, 630.0, 675.0, 705.0, 740.0, 780.0])
    centre = 440.0
    gamma = 0.07
    a_ph = 0.3
    scene = _slab(_touching(edges), absorption=[0.5, 0.45, 0.4, 0.45, 0.5, 0.8, 2.5],
                  absorbers={"phytoplankton": [a_ph, 0, 0, 0, 0, 0, 0]},
                  irradiance=[1.0, 0, 0, 0, 0, 0, 0],
                  fluorescence={"chlorophyll": {"quantum_yield": gamma}}, nz=20, directions=50)
    result = solve(scene)
    info = result.info["inelastic"]["chlorophyll"]
    absorbed = info["excited_W"][0]
    # closed form of the absorbed power: a_ph / a of the beam's extinction over 1 m
    assert absorbed == pytest.approx(a_ph / 0.5 * (1.0 - np.exp(-0.5)), rel=1e-12)
    emitted = np.array(info["emitted_W"][0])
    expected = gamma * absorbed * _chl_band_power(edges, centre)
    np.testing.assert_allclose(emitted[1:], expected[1:], rtol=1e-9, atol=1e-30)
    # the part beyond the last edge is tallied as lost
    lost = gamma * absorbed * centre * quad(
        lambda x: norm.pdf(x, CHL_PEAK, CHL_SIGMA) / x, edges[-1], CHL_PEAK + 15 * CHL_SIGMA,
        epsabs=0, epsrel=1e-12)[0]
    assert info["lost_W"][0] == pytest.approx(lost, rel=1e-9)
    assert result.balance["inelastic_lost"][0] == pytest.approx(lost, rel=1e-9)
    # photons: each band's power divided by the photon energy, integrated over the band
    hc = 1.0  # units cancel in the ratio
    photons_per_watt = [quad(lambda x: norm.pdf(x, CHL_PEAK, CHL_SIGMA), lo, hi)[0]
                        / quad(lambda x: norm.pdf(x, CHL_PEAK, CHL_SIGMA) * hc / x, lo, hi)[0]
                        for lo, hi in zip(edges[1:-1], edges[2:], strict=True)]
    emitted_photons = np.sum(emitted[1:] * np.array(photons_per_watt))
    emitted_photons += norm.sf(edges[-1], CHL_PEAK, CHL_SIGMA) * gamma * absorbed * centre
    emitted_photons += norm.cdf(edges[1], CHL_PEAK, CHL_SIGMA) * gamma * absorbed * centre
    absorbed_photons = absorbed * centre / hc
    assert emitted_photons == pytest.approx(gamma * absorbed_photons, rel=1e-9)
    # handed-over power arrives in the longer bands as their inelastic input
    np.testing.assert_allclose(result.balance["inelastic_in"][1:], emitted[1:], rtol=1e-12)


def test_bands_with_gaps_receive_emission_over_their_own_extent_and_gaps_count_as_lost():
    """Bands that leave gaps: each band receives Gamma A <lambda'> int h/lambda over its own
    extent (centre -/+ width/2, the interval its optics is averaged over; 1e-9), emission into a
    gap or beyond the last band is lost (1e-9), and the spectrum-wide balance closes (1e-6)."""
    extents = [(430.0, 450.0), (655.0, 665.0), (680.0, 690.0), (715.0, 725.0)]
    centre, gamma, a_ph = 440.0, 0.08, 0.3
    scene = _slab(extents, absorption=[0.5, 0.45, 0.5, 0.8],
                  absorbers={"phytoplankton": [a_ph, 0.0, 0.0, 0.0]},
                  irradiance=[1.0, 0.0, 0.0, 0.0],
                  fluorescence={"chlorophyll": {"quantum_yield": gamma}, "raman": True},
                  nz=20, directions=26)
    result = solve(scene)
    info = result.info["inelastic"]["chlorophyll"]
    absorbed = info["excited_W"][0]

    def emitted(lo, hi):
        return gamma * absorbed * centre * quad(
            lambda x: norm.pdf(x, CHL_PEAK, CHL_SIGMA) / x, lo, hi, epsabs=0, epsrel=1e-12,
            limit=200)[0]

    for j, (lo, hi) in enumerate(extents[1:], start=1):
        assert info["emitted_W"][0][j] == pytest.approx(emitted(lo, hi), rel=1e-9)
    gaps = [(450.0, 655.0), (665.0, 680.0), (690.0, 715.0), (725.0, CHL_PEAK + 15 * CHL_SIGMA)]
    assert info["lost_W"][0] == pytest.approx(sum(emitted(lo, hi) for lo, hi in gaps), rel=1e-9)
    bal = result.balance
    assert bal["inelastic_lost"][0] > 0.5 * info["lost_W"][0]
    assert abs(spectral_closure(bal)) <= 1e-6 * bal["emitted"].sum()
    assert np.all(np.abs(bal["residual"]) <= 1e-6 * (bal["emitted"] + bal["inelastic_in"]))


def test_fluorescence_escaping_a_non_scattering_slab_has_a_closed_form():
    """Isotropic emission s(z) = k exp(-a0 (L - z)) in a slab: escape up and down through the
    E_2 kernel, (1/2) int s(z) E_2(a1 d) dz, within 0.5 %.  The error is angular (grazing
    directions of the E_2 kernel): 0.48 % upwards with 302 directions, 0.25 % with 590."""
    gamma, a0, a1, a_ph, thickness = 0.1, 1.2, 0.7, 0.4, 1.0
    scene = _slab([(310.0, 570.0), (570.0, 830.0)], absorption=[a0, a1],
                  absorbers={"phytoplankton": [a_ph, 0.0]}, irradiance=[1.0, 0.0],
                  fluorescence={"chlorophyll": {"quantum_yield": gamma}}, nz=100,
                  thickness=thickness, directions=590)
    result = solve(scene)
    handed = result.info["inelastic"]["chlorophyll"]["emitted_W"][0][1]
    absorbed = result.info["inelastic"]["chlorophyll"]["excited_W"][0]
    # power per volume emitted in band 1 at height z: handed/absorbed x a_ph E0 exp(-a0 (L - z))
    k = handed / absorbed * a_ph

    def s(z):
        return k * np.exp(-a0 * (thickness - z))

    up = quad(lambda z: 0.5 * s(z) * expn(2, a1 * (thickness - z)), 0.0, thickness,
              epsabs=0, epsrel=1e-10, limit=200)[0]
    down = quad(lambda z: 0.5 * s(z) * expn(2, a1 * z), 0.0, thickness, epsabs=0, epsrel=1e-10,
                limit=200)[0]
    assert result.balance["escaped_z+"][1] == pytest.approx(up, rel=5e-3)
    assert result.balance["escaped_z-"][1] == pytest.approx(down, rel=5e-3)
    assert abs(result.balance["residual"][1]) <= 1e-8 * result.balance["inelastic_in"][1]


def test_raman_scattered_photons_equal_b_r_path_and_power_follows_the_band_shape():
    """Raman: one photon per event; power re-emitted = raman_out x <lambda'/lambda> over the
    Walrafen band; a non-scattering slab gives raman_out = b_R/c (1 - exp(-c L)) E0."""
    edges = np.array([462.0, 514.0, 565.0, 615.0, 665.0])
    scene = _slab(_touching(edges), absorption=[0.05, 0.05, 0.1, 0.3],
                  absorbers={}, irradiance=[1.0, 0, 0, 0], fluorescence={"raman": True}, nz=20,
                  directions=26)
    result = solve(scene)
    b_r = 2.6e-4 * (488.0 / np.linspace(edges[0], edges[1], 20001)) ** 5.3
    b_r = np.trapezoid(b_r, dx=1.0) / 20000.0  # band average of the power law
    c = 0.05 + b_r
    raman = b_r / c * (1.0 - np.exp(-c * 1.0))
    assert result.balance["raman_out"][0] == pytest.approx(raman, rel=1e-6)

    def shape(kappa):
        return sum(amp / width * np.exp(-4 * np.log(2) * ((kappa - k0) / width) ** 2)
                   for amp, k0, width in RAMAN_LINES)

    total = quad(shape, 0.0, 8000.0, points=[3250, 3425, 3530, 3625], limit=200)[0]
    # energy ratio lambda/lambda' = 1 - 1e-7 lambda' kappa, averaged over the band and the shape
    mean_kappa = quad(lambda k: k * shape(k), 0.0, 8000.0, points=[3250, 3425, 3530, 3625],
                      limit=200)[0] / total
    lam = np.linspace(edges[0], edges[1], 2001)
    energy_fraction = 1.0 - 1e-7 * mean_kappa * np.mean(lam)
    out = result.balance["inelastic_out"][0]
    assert out == pytest.approx(raman * energy_fraction, rel=1e-6)
    info = result.info["inelastic"]["raman"]
    assert np.sum(info["emitted_W"][0]) + info["lost_W"][0] == pytest.approx(out, rel=1e-12)


def _seed_scene(name, *, shape=(10, 10, 10), directions=26):
    scene = Scene.from_toml(f"datasets/scenes/{name}.toml")
    return scene.replace(grid={"size": [1.0, 1.0, 1.0], "shape": list(shape)},
                         quadrature={"type": "lebedev", "directions": directions,
                                     "peak": "characteristic"})


@pytest.fixture(scope="module")
def seed_runs():
    names = ("seed_chlorophyll_elastic", "seed_chlorophyll_inelastic", "seed_cdom_inelastic")
    return {name: solve(_seed_scene(name)) for name in names}


def test_spectrum_wide_balance_closes_with_fluorescence(seed_runs):
    """sum(emitted) = sum(heat + surfaces + escaped + residual) + sum(lost), to 1e-6."""
    for name in ("seed_chlorophyll_inelastic", "seed_cdom_inelastic"):
        bal = seed_runs[name].balance
        assert abs(spectral_closure(bal)) <= 1e-6 * bal["emitted"].sum()
        total_in = bal["emitted"] + bal["inelastic_in"]
        assert np.all(np.abs(bal["residual"]) <= 1e-6 * total_in)
        # the per-voxel heat field adds up to the balance column
        np.testing.assert_allclose(seed_runs[name].heat.sum(axis=(1, 2, 3)), bal["heat"],
                                   rtol=1e-12, atol=1e-15)


def test_zero_yields_reproduce_the_elastic_solution(seed_runs):
    """Fluorescence named with zero yields runs the march and changes nothing (1e-10)."""
    scene = _seed_scene("seed_chlorophyll_elastic").replace(
        fluorescence={"chlorophyll": {"quantum_yield": 0.0}, "cdom": {"quantum_yield": 0.0}})
    assert scene.fluorescence.processes == ("chlorophyll", "cdom")
    result = solve(scene)
    elastic = seed_runs["seed_chlorophyll_elastic"]
    for name in ("absorbed", "heat", "scalar_irradiance"):
        ref = getattr(elastic, name)
        np.testing.assert_allclose(getattr(result, name), ref, rtol=0, atol=1e-10 * ref.max())
    assert np.all(result.inelastic_emission == 0.0)


def test_seed_chlorophyll_fluorescence_moves_energy_to_680nm(seed_runs):
    """Seed 5.2 / Figure 7: with Chl fluorescence the heat is lower than elastic at every band
    below 650 nm, and the absorbed energy is higher in the band containing 680 nm."""
    el = seed_runs["seed_chlorophyll_elastic"]
    fl = seed_runs["seed_chlorophyll_inelastic"]
    w = el.wavelengths
    heat_el, heat_fl = el.heat.sum(axis=(1, 2, 3)), fl.heat.sum(axis=(1, 2, 3))
    assert np.all(heat_fl[w < 650] < heat_el[w < 650])
    band = int(np.argmin(np.abs(w - 680.0)))
    assert fl.absorbed[band].sum() > el.absorbed[band].sum()
    # below the emission band fluorescence adds no light: absorbed energy is unchanged there
    low = w < 600
    np.testing.assert_allclose(fl.absorbed[low].sum(axis=(1, 2, 3)),
                               el.absorbed[low].sum(axis=(1, 2, 3)), rtol=1e-6)


def test_seed_cdom_fluorescence_changes_a_broad_band(seed_runs):
    """Seed 5.3: the CDOM difference field is non-zero over a broad band of wavelengths."""
    el = seed_runs["seed_chlorophyll_elastic"]  # same water and scene without fluorescence
    cd = seed_runs["seed_cdom_inelastic"]
    diff = np.abs(cd.scalar_irradiance - el.scalar_irradiance).sum(axis=(1, 2, 3))
    rel = diff / el.scalar_irradiance.sum(axis=(1, 2, 3))
    # 1e-6 is 100 times the solver tolerance: well above iteration noise
    changed = cd.wavelengths[rel > 1e-6]
    assert changed.size >= 6
    assert changed.max() - changed.min() >= 100.0


# Hawes (1992) CDOM fluorescence shape as implemented in HydroLight (data/fluorescence_raman.md);
# the amplitude A0(lambda') cancels once the yield is fixed, so only the exponent is needed
HAWES_A1, HAWES_A2, HAWES_B1, HAWES_B2 = 0.470, 0.407, 8.077e-4, -4.57e-4
CDOM_EMISSION_NM = (200.0, 1000.0)


def _hawes_shape(exc, em):
    x = (1.0 / em - HAWES_A1 / exc - HAWES_B1) / (0.6 * (HAWES_A2 / exc + HAWES_B2))
    return np.exp(-x * x)


def test_cdom_emission_per_band_and_photon_count_follow_hawes():
    """CDOM: the yield-normalised Hawes shape, integrated here over excitation and emission,
    gives the power handed to each band (1e-8) and photons = Gamma x absorbed photons."""
    edges = np.arange(375.0, 726.0, 50.0)
    wavelengths = 0.5 * (edges[1:] + edges[:-1])
    gamma, a_y = 0.015, 0.4
    scene = _slab(_touching(edges), absorption=[0.6, 0.3, 0.2, 0.15, 0.3, 0.4, 0.6],
                  absorbers={"cdom": [a_y, 0, 0, 0, 0, 0, 0]}, irradiance=[1.0, 0, 0, 0, 0, 0, 0],
                  fluorescence={"cdom": {"quantum_yield": gamma}}, nz=20, directions=26)
    result = solve(scene)
    info = result.info["inelastic"]["cdom"]
    absorbed = info["excited_W"][0]
    lo0, hi0 = edges[0], edges[1]

    def norm_(exc):
        return quad(lambda em: _hawes_shape(exc, em), *CDOM_EMISSION_NM, epsabs=0,
                    epsrel=1e-12, limit=200)[0]

    def handed(lo, hi, weight):
        # power per W absorbed, spread evenly over band 0, re-emitted into [lo, hi]
        def inner(exc):
            return exc * quad(lambda em: _hawes_shape(exc, em) * weight(em), lo, hi,
                              epsabs=0, epsrel=1e-12)[0] / norm_(exc)
        return gamma * quad(inner, lo0, hi0, epsabs=0, epsrel=1e-11)[0] / (hi0 - lo0)

    emitted = np.array(info["emitted_W"][0])
    for j in range(1, len(wavelengths)):
        expected = absorbed * handed(edges[j], edges[j + 1], lambda em: 1.0 / em)
        assert emitted[j] == pytest.approx(expected, rel=1e-8)
    lost = absorbed * handed(edges[-1], CDOM_EMISSION_NM[1], lambda em: 1.0 / em)
    assert info["lost_W"][0] == pytest.approx(lost, rel=1e-8)
    # photons: emission into every band, in-band and beyond the grid, per absorbed photon
    photons = sum(handed(a, b, lambda em: 1.0) for a, b in
                  [(CDOM_EMISSION_NM[0], edges[1]), *zip(edges[1:-1], edges[2:], strict=True),
                   (edges[-1], CDOM_EMISSION_NM[1])])
    absorbed_photons = 0.5 * (lo0 + hi0)  # per W, in units of 1/(hc): the mean lambda'
    assert photons == pytest.approx(gamma * absorbed_photons, rel=1e-9)
    # and the solver's own photon count of what it handed over agrees with the same integrals
    per_band = [handed(a, b, lambda em: 1.0) / handed(a, b, lambda em: 1.0 / em)
                for a, b in zip(edges[1:-1], edges[2:], strict=True)]
    solver_photons = np.sum(emitted[1:] * np.array(per_band)) / absorbed
    solver_photons += info["lost_W"][0] / absorbed * (
        handed(edges[-1], CDOM_EMISSION_NM[1], lambda em: 1.0)
        / handed(edges[-1], CDOM_EMISSION_NM[1], lambda em: 1.0 / em))
    solver_photons += info["same_band_W"][0] / absorbed * (
        handed(CDOM_EMISSION_NM[0], edges[1], lambda em: 1.0)
        / handed(CDOM_EMISSION_NM[0], edges[1], lambda em: 1.0 / em))
    assert solver_photons == pytest.approx(gamma * absorbed_photons, rel=1e-9)


def test_chlorophyll_fluorescence_runs_to_760_nm_in_case1_water():
    """Bands beyond the Bricaud table's 700 nm and Pope & Fry's 727.5 nm: the march runs, the
    spectrum-wide balance closes to 1e-6 and the emission peaks in the band holding 685 nm, the
    bands at 740 and 760 nm receiving their (small) Gaussian share."""
    scene = _seed_scene("seed_chlorophyll_inelastic", shape=(6, 6, 6)).replace(
        spectrum={"start": 600.0, "stop": 760.0, "step": 20.0})
    result = solve(scene)
    bal = result.balance
    assert abs(spectral_closure(bal)) <= 1e-6 * bal["emitted"].sum()
    emission = result.inelastic_emission.sum(axis=(1, 2, 3))
    w = result.wavelengths
    assert w[-1] == 760.0
    assert int(np.argmax(emission)) == int(np.argmin(np.abs(w - 685.0)))
    assert np.all(emission[w >= 740.0] > 0)
