"""The command line: ``shellfriction solve | compare | sweep | plot | paper``.

Every user error (a bad parameter, an unreadable file, an invalid geometry) ends with one line
``shellfriction: error: …`` naming the parameter, its value and its valid range, exit status 2;
a solver failure exits with status 3 and says what failed. No traceback unless ``--verbose``.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys
from pathlib import Path

from .errors import ParameterError, ShellFrictionError, SolverError

log = logging.getLogger("shellfriction")


def _case_args(p):
    p.add_argument("config", nargs="?", help="TOML case file (default: the paper's Fig. 4 case)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a parameter (repeatable), e.g. --set nu_F=0.5 --set N2=401")
    p.add_argument("--preset", default="paper", help="preset case: paper, fig4, fig5")


def _common(p):
    g = p.add_mutually_exclusive_group()
    g.add_argument("-q", "--quiet", action="store_true", help="only errors on stderr")
    g.add_argument("-v", "--verbose", action="store_true", help="debug output and tracebacks")


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="shellfriction", description=__doc__.splitlines()[0])
    from . import __version__

    ap.add_argument("--version", action="version", version=f"shellfriction {__version__}")
    sub = ap.add_subparsers(dest="command", required=True)

    p = sub.add_parser("solve", help="solve one case with Model A (shell) or B (two-body)")
    p.add_argument("--model", default="shell", choices=["shell", "two-body"])
    _case_args(p)
    p.add_argument("--json", action="store_true", help="print the JSON summary on stdout")
    p.add_argument("--out", type=Path, help="write <model>.nc, .vts, .json (and plots) here")
    p.add_argument("--plot", action="store_true", help="with --out: also write the plots")
    _common(p)

    p = sub.add_parser("compare", help="solve both models and print the relative errors")
    _case_args(p)
    p.add_argument("--json", action="store_true")
    p.add_argument("--out", type=Path)
    _common(p)

    p = sub.add_parser("sweep", help="sweep one parameter (any key or delta_* key)")
    p.add_argument("--param", required=True)
    p.add_argument("--values", required=True, help="comma-separated values, e.g. 0.1,1,10")
    _case_args(p)
    p.add_argument("--task", default="compare", choices=["compare", "shell", "two-body"])
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--workers", type=int, default=None)
    p.add_argument("--scheduler", default=None, help="Dask scheduler address tcp://host:port")
    p.add_argument("--no-resume", action="store_true", help="recompute finished cases")
    p.add_argument("--plot", action="store_true", help="also plot the relative-error curves")
    _common(p)

    p = sub.add_parser("plot", help="plot a result file (.nc) or a sweep directory")
    p.add_argument("path", type=Path)
    p.add_argument("--out", type=Path, default=None)
    _common(p)

    p = sub.add_parser("paper", help="regenerate the paper's Figs. 4-11 and a report")
    p.add_argument("--out", type=Path, default=Path("results"))
    p.add_argument("--quick", action="store_true", help="a coarse grid (a few minutes)")
    p.add_argument("--workers", type=int, default=None)
    p.add_argument("--scheduler", default=None)
    _common(p)
    return ap


def _case(ns):
    from .config import build_case

    return build_case(ns.config, ns.overrides, preset=ns.preset)


def _values(text: str) -> list[float]:
    out = []
    for item in text.split(","):
        item = item.strip()
        if not item:
            continue
        try:
            out.append(float(item))
        except ValueError:
            raise ParameterError("--values", text, "a comma-separated list of numbers") from None
    if not out:
        raise ParameterError("--values", text, "a non-empty comma-separated list of numbers")
    return out


def _emit(obj):
    from .io import _dumps

    sys.stdout.write(_dumps(obj) + "\n")


def cmd_solve(ns):
    from .api import solve

    case = _case(ns)
    res = solve(case, model=ns.model)
    if ns.out:
        from .io import write_result

        paths = write_result(res, ns.out)
        if ns.plot:
            from .plot import plot_result

            plot_result(res, ns.out)
        log.info("wrote %s", ", ".join(str(p) for p in paths.values()))
    s = res.summary()
    if ns.json:
        _emit(s)
    else:
        log.warning("%s: max|u2| = %.4e rad at x2 = %.4f; min u3 = %.4e m at x2 = %.4f; "
                    "limiting equilibrium on %s; %s in %d iterations, %.2f s", s["model"],
                    s["max_abs_u2"]["value"], s["max_abs_u2"]["x2"], s["min_u3"]["value"],
                    s["min_u3"]["x2"], s["limiting_equilibrium"], s["solver"]["status"],
                    s["solver"]["iterations"], s["solver"]["seconds"])


def cmd_compare(ns):
    from .api import compare

    c = compare(_case(ns))
    s = c.summary()
    if ns.out:
        from .io import write_json, write_result

        write_result(c.shell, ns.out)
        write_result(c.two_body, ns.out)
        write_json(Path(ns.out) / "compare.json", s)
    if ns.json:
        _emit(s)
    else:
        log.warning("relative error: u2 %.4g, u3 %.4g (max norm: u2 %.4g, u3 %.4g)",
                    s["relative_error"]["u2"], s["relative_error"]["u3"],
                    s["max_norm_error"]["u2"], s["max_norm_error"]["u3"])


def cmd_sweep(ns):
    from .sweep import sweep

    case = _case(ns)
    res = sweep(case, ns.param, _values(ns.values), task=ns.task, out=ns.out,
                workers=ns.workers, scheduler=ns.scheduler, resume=not ns.no_resume,
                progress=not ns.quiet)
    res.to_csv(Path(ns.out) / "table.csv")
    if ns.plot:
        from .plot import plot_sweep

        plot_sweep(res.table(), Path(ns.out) / f"sweep_{ns.param}", ns.param,
                   log=ns.param in ("nu_F", "delta_h", "delta_E"))
    failed = res.failed()
    log.warning("%d of %d cases ok; results in %s", int(res.ok.sum()), len(res.values), ns.out)
    for r in failed:
        log.warning("failed: %s = %s: %s", ns.param, r.get("value"), r.get("error"))
    return 1 if failed and not res.ok.any() else 0


def cmd_plot(ns):
    path = ns.path
    if not path.exists():
        raise ParameterError("path", str(path), "an existing result file (.nc) or sweep directory")
    from . import plot

    if path.is_dir():
        import csv

        table_path = path / "table.csv"
        if not table_path.exists():
            raise ParameterError("path", str(path), "a sweep directory containing table.csv")

        def num(v):
            return None if v in (None, "", "None") else float(v)

        try:
            with open(table_path, newline="") as fh:
                reader = csv.DictReader(fh)
                rows, header = list(reader), list(reader.fieldnames or [])
            manifest = (json.loads((path / "manifest.json").read_text())
                        if (path / "manifest.json").exists() else {})
            # SweepResult.to_csv names the x column after the swept parameter (first column)
            param = manifest.get("param") or (header[0] if header else "value")
            xcol = next((k for k in ("values", param) if k in header), None)
            if xcol is None:
                raise ValueError(f"table.csv has no {param!r} column")
            table = {"values": [num(r.get(xcol)) for r in rows],
                     "rel_u2": [num(r.get("rel_u2")) for r in rows],
                     "rel_u3": [num(r.get("rel_u3")) for r in rows]}
        except (OSError, ValueError, AttributeError) as exc:
            why = (str(exc).splitlines() or [""])[0]
            raise ParameterError("path", str(path), "a sweep directory written by "
                                 "'shellfriction sweep'", why) from None
        outdir = ns.out or path
        outdir.mkdir(parents=True, exist_ok=True)   # plot_sweep expects an existing directory
        out = plot.plot_sweep(table, outdir / f"sweep_{param}", param,
                              log=param in ("nu_F", "delta_h", "delta_E"))
    else:
        from .io import read_netcdf

        try:
            res = read_netcdf(path)
        except (OSError, ValueError) as exc:
            raise ParameterError("path", str(path), "a shellfriction result file (.nc)",
                                 str(exc).splitlines()[0]) from None
        out = plot.plot_result(res, ns.out or path.parent)
    for p in out:
        log.info("wrote %s", p)


def cmd_paper(ns):
    from .paper import run_paper

    run_paper(ns.out, quick=ns.quick, workers=ns.workers, scheduler=ns.scheduler,
              progress=not ns.quiet)


def _pin_blas():
    """One BLAS thread unless the user asked for more: on small machines oversubscribed BLAS
    threads made the dense contact-row QP 5-40x slower (measured; see benchmarks/)."""
    text = os.environ.get("SHELLFRICTION_BLAS_THREADS", "1")
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise ParameterError("SHELLFRICTION_BLAS_THREADS", text,
                             "a positive integer (environment variable)")
    try:
        from threadpoolctl import threadpool_limits

        threadpool_limits(limits=n, user_api="blas")
    except ImportError:  # pragma: no cover - a declared dependency
        pass


COMMANDS = {"solve": cmd_solve, "compare": cmd_compare, "sweep": cmd_sweep, "plot": cmd_plot,
            "paper": cmd_paper}


class _StderrHandler(logging.StreamHandler):
    """A handler writing to the *current* ``sys.stderr`` (not the one at the first call of
    :func:`main`), so that repeated in-process calls with a redirected stderr (pytest's capsys,
    notebooks) do not write to a stale, possibly closed, stream."""

    def __init__(self):
        logging.Handler.__init__(self)

    @property
    def stream(self):
        return sys.stderr

    @stream.setter
    def stream(self, value):             # StreamHandler.setStream assigns it; ignore
        pass


def main(argv=None) -> int:
    ap = build_parser()
    ns = ap.parse_args(argv)
    level = logging.ERROR if ns.quiet else (logging.DEBUG if ns.verbose else logging.INFO)
    if not log.handlers:                 # configure our logger only (not the root: libraries
        h = _StderrHandler()             # such as fontTools log at INFO)
        h.setFormatter(logging.Formatter("%(message)s"))
        log.addHandler(h)
        log.propagate = False
    log.setLevel(level)
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")        # inherited by sweep workers
    try:
        _pin_blas()
        return int(COMMANDS[ns.command](ns) or 0)
    except KeyboardInterrupt:
        print("shellfriction: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:             # one line and no traceback unless --verbose
        if ns.verbose:
            raise
        prefix, code = _classify(exc)
        first = (str(exc).splitlines() or [""])[0]
        if code == 1:                    # unexpected, e.g. a singular factorisation
            first = f"{type(exc).__name__}: {first} (rerun with --verbose for the traceback)"
        print(f"shellfriction: {prefix}: {first}", file=sys.stderr)
        return code


def _classify(exc) -> tuple[str, int]:
    """(message prefix, exit status): user errors 2, solver failures 3, anything else 1."""
    if isinstance(exc, SolverError):
        return "solver failed", 3
    if isinstance(exc, (ShellFrictionError, ImportError)):   # incl. ParameterError
        return "error", 2
    return "failed", 1

if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
