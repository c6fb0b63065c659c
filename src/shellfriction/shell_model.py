"""Model A: the Koiter shell frictionally coupled to the elastic foundation (paper, section 2,
Theorem 1 and "A Numerical Example").

The discrete problem is Theorem 1's minimisation restricted to the grid,

    min_U  J_h(U) = ½ Uᵀ (K_F + Pᵀ K_S P) U - Uᵀ Pᵀ f_S    subject to   G P U ≤ 0,

with K_F the foundation stiffness (:mod:`foundation`, bottom x³ = -L clamped, sides free), K_S and
f_S the shell's stiffness and end-traction load on the contact row (:mod:`shell`), P the trace on
x³ = 0 (one displacement field: the shell moves with the foundation's top row), and G the pair of
linear inequalities 2ν_F u³ ± φ u² ≤ 0 per contact node that is Hypothesis 1 on the cylinder
(:mod:`friction`). K is SPD, so the minimiser is unique (Theorem 1) and the KKT conditions
characterise it; the QP is solved exactly (:mod:`solvers.friction_qp`), not regularised.

Contact states are read from the active set: a node is at limiting equilibrium when one of its
two inequalities holds with equality (positive multiplier), bonded otherwise. The multiplier is a
reaction force of the friction set on the contact row (reported per unit arc length).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .foundation import ElasticBody, lame
from .friction import DisplacementCone
from .grid import Grid
from .results import Result, SolverInfo
from .shell import Shell
from .solvers.friction_qp import solve_friction_qp


@dataclass
class ShellSystem:
    """The assembled algebraic problem of Model A on the free DOFs."""

    body: ElasticBody
    shell: Shell
    K: sp.csr_matrix            # free × free
    f: np.ndarray               # free
    G: sp.csr_matrix            # 2N2 × free
    free: np.ndarray            # free DOF indices into the full 2·N2·N3 vector
    top: np.ndarray             # full DOF indices of the contact row, [u² row, u³ row]
    cone: DisplacementCone

    def orderings(self):
        """(contact, interior_order) in free-DOF indices: the contact row last, every other
        free node in geometric nested-dissection order (:meth:`Grid.contact_last_order`)."""
        return self.body.grid.contact_last_order(self.free)

    def expand(self, Ufree) -> np.ndarray:
        U = np.zeros(self.body.n_dofs)
        U[self.free] = Ufree
        return U


def assemble(case) -> ShellSystem:
    """Assemble Model A for a case (any object with the :class:`Case` attributes)."""
    chart = case.chart()
    grid = Grid(case.N2, case.N3, -case.L, 0.0)
    body = ElasticBody(chart, grid, *lame(case.E_bar, case.nu_bar))
    shell = Shell(chart, case.N2, case.E, case.nu, case.h)
    nn = grid.n_nodes
    top_nodes = grid.row(-1)
    top = np.concatenate([top_nodes, top_nodes + nn])
    P = sp.csr_matrix((np.ones(top.size), (np.arange(top.size), top)), shape=(top.size, 2 * nn))
    K = (body.K + P.T @ shell.K @ P).tocsr()
    f = P.T @ shell.load(case.tau_0, case.tau_max, getattr(case, "f0_3", 0.0))
    bottom = grid.row(0)
    free = np.setdiff1d(np.arange(2 * nn), np.concatenate([bottom, bottom + nn]))
    cone = DisplacementCone(case.nu_F, chart.shell(grid.x2)["phi"])
    G = (cone.linear_constraints() @ P)[:, free].tocsr()
    return ShellSystem(body=body, shell=shell, K=K[free][:, free].tocsr(), f=f[free], G=G,
                       free=free, top=top, cone=cone)


def solve(case, *, method: str = "condensed", sparse_method: str = "auto") -> Result:
    """Solve Model A exactly; see the module docstring. Returns a :class:`Result`.

    ``method``: "condensed" (default: one factorisation carrying the contact-row Schur
    complement, then a dense QP), "active-set" (sparse PDAS) or "nnls" (dense LCP)."""
    t0 = time.perf_counter()
    sys_ = assemble(case)
    t_asm = time.perf_counter() - t0
    contact, interior = sys_.orderings() if method == "condensed" else (None, None)
    qp = solve_friction_qp(sys_.K, sys_.f, sys_.G, method=method, sparse_method=sparse_method,
                           contact=contact, interior_order=interior)
    U = sys_.expand(qp.u)
    Ub = sys_.expand(qp.u_bonded)
    body, grid = sys_.body, sys_.body.grid
    u = body.fields(U)
    phi = sys_.cone.phi
    N2 = grid.N2
    mu = qp.mu.reshape(N2, 2)                            # per node: (+ branch, - branch)
    state = qp.active.reshape(N2, 2).any(axis=1).astype(np.int8)
    u2t, u3t = u[0, :, -1], u[1, :, -1]
    arc = phi * grid.weights2()                           # arc-length weight of each node
    # reaction of the friction set on the contact DOFs: -Gᵀμ, as physical tractions
    react = -(sys_.cone.linear_constraints().T @ qp.mu)
    contact = dict(
        x2=grid.x2.copy(), u2=u2t.copy(), u3=u3t.copy(), state=state,
        gap=sys_.cone.value(u2t, u3t),
        multiplier=mu.sum(axis=1),
        traction_T=react[:N2] / (phi * arc),              # tangential, N/m² (per arc length)
        traction_N=react[N2:] / arc,                      # normal, N/m²
    )
    info = SolverInfo(status=qp.status, message=f"exact KKT point ({qp.method})",
                      iterations=qp.iterations, seconds=time.perf_counter() - t0,
                      residual_history=qp.history, kkt=qp.kkt, method=qp.method,
                      timings=dict(assembly=t_asm, **qp.timings), n_factorisations=1,
                      n_solves=qp.n_solves)
    params = case.to_dict() if hasattr(case, "to_dict") else dict(vars(case))
    return Result(model="shell", parameters=params, x2=grid.x2.copy(), x3=grid.x3.copy(), u=u,
                  X=body.positions(), U_cart=body.cartesian(U), contact=contact, solver=info,
                  u_bonded=body.fields(Ub),
                  extra=dict(n_dofs=int(sys_.K.shape[0]), n_active=int(qp.active.sum())))
