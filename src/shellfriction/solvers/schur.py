"""Static condensation onto the contact row by one sparse factorisation.

The friction constraints touch only the contact-row unknowns c. Ordering every other unknown
first (geometric nested dissection of the structured grid, :meth:`Grid.contact_last_order`) and
the contact row last, a single
LU factorisation P K Pᵀ = L U without pivoting (K is SPD) carries the Schur complement in its
trailing block:

    S = K_cc - K_ci K_ii⁻¹ K_ic = L_cc U_cc,

so the contact-row stiffness costs no extra solves. The friction QP is then a small dense problem
on c (:func:`solve_condensed_qp`), and the full field is recovered with one more solve.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spl

from .lcp import solve_lcp


class CondensedFactor:
    """LU of K in a contact-last order with the dense Schur complement S on the contact DOFs.

    Parameters
    ----------
    K : (n, n) sparse SPD
    interior_order : permutation of the non-contact DOFs (a fill-reducing order)
    contact : indices of the contact DOFs (they come last, in this order)
    """

    def __init__(self, K, interior_order, contact):
        t0 = time.perf_counter()
        self.perm = np.concatenate([np.asarray(interior_order), np.asarray(contact)])
        n, m = K.shape[0], len(contact)
        if np.unique(self.perm).size != n or len(self.perm) != n:
            raise ValueError("interior_order and contact must partition the unknowns")
        self.m = m
        A = sp.csc_matrix(K)[self.perm][:, self.perm]
        self._lu = spl.splu(A, permc_spec="NATURAL", diag_pivot_thresh=0.0,
                            options=dict(SymmetricMode=True))
        self.seconds = time.perf_counter() - t0
        pr, pc = self._lu.perm_r, self._lu.perm_c
        tail = np.arange(n - m, n)
        if not (np.array_equal(np.sort(pc[tail]), tail) and np.array_equal(np.sort(pr[tail]), tail)):
            raise RuntimeError("the factorisation reordered the contact block")   # pragma: no cover
        self.n_solves = 0

    def schur(self) -> np.ndarray:
        """The dense Schur complement S (m × m) in the order of ``contact``."""
        n, m = self._lu.shape[0], self.m
        L = self._lu.L.tocsc()[n - m:, n - m:].toarray()
        U = self._lu.U.tocsc()[n - m:, n - m:].toarray()
        # Pr A Pc = L U; on the trailing block, row k of LU is row pr⁻¹… map back to contact order
        pr, pc = self._lu.perm_r, self._lu.perm_c
        # position p in the factor's column order holds original column j with pc[j] = p
        inv_c = np.empty(n, int)
        inv_c[pc] = np.arange(n)
        inv_r = np.empty(n, int)
        inv_r[pr] = np.arange(n)
        rows = inv_r[n - m:] - (n - m)         # factor row p ↔ original row inv_r[p]
        cols = inv_c[n - m:] - (n - m)
        S = np.empty((m, m))
        S[np.ix_(rows, cols)] = L @ U
        return 0.5 * (S + S.T)

    def solve(self, b):
        b = np.asarray(b, float)
        self.n_solves += 1
        x = np.empty_like(b)
        x[self.perm] = self._lu.solve(np.ascontiguousarray(b[self.perm]))
        return x


def solve_condensed_qp(S, w0, Gc, max_iter: int = 200):
    """The friction QP condensed on the contact DOFs: with S the Schur complement (SPD, dense),
    w₀ the contact values of the unconstrained minimiser and G_c (dense) the constraints, solve
    the dual LCP r = G_c w₀ - W μ ≤ 0, μ ≥ 0, μ ⊙ r = 0, W = G_c S⁻¹ G_cᵀ, by the primal–dual
    active-set iteration with a Lawson–Hanson NNLS fallback (:mod:`solvers.lcp`).
    Returns (w, μ, active, iterations, history, method)."""
    cS = sla.cho_factor(S)
    Z = sla.cho_solve(cS, Gc.T)              # S⁻¹ G_cᵀ
    W = Gc @ Z
    W = 0.5 * (W + W.T)
    mu, it, hist, method = solve_lcp(Gc @ w0, lambda js: W[:, js], max_iter)
    w = w0 - Z @ mu
    return w, mu, mu > 0, it, hist, method
