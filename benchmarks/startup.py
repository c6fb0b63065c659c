"""Where users meet the package (issue 23 items 1, 2 and 5): whole processes, interleaved,
medians, each figure a ratio against a baseline measured in the same run.

* ``--help`` against ``python -c "import numpy, scipy.sparse"`` (target <= 1.5);
* the command ``shellfriction solve`` on the paper's case at 257 x 65 against the solve it
  reports (``solver.seconds``): what the command costs beyond its solve (start-up, summary,
  output), also with ``--out`` (the netCDF, VTK and JSON files), and what the files cost (the
  two commands' difference, run by run) against the solve (target <= 1);
* the Python API's ``solve`` in a fresh interpreter run as a user's session is (no thread
  variables set: the solvers limit the BLAS threads themselves), its reported solve against the
  CLI's (target <= 1.3), once on an idle machine and once with the other core loaded by a busy
  process (interleaved with the CLI); and the wall time of the API's whole first call (the
  imports it makes on use, the checks and the result; ``import shellfriction`` left out)
  against the CLI's reported solve.

    python benchmarks/startup.py [--repeat 5] [--grid 257,65]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

ENV = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1",
           MPLBACKEND="Agg")
#: the API runs as a user's Python session does: no thread variables set (the solvers limit
#: the BLAS threads themselves)
API_ENV = {k: v for k, v in ENV.items()
           if k not in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")}
PY = sys.executable
API = """
import json, sys, time
from shellfriction import Case, solve
t = time.perf_counter()
r = solve(Case(N2={N2}, N3={N3}))
print(json.dumps(dict(wall=time.perf_counter() - t, reported=r.solver.seconds)))
"""


def wall(cmd) -> float:
    t = time.perf_counter()
    p = subprocess.run(cmd, env=ENV, capture_output=True, text=True)
    if p.returncode != 0:
        raise RuntimeError(f"{cmd}: {p.stderr.strip()[-300:]}")
    return time.perf_counter() - t


def run_json(cmd, env=None) -> tuple[float, dict]:
    t = time.perf_counter()
    p = subprocess.run(cmd, env=ENV if env is None else env, capture_output=True, text=True)
    w = time.perf_counter() - t
    if p.returncode != 0:
        raise RuntimeError(f"{cmd}: {p.stderr.strip()[-300:]}")
    return w, json.loads(p.stdout.strip().splitlines()[-1])


def load_average() -> str:
    try:
        return " ".join(f"{v:.1f}" for v in os.getloadavg())
    except OSError:
        return "-"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--grid", default="257,65")
    ns = ap.parse_args(argv)
    N2, N3 = (int(v) for v in ns.grid.split(","))
    grid = ["--set", f"N2={N2}", "--set", f"N3={N3}"]
    cli = [PY, "-m", "shellfriction"]
    print("## Start-up, the whole command and the API (whole processes, interleaved, medians)")
    print(f"# {os.uname().machine}, {os.cpu_count()} cores, Python {sys.version.split()[0]}, "
          f"BLAS threads 1, {time.strftime('%Y-%m-%d %H:%M')}, load average {load_average()}")
    base, helps, cmds, reported, outs, out_reported = [], [], [], [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(ns.repeat):
            base.append(wall([PY, "-c", "import numpy, scipy.sparse"]))
            helps.append(wall([*cli, "--help"]))
            w, s = run_json([*cli, "solve", *grid, "--json", "-q"])
            cmds.append(w)
            reported.append(s["solver"]["seconds"])
            w, s = run_json([*cli, "solve", *grid, "--json", "-q", "--out", f"{tmp}/o{i}"])
            outs.append(w)
            out_reported.append(s["solver"]["seconds"])
        api = [run_json([PY, "-c", API.format(N2=N2, N3=N3)], API_ENV)[1]
               for _ in range(ns.repeat)]
        busy = subprocess.Popen([PY, "-c", "while True: pass"])
        try:
            api_busy, cli_busy = [], []
            for _ in range(ns.repeat):
                api_busy.append(run_json([PY, "-c", API.format(N2=N2, N3=N3)], API_ENV)[1])
                cli_busy.append(run_json([*cli, "solve", *grid, "--json", "-q"])[1]
                                ["solver"]["seconds"])
        finally:
            busy.kill()
    med = statistics.median
    rows = [
        ("--help / import numpy, scipy.sparse", med(helps), med(base), 1.5),
        (f"command solve {N2}x{N3} / its reported solve", med(cmds), med(reported), None),
        (f"command solve --out {N2}x{N3} / its reported solve", med(outs), med(out_reported),
         None),
        ("the files (--out less the plain command) / the reported solve",
         med(o - c for o, c in zip(outs, cmds)), med(reported), 1.0),
        ("API solve, reported / the CLI's reported solve", med(a["reported"] for a in api),
         med(reported), 1.3),
        ("the same, the other core busy", med(a["reported"] for a in api_busy), med(cli_busy),
         1.3),
        ("API first call, wall (imports on use) / the CLI's reported solve",
         med(a["wall"] for a in api), med(reported), None),
    ]
    print("| figure | s | baseline s | ratio | target |")
    print("|---|---|---|---|---|")
    for name, a, b, target in rows:
        print(f"| {name} | {a:.3f} | {b:.3f} | {a / b:.2f} | "
              f"{'<= %g' % target if target else '-'} |")
    print(f"load average at the end: {load_average()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
