"""The output folder contract: exact round trip of a Result, VTK layout, atomic writes, and the
VTK file primitives shared with spectral images and scene fields."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
import pyvista

import solver
from solver import vtkfile, vtkio
from solver.result import BALANCE_COLUMNS, Result
from solver.scene import FACES


def assert_same_result(loaded: Result, saved: Result) -> None:
    """Every array equal bit for bit, every dict with the same keys."""
    for name in (
        "wavelengths", "band_widths", "spacing", "absorbed", "heat", "scattered",
        "inelastic_emission", "scalar_irradiance", "a", "b", "chlorophyll", "material",
        "directions", "weights",
    ):  # fmt: skip
        got, want = getattr(loaded, name), getattr(saved, name)
        assert got.shape == want.shape, name
        assert np.array_equal(got, want), name
    for name in (
        "escaped", "boundary_irradiance", "boundary_reflected", "surface_absorbed",
        "surface_irradiance", "surface_origin", "balance",
    ):  # fmt: skip
        got, want = getattr(loaded, name), getattr(saved, name)
        assert set(got) == set(want), name
        for key in want:
            assert np.array_equal(got[key], want[key]), (name, key)
    for name in ("radiance", "source"):
        got, want = getattr(loaded, name), getattr(saved, name)
        assert (got is None) == (want is None), name
        if want is not None:
            assert np.array_equal(got, want), name
    assert loaded.scene_toml == saved.scene_toml
    assert loaded.info == saved.info
    assert set(loaded.optics) == set(saved.optics)
    for name, want in saved.optics.items():
        got = loaded.optics[name]
        assert got.dtype == np.float64 and got.shape == np.shape(want), name
        assert np.array_equal(got, want, equal_nan=True), name


@pytest.mark.parametrize("wavelengths", [(550.0,), (440.0, 550.0, 612.5)])
def test_round_trip_is_exact(tmp_path, wavelengths, synthetic_result):
    result = synthetic_result(wavelengths=wavelengths)
    vtkio.save_result(result, tmp_path / "out")
    assert_same_result(solver.load(tmp_path / "out"), result)


def test_result_save_and_package_load_agree(tmp_path, synthetic_result):
    result = synthetic_result(radiance=False)
    result.save(tmp_path)
    loaded = solver.load(tmp_path)
    assert_same_result(loaded, result)
    assert loaded.radiance is None and loaded.source is None


def test_saving_without_radiance_removes_an_older_radiance_file(tmp_path, synthetic_result):
    vtkio.save_result(synthetic_result(seed=1), tmp_path)
    assert (tmp_path / "radiance.vti").is_file()
    vtkio.save_result(synthetic_result(seed=2), tmp_path, radiance=False)
    assert not (tmp_path / "radiance.vti").exists()
    assert solver.load(tmp_path).radiance is None


def test_fields_component_names_and_cell_order(tmp_path, synthetic_result):
    result = synthetic_result()
    spacing = result.spacing
    vtkio.save_result(result, tmp_path)
    mesh = pyvista.read(tmp_path / "fields.vti")
    nx, ny, nz = result.shape
    assert np.allclose(mesh.bounds, (0, nx * spacing[0], 0, ny * spacing[1], 0, nz * spacing[2]))
    array = mesh.GetCellData().GetArray("absorbed")
    names = [array.GetComponentName(c) for c in range(array.GetNumberOfComponents())]
    assert names == ["440nm", "550nm", "612.5nm"]
    i, j, k = 2, 1, 3
    cell = mesh.find_containing_cell((np.array([i, j, k]) + 0.5) * spacing)
    assert cell == i + nx * (j + ny * k)
    assert np.array_equal(mesh.cell_data["absorbed"][cell], result.absorbed[:, i, j, k])
    assert mesh.cell_data["material"][cell] == result.material[i, j, k]
    assert mesh.field_data["scene_toml"][0] == result.scene_toml
    assert np.array_equal(mesh.field_data["directions"], result.directions)


def test_boundary_images_lie_on_the_face_planes(tmp_path, synthetic_result):
    result = synthetic_result()
    spacing = result.spacing
    vtkio.save_result(result, tmp_path)
    blocks = pyvista.read(tmp_path / "boundary.vtm")
    assert list(blocks.keys()) == list(FACES)
    size = spacing * np.array(result.shape)
    face = blocks["x+"]
    assert face.bounds[0] == face.bounds[1] == pytest.approx(size[0], rel=1e-15)
    assert face.n_cells == result.shape[1] * result.shape[2]
    j, k = 3, 4
    cell = face.find_containing_cell((size[0], (j + 0.5) * spacing[1], (k + 0.5) * spacing[2]))
    pixel_area = spacing[1] * spacing[2]
    np.testing.assert_allclose(
        face.cell_data["exitance"][cell], result.escaped["x+"][:, j, k] / pixel_area, rtol=1e-15
    )
    floor = blocks["z-"]
    assert floor.bounds[4] == floor.bounds[5] == 0.0
    assert np.array_equal(floor.cell_data["absorbed"][0], result.surface_absorbed["z-"][:, 0, 0])


def test_surface_images_sit_at_their_origin(tmp_path, synthetic_result):
    result = synthetic_result()
    spacing = result.spacing
    vtkio.save_result(result, tmp_path)
    blocks = pyvista.read(tmp_path / "surfaces.vtm")
    top = blocks["object1_z+"]
    x0, y0, z0 = result.surface_origin["object1_z+"]
    np.testing.assert_allclose(
        top.bounds, (x0, x0 + spacing[0], y0, y0 + 2 * spacing[1], z0, z0), rtol=1e-15
    )
    irradiance = result.surface_irradiance["object1_z+"][:, 0, 1]
    absorbed = result.surface_absorbed["object1_z+"][:, 0, 1]
    expected = irradiance - absorbed / (spacing[0] * spacing[1])
    np.testing.assert_allclose(top.cell_data["exitance"][1], expected, rtol=1e-15)


def test_balance_csv_keeps_full_precision(tmp_path, synthetic_result):
    result = synthetic_result()
    vtkio.save_result(result, tmp_path)
    with open(tmp_path / "balance.csv", newline="") as handle:
        rows = list(csv.reader(handle))
    assert rows[0] == ["wavelength_nm", *BALANCE_COLUMNS]
    assert len(rows) == 1 + result.nbands
    for band, row in enumerate(rows[1:]):
        assert float(row[0]) == result.wavelengths[band]
        for column, text in zip(BALANCE_COLUMNS, row[1:], strict=True):
            assert float(text) == result.balance[column][band]


def test_run_json_holds_info_versions_and_bands(tmp_path, synthetic_result):
    result = synthetic_result()
    vtkio.save_result(result, tmp_path)
    run = json.loads((tmp_path / "run.json").read_text())
    assert run["iterations"] == [3, 4, 5]
    assert {"python", "numpy", "scipy", "numba", "vtk", "cordis"} <= set(run["versions"])
    assert run["wavelength_nm"] == [440.0, 550.0, 612.5]


RUN_FILES = {"fields.vti", "boundary.vtm", "boundary", "surfaces.vtm", "surfaces",
             "radiance.vti", "balance.csv", "run.json", "manifest.json"}


def test_no_temporary_files_remain_after_repeated_saves(tmp_path, synthetic_result):
    out = tmp_path / "run"
    vtkio.save_result(synthetic_result(seed=1), out)
    (out / ".fields.vti.0badc0de.tmp").write_bytes(b"left by a killed run of an older version")
    (out / "boundary_0badc0de").mkdir()
    (tmp_path / ".run.staging-0badc0de").mkdir()
    vtkio.save_result(synthetic_result(seed=2), out)
    assert {p.name for p in out.iterdir()} == RUN_FILES
    assert [p.name for p in tmp_path.iterdir()] == ["run"]


def failing_writer(monkeypatch, target: str) -> None:
    """Make the VTK write of ``target`` stop half-way through its file, then raise."""
    real = vtkfile.write_xml

    def write(writer, data, path):
        real(writer, data, path)
        if target in path.name:
            path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
            raise RuntimeError(f"killed while writing {path.name}")

    monkeypatch.setattr(vtkfile, "write_xml", write)


@pytest.mark.parametrize("target", ["fields", "boundary", "surfaces", "radiance"])
def test_a_failed_write_keeps_the_previous_run_intact(
    tmp_path, monkeypatch, target, synthetic_result
):
    before = synthetic_result(seed=1)
    vtkio.save_result(before, tmp_path / "run")
    listing = {p.name: p.read_bytes() for p in (tmp_path / "run").iterdir() if p.is_file()}
    failing_writer(monkeypatch, target)
    with pytest.raises(RuntimeError, match="killed"):
        vtkio.save_result(synthetic_result(seed=2), tmp_path / "run")
    assert {p.name: p.read_bytes() for p in (tmp_path / "run").iterdir()
            if p.is_file()} == listing
    assert [p.name for p in tmp_path.iterdir()] == ["run"]
    monkeypatch.undo()
    assert_same_result(solver.load(tmp_path / "run"), before)


def test_a_failed_first_write_leaves_no_folder(tmp_path, monkeypatch, synthetic_result):
    failing_writer(monkeypatch, "fields")
    with pytest.raises(RuntimeError, match="killed"):
        vtkio.save_result(synthetic_result(), tmp_path / "out")
    assert list(tmp_path.iterdir()) == []


def test_files_of_the_user_in_a_run_folder_are_kept(tmp_path, synthetic_result):
    out = tmp_path / "run"
    vtkio.save_result(synthetic_result(seed=1), out)
    (out / "spectrum.png").write_bytes(b"a figure")
    (out / "notes").mkdir()
    (out / "notes" / "a.txt").write_text("kept")
    after = synthetic_result(seed=2, radiance=False)
    vtkio.save_result(after, out)
    assert (out / "spectrum.png").read_bytes() == b"a figure"
    assert (out / "notes" / "a.txt").read_text() == "kept"
    assert not (out / "radiance.vti").exists()
    assert_same_result(solver.load(out), after)


def test_load_names_a_folder_that_is_not_an_output_folder(tmp_path):
    with pytest.raises(vtkio.OutputFolderError, match="not a CORDIS output folder"):
        solver.load(tmp_path)


def test_optics_round_trip_is_exact_for_every_shape(tmp_path, synthetic_result):
    """Per-band, voxel and other arrays (a table, a scalar, an empty array, integers, NaN)
    come back as float64, bit for bit, with their shapes."""
    result = synthetic_result()
    rng = np.random.default_rng(7)
    bands, shape = result.nbands, result.shape
    result.optics = {
        "absorption": rng.random((bands, *shape)),
        "albedo": rng.random(shape),
        "phase_table": rng.random((2, bands, 11)),
        "peak_fraction": np.array(0.25),
        "no_extra": np.zeros((0, 3)),
        "component": np.arange(4),
        "with_nan": np.array([1.0, np.nan, -np.inf, 5e-324]),
    }
    vtkio.save_result(result, tmp_path)
    assert (tmp_path / "optics.vti").is_file()
    assert_same_result(solver.load(tmp_path), result)
    mesh = pyvista.read(tmp_path / "optics.vti")
    array = mesh.GetCellData().GetArray("absorption")
    names = [array.GetComponentName(c) for c in range(bands)]
    assert names == ["440nm", "550nm", "612.5nm"]
    assert mesh.cell_data["albedo"].ndim == 1


def test_one_band_optics_keep_their_band_axis(tmp_path, synthetic_result):
    result = synthetic_result(wavelengths=(550.0,), radiance=False)
    result.optics = {"per_band": np.ones((1, *result.shape)), "voxel": np.ones(result.shape)}
    vtkio.save_result(result, tmp_path)
    loaded = solver.load(tmp_path)
    assert loaded.optics["per_band"].shape == (1, *result.shape)
    assert loaded.optics["voxel"].shape == result.shape


def test_a_run_without_optics_loads_an_empty_dict_and_drops_an_older_file(
    tmp_path, synthetic_result
):
    result = synthetic_result(radiance=False)
    result.optics = {"albedo": np.ones(result.shape)}
    vtkio.save_result(result, tmp_path / "run")
    result.optics = {}
    vtkio.save_result(result, tmp_path / "run")
    assert not (tmp_path / "run" / "optics.vti").exists()
    assert solver.load(tmp_path / "run").optics == {}


def test_optics_layout_is_a_reserved_name(tmp_path, synthetic_result):
    result = synthetic_result(radiance=False)
    result.optics = {"optics_layout": np.ones(2)}
    with pytest.raises(ValueError, match="reserved"):
        vtkio.save_result(result, tmp_path)


def test_write_fields_and_read_cell_array_agree(tmp_path):
    """A .vti written by write_fields reads back cell for cell (the path scene chlorophyll
    fields and spectral images take)."""
    rng = np.random.default_rng(3)
    chlorophyll = rng.random((3, 4, 2))
    path = vtkfile.write_fields(
        tmp_path / "field.vti",
        spacing=np.array([0.1, 0.2, 0.3]),
        wavelengths=np.array([440.0, 550.0]),
        banded={"radiance": rng.random((2, 3, 4, 2))},
        voxel={"chlorophyll": chlorophyll},
        field_data={"note": "test"},
    )
    assert np.array_equal(vtkfile.read_cell_array(path, "chlorophyll"), chlorophyll)
    with pytest.raises(vtkfile.VTKFileError, match="one-component cell array"):
        vtkfile.read_cell_array(path, "radiance")
    with pytest.raises(vtkfile.VTKFileError, match="one-component cell array"):
        vtkfile.read_cell_array(path, "absent")


def test_an_unreadable_fields_file_is_an_output_folder_error(tmp_path):
    (tmp_path / "fields.vti").write_text("not VTK")
    with pytest.raises(vtkio.OutputFolderError, match="no manifest.json"):
        solver.load(tmp_path)
    with pytest.raises(vtkio.OutputFolderError, match="fields.vti"):
        solver.load(tmp_path, verify=False)
