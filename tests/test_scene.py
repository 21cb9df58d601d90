"""Scene parsing: the documented example, defaults, round trips and error messages."""

import copy
import dataclasses
import tomllib

import colour
import numpy as np
import pytest

from solver import Scene, SceneError
from solver._data import data_path
from solver.problem import Problem
from solver.scene import FACES, HenyeyGreenstein, Isotropic, Petzold, Quadrature, SolverOptions

#: The scene of DESIGN.md ("A scene, exactly as the parser must accept it"), verbatim.
DESIGN_SCENE = """\
title = "turbid cube, point source over a sandy floor"

[grid]
size = [1.0, 1.0, 1.0]          # m (x, y, z), z up; the box spans [0, size]
shape = [25, 25, 25]            # voxels along x, y, z

[spectrum]                      # band centres start..stop by step; or: wavelengths = [440.0, 550.0]
start = 400.0
stop = 700.0
step = 20.0

[medium]
model = "custom"                # "custom" | "pure_water" | "case1"
absorption = 0.4                # m^-1: one number, or one per band
scattering = 2.0                # m^-1: one number, or one per band
phase = { type = "henyey_greenstein", g = 0.9 }   # or { type = "isotropic" } | { type = "tabulated", file = "..." }

[[source]]
type = "point"                  # isotropic point source
position = [0.5, 0.5, 0.9]      # m
power = 1.0                     # W summed over all bands, shared by `spectrum`; or one value per band
spectrum = "flat"               # "flat" | "incandescent" | list per band

[[source]]
type = "beam"                   # collimated, uniform over the face it enters
face = "z+"
direction = [0.0, 0.0, -1.0]    # travel direction, normalised by the parser
irradiance = 1.0                # W m^-2 per band on a plane normal to the beam (power = E A |cos|)

[boundary]                      # each face: "vacuum" | "periodic" (both of a pair) | lambertian table
"x-" = "periodic"
"x+" = "periodic"
"y-" = "vacuum"
"y+" = "vacuum"
"z-" = { type = "lambertian", reflectance = 0.3 }   # number, list per band, or a named spectrum
"z+" = "vacuum"

[[object]]
type = "box"                    # opaque Lambertian box; voxels it covers hold no medium
min = [0.4, 0.4, 0.0]
max = [0.6, 0.6, 0.2]
reflectance = 0.5

[quadrature]
type = "lebedev"
directions = 74
peak = "delta_m"                # "none" | "delta_m" | "characteristic"

[solver]
method = "krylov"               # "orders" | "krylov"
tolerance = 1e-8
max_iterations = 500

[camera]                        # for `cordis render` (CLI flags override)
position = [0.5, -0.5, 0.5]     # m; may be outside the box
look_at = [0.5, 0.5, 0.5]
up = [0.0, 0.0, 1.0]
fov = 60.0                      # degrees, vertical
resolution = [320, 240]         # pixels (width, height)
"""  # noqa: E501

MINIMAL = {
    "grid": {"size": [1.0, 1.0, 1.0], "shape": [4, 4, 4]},
    "spectrum": {"wavelengths": [550.0], "width": 10.0},
    "medium": {"absorption": 0.1},
    "source": [{"type": "point", "position": [0.5, 0.5, 0.5], "power": 2.0}],
}


def _design_dict():
    return tomllib.loads(DESIGN_SCENE)


def _assert_same(a, b, path="scene"):
    """Field-by-field equality of scenes, arrays compared exactly; ``base_dir`` (the folder
    relative paths were read from, already resolved into absolute ones) is not compared."""
    if dataclasses.is_dataclass(a):
        assert type(a) is type(b), path
        for f in dataclasses.fields(a):
            if f.name == "base_dir":
                continue
            _assert_same(getattr(a, f.name), getattr(b, f.name), f"{path}.{f.name}")
    elif isinstance(a, dict):
        assert set(a) == set(b), path
        for k in a:
            _assert_same(a[k], b[k], f"{path}[{k!r}]")
    elif isinstance(a, list | tuple):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _assert_same(x, y, f"{path}[{i}]")
    elif isinstance(a, np.ndarray):
        np.testing.assert_array_equal(a, b, err_msg=path)
    else:
        assert a == b, path


def test_design_example_parses_with_the_documented_meaning(tmp_path):
    path = tmp_path / "design.toml"
    path.write_text(DESIGN_SCENE)
    scene = Scene.from_toml(path)
    assert scene.grid.shape == (25, 25, 25) and scene.grid.size == (1.0, 1.0, 1.0)
    np.testing.assert_allclose(scene.spectrum.wavelengths, np.arange(400.0, 701.0, 20.0))
    np.testing.assert_allclose(scene.spectrum.widths, 20.0)
    np.testing.assert_allclose(scene.medium.absorption, 0.4)
    np.testing.assert_allclose(scene.medium.scattering, 2.0)
    assert scene.medium.phase == HenyeyGreenstein(0.9)
    assert scene.medium.phase.to_table() == {"type": "henyey_greenstein", "g": 0.9}
    point, beam = scene.sources
    # 1 W shared by a flat spectrum over 16 equal bands: 1/16 W each, summing to 1 W
    np.testing.assert_allclose(point.power, 1.0 / 16.0, rtol=1e-14)
    assert point.power.sum() == pytest.approx(1.0, rel=1e-14)
    np.testing.assert_array_equal(beam.direction, [0.0, 0.0, -1.0])
    np.testing.assert_allclose(beam.irradiance, 1.0)
    assert [scene.boundary[f].type for f in FACES] == [
        "periodic", "periodic", "vacuum", "vacuum", "lambertian", "vacuum"]
    np.testing.assert_allclose(scene.boundary["z-"].reflectance, 0.3)
    (box,) = scene.objects
    assert box.name == "object1"
    np.testing.assert_allclose(box.reflectance, 0.5)
    assert (scene.quadrature.type, scene.quadrature.directions, scene.quadrature.peak) == (
        "lebedev", 74, "delta_m")
    assert (scene.solver.method, scene.solver.tolerance, scene.solver.max_iterations) == (
        "krylov", 1e-8, 500)
    assert scene.camera.resolution == (320, 240) and scene.camera.fov == 60.0
    assert scene.base_dir == tmp_path.resolve()


def test_dict_round_trip_reproduces_the_scene():
    scene = Scene.from_dict(_design_dict())
    again = Scene.from_dict(copy.deepcopy(scene.to_dict()))
    _assert_same(scene, again)


def test_to_toml_reparses_to_the_same_scene(tmp_path):
    scene = Scene.from_toml(data_path("scenes", "turbid_cube.toml"))
    path = tmp_path / "resolved.toml"
    path.write_text(scene.to_toml())
    again = Scene.from_toml(path)
    _assert_same(
        dataclasses.replace(scene, base_dir=None), dataclasses.replace(again, base_dir=None)
    )


def test_defaults_fill_a_minimal_scene():
    scene = Scene.from_dict(MINIMAL)
    assert all(scene.boundary[f].type == "vacuum" for f in FACES)
    assert (scene.quadrature.type, scene.quadrature.directions, scene.quadrature.peak,
            scene.quadrature.accuracy) == ("lebedev", "auto", "auto", "standard")
    # a non-scattering medium lit by a point source: the standard table's point-source size
    # and the characteristic treatment
    solved = scene.solve_quadrature()
    assert (solved.directions, solved.peak) == (146, "characteristic")
    assert scene.solver == SolverOptions()
    assert scene.fluorescence.processes == () and scene.camera is None and scene.objects == ()
    assert scene.medium.model == "custom" and scene.medium.phase == Isotropic()
    np.testing.assert_array_equal(scene.medium.scattering, [0.0])
    np.testing.assert_array_equal(scene.sources[0].power, [2.0])


def test_example_scenes_parse():
    cube = Scene.from_toml(data_path("scenes", "turbid_cube.toml"))
    slab = Scene.from_toml(data_path("scenes", "slab.toml"))
    assert cube.grid.shape == (25, 25, 25) and cube.spectrum.nbands == 16
    assert cube.boundary["z-"].type == "lambertian" and cube.boundary["y+"].type == "lambertian"
    assert slab.grid.shape == (1, 1, 200) and slab.grid.size == (1.0, 1.0, 2.0)
    assert [slab.boundary[f].type for f in FACES[:4]] == ["periodic"] * 4
    np.testing.assert_array_equal(slab.spectrum.widths, [20.0])
    # incandescent = CIE illuminant A: band power ratios follow colour-science's SPD integrals
    sd = colour.sd_CIE_standard_illuminant_A(colour.SpectralShape(390, 710, 0.5))
    edges = cube.spectrum.edges
    integrals = np.array([
        np.trapezoid(sd.values[m], sd.wavelengths[m])
        for m in ((sd.wavelengths >= lo - 1e-9) & (sd.wavelengths <= hi + 1e-9)
                  for lo, hi in zip(edges[:-1], edges[1:], strict=True))
    ])
    np.testing.assert_allclose(cube.sources[0].power, integrals / integrals.sum(), rtol=1e-5)


def test_tabulated_phase_file_is_resolved_against_the_scene_folder(tmp_path):
    (tmp_path / "tables").mkdir()
    (tmp_path / "tables" / "vsf.csv").write_text("angle_deg,value\n0,1\n180,1\n")
    data = copy.deepcopy(MINIMAL)
    data["medium"]["phase"] = {"type": "tabulated", "file": "tables/vsf.csv"}
    scene = Scene.from_dict(data, base_dir=tmp_path)
    assert scene.medium.phase.file == str((tmp_path / "tables" / "vsf.csv").resolve())
    data["medium"]["phase"]["file"] = "tables/missing.csv"
    with pytest.raises(SceneError, match=r'^medium\.phase\.file: file "tables/missing.csv"'):
        Scene.from_dict(data, base_dir=tmp_path)


def _case1(chlorophyll):
    data = copy.deepcopy(MINIMAL)
    data["grid"]["shape"] = [2, 3, 4]
    data["medium"] = {"model": "case1", "chlorophyll": chlorophyll, "particle_phase":
                      {"type": "henyey_greenstein", "g": 0.9}}
    data["fluorescence"] = {"chlorophyll": {"quantum_yield": 0.1}, "raman": True}
    return data


def test_case1_chlorophyll_fields_from_npy_and_vti(tmp_path):
    import pyvista

    field = np.arange(24, dtype=float).reshape(2, 3, 4)
    np.save(tmp_path / "chl.npy", field)
    image = pyvista.ImageData(dimensions=(3, 4, 5))
    image.cell_data["chlorophyll"] = field.flatten(order="F")
    image.save(tmp_path / "chl.vti")
    for name in ("chl.npy", "chl.vti"):
        scene = Scene.from_dict(_case1(name), base_dir=tmp_path)
        np.testing.assert_array_equal(scene.medium.chlorophyll, field)
        assert scene.medium.particle_phase == HenyeyGreenstein(0.9)
        assert scene.fluorescence.chlorophyll_yield == 0.1 and scene.fluorescence.raman
        assert scene.to_dict()["medium"]["chlorophyll"] == str(tmp_path.resolve() / name)
    inline = Scene.from_dict(_case1(field))
    np.testing.assert_array_equal(inline.medium.chlorophyll, field)
    _assert_same(Scene.from_dict(inline.to_dict()).medium, inline.medium)
    scene = Scene.from_dict({**_case1(1.0), "medium": {"model": "case1",
                                                        "particle_phase": "petzold"}})
    assert scene.medium.particle_phase == Petzold() and scene.medium.chlorophyll == 0.0
    np.save(tmp_path / "small.npy", np.ones((2, 3, 3)))
    with pytest.raises(SceneError, match=r"^medium\.chlorophyll: field \"small.npy\" has shape"):
        Scene.from_dict(_case1("small.npy"), base_dir=tmp_path)


def test_custom_absorption_and_scattering_fields_inline_and_from_files(tmp_path):
    """A custom medium's absorption and scattering as voxel fields: nested lists, .npy and
    .vti files, every band sharing them; round trip; the wrong shape and fluorophore parts of
    a field are named errors."""
    import pyvista

    a = np.arange(24, dtype=float).reshape(2, 3, 4) / 10.0
    b = 2.0 * a + 0.5
    np.save(tmp_path / "a.npy", a)
    image = pyvista.ImageData(dimensions=(3, 4, 5))
    image.cell_data["scattering"] = b.flatten(order="F")
    image.save(tmp_path / "b.vti")
    data = copy.deepcopy(MINIMAL)
    data["grid"]["shape"] = [2, 3, 4]
    data["spectrum"] = {"wavelengths": [450.0, 550.0], "width": 10.0}
    data["medium"] = {"model": "custom", "absorption": "a.npy", "scattering": "b.vti"}
    scene = Scene.from_dict(data, base_dir=tmp_path)
    np.testing.assert_array_equal(scene.medium.absorption, a)
    np.testing.assert_array_equal(scene.medium.scattering, b)
    assert scene.to_dict()["medium"]["absorption"] == str(tmp_path.resolve() / "a.npy")
    problem = Problem.from_scene(scene)
    for band in range(2):
        np.testing.assert_array_equal(problem.absorption[band], a)
        np.testing.assert_array_equal(problem.scattering[0][band], b)
    data["medium"] = {"model": "custom", "absorption": a.tolist(), "scattering": [0.1, 0.2]}
    inline = Scene.from_dict(data)
    np.testing.assert_array_equal(inline.medium.absorption, a)
    _assert_same(Scene.from_dict(inline.to_dict()).medium, inline.medium)
    data["grid"]["shape"] = [2, 3, 3]
    with pytest.raises(SceneError, match=r"^medium\.absorption: field has shape \(2, 3, 4\), the "
                                         r"grid has \(2, 3, 3\)"):
        Scene.from_dict(data)
    data["medium"]["absorbers"] = {"cdom": 0.01}
    with pytest.raises(SceneError, match=r"^medium\.absorbers: not with an absorption field"):
        Scene.from_dict(data)
    data["medium"] = {"model": "custom", "absorption": (-a).tolist()}
    with pytest.raises(SceneError, match=r"^medium\.absorption: field given must be finite and "
                                         r">= 0"):
        Scene.from_dict(data)


def _bad(change):
    data = _design_dict()
    change(data)
    return data


def _set(section, key, value):
    def change(data):
        data[section][key] = value
    return change


def _set_item(section, index, key, value):
    def change(data):
        data[section][index][key] = value
    return change


def _absorption_with_negative(data):
    data["medium"]["absorption"] = [0.4] * 16
    data["medium"]["absorption"][3] = -1.0


def _rename(section, old, new):
    def change(data):
        data[section][new] = data[section].pop(old)
    return change


BAD_SCENES = {
    "negative absorption": (
        _absorption_with_negative, "medium.absorption[3]: must be >= 0, got -1.0"),
    "source outside box": (
        _set_item("source", 0, "position", [1.2, 0.5, 0.5]),
        "source[0].position: (1.2, 0.5, 0.5) lies outside the box [0, 1] x [0, 1] x [0, 1]"),
    "unpaired periodic": (
        _set("boundary", "x+", "vacuum"), 'boundary.x-: "periodic" needs "x+" periodic too'),
    "bad shape": (
        _set("grid", "shape", [25, 0, 25]),
        "grid.shape: must be 3 positive integers, got [25, 0, 25]"),
    "unknown key": (
        _rename("medium", "absorption", "absorbtion"),
        'medium.absorbtion: unknown key (did you mean "absorption"?)'),
    "per-band length": (
        _set("medium", "scattering", [2.0] * 15),
        "medium.scattering: needs 16 values (one per band), got 15"),
    "beam out of box": (
        _set_item("source", 1, "direction", [0.0, 0.0, 2.0]),
        'source[1].direction: (0.0, 0.0, 1.0) does not point into the box through "z+"'),
    "reflectance above 1": (
        _set("boundary", "z-", {"type": "lambertian", "reflectance": 1.3}),
        "boundary.z-.reflectance: must be <= 1, got 1.3"),
    "source inside object": (
        _set_item("source", 0, "position", [0.5, 0.5, 0.1]),
        'source[0].position: (0.5, 0.5, 0.1) lies inside object "object1"'),
    "beam on periodic face": (
        _set_item("source", 1, "face", "x-"), 'source[1].face: "x-" is periodic'),
    "g out of range": (
        _set("medium", "phase", {"type": "henyey_greenstein", "g": 1.0}),
        "medium.phase.g: must be < 1, got 1.0"),
    "tolerance": (_set("solver", "tolerance", 0.0), "solver.tolerance: must be > 0, got 0.0"),
    "max iterations": (
        _set("solver", "max_iterations", 0),
        "solver.max_iterations: must be an integer >= 1, got 0"),
    "quadrature size": (
        _set("quadrature", "directions", 75), "quadrature.directions: lebedev offers"),
    "peak name": (
        _set("quadrature", "peak", "delta"),
        'quadrature.peak: must be one of "none", "delta_m", "characteristic", "auto", got '
        '"delta"'),
    "object outside": (
        _set_item("object", 0, "max", [0.6, 1.5, 0.2]),
        "object[0].max: (0.6, 1.5, 0.2) lies outside the box"),
    "object between voxel centres": (
        _set_item("object", 0, "max", [0.6, 0.6, 0.01]),
        "object[0]: covers no voxel centre along z"),
    "object min above max": (
        _set_item("object", 0, "min", [0.7, 0.4, 0.0]),
        "object[0].max: must exceed min on every axis"),
    "fluorescence yield": (
        lambda d: d.update(fluorescence={"cdom": {"quantum_yield": 1.5}}),
        "fluorescence.cdom.quantum_yield: must be <= 1, got 1.5"),
    "no source": (lambda d: d.pop("source"), "source: the scene needs at least one"),
    "power list with spectrum": (
        _set_item("source", 0, "power", [0.1] * 16),
        'source[0].spectrum: not allowed when power is given per band, got "flat"'),
    "unknown named reflectance": (
        _set_item("object", 0, "reflectance", "gold"),
        'object[0].reflectance: unknown spectrum "gold"'),
    "decreasing wavelengths": (
        lambda d: d.update(spectrum={"wavelengths": [500.0, 450.0]}),
        "spectrum.wavelengths[1]: must be larger than the previous centre 500.0, got 450.0"),
    "unknown section": (
        lambda d: d.update(sources=[]), 'sources: unknown key (did you mean "source"?)'),
    "case1 key on custom medium": (
        _set("medium", "chlorophyll", 1.0),
        'medium.chlorophyll: not a parameter of model "custom"'),
}


@pytest.mark.parametrize("case", sorted(BAD_SCENES))
def test_bad_scene_is_reported_with_key_path_and_value(case):
    change, message = BAD_SCENES[case]
    with pytest.raises(SceneError) as err:
        Scene.from_dict(_bad(change))
    assert str(err.value).startswith(message), str(err.value)


def test_toml_syntax_error_names_file_and_line(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text('title = "x"\n[grid]\nsize = [1.0, 1.0, 1.0\nshape = [2, 2, 2]\n')
    with pytest.raises(SceneError) as err:
        Scene.from_toml(path)
    message = str(err.value)
    assert message.startswith(f"{path.resolve()}:4: TOML syntax error at line 4"), message


def test_beam_direction_is_normalised_and_defaults_to_the_inward_normal():
    data = _design_dict()
    data["source"][1]["direction"] = [0.0, 3.0, -4.0]
    beam = Scene.from_dict(data).sources[1]
    np.testing.assert_allclose(beam.direction, [0.0, 0.6, -0.8], rtol=1e-15)
    del data["source"][1]["direction"]
    np.testing.assert_array_equal(Scene.from_dict(data).sources[1].direction, [0.0, 0.0, -1.0])


def test_replace_revalidates_a_section():
    scene = Scene.from_dict(_design_dict())
    changed = scene.replace(fluorescence={"raman": True})
    assert changed.fluorescence.raman and not scene.fluorescence.raman
    with pytest.raises(SceneError, match=r"^solver\.method: must be one of"):
        scene.replace(solver={"method": "jacobi"})


def test_the_delta_m_order_is_a_bounded_count():
    assert Quadrature(order=12).order == 12
    with pytest.raises(SceneError, match=r"^quadrature\.order: must be at most 200, got 201"):
        Quadrature(order=201)
    with pytest.raises(SceneError, match=r"^quadrature\.order: must be an integer >= 1"):
        Quadrature(order=2.5)
