"""The exact solution of min ½uᵀKu - fᵀu subject to Gu ≤ 0 (K sparse SPD, G of full row rank
acting on a few unknowns: the friction cone on the contact row).

Method: a primal–dual active-set (semismooth Newton) iteration on the dual, with one sparse
factorisation of K reused throughout. Writing u₀ = K⁻¹f (the bonded solution) and
W = G K⁻¹ Gᵀ (the contact-row compliance seen by the constraints), the KKT conditions

    K u - f + Gᵀ μ = 0,   G u ≤ 0,   μ ≥ 0,   μ ⊙ G u = 0

become the linear complementarity problem r = G u₀ - W μ ≤ 0, μ ≥ 0, μ ⊙ r = 0. Each active set
A gives μ_A from W_AA μ_A = (G u₀)_A; the next set is {j ∈ A: μ_j > 0} ∪ {j ∉ A: r_j > 0}. Only
the columns W_·j of constraints that ever enter A are computed (one solve with the stored factor
each, batched), so the cost is one factorisation plus |A| triangular solves: a Schur complement
on the active constraints. If the iteration does not settle (it can cycle on non-M-matrices),
the full W is formed and the dense LCP is solved exactly by Lawson–Hanson non-negative least
squares on its Cholesky factor, which terminates finitely.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from ..errors import ConvergenceError
from .lcp import solve_lcp, solve_lcp_nnls
from .sparse import Factor


@dataclass
class QPResult:
    u: np.ndarray
    mu: np.ndarray                  # multipliers, one per constraint row (≥ 0)
    active: np.ndarray              # bool, constraint rows held with equality
    u_bonded: np.ndarray            # the unconstrained minimiser K⁻¹f
    iterations: int
    method: str
    history: list = field(default_factory=list)   # per iteration: |A|, changes, max violation
    kkt: dict = field(default_factory=dict)
    timings: dict = field(default_factory=dict)
    n_solves: int = 0
    status: str = "converged"


def _finish(K, f, G, u, mu, u0, it, method, history, n_solves, timings) -> QPResult:
    active = mu > 0
    kkt = kkt_residuals(K, f, G, u, mu)
    res = QPResult(u=u, mu=mu, active=active, u_bonded=u0, iterations=it, method=method,
                   history=history, kkt=kkt, n_solves=n_solves, timings=timings)
    worst = max(kkt.values())
    if not np.isfinite(worst) or worst > 1e-6:
        res.status = "failed"
        raise ConvergenceError(
            f"friction QP: KKT residuals {kkt} exceed 1e-6 after {it} iterations ({method}); "
            "the stiffness may be singular (is a boundary clamped?)", res)
    return res


def _solve_condensed(K, f, G, contact, interior_order) -> QPResult:
    from .schur import CondensedFactor, solve_condensed_qp

    t0 = time.perf_counter()
    G = sp.csr_matrix(G)
    contact = np.asarray(contact)
    n = K.shape[0]
    if interior_order is None:
        interior_order = np.setdiff1d(np.arange(n), contact)
    Gc = G[:, contact].toarray()
    if not np.isin(G.indices, contact).all():
        raise ValueError("G must act on the contact unknowns only")
    F = CondensedFactor(K, interior_order, contact)
    t_fact = time.perf_counter() - t0
    S = F.schur()
    u0 = F.solve(f)
    t_s = time.perf_counter()
    w, mu, active, it, hist, meth = solve_condensed_qp(S, u0[contact], Gc)
    t_qp = time.perf_counter() - t_s
    A = np.flatnonzero(mu > 0)
    u = u0 - F.solve(G[A].T @ mu[A]) if A.size else u0.copy()
    timings = dict(factorisation=t_fact, schur=t_s - t0 - t_fact, dense_qp=t_qp,
                   total=time.perf_counter() - t0)
    return _finish(K, f, G, u, mu, u0, it, "condensed+" + meth, hist, F.n_solves, timings)


def kkt_residuals(K, f, G, u, mu) -> dict:
    """Scaled KKT residuals of (u, μ): feasibility max(Gu)₊, dual feasibility max(-μ)₊,
    complementarity max|μ ⊙ Gu|, stationarity ‖Ku - f + Gᵀμ‖∞ (relative to ‖f‖∞ + ‖Gᵀμ‖∞)."""
    r = G @ u
    stat = K @ u - f + G.T @ mu
    fscale = max(np.abs(f).max(), np.abs(G.T @ mu).max(), 1e-300)
    uscale = max(np.abs(u).max() * np.abs(G).max(), 1e-300)
    return dict(primal=float(max(r.max(), 0.0) / uscale),
                dual=float(max(-mu.min(), 0.0) / fscale) if mu.size else 0.0,
                complementarity=float(np.abs(mu * r).max() / (fscale * uscale)) if mu.size else 0.0,
                stationarity=float(np.abs(stat).max() / fscale))


def solve_friction_qp(K, f, G, *, max_iter: int = 60, method: str = "auto",
                      factor: Factor | None = None, sparse_method: str = "auto",
                      contact=None, interior_order=None) -> QPResult:
    """Solve min ½uᵀKu - fᵀu s.t. Gu ≤ 0 exactly.

    Parameters
    ----------
    K : (n, n) sparse SPD;  f : (n,);  G : (m, n) sparse, full row rank.
    method : "condensed" (the default when ``contact`` is given: one contact-last factorisation
        carrying the Schur complement, then a dense QP on the contact row, see
        :mod:`solvers.schur`), "active-set" (sparse PDAS with lazily computed constraint
        columns), or "nnls" (dense exact LCP, for cross-checks).
    contact : indices of the unknowns that G touches; interior_order : a fill-reducing order of
        the others (e.g. :meth:`Grid.contact_last_order`).
    factor : an existing factorisation of K to reuse (active-set / nnls).
    """
    if method == "auto":
        method = "condensed" if contact is not None else "active-set"
    if method == "condensed":
        return _solve_condensed(K, f, G, contact, interior_order)
    t0 = time.perf_counter()
    G = sp.csr_matrix(G)
    F = factor if factor is not None else Factor(K, sparse_method)
    t_fact = time.perf_counter() - t0
    u0 = F.solve(f)
    r0 = G @ u0
    m = G.shape[0]
    cols: dict[int, np.ndarray] = {}            # j -> W[:, j] = G K⁻¹ g_j

    def ensure(js):
        new = [j for j in js if j not in cols]
        if new:
            Z = F.solve(G[new].T.toarray())
            Z = Z.reshape(len(u0), -1)
            WZ = G @ Z
            for k, j in enumerate(new):
                cols[j] = np.asarray(WZ[:, k]).ravel()

    def columns(js):
        ensure(js)
        return np.column_stack([cols[j] for j in js])

    if method == "nnls":
        mu = solve_lcp_nnls(r0, columns(np.arange(m)))
        it, history, used = 1, [], "nnls"
    else:
        mu, it, history, used = solve_lcp(r0, columns, max_iter)
    A = np.flatnonzero(mu > 0)
    u = u0 - F.solve(G[A].T @ mu[A]) if A.size else u0.copy()
    return _finish(K, f, G, u, mu, u0, it, used, history, F.n_solves,
                   dict(factorisation=t_fact, total=time.perf_counter() - t0))
