"""Structured grids of any dimension, their named faces, ravel order, difference operators and
quadrature weights.

Ravel order (stated once, used everywhere): a grid of shape ``(n_0, ..., n_{d-1})`` numbers its
nodes in C order, node (i_0, ..., i_{d-1}) -> ``np.ravel_multi_index(i, shape)``; the foundation
grid is ``(N2, N3)`` over (x², x³) in 2D and ``(N1, N2, N3)`` over (x¹, x², x³) in 3D, x³ always
last. A vector field of c components has shape ``(c, *shape)`` and its flat vector is
component-major: DOF ``k * n_nodes + node``.

Faces: ``bottom`` and ``top`` are the two ends of the last axis (x³ = min, max); the other axes'
ends are named after the axis, e.g. ``x2-``/``x2+`` (the shell's ends x² = ∓π/2) and
``x1-``/``x1+`` (the end faces of a 3D body). A *periodic* axis (x² around a closed turn) has no
ends: its n nodes over [lower, upper) make n cells, the last joining node n - 1 to node 0 (no
duplicate node at ``upper``), and it has no faces. A :class:`Face` holds the face's node indices in C
order over the remaining axes and the face's own grid, so that an operator defined on a face
(the shell on the contact surface) is built on a grid of one dimension less.

Node coordinates: uniform along every axis (``spacing``), except along an axis given explicit
``coords`` (strictly increasing, e.g. the foundation's x³ through layers of tissue, piecewise
uniform), whose cells have sizes :meth:`StructuredGrid.cell_sizes` and whose ``spacing`` entry is
None. Cells of every element are enumerated by :meth:`StructuredGrid.cell_nodes`.

All difference operators are second-order accurate including their one-sided boundary
closures, and exact on polynomials of degree 2 (first and second derivative) and 5 (fourth);
along a periodic axis they are the central stencils wrapped around (:func:`periodic_diff_matrix`).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property, reduce

import numpy as np
import scipy.sparse as sp

from ..errors import ParameterError


@dataclass(frozen=True)
class Face:
    """A face of a grid: ``nodes`` (flat indices into the parent grid, C order over the face's
    axes), ``grid`` (the face's own grid), ``axis`` and ``side`` (0: min, 1: max) of the parent
    axis held fixed."""

    name: str
    nodes: np.ndarray
    grid: "StructuredGrid"
    axis: int
    side: int


@dataclass(frozen=True)
class StructuredGrid:
    """A tensor grid of ``shape`` nodes over the box [lower, upper] (one entry per axis, in the
    axes' units: rad for x², m for x¹ and x³), uniform along each axis unless ``coords`` gives
    its node coordinates; ``periodic`` marks the axes that close on themselves (period
    upper - lower, n nodes and n cells; see the module docstring)."""

    shape: tuple
    lower: tuple
    upper: tuple
    names: tuple
    periodic: tuple = ()
    coords: tuple = ()

    def __post_init__(self):
        shape_in = tuple(self.shape)
        object.__setattr__(self, "shape", tuple(int(n) if isinstance(n, (int, np.integer))
                                                else n for n in shape_in))
        object.__setattr__(self, "lower", tuple(float(v) for v in self.lower))
        object.__setattr__(self, "upper", tuple(float(v) for v in self.upper))
        object.__setattr__(self, "names", tuple(self.names))
        if not (len(self.shape) == len(self.lower) == len(self.upper) == len(self.names)):
            raise ValueError("shape, lower, upper and names must have one entry per axis")
        for n, nm in zip(shape_in, self.names):
            key = f"N{nm[1:]}" if nm.startswith("x") else f"N_{nm}"
            if isinstance(n, (bool, np.bool_)) or not isinstance(n, (int, np.integer)) or n < 2:
                raise ParameterError(key, n, "integers >= 2")
        for lo, hi, nm in zip(self.lower, self.upper, self.names):
            if not (np.isfinite(lo) and np.isfinite(hi) and hi > lo):
                raise ParameterError(f"grid extent along {nm}", (lo, hi), "lower < upper")
        self._normalise_layout()

    def _normalise_layout(self):
        """``periodic`` as one bool per axis, ``coords`` as one None or float tuple per axis."""
        d = len(self.shape)
        per = tuple(bool(p) for p in self.periodic) if self.periodic else (False,) * d
        crd = tuple(self.coords) if self.coords else (None,) * d
        if len(per) != d or len(crd) != d:
            raise ValueError("periodic and coords must have one entry per axis")
        out = []
        for k, c in enumerate(crd):
            if c is None:
                out.append(None)
                continue
            c = tuple(float(v) for v in c)
            ok = (len(c) == self.shape[k] and not per[k] and np.all(np.diff(c) > 0)
                  and c[0] == self.lower[k] and c[-1] == self.upper[k])
            if not ok:
                raise ValueError(f"coords along {self.names[k]}: {self.shape[k]} increasing "
                                 "values from lower to upper on a non-periodic axis")
            out.append(c)
        if any(p and n < 3 for p, n in zip(per, self.shape)):
            raise ValueError("a periodic axis needs at least 3 nodes")
        object.__setattr__(self, "periodic", per)
        object.__setattr__(self, "coords", tuple(out))

    # ------------------------------------------------------------------------ basics
    @property
    def dim(self) -> int:
        return len(self.shape)

    @property
    def n_nodes(self) -> int:
        return int(np.prod(self.shape))

    @cached_property
    def axes(self) -> tuple:
        """The 1D node coordinates of every axis (a periodic axis: ``upper`` excluded)."""
        out = []
        for lo, hi, n, p, c in zip(self.lower, self.upper, self.shape, self.periodic,
                                   self.coords):
            if c is not None:
                out.append(np.array(c))
            else:
                out.append(np.linspace(lo, hi, n, endpoint=not p))
        return tuple(out)

    @property
    def spacing(self) -> tuple:
        """The node spacing of every uniform axis ((upper - lower)/n on a periodic one); None
        for an axis of explicit ``coords`` (see :meth:`cell_sizes`)."""
        return tuple(None if c is not None else (hi - lo) / (n if p else n - 1)
                     for lo, hi, n, p, c in zip(self.lower, self.upper, self.shape,
                                                self.periodic, self.coords))

    @property
    def uniform(self) -> bool:
        """True unless some axis has explicit ``coords``."""
        return all(c is None for c in self.coords)

    # ------------------------------------------------------------------------ cells
    @property
    def cell_shape(self) -> tuple:
        """Cells per axis: n - 1, or n along a periodic axis."""
        return tuple(n if p else n - 1 for n, p in zip(self.shape, self.periodic))

    @property
    def n_cells(self) -> int:
        return int(np.prod(self.cell_shape))

    def cell_sizes(self, axis: int) -> np.ndarray:
        """The sizes of the cells along ``axis`` (in the axis' units), (cell_shape[axis],)."""
        h = self.spacing[axis]
        if h is not None:
            return np.full(self.cell_shape[axis], h)
        return np.diff(self.axes[axis])

    def cell_start(self, axis: int) -> np.ndarray:
        """The coordinate of the lower node of every cell along ``axis``."""
        return self.axes[axis][:self.cell_shape[axis]]

    def cell_index(self, cshape=None) -> np.ndarray:
        """The multi-index (dim, ne) of every cell (C order) of a cell grid ``cshape``
        (default :attr:`cell_shape`; e.g. the macro-cells of a mixed element)."""
        cshape = self.cell_shape if cshape is None else tuple(cshape)
        return np.array(np.unravel_index(np.arange(int(np.prod(cshape))), cshape))

    def cell_nodes(self, offsets, stride: int = 1, cshape=None) -> np.ndarray:
        """Node indices (ne, len(offsets)) of every cell: the node ``stride * lo + offset`` for
        each node offset (rows of ``offsets``, (k, dim)), wrapped around periodic axes; cells in
        C order over ``cshape`` (default :attr:`cell_shape`)."""
        lo = self.cell_index(cshape)
        idx = stride * lo[:, :, None] + np.asarray(offsets).T[:, None, :]        # (dim, ne, k)
        for k, p in enumerate(self.periodic):
            if p:
                idx[k] %= self.shape[k]
        return np.ravel_multi_index(tuple(idx), self.shape)

    def __getattr__(self, name: str):
        """``grid.x2`` is the node coordinates of the axis named x2, ``grid.dx2`` its spacing and
        ``grid.N2`` its number of nodes (for any axis name x<k>)."""
        names = self.__dict__.get("names", ())
        for prefix, attr in (("dx", "spacing"), ("N", "shape"), ("x", "axes")):
            if name.startswith(prefix):
                key = "x" + name[len(prefix):]
                if key in names:
                    return getattr(self, attr)[names.index(key)]
        raise AttributeError(name)

    def axis(self, name: str) -> int:
        """Index of the axis called ``name`` (e.g. "x2")."""
        return self.names.index(name)

    def mesh(self) -> tuple:
        """Nodal coordinate arrays of shape ``shape``, one per axis."""
        return tuple(np.meshgrid(*self.axes, indexing="ij"))

    def points(self) -> np.ndarray:
        """All node coordinates, (dim, n_nodes) in ravel order."""
        return np.array([g.ravel() for g in self.mesh()])

    def node(self, *idx):
        """Flat node index of the multi-index (i_0, ..., i_{d-1})."""
        return np.ravel_multi_index(tuple(np.asarray(i) for i in idx), self.shape)

    def layer(self, i: int) -> np.ndarray:
        """Flat node indices of the layer x³ = x3[i] of the last axis (i = -1: the top), in C
        order over the other axes."""
        idx = [np.arange(n) for n in self.shape]
        idx[-1] = np.array([i % self.shape[-1]])
        return np.ravel_multi_index(np.meshgrid(*idx, indexing="ij"), self.shape).ravel()

    def with_last_axis(self, n: int, lower: float, upper: float) -> "StructuredGrid":
        """This grid's nodes along every axis but the last, and ``n`` uniform nodes over
        [lower, upper] along the last (e.g. Model B's overlying body on the foundation's
        contact face)."""
        return StructuredGrid(self.shape[:-1] + (int(n),), self.lower[:-1] + (lower,),
                              self.upper[:-1] + (upper,), self.names, self.periodic)

    def dofs(self, nodes, component: int) -> np.ndarray:
        """Flat DOF indices of a component at the given nodes."""
        return component * self.n_nodes + np.asarray(nodes)

    # ------------------------------------------------------------------------ faces
    def face_names(self) -> tuple:
        out = ["bottom", "top"]
        for nm, p in zip(self.names[:-1], self.periodic[:-1]):
            if not p:
                out += [f"{nm}-", f"{nm}+"]
        return tuple(out)

    def face(self, name: str) -> Face:
        """The face called ``name`` (see :meth:`face_names`)."""
        if name in ("bottom", "top"):
            axis, side = self.dim - 1, int(name == "top")
        elif name[-1:] in "+-" and name[:-1] in self.names[:-1] \
                and not self.periodic[self.names.index(name[:-1])]:
            axis, side = self.names.index(name[:-1]), int(name[-1] == "+")
        else:
            raise ParameterError("face", name, "one of: " + ", ".join(self.face_names()),
                                 "a periodic axis (a closed turn) has no ends"
                                 if name[:-1] in self.names else "")
        idx = [np.arange(n) for n in self.shape]
        idx[axis] = np.array([0 if side == 0 else self.shape[axis] - 1])
        nodes = np.ravel_multi_index(np.meshgrid(*idx, indexing="ij"), self.shape).ravel()
        keep = [k for k in range(self.dim) if k != axis]
        sub = StructuredGrid(tuple(self.shape[k] for k in keep),
                             tuple(self.lower[k] for k in keep),
                             tuple(self.upper[k] for k in keep),
                             tuple(self.names[k] for k in keep),
                             tuple(self.periodic[k] for k in keep),
                             tuple(self.coords[k] for k in keep)) if keep else None
        return Face(name=name, nodes=nodes, grid=sub, axis=axis, side=side)

    # ------------------------------------------------------------------------ quadrature
    def weights_along(self, axis: int) -> np.ndarray:
        """Trapezoid weights of one axis (uniform h along a periodic one; the nonuniform
        trapezoid rule along an axis of explicit ``coords``)."""
        if self.periodic[axis]:
            return np.full(self.shape[axis], self.spacing[axis])
        if self.coords[axis] is not None:
            dx = np.diff(self.axes[axis])
            return 0.5 * (np.r_[dx, 0.0] + np.r_[0.0, dx])
        return trapezoid_weights(self.shape[axis], self.spacing[axis])

    def weights(self) -> np.ndarray:
        """Tensor trapezoid weights, shape ``shape`` (multiply by √g for the physical
        measure)."""
        w = [self.weights_along(k) for k in range(self.dim)]
        return reduce(np.multiply.outer, w)

    # ------------------------------------------------------------------------ operators
    def D(self, axis: int, order: int = 1) -> sp.csr_matrix:
        """The ``order``-th derivative (1, 2 or 4) along ``axis`` on flat nodal vectors (order 1
        only along an axis of explicit ``coords``)."""
        mats = [sp.identity(n, format="csr") for n in self.shape]
        mats[axis] = self.diff_along(axis, order)
        return reduce(lambda A, B: sp.kron(A, B, "csr"), mats)

    def diff_along(self, axis: int, order: int = 1) -> sp.csr_matrix:
        """The 1D ``order``-th derivative matrix of one axis (see :meth:`D`)."""
        n = self.shape[axis]
        if self.periodic[axis]:
            return periodic_diff_matrix(n, self.spacing[axis], order)
        if self.coords[axis] is not None:
            if order != 1:
                raise ParameterError("order", order, "1 along a nonuniform axis")
            return nonuniform_first(self.axes[axis])
        return diff_matrix(n, self.spacing[axis], order)

    def kron_along(self, axis: int, M) -> sp.csr_matrix:
        """The 1D operator M (n_axis × k) applied along ``axis``, identity along the others."""
        mats = [sp.identity(n, format="csr") for n in self.shape]
        mats[axis] = sp.csr_matrix(M)
        return reduce(lambda A, B: sp.kron(A, B, "csr"), mats)


def trapezoid_weights(n: int, h: float) -> np.ndarray:
    """Trapezoid weights of n points with spacing h."""
    w = np.full(n, h)
    w[0] = w[-1] = 0.5 * h
    return w


# one-sided second-order closures: (weights at stencil points 0, 1, ... from the boundary)
_CLOSURE = {
    1: [np.array([-1.5, 2.0, -0.5])],
    2: [np.array([2.0, -5.0, 4.0, -1.0])],
}
_CENTRAL = {1: np.array([-0.5, 0.0, 0.5]), 2: np.array([1.0, -2.0, 1.0]),
            4: np.array([1.0, -4.0, 6.0, -4.0, 1.0])}


def diff_matrix(n: int, h: float, order: int) -> sp.csr_matrix:
    """Sparse n × n matrix of the ``order``-th derivative (1, 2 or 4) on a uniform 1D grid of
    spacing h: central stencils inside, one-sided second-order stencils at the ends."""
    if order not in _CENTRAL:
        raise ParameterError("order", order, "1, 2 or 4")
    c = _CENTRAL[order]
    half = len(c) // 2
    if n < 2 * half + 3:
        raise ParameterError("n", n, f">= {2 * half + 3} points for derivative order {order}")
    rows, cols, vals = [], [], []
    for i in range(half, n - half):
        rows += [i] * len(c)
        cols += list(range(i - half, i + half + 1))
        vals += list(c)
    closures = _fourth_closures() if order == 4 else _CLOSURE[order]
    sign = -1.0 if order % 2 else 1.0          # odd derivatives change sign under reflection
    for k, w in enumerate(closures):           # node k from the left, node n-1-k from the right
        for j, wj in enumerate(w):             # stencil point j (absolute, counted from the end)
            if wj != 0.0:
                rows += [k, n - 1 - k]
                cols += [j, n - 1 - j]
                vals += [wj, sign * wj]
    M = sp.csr_matrix((vals, (rows, cols)), shape=(n, n))
    return M / h**order


def periodic_diff_matrix(n: int, h: float, order: int) -> sp.csr_matrix:
    """Sparse n × n matrix of the ``order``-th derivative (1, 2 or 4) on a periodic uniform 1D
    grid of n nodes and spacing h (node n ≡ node 0): the central stencils, wrapped around."""
    if order not in _CENTRAL:
        raise ParameterError("order", order, "1, 2 or 4")
    c = _CENTRAL[order]
    half = len(c) // 2
    if n < len(c):
        raise ParameterError("n", n, f">= {len(c)} points for derivative order {order}")
    i = np.repeat(np.arange(n), len(c))
    j = (i + np.tile(np.arange(-half, half + 1), n)) % n
    keep = np.tile(c, n) != 0.0
    M = sp.csr_matrix((np.tile(c, n)[keep], (i[keep], j[keep])), shape=(n, n))
    return M / h**order


def nonuniform_first(x) -> sp.csr_matrix:
    """Sparse d/dx on the nodes x (strictly increasing), second order: the three-point formula
    of the neighbouring spacings inside, one-sided three-point formulas at the ends (those of
    ``numpy.gradient`` with ``edge_order=2``)."""
    x = np.asarray(x, float)
    n = x.size
    if n < 3:
        raise ParameterError("n", n, ">= 3 points")
    dx = np.diff(x)
    rows, cols, vals = [], [], []
    for i in range(1, n - 1):
        a, b = dx[i - 1], dx[i]
        rows += [i] * 3
        cols += [i - 1, i, i + 1]
        vals += [-b / (a * (a + b)), (b - a) / (a * b), a / (b * (a + b))]
    for k, (i0, i1, i2) in enumerate(((0, 1, 2), (n - 1, n - 2, n - 3))):
        a, b = x[i1] - x[i0], x[i2] - x[i1]
        rows += [i0] * 3
        cols += [i0, i1, i2]
        vals += [-(2 * a + b) / (a * (a + b)), (a + b) / (a * b), -a / (b * (a + b))]
    return sp.csr_matrix((vals, (rows, cols)), shape=(n, n))


def neumann_first(n: int, h: float) -> sp.csr_matrix:
    """∂/∂x with the end condition ∂u/∂x = 0 built in (the end rows are zero); central
    differences inside."""
    D = diff_matrix(n, h, 1).tolil()
    D[0, :] = 0
    D[n - 1, :] = 0
    return D.tocsr()


def neumann_second(n: int, h: float) -> sp.csr_matrix:
    """∂²/∂x² with ∂u/∂x = 0 at both ends by even reflection (ghost u₋₁ = u₁):
    2(u₁ - u₀)/h² at the ends, central differences inside."""
    D = diff_matrix(n, h, 2).tolil()
    D[0, :] = 0
    D[n - 1, :] = 0
    D[0, 0], D[0, 1] = -2 / h**2, 2 / h**2
    D[n - 1, n - 1], D[n - 1, n - 2] = -2 / h**2, 2 / h**2
    return D.tocsr()


def _fourth_closures():
    """Weights for the fourth derivative at nodes 0 and 1 from the stencil points 0..6, solved
    from the moment conditions (exact on degree ≤ 5 polynomials, so second-order accurate)."""
    out = []
    for k in (0, 1):
        pts = np.arange(7) - k
        A = np.vander(pts, 7, increasing=True).T.astype(float)[:6]
        b = np.zeros(6)
        b[4] = 24.0
        # minimum-norm solution of the 6 moment conditions with 7 points
        w = np.linalg.lstsq(A, b, rcond=None)[0]
        out.append(w)
    return out
