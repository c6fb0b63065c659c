"""Physics outside the model's range warns in one line (issue 24, items 3, 6 and 9): each check
of :mod:`shellfriction.models.validity` on a case that triggers it and on the paper's case,
which triggers none; the capstan bound without infinities; the time estimate."""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest

from shellfriction import Case, solve
from helpers import run
from shellfriction.contact.capstan import capstan, exceeds_bound
from shellfriction.errors import LongRunWarning, ModelRangeWarning
from shellfriction.models import validity

GRID = dict(N2=21, N3=7, N3_body=3)


def quiet_solve(case, model):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return solve(case, model=model)


# ==================================================================== 3. no false failure
@pytest.mark.parametrize("kw", [dict(nu_F=300.0), dict(tau_0=0.0, tau_max=0.0),
                                dict(tau_0=0.0, tau_max=0.0, f0_3=-1.0)])
def test_model_b_writes_its_files_where_the_capstan_bound_is_infinite(tmp_path, capsys, kw):
    """nu_F above ~226 (exp(nu_F pi) overflows), zero loads or only f0_3 stored an infinite
    capstan bound or ratio in `extra`: --out and compare --out exited 3 ("solver failed")
    after a converged solve."""
    sets = [a for k, v in kw.items() for a in ("--set", f"{k}={v}")]
    grid = [a for k, v in GRID.items() for a in ("--set", f"{k}={v}")]
    rc, out, err = run(capsys, "solve", "--model", "two-body", *grid, *sets, "--out",
                       tmp_path / "b", "-q")
    assert rc == 0, err
    c = json.loads((tmp_path / "b" / "two-body.json").read_text())
    assert c["solver"]["status"] == "converged"
    rc, out, err = run(capsys, "compare", *grid, *sets, "--out", tmp_path / "c", "-q")
    assert rc == 0, err


def test_the_capstan_dict_holds_logarithms_and_no_infinity():
    c = capstan(Case(nu_F=300.0))
    assert c["bound"] is None and c["log_bound"] == pytest.approx(300 * math.pi, rel=1e-6)
    assert c["ratio"] == 1.0 and not c["exceeds"]
    json.dumps(c, allow_nan=False)
    z = capstan(Case(tau_0=0.0, tau_max=2.0))
    assert z["ratio"] is None and z["log_ratio"] is None and not exceeds_bound(z)
    r = capstan(Case(tau_0=30.0, tau_max=1.0))
    assert r["ratio_name"] == "tau_0/tau_max" and r["ratio"] == pytest.approx(30.0)
    assert r["exceeds"] and exceeds_bound(r)


def test_the_capstan_message_names_the_real_ratio():
    """'tau_max/tau_0 = 30' was printed when tau_0 = 30 (the ratio is tau_0/tau_max)."""
    from shellfriction.errors import ConvergenceError

    with pytest.raises(ConvergenceError) as ei:
        quiet_solve(Case(**GRID, tau_0=30.0, tau_max=1.0), "two-body")
    assert "the load ratio tau_0/tau_max = 30 exceeds the capstan bound" in str(ei.value)


def test_a_failure_with_an_undefined_ratio_does_not_say_inf():
    """'ratio = inf is below the bound' for a compressed end."""
    from shellfriction.errors import ConvergenceError

    with pytest.raises(ConvergenceError) as ei:
        quiet_solve(Case(**GRID, tau_0=-1.0), "two-body")
    msg = str(ei.value)
    assert "inf" not in msg.replace("infinite", "")
    assert "is not defined" in msg and "does not apply" in msg


# ============================================================== 6. physics outside the range
def test_the_paper_case_warns_nothing():
    for model in ("shell", "two-body"):
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            r = solve(Case(N2=61, N3=13, N3_body=5), model=model)
        assert r.warnings == []


@pytest.mark.parametrize("model, kw, words", [
    ("shell", dict(tau_0=-1.0), ["compressive end load tau_0 = -1", "pushed into the "
                                 "foundation"]),
    ("two-body", dict(tau_0=-1.0, tau_max=-1.0), ["compressive end load", "tensile contact "
                                                  "pressure"]),
    ("shell", dict(tau_0=1e6, tau_max=1e6), ["strain", "beyond linear elasticity"]),
    ("two-body", dict(tau_0=1e6, tau_max=1e6), ["displacement", "times the depth L"]),
    ("two-body", dict(epsilon=0.1), ["regularisation dominates", "stick"]),
    ("two-body", dict(tau_0=1e-6, tau_max=1e-6), ["regularisation dominates"]),
    ("shell", dict(a=1e9, b=1e9), ["shear-lag length", "not resolved"]),
    ("shell", dict(tau_max=30.0), ["tau_max/tau_0 = 30 exceeds the capstan bound",
                                   "no static equilibrium"]),
    ("two-body", dict(tau_0=-1.0, tau_max=-1.0), ["21 of 21 interface nodes are in tension",
                                                  "nu_F max(-T33, 0)"]),
])
def test_physics_outside_the_model_warns_in_one_line(model, kw, words):
    """Compression, huge loads (tau = 1e6 gave u3 = -168 m on a 1 m foundation, "converged"),
    a dominant epsilon (the frictionless answer reported as "stick everywhere"), a grid far
    coarser than the shear-lag length, Model A above the capstan bound and Model B's nodes in
    tension all passed in silence."""
    with pytest.warns(ModelRangeWarning) as rec:
        r = solve(Case(**GRID, **kw), model=model)
    assert r.solver.status == "converged"
    hits = [w for w in r.warnings if all(x in w for x in words)]
    assert len(hits) == 1, r.warnings
    assert "\n" not in hits[0]
    assert hits[0] in [str(w.message) for w in rec]
    assert r.summary()["warnings"] == r.warnings


def test_a_warning_reaches_the_terminal_and_the_files(tmp_path, capsys):
    pytest.importorskip("xarray")
    from shellfriction.results.files import read_netcdf

    rc, out, err = run(capsys, "solve", "--set", "N2=21", "--set", "N3=7", "--set",
                       "tau_0=-2", "--out", tmp_path)
    assert rc == 0
    lines = [ln for ln in err.splitlines() if ln.startswith("shellfriction: warning: ")]
    assert len(lines) == 1 and "compressive end load tau_0 = -2" in lines[0]
    assert read_netcdf(tmp_path / "shell.nc").warnings == [lines[0][len("shellfriction: "
                                                                        "warning: "):]]
    rc, out, err = run(capsys, "solve", "--set", "N2=21", "--set", "N3=7", "--set",
                       "tau_0=-2", "-q")
    assert rc == 0 and err == ""


def test_the_field_strain_is_the_uniform_strain_it_was_given_at_second_order():
    """The strain check's field strain (fem.strain: covariant derivatives by second-order
    differences, principal values of the mixed tensor) on a uniform Cartesian strain U = E X
    written in the chart's contravariant components, over the paper's curved foundation and a
    3D limb: the largest principal value converges to max |eig(sym E)| at second order (measured:
    2D 1.4e-2, 2.8e-3, 5.9e-4; 3D 0.39, 0.11, 0.030 on 9, 17, 33 nodes across; the 3D error
    sits at the limb's corners, where the differences are one-sided in three directions)."""
    from shellfriction.fem.strain import mixed_strain, principal_max
    from shellfriction.models.model_a import foundation_grid

    rng = np.random.default_rng(3)
    for base, finest in ((Case(), 1e-3),
                         (Case(dim=3, surface="limb", a_end=1.6, b_end=2.0, bulge=0.1, N1=5),
                          0.04)):
        d = base.dim
        E = rng.normal(size=(d, d)) * 1e-2
        exact = np.abs(np.linalg.eigvalsh(0.5 * (E + E.T))).max()
        errs, hs = [], []
        for n in (9, 17, 33):
            case = base.replace(N2=2 * n - 1, N3=n, **({"N1": n} if d == 3 else {}))
            grid, chart = foundation_grid(case), case.chart()
            G = chart.on_tensor_grid(grid.axes)
            X = G.X.reshape(d, -1)
            U = E @ X
            ginv, gb = G.ginv.reshape(d, d, -1), G.base.reshape(d, d, -1)
            u = np.einsum("kln,cln,cn->kn", ginv, gb, U)        # u^k = g^k · U
            eps = principal_max(mixed_strain(grid, chart, u.reshape((d,) + grid.shape)))
            errs.append(abs(float(np.max(eps)) - exact) / exact)
            hs.append(grid.spacing[-1])
        assert errs[-1] < finest
        assert np.log(errs[-2] / errs[-1]) / np.log(hs[-2] / hs[-1]) > 1.8

def test_the_shear_lag_length_of_the_paper_case():
    """ell = sqrt(Lambda h L / mu_bar) with Lambda = E/(1 - nu^2) while L < Lambda h/mu_bar."""
    c = Case()
    lam_h = 8000 / (1 - 0.25 ** 2) * 0.125
    mu_bar = 1000 / 2.5
    assert validity.shear_lag_length(c) == pytest.approx(math.sqrt(lam_h * 1.0 / mu_bar))
    deep = c.replace(L=1.9, a=2.0, b=2.0, E=800.0)            # L beyond Lambda h / mu_bar
    assert validity.shear_lag_length(deep) == pytest.approx(
        (800 / (1 - 0.25 ** 2) * 0.125) / mu_bar)


# ======================================================================== 9. long runs say so
def test_a_long_run_is_estimated_and_warned_before_it_starts(capsys, monkeypatch):
    """A Model B run at N2 = 2501 (minutes) passed the memory check in silence."""
    from shellfriction.models import runtime
    from shellfriction.models.model_b import solver as two_body

    fast = runtime.estimate_time(Case(N2=61, N3=13, N3_body=5), "two-body")
    assert fast.seconds < 5
    slow = runtime.estimate_time(Case(N2=2501), "two-body")
    assert slow.seconds > 60 and slow.largest() == "dense contact work"
    assert runtime.estimate_time(Case(N2=2501), "compare").seconds > slow.seconds

    def stop(*a, **kw):
        raise KeyboardInterrupt                   # the warning is said before the solve
    monkeypatch.setattr(two_body, "solve", stop)
    rc, out, err = run(capsys, "solve", "--model", "two-body", "--set", "N2=2501")
    lines = err.strip().splitlines()
    assert rc == 130 and len(lines) == 2
    assert lines[0].startswith("shellfriction: warning: model 'two-body' on grid N2 x N3 = "
                               "2501 x 41, N3_body = 9 will take about ")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        runtime.warn_if_long(Case(N2=61, N3=13), "shell")
    with pytest.warns(LongRunWarning, match="min"):
        runtime.warn_if_long(Case(N2=2501), "two-body")


def test_a_sweep_warns_about_its_longest_case(tmp_path, monkeypatch):
    from shellfriction import sweep
    from shellfriction.models import runtime

    monkeypatch.setattr(runtime, "LONG_RUN_SECONDS", 1e-6)
    with pytest.warns(LongRunWarning, match="the longest of 2 cases"):
        sweep(Case(N2=21, N3=7), "nu_F", [1.0, 2.0], task="shell", workers=1, progress=False)


def test_a_sweep_prints_each_cases_warning_as_one_line_and_its_workers_none(tmp_path, capsys):
    """Warnings issued in a sweep's worker processes reached the terminal as Python's
    multi-line warnings; now the workers print none and the command line prints each case's
    own warnings as one line after the table."""
    rc, out, err = run(capsys, "sweep", "--param", "tau_max", "--values", "1,30", "--set",
                       "N2=21", "--set", "N3=7", "--task", "shell", "--out", tmp_path / "s",
                       "--workers", "2")
    assert rc == 0, err
    assert "Warning:" not in err and "warnings.warn" not in err
    lines = [ln for ln in err.splitlines() if "warning" in ln]
    assert lines == ["shellfriction: warning: tau_max = 30.0: the load ratio tau_max/tau_0 = 30 "
                     "exceeds the capstan bound exp(nu_F theta) = 23.14 (theta = 3.142 rad): "
                     "Model A's cone holds it, but the two-body Coulomb law (Model B) has no "
                     "static equilibrium there"]
