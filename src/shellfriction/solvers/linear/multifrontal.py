"""Multifrontal sparse Cholesky for SPD matrices on structured grids, carrying a Schur complement.

The unknowns of A (n x n, sparse, symmetric positive definite) sit on the nodes of a structured
grid: ``coords`` (n, d), d = 2 or 3, holds the integer grid node of every unknown (several
unknowns -- the displacement components -- may share a node).

Ordering (:mod:`shellfriction.solvers.linear.dissection`): geometric nested dissection of the
node box; boxes of at most ``leaf`` nodes are eliminated whole. The unknowns ``keep`` (any index
set, in any order, e.g. the contact face) are left out of the recursion and form the root front,
so that the root's update matrix *is* the Schur complement

    S = A_kk - A_ki A_ii^-1 A_ik            (k = keep, i = the other unknowns),

returned in the order of ``keep``. With ``keep=None`` the top separator is the root and the
factorisation is a plain Cholesky A = L L^T.

Symbolic phase: each front's boundary (the later unknowns its columns of L touch) is taken from
A's sparsity graph and the children's boundaries, not from a geometric assumption, so any subset
of a box (clamped faces removed, arbitrary ``keep``) is handled exactly. Numeric phase, per front
in postorder: assemble A's entries and extend-add the children's update matrices (index maps, on
lower triangles only), then LAPACK ``potrf`` on the pivot block, ``trsm`` for the boundary rows
of L and ``syrk`` for the update matrix passed to the parent (scipy.linalg.lapack / blas). With a
``keep`` set, the rows of L in it serve the update matrices only and are not stored (they are
most of the largest fronts): the factor kept is that of A_ii, and the condensed right-hand side
b_k - A_ki A_ii^-1 b_i and the recovery A_ii x_i = b_i - A_ik x_k use solves with it and the
sparse coupling A_ki. The top separator's update goes into the root directly. Solves run
forward and backward through the tree with BLAS-3 for blocks of right-hand sides.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
from scipy.linalg import blas, lapack

from ...errors import ParameterError, SolverError
from .base import FactorizationBase
from .dissection import DEFAULT_LEAF, DissectionTree, check_inputs, dissection_tree

__all__ = ["DEFAULT_LEAF", "DissectionTree", "NotPositiveDefiniteError", "StructuredCholesky",
           "dissection_tree"]


class NotPositiveDefiniteError(SolverError, ValueError):
    """A pivot block of the Cholesky factorisation is not positive definite."""


def _symbolic(tree: DissectionTree, Lp: sp.csc_matrix):
    """Boundary of every front from the lower triangle Lp of P A P^T (CSC) and the children."""
    ip, ind = Lp.indptr, Lp.indices
    for f in tree.fronts:
        rows = ind[ip[f.p0]:ip[f.p1]]
        parts = [rows[rows >= f.p1]]
        for k in f.children:
            b = tree.fronts[k].boundary
            parts.append(b[b >= f.p1])
        f.boundary = np.unique(np.concatenate(parts)).astype(np.int64)


def _runs(idx):
    """(start, stop) of the maximal runs of consecutive values in the sorted array idx, as
    positions in idx."""
    if idx.size == 0:
        return []
    if idx.size <= 96:                  # a Python pass is cheaper than numpy calls here
        v = idx.tolist()
        cuts = [i for i in range(1, len(v)) if v[i] != v[i - 1] + 1]
        return list(zip([0, *cuts], [*cuts, len(v)]))
    br = np.flatnonzero(np.diff(idx) != 1) + 1
    st = np.concatenate([[0], br])
    en = np.concatenate([br, [idx.size]])
    return list(zip(st.tolist(), en.tolist()))


def _add(F, r, c, U, lower):
    """F[r][:, c] += U for sorted index arrays r, c (F and U column-major); ``lower``: U and its
    target are lower triangles (r is c), so blocks above the diagonal are skipped. Blocks of
    consecutive rows and columns are added as slices; scattered rows through the transposed
    (row-major) views, so that every gather runs along memory."""
    if U.size == 0:
        return
    cr = _runs(c)
    rr = _runs(r)
    if len(rr) * len(cr) <= 256:                  # (measured: 2048 was slower in 3D)
        for s, t in cr:
            cs = slice(c[s], c[s] + t - s)
            for a, b in rr:
                if lower and b <= s:               # rows a..b-1 all above column s
                    continue
                F[r[a]:r[a] + b - a, cs] += U[a:b, s:t]
        return
    Ft, Ut = F.T, U.T
    if len(cr) > 256:                              # scattered columns too
        Ft[np.ix_(c, r)] += Ut
        return
    for s, t in cr:
        a = s if lower else 0
        Ft[c[s]:c[s] + t - s, r[a:]] += Ut[s:t, a:]


class StructuredCholesky(FactorizationBase):
    """Multifrontal Cholesky of an SPD matrix on a structured grid (see the module docstring).

    Parameters
    ----------
    A : (n, n) sparse SPD matrix (only its lower triangle is read; symmetry is checked).
    coords : (n, d) integer array, the grid node of each unknown (d = 2 or 3).
    keep : optional index array (any order): the unknowns of the Schur complement.
    leaf : maximal number of grid nodes in a leaf box.

    Attributes: ``n``, ``backend`` ("multifrontal"), ``seconds`` (factorisation time, s),
    ``n_solves``, ``info`` (fill = nnz of L, flops, peak front size, memory in bytes, ordering,
    number of fronts, time of the phases), ``schur_index`` (keep or None).
    """

    backend = "multifrontal"

    def __init__(self, A, coords, *, keep=None, leaf: int = DEFAULT_LEAF):
        t0 = time.perf_counter()
        n, coords, keep = check_inputs(A, coords, keep)
        A = sp.csr_matrix(A, dtype=float)
        scale = abs(A).max() if A.nnz else 0.0
        asym = abs(A - A.T).max() if A.nnz else 0.0
        if not asym <= 1e-12 * scale:
            raise ParameterError("A", f"a matrix with max |A - A^T| = {asym:.3g}",
                                 "symmetric matrices", f"max |A| = {scale:.3g}")
        self.n = n
        self.schur_index = keep if keep is not None and keep.size else None
        tree = dissection_tree(A, coords, keep, leaf)
        self.tree = tree
        self.perm = tree.perm
        self._iperm = np.empty(n, np.int64)
        self._iperm[tree.perm] = np.arange(n)
        Ap = A[tree.perm][:, tree.perm]
        Lp = sp.tril(Ap, format="csc")
        Lp.sort_indices()
        _symbolic(tree, Lp)
        self._p_keep = n - tree.n_keep             # positions >= p_keep: the keep set
        # A_ki (permuted): the keep rows of L are not stored, so the interior solves and these
        # couplings give condensed right-hand sides and the recovery
        self._A_ki = Ap[self._p_keep:, :self._p_keep].tocsr() if tree.n_keep else None
        del Ap
        t_sym = time.perf_counter() - t0
        self._factor(Lp)
        self.n_solves = 0
        self._S_full = False
        self._S_chol = None
        self.seconds = time.perf_counter() - t0
        ne = np.array([f.p1 - f.p0 for f in tree.fronts], float)
        nb = np.array([f.boundary.size for f in tree.fronts], float)
        root_keep = tree.n_keep > 0
        if root_keep:
            ne[-1] = 0.0                            # the root (keep) block is not factorised
        self.info = dict(
            ordering=f"geometric nested dissection (leaf {tree.leaf} nodes)"
                     + (", keep set last as the root front" if root_keep else ""),
            nnz_A=int(A.nnz), fill=int((ne * (ne + 1) / 2 + ne * nb).sum()),
            flops=float((ne**3 / 3 + ne**2 * nb + ne * nb**2).sum()),
            peak_front=int((ne + nb).max() if not root_keep else max((ne + nb).max(), tree.n_keep)),
            n_fronts=len(tree.fronts), factor_bytes=int(self._bytes),
            schur_bytes=int(8 * tree.n_keep**2),
            memory_bytes=int(self._bytes + 8 * tree.n_keep**2),
            seconds_symbolic=t_sym, seconds_numeric=self.seconds - t_sym)

    # ------------------------------------------------------------------ numeric factorisation
    def _factor(self, Lp):
        """Numeric phase (module docstring): ``self._L`` holds L11 and the interior rows of L21;
        the top separator's update goes into the root when its boundary is the keep set."""
        tree = self.tree
        ip, ind, val = Lp.indptr, Lp.indices, Lp.data
        pending = {}
        self._L = []
        self._bytes = 0
        last = len(tree.fronts) - 1
        m, pk = tree.n_keep, self._p_keep
        self._S = np.zeros((m, m), order="F") if m else None
        for k, f in enumerate(tree.fronts):
            p0, p1, B = f.p0, f.p1, f.boundary
            ne, nb = p1 - p0, B.size
            root = k == last and m > 0
            F11 = self._S if root else np.zeros((ne, ne), order="F")
            a, b = ip[p0], ip[p1]
            rows, v = ind[a:b], val[a:b]
            cols = np.repeat(np.arange(ne), np.diff(ip[p0:p1 + 1]))
            inE = rows < p1
            F11[rows[inE] - p0, cols[inE]] += v[inE]
            into_root = m > 0 and k == last - 1 and nb == m and B[0] >= pk   # the top sep.
            F21 = np.zeros((nb, ne), order="F")
            F21[np.searchsorted(B, rows[~inE]), cols[~inE]] = v[~inE]
            F22 = None if (root or into_root) else np.zeros((nb, nb), order="F")
            for ch in f.children:
                U = pending.pop(ch, None)
                if U is None:                       # the child had no boundary (or wrote to S)
                    continue
                Bc = tree.fronts[ch].boundary
                k1 = int(np.searchsorted(Bc, p1))
                l1 = Bc[:k1] - p0
                l2 = np.searchsorted(B, Bc[k1:])
                _add(F11, l1, l1, U[:k1, :k1], True)
                if not root:
                    _add(F21, l2, l1, U[k1:, :k1], False)
                    _add(F22 if F22 is not None else self._S, l2, l2, U[k1:, k1:], True)
                del U
            if root:
                self._L.append((None, None))
                break
            L11, L21 = self._eliminate(F11, F21, F22, f, k, into_root)
            if F22 is not None and nb:
                pending[k] = F22
            nbi = int(np.searchsorted(B, pk))
            if nbi < nb:                            # keep only the interior rows of L21
                L21 = np.array(L21[:nbi], order="F")
            self._L.append((L11, L21))
            self._bytes += L11.nbytes + L21.nbytes

    def _eliminate(self, F11, F21, F22, f, k, into_root):
        """potrf on the pivot block, trsm for L21 and syrk for the update (into F22, or into
        the root's Schur complement); returns (L11, L21)."""
        ne, nb = F11.shape[0], F21.shape[0]
        if not ne:
            return F11, F21
        L11, info = lapack.dpotrf(F11, lower=1, clean=0, overwrite_a=1)
        if info != 0:
            nodes = f"grid nodes {f.box[0]} .. {f.box[1]}" if len(f.box) == 2 else ""
            raise NotPositiveDefiniteError(
                f"matrix is not positive definite at front {k} of {len(self.tree.fronts)} "
                f"(depth {f.depth}, {ne} unknowns, {nodes}): leading minor {info} of the "
                "pivot block is not positive")
        if nb:
            F21 = blas.dtrsm(1.0, L11, F21, side=1, lower=1, trans_a=1, overwrite_b=1)
            target = self._S if into_root else F22
            out = blas.dsyrk(-1.0, F21, beta=1.0, c=target, lower=1, overwrite_c=1)
            if into_root:
                self._S = out
        return L11, F21

    # ------------------------------------------------------------------ solves
    def _forward(self, y, upto):
        for k in range(upto):
            f = self.tree.fronts[k]
            L11, L21 = self._L[k]
            if f.p1 == f.p0:
                continue
            x = blas.dtrsm(1.0, L11, y[f.p0:f.p1], lower=1)
            y[f.p0:f.p1] = x
            if L21.shape[0]:
                y[f.boundary[:L21.shape[0]]] -= L21 @ x

    def _backward(self, y, upto):
        for k in range(upto - 1, -1, -1):
            f = self.tree.fronts[k]
            L11, L21 = self._L[k]
            if f.p1 == f.p0:
                continue
            r = y[f.p0:f.p1]
            if L21.shape[0]:
                r = r - L21.T @ y[f.boundary[:L21.shape[0]]]
            y[f.p0:f.p1] = blas.dtrsm(1.0, L11, r, lower=1, trans_a=1)

    def _interior(self, y):
        """y_i <- A_ii^-1 y_i in place (the interior rows of the permuted y; y_k untouched)."""
        nf = len(self.tree.fronts)
        self._forward(y, nf - 1)
        self._backward(y, nf - 1)

    def _permuted(self, b):
        y = b[self.perm]
        return np.ascontiguousarray(y.reshape(self.n, -1))

    def _unpermute(self, y, shape):
        x = np.empty((self.n, y.shape[1]))
        x[self.perm] = y
        return x.reshape(shape)

    def solve(self, b):
        """x = A^-1 b for b of shape (n,) or (n, k) (BLAS-3 through the tree for blocks)."""
        b = self.checked_rhs(b)
        y = self._permuted(b)
        nf = len(self.tree.fronts)
        if self.tree.n_keep:
            pk = self._p_keep
            if self._S_chol is None:
                self._S_chol = sla.cho_factor(self._schur_full("solve()"), lower=True)
            x = y.copy()
            self._interior(x)
            x_c = sla.cho_solve(self._S_chol, y[pk:] - self._A_ki @ x[:pk])
            y[:pk] -= self._A_ki.T @ x_c
            self._interior(y)
            y[pk:] = x_c
        else:
            self._forward(y, nf)
            self._backward(y, nf)
        return self._unpermute(y, b.shape)

    # ------------------------------------------------------------------ Schur complement
    def _need_keep(self, what):
        if not self.tree.n_keep:
            raise ParameterError("keep", None, "an index array", f"{what} needs a factorisation "
                                 "created with keep= (schur=) the index set")

    def _schur_full(self, what):
        S = self.held_schur(what)
        if not self._S_full:                   # lower triangle -> symmetric, block by block
            m = S.shape[0]
            for j0 in range(0, m, 1024):
                j1 = min(m, j0 + 1024)
                D = S[j0:j1, j0:j1]
                S[j0:j1, j0:j1] = np.tril(D) + np.tril(D, -1).T
                S[j0:j1, j1:] = S[j1:, j0:j1].T
            self._S_full = True
        return S

    def schur(self, copy: bool = True) -> np.ndarray:
        """The dense Schur complement S (m x m, symmetric) on ``keep``, in the order of ``keep``.
        ``copy=False`` returns the internal array, read-only (saves m^2 * 8 bytes)."""
        self._need_keep("schur()")
        S = self._schur_full("schur()")
        if copy:
            return S.copy(order="C")
        view = S.T.view()                  # symmetric: the C-ordered view of the F-ordered S
        view.flags.writeable = False
        return view

    def release_schur(self) -> np.ndarray:
        """S (m x m, symmetric, F-ordered, writable) handed over: the caller may overwrite it,
        the factorisation keeps no reference; then schur() and solve() refuse, condensed_rhs()
        and recover() (the interior factor only) still work."""
        self._need_keep("release_schur()")
        S = self._schur_full("release_schur()")      # made symmetric first
        self._S = None
        return S

    def condensed_rhs(self, b):
        """b_k - A_ki A_ii^-1 b_i (shape (m,) or (m, k)) for b of shape (n,) or (n, k)."""
        self._need_keep("condensed_rhs()")
        b = self.checked_rhs(b)
        y = self._permuted(b)
        m, pk = self.tree.n_keep, self._p_keep
        x = y.copy()
        self._interior(x)
        y = y[pk:] - self._A_ki @ x[:pk]
        return y.reshape((m,) + b.shape[1:])

    def recover(self, b, x_c):
        """The full x with x[keep] = x_c and A_ii x_i = b_i - A_ik x_c (shapes as ``solve``)."""
        self._need_keep("recover()")
        b = self.checked_rhs(b)
        m = self.tree.n_keep
        x_c = np.asarray(x_c, dtype=float)
        if x_c.shape != (m,) + b.shape[1:]:
            raise ParameterError("x_c", f"array of shape {x_c.shape}", f"shape {(m,) + b.shape[1:]}")
        y = self._permuted(b)
        x_c = x_c.reshape(m, -1)
        y[:self._p_keep] -= self._A_ki.T @ x_c
        self._interior(y)
        y[self._p_keep:] = x_c
        return self._unpermute(y, b.shape)
