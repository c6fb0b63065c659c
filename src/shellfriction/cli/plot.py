"""``shellfriction plot``: the figures of a result file (.nc) or of a sweep directory."""

from __future__ import annotations

import logging
from pathlib import Path

from ..errors import ParameterError, ResourceError
from .options import HELP_FORMAT, common_args, out_dir, out_path, units_arg

log = logging.getLogger("shellfriction")


def add_plot(sub, epilog) -> None:
    """The ``plot`` subcommand's arguments."""
    p = sub.add_parser("plot", help="plot a result file (.nc) or a sweep directory",
                       formatter_class=HELP_FORMAT)
    p.add_argument("path", type=Path)
    p.add_argument("--out", type=out_path, default=None, metavar="DIR",
                   help="where the figures go (default: beside the file / in the directory)")
    units_arg(p)
    common_args(p)


def plot_sweep_dir(path: Path, outdir: Path):
    """The figure of a sweep directory (its manifest, else its table.csv). The figure is named
    after the swept parameter, which is checked against the case's keys
    (:func:`~shellfriction.studies.plan.check_param`) wherever it is read from."""
    from ..plotting import figures as plot
    from ..studies.plan import check_param
    from ..studies.sweep import SweepResult

    why_not = "a sweep directory written by 'shellfriction sweep'"
    base = None
    if (path / "manifest.json").exists():
        try:
            res = SweepResult.from_dir(path)
        except (ValueError, KeyError, TypeError, AttributeError) as exc:
            raise ParameterError("path", str(path), why_not,
                                 (str(exc).splitlines() or [""])[0]) from None
        table, param, base = res.table(), res.param, res.base_case
    else:
        table_path = path / "table.csv"
        if not table_path.exists():
            raise ParameterError("path", str(path), "a sweep directory (with manifest.json or "
                                 "table.csv)")
        table, param = _read_table(table_path, path, why_not)
        check_param(param)
    outdir.mkdir(parents=True, exist_ok=True)
    return plot.plot_sweep(table, outdir / f"sweep_{param}", param,   # plot.PARAMS' scale
                           base_case=base)


def _read_table(table_path: Path, path: Path, why_not: str) -> tuple[dict, str]:
    """(the table's columns, the swept parameter: its first column's name) of a table.csv."""
    import csv

    def num(v):
        return None if v in (None, "", "None") else float(v)

    try:
        with open(table_path, newline="") as fh:
            reader = csv.DictReader(fh)
            rows, header = list(reader), list(reader.fieldnames or [])
        # SweepResult.to_csv names the x column after the swept parameter (first column)
        param = header[0] if header else "value"
        table = {"values": [num(r.get(param)) for r in rows]} | {
            k: [num(r.get(k)) for r in rows] for k in header[1:] if k not in ("status", "error")}
    except (OSError, ValueError, AttributeError, TypeError, csv.Error) as exc:
        why = (str(exc).splitlines() or [""])[0]
        raise ParameterError("path", str(path), why_not, why) from None
    return table, param


def run_plot(ns):
    """Plot a result file or a sweep directory."""
    path = ns.path
    if not path.exists():
        raise ParameterError("path", str(path), "an existing result file (.nc) or sweep directory")
    out_dir(ns.out)
    from ..plotting import figures as plot

    if path.is_dir():
        out = plot_sweep_dir(path, ns.out or path)
    else:
        from ..results.files import read_netcdf

        try:
            res = read_netcdf(path)
        except (ImportError, ResourceError):
            raise
        except Exception as exc:             # noqa: BLE001 - any unreadable / foreign file
            why = (str(exc).splitlines() or [type(exc).__name__])[0]
            raise ParameterError("path", str(path), "a shellfriction result file (.nc)",
                                 f"{type(exc).__name__}: {why}") from None
        out = plot.plot_result(res, ns.out or path.parent, units=ns.units)
    for p in out:
        log.info("wrote %s", p)
