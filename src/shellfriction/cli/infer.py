"""``shellfriction infer-friction``: the capstan test inverted, the coefficient of friction at
which a case's friction limit equals a measured ratio T_max/T₀, for each of Model B's laws and
each closed form (:mod:`shellfriction.models.infer`); for a measurement file, a table and a
figure of μ per subject and model; with ``--vary KEY=lo,hi``, how much μ moves over an
uncertain input."""

from __future__ import annotations

import csv
import io
import logging
import sys
from pathlib import Path

from ..errors import ParameterError
from .limit import check_case_memory, num, search_args
from .options import HELP_FORMAT, case_args, case_of, common_args, emit_json, out_dir

log = logging.getLogger("shellfriction")

#: the columns of the table, in order (a closed form that does not apply is left out)
NAMES = ("capstan", "thick-body", "rod", "general-surface", "coulomb", "kikuchi-oden")


def add_infer(sub, epilog) -> None:
    """The ``infer-friction`` subcommand's arguments."""
    p = sub.add_parser("infer-friction", help="the coefficient of friction of a measured "
                       "T_max/T_0 (a capstan test inverted), per law and closed form",
                       description="Find the nu_F at which the case's friction limit (Model "
                       "B, both laws, by bisection on its existence classification) equals "
                       "a measured ratio T_max/T_0, beside the closed forms (capstan "
                       "ln(R)/theta, thick body, rod, general surface in 3D). --measurements "
                       "FILE.csv: one row per subject (columns subject, T0, Tmax and the "
                       "arm's width and depth, or circumference, or points), a table of nu_F "
                       "per subject and model, and a figure with --out.",
                       epilog=epilog, formatter_class=HELP_FORMAT)
    case_args(p)
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--ratio", metavar="R", help="the measured T_max/T_0 (> 1)")
    g.add_argument("--measurements", type=Path, metavar="FILE.csv",
                   help="a CSV file of capstan tests, one row per subject")
    p.add_argument("--law", default="both", choices=("coulomb", "kikuchi-oden", "both"),
                   help="Model B's friction law(s) to invert (default both)")
    p.add_argument("--vary", action="append", default=[], metavar="KEY=LO,HI",
                   help="re-infer with KEY at LO and at HI (repeatable), e.g. "
                   "--vary E_bar=500,2000: how much nu_F moves")
    search_args(p)
    p.add_argument("--json", action="store_true", help="print the JSON summary on stdout")
    p.add_argument("--out", type=Path, metavar="DIR",
                   help="write infer.json (and, for --measurements, mu_table.csv and the "
                   "figure mu_per_subject.png/.pdf) in DIR")
    common_args(p)


def parse_vary(items: list[str], case) -> dict:
    """``["E_bar=500,2000", ...]`` -> ``{"E_bar": (500.0, 2000.0)}``, each end checked by
    building the case with it."""
    from ..models.infer import VARY_KEYS

    out = {}
    for item in items:
        key, sep, rest = item.partition("=")
        key = key.strip()
        parts = rest.split(",")
        if not sep or key not in VARY_KEYS:
            raise ParameterError("--vary", item, "KEY=LO,HI with KEY one of: "
                                 + ", ".join(VARY_KEYS))
        try:
            lo, hi = (float(v) for v in parts)
        except ValueError:
            raise ParameterError("--vary", item, "KEY=LO,HI with two numbers LO < HI") from None
        if not lo < hi:
            raise ParameterError("--vary", item, "KEY=LO,HI with LO < HI")
        for v in (lo, hi):
            case.replace(**{key: v})             # ParameterError naming the key
        out[key] = (lo, hi)
    return out


def laws_of(ns) -> list[str]:
    """The laws of --law ("both": Coulomb and Kikuchi–Oden)."""
    return ["coulomb", "kikuchi-oden"] if ns.law == "both" else [ns.law]


def ratio_text(s: dict) -> str:
    """The printed result of one ratio."""
    lines = [f"nu_F at which the limit equals tau_max/tau_0 = {s['ratio']:.6g} (theta = "
             f"{s['theta']:.5g} rad):"]
    for name in NAMES:
        if name in s["nu_F"]:
            extra = ""
            if name in s["bracket"]:
                lo, hi = s["bracket"][name]
                extra = (f"  (Model B, the smallest found held; bracket [{lo:.6g}, {hi:.6g}], "
                         f"{s['n_solves'][name]} solves)")
            lines.append(f"  {name:16s} {num(s['nu_F'][name])}{extra}")
    for key, v in s.get("sensitivity", {}).items():
        lo, hi = v["values"]
        lines.append(f"  --vary {key} = {lo:g} .. {hi:g}: nu_F moves by "
                     + ", ".join(f"{n} {100 * d:.2f} %" for n, d in v["spread"].items()))
    return "\n".join(lines)


def table_rows(rows: list[dict]) -> tuple[list[str], list[list[str]]]:
    """The table of μ per subject: header and rows of text."""
    names = [n for n in NAMES if any(r["nu_F"].get(n) is not None for r in rows)]
    head = ["subject", "Tmax/T0", *names]
    body = [[str(r["subject"]), f"{r['ratio']:.6g}", *(num(r["nu_F"].get(n)) for n in names)]
            for r in rows]
    return head, body


def write_outputs(out: Path, s: dict, rows: list[dict] | None) -> list[Path]:
    """infer.json, and for a measurement file mu_table.csv and the figure."""
    from ..results.files import write_json

    out.mkdir(parents=True, exist_ok=True)
    paths = [write_json(out / "infer.json", s, nonfinite="null")]
    if rows is not None:
        from ..infra.atomic import atomic_write_text
        from ..plotting.capstan import plot_mu

        head, body = table_rows(rows)
        buf = io.StringIO()
        csv.writer(buf, lineterminator="\n").writerows([head, *body])
        paths.append(atomic_write_text(out / "mu_table.csv", buf.getvalue()))
        paths += plot_mu(rows, out / "mu_per_subject")
    return paths


def run_infer(ns):
    """Infer ν_F of one ratio or of each subject of a measurement file."""
    from ..config.measurements import MeasurementError, read_measurements
    from ..models import infer as inv
    from ..models.limit import check_ratio

    case = case_of(ns)
    out_dir(ns.out)
    vary = parse_vary(ns.vary, case)
    check_case_memory(case, ns)
    laws, rows = laws_of(ns), None
    if ns.ratio is not None:
        r = check_ratio(case, ns.ratio)
        s = inv.infer(case, r, laws, rtol=ns.rtol)
        if vary:
            s["sensitivity"] = inv.sensitivity(case, r, vary, laws, rtol=ns.rtol, base=s)
    else:
        try:
            subjects = read_measurements(ns.measurements)
            cases = [sub.case(case) for sub in subjects]    # every row's case, checked first
        except MeasurementError as exc:
            for line in exc.lines:
                print(f"shellfriction: error: {line}", file=sys.stderr)
            return 2
        rows = inv.infer_subjects(case, subjects, laws, rtol=ns.rtol)
        for row, sub_case in zip(rows, cases):
            if vary:
                row["sensitivity"] = inv.sensitivity(sub_case, row["ratio"], vary, laws,
                                                     rtol=ns.rtol)
        s = dict(subjects=rows, laws=laws, rtol=ns.rtol)
    if ns.out:
        log.info("wrote %s", ", ".join(str(p) for p in write_outputs(ns.out, s, rows)))
    if ns.json:
        emit_json(s)
    elif rows is None:
        print(ratio_text(s))
    else:
        head, body = table_rows(rows)
        widths = [max(len(x) for x in col) for col in zip(head, *body)]
        for line in (head, *body):
            print("  ".join(x.ljust(w) for x, w in zip(line, widths)).rstrip())
        for row in rows:
            for key, v in row.get("sensitivity", {}).items():
                print(f"{row['subject']}: --vary {key} = {v['values'][0]:g} .. "
                      f"{v['values'][1]:g} moves nu_F by "
                      + ", ".join(f"{n} {100 * d:.2f} %" for n, d in v["spread"].items()))
