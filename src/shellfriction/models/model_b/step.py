"""The damped semismooth Newton method on Model B's condensed interface equations
(:class:`~shellfriction.models.model_b.interface.Interface`: the slips, and for Coulomb the
friction forces) that every start of :mod:`shellfriction.models.model_b.newton_path` runs
(:func:`interface_newton`); each step is one dense LU solve (:func:`dense_step`) of the
interface's size.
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


def dense_step(J: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The Newton step J⁻¹ b by LAPACK's LU, getrf/getrs (J is overwritten; a C-ordered J is
    factorised as its F-ordered transpose and solved with trans = 1, so that it is not copied).
    An ill-conditioned system (a rigid mode that the guessed stick set does not hold) is no
    error here: Newton rejects a useless step; an exactly singular one raises LinAlgError."""
    J = np.asarray(J, dtype=float)
    c_order = J.flags.c_contiguous and not J.flags.f_contiguous
    lu, piv, info = sla.lapack.dgetrf(J.T if c_order else J, overwrite_a=1)
    if info > 0:
        raise np.linalg.LinAlgError(f"singular Newton matrix (U[{info - 1}, {info - 1}] = 0)")
    x, info = sla.lapack.dgetrs(lu, piv, np.asarray(b, dtype=float), trans=1 if c_order else 0)
    return x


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
        the step of :func:`dense_step`); never raises on non-convergence.
    """
    def residual(z, jacobian=True):
        if jacobian:                          # once per Newton step
            progress.step("Newton step")
        return I.residual(z, jacobian)

    return newton(residual, z0, tol=tol, max_iter=max_iter, norm=I.norm, line_search=True,
                  state=I.state, stall_window=stall_window, tiny_steps=TINY_STEPS,
                  linear_solver=dense_step)
