"""The checks of single case values: the valid range or choice of every key, and the functions
that refuse a value outside it with one :class:`~shellfriction.errors.ParameterError` naming the
key, the value and the range.

:func:`check_value` is the per-key rule that :class:`~shellfriction.config.case.Case` applies to
its fields in field order; the checks that couple several keys (the dimension, the moduli and
load ratios, the element, the geometry) are the case's own (:mod:`shellfriction.config.case`).
The tables here are also what the command line's ``--help`` prints.
"""

from __future__ import annotations

import json
import math
import numbers
import os

import numpy as np

from ..errors import ParameterError, check_range
from ..fem.element_trust import ELEMENTS

INF = math.inf
#: the body's modulus within this range of the foundation's (:mod:`shellfriction.config.case`)
MODULUS_RATIO = (1e-6, 1e6)
#: element "auto": Q1 up to this Poisson ratio (trusted on any grid there), q1p0m above
AUTO_Q1_NU = 0.45
PROFILE_KINDS = ("ellipse", "circle", "formula", "points")
WRAPS = ("open", "closed")
SURFACE_KINDS = ("elliptic-cylinder", "limb", "formula", "contours")
END_KINDS = ("free", "clamped", "symmetric")
FRICTION_LAWS = ("kikuchi-oden", "coulomb")
#: the string keys with a fixed set of choices (``element`` adds "auto" to the elements;
#: ``linear_solver`` is "auto" or a registered backend, :func:`check_value`)
CHOICES = {"wrap": WRAPS, "profile": PROFILE_KINDS, "surface": SURFACE_KINDS, "ends": END_KINDS,
           "element": ("auto", *ELEMENTS), "shell_surface": ("lower", "mid"),
           "bending": ("on", "off"), "friction_law": FRICTION_LAWS}
#: keys that only mean something in 3D: a non-default value with dim = 2 is refused
KEYS_3D = ("surface", "length", "N1", "ends", "a_end", "b_end", "bulge", "tau_axial",
           "surface_x", "surface_y", "surface_z", "contours_file", "contours_smoothing")
# valid interval (lo, hi, lo_open, hi_open) of the float fields, by kind
_POS, _NU, _ANY = (0, INF, True, True), (-1, 0.5, True, True), (-INF, INF, True, True)
#: lengths from a nanometre to a thousand kilometres (a continuum and double precision)
_LEN = (1e-9, 1e9, False, False)
#: key -> (lo, hi, lo_open, hi_open, unit) of every float field
FLOAT_RANGES = {
    "a": (*_LEN, "m"), "b": (*_LEN, "m"), "L": (*_LEN, "m"), "E_bar": (*_POS, "Pa"),
    "nu_bar": (*_NU, ""), "E": (*_POS, "Pa"), "nu": (*_NU, ""), "h": (*_LEN, "m"),
    "nu_F": (1e-6, 1e6, False, False, ""), "tau_0": (*_ANY, "N/m^2"),
    "tau_max": (*_ANY, "N/m^2"),
    "f0_3": (-INF, 0, True, False, "N/m^3"), "epsilon": (1e-14, 1e-1, False, False, "m"),
    "condition_1_tol": (*_POS, ""), "length": (*_LEN, "m"), "bulge": (-1, INF, True, True, ""),
    "tau_axial": (*_ANY, "N/m^2"), "contours_smoothing": (0, 1e9, False, False, "m"),
    "prestretch": (0, 10, False, False, ""),
}
#: float fields that may also be None (meaning "the same as another key"): key -> (range, key)
OPTIONAL_FLOATS = {"a_end": ((*_POS, "m"), "a"), "b_end": ((*_POS, "m"), "b"),
                   "relaxed_circumference": ((*_LEN, "m"), "prestretch")}
#: key -> (lo, hi) of every integer field (inclusive)
INT_RANGES = {"N2": (5, 20001), "N3": (3, 20001), "N3_body": (3, 2001), "dim": (2, 3),
              "N1": (5, 20001)}
#: δ key -> (reference key, target key): target = δ * reference
DELTAS = {"delta_tau": ("tau_0", "tau_max"), "delta_b": ("a", "b"), "delta_h": ("L", "h"),
          "delta_E": ("E_bar", "E"), "delta_nu": ("nu_bar", "nu")}
DELTA_KEYS = frozenset(DELTAS)
_POINTS_RANGE = "a sequence of (x2 [rad], y [m], z [m]) triples of finite numbers"

#: the relative tolerance of the friction-limit searches (:mod:`shellfriction.models.limit`):
#: the bracket's width in ln ln(ratio) or ln ν_F at which they stop
LIMIT_RTOL = 1e-3

def known(key, value, keys) -> None:
    """Refuse a ``key`` that is not one of ``keys`` (the message lists them)."""
    if key not in keys:
        raise ParameterError(key, value, "one of: " + ", ".join(sorted(keys)))


def finite_float(key, value, rng: str) -> float:
    """float(value) for a real number that is not a bool; refuse strings and other types."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise ParameterError(key, value, rng, f"expected a number, got {type(value).__name__}")
    try:
        v = float(value)
    except (OverflowError, TypeError, ValueError):
        raise ParameterError(key, value, rng, "not representable as a float") from None
    if not math.isfinite(v):
        raise ParameterError(key, value, rng, "expected a finite number")
    return v


def real(key, value, lo, hi, lo_open, hi_open, unit) -> float:
    """A finite float in the interval (lo, hi) (each end open or closed)."""
    rng = f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}" + (
        f" {unit}" if unit else "")
    finite_float(key, value, rng)
    return check_range(key, value, lo, hi, lo_open=lo_open, hi_open=hi_open, unit=unit)


def integer(key, value, lo, hi) -> int:
    """An int in [lo, hi]; an integral float (101.0) is accepted, 5.5 or a bool is not."""
    rng = f"integers in [{lo}, {hi}]"
    if isinstance(value, numbers.Integral) and not isinstance(value, (bool, np.bool_)):
        n = int(value)
    else:
        f = finite_float(key, value, rng)
        if not f.is_integer():
            raise ParameterError(key, value, rng, "expected an integer")
        n = int(f)
    if not lo <= n <= hi:
        raise ParameterError(key, value, rng)
    return n


def points(value) -> tuple:
    """``profile_points`` as a tuple of (x2, y, z) float triples (hashable, as a frozen case
    needs)."""
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if not isinstance(value, (tuple, list)):
        raise ParameterError("profile_points", value, _POINTS_RANGE)
    out = []
    for p in value:
        if isinstance(p, np.ndarray):
            p = p.tolist()
        if not isinstance(p, (tuple, list)) or len(p) != 3:
            raise ParameterError("profile_points", value, _POINTS_RANGE, f"bad item {p!r}")
        try:
            out.append(tuple(finite_float("profile_points", c, _POINTS_RANGE) for c in p))
        except ParameterError:
            raise ParameterError("profile_points", value, _POINTS_RANGE,
                                 f"bad item {p!r}") from None
    return tuple(out)


_LAYERS_RANGE = ("a sequence of [thickness (m, > 0), E (Pa, > 0), nu (-1, 0.5)] triples from the "
                 "contact surface inward, at most 16")


def layers(value) -> tuple:
    """``layers`` as a tuple of (thickness, E, ν) float triples, each value in its range."""
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if not isinstance(value, (tuple, list)) or len(value) > 16:
        raise ParameterError("layers", value, _LAYERS_RANGE)
    out = []
    for p in value:
        if isinstance(p, np.ndarray):
            p = p.tolist()
        ok = isinstance(p, (tuple, list)) and len(p) == 3
        try:
            t, E, nu = (finite_float("layers", c, _LAYERS_RANGE) for c in p) if ok else (0, 0, 0)
        except ParameterError:
            ok = False
        if not ok or not (1e-9 <= t <= 1e9 and E > 0 and -1 < nu < 0.5):
            raise ParameterError("layers", value, _LAYERS_RANGE, f"bad layer {p!r}")
        out.append((t, E, nu))
    return tuple(out)


def check_value(key: str, value, case):
    """The checked value of one field ``key`` of ``case`` (a :class:`~.case.Case` whose fields
    before ``key`` are checked already: ``b`` reads ``profile`` and ``a``, the formula and point
    keys read the profile or surface kind they belong to); ParameterError if it is invalid."""
    if key == "b" and isinstance(case.profile, str) and case.profile == "circle":
        return case.a                                   # circle of radius a
    if key in OPTIONAL_FLOATS:
        return None if value is None else real(key, value, *OPTIONAL_FLOATS[key][0])
    if key in FLOAT_RANGES:
        return real(key, value, *FLOAT_RANGES[key])
    if key in INT_RANGES:
        return integer(key, value, *INT_RANGES[key])
    if key == "layers":
        return layers(value)
    if key == "profile_points":
        value = points(value)
        if case.profile == "points" and len(value) < 8:
            raise ParameterError(key, value, "at least 8 (x2, y, z) triples for profile 'points'")
        return value
    if not isinstance(value, str):
        raise ParameterError(key, value, "a string", f"got {type(value).__name__}")
    if key in CHOICES and value not in CHOICES[key]:
        raise ParameterError(key, value, "one of: " + ", ".join(CHOICES[key]))
    if key == "linear_solver" and value != "auto":
        from ..solvers.linear.factorize import available_backends    # scipy.linalg: on demand
    if key == "linear_solver" and value != "auto" and value not in available_backends():
        raise ParameterError(key, value, "auto or one of: " + ", ".join(available_backends()))
    if key in ("profile_y", "profile_z") and case.profile == "formula" and not value.strip():
        raise ParameterError(key, value, "a non-empty formula in x for profile 'formula'")
    if key.startswith("surface_") and case.surface == "formula" and case.dim == 3 \
            and not value.strip():
        raise ParameterError(key, value, "a non-empty formula in x1, x2 for surface 'formula'")
    if key == "contours_file" and value.strip():
        return os.path.abspath(value)          # the file a worker or a later run reads
    if key == "contours_file" and case.surface == "contours" and case.dim == 3:
        raise ParameterError(key, value, "the path of a CSV file of x1, y, z rows for surface "
                             "'contours'")
    return value


def toml_value(v) -> str:
    """``v`` as a TOML value: a string quoted (JSON's escapes are TOML's; DEL escaped too), a
    tuple of rows as an array of arrays, any other value by its ``repr`` (numbers, booleans)."""
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False).replace("\x7f", "\\u007f")
    if isinstance(v, tuple):                          # layers: an array of arrays
        return json.dumps([list(p) for p in v])
    return repr(v)
