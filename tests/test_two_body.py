"""Model B (two-body Coulomb law, modified Kikuchi–Oden), solved by semismooth Newton: the
product's condensed solver (:mod:`shellfriction.models.model_b`) and the plane sparse oracle
(:mod:`shellfriction.verification.model_b_full`, solved by :mod:`...model_b_full_solve`)."""

import numpy as np
import pytest
import scipy.sparse as sp

from shellfriction import Case
from shellfriction.models.model_b import solver as tb
from shellfriction.errors import ConvergenceError
from shellfriction.solvers.newton import newton
from shellfriction.verification import model_b_full as full
from shellfriction.verification import model_b_full_solve as oracle

SMALL = dict(N2=41, N3=11, N3_body=5)


def make_case(**kw):
    d = dict(a=2.0, b=2.0, L=1.0, E_bar=1000.0, nu_bar=0.25, E=8000.0, nu=0.25, h=0.125,
             nu_F=1.0, tau_0=1.0, tau_max=1.0, epsilon=1e-10, **SMALL)
    d.update(kw)
    return Case(**d)


def physical_state(S, res):
    return np.concatenate([res.u.reshape(-1)[S.free], res.body["v"].reshape(-1),
                           res.contact["multiplier"]])


def stage_histories(res):
    out, k = [], 0
    hist = res.solver.residual_history
    for stage in res.extra["stages"]:
        n = stage["iterations"] + 1
        out.append(hist[k:k + n])
        k += n
    assert k == len(hist)
    return out


def fd_jacobian(fun, x, steps):
    cols = []
    for j in range(x.size):
        e = np.zeros_like(x)
        e[j] = steps[j]
        cols.append((fun(x + e) - fun(x - e)) / (2 * steps[j]))
    return np.array(cols).T


# ------------------------------------------------------------------ 1. the Jacobian
def _random_state(S, rng, slip_scale, lam_scale):
    x = np.zeros(S.n)
    nd = S.nU + S.nV
    x[:nd] = 1e-4 * rng.standard_normal(nd)
    # slips O(slip_scale), away from 0; multipliers away from 0, some in tension
    x[S.iv2] = x[S.iu2] + slip_scale * rng.choice([-1, 1], S.N2) \
        * (1 + rng.random(S.N2)) / S.phi
    x[S.il] = lam_scale * (0.2 + rng.random(S.N2)) * rng.choice([1, 1, 1, -1], S.N2)
    return x


@pytest.mark.parametrize("eps, slip_scale, branch", [(1e-6, 1e-4, "sliding"),
                                                     (1.0, 1e-4, "stick")])
def test_jacobian_matches_central_differences(eps, slip_scale, branch):
    c = make_case(N2=11, N3=5, N3_body=3, nu_F=0.7)
    S = full.assemble(c)
    rng = np.random.default_rng(3)
    x = _random_state(S, rng, slip_scale, 1e-3)
    s = S.slip(x)
    assert np.all(np.abs(s) > 10 * eps) if branch == "sliding" else np.all(np.abs(s) < 1e-3 * eps)
    steps = np.full(S.n, 1e-9)       # displacements ~1e-4 m (kink ≥ 1e-5 away), λ ~1e-3 N
    J = S.jacobian(x, eps).toarray()
    Jfd = fd_jacobian(lambda z: S.residual(z, eps), x, steps)
    assert np.max(np.abs(J - Jfd)) < 1e-6 * np.max(np.abs(J))
    # the friction block alone, differencing only the friction forces (the rest is linear)
    Jf = J - S.A.toarray()

    def friction_part(z):
        out = np.zeros(S.n)
        q = S.law(S.slip(z), z[S.il], eps)[0]
        out[S.iu2], out[S.iv2] = q, -q
        return out

    Jffd = fd_jacobian(friction_part, x, steps)
    n_comp = np.count_nonzero(x[S.il] > 0)          # no friction (nor tangent) in tension
    assert 0 < n_comp < S.N2
    assert np.count_nonzero(Jf) == (6 if branch == "stick" else 2) * n_comp
    assert np.max(np.abs(Jf - Jffd)) < 1e-7 * np.max(np.abs(Jf))
    # solver variables: R(T y) with J_y = J T, and the same residual
    y = S.to_solver(x)
    np.testing.assert_allclose(S.residual_y(y, eps), S.residual(x, eps), rtol=0,
                               atol=1e-9 * np.abs(S.residual(x, eps)).max())
    T = (sp.identity(S.n) + sp.csr_matrix((np.ones(S.N2), (S.iv2, S.iu2)),
                                          shape=(S.n, S.n))).toarray()
    np.testing.assert_allclose(S.jacobian_y(y, eps).toarray(), J @ T, rtol=0,
                               atol=1e-12 * np.abs(J).max())


def test_friction_law_signs():
    """Friction opposes the slip, vanishes in tension, ±q on the two bodies."""
    c = make_case(N2=11, N3=5, N3_body=3)
    S = full.assemble(c)
    s = np.linspace(-1e-3, 1e-3, S.N2)
    lam = np.full(S.N2, 2e-3)
    lam[0] = -1e-3
    q = S.law(s, lam, 1e-4)[0]
    assert q[0] == 0.0
    assert np.all(q[1:] * s[1:] <= 0)
    np.testing.assert_allclose(np.abs(q[-1]), c.nu_F * lam[-1] * S.phi[-1])
    x = np.zeros(S.n)
    x[S.iv2], x[S.il] = s / S.phi, lam
    R = S.residual(x, 1e-4) - (S.A @ x - S.F)
    np.testing.assert_allclose(R[S.iu2], q)
    np.testing.assert_allclose(R[S.iv2], -q)


# ------------------------------------------------------------------ 2. quadratic convergence
def test_newton_converges_quadratically():
    c = make_case()
    res = oracle.solve(c, start="zero")
    assert res.solver.status == "converged"
    checked = 0
    for stage, h in zip(res.extra["stages"], stage_histories(res)):
        if stage["converged"] and len(h) >= 3 and h[-2] < 1e-2:
            # the last step squares the residual (up to a modest constant)
            assert h[-1] <= 10.0 * h[-2] ** 2 + 1e-13, h
            checked += 1
    assert checked >= 2


def test_generic_newton_quadratic_and_failure_reported():
    def f(x, jacobian=True):
        R = np.array([x[0] ** 2 + x[1] ** 2 - 4.0, np.exp(x[0]) + x[1] - 1.0])
        J = np.array([[2 * x[0], 2 * x[1]], [np.exp(x[0]), 1.0]]) if jacobian else None
        return R, J

    nr = newton(f, np.array([1.0, -1.0]), tol=1e-13, max_iter=30)
    assert nr.converged and len(nr.history) == nr.iterations + 1
    h = nr.history
    assert h[-1] < 1e-13 and h[-1] <= 10 * h[-2] ** 2
    bad = newton(lambda x, jacobian=True: (np.array([x[0] ** 2 + 1.0]),
                                           np.array([[2 * x[0] + 1e-3]]) if jacobian else None),
                 np.array([1.0]), tol=1e-12, max_iter=5)
    assert not bad.converged and "no convergence" in bad.message


# ------------------------------------------------------------------ 3. ν_F → ∞: bonded
@pytest.mark.parametrize("path", ["condensed", "sparse"])
def test_large_friction_coefficient_bonds_the_bodies(path):
    c = make_case(nu_F=1e4)
    S = full.assemble(c)
    res = tb.solve(c) if path == "condensed" else oracle.solve(c, system=S)
    ct = res.contact
    assert res.extra["n_tension"] == 0
    # tangential displacement continuous across the interface
    assert np.max(np.abs(ct["gap"])) < 1e-6 * np.max(np.abs(S.phi * ct["u2"]))
    np.testing.assert_allclose(ct["v2"], ct["u2"], rtol=0, atol=1e-6 * np.abs(ct["u2"]).max())
    # ... and the solution is the bonded (tied) two-body solution
    xb = full.bonded_solution(S)
    Ub, Vb, lb = S.split(xb)
    assert np.max(np.abs(res.u.reshape(-1) - Ub)) < 1e-6 * np.max(np.abs(Ub))
    assert np.max(np.abs(ct["multiplier"] - lb)) < 1e-6 * np.max(np.abs(lb))
    # the shear stress from the two bodies' one-sided stress traces agrees (loosely, interior)
    tf = S.foundation.traction_trace(res.u.reshape(-1), row=-1)["shear"]
    tbod = S.body.traction_trace(res.body["v"].reshape(-1), row=0)["shear"]
    inner = slice(4, -4)
    for t_trace in (tf, tbod):
        err = np.linalg.norm(t_trace[inner] + ct["traction"][inner])
        assert err < 0.15 * np.linalg.norm(ct["traction"][inner])


# ------------------------------------------------------------------ 4. ν_F → 0: frictionless
def test_tiny_friction_coefficient_carries_no_shear():
    c = make_case(nu_F=1e-6)
    res = tb.solve(c)
    ct = res.contact
    assert np.max(np.abs(ct["friction_force"])) < 1e-5 * np.max(np.abs(ct["multiplier"]))
    assert np.max(np.abs(ct["traction"])) < 1e-5 * np.max(np.abs(ct["pressure"]))
    # the foundation moves tangentially much less than the body (only through the pressure)
    assert np.max(np.abs(ct["u2"])) < 0.5 * np.max(np.abs(ct["v2"]))
    bonded = tb.solve(make_case(nu_F=1.0)).contact
    assert np.max(np.abs(ct["u2"])) < 0.5 * np.max(np.abs(bonded["u2"]))
    assert np.all(ct["state"] == 1) or np.sum(ct["state"] == 0) <= 1   # slides (but x² = 0)


# ------------------------------------------------------------------ 5. mirror symmetry
def test_mirror_symmetry_for_equal_end_tractions():
    res = tb.solve(make_case(tau_0=1.0, tau_max=1.0))
    for f in (res.u, res.body["v"]):
        assert np.max(np.abs(f[0] + f[0][::-1])) < 1e-10 * np.max(np.abs(f[0]))
        assert np.max(np.abs(f[1] - f[1][::-1])) < 1e-10 * np.max(np.abs(f[1]))
    ct = res.contact
    np.testing.assert_array_equal(ct["state"], ct["state"][::-1])
    assert np.max(np.abs(ct["pressure"] - ct["pressure"][::-1])) < 1e-9 * ct["pressure"].max()


# ------------------------------------------------------------------ 6. global equilibrium
def _applied_resultant(c):
    """Cartesian resultant (N per m of cylinder) of the loads on the overlying body, computed
    here independently of the assembly: the end tractions h (τ_max T(π/2) - τ₀ T(-π/2)) and the
    normal body force h f₀³ ∫ φ N dx² (Model A's shell load, per unit arc length h f₀³)."""
    chart = c.chart()
    TR = chart.frame(np.array([np.pi / 2]))[0][:, 0]
    TL = chart.frame(np.array([-np.pi / 2]))[0][:, 0]
    x2 = np.linspace(-np.pi / 2, np.pi / 2, 20001)
    phi = chart.psi(x2, np.zeros_like(x2))[0]
    f_body = c.h * c.f0_3 * np.trapezoid(phi * chart.frame(x2)[1], x2, axis=1)
    return c.h * (c.tau_max * TR - c.tau_0 * TL) + f_body


def _interface_resultant(S, c, res):
    """Cartesian resultant of the interface forces on the body: λ N + q g², g² = T/φ."""
    ct = res.contact
    T, N = c.chart().frame(ct["x2"])
    return (ct["multiplier"] * N + ct["friction_force"] * T / S.phi).sum(axis=1)


_PATHS = {"default": lambda c, S: tb.solve(c),
          "sparse": lambda c, S: oracle.solve(c, system=S),
          "continuation": lambda c, S: oracle.solve(c, system=S, start="zero")}


@pytest.mark.parametrize("path", sorted(_PATHS))
@pytest.mark.parametrize("kw", [dict(), dict(tau_max=3.0, b=2.6),
                                dict(tau_0=0.0, tau_max=0.0, f0_3=-8.0),
                                dict(f0_3=-8.0), dict(tau_max=3.0, b=2.6, f0_3=-2.0)])
def test_global_equilibrium_of_the_body(kw, path):
    """The interface forces balance every applied load, in the product's solve and in the
    sparse oracle's two starts (the product's is the condensed Newton from the bonded start for
    the f₀³ cases): the end tractions and the normal body force f₀³ (which Model B once accepted
    and ignored)."""
    c = make_case(**kw)
    S = full.assemble(c)
    res = _PATHS[path](c, S)
    assert res.solver.status == "converged"
    if path == "default" and "f0_3" in kw:
        assert res.solver.method == "newton+condensed"
    f_int = _interface_resultant(S, c, res)
    f_ext = _applied_resultant(c)
    # (equal up to the interpolation error of the rigid translations in curvilinear components)
    assert np.linalg.norm(f_int + f_ext) < 2e-3 * np.linalg.norm(f_ext)
    # the discrete load vector has the right resultant
    fV = S.F[S.nU:S.nU + S.nV].reshape(2, c.N2, c.N3_body)
    X2, X3 = S.body.grid.mesh()
    psi = c.chart().psi(X2, X3)[0]
    Tn, Nn = c.chart().frame(S.body.grid.x2)
    f_load = (fV[0][None] / psi[None] * Tn[:, :, None] + fV[1][None] * Nn[:, :, None]).sum((1, 2))
    if "f0_3" not in kw:
        np.testing.assert_allclose(f_load, f_ext, atol=1e-4 * np.linalg.norm(f_ext))
    else:
        # the body force's nodal loads carry rigid translations only up to their O(Δx²)
        # interpolation error (its convergence: test_body_force_is_the_same_load_as_in_model_a)
        assert np.linalg.norm(f_load - f_ext) < 2e-3 * np.linalg.norm(f_ext)
        # exact: Σ_a N_a = 1, so the normal generalised loads sum to ∫∫ f·N √g = h f₀³ ∫ φ dx²
        x2 = np.linspace(-np.pi / 2, np.pi / 2, 20001)
        total = c.h * c.f0_3 * np.trapezoid(c.chart().psi(x2, 0 * x2)[0], x2)
        assert fV[1].sum() == pytest.approx(total, rel=1e-6)


@pytest.mark.parametrize("path", ["condensed", "sparse"])
def test_body_force_alone_is_carried_by_the_normal_reaction(path):
    """τ = 0, f₀³ < 0: the total normal reaction Σ λ_k N_k equals minus the load resultant
    h f₀³ ∫ φ N dx² and the interface is in compression (the scalar Σ λ_k is not conserved:
    the body's hoop force carries part of the normal load)."""
    c = make_case(tau_0=0.0, tau_max=0.0, f0_3=-8.0)
    S = full.assemble(c)
    res = tb.solve(c) if path == "condensed" else oracle.solve(c, system=S)
    ct = res.contact
    N = c.chart().frame(ct["x2"])[1]
    f_ext = _applied_resultant(c)
    normal = (ct["multiplier"] * N).sum(axis=1)
    assert np.linalg.norm(normal + f_ext) < 2e-3 * np.linalg.norm(f_ext)
    assert np.all(ct["pressure"] > 0)
    assert np.max(np.abs(ct["u3"])) > 0


def test_body_force_is_the_same_load_as_in_model_a():
    """Model A and Model B load the body with the same f₀³: their nodal normal loads agree
    (trapezoid on the shell vs Q1 consistent load summed over the body's thickness), and the
    Cartesian resultant of Model B's nodal loads converges to h f₀³ ∫ φ N dx² at second order."""
    from test_shell import Shell

    errs = []
    for N2 in (41, 81):
        c = make_case(tau_0=0.0, tau_max=0.0, f0_3=-5.0, N2=N2)
        S = full.assemble(c)
        fV = S.F[S.nU:S.nU + S.nV].reshape(2, c.N2, c.N3_body)
        fA = Shell(c.chart(), c.N2, c.E, c.nu, c.h).load(0.0, 0.0, c.f0_3)
        np.testing.assert_allclose(fV[1].sum(axis=1)[1:-1], fA[c.N2:][1:-1], rtol=2e-3)
        assert fV[1].sum() == pytest.approx(fA[c.N2:].sum(), rel=1e-3)
        assert np.abs(fV[0]).max() < 1e-14 * np.abs(fV[1]).max()      # purely normal
        Nn = c.chart().frame(S.body.grid.x2)[1]
        f_load = (fV[1][None] * Nn[:, :, None]).sum((1, 2))
        f_ext = _applied_resultant(c)
        errs.append(np.linalg.norm(f_load - f_ext) / np.linalg.norm(f_ext))
    assert errs[1] < errs[0] / 3.5, errs                  # O(Δx²): a factor ≈ 4


def test_compare_with_a_body_force_is_as_close_as_without():
    """compare() with f₀³ < 0 compares one problem: the relative error does not jump (it was
    0.38 / 0.59 for f₀³ = -1 and 0.85 / 0.93 for -8 when Model B ignored f₀³)."""
    from shellfriction import Case
    from shellfriction.models.compare import compare

    base = Case(N2=41, N3=11, N3_body=5)
    e0 = compare(base).relative_error
    for f in (-1.0, -8.0):
        e = compare(base.replace(f0_3=f)).relative_error
        assert e["u2"] <= e0["u2"] and e["u3"] <= e0["u3"], (f, e, e0)


# ------------------------------------------------------------------ 7. the paper's case
def test_default_case_converges_from_zero():
    c = make_case(N2=61, N3=13, N3_body=5)
    res = oracle.solve(c, start="zero")
    assert res.model == "two-body" and res.solver.status == "converged"
    assert res.solver.method == "newton+eps-continuation"
    assert res.solver.residual_history[0] == pytest.approx(1.0)     # x = 0
    assert res.solver.residual_history[-1] < 1e-10
    assert res.extra["eps_stages"][-1] == c.epsilon
    assert sum(res.extra["stage_iterations"]) == res.solver.iterations
    ct = res.contact
    assert ct["state"].dtype == np.int8
    for k in ("x2", "u2", "u3", "state", "gap", "traction", "pressure"):
        assert ct[k].shape == (c.N2,)
    assert res.body["v"].shape == (2, c.N2, c.N3_body)
    assert res.body["X"].shape == res.body["U_cart"].shape == (2, c.N2, c.N3_body)
    # the continuity of the normal displacement is exact
    np.testing.assert_allclose(ct["v3"], ct["u3"], rtol=0, atol=1e-14)
    # magnitudes near the paper's (1.70e-4 rad, -1.85e-4 m), both ends pulled outwards
    assert 1.5e-4 < np.max(np.abs(ct["u2"])) < 1.9e-4
    assert ct["u2"][-1] > 0 > ct["u2"][0]
    assert -2.1e-4 < np.min(ct["u3"]) < -1.6e-4
    assert np.all(ct["pressure"] > 0)                       # no tension on the interface
    # stick in the interior (|s| < ε), sliding at the loaded ends
    assert ct["state"][0] == ct["state"][-1] == 1
    assert np.all(ct["state"][5:-5] == 0)
    assert res.limiting_intervals()[0][0] == -np.pi / 2


def test_failure_raises_with_history_and_partial_result():
    # a circle cannot hold τ_max/τ_0 = 4 with ν_F = 0.1 (capstan: e^{0.1π} ≈ 1.37)
    c = make_case(nu_F=0.1, tau_max=4.0)
    with pytest.raises(ConvergenceError) as ei:
        oracle.solve(c, max_iter=30, start="zero")
    with pytest.raises(ConvergenceError):                  # the tied start fails the same way
        oracle.solve(c, max_iter=30)
    msg = str(ei.value)
    assert "residual" in msg and "Try" in msg
    assert ei.value.result.solver.status == "failed"
    assert len(ei.value.result.solver.residual_history) > 5
    with pytest.raises(ConvergenceError) as ei:            # and the product's solve
        tb.solve(c)
    assert "no static equilibrium exists" in str(ei.value)
    assert ei.value.result.solver.status == "failed"
    assert len(ei.value.result.solver.residual_history) > 5


def test_eps_path_and_explicit_schedule():
    c = make_case()
    path = oracle.solve_eps_path(c, [1e-4, 1e-6, 1e-8, 1e-10])
    assert [p["eps"] for p in path] == [1e-4, 1e-6, 1e-8, 1e-10]
    u2 = [p["max_abs_u2"] for p in path]
    assert all(np.isfinite(u2)) and abs(u2[-1] - u2[-2]) < 1e-2 * u2[-1]
    ref = tb.solve(c)
    assert path[-1]["max_abs_u2"] == pytest.approx(np.max(np.abs(ref.contact["u2"])), rel=1e-8)
    assert path[-1]["min_u3"] == pytest.approx(np.min(ref.contact["u3"]), rel=1e-8)
    res = oracle.solve(c, eps_schedule=[1e-3, 1e-5, 1e-7, 1e-9])
    done = [st["eps"] for st in res.extra["stages"] if st["converged"]]
    assert done[0] == 1e-3 and done[-1] == 1e-10
    assert all(e in done for e in (1e-5, 1e-7, 1e-9))   # (failed stages are refined)
    assert done == sorted(done, reverse=True)
    np.testing.assert_allclose(res.u, ref.u, rtol=0, atol=1e-8 * np.abs(ref.u).max())


@pytest.mark.parametrize("kw", [{}, {"nu_F": 0.1}, {"nu_F": 0.3}, {"h": 1 / 32}, {"E": 1000.0},
                                {"tau_max": 4.0}, {"b": 3.0}])
def test_tied_predictor_start_matches_the_continuation_from_zero(kw):
    """The product's default start (the bonded solution with the stick slips that carry its
    shear, then Newton at the target ε) reaches the same solution as the sparse oracle's
    ε-continuation from x = 0, in at most 10 steps."""
    c = make_case(**kw)
    a = tb.solve(c)
    b = oracle.solve(c, start="zero")
    assert a.extra["start"] == "tied" and a.solver.iterations <= 10
    assert b.extra["start"] == "zero"
    np.testing.assert_allclose(a.u, b.u, rtol=0, atol=1e-9 * np.abs(b.u).max())
    np.testing.assert_array_equal(a.contact["state"], b.contact["state"])


@pytest.mark.parametrize("kw", [{}, {"nu_F": 0.3}, {"h": 1 / 32}, {"b": 3.0}])
def test_condensed_newton_matches_the_sparse_newton(kw):
    """Static condensation onto the interface is exact: the same solution, branch partition and
    Newton iteration count as Newton on the full sparse system."""
    c = make_case(**kw)
    a = tb.solve_condensed(c)
    b = oracle.solve(c)
    assert a.solver.method == "newton+condensed" and b.solver.method == "newton+tied-predictor"
    np.testing.assert_allclose(a.u, b.u, rtol=0, atol=1e-9 * np.abs(b.u).max())
    np.testing.assert_allclose(a.body["v"], b.body["v"], rtol=0, atol=1e-9 * np.abs(b.body["v"]).max())
    np.testing.assert_array_equal(a.contact["state"], b.contact["state"])
    np.testing.assert_allclose(a.contact["pressure"], b.contact["pressure"], rtol=1e-8)
    assert a.solver.iterations == b.solver.iterations


# ------------------------------------------------------------------ 8. random valid cases
#: the turning angle of the tangent along the semi-profile x² ∈ (-π/2, π/2) (any semi-ellipse)
TURNING_ANGLE = np.pi
#: the least fraction of the random sample that must converge (measured: see the test)
MIN_CONVERGED_FRACTION = 0.8


def capstan_bound(nu_F) -> float:
    """The capstan (Euler–Eytelwein) ratio exp(ν_F θ) over the turning angle θ = π: a body that
    can slide rigidly along the profile (a circle) cannot hold τ_max/τ₀ above it."""
    return float(np.exp(nu_F * TURNING_ANGLE))


def expected_failure(case, exc) -> bool:
    """A failure is physically expected when the solver's diagnosis says that the friction
    capacity is exceeded, or when τ_max/τ₀ exceeds the capstan bound."""
    return (isinstance(exc, ConvergenceError)
            and ("friction capacity is probably exceeded" in str(exc)
                 or "no static equilibrium exists" in str(exc)
                 or case.tau_max / case.tau_0 > capstan_bound(case.nu_F)))


def random_cases(seed=2024, n=30):
    """n random valid cases (fixed seed) of the ranges of the former property test; ν_F
    log-uniform in [0.1, 10] to reach the low-friction end, and one case in three a circle
    (b = a = 2), the profile on which the body can slide rigidly."""
    from shellfriction import Case

    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        b = 2.0 if k % 3 == 0 else float(rng.uniform(1.6, 3.6))
        out.append(Case(N2=21, N3=7, N3_body=5, b=b,
                        nu_F=float(np.exp(rng.uniform(np.log(0.1), np.log(10.0)))),
                        tau_max=float(rng.uniform(1.0, 2.0)), h=float(rng.uniform(1 / 32, 1 / 4)),
                        E=float(rng.uniform(1000.0, 64000.0)), nu=float(rng.uniform(0.0, 0.475))))
    # the low-friction corner of the circle, where the capstan bound is exceeded
    out += [Case(N2=21, N3=7, N3_body=5, nu_F=nu_F, tau_max=2.0) for nu_F in (0.1, 0.15)]
    return out


def check_returned_fields(case, res):
    """The returned fields solve the discrete problem, recomputed here from the Result (not
    from the solver's report): with the friction force q_k that the foundation's tangential
    rows imply, every other equation holds (scaled residual < 1e-8 plus ten times the rounding
    floor; measured <= 1.5e-10 on the random sample; the foundation field halved gives O(1)), q
    obeys the Coulomb bound
    |q_k| <= ν_F λ⁺_k φ_k, sliding nodes sit on it and oppose their slip. (The stick law
    q = -ν_F λ φ s/ε is not rechecked: at ε = 1e-10 m its stiffness turns the rounding of the
    slip of two recovered fields into relative force errors up to 2e-5 in the condensed path.)"""
    S = full.assemble(case)
    x = np.concatenate([res.u.reshape(-1)[S.free], res.body["v"].reshape(-1),
                        res.contact["multiplier"]])
    R = S.A @ x - S.F                                   # all forces but friction
    q = -R[S.iu2]
    R[S.iu2] += q
    R[S.iv2] -= q
    # the floor of any floating-point x: eps |A| |x| (large near the friction capacity, where
    # an almost circular body slides by metres: 3.9e-8 at b = 1.875, ν_F = 0.125, τ ratio 2)
    nf = S.nU + S.nV
    floor = np.finfo(float).eps * np.linalg.norm((abs(S.A) @ np.abs(x))[:nf]) / S.f_scale
    assert S.scaled_norm(R) < 1e-8 + 10 * floor
    lam, s = x[S.il], res.contact["gap"]
    cap = S.nu_F * np.maximum(lam, 0.0) * S.phi
    scale = cap.max()
    # q is the balance of the face rows of either body, known to their rounding floor
    # eps |A| |x|: where the body slides almost rigidly (the circle near the capstan bound,
    # slips 1e4 times the foundation's displacement) the body's rows set it, 1.5e-10 of scale
    q_floor = 10 * np.finfo(float).eps * (abs(S.A) @ np.abs(x))[S.iv2]
    assert np.all(np.abs(q) <= cap + 1e-10 * scale + q_floor)
    sl = res.contact["state"] == 1
    np.testing.assert_allclose(np.abs(q[sl]), cap[sl], rtol=0, atol=1e-8 * scale)
    assert np.all(q[sl] * np.sign(s[sl]) <= 1e-10 * scale + q_floor[sl])   # (in tension: q = 0)


@pytest.fixture(scope="module")
def random_outcomes():
    """(case, Result or the exception raised) for every random case."""
    out = []
    for c in random_cases():
        try:
            out.append((c, tb.solve(c)))
        except Exception as exc:                    # classified by the test
            out.append((c, exc))
    return out


def test_random_valid_cases_converge_or_fail_as_expected(random_outcomes):
    """At least MIN_CONVERGED_FRACTION of the sample converges (finite fields, v³ = u³, the
    discrete equations satisfied by the returned fields; measured: 30 of 32); every failure is
    a ConvergenceError with its partial result and is physically expected (friction capacity
    exceeded / above the capstan bound): never another exception, an unexplained failure or a
    silent bad answer."""
    converged = [(c, r) for c, r in random_outcomes if not isinstance(r, BaseException)]
    failed = [(c, r) for c, r in random_outcomes if isinstance(r, BaseException)]
    assert len(converged) >= MIN_CONVERGED_FRACTION * len(random_outcomes), \
        [f"{c.nu_F:.3g} {c.tau_max:.3g} {c.b:.3g}: {str(r)[:120]}" for c, r in failed]
    for c, res in converged:
        assert res.solver.status == "converged"
        assert np.all(np.isfinite(res.u)) and np.all(np.isfinite(res.body["v"]))
        np.testing.assert_allclose(res.contact["v3"], res.contact["u3"], atol=1e-12)
        assert res.solver.residual_history[-1] < 1e-10
        check_returned_fields(c, res)
    unexpected = [(c.nu_F, c.tau_max, c.b, repr(r)[:200]) for c, r in failed
                  if not expected_failure(c, r)]
    assert not unexpected, unexpected
    for c, exc in failed:
        assert exc.result is not None and exc.result.solver.status == "failed"
    # the sample's low-friction circles lie above the capstan bound and fail (the body slides)
    assert len(failed) >= 1


def test_capstan_classification():
    """The classifier of the random test: above the capstan bound or diagnosed as exceeded
    friction capacity is expected, anything else (e.g. a solver that always raises) is not."""
    from shellfriction import Case

    low = Case(N2=21, N3=7, N3_body=5, nu_F=0.1, tau_max=2.0)       # 2 > e^{0.1π} ≈ 1.37
    high = Case(N2=21, N3=7, N3_body=5, nu_F=1.0, tau_max=2.0)      # 2 < e^{π}
    assert capstan_bound(0.1) == pytest.approx(1.3691, abs=1e-4)
    assert expected_failure(low, ConvergenceError("stalled"))
    assert not expected_failure(high, ConvergenceError("stalled"))
    assert expected_failure(high, ConvergenceError(
        "... the friction capacity is probably exceeded (no static equilibrium) ..."))
    assert not expected_failure(low, np.linalg.LinAlgError("singular matrix"))
    with pytest.raises(ConvergenceError) as ei:
        tb.solve(low)
    # the diagnosis names the capstan bound and the ratio
    assert "no static equilibrium exists" in str(ei.value)
    assert "1.369" in str(ei.value) and "= 2 " in str(ei.value)


from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(nu_F=st.floats(0.1, 10.0), ratio=st.floats(1.0, 2.0), h=st.floats(1 / 32, 1 / 4),
       E=st.floats(1000.0, 64000.0), nu=st.floats(0.0, 0.475), b=st.floats(1.6, 3.6))
def test_random_valid_cases_converge_or_fail_cleanly(nu_F, ratio, h, E, nu, b):
    """Property test: any valid case either converges (finite fields, v³ = u³, the returned
    fields satisfy the discrete equations) or raises a
    ConvergenceError that is physically expected (see :func:`expected_failure`). The converged
    fraction is asserted on the deterministic sample above."""
    from shellfriction import Case

    c = Case(N2=21, N3=7, N3_body=5, nu_F=nu_F, tau_max=ratio, h=h, E=E, nu=nu, b=b)
    try:
        res = tb.solve(c)
    except ConvergenceError as exc:
        assert exc.result is not None and exc.result.solver.status == "failed"
        assert expected_failure(c, exc), str(exc)
        return
    assert res.solver.status == "converged"
    assert np.all(np.isfinite(res.u)) and np.all(np.isfinite(res.body["v"]))
    np.testing.assert_allclose(res.contact["v3"], res.contact["u3"], atol=1e-12)
    assert res.solver.residual_history[-1] < 1e-10
    check_returned_fields(c, res)


def test_q2p1_interface_pressure_is_smooth():
    """The pressure lambda / area on the contact uses the element's own consistent face weights
    (Simpson's for q2p1): with the trapezoid weights a q2p1 pressure alternated by a factor 2
    between vertex and mid-side nodes."""
    from shellfriction import Case, solve

    for element in ("q1", "q2p1"):
        r = solve(Case(N2=41, N3=11, N3_body=5, element=element), model="two-body")
        p = np.asarray(r.contact["pressure"])
        wiggle = np.abs(p[1:-1] - (p[:-2] + p[2:]) / 2)[5:-5].max() / np.abs(p).max()
        assert wiggle < 0.01, (element, wiggle)


def test_newton_stops_when_its_line_search_collapses_and_skips_the_last_jacobian():
    """R(x) = x^2 + 1 has no root: from x = 0.1 the steps shrink below 1/32 without progress,
    and with ``tiny_steps`` the method stops after 3 of them instead of running its budget; on
    a problem it solves, the Jacobian is formed once per step taken, not at the answer."""
    calls = {"jac": 0}

    def nope(x, jacobian=True):
        calls["jac"] += jacobian
        return np.array([x[0] ** 2 + 1.0]), (np.array([[2.0 * x[0]]]) if jacobian else None)

    plain = newton(nope, np.array([0.1]), max_iter=40)
    quick = newton(nope, np.array([0.1]), max_iter=40, tiny_steps=3)
    assert not plain.converged and not quick.converged
    assert "step lengths below" in quick.message and quick.iterations < plain.iterations
    assert quick.iterations <= 6

    def square(x, jacobian=True):
        calls["jac"] += jacobian
        return x ** 2 - 4.0, (sp.diags(2.0 * x) if jacobian else None)

    calls["jac"] = 0
    res = newton(square, np.array([3.0, 1.0]), tol=1e-12)
    assert res.converged and np.allclose(res.x, 2.0)
    assert calls["jac"] == res.iterations


# ------------------------------------------------------------------ 9. the solver's record
def test_the_result_records_the_tolerance_it_was_solved_to():
    """``extra["tol"]`` is the tolerance Newton was given (it once said 1e-10 whatever was
    used), and the last scaled residual is below it."""
    c = make_case()
    for tol in (1e-8, 1e-11):
        for res in (tb.solve_condensed(c, tol=tol), tb.solve(c, tol=tol)):
            assert res.extra["tol"] == tol
            assert res.solver.residual_history[-1] < tol


# ------------------------------------------------------------------ 10. 3D, free ends
def _both_bodies(case):
    """The two bodies of a case, assembled here from the elements (their free DOFs and the
    body's load vector), for a residual check independent of the interface solver."""
    from shellfriction.fem.elasticity import ElasticBody, lame
    from shellfriction.models.model_a import fixed_dofs, foundation_grid

    chart = case.chart()
    fnd = ElasticBody(chart, foundation_grid(case), *lame(case.E_bar, case.nu_bar),
                      element=case.element_of())
    bdy = ElasticBody(chart, tb.body_grid(case), *lame(case.E, case.nu),
                      element=case.element_of("body"))
    free_F = np.setdiff1d(np.arange(fnd.n_dofs), fixed_dofs(fnd.grid, case.ends))
    free_B = np.setdiff1d(np.arange(bdy.n_dofs), tb.body_fixed_dofs(bdy.grid, case.ends))
    return fnd, bdy, free_F, free_B, tb.body_loads(case, bdy)


def _equilibrium_defects(case, U, V) -> dict:
    """Relative defects of the two-body equilibrium at the full displacement vectors U, V (of
    the foundation and the body): the foundation's free rows off the interface (K_F U = 0), the
    body's free rows off the interface (K_B V = f_B), the interface forces equal and opposite
    (the rows of the shared face nodes sum to zero) and the normal continuity v³ = u³."""
    fnd, bdy, free_F, free_B, fB = _both_bodies(case)
    rF = fnd.K @ U
    rB = bdy.K @ V - fB
    d = fnd.dim
    topF = np.concatenate([fnd.grid.face("top").nodes + k * fnd.grid.n_nodes for k in range(d)])
    botB = np.concatenate([bdy.grid.face("bottom").nodes + k * bdy.grid.n_nodes
                           for k in range(d)])
    faceF = np.isin(topF, free_F)
    scale = np.linalg.norm(fB[free_B])
    nN = fnd.grid.face("top").nodes.size
    return dict(foundation=np.linalg.norm(rF[np.setdiff1d(free_F, topF)]) / scale,
                body=np.linalg.norm(rB[np.setdiff1d(free_B, botB)]) / scale,
                interface=np.linalg.norm((rF[topF] + rB[botB])[faceF]) / scale,
                normal=np.max(np.abs(V[botB[-nN:]] - U[topF[-nN:]]))
                / np.max(np.abs(U[topF[-nN:]])))


@pytest.mark.parametrize("law", ["kikuchi-oden", "coulomb"])
def test_3d_free_ends_with_axial_tension_are_in_equilibrium(law):
    """3D, free ends x¹ = ±ℓ/2 pulled by τ_axial: at the returned fields both bodies'
    assembled equations hold away from the interface, the interface forces on the two bodies
    are equal and opposite, and v³ = u³; a body field with its u¹ tripled is caught."""
    case = Case(dim=3, N1=5, N2=13, N3=5, N3_body=3, length=2.0, ends="free",
                tau_axial=0.5, nu_F=0.3)
    res = tb.solve(case, friction_law=law)
    assert res.solver.status == "converged"
    assert 0 < res.contact["state"].sum() < res.contact["state"].size   # stick and slip
    U, V = res.u.reshape(-1), res.body["v"].reshape(-1)
    defects = _equilibrium_defects(case, U, V)
    assert max(defects.values()) < 1e-8, defects
    wrong = res.body["v"].copy()
    wrong[0] *= 3.0
    assert np.abs(wrong[0]).max() > 0
    bad = _equilibrium_defects(case, U, wrong.reshape(-1))
    assert bad["body"] > 1e-3, bad
