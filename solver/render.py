"""Camera images of a solved field: rays marched through the voxels (the seed paper's TRAMPA).

A pinhole camera casts one ray per pixel.  Each ray is marched through the voxels by the voxel
walk of the uncollided rays, with the exact path length in every voxel (compiled in
:mod:`solver.transport.viewrays`), and collects, attenuated by the optical depth of
c = a + b back to the camera, the radiance source toward the camera, -Omega for a ray along
Omega:

``multiple``
    Light scattered out of the saved collided radiance (``radiance.vti``), *gathered* with the
    phase function toward the camera,
    S(-Omega) = sum_k b_k sum_m w_m p_k(Omega_m . -Omega) psi_m, where p_k are the cell means of
    each phase component on the direction set (as the solver discretises them) normalised so
    that sum_m w_m p_k = 1, tabulated on :data:`VIEW_TABLE` view directions (the nearest one
    is taken, within about 2.5 degrees).  Gathered once per voxel, toward the camera from the
    voxel's centre (a voxel spans a few degrees seen from the camera, the ordinates of the
    collided field tens); per pixel in a box with periodic faces, where one voxel is seen
    along many directions.  Constant in a voxel, integrated in closed form.
``single``
    Single scattering of the *uncollided* light of every source, with the whole phase function
    and scattering coefficient (see :class:`solver.problem.ViewOptics`):
    b_k p_k(Omega_src . -Omega) P / (4 pi r^2) exp(-tau(src -> x)) for a point source and
    b_k p_k(d . -Omega) E exp(-tau(entry -> x)) for a beam.  tau = kappa r, r the exact
    distance to the source (for a beam, back to its entry face) and kappa the mean extinction
    along the path, computed by a DDA from every voxel corner and interpolated trilinearly
    (over the corners the light reaches, with their share as a factor): exact in a homogeneous
    medium, shadow edges smooth at the voxel size.  Sampled by the midpoint rule on
    sub-intervals no longer than a quarter of the distance to a point source.
``emission``
    Isotropic inelastic emission, ``inelastic_emission / (4 pi V)``.
``surfaces``
    Lambertian surfaces the ray ends on, exitance / pi: objects (``surfaces.vtm``) and
    Lambertian box faces (``boundary.vtm``, ``reflected``).

A ray ends on an object, on a Lambertian or vacuum face, or when its transmittance is below
``1e-7`` in every band; periodic faces wrap it around.  A camera outside the box sees into it
through any face (the outer side of a wall is not modelled: walls are cut away when seen from
outside); along periodic axes the box is an infinite layer, so a camera beside or above the box
sees the layer continue.  Uncollided light of a point source is followed along the straight
path inside the box only (its images through periodic faces are left out); a beam is followed
back through periodic faces to the face it enters.  Sources themselves (point-like, collimated)
are not drawn.

Coefficients and phase functions are those the solver used, under the scene's forward-peak
treatment (``quadrature.peak``; see :class:`solver.problem.ViewOptics`), read from the run's
saved optics (``Result.optics``, ``optics.vti``; see :meth:`solver.problem.Problem.saved_optics`),
so each term is rendered with the optics the saved radiance was solved with, and a run folder
renders on its own: the scene's input files (tabulated phase functions, chlorophyll fields) are
not read again.  The phase functions are their saved tables (:data:`solver.problem.PHASE_NODES`
angles, linear in sqrt(angle) between them) in every term.

Without ``radiance.vti`` the ``multiple`` term is left out with a warning: save the radiance
with ``cordis run --save-radiance`` (``solve(scene, radiance=True)``) for complete images.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Collection, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from solver.optics.phase import discretize_from
from solver.problem import Problem, TablePhase, ViewOptics
from solver.quadrature import make_directions
from solver.result import Result
from solver.scene import Camera, Scene
from solver.transport.viewrays import (
    PERIODIC,
    gather_voxels,
    march_rays,
    nearest_direction,
    source_transmission,
)
from solver.viewfaces import cells_last, face_kinds, object_exitance, wall_exitance
from solver.vtkfile import write_fields

TERMS = ("multiple", "single", "emission", "surfaces")
#: Parts the rays are marched in when a progress callback is given.
PROGRESS_CHUNKS = 20


@dataclass(frozen=True)
class SpectralImage:
    """A rendered spectral image.

    Parameters
    ----------
    radiance : numpy.ndarray
        Radiance reaching the camera, shape (bands, height, width), in [W m^-2 sr^-1] per band;
        row 0 is the top of the image.
    wavelengths : numpy.ndarray
        Band centres, shape (bands,), in [nm].
    band_widths : numpy.ndarray
        Band widths, shape (bands,), in [nm].
    camera : solver.scene.Camera
        The camera that took it.
    """

    radiance: np.ndarray
    wavelengths: np.ndarray
    band_widths: np.ndarray
    camera: Camera

    @property
    def shape(self) -> tuple[int, int]:
        """Image (height, width) in pixels."""
        return int(self.radiance.shape[1]), int(self.radiance.shape[2])


def make_camera(
    scene: Scene | Result | None = None,
    *,
    position: Sequence[float] | None = None,
    look_at: Sequence[float] | None = None,
    up: Sequence[float] | None = None,
    fov: float | None = None,
    resolution: Sequence[int] | None = None,
) -> Camera:
    """Camera from a scene's ``[camera]`` with any of its entries overridden.

    Without a ``[camera]``, the default looks at the box centre from one box depth in front of
    the ``y-`` face, z up, 60 degrees, 320 x 240 pixels.

    Parameters
    ----------
    scene : Scene or Result, optional
        Scene, or saved run, whose camera (and box, for the default) is used.
    position, look_at : sequence of float, optional
        Eye and target (x, y, z) in [m].
    up : sequence of float, optional
        Up vector.
    fov : float, optional
        Vertical field of view in [degrees], in (0, 180).
    resolution : sequence of int, optional
        (width, height) in pixels.

    Raises
    ------
    ValueError
        A bad override, named by its camera key.
    """
    base, size = _scene_camera(scene)
    if base is None:
        centre = 0.5 * size
        base = Camera(position=centre - np.array([0.0, size[1], 0.0]), look_at=centre,
                      up=np.array([0.0, 0.0, 1.0]))
    cam = Camera(
        position=_vector(position, base.position, "camera.position"),
        look_at=_vector(look_at, base.look_at, "camera.look_at"),
        up=_vector(up, base.up, "camera.up"),
        fov=float(base.fov if fov is None else fov),
        resolution=tuple(int(n) for n in (base.resolution if resolution is None else resolution)),
    )
    if not 0.0 < cam.fov < 180.0:
        raise ValueError(f"camera.fov: must lie in (0, 180) degrees, got {cam.fov}")
    if len(cam.resolution) != 2 or min(cam.resolution) < 1:
        raise ValueError(f"camera.resolution: must be two positive integers, got {cam.resolution}")
    forward = cam.look_at - cam.position
    if np.linalg.norm(forward) == 0:
        raise ValueError(f"camera.look_at: equals camera.position {cam.position.tolist()}")
    if np.linalg.norm(np.cross(forward, cam.up)) < 1e-9 * np.linalg.norm(forward):
        raise ValueError(f"camera.up: parallel to the viewing direction, got {cam.up.tolist()}")
    return cam


def _scene_camera(scene: Scene | Result | None) -> tuple[Camera | None, np.ndarray]:
    """The ``[camera]`` (or None) and the box size [m] of a scene or a saved run."""
    if scene is None:
        return None, np.ones(3)
    if isinstance(scene, Scene):
        return scene.camera, np.asarray(scene.grid.size, dtype=float)
    size = np.asarray(scene.shape) * np.asarray(scene.spacing, dtype=float)
    saved = scene.optics.get("camera")
    if saved is None:
        return None, size
    camera = Camera(position=saved[0:3].copy(), look_at=saved[3:6].copy(), up=saved[6:9].copy(),
                    fov=float(saved[9]), resolution=(int(saved[10]), int(saved[11])))
    return camera, size


def _vector(value, default, key: str) -> np.ndarray:
    out = np.asarray(default if value is None else value, dtype=float)
    if out.shape != (3,) or not np.all(np.isfinite(out)):
        raise ValueError(f"{key}: must be three finite numbers, got {value!r}")
    return out


def pixel_directions(camera: Camera) -> np.ndarray:
    """Unit ray directions of the pixel centres, shape (height, width, 3).

    The image plane lies at unit distance along the viewing direction and spans
    2 tan(fov / 2) vertically; row 0 is the top, column 0 the left.
    """
    width, height = camera.resolution
    forward = camera.look_at - camera.position
    forward = forward / np.linalg.norm(forward)
    right = np.cross(forward, camera.up)
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    half = math.tan(math.radians(camera.fov) / 2.0)
    u = ((np.arange(width) + 0.5) / width * 2.0 - 1.0) * half * width / height
    v = (1.0 - (np.arange(height) + 0.5) / height * 2.0) * half
    d = forward + u[None, :, None] * right + v[:, None, None] * up
    return d / np.linalg.norm(d, axis=2, keepdims=True)


def render(
    result: Result,
    camera: Camera | None = None,
    *,
    terms: Collection[str] = TERMS,
    problem: Problem | None = None,
    progress=None,
) -> SpectralImage:
    """Render the radiance reaching a pinhole camera in every band.

    Parameters
    ----------
    result : Result
        A solved or saved run (``solver.load(outdir)``); ``radiance`` is needed for the
        ``multiple`` term.
    camera : solver.scene.Camera, optional
        Default: the run's ``[camera]`` (see :func:`make_camera`).
    terms : collection of str
        Contributions to include, any of ``TERMS`` (all by default; see the module notes).
    problem : Problem, optional
        The problem solved, for a run without saved optics (default: ``result.optics``).
    progress : callable, optional
        Called as ``progress(done, total, text)`` as the image rows are marched (in
        :data:`PROGRESS_CHUNKS` parts).

    Returns
    -------
    SpectralImage
        Radiance, shape (bands, height, width), in [W m^-2 sr^-1].

    Raises
    ------
    ValueError
        For unknown terms, or a run that carries no optics when no ``problem`` is given.

    Examples
    --------
    >>> import solver
    >>> from solver.render import render
    >>> scene = solver.Scene.from_dict({
    ...     "grid": {"size": [1.0, 1.0, 1.0], "shape": [4, 4, 4]},
    ...     "spectrum": {"wavelengths": [550.0], "width": 10.0},
    ...     "medium": {"absorption": 0.5, "scattering": 1.0},
    ...     "source": [{"type": "point", "position": [0.5, 0.5, 0.5], "power": 1.0}],
    ...     "camera": {"position": [0.5, -1.0, 0.5], "look_at": [0.5, 0.5, 0.5],
    ...                "resolution": [8, 6]},
    ... })
    >>> image = render(solver.solve(scene, radiance=True))
    >>> image.radiance.shape                 # (bands, height, width) [W m^-2 sr^-1]
    (1, 6, 8)
    """
    unknown = set(terms) - set(TERMS)
    if unknown:
        raise ValueError(f"terms: unknown {sorted(unknown)}; expected a subset of {TERMS}")
    optics = problem.saved_optics() if problem is not None else result.optics
    if not optics:
        raise ValueError(
            "optics: the run carries no saved optics (no optics.vti); solve it again, or pass "
            "problem=Problem.from_scene(scene.for_solve(True)) (the problem of a solve that "
            "kept its radiance)"
        )
    camera = make_camera(result) if camera is None else camera
    use = {t: t in terms for t in TERMS}
    if use["multiple"] and result.radiance is None:
        warnings.warn(
            "render: the run has no radiance.vti, so multiply scattered light is left out; "
            "run `cordis run --save-radiance` (solve(scene, radiance=True)) for a full image",
            stacklevel=2,
        )
        use["multiple"] = False
    width, height = camera.resolution
    dirs = np.ascontiguousarray(pixel_directions(camera).reshape(-1, 3))
    inputs = _Inputs(result, optics, dirs, use, camera)
    out = np.zeros((dirs.shape[0], result.nbands))
    flags = np.array([inputs.per_pixel, use["single"], bool(inputs.volume_source.any()),
                      use["surfaces"]])
    parts = np.array_split(np.arange(dirs.shape[0]), PROGRESS_CHUNKS if progress else 1)
    for done, rays in enumerate(parts, start=1):
        if rays.size == 0:
            continue
        chunk = slice(int(rays[0]), int(rays[-1]) + 1)
        gather = inputs.gather[:, chunk] if inputs.per_pixel else inputs.gather
        march_rays(np.asarray(camera.position, dtype=float), dirs[chunk], inputs.spacing,
                   inputs.material, inputs.c, inputs.kappa, inputs.visible,
                   np.ascontiguousarray(gather), inputs.b_gather, inputs.b_single, inputs.psi,
                   inputs.volume_source, inputs.phase_table, inputs.point_pos,
                   inputs.point_power, inputs.beam_dir, inputs.beam_face,
                   inputs.beam_irradiance, inputs.face_kind, inputs.wall,
                   inputs.object_exitance, flags, out[chunk])
        if progress is not None:
            progress(done, len(parts), f"{width} x {height} pixels")
    radiance = out.T.reshape(result.nbands, height, width)
    return SpectralImage(radiance, np.asarray(result.wavelengths, dtype=float).copy(),
                         np.asarray(result.band_widths, dtype=float).copy(), camera)


#: View directions on which the multiple term's gather rows are tabulated (Lebedev; each
#: view direction takes the nearest, within about 2.5 degrees).
VIEW_TABLE = 2030
#: Phase tables of recent renders, kept with the cap energies computed on them (a run
#: rendered again, from another camera, reuses them).
_TABLE_PHASES: dict[bytes, TablePhase] = {}


def _table_phase(values: np.ndarray) -> TablePhase:
    """The :class:`TablePhase` of a saved phase table, the same object for the same values."""
    key = np.ascontiguousarray(values, dtype=float).tobytes()
    phase = _TABLE_PHASES.get(key)
    if phase is None:
        if len(_TABLE_PHASES) >= 8:
            _TABLE_PHASES.pop(next(iter(_TABLE_PHASES)))
        phase = _TABLE_PHASES[key] = TablePhase(values)
    return phase


class _Inputs:
    """Arrays of the compiled ray march, cell-major with the band (and direction) axis last.

    The multiple term is gathered once per voxel, toward the camera from the voxel's centre,
    and enters the march as a volume source constant in the voxel (a voxel seen from
    the camera spans a few degrees, the collided field's ordinates tens); in a box with
    periodic faces, where one voxel is seen along many directions, it is gathered per pixel.
    """

    def __init__(self, result: Result, saved: dict, dirs: np.ndarray, use: dict[str, bool],
                 camera: Camera):
        nb = result.nbands
        shape = result.shape
        self.spacing = np.asarray(result.spacing, dtype=float)
        self.material = np.ascontiguousarray(result.material, dtype=np.int32)
        optics = ViewOptics(saved, result.material, result.a)
        self.c = cells_last(optics.c_view)
        self.b_single = np.ascontiguousarray(np.stack([cells_last(b) for b in optics.b_single]))
        self.b_gather = np.ascontiguousarray(np.stack([cells_last(b) for b in optics.b_gather]))
        self.phase_table = optics.phase_single
        self.point_pos = saved.get("point_position", np.zeros((0, 3)))
        self.point_power = saved.get("point_power", np.zeros((0, nb)))
        self.beam_dir = saved.get("beam_direction", np.zeros((0, 3)))
        self.beam_face = saved.get("beam_face", np.zeros(0)).astype(np.int64)
        self.beam_irradiance = saved.get("beam_irradiance", np.zeros((0, nb)))
        self.face_kind = face_kinds(saved)
        self.wall = wall_exitance(result)
        self.object_exitance = object_exitance(result)
        n_sources = self.point_pos.shape[0] + self.beam_dir.shape[0] if use["single"] else 0
        nodes = tuple(n + 1 for n in shape)
        self.kappa = np.zeros((n_sources, *nodes, nb))
        self.visible = np.zeros((n_sources, *nodes))
        if n_sources:
            source_transmission(self.point_pos, self.beam_dir, self.beam_face, self.spacing,
                                self.material, cells_last(optics.c_uncollided),
                                self.face_kind, self.kappa, self.visible)
        volume = float(np.prod(self.spacing))
        self.volume_source = np.zeros((*shape, nb))
        if use["emission"]:
            self.volume_source += cells_last(result.inelastic_emission / (4.0 * np.pi * volume))
        n_dir = result.weights.size
        self.per_pixel = False
        self.gather = np.zeros((len(optics.phase_gather), 1, n_dir))
        self.psi = np.zeros((1, 1, 1, nb, n_dir))
        if use["multiple"]:
            w = np.asarray(result.weights, dtype=float)
            table = make_directions("lebedev", VIEW_TABLE).directions
            periodic = bool(np.any(self.face_kind == PERIODIC))
            if periodic:
                toward = -dirs
            else:
                centres = np.stack(np.meshgrid(
                    *[(np.arange(n) + 0.5) * d for n, d in zip(shape, self.spacing, strict=True)],
                    indexing="ij"), axis=-1).reshape(-1, 3)
                toward = np.asarray(camera.position, dtype=float) - centres
                toward /= np.maximum(np.linalg.norm(toward, axis=1, keepdims=True), 1e-300)
            nearest = np.empty(toward.shape[0], dtype=np.int64)
            nearest_direction(np.ascontiguousarray(toward), table, nearest)
            # rows only of the table directions some voxel or pixel takes
            used, index = np.unique(nearest, return_inverse=True)
            rows = [(discretize_from(_table_phase(p), result.directions, w, table[used])
                     * w[None, :])[index] for p in optics.phase_gather]
            if periodic:
                self.per_pixel = True
                self.gather = np.ascontiguousarray(np.stack(rows))
                self.psi = np.ascontiguousarray(np.moveaxis(result.radiance, (0, 1), (3, 4)))
            else:
                for q, r in enumerate(rows):
                    # the saved radiance (bands, N, nx, ny, nz) in whatever memory order it has
                    gather_voxels(result.radiance, np.ascontiguousarray(r),
                                  np.ascontiguousarray(self.b_gather[q]), self.volume_source)


def save_spectral(image: SpectralImage, path: str | Path) -> Path:
    """Write a spectral image: ``.npy`` (the radiance array, (bands, height, width) in
    [W m^-2 sr^-1]) or ``.vti`` (a flat image, one cell component per band named like
    ``440nm``, field data ``wavelength_nm`` and ``band_width_nm``, row 0 at the top as y = H-1).

    Parameters
    ----------
    image : SpectralImage
    path : str or pathlib.Path
        Target file, ending in ``.npy`` or ``.vti``.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    path = Path(path)
    if path.suffix == ".npy":
        np.save(path, image.radiance)
        return path
    if path.suffix != ".vti":
        raise ValueError(f"path: a spectral image is written as .npy or .vti, got {str(path)!r}")
    flipped = image.radiance[:, ::-1, :].transpose(0, 2, 1)[..., np.newaxis]
    return write_fields(
        path,
        spacing=np.ones(3),
        wavelengths=image.wavelengths,
        banded={"radiance": flipped},
        field_data={"wavelength_nm": image.wavelengths, "band_width_nm": image.band_widths},
    )
