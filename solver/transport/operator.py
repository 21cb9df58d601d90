"""The transport operator of a batch of bands: ``x -> K x (+ f)`` by one batched sweep.

The unknown ``x`` is the collided radiance of every band of the batch, band axis last: its voxel
averages ``psi`` (N, nx, ny, nz, bands) and the radiance leaving the medium through the box
faces and towards object faces.  One application of the operator builds the scattering source
from ``psi`` with the discrete phase matrices, the light re-emitted by Lambertian faces and
objects and the periodic inflow from the outflows, and sweeps every direction of every band:
``x' = K x + f``, where ``f`` is the sweep of the first-collision source and of the surfaces lit
by uncollided light.  The bands of a batch share the geometry, the directions and the phase
matrices of their components; only coefficients differ from band to band.

The operator runs in single or double precision (the type of the state it is given); the
coefficients of each precision are cast once and kept.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
from threadpoolctl import ThreadpoolController

from solver.grid import Geometry
from solver.transport.reflecting import ReflectingFace
from solver.transport.sweep import (
    SCHEMES,
    direction_classes,
    exponential_weights,
    sweep,
    sweep_geometry,
    sweep_spacing,
    thick_voxels,
)

#: BLAS threads for the large scattering-source products (they run between sweeps).  After a
#: product, idle BLAS threads keep spinning for a while and take the cores from the next
#: compiled kernel, so smaller products run on one thread.
SOURCE_THREADS = 2
#: Floating-point operations of one product above which it uses SOURCE_THREADS (measured:
#: 2.7e9, 74 directions on 25^3 x 16 bands, gains nothing; 2.3e10, 302 directions on
#: 25^3 x 8 bands, gains 20 % of the solve).
PARALLEL_PRODUCT_FLOPS = 5e9


@lru_cache(maxsize=1)
def _blas() -> ThreadpoolController:
    """The process's thread pools, found once (a search costs milliseconds, a product less)."""
    return ThreadpoolController()


@dataclass
class BandProblem:
    """Everything the operator of one band needs.

    Parameters
    ----------
    geometry : Geometry
    directions : numpy.ndarray
        (N, 3) unit vectors.
    weights : numpy.ndarray
        (N,) in [sr].
    sigma_t : numpy.ndarray
        (nx, ny, nz) extinction in [m^-1] (zero in objects).
    components : list of (numpy.ndarray, numpy.ndarray)
        Per phase function: discrete phase matrix (N, N) in [sr^-1] with columns normalised on
        the weights, and its scattering coefficient (nx, ny, nz) in [m^-1].
    faces : list of (str, float)
        Per domain face: boundary type and reflectance (Lambertian; 0 otherwise).
    object_reflectance : numpy.ndarray
        (nx, ny, nz) reflectance of object voxels (0 in the medium).
    first_source : numpy.ndarray
        (N, nx, ny, nz) first-collision volume source in [W m^-3 sr^-1].
    face_emission : list of numpy.ndarray or None
        Per domain face, Lambertian radiance (n1, n2) in [W m^-2 sr^-1] of light reflected from
        uncollided hits, or None.
    object_emission : numpy.ndarray
        (6, nx, ny, nz) radiance leaving object faces from uncollided hits, [W m^-2 sr^-1].
    reflections : list
        Per domain face, None or, for a ``reflecting`` face (the contract of
        :mod:`solver.optics.reflection`), ``(entering, leaving, matrix, radiance)``: the (n_in,) and
        (n_out,) int direction indices, the (n_in, n_out) reflection matrix of the band and
        the (n_in,) radiance entering from beyond the face in [W m^-2 sr^-1].  Its
        ``face_emission`` (uncollided light reflected) is then (n_in, n1, n2).
    """

    geometry: Geometry
    directions: np.ndarray
    weights: np.ndarray
    sigma_t: np.ndarray
    components: list
    faces: list
    object_reflectance: np.ndarray
    first_source: np.ndarray
    face_emission: list
    object_emission: np.ndarray
    reflections: list = field(default_factory=lambda: [None] * 6)
    has_objects: bool = field(init=False)

    def __post_init__(self):
        self.has_objects = bool(np.any(self.geometry.material))


def entering_norms(directions: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Sum of w |cos| over the directions entering the box through each face, (6,) in [sr].

    A Lambertian face re-emitting irradiance E sends radiance rho E / norm into the box, so the
    re-emitted power equals rho E A exactly on the direction set.
    """
    norms = np.empty(6)
    for f in range(6):
        axis, side = divmod(f, 2)
        cos = directions[:, axis] * (1.0 if side else -1.0)
        norms[f] = np.sum(weights[cos < 0] * -cos[cos < 0])
    return norms


class Workspace:
    """Large arrays kept from one batch of bands to the next, by name.

    A fresh large array costs its first touch of every page, which on a virtual machine can
    cost more than the sweep that writes it; batches of a march reuse one set instead.  An
    array handed out stays valid until the same name is asked for again.
    """

    def __init__(self):
        self._flat: dict = {}

    def get(self, name: str, shape, dtype) -> np.ndarray:
        """An uninitialised C-contiguous array ``shape`` of ``dtype`` named ``name``."""
        dtype = np.dtype(dtype)
        size = int(np.prod(shape))
        flat = self._flat.get(name)
        if flat is None or flat.dtype != dtype or flat.size < size:
            flat = np.empty(size, dtype=dtype)
            self._flat[name] = flat
        return flat[:size].reshape(shape)

    def zeros(self, name: str, shape, dtype) -> np.ndarray:
        """As :meth:`get`, filled with zeros."""
        out = self.get(name, shape, dtype)
        out.fill(0)
        return out

    def stack(self, name: str, values: list) -> np.ndarray:
        """Per-band arrays stacked on a new last (band) axis, contiguous."""
        first = np.asarray(values[0])
        out = self.get(name, (*first.shape, len(values)), np.result_type(*values))
        for b, v in enumerate(values):
            out[..., b] = v
        return out


def _object_pairs(material: np.ndarray):
    """Medium voxel faces that look at an object voxel: the (6, nx, ny, nz) int32 pair index
    (-1 elsewhere), and each pair's face (P,) and medium voxel (P, 3)."""
    pair = np.full((6, *material.shape), -1, dtype=np.int32)
    faces, cells = [], []
    medium = material == 0
    if np.any(material):
        for f in range(6):
            axis, side = divmod(f, 2)
            neighbour = np.zeros_like(medium)
            src = [slice(None)] * 3
            dst = [slice(None)] * 3
            if side:
                dst[axis], src[axis] = slice(0, -1), slice(1, None)
            else:
                dst[axis], src[axis] = slice(1, None), slice(0, -1)
            neighbour[tuple(dst)] = material[tuple(src)] != 0
            idx = np.argwhere(medium & neighbour)
            pair[f][tuple(idx.T)] = np.arange(len(idx)) + len(cells)
            faces.extend([f] * len(idx))
            cells.extend(idx.tolist())
    return pair, np.array(faces, dtype=np.int64), np.array(cells, dtype=np.int64).reshape(-1, 3)


def object_pair_count(material: np.ndarray) -> int:
    """Number of medium voxel faces that look at an object voxel."""
    return len(_object_pairs(material)[1])


#: ``diamond`` keeps the exponential closure in every voxel of a grid with this many periodic
#: axes or more: there the lagged periodic inflows and diamond difference's undamped face
#: values make GMRES crawl (two axes: 253 sweeps against 32 for the same box with vacuum
#: faces) or stall (three axes).  It does so too with a direction set that has negative
#: weights (Lebedev 74, 230, 266): the fix-up's zero outflows make the radiance spiky in
#: angle, and a non-negative radiance then can have a negative scalar irradiance (found:
#: -1e-3 of the emitted power absorbed in a voxel).
DIAMOND_PERIODIC_AXES = 2


class TransportOperator:
    """``x -> K x (+ f)`` for a batch of bands; see the module docstring.

    Parameters
    ----------
    problems : list of BandProblem
        The bands of the batch (same geometry, directions and phase matrices).
    scheme : str
        Spatial closure, a key of :data:`solver.transport.sweep.SCHEMES`.
    workspace : Workspace, optional
        Where the large arrays live (default: a workspace of its own).
    thin_diamond : bool
        ``diamond``: diamond difference in the thin voxels too (default: the exponential
        closure there, :func:`solver.transport.sweep.thick_voxels`).
    """

    def __init__(self, problems: list, scheme: str = "diamond",
                 workspace: Workspace | None = None, thin_diamond: bool = False):
        p = problems[0]
        self.workspace = ws = Workspace() if workspace is None else workspace
        self.bands = nb = len(problems)
        self.scheme = SCHEMES[scheme]
        self.geometry = g = p.geometry
        nx, ny, nz = g.shape
        d, w = p.directions, p.weights
        self.directions, self.weights = d, w
        self.n = n = len(w)
        self.psi_shape = (n, nx, ny, nz, nb)
        # outgoing directions per face with their projected weights; emission normalisation
        self.out = []
        for f in range(6):
            axis, side = divmod(f, 2)
            cos = d[:, axis] * (1.0 if side else -1.0)
            out = cos > 0
            self.out.append((np.nonzero(out)[0], w[out] * cos[out]))
        self.norm = entering_norms(d, w)
        self.has_objects = p.has_objects
        self.object_pair, self.pair_face, self.pair_cell = _object_pairs(g.material)
        self.n_pairs = len(self.pair_face)
        self.layout = [("psi", self.psi_shape), ("x", (n, ny, nz, nb)), ("y", (n, nx, nz, nb)),
                       ("z", (n, nx, ny, nb)), ("obj", (n, self.n_pairs, nb))]
        self.unknowns = int(sum(np.prod(shape[:-1]) for _, shape in self.layout))
        self.sigma_t = ws.stack("sigma_t", [q.sigma_t for q in problems])
        count = len(p.components)
        assert all(len(q.components) == count for q in problems)
        # the phase matrix of a component is band-independent: one product for the batch
        self.matrices = [np.ascontiguousarray(m * w[None, :]) for m, _ in p.components]
        self.coefficients = [ws.stack(f"b{k}", [q.components[k][1] for q in problems])
                             .reshape(1, -1) for k in range(count)]
        self.face_kinds = [kind for kind, _ in p.faces]
        self.face_rho = np.array([[q.faces[f][1] for q in problems] for f in range(6)])
        self.object_reflectance = ws.stack("object_reflectance",
                                           [q.object_reflectance for q in problems])
        if nb == 1 and p.first_source.flags.c_contiguous:
            # one band: its own source, seen with a band axis (no copy of N x voxels reals)
            self.first_source = p.first_source[..., None]
        else:
            self.first_source = ws.stack("first_source", [q.first_source for q in problems])
        self.face_emission = [None if p.face_emission[f] is None
                              else ws.stack(f"face_emission{f}",
                                            [q.face_emission[f] for q in problems])
                              for f in range(6)]
        self.object_emission = ws.stack("object_emission", [q.object_emission for q in problems])
        self.reflections = [None if p.reflections[f] is None else ReflectingFace(
            [q.reflections[f] for q in problems], self.face_emission[f], g.face_shape(f))
            for f in range(6)]
        magnitudes, self.rho_index = direction_classes(d)
        self.sweep_spacing = sweep_spacing(
            g.shape, g.spacing, [self.face_kinds[2 * axis] == "periodic" for axis in range(3)])
        if self.scheme == SCHEMES["step"]:
            self.rho = np.ones((3, 1, 1, 1, 1, 1), dtype=np.float32)
        else:
            self.rho = exponential_weights(self.sigma_t, self.sweep_spacing, magnitudes)
        # diamond: which voxels take it (the others the exponential closure), and the fix-up
        # codes of every voxel, direction, axis and band (they only grow); none when no voxel
        # is thick enough
        self.thick, self.codes = None, None
        periodic = sum(self.face_kinds[2 * axis] == "periodic" for axis in range(3))
        if (self.scheme == SCHEMES["diamond"] and periodic < DIAMOND_PERIODIC_AXES
                and np.all(w > 0)):
            sigma_s = sum(b.reshape(self.sigma_t.shape) for b in self.coefficients)
            self.thick = (np.ones(self.sigma_t.shape, dtype=np.uint8) if thin_diamond
                          else thick_voxels(sigma_s, g.spacing))
            if np.any(self.thick):
                self.codes = np.zeros((*self.psi_shape[:4], 3, nb), dtype=np.uint16)
        # what the kernel runs: diamond without a thick voxel is the exponential closure
        self.kernel_scheme = (SCHEMES["exponential"] if self.scheme == SCHEMES["diamond"]
                              and self.codes is None else self.scheme)
        self.flagged = 0
        self._typed: dict = {}

    def _cast(self, dtype) -> dict:
        """The coefficients the sweep and the source need, in ``dtype`` (cast once)."""
        key = np.dtype(dtype).name
        if key not in self._typed:
            coef, signs = sweep_geometry(self.directions, self.sweep_spacing, dtype)
            self._typed[key] = {
                "coef": coef, "signs": signs,
                "sigma_t": self.sigma_t.astype(dtype),
                "matrices": [m.astype(dtype) for m in self.matrices],
                "coefficients": [b.astype(dtype) for b in self.coefficients],
            }
        return self._typed[key]

    def empty(self, name: str, dtype=np.float64) -> np.ndarray:
        """An uninitialised state (unknowns, bands) of the workspace."""
        return self.workspace.get(name, (self.unknowns, self.bands), dtype)

    def split(self, x: np.ndarray) -> dict:
        """Views of the parts of a state (unknowns, bands): ``psi``, outflows ``x``, ``y``,
        ``z``, ``obj``, each with the band axis last."""
        parts, start = {}, 0
        for name, shape in self.layout:
            size = int(np.prod(shape[:-1]))
            parts[name] = x[start:start + size].reshape(shape)
            start += size
        return parts

    def band_views(self, v: np.ndarray) -> dict:
        """Views of the parts of one band's state ``v`` (unknowns,), C-contiguous: ``psi``
        (N, nx, ny, nz), outflows ``x`` (N, ny, nz), ``y`` (N, nx, nz), ``z`` (N, nx, ny),
        ``obj`` (N, object pairs)."""
        assert v.ndim == 1 and v.flags.c_contiguous, "a band's state must be contiguous"
        parts, start = {}, 0
        for name, shape in self.layout:
            size = int(np.prod(shape[:-1]))
            parts[name] = v[start:start + size].reshape(shape[:-1])
            start += size
        return parts

    def band_scalar_flux(self, v: np.ndarray) -> np.ndarray:
        """Scalar flux sum_m w_m psi_m of one band's state ``v`` (unknowns,), (nx, ny, nz),
        in [W m^-2], accumulated in float64 whatever the type of ``v``.

        A plain loop, not BLAS: it runs between sweeps, where woken BLAS threads would keep
        spinning and take the cores from the next compiled kernel."""
        psi = self.band_views(np.ascontiguousarray(v))["psi"]
        return np.einsum("m,mijk->ijk", self.weights, psi, dtype=np.float64,
                         casting="same_kind")

    def band_add_isotropic(self, v: np.ndarray, delta: np.ndarray, faces: np.ndarray) -> None:
        """Add an isotropic scalar-flux correction to one band's state ``v`` in place.

        ``delta / sum(w)`` joins the radiance of every direction in every voxel, and the
        correction's face values ``faces / sum(w)`` join the radiance leaving through the box
        faces and towards object faces (the outflows carry the periodic and reflected inflow,
        so leaving them out would undo part of the correction at the next sweep).

        Parameters
        ----------
        v : numpy.ndarray
            (unknowns,) C-contiguous state, float32 or float64; the sums are cast to its type.
        delta : numpy.ndarray
            (nx, ny, nz) scalar-flux correction in [W m^-2].
        faces : numpy.ndarray
            (6, nx, ny, nz) its values on the six faces of every voxel (``solver.grid`` face
            order) in [W m^-2].
        """
        parts = self.band_views(v)
        total = float(np.sum(self.weights))
        parts["psi"] += (delta / total).astype(v.dtype)[None]
        d = self.directions
        for axis, name in enumerate("xyz"):
            lo = np.take(faces[2 * axis], 0, axis=axis) / total
            hi = np.take(faces[2 * axis + 1], -1, axis=axis) / total
            parts[name][d[:, axis] > 0] += hi.astype(v.dtype)[None]
            parts[name][d[:, axis] < 0] += lo.astype(v.dtype)[None]
        if self.n_pairs:
            c = self.pair_cell
            values = faces[self.pair_face, c[:, 0], c[:, 1], c[:, 2]] / total
            for f in range(6):
                sel = np.nonzero(self.pair_face == f)[0]
                if sel.size:
                    parts["obj"][np.ix_(self.out[f][0], sel)] += values[sel].astype(v.dtype)

    def face_irradiance(self, x: np.ndarray, f: int) -> np.ndarray:
        """Plane irradiance arriving at domain face ``f`` from inside, (n1, n2, bands),
        [W m^-2], accumulated in double precision."""
        idx, wc = self.out[f]
        out = self.split(x)["xyz"[f // 2]]
        return np.tensordot(wc, out[idx], axes=1)

    def _object_pair_irradiance(self, x: np.ndarray):
        """Per medium-object face pair: the irradiance arriving on the object face
        (pairs, bands) [W m^-2], that face's index (pairs,) and its object voxel (pairs, 3)."""
        obj = self.split(x)["obj"]
        irr = np.zeros((self.n_pairs, self.bands))
        for f in range(6):
            sel = self.pair_face == f
            if np.any(sel):
                idx, wc = self.out[f]
                irr[sel] = np.tensordot(wc, obj[idx][:, sel], axes=1)
        axis = self.pair_face // 2
        step = 2 * (self.pair_face % 2) - 1
        target = self.pair_cell.copy()
        target[np.arange(self.n_pairs), axis] += step
        return irr, self.pair_face ^ 1, target

    def object_irradiance(self, x: np.ndarray) -> np.ndarray:
        """Irradiance arriving on each face of each object voxel, (6, nx, ny, nz, bands),
        [W m^-2] (zero where no object face is)."""
        out = np.zeros((6, *self.geometry.shape, self.bands))
        if self.n_pairs:
            irr, face, cell = self._object_pair_irradiance(x)
            out[face, cell[:, 0], cell[:, 1], cell[:, 2]] = irr
        return out

    def scalar_irradiance(self, x: np.ndarray) -> np.ndarray:
        """Scalar irradiance sum_m w_m psi_m, (nx, ny, nz, bands), in [W m^-2] (double)."""
        return np.tensordot(self.weights, self.split(x)["psi"], axes=1)

    def scattering_source(self, x: np.ndarray) -> np.ndarray:
        """Elastic scattering source (N, nx, ny, nz, bands) in [W m^-3 sr^-1], in the type of
        ``x``: one product per phase component with the bands folded into its columns.

        The result lives in a buffer of the operator that the next call overwrites."""
        typed = self._cast(x.dtype)
        flat = self.split(x)["psi"].reshape(self.n, -1)
        ws, name = self.workspace, np.dtype(x.dtype).name
        src = ws.get(f"source_{name}", flat.shape, x.dtype)
        part = ws.get(f"part_{name}", flat.shape, x.dtype) if len(typed["matrices"]) > 1 else None
        flops = 2.0 * self.n * flat.size
        threads = SOURCE_THREADS if flops > PARALLEL_PRODUCT_FLOPS else 1
        with _blas().limit(limits=threads, user_api="blas"):
            for k, (matrix, b) in enumerate(zip(typed["matrices"], typed["coefficients"],
                                                strict=True)):
                target = src if k == 0 else part
                np.matmul(matrix, flat, out=target)
                target *= b
                if k > 0:
                    src += part
        return src.reshape(self.psi_shape)

    def apply(self, x: np.ndarray | None, external: bool, dtype=np.float64,
              out: np.ndarray | None = None, detect: bool = False,
              clip: bool = False) -> np.ndarray:
        """One batched sweep: ``K x`` (plus ``f`` when ``external``), in the type of ``x``
        (``dtype`` when ``x`` is None), into ``out`` (unknowns, bands) or a new state.

        With ``detect`` (``diamond`` only: a sweep of a radiance, not of a correction), every
        voxel-direction whose diamond outflow would be negative gets the set-to-zero fix-up,
        its lowered weights frozen for every later sweep; :attr:`flagged` counts them.  With
        ``clip`` as well, the source and the inflows of that sweep are clipped at zero (for
        fixed-point iterations only: it makes the sweep non-linear)."""
        g = self.geometry
        nx, ny, nz = g.shape
        n, nb = self.n, self.bands
        dtype = np.dtype(dtype if x is None else x.dtype)
        typed = self._cast(dtype)
        if x is None:
            src = self.workspace.zeros(f"source_{dtype.name}", self.psi_shape, dtype)
            parts = None
        else:
            src = self.scattering_source(x)
            parts = self.split(x)
        if external:
            src += self.first_source
        ws = self.workspace
        inflow = [ws.zeros(f"inflow_{axis}_{dtype.name}", shape, dtype) for axis, shape in
                  enumerate([(n, ny, nz, nb), (n, nx, nz, nb), (n, nx, ny, nb)])]
        obj = ws.get(f"object_out_{dtype.name}", (6, nx, ny, nz, nb), dtype)
        d = self.directions
        for f, kind in enumerate(self.face_kinds):
            axis, side = divmod(f, 2)
            if kind == "periodic":
                if parts is not None and side == 0:
                    inflow[axis][...] = parts["xyz"[axis]]
            elif kind == "lambertian":
                rad = np.zeros((*g.face_shape(f), nb))
                rho = self.face_rho[f]
                if parts is not None and np.any(rho > 0):
                    rad += rho * self.face_irradiance(x, f) / self.norm[f]
                if external and self.face_emission[f] is not None:
                    rad += self.face_emission[f]
                entering = d[:, axis] < 0 if side else d[:, axis] > 0
                inflow[axis][entering] = rad[None]
            elif kind == "reflecting":
                face = self.reflections[f]
                inflow[axis][face.entering] = face.inflow(
                    None if parts is None else parts["xyz"[axis]], external, dtype)
        obj.fill(0.0)
        if self.has_objects:
            if parts is not None:
                # only the object faces next to the medium receive light
                irr, face, cell = self._object_pair_irradiance(x)
                obj[face, cell[:, 0], cell[:, 1], cell[:, 2]] = (
                    self.object_reflectance[cell[:, 0], cell[:, 1], cell[:, 2]] * irr
                    / self.norm[face ^ 1][:, None])
            if external:
                obj += self.object_emission
        detect = detect and self.codes is not None
        if clip and detect:
            # a fixed-point sweep of a radiance: what lights it cannot be negative, even where
            # the iterate (a sum of linear diamond sweeps) dips below zero
            np.maximum(src, 0.0, out=src)
            for a in inflow:
                np.maximum(a, 0.0, out=a)
            np.maximum(obj, 0.0, out=obj)
        new = np.empty((self.unknowns, nb), dtype) if out is None else out
        parts = self.split(new)
        self.flagged += sweep(typed["coef"], typed["signs"], typed["sigma_t"], g.material, src,
                              inflow[0], inflow[1], inflow[2], obj, self.object_pair,
                              parts["psi"], parts["x"], parts["y"], parts["z"], parts["obj"],
                              self.kernel_scheme, self.rho, self.rho_index, self.thick,
                              self.codes, detect)
        return new
