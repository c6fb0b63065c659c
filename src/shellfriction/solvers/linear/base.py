"""The protocol every linear-solver backend follows (:class:`Factorization`), where the unknowns
sit (:class:`Structure`, :func:`grid_structure`), the backends' shared bookkeeping
(:class:`FactorizationBase`) and the generic Schur complement for a backend without one
(:class:`InteriorSchur`). The registry and :func:`~.factorize.factorize` are in
:mod:`.factorize`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable, Protocol, runtime_checkable

import numpy as np
import scipy.sparse as sp

from ...errors import ParameterError

__all__ = ["Factorization", "Structure", "grid_structure", "nested_order", "FactorizationBase",
           "InteriorSchur"]


@runtime_checkable
class Factorization(Protocol):
    """What every backend returns. ``info`` holds at least ``ordering`` and, where known,
    ``fill`` (nonzeros of the factor) and ``memory_bytes``; ``schur_index`` is the index array
    given as ``schur=`` (or None)."""

    n: int
    backend: str
    seconds: float
    n_solves: int
    info: dict
    schur_index: np.ndarray | None

    def solve(self, b) -> np.ndarray: ...

    def schur(self, copy: bool = True) -> np.ndarray: ...

    def release_schur(self) -> np.ndarray: ...

    def condensed_rhs(self, b) -> np.ndarray: ...

    def recover(self, b, x_c) -> np.ndarray: ...


@dataclass(frozen=True)
class Structure:
    """Where the unknowns sit: ``nodes`` (n, d) integer grid node of each unknown (d = 2 or 3);
    optionally ``component`` (n,) the displacement component of each unknown and ``points``
    (n, d) the physical position (m) of its node (both for AMG's rigid-body modes)."""

    nodes: np.ndarray
    component: np.ndarray | None = None
    points: np.ndarray | None = None

    def subset(self, idx) -> "Structure":
        pick = (lambda a: None if a is None else a[idx])
        return Structure(self.nodes[idx], pick(self.component), pick(self.points))


def grid_structure(shape, n_components: int, dofs=None, *, layout: str = "component-major",
                   points=None) -> Structure:
    """The :class:`Structure` of a vector field on a structured grid of ``shape`` nodes
    (raster order, last axis fastest) with ``n_components`` unknowns per node, numbered
    ``c * n_nodes + node`` ("component-major", the package's layout) or ``node * n_components
    + c`` ("node-major"); ``dofs``: the unknowns kept (e.g. the free ones), default all;
    ``points``: (n_nodes, d) physical node positions in raster order."""
    shape = tuple(int(s) for s in shape)
    nn = int(np.prod(shape))
    dofs = np.arange(nn * n_components) if dofs is None else np.asarray(dofs, np.int64)
    if layout == "component-major":
        comp, node = np.divmod(dofs, nn)
    elif layout == "node-major":
        node, comp = np.divmod(dofs, n_components)
    else:
        raise ParameterError("layout", layout, "'component-major' or 'node-major'")
    nodes = np.stack(np.unravel_index(node, shape), axis=1)
    pts = None if points is None else np.asarray(points, float)[node]
    return Structure(nodes, comp, pts)


def nested_order(nodes, leaf: int = 64) -> np.ndarray:
    """An order of unknowns at the grid ``nodes`` ((k, d) integers) by geometric bisection:
    the nodes of a box are split across its longest extent at its middle plane, and ordered
    left half, right half (each recursively), then the plane; the unknowns of one node stay
    together. Given as the order of a Schur complement's unknowns (``keep``) to the
    multifrontal factorisation, whose nested dissection cuts the grid the same way, it makes
    the part of the face that a front sees a few contiguous runs of the root (cheaper
    extend-adds); it changes no number, only where it is stored."""
    nodes = np.asarray(nodes, np.int64)
    key = np.lexsort(nodes.T[::-1])                   # by node, raster order
    cuts = []

    def split(idx):
        c = nodes[idx]
        ext = c.max(axis=0) - c.min(axis=0)
        if idx.size <= leaf or ext.max() < 2:
            cuts.append(idx)
            return
        dim = int(np.argmax(ext))
        mid = c[:, dim].min() + ext[dim] // 2
        x = c[:, dim]
        split(idx[x < mid])
        split(idx[x > mid])
        cuts.append(idx[x == mid])

    if nodes.shape[0]:
        split(key)
    return np.concatenate(cuts) if cuts else np.zeros(0, np.int64)


class FactorizationBase:
    """Shared bookkeeping of the backends: right-hand-side checks, the solve counter and the
    refusal of a Schur complement that was not asked for (every backend derives from it)."""

    backend = ""
    schur_index = None

    def checked_rhs(self, b, name="b", rows=None):
        """``b`` as a float array of shape (rows,) or (rows, k) (rows = n by default), counted
        as 1 or k solves; ParameterError naming ``name`` otherwise."""
        b = np.asarray(b, dtype=float)
        n = self.n if rows is None else rows
        if b.ndim not in (1, 2) or b.shape[0] != n:
            raise ParameterError(name, f"array of shape {b.shape}", f"shape ({n},) or ({n}, k)")
        self.n_solves += 1 if b.ndim == 1 else b.shape[1]
        return b

    def refuse_schur(self, what):
        """Raise the ParameterError of a Schur operation ``what`` on a factorisation created
        without ``schur=``."""
        raise ParameterError("schur", None, "an index array", f"{what} needs a factorisation "
                             f"created with factorize(..., schur=idx) (backend {self.backend!r})")

    def schur(self, copy: bool = True):
        self.refuse_schur("schur()")

    def release_schur(self):
        self.refuse_schur("release_schur()")

    def held_schur(self, what):
        """The Schur complement the factorisation holds (``_S``), or the ParameterError of
        ``what`` where release_schur() has handed it over."""
        if getattr(self, "_S", None) is None:
            raise ParameterError("schur", "released", "a Schur complement still held",
                                 f"{what} needs the Schur complement, which release_schur() "
                                 f"handed over (backend {self.backend!r})")
        return self._S

    def condensed_rhs(self, b):
        self.refuse_schur("condensed_rhs()")

    def recover(self, b, x_c):
        self.refuse_schur("recover()")


class InteriorSchur(FactorizationBase):
    """Schur complement for a backend without one: factorise A_ii with ``make_inner`` and form
    S = A_cc - A_ci (A_ii^-1 A_ic) from block solves of ``chunk`` columns of A_ic at a time; a
    full solve goes through S (Cholesky, formed on first use) and two interior solves."""

    def __init__(self, A, idx, make_inner: Callable, backend: str, chunk: int = 256):
        t0 = time.perf_counter()
        A = sp.csr_matrix(A, dtype=float)
        self.n = n = A.shape[0]
        self.backend = backend
        self.schur_index = idx
        self.n_solves = 0
        self._interior = np.setdiff1d(np.arange(n), idx)
        self._inner = make_inner(A[self._interior][:, self._interior])
        self._A_ic = A[self._interior][:, idx].tocsc()
        self._A_ci = A[idx][:, self._interior].tocsr()
        S = A[idx][:, idx].toarray()
        for j0 in range(0, idx.size, chunk):
            j1 = min(idx.size, j0 + chunk)
            S[:, j0:j1] -= self._A_ci @ self._inner.solve(self._A_ic[:, j0:j1].toarray())
        self._S = 0.5 * (S + S.T)
        self._S_chol = None
        self.seconds = time.perf_counter() - t0
        self.info = dict(self._inner.info, schur_method=f"factorise A_ii ({self._inner.backend}),"
                         f" {idx.size} column solves in chunks of {chunk}",
                         memory_bytes=self._inner.info.get("memory_bytes", 0) + S.nbytes)

    def schur(self, copy: bool = True):
        S = self.held_schur("schur()")
        return S.copy() if copy else S

    def release_schur(self):
        """S (symmetric, writable) handed over: the factorisation drops its reference; then
        schur() and solve() refuse, condensed_rhs() and recover() still work."""
        S = self.held_schur("release_schur()")
        self._S = None
        return S

    def condensed_rhs(self, b):
        b = self.checked_rhs(b)
        return b[self.schur_index] - self._A_ci @ self._inner.solve(b[self._interior])

    def recover(self, b, x_c):
        b = self.checked_rhs(b)
        c = self.schur_index
        x_c = np.asarray(x_c, float)
        if x_c.shape != (c.size,) + b.shape[1:]:
            raise ParameterError("x_c", f"array of shape {x_c.shape}", f"shape {(c.size,) + b.shape[1:]}")
        x = np.empty_like(b)
        x[c] = x_c
        x[self._interior] = self._inner.solve(b[self._interior] - self._A_ic @ x_c)
        return x

    def solve(self, b):
        import scipy.linalg as sla                  # loaded on use: the protocol loads without it

        b = np.asarray(b, float)
        if self._S_chol is None:
            self._S_chol = sla.cho_factor(self.held_schur("solve()"))
        x_c = sla.cho_solve(self._S_chol, self.condensed_rhs(b))
        self.n_solves -= 1 if b.ndim == 1 else b.shape[1]      # counted once below
        return self.recover(b, x_c)
