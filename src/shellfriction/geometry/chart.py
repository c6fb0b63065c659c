"""The foundation map X̄ = σ + x³N in any dimension (paper, section 2; the 2D example's
"X̄(x², x³) = σ(x²) + x³N(x²)").

Coordinates y = (x^α, x³): the m surface coordinates of σ (:mod:`shellfriction.geometry.surfaces`) and the
depth x³ (m, a signed distance along the outward normal N), d = m + 1 in all. With the covariant
base vectors g_i = ∂_iX̄,

    g_α = ∂_ασ + x³ ∂_αN = (δ_α^β - x³ b_α^β) ∂_βσ,   g_3 = N,

the metric g_ij = g_i·g_j, its inverse g^ij, √g = √det g and the Christoffel symbols of the
second kind Γ^k_ij = g^k·∂_i g_j (g^k = g^kl g_l) follow by one generic formula from σ's
derivatives up to order 3; g_α3 = 0 and g_33 = 1 always. In the plane (m = 1) this is the paper's
orthogonal chart with g₂₂ = ψ̄₂² and ψ̄₂ = φ(1 + x³κ) (= φ + x³ab/φ² for the ellipse).

Array layout: a point set is ``(d, n)`` (or evaluated on a tensor grid, see
:meth:`FoundationChart.on_tensor_grid`); tensors carry their coordinate indices first:
``g[i, j, ...]``, ``Gamma[k, i, j, ...]``; base vectors ``base[c, i, ...]`` are Cartesian
component c of g_i.

Admissibility (:meth:`FoundationChart.check`): X̄ is a local diffeomorphism on ω × [-L, 0] while
1 + x³κ_i > 0 for the principal curvatures κ_i of σ, i.e. L < 1/max κ for a convex σ; σ must be
regular and convex with N outward (κ_i ≥ 0, H > 0); and it must be one-to-one, the foundation
not overlapping itself (:mod:`shellfriction.geometry.injectivity`). The paper's Condition 1 is
0 ≤ h²K < hH ≪ 1 (:meth:`FoundationChart.condition_1`).

Both checks read a surface's curvatures with a relative tolerance: a principal curvature whose
magnitude is below :data:`CURVATURE_RTOL` (1e-4) of the largest one counts as zero
(:func:`effective_curvatures`). A measured or tapering limb is nearly developable along its
axis, and its axial curvature comes out as ±1e-5 1/m where the hoop curvature is 30 1/m (a
radius of 100 km against 3 cm): zero to every digit that the shell's energy can resolve, and
not a reason to refuse the surface. A plane profile (m = 1) has one curvature, which must be
strictly positive.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import GeometryError, check_positive
from .injectivity import check_injective
from .surfaces import (Surface, SurfaceChart, SurfaceGeometry, stack_det, stack_inv,
                       unit_normal)

#: a principal curvature of magnitude below this fraction of the largest one counts as zero in
#: the checks of a surface (convexity, Condition 1)
CURVATURE_RTOL = 1e-4


def effective_curvatures(kappa: np.ndarray, rtol: float = CURVATURE_RTOL) -> np.ndarray:
    """The principal curvatures ``kappa`` (m, n) with every one of magnitude below ``rtol``
    times the largest magnitude (over all points) set to zero: the curvatures that the checks
    of a surface judge (see the module docstring)."""
    kappa = np.asarray(kappa, float)
    scale = float(np.max(np.abs(kappa))) if kappa.size else 0.0
    return np.where(np.abs(kappa) < rtol * scale, 0.0, kappa)


@dataclass
class ChartGeometry:
    """X̄ and its metric quantities on a point set; trailing axes are the points' shape.

    X (d, ...) physical positions; base (d, d, ...) = ∂_iX̄ as [component, i]; g, ginv
    (d, d, ...); sqrt_g (...); Gamma (d, d, d, ...) as [k, i, j]; surface: the
    :class:`SurfaceGeometry` of σ at the surface points (for tensor-grid evaluations)."""

    X: np.ndarray
    base: np.ndarray
    g: np.ndarray
    ginv: np.ndarray
    sqrt_g: np.ndarray
    Gamma: np.ndarray
    surface: SurfaceGeometry | None = None


class FoundationChart:
    """X̄ = σ + x³N over ω × (x3_min, x3_max); the foundation is x³ ∈ (-L, 0), the overlying
    body of Model B uses the same chart on x³ ∈ (0, h)."""

    def __init__(self, surface: Surface, L: float):
        self.surface = surface
        self.surface_chart = SurfaceChart(surface)
        self.m = surface.m
        self.d = surface.m + 1
        self.L = check_positive("L", L, "m")

    # ------------------------------------------------------------------------ evaluation
    def _assemble(self, S: SurfaceGeometry, x3, tensor: bool) -> ChartGeometry:
        """Chart quantities from the surface geometry S at ns points and x³ values: on the
        product (ns, n3) if ``tensor``, else pointwise (x3 of length ns)."""
        m, d = self.m, self.d
        x3 = np.asarray(x3, float)
        ex = (Ellipsis, None) if tensor else (Ellipsis,)          # append the x³ axis or not
        t = x3[None, :] if tensor else x3                          # broadcasts against S[ex]
        base = np.empty((d, d) + np.broadcast_shapes(S.sqrt_a[ex].shape, t.shape))
        base[:, :m] = S.dsig[ex] + t * S.dN[ex]
        base[:, m] = S.N[ex]
        hess = np.zeros((d, d, d) + base.shape[2:])
        hess[:, :m, :m] = S.ddsig[ex] + t * S.ddN[ex]
        hess[:, :m, m] = S.dN[ex]
        hess[:, m, :m] = S.dN[ex]
        g = np.einsum("ci...,cj...->ij...", base, base)
        # exact identities of X̄ = σ + x³N (N unit, N ⊥ ∂_ασ, N ⊥ ∂_αN): g_α3 = 0, g_33 = 1
        g[:m, m] = g[m, :m] = 0.0
        g[m, m] = 1.0
        ginv = stack_inv(g.reshape(d, d, -1)).reshape(g.shape)
        ginv[:m, m] = ginv[m, :m] = 0.0
        ginv[m, m] = 1.0
        contra = np.einsum("kl...,cl...->ck...", ginv, base)        # g^k
        Gamma = np.einsum("ck...,cij...->kij...", contra, hess)
        # and Γ^k_33 = 0 (∂₃g₃ = 0), Γ³_α3 = Γ³_3α = N·∂_αN = 0
        Gamma[:, m, m] = 0.0
        Gamma[m, :m, m] = Gamma[m, m, :m] = 0.0
        X = S.sigma[ex] + t * S.N[ex]
        sqrt_g = np.sqrt(stack_det(g.reshape(d, d, -1))).reshape(g.shape[2:])
        return ChartGeometry(X=X, base=base, g=g, ginv=ginv, sqrt_g=sqrt_g, Gamma=Gamma,
                             surface=S)

    def at(self, Y) -> ChartGeometry:
        """The chart at scattered points Y (d, ...) (x^α first, x³ last)."""
        Y = np.asarray(Y, float)
        shape = Y.shape[1:]
        Yf = Y.reshape(self.d, -1)
        G = self._assemble(self.surface_chart.at(Yf[:self.m]), Yf[self.m], tensor=False)

        def r(A):
            return A.reshape(A.shape[:-1] + shape)

        return ChartGeometry(X=r(G.X), base=r(G.base), g=r(G.g), ginv=r(G.ginv),
                             sqrt_g=r(G.sqrt_g), Gamma=r(G.Gamma), surface=None)

    def on_tensor_grid(self, axes) -> ChartGeometry:
        """The chart on the tensor grid of the 1D coordinate arrays ``axes`` (d arrays, x³
        last); trailing axes (len(axes[0]), ..., len(axes[-1])). The surface geometry is
        computed once per surface point and broadcast along x³."""
        axes = [np.asarray(a, float) for a in axes]
        grids = np.meshgrid(*axes[:-1], indexing="ij")
        Xs = np.array([g.ravel() for g in grids])
        G = self._assemble(self.surface_chart.at(Xs), axes[-1], tensor=True)
        shp = tuple(len(a) for a in axes)

        def r(A):
            return A.reshape(A.shape[:-2] + shp)

        return ChartGeometry(X=r(G.X), base=r(G.base), g=r(G.g), ginv=r(G.ginv),
                             sqrt_g=r(G.sqrt_g), Gamma=r(G.Gamma), surface=G.surface)

    def X(self, *Y) -> np.ndarray:
        """Physical positions σ + x³N, (d, ...), of points given as one (d, ...) array or as d
        coordinate arrays (``X(x2, x3)`` in the plane)."""
        Y = np.asarray(Y[0], float) if len(Y) == 1 else np.array(np.broadcast_arrays(*Y), float)
        Yf = Y.reshape(self.d, -1)
        s0, s1, _, _ = self.surface.jets(Yf[:self.m])
        return (s0 + Yf[self.m] * unit_normal(s1)).reshape(Y.shape)

    # ------------------------------------------------------------------------ plane helpers
    def frame(self, x2):
        """Plane case: the unit tangent T = ∂₂X̄/ψ̄₂ and the outward normal N at x², each (2, n)."""
        self._plane_only("frame")
        s1 = self.surface.jets(np.atleast_2d(np.asarray(x2, float).ravel()))[1]
        t = s1[:, 0]
        return t / np.sqrt(np.sum(t * t, axis=0)), unit_normal(s1)

    def psi(self, x2, x3):
        """Plane case: ψ̄₂ = √g₂₂ = φ(1 + x³κ) with ∂₂ψ̄₂ = Γ²₂₂ψ̄₂ and ∂₃ψ̄₂ = Γ²₂₃ψ̄₂, each of
        the broadcast shape of (x2, x3)."""
        self._plane_only("psi")
        x2, x3 = np.broadcast_arrays(np.asarray(x2, float), np.asarray(x3, float))
        G = self.at(np.array([x2, x3]))
        psi = np.sqrt(G.g[0, 0])
        return psi, G.Gamma[0, 0, 0] * psi, G.Gamma[0, 0, 1] * psi

    def _plane_only(self, what):
        if self.m != 1:
            raise ValueError(f"FoundationChart.{what} is defined for the plane cross-section only")

    # ------------------------------------------------------------------------ admissibility
    def check(self, n: int | None = None) -> "GeometryReport":
        """Refuse a chart that is not a diffeomorphism on ω̄ × [-L, 0]: σ not regular, not
        convex with the outward normal, or L ≥ 1/κ_max (the inner offset surface reaches a centre
        of curvature). Raises :class:`GeometryError`; returns the report otherwise."""
        X = self.surface_chart.sample_points(n)
        S = self.surface_chart.at(X)
        if not np.all(np.isfinite(S.sqrt_a)) or np.min(S.sqrt_a) <= 0:
            raise GeometryError("the surface is not regular: the tangent vectors of sigma are "
                                "dependent somewhere on the parameter domain")
        kap = S.kappa
        if not np.all(np.isfinite(kap)):
            raise GeometryError("the curvature is not finite in floating point")
        kmin, kmax = float(kap.min()), float(kap.max())
        zero = CURVATURE_RTOL * max(abs(kmax), abs(kmin))
        where = ", ".join(f"{nm} = {v:.4f}" for nm, v in
                          zip(self.surface.names, X[:, int(np.argmin(kap.min(axis=0)))]))
        if self.m == 1 and kmin <= 0:
            raise GeometryError(
                f"the profile is not strictly convex with outward normal (-z', y')/|sigma'|: "
                f"curvature {kmin:.4g} 1/m at {where} rad (need > 0 everywhere)")
        if self.m == 2 and (kmin <= -zero or np.min(S.H) <= 0):
            raise GeometryError(
                f"the surface is not convex with outward normal sigma_1 x sigma_2 / |...|: "
                f"principal curvature {kmin:.4g} 1/m at {where} (need >= 0 everywhere, "
                f"mean curvature > 0; a curvature of magnitude below {CURVATURE_RTOL:g} of "
                f"the largest, {zero:.3g} 1/m here, counts as zero)")
        # √g at x³ = -L: √a Π(1 - Lκ_i) (ψ̄₂ = φ(1 - Lκ) in the plane)
        psi_min = float(np.min(S.sqrt_a * np.prod(1.0 - self.L * kap, axis=0)))
        if self.L * kmax >= 1.0:
            i = int(np.argmax(kap.max(axis=0)))
            at = ", ".join(f"{nm} = {v:.4f}" for nm, v in zip(self.surface.names, X[:, i]))
            raise GeometryError(
                f"the foundation map is not a diffeomorphism: 1 - L kappa = {psi_min:.4g} <= 0 "
                f"at x3 = -L ({at}); the depth L = {self.L:g} m must stay below the smallest "
                f"radius of curvature 1/kappa_max = {1.0 / kmax:.4g} m")
        if not self.surface.convex_once_around:      # an ellipse's map cannot fold over
            check_injective(self)
        return GeometryReport(kappa_min=kmin, kappa_max=kmax, psi_min=psi_min,
                              radius_min=1.0 / kmax)

    def condition_1(self, h: float, tol: float = 0.25, n: int | None = None) -> "ConditionReport":
        """The paper's Condition 1, 0 ≤ h²K < hH ≪ 1, with "≪ 1" read as max hH ≤ tol and K the
        product of the effective principal curvatures (:func:`effective_curvatures`)."""
        h = check_positive("h", h, "m")
        S = self.surface_chart.at(self.surface_chart.sample_points(n))
        # K from the effective curvatures (a curvature below CURVATURE_RTOL of the largest is
        # zero): a nearly developable surface has K = 0, not -1e-9 1/m^2
        K = np.prod(effective_curvatures(S.kappa), axis=0) if self.m == 2 else S.K
        hH, h2K = h * S.H, h * h * K
        # rounding of K is relative to the curvatures squared (|K| <= H²): a developable
        # surface (a cone, K = 0) must not be refused for K = -1e-17
        scale = max(float(np.abs(h2K).max()), float(np.max(hH * hH)), 1e-300)
        holds = bool(np.all(h2K >= -1e-12 * scale) and np.all(h2K < hH))
        # (1 + 1e-12): h·H is rounded, so h = tol / max H itself must not be refused
        return ConditionReport(max_hH=float(hH.max()), min_hH=float(hH.min()), tol=tol,
                               holds=holds, small=bool(hH.max() <= tol * (1 + 1e-12)))


@dataclass(frozen=True)
class GeometryReport:
    kappa_min: float
    kappa_max: float
    psi_min: float
    radius_min: float


@dataclass(frozen=True)
class ConditionReport:
    """Condition 1: ``holds`` is 0 ≤ h²K < hH everywhere; ``small`` is max hH ≤ tol."""

    max_hH: float
    min_hH: float
    tol: float
    holds: bool
    small: bool

    @property
    def ok(self) -> bool:
        return self.holds and self.small


def numerical_chart_twin(X, Y, step: float = 1e-5) -> dict:
    """Generic twin of any map X(Y) -> (d, ...) with Y (d, ...): the metric g_ij = ∂_iX·∂_jX by
    central differences, and Γ^k_ij = ½ g^kl (∂_i g_jl + ∂_j g_li - ∂_l g_ij) by differentiating
    that metric again (step 20·step)."""
    Y = np.asarray(Y, float)
    d = Y.shape[0]

    def metric(Z):
        E = []
        for i in range(d):
            e = np.zeros_like(Z)
            e[i] = step
            E.append((X(Z + e) - X(Z - e)) / (2 * step))
        return np.array([[np.sum(E[i] * E[j], axis=0) for j in range(d)] for i in range(d)])

    g = metric(Y)
    s2 = 20 * step
    dg = []
    for i in range(d):
        e = np.zeros_like(Y)
        e[i] = s2
        dg.append((metric(Y + e) - metric(Y - e)) / (2 * s2))
    gi = stack_inv(g.reshape(d, d, -1)).reshape(g.shape)
    G = np.zeros((d,) + g.shape)
    for k in range(d):
        for i in range(d):
            for j in range(d):
                G[k, i, j] = sum(0.5 * gi[k, l] * (dg[i][j, l] + dg[j][l, i] - dg[l][i, j])
                                 for l in range(d))
    return dict(g=g, Gamma=G)
