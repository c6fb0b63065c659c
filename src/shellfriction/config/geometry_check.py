"""The geometry check of a case (:meth:`shellfriction.config.case.Case` runs it on
construction): the foundation map must be a diffeomorphism of depth L over a regular, convex
contact surface, and the thickness must keep Condition 1 (max hH <= condition_1_tol)."""

from __future__ import annotations

import math

import numpy as np

from ..errors import GeometryError, ParameterError
from .parts import chart_report

__all__ = ["check_geometry", "ellipse_error", "renamed"]


def check_geometry(case: "Case", keys) -> None:
    """Refuse a case whose geometry the models cannot use, in one line naming the key: an
    ellipse or circle outside :func:`valid_b_range` (closed form), a profile or surface that is
    not regular, convex or a diffeomorphism of depth L (:func:`chart_report`), and a thickness
    that breaks Condition 1. ``keys``: the case's keys (an error raised under a profile's own
    name is renamed to the key)."""
    plane = case.dim == 2 or case.surface == "elliptic-cylinder"
    if plane and case.profile in ("ellipse", "circle") and (err := ellipse_error(case)):
        raise err                        # closed form: robust even for extreme a/b
    try:
        with np.errstate(all="ignore"):
            chart = case.chart()
            rep = chart_report(case.geometry)
            if not all(map(math.isfinite, (rep.kappa_min, rep.kappa_max, rep.psi_min))):
                raise GeometryError("the curvature is not finite in floating point")
            cond = chart.condition_1(case.h, case.condition_1_tol)
    except ParameterError as exc:        # raised by a formula/spline profile: rename the key
        raise renamed(exc, keys) from None
    except GeometryError as exc:
        if case.dim == 3 and case.surface != "elliptic-cylinder":
            raise ParameterError("surface", case.surface, "a regular, convex surface whose "
                                 "foundation map of depth L is a diffeomorphism",
                                 str(exc)) from None
        raise ParameterError("profile", case.profile, "a regular, strictly convex profile "
                             "whose foundation map of depth L is a diffeomorphism",
                             str(exc)) from None
    except (TypeError, ValueError, ArithmeticError, LookupError) as exc:
        if case.dim == 3 and case.surface != "elliptic-cylinder":
            raise ParameterError("surface", case.surface, "a surface that can be evaluated "
                                 "on its chart", f"{type(exc).__name__}: {exc}") from None
        raise ParameterError("profile", case.profile, "a profile that can be evaluated on "
                             "[-pi/2, pi/2]", f"{type(exc).__name__}: {exc}") from None
    if not cond.ok:
        tol, max_H = case.condition_1_tol, cond.max_hH / case.h
        why = (f"Condition 1: h*H = {cond.max_hH:.4g} exceeds tol {tol:g} (max H = "
               f"{max_H:.4g} 1/m); lower h or raise condition_1_tol") if cond.holds else \
            "Condition 1: 0 <= h^2 K < hH fails"
        raise ParameterError("h", case.h, f"(0, {tol / max_H:g}] m", why)

def ellipse_error(case) -> ParameterError | None:
    """The error naming L (if no b fits: L >= a) or b outside :func:`valid_b_range`."""
    from ..geometry.profiles import valid_b_range

    lo, hi = valid_b_range(case.a, case.L)
    why = "the foundation map must be a diffeomorphism"
    if lo >= hi:
        return ParameterError("L", case.L, f"(0, {case.a:g}) m for a = {case.a:g}", why)
    if not lo < case.b < hi:
        return ParameterError("b", case.b, f"({lo:.4g}, {hi:.4g}) m for a = {case.a:g}, "
                              f"L = {case.L:g}", why)
    return None


_PROFILE_NAMES = {"profile.y": "profile_y", "profile.z": "profile_z",
                  "profile.points": "profile_points", "profile.x2": "profile_points"}


def renamed(exc: ParameterError, keys) -> ParameterError:
    """The same error under the Case key (geometry names them 'profile.y' and so on)."""
    if exc.name in keys:
        return exc
    base = f"parameter {exc.name!r} = {exc.value!r} is invalid: valid range is {exc.valid}"
    extra = str(exc)[len(base):].strip()[1:-1] if str(exc).startswith(base) else ""
    name = _PROFILE_NAMES.get(exc.name, exc.name if exc.name in keys else "profile")
    return ParameterError(name, exc.value, exc.valid, extra)
