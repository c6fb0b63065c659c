"""Sizes are checked before anything is allocated (:mod:`shellfriction.models.memory`)."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

from shellfriction import Case
from shellfriction import api
from shellfriction.models import memory as resources
from shellfriction.errors import ParameterError, ResourceError, ShellFrictionError

from helpers import load_script

HUGE = [dict(N2=20001, N3=20001), dict(N2=20001, N3=3)]
ENV = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1",
           MPLBACKEND="Agg")


@pytest.fixture
def no_allocation(monkeypatch):
    """Fail if a model is assembled (the check must come first)."""
    from shellfriction.models import model_a as shell_model
    from shellfriction.models.model_b import solver as two_body

    def boom(*a, **k):
        raise AssertionError("a model was assembled")

    monkeypatch.setattr(shell_model, "assemble", boom)
    monkeypatch.setattr(two_body, "assemble", boom)


@pytest.fixture
def tiny_machine(monkeypatch):
    """A machine with 64 KiB available."""
    monkeypatch.setattr(resources, "available_memory", lambda: (2**16, "a fake 64 KiB machine"))


def _check_message(msg, grid_text, model):
    assert "\n" not in msg                                   # one line
    assert grid_text in msg and f"model {model!r}" in msg
    assert "--no-memory-check" in msg and "check_memory=False" in msg
    assert re.search(r"needs an estimated [\d,.]+ GiB", msg)
    assert re.search(r"largest item: [a-zA-Z/ ]+ [\d,.]+ GiB", msg)
    assert re.search(r"but [\d,.]+ GiB is available \(.+\)", msg)


# ------------------------------------------------------------------ the two refusals
@pytest.mark.parametrize("grid", HUGE)
@pytest.mark.parametrize("model", ["shell", "two-body"])
def test_huge_grids_are_refused_fast_before_any_allocation(grid, model, no_allocation):
    t0 = time.perf_counter()
    case = Case(**grid)
    est = resources.estimate_memory(case, model)
    avail, source = resources.available_memory()
    # beyond most workstations (Model B at 20001 x 3 needs 37 GiB since its glued
    # factorisation holds one interface Schur complement; Model A and the other grid > 64 GiB)
    assert est.bytes > 32 * 2**30
    if avail >= est.additional:                             # pragma: no cover - a huge machine
        pytest.skip(f"this machine has {avail / 2**30:.0f} GiB")
    with pytest.raises(ResourceError) as ei:
        api.solve(case, model=model)
    elapsed = time.perf_counter() - t0
    assert elapsed < 0.5, elapsed
    exc = ei.value
    assert isinstance(exc, ShellFrictionError)
    assert exc.estimate.bytes == est.bytes and exc.available <= avail * 1.01 + 2**26
    grid_text = ("N2 x N3 = {N2} x {N3}" if model == "shell"
                 else "N2 x N3 x N3_body = {N2} x {N3} x 9").format(**grid)
    _check_message(str(exc), grid_text, model)
    assert source in str(exc) or exc.source in str(exc)
    with pytest.raises(ResourceError):
        api.compare(case)


def test_the_dense_contact_block_dominates_a_long_thin_grid():
    """N2 = 20001, N3 = 3: the 40002 x 40002 dense matrices (11.9 GiB each) dominate."""
    est = resources.estimate_memory(Case(N2=20001, N3=3), "shell")
    name, b = est.largest()
    assert name == "dense Schur/condensed matrices"
    assert b >= 8 * 40002**2                                # at least one dense copy
    est_b = resources.estimate_memory(Case(N2=20001, N3=3), "two-body")
    name, b = est_b.largest()
    assert name == "dense Schur/condensed matrices"
    assert b >= 8 * 40002**2                                # the interface jump's P
    assert est_b.items["dense Newton Jacobian"] >= 8 * 20001**2   # one step of the slips


def test_refused_under_an_address_space_limit_in_a_fresh_process():
    """Under RLIMIT_AS = 3 GiB (a memory cap) the oversized grids give ResourceError naming
    the limit, not MemoryError, and a normal case still solves."""
    code = """if 1:
        import json, resource
        resource.setrlimit(resource.RLIMIT_AS, (3 * 2**30, resource.RLIM_INFINITY))
        from shellfriction import Case, api
        out = []
        for grid in ({"N2": 20001, "N3": 20001}, {"N2": 20001, "N3": 3}):
            try:
                api.solve(Case(**grid), model="shell")
                out.append("solved")
            except Exception as exc:
                out.append([type(exc).__name__, str(exc)])
        out.append(api.solve(Case(N2=41, N3=11), model="two-body").solver.status)
        print(json.dumps(out))
    """
    p = subprocess.run([sys.executable, "-c", code], env=ENV, capture_output=True, text=True,
                       timeout=300)
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    for kind, msg in out[:2]:
        assert kind == "ResourceError"
        assert "RLIMIT_AS" in msg and "GiB is available" in msg
    assert out[2] == "converged"


# ------------------------------------------------------------------ allowed, and the override
@pytest.mark.parametrize("model", ["shell", "two-body", "compare"])
def test_a_normal_case_is_allowed(model):
    est = resources.check_memory(Case(), model)             # the paper's default grid
    assert 0.05 * 2**30 < est.bytes < 2 * 2**30
    assert set(resources.ITEMS) <= set(est.items)
    assert est.bytes == est.baseline + sum(est.items.values()) - est.shared


def test_solve_compare_and_sweep_check_first_and_can_be_overridden(tiny_machine):
    small = Case(N2=21, N3=7, N3_body=5)
    for call in (lambda **k: api.solve(small, model="shell", **k),
                 lambda **k: api.solve(small, model="two-body", **k),
                 lambda **k: api.compare(small, **k),
                 lambda **k: api.sweep(small, "nu_F", [1.0, 2.0], task="shell",
                                       executor="serial", progress=False, **k)):
        with pytest.raises(ResourceError) as ei:
            call()
        assert "a fake 64 KiB machine" in str(ei.value)
        call(check_memory=False)                           # goes ahead anyway


def test_sweep_checks_every_case_before_launching(monkeypatch):
    """The largest distinct case of a sweep, times the workers that run at once, before the
    sweep starts; values given as a generator still reach the sweep."""
    import importlib

    sweep_mod = importlib.import_module("shellfriction.studies.sweep")   # the package's name is the API's

    base = Case(N2=101, N3=21)
    one = resources.estimate_memory(base.with_param("N2", 201), "shell")
    monkeypatch.setattr(resources, "available_memory",
                        lambda: (int(1.5 * one.additional), "1.5 cases"))
    seen = {}

    def fake_run(plans, spec, guard, **kw):              # what would be launched
        seen.update(values=[v for plan in plans for v in plan.values])

    monkeypatch.setattr(sweep_mod, "_run_plans", fake_run)
    values = (n for n in (101, 201, 51))
    api.sweep(base, "N2", values, task="shell", workers=1, progress=False)
    assert seen["values"] == [101, 201, 51]
    with pytest.raises(ResourceError) as ei:                 # 2 workers: 2 cases at once
        api.sweep(base, "N2", [101, 201], task="shell", workers=2, progress=False)
    assert "x 2 cases at once" in str(ei.value) and "201 x 21" in str(ei.value)
    seen.clear()
    with pytest.raises(ResourceError):                       # the largest case decides
        api.sweep(base, "N2", [51, 401], task="shell", workers=1, progress=False)
    assert not seen                                          # nothing was launched


def test_a_3d_sweep_over_N1_checks_its_largest_case_in_either_order(monkeypatch):
    """Regression: the sweep check kept one case per (N2, N3, N3_body), so a 3D sweep over
    N1 = [5, 2001] was checked on N1 = 5 only and passed (hundreds of GiB at N1 = 2001), while
    [2001, 5] was refused. Every distinct case is estimated now."""
    import importlib

    sweep_mod = importlib.import_module("shellfriction.studies.sweep")
    base = Case(dim=3, N1=5, N2=21, N3=7)
    small = resources.estimate_memory(base, "shell")
    big = resources.estimate_memory(base.with_param("N1", 2001), "shell")
    assert big.additional > 1000 * small.additional
    monkeypatch.setattr(resources, "available_memory",
                        lambda: (10 * small.additional, "ten small cases"))
    launched = []
    monkeypatch.setattr(sweep_mod, "_run_plans", lambda *a, **k: launched.append(a))
    for values in ([5, 2001], [2001, 5]):
        with pytest.raises(ResourceError) as ei:
            api.sweep(base, "N1", values, task="shell", executor="serial", progress=False)
        assert "N1 x N2 x N3 = 2001 x 21 x 7" in str(ei.value)
    assert not launched
    api.sweep(base, "N1", [5, 9], task="shell", executor="serial", progress=False)  # both fit
    assert len(launched) == 1


def test_the_sweep_check_counts_a_futures_pool_without_its_private_size(monkeypatch):
    """A ``concurrent.futures`` executor of the caller's runs as many cases at once as the
    machine has CPUs (its size is not public); another object with ``submit`` (a Dask client)
    is not this machine's memory and is not checked here."""
    import concurrent.futures
    import importlib

    sweep_mod = importlib.import_module("shellfriction.studies.sweep")
    ran = []
    monkeypatch.setattr(sweep_mod, "_run_plans", lambda *a, **k: ran.append(a))
    monkeypatch.setattr(os, "cpu_count", lambda: 3)
    base = Case(N2=101, N3=21)
    one = resources.estimate_memory(base, "shell")
    monkeypatch.setattr(resources, "available_memory", lambda: (int(2.5 * one.additional), "x"))

    class Pool(concurrent.futures.Executor):             # no _max_workers attribute
        def submit(self, fn, *args, **kwargs):
            raise AssertionError("nothing is submitted by the check")

    class Remote:
        def submit(self, fn, *args):
            raise AssertionError("nothing is submitted by the check")

    with pytest.raises(ResourceError, match="x 3 cases at once"):
        api.sweep(base, "nu_F", [1.0, 2.0, 3.0, 4.0], task="shell", executor=Pool(),
                  progress=False)
    assert not ran
    api.sweep(base, "nu_F", [1.0, 2.0], task="shell", executor=Pool(), progress=False)
    api.sweep(base, "nu_F", [1.0, 2.0, 3.0], task="shell", executor=Remote(), progress=False)
    assert len(ran) == 2


# ------------------------------------------------------------------ the message
def test_fake_small_limit_gives_one_line_naming_everything():
    case = Case()
    est = resources.estimate_memory(case, "two-body")
    with pytest.raises(ResourceError) as ei:
        resources.check_memory(case, "two-body", limit=10 * 2**20)
    msg = str(ei.value)
    _check_message(msg, "N2 x N3 x N3_body = 201 x 41 x 9", "two-body")
    name, b = est.largest()
    assert f"largest item: {name} {b / 2**30:.2f} GiB" in msg
    assert f"needs an estimated {est.bytes / 2**30:.2f} GiB" in msg
    assert "0.01 GiB is available (the limit given)" in msg
    assert ei.value.available == 10 * 2**20 and ei.value.estimate == est
    # exactly at the estimate it passes, one byte less it does not
    resources.check_memory(case, "two-body", limit=est.additional)
    with pytest.raises(ResourceError):
        resources.check_memory(case, "two-body", limit=est.additional - 1)


# ------------------------------------------------------------------ available memory
def test_available_memory_is_sane():
    avail, source = resources.available_memory()
    assert isinstance(avail, int) and avail > 0 and source
    if os.path.exists("/proc/meminfo"):
        with open("/proc/meminfo") as f:
            total = next(int(line.split()[1]) * 1024 for line in f if line.startswith("MemTotal"))
        assert avail <= total


def _fake_cgroup(tmp_path, version, limit, usage, inactive):
    root = tmp_path / "sys"
    if version == "v2":
        d = root / "user.slice" / "job"
        d.mkdir(parents=True)
        (d / "memory.max").write_text(f"{limit}\n")
        (d / "memory.current").write_text(f"{usage}\n")
        (d / "memory.stat").write_text(f"anon 1\ninactive_file {inactive}\n")
        (root / "memory.max").write_text("max\n")             # the parent: no limit
        cg = "0::/user.slice/job\n"
    else:
        d = root / "memory" / "docker" / "abc"
        d.mkdir(parents=True)
        (d / "memory.limit_in_bytes").write_text(f"{limit}\n")
        (d / "memory.usage_in_bytes").write_text(f"{usage}\n")
        (d / "memory.stat").write_text(f"cache 5\ntotal_inactive_file {inactive}\n")
        (root / "memory" / "memory.limit_in_bytes").write_text("9223372036854771712\n")
        cg = "12:pids:/docker/abc\n4:memory:/docker/abc\n1:name=systemd:/docker/abc\n"
    selfcg = tmp_path / "cgroup"
    selfcg.write_text(cg)
    return root, selfcg


@pytest.mark.parametrize("version", ["v1", "v2"])
def test_cgroup_limit_minus_usage(tmp_path, version):
    root, selfcg = _fake_cgroup(tmp_path, version, 2**30, 300 * 2**20, 100 * 2**20)
    avail, source = resources._cgroup(root, selfcg)
    assert avail == 2**30 - 200 * 2**20                     # inactive file cache is reclaimable
    assert f"cgroup {version}" in source


def test_cgroup_namespace_falls_back_to_the_mount_root(tmp_path):
    """Inside a container the own group's path may not exist under the mount: the root's
    files are the group's."""
    root = tmp_path / "sys"
    (root / "memory").mkdir(parents=True)
    (root / "memory" / "memory.limit_in_bytes").write_text(f"{3 * 2**30}\n")
    (root / "memory" / "memory.usage_in_bytes").write_text(f"{2**30}\n")
    selfcg = tmp_path / "cgroup"
    selfcg.write_text("4:memory:/outside/name\n")
    assert resources._cgroup(root, selfcg)[0] == 2 * 2**30
    (root / "memory" / "memory.limit_in_bytes").write_text("9223372036854771712\n")
    assert resources._cgroup(root, selfcg) is None          # no limit
    assert resources._cgroup(tmp_path / "missing", selfcg) is None


def test_meminfo_parsing(tmp_path):
    p = tmp_path / "meminfo"
    p.write_text("MemTotal:  1000 kB\nMemFree:  100 kB\nMemAvailable:  400 kB\n")
    assert resources._meminfo(p) == (400 * 1024, f"MemAvailable in {p}")
    p.write_text("MemTotal:  1000 kB\nMemFree:  100 kB\nBuffers: 10 kB\nCached: 20 kB\n")
    assert resources._meminfo(p)[0] == 130 * 1024
    assert resources._meminfo(tmp_path / "none") is None


def test_rlimit_is_seen_in_a_fresh_process():
    code = ("import resource; resource.setrlimit(resource.RLIMIT_DATA, (2**31, "
            "resource.RLIM_INFINITY)); from shellfriction.models.memory import available_memory; "
            "print(*available_memory(), sep='|')")
    p = subprocess.run([sys.executable, "-c", code], env=ENV, capture_output=True, text=True,
                       timeout=120)
    assert p.returncode == 0, p.stderr
    avail, source = p.stdout.strip().split("|")
    assert "RLIMIT_DATA" in source and 0 < int(avail) < 2**31


# ------------------------------------------------------------------ the model registry
def test_3d_model_a_has_its_own_terms():
    """3D grids N1 x N2 x N3: fill ~ n^(4/3) and the dense (3 N1 N2)² contact block."""
    small = Case(dim=3, N1=9, N2=21, N3=7)
    est = resources.check_memory(small, "shell")
    assert est.dim == 3 and est.grid_text() == "N1 x N2 x N3 = 9 x 21 x 7"
    big = Case(dim=3, N1=201, N2=201, N3=41)
    e = resources.estimate_memory(big, "shell")
    assert e.largest()[0] == "dense Schur/condensed matrices"
    assert e.items["dense Schur/condensed matrices"] >= 8 * (3 * 201 * 201) ** 2
    with pytest.raises(ResourceError, match="N1 x N2 x N3 = 201 x 201 x 41"):
        resources.check_memory(big, "shell", limit=2**34)


def test_a_model_without_an_estimator_is_named(monkeypatch):
    """A (model, dimension) without an estimator is refused with a message that says how to
    add one; a registered estimator is dispatched on ``case.dim``."""
    case3 = Case(dim=3, N1=11, N2=21, N3=7, N3_body=5)
    monkeypatch.setattr(resources, "_ESTIMATORS", {k: v for k, v in resources._ESTIMATORS.items()
                                                   if k != ("two-body", 3)})
    with pytest.raises(ParameterError) as ei:
        resources.estimate_memory(case3, "two-body")
    assert "register_estimator" in str(ei.value) and "two-body in 3D" in str(ei.value)

    @resources.register_estimator("two-body", dim=3)
    def _fake(case):
        return resources.MemoryEstimate(model="two-body", grid=(case.N1, case.N2, case.N3),
                                        grid_names=("N1", "N2", "N3"),
                                        items={"assembly": 123.0}, dim=3)

    est = resources.estimate_memory(case3, "two-body")
    assert est.dim == 3 and est.additional == 123
    with pytest.raises(ResourceError, match="N1 x N2 x N3 = 11 x 21 x 7"):
        resources.check_memory(case3, "two-body", limit=100)
    with pytest.raises(ParameterError):
        resources.estimate_memory(case3, "nope")


def test_unknown_model_is_refused():
    with pytest.raises(ParameterError) as ei:
        resources.estimate_memory(Case(N2=21, N3=7), "Shell")
    assert ei.value.name == "model"


# ------------------------------------------------------------------ calibration
def measured_peak(model, grid: dict) -> int:
    """Peak RSS (bytes) of a fresh process solving one case with the default options, measured
    as benchmarks/memory_calibration.py measures the calibration grids."""
    bench = load_script(Path(__file__).resolve().parents[1] / "benchmarks"
                        / "memory_calibration.py")
    return bench.measured_peak(model, grid, timeout=300)


@pytest.mark.parametrize("model, grid", [
    ("shell", dict(N2=101, N3=21)), ("shell", dict(N2=201, N3=41)),
    ("shell", dict(N2=41, N3=201)), ("shell", dict(N2=401, N3=5)),
    ("shell", dict(dim=3, N1=9, N2=21, N3=7)),
    ("two-body", dict(N2=101, N3=21)), ("two-body", dict(N2=201, N3=41)),
    ("two-body", dict(N2=101, N3=21, N3_body=17)),
    ("two-body", dict(dim=3, N1=9, N2=33, N3=9, N3_body=5))])
def test_estimate_within_a_factor_two_of_the_measured_peak(model, grid):
    """Peak RSS of a fresh process that solves the case (RUSAGE_CHILDREN of a subprocess)
    against the estimate: within a factor 2 either way (the cheap ones of the calibration grids,
    benchmarks/memory_calibration.txt)."""
    peak = measured_peak(model, grid)
    est = resources.estimate_memory(Case(**grid), model)
    assert 0.5 <= est.bytes / peak <= 2.0, (est.bytes / 2**20, peak / 2**20)
