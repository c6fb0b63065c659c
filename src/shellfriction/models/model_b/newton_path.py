"""The starts from which Model B's condensed interface equations
(:class:`~shellfriction.models.model_b.interface.Interface`) are solved by semismooth Newton, in
turn, until one converges (:func:`solve_interface`). The answer is always a Newton solution of
the exact equations.

Why several starts. From the bonded (tied) start Newton converges in a few steps on the paper's
sweeps, but not everywhere: a thin body on a circle slides everywhere but at one node, and an
iterate that guesses the stick node wrong has a singular Jacobian (the rigid rotation). The
fixed point on the friction bounds (:mod:`shellfriction.models.model_b.tresca`) needs no guess
of the stick set: for fixed bounds g = ν_F λ⁺ the problem is a convex minimisation, solved
exactly by an interior-point method, and g is updated from its normal force; Newton on the exact
equations then finishes from that point ("polish"). Kikuchi–Oden goes through the exact Coulomb
solution (its ε → 0 limit) first. Both laws with the computed normal stress are positively
homogeneous in the loads (up to ε), so a continuation in the load magnitude would not help; a
continuation in the regularisation ε does, where all of the above fail
(:mod:`shellfriction.models.model_b.continuation`).

Where no start converges, the error carries the fixed point's diagnosis (stick nodes, the share
of the friction held by the regularising spring: rigid sliding means that friction cannot hold
the body, no static equilibrium), which :func:`shellfriction.models.model_b.solver.solve` words
with the capstan bound.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ...errors import ConvergenceError
from .continuation import eps_continuation
from .interface import Interface
from .step import interface_newton
from .tresca import fixed_point

#: Newton's budget from the other law's solution, and for Coulomb from the ε-continuation's
PREDICTOR_ITER = 20
CONTINUATION_POLISH_ITER = 30


@dataclass
class InterfaceSolution:
    """What :func:`solve_interface` returns: z, the Newton record and the path taken."""

    z: np.ndarray
    iterations: int
    history: list
    stages: list
    method: str
    seconds: float
    converged: bool = True
    message: str = ""


def coulomb_to_ko(I: Interface, C: Interface, zc) -> np.ndarray:
    """A Kikuchi–Oden start from an exact Coulomb solution.

    Parameters
    ----------
    I, C : Interface
        The Kikuchi–Oden and the Coulomb problem of the same case.
    zc : ndarray
        A solution (w, t) of ``C``.

    Returns
    -------
    ndarray
        The slips w for ``I``: the same, and at the stick nodes (|s| < ε) the slip the linear
        branch needs to carry Coulomb's friction force, s = -t ε/(ν_F λ⁺).
    """
    w, t = C.split(zc)
    lamT = C.lam_T(C.normal_force(w))
    s = C.R @ w
    return I.stick_slips(s, t, lamT, C.node_norm(s) < I.eps)


def ko_to_coulomb(C: Interface, K: Interface, zk) -> np.ndarray:
    """An exact-Coulomb start from a Kikuchi–Oden solution.

    Parameters
    ----------
    C, K : Interface
        The Coulomb and the Kikuchi–Oden problem of the same case.
    zk : ndarray
        A solution (the slips w) of ``K``.

    Returns
    -------
    ndarray
        (w, t) for ``C``: the same slips, and the friction forces of the regularised law,
        t = -ν_F λ⁺ g_ε(s).
    """
    w, _ = K.split(zk)
    t = K.ko(K.R @ w, K.lam_T(K.normal_force(w)), jacobian=False)[0]
    return np.concatenate([w, t])


def _failure(message, z, history, stages, diagnosis, iterations) -> ConvergenceError:
    err = ConvergenceError(message)
    err.z, err.history, err.stages, err.diagnosis = z, history, stages, diagnosis
    err.iterations = iterations
    return err


def solve_interface(I: Interface, *, tol: float = 1e-10, fast_iter: int = 25,
                    polish_iter: int = 12, max_steps: int = 60,
                    eps0: float | None = None) -> InterfaceSolution:
    """Semismooth Newton on the interface equations of ``I``, from these starts in turn.

    1. the bonded (tied) start, Newton for at most ``fast_iter`` steps;
    2. the other law's bonded Newton solution: for Coulomb the Kikuchi–Oden one (its friction
       forces as the start), for Kikuchi–Oden the exact Coulomb solution found by steps 1-3 for
       Coulomb (the ε → 0 limit; at the stick nodes the slips that carry its forces);
    3. the fixed point on the friction bounds (:func:`~shellfriction.models.model_b.tresca.
       fixed_point`), then Newton from its Tresca solution (``polish_iter`` steps); for
       Kikuchi–Oden with its own (Huber) Tresca problem;
    4. with ``eps0``, unless step 3 diagnosed rigid sliding: the Kikuchi–Oden ε-continuation
       from ε = ``eps0`` (:func:`~shellfriction.models.model_b.continuation.eps_continuation`),
       for Coulomb followed by Newton from its solution.

    Parameters
    ----------
    I : Interface
        The condensed problem.
    tol : float
        Newton's tolerance on the scaled residual (:meth:`Interface.norm`).
    fast_iter, polish_iter, max_steps : int
        Newton's budget from the bonded start and from a Tresca solution; the fixed point's
        budget of steps.
    eps0 : float, optional
        The first ε of the continuation (m; the displacement scale); None: no continuation.

    Returns
    -------
    InterfaceSolution

    Raises
    ------
    ConvergenceError
        With ``.z`` (the last iterate), ``.history``, ``.stages``, ``.iterations`` and
        ``.diagnosis`` (:func:`~shellfriction.models.model_b.tresca.diagnose` of the last Tresca
        step: stick nodes, the regularising spring's share of the friction, rigid sliding).
    """
    t0 = time.perf_counter()
    try:
        return _solve(I, tol, fast_iter, polish_iter, max_steps, predictor=True)
    except ConvergenceError as exc:
        if eps0 is None or exc.diagnosis.get("rigid_sliding"):
            raise
        first = exc
    K = I.with_law("kikuchi-oden")
    ct = eps_continuation(K, eps0, tol)
    history, stages = first.history + ct.history, first.stages + ct.stages
    total = first.iterations + ct.iterations
    if ct.z is not None and I.law == "kikuchi-oden":
        return InterfaceSolution(ct.z, total, history, stages, "newton+eps-continuation",
                                 time.perf_counter() - t0)
    if ct.z is not None:
        nr = interface_newton(I, ko_to_coulomb(I, K, ct.z), tol, CONTINUATION_POLISH_ITER)
        history += nr.history
        total += nr.iterations
        stages.append(dict(stage="from-eps-continuation", law=I.law, iterations=nr.iterations,
                           converged=nr.converged, residual=nr.history[-1]))
        if nr.converged:
            return InterfaceSolution(nr.x, total, history, stages,
                                     "newton+eps-continuation-predictor",
                                     time.perf_counter() - t0)
    raise _failure(str(first), first.z, history, stages, first.diagnosis, total) from None


def _solve(I, tol, fast_iter, polish_iter, max_steps, predictor) -> InterfaceSolution:
    """Starts 1-3 of :func:`solve_interface`; ``predictor``: for Coulomb, try the Kikuchi–Oden
    bonded solution (off where Kikuchi–Oden's own path calls this for Coulomb)."""
    t0 = time.perf_counter()
    history, stages = [], []
    total = 0

    def newton_from(J, z0, start, iters):
        nonlocal total
        nr = interface_newton(J, z0, tol, iters)
        history.extend(nr.history)
        total += nr.iterations
        stages.append(dict(stage=start, law=J.law, iterations=nr.iterations,
                           converged=nr.converged, residual=nr.history[-1]))
        return nr

    def done(z, method):
        return InterfaceSolution(z, total, history, stages, method, time.perf_counter() - t0)

    nr = newton_from(I, I.tied(), "tied", fast_iter)
    if nr.converged:
        return done(nr.x, "newton+tied")
    last = nr.x
    other = I.with_law("kikuchi-oden" if I.law == "coulomb" else "coulomb")
    z_other = None
    if I.law == "coulomb" and predictor:
        nk = newton_from(other, other.tied(), "tied", fast_iter)
        if nk.converged:
            z_other = other.split(nk.x)[0]
            nr = newton_from(I, ko_to_coulomb(I, other, nk.x), "from-kikuchi-oden",
                             max(fast_iter, PREDICTOR_ITER))
            if nr.converged:
                return done(nr.x, "newton+kikuchi-oden-predictor")
    elif I.law == "kikuchi-oden":
        try:
            sc = _solve(other, tol, fast_iter, polish_iter, max_steps, predictor=False)
        except ConvergenceError as exc:
            history.extend(exc.history)
            stages.extend(exc.stages)
            total += exc.iterations
            if exc.diagnosis.get("rigid_sliding") or exc.diagnosis.get("whole_sliding"):
                # no equilibrium (or a converged whole-interface sliding that Newton cannot
                # finish): the regularised law's fixed point would end the same way
                raise _failure(str(exc), exc.z, history, stages, exc.diagnosis, total) from None
        else:
            history.extend(sc.history)
            stages.extend(sc.stages)
            total += sc.iterations
            z_other = other.split(sc.z)[0]
            nr = newton_from(I, coulomb_to_ko(I, other, sc.z), "from-coulomb",
                             max(fast_iter, PREDICTOR_ITER))
            if nr.converged:
                return done(nr.x, "newton+coulomb-predictor")
            last = nr.x
    fp = fixed_point(I, lambda z0: interface_newton(I, z0, tol, polish_iter),
                     max_steps=max_steps, eps=I.eps if I.law == "kikuchi-oden" else 0.0,
                     z_start=z_other)
    history.extend(fp.history)
    total += fp.newton_iterations
    stages.extend(dict(stage="tresca", law=I.law, **st) for st in fp.steps)
    if fp.z is not None:
        return done(fp.z, "newton+tresca-fixed-point")
    raise _failure(fp.message, fp.z_last if fp.z_last is not None else last, history, stages,
                   fp.diagnosis, total)
