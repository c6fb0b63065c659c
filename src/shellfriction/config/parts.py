"""The parts a :class:`~shellfriction.config.case.Case` is composed of: :class:`Geometry`,
:class:`Materials`, :class:`Loads`, :class:`Friction`, :class:`Grid` and
:class:`SolverSettings`, frozen dataclasses whose fields are the case's keys of that group (the
same names, units and defaults: the defaults are defined here, the units and meanings are the
comments of the :class:`~shellfriction.config.case.Case` fields).

A part is a record, not checked on its own: the rules of a valid case couple the parts
(Condition 1 bounds the thickness ``h`` by the curvature of the geometry, the modulus and load
ratios couple the materials and the loads, the element's grid check couples the solver
settings and the grid), so a part is checked when a case is built from it,
``Case.from_parts(geometry=..., ...)``, and the first bad key is named as for
``Case(**keys)``. ``case.geometry`` (and the others) return the parts of a case.
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass

import numpy as np

from typing import TYPE_CHECKING

if TYPE_CHECKING:                          # the geometry is imported where it is built: the
    from ..geometry.chart import FoundationChart   # parts (and --help) load without it


@dataclass(frozen=True)
class Geometry:
    """The contact profile or surface σ and the foundation's depth L (keys ``a``, ``b``, ``L``,
    the profile, Condition 1's tolerance and the 3D surface; lengths in m)."""

    a: float = 2.0
    b: float = 2.0
    L: float = 1.0
    wrap: str = "open"
    profile: str = "ellipse"
    profile_y: str = ""
    profile_z: str = ""
    profile_points: tuple = ()
    condition_1_tol: float = 0.25
    dim: int = 2
    surface: str = "elliptic-cylinder"
    length: float = 4.0
    ends: str = "free"
    a_end: float | None = None
    b_end: float | None = None
    bulge: float = 0.0
    surface_x: str = ""
    surface_y: str = ""
    surface_z: str = ""
    contours_file: str = ""
    contours_smoothing: float = 0.0

    @property
    def closed(self) -> bool:
        """True for ``wrap = "closed"``: the whole profile, x² periodic over one turn."""
        return self.wrap == "closed"

    def profile_curve(self):
        """The contact curve σ as a :mod:`shellfriction.geometry.profiles` object."""
        if self.profile == "circle":
            from ..geometry.profiles import Circle

            return Circle(self.a, self.closed)
        if self.profile == "ellipse":
            from ..geometry.profiles import Ellipse

            return Ellipse(self.a, self.b, self.closed)
        if self.profile == "formula":
            from ..geometry.profiles import FormulaProfile

            return FormulaProfile(self.profile_y, self.profile_z, self.closed)
        x2, y, z = np.array(self.profile_points, float).T
        from ..geometry.profiles import SplineProfile

        return SplineProfile(x2, y, z, self.closed)

    def contact_surface(self):
        """The contact surface σ (:mod:`shellfriction.geometry.surfaces`): the profile's
        cross-section in 2D; in 3D the profile extruded over the length, the limb, the
        formula surface or the surface fitted to the contours of ``contours_file``
        (:mod:`shellfriction.geometry.contours`)."""
        from ..geometry.surfaces import CrossSection, Extruded, FormulaSurface, Limb

        if self.dim == 2:
            return CrossSection(self.profile_curve())
        if self.surface == "elliptic-cylinder":
            return Extruded(self.profile_curve(), self.length)
        if self.surface == "limb":
            return Limb(self.a, self.b, self.length, a_end=self.a_end, b_end=self.b_end,
                        bulge=self.bulge, closed=self.closed)
        if self.surface == "contours":
            from .contours_file import contour_surface

            return contour_surface(self.contours_file, self.contours_smoothing)
        return FormulaSurface(self.surface_x, self.surface_y, self.surface_z, self.length,
                              closed=self.closed)

    def chart(self) -> "FoundationChart":
        """The foundation chart X̄ = σ + x³N of depth L (:mod:`shellfriction.geometry.chart`)."""
        from ..geometry.chart import FoundationChart

        return FoundationChart(self.contact_surface(), self.L)


@functools.lru_cache(maxsize=64)
def chart_report(geometry: Geometry):
    """:meth:`FoundationChart.check` of a geometry's chart (its report; GeometryError where the
    map is not a diffeomorphism or overlaps itself), computed once per geometry: the global
    injectivity check costs a k-d tree over the region's boundary, and sweeps build many cases
    of one geometry."""
    return geometry.chart().check()


@dataclass(frozen=True)
class Materials:
    """The foundation's (``E_bar`` Pa, ``nu_bar``, or its ``layers`` of (thickness m, E Pa, ν)
    from the contact surface inward) and the overlying body's (``E`` Pa, ``nu``, thickness
    ``h`` m) elastic constants, and Model A's shell (its contact surface ``shell_surface`` and
    ``bending``)."""

    E_bar: float = 1000.0
    nu_bar: float = 0.25
    E: float = 8000.0
    nu: float = 0.25
    h: float = 0.125
    shell_surface: str = "lower"
    bending: str = "on"
    layers: tuple = ()

    def lame(self) -> dict:
        """Lamé constants (Pa) of foundation and body: λ = Eν/((1+ν)(1−2ν)), μ = E/(2(1+ν))."""
        def lm(E, nu):
            return E * nu / ((1 + nu) * (1 - 2 * nu)), E / (2 * (1 + nu))
        (lam_bar, mu_bar), (lam, mu) = lm(self.E_bar, self.nu_bar), lm(self.E, self.nu)
        return dict(lam_bar=lam_bar, mu_bar=mu_bar, lam=lam, mu=mu)


@dataclass(frozen=True)
class Loads:
    """The end tractions ``tau_0`` (x² = -π/2), ``tau_max`` (x² = +π/2) and, in 3D,
    ``tau_axial`` (N/m², > 0: tension), the normal body force ``f0_3`` (N/m³, <= 0), and the
    garment's ``prestretch`` s (its relaxed length along x² is the worn length / (1 + s)) or
    its ``relaxed_circumference`` (m; converted to s)."""

    tau_0: float = 1.0
    tau_max: float = 1.0
    f0_3: float = 0.0
    tau_axial: float = 0.0
    prestretch: float = 0.0
    relaxed_circumference: float | None = None


@dataclass(frozen=True)
class Friction:
    """The coefficient of friction ``nu_F``, Model B's law (``friction_law``) and its
    Kikuchi–Oden regularisation ``epsilon`` (m)."""

    nu_F: float = 1.0
    epsilon: float = 1e-10
    friction_law: str = "kikuchi-oden"


@dataclass(frozen=True)
class Grid:
    """The grid point counts: ``N1`` along x¹ (3D), ``N2`` along x², ``N3`` along x³ in the
    foundation and ``N3_body`` in Model B's overlying body."""

    N1: int = 17
    N2: int = 201
    N3: int = 41
    N3_body: int = 9


@dataclass(frozen=True)
class SolverSettings:
    """The sparse linear-solver backend (``linear_solver``) and the elasticity ``element``."""

    linear_solver: str = "auto"
    element: str = "auto"


#: the name of each part in a case (``case.geometry``, ...) -> its class
PARTS = {"geometry": Geometry, "materials": Materials, "loads": Loads, "friction": Friction,
         "grid": Grid, "solver": SolverSettings}
#: part name -> its keys, in the part's field order
PART_KEYS = {name: tuple(f.name for f in dataclasses.fields(cls)) for name, cls in PARTS.items()}
