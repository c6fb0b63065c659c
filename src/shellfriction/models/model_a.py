"""Model A: the Koiter shell frictionally coupled to the elastic foundation (paper, section 2,
Theorem 1 and "A Numerical Example"), in the plane (the paper's example) and in 3D (its general
statement), by one code path.

The discrete problem is Theorem 1's minimisation restricted to the grid,

    min_U  J_h(U) = ½ Uᵀ (K_F + Pᵀ K_S P) U - Uᵀ Pᵀ f_S    subject to   C P U ∈ 𝒦,

with K_F the foundation stiffness (:mod:`shellfriction.fem.elasticity`, bottom x³ = -L clamped), K_S
and f_S the Koiter shell's stiffness and loads on the top face (:class:`~shellfriction.fem.koiter.
KoiterShell`), P the trace on x³ = 0 (one displacement field: the shell moves with the
foundation's top face), and 𝒦 the friction set of Hypothesis 1 as cone data
(:class:`~shellfriction.contact.friction.DisplacementCone`): at every contact node
z = (-2ν_F u³, R u_T) ∈ SOC(d), R the Cholesky factor of the surface metric — the pair of linear
inequalities 2ν_F u³ ± φu² ≤ 0 in the plane, a second-order cone in 3D. K is SPD, so the
minimiser is unique (Theorem 1) and the KKT conditions characterise it.

Solution (exact, no regularisation): one factorisation of K through the package's linear-solver
protocol (:func:`shellfriction.solvers.linear.factorize`) carries the Schur complement S on the
contact face; the condensed cone QP min ½wᵀSw - gᵀw, Cw ∈ 𝒦 is solved exactly by a registered
cone backend (:func:`shellfriction.solvers.cone.problem.solve_cone`: the polyhedral active-set method in
the plane, semismooth Newton on the SOC in 3D), and one more solve recovers the field. The KKT
residuals are recomputed on the full problem.

The case is solved in normalised units (:mod:`shellfriction.models.scaling`: Ē = 1 and the largest
load 1) and the result scaled back, so that extreme moduli or loads cannot overflow.

The contact dict also carries the interface loads (:mod:`shellfriction.contact.loads`): the pressure
and shear on the foundation (Pa, from its reaction on the top face), the shell's membrane force
(``tension``, N/m) and Laplace's law of it (``laplace``, Pa).

Contact states come from the solution: bonded (z strictly inside the cone), limiting equilibrium
(on the cone's boundary) or apex (u = 0 at the node: where the bonded solution would lift off,
Hypothesis 1 holds the shell at rest). The multipliers are the friction set's reactions on the
contact face, reported as tractions per unit area of the contact surface.

3D end faces x¹ = ±ℓ/2 (``ends``): free (the shell's x¹ edges carry τ_axial), clamped (u = 0 on
the foundation's end faces and the shell's edges), symmetric (u¹ = 0 there, no shear: the
plane-strain limit, in which the solution is x¹-independent and equals the plane one).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..config.case import Case, check_case
from ..config.garment import layer_coords, layer_materials
from ..contact.friction import DisplacementCone
from ..contact.loads import face_arrays, load_summary, shell_loads
from ..errors import ConvergenceError
from ..fem.elasticity import ElasticBody, lame
from ..fem.grid import StructuredGrid
from ..fem.koiter import KoiterShell
from ..infra import progress
from ..results.result import Result, SolverInfo
from ..solvers.cone.problem import ConeProblem
from ..solvers.cone.solve import solve_cone
from ..solvers.linear.base import nested_order
from ..solvers.linear.factorize import factorize, grid_structure
from ..solvers.threads import blas_limit
from .runtime import dense_size
from .scaling import normalised, rescale
from .validity import check_result

HALF_PI = 0.5 * np.pi


def foundation_grid(case: Case) -> StructuredGrid:
    """The foundation's grid: (N2, N3) over (x², x³) in 2D, (N1, N2, N3) over (x¹, x², x³) in
    3D, x³ ∈ [-L, 0]; x² ∈ [-π/2, π/2] (the open arc) or, for ``wrap = "closed"``, periodic
    over [-π, π) (N2 nodes, N2 cells); with ``layers`` the x³ nodes uniform within each layer
    and the interfaces on grid lines (:func:`~shellfriction.config.garment.layer_coords`)."""
    g = foundation_grid_uniform(case)
    if not case.layers:
        return g
    return StructuredGrid(g.shape, g.lower, g.upper, g.names, g.periodic,
                          (None,) * (g.dim - 1) + (layer_coords(case),))


def foundation_grid_uniform(case: Case) -> StructuredGrid:
    """:func:`foundation_grid` without the layers (x³ uniform)."""
    g = case.grid
    if case.wrap == "closed":
        if case.dim == 3:
            ell = case.length
            return StructuredGrid((g.N1, g.N2, g.N3), (-0.5 * ell, -np.pi, -case.L),
                                  (0.5 * ell, np.pi, 0.0), ("x1", "x2", "x3"),
                                  periodic=(False, True, False))
        return StructuredGrid((g.N2, g.N3), (-np.pi, -case.L), (np.pi, 0.0), ("x2", "x3"),
                              periodic=(True, False))
    if case.dim == 3:
        ell = case.length
        return StructuredGrid((g.N1, g.N2, g.N3), (-0.5 * ell, -HALF_PI, -case.L),
                              (0.5 * ell, HALF_PI, 0.0), ("x1", "x2", "x3"))
    return StructuredGrid((g.N2, g.N3), (-HALF_PI, -case.L), (HALF_PI, 0.0), ("x2", "x3"))


def foundation_body(case: Case, chart, grid: StructuredGrid) -> ElasticBody:
    """The foundation as an :class:`~shellfriction.fem.elasticity.ElasticBody` of the case's
    element on ``grid``: homogeneous (Ē, ν̄), or in ``layers`` one Lamé pair per x³ cell and,
    where "auto" mixes q1 and q1p0m layers, the q1p0m layers' cells condensed
    (:func:`~shellfriction.config.garment.layer_materials`)."""
    if not case.layers:
        return ElasticBody(chart, grid, *lame(case.E_bar, case.nu_bar), element=case.element_of())
    lam, mu, condensed = layer_materials(case)
    return ElasticBody(chart, grid, lam, mu, element=case.element_of(), condensed=condensed)


def fixed_dofs(grid: StructuredGrid, ends: str = "free") -> np.ndarray:
    """The Dirichlet DOFs: every component on the bottom face; in 3D also every component on
    the end faces x¹ = ±ℓ/2 (``clamped``) or u¹ there (``symmetric``)."""
    d, nn = grid.dim, grid.n_nodes
    bottom = grid.face("bottom").nodes
    out = [bottom + k * nn for k in range(d)]
    if d == 3 and ends != "free":
        end = np.concatenate([grid.face("x1-").nodes, grid.face("x1+").nodes])
        comps = range(d) if ends == "clamped" else (0,)
        out += [end + k * nn for k in comps]
    return np.unique(np.concatenate(out))


@dataclass
class ShellSystem:
    """The assembled algebraic problem of Model A on the free DOFs.

    K (free × free), f (free); free: free DOF indices into the full d·n_nodes vector; top: the
    full DOF indices of the contact face, component-major ([u¹ face,] u² face, u³ face);
    face_free: mask of the face DOFs that are free; contact: positions in ``free`` of the free
    face DOFs; C: cone matrix on the free face DOFs (sum(dims) × contact.size); dims: cone
    dimensions; cone_nodes: the face nodes (indices into the face) that carry a cone."""

    body: ElasticBody
    shell: KoiterShell
    K: sp.csr_matrix
    f: np.ndarray
    free: np.ndarray
    top: np.ndarray
    face_free: np.ndarray
    contact: np.ndarray
    cone: DisplacementCone
    C: sp.csr_matrix
    dims: np.ndarray
    cone_nodes: np.ndarray

    @property
    def dim(self) -> int:
        return self.body.dim

    def expand(self, Ufree) -> np.ndarray:
        U = np.zeros(self.body.n_dofs)
        U[self.free] = Ufree
        return U

    def structure(self):
        """The grid node of every free unknown (for the structured linear solvers)."""
        return grid_structure(self.body.grid.shape, self.dim, self.free)

    @property
    def G(self) -> sp.csr_matrix:
        """Plane case: Hypothesis 1 as linear rows G U_free ≤ 0 on the free DOFs, two per
        contact node: 2ν_F u³ + φu² (= z₁ - z₀) and 2ν_F u³ - φu² (= -z₀ - z₁)."""
        if not (self.dims == 2).all():
            raise ValueError("the polyhedral rows exist for the plane cross-section only")
        n = self.dims.size
        T = sp.kron(sp.identity(n), sp.csr_matrix([[-1.0, 1.0], [-1.0, -1.0]]), format="csr")
        P = sp.csr_matrix((np.ones(self.contact.size), (np.arange(self.contact.size),
                                                        self.contact)),
                          shape=(self.contact.size, self.free.size))
        return (T @ self.C @ P).tocsr()


def assemble(case: Case) -> ShellSystem:
    """Assemble Model A for a case.

    Parameters
    ----------
    case : Case, in the units it is given in (:func:`solve` passes the normalised case).

    Returns
    -------
    ShellSystem
        K, f and the cone data on the free DOFs.
    """
    check_case(case)
    chart = case.chart()
    grid = foundation_grid(case)
    d = grid.dim
    m = case.materials
    body = foundation_body(case, chart, grid)
    face = grid.face("top")
    shell = KoiterShell(chart.surface_chart, face.grid, m.E, m.nu, m.h,
                        bending=m.bending == "on", surface=m.shell_surface,
                        prestrain=case.hoop_eigenstrain if case.prestretched else None)
    nn = grid.n_nodes
    top = np.concatenate([face.nodes + k * nn for k in range(d)])
    P = sp.csr_matrix((np.ones(top.size), (np.arange(top.size), top)), shape=(top.size, d * nn))
    ends = case.ends
    K = (body.K + P.T @ shell.K @ P).tocsr()
    q = case.loads
    fS = shell.load(q.tau_0, q.tau_max, q.f0_3, tau_axial=q.tau_axial,
                    axial_edges=(ends == "free"))
    f = P.T @ fS
    fixed = fixed_dofs(grid, ends)
    free = np.setdiff1d(np.arange(d * nn), fixed)
    face_free = np.isin(top, free)
    contact = np.searchsorted(free, top[face_free])
    cone = DisplacementCone(case.nu_F, shell.nodal.a)
    Cfull, dims, nodes = cone.blocks(fixed=~face_free.reshape(d, -1))
    C = Cfull[:, face_free].tocsr()
    return ShellSystem(body=body, shell=shell, K=K[free][:, free].tocsr(), f=f[free], free=free,
                       top=top, face_free=face_free, contact=contact, cone=cone, C=C, dims=dims,
                       cone_nodes=nodes)


def solve(case: Case, *, linear_solver: str | None = None, cone_backend: str = "auto") -> Result:
    """Solve Model A exactly (see the module docstring).

    Parameters
    ----------
    case : Case
    linear_solver : a backend of :func:`shellfriction.solvers.linear.factorize`, or None for
        the case's ``linear_solver`` key.
    cone_backend : a backend of :func:`shellfriction.solvers.cone.problem.solve_cone` ("auto":
        the polyhedral active set in the plane, semismooth Newton in 3D; "clarabel" for
        cross-checks).

    Returns
    -------
    Result
        model "shell", in the case's units, with the warnings of
        :func:`~shellfriction.models.validity.check_result`; ``extra["blas_threads"]`` the BLAS
        threads it ran with (:func:`~shellfriction.solvers.threads.blas_threads`). Raises
        ConvergenceError if the cone solver fails.
    """
    with blas_limit(dense_size(check_case(case))) as threads:
        res = _solve(case, linear_solver, cone_backend)
    res.extra["blas_threads"] = threads
    return res


def _solve(case: Case, linear_solver: str | None, cone_backend: str) -> Result:
    """The solve of :func:`solve`, inside its BLAS limit."""
    t0 = time.perf_counter()
    original = check_case(case)
    progress.start("Model A (shell)", "x".join(map(str, foundation_grid(case).shape)))
    case, scales = normalised(case)
    progress.phase("assembly")
    S = assemble(case)
    t_asm = time.perf_counter() - t0
    backend = linear_solver or case.linear_solver
    progress.phase("factorisation", f"{S.K.shape[0]} unknowns, contact face {S.contact.size}")
    structure = S.structure()
    # in 3D the face unknowns in nested order (cheaper extend-adds of the multifrontal
    # factorisation); S, g, w and the cone matrix's columns are in that order
    order = nested_order(structure.nodes[S.contact]) if S.dim == 3 else np.arange(S.contact.size)
    keep = S.contact[order]
    F = factorize(S.K, backend, schur=keep, structure=structure)
    g = F.condensed_rhs(S.f)
    t_fact = time.perf_counter() - t0 - t_asm
    C_keep = S.C[:, order].tocsr()
    # S handed over to the cone QP, which may factorise it in place: one m x m array in all
    prob = ConeProblem(F.release_schur(), g, C_keep, S.dims, overwrite_P=True)
    progress.phase("cone QP", f"{S.dims.size} friction cones")
    try:
        cr = solve_cone(prob, cone_backend)
    except ConvergenceError as exc:
        raise ConvergenceError(f"Model A: {exc}", exc.result) from None
    t_cone = cr.timings.get("total", 0.0)
    # the bonded solution's face values are the cone backend's unconstrained minimiser
    # w_free = S^-1 g (every registered backend returns it); both fields are recovered in one
    # pass through the factorisation
    w_bonded = cr.w_free if cr.w_free is not None else \
        np.linalg.solve(np.asarray(prob.P), g)
    both = F.recover(np.column_stack([S.f, S.f]), np.column_stack([cr.w, w_bonded]))
    Ufree = np.ascontiguousarray(both[:, 0])
    U = S.expand(Ufree)
    Ubonded = S.expand(both[:, 1])
    # KKT on the full problem: K U - f - Cᵀ λ = 0 on the free DOFs
    react_free = np.zeros(S.free.size)
    react_free[keep] = C_keep.T @ cr.lam
    stat = S.K @ Ufree - S.f - react_free
    fscale = max(float(np.abs(S.f).max()), float(np.abs(react_free).max()), 1e-300)
    kkt = dict(cr.kkt)
    kkt["stationarity_full"] = float(np.abs(stat).max() / fscale)
    info = SolverInfo(status="converged",
                      message=f"exact KKT point ({cr.method}; linear solver {F.backend})",
                      iterations=cr.iterations, seconds=time.perf_counter() - t0,
                      residual_history=[float(h.get("residual", np.nan)) for h in cr.history],
                      kkt=kkt, method=f"condensed+{cr.method}",
                      timings=dict(assembly=t_asm, factorisation=t_fact, cone=t_cone,
                                   total=time.perf_counter() - t0),
                      n_factorisations=1, n_solves=int(F.n_solves), linear_solver=F.backend)
    progress.finish(f"converged ({cr.iterations} QP iterations)")
    res = rescale(_result(case, S, U, Ubonded, cr, react_free, info), original, scales)
    res.extra["loads"] = load_summary(res.contact, closed=original.wrap == "closed")
    check_result(original, res, S.body.grid)
    return res


def _result(case: Case, S: ShellSystem, U, Ubonded, cr, react_free, info) -> Result:
    body, grid = S.body, S.body.grid
    d = grid.dim
    face = grid.face("top")
    fshape = face.grid.shape
    nf = face.nodes.size
    u = body.fields(U)
    # contact arrays on the face (C order over (x¹,) x²)
    uf = U[S.top].reshape(d, nf)
    state = np.zeros(nf, np.int8)
    state[S.cone_nodes] = cr.state
    lam0 = np.zeros(nf)
    lam0[S.cone_nodes] = cr.lam[np.concatenate([[0], np.cumsum(S.dims)[:-1]]).astype(int)]
    r = np.zeros(d * nf)
    r[S.face_free] = react_free[S.contact]
    trac = S.cone.tractions(r.reshape(d, nf), S.shell)
    gap = S.cone.value(uf)
    x2 = grid.x2.copy()
    shape = fshape
    contact = dict(x2=x2, u2=uf[d - 2].reshape(shape).copy(), u3=uf[d - 1].reshape(shape).copy(),
                   state=state.reshape(shape), gap=gap.reshape(shape),
                   multiplier=lam0.reshape(shape),
                   traction_T=trac["tangential"].reshape(shape),
                   traction_N=trac["normal"].reshape(shape), area=trac["area"].reshape(shape))
    if d == 3:
        contact["x1"] = grid.x1.copy()
        contact["u1"] = uf[0].reshape(shape).copy()
        contact["traction_T1"] = trac["tangential_1"].reshape(shape)
    contact.update(face_arrays(shell_loads(S, U), shape))
    return Result(model="shell", parameters=case.to_dict(), x2=x2, x3=grid.x3.copy(), u=u,
                  X=body.positions(), U_cart=body.cartesian(U), contact=contact,
                  solver=info, u_bonded=body.fields(Ubonded),
                  x1=grid.x1.copy() if d == 3 else None,
                  extra=dict(n_dofs=int(S.K.shape[0]), n_cones=int(S.dims.size),
                             states=cr.counts(), linear_solver=info.linear_solver,
                             cone_backend=cr.backend))
