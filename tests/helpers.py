"""Small shared test utilities."""

import numpy as np


def observed_order(hs, errs) -> float:
    """Least-squares slope of log(err) against log(h)."""
    return float(np.polyfit(np.log(hs), np.log(errs), 1)[0])


def plane_grid(N2, N3, x3_min, x3_max):
    """The plane (x², x³) grid over [-π/2, π/2] × [x3_min, x3_max] that the models use."""
    from shellfriction.fem.grid import StructuredGrid

    return StructuredGrid((N2, N3), (-0.5 * np.pi, x3_min), (0.5 * np.pi, x3_max), ("x2", "x3"))


def plane_chart(profile, L):
    """The foundation chart of a plane profile (the cylinder's cross-section)."""
    from shellfriction.geometry.chart import FoundationChart
    from shellfriction.geometry.surfaces import CrossSection

    return FoundationChart(CrossSection(profile), L)


def run(capsys, *argv):
    """``(exit status, stdout, stderr)`` of one in-process run of the command line
    (:func:`shellfriction.cli.commands.main`; argparse's SystemExit gives the status)."""
    from shellfriction.cli.commands import main

    capsys.readouterr()                               # drop anything captured before
    try:
        rc = main([str(a) for a in argv])
    except SystemExit as exc:                         # argparse: its errors and --help
        rc = exc.code
    out, err = capsys.readouterr()
    return rc, out, err


def load_script(path):
    """A script of the repository (benchmarks/, paper/) loaded as a module from its path (and
    registered in sys.modules under its stem, as its dataclasses need)."""
    import importlib.util
    import sys

    spec = importlib.util.spec_from_file_location(path.stem, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[path.stem] = mod
    spec.loader.exec_module(mod)
    return mod
