"""The run folder: a :class:`~solver.result.Result` as VTK XML files, and back.

The output folder is the contract between the solver and every viewer and plot
(``Result.save`` and :func:`solver.load` go through here).  Array names,
units and meanings are those of :mod:`solver.fields`:

``fields.vti``
    Cell data on the voxel grid (origin at 0, spacing of the voxels, VTK cell order with x
    fastest): the per-band fields of :data:`~solver.fields.GRID_FIELDS`, one component per
    band named like ``440nm``, and its one-component fields.  Field data: ``wavelength_nm``,
    ``band_width_nm``, ``directions`` (N x 3), ``weights`` [sr], ``scene_toml``,
    ``balance_<column>`` [W] per band and ``info_json``.
``boundary.vtm``
    One flat image per box face (block names ``x-`` ... ``z+``) lying on the face plane, with
    the cell arrays of :data:`~solver.fields.FACE_FIELDS` the face has data for.
``surfaces.vtm``
    One flat image per object face (``object1_z+`` ...) with the cell arrays of
    :data:`~solver.fields.SURFACE_FIELDS`.
``radiance.vti``
    Optional: ``radiance_<w>nm`` [W m^-2 sr^-1] and ``source_<w>nm`` [W m^-3 sr^-1], one
    component per discrete direction.
``optics.vti``
    Optional: the named arrays of ``Result.optics``.  Arrays of shape (bands, nx, ny, nz) are
    per-band cell arrays, arrays of shape (nx, ny, nz) one-component cell arrays, any other
    array is field data; the text field data ``optics_layout`` (JSON) records each array's
    storage and shape.  All are float64.
``balance.csv``, ``run.json``
    The energy balance per band and the run information with library versions.

``manifest.json``
    Written last: every file of the run with its size and SHA-256.

A run is written whole into a staging folder and switched onto the output folder in one atomic
step (:mod:`solver.runfolder`); :func:`read_run` refuses a folder its manifest does not
describe.  A ``.vtm`` file keeps its pieces in the folder of its stem (``boundary/``).
"""

from __future__ import annotations

import csv
import io
import json
import platform
import re
from collections.abc import Mapping
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from vtkmodules.vtkCommonDataModel import vtkCompositeDataSet, vtkMultiBlockDataSet
from vtkmodules.vtkIOXML import (
    vtkXMLImageDataWriter,
    vtkXMLMultiBlockDataReader,
    vtkXMLMultiBlockDataWriter,
)

from solver import runfolder, vtkfile
from solver.faces import FACES
from solver.fields import (
    ANGULAR_FIELDS,
    BALANCE_COLUMNS,
    BAND_FIELDS,
    FACE_FIELDS,
    GRID_FIELDS,
    SURFACE_FIELDS,
    VOXEL_FIELDS,
    band_label,
)

if TYPE_CHECKING:
    from solver.result import Result

FIELDS_FILE = "fields.vti"
BOUNDARY_FILE = "boundary.vtm"
SURFACES_FILE = "surfaces.vtm"
RADIANCE_FILE = "radiance.vti"
OPTICS_FILE = "optics.vti"
BALANCE_FILE = "balance.csv"
RUN_FILE = "run.json"
OPTICS_LAYOUT = "optics_layout"

_SURFACE_FACE = re.compile(r"_([xyz][+-])$")


class OutputFolderError(FileNotFoundError):
    """A folder that does not hold a readable CORDIS run."""


def save_result(result: Result, outdir: str | Path, *, radiance: bool | None = None) -> Path:
    """Write a run to an output folder, all files or none.

    The files are written into a staging folder beside ``outdir`` with a manifest written
    last, and the staging folder replaces ``outdir`` in one atomic step
    (:mod:`solver.runfolder`): a process killed at any instant leaves the previous run or the
    new one, complete.  Files in ``outdir`` that are not run files (figures, notes) are kept.

    Parameters
    ----------
    result : Result
        The run to write.
    outdir : str or pathlib.Path
        Output folder: new, empty or holding an earlier run (which the new one replaces
        whole, so no file of the earlier run stays).
    radiance : bool, optional
        Write ``radiance.vti`` (default: when ``result.radiance`` is present).

    Returns
    -------
    pathlib.Path
        The output folder.

    Raises
    ------
    ValueError
        If radiance is asked for but the result holds none, two bands share a label, or an
        optics array is named ``optics_layout``.
    solver.runfolder.RunFolderError
        If ``outdir`` is an empty name, a file, a folder holding other files but no run, or
        cannot be created (checked before anything is written).
    """
    labels = [band_label(w) for w in result.wavelengths]
    if len(set(labels)) != len(labels):
        raise ValueError(f"wavelengths: bands must have distinct labels, got {labels}")
    write_radiance = result.radiance is not None if radiance is None else radiance
    if write_radiance and result.radiance is None:
        raise ValueError("radiance: asked to save radiance but the result holds none")
    if OPTICS_LAYOUT in result.optics:
        raise ValueError(f"optics: {OPTICS_LAYOUT!r} is a reserved name")

    with runfolder.staged_folder(outdir) as stage:
        vtkfile.write_xml(vtkXMLImageDataWriter(), vtkfile.fields_image(
            spacing=result.spacing,
            wavelengths=result.wavelengths,
            banded={name: getattr(result, name) for name in BAND_FIELDS},
            voxel={name: getattr(result, name) for name in VOXEL_FIELDS},
            field_data=_field_data(result),
        ), stage / FIELDS_FILE)
        vtkfile.write_xml(vtkXMLMultiBlockDataWriter(),
                          _multiblock(_boundary_blocks(result), labels), stage / BOUNDARY_FILE)
        vtkfile.write_xml(vtkXMLMultiBlockDataWriter(),
                          _multiblock(_surface_blocks(result), labels), stage / SURFACES_FILE)
        if write_radiance:
            vtkfile.write_xml(vtkXMLImageDataWriter(), _radiance_image(result),
                              stage / RADIANCE_FILE)
        if result.optics:
            vtkfile.write_xml(vtkXMLImageDataWriter(), _optics_image(result),
                              stage / OPTICS_FILE)
        (stage / BALANCE_FILE).write_text(_balance_csv(result))
        (stage / RUN_FILE).write_text(_run_json(result))
    return Path(outdir)


def read_run(outdir: str | Path, *, verify: bool = True) -> dict[str, Any]:
    """Read a run written by :func:`save_result`, as the fields of a Result
    (:func:`solver.load` makes the Result).

    Parameters
    ----------
    outdir : str or pathlib.Path
        Output folder holding at least ``fields.vti``.
    verify : bool
        Check the folder against its manifest first (:func:`solver.runfolder.verify`):
        refuse a folder with files missing, changed, or left by another run.  False reads
        folders written before the manifest existed.

    Returns
    -------
    dict
        Result field name -> value: ``radiance`` and ``source`` are None without
        ``radiance.vti``, ``optics`` is empty without ``optics.vti``.

    Raises
    ------
    OutputFolderError
        If the folder holds no ``fields.vti``, is incomplete or mixes two runs (with
        ``verify``), or a file is unreadable or lacks an expected array.
    """
    folder = Path(outdir)
    if not (folder / FIELDS_FILE).is_file() and not (folder / runfolder.MANIFEST_FILE).is_file():
        try:
            runfolder.verify(folder)
        except runfolder.RunFolderError as err:
            if "moved aside" in str(err):
                raise OutputFolderError(str(err)) from None
        raise OutputFolderError(f"not a CORDIS output folder: {folder} (no {FIELDS_FILE})")
    if verify:
        try:
            runfolder.verify(folder)
        except runfolder.RunFolderError as err:
            raise OutputFolderError(str(err)) from None
    try:
        return _read(folder)
    except vtkfile.VTKFileError as err:
        raise OutputFolderError(str(err)) from None


def _read(folder: Path) -> dict[str, Any]:
    fields_path = folder / FIELDS_FILE
    data = vtkfile.read_image(fields_path)
    shape = tuple(int(d) - 1 for d in data.GetDimensions())
    cells = {
        name: vtkfile.from_cells(vtkfile.cell_values(data, name, fields_path), shape)
        for name in GRID_FIELDS
    }
    wavelengths = vtkfile.field_values(data, "wavelength_nm", fields_path)
    spacing = np.array(data.GetSpacing(), dtype=float)
    balance = {
        name.removeprefix("balance_"): vtkfile.field_values(data, name, fields_path)
        for name in vtkfile.field_names(data)
        if name.startswith("balance_")
    }
    boundary = _read_blocks(folder / BOUNDARY_FILE)
    surfaces = _read_blocks(folder / SURFACES_FILE)
    radiance, source = _read_radiance(folder / RADIANCE_FILE, wavelengths, shape)
    area = {face: _pixel_area(spacing, face) for face in FACES}
    return dict(
        wavelengths=wavelengths,
        band_widths=vtkfile.field_values(data, "band_width_nm", fields_path),
        spacing=spacing,
        **{name: cells[name] for name in BAND_FIELDS},
        **{name: cells[name][0] for name in VOXEL_FIELDS},
        escaped={
            face: arrays["escaped"] if "escaped" in arrays else arrays["exitance"] * area[face]
            for face, (_, arrays) in boundary.items()
            if "escaped" in arrays or "exitance" in arrays
        },
        boundary_irradiance=_pick(boundary, "irradiance"),
        boundary_reflected=_pick(boundary, "reflected"),
        surface_absorbed={**_pick(boundary, "absorbed"), **_pick(surfaces, "absorbed")},
        surface_irradiance=_pick(surfaces, "irradiance"),
        surface_origin={name: origin for name, (origin, _) in surfaces.items()},
        balance=balance,
        directions=vtkfile.field_values(data, "directions", fields_path),
        weights=vtkfile.field_values(data, "weights", fields_path),
        radiance=radiance,
        source=source,
        scene_toml=vtkfile.field_text(data, "scene_toml"),
        info=json.loads(vtkfile.field_text(data, "info_json") or "{}"),
        optics=_read_optics(folder / OPTICS_FILE, shape),
    )


def _field_data(result: Result) -> dict[str, np.ndarray | str]:
    """Field data of ``fields.vti``: bands, quadrature, scene, balance and run info."""
    data: dict[str, np.ndarray | str] = {
        "wavelength_nm": np.asarray(result.wavelengths, dtype=float),
        "band_width_nm": np.asarray(result.band_widths, dtype=float),
        "directions": np.asarray(result.directions, dtype=float).reshape(-1, 3),
        "weights": np.asarray(result.weights, dtype=float),
        "scene_toml": result.scene_toml,
    }
    for column, values in result.balance.items():
        data[f"balance_{column}"] = np.asarray(values, dtype=float)
    data["info_json"] = json.dumps(_jsonable(result.info), default=str)
    return data


# -- face images ----------------------------------------------------------------------------


def _face_axis(face: str) -> int:
    """Normal axis (0, 1, 2) of a face label such as ``x-``."""
    return "xyz".index(face[0])


def _pixel_area(spacing: np.ndarray, face: str) -> float:
    """Area of one face pixel in [m^2]."""
    axis = _face_axis(face)
    return float(np.prod([spacing[a] for a in range(3) if a != axis]))


def _face_image(face: str, pixels: tuple[int, int], origin, spacing: np.ndarray):
    """Flat image of n1 x n2 pixels on the plane of ``face`` through ``origin``."""
    axis = _face_axis(face)
    dims = [1, 1, 1]
    in_plane = [a for a in range(3) if a != axis]
    for a, n in zip(in_plane, pixels, strict=True):
        dims[a] = n + 1
    return vtkfile.image(tuple(dims), np.asarray(origin, dtype=float), spacing)


def _boundary_blocks(result: Result) -> dict[str, Any]:
    """Face label -> (image, arrays of ``FACE_FIELDS``), for the faces with data."""
    spacing = np.asarray(result.spacing, dtype=float)
    size = spacing * np.asarray(result.shape)
    stored = {n: getattr(result, f.attribute) for n, f in FACE_FIELDS.items() if f.attribute}
    blocks = {}
    for face in FACES:
        arrays = {name: values[face] for name, values in stored.items() if face in values}
        if not arrays:
            continue
        if "escaped" in arrays:
            arrays["exitance"] = arrays["escaped"] / _pixel_area(spacing, face)
        arrays = {name: arrays[name] for name in FACE_FIELDS if name in arrays}
        origin = np.zeros(3)
        axis = _face_axis(face)
        origin[axis] = size[axis] if face[1] == "+" else 0.0
        pixels = next(iter(arrays.values())).shape[1:]
        blocks[face] = (_face_image(face, pixels, origin, spacing), arrays)
    return blocks


def _surface_blocks(result: Result) -> dict[str, Any]:
    """Object face name -> (image, arrays of ``SURFACE_FIELDS``)."""
    spacing = np.asarray(result.spacing, dtype=float)
    names = list(result.surface_irradiance)
    names += [n for n in result.surface_absorbed if n not in FACES and n not in names]
    stored = {n: getattr(result, f.attribute) for n, f in SURFACE_FIELDS.items() if f.attribute}
    blocks = {}
    for name in names:
        match = _SURFACE_FACE.search(name)
        assert match, f"surface name {name!r} does not end with a face label such as '_z+'"
        face = match.group(1)
        arrays = {array: values[name] for array, values in stored.items() if name in values}
        if "irradiance" in arrays and "absorbed" in arrays:
            arrays["exitance"] = arrays["irradiance"] - arrays["absorbed"] / _pixel_area(
                spacing, face
            )
        pixels = next(iter(arrays.values())).shape[1:]
        image = _face_image(face, pixels, result.surface_origin[name], spacing)
        blocks[name] = (image, arrays)
    return blocks


def _multiblock(blocks: Mapping[str, Any], labels: list[str]):
    """Named face images with their per-band cell arrays, as one ``vtkMultiBlockDataSet``."""
    multiblock = vtkMultiBlockDataSet()
    for index, (name, (image, arrays)) in enumerate(blocks.items()):
        for array_name, values in arrays.items():
            vtkfile.add_cell_array(image, array_name, values, labels)
        multiblock.SetBlock(index, image)
        multiblock.GetMetaData(index).Set(vtkCompositeDataSet.NAME(), name)
    return multiblock


def _read_blocks(path: Path) -> dict[str, tuple[np.ndarray, dict[str, np.ndarray]]]:
    """Block name -> (origin [m], cell arrays shaped (bands, n1, n2)) of a face ``.vtm``."""
    if not path.is_file():
        return {}
    multiblock = vtkfile.read_xml(vtkXMLMultiBlockDataReader, path)
    blocks = {}
    for index in range(multiblock.GetNumberOfBlocks()):
        image = multiblock.GetBlock(index)
        name = multiblock.GetMetaData(index).Get(vtkCompositeDataSet.NAME())
        face = name if name in FACES else _SURFACE_FACE.search(name).group(1)
        axis = _face_axis(face)
        dims = image.GetDimensions()
        pixels = tuple(int(dims[a]) - 1 for a in range(3) if a != axis)
        arrays = {
            n: vtkfile.from_cells(vtkfile.cell_values(image, n, path), pixels)
            for n in vtkfile.cell_names(image)
        }
        blocks[name] = (np.array(image.GetOrigin(), dtype=float), arrays)
    return blocks


def _pick(blocks: Mapping[str, tuple], array: str) -> dict[str, np.ndarray]:
    """Block name -> one named array, for the blocks that hold it."""
    return {name: data[array] for name, (_, data) in blocks.items() if array in data}


# -- radiance and optics --------------------------------------------------------------------


def _radiance_image(result: Result):
    """Voxel-grid image with the angular radiance and source, one N-component array per band."""
    image = vtkfile.voxel_image(result.shape, result.spacing)
    for band, wavelength in enumerate(result.wavelengths):
        for name, field in ANGULAR_FIELDS.items():
            values = getattr(result, field.attribute)
            if values is not None:
                vtkfile.add_cell_array(image, f"{name}_{band_label(wavelength)}", values[band])
    vtkfile.add_field_data(image, "directions", result.directions)
    return image


def _read_radiance(path: Path, wavelengths: np.ndarray, shape: tuple[int, int, int]):
    """(radiance, source) of shape (bands, N, nx, ny, nz) from ``radiance.vti``, or Nones."""
    if not path.is_file():
        return None, None
    image = vtkfile.read_image(path)

    def stack(prefix: str) -> np.ndarray | None:
        names = [f"{prefix}_{band_label(w)}" for w in wavelengths]
        if image.GetCellData().GetArray(names[0]) is None:
            return None
        return np.stack(
            [vtkfile.from_cells(vtkfile.cell_values(image, n, path), shape) for n in names]
        )

    radiance = stack("radiance")
    if radiance is None:
        raise OutputFolderError(f"{path}: no radiance arrays for the bands of {FIELDS_FILE}")
    return radiance, stack("source")


def _optics_image(result: Result):
    """Voxel-grid image with the arrays of ``result.optics`` and their layout (float64)."""
    image = vtkfile.voxel_image(result.shape, result.spacing)
    labels = [band_label(w) for w in result.wavelengths]
    layout = {}
    for name, array in result.optics.items():
        values = np.asarray(array, dtype=np.float64)
        if values.shape == (result.nbands, *result.shape):
            vtkfile.add_cell_array(image, name, values, labels)
            storage = "per-band"
        elif values.shape == result.shape:
            vtkfile.add_cell_array(image, name, values[np.newaxis])
            storage = "voxel"
        else:
            vtkfile.add_field_data(image, name, values.ravel())
            storage = "field"
        layout[name] = {"storage": storage, "shape": list(values.shape)}
    vtkfile.add_field_data(image, OPTICS_LAYOUT, json.dumps(layout))
    return image


def _read_optics(path: Path, shape: tuple[int, int, int]) -> dict[str, np.ndarray]:
    """Name -> float64 array of ``optics.vti`` with its saved shape; empty without the file."""
    if not path.is_file():
        return {}
    image = vtkfile.read_image(path)
    layout = json.loads(vtkfile.field_text(image, OPTICS_LAYOUT) or "{}")
    optics = {}
    for name, entry in layout.items():
        saved = tuple(entry["shape"])
        if entry["storage"] == "field":
            optics[name] = vtkfile.field_values(image, name, path).reshape(saved)
            continue
        values = vtkfile.from_cells(vtkfile.cell_values(image, name, path), shape)
        optics[name] = values.reshape(saved)
    return optics


# -- text files -----------------------------------------------------------------------------


def _balance_csv(result: Result) -> str:
    """``balance.csv`` text: one row per band, floats written in full precision."""
    columns = list(BALANCE_COLUMNS) + [c for c in result.balance if c not in BALANCE_COLUMNS]
    nan = np.full(result.nbands, np.nan)
    table = [np.asarray(result.balance.get(c, nan), dtype=float) for c in columns]
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(["wavelength_nm", *columns])
    for band, wavelength in enumerate(result.wavelengths):
        writer.writerow([repr(float(wavelength)), *(repr(float(col[band])) for col in table)])
    return buffer.getvalue()


def _run_json(result: Result) -> str:
    """``run.json`` text: the run info, library versions and the bands."""
    info = _jsonable(result.info)
    versions = _versions()
    versions.update(info.get("versions", {}))
    info["versions"] = versions
    info["wavelength_nm"] = [float(w) for w in result.wavelengths]
    info["band_width_nm"] = [float(w) for w in result.band_widths]
    return json.dumps(info, indent=2, default=str) + "\n"


def _versions() -> dict[str, str]:
    """Versions of Python and of the libraries that shape the numbers."""
    versions = {"python": platform.python_version()}
    for name in ("numpy", "scipy", "numba", "vtk", "cordis"):
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return versions


def _jsonable(value: Any) -> Any:
    """Nested structure with numpy values turned into plain Python values."""
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    return value
