"""The friction limit of a case: the largest load ratio τ_max/τ₀ at which Model B has a static
equilibrium held by friction (a capstan test run forwards), found by a bracketing search on
Model B's existence classification; and what Model A implies instead.

One solve is classified by :func:`classify` (Model B's own classification,
:mod:`shellfriction.models.model_b.solver`):

* ``held``: converged, and friction holds the body: a stick node remains (or, in the plane,
  slips of both signs: a point between two nodes stays put);
* ``capstan``: no static equilibrium, the ratio exceeds e^{ν_F θ} (Euler–Eytelwein);
* ``rigid-sliding``: no static equilibrium below that bound (the fixed point on the friction
  bounds ends with no stick node, the body held only by the regularising spring);
* ``slides-one-way``: converged, but every node slides, all one way (no stick node, and some
  direction has every slip on its side: in the plane, slips of one sign): on a non-circular
  profile the linear model then "holds" the body only by its elastic resistance to sliding
  along the profile, the state Model B refuses above the capstan bound; the strip has started
  to slide (in 3D also, e.g., along the axis of a tapering limb);
* any other failure of the solver is not a classification: it is raised
  (:class:`~shellfriction.errors.ConvergenceError`), since the search cannot tell on which side
  of the limit it lies.

The search (:func:`bracket`) runs on s = ln ln(τ_max/τ₀) (a relative resolution of the
exponent ln(τ_max/τ₀), which is ν_F θ for a thin body): from just below the rod estimate of
:func:`shellfriction.contact.capstan.bounds` it steps out (0.02, doubling) until the
classification changes, then bisects until the bracket's width in s is at most ``rtol``. The
result is the largest ratio found held (``ratio``), the bracket [held, not held] and the number
of solves. The ratio is set by the loads: τ_max = ratio · τ₀ (the case's τ₀ > 0; its τ_max is
replaced). Both friction laws are positively homogeneous in the loads (Kikuchi–Oden up to its
ε), so the limit does not depend on τ₀.

Model A (:func:`shell_limit`) has a solution for every load (Theorem 1), so it has no such
limit. What it implies instead is reported as a different quantity: the smallest ratio at which
its whole contact is at limiting equilibrium (every node on the boundary of Hypothesis 1's
cone), found by the same search, or None where no ratio up to the largest the case accepts
reaches it.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..config.case import MAX_LOAD_RATIO, Case, check_case
from ..config.validate import LIMIT_RTOL
from ..contact.capstan import bounds, capstan
from ..errors import ConvergenceError, ParameterError, SolverError
from ..results.result import Result
from .model_b import solver as two_body
from .model_b.interface import LAWS

__all__ = ["RTOL", "STEP", "MAX_SOLVES", "REASONS", "Probe", "Limit", "classify", "held_by",
           "ratio_case", "ratio_cap", "check_ratio", "bracket", "one_way", "friction_limit", "shell_limit",
           "shell_full_limiting"]

#: the bracket's width in s = ln ln(ratio) (forwards) or ln ν_F (inverse) at which the search
#: stops: the limit's exponent to 0.1 % (:data:`shellfriction.config.validate.LIMIT_RTOL`, where
#: the command line's default reads it without loading the models)
RTOL = LIMIT_RTOL
#: the first step out of the estimate, in s (doubled until the classification changes)
STEP = 0.02
#: the most solves of one search (a guard: the steps and the bisection need about 10-30)
MAX_SOLVES = 60
#: the classifications of one solve
REASONS = ("held", "capstan", "rigid-sliding", "slides-one-way")
#: the smallest exponent ln(ratio) the forward search looks at
MIN_EXPONENT = 1e-9


@dataclass
class Probe:
    """One solve of a search: the ``value`` set (a ratio, or ν_F for the inverse), whether it
    was ``held``, the classification (one of :data:`REASONS`) and the seconds it took."""

    value: float
    held: bool
    reason: str
    seconds: float

    def to_dict(self) -> dict:
        """The probe as plain JSON-able numbers."""
        return dict(value=float(self.value), held=bool(self.held), reason=self.reason,
                    seconds=float(self.seconds))


# ================================================================ one solve, classified
def held_by(res: Result, case: Case | None = None) -> bool:
    """Whether friction holds the body in a converged Model B result.

    Parameters
    ----------
    res : Result
        A converged Model B result.
    case : Case, optional
        Its case: in 3D the slips are compared in physical components (|∂_ασ| s^α).

    Returns
    -------
    bool
        True where a contact node sticks, or where no direction has every slip on its side
        (the origin lies in the convex hull of the slips: some point of the interface stays
        put; in the plane, slips of both signs); False where every node slides one way
        (:func:`classify`), e.g. a strip sliding as a whole along a tapering limb.
    """
    ct = res.contact
    if np.any(np.asarray(ct["state"]) == 0):
        return True
    if res.dim == 2:
        gap = np.asarray(ct["gap"])
        return not (np.all(gap > 0) or np.all(gap < 0))
    S = np.array([np.ravel(np.asarray(ct[f"v{k}"]) - np.asarray(ct[f"u{k}"])) for k in (1, 2)])
    if case is not None:
        X = np.array(np.broadcast_arrays(np.asarray(ct["x1"])[:, None],
                                         np.asarray(ct["x2"])[None, :])).reshape(2, -1)
        a = case.chart().surface_chart.at(X).a
        S = S * np.sqrt(np.array([a[0, 0], a[1, 1]]))
    return not one_way(S.T)


def one_way(S) -> bool:
    """Whether some direction d has s·d > 0 for every row s of S (n, m): a linear
    feasibility problem, S d >= 1, solved by scipy's HiGHS."""
    from scipy.optimize import linprog

    S = np.asarray(S, float)
    S = S / max(float(np.abs(S).max()), 1e-300)
    out = linprog(np.zeros(S.shape[1]), A_ub=-S, b_ub=-np.ones(S.shape[0]),
                  bounds=[(None, None)] * S.shape[1], method="highs")
    return out.status == 0


def classify(case: Case, law: str) -> tuple[Probe, Result | None]:
    """Solve Model B once and classify the outcome (module docstring).

    Parameters
    ----------
    case : Case
    law : str
        "coulomb" or "kikuchi-oden".

    Returns
    -------
    (Probe, Result or None)
        The probe (its ``value`` is the case's ratio τ_max/τ₀) and the converged result (None
        where no static equilibrium exists).

    Raises
    ------
    ConvergenceError
        Where the solver failed although an equilibrium may exist (Model B's third kind of
        failure) for ``law`` and again for the other law (the same equilibrium up to
        Kikuchi–Oden's ε, solved from other starts): the search cannot place that ratio.
    """
    t0 = time.perf_counter()
    ratio = float(case.tau_max) / float(case.tau_0)
    first = None
    for attempt in (law, *(other for other in LAWS if other != law)):
        try:
            res = two_body.solve(case, friction_law=attempt)
        except ConvergenceError as exc:
            reason = _no_equilibrium(case, exc)
            if reason is not None:
                return Probe(ratio, False, reason, time.perf_counter() - t0), None
            first = first or exc
            continue
        held = held_by(res, case)
        return Probe(ratio, held, "held" if held else "slides-one-way",
                     time.perf_counter() - t0), res
    raise ConvergenceError(f"friction limit: the two-body solve at tau_max/tau_0 = {ratio:.6g} "
                           f"failed without a diagnosis for both laws, so the search cannot "
                           f"place it: {first}", first.result) from None


def _no_equilibrium(case: Case, exc: ConvergenceError) -> str | None:
    """The reason Model B gives for a failure where no static equilibrium exists, or None."""
    c = capstan(case)
    if np.isfinite(c["ratio"]) and c["ratio"] > c["bound"]:
        return "capstan"
    dg = (exc.result.extra.get("diagnosis") if exc.result is not None else None) or {}
    return "rigid-sliding" if dg.get("rigid_sliding") else None


# ================================================================ the ratio of a case
def ratio_cap(case: Case) -> float:
    """The largest ratio the case accepts: τ_max = ratio · τ₀ ≤ MAX_LOAD_RATIO · Ē."""
    return MAX_LOAD_RATIO * float(case.E_bar) / float(case.tau_0)


def check_ratio(case: Case, ratio, name: str = "ratio") -> float:
    """A measured or requested load ratio, checked.

    Parameters
    ----------
    case : Case
        Its τ₀ must be > 0 (the ratio sets τ_max = ratio · τ₀).
    ratio : float
        τ_max/τ₀.
    name : str
        The parameter's name in the error.

    Returns
    -------
    float

    Raises
    ------
    ParameterError
        For τ₀ ≤ 0, a ratio that is not a finite number > 1, or one whose τ_max the case
        refuses (above MAX_LOAD_RATIO · Ē).
    """
    if not float(case.tau_0) > 0:
        raise ParameterError("tau_0", case.tau_0, "(0, inf) N/m^2 for a capstan test",
                             "the ratio sets tau_max = ratio * tau_0")
    cap = ratio_cap(case)
    if isinstance(ratio, bool):
        raise ParameterError(name, ratio, f"(1, {cap:g}]", "expected a number")
    try:
        r = float(ratio)
    except (TypeError, ValueError):
        raise ParameterError(name, ratio, f"(1, {cap:g}]", "expected a number") from None
    if not math.isfinite(r) or r <= 1.0:
        raise ParameterError(name, ratio, f"(1, {cap:g}]", "tau_max/tau_0 of a capstan test "
                             "is a finite number above 1")
    if r > cap:
        raise ParameterError(name, ratio, f"(1, {cap:g}] for tau_0 = {case.tau_0:g} N/m^2 and "
                             f"E_bar = {case.E_bar:g} Pa", "tau_max = ratio * tau_0 must stay "
                             f"below {MAX_LOAD_RATIO:g} times the foundation's modulus")
    return r


def ratio_case(case: Case, ratio: float) -> Case:
    """The case with τ_max = ratio · τ₀ (checked by :func:`check_ratio`)."""
    return case.replace(tau_max=check_ratio(case, ratio) * float(case.tau_0))


# ================================================================ the search
def bracket(below, s0: float, s_min: float, s_max: float, *, rtol: float = RTOL,
            step: float = STEP) -> tuple[float | None, float | None]:
    """Bracket the threshold of a monotone test on [s_min, s_max].

    Parameters
    ----------
    below : callable
        ``below(s) -> bool``: True on the lower side of the threshold.
    s0 : float
        The first point (an estimate of the threshold).
    s_min, s_max : float
        The search range.
    rtol : float
        The bracket's width at which the bisection stops.
    step : float
        The first step out of s0 (doubled until the test changes).

    Returns
    -------
    (float or None, float or None)
        (s_lo, s_hi) with ``below(s_lo)`` True and ``below(s_hi)`` False, s_hi - s_lo ≤ rtol;
        s_hi is None where the test is True up to s_max, s_lo None where it is False down to
        s_min.
    """
    s = min(max(s0, s_min), s_max)
    lo = hi = None
    if below(s):
        lo = s
    else:
        hi = s
    d = step
    while lo is None or hi is None:
        if hi is None:
            if lo >= s_max:
                return lo, None
            s = min(lo + d, s_max)
        else:
            if hi <= s_min:
                return None, hi
            s = max(hi - d, s_min)
        if below(s):
            lo = s
        else:
            hi = s
        d *= 2.0
    while hi - lo > rtol:
        mid = 0.5 * (lo + hi)
        if below(mid):
            lo = mid
        else:
            hi = mid
    return lo, hi


class _Counter:
    """The probes of one search, with the guard :data:`MAX_SOLVES`."""

    def __init__(self, max_solves: int):
        self.probes: list[Probe] = []
        self.max_solves = int(max_solves)

    def add(self, probe: Probe) -> None:
        """Record a probe (SolverError beyond the guard)."""
        if len(self.probes) >= self.max_solves:
            raise SolverError(f"friction limit: no bracket within {self.max_solves} solves "
                              "(a classification that is not monotone in the ratio?)")
        self.probes.append(probe)


@dataclass
class Limit:
    """A limit found by :func:`friction_limit` (Model B) or :func:`shell_limit` (Model A).

    ``ratio`` is the largest ratio found held (Model B), or the smallest at which the whole
    contact is at limiting equilibrium (Model A; None where no ratio reaches it);
    ``bracket`` = [on the lower side, on the upper side] (an end None where the search met the
    end of its range); ``quantity`` says in words which of the two it is."""

    model: str
    law: str | None
    ratio: float | None
    bracket: list
    quantity: str
    bounds: dict
    probes: list = field(default_factory=list)
    rtol: float = RTOL
    result: Result | None = None
    note: str = ""
    extra: dict = field(default_factory=dict)

    @property
    def n_solves(self) -> int:
        """The number of solves of the search."""
        return len(self.probes)

    def summary(self) -> dict:
        """The JSON summary (``shellfriction limit --json``)."""
        return dict(model=self.model, law=self.law, ratio=self.ratio, bracket=self.bracket,
                    n_solves=self.n_solves, quantity=self.quantity, bounds=self.bounds,
                    rtol=self.rtol, note=self.note, probes=[p.to_dict() for p in self.probes],
                    **self.extra)


def _ratio(s):
    return None if s is None else float(math.exp(math.exp(s)))


def _at(case: Case, s: float) -> Case:
    """The case at s = ln ln(ratio), its τ_max kept within the case's load range."""
    return case.replace(tau_max=min(_ratio(s) * float(case.tau_0),
                                    MAX_LOAD_RATIO * float(case.E_bar)))


def _range(case: Case) -> tuple[float, float]:
    cap = ratio_cap(case)
    if not cap > 1.0:
        check_ratio(case, 1.0 + 1e-12)               # raises, naming tau_0 or the ratio's range
    return math.log(MIN_EXPONENT), math.log(math.log(cap))


def friction_limit(case: Case, law: str | None = None, *, rtol: float = RTOL,
                   max_solves: int = MAX_SOLVES) -> Limit:
    """The largest τ_max/τ₀ at which Model B has a static equilibrium held by friction.

    Parameters
    ----------
    case : Case
        Its τ₀ > 0; its τ_max is replaced by ratio · τ₀.
    law : str, optional
        "coulomb" or "kikuchi-oden" (default: the case's ``friction_law``).
    rtol : float
        The bracket's width in ln ln(ratio) (the limit's exponent to ``rtol`` relative).
    max_solves : int
        A guard on the number of solves.

    Returns
    -------
    Limit
        With the held result at ``ratio`` (``result``) and the closed forms of
        :func:`shellfriction.contact.capstan.bounds`.

    Raises
    ------
    ConvergenceError
        A solve failed without Model B's diagnosis. (Where no ratio above 1 + 1e-9 is held,
        ``ratio`` is None and ``note`` says so.)
    """
    check_case(case)
    law = law or case.friction_law
    if law not in LAWS:
        raise ParameterError("law", law, "one of: " + ", ".join(LAWS))
    check_ratio(case, 1.0 + 1e-12)
    b = bounds(case)
    s_min, s_max = _range(case)
    runs = _Counter(max_solves)
    held: dict[float, Result] = {}

    def below(s):
        probe, res = classify(_at(case, s), law)
        runs.add(probe)
        if probe.held:
            held[s] = res
        return probe.held

    s0 = math.log(max(math.log(b["rod"]), MIN_EXPONENT)) - 0.3 * STEP
    lo, hi = bracket(below, s0, s_min, s_max, rtol=rtol)
    if lo is None:
        note = (f"no ratio down to {_ratio(hi):.12g} is held by friction: the body slides as a "
                "whole (e.g. along the axis of a tapering surface)")
    elif hi is None:
        note = f"held up to the largest ratio the case accepts (tau_max <= {MAX_LOAD_RATIO:g} E_bar)"
    else:
        note = ""
    return Limit(model="two-body", law=law, ratio=_ratio(lo), bracket=[_ratio(lo), _ratio(hi)],
                 quantity=f"the largest tau_max/tau_0 with a static equilibrium held by "
                 f"friction (Model B, {law})", bounds=b, probes=runs.probes,
                 rtol=rtol, result=held.get(lo), note=note)


# ================================================================ Model A
def shell_full_limiting(case: Case) -> tuple[Probe, Result]:
    """Solve Model A once: is its whole contact at limiting equilibrium?

    Parameters
    ----------
    case : Case

    Returns
    -------
    (Probe, Result)
        ``held`` of the probe is True where every contact node is on the boundary of
        Hypothesis 1's cone (limiting or apex: ``Result.limiting_fraction() == 1``).
    """
    from .model_a import solve as shell_solve

    t0 = time.perf_counter()
    res = shell_solve(case)
    full = res.limiting_fraction() >= 1.0
    return Probe(float(case.tau_max) / float(case.tau_0), full,
                 "whole contact limiting" if full else "bonded nodes remain",
                 time.perf_counter() - t0), res


def shell_limit(case: Case, *, rtol: float = RTOL, max_solves: int = MAX_SOLVES) -> Limit:
    """What Model A implies in place of a friction limit (module docstring): the smallest
    τ_max/τ₀ at which its whole contact is at limiting equilibrium.

    Parameters
    ----------
    case : Case
        Its τ₀ > 0; its τ_max is replaced by ratio · τ₀.
    rtol : float
        The bracket's width in ln ln(ratio).
    max_solves : int
        A guard on the number of solves.

    Returns
    -------
    Limit
        ``ratio`` None where no ratio up to the case's largest reaches it; ``extra`` holds
        ``limiting_fraction_at_capstan``, Model A's limiting fraction at e^{ν_F θ}.
    """
    check_case(case)
    check_ratio(case, 1.0 + 1e-12)
    b = bounds(case)
    s_min, s_max = _range(case)
    runs = _Counter(max_solves)
    found: dict[float, Result] = {}

    def below(s):                            # the lower side: bonded nodes remain
        probe, res = shell_full_limiting(_at(case, s))
        runs.add(probe)
        found[s] = res
        return not probe.held

    at_bound = min(max(math.log(math.log(b["capstan"])), s_min), s_max)
    lo, hi = bracket(below, at_bound, s_min, s_max, rtol=rtol, step=0.25)
    frac = found[at_bound].limiting_fraction()
    what = ("the smallest tau_max/tau_0 at which Model A's whole contact is at limiting "
            "equilibrium: a different quantity from a friction limit (Model A has a solution "
            "for every ratio, Theorem 1)")
    if hi is None:
        note = (f"Model A keeps bonded contact nodes at every ratio up to {_ratio(lo):.6g} (the "
                "largest the case accepts): its friction condition sets no limit")
        ratio, res = None, None
    else:
        note = ("reached already at the smallest ratio searched" if lo is None else "")
        ratio, res = _ratio(hi), found[hi]
    return Limit(model="shell", law=None, ratio=ratio, bracket=[_ratio(lo), _ratio(hi)],
                 quantity=what, bounds=b, probes=runs.probes, rtol=rtol, result=res,
                 note=note, extra=dict(limiting_fraction_at_capstan=frac))
