"""The guarded reader and the limits: every malformed input of the kinds users met is a
``cordis: error:`` (exit 2) naming the file (with the byte offset) or the key, never a
traceback, a hang or a silent acceptance."""

from __future__ import annotations

import copy
import gzip
import os

import numpy as np
import pytest
import tomli_w

import solver
from cordisviz.cli import main
from solver.scene.reading import TOML_DEPTH, read_text, read_toml

SCENE = {
    "grid": {"size": [1.0, 1.0, 1.0], "shape": [2, 2, 2]},
    "spectrum": {"wavelengths": [440.0, 550.0]},
    "medium": {"model": "custom", "absorption": 0.5, "scattering": 1.0},
    "source": [{"type": "point", "position": [0.5, 0.5, 0.5], "power": 1.0}],
}
TEXT = tomli_w.dumps(SCENE)


def cordis_run(capsys, scene, tmp_path) -> tuple[int, str]:
    status = main(["run", str(scene), "-o", str(tmp_path / "out"), "-q"])
    return status, capsys.readouterr().err


@pytest.mark.parametrize("content, message", [
    (TEXT.encode("utf-16"), "is not UTF-8 text: UTF-16 text (little-endian byte-order mark)"),
    (gzip.compress(TEXT.encode()), "is not UTF-8 text: gzip-compressed data"),
    (b'title = "caf\xe9"\n' + TEXT.encode(),
     "is not UTF-8 text: byte 0xe9 at offset 12 (line 1, column 13) is not valid UTF-8"),
    (b"[grid]\nsize = [1.0, \x00]\n", "is not text: a NUL byte at offset 20 (line 2, column 14)"),
    (b"\x80\x81garbage",
     "is not UTF-8 text: byte 0x80 at offset 0 (line 1, column 1) is not valid UTF-8"),
])
def test_a_scene_file_that_is_not_utf8_names_the_file_and_offset(tmp_path, capsys, content,
                                                                 message):
    path = tmp_path / "scene.toml"
    path.write_bytes(content)
    status, err = cordis_run(capsys, path, tmp_path)
    assert status == 2
    assert err == f"cordis: error: {path}: the scene file {message}" + (
        "; save the file as UTF-8\n" if "valid UTF-8" in message else
        "; save it as UTF-8\n" if "UTF-16" in message else
        "; decompress it first\n" if "gzip" in message else "\n")


def test_a_utf8_byte_order_mark_is_accepted(tmp_path):
    path = tmp_path / "scene.toml"
    path.write_bytes(b"\xef\xbb\xbf" + TEXT.encode())
    assert solver.Scene.from_toml(path).grid.shape == (2, 2, 2)


def _created(path):
    path.write_bytes(b"")
    return path


@pytest.mark.parametrize("make, message", [
    (lambda p: os.mkfifo(p), "is not a regular file (a device, FIFO or socket)"),
    (lambda p: p.mkdir(), "is a folder, not a file"),
    (lambda p: None, "is not found"),
    (lambda p: p.symlink_to(p), "cannot follow the path of the scene file"),
    (lambda p: os.truncate(_created(p), 17 << 20),
     f"has {17 << 20} bytes, more than the 16 MiB it may have"),
])
def test_a_scene_path_that_is_not_a_small_regular_file_is_refused_unread(tmp_path, capsys,
                                                                         make, message):
    path = tmp_path / "scene.toml"
    make(path)
    status, err = cordis_run(capsys, path, tmp_path)
    assert status == 2
    assert err.startswith(f"cordis: error: {path}")
    assert message in err


@pytest.mark.parametrize("device", ["/dev/zero", "/dev/null", "/dev/urandom"])
def test_devices_as_the_scene_file(tmp_path, capsys, device):
    status, err = cordis_run(capsys, device, tmp_path)
    assert status == 2
    assert err == (f"cordis: error: {device}: the scene file is not a regular file "
                   f"(a device, FIFO or socket)\n")


@pytest.mark.parametrize("opening, closing", [("[", "]"), ("{ a = ", " }")])
def test_deep_nesting_is_refused_with_its_line(tmp_path, opening, closing):
    path = tmp_path / "deep.toml"
    path.write_text("\nx = " + opening * 5000 + "1" + closing * 5000 + "\n" + TEXT)
    with pytest.raises(solver.SceneError, match=rf"deep.toml:2: the scene file nests "
                                                rf"arrays or tables more than {TOML_DEPTH}"):
        read_toml(path)
    # the file's own table is the first level
    depth = TOML_DEPTH - 1
    path.write_text("x = " + opening * depth + "1" + closing * depth + "\n" + TEXT)
    assert "x" in read_toml(path)


def test_deep_dotted_keys_are_refused(tmp_path):
    path = tmp_path / "dotted.toml"
    path.write_text("a" + ".a" * 100 + " = 1\n")
    with pytest.raises(solver.SceneError, match="nests keys more than 32 deep"):
        read_toml(path)


def test_brackets_inside_strings_and_comments_do_not_count(tmp_path):
    path = tmp_path / "strings.toml"
    path.write_text('a = "' + "[" * 100 + '"\n# ' + "{" * 100 + "\nb = '''\n" + "[" * 100
                    + "\n'''\n")
    assert read_toml(path)["a"] == "[" * 100


def _tabulated(tmp_path, content: bytes | None = None, file: str = "phase.csv") -> dict:
    scene = copy.deepcopy(SCENE)
    if content is not None:
        (tmp_path / file).write_bytes(content)
    scene["medium"]["phase"] = {"type": "tabulated", "file": str(tmp_path / file)}
    return scene


@pytest.mark.parametrize("content, message", [
    ("angle, value\n0, 1\n180, 1\n# caf\u00e9\n".encode("latin-1"),
     "medium.phase.file: {path}: the phase table is not UTF-8 text: byte 0xe9 at offset 30 "
     "(line 4, column 6)"),
    (bytes(range(256)), "medium.phase.file: {path}: the phase table is not text: a NUL byte "
                        "at offset 0"),
    ("angle, value\n0, 1\n".encode("utf-16"), "medium.phase.file: {path}: the phase table is "
                                             "not UTF-8 text: UTF-16"),
])
def test_a_phase_table_that_is_not_text_is_refused_when_the_scene_is_read(tmp_path, content,
                                                                         message):
    with pytest.raises(solver.SceneError) as err:
        solver.Scene.from_dict(_tabulated(tmp_path, content))
    assert str(err.value).startswith(message.format(path=tmp_path / "phase.csv"))


@pytest.mark.parametrize("file, message", [
    ("/dev/null", 'medium.phase.file: "/dev/null" is not a regular file'),
    ("/tmp", 'medium.phase.file: "/tmp" is a folder, not a file'),
])
def test_devices_and_folders_as_the_phase_table(tmp_path, file, message):
    scene = copy.deepcopy(SCENE)
    scene["medium"]["phase"] = {"type": "tabulated", "file": file}
    with pytest.raises(solver.SceneError, match=message):
        solver.Scene.from_dict(scene)


def _with(path: str, value) -> dict:
    scene = copy.deepcopy(SCENE)
    node = scene
    *parents, last = path.split(".")
    for step in parents:
        node = node[int(step)] if step.isdigit() else node.setdefault(step, {})
    node[last] = value
    return scene


@pytest.mark.parametrize("path, value, message", [
    ("source.0.power", 1e308, "source[0].power: must be between -1e+09 and 1e+09, got 1e+308"),
    ("source.0.power", "abc",
     'source[0].power: must be a number [W] or a list of one per band, got "abc"'),
    ("medium.absorption", 1e300, "medium.absorption: must be between -1e+09 and 1e+09"),
    ("solver.rays", 10**12, "solver.rays: must be at most 100000000, got 1000000000000"),
    ("solver.beam_rays_per_pixel", 10**9, "solver.beam_rays_per_pixel: must be at most 64"),
    ("solver.max_iterations", 10**12, "solver.max_iterations: must be at most 1000000"),
    ("quadrature.directions", 10**6, "quadrature.directions: must be at most 5810"),
    ("grid.shape", [100000, 2, 2], "grid.shape[0]: must be at most 65536, got 100000"),
    ("grid.shape", [2048, 2048, 2048], "grid.shape: at most 1073741824 voxels (1024^3), got "
                                       "[2048, 2048, 2048]"),
    ("grid.size", [1.0, 1e-300, 1.0], "grid.size[1]: must be between 1e-06 and 1e+06 m"),
    ("spectrum.wavelengths", list(range(400, 1500)), "spectrum.wavelengths: at most 1000 bands, "
                                                     "got 1100"),
    ("spectrum", {"start": 400.0, "stop": 700.0, "step": 1e-6},
     "spectrum.step: at most 1000 bands, got about 3e+08"),
    ("camera", {"position": [0.5, -1.0, 0.5], "look_at": [0.5, 0.5, 0.5],
                "resolution": [100000, 10]}, "camera.resolution[0]: must be at most 16384"),
])
def test_numbers_and_counts_beyond_their_limits_name_the_key(path, value, message):
    with pytest.raises(solver.SceneError) as err:
        solver.Scene.from_dict(_with(path, value))
    assert str(err.value).startswith(message)


def test_a_complex_chlorophyll_field_is_refused():
    scene = {**copy.deepcopy(SCENE), "spectrum": {"wavelengths": [500.0, 550.0]},
             "medium": {"model": "case1", "chlorophyll": np.full((2, 2, 2), 1 + 1j)}}
    with pytest.raises(solver.SceneError, match="medium.chlorophyll: field given is not an "
                                                "array of real numbers"):
        solver.Scene.from_dict(scene)


@pytest.mark.parametrize("name, value", [("source.0.power", 1e308), ("medium.chlorophyll", 1e308)])
def test_huge_inputs_are_cli_errors(tmp_path, capsys, name, value):
    scene = _with(name, value)
    if name.startswith("medium"):
        scene["medium"] = {"model": "case1", "chlorophyll": value}
        scene["spectrum"] = {"wavelengths": [500.0, 550.0]}
    path = tmp_path / "scene.toml"
    path.write_text(tomli_w.dumps(scene))
    status, err = cordis_run(capsys, path, tmp_path)
    assert status == 2
    key = name.replace(".0.", "[0].")
    assert err.startswith(f"cordis: error: {key}: must be between -1e+09 and 1e+09")


def test_read_text_drops_a_utf8_byte_order_mark(tmp_path):
    path = tmp_path / "t.csv"
    path.write_bytes(b"\xef\xbb\xbfa")
    assert read_text(path, what="table") == "a"
