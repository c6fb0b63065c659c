"""Curvilinear elasticity over the dimension (:mod:`shellfriction.fem.elasticity`) in 3D: symmetry,
definiteness, rigid motions, exact plane-strain reduction of the 3D cylinder, and consistent
loads (the plane case is verified in tests/test_foundation.py)."""

import numpy as np
import pytest

from helpers import observed_order
from shellfriction.geometry.chart import FoundationChart
from shellfriction.fem.elasticity import ElasticBody, lame
from shellfriction.geometry.profiles import Ellipse
from shellfriction.fem.grid import StructuredGrid
from shellfriction.geometry.surfaces import CrossSection, Extruded, Limb

HALF_PI = 0.5 * np.pi


def plane(a, b, L, N2, N3, nu=0.3):
    g = StructuredGrid((N2, N3), (-HALF_PI, -L), (HALF_PI, 0.0), ("x2", "x3"))
    return ElasticBody(FoundationChart(CrossSection(Ellipse(a, b)), L), g, *lame(1000.0, nu))


def solid(surface, L, shape, nu=0.3):
    (l1, h1), (l2, h2) = surface.bounds
    g = StructuredGrid(shape, (l1, l2, -L), (h1, h2, 0.0), ("x1", "x2", "x3"))
    return ElasticBody(FoundationChart(surface, L), g, *lame(1000.0, nu))


def test_3d_stiffness_symmetric_and_positive_once_clamped():
    B = solid(Limb(2.0, 2.5, 4.0, a_end=1.6, b_end=2.0, bulge=0.1), 1.0, (4, 7, 3))
    K = B.K.toarray()
    assert np.abs(K - K.T).max() <= 1e-13 * np.abs(K).max()
    bottom = B.grid.face("bottom").nodes
    free = np.setdiff1d(np.arange(B.n_dofs), np.concatenate([bottom + k * B.grid.n_nodes
                                                             for k in range(3)]))
    ev = np.linalg.eigvalsh(K[np.ix_(free, free)])
    assert ev.min() > 1e-8 * ev.max()
    ev_all = np.linalg.eigvalsh(K)
    assert ev_all.min() > -1e-12 * ev_all.max()


def test_3d_rigid_motions_cost_no_energy_in_the_limit():
    """u^i = g^i·(T + ω × X): zero strain in the continuum. The Q1 interpolant's strain is the
    derivative of an O(h²) interpolation error, O(h), so its energy falls as h²."""
    surf = Limb(2.0, 2.5, 4.0, a_end=1.6, b_end=2.0, bulge=0.1)
    hs, en = [], []
    for n in (3, 5, 9):
        B = solid(surf, 1.0, (n, 2 * n - 1, n))
        G = B._nodal_geometry
        X = G.X
        Ucart = np.array([0.3, -0.2, 0.5])[:, None, None, None] \
            + np.cross(np.array([0.1, 0.2, -0.3]), X, axis=0)
        gi = G.ginv
        contra = np.einsum("kl...,cl...->ck...", gi, G.base)
        u = np.einsum("ck...,c...->k...", contra, Ucart)
        hs.append(B.grid.spacing[2])
        en.append(B.energy(u.ravel()))
    assert observed_order(hs, en) >= 1.8, en


def test_plane_strain_reduction_is_exact():
    """On the extruded ellipse a field with u¹ = 0 and (u², u³) independent of x¹ has the 3D
    energy length × the plane energy, and its x¹-stationarity holds: the plane solution solves
    the 3D problem with symmetric ends."""
    a, b, L, N2, N3, N1, ell = 2.0, 2.7, 1.0, 13, 5, 5, 3.0
    P = plane(a, b, L, N2, N3)
    B = solid(Extruded(Ellipse(a, b), ell), L, (N1, N2, N3))
    w = np.random.default_rng(1).random(P.n_dofs).reshape(2, N2, N3)
    u = np.zeros((3, N1, N2, N3))
    u[1:] = w[:, None]
    assert B.energy(u.ravel()) == pytest.approx(ell * P.energy(w.ravel()), rel=1e-12)
    # the x¹-equations of interior nodes vanish for such fields (symmetric ends remove the rest)
    r = (B.K @ u.ravel()).reshape(3, N1, N2, N3)
    assert np.abs(r[0, 1:-1]).max() <= 1e-12 * np.abs(r).max()
    # and the (u², u³) equations are the plane ones times the trapezoid weight in x¹
    rp = (P.K @ w.ravel()).reshape(2, N2, N3)
    wx = B.grid.spacing[0] * np.r_[0.5, np.ones(N1 - 2), 0.5]
    assert np.allclose(r[1:], wx[None, :, None, None] * rp[:, None], rtol=1e-12,
                       atol=1e-12 * np.abs(rp).max())


def test_3d_loads_have_the_right_resultants():
    """Virtual work of the consistent loads on a rigid translation e_k converges to the resultant
    force ∫ f_k dV or ∫ t_k dA; the errors fall at second order."""
    surf = Limb(2.0, 2.5, 4.0, bulge=0.1)
    hs, vals = [], []
    for n in (3, 5, 9, 17):
        B = solid(surf, 1.0, (n, 2 * n - 1, n))
        G = B._nodal_geometry
        contra = np.einsum("kl...,cl...->ck...", G.ginv, G.base)
        u = contra[2]                                      # u^i = g^i · e_z
        fb = B.body_load(lambda x1, x2, x3: np.array([0 * x1, 0 * x1, 1.0 + 0 * x1]))
        ft = B.face_load("top", lambda x1, x2, x3: np.array([0 * x1, 0 * x1, 1.0 + 0 * x1]))
        vals.append((fb @ u.ravel(), ft @ u.ravel()))
        hs.append(B.grid.spacing[2])
    vals = np.array(vals)
    # differences between successive grids shrink at second order (Richardson-style)
    d = np.abs(np.diff(vals, axis=0))
    assert observed_order(hs[1:], d[:, 0]) >= 1.8 and observed_order(hs[1:], d[:, 1]) >= 1.8
    assert vals[-1, 0] > 0 and vals[-1, 1] > 0


def _per_cell_K(B):
    """The stiffness from every cell's own element matrix (no x¹ repetition)."""
    import scipy.sparse as sp
    ne, nc = B.cells.shape
    d, nn = B.dim, B.grid.n_nodes
    Ke = B.element_matrices(np.arange(ne))
    dofs = (np.arange(d)[None, :, None] * nn + B.cells[:, None, :]).reshape(ne, -1)
    m = dofs.shape[1]
    return sp.coo_matrix((Ke.ravel(), (np.repeat(dofs, m, axis=1).ravel(),
                                       np.tile(dofs, (1, m)).ravel())),
                         shape=(d * nn, d * nn)).tocsr()


def test_repetition_of_element_matrices_only_where_the_chart_repeats():
    # an elliptic cylinder repeats along x¹: one layer of element matrices serves all, and K
    # is the per-cell one; a circular cylinder along x¹ and x² (its metric to rounding), so
    # does the circle in the plane along x²; a tapering limb does not, and is assembled cell
    # by cell
    cyl = solid(Extruded(Ellipse(2.0, 1.5), 3.0), 0.8, (5, 9, 4))
    assert cyl._repeating_axes() == (0,)
    K = cyl.K
    K0 = _per_cell_K(cyl)
    assert abs(K - K0).max() <= 1e-14 * abs(K0).max()
    round_cyl = solid(Extruded(Ellipse(2.0, 2.0), 3.0), 0.8, (5, 9, 4))
    assert round_cyl._repeating_axes() == (0, 1)
    assert abs(round_cyl.K - _per_cell_K(round_cyl)).max() <= 1e-14 * abs(round_cyl.K).max()
    sec = CrossSection(Ellipse(2.0, 2.0))
    (l2, h2), = sec.bounds
    g = StructuredGrid((11, 4), (l2, -0.8), (h2, 0.0), ("x2", "x3"))
    circle = ElasticBody(FoundationChart(sec, 0.8), g, *lame(1000.0, 0.3))
    assert circle._repeating_axes() == (0,)
    assert abs(circle.K - _per_cell_K(circle)).max() <= 1e-14 * abs(circle.K).max()
    ellipse = ElasticBody(FoundationChart(CrossSection(Ellipse(2.0, 1.5)), 0.8), g,
                          *lame(1000.0, 0.3))
    assert ellipse._repeating_axes() == ()
    limb = solid(Limb(2.0, 2.5, 4.0, a_end=1.6, b_end=2.0, bulge=0.1), 1.0, (4, 7, 3))
    assert limb._repeating_axes() == ()
    assert abs(limb.K - _per_cell_K(limb)).max() <= 1e-14 * abs(limb.K).max()
