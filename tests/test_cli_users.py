"""What a user of the command line reads: ``python -m shellfriction``, help texts that show
every choice and default wrapped to the terminal, the progress of a single solve, the .vtu
twins flag, the wording of the summary (1 iteration, a fraction of the contact area, how far
Laplace's law deviates) and the compare JSON keyed by the models' names."""

import json
import os
import subprocess
import sys

import pytest

from helpers import run
from shellfriction.cli.parser import keys_help
from shellfriction.cli.text import summary_text
from shellfriction.infra import progress

TINY = ("--set", "N2=21", "--set", "N3=7", "--set", "N3_body=3")


def module(*args, columns=None):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    if columns:
        env["COLUMNS"] = str(columns)
    return subprocess.run([sys.executable, "-m", "shellfriction", *args], capture_output=True,
                          text=True, env=env, timeout=120)


def test_python_m_shellfriction_help_works():
    p = module("--help")
    assert p.returncode == 0 and p.stderr == ""
    for cmd in ("solve", "compare", "sweep", "plot", "paper"):
        assert cmd in p.stdout


@pytest.mark.parametrize("columns", [72, 120])
def test_solve_help_lists_every_choice_and_default_wrapped(columns):
    p = module("solve", "--help", columns=columns)
    assert p.returncode == 0, p.stderr
    text = " ".join(p.stdout.split())                     # the wrapping undone
    assert "--model {shell,two-body}" in text and "(default: shell)" in text
    assert "auto | q1 | q2p1 | q1p0m" in text or "auto | q1 | q1p0m | q2p1" in text   # element
    assert "lower | mid" in text and "on | off" in text                               # shell
    assert "kikuchi-oden | coulomb" in text and "free | clamped | symmetric" in text
    assert "a string" not in text
    assert "--vtu" in text and "--progress" in text and "(default: Pa)" in text
    assert max(len(line) for line in p.stdout.splitlines()) <= columns
    # the keys table wraps to what it is given
    assert max(len(line) for line in keys_help(70).splitlines()) <= 70


def test_progress_prints_the_phases_of_a_solve(capsys):
    rc, out, err = run(capsys, "solve", "--progress", *TINY)
    assert rc == 0 and out.startswith("Model A (shell) on")
    lines = err.splitlines()
    for phase in ("Model A (shell) on 21x7", "assembly", "factorisation", "cone QP",
                  "converged"):
        assert any(phase in ln for ln in lines), (phase, err)
    assert all(ln.startswith("shellfriction: [") and " s] " in ln for ln in lines)
    rc, out, err = run(capsys, "solve", "--model", "two-body", "--progress", *TINY)
    assert rc == 0
    for phase in ("Model B (two-body)", "assembly", "factorisation", "Newton", "converged"):
        assert phase in err, (phase, err)


def test_progress_is_off_with_quiet_and_when_stderr_is_no_terminal(capsys):
    rc, _, err = run(capsys, "solve", *TINY)              # pytest's stderr: not a terminal
    assert rc == 0 and "assembly" not in err
    rc, _, err = run(capsys, "solve", "-q", *TINY)
    assert rc == 0 and err == ""
    rc, _, err = run(capsys, "solve", "-q", "--progress", *TINY)   # asked for: shown
    assert rc == 0 and "cone QP" in err


def test_progress_estimates_the_time_left_where_the_share_is_known():
    t = [0.0]
    lines = []

    class Sink:
        def write(self, s):
            lines.append(s)

        def flush(self):
            pass

    with progress.reporting(Sink()) as rep:
        rep.clock = lambda: t[0]
        rep.t0 = 0.0
        progress.start("Model B (two-body)")
        progress.phase("Newton")
        t[0] = 2.0
        progress.step("eps stage", 0.25)
        t[0] = 2.1
        progress.step("eps stage", 0.5)                   # within MIN_INTERVAL: not written
        t[0] = 4.0
        progress.step("eps stage", 0.5)
    text = "".join(lines)
    assert "eps stage 1 (25 % done, about 6.0 s left)" in text
    assert "eps stage 3 (50 % done, about 4.0 s left)" in text and "stage 2" not in text
    progress.phase("outside")                             # no reporter: nothing, no error
    assert progress.active() is None


def test_vtu_flag_writes_the_twins(capsys, tmp_path):
    rc, _, _ = run(capsys, "solve", "--vtu", "--out", tmp_path, *TINY)
    assert rc == 0
    assert (tmp_path / "shell.vtu").exists() and (tmp_path / "shell_contact.vtu").exists()


def test_summary_words():
    s = {"model": "shell", "grid": {"N1": 5, "N2": 17, "N3": 5},
         "max_abs_u2": {"value": 1e-4, "x1": 0.0, "x2": 1.5},
         "min_u3": {"value": -2e-4, "x1": 0.0, "x2": 1.5},
         "limiting_equilibrium": [[[0.1, 0.2]]], "limiting_fraction": 0.42,
         "solver": {"status": "converged", "iterations": 1, "seconds": 0.1}}
    text = summary_text(s, loads={})
    assert "converged in 1 iteration," in text
    assert "a fraction 0.42 of the contact area" in text and "nodes" not in text
    s["solver"]["iterations"] = 3
    assert "converged in 3 iterations," in summary_text(s, loads={})
    loads = {"pressure_max": {"value": 2.0, "x2": 0.0}, "pressure_mean": 1.0,
             "laplace_deviation": 0.7}
    text = summary_text(s, loads=loads)
    assert "deviates from Laplace's law kappa T by at most 70 % where bonded" in text
    assert "within" not in text


def test_compare_json_is_keyed_by_the_models(capsys):
    rc, out, _ = run(capsys, "compare", "--json", *TINY)
    assert rc == 0
    s = json.loads(out)
    assert s["shell"]["model"] == "shell" and s["two-body"]["model"] == "two-body"
    assert "two_body" not in s


def test_sweep_on_a_local_dask_cluster_started_for_it(capsys, tmp_path):
    pytest.importorskip("distributed")
    rc, out, _ = run(capsys, "sweep", "--param", "nu_F", "--values", "0.5,1", "--task",
                     "two-body", "--scheduler", "local", "--out", tmp_path, "-q", *TINY)
    assert rc == 0 and "2 of 2 cases ok" in out
    man = json.loads((tmp_path / "manifest.json").read_text())
    assert man["executor"] == "distributed.Client(local)" and man["status"] == "complete"
    rows = (tmp_path / "table.csv").read_text().splitlines()
    assert rows[0].startswith("nu_F,max_abs_u2,min_u3,pressure_mean,pressure_max")
    assert all(",," not in r.split(",ok,")[0] for r in rows[1:])       # complete rows
