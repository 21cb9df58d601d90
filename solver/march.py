"""The wavelength march: every band in increasing wavelength, inelastic power handed down.

Bands are solved in increasing wavelength (the seed paper's Figure 2).  Without inelastic
processes the bands are independent; with them each band starts from the inelastic emission
handed down by all shorter bands (isotropic, with a second-moment term for Raman re-emission
under its phase function).  The band-independent set-up is a
:class:`solver.problem.Problem`, one band's transport problem comes from
:mod:`solver.transport.firstcollision`, and its tallies from :mod:`solver.tally`.
"""

from __future__ import annotations

import time
import warnings
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np
from threadpoolctl import threadpool_limits

from solver.checkpoint import Checkpoints, Resumed
from solver.error import estimate_errors
from solver.grid import SnapWarning, snapped_objects
from solver.losses import check_losses
from solver.memory import check_memory, memory_limit
from solver.problem import Problem
from solver.result import Result
from solver.scene import Scene
from solver.tally import SpectralTallies, balance_row, medium_tally, surface_tally
from solver.transport.firstcollision import (
    FOUR_PI,
    band_problem,
    first_collision_source,
    quadrupole_source,
    scattering_kernels,
    second_moments,
    surface_emission,
    uncollided_fraction,
)
from solver.transport.iterate import (
    BandSolution,
    Workspace,
    solve_bands,
)
from solver.transport.uncollided import Uncollided, cast_uncollided
from solver.waterleaving import WaterLeaving


class ConvergenceWarning(UserWarning):
    """Some bands ran out of sweeps (``solver.max_iterations``) before meeting the tolerance:
    their tallies hold the last iterate and the balance residual shows what is missing
    (``info["converged"]`` is False, and each entry of ``info["bands"]`` says ``converged``,
    ``iterations`` and ``residual``)."""


@dataclass(frozen=True)
class BandPart:
    """Some batches of a solve's bands, solved on their own (:mod:`solver.bandtasks`).

    Attributes
    ----------
    batch : int
        Bands per batch, the whole solve's (:attr:`solver.memory.MemoryEstimate.batch`).
    restart : int
        GMRES basis size, the whole solve's (:attr:`solver.memory.MemoryEstimate.restart`).
    batches : tuple of int
        First band of each batch to solve, in increasing wavelength.
    """

    batch: int
    restart: int
    batches: tuple[int, ...]


def solve(scene: Scene, *, radiance: bool = False, progress=None,
          error_estimate: bool = False, checkpoint=None, resume: bool = False,
          part: BandPart | None = None) -> Result:
    """Solve a scene.

    Parameters
    ----------
    scene : Scene
        Validated scene (:meth:`Scene.from_toml` or :meth:`Scene.from_dict`).
    radiance : bool
        Keep the collided radiance and the source per direction (large: bands x N x voxels).
    progress : callable, optional
        Called as ``progress(done, total, text)`` as bands finish.
    error_estimate : bool
        Also solve with the next smaller direction set and on a grid of half the voxels per axis,
        and estimate the discretisation error of the face totals and absorbed powers from the
        differences (:mod:`solver.error`): balance columns ``error_<quantity>`` [W] and
        ``info["error_estimate"]``.
    checkpoint : str or pathlib.Path, optional
        Folder for per-batch checkpoints of a multi-band solve (:mod:`solver.checkpoint`):
        after every batch of bands its tallies and the state the later bands start from.
    resume : bool
        Continue from the checkpoint in ``checkpoint`` (when it holds one of this scene): the
        finished bands are read back, the others solved, and the result is the one an
        uninterrupted solve gives (bit for bit on the same machine and thread count).
    part : BandPart, optional
        Solve only these batches, cut as ``part`` says (every other band's tallies stay zero
        and its record is left out of ``info["bands"]``); an elastic scene only, without
        ``error_estimate`` or ``checkpoint``.  The first of them starts cold, the others from
        the batch solved before them, as in a whole solve.

    Returns
    -------
    Result
        ``info["converged"]`` tells whether every band met the tolerance; a solve that leaves
        some band short warns (:class:`ConvergenceWarning`).

    Raises
    ------
    SceneError
        When the scene does not fit in memory, or is closed and lossless in some band (no
        vacuum face, no absorption, every surface of reflectance 1: no steady solution).
    ValueError
        When ``part`` comes with ``error_estimate`` or ``checkpoint``, or with a scene of
        inelastic processes (their bands depend on every shorter band).
    """
    if part is not None and (error_estimate or checkpoint is not None):
        raise ValueError("part: a part of the bands is solved without error_estimate and "
                         "checkpoint")
    # The sweeps run on numba's threads; BLAS threads on top of them only contend (the
    # scattering source asks for its own, between sweeps).
    with threadpool_limits(limits=1, user_api="blas"), _base_pages():
        scene = scene.for_solve(radiance)
        thin = scene.solve_thin_voxels()
        result = _march(scene, radiance=radiance, progress=progress, checkpoint=checkpoint,
                        resume=resume, part=part, thin=thin)
        if error_estimate:
            if progress is not None:
                progress(result.nbands, result.nbands, "error estimate: coarser solves")
            # the coarser solves take the fine one's closure, so that they differ in size only
            estimate_errors(scene, result, lambda coarse: _march(coarse, radiance=False,
                                                                 progress=None, thin=thin))
        return result


@contextmanager
def _base_pages():
    """Large arrays on base pages while solving.

    NumPy asks for transparent huge pages for large arrays; a fresh huge page is zeroed whole
    on first touch, from memory the process has not used before.  The batched solve writes
    most of its large buffers only a few times, so that first touch dominates: measured on a
    2-core virtual machine, the sweeps into fresh GMRES basis vectors ran at 11 ns per
    voxel.direction.band on huge pages and at 5 ns on base pages.
    """
    # a private NumPy switch (numpy.core in NumPy 1, numpy._core in NumPy 2); without it the
    # solve runs as it is, only slower on such machines
    core = getattr(np, "_core", None) or getattr(np, "core", None)
    toggle = getattr(getattr(core, "multiarray", None), "_set_madvise_hugepage", None)
    if toggle is None:
        yield
        return
    previous = toggle(False)
    try:
        yield
    finally:
        toggle(previous)


@dataclass
class _Handover:
    """What the inelastic processes do with one band's light, per voxel in [W].

    ``emission`` is re-emitted into the band (handed down plus in-band), ``out`` leaves it for
    longer wavelengths (on or beyond the bands), ``raman`` is removed by Raman scattering;
    ``lost`` [W] is the part of ``out`` that no band receives.
    """

    emission: np.ndarray
    out: np.ndarray
    raman: np.ndarray
    lost: float


class _InelasticMarch:
    """The power each band's inelastic processes hand to longer bands, and their record."""

    def __init__(self, problem: Problem):
        self.inelastic = problem.inelastic
        nb = problem.nbands
        # power per voxel re-emitted into each band by the inelastic processes of shorter bands
        self.handed = np.zeros((nb, *problem.geometry.shape))
        # and, for anisotropic re-emission, its second-moment term (6 components) [W]
        self.quadrupole = (np.zeros((nb, 6, *problem.geometry.shape))
                           if self.inelastic.anisotropic else None)
        self.info = {name: {"excited_W": np.zeros(nb), "emitted_W": np.zeros((nb, nb)),
                            "same_band_W": np.zeros(nb), "lost_W": np.zeros(nb)}
                     for name in self.inelastic.names}

    def hand_down(self, band: int, path: np.ndarray,
                  moments: np.ndarray | None = None) -> _Handover:
        """Excite every process with the band's track integral ``path`` (nx, ny, nz) [W m] and
        hand what it re-emits at longer wavelengths down to those bands; an anisotropic
        process also hands down the term of the band's second moments ``moments``
        (6, nx, ny, nz) [W m] (:func:`~solver.transport.firstcollision.second_moments`)."""
        inel = self.inelastic
        out = np.zeros(path.shape)
        in_band = np.zeros(path.shape)
        lost = 0.0
        for name, k, table, c in zip(inel.names, inel.fields, inel.tables, inel.quadrupole,
                                     strict=True):
            excited = k[band] * path
            excited_total = excited.sum()
            energy = table.energy[band, band + 1:, None, None, None]
            self.handed[band + 1:] += energy * excited[None]
            if c:
                self.quadrupole[band + 1:] += (energy[:, None] * c) * (k[band] * moments)[None]
            same = excited * table.in_band[band]
            in_band += same
            out += excited * table.energy_yield[band]
            record = self.info[name]
            record["excited_W"][band] = excited_total
            record["emitted_W"][band] = table.energy[band] * excited_total
            record["same_band_W"][band] = same.sum()
            record["lost_W"][band] = table.lost[band] * excited_total
            lost += table.lost[band] * excited_total
        return _Handover(emission=self.handed[band] + in_band, out=out,
                         raman=inel.raman_field[band] * path, lost=lost)


def _band_setup(problem: Problem, unc: Uncollided, kernels: list, band: int,
                handed: np.ndarray, quadrupole: np.ndarray | None = None):
    """One band's transport problem, the power objects reflect out of the box, the uncollided
    track integral and the norm of the band's first-collision source (``quadrupole``: the
    second-moment term of anisotropic emission handed down, (6, nx, ny, nz) [W])."""
    face_emission, obj_emission, leaving = surface_emission(problem, unc, band)
    unc_fraction = uncollided_fraction(problem, unc, band)
    first = first_collision_source(problem, unc, band, kernels)
    # inelastic sources: handed down, and in-band re-emission of uncollided light
    same_band = problem.inelastic.same_band_components(band)
    volume_emission = handed + sum(k * unc_fraction for k, _ in same_band)
    first += (volume_emission / (FOUR_PI * problem.geometry.cell_volume))[None]
    # the anisotropic parts: handed down, and of the uncollided light re-emitted in the band
    in_band = [(k, c) for (k, _), c in zip(same_band, problem.inelastic.quadrupole, strict=True)
               if c and np.any(k)]
    if in_band:
        moments = second_moments(problem, unc, None, band)
        own = sum(c * k * moments for k, c in in_band)
        quadrupole = own if quadrupole is None else quadrupole + own
    if quadrupole is not None and np.any(quadrupole):
        first += quadrupole_source(problem, quadrupole)
    bp = band_problem(problem, band, first, face_emission, obj_emission, same_band)
    return bp, leaving, unc_fraction, float(np.linalg.norm(bp.first_source))


def _batches(problem: Problem, size: int) -> list:
    """The bands of each batch of ``size`` bands (the memory estimate's), in increasing
    wavelength.

    Without inelastic processes the bands are independent and share a batch (as many as fit
    in memory); with them each band needs the emission of every shorter band, so each band is
    a batch of its own.
    """
    nb = problem.nbands
    if problem.inelastic.names:
        size = 1
    return [list(range(start, min(nb, start + size))) for start in range(0, nb, size)]


def _guess(previous, src_norms: list):
    """Starting states of a batch from the last band solved before it (neighbouring bands
    have similar optics: its solution, rescaled by the ratio of source norms), or None."""
    if previous is None or previous[1] <= 0:
        return None
    return np.stack([previous[0] * (s / previous[1]) for s in src_norms], axis=-1)


def _band_record(sol: BandSolution, wavelength: float) -> dict:
    return {"wavelength_nm": wavelength, "converged": sol.converged,
            "iterations": sol.iterations, "residual": sol.residual,
            "sweeps": sol.iterations, "history": sol.history,
            "order_power_W": sol.order_power, "seconds": sol.seconds,
            "acceleration": sol.acceleration, "fixed_up": sol.fixed_up,
            "diamond": sol.diamond}


def _march(scene: Scene, *, radiance: bool, progress, checkpoint=None,
           resume: bool = False, part: BandPart | None = None, thin: str = "exponential"
           ) -> Result:
    t_start = time.perf_counter()
    timings: dict[str, float] = {}
    # refuse a scene that cannot fit before anything large is allocated
    # one reading of the limit, so the batches are those the estimate was checked with
    limit = memory_limit()
    memory = check_memory(scene, radiance=radiance, limit=limit)
    problem = Problem.from_scene(scene)
    if part is not None and problem.inelastic.names:
        raise ValueError(f"part: the bands of a scene with inelastic processes "
                         f"({', '.join(problem.inelastic.names)}) depend on every shorter band "
                         f"and are solved together")
    check_losses(problem)
    notes = snapped_objects(scene, problem.geometry)
    for note in notes:
        warnings.warn(note, SnapWarning, stacklevel=3)
    nb = problem.nbands
    opts = scene.solver
    timings["setup_s"] = time.perf_counter() - t_start
    if progress is not None:
        progress(0, nb, "uncollided light")
    t0 = time.perf_counter()
    unc = cast_uncollided(problem.geometry, scene.sources, problem.sigma_t_uncollided,
                          problem.periodic, rays=opts.rays,
                          beam_rays_per_pixel=opts.beam_rays_per_pixel)
    kernels = scattering_kernels(problem, unc)
    timings["uncollided_s"] = time.perf_counter() - t0

    tallies = SpectralTallies(problem, radiance=radiance)
    optics, nadir = None, None
    if scene.boundary["z+"].type == "sea_surface":
        optics = problem.saved_optics()
        nadir = WaterLeaving.for_problem(problem, optics)
    inelastic = _InelasticMarch(problem)
    bands = []
    previous = None
    workspace = Workspace()
    checkpoints = (Checkpoints(checkpoint, scene, radiance)
                   if checkpoint is not None and nb > 1 else None)
    state = checkpoints.resumable() if checkpoints is not None and resume else None
    if state is not None:
        # the batches and basis of the interrupted solve, so every band sees the same inputs
        bands, previous = checkpoints.restore(state, tallies, inelastic.handed, inelastic.info,
                                              inelastic.quadrupole)
    elif checkpoints is not None:
        state = Resumed(batch=memory.batch, restart=memory.restart)
        checkpoints.start(state.batch, state.restart)
    done = 0 if state is None else state.done
    batch_size, restart = (memory.batch, memory.restart) if state is None else (state.batch,
                                                                                state.restart)
    if part is not None:
        batch_size, restart = part.batch, part.restart
    for batch in _batches(problem, batch_size):
        if batch[0] < done or (part is not None and batch[0] not in part.batches):
            continue
        setups = [_band_setup(problem, unc, kernels, band, inelastic.handed[band],
                              None if inelastic.quadrupole is None
                              else inelastic.quadrupole[band])
                  for band in batch]
        solutions = solve_bands([s[0] for s in setups], method=opts.method,
                                tolerance=opts.tolerance, max_iterations=opts.max_iterations,
                                scheme=opts.scheme, precision=opts.precision,
                                acceleration=opts.acceleration,
                                guess=_guess(previous, [s[3] for s in setups]),
                                workspace=workspace, restart=restart,
                                thin_diamond=thin == "diamond")
        # the workspace's arrays are the next batch's: keep a copy of the last state
        previous = (solutions[-1].state.copy(), setups[-1][3])
        for band, (_, leaving, unc_fraction, _), sol in zip(batch, setups, solutions,
                                                            strict=True):
            medium = medium_tally(problem, unc, sol, band, unc_fraction)
            moments = (second_moments(problem, unc, sol.psi, band)
                       if inelastic.quadrupole is not None else None)
            handover = inelastic.hand_down(band, medium.path, moments)
            surfaces = surface_tally(problem, unc, sol, band, leaving)
            tallies.record(band, sol, medium, surfaces,
                           heat=medium.absorbed + handover.raman - handover.out,
                           inelastic_emission=handover.emission)
            if nadir is not None:
                tallies.record_water_leaving(band, nadir.band(band, sol.psi, tallies,
                                                              handover.emission))
            balance_row(tallies.balance, band, emitted=unc.emitted[band], medium=medium,
                        surfaces=surfaces, inelastic_in=handover.emission.sum(),
                        inelastic_out=handover.out.sum(), raman_out=handover.raman.sum(),
                        inelastic_lost=handover.lost)
            wavelength = float(scene.spectrum.wavelengths[band])
            bands.append(_band_record(sol, wavelength))
            if progress is not None:
                progress(band + 1, nb, f"{wavelength:g} nm")
        if checkpoints is not None:
            checkpoints.save(state, batch, tallies, bands[-len(batch):], inelastic.handed,
                             inelastic.info, previous, inelastic.quadrupole)
    timings["total_s"] = time.perf_counter() - t_start
    info = solve_info(problem, bands, inelastic.info, thin=thin, rays=unc.rays, timings=timings,
                      memory=memory, notes=notes, resumed=done)
    in_air = tallies.in_air_info()
    if in_air is not None:
        info["sea_surface"] = in_air
    return build_result(problem, tallies, info, optics=optics)


def solve_info(problem: Problem, bands: list[dict], inelastic_info: dict, *, thin: str,
               rays: int, timings: dict, memory, notes: list, resumed: int = 0) -> dict:
    """``Result.info`` of a solve, with a :class:`ConvergenceWarning` when some band is short.

    Parameters
    ----------
    problem : Problem
    bands : list of dict
        The band records, in increasing wavelength.
    inelastic_info : dict
        Process -> its record of excited, emitted and lost power [W].
    thin : str
        The thin voxels' closure the solve took (:meth:`Scene.solve_thin_voxels`).
    rays : int
        Rays of the uncollided cast.
    timings : dict
        Phase -> wall time [s].
    memory : solver.memory.MemoryEstimate
    notes : list of str
        The snapping notes of the scene's objects.
    resumed : int
        Bands read back from a checkpoint.

    Returns
    -------
    dict
        ``converged``, ``resumed_bands``, the solver options, ``quadrature``, ``peak``,
        ``directions``, ``rays``, ``cells``, ``bands``, ``inelastic``, ``timings``, ``memory``
        and ``warnings``.
    """
    opts = problem.scene.solver
    short = [b for b in bands if not b["converged"]]
    if short:
        worst = max(short, key=lambda b: b["residual"])
        warnings.warn(
            f"{len(short)} of {problem.nbands} bands did not converge within "
            f"solver.max_iterations = {opts.max_iterations} (tolerance {opts.tolerance:g}; "
            f"worst: {worst['wavelength_nm']:g} nm, residual {worst['residual']:.3g} after "
            f"{worst['iterations']} sweeps): raise solver.max_iterations or loosen "
            f"solver.tolerance", ConvergenceWarning, stacklevel=4)
    return {
        "converged": not short,
        "resumed_bands": resumed,
        "method": opts.method,
        "scheme": opts.scheme,
        "thin_voxels": thin,
        "precision": opts.precision,
        "acceleration": opts.acceleration,
        "tolerance": opts.tolerance,
        "quadrature": problem.direction_set.name,
        "peak": problem.peak.describe(),
        "directions": len(problem.weights),
        "rays": rays,
        "cells": int(np.prod(problem.geometry.shape)),
        "bands": bands,
        "inelastic": {name: {k: v.tolist() for k, v in d.items()}
                      for name, d in inelastic_info.items()},
        "timings": timings,
        "memory": memory.as_info(),
        "warnings": notes,
    }


def build_result(problem: Problem, tallies: SpectralTallies, info: dict, *,
                 optics: dict | None = None) -> Result:
    """The :class:`Result` of a solve's tallies and its ``info`` (``optics``: the problem's
    :meth:`~solver.problem.Problem.saved_optics`, when already built)."""
    scene, g = problem.scene, problem.geometry
    return Result(
        wavelengths=scene.spectrum.wavelengths.copy(),
        band_widths=scene.spectrum.widths.copy(),
        spacing=g.spacing.copy(),
        absorbed=tallies.absorbed,
        heat=tallies.heat,
        scattered=tallies.scattered,
        inelastic_emission=tallies.inelastic_emission,
        scalar_irradiance=tallies.scalar_irradiance,
        escaped=tallies.escaped,
        boundary_irradiance=tallies.boundary_irradiance,
        boundary_reflected=tallies.boundary_reflected,
        surface_absorbed=tallies.surface_absorbed,
        surface_irradiance=tallies.surface_irradiance,
        surface_origin=tallies.surface_origin,
        balance=tallies.balance,
        a=problem.absorption,
        b=sum(problem.scattering),
        chlorophyll=np.broadcast_to(problem.optics.chlorophyll, g.shape).astype(float),
        material=g.material.copy(),
        directions=problem.directions.copy(),
        weights=problem.weights.copy(),
        radiance=tallies.radiance,
        source=tallies.source,
        scene_toml=scene.to_toml(),
        optics=problem.saved_optics() if optics is None else optics,
        info=info,
    )
