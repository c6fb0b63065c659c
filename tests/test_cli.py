"""The command line, run in-process through :func:`shellfriction.cli.commands` (one test runs the
installed ``shellfriction`` entry point in a subprocess).

The contract (see ``shellfriction.cli.commands``): a user error exits with status 2 and exactly one line
``shellfriction: error: parameter 'KEY' = ...`` on stderr, nothing on stdout, no traceback;
``solve --json`` prints exactly one JSON object, the summary of ``results.Result.summary``.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import shellfriction
from shellfriction.cli import commands as cli
from shellfriction.config import case as config
from shellfriction.cli.commands import main
from helpers import run
from shellfriction.errors import SolverError

TINY = ("--set", "N2=21", "--set", "N3=7")          # ~10 ms per Model A solve
SUMMARY_KEYS = {"model", "units", "state_meanings", "parameters", "grid", "max_abs_u2",
                "min_u3", "limiting_equilibrium", "limiting_fraction", "loads", "contact",
                "warnings", "solver"}
STATES = {"shell": ({"bonded", "limiting", "apex"}, "bonded"),      # (names, the at-rest one)
          "two-body": ({"stick", "slip"}, "stick")}
HALF_PI = math.pi / 2
PNG, PDF = b"\x89PNG\r\n\x1a\n", b"%PDF"
HYPO = settings(max_examples=40, deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture])


def strict_json(text: str):
    """Parse exactly one JSON object; refuse NaN / Infinity and any trailing text."""
    def no_constant(c):
        raise AssertionError(f"non-finite number {c} in the JSON output")
    dec = json.JSONDecoder(parse_constant=no_constant)
    obj, end = dec.raw_decode(text)
    assert text[end:].strip() == "", "more than one JSON document on stdout"
    assert isinstance(obj, dict)
    return obj


def assert_one_error_line(rc, out, err, key=None, prefix="shellfriction: error:"):
    assert rc != 0
    assert out == "", f"stdout not empty: {out!r}"
    assert "Traceback" not in err
    lines = err.splitlines()
    assert len(lines) == 1 and err.endswith("\n"), f"expected one line on stderr, got {err!r}"
    assert lines[0].startswith(prefix), lines[0]
    if key is not None:
        assert lines[0].startswith(f"shellfriction: error: parameter {key!r} = "), lines[0]
    return lines[0]


def check_summary(s: dict, model="shell", N2=31, N3=9):
    assert set(s) == SUMMARY_KEYS
    assert s["model"] == model
    assert s["grid"] == {"N2": N2, "N3": N3}
    p = s["parameters"]
    assert set(p) == set(config.KEYS) and p["N2"] == N2 and p["N3"] == N3
    config.Case.from_dict(p)                          # the parameters form a valid case again
    for k in ("max_abs_u2", "min_u3"):
        assert set(s[k]) == {"value", "x2"}
        assert all(isinstance(v, float) and math.isfinite(v) for v in s[k].values())
    c = s["contact"]
    loads = {"pressure", "shear"}                     # the interface loads of both models
    body = {"v2", "v3", "slip"} if model == "two-body" else set()   # Model B's body trace
    assert {"x2", "u2", "u3", "state", "area"} | loads | body <= set(c) <= {
        "x2", "u2", "u3", "state", "area", "tension", "laplace"} | loads | body
    # units for every number, and the state codes of the netCDF's contact_state
    assert s["units"]["max_abs_u2"] == "rad" and s["units"]["contact.pressure"] == "Pa"
    assert s["units"]["contact.area"] == "m" and s["units"]["parameters"]["E"] == "Pa"
    assert s["state_meanings"] == {str(i): n for i, n in
                                   enumerate(("bonded", "limiting", "apex") if model == "shell"
                                             else ("stick", "slip"))}
    assert all(len(c[k]) == N2 for k in c)
    for k in set(c) - {"state"}:
        assert all(isinstance(v, float) and math.isfinite(v) for v in c[k])
    assert c["x2"] == sorted(c["x2"]) and abs(c["x2"][0] + HALF_PI) < 1e-12 \
        and abs(c["x2"][-1] - HALF_PI) < 1e-12
    names, at_rest = STATES[model]
    assert set(c["state"]) <= names
    assert s["max_abs_u2"]["value"] == max(abs(v) for v in c["u2"])
    assert s["max_abs_u2"]["x2"] in c["x2"]
    assert s["min_u3"]["value"] == min(c["u3"]) and s["min_u3"]["x2"] in c["x2"]
    lim = s["limiting_equilibrium"]
    assert isinstance(lim, list)
    for iv in lim:
        assert isinstance(iv, list) and len(iv) == 2 and iv[0] <= iv[1]
        assert -HALF_PI - 1e-12 <= iv[0] and iv[1] <= HALF_PI + 1e-12
    n_limiting = sum(state != at_rest for state in c["state"])
    assert (n_limiting == 0) == (lim == [])
    f = s["limiting_fraction"]
    assert isinstance(f, float) and 0 <= f <= 1 and (f == 0) == (n_limiting == 0)
    sv = s["solver"]
    assert set(sv) == {"status", "iterations", "seconds", "kkt", "method", "linear_solver"}
    assert isinstance(sv["method"], str) and isinstance(sv["kkt"], dict)
    assert isinstance(sv["status"], str) and isinstance(sv["iterations"], int)
    assert sv["iterations"] >= 0 and math.isfinite(sv["seconds"]) and sv["seconds"] >= 0


# ============================================================================ solve, JSON
def test_solve_json_contract(capsys):
    rc, out, err = run(capsys, "solve", "--model", "shell", "--set", "N2=31", "--set", "N3=9",
                       "--json")
    assert rc == 0 and err == ""
    assert out.endswith("\n") and out.count("\n") == 1      # one JSON object on one line
    s = strict_json(out)
    check_summary(s)
    assert s["solver"]["status"] == "converged"
    assert s["limiting_equilibrium"]                         # the paper's case slides somewhere


def test_solve_without_json_prints_the_summary_on_stdout(capsys):
    """The summary is the command's result: stdout, with the numbers of --json rounded;
    -q silences stderr only."""
    rc, out, err = run(capsys, "solve", *TINY, "--json")
    s = strict_json(out)
    rc, out, err = run(capsys, "solve", *TINY)
    assert rc == 0 and err == ""
    lines = out.splitlines()
    assert lines[0] == "Model A (shell) on N2 x N3 = 21 x 7"
    assert lines[1] == (f"  max |u2| = {s['max_abs_u2']['value']:.4e} rad at x2 = "
                        f"{s['max_abs_u2']['x2']:+.3f} rad")
    assert lines[2] == (f"  min u3   = {s['min_u3']['value']:.4e} m at x2 = "
                        f"{s['min_u3']['x2']:+.3f} rad")
    intervals = " and ".join(f"[{a:+.3f}, {b:+.3f}]" for a, b in s["limiting_equilibrium"])
    assert s["limiting_equilibrium"] and lines[3] == f"  limiting equilibrium on {intervals} rad"
    p = np.asarray(s["contact"]["pressure"])
    i = int(np.argmax(p))
    assert lines[4].startswith(f"  pressure = {p[i]:.4g} Pa peak at x2 = "
                               f"{s['contact']['x2'][i]:+.3f} rad, mean ")
    assert "; deviates from Laplace's law kappa T by at most " in lines[4] \
        and lines[4].endswith(" % where bonded") and "within" not in lines[4]
    t = np.abs(s["contact"]["shear"])
    assert lines[5].startswith(f"  shear    = {t.max():.4g} Pa max |t.e2| at x2 = ")
    assert lines[6].startswith("  tension  = ") and lines[6].endswith(" N/m")
    assert lines[7].startswith("  solver: converged in ") and len(lines) == 8
    rc, out_q, err = run(capsys, "solve", *TINY, "-q")
    assert (rc, err) == (0, "") and out_q.splitlines()[:4] == lines[:4]


def test_logging_follows_the_current_stderr(tmp_path):
    """Repeated in-process runs write to the stderr of *that* run (not a stale stream)."""
    for i in range(2):
        buf = io.StringIO()
        with contextlib.redirect_stderr(buf), contextlib.redirect_stdout(io.StringIO()):
            assert main(["solve", *TINY, "--out", str(tmp_path / str(i))]) == 0
        assert buf.getvalue().startswith("wrote ")


def test_toml_config_and_overrides_later_wins(tmp_path, capsys):
    path = tmp_path / "case.toml"
    path.write_text('[friction]\nnu_F = 0.5\n[loads]\ntau_max = 2.0\n'
                    '[grid]\nN2 = 25\nN3 = 7\n')
    rc, out, err = run(capsys, "solve", path, "--set", "N2=21", "--set", "tau_max=3",
                       "--set", "tau_max=1.5", "--json")
    assert rc == 0, err
    p = strict_json(out)["parameters"]
    assert p["nu_F"] == 0.5                   # from the file
    assert p["N2"] == 21 and p["N3"] == 7      # --set beats the file; the file beats the preset
    assert p["tau_max"] == 1.5                 # the last --set wins
    assert p["E"] == config.Case().E           # untouched keys keep the preset's value
    check_summary(strict_json(out), N2=21, N3=7)


@pytest.mark.parametrize("text, key", [
    ("[body]\nnu = 0.7\n", "nu"),
    ("[grid]\nN2 = 2.5\n", "N2"),
    ('nu_F = "abc"\n', "nu_F"),
    ("colour = 3\n", "colour"),
    ("nu_F = 1\n[friction]\nnu_F = 2\n", "nu_F"),      # the same key twice
    ("nu_F = = 1\n", "config"),                         # not TOML
])
def test_bad_toml_config_is_refused(tmp_path, capsys, text, key):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    assert_one_error_line(*run(capsys, "solve", path, "--json"), key=key)


def test_set_overrides_a_bad_value_of_the_file(tmp_path, capsys):
    """Sources are merged before validation: a --set replaces the file's value (later wins)."""
    path = tmp_path / "case.toml"
    path.write_text("[grid]\nN2 = 2.5\nN3 = 7\n")
    rc, out, err = run(capsys, "solve", path, "--set", "N2=21", "--json")
    assert rc == 0, err
    assert strict_json(out)["grid"] == {"N2": 21, "N3": 7}


def test_missing_config_file_is_refused(tmp_path, capsys):
    line = assert_one_error_line(*run(capsys, "solve", tmp_path / "nope.toml"), key="config")
    assert "nope.toml" in line


def test_out_writes_netcdf_vts_json(tmp_path, capsys):
    outdir = tmp_path / "new" / "dir"                  # created if needed
    rc, out, err = run(capsys, "solve", *TINY, "--out", outdir, "--json")
    assert rc == 0, err
    names = sorted(p.name for p in outdir.iterdir())
    assert {"shell.json", "shell.nc", "shell.vts"} <= set(names)
    assert all(n.startswith("shell") for n in names), names       # no temporary leftovers
    written = json.loads((outdir / "shell.json").read_text())
    written.pop("provenance", None)                   # the file also says how it was made
    assert written == strict_json(out)
    assert (outdir / "shell.nc").read_bytes()[:8] == b"\x89HDF\r\n\x1a\n"   # netCDF-4
    assert (outdir / "shell.vts").read_text(errors="replace").startswith("<?xml")
    assert "wrote" in err                              # logged at INFO (not -q)


@pytest.mark.parametrize("bad", ["nu=0.5", "N2=2.5", "b=9", "h=-1", "colour=red"])
def test_out_with_invalid_parameter_writes_nothing(tmp_path, capsys, bad):
    existing, missing = tmp_path / "existing", tmp_path / "missing"
    existing.mkdir()
    for outdir in (existing, missing):
        assert_one_error_line(*run(capsys, "solve", *TINY, "--set", bad, "--out", outdir,
                                   "--json"), key=bad.partition("=")[0])
    assert list(existing.iterdir()) == [] and not missing.exists()


def test_failed_write_leaves_no_partial_file(tmp_path, capsys, monkeypatch):
    """A writer that dies half-way (disk full) leaves neither the final name nor a temporary
    file behind, and the CLI reports it in one line."""
    xr = pytest.importorskip("xarray")

    from shellfriction.results import ncwrite

    def half_written(path, spec):
        if hasattr(path, "write"):                   # a writer that goes through a buffer
            path.write(b"\x89HDF\r\n\x1a\n half a file")
        else:
            Path(path).write_bytes(b"\x89HDF\r\n\x1a\n half a file")
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(ncwrite, "write_spec", half_written)
    rc, out, err = run(capsys, "solve", *TINY, "--out", tmp_path, "--json")
    assert rc == 2                                   # an output error, not a bug (was 1)
    line = assert_one_error_line(rc, out, err, prefix="shellfriction: error: ")
    assert "No space left on device" in line
    assert list(tmp_path.iterdir()) == []


# ============================================================ user errors: property-based
NONFINITE = ["nan", "NaN", "-nan", "inf", "-inf", "+inf", "Infinity", "1e999", "-1e999",
             "1" + "0" * 400]
NOT_A_NUMBER = ["abc", "", " ", "0x10", "1,5", "1.2.3", "True", "[1]", "one", "--1", "1e",
                "½"]
SYNTAX = st.sampled_from(NONFINITE + NOT_A_NUMBER)


def _floats(**kw):
    return st.floats(allow_nan=False, allow_infinity=False, **kw).map(repr)


def _outside_int(lo, hi):
    return st.one_of(st.integers(max_value=lo - 1), st.integers(min_value=hi + 1),
                     st.sampled_from([10 ** 30, -(10 ** 30)])).map(str)


def _non_integral():
    return st.floats(-1e6, 1e6, allow_nan=False).filter(lambda f: not f.is_integer()).map(repr)


NONPOSITIVE = _floats(max_value=0.0)
FORMULA = ("--set", "profile=formula", "--set", "profile_y=2*sin(x)", "--set",
           "profile_z=3*cos(x)")
BAD_FORMULAS = st.one_of(
    st.sampled_from(["", " ", "abc", "x +", "(x", "2*sin(x", "x**", "__import__('os')",
                     "x.real", "2*y", "nan", "inf*x", "foo(x)", "if", "x; x", "x =="]),
    st.from_regex(r"q[a-z0-9_]{0,8}", fullmatch=True),                 # unknown names
    st.from_regex(r"q[a-z0-9_]{0,8}", fullmatch=True).map(lambda n: f"2*{n}(x)"),
)
BAD_POINTS = st.one_of(
    st.sampled_from(["abc", "", "[1,2]", "[[1,2]]", "[]", "[[1,2,3]]", "{}", '[["a",1,2]]',
                     "[[NaN,1,2]]", "[[1e999,1,2]]", "null", "1", '"x"', "[[1,2,3,4]]"]),
    st.lists(st.lists(st.integers(-5, 5), max_size=5).filter(lambda p: len(p) != 3),
             min_size=1, max_size=4).map(json.dumps),
    st.lists(st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1)).map(list),
             max_size=7).map(json.dumps),                                # fewer than 8 points
)

# key -> (extra --set context that makes the key matter, strategy of bad value texts); the
# default case has a = 2, L = 1 (so b in (sqrt(2), 4), L in (0, 2)), h <= 1 by Condition 1
BAD = {
    "a": ((), st.one_of(NONPOSITIVE, SYNTAX)),
    "b": ((), st.one_of(_floats(max_value=1.414), _floats(min_value=4.0), SYNTAX)),
    "L": ((), st.one_of(NONPOSITIVE, _floats(min_value=2.0), SYNTAX)),
    "profile": ((), st.text(st.characters(blacklist_categories=("Cs",)), max_size=12)
                .filter(lambda s: s.strip() not in config.PROFILE_KINDS)),
    "profile_y": (FORMULA, BAD_FORMULAS),
    "profile_z": (FORMULA, BAD_FORMULAS),
    "profile_points": (("--set", "profile=points"), BAD_POINTS),
    "E_bar": ((), st.one_of(NONPOSITIVE, SYNTAX)),
    "nu_bar": ((), st.one_of(_floats(max_value=-1.0), _floats(min_value=0.5), SYNTAX)),
    "E": ((), st.one_of(NONPOSITIVE, SYNTAX)),
    "nu": ((), st.one_of(_floats(max_value=-1.0), _floats(min_value=0.5), SYNTAX)),
    "h": ((), st.one_of(NONPOSITIVE, _floats(min_value=1.01), SYNTAX)),
    "nu_F": ((), st.one_of(NONPOSITIVE, SYNTAX)),
    "tau_0": ((), SYNTAX),
    "tau_max": ((), SYNTAX),
    "f0_3": ((), st.one_of(_floats(min_value=0.0, exclude_min=True), SYNTAX)),
    "epsilon": ((), st.one_of(NONPOSITIVE, SYNTAX)),
    "N2": ((), st.one_of(_outside_int(5, 20001), _non_integral(), SYNTAX)),
    "N3": ((), st.one_of(_outside_int(3, 20001), _non_integral(), SYNTAX)),
    "N3_body": ((), st.one_of(_outside_int(3, 2001), _non_integral(), SYNTAX)),
    "condition_1_tol": ((), st.one_of(NONPOSITIVE, SYNTAX)),
}
SURFACE_3D = ("--set", "dim=3", "--set", "surface=formula", "--set", "surface_x=x1",
              "--set", "surface_y=2*sin(x2)", "--set", "surface_z=2*cos(x2)")


def _not_in(choices):
    return st.text(st.characters(blacklist_categories=("Cs",)), max_size=12).filter(
        lambda s: s.strip() not in choices)


_BAD_3D = {                                   # the dimension-general keys, where they exist
    "dim": ((), st.one_of(_outside_int(2, 3), _non_integral(), SYNTAX)),
    "surface": ((), _not_in(getattr(config, "SURFACE_KINDS", ()))),
    "length": ((), st.one_of(NONPOSITIVE, SYNTAX)),
    "N1": ((), st.one_of(_outside_int(5, 20001), _non_integral(), SYNTAX)),
    "ends": ((), _not_in(getattr(config, "END_KINDS", ()))),
    "a_end": ((), st.one_of(NONPOSITIVE, SYNTAX)),
    "b_end": ((), st.one_of(NONPOSITIVE, SYNTAX)),
    "bulge": ((), st.one_of(_floats(max_value=-1.0), SYNTAX)),
    "tau_axial": ((), SYNTAX),
    "surface_x": (SURFACE_3D, BAD_FORMULAS),
    "surface_y": (SURFACE_3D, BAD_FORMULAS),
    "surface_z": (SURFACE_3D, BAD_FORMULAS),
    "contours_file": (("--set", "dim=3", "--set", "surface=contours"),
                      st.sampled_from(["", "/nonexistent/leg.csv", "/dev/null", "/"])),
    "contours_smoothing": ((), st.one_of(_floats(max_value=-1e-12), SYNTAX)),
    "linear_solver": ((), _not_in(("auto", "superlu", "multifrontal", "pardiso", "cholespy",
                                   "amg-cg"))),
    "friction_law": ((), _not_in(getattr(config, "FRICTION_LAWS", ()))),
    "shell_surface": ((), _not_in(("lower", "mid"))),
    "bending": ((), _not_in(("on", "off"))),
    "element": ((), _not_in(("auto", "q1", "q1p0m", "q2p1"))),
}
BAD.update({k: v for k, v in _BAD_3D.items() if k in config.KEYS})
_BAD_GARMENT = {                              # the garment keys (tests/test_garment.py)
    "wrap": ((), _not_in(("open", "closed"))),
    "prestretch": ((), st.one_of(_floats(max_value=-1e-300), _floats(min_value=10.0,
                                                                      exclude_min=True),
                                 SYNTAX)),
    "relaxed_circumference": ((), st.one_of(NONPOSITIVE, _floats(min_value=6.3), SYNTAX)),
    "layers": ((), st.one_of(
        st.sampled_from(["abc", "", "[1,2]", "[[1,2]]", "{}", "[[0.5,1000,0.3]]", "null",
                         "[[1,-5,0.3]]", "[[1,1000,0.5]]", "[[NaN,1,0.2]]", "[[1e999,1,0.2]]"]),
        st.lists(st.tuples(st.floats(0.01, 0.3), st.floats(1, 1e4), st.floats(0, 0.45))
                 .map(list), min_size=1, max_size=3).map(json.dumps))),   # sums below L = 1
}
BAD.update({k: v for k, v in _BAD_GARMENT.items() if k in config.KEYS})


def test_bad_value_table_covers_every_key():
    assert set(BAD) == set(config.KEYS)


@HYPO
@given(data=st.data(), key=st.sampled_from(config.KEYS))
def test_bad_values_are_refused_with_one_line(capsys, data, key):
    context, values = BAD[key]
    value = data.draw(values, label=key)
    argv = ["solve", *TINY, *context, f"--set={key}={value}", "--json"]
    rc, out, err = run(capsys, *argv)
    assert rc == 2
    assert_one_error_line(rc, out, err, key=key)


UNKNOWN_KEYS = st.from_regex(r"[A-Za-z_][A-Za-z0-9_]{0,15}", fullmatch=True).filter(
    lambda k: k not in config.KEYS and k not in config.DELTA_KEYS)


@HYPO
@given(key=UNKNOWN_KEYS, value=st.sampled_from(["1", "0.5", "abc", ""]))
def test_unknown_keys_are_refused(capsys, key, value):
    rc, out, err = run(capsys, "solve", *TINY, f"--set={key}={value}", "--json")
    assert rc == 2
    line = assert_one_error_line(rc, out, err, key=key)
    assert "valid range is one of: " in line and "nu_F" in line     # lists the known keys


@pytest.mark.parametrize("item", ["N2", "nu_F:1", "", "nu_F 1", "-1"])
def test_malformed_set_is_refused(capsys, item):
    rc, out, err = run(capsys, "solve", *TINY, f"--set={item}")
    assert rc == 2
    assert_one_error_line(rc, out, err, key="--set")


@HYPO
@given(item=st.text(st.characters(blacklist_categories=("Cs",)), max_size=20)
       .filter(lambda t: "=" not in t))
def test_malformed_set_is_refused_property(capsys, item):
    rc, out, err = run(capsys, "solve", *TINY, f"--set={item}", "--json")
    assert rc == 2
    assert_one_error_line(rc, out, err, key="--set")


def test_only_the_first_bad_key_is_reported(capsys):
    rc, out, err = run(capsys, "solve", "--set", "nu=0.7", "--set", "a=-1", "--set", "N2=2")
    assert_one_error_line(rc, out, err, key="a")          # field order: a, ..., nu, ..., N2


def test_verbose_raises_instead(capsys):
    with pytest.raises(config.ParameterError, match="'nu'"):
        main(["solve", *TINY, "--set", "nu=0.7", "-v"])


VALID = st.fixed_dictionaries({
    "nu_F": st.floats(0.1, 10), "tau_max": st.floats(0, 4), "E": st.floats(1000, 64000),
    "h": st.floats(1 / 32, 1 / 4), "nu": st.floats(0, 0.47), "b": st.floats(1.5, 3.8),
    "tau_0": st.floats(0.25, 4), "nu_bar": st.floats(0, 0.47),
})


@HYPO
@given(values=VALID)
def test_valid_values_solve_without_nan(capsys, values):
    sets = [f"--set={k}={v!r}" for k, v in values.items()]
    rc, out, err = run(capsys, "solve", "--model", "shell", *TINY, *sets, "--json")
    assert rc == 0, err
    s = strict_json(out)                                   # refuses NaN / Infinity anywhere
    # stderr holds only the result's own one-line warnings (a coarse grid, a ratio above the
    # capstan bound: models/validity.py), nothing else
    assert err.splitlines() == [f"shellfriction: warning: {w}" for w in s["warnings"]]
    check_summary(s, N2=21, N3=7)
    assert s["solver"]["status"] == "converged"
    for k, v in values.items():
        assert s["parameters"][k] == v


# ========================================================= failures other than user errors
def test_solver_failure_exits_3_with_one_line(capsys, monkeypatch):
    def fail(case, model="shell", **kw):
        raise SolverError("friction QP: no convergence\nsecond line")
    monkeypatch.setattr(shellfriction.api, "solve", fail)
    rc, out, err = run(capsys, "solve", *TINY, "--json")
    assert rc == 3
    line = assert_one_error_line(rc, out, err, prefix="shellfriction: solver failed: ")
    assert line.endswith("friction QP: no convergence")


def test_unexpected_exception_is_one_line_unless_verbose(capsys, monkeypatch):
    def fail(case, model="shell", **kw):
        raise RuntimeError("Factor is exactly singular")
    monkeypatch.setattr(shellfriction.api, "solve", fail)
    rc, out, err = run(capsys, "solve", *TINY)
    assert rc == 1
    line = assert_one_error_line(rc, out, err, prefix="shellfriction: ")
    assert "RuntimeError: Factor is exactly singular" in line and "--verbose" in line
    with pytest.raises(RuntimeError, match="singular"):
        main(["solve", *TINY, "--verbose"])


@pytest.mark.parametrize("extreme", ["E=1e300", "E_bar=1e-320", "nu_F=1e-320"])
def test_extreme_but_accepted_values_fail_cleanly(capsys, extreme):
    """Values inside the documented ranges that break the linear algebra: whether they are
    refused (status 2) or fail in the solver, stderr holds one line and no traceback."""
    rc, out, err = run(capsys, "solve", *TINY, "--set", extreme, "--json")
    if rc != 0:
        assert_one_error_line(rc, out, err, prefix="shellfriction: ")
    else:
        strict_json(out)


@pytest.mark.parametrize("text", ["abc", "0", "-2", ""])
def test_bad_blas_threads_variable_is_refused(capsys, monkeypatch, text):
    monkeypatch.setenv("SHELLFRICTION_BLAS_THREADS", text)
    rc, out, err = run(capsys, "solve", *TINY, "--json")
    assert rc == 2
    assert_one_error_line(rc, out, err, key="SHELLFRICTION_BLAS_THREADS")


# ======================================================================= two-body (Model B)
@pytest.fixture
def two_body():
    return pytest.importorskip("shellfriction.models.model_b.solver")


def test_two_body_solve_json(capsys, two_body):
    rc, out, err = run(capsys, "solve", "--model", "two-body", *TINY, "--set", "N3_body=5",
                       "--json")
    assert rc == 0, err
    s = strict_json(out)
    check_summary(s, model="two-body", N2=21, N3=7)
    assert s["parameters"]["N3_body"] == 5


def test_two_body_out_and_compare(tmp_path, capsys, two_body):
    rc, out, err = run(capsys, "solve", "--model", "two-body", *TINY, "--set", "N3_body=5",
                       "--out", tmp_path, "-q")
    assert (rc, err) == (0, "")                       # -q: the summary alone, on stdout
    assert out.startswith("Model B (two-body) on N2 x N3 = 21 x 7\n")
    assert "  slip on " in out and "limiting" not in out     # Model B's words: stick / slip
    names = sorted(p.name for p in tmp_path.iterdir())
    assert {"two-body.json", "two-body.nc", "two-body.vts", "two-body_body.vts"} <= set(names)
    assert all(n.startswith("two-body") for n in names), names
    rc, out, err = run(capsys, "compare", *TINY, "--set", "N3_body=5", "--json")
    assert rc == 0, err
    s = strict_json(out)
    rel, mx = s["relative_error"], s["max_norm_error"]
    assert set(rel) >= {"u2", "u3"}
    assert all(math.isfinite(v) and 0 <= v < 1 for v in (rel["u2"], rel["u3"]))
    rc, text, err = run(capsys, "compare", *TINY, "--set", "N3_body=5")
    assert (rc, err) == (0, "")
    lines = text.splitlines()
    assert lines[:2] == [
        f"relative error (the paper's, section 3.2): u2 {rel['u2']:.4g}, u3 {rel['u3']:.4g}",
        f"max-norm relative error: u2 {mx['u2']:.4g}, u3 {mx['u3']:.4g}"]
    pa = max(s["shell"]["contact"]["pressure"])
    pb = max(s["two-body"]["contact"]["pressure"])
    assert lines[2].startswith(f"peak interface pressure (Pa): Model A {pa:.4g} at x2 = ")
    assert f", Model B {pb:.4g} at x2 = " in lines[2]
    assert lines[3].startswith("mean interface pressure (Pa): Model A ")
    assert lines[4].startswith("tension (N/m): Model A ") and len(lines) == 5
    rc, text, err = run(capsys, "compare", *TINY, "--set", "N3_body=5", "--units", "mmHg")
    assert rc == 0 and text.splitlines()[2].startswith(
        f"peak interface pressure (mmHg): Model A {pa / 133.322387415:.4g} at x2 = ")


# =================================================================================== sweep
def test_sweep_writes_cases_manifest_table_and_plots(tmp_path, capsys):
    out_dir = tmp_path / "sw"
    rc, out, err = run(capsys, "sweep", "--param", "nu_F", "--values", "0.5,2", "--task",
                       "shell", *TINY, "--out", out_dir, "--workers", "1", "-q")
    assert (rc, err) == (0, "")
    lines = out.splitlines()
    assert lines[0] == f"sweep nu_F: 2 of 2 cases ok (0 resumed); table in {out_dir / 'table.csv'}"
    # the loads table of the finished cases (pressure and shear in Pa, the default unit)
    assert lines[1].split() == ["nu_F", "model", "peak", "p", "mean", "p", "max", "|shear|",
                                "(pressure", "and", "shear", "in", "Pa)"]
    assert [ln.split()[:2] for ln in lines[2:]] == [["0.5", "A"], ["2.0", "A"]]
    cases = sorted(out_dir.glob("case_*.json"))
    assert [p.name for p in cases] == ["case_000_nu_F=0.5.json", "case_001_nu_F=2.json"]
    assert sorted(p.name for p in out_dir.iterdir()) == [
        *(p.name for p in cases), "manifest.json", "sweep.lock", "table.csv"]
    for p, v in zip(cases, (0.5, 2.0)):
        rec = json.loads(p.read_text())
        assert rec["status"] == "ok" and rec["param"] == "nu_F" and rec["value"] == v
        assert rec["case"]["nu_F"] == v and rec["case"]["N2"] == 21
        check_summary(rec["result"], N2=21, N3=7)
        row = lines[2 + [0.5, 2.0].index(v)].split()
        assert float(row[2]) == pytest.approx(max(rec["result"]["contact"]["pressure"]),
                                              rel=1e-3)
    man = json.loads((out_dir / "manifest.json").read_text())
    assert man["status"] == "complete" and man["param"] == "nu_F"
    assert man["values"] == [0.5, 2.0] and man["task"] == "shell"
    lines = (out_dir / "table.csv").read_text().splitlines()
    assert lines[0].split(",")[:1] == ["nu_F"] and "status" in lines[0].split(",")
    assert len(lines) == 3 and all(",ok," in ln for ln in lines[1:])

    # a sweep directory can be plotted (the x column of table.csv is named after the param)
    plots = tmp_path / "plots"
    rc, out, err = run(capsys, "plot", out_dir, "--out", plots, "-q")
    assert (rc, out, err) == (0, "", "")
    assert sorted(p.name for p in plots.iterdir()) == ["sweep_nu_F.pdf", "sweep_nu_F.png"]
    assert (plots / "sweep_nu_F.png").read_bytes()[:8] == PNG


@pytest.mark.parametrize("values", ["1,abc", "abc", ",", "1;2"])
def test_sweep_bad_values_refused(tmp_path, capsys, values):
    out_dir = tmp_path / "sw"
    rc, out, err = run(capsys, "sweep", "--param", "nu_F", "--values", values, "--task",
                       "shell", *TINY, "--out", out_dir, "--workers", "1", "-q")
    assert rc == 2
    assert_one_error_line(rc, out, err, key="--values")
    assert not out_dir.exists()


def test_sweep_unknown_param_refused(tmp_path, capsys):
    rc, out, err = run(capsys, "sweep", "--param", "colour", "--values", "1", "--task",
                       "shell", *TINY, "--out", tmp_path / "sw", "--workers", "1", "-q")
    assert_one_error_line(rc, out, err, key="param")
    assert not (tmp_path / "sw").exists()


# ==================================================================================== plot
@pytest.fixture(scope="module")
def result_nc(tmp_path_factory):
    d = tmp_path_factory.mktemp("solved")
    with contextlib.redirect_stderr(io.StringIO()):
        assert main(["solve", *TINY, "--out", str(d), "-q"]) == 0
    return d / "shell.nc"


def test_plot_result_file(result_nc, tmp_path, capsys):
    rc, out, err = run(capsys, "plot", result_nc, "--out", tmp_path / "figs")
    assert rc == 0 and out == "" and "Traceback" not in err
    names = sorted(p.name for p in (tmp_path / "figs").iterdir())
    assert names == ["shell_contact.pdf", "shell_contact.png", "shell_fields.pdf",
                     "shell_fields.png", "shell_loads.pdf", "shell_loads.png"]
    for n in names:
        head = (tmp_path / "figs" / n).read_bytes()[:8]
        assert head.startswith(PNG if n.endswith(".png") else PDF)


def test_units_option(result_nc, tmp_path, capsys):
    """--units mmHg: the printed pressure and shear and the loads figure in mmHg; the files stay
    SI; an unknown unit is one error line, exit status 2."""
    rc, out, err = run(capsys, "solve", *TINY, "--units", "mmHg", "--json")
    s = strict_json(out)
    p_pa = max(s["contact"]["pressure"])                  # the JSON stays SI
    rc, out, err = run(capsys, "solve", *TINY, "--units", "mmHg")
    assert rc == 0
    line = next(ln for ln in out.splitlines() if ln.startswith("  pressure = "))
    assert line.startswith(f"  pressure = {p_pa / 133.322387415:.4g} mmHg peak at ")
    assert " mmHg max |t.e2| at " in out
    rc, out, err = run(capsys, "plot", result_nc, "--out", tmp_path / "f", "--units", "mmHg")
    assert rc == 0 and (tmp_path / "f" / "shell_loads.png").exists()
    for cmd in (["solve", *TINY], ["compare", *TINY], ["plot", result_nc],
                ["sweep", "--param", "nu_F", "--values", "1", "--out", tmp_path / "sw", *TINY]):
        rc, out, err = run(capsys, *cmd, "--units", "psi")
        line = assert_one_error_line(rc, out, err, key=None)
        assert rc == 2 and "--units" in line and "'psi'" in line and "mmHg" in line


def test_plot_missing_or_bad_file_refused(tmp_path, capsys):
    line = assert_one_error_line(*run(capsys, "plot", tmp_path / "missing.nc", "--out",
                                      tmp_path / "figs"), key="path")
    assert "missing.nc" in line
    garbage = tmp_path / "garbage.nc"
    garbage.write_bytes(b"not a netCDF file\n")
    assert_one_error_line(*run(capsys, "plot", garbage, "--out", tmp_path / "figs"),
                          key="path")
    empty_dir = tmp_path / "empty"
    empty_dir.mkdir()
    assert_one_error_line(*run(capsys, "plot", empty_dir), key="path")
    assert not (tmp_path / "figs").exists()


# ========================================================= exit codes: one meaning each
def one_line(rc, out, err, code, prefix="shellfriction: error: "):
    assert rc == code, (rc, err)
    return assert_one_error_line(rc, out, err, prefix=prefix)


def test_sweep_with_a_failed_case_exits_3_and_keeps_the_others(tmp_path, capsys, monkeypatch):
    import shellfriction.models.model_a as shell_model

    real = shell_model.solve

    def flaky(case, **kw):
        if case.nu_F == 2:
            raise SolverError("friction QP: no convergence")
        return real(case, **kw)
    monkeypatch.setattr(shell_model, "solve", flaky)            # serial: runs in-process
    out_dir = tmp_path / "sw"
    rc, out, err = run(capsys, "sweep", "--param", "nu_F", "--values", "0.5,2,3", "--task",
                       "shell", *TINY, "--out", out_dir, "--workers", "1", "-q")
    assert rc == 3
    lines = out.splitlines()
    assert lines[0] == f"sweep nu_F: 2 of 3 cases ok (0 resumed); table in {out_dir / 'table.csv'}"
    assert [ln.split()[0] for ln in lines[2:]] == ["0.5", "3.0"]    # loads of the finished ones
    lines = err.splitlines()
    assert lines[0] == "failed: nu_F = 2.0: SolverError: friction QP: no convergence"
    assert lines[-1] == (f"shellfriction: error: 1 of 3 cases failed; their errors are in "
                         f"{out_dir / 'case_001_nu_F=2.json'} and in {out_dir / 'table.csv'}; "
                         "the 2 finished cases are kept") and len(lines) == 2
    assert json.loads((out_dir / "case_001_nu_F=2.json").read_text())["error"] == \
        "SolverError: friction QP: no convergence"
    for name in ("case_000_nu_F=0.5.json", "case_002_nu_F=3.json"):
        assert json.loads((out_dir / name).read_text())["status"] == "ok"
    assert json.loads((out_dir / "manifest.json").read_text())["failed_files"] == \
        ["case_001_nu_F=2.json"]
    # rerun: the two ok cases are resumed, the failed one is retried (and fails again)
    rc, out, err = run(capsys, "sweep", "--param", "nu_F", "--values", "0.5,2,3", "--task",
                       "shell", *TINY, "--out", out_dir, "--workers", "1", "-q")
    assert rc == 3 and "(2 resumed)" in out
    # only refused values: a user error
    rc, out, err = run(capsys, "sweep", "--param", "nu_F", "--values", "-1", "--task",
                       "shell", *TINY, "--out", tmp_path / "neg", "--workers", "1", "-q")
    assert rc == 2 and err.splitlines()[-1].startswith(
        "shellfriction: error: 1 of 1 cases failed (refused values); their errors are in ")
    assert "ParameterError: parameter 'nu_F' = -1.0 is invalid" in err.splitlines()[0]


def test_a_broken_sweep_exits_3(capsys, monkeypatch):
    import shellfriction.api
    from shellfriction.studies.sweep import SweepError

    def broken(*a, **kw):
        raise SweepError("the process pool broke: a worker process was killed by SIGKILL")
    monkeypatch.setattr(shellfriction.api, "sweep", broken)
    line = one_line(*run(capsys, "sweep", "--param", "nu_F", "--values", "1", "--out", "x"),
                    3, prefix="shellfriction: sweep failed: ")
    assert line.endswith("killed by SIGKILL")


@pytest.mark.parametrize("command", ["sweep", "paper"])
@pytest.mark.parametrize("workers", ["0", "-1", "abc", "1.5"])
def test_bad_workers_exit_2(tmp_path, capsys, command, workers):
    extra = ["--param", "nu_F", "--values", "1"] if command == "sweep" else []
    line = one_line(*run(capsys, command, *extra, "--out", tmp_path / "o", "--workers",
                         workers), 2)
    assert line == (f"shellfriction: error: argument --workers: invalid value {workers!r}: "
                    "expected an integer >= 1 (the number of worker processes)")
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("argv", [
    ("solve", *TINY), ("compare", *TINY, "--set", "N3_body=3"),
    ("sweep", "--param", "nu_F", "--values", "1", "--task", "shell", *TINY, "--workers", "1"),
    ("paper", "--quick"), ("plot", "PATH")])
def test_an_existing_file_as_out_exits_2(tmp_path, capsys, result_nc, argv):
    a_file = tmp_path / "a_file"
    a_file.write_text("keep me")
    argv = [str(result_nc) if a == "PATH" else a for a in argv]
    line = one_line(*run(capsys, *argv, "--out", a_file), 2)
    assert line == (f"shellfriction: error: parameter '--out' = '{a_file}' is invalid: valid "
                    "range is a directory (it is an existing file)")
    assert a_file.read_text() == "keep me"


def test_a_toml_or_value_nested_too_deep_exits_2(tmp_path, capsys):
    deep = tmp_path / "deep.toml"
    deep.write_text("a = " + "[" * 100000 + "]" * 100000 + "\n")
    rc, out, err = run(capsys, "solve", deep, *TINY)
    assert rc == 2
    assert_one_error_line(rc, out, err, key="config")
    rc, out, err = run(capsys, "solve", *TINY, "--set", "profile=points", "--set",
                       "profile_points=" + "[" * 100000 + "]" * 100000)
    assert rc == 2
    assert_one_error_line(rc, out, err, key="--set")


def test_unreadable_inputs_exit_2(tmp_path, capsys, result_nc):
    assert_one_error_line(*run(capsys, "solve", tmp_path, *TINY), key="config")  # a directory
    xr = pytest.importorskip("xarray")
    import numpy as np

    foreign = tmp_path / "foreign.nc"
    xr.Dataset({"foo": ("x", np.arange(3.0))}).to_netcdf(foreign)
    rc, out, err = run(capsys, "plot", foreign, "--out", tmp_path / "figs")
    assert rc == 2
    assert_one_error_line(rc, out, err, key="path")
    with xr.open_dataset(result_nc) as ds:                # a result without its u3 field
        missing = [v for v in ("u3", "contact_u3") if v in ds.data_vars]
        assert missing
        ds.load().drop_vars(missing).to_netcdf(tmp_path / "partial.nc")
    rc, out, err = run(capsys, "plot", tmp_path / "partial.nc", "--out", tmp_path / "figs")
    assert rc == 2
    assert_one_error_line(rc, out, err, key="path")
    assert not (tmp_path / "figs").exists()


def test_another_sweep_in_the_directory_exits_2(tmp_path, capsys):
    out_dir = tmp_path / "sw"
    args = ("sweep", "--param", "nu_F", "--values", "1", "--task", "shell", "--out", out_dir,
            "--workers", "1", "-q")
    assert run(capsys, *args, *TINY)[0] == 0
    before = sorted(p.name for p in out_dir.iterdir())
    line = one_line(*run(capsys, *args, "--set", "N2=25", "--set", "N3=7"), 2)
    assert "holds another sweep (base case: N2 = 21 there, 25 here)" in line
    assert sorted(p.name for p in out_dir.iterdir()) == before


def test_a_solver_status_other_than_converged_exits_3(capsys, monkeypatch):
    import shellfriction.api

    real = shellfriction.api.solve

    def stalled(case, model="shell", **kw):
        res = real(case, model=model)
        res.solver.status = "max_iterations"
        return res
    monkeypatch.setattr(shellfriction.api, "solve", stalled)
    rc, out, err = run(capsys, "solve", *TINY, "--json")
    assert rc == 3 and strict_json(out)["solver"]["status"] == "max_iterations"
    assert err == ("shellfriction: solver failed: shell: the solver ended with status "
                   "'max_iterations', not 'converged'\n")


# ================================================================== what the user reads
@pytest.mark.parametrize("argv, expected", [
    (("solve", "--model", "shel"), "argument --model: invalid choice: 'shel' (choose from "
                                   "'shell', 'two-body'); did you mean shell?"),
    (("solve", "--preset", "fig6"), "argument --preset: invalid choice: 'fig6' (choose from "
                                    "'paper', 'fig4', 'fig5'); did you mean fig5 or fig4?"),
    (("sweep", "--task", "compar", "--param", "nu_F", "--values", "1", "--out", "x"),
     "argument --task: invalid choice: 'compar' (choose from 'compare', 'shell', "
     "'two-body'); did you mean compare?"),
    (("solve", "--plot"), "argument --plot: needs --out DIR (the directory the figures are "
                          "written to)"),
    (("solve", "--modle", "shell"), "unrecognized arguments: --modle; did you mean --model?"),
    (("sweep", "--param", "nu_F"), "the following arguments are required: --values, --out"),
    (("plot",), "the following arguments are required: path"),
    ((), "the following arguments are required: command (one of: solve, compare, sweep, "
         "plot, paper, limit, infer-friction; see shellfriction --help)"),
])
def test_argparse_errors_are_one_line(capsys, argv, expected):
    with pytest.raises(SystemExit) as ei:
        main(list(argv))
    out, err = capsys.readouterr()
    assert ei.value.code == 2 and out == ""
    assert err == f"shellfriction: error: {expected}\n"


@pytest.mark.parametrize("argv, suggestion", [
    (("solve", "--set", "nu_f=1"), "; did you mean nu_F?"),
    (("solve", "--set", "delta_Tau=2"), "; did you mean delta_tau?"),
    (("solve", "--set", "E_bra=2"), "; did you mean E_bar?"),
    (("sweep", "--param", "nuF", "--values", "1", "--out", "never"), "; did you mean nu_F"),
])
def test_misspelt_keys_get_a_suggestion(capsys, argv, suggestion):
    rc, out, err = run(capsys, *argv)
    line = one_line(rc, out, err, 2)
    assert suggestion in line and line.endswith("?") and "valid range is" in line
    assert not Path("never").exists()


def test_unknown_key_without_a_close_match_gets_no_suggestion(capsys):
    line = one_line(*run(capsys, "solve", "--set", "colour=3"), 2)
    assert "did you mean" not in line


def test_help_lists_every_key_with_unit_default_and_range(capsys):
    for argv in ([], ["solve"], ["compare"], ["sweep"]):
        with pytest.raises(SystemExit) as ei:
            main([*argv, "--help"])
        assert ei.value.code == 0
        text = capsys.readouterr().out
        rows = {ln.split()[0]: ln for ln in text.splitlines() if ln.startswith("  ")
                and not ln.startswith("   ")                # not a wrapped meaning's next line
                and ln.split() and ln.split()[0] in config.KEYS}
        assert set(rows) == set(config.KEYS), set(config.KEYS) - set(rows)
        for f in dataclasses.fields(config.Case):
            row = rows[f.name]
            if f.name in config.FLOAT_RANGES:
                lo, hi, lo_open, hi_open, unit = config.FLOAT_RANGES[f.name]
                assert f" {unit or '-'} " in row, row
                assert f" {f.default:g} " in row, row
                assert (f"{'(' if lo_open else '['}{lo:g}, {hi:g}"
                        f"{')' if hi_open else ']'}") in row, row
            elif f.name in config.INT_RANGES:
                lo, hi = config.INT_RANGES[f.name]
                assert f" {f.default} " in row and f"integers in [{lo}, {hi}]" in row, row
        for k in config.DELTA_KEYS:
            assert k in text
    with pytest.raises(SystemExit):
        main(["--help"])
    text = capsys.readouterr().out
    description = text.split("\n\n")[1]
    assert description.startswith("Frictional contact of a thin body with a curved elastic "
                                  "foundation.")
    assert "``" not in description and "|" not in description


def test_no_memory_check_is_passed_on(capsys, monkeypatch, tmp_path):
    import shellfriction.api

    seen = []
    real = shellfriction.api.solve

    def solve(case, model="shell", check_memory=True):
        seen.append(check_memory)
        return real(case, model=model)
    monkeypatch.setattr(shellfriction.api, "solve", solve)
    assert run(capsys, "solve", *TINY, "-q")[0] == 0
    assert run(capsys, "solve", *TINY, "--no-memory-check", "-q")[0] == 0
    assert seen == [True, False]
    monkeypatch.setattr(shellfriction.api, "solve", real)
    # the sweep passes it to a task that takes it
    import sweep_tasks
    from shellfriction import sweep as sweep_api
    s = sweep_api(config.Case(N2=21, N3=7), "nu_F", [1.0], task=sweep_tasks.memory_task,
                  workers=1, progress=False, check_memory=False)
    assert s.results == [{"check_memory": False}]
    s = sweep_api(config.Case(N2=21, N3=7), "nu_F", [1.0], task=sweep_tasks.memory_task,
                  workers=1, progress=False)
    assert s.results == [{"check_memory": True}]


def test_resource_error_exits_2_with_one_line(capsys, monkeypatch):
    from shellfriction.errors import ResourceError

    exc = ResourceError.__new__(ResourceError)
    Exception.__init__(exc, "N2 x N3 = 20001 x 20001: estimated peak memory 120 GiB, "
                            "available 2 GiB (--no-memory-check to go ahead)")

    def too_big(case, model="shell", **kw):
        raise exc
    monkeypatch.setattr(shellfriction.api, "solve", too_big)
    line = one_line(*run(capsys, "solve", *TINY), 2)
    assert line == f"shellfriction: error: {str(exc).splitlines()[0]}"


# ================================================================================= version
def test_version(capsys):
    with pytest.raises(SystemExit) as ei:
        main(["--version"])
    assert ei.value.code == 0
    assert capsys.readouterr().out == f"shellfriction {shellfriction.__version__}\n"


# ==================================================================== installed entry point
def test_installed_entry_point_subprocess(tmp_path):
    exe = shutil.which("shellfriction", path=str(Path(sys.executable).parent)) \
        or shutil.which("shellfriction")
    if exe is None:
        pytest.skip("the shellfriction console script is not installed")
    env = dict(os.environ, MPLBACKEND="Agg", OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")

    def sh(*args):
        return subprocess.run([exe, *args], capture_output=True, text=True, env=env,
                              cwd=tmp_path, timeout=120)

    p = sh("solve", "--model", "shell", "--set", "N2=21", "--set", "N3=7", "--json")
    assert p.returncode == 0, p.stderr
    check_summary(strict_json(p.stdout), N2=21, N3=7)
    p = sh("solve", "--set", "nu=0.5", "--json")
    assert_one_error_line(p.returncode, p.stdout, p.stderr, key="nu")
    assert p.returncode == 2
    p = sh("--version")
    assert (p.returncode, p.stdout) == (0, f"shellfriction {shellfriction.__version__}\n")


def test_the_commands():
    assert set(cli.COMMANDS) == {"solve", "compare", "sweep", "plot", "paper", "limit",
                                 "infer-friction"}


HOSTILE_FORMULAS = [
    "(lambda s: [c for c in s.__class__.__mro__[-1].__subclasses__() if c.__name__=="
    "'_wrap_close'][0].__init__.__globals__['system']('id > f'))(x)*0+2*sin(x)",
    "__import__('os').system('touch f')", "[].__class__", "x.__class__", "f'{x}'",
    "9**9**9**9 + 2*sin(x)", "10**400", "x**1e6", "1e400", "(" * 50_000, "x" + "+x" * 3000,
    "sqrt(-1 - x*x)", "log(-1)", "(-2)**0.5", "1/(x - x)", "2**x",
]


@pytest.mark.parametrize("payload", HOSTILE_FORMULAS, ids=lambda t: repr(t[:24]))
@pytest.mark.parametrize("key", ["profile_y", "profile_z"])
def test_hostile_formulas_exit_2_with_one_line_and_run_nothing(capsys, payload, key, tmp_path,
                                                               monkeypatch):
    import time

    monkeypatch.chdir(tmp_path)
    other = "profile_z=2*cos(x)" if key == "profile_y" else "profile_y=2*sin(x)"
    t0 = time.perf_counter()
    rc, out, err = run(capsys, "solve", "--set", "profile=formula", "--set", f"{key}={payload}",
                       "--set", other, "--set", "N2=21", "--set", "N3=5")
    assert time.perf_counter() - t0 < 1.0
    assert rc == 2
    assert_one_error_line(rc, out, err, key=key)
    assert list(tmp_path.iterdir()) == []
