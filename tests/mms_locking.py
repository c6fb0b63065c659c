"""Manufactured solutions uniform in the Poisson ratio, derived independently with sympy.

A family of exact solutions of plane-strain elasticity on the foundation X̄ = σ + x³N of the
ellipse σ = (a sin x², b cos x²), with a finite limit as λ → ∞ (κ = 1/λ → 0):

    U = U₀ + κ W,    U₀ = (∂ψ/∂z, -∂ψ/∂y)  (Cartesian, divergence-free),   p = -λ div U = -div W,

with the stream function ψ = (x³ + L)² χ(x², x³) and W = (x³ + L) w(x², x³) given in the
curvilinear coordinates, so that U = 0 on the clamped face x³ = -L. Cartesian derivatives are
taken through the inverse Jacobian of X̄ (written out from σ here, not from the package):
∂/∂y_i = Σ_k (J⁻¹)_{ki} ∂/∂x^k. Then

    σ = -p I + 2μ ε(U)   (= λ div U I + 2μ ε(U)),    f = -div σ,

and the tractions σ·n on the top (n = N) and on the sides (n = ±T). At κ = 0 this is the
incompressible (Stokes-type) limit with U = U₀ and the same p. The contravariant components
are u^k = (J⁻¹)_{kc} U_c. All callables take (x², x³) arrays; the loads also take (μ, κ).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import sympy as S

x, t = S.symbols("x2 x3", real=True)
mu_s, kap_s = S.symbols("mu kappa", positive=True)


def _geometry(a, b):
    sig = S.Matrix([a * S.sin(x), b * S.cos(x)])
    d1 = sig.diff(x)
    phi = S.sqrt(d1.dot(d1))
    N = S.Matrix([-d1[1], d1[0]]) / phi
    return sig, d1, phi, N


def stream_and_w(L):
    """ψ (m²) and W (m·Pa, Cartesian; κW is a displacement) in the curvilinear coordinates, both
    vanishing on x³ = -L. Scales: U₀ ≈ 1e-3 m, p = -div W ≈ 1 Pa, comparable to the shear stress
    2μ ε(U₀) for μ ≈ 400 Pa, and κW ≈ U₀ at ν = 0.3 (E = 1000 Pa)."""
    chi = S.Rational(1, 1000) * (1 + S.Rational(3, 10) * S.sin(x) + S.Rational(1, 5) * S.cos(2 * x)) \
        * (1 + t / 2)
    w = (t + L) * S.Matrix([S.sin(x) + S.Rational(1, 2), S.cos(x) * (1 + t) - S.Rational(1, 5) * t])
    return (t + L) ** 2 * chi, w


@lru_cache(maxsize=None)
def uniform_loads(a, b, L):
    """Callables: ``u`` (contravariant (u², u³)), ``U`` (Cartesian) and ``p`` (pressure, Pa) of
    (x2, x3, kappa); ``f``, ``top``, ``left``, ``right`` (Cartesian body force N/m³ and
    tractions N/m²) of (x2, x3, mu, kappa)."""
    a, b, L = (S.nsimplify(v) for v in (a, b, L))
    sig, d1, phi, N = _geometry(a, b)
    X = sig + t * N
    J = X.jacobian([x, t])
    det = J[0, 0] * J[1, 1] - J[0, 1] * J[1, 0]
    Jinv = S.Matrix([[J[1, 1], -J[0, 1]], [-J[1, 0], J[0, 0]]]) / det

    def grad(s):                                  # Cartesian gradient of a scalar
        return S.Matrix([sum(Jinv[k, i] * s.diff(v) for k, v in enumerate((x, t)))
                         for i in range(2)])

    psi, W = stream_and_w(L)
    gpsi = grad(psi)
    U0 = S.Matrix([gpsi[1], -gpsi[0]])
    U = U0 + kap_s * W
    gradU = S.Matrix(2, 2, lambda i, j: grad(U[i])[j])
    divW = sum(grad(W[i])[i] for i in range(2))
    p = -divW
    eps = (gradU + gradU.T) / 2
    sigma = -p * S.eye(2) + 2 * mu_s * eps
    f = -S.Matrix([sum(grad(sigma[i, j])[j] for j in range(2)) for i in range(2)])
    T = X.diff(x) / S.sqrt(X.diff(x).dot(X.diff(x)))
    top, side = sigma * N, sigma * T
    ucon = Jinv * U
    args4 = (x, t, mu_s, kap_s)
    args3 = (x, t, kap_s)

    def vec(exprs, args):
        fn = S.lambdify(args, list(exprs), "numpy", cse=True)

        def call(X2, X3, *par):
            X2, X3 = np.broadcast_arrays(np.asarray(X2, float), np.asarray(X3, float))
            return np.array([np.broadcast_to(c, X2.shape) for c in fn(X2, X3, *par)], float)
        return call

    fp = S.lambdify(args3, p, "numpy", cse=True)
    side_fn = vec(side, args4)
    return dict(u=vec(ucon, args3), U=vec(U, args3),
                p=lambda X2, X3, k: np.broadcast_to(fp(X2, X3, k), np.shape(X2)).astype(float),
                f=vec(f, args4), top=vec(top, args4), right=side_fn,
                left=lambda X2, X3, m, k: -side_fn(X2, X3, m, k))


def lame_cylinder(r_i, r_o, p_i, p_o, lam, mu):
    """Lamé's thick-walled cylinder in plane strain: u_r = A r + B/r with
    A = (p_i r_i² - p_o r_o²) / (2(λ + μ)(r_o² - r_i²)), B = (p_i - p_o) r_i² r_o² / (2μ(r_o² - r_i²)),
    (σ_rr(r_i) = -p_i, σ_rr(r_o) = -p_o) and the pressure p = -λ div u = -2λA, which stays finite
    as λ → ∞ (λ = inf gives the incompressible limit A = 0, p = -(p_i r_i² - p_o r_o²)/(r_o² - r_i²)).
    Returns (u_r(r), p) with u_r vectorised."""
    den = r_o**2 - r_i**2
    num = p_i * r_i**2 - p_o * r_o**2
    if np.isinf(lam):
        A, p = 0.0, -num / den
    else:
        A = num / (2.0 * (lam + mu) * den)
        p = -2.0 * lam * A
    B = (p_i - p_o) * r_i**2 * r_o**2 / (2.0 * mu * den)
    return (lambda r: A * np.asarray(r, float) + B / np.asarray(r, float)), p


@lru_cache(maxsize=None)
def cartesian_3d():
    """A 3D family in Cartesian coordinates (X, Y, Z) (m): U = curl A + κ W with
    A = 1e-3 (sin(Y/2 + 3Z/10), cos(2X/5 - 3Z/5), sin(3X/10 + Y/2)) (so div curl A = 0),
    W = (sin X + Z/2, cos Y · Z, X Z / 3) (m·Pa) and p = -div W; σ = -p I + 2μ ε(U),
    f = -div σ. Callables of (X, Y, Z, kappa) for ``U`` (3, ...) and ``p``, of
    (X, Y, Z, mu, kappa) for ``f`` (3, ...) and ``sigma`` (3, 3, ...)."""
    Xs = S.symbols("X Y Z", real=True)
    X_, Y_, Z_ = Xs
    A = S.Rational(1, 1000) * S.Matrix([S.sin(Y_ / 2 + 3 * Z_ / 10), S.cos(2 * X_ / 5 - 3 * Z_ / 5),
                                        S.sin(3 * X_ / 10 + Y_ / 2)])
    curl = S.Matrix([A[2].diff(Y_) - A[1].diff(Z_), A[0].diff(Z_) - A[2].diff(X_),
                     A[1].diff(X_) - A[0].diff(Y_)])
    W = S.Matrix([S.sin(X_) + Z_ / 2, S.cos(Y_) * Z_, X_ * Z_ / 3])
    U = curl + kap_s * W
    p = -sum(W[i].diff(Xs[i]) for i in range(3))
    G = U.jacobian(list(Xs))
    sigma = -p * S.eye(3) + mu_s * (G + G.T)
    f = -S.Matrix([sum(sigma[i, j].diff(Xs[j]) for j in range(3)) for i in range(3)])

    def vec(exprs, extra):
        fn = S.lambdify((*Xs, *extra), exprs, "numpy", cse=True)

        def call(*args):
            P = np.broadcast_arrays(*(np.asarray(v, float) for v in args[:3]))

            def fill(e):
                return [fill(c) for c in e] if isinstance(e, list) \
                    else np.broadcast_to(np.asarray(e, float), P[0].shape)
            return np.array(fill(fn(*P, *args[3:])), float)
        return call

    fp = S.lambdify((*Xs, kap_s), p, "numpy", cse=True)
    return dict(U=vec(list(U), (kap_s,)), f=vec(list(f), (mu_s, kap_s)),
                sigma=vec(sigma.tolist(), (mu_s, kap_s)),
                p=lambda X, Y, Z, k: np.broadcast_to(fp(X, Y, Z, k), np.shape(X)).astype(float))
