"""Manufactured solutions, derived independently with sympy.

The exact field is given in the paper's curvilinear components (u², u³)(x², x³). Everything else
is derived here from first principles, not from the package's formulas:

* the foundation's loads from *Cartesian* plane-strain elasticity: U = u² ∂₂X̄ + u³ N, the
  Cartesian gradient through the inverse Jacobian of X̄, f = -div σ, and the tractions σ·n on the
  top (n = N) and the sides (n = ±∂₂X̄/|∂₂X̄|);
* the shell's loads from Ciarlet's formulas for Koiter's linear shell (ε₂₂ = ∇₂u₂ - b₂₂u³,
  ρ₂₂ = ∇₂∇₂u³ - b₂γb₂^γ u³ + 2b₂₂∇₂u² + (∇₂b₂₂)u², metric a₂₂ = σ'·σ') by the Euler–Lagrange
  equations and the end terms of the energy ∫ ½Λ(h e² + ⅓h³ r²) √a₂₂ dx².

The package's discrete problem with these loads must reproduce the exact field at second order.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import sympy as S

x, t = S.symbols("x2 x3", real=True)


def exact_field(L):
    """A smooth, non-symmetric field vanishing on x³ = -L with ∂₂u³(±π/2, 0) = 0 (L < 0 gives a
    field vanishing on the line x³ = |L| above the contact curve, for the overlying body)."""
    u2 = (t + L) * (S.Rational(1, 5) + S.Rational(3, 10) * S.sin(x) + S.cos(x) / 10) * (1 + t / 3)
    u3 = (t + L) * (S.Rational(1, 2) + S.Rational(3, 10) * S.cos(2 * x)
                    + S.Rational(1, 5) * S.sin(x) ** 3) * (1 - t / 4)
    return u2 * 1e-3, u3 * 1e-3


def _geometry(a, b):
    sig = S.Matrix([a * S.sin(x), b * S.cos(x)])
    d1 = sig.diff(x)
    phi = S.sqrt(d1.dot(d1))
    N = S.Matrix([-d1[1], d1[0]]) / phi
    return sig, d1, phi, N


@lru_cache(maxsize=None)
def foundation_loads(a, b, L, lam, mu):
    """Callables (of x2, x3 arrays) for the Cartesian body force and the boundary tractions."""
    u2, u3 = exact_field(L)
    sig, d1, phi, N = _geometry(a, b)
    X = sig + t * N
    J = X.jacobian([x, t])                       # ∂(y, z)/∂(x2, x3)
    U = u2 * X.diff(x) + u3 * N                  # Cartesian displacement
    det = J[0, 0] * J[1, 1] - J[0, 1] * J[1, 0]
    Jinv = S.Matrix([[J[1, 1], -J[0, 1]], [-J[1, 0], J[0, 0]]]) / det   # (sympy's inv() can
    # pick a complex branch of the square roots here)
    gradU = U.jacobian([x, t]) * Jinv            # ∂U_i/∂y_j
    eps = (gradU + gradU.T) / 2
    sigma = lam * eps.trace() * S.eye(2) + 2 * mu * eps
    divs = S.Matrix([sum((sigma[i, j].diff(x) * Jinv[0, j] + sigma[i, j].diff(t) * Jinv[1, j])
                         for j in range(2)) for i in range(2)])
    T = X.diff(x) / S.sqrt(X.diff(x).dot(X.diff(x)))
    f = -divs
    top = sigma * N
    side = sigma * T                             # traction for outward normal +T
    lf = S.lambdify((x, t), list(f), "numpy", cse=True)
    lt = S.lambdify((x, t), list(top), "numpy", cse=True)
    ls = S.lambdify((x, t), list(side), "numpy", cse=True)
    lu = S.lambdify((x, t), [u2, u3], "numpy")
    lU = S.lambdify((x, t), list(U), "numpy")

    def vec(fn):
        return lambda X2, X3: np.array([np.broadcast_to(c, np.shape(X2)) for c in fn(X2, X3)],
                                       float)

    return dict(f=vec(lf), top=vec(lt), bottom=lambda X2, X3: -vec(lt)(X2, X3), right=vec(ls),
                left=lambda X2, X3: -vec(ls)(X2, X3), u=vec(lu), U=vec(lU))


@lru_cache(maxsize=None)
def shell_loads(a, b, L, Lambda, h):
    """Line loads (per unit x²) on (u², u³) of the contact row and the end forces of the shell
    energy for the exact field, from Ciarlet's strains and the Euler–Lagrange equations."""
    u2f, u3f = exact_field(L)
    u2f, u3f = u2f.subs(t, 0), u3f.subs(t, 0)
    sig, d1, phi, N = _geometry(a, b)
    a22 = d1.dot(d1)
    Gam = a22.diff(x) / (2 * a22)                # surface Christoffel Γ²₂₂
    b22 = N.dot(sig.diff(x, 2))                  # second fundamental form
    b2_2 = b22 / a22                             # mixed
    U2, U2p, U3, U3p, U3pp = S.symbols("U2 U2p U3 U3p U3pp")
    u_2 = a22 * U2                               # covariant
    du_2 = a22.diff(x) * U2 + a22 * U2p
    eps22 = (du_2 - Gam * u_2) - b22 * U3
    rho22 = (U3pp - Gam * U3p) - b22 * b2_2 * U3 + 2 * b22 * (U2p + Gam * U2) \
        + (b22.diff(x) - 2 * Gam * b22) * U2
    e, r = eps22 / a22, rho22 / a22
    A = Lambda * h * S.sqrt(a22)
    B = Lambda * h**3 / 3 * S.sqrt(a22)
    sub = {U2: u2f, U2p: u2f.diff(x), U3: u3f, U3p: u3f.diff(x), U3pp: u3f.diff(x, 2)}
    c = {k: e.diff(k) for k in (U2, U2p, U3)}
    d = {k: r.diff(k) for k in (U2, U2p, U3, U3p, U3pp)}
    ev, rv = e.subs(sub), r.subs(sub)
    cs = {k: v.subs(sub) for k, v in c.items()}
    ds = {k: v.subs(sub) for k, v in d.items()}
    l2 = -(A * ev * cs[U2p] + B * rv * ds[U2p]).diff(x) + A * ev * cs[U2] + B * rv * ds[U2]
    l3 = A * ev * cs[U3] + B * rv * ds[U3] - (B * rv * ds[U3p]).diff(x) \
        + (B * rv * ds[U3pp]).diff(x, 2)
    P2 = A * ev * cs[U2p] + B * rv * ds[U2p]
    P3 = B * rv * ds[U3p] - (B * rv * ds[U3pp]).diff(x)
    fl = S.lambdify(x, [l2, l3], "numpy")
    fP = S.lambdify(x, [P2, P3], "numpy")
    return dict(line=lambda X2: np.array([np.broadcast_to(v, np.shape(X2)) for v in fl(X2)]),
                end=lambda X2: np.array(fP(X2), float))
