"""The checks of a case's garment keys: a closed profile (``wrap``) and its end loads, the
prestretch (``prestretch`` or ``relaxed_circumference``), the foundation's ``layers`` and what
they make of the grid (:func:`layer_cells`, :func:`layer_coords`) and the materials
(:func:`layer_materials`).

A closed garment (``wrap = "closed"``) is the whole profile, x² periodic over one turn: it has no
ends, so no end tractions. ``tau_0`` and ``tau_max`` must then be 0 or left at their defaults
(1 N/m², the open arc's, which are dropped: the case records 0); any other value is refused in
one line naming the key. ``tau_axial`` stays: it loads the tube's ends x¹ = ±ℓ/2 in 3D.
(A constructor cannot tell a default from the same value written out, so ``Case(wrap="closed",
tau_0=1.0)`` counts as the default; :func:`refuse_given_end_loads` refuses such keys where the
source names them: ``--set``, TOML files, :meth:`Case.replace`.)
"""

from __future__ import annotations

import warnings

import numpy as np

from ..errors import ParameterError
from ..fem.element_trust import LockingWarning, check_grid, trust
from .parts import Loads, Materials
from .validate import AUTO_Q1_NU, MODULUS_RATIO

#: the end tractions of an open arc, which a closed turn does not have
END_LOADS = ("tau_0", "tau_max")


def _end_load_error(key: str, value) -> ParameterError:
    return ParameterError(key, value, "0 (or left out) when wrap = 'closed'",
                          "a closed garment has no ends: it is loaded by its prestretch")


def check_garment(case) -> None:
    """The garment keys' rules for a case whose single values are checked (see the module
    docstring); drops the default end loads of a closed case (sets them to 0) and sets
    ``E_bar``, ``nu_bar`` to the contact layer's (:func:`check_layers`)."""
    check_layers(case)
    if case.wrap == "closed":
        for key in END_LOADS:
            v = getattr(case, key)
            if v == getattr(Loads, key):
                object.__setattr__(case, key, 0.0)
            elif v != 0.0:
                raise _end_load_error(key, v)


def refuse_given_end_loads(case, given) -> None:
    """Refuse keys that a source sets explicitly (the keys of ``given``, a mapping) where the
    case cannot use them: for a closed case a nonzero ``tau_0`` or ``tau_max``, even one equal
    to the default; with ``layers``, an ``E_bar`` or ``nu_bar`` other than the contact
    layer's."""
    for key, j in (("E_bar", 1), ("nu_bar", 2)):
        if case.layers and key in given and given[key] != case.layers[0][j]:
            raise ParameterError(key, given[key], f"left out (or {case.layers[0][j]:g}, the "
                                 "contact layer's) when layers are given",
                                 "the layers give the foundation's moduli")
    if case.wrap != "closed":
        return
    for key in END_LOADS:
        if key in given and given[key] != 0.0:
            raise _end_load_error(key, given[key])
    if "delta_tau" in given:
        raise ParameterError("delta_tau", given["delta_tau"], "no delta_tau when wrap = "
                             "'closed'", "a closed garment has no end tractions to compare")


def hoop_eigenstrain(case, x1=0.0) -> np.ndarray:
    """The SI hoop eigenstrain e⁰ = -s/(1 + s) of a case per cross-section x¹ (array-like,
    ignored in 2D): from ``prestretch`` s, or e⁰ = C_r/C - 1 from ``relaxed_circumference``
    C_r with C the worn length of the profile along x² at x¹."""
    x1 = np.asarray(x1, float)
    if case.relaxed_circumference is None:
        return np.full(x1.shape, -case.prestretch / (1.0 + case.prestretch))
    from ..geometry.surfaces import section_length

    C = section_length(case.contact_surface(), x1.ravel()).reshape(x1.shape)
    return case.relaxed_circumference / C - 1.0


def max_hoop_eigenstrain(case) -> float:
    """max |e⁰| of :func:`hoop_eigenstrain` (over 17 cross-sections x¹ in 3D)."""
    x1 = np.linspace(-0.5 * case.length, 0.5 * case.length, 17) if case.dim == 3 else 0.0
    return float(np.max(np.abs(hoop_eigenstrain(case, x1))))


def check_prestretch(case) -> None:
    """A case's prestretch: ``relaxed_circumference`` instead of ``prestretch``, not with it,
    and no longer than the worn length of the profile along x² at any cross-section (the
    thin body would be slack: s < 0). Called once the geometry is checked."""
    C_r = case.relaxed_circumference
    if C_r is None:
        return
    if case.prestretch != 0.0:
        raise ParameterError("relaxed_circumference", C_r, "unset when prestretch is given",
                             f"prestretch = {case.prestretch:g} says the same: give one")
    x1 = np.linspace(-0.5 * case.length, 0.5 * case.length, 17) if case.dim == 3 else 0.0
    from ..geometry.surfaces import section_length

    worn = float(np.min(section_length(case.contact_surface(), x1)))
    if C_r > worn:
        what = "circumference" if case.wrap == "closed" else "arc length"
        raise ParameterError("relaxed_circumference", C_r, f"(0, {worn:.6g}] m",
                             f"the worn {what} of the profile is {worn:.6g} m"
                             + (" at its narrowest cross-section" if case.dim == 3 else "")
                             + ": a longer relaxed garment is slack (prestretch < 0)")


# ============================================================================== layers
#: a layer's thickness may differ from its share of L by this much relative to L
LAYER_SUM_TOL = 1e-9


def check_layers(case) -> None:
    """``layers``: thicknesses summing to L; ``E_bar`` and ``nu_bar`` left out (they become the
    contact layer's, ``layers[0]``, or must equal them); every layer's modulus within the
    foundation's modulus range of the contact layer's."""
    if not case.layers:
        return
    total = sum(t for t, _, _ in case.layers)
    if abs(total - case.L) > LAYER_SUM_TOL * case.L:
        raise ParameterError("layers", [list(p) for p in case.layers],
                             f"thicknesses summing to L = {case.L:g} m",
                             f"they sum to {total:.10g} m")
    top = case.layers[0]
    for key, v in (("E_bar", top[1]), ("nu_bar", top[2])):
        given = getattr(case, key)
        if given not in (getattr(Materials, key), v):
            raise ParameterError(key, given, f"left out (or {v:g}, the contact layer's) when "
                                 "layers are given", "the layers give the foundation's moduli")
        object.__setattr__(case, key, v)
    lo, hi = MODULUS_RATIO
    for t, E, nu in case.layers[1:]:
        if not lo <= E / top[1] <= hi:
            raise ParameterError("layers", [list(p) for p in case.layers],
                                 f"moduli within [{lo:g}, {hi:g}] times the contact layer's "
                                 f"{top[1]:g} Pa", f"a layer has E = {E:g} Pa")


def layer_elements(case) -> tuple:
    """The elasticity element of every layer (contact layer first): the case's ``element``, or
    for "auto" the stated rule per layer (q1 for ν ≤ 0.45, q1p0m above)."""
    if case.element != "auto":
        return tuple(case.element for _ in case.layers)
    return tuple("q1" if nu <= AUTO_Q1_NU else "q1p0m" for _, _, nu in case.layers)


def layer_cells(case) -> tuple:
    """The number of grid cells across every layer.

    Parameters
    ----------
    case : Case
        With ``layers``.

    Returns
    -------
    tuple of int
        Contact layer first: the N3 - 1 cells in proportion to the thicknesses (largest
        remainders), at least two per layer, and even counts wherever a locking-free element
        is used (its macro-cells pair the cells; then every layer is even, so that no
        macro-cell straddles an interface). ParameterError naming N3 if N3 is too small.
    """
    step = 2 if any(e != "q1" for e in layer_elements(case)) else 1
    units = (case.N3 - 1) // step
    n = len(case.layers)
    m0 = 2 // step
    if units < n * m0 or (case.N3 - 1) % step:
        need = 2 * n + 1
        raise ParameterError("N3", case.N3, f"odd integers >= {need} for {n} layers" if step == 2
                             else f"integers >= {need} for {n} layers",
                             "at least two cells across every layer"
                             + (", in pairs (the locking-free element's macro-cells)"
                                if step == 2 else ""))
    ideal = np.array([t for t, _, _ in case.layers]) / case.L * units
    u = np.maximum(m0, np.floor(ideal)).astype(int)
    while u.sum() < units:
        u[int(np.argmax(ideal - u))] += 1
    while u.sum() > units:
        over = np.where(u > m0, ideal - u, np.inf)
        u[int(np.argmin(over))] -= 1
    return tuple(int(v) * step for v in u)


def layer_coords(case) -> tuple:
    """The foundation's x³ node coordinates (N3, from -L up to 0): uniform within each layer,
    the layer interfaces on grid lines."""
    x, top = [0.0], 0.0
    for (t, _, _), n in zip(case.layers, layer_cells(case)):
        x += list(top - t * np.arange(1, n + 1) / n)
        top -= t
    x[-1] = -case.L
    return tuple(float(v) for v in x[::-1])


def layer_materials(case) -> tuple:
    """(λ, μ, condensed) per foundation cell along x³ (bottom first): the layers' Lamé
    parameters, and where some layer uses q1p0m, the mask of its cells (None otherwise)."""
    lam, mu, cond = [], [], []
    for (t, E, nu), n, el in zip(case.layers, layer_cells(case), layer_elements(case)):
        lam += [E * nu / ((1 + nu) * (1 - 2 * nu))] * n
        mu += [0.5 * E / (1 + nu)] * n
        cond += [el == "q1p0m"] * n
    mixed = case.element == "auto" and any(cond) and not all(cond)
    return (np.array(lam[::-1]), np.array(mu[::-1]),
            np.array(cond[::-1]) if mixed else None)


def check_layer_elements(case) -> None:
    """The grid and the trust of every layer's element (as for a homogeneous foundation, with
    the layer's ν and its nodes across): the element's N2 (and N1) rule, the cells across the
    layers (:func:`layer_cells`), and a Poisson ratio the element cannot be trusted with
    refused in one line naming ``layers``."""
    counts = {"N2": case.N2} | ({"N1": case.N1} if case.dim == 3 else {})
    check_grid(case.element_of(), counts, periodic=("N2",) if case.wrap == "closed" else ())
    for (t, E, nu), n, el in zip(case.layers, layer_cells(case), layer_elements(case)):
        tr = trust(nu, el, "layers", n_thickness=n + 1, n_key="N3")
        if tr.level == "refuse":
            raise ParameterError("layers", [list(p) for p in case.layers],
                                 "Poisson ratios the elements can be trusted with",
                                 f"the layer of thickness {t:g} m: {tr.message}")
        if tr.level == "warn":
            warnings.warn(tr.message, LockingWarning, stacklevel=5)
