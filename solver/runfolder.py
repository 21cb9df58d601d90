"""Run folders written all or nothing: a staging folder, a manifest, one atomic switch.

A run is written into a staging folder beside its final name (``.<name>.staging-<token>``),
with a ``manifest.json`` written last that lists every file with its size and SHA-256.  The
staging folder then takes the final name in one step: where the final folder exists, the two
are exchanged atomically (``renameat2(RENAME_EXCHANGE)``, Linux) and the old run, now under
the staging name, is removed; where the system cannot exchange, the old run is first renamed
aside (``.<name>.old-<token>``).  A process killed at any instant therefore leaves under the
final name either the complete old run or the complete new one (in the fallback, for the
instant between the two renames, no folder, with the old run complete beside it; the next
write or :func:`verify` names it).

Files in the old folder that are not part of a run (figures drawn into it, notes) are carried
into the new one as hard links before the switch.  One writer per output folder at a time: a
write starts by removing the staging folders and moved-aside runs that killed writes left.
:func:`verify` checks a folder against its manifest: a file missing, changed or not listed
refuses the folder.
"""

from __future__ import annotations

import ctypes
import errno
import hashlib
import json
import os
import re
import secrets
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from solver.vtkfile import fsync

MANIFEST_FILE = "manifest.json"
MANIFEST_FORMAT = 1

#: Names a run writes (files, and the piece folders of its ``.vtm`` files, with the
#: ``_<token>`` suffix of earlier versions): an unlisted entry of these names is another run's.
RUN_ENTRY = re.compile(
    r"(fields\.vti|boundary\.vtm|surfaces\.vtm|radiance\.vti|optics\.vti|balance\.csv|"
    r"run\.json|manifest\.json|(boundary|surfaces)(_[0-9a-f]{8})?(\.vtm)?|"
    r"\..*\.[0-9a-f]{8}\.tmp)")

_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


class RunFolderError(OSError):
    """An output folder that cannot be written, or a folder that is not one complete run."""


def check_output_folder(folder: str | Path) -> Path:
    """Check, before any solve, that a run can be written to ``folder``.

    Parameters
    ----------
    folder : str or pathlib.Path
        The output folder: new, empty, or holding a CORDIS run (which is replaced).

    Returns
    -------
    pathlib.Path
        The folder as an absolute path.

    Raises
    ------
    RunFolderError
        For an empty name, an existing file, the current folder or one above it, a folder
        holding other files but no run, or a parent that cannot be written.
    """
    if isinstance(folder, str) and not folder.strip():
        raise RunFolderError("output folder: the name is empty")
    path = Path(folder).expanduser().absolute()
    resolved = path.resolve()
    if resolved == Path(resolved.anchor) or resolved in (Path.cwd(), *Path.cwd().parents):
        raise RunFolderError(f"{path}: output folder is the current folder or one above it; "
                             f"name a folder of its own")
    if path.exists() or path.is_symlink():
        if not path.is_dir():
            raise RunFolderError(f"{path}: exists and is not a folder")
        entries = [e.name for e in path.iterdir()]
        if entries and not any(RUN_ENTRY.fullmatch(name) for name in entries):
            raise RunFolderError(
                f"{path}: the folder holds files but no CORDIS run ({_listing(entries)}); a "
                f"run replaces the whole folder, so name a new or empty one")
    parent = _existing_parent(path)
    if not parent.is_dir():
        raise RunFolderError(f"{parent}: is not a folder, cannot create {path}")
    try:
        # the staging folder is made beside the output folder: try making one there
        os.rmdir(tempfile.mkdtemp(prefix=f".{path.name}.probe-", dir=parent))
    except OSError as err:
        raise RunFolderError(f"{path}: cannot create the output folder in {parent} "
                             f"({err.strerror or err})") from None
    return path


@contextmanager
def staged_folder(folder: str | Path) -> Iterator[Path]:
    """A staging folder to write a run into, switched onto ``folder`` when the block ends.

    Parameters
    ----------
    folder : str or pathlib.Path
        Final output folder (checked with :func:`check_output_folder`).

    Yields
    ------
    pathlib.Path
        The empty staging folder.  Leaving the block normally writes the manifest, carries
        the old folder's own files over and switches; an exception removes the staging
        folder and leaves ``folder`` as it was.
    """
    # a symbolic link to a run folder: the run replaces the folder it points to
    final = Path(os.path.realpath(check_output_folder(folder)))
    final.parent.mkdir(parents=True, exist_ok=True)
    _recover(final)
    stage = final.with_name(f".{final.name}.staging-{secrets.token_hex(4)}")
    stage.mkdir()
    try:
        yield stage
        write_manifest(stage)
        if final.is_dir():
            _carry_own_files(final, stage)
        _switch(stage, final)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise


def write_manifest(folder: Path) -> Path:
    """Flush every file of ``folder`` to disk and list it in ``manifest.json`` (written last,
    itself flushed, with the folder)."""
    files = {}
    for path in sorted(p for p in folder.rglob("*") if p.is_file()):
        fsync(path)
        files[path.relative_to(folder).as_posix()] = {"bytes": path.stat().st_size,
                                                      "sha256": _digest(path)}
    for sub in sorted({p.parent for p in folder.rglob("*")} | {folder}):
        fsync(sub)
    folders = sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_dir())
    manifest = folder / MANIFEST_FILE
    manifest.write_text(json.dumps({"format": MANIFEST_FORMAT, "files": files,
                                    "folders": folders}, indent=1))
    fsync(manifest)
    fsync(folder)
    return manifest


def verify(folder: str | Path) -> None:
    """Check that ``folder`` holds one complete run: its manifest and files agree.

    Raises
    ------
    RunFolderError
        When the manifest is missing or unreadable, a listed file is missing or differs in
        size or SHA-256, or a run file is there that the manifest does not list (a folder
        mixing two runs).
    """
    folder = Path(folder)
    manifest = folder / MANIFEST_FILE
    if not manifest.is_file():
        aside = sorted(folder.parent.glob(f".{glob_escape(folder.name)}.old-*"))
        hint = (f"; the previous run was moved aside to {aside[0]} by a write that was "
                f"interrupted (the next run into {folder.name} puts it back first)"
                if aside and not folder.exists() else "")
        raise RunFolderError(f"{folder}: incomplete run folder: no {MANIFEST_FILE} (written "
                             f"by an interrupted or older CORDIS, or not a run){hint}")
    try:
        record = json.loads(manifest.read_text(encoding="utf-8"))
        listed, folders = dict(record["files"]), list(record.get("folders", []))
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise RunFolderError(f"{manifest}: unreadable manifest ({err})") from None
    for name, entry in listed.items():
        path = folder / name
        if not path.is_file():
            raise RunFolderError(f"{folder}: incomplete run folder: {name} is missing")
        if path.stat().st_size != entry["bytes"] or _digest(path) != entry["sha256"]:
            raise RunFolderError(f"{folder}: mixed or damaged run folder: {name} is not the "
                                 f"file its manifest lists (size or SHA-256 differ)")
    for sub in folders:
        strays = [p.relative_to(folder).as_posix() for p in (folder / sub).glob("*")
                  if p.is_file() and p.relative_to(folder).as_posix() not in listed]
        if strays:
            raise RunFolderError(f"{folder}: mixed run folder: {_listing(strays)} not listed "
                                 f"in its manifest (left by another run)")
    tops = {name.split("/")[0] for name in [*listed, *folders]} | {MANIFEST_FILE}
    extra = [e.name for e in folder.iterdir()
             if RUN_ENTRY.fullmatch(e.name) and e.name not in tops]
    if extra:
        raise RunFolderError(f"{folder}: mixed run folder: {_listing(extra)} not listed in "
                             f"its manifest (left by another run)")


def glob_escape(name: str) -> str:
    """``name`` with glob wildcards escaped."""
    return re.sub(r"([*?\[])", r"[\1]", name)


def _switch(stage: Path, final: Path) -> None:
    """Give ``stage`` the name ``final`` in one step (see the module docstring)."""
    if not final.exists():
        os.rename(stage, final)
    elif _exchange(stage, final):
        shutil.rmtree(stage, ignore_errors=True)
        return
    else:
        aside = final.with_name(f".{final.name}.old-{secrets.token_hex(4)}")
        os.rename(final, aside)
        os.rename(stage, final)
        shutil.rmtree(aside, ignore_errors=True)
    fsync(final.parent)


def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths atomically; False where the system cannot (then nothing changed)."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    if renameat2(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        fsync(b.parent)
        return True
    code = ctypes.get_errno()
    if code in (errno.EINVAL, errno.ENOSYS, errno.ENOTSUP, errno.EOPNOTSUPP):
        return False
    raise OSError(code, os.strerror(code), str(b))


def _recover(final: Path) -> None:
    """Clean up after an interrupted write: put a run moved aside back when the final folder
    is missing, and remove staging folders and runs moved aside."""
    pattern = glob_escape(final.name)
    aside = sorted(final.parent.glob(f".{pattern}.old-*"))
    if aside and not final.exists():
        os.rename(aside.pop(), final)
    for leftover in [*aside, *final.parent.glob(f".{pattern}.staging-*")]:
        shutil.rmtree(leftover, ignore_errors=True)


def _carry_own_files(old: Path, stage: Path) -> None:
    """Hard-link (or copy) the entries of ``old`` that are not run files into ``stage``."""
    for entry in old.iterdir():
        if RUN_ENTRY.fullmatch(entry.name):
            continue
        target = stage / entry.name
        if entry.is_dir() and not entry.is_symlink():
            shutil.copytree(entry, target, symlinks=True, copy_function=_link_or_copy)
        else:
            _link_or_copy(entry, target)


def _link_or_copy(source, target) -> None:
    try:
        os.link(source, target, follow_symlinks=False)
    except OSError:
        shutil.copy2(source, target, follow_symlinks=False)


def _existing_parent(path: Path) -> Path:
    parent = path.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    return parent


def _listing(names: list[str], shown: int = 4) -> str:
    names = sorted(names)
    more = f", ... ({len(names)} in all)" if len(names) > shown else ""
    return ", ".join(names[:shown]) + more


def _digest(path: Path) -> str:
    sha = hashlib.sha256()
    with path.open("rb") as stream:
        while chunk := stream.read(1 << 20):
            sha.update(chunk)
    return sha.hexdigest()
