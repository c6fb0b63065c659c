"""The "clarabel" backend of the cone QP: the independent interior-point library clarabel, an
optional extra used as a cross-check of the package's own backends (never chosen by "auto": an
interior-point answer is accurate to its tolerance, not exact).
"""

from __future__ import annotations

import time

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from ...errors import ParameterError
from .problem import BackendOutput, ConeProblem, cone_kkt

__all__ = ["clarabel_backend"]


def clarabel_backend(problem: ConeProblem, *, tol, max_iter, warm_start) -> BackendOutput:
    """The "clarabel" backend: the clarabel interior-point library on the normalised problem
    (cross-check; P is passed as a dense upper triangle, so the cost grows like n^3 per
    iteration). Clarabel's form
    min 1/2 x'Px + c'x, A x + s = b, s in K, with A = -C, b = 0, c = -q; its dual z is lam.
    Tolerances 1e-12 with a smaller static regularisation (1e-10) and tight iterative
    refinement; if clarabel does not report "Solved", once more with tolerances 1e-10 and its
    defaults, and the better answer (by :func:`cone_kkt`) is returned (measured: with 1e-12 and
    the defaults clarabel may stop "AlmostSolved" with w off by 1e-2). Its accuracy is that of
    an interior-point method: w to about 1e-6..1e-9 relative (measured)."""
    try:
        import clarabel
    except ImportError:                                        # pragma: no cover
        raise ParameterError("backend", "clarabel", "an installed backend",
                             "pip install clarabel") from None
    t0 = time.perf_counter()
    P = np.asarray(problem.P)                   # P itself also where it is held factorised
    sP = float(np.diag(P).max())
    sq = max(float(np.abs(problem.q).max()), 1e-300)
    Pu = sp.triu(sp.csc_matrix(P / sP)).tocsc()
    A = -sp.csc_matrix(problem.C)
    cones = []
    for d in problem.dims:                     # runs of d = 1 merge into one nonnegative cone
        if d == 1 and cones and cones[-1][0] == 1:
            cones[-1][1] += 1
        else:
            cones.append([1, 1] if d == 1 else [int(d), int(d)])
    cones = [clarabel.NonnegativeConeT(k) if kind == 1 else clarabel.SecondOrderConeT(k)
             for kind, k in cones]
    try:
        w_free = sla.cho_solve(sla.cho_factor(P), problem.q)
    except np.linalg.LinAlgError:
        raise ParameterError("P", "matrix whose Cholesky factorisation fails",
                             "symmetric positive definite") from None
    best, seconds = None, []
    attempts = (dict(tol=1e-12, static_regularization_constant=1e-10,
                     iterative_refinement_reltol=1e-16, iterative_refinement_abstol=1e-16,
                     iterative_refinement_max_iter=50),
                dict(tol=1e-10))
    for opts in attempts:                      # the second only if the first is not "Solved"
        s = clarabel.DefaultSettings()
        s.verbose = False
        s.max_iter = max_iter or 200
        s.presolve_enable = False
        s.max_threads = 1                      # like every solver here (a shared machine)
        s.direct_solve_method = "faer"          # supernodal: 4x qdldl on these dense P
        opts = dict(opts)
        s.tol_gap_abs = s.tol_gap_rel = s.tol_feas = s.tol_ktratio = opts.pop("tol")
        for k, v in opts.items():
            setattr(s, k, v)
        try:
            solver = clarabel.DefaultSolver(Pu, -problem.q / sq, A, np.zeros(problem.m), cones,
                                            s)
        except Exception:                                 # pragma: no cover - older clarabel
            s.direct_solve_method = "qdldl"
            solver = clarabel.DefaultSolver(Pu, -problem.q / sq, A, np.zeros(problem.m), cones,
                                            s)
        sol = solver.solve()
        seconds.append(float(sol.solve_time))
        w = np.asarray(sol.x, float) * (sq / sP)
        lam = np.asarray(sol.z, float) * sq
        bad = max(cone_kkt(problem, w, lam, w_free).values()) \
            if np.isfinite(w).all() and np.isfinite(lam).all() else np.inf
        if best is None or bad < best[0]:
            best = (bad, w, lam, sol)
        if str(sol.status) == "Solved":
            break
    _, w, lam, sol = best
    return BackendOutput(w=w, lam=lam, iterations=int(sol.iterations),
                         history=[dict(residual=float("nan"), status=str(sol.status),
                                       bonded=None, limiting=None, apex=None)],
                         method=f"clarabel ({sol.status}" + (f"; {len(seconds)} runs)"
                                                             if len(seconds) > 1 else ")"),
                         timings=dict(clarabel=float(sol.solve_time), attempts=len(seconds),
                                      clarabel_all=float(sum(seconds)),
                                      wall=time.perf_counter() - t0), w_free=w_free)
