"""The exact second-order-cone QP of Model A on the contact face: the problem, its result and
its KKT conditions (the registry of backends and :func:`~.solve.solve_cone` are in :mod:`.solve`).

Problem (:class:`ConeProblem`): with P (n x n) dense symmetric positive definite, q (n,), C (m x n)
of full row rank and cones of dimensions ``dims`` (each 1, 2 or 3; sum = m; cone j owns rows
``offsets[j] : offsets[j] + dims[j]`` of C)

    min  1/2 w^T P w - q^T w   subject to   z_j = C_j w in SOC(d_j)   for every cone j,

SOC(d) = {z : z_0 >= ||(z_1, .., z_{d-1})||}, SOC(1) = {z >= 0}. In Model A, w are the face
unknowns after static condensation, z_j = (-2 nu_F u3, R (u1, u2)) is Hypothesis 1 at contact node
j (R the Cholesky factor of the surface metric a_ab; in 2D z_j = (-2 nu_F u3, phi u2)).

KKT conditions (the multipliers lam live in the dual cone, which is the same SOC):

    P w - q - C^T lam = 0,   z = C w in K,   lam in K,   z_j^T lam_j = 0 for every j.

Every backend returns a :class:`BackendOutput`; :func:`~.solve.solve_cone` recomputes these
residuals itself (:func:`cone_kkt`) and reads the per-cone state from z (:func:`cone_states`),
so every backend is judged the same way.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from ...errors import ParameterError
from . import soc

#: default acceptance threshold of every scaled KKT residual (status "converged")
KKT_TOL = 1e-8
#: default relative tolerance of the state read from z (see :func:`cone_states`)
STATE_TOL = 1e-8
BONDED, LIMITING, APEX = 0, 1, 2
STATE_NAMES = ("bonded", "limiting", "apex")


# =============================================================================== the problem
@dataclass
class ConeProblem:
    """min 1/2 w^T P w - q^T w  s.t.  C_j w in SOC(dims[j]) (see the module docstring).

    P : (n, n) dense SPD array (units: force per displacement); q : (n,) (force);
    C : (m, n) dense array or scipy.sparse matrix of full row rank (dimensionless or a metric
    factor); dims : (N,) ints in {1, 2, 3} with sum m. Inputs are checked (shape, finiteness,
    symmetry of P to 1e-10 relative); a violation raises :class:`ParameterError`.

    overwrite_P : bool (default False). The problem owns P: the "ssn" backend's dual operator
    may then factorise it in place (or a reordered copy of it, releasing P), which saves one
    n x n array. ``P`` then becomes a :class:`~.dual.PackedSPD`: ``P @ w`` and ``np.asarray(P)``
    still give P's products and P itself (the factorisation keeps P's strict lower triangle
    and its diagonal).
    """

    P: np.ndarray
    q: np.ndarray
    C: object
    dims: np.ndarray
    overwrite_P: bool = False

    def __post_init__(self):
        P = self.P.toarray() if sp.issparse(self.P) else np.asarray(self.P, dtype=float)
        if P.ndim != 2 or P.shape[0] != P.shape[1] or P.shape[0] == 0:
            raise ParameterError("P", f"array of shape {P.shape}", "a square (n, n) matrix, n >= 1")
        n = P.shape[0]
        q = np.asarray(self.q, dtype=float)
        if q.shape != (n,):
            raise ParameterError("q", f"array of shape {q.shape}", f"shape ({n},) to match P")
        dims = np.asarray(self.dims)
        if dims.size == 0:
            dims = dims.astype(np.int64).reshape(0)
        if dims.ndim != 1 or not np.issubdtype(dims.dtype, np.integer) \
                or not np.isin(dims, (1, 2, 3)).all():
            raise ParameterError("dims", _short(self.dims), "a 1-D sequence of integers in {1, 2, 3}")
        m = int(dims.sum())
        C = sp.csr_matrix(self.C, dtype=float) if sp.issparse(self.C) \
            else np.asarray(self.C, dtype=float)
        if C.ndim != 2 or C.shape != (m, n):
            raise ParameterError("C", f"matrix of shape {C.shape}",
                                 f"shape ({m}, {n}) = (sum(dims), n)")
        if m > n:
            raise ParameterError("C", f"matrix of shape {C.shape}",
                                 "full row rank, hence at most n rows")
        _check_finite("P", P)
        _check_finite("q", q)
        _check_finite("C", C.data if sp.issparse(C) else C)
        asym = _max_asymmetry(P)
        pmax = float(np.abs(P).max())
        if asym > 1e-10 * pmax:
            raise ParameterError("P", f"matrix with max|P - P^T| = {asym:.3g}",
                                 f"symmetric to 1e-10 relative (max|P| = {pmax:.3g})")
        if not (np.diag(P) > 0).all():
            raise ParameterError("P", "matrix with a diagonal entry <= 0", "positive definite")
        self.P, self.q, self.C, self.dims = P, q, C, dims.astype(np.int64)
        self.index = soc.ConeIndex(self.dims)

    @property
    def n(self) -> int:
        return self.P.shape[0]

    @property
    def m(self) -> int:
        return self.index.m

    @property
    def n_cones(self) -> int:
        return self.index.n_cones

    @property
    def c_max(self) -> float:
        """max |C_ij| (1 if C is zero), the unit of C in the residual scales."""
        a = self.C.data if sp.issparse(self.C) else self.C
        c = float(np.abs(a).max()) if a.size else 0.0
        return c if c > 0 else 1.0


def _short(x) -> str:
    s = repr(x)
    return s if len(s) <= 60 else s[:57] + "..."


def _check_finite(name, a):
    a = np.asarray(a)
    bad = ~np.isfinite(a)
    if bad.any():
        where = np.unravel_index(int(np.flatnonzero(bad.ravel())[0]), a.shape)
        raise ParameterError(name, f"array with {int(bad.sum())} non-finite entries (first at "
                             f"{tuple(int(i) for i in where)}: {a[where]!r})", "finite real numbers")


def _max_asymmetry(P, block: int = 1024) -> float:
    """max |P - P^T| in row blocks (no n x n temporary)."""
    out = 0.0
    for i in range(0, P.shape[0], block):
        out = max(out, float(np.abs(P[i:i + block] - P[:, i:i + block].T).max()))
    return out


# =============================================================================== the result
@dataclass
class ConeResult:
    """Outcome of :func:`~.solve.solve_cone`.

    w (n,) the minimiser; z = C w (m,); lam (m,) the multipliers (P w - q - C^T lam = 0, lam in
    K); state (N,) int8 per cone: 0 bonded (z strictly inside), 1 limiting equilibrium (z on the
    boundary, not at the apex; for d = 1: z = 0), 2 apex (z = 0); kkt: the scaled residuals of
    :func:`cone_kkt`; iterations; history: one dict per iteration with at least "residual" and
    the counts "bonded", "limiting", "apex" (None where a backend cannot tell); backend: the
    registry name used; method: what ran (e.g. "ssn", "ssn->ipm->ssn"); timings (s); status
    "converged" or "failed"; w_free: the unconstrained minimiser P^{-1} q (None if not computed).
    """

    w: np.ndarray
    z: np.ndarray
    lam: np.ndarray
    state: np.ndarray
    kkt: dict
    iterations: int
    history: list = field(default_factory=list)
    backend: str = ""
    method: str = ""
    timings: dict = field(default_factory=dict)
    status: str = "converged"
    w_free: np.ndarray | None = None
    state_tol: float = STATE_TOL
    dims: np.ndarray | None = None

    def counts(self) -> dict:
        """Number of cones per state: {"bonded": ., "limiting": ., "apex": .}."""
        return {name: int((self.state == k).sum()) for k, name in enumerate(STATE_NAMES)}

    def of(self, x: np.ndarray, j: int) -> np.ndarray:
        """The rows of cone j of a stacked (m,) vector (``res.of(res.lam, j)``)."""
        o = int(np.sum(self.dims[:j]))
        return x[o:o + int(self.dims[j])]

    def __repr__(self) -> str:
        c = self.counts()
        return (f"ConeResult(status={self.status!r}, backend={self.backend!r}, "
                f"method={self.method!r}, iterations={self.iterations}, states={c}, "
                f"kkt_max={max(self.kkt.values()) if self.kkt else float('nan'):.2e})")


@dataclass
class BackendOutput:
    """What a backend returns to :func:`~.solve.solve_cone`: w (n,), lam (m,), iterations, history
    (one dict per iteration with "residual" and the counts "bonded", "limiting", "apex", None
    where the backend cannot tell), method, timings, and optionally w_free = P^{-1} q (used in
    the residual scales; solve_cone computes everything else from w and lam itself)."""

    w: np.ndarray
    lam: np.ndarray
    iterations: int
    history: list = field(default_factory=list)
    method: str = ""
    timings: dict = field(default_factory=dict)
    w_free: np.ndarray | None = None


# ============================================================================ KKT and states
def cone_dot(index, x, y) -> np.ndarray:
    """x_j^T y_j per cone."""
    if index.n_cones == 0:
        return np.zeros(0)
    return np.add.reduceat(x * y, index.offsets)


def scales(problem: ConeProblem, w, lam, w_free=None):
    """(u_scale, f_scale): u_scale = max(||w||_inf, ||w_free||_inf) (displacement), f_scale =
    max(||q||_inf, ||C^T lam||_inf, ||P w||_inf) (force), each floored at 1e-300."""
    u = float(np.abs(w).max()) if w.size else 0.0
    if w_free is not None:
        u = max(u, float(np.abs(w_free).max()))
    Ctl = problem.C.T @ lam
    Pw = problem.P @ w
    f = max(float(np.abs(problem.q).max()), float(np.abs(Ctl).max(initial=0.0)),
            float(np.abs(Pw).max()))
    return max(u, 1e-300), max(f, 1e-300), Ctl, Pw


def natural_residual(index, z, lam, tau) -> np.ndarray:
    """z - Pi_K(z - tau lam) per row: zero exactly at a KKT pair (z, lam); unlike z^T lam it
    bounds the distance to the solution linearly (an angle error theta between boundary z and
    lam costs only theta^2 in z^T lam)."""
    out = np.zeros(index.m)
    for d, (cones, rows) in index.groups.items():
        out[rows] = z[rows] - soc.project(z[rows] - tau * lam[rows])[0]
    return out


def cone_kkt(problem: ConeProblem, w, lam, w_free=None) -> dict:
    """Scaled KKT residuals of (w, lam), dimensionless and invariant under P, q -> s P, s q (with
    lam -> s lam) and C -> c C (with lam -> lam / c). With c = max|C_ij|, U = u_scale and
    F = f_scale of :func:`scales`:

    primal = max_j viol(z_j) / (c U),  viol(x) = max(||x_bar|| - x_0, 0), z = C w;
    dual = max_j viol(lam_j) c / F;
    complementarity = max_j |z_j^T lam_j| / (U F);
    stationarity = ||P w - q - C^T lam||_inf / F;
    natural = ||z - Pi_K(z - tau lam)||_inf / (c U), tau = c^2 U / F (the natural residual,
    zero iff the other four are; a linear error bound where complementarity is quadratic).
    """
    idx = problem.index
    w = np.asarray(w, float)
    lam = np.asarray(lam, float)
    U, F, Ctl, Pw = scales(problem, w, lam, w_free)
    c = problem.c_max
    z = problem.C @ w
    vz = idx.per_cone(z, soc.violation)
    vl = idx.per_cone(lam, soc.violation)
    comp = np.abs(cone_dot(idx, z, lam))
    stat = Pw - problem.q - Ctl
    nat = natural_residual(idx, z, lam, c * c * U / F)
    return dict(primal=float(vz.max(initial=0.0) / c / U),
                dual=float(vl.max(initial=0.0) * c / F),
                complementarity=float(comp.max(initial=0.0) / U / F),
                stationarity=float(np.abs(stat).max() / F),
                natural=float(np.abs(nat).max(initial=0.0) / c / U))


def cone_states(index, z, z_scale: float, state_tol: float = STATE_TOL) -> np.ndarray:
    """State per cone from z: 2 (apex) if ||z_j|| <= tol, else 1 (limiting) if
    z_j0 - ||z_j_bar|| <= tol, else 0 (bonded), with tol = state_tol * z_scale (z_scale =
    c_max * u_scale, the scale of z used by :func:`cone_kkt`). For d = 1 the apex is the
    boundary: state 1 there."""
    tol = state_tol * z_scale
    nz = index.per_cone(z, lambda X: np.sqrt(np.sum(X * X, axis=1)))
    mg = index.per_cone(z, soc.margin)
    st = np.zeros(index.n_cones, np.int8)
    st[mg <= tol] = LIMITING
    st[(nz <= tol) & (index.dims > 1)] = APEX
    return st


def state_counts(st) -> dict:
    """Number of cones per state of a state array: {"bonded": ., "limiting": ., "apex": .}."""
    return {name: int((st == k).sum()) for k, name in enumerate(STATE_NAMES)}
