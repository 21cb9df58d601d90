"""Box objects off the voxel faces are never snapped silently: the solve warns with both boxes,
the voxel size and the change of volume, ``run.json`` keeps the warning, the CLI prints it."""

from __future__ import annotations

import json
import subprocess
import sys
import warnings

import numpy as np
import pytest

import solver
from solver.grid import build_geometry, snapped_objects


def _scene(lo: float, hi: float):
    base = solver.Scene.from_toml(solver.data_path("scenes", "turbid_cube.toml"))
    return base.with_values({
        "grid.shape": [10, 10, 10], "spectrum.start": 500.0, "spectrum.stop": 500.0,
        "object[0].min": [lo, 0.3, 0.0], "object[0].max": [hi, 0.6, 0.3],
    })


def test_a_box_on_voxel_faces_is_not_reported():
    scene = _scene(0.2, 0.5)
    geometry = build_geometry(scene)
    assert snapped_objects(scene, geometry) == []
    lo, hi = geometry.object_bounds(0)
    np.testing.assert_allclose(lo, [0.2, 0.3, 0.0], atol=1e-12)
    np.testing.assert_allclose(hi, [0.5, 0.6, 0.3], atol=1e-12)


def test_a_box_off_voxel_faces_names_both_boxes_the_voxel_and_the_volume_change():
    # 0.1 m voxels: x from 0.23 to 0.43 holds the centres 0.25 and 0.35 -> solved as 0.2 .. 0.4
    scene = _scene(0.23, 0.43)
    (message,) = snapped_objects(scene, build_geometry(scene))
    assert message.startswith("object[0] (")
    assert "the box min (0.23, 0.3, 0), max (0.43, 0.6, 0.3) m is not on voxel faces" in message
    assert "voxel size (0.1, 0.1, 0.1) m" in message
    assert "solved as min (0.2, 0.3, 0), max (0.4, 0.6, 0.3) m" in message
    assert "volume +0.0 %" in message  # 0.2 m wide either way
    wider = _scene(0.21, 0.44)  # 0.23 m given, 0.2 m solved: -13.0 %
    assert "volume -13.0 %" in snapped_objects(wider, build_geometry(wider))[0]


def test_the_solve_warns_and_keeps_the_warning_in_its_info():
    scene = _scene(0.21, 0.44).with_values({"quadrature.directions": 26})
    with pytest.warns(solver.SnapWarning, match=r"object\[0\].*refine grid\.shape"):
        result = solver.solve(scene)
    assert len(result.info["warnings"]) == 1
    with warnings.catch_warnings():
        warnings.simplefilter("error", solver.SnapWarning)
        clean = solver.solve(_scene(0.2, 0.5).with_values({"quadrature.directions": 26}))
    assert clean.info["warnings"] == []


def test_cordis_run_prints_the_warning_and_run_json_keeps_it(tmp_path):
    path = tmp_path / "snapped.toml"
    path.write_text(_scene(0.21, 0.44).with_values({"quadrature.directions": 26}).to_toml())
    done = subprocess.run([sys.executable, "-m", "cordisviz.cli", "run", str(path), "-o",
                           str(tmp_path / "out"), "-q"], capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "cordis: warning: object[0] (" in done.stderr
    info = json.loads((tmp_path / "out" / "run.json").read_text())
    (kept,) = info["warnings"]
    assert "not on voxel faces" in kept
