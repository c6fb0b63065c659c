"""netCDF files of a :class:`~shellfriction.results.result.Result` (CF-1.10).

The file holds the result's xarray Dataset, :meth:`Result.to_xarray` (built by
:func:`shellfriction.results.dataset.to_dataset`, where the variables and attributes are
described): :func:`write_netcdf` writes that dataset, by h5netcdf directly where h5netcdf and
h5py are importable (:mod:`shellfriction.results.ncwrite`, the same file as xarray's, without
importing xarray or dask), else by xarray with netCDF4; :func:`read_netcdf` is its inverse
through xarray and :func:`from_dataset`. The round trip is exact: the same float64 arrays, the
parameters dict, the :class:`SolverInfo`, the contact dict (state as int8), the body dict,
``u_bonded`` and the provenance; a plane result keeps ``x1 = None``.

No NaN or infinity is ever written (:class:`~shellfriction.results.jsonio.NonFiniteError` before
anything is). xarray, h5netcdf and h5py (or netCDF4) are the optional extra
``shellfriction[io]``; they are imported only when a netCDF function is called.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import numpy as np

from ..errors import ParameterError
from ..infra.atomic import atomic_path, wrap_os_error
from .cf import (BODY_META, CONTACT_META, CONTACT_META_3D, STATE_MEANINGS, cf_units,
                 field_variables, parameter_units)
from . import ncwrite
from .dataset import (DTYPE_ATTR, KEY_ATTR, LAYOUT_VERSION, dataset_from_spec, dataset_spec,
                      linear_solver_name, require_xarray, to_dataset)
from .readback import (check_declared, check_key, check_model, check_parameters, check_solver,
                       check_values, json_attr)
from .result import Result

__all__ = ["FORMAT_VERSION", "LAYOUT_VERSION", "CONTACT_META", "CONTACT_META_3D", "BODY_META",
           "STATE_MEANINGS", "cf_units", "parameter_units", "netcdf_engine", "to_dataset",
           "from_dataset", "result_file", "dataset_to_file", "write_netcdf", "read_netcdf",
           "linear_solver_name"]

#: newest netCDF layout that :func:`from_dataset` reads (global attr ``shellfriction_format``;
#: the layout written per dimension is :data:`~shellfriction.results.dataset.LAYOUT_VERSION`)
FORMAT_VERSION = 2


def netcdf_engine() -> str:
    """The xarray engine used for netCDF files: "h5netcdf" if h5netcdf and h5py are importable,
    else "netcdf4"; ImportError (naming the extra) if neither is."""
    require_xarray()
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


_ORDER = ("x1", "x2", "x3", "x3_body")


def _restore(name: str, var, model: str | None = None) -> np.ndarray:
    """A variable's values with its dimensions in the Result's order (x1, x2, x3 / x3_body) and
    its original dtype, checked (:func:`~shellfriction.results.readback.check_values`)."""
    var = var.transpose(*[d for d in _ORDER if d in var.dims])
    a = np.array(var.values)
    dt = var.attrs.get(DTYPE_ATTR)
    if dt:
        if dt not in _DTYPES:
            raise ValueError(f"variable {name!r} has shellfriction_dtype = {str(dt)[:40]!r}, "
                             f"not one of: {', '.join(_DTYPES)}")
        a = a.astype(dt)
    return check_values(name, a, model)


#: the dtypes a variable may be restored to
_DTYPES = ("bool", "int8", "int16", "int32", "int64", "float32", "float64")


def from_dataset(ds) -> Result:
    """Rebuild the :class:`Result` from its dataset (:meth:`Result.to_xarray`, the inverse).

    Every attribute and variable is checked on the way (:mod:`shellfriction.results.readback`):
    the model is one of the models, the JSON attributes are of their types, the arrays finite
    and the contact states flag values of the model; ValueError (one line naming what is
    wrong) otherwise."""
    a = ds.attrs
    if "model" not in a or "parameters" not in a or "u2" not in ds:
        raise ValueError("not a shellfriction result dataset (missing the 'model' / "
                         "'parameters' attributes or the u2 variable)")
    try:
        fmt = int(a.get("shellfriction_format", FORMAT_VERSION))
    except (TypeError, ValueError, OverflowError):
        raise ValueError("attribute 'shellfriction_format' is not an integer") from None
    if fmt > FORMAT_VERSION:
        raise ValueError(f"result file format {fmt} is newer than this shellfriction "
                         f"(reads <= {FORMAT_VERSION}): upgrade shellfriction")
    model = check_model(a["model"])
    dim = 3 if "x1" in ds.dims else 2
    fields = {key: np.stack([_restore(name, ds[name]) for name, _, _ in comps])
              for key, comps in field_variables(dim).items() if comps[0][0] in ds.variables}
    missing = [k for k in ("u", "X", "U_cart") if k not in fields]
    if missing:
        raise ValueError(f"not a shellfriction result dataset (no {missing[0]} variables)")

    contact = {}
    body = {}
    for name, var in ds.variables.items():
        key = var.attrs.get(KEY_ATTR)
        if not key:
            continue
        part, rest = check_key(str(name), key)
        if part == "contact":
            contact[rest] = _restore(str(name), var, model)
        elif part == "body":
            k, _, comp = rest.partition("/")
            if comp:
                body.setdefault(k, {})[int(comp)] = _restore(str(name), var)
            else:
                body[k] = _restore(str(name), var)
    for k, v in body.items():
        if isinstance(v, dict):
            body[k] = np.stack([v[c] for c in sorted(v)])
    contact.update(json_attr(a, "contact_other", dict, {}))
    body.update(json_attr(a, "body_other", dict, {}))
    if "state" not in contact or "u2" not in contact or "x2" not in contact:
        raise ValueError("not a shellfriction result dataset (no contact_state, contact_u2 or "
                         "contact_x2 variable)")

    warn = json_attr(a, "warnings", list, [])
    if not all(isinstance(w, str) for w in warn):
        raise ValueError("attribute 'warnings' is not a JSON list of strings")
    return Result(
        model=model,
        parameters=check_parameters(json_attr(a, "parameters", dict, {})),
        x2=_restore("x2", ds["x2"]), x3=_restore("x3", ds["x3"]),
        u=fields["u"], X=fields["X"], U_cart=fields["U_cart"],
        contact=contact, solver=check_solver(json_attr(a, "solver", dict, {})),
        u_bonded=fields.get("u_bonded"),
        body=body or None,
        extra=json_attr(a, "extra", dict, {}),
        provenance=json_attr(a, "provenance", dict, {}),
        x1=_restore("x1", ds["x1"]) if dim == 3 else None,
        warnings=warn,
    )


_HDF5_ERRNO = re.compile(r"errno = (\d+), error message = '([^']*)'")


def _writer_failure(exc: Exception) -> OSError:
    """The OSError behind a failed netCDF write. HDF5 reports a failed write(2) (a full disk,
    a file size limit) as a RuntimeError or an OSError without errno, with the C errno and its
    message inside the text: recover them."""
    if isinstance(exc, OSError) and isinstance(exc.errno, int):
        return exc
    m = _HDF5_ERRNO.search(str(exc))
    if m:
        return OSError(int(m.group(1)), f"{m.group(2)} (reported by HDF5)")
    first = (str(exc).splitlines() or [""])[0].strip() or type(exc).__name__
    return OSError(None, f"the netCDF writer failed: {type(exc).__name__}: {first[:200]}")


def _quiet_hdf5(hook):
    """An unraisable-exception hook that drops h5py's complaints while it frees the handles of
    a file whose write failed (they repeat the error already raised) and passes on the rest."""
    def quiet(unraisable):
        where = f"{getattr(unraisable, 'object', '')!r} {unraisable.exc_value!r}"
        if "h5py" in where or "file write failed" in where:
            return
        hook(unraisable)
    return quiet


def _guarded(write) -> None:
    """Run a netCDF writer; any failure becomes an OSError (with errno where the library
    reports one), and the library's repeated complaints while it frees its handles are
    silenced."""
    hook = sys.unraisablehook
    sys.unraisablehook = _quiet_hdf5(hook)
    failure = None
    try:
        try:
            write()
        except Exception as exc:          # noqa: BLE001 - h5py raises RuntimeError on ENOSPC
            failure = _writer_failure(exc)
    finally:
        sys.unraisablehook = hook
    if failure is not None:
        raise failure


def result_file(result: Result, provenance: dict | None = None, engine: str | None = None):
    """The netCDF-4 file of ``result.to_xarray(provenance=provenance)``: its bytes, built in
    memory by h5netcdf directly (:mod:`shellfriction.results.ncwrite`) unless ``engine`` is
    "netcdf4" or h5netcdf is not installed; else the Dataset, for :func:`dataset_to_file`.

    Building the file in memory means that HDF5 never meets a full disk: a failed write(2)
    inside HDF5 can crash the process (seen with h5py 3 when the disk filled up in the middle
    of a variable), whereas the plain write of these bytes fails with a clean OSError. A
    failure of the library becomes an OSError (with errno where HDF5 reports one)."""
    spec = dataset_spec(result, provenance=provenance)
    if engine != "netcdf4" and ncwrite.available():
        out = []
        _guarded(lambda: out.append(ncwrite.spec_bytes(spec)))
        return out[0]
    return dataset_from_spec(spec)


def dataset_to_file(ds, path: Path, engine: str | None = None) -> None:
    """Write a result's dataset (:meth:`Result.to_xarray`) to ``path`` with xarray (not
    atomic: the caller's job); no fill values."""
    engine = engine or netcdf_engine()
    encoding = {name: {"_FillValue": None} for name in ds.variables}
    _guarded(lambda: ds.to_netcdf(path, engine=engine, format="NETCDF4", encoding=encoding))


def write_netcdf(result: Result, path, *, engine: str | None = None,
                 provenance: dict | None = None) -> Path:
    """Write ``result.to_xarray(provenance=provenance)`` to the netCDF-4 file ``path``
    atomically (temporary ``.part`` file in the same directory, fsync, :func:`os.replace`;
    nothing is left behind on failure). No fill values are written.

    Parameters
    ----------
    result : Result
    path : the file to write.
    engine : "h5netcdf" or "netcdf4" (default :func:`netcdf_engine`).
    provenance : as in :meth:`Result.to_xarray`.

    Returns
    -------
    Path
        ``path``. A non-finite value raises
        :class:`~shellfriction.results.jsonio.NonFiniteError` before anything is written; a
        failed write raises :class:`~shellfriction.infra.atomic.OutputError` naming ``path``.
    """
    path = Path(path)
    if engine not in (None, "h5netcdf", "netcdf4"):
        raise ParameterError("engine", engine, "'h5netcdf' or 'netcdf4'")
    try:
        content = result_file(result, provenance, engine)
        with atomic_path(path) as tmp:
            if isinstance(content, memoryview):
                with open(tmp, "wb") as f:
                    f.write(content)
            else:
                dataset_to_file(content, tmp, engine)
    except OSError as exc:
        raise wrap_os_error(exc, path) from None
    return path


def read_netcdf(path, *, engine: str | None = None, max_bytes: int | None = None) -> Result:
    """Read a file written by :func:`write_netcdf` back into an equal :class:`Result`.

    What the file declares is checked before any array is read
    (:func:`~shellfriction.results.readback.check_declared`: its dimensions and their lengths,
    and the declared arrays against the memory available), what it holds while it is read
    (:func:`from_dataset`).

    Parameters
    ----------
    path : the netCDF file.
    engine : "h5netcdf" or "netcdf4" (default :func:`netcdf_engine`).
    max_bytes : the memory reading may use (default: what this machine has available).

    Returns
    -------
    Result
        ValueError for a file that is not a shellfriction result, is of a newer format or holds
        a malformed attribute or value; ResourceError for a file that declares more than the
        memory available.
    """
    xr = require_xarray()
    engine = engine or netcdf_engine()
    with xr.open_dataset(path, engine=engine, mask_and_scale=False, decode_times=False,
                         decode_coords=False, decode_timedelta=False) as ds:
        check_declared(ds, max_bytes)
        ds.load()
        return from_dataset(ds)
