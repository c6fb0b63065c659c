"""The exact cone QP (solvers.cone): KKT conditions recomputed here from (P, q, C), backends
against a known exact answer and against each other, degenerate cones, 2D cones against the
polyhedral LCP and today's condensed QP, scale invariance, a large case, failures and bad input,
and the cone algebra itself (solvers.soc)."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg  # noqa: F401  (sp.linalg)

from shellfriction.errors import ConvergenceError, ParameterError
from shellfriction.solvers.cone import soc
from shellfriction.solvers.cone.lcp import polyhedral_rows, solve_lcp
from shellfriction.solvers.cone.problem import BackendOutput, ConeProblem, ConeResult, cone_kkt
from shellfriction.solvers.cone.solve import (auto_backend, cone_backends, register_cone_backend,
                                              solve_cone)
from shellfriction.solvers.cone.ssn import ssn_solve

from helpers import load_script

BONDED, LIMITING, APEX, DEG_APEX, DEG_BOUNDARY, DEG_ZERO = range(6)
#: the state solve_cone must report for each prescribed kind (degenerate ones included)
REPORTED = {BONDED: 0, LIMITING: 1, APEX: 2, DEG_APEX: 2, DEG_BOUNDARY: 1, DEG_ZERO: 2}


# ============================================================================ test problems
def _unit(rng, k):
    u = rng.normal(size=k)
    return u / np.linalg.norm(u)


def prescribed(rng, dims, kinds, cond=1e3, dense_C=False, extra=0):
    """A problem with a known exact solution: pick (z*, lam*) per cone of the prescribed kind,
    w* with C w* = z*, then q = P w* - C^T lam*. Kinds: BONDED (z inside, lam = 0), LIMITING (both
    on the boundary, opposite directions), APEX (z = 0, lam inside), DEG_APEX (z = 0, lam on the
    boundary), DEG_BOUNDARY (z on the boundary, lam = 0), DEG_ZERO (z = lam = 0)."""
    dims = np.asarray(dims)
    m = int(dims.sum())
    n = m + extra
    z, lam = np.zeros(m), np.zeros(m)
    o = 0
    for d, k in zip(dims, kinds):
        a, b = rng.uniform(0.5, 2.0), rng.uniform(0.5, 2.0)
        u = _unit(rng, d - 1) if d > 1 else np.zeros(0)
        if d == 1:
            if k == BONDED:
                z[o] = a
            elif k in (LIMITING, APEX):
                lam[o] = b
        elif k == BONDED:
            z[o], z[o + 1:o + d] = a, rng.uniform(0.0, 0.9) * a * u
        elif k == LIMITING:
            z[o], z[o + 1:o + d] = a, a * u
            lam[o], lam[o + 1:o + d] = b, -b * u
        elif k == APEX:
            lam[o], lam[o + 1:o + d] = b, rng.uniform(0.0, 0.9) * b * u
        elif k == DEG_APEX:
            lam[o], lam[o + 1:o + d] = b, b * u
        elif k == DEG_BOUNDARY:
            z[o], z[o + 1:o + d] = a, a * u
        o += d
    if dense_C:
        C = rng.normal(size=(m, n))
    else:
        # per cone a random rotation times a diagonal in [0.5, 2]: cond(C) <= 4
        C = sp.block_diag([np.linalg.qr(rng.normal(size=(d, d)))[0] * rng.uniform(0.5, 2.0, d)
                           for d in dims], format="csr")
        if extra:
            C = sp.hstack([C, sp.csr_matrix((m, extra))]).tocsr()
    # P = H3 H2 H1 diag(1 .. cond) H1 H2 H3 with random Householder reflections H: O(n^2)
    P = np.diag(np.geomspace(1.0, cond, n)[rng.permutation(n)])
    for _ in range(3):
        v = _unit(rng, n)
        Pv = P @ v
        P = P - 2 * np.outer(v, Pv) - 2 * np.outer(Pv, v) + 4 * (v @ Pv) * np.outer(v, v)
    P = 0.5 * (P + P.T)
    if sp.issparse(C) and not extra:
        w = sp.linalg.spsolve(C.tocsc(), z)
    else:
        Cd = C.toarray() if sp.issparse(C) else C
        w = np.linalg.lstsq(Cd, z, rcond=None)[0]
    Cd = C.toarray() if sp.issparse(C) else C
    q = P @ w - Cd.T @ lam
    return ConeProblem(P, q, C, dims), w, lam


def _bench():
    """benchmarks/cone_solvers.py (its Model-A-shaped face problems)."""
    return load_script(Path(__file__).resolve().parents[1] / "benchmarks" / "cone_solvers.py")


# ======================================================= the KKT conditions, recomputed here
def kkt_here(P, q, C, dims, w, lam):
    """Unscaled KKT quantities computed cone by cone in plain Python (independent of the
    package): max cone violation of z and lam, max |z_j . lam_j|, ||Pw - q - C^T lam||_inf, and
    the scales |z|_inf, |lam|_inf, |q|_inf."""
    Cd = C.toarray() if sp.issparse(C) else np.asarray(C)
    z = Cd @ w
    vz = vl = comp = 0.0
    o = 0
    for d in dims:
        zj, lj = z[o:o + d], lam[o:o + d]
        vz = max(vz, np.linalg.norm(zj[1:]) - zj[0])
        vl = max(vl, np.linalg.norm(lj[1:]) - lj[0])
        comp = max(comp, abs(zj @ lj))
        o += d
    stat = np.abs(P @ w - q - Cd.T @ lam).max()
    return dict(primal=vz, dual=vl, comp=comp, stat=stat, z=np.abs(z).max(),
                lam=np.abs(lam).max(initial=0.0), q=np.abs(q).max())


def assert_kkt(problem, res, tol=1e-8):
    k = kkt_here(problem.P, problem.q, problem.C, problem.dims, res.w, res.lam)
    zs, fs = max(k["z"], 1e-300), max(k["q"], 1e-300)
    ls = max(k["lam"], 1e-300)
    assert k["primal"] <= tol * zs, k
    assert k["dual"] <= tol * ls, k
    assert k["comp"] <= tol * zs * ls, k
    assert k["stat"] <= tol * fs, k
    return k


def lam_scale(pr, w, lam):
    """The multiplier scale: max(|q|, |C^T lam|, |P w|) / max|C_ij| (forces over C's unit)."""
    Cd = pr.C.toarray() if sp.issparse(pr.C) else pr.C
    f = max(np.abs(pr.q).max(), np.abs(Cd.T @ lam).max(), np.abs(pr.P @ w).max())
    return f / np.abs(Cd).max()


def expected_states(kinds, dims):
    """What solve_cone must report: REPORTED per kind, and for d = 1 (the half-line, whose
    boundary is its apex) 0 when bonded, else 1."""
    return np.array([REPORTED[k] if d > 1 else (0 if k == BONDED else 1)
                     for k, d in zip(kinds, dims)])


def states_here(res, dims, rtol=1e-7):
    """Per cone: 2 if ||z_j|| <= rtol |z|, 1 if on the boundary, else 0 (recomputed here)."""
    z = res.z
    zs = np.abs(z).max()
    out, o = [], 0
    for d in dims:
        zj = z[o:o + d]
        if d > 1 and np.linalg.norm(zj) <= rtol * zs:
            out.append(2)
        elif zj[0] - np.linalg.norm(zj[1:]) <= rtol * zs:
            out.append(1)
        else:
            out.append(0)
        o += d
    return np.array(out)


# ======================================================================== ssn vs the truth
@pytest.mark.parametrize("seed, n_cones, cond", [(0, 1, 10.0), (1, 2, 1e2), (2, 7, 1e4),
                                                 (3, 40, 1e3), (4, 120, 1e6), (5, 200, 1e5)])
def test_ssn_3d_exact_and_clarabel(seed, n_cones, cond):
    """3D cones, n = 3 .. 600, all three states present (from 3 cones on): ssn reproduces the
    prescribed solution to rounding, the states exactly, and clarabel agrees to its accuracy."""
    rng = np.random.default_rng(seed)
    kinds = np.resize([BONDED, LIMITING, APEX], n_cones)
    rng.shuffle(kinds)
    pr, w, lam = prescribed(rng, [3] * n_cones, kinds, cond=cond)
    res = solve_cone(pr, "ssn")
    assert res.status == "converged" and res.method == "ssn"
    assert_kkt(pr, res)
    assert max(res.kkt.values()) <= 1e-9
    assert np.abs(res.w - w).max() <= 1e-9 * np.abs(w).max()
    assert np.abs(res.lam - lam).max() <= 1e-9 * lam_scale(pr, w, lam)
    np.testing.assert_array_equal(res.state, expected_states(kinds, pr.dims))
    np.testing.assert_array_equal(states_here(res, pr.dims), res.state)
    if n_cones >= 3:
        assert set(res.state) == {0, 1, 2}
    cl = solve_cone(pr, "clarabel", kkt_tol=1e-5)      # an interior-point answer: not exact
    assert np.abs(cl.w - res.w).max() <= 1e-5 * np.abs(res.w).max()
    assert np.abs(cl.lam - res.lam).max() <= 1e-5 * lam_scale(pr, w, lam)


@pytest.mark.parametrize("seed", range(4))
def test_degenerate_cones(seed):
    """Strict complementarity fails: z = 0 with lam on the boundary, z on the boundary with
    lam = 0, and z = lam = 0, mixed with the regular kinds and with cones of dimension 1, 2, 3."""
    rng = np.random.default_rng(100 + seed)
    N = 60
    dims = rng.integers(1, 4, N)
    kinds = rng.integers(0, 6, N)
    kinds[dims == 1] = np.where(kinds[dims == 1] > 2, 0, kinds[dims == 1])
    kinds[:6] = range(6)
    dims[:6] = 3
    pr, w, lam = prescribed(rng, dims, kinds, cond=1e3)
    res = solve_cone(pr, "ssn")
    assert_kkt(pr, res)
    assert np.abs(res.w - w).max() <= 1e-10 * np.abs(w).max()
    assert np.abs(res.lam - lam).max() <= 1e-9 * lam_scale(pr, w, lam)
    np.testing.assert_array_equal(res.state, expected_states(kinds, dims))
    ipm = solve_cone(pr, "ipm")
    assert np.abs(ipm.w - w).max() <= 1e-10 * np.abs(w).max()


def test_dense_C_and_more_unknowns_than_rows():
    """C dense and not square (n > m): only full row rank is used; the lazy column cache."""
    rng = np.random.default_rng(7)
    kinds = np.resize([BONDED, LIMITING, APEX], 30)
    pr, w, lam = prescribed(rng, [3] * 20 + [2] * 5 + [1] * 5, kinds, cond=1e3, dense_C=True,
                            extra=17)
    res = solve_cone(pr, "ssn")
    assert_kkt(pr, res)
    assert np.abs(res.w - w).max() <= 1e-10 * np.abs(w).max()
    np.testing.assert_array_equal(res.state, expected_states(kinds, pr.dims))


# ============================================== the globalisation, measured on many problems
def test_globalisation_record():
    """From lam = 0, without the fallback: random problems (dimensions 1-3, condition numbers
    1e1 .. 1e8, degenerate cones) and Model-A-shaped face problems all converge to 1e-10, and the
    last iterations are unit Newton steps (the local quadratic phase)."""
    rng = np.random.default_rng(2024)
    its, n_run = [], 0
    for trial in range(40):
        N = int(rng.integers(1, 80))
        dims = rng.integers(1, 4, N) if trial % 2 else np.full(N, 3)
        kinds = rng.integers(0, 6 if trial % 3 == 0 else 3, N)
        pr, w, lam = prescribed(rng, dims, kinds, cond=10.0 ** rng.uniform(1, 8))
        out = ssn_solve(pr, fallback=False)
        assert out.method == "ssn", (trial, out.method)
        its.append(out.iterations)
        n_run += 1
    bench = _bench()
    for N1, N2, kw in [(1, 65, {}), (1, 129, dict(nu_F=1.0)), (5, 17, {}), (9, 33, {}),
                       (9, 33, dict(lift=0.0, f3=-0.02))]:
        pr = ConeProblem(*bench.face_problem(N1, N2, **kw))
        out = ssn_solve(pr, fallback=False)
        assert out.method == "ssn", (N1, N2, kw, out.method)
        assert out.history[-1]["residual"] <= 1e-10
        assert [h.get("step") for h in out.history[-3:-1]] == [1.0, 1.0]
        its.append(out.iterations)
        n_run += 1
    assert n_run == 45
    assert max(its) <= 60, its


# =================================================================== 2D cones: ssn == lcp
def solve_condensed_qp(S, w0, Gc, max_iter: int = 200):
    """The 2D method of record, verbatim from solvers.schur.solve_condensed_qp (as it was until
    commit 1ad2df8): the dual LCP r = Gc w0 - W mu <= 0, W = Gc S^-1 Gc^T, by solve_lcp."""
    import scipy.linalg as sla

    cS = sla.cho_factor(S)
    Z = sla.cho_solve(cS, Gc.T)
    W = Gc @ Z
    W = 0.5 * (W + W.T)
    mu, it, hist, method = solve_lcp(Gc @ w0, lambda js: W[:, js], max_iter)
    w = w0 - Z @ mu
    return w, mu, mu > 0, it, hist, method


def _row_2d(N2, nu_F=0.3, b=1.8):
    """A 2D contact row in today's convention: P from the benchmark's 1 x N2 face, Gc with rows
    2k: 2 nu_F u3 + phi u2, 2k+1: 2 nu_F u3 - phi u2 (friction.DisplacementCone) acting on
    w = [u2 (N2), u3 (N2)], phi the semi-ellipse metric factor; the same as cones."""
    bench = _bench()
    P, q, _, _ = bench.face_problem(1, N2, nu_F=nu_F)
    perm = np.concatenate([np.arange(0, 2 * N2, 2), np.arange(1, 2 * N2, 2)])
    S = P[np.ix_(perm, perm)]
    qs = q[perm]
    x2 = np.linspace(-np.pi / 2, np.pi / 2, N2)
    phi = np.sqrt((2.0 * np.sin(x2)) ** 2 + (b * np.cos(x2)) ** 2)
    Gc = np.zeros((2 * N2, 2 * N2))
    k = np.arange(N2)
    Gc[2 * k, k], Gc[2 * k, N2 + k] = phi, 2 * nu_F
    Gc[2 * k + 1, k], Gc[2 * k + 1, N2 + k] = -phi, 2 * nu_F
    C = np.zeros_like(Gc)
    C[0::2] = -(Gc[0::2] + Gc[1::2]) / 2                # z0 = -2 nu_F u3
    C[1::2] = (Gc[0::2] - Gc[1::2]) / 2                 # z1 = phi u2
    return S, qs, Gc, C


@pytest.mark.parametrize("N2, nu_F", [(33, 0.3), (129, 0.3), (129, 1.0), (257, 0.3)])
def test_2d_ssn_lcp_clarabel_and_condensed_qp(N2, nu_F):
    S, q, Gc, C = _row_2d(N2, nu_F)
    pr = ConeProblem(S, q, C, [2] * N2)
    G, _ = polyhedral_rows(pr)
    np.testing.assert_allclose(G, Gc, rtol=0, atol=1e-15)   # the transform is today's rows
    lcp = solve_cone(pr, "lcp")
    ssn = solve_cone(pr, "ssn")
    assert auto_backend(pr) == "lcp" and solve_cone(pr).backend == "lcp"
    scale = np.abs(lcp.w).max()
    assert np.abs(ssn.w - lcp.w).max() <= 1e-11 * scale
    np.testing.assert_array_equal(ssn.state, lcp.state)
    assert set(lcp.state) == {0, 1, 2}
    assert_kkt(pr, lcp)
    assert_kkt(pr, ssn)
    # today's method on the same data (w0 = S^-1 q by the same Cholesky)
    import scipy.linalg as sla

    w0 = sla.cho_solve(sla.cho_factor(S), q)
    w_today, mu, active, *_ = solve_condensed_qp(S, w0, Gc)
    assert np.abs(lcp.w - w_today).max() <= 1e-12 * scale
    lam_today = np.zeros(2 * N2)
    lam_today[0::2] = mu[0::2] + mu[1::2]
    lam_today[1::2] = -mu[0::2] + mu[1::2]
    assert np.abs(lcp.lam - lam_today).max() <= 1e-12 * np.abs(lam_today).max()
    np.testing.assert_array_equal(lcp.state == 0, ~active.reshape(N2, 2).any(axis=1))
    cl = solve_cone(pr, "clarabel", kkt_tol=1e-5)
    assert np.abs(cl.w - lcp.w).max() <= 1e-5 * scale


@pytest.mark.parametrize("kw", [{}, dict(b=1.8, nu_bar=0.45, nu_F=0.3)])
def test_2d_model_a_ssn_lcp_clarabel(kw):
    """The real 2D Model A contact row (the paper's case and the apex case of Hypothesis 1):
    ssn == lcp to rounding, the same states, clarabel to its accuracy."""
    from shellfriction import Case
    from shellfriction.models import model_a as shell_model
    from shellfriction.solvers.linear.factorize import factorize

    S = shell_model.assemble(Case(N2=81, N3=17, **kw))
    F = factorize(S.K, "auto", schur=S.contact, structure=S.structure())
    pr = ConeProblem(F.schur(), F.condensed_rhs(S.f), S.C, S.dims)
    lcp, ssn = solve_cone(pr, "lcp"), solve_cone(pr, "ssn")
    assert np.abs(ssn.w - lcp.w).max() <= 1e-11 * np.abs(lcp.w).max()
    np.testing.assert_array_equal(ssn.state, lcp.state)
    assert_kkt(pr, lcp)
    assert_kkt(pr, ssn)
    c = lcp.counts()
    assert c["limiting"] > 0 and (c["apex"] > 0) == bool(kw), c
    cl = solve_cone(pr, "clarabel", kkt_tol=1e-5)
    assert np.abs(cl.w - lcp.w).max() <= 1e-5 * np.abs(lcp.w).max()


def test_lcp_refuses_3d_cones():
    rng = np.random.default_rng(0)
    pr, _, _ = prescribed(rng, [3, 2], [BONDED, LIMITING])
    with pytest.raises(ParameterError, match="'backend'.*dimension <= 2"):
        solve_cone(pr, "lcp")
    assert auto_backend(pr) == "ssn"


# =============================================================================== invariance
def rounding_bound(pr):
    """100 eps cond(W), W = C P^-1 C^T: how far two exact-to-rounding answers of the same
    problem may differ (relative), e.g. after scaling the data by a non-power of two."""
    Cd = pr.C.toarray() if sp.issparse(pr.C) else pr.C
    return max(100 * np.finfo(float).eps * np.linalg.cond(Cd @ np.linalg.solve(pr.P, Cd.T)),
               1e-12)


@pytest.mark.parametrize("backend", ["ssn", "ipm", "lcp"])
@pytest.mark.parametrize("s", [1e-6, 1e6])
def test_scale_invariance(backend, s):
    """P, q -> s P, s q: the same w and states, lam -> s lam, the same scaled residuals."""
    rng = np.random.default_rng(11)
    dims = [2] * 30 if backend == "lcp" else [3] * 30
    pr, w, lam = prescribed(rng, dims, np.resize([BONDED, LIMITING, APEX], 30), cond=1e4)
    a = solve_cone(pr, backend)
    b = solve_cone(ConeProblem(s * pr.P, s * pr.q, pr.C, pr.dims), backend)
    tol = rounding_bound(pr)
    assert tol < 1e-8
    assert np.abs(b.w - a.w).max() <= tol * np.abs(a.w).max()
    assert np.abs(b.lam / s - a.lam).max() <= tol * lam_scale(pr, a.w, a.lam)
    np.testing.assert_array_equal(a.state, b.state)
    assert abs(a.iterations - b.iterations) <= 1
    for k in a.kkt:
        assert b.kkt[k] <= 1e-8 and a.kkt[k] <= 1e-8


def test_C_scale_invariance():
    rng = np.random.default_rng(12)
    pr, w, lam = prescribed(rng, [3] * 25, np.resize([BONDED, LIMITING, APEX], 25))
    a = solve_cone(pr, "ssn")
    b = solve_cone(ConeProblem(pr.P, pr.q, 1e4 * pr.C, pr.dims), "ssn")
    tol = rounding_bound(pr)
    assert np.abs(b.w - a.w).max() <= tol * np.abs(a.w).max()
    assert np.abs(1e4 * b.lam - a.lam).max() <= tol * lam_scale(pr, a.w, a.lam)
    np.testing.assert_array_equal(a.state, b.state)


# ======================================================================= Model-A-shaped faces
def test_face_3d_against_clarabel_small_grid():
    """Issue 13, 6c: the cone backend against clarabel on a small grid of the 3D face problem,
    all three states present; warm starts from the solution and from a coarser grid."""
    bench = _bench()
    pr = ConeProblem(*bench.face_problem(9, 33))
    res = solve_cone(pr, "ssn")
    c = res.counts()
    assert min(c.values()) > 0, c
    assert_kkt(pr, res)
    cl = solve_cone(pr, "clarabel", kkt_tol=1e-5)
    assert np.abs(cl.w - res.w).max() <= 1e-5 * np.abs(res.w).max()
    mism = np.flatnonzero(cl.state != res.state)
    margin = pr.index.per_cone(res.z, soc.margin) / np.abs(res.z).max()
    assert mism.size <= 0.02 * pr.n_cones and (np.abs(margin[mism]) < 1e-4).all()
    again = solve_cone(pr, "ssn", warm_start=res)
    assert again.iterations == 0 and np.abs(again.w - res.w).max() <= 1e-13 * np.abs(res.w).max()
    # a nearby problem (loads 3 % higher): its multipliers are a better start than zero
    near = ConeProblem(pr.P, 1.03 * pr.q + 0.01 * np.abs(pr.q).max() * np.sin(np.arange(pr.n)),
                       pr.C, pr.dims)
    cold = solve_cone(near, "ssn")
    warm = solve_cone(near, "ssn", warm_start=res)
    assert np.abs(warm.w - cold.w).max() <= 1e-10 * np.abs(cold.w).max()
    np.testing.assert_array_equal(warm.state, cold.state)
    assert warm.iterations < cold.iterations


def test_large_but_fast():
    """n = 3000 (1000 3D cones, 40 % not bonded): seconds, exact, both cache modes agree."""
    rng = np.random.default_rng(3)
    N = 1000
    kinds = np.where(rng.random(N) < 0.6, BONDED, rng.integers(1, 3, N))
    pr, w, lam = prescribed(rng, [3] * N, kinds, cond=1e4)
    t0 = time.perf_counter()
    res = solve_cone(pr, "ssn")
    seconds = time.perf_counter() - t0
    assert res.method == "ssn"
    assert_kkt(pr, res)
    assert np.abs(res.w - w).max() <= 1e-10 * np.abs(w).max()
    np.testing.assert_array_equal(res.state, expected_states(kinds, pr.dims))
    assert seconds < 60, seconds                  # measured ~5 s on a loaded 2-core machine
    dense = ConeProblem(pr.P, pr.q, pr.C.toarray(), pr.dims)   # dense C: the lazy columns
    res2 = solve_cone(dense, "ssn")
    assert np.abs(res2.w - res.w).max() <= 1e-11 * np.abs(w).max()


def test_whole_W_mode_agrees_with_lazy_columns(monkeypatch):
    """The two ways of holding W_EE: lazily grown columns and, past FULL_FRACTION of the rows,
    W formed whole from P^-1 (potri)."""
    from shellfriction.solvers.cone.dual import DualOperator

    rng = np.random.default_rng(13)
    kinds = np.resize([BONDED, LIMITING, APEX, LIMITING], 80)
    pr, w, lam = prescribed(rng, [3] * 40 + [2] * 30 + [1] * 10, kinds, cond=1e4)
    lazy = ssn_solve(pr, fallback=False)
    monkeypatch.setattr(DualOperator, "FULL_FRACTION", 0.0)
    whole = ssn_solve(pr, fallback=False)
    assert whole.history[0]["cached"] == pr.m > lazy.history[0]["cached"]
    assert np.abs(whole.w - lazy.w).max() <= 1e-12 * np.abs(w).max()
    assert np.abs(lazy.w - w).max() <= 1e-10 * np.abs(w).max()


# =========================================================================== the result API
def test_result_fields_and_history():
    rng = np.random.default_rng(5)
    pr, w, lam = prescribed(rng, [3] * 12, np.resize([BONDED, LIMITING, APEX], 12))
    res = solve_cone(pr, "ssn")
    assert isinstance(res, ConeResult) and res.backend == "ssn"
    assert res.counts() == {"bonded": 4, "limiting": 4, "apex": 4}
    np.testing.assert_allclose(res.z, pr.C @ res.w)
    np.testing.assert_allclose(res.of(res.lam, 3), res.lam[9:12])
    assert set(res.kkt) == {"primal", "dual", "complementarity", "stationarity", "natural"}
    assert len(res.history) == res.iterations + 1
    for h in res.history:
        assert {"residual", "bonded", "limiting", "apex"} <= set(h)
        assert h["bonded"] + h["limiting"] + h["apex"] == 12
    assert res.history[-1]["residual"] <= 1e-10
    assert {res.history[-1][k] for k in ("bonded", "limiting", "apex")} == {4}
    np.testing.assert_allclose(res.w_free, np.linalg.solve(pr.P, pr.q), rtol=1e-10)
    assert {"factorisation", "columns", "newton", "total"} <= set(res.timings)
    assert "converged" in repr(res)


# ================================================================ failures and bad input
def test_failed_solve_raises_with_the_partial_result():
    rng = np.random.default_rng(8)
    pr, w, lam = prescribed(rng, [3] * 40, np.resize([BONDED, LIMITING, APEX], 40), cond=1e5)
    register_cone_backend("ssn-2-steps", lambda p, tol, max_iter, warm_start:
                          ssn_solve(p, tol=tol, max_iter=2, fallback=False), replace=True)
    with pytest.raises(ConvergenceError, match="exceed kkt_tol") as e:
        solve_cone(pr, "ssn-2-steps")
    r = e.value.result
    assert r.status == "failed" and r.iterations == 2 and len(r.history) == 3
    assert max(r.kkt.values()) > 1e-8 and r.w.shape == (pr.n,)
    # the same budget with the fallback: interior point + polish, exact again
    register_cone_backend("ssn-2-fb", lambda p, tol, max_iter, warm_start:
                          ssn_solve(p, tol=tol, max_iter=2), replace=True)
    fb = solve_cone(pr, "ssn-2-fb")
    assert fb.method.startswith("ssn(budget)->ipm->ssn")
    assert np.abs(fb.w - w).max() <= 1e-9 * np.abs(w).max()


def test_nan_answer_is_never_converged():
    rng = np.random.default_rng(9)
    pr, _, _ = prescribed(rng, [3] * 3, [BONDED, LIMITING, APEX])
    register_cone_backend("nan", lambda p, tol, max_iter, warm_start: BackendOutput(
        w=np.full(p.n, np.nan), lam=np.zeros(p.m), iterations=1), replace=True)
    with pytest.raises(ConvergenceError) as e:
        solve_cone(pr, "nan")
    assert e.value.result.status == "failed"
    assert all(np.isnan(v) for v in e.value.result.kkt.values())


@pytest.mark.parametrize("field, bad, match", [
    ("P", "nan", "'P'.*non-finite"), ("q", "inf", "'q'.*non-finite"),
    ("C", "nan", "'C'.*non-finite"), ("P", "asym", "'P'.*symmetric"),
    ("q", "shape", "'q'.*shape"), ("C", "shape", "'C'.*shape"),
    ("dims", "4", "'dims'.*\\{1, 2, 3\\}"), ("dims", "float", "'dims'"),
    ("C", "rows", "'C'.*full row rank")])
def test_bad_input_is_refused(field, bad, match):
    rng = np.random.default_rng(1)
    pr, _, _ = prescribed(rng, [3, 3], [BONDED, LIMITING])
    P, q, C, dims = pr.P.copy(), pr.q.copy(), pr.C.toarray(), list(pr.dims)
    if bad in ("nan", "inf"):
        arr = {"P": P, "q": q, "C": C}[field]
        arr.flat[1] = np.nan if bad == "nan" else np.inf
    elif bad == "asym":
        P[0, 1] += 1e-3 * np.abs(P).max()
    elif bad == "shape":
        q, C = (q[:-1], C) if field == "q" else (q, C[:, :-1])
    elif bad == "4":
        dims = [4, 2]
    elif bad == "float":
        dims = [3.0, 3.0]
    elif bad == "rows":
        C = np.vstack([C, C])
        dims = [3, 3, 3, 3]
    with pytest.raises(ParameterError, match=match):
        ConeProblem(P, q, C, dims)


def test_not_positive_definite_and_bad_arguments():
    rng = np.random.default_rng(2)
    pr, _, _ = prescribed(rng, [2, 2, 2], [BONDED, LIMITING, APEX])
    P = np.eye(6) + 2.0 * (np.ones((6, 6)) - np.eye(6))        # eigenvalues -1 and 11
    bad = ConeProblem(P, pr.q, pr.C, pr.dims)
    for be in ("ssn", "ipm", "lcp", "clarabel"):
        with pytest.raises(ParameterError, match="'P'.*positive definite"):
            solve_cone(bad, be)
    with pytest.raises(ParameterError, match="'backend'"):
        solve_cone(pr, "nope")
    with pytest.raises(ParameterError, match="'tol'"):
        solve_cone(pr, tol=0.0)
    with pytest.raises(ParameterError, match="'max_iter'"):
        solve_cone(pr, max_iter=0)
    with pytest.raises(ParameterError, match="'warm_start'"):
        solve_cone(pr, warm_start=np.zeros(5))
    with pytest.raises(ParameterError, match="'problem'"):
        solve_cone("P, q, C")


def test_registry():
    assert {"ssn", "ipm", "lcp", "clarabel"} <= set(cone_backends())
    with pytest.raises(ParameterError, match="'name'.*not yet registered"):
        register_cone_backend("ssn", lambda *a, **k: None)
    with pytest.raises(ParameterError, match="'name'"):
        register_cone_backend("auto", lambda *a, **k: None)
    with pytest.raises(ParameterError, match="'fn'"):
        register_cone_backend("x", 3)
    calls = []

    def mine(p, tol, max_iter, warm_start):
        calls.append((tol, max_iter))
        return ssn_solve(p, tol=tol)

    register_cone_backend("mine", mine, replace=True)
    rng = np.random.default_rng(4)
    pr, w, _ = prescribed(rng, [3] * 5, [BONDED, LIMITING, APEX, BONDED, APEX])
    res = solve_cone(pr, "mine", tol=1e-11, max_iter=7)
    assert calls == [(1e-11, 7)] and res.backend == "mine"
    assert np.abs(res.w - w).max() <= 1e-10 * np.abs(w).max()


def test_zero_load_and_no_violation():
    rng = np.random.default_rng(6)
    pr, _, _ = prescribed(rng, [3] * 4, [BONDED] * 4)
    res = solve_cone(pr, "ssn")
    assert res.iterations == 0 and not res.lam.any() and (res.state == 0).all()
    zero = ConeProblem(pr.P, np.zeros(pr.n), pr.C, pr.dims)
    for be in ("ssn", "ipm"):
        r = solve_cone(zero, be)
        assert np.abs(r.w).max() <= 1e-12 and (r.state == 2).all()


# ============================================================================ cone algebra
def _random_cones(rng, k, d):
    return rng.normal(size=(k, d)) * rng.choice([1e-3, 1.0, 1e3], size=(k, 1))


@pytest.mark.parametrize("d", [1, 2, 3])
def test_projection_moreau_and_regions(d):
    rng = np.random.default_rng(d)
    V = _random_cones(rng, 500, d)
    Pi, reg = soc.project(V)
    Pol, _ = soc.project(-V)                       # Pi_{-K}(v) = -Pi_K(-v)
    np.testing.assert_allclose(Pi - Pol, V, atol=1e-12 * np.abs(V).max())   # Moreau
    assert (soc.violation(Pi) <= 1e-12 * np.abs(V).max()).all()
    np.testing.assert_allclose(np.sum(Pi * Pol, axis=1), 0, atol=1e-9 * np.abs(V).max() ** 2)
    np.testing.assert_allclose(soc.project(Pi)[0], Pi)                       # idempotent
    assert set(np.unique(reg)) <= {soc.POLAR, soc.MIXED, soc.INSIDE}
    if d > 1:
        assert {soc.POLAR, soc.MIXED, soc.INSIDE} <= set(np.unique(reg))


@pytest.mark.parametrize("d", [1, 2, 3])
def test_jacobian_is_the_derivative(d):
    rng = np.random.default_rng(10 + d)
    V = rng.normal(size=(300, d))
    Pi, reg = soc.project(V)
    Q, ev = soc.jacobian_eig(V, reg)
    D = np.einsum("kij,kj,klj->kil", Q, ev, Q)
    np.testing.assert_allclose(np.einsum("kij,kil->kjl", Q, Q), np.broadcast_to(np.eye(d), Q.shape),
                               atol=1e-14)
    assert (ev >= 0).all() and (ev <= 1).all()
    h = 1e-6
    checked = 0
    for i in range(d):
        E = np.zeros(d)
        E[i] = h
        fd = (soc.project(V + E)[0] - soc.project(V - E)[0]) / (2 * h)
        same = (soc.project(V + E)[1] == reg) & (soc.project(V - E)[1] == reg)
        np.testing.assert_allclose(fd[same], D[same][:, :, i], atol=1e-7)
        checked += int(same.sum())
    assert checked > 0.9 * 300 * d


@pytest.mark.parametrize("d", [1, 2, 3])
def test_jordan_algebra_nt_scaling_and_step(d):
    rng = np.random.default_rng(20 + d)
    k = 200
    X = rng.normal(size=(k, d))
    X[:, 0] = soc.bar_norm(X) + rng.uniform(0.01, 2, k)
    Y = rng.normal(size=(k, d))
    Y[:, 0] = soc.bar_norm(Y) + rng.uniform(0.01, 2, k)
    R = rng.normal(size=(k, d))
    np.testing.assert_allclose(soc.jprod(X, soc.jsolve(X, R)), R, atol=1e-9)
    np.testing.assert_allclose(soc.jprod(X, soc.identity(k, d)), X)
    W, Wi = soc.nt_scaling(X, Y)
    np.testing.assert_allclose(np.einsum("kij,kj->ki", W, Y), np.einsum("kij,kj->ki", Wi, X),
                               atol=1e-10)
    np.testing.assert_allclose(np.einsum("kij,kjl->kil", W, Wi),
                               np.broadcast_to(np.eye(d), W.shape), atol=1e-10)
    np.testing.assert_allclose(W, np.swapaxes(W, 1, 2), atol=1e-12)
    dX = rng.normal(size=(k, d)) * 5
    a = soc.max_step(X, dX)
    fin = np.isfinite(a)
    assert fin.any()
    on = X[fin] + a[fin, None] * dX[fin]
    assert np.abs(soc.margin(on)).max() <= 1e-8 * (np.abs(X).max() + np.abs(on).max())
    assert (soc.margin(X[fin] + 0.999 * a[fin, None] * dX[fin]) > 0).all()
    if (~fin).any():
        assert (soc.margin(X[~fin] + 1e6 * dX[~fin]) >= 0).all()


# ================================================= the dual operator's reordered, tiled path
def test_staircase_solve_and_gram_equal_the_dense_ones():
    import scipy.linalg as sla
    from shellfriction.solvers.cone.dual import first_touch_order, staircase_gram, staircase_solve
    rng = np.random.default_rng(11)
    n, k = 700, 300
    A = rng.standard_normal((n, n))
    U = sla.cholesky(A @ A.T + n * np.eye(n), lower=False)
    first = rng.integers(0, n, k)
    B = rng.standard_normal((n, k))
    B[np.arange(n)[:, None] < first[None, :]] = 0.0
    Y0 = sla.solve_triangular(U, B, trans="T")
    Y = staircase_solve(U, np.asfortranarray(B), first, tile=64)
    assert np.abs(Y - Y0).max() <= 1e-13 * np.abs(Y0).max()
    assert (Y[np.arange(n)[:, None] < first[None, :]] == 0.0).all()
    G = staircase_gram(Y, first, block=48)
    assert (G == G.T).all()
    assert np.abs(G - Y0.T @ Y0).max() <= 1e-13 * np.abs(Y0.T @ Y0).max()
    # the order of the unknowns by the first row of C touching them
    C = sp.csr_matrix(np.array([[0, 0, 1.0, 0], [1.0, 0, 0, 0], [0, 2.0, 0, 0]]))
    np.testing.assert_array_equal(first_touch_order(C), [2, 0, 1, 3])
    assert first_touch_order(sp.identity(3, format="csr")) is None


def test_dual_operator_reordered_path_gives_the_same_answer(monkeypatch):
    from shellfriction.solvers.cone.dual import DualOperator
    # a Model-A face problem (C couples the components of one node, stored component-major)
    pr = ConeProblem(*_bench().face_problem(5, 17))
    ref = ssn_solve(pr, fallback=False)
    w = ref.w
    monkeypatch.setattr(DualOperator, "STAIRCASE_MIN", 0)
    op = DualOperator(pr)
    assert op.staircase and op.perm is not None
    x = np.random.default_rng(5).standard_normal(pr.n)
    assert np.abs(pr.P @ op.solve(x) - x).max() <= 1e-10 * np.abs(x).max()
    out = ssn_solve(pr, fallback=False, op=op)
    assert out.method == "ssn" and out.history[-1]["residual"] <= 1e-10
    assert np.abs(out.w - w).max() <= 1e-12 * np.abs(w).max()
    assert np.abs(out.lam - ref.lam).max() <= 1e-10 * np.abs(ref.lam).max()


def test_packed_spd_gives_P_and_its_products_after_the_in_place_factorisation(monkeypatch):
    """The dual operator of a problem that owns P factorises P's own array in place (P with its
    unknowns reordered: a copy, and P released); problem.P is then a PackedSPD whose products
    and array are those of P (bitwise for the array), and the answer is that of the copy path."""
    from shellfriction.solvers.cone.dual import DualOperator, PackedSPD
    P, q, C, dims = _bench().face_problem(5, 17)
    ref = ssn_solve(ConeProblem(P.copy(), q, C, dims), fallback=False)
    x = np.random.default_rng(3).standard_normal((P.shape[0], 2))
    for staircase in (False, True):
        A = np.asfortranarray(P.copy())
        pr = ConeProblem(A, q, C, dims, overwrite_P=True)
        if staircase:                                # reordered unknowns: a copy, P released
            monkeypatch.setattr(DualOperator, "STAIRCASE_MIN", 0)
        op = DualOperator(pr)
        assert isinstance(pr.P, PackedSPD)
        assert (op.perm is None) == np.shares_memory(pr.P.A, A) == (not staircase)
        np.testing.assert_array_equal(np.asarray(pr.P), P)
        for v in (x[:, 0], x):
            assert np.abs(pr.P @ v - P @ v).max() <= 1e-13 * np.abs(P @ v).max()
        out = ssn_solve(pr, fallback=False, op=op)
        assert np.abs(out.w - ref.w).max() <= 1e-12 * np.abs(ref.w).max()
        assert max(cone_kkt(pr, out.w, out.lam, out.w_free).values()) <= 1e-10
    # without ownership P is left as it is
    A = np.asfortranarray(P.copy())
    pr = ConeProblem(A, q, C, dims)
    DualOperator(pr)
    assert pr.P is A and np.array_equal(A, P)


def test_rotated_gram_is_the_rotation_of_the_gram_block():
    from shellfriction.solvers.cone.ssn import _rotated_gram
    rng = np.random.default_rng(8)
    nE = 60
    X = rng.standard_normal((nE, nE))
    G = X @ X.T
    L3 = rng.permutation(nE)[:24].reshape(8, 3)            # 8 cones of dimension 3
    L2 = np.setdiff1d(np.arange(nE), L3)[:10].reshape(5, 2)
    parts = []
    for L in (L3, L2):
        k, d = L.shape
        Q = np.linalg.qr(rng.standard_normal((k, d, d)))[0]
        parts.append((L, Q, rng.random((k, d)) > 0.3))
    rows = np.concatenate([L.ravel() for L, _, _ in parts])
    M = np.zeros((rows.size, rows.size))                    # the block-diagonal eigenbases
    a = 0
    for L, Q, _ in parts:
        for Qi in Q:
            d = Qi.shape[0]
            M[a:a + d, a:a + d] = Qi
            a += d
    plus = np.concatenate([p.ravel() for _, _, p in parts])
    ref = (M.T @ G[np.ix_(rows, rows)] @ M)[np.ix_(plus, plus)]
    H = _rotated_gram(G, rows, parts, int(plus.sum()), chunk=3)
    assert np.abs(H - ref).max() <= 1e-13 * np.abs(ref).max()


def test_staircase_solve_in_place_and_on_trailing_rows():
    """Sorted first rows and an F-ordered B: Y overwrites B; the dual operator's columns below
    their first nonzero row r0 equal the full triangular solve there (zero above)."""
    import scipy.linalg as sla
    from shellfriction.solvers.cone.dual import staircase_solve
    rng = np.random.default_rng(12)
    n, k = 300, 90
    A = rng.standard_normal((n, n))
    U = sla.cholesky(A @ A.T + n * np.eye(n), lower=False)
    first = np.sort(rng.integers(100, n, k))
    B = np.asfortranarray(rng.standard_normal((n, k)))
    B[np.arange(n)[:, None] < first[None, :]] = 0.0
    Y0 = sla.solve_triangular(U, B, trans="T")
    r0 = int(first[0])
    Bt = np.asfortranarray(B[r0:])
    Y = staircase_solve(U[r0:, r0:], Bt, first - r0, tile=32, chunk=7)
    assert Y is Bt
    assert np.abs(Y0[:r0]).max() == 0.0
    assert np.abs(Y - Y0[r0:]).max() <= 1e-13 * np.abs(Y0).max()
