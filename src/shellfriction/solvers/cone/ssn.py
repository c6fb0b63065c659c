"""Semismooth Newton on the dual of the cone QP, globalised by the forward-backward envelope.

Dual. With w = P^-1 (q + C^T lam), z(lam) = C w = z0 + W lam, W = C P^-1 C^T (SPD: C has full row
rank) and z0 = C P^-1 q, the KKT conditions of :mod:`.problem` are the cone
complementarity problem lam in K, z(lam) in K, lam_j^T z_j = 0: the optimality condition of the
dual QP min f(lam) = 1/2 lam^T W lam + z0^T lam over lam in K. For any gamma > 0 it is the
natural residual equation

    R(lam) = lam - Pi_K(lam - gamma z(lam)) = 0.

Newton. With D in the generalised Jacobian of Pi_K at v = lam - gamma z (block diagonal,
symmetric, eigenvalues in [0, 1]: :func:`soc.jacobian_eig`) the step solves
(I - D + gamma D W) d = -R. In the eigenbasis D = Q diag(ev) Q^T it splits exactly: directions
with ev = 0 (every direction of a cone whose v is in the polar cone, i.e. a bonded cone, and the
(1, -u) direction of a boundary cone) take y_0 = -Q_0^T R; the others solve the SPD system

    [diag((1 - ev)/ev) + gamma Q_+^T W Q_+] y_+ = -Q_+^T R / ev - gamma Q_+^T W Q_0 y_0,

of the size of the non-bonded directions only (d - 1 per boundary cone, d per apex cone). W is
needed on those rows only, and :class:`.dual.DualOperator` holds them (from one Cholesky
factorisation of P, extended as cones become active); every other product with W costs one
solve with the factor per iteration.

Globalisation, two tiers per iteration, with the forward-backward envelope (FBE; Patrinos &
Bemporad 2013, Stella, Themelis & Patrinos 2017)

    phi(lam) = f(lam) - z^T R + ||R||^2 / (2 gamma),   grad phi = (I - gamma W) R / gamma,

gamma = 0.9 / lambda_max(W_EE), and the natural residual rho(lam) = ||z - Pi_K(z - tau lam)||_2
(tau fixed: c^2 |w_free| / |q|, zero exactly at the solution):
(1) watchdog: the full step is taken if it gives rho <= 0.9 rho_ref, rho_ref = rho at the last
step taken this way (at the start: at the initial point);
(2) otherwise Armijo backtracking on phi along the Newton step (sigma = 1e-4).
Sketch of the proof of global convergence. (a) The Newton matrix is H = M (I - D M) / gamma,
M = I - gamma W_EE, and H >= M^1/2 W_EE M^1/2 > 0 for every D in [0, I] (because
M^1/2 D M^1/2 <= M < I), so d = -H^-1 grad phi is a descent direction with a bounded condition
number and the Armijo search ends. (b) phi(lam) >= F(T(lam)) + (1 - gamma L)/(2 gamma) ||R||^2,
L = lambda_max(W_EE), F the coercive dual objective on K: the sublevel sets of phi are bounded,
and those near phi(lam*) shrink to the solution lam*; grad phi = 0 only at lam* (M is
nonsingular). (c) E only grows (a cone enters when its z leaves K at an accepted iterate), so
gamma changes finitely often. (d) If tier 1 acts finitely often, the iteration is eventually
monotone Armijo descent on phi with gradient-related directions: every limit point is
stationary, hence lam*. If it acts infinitely often, rho -> 0 geometrically along those
iterates; the error bound of the strongly convex dual (||lam - lam*|| <= c rho) puts them
arbitrarily near lam*, and the tier-2 iterates between them do not increase phi, so they stay
in shrinking sublevel sets: the whole sequence converges. (e) Near lam* every H is uniformly
positive definite and R is strongly semismooth: unit steps are accepted (Facchinei 1995) and the
convergence is quadratic. Differences of phi are evaluated without cancellation
(f(lam + t d) - f(lam) = t d^T z + t^2/2 d^T W d), so the search works down to rounding.

The iteration count grows with the grid like that of the polyhedral active-set method: from the
bonded start the free boundary moves a few nodes per step. A warm start (e.g. multipliers
interpolated from a coarser grid) removes most of it. Measured: tests/test_cone.py and
benchmarks/cone_solvers.txt.

Fallback: if the search fails, the reduced system is not numerically SPD or the iteration budget
ends above 100 tol, the dense interior-point method (:mod:`.socqp`) solves the problem
and this Newton iteration polishes its multipliers (warm start, bonded cones set to zero), so
the answer is again exact.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.linalg as sla

from . import soc
from .dual import DualOperator, largest_eigenvalue
from .problem import BackendOutput, cone_kkt, cone_states, natural_residual, state_counts
from .socqp import solve_socqp

#: the target of the interior-point method before the polish (its normalised residual)
IPM_TOL = 1e-10
#: the scaled KKT residual at rounding level: a polishing step that leaves the residual at or
#: below it is kept even where it is a little above the residual before it
ROUNDING = 100 * np.finfo(float).eps


def _residual_all(idx, lam, z, gamma):
    """R = lam - Pi_K(lam - gamma z) on every cone, and the regions."""
    R = np.zeros(idx.m)
    for d, (cones, rows) in idx.groups.items():
        Pi, _ = soc.project(lam[rows] - gamma * z[rows])
        R[rows] = lam[rows] - Pi
    return R


def _kkt_iterate(problem, w, z, lam, Ctl, u_free):
    """max of the scaled primal, dual, complementarity and natural residuals of
    :func:`cone.cone_kkt` at an iterate (stationarity holds by construction: w = P^-1 (q + C^T
    lam)), and the z scale c U."""
    idx = problem.index
    c = problem.c_max
    U = max(float(np.abs(w).max()), u_free, 1e-300)
    F = max(float(np.abs(problem.q).max()), float(np.abs(Ctl).max(initial=0.0)),
            float(np.abs(problem.q + Ctl).max()), 1e-300)
    vz = max((float(soc.violation(z[r]).max()) for _, (cs, r) in idx.groups.items()), default=0.0)
    vl = max((float(soc.violation(lam[r]).max()) for _, (cs, r) in idx.groups.items()),
             default=0.0)
    comp = float(np.abs(np.add.reduceat(z * lam, idx.offsets)).max()) if idx.n_cones else 0.0
    nat = float(np.abs(natural_residual(idx, z, lam, c * c * U / F)).max(initial=0.0))
    return max(vz / c / U, vl * c / F, comp / U / F, nat / c / U), c * U


def _rotated_gram(G, rows, parts, kp: int, chunk: int = 256) -> np.ndarray:
    """H = Q_+^T G_AA Q_+ (kp x kp, C-ordered) for the cached Gram matrix G, the active rows
    ``rows`` (their positions in G) and ``parts`` = [(L (k, d) rows, Q (k, d, d) eigenbases,
    plus (k, d) mask of the directions with ev > 0)] in the order of ``rows``: the rows of
    G_AA are gathered and rotated a chunk of cones at a time (Q^T X per cone, only the plus
    directions kept), then the columns of that (kp, |rows|) matrix, so that no |rows|^2
    temporary is formed."""
    ka = rows.size
    X = np.empty((kp, ka))
    r = 0
    for L, Q, plus in parts:
        k, d = L.shape
        for c0 in range(0, k, chunk):
            c1 = min(k, c0 + chunk)
            B = G[L[c0:c1].ravel()][:, rows].reshape(c1 - c0, d, ka)
            B = np.matmul(Q[c0:c1].transpose(0, 2, 1), B)
            sel = plus[c0:c1]
            ns = int(sel.sum())
            X[r:r + ns] = B[sel]
            r += ns
    H = np.empty((kp, kp))
    a = q = 0
    for L, Q, plus in parts:
        k, d = L.shape
        for c0 in range(0, k, chunk):
            c1 = min(k, c0 + chunk)
            B = X[:, a + c0 * d:a + c1 * d].reshape(kp, c1 - c0, d).transpose(1, 0, 2)
            B = np.matmul(B, Q[c0:c1]).transpose(1, 0, 2)      # (X Q) per cone's columns
            sel = plus[c0:c1]
            ns = int(sel.sum())
            H[:, q:q + ns] = B[:, sel]
            q += ns
        a += k * d
    return H


def _newton_direction(op, lamE, zE, gamma):
    """The exact semismooth Newton step on the cached cones (local rows); returns
    (d, R_local, n_active_cones, size of the reduced system).

    The rows of the active cones are gathered group by group (one dimension at a time), the
    Gram block G_AA is rotated into the eigenbases of D on the directions with ev > 0 only
    (:func:`_rotated_gram`, a chunk of cones at a time) and the reduced SPD system is solved by
    Cholesky."""
    nE = op.nE
    V = lamE - gamma * zE
    R = np.zeros(nE)
    d0 = np.zeros(nE)
    parts = []                                   # (local rows (k, d), Q (k, d, d), ev (k, d))
    n_act = 0
    for d, (cones, L) in op.groups.items():
        Vd = V[L]
        Pi, reg = soc.project(Vd)
        Rd = lamE[L] - Pi
        R[L] = Rd
        Q, ev = soc.jacobian_eig(Vd, reg)
        Rt = np.einsum("kji,kj->ki", Q, Rd)
        zero = ev <= 0.0
        d0[L] = np.einsum("kij,kj->ki", Q, np.where(zero, -Rt, 0.0))
        act = reg != soc.POLAR
        n_act += int(act.sum())
        if act.any():
            parts.append((L[act], Q[act], ev[act], Rt[act]))
    if not parts:
        return d0, R, n_act, 0
    rows = np.concatenate([L.ravel() for L, _, _, _ in parts])
    Gd0 = op.G @ d0 if np.any(d0) else np.zeros(nE)
    g = Gd0[rows]
    a = 0
    for L, Q, _, _ in parts:                     # g in the eigenbases
        k, d = L.shape
        g[a:a + k * d] = np.einsum("kji,kj->ki", Q, g[a:a + k * d].reshape(k, d)).ravel()
        a += k * d
    ev = np.concatenate([e.ravel() for _, _, e, _ in parts])
    Rt = np.concatenate([r.ravel() for _, _, _, r in parts])
    plus = np.flatnonzero(ev > 0.0)
    H = _rotated_gram(op.G, rows, [(L, Q, e > 0.0) for L, Q, e, _ in parts], plus.size)
    H *= gamma
    H[np.diag_indices(plus.size)] += (1.0 - ev[plus]) / ev[plus]
    rhs = -Rt[plus] / ev[plus] - gamma * g[plus]
    y = np.zeros(rows.size)
    # H is symmetric up to rounding: its F-ordered view is factorised in place
    y[plus] = sla.cho_solve(sla.cho_factor(H.T, overwrite_a=True, check_finite=False), rhs,
                            check_finite=False)
    a = 0
    for L, Q, _, _ in parts:                     # back from the eigenbases
        k, d = L.shape
        b = a + k * d
        d0[L] += np.einsum("kij,kj->ki", Q, y[a:b].reshape(k, d))
        a = b
    return d0, R, n_act, int(plus.size)


def _natural(idx, z, lam, tau) -> float:
    return float(np.linalg.norm(natural_residual(idx, z, lam, tau)))


def _start(problem, op: DualOperator, warm_start):
    """The initial iterate (lam, w, z) from ``warm_start`` (or lam = 0), with w_free = P^-1 q and
    its size; the cones with a multiplier or a violated z enter the cache of ``op``."""
    idx, q = problem.index, problem.q
    w_free = op.solve(q)
    u_free = float(np.abs(w_free).max())
    lam = np.zeros(problem.m) if warm_start is None else np.array(warm_start, float)
    w = op.solve(q + op.Ct(lam)) if np.any(lam) else w_free.copy()
    z = problem.C @ w
    _, zs = _kkt_iterate(problem, w, z, lam, op.Ct(lam), u_free)
    lam_norm = idx.per_cone(lam, lambda X: np.abs(X).max(axis=1))
    viol = idx.per_cone(z, soc.violation)
    op.add_cones(np.flatnonzero((lam_norm > 0) | (viol > 1e-14 * zs)))
    return lam, w, z, w_free, u_free


def _along(problem, op: DualOperator, d_full, d, R_E, gamma):
    """(dw, W d, slope) of a direction d (cached rows) = d_full (all rows): dw = P^-1 C^T d and
    the slope of the envelope, grad phi^T d = R^T d / gamma - R^T W d on the cached rows."""
    dw = op.solve(op.Ct(d_full))
    Wd = problem.C @ dw
    return dw, Wd, float(R_E @ d) / gamma - float(R_E @ Wd[op.rows])


def _direction(problem, op: DualOperator, lam, z, gamma, entry: dict):
    """The search direction at (lam, z): the Newton step of :func:`_newton_direction` or, if it
    is not a descent direction of the envelope (never seen; it keeps the method safe), the
    forward-backward step -R. Returns (d, d_full, dw, W d, slope); raises LinAlgError where
    the reduced system is not numerically SPD."""
    rowsE = op.rows
    d, R_E, n_act, kp = _newton_direction(op, lam[rowsE], z[rowsE], gamma)
    entry.update(active=n_act, reduced=kp)
    d_full = np.zeros(problem.m)
    d_full[rowsE] = d
    dw, Wd, slope = _along(problem, op, d_full, d, R_E, gamma)
    if not slope < 0.0:
        d_full[rowsE] = d = -R_E
        dw, Wd, slope = _along(problem, op, d_full, d, R_E, gamma)
        entry["direction"] = "forward-backward"
    return d, d_full, dw, Wd, slope


def _search(idx, rowsE, lam, z, step, gamma, tau, rho_ref, *, kappa, sigma, polish,
            entry: dict):
    """The step length along ``step`` = (d, d_full, dw, W d, slope) by the two tiers of the
    module docstring: the full step if it is the polishing step or passes the watchdog test
    rho <= kappa rho_ref, else Armijo backtracking on the envelope. Returns (t or None if the
    search failed, lam + t d, z + t W d, the new rho_ref)."""
    d, d_full, _, Wd, slope = step
    R0 = _residual_all(idx, lam, z, gamma)
    term0 = -float(z @ R0) + float(R0 @ R0) / (2 * gamma)
    dz, dWd = float(d @ z[rowsE]), float(d @ Wd[rowsE])
    lt, zt = lam + d_full, z + Wd
    if polish:
        entry["test"] = "polish"
        return 1.0, lt, zt, rho_ref
    rho_t = _natural(idx, zt, lt, tau)
    if rho_t <= kappa * rho_ref:                          # tier 1: the watchdog test
        entry["test"] = "residual"
        return 1.0, lt, zt, rho_t
    t = 1.0
    while t >= 1e-12:                                     # tier 2: Armijo on the envelope
        lt = lam + t * d_full
        zt = z + t * Wd
        Rt = _residual_all(idx, lt, zt, gamma)
        dphi = t * dz + 0.5 * t * t * dWd - float(zt @ Rt) + float(Rt @ Rt) / (2 * gamma) \
            - term0
        if dphi <= sigma * t * slope:
            entry["test"] = "envelope"
            return t, lt, zt, rho_ref
        t *= 0.5
    return None, lt, zt, rho_ref


def ssn_solve(problem, *, tol: float = 1e-10, max_iter: int | None = None, warm_start=None,
              fallback: bool = True, op: DualOperator | None = None, sigma: float = 1e-4,
              gamma_factor: float = 0.9, kappa: float = 0.9) -> BackendOutput:
    """The "ssn" backend: semismooth Newton on the dual (see the module docstring).

    Parameters
    ----------
    problem : ConeProblem
    tol : float
        Target of the scaled KKT residual of an iterate.
    max_iter : int or None
        Iteration budget (None: 300).
    warm_start : (m,) array or None
        Initial multipliers (None: zero, the bonded start).
    fallback : bool
        Whether a failed iteration (line search, singular system, budget) ending above
        100 tol hands over to :func:`ipm_then_polish`.
    op : DualOperator or None
        A dual operator of ``problem`` to reuse (its factorisation and cache).
    sigma, gamma_factor, kappa : float
        Armijo constant, gamma = gamma_factor / lambda_max(W_EE), watchdog factor.

    Returns
    -------
    BackendOutput
        Its ``method`` is "ssn", "ssn(<why it stopped>)" or "ssn(<why>)->ipm->..." after the
        fallback; one history entry per iteration.
    """
    t0 = time.perf_counter()
    max_iter = 300 if max_iter is None else max_iter
    idx = problem.index
    op = op or DualOperator(problem)
    lam, w, z, w_free, u_free = _start(problem, op, warm_start)
    gamma = gamma_factor / largest_eigenvalue(op.G) if op.nE else 1.0
    # the watchdog measure: the natural residual with a fixed tau (zero iff solved)
    tau = problem.c_max ** 2 * max(u_free, 1e-300) / max(float(np.abs(problem.q).max()), 1e-300)
    rho_ref = _natural(idx, z, lam, tau)
    history, status, it = [], "budget", 0
    seconds = dict(newton=0.0, line_search=0.0)
    polish = None                 # (lam, w, z, residual) before the one extra step at tol
    for it in range(max_iter + 1):
        res, zs = _kkt_iterate(problem, w, z, lam, op.Ct(lam), u_free)
        entry = dict(residual=res, **state_counts(cone_states(idx, z, zs)), cached=op.nE,
                     gamma=gamma)
        history.append(entry)
        if polish is not None:
            # the extra step did not help (two residuals at rounding level compare as noise:
            # there the polished iterate is kept)
            if res > max(polish[3], ROUNDING):
                lam, w, z = polish[:3]
                history[-1] = dict(history[-2], polish="rejected")
                history[-2]["step"] = 0.0
            status = "converged"
            break
        if res <= tol:
            if it == 0:
                status = "converged"
                break
            # at tol, one more full Newton step (kept unless it increases the residual above
            # ROUNDING):
            # in the quadratic phase it takes the answer to rounding, which matters where the
            # residual bounds the error only like its square root (degenerate cones)
            polish = (lam, w, z, res)
        if it == max_iter:
            break
        ta = time.perf_counter()
        try:
            step = _direction(problem, op, lam, z, gamma, entry)
        except np.linalg.LinAlgError:
            status = "singular"
            break
        tb = time.perf_counter()
        t, lt, zt, rho_ref = _search(idx, op.rows, lam, z, step, gamma, tau, rho_ref,
                                     kappa=kappa, sigma=sigma, polish=polish is not None,
                                     entry=entry)
        seconds["newton"] += tb - ta
        seconds["line_search"] += time.perf_counter() - tb
        entry["step"] = 0.0 if t is None else t
        if t is None:
            status = "line search"
            break
        lam, w, z = lt, w + t * step[2], zt
        viol = idx.per_cone(z, soc.violation)
        new = np.flatnonzero(~op.cached & (viol > 1e-14 * zs))
        if new.size:
            op.add_cones(new)
            gamma = gamma_factor / largest_eigenvalue(op.G)
    return _finish(problem, op, lam, it, history, status, seconds, w_free, t0,
                   tol=tol, fallback=fallback)


def _finish(problem, op: DualOperator, lam, it, history, status, seconds, w_free, t0, *, tol,
            fallback) -> BackendOutput:
    """The output of :func:`ssn_solve`: lam projected onto K and w = P^-1 (q + C^T lam), or
    where the iteration failed above 100 tol (and ``fallback``), the answer of
    :func:`ipm_then_polish`."""
    lam_f = np.zeros(problem.m)
    for d, (cones, rows) in problem.index.groups.items():
        lam_f[rows] = soc.project(lam[rows])[0]
    w_f = op.solve(problem.q + op.Ct(lam_f))
    timings = dict(factorisation=op.seconds_factor, columns=op.seconds_columns,
                   newton=seconds["newton"], line_search=seconds["line_search"],
                   ssn=time.perf_counter() - t0)
    if status != "converged" and fallback and history[-1]["residual"] > 100 * tol:
        fb = ipm_then_polish(problem, tol=tol, op=op)
        fb.history = history + [dict(h, phase=h.get("phase", "fallback")) for h in fb.history]
        fb.iterations += it
        fb.method = f"ssn({status})->" + fb.method
        fb.timings = {**timings, **{"fallback_" + k: v for k, v in fb.timings.items()}}
        return fb
    return BackendOutput(w=w_f, lam=lam_f, iterations=it, history=history,
                         method="ssn" if status == "converged" else f"ssn({status})",
                         timings=timings, w_free=w_free)


def ipm_then_polish(problem, *, tol: float = 1e-10, max_iter: int | None = None,
                    op: DualOperator | None = None) -> BackendOutput:
    """The "ipm" backend and the fallback of "ssn": the interior-point method
    (:func:`.socqp.solve_socqp`, in the form z = C w), then the Newton iteration from its
    multipliers (cones with ||lam_j|| <= 1e-6 max ||lam|| set to zero), so the answer is exact.

    Parameters
    ----------
    problem : ConeProblem
    tol : float
        Target of the scaled KKT residual of the polish.
    max_iter : int or None
        Budget of the interior-point method (None: 80).
    op : DualOperator or None
        A dual operator of ``problem`` to reuse.

    Returns
    -------
    BackendOutput
        Method "ipm->ssn..." (the polished answer), or "ipm" / "ipm(budget)" where the polish
        did not improve on the interior-point answer.
    """
    op = op or DualOperator(problem)            # refuses a P that is not positive definite
    t0 = time.perf_counter()
    ip = solve_socqp(problem.P, problem.q, problem.dims, C=problem.C, tol=IPM_TOL,
                     max_iter=max_iter or 80)
    w, lam, it = ip.x, ip.lam, ip.iterations
    t_ipm = time.perf_counter() - t0
    idx = problem.index
    size = idx.per_cone(lam, lambda X: np.sqrt(np.sum(X * X, axis=1)))
    ws = lam.copy()
    small = size <= 1e-6 * max(float(size.max(initial=0.0)), 1e-300)
    ws[idx.rows_of(np.flatnonzero(small))] = 0.0
    hist = [dict(residual=r, phase="ipm") for r in ip.history]
    pol = ssn_solve(problem, tol=tol, warm_start=ws, fallback=False, op=op)
    if not pol.method.startswith("ssn(") or \
            max(cone_kkt(problem, pol.w, pol.lam, pol.w_free).values()) \
            <= max(cone_kkt(problem, w, lam).values()):
        pol.history = hist + [dict(h, phase="polish") for h in pol.history]
        pol.iterations += it
        pol.method = "ipm->" + pol.method
        pol.timings["ipm"] = t_ipm
        return pol
    return BackendOutput(w=w, lam=lam, iterations=it, history=hist,
                         method="ipm" + ("" if ip.residual <= IPM_TOL else "(budget)"),
                         timings=dict(ipm=t_ipm), w_free=pol.w_free)
