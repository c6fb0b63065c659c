"""The memory a solve will need, estimated from its grid before anything is allocated.

:func:`estimate_memory` models the peak resident memory (RSS, bytes) of the default solve path
of each model (``linear_solver="auto"``: the multifrontal factorisation carrying the contact
Schur complement) as a sum of terms that follow from the arrays the code holds. With n the free
DOFs, m the contact DOFs (2D: m = 2 N2; 3D: m = 3 N1 N2) and N3b = N3_body:

* ``assembly``: the element kernels of :class:`~shellfriction.fem.elasticity.ElasticBody` (Gauss
  point strain operators, constitutive tensors, element matrices, COO triplets) and the
  assembled sparse matrices: ``C_ASSEMBLY`` bytes per grid cell (fitted; 2D: Model A 2.8 kB,
  Model B 3.1 kB per cell, foundation and body cells together; 3D 22-25 kB per cell, the
  assemble-only peak being transient and freed before the factorisation). In 2D the factor
  fill's coefficient is held at an earlier fit: over the calibration grids n log2 n and the
  cells grow alike and the measurements cannot tell them apart.
* ``sparse factor fill``: the factor of the nested-dissection ordered stiffness, fill ~ n log2 n
  in 2D and ~ n^(4/3) in 3D: ``C_FILL`` times that (fitted; Model B: both bodies).
* ``dense Schur/condensed matrices``: the contact face makes dense m x m blocks: the root front
  of the factorisation (the Schur complement), its copies and the cone QP's matrices:
  ``C_DENSE · 8 m²`` (fitted; Model B: the glued factorisation's m x m Schur complement on the
  interface jump and its blocks, counted, times a fitted ``C_DENSE``).
* ``dense Newton Jacobian``: Model B's semismooth Newton on the slips forms dense nW x nW
  Jacobians (2 nW x 2 nW for Coulomb) and the LU's copy: counted, times the same ``C_DENSE``.
* ``fields/results``: the solution, positions and Cartesian fields of the Result (counted:
  ``C_FIELDS`` = 48 bytes per node and component).

plus ``BASELINE`` (the interpreter with numpy, scipy and the package imported, measured),
which :func:`check_memory` does not count against the available memory (it is in use already).
The coefficients are fitted to the peak RSS of a fresh process per case solved with the default
options (``benchmarks/memory_calibration.py``; its table: ``benchmarks/memory_calibration.txt``):
the estimate is 0.92–1.07 of the measurement on the 2D calibration grids and 0.94–1.05 in 3D
(9 x 21 x 7 to 33 x 129 x 33 for Model A, to 33 x 129 x 33 x 5 for Model B), and
``tests/test_resources.py`` re-measures the cheap grids, so a change of the solvers' memory
beyond that shows up there. Not modelled: other linear solvers and Model A's non-default cone backends.

Adding a model or a dimension: write ``f(case) -> MemoryEstimate`` and register it with
``@register_estimator(model, dim=d)``; :func:`estimate_memory` dispatches on the model and on
``case.dim``.

:func:`available_memory` is the least of what the kernel, the control group and the resource
limits allow; :func:`check_memory` raises :class:`~shellfriction.errors.ResourceError` (one
line) when the estimate exceeds it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

from ..config.case import Case, check_case
from ..errors import ParameterError, ResourceError
from ..infra import sysmem

GiB = 2**30
MiB = 2**20

#: interpreter, numpy, scipy and shellfriction imported (measured RSS)
BASELINE = 61 * MiB
#: bytes per grid cell of the assembly, by (model, dim), fitted (see the module docstring)
C_ASSEMBLY = {("shell", 2): 2795.0, ("two-body", 2): 3141.0, ("shell", 3): 24510.0,
              ("two-body", 3): 21984.0}
#: bytes per n log2 n (2D) or n^(4/3) (3D) of the sparse factors, by (model, dim) (fitted)
C_FILL = {("shell", 2): 85.63, ("two-body", 2): 58.15, ("shell", 3): 99.47,
          ("two-body", 3): 84.87}
#: dense float64 copies of the contact block, by (model, dim) (fitted): m x m, m the contact
#: DOFs, for Model A; for Model B the fraction of its counted dense arrays (see
#: :func:`_interface_arrays`) held at the peak
C_DENSE = {("shell", 2): 6.723, ("two-body", 2): 1.146, ("shell", 3): 2.332,
           ("two-body", 3): 1.186}
#: bytes per node of the fields kept in the Result (counted: 6 float64 fields of d components
#: in d dimensions, 48 d bytes)
C_FIELDS = 48.0

ITEMS = ("assembly", "sparse factor fill", "dense Schur/condensed matrices",
         "dense Newton Jacobian", "fields/results")
MODEL_ALIASES = {"shell": "shell", "two-body": "two-body", "two_body": "two-body",
                 "kikuchi-oden": "two-body", "compare": "compare"}


@dataclass(frozen=True)
class MemoryEstimate:
    """The estimated peak memory of one solve.

    ``items`` maps each term of the model (see the module docstring) to bytes; ``baseline`` is
    the memory of the interpreter and the libraries (already in use when the check runs);
    ``grid`` the grid sizes in the order of ``grid_names``."""

    model: str
    grid: tuple
    grid_names: tuple
    items: dict = field(default_factory=dict)
    baseline: int = BASELINE
    dim: int = 2
    shared: int = 0             # bytes counted in two items that are never held at once

    def __post_init__(self):
        object.__setattr__(self, "items", {k: int(round(v)) for k, v in self.items.items()})

    @property
    def bytes(self) -> int:
        """The estimated peak RSS (bytes), baseline included."""
        return int(self.baseline + self.additional)

    @property
    def additional(self) -> int:
        """Bytes beyond the baseline: what the solve allocates (the sum of the items less
        ``shared``)."""
        return int(sum(self.items.values()) - self.shared)

    @property
    def gib(self) -> float:
        return self.bytes / GiB

    def largest(self) -> tuple[str, int]:
        """(name, bytes) of the largest item."""
        name = max(self.items, key=self.items.get)
        return name, int(self.items[name])

    def grid_text(self) -> str:
        """E.g. ``N2 x N3 x N3_body = 201 x 41 x 9``."""
        return f"{' x '.join(self.grid_names)} = {' x '.join(str(n) for n in self.grid)}"

    def __str__(self) -> str:
        name, b = self.largest()
        return (f"model {self.model!r} on grid {self.grid_text()}: estimated peak "
                f"{_gib(self.bytes)} GiB (largest item: {name} {_gib(b)} GiB)")


def _gib(b: float) -> str:
    g = b / GiB
    return f"{g:.2f}" if g < 10 else f"{g:.1f}" if g < 1000 else f"{g:,.0f}"


# ====================================================================== the estimators
_ESTIMATORS: dict[tuple[str, int], Callable] = {}


def register_estimator(model: str, dim: int = 2):
    """Decorator: register ``f(case: Case) -> MemoryEstimate`` for a model and a dimension."""
    def deco(fn):
        _ESTIMATORS[(model, int(dim))] = fn
        return fn
    return deco


def model_name(model) -> str:
    """The canonical model name ("shell", "two-body" or "compare") or ParameterError."""
    name = MODEL_ALIASES.get(model) if isinstance(model, str) else None
    if name is None:
        raise ParameterError("model", model, "one of: shell, two-body, compare")
    return name


def estimate_memory(case: Case, model: str, *, comparison_grid=None) -> MemoryEstimate:
    """The estimated peak memory of solving ``case`` with ``model``. Arithmetic only: nothing
    is allocated.

    Parameters
    ----------
    case : Case
    model : "shell", "two-body" or "compare" (both models in turn, the first result kept).
    comparison_grid : the comparison's common grid (N2, N3), whose interpolation is added, or
        None.

    Returns
    -------
    MemoryEstimate
        ParameterError for an unknown model or one without an estimator in ``case.dim``.
    """
    name = model_name(model)
    dim = check_case(case).dim
    if name == "compare":
        a, b = estimate_memory(case, "shell"), estimate_memory(case, "two-body")
        first, second = (a, b) if a.additional >= b.additional else (b, a)
        items = dict(first.items)
        items["fields/results"] = items.get("fields/results", 0) \
            + a.items.get("fields/results", 0) + b.items.get("fields/results", 0) \
            - first.items.get("fields/results", 0)
        if comparison_grid is not None:
            g2, g3 = (int(v) for v in comparison_grid)
            # both fields on the common grid, their differences and the query points
            items["comparison grid"] = 8.0 * 12 * g2 * g3
        return MemoryEstimate(model="compare", grid=b.grid, grid_names=b.grid_names,
                              items=items, dim=dim, shared=first.shared)
    fn = _ESTIMATORS.get((name, dim))
    if fn is None:
        known = ", ".join(f"{m} ({d}D)" for m, d in sorted(_ESTIMATORS))
        raise ParameterError("model", f"{name} in {dim}D", f"one of: {known}",
                             "no memory estimate is registered for it: register one with "
                             "shellfriction.models.memory.register_estimator, or pass "
                             "check_memory=False")
    return fn(case)


def _nlogn(n: float) -> float:
    return n * math.log2(max(n, 2.0))


@register_estimator("shell", dim=2)
def _shell_2d(case: Case) -> MemoryEstimate:
    N2, N3 = case.N2, case.N3
    cells = (N2 - 1) * (N3 - 1)
    n = 2 * N2 * (N3 - 1)                     # free DOFs (bottom row clamped)
    m = 2 * N2                                # contact-row DOFs
    k = ("shell", 2)
    items = {"assembly": C_ASSEMBLY[k] * cells,
             "sparse factor fill": C_FILL[k] * _nlogn(n),
             "dense Schur/condensed matrices": C_DENSE[k] * 8.0 * m * m,
             "dense Newton Jacobian": 0.0,
             "fields/results": 2 * C_FIELDS * N2 * N3}
    return MemoryEstimate(model="shell", grid=(N2, N3), grid_names=("N2", "N3"), items=items)


@register_estimator("shell", dim=3)
def _shell_3d(case: Case) -> MemoryEstimate:
    N1, N2, N3 = case.N1, case.N2, case.N3
    cells = (N1 - 1) * (N2 - 1) * (N3 - 1)
    n = 3 * N1 * N2 * (N3 - 1)                # free DOFs (bottom face clamped)
    m = 3 * N1 * N2                           # contact-face DOFs
    k = ("shell", 3)
    items = {"assembly": C_ASSEMBLY[k] * cells,
             "sparse factor fill": C_FILL[k] * n ** (4.0 / 3.0),
             "dense Schur/condensed matrices": C_DENSE[k] * 8.0 * m * m,
             "dense Newton Jacobian": 0.0,
             "fields/results": 3 * C_FIELDS * N1 * N2 * N3}
    return MemoryEstimate(model="shell", grid=(N1, N2, N3), grid_names=("N1", "N2", "N3"),
                          items=items, dim=3)


def _interface_arrays(case: Case, q: int, d: int, coef: float) -> dict:
    """Model B's dense interface arrays on q interface nodes in d dimensions (m = d q face DOFs,
    nW = (d - 1) q slips, nN = q normal DOFs), counted and times ``coef``: the series
    stiffness P (m²), its blocks M (nW²) and Λ (nN nW), the metric factor R (nW²), and the
    Newton step (its dense system, the LU's copy and one temporary: nW unknowns with
    Kikuchi-Oden, 2 nW with Coulomb)."""
    m, nW, nN = d * q, (d - 1) * q, q
    step = (2 if case.friction_law == "coulomb" else 1) * nW
    return {"dense Schur/condensed matrices": coef * 8.0 * (m * m + 2 * nW * nW + nN * nW),
            "dense Newton Jacobian": coef * 8.0 * 3 * step * step}


@register_estimator("two-body", dim=2)
def _two_body_2d(case: Case) -> MemoryEstimate:
    """Both bodies glued into one factorisation with the interface jump as its Schur set
    (:mod:`~shellfriction.models.model_b.interface`): the fill of its nF + nB unknowns and the
    dense arrays of :func:`_interface_arrays` on its N2 interface nodes."""
    N2, N3, N3b = case.N2, case.N3, case.N3_body
    cells = (N2 - 1) * (N3 - 1) + (N2 - 1) * (N3b - 1)
    n = 2 * N2 * (N3 - 1) + 2 * N2 * N3b      # free foundation DOFs, body DOFs (glued)
    k = ("two-body", 2)
    items = {"assembly": C_ASSEMBLY[k] * cells,
             "sparse factor fill": C_FILL[k] * _nlogn(n),
             **_interface_arrays(case, N2, 2, C_DENSE[k]),
             "fields/results": 2 * C_FIELDS * N2 * (N3 + N3b)}
    return MemoryEstimate(model="two-body", grid=(N2, N3, N3b),
                          grid_names=("N2", "N3", "N3_body"), items=items)


@register_estimator("two-body", dim=3)
def _two_body_3d(case: Case) -> MemoryEstimate:
    """Both 3D bodies glued into one factorisation with the interface jump as its Schur set
    (its assembly and fill coefficients are those of Model A's 3D fit before Model A's cone QP
    was held in one m x m array, with which Model B's rows were fitted), and the dense
    interface arrays of
    :func:`_interface_arrays` on its N1 N2 interface nodes, times the fraction of them held at
    once at the peak (``C_DENSE``, fitted)."""
    N1, N2, N3, N3b = case.N1, case.N2, case.N3, case.N3_body
    cells = (N1 - 1) * (N2 - 1) * ((N3 - 1) + (N3b - 1))
    n = 3 * N1 * N2 * (N3 - 1) + 3 * N1 * N2 * N3b
    k = ("two-body", 3)
    items = {"assembly": C_ASSEMBLY[k] * cells,
             "sparse factor fill": C_FILL[k] * n ** (4.0 / 3.0),
             **_interface_arrays(case, N1 * N2, 3, C_DENSE[k]),
             "fields/results": 3 * C_FIELDS * N1 * N2 * (N3 + N3b)}
    return MemoryEstimate(model="two-body", grid=(N1, N2, N3, N3b),
                          grid_names=("N1", "N2", "N3", "N3_body"), items=items, dim=3)


# ====================================================================== what is available
# (this machine's facts live in :mod:`shellfriction.infra.sysmem`; the old private names stay)
_read_int, _kv_file, _meminfo, _cgroup = sysmem.read_int, sysmem.kv_file, sysmem.meminfo, \
    sysmem.cgroup
_rlimits, _portable = sysmem.rlimits, sysmem.portable
available_memory = sysmem.available_memory


# ====================================================================== the check
def check_memory(case: Case, model: str, *, limit: int | None = None, comparison_grid=None,
                 concurrent: int = 1) -> MemoryEstimate:
    """Refuse a solve that needs more memory than is available, before anything is allocated
    (takes microseconds).

    Parameters
    ----------
    case, model, comparison_grid : as in :func:`estimate_memory`.
    limit : the bytes available (default :func:`available_memory`).
    concurrent : cases run at once (a sweep's workers): they need that many times the memory
        beyond the baseline.

    Returns
    -------
    MemoryEstimate
        The estimate, if it fits; otherwise :class:`ResourceError` (one line naming the grid,
        the estimate, its largest item and what is available).
    """
    est = estimate_memory(case, model, comparison_grid=comparison_grid)
    if limit is not None:
        avail, source = int(limit), "the limit given"
    else:
        avail, source = available_memory()
    k = max(int(concurrent), 1)
    need = k * est.additional
    if need > avail:
        name, b = est.largest()
        at_once = f" x {k} cases at once = {_gib(need + est.baseline)} GiB" if k > 1 else ""
        raise ResourceError(
            f"not enough memory: model {est.model!r} on grid {est.grid_text()} needs an "
            f"estimated {_gib(est.bytes)} GiB{at_once} (largest item: {name} {_gib(b)} GiB), "
            f"but {_gib(avail)} GiB is available ({source}); use a coarser grid, or go ahead "
            "anyway with --no-memory-check on the command line or check_memory=False in Python",
            estimate=est, available=avail, source=source)
    return est


__all__ = ["MemoryEstimate", "estimate_memory", "available_memory", "check_memory",
           "register_estimator", "model_name", "ITEMS", "BASELINE"]
