"""Camera renderer against closed forms and an independent line integral."""

from __future__ import annotations

import dataclasses
import math
import shutil

import numpy as np
import pytest
from scipy.integrate import quad

import solver
from solver import Scene, solve
from solver.problem import Problem
from solver.render import make_camera, pixel_directions, render, save_spectral

FOUR_PI = 4.0 * math.pi


def _box_span(origin: np.ndarray, direction: np.ndarray, size: np.ndarray) -> tuple[float, float]:
    """Ray parameters [m] where a ray enters and leaves the box [0, size] (slab method)."""
    with np.errstate(divide="ignore"):
        ta = (0.0 - origin) / direction
        tb = (size - origin) / direction
    return max(float(np.max(np.minimum(ta, tb))), 0.0), float(np.min(np.maximum(ta, tb)))


@pytest.fixture(scope="module")
def absorbing_floor():
    """b = 0 water over a Lambertian floor, lit by a vertical beam; periodic sides."""
    a, rho, irradiance = 0.8, 0.6, 2.0
    scene = Scene.from_dict({
        "grid": {"size": [1.0, 1.0, 1.0], "shape": [4, 4, 8]},
        "spectrum": {"wavelengths": [550.0], "width": 10.0},
        "medium": {"model": "custom", "absorption": a, "scattering": 0.0},
        "source": [{"type": "beam", "face": "z+", "direction": [0.0, 0.0, -1.0],
                    "irradiance": irradiance}],
        "boundary": {"x-": "periodic", "x+": "periodic", "y-": "periodic", "y+": "periodic",
                     "z-": {"type": "lambertian", "reflectance": rho}, "z+": "vacuum"},
        "quadrature": {"directions": 26},
    })
    return solve(scene, radiance=True), a, rho, irradiance


@pytest.mark.parametrize("height", [0.7, 1.6])
def test_absorbing_medium_lambertian_wall_radiance(absorbing_floor, height):
    """Pixel radiance = rho E e^{-a H} / pi * e^{-a d}: the floor's exitance seen through a
    purely absorbing path of length d (camera inside the water, or above it)."""
    result, a, rho, irradiance = absorbing_floor
    camera = make_camera(result, position=[0.5, 0.5, height], look_at=[0.5, 0.5, 0.0],
                         up=[0.0, 1.0, 0.0], fov=70.0, resolution=[7, 5])
    image = render(result, camera)
    dz = pixel_directions(camera)[..., 2]
    water = min(height, 1.0)
    d = water / np.abs(dz)
    expected = rho * irradiance * math.exp(-a * 1.0) / math.pi * np.exp(-a * d)
    np.testing.assert_allclose(image.radiance[0], expected, rtol=0.01)


@pytest.fixture(scope="module")
def thin_point_source():
    """Optically thin isotropic scatterer (c = 0.15 m^-1 over 1 m) around a point source."""
    a, b, power = 0.05, 0.1, 1.0
    scene = Scene.from_dict({
        "grid": {"size": [1.0, 1.0, 1.0], "shape": [8, 8, 8]},
        "spectrum": {"wavelengths": [550.0], "width": 10.0},
        "medium": {"model": "custom", "absorption": a, "scattering": b,
                   "phase": {"type": "isotropic"}},
        "source": [{"type": "point", "position": [0.43, 0.52, 0.61], "power": power}],
        "quadrature": {"directions": 26},
    })
    return solve(scene, radiance=True), a, b, power, np.array([0.43, 0.52, 0.61])


@pytest.mark.parametrize("position", [[0.5, -0.6, 0.45], [0.2, 0.15, 0.3]])
def test_single_scattering_point_source_matches_line_integral(thin_point_source, position):
    """Single scattering along each pixel ray equals quad of
    b / (4 pi) P / (4 pi r^2) exp(-c (r + s)) over the path in the water (2 %)."""
    result, a, b, power, src = thin_point_source
    c = a + b
    camera = make_camera(result, position=position, look_at=[0.5, 0.5, 0.5],
                         up=[0.0, 0.0, 1.0], fov=50.0, resolution=[6, 5])
    image = render(result, camera, terms=("single",))
    origin = np.asarray(position, dtype=float)
    dirs = pixel_directions(camera)
    size = np.ones(3)
    checked = 0
    for row in range(dirs.shape[0]):
        for col in range(dirs.shape[1]):
            d = dirs[row, col]
            t0, t1 = _box_span(origin, d, size)
            if t1 <= t0:
                assert image.radiance[0, row, col] == 0.0
                continue

            def integrand(t, d=d, t0=t0):
                r = float(np.linalg.norm(origin + t * d - src))
                return b / FOUR_PI * power / (FOUR_PI * r * r) * math.exp(-c * (r + t - t0))

            reference, _ = quad(integrand, t0, t1, limit=200, epsabs=0.0, epsrel=1e-8)
            assert image.radiance[0, row, col] == pytest.approx(reference, rel=0.02)
            checked += 1
    assert checked >= 20


def _hg(g: float, mu: float) -> float:
    return (1.0 - g * g) / (FOUR_PI * (1.0 + g * g - 2.0 * g * mu) ** 1.5)


@pytest.mark.parametrize("peak", ["characteristic", "delta_m"])
def test_single_scattering_of_a_peaked_medium_keeps_the_whole_phase_function(peak):
    """HG 0.9 around a point source, the camera looking at the lamp (the glow): the single
    term is quad of b p_HG(theta) P / (4 pi r^2) exp(-c' r - c_v s), the whole b and the
    untruncated HG, with the attenuations of the treatment (uncollided c' = a + (1 - f) b;
    along the view c_v = a + b, delta_m a + (1 - f) b), within 0.5 % per pixel (measured
    0.1 % with this 4 degree field of view, rays passing 4 mm from the lamp, and at 20)."""
    a, b, power, src, g = 0.05, 0.3, 1.0, np.array([0.45, 0.55, 0.6]), 0.9
    scene = Scene.from_dict({
        "grid": {"size": [1.0, 1.0, 1.0], "shape": [8, 8, 8]},
        "spectrum": {"wavelengths": [550.0], "width": 10.0},
        "medium": {"model": "custom", "absorption": a, "scattering": b,
                   "phase": {"type": "henyey_greenstein", "g": g}},
        "source": [{"type": "point", "position": src.tolist(), "power": power}],
        "quadrature": {"directions": 26, "peak": peak},
    })
    result = solve(scene, radiance=True)
    f = result.info["peak"]["truncated_fraction"][0]
    assert f > 0.2    # the treatment removes a large peak: without it the glow is lost
    c_unc = a + (1.0 - f) * b
    c_view = a + (1.0 - f) * b if peak == "delta_m" else a + b
    origin = np.array([0.5, -0.6, 0.5])
    camera = make_camera(result, position=origin.tolist(), look_at=src.tolist(),
                         up=[0.0, 0.0, 1.0], fov=4.0, resolution=[6, 4])
    image = render(result, camera, terms=("single",))
    dirs = pixel_directions(camera)
    for row in range(dirs.shape[0]):
        for col in range(dirs.shape[1]):
            d = dirs[row, col]
            t0, t1 = _box_span(origin, d, np.ones(3))

            def integrand(t, d=d, t0=t0):
                x = origin + t * d
                r = float(np.linalg.norm(x - src))
                mu = float(np.dot((x - src) / r, -d))
                return (b * _hg(g, mu) * power / (FOUR_PI * r * r)
                        * math.exp(-c_unc * r - c_view * (t - t0)))

            reference, _ = quad(integrand, t0, t1, limit=400, epsabs=0.0, epsrel=1e-8)
            assert image.radiance[0, row, col] == pytest.approx(reference, rel=5e-3), (row, col)


def test_a_lambertian_floor_renders_smoothly_between_its_pixels():
    """A lamp over a Lambertian floor in purely absorbing water, a camera looking down: the
    floor's radiance rho E(x) / pi exp(-a t), E the direct irradiance at the hit point, within
    1.5 % per image pixel (measured 0.66 %; the face pixels held constant gave 8.3 %), and the
    steps between neighbouring image pixels those of the closed form within 1 % (measured
    0.4 %; constant face pixels: 14 %), along the row and the diagonal through the lamp."""
    a, rho, power, lamp = 0.1, 0.5, 1.0, np.array([0.5, 0.5, 0.6])
    scene = Scene.from_dict({
        "grid": {"size": [1.0, 1.0, 1.0], "shape": [20, 20, 20]},
        "spectrum": {"wavelengths": [550.0], "width": 10.0},
        "medium": {"model": "custom", "absorption": a, "scattering": 0.0},
        "source": [{"type": "point", "position": lamp.tolist(), "power": power}],
        "boundary": {"z-": {"type": "lambertian", "reflectance": rho}},
        "quadrature": {"directions": 26},
    })
    result = solve(scene, radiance=True)
    origin = np.array([0.5, 0.5, 0.99])
    camera = make_camera(result, position=origin.tolist(), look_at=[0.5, 0.5, 0.0],
                         up=[0.0, 1.0, 0.0], fov=50.0, resolution=[60, 60])
    image = render(result, camera, terms=("surfaces",)).radiance[0]
    dirs = pixel_directions(camera)
    t = -origin[2] / dirs[..., 2]
    d = np.linalg.norm(origin + t[..., None] * dirs - lamp, axis=-1)
    expected = (rho / math.pi * power / (FOUR_PI * d * d) * (lamp[2] / d)
                * np.exp(-a * d) * np.exp(-a * t))
    np.testing.assert_allclose(image, expected, rtol=0.015, atol=0)
    for ours, exact in ((image[30], expected[30]), (np.diag(image), np.diag(expected))):
        steps = ours[1:] / ours[:-1] - exact[1:] / exact[:-1]
        assert np.abs(steps).max() <= 0.01


def test_gather_of_isotropic_radiance_is_b_psi():
    """Isotropic radiance psi scattered by any phase function gives the source b psi, so a ray
    through a homogeneous box sees b psi (1 - e^{-c L}) / c (Lebedev 74, negative weights)."""
    a, b, psi0 = 0.3, 1.5, 0.7
    scene = Scene.from_dict({
        "grid": {"size": [1.0, 1.0, 1.0], "shape": [4, 4, 4]},
        "spectrum": {"wavelengths": [500.0], "width": 10.0},
        "medium": {"model": "custom", "absorption": a, "scattering": b,
                   "phase": {"type": "henyey_greenstein", "g": 0.85}},
        "source": [{"type": "point", "position": [0.5, 0.5, 0.5], "power": 1.0}],
        "quadrature": {"directions": 74},
    })
    solved = solve(scene, radiance=True)
    uniform = dataclasses.replace(solved, radiance=np.full_like(solved.radiance, psi0))
    camera = make_camera(scene, position=[0.5, -1.0, 0.5], look_at=[0.5, 0.5, 0.5],
                         up=[0.0, 0.0, 1.0], fov=40.0, resolution=[5, 5])
    image = render(uniform, camera, terms=("multiple",))
    origin = np.array([0.5, -1.0, 0.5])
    c = a + b
    dirs = pixel_directions(camera)
    for row, col in np.ndindex(dirs.shape[:2]):
        direction = dirs[row, col]
        t0, t1 = _box_span(origin, direction, np.ones(3))
        expected = b * psi0 * -math.expm1(-c * (t1 - t0)) / c if t1 > t0 else 0.0
        assert image.radiance[0, row, col] == pytest.approx(expected, rel=1e-9, abs=1e-15)


def test_missing_radiance_warns_and_names_the_option(thin_point_source, tmp_path):
    """A run saved without radiance renders single scattering only and says how to fix it."""
    result = thin_point_source[0]
    result.save(tmp_path, radiance=False)
    loaded = solver.load(tmp_path)
    camera = make_camera(loaded, resolution=[4, 3])
    with pytest.warns(UserWarning, match="--save-radiance"):
        image = render(loaded, camera)
    assert image.radiance.shape == (1, 3, 4)
    single = render(loaded, camera, terms=("single", "emission", "surfaces"))
    np.testing.assert_array_equal(image.radiance, single.radiance)


def test_save_spectral_round_trip(thin_point_source, tmp_path):
    """The .npy file holds the radiance array (bands, height, width) unchanged."""
    result = thin_point_source[0]
    image = render(result, make_camera(result, resolution=[4, 3]), terms=("single",))
    np.testing.assert_array_equal(np.load(save_spectral(image, tmp_path / "img.npy")),
                                  image.radiance)
    assert save_spectral(image, tmp_path / "img.vti").is_file()


def test_cordis_render_writes_the_png_and_the_radiance_per_band_beside_it(thin_point_source,
                                                                          tmp_path):
    """The .vti beside the PNG holds the radiance of render() per band (row 0 at the top as
    y = H - 1, one cell component per band named like 550nm)."""
    from cordisviz.cli import main
    from solver import vtkfile

    result = thin_point_source[0]
    result.save(tmp_path / "run")
    camera = make_camera(solver.load(tmp_path / "run"), resolution=[6, 4])
    assert main(["render", str(tmp_path / "run"), "-o", str(tmp_path / "view.png"),
                 "--resolution", "6", "4"]) == 0
    assert (tmp_path / "view.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    data = vtkfile.read_image(tmp_path / "view.vti")
    values = vtkfile.cell_values(data, "radiance", tmp_path / "view.vti")
    expected = render(solver.load(tmp_path / "run"), camera).radiance
    # cells x fastest: column (x) within a row, rows from the bottom of the image up
    flipped = expected[:, ::-1, :]
    np.testing.assert_allclose(values.T, flipped.reshape(expected.shape[0], -1), rtol=1e-12)


@pytest.mark.parametrize("fixture", ["thin_point_source", "absorbing_floor"])
def test_progress_reports_every_part_and_leaves_the_image_as_it_is(fixture, request):
    """Marched in parts for the progress callback (also with the per-pixel gather of a box
    with periodic faces), the image equals the one marched at once, exactly."""
    result = request.getfixturevalue(fixture)[0]
    camera = make_camera(result, position=[0.5, -0.8, 0.6], look_at=[0.5, 0.5, 0.4],
                         up=[0.0, 0.0, 1.0], fov=50.0, resolution=[13, 7])
    calls = []
    parts = render(result, camera, progress=lambda done, total, text: calls.append(
        (done, total, text)))
    assert [c[0] for c in calls] == list(range(1, 21))
    assert calls[-1] == (20, 20, "13 x 7 pixels")
    np.testing.assert_array_equal(parts.radiance, render(result, camera).radiance)


def test_camera_errors_name_the_key():
    """Bad camera overrides raise errors naming the camera key and the value."""
    with pytest.raises(ValueError, match=r"camera\.fov"):
        make_camera(None, fov=190.0)
    with pytest.raises(ValueError, match=r"camera\.up"):
        make_camera(None, position=[0.5, 0.5, 2.0], look_at=[0.5, 0.5, 0.0], up=[0.0, 0.0, 1.0])


def test_saved_run_renders_alone_as_the_problem_in_memory(tmp_path):
    """A run folder moved elsewhere, with the scene's tabulated phase file and chlorophyll field
    deleted, renders every term exactly (1e-12) as the run in memory with its Problem."""
    inputs = tmp_path / "inputs"
    inputs.mkdir()
    petzold = "petzold_average_particle_phase_function_mobley1993.csv"
    shutil.copy(solver.data_path("optics", petzold), inputs / "particles.csv")
    rng = np.random.default_rng(3)
    np.save(inputs / "chl.npy", rng.uniform(0.5, 3.0, size=(5, 5, 5)))
    scene = Scene.from_dict({
        "grid": {"size": [1.0, 1.0, 1.0], "shape": [5, 5, 5]},
        "spectrum": {"wavelengths": [440.0, 690.0], "width": 20.0},
        "medium": {"model": "case1", "chlorophyll": "chl.npy",
                   "particle_phase": {"type": "tabulated", "file": "particles.csv"}},
        "fluorescence": {"chlorophyll": {"quantum_yield": 0.1}},
        "source": [{"type": "point", "position": [0.5, 0.5, 0.7], "power": 1.0},
                   {"type": "beam", "face": "z+", "direction": [0.2, 0.0, -1.0],
                    "irradiance": 0.5}],
        "boundary": {"z-": {"type": "lambertian", "reflectance": 0.3}},
        "object": [{"type": "box", "min": [0.2, 0.2, 0.0], "max": [0.4, 0.6, 0.3],
                    "reflectance": 0.5}],
        "quadrature": {"directions": 26, "peak": "characteristic"},
        "camera": {"position": [0.5, -0.6, 0.6], "look_at": [0.5, 0.5, 0.4],
                   "resolution": [8, 6]},
    }, base_dir=inputs)
    problem = Problem.from_scene(scene)
    result = solve(scene, radiance=True)
    in_memory = render(result, make_camera(scene), problem=problem)
    result.save(tmp_path / "run", radiance=True)
    moved = shutil.move(tmp_path / "run", tmp_path / "elsewhere")
    shutil.rmtree(inputs)
    saved = render(solver.load(moved))
    assert np.all(np.isfinite(in_memory.radiance)) and in_memory.radiance.max() > 0.0
    np.testing.assert_allclose(saved.radiance, in_memory.radiance, rtol=1e-12, atol=0.0)


def test_a_floor_under_a_lamp_has_no_ray_effect_steps_at_the_defaults():
    """The images issue's ray-effect case (``tests/benchmarks/ray_effects.py``): a lamp 0.7 m
    over a Lambertian floor in thin isotropic water, 25^3 voxels, default directions (302, as a
    solve that keeps its radiance takes them, with diamond difference in the thin voxels); along
    the row and the diagonals through the point under the lamp no step between neighbouring
    image pixels exceeds the closed form's by more than 2 % (120 x 120 pixels: measured 0.39 %
    and 1.02 %; 146 directions and the exponential closure 0.19 % and 0.36 %; 86 directions: 3.1 %
    and 5.5 %), and the pixel under the lamp is no brighter against the direct light than its
    surroundings 0.1 m away beyond 2 % (measured 0.7 %; 86: 19 %)."""
    from tests.benchmarks.ray_effects import floor_steps

    found = floor_steps(25, pixels=120)
    assert found["result"].info["directions"] == 302
    for name, (_, _, beyond) in found["lines"].items():
        assert beyond <= 0.02, name
    assert abs(found["under"] / found["beside"] - 1.0) <= 0.02
