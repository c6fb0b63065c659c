"""Plane profile curves σ(x²) = (y, z), x² ∈ [-π/2, π/2] (paper, "A Numerical Example"): the
cross-section of the contact surface of a cylinder, the shell's lower surface; a *closed* profile
(``closed=True``, a garment around the whole limb) is the whole curve, x² ∈ [-π, π) periodic.

The paper's semi-ellipse σ = (a sin x², b cos x²) (:class:`Ellipse`, :func:`Circle`), a curve
given by two formulas (:class:`FormulaProfile`, parsed safely, exact derivatives) or through
points (:class:`SplineProfile`, a quintic spline). A profile supplies σ and its first three
derivatives; everything else (normal, metric, curvature, the foundation chart X̄ = σ + x³N) is
derived by the dimension-general code of :mod:`shellfriction.geometry.surfaces` and
:mod:`shellfriction.geometry.chart`. :func:`ellipse_closed_form` gives the paper's closed forms for the
ellipse (ψ̄₂ = φ + x³ab/φ², the Christoffel symbols, F_II22, H) against which the tests pin that
code, and :func:`valid_b_range` the vertical radii for which the ellipse's foundation map of
depth L is a diffeomorphism.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError, check_positive
from .formula import Expr, parse

HALF_PI = 0.5 * np.pi
#: a spline profile's end parameters within SNAP (rad) of ∓π/2 are taken as the ends
SNAP = 1e-6
#: a closed formula profile must repeat itself at x² = ±π to this accuracy relative to its
#: size, with its first three derivatives (σ ∈ C³ around the turn)
PERIOD_TOL = 1e-9


def x2_bounds(closed: bool = False) -> tuple[float, float]:
    """The parameter interval of x²: (-π/2, π/2) for an open arc (the paper's), (-π, π) for a
    closed turn (periodic)."""
    return (-np.pi, np.pi) if closed else (-HALF_PI, HALF_PI)


# ----------------------------------------------------------------------------------- profiles
class Profile:
    """A smooth plane curve σ(x²) = (y, z), x² ∈ [-π/2, π/2] (``closed``: x² ∈ [-π, π),
    2π-periodic).

    Subclasses implement :meth:`derivatives`, returning σ, σ', σ'', σ''' as arrays of shape
    ``(2, n)`` (components (y, z) first).
    """

    name = "profile"
    closed = False
    #: the foundation over this profile cannot fold over where it is locally a diffeomorphism
    #: (a strictly convex arc turning at most once around: the ellipse and the circle), so the
    #: global check of :mod:`shellfriction.geometry.injectivity` is not needed
    convex_once_around = False

    def derivatives(self, x2):  # pragma: no cover - abstract
        raise NotImplementedError

    def __call__(self, x2):
        return self.derivatives(np.asarray(x2, float))[0]


@dataclass(frozen=True)
class Ellipse(Profile):
    """The paper's semi-ellipse σ = (a sin x², b cos x²); a horizontal, b vertical radius (m);
    ``closed``: the whole ellipse."""

    a: float
    b: float
    closed: bool = False
    name = "ellipse"
    convex_once_around = True

    def __post_init__(self):
        check_positive("a", self.a, "m")
        check_positive("b", self.b, "m")

    def derivatives(self, x2):
        x2 = np.asarray(x2, float)
        s, c = np.sin(x2), np.cos(x2)
        a, b = self.a, self.b
        return (np.array([a * s, b * c]), np.array([a * c, -b * s]),
                np.array([-a * s, -b * c]), np.array([-a * c, b * s]))


def Circle(R: float, closed: bool = False) -> Ellipse:
    """A semicircle of radius R (m) (``closed``: the whole circle): the ellipse with a = b = R."""
    check_positive("R", R, "m")
    return Ellipse(R, R, closed)


class FormulaProfile(Profile):
    """A profile given by two formulas in ``x`` (the angle x², rad), e.g.
    ``FormulaProfile("2*sin(x)", "2*cos(x) + 0.1*cos(x)**3")``.

    The formulas are parsed by :func:`shellfriction.geometry.formula.parse` (a small arithmetic grammar with a
    whitelist of functions; nothing is executed) and the derivatives σ', σ'', σ''' are exact
    (symbolic, :meth:`shellfriction.geometry.formula.Expr.diff`). Raises ParameterError named "profile.y" or
    "profile.z" for a formula outside the grammar, or one that (or whose first three derivatives)
    is not finite and real at the probe points of [-π/2, π/2] or wherever it is evaluated.
    """

    name = "formula"

    def __init__(self, y: str, z: str, closed: bool = False):
        self.y_expr, self.z_expr = str(y), str(z)
        self.closed = bool(closed)
        #: for y and for z: the formula and its first three derivatives (expr.Expr)
        self.formulas = tuple(_with_derivatives(parse(text, ("x",), name=f"profile.{key}"))
                              for key, text in (("y", self.y_expr), ("z", self.z_expr)))
        self.derivatives(np.linspace(*x2_bounds(self.closed), 7))
        if self.closed:
            self._check_period()

    def _check_period(self):
        """Refuse a closed formula that does not repeat itself at x² = ±π with its first three
        derivatives (the shell needs σ ∈ C³ around the turn)."""
        ends = self.derivatives(np.array([-np.pi, np.pi]))
        size = max(float(np.max(np.abs(ends[0]))), 1e-300)
        for k, key in enumerate(("y", "z")):
            jump = max(abs(float(d[k, 1] - d[k, 0])) for d in ends)
            if jump > PERIOD_TOL * size:
                raise ParameterError(f"profile.{key}", getattr(self, f"{key}_expr"),
                                     "a 2*pi-periodic formula for wrap = 'closed'",
                                     f"it or one of its first three derivatives differs by "
                                     f"{jump:.3g} between x = -pi and x = pi")

    def derivatives(self, x2):
        x2 = np.asarray(x2, float)
        return tuple(np.array([self.formulas[0][k](x=x2), self.formulas[1][k](x=x2)])
                     for k in range(4))


def _with_derivatives(f: Expr) -> tuple:
    """(f, df/dx, d2f/dx2, d3f/dx3) of a formula in x."""
    return (f, f.diff("x"), f.diff("x", "x"), f.diff("x", "x", "x"))


class SplineProfile(Profile):
    """A profile through points (y_i, z_i) at parameters x²_i (rad), interpolated by a quintic
    spline (C⁴, so σ''' is continuous as the shell theory needs). ``closed``: the points go once
    around, from x² = -π to below π (a last point at π repeating the first is dropped), and the
    spline is periodic."""

    name = "spline"

    def __init__(self, x2, y, z, closed: bool = False):
        from scipy.interpolate import make_interp_spline

        x2, y, z = (np.asarray(v, float).ravel() for v in (x2, y, z))
        self.closed = bool(closed)
        if not (len(x2) == len(y) == len(z)) or len(x2) < 8:
            raise ParameterError("profile.points", len(x2), "at least 8 points, equal lengths")
        if np.any(np.diff(x2) <= 0):
            raise ParameterError("profile.x2", "not increasing", "strictly increasing x2")
        if self.closed:
            self._spl = _periodic_spline(x2, y, z)
            return
        if x2[0] > -HALF_PI + SNAP or x2[-1] < HALF_PI - SNAP:
            raise ParameterError("profile.x2", (float(x2[0]), float(x2[-1])),
                                 "points covering [-pi/2, pi/2]",
                                 f"end parameters within {SNAP:g} rad of -pi/2 and pi/2 are "
                                 "taken as those ends")
        # ends given to a few digits (-1.570796) are the ends themselves
        if abs(x2[0] + HALF_PI) <= SNAP:
            x2 = x2.copy()
            x2[0] = -HALF_PI
        if abs(x2[-1] - HALF_PI) <= SNAP:
            x2[-1] = HALF_PI
        self._spl = make_interp_spline(x2, np.vstack([y, z]).T, k=5)

    def derivatives(self, x2):
        x2 = np.asarray(x2, float)
        return tuple(np.moveaxis(self._spl(x2, nu=k), -1, 0) for k in range(4))


def _periodic_spline(x2, y, z):
    """The periodic quintic spline of a closed point list (see :class:`SplineProfile`)."""
    from scipy.interpolate import make_interp_spline

    if abs(x2[0] + np.pi) > SNAP or x2[-1] > np.pi + SNAP:
        raise ParameterError("profile.x2", (float(x2[0]), float(x2[-1])),
                             "points from x2 = -pi to below pi for wrap = 'closed'",
                             f"the first parameter within {SNAP:g} rad of -pi; a last point "
                             "at pi must repeat the first")
    if x2[-1] >= np.pi - SNAP:
        if np.hypot(y[-1] - y[0], z[-1] - z[0]) > 1e-9 * max(np.ptp(y), np.ptp(z)):
            raise ParameterError("profile.points", [float(x2[-1]), float(y[-1]), float(z[-1])],
                                 "a last point at x2 = pi equal to the first",
                                 "a closed profile goes once around")
        x2, y, z = x2[:-1], y[:-1], z[:-1]
    if len(x2) < 8:
        raise ParameterError("profile.points", len(x2), "at least 8 distinct points")
    t = np.r_[-np.pi, x2[1:], np.pi]
    P = np.vstack([np.r_[y, y[0]], np.r_[z, z[0]]]).T
    return make_interp_spline(t, P, k=5, bc_type="periodic")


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
