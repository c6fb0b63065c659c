"""The case: every physical parameter of the paper's two models plus the grid, as one frozen
:class:`Case` composed of visible parts.

A case is read by key (``case.N2``, ``Case(N2=41, a=2.5)``, the TOML files and ``--set
KEY=VALUE``) and by part: ``case.geometry``, ``case.materials``, ``case.loads``,
``case.friction``, ``case.grid`` and ``case.solver`` are the frozen parts of
:mod:`shellfriction.config.parts`, and :meth:`Case.from_parts` builds a case from them.

Why the case stays a flat dataclass and the parts are built from it (rather than a case holding
the parts and exposing the keys as properties): the keys are the contract of the command line,
the TOML files, the sweeps (``case.with_param("N2", 101)``) and every model, so a key is a plain
attribute, as cheap to read as any; the validation runs over the keys in one stated order (the
first bad key is the one named), and ``dataclasses.fields(Case)`` with the field comments is the
table that ``--help`` prints. A part is built once per case, on first use, from the validated
keys.

Validation on construction: a bad value raises exactly one
:class:`~shellfriction.errors.ParameterError` naming the first bad key (in field order,
:func:`shellfriction.config.validate.check_value`), its value and its valid range; then the keys
that only mean something in 3D or for another profile kind, the modulus and load ratios, the
foundation's element and the geometry (the foundation map must be a diffeomorphism, see
:meth:`FoundationChart.check`, and Condition 1: max hH <= ``condition_1_tol``).

The case's sources (presets, TOML, ``--set``) are :mod:`shellfriction.config.sources`.
"""

from __future__ import annotations

import dataclasses
import json
import warnings
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, ClassVar, Mapping

from ..errors import ParameterError
from ..fem.element_trust import LockingWarning, check_grid, trust
from .contours_file import contours_length
from .garment import (check_garment, check_layer_elements, check_prestretch, hoop_eigenstrain,
                      max_hoop_eigenstrain, refuse_given_end_loads)
from .geometry_check import check_geometry
from .parts import (PART_KEYS, PARTS, Friction, Geometry, Grid, Loads, Materials,
                    SolverSettings)
from .validate import (AUTO_Q1_NU, DELTA_KEYS, DELTAS, END_KINDS, FLOAT_RANGES,
                       FRICTION_LAWS, INF, INT_RANGES, KEYS_3D, MODULUS_RATIO, OPTIONAL_FLOATS,
                       PROFILE_KINDS, SURFACE_KINDS, check_value, known, real, toml_value)

__all__ = ["Case", "check_case", "KEYS", "FLOAT_KEYS", "INT_KEYS", "STR_KEYS", "UNITS", "GROUPS",
           "DELTA_KEYS", "DELTAS", "FLOAT_RANGES", "INT_RANGES", "OPTIONAL_FLOATS",
           "PROFILE_KINDS", "SURFACE_KINDS", "END_KINDS", "FRICTION_LAWS", "KEYS_3D",
           "MODULUS_RATIO", "MAX_LOAD_RATIO", "AUTO_Q1_NU"]

if TYPE_CHECKING:                        # the chart is built on demand (--help loads no geometry)
    from ..geometry.chart import FoundationChart

#: the ratios the normalised solve keeps (:mod:`shellfriction.models.scaling`): the body's modulus
#: within MODULUS_RATIO = 1e-6 .. 1e6 of the foundation's (beyond, one body's stiffness is lost
#: in the other's rounding; defined in :mod:`.validate`), and the loads below 1e3 times the
#: foundation's modulus (strains above 1000 are outside linear elasticity and overflow the
#: rescaled displacements)
MAX_LOAD_RATIO = 1e3
#: the keys :meth:`Case.in_units` divides by each scale
_MODULI, _LOADS = ("E_bar", "E"), ("tau_0", "tau_max", "f0_3", "tau_axial")


@dataclass(frozen=True)
class Case:
    """All parameters of one case (SI units; see each field's comment; the defaults are the
    parts', :mod:`shellfriction.config.parts`)."""

    # --- geometry
    a: float = Geometry.a         # m, horizontal radius of the semi-ellipse profile (circle: radius)
    b: float = Geometry.b         # m, vertical radius (ignored and set to a for profile "circle")
    L: float = Geometry.L         # m, foundation depth (x3 in [-L, 0])
    profile: str = Geometry.profile  # -, one of "ellipse", "circle", "formula", "points"
    profile_y: str = Geometry.profile_y  # m, formula for y(x), x = x2 in rad (profile "formula")
    profile_z: str = Geometry.profile_z  # m, formula for z(x) (profile "formula")
    profile_points: tuple = Geometry.profile_points  # (rad, m, m), (x2, y, z) triples, >= 8 (profile "points")
    # --- foundation
    E_bar: float = Materials.E_bar  # Pa, Young's modulus of the foundation
    nu_bar: float = Materials.nu_bar  # -, Poisson ratio of the foundation, in (-1, 0.5)
    # --- overlying body (shell in Model A, elastic body in Model B)
    E: float = Materials.E        # Pa, Young's modulus of the body
    nu: float = Materials.nu      # -, Poisson ratio of the body, in (-1, 0.5)
    h: float = Materials.h        # m, thickness of the body
    # --- friction and loads
    nu_F: float = Friction.nu_F   # -, coefficient of friction
    tau_0: float = Loads.tau_0    # N/m^2, end traction at x2 = -pi/2 (> 0: tension)
    tau_max: float = Loads.tau_max  # N/m^2, end traction at x2 = +pi/2 (> 0: tension)
    f0_3: float = Loads.f0_3      # N/m^3, normal body force on the shell (<= 0)
    epsilon: float = Friction.epsilon  # m, Kikuchi-Oden regularisation (Model B)
    # --- grid
    N2: int = Grid.N2             # - (count), grid points along x2 in [-pi/2, pi/2] rad
    N3: int = Grid.N3             # - (count), grid points along x3 in the foundation [-L, 0] m
    N3_body: int = Grid.N3_body   # - (count), grid points along x3 in the body [0, h] m (Model B)
    condition_1_tol: float = Geometry.condition_1_tol  # -, Condition 1 "hH << 1" read as max hH <= this
    # --- three dimensions (dim = 3: the shell on a surface over a 3D foundation)
    dim: int = Geometry.dim       # -, 2: the paper's plane cross-section (plane strain), or 3
    surface: str = Geometry.surface  # -, 3D: elliptic-cylinder (the profile extruded), limb, formula or contours (measured)
    length: float = Geometry.length  # m, 3D: extent along x1 in [-length/2, length/2]
    N1: int = Grid.N1             # - (count), 3D: grid points along x1
    ends: str = Geometry.ends     # -, 3D: end faces x1 = -+length/2: free, clamped or symmetric
    a_end: float | None = Geometry.a_end  # m, limb: horizontal semi-axis at x1 = +length/2 (default a)
    b_end: float | None = Geometry.b_end  # m, limb: vertical semi-axis at x1 = +length/2 (default b)
    bulge: float = Geometry.bulge  # -, limb: relative bulge of both semi-axes at mid-length, > -1
    tau_axial: float = Loads.tau_axial  # N/m^2, 3D: axial end traction on free x1 edges (> 0: tension)
    surface_x: str = Geometry.surface_x  # m, formula surface: x(x1, x2), x1 in m, x2 in rad
    surface_y: str = Geometry.surface_y  # m, formula surface: y(x1, x2)
    surface_z: str = Geometry.surface_z  # m, formula surface: z(x1, x2)
    contours_file: str = Geometry.contours_file  # -, surface contours: CSV of x1, y, z points on cross-section contours
    contours_smoothing: float = Geometry.contours_smoothing  # m, surface contours: RMS radial deviation of the fit (0: interpolate)
    # --- solver settings
    linear_solver: str = SolverSettings.linear_solver  # -, sparse backend: auto (stated rule), superlu, multifrontal, ...
    friction_law: str = Friction.friction_law  # -, Model B: kikuchi-oden (the paper's) or coulomb (exact)
    element: str = SolverSettings.element  # -, elasticity element: auto (q1 for nu <= 0.45, else q1p0m), q1, q1p0m, q2p1
    # --- Model A's shell
    shell_surface: str = Materials.shell_surface  # -, the contact surface is the shell's lower (the paper's) or mid surface
    bending: str = Materials.bending  # -, on: Koiter shell; off: the shell-membrane (no bending energy)
    # --- garments (README: "Garments: closed tubes, prestretch, layered tissue")
    wrap: str = Geometry.wrap     # -, open: the paper's arc pulled at its ends; closed: the whole profile, x2 periodic over one turn
    prestretch: float = Loads.prestretch  # -, s >= 0: the thin body's relaxed length along x2 is the worn length / (1 + s)
    relaxed_circumference: float | None = Loads.relaxed_circumference  # m, the thin body's relaxed length along x2, converted to s (instead of prestretch)
    layers: tuple = Materials.layers  # (m, Pa, -), the foundation's layers [thickness, E, nu] from the contact surface inward, thicknesses summing to L (instead of E_bar, nu_bar)

    def __post_init__(self):
        for f in dataclasses.fields(self):
            object.__setattr__(self, f.name, check_value(f.name, getattr(self, f.name), self))
        self._check_dimension()
        if self.dim == 3 and self.surface == "contours":     # the length is the stations' span
            object.__setattr__(self, "length", contours_length(
                self.contours_file, self.contours_smoothing, self.length, Geometry.length))
        check_garment(self)
        self._check_ratios()
        self._check_element()
        check_geometry(self, KEYS)
        check_prestretch(self)

    # --- the parts
    def _part(self, name: str):
        return PARTS[name](**{k: getattr(self, k) for k in PART_KEYS[name]})

    @cached_property
    def geometry(self) -> Geometry:
        """The contact profile or surface and the foundation's depth."""
        return self._part("geometry")

    @cached_property
    def materials(self) -> Materials:
        """The elastic constants of both bodies and Model A's shell settings."""
        return self._part("materials")

    @cached_property
    def loads(self) -> Loads:
        """The end tractions and the body force."""
        return self._part("loads")

    @cached_property
    def friction(self) -> Friction:
        """The coefficient of friction and Model B's law."""
        return self._part("friction")

    @cached_property
    def grid(self) -> Grid:
        """The grid point counts."""
        return self._part("grid")

    @cached_property
    def solver(self) -> SolverSettings:
        """The linear-solver backend and the elasticity element."""
        return self._part("solver")

    @classmethod
    def from_parts(cls, *, geometry: Geometry | None = None, materials: Materials | None = None,
                   loads: Loads | None = None, friction: Friction | None = None,
                   grid: Grid | None = None, solver: SolverSettings | None = None) -> "Case":
        """The case of the given parts (a part left out keeps its defaults), validated as
        ``Case(**keys)`` is.

        Parameters
        ----------
        geometry, materials, loads, friction, grid, solver : the parts of
            :mod:`shellfriction.config.parts` (:class:`Geometry`, :class:`Materials`,
            :class:`Loads`, :class:`Friction`, :class:`Grid`, :class:`SolverSettings`).

        Returns
        -------
        Case
            Raises TypeError for an object that is not the named part, ParameterError for an
            invalid value.
        """
        given = dict(geometry=geometry, materials=materials, loads=loads, friction=friction,
                     grid=grid, solver=solver)
        keys = {}
        for name, part in given.items():
            if part is None:
                continue
            if not isinstance(part, PARTS[name]):
                raise TypeError(f"{name} must be a shellfriction.config.parts."
                                f"{PARTS[name].__name__}, got {type(part).__name__}")
            keys.update((k, getattr(part, k)) for k in PART_KEYS[name])
        return cls(**keys)

    def in_units(self, *, modulus: float, load: float, length: float) -> "Case":
        """This case in other units, for the models' normalised solve
        (:mod:`shellfriction.models.scaling`): the moduli E_bar, E divided by ``modulus`` (Pa),
        the loads tau_0, tau_max, tau_axial (N/m²) and f0_3 (N/m³) by ``load`` (Pa), the
        regularisation epsilon by ``length`` (m), and the prestretch's eigenstrain
        (:meth:`hoop_eigenstrain`, a strain: displacement over length of the geometry) by
        ``length`` too; the geometry, the grid and the dimensionless keys unchanged.

        Not validated again: the values are no longer in SI units (epsilon / length may lie
        outside epsilon's SI range), and the ratios that the models depend on (E/E_bar, the
        loads over E_bar, the geometry) are those of this case, which was."""
        out = object.__new__(Case)
        object.__setattr__(out, "strain_unit", self.strain_unit * length)
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if f.name in _MODULI:
                v = v / modulus
            elif f.name == "layers":
                v = tuple((t, E / modulus, nu) for t, E, nu in v)
            elif f.name in _LOADS:
                v = v / load
            elif f.name == "epsilon":
                v = v / length
            object.__setattr__(out, f.name, v)
        return out

    # --- the garment's prestretch
    #: the unit of :meth:`hoop_eigenstrain` (1; the normalised view of :meth:`in_units`: u_s)
    strain_unit: ClassVar[float] = 1.0

    def hoop_eigenstrain(self, x1=0.0):
        """The thin body's eigenstrain along x², e⁰ = -s/(1 + s) (≤ 0: the relaxed state's
        strain measured from the worn one), per cross-section x¹ (array-like; ignored in 2D):
        from ``prestretch`` s, or from ``relaxed_circumference`` C_r as e⁰ = C_r/C - 1 with C
        the worn length of the profile along x² at x¹ (:func:`~shellfriction.geometry.surfaces.
        section_length`); divided by :attr:`strain_unit` in a normalised view."""
        return hoop_eigenstrain(self, x1) / self.strain_unit

    @property
    def prestretched(self) -> bool:
        """True where the thin body carries a prestretch (``prestretch`` > 0 or a
        ``relaxed_circumference``)."""
        return self.prestretch > 0 or self.relaxed_circumference is not None

    def max_hoop_eigenstrain(self) -> float:
        """max abs(e⁰) of :meth:`hoop_eigenstrain` (over 17 cross-sections x¹ in 3D; divided by
        :attr:`strain_unit` as it is), 0 without a prestretch."""
        return max_hoop_eigenstrain(self) / self.strain_unit if self.prestretched else 0.0

    # --- the elasticity element
    def element_of(self, body: str = "foundation") -> str:
        """The elasticity element of the foundation ("foundation", by ν̄) or of Model B's
        overlying body ("body", by ν): the case's ``element``, or for "auto" the stated rule
        Q1 where it is trusted on any grid (ν ≤ 0.45, :mod:`shellfriction.fem.element_trust`)
        and the locking-free q1p0m above."""
        nu = self.nu_bar if body == "foundation" else self.nu
        if self.element != "auto":
            return self.element
        if body == "foundation" and self.layers:        # q1p0m where a layer needs it
            return "q1p0m" if max(v for _, _, v in self.layers) > AUTO_Q1_NU else "q1"
        return "q1" if nu <= AUTO_Q1_NU else "q1p0m"

    def check_body_element(self):
        """Model B's overlying body: its element's grid and trust (raised by Model B; Model A
        has no elastic body above the foundation)."""
        self._check_body("body", "nu", "N3_body")

    def _check_element(self):
        if self.layers:
            check_layer_elements(self)
            return
        self._check_body("foundation", "nu_bar", "N3")

    def _check_body(self, body: str, nu_key: str, n_key: str):
        """Refuse node counts the body's element cannot use, and a Poisson ratio it cannot be
        trusted with (:func:`shellfriction.fem.element_trust.trust`); warn where it is
        doubtful."""
        el = self.element_of(body)
        counts = {"N2": self.N2, n_key: getattr(self, n_key)} | ({"N1": self.N1}
                                                                 if self.dim == 3 else {})
        check_grid(el, counts, periodic=("N2",) if self.wrap == "closed" else ())
        nu = getattr(self, nu_key)
        t = trust(nu, el, nu_key, n_thickness=getattr(self, n_key), n_key=n_key)
        if t.level == "refuse":
            raise ParameterError(nu_key, nu, "a Poisson ratio the element can be trusted with",
                                 t.message)
        if t.level == "warn":
            warnings.warn(t.message, LockingWarning, stacklevel=4)

    # --- the checks that couple keys
    def _check_ratios(self):
        lo, hi = MODULUS_RATIO
        r = self.E / self.E_bar
        if not lo <= r <= hi:
            raise ParameterError("E", self.E, f"[{lo * self.E_bar:g}, {hi * self.E_bar:g}] Pa for "
                                 f"E_bar = {self.E_bar:g} Pa", f"E/E_bar = {r:.3g} must lie in "
                                 f"[{lo:g}, {hi:g}]: beyond it one body's stiffness is lost in "
                                 "the other's rounding")
        for k in ("tau_0", "tau_max", "tau_axial", "f0_3"):
            v = abs(getattr(self, k)) * (self.h if k == "f0_3" else 1.0)
            if v > MAX_LOAD_RATIO * self.E_bar:
                bound = MAX_LOAD_RATIO * self.E_bar / (self.h if k == "f0_3" else 1.0)
                unit = "N/m^3" if k == "f0_3" else "N/m^2"
                raise ParameterError(k, getattr(self, k), f"[-{bound:g}, {bound:g}] {unit} for "
                                     f"E_bar = {self.E_bar:g} Pa", "loads above 1000 times the "
                                     "foundation's modulus strain it beyond linear elasticity")

    def _check_dimension(self):
        if self.dim == 2:
            for f in dataclasses.fields(self):
                if f.name in KEYS_3D and getattr(self, f.name) != f.default:
                    raise ParameterError(f.name, getattr(self, f.name), f"{f.default!r} when dim = 2",
                                         "it applies to dim = 3 only: set dim = 3")
        for key, kind, used in (("profile_y", "profile", "formula"),
                                ("profile_z", "profile", "formula"),
                                ("profile_points", "profile", "points"),
                                ("surface_x", "surface", "formula"),
                                ("surface_y", "surface", "formula"),
                                ("surface_z", "surface", "formula"),
                                ("contours_file", "surface", "contours")):
            value = getattr(self, key)
            if (value.strip() if isinstance(value, str) else len(value)) \
                    and getattr(self, kind) != used:
                raise ParameterError(key, value, f"empty when {kind} = {getattr(self, kind)!r}",
                                     f"it is read only for {kind} = {used!r}: set {kind} = "
                                     f"{used} or leave {key} out")
        if self.dim == 3 and self.surface == "limb" and self.profile not in ("ellipse", "circle"):
            raise ParameterError("profile", self.profile, "ellipse or circle for surface 'limb' "
                                 "(its cross-sections are ellipses of semi-axes a, b)")

    # --- geometry
    def profile_curve(self):
        """The contact curve σ (:meth:`Geometry.profile_curve`)."""
        return self.geometry.profile_curve()

    def contact_surface(self):
        """The contact surface σ (:meth:`Geometry.contact_surface`)."""
        return self.geometry.contact_surface()

    def chart(self) -> "FoundationChart":
        """The foundation chart X̄ = σ + x³N of depth L (:meth:`Geometry.chart`)."""
        return self.geometry.chart()

    # --- conversions
    def to_dict(self) -> dict:
        """A plain JSON-able dict of all fields (profile_points as nested lists)."""
        d = dataclasses.asdict(self)
        d["profile_points"] = [list(p) for p in self.profile_points]
        d["layers"] = [list(p) for p in self.layers]
        return d

    @classmethod
    def from_dict(cls, d: Mapping) -> "Case":
        """Build a case from a mapping of field values, refusing unknown keys."""
        if not isinstance(d, Mapping):
            raise ParameterError("config", d, "a mapping of keys to values")
        for k, v in d.items():
            known(k, v, KEYS)
        return cls(**d)

    def replace(self, **kw) -> "Case":
        """A copy with some fields changed (validated again)."""
        for k, v in kw.items():
            known(k, v, KEYS)
        out = dataclasses.replace(self, **kw)
        refuse_given_end_loads(out, kw)
        return out

    def to_toml(self) -> str:
        """The case as TOML text in the grouped layout that
        :func:`shellfriction.config.sources.load_toml` reads."""
        out = []
        for table, keys in GROUPS.items():
            out += [f"[{table}]"] + [f"{k} = {toml_value(getattr(self, k))}" for k in keys
                                     if getattr(self, k) not in (None, ())] + [""]
        out += ["[profile]", f"kind = {toml_value(self.profile)}",
                f"y = {toml_value(self.profile_y)}", f"z = {toml_value(self.profile_z)}"]
        if self.profile_points:
            out.append(f"points = {json.dumps([list(p) for p in self.profile_points])}")
        return "\n".join(out) + "\n"

    # --- derived values and sweeps
    def lame(self) -> dict:
        """Lamé constants (Pa) of foundation and body (:meth:`Materials.lame`)."""
        return self.materials.lame()

    def with_param(self, key: str, value) -> "Case":
        """A copy with ``key`` set to ``value``; ``key`` may be a field or a δ key:
        delta_tau -> tau_max = δ tau_0, delta_b -> b = δ a, delta_h -> h = δ L,
        delta_E -> E = δ E_bar, delta_nu -> nu = δ nu_bar. A key that this case does not read
        (:meth:`check_param`) is refused."""
        self.check_param(key, value)
        if key in DELTAS:
            refuse_given_end_loads(self, {key: value})
            ref, target = DELTAS[key]
            return self.replace(**{target: real(key, value, -INF, INF, True, True, "") *
                                   getattr(self, ref)})
        return self.replace(**{key: value})

    def check_param(self, key: str, value=None) -> None:
        """Refuse a parameter that cannot change this case, before it is set or swept: an
        unknown key, a δ key whose reference is zero (delta_tau = tau_max/tau_0 with tau_0 = 0
        is 0/0), or a key that the geometry does not read (b, and delta_b, on a circle, whose b
        is a; a and b for a formula or points profile or a formula surface).

        Parameters
        ----------
        key : str
            A case key or a δ key.
        value : optional
            The value to be set (named in the message).

        Raises
        ------
        ParameterError
            Naming the key and why it has no meaning here.
        """
        known(key, value, KEYS + tuple(sorted(DELTA_KEYS)))
        if key in DELTAS:
            ref, target = DELTAS[key]
            if getattr(self, ref) == 0:
                raise ParameterError(key, value, f"a ratio to a nonzero {ref}", f"{key} = "
                                     f"{target}/{ref} is 0/0 with {ref} = 0: set {target} "
                                     "itself")
        why = self._unused(DELTAS[key][1] if key in DELTAS else key)
        if why:
            raise ParameterError(key, value, "a key that this case reads", f"{why}: every "
                                 "value gives the same case")

    def _unused(self, key: str) -> str:
        """Why the geometry does not read ``key`` ("" if it does)."""
        limb = self.dim == 3 and self.surface == "limb"
        if self.dim == 3 and self.surface == "formula" and key in ("a", "b"):
            return "the formula surface ignores a and b"
        if key == "b" and self.profile == "circle":
            return "b of a circle is its radius a"
        if key in ("a", "b") and self.profile in ("formula", "points") and not limb:
            return f"a {self.profile} profile ignores a and b"
        return ""

    def delta(self, key: str) -> float:
        """The current value of a δ key (e.g. ``delta_b`` = b / a)."""
        known(key, None, tuple(sorted(DELTA_KEYS)))
        ref, target = DELTAS[key]
        if getattr(self, ref) == 0:
            raise ParameterError(ref, getattr(self, ref), f"nonzero (to define {key})")
        return getattr(self, target) / getattr(self, ref)


KEYS = tuple(f.name for f in dataclasses.fields(Case))
FLOAT_KEYS = tuple(k for k in KEYS if k in FLOAT_RANGES)
INT_KEYS = tuple(k for k in KEYS if k in INT_RANGES)
STR_KEYS = ("wrap", "profile", "profile_y", "profile_z", "surface", "ends", "surface_x",
            "surface_y", "surface_z", "contours_file", "linear_solver", "friction_law",
            "shell_surface", "bending", "element")
UNITS = ({k: r[4] for k, r in FLOAT_RANGES.items()} | {k: "" for k in INT_KEYS}
         | {k: r[0][4] for k, r in OPTIONAL_FLOATS.items()}
         | {"surface_x": "m", "surface_y": "m", "surface_z": "m"})
#: the tables of a TOML case file (:meth:`Case.to_toml`) and their keys
GROUPS = {"geometry": ("a", "b", "L", "wrap", "condition_1_tol"),
          "foundation": ("E_bar", "nu_bar", "layers"),
          "body": ("E", "nu", "h", "shell_surface", "bending"), "friction": ("nu_F", "epsilon"),
          "loads": ("tau_0", "tau_max", "f0_3", "tau_axial", "prestretch",
                    "relaxed_circumference"),
          "grid": ("N2", "N3", "N3_body", "N1"),
          "three_d": ("dim", "surface", "length", "ends", "a_end", "b_end", "bulge",
                      "surface_x", "surface_y", "surface_z", "contours_file",
                      "contours_smoothing"),
          "solver": ("linear_solver", "friction_law", "element")}


def check_case(case) -> Case:
    """``case`` itself if it is a :class:`Case`; TypeError otherwise (the models read a
    validated case, not any object with these attributes)."""
    if not isinstance(case, Case):
        raise TypeError(f"case must be a shellfriction Case (Case(**keys), Case.from_dict or "
                        f"Case.from_parts), got {type(case).__name__}")
    return case

