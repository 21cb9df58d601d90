"""The one guarded reader of the files a scene names: scene and sweep TOML, tables, fields.

Every input file goes through :func:`regular_file` (it exists and is a regular file, not a
folder, a device such as ``/dev/zero``, a FIFO or a socket, and is no larger than its limit)
and text files through :func:`read_text` (UTF-8, with the byte offset, line and column of the
first byte that is not, and a name for the usual wrong formats: UTF-16, gzip, binary data).
:func:`read_toml` adds a nesting limit, so a deeply nested file is an error with its line, not
a ``RecursionError``.

Examples
--------
>>> read_text("/", what="scene file")
Traceback (most recent call last):
...
solver.scene.keys.SceneError: /: the scene file is a folder, not a file
"""

from __future__ import annotations

import os
import re
import stat
import tomllib
from pathlib import Path
from typing import Any

from solver.scene.keys import SceneError

MIB = 1 << 20
#: Largest scene or sweep file [bytes].
SCENE_BYTES = 16 * MIB
#: Largest text table (a tabulated phase function) [bytes].
TABLE_BYTES = 16 * MIB
#: Largest voxel field file (``.npy``, ``.vti``) [bytes].
FIELD_BYTES = 4096 * MIB
#: Deepest nesting of arrays and tables in a TOML file.
TOML_DEPTH = 32

_SIGNATURES = (
    (b"\x1f\x8b", "gzip-compressed data; decompress it first"),
    (b"\xff\xfe", "UTF-16 text (little-endian byte-order mark); save it as UTF-8"),
    (b"\xfe\xff", "UTF-16 text (big-endian byte-order mark); save it as UTF-8"),
    (b"PK\x03\x04", "a zip archive; extract it first"),
)


def resolved(path: str | Path, *, what: str, key: str = "") -> Path:
    """``path`` made absolute with its symbolic links followed.

    Raises
    ------
    SceneError
        For a loop of symbolic links.
    """
    try:
        return Path(path).expanduser().resolve()
    except (RuntimeError, OSError) as err:
        where = f"{key}: " if key else ""
        raise SceneError(f"{where}{path}: cannot follow the path of the {what} "
                         f"({getattr(err, 'strerror', None) or err})") from None


def regular_file(path: str | Path, *, what: str, limit: int, key: str = "") -> Path:
    """Check that ``path`` is a regular file of at most ``limit`` bytes.

    Parameters
    ----------
    path : str or pathlib.Path
        The file (symbolic links are followed).
    what : str
        What the file is, for messages (``"scene file"``).
    limit : int
        Largest size accepted, [bytes].
    key : str
        Key path that named the file, put in front of the message.

    Returns
    -------
    pathlib.Path

    Raises
    ------
    SceneError
        Missing, a folder, not a regular file, unreadable, or larger than ``limit``.
    """
    path = Path(path)
    where = f"{key}: " if key else ""
    try:
        info = os.stat(path)
    except FileNotFoundError:
        raise SceneError(f'{where}{path}: the {what} is not found') from None
    except OSError as err:
        raise SceneError(f"{where}{path}: cannot read the {what} ({err.strerror})") from None
    if stat.S_ISDIR(info.st_mode):
        raise SceneError(f"{where}{path}: the {what} is a folder, not a file")
    if not stat.S_ISREG(info.st_mode):
        raise SceneError(f"{where}{path}: the {what} is not a regular file (a device, FIFO "
                         f"or socket)")
    if info.st_size > limit:
        raise SceneError(f"{where}{path}: the {what} has {info.st_size} bytes, more than the "
                         f"{_size(limit)} it may have")
    return path


def read_text(path: str | Path, *, what: str, limit: int = SCENE_BYTES, key: str = "") -> str:
    """The text of a UTF-8 file, read through :func:`regular_file`'s checks.

    A UTF-8 byte-order mark is dropped.

    Raises
    ------
    SceneError
        As :func:`regular_file`, or when the bytes are not UTF-8 text (gzip, UTF-16, a zip
        archive, a NUL byte, or an invalid byte: its offset, line and column).
    """
    path = regular_file(path, what=what, limit=limit, key=key)
    where = f"{key}: " if key else ""
    try:
        with open(path, "rb") as stream:
            data = stream.read(limit + 1)
    except OSError as err:
        raise SceneError(f"{where}{path}: cannot read the {what} ({err.strerror})") from None
    if len(data) > limit:
        raise SceneError(f"{where}{path}: the {what} has more than the {_size(limit)} it may "
                         f"have")
    for signature, kind in _SIGNATURES:
        if data.startswith(signature):
            raise SceneError(f"{where}{path}: the {what} is not UTF-8 text: {kind}")
    nul = data.find(b"\0")
    if nul >= 0:
        line, column = _position(data, nul)
        raise SceneError(f"{where}{path}: the {what} is not text: a NUL byte at offset {nul} "
                         f"(line {line}, column {column})")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as err:
        line, column = _position(data, err.start)
        raise SceneError(
            f"{where}{path}: the {what} is not UTF-8 text: byte 0x{data[err.start]:02x} at "
            f"offset {err.start} (line {line}, column {column}) is not valid UTF-8; save the "
            f"file as UTF-8") from None
    return text.removeprefix("\ufeff")


def read_toml(path: str | Path, *, what: str = "scene file") -> dict[str, Any]:
    """A TOML file as a dict: :func:`read_text`, nesting at most :data:`TOML_DEPTH`.

    Raises
    ------
    SceneError
        As :func:`read_text`; for a syntax error (file, line and column) or nesting deeper
        than :data:`TOML_DEPTH`.
    """
    text = read_text(path, what=what)
    deep = _too_deep(text)
    if deep is not None:
        raise SceneError(f"{path}:{deep}: the {what} nests arrays or tables more than "
                         f"{TOML_DEPTH} deep (line {deep})")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        message = str(err)
        where = re.search(r"\(at line (\d+), column (\d+)\)$", message)
        if where:
            what_ = message[: where.start()].strip()
            raise SceneError(f"{path}:{where.group(1)}: TOML syntax error at line "
                             f"{where.group(1)}, column {where.group(2)}: {what_}") from None
        raise SceneError(f"{path}: TOML syntax error: {message}") from None
    except RecursionError:
        raise SceneError(f"{path}: the {what} nests too deeply") from None
    if _depth(data) > TOML_DEPTH:
        raise SceneError(f"{path}: the {what} nests keys more than {TOML_DEPTH} deep")
    return data


def _too_deep(text: str) -> int | None:
    """The line where brackets and braces outside strings and comments first nest deeper
    than :data:`TOML_DEPTH` (an upper bound of the TOML nesting), or None."""
    depth = 0
    line = 1
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if c == "\n":
            line += 1
        elif c == "#":
            end = text.find("\n", i)
            i = n if end < 0 else end
            continue
        elif c in "\"'":
            quote = c * 3 if text.startswith(c * 3, i) else c
            i += len(quote)
            while i < n and not text.startswith(quote, i):
                if text[i] == "\\" and c == '"':
                    i += 1
                elif text[i] == "\n":
                    line += 1
                    if len(quote) == 1:
                        break
                i += 1
            i += len(quote)
            continue
        elif c in "[{":
            depth += 1
            if depth > TOML_DEPTH:
                return line
        elif c in "]}":
            depth = max(depth - 1, 0)
        i += 1
    return None


def _depth(value: Any) -> int:
    """Nesting depth of dicts and lists, without recursion."""
    deepest = 0
    stack = [(value, 0)]
    while stack:
        node, level = stack.pop()
        if isinstance(node, dict | list):
            deepest = max(deepest, level + 1)
            if deepest > TOML_DEPTH:
                return deepest
            stack.extend((child, level + 1)
                         for child in (node.values() if isinstance(node, dict) else node))
    return deepest


def _position(data: bytes, offset: int) -> tuple[int, int]:
    """(line, column), both from 1, of byte ``offset``."""
    head = data[:offset]
    return head.count(b"\n") + 1, offset - (head.rfind(b"\n") + 1) + 1


def _size(limit: int) -> str:
    return f"{limit // MIB} MiB" if limit >= MIB else f"{limit} bytes"
