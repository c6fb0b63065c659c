"""The paper and benchmark scripts run (quickly, on coarse grids) and reproduce stored numbers
of this code's own converged runs (paper/out/convergence_*.md), so none of them can rot."""

from pathlib import Path

import pytest

from helpers import load_script as load

ROOT = Path(__file__).resolve().parents[1]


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
    assert r["floor"] > 0 and r["A_ratio"] > 0 and r["B_over_A"] > 0


def test_benchmark_3d_reference_and_split():
    import numpy as np

    bench = load(ROOT / "benchmarks" / "run.py")
    # the SuperLU reference has exactly Model A's unknowns (bottom face clamped) and is SPD
    K = bench.reference_matrix(5, 9, 5)
    assert K.shape == (3 * 5 * 9 * 4,) * 2
    assert abs(K - K.T).max() <= 1e-12 * abs(K).max()
    assert np.linalg.eigvalsh(K.toarray()).min() > 0
    r = bench.measure_3d("5x9x5", 1, True, 150.0, False)
    assert r["n_dofs_A"] == r["n_dofs_ref"] == K.shape[0]
    assert r["A_runs"] == r["superlu_runs"] == 1 and r["superlu_fill"] > K.nnz // 2
    parts = r["A_assembly"] + r["A_factorisation"] + r["A_cone"]
    assert 0 < parts <= r["A_wall"] and r["A_rest"] >= 0
    assert r["ratio"] == r["A_wall"] / r["superlu"]
    p, c = bench.fit_power([1, 2, 4, 8], [3.0, 3.0 * 2 ** 1.5, 3.0 * 4 ** 1.5, 3.0 * 8 ** 1.5])
    assert abs(p - 1.5) < 1e-12 and abs(c - 3.0) < 1e-12


def test_benchmark_hard_cases_and_pair():
    from shellfriction import Case
    from shellfriction.studies.sweep import paper_sweeps

    bench = load(ROOT / "benchmarks" / "run.py")
    cases = bench.hard_cases()
    base = Case(N2=201, N3=41, N3_body=9)
    ends = {(p, v) for p, vs in paper_sweeps(base).items() for v in (min(vs), max(vs))}
    assert len([c for c in cases if c[1] == "201x41x9"]) == len(ends) == 12
    sliding = [Case.from_dict(d) for label, _, d in cases if label == "fully sliding"]
    assert [(c.N2, c.N3, c.N3_body) for c in sliding] == [(257, 65, 9), (513, 129, 17)]
    assert all(getattr(c, k) == v for c in sliding for k, v in bench.SLIDING.items())
    r = bench.measure_pair(Case(N2=31, N3=9, N3_body=5).to_dict(), 1, 150.0, True)
    assert r["B_status"] == "converged" and r["ratio"] == r["B_wall"] / r["A_wall"]
    assert r["B_factorisation"] > 0 and r["B_newton"] > 0 and r["profile_B"]["top"]


def test_study_runs_through_the_dask_address_and_the_cli(tmp_path):
    pytest.importorskip("distributed")
    study = load(ROOT / "benchmarks" / "study.py")
    rep = study.run_study("21x7x3", workers=2, sweeps=["delta_tau"], values_per_sweep=2,
                          dask_workers=1, tmp=tmp_path, verbose=False)
    assert rep["n_cases"] == 2 and rep["serial"]["n_ok"] == rep["pool"]["n_ok"] == 2
    d, c = rep["dask"], rep["cli"]
    assert d["n_ok"] == 2 and d["on_cluster"] and d["pids"] == d["worker_pids"]
    assert d["executors"] == [f"distributed.Client({d['address']})"]
    assert c["returncode"] == 0 and c["n_ok"] == 2 and c["on_cluster"]
    assert rep["pool"]["max_diff_vs_serial"] == d["max_diff_vs_pool"] == 0.0
    assert c["max_diff_vs_pool"] == 0.0
