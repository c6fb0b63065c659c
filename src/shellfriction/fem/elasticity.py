"""Linear elasticity in the paper's curvilinear components on a structured grid, any dimension.

The stiffness is the Galerkin discretisation of the energy (paper, Theorem 1, first line)

    ∫_Ω ½ A^{ijkl} E_ij(u) E_kl(u) dΩ,   A^{ijkl} = λ g^ij g^kl + μ (g^ik g^jl + g^il g^jk),
    E_ij = ½ (g_jl ∇_i u^l + g_il ∇_j u^l),   ∇_i u^l = ∂_i u^l + Γ^l_ik u^k,

(ERRATA: the printed strain ½(∇_i u_j + ∇_j u_j) is read as the symmetric ½(∇_i u_j + ∇_j u_i);
with metric compatibility the two forms above are equal), dΩ = √g dx. In the plane (d = 2, the
paper's example) the unknowns are (u², u³) and the energy is per unit length of the cylinder; in
3D they are (u¹, u², u³). The contravariant components are multilinear (Q1) on each grid cell
in the parameter box; the integrals use 2^d Gauss points with the exact metric and Christoffel
symbols of the chart (:class:`~shellfriction.geometry.chart.FoundationChart`). With the metric lowering
written out,

    E_ij[c, a] = ½ (g_jc ∂_iN_a + g_ic ∂_jN_a) + ½ (Γ_{j,ic} + Γ_{i,jc}) N_a,   Γ_{j,ic} = g_jl Γ^l_ic,

for the DOF of component c at corner a. The matrix is symmetric, and positive definite once a
face is clamped. The same class serves the foundation (x³ ∈ (-L, 0), bottom clamped) and the
overlying body of Model B (x³ ∈ (0, h)).

Elements (``element=``): "q1" (the default, described above) locks as ν → ½. Two locking-free
discretisations of the same energy (:mod:`shellfriction.fem.mixed`), with the same nodes, DOF layout
and an SPD stiffness, both needing odd node counts: "q2p1" (Q2-P1disc: biquadratic
displacements on macro-cells of 3^d grid nodes, a discontinuous P1 pressure condensed per cell;
third order in u) and "q1p0m" (these Q1 displacements and loads with the pressure constant on
macro-cells of 2^d cells; second order, the trapezoid face weights of "q1").
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.sparse as sp

from ..geometry.chart import FoundationChart
from ..errors import ParameterError
from .grid import StructuredGrid
from .element_trust import ELEMENTS, warn_if_locking
from .macro import MacroQ1P0
from .mixed import MixedQ2P1

#: relative difference (of an array's largest entry) below which the chart's quantities count
#: as equal along an axis, so that one cell's element matrix serves the cells along it
REPEAT_RTOL = 64 * np.finfo(float).eps

_GAUSS2 = np.array([-1.0, 1.0]) / np.sqrt(3.0)
#: 2D face aliases kept from the plane code: x² = -π/2 is "left", x² = +π/2 "right"
FACE_ALIASES = {"left": "x2-", "right": "x2+"}


def lame(E: float, nu: float) -> tuple[float, float]:
    """Lamé parameters (λ, μ) of Young's modulus E (Pa) and Poisson's ratio ν (3D, plane
    strain): λ = Eν/((1+ν)(1-2ν)), μ = E/(2(1+ν))."""
    return E * nu / ((1 + nu) * (1 - 2 * nu)), 0.5 * E / (1 + nu)


def q1_reference(dim: int, gauss=_GAUSS2):
    """Q1 shape functions on [-1, 1]^dim at the tensor Gauss points: (N (nq, nc), dN (dim, nq,
    nc), corner offsets (nc, dim) in C order, Gauss offsets (nq, dim) in C order)."""
    corners = np.array(list(itertools.product((0, 1), repeat=dim)))
    qidx = np.array(list(itertools.product(range(len(gauss)), repeat=dim)))
    xi = gauss[qidx]                                                     # (nq, dim)
    s = 2.0 * corners - 1.0                                              # (nc, dim)
    f = 0.5 * (1 + xi[:, None, :] * s[None, :, :])                       # (nq, nc, dim)
    N = np.prod(f, axis=2)
    dN = np.empty((dim, len(xi), len(corners)))
    for k in range(dim):
        others = np.prod(np.delete(f, k, axis=2), axis=2)
        dN[k] = 0.5 * s[None, :, k] * others
    return N, dN, corners, qidx


@dataclass
class ElasticBody:
    """A curvilinear linear elastic body on a structured grid (unknowns u^i at the nodes,
    component-major, see :mod:`shellfriction.fem.grid`).

    chart : FoundationChart of dimension d = grid.dim; grid : StructuredGrid (x³ last);
    lam, mu : Lamé parameters (Pa), or arrays of one value per grid cell along x³ (layers of
    tissue); element : "q1" (default), "q2p1" or "q1p0m" (locking-free,
    odd node counts, see :mod:`shellfriction.fem.mixed`); condensed : "q1p0m" in layers, per
    x³ cell whether the volumetric term is condensed (a "q1p0m" layer) or integrated in full
    (a "q1" layer), None: everywhere. An element that locks at ν = λ/(2(λ + μ)) emits a
    :class:`~shellfriction.fem.element_trust.LockingWarning` (:func:`~shellfriction.fem.element_trust.trust`, with
    the grid's last axis as the thickness; for layers the caller checks each layer)."""

    chart: FoundationChart
    grid: StructuredGrid
    lam: float
    mu: float
    element: str = "q1"
    chunk: int = 2048
    condensed: np.ndarray | None = None
    _cache: dict = field(default_factory=dict, repr=False)

    def __post_init__(self):
        if self.chart.d != self.grid.dim:
            raise ValueError(f"a {self.chart.d}D chart on a {self.grid.dim}D grid")
        if self.element not in ELEMENTS:
            raise ParameterError("element", self.element, "one of: " + ", ".join(ELEMENTS))
        if self.element != "q1":
            cls = MixedQ2P1 if self.element == "q2p1" else MacroQ1P0
            self._cache["mixed"] = cls(self.chart, self.grid, self.lam, self.mu,
                                       self.condensed)
        elif self.condensed is not None:
            raise ParameterError("condensed", "a mask", "None for element 'q1'")
        if np.ndim(self.lam) == 0 and np.ndim(self.mu) == 0:
            warn_if_locking(self.lam, self.mu, self.element, self.grid.shape[-1])

    def per_cell(self, v, sel):
        """A material value ``v`` (scalar, or one value per x³ cell) at the Q1 cells ``sel``
        ((len(sel),) for an array)."""
        if np.ndim(v) == 0:
            return v
        return np.asarray(v, float)[self.grid.cell_index()[-1, sel]]

    @property
    def mixed(self) -> MixedQ2P1 | None:
        """The mixed discretisation of a locking-free element ("q2p1": :class:`MixedQ2P1`,
        "q1p0m": :class:`MacroQ1P0`; pressure, quadrature, blocks), else None."""
        return self._cache.get("mixed")

    def pressure(self, U) -> np.ndarray:
        """Locking-free elements: the pressure coefficients p_h = -λ Π_h ∇_k u^k (Pa), (cells,
        d + 1) for "q2p1", (macro-cells, 1) for "q1p0m" (:meth:`MixedQ2P1.pressure`)."""
        if self.mixed is None:
            raise ParameterError("element", self.element, "'q2p1' or 'q1p0m'",
                                 "the displacement element 'q1' has no pressure unknown")
        return self.mixed.pressure(U)

    @property
    def dim(self) -> int:
        return self.grid.dim

    @property
    def n_dofs(self) -> int:
        return self.dim * self.grid.n_nodes

    # ------------------------------------------------------------------ cells and quadrature
    @cached_property
    def _reference(self):
        return q1_reference(self.dim)

    @cached_property
    def _cells(self):
        """Corner node indices (ne, nc) of every cell, cells in C order."""
        _, _, corners, _ = self._reference
        return self.grid.cell_nodes(corners)

    @property
    def cells(self) -> np.ndarray:
        """Corner node indices (ne, 2^d) of every Q1 cell (C order; :meth:`strain_operator`'s
        local nodes a)."""
        return self._cells

    def quadrature(self):
        """Gauss points Y (d, ne, nq) in the parameters and physical weights w (ne, nq) (m^d;
        ∫ f dΩ ≈ Σ w f(Y)), the points of :meth:`strain_operator`."""
        _, flat = self._gauss_geometry
        grids = np.meshgrid(*self._gauss_axes(), indexing="ij")
        Y = np.array([g.ravel()[flat] for g in grids])
        ne = flat.shape[0]
        _, _, w, _ = self._cell_quantities(np.arange(ne))
        return Y, w

    def metric(self, sel) -> np.ndarray:
        """The metric g_ij at the Gauss points of the cells ``sel``, (ne, nq, d, d)."""
        return self._cell_quantities(sel)[0]

    def _cell_sizes(self, sel):
        """The cell sizes (ne, dim) of the cells ``sel`` (nonuniform grids only)."""
        g = self.grid
        lo = g.cell_index()[:, sel]
        return np.stack([g.cell_sizes(k)[lo[k]] for k in range(g.dim)], axis=1)

    @cached_property
    def _gauss_geometry(self):
        """The chart on the tensor grid of all Gauss abscissae, and the map from (cell, Gauss
        point) to that grid."""
        g = self.grid
        G = self.chart.on_tensor_grid(self._gauss_axes())
        lo = g.cell_index()                                                   # (dim, ne)
        _, _, _, qidx = self._reference
        tidx = 2 * lo[:, :, None] + qidx.T[:, None, :]                             # (dim, ne, nq)
        flat = np.ravel_multi_index(tuple(tidx), tuple(2 * n for n in g.cell_shape))
        return G, flat

    def _cell_quantities(self, sel):
        """Metric, inverse, √g·weight, lowered Christoffel Γ_{j,ic} and reference gradients for
        the cells ``sel``: arrays with axes (cell, Gauss point) first."""
        G, flat = self._gauss_geometry
        d = self.dim
        fq = flat[sel]                                                        # (ne, nq)

        def take(A):
            return np.moveaxis(A.reshape(A.shape[:-d] + (-1,))[..., fq], (-2, -1), (0, 1))

        g, gi = take(G.g), take(G.ginv)                                       # (ne, nq, d, d)
        Gam = take(G.Gamma)                                                   # (ne, nq, l, i, c)
        Glow = np.einsum("eqjl,eqlic->eqjic", g, Gam)
        if self.grid.uniform:
            w = np.prod(np.asarray(self.grid.spacing)) / 2**d                 # Gauss weights 1
        else:
            w = (np.prod(self._cell_sizes(sel), axis=1) / 2**d)[:, None]
        return g, gi, take(G.sqrt_g) * w, Glow

    def strain_operator(self, sel):
        """E[e, q, i, j, c, a]: covariant strain E_ij at Gauss point q of cell e from the DOF of
        component c at corner a (see the module docstring)."""
        N, dN, _, _ = self._reference
        g, gi, wq, Glow = self._cell_quantities(sel)
        if self.grid.uniform:
            h = np.asarray(self.grid.spacing)
            dN = dN * (2.0 / h)[:, None, None]                                # ∂_i N_a (i, q, a)
            dNq = np.moveaxis(dN, 0, 1)[None]                                 # (1, q, i, a)
        else:
            scale = 2.0 / self._cell_sizes(sel)                               # (ne, i)
            dNq = np.moveaxis(dN, 0, 1)[None] * scale[:, None, :, None]       # (ne, q, i, a)
        # ½ g_jc ∂_iN_a + ½ g_ic ∂_jN_a, then + ½ (Γ_{j,ic} + Γ_{i,jc}) N_a
        A = g[:, :, None, :, :, None] * dNq[:, :, :, None, None, :]           # [e,q,i,j,c,a]
        E = 0.5 * (A + np.swapaxes(A, 2, 3))
        E += 0.5 * (np.swapaxes(Glow, 2, 3) + Glow)[..., None] * N[None, :, None, None, None, :]
        return E, gi, wq

    def element_matrices(self, sel) -> np.ndarray:
        """Element stiffness matrices (len(sel), d·2^d, d·2^d) of the Q1 cells ``sel``, local DOF
        (c, a) at c·2^d + a: Σ_q w_q √g B_ijᵀ C^{ijkl} B_kl with B the strain matrix at a Gauss
        point and C^{ijkl} = 2μ g^ik g^jl + λ g^ij g^kl (B is symmetric in ij, so 2μ g^ik g^jl
        acts as μ (g^ik g^jl + g^il g^jk)), C on the (ij), (kl) pairs as a d² × d² matrix per
        Gauss point, applied by batched matrix products."""
        d = self.dim
        m = d * self._cells.shape[1]
        E, gi, wq = self.strain_operator(sel)
        n, nq = E.shape[:2]
        Em = E.reshape(n, nq, d * d, m)                                      # [e,q,(ij),(c a)]
        mu, lam = self.mu, self.lam
        if np.ndim(mu) or np.ndim(lam):                      # layers: one value per x³ cell
            mu = np.broadcast_to(self.per_cell(mu, sel), (n,))[:, None, None, None]
            lam = np.broadcast_to(self.per_cell(lam, sel), (n,))[:, None, None, None]
        C = 2 * mu * np.einsum("eqik,eqjl->eqijkl", gi, gi).reshape(n, nq, d * d, d * d)
        C += lam * (gi.reshape(n, nq, d * d, 1) * gi.reshape(n, nq, 1, d * d))
        C *= np.broadcast_to(wq, (n, nq))[:, :, None, None]
        return np.einsum("eqkm,eqkn->emn", Em, C @ Em, optimize=True)

    def _repeating_axes(self) -> tuple:
        """The axes other than x³ along which every cell's element matrix equals its
        neighbour's: the chart's metric, inverse, √g and Christoffel symbols at the Gauss points
        are the same along the axis to rounding (within :data:`REPEAT_RTOL` of each array's
        largest entry: a circle's metric a²(sin² + cos²) varies in its last bits; e.g. x² on a
        circle, x¹ on a cylinder, both on a circular cylinder) and the cells along it are equal
        (materials vary along x³ only)."""
        g = self.grid
        G, _ = self._gauss_geometry
        arrays = [(A, REPEAT_RTOL * np.abs(A).max()) for A in (G.g, G.ginv, G.sqrt_g, G.Gamma)]
        out = []
        for k in range(g.dim - 1):
            h = g.cell_sizes(k)
            if g.cell_shape[k] < 2 or not (h == h[0]).all():
                continue
            if all(np.abs(A - np.take(A, [0], axis=A.ndim - g.dim + k)).max() <= tol  # points
                   for A, tol in arrays):                                          # trail
                out.append(k)
        return tuple(out)

    @cached_property
    def K(self) -> sp.csr_matrix:
        """Stiffness matrix (n_dofs × n_dofs, CSR) in the grid's DOF order, from
        :meth:`element_matrices`; along the axes where they repeat (:meth:`_repeating_axes`)
        those of the first cells serve every cell. Element "q2p1": :attr:`shellfriction.fem.
        mixed.MixedQ2P1.K`."""
        if self.mixed is not None:
            return self.mixed.K
        cells = self._cells
        ne, nc = cells.shape
        d, nn = self.dim, self.grid.n_nodes
        m = d * nc
        lo = self.grid.cell_index()
        rep = list(self._repeating_axes())
        lo[rep] = 0                                          # each cell's representative
        own = np.ravel_multi_index(tuple(lo), self.grid.cell_shape)
        sel = np.unique(own)
        Ke = np.concatenate([self.element_matrices(sel[s:s + self.chunk])
                             for s in range(0, sel.size, self.chunk)])
        vals = Ke[np.searchsorted(sel, own)].ravel() if sel.size < ne else Ke.ravel()
        dofs = (np.arange(d)[None, :, None] * nn + cells[:, None, :]).reshape(ne, m)
        K = sp.coo_matrix((vals, (np.repeat(dofs, m, axis=1).ravel(),
                                  np.tile(dofs, (1, m)).ravel())), shape=(d * nn, d * nn)).tocsr()
        K.sum_duplicates()
        return K

    def energy(self, U) -> float:
        """Strain energy ½ Uᵀ K U (J; per m of cylinder in 2D)."""
        U = np.asarray(U, float).ravel()
        return 0.5 * float(U @ (self.K @ U))

    # ------------------------------------------------------------------ loads
    def body_load(self, f) -> np.ndarray:
        """Consistent load of a body force density ``f(*coords) -> (d, ...)`` (N/m³, Cartesian
        components, a function of the curvilinear coordinates): F_(c,a) = ∫ f·g_c N_a √g dx
        (2^d Gauss points per cell; "q2p1": 3^d per macro-cell)."""
        if self.element == "q2p1":
            return self.mixed.body_load(f)
        G, flat = self._gauss_geometry
        N, _, _, _ = self._reference
        d, nn = self.dim, self.grid.n_nodes
        pts = np.array(np.meshgrid(*self._gauss_axes(), indexing="ij"))
        fv = np.asarray(f(*pts), float)
        comp = np.einsum("i...,ic...->c...", fv, G.base) * G.sqrt_g          # f·g_c √g
        comp = comp.reshape(d, -1)[:, flat]                                   # (d, ne, nq)
        if self.grid.uniform:
            w = np.prod(np.asarray(self.grid.spacing)) / 2**d
        else:
            w = (np.prod(self._cell_sizes(np.arange(self._cells.shape[0])), axis=1)
                 / 2**d)[:, None]
        F = np.zeros(self.n_dofs)
        vals = w * np.einsum("ceq,qa->cea", comp, N)
        for c in range(d):
            np.add.at(F, self._cells.ravel() + c * nn, vals[c].ravel())
        return F

    def _gauss_axes(self):
        g = self.grid
        return [(g.cell_start(k)[:, None] + 0.5 * (_GAUSS2[None, :] + 1)
                 * g.cell_sizes(k)[:, None]).ravel() for k in range(g.dim)]

    def face_load(self, face: str, traction) -> np.ndarray:
        """Consistent load of a physical traction on a face: ``traction(*coords) -> (d, ...)``
        (N/m², Cartesian). F_(c,a) = ∫ t·g_c N_a dA, with dA the face's physical area element
        (3-point Gauss per face axis; in 2D a face is an edge and dA its arc length; "q2p1":
        its quadratic shape functions, 4 points per face axis)."""
        face = FACE_ALIASES.get(face, face)
        if self.element == "q2p1":
            return self.mixed.face_load(face, traction)
        g = self.grid
        F0 = g.face(face)
        d, nn = self.dim, g.n_nodes
        keep = [k for k in range(d) if k != F0.axis]
        gp, gw = np.polynomial.legendre.leggauss(3)
        axes = []
        for k in range(d):
            if k == F0.axis:
                axes.append(np.array([g.axes[k][0 if F0.side == 0 else -1]]))
            else:
                axes.append((g.cell_start(k)[:, None] + 0.5 * (gp[None, :] + 1)
                             * g.cell_sizes(k)[:, None]).ravel())
        G = self.chart.on_tensor_grid(axes)
        pts = np.array(np.meshgrid(*axes, indexing="ij"))
        t = np.asarray(traction(*pts), float)
        gf = G.g[np.ix_(keep, keep)]
        dA = np.sqrt(np.abs(_detstack(gf))) if keep else np.ones(G.sqrt_g.shape)
        comp = np.einsum("i...,ic...->c...", t, G.base) * dA                  # t·g_c dA
        comp = np.squeeze(comp, axis=1 + F0.axis)                             # drop the fixed axis
        # face cells (C order over the kept axes) × 3^(d-1) Gauss points
        fg = F0.grid
        lo = fg.cell_index()
        m = len(keep)
        corners = np.array(list(itertools.product((0, 1), repeat=m)))
        qidx = np.array(list(itertools.product(range(3), repeat=m)))
        xi = gp[qidx]
        s = 2.0 * corners - 1.0
        Nf = np.prod(0.5 * (1 + xi[:, None, :] * s[None, :, :]), axis=2)     # (nq, nc)
        tidx = 3 * lo[:, :, None] + qidx.T[:, None, :]
        flat = np.ravel_multi_index(tuple(tidx), tuple(len(axes[k]) for k in keep))
        fnodes = F0.nodes[fg.cell_nodes(corners)]                             # (nec, nc)
        F = np.zeros(self.n_dofs)
        wq = np.prod(gw[qidx], axis=1)
        if fg.uniform:
            wq = wq * np.prod([0.5 * g.spacing[k] for k in keep])
        else:
            half = np.prod([0.5 * fg.cell_sizes(j)[lo[j]] for j in range(m)], axis=0)
        for c in range(d):
            cq = comp[c].reshape(-1)[flat]
            if not fg.uniform:
                cq = cq * half[:, None]
            vals = np.einsum("eq,q,qa->ea", cq, wq, Nf)
            np.add.at(F, fnodes.ravel() + c * nn, vals.ravel())
        return F

    def edge_load(self, edge: str, traction) -> np.ndarray:
        """2D name of :meth:`face_load` (edges "top", "bottom", "left", "right")."""
        return self.face_load(edge, traction)

    def top_load(self, t_T, t_N) -> np.ndarray:
        """2D: load of a traction given by its tangential and outward-normal physical
        components ``t_T(x2)``, ``t_N(x2)`` (N/m², callables) on the top edge."""
        def trac(x2, x3):
            G = self.chart.at(np.array([x2, x3]))
            T = G.base[:, 0] / np.sqrt(G.g[0, 0])
            Nrm = G.base[:, 1]
            return (np.broadcast_to(t_T(x2), x2.shape) * T
                    + np.broadcast_to(t_N(x2), x2.shape) * Nrm)
        return self.face_load("top", trac)

    # ------------------------------------------------------------------ post-processing
    @cached_property
    def _nodal_geometry(self):
        return self.chart.on_tensor_grid(self.grid.axes)

    def fields(self, U) -> np.ndarray:
        """The flat DOF vector as a (d, *shape) field (u^i)."""
        return np.asarray(U, float).reshape((self.dim,) + self.grid.shape)

    def cartesian(self, U) -> np.ndarray:
        """Cartesian displacement u^i g_i at the nodes, (d, *shape)."""
        return np.einsum("i...,ci...->c...", self.fields(U), self._nodal_geometry.base)

    def positions(self) -> np.ndarray:
        """Physical node positions (d, *shape)."""
        return self._nodal_geometry.X.copy()

    def traction_trace(self, U, row: int = -1, face: str | None = None) -> dict:
        """Stress on a face (default the top, x³ = max; ``row=0``: the bottom) by second-order
        differences of the nodal field (one-sided across the face), as the paper writes them:
        T³_j = λ δ³_j ∇_k u^k + 2μ E_3j (g_33 = 1, g_3α = 0). In 2D
        T³₃ = λ (∂₂u² + Γ̄²₂₂u² + Γ̄²₂₃u³) + (λ + 2μ) ∂₃u³ (Pa) and
        T³₂ = μ (ψ̄₂² ∂₃u² + ∂₂u³) (Pa·m). Returns ``T3`` (d, face nodes) with T³_j, ``T33``,
        and for 2D ``T32`` and the physical shear σ_NT = T³₂/ψ̄₂ (``shear``)."""
        if face is None:
            face = "top" if row in (-1, self.grid.shape[-1] - 1) else "bottom"
        g, d = self.grid, self.dim
        u = self.fields(U).reshape(d, -1)
        Gn = self._nodal_geometry
        Dk = [g.D(k, 1) for k in range(d)]
        grad = np.array([[Dk[i] @ u[l] for i in range(d)] for l in range(d)])   # ∂_i u^l
        Gam = Gn.Gamma.reshape(d, d, d, -1)
        cov = grad + np.einsum("likn,kn->lin", Gam, u)                          # ∇_i u^l
        gm = Gn.g.reshape(d, d, -1)
        E3 = 0.5 * (np.einsum("jln,ln->jn", gm, cov[:, d - 1]) + gm[d - 1, d - 1] * cov[d - 1])
        div = np.einsum("iin->n", cov)
        lam, mu = self._face_material(face)
        T3 = 2 * mu * E3
        T3[d - 1] += lam * div
        sel = g.face(FACE_ALIASES.get(face, face)).nodes
        out = dict(T3=T3[:, sel], T33=T3[d - 1, sel])
        if d == 2:
            psi = np.sqrt(gm[0, 0, sel])
            out.update(T32=T3[0, sel], shear=T3[0, sel] / psi)
        return out

    def _face_material(self, face: str) -> tuple:
        """(λ, μ) next to a face: the scalars, or in layers the first or last x³ cell's for
        the bottom or top face (other faces cross the layers: refused)."""
        if np.ndim(self.lam) == 0 and np.ndim(self.mu) == 0:
            return self.lam, self.mu
        if face not in ("top", "bottom"):
            raise ParameterError("face", face, "top or bottom for a layered body")
        j = -1 if face == "top" else 0
        pick = (lambda v: v if np.ndim(v) == 0 else float(np.asarray(v)[j]))
        return pick(self.lam), pick(self.mu)

    def face_weights(self, face: str) -> np.ndarray:
        """Consistent nodal weights ∫ N_a over a face in the parameters (C order over the face's
        nodes): the tensor trapezoid weights for "q1" and "q1p0m", Simpson's for "q2p1". A nodal
        force r_a of a smooth traction t is ≈ t_a √(det g_face) × this weight."""
        face = FACE_ALIASES.get(face, face)
        if self.element == "q2p1":
            return self.mixed.face_weights(face)
        return self.grid.face(face).grid.weights().ravel()

    def reaction_traction(self, U, F_other=None, row: int = -1, face: str | None = None) -> dict:
        """Variationally consistent traction on a face: the nodal reaction r = K U - F_other
        (F_other: all loads except those on that face) on the face's DOFs, divided by the area
        weights (:meth:`face_weights`). Second-order accurate inside the face (the finite-difference
        :meth:`traction_trace` is first order). Returns the physical normal traction σ·N
        (``normal``), the Cartesian traction vector (``vector``, (d, face nodes)) and in 2D the
        tangential one σ·T (``tangential``)."""
        if face is None:
            face = "top" if row in (-1, self.grid.shape[-1] - 1) else "bottom"
        g, d, nn = self.grid, self.dim, self.grid.n_nodes
        r = self.K @ np.asarray(U, float).ravel()
        if F_other is not None:
            r = r - F_other
        F0 = g.face(FACE_ALIASES.get(face, face))
        sel = F0.nodes
        Gn = self._nodal_geometry
        base = Gn.base.reshape(d, d, -1)[:, :, sel]
        gm = Gn.g.reshape(d, d, -1)[:, :, sel]
        keep = [k for k in range(d) if k != F0.axis]
        dA = np.sqrt(np.abs(_detstack(gm[np.ix_(keep, keep)]))) * self.face_weights(F0.name)
        contra = np.einsum("kln,cln->ckn", _invstack(gm), base)                # g^k
        rk = np.array([r[sel + c * nn] for c in range(d)])                    # r_c = t·g_c dA
        vec = np.einsum("ckn,kn->cn", contra, rk) / dA
        out = dict(vector=vec, normal=rk[d - 1] / dA)
        if d == 2:
            out["tangential"] = rk[0] / (np.sqrt(gm[0, 0]) * dA)
        return out


def _detstack(M):
    return np.linalg.det(np.moveaxis(M.reshape(M.shape[:2] + (-1,)), -1, 0)).reshape(M.shape[2:])


def _invstack(M):
    s = M.shape
    return np.moveaxis(np.linalg.inv(np.moveaxis(M.reshape(s[:2] + (-1,)), -1, 0)), 0, -1
                       ).reshape(s)
