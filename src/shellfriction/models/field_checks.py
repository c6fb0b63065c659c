"""The validity checks that read a result's fields on the foundation's grid (part of
:func:`shellfriction.models.validity.check_result`, which records each finding as one line):
linear elasticity holds for small strains, and a fabric can only press on the skin.

* the largest principal strain of the bodies above :data:`STRAIN_LIMIT` (10 %; one line, the
  worst body): the
  foundation's, and the thin body's measured from its relaxed state (Model A: the shell's
  membrane strain, the tangential strain of the contact surface less the prestretch's
  eigenstrain; Model B: the body's strain less its eigenstrain), from second-order
  differences of the nodal fields (:mod:`shellfriction.fem.strain`), away from the loaded ends
  of an open arc (the nodes x² = ±π/2, where the end tractions make it singular);
* Model A with the foundation's element "q2p1" under a distributed shell load (a prestretch or
  f₀³): the shell's nodal (trapezoid) quadrature against q2p1's Simpson face weights leaves an
  even-odd oscillation along x² that does not go away under refinement in the pressure (74 % of
  it, peak to peak, on a closed ring for N2 = 32 to 128) and decays only at first order in u³
  (40 %, 20 %, 10 %); "q1p0m" (the choice of ``element = "auto"``) and "q1" have the shell's
  weights;
* a negative pressure (the thin body pulls on the foundation: it would be held on there only by
  friction or glue) at a contact node of a garment (a closed profile or a prestretched thin
  body), beyond rounding; on an open arc the nodes of its two loaded ends, where the traction
  is singular (Model A's concentrated end reactions), are left out. The paper's problem, an
  open arc pulled at its ends, is not warned about: there Model A's pressure changes sign near
  its limiting zones as a matter of course (the friction cone's reactions pull), which the
  paper's comparison keeps.
"""

from __future__ import annotations

import numpy as np

from ..fem.grid import StructuredGrid
from ..fem.strain import mixed_strain, principal_max
from .scaling import scales_of

#: linear elasticity is trusted up to this principal strain
STRAIN_LIMIT = 0.10
#: a pressure below -this times the larger of the largest |pressure| and the case's load scale
#: (:func:`~shellfriction.models.scaling.scales_of`) counts as negative
PRESSURE_ROUNDING = 1e-8


def _where(result, flat: int, shape) -> str:
    idx = np.unravel_index(flat, shape)
    out = f"x2 = {float(result.x2[idx[result.dim - 2]]):+.4g} rad"
    if result.dim == 3:
        out = f"x1 = {float(result.x1[idx[0]]):+.4g} m, " + out
    return out


def _largest_strain(case, result, what: str, eps: np.ndarray, shape) -> tuple[float, str]:
    """(the largest of ``eps`` per node of a grid of ``shape``, x² its axis dim - 2, leaving out
    an open arc's loaded ends, whose traction is singular; a phrase naming the body and where)."""
    eps = np.array(eps, float).reshape(shape)
    if case.wrap != "closed":
        ends = [slice(None)] * len(shape)
        for j in (0, -1):
            ends[result.dim - 2] = j
            eps[tuple(ends)] = 0.0
    eps = eps.ravel()
    k = int(np.argmax(eps))
    return float(eps[k]), f"{what} is {100 * eps[k]:.3g} % at {_where(result, k, shape)}"


def field_checks(case, result, grid: StructuredGrid) -> list[str]:
    """The findings of the field checks on a result (see the module docstring), one line each.

    Parameters
    ----------
    case : Case
        The case in SI units.
    result : Result
        Its result (either model, SI units).
    grid : StructuredGrid
        The foundation's grid.

    Returns
    -------
    list of str
        The warnings (recorded by the caller, :func:`shellfriction.models.validity.check_result`).
    """
    chart = case.chart()
    EF = mixed_strain(grid, chart, result.u)
    strains = [_largest_strain(case, result, "the foundation", principal_max(EF), grid.shape)]
    found = []
    m = grid.dim - 1
    fshape = grid.shape[:-1]
    if result.model == "shell":
        if case.element_of() == "q2p1" and (case.prestretched or case.f0_3 != 0.0):
            found.append("element q2p1 under Model A's distributed shell load (prestretch or "
                         "f0_3): the shell's nodal quadrature against q2p1's Simpson face "
                         "weights leaves an even-odd oscillation along x2 (on a closed ring 74 % "
                         "of the pressure on any grid); choose element = q1p0m or auto")
        top = grid.face("top")
        e0 = _eigenstrain(case, top.grid.points()[0] if m == 2 else None, top.nodes.size)
        Et = EF[:m, :m][:, :, top.nodes]
        if e0 is not None:
            gm = chart.surface_chart.at(top.grid.points()).a
            Et = Et.copy()
            Et[m - 1] -= e0 * gm[m - 1] / gm[m - 1, m - 1]
        strains.append(_largest_strain(case, result, "the shell (its membrane strain from the "
                                       "relaxed state)", principal_max(Et), fshape))
    elif result.body is not None:
        gB = grid.with_last_axis(len(result.body["x3"]), 0.0, float(case.h))
        pts = gB.points()
        e0 = _eigenstrain(case, pts[0] if m == 2 else None, pts.shape[1])
        eB = principal_max(mixed_strain(gB, chart, result.body["v"], e0))
        eB = eB.reshape(gB.shape).max(axis=-1).ravel()
        strains.append(_largest_strain(case, result, "the overlying body (from its relaxed state)",
                                       eB, fshape))
    eps, where = max(strains, key=lambda s: s[0])
    if eps > STRAIN_LIMIT:
        found.append(f"the largest strain of {where} (above {100 * STRAIN_LIMIT:g} %): beyond "
                     "linear elasticity, the result does not describe the bodies there (lower "
                     "the loads or stiffen the bodies)")
    pressure = _negative_pressure(case, result)
    return found + ([pressure] if pressure else [])


def _eigenstrain(case, x1, n):
    """The hoop eigenstrain at n points (None without a prestretch)."""
    if not case.prestretched:
        return None
    return np.broadcast_to(case.hoop_eigenstrain(0.0 if x1 is None else x1), (n,))


def _negative_pressure(case, result) -> str | None:
    if not (case.wrap == "closed" or case.prestretched):
        return None
    p = np.asarray(result.contact["pressure"], float)
    inner = np.ones(p.shape, bool)
    if case.wrap != "closed":                         # the loaded ends of an open arc
        inner[..., 0] = inner[..., -1] = False
    scale = max(float(np.max(np.abs(p))) if p.size else 0.0, scales_of(case).load)
    neg = inner & (p < -PRESSURE_ROUNDING * scale)
    if not neg.any():
        return None
    k = int(np.argmin(np.where(neg, p, np.inf)))
    return (f"the interface pressure is negative at {int(neg.sum())} of {p.size} contact "
            f"nodes (down to {p.flat[k]:.4g} Pa at {_where(result, k, p.shape)}): the thin "
            "body pulls on the foundation there and is held on only by friction or glue")
