"""``shellfriction paper``: the paper's Figs. 4-11 and a report."""

from __future__ import annotations

from pathlib import Path

from .options import (HELP_FORMAT, common_args, memory_arg, memory_option, out_dir, out_path,
                      units_arg)
from .parser import positive_int


def add_paper(sub, epilog) -> None:
    """The ``paper`` subcommand's arguments."""
    p = sub.add_parser("paper", help="regenerate the paper's Figs. 4-11 and a report",
                       formatter_class=HELP_FORMAT)
    p.add_argument("--out", type=out_path, default=Path("results"), metavar="DIR",
                   help="output directory (default: results)")
    p.add_argument("--quick", action="store_true", help="a coarse grid (a few minutes)")
    p.add_argument("--workers", type=positive_int, default=None,
                   help="worker processes of the local pool (default: one per core)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run the sweeps on a Dask cluster: tcp://host:port, or 'local' to "
                   "start one on this machine")
    units_arg(p)
    memory_arg(p)
    common_args(p)


def run_paper(ns):
    """Regenerate the paper's figures and report in --out."""
    from ..studies import paper

    out_dir(ns.out)
    kw = memory_option(paper.run_paper, ns)
    paper.run_paper(ns.out, quick=ns.quick, workers=ns.workers, scheduler=ns.scheduler,
              progress=not ns.quiet, units=ns.units, **kw)
