"""The damped semismooth Newton method on Model B's condensed interface equations
(:class:`~shellfriction.models.model_b.interface.Interface`: the slips, and for Coulomb the
friction forces) that every start of :mod:`shellfriction.models.model_b.newton_path` runs
(:func:`interface_newton`); each step is one dense LU solve (:func:`dense_step`) of the
interface's size, or, once successive Jacobians are close, GMRES preconditioned by the last LU
(:class:`KrylovSteps`).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from ...infra import progress
from ...solvers.newton import NewtonResult, newton

#: Newton's stagnation window on the interface (steps without halving the merit)
STALL_WINDOW = 8
#: Newton stops after this many consecutive line-search collapses without progress
TINY_STEPS = 3


def add_sparse(J: np.ndarray, rows, col0: int, M) -> None:
    """Add a sparse matrix into a dense one in place: ``J[rows[i], col0 + j] += M_ij``.

    Parameters
    ----------
    J : ndarray
        The dense matrix, changed in place.
    rows : ndarray of int or int
        The rows of J that M's rows go to, or the first row of a contiguous block.
    col0 : int
        The column of J that M's first column goes to.
    M : sparse matrix
        Duplicate entries are summed first.
    """
    M = sp.coo_matrix(M)
    M.sum_duplicates()
    r = rows[M.row] if isinstance(rows, np.ndarray) else rows + M.row
    J[r, col0 + M.col] += M.data


def _lu(J: np.ndarray) -> tuple:
    """(lu, piv, trans) of getrf on J (overwritten; a C-ordered J as its F-ordered transpose,
    solved with trans = 1, so that it is not copied); raises LinAlgError if exactly singular."""
    J = np.asarray(J, dtype=float)
    c_order = J.flags.c_contiguous and not J.flags.f_contiguous
    lu, piv, info = sla.lapack.dgetrf(J.T if c_order else J, overwrite_a=1)
    if info > 0:
        raise np.linalg.LinAlgError(f"singular Newton matrix (U[{info - 1}, {info - 1}] = 0)")
    return lu, piv, 1 if c_order else 0


def dense_step(J: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The Newton step J⁻¹ b by LAPACK's LU, getrf/getrs (J is overwritten; a C-ordered J is
    factorised as its F-ordered transpose and solved with trans = 1, so that it is not copied).
    An ill-conditioned system (a rigid mode that the guessed stick set does not hold) is no
    error here: Newton rejects a useless step; an exactly singular one raises LinAlgError."""
    return _lu_solve(_lu(J), b)


def _lu_solve(factors: tuple, b) -> np.ndarray:
    """getrs with the (lu, piv, trans) of :func:`_lu`."""
    lu, piv, trans = factors
    return sla.lapack.dgetrs(lu, piv, np.asarray(b, dtype=float), trans=trans)[0]


#: the smallest Newton system for which :class:`KrylovSteps` tries GMRES before an LU: below,
#: an LU (2/3 n³ flops) costs less than the 5-10 memory-bound O(n²) iterations would (every 2D
#: case; in 3D from about 17 x 33 face nodes on)
MIN_KRYLOV = 1500


class _SlowKrylov(Exception):
    """Raised inside GMRES's callback to end a cycle that will not converge in time."""


class KrylovSteps:
    """The Newton steps J⁻¹ b of one Newton run, the LU of the last factorised Jacobian reused:
    GMRES preconditioned by that LU (one cycle of at most ``inner`` iterations, to the relative
    residual ``rtol``, the true residual within 100 ``rtol``), and a new LU (:func:`dense_step`'s)
    of J where that cycle does not get there. Near convergence successive Jacobians differ by 1e-4 of their norm, and 5-10 GMRES
    iterations (each a product with J and a pair of triangular solves, O(n²)) replace an
    O(n³) factorisation; the steps agree with the LU's to rounding (rtol 1e-13).

    Systems below ``min_size`` (:data:`MIN_KRYLOV`) are always factorised. ``n_lu`` and
    ``n_krylov`` count the steps taken each way, ``krylov_iterations`` the GMRES
    iterations in all (failed cycles included)."""

    #: (iteration, relative preconditioned residual): a cycle still above it there stops
    #: (measured: 3e-7 where the cycle converges in 7-8 iterations, 8e-5 where it stalls)
    probe = (4, 1e-5)

    def __init__(self, rtol: float = 1e-13, inner: int = 12, min_size: int | None = None):
        self.rtol, self.inner = rtol, inner
        self.min_size = MIN_KRYLOV if min_size is None else min_size
        self.lu = None
        self.n_lu = self.n_krylov = self.krylov_iterations = 0

    def _precondition(self, v):
        return _lu_solve(self.lu, v)

    def __call__(self, J: np.ndarray, b: np.ndarray) -> np.ndarray:
        b = np.asarray(b, dtype=float)
        if self.lu is not None and self.inner > 0 and b.size >= self.min_size:
            x, ok = self._gmres(J, b)
            if ok:
                self.n_krylov += 1
                return x
        self.lu = _lu(J)
        self.n_lu += 1
        return self._precondition(b)

    def _gmres(self, J, b) -> tuple:
        """One preconditioned GMRES cycle from x = M⁻¹ b: (x, converged)."""
        from scipy.sparse.linalg import LinearOperator, gmres

        n = b.size
        M = LinearOperator((n, n), matvec=self._precondition, dtype=float)
        count = [0]

        def cb(r):
            count[0] += 1
            if count[0] == self.probe[0] and r > self.probe[1]:
                raise _SlowKrylov                # contracting too slowly: factorise instead

        try:
            x, _ = gmres(J, b, x0=self._precondition(b), M=M, rtol=self.rtol, atol=0.0,
                         restart=self.inner, maxiter=1, callback=cb, callback_type="pr_norm")
        except _SlowKrylov:
            x = None
        self.krylov_iterations += count[0]
        # the step counts by its true residual (GMRES stops its cycle on the preconditioned
        # one's estimate, and its info then compares the true one with rtol itself)
        ok = x is not None and np.linalg.norm(J @ x - b) <= 100 * self.rtol * np.linalg.norm(b)
        return x, ok


def interface_newton(I, z0: np.ndarray, tol: float, max_iter: int,
                     stall_window: int = STALL_WINDOW) -> NewtonResult:
    """Semismooth Newton on the interface equations of ``I`` from ``z0``.

    Parameters
    ----------
    I : Interface
        The interface problem (law, ε and loads).
    z0 : ndarray
        The start, in the layout of the interface unknowns.
    tol : float
        Convergence when the scaled residual :meth:`Interface.norm` is below it and the branch
        partition (:meth:`Interface.state`) repeats.
    max_iter : int
        The budget of Newton steps.
    stall_window : int
        Stop (not converged) when the merit has not halved in this many steps.

    Returns
    -------
    NewtonResult
        Of :func:`shellfriction.solvers.newton.newton` (backtracking on the scaled residual,
        the steps of :class:`KrylovSteps`, ``n_factorisations`` its LUs and ``timings`` its
        GMRES steps and iterations); never raises on non-convergence.
    """
    def residual(z, jacobian=True):
        if jacobian:                          # once per Newton step
            progress.step("Newton step")
        return I.residual(z, jacobian)

    steps = KrylovSteps()
    nr = newton(residual, z0, tol=tol, max_iter=max_iter, norm=I.norm, line_search=True,
                state=I.state, stall_window=stall_window, tiny_steps=TINY_STEPS,
                linear_solver=steps)
    nr.n_factorisations = steps.n_lu
    nr.timings.update(krylov_steps=steps.n_krylov, krylov_iterations=steps.krylov_iterations)
    return nr
