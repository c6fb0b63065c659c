"""Charts of the contact curve σ and of the foundation map X̄ = σ + x³ N (paper, section 2 and
"A Numerical Example").

The problem is a cylinder along E1 (x¹ eliminated, plane strain), so everything lives in the
(E2, E3) plane and in the two curvilinear coordinates (x², x³):

* the profile curve ``σ(x²) = (y(x²), z(x²))``, x² ∈ [-π/2, π/2], is the shell's lower surface
  (the contact curve ω); for the paper's example ``σ = (a sin x², b cos x²)``;
* the outward unit normal is ``N = (-z', y') / φ`` with ``φ = |σ'|``;
* the foundation is ``X̄(x², x³) = σ(x²) + x³ N(x²)`` for x³ ∈ [-L, 0] (x³ a distance in m).

Because N is a unit normal of a plane curve, ∂₂X̄ = (1 + x³ κ) σ' (Weingarten, with the signed
curvature κ > 0 for a convex profile) and ∂₃X̄ = N: the coordinates are orthogonal,

    g₂₂ = ψ̄₂²,  g₃₃ = 1,  g₂₃ = 0,   ψ̄₂ = φ (1 + x³ κ)   (= φ + x³ ab/φ² for the ellipse),

and √g = ψ̄₂ (g₁₁ = 1). Index convention in arrays: axis value 0 is x², 1 is x³.

Every quantity here is computed from σ', σ'', σ''' by closed formulas ("semi-analytic", valid for
any smooth profile); :func:`ellipse_closed_form` gives the paper's closed forms for the ellipse and
:func:`numerical_metric` / :func:`numerical_christoffel` differentiate X̄ numerically: the tests pin
the three together.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .errors import GeometryError, ParameterError, check_positive
from .expr import Expr, parse

HALF_PI = 0.5 * np.pi


# ----------------------------------------------------------------------------------- profiles
class Profile:
    """A smooth plane curve σ(x²) = (y, z), x² ∈ [-π/2, π/2].

    Subclasses implement :meth:`derivatives`, returning σ, σ', σ'', σ''' as arrays of shape
    ``(2, n)`` (components (y, z) first).
    """

    name = "profile"

    def derivatives(self, x2):  # pragma: no cover - abstract
        raise NotImplementedError

    def __call__(self, x2):
        return self.derivatives(np.asarray(x2, float))[0]


@dataclass(frozen=True)
class Ellipse(Profile):
    """The paper's semi-ellipse σ = (a sin x², b cos x²); a horizontal, b vertical radius (m)."""

    a: float
    b: float
    name = "ellipse"

    def __post_init__(self):
        check_positive("a", self.a, "m")
        check_positive("b", self.b, "m")

    def derivatives(self, x2):
        x2 = np.asarray(x2, float)
        s, c = np.sin(x2), np.cos(x2)
        a, b = self.a, self.b
        return (np.array([a * s, b * c]), np.array([a * c, -b * s]),
                np.array([-a * s, -b * c]), np.array([-a * c, b * s]))


def Circle(R: float) -> Ellipse:
    """A semicircle of radius R (m): the ellipse with a = b = R."""
    check_positive("R", R, "m")
    return Ellipse(R, R)


class FormulaProfile(Profile):
    """A profile given by two formulas in ``x`` (the angle x², rad), e.g.
    ``FormulaProfile("2*sin(x)", "2*cos(x) + 0.1*cos(x)**3")``.

    The formulas are parsed by :func:`shellfriction.expr.parse` (a small arithmetic grammar with a
    whitelist of functions; nothing is executed) and the derivatives σ', σ'', σ''' are exact
    (symbolic, :meth:`shellfriction.expr.Expr.diff`). Raises ParameterError named "profile.y" or
    "profile.z" for a formula outside the grammar, or one that (or whose first three derivatives)
    is not finite and real at the probe points of [-π/2, π/2] or wherever it is evaluated.
    """

    name = "formula"

    def __init__(self, y: str, z: str):
        self.y_expr, self.z_expr = str(y), str(z)
        #: for y and for z: the formula and its first three derivatives (expr.Expr)
        self.formulas = tuple(_with_derivatives(parse(text, ("x",), name=f"profile.{key}"))
                              for key, text in (("y", self.y_expr), ("z", self.z_expr)))
        self.derivatives(np.linspace(-HALF_PI, HALF_PI, 7))

    def derivatives(self, x2):
        x2 = np.asarray(x2, float)
        return tuple(np.array([self.formulas[0][k](x=x2), self.formulas[1][k](x=x2)])
                     for k in range(4))


def _with_derivatives(f: Expr) -> tuple:
    """(f, df/dx, d2f/dx2, d3f/dx3) of a formula in x."""
    return (f, f.diff("x"), f.diff("x", "x"), f.diff("x", "x", "x"))


class SplineProfile(Profile):
    """A profile through points (y_i, z_i) at parameters x²_i (rad), interpolated by a quintic
    spline (C⁴, so σ''' is continuous as the shell theory needs)."""

    name = "spline"

    def __init__(self, x2, y, z):
        from scipy.interpolate import make_interp_spline

        x2, y, z = (np.asarray(v, float).ravel() for v in (x2, y, z))
        if not (len(x2) == len(y) == len(z)) or len(x2) < 8:
            raise ParameterError("profile.points", len(x2), "at least 8 points, equal lengths")
        if np.any(np.diff(x2) <= 0):
            raise ParameterError("profile.x2", "not increasing", "strictly increasing x2")
        if x2[0] > -HALF_PI + 1e-12 or x2[-1] < HALF_PI - 1e-12:
            raise ParameterError("profile.x2", (x2[0], x2[-1]), "points covering [-pi/2, pi/2]")
        self._spl = make_interp_spline(x2, np.vstack([y, z]).T, k=5)

    def derivatives(self, x2):
        x2 = np.asarray(x2, float)
        return tuple(np.moveaxis(self._spl(x2, nu=k), -1, 0) for k in range(4))


# ----------------------------------------------------------------------------------- the chart
class FoundationChart:
    """The foundation map X̄ = σ + x³ N over (-π/2, π/2) × (x3_min, x3_max).

    ``x3_min = -L`` for the foundation; the overlying body of Model B uses the same chart on
    (0, h) (the map extends outward without limit for a convex profile).
    """

    def __init__(self, profile: Profile, L: float):
        self.profile = profile
        self.L = check_positive("L", L, "m")

    # --- curve quantities (functions of x² only)
    def curve(self, x2):
        """Return a dict of curve quantities at x²: phi=|σ'|, dphi, kappa (>0 convex), dkappa_phi
        = d(φκ)/dx², N (2, n), T = σ'/φ (2, n)."""
        s, d1, d2, d3 = self.profile.derivatives(np.asarray(x2, float))
        phi = np.hypot(d1[0], d1[1])
        dphi = (d1[0] * d2[0] + d1[1] * d2[1]) / phi
        cross = d1[0] * d2[1] - d1[1] * d2[0]       # y'z'' - z'y''
        dcross = d1[0] * d3[1] - d1[1] * d3[0]
        kappa = -cross / phi**3
        kphi = -cross / phi**2
        dkphi = -dcross / phi**2 + 2.0 * cross * dphi / phi**3
        N = np.array([-d1[1], d1[0]]) / phi
        return dict(sigma=s, phi=phi, dphi=dphi, kappa=kappa, kphi=kphi, dkphi=dkphi, N=N,
                    T=d1 / phi)

    def X(self, x2, x3):
        """Physical position (2, ...) = σ(x²) + x³ N(x²)."""
        x2, x3 = np.broadcast_arrays(np.asarray(x2, float), np.asarray(x3, float))
        c = self.curve(x2.ravel())
        P = c["sigma"] + x3.ravel() * c["N"]
        return P.reshape((2,) + x2.shape)

    def frame(self, x2):
        """Unit tangent T and outward normal N at x², each (2, n): ∂₂X̄ = ψ̄₂ T, ∂₃X̄ = N."""
        c = self.curve(np.asarray(x2, float))
        return c["T"], c["N"]

    def psi(self, x2, x3):
        """ψ̄₂ = φ (1 + x³ κ) (paper: φ + x³ ab/φ² for the ellipse), with ∂₂ψ̄₂ and ∂₃ψ̄₂."""
        x2, x3 = np.broadcast_arrays(np.asarray(x2, float), np.asarray(x3, float))
        c = self.curve(x2.ravel())
        x3r = x3.ravel()
        psi = c["phi"] + x3r * c["kphi"]
        d2 = c["dphi"] + x3r * c["dkphi"]
        d3 = c["kphi"]
        shp = x2.shape
        return psi.reshape(shp), d2.reshape(shp), np.broadcast_to(d3, x3r.shape).reshape(shp)

    def metric(self, x2, x3):
        """Covariant metric g_ij, shape (2, 2, ...) over (x², x³)."""
        psi, _, _ = self.psi(x2, x3)
        g = np.zeros((2, 2) + psi.shape)
        g[0, 0] = psi**2
        g[1, 1] = 1.0
        return g

    def metric_inverse(self, x2, x3):
        """Contravariant metric g^ij, shape (2, 2, ...)."""
        psi, _, _ = self.psi(x2, x3)
        gi = np.zeros((2, 2) + psi.shape)
        gi[0, 0] = psi**-2
        gi[1, 1] = 1.0
        return gi

    def sqrt_g(self, x2, x3):
        """√g = ψ̄₂ (the area element of the cross-section is √g dx² dx³)."""
        return self.psi(x2, x3)[0]

    def christoffel(self, x2, x3):
        """Γ̄^k_ij, shape (2, 2, 2, ...) indexed [k, i, j]:
        Γ²₂₂ = ∂₂ψ̄/ψ̄, Γ²₂₃ = Γ²₃₂ = ∂₃ψ̄/ψ̄, Γ³₂₂ = -ψ̄ ∂₃ψ̄, all others 0."""
        psi, d2, d3 = self.psi(x2, x3)
        G = np.zeros((2, 2, 2) + psi.shape)
        G[0, 0, 0] = d2 / psi
        G[0, 0, 1] = G[0, 1, 0] = d3 / psi
        G[1, 0, 0] = -psi * d3
        return G

    # --- the contact surface ω (x³ = 0)
    def shell(self, x2):
        """Surface quantities of σ at x² (the cylinder's x¹ direction has unit metric, zero
        curvature): F_I22 = φ², F_II22 = N·σ'' = -κ φ², the mixed F_II²₂ = -κ, the surface
        Christoffel Γ²₂₂ = φ'/φ, ∇₂F_II22 = ∂₂F_II22 - 2Γ²₂₂F_II22, mean curvature
        H = -½F_II^α_α = κ/2, Gaussian curvature K = 0."""
        c = self.curve(np.asarray(x2, float))
        phi, dphi, kphi, dkphi = c["phi"], c["dphi"], c["kphi"], c["dkphi"]
        FII = -kphi * phi                       # -κ φ²
        dFII = -(dkphi * phi + kphi * dphi)
        G222 = dphi / phi
        return dict(phi=phi, dphi=dphi, FI=phi**2, FII=FII, FII_mixed=-c["kappa"],
                    Gamma=G222, nabla_FII=dFII - 2.0 * G222 * FII,
                    H=0.5 * c["kappa"], K=np.zeros_like(phi), kappa=c["kappa"])

    # --- admissibility
    def check(self, n: int = 2001) -> "GeometryReport":
        """Refuse a chart that is not a diffeomorphism on [-π/2, π/2] × [-L, 0].

        Raises :class:`GeometryError` if the profile is not regular, not convex (κ ≤ 0 with the
        outward normal (-z', y')/φ), or if ψ̄₂ ≤ 0 somewhere (the inner offset curve x³ = -L reaches
        the centres of curvature: L κ ≥ 1). Returns the report otherwise.
        """
        x2 = _sample_x2(n)
        c = self.curve(x2)
        if not np.all(np.isfinite(c["phi"])) or np.min(c["phi"]) <= 0:
            raise GeometryError("the profile is not regular: |σ'| vanishes on [-π/2, π/2]")
        kmin, kmax = float(c["kappa"].min()), float(c["kappa"].max())
        if kmin <= 0:
            i = int(np.argmin(c["kappa"]))
            raise GeometryError(
                f"the profile is not strictly convex with outward normal (-z', y')/|σ'|: "
                f"curvature {kmin:.4g} 1/m at x2 = {x2[i]:.4f} rad (need > 0 everywhere)")
        psi_min = float(np.min(c["phi"] * (1.0 - self.L * c["kappa"])))
        if self.L * kmax >= 1.0:
            i = int(np.argmax(c["kappa"]))
            raise GeometryError(
                f"the foundation map is not a diffeomorphism: psi_bar_2 = {psi_min:.4g} <= 0 at "
                f"x3 = -L (x2 = {x2[i]:.4f} rad); the depth L = {self.L:g} m must stay below the "
                f"smallest radius of curvature 1/kappa_max = {1.0 / kmax:.4g} m")
        return GeometryReport(kappa_min=kmin, kappa_max=kmax, psi_min=psi_min,
                              radius_min=1.0 / kmax)

    def condition_1(self, h: float, tol: float = 0.25, n: int = 2001) -> "ConditionReport":
        """The paper's Condition 1, 0 ≤ h²K < hH ≪ 1, with "≪ 1" read as max hH ≤ tol."""
        h = check_positive("h", h, "m")
        s = self.shell(_sample_x2(n))
        hH = h * s["H"]
        h2K = h * h * s["K"]
        holds = bool(np.all(h2K >= 0) and np.all(h2K < hH))
        # (1 + 1e-12): h·κ/2 is rounded, so h = tol / max H itself must not be refused
        return ConditionReport(max_hH=float(hH.max()), min_hH=float(hH.min()), tol=tol,
                               holds=holds, small=bool(hH.max() <= tol * (1 + 1e-12)))


def _sample_x2(n: int) -> np.ndarray:
    """n uniform samples of [-π/2, π/2] plus the exact points -π/2, 0, π/2 (where the ellipse
    has its curvature extremes), whatever the parity of n."""
    return np.union1d(np.linspace(-HALF_PI, HALF_PI, int(n)), [-HALF_PI, 0.0, HALF_PI])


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


def valid_b_range(a: float, L: float) -> tuple[float, float]:
    """Open interval of vertical radii b for which the ellipse foundation map of depth L is a
    diffeomorphism: the curvature extremes b/a² (at x² = 0) and a/b² (at x² = ±π/2) must stay
    below 1/L, i.e. √(aL) < b < a²/L (empty if a < L)."""
    a = check_positive("a", a, "m")
    L = check_positive("L", L, "m")
    return float(np.sqrt(a * L)), float(a * a / L)


# ----------------------------------------------------------------- closed forms and twins
def ellipse_closed_form(a: float, b: float, x2, x3) -> dict:
    """The paper's closed forms for the ellipse: φ, ψ̄₂ = φ + x³ab/φ², and the Christoffel
    symbols Γ²₂₂, Γ²₂₃, Γ³₂₂, the second fundamental form F_II22 = -ab/φ, H = ab/(2φ³)."""
    x2, x3 = np.broadcast_arrays(np.asarray(x2, float), np.asarray(x3, float))
    s, c = np.sin(x2), np.cos(x2)
    phi = np.sqrt(b * b * s * s + a * a * c * c)
    dphi = (b * b - a * a) * s * c / phi
    psi = phi + x3 * a * b / phi**2
    dpsi2 = dphi - 2.0 * x3 * a * b * dphi / phi**3
    dpsi3 = a * b / phi**2
    return dict(phi=phi, psi=psi, G222=dpsi2 / psi, G223=dpsi3 / psi, G322=-psi * dpsi3,
                FII=-a * b / phi, H=0.5 * a * b / phi**3)


def numerical_metric(X: Callable, x2, x3, step: float = 1e-5):
    """Generic twin: g_ij = ∂_iX̄·∂_jX̄ by central differences of any map X(x2, x3) -> (2, ...)."""
    e2 = (X(x2 + step, x3) - X(x2 - step, x3)) / (2 * step)
    e3 = (X(x2, x3 + step) - X(x2, x3 - step)) / (2 * step)
    E = [e2, e3]
    g = np.array([[np.sum(E[i] * E[j], axis=0) for j in range(2)] for i in range(2)])
    return g


def numerical_christoffel(X: Callable, x2, x3, step: float = 1e-4):
    """Generic twin: Γ^k_ij = ½ g^kl (∂_i g_jl + ∂_j g_li - ∂_l g_ij) with g from
    :func:`numerical_metric` and its derivatives by central differences."""
    g = numerical_metric(X, x2, x3)
    dg = [(numerical_metric(X, x2 + step, x3) - numerical_metric(X, x2 - step, x3)) / (2 * step),
          (numerical_metric(X, x2, x3 + step) - numerical_metric(X, x2, x3 - step)) / (2 * step)]
    gi = np.linalg.inv(np.moveaxis(g, (0, 1), (-2, -1)))
    gi = np.moveaxis(gi, (-2, -1), (0, 1))
    G = np.zeros((2, 2, 2) + np.shape(g)[2:])
    for k in range(2):
        for i in range(2):
            for j in range(2):
                G[k, i, j] = sum(0.5 * gi[k, l] * (dg[i][j, l] + dg[j][l, i] - dg[l][i, j])
                                 for l in range(2))
    return G
