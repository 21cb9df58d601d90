"""Convergence as a result: per-band flags in ``info`` and ``run.json``, the warning and exit
status 3 of an unconverged run, and closed lossless scenes refused before anything is solved."""

from __future__ import annotations

import json

import pytest
import tomli_w

import solver
from cordisviz.cli import main
from solver.march import ConvergenceWarning

REFLECTING = {"type": "lambertian", "reflectance": 1.0}


def box_scene(*, absorption=0.2, boundary=None, solver_options=None, objects=()) -> dict:
    """A 1 m cube of 4^3 voxels, two bands, a point source in the middle."""
    return {
        "grid": {"size": [1.0, 1.0, 1.0], "shape": [4, 4, 4]},
        "spectrum": {"wavelengths": [440.0, 550.0]},
        "medium": {"model": "custom", "absorption": absorption, "scattering": 1.0},
        "source": [{"type": "point", "position": [0.5, 0.5, 0.5], "power": 1.0}],
        "boundary": boundary or {},
        "object": list(objects),
        "quadrature": {"directions": 26, "peak": "none"},
        "solver": solver_options or {},
    }


def closed_white_box(**changes) -> dict:
    return box_scene(absorption=0.0, boundary=dict.fromkeys(solver.FACES, REFLECTING),
                     **changes)


def cordis(capsys, *argv) -> tuple[int, str, str]:
    status = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return status, out, err


@pytest.mark.parametrize("method", ["krylov", "orders"])
def test_converged_bands_are_flagged_with_their_residual(method):
    tolerance = 1e-8
    scene = solver.Scene.from_dict(box_scene(solver_options={"method": method,
                                                             "tolerance": tolerance}))
    result = solver.solve(scene)
    assert result.info["converged"] is True
    bound = 10 * tolerance if method == "krylov" else tolerance
    for band in result.info["bands"]:
        assert band["converged"] is True
        assert 0.0 <= band["residual"] <= bound
        assert band["iterations"] == band["sweeps"] >= 2


@pytest.mark.parametrize("method", ["krylov", "orders"])
def test_sweep_budget_of_one_warns_and_flags_every_band(method):
    scene = solver.Scene.from_dict(box_scene(solver_options={"method": method,
                                                             "max_iterations": 1}))
    with pytest.warns(ConvergenceWarning, match=r"2 of 2 bands did not converge within "
                                                r"solver\.max_iterations = 1"):
        result = solver.solve(scene)
    assert result.info["converged"] is False
    assert [b["converged"] for b in result.info["bands"]] == [False, False]
    assert all(b["residual"] > 1e-8 for b in result.info["bands"])


def test_unconverged_run_exits_3_and_records_it(tmp_path, capsys):
    path = tmp_path / "short.toml"
    path.write_text(tomli_w.dumps(box_scene(solver_options={"max_iterations": 1})))
    status, _, err = cordis(capsys, "run", path, "-o", tmp_path / "out", "-q")
    assert status == 3
    assert "cordis: warning: 2 of 2 bands did not converge" in err
    assert "cordis: not converged: 2 of 2 bands did not converge: 440, 550 nm" in err
    info = json.loads((tmp_path / "out" / "run.json").read_text())
    assert info["converged"] is False
    assert [b["converged"] for b in info["bands"]] == [False, False]
    assert solver.load(tmp_path / "out").info["converged"] is False

    status, out, err = cordis(capsys, "run", path, "-o", tmp_path / "out2",
                              "--allow-unconverged")
    assert status == 0
    assert "2 of 2 bands did not converge: 440, 550 nm" in out
    assert "cordis: not converged" not in err


def test_converged_run_summary(tmp_path, capsys):
    path = tmp_path / "box.toml"
    path.write_text(tomli_w.dumps(box_scene()))
    status, out, _ = cordis(capsys, "run", path, "-o", tmp_path / "out")
    assert status == 0
    assert "converged: all 2 bands (largest residual " in out


def _no_solve(*args, **kwargs):
    raise AssertionError("the solve started")


@pytest.mark.parametrize("name, scene, reason", [
    ("white box", closed_white_box(),
     '"z+" lambertian of reflectance 1), the medium absorbs nothing, so light'),
    ("periodic, no absorption",
     box_scene(absorption=0.0, boundary=dict.fromkeys(solver.FACES, "periodic")),
     '"z+" periodic), the medium absorbs nothing, so light'),
    ("white box, white object",
     closed_white_box(objects=[{"min": [0.0, 0.0, 0.0], "max": [0.25, 0.25, 0.25],
                                "reflectance": 1.0}]),
     "the medium absorbs nothing and every object reflects all of it"),
    ("absorbing only at 440 nm", closed_white_box() | {
        "medium": {"model": "custom", "absorption": [0.1, 0.0], "scattering": 1.0}},
     "lossless at 550 nm: no face"),
])
def test_closed_lossless_scene_is_refused_before_solving(monkeypatch, name, scene, reason):
    monkeypatch.setattr("solver.march.cast_uncollided", _no_solve)
    with pytest.raises(solver.SceneError, match="closed and lossless") as err:
        solver.solve(solver.Scene.from_dict(scene))
    assert reason in str(err.value)


@pytest.mark.parametrize("scene", [
    closed_white_box() | {"boundary": dict.fromkeys(solver.FACES, REFLECTING) | {"z+": "vacuum"}},
    closed_white_box() | {"boundary": dict.fromkeys(solver.FACES, REFLECTING) | {
        "z-": {"type": "lambertian", "reflectance": [1.0, 0.99]},
        "z+": {"type": "lambertian", "reflectance": [0.99, 1.0]}}},
    closed_white_box(objects=[{"min": [0.0, 0.0, 0.0], "max": [0.25, 0.25, 0.25],
                               "reflectance": 0.5}]),
    # lossless at 550 nm, but no light there
    closed_white_box() | {
        "medium": {"model": "custom", "absorption": [0.1, 0.0], "scattering": 1.0},
        "source": [{"type": "point", "position": [0.5, 0.5, 0.5], "power": [1.0, 0.0]}]},
])
def test_a_scene_with_a_loss_in_every_lit_band_is_solved(scene):
    result = solver.solve(solver.Scene.from_dict(scene))
    assert result.info["converged"] is True


def test_closed_box_refused_by_the_cli(tmp_path, capsys):
    path = tmp_path / "white.toml"
    path.write_text(tomli_w.dumps(closed_white_box()))
    status, _, err = cordis(capsys, "run", path, "-o", tmp_path / "out")
    assert status == 2
    assert ("\ncordis: error: boundary: the scene is closed and lossless at 440 nm "
            "(and 1 more bands)") in err
    assert not (tmp_path / "out").exists()
