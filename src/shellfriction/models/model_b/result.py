"""Model B's :class:`~shellfriction.results.result.Result` from a solution of the condensed
interface equations: both bodies' fields recovered from their factorisations, the interface's
normal force, pressure, slip, friction force and traction per face node, the interface loads,
and the solver record.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from ...contact.loads import face_arrays, two_body_loads
from ...fem.elasticity import ElasticBody
from ...results.result import Result, SolverInfo
from .interface import Glued, Interface
from .newton_path import InterfaceSolution


@dataclass
class CondensedSystem:
    """Model B assembled and condensed onto the interface: the foundation ``fnd`` and the body
    ``bdy``, their free DOFs, the body's load vector ``fB`` (full length), the interface problem
    ``I``, the factorisation ``G`` of the glued system ``glued`` of both bodies
    (:func:`~shellfriction.models.model_b.interface.glue`, for the recovery of the fields), the
    face index data ``face`` (of :func:`~shellfriction.models.model_b.interface.build`) and the
    assembly's seconds."""

    fnd: ElasticBody
    bdy: ElasticBody
    free_F: np.ndarray
    free_B: np.ndarray
    fB: np.ndarray
    I: Interface
    G: object
    glued: Glued
    face: dict
    t_assembly: float


def solver_info(system: CondensedSystem, sol: InterfaceSolution, law: str, t0: float,
                status: str = "converged") -> SolverInfo:
    """The solver record of a (partial) solution.

    Parameters
    ----------
    system : CondensedSystem
    sol : InterfaceSolution
        The converged solution, or a partial one (its ``message`` the failure's).
    law : str
        The friction law.
    t0 : float
        ``time.perf_counter()`` at the start of the solve.
    status : str
        "converged" or "failed".

    Returns
    -------
    SolverInfo
    """
    I = system.I
    msg = (f"converged: {sol.iterations} condensed Newton steps ({sol.method}, {law}), scaled "
           f"residual {sol.history[-1]:.2e}") if status == "converged" else sol.message
    return SolverInfo(status=status, message=msg, iterations=sol.iterations,
                      seconds=time.perf_counter() - t0,
                      residual_history=[float(r) for r in sol.history],
                      timings=dict(assembly=system.t_assembly, **I.timings, newton=sol.seconds),
                      method=("newton+condensed" if sol.method == "newton+tied"
                              else f"{sol.method}+condensed"),
                      n_factorisations=1, n_solves=int(system.G.n_solves),
                      linear_solver=system.G.backend)


def build_result(case: "Case", system: CondensedSystem, sol: InterfaceSolution,
                 info: SolverInfo, law: str, tol: float, bounds: dict) -> Result:
    """The Result (model "two-body") of an interface solution.

    Parameters
    ----------
    case : Case
        The case solved (its parameters are recorded).
    system : CondensedSystem
    sol : InterfaceSolution
        The interface unknowns z and the path taken.
    info : SolverInfo
        Of :func:`solver_info`.
    law : str
        The friction law.
    tol : float
        Newton's tolerance used (recorded in ``extra["tol"]``).
    bounds : dict
        The case's capstan bound (:func:`~shellfriction.contact.capstan.capstan`, recorded in
        ``extra["capstan"]``).

    Returns
    -------
    Result
        Foundation fields ``u`` (curvilinear components, grid axes last), the body's in
        ``body``, the face arrays in ``contact`` (per face node, C order over the face grid).
    """
    fnd, bdy, I = system.fnd, system.bdy, system.I
    d = fnd.dim
    U, V = _recovered(system, sol.z)
    uF, vB = fnd.fields(U), bdy.fields(V)
    contact = _contact(system, sol.z, law, uF, vB)
    e0 = case.hoop_eigenstrain if case.prestretched else None
    contact.update(face_arrays(two_body_loads(fnd, bdy, U, V, e0), _face_shape(fnd)))
    body = dict(x3=bdy.grid.x3.copy(), v=vB.copy(), X=bdy.positions(), U_cart=bdy.cartesian(V),
                slip=contact["gap"].copy())
    state, lam_n = contact["state"], contact["multiplier"]
    extra = dict(start="tied" if sol.method in ("newton+tied", "zero load") else sol.method,
                 condensed=True, friction_law=law, stages=sol.stages,
                 n_interface=int(I.n), n_sliding=int(np.sum(state)),
                 n_tension=int(np.sum(lam_n < 0)), tol=float(tol),
                 eps_stages=[float(case.epsilon)], stage_iterations=[int(sol.iterations)],
                 capstan=bounds)
    return Result(model="two-body", parameters=case.to_dict(), x2=fnd.grid.x2.copy(),
                  x3=fnd.grid.x3.copy(), u=uF.copy(), X=fnd.positions(), U_cart=fnd.cartesian(U),
                  contact=contact, solver=info, body=body, extra=extra,
                  x1=fnd.grid.x1.copy() if d == 3 else None)


def _face_shape(fnd: ElasticBody) -> tuple:
    return fnd.grid.face("top").grid.shape


def _recovered(system: CondensedSystem, z) -> tuple:
    """The full displacement vectors (U, V) of both bodies from the interface unknowns: the
    glued system's solution for the jump δ = (w, 0)."""
    S = system
    w, _ = S.I.split(z)
    x = S.G.recover(S.glued.f, S.I.jump(w))
    uf, vf = S.glued.fields(x)
    U = np.zeros(S.fnd.n_dofs)
    U[S.free_F] = uf
    V = np.zeros(S.bdy.n_dofs)
    V[S.free_B] = vf
    return U, V


def _friction(I: Interface, z, law: str) -> tuple:
    """(λ on the normal DOFs, the slips s = R w, the friction forces t in the R-frame, q = Rᵀ t
    on the tangential DOFs, the sliding mask of the w entries)."""
    w, t = I.split(z)
    lam = I.normal_force(w)
    lamT = I.lam_T(lam)
    s = I.R @ w
    if law == "coulomb":
        tq = t
        slide = I.node_norm(t - I.rho * s) > I.nu_F * np.maximum(lamT, 0.0)
    else:
        tq, _, _, slide = I.ko(s, lamT, jacobian=False)
    return lam, s, tq, I.R.T @ tq, slide


def _contact(system: CondensedSystem, z, law: str, uF, vB) -> dict:
    """The contact dict: the face displacements of both bodies, the normal force, pressure,
    state, slip and friction per face node."""
    fnd, I, face = system.fnd, system.I, system.face
    d = fnd.dim
    m = d - 1
    nf = face["nf"]
    fshape = _face_shape(fnd)
    lam, s, tq, q, slide = _friction(I, z, law)
    w, _ = I.split(z)

    def on_face(vals, nodes):
        out = np.zeros(nf)
        out[nodes] = vals
        return out.reshape(fshape)

    def comp_T(vals, c):
        sel = face["comp"][I.iT] == c
        return on_face(vals[sel], I.node_T[sel])

    top, bot = (Ellipsis, -1), (Ellipsis, 0)
    lam_n = on_face(lam, I.node_N)
    area = I.area.reshape(fshape)
    contact = dict(x2=fnd.grid.x2.copy(),
                   u2=uF[m - 1][top].copy(), u3=uF[m][top].copy(),
                   v2=vB[m - 1][bot].copy(), v3=vB[m][bot].copy(),
                   state=on_face(slide.astype(float), I.node_T).astype(np.int8),
                   pressure=lam_n / area, multiplier=lam_n, in_tension=lam_n < 0, area=area)
    wv = np.array([comp_T(w, c).ravel() for c in range(m)])
    contact.update(_tangential(system, wv, tq, fshape))
    if m == 2:
        contact["gap"] = on_face(I.node_norm(s), I.node_T)
    contact["friction_force"] = comp_T(q, m - 1)
    if d == 3:
        contact["x1"] = fnd.grid.x1.copy()
        contact["u1"] = uF[0][top].copy()
        contact["v1"] = vB[0][bot].copy()
    return contact


def _tangential(system: CondensedSystem, wv, tq, fshape) -> dict:
    """The physical slip and friction traction along the unit tangents e_α = ∂_ασ/|∂_ασ|:
    ``traction`` (along x²), in 3D ``traction_T1`` and ``slip_T1`` (along x¹), and in 2D the
    signed slip ``gap`` along x². ``wv`` (m × nf): the slips w per tangential component;
    ``tq``: the friction forces in the R-frame (s = R w)."""
    fnd, I, face = system.fnd, system.I, system.face
    m = fnd.dim - 1
    nf = face["nf"]
    S = fnd.chart.surface_chart.at(fnd.grid.face("top").grid.points() if m == 2
                                   else fnd.grid.x2[None])
    # t is given in the R-frame: with the orthonormal frame vectors E = ∂σ R⁻¹ per node, the
    # Cartesian t_vec = E t = ∂σ (R⁻¹ t): one triangular solve with the block-diagonal R
    y = np.zeros((m, nf))
    y[face["comp"][I.iT], I.node_T] = sla.solve_triangular(I.R, tq, check_finite=False)
    slip_cart = np.einsum("iAn,An->in", S.dsig, wv)
    t_cart = np.einsum("iAn,An->in", S.dsig, y)
    out = {}
    for c, name in ((m - 1, "traction"), (0, "traction_T1"))[:m]:
        e = S.dsig[:, c] / np.sqrt(S.a[c, c])
        out[name] = (np.sum(t_cart * e, axis=0) / I.area).reshape(fshape)
        if name == "traction_T1":
            out["slip_T1"] = np.sum(slip_cart * e, axis=0).reshape(fshape)
    if m == 1:
        e2 = S.dsig[:, 0] / np.sqrt(S.a[0, 0])
        out["gap"] = np.sum(slip_cart * e2, axis=0).reshape(fshape)
    return out
