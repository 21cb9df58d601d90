"""The defaults a user gets (no ``[quadrature]`` keys): slabs against DISORT, a beam into a
finite cube against the Monte Carlo, and the choices ``"auto"`` makes.

The slab cases are the hardest of the suite in ``tests/benchmarks/default_accuracy.py`` before
the defaults were chosen (74 directions with the characteristic treatment: R -28 %, -24 %,
-21 %); the cube is the case on which the characteristic treatment loses its side faces.
"""

from __future__ import annotations

import numpy as np
import pytest

import solver
from tests.benchmarks.default_accuracy import run_case, slab_scene
from tests.reference.montecarlo import FACES, BeamSource, run_monte_carlo


@pytest.mark.parametrize("g, tau, omega, mu0, floor", [
    (0.95, 4.0, 0.99, 0.5, 0.0),
    (0.9, 1.0, 0.99, 0.5, 0.0),
    (0.85, 16.0, 0.99, 0.5, 0.3),
])
def test_default_slab_fluxes_are_within_2_percent_of_disort(g, tau, omega, mu0, floor):
    case = run_case(tau, omega, g, mu0, floor)
    assert abs(case["R"] - case["R_ref"]) <= max(0.02 * case["R_ref"], 2e-3)
    assert abs(case["T"] - case["T_ref"]) <= max(0.02 * case["T_ref"], 2e-3)
    assert case["peak"]["mode"] == "delta_m"


def test_auto_picks_directions_from_the_sharpest_phase_function_and_peak_from_the_sources():
    def solved(g, **extra):
        return slab_scene(1.0, 0.9, g, 1.0, 0.0, extra=extra).solve_quadrature()

    assert (solved(0.2).directions, solved(0.2).peak) == (86, "delta_m")
    assert solved(0.85).directions == 146 and solved(0.95).directions == 590
    assert solved(0.95, **{"quadrature.accuracy": "draft"}).directions == 146
    assert solved(0.85, **{"quadrature.accuracy": "high"}).directions == 302
    assert solved(0.95, **{"quadrature.directions": 302}).directions == 302
    cube = solver.Scene.from_toml(solver.data_path("scenes", "turbid_cube.toml"))
    auto = cube.with_values({"quadrature.directions": "auto", "quadrature.peak": "auto"})
    assert (auto.solve_quadrature().directions, auto.solve_quadrature().peak) == (
        146, "characteristic")
    # the scene keeps "auto": an edit of the phase function changes the choice
    assert auto.to_dict()["quadrature"]["directions"] == "auto"
    # a weakly peaked point-source scene keeps 146 (ray effects on a floor at 86)
    weaker = auto.with_values({"medium.phase.g": 0.2})
    assert weaker.solve_quadrature().directions == 146
    assert weaker.with_values({"quadrature.accuracy": "draft"}).solve_quadrature().directions \
        == 26


@pytest.mark.slow
def test_default_beam_into_a_finite_cube_matches_the_monte_carlo_on_every_face():
    """HG 0.9, c = 3 m^-1, omega = 0.8, beam 30 degrees off the normal on z+, 25^3 voxels:
    power leaving each face within 3 % (or 3e-4 W) of the Monte Carlo (2e6 photons, standard
    errors <= 0.5 %); measured within 1.5 %.  The characteristic treatment was -16 % on the
    side faces at 302 directions."""
    theta = np.radians(30.0)
    direction = [float(np.sin(theta)), 0.0, float(-np.cos(theta))]
    a, b, g = 0.6, 2.4, 0.9
    mc = run_monte_carlo((1, 1, 1), np.full((5, 5, 5), a), np.full((5, 5, 5), b),
                         BeamSource("z+", tuple(direction), power=1.0),
                         phase={"type": "henyey_greenstein", "g": g}, n_photons=2_000_000,
                         seed=3)
    scene = solver.Scene.from_dict({
        "grid": {"size": [1.0, 1.0, 1.0], "shape": [25, 25, 25]},
        "spectrum": {"wavelengths": [550.0], "width": 10.0},
        "medium": {"model": "custom", "absorption": a, "scattering": b,
                   "phase": {"type": "henyey_greenstein", "g": g}},
        "source": [{"type": "beam", "face": "z+", "irradiance": 1.0 / abs(direction[2]),
                    "direction": direction}],
    })
    result = solver.solve(scene)
    emitted = result.balance["emitted"][0]
    for face in FACES:
        ours = result.balance[f"escaped_{face}"][0] / emitted
        ref = mc.escaped_total[face] / mc.emitted
        assert abs(ours - ref) <= max(0.03 * ref, 3e-4), face


@pytest.mark.slow
def test_default_beam_into_a_dense_layer_over_clear_water_matches_the_monte_carlo():
    """A 0.2 m layer (a = 0.5, b = 9.5 m^-1: diamond difference) over clear water (a = 0.1,
    b = 0.4 m^-1: the exponential closure), HG 0.9, the beam 30 degrees off the normal, a
    Lambertian (0.3) floor, 25^3 voxels: the power leaving each face, absorbed in the medium
    and on the floor within 2 % (or 3e-4 W) plus three Monte Carlo standard errors of the
    Monte Carlo (4e5 photons); measured within 0.8 % against 1e6 photons."""
    from tests.benchmarks.mc_cubes import LAYER_COEFFICIENTS, OBLIQUE, _layered

    mc = run_monte_carlo((1, 1, 1), _layered(5, LAYER_COEFFICIENTS["absorption"]),
                         _layered(5, LAYER_COEFFICIENTS["scattering"]),
                         BeamSource("z+", OBLIQUE, power=1.0), boundary={"z-": 0.3},
                         phase={"type": "henyey_greenstein", "g": 0.9}, n_photons=400_000,
                         seed=7)
    scene = solver.Scene.from_dict({
        "grid": {"size": [1.0, 1.0, 1.0], "shape": [25, 25, 25]},
        "spectrum": {"wavelengths": [550.0], "width": 10.0},
        "medium": {"model": "custom", "phase": {"type": "henyey_greenstein", "g": 0.9},
                   "absorption": _layered(25, LAYER_COEFFICIENTS["absorption"]),
                   "scattering": _layered(25, LAYER_COEFFICIENTS["scattering"])},
        "source": [{"type": "beam", "face": "z+", "irradiance": 1.0 / abs(OBLIQUE[2]),
                    "direction": list(OBLIQUE)}],
        "boundary": {"z-": {"type": "lambertian", "reflectance": 0.3}},
    })
    result = solver.solve(scene)
    assert result.info["scheme"] == "diamond"
    emitted = result.balance["emitted"][0]
    pairs = [(result.balance[f"escaped_{f}"][0], mc.escaped_total[f],
              mc.escaped_total_stderr[f]) for f in FACES if f != "z-"]
    pairs.append((result.balance["absorbed_medium"][0], mc.absorbed.sum(), 0.0))
    pairs.append((result.surface_absorbed["z-"].sum(), mc.surface_absorbed_total["z-"], 0.0))
    for ours, ref, err in pairs:
        ours, ref, err = ours / emitted, ref / mc.emitted, err / mc.emitted
        assert abs(ours - ref) <= max(0.02 * ref, 3e-4) + 3.0 * err, (ours, ref)
