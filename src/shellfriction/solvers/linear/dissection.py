"""Geometric nested dissection of a sparse matrix's unknowns on a structured grid: the elimination
order and assembly tree of :class:`~shellfriction.solvers.linear.multifrontal.StructuredCholesky`
(see its module docstring), also the order SuperLU uses with a structure.

A box of nodes is split across its longest extent by the plane of nodes in its middle; nodes on
one side that A couples to the other side (a stencil wider than one cell, or wrapped around a
periodic axis) join the separator, so the separator separates in A's graph whatever the
stencil; both halves are ordered recursively, then the separator. Boxes of at most ``leaf``
nodes are eliminated whole. The unknowns ``keep`` are left out of the recursion and form the
root front.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from ...errors import ParameterError

__all__ = ["DEFAULT_LEAF", "DissectionTree", "Front", "check_inputs", "dissection_tree"]

#: default maximal number of grid nodes in a leaf box (eliminated whole), see benchmarks/
DEFAULT_LEAF = 64


@dataclass
class Front:
    """One front of the assembly tree: it eliminates the unknowns at positions p0 .. p1-1 of the
    elimination order; ``boundary`` (sorted positions > p1 - 1) are the rows of L below them."""

    p0: int
    p1: int
    children: list
    depth: int
    box: tuple                      # (lowest, highest) grid node of its nodes, for messages
    boundary: np.ndarray = field(default=None, repr=False)


@dataclass
class DissectionTree:
    """The elimination order and assembly tree. ``perm[p]`` is the unknown at position p;
    ``fronts`` are in postorder (children before parents, the root last); if ``n_keep`` > 0 the
    root front holds the ``keep`` unknowns, in the given order, at positions n - n_keep .. n-1."""

    perm: np.ndarray
    fronts: list
    n_keep: int
    leaf: int


def check_inputs(A, coords, keep):
    """(n, coords as int64, keep as int64 or None) of a factorisation's arguments, checked."""
    if not sp.issparse(A) or A.ndim != 2 or A.shape[0] != A.shape[1]:
        raise ParameterError("A", type(A).__name__, "a square scipy.sparse matrix")
    n = A.shape[0]
    coords = np.asarray(coords)
    if coords.ndim != 2 or coords.shape[0] != n or coords.shape[1] not in (1, 2, 3) \
            or not np.issubdtype(coords.dtype, np.integer):
        raise ParameterError("coords", f"array of shape {coords.shape}, dtype {coords.dtype}",
                             f"an integer array of shape ({n}, d), d = 2 or 3 (the grid node of "
                             "each unknown)")
    if keep is not None:
        keep = np.asarray(keep)
        if keep.ndim != 1 or (keep.size and not np.issubdtype(keep.dtype, np.integer)):
            raise ParameterError("keep", f"array of shape {keep.shape}", "a 1-D integer index array")
        keep = keep.astype(np.int64)
        if keep.size and (keep.min() < 0 or keep.max() >= n):
            raise ParameterError("keep", f"indices in [{keep.min()}, {keep.max()}]", f"[0, {n - 1}]")
        if np.unique(keep).size != keep.size:
            raise ParameterError("keep", "an index array with repeated entries", "distinct indices")
    return n, coords.astype(np.int64), keep


def _gather(indptr, indices, rows):
    """indices[indptr[r]:indptr[r+1]] for all r in rows, concatenated."""
    counts = indptr[rows + 1] - indptr[rows]
    total = int(counts.sum())
    if total == 0:
        return indices[:0]
    offs = np.repeat(indptr[rows] - np.concatenate([[0], np.cumsum(counts)[:-1]]), counts)
    return indices[offs + np.arange(total)]


def dissection_tree(A, coords, keep=None, leaf: int = DEFAULT_LEAF) -> DissectionTree:
    """Geometric nested-dissection order of A's unknowns on the grid ``coords`` with the ``keep``
    unknowns last (see the module docstring). Also the order SuperLU uses with a structure."""
    n, coords, keep = check_inputs(A, coords, keep)
    if isinstance(leaf, bool) or not isinstance(leaf, (int, np.integer)) or leaf < 1:
        raise ParameterError("leaf", leaf, "integers >= 1 (grid nodes per leaf box)")
    in_rec = np.ones(n, bool)
    if keep is not None:
        in_rec[keep] = False
    rec = np.flatnonzero(in_rec)
    # grid nodes of the unknowns in the recursion, numbered in raster order of their coords
    c = coords[rec]
    lo = c.min(axis=0) if rec.size else np.zeros(coords.shape[1], np.int64)
    key = np.ravel_multi_index((c - lo).T, tuple(c.max(axis=0) - lo + 1)) if rec.size else rec
    ukey, node_of = np.unique(key, return_inverse=True)
    node_of = node_of.ravel()
    nn = ukey.size
    first = np.zeros(nn, np.int64)
    first[node_of] = np.arange(rec.size)
    ncoord = c[first]                           # grid node of each node id
    # node -> its unknowns (CSR), unknowns of a node in index order
    order = np.lexsort((rec, node_of))
    var_ptr = np.concatenate([[0], np.cumsum(np.bincount(node_of, minlength=nn))])
    var_of_node = rec[order]
    # node adjacency from A's pattern among the recursion's unknowns
    Ar = sp.csr_matrix(A)[rec][:, rec].tocoo()
    off = Ar.row != Ar.col
    G = sp.csr_matrix((np.ones(int(off.sum()), np.int8), (node_of[Ar.row[off]],
                       node_of[Ar.col[off]])), shape=(nn, nn))
    G.sum_duplicates()
    g_ptr, g_ind = G.indptr, G.indices
    # the largest coordinate step of a coupling along each axis: where it is 1 (a stencil of
    # one cell, not wrapped around), the middle plane separates and no cross check is needed
    Gc = G.tocoo()
    reach = np.abs(ncoord[Gc.row] - ncoord[Gc.col]).max(axis=0) if G.nnz else \
        np.zeros(ncoord.shape[1], np.int64)
    del Gc
    label = np.zeros(nn, np.int8)               # scratch: 1 left, 2 right
    fronts: list[Front] = []
    front_nodes: list[np.ndarray] = []

    def add_front(nodes, children, depth):
        fronts.append(Front(0, 0, children, depth, ()))
        front_nodes.append(nodes)
        return len(fronts) - 1

    def dissect(nodes, depth):
        if nodes.size == 0:
            return None
        cc = ncoord[nodes]
        ext = cc.max(axis=0) - cc.min(axis=0)
        if nodes.size <= leaf or ext.max() < 2:
            return add_front(nodes, [], depth)
        dim = int(np.argmax(ext))
        x = cc[:, dim]
        mid = cc[:, dim].min() + ext[dim] // 2
        left, right = nodes[x < mid], nodes[x > mid]
        sep = nodes[x == mid]
        if reach[dim] > 1:      # nodes of `right` coupled to `left` join the separator
            label[left] = 1
            label[right] = 2
            nb = _gather(g_ptr, g_ind, left)
            cross = np.unique(nb[label[nb] == 2])
            label[nodes] = 0
            if cross.size:
                right = np.setdiff1d(right, cross, assume_unique=True)
                sep = np.union1d(sep, cross)
        kids = [k for k in (dissect(left, depth + 1), dissect(right, depth + 1)) if k is not None]
        if sep.size == 0 and len(kids) == 1:
            return kids[0]
        return add_front(sep, kids, depth)

    top = dissect(np.arange(nn), 1 if keep is not None and keep.size else 0)
    if not fronts and not (keep is not None and keep.size):
        raise ParameterError("A", "an empty matrix", "n >= 1")
    perm = _place(fronts, front_nodes, var_ptr, var_of_node, ncoord)
    if keep is not None and keep.size:
        fronts.append(Front(perm.size, n, [] if top is None else [top], 0, ("keep",)))
        perm = np.concatenate([perm, keep])
    assert perm.size == n
    return DissectionTree(perm, fronts, 0 if keep is None else int(keep.size), int(leaf))


def _place(fronts, front_nodes, var_ptr, var_of_node, ncoord) -> np.ndarray:
    """Set the positions (p0, p1) and boxes of all fronts at once, from their nodes in
    postorder; returns the unknowns in elimination order."""
    sizes = np.array([a.size for a in front_nodes], np.int64)
    all_nodes = np.concatenate(front_nodes) if front_nodes else np.zeros(0, np.int64)
    nvars = np.diff(var_ptr)[all_nodes]
    ends = np.cumsum(np.bincount(np.repeat(np.arange(len(fronts)), sizes), weights=nvars,
                                 minlength=len(fronts)).astype(np.int64))
    for i, f in enumerate(fronts):
        f.p0, f.p1 = int(ends[i - 1]) if i else 0, int(ends[i])
    full = np.flatnonzero(sizes)
    if full.size:
        starts = np.concatenate([[0], np.cumsum(sizes)[:-1]])[full]
        c_lo = np.minimum.reduceat(ncoord[all_nodes], starts, axis=0)
        c_hi = np.maximum.reduceat(ncoord[all_nodes], starts, axis=0)
        for j, i in enumerate(full.tolist()):
            fronts[i].box = (tuple(c_lo[j].tolist()), tuple(c_hi[j].tolist()))
    return _gather(var_ptr, var_of_node, all_nodes)
