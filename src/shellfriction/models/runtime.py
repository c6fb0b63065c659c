"""The time a solve will take, estimated from its grid before anything runs (beside its memory,
:mod:`shellfriction.models.memory`), and a one-line warning when it is over a minute.

:func:`estimate_time` sums the terms that dominate each model's default path, in seconds on one
core of the 2-core x86-64 machine of the README's Performance tables (a busier or slower machine
takes longer; the estimate is meant to within a factor of about 2, enough to tell seconds from
minutes). With n the free DOFs of a body, N2 the contact nodes of the plane and m = N1 N2 N2 the
nodes of a 3D foundation:

* ``sparse``: assembly, nested-dissection factorisation and the contact face's Schur
  complement of each body, :data:`C_SPARSE` · n^1.4 (the growth measured, exponent 1.36-1.4);
* ``dense``: the contact face's dense work, :data:`C_DENSE` · N2³ (1 + N2/1000) per model: Model
  A's active-set cone QP (its iterations grow with N2, each a dense update), Model B's condensed
  Newton on dense interface systems (the extra factor: more steps and slower memory for the
  larger dense matrices, fitted on N2 = 501, 1001, 2501); Model B is :data:`HARD_FACTOR` times
  slower where the loads come near the capstan bound (the Tresca fixed point and its
  interior-point steps: the ratio's logarithm above :data:`HARD_SHARE` of the bound's);
* 3D: the whole solve, :data:`C_3D` · m^1.8 for Model A (anchored at 17 x 65 x 17; the measured
  growth from 13 x 49 x 13 to 33 x 129 x 33 is m^1.68, so the larger grids are overestimated a
  little, and more where the idle second core is used), :data:`B_OVER_A_3D` times that for
  Model B.

:func:`warn_if_long` issues :class:`~shellfriction.errors.LongRunWarning` (one line on the
command line) when the estimate exceeds :data:`LONG_RUN_SECONDS`.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

from ..config.case import Case, check_case
from ..errors import LongRunWarning

__all__ = ["TimeEstimate", "estimate_time", "warn_if_long", "time_text", "LONG_RUN_SECONDS",
           "C_SPARSE", "C_DENSE", "HARD_FACTOR", "HARD_SHARE", "C_3D", "B_OVER_A_3D"]

#: the estimate above which a solve warns that it will take a while
LONG_RUN_SECONDS = 60.0
#: s per n^1.4 of a 2D body's assembly, factorisation and Schur complement (n free DOFs)
C_SPARSE = 2.2e-7
#: s per N2³ (1 + N2/1000) of the dense contact work, by model
C_DENSE = {"shell": 0.6e-9, "two-body": 1.7e-9}
#: Model B near the capstan bound (log ratio over log bound above HARD_SHARE): this many times
HARD_FACTOR = 8.0
HARD_SHARE = 0.25
#: s per m^1.8 of a 3D Model A solve (m foundation nodes; 5.5 s at 17 x 65 x 17, one BLAS
#: thread, 2026-12-22: 206 s at 33 x 129 x 33, where one thread measured 190 s), and Model B's
#: factor on it (1.1-1.2 measured at 17 x 65 x 17 x 5)
C_3D = 5.52 / 18785 ** 1.8
B_OVER_A_3D = 1.2


@dataclass(frozen=True)
class TimeEstimate:
    """The estimated wall time of one solve: ``items`` maps each term (module docstring) to
    seconds."""

    model: str
    items: dict = field(default_factory=dict)

    @property
    def seconds(self) -> float:
        """The total, in seconds."""
        return float(sum(self.items.values()))

    def largest(self) -> str:
        """The name of the largest term."""
        return max(self.items, key=self.items.get)


def dense_size(case: Case) -> int:
    """The unknowns of a solve's largest dense block, from its grid: the contact face's
    displacements (Model A's Schur complement, Model B's interface jump), dim x face nodes;
    the size :func:`~shellfriction.solvers.threads.blas_limit` chooses its threads by."""
    g = case.grid
    return int(case.dim * g.N2 * (g.N1 if case.dim == 3 else 1))


def time_text(seconds: float) -> str:
    """A duration for a message.

    Parameters
    ----------
    seconds : float

    Returns
    -------
    str
        E.g. "45 s", "3.2 min", "1.5 h".
    """
    if seconds < 90:
        return f"{seconds:.2g} s" if seconds < 10 else f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.2g} min"
    return f"{seconds / 3600:.2g} h"


def _hard(case: Case) -> bool:
    """Model B near the capstan bound (its slow path): both end loads positive and unequal,
    log ratio above HARD_SHARE of log bound."""
    lo, hi = sorted((case.tau_0, case.tau_max))
    if lo <= 0 or lo == hi:
        return False
    from ..contact.capstan import capstan

    c = capstan(case)
    return c["log_ratio"] > HARD_SHARE * c["log_bound"]


def estimate_time(case: Case, model: str) -> TimeEstimate:
    """The estimated wall time of solving ``case`` with ``model`` (module docstring).

    Parameters
    ----------
    case : Case
    model : str
        "shell", "two-body" or "compare" (both).

    Returns
    -------
    TimeEstimate
        Arithmetic on the grid (and, for Model B with unequal loads, the capstan bound).
    """
    check_case(case)
    if model == "compare":
        a, b = estimate_time(case, "shell"), estimate_time(case, "two-body")
        items = {f"Model A {k}": v for k, v in a.items.items()}
        items.update({f"Model B {k}": v for k, v in b.items.items()})
        return TimeEstimate("compare", items)
    hard = model == "two-body" and _hard(case)
    if case.dim == 3:
        m = case.N1 * case.N2 * case.N3
        t = C_3D * m ** 1.8 * (B_OVER_A_3D if model == "two-body" else 1.0)
        return TimeEstimate(model, {"3D solve": t * (HARD_FACTOR if hard else 1.0)})
    N2 = case.N2
    n = [2 * N2 * (case.N3 - 1)] + ([2 * N2 * case.N3_body] if model == "two-body" else [])
    dense = C_DENSE[model] * N2 ** 3 * (1.0 + N2 / 1000.0) * (HARD_FACTOR if hard else 1.0)
    return TimeEstimate(model, {"sparse factorisation": C_SPARSE * sum(k ** 1.4 for k in n),
                                "dense contact work": dense})


def warn_if_long(case: Case, model: str, *, limit: float | None = None,
                 what: str = "") -> TimeEstimate:
    """Estimate the time; warn (:class:`~shellfriction.errors.LongRunWarning`, one line) when it
    exceeds ``limit`` seconds.

    Parameters
    ----------
    case : Case
    model : str
        As for :func:`estimate_time`.
    limit : float, optional
        Seconds (default :data:`LONG_RUN_SECONDS`).
    what : str
        What runs, for the message (default: the model and the grid).

    Returns
    -------
    TimeEstimate
    """
    est = estimate_time(case, model)
    limit = LONG_RUN_SECONDS if limit is None else limit
    if est.seconds > limit and math.isfinite(est.seconds):
        grid = (f"N1 x N2 x N3 = {case.N1} x {case.N2} x {case.N3}" if case.dim == 3
                else f"N2 x N3 = {case.N2} x {case.N3}")
        body = f", N3_body = {case.N3_body}" if model != "shell" else ""
        warnings.warn(f"{what or f'model {model!r} on grid {grid}{body}'} will take about "
                      f"{time_text(est.seconds)} (estimated; mostly the {est.largest()}); "
                      "a coarser grid gives a quick look", LongRunWarning, stacklevel=2)
    return est
