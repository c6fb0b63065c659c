"""The linear-solver protocol (solvers/linear/factorize.py, with base.py, superlu.py and
external.py) and the structured multifrontal Cholesky (solvers/linear/multifrontal.py): every
backend against dense linear algebra on small SPD matrices with grid structure (random
Q1-pattern matrices, 2D Model A, 3D Q1 elasticity from scikit-fem), the Schur complement,
condensed right-hand side and recovery against the dense formulas, and the registry's errors."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from shellfriction import Case
from shellfriction.models import model_a as shell_model
from shellfriction.errors import ConvergenceError, ParameterError
from shellfriction.solvers.linear import factorize as linear
from shellfriction.solvers.linear.factorize import (Factorization, Structure, available_backends,
                                                    choose_backend, factorize, grid_structure,
                                                    register_backend)
from shellfriction.solvers.linear.external import rigid_body_modes
from shellfriction.solvers.linear.superlu import SuperLUFactorization
from shellfriction.solvers.linear.multifrontal import (NotPositiveDefiniteError,
                                                       StructuredCholesky, dissection_tree)

AVAILABLE = {k for k, (ok, _) in available_backends().items() if ok}
DIRECT = ["superlu", "multifrontal", "pardiso", "cholespy"]
SCHUR_BACKENDS = DIRECT


def _need(backend):
    if backend not in AVAILABLE:
        pytest.skip(f"{backend} not available here: {available_backends()[backend][1]}")


# ------------------------------------------------------------------------------ test matrices
def q1_pattern(shape):
    """Node adjacency of the Q1 stencil (all nodes of the neighbouring cells) on a grid."""
    T = [sp.diags([np.ones(s - 1), np.ones(s), np.ones(s - 1)], [-1, 0, 1]) for s in shape]
    P = T[0]
    for t in T[1:]:
        P = sp.kron(P, t)
    return P.tocsr()


def random_grid_spd(shape, ncomp, rng, shift=1.0):
    """A random symmetric matrix on the Q1 vector stencil of ``shape`` nodes (component-major),
    made SPD and well conditioned by a diagonal shift."""
    P = sp.kron(np.ones((ncomp, ncomp)), q1_pattern(shape)).tocoo()
    A = sp.csr_matrix((rng.standard_normal(P.nnz), (P.row, P.col)), shape=P.shape)
    A = A + A.T
    d = np.asarray(abs(A).sum(axis=1)).ravel()
    A = (A + sp.diags(d + shift)).tocsr()
    return A, grid_structure(shape, ncomp)


def model_a_2d(N2=21, N3=7):
    """The Model A matrix (foundation + shell on the top row, bottom row clamped) as the model
    assembles it, with its free unknowns' grid structure (component-major) and the top row."""
    s = shell_model.assemble(Case(N2=N2, N3=N3))
    shape = tuple(getattr(s.body.grid, "shape", (N2, N3)))
    st = grid_structure(shape, len(shape), s.free)
    return s.K, st, np.flatnonzero(st.nodes[:, -1] == shape[-1] - 1)


def elasticity_3d(N1=4, N2=6, N3=4, distort=0.15):
    """3D Q1 elasticity (scikit-fem) on a distorted box, bottom face clamped; (K, structure,
    top-face unknowns)."""
    skfem = pytest.importorskip("skfem")
    from skfem.models.elasticity import lame_parameters, linear_elasticity
    x, y, z = np.linspace(0, 1, N1), np.linspace(0, 2, N2), np.linspace(-1, 0, N3)
    m = skfem.MeshHex.init_tensor(x, y, z)
    h = np.array([x[1] - x[0], y[1] - y[0], z[1] - z[0]])
    ijk = np.rint((m.p - m.p.min(axis=1, keepdims=True)) / h[:, None]).astype(int)
    p = m.p.copy()
    p[0] += distort * np.sin(2 * p[1]) * (p[2] + 1.5)
    p[2] += distort * np.cos(p[0] + p[1]) * 0.2
    m = skfem.MeshHex(p, m.t)
    basis = skfem.Basis(m, skfem.ElementVector(skfem.ElementHex1()), intorder=2)
    K = skfem.asm(linear_elasticity(*lame_parameters(10.0, 0.3)), basis).tocsr()
    nd = basis.nodal_dofs
    n = K.shape[0]
    nodes, comp, pts = np.empty((n, 3), int), np.empty(n, int), np.empty((n, 3))
    for c in range(3):
        nodes[nd[c]], comp[nd[c]], pts[nd[c]] = ijk.T, c, p.T
    free = np.flatnonzero(nodes[:, 2] > 0)
    top = np.flatnonzero(nodes[free, 2] == N3 - 1)
    return K[free][:, free].tocsr(), Structure(nodes[free], comp[free], pts[free]), top


def dense_schur(A, idx):
    Ad = A.toarray()
    i = np.setdiff1d(np.arange(A.shape[0]), idx)
    Aii, Aic, Aci = Ad[np.ix_(i, i)], Ad[np.ix_(i, idx)], Ad[np.ix_(idx, i)]
    return Ad[np.ix_(idx, idx)] - Aci @ np.linalg.solve(Aii, Aic), i


def relres(A, x, b):
    return np.linalg.norm(A @ x - b) / np.linalg.norm(b)


@pytest.fixture(scope="module")
def cases():
    rng = np.random.default_rng(7)
    A2, s2 = random_grid_spd((9, 7), 2, rng)
    A3, s3 = random_grid_spd((5, 6, 4), 3, rng)
    K2, st2, top2 = model_a_2d()
    K3, st3, top3 = elasticity_3d()
    return dict(
        random2d=(A2, s2, np.flatnonzero(s2.nodes[:, 1] == 6), 1e-12),
        random3d=(A3, s3, np.flatnonzero(s3.nodes[:, 2] == 3), 1e-12),
        model_a=(K2, st2, top2, 1e-10),
        elastic3d=(K3, st3, top3, 1e-10))


CASES = ["random2d", "random3d", "model_a", "elastic3d"]


# --------------------------------------------------------------------------- solve, every backend
@pytest.mark.parametrize("backend", DIRECT + ["amg-cg"])
@pytest.mark.parametrize("case", CASES)
def test_solve_matches_dense(cases, backend, case):
    _need(backend)
    A, st, _, tol = cases[case]
    rng = np.random.default_rng(1)
    b = rng.standard_normal(A.shape[0])
    B = rng.standard_normal((A.shape[0], 5))
    options = dict(tol=0.5 * tol) if backend == "amg-cg" else {}    # CG to the test's tolerance
    F = factorize(A, backend, structure=st, **options)
    assert isinstance(F, Factorization) and F.backend == backend and F.n == A.shape[0]
    x, X = F.solve(b), F.solve(B)
    assert x.shape == b.shape and X.shape == B.shape
    assert relres(A, x, b) <= tol and relres(A, X, B) <= tol
    xd = np.linalg.solve(A.toarray(), b)
    assert np.linalg.norm(x - xd) <= 1e-6 * np.linalg.norm(xd)
    assert F.n_solves == 6 and F.seconds > 0 and "ordering" in F.info


# ------------------------------------------------------------------------- Schur complement
def _keep_sets(st, face, n):
    rng = np.random.default_rng(3)
    return dict(face=face, random=rng.permutation(n)[: max(3, n // 7)],
                reversed_face=face[::-1].copy())


@pytest.mark.parametrize("backend", SCHUR_BACKENDS)
@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("keep", ["face", "random", "reversed_face"])
@pytest.mark.parametrize("with_structure", [True, False])
def test_schur_condensed_recover(cases, backend, case, keep, with_structure):
    _need(backend)
    if backend == "multifrontal" and not with_structure:
        pytest.skip("multifrontal needs a structure (its error is tested below)")
    A, st, face, tol = cases[case]
    n = A.shape[0]
    idx = _keep_sets(st, face, n)[keep]
    S_ref, i = dense_schur(A, idx)
    F = factorize(A, backend, schur=idx, structure=st if with_structure else None)
    assert F.backend == backend and np.array_equal(F.schur_index, idx)
    S = F.schur()
    assert S.shape == (idx.size, idx.size)
    np.testing.assert_allclose(S, S.T, rtol=0, atol=1e-14 * abs(S).max())
    assert abs(S - S_ref).max() <= 1e-10 * abs(S_ref).max()
    rng = np.random.default_rng(5)
    Ad = A.toarray()
    for b, xc in ((rng.standard_normal(n), rng.standard_normal(idx.size)),
                  (rng.standard_normal((n, 3)), rng.standard_normal((idx.size, 3)))):
        c_ref = b[idx] - Ad[np.ix_(idx, i)] @ np.linalg.solve(Ad[np.ix_(i, i)], b[i])
        c = F.condensed_rhs(b)
        assert c.shape == c_ref.shape
        assert np.linalg.norm(c - c_ref) <= 1e-10 * np.linalg.norm(c_ref)
        x = F.recover(b, xc)
        xi = np.linalg.solve(Ad[np.ix_(i, i)], b[i] - Ad[np.ix_(i, idx)] @ xc)
        assert x.shape == b.shape and np.array_equal(x[idx], xc)
        assert np.linalg.norm(x[i] - xi) <= 1e-10 * np.linalg.norm(xi)
        # the full system through the same factorisation
        assert relres(A, F.solve(b), b) <= tol


def test_schur_on_every_unknown_is_the_matrix(cases):
    A, st, _, _ = cases["random2d"]
    idx = np.random.default_rng(0).permutation(A.shape[0])
    F = StructuredCholesky(A, st.nodes, keep=idx)
    np.testing.assert_allclose(F.schur(), A.toarray()[np.ix_(idx, idx)], rtol=0, atol=1e-14)


def test_schur_view_is_read_only(cases):
    A, st, face, _ = cases["random3d"]
    F = factorize(A, "multifrontal", schur=face, structure=st)
    S = F.schur(copy=False)
    with pytest.raises(ValueError):
        S[0, 0] = 1.0
    np.testing.assert_array_equal(S, F.schur())


@pytest.mark.parametrize("backend", ["multifrontal", "superlu", "cholespy"])
def test_released_schur_is_handed_over_and_the_rest_still_works(cases, backend):
    """release_schur() gives S (writable, the same values as schur()); the multifrontal
    factorisation and the generic InteriorSchur (cholespy) hand over their own array and keep no
    reference (schur() and solve() then refuse, naming the release), SuperLU, whose
    condensed_rhs uses S, a copy; condensed_rhs() and recover() still give the condensed system
    and the field."""
    _need(backend)
    A, st, face, _ = cases["random3d"]
    F = factorize(A, backend, schur=face, structure=st)
    S0 = F.schur()
    b = np.random.default_rng(2).standard_normal(A.shape[0])
    c0 = F.condensed_rhs(b)
    S = F.release_schur()
    assert S.flags.writeable
    np.testing.assert_array_equal(S, S0)
    if backend != "superlu":
        for call in (F.schur, F.release_schur, lambda: F.solve(b)):
            with pytest.raises(ParameterError, match="release_schur"):
                call()
    np.testing.assert_array_equal(F.condensed_rhs(b), c0)
    xc = np.linalg.solve(S, c0)
    S[:] = 0.0                                     # the caller's array now: F does not use it
    x = F.recover(b, xc)
    assert relres(A, x, b) <= 1e-10


# --------------------------------------------------------------------------- multifrontal
@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("leaf", [1, 8, 64])
def test_multifrontal_factor_is_the_cholesky_factor(cases, case, leaf):
    """The fronts' blocks L11, L21 assembled into a dense L satisfy L L^T = P A P^T, L is the
    (unique) Cholesky factor, and info's fill counts at least its nonzeros."""
    A, st, _, _ = cases[case]
    F = StructuredCholesky(A, st.nodes, leaf=leaf)
    n, p = A.shape[0], F.perm
    L = np.zeros((n, n))
    for f, (L11, L21) in zip(F.tree.fronts, F._L):
        L[f.p0:f.p1, f.p0:f.p1] = np.tril(L11)
        L[f.boundary, f.p0:f.p1] = L21
    Ap = A.toarray()[np.ix_(p, p)]
    assert abs(L @ L.T - Ap).max() <= 1e-12 * abs(Ap).max()
    assert abs(L - np.linalg.cholesky(Ap)).max() <= 1e-8 * abs(L).max()
    assert np.count_nonzero(np.abs(L) > 1e-14 * abs(L).max()) <= F.info["fill"]
    assert F.info["fill"] <= n * (n + 1) // 2 and F.info["flops"] > 0
    assert F.info["peak_front"] == max(f.p1 - f.p0 + f.boundary.size for f in F.tree.fronts)


def test_dissection_order_separates_and_keeps_last(cases):
    """The elimination order is a permutation with the keep set last in its given order;
    every front's boundary lies after it, and the ordering beats the natural one in fill."""
    A, st, face, _ = cases["elastic3d"]
    tree = dissection_tree(A, st.nodes, keep=face, leaf=8)
    n = A.shape[0]
    assert np.array_equal(np.sort(tree.perm), np.arange(n))
    assert np.array_equal(tree.perm[n - face.size:], face)
    F = StructuredCholesky(A, st.nodes, leaf=8)
    Ad = A.toarray()
    nat = np.count_nonzero(np.abs(np.linalg.cholesky(Ad)) > 1e-14 * abs(Ad).max())
    assert F.info["fill"] < nat
    assert len(F.tree.fronts) > 3 and all(f.boundary.size == 0 or f.boundary.min() >= f.p1
                                          for f in F.tree.fronts)


def test_multifrontal_wide_stencil_and_gaps():
    """A stencil reaching two nodes (which a one-plane separator does not cut) and a grid with
    an empty middle plane (a front without pivots) still factorise exactly."""
    rng = np.random.default_rng(11)
    n1 = 14
    i = np.arange(n1)
    W = sp.diags([np.ones(n1 - k) for k in (2, 1)] + [np.ones(n1)] + [np.ones(n1 - k)
                 for k in (1, 2)], [-2, -1, 0, 1, 2])
    P = sp.kron(W, q1_pattern((5,))).tocoo()
    A = sp.csr_matrix((rng.standard_normal(P.nnz), (P.row, P.col)), shape=P.shape)
    A = A + A.T
    A = (A + sp.diags(np.asarray(abs(A).sum(1)).ravel() + 1)).tocsr()
    nodes = np.stack(np.meshgrid(i, np.arange(5), indexing="ij"), -1).reshape(-1, 2)
    b = rng.standard_normal(A.shape[0])
    F = StructuredCholesky(A, nodes, leaf=2)
    assert relres(A, F.solve(b), b) <= 1e-12
    gap = nodes.copy()
    gap[gap[:, 0] >= 7, 0] += 3                # planes 7..9 empty, the middle one among them
    B = sp.block_diag([A[:35][:, :35], A[35:][:, 35:]]).tocsr()    # no couplings across
    F = StructuredCholesky(B, gap, leaf=2)
    assert any(f.p1 == f.p0 for f in F.tree.fronts)
    assert relres(B, F.solve(b), b) <= 1e-12


def test_multifrontal_refuses_indefinite_and_nonsymmetric(cases):
    A, st, face, _ = cases["random3d"]
    with pytest.raises(NotPositiveDefiniteError, match="not positive definite at front"):
        StructuredCholesky((A - sp.diags(np.full(A.shape[0], 1e3 * abs(A).max()))).tocsr(),
                           st.nodes)
    N = A.tolil()
    N[0, 1] += 1.0
    with pytest.raises(ParameterError, match="symmetric"):
        StructuredCholesky(N.tocsr(), st.nodes)
    with pytest.raises(ParameterError, match="coords"):
        StructuredCholesky(A, st.nodes[:-1])
    with pytest.raises(ParameterError, match="keep"):
        StructuredCholesky(A, st.nodes, keep=[0, 0])
    with pytest.raises(ParameterError, match="keep"):
        StructuredCholesky(A, st.nodes).schur()


# --------------------------------------------------------------------------- the registry
def test_auto_rule_and_report(cases):
    A, st, face, _ = cases["random2d"]
    assert choose_backend(schur=face, structure=st) == "multifrontal"
    assert choose_backend(schur=face) == "superlu"
    F = factorize(A, "auto", structure=st)
    assert F.backend == "multifrontal" and "structure given" in F.info["chosen_by"]
    F = factorize(A, "auto", schur=face)
    assert F.backend == "superlu" and "no structure" in F.info["chosen_by"]
    x = F.solve(np.ones(A.shape[0]))
    assert relres(A, x, np.ones(A.shape[0])) <= 1e-12


def test_registry_errors(cases):
    A, st, face, _ = cases["random2d"]
    with pytest.raises(ParameterError, match="'backend' = 'mumps'.*auto or one of: superlu"):
        factorize(A, "mumps")
    with pytest.raises(ParameterError, match="multifrontal.*orders by the grid"):
        factorize(A, "multifrontal")
    with pytest.raises(ParameterError, match="amg-cg.*solve-only"):
        factorize(A, "amg-cg", schur=face)
    with pytest.raises(ParameterError, match="options of backend 'superlu': column_solves"):
        factorize(A, "superlu", leaf=3)
    with pytest.raises(ParameterError, match="schur"):
        factorize(A, "superlu", schur=[0, 0])
    with pytest.raises(ParameterError, match="square"):
        factorize(A[:3], "superlu")
    F = factorize(A, "superlu")
    with pytest.raises(ParameterError, match="schur=idx"):
        F.schur()
    with pytest.raises(ParameterError, match="shape"):
        F.solve(np.ones(3))


def test_unavailable_backend_gives_the_clear_message(cases, monkeypatch):
    A, _, _, _ = cases["random2d"]
    monkeypatch.setattr(linear, "_REGISTRY", dict(linear._REGISTRY))
    register_backend("fake-direct", lambda A, **k: None, probe=lambda: (False, "No module "
                     "named 'fake'"), install="pip install fake-direct")
    assert available_backends()["fake-direct"] == (False, "No module named 'fake'")
    with pytest.raises(ParameterError) as e:
        factorize(A, "fake-direct")
    msg = str(e.value)
    assert "fake-direct is not available here: No module named 'fake'" in msg
    assert "install: pip install fake-direct" in msg and "superlu" in msg
    if "pardiso" not in AVAILABLE:
        with pytest.raises(ParameterError, match="pardiso is not available.*pip install pypardiso"):
            factorize(A, "pardiso")


def test_registered_backend_gets_the_generic_schur(cases, monkeypatch):
    A, st, face, _ = cases["random3d"]
    monkeypatch.setattr(linear, "_REGISTRY", dict(linear._REGISTRY))
    seen = []

    def dense(M, *, schur, structure):
        seen.append(M.shape[0])
        return SuperLUFactorization(M)

    register_backend("dense-test", dense)
    F = factorize(A, "dense-test", schur=face, structure=st, chunk=7)
    assert seen == [A.shape[0] - face.size] and F.backend == "dense-test"
    assert abs(F.schur() - dense_schur(A, face)[0]).max() <= 1e-10 * abs(F.schur()).max()


# ---------------------------------------------------------------------------- odds and ends
def test_superlu_block_solve_modes_agree(cases):
    A, _, _, _ = cases["model_a"]
    B = np.random.default_rng(2).standard_normal((A.shape[0], 4))
    X1 = factorize(A, "superlu", column_solves=True).solve(B)
    X2 = factorize(A, "superlu", column_solves=False).solve(B)
    assert np.linalg.norm(X1 - X2) <= 1e-12 * np.linalg.norm(X1)


def test_amg_cg_tolerance_and_failure(cases):
    _need("amg-cg")
    A, st, _, _ = cases["elastic3d"]
    b = np.random.default_rng(4).standard_normal(A.shape[0])
    F = factorize(A, "amg-cg", structure=st, tol=1e-6)
    assert F.info["near_null_space"] == 6
    assert relres(A, F.solve(b), b) <= 1e-6 and F.info["iterations"] > 0
    with pytest.raises(ConvergenceError, match="did not reach"):
        factorize(A, "amg-cg", structure=st, maxiter=1).solve(b)
    with pytest.raises(ParameterError, match="tol"):
        factorize(A, "amg-cg", tol=2.0)


def test_rigid_body_modes_are_null_for_free_elasticity():
    skfem = pytest.importorskip("skfem")
    from skfem.models.elasticity import lame_parameters, linear_elasticity
    m = skfem.MeshHex.init_tensor(*[np.linspace(0, 1, 3)] * 3)
    basis = skfem.Basis(m, skfem.ElementVector(skfem.ElementHex1()), intorder=2)
    Kf = skfem.asm(linear_elasticity(*lame_parameters(1.0, 0.3)), basis)
    nd = basis.nodal_dofs
    comp, pts = np.empty(Kf.shape[0], int), np.empty((Kf.shape[0], 3))
    for c in range(3):
        comp[nd[c]], pts[nd[c]] = c, m.p.T
    R = rigid_body_modes(Structure(np.zeros((comp.size, 3), int), comp, pts))
    assert R.shape == (comp.size, 6)
    assert abs(Kf @ R).max() <= 1e-12 * abs(Kf).max()


def test_grid_structure_layouts():
    s = grid_structure((3, 4), 2, dofs=[0, 5, 13, 23])
    np.testing.assert_array_equal(s.nodes, [[0, 0], [1, 1], [0, 1], [2, 3]])
    np.testing.assert_array_equal(s.component, [0, 0, 1, 1])
    s = grid_structure((3, 4), 2, dofs=[0, 5, 13, 23], layout="node-major",
                       points=np.arange(24.0).reshape(12, 2))
    np.testing.assert_array_equal(s.nodes, [[0, 0], [0, 2], [1, 2], [2, 3]])
    np.testing.assert_array_equal(s.component, [0, 1, 1, 1])
    np.testing.assert_array_equal(s.points[1], [4.0, 5.0])
    with pytest.raises(ParameterError, match="layout"):
        grid_structure((3, 4), 2, layout="blocked")


def test_nested_order_keeps_nodes_together_and_nests_the_halves():
    from shellfriction.solvers.linear.base import grid_structure, nested_order
    st = grid_structure((9, 5), 2)                       # component-major, 45 nodes x 2
    order = nested_order(st.nodes, leaf=4)
    assert np.array_equal(np.sort(order), np.arange(90))
    nodes = st.nodes[order]
    assert (nodes[0::2] == nodes[1::2]).all()           # a node's two unknowns together
    x = nodes[::2, 0]
    # first the left half (x < 4), then the right half, then the plane x = 4
    assert (x[:20] < 4).all() and (x[20:40] > 4).all() and (x[40:] == 4).all()


def test_superlu_schur_of_a_singular_matrix_factorises_the_interior_alone():
    """Regression: a body held only through the Schur set (Model B's overlying body) has a
    singular stiffness with a regular interior block. SuperLU's trailing block is then S, itself
    singular, and the full solves of condensed_rhs / recover divided by its zero pivots (the
    body's interior came back 60 times too large); such an A now gets the interior
    factorisation, and S, the condensed rhs and the recovered field are the exact ones."""
    import scipy.sparse as sp

    from shellfriction.solvers.linear.factorize import factorize

    n = 30
    A = sp.diags([-np.ones(n - 1), np.r_[1.0, 2 * np.ones(n - 2), 1.0], -np.ones(n - 1)],
                 [-1, 0, 1], format="csc")                 # free-free: constants in its kernel
    c = np.array([0, n // 2])
    i = np.setdiff1d(np.arange(n), c)
    Ad = A.toarray()
    S = Ad[np.ix_(c, c)] - Ad[np.ix_(c, i)] @ np.linalg.solve(Ad[np.ix_(i, i)], Ad[np.ix_(i, c)])
    rng = np.random.default_rng(0)
    b, x_c = rng.standard_normal(n), rng.standard_normal(c.size)
    F = factorize(A, "superlu", schur=c)
    np.testing.assert_allclose(F.schur(), S, atol=1e-12)
    want_g = b[c] - Ad[np.ix_(c, i)] @ np.linalg.solve(Ad[np.ix_(i, i)], b[i])
    np.testing.assert_allclose(F.condensed_rhs(b), want_g, atol=1e-10)
    x = F.recover(b, x_c)
    np.testing.assert_allclose(x[i], np.linalg.solve(Ad[np.ix_(i, i)], b[i] - Ad[np.ix_(i, c)]
                                                     @ x_c), atol=1e-10)
    np.testing.assert_array_equal(x[c], x_c)


def test_model_b_with_superlu_recovers_the_body_as_the_default_solver_does():
    from shellfriction import Case, solve

    case = Case(N2=21, N3=7, N3_body=5)
    a = solve(case, model="two-body")
    b = solve(case, model="two-body", linear_solver="superlu")
    v = np.abs(a.body["v"]).max()
    np.testing.assert_allclose(b.body["v"], a.body["v"], rtol=0, atol=1e-9 * v)
    assert b.warnings == a.warnings
