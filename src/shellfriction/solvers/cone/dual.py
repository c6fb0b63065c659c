"""The dual operator of a cone QP for the semismooth Newton method (:mod:`.ssn`): W = C P^-1 C^T
on the rows that matter, from one Cholesky factorisation of P.

With P = U^T U, Y_E = U^-T C_E^T for the cones E that were ever active and W_EE = Y_E^T Y_E,
cached and extended as E grows (as :mod:`.lcp` computes W's columns lazily); once E would hold
:attr:`DualOperator.FULL_FRACTION` of all rows (and C is sparse) W is formed whole from P^-1
(LAPACK potri), which is then cheaper. Every other product with W costs one solve with the
factor.

The unknowns of P are factorised in the order in which the rows of C first touch them (for
Model A's C, which couples the unknowns of one node per cone, node by node). A column of
C_E^T is then zero above its first nonzero row f, and so is the column of Y: the triangular
solve and the Gram matrix run on tiles of rows with only the columns that have reached them
(:func:`staircase_solve`, :func:`staircase_gram`), about a third of the dense flops where
the f are spread evenly. Each block of Y is stored from its first nonzero row on, and is solved
in place (its products formed in Y's own F order, so that no reordered copy or n x k
temporary is made).

Memory: a problem that owns P (``ConeProblem(..., overwrite_P=True)``, as Model A's released
Schur complement) is factorised in P's own array, which then holds U above the diagonal and P
below it (:class:`PackedSPD`): one n x n array for P and its factor.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spl

from ...errors import ParameterError

__all__ = ["DualOperator", "PackedSPD", "largest_eigenvalue"]


class PackedSPD:
    """An SPD matrix P factorised in place: ``A`` (n x n, F-ordered) holds the Cholesky factor U
    (P = U^T U) in its upper triangle and P's strict lower triangle below it, ``diag`` P's
    diagonal; ``perm`` (or None) the order of A's unknowns (A = P[perm][:, perm]).

    ``P @ x`` is BLAS symv/symm on the lower triangle with P's diagonal put back for the call
    (no n x n temporary); ``np.asarray(packed)`` rebuilds P (a new n x n array, for the
    backends that need P itself)."""

    def __init__(self, A, diag, perm=None):
        self.A, self.diag, self.perm = A, diag, perm
        self.iperm = None if perm is None else np.argsort(perm)
        self.shape = A.shape
        self.ndim, self.dtype = 2, A.dtype

    def __matmul__(self, x):
        x = np.asarray(x, dtype=float)
        xp = x if self.perm is None else x[self.perm]
        A = self.A
        u = A.diagonal().copy()
        A[np.diag_indices_from(A)] = self.diag
        try:
            if xp.ndim == 1:
                y = sla.blas.dsymv(1.0, A, xp, lower=1)
            else:
                y = sla.blas.dsymm(1.0, A, np.asfortranarray(xp), side=0, lower=1)
        finally:
            A[np.diag_indices_from(A)] = u
        return y if self.iperm is None else y[self.iperm]

    def __array__(self, dtype=None, copy=None):
        P = np.tril(self.A, -1)
        P += P.T
        P[np.diag_indices_from(P)] = self.diag
        if self.iperm is not None:
            P = P[np.ix_(self.iperm, self.iperm)]
        return P if dtype is None else P.astype(dtype, copy=False)


class DualOperator:
    """The dual quantities of a cone problem from one Cholesky factorisation of P.

    solve(b) = P^-1 b; add_cones(cones) extends the cache of Y = U^-T C_E^T and of the Gram
    matrix G = W_EE (rows in cache order; ``pos[row]`` = position or -1)."""

    def __init__(self, problem):
        t0 = time.perf_counter()
        self.problem = problem
        self.staircase = problem.n >= self.STAIRCASE_MIN
        self.perm = first_touch_order(problem.C) if self.staircase else None
        P = np.asarray(problem.P)
        own = self.perm is not None                  # the copy cho_factor would make anyway
        if own:
            P = P[np.ix_(self.perm, self.perm)].T      # symmetric: F-ordered, no second copy
            self.iperm = np.argsort(self.perm)
        elif problem.overwrite_P and P.flags.writeable and (P.flags.f_contiguous
                                                           or P.flags.c_contiguous):
            P = P if P.flags.f_contiguous else P.T    # symmetric: the F-ordered view
            own = True
        diag = np.diag(P).copy() if own and problem.overwrite_P else None
        try:
            self.cf = sla.cho_factor(P, lower=False, overwrite_a=own, check_finite=False)
        except np.linalg.LinAlgError:
            if diag is not None:                       # P's upper triangle is lost: rebuild
                problem.P = np.asarray(PackedSPD(P, diag, self.perm))
            raise ParameterError("P", "matrix whose Cholesky factorisation fails",
                                 "symmetric positive definite") from None
        if diag is not None:                           # P's own array (or its copy) is the
            problem.P = PackedSPD(self.cf[0], diag, self.perm)     # factor now
        del P
        self.seconds_factor = time.perf_counter() - t0
        self.seconds_columns = 0.0
        self.C = problem.C
        # C with its columns in the factor's order
        self.Cp = self.C if self.perm is None else (self.C[:, self.perm] if sp.issparse(self.C)
                                                    else np.asarray(self.C)[:, self.perm])
        self.idx = problem.index
        self.pos = np.full(problem.m, -1, np.int64)
        self.cached = np.zeros(problem.n_cones, bool)
        self.rows = np.zeros(0, np.int64)
        self.blocks: list[tuple[int, np.ndarray]] = []   # (r0, Y below row r0)
        self._G = np.zeros((0, 0))
        self.nE = 0
        self.groups: dict = {}
        self.full = False

    #: the cached fraction of the rows above which W is formed whole (potri runs at about half
    #: the flop rate of trsm/syrk; W from P^-1 is also a little less accurate, which a lower
    #: threshold shows as a rejected polishing step on the face problems of tests/test_cone.py)
    FULL_FRACTION = 0.75
    #: the size of P from which its unknowns are reordered and Y, W_EE computed by tiles
    #: (below a few tiles of :func:`staircase_solve` there are no zeros to skip)
    STAIRCASE_MIN = 2048

    def solve(self, b):
        """P^-1 b (b of shape (n,) or (n, k), in the problem's order)."""
        if self.perm is None:
            return sla.cho_solve(self.cf, b, check_finite=False)
        return sla.cho_solve(self.cf, b[self.perm], check_finite=False)[self.iperm]

    def _make_full(self, block: int = 1024):
        Pinv, info = sla.lapack.dpotri(self.cf[0], lower=0)
        if info != 0:                                        # pragma: no cover
            raise np.linalg.LinAlgError(f"potri failed (info = {info})")
        iu = np.tril_indices_from(Pinv, -1)
        Pinv[iu] = Pinv.T[iu]
        m = self.problem.m
        C = sp.csr_matrix(self.Cp) if sp.issparse(self.Cp) else np.asarray(self.Cp)
        G = np.empty((m, m))
        for i0 in range(0, m, block):                       # W = C P^-1 C^T by row blocks
            i1 = min(m, i0 + block)
            CP = np.asarray(C[i0:i1] @ Pinv)                # (b, n), no m x n temporary
            G[i0:i1] = np.asarray(C @ CP.T).T
        del Pinv
        iu = np.triu_indices(m, 1)
        G[iu] = 0.5 * (G[iu] + G.T[iu])
        G.T[iu] = G[iu]
        self._G = G
        self.nE = m
        self.pos = np.arange(m)
        self.rows = np.arange(m)
        self.cached[:] = True
        self.blocks = []
        self.full = True
        self.groups = {d: (cones, rows) for d, (cones, rows) in self.idx.groups.items()}

    def Ct(self, v):
        """C^T v for a full (m,) vector."""
        return self.C.T @ v

    @property
    def G(self) -> np.ndarray:
        return self._G[:self.nE, :self.nE]

    def _columns(self, rows):
        """(r0, Y, first) for the rows of C just cached: Y = U^-T C_rows^T below row r0, the
        first row where any of its columns is nonzero (all of Y above it is zero and is not
        stored), and ``first`` (each column's first nonzero row, counted from r0) on the
        staircase path (None otherwise)."""
        B = self.Cp[rows]
        if not self.staircase:
            B = np.asfortranarray((B.toarray() if sp.issparse(B) else np.asarray(B)).T)
            return 0, sla.solve_triangular(self.cf[0], B, trans="T", lower=False,
                                           check_finite=False), None
        if sp.issparse(B):
            B = sp.csr_matrix(B)
            B.eliminate_zeros()
            first = np.minimum.reduceat(B.indices, B.indptr[:-1])   # rows of C are not zero
            r0 = int(first.min())
            B = B[:, r0:].toarray().T                 # F-ordered (n - r0, k), no copy of zeros
        else:
            B = np.asarray(B)
            first = np.argmax(B != 0, axis=1)
            r0 = int(first.min())
            B = np.asfortranarray(B[:, r0:].T)
        first = first - r0
        U = self.cf[0][r0:, r0:]
        return r0, staircase_solve(U, B, first), first

    def add_cones(self, cones) -> int:
        """Cache the cones not yet cached; returns how many were added. When the cache would
        hold more than ``FULL_FRACTION`` of all rows and C is sparse, W is formed whole instead
        (P^-1 by LAPACK potri, 2/3 n^3, then C P^-1 C^T), which is then cheaper than columns."""
        cones = np.asarray(cones, np.int64)
        cones = np.unique(cones[~self.cached[cones]])
        if cones.size == 0:
            return 0
        t0 = time.perf_counter()
        rows = self.idx.rows_of(cones)
        if sp.issparse(self.C) and self.nE + rows.size > self.FULL_FRACTION * self.problem.m:
            self._make_full()
            self.seconds_columns += time.perf_counter() - t0
            return int(cones.size)
        r0, Y, first = self._columns(rows)
        k, n0 = rows.size, self.nE
        n1 = n0 + k
        if n1 > self._G.shape[0]:                    # room for a few later additions
            cap = min(n1 + max(64, n1 // 8), self.problem.m)
            G = np.zeros((cap, cap))
            G[:n0, :n0] = self._G[:n0, :n0]
            self._G = G
        off = 0
        for rb, Yb in self.blocks:                   # W between the new and the cached rows
            c = max(r0, rb)                          # both blocks are zero above their r0
            X = Yb[c - rb:].T @ Y[c - r0:]
            self._G[off:off + Yb.shape[1], n0:n1] = X
            self._G[n0:n1, off:off + Yb.shape[1]] = X.T
            off += Yb.shape[1]
        if self.staircase:
            self._G[n0:n1, n0:n1] = staircase_gram(Y, first)
        else:
            Gnn = sla.blas.dsyrk(1.0, Y, trans=1)       # upper triangle of Y^T Y
            self._G[n0:n1, n0:n1] = np.triu(Gnn) + np.triu(Gnn, 1).T
        self.blocks.append((r0, Y))
        self.pos[rows] = np.arange(n0, n1)
        self.rows = np.concatenate([self.rows, rows])
        self.cached[cones] = True
        self.nE = n1
        # local layout of the cached cones, per dimension: (cones, local rows (k, d))
        allc = np.flatnonzero(self.cached)
        self.groups = {}
        for d in (1, 2, 3):
            cd = allc[self.idx.dims[allc] == d]
            if cd.size:
                self.groups[d] = (cd, self.pos[self.idx.offsets[cd]][:, None] + np.arange(d))
        self.seconds_columns += time.perf_counter() - t0
        return int(cones.size)


def first_touch_order(C):
    """The order of C's columns by the first row that touches each (stable; unknowns no row
    touches last), or None if that is the identity."""
    Cc = sp.csc_matrix(C) if sp.issparse(C) else sp.csc_matrix(np.asarray(C) != 0)
    Cc.eliminate_zeros()
    n = Cc.shape[1]
    nz = np.diff(Cc.indptr) > 0
    first = np.full(n, Cc.shape[0], np.int64)
    first[nz] = np.minimum.reduceat(Cc.indices, Cc.indptr[:-1][nz]) if nz.any() else first[nz]
    perm = np.argsort(first, kind="stable")
    return None if (perm == np.arange(n)).all() else perm


def _tiles(n: int, tile: int):
    return [(a, min(n, a + tile)) for a in range(0, n, tile)]


def staircase_solve(U, B, first, tile: int = 512, chunk: int = 1024) -> np.ndarray:
    """Y = U^-T B for the upper triangular U (n x n) and B (n, k) whose column c is zero above
    row ``first[c]``: Y has the same zeros, and each tile of rows is solved (trsm) and applied
    to the later tiles (gemm) only for the columns that have reached it. Where ``first`` is
    sorted and B is F-ordered (as the dual operator's are), B is overwritten with Y and
    returned; the gemm's product is formed F-ordered (as (Y^T U)^T), in blocks of ``chunk``
    columns, so that no temporary is larger than (n, chunk)."""
    n, k = B.shape
    order = np.argsort(first, kind="stable")
    fs = first[order]
    inplace = bool((order == np.arange(k)).all()) and B.flags.f_contiguous
    Y = B if inplace else np.array(B[:, order], order="F")
    for a, b in _tiles(n, tile):
        c = int(np.searchsorted(fs, b))                   # columns nonzero in rows a..b-1
        if c == 0:
            continue
        Y[a:b, :c] = sla.solve_triangular(U[a:b, a:b], Y[a:b, :c], trans="T", lower=False,
                                          check_finite=False)
        if b < n:
            Ut = U[a:b, b:]
            for c0 in range(0, c, chunk):
                c1 = min(c, c0 + chunk)
                Y[b:, c0:c1] -= (Y[a:b, c0:c1].T @ Ut).T
    if inplace:
        return Y
    out = np.empty_like(Y)
    out[:, order] = Y
    return out


def staircase_gram(Y, first, block: int = 512) -> np.ndarray:
    """Y^T Y (symmetric, k x k, C-ordered) for Y (n, k) whose column c is zero above row
    ``first[c]``: by blocks of columns (sorted by ``first``), each against the earlier columns
    over the rows from the block's first nonzero row on (gemm). Where ``first`` is sorted, Y is
    used as it is (no reordered copy)."""
    n, k = Y.shape
    order = np.argsort(first, kind="stable")
    fs = first[order]
    sorted_ = bool((order == np.arange(k)).all())
    Ys = Y if sorted_ else np.asfortranarray(Y[:, order])
    G = np.empty((k, k))
    for q0, q1 in _tiles(k, block):                      # the lower triangle, row blocks
        r0 = int(fs[q0])
        G[q0:q1, :q1] = Ys[r0:, q0:q1].T @ Ys[r0:, :q1]
    for q0, q1 in _tiles(k, block):                      # the upper triangle from the lower
        D = G[q0:q1, q0:q1]
        G[q0:q1, q0:q1] = np.tril(D) + np.tril(D, -1).T
        G[q0:q1, q1:] = G[q1:, q0:q1].T
    if sorted_:
        return G
    inv = np.argsort(order)
    return G[np.ix_(inv, inv)]


def largest_eigenvalue(G) -> float:
    """The largest eigenvalue of the SPD matrix G (Lanczos for large G; a Gershgorin bound if
    ARPACK does not converge)."""
    k = G.shape[0]
    if k <= 400:
        return float(sla.eigvalsh(G, subset_by_index=[k - 1, k - 1])[0])
    try:
        return float(spl.eigsh(G, k=1, which="LA", tol=1e-8, v0=np.ones(k),
                               ncv=min(k, 24), return_eigenvectors=False)[0])
    except spl.ArpackNoConvergence:                          # pragma: no cover
        return float(np.abs(G).sum(axis=1).max())
