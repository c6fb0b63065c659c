"""The "superlu" backend: scipy's SuperLU, always available. Symmetric mode with the
``MMD_AT_PLUS_A`` ordering and no threshold pivoting (partial pivoting as a fallback on a zero
pivot); its Schur complement is the trailing block of one LU in a contact-last order (the
interior ordered by geometric nested dissection when a structure is given, else by SuperLU's MMD
of A_ii).
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp

from ...errors import ParameterError
from .base import FactorizationBase, InteriorSchur

__all__ = ["SuperLUFactorization", "superlu_backend"]


#: a pivot of the Schur block below this fraction of the largest pivot makes it singular
SINGULAR_PIVOT = 1e-10


def _splu(A, permc_spec):
    """SuperLU in symmetric mode without threshold pivoting; partial pivoting on a zero pivot."""
    import scipy.sparse.linalg as spl           # loaded on use: the registry loads without it

    try:
        return spl.splu(A, permc_spec=permc_spec, diag_pivot_thresh=0.0,
                        options=dict(SymmetricMode=True)), "symmetric mode, no pivoting"
    except RuntimeError:
        return spl.splu(A, permc_spec=permc_spec), "partial pivoting (zero pivot met)"


class SuperLUFactorization(FactorizationBase):
    """scipy SuperLU (see the module docstring). ``column_solves``: solve a block column by
    column instead of SuperLU's block solve (which was measured 2-3x faster with scipy 1.17, in
    2D and 3D: benchmarks/linear_solvers.txt)."""

    backend = "superlu"

    def __init__(self, A, *, schur=None, structure=None, column_solves: bool = False):
        t0 = time.perf_counter()
        A = sp.csc_matrix(A, dtype=float)
        self.n = n = A.shape[0]
        self.n_solves = 0
        self.column_solves = bool(column_solves)
        self.schur_index = schur
        self._order = None
        if schur is None:
            self._lu, piv = _splu(A, "MMD_AT_PLUS_A")
            ordering = "MMD_AT_PLUS_A"
        else:
            interior = np.setdiff1d(np.arange(n), schur)
            if structure is not None:
                from .dissection import dissection_tree
                order = dissection_tree(A, structure.nodes, keep=schur).perm
                ordering = "geometric nested dissection, schur set last (NATURAL)"
            else:
                lu_ii, _ = _splu(A[interior][:, interior], "MMD_AT_PLUS_A")
                order = np.concatenate([interior[np.argsort(lu_ii.perm_c)], schur])
                del lu_ii
                ordering = "MMD_AT_PLUS_A of A_ii, schur set last (NATURAL)"
            self._order = order
            self._lu, piv = _splu(A[order][:, order], "NATURAL")
            self._S = self._trailing_block(len(schur))
        self.seconds = time.perf_counter() - t0
        nnz = int(self._lu.L.nnz + self._lu.U.nnz)
        self.info = dict(ordering=ordering, pivoting=piv, fill=nnz, nnz_A=int(A.nnz),
                         memory_bytes=12 * nnz)

    def _trailing_block(self, m):
        """S = L_cc U_cc from P_r B P_c = L U (B = A in the contact-last order), mapped back
        to the order of the schur set; None if the factorisation moved the block, or if the
        block is singular (A singular with A_ii regular, e.g. a body held only through the
        Schur set: the full solves that condensed_rhs and recover use would then divide by
        S's zero pivots, so the caller factorises A_ii alone)."""
        lu, n = self._lu, self.n
        tail = np.arange(n - m, n)
        inv_r = np.argsort(lu.perm_r)
        inv_c = np.argsort(lu.perm_c)
        if not (np.array_equal(np.sort(inv_r[tail]), tail)
                and np.array_equal(np.sort(inv_c[tail]), tail)):
            return None                         # pivoting moved it: the caller falls back
        pivots = np.abs(lu.U.diagonal())
        if pivots[n - m:].min() <= SINGULAR_PIVOT * pivots.max():
            return None                         # A (and S) singular: the caller falls back
        L = lu.L.tocsc()[n - m:, n - m:].toarray()
        U = lu.U.tocsc()[n - m:, n - m:].toarray()
        S = np.empty((m, m))
        S[np.ix_(inv_r[tail] - (n - m), inv_c[tail] - (n - m))] = L @ U
        return 0.5 * (S + S.T)

    def _lu_solve(self, b):
        if b.ndim == 2 and self.column_solves:
            out = np.empty_like(b)
            for j in range(b.shape[1]):
                out[:, j] = self._lu.solve(np.ascontiguousarray(b[:, j]))
            return out
        return self._lu.solve(np.ascontiguousarray(b))

    def _solve(self, b):
        if self._order is None:
            return self._lu_solve(b)
        x = np.empty_like(b)
        x[self._order] = self._lu_solve(b[self._order])
        return x

    def solve(self, b):
        """x = A^-1 b, b of shape (n,) or (n, k)."""
        return self._solve(self.checked_rhs(b))

    # Schur set last in one LU: S is its trailing block; with z = A^-1 [b_i; 0],
    # z_c = -S^-1 A_ci A_ii^-1 b_i, so the condensed rhs is b_c + S z_c, and
    # A^-1 [b_i; S (x_c - z_c)] has the schur part x_c and the interior part A_ii^-1 (b_i - A_ic x_c).
    def schur(self, copy: bool = True):
        if self.schur_index is None:
            self.refuse_schur("schur()")
        return self._S.copy() if copy else self._S

    def release_schur(self):
        """A copy of S: this backend's condensed_rhs() and recover() use S itself, so it keeps
        its own (the memory saving of :meth:`~.multifrontal.StructuredCholesky.release_schur`
        is not available here)."""
        return self.schur(copy=True)

    def _interior_only(self, b):
        z = b.copy()
        z[self.schur_index] = 0.0
        return self._solve(z)

    def condensed_rhs(self, b):
        if self.schur_index is None:
            self.refuse_schur("condensed_rhs()")
        b = self.checked_rhs(b)
        c = self.schur_index
        return b[c] + self._S @ self._interior_only(b)[c]

    def recover(self, b, x_c):
        if self.schur_index is None:
            self.refuse_schur("recover()")
        b = self.checked_rhs(b)
        c = self.schur_index
        x_c = np.asarray(x_c, float)
        if x_c.shape != (c.size,) + b.shape[1:]:
            raise ParameterError("x_c", f"array of shape {x_c.shape}", f"shape {(c.size,) + b.shape[1:]}")
        z = self._interior_only(b)
        r = b.copy()
        r[c] = self._S @ (x_c - z[c])
        x = self._solve(r)
        x[c] = x_c
        return x


def superlu_backend(A, *, schur, structure, **options):
    """The "superlu" factory: :class:`SuperLUFactorization`, or :class:`~.base.InteriorSchur` over
    SuperLU where pivoting moved the Schur block out of the trailing position or A is singular
    (its Schur block then is too)."""
    F = SuperLUFactorization(A, schur=schur, structure=structure, **options)
    if schur is not None and F._S is None:         # moved by pivoting, or singular
        return InteriorSchur(A, schur, lambda Aii: SuperLUFactorization(Aii, **options), "superlu")
    return F
