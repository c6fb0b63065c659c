"""Regenerate the paper's Figs. 4–11 and a report: ``shellfriction paper --out DIR [--quick]``.

* Fig. 4 / Fig. 5: the foundation fields of Model A / Model B at the paper's default case, over
  the physical cross-section, and along the contact curve with the contact states;
* Figs. 6–11: the relative errors of u² and u³ against ν_F, δτ, δh, δE, δν and δb;
* the numbers behind each figure as CSV, and ``report.md`` putting the computed numbers beside
  the paper's quoted ones and checking each of the paper's six trend claims (section 3.2).
"""

from __future__ import annotations

import csv
import io as _io
import logging
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from .config import Case

log = logging.getLogger("shellfriction")

#: the paper's quoted numbers (section 2.2 and 3.1)
PAPER_FIG4 = dict(max_abs_u2=1.79e-4, min_u3=-1.84e-4, limiting=[[-1.26, -0.788], [0.788, 1.26]])
PAPER_FIG5 = dict(max_abs_u2=1.70e-4, min_u3=-1.85e-4, limiting=[[-np.pi / 2, np.pi / 2]])

#: Figs. 6–11: (figure, parameter, sign of d(error)/d(parameter) claimed, the claim)
CLAIMS = [
    (6, "nu_F", -1, "as the coefficient of friction nu_F increases, the relative errors decrease"),
    (7, "delta_tau", +1, "as the traction ratio delta_tau increases, both relative errors increase"),
    (8, "delta_h", -1, "as the relative thickness delta_h decreases, both relative errors increase"),
    (9, "delta_E", -1, "as the relative Young's modulus delta_E increases, the relative errors decrease"),
    (10, "delta_nu", -1, "as the relative Poisson's ratio delta_nu increases, the relative error decreases"),
    (11, "delta_b", +1, "as delta_b decreases, both relative errors decrease"),
]
LOG_PARAMS = {"nu_F", "delta_h", "delta_E"}

QUICK_GRID = dict(N2=61, N3=13, N3_body=5)
DEFAULT_GRID = dict(N2=201, N3=41, N3_body=9)


def trend(values, errors) -> dict:
    """Direction of a sweep curve: the sign of the least-squares slope of log(error) against the
    parameter (log-parameter for log-scale sweeps is applied by the caller), and the fraction of
    consecutive steps that go that way."""
    v = np.asarray(values, float)
    e = np.asarray(errors, float)
    ok = np.isfinite(v) & np.isfinite(e) & (e > 0)
    v, e = v[ok], e[ok]
    if len(v) < 3:
        return dict(sign=0, slope=float("nan"), monotone_fraction=float("nan"), n=int(len(v)))
    slope = float(np.polyfit(v, np.log(e), 1)[0])
    steps = np.sign(np.diff(e)) * np.sign(np.diff(v))
    sign = int(np.sign(slope))
    frac = float(np.mean(steps == sign)) if sign else 0.0
    return dict(sign=sign, slope=slope, monotone_fraction=frac, n=int(len(v)))


def check_claims(tables: dict) -> list[dict]:
    """For each of the paper's six claims, whether the sweep data bear it out (both u² and u³
    errors trend in the claimed direction)."""
    out = []
    for fig, param, sign, text in CLAIMS:
        t = tables.get(param)
        if t is None:
            continue
        x = np.asarray(t["values"], float)
        if param in LOG_PARAMS:
            x = np.log(x)
        rows = {}
        for comp in ("u2", "u3"):
            err = [np.nan if v is None else v for v in t["rel_" + comp]]
            rows[comp] = trend(x, err)
        verdict = all(rows[c]["sign"] == sign for c in rows)
        out.append(dict(figure=fig, param=param, claimed_sign=sign, claim=text, u2=rows["u2"],
                        u3=rows["u3"], borne_out=bool(verdict)))
    return out


def _write_csv(path, header, rows):
    from .io import atomic_write_text

    buf = _io.StringIO()
    w = csv.writer(buf)
    w.writerow(header)
    w.writerows(rows)
    atomic_write_text(path, buf.getvalue())


def _contact_csv(res, path):
    c = res.contact
    keys = [k for k in c if np.ndim(c[k]) == 1 and len(c[k]) == res.N2]
    _write_csv(path, keys, zip(*[np.asarray(c[k]).tolist() for k in keys]))


def run_paper(out, quick: bool = False, workers=None, scheduler=None, progress=True,
              base: Case | None = None, sweeps: dict | None = None) -> dict:
    """Run everything and write it under ``out``. Returns a dict of the numbers reported."""
    from . import plot, shell_model, two_body
    from .io import atomic_write_text, write_json, write_result
    from .sweep import paper_sweeps, sweep_many

    t0 = time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    base = base or replace(Case(), **(QUICK_GRID if quick else DEFAULT_GRID))
    log.info("paper: base case %s", {k: base.to_dict()[k] for k in ("N2", "N3", "N3_body")})

    report: dict = {"grid": {k: getattr(base, k) for k in ("N2", "N3", "N3_body")}}
    singles = {}
    for fig, model, mod, quoted in ((4, "shell", shell_model, PAPER_FIG4),
                                    (5, "two-body", two_body, PAPER_FIG5)):
        res = mod.solve(base)
        singles[model] = res
        write_result(res, out / "results", stem=f"fig{fig}_{model}")
        plot.plot_fields(res, out / f"fig{fig}_fields")
        plot.plot_contact(res, out / f"fig{fig}_contact")
        _contact_csv(res, out / f"fig{fig}_contact.csv")
        s = res.summary()
        report[f"fig{fig}"] = dict(model=model, max_abs_u2=s["max_abs_u2"], min_u3=s["min_u3"],
                                   limiting=s["limiting_equilibrium"], paper=quoted,
                                   solver=s["solver"])
        log.info("fig %d (%s): max|u2| %.4e, min u3 %.4e", fig, model,
                 s["max_abs_u2"]["value"], s["min_u3"]["value"])
    from .compare import relative_error

    report["default_relative_error"] = relative_error(singles["shell"], singles["two-body"])

    lists = sweeps if sweeps is not None else paper_sweeps(base)
    results = sweep_many(base, lists, task="compare", out=out / "sweeps", workers=workers,
                         scheduler=scheduler, progress=progress)
    tables = {}
    for fig, param, _, _ in CLAIMS:
        if param not in results:
            continue
        r = results[param]
        t = r.table()
        tables[param] = t
        r.to_csv(out / f"fig{fig}_{param}.csv")
        plot.plot_sweep(t, out / f"fig{fig}_{param}", param, log=param in LOG_PARAMS)
    report["claims"] = check_claims(tables)
    report["failed_cases"] = [dict(param=p, value=rec.get("value"), error=rec.get("error"))
                              for p, r in results.items() for rec in r.failed()]
    report["seconds"] = time.perf_counter() - t0
    write_json(out / "report.json", report)
    atomic_write_text(out / "report.md", render_report(report))
    log.info("paper: done in %.1f s, report in %s", report["seconds"], out / "report.md")
    return report


def _fmt_int(iv):
    return ", ".join(f"({a:.3f}, {b:.3f})" for a, b in iv) or "none"


def render_report(rep: dict) -> str:
    g = rep["grid"]
    lines = [
        "# shellfriction: the paper's figures regenerated",
        "",
        f"Grid: N2 = {g['N2']}, N3 = {g['N3']} (foundation), N3_body = {g['N3_body']} "
        f"(overlying body, Model B). Wall time {rep['seconds']:.0f} s.",
        "",
        "## Figs. 4 and 5: the default case",
        "",
        "| quantity | Model A (ours) | paper Fig. 4 | Model B (ours) | paper Fig. 5 |",
        "|---|---|---|---|---|",
    ]
    a, b = rep["fig4"], rep["fig5"]
    lines.append(f"| max abs(u2) (rad) | {a['max_abs_u2']['value']:.4e} at x2 = "
                 f"{a['max_abs_u2']['x2']:.3f} | {a['paper']['max_abs_u2']:.2e} at ±π/2 | "
                 f"{b['max_abs_u2']['value']:.4e} at x2 = {b['max_abs_u2']['x2']:.3f} | "
                 f"{b['paper']['max_abs_u2']:.2e} at ±π/2 |")
    lines.append(f"| min u3 (m) | {a['min_u3']['value']:.4e} at x2 = {a['min_u3']['x2']:.3f} | "
                 f"{a['paper']['min_u3']:.2e} at ±π/2 | {b['min_u3']['value']:.4e} at x2 = "
                 f"{b['min_u3']['x2']:.3f} | {b['paper']['min_u3']:.2e} at ±π/2 |")
    lines.append(f"| limiting equilibrium | {_fmt_int(a['limiting'])} | "
                 f"{_fmt_int(a['paper']['limiting'])} | {_fmt_int(b['limiting'])} | "
                 "whole contact region |")
    re = rep["default_relative_error"]
    lines += ["", f"Relative error at the default case: u2 {re['u2']:.4g}, u3 {re['u3']:.4g} "
              f"(max norm: {re['max_u2']:.4g}, {re['max_u3']:.4g}).", "",
              "## Figs. 6–11: the paper's trend claims", "",
              "| fig. | parameter | claim | u2 trend (slope, monotone steps) | "
              "u3 trend | borne out? |", "|---|---|---|---|---|---|"]
    for c in rep["claims"]:
        def tr(t):
            return f"{'up' if t['sign'] > 0 else 'down' if t['sign'] < 0 else '?'} " \
                   f"({t['slope']:.3g}, {t['monotone_fraction']:.0%})"
        lines.append(f"| {c['figure']} | {c['param']} | {c['claim']} | {tr(c['u2'])} | "
                     f"{tr(c['u3'])} | {'yes' if c['borne_out'] else '**no**'} |")
    if rep["failed_cases"]:
        lines += ["", "## Failed cases", ""]
        lines += [f"- {f['param']} = {f['value']}: {f['error']}" for f in rep["failed_cases"]]
    lines += ["", "Slopes are least-squares slopes of log(error) against the parameter (its log "
              "for nu_F, delta_h, delta_E); 'monotone steps' is the share of consecutive sweep "
              "points that move in that direction.", ""]
    return "\n".join(lines)
