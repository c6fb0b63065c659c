"""Grid-convergence tables of the paper's Fig. 4 (Model A) and Fig. 5 (Model B) cases.

    python paper/convergence.py [--model shell|two-body|both] [--levels 4] [--out paper/out]

Grids N2 = 101, 201, 401, 801 (N3 = (N2-1)/5 + 1: square-ish cells; N3_body ∝ N2 for Model B),
the quantities reported by the paper, the observed order from the last three grids and the
Richardson-extrapolated limit. Writes ``convergence_<model>.csv`` and ``.md``.
"""

from __future__ import annotations

import argparse
import csv
import os
import sys
import time
from pathlib import Path

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import numpy as np  # noqa: E402

from shellfriction import Case, solve  # noqa: E402

PAPER = {"shell": dict(max_abs_u2=1.79e-4, min_u3=-1.84e-4, first=0.788, last=1.26),
         "two-body": dict(max_abs_u2=1.70e-4, min_u3=-1.85e-4, first=None, last=None)}


def grids(levels: int, model: str):
    out = []
    for k in range(levels):
        N2 = 100 * 2**k + 1
        N3 = (N2 - 1) // 5 + 1
        N3b = 4 * 2**k + 1 if model == "two-body" else 9
        out.append((N2, N3, N3b))
    return out


def richardson(vals):
    """Observed order p and extrapolated limit from the last three values (ratio 2)."""
    f1, f2, f3 = vals[-3:]
    d1, d2 = f2 - f1, f3 - f2
    if d1 == 0 or d2 == 0 or d1 * d2 < 0:
        return float("nan"), f3
    p = np.log2(abs(d1 / d2))
    if p <= 0.3:                      # not in the asymptotic range: no extrapolation
        return float(p), float("nan")
    return float(p), float(f3 + d2 / (2**p - 1))


def interval(res):
    """Model A: the right limiting-equilibrium interval away from the end node (x2 > 0);
    Model B: the sliding interval that reaches x2 = π/2."""
    ivs = res.limiting_intervals()
    if res.model == "shell":
        iv = [i for i in ivs if i[0] > 0 and i[1] < np.pi / 2 - 1e-9]
    else:
        iv = [i for i in ivs if i[1] > np.pi / 2 - 1e-9]
    return iv[0] if iv else [float("nan"), float("nan")]


def run(model: str, levels: int, out: Path):
    rows = []
    for N2, N3, N3b in grids(levels, model):
        t = time.perf_counter()
        r = solve(Case(N2=N2, N3=N3, N3_body=N3b), model=model)
        s = r.summary()
        iv = interval(r)
        row = dict(N2=N2, N3=N3, N3_body=N3b, max_abs_u2=s["max_abs_u2"]["value"],
                   x2_max_u2=s["max_abs_u2"]["x2"], min_u3=s["min_u3"]["value"],
                   x2_min_u3=s["min_u3"]["x2"], first=iv[0], last=iv[1],
                   n_limiting=int(np.sum(r.contact["state"])),
                   iterations=r.solver.iterations, seconds=time.perf_counter() - t)
        rows.append(row)
        print({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in row.items()},
              flush=True)
    out.mkdir(parents=True, exist_ok=True)
    with open(out / f"convergence_{model}.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    lines = [f"## {model}: grid convergence of the paper's default case", "",
             "| N2 | N3 | N3_body | max abs(u2) (rad) | min u3 (m) | limiting interval (x2 > 0; "
             "Model B: sliding at the right end) "
             "| Newton/active-set iterations | s |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['N2']} | {r['N3']} | {r['N3_body']} | {r['max_abs_u2']:.6e} | "
                     f"{r['min_u3']:.6e} | ({r['first']:.4f}, {r['last']:.4f}) | "
                     f"{r['iterations']} | {r['seconds']:.2f} |")
    lim = {}
    for key in ("max_abs_u2", "min_u3", "first", "last"):
        vals = [r[key] for r in rows]
        if len(vals) >= 3 and np.all(np.isfinite(vals)):
            lim[key] = richardson(vals)
    p = PAPER[model]
    lines += ["", "| quantity | extrapolated limit | observed order | paper | difference |",
              "|---|---|---|---|---|"]
    for key, (order, value) in lim.items():
        ref = p.get(key)
        diff = f"{(value - ref) / abs(ref):+.1%}" if ref else "—"
        if not np.isfinite(value):
            value, diff = rows[-1][key], "(finest grid; no extrapolation)" + (
                f" {(rows[-1][key] - ref) / abs(ref):+.1%}" if ref else "")
        lines.append(f"| {key} | {value:.6g} | {order:.2f} | {ref if ref is not None else '—'} "
                     f"| {diff} |")
    text = "\n".join(lines) + "\n"
    (out / f"convergence_{model}.md").write_text(text)
    print(text)


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--model", default="both")
    ap.add_argument("--levels", type=int, default=4)
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "out")
    ns = ap.parse_args(argv)
    for m in (("shell", "two-body") if ns.model == "both" else (ns.model,)):
        run(m, ns.levels, ns.out)


if __name__ == "__main__":
    sys.exit(main())
