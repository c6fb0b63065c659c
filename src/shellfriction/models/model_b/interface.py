"""Model B condensed onto the shared interface, in any dimension, with the paper's regularised
(modified Kikuchi–Oden) law or the exact Coulomb law (paper, section 3).

Both bodies are linear away from the interface ω (the foundation's top face = the overlying
body's bottom face, shared nodes), so the discrete two-body problem reduces exactly to the
interface. The two bodies are *glued* into one sparse system whose unknowns are the foundation's
DOFs (its face displacement u among them), the body's interior DOFs and the jump δ = v - u of
the body's face displacement v over the foundation's; this system is factorised once
(:func:`~shellfriction.solvers.linear.factorize`) with δ kept: its Schur complement P on δ is
the interface's series stiffness (S_F⁻¹ + S_B⁻¹)⁻¹ of the two bodies' face Schur complements,
and its condensed load p, so that the force on the body's face at equilibrium of everything
else is r_B(δ) = P δ - p. Normal continuity v³ = u³ is δ_N = 0; the unknowns are

    z = w:       w = δ_T = v_T - u_T, the relative tangential displacement (Kikuchi–Oden),
    z = (w, t):  and the friction force t (Coulomb),

with the equations (the foundation's and the body's face equations added, the friction forces
cancel: what remains is the body's tangential equation)

    R_w = M w - p_T - q,    M = P_TT,    λ = Λ w - p_N,    Λ = P_NT,

where λ = (r_B)_N is the normal force on the body (the computed normal stress, weak continuity
of T³₃; the pressure p = λ/ΔA with ΔA the node's area) and q the friction force on the body's
tangential DOFs: q = Rᵀ t with R the Cholesky factor of the surface metric a_αβ at the node
(s = R w is the physical slip vector, the paper's (v^β - u^β) in the surface metric) and t the
physical friction force:

* ``kikuchi-oden`` (default, the paper's): t = -ν_F λ⁺ g_ε(s), g_ε(s) = s / max(|s|, ε)
  (ERRATA: the functional K(|s| - ½ε) / ½K|s|²/ε, continuous at |s| = ε); stick where |s| < ε;
* ``coulomb`` (exact, no ε): t is an unknown with the Alart–Curnier complementarity function
  C = t - Π_{D(ν_F λ⁺)}(t - ρ s) = 0, Π_D the projection onto the disk of radius ν_F λ⁺:
  stick (s = 0, |t| ≤ ν_F λ⁺) or slip (t = -ν_F λ⁺ s/|s|), ρ > 0 an augmentation stiffness.

λ⁺ = max(λ, 0): a node in tension carries no friction (normal continuity stays bilateral; such
nodes are reported). The generalised Jacobian is exact (d g_ε/ds = I/ε on the stick branch,
(I - ŝŝᵀ)/|s| on the sliding one; the disk projection's Jacobian likewise), so semismooth Newton
converges superlinearly once the branch partition settles; each step is one dense solve of the
slips (and friction forces).

Why glued: condensing each body onto the face separately (two Schur complements S_F, S_B of
the face's size) and then eliminating u densely costs two factorisations and a dense Cholesky
with triangular solves of the face's size; the glued factorisation eliminates u by nested
dissection inside the sparse factorisation (measured in docs/model_b_solver.md). The Newton
method on these equations is :mod:`shellfriction.models.model_b.step`; the starts from which it
is run, and the answer, are :mod:`shellfriction.models.model_b.newton_path`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from ...fem.elasticity import ElasticBody
from ...infra import progress
from ...solvers.linear.base import Structure, nested_order
from ...solvers.linear.factorize import factorize, grid_structure
from .step import add_sparse

LAWS = ("kikuchi-oden", "coulomb")
#: the cached properties of :class:`Interface` that depend on neither ε nor the law
_SHARED_CACHES = ("_pairs", "Rs", "M", "Lw", "lambda_rows")


@dataclass
class Interface:
    """The condensed interface problem (see the module docstring for the equations).

    Layout: ``P`` (nU × nU) and ``p`` are over the free face DOFs in the order of the
    factorisation's Schur set; ``iT``, ``iN`` the positions of the tangential / normal DOFs in
    that order; the w (and t) entries are ordered like ``iT`` (node by node); ``node_T`` the face
    node of each w entry, ``node_N`` of each normal DOF; R (nW × nW) the block-diagonal Cholesky
    factor with s = R w."""

    P: np.ndarray
    p: np.ndarray
    iT: np.ndarray
    iN: np.ndarray
    node_T: np.ndarray
    node_N: np.ndarray
    R: np.ndarray
    area: np.ndarray            # area weight of every face node (m² in 3D, m per m in 2D)
    nu_F: float
    eps: float
    law: str
    rho: float                  # Alart–Curnier augmentation (N/m)
    n_nodes: int
    f_scale: float              # the scale of the residual: |p|, the bonded interface forces
    timings: dict = field(default_factory=dict)

    @property
    def nU(self) -> int:
        """The number of free face DOFs (the size of P)."""
        return self.P.shape[0]

    @property
    def nW(self) -> int:
        """The number of slip unknowns w (the free tangential face DOFs)."""
        return self.iT.size

    @property
    def n(self) -> int:
        """The number of unknowns: w, for Coulomb (w, t)."""
        return self.nW * (2 if self.law == "coulomb" else 1)

    # ------------------------------------------------------------------ pieces
    @cached_property
    def M(self) -> np.ndarray:
        """The slip stiffness P_TT (nW × nW, symmetric)."""
        return np.ascontiguousarray(self.P[np.ix_(self.iT, self.iT)])

    @cached_property
    def Lw(self) -> np.ndarray:
        """Λ = P_NT = ∂λ/∂w (nN × nW)."""
        return np.ascontiguousarray(self.P[np.ix_(self.iN, self.iT)])

    def split(self, z):
        """(w, t) of the unknowns z (t None for Kikuchi–Oden)."""
        z = np.asarray(z, float)
        w = z[:self.nW]
        t = z[self.nW:] if self.law == "coulomb" else None
        return w, t

    def jump(self, w) -> np.ndarray:
        """The jump δ (in the order of P) of the slips w: δ_T = w, δ_N = 0."""
        d = np.zeros(self.nU)
        d[self.iT] = w
        return d

    def normal_force(self, w) -> np.ndarray:
        """λ = Λ w - p_N on the normal DOFs."""
        return self.Lw @ w - self.p[self.iN]

    def shear(self, w) -> np.ndarray:
        """(r_B)_T = M w - p_T: the body's tangential face force, which friction must carry."""
        return self.M @ w - self.p[self.iT]

    def carried(self, w) -> np.ndarray:
        """The friction forces t = R⁻ᵀ (r_B)_T that carry the body's tangential face force at
        the slips w (what the body's tangential equations need)."""
        return sla.solve_triangular(self.R, self.shear(w), trans="T")   # R upper triangular

    def node_norm(self, x):
        """|x| per w-group (the node's tangential vector), broadcast back to the entries."""
        n2 = np.bincount(self.node_T, weights=x * x, minlength=self.n_nodes)
        return np.sqrt(n2)[self.node_T]

    def lam_T(self, lam_N):
        """λ of each w entry's node (λ lives on the normal DOFs)."""
        full = np.zeros(self.n_nodes)
        full[self.node_N] = lam_N
        return full[self.node_T]

    # ------------------------------------------------------------------ per-node blocks
    @cached_property
    def _pairs(self) -> tuple:
        """(rows, cols) of the w entries that share a node: the pattern of every per-node
        (block-diagonal) nW × nW matrix, the diagonal included."""
        same = self.node_T[:, None] == self.node_T[None, :]
        return np.nonzero(same)

    def _blocks(self, values) -> sp.csr_matrix:
        """The block-diagonal nW × nW matrix with ``values`` on :attr:`_pairs`."""
        rows, cols = self._pairs
        return sp.csr_matrix((values, (rows, cols)), shape=(self.nW, self.nW))

    @cached_property
    def Rs(self) -> sp.csr_matrix:
        """R as a sparse block-diagonal matrix (products with it cost O(nW) per column)."""
        rows, cols = self._pairs
        return self._blocks(self.R[rows, cols])

    def _projector(self, scale, mask, vhat) -> sp.csr_matrix:
        """scale_i (I - [mask_i] v̂ v̂ᵀ) per node, block-diagonal."""
        rows, cols = self._pairs
        eye = (rows == cols).astype(float)
        return self._blocks(scale[rows] * (eye - np.where(mask[rows], vhat[rows] * vhat[cols],
                                                          0.0)))

    # ------------------------------------------------------------------ the law
    def ko(self, s, lamT, jacobian=True):
        """Kikuchi–Oden: t = -ν_F λ⁺ g_ε(s); returns t, ∂t/∂s (nW × nW, sparse block-diagonal;
        None without ``jacobian``), ∂t/∂λ (nW,), slide."""
        ns = self.node_norm(s)
        slide = ns >= self.eps
        lp = np.maximum(lamT, 0.0)
        den = np.where(slide, ns, self.eps)
        g = s / den
        t = -self.nu_F * lp * g
        dt_dl = -self.nu_F * (lamT > 0) * g
        if not jacobian:
            return t, None, dt_dl, slide
        # ∂g/∂s: I/ε (stick) or (I - ŝŝᵀ)/|s| (slide), block-diagonal per node
        shat = np.where(slide, s / np.where(ns > 0, ns, 1.0), 0.0)
        dt_ds = self._projector(-self.nu_F * lp / den, slide, shat)
        return t, dt_ds, dt_dl, slide

    def disk(self, y, r, jacobian=True):
        """Π_{D(r)}(y) per node and its derivatives ∂/∂y (nW × nW, sparse block-diagonal; None
        without ``jacobian``), ∂/∂r (nW,), outside mask."""
        ny = self.node_norm(y)
        out = ny > r
        safe = np.where(ny > 0, ny, 1.0)
        yhat = y / safe
        P = np.where(out, r * yhat, y)
        dr = np.where(out, yhat, 0.0)
        D = self._projector(np.where(out, r / safe, 1.0), out, yhat) if jacobian else None
        return P, D, dr, out

    # ------------------------------------------------------------------ residual
    def residual(self, z, jacobian=True):
        """The interface residual R(z) and, with ``jacobian``, its generalised Jacobian (dense
        n × n; None without)."""
        w, t = self.split(z)
        lam = self.normal_force(w)
        lamT = self.lam_T(lam)
        s = self.Rs @ w
        if self.law == "coulomb":
            r = self.nu_F * np.maximum(lamT, 0.0)
            P, D, dr, _ = self.disk(t - self.rho * s, r, jacobian)
            tq = t
        else:
            tq, dt_ds, dt_dl, _ = self.ko(s, lamT, jacobian)
        Rw = self.shear(w) - self.Rs.T @ tq
        R = np.concatenate([Rw, t - P]) if self.law == "coulomb" else Rw
        if not jacobian:
            return R, None
        return R, self._jacobian(lamT, D=D, dr=dr) if self.law == "coulomb" else \
            self._jacobian(lamT, dt_ds=dt_ds, dt_dl=dt_dl)

    def _jacobian(self, lamT, *, dt_ds=None, dt_dl=None, D=None, dr=None) -> np.ndarray:
        """The dense Jacobian of :meth:`residual` (c ⊗ Λ: row i is c_i times the Λ row of w
        entry i's node, λ being the same for all entries of a node):

        * Kikuchi–Oden: M - c ⊗ Λ - Rᵀ ∂t/∂s R, c = Rᵀ ∂t/∂λ per w entry;
        * Coulomb: [[M, -Rᵀ], [ρ D R - f ⊗ Λ, I - D]], f = ν_F H(λ) ∂Π/∂r, D = ∂Π/∂y."""
        nW = self.nW
        lam_row, has = self.lambda_rows
        if self.law == "coulomb":
            f = dr * self.nu_F * (lamT > 0) * has
            J = np.empty((2 * nW, 2 * nW))
            J[:nW, :nW] = self.M
            J[:nW, nW:] = -self.R.T
            J[nW:, :nW] = -f[:, None] * self.Lw[lam_row]
            J[nW:, nW:] = np.eye(nW)
            add_sparse(J, nW, nW, -D)
            add_sparse(J, nW, 0, self.rho * (D @ self.Rs))
            return J
        coef = (self.Rs.T @ dt_dl) * has
        J = np.empty_like(self.M)
        for k in range(0, nW, 256):         # a few rows at a time: no nW x nW temporaries
            sl = slice(k, k + 256)
            np.subtract(self.M[sl], coef[sl, None] * self.Lw[lam_row[sl]], out=J[sl])
        add_sparse(J, 0, 0, -(self.Rs.T @ dt_ds @ self.Rs))
        return J

    @cached_property
    def lambda_rows(self) -> tuple:
        """For each w entry: the row of Λ (its node's normal DOF; 0 where the node has none)
        and 1.0 where it has one, else 0.0."""
        pos = np.full(self.n_nodes, -1)
        pos[self.node_N] = np.arange(self.node_N.size)
        row = pos[self.node_T]
        return np.maximum(row, 0), (row >= 0).astype(float)

    def with_eps(self, eps: float) -> "Interface":
        """The same problem with the regularisation ``eps`` (m), sharing the factorisation's
        output and the index caches (none of them depends on ε)."""
        return self if eps == self.eps else self._variant(eps=float(eps))

    def with_law(self, law: str) -> "Interface":
        """The same problem with the friction law ``law``, sharing the factorisation's output
        and the index caches."""
        return self if law == self.law else self._variant(law=law)

    def _variant(self, **changes) -> "Interface":
        out = replace(self, **changes)
        out.__dict__.update({k: v for k, v in self.__dict__.items() if k in _SHARED_CACHES})
        return out

    def norm(self, R) -> float:
        """The scaled residual |R|/|p| (Newton's merit)."""
        return float(np.linalg.norm(R) / self.f_scale)

    def state(self, z) -> tuple:
        """The branch partition: slide mask of the w entries and the contact mask λ > 0."""
        w, t = self.split(z)
        lam = self.normal_force(w)
        s = self.Rs @ w
        if self.law == "coulomb":
            y = t - self.rho * s
            slide = self.node_norm(y) > self.nu_F * np.maximum(self.lam_T(lam), 0.0)
        else:
            slide = self.node_norm(s) >= self.eps
        return (np.packbits(slide).tobytes(), np.packbits(lam > 0).tobytes())

    # ------------------------------------------------------------------ starts
    def tied(self) -> np.ndarray:
        """The bonded start: w = 0; the stick slips (Kikuchi–Oden) or the friction forces
        (Coulomb) that carry the bonded shear -p_T."""
        t = self.carried(np.zeros(self.nW))
        if self.law == "coulomb":
            return np.concatenate([np.zeros(self.nW), t])
        return self.stick_slips(np.zeros(self.nW), t, self.lam_T(-self.p[self.iN]), True)

    def stick_slips(self, s, t, lamT, stick) -> np.ndarray:
        """The slips w = R⁻¹ s, with s replaced where ``stick`` and λ > 0 by the slip that the
        Kikuchi–Oden stick branch needs to carry the friction force t: s = -t ε/(ν_F λ⁺)."""
        ok = stick & (lamT > 0)
        s = s.copy()
        s[ok] = -t[ok] * self.eps / (self.nu_F * lamT[ok])
        return sla.solve_triangular(self.R, s)


# ============================================================================== building
@dataclass
class Glued:
    """The two bodies glued into one sparse system (module docstring): its unknowns are
    ``free_F`` of the foundation (``nF``), the body's free DOFs off the face and the jump δ on
    the free face DOFs; ``T`` maps them to the body's free DOFs (v = u + δ on the face); ``f``
    the load; ``keep`` the unknowns of δ in the order of the Schur set and ``order`` the face
    DOF of each."""

    K: sp.csr_matrix
    f: np.ndarray
    T: sp.csr_matrix
    nF: int
    keep: np.ndarray
    order: np.ndarray
    structure: Structure

    def fields(self, x) -> tuple:
        """(U on the foundation's free DOFs, V = T x on the body's) of a glued solution x."""
        return x[:self.nF], self.T @ x


def glue(fnd: ElasticBody, free_F, body: ElasticBody, free_B, fB, cF, cB) -> Glued:
    """The glued system of both bodies (module docstring; the arguments as of :func:`build`,
    cF, cB the positions of the free face DOFs in free_F and free_B, face DOF by face DOF)."""
    KF = fnd.K[free_F][:, free_F].tocsr()
    KB = body.K[free_B][:, free_B].tocsr()
    nF, nB, m = free_F.size, free_B.size, cF.size
    on_face = np.zeros(nB, bool)
    on_face[cB] = True
    inner = np.flatnonzero(~on_face)
    n = nF + inner.size + m
    jump = nF + inner.size + np.arange(m)
    T = sp.csr_matrix((np.ones(nB + m), (np.concatenate([inner, cB, cB]),
                                         np.concatenate([nF + np.arange(inner.size), cF, jump]))),
                      shape=(nB, n))
    K = (sp.block_diag((KF, sp.csr_matrix((n - nF, n - nF))), format="csr")
         + (T.T @ KB @ T)).tocsr()
    f = T.T @ fB[free_B]
    sF = grid_structure(fnd.grid.shape, fnd.dim, free_F)
    sB = grid_structure(body.grid.shape, fnd.dim, free_B)
    nodes_B = sB.nodes + np.eye(fnd.dim, dtype=np.int64)[-1] * (fnd.grid.shape[-1] - 1)
    nodes = np.concatenate([sF.nodes, nodes_B[inner], nodes_B[cB]])   # the body on top
    comp = np.concatenate([sF.component, sB.component[inner], sB.component[cB]])
    order = nested_order(nodes[jump]) if fnd.dim == 3 else np.arange(m)
    return Glued(K=K, f=f, T=T, nF=nF, keep=jump[order], order=order,
                 structure=Structure(nodes, comp))


def metric_factor(a, node_T, comp_T) -> np.ndarray:
    """R (nW × nW, block-diagonal, upper triangular): per node the Cholesky factor Rᵀ R of the
    surface metric ``a`` (m × m × nodes) on its free tangential components, for w entries
    ordered node by node (``node_T``, ``comp_T``); batched over the nodes with the same number
    of free components."""
    nW = node_T.size
    R = np.zeros((nW, nW))
    if not nW:
        return R
    first = np.flatnonzero(np.r_[True, node_T[1:] != node_T[:-1]])
    count = np.diff(np.r_[first, nW])
    for c in np.unique(count):
        idx = first[count == c][:, None] + np.arange(c)           # (nodes, c) w entries
        Fc, k = comp_T[idx], node_T[idx[:, 0]]
        L = np.linalg.cholesky(a[Fc[:, :, None], Fc[:, None, :], k[:, None, None]])
        R[idx[:, :, None], idx[:, None, :]] = np.swapaxes(L, 1, 2)
    return R


def build(fnd: ElasticBody, free_F, body: ElasticBody, free_B, fB, *, nu_F, eps, law,
          backend="auto", rho_factor: float = 1.0) -> tuple:
    """Glue both bodies, factorise once and condense onto the interface jump.

    Parameters
    ----------
    fnd, body : ElasticBody
        The foundation (its top face the interface) and the overlying body (its bottom face).
    free_F, free_B : ndarray of int
        The free DOFs of each body (full-vector indices); both must hold the same face DOFs.
    fB : ndarray
        The body's load vector (full length; the foundation carries no load).
    nu_F, eps : float
        The friction coefficient and the Kikuchi–Oden regularisation ε (m).
    law : str
        One of :data:`LAWS`.
    backend : str
        The sparse factorisation (:func:`~shellfriction.solvers.linear.factorize`).
    rho_factor : float
        The Alart–Curnier augmentation ρ relative to the mean slip stiffness (diagonal of M per
        physical slip).

    Returns
    -------
    tuple
        (Interface, G, glued, face): G the factorisation of the glued system and ``glued`` the
        :class:`Glued` (for the recovery of the fields), face the dict of face index data
        (``cF``, ``cB``, ``mask`` of the free face DOFs, ``comp``, ``node`` in the order of P,
        ``nf``).
    """
    t0 = time.perf_counter()
    d = fnd.dim
    m = d - 1
    gF, gB = fnd.grid, body.grid
    topF = gF.face("top").nodes
    botB = gB.face("bottom").nodes
    nf = topF.size
    faceF = np.concatenate([topF + k * gF.n_nodes for k in range(d)])
    faceB = np.concatenate([botB + k * gB.n_nodes for k in range(d)])
    freeF_mask = np.isin(faceF, free_F)
    freeB_mask = np.isin(faceB, free_B)
    if not np.array_equal(freeF_mask, freeB_mask):
        raise ValueError("the two bodies must hold the same interface DOFs")
    cF = np.searchsorted(free_F, faceF[freeF_mask])
    cB = np.searchsorted(free_B, faceB[freeB_mask])
    glued = glue(fnd, free_F, body, free_B, fB, cF, cB)
    progress.phase("factorisation", f"{glued.K.shape[0]} unknowns (both bodies glued)")
    G = factorize(glued.K, backend, schur=glued.keep, structure=glued.structure)
    P = G.schur(copy=False)                          # read-only view, no copy
    p = G.condensed_rhs(glued.f)
    t_fact = time.perf_counter() - t0
    comp = np.repeat(np.arange(d), nf)[freeF_mask][glued.order]
    node = np.tile(np.arange(nf), d)[freeF_mask][glued.order]
    iT = np.flatnonzero(comp < m)
    iN = np.flatnonzero(comp == m)
    # order the w entries node by node (the per-node blocks of R contiguous)
    iT = iT[np.lexsort((comp[iT], node[iT]))]
    node_T, comp_T = node[iT], comp[iT]
    # surface metric at the face nodes and its Cholesky factor on the free tangential comps
    S = fnd.chart.surface_chart.at(gF.face("top").grid.points()) if m == 2 else \
        fnd.chart.surface_chart.at(gF.x2[None])
    R = metric_factor(S.a, node_T, comp_T)
    area = S.sqrt_a * fnd.face_weights("top")       # Simpson's for q2p1, trapezoid otherwise
    diag = np.diag(P)[iT]
    rho = rho_factor * float(np.mean(diag / np.diag(R) ** 2)) if iT.size else 1.0
    f_scale = max(float(np.linalg.norm(p)), 1e-300)
    I = Interface(P=P, p=p, iT=iT, iN=iN, node_T=node_T, node_N=node[iN],
                  R=R, area=area, nu_F=float(nu_F), eps=float(eps), law=law, rho=rho,
                  n_nodes=nf, f_scale=f_scale, timings=dict(factorisation=t_fact))
    face = dict(cF=cF, cB=cB, mask=freeF_mask, comp=comp, node=node, nf=nf)
    return I, G, glued, face
