"""What the benchmark scripts share: the machine header, scene variants, a compile warm-up, a
clock on the compiled sweep kernels, fresh-process cases under a memory limit, and a rough
time estimate.

Figures are printed, never asserted: the machine is shared, and timings taken while other jobs
run grow by 2-3 times.
"""

from __future__ import annotations

import argparse
import inspect
import multiprocessing
import os
import platform
import queue
import resource
import sys
import threading
import time
import tomllib
import traceback
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
#: The seed-sized scene: 25^3 voxels, 16 bands, 74 directions, HG 0.9, floor, wall and box.
SEED_SCENE = ROOT / "datasets" / "scenes" / "turbid_cube.toml"
#: Prefix of the names of the compiled kernels that :class:`SweepClock` times.
SWEEP_PREFIX = "sweep"


# --- the machine ---------------------------------------------------------------------------

def _meminfo_gib(field: str) -> float:
    """A ``/proc/meminfo`` entry [GiB] (0 where unreadable)."""
    try:
        with open("/proc/meminfo") as handle:
            for line in handle:
                if line.startswith(field + ":"):
                    return int(line.split()[1]) / 2**20
    except OSError:
        pass
    return 0.0


def available_bytes() -> int:
    """Memory a new process can take now: ``MemAvailable`` [bytes]."""
    return int(_meminfo_gib("MemAvailable") * 2**30)


def machine() -> str:
    """CPU model (``/proc/cpuinfo``), CPUs this process may use (``nproc``), memory, Python and
    numba with its thread count, on one line."""
    import numba

    model = platform.processor() or "unknown CPU"
    try:
        with open("/proc/cpuinfo") as handle:
            names = [ln.split(":", 1)[1].strip() for ln in handle if ln.startswith("model name")]
        model = names[0] if names else model
    except OSError:
        pass
    return (f"{model}, nproc {len(os.sched_getaffinity(0))}, "
            f"{_meminfo_gib('MemTotal'):.1f} GiB memory ({_meminfo_gib('MemAvailable'):.1f} GiB "
            f"available), Python {platform.python_version()}, numba {numba.__version__} with "
            f"{numba.get_num_threads()} threads, load average "
            f"{' '.join(f'{x:.2f}' for x in os.getloadavg())}")


def print_header(**extra) -> None:
    """Print the machine, the date and ``name: value`` lines for ``extra``."""
    print(f"machine: {machine()}")
    print(f"date: {time.strftime('%Y-%m-%d %H:%M %Z')}")
    for name, value in extra.items():
        print(f"{name}: {value}")
    print(flush=True)


# --- scene variants ------------------------------------------------------------------------

def parse_shape(text: str) -> list[int]:
    """Grid shape from ``N`` (a cube of N^3 voxels) or ``NX,NY,NZ``."""
    parts = [int(p) for p in text.split(",")]
    if len(parts) == 1:
        parts *= 3
    if len(parts) != 3 or min(parts) < 1:
        raise argparse.ArgumentTypeError(f"--shape: give N or NX,NY,NZ (>= 1), got {text!r}")
    return parts


def parse_setting(text: str) -> tuple[str, object]:
    """``KEY=VALUE`` of ``--set``: a dotted scene key and a TOML value (a bare word is a
    string), e.g. ``solver.tolerance=1e-6`` or ``solver.method=orders``."""
    key, sep, raw = text.partition("=")
    if not sep or not key.strip():
        raise argparse.ArgumentTypeError(f"--set: give KEY=VALUE, got {text!r}")
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    return key.strip(), value


def add_scene_options(parser: argparse.ArgumentParser) -> None:
    """``--precision`` and ``--set``: changes to every scene of the run."""
    parser.add_argument("--precision", choices=("single", "double"),
                        help="sets [solver] precision (where the scene layer accepts it)")
    parser.add_argument("--set", dest="settings", type=parse_setting, action="append",
                        default=[], metavar="KEY=VALUE",
                        help="any scene value, e.g. solver.tolerance=1e-6 (repeatable); "
                        "applied with Scene.with_values")


def settings(args: argparse.Namespace) -> dict:
    """Dotted key -> value of ``--set`` and ``--precision``."""
    values = dict(args.settings)
    if args.precision is not None:
        values["solver.precision"] = args.precision
    return values


def prepare(data: dict, base_dir: Path | None, values: dict,
            parser: argparse.ArgumentParser) -> dict:
    """The scene ``data`` (TOML layout) with ``values`` set through ``Scene.with_values``.

    A case the scene layer refuses (a key it does not know, such as ``solver.precision`` before
    it exists, or a value out of range) ends the run through ``parser.error`` with the scene
    layer's message, before any case starts.
    """
    from solver import Scene, SceneError

    try:
        scene = Scene.from_dict(data, base_dir=base_dir)
        return scene.with_values(values).to_dict() if values else scene.to_dict()
    except SceneError as error:
        parser.error(f"the scene layer refuses this case: {error}")


def load_scene(path: Path, shape: list[int] | None = None, directions: int | None = None,
               bands: int | None = None) -> dict:
    """A scene file as a dict (TOML layout), with another grid shape, direction count and
    number of bands where given.

    Parameters
    ----------
    path : pathlib.Path
        TOML scene.
    shape : list of int, optional
        Voxels along x, y, z.
    directions : int, optional
        Number of discrete directions.
    bands : int, optional
        Number of contiguous bands spread over the scene's band range [nm].
    """
    from solver import Scene

    with open(path, "rb") as handle:
        data = tomllib.load(handle)
    if shape is not None:
        data["grid"] = {**data["grid"], "shape": list(shape)}
    if directions is not None:
        data["quadrature"] = {**data.get("quadrature", {}), "directions": directions}
    if bands is not None:
        spectrum = Scene.from_dict(data, base_dir=path.parent).spectrum
        lo, hi = float(spectrum.edges[0]), float(spectrum.edges[-1])
        width = (hi - lo) / bands
        data["spectrum"] = {"wavelengths": (lo + width * (np.arange(bands) + 0.5)).tolist(),
                            "width": width}
    return data


def warm_up(data: dict, base_dir: Path) -> None:
    """Compile (or load from the disk cache) every kernel a solve of this scene uses: solve it
    with its first two bands (so that paths taken for several bands at once run too) on at
    most 10^3 voxels (on its own grid when its objects need that)."""
    from solver import Scene, SceneError, solve

    spectrum = Scene.from_dict(data, base_dir=base_dir).spectrum
    tiny = dict(data)
    tiny["spectrum"] = {"wavelengths": spectrum.wavelengths[:2].tolist(),
                        "widths": spectrum.widths[:2].tolist()}
    tiny["grid"] = {**data["grid"], "shape": [min(n, 10) for n in data["grid"]["shape"]]}
    try:
        small = Scene.from_dict(tiny, base_dir=base_dir)
    except SceneError:
        tiny["grid"] = data["grid"]
        small = Scene.from_dict(tiny, base_dir=base_dir)
    solve(small)


# --- memory --------------------------------------------------------------------------------

def rss_mib() -> float:
    """Current resident memory of this process [MiB]."""
    with open("/proc/self/statm") as handle:
        pages = int(handle.read().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 2**20


def peak_rss_mib() -> float:
    """Peak resident memory of this process so far [MiB] (Linux gives ru_maxrss in KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


# --- the sweep clock -----------------------------------------------------------------------

def sweep_work(function, args: tuple, kwargs: dict) -> int:
    """Voxel.direction.band units one call of a sweep kernel does, from its arguments' shapes.

    The kernel writes one voxel-average radiance per voxel, direction and band it sweeps, so
    the work is the size of that output: the argument named ``psi``; failing that the volume
    source ``source``; failing that the largest floating-point argument of 4 or more
    dimensions.  A kernel that sweeps several bands in one call counts all of them; one that
    sweeps the directions ``first, first + stride, ...`` (one thread's share) counts those.
    """
    bound = dict(zip(inspect.signature(function).parameters, args, strict=False)) | kwargs
    size = 0
    for name in ("psi", "source"):
        value = bound.get(name)
        if isinstance(value, np.ndarray) and value.ndim >= 4:
            size = int(value.size)
            break
    else:
        fields = [v.size for v in bound.values()
                  if isinstance(v, np.ndarray) and v.ndim >= 4 and v.dtype.kind == "f"]
        size = int(max(fields, default=0))
    if "first" in bound and "stride" in bound and isinstance(bound.get("psi"), np.ndarray):
        n = bound["psi"].shape[0]
        return size * len(range(int(bound["first"]), n, int(bound["stride"]))) // max(n, 1)
    return size


def _union_seconds(spans: list) -> float:
    """Length of the union of time intervals ``(t0, t1)`` [s]: calls made side by side on
    several threads count once."""
    total, end = 0.0, -np.inf
    for t0, t1 in sorted(spans):
        if t1 > end:
            total += t1 - max(t0, end)
            end = t1
    return total


class SweepClock:
    """Times every call, made from Python, of a compiled (numba) kernel whose name starts with
    ``sweep``, while installed; the calls are those of the solve itself.

    The dispatcher class's ``__call__`` is wrapped for the duration, so the clock finds the
    kernels by name whatever module defines or imports them; calls made inside compiled code do
    not pass through it.  Work is counted by :func:`sweep_work`.

    Attributes
    ----------
    kernels : dict
        Kernel name -> {"calls", "spans" (start and end [s] of each call; calls run side by
        side on several threads count once: :meth:`figures` gives their "seconds"), "work"
        (voxel.direction.band units), "callers" (set of calling module names)}.
    """

    def __init__(self, prefix: str = SWEEP_PREFIX) -> None:
        self.prefix = prefix
        self.kernels: dict[str, dict] = {}
        self.lock = threading.Lock()

    @property
    def calls(self) -> int:
        return sum(k["calls"] for k in self.kernels.values())

    @property
    def seconds(self) -> float:
        return sum(_union_seconds(k["spans"]) for k in self.kernels.values())

    @property
    def work(self) -> int:
        return sum(k["work"] for k in self.kernels.values())

    def __enter__(self) -> SweepClock:
        from numba.core.dispatcher import Dispatcher

        self._class = Dispatcher
        self._saved = Dispatcher.__dict__.get("__call__")
        call = Dispatcher.__call__
        clock = self

        def timed(dispatcher, *args, **kwargs):
            name = dispatcher.py_func.__name__
            if not name.startswith(clock.prefix):
                return call(dispatcher, *args, **kwargs)
            t0 = time.perf_counter()
            out = call(dispatcher, *args, **kwargs)
            t1 = time.perf_counter()
            with clock.lock:
                record = clock.kernels.setdefault(
                    name, {"calls": 0, "work": 0, "callers": set(), "spans": []})
                # a kernel run on several threads at once is one call, its time the union
                bound = dict(zip(inspect.signature(dispatcher.py_func).parameters, args,
                                 strict=False))
                record["calls"] += int(bound.get("first", 0) == 0)
                record["spans"].append((t0, t1))
                record["work"] += sweep_work(dispatcher.py_func, args, kwargs)
            record["callers"].add(sys._getframe(1).f_globals.get("__name__", "?"))
            return out

        Dispatcher.__call__ = timed
        return self

    def __exit__(self, *exc) -> None:
        if self._saved is None:
            del self._class.__call__
        else:
            self._class.__call__ = self._saved

    def figures(self) -> dict:
        """Plain figures (picklable): per kernel and in total."""
        kernels = {name: {**{key: v for key, v in k.items() if key != "spans"},
                          "seconds": _union_seconds(k["spans"]),
                          "callers": sorted(k["callers"])}
                   for name, k in self.kernels.items()}
        return {"kernels": kernels, "calls": self.calls, "seconds": self.seconds,
                "work": self.work}


# --- fresh processes -----------------------------------------------------------------------

def _child(function, args: tuple, limit: int, results) -> None:
    if limit > 0:
        _, hard = resource.getrlimit(resource.RLIMIT_AS)
        resource.setrlimit(resource.RLIMIT_AS, (limit if hard < 0 else min(limit, hard), hard))
    t0 = time.perf_counter()
    try:
        results.put(function(*args))
    except Exception as error:  # reported in the case's row, so the other cases still run
        results.put({"error": f"{type(error).__name__}: {error}",
                     "error_after_s": time.perf_counter() - t0,
                     "traceback": traceback.format_exc(limit=-3)})


def run_isolated(function, *args, memory_limit: int = 0) -> dict:
    """``function(*args)`` (a dict of figures) in a fresh process, so its peak memory is its own.

    Parameters
    ----------
    function : callable
        Module-level function returning a picklable dict.
    memory_limit : int
        Address-space limit of that process (``RLIMIT_AS``) [bytes]; 0 for none.  A case that
        does not fit then fails with an allocation error (or the solver's own refusal) instead
        of pushing the shared machine into swap.

    Returns
    -------
    dict
        The function's figures, or ``{"error": message, ...}`` when it raised or its process
        died.
    """
    context = multiprocessing.get_context("spawn")
    results = context.Queue()
    process = context.Process(target=_child, args=(function, args, memory_limit, results))
    t0 = time.perf_counter()
    process.start()
    while True:
        try:
            figures = results.get(timeout=1.0)
            break
        except queue.Empty:
            if not process.is_alive():
                figures = {"error": f"process died (exit status {process.exitcode})",
                           "error_after_s": time.perf_counter() - t0}
                break
    process.join()
    return figures


def default_memory_limit() -> int:
    """90 % of the memory available now [bytes]: what a case may take on the shared machine."""
    return int(0.9 * available_bytes())


def add_memory_option(parser: argparse.ArgumentParser) -> None:
    """``--memory-limit GIB`` (address-space limit of each case's process)."""
    parser.add_argument("--memory-limit", type=float, metavar="GIB",
                        help="address-space limit of each case's process [GiB] (default: 90 %% "
                        "of the memory available when the case starts; 0: none)")


def memory_limit(args: argparse.Namespace) -> int:
    """The limit ``--memory-limit`` asks for, in [bytes] (read when a case starts)."""
    if args.memory_limit is None:
        return default_memory_limit()
    return int(args.memory_limit * 2**30)


# --- estimates -----------------------------------------------------------------------------

#: Sweeps per band of the turbid cube with GMRES to 1e-8 (13-16 measured).
SWEEPS_PER_BAND = 14


def prior_grind_ns(directions: int) -> float:
    """Whole-solve grind [ns per voxel.direction.band.sweep] at the speed of December 2026 on
    the 2-core machine: 35 ns at 74 directions, 47 ns at 302 (the dense N x N scattering
    source grows with N), extrapolated linearly in N."""
    return 31.0 + 0.053 * directions


#: Seconds a fresh case process takes before its solve: start, imports, compile warm-up.
STARTUP_S = 5.0


def estimate_seconds(cells: int, directions: int, bands: int, scale: float = 1.0) -> float:
    """Rough wall time of one ``solve()`` [s]: sweeps and iteration at :func:`prior_grind_ns`
    with :data:`SWEEPS_PER_BAND`, and ray casting at 45 us per voxel, times ``scale``
    (measured / estimated of an earlier case; 1 before any)."""
    work = cells * directions * bands * SWEEPS_PER_BAND
    return scale * (45e-6 * cells + 1e-9 * prior_grind_ns(directions) * work)


def nbands(data: dict, base_dir: Path) -> int:
    """Number of bands of a scene dict."""
    from solver import Scene

    return Scene.from_dict(data, base_dir=base_dir).spectrum.nbands


def duration(seconds: float) -> str:
    """``0.4 s``, ``12 s``, ``3.4 min`` or ``1.2 h``."""
    if seconds < 10:
        return f"{seconds:.1f} s"
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.1f} min"
    return f"{seconds / 3600:.1f} h"
