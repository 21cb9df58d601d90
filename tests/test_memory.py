"""The memory estimate of a solve, the limits it is checked against, and the refusal."""

from __future__ import annotations

import shutil
import subprocess
import sys
import textwrap
import time

import pytest

import solver
import solver.march
from solver.memory import (
    GIB,
    MemoryLimit,
    cgroup_headroom,
    check_memory,
    estimate_memory,
    memory_limit,
)


def _cube(shape=16, directions=74, bands=4, method="krylov"):
    base = solver.Scene.from_toml(solver.data_path("scenes", "turbid_cube.toml"))
    return base.with_values({
        "grid.shape": [shape, shape, shape], "quadrature.directions": directions,
        "solver.method": method, "spectrum.start": 400.0,
        "spectrum.stop": 400.0 + 20.0 * (bands - 1), "spectrum.step": 20.0,
    })


def test_transport_memory_scales_with_voxels_and_directions():
    small = estimate_memory(_cube(20)).parts["transport"]
    # voxels grow 8 times, the outflows through the box faces 4 times
    assert 7.0 < estimate_memory(_cube(40)).parts["transport"] / small < 8.0
    wide = estimate_memory(_cube(20, directions=146)).parts["transport"]
    # theta grows with the distinct direction cosines, not with N: a little below 146 / 74
    assert 1.8 < wide / small < 146 / 74


def test_band_fields_scale_with_bands_and_radiance_adds_two_fields_per_direction():
    four, eight = estimate_memory(_cube(bands=4)), estimate_memory(_cube(bands=8))
    assert eight.parts["fields"] / four.parts["fields"] == pytest.approx(2.0, rel=0.02)
    # bands that fit are solved side by side: the transport holds every band of the batch
    assert eight.parts["transport"] == 2 * four.parts["transport"]
    saved = estimate_memory(_cube(bands=4), radiance=True)
    assert saved.parts["radiance"] == 2 * 4 * 74 * 16**3 * 8
    assert saved.total - four.total == saved.parts["radiance"]


def test_orders_of_scattering_need_less_than_gmres():
    krylov = estimate_memory(_cube(24)).parts["transport"]
    orders = estimate_memory(_cube(24, method="orders")).parts["transport"]
    assert orders < krylov / 2


def test_refusal_names_the_keys_and_changes_that_fit():
    scene = _cube(64, directions=302, bands=16)
    limit = MemoryLimit(7 * GIB, "available RAM")
    with pytest.raises(solver.SceneError) as err:
        check_memory(scene, limit=limit)
    message = str(err.value)
    assert message.startswith("grid.shape [64, 64, 64] with quadrature.directions = 302")
    assert "7.0 GiB are available (available RAM)" in message
    assert "quadrature.directions = " in message and 'solver.method = "orders"' in message
    # every change offered fits, by the estimator itself
    offered = message.split(": use ", 1)[1]
    shape = [int(n) for n in offered.split("grid.shape [", 1)[1].split("]")[0].split(",")]
    coarser = scene.with_values({"grid.shape": shape})
    assert estimate_memory(coarser, limit=limit).total <= limit.bytes
    finer = scene.with_values({"grid.shape": [n + 1 for n in shape]})
    assert estimate_memory(finer, limit=limit).total > limit.bytes
    directions = int(offered.split("quadrature.directions = ", 1)[1].split()[0])
    fewer = scene.with_values({"quadrature.directions": directions})
    assert estimate_memory(fewer, limit=limit).total <= limit.bytes


def test_a_scene_that_fits_passes_and_returns_its_estimate():
    estimate = check_memory(_cube(8), limit=MemoryLimit(64 * GIB, "available RAM"))
    assert estimate.total == estimate_memory(_cube(8)).total
    assert estimate.describe().startswith("about ")


@pytest.mark.skipif(shutil.which("prlimit") is None, reason="needs util-linux prlimit")
def test_solve_refuses_before_allocating(monkeypatch):
    """``solve`` itself checks first: a scene over the limit is refused within seconds with
    the keys to change, never by NumPy running out of memory mid-solve."""
    small = MemoryLimit(GIB, "RLIMIT_AS")
    monkeypatch.setattr(solver.memory, "memory_limit", lambda **_: small)
    monkeypatch.setattr(solver.march, "memory_limit", lambda **_: small)
    start = time.perf_counter()
    with pytest.raises(solver.SceneError, match=r"grid\.shape \[64, 64, 64\].*quadrature\."
                                                r"directions = 302"):
        solver.solve(_cube(64, directions=302))
    assert time.perf_counter() - start < 10.0


def test_refused_under_an_address_space_limit_within_seconds():
    code = textwrap.dedent("""
        import solver
        from solver.memory import check_memory
        base = solver.Scene.from_toml(solver.data_path("scenes", "turbid_cube.toml"))
        scene = base.with_values({"grid.shape": [100, 100, 100],
                                  "quadrature.directions": 302})
        try:
            check_memory(scene)
        except solver.SceneError as err:
            print("refused:", err)
    """)
    start = time.perf_counter()
    done = subprocess.run(["prlimit", "--as=2000000000", sys.executable, "-c", code],
                          capture_output=True, text=True, timeout=60)
    elapsed = time.perf_counter() - start
    assert done.returncode == 0, done.stderr[-2000:]
    assert "Unable to allocate" not in done.stdout + done.stderr
    assert done.stdout.startswith(
        "refused: grid.shape [100, 100, 100] with quadrature.directions = 302")
    assert "(RLIMIT_AS)" in done.stdout
    assert ": use grid.shape [" in done.stdout
    assert elapsed < 10.0


def test_cgroup_v2_takes_the_tightest_level(tmp_path):
    (tmp_path / "proc").mkdir()
    cgroup = tmp_path / "proc" / "cgroup"
    cgroup.write_text("0::/jobs/run\n")
    root = tmp_path / "fs"
    leaf = root / "jobs" / "run"
    leaf.mkdir(parents=True)
    (root / "jobs" / "memory.max").write_text(f"{4 * GIB}\n")
    (root / "jobs" / "memory.current").write_text(f"{3 * GIB}\n")
    (leaf / "memory.max").write_text("max\n")
    (leaf / "memory.current").write_text(f"{GIB}\n")
    assert cgroup_headroom(cgroup, root) == GIB
    (leaf / "memory.max").write_text(f"{GIB + 2**20}\n")
    assert cgroup_headroom(cgroup, root) == 2**20


def test_cgroup_v1_limit_and_no_limit(tmp_path):
    cgroup = tmp_path / "cgroup"
    cgroup.write_text("5:cpu,cpuacct:/\n4:memory:/box\n0::/\n")
    folder = tmp_path / "fs" / "memory" / "box"
    folder.mkdir(parents=True)
    (folder / "memory.limit_in_bytes").write_text(f"{2 * GIB}\n")
    (folder / "memory.usage_in_bytes").write_text(f"{GIB // 2}\n")
    assert cgroup_headroom(cgroup, tmp_path / "fs") == 3 * GIB // 2
    (folder / "memory.limit_in_bytes").write_text("9223372036854771712\n")
    assert cgroup_headroom(cgroup, tmp_path / "fs") is None
    assert cgroup_headroom(tmp_path / "missing", tmp_path / "fs") is None


def test_limit_is_the_smallest_of_ram_address_space_and_cgroup(tmp_path):
    meminfo = tmp_path / "meminfo"
    meminfo.write_text("MemTotal:  16000000 kB\nMemAvailable:  8000000 kB\n")
    status = tmp_path / "status"
    status.write_text("Name:\tpython\nVmSize:\t 1000000 kB\n")
    none = tmp_path / "none"

    def limit(rlimit):
        return memory_limit(meminfo=meminfo, status=status, cgroup=none, cgroup_root=none,
                            rlimit_as=rlimit)

    assert limit(-1) == MemoryLimit(8000000 * 1024, "available RAM")
    assert limit(3 * 10**9) == MemoryLimit(3 * 10**9 - 1024 * 10**6, "RLIMIT_AS")
    cgroup = tmp_path / "cgroup"
    cgroup.write_text("0::/\n")
    (tmp_path / "memory.max").write_text("1000\n")
    (tmp_path / "memory.current").write_text("10\n")
    assert memory_limit(meminfo=meminfo, status=status, cgroup=cgroup, cgroup_root=tmp_path,
                        rlimit_as=-1) == MemoryLimit(990, "cgroup memory.max")


def test_cordis_run_refuses_a_scene_that_does_not_fit(tmp_path, monkeypatch, capsys):
    from cordisviz import cli, solving

    scene = tmp_path / "big.toml"
    scene.write_text(_cube(64, directions=302).to_toml())
    monkeypatch.setattr(solving, "memory_limit", lambda: MemoryLimit(GIB, "cgroup memory.max"))
    assert cli.main(["run", str(scene), "-o", str(tmp_path / "out"), "-q"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("cordis: error: grid.shape [64, 64, 64] with quadrature.directions = 302")
    assert "1.0 GiB are available (cgroup memory.max)" in err
    assert not (tmp_path / "out").exists()


def test_a_short_memory_shrinks_the_gmres_basis_and_the_solve_still_converges(monkeypatch):
    """Between the full basis and a refusal the solve keeps fewer GMRES vectors: the estimate
    says how many, the solve uses that many, and the answer is the full-basis answer."""
    scene = _cube(12, bands=1)  # one band: the batch cannot shrink instead
    full = estimate_memory(scene, limit=MemoryLimit(64 * GIB, "available RAM"))
    assert full.restart == solver.transport.iterate.MAX_RESTART
    basis_vector = full.parts["transport"] / (full.restart + 3 + 6)  # a rough upper bound
    tight = MemoryLimit(int(full.total - 8 * basis_vector), "RLIMIT_AS")
    short = estimate_memory(scene, limit=tight)
    assert solver.transport.iterate.MIN_RESTART <= short.restart < full.restart
    assert short.total <= tight.bytes
    monkeypatch.setattr(solver.march, "memory_limit", lambda **_: tight)
    small_basis = solver.solve(scene)
    assert small_basis.info["memory"]["gmres_restart"] == short.restart
    monkeypatch.setattr(solver.march, "memory_limit",
                        lambda **_: MemoryLimit(64 * GIB, "available RAM"))
    reference = solver.solve(scene)
    assert reference.info["memory"]["gmres_restart"] == full.restart
    for name in ("absorbed", "scalar_irradiance"):
        a, b = getattr(small_basis, name), getattr(reference, name)
        assert abs(a - b).max() <= 1e-6 * abs(b).max()
    assert small_basis.closure() < 1e-6
