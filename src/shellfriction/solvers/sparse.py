"""Sparse direct factorisation with a single interface, reused across right-hand sides.

scipy's SuperLU is the default (always available), with the ``MMD_AT_PLUS_A`` ordering in
symmetric mode, which on these symmetric systems is several times faster than the default COLAMD
with threshold pivoting (measured in ``benchmarks/``).
If ``pypardiso`` is importable and ``method="auto"``, it is used instead.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spl


class Factor:
    """A factorised sparse matrix: ``solve(b)`` for a vector or an (n, k) block."""

    def __init__(self, A, method: str = "auto"):
        t0 = time.perf_counter()
        A = sp.csc_matrix(A)
        self.n = A.shape[0]
        self.method = _pick(method)
        if self.method == "pardiso":
            import pypardiso

            self._solver = pypardiso.PyPardisoSolver()
            self._A = sp.csr_matrix(A)
            self._solver.factorize(self._A)
        else:
            # symmetric mode without threshold pivoting: K is SPD (Model A) or a saddle point
            # with a nonsingular diagonal ordering (Model B); pivoting off keeps the MMD
            # ordering's fill (measured: 6x faster, half the fill of the default threshold 1)
            try:
                self._lu = spl.splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                                    options=dict(SymmetricMode=True))
            except RuntimeError:            # a zero pivot: fall back to partial pivoting
                self._lu = spl.splu(A, permc_spec="MMD_AT_PLUS_A")
        self.seconds = time.perf_counter() - t0
        self.n_solves = 0

    def solve(self, b):
        b = np.asarray(b, float)
        self.n_solves += 1 if b.ndim == 1 else b.shape[1]
        if self.method == "pardiso":
            return self._solver.solve(self._A, b)
        if b.ndim == 2:
            # SuperLU's block solve is several times slower than column-wise solves here
            # (measured in benchmarks/): solve column by column
            out = np.empty_like(b)
            for j in range(b.shape[1]):
                out[:, j] = self._lu.solve(np.ascontiguousarray(b[:, j]))
            return out
        return self._lu.solve(b)


def _pick(method: str) -> str:
    if method == "auto":
        try:
            import pypardiso  # noqa: F401

            return "pardiso"
        except ImportError:
            return "superlu"
    if method not in ("superlu", "pardiso"):
        raise ValueError(f"sparse solver method must be auto, superlu or pardiso, not {method!r}")
    return method
