"""Peak memory of a solve against shellfriction's estimate (the calibration of
:mod:`shellfriction.models.memory`; run on demand, never in tests).

Each case is solved with the default options in a fresh process, and its peak resident memory
is ``getrusage(RUSAGE_CHILDREN).ru_maxrss`` of that process read by its parent (the method of
``tests/test_resources.py``). The table prints the peak, the estimate and their ratio; with
``--fit MODEL,DIM`` it also prints the non-negative least-squares coefficients (on the relative
error) of that estimator's fitted terms, for the rows of that model and dimension.

    python benchmarks/memory_calibration.py [--only shell3,two-body3,shell2,two-body2]
        [--fit shell,3] [--rows EARLIER_OUTPUT.txt ...]

``--rows`` reads the table lines of earlier runs (of this script) into the fit beside the new
measurements, so that one large case need not be measured again.

benchmarks/memory_calibration.txt is a committed copy of its output.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

import numpy as np

ENV = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")

#: the calibration grids, by group
GRIDS = {
    "shell2": [dict(N2=101, N3=21), dict(N2=201, N3=41), dict(N2=41, N3=201),
               dict(N2=401, N3=5), dict(N2=401, N3=81), dict(N2=801, N3=161),
               dict(N2=2001, N3=5)],
    "two-body2": [dict(N2=101, N3=21), dict(N2=201, N3=41), dict(N2=101, N3=21, N3_body=17),
                  dict(N2=401, N3=81), dict(N2=801, N3=161), dict(N2=2001, N3=5)],
    "shell3": [dict(N1=N1, N2=N2, N3=N3) for N1, N2, N3 in
               [(9, 21, 7), (9, 33, 9), (9, 41, 9), (17, 21, 7), (17, 41, 9), (33, 21, 7),
                (13, 49, 13), (25, 41, 9), (17, 65, 17), (21, 81, 21), (25, 97, 25)]],
    "two-body3": [dict(N1=N1, N2=N2, N3=N3, N3_body=Nb) for N1, N2, N3, Nb in
                  [(9, 21, 7, 3), (9, 33, 9, 5), (9, 33, 9, 9), (17, 41, 9, 3),
                   (13, 49, 13, 5), (17, 65, 17, 5), (21, 81, 21, 5)]],
    # the README's largest 3D size (about 5 minutes and 12 GB)
    "shell3-large": [dict(N1=33, N2=129, N3=33)],
}


def measured_peak(model: str, grid: dict, timeout: float | None = None) -> int:
    """Peak RSS (bytes) of a fresh process solving one case with the default options (also
    what tests/test_resources.py re-measures)."""
    inner = ("import scipy.sparse.linalg, scipy.linalg\n"
             "from shellfriction import Case, api\n"
             f"api.solve(Case(**{grid!r}), model={model!r}, check_memory=False)\n")
    outer = ("import resource, subprocess, sys\n"
             f"p = subprocess.run([sys.executable, '-W', 'ignore', '-c', {inner!r}])\n"
             "assert p.returncode == 0\n"
             "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024)\n")
    p = subprocess.run([sys.executable, "-c", outer], env=ENV, capture_output=True, text=True,
                       timeout=timeout)
    if p.returncode != 0:
        raise RuntimeError(p.stderr.strip()[-400:])
    return int(p.stdout.strip().splitlines()[-1])


def grid_text(grid: dict) -> str:
    keys = [k for k in ("N1", "N2", "N3", "N3_body") if k in grid]
    return " x ".join(str(grid[k]) for k in keys)


def read_rows(path) -> list[dict]:
    """The table lines of an earlier output of this script, as rows (peaks in whole MiB)."""
    from shellfriction.models.memory import MiB

    rows = []
    for line in open(path, encoding="utf-8"):
        parts = line.split("(")[0].split()
        if len(parts) < 5 or parts[0] not in ("shell", "two-body"):
            continue
        dim = 3 if parts[1] == "3D" else 2
        numbers = [p for p in parts[1 + (dim == 3):] if p != "x"]
        sizes, peak = numbers[:-3], float(numbers[-3])
        keys = ("N1", "N2", "N3", "N3_body") if dim == 3 else ("N2", "N3", "N3_body")
        rows.append(dict(model=parts[0], dim=dim, grid=dict(zip(keys, map(int, sizes))),
                         peak=peak * MiB))
    return rows


def fit(rows, model: str, dim: int) -> None:
    """NNLS on the relative error of the estimate's fitted items (each item is linear in its
    coefficient; the counted items and the baseline are held fixed)."""
    from scipy.optimize import nnls

    from shellfriction import Case
    from shellfriction.models import memory as M

    fitted = ("assembly", "sparse factor fill", "dense Schur/condensed matrices",
              "dense Newton Jacobian")
    A, b = [], []
    for r in rows:
        if r["model"] != model or r["dim"] != dim:
            continue
        est = M.estimate_memory(Case(dim=dim, **r["grid"]), model)
        peak = r["peak"]
        fixed = est.baseline + sum(v for k, v in est.items.items() if k not in fitted)
        A.append([est.items.get(k, 0) / peak for k in fitted])
        b.append(1.0 - fixed / peak)
    if not A:
        print(f"no rows for {model} {dim}D")
        return
    A, b = np.array(A), np.array(b)
    keep = A.any(axis=0)
    x, _ = nnls(A[:, keep], b)
    scale = dict(zip(np.array(fitted)[keep], x))
    print(f"\nfit {model} {dim}D: each fitted item times")
    for k, v in scale.items():
        print(f"  {k}: {v:.4f}")
    ratio = A[:, keep] @ x + (1 - b)
    print(f"  estimate / peak after the fit: {ratio.min():.2f} to {ratio.max():.2f}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default="shell3,two-body3,shell2,two-body2")
    ap.add_argument("--fit", default="", help="MODEL,DIM: fit that estimator's coefficients")
    ap.add_argument("--rows", nargs="*", default=[], help="earlier outputs to fit beside")
    ns = ap.parse_args(argv)
    from shellfriction import Case
    from shellfriction.models.memory import MiB, estimate_memory

    print(f"# peak RSS of a fresh process per case against the estimate; "
          f"{time.strftime('%Y-%m-%d')}, Python {sys.version.split()[0]}, OPENBLAS_NUM_THREADS=1, "
          f"the solves' own BLAS threads {os.environ.get('SHELLFRICTION_BLAS_THREADS', 'auto')}")
    print(f"{'model':<12} {'grid':<18} {'peak MiB':>9} {'est. MiB':>9} {'ratio':>6}")
    rows = []

    def row(model, dim, grid, peak, mark=""):
        est = estimate_memory(Case(dim=dim, **grid), model)
        rows.append(dict(model=model, dim=dim, grid=grid, peak=peak, est=est.bytes))
        name = f"{model}{' 3D' if dim == 3 else ''}"
        print(f"{name:<12} {grid_text(grid):<18} {peak / MiB:9.0f} {est.bytes / MiB:9.0f} "
              f"{est.bytes / peak:6.2f}{mark}", flush=True)

    for path in ns.rows:
        for r in read_rows(path):
            row(r["model"], r["dim"], r["grid"], r["peak"], "  (measured by an earlier run)")
    for group in filter(None, ns.only.split(",")):
        model, dim = group.split("-large")[0][:-1], int(group.split("-large")[0][-1])
        for grid in GRIDS[group]:
            row(model, dim, grid, measured_peak(model, dict(grid, dim=dim)))
    if ns.fit:
        model, dim = ns.fit.split(",")
        fit(rows, model, int(dim))
    return 0


if __name__ == "__main__":
    sys.exit(main())
