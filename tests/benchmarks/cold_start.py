"""Cold start: the first ``cordis run`` of a tiny scene with no compiled kernels on disk, and
the runs after it.

Run from the repository root::

    python -m tests.benchmarks.cold_start                    # the slab scene, 3 runs
    python -m tests.benchmarks.cold_start --scene datasets/scenes/turbid_cube.toml --runs 2

numba compiles a kernel on its first call and caches it on disk (``cache=True``); right after
``pip install .`` the cache is empty.  Each case here runs ``cordis run SCENE -q`` in a fresh
process with ``NUMBA_CACHE_DIR`` pointing at a new, empty folder, so the first run compiles
every kernel the scene needs and the later ones load them, as after an install.  Printed: the
wall time of each run (interpreter start, imports, compile or cache load, solve and output
files) and the difference between the first and the last, the compile cost.

The script prints figures; it never fails on timing.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from tests.benchmarks.harness import ROOT, print_header

#: The tiny scene: one column of 200 voxels, 74 directions, one band.
TINY_SCENE = ROOT / "datasets" / "scenes" / "slab.toml"


def timed_run(scene: Path, cache: Path, output: Path) -> float:
    """Wall time [s] of one ``cordis run`` in a fresh interpreter with numba's cache at
    ``cache``."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
    command = [sys.executable, "-m", "cordisviz.cli", "run", str(scene), "-o", str(output),
               "-q"]
    t0 = time.perf_counter()
    subprocess.run(command, env=env, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scene", type=Path, default=TINY_SCENE, help="scene file (default: "
                        "%(default)s)")
    parser.add_argument("--runs", type=int, default=3, help="runs on one cache (default 3)")
    args = parser.parse_args(argv)
    print_header(scene=args.scene, runs=args.runs)
    with tempfile.TemporaryDirectory(prefix="cordis-cold-") as tmp:
        cache = Path(tmp) / "numba-cache"
        times = [timed_run(args.scene, cache, Path(tmp) / f"run{i}") for i in range(args.runs)]
    for i, seconds in enumerate(times):
        label = "first run (compiles every kernel)" if i == 0 else "later run (cached kernels)"
        print(f"  run {i + 1}: {seconds:6.2f} s  {label}")
    if len(times) > 1:
        print(f"  compile cost (first - last): {times[0] - times[-1]:.2f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
