"""Koiter's linear shell on the contact curve ω (x³ = 0), with the paper's lower-surface weights.

For the cylinder (x¹ along the axis, plane strain) only the 22 components survive. With
φ = |σ'|, κ > 0 the curvature, F_I22 = φ², F_II22 = -κφ² and the surface Christoffel symbol
Γ = φ'/φ (see :meth:`FoundationChart.shell`), the paper's strains (section 2) become

    ε₂₂ = ∇₂u₂ - F_II22 u³            =  φ² ∂₂u² + φφ' u² + κφ² u³,
    ρ₂₂ = ∇₂∇₂u³ - F_II2γ F_II2^γ u³ + 2 F_II22 ∇₂u² + (∇₂F_II22) u²
        = ∂₂₂u³ - Γ ∂₂u³ - κ²φ² u³ + 2 F_II22 (∂₂u² + Γ u²) + (∇₂F_II22) u²,

and with B^{2222} = Λ (F_I^22)², Λ = 4μ(λ+μ)/(λ+2μ), the energy per unit length of cylinder is

    J_S(u) = ∫ ½ Λ [ h (ε²₂)² + ⅓h³ (ρ²₂)² ] φ dx² - ∫ h f₀³ u³ φ dx² - Σ_ends h τ·u,

the mixed components ε²₂ = ε₂₂/φ², ρ²₂ = ρ₂₂/φ² being the physical strains. This is J as printed:
σ is the shell's *lower* surface, hence h and h³/3, and no membrane–bending coupling term (which
a mid-surface-consistent energy would carry, ∝ h² ε ρ). The end tractions pull both ends in
tension along the shell: the work is h τ_max φ u² at x² = π/2 and -h τ₀ φ u² at x² = -π/2.

Discretisation on the N2 contact nodes (spacing Δ): the membrane strain is evaluated at cell
midpoints from the two end values (P1 with midpoint quadrature, no odd–even mode); the change of
curvature at the nodes with central differences and trapezoid weights. The admissible space's
end condition ∂₂u³ = 0 is built into the bending stencils by even reflection (ghost node
u³₋₁ = u³₁), so that ∂₂u³ = 0 and ∂₂₂u³ = 2(u³₁ - u³₀)/Δ² at the ends.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.sparse as sp

from .geometry import FoundationChart
from .grid import diff_matrix, trapezoid_weights


def shell_modulus(E: float, nu: float) -> float:
    """Λ = 4μ(λ+μ)/(λ+2μ) = E/(1-ν²) from the shell's Lamé parameters (Pa)."""
    lam, mu = E * nu / ((1 + nu) * (1 - 2 * nu)), 0.5 * E / (1 + nu)
    return 4 * mu * (lam + mu) / (lam + 2 * mu)


@dataclass
class Shell:
    """The shell operator on the contact row.

    Unknowns: the flat vector ``w = [u²_0..u²_{N-1}, u³_0..u³_{N-1}]`` of the contact nodes
    x² = linspace(-π/2, π/2, N) (the trace of the foundation field on x³ = 0).
    """

    chart: FoundationChart
    N: int
    E: float
    nu: float
    h: float

    @property
    def x2(self):
        return np.linspace(-0.5 * np.pi, 0.5 * np.pi, self.N)

    @property
    def dx(self):
        return np.pi / (self.N - 1)

    @property
    def Lambda(self) -> float:
        return shell_modulus(self.E, self.nu)

    @cached_property
    def membrane(self) -> sp.csr_matrix:
        """(N-1) × 2N operator: the physical membrane strain ε²₂ at the cell midpoints."""
        N, d = self.N, self.dx
        xm = 0.5 * (self.x2[1:] + self.x2[:-1])
        s = self.chart.shell(xm)
        I = sp.eye(N - 1, N, 0) , sp.eye(N - 1, N, 1)
        avg = 0.5 * (I[0] + I[1])
        diff = (I[1] - I[0]) / d
        A2 = diff + sp.diags(s["Gamma"]) @ avg                       # ∂₂u² + (φ'/φ) u²
        A3 = sp.diags(s["kappa"]) @ avg                              # κ u³
        return sp.hstack([A2, A3], format="csr")

    @cached_property
    def bending(self) -> sp.csr_matrix:
        """N × 2N operator: the physical change of curvature ρ²₂ at the nodes."""
        N, d = self.N, self.dx
        s = self.chart.shell(self.x2)
        D1 = diff_matrix(N, d, 1)
        D1N = D1.tolil()
        D1N[0, :] = 0
        D1N[N - 1, :] = 0                                            # ∂₂u³ = 0 at the ends
        D2N = diff_matrix(N, d, 2).tolil()
        D2N[0, :] = 0
        D2N[N - 1, :] = 0
        D2N[0, 0], D2N[0, 1] = -2 / d**2, 2 / d**2                   # ghost u₋₁ = u₁
        D2N[N - 1, N - 1], D2N[N - 1, N - 2] = -2 / d**2, 2 / d**2
        G, F, dF, phi, kap = s["Gamma"], s["FII"], s["nabla_FII"], s["phi"], s["kappa"]
        R3 = D2N.tocsr() - sp.diags(G) @ D1N.tocsr() - sp.diags(kap**2 * phi**2)
        R2 = sp.diags(2 * F) @ (D1 + sp.diags(G)) + sp.diags(dF)
        return sp.diags(phi**-2) @ sp.hstack([R2, R3], format="csr")

    @cached_property
    def K(self) -> sp.csr_matrix:
        """2N × 2N stiffness of J_S (symmetric positive semi-definite)."""
        xm = 0.5 * (self.x2[1:] + self.x2[:-1])
        phim = self.chart.shell(xm)["phi"]
        phin = self.chart.shell(self.x2)["phi"]
        Wm = sp.diags(self.Lambda * self.h * phim * self.dx)
        Wb = sp.diags(self.Lambda * self.h**3 / 3 * phin * trapezoid_weights(self.N, self.dx))
        M, B = self.membrane, self.bending
        return (M.T @ Wm @ M + B.T @ Wb @ B).tocsr()

    def load(self, tau_0: float, tau_max: float, f0_3: float = 0.0) -> np.ndarray:
        """Generalised forces of the end tractions (tension at both ends) and of a uniform normal
        body force f₀³ (N/m³, ≤ 0) on the shell: length 2N."""
        N = self.N
        phi = self.chart.shell(self.x2)["phi"]
        f = np.zeros(2 * N)
        f[0] = -self.h * tau_0 * phi[0]
        f[N - 1] = self.h * tau_max * phi[-1]
        f[N:] += self.h * f0_3 * phi * trapezoid_weights(N, self.dx)
        return f

    def strains(self, w) -> dict:
        """Physical membrane strain (at midpoints) and change of curvature (at nodes)."""
        w = np.asarray(w, float)
        return dict(eps=self.membrane @ w, rho=self.bending @ w)
