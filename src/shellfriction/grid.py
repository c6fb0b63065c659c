"""The structured (x², x³) grid, its ravel order, finite-difference operators and quadrature.

Ravel order (stated once, used everywhere): a nodal field has shape ``(N2, N3)`` with x² along
axis 0 and x³ along axis 1; node (i2, i3) has flat index ``i2 * N3 + i3``. A displacement field
has shape ``(2, N2, N3)`` (component u² then u³ first), and its flat vector is component-major:
``U = u.reshape(-1)``, so DOF ``c * N2 * N3 + i2 * N3 + i3``.

All difference operators are second-order accurate including their boundary closures (one-sided
stencils), and are exact on polynomials of degree 2 (first and second derivative) and degree 5
(fourth derivative, whose closure uses 7-point one-sided stencils) — see the tests.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.sparse as sp

from .errors import ParameterError

HALF_PI = 0.5 * np.pi


def _check_n(name, n, lo):
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < lo:
        raise ParameterError(name, n, f"integers >= {lo}")
    return int(n)


@dataclass(frozen=True)
class Grid:
    """Uniform grid of N2 × N3 nodes over [x2_min, x2_max] × [x3_min, x3_max] (rad × m).

    The foundation grid is ``Grid(N2, N3, -L, 0)``; the overlying body of Model B uses
    ``Grid(N2, N3b, 0, h)``.
    """

    N2: int
    N3: int
    x3_min: float
    x3_max: float
    x2_min: float = -HALF_PI
    x2_max: float = HALF_PI

    def __post_init__(self):
        _check_n("N2", self.N2, 5)
        _check_n("N3", self.N3, 3)
        if not self.x3_max > self.x3_min or not self.x2_max > self.x2_min:
            raise ParameterError("grid extent", (self.x3_min, self.x3_max), "x3_min < x3_max")

    @cached_property
    def x2(self) -> np.ndarray:
        return np.linspace(self.x2_min, self.x2_max, self.N2)

    @cached_property
    def x3(self) -> np.ndarray:
        return np.linspace(self.x3_min, self.x3_max, self.N3)

    @property
    def dx2(self) -> float:
        return (self.x2_max - self.x2_min) / (self.N2 - 1)

    @property
    def dx3(self) -> float:
        return (self.x3_max - self.x3_min) / (self.N3 - 1)

    @property
    def n_nodes(self) -> int:
        return self.N2 * self.N3

    def mesh(self):
        """(X2, X3) nodal coordinate arrays of shape (N2, N3)."""
        return np.meshgrid(self.x2, self.x3, indexing="ij")

    def node(self, i2, i3):
        """Flat node index of (i2, i3)."""
        return np.asarray(i2) * self.N3 + np.asarray(i3)

    def row(self, i3: int) -> np.ndarray:
        """Flat node indices of the grid row x³ = x3[i3] (i3 = -1: the top row), in x² order."""
        return self.node(np.arange(self.N2), i3 % self.N3)

    def dofs(self, nodes, component: int) -> np.ndarray:
        """Flat DOF indices of component 0 (u²) or 1 (u³) at the given nodes."""
        return component * self.n_nodes + np.asarray(nodes)

    # --- quadrature
    def weights2(self) -> np.ndarray:
        """Trapezoid weights along x² (length N2)."""
        return trapezoid_weights(self.N2, self.dx2)

    def weights3(self) -> np.ndarray:
        return trapezoid_weights(self.N3, self.dx3)

    def weights(self) -> np.ndarray:
        """2D trapezoid weights, shape (N2, N3) (multiply by √g for the physical area)."""
        return np.outer(self.weights2(), self.weights3())

    # --- difference operators on the grid (acting on flat nodal vectors)
    def contact_last_order(self, free) -> tuple[np.ndarray, np.ndarray]:
        """Orders for a factorisation that carries the top row's Schur complement, on a grid
        whose bottom row is clamped: (contact, interior), positions in the sorted free-DOF index
        array ``free`` of the top-row DOFs ([u² row, u³ row]) and of every other free DOF, the
        latter node by node (both components together) in nested-dissection order."""
        top = np.concatenate([self.dofs(self.row(-1), 0), self.dofs(self.row(-1), 1)])
        nodes = nested_dissection(self.N2, self.N3 - 2)          # rows 1 .. N3-2
        i2, i3 = np.divmod(nodes, self.N3 - 2)
        full = i2 * self.N3 + (i3 + 1)
        inner = np.column_stack([full, full + self.n_nodes]).ravel()
        return np.searchsorted(free, top), np.searchsorted(free, inner)

    def D2(self, order: int = 1) -> sp.csr_matrix:
        """∂/∂x² (order 1), ∂²/∂x²² (2) or ∂⁴/∂x²⁴ (4) on flat nodal vectors."""
        return sp.kron(diff_matrix(self.N2, self.dx2, order), sp.identity(self.N3), "csr")

    def D3(self, order: int = 1) -> sp.csr_matrix:
        """∂/∂x³ (order 1), ∂²/∂x³² (2) or ∂⁴/∂x³⁴ (4) on flat nodal vectors."""
        return sp.kron(sp.identity(self.N2), diff_matrix(self.N3, self.dx3, order), "csr")


def nested_dissection(n2: int, n3: int, leaf: int = 6) -> np.ndarray:
    """Geometric nested-dissection order of the nodes of an n2 × n3 grid (flat index
    i2 * n3 + i3): recursively split the longer side by a separator line, order both halves,
    then the separator."""
    out: list[np.ndarray] = []

    def rec(a2, b2, a3, b3):
        w2, w3 = b2 - a2, b3 - a3
        if w2 <= 0 or w3 <= 0:
            return
        if w2 * w3 <= leaf * leaf or min(w2, w3) <= 2:
            i2, i3 = np.meshgrid(np.arange(a2, b2), np.arange(a3, b3), indexing="ij")
            out.append((i2 * n3 + i3).ravel())
            return
        if w2 >= w3:
            m = (a2 + b2) // 2
            rec(a2, m, a3, b3)
            rec(m + 1, b2, a3, b3)
            out.append(m * n3 + np.arange(a3, b3))
        else:
            m = (a3 + b3) // 2
            rec(a2, b2, a3, m)
            rec(a2, b2, m + 1, b3)
            out.append(np.arange(a2, b2) * n3 + m)

    rec(0, n2, 0, n3)
    return np.concatenate(out)



def trapezoid_weights(n: int, h: float) -> np.ndarray:
    w = np.full(n, h)
    w[0] = w[-1] = 0.5 * h
    return w


# one-sided second-order closures: (offsets from the boundary node, weights) per derivative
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
