"""Peak memory of a solve, estimated from the scene before anything is allocated.

:func:`estimate_memory` adds up the arrays a solve holds at its peak from the grid, the
direction set, the bands and the method alone (no field is built), and :func:`check_memory`
refuses a scene whose estimate exceeds what the process may still allocate
(:func:`memory_limit`: the smallest of the free RAM, the address-space limit ``RLIMIT_AS`` and
the cgroup's ``memory.max``), naming the keys to change and the smallest change that fits.

Sizes are in bytes.  The estimate counts what the solve allocates on top of the running
interpreter; it is validated against the measured peak resident memory of fresh processes
(``tests/test_memory.py``).
"""

from __future__ import annotations

import resource
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace

import numba
import numpy as np

from solver.grid import build_geometry
from solver.quadrature import DIRECTION_SIZES, make_directions
from solver.scene import PointSource, Scene, SceneError
from solver.transport.iterate import (
    MAX_RESTART,
    batch_size,
    restart_that_fits,
    transport_memory_bytes,
)
from solver.transport.sweep import direction_classes
from solver.transport.uncollided import point_source_subdivision

GIB = 2**30
#: Bytes of one real in the transport state and in the fields.
REAL = 8
#: Allocations of the solve beyond its arrays (numba's thread pool, compiled code, small
#: temporaries), measured on the test scenes.
RUNTIME_BYTES = 32 * 2**20
#: Per medium model, the (bands, nx, ny, nz) fields its optics hold (absorption, the absorbers
#: and the scattering of each phase component, :func:`solver.optics.medium.build_optics`).
OPTICS_FIELDS = {"custom": 2, "pure_water": 2, "case1": 8}
#: Phase components of each medium model.
PHASE_COMPONENTS = {"custom": 1, "pure_water": 1, "case1": 3}
#: Reals per N^2 the discretisation of one phase function holds at its peak (N directions).
PHASE_BUILD_REALS = 12
#: Threads of the ray casting's private tallies (at least two, as the casting allocates them).
RAY_THREADS_MIN = 2
#: A limit above this is no limit (cgroup v1 writes "no limit" as the largest page multiple).
UNLIMITED = 2**60


@dataclass(frozen=True)
class MemoryEstimate:
    """Estimated peak memory of one solve.

    Attributes
    ----------
    parts : dict
        Name -> bytes: ``fields`` (optics, problem and tally fields, bands x voxels),
        ``uncollided`` (ray-casting tallies at their peak), ``rays``, ``first_scattering``
        (phase kernels of first collision, voxels x directions per source), ``transport``
        (one band's operator, state and iteration vectors), ``radiance`` (saved radiance and
        source), ``result`` (the Result's own arrays), ``water_leaving`` (under a sea
        surface: one band's arrays of the marched Lw, :mod:`solver.waterleaving`),
        ``runtime``.
    shape : tuple of int
        ``grid.shape``.
    directions : int
        ``quadrature.directions``.
    bands : int
    method : str
        ``solver.method``.
    batch : int
        Bands solved side by side (:func:`solver.transport.iterate.batch_size`).
    restart : int
        GMRES basis size: :data:`~solver.transport.iterate.MAX_RESTART`, or fewer vectors
        (down to :data:`~solver.transport.iterate.MIN_RESTART`) when the full basis would not
        fit in the limit with everything else.  The solve uses these two.
    """

    parts: dict = field(default_factory=dict)
    shape: tuple = (1, 1, 1)
    directions: int = 1
    bands: int = 1
    method: str = "krylov"
    batch: int = 1
    restart: int = MAX_RESTART

    @property
    def total(self) -> int:
        """Peak memory in [bytes]."""
        return int(sum(self.parts.values()))

    def describe(self) -> str:
        """``about 1.2 GiB (transport 0.9, fields 0.2, ...)``, largest parts first."""
        top = sorted(self.parts.items(), key=lambda kv: -kv[1])
        shown = ", ".join(f"{name} {size / GIB:.2g}" for name, size in top if size >= 0.01 * GIB)
        return f"about {_gib(self.total)}" + (f" ({shown} GiB)" if shown else "")

    def as_info(self) -> dict:
        """The estimate as plain numbers, for ``result.info["memory"]``."""
        return {"estimate_bytes": self.total, "parts_bytes": dict(self.parts),
                "batch_bands": self.batch, "gmres_restart": self.restart}


@dataclass(frozen=True)
class MemoryLimit:
    """What the process may still allocate, and which limit says so.

    Attributes
    ----------
    bytes : int
        Headroom in [bytes].
    source : str
        ``"available RAM"``, ``"RLIMIT_AS"`` or ``"cgroup memory.max"``.
    """

    bytes: int
    source: str


@dataclass(frozen=True)
class _Sizes:
    """What the estimate depends on, in numbers."""

    shape: tuple
    spacing: np.ndarray
    directions: int
    magnitudes: int
    bands: int
    method: str
    radiance: bool
    optics_fields: int
    components: int
    processes: int
    quadrupole: int
    object_pairs: int
    objects: int
    points: tuple
    beams: int
    beam_rays_per_pixel: int
    rays: int
    precision: str
    restart: int
    available: int
    sea_surface: bool = False


def estimate_memory(scene: Scene, *, radiance: bool = False,
                    limit: MemoryLimit | None = None) -> MemoryEstimate:
    """Estimate the peak memory of ``solve(scene, radiance=radiance)``.

    Parameters
    ----------
    scene : Scene
    radiance : bool
        Whether the collided radiance and its source are kept (bands x N x voxels each).
    limit : MemoryLimit, optional
        The memory the solve may use (default :func:`memory_limit`): it sizes the batches of
        bands solved side by side, and so the transport's share.

    Returns
    -------
    MemoryEstimate
    """
    limit = memory_limit() if limit is None else limit
    return _estimate(_sizes(scene, radiance, limit.bytes))


def check_memory(scene: Scene, *, radiance: bool = False,
                 limit: MemoryLimit | None = None) -> MemoryEstimate:
    """Estimate the peak memory of a solve and refuse a scene that does not fit.

    Parameters
    ----------
    scene : Scene
    radiance : bool
        As for :func:`estimate_memory`.
    limit : MemoryLimit, optional
        Headroom to check against (default :func:`memory_limit`).

    Returns
    -------
    MemoryEstimate
        The estimate, when it fits.

    Raises
    ------
    SceneError
        When the estimate exceeds the limit; the message names ``grid.shape`` and
        ``quadrature.directions``, the estimate, the limit and the smallest changes that fit.
    """
    limit = memory_limit() if limit is None else limit
    sizes = _sizes(scene, radiance, limit.bytes)
    estimate = _estimate(sizes)
    if estimate.total <= limit.bytes:
        return estimate
    shape = list(sizes.shape)
    message = (f"grid.shape {shape} with quadrature.directions = {sizes.directions} and "
               f"{sizes.bands} bands "
               f"needs {estimate.describe()}, {_gib(limit.bytes)} are available "
               f"({limit.source})")
    changes = _changes_that_fit(sizes, scene.solve_quadrature().type, limit.bytes)
    if changes:
        message += ": use " + " or ".join(changes)
    raise SceneError(message)


def memory_limit(*, meminfo: str | Path = "/proc/meminfo",
                 status: str | Path = "/proc/self/status",
                 cgroup: str | Path = "/proc/self/cgroup",
                 cgroup_root: str | Path = "/sys/fs/cgroup",
                 rlimit_as: int | None = None) -> MemoryLimit:
    """What this process may still allocate: the smallest of three headrooms.

    - free RAM: ``MemAvailable`` of ``/proc/meminfo``;
    - the address-space limit ``RLIMIT_AS`` less the process's mapped size (``VmSize``);
    - the cgroup's ``memory.max`` less ``memory.current`` (v2; the tightest of the process's
      cgroup and its parents), or ``memory.limit_in_bytes`` less ``memory.usage_in_bytes``
      (v1).

    Parameters
    ----------
    meminfo, status, cgroup, cgroup_root : str or pathlib.Path
        The files read (replaceable for tests).
    rlimit_as : int, optional
        Soft ``RLIMIT_AS`` in [bytes] (default: the process's own; negative means none).

    Returns
    -------
    MemoryLimit
    """
    found = [MemoryLimit(UNLIMITED, "no limit found")]
    available = _proc_field(meminfo, "MemAvailable")
    if available is not None:
        found.append(MemoryLimit(available, "available RAM"))
    soft = resource.getrlimit(resource.RLIMIT_AS)[0] if rlimit_as is None else rlimit_as
    if 0 <= soft < UNLIMITED and soft != resource.RLIM_INFINITY:
        mapped = _proc_field(status, "VmSize") or 0
        found.append(MemoryLimit(max(soft - mapped, 0), "RLIMIT_AS"))
    headroom = cgroup_headroom(cgroup, cgroup_root)
    if headroom is not None:
        found.append(MemoryLimit(headroom, "cgroup memory.max"))
    return min(found, key=lambda lim: lim.bytes)


def cgroup_headroom(cgroup: str | Path = "/proc/self/cgroup",
                    root: str | Path = "/sys/fs/cgroup") -> int | None:
    """Bytes the process's memory cgroup may still charge, or None without a limit.

    Parameters
    ----------
    cgroup : str or pathlib.Path
        The process's ``/proc/self/cgroup``.
    root : str or pathlib.Path
        Mount point of the cgroup file system.
    """
    try:
        lines = Path(cgroup).read_text().splitlines()
    except OSError:
        return None
    root = Path(root)
    best = None
    for line in lines:
        parts = line.split(":", 2)
        if len(parts) != 3:
            continue
        _, controllers, path = parts
        relative = path.lstrip("/")
        if controllers == "":
            # v2 (mounted at the root, or beside v1 as "unified"): every level from the
            # process's group up to the root may limit it
            for top in (root, root / "unified"):
                folder = top / relative
                while True:
                    best = _tighter(best, _headroom(folder / "memory.max",
                                                    folder / "memory.current"))
                    if folder == top or top not in folder.parents:
                        break
                    folder = folder.parent
        elif "memory" in controllers.split(","):
            for folder in (root / "memory" / relative, root / "memory"):
                best = _tighter(best, _headroom(folder / "memory.limit_in_bytes",
                                                folder / "memory.usage_in_bytes"))
    return best


def _tighter(a: int | None, b: int | None) -> int | None:
    if a is None:
        return b
    return a if b is None else min(a, b)


def _headroom(limit_file: Path, usage_file: Path) -> int | None:
    try:
        text = limit_file.read_text().strip()
    except OSError:
        return None
    if text == "max" or not text.isdigit() or int(text) >= UNLIMITED:
        return None
    try:
        used = int(usage_file.read_text().strip())
    except (OSError, ValueError):
        used = 0
    return max(int(text) - used, 0)


def _proc_field(path: str | Path, name: str) -> int | None:
    """A ``Name:  123 kB`` field of a /proc file, in [bytes]."""
    try:
        for line in Path(path).read_text().splitlines():
            key, _, value = line.partition(":")
            if key.strip() == name:
                words = value.split()
                scale = 1024 if len(words) > 1 and words[1].lower() == "kb" else 1
                return int(words[0]) * scale
    except (OSError, ValueError, IndexError):
        return None
    return None


def _sizes(scene: Scene, radiance: bool, available: int) -> _Sizes:
    q, opts = scene.for_solve(radiance).solve_quadrature(), scene.solver
    dirset = make_directions(q.type, q.directions)
    model = scene.medium.model
    cells = int(np.prod(scene.grid.shape))
    # the voxel materials tell the object pairs; a grid whose int32 materials alone take a
    # quarter of the headroom cannot fit anyway (its fields are at least 40 bytes a voxel),
    # so it is estimated without objects rather than built to be refused
    material = (build_geometry(scene).material if 16 * cells <= available
                else np.zeros((1, 1, 1), dtype=np.int32))
    points = tuple(np.asarray(s.position, dtype=float) for s in scene.sources
                   if isinstance(s, PointSource))
    absorbers = getattr(scene.medium, "absorbers", {}) or {}
    # a custom medium's components each hold a scattering field and a phase matrix
    extra = max(len(getattr(scene.medium, "components", ())) - 1, 0)
    return _Sizes(
        shape=tuple(int(n) for n in scene.grid.shape),
        spacing=np.asarray(scene.grid.spacing, dtype=float),
        directions=q.directions,
        magnitudes=len(direction_classes(dirset.directions)[0]),
        bands=scene.spectrum.nbands,
        method=opts.method,
        radiance=radiance,
        optics_fields=OPTICS_FIELDS.get(model, 7) + len(absorbers) + extra,
        components=PHASE_COMPONENTS.get(model, 2) + extra,
        processes=len(scene.fluorescence.processes),
        # the second moments handed down by anisotropic Raman re-emission, per band
        quadrupole=(6 if scene.fluorescence.raman is not None
                    and scene.fluorescence.raman.phase == "raman" else 0),
        object_pairs=_object_pairs(material),
        objects=int(np.count_nonzero(material)),
        points=points,
        beams=len(scene.sources) - len(points),
        beam_rays_per_pixel=opts.beam_rays_per_pixel,
        rays=opts.rays,
        precision=opts.precision,
        sea_surface=scene.boundary["z+"].type == "sea_surface",
        restart=MAX_RESTART,
        available=available,
    )


def _object_pairs(material: np.ndarray) -> int:
    """Medium voxel faces that look at an object voxel (the operator's object outflows)."""
    medium = material == 0
    pairs = 0
    for axis in range(3):
        lo = [slice(None)] * 3
        hi = [slice(None)] * 3
        lo[axis], hi[axis] = slice(0, -1), slice(1, None)
        a, b = medium[tuple(lo)], medium[tuple(hi)]
        pairs += int(np.count_nonzero(a & ~b) + np.count_nonzero(b & ~a))
    return pairs


def _face_pixels(shape) -> int:
    nx, ny, nz = shape
    return 2 * (nx * ny + nx * nz + ny * nz)


def _rays(s: _Sizes) -> int:
    """Rays cast: every sub-pixel of the six faces per point source, a grid per beam."""
    pixels = _face_pixels(s.shape)
    grid = SimpleNamespace(shape=s.shape, spacing=s.spacing)
    subs = [point_source_subdivision(grid, position, s.rays) for position in s.points]
    per_beam = max(s.shape[a] * s.shape[b] for a, b in ((0, 1), (0, 2), (1, 2)))
    return (sum(pixels * sub * sub for sub in subs)
            + s.beams * per_beam * s.beam_rays_per_pixel**2)


def _estimate(s: _Sizes) -> MemoryEstimate:
    cells = int(np.prod(s.shape))
    n, nb = s.directions, s.bands
    band_cells = nb * cells
    faces = _face_pixels(s.shape)
    sources = len(s.points) + s.beams
    # optics, then the problem's a, b_k, collided and first b_k, sigma_t twice, Raman,
    # inelastic fields and object reflectance, the inelastic hand-over (with its second
    # moments) and five tallies
    fields = (s.optics_fields + 4 + 3 * s.components + 2 * s.processes + 1 + s.quadrupole
              + 5) * band_cells
    fields = REAL * fields + REAL * 3 * nb * faces + 4 * cells
    # the casting: total, the source's own and per-thread private tallies (deposit, track,
    # object hits), plus each source's deposit and mean direction kept for first collision
    threads = max(RAY_THREADS_MIN, numba.get_num_threads())
    per_tally = 2 * band_cells + 3 * cells + nb * faces + 6 * nb * s.objects
    uncollided = REAL * ((2 + threads) * per_tally + sources * (band_cells + 4 * cells))
    # origins, directions, cells and weights of every ray, with the face-aim temporaries
    rays = REAL * 12 * _rays(s)
    # first-scattering phase kernels (cells, N) per source and component, one more while built
    first = REAL * n * cells * (sources * s.components + (1 if sources else 0))
    # bands are solved in batches sized to the memory (one at a time with inelastic processes)
    batch = 1 if s.processes else batch_size(s.shape, n, nb, s.object_pairs, s.method,
                                             s.precision, available=s.available)
    radiance = REAL * 2 * nb * n * cells if s.radiance else 0
    result = REAL * ((1 + s.components) * band_cells + 2 * cells)
    # discrete phase matrices (N, N): one per component, the isotropic one and the Raman one
    # (Raman by its phase function) kept, and about 11.3 N^2 reals while one is built
    # (measured with tracemalloc at 590 and 1202 directions): 0.3 GiB per matrix at 5810
    # directions
    phase = REAL * n * n * (PHASE_BUILD_REALS + s.components + 1 + (s.quadrupole > 0))
    # the sea surface's water-leaving radiance, marched after each band: that band's view
    # optics (a, c twice, b_k twice), its sources' light at the voxel corners and the
    # objects' exitance (six faces)
    water_leaving = (REAL * cells * (3 + 2 * s.components + sources + 6)
                     if s.sea_surface else 0)
    parts = {"fields": fields, "uncollided": uncollided, "rays": rays,
             "first_scattering": first, "phase_matrices": phase, "radiance": radiance,
             "result": result, "water_leaving": water_leaving, "runtime": RUNTIME_BYTES}
    restart = s.restart
    if s.method == "krylov":
        # a smaller basis where the full one would not fit beside everything else
        budget = s.available - sum(parts.values())
        restart = min(s.restart, restart_that_fits(cells, n, batch, s.object_pairs,
                                                   s.precision, budget, s.magnitudes))
    parts["transport"] = transport_memory_bytes(cells, n, batch, s.object_pairs, s.method,
                                                s.precision, restart, classes=s.magnitudes)
    return MemoryEstimate({k: int(v) for k, v in parts.items()}, s.shape, n, nb, s.method,
                          batch=batch, restart=restart)


def _changes_that_fit(s: _Sizes, quadrature: str, limit: int) -> list[str]:
    """The smallest change of each kind that brings the estimate under ``limit``."""
    out = []
    shape = _largest_shape_that_fits(s, limit)
    if shape is not None:
        out.append(f"grid.shape {list(shape)}")
    smaller = [m for m in DIRECTION_SIZES[quadrature] if m < s.directions]
    for m in sorted(smaller, reverse=True):
        dirset = make_directions(quadrature, m)
        trial = _replace(s, directions=m, magnitudes=len(direction_classes(dirset.directions)[0]))
        if _estimate(trial).total <= limit:
            out.append(f"quadrature.directions = {m}")
            break
    if s.method == "krylov" and _estimate(_replace(s, method="orders")).total <= limit:
        out.append('solver.method = "orders"')
    if s.radiance and _estimate(_replace(s, radiance=False)).total <= limit:
        out.append("no saved radiance")
    return out


def _largest_shape_that_fits(s: _Sizes, limit: int) -> tuple | None:
    """The finest grid with the same proportions and size whose estimate fits, if any."""
    biggest = max(s.shape)
    for top in range(biggest - 1, 0, -1):
        scale = top / biggest
        shape = tuple(max(1, round(n * scale)) for n in s.shape)
        spacing = s.spacing * np.asarray(s.shape) / np.asarray(shape)
        trial = _replace(
            s, shape=shape, spacing=spacing,
            object_pairs=int(round(s.object_pairs * scale**2)),
            objects=int(round(s.objects * scale**3)))
        if _estimate(trial).total <= limit:
            return shape
    return None


def _replace(s: _Sizes, **changes) -> _Sizes:
    values = {name: getattr(s, name) for name in _Sizes.__dataclass_fields__}
    values.update(changes)
    return _Sizes(**values)


def _gib(size: float) -> str:
    return f"{size / GIB:.1f} GiB"
