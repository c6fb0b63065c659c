"""The Python API, as clean as the command line.

>>> from shellfriction import Case, solve, compare
>>> case = Case(N2=41, N3=11)                    # the paper's Fig. 4 case on a coarse grid
>>> res = solve(case, model="shell")             # Model A, exact KKT point
>>> res.solver.status
'converged'
>>> round(res.summary()["max_abs_u2"]["value"] * 1e4, 2)   # rad, at x2 = ±π/2
1.68
"""

from __future__ import annotations

from .config import Case, build_case
from .errors import ParameterError

MODELS = ("shell", "two-body")


def solve(case: Case, model: str = "shell", **options):
    """Solve one case with Model A (``model="shell"``) or Model B (``"two-body"``) and return a
    :class:`~shellfriction.results.Result`.

    >>> from shellfriction import Case, solve
    >>> r = solve(Case(N2=31, N3=9), model="shell")
    >>> r.limiting_intervals()[0][0] < 0      # limiting equilibrium on the left half too
    True
    """
    if model == "shell":
        from . import shell_model

        return shell_model.solve(case, **options)
    if model in ("two-body", "two_body", "kikuchi-oden"):
        from . import two_body

        return two_body.solve(case, **options)
    raise ParameterError("model", model, "one of: shell, two-body")


def compare(case: Case, grid=None):
    """Solve both models and return a :class:`~shellfriction.compare.Comparison` with the paper's
    relative error between the foundation fields.

    >>> from shellfriction import Case, compare
    >>> c = compare(Case(N2=31, N3=9, N3_body=5))
    >>> sorted(c.relative_error)
    ['u2', 'u3']
    """
    from .compare import compare as _compare

    return _compare(case, grid)


def sweep(case: Case, param: str, values, **options):
    """Run ``task`` (default "compare") for ``case.with_param(param, v)`` for every value, on a
    process pool (default), a given executor, or a Dask cluster (``scheduler="tcp://…"``).
    See :func:`shellfriction.sweep.sweep`.

    >>> from shellfriction import Case, sweep
    >>> s = sweep(Case(N2=21, N3=7), "nu_F", [1.0, 10.0], task="shell", workers=1, progress=False)
    >>> s.ok.tolist()
    [True, True]
    """
    from .sweep import sweep as _sweep

    return _sweep(case, param, values, **options)


__all__ = ["Case", "build_case", "solve", "compare", "sweep", "MODELS"]
