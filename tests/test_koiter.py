"""The dimension-general Koiter shell on a grid face (:class:`shellfriction.shell.KoiterShell`):
the plane case equals the plane code, exact plane-strain reduction, symmetry, no spurious
zero-energy modes, rigid motions on a doubly curved surface."""

import numpy as np
import pytest

from helpers import observed_order
from shellfriction.geometry import Ellipse
from shellfriction.geometry import FoundationChart as PlaneChart
from shellfriction.mesh import StructuredGrid
from shellfriction.shell import KoiterShell, Shell
from shellfriction.surfaces import CrossSection, Extruded, Limb, SurfaceChart

HALF_PI = 0.5 * np.pi


def face_grid(surface, shape):
    lo = tuple(b[0] for b in surface.bounds)
    hi = tuple(b[1] for b in surface.bounds)
    return StructuredGrid(shape, lo, hi, surface.names)


@pytest.mark.parametrize("a,b", [(2.0, 2.0), (2.0, 2.7), (3.0, 2.0)])
def test_plane_shell_equals_the_plane_code(a, b):
    N = 31
    old = Shell(PlaneChart(Ellipse(a, b), 1.0), N, 8000.0, 0.25, 0.125)
    surf = CrossSection(Ellipse(a, b))
    new = KoiterShell(SurfaceChart(surf), face_grid(surf, (N,)), 8000.0, 0.25, 0.125)
    assert abs(old.K - new.K).max() <= 1e-14 * abs(old.K).max()
    assert np.abs(old.load(1.0, 2.0, -0.3) - new.load(1.0, 2.0, -0.3)).max() <= 1e-15
    w = np.random.default_rng(0).random(2 * N)
    st0, st1 = old.strains(w), new.strains(w)
    phi_m = np.sqrt(new._mpoints[0].a[0, 0])
    assert np.allclose(st1["eps"][0, 0] / phi_m**2, st0["eps"], rtol=1e-12, atol=1e-12)


def test_cylinder_reduces_exactly_to_the_plane_shell():
    a, b, N1, N2, ell = 2.0, 2.7, 7, 25, 3.0
    p = CrossSection(Ellipse(a, b))
    P = KoiterShell(SurfaceChart(p), face_grid(p, (N2,)), 8000.0, 0.3, 0.1)
    c = Extruded(Ellipse(a, b), ell)
    S = KoiterShell(SurfaceChart(c), face_grid(c, (N1, N2)), 8000.0, 0.3, 0.1)
    w2 = np.random.default_rng(2).random(2 * N2)
    w3 = np.concatenate([np.zeros(N1 * N2), np.tile(w2[:N2], N1), np.tile(w2[N2:], N1)])
    assert 0.5 * w3 @ S.K @ w3 == pytest.approx(ell * 0.5 * w2 @ P.K @ w2, rel=1e-12)
    f2, f3 = P.load(1.0, 2.0, -0.3), S.load(1.0, 2.0, -0.3)
    assert f3 @ w3 == pytest.approx(ell * (f2 @ w2), rel=1e-12)


class FlatPlate:
    """σ(x¹, x²) = (x¹, x², 0): a flat plate (b = 0), on which rigid in-plane motions are
    linear and hence exactly representable."""

    m, names, kind = 2, ("x1", "x2"), "plate"
    bounds = ((-1.0, 1.0), (-HALF_PI, HALF_PI))
    d = 3

    def jets(self, X):
        X = np.atleast_2d(np.asarray(X, float))
        n = X.shape[1]
        out = [np.zeros((3,) + (2,) * k + (n,)) for k in range(4)]
        out[0][0], out[0][1] = X[0], X[1]
        out[1][0, 0] = out[1][1, 1] = 1.0
        return tuple(out)

    def __call__(self, X):
        return self.jets(X)[0]


@pytest.mark.parametrize("shape", [(5, 9), (8, 6)])
def test_flat_plate_kernel_is_exactly_the_rigid_motions(shape):
    """No spurious zero-energy mode: on a flat plate the discrete stiffness has exactly the
    kernel {in-plane translations and rotation (3), u³ = const (1)}: the membrane rule (Gauss-2
    along x¹, midpoint along x²) admits no hourglass mode and the bending stencils with the end
    condition ∂_n u³ = 0 only the constant. The next singular value is far from zero."""
    c = FlatPlate()
    S = KoiterShell(SurfaceChart(c), face_grid(c, shape), 8000.0, 0.25, 0.1)
    K = S.K.toarray()
    sv = np.linalg.svd(K, compute_uv=False)[::-1] / np.abs(K).max()
    assert sv[3] < 1e-12 and sv[4] > 1e-6, sv[:6]


def test_rigid_motions_on_a_doubly_curved_shell_cost_no_energy_in_the_limit():
    """u^α = a^αβ ∂_βσ·U, u³ = N·U for U = T + ω × σ: zero membrane strain and change of
    curvature in the continuum. The change of curvature (second differences at the nodes)
    vanishes at second order away from the edges; the membrane strain of the multilinear
    interpolant at the Gauss points along x¹ is O(h) pointwise (a derivative of an O(h²)
    interpolation error off the cell midpoint), so its energy falls as h²."""
    c = Limb(2.0, 2.5, 3.0, a_end=1.7, b_end=2.1, bulge=0.15)
    hs, em, eb = [], [], []
    for n in (9, 17, 33):
        S = KoiterShell(SurfaceChart(c), face_grid(c, (n, 2 * n - 1)), 8000.0, 0.25, 0.1)
        G = S.nodal
        U = np.array([0.3, -0.2, 0.5])[:, None] + np.cross(np.array([0.1, 0.2, -0.3]),
                                                            G.sigma, axis=0)
        ua = np.einsum("abn,ibn,in->an", G.ainv, G.dsig, U)
        w = np.concatenate([ua[0], ua[1], np.sum(G.N * U, axis=0)])
        st = S.strains(w)
        rho = st["rho"].reshape(2, 2, n, 2 * n - 1)[:, :, 2:-2, 2:-2]
        hs.append(S.grid.spacing[1])
        M = S.membrane @ w
        em.append(M @ (S._membrane_weights @ M))
        eb.append(np.abs(rho).max())
    assert observed_order(hs, em) >= 1.8, em
    assert observed_order(hs, eb) >= 1.8, eb
