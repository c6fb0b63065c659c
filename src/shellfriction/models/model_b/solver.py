"""Model B: the two-body Coulomb law of static friction (paper, section 3, "The Two-Body Coulomb's
Law of Static Friction"), in the plane (the paper's example) and in 3D (its general statement),
by one code path.

Bodies (both :class:`~shellfriction.fem.elasticity.ElasticBody`, Q1 in the curvilinear components on
the same chart X̄ = σ + x³N):

* the foundation, x³ ∈ (-L, 0), Lamé (λ̄, μ̄) of (Ē, ν̄), bottom clamped;
* the overlying body, x³ ∈ (0, h), Lamé (λ, μ) of (E, ν); its end faces x² = ±π/2 carry the
  tractions τ_max and τ₀ along their outward normals (both ends pulled in tension, ERRATA); in 3D
  its end faces x¹ = ±ℓ/2 carry τ_axial when free. It carries Model A's normal body force f₀³
  (N/m³, ≤ 0) as the density f₀³ (√a/√g) N (resultant h f₀³ per unit area of ω, as the shell
  load of Model A). Its top x³ = h is traction-free; it is held only through the interface.
* 3D end faces x¹ = ±ℓ/2 (``ends``): free, clamped or symmetric (u¹ = 0), for both bodies.

The interface (shared nodes) carries normal continuity v³ = u³ with the computed normal force
and the friction law — the paper's regularised Kikuchi–Oden law (``friction_law =
"kikuchi-oden"``, ε = ``epsilon``) or the exact Coulomb law (``"coulomb"``, Alart–Curnier) —
condensed exactly onto the interface unknowns (:mod:`shellfriction.models.model_b.interface`)
and solved by semismooth Newton from the starts of
:func:`shellfriction.models.model_b.newton_path.solve_interface`. (The plane sparse formulation
of :mod:`shellfriction.verification.model_b_full` is the tests' independent oracle.)

Failures (ConvergenceError, one line, with a partial result; :func:`failure_message`):

* the load ratio exceeds the capstan bound e^{ν_F θ} of the profile's turning angle θ
  (Euler–Eytelwein, the limit for a thin body, :mod:`shellfriction.contact.capstan`): "no static
  equilibrium exists", with the ratio, the bound, ν_F and θ. A *converged* solution there whose
  whole interface slides one way is refused the same way (:func:`held_by_elasticity`): on a
  non-circular profile the linear model holds such a body only by the elastic resistance to
  sliding along the profile;
* below the bound, the fixed point on the friction bounds diagnosed rigid sliding (no stick
  node, the regularising spring holding the body): no static equilibrium exists either, with
  the thick-body estimate e^{ν_F θ/(1 + hκ̄/2)} of :func:`~shellfriction.contact.capstan.capstan`
  (a body whose end tractions act h/2 above the contact surface holds less than a thin one);
* otherwise: the solver failed although an equilibrium may exist, with the last diagnosis.
"""

from __future__ import annotations

import time

import numpy as np

from ...contact.capstan import (bound_text, capstan, displacement_scale, exceeds_bound,
                                ratio_text)
from ...contact.loads import load_summary
from ...errors import ConvergenceError, ParameterError
from ...fem.eigenstrain import hoop_eigenstrain_load
from ...fem.elasticity import ElasticBody, lame
from ...fem.grid import StructuredGrid
from ...infra import progress
from ...results.result import Result
from ...solvers.threads import blas_limit
from ..runtime import dense_size
from ..model_a import fixed_dofs, foundation_body, foundation_grid, foundation_grid_uniform
from ..scaling import normalised, rescale
from ..validity import check_result
from .interface import LAWS, build
from .newton_path import InterfaceSolution, solve_interface
from .result import CondensedSystem, build_result, solver_info

#: Newton's tolerance on the scaled interface residual
TOL = 1e-10


# ============================================================================== the bodies
def body_grid(case: "Case") -> StructuredGrid:
    """The overlying body's grid.

    Parameters
    ----------
    case : Case

    Returns
    -------
    StructuredGrid
        Over x³ ∈ [0, h] with N3_body nodes, on the foundation's face nodes (the interface's
        nodes are shared).
    """
    return foundation_grid_uniform(case).with_last_axis(case.N3_body, 0.0, float(case.h))


def _face_normal(chart, axis: int, sign: float, scale: float):
    """Cartesian traction ``scale`` · n on the end face x^axis = const, n = sign g^axis/|g^axis|
    (the outward unit normal of that face)."""
    def trac(*coords):
        G = chart.at(np.array(np.broadcast_arrays(*coords), float))
        contra = np.einsum("kl...,cl...->ck...", G.ginv, G.base)[:, axis]
        return sign * scale * contra / np.sqrt(np.sum(contra * contra, axis=0))
    return trac


def _normal_force(chart, f0_3: float):
    """f₀³ (√a/√g) N: Model A's shell load per unit volume of the lower-surface measure."""
    m = chart.m

    def force(*coords):
        Y = np.array(np.broadcast_arrays(*coords), float)
        G = chart.at(Y)
        Y0 = Y.copy()
        Y0[m] = 0.0
        sqrt_a = chart.at(Y0).sqrt_g
        return f0_3 * (sqrt_a / G.sqrt_g) * G.base[:, m]
    return force


def body_loads(case: "Case", body: ElasticBody) -> np.ndarray:
    """The overlying body's load vector.

    Parameters
    ----------
    case : Case
        Reads ``tau_0``, ``tau_max``, ``tau_axial``, ``ends`` and ``f0_3``.
    body : ElasticBody
        The overlying body (:func:`body_grid`).

    Returns
    -------
    ndarray
        The generalised loads (all DOFs) of the end tractions τ₀ (x² = -π/2) and τ_max
        (x² = +π/2) along the faces' outward normals (none on a closed profile), in 3D of
        τ_axial on free ends x¹ = ±ℓ/2, of the normal body force f₀³, and of a prestretch: the
        hoop eigenstrain e⁰ of :meth:`Case.hoop_eigenstrain` through the body
        (:func:`~shellfriction.fem.eigenstrain.hoop_eigenstrain_load`).
    """
    chart, d = body.chart, body.dim
    a2 = d - 2                                      # the x² axis
    if case.wrap == "closed":                       # a closed turn has no ends
        f = np.zeros(body.n_dofs)
    else:
        f = (body.face_load("x2+", _face_normal(chart, a2, 1.0, float(case.tau_max)))
             + body.face_load("x2-", _face_normal(chart, a2, -1.0, float(case.tau_0))))
    ta = float(case.tau_axial)
    if d == 3 and ta != 0.0 and case.ends == "free":
        f += body.face_load("x1+", _face_normal(chart, 0, 1.0, ta))
        f += body.face_load("x1-", _face_normal(chart, 0, -1.0, ta))
    f0_3 = float(case.f0_3)
    if f0_3 != 0.0:
        f += body.body_load(_normal_force(chart, f0_3))
    if case.prestretched:
        f += hoop_eigenstrain_load(body, case.hoop_eigenstrain)
    return f


def body_fixed_dofs(grid: StructuredGrid, ends: str) -> np.ndarray:
    """The overlying body's Dirichlet DOFs.

    Parameters
    ----------
    grid : StructuredGrid
        The body's grid.
    ends : str
        The 3D end faces x¹ = ±ℓ/2: "free", "clamped" or "symmetric".

    Returns
    -------
    ndarray of int
        Only on the 3D end faces (clamped: all components, symmetric: u¹); in the plane, and
        for free ends, none (the body is held through the interface).
    """
    d, nn = grid.dim, grid.n_nodes
    if d == 2 or ends == "free":
        return np.zeros(0, int)
    end = np.concatenate([grid.face("x1-").nodes, grid.face("x1+").nodes])
    comps = range(d) if ends == "clamped" else (0,)
    return np.unique(np.concatenate([end + k * nn for k in comps]))


def assemble(case: "Case", law: str, linear_solver: str | None = None) -> CondensedSystem:
    """Both bodies assembled and condensed onto the interface.

    Parameters
    ----------
    case : Case
        The case (in the units it is solved in).
    law : str
        The friction law, one of :data:`~shellfriction.models.model_b.interface.LAWS`.
    linear_solver : str, optional
        A backend of :func:`~shellfriction.solvers.linear.factorize` (default: the case's).

    Returns
    -------
    CondensedSystem
    """
    t0 = time.perf_counter()
    progress.phase("assembly")
    chart = case.chart()
    gF, gB = foundation_grid(case), body_grid(case)
    fnd = foundation_body(case, chart, gF)
    bdy = ElasticBody(chart, gB, *lame(case.E, case.nu), element=case.element_of("body"))
    free_F = np.setdiff1d(np.arange(fnd.n_dofs), fixed_dofs(gF, case.ends))
    free_B = np.setdiff1d(np.arange(bdy.n_dofs), body_fixed_dofs(gB, case.ends))
    fB = body_loads(case, bdy)
    fnd.K, bdy.K                                   # the stiffness matrices, assembled here
    t_asm = time.perf_counter() - t0
    I, G, glued, face = build(fnd, free_F, bdy, free_B, fB, nu_F=case.nu_F, eps=case.epsilon,
                              law=law, backend=linear_solver or case.linear_solver)
    return CondensedSystem(fnd=fnd, bdy=bdy, free_F=free_F, free_B=free_B, fB=fB, I=I, G=G,
                           glued=glued, face=face, t_assembly=t_asm)


# ============================================================================== the solve
def solve(case: "Case", *, friction_law: str | None = None, linear_solver: str | None = None,
          tol: float = TOL) -> Result:
    """Solve Model B (see the module docstring) in normalised units.

    Parameters
    ----------
    case : Case
    friction_law : str, optional
        "kikuchi-oden" (the paper's) or "coulomb"; default: the case's ``friction_law``.
    linear_solver : str, optional
        A backend of :func:`~shellfriction.solvers.linear.factorize`; default: the case's.
    tol : float
        Newton's tolerance on the scaled interface residual.

    Returns
    -------
    Result
        Model "two-body", in the case's units, with the warnings of
        :func:`~shellfriction.models.validity.check_result`.

    Raises
    ------
    ConvergenceError
        One line (see the module docstring), with the partial result.
    """
    law = friction_law or case.friction_law
    if law not in LAWS:
        raise ParameterError("friction_law", law, "one of: " + ", ".join(LAWS))
    case.check_body_element()
    original = case
    case, scales = normalised(case)
    try:
        with blas_limit(dense_size(case)) as threads:
            res = _solve(case, law, linear_solver, tol)
    except ConvergenceError as exc:
        if exc.result is not None:
            rescale(exc.result, original, scales)
        raise
    res = rescale(res, original, scales)
    res.extra["loads"] = load_summary(res.contact, closed=original.wrap == "closed")
    res.extra["blas_threads"] = threads
    check_result(original, res, foundation_grid(original))
    return res


def _solve(case, law, linear_solver, tol) -> Result:
    """:func:`solve_condensed` with the failures worded (module docstring)."""
    try:
        res = solve_condensed(case, law=law, linear_solver=linear_solver, tol=tol)
    except ConvergenceError as exc:
        msg = failure_message(case, exc)
        if exc.result is not None:
            exc.result.solver.message = msg
        raise ConvergenceError(msg, exc.result) from None
    held = held_by_elasticity(case, res)
    if held is not None:
        res.solver.status = "failed"
        res.solver.message = held
        raise ConvergenceError(held, res) from None
    return res


def solve_condensed(case: "Case", *, law: str = "kikuchi-oden",
                    linear_solver: str | None = None, tol: float = TOL) -> Result:
    """Model B by semismooth Newton on the interface unknowns (static condensation of both
    bodies), any dimension, either law, in the case's own units.

    Parameters
    ----------
    case : Case
        The case (or its normalised view, :func:`~shellfriction.models.scaling.normalised`).
    law : str
        The friction law.
    linear_solver : str, optional
        A backend of :func:`~shellfriction.solvers.linear.factorize`; default: the case's.
    tol : float
        Newton's tolerance on the scaled interface residual (recorded in ``extra["tol"]``).

    Returns
    -------
    Result

    Raises
    ------
    ConvergenceError
        Where no start of :func:`~shellfriction.models.model_b.newton_path.solve_interface`
        converges, with the partial result of the last iterate and ``.diagnosis``. Below the
        capstan bound the ε-continuation from the displacement scale is the last start.
    """
    t0 = time.perf_counter()
    progress.start("Model B (two-body)", "x".join(map(str, foundation_grid(case).shape))
                   + f", body {case.N3_body}")
    system = assemble(case, law, linear_solver)
    I = system.I
    progress.phase("Newton", f"{I.n} interface unknowns, {law}")
    c = capstan(case)
    if I.f_scale <= 1e-300:                          # no load: the zero solution
        sol = InterfaceSolution(np.zeros(I.n), 0, [0.0], [], "zero load", 0.0)
    else:
        undefined = c["log_ratio"] is None           # an end unloaded or compressive
        eps0 = None if undefined or exceeds_bound(c) else displacement_scale(case)
        try:
            sol = solve_interface(I, tol=tol, eps0=eps0)
        except ConvergenceError as exc:
            # a partial result from the last iterate (the last Tresca step)
            part = InterfaceSolution(exc.z, exc.iterations, exc.history, exc.stages,
                                     "newton+condensed", 0.0, converged=False, message=str(exc))
            info = solver_info(system, part, law, t0, status="failed")
            exc.result = build_result(case, system, part, info, law, tol, c)
            exc.result.extra["diagnosis"] = exc.diagnosis
            raise
    progress.finish(f"converged ({sol.iterations} Newton steps)")
    return build_result(case, system, sol, solver_info(system, sol, law, t0), law, tol, c)


# ============================================================================== the failures
def held_by_elasticity(case: "Case", res: Result) -> str | None:
    """The failure message for a converged solution that friction does not hold, or None.

    Parameters
    ----------
    case : Case
    res : Result
        A converged Model B result of the case (its ``extra["capstan"]`` is read).

    Returns
    -------
    str or None
        The message where the load ratio exceeds the capstan bound and the whole interface
        slides one way (every node sliding, in the plane every slip of one sign: the body's
        rigid sliding along the profile). On a circle that mode has no elastic stiffness and no
        solution exists; on another profile the linear model holds the body only by the elastic
        resistance of both bodies to that sliding, i.e. the loads exceed what friction can hold.
    """
    c = res.extra["capstan"]
    if not exceeds_bound(c):
        return None
    ct = res.contact
    if np.any(ct["state"] == 0):
        return None
    gap = np.asarray(ct["gap"])
    if res.dim == 2 and not (np.all(gap > 0) or np.all(gap < 0)):
        return None
    slip = float(np.max(np.abs(gap)))
    d = displacement_scale(case)
    return _capstan_message(case, c) + (
        f"; the whole interface slides one way (slips up to {slip / d:.3g} times the elastic "
        "displacement scale), held only by the elastic resistance to sliding along the profile")


def _capstan_message(case, c) -> str:
    return ("two-body solve: no static equilibrium exists: the load ratio "
            f"{ratio_text(c)} exceeds the capstan bound exp(nu_F theta) = {bound_text(c)} "
            f"(nu_F = {case.nu_F:g}, turning angle theta = {c['theta']:.4g} rad of the "
            "profile): friction cannot hold the overlying body")


def failure_message(case: "Case", exc: ConvergenceError) -> str:
    """The one-line failure message of a failed condensed solve.

    Parameters
    ----------
    case : Case
    exc : ConvergenceError
        The error of :func:`solve_condensed` (its ``diagnosis``, if any, is read).

    Returns
    -------
    str
        The capstan bound where the ratio exceeds it; the rigid sliding mode where the fixed
        point on the friction bounds diagnosed it; otherwise an honest solver failure (the case
        may have an equilibrium that was not found).
    """
    c = capstan(case)
    if exceeds_bound(c):
        return _capstan_message(case, c)
    dg = getattr(exc, "diagnosis", None) or {}
    where = (f"the load ratio {ratio_text(c)} is below the thin-body capstan bound "
             f"exp(nu_F theta) = {bound_text(c)}" if c["log_ratio"] is not None else
             f"the load ratio {ratio_text(c)}, so the capstan bound exp(nu_F theta) = "
             f"{bound_text(c)} does not apply")
    if dg.get("rigid_sliding"):
        thick = "" if c["log_ratio"] is None else (
            f", a bound for a thin body only (for the thickness h = {case.h:g} m, whose end "
            f"tractions act above the contact surface, about {bound_text(c, 'bound_thick')})")
        return ("two-body solve: no static equilibrium exists: friction cannot hold the body "
                "along its rigid sliding mode (the fixed point on the friction bounds ends with "
                f"no stick node, the slip held only by the regularising spring: "
                f"{dg['spring_share']:.2g} of the friction, slips up to "
                f"{dg['max_slip'] / displacement_scale(case):.3g} times the elastic displacement "
                f"scale); {where}{thick}")
    state = ""
    if dg:
        state = (f" Last fixed-point step: {dg['stick_nodes']} stick nodes, spring share "
                 f"{dg['spring_share']:.2g}.")
    return (f"two-body solve: the solver failed although a static equilibrium may exist "
            f"({where}): {exc}.{state} Try friction_law = coulomb or a finer grid across the "
            "body (N3_body).")
