"""Band tasks: the batches of an elastic multi-band solve cut into tasks of their own, and
the one result of the whole solve gathered from them.

Without inelastic processes the bands of a scene do not depend on each other, and the
wavelength march (:mod:`solver.march`) solves them in batches of up to
:data:`solver.transport.iterate.SIMD_BANDS` bands.  :func:`plan` cuts the solve into tasks,
each a run of neighbouring batches, with the batch size and GMRES basis of the whole solve on
this machine, so that a task solves the very batches a whole solve would (the bands of a
batch iterate in lockstep: a batch of other bands would give other numbers).
:func:`solve_part` solves the batches of a task, anywhere, and returns its bands' tallies;
:func:`gather` puts the tasks' bands back into the :class:`~solver.result.Result` of the
whole solve.

What is and is not the whole solve's, bit for bit, with the same numba thread count (the
thread count orders the threaded sums):

* ``solver.method = "orders"``: every band (a batch starts from nothing either way).
* ``solver.method = "krylov"`` (the default): every band of the first task.  A whole solve
  starts every batch after the first from the solution of the batch before it (the last
  band's, rescaled), and so does a task, but for its own first batch: it cannot have that
  start without waiting for the task before it, so it starts cold, and its bands converge to
  the same stopping test from another start.  They and the later batches of the task (whose
  starts follow from them) differ from the whole solve's by about the tolerance times the
  band's power (measured at ``solver.tolerance = 1e-8``: every power tally within 2.3e-9 of
  the band's emitted power; a tally far smaller than that power can differ by a larger share
  of itself; README, "One run on several workers").  Fewer tasks keep more bands bit for bit
  and repeat the set-up and ray casting, which every task does, fewer times.

A scene with inelastic processes (fluorescence, Raman) hands each band's emission down to
every longer band, so no two of its bands are independent: :func:`plan` refuses it.
"""

from __future__ import annotations

import time
import warnings

import numpy as np

from solver.checkpoint import tally_arrays
from solver.grid import SnapWarning, snapped_objects
from solver.march import (
    BandPart,
    ConvergenceWarning,
    build_result,
    solve,
    solve_info,
)
from solver.memory import MemoryEstimate, check_memory, memory_limit
from solver.problem import Problem
from solver.result import Result
from solver.scene import Scene, SceneError
from solver.tally import SpectralTallies


def plan(scene: Scene, *, tasks: int | None = None, radiance: bool = False,
         limit=None) -> tuple[list[BandPart], MemoryEstimate]:
    """The band tasks of a scene, in increasing wavelength.

    Parameters
    ----------
    scene : Scene
    tasks : int, optional
        How many: the batches of the whole solve are shared out into this many runs of
        neighbouring batches, as even as can be (default, and at most: one per batch).
    radiance : bool
        The solve keeps the angular radiance (it counts in the memory that sizes the batches).
    limit : solver.memory.MemoryLimit, optional
        Memory of the whole solve (default :func:`solver.memory.memory_limit`).

    Returns
    -------
    list of BandPart
        The tasks.
    MemoryEstimate
        The whole solve's estimate, whose batch size and basis the tasks share.

    Raises
    ------
    SceneError
        When the scene has inelastic processes (``fluorescence``), or does not fit in memory.
    ValueError
        When ``tasks`` is below 1.
    """
    if tasks is not None and tasks < 1:
        raise ValueError(f"tasks: must be at least 1, got {tasks}")
    processes = scene.fluorescence.processes
    if processes:
        raise SceneError(
            f"fluorescence: the bands of a scene with inelastic processes ({', '.join(processes)}) "
            f"depend on every shorter band and cannot be solved apart; solve it without "
            f"--scheduler")
    memory = check_memory(scene, radiance=radiance,
                          limit=memory_limit() if limit is None else limit)
    firsts = list(range(0, scene.spectrum.nbands, memory.batch))
    count = len(firsts) if tasks is None else min(tasks, len(firsts))
    edges = [len(firsts) * k // count for k in range(count + 1)]
    parts = [BandPart(batch=memory.batch, restart=memory.restart,
                      batches=tuple(firsts[edges[k]:edges[k + 1]])) for k in range(count)]
    return parts, memory


def part_bands(part: BandPart, nbands: int) -> list[int]:
    """The bands a task solves, in increasing wavelength."""
    return [band for first in part.batches
            for band in range(first, min(nbands, first + part.batch))]


def solve_part(scene: Scene, part: BandPart, *, radiance: bool = False) -> dict:
    """Solve the batches of one task; runs where the task runs.

    Parameters
    ----------
    scene : Scene
    part : BandPart
        A task of :func:`plan`.
    radiance : bool
        Keep the angular radiance and source.

    Returns
    -------
    dict
        ``bands`` (the bands solved; their convergence and snapping warnings are left to
        :func:`gather`), ``arrays`` (tally name -> its (bands, ...) slice of those bands,
        the names :func:`solver.checkpoint.tally_arrays` gives the tallies), ``records`` (their
        entries of ``info["bands"]``), ``rays`` and ``timings`` (phase -> [s]).
    """
    with warnings.catch_warnings():
        # gather warns once for the whole solve
        warnings.simplefilter("ignore", ConvergenceWarning)
        warnings.simplefilter("ignore", SnapWarning)
        result = solve(scene, radiance=radiance, part=part)
    bands = part_bands(part, scene.spectrum.nbands)
    arrays = {name: value[bands] for name, value in tally_arrays(result).items()}
    # the tallies' in_air arrays reach the Result as lists in its info, null for NaN
    for name, values in result.info.get("sea_surface", {}).items():
        if name != "units":
            values = np.array([np.nan if v is None else v for v in values], dtype=float)
            arrays[f"in_air/{name}"] = values[bands]
    return {"bands": bands, "arrays": arrays, "records": result.info["bands"],
            "rays": result.info["rays"], "timings": result.info["timings"]}


def gather(scene: Scene, parts: list[dict], memory: MemoryEstimate, *,
           radiance: bool = False, seconds: float | None = None) -> Result:
    """The result of the whole solve from the results of its tasks.

    Parameters
    ----------
    scene : Scene
    parts : list of dict
        :func:`solve_part` of every task of :func:`plan`, in any order.
    memory : MemoryEstimate
        The whole solve's, from :func:`plan`.
    radiance : bool
        The tasks kept the angular radiance.
    seconds : float, optional
        Wall time of the distributed solve [s] (``info["timings"]["total_s"]``; default: the
        time this gathering takes).

    Returns
    -------
    Result
        As :func:`solver.solve` gives it; ``info["timings"]`` holds ``total_s`` and the sum
        over the tasks of each of their phases (``tasks_<phase>``).

    Raises
    ------
    ValueError
        When the parts do not hold every band once.
    """
    t0 = time.perf_counter()
    scene = scene.for_solve(radiance)
    problem = Problem.from_scene(scene)
    nb = problem.nbands
    solved = sorted(band for p in parts for band in p["bands"])
    if solved != list(range(nb)):
        raise ValueError(f"parts: they hold bands {solved}, not each of the {nb} bands once")
    notes = snapped_objects(scene, problem.geometry)
    for note in notes:
        warnings.warn(note, SnapWarning, stacklevel=2)
    tallies = SpectralTallies(problem, radiance=radiance)
    targets = tally_arrays(tallies)
    records: dict[int, dict] = {}
    timings: dict[str, float] = {}
    for p in parts:
        for name, target in targets.items():
            target[p["bands"]] = p["arrays"][name]
        records.update(zip(p["bands"], p["records"], strict=True))
        for phase, value in p["timings"].items():
            timings[f"tasks_{phase}"] = timings.get(f"tasks_{phase}", 0.0) + value
    timings["total_s"] = time.perf_counter() - t0 if seconds is None else seconds
    info = solve_info(problem, [records[band] for band in range(nb)], {},
                      thin=scene.solve_thin_voxels(), rays=parts[0]["rays"],
                      timings=timings, memory=memory, notes=notes)
    in_air = tallies.in_air_info()
    if in_air is not None:
        info["sea_surface"] = in_air
    return build_result(problem, tallies, info)

