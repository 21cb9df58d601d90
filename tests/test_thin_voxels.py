"""The closure of thin voxels (``[solver] thin_voxels``): diamond difference where the radiance
is kept, against the closed form of once-scattered radiance next to a vacuum face.

A 1 m cube of 10^3 voxels of nearly purely absorbing water (a = 1, b = 0.01 m^-1, isotropic:
0.001 scattering optical depths per voxel, far below the 0.1 from which ``diamond`` takes
diamond difference anyway) under a normal beam over the whole top face, vacuum everywhere.
The uncollided irradiance is F0 exp(-c (1 - z)) at every height, so the radiance scattered
once into a direction d is, with s the distance back to the box's boundary along -d,

    L1(x, d) = b / (4 pi) F0 exp(-c (1 - z)) (1 - exp(-c (1 + d_z) s)) / (c (1 + d_z)),

exact for isotropic scattering on any direction set (the first-collision source of isotropic
scattering is the same on every ordinate); higher orders add about b/c = 1 % of it.  In the
voxels on the x- face the light travelling away from it (d_x > 0.3) has come a short way
from a face that sends nothing: the boundary layer camera rays look through near open faces.
Its voxel means (4^3 Gauss points) against the solve's collided radiance there, 6 layers away
from the top and the bottom: diamond difference 4.6 % rms, the exponential closure (its
weights raised to about 3/4 in oblique directions to stay positive, halfway to step) 26 %.
"""

from __future__ import annotations

import numpy as np
import pytest

import solver

A, B, N = 1.0, 0.01, 10
#: rms relative error of the kept radiance in the face voxels (measured 4.6 %)
TOLERANCE = 0.06


def _scene(thin: str) -> solver.Scene:
    return solver.Scene.from_dict({
        "grid": {"size": [1.0, 1.0, 1.0], "shape": [N, N, N]},
        "spectrum": {"wavelengths": [550.0], "width": 10.0},
        "medium": {"model": "custom", "absorption": A, "scattering": B,
                   "phase": {"type": "isotropic"}},
        "source": [{"type": "beam", "face": "z+", "irradiance": 1.0,
                    "direction": [0.0, 0.0, -1.0]}],
        "quadrature": {"directions": 146, "peak": "none"},
        "solver": {"thin_voxels": thin},
    })


def _once_scattered(d: np.ndarray, voxel: tuple[int, int, int], points: int = 4) -> float:
    """Voxel mean of L1(x, d) (module notes) [W m^-2 sr^-1] for F0 = 1 W m^-2."""
    c, h = A + B, 1.0 / N
    nodes, weights = np.polynomial.legendre.leggauss(points)
    nodes, weights = 0.5 * (nodes + 1.0), 0.5 * weights
    grid = np.stack(np.meshgrid(nodes, nodes, nodes, indexing="ij"), axis=-1).reshape(-1, 3)
    w = np.einsum("i,j,k->ijk", weights, weights, weights).ravel()
    x = (np.asarray(voxel) + grid) * h
    with np.errstate(divide="ignore"):
        back = np.where(d > 0, x / d, np.where(d < 0, (1.0 - x) / -d, np.inf))
    s = back.min(axis=1)
    k = c * (1.0 + d[2])
    value = B / (4 * np.pi) * np.exp(-c * (1.0 - x[:, 2])) * -np.expm1(-k * s) / k
    return float(w @ value)


def _face_errors(result: solver.Result) -> np.ndarray:
    """Relative errors of the kept radiance in the x- face voxels, d_x > 0.3."""
    psi, dirs = result.radiance[0], result.directions
    out = []
    for m in np.flatnonzero(dirs[:, 0] > 0.3):
        for j in range(2, N - 2):
            for k in range(2, N - 2):
                out.append(psi[m, 0, j, k] / _once_scattered(dirs[m], (0, j, k)) - 1.0)
    return np.asarray(out)


@pytest.fixture(scope="module")
def solved() -> dict:
    return {thin: solver.solve(_scene(thin), radiance=True)
            for thin in ("auto", "diamond", "exponential")}


def test_kept_radiance_next_to_a_vacuum_face_meets_the_closed_form(solved):
    errors = _face_errors(solved["auto"])
    rms = float(np.sqrt(np.mean(errors ** 2)))
    assert rms < TOLERANCE, f"rms {rms:.3f}"
    assert solved["auto"].info["thin_voxels"] == "diamond"
    assert solved["auto"].info["bands"][0]["diamond"] == 1.0


def test_the_exponential_closure_misses_it_so_the_choice_matters(solved):
    # it is the closure `auto` picks without radiance (for face totals): several times off
    exponential = float(np.sqrt(np.mean(_face_errors(solved["exponential"]) ** 2)))
    diamond = float(np.sqrt(np.mean(_face_errors(solved["diamond"]) ** 2)))
    assert exponential > 3.0 * diamond, (exponential, diamond)
    np.testing.assert_array_equal(solved["auto"].radiance, solved["diamond"].radiance)


def test_without_radiance_auto_keeps_the_exponential_closure_and_the_totals_agree(solved):
    totals = solver.solve(_scene("auto"))
    assert totals.info["thin_voxels"] == "exponential"
    assert totals.info["bands"][0]["diamond"] == 0.0
    # the large totals hardly depend on the closure; each voxel's balance closes either way
    for key in ("escaped_z-", "absorbed_medium"):
        ours, kept = totals.balance[key][0], solved["auto"].balance[key][0]
        assert abs(ours / kept - 1.0) < 0.005, key
    for result in (totals, solved["auto"]):
        residual = abs(result.balance["residual"][0]) / result.balance["emitted"][0]
        assert residual < 1e-7


def test_a_bad_thin_voxels_value_names_the_key():
    with pytest.raises(solver.SceneError, match="solver.thin_voxels"):
        _scene("step")
