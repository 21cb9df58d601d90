"""The :class:`Scene`: every section of a scene, checked together.

Examples
--------
>>> from solver.scene import Bands, CustomMedium, Grid, PointSource
>>> scene = Scene(
...     grid=Grid(size=(1.0, 1.0, 1.0), shape=(2, 2, 2)),
...     spectrum=Bands(wavelengths=[440.0, 550.0], width=10.0),
...     medium=CustomMedium(absorption=[0.1, 0.2], scattering=1.0),
...     sources=[PointSource(position=(0.5, 0.5, 0.5), power=2.0)],
... )
>>> scene.sources[0].power.tolist()
[1.0, 1.0]
>>> scene.with_values({"medium.absorption": 0.3}).medium.absorption.tolist()
[0.3, 0.3]
>>> scene.with_values({"medium.absorbtion": 0.3})
Traceback (most recent call last):
...
solver.scene.keys.SceneError: medium.absorbtion: unknown key (did you mean "absorption"?)
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from solver.faces import FACES
from solver.scene.bands import Bands
from solver.scene.boundaries import Boundary, Vacuum, boundary_from_table
from solver.scene.camera import Camera
from solver.scene.grid import Grid
from solver.scene.keys import SceneError, Table, did_you_mean, plain, set_path
from solver.scene.lights import source_from_table
from solver.scene.medium import Medium, medium_from_table
from solver.scene.objects import Box
from solver.scene.options import Fluorescence, Quadrature, SolverOptions
from solver.scene.reading import read_toml, resolved
from solver.scene.sources import PointSource, Source

#: Top-level keys of a scene, in the order :meth:`Scene.to_dict` writes them.
SECTIONS = (
    "title", "grid", "spectrum", "medium", "fluorescence", "source", "boundary", "surface",
    "object", "quadrature", "solver", "camera",
)

#: Fluorescence process -> the absorber of ``Optics.absorbers`` that excites it.
EXCITING_ABSORBER = {"chlorophyll": "phytoplankton", "cdom": "cdom"}


@dataclass(frozen=True, eq=False, kw_only=True)
class Scene:
    """A complete, validated scene.

    Build one from a TOML file (:meth:`from_toml`), from a dict with the TOML layout
    (:meth:`from_dict`) or from the section objects.  Per-band values of the sections are
    resolved onto the band grid of ``spectrum`` here, and every check that involves more than
    one section is made here, with the key path of the entry at fault.

    Parameters
    ----------
    grid : Grid
    spectrum : Bands
    medium : Medium
        :class:`CustomMedium`, :class:`PureWater` or :class:`Case1Water`.
    sources : sequence of Source
        :class:`PointSource` and :class:`Beam`; at least one.
    boundary : dict, optional
        Face name (``FACES``) -> :class:`Boundary`; faces left out are :class:`Vacuum`.
    objects : sequence of Box, optional
    quadrature : Quadrature, optional
    solver : SolverOptions, optional
    fluorescence : Fluorescence, optional
    camera : Camera or None, optional
    title : str, optional
        Free text.
    base_dir : pathlib.Path or None, optional
        Folder relative paths in the scene were resolved against.
    radiance : bool, optional
        Whether the solve of this scene keeps its radiance (:meth:`solve_quadrature` and
        :meth:`solve_thin_voxels` then choose their ``"auto"`` values for it); not part of the
        scene's TOML.  The solve sets it
        (:meth:`for_solve`).

    Each section may also be given as its TOML table (a dict, or a list of tables for
    ``sources`` and ``objects``).

    Raises
    ------
    SceneError
        For the first problem found, with its key path.
    """

    grid: Grid
    spectrum: Bands
    medium: Medium
    sources: tuple
    boundary: dict = field(default_factory=dict)
    objects: tuple = ()
    quadrature: Quadrature = field(default_factory=Quadrature)
    solver: SolverOptions = field(default_factory=SolverOptions)
    fluorescence: Fluorescence = field(default_factory=Fluorescence)
    camera: Camera | None = None
    title: str = ""
    base_dir: Path | None = None
    radiance: bool = field(default=False, repr=False)

    def __post_init__(self) -> None:
        if not isinstance(self.title, str):
            raise SceneError(f"title: must be a string, got {self.title!r}")
        folder = self.base_dir
        grid = _section(self.grid, Grid, "grid")
        bands = _section(self.spectrum, Bands, "spectrum")
        medium = medium_from_table(self.medium, base_dir=folder).bind(bands, grid)
        fluorescence = _section(self.fluorescence, Fluorescence, "fluorescence")
        _check_fluorophores(fluorescence, medium)
        boundary = _boundary(self.boundary, bands)
        objects = _objects(self.objects, bands, grid, boundary)
        sources = _sources(self.sources, bands, grid, boundary, objects)
        quadrature = _section(self.quadrature, Quadrature, "quadrature")
        solver = _section(self.solver, SolverOptions, "solver")
        camera = None if self.camera is None else _section(self.camera, Camera, "camera")
        for name, value in (
            ("grid", grid), ("spectrum", bands), ("medium", medium),
            ("fluorescence", fluorescence), ("boundary", boundary), ("objects", objects),
            ("sources", sources), ("quadrature", quadrature), ("solver", solver),
            ("camera", camera),
        ):
            object.__setattr__(self, name, value)

    def periodic_axes(self) -> int:
        """How many axes have periodic faces (2 for a horizontally infinite layer)."""
        return sum(self.boundary[f"{axis}-"].type == "periodic" for axis in "xyz")

    def for_solve(self, radiance: bool) -> Scene:
        """This scene as a solve that keeps its radiance (or not) sees it: the same sections,
        its ``"auto"`` directions chosen for that (at least ``RADIANCE_DIRECTIONS`` where the
        radiance is kept)."""
        if bool(self.radiance) == bool(radiance):
            return self
        return replace(self, radiance=bool(radiance))

    def solve_thin_voxels(self) -> str:
        """The closure of the thin voxels the solve uses: ``[solver] thin_voxels`` with
        ``"auto"`` chosen, diamond difference where the radiance is kept (it is looked at
        direction by direction, in images and radiance fields, and its boundary layers next to
        open faces need it), the exponential closure otherwise (README, "The spatial
        scheme")."""
        choice = self.solver.thin_voxels
        if choice == "auto":
            return "diamond" if self.radiance else "exponential"
        return choice

    def solve_quadrature(self) -> Quadrature:
        """The quadrature the solve uses: :attr:`quadrature` with its ``"auto"`` values chosen
        for this scene (:meth:`Quadrature.resolve`): the direction count from the asymmetry
        factor of the sharpest elastic phase function of the medium (and at least
        ``SEA_SURFACE_DIRECTIONS`` under a sea surface, ``RADIANCE_DIRECTIONS`` where the
        radiance of a box with at most one periodic axis is kept: for images), the peak
        treatment from the kinds of sources."""
        cached = self.__dict__.get("_solve_quadrature")
        if cached is None:
            cached = self.quadrature.resolve(
                asymmetry=sharpest_asymmetry(self.medium),
                point_sources_only=all(isinstance(s, PointSource) for s in self.sources),
                sea_surface=self.boundary["z+"].type == "sea_surface",
                radiance=bool(self.radiance) and self.periodic_axes() < 2)
            self.__dict__["_solve_quadrature"] = cached
        return cached

    @classmethod
    def from_toml(cls, path: str | Path) -> Scene:
        """Read and validate a scene file.

        Parameters
        ----------
        path : str or pathlib.Path
            TOML scene file; relative paths inside it are relative to its folder.

        Raises
        ------
        SceneError
            When the file is missing, not a regular file, larger than 16 MiB, not UTF-8 (byte
            offset in the message), not valid TOML (file and line), nested more than 32 deep
            (:mod:`solver.scene.reading`) or describes an invalid scene.
        """
        path = resolved(path, what="scene file")
        data = read_toml(path, what="scene file")
        return cls.from_dict(data, base_dir=path.parent)

    @classmethod
    def from_dict(cls, data: dict[str, Any], *, base_dir: str | Path | None = None) -> Scene:
        """Validate a scene given as a dict with the TOML layout.

        Parameters
        ----------
        data : dict
            Same keys as the TOML file.
        base_dir : str or pathlib.Path, optional
            Folder for relative paths (default: the current folder).
        """
        folder = Path(base_dir if base_dir is not None else Path.cwd()).expanduser().resolve()
        top = Table(data, "", SECTIONS)
        grid = Grid.from_table(top.table("grid"))
        bands = Bands.from_table(top.table("spectrum"))
        medium = medium_from_table(top.table("medium"), base_dir=folder)
        fluorescence = Fluorescence.from_table(top.table("fluorescence", {}))
        boundary = _boundary_tables(top.table("boundary", {}))
        if "surface" in top.data:
            boundary["z+"] = _surface_table(top.get("surface"), boundary)
        objects = [Box.from_table(item, key=f"object[{n}]")
                   for n, item in enumerate(_items(top.get("object", []), "object"))]
        sources = [source_from_table(item, key=f"source[{n}]", boundary=boundary)
                   for n, item in enumerate(_items(top.get("source", []), "source"))]
        camera = top.get("camera", None)
        return cls(
            title=top.get("title", ""), grid=grid, spectrum=bands, medium=medium,
            fluorescence=fluorescence, boundary=boundary, objects=objects, sources=sources,
            quadrature=Quadrature.from_table(top.table("quadrature", {})),
            solver=SolverOptions.from_table(top.table("solver", {})),
            camera=None if camera is None else Camera.from_table(camera), base_dir=folder,
        )

    def to_dict(self) -> dict:
        """The scene as a plain, TOML-writable dict with the TOML layout: defaults filled in,
        paths absolute, per-band values as they were given; :meth:`from_dict` reads it back
        to the same scene."""
        data = {
            "title": self.title,
            "grid": self.grid.to_table(),
            "spectrum": self.spectrum.to_table(),
            "medium": self.medium.to_table(),
            "fluorescence": self.fluorescence.to_table(),
            "source": [s.to_table() for s in self.sources],
            "boundary": {face: self.boundary[face].to_table() for face in FACES},
            "object": [o.to_table() for o in self.objects],
            "quadrature": self.quadrature.to_table(),
            "solver": self.solver.to_table(),
        }
        if self.camera is not None:
            data["camera"] = self.camera.to_table()
        return plain(data)

    def to_toml(self) -> str:
        """The scene as TOML text (:meth:`to_dict`)."""
        import tomli_w

        return tomli_w.dumps(self.to_dict())

    def replace(self, **changes: Any) -> Scene:
        """A copy of the scene with top-level sections replaced, re-validated.

        Parameters
        ----------
        **changes
            TOML section name (``fluorescence``, ``source`` ...) -> the new section, as a
            table (TOML layout) or as section objects (``solver=SolverOptions(...)``).
        """
        data = self.to_dict()
        for name, value in changes.items():
            data[name] = _as_table(value)
        return Scene.from_dict(data, base_dir=self.base_dir)

    def with_values(self, values: dict[str, Any]) -> Scene:
        """A copy of the scene with single values changed, re-validated.

        Parameters
        ----------
        values : dict
            Dotted key path into the TOML layout -> new value, e.g. ``{"medium.chlorophyll":
            2.0, "source[0].power": 3.0}``; ``[i]`` indexes a list (from 0).

        Raises
        ------
        SceneError
            For a path the scene does not have, or a value it refuses, naming the key path.
        """
        data = self.to_dict()
        for path, value in values.items():
            data = set_path(data, path, _as_table(value))
        return Scene.from_dict(data, base_dir=self.base_dir)


def _as_table(value: Any) -> Any:
    """A section object (or a list of them) as its TOML table; other values unchanged."""
    if isinstance(value, list | tuple) and any(hasattr(v, "to_table") for v in value):
        return [_as_table(v) for v in value]
    return plain(value.to_table()) if hasattr(value, "to_table") else value


def _section(value: Any, cls: type, key: str) -> Any:
    """A section object of class ``cls``, read from its table when given as a dict."""
    if isinstance(value, cls):
        return value
    if isinstance(value, dict):
        return cls.from_table(value, key=key)
    raise SceneError(f"{key}: must be a {cls.__name__} or a table, got {value!r}")


def _items(value: Any, key: str) -> list:
    """An array of tables (``[[source]]``, ``[[object]]``); one table counts as one entry."""
    items = [value] if isinstance(value, dict | Source | Box) else value
    if not isinstance(items, list | tuple):
        raise SceneError(f"{key}: must be an array of tables ([[{key}]]), got {value!r}")
    return list(items)


def _boundary_tables(data: dict) -> dict[str, Boundary]:
    """``[boundary]`` read face by face."""
    t = Table(data, "boundary", FACES)
    return {face: boundary_from_table(value, key=t.key(face)) for face, value in t.data.items()}


def _surface_table(value: Any, boundary: dict[str, Boundary]) -> Boundary:
    """``[surface]``: the sea surface of the ``z+`` face given as its own table (the same keys
    as ``boundary."z+" = { type = "sea_surface", ... }``, which :meth:`Scene.to_dict` writes)."""
    if "z+" in boundary:
        raise SceneError('surface: the sea surface is the condition of "z+"; give it as '
                         '[surface] or as boundary."z+", not both')
    if not isinstance(value, dict):
        raise SceneError(f"surface: must be a table (model, refractive_index, wind_speed), "
                         f"got {value!r}")
    table = dict(value)
    kind = table.pop("type", "sea_surface")
    if kind != "sea_surface":
        raise SceneError(f'surface.type: must be "sea_surface", got {kind!r}')
    return boundary_from_table({"type": "sea_surface", **table}, key="surface")


def _boundary(given: Any, bands: Bands) -> dict[str, Boundary]:
    """One condition per face, vacuum where left out; periodic faces come in pairs."""
    if not isinstance(given, dict):
        raise SceneError(f"boundary: must be a table of face -> condition, got {given!r}")
    for face in given:
        if face not in FACES:
            raise SceneError(f"boundary.{face}: unknown key{did_you_mean(face, FACES)}")
    boundary = {
        face: boundary_from_table(given.get(face, Vacuum()), key=f"boundary.{face}").bind(
            f"boundary.{face}", bands)
        for face in FACES
    }
    for face in FACES:
        partner = face[0] + ("+" if face[1] == "-" else "-")
        if boundary[face].type == "periodic" and boundary[partner].type != "periodic":
            raise SceneError(
                f'boundary.{face}: "periodic" needs "{partner}" periodic too, '
                f'got "{boundary[partner].type}"'
            )
    return boundary


def _objects(given: Any, bands: Bands, grid: Grid, boundary: dict) -> tuple[Box, ...]:
    """The boxes, inside the grid, off the periodic faces, with distinct names."""
    objects, names = [], set()
    for n, item in enumerate(_items(given, "object")):
        key = f"object[{n}]"
        obj = _section(item, Box, key).bind(key, n, bands, grid, boundary)
        if obj.name in names:
            raise SceneError(f'{key}.name: "{obj.name}" is already the name of another object')
        names.add(obj.name)
        objects.append(obj)
    return tuple(objects)


def _sources(
    given: Any, bands: Bands, grid: Grid, boundary: dict, objects: tuple
) -> tuple[Source, ...]:
    """The light sources (at least one), each checked against the rest of the scene."""
    items = _items(given, "source")
    if not items:
        raise SceneError("source: the scene needs at least one [[source]], got none")
    return tuple(
        source_from_table(item, key=f"source[{n}]").bind(
            f"source[{n}]", bands, grid, boundary, objects)
        for n, item in enumerate(items)
    )


def _check_fluorophores(fluorescence: Fluorescence, medium: Medium) -> None:
    """Every fluorescence process has the absorption that excites it."""
    for name in fluorescence.processes:
        absorber = EXCITING_ABSORBER.get(name)
        if (name == "cdom" and medium.model == "case1" and medium.cdom_440 is None
                and medium.iops != "bricaud_1998"):
            raise SceneError(
                f"fluorescence.cdom: needs CDOM absorption, and case-1 water with iops = "
                f"{medium.iops!r} has none of its own: give medium.cdom_440, or "
                f'[medium.options] iops = "bricaud_1998" (CDOM tied to chlorophyll)'
            )
        if absorber is None or medium.model == "case1":
            continue
        if absorber not in getattr(medium, "absorbers", {}):
            raise SceneError(
                f"fluorescence.{name}: needs a medium with {absorber} absorption "
                f"(model = \"case1\"), got model {medium.model!r}"
            )


def sharpest_asymmetry(medium: Medium) -> float:
    """Largest asymmetry factor g of the elastic phase functions a medium scatters with (0 for
    pure water, whose phase function is symmetric, and for a medium that does not scatter)."""
    if hasattr(medium, "scatterers"):
        specs = [spec for b, spec in medium.scatterers() if np.any(np.asarray(b) > 0)]
    else:
        specs = [medium.phase] if getattr(medium, "phase", None) is not None else []
        if hasattr(medium, "particle_phases"):
            specs += medium.particle_phases()
    return max([0.0, *(float(spec.build().g) for spec in specs)])
