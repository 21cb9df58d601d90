"""A batch of bands: its collided radiance by orders of scattering or GMRES, and its memory.

The operator of a batch (:class:`~solver.transport.operator.TransportOperator`) maps the
collided state ``x`` of every band to ``K x + f``.  Orders of scattering iterate
``x_{n+1} = K x_n + f`` (each step one more order); ``krylov`` solves ``(I - K) x = f`` with
GMRES, every band in lockstep (:mod:`solver.transport.krylov`).

Precision: in ``double`` every sweep and the Krylov basis are float64.  In ``single`` the sweeps
and the basis are float32 and the solve is a mixed-precision refinement: the residual
``r = K x + f - x`` is swept in float64, the correction ``(I - K) d = r`` is solved in float32 to
:data:`SINGLE_FLOOR` relative, and ``x += d`` accumulates in float64, until the float64 residual
meets the tolerance.  The last sweep of either is a float64 sweep of the solution's own source,
so the tallies close the energy balance as the double path does.
"""

from __future__ import annotations

import os
import time
from functools import partial

import numpy as np

from solver.transport.dsa import DiffusionPreconditioner, mean_cosine, precondition
from solver.transport.krylov import (
    add_scaled,
    difference_norms,
    gmres,
    norms,
    scaled_difference,
)
from solver.transport.operator import (
    BandProblem,
    TransportOperator,
    Workspace,
    entering_norms,
    object_pair_count,
)

__all__ = ["ACCELERATIONS", "BandProblem", "BandSolution", "BatchSolution", "MAX_RESTART",
           "MIN_RESTART", "PRECISIONS", "Workspace", "diffusion_preconditioners", "entering_norms",
           "krylov_restart", "object_pair_count", "restart_that_fits", "solve_bands",
           "transport_memory_bytes"]

#: Working floating type of the sweeps and the Krylov basis per ``solver.precision``.
PRECISIONS = {"single": np.float32, "double": np.float64}
#: Preconditioners of the Krylov solve per ``solver.acceleration`` (``auto``: ``dsa`` for a
#: diffusive batch, :func:`diffusive`, else ``none``).
ACCELERATIONS = ("auto", "none", "dsa")
#: ``auto`` turns DSA on when a band's medium is at least this many transport mean free paths
#: across the box's shortest side (median voxel) ...
DIFFUSIVE_DEPTH = 10.0
#: ... and scatters at least this share of what it takes out (median voxel).
DIFFUSIVE_ALBEDO = 0.9
#: Relative residual a float32 correction solve is asked for (float32 sweeps carry ~1e-7).
SINGLE_FLOOR = 1e-5
#: Diamond: sweeps of a converged x that may still lower weights before the solve stops (an
#: iterate is exact only to the tolerance, so a voxel whose source it makes slightly negative
#: can keep lowering its weights without end).
FIX_RESWEEPS = 2
#: Diamond: detecting sweeps that may lower weights in one GMRES solve; after them the weights
#: stay as they are and the solve converges the linear system they make (a bound, should
#: rounds keep lowering weights a step at a time; measured: at most 9 rounds).
FIX_ROUNDS = 16
#: Share of the tolerance the last float32 correction aims at.
SINGLE_AIM = 0.1
#: Bands per SIMD vector of the single-precision band loop (8 float32 lanes): the largest
#: batch.
SIMD_BANDS = 8
#: Largest GMRES basis; fewer vectors are kept when memory is short.
MAX_RESTART = 20
#: Smallest GMRES basis a solve is given when memory is short (below it restarts lose the
#: convergence of the Krylov space; ``orders`` keeps one vector).
MIN_RESTART = 5
#: Share of the available memory the GMRES basis may take.
BASIS_MEMORY_SHARE = 0.4


class BatchSolution:
    """The converged collided radiance of a batch of bands and its tallies, computed once.

    Parameters
    ----------
    operator : TransportOperator
    state : numpy.ndarray
        (unknowns, bands) float64: the final sweep, ``K x + f``.
    previous : numpy.ndarray
        (unknowns, bands) float64: the ``x`` whose source produced ``state``.
    """

    def __init__(self, operator: TransportOperator, state: np.ndarray, previous: np.ndarray):
        self.operator = operator
        self.state = state
        self.previous = previous
        self._cache: dict = {}

    def _get(self, key, compute):
        if key not in self._cache:
            self._cache[key] = compute()
        return self._cache[key]

    def scalar_irradiance(self) -> np.ndarray:
        """(nx, ny, nz, bands) collided scalar irradiance in [W m^-2]."""
        return self._get("phi", lambda: self.operator.scalar_irradiance(self.state))

    def face_irradiance(self, face: int) -> np.ndarray:
        """(n1, n2, bands) collided plane irradiance at box face ``face``, [W m^-2]."""
        return self._get(("face", face), lambda: self.operator.face_irradiance(self.state, face))

    def object_irradiance(self) -> np.ndarray:
        """(6, nx, ny, nz, bands) collided irradiance on object faces, [W m^-2]."""
        return self._get("obj", lambda: self.operator.object_irradiance(self.state))

    def source(self) -> np.ndarray:
        """(N, nx, ny, nz, bands) the volume source that produced the state, [W m^-3 sr^-1]."""
        return self._get("source", lambda: self.operator.scattering_source(self.previous)
                         + self.operator.first_source)


class BandSolution:
    """Converged collided radiance of one band (a view into its batch) with its record.

    Attributes
    ----------
    state : numpy.ndarray
        Collided state ``x`` of the band (unknowns,), float64.
    psi : numpy.ndarray
        (N, nx, ny, nz) voxel-average collided radiance, [W m^-2 sr^-1] (a view into state).
    source : numpy.ndarray
        (N, nx, ny, nz) the volume source that produced ``psi`` (scattering of the previous
        iterate plus the first-collision source), [W m^-3 sr^-1]; computed on first use.
    iterations : int
        Sweeps (operator applications) the band took part in.
    history : list of float
        Per iteration: relative size of the update (orders) or GMRES residual (krylov).
    order_power : list of float
        Orders only: power removed from each scattering order by extinction, [W].
    seconds : float
        Wall time of the batch, shared equally by its bands.
    acceleration : str
        The preconditioner the solve used (``"none"`` or ``"dsa"``; ``auto`` resolved).
    fixed_up : float
        ``diamond`` only: share of the voxel-directions of the batch whose weights the
        set-to-zero fix-up lowered, in [0, 1].
    diamond : float
        Share of the voxels that took diamond difference (the others the exponential or the
        step closure), in [0, 1].
    converged : bool
        The band met its stopping test within the sweep budget (a band without light does).
    residual : float
        The measure the stopping test compared with the tolerance, at the end: for orders the
        estimated remainder of the series relative to the solution, for krylov the residual
        ``|K x + f - x|`` relative to ``|f|`` (0 for a band without light).
    """

    def __init__(self, batch: BatchSolution, band: int, iterations: int, history: list,
                 order_power: list, seconds: float, acceleration: str = "none",
                 fixed_up: float = 0.0, diamond: float = 0.0, converged: bool = True,
                 residual: float = 0.0):
        self.batch = batch
        self.converged = converged
        self.residual = residual
        self.acceleration = acceleration
        self.fixed_up = fixed_up
        self.diamond = diamond
        self.band = band
        self.state = batch.state[:, band]
        self.psi = batch.operator.split(batch.state)["psi"][..., band]
        self.iterations = iterations
        self.history = history
        self.order_power = order_power
        self.seconds = seconds

    @property
    def source(self) -> np.ndarray:
        return self.batch.source()[..., self.band]

    def scalar_irradiance(self) -> np.ndarray:
        """Collided scalar irradiance sum_m w_m psi_m, (nx, ny, nz), in [W m^-2]."""
        return self.batch.scalar_irradiance()[..., self.band]

    def face_irradiance(self, face: int) -> np.ndarray:
        """Plane irradiance of the collided light arriving at domain face ``face`` (``FACES``
        order) from inside, (n1, n2), in [W m^-2]."""
        return self.batch.face_irradiance(face)[..., self.band]

    def object_irradiance(self) -> np.ndarray:
        """Irradiance of the collided light arriving on each face of each object voxel,
        (6, nx, ny, nz), in [W m^-2] (zero where no object face is)."""
        return self.batch.object_irradiance()[..., self.band]


def krylov_restart(unknowns: int, bytes_per_unknown: int = 8) -> int:
    """GMRES basis size for ``unknowns`` unknowns of ``bytes_per_unknown`` bytes that fits in
    the available memory.

    Raises
    ------
    MemoryError
        When not even a small basis fits; the message suggests ``method = "orders"``, which
        keeps three vectors.
    """
    try:
        available = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return MAX_RESTART
    fits = int(BASIS_MEMORY_SHARE * available // (bytes_per_unknown * unknowns)) - 1
    if fits < 5:
        raise MemoryError(
            f"solver.method: a GMRES basis of {unknowns} unknowns does not fit in the "
            f"{available / 2**30:.1f} GiB available; use method = \"orders\" or a coarser grid "
            "or fewer directions"
        )
    return min(MAX_RESTART, fits)


def band_unknowns(shape, directions: int, object_pairs: int) -> int:
    """Unknowns of one band's state: voxel averages, box outflows and object outflows."""
    nx, ny, nz = shape
    return directions * (nx * ny * nz + ny * nz + nx * nz + nx * ny + object_pairs)


def transport_memory_bytes(cells: int, directions: int, bands: int, object_pairs: int,
                           method: str, precision: str, restart: int = MAX_RESTART,
                           classes: int | None = None) -> int:
    """Peak bytes of one batch's transport solve: operator, iterates and Krylov basis.

    With ``U = directions x (cells + 3 cells^(2/3) + object_pairs)`` unknowns per band (the
    box faces taken as those of a cube), ``w`` the bytes of the working type (4 single, 8
    double) and ``B = bands``, the batch holds, in [bytes]:

    - the band problems it is stacked from and the operator: first-collision sources
      ``2 x 8 N C B`` (per band, and stacked; ``8 N C`` for a batch of one band), inverse
      exponential weights ``4 x 3 K C B`` (``K`` distinct direction cosines, ~ N / 8 + 2
      when not given), the coefficients ``8 (2 + components) C B``, the diamond fix-up
      codes ``2 x 3 N C B``;
    - float64 iterates: ``x`` and its sweep (``2 x 8 U B``; the sweep of the first-collision
      source ``f`` is built in the buffer of the sweep and not kept), the float64 scattering
      source of a residual sweep (``8 N C B``);
    - the working type: the source and the state of one sweep (``2 w U B``), and for
      ``krylov`` the basis ``(restart + 1) w U B``, the residual and the correction
      (``2 w U B``), or for ``orders`` one order (``w U B``).

    Parameters
    ----------
    cells : int
        Voxels of the grid.
    directions : int
        N.
    bands : int
        Bands in the batch.
    object_pairs : int
        Medium voxel faces that look at an object voxel.
    method : str
        ``"orders"`` or ``"krylov"``.
    precision : str
        ``"single"`` or ``"double"``.
    restart : int
        GMRES basis size.
    classes : int, optional
        Distinct |cos| of the direction set (K).
    """
    w = np.dtype(PRECISIONS[precision]).itemsize
    side = cells ** (1.0 / 3.0)
    u = directions * (cells + 3.0 * side * side + object_pairs)
    k = directions / 8.0 + 2.0 if classes is None else classes
    # a batch of one band sweeps its own first-collision source in place of a stacked copy
    copies = 1 if bands == 1 else 2
    per_band = copies * 8 * directions * cells + 4 * 3 * k * cells + 8 * 3 * cells
    per_band += 2 * 8 * u + 8 * directions * cells + 2 * w * u
    if method == "krylov":
        per_band += (restart + 3) * w * u
    else:
        per_band += w * u
    per_band += 2 * 3 * directions * cells
    return int(per_band * bands)


def batch_size(problem_shape, directions: int, bands: int, object_pairs: int, method: str,
               precision: str, available: int | None = None) -> int:
    """Bands per batch: at most :data:`SIMD_BANDS` (one vector of the band loop), fewer when
    that many do not fit in :data:`BASIS_MEMORY_SHARE` of the available memory with a full
    basis (at least one).  Wider batches measured no faster (the seed scene at 74 directions:
    5.3 s with 16 bands a batch and with 8) and hold a basis per band: 16 bands took 2.3 GiB
    against 1.5 GiB in batches of 8.

    ``available`` is the memory the process may still allocate in [bytes] (default: the free
    physical memory; the solve passes :func:`solver.memory.memory_limit`, which also heeds
    ``RLIMIT_AS`` and the cgroup's limit)."""
    cells = int(np.prod(problem_shape))
    if available is None:
        try:
            available = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
        except (ValueError, OSError, AttributeError):
            return bands
    one = transport_memory_bytes(cells, directions, 1, object_pairs, method, precision)
    return int(max(1, min(bands, SIMD_BANDS, BASIS_MEMORY_SHARE * available // one)))


def restart_that_fits(cells: int, directions: int, bands: int, object_pairs: int,
                      precision: str, budget: float, classes: int | None = None) -> int:
    """The largest GMRES basis, from :data:`MAX_RESTART` down to :data:`MIN_RESTART`, whose
    batch (:func:`transport_memory_bytes`) fits in ``budget`` [bytes]; :data:`MIN_RESTART`
    when none does (the estimate then exceeds the limit and the scene is refused)."""
    for restart in range(MAX_RESTART, MIN_RESTART, -1):
        if transport_memory_bytes(cells, directions, bands, object_pairs, "krylov", precision,
                                  restart, classes) <= budget:
            return restart
    return MIN_RESTART


def _accelerate(op: TransportOperator, dsa: DiffusionPreconditioner,
                v: np.ndarray) -> np.ndarray:
    """``M^-1 v`` of one band's state: ``v`` plus its diffusion correction, in the type of
    ``v`` (the correction itself is computed in float64).  ``v`` is a column of the batched
    state: it is gathered once, as every pass over a strided column reads the whole batch."""
    return precondition(np.ascontiguousarray(v), op.band_scalar_flux, op.band_add_isotropic,
                        dsa)


def diffusive(op: TransportOperator, problems: list) -> bool:
    """Whether a batch is diffusive enough for ``acceleration = "auto"`` to use DSA.

    A band is diffusive when, in its median medium voxel, the transport coefficient
    ``sigma_t - sigma_s1`` of the kernels the sweeps use (``sigma_s1``: first moment of the
    scattering) times the shortest box side is at least :data:`DIFFUSIVE_DEPTH` and the
    albedo of those kernels at least :data:`DIFFUSIVE_ALBEDO`: there GMRES alone needs many
    sweeps per decade (the slow modes are the smooth, nearly isotropic ones DSA removes).
    """
    g = op.geometry
    medium = g.material == 0
    if not np.any(medium):
        return False
    side = float(np.min(np.asarray(g.shape) * np.asarray(g.spacing)))
    # the phase matrices are those of every band of the batch: their mean cosines once
    first = problems[0]
    cosines = [mean_cosine(m, first.directions, first.weights) for m, _ in first.components]
    for p in problems:
        sigma_t = np.asarray(p.sigma_t)[medium]
        sigma_s = sum(np.asarray(b, dtype=float)[medium] for _, b in p.components)
        sigma_s1 = sum(mu * np.asarray(b, dtype=float)[medium]
                       for mu, (_, b) in zip(cosines, p.components, strict=True))
        depth = float(np.median(sigma_t - sigma_s1)) * side
        albedo = float(np.median(sigma_s / np.maximum(sigma_t, 1e-300)))
        if depth >= DIFFUSIVE_DEPTH and albedo >= DIFFUSIVE_ALBEDO:
            return True
    return False


def diffusion_preconditioners(op: TransportOperator, problems: list) -> list:
    """Per band of a batch, the DSA right preconditioner ``v_b -> M_b^-1 v_b`` on its state
    (unknowns,) in the working precision (:mod:`solver.transport.dsa`), built from the band's
    own coefficients, kernels, faces and object reflectance."""
    g = op.geometry
    return [partial(_accelerate, op, DiffusionPreconditioner.from_kernels(
        g.spacing, p.sigma_t, p.components, p.directions, p.weights, g.material, p.faces,
        object_reflectance=p.object_reflectance)) for p in problems]


def _extinction_power(op: TransportOperator, psi: np.ndarray) -> np.ndarray:
    """(bands,) power [W] extinction takes from radiance ``psi`` (N, nx, ny, nz, bands)."""
    phi = np.tensordot(op.weights, psi, axes=1)
    return np.sum(op.sigma_t * phi, axis=(0, 1, 2)) * op.geometry.cell_volume


def _orders(op, f, f_norm, work, *, tolerance, max_iterations, used, history, order_power,
            progress):
    """Orders of scattering in lockstep: ``x = sum_n K^n f``, each band stopping on its own."""
    nb = op.bands
    x = op.empty("x")
    x[...] = f
    # the orders are iterated for f / |f|: a float32 band keeps its range whatever its power
    scale = np.where(f_norm > 0, f_norm, 1.0)
    delta = op.empty("delta", work)
    np.multiply(f, 1.0 / scale, out=delta, casting="unsafe")
    power = _extinction_power(op, op.split(delta)["psi"]) * scale
    for b in range(nb):
        order_power[b].append(float(power[b]))
    prev = f_norm.copy()
    active = f_norm > 0
    spare = op.empty("spare", work)
    for _ in range(max_iterations):
        if not np.any(active):
            break
        delta, spare = op.apply(delta, external=False, out=spare), delta
        delta[:, ~active] = 0.0
        used += active
        size = norms(delta) * scale
        power = _extinction_power(op, op.split(delta)["psi"]) * scale
        add_scaled(x, delta, scale)
        x_norm = norms(x)
        for b in np.nonzero(active)[0]:
            order_power[b].append(float(power[b]))
            ratio = min(size[b] / prev[b], 0.999999) if prev[b] > 0 else 0.0
            remainder = size[b] * ratio / (1.0 - ratio)
            rel = (size[b] + remainder) / x_norm[b]
            history[b].append(rel)
            prev[b] = size[b]
            if rel < tolerance or size[b] == 0.0:
                active[b] = False
        if progress is not None:
            progress(len(history[0]), max(h[-1] if h else 0.0 for h in history))
    return x


def _krylov(op, f, f_norm, work, *, tolerance, max_iterations, guess, restart, used, history,
            preconditioners, progress):
    """GMRES by refinement: float64 residual sweeps, corrections in the working precision.

    Returns the last iterate ``x`` and its sweep ``K x + f``."""
    nb = op.bands
    floor = SINGLE_FLOOR if work == np.float32 else 0.0
    # float32 corrections aim below the tolerance, so the float64 residual meets it with margin
    aim = SINGLE_AIM if work == np.float32 else 1.0
    safe_norm = np.where(f_norm > 0, f_norm, 1.0)
    # one set of buffers for every correction solve: fresh pages of large arrays are costly
    rhs = op.empty("rhs", work)
    d = op.empty("d", work)
    basis = op.workspace.get("basis", (restart + 1, *f.shape), work)

    def matvec(v, out):
        op.apply(v, external=False, out=out)
        np.subtract(v, out, out=out)

    def record(res):
        for b in range(nb):
            if np.isfinite(res[b]):
                history[b].append(float(res[b]))
        if progress is not None:
            progress(max(len(h) for h in history), float(np.nanmax(res)))

    def correct(scale, inner):
        """Solve (I - K) d = rhs (scaled by 1 / scale) for d; returns its iterations."""
        _, steps = gmres(matvec, rhs, tolerance=inner,
                         max_iterations=max_iterations - int(used.max()), restart=restart,
                         preconditioners=preconditioners, out=d, basis=basis,
                         callback=lambda res, s=scale / safe_norm: record(res * s))
        return steps

    if guess is None:
        # the first correction is the solution itself, from x = 0: (I - K) x = f
        np.multiply(f, 1.0 / safe_norm, out=rhs, casting="unsafe")
        used += correct(f_norm, np.maximum(np.full(nb, tolerance), floor))
        x = np.multiply(d, f_norm, out=op.empty("x"))
    else:
        x = op.empty("x")
        x[...] = guess
    swept = op.empty("swept")
    # diamond: the fix-up looks at converged radiances only (once the residual meets the
    # tolerance, the sweep of the same x detects, and so does every later one; what it lowers
    # is solved again), so the weights it freezes do not depend on the path the iteration
    # took there (single and double precision freeze the same ones)
    detect = False
    resweeps = rounds = 0
    while True:
        lowered = op.flagged
        op.apply(x, external=True, out=swept, detect=detect and rounds < FIX_ROUNDS)
        lowered = op.flagged - lowered
        rounds += lowered > 0
        used += 1
        r_norm = difference_norms(swept, x)
        pending = r_norm > 10.0 * tolerance * f_norm
        if int(used.max()) >= max_iterations:
            return x, swept
        if op.codes is not None and not detect and not np.any(pending):
            detect = True
            continue
        if not np.any(pending):
            if lowered == 0 or resweeps >= FIX_RESWEEPS:
                return x, swept
            resweeps += 1       # lowered within the tolerance: sweep x once more
            continue
        resweeps = 0
        # the correction solves for r / |r|: a float32 band keeps its range whatever its power
        scale = np.where(pending, r_norm, 0.0)
        scaled_difference(swept, x, scale, rhs)
        used += correct(r_norm, np.maximum(aim * tolerance * f_norm
                                           / np.where(pending, r_norm, 1.0), floor))
        add_scaled(x, d, scale)


def solve_bands(problems: list, *, method: str, tolerance: float, max_iterations: int,
                scheme: str = "diamond", precision: str = "single",
                guess: np.ndarray | None = None, preconditioners=None,
                acceleration: str = "auto", progress=None,
                workspace: Workspace | None = None, restart: int | None = None,
                thin_diamond: bool = False) -> list:
    """Solve a batch of bands for their collided radiance.

    Parameters
    ----------
    problems : list of BandProblem
        The bands of the batch (same geometry, directions and phase matrices).
    method : str
        ``"orders"`` or ``"krylov"``.
    tolerance : float
        Relative tolerance: for orders, the estimated remainder of the series relative to the
        solution; for krylov, the residual ``|K x + f - x|`` relative to ``|f|``.
    max_iterations : int
        Sweep budget per band.
    scheme : str
        Spatial closure of the sweeps, a key of :data:`solver.transport.sweep.SCHEMES`.
    precision : str
        A key of :data:`PRECISIONS`.
    guess : numpy.ndarray, optional
        Krylov only: initial state (unknowns, bands) (e.g. the previous band's solution,
        rescaled).
    preconditioners : list of callable or None, optional
        Krylov only: per band, a right preconditioner ``v_b -> M_b^-1 v_b`` on the band's state
        in the working precision, or None (:func:`solver.transport.krylov.gmres`).
    acceleration : str
        A key of :data:`ACCELERATIONS`; ``"dsa"`` gives every band without a preconditioner
        of its own the diffusion correction of :func:`diffusion_preconditioners`.  Krylov only:
        ``orders`` ignores it (a preconditioner changes the series, not its terms).
    progress : callable, optional
        Called as ``progress(iteration, measure)`` after each iteration.
    workspace : Workspace, optional
        Large arrays shared with the batches before and after this one; the solutions live in
        it and stay valid until the next batch is solved with it (default: a workspace of
        their own).
    restart : int, optional
        Krylov only: GMRES basis size (the solve passes the one its memory estimate was
        checked with, :attr:`solver.memory.MemoryEstimate.restart`; default: as many as fit
        in the free memory, :func:`krylov_restart`).
    thin_diamond : bool
        ``diamond``: diamond difference in the voxels thinner than
        :data:`solver.transport.sweep.DIAMOND_DEPTH` too (``[solver] thin_voxels``).

    Returns
    -------
    list of BandSolution
        One per band, in the order of ``problems``.
    """
    t0 = time.perf_counter()
    if method not in ("orders", "krylov"):
        raise ValueError(f"solver.method: must be 'orders' or 'krylov', got {method!r}")
    if acceleration not in ACCELERATIONS:
        raise ValueError(f"solver.acceleration: must be one of {ACCELERATIONS}, "
                         f"got {acceleration!r}")
    work = PRECISIONS[precision]
    op = TransportOperator(problems, scheme, workspace, thin_diamond=thin_diamond)
    nb = op.bands
    used = np.ones(nb, dtype=np.int64)
    history: list = [[] for _ in range(nb)]
    order_power: list = [[] for _ in range(nb)]
    # f lives in the buffer of the sweeps: it is read once, before the first sweep of an iterate
    f = op.apply(None, external=True, out=op.empty("swept"))
    f_norm = norms(f)
    if not np.any(f_norm):
        x, final = f, f
    else:
        if method == "orders":
            x = _orders(op, f, f_norm, work, tolerance=tolerance, max_iterations=max_iterations,
                        used=used, history=history, order_power=order_power,
                        progress=progress)
            final = None
        else:
            if restart is None:
                restart = krylov_restart(op.unknowns * nb, np.dtype(work).itemsize)
            if acceleration == "auto":
                acceleration = "dsa" if diffusive(op, problems) else "none"
            if acceleration == "dsa":
                dsa = diffusion_preconditioners(op, problems)
                given = [None] * nb if preconditioners is None else preconditioners
                preconditioners = [mine if theirs is None else theirs
                                   for mine, theirs in zip(dsa, given, strict=True)]
            x, final = _krylov(op, f, f_norm, work, tolerance=tolerance,
                               max_iterations=max_iterations, guess=guess, restart=restart,
                               used=used, history=history, preconditioners=preconditioners,
                               progress=progress)
        if final is None:
            # one last sweep from the solution makes it an exact sweep of its own source
            final = op.apply(x, external=True, out=op.empty("swept"), detect=True, clip=True)
            used += 1
            # diamond: that sweep may have lowered weights (and clipped what lit a radiance
            # the series took below zero): iterate x <- K x + f the same way until the change
            # meets the tolerance, so the tallies still close the balance
            while op.codes is not None and int(used.max()) < max_iterations:
                if np.all(difference_norms(final, x) <= tolerance * f_norm):
                    break
                x, final = final, op.apply(final, external=True, out=x, detect=True,
                                           clip=True)
                used += 1
    batch = BatchSolution(op, final, x)
    converged, residual = _convergence(method, tolerance, f_norm, history, final, x,
                                       diamond=op.codes is not None)
    seconds = (time.perf_counter() - t0) / nb
    if op.codes is None:
        fixed_up = diamond = np.zeros(nb)
    else:
        fixed_up = np.mean(np.any(op.codes != 0, axis=4), axis=(0, 1, 2, 3))
        diamond = np.broadcast_to(np.mean(op.thick, axis=(0, 1, 2)), (nb,))
    if acceleration == "auto" or method == "orders":
        acceleration = "none"
    return [BandSolution(batch, b, int(used[b]), history[b], order_power[b], seconds,
                         acceleration, float(fixed_up[b]), float(diamond[b]),
                         bool(converged[b]), float(residual[b])) for b in range(nb)]


def _convergence(method: str, tolerance: float, f_norm: np.ndarray, history: list,
                 final: np.ndarray, x: np.ndarray, *, diamond: bool):
    """(bands,) bool and (bands,) float: whether each band met its stopping test, and the
    measure that test compared with the tolerance, after the last sweep.

    Krylov stops where ``|K x + f - x| <= 10 tolerance |f|``; orders where the estimated
    remainder of the series falls below the tolerance (and, with the diamond fix-up, once the
    last sweeps changed the solution by at most ``tolerance |f|``).
    """
    lit = f_norm > 0
    safe = np.where(lit, f_norm, 1.0)
    change = np.where(lit, difference_norms(final, x) / safe, 0.0)
    if method == "krylov":
        return ~lit | (change <= 10.0 * tolerance), change
    last = np.array([h[-1] if h else 0.0 for h in history])
    residual = np.where(lit, last, 0.0)
    converged = ~lit | (residual < tolerance)
    if diamond:
        converged &= change <= tolerance
    return converged, residual
