"""``solve(..., error_estimate=True)`` and ``cordis run --error-estimate``: the estimate against
the true error (DISORT), where it is kept, and the parts it leaves out."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

import solver
from solver.error import QUANTITIES, coarser_directions
from tests.benchmarks.default_accuracy import STREAMS, slab_scene
from tests.reference.disort_ref import hg_moments, slab_rt


def test_coarser_directions_is_the_largest_set_of_at_most_half():
    assert coarser_directions("lebedev", 146) == 50  # 74 has negative weights
    assert coarser_directions("lebedev", 590) == 302
    assert coarser_directions("lebedev", 74) == 38
    assert coarser_directions("lebedev", 6) is None


@pytest.mark.parametrize("g, tau, omega, mu0", [(0.9, 4.0, 0.99, 0.5), (0.9, 4.0, 0.9, 0.5)])
def test_estimate_brackets_the_disort_error_of_a_slab_within_a_factor_3(g, tau, omega, mu0):
    """Black floor, default settings (146 directions): true errors of R and T of 0.05-0.2 %
    of the input; the estimate within a factor 3 of each."""
    result = solver.solve(slab_scene(tau, omega, g, mu0, 0.0), error_estimate=True)
    ref = slab_rt(tau, omega, hg_moments(g, 200), mu0, floor_albedo=0.0, nstreams=STREAMS,
                  delta_m=True)
    emitted = result.balance["emitted"][0]
    for column, value in (("escaped_z+", ref["R"]), ("escaped_z-", ref["T"])):
        true = abs(result.balance[column][0] / emitted - value)
        estimate = result.balance[f"error_{column}"][0] / emitted
        assert true / 3 <= estimate <= 3 * true, (column, true, estimate)


def test_estimate_is_kept_in_the_balance_and_run_json_and_left_out_parts_say_why(tmp_path):
    scene = slab_scene(1.0, 0.9, 0.5, 1.0, 0.0, cells=8).with_values(
        {"grid.shape": [1, 1, 1]})
    result = solver.solve(scene, error_estimate=True)
    record = result.info["error_estimate"]
    assert "one voxel along every axis" in record["spatial"]["left_out"]
    assert record["angular"]["directions"] == 50  # about a third of the 146 the defaults chose
    for name in QUANTITIES:
        assert result.balance[f"error_{name}"].shape == (1,)
        assert np.all(result.balance[f"error_{name}"] >= 0)
    result.save(tmp_path / "run")
    again = solver.load(tmp_path / "run")
    np.testing.assert_array_equal(again.balance["error_escaped_z+"],
                                  result.balance["error_escaped_z+"])
    kept = json.loads((tmp_path / "run" / "run.json").read_text())["error_estimate"]
    assert kept["angular"]["errors_W"]["escaped_z+"] == record["angular"]["errors_W"][
        "escaped_z+"]


def test_cordis_run_error_estimate_prints_the_table(tmp_path):
    path = tmp_path / "slab.toml"
    path.write_text(slab_scene(1.0, 0.9, 0.5, 1.0, 0.0, cells=20).to_toml())
    done = subprocess.run([sys.executable, "-m", "cordisviz.cli", "run", str(path), "-o",
                           str(tmp_path / "out"), "--error-estimate"], capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "estimated discretisation error / power put in (angular: 50 directions" in done.stdout
    assert "±escaped_z+" in done.stdout
    header = (tmp_path / "out" / "balance.csv").read_text().splitlines()[0]
    assert "error_escaped_z+" in header
