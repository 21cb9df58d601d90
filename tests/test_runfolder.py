"""Run folders all or nothing: a process killed before any file step of a save leaves the old
run or the new one, complete; load refuses incomplete and mixed folders; the output folder is
checked before a solve.

The kills are injected, not timed: a forked child counts the file steps of a save (every VTK
write, text write, flush, link, rename, exchange and removal) and ends itself with
``os._exit`` just before step k, for every k, so no cleanup code runs, as under SIGKILL.
"""

from __future__ import annotations

import os
import pathlib
import shutil

import numpy as np
import pytest

import solver
from cordisviz.cli import main
from solver import runfolder, vtkfile, vtkio
from solver.runfolder import RunFolderError

KILLED = 77

#: (object, attribute) of every file step of a save.
STEPS = [
    (vtkfile, "write_xml"), (pathlib.Path, "write_text"), (runfolder, "fsync"),
    (runfolder, "_exchange"), (os, "rename"), (os, "link"), (shutil, "rmtree"),
]


def _counting(monkeypatch, kill_at: int | None) -> list:
    """Wrap every step: count its calls and, at call ``kill_at``, end the process."""
    calls = []
    for owner, name in STEPS:
        real = getattr(owner, name)

        def step(*args, _real=real, _name=name, **kwargs):
            calls.append(_name)
            if len(calls) == kill_at:
                os._exit(KILLED)
            return _real(*args, **kwargs)

        monkeypatch.setattr(owner, name, step)
    return calls


def _saved_in_child(result, folder, kill_at: int, exchange: bool) -> int:
    """Save ``result`` to ``folder`` in a forked child killed before step ``kill_at``;
    returns its exit status."""
    pid = os.fork()
    if pid == 0:  # the child: never returns to pytest
        try:
            with pytest.MonkeyPatch.context() as patch:
                if not exchange:
                    patch.setattr(runfolder, "_exchange", lambda a, b: False)
                _counting(patch, kill_at)
                vtkio.save_result(result, folder)
            os._exit(0)
        except BaseException:
            os._exit(1)
    _, status = os.waitpid(pid, 0)
    return os.waitstatus_to_exitcode(status)


def _same(loaded, result) -> bool:
    return (np.array_equal(loaded.absorbed, result.absorbed)
            and np.array_equal(loaded.scalar_irradiance, result.scalar_irradiance)
            and (loaded.radiance is None) == (result.radiance is None)
            and all(np.array_equal(loaded.escaped[f], result.escaped[f])
                    for f in result.escaped))


def _outcome(folder, old, new) -> str:
    """'old' or 'new' when ``folder`` loads as one of the runs, 'refused' when load refuses
    it, 'other' when it loads as neither (a mixed folder: never allowed)."""
    try:
        loaded = solver.load(folder)
    except vtkio.OutputFolderError:
        return "refused"
    return "old" if _same(loaded, old) else "new" if _same(loaded, new) else "other"


@pytest.mark.parametrize("exchange", [True, False], ids=["exchange", "two-renames"])
def test_a_kill_before_any_file_step_leaves_one_complete_run(tmp_path, synthetic_result,
                                                            monkeypatch, exchange):
    old = synthetic_result(seed=1, radiance=True)
    new = synthetic_result(seed=2, radiance=False)
    with pytest.MonkeyPatch.context() as patch:
        if not exchange:
            patch.setattr(runfolder, "_exchange", lambda a, b: False)
        vtkio.save_result(old, tmp_path / "probe")
        steps = _counting(patch, None)
        vtkio.save_result(new, tmp_path / "probe")
    total = len(steps)
    assert total >= 12, steps
    seen = {"old": 0, "new": 0, "refused leftovers": 0, "moved aside": 0}
    for k in range(1, total + 2):
        base = tmp_path / f"kill{k:02d}"
        folder = base / "run"
        vtkio.save_result(old, folder)
        status = _saved_in_child(new, folder, k, exchange)
        assert status == (KILLED if k <= total else 0), (k, steps[k - 1 : k])
        if folder.exists():
            outcome = _outcome(folder, old, new)
            assert outcome in ("old", "new"), (k, steps[k - 1], outcome)
            seen[outcome] += 1
        else:
            # only between the two renames of the fallback: the old run is complete beside it
            assert not exchange
            (aside,) = base.glob(".run.old-*")
            assert _outcome(aside, old, new) == "old"
            with pytest.raises(vtkio.OutputFolderError, match="moved aside"):
                solver.load(folder)
            seen["moved aside"] += 1
        for leftover in base.glob(".run.staging-*"):
            outcome = _outcome(leftover, old, new)
            assert outcome in ("refused", "new", "old"), (k, outcome)
            seen["refused leftovers"] += outcome == "refused"
        # the next save recovers: the new run, and nothing else beside it
        vtkio.save_result(new, folder)
        assert _outcome(folder, old, new) == "new"
        assert [p.name for p in base.iterdir()] == ["run"]
    assert seen["old"] > 0 and seen["new"] > 0 and seen["refused leftovers"] > 0
    assert seen["moved aside"] == (0 if exchange else 1)


@pytest.fixture
def two_runs(tmp_path, synthetic_result):
    a, b = tmp_path / "a", tmp_path / "b"
    vtkio.save_result(synthetic_result(seed=1, radiance=False), a)
    vtkio.save_result(synthetic_result(seed=2, radiance=True), b)
    return a, b


@pytest.mark.parametrize("name", ["fields.vti", "balance.csv"])
def test_load_refuses_a_file_of_another_run(two_runs, name):
    """(The ``.vtm`` files and ``run.json`` of these runs are the same bytes; the pieces are not,
    below.)"""
    a, b = two_runs
    shutil.copy(b / name, a / name)
    with pytest.raises(vtkio.OutputFolderError, match=f"mixed or damaged run folder: {name} "):
        solver.load(a)


def test_load_refuses_pieces_of_another_run(two_runs):
    a, b = two_runs
    shutil.rmtree(a / "boundary")
    shutil.copytree(b / "boundary", a / "boundary")
    with pytest.raises(vtkio.OutputFolderError, match="mixed or damaged run folder: boundary/"):
        solver.load(a)


def test_load_refuses_a_run_file_its_manifest_does_not_list(two_runs):
    a, b = two_runs
    shutil.copy(b / "radiance.vti", a / "radiance.vti")
    with pytest.raises(vtkio.OutputFolderError,
                       match="mixed run folder: radiance.vti not listed in its manifest"):
        solver.load(a)


@pytest.mark.parametrize("name", ["fields.vti", "boundary.vtm", "run.json", "manifest.json"])
def test_load_refuses_a_folder_with_a_file_missing(two_runs, name):
    a, _ = two_runs
    (a / name).unlink()
    message = "no manifest.json" if name == "manifest.json" else f"{name} is missing"
    with pytest.raises(vtkio.OutputFolderError, match=f"incomplete run folder: {message}"):
        solver.load(a)


def test_a_truncated_file_is_refused(two_runs):
    a, _ = two_runs
    data = (a / "fields.vti").read_bytes()
    (a / "fields.vti").write_bytes(data[: len(data) // 2])
    with pytest.raises(vtkio.OutputFolderError, match="fields.vti is not the file"):
        solver.load(a)


def test_figures_in_a_run_folder_do_not_make_it_mixed(two_runs):
    a, _ = two_runs
    (a / "spectrum.png").write_bytes(b"png")
    assert solver.load(a).nbands == 3


@pytest.mark.parametrize("make, message", [
    (lambda p: p.write_text("x"), "exists and is not a folder"),
    (lambda p: (p.mkdir(), (p / "notes.txt").write_text("x")),
     r"the folder holds files but no CORDIS run \(notes.txt\)"),
    (lambda p: (p.parent / "file").write_text("x"), "is not a folder, cannot create"),
])
def test_output_folder_refused_before_writing(tmp_path, make, message):
    target = tmp_path / "out"
    make(target)
    folder = tmp_path / "file" / "out" if "cannot create" in message else target
    with pytest.raises(RunFolderError, match=message):
        runfolder.check_output_folder(folder)


def test_an_empty_name_and_the_current_folder_are_refused(tmp_path, monkeypatch):
    with pytest.raises(RunFolderError, match="the name is empty"):
        runfolder.check_output_folder("")
    monkeypatch.chdir(tmp_path)
    for name in (".", str(tmp_path.parent)):
        with pytest.raises(RunFolderError, match="the current folder or one above it"):
            runfolder.check_output_folder(name)
    assert runfolder.check_output_folder("new") == tmp_path / "new"


@pytest.mark.parametrize("output, message", [
    ("file", "exists and is not a folder"),
    ("", "argument -o/--output: the output folder name is empty"),
    ("notes", "the folder holds files but no CORDIS run (a.txt)"),
])
def test_cordis_run_refuses_an_output_folder_before_solving(tmp_path, capsys, monkeypatch,
                                                            output, message):
    (tmp_path / "file").write_text("x")
    (tmp_path / "notes").mkdir()
    (tmp_path / "notes" / "a.txt").write_text("x")
    scene = solver.data_path("scenes", "slab.toml")

    def no_solve(*args, **kwargs):
        raise AssertionError("the solve started")

    monkeypatch.setattr(solver, "solve", no_solve)
    monkeypatch.chdir(tmp_path)
    try:
        status = main(["run", str(scene), "-o", output, "-q"])
    except SystemExit as exit_:  # argparse refuses the empty name
        status = exit_.code
    assert status == 2
    assert message in capsys.readouterr().err
