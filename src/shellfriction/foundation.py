"""Plane-strain linear elasticity in the paper's curvilinear components (u², u³) on the grid.

The stiffness is the Galerkin discretisation of the energy (paper, Theorem 1, first line)

    ∫_Ω ½ A^{ijkl} E_ij(u) E_kl(u) dΩ,   A^{ijkl} = λ g^ij g^kl + μ (g^ik g^jl + g^il g^jk),
    E_ij = ½ (g_jl ∇_i u^l + g_il ∇_j u^l),   ∇_i u^l = ∂_i u^l + Γ̄^l_ik u^k,

(ERRATA: the printed strain ½(∇_i u_j + ∇_j u_j) is read as the symmetric ½(∇_i u_j + ∇_j u_i);
with metric compatibility the two forms above are equal), with dΩ = √g dx² dx³ per unit length of
the cylinder. The contravariant components u² (rad) and u³ (m) are bilinear (Q1) on each grid
cell in the parameter plane; the integrals use 2 × 2 Gauss points with the exact metric and
Christoffel symbols of the chart. The matrix is symmetric, and positive definite once a boundary
row is clamped. The same class serves the foundation (x³ ∈ (-L, 0), bottom clamped) and the
overlying body of Model B (x³ ∈ (0, h)).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.sparse as sp

from .geometry import FoundationChart
from .grid import Grid

_GAUSS = np.array([-1.0, 1.0]) / np.sqrt(3.0)


def _q1_reference():
    """Shape functions and reference derivatives at the 2 × 2 Gauss points.

    Corner order a = 0..3: (i2, i3), (i2+1, i3), (i2, i3+1), (i2+1, i3+1)."""
    xi, eta = np.meshgrid(_GAUSS, _GAUSS, indexing="ij")
    xi, eta = xi.ravel(), eta.ravel()
    sx = np.array([-1, 1, -1, 1.0])
    se = np.array([-1, -1, 1, 1.0])
    N = 0.25 * (1 + np.outer(xi, sx)) * (1 + np.outer(eta, se))
    dxi = 0.25 * sx[None, :] * (1 + np.outer(eta, se))
    deta = 0.25 * (1 + np.outer(xi, sx)) * se[None, :]
    return xi, eta, N, dxi, deta


@dataclass
class ElasticBody:
    """A curvilinear plane-strain elastic body on a structured grid.

    Parameters
    ----------
    chart : FoundationChart
    grid : Grid
    lam, mu : float
        Lamé parameters (Pa).
    """

    chart: FoundationChart
    grid: Grid
    lam: float
    mu: float
    _cache: dict = field(default_factory=dict, repr=False)

    @property
    def n_dofs(self) -> int:
        return 2 * self.grid.n_nodes

    # ------------------------------------------------------------------ quadrature points
    @cached_property
    def _quad(self):
        g = self.grid
        xi, eta, N, dxi, deta = _q1_reference()
        i2, i3 = np.meshgrid(np.arange(g.N2 - 1), np.arange(g.N3 - 1), indexing="ij")
        i2, i3 = i2.ravel(), i3.ravel()
        x2q = g.x2[i2][:, None] + 0.5 * (xi[None, :] + 1) * g.dx2      # (ne, 4)
        x3q = g.x3[i3][:, None] + 0.5 * (eta[None, :] + 1) * g.dx3
        corners = np.stack([g.node(i2, i3), g.node(i2 + 1, i3), g.node(i2, i3 + 1),
                            g.node(i2 + 1, i3 + 1)], axis=1)             # (ne, 4)
        d2 = dxi * (2.0 / g.dx2)
        d3 = deta * (2.0 / g.dx3)
        wdet = 0.25 * g.dx2 * g.dx3                                        # Gauss weights are 1
        return dict(x2=x2q, x3=x3q, N=N, d2=d2, d3=d3, corners=corners, wdet=wdet)

    def _strain_operator(self):
        """B[e, q, (i, j), (c, a)]: covariant strain E_ij at Gauss point q of cell e from the
        cell's 8 DOFs (component c ∈ {u², u³}, corner a)."""
        Q = self._quad
        g = self.chart.metric(Q["x2"], Q["x3"])                # (2, 2, ne, nq)
        G = self.chart.christoffel(Q["x2"], Q["x3"])           # (2, 2, 2, ne, nq)  [l, i, k]
        N, dN = Q["N"], np.stack([Q["d2"], Q["d3"]])          # (nq, 4), (2, nq, 4)
        ne, nq = Q["x2"].shape
        # Grad[l, i, c, a] = δ_lc ∂_i N_a + Γ^l_ic N_a     (covariant derivative ∇_i u^l)
        grad = np.zeros((2, 2, 2, ne, nq, 4))
        for l in range(2):
            for i in range(2):
                for c in range(2):
                    term = G[l, i, c][..., None] * N[None, :, :]
                    if l == c:
                        term = term + dN[i][None, :, :]
                    grad[l, i, c] = term
        # E_ij = ½ (g_jl ∇_i u^l + g_il ∇_j u^l)
        E = np.zeros((2, 2, 2, ne, nq, 4))
        for i in range(2):
            for j in range(2):
                E[i, j] = 0.5 * sum(g[j, l][None, ..., None] * grad[l, i]
                                    + g[i, l][None, ..., None] * grad[l, j] for l in range(2))
        # reorder to (ne, nq, 4 strain comps, 8 dofs)
        B = np.moveaxis(E, (3, 4), (0, 1)).reshape(ne, nq, 4, 8)
        return B

    def _constitutive(self):
        """A^{ijkl} √g as (ne, nq, 4, 4) in the flattened (ij), (kl) order."""
        Q = self._quad
        gi = self.chart.metric_inverse(Q["x2"], Q["x3"])
        sg = self.chart.sqrt_g(Q["x2"], Q["x3"])
        A = (self.lam * np.einsum("ij...,kl...->ijkl...", gi, gi)
             + self.mu * (np.einsum("ik...,jl...->ijkl...", gi, gi)
                          + np.einsum("il...,jk...->ijkl...", gi, gi)))
        A = A * sg
        ne, nq = sg.shape
        return np.moveaxis(A, (4, 5), (0, 1)).reshape(ne, nq, 4, 4)

    @cached_property
    def K(self) -> sp.csr_matrix:
        """Stiffness matrix (2n × 2n, CSR) in the grid's DOF order (see :mod:`grid`)."""
        Q = self._quad
        B = self._strain_operator()
        A = self._constitutive()
        Ke = Q["wdet"] * np.einsum("eqsa,eqst,eqtb->eab", B, A, B, optimize=True)
        nn = self.grid.n_nodes
        dofs = np.concatenate([Q["corners"], Q["corners"] + nn], axis=1)   # (ne, 8)
        rows = np.repeat(dofs, 8, axis=1).ravel()
        cols = np.tile(dofs, (1, 8)).ravel()
        K = sp.csr_matrix((Ke.ravel(), (rows, cols)), shape=(2 * nn, 2 * nn))
        K.sum_duplicates()
        return K

    def energy(self, U) -> float:
        """Strain energy ½ Uᵀ K U (J per m of cylinder)."""
        U = np.asarray(U, float).ravel()
        return 0.5 * float(U @ (self.K @ U))

    # ------------------------------------------------------------------ loads
    def body_load(self, f) -> np.ndarray:
        """Consistent load of a body force density ``f(x2, x3) -> (2, ...)`` (N/m³, Cartesian
        components, a function of the curvilinear coordinates; use :meth:`FoundationChart.X` for
        a force given in physical coordinates): F_(c,a) = ∫ f · g_c N_a √g dx² dx³ with
        g₂ = ∂₂X̄, g₃ = ∂₃X̄ (2 × 2 Gauss points per cell)."""
        Q = self._quad
        fv = np.asarray(f(Q["x2"], Q["x3"]), float)
        T, Nrm = self.chart.frame(Q["x2"].ravel())
        psi = self.chart.psi(Q["x2"], Q["x3"])[0]
        T = T.reshape((2,) + psi.shape)
        Nrm = Nrm.reshape((2,) + psi.shape)
        sg = self.chart.sqrt_g(Q["x2"], Q["x3"])
        comp = [np.sum(fv * T, axis=0) * psi, np.sum(fv * Nrm, axis=0)]   # f · g_c
        F = np.zeros(self.n_dofs)
        nn = self.grid.n_nodes
        for c in range(2):
            vals = Q["wdet"] * (comp[c] * sg)[..., None] * Q["N"][None, :, :]
            np.add.at(F, Q["corners"].ravel() + c * nn, vals.sum(axis=1).ravel())
        return F

    def edge_load(self, edge: str, traction) -> np.ndarray:
        """Consistent load of a physical traction on a boundary edge.

        ``edge`` is "top" (x³ = x3_max), "bottom", "left" (x² = x2_min) or "right".
        ``traction(x2, x3) -> (2, ...)`` is the Cartesian traction (N/m²) on that edge.
        F_(c,a) = ∫ t · g_c N_a dℓ, with dℓ = |∂_s X̄| ds along the edge (3-point Gauss)."""
        g = self.grid
        gp, gw = np.polynomial.legendre.leggauss(3)
        if edge in ("top", "bottom"):
            x3v = g.x3_max if edge == "top" else g.x3_min
            i3 = g.N3 - 1 if edge == "top" else 0
            s0, ds = g.x2[:-1], g.dx2
            x2q = s0[:, None] + 0.5 * (gp[None, :] + 1) * ds
            x3q = np.full_like(x2q, x3v)
            nodes = np.stack([g.node(np.arange(g.N2 - 1), i3), g.node(np.arange(1, g.N2), i3)], 1)
        elif edge in ("left", "right"):
            x2v = g.x2_min if edge == "left" else g.x2_max
            i2 = 0 if edge == "left" else g.N2 - 1
            s0, ds = g.x3[:-1], g.dx3
            x3q = s0[:, None] + 0.5 * (gp[None, :] + 1) * ds
            x2q = np.full_like(x3q, x2v)
            nodes = np.stack([g.node(i2, np.arange(g.N3 - 1)), g.node(i2, np.arange(1, g.N3))], 1)
        else:
            raise ValueError(f"edge must be top, bottom, left or right, not {edge!r}")
        t = np.asarray(traction(x2q, x3q), float)
        T, Nrm = self.chart.frame(x2q.ravel())
        psi = self.chart.psi(x2q, x3q)[0]
        T, Nrm = T.reshape((2,) + psi.shape), Nrm.reshape((2,) + psi.shape)
        dl = psi if edge in ("top", "bottom") else np.ones_like(psi)
        comp = [np.sum(t * T, axis=0) * psi, np.sum(t * Nrm, axis=0)]
        lin = np.stack([0.5 * (1 - gp), 0.5 * (1 + gp)], axis=1)          # (3 q, 2 ends)
        F = np.zeros(self.n_dofs)
        for c in range(2):
            vals = 0.5 * ds * np.einsum("q,eq,qa->ea", gw, comp[c] * dl, lin)
            np.add.at(F, nodes.ravel() + c * g.n_nodes, vals.ravel())
        return F

    def top_load(self, t_T, t_N) -> np.ndarray:
        """Load of a traction given by its tangential and outward-normal physical components
        ``t_T(x2)``, ``t_N(x2)`` (N/m², callables) on the top edge."""
        def trac(x2, x3):
            T, Nrm = self.chart.frame(x2.ravel())
            tt = np.broadcast_to(t_T(x2), x2.shape).ravel()
            tn = np.broadcast_to(t_N(x2), x2.shape).ravel()
            return (tt * T + tn * Nrm).reshape((2,) + x2.shape)
        return self.edge_load("top", trac)

    # ------------------------------------------------------------------ post-processing
    def fields(self, U) -> np.ndarray:
        """The flat DOF vector as a (2, N2, N3) field (u², u³)."""
        return np.asarray(U, float).reshape(2, self.grid.N2, self.grid.N3)

    def cartesian(self, U) -> np.ndarray:
        """Cartesian displacement (U_y, U_z) = u² ∂₂X̄ + u³ N, shape (2, N2, N3)."""
        u = self.fields(U)
        X2, X3 = self.grid.mesh()
        psi = self.chart.psi(X2, X3)[0]
        T, Nrm = self.chart.frame(self.grid.x2)
        return u[0][None] * psi[None] * T[:, :, None] + u[1][None] * Nrm[:, :, None]

    def positions(self) -> np.ndarray:
        """Physical node positions (2, N2, N3)."""
        X2, X3 = self.grid.mesh()
        return self.chart.X(X2, X3)

    def traction_trace(self, U, row: int = -1) -> dict:
        """Stress components on a grid row (default the top row x³ = x3_max) by second-order
        differences (one-sided across the row), as the paper writes them:

        T³₃ = λ (∂₂u² + Γ̄²₂₂u² + Γ̄²₂₃u³) + (λ + 2μ) ∂₃u³       (normal stress, Pa)
        T³₂ = μ (ψ̄₂² ∂₃u² + ∂₂u³)                                 (mixed shear, Pa·m)

        Returns arrays over x² for T33, T32 and the physical shear σ_NT = T³₂ / ψ̄₂."""
        g = self.grid
        u = self.fields(U)
        D2 = g.D2(1)
        D3 = g.D3(1)
        X2, X3 = g.mesh()
        psi, dpsi2, dpsi3 = self.chart.psi(X2, X3)
        u2, u3 = u[0].ravel(), u[1].ravel()
        div = (D2 @ u2 + D3 @ u3 + (dpsi2 / psi).ravel() * u2 + (dpsi3 / psi).ravel() * u3)
        T33 = self.lam * div + 2 * self.mu * (D3 @ u3)
        T32 = self.mu * (psi.ravel() ** 2 * (D3 @ u2) + D2 @ u3)
        sel = g.row(row)
        return dict(T33=T33[sel], T32=T32[sel], shear=T32[sel] / psi.ravel()[sel])

    def reaction_traction(self, U, F_other=None, row: int = -1) -> dict:
        """Variationally consistent traction on a grid row: the nodal reaction
        r = K U - F_other (F_other: all loads except those on that row) on the row's DOFs,
        divided by the arc-length weights. Second-order accurate inside the row (the
        finite-difference :meth:`traction_trace` is first order: it differentiates nodal values
        that are only O(h²) accurate). Returns the physical normal and tangential tractions that
        the row receives (N/m², σ·N and σ·T for the top row)."""
        g = self.grid
        r = self.K @ np.asarray(U, float).ravel()
        if F_other is not None:
            r = r - F_other
        sel = g.row(row)
        x3v = g.x3[row]
        psi = self.chart.psi(g.x2, np.full(g.N2, x3v))[0]
        arc = psi * g.weights2()
        return dict(normal=r[sel + g.n_nodes] / arc, tangential=r[sel] / (psi * arc))


def lame(E: float, nu: float) -> tuple[float, float]:
    """Lamé parameters (λ, μ) of Young's modulus E (Pa) and Poisson's ratio ν (3D, plane strain):
    λ = Eν/((1+ν)(1-2ν)), μ = E/(2(1+ν))."""
    return E * nu / ((1 + nu) * (1 - 2 * nu)), 0.5 * E / (1 + nu)
