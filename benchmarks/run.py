"""Timing and scaling tables for shellfriction (run on demand: ``make bench``; never in tests).

Every measurement is the median of several runs, and every solve time is printed beside a
baseline measured in the same process (its ratio): the *floor*, one sparse factorisation + solve
of the same Model A matrix. Each grid size runs in a fresh subprocess so that its peak memory
(ru_maxrss) is its own. Results go to stdout (a table) and to benchmarks/out/*.csv.

    python benchmarks/run.py [--sizes 125,250,500,1000] [--repeat 3] [--only A,B,jacobi,sweep]
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

OUT = Path(__file__).resolve().parent / "out"


def n3_for(N2: int) -> int:
    """N3 for (roughly) square cells: the default semi-ellipse has arc length 2π m over depth
    1 m, so Δs = 2π/(N2-1) ≈ 1.26 Δx³ with N3 = (N2 - 1)/5 + 1."""
    return (N2 - 1) // 5 + 1


def median(xs):
    xs = sorted(xs)
    n = len(xs)
    return xs[n // 2] if n % 2 else 0.5 * (xs[n // 2 - 1] + xs[n // 2])


# ------------------------------------------------------------------ one size, in a subprocess
def measure_size(N2: int, repeat: int, what: str) -> dict:
    import resource

    import numpy as np
    import scipy.sparse as sp
    import scipy.sparse.linalg as spl

    from shellfriction import Case
    from shellfriction import shell_model
    from shellfriction.solvers.linear import factorize

    case = Case(N2=N2, N3=n3_for(N2), N3_body=max(5, n3_for(N2) // 5 + 1))
    out = dict(N2=N2, N3=case.N3, N3_body=case.N3_body)
    sys_ = shell_model.assemble(case)
    out["n_dofs_A"] = int(sys_.K.shape[0])
    floor_mmd, floor_nd, tA, tAs, itA = [], [], [], [], []
    for _ in range(repeat):
        t = time.perf_counter()
        F = factorize(sys_.K, "superlu")
        F.solve(sys_.f)
        floor_mmd.append(time.perf_counter() - t)
        del F
        t = time.perf_counter()
        F = factorize(sys_.K, "superlu", schur=sys_.contact, structure=sys_.structure())
        F.solve(sys_.f)
        floor_nd.append(time.perf_counter() - t)
        del F
        if "A" in what:
            t = time.perf_counter()
            r = shell_model.solve(case)
            tA.append(time.perf_counter() - t)
            tAs.append(r.solver.timings["total"])       # without assembly
            itA.append(r.solver.iterations)
    out.update(floor_mmd=median(floor_mmd), floor_nd=median(floor_nd))
    out["floor"] = min(out["floor_mmd"], out["floor_nd"])
    if tA:
        out.update(model_A=median(tA), model_A_solver=median(tAs),
                   A_iterations=int(median(itA)), A_factorisations=1,
                   A_ratio=median(tAs) / out["floor"])
    if "B" in what:
        from shellfriction import two_body

        tB, itB, floorB = [], [], []
        for _ in range(repeat):
            t = time.perf_counter()
            r = two_body.solve(case)
            tB.append(time.perf_counter() - t - r.solver.timings.get("assembly", 0.0))
            itB.append(r.solver.iterations)
            sysB = two_body.assemble(case)
            # the floor of Model B: one LU (the Newton step's solver) of its Jacobian
            J = sysB.jacobian_y(np.zeros(sysB.n), case.epsilon)
            t = time.perf_counter()
            spl.splu(sp.csc_matrix(J), permc_spec="COLAMD").solve(np.ones(J.shape[0]))
            floorB.append(time.perf_counter() - t)
        out.update(model_B=median(tB), B_iterations=int(median(itB)))   # without assembly
        if floorB:
            out.update(floor_B=median(floorB), B_ratio=median(tB) / median(floorB))
    out["peak_rss_MB"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return out


# ------------------------------------------------------------------ the paper's method
def measure_jacobi(N2: int, budget_s: float = 20.0) -> dict:
    """Damped Jacobi (ω = 2/3, the paper's iterative method; undamped Jacobi diverges here) on
    the Model A bonded system K u = f, run for a fixed time budget: its measured asymptotic
    rate ρ per sweep, and the projected time to reach the error of the direct solution
    (relative 1e-10 of the converged field)."""
    import numpy as np
    import scipy.sparse as sp

    from shellfriction import Case
    from shellfriction import shell_model
    from shellfriction.solvers.linear import factorize

    case = Case(N2=N2, N3=n3_for(N2))
    sys_ = shell_model.assemble(case)
    K, f = sys_.K.tocsr(), sys_.f
    u_star = factorize(K, "superlu").solve(f)
    Dinv = sp.diags(1.0 / K.diagonal())
    u = np.zeros_like(f)
    omega = 2.0 / 3.0
    errs, t0, k = [], time.perf_counter(), 0
    scale = np.abs(u_star).max()
    while time.perf_counter() - t0 < budget_s:
        for _ in range(200):
            u += omega * (Dinv @ (f - K @ u))
        k += 200
        errs.append((k, np.abs(u - u_star).max() / scale))
    t_iter = (time.perf_counter() - t0) / k
    (k1, e1), (k2, e2) = errs[len(errs) // 2], errs[-1]
    rate = (e2 / e1) ** (1.0 / (k2 - k1)) if e2 < e1 else 1.0
    target = 1e-10
    n_needed = k2 + np.log(target / e2) / np.log(rate) if rate < 1 else float("inf")
    t_direct = []
    for _ in range(3):
        t = time.perf_counter()
        shell_model.solve(case)
        t_direct.append(time.perf_counter() - t)
    return dict(N2=N2, N3=case.N3, sweeps=k, seconds_per_sweep=t_iter, rate=rate,
                error_after_budget=e2, projected_sweeps=n_needed,
                projected_seconds=n_needed * t_iter, model_A_seconds=median(t_direct),
                speedup=n_needed * t_iter / median(t_direct))


def measure_sweep(workers: int, quick: bool) -> dict:
    """The full Figs. 6–11 study (all six sweeps, task "compare"), serial and parallel."""
    import tempfile

    from shellfriction import Case
    from shellfriction.paper import DEFAULT_GRID, QUICK_GRID
    from shellfriction.sweep import paper_sweeps, sweep_many

    base = Case(**(QUICK_GRID if quick else DEFAULT_GRID))
    lists = paper_sweeps(base)
    n = sum(len(v) for v in lists.values())
    res = {}
    for w in (1, workers):
        with tempfile.TemporaryDirectory() as d:
            t = time.perf_counter()
            sweep_many(base, lists, task="compare", out=d, workers=w, progress=False,
                       resume=False)
            res[w] = time.perf_counter() - t
    return dict(cases=n, grid=dict(base.to_dict()) and {k: getattr(base, k) for k in
                                                        ("N2", "N3", "N3_body")},
                serial_s=res[1], parallel_s=res[workers], workers=workers,
                speedup=res[1] / res[workers], efficiency=res[1] / res[workers] / workers)


def _sub(fn: str, *args) -> dict:
    code = (f"import json,sys; sys.path.insert(0, {str(Path(__file__).parent)!r}); "
            f"import run; print(json.dumps(run.{fn}(*{args!r})))")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    if p.returncode:
        return dict(error=p.stderr.strip().splitlines()[-1] if p.stderr else "failed")
    return json.loads(p.stdout.strip().splitlines()[-1])


def _write(name, rows):
    OUT.mkdir(exist_ok=True)
    keys = sorted({k for r in rows for k in r})
    with open(OUT / f"{name}.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, keys)
        w.writeheader()
        w.writerows(rows)


def _fit_exponent(rows, xkey, ykey):
    import numpy as np

    pts = [(r[xkey], r[ykey]) for r in rows if ykey in r and r.get(ykey)]
    if len(pts) < 2:
        return float("nan")
    x, y = np.log([p[0] for p in pts]), np.log([p[1] for p in pts])
    return float(np.polyfit(x, y, 1)[0])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="125,250,500,1000")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--only", default="A,B,jacobi,sweep")
    ap.add_argument("--jacobi-budget", type=float, default=20.0)
    ap.add_argument("--quick-sweep", action="store_true")
    ns = ap.parse_args(argv)
    what = ns.only.split(",")
    print(f"# machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"Python {platform.python_version()}, {time.strftime('%Y-%m-%d %H:%M')}")
    rows = []
    if "A" in what or "B" in what:
        print("A s = Model A solver time (factorisation + Schur + dense QP + recovery), without "
              "assembly; A tot = with assembly")
        print(f"{'N2':>6} {'N3':>5} {'dofs':>8} {'floor s':>8} {'A s':>7} {'A tot':>7} {'A/floor':>7} "
              f"{'A it':>5} {'B s':>7} {'B it':>5} {'B/floorB':>8} {'RSS MB':>7}")
        for N2 in [int(s) for s in ns.sizes.split(",")]:
            r = _sub("measure_size", N2, ns.repeat, "".join(w for w in what if w in "AB"))
            rows.append(r)
            if "error" in r:
                print(f"{N2:>6} error: {r['error']}")
                continue
            print(f"{r['N2']:>6} {r['N3']:>5} {r['n_dofs_A']:>8} {r['floor']:>8.3f} "
                  f"{r.get('model_A_solver', float('nan')):>7.3f} {r.get('model_A', float('nan')):>7.3f} "
                  f"{r.get('A_ratio', float('nan')):>7.2f} "
                  f"{r.get('A_iterations', 0):>5} {r.get('model_B', float('nan')):>7.3f} "
                  f"{r.get('B_iterations', 0):>5} {r.get('B_ratio', float('nan')):>8.2f} "
                  f"{r['peak_rss_MB']:>7.0f}", flush=True)
        _write("sizes", rows)
        for key in ("floor", "model_A", "model_B"):
            print(f"growth exponent of {key} with the number of unknowns: "
                  f"{_fit_exponent(rows, 'n_dofs_A', key):.2f}")
    if "jacobi" in what:
        j = _sub("measure_jacobi", 251, ns.jacobi_budget)
        _write("jacobi", [j])
        print(json.dumps(j, indent=1))
    if "sweep" in what:
        s = measure_sweep(2, ns.quick_sweep)
        _write("sweep", [s])
        print(json.dumps(s, indent=1))


if __name__ == "__main__":
    main()
