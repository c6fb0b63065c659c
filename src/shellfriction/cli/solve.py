"""``shellfriction solve`` and ``shellfriction compare``: one case with one model, or both
models and the paper's relative error between them."""

from __future__ import annotations

import logging

from .options import (HELP_FORMAT, case_args, case_of, check_status, common_args, emit_json,
                      memory_arg, memory_option, out_dir, out_path, progress_arg, progress_of,
                      units_arg, vtu_arg)
from .text import compare_text, summary_text

log = logging.getLogger("shellfriction")


def add_solve(sub, epilog) -> None:
    """The ``solve`` subcommand's arguments."""
    p = sub.add_parser("solve", help="solve one case with Model A (shell) or B (two-body)",
                       description="Solve one case and print its summary on stdout.",
                       epilog=epilog, formatter_class=HELP_FORMAT)
    p.add_argument("--model", default="shell", choices=["shell", "two-body"],
                   help="shell: Model A, the Koiter shell under the friction cone of "
                   "Hypothesis 1 (an exact convex minimisation); two-body: Model B, the body "
                   "as a full elastic body with the two-body Coulomb law")
    case_args(p)
    p.add_argument("--json", action="store_true", help="print the JSON summary on stdout")
    p.add_argument("--out", type=out_path, metavar="DIR",
                   help="write <model>.nc, .vts, .json (and the plots) in DIR")
    p.add_argument("--plot", action="store_true", help="also write the plots (needs --out)")
    vtu_arg(p)
    progress_arg(p)
    units_arg(p)
    memory_arg(p)
    common_args(p)


def add_compare(sub, epilog) -> None:
    """The ``compare`` subcommand's arguments."""
    p = sub.add_parser("compare", help="solve both models and print the relative errors",
                       description="Solve both models and print the paper's relative error "
                       "between them on stdout.", epilog=epilog, formatter_class=HELP_FORMAT)
    case_args(p)
    p.add_argument("--json", action="store_true", help="print the JSON summary on stdout")
    p.add_argument("--out", type=out_path, metavar="DIR",
                   help="write both results and compare.json")
    vtu_arg(p)
    progress_arg(p)
    units_arg(p)
    memory_arg(p)
    common_args(p)


def run_solve(ns):
    """Solve one case; print its summary; write its files with --out."""
    from .. import api

    case = case_of(ns)
    out_dir(ns.out)
    with progress_of(ns):
        res = api.solve(case, model=ns.model, **memory_option(api.solve, ns))
    if ns.out:
        from ..results.files import write_result

        also = None
        if ns.plot:                  # the figures are staged and moved with the result files
            from ..plotting.figures import plot_result

            def also(stage):
                return plot_result(res, stage, units=ns.units)
        paths = write_result(res, ns.out, vtu=ns.vtu, also=also)
        log.info("wrote %s", ", ".join(str(p) for p in paths.values()))
    s = res.summary()
    if ns.json:
        if ns.units != "Pa" and isinstance(s.get("loads"), dict):
            from ..contact.loads import loads_in_units

            s["loads"]["in_units"] = loads_in_units(s["loads"], ns.units)
        emit_json(s)
    else:
        from ..contact.loads import load_summary

        print(summary_text(s, ns.units, s.get("loads") or load_summary(res.contact)))
    check_status(s)


def run_compare(ns):
    """Solve both models; print the relative errors; write both results with --out."""
    from .. import api

    case = case_of(ns)
    out_dir(ns.out)
    with progress_of(ns):
        c = api.compare(case, **memory_option(api.compare, ns))
    s = c.summary()
    if ns.out:                       # one set: both results and compare.json, or nothing
        from ..results.files import write_result_set

        paths = write_result_set({"shell": c.shell, "two-body": c.two_body}, ns.out,
                                 json_files={"compare.json": s}, vtu=ns.vtu)
        log.info("wrote %s", ", ".join(str(p) for p in paths.values()))
    if ns.json:
        emit_json(s)
    else:
        from ..contact.loads import load_summary

        closed = c.shell.parameters.get("wrap") == "closed"
        print(compare_text(s, load_summary(c.shell.contact, closed),
                           load_summary(c.two_body.contact, closed), ns.units))
    check_status(s["shell"], "Model A")
    check_status(s["two-body"], "Model B")
