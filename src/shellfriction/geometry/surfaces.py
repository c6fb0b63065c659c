"""The contact surface σ: ω → Eᵈ and its differential geometry, in any dimension (paper,
section 2: "Let σ ∈ C³(ω̄; E³) be an injective immersion").

One code path for the paper's two settings:

* ``m = 1``, ``d = 2``: the cross-section of a cylinder (the paper's numerical example). The
  single surface coordinate is x² ∈ [-π/2, π/2]; σ(x²) = (y, z) is a plane curve, the cylinder's
  axial direction x¹ is eliminated (plane strain). The unit normal is N = (-z', y')/|σ'|.
* ``m = 2``, ``d = 3``: a surface σ(x¹, x²) = (x, y, z) over ω = (-ℓ/2, ℓ/2) × (-π/2, π/2) with
  N = (σ₁ × σ₂)/|σ₁ × σ₂|.

A *closed* surface (``closed``: a tube around the whole limb, a garment) has x² ∈ [-π, π)
periodic (:attr:`Surface.periodic`); the formulas are the same.

Either way N must be the outward normal of a convex body: the second fundamental form
b_αβ = N·∂_αβσ (the paper's F_[II]) is then negative semi-definite, e.g. b₂₂ = -κφ² on a plane
curve of curvature κ > 0 and speed φ = |σ'|, and the mean curvature H = -½ b^α_α is positive.

Array layout (stated once): points are ``(m, n)`` arrays (x^α first); a vector field is
``(d, n)``; tensors carry their surface indices first in the order they are written, e.g.
``a[α, β, n]``, ``Gamma[γ, α, β, n]`` for Γ^γ_αβ, ``nabla_b[α, β, γ, n]`` for ∇_α b_βγ.

A :class:`Surface` only supplies σ and its partial derivatives up to order 3 (:meth:`Surface.jets`);
:class:`SurfaceChart` derives everything else by the same formulas for every surface, and
:func:`numerical_surface_twin` recomputes the first and second fundamental forms, the Christoffel
symbols and the curvatures from σ alone by finite differences (the tests pin them together).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..errors import ParameterError, check_positive
from .formula import parse
from .profiles import PERIOD_TOL, Profile, x2_bounds


# ====================================================================================== surfaces
class Surface:
    """A parametrised surface σ over the box ω = Π [lo_α, hi_α] of its m parameters.

    Subclasses set ``m``, ``names`` (the parameters' names, e.g. ``("x1", "x2")``) and ``bounds``
    and implement :meth:`jets`."""

    m: int = 2
    names: tuple = ("x1", "x2")
    kind: str = "surface"
    #: see :attr:`Profile.convex_once_around`: True where folding is impossible by construction
    convex_once_around = False

    @property
    def d(self) -> int:
        """Dimension of the ambient Euclidean space (m + 1)."""
        return self.m + 1

    @property
    def closed(self) -> bool:
        """True where x² goes once around (a tube): x² ∈ [-π, π), periodic."""
        return False

    @property
    def periodic(self) -> tuple:
        """Per parameter, whether it is periodic (only x², the last, of a closed surface)."""
        return (False,) * (self.m - 1) + (self.closed,)

    @property
    def bounds(self) -> tuple:  # pragma: no cover - abstract
        raise NotImplementedError

    def jets(self, X) -> tuple:
        """σ and its partial derivatives at the points X (m, n):
        ``(σ (d, n), ∂σ (d, m, n), ∂²σ (d, m, m, n), ∂³σ (d, m, m, m, n))``, symmetric in the
        derivative indices."""
        raise NotImplementedError  # pragma: no cover - abstract

    def __call__(self, X) -> np.ndarray:
        return self.jets(np.atleast_2d(np.asarray(X, float)))[0]


@dataclass(frozen=True, eq=False)
class CrossSection(Surface):
    """A plane profile curve σ(x²) = (y, z) (m = 1, d = 2), the cross-section of a cylinder."""

    profile: Profile
    m = 1
    names = ("x2",)
    kind = "cross-section"

    @property
    def closed(self) -> bool:
        return self.profile.closed

    @property
    def convex_once_around(self) -> bool:
        return self.profile.convex_once_around

    @property
    def bounds(self):
        return (x2_bounds(self.closed),)

    def jets(self, X):
        X = np.atleast_2d(np.asarray(X, float))
        s, d1, d2, d3 = self.profile.derivatives(X[0])
        return s, d1[:, None], d2[:, None, None], d3[:, None, None, None]


@dataclass(frozen=True, eq=False)
class Extruded(Surface):
    """A cylinder along x: σ(x¹, x²) = (x¹, y(x²), z(x²)) for a profile (y, z), x¹ ∈
    [-ℓ/2, ℓ/2]. With the paper's ellipse it is the ``elliptic-cylinder`` surface; its
    plane-strain cross-section is :class:`CrossSection` of the same profile."""

    profile: Profile
    length: float
    kind = "cylinder"

    @property
    def convex_once_around(self) -> bool:
        """A straight extrusion folds over only where its profile does."""
        return self.profile.convex_once_around

    def __post_init__(self):
        check_positive("length", self.length, "m")

    @property
    def closed(self) -> bool:
        return self.profile.closed

    @property
    def bounds(self):
        return ((-0.5 * self.length, 0.5 * self.length), x2_bounds(self.closed))

    def jets(self, X):
        X = np.atleast_2d(np.asarray(X, float))
        n = X.shape[1]
        prof = self.profile.derivatives(X[1])
        out = [np.zeros((3,) + (2,) * k + (n,)) for k in range(4)]
        out[0][0] = X[0]
        out[0][1:] = prof[0]
        out[1][0, 0] = 1.0
        for k in range(1, 4):
            out[k][(slice(1, 3),) + (1,) * k] = prof[k]
        return tuple(out)


@dataclass(frozen=True, eq=False)
class Limb(Surface):
    """A tapering, bulging elliptic cylinder (a forearm, a leg):
    σ(x¹, x²) = (x¹, α(x¹) sin x², β(x¹) cos x²) with the cross-section's semi-axes

        α(x¹) = A(x¹) (1 + bulge (1 - (2x¹/ℓ)²)),  A linear from a at x¹ = -ℓ/2 to a_end at +ℓ/2,

    and β the same with b, b_end. ``bulge = 0``, ``a_end = a``, ``b_end = b`` is the paper's
    elliptic cylinder. Doubly curved (K > 0) where bulge > 0."""

    a: float
    b: float
    length: float
    a_end: float | None = None
    b_end: float | None = None
    bulge: float = 0.0
    closed: bool = False          # x² once around (a tube), periodic; shadows Surface.closed
    kind = "limb"

    def __post_init__(self):
        for k in ("a", "b", "length"):
            check_positive(k, getattr(self, k), "m")
        object.__setattr__(self, "a_end", self.a if self.a_end is None else self.a_end)
        object.__setattr__(self, "b_end", self.b if self.b_end is None else self.b_end)
        check_positive("a_end", self.a_end, "m")
        check_positive("b_end", self.b_end, "m")
        if not (np.isfinite(self.bulge) and self.bulge > -1.0):
            raise ParameterError("bulge", self.bulge, "(-1, inf)")

    @property
    def bounds(self):
        return ((-0.5 * self.length, 0.5 * self.length), x2_bounds(self.closed))

    def _axis(self, v0, v1) -> np.polynomial.Polynomial:
        P = np.polynomial.Polynomial
        ell = self.length
        A = P([0.5 * (v0 + v1), (v1 - v0) / ell])                  # linear in x¹
        s = P([1.0 + self.bulge, 0.0, -4.0 * self.bulge / ell**2])  # 1 + bulge (1 - (2x/ℓ)²)
        return A * s

    @cached_property
    def _polys(self):
        return self._axis(self.a, self.a_end), self._axis(self.b, self.b_end)

    def jets(self, X):
        X = np.atleast_2d(np.asarray(X, float))
        x1, x2 = X
        n = x1.size
        al, be = self._polys
        A = [al.deriv(k)(x1) if k else al(x1) for k in range(4)]
        B = [be.deriv(k)(x1) if k else be(x1) for k in range(4)]
        # the j-th x² derivative of (sin, cos): sin^(j), cos^(j)
        S = [np.sin(x2), np.cos(x2), -np.sin(x2), -np.cos(x2)]
        C = [np.cos(x2), -np.sin(x2), -np.cos(x2), np.sin(x2)]
        out = [np.zeros((3,) + (2,) * k + (n,)) for k in range(4)]
        out[0][0] = x1
        out[1][0, 0] = 1.0
        for k in range(4):
            for idx in np.ndindex(*(2,) * k):
                i = idx.count(0)                 # number of x¹ derivatives
                j = k - i                        # number of x² derivatives
                out[k][(1,) + idx] = A[i] * S[j]
                out[k][(2,) + idx] = B[i] * C[j]
        return tuple(out)


class FormulaSurface(Surface):
    """A surface given by three formulas in x1 (m) and x2 (rad) for its Cartesian components,
    e.g. ``FormulaSurface("x1", "2*sin(x2)", "2.5*cos(x2)", length=4)`` (the elliptic
    cylinder), over x¹ ∈ [-ℓ/2, ℓ/2], x² ∈ [-π/2, π/2] (``closed``: x² ∈ [-π, π), the formulas
    2π-periodic in x2). The formulas are parsed by :func:`shellfriction.geometry.formula.parse`
    (nothing is executed) and every derivative up to order 3 is exact (symbolic). Errors name
    "surface_x", "surface_y" or "surface_z"."""

    kind = "formula"

    def __init__(self, x: str, y: str, z: str, length: float, closed: bool = False):
        self.length = check_positive("length", length, "m")
        self._closed = bool(closed)
        self.texts = (str(x), str(y), str(z))
        f = [parse(t, ("x1", "x2"), name=f"surface_{k}") for t, k in zip(self.texts, "xyz")]
        # derivatives by multi-index (sorted tuples of variable names), built once
        self._d = {(): f}
        for k in range(1, 4):
            for idx in itertools.combinations_with_replacement(("x1", "x2"), k):
                prev = self._d[idx[:-1]]
                self._d[idx] = [e.diff(idx[-1]) for e in prev]
        lo, hi = x2_bounds(self._closed)
        self.jets(np.array([[-0.5 * self.length, 0.0, 0.5 * self.length], [lo, 0.0, hi]]))
        if self._closed:
            self._check_period()

    def _check_period(self):
        """Refuse formulas that do not repeat themselves at x² = ±π (with their first three
        derivatives) along the whole tube."""
        x1 = np.linspace(-0.5 * self.length, 0.5 * self.length, 9)
        ends = [self.jets(np.array([x1, np.full_like(x1, v)])) for v in (-np.pi, np.pi)]
        size = max(float(np.max(np.abs(ends[0][0]))), 1e-300)
        for c, key in enumerate("xyz"):
            jump = max(float(np.max(np.abs(a[c] - b[c]))) for a, b in zip(*ends))
            if jump > PERIOD_TOL * size:
                raise ParameterError(f"surface_{key}", self.texts[c], "a formula 2*pi-periodic "
                                     "in x2 for wrap = 'closed'", f"it or one of its first "
                                     f"three derivatives differs by {jump:.3g} between x2 = -pi "
                                     "and x2 = pi")

    @property
    def closed(self) -> bool:
        return self._closed

    @property
    def bounds(self):
        return ((-0.5 * self.length, 0.5 * self.length), x2_bounds(self._closed))

    def jets(self, X):
        X = np.atleast_2d(np.asarray(X, float))
        n = X.shape[1]
        env = dict(x1=X[0], x2=X[1])
        out = [np.zeros((3,) + (2,) * k + (n,)) for k in range(4)]
        for k in range(4):
            for idx in itertools.product((0, 1), repeat=k):
                key = tuple(sorted(("x1", "x2")[i] for i in idx))
                for c, e in enumerate(self._d[key]):
                    out[k][(c,) + idx] = e(**env)
        return tuple(out)


# ================================================================================ the geometry
@dataclass
class SurfaceGeometry:
    """Differential geometry of σ at n points (see the module docstring for the layout).

    sigma, dsig, ddsig, dddsig: σ and its partial derivatives; a, ainv, sqrt_a: first
    fundamental form F_[I] = a_αβ, its inverse a^αβ and √det a; N, dN (∂_αN), ddN (∂_αβN): the
    unit normal and its derivatives; b: the second fundamental form b_αβ = N·∂_αβσ; b_mixed:
    b_α^β = b_αγ a^γβ (index order [α, β]); db: ∂_γ b_αβ as [γ, α, β]; Gamma: Γ^γ_αβ as
    [γ, α, β]; nabla_b: ∇_α b_βγ = ∂_α b_βγ - Γ^δ_αβ b_δγ - Γ^δ_αγ b_βδ as [α, β, γ]; kappa:
    principal curvatures (m, n), ascending, positive where convex; H = -½ b^α_α; K: the Gaussian
    curvature (det b^α_β for m = 2; 0 for the cylinder over a plane curve, m = 1)."""

    X: np.ndarray
    sigma: np.ndarray
    dsig: np.ndarray
    ddsig: np.ndarray
    dddsig: np.ndarray
    a: np.ndarray
    ainv: np.ndarray
    sqrt_a: np.ndarray
    N: np.ndarray
    dN: np.ndarray
    ddN: np.ndarray
    b: np.ndarray
    b_mixed: np.ndarray
    db: np.ndarray
    Gamma: np.ndarray
    nabla_b: np.ndarray
    kappa: np.ndarray
    H: np.ndarray
    K: np.ndarray


def stack_inv(M):
    """Inverse of a stack of small matrices M[i, j, n]: the adjugate over the determinant for
    1 x 1 to 3 x 3 (elementwise over the stack, several times faster than a batched LU),
    numpy.linalg.inv for larger ones or where a determinant vanishes (which then raises)."""
    k = M.shape[0]
    det = stack_det(M) if k <= 3 else None
    if det is None or not np.all(det != 0):
        return np.moveaxis(np.linalg.inv(np.moveaxis(M, -1, 0)), 0, -1)
    if k == 1:
        return 1.0 / M
    if k == 2:
        return np.array([[M[1, 1], -M[0, 1]], [-M[1, 0], M[0, 0]]]) / det
    adj = np.empty_like(M)
    for i in range(3):
        for j in range(3):                 # adj[j, i] = cofactor (i, j)
            r, c = [(i + 1) % 3, (i + 2) % 3], [(j + 1) % 3, (j + 2) % 3]
            adj[j, i] = M[r[0], c[0]] * M[r[1], c[1]] - M[r[0], c[1]] * M[r[1], c[0]]
    return adj / det


def stack_det(M):
    """Determinant of a stack of small matrices M[i, j, n] (shape (n,)): by the explicit
    formula for 1 x 1 to 3 x 3, numpy.linalg.det for larger ones."""
    k = M.shape[0]
    if k == 1:
        return M[0, 0].copy()
    if k == 2:
        return M[0, 0] * M[1, 1] - M[0, 1] * M[1, 0]
    if k == 3:
        return (M[0, 0] * (M[1, 1] * M[2, 2] - M[1, 2] * M[2, 1])
                - M[0, 1] * (M[1, 0] * M[2, 2] - M[1, 2] * M[2, 0])
                + M[0, 2] * (M[1, 0] * M[2, 1] - M[1, 1] * M[2, 0]))
    return np.linalg.det(np.moveaxis(M, -1, 0))


def unit_normal(dsig) -> np.ndarray:
    """N from the tangent vectors ∂_ασ (d, m, n): (-z', y')/|σ'| for m = 1, the normalised
    σ₁ × σ₂ for m = 2."""
    d, m = dsig.shape[:2]
    if m == 1:
        t = dsig[:, 0]
        n = np.array([-t[1], t[0]])
    elif m == 2:
        n = np.cross(dsig[:, 0], dsig[:, 1], axis=0)
    else:  # pragma: no cover - guarded by the surfaces
        raise ValueError(f"surfaces of dimension 1 or 2 only, not {m}")
    return n / np.sqrt(np.sum(n * n, axis=0))


class SurfaceChart:
    """The geometry of a :class:`Surface` (see :class:`SurfaceGeometry`)."""

    def __init__(self, surface: Surface):
        self.surface = surface
        self.m = surface.m
        self.d = surface.d

    def at(self, X) -> SurfaceGeometry:
        """The geometry at the points X (m, n)."""
        X = np.atleast_2d(np.asarray(X, float))
        s0, s1, s2, s3 = self.surface.jets(X)
        ein = np.einsum
        a = ein("iAn,iBn->ABn", s1, s1)
        ainv = stack_inv(a)
        sqrt_a = np.sqrt(stack_det(a))
        N = unit_normal(s1)
        b = ein("in,iABn->ABn", N, s2)
        bm = ein("ACn,CBn->ABn", b, ainv)                       # b_α^β
        dN = -ein("ACn,iCn->iAn", bm, s1)                        # Weingarten: ∂_αN = -b_α^γ ∂_γσ
        db = ein("iGn,iABn->GABn", dN, s2) + ein("in,iABGn->GABn", N, s3)
        # Γ^γ_αβ = a^γδ ∂_δσ · ∂_αβσ
        Gamma = ein("GDn,iDn,iABn->GABn", ainv, s1, s2)
        # ∂_β a_εζ, ∂_β a^δγ, ∂_β b_α^γ, then ∂_αβN = -(∂_β b_α^γ) ∂_γσ - b_α^γ ∂_γβσ
        da = ein("iEBn,iZn->BEZn", s2, s1) + ein("iEn,iZBn->BEZn", s1, s2)
        dainv = -ein("DEn,BEZn,ZGn->BDGn", ainv, da, ainv)
        dbm = ein("BADn,DGn->BAGn", db, ainv) + ein("ADn,BDGn->BAGn", b, dainv)   # [β, α, γ]
        ddN = -(ein("BAGn,iGn->iABn", dbm, s1) + ein("AGn,iGBn->iABn", bm, s2))
        nab = (db                                                       # ∂_α b_βγ as [α, β, γ]
               - ein("DABn,DGn->ABGn", Gamma, b) - ein("DAGn,BDn->ABGn", Gamma, b))
        kappa = np.sort(-np.linalg.eigvals(np.moveaxis(bm, -1, 0)).real, axis=-1).T
        H = -0.5 * ein("AAn->n", bm)
        K = stack_det(bm) if self.m == 2 else np.zeros_like(H)
        return SurfaceGeometry(X=X, sigma=s0, dsig=s1, ddsig=s2, dddsig=s3, a=a, ainv=ainv,
                               sqrt_a=sqrt_a, N=N, dN=dN, ddN=ddN, b=b, b_mixed=bm, db=db,
                               Gamma=Gamma, nabla_b=nab, kappa=np.atleast_2d(kappa), H=H, K=K)

    def sample_points(self, n: int | None = None) -> np.ndarray:
        """Points covering ω̄ for the admissibility checks: n per direction (default 2001 along
        a plane curve, 201 on a surface), the box's corners, edges' midpoints and centre
        included exactly."""
        k = (2001 if self.m == 1 else 201) if n is None else int(n)
        axes = []
        for lo, hi in self.surface.bounds:
            axes.append(np.union1d(np.linspace(lo, hi, k), [lo, 0.5 * (lo + hi), hi]))
        return np.array([g.ravel() for g in np.meshgrid(*axes, indexing="ij")])


def section_length(surface: Surface, x1=(0.0,), n: int = 2049) -> np.ndarray:
    """The length ∫ |∂₂σ| dx² of the profile along x² at cross-sections x¹.

    Parameters
    ----------
    surface : Surface
        Open (the arc's length) or closed (the circumference).
    x1 : array_like
        The cross-sections (m; ignored for a plane profile, m = 1: one value per entry).
    n : int
        Points of the trapezoid rule (spectrally accurate around a closed turn).

    Returns
    -------
    ndarray
        The lengths (m), of the shape of ``x1``.
    """
    x1 = np.atleast_1d(np.asarray(x1, float))
    x2 = np.linspace(*surface.bounds[-1], n)
    chart = SurfaceChart(surface)
    out = np.empty(x1.size)
    for i, v in enumerate(np.unique(x1)):
        X = x2[None] if surface.m == 1 else np.array([np.full(n, v), x2])
        speed = np.sqrt(chart.at(X).a[-1, -1])
        out[x1.ravel() == v] = np.trapezoid(speed, x2)
    return out.reshape(x1.shape)


# ========================================================================= the numerical twin
def numerical_surface_twin(surface: Surface, X, step: float = 1e-4) -> dict:
    """The first and second fundamental forms, Γ^γ_αβ, H and K at X (m, n) from σ alone, by
    central differences (σ evaluated through :meth:`Surface.__call__` only): ∂_ασ with step s,
    ∂_αβσ by second differences, N from the numerical tangents, Γ^γ_αβ = a^γδ ∂_δσ·∂_αβσ."""
    X = np.atleast_2d(np.asarray(X, float))
    m = X.shape[0]
    E = np.eye(m)[:, :, None] * step

    def sig(Y):
        return surface(Y)

    d1 = np.stack([(sig(X + E[a]) - sig(X - E[a])) / (2 * step) for a in range(m)], axis=1)
    d2 = np.empty(d1.shape[:2] + (m,) + d1.shape[2:])
    for a in range(m):
        for b in range(m):
            d2[:, a, b] = (sig(X + E[a] + E[b]) - sig(X + E[a] - E[b]) - sig(X - E[a] + E[b])
                           + sig(X - E[a] - E[b])) / (4 * step * step)
    a_ = np.einsum("iAn,iBn->ABn", d1, d1)
    ai = stack_inv(a_)
    N = unit_normal(d1)
    b_ = np.einsum("in,iABn->ABn", N, d2)
    bm = np.einsum("ACn,CBn->ABn", b_, ai)
    return dict(a=a_, b=b_, N=N, Gamma=np.einsum("GDn,iDn,iABn->GABn", ai, d1, d2),
                H=-0.5 * np.einsum("AAn->n", bm),
                K=stack_det(bm) if m == 2 else np.zeros(X.shape[1]))
