"""Continuation in the regularisation ε of the Kikuchi–Oden law on the condensed interface: the
last start of :func:`shellfriction.models.model_b.newton_path.solve_interface`.

Why. At ε of the order of the elastic displacement scale d_ref
(:func:`shellfriction.contact.capstan.displacement_scale`) almost every node is on the linear
(stick) branch and the problem is nearly linear: Newton converges from the bonded start. Dividing
ε by a factor per stage then follows the solution to the target ε along a path on which each
Newton start is close. Where the bonded start at the target ε, the other law's solution and the
Tresca fixed point all fail (high friction with interface nodes in tension at both ends), this
path still reaches the solution (tests/test_capstan.py::test_hard_high_friction_cases...).

The schedule is adaptive: the factor ``ratio`` (0.1) per stage; a stage that fails (or
stagnates) is retried from the last converged one with the square root of the factor, which is
squared back (down to ``ratio``) after an easy stage (≤ 4 steps); a failed first stage is
restarted at 10 ε (twice at most). Each stage starts from the Euler (tangent) predictor of the
previous one, z + (dz/dε) Δε with J dz/dε = -∂R/∂ε: on the stick branch it scales the slips ∝ ε,
so that the next stage does not first see every node as sliding.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ...infra import progress
from .step import dense_step, interface_newton

#: the continuation's defaults: tolerance and budget of the intermediate stages, total budget
STAGE_TOL = 1e-6
STAGE_MAX_ITER = 40
MAX_ITER = 400
#: the ε reduction factor per stage and the failed stages tolerated in a row
RATIO = 0.1
MAX_REFINEMENTS = 6
#: an easy stage (at most this many steps) squares the reduction factor back
EASY_STAGE = 4


@dataclass
class ContinuationRecord:
    """What :func:`eps_continuation` returns: the solution z at the target ε (None if not
    reached), the Newton steps over all stages, the merits (each stage's initial one, then one
    per step), one dict per attempted stage and a message."""

    z: np.ndarray | None
    iterations: int = 0
    history: list = field(default_factory=list)
    stages: list = field(default_factory=list)
    message: str = ""


def d_residual_d_eps(I, z: np.ndarray) -> np.ndarray:
    """∂R/∂ε of the Kikuchi–Oden interface residual at fixed z.

    Parameters
    ----------
    I : Interface
        A Kikuchi–Oden interface problem.
    z : ndarray
        The interface unknowns (the slips w).

    Returns
    -------
    ndarray
        On the stick branch t = -ν_F λ⁺ s/ε, so ∂t/∂ε = ν_F λ⁺ s/ε², and the body's tangential
        rows R_w = (r_B)_T - Rᵀ t have ∂R_w/∂ε = -Rᵀ ∂t/∂ε.
    """
    w, _ = I.split(z)
    lamT = I.lam_T(I.normal_force(w))
    s = I.R @ w
    stick = I.node_norm(s) < I.eps
    return -(I.R.T @ np.where(stick, I.nu_F * np.maximum(lamT, 0.0) * s / I.eps ** 2, 0.0))


def predicted(I, z: np.ndarray, eps_old: float, eps_new: float) -> np.ndarray:
    """The Euler predictor of the solution z at ``eps_old`` for ``eps_new``, or z itself where
    the predictor does not lower the residual at ``eps_new`` (or its linear system fails).

    Parameters
    ----------
    I : Interface
        The Kikuchi–Oden interface problem (any ε: :meth:`Interface.with_eps` sets it).
    z : ndarray
        A converged solution at ``eps_old``.
    eps_old, eps_new : float
        The regularisations of the last and the next stage (m).

    Returns
    -------
    ndarray
        The start of the next stage.
    """
    old, new = I.with_eps(eps_old), I.with_eps(eps_new)
    try:
        _, J = old.residual(z)
        zp = z + (eps_new - eps_old) * dense_step(J, -d_residual_d_eps(old, z))
    except (RuntimeError, np.linalg.LinAlgError):
        return z
    r0 = new.norm(new.residual(z, jacobian=False)[0])
    rp = new.norm(new.residual(zp, jacobian=False)[0])
    return zp if np.isfinite(rp) and rp < r0 else z


def _done(eps0: float, eps: float, eps_t: float) -> float | None:
    """The share of the ε-continuation done at ``eps``, in log ε (None from the target on)."""
    return math.log(eps0 / eps) / math.log(eps0 / eps_t) if eps0 > eps_t and eps < eps0 \
        else None


def eps_continuation(I, eps0: float, tol: float, *, stage_tol: float = STAGE_TOL,
                     stage_max_iter: int = STAGE_MAX_ITER, max_iter: int = MAX_ITER,
                     ratio: float = RATIO,
                     max_refinements: int = MAX_REFINEMENTS) -> ContinuationRecord:
    """Newton along the adaptive ε-continuation (module docstring) from ``eps0`` to ``I.eps``.

    Parameters
    ----------
    I : Interface
        The Kikuchi–Oden interface problem at the target ε.
    eps0 : float
        The first stage's ε (m; the displacement scale), at least the target.
    tol : float
        The final stage's tolerance on the scaled residual.
    stage_tol, stage_max_iter : float, int
        Tolerance and step budget of each intermediate stage.
    max_iter : int
        The budget of Newton steps over all stages.
    ratio : float
        The ε reduction factor per stage.
    max_refinements : int
        Failed stages tolerated in a row (each retried with a smaller ε step).

    Returns
    -------
    ContinuationRecord
        Never raises on non-convergence: ``z`` is None then.
    """
    eps_t = I.eps
    eps = max(eps_t, float(eps0))
    z = I.with_eps(eps).tied()
    out = ContinuationRecord(None)
    z_ok = eps_ok = None
    refinements, q = 0, float(ratio)

    def next_eps(e):
        c = e * q
        return eps_t if c < 1.5 * eps_t else c

    while True:
        final = eps == eps_t
        budget = min(max_iter if final else stage_max_iter, max_iter - out.iterations)
        if budget <= 0:
            out.message = (f"the eps-continuation's budget of {max_iter} Newton steps is "
                           f"exhausted before eps = {eps:.3g}")
            return out
        progress.step("eps stage", _done(eps0, eps, eps_t), f"eps = {eps:.3g} m")
        nr = interface_newton(I.with_eps(eps), z, tol if final else max(stage_tol, tol), budget)
        out.iterations += nr.iterations
        out.history += nr.history
        out.stages.append(dict(stage="eps-continuation", law=I.law, eps=eps,
                               iterations=nr.iterations, converged=nr.converged,
                               residual=nr.history[-1]))
        if nr.converged and final:
            out.z, out.message = nr.x, f"eps-continuation: {len(out.stages)} stages"
            return out
        if nr.converged:
            z_ok, eps_ok, refinements = nr.x, eps, 0
            if nr.iterations <= EASY_STAGE:
                q = max(q * q, ratio)
            eps = next_eps(eps)
            z = predicted(I, z_ok, eps_ok, eps)
            continue
        refinements += 1
        if refinements > max_refinements or (z_ok is None and refinements > 2):
            out.message = f"the eps-continuation did not converge at eps = {eps:.3g} ({nr.message})"
            return out
        if z_ok is None:                      # the first stage failed: 10 times larger ε
            eps *= 10.0
            z = I.with_eps(eps).tied()
            continue
        q = float(np.sqrt(q))                 # retry from the last converged stage
        eps = next_eps(eps_ok)
        z = predicted(I, z_ok, eps_ok, eps)
