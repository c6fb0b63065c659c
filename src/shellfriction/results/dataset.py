"""The xarray Dataset of a :class:`~shellfriction.results.result.Result`: what its netCDF file
holds (CF-1.10), built in memory (:meth:`Result.to_xarray`; the file is
:func:`shellfriction.results.netcdf.write_netcdf`, its inverse
:func:`shellfriction.results.netcdf.from_dataset`).

One code path for both models and both dimensions: plane results on the dimensions (x2, x3), 3D
results on (x1, x2, x3), contact arrays on (x2) or (x1, x2), Model B's body on (x2, x3_body) or
(x1, x2, x3_body); the names are listed in :func:`to_dataset`. Every contact array of a model is
a data variable ``contact_<key>``: among them the interface pressure ``contact_pressure`` (N
m-2), which both models carry (Model A from the foundation's reaction to the shell, Model B its
λ/area).

Every variable has ``units`` (UDUNITS strings: "m", "rad", "N m-2", "m2", "1" for a
dimensionless number or a flag) and ``long_name`` of at most 80 characters, with a longer
``description`` where there is more to say (tables in :mod:`shellfriction.results.cf`):
tractions and pressures are per unit area of the contact surface; nodal forces and multipliers
per metre of cylinder in the plane (plane strain), in N in 3D. Global attributes: Conventions,
title, source, history, references, comment, date_created, model, shellfriction_format (1 for
plane results, 2 for 3D), the JSON strings ``parameters``, ``parameter_units``, ``solver``,
``extra`` and ``provenance`` (see :mod:`shellfriction.results.provenance`; the parameters are
stored once, in ``parameters``, with their units in ``parameter_units``), and
``provenance_<key>`` for every scalar provenance entry (``provenance_git_revision``, ``provenance_python``,
``provenance_solver_method``, ``provenance_solver_linear_solver``, ...).

No NaN or infinity is ever stored: :func:`to_dataset` raises
:class:`~shellfriction.results.jsonio.NonFiniteError` naming the variable and the index of the
first one. xarray is the optional extra ``shellfriction[io]``, imported only when a dataset is
built.

This module does not import :mod:`shellfriction.results.result` (whose ``to_xarray`` imports
it): a result is read by its attributes only.
"""

from __future__ import annotations

import json

import numpy as np

from . import provenance as prov_lib
from .cf import (BOOL_FLAGS, REFERENCES, STATE_MEANINGS, body_meta, cf_name, comment,
                 contact_meta, coordinate_meta, face_dims, field_variables, grid_dims,
                 parameter_units)
from .jsonio import check_finite, to_jsonable

__all__ = ["LAYOUT_VERSION", "CONVENTIONS", "KEY_ATTR", "DTYPE_ATTR", "require_xarray",
           "linear_solver_name", "dataset_spec", "dataset_from_spec", "to_dataset"]

#: the layout written per dimension: 1 for plane results (the layout of earlier versions, which
#: they read), 2 for 3D results (adds the x1 dimension; an earlier reader refuses the file with
#: "upgrade shellfriction" instead of misreading it)
LAYOUT_VERSION = {2: 1, 3: 2}
CONVENTIONS = "CF-1.10"
KEY_ATTR = "shellfriction_key"        # variable attr: where the variable goes in the Result
DTYPE_ATTR = "shellfriction_dtype"    # variable attr: original dtype when stored differently


def linear_solver_name(result) -> str:
    """The linear-solver backend a result was computed with (``solver.linear_solver``), or
    "unknown" where it did not record one."""
    return result.solver.linear_solver or "unknown"


def require_xarray():
    """The xarray module, or ImportError naming the extra that provides it."""
    try:
        import xarray as xr
    except ImportError as exc:
        raise ImportError("netCDF output needs xarray and h5netcdf (or netCDF4): "
                          "install shellfriction[io]  (pip install 'shellfriction[io]')") from exc
    return xr


def _vector(a, name: str, shape: tuple, dims: tuple) -> np.ndarray:
    a = np.asarray(a)
    if a.shape != shape:
        raise ValueError(f"result.{name} has shape {a.shape}, expected {shape}")
    check_finite(a, f"result.{name}", ("component",) + tuple(dims))
    return a


def _attrs(units, long_name, key: str = "", model: str | None = None, **kw) -> dict:
    """The attributes of a variable: ``long_name`` (at most 80 characters; a longer text
    becomes the ``description`` under a short name, :func:`~shellfriction.results.cf.cf_name`),
    ``units`` and ``kw``."""
    d = {}
    if long_name:
        d["long_name"], desc = cf_name(key, long_name, model)
        if desc:
            d["description"] = desc
    if units:
        d["units"] = units
    d.update(kw)
    return d


def _array_variable(key_path: str, a: np.ndarray, dims: tuple, meta,
                    model: str | None = None) -> tuple:
    """(dims, data, attrs) of a contact/body array, recording its place in the Result."""
    check_finite(a, key_path.replace("/", "."), dims)
    units, long_name = meta if meta else (None, f"{key_path.replace('/', ' ')} (no "
                                          "description recorded)")
    attrs = _attrs(units, long_name, key_path.rpartition("/")[2], model,
                   **{KEY_ATTR: key_path})
    if a.dtype == bool:
        attrs[DTYPE_ATTR] = "bool"
        a = a.astype(np.int8)
    return dims, a, attrs


def _attr_value(val):
    """A scalar as a netCDF attribute value (bool -> int8), or None if it is not a scalar."""
    if isinstance(val, np.generic):
        val = val.item()
    if isinstance(val, bool):
        return np.int8(val)
    if isinstance(val, (int, float, str)):
        return val
    return None


def _face_dims_of(key: str, shape: tuple, sizes: dict, dim: int,
                  extra: dict | None = None) -> tuple | None:
    """The netCDF dimensions of an array of ``shape`` on the contact face (``sizes``: the face
    dimensions and their lengths, in order; ``extra``: a further trailing dimension, e.g.
    {"x3_body": Nb}), or None if it lives on none of them. A 1D array of a 3D face goes on x1 or
    x2 by its key (x1, x2) or else by its length (x2 first)."""
    extra = extra or {}
    fd = tuple(sizes)
    full = fd + tuple(extra)
    if shape == tuple(sizes[d] for d in fd):
        return fd
    if extra and shape == tuple((sizes | extra)[d] for d in full):
        return full
    if dim == 3 and len(shape) == 1:
        if key in sizes and shape == (sizes[key],):
            return (key,)
        for d in ("x2", "x1"):
            if shape == (sizes[d],):
                return (d,)
    return None


def _contact_variables(result, sizes: dict, dv: dict) -> dict:
    dim = result.dim
    meta = contact_meta(result.model, dim)
    other = {}
    for key, val in (result.contact or {}).items():
        a = np.asarray(val)
        dims = _face_dims_of(key, a.shape, sizes, dim) if a.dtype.kind in "biuf" else None
        if dims is None:
            other[key] = val
            continue
        dims, data, attrs = _array_variable(f"contact/{key}", a, dims, meta.get(key),
                                            str(result.model))
        if key == "state":
            if data.dtype != np.int8:
                attrs.setdefault(DTYPE_ATTR, str(data.dtype))
                data = data.astype(np.int8)
            meanings = STATE_MEANINGS.get(str(result.model), STATE_MEANINGS["shell"])
            attrs["flag_values"] = np.arange(len(meanings.split()), dtype=np.int8)
            attrs["flag_meanings"] = meanings
        elif key in BOOL_FLAGS and a.dtype == bool:
            attrs["flag_values"] = np.array([0, 1], dtype=np.int8)
            attrs["flag_meanings"] = BOOL_FLAGS[key]
        dv[f"contact_{key}"] = (dims, data, attrs)
    return other


def _body_variables(result, sizes: dict, coords: dict, dv: dict) -> dict:
    """The overlying body (Model B) on (x2, x3_body) or (x1, x2, x3_body)."""
    dim = result.dim
    body = dict(result.body)
    xb = np.asarray(body.pop("x3"), dtype=float)
    check_finite(xb, "body.x3")
    Nb = len(xb)
    gb = grid_dims(dim, "x3_body")
    where = "curve" if dim == 2 else "surface"
    coords["x3_body"] = ("x3_body", xb, _attrs("m", "normal coordinate x3 in the overlying "
                                               f"body (x3 = 0 on the contact {where})",
                                               **{KEY_ATTR: "body/x3"}))
    names = field_variables(dim, "body")
    shape = (dim,) + tuple(sizes.values()) + (Nb,)
    other = {}
    for key, val in body.items():
        a = np.asarray(val) if not callable(val) else None
        if a is None or a.dtype.kind not in "biuf":
            other[key] = val
            continue
        if a.shape == shape:
            check_finite(a, f"body.{key}", ("component",) + gb)
            comps = names.get(key) or tuple(
                (f"body_{key}_{c}", None, f"component {c} of body array {key!r} (no "
                 "description recorded)") for c in range(dim))
            for c, (vname, unit, ln) in enumerate(comps):
                var = (gb, a[c], _attrs(unit, ln, **{KEY_ATTR: f"body/{key}/{c}"}))
                (coords if key == "X" else dv)[vname] = var
            continue
        dims = _face_dims_of(key, a.shape, sizes, dim, {"x3_body": Nb})
        if dims is None:
            other[key] = val
        else:
            dv[f"body_{key}"] = _array_variable(f"body/{key}", a, dims,
                                                 body_meta(dim).get(key))
    return other


def _global_attrs(result, prov: dict) -> dict:
    version = prov.get("version") or prov_lib.package_version()
    now = prov_lib.utc_now()
    model = str(result.model)
    what = {"shell": "Model A: Koiter shell on a curvilinear elastic foundation, displacement "
                     "friction cone (Hypothesis 1)",
            "two-body": "Model B: elastic body on a curvilinear elastic foundation, "
                        "regularised two-body Coulomb law (Kikuchi-Oden)"}.get(model, model)
    attrs = {
        "Conventions": CONVENTIONS,
        "title": f"shellfriction result, {what}",
        "source": f"shellfriction {version}",
        "history": f"{now} written by shellfriction {version} (shellfriction.results.files)",
        "references": REFERENCES,
        "comment": comment(result.dim),
        "date_created": now,
        "model": model,
        "shellfriction_version": version,
        "shellfriction_format": np.int32(LAYOUT_VERSION[result.dim]),
    }
    params = dict(result.parameters or {})
    units = parameter_units(params)
    attrs["parameters"] = _dumps_at(params, "parameters")        # once, exactly (JSON)
    attrs["parameter_units"] = _dumps_at(units, "parameter_units")
    attrs["solver"] = _dumps_at(result.solver.to_dict(), "solver")
    attrs["extra"] = _dumps_at(result.extra or {}, "extra")
    attrs["warnings"] = _dumps_at(list(result.warnings), "warnings")
    attrs["provenance"] = _dumps_at(prov, "provenance")
    for key, val in prov.items():
        items = val.items() if isinstance(val, dict) else ((None, val),)
        for sub, x in items:               # one level: provenance_solver_method, ...
            v = _attr_value(x)
            if v is not None:
                attrs[f"provenance_{key}" + (f"_{sub}" if sub is not None else "")] = v
    return attrs


def _dumps_at(obj, where: str) -> str:
    """Standard JSON of ``obj``; a non-finite number is refused naming ``where.<key path>``."""
    return json.dumps(to_jsonable(obj, where=where), allow_nan=False)


def _coordinate(a, name: str) -> np.ndarray:
    a = np.asarray(a, dtype=float)
    if a.ndim != 1:
        raise ValueError(f"result.{name} has shape {a.shape}, expected one dimension")
    check_finite(a, f"result.{name}")
    return a


def dataset_spec(result, *, provenance: dict | None = None) -> tuple:
    """The dataset of :func:`to_dataset` as plain data, without xarray: ``(coords, data_vars,
    attrs)``, each variable ``name: (dims, ndarray, attrs)`` in the order written, the global
    attributes a dict; checked as :func:`to_dataset` (NonFiniteError)."""
    dim = result.dim
    axes = {"x1": result.x1, "x2": result.x2, "x3": result.x3} if dim == 3 else \
        {"x2": result.x2, "x3": result.x3}
    axes = {k: _coordinate(v, k) for k, v in axes.items()}
    g = grid_dims(dim)
    shape = tuple(len(axes[d]) for d in g)
    cmeta = coordinate_meta(dim)
    coords = {d: (d, axes[d], _attrs(*cmeta[d], key=d)) for d in g}
    dv = {}
    for key, comps in field_variables(dim).items():
        val = getattr(result, key)
        if val is None and key == "u_bonded":
            continue
        a = _vector(val, key, (dim,) + shape, g)
        for c, (name, unit, ln) in enumerate(comps):
            (coords if key == "X" else dv)[name] = (g, a[c], _attrs(unit, ln))

    sizes = {d: len(axes[d]) for d in face_dims(dim)}
    other_contact = _contact_variables(result, sizes, dv)
    other_body = _body_variables(result, sizes, coords, dv) if result.body is not None else {}
    if provenance is None:
        provenance = prov_lib.for_result(result, {"linear_solver": linear_solver_name(result)})
    attrs = _global_attrs(result, provenance)
    if other_body:
        attrs["body_other"] = _dumps_at(other_body, "body")
    if other_contact:
        attrs["contact_other"] = _dumps_at(other_contact, "contact")
    as_tuple = {k: ((v[0],) if isinstance(v[0], str) else tuple(v[0]), np.asarray(v[1]), v[2])
                for k, v in coords.items()}
    return as_tuple, {k: (tuple(v[0]), np.asarray(v[1]), v[2]) for k, v in dv.items()}, attrs


def to_dataset(result, *, provenance: dict | None = None):
    """The result as an ``xarray.Dataset`` (CF-1.10; see the module docstring).

    Plane (``result.x1 is None``): dimensions ``x2`` (N2), ``x3`` (N3); coordinates x2 (rad),
    x3 (m) and the node positions y, z (m) on (x2, x3); variables u2 (rad), u3 (m), U_y, U_z
    (m), bonded_u2, bonded_u3 if ``u_bonded``. 3D: dimensions ``x1`` (N1), ``x2``, ``x3``;
    coordinates x1 (m), x2, x3 and x, y, z (m) on (x1, x2, x3); variables u1 (m), u2, u3, U_x,
    U_y, U_z, bonded_u1, bonded_u2, bonded_u3. Every contact array as ``contact_<key>`` on the
    contact face, (x2) or (x1, x2) (3D: x1 on x1, x2 on x2; ``contact_state`` int8 with
    flag_values / flag_meanings: Model A "bonded limiting apex", Model B "stick
    slip"); for Model B the body's components v2, v3 (3D: v1 first), body_U_y, body_U_z (3D:
    body_U_x first) and positions body_y, body_z (body_x) on the grid dimensions with
    ``x3_body`` for x3, and its other arrays as ``body_<key>``. ``provenance`` defaults to
    :func:`shellfriction.results.provenance.for_result` at the time of the call.
    """
    return dataset_from_spec(dataset_spec(result, provenance=provenance))


def dataset_from_spec(spec: tuple):
    """The xarray Dataset of a :func:`dataset_spec`."""
    xr = require_xarray()
    coords, dv, attrs = spec

    # every variable as a numpy-backed xarray.Variable built on xarray's fast path: its
    # general path probes each array for a dask array, which imports dask.array (0.3 s) in
    # an environment that has dask
    def var(dims, data, var_attrs):
        return xr.Variable(dims, data, var_attrs, fastpath=True)

    return xr.Dataset(data_vars={k: var(*v) for k, v in dv.items()},
                      coords={k: var(*v) for k, v in coords.items()}, attrs=attrs)
