"""The paper and benchmark scripts run (quickly, on coarse grids) and reproduce stored numbers
of this code's own converged runs (paper/out/convergence_*.md), so none of them can rot."""

import importlib.util
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def load(path):
    spec = importlib.util.spec_from_file_location(path.stem, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[path.stem] = mod
    spec.loader.exec_module(mod)
    return mod


def test_convergence_script_model_a(tmp_path):
    conv = load(ROOT / "paper" / "convergence.py")
    conv.run("shell", 3, tmp_path)
    text = (tmp_path / "convergence_shell.md").read_text()
    assert "| 401 | 81 |" in text
    import csv

    rows = list(csv.DictReader(open(tmp_path / "convergence_shell.csv")))
    vals = [float(r["max_abs_u2"]) for r in rows]
    # monotone convergence towards the stored 801-grid value 1.685937e-4 (paper/out)
    assert vals[0] < vals[1] < vals[2] < 1.685937e-4
    assert abs(vals[2] - 1.685937e-4) < 3e-4 * 1.685937e-4


def test_eps_path_script(tmp_path):
    eps = load(ROOT / "paper" / "eps_path.py")
    eps.main(["--N2", "41", "--out", str(tmp_path)])
    lines = (tmp_path / "eps_path.md").read_text().splitlines()
    rows = [line.split("|") for line in lines if line.startswith("| 1e-")]
    assert len(rows) == 16                               # eps = 1e-3 ... 1e-10, two tables
    assert sum(line.startswith("| Coulomb (exact) |") for line in lines) == 2
    # the paper's case: the difference to the exact Coulomb solution falls with eps
    err_u2 = [float(r[8]) for r in rows[:8]]
    assert all(b < a for a, b in zip(err_u2, err_u2[1:])) and err_u2[-1] < 1e-6


def test_benchmark_functions_run_on_a_tiny_grid():
    bench = load(ROOT / "benchmarks" / "run.py")
    r = bench.measure_size(41, 1, "AB")
    assert r["A_factorisations"] == 1 and r["model_A"] > 0 and r["B_iterations"] >= 1
    assert r["floor"] > 0 and r["A_ratio"] > 0
