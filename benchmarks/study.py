"""The full Figs. 6-11 study at scale: the 66 cases of the paper's six sweeps
(:func:`shellfriction.studies.sweep.paper_sweeps`, task "compare": both models and the paper's relative
error) on a converged grid, run three ways through the package's own sweep engine
(:func:`shellfriction.studies.sweep.sweep_many`, the function behind ``shellfriction paper``):

1. serial (``workers=1``: in this process, one case after the other);
2. the local process pool (``workers=2``): speed-up and parallel efficiency against 1;
3. a Dask ``distributed.LocalCluster(n_workers=2, threads_per_worker=1)`` started here, reached
   only through its address, ``sweep_many(..., scheduler=cluster.scheduler_address)``: the call
   that ``shellfriction paper --scheduler ADDRESS`` makes. The same path is then shown from the
   command line: ``shellfriction sweep --param P --values ... --scheduler ADDRESS`` on one sweep,
   in a subprocess. That the cases ran on the cluster is checked, not assumed: every case file
   names the pid of the process that computed it, which must be one of the cluster's worker
   processes (``Client.run(os.getpid)``), and the manifest names the executor. The three runs'
   relative errors are compared (they are the same numbers).

The machine may be shared: the load average is printed with every run; the efficiency also is
given against the sum of the per-case times of the same run (what the two workers actually
computed), which is less sensitive to other processes than the serial wall time is.

    python benchmarks/study.py [--grid 401x81x17] [--workers 2] [--serial-values K]
                               [--no-dask] [--no-cli] [--quick]
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

HERE = Path(__file__).resolve().parent
OUT = HERE / "out"
sys.path.insert(0, str(HERE))

from run import load, machine_line, median, rss_mb  # noqa: E402

CONVERGED_GRID = "401x81x17"
CLI_SWEEP = "delta_tau"


def base_case(grid: str):
    from shellfriction import Case

    N2, N3, Nb = (int(v) for v in grid.split("x"))
    return replace(Case(), N2=N2, N3=N3, N3_body=Nb)


def subset(lists: dict, k: int | None, sweeps: list | None = None) -> dict:
    """The first ``k`` values of each sweep (all for None), of the sweeps named (all for None)."""
    return {p: (v if k is None else v[:k]) for p, v in lists.items()
            if sweeps is None or p in sweeps}


def run_mode(base, lists: dict, out: Path, **runner) -> dict:
    """One run of the study through ``sweep_many`` (``runner``: workers= or scheduler=)."""
    from shellfriction.studies.sweep import sweep_many

    load0 = load()
    t = time.perf_counter()
    res = sweep_many(base, lists, task="compare", out=out, progress=False, resume=False,
                     **runner)
    wall = time.perf_counter() - t
    recs = [(p, r) for p, sr in res.items() for r in sr.records]
    executors = sorted({str(json.loads((out / p / "manifest.json").read_text()).get("executor"))
                        for p in res})
    return dict(wall=wall, load_start=load0, load_end=load(), n=len(recs),
                n_ok=sum(r["status"] == "ok" for _, r in recs),
                failed=[(p, r.get("value"), (r.get("error") or "")[:160]) for p, r in recs
                        if r["status"] != "ok"],
                task_seconds=sum(r.get("seconds") or 0.0 for _, r in recs),
                case_seconds={f"{p}={r.get('value')}": r.get("seconds") for p, r in recs},
                pids=sorted({r.get("pid") for _, r in recs if r.get("pid") is not None}),
                tables={p: sr.table() for p, sr in res.items()}, executors=executors)


def max_difference(t1: dict, t2: dict) -> float:
    """max |a - b| over the relative errors of two runs' tables (nan if a case is missing)."""
    d = 0.0
    for p in t1:
        if p not in t2:
            continue
        for key in ("rel_u2", "rel_u3"):
            for a, b in zip(t1[p][key], t2[p][key]):
                if a is None and b is None:
                    continue
                if a is None or b is None:
                    return float("nan")
                d = max(d, abs(a - b))
    return d


def run_cli(address: str, base, param: str, values: list, out: Path) -> dict:
    """``shellfriction sweep --param P --values ... --scheduler ADDRESS`` in a subprocess."""
    exe = Path(sys.executable).with_name("shellfriction")
    cmd = [str(exe) if exe.exists() else "shellfriction", "sweep", "--param", param,
           "--values", ",".join(repr(float(v)) for v in values),
           "--set", f"N2={base.N2}", "--set", f"N3={base.N3}", "--set", f"N3_body={base.N3_body}",
           "--task", "compare", "--out", str(out), "--scheduler", address, "--no-resume", "-q"]
    t = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t
    from shellfriction.studies.sweep import SweepResult

    sr = SweepResult.from_dir(out)
    man = json.loads((out / "manifest.json").read_text())
    return dict(command=" ".join(cmd[1:]), returncode=p.returncode, wall=wall,
                stdout=p.stdout.strip()[-300:], stderr=p.stderr.strip()[-300:],
                pids=sorted({r.get("pid") for r in sr.records if r.get("pid") is not None}),
                n_ok=int(sr.ok.sum()), n=len(sr.records), table=sr.table(),
                executor=str(man.get("executor")))


def run_study(grid: str = CONVERGED_GRID, workers: int = 2, serial_values: int | None = None,
              dask: bool = True, cli: bool = True, sweeps: list | None = None,
              values_per_sweep: int | None = None, dask_workers: int = 2,
              tmp: Path | None = None, verbose: bool = True, write: bool = False) -> dict:
    """Run the study (see the module docstring) and return its numbers; prints the tables when
    ``verbose``. ``sweeps`` / ``values_per_sweep`` restrict the study (tests); ``serial_values``
    times the serial run on the first K values of each sweep only (then said so); ``write``:
    benchmarks/out/study.csv and study_cases.csv."""
    from shellfriction.studies.sweep import paper_sweeps

    say = print if verbose else (lambda *a, **k: None)
    base = base_case(grid)
    lists = subset(paper_sweeps(base), values_per_sweep, sweeps)
    n = sum(len(v) for v in lists.values())
    ser_lists = subset(lists, serial_values)
    n_ser = sum(len(v) for v in ser_lists.values())
    own_tmp = tmp is None
    tmp = Path(tempfile.mkdtemp(prefix="sf-study-")) if own_tmp else Path(tmp)
    say(f"\n## The Figs. 6-11 study at scale: {n} cases (task 'compare': both models), grid "
        f"N2 x N3 x N3_body = {grid}")
    say(machine_line())
    say("sweeps: " + ", ".join(f"{p} ({len(v)})" for p, v in lists.items()))
    rep = dict(grid=grid, n_cases=n, sweeps={p: len(v) for p, v in lists.items()})

    rep["serial"] = s = run_mode(base, ser_lists, tmp / "serial", workers=1)
    s["rss_MB"] = rss_mb()                      # the cases ran in this process
    rep["pool"] = pl = run_mode(base, lists, tmp / "pool", workers=workers)
    scale = n / n_ser                           # serial subset -> all cases (by count)
    serial_all = s["wall"] * scale if n_ser < n else s["wall"]
    pl["speedup"] = serial_all / pl["wall"]
    pl["efficiency"] = pl["speedup"] / workers
    pl["efficiency_tasks"] = pl["task_seconds"] / (workers * pl["wall"])
    pl["max_diff_vs_serial"] = max_difference(pl["tables"], s["tables"])
    if dask:
        import distributed

        t = time.perf_counter()
        cluster = distributed.LocalCluster(n_workers=dask_workers, threads_per_worker=1,
                                           processes=True, dashboard_address=None)
        startup = time.perf_counter() - t
        address = cluster.scheduler_address
        try:
            with distributed.Client(address) as c:
                worker_pids = sorted(c.run(os.getpid).values())
            rep["dask"] = d = run_mode(base, lists, tmp / "dask", scheduler=address)
            d.update(address=address, startup=startup, worker_pids=worker_pids,
                     on_cluster=set(d["pids"]) <= set(worker_pids) and bool(d["pids"]),
                     speedup=serial_all / d["wall"])
            d["efficiency"] = d["speedup"] / dask_workers
            d["efficiency_tasks"] = d["task_seconds"] / (dask_workers * d["wall"])
            d["max_diff_vs_pool"] = max_difference(d["tables"], pl["tables"])
            if cli:
                param = CLI_SWEEP if CLI_SWEEP in lists else next(iter(lists))
                rep["cli"] = c_ = run_cli(address, base, param, lists[param], tmp / "cli")
                c_["param"] = param
                c_["on_cluster"] = set(c_["pids"]) <= set(worker_pids) and bool(c_["pids"])
                c_["max_diff_vs_pool"] = max_difference({param: c_["table"]},
                                                        {param: pl["tables"][param]})
                c_["pool_seconds_same_cases"] = sum(pl["tables"][param]["seconds"])
        finally:
            cluster.close()
    _report(rep, say, workers, n, n_ser, serial_all)
    if write:
        _write(rep)
    if own_tmp:
        import shutil
        shutil.rmtree(tmp, ignore_errors=True)
    return rep


def _report(rep, say, workers, n, n_ser, serial_all):
    s, pl, d, c = rep["serial"], rep["pool"], rep.get("dask"), rep.get("cli")
    say("| run | cases | ok | wall s | sum of case s | speed-up vs serial | efficiency | "
        "efficiency vs own case s | load (start) | load (end) |")
    say("|---|---|---|---|---|---|---|---|---|---|")
    sub = "" if n_ser == n else f" (subset: first values, {n_ser} of {n} cases)"
    say(f"| serial (workers=1){sub} | {s['n']} | {s['n_ok']} | {s['wall']:.1f} | "
        f"{s['task_seconds']:.1f} | 1 | - | - | {s['load_start']} | {s['load_end']} |")
    if n_ser < n:
        say(f"| serial, all {n} cases, scaled by count | {n} | - | {serial_all:.1f} | - | 1 | - | "
            f"- | - | - |")
    say(f"| process pool (workers={workers}) | {pl['n']} | {pl['n_ok']} | {pl['wall']:.1f} | "
        f"{pl['task_seconds']:.1f} | {pl['speedup']:.2f} | {pl['efficiency']:.2f} | "
        f"{pl['efficiency_tasks']:.2f} | {pl['load_start']} | {pl['load_end']} |")
    if d:
        say(f"| Dask LocalCluster ({len(d['worker_pids'])} workers x 1 thread), "
            f"scheduler=address | {d['n']} | {d['n_ok']} | {d['wall']:.1f} | "
            f"{d['task_seconds']:.1f} | {d['speedup']:.2f} | {d['efficiency']:.2f} | "
            f"{d['efficiency_tasks']:.2f} | {d['load_start']} | {d['load_end']} |")
    cs = [v for v in s["case_seconds"].values() if v]
    if cs:
        say(f"serial case times: min {min(cs):.2f} s, median {median(cs):.2f} s, max "
            f"{max(cs):.2f} s; peak RSS of the serial process {s['rss_MB']:.0f} MB")
    say(f"same numbers: max |difference| of the relative errors, pool vs serial "
        f"{pl['max_diff_vs_serial']:.3g}" + (f", Dask vs pool {d['max_diff_vs_pool']:.3g}"
                                             if d else ""))
    if d:
        say(f"Dask: cluster started in {d['startup']:.1f} s (not in the wall time), scheduler "
            f"{d['address']}; the manifests name the executor {d['executors']}; case files "
            f"computed by pids {d['pids']}, the cluster's worker pids {d['worker_pids']}: "
            f"{'all cases ran on the cluster' if d['on_cluster'] else 'NOT ALL ON THE CLUSTER'}")
    if c:
        say(f"CLI: `shellfriction {c['command']}` -> exit {c['returncode']}, {c['n_ok']}/{c['n']}"
            f" ok in {c['wall']:.1f} s (process start included; these cases took "
            f"{c['pool_seconds_same_cases']:.1f} s of case time in the pool run); executor "
            f"{c['executor']}; pids {c['pids']}: "
            f"{'on the cluster' if c['on_cluster'] else 'NOT ON THE CLUSTER'}; max |difference| "
            f"to the pool run {c['max_diff_vs_pool']:.3g}")
    for mode in ("serial", "pool", "dask"):
        for p, v, e in (rep.get(mode) or {}).get("failed", []):
            say(f"failed ({mode}): {p} = {v}: {e}")


def _write(rep):
    OUT.mkdir(exist_ok=True)
    rows = []
    for mode in ("serial", "pool", "dask"):
        m = rep.get(mode)
        if m:
            rows.append(dict(run=mode, grid=rep["grid"], cases=m["n"], ok=m["n_ok"],
                             wall_s=round(m["wall"], 3), sum_case_s=round(m["task_seconds"], 3),
                             speedup=m.get("speedup", 1.0), efficiency=m.get("efficiency", ""),
                             load_start=m["load_start"]))
    with open(OUT / "study.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    keys = list(rep["pool"]["case_seconds"])
    with open(OUT / "study_cases.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["case", "serial_s", "pool_s", "dask_s", "rel_u2", "rel_u3", "status"])
        flat = {f"{p}={v}": (t["rel_u2"][i], t["rel_u3"][i], t["status"][i])
                for p, t in rep["pool"]["tables"].items() for i, v in enumerate(t["values"])}
        for k in keys:
            sec = [(rep.get(m) or {}).get("case_seconds", {}).get(k) for m in
                   ("serial", "pool", "dask")]
            w.writerow([k] + ["" if x is None else f"{x:.3f}" for x in sec]
                       + ["" if x is None else x for x in flat.get(k, ("", "", ""))])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", default=CONVERGED_GRID, help="N2xN3xN3_body")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--serial-values", type=int, default=None,
                    help="time the serial run on the first K values of each sweep only")
    ap.add_argument("--no-dask", action="store_true")
    ap.add_argument("--no-cli", action="store_true")
    ap.add_argument("--quick", action="store_true", help="the paper's quick grid 61x13x5")
    ns = ap.parse_args(argv)
    run_study("61x13x5" if ns.quick else ns.grid, ns.workers, ns.serial_values,
              dask=not ns.no_dask, cli=not ns.no_cli, write=True)


if __name__ == "__main__":
    main()
