"""``shellfriction sweep``: one case per value of one parameter, on a process pool or a Dask
cluster."""

from __future__ import annotations

import logging
import sys
from pathlib import Path

from ..errors import ShellFrictionError
from .options import (HELP_FORMAT, case_args, case_of, common_args, memory_arg, memory_option,
                      out_dir, out_path, units_arg, values_of)
from .parser import positive_int
from .text import sweep_loads_table

log = logging.getLogger("shellfriction")


def add_sweep(sub, epilog) -> None:
    """The ``sweep`` subcommand's arguments."""
    p = sub.add_parser("sweep", help="sweep one parameter (any key or delta_* key)",
                       description="Run one case per value of one parameter; one JSON file per "
                       "case, a manifest and table.csv in --out (locked while the sweep runs; a "
                       "rerun skips the finished cases).", epilog=epilog,
                       formatter_class=HELP_FORMAT)
    p.add_argument("--param", required=True, help="a case key or a ratio key, e.g. nu_F")
    p.add_argument("--values", required=True, help="comma-separated values, e.g. 0.1,1,10")
    case_args(p)
    p.add_argument("--task", default="compare", choices=["compare", "shell", "two-body"],
                   help="compare: both models and the relative errors; shell or two-body: one "
                   "model, its summary tabulated")
    p.add_argument("--out", type=out_path, required=True, metavar="DIR")
    p.add_argument("--workers", type=positive_int, default=None,
                   help="worker processes (default: one per core)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run the cases on a Dask cluster: its scheduler's address "
                   "tcp://host:port, or 'local' to start one on this machine for the sweep "
                   "(one worker per core; needs shellfriction[dask])")
    p.add_argument("--no-resume", action="store_true", help="recompute finished cases")
    p.add_argument("--plot", action="store_true",
                   help="also plot the table: the relative errors (compare) or the summary")
    units_arg(p)
    memory_arg(p)
    common_args(p)


class CasesFailed(ShellFrictionError):
    """Some cases of a sweep failed (``code``: 2 if all of them are refused values, else 3)."""

    def __init__(self, message: str, code: int):
        super().__init__(message)
        self.code = code


def run_sweep(ns):
    """Run the sweep; print its summary; CasesFailed if any case failed."""
    from .. import api

    case = case_of(ns)
    values = values_of(ns.values)
    out_dir(ns.out)
    res = api.sweep(case, ns.param, values, task=ns.task, out=ns.out, workers=ns.workers,
                    scheduler=ns.scheduler, resume=not ns.no_resume, progress=not ns.quiet,
                    plot=True if ns.plot else None, **memory_option(api.sweep, ns))
    n, n_ok = len(res.values), int(res.ok.sum())
    print(f"sweep {ns.param}: {n_ok} of {n} cases ok ({len(res.resumed)} resumed); "
          f"table in {Path(ns.out) / 'table.csv'}")
    for line in sweep_loads_table(res.records, ns.param, ns.units):
        print(line)
    if not ns.quiet:
        for r in res.records:
            for message in case_warnings(r):
                print(f"shellfriction: warning: {ns.param} = {r.get('value')}: {message}",
                      file=sys.stderr)
    failed = res.failed()
    if not failed:
        return 0
    for r in failed:
        log.error("failed: %s = %s: %s", ns.param, r.get("value"),
                  (str(r.get("error")).splitlines() or [""])[0])
    from ..studies.plan import format_value

    names = [f"case_{r['index']:03d}_{ns.param}={format_value(r['value'])}.json"
             for r in failed[:3]]
    where = ", ".join(str(Path(ns.out) / nm) for nm in names) + (" ..." if len(failed) > 3
                                                                 else "")
    refused = all(r.get("case") is None for r in failed)
    raise CasesFailed(f"{len(failed)} of {n} cases failed"
                      f"{' (refused values)' if refused else ''}; their errors are in {where} "
                      f"and in {Path(ns.out) / 'table.csv'}; the {n_ok} finished cases are kept",
                      2 if refused else 3)


def case_warnings(record: dict) -> list[str]:
    """The distinct warnings of a sweep's case record (its result's "warnings"; for the compare
    task both models', each marked with its model)."""
    res = record.get("result")
    if not isinstance(res, dict):
        return []
    out = []
    for label, part in (("", res), ("Model A: ", res.get("shell")),
                        ("Model B: ", res.get("two-body"))):
        if isinstance(part, dict) and isinstance(part.get("warnings"), list):
            out += [f"{label}{' '.join(w.split())}" for w in part["warnings"]
                    if isinstance(w, str)]           # one line each, also from a case file
    return list(dict.fromkeys(out))
