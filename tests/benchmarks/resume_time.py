"""The time a resumed run saves: a multi-band scene solved whole, then killed after half of
its bands (right after a checkpoint) and resumed; prints the three times and whether the
resumed result equals the whole one.

    python -m tests.benchmarks.resume_time [SCENE] [--kill-after K]

Default scene: ``datasets/scenes/seed_chlorophyll_inelastic.toml`` (fluorescence: one band
per batch); ``--kill-after`` counts batches (default: half of them).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

import numpy as np

import solver
from solver.memory import check_memory

#: Exit status of a solve killed by :data:`KILLER`.
KILLED = 77
#: ``python -c KILLER SCENE CHECKPOINT K``: solve, ending the process (as SIGKILL would: no
#: clean-up) right after the K-th checkpoint; exit 0 when the solve ends first.
KILLER = f"""
import os, sys
import solver
from solver import checkpoint
real = checkpoint.Checkpoints.save
calls = []
def save(self, *args, **kwargs):
    real(self, *args, **kwargs)
    calls.append(1)
    if len(calls) == int(sys.argv[3]):
        os._exit({KILLED})
checkpoint.Checkpoints.save = save
solver.solve(solver.Scene.from_toml(sys.argv[1]), checkpoint=sys.argv[2])
os._exit(0)
"""

RESUME = """
import sys, time
import solver
t0 = time.perf_counter()
r = solver.solve(solver.Scene.from_toml(sys.argv[1]), checkpoint=sys.argv[2], resume=True)
print(time.perf_counter() - t0)
r.save(sys.argv[3])
"""

WHOLE = """
import sys, time
import solver
t0 = time.perf_counter()
r = solver.solve(solver.Scene.from_toml(sys.argv[1]))
print(time.perf_counter() - t0)
r.save(sys.argv[2])
"""


def _python(script: str, *args) -> tuple[int, str, float]:
    t0 = time.perf_counter()
    done = subprocess.run([sys.executable, "-c", textwrap.dedent(script), *map(str, args)],
                          capture_output=True, text=True)
    return done.returncode, done.stdout.strip(), time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scene", nargs="?", type=Path,
                        default=solver.data_path("scenes", "seed_chlorophyll_inelastic.toml"))
    parser.add_argument("--kill-after", type=int, help="batches done before the kill")
    args = parser.parse_args()
    scene = solver.Scene.from_toml(args.scene)
    batch = 1 if scene.fluorescence.processes else check_memory(scene).batch
    batches = -(-scene.spectrum.nbands // batch)
    kill = args.kill_after or max(batches // 2, 1)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        _, whole_s, _ = _python(WHOLE, args.scene, tmp / "whole")
        status, _, killed_wall = _python(KILLER, args.scene, tmp / "ck", kill)
        assert status == KILLED, status
        _, resumed_s, _ = _python(RESUME, args.scene, tmp / "ck", tmp / "resumed")
        a, b = solver.load(tmp / "whole"), solver.load(tmp / "resumed")
        same = all(np.array_equal(getattr(a, n), getattr(b, n))
                   for n in ("absorbed", "heat", "scattered", "inelastic_emission",
                             "scalar_irradiance")) and all(
            np.array_equal(a.balance[c], b.balance[c]) for c in a.balance)
    whole, resumed = float(whole_s), float(resumed_s)
    print(f"{args.scene.name}: {scene.spectrum.nbands} bands in {batches} batches, killed "
          f"after {kill}")
    print(f"whole solve {whole:.1f} s; killed run {killed_wall:.1f} s (wall, with start-up); "
          f"resumed solve {resumed:.1f} s: saves {whole - resumed:.1f} s "
          f"({100 * (whole - resumed) / whole:.0f} % of the whole solve)")
    print(f"resumed result equal to the whole one, bit for bit: {same}")


if __name__ == "__main__":
    main()
