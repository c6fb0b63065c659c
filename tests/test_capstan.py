"""Model B wherever a static equilibrium exists, and honest where none does: the capstan family
(a thin soft body over a stiff foundation on a circle and on ellipses, near the Euler-Eytelwein
bound exp(nu_F theta)), fully sliding and nearly incompressible cases, the 3D plane-strain limit,
and the exact Coulomb law on the paper's Fig. 5 case against an independent implementation of
the Alart-Curnier system on the full sparse plane problem."""

import math

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spl

from shellfriction import Case
from shellfriction.contact.capstan import capstan
from shellfriction.models.model_b import solver as tb
from shellfriction.verification import model_b_full as tbs
from shellfriction.verification import model_b_full_solve as oracle
from shellfriction.errors import ConvergenceError
from shellfriction.solvers.cone.socqp import solve_socqp
from test_two_body import check_returned_fields

LAWS = ("coulomb", "kikuchi-oden")
#: the capstan family: a thin soft body (E = 8000 Pa, h = 0.02 m) over a stiff foundation
THIN = dict(E_bar=1e6, E=8000.0, h=0.02, nu_F=0.2, a=2.0, b=2.0, N2=101, N3=21, N3_body=5)


def thin(**kw) -> Case:
    return Case(**{**THIN, **kw})


def bound(nu_F) -> float:
    """The capstan bound of a semi-ellipse (turning angle pi), computed here independently."""
    return math.exp(nu_F * math.pi)


def solve(case, law):
    return tb.solve(case, friction_law=law)


# ============================================================== the independent exact Coulomb law
def alart_curnier_sparse(case, X0=None, tol=1e-11, max_iter=40):
    """The exact Coulomb law on the full sparse plane system of :mod:`model_b_full` (every
    unknown of both bodies and the multipliers, not the condensed interface), written here from
    the equations: unknowns (y, q) with y the sparse solver layout (the body's bottom v^2
    replaced by w = v^2 - u^2) and q_k the generalised friction force on the body's v^2_k,

        A_y y - F + E_u2 q - E_v2 q = 0,
        C_k = q_k - Pi_[-r_k, r_k](q_k - rho s_k) = 0,   s_k = phi_k w_k,  r_k = nu_F phi_k lam_k^+

    (stick: s_k = 0, |q_k| <= r_k; slip: q_k = -r_k sign(s_k)), solved by semismooth Newton with
    backtracking from X0 or from the bonded solution. Returns a dict with the fields, the
    sliding mask, the merit history and the system."""
    S = tbs.assemble(case)
    n, N = S.n, S.N2
    if X0 is None:
        y0 = S.to_solver(tbs.bonded_solution(S))
        q0 = (S.Ay @ y0 - S.F)[S.iv2]                    # the shear the bonded solution carries
        X0 = np.concatenate([y0, q0])
    rho = float(np.mean(np.abs(S.Ay.diagonal()[S.iv2]))) / float(np.mean(S.phi)) ** 2
    k = np.arange(N)

    def parts(X):
        y, q = X[:n], X[n:]
        s = S.phi * y[S.iv2]
        lam = y[S.il]
        r = S.nu_F * S.phi * np.maximum(lam, 0.0)
        v = q - rho * s
        out = np.abs(v) > r
        return y, q, lam, v, out, np.where(out, r * np.sign(v), v)

    def F(X):
        y, q, lam, v, out, P = parts(X)
        R = S.Ay @ y - S.F
        R[S.iu2] += q
        R[S.iv2] -= q
        return np.concatenate([R, q - P])

    def J(X):
        y, q, lam, v, out, P = parts(X)
        D = (~out).astype(float)
        dr = np.where(out, np.sign(v), 0.0) * S.nu_F * S.phi * (lam > 0)
        rows = np.concatenate([S.iu2, S.iv2, n + k, n + k, n + k])
        cols = np.concatenate([n + k, n + k, n + k, S.iv2, S.il])
        vals = np.concatenate([np.ones(N), -np.ones(N), 1.0 - D, rho * D * S.phi, -dr])
        B = sp.csr_matrix((vals, (rows, cols)), shape=(n + N, n + N))
        return (sp.bmat([[S.Ay, None], [None, sp.csr_matrix((N, N))]]) + B).tocsc()

    def merit(X):
        R = F(X)
        return float(np.hypot(S.scaled_norm(R[:n]), np.linalg.norm(R[n:]) / S.f_scale))

    X = np.array(X0, float)
    hist = [merit(X)]
    for _ in range(max_iter):
        if hist[-1] < tol:
            break
        dX = spl.spsolve(J(X), -F(X))
        a = 1.0
        while True:
            Xt = X + a * dX
            mt = merit(Xt)
            if mt < (1 - 1e-4 * a) * hist[-1] or a < 1e-4:
                break
            a *= 0.5
        X = Xt
        hist.append(mt)
    y, q, lam, v, out, P = parts(X)
    U, V, lam = S.split(S.to_physical(X[:n]))
    return dict(S=S, X=X, u=S.foundation.fields(U), q=q, lam=lam, slide=out, history=hist,
                merit=merit)


def state_of(res, S) -> np.ndarray:
    """(y, q) of a Model B result in the layout of :func:`alart_curnier_sparse`."""
    x = np.concatenate([res.u.reshape(-1)[S.free], res.body["v"].reshape(-1),
                        res.contact["multiplier"]])
    return np.concatenate([S.to_solver(x), res.contact["friction_force"]])


def paper_relative_error(a, b) -> float:
    """The paper's relative error sqrt(sum |a - b|^2) / sqrt(sum |a|^2 + |b|^2)."""
    return float(np.sqrt(np.sum((a - b) ** 2) / np.sum(a ** 2 + b ** 2)))


# ============================================================== the cone QP of the Tresca step
def test_socqp_closed_form_tresca_problems():
    """min 1/2 a|s|^2 - b.s + g|s| has s = b/|b| max(|b| - g, 0)/a (a disk in 2D, an interval in
    1D): the cone QP (cone (r, s), cost g r) reproduces it for mixed cone dimensions, a free
    block and a singular quadratic form on the cones' first components."""
    rng = np.random.default_rng(7)
    dims = [2, 3, 3, 2, 2, 3]
    m = sum(dims)
    a = rng.uniform(0.5, 3.0, len(dims))
    b = [rng.standard_normal(d - 1) * 2 for d in dims]
    g = rng.uniform(0.2, 2.5, len(dims))
    n = m + 2                                       # plus two free variables: 1/2 c x^2 - f x
    P = np.zeros((n, n))
    q = np.zeros(n)
    o = 0
    expect = []
    for j, d in enumerate(dims):
        P[o + 1:o + d, o + 1:o + d] = a[j] * np.eye(d - 1)
        q[o] = -g[j]
        q[o + 1:o + d] = b[j]
        nb = np.linalg.norm(b[j])
        expect.append(b[j] / nb * max(nb - g[j], 0.0) / a[j])
        o += d
    P[m, m], P[m + 1, m + 1], q[m], q[m + 1] = 2.0, 4.0, 1.0, -3.0
    res = solve_socqp(P, q, dims, tol=1e-11)
    assert res.converged
    o = 0
    stuck = 0
    for j, d in enumerate(dims):
        s = res.x[o + 1:o + d]
        np.testing.assert_allclose(s, expect[j], atol=1e-7 * max(1.0, np.abs(expect[j]).max()))
        assert res.x[o] == pytest.approx(np.linalg.norm(s), abs=1e-7)      # r = |s| at optimum
        stuck += int(np.linalg.norm(expect[j]) == 0.0)
        o += d
    np.testing.assert_allclose(res.x[m:], [0.5, -0.75], rtol=1e-9)
    assert 0 < stuck < len(dims)                    # both stick and slip cones in the sample
    # multipliers: lam in the cone, P x - q = [lam; 0], complementarity
    rd = P @ res.x - q
    np.testing.assert_allclose(rd[:m], res.lam, atol=1e-7 * np.abs(q).max())
    o = 0
    for d in dims:
        L = res.lam[o:o + d]
        assert L[0] >= np.linalg.norm(L[1:]) - 1e-9
        assert abs(L @ res.x[o:o + d]) < 1e-7
        o += d


def test_socqp_axis_elimination_takes_the_same_steps():
    """With zero rows of P on the cones' axes (the Tresca problem) the interior-point method
    factorises the matrix with those components eliminated: the iterates are the same as with
    the full matrix, here for a dense coupling of mixed cones and free variables."""
    rng = np.random.default_rng(3)
    dims = [2, 3, 2, 3, 2]
    n = sum(dims) + 3
    tails = np.setdiff1d(np.arange(n), np.cumsum([0] + dims[:-1]))
    B = rng.standard_normal((tails.size, tails.size))
    P = np.zeros((n, n))
    P[np.ix_(tails, tails)] = B @ B.T + 0.1 * np.eye(tails.size)
    q = rng.standard_normal(n)
    q[np.cumsum([0] + dims[:-1])] = -rng.uniform(0.2, 1.0, len(dims))     # the bounds g
    full = solve_socqp(P, q, dims, tol=1e-11, eliminate=False)
    red = solve_socqp(P, q, dims, tol=1e-11)
    assert full.converged and red.converged and full.iterations == red.iterations
    np.testing.assert_allclose(red.x, full.x, rtol=0, atol=1e-9 * np.abs(full.x).max())
    big = np.asarray(full.history) > 1e-7              # above the rounding floor
    np.testing.assert_allclose(np.asarray(red.history)[big], np.asarray(full.history)[big],
                               rtol=1e-5)


def test_socqp_unbounded_problem_is_not_reported_converged():
    """min -b s + g |s| with |b| > g (no quadratic term: the rigid rotation of a circle with too
    little friction) is unbounded: not converged, and the iterates grow."""
    res = solve_socqp(np.zeros((2, 2)), np.array([-1.0, 2.0]), [2], max_iter=60)
    assert not res.converged and res.x_growth > 1e3


def test_tresca_step_is_optimal_for_its_bounds():
    """The Tresca solution of a real interface (capstan circle, ratio 1.5, the bonded solution's
    bounds) satisfies its optimality conditions, recomputed here from A, b: t = b - A s with
    |t_k| <= g_k, t_k = g_k s_k/|s_k| where s_k != 0; and the regularising spring is the only
    stiffness of the rigid rotation (A0 singular to rounding)."""
    from shellfriction.models.model_b.tresca import SlipProblem

    case = thin(tau_max=1.5)
    I = _interface(case)
    P = SlipProblem(I)
    ev = np.linalg.eigvalsh(P.A0)
    assert ev[0] < 1e-12 * ev[-1]                    # the rotation about the centre
    g = P.bounds(I.normal_force(np.zeros(I.nW)))     # the bonded solution's
    g = np.maximum(g, 0.2 * g.max())                 # enough friction everywhere to hold
    s, rec = P.solve(g)
    assert rec.converged
    t = P.b() - P.A @ s
    scale = g.max()
    assert np.all(np.abs(t) <= g + 1e-6 * scale)
    sl = np.abs(s) > 1e-6 * np.abs(s).max()
    np.testing.assert_allclose(t[sl], g[sl] * np.sign(s[sl]), atol=1e-6 * scale)
    assert 0 < sl.sum() < s.size


def test_huber_fixed_point_gives_the_kikuchi_oden_solution():
    """The fixed point with the Kikuchi-Oden (Huber) Tresca problem (the last resort of the
    regularised law) alone, at eps = 1e-4 m where the regularised solution differs from Coulomb
    (a quarter of the nodes on the stick branch), reaches the Kikuchi-Oden solution of the
    default path: its Newton polish converges and the stick/slip states and slips agree."""
    from shellfriction.models.model_b.step import interface_newton
    from shellfriction.models.model_b.tresca import fixed_point

    case = thin(tau_max=1.5, epsilon=1e-4)
    I = _interface(case, law="kikuchi-oden")
    fp = fixed_point(I, lambda z0: interface_newton(I, z0, 1e-10, 12), eps=I.eps)
    assert fp.z is not None, fp.message
    assert any(st.get("polished") for st in fp.steps)
    res = solve(case, "kikuchi-oden")
    w, _ = I.split(fp.z)
    s = I.R @ w
    np.testing.assert_allclose(s, res.contact["gap"], rtol=0,
                               atol=1e-8 * np.abs(res.contact["gap"]).max())
    stick = np.abs(s) < I.eps
    np.testing.assert_array_equal(stick, res.contact["state"] == 0)
    assert 0.1 < stick.mean() < 0.9


def _interface(case, law="coulomb"):
    """The condensed interface problem of a case, in its own units."""
    return tb.assemble(case, law).I


# ============================================================== the capstan circle
@pytest.fixture(scope="module")
def circle_results():
    out = {}
    for law in LAWS:
        for r in (1.2, 1.5, 1.8, 1.86):
            out[law, r] = solve(thin(tau_max=r), law)
    return out


@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize("ratio", [1.2, 1.5, 1.8, 1.86])
def test_capstan_circle_below_the_bound_converges(circle_results, law, ratio):
    """Below exp(0.2 pi) = 1.874 (1.86 is 0.993 of it) the thin body on the circle converges for
    both laws; the returned fields solve the discrete equations; the membrane capstan solution
    holds: one stick point at x2* = -ln(ratio)/(2 nu_F) (within 1.5 node spacings), the
    contact pressure p = h tau exp(-nu_F (pi/2 -+ x2)) / R of the tension arriving from each end
    (within 5 % away from the ends), and the shear traction at nu_F p on every sliding node."""
    case = thin(tau_max=ratio)
    res = circle_results[law, ratio]
    assert res.solver.status == "converged" and res.solver.residual_history[-1] < 1e-10
    # the bonded Newton fails here: the fixed point on the friction bounds found it
    assert "tresca-fixed-point" in res.solver.method or "coulomb-predictor" in res.solver.method
    check_returned_fields(case, res)
    ct = res.contact
    x2 = ct["x2"]
    dx = x2[1] - x2[0]
    stick = np.flatnonzero(ct["state"] == 0)
    star = -math.log(ratio) / (2 * case.nu_F)
    assert stick.size in (1, 2) and np.all(np.abs(x2[stick] - star) < 1.5 * dx), (x2[stick], star)
    R, h, nu = case.a, case.h, case.nu_F
    lever = 1.0 + h / (2 * R)                        # the end tractions act at mid-thickness
    p = np.where(x2 > star, h * ratio * case.tau_0 / R * np.exp(-nu * (np.pi / 2 - x2) / lever),
                 h * case.tau_0 / R * np.exp(-nu * (np.pi / 2 + x2) / lever))
    inner = slice(3, -3)
    assert np.max(np.abs(ct["pressure"] - p)[inner]) < 0.05 * p.max()
    sl = ct["state"] == 1
    np.testing.assert_allclose(np.abs(ct["traction"][sl]), nu * ct["pressure"][sl], rtol=1e-6)
    assert 0.98 < res.limiting_fraction() < 1.0


def test_capstan_circle_coulomb_solves_the_independent_sparse_system(circle_results):
    """The condensed exact-Coulomb solutions solve the independently written Alart-Curnier
    system on the full sparse problem (scaled residual at rounding level), and Kikuchi-Oden at
    eps = 1e-10 m equals Coulomb up to O(eps) (measured 4e-11 m, 4e-8 of the largest body
    displacement), with the same stick/slip states."""
    for r in (1.2, 1.86):
        case = thin(tau_max=r)
        res = circle_results["coulomb", r]
        ac = alart_curnier_sparse(case, max_iter=0)
        assert ac["merit"](state_of(res, ac["S"])) < 1e-9
        ko = circle_results["kikuchi-oden", r]
        np.testing.assert_allclose(ko.body["v"], res.body["v"], rtol=0, atol=10 * case.epsilon)
        np.testing.assert_array_equal(ko.contact["state"], res.contact["state"])


@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize("b, ratio", [(2.0, 1.9), (2.0, 2.5), (2.6, 1.9), (1.6, 2.5)])
def test_capstan_above_the_bound_says_no_equilibrium(law, b, ratio):
    """Above the bound: ConvergenceError with the one-line message naming the ratio, the bound
    and the turning angle; the partial result is marked failed. On the circle the fixed point
    ends in rigid sliding held by the regularising spring; on the ellipses the linear model
    'holds' the body only by its elastic resistance to sliding along the profile."""
    case = thin(b=b, tau_max=ratio)
    with pytest.raises(ConvergenceError) as ei:
        solve(case, law)
    msg = str(ei.value)
    assert "no static equilibrium exists" in msg and "\n" not in msg
    assert f"= {ratio:.4g} exceeds the capstan bound exp(nu_F theta) = 1.874" in msg
    assert "theta = 3.142 rad" in msg
    assert ei.value.result is not None and ei.value.result.solver.status == "failed"
    if b == 2.0:
        dg = ei.value.result.extra["diagnosis"]
        assert dg["rigid_sliding"] and dg["stick_nodes"] == 0 and dg["spring_share"] > 1e-3
    elif ratio == 1.9:             # the linear model's solution exists: it slides as a whole
        assert "slides one way" in msg


@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize("b, nu_F", [(2.6, 0.1), (1.6, 0.5), (2.0, 0.5), (2.6, 0.5)])
def test_capstan_family_at_097_of_the_bound_converges(law, b, nu_F):
    """Circle and ellipses, nu_F = 0.1 and 0.5, at 0.97 exp(nu_F pi): converged, the returned
    fields solve the discrete equations, at most two stick nodes (the rest at the Coulomb
    bound)."""
    case = thin(b=b, nu_F=nu_F, tau_max=0.97 * bound(nu_F))
    res = solve(case, law)
    assert res.solver.status == "converged"
    check_returned_fields(case, res)
    assert np.sum(res.contact["state"] == 0) in (1, 2)


# ============================================================== other hard families
@pytest.mark.parametrize("law", LAWS)
def test_fully_sliding_soft_body_converges(law):
    """nu_F = 0.3, a soft thick body on an ellipse (b = 1.8, E = 2000, nu = 0.2, h = 0.2,
    nu_bar = 0.45, ratio 1.5): every node but one slides, with slips of both signs (not a rigid
    sliding), and the fields solve the discrete equations."""
    case = Case(b=1.8, E=2000.0, nu=0.2, h=0.2, nu_F=0.3, nu_bar=0.45, tau_max=1.5, N2=101,
                N3=21, N3_body=5)
    res = solve(case, law)
    assert res.solver.status == "converged"
    check_returned_fields(case, res)
    assert res.limiting_fraction() > 0.98
    gap = res.contact["gap"]
    assert gap.min() < 0 < gap.max()


@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize("kw", [dict(), dict(E_bar=1e6, E=8000.0, h=0.02, nu_F=0.2, tau_max=1.8)])
def test_nearly_incompressible_materials_converge(law, kw):
    """nu_bar = nu = 0.49 on the paper's case and on the capstan circle at 1.8."""
    case = Case(nu_bar=0.49, nu=0.49, N2=101, N3=21, N3_body=5, **kw)
    res = solve(case, law)
    assert res.solver.status == "converged"
    check_returned_fields(case, res)


#: cases of a random sample (150 x 2 laws on 41 x 11 x 5) that the bonded Newton and Picard's
#: fixed point did not solve: high friction, large ratios; a period-2 oscillation of Picard, a
#: node in tension at the low-tension end
HARD = [dict(b=2.2502, nu_F=1.7585, tau_max=35.9198, h=0.0948, E=51323.986, E_bar=1e6,
             nu=0.2711, nu_bar=0.3299),
        dict(b=2.0, nu_F=6.5857, tau_max=106.9549, h=0.2203, E=42192.6917, E_bar=1000.0,
             nu=0.4694, nu_bar=0.1024),
        dict(b=2.9578, nu_F=3.3541, tau_max=55.8652, h=0.1807, E=8171.5527, E_bar=1e6,
             nu=0.2457, nu_bar=0.2509)]


@pytest.mark.parametrize("kw", HARD)
def test_hard_high_friction_cases_converge_for_both_laws(kw):
    """Both laws converge (the returned fields solve the discrete equations) and agree to
    O(eps): through the Newton fixed point on the bounds, from the Kikuchi-Oden solution, or
    along the eps-continuation."""
    case = Case(N2=41, N3=11, N3_body=5, **kw)
    ko = solve(case, "kikuchi-oden")
    co = solve(case, "coulomb")
    for res in (ko, co):
        assert res.solver.status == "converged"
        check_returned_fields(case, res)
    assert np.max(np.abs(co.u - ko.u)) < 1e-6 * np.max(np.abs(ko.u))
    np.testing.assert_array_equal(co.contact["state"], ko.contact["state"])


@pytest.mark.parametrize("law", LAWS)
def test_eps_continuation_solves_where_the_other_starts_fail(law):
    """HARD[2] (high friction, interface nodes in tension at both ends): the bonded start, the
    other law's solution and the fixed point on the friction bounds all fail; the
    eps-continuation from the displacement scale (for Coulomb followed by Newton from its
    solution) converges, to the solution of the independent sparse oracle's eps-continuation
    (the same Kikuchi-Oden equations), with the same stick/slip states."""
    case = Case(N2=41, N3=11, N3_body=5, **HARD[2])
    res = solve(case, law)
    assert res.solver.status == "converged"
    assert res.solver.method == ("newton+eps-continuation+condensed" if law == "kikuchi-oden"
                                 else "newton+eps-continuation-predictor+condensed")
    stages = [st["stage"] for st in res.extra["stages"]]
    assert "tresca" in stages and "eps-continuation" in stages
    check_returned_fields(case, res)
    ref = oracle.solve(case)
    assert ref.solver.method == "newton+eps-continuation"
    np.testing.assert_allclose(res.u, ref.u, rtol=0, atol=1e-7 * np.abs(ref.u).max())
    np.testing.assert_array_equal(res.contact["state"], ref.contact["state"])
    assert res.contact["in_tension"].any()


def test_rigid_sliding_limit_is_sharp_and_grid_converged():
    """A thick soft body on the circle (random sample) fails as rigid sliding at 0.80 of the thin
    bound: its existence limit, by bisection on 41 x 11 and 81 x 21 nodes, is the same 27.5 (below
    the failing 28.98 and below the thin-body bound 36.1 and the lever estimate 31.7), every
    ratio above it fails as rigid sliding and every ratio below converges."""
    kw = dict(b=2.0, nu_F=1.1414, h=0.1483, E=6935.4312, E_bar=1000.0, nu=0.031, nu_bar=0.3821)
    limits = []
    for N2, N3 in ((41, 11), (81, 21)):
        lo, hi = 20.0, 30.0
        for _ in range(6):
            mid = 0.5 * (lo + hi)
            try:
                solve(Case(tau_max=mid, N2=N2, N3=N3, N3_body=5, **kw), "coulomb")
                lo = mid
            except ConvergenceError as exc:
                assert "rigid sliding mode" in str(exc), str(exc)
                hi = mid
        limits.append(0.5 * (lo + hi))
    assert abs(limits[0] - limits[1]) < 0.4 and 27.0 < limits[1] < 28.0, limits


def test_thick_body_holds_less_than_the_thin_body_bound():
    """The paper's materials (h = 0.125 m) on the circle, nu_F = 0.5: the end tractions act
    about h/2 above the contact surface, so the body holds less than exp(nu_F pi) (measured
    limit 0.943 of it, the lever estimate exp(nu_F pi / (1 + h/(2R))) = 0.954 of it). At 0.93 it
    converges; at 0.97 the failure says that no static equilibrium exists along the rigid
    sliding mode, below the thin-body bound, and gives the thickness estimate."""
    B = bound(0.5)
    base = Case(nu_F=0.5, N2=101, N3=21, N3_body=5)
    res = solve(base.replace(tau_max=0.93 * B), "coulomb")
    assert res.solver.status == "converged"
    c = capstan(base)
    assert c["bound_thick"] == pytest.approx(math.exp(0.5 * math.pi / (1 + 0.125 / 4)), rel=1e-4)
    for law in LAWS:
        with pytest.raises(ConvergenceError) as ei:
            solve(base.replace(tau_max=0.97 * B), law)
        msg = str(ei.value)
        assert "no static equilibrium exists: friction cannot hold the body along its rigid " \
               "sliding mode" in msg
        assert "below the thin-body capstan bound exp(nu_F theta) = 4.81" in msg
        assert f"about {c['bound_thick']:.4g}" in msg


def test_plane_strain_limit_in_3d_equals_the_plane_solution():
    """3D with symmetric ends (u1 = 0) on the capstan circle at 1.5, both laws, through the
    fixed point (the bonded Newton fails there): the middle section equals the plane solution
    to 1e-8, with the same stick/slip states."""
    kw = dict(THIN, N2=41, N3=11, tau_max=1.5)
    for law in LAWS:
        r2 = solve(Case(**kw), law)
        r3 = solve(Case(dim=3, N1=5, ends="symmetric", **kw), law)
        assert r3.solver.method != "newton+condensed"            # the hard path
        for key in ("u2", "u3"):
            a, b = r2.contact[key], r3.contact[key][2]
            assert np.max(np.abs(a - b)) < 1e-8 * np.max(np.abs(a))
        np.testing.assert_array_equal(r3.contact["state"][2], r2.contact["state"])


def test_cli_exit_3_with_one_line_above_the_bound(capsys):
    from shellfriction.cli.commands import main

    argv = ["solve", "--model", "two-body"] + sum(
        (["--set", f"{k}={v}"] for k, v in dict(THIN, N2=41, N3=11, tau_max=2.5).items()), [])
    capsys.readouterr()
    rc = main(argv)
    out, err = capsys.readouterr()
    lines = [ln for ln in err.strip().splitlines() if ln.strip()]
    assert rc == 3
    assert len(lines) == 1 and "no static equilibrium exists" in lines[0]
    assert "2.5 exceeds the capstan bound exp(nu_F theta) = 1.874" in lines[0]


# ============================================================== the exact Coulomb law, Fig. 5
def test_exact_coulomb_on_the_paper_case_against_the_independent_sparse_solution():
    """The paper's Fig. 5 case (201 x 41 x 9): the condensed exact-Coulomb solution against the
    independent Alart-Curnier Newton on the full sparse system from its own bonded start:
    max|u2| and the paper's relative error of u2, u3 within 1.5 % (measured 1e-13), the same
    sliding nodes; the regularised (Kikuchi-Oden, eps = 1e-10 m) solution of the sparse
    formulation is as close."""
    case = Case()
    ac = alart_curnier_sparse(case)
    assert ac["history"][-1] < 1e-10 and len(ac["history"]) <= 8
    res = solve(case, "coulomb")
    u2_ind, u3_ind = ac["u"][0], ac["u"][1]
    m_ind, m = np.abs(u2_ind[:, -1]).max(), np.abs(res.contact["u2"]).max()
    assert abs(m - m_ind) < 0.015 * m_ind
    assert paper_relative_error(res.u[0], u2_ind) < 0.015
    assert paper_relative_error(res.u[1], u3_ind) < 0.015
    np.testing.assert_array_equal(res.contact["state"] == 1, ac["slide"])
    ko = oracle.solve(case)                             # the sparse formulation, eps = 1e-10
    assert abs(np.abs(ko.contact["u2"]).max() - m_ind) < 0.015 * m_ind
    assert paper_relative_error(ko.u[0], u2_ind) < 0.015


def test_regularised_solutions_converge_to_coulomb_as_eps_vanishes():
    """The paper's case on 101 x 21 x 5: the Kikuchi-Oden solutions of the sparse formulation
    for eps = 1e-4 ... 1e-9 m approach the independent exact Coulomb solution monotonically, and
    the last one is within 1e-5 of it."""
    case = Case(N2=101, N3=21, N3_body=5)
    ref = alart_curnier_sparse(case)["u"]
    path = oracle.solve_eps_path(case, [1e-4, 1e-5, 1e-6, 1e-7, 1e-9])
    errs = [paper_relative_error(p["result"].u[0], ref[0]) for p in path]
    assert all(b < a for a, b in zip(errs, errs[1:])), errs
    assert errs[0] > 1e-2 and errs[-1] < 1e-5


# ============================================================== the whole family (slow)
@pytest.mark.slow
def test_capstan_table_classification():
    """paper/capstan.py's family (2 materials x 3 profiles x nu_F 0.1/0.2/0.5 x 0.5 ... 1.03 of the
    bound x 2 laws, and the circle at 1.2 ... 2.5): every case up to 0.97 of the bound converges,
    except the paper's materials (h = 0.125 m) on the circle at nu_F = 0.5, whose body holds
    only about exp(nu_F pi / (1 + h/(2R))) (measured 0.943 of the bound) and fails with the
    rigid-sliding diagnosis; every case above the bound fails saying that no static equilibrium
    exists."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "paper" / "capstan.py"
    spec = importlib.util.spec_from_file_location("capstan_table", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    _, records = mod.table(101, 21, 5)
    assert len(records) == 12 + 2 * 3 * 3 * 4 * 2
    for r in records:
        frac = r.get("fraction_of_bound", r.get("ratio", 1.0) / bound(r["nu_F"]))
        if frac > 1.0:
            assert not r["converged"] and r["path"].startswith("no equilibrium"), r
        elif r["family"] == "paper's materials" and r["b"] == 2.0 and r["nu_F"] == 0.5 \
                and frac == 0.97:
            assert not r["converged"] and r["path"] == "no equilibrium, rigid sliding", r
        else:
            assert r["converged"], r
