"""Files of a :class:`~shellfriction.results.Result`: netCDF, VTK and JSON, all written atomically.

* :func:`to_dataset` / :func:`from_dataset` map a result to a CF-1.8 ``xarray.Dataset`` and
  back; :func:`write_netcdf` / :func:`read_netcdf` store it (engine h5netcdf when h5netcdf and
  h5py are importable, else netCDF4). The round trip is exact: the same float64 arrays, the
  parameters dict, the :class:`SolverInfo`, the contact dict (state as int8), the body dict and
  ``u_bonded``.
* :func:`write_vts` writes the foundation (and for Model B the overlying body, ``*_body.vts``)
  as a VTK XML StructuredGrid on the physical cross-section, for ParaView: points (y, z, 0),
  point data u2, u3, x2, x3 (and bonded_u2, bonded_u3) and the 3-vector ``displacement``
  (U_y, U_z, 0), ready for *Warp By Vector*. :func:`write_vtu` writes the same grid as an
  UnstructuredGrid of quads (readable by meshio as well as ParaView). Plain numpy + xml: no vtk
  dependency.
* :func:`write_result` writes ``<stem>.nc``, ``<stem>.vts`` (``<stem>_body.vts``) and the JSON
  summary ``<stem>.json`` into a directory.
* :func:`atomic_path`, :func:`atomic_write_text`, :func:`atomic_write_bytes` and
  :func:`write_json` are the atomic-write helpers for every other output (CSV, PNG, ...): the
  final name either does not change or holds the complete new file, never a partial one.

xarray (and h5netcdf or netCDF4) are the optional extra ``shellfriction[io]``; they are imported
only when a netCDF function is called. The VTK and JSON writers need numpy only.

JSON conventions (the ``parameters``, ``solver`` and ``extra`` attributes and the summary file):
numpy scalars and arrays become Python numbers and lists, tuples become lists, callables (e.g. a
``chart`` factory on an ad-hoc case object) are omitted, and any other object is stored as its
``repr``. Hence parameters made of JSON types (as ``Case.to_dict()`` returns) round-trip exactly.
"""

from __future__ import annotations

import base64
import contextlib
import dataclasses
import datetime
import json
import math
import os
import stat
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Iterator

import numpy as np

from .results import Result, SolverInfo

__all__ = [
    "FORMAT_VERSION", "atomic_path", "atomic_write_bytes", "atomic_write_text", "write_json",
    "package_version", "netcdf_engine", "to_dataset", "from_dataset", "write_netcdf",
    "read_netcdf", "write_vts", "write_vtu", "write_result",
]

#: version of the netCDF layout written by :func:`to_dataset` (global attr ``shellfriction_format``)
FORMAT_VERSION = 1

_KEY_ATTR = "shellfriction_key"        # variable attr: where the variable goes in the Result
_DTYPE_ATTR = "shellfriction_dtype"    # variable attr: original dtype when stored differently
_STATE_MEANINGS = "bonded limiting_equilibrium"

# units and long names of the known contact / body arrays (unknown keys get none)
_CONTACT_META = {
    "x2": ("rad", "angular coordinate x2 = theta of the contact node"),
    "u2": ("rad", "contravariant tangential displacement u^2 on the contact curve"),
    "u3": ("m", "normal displacement u^3 on the contact curve"),
    "state": (None, "contact state (0 bonded, 1 limiting equilibrium)"),
    "gap": ("m", "friction function (Model A: 2 nu_F u^3 + phi |u^2|; Model B: relative slip)"),
    "multiplier": (None, "Lagrange multiplier of the friction constraints (sum of both branches)"),
    "traction_T": ("N m-2", "tangential reaction of the friction set per unit arc length"),
    "traction_N": ("N m-2", "normal reaction of the friction set per unit arc length"),
    "traction": ("N m-2", "interface shear stress"),
    "pressure": ("N m-2", "interface pressure -T^3_3"),
}
_BODY_META = {"slip": ("m", "relative slip on the interface")}


# ================================================================================ atomic writes
def _read_umask() -> int:
    try:  # Linux: read it without changing it
        with open("/proc/self/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)   # portable fallback (momentarily changes the process umask)
    os.umask(mask)
    return mask


_UMASK = _read_umask()


def _final_mode(path: Path) -> int:
    """Permissions for a new file at ``path``: those of the file it replaces, else 0o666 & ~umask
    (what ``open(path, "w")`` would give; NamedTemporaryFile creates 0o600)."""
    try:
        return stat.S_IMODE(os.stat(path).st_mode)
    except OSError:
        return 0o666 & ~_UMASK


def _fsync_dir(directory: Path) -> None:
    if os.name != "posix":
        return
    with contextlib.suppress(OSError):
        fd = os.open(directory, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


@contextlib.contextmanager
def atomic_path(path, *, mode: int | None = None) -> Iterator[Path]:
    """Context manager for writing ``path`` atomically with any writer that takes a file name.

    Yields the path of an empty temporary file ``.<name>.<random>.part`` in the same directory
    (created with ``tempfile.NamedTemporaryFile(dir=..., delete=False, suffix=".part")``). When the
    block exits normally the temporary file is fsync'ed, given the permissions of the file it
    replaces (or the umask default; ``mode`` overrides) and renamed onto ``path`` with
    :func:`os.replace` (atomic on POSIX and Windows); the directory is then fsync'ed. If the block
    raises (including KeyboardInterrupt), the temporary file is removed, ``path`` is untouched
    and the exception propagates. The parent directory must exist.

    The writer must be told the format explicitly if it guesses it from the suffix (the temporary
    name ends in ``.part``), e.g. ``fig.savefig(tmp, format="png")``::

        with atomic_path("out/table.csv") as tmp:
            np.savetxt(tmp, data, delimiter=",")
    """
    path = Path(path)
    tf = tempfile.NamedTemporaryFile(dir=path.parent, prefix=f".{path.name}.", suffix=".part",
                                     delete=False)
    tmp = Path(tf.name)
    tf.close()
    try:
        yield tmp
        with open(tmp, "ab") as f:        # writable handle: fsync works on every platform
            os.fsync(f.fileno())
        os.chmod(tmp, _final_mode(path) if mode is None else mode)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
    _fsync_dir(path.parent)


def atomic_write_bytes(path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (see :func:`atomic_path`); returns the Path."""
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            f.write(data)
    return Path(path)


def atomic_write_text(path, text: str, encoding: str = "utf-8") -> Path:
    """Write ``text`` to ``path`` atomically (see :func:`atomic_path`); returns the Path.

    Newlines are written as given (no platform translation)."""
    return atomic_write_bytes(path, text.encode(encoding))


# ========================================================================================= JSON
def _to_jsonable(obj, strict: bool = False):
    """Recursively convert to JSON types (see the module docstring). ``strict``: NaN/inf -> None
    (standard JSON); otherwise they are kept (Python's json reads them back)."""
    if isinstance(obj, dict):
        return {str(k): _to_jsonable(v, strict) for k, v in obj.items() if not callable(v)}
    if isinstance(obj, (list, tuple)):
        return [_to_jsonable(v, strict) for v in obj if not callable(v)]
    if isinstance(obj, np.ndarray):
        return _to_jsonable(obj.tolist(), strict)
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, bool) or obj is None or isinstance(obj, (str, int)):
        return obj
    if isinstance(obj, float):
        return None if strict and not math.isfinite(obj) else float(obj)
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return _to_jsonable(dataclasses.asdict(obj), strict)
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    if isinstance(obj, (set, frozenset)):
        return _to_jsonable(sorted(obj, key=repr), strict)
    return repr(obj)


def _dumps(obj, **kw) -> str:
    return json.dumps(_to_jsonable(obj), allow_nan=True, **kw)


def write_json(path, obj, *, indent: int = 2) -> Path:
    """Write ``obj`` as standard JSON (NaN/inf as null, numpy types converted, callables
    omitted) to ``path`` atomically; returns the Path."""
    text = json.dumps(_to_jsonable(obj, strict=True), indent=indent, allow_nan=False)
    return atomic_write_text(path, text + "\n")


# ===================================================================================== netCDF
def package_version() -> str:
    """The installed shellfriction version, or "unknown"."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("shellfriction")
    except PackageNotFoundError:
        return "unknown"


def _xarray():
    try:
        import xarray as xr
    except ImportError as exc:
        raise ImportError("netCDF output needs xarray and h5netcdf (or netCDF4): "
                          "install shellfriction[io]  (pip install 'shellfriction[io]')") from exc
    return xr


def netcdf_engine() -> str:
    """The xarray engine used for netCDF files: "h5netcdf" if h5netcdf and h5py are importable,
    else "netcdf4"; ImportError (naming the extra) if neither is."""
    _xarray()
    try:
        import h5netcdf  # noqa: F401
        import h5py  # noqa: F401
        return "h5netcdf"
    except ImportError:
        pass
    try:
        import netCDF4  # noqa: F401
        return "netcdf4"
    except ImportError as exc:
        raise ImportError("netCDF output needs h5netcdf (with h5py) or netCDF4: "
                          "install shellfriction[io]  (pip install 'shellfriction[io]')") from exc


def _vector(a, name: str, shape: tuple) -> np.ndarray:
    a = np.asarray(a)
    if a.shape != shape:
        raise ValueError(f"result.{name} has shape {a.shape}, expected {shape}")
    return a


def _attrs(units, long_name, **kw) -> dict:
    d = {}
    if long_name:
        d["long_name"] = long_name
    if units:
        d["units"] = units
    d.update(kw)
    return d


def _array_variable(key_path: str, a: np.ndarray, dims: tuple, meta) -> tuple:
    """(dims, data, attrs) of a contact/body array, recording its place in the Result."""
    units, long_name = meta if meta else (None, None)
    attrs = _attrs(units, long_name, **{_KEY_ATTR: key_path})
    if a.dtype == bool:
        attrs[_DTYPE_ATTR] = "bool"
        a = a.astype(np.int8)
    return dims, a, attrs


def to_dataset(result: Result):
    """The result as an ``xarray.Dataset`` (CF-1.8).

    Dimensions ``x2`` (N2), ``x3`` (N3) and, for Model B, ``x3_body`` (N3b). Coordinates x2
    (rad), x3 (m) and the physical node positions y, z (m) as 2D coordinates on (x2, x3) (and
    body_y, body_z on (x2, x3_body)), so xarray / ParaView can plot on the cross-section.
    Variables: u2 (rad), u3 (m), U_y, U_z (m); bonded_u2, bonded_u3 if ``u_bonded``; every
    (N2,) contact array as ``contact_<key>`` on x2 (``contact_state`` int8 with flag_values /
    flag_meanings); for Model B v2, v3, body_U_y, body_U_z on (x2, x3_body) and the other body
    arrays as ``body_<key>``. Global attributes: model, shellfriction_version,
    shellfriction_format, Conventions, date_created, history, and the JSON strings parameters,
    solver, extra (plus ``param_<key>`` for every scalar parameter).
    """
    xr = _xarray()
    x2 = np.asarray(result.x2, dtype=float)
    x3 = np.asarray(result.x3, dtype=float)
    N2, N3 = len(x2), len(x3)
    g = ("x2", "x3")
    u = _vector(result.u, "u", (2, N2, N3))
    X = _vector(result.X, "X", (2, N2, N3))
    U = _vector(result.U_cart, "U_cart", (2, N2, N3))

    coords = {
        "x2": ("x2", x2, _attrs("rad", "angular coordinate x2 = theta along the contact curve")),
        "x3": ("x3", x3, _attrs("m", "normal coordinate x3 (distance along the outward normal "
                                "of the contact curve; x3 = 0 on the contact curve)")),
        "y": (g, X[0], _attrs("m", "horizontal position y of the node")),
        "z": (g, X[1], _attrs("m", "vertical position z of the node")),
    }
    dv = {
        "u2": (g, u[0], _attrs("rad", "contravariant tangential displacement u^2 of the "
                               "foundation")),
        "u3": (g, u[1], _attrs("m", "normal displacement u^3 of the foundation")),
        "U_y": (g, U[0], _attrs("m", "Cartesian displacement U_y of the foundation")),
        "U_z": (g, U[1], _attrs("m", "Cartesian displacement U_z of the foundation")),
    }
    if result.u_bonded is not None:
        ub = _vector(result.u_bonded, "u_bonded", (2, N2, N3))
        dv["bonded_u2"] = (g, ub[0], _attrs("rad", "u^2 of the bonded (unconstrained) solution"))
        dv["bonded_u3"] = (g, ub[1], _attrs("m", "u^3 of the bonded (unconstrained) solution"))

    other_contact = {}
    for key, val in (result.contact or {}).items():
        a = np.asarray(val)
        if a.shape != (N2,) or a.dtype.kind not in "biuf":
            other_contact[key] = val
            continue
        name = f"contact_{key}"
        dims, data, attrs = _array_variable(f"contact/{key}", a, ("x2",), _CONTACT_META.get(key))
        if key == "state":
            if data.dtype != np.int8:
                attrs.setdefault(_DTYPE_ATTR, str(data.dtype))
                data = data.astype(np.int8)
            attrs.pop("units", None)
            attrs["flag_values"] = np.array([0, 1], dtype=np.int8)
            attrs["flag_meanings"] = _STATE_MEANINGS
        dv[name] = (dims, data, attrs)

    attrs = {
        "title": f"shellfriction result, model {result.model!r}",
        "model": str(result.model),
        "shellfriction_version": package_version(),
        "shellfriction_format": np.int32(FORMAT_VERSION),
        "Conventions": "CF-1.8",
    }
    now = datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
    attrs["date_created"] = now
    attrs["history"] = f"{now} created by shellfriction {attrs['shellfriction_version']}"

    if result.body is not None:
        body = dict(result.body)
        xb = np.asarray(body.pop("x3"), dtype=float)
        Nb = len(xb)
        gb = ("x2", "x3_body")
        coords["x3_body"] = ("x3_body", xb, _attrs("m", "normal coordinate x3 in the overlying "
                                                   "body (x3 = 0 on the contact curve)",
                                                   **{_KEY_ATTR: "body/x3"}))
        names = {"v": (("v2", "rad", "contravariant tangential displacement v^2 of the body"),
                       ("v3", "m", "normal displacement v^3 of the body")),
                 "X": (("body_y", "m", "horizontal position y of the body node"),
                       ("body_z", "m", "vertical position z of the body node")),
                 "U_cart": (("body_U_y", "m", "Cartesian displacement U_y of the body"),
                            ("body_U_z", "m", "Cartesian displacement U_z of the body"))}
        other_body = {}
        for key, val in body.items():
            a = np.asarray(val) if not callable(val) else None
            if a is None or a.dtype.kind not in "biuf":
                other_body[key] = val
            elif a.shape == (2, N2, Nb):
                comps = names.get(key) or ((f"body_{key}_0", None, None),
                                           (f"body_{key}_1", None, None))
                for c, (vname, unit, ln) in enumerate(comps):
                    var = (gb, a[c], _attrs(unit, ln, **{_KEY_ATTR: f"body/{key}/{c}"}))
                    (coords if key == "X" else dv)[vname] = var
            elif a.shape in ((N2,), (N2, Nb)):
                dims = ("x2",) if a.ndim == 1 else gb
                dv[f"body_{key}"] = _array_variable(f"body/{key}", a, dims, _BODY_META.get(key))
            else:
                other_body[key] = val
        if other_body:
            attrs["body_other"] = _dumps(other_body)
    if other_contact:
        attrs["contact_other"] = _dumps(other_contact)

    params = dict(result.parameters or {})
    attrs["parameters"] = _dumps(params)
    for key, val in params.items():
        if isinstance(val, np.generic):
            val = val.item()
        if isinstance(val, bool):
            attrs[f"param_{key}"] = np.int8(val)
        elif isinstance(val, (int, float, str)):
            attrs[f"param_{key}"] = val
    solver = result.solver
    sd = solver.to_dict() if hasattr(solver, "to_dict") else _to_jsonable(solver)
    attrs["solver"] = _dumps(sd)
    attrs["extra"] = _dumps(result.extra or {})
    return xr.Dataset(data_vars=dv, coords=coords, attrs=attrs)


def _restore(var) -> np.ndarray:
    a = np.array(var.values)
    dt = var.attrs.get(_DTYPE_ATTR)
    return a.astype(dt) if dt else a


def from_dataset(ds) -> Result:
    """Rebuild the :class:`Result` from a dataset made by :func:`to_dataset` (the inverse)."""
    a = ds.attrs
    if "model" not in a or "parameters" not in a or "u2" not in ds:
        raise ValueError("not a shellfriction result dataset (missing the 'model' / "
                         "'parameters' attributes or the u2 variable)")
    fmt = int(a.get("shellfriction_format", FORMAT_VERSION))
    if fmt > FORMAT_VERSION:
        raise ValueError(f"result file format {fmt} is newer than this shellfriction "
                         f"(reads <= {FORMAT_VERSION}): upgrade shellfriction")

    def grid_var(name, dims=("x2", "x3")):
        return np.array(ds[name].transpose(*dims).values)

    def pair(n0, n1, dims=("x2", "x3")):
        return np.stack([grid_var(n0, dims), grid_var(n1, dims)])

    contact = {}
    body = {}
    for name, var in ds.variables.items():
        key = var.attrs.get(_KEY_ATTR)
        if not key:
            continue
        part, _, rest = str(key).partition("/")
        if part == "contact":
            contact[rest] = _restore(var)
        elif part == "body":
            k, _, comp = rest.partition("/")
            if comp:
                body.setdefault(k, [None, None])[int(comp)] = \
                    _restore(var.transpose("x2", "x3_body"))
            elif var.ndim == 2:
                body[k] = _restore(var.transpose("x2", "x3_body"))
            else:
                body[k] = _restore(var)
    for k, v in body.items():
        if isinstance(v, list):
            body[k] = np.stack(v)
    if "contact_other" in a:
        contact.update(json.loads(a["contact_other"]))
    if "body_other" in a:
        body.update(json.loads(a["body_other"]))

    sd = json.loads(a["solver"]) if "solver" in a else {"status": "unknown"}
    fields = {f.name for f in dataclasses.fields(SolverInfo)}
    solver = SolverInfo(**{k: v for k, v in sd.items() if k in fields})
    return Result(
        model=str(a["model"]),
        parameters=json.loads(a["parameters"]),
        x2=np.array(ds["x2"].values), x3=np.array(ds["x3"].values),
        u=pair("u2", "u3"), X=pair("y", "z"), U_cart=pair("U_y", "U_z"),
        contact=contact, solver=solver,
        u_bonded=pair("bonded_u2", "bonded_u3") if "bonded_u2" in ds else None,
        body=body or None,
        extra=json.loads(a["extra"]) if "extra" in a else {},
    )


def write_netcdf(result: Result, path, *, engine: str | None = None) -> Path:
    """Write the result to the netCDF-4 file ``path`` atomically (temporary ``.part`` file in
    the same directory, fsync, :func:`os.replace`; nothing is left behind on failure).
    ``engine`` defaults to :func:`netcdf_engine`. No fill values are written. Returns the Path."""
    ds = to_dataset(result)
    engine = engine or netcdf_engine()
    encoding = {name: {"_FillValue": None} for name in ds.variables}
    with atomic_path(path) as tmp:
        ds.to_netcdf(tmp, engine=engine, format="NETCDF4", encoding=encoding)
    return Path(path)


def read_netcdf(path, *, engine: str | None = None) -> Result:
    """Read a file written by :func:`write_netcdf` back into an equal :class:`Result`."""
    xr = _xarray()
    engine = engine or netcdf_engine()
    with xr.open_dataset(path, engine=engine, mask_and_scale=False, decode_times=False) as ds:
        ds.load()
        return from_dataset(ds)


# ======================================================================================== VTK
def _vtk_order(f: np.ndarray) -> np.ndarray:
    """(N2, N3) nodal array -> flat VTK point order (x2 index fastest)."""
    return np.ascontiguousarray(np.asarray(f, dtype=np.float64).T).ravel()


def _data_array(parent, name: str | None, a: np.ndarray, ncomp: int, binary: bool, vtk_type: str):
    el = ET.SubElement(parent, "DataArray", type=vtk_type)
    if name:
        el.set("Name", name)
    if ncomp != 1:
        el.set("NumberOfComponents", str(ncomp))
    if binary:
        np_type = {"Float64": "<f8", "Int64": "<i8", "UInt8": "u1"}[vtk_type]
        data = np.ascontiguousarray(a, dtype=np_type).tobytes()
        header = np.array([len(data)], dtype="<u8").tobytes()
        el.set("format", "binary")
        el.text = base64.b64encode(header + data).decode("ascii")
    else:
        el.set("format", "ascii")
        flat = np.asarray(a).ravel()
        if vtk_type == "Float64":
            el.text = " ".join(repr(float(v)) for v in flat)
        else:
            el.text = " ".join(str(int(v)) for v in flat)
    if vtk_type == "Float64" and a.size:
        if ncomp == 1:
            lo, hi = np.nanmin(a), np.nanmax(a)
        else:
            mag = np.linalg.norm(np.asarray(a).reshape(-1, ncomp), axis=1)
            lo, hi = np.nanmin(mag), np.nanmax(mag)
        if np.isfinite(lo) and np.isfinite(hi):
            el.set("RangeMin", repr(float(lo)))
            el.set("RangeMax", repr(float(hi)))
    return el


def _grids(result: Result) -> list[tuple[str, dict]]:
    """[(part, dict(X, U, x2, x3, scalars))] for the foundation and (Model B) the body."""
    N2, N3 = result.N2, result.N3
    X2, X3 = np.meshgrid(np.asarray(result.x2, float), np.asarray(result.x3, float),
                         indexing="ij")
    u = _vector(result.u, "u", (2, N2, N3))
    scal = {"u2": u[0], "u3": u[1], "x2": X2, "x3": X3}
    if result.u_bonded is not None:
        ub = _vector(result.u_bonded, "u_bonded", (2, N2, N3))
        scal.update(bonded_u2=ub[0], bonded_u3=ub[1])
    out = [("foundation", dict(X=_vector(result.X, "X", (2, N2, N3)),
                               U=_vector(result.U_cart, "U_cart", (2, N2, N3)), scalars=scal))]
    if result.body is not None:
        b = result.body
        xb = np.asarray(b["x3"], float)
        shape = (2, N2, len(xb))
        v = _vector(b["v"], "body['v']", shape)
        B2, B3 = np.meshgrid(np.asarray(result.x2, float), xb, indexing="ij")
        out.append(("body", dict(X=_vector(b["X"], "body['X']", shape),
                                 U=_vector(b["U_cart"], "body['U_cart']", shape),
                                 scalars={"v2": v[0], "v3": v[1], "x2": B2, "x3": B3})))
    return out


def _points(X) -> np.ndarray:
    n2, n3 = X.shape[1:]
    P = np.zeros((n3, n2, 3))
    P[..., 0] = X[0].T
    P[..., 1] = X[1].T
    return P.reshape(-1, 3)


def _vtk_file(kind: str, **attrs) -> ET.Element:
    return ET.Element("VTKFile", type=kind, version="1.0", byte_order="LittleEndian",
                      header_type="UInt64", **attrs)


def _point_data(piece, g, binary):
    first = "v3" if "v3" in g["scalars"] else "u3"
    pd = ET.SubElement(piece, "PointData", Scalars=first, Vectors="displacement")
    for name, f in g["scalars"].items():
        _data_array(pd, name, _vtk_order(f), 1, binary, "Float64")
    D = np.zeros((g["U"].shape[2], g["U"].shape[1], 3))
    D[..., 0] = g["U"][0].T
    D[..., 1] = g["U"][1].T
    _data_array(pd, "displacement", D.reshape(-1), 3, binary, "Float64")
    return pd


def _serialise(root) -> bytes:
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="utf-8", xml_declaration=True) + b"\n"


def _structured_xml(g: dict, binary: bool) -> bytes:
    n2, n3 = g["X"].shape[1:]
    ext = f"0 {n2 - 1} 0 {n3 - 1} 0 0"
    root = _vtk_file("StructuredGrid")
    sg = ET.SubElement(root, "StructuredGrid", WholeExtent=ext)
    piece = ET.SubElement(sg, "Piece", Extent=ext)
    _point_data(piece, g, binary)
    ET.SubElement(piece, "CellData")
    pts = ET.SubElement(piece, "Points")
    _data_array(pts, "Points", _points(g["X"]).reshape(-1), 3, binary, "Float64")
    return _serialise(root)


def _unstructured_xml(g: dict, binary: bool) -> bytes:
    n2, n3 = g["X"].shape[1:]
    i, j = np.meshgrid(np.arange(n2 - 1), np.arange(n3 - 1), indexing="ij")
    p = (j * n2 + i).ravel()
    conn = np.stack([p, p + 1, p + 1 + n2, p + n2], axis=1)   # VTK_QUAD, counter-clockwise
    ncell = conn.shape[0]
    root = _vtk_file("UnstructuredGrid")
    ug = ET.SubElement(root, "UnstructuredGrid")
    piece = ET.SubElement(ug, "Piece", NumberOfPoints=str(n2 * n3), NumberOfCells=str(ncell))
    _point_data(piece, g, binary)
    ET.SubElement(piece, "CellData")
    pts = ET.SubElement(piece, "Points")
    _data_array(pts, "Points", _points(g["X"]).reshape(-1), 3, binary, "Float64")
    cells = ET.SubElement(piece, "Cells")
    _data_array(cells, "connectivity", conn.ravel(), 1, binary, "Int64")
    _data_array(cells, "offsets", 4 * np.arange(1, ncell + 1), 1, binary, "Int64")
    _data_array(cells, "types", np.full(ncell, 9), 1, binary, "UInt8")
    return _serialise(root)


def _body_path(path: Path) -> Path:
    return path.with_name(f"{path.stem}_body{path.suffix}")


def _write_vtk(result, path, binary, make) -> list[Path]:
    path = Path(path)
    out = []
    for part, g in _grids(result):
        p = path if part == "foundation" else _body_path(path)
        out.append(atomic_write_bytes(p, make(g, binary)))
    return out


def write_vts(result: Result, path, *, binary: bool = True) -> list[Path]:
    """Write the foundation as a VTK XML StructuredGrid (``.vts``) on the physical
    cross-section, atomically; for Model B also the overlying body as ``<stem>_body.vts``.

    Points are (y, z, 0) in m, x² varying fastest (extent ``0 N2-1 0 N3-1 0 0``). Point data
    (Float64): u2 (rad), u3 (m), x2 (rad), x3 (m), bonded_u2 / bonded_u3 if ``u_bonded``
    (body: v2, v3, x2, x3) and the vector ``displacement`` = (U_y, U_z, 0) in m for ParaView's
    *Warp By Vector*. ``binary=True`` (default): inline base64 with a UInt64 byte-count header,
    little endian; ``binary=False``: ASCII (full float precision). Returns the written paths,
    foundation first.
    """
    return _write_vtk(result, path, binary, _structured_xml)


def write_vtu(result: Result, path, *, binary: bool = True) -> list[Path]:
    """Like :func:`write_vts` but as an UnstructuredGrid of VTK_QUAD cells (``.vtu``, body as
    ``<stem>_body.vtu``): the same points (same order) and point data. Readable by meshio
    (``meshio.read``) for conversion to other mesh formats, and by ParaView."""
    return _write_vtk(result, path, binary, _unstructured_xml)


# ===================================================================================== bundle
def write_result(result: Result, outdir, stem: str | None = None) -> dict[str, Path]:
    """Write ``<stem>.nc``, ``<stem>.vts`` (``<stem>_body.vts`` for Model B) and the JSON
    summary ``<stem>.json`` (``result.summary()``) into ``outdir`` (created if needed), each
    atomically. ``stem`` defaults to ``result.model``. Returns
    ``{"netcdf": ..., "vts": ..., ["vts_body": ...,] "json": ...}``.
    """
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    stem = stem or str(result.model)
    paths = {"netcdf": write_netcdf(result, outdir / f"{stem}.nc")}
    vts = write_vts(result, outdir / f"{stem}.vts")
    paths["vts"] = vts[0]
    if len(vts) > 1:
        paths["vts_body"] = vts[1]
    paths["json"] = write_json(outdir / f"{stem}.json", result.summary())
    return paths

