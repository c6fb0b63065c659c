"""Is a converged result inside the range where its model means what it says? One flat list of
small checks, run by both models once after solving (:func:`check_result`); each finding is one
line in the result's ``warnings`` (:meth:`~shellfriction.results.result.Result.warn`: the JSON
summary, the netCDF file, and ``shellfriction: warning: ...`` on the command line).

The checks and their thresholds (module constants; the README's "Warnings and what they mean"):

* :func:`compression`: an end load below zero. Both models are written for a thin body pulled
  in tension; Model A's cone forces u³ ≤ 0 wherever friction acts, so a compressed shell is
  pushed into the foundation instead of buckling, and Model B's interface then carries a tensile
  (negative) contact pressure where the body lifts off.
* the checks on the fields (:mod:`shellfriction.models.field_checks`): the largest principal
  strain of the bodies, the thin body's from its relaxed state, above 10 % (beyond linear
  elasticity), a negative interface pressure on a garment, and q2p1 under Model A's
  distributed shell load.
* :func:`displacement`: the largest displacement above :data:`DISPLACEMENT_RATIO` times the
  depth L (the foundation map keeps L below every radius of curvature of the contact surface):
  the linearised geometry (one chart for the deformed and the undeformed body) no longer holds.
* :func:`regularisation`: Model B with the Kikuchi–Oden law, every node on the stick branch
  (|slip| < ε) and ε at least :data:`EPS_RATIO` times the largest displacement of either body
  on the interface: the friction is the regularising spring's (the answer moves towards the
  frictionless one; measured, the regularised displacements differ from the exact Coulomb
  ones by about a third of ε over the largest displacement), and "stick" only means
  |slip| < ε.
* :func:`shear_lag`: a grid step along the contact curve above :data:`SHEAR_LAG_RATIO` times
  the shear-lag length ℓ = sqrt(Λh·min(L, Λh/μ̄)/μ̄) (Λ = E/(1 - ν²) the thin body's membrane
  modulus, μ̄ the foundation's shear modulus) over which an end load passes into the
  foundation: the end tractions are not resolved.
* :func:`capstan_a`: Model A with the load ratio above the capstan bound e^{ν_F θ}: the cone
  holds any ratio, while the two-body Coulomb law has no static equilibrium there.
* :func:`tension_nodes`: Model B's interface nodes in tension (λ < 0, the bodies pull apart):
  they carry no friction (the friction bound is ν_F max(-T³₃, 0), λ⁺).
"""

from __future__ import annotations

import math

import numpy as np

from ..config.case import INT_RANGES, Case, check_case
from ..contact.capstan import bound_text, capstan, exceeds_bound, ratio_text
from ..fem.grid import StructuredGrid
from ..results.result import Result
from .field_checks import field_checks

__all__ = ["check_result", "DISPLACEMENT_RATIO", "EPS_RATIO",
           "SHEAR_LAG_RATIO", "compression", "displacement", "regularisation",
           "shear_lag", "capstan_a", "tension_nodes", "shear_lag_length"]

#: the largest displacement, over the depth L (below every radius), of a linearised geometry
DISPLACEMENT_RATIO = 0.1
#: Kikuchi–Oden: epsilon over the largest interface displacement from which the spring dominates
EPS_RATIO = 0.1
#: the grid step along the contact curve over the shear-lag length that is still resolved
SHEAR_LAG_RATIO = 2.0
N2_MAX = INT_RANGES["N2"][1]


def check_result(case: Case, result: Result, grid: StructuredGrid) -> list[str]:
    """Run every check on a converged result and record what each finds.

    Parameters
    ----------
    case : Case
        The case solved (SI units).
    result : Result
        Its result (SI units); each finding is recorded with ``result.warn``.
    grid : StructuredGrid
        The foundation's grid (for the checks on the fields).

    Returns
    -------
    list of str
        The warnings found (also in ``result.warnings``).
    """
    check_case(case)
    found = []
    messages = [check(case, result) for check in CHECKS] + field_checks(case, result, grid)
    for message in messages:
        if message:
            result.warn(message)
            found.append(message)
    return found


# ================================================================================ the checks
def compression(case: Case, result: Result) -> str | None:
    """An end load below zero (tau_0, tau_max; in 3D tau_axial on free ends).

    Parameters
    ----------
    case : Case
        The case solved (SI units).
    result : Result
        Its converged result.

    Returns
    -------
    str or None
        The warning's one line, or None.
    """
    loads = {"tau_0": case.tau_0, "tau_max": case.tau_max}
    if case.dim == 3 and case.ends == "free":
        loads["tau_axial"] = case.tau_axial
    bad = {k: v for k, v in loads.items() if v < 0}
    if not bad:
        return None
    what = ", ".join(f"{k} = {v:g} N/m^2" for k, v in bad.items())
    if result.model == "shell":
        why = ("Model A's friction cone forces u3 <= 0 wherever friction acts, so a compressed "
               "shell is pushed into the foundation instead of buckling")
    else:
        lam = np.asarray(result.contact["multiplier"])
        why = ("Model B's interface then carries a tensile contact pressure where the body "
               f"lifts off ({int(np.sum(lam < 0))} of {lam.size} nodes here)")
    return f"compressive end load {what}: the models are written for a thin body in tension; {why}"


def displacement(case: Case, result: Result) -> str | None:
    """The largest displacement above :data:`DISPLACEMENT_RATIO` of the depth L (which the
    foundation map keeps below every radius of curvature of the contact surface).

    Parameters
    ----------
    case : Case
        The case solved (SI units).
    result : Result
        Its converged result.

    Returns
    -------
    str or None
        The warning's one line, or None.
    """
    U = _magnitude(result.U_cart)
    if result.body is not None:
        U = max(U, _magnitude(result.body["U_cart"]))
    if not U > DISPLACEMENT_RATIO * case.L:
        return None
    return (f"displacement {U:.3g} m is {U / case.L:.3g} times the depth L = {case.L:g} m (and "
            f"more against the radii of curvature, which exceed L), above "
            f"{DISPLACEMENT_RATIO:g}: the linearised geometry of both models does not hold")


def regularisation(case: Case, result: Result) -> str | None:
    """Model B, Kikuchi–Oden, epsilon at least :data:`EPS_RATIO` of the largest contact
    displacement.

    Parameters
    ----------
    case : Case
        The case solved (SI units).
    result : Result
        Its converged result.

    Returns
    -------
    str or None
        The warning's one line, or None.
    """
    if result.model != "two-body" or result.extra.get("friction_law") != "kikuchi-oden":
        return None
    ct = result.contact
    if np.any(np.asarray(ct["state"]) != 0):         # a node slides: the law's sliding branch
        return None
    U = max(_magnitude(_face(result.U_cart)), _magnitude(np.asarray(result.body["U_cart"])
                                                         [..., 0]))
    if not U > 0 or case.epsilon < EPS_RATIO * U:
        return None
    slip = float(np.max(np.abs(ct["gap"]))) if "gap" in ct else 0.0
    return (f"Kikuchi-Oden regularisation dominates: epsilon = {case.epsilon:g} m is "
            f"{case.epsilon / U:.3g} times the largest interface displacement {U:.3g} m and "
            f"every node 'sticks' (|slip| < epsilon; largest slip/epsilon = "
            f"{slip / case.epsilon:.3g}): the friction is the regularising spring's and the "
            "answer moves towards the frictionless one; lower epsilon or use friction_law = "
            "coulomb")


def shear_lag(case: Case, result: Result) -> str | None:
    """A grid step along the contact curve above :data:`SHEAR_LAG_RATIO` shear-lag lengths.

    Parameters
    ----------
    case : Case
        The case solved (SI units).
    result : Result
        Its converged result.

    Returns
    -------
    str or None
        The warning's one line, or None.
    """
    ell = shear_lag_length(case)
    X = _face(result.X)
    ds = float(np.max(np.sqrt(np.sum(np.diff(X, axis=-1) ** 2, axis=0))))
    if not ds > SHEAR_LAG_RATIO * ell:
        return None
    need = math.ceil(ds * (result.N2 - 1) / ell) + 1
    hint = f"use N2 >= {need}" if need <= N2_MAX else \
        f"resolving it needs N2 = {need:.3g}, beyond N2's range"
    return (f"grid too coarse for the shear lag: the step along the contact curve {ds:.3g} m is "
            f"{ds / ell:.3g} times the shear-lag length {ell:.3g} m over which an end load "
            "passes into the foundation: the end tractions and the tension near the ends are "
            f"not resolved; {hint}")


def capstan_a(case: Case, result: Result) -> str | None:
    """Model A above the capstan bound.

    Parameters
    ----------
    case : Case
        The case solved (SI units).
    result : Result
        Its converged result.

    Returns
    -------
    str or None
        The warning's one line, or None.
    """
    if result.model != "shell" or min(case.tau_0, case.tau_max) <= 0 \
            or case.tau_0 == case.tau_max:
        return None
    c = capstan(case)
    if not exceeds_bound(c):
        return None
    return (f"the load ratio {ratio_text(c)} exceeds the capstan bound exp(nu_F theta) = "
            f"{bound_text(c)} (theta = {c['theta']:.4g} rad): Model A's cone holds it, but the "
            "two-body Coulomb law (Model B) has no static equilibrium there")


def tension_nodes(case: Case, result: Result) -> str | None:
    """Model B's interface nodes in tension (they carry no friction).

    Parameters
    ----------
    case : Case
        The case solved (SI units).
    result : Result
        Its converged result.

    Returns
    -------
    str or None
        The warning's one line, or None.
    """
    if result.model != "two-body":
        return None
    lam = np.asarray(result.contact["multiplier"])
    n = int(np.sum(lam < 0))
    if n == 0:
        return None
    return (f"{n} of {lam.size} interface nodes are in tension (the bodies pull apart there): "
            "they carry no friction (friction bound nu_F max(-T33, 0))")


#: the checks :func:`check_result` runs, in order (a flat list: add a function here)
CHECKS = [compression, displacement, regularisation, shear_lag, capstan_a,
          tension_nodes]


# ================================================================================ helpers
def _face(a) -> np.ndarray:
    """The contact face x³ = 0 of a field (d, *grid): its last grid index."""
    return np.asarray(a)[..., -1]


def _magnitude(U) -> float:
    """The largest node displacement |U| of a (d, *grid) Cartesian field."""
    U = np.asarray(U, float)
    return float(np.sqrt(np.max(np.sum(U * U, axis=0)))) if U.size else 0.0


def shear_lag_length(case: Case) -> float:
    """The shear-lag length of the thin body on the foundation.

    Parameters
    ----------
    case : Case

    Returns
    -------
    float
        ℓ = sqrt(Λh d/μ̄) in m, d = min(L, Λh/μ̄): Λ = E/(1 - ν²) the thin body's membrane
        modulus, μ̄ = Ē/(2(1 + ν̄)) the foundation's shear modulus; a layer of depth L resists
        a tangential displacement with the stiffness μ̄/L per unit area, a deep one with about
        μ̄/ℓ.
    """
    lam_h = case.E / (1.0 - case.nu ** 2) * case.h
    mu_bar = case.E_bar / (2.0 * (1.0 + case.nu_bar))
    depth = min(case.L, lam_h / mu_bar)
    return math.sqrt(lam_h * depth / mu_bar)
