"""Timing and scaling tables for shellfriction (run on demand: ``make bench``; never in tests).

Every solve time is printed beside a baseline measured in the same process (its ratio), as the
median of ``--repeat`` interleaved runs (one run where a single one takes longer than
``--single-above`` seconds; the table says so). Each size / case runs in a fresh subprocess, so
that its peak memory (ru_maxrss) is its own; the load average of the machine is printed with
every part (the machine may be shared: trust the ratios more than the seconds).

Parts (``--only``, comma-separated; default all):

* ``3d``    -- 3D Model A (``shellfriction.solve(Case(dim=3, ...), model="shell")``, wall time
  of the whole call) against one SuperLU factorisation of a 3D Q1 elasticity matrix with the
  same node counts, assembled with scikit-fem (:func:`reference_matrix`), measured in the same
  process; where the fit of the smaller sizes projects SuperLU above ``--superlu-limit``
  seconds it is not run and the projection is printed instead. The split of Model A's time,
  its peak memory, and the growth exponents of both with N1 N2 N3.
* ``B``     -- Model B against Model A on the same grid and case (:data:`HARD_CASES`: the fully
  sliding case, the end points of the paper's six sweep ranges, N2 = 1000, Model B in 3D),
  with where Model B's time goes (its own timings and a cProfile of one extra run).
* ``2d``    -- 2D Model A against one factorisation of its own matrix ("floor"), and Model B.
* ``jacobi``-- the paper's damped Jacobi iteration against the direct Model A solve.
* ``study`` -- the full Figs. 6-11 study at scale (benchmarks/study.py): serial, 2 processes,
  and a Dask LocalCluster through the user's path.

    python benchmarks/run.py [--only 3d,B,2d,jacobi,study] [--repeat 3] [--quick]

Results go to stdout (tables; benchmarks/results.txt is a committed copy) and to
benchmarks/out/*.csv.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

HERE = Path(__file__).resolve().parent
OUT = HERE / "out"
ROOT = HERE.parent

#: the issue's targets
TARGET_A_OVER_SUPERLU = 3.0         # 3D Model A / one SuperLU factorisation, 17 x 65 x 17
TARGET_B_OVER_A = 4.0               # Model B / Model A, same grid and case (2D and 3D)
TARGET_B_OVER_A_3D = 1.2            # issue 23: Model B / Model A in 3D, 17 x 65 x 17 x 5
#: issue 23: 3D Model A at the largest size, whole call (s) and peak RSS (MB)
LARGEST_3D, TARGET_LARGEST_S, TARGET_LARGEST_MB = "33x129x33", 200.0, 10240.0
CHECK_3D = "17x65x17"
#: the fully sliding case of the issue (Model B's tied predictor fails there)
SLIDING = dict(b=1.8, E=2000.0, nu=0.2, h=0.2, nu_F=0.3, nu_bar=0.45, tau_max=1.5)
SIZES_3D = "9x33x9,11x41x11,13x49x13,15x57x15,17x65x17,21x81x21,25x97x25,33x129x33"
QUICK_SIZES_3D = "9x33x9,11x41x11,13x49x13,17x65x17"


# ============================================================================== helpers
def median(xs):
    xs = sorted(xs)
    n = len(xs)
    return xs[n // 2] if n % 2 else 0.5 * (xs[n // 2 - 1] + xs[n // 2])


def n3_for(N2: int) -> int:
    """N3 for (roughly) square cells in 2D: the default semi-ellipse has arc length ~2 pi m over
    the depth 1 m, so ds = 2 pi/(N2-1) ~ 1.26 dx3 with N3 = (N2 - 1)/5 + 1."""
    return (N2 - 1) // 5 + 1


def rss_mb() -> float:
    import resource
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0     # Linux: KiB


def load() -> str:
    a = os.getloadavg()
    return f"{a[0]:.1f} {a[1]:.1f} {a[2]:.1f}"


def machine_line() -> str:
    try:
        head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"],
                              capture_output=True, text=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(ROOT), "status", "--porcelain", "src"],
                               capture_output=True, text=True).stdout.splitlines()
    except OSError:
        head, dirty = "?", []
    mod = f", {len(dirty)} modified files in src/" if dirty else ""
    return (f"# {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, "
            f"BLAS threads {os.environ.get('OPENBLAS_NUM_THREADS')} at start, in the solves "
            f"SHELLFRICTION_BLAS_THREADS={os.environ.get('SHELLFRICTION_BLAS_THREADS', 'auto')}, "
            f"{time.strftime('%Y-%m-%d %H:%M')}, commit {head}{mod}; load average {load()}")


def dims_of(s: str) -> tuple:
    return tuple(int(v) for v in s.split("x"))


def fit_power(xs, ys):
    """(p, c) of the least-squares fit y = c x^p in log-log (nan with fewer than 2 points)."""
    import numpy as np
    pts = [(x, y) for x, y in zip(xs, ys) if x and y and y > 0]
    if len(pts) < 2:
        return float("nan"), float("nan")
    p, lc = np.polyfit(np.log([a for a, _ in pts]), np.log([b for _, b in pts]), 1)
    return float(p), float(math.exp(lc))


def profile_call(fn, top: int = 8) -> dict:
    """cProfile of one call of ``fn``: total seconds, the ``top`` functions by own time
    (tottime: time in the function itself, LAPACK / BLAS calls included where they are not
    separate Python-visible calls) and the own time summed per source file."""
    import cProfile
    import pstats

    pr = cProfile.Profile()
    t0 = time.perf_counter()
    pr.enable()
    try:
        fn()
    except Exception as exc:                      # noqa: BLE001 - a failing run is profiled too
        err = f"{type(exc).__name__}"
    else:
        err = None
    pr.disable()
    total = time.perf_counter() - t0
    st = pstats.Stats(pr).stats

    def short(path):
        p = path.replace("\\", "/")
        for key in ("shellfriction/", "site-packages/", "lib/python3"):
            if key in p:
                return p.split(key, 1)[1] if key != "shellfriction/" else "sf/" + p.split(key, 1)[1]
        return p

    rows = sorted(st.items(), key=lambda kv: -kv[1][2])[:top]
    funcs = [(f"{short(f)}:{ln}({fn_})" if f != "~" else fn_, round(v[2], 3), round(v[3], 3))
             for (f, ln, fn_), v in rows]
    files = {}
    for (f, _, fn_), v in st.items():
        k = short(f) if f != "~" else fn_
        files[k] = files.get(k, 0.0) + v[2]
    by_file = sorted(files.items(), key=lambda kv: -kv[1])[:6]
    phases = sorted(((f"{short(f)}:{ln}({fn_})", v[3]) for (f, ln, fn_), v in st.items()
                     if "shellfriction/" in f.replace("\\", "/") and v[3] < 0.98 * total),
                    key=lambda kv: -kv[1])[:top]
    return dict(seconds=total, error=err, top=funcs,
                by_file=[(k, round(v, 3)) for k, v in by_file],
                phases=[(k, round(v, 3)) for k, v in phases])


def _sub(fn: str, *args, timeout: float | None = None) -> dict:
    """Run ``run.<fn>(*args)`` in a fresh interpreter; its last stdout line is the JSON result."""
    code = (f"import json,sys; sys.path.insert(0, {str(HERE)!r}); "
            f"import run; print(json.dumps(run.{fn}(*{args!r})))")
    try:
        p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           timeout=timeout)
    except subprocess.TimeoutExpired:
        return dict(error=f"timed out after {timeout:.0f} s")
    if p.returncode:
        last = p.stderr.strip().splitlines()[-1] if p.stderr.strip() else ""
        why = "killed by signal %d (out of memory?)" % -p.returncode if p.returncode < 0 else last
        return dict(error=why or f"exit status {p.returncode}")
    return json.loads(p.stdout.strip().splitlines()[-1])


def _write(name, rows):
    OUT.mkdir(exist_ok=True)
    keys = sorted({k for r in rows for k, v in r.items() if not isinstance(v, (list, dict))})
    with open(OUT / f"{name}.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, keys, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)


def _f(x, fmt="{:.3g}", missing="-"):
    return missing if x is None or (isinstance(x, float) and math.isnan(x)) else fmt.format(x)


# ================================================================ 3D: Model A against SuperLU
def reference_matrix(N1: int, N2: int, N3: int):
    """The SuperLU reference: Q1 linear elasticity (scikit-fem: ``MeshHex.init_tensor`` over
    N1 x N2 x N3 nodes of Model A's parameter box x1 in [-l/2, l/2], x2 in [-pi/2, pi/2],
    x3 in [-L, 0] of the default 3D case, ``ElementVector(ElementHex1())``,
    ``linear_elasticity`` with the foundation's E_bar, nu_bar), the bottom face x3 = -L clamped;
    CSC, 3 N1 N2 (N3 - 1) unknowns. (The factorisation's cost depends on the sparsity pattern
    only: symmetric mode, no pivoting.)"""
    import numpy as np
    import skfem
    from skfem.models.elasticity import lame_parameters, linear_elasticity

    from shellfriction import Case

    c = Case(dim=3, N1=N1, N2=N2, N3=N3)
    ell, L = float(c.length), float(c.L)
    m = skfem.MeshHex.init_tensor(np.linspace(-ell / 2, ell / 2, N1),
                                  np.linspace(-np.pi / 2, np.pi / 2, N2), np.linspace(-L, 0, N3))
    basis = skfem.Basis(m, skfem.ElementVector(skfem.ElementHex1()))
    K = skfem.asm(linear_elasticity(*lame_parameters(float(c.E_bar), float(c.nu_bar))), basis)
    fixed = basis.get_dofs(lambda x: np.isclose(x[2], -L)).all()
    free = np.setdiff1d(np.arange(K.shape[0]), fixed)
    return K[free][:, free].tocsc()


def superlu_factorise(K):
    """(seconds, fill nnz(L) + nnz(U)) of scipy's SuperLU as the issue's check calls it."""
    import scipy.sparse.linalg as spl

    t = time.perf_counter()
    lu = spl.splu(K, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                  options=dict(SymmetricMode=True))
    dt = time.perf_counter() - t
    fill = int(lu.nnz)
    del lu
    return dt, fill


def _warm_up(dim: int) -> None:
    """Load every module and code path on a tiny grid so that no first-call cost is timed."""
    from shellfriction import Case, solve

    small = Case(dim=3, N1=5, N2=9, N3=5, N3_body=3) if dim == 3 else Case(N2=21, N3=7, N3_body=3)
    for model in ("shell", "two-body"):
        try:
            solve(small, model=model)
        except Exception:                          # noqa: BLE001 - warm-up only
            pass


def measure_3d(size: str, repeat: int, with_superlu: bool, single_above: float,
               profile: bool) -> dict:
    """One 3D size in this process: Model A (the whole ``shellfriction.solve`` call) and SuperLU
    interleaved, medians; Model A's split and peak memory."""
    from shellfriction import Case, solve
    from shellfriction.errors import ResourceError

    N1, N2, N3 = dims_of(size)
    _warm_up(3)
    from shellfriction.models.memory import estimate_memory

    case = Case(dim=3, N1=N1, N2=N2, N3=N3)
    out = dict(size=size, nodes=N1 * N2 * N3, rss_start_MB=rss_mb(), load_start=load(),
               estimate_MB=estimate_memory(case, "shell").bytes / 2**20)
    A, LU, K = [], [], None
    for r in range(repeat):
        if r == 0 or A[0]["wall"] <= single_above:
            t = time.perf_counter()
            try:
                res = solve(case, model="shell")
            except ResourceError as exc:
                out["A_error"] = f"ResourceError: {exc}"
                break
            wall = time.perf_counter() - t
            tm = res.solver.timings
            A.append(dict(wall=wall, assembly=tm["assembly"], factorisation=tm["factorisation"],
                          cone=tm["cone"],
                          rest=wall - tm["assembly"] - tm["factorisation"] - tm["cone"]))
            if r == 0:
                out.update(rss_A_MB=rss_mb(), n_dofs_A=res.extra["n_dofs"],
                           threads=res.extra.get("blas_threads"),
                           n_cones=res.extra["n_cones"], states=res.extra["states"],
                           A_iterations=res.solver.iterations, A_method=res.solver.method,
                           linear_solver=res.solver.linear_solver,
                           kkt_max=max(res.solver.kkt.values()))
            del res
        if with_superlu and (r == 0 or LU[0] <= single_above):
            if K is None:
                K = reference_matrix(N1, N2, N3)
                out["n_dofs_ref"] = int(K.shape[0])
            dt, fill = superlu_factorise(K)
            LU.append(dt)
            out["superlu_fill"] = fill
            if r == 0:
                out["rss_after_superlu_MB"] = rss_mb()
    if A:
        for k in A[0]:
            out[f"A_{k}"] = median([a[k] for a in A])
        out["A_runs"] = len(A)
    if LU:
        out.update(superlu=median(LU), superlu_runs=len(LU))
        if A:
            out["ratio"] = out["A_wall"] / out["superlu"]
    if profile and A:
        out["profile_A"] = profile_call(lambda: solve(case, model="shell"))
    out["load_end"] = load()
    return out


def part_3d(ns) -> list:
    sizes = (QUICK_SIZES_3D if ns.quick else ns.sizes3d).split(",")
    print("\n## 3D Model A against one SuperLU factorisation (same node counts, same process)")
    print(machine_line())
    print("A = shellfriction.solve(Case(dim=3, N1, N2, N3), model='shell'), wall time of the "
          "whole call; its split: assembly | factorisation + Schur complement + condensed rhs | "
          "cone QP | rest (recovery, bonded solve, KKT check, result);")
    print("SuperLU = splu(K, permc_spec='MMD_AT_PLUS_A', diag_pivot_thresh=0, "
          "options=dict(SymmetricMode=True)) of the scikit-fem Q1 elasticity matrix "
          "(bottom clamped), factorisation only; 'proj' = projected from the fit of the "
          "measured sizes, not run.")
    print("RSS A = peak RSS of the process after Model A's first run (imports and warm-up "
          "included; the start of the process is given as RSS0); est. = the package's own "
          "estimate of the peak (resources.estimate_memory), which check_memory compares "
          "with the memory available; thr = the BLAS threads Model A ran with "
          "(result.extra['blas_threads']).")
    hdr = (f"| {'N1xN2xN3':>10} | {'dofs A':>7} | {'runs':>4} | {'A s':>7} | {'assembly':>8} | "
           f"{'fact+Schur':>10} | {'cone':>7} | {'rest':>6} | {'SuperLU s':>10} | "
           f"{'A/SuperLU':>9} | {'LU fill':>8} | {'RSS0':>5} | {'RSS A MB':>8} | {'est. MB':>7} | "
           f"{'thr':>3} | {'load':>13} |")
    print(hdr)
    print("|" + "|".join("-" * (len(c)) for c in hdr.split("|")[1:-1]) + "|")
    rows = []
    seeds = [dict(size=a, nodes=math.prod(dims_of(a)), superlu=float(b), superlu_runs=0)
             for a, b in (kv.split(":") for kv in ns.superlu_seed.split(",") if kv)]
    if seeds:
        print("SuperLU fit seeded with earlier measurements (size: seconds): "
              + ", ".join(f"{r['size']}: {r['superlu']:g}" for r in seeds))
    for size in sizes:
        meas = seeds + [r for r in rows if r.get("superlu") and r.get("superlu_runs")]
        p, c = fit_power([r["nodes"] for r in meas], [r["superlu"] for r in meas])
        nodes = math.prod(dims_of(size))
        projected = c * nodes ** p if len(meas) >= 3 else None
        run_lu = projected is None or projected <= ns.superlu_limit
        r = _sub("measure_3d", size, ns.repeat, run_lu, ns.single_above,
                 size == CHECK_3D and not ns.no_profile, timeout=ns.timeout)
        r.setdefault("size", size)
        r.setdefault("nodes", nodes)
        if not run_lu:
            r.update(superlu_projected=projected, superlu_fit=(p, c, len(meas)))
            if r.get("A_wall"):
                r["ratio_projected"] = r["A_wall"] / projected
        rows.append(r)
        if "error" in r or "A_wall" not in r:
            print(f"| {size:>10} | error: {r.get('error') or r.get('A_error')} |", flush=True)
            continue
        lu = (_f(r.get("superlu"), "{:.3g}") if run_lu else _f(projected, "{:.3g}") + " proj")
        ratio = r.get("ratio", r.get("ratio_projected"))
        print(f"| {size:>10} | {r['n_dofs_A']:>7} | {r['A_runs']}/{r.get('superlu_runs', 0):<2} | "
              f"{r['A_wall']:>7.3g} | {r['A_assembly']:>8.3g} | {r['A_factorisation']:>10.3g} | "
              f"{r['A_cone']:>7.3g} | {r['A_rest']:>6.3g} | {lu:>10} | "
              f"{_f(ratio, '{:.2f}') + ('' if run_lu else ' p'):>9} | "
              f"{_f(r.get('superlu_fill'), '{:.2e}'):>8} | {r['rss_start_MB']:>5.0f} | "
              f"{r['rss_A_MB']:>8.0f} | {r['estimate_MB']:>7.0f} | {_f(r.get('threads'), '{}'):>3} | "
              f"{r['load_start']:>13} |", flush=True)
    _write("model_a_3d", rows)
    ok = [r for r in rows if r.get("A_wall")]
    lu = sorted(seeds + [r for r in rows if r.get("superlu") and r.get("superlu_runs")],
                key=lambda r: r["nodes"])
    xs = [r["nodes"] for r in ok]
    print("\nGrowth with N1 N2 N3, least-squares exponent p of t = c (N1 N2 N3)^p:")
    big = [r for r in ok if r["nodes"] >= 13 * 49 * 13]
    for key, label in (("A_wall", "Model A total"), ("A_assembly", "  assembly"),
                       ("A_factorisation", "  factorisation + Schur"), ("A_cone", "  cone QP")):
        if not ok:
            break
        p, _ = fit_power(xs, [r[key] for r in ok])
        p2, _ = fit_power([r["nodes"] for r in big], [r[key] for r in big])
        print(f"  {label:<26} p = {p:.2f} over {len(ok)} sizes ({ok[0]['size']} .. "
              f"{ok[-1]['size']}); p = {p2:.2f} over the {len(big)} sizes >= 13x49x13")
    p, c = fit_power([r["nodes"] for r in lu], [r["superlu"] for r in lu])
    pf, _ = fit_power([r["nodes"] for r in lu], [r.get("superlu_fill") for r in lu])
    if lu:
        print(f"  {'SuperLU factorisation':<26} p = {p:.2f} over {len(lu)} measured sizes "
              f"({lu[0]['size']} .. {lu[-1]['size']}{', seeded' if seeds else ''}); "
              f"its fill nnz(L+U) p = {pf:.2f}")
    for r in rows:
        if r.get("profile_A"):
            _print_profile(f"Model A {r['size']}", r["profile_A"])
    return rows


def _print_profile(label, pr):
    print(f"\nprofile of one extra run, {label} ({pr['seconds']:.1f} s under cProfile"
          f"{'; it raised ' + pr['error'] if pr.get('error') else ''}): own time by function")
    for name, tt, ct in pr["top"]:
        print(f"    {tt:8.2f} s own, {ct:8.2f} s cumulative  {name}")
    print("  own time by file: " + "; ".join(f"{k} {v:.2f} s" for k, v in pr["by_file"]))
    print("  package functions by cumulative time (below 98 % of the run): "
          + "; ".join(f"{k} {v:.2f} s" for k, v in pr.get("phases", [])))


# ============================================================== Model B against Model A
def hard_cases(quick: bool = False) -> list:
    """(label, grid label, case dict) of the Model B / Model A comparison: the fully sliding case
    at 257 x 65 x 9 and 513 x 129 x 17, every end point of the paper's six sweep ranges
    (:func:`shellfriction.studies.sweep.paper_sweeps`) on 201 x 41 x 9, the paper case at N2 = 1000 and
    in 3D (17 x 65 x 17 x 5)."""
    from dataclasses import replace

    from shellfriction import Case
    from shellfriction.studies.sweep import paper_sweeps

    out = []
    grids = [(257, 65, 9)] if quick else [(257, 65, 9), (513, 129, 17)]
    for N2, N3, Nb in grids:
        out.append(("fully sliding", f"{N2}x{N3}x{Nb}",
                    replace(Case(N2=N2, N3=N3, N3_body=Nb), **SLIDING).to_dict()))
    base = Case(N2=201, N3=41, N3_body=9)
    for param, values in paper_sweeps(base).items():
        for v in ((min(values), max(values)) if not quick else (max(values),)):
            out.append((f"{param}={v:.4g}", "201x41x9", base.with_param(param, v).to_dict()))
    if not quick:
        out.append(("paper case", "1000x200x41", Case(N2=1000, N3=200, N3_body=41).to_dict()))
    out.append(("paper case 3D", "17x65x17x5" if not quick else "9x33x9x5",
                Case(dim=3, N1=17 if not quick else 9, N2=65 if not quick else 33,
                     N3=17 if not quick else 9, N3_body=5).to_dict()))
    return out


def measure_pair(case_dict: dict, repeat: int, single_above: float, profile: bool) -> dict:
    """Model A and Model B on one case in this process, interleaved, medians of the whole
    ``shellfriction.solve`` calls; Model B's split and, optionally, a cProfile of one more run."""
    from shellfriction import Case, solve
    from shellfriction.errors import ShellFrictionError

    case = Case.from_dict(case_dict)
    _warm_up(int(case.dim))
    A, B, out = [], [], dict(load_start=load())
    for r in range(repeat):
        if r == 0 or A[0] <= single_above:
            t = time.perf_counter()
            ra = solve(case, model="shell")
            A.append(time.perf_counter() - t)
            if r == 0:
                out.update(A_method=ra.solver.method, A_iterations=ra.solver.iterations,
                           A_timings=ra.solver.timings, n_dofs_A=ra.extra["n_dofs"])
            del ra
        if r == 0 or B[0]["wall"] <= single_above:
            t = time.perf_counter()
            try:
                rb = solve(case, model="two-body")
                status, msg = "converged", ""
            except ShellFrictionError as exc:
                rb, status, msg = getattr(exc, "result", None), "failed", str(exc)
            wall = time.perf_counter() - t
            tm = dict(rb.solver.timings) if rb is not None else {}
            B.append(dict(wall=wall, **{k: tm.get(k, float("nan")) for k in
                                        ("assembly", "factorisation", "newton")}))
            if r == 0:
                out.update(B_status=status, B_message=msg[:300],
                           B_method=rb.solver.method if rb is not None else "",
                           B_iterations=rb.solver.iterations if rb is not None else 0,
                           B_timing_keys=sorted(tm))
            del rb
    out["A_wall"] = median(A)
    out["A_runs"] = len(A)
    for k in B[0]:
        out[f"B_{k}"] = median([b[k] for b in B])
    out["B_runs"] = len(B)
    out["B_rest"] = out["B_wall"] - sum(out[f"B_{k}"] for k in ("assembly", "factorisation", "newton")
                                         if not math.isnan(out[f"B_{k}"]))
    out["ratio"] = out["B_wall"] / out["A_wall"]
    out["rss_MB"] = rss_mb()
    if profile:
        out["profile_B"] = profile_call(lambda: solve(case, model="two-body"))
    out["load_end"] = load()
    return out


def part_B(ns) -> list:
    print("\n## Model B against Model A, same grid and case (same process, interleaved)")
    print(machine_line())
    print("A, B = wall time of shellfriction.solve(case, model='shell' / 'two-body'); B's split "
          "from result.solver.timings: assembly (bodies, loads, stiffness matrices) | fact (the "
          "glued two-body system factorised once, its Schur complement on the interface jump) "
          "| newton (the "
          "interface solve: Newton, fixed point, dense steps) | rest (result); "
          f"target B/A <= {TARGET_B_OVER_A:g} (in 3D <= {TARGET_B_OVER_A_3D:g}).")
    hdr = (f"| {'case':<18} | {'grid':>12} | {'runs':>4} | {'A s':>6} | {'B s':>7} | "
           f"{'B/A':>6} | {'B fact':>7} | {'B newton':>8} | {'B rest':>6} | {'B it':>4} | "
           f"{'B method':<34} | {'RSS MB':>6} | {'load':>13} |")
    print(hdr)
    print("|" + "|".join("-" * (len(c)) for c in hdr.split("|")[1:-1]) + "|")
    rows = []
    for label, grid, cd in hard_cases(ns.quick):
        r = _sub("measure_pair", cd, ns.repeat, ns.single_above, not ns.no_profile,
                 timeout=ns.timeout)
        r.update(case=label, grid=grid)
        rows.append(r)
        if "error" in r:
            print(f"| {label:<18} | {grid:>12} | error: {r['error']} |", flush=True)
            continue
        flag = "" if r["B_status"] == "converged" else " FAILED"
        print(f"| {label:<18} | {grid:>12} | {r['A_runs']}/{r['B_runs']:<2} | "
              f"{r['A_wall']:>6.3g} | {r['B_wall']:>7.3g} | {r['ratio']:>6.2f} | "
              f"{r['B_factorisation']:>7.3g} | {r['B_newton']:>8.3g} | {r['B_rest']:>6.3g} | "
              f"{r['B_iterations']:>4} | {(r['B_method'] + flag)[:34]:<34} | {r['rss_MB']:>6.0f} | "
              f"{r['load_start']:>13} |", flush=True)
    _write("model_b_vs_a", rows)
    for r in rows:
        if r.get("B_status") == "failed":
            print(f"\n{r['case']} {r['grid']}: Model B failed: {r['B_message']}")
    for r in rows:
        if r.get("profile_B") and (r["ratio"] > 2 or r["case"].startswith(("fully", "paper"))):
            _print_profile(f"Model B, {r['case']} {r['grid']}", r["profile_B"])
    return rows


# ================================================================ 2D: Model A and its floor
def measure_size(N2: int, repeat: int, what: str) -> dict:
    """2D paper case on N2 x N3 (N3 = (N2-1)/5+1): the floor (one SuperLU factorisation + solve
    of Model A's matrix, plain MMD and the contact-last nested dissection with the Schur
    complement), Model A (``shell_model.solve``) and Model B (``two_body.solve``), medians."""
    from shellfriction import Case
    from shellfriction.models import model_a as shell_model
    from shellfriction.models.model_b import solver as two_body
    from shellfriction.solvers.linear.factorize import factorize

    case = Case(N2=N2, N3=n3_for(N2), N3_body=max(5, n3_for(N2) // 5 + 1))
    out = dict(N2=N2, N3=case.N3, N3_body=case.N3_body)
    sys_ = shell_model.assemble(case)
    out["n_dofs_A"] = int(sys_.K.shape[0])
    floor_mmd, floor_nd, tA, tAs, itA, tB, itB = [], [], [], [], [], [], []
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
            tAs.append(r.solver.timings["total"] - r.solver.timings["assembly"])
            itA.append(r.solver.iterations)
        if "B" in what:
            t = time.perf_counter()
            r = two_body.solve(case)
            tB.append(time.perf_counter() - t)
            itB.append(r.solver.iterations)
    out.update(floor_mmd=median(floor_mmd), floor_nd=median(floor_nd))
    out["floor"] = min(out["floor_mmd"], out["floor_nd"])
    if tA:
        out.update(model_A=median(tA), model_A_solver=median(tAs),
                   A_iterations=int(median(itA)), A_factorisations=1,
                   A_ratio=median(tAs) / out["floor"])
    if tB:
        out.update(model_B=median(tB), B_iterations=int(median(itB)))
        if tA:
            out["B_over_A"] = out["model_B"] / out["model_A"]
    out["peak_rss_MB"] = rss_mb()
    return out


def part_2d(ns) -> list:
    print("\n## 2D paper case: Model A against one factorisation of its own matrix (the floor)")
    print(machine_line())
    print("floor = SuperLU factorisation + solve of Model A's matrix (the faster of plain MMD "
          "and contact-last nested dissection with the Schur complement); A s = Model A without "
          "assembly, A tot = with; B tot = Model B, whole call")
    print(f"| {'N2':>5} | {'N3':>4} | {'dofs':>7} | {'floor s':>7} | {'A s':>6} | {'A tot':>6} | "
          f"{'A/floor':>7} | {'A it':>4} | {'B tot':>6} | {'B it':>4} | {'B/A':>5} | "
          f"{'RSS MB':>6} |")
    print("|" + "|".join(["---"] * 12) + "|")
    rows = []
    for N2 in [int(s) for s in ns.sizes2d.split(",")]:
        r = _sub("measure_size", N2, ns.repeat, "AB", timeout=ns.timeout)
        rows.append(r)
        if "error" in r:
            print(f"| {N2:>5} | error: {r['error']} |")
            continue
        print(f"| {r['N2']:>5} | {r['N3']:>4} | {r['n_dofs_A']:>7} | {r['floor']:>7.3f} | "
              f"{r['model_A_solver']:>6.3f} | {r['model_A']:>6.3f} | {r['A_ratio']:>7.2f} | "
              f"{r['A_iterations']:>4} | {r['model_B']:>6.3f} | {r['B_iterations']:>4} | "
              f"{r['B_over_A']:>5.2f} | {r['peak_rss_MB']:>6.0f} |", flush=True)
    _write("sizes_2d", rows)
    ok = [r for r in rows if "floor" in r]
    for key in ("floor", "model_A", "model_B"):
        p, _ = fit_power([r["n_dofs_A"] for r in ok], [r.get(key) for r in ok])
        print(f"growth exponent of {key} with the number of unknowns: {p:.2f}")
    return rows


# ============================================================== the paper's method (Jacobi)
def measure_jacobi(N2: int, budget_s: float = 20.0) -> dict:
    """Damped Jacobi (omega = 2/3, the paper's iterative method; undamped Jacobi diverges here)
    on the Model A bonded system K u = f, run for a fixed time budget: its measured asymptotic
    rate per sweep, and the projected time to reach the error of the direct solution
    (relative 1e-10 of the converged field)."""
    import numpy as np
    import scipy.sparse as sp

    from shellfriction import Case
    from shellfriction.models import model_a as shell_model
    from shellfriction.solvers.linear.factorize import factorize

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


def part_jacobi(ns) -> dict:
    print("\n## Jacobi baseline (the paper's method), N2 = 251")
    print(machine_line())
    j = _sub("measure_jacobi", 251, ns.jacobi_budget, timeout=ns.timeout)
    _write("jacobi", [j])
    print(json.dumps(j, indent=1))
    return j


# ============================================================================== summary
def summary(res: dict) -> None:
    print("\n## Targets of the issue (this run)")
    for r in res.get("3d", []):
        if r.get("size") == CHECK_3D and r.get("ratio"):
            ok = r["ratio"] <= TARGET_A_OVER_SUPERLU
            print(f"3D Model A / SuperLU factorisation at {CHECK_3D}: {r['A_wall']:.3g} s / "
                  f"{r['superlu']:.3g} s = {r['ratio']:.2f} (target <= "
                  f"{TARGET_A_OVER_SUPERLU:g}): {'met' if ok else 'MISSED'}")
    for r in res.get("3d", []):
        if r.get("size") == LARGEST_3D and r.get("A_wall"):
            ok = r["A_wall"] <= TARGET_LARGEST_S and r["rss_A_MB"] <= TARGET_LARGEST_MB
            print(f"3D Model A at {LARGEST_3D}: {r['A_wall']:.0f} s with "
                  f"{r.get('threads')} BLAS threads, peak RSS "
                  f"{r['rss_A_MB']:.0f} MB (target <= {TARGET_LARGEST_S:g} s and "
                  f"<= {TARGET_LARGEST_MB:g} MB): {'met' if ok else 'MISSED'}")
    b = [r for r in res.get("B", []) if "ratio" in r]
    for r in b:
        target = TARGET_B_OVER_A_3D if r["grid"].count("x") == 3 else TARGET_B_OVER_A
        ok = r["ratio"] <= target and r["B_status"] == "converged"
        print(f"Model B / Model A, {r['case']} {r['grid']}: {r['ratio']:.2f} (target <= "
              f"{target:g}{'' if r['B_status'] == 'converged' else ', B failed'}): "
              f"{'met' if ok else 'MISSED'}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default="3d,B,2d,jacobi,study")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="smaller sizes and fewer cases")
    ap.add_argument("--sizes3d", default=SIZES_3D)
    ap.add_argument("--sizes2d", default="125,250,500")
    ap.add_argument("--superlu-limit", type=float, default=200.0,
                    help="run SuperLU only where the fit projects at most this many seconds")
    ap.add_argument("--superlu-seed", default="",
                    help="earlier SuperLU measurements for the fit, e.g. 9x33x9:0.4,13x49x13:7.4")
    ap.add_argument("--single-above", type=float, default=150.0,
                    help="run once (not --repeat times) where one run takes longer")
    ap.add_argument("--timeout", type=float, default=4 * 3600.0, help="per subprocess, s")
    ap.add_argument("--no-profile", action="store_true")
    ap.add_argument("--jacobi-budget", type=float, default=20.0)
    ap.add_argument("--study-args", default="", help="arguments passed to benchmarks/study.py")
    ns = ap.parse_args(argv)
    what = ns.only.split(",")
    print(machine_line())
    res = {}
    if "3d" in what:
        res["3d"] = part_3d(ns)
    if "B" in what:
        res["B"] = part_B(ns)
    if "2d" in what:
        res["2d"] = part_2d(ns)
    if "jacobi" in what:
        res["jacobi"] = part_jacobi(ns)
    summary(res)
    if "study" in what:
        sys.stdout.flush()
        args = ns.study_args.split() + (["--quick"] if ns.quick else [])
        subprocess.run([sys.executable, str(HERE / "study.py"), *args], check=False)


if __name__ == "__main__":
    main()
