"""Model B in the limit ε → 0: the solution and the stick/slip partition for ε = 1e-4 … 1e-10 m
at the paper's default case (``python paper/eps_path.py [--N2 201]``), written to
``paper/out/eps_path.md``."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

from shellfriction import Case  # noqa: E402
from shellfriction.two_body import solve_eps_path  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--N2", type=int, default=201)
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "out")
    ns = ap.parse_args(argv)
    N3 = (ns.N2 - 1) // 5 + 1
    case = Case(N2=ns.N2, N3=N3, N3_body=max(5, (ns.N2 - 1) // 25 + 1))
    rows = solve_eps_path(case)
    lines = [f"## Model B as ε → 0 (N2 = {case.N2}, N3 = {case.N3}, N3_body = {case.N3_body})", "",
             "| ε (m) | max abs(u2) (rad) | min u3 (m) | sliding nodes | sliding intervals | "
             "Newton steps |", "|---|---|---|---|---|---|"]
    for r in rows:
        iv = ", ".join(f"({a:.3f}, {b:.3f})" for a, b in r["sliding"]) or "none"
        lines.append(f"| {r['eps']:.0e} | {r['max_abs_u2']:.6e} | {r['min_u3']:.6e} | "
                     f"{r['n_sliding']} | {iv} | {r['iterations']} |")
    text = "\n".join(lines) + "\n"
    ns.out.mkdir(parents=True, exist_ok=True)
    (ns.out / "eps_path.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
