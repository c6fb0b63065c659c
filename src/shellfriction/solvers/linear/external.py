"""The backends on optional libraries, used where installed: MKL PARDISO (pypardiso), CHOLMOD
(cholespy) and smoothed-aggregation AMG preconditioning CG (pyamg, solve only, with the
rigid-body near-null space of elasticity). Each is registered in :mod:`.factorize` with a probe
(:func:`module_probe`) and its install command; a Schur complement comes from
:class:`~.base.InteriorSchur`.
"""

from __future__ import annotations

import importlib.util
import time
from typing import Callable

import numpy as np
import scipy.sparse as sp

from ...errors import ConvergenceError, ParameterError
from .base import FactorizationBase, Structure

__all__ = ["module_probe", "PardisoFactorization", "CholespyFactorization", "rigid_body_modes",
           "AMGConjugateGradient"]


def module_probe(module: str) -> Callable:
    """The availability probe of a backend that needs the installed ``module``: a function
    returning (available, reason). It looks the module up without importing it (importing
    pyamg alone costs more than the command line's start-up); a module that is installed but
    fails to import is reported by the backend when it is used, as an ImportError naming it."""
    def probe():
        try:
            found = importlib.util.find_spec(module) is not None
        except (ImportError, ValueError) as exc:
            return False, f"{type(exc).__name__}: {exc}"
        return (True, f"{module} installed") if found else (False, f"{module} is not installed")
    return probe


class PardisoFactorization(FactorizationBase):
    """MKL PARDISO through pypardiso, real SPD mode (mtype 2, upper triangle); the factor is
    kept between solves; blocks of right-hand sides go to PARDISO in one call."""

    backend = "pardiso"

    def __init__(self, A, *, schur=None, structure=None):
        import pypardiso
        t0 = time.perf_counter()
        self.n = A.shape[0]
        self.n_solves = 0
        self._A = sp.triu(sp.csr_matrix(A, dtype=float), format="csr")
        self._A.sort_indices()
        self._ps = pypardiso.PyPardisoSolver(mtype=2)
        self._ps.factorize(self._A)
        self.seconds = time.perf_counter() - t0
        ip = self._ps.get_iparm
        self.info = dict(ordering="METIS (PARDISO iparm(2) = 2)", fill=int(ip(18)),
                         nnz_A=int(A.nnz), memory_bytes=1024 * int(max(ip(15), ip(16) + ip(17))))

    def solve(self, b):
        b = self.checked_rhs(b)
        return np.asarray(self._ps.solve(self._A, b)).reshape(b.shape)


class CholespyFactorization(FactorizationBase):
    """CHOLMOD (supernodal Cholesky, AMD/METIS ordering by CHOLMOD) through cholespy."""

    backend = "cholespy"

    def __init__(self, A, *, schur=None, structure=None):
        from cholespy import CholeskySolverD, MatrixType
        t0 = time.perf_counter()
        C = sp.csc_matrix(A, dtype=float)
        C.sort_indices()
        self.n = C.shape[0]
        self.n_solves = 0
        self._f = CholeskySolverD(self.n, C.indptr.astype(np.int32), C.indices.astype(np.int32),
                                  C.data, MatrixType.CSC)
        self.seconds = time.perf_counter() - t0
        self.info = dict(ordering="CHOLMOD default (AMD / METIS)", nnz_A=int(C.nnz))

    def solve(self, b):
        b = np.ascontiguousarray(self.checked_rhs(b))
        x = np.empty_like(b)
        self._f.solve(b, x)
        return x


def rigid_body_modes(structure: Structure) -> np.ndarray | None:
    """(n, r) near-null space of elasticity: the translations (one per component) and, with
    ``points``, the infinitesimal rotations (1 in 2D, 3 in 3D); None without components."""
    comp = structure.component
    if comp is None:
        return None
    nc = int(comp.max()) + 1
    modes = [(comp == c).astype(float) for c in range(nc)]
    if structure.points is not None and structure.points.shape[1] == nc and nc in (2, 3):
        x = structure.points - structure.points.mean(axis=0)
        for a, b in ([(0, 1)] if nc == 2 else [(0, 1), (1, 2), (0, 2)]):
            r = np.zeros(comp.size)
            r[comp == a] = -x[comp == a, b]
            r[comp == b] = x[comp == b, a]
            modes.append(r)
    return np.column_stack(modes)


class AMGConjugateGradient(FactorizationBase):
    """Smoothed-aggregation AMG (pyamg) as the preconditioner of CG, to the relative residual
    ||b - A x|| / ||b|| <= tol (checked on the true residual; ConvergenceError otherwise).
    Solve only: no Schur complement. ``info["iterations"]``: CG iterations of the last solve."""

    backend = "amg-cg"

    def __init__(self, A, *, structure=None, tol: float = 1e-10, maxiter: int = 2000):
        import pyamg
        from pyamg.krylov import cg
        t0 = time.perf_counter()
        if not (0.0 < float(tol) < 1.0):
            raise ParameterError("tol", tol, "(0, 1)", "relative residual of CG")
        self.n = A.shape[0]
        self.n_solves = 0
        self.tol, self.maxiter = float(tol), int(maxiter)
        self._A = sp.csr_matrix(A, dtype=float)
        B = None if structure is None else rigid_body_modes(structure)
        self._ml = pyamg.smoothed_aggregation_solver(self._A, B=B, symmetry="symmetric")
        self._M = self._ml.aspreconditioner(cycle="V")
        self._cg = cg
        self.seconds = time.perf_counter() - t0
        self.info = dict(ordering="none (iterative)", nnz_A=int(A.nnz), tol=self.tol,
                         near_null_space=0 if B is None else B.shape[1],
                         levels=len(self._ml.levels),
                         operator_complexity=float(self._ml.operator_complexity()))

    def _solve1(self, b):
        nb = np.linalg.norm(b)
        if nb == 0.0:
            return np.zeros_like(b)
        x, its, tol = None, 0, self.tol
        for _ in range(4):                 # restart on the true residual if CG's drifted
            res = []
            x, _ = self._cg(self._A, b, x0=x, tol=tol, M=self._M, maxiter=self.maxiter,
                            residuals=res)
            its += len(res) - 1
            rel = np.linalg.norm(b - self._A @ x) / nb
            if rel <= self.tol:
                self.info.update(iterations=its, residual=rel)
                return x
            tol = tol * self.tol / rel
        raise ConvergenceError(f"amg-cg did not reach the relative residual {self.tol:g} "
                               f"({rel:.3g} after {its} iterations)")

    def solve(self, b):
        b = self.checked_rhs(b)
        if b.ndim == 1:
            return self._solve1(b)
        return np.column_stack([self._solve1(b[:, j]) for j in range(b.shape[1])])
