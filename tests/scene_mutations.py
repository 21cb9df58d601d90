"""Malformed scenes for the fuzz test and ``tests/benchmarks/fuzz_scenes.py``: mutations of
small valid scenes.

A case is made from a mutation class and an integer seed (:func:`make_case`), so a case is
reproduced from its two numbers.  The classes follow the failures users met: wrong types,
NaN / infinite / huge numbers, missing and unknown keys, wrong lengths, deep nesting, sizes
and counts beyond every limit, bad files (devices, FIFOs, folders, missing, too large) as the
scene file or as a table or field it names, and encodings (latin-1, UTF-16, gzip, random
bytes, NUL bytes, truncation).  :mod:`tests.fuzz_worker` runs them.
"""

from __future__ import annotations

import copy
import gzip
import os
import random
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import tomli_w

CLASSES = ("type", "number", "missing", "unknown", "length", "nesting", "size", "file",
           "encoding")

#: Mutations that no scene may accept: a successful run of one is a silent acceptance.
MUST_REFUSE = ("type", "unknown", "nesting", "file", "encoding")


def _bases() -> list[dict]:
    """Small valid scenes that solve in a fraction of a second."""
    cube = {
        "title": "fuzz cube",
        "grid": {"size": [1.0, 1.0, 1.0], "shape": [4, 4, 4]},
        "spectrum": {"wavelengths": [440.0, 550.0]},
        "medium": {"model": "custom", "absorption": [0.5, 0.4], "scattering": 1.0,
                   "phase": {"type": "henyey_greenstein", "g": 0.5}},
        "source": [{"type": "point", "position": [0.5, 0.5, 0.5], "power": 1.0,
                    "spectrum": "flat"}],
        "boundary": {"z-": {"type": "lambertian", "reflectance": 0.3}},
        "object": [{"type": "box", "min": [0.0, 0.0, 0.0], "max": [0.25, 0.25, 0.25],
                    "reflectance": 0.5}],
        "quadrature": {"type": "lebedev", "directions": 6, "peak": "none"},
        "solver": {"method": "krylov", "tolerance": 1e-6, "max_iterations": 200,
                   "rays": 2000, "beam_rays_per_pixel": 2},
    }
    slab = {
        "grid": {"size": [1.0, 1.0, 2.0], "shape": [1, 1, 6]},
        "spectrum": {"start": 500.0, "stop": 520.0, "step": 20.0},
        "medium": {"model": "case1", "chlorophyll": 1.0, "cdom_440": 0.05},
        "fluorescence": {"chlorophyll": {"quantum_yield": 0.05}, "raman": True},
        "source": [{"type": "beam", "face": "z+", "direction": [0.0, 0.0, -1.0],
                    "irradiance": 1.0}],
        "boundary": {"x-": "periodic", "x+": "periodic", "y-": "periodic", "y+": "periodic"},
        "quadrature": {"directions": 6, "peak": "delta_m"},
        "solver": {"method": "orders", "tolerance": 1e-5},
        "camera": {"position": [0.5, -0.5, 0.5], "look_at": [0.5, 0.5, 0.5], "fov": 60.0,
                   "resolution": [8, 6]},
    }
    tabulated = copy.deepcopy(cube)
    tabulated["medium"]["phase"] = {"type": "tabulated", "file": "phase.csv"}
    tabulated["medium"]["absorption"] = 0.3
    return [cube, slab, tabulated]


BASES = _bases()
PHASE_CSV = "angle_deg, value\n0, 10\n10, 5\n45, 1\n90, 0.3\n180, 0.2\n"

NASTY_NUMBERS = (float("nan"), float("inf"), -float("inf"), 1e308, -1e308, 1e300, 10**30,
                 -(10**30), 2**63, -1.0, 0.0, 1e-308, 5e-324, 1e12, -1e12, 1e6)
HUGE = (float("nan"), float("inf"), -float("inf"), 1e308, -1e308, 1e300, 10**30, -(10**30))
WRONG_TYPES = ("abc", "", True, False, [], {}, [1, "x"], {"a": 1}, "1.0", [[1.0]])

#: (path, value) sizes and counts beyond every limit, and some at the edge.
SIZES = (
    ("grid.shape", [1000, 1000, 1000]), ("grid.shape", [100, 100, 100]),
    ("grid.shape", [100000, 100000, 100000]), ("grid.shape", [2**40, 1, 1]),
    ("grid.shape", [300, 300, 300]), ("solver.rays", 10**12), ("solver.rays", 10**9),
    ("grid.shape", [64, 64, 64]),
    ("solver.beam_rays_per_pixel", 10**9), ("solver.beam_rays_per_pixel", 100000),
    ("quadrature.directions", 5810), ("quadrature.directions", 10**6),
    ("solver.max_iterations", 10**12), ("camera.resolution", [100000, 100000]),
    ("spectrum.wavelengths", list(np.linspace(400.0, 700.0, 5000))),
    ("spectrum.step", 1e-9),
)

#: Bad files: (kind, how the case writes or names it).
BAD_FILES = ("dev_zero", "dev_null", "fifo", "folder", "missing", "too_large", "dev_urandom",
             "symlink_loop", "empty")
ENCODINGS = ("latin1", "utf16", "utf16_nobom", "gzip", "random", "nul", "truncated",
             "cp1252_quote", "utf8_bom")


@dataclass
class Case:
    """One fuzz case: the scene file to run, what was done to it, and whether it must be
    refused."""

    label: str
    kind: str
    scene_path: Path
    must_refuse: bool
    mutated: str = ""
    extra: dict = field(default_factory=dict)


def _paths(node, prefix: str = "") -> list[str]:
    """Dotted paths of every entry of a nested scene dict (lists by index)."""
    out = []
    if isinstance(node, dict):
        for key, value in node.items():
            path = f"{prefix}.{key}" if prefix else key
            out.append(path)
            out += _paths(value, path)
    elif isinstance(node, list):
        for i, value in enumerate(node):
            path = f"{prefix}[{i}]"
            out.append(path)
            out += _paths(value, path)
    return out


def _split(path: str) -> list:
    steps = []
    for part in path.split("."):
        match = re.fullmatch(r"([^\[]+)((?:\[\d+\])*)", part)
        steps.append(match.group(1))
        steps += [int(n) for n in re.findall(r"\[(\d+)\]", match.group(2))]
    return steps


def _get(data, path: str):
    node = data
    for step in _split(path):
        node = node[step]
    return node


def _set(data, path: str, value) -> None:
    steps = _split(path)
    node = data
    for step in steps[:-1]:
        node = node[step]
    node[steps[-1]] = value


def _delete(data, path: str) -> None:
    steps = _split(path)
    node = data
    for step in steps[:-1]:
        node = node[step]
    del node[steps[-1]]


def _leaves(data) -> list[str]:
    return [p for p in _paths(data) if not isinstance(_get(data, p), dict | list)]


def _misspelt(word: str, rng: random.Random) -> str:
    if len(word) < 3 or rng.random() < 0.3:
        return word + rng.choice(["s", "_x", "2"])
    i = rng.randrange(len(word))
    return word[:i] + rng.choice("abcdefghijklmnopqrstuvwxyz") + word[i + 1:]


def dump_toml(data: dict) -> str:
    """TOML text of a scene dict; numbers TOML cannot hold (NaN, inf, huge ints) written by
    hand so that the scene reader sees them."""
    return tomli_w.dumps(data)


def _toml_safe(value):
    """tomli_w cannot write ints beyond 64 bits: they become floats."""
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) >= 2**63:
        return float(value)
    return value


def make_case(kind: str, seed: int, folder: Path) -> Case:
    """Write the case ``(kind, seed)`` into ``folder`` and describe it.

    Parameters
    ----------
    kind : str
        One of :data:`CLASSES`.
    seed : int
        Chooses the base scene, the entry mutated and the value.
    folder : pathlib.Path
        An empty folder for the scene file and the files it names.
    """
    rng = random.Random(f"{kind}:{seed}")
    base_index = rng.randrange(len(BASES))
    data = copy.deepcopy(BASES[base_index])
    (folder / "phase.csv").write_text(PHASE_CSV)
    scene = folder / "scene.toml"
    label = f"{kind}/{seed} base {base_index}"
    must = kind in MUST_REFUSE
    mutated = ""
    if kind == "type":
        mutated = rng.choice(_leaves(data))
        value = rng.choice(WRONG_TYPES)
        original = _get(data, mutated)
        if mutated == "title" or isinstance(value, type(original)) or (
                isinstance(original, int | float) and isinstance(value, int | float)):
            value = rng.choice([[1.0], {"a": 1}, [1, "x"]] if isinstance(original, str)
                               else ["abc", [1, "x"], {"a": 1}])
        _set(data, mutated, value)
    elif kind == "number":
        numeric = [p for p in _leaves(data) if isinstance(_get(data, p), int | float)
                   and not isinstance(_get(data, p), bool)]
        mutated = rng.choice(numeric)
        value = rng.choice(NASTY_NUMBERS)
        must = value in HUGE or (isinstance(value, float) and not np.isfinite(value))
        _set(data, mutated, value)
    elif kind == "missing":
        mutated = rng.choice(_paths(data))
        _delete(data, mutated)
    elif kind == "unknown":
        tables = [p for p in _paths(data) if isinstance(_get(data, p), dict)] + [""]
        where = rng.choice(tables)
        node = _get(data, where) if where else data
        name = _misspelt(rng.choice(list(node) or ["type"]), rng)
        if name in node:
            name += "_unknown"
        node[name] = 1.0
        mutated = f"{where}.{name}" if where else name
    elif kind == "length":
        lists = [p for p in _paths(data) if isinstance(_get(data, p), list)
                 and p not in ("source", "object")]
        mutated = rng.choice(lists)
        items = _get(data, mutated)
        choice = rng.choice(["drop", "add", "empty", "many"])
        if choice == "drop" and items:
            _set(data, mutated, items[:-1])
        elif choice == "add":
            _set(data, mutated, items + items[-1:])
        elif choice == "empty":
            _set(data, mutated, [])
        else:
            _set(data, mutated, items * 50)
    elif kind == "nesting":
        # written by hand: the TOML writer (and any recursive code) stops far short of 2000
        mutated = rng.choice(_leaves(data))
        depth = rng.choice([3, 40, 200, 2000])
        inner = dump_toml({"v": _plain(_get(data, mutated))}).split("=", 1)[1].strip()
        opening = [rng.choice(["[", "{ a = "]) for _ in range(depth)]
        closing = ["]" if o == "[" else " }" for o in reversed(opening)]
        _set(data, mutated, "@DEEP@")
        text = dump_toml(_plain(data)).replace('"@DEEP@"', "".join(opening) + inner
                                            + "".join(closing))
        scene.write_text(text)
        return Case(label=f"{label}: {mutated} nested {depth} deep", kind=kind,
                    scene_path=scene, must_refuse=True, mutated=mutated)
    elif kind == "size":
        mutated, value = rng.choice(SIZES)
        if mutated.startswith("camera") and "camera" not in data:
            data["camera"] = {}
        if mutated == "spectrum.step":
            data["spectrum"] = {"start": 400.0, "stop": 700.0, "step": value}
        elif mutated == "spectrum.wavelengths":
            data["spectrum"] = {"wavelengths": value}
            data["medium"] = {"model": "custom", "absorption": 0.5, "scattering": 1.0}
        else:
            _set(data, mutated, value)
        if mutated == "grid.shape" and value in ([100, 100, 100], [300, 300, 300]):
            # the user's failures: 100^3 x 302 grew to 10.4 GB, 300^3 cast rays for minutes
            data["quadrature"]["directions"] = 302
        must = mutated not in ("grid.shape", "quadrature.directions", "spectrum.wavelengths") \
            or value in ([100000, 100000, 100000], [2**40, 1, 1], 10**6)
    if kind in ("file", "encoding"):
        return _file_case(kind, rng, data, folder, label, base_index)
    text = dump_toml(_plain(data))
    scene.write_text(text)
    return Case(label=f"{label}: {mutated}", kind=kind, scene_path=scene, must_refuse=must,
                mutated=mutated)


def _plain(value):
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_plain(v) for v in value]
    if isinstance(value, np.floating):
        return float(value)
    return _toml_safe(value)


def _bad_file(kind: str, folder: Path, name: str) -> Path:
    path = folder / name
    if kind == "dev_zero":
        return Path("/dev/zero")
    if kind == "dev_null":
        return Path("/dev/null")
    if kind == "dev_urandom":
        return Path("/dev/urandom")
    if kind == "fifo":
        os.mkfifo(path)
    elif kind == "folder":
        path.mkdir()
    elif kind == "too_large":
        with open(path, "wb") as stream:
            stream.truncate(64 << 20)
    elif kind == "symlink_loop":
        path.symlink_to(path)
    elif kind == "empty":
        path.write_bytes(b"")
    return path


def _encoded(kind: str, text: str, rng: random.Random) -> bytes:
    if kind == "latin1":
        return text.replace("title", 'title = "caf\u00e9"\nx_').encode("latin-1") \
            if "title" in text else ('title = "caf\u00e9"\n' + text).encode("latin-1")
    if kind == "utf16":
        return text.encode("utf-16")
    if kind == "utf16_nobom":
        return text.encode("utf-16-le")
    if kind == "gzip":
        return gzip.compress(text.encode())
    if kind == "random":
        return rng.randbytes(rng.choice([1, 100, 4096]))
    if kind == "nul":
        data = text.encode()
        i = rng.randrange(len(data))
        return data[:i] + b"\0" + data[i:]
    if kind == "truncated":
        data = text.encode()
        return data[: rng.randrange(1, len(data))]
    if kind == "cp1252_quote":
        return ('title = "\u201cquoted\u201d"\n' + text).encode("cp1252")
    return b"\xef\xbb\xbf" + text.encode()


def _file_case(kind, rng, data, folder, label, base_index) -> Case:
    scene = folder / "scene.toml"
    text = dump_toml(_plain(data))
    if kind == "file":
        bad = rng.choice(BAD_FILES)
        target = rng.choice(["scene", "phase"]) if base_index == 2 else "scene"
        if target == "scene":
            path = _bad_file(bad, folder, "bad.toml")
            must = True
        else:
            path = _bad_file(bad, folder, "bad.csv")
            data["medium"]["phase"]["file"] = str(path)
            scene.write_text(dump_toml(_plain(data)))
            must = True
            return Case(label=f"{label}: {bad} as the phase table", kind=kind,
                        scene_path=scene, must_refuse=must, mutated="medium.phase.file")
        return Case(label=f"{label}: {bad} as the scene file", kind=kind, scene_path=path,
                    must_refuse=must)
    encoding = rng.choice(ENCODINGS)
    target = rng.choice(["scene", "phase"]) if base_index == 2 else "scene"
    if target == "phase":
        (folder / "phase.csv").write_bytes(_encoded(encoding, PHASE_CSV, rng))
        scene.write_text(text)
        must = encoding not in ("utf8_bom", "truncated")
        return Case(label=f"{label}: {encoding} phase table", kind=kind, scene_path=scene,
                    must_refuse=must, mutated="medium.phase.file")
    scene.write_bytes(_encoded(encoding, text, rng))
    must = encoding not in ("utf8_bom", "truncated")
    return Case(label=f"{label}: {encoding} scene file", kind=kind, scene_path=scene,
                must_refuse=must)
