"""Oblique beams without stripes: the uncollided light a beam puts on each face pixel against
the exact integral over the pixel.

In a purely absorbing cube (extinction sigma) lit on its top face by a beam of normal
irradiance E along Omega, a point q of another face receives ``E |Omega . n| exp(-sigma L(q))``
per unit area if the line from q back along -Omega meets the top face inside the box (L is
that path length), nothing otherwise.  Per pixel this is integrated in closed form (Omega in
the x-z plane: the map on x+ depends on z only) or by a fine midpoint rule over pixels the
shadow line does not cross (Omega with a y component).  Counting ray hits per pixel gave
stripes of up to 20 % here; each ray now spreads its tube's footprint over the pixels (a
rectangle: exact for Omega in a coordinate plane, a blur of a fraction of a pixel along shadow
edges when the tube is sheared).
"""

from __future__ import annotations

import numpy as np
import pytest

import solver
from solver.grid import build_geometry
from solver.transport.uncollided import cast_uncollided

N = 20
SIGMA = 1.0


def _uncollided(omega):
    scene = solver.Scene.from_dict({
        "grid": {"size": [1.0, 1.0, 1.0], "shape": [N, N, N]},
        "spectrum": {"wavelengths": [550.0], "width": 20.0},
        "medium": {"model": "custom", "absorption": SIGMA, "scattering": 0.0},
        "source": [{"type": "beam", "face": "z+", "direction": list(omega),
                    "irradiance": 1.0}],
    })
    geometry = build_geometry(scene)
    sigma_t = np.full((1, N, N, N), SIGMA)
    return cast_uncollided(geometry, scene.sources, sigma_t, np.zeros(3, bool),
                           beam_rays_per_pixel=4)


@pytest.mark.parametrize("theta_deg", [25.0, 40.0, 63.0])
def test_side_and_floor_maps_of_an_oblique_beam_are_the_exact_pixel_integrals(theta_deg):
    theta = np.radians(theta_deg)
    omega = np.array([np.sin(theta), 0.0, -np.cos(theta)])
    mx, mz = abs(omega[0]), abs(omega[2])
    d = 1.0 / N
    unc = _uncollided(omega)

    # x+ face: light entering the top at x >= 0 reaches z >= 1 - mz / mx
    z_shadow = 1.0 - mz / mx

    def side(k):
        lo, hi = max(k * d, z_shadow), (k + 1) * d
        if hi <= lo:
            return 0.0
        return mx * d * (mz / SIGMA) * (np.exp(-SIGMA * (1 - hi) / mz)
                                        - np.exp(-SIGMA * (1 - lo) / mz))

    exact_side = np.array([side(k) for k in range(N)])[None, :].repeat(N, axis=0)
    # floor: lit where x >= tan(theta)
    tan = np.tan(theta)
    exact_floor = np.array([max((i + 1) * d - max(i * d, tan), 0.0) * d * mz
                            * np.exp(-SIGMA / mz) for i in range(N)])[:, None].repeat(N, 1)
    for got, exact in ((unc.face_hits[1][0], exact_side), (unc.face_hits[4][0], exact_floor)):
        lit = exact > 1e-3 * exact.max()
        np.testing.assert_allclose(got[lit], exact[lit], rtol=5e-3)
        assert np.all(got[exact == 0.0] <= 5e-3 * exact.max())
        assert got.sum() == pytest.approx(exact.sum(), rel=1e-4)


def test_a_beam_with_a_sideways_component_gives_a_smooth_side_map():
    omega = np.array([0.5, 0.3, -np.sqrt(1 - 0.34)])
    d = 1.0 / N
    unc = _uncollided(omega)
    got = unc.face_hits[1][0]  # x+ face, (y, z) pixels
    # midpoint rule on 32 x 32 points per pixel, over pixels whose four corners are all lit
    m = 32
    s = (np.arange(m) + 0.5) / m
    exact = np.full((N, N), np.nan)
    for j in range(N):
        for k in range(N):
            y, z = np.meshgrid((j + s) * d, (k + s) * d, indexing="ij")
            corners_y = np.array([j, j + 1, j, j + 1]) * d
            corners_z = np.array([k, k, k + 1, k + 1]) * d
            lam_c = (1 - corners_z) / abs(omega[2])
            if not (np.all(1 - lam_c * omega[0] >= 0)
                    and np.all((corners_y - lam_c * omega[1] >= 0)
                               & (corners_y - lam_c * omega[1] <= 1))):
                continue
            lam = (1 - z) / abs(omega[2])
            exact[j, k] = omega[0] * np.mean(np.exp(-SIGMA * lam)) * d * d
    # next to the shadow line the box-shaped footprint of a sheared tube blurs the edge over
    # a fraction of a pixel: compare pixels whose neighbours are fully lit too
    lit = np.isfinite(exact)
    inside = lit.copy()
    inside[1:-1, 1:-1] &= (lit[:-2, 1:-1] & lit[2:, 1:-1] & lit[1:-1, :-2] & lit[1:-1, 2:])
    inside[[0, -1], :] = False
    inside[:, [0, -1]] = False
    assert inside.sum() > 100
    np.testing.assert_allclose(got[inside], exact[inside], rtol=5e-3)
