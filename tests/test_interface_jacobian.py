"""Model B's condensed interface equations (:mod:`shellfriction.models.model_b.interface`): the generalised
Jacobian that ``Interface.residual`` returns is the derivative of its residual, checked against
central differences along random directions, in 2D and 3D, for both friction laws, at points
with stick and slip nodes (a step that changes the branch partition is made smaller)."""

from __future__ import annotations

import numpy as np
import pytest

from shellfriction import Case
from shellfriction.models.model_b import solver as tb
from shellfriction.models.scaling import normalised

CASES = {
    2: dict(N2=21, N3=7, N3_body=3),
    3: dict(dim=3, N1=5, N2=13, N3=5, N3_body=3, length=2.0),
}


def _interface(monkeypatch, case, law):
    """The Interface that Model B builds for ``case``, and its converged solution."""
    seen = {}
    real = tb.solve_interface

    def spy(I, **kw):
        seen["I"] = I
        seen["sol"] = real(I, **kw)
        return seen["sol"]

    monkeypatch.setattr(tb, "solve_interface", spy)
    tb.solve_condensed(case, law=law)
    return seen["I"], seen["sol"].z


@pytest.mark.parametrize("law", ["kikuchi-oden", "coulomb"])
@pytest.mark.parametrize("dim", [2, 3])
def test_interface_jacobian_is_the_derivative_of_the_residual(monkeypatch, dim, law):
    # nu_F = 0.3 and a larger regularisation: stick and slip nodes both present, and the
    # Kikuchi-Oden stick branch resolvable by a difference step
    case = Case(nu_F=0.3, epsilon=1e-6, **CASES[dim])
    I, z = _interface(monkeypatch, case, law)
    rng = np.random.default_rng(dim)
    slide, contact = (np.unpackbits(np.frombuffer(b, np.uint8)) for b in I.state(z))
    assert 0 < slide[:I.nW].sum() < I.nW, "both stick and slip nodes"
    # away from the solution too: a perturbed point (the residual is not zero there)
    w, t = I.split(z)
    scale = np.concatenate([np.full(I.nW, np.abs(w).max())]
                           + ([np.full(I.nW, np.abs(t).max())] if t is not None else []))
    for point in (z, z + 0.05 * scale * rng.standard_normal(z.size)):
        R0, J = I.residual(point)
        assert J.shape == (I.n, I.n)
        for _ in range(4):
            d = scale * rng.standard_normal(z.size)
            h = 1e-6
            while I.state(point + h * d) != I.state(point) or \
                    I.state(point - h * d) != I.state(point):
                h /= 4
                assert h > 1e-14, "no branch-preserving step"
            fd = (I.residual(point + h * d, jacobian=False)[0]
                  - I.residual(point - h * d, jacobian=False)[0]) / (2 * h)
            Jd = J @ d
            np.testing.assert_allclose(Jd, fd, rtol=0, atol=1e-6 * np.abs(Jd).max())


@pytest.mark.parametrize("dim", [2, 3])
def test_glued_condensation_is_the_series_of_both_bodies_schur_complements(dim):
    """The glued factorisation's Schur complement on the interface jump is the series stiffness
    of the two bodies condensed separately onto their faces, P = S_B - S_B (S_F + S_B)⁻¹ S_B,
    and its load p = g_B - S_B (S_F + S_B)⁻¹ g_B (the bonded interface force), with S_F, S_B, g_B
    from two independent factorisations (SuperLU) of the foundation and the body alone."""
    from shellfriction.solvers.linear.factorize import factorize

    case, _ = normalised(Case(nu_F=0.3, epsilon=1e-6, **CASES[dim]))
    S = tb.assemble(case, "kikuchi-oden")
    face, I = S.face, S.I
    KF = S.fnd.K[S.free_F][:, S.free_F].tocsr()
    KB = S.bdy.K[S.free_B][:, S.free_B].tocsr()
    FF = factorize(KF, "superlu", schur=face["cF"])
    FB = factorize(KB, "superlu", schur=face["cB"])
    SF, SB = FF.schur(), FB.schur()
    gB = FB.condensed_rhs(S.fB[S.free_B])
    X = np.linalg.solve(SF + SB, np.column_stack([SB, gB]))
    P_ref = SB - SB @ X[:, :-1]
    p_ref = gB - SB @ X[:, -1]
    o = S.glued.order                                   # the face DOF of each row of P
    scale = np.abs(P_ref).max()
    np.testing.assert_allclose(I.P, P_ref[np.ix_(o, o)], rtol=0, atol=1e-10 * scale)
    np.testing.assert_allclose(I.p, p_ref[o], rtol=0, atol=1e-10 * np.abs(p_ref).max())
    assert np.abs(I.p).max() > 1e-3 * np.abs(gB).max()  # a real load, not zero to rounding


def test_krylov_steps_reuse_the_last_lu_and_agree_with_it():
    from shellfriction.models.model_b.step import KrylovSteps, dense_step

    rng = np.random.default_rng(3)
    n = 300
    J0 = rng.standard_normal((n, n)) + n ** 0.5 * np.eye(n)
    steps = KrylovSteps(min_size=0)
    # a Newton-like sequence: small changes (GMRES on the first LU), then a large one (a new LU)
    for k, change in enumerate([0.0, 1e-4, 3e-5, 0.5, 1e-5]):
        J = J0 + change * np.linalg.norm(J0) / n * rng.standard_normal((n, n))
        b = rng.standard_normal(n)
        ref = np.linalg.solve(J, b)
        x = steps(J.copy(), b)
        assert np.linalg.norm(x - ref) <= 1e-11 * np.linalg.norm(ref), k
        J0 = J
    assert (steps.n_lu, steps.n_krylov) == (2, 3)
    assert steps.krylov_iterations > 0
    # below min_size every step is an LU; dense_step is the same LU
    small = KrylovSteps(min_size=n + 1)
    for _ in range(3):
        J, b = J0 + 1e-6 * rng.standard_normal((n, n)), rng.standard_normal(n)
        np.testing.assert_allclose(small(J.copy(), b), dense_step(J.copy(), b), rtol=1e-12)
    assert (small.n_lu, small.n_krylov) == (3, 0)


@pytest.mark.parametrize("law", ["kikuchi-oden", "coulomb"])
def test_model_b_with_krylov_steps_is_model_b_with_lu_steps(monkeypatch, law):
    # the 3D test case's interface is below MIN_KRYLOV: lower it, so that the reused LU serves,
    # and compare with every step factorised
    import shellfriction.models.model_b.step as step

    case = Case(nu_F=0.3, epsilon=1e-6, **CASES[3])
    monkeypatch.setattr(step, "MIN_KRYLOV", 0)
    counts = []
    real = step.KrylovSteps.__call__

    def spy(self, J, b):
        x = real(self, J, b)
        counts.append(self.n_krylov)
        return x

    monkeypatch.setattr(step.KrylovSteps, "__call__", spy)
    a = tb.solve_condensed(case, law=law)
    assert max(counts) > 0, "some steps by GMRES"
    monkeypatch.setattr(step, "MIN_KRYLOV", 10**9)
    counts.clear()
    b = tb.solve_condensed(case, law=law)
    assert max(counts) == 0
    for key in ("u1", "u2", "u3", "v1", "v2", "pressure", "shear", "friction_force"):
        x, y = np.asarray(a.contact[key]), np.asarray(b.contact[key])
        assert np.abs(x - y).max() <= 1e-9 * np.abs(y).max(), key
