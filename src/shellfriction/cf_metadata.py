"""CF metadata of the result files: units and long names of every array, units of the case
parameters, the flag meanings of the contact states, the references and the comment line.

Units are UDUNITS strings as CF-1.10 asks ("m", "rad", "Pa", "N m-2", "1" for a dimensionless
number or a flag). Plane strain: tractions and pressures are per unit area of the contact
surface (per metre of arc and per metre of cylinder), nodal forces and Lagrange multipliers per
metre of cylinder.
"""

from __future__ import annotations

__all__ = ["CONTACT_META", "BODY_META", "BOOL_FLAGS", "STATE_MEANINGS", "REFERENCES",
           "COMMENT", "cf_units", "parameter_units"]

REFERENCES = ("K. Jayawardana, A shell frictionally coupled to an elastic foundation and a "
              "comparison against the two-body Coulomb's law of static friction")
COMMENT = ("Plane strain: tractions and pressures are per unit area of the contact surface "
           "(N m-2), nodal forces and Lagrange multipliers per metre of cylinder. Contravariant "
           "components u^2, v^2 are in rad (physical tangential displacement phi u^2 in m).")

#: flag meanings of ``contact_state`` per model, for the values 0, 1, ... (Model A's apex: the
#: cone's equality with u = 0 at the node, where both branches are active)
STATE_MEANINGS = {"shell": "bonded limiting_equilibrium apex", "two-body": "stick slip"}

_PER_AREA = "per unit area of the contact surface"
_COMMON = {
    "x2": ("rad", "angular coordinate x2 = theta of the contact node"),
    "u2": ("rad", "contravariant tangential displacement u^2 of the foundation on the contact "
           "curve x3 = 0"),
    "u3": ("m", "normal displacement u^3 of the foundation on the contact curve x3 = 0"),
}
#: (units, long_name) of every contact array of each model
CONTACT_META = {
    "shell": _COMMON | {
        "state": ("1", "contact state: 0 bonded (strict inequality of Hypothesis 1), "
                  "1 limiting equilibrium (equality), 2 apex (equality with u = 0)"),
        "gap": ("m", "friction function 2 nu_F u^3 + phi |u^2| of Hypothesis 1 (<= 0; 0 at "
                "limiting equilibrium)"),
        "multiplier": ("N m-1", "Lagrange multiplier of the friction constraints "
                       "2 nu_F u^3 +- phi u^2 <= 0 at the node, sum of both branches "
                       "(a nodal force per metre of cylinder)"),
        "traction_T": ("N m-2", "tangential traction of the friction constraint on the contact "
                       f"curve, {_PER_AREA} (along the unit tangent)"),
        "traction_N": ("N m-2", "normal traction of the friction constraint on the contact "
                       f"curve, {_PER_AREA} (along the outward normal)"),
        "area": ("m", "arc length of the contact curve carried by the node (trapezoid weight "
                 "times |sigma'|), per metre of cylinder: the area weight of the node"),
    },
    "two-body": _COMMON | {
        "v2": ("rad", "contravariant tangential displacement v^2 of the overlying body on the "
               "contact curve x3 = 0"),
        "v3": ("m", "normal displacement v^3 of the overlying body on the contact curve x3 = 0 "
               "(equal to u^3)"),
        "state": ("1", "contact state: 0 stick (|s| < epsilon, linear branch of the "
                  "Kikuchi-Oden law), 1 slip (|s| >= epsilon)"),
        "gap": ("m", "relative tangential slip s = phi (v^2 - u^2) of the body over the "
                "foundation"),
        "traction": ("N m-2", f"interface shear stress t_T on the body's lower face, {_PER_AREA} "
                     "(t_T = -nu_F p+ g_epsilon(s))"),
        "pressure": ("N m-2", f"contact pressure p = -T^3_3 = lambda / (l phi), {_PER_AREA} "
                     "(> 0: compression)"),
        "multiplier": ("N m-1", "Lagrange multiplier lambda of v^3 = u^3: normal force of the "
                       "foundation on the body at the node, per metre of cylinder"),
        "friction_force": ("N", "generalised friction force q on the body's v^2 degree of "
                           "freedom at the node, per metre of cylinder (conjugate to v^2 in "
                           "rad: N m per rad per m)"),
        "tension": ("1", "node in tension (lambda < 0; it carries no friction): 1 yes, 0 no"),
    },
}
#: (units, long_name) of the (N2,) or (N2, N3b) body arrays
BODY_META = {"slip": ("m", "relative tangential slip s = phi (v^2 - u^2) on the interface")}
BOOL_FLAGS = {"tension": "compression tension"}

# units of the string-valued case keys that config.UNITS does not list
_STRING_PARAM_UNITS = {"profile_y": "m", "profile_z": "m"}


def cf_units(unit: str | None) -> str | None:
    """A unit string of :data:`shellfriction.config.UNITS` in UDUNITS/CF form: ``""`` and
    ``"-"`` -> ``"1"``, ``"N/m^2"`` -> ``"N m-2"``, ``"m"`` -> ``"m"``; None stays None."""
    if unit is None:
        return None
    u = unit.strip()
    if u in ("", "-", "1"):
        return "1"
    num, _, den = u.partition("/")
    out = [t.replace("^", "") for t in num.replace("*", " ").split() if t != "1"]
    for t in den.replace("*", " ").split():
        base, _, exp = t.partition("^")
        out.append(f"{base}-{exp or '1'}")
    return " ".join(out) or "1"


def parameter_units(params: dict) -> dict:
    """``{key: CF units}`` of every parameter in ``params`` that has a unit."""
    try:
        from .config import UNITS
    except ImportError:                   # pragma: no cover - config is part of the package
        UNITS = {}
    out = {}
    for key in params:
        if key in UNITS:
            out[key] = cf_units(UNITS[key])
        elif key in _STRING_PARAM_UNITS:
            out[key] = _STRING_PARAM_UNITS[key]
    return out
