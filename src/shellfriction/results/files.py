"""Files of a :class:`~shellfriction.results.result.Result`: one result set, written all or nothing.

:func:`write_result` writes into a directory (created if needed), for a stem (default the
model name, ``shell`` or ``two-body``), the same names for plane and 3D results:

==========================  ============================================================
``<stem>.nc``               netCDF-4, CF-1.10 (:mod:`shellfriction.results.netcdf`): every field
                            and contact array with units and long_name, the parameters with
                            units, the solver record and the provenance; dimensions (x2, x3)
                            in the plane, (x1, x2, x3) in 3D
``<stem>.vts``              the foundation as a VTK StructuredGrid for ParaView
``<stem>_body.vts``         Model B: the overlying body
``<stem>_contact.vtp``      the contact face as VTK PolyData with every contact array
                            (state, displacements, tractions, multipliers, gap, area): a
                            polyline along the contact curve in the plane, quads on the
                            contact surface in 3D
``<stem>.json``             ``result.summary()`` plus ``"provenance"``
==========================  ============================================================

and with ``vtu=True`` the meshio-readable twins ``<stem>.vtu`` (``<stem>_body.vtu``) and
``<stem>_contact.vtu`` (:mod:`shellfriction.results.vtk`; quads / lines in the plane, hexahedra /
quads in 3D). ``also=`` adds files of the caller's (e.g.
the plots) to the same set. :func:`write_result_set` writes several results and JSON files as
one set (``compare``: both models and ``compare.json``).

Guarantees on disk (:func:`shellfriction.infra.atomic.staged_set`): everything is first computed in
memory and checked (no NaN or infinity anywhere:
:class:`~shellfriction.results.jsonio.NonFiniteError`, a :class:`~shellfriction.errors.SolverError`),
then written into a private staging directory inside the output directory, and only when every
file is complete are they moved to their final names. On any failure (full disk, a name blocked
by a directory or a read-only file, a failing writer) nothing new is left behind, the previous
complete set stays as it was, and the error is one :class:`~shellfriction.infra.atomic.OutputError`
line (an OSError and a ShellFrictionError) naming the path.

The single-file writers :func:`write_netcdf`, :func:`write_vts`, :func:`write_vtu`,
:func:`write_contact_curve`, :func:`write_json` and the helpers :func:`atomic_path`,
:func:`atomic_write_text`, :func:`atomic_write_bytes` are each atomic for their own file.
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable, Iterable, Mapping

from ..errors import ParameterError
from ..infra.atomic import (OutputError, atomic_path, atomic_write_bytes, atomic_write_text,
                            staged_files, staged_set, wrap_os_error)
from .dataset import linear_solver_name, to_dataset
from .jsonio import NonFiniteError, dumps, to_jsonable, write_json
from .netcdf import (FORMAT_VERSION, dataset_to_file, from_dataset, result_file,
                     netcdf_engine, read_netcdf, write_netcdf)
from .provenance import for_result, package_version
from .result import Result
from .vtk import contact_curve_xml, grid_files, write_contact_curve, write_vts, write_vtu

__all__ = [
    "FORMAT_VERSION", "OutputError", "NonFiniteError", "atomic_path",
    "atomic_write_bytes",
    "atomic_write_text", "write_json", "to_jsonable", "dumps", "package_version",
    "netcdf_engine", "to_dataset", "from_dataset", "write_netcdf", "read_netcdf", "write_vts",
    "write_vtu", "write_contact_curve", "write_result", "write_result_set", "result_files",
    "result_provenance", "FIGURE_KINDS", "FIGURE_SUFFIXES", "figure_stem", "owned_names",
]


def result_provenance(result: Result) -> dict:
    """The provenance stored with ``result`` in every file (see
    :func:`shellfriction.results.provenance.for_result`; linear solver: the package's default)."""
    return for_result(result, {"linear_solver": linear_solver_name(result)})


def _check_stem(stem) -> str:
    s = str(stem)
    if (not s or s in (".", "..") or s.startswith(".") or any(c in s for c in "/\\\0")
            or s != s.strip()):
        raise ParameterError("stem", stem, "a plain file name (no path separator, not empty, "
                             "not starting with '.')")
    return s


#: the figures of a result set, ``<stem>_<kind>.<suffix>``
#: (:func:`shellfriction.plotting.figures.plot_result` writes them)
FIGURE_KINDS = ("fields", "contact", "deformed", "loads")
FIGURE_SUFFIXES = ("png", "pdf")


def figure_stem(stem: str, kind: str) -> str:
    """The file name, without suffix, of figure ``kind`` (:data:`FIGURE_KINDS`) of the set
    ``stem``: ``<stem>_<kind>``.

    Parameters
    ----------
    stem : str
        A plain file name (a model name for the command line's sets).
    kind : str

    Returns
    -------
    str
        ParameterError for a stem that is not a plain name or an unknown kind.
    """
    if kind not in FIGURE_KINDS:
        raise ParameterError("kind", kind, "one of: " + ", ".join(FIGURE_KINDS))
    return f"{_check_stem(stem)}_{kind}"


def owned_names(stem: str) -> list[str]:
    """Every file name a result set of ``stem`` can hold: writing a set removes those of them it
    does not write, so that no file of an earlier result stays beside the new one (a 3D set's
    ``<stem>_deformed.png`` after a plane run, figures after a run without plots).

    Parameters
    ----------
    stem : str
        A plain file name.

    Returns
    -------
    list of str
        The result files with and without the body and the .vtu twins, and every figure
        (:data:`FIGURE_KINDS` x :data:`FIGURE_SUFFIXES`).
    """
    stem = _check_stem(stem)
    names = [f"{stem}{tail}" for tail in (".nc", ".vts", "_body.vts", "_contact.vtp", ".json",
                                          ".vtu", "_body.vtu", "_contact.vtu")]
    return names + [f"{figure_stem(stem, k)}.{x}" for k in FIGURE_KINDS for x in FIGURE_SUFFIXES]


def result_files(result: Result, stem: str | None = None, *, vtu: bool = False) -> dict:
    """``{key: file name}`` of the set :func:`write_result` writes (keys: netcdf, vts,
    [vts_body], vtp, json, and with ``vtu`` also vtu, [vtu_body], vtu_contact)."""
    stem = _check_stem(stem or result.model)
    names = {"netcdf": f"{stem}.nc", "vts": f"{stem}.vts"}
    if result.body is not None:
        names["vts_body"] = f"{stem}_body.vts"
    names["vtp"] = f"{stem}_contact.vtp"
    if vtu:
        names["vtu"] = f"{stem}.vtu"
        if result.body is not None:
            names["vtu_body"] = f"{stem}_body.vtu"
        names["vtu_contact"] = f"{stem}_contact.vtu"
    names["json"] = f"{stem}.json"
    return names


def _render(result: Result, stem: str, out_dir: Path, *, binary: bool,
            vtu: bool) -> tuple[dict, dict]:
    """Everything of one result in memory: ({key: name}, {name: bytes, or the Dataset when
    the netCDF engine cannot write to memory})."""
    names = result_files(result, stem, vtu=vtu)
    prov = result_provenance(result)
    try:
        nc = result_file(result, prov)      # in memory: HDF5 never meets a full disk
    except OSError as exc:
        raise wrap_os_error(exc, out_dir / names["netcdf"]) from None
    data = {names["netcdf"]: nc}
    for n, b in grid_files(result, names["vts"], binary=binary, kind="vts"):
        data[n] = b
    data[names["vtp"]] = contact_curve_xml(result, binary=binary, kind="vtp")
    if vtu:
        for n, b in grid_files(result, names["vtu"], binary=binary, kind="vtu"):
            data[n] = b
        data[names["vtu_contact"]] = contact_curve_xml(result, binary=binary, kind="vtu")
    summary = dict(result.summary())
    summary["provenance"] = prov
    try:
        data[names["json"]] = (dumps(summary, indent=2) + "\n").encode("utf-8")
    except NonFiniteError as exc:
        raise NonFiniteError(f"result {stem!r}: {exc}", exc.where, exc.value) from None
    return names, data


def _write_staged(stage: Path, final: Path, content) -> None:
    """Write one file of the set into the staging directory; errors name the final path."""
    try:
        if isinstance(content, (bytes, memoryview)):
            with open(stage, "wb") as f:
                f.write(content)
        else:
            dataset_to_file(content, stage)
    except OSError as exc:
        raise wrap_os_error(exc, final) from None


def write_result_set(results: Mapping[str, Result], out_dir, *,
                     json_files: Mapping[str, object] | None = None, binary: bool = True,
                     vtu: bool = False,
                     also: Callable[[Path], Iterable] | None = None) -> dict[str, Path]:
    """Write several results (``{stem: result}``) and JSON documents (``{file name: obj}``)
    into ``out_dir`` as one all-or-nothing set (see the module docstring).

    ``also(staging_dir)``: an optional writer of further files of the set (e.g. plots); every
    regular file it leaves in the staging directory (any depth) is moved into ``out_dir`` with
    the rest, and an exception it raises aborts the whole set. The files of each stem's earlier
    set that this one does not write (:func:`owned_names`) are removed with the commit.
    Returns ``{file name: final path}`` of every file written, in writing order."""
    out_dir = Path(out_dir)
    planned: dict[str, object] = {}
    for stem, res in results.items():
        _, data = _render(res, _check_stem(stem), out_dir, binary=binary, vtu=vtu)
        for n in data:
            if n in planned:
                raise ParameterError("stem", stem, "stems whose file names do not collide",
                                     f"{n} is written twice")
        planned.update(data)
    for name, obj in (json_files or {}).items():
        n = _check_stem(name)
        if n in planned:
            raise ParameterError("json_files", name, "names not used by the result files")
        try:
            planned[n] = (dumps(obj, indent=2) + "\n").encode("utf-8")
        except NonFiniteError as exc:
            raise NonFiniteError(f"cannot write {out_dir / n}: {exc}", exc.where,
                                 exc.value) from None
    owned = [n for stem in results for n in owned_names(stem)]
    with staged_set(out_dir, planned, owned=owned) as stage:
        for n, content in planned.items():
            _write_staged(stage / n, out_dir / n, content)
        if also is not None:
            also(stage)
        written = {n: out_dir / n for n in planned}
        for rel in staged_files(stage):
            written.setdefault(rel.as_posix(), out_dir / rel)
    return written


def write_result(result: Result, out_dir, stem: str | None = None, *, binary: bool = True,
                 vtu: bool = False,
                 also: Callable[[Path], Iterable] | None = None) -> dict[str, Path]:
    """Write the result set of ``result`` into ``out_dir`` all or nothing (see the module
    docstring).

    Parameters
    ----------
    result : Result
    out_dir : the directory (created if needed).
    stem : the file names' stem (default ``result.model``).
    binary : base64 (True) or ASCII VTK.
    vtu : also the meshio-readable .vtu twins.
    also : ``also(staging_dir)`` writes further files of the caller's into the same set.

    Returns
    -------
    dict
        ``{"netcdf", "vts", ["vts_body",] "vtp", "json"[, "vtu", ["vtu_body",]
        "vtu_contact"]: Path}`` and one entry per file ``also`` wrote (keyed by its relative
        name). Raises :class:`~shellfriction.infra.atomic.OutputError` (nothing new left
        behind) or :class:`~shellfriction.results.jsonio.NonFiniteError` (nothing written).
    """
    stem = _check_stem(stem or result.model)
    names = result_files(result, stem, vtu=vtu)
    written = write_result_set({stem: result}, out_dir, binary=binary, vtu=vtu, also=also)
    paths = {key: written[n] for key, n in names.items()}
    for n, p in written.items():
        if n not in names.values():
            paths[n] = p
    return paths

