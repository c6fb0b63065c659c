"""VTK XML files of a :class:`~shellfriction.results.Result` for ParaView (numpy + xml only).

* :func:`write_vts`: the foundation (and for Model B the overlying body, ``<stem>_body.vts``) as
  a StructuredGrid on the physical cross-section: points (y, z, 0) in m, point data u2 (rad),
  u3 (m), x2 (rad), x3 (m) (bonded_u2, bonded_u3 if ``u_bonded``; body: v2, v3, x2, x3) and the
  3-vector ``displacement`` (U_y, U_z, 0) in m for *Warp By Vector*.
* :func:`write_vtu`: the same grid as an UnstructuredGrid of VTK_QUAD cells, same points (same
  order) and point data.
* :func:`write_contact_curve`: the contact curve x3 = 0 as one polyline, ``.vtp`` (PolyData) or
  ``.vtu`` (VTK_LINE cells): points (y, z, 0), point data every contact array of the model
  (Model A: x2, u2, u3, state, gap, multiplier, traction_T, traction_N; Model B: x2, u2, u3, v2,
  v3, state, gap, traction, pressure, multiplier, friction_force, tension; units as in
  :data:`shellfriction.cf_metadata.CONTACT_META`), the vector ``displacement`` of the foundation's
  top row and, for Model B, ``body_displacement`` of the body's bottom row. ``state`` (0/1, see
  ``contact_state`` in the netCDF file) and ``tension`` are Int32, everything else Float64.

Readers: ParaView/VTK read all three kinds. meshio (5.x) reads only UnstructuredGrid (``.vtu``):
it refuses ``.vts`` and ``.vtp`` ("Expected type UnstructuredGrid"), which is why every grid
and the contact curve also have a ``.vtu`` twin with identical points and point data. Any XML
parser reads all of them: ``binary=True`` (default) stores each array inline as base64 of a
UInt64 byte count followed by the little-endian values; ``binary=False`` stores ASCII with full
float precision. No NaN or infinity is written (:class:`~shellfriction.json_io.NonFiniteError`
naming the array and index).
"""

from __future__ import annotations

import base64
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from .atomic import atomic_write_bytes, wrap_os_error
from .json_io import check_finite
from .results import Result

__all__ = ["write_vts", "write_vtu", "write_contact_curve", "grid_files", "contact_curve_xml",
           "body_path"]

_NP_TYPE = {"Float64": "<f8", "Int64": "<i8", "Int32": "<i4", "UInt8": "u1"}


def _vtk_order(f: np.ndarray) -> np.ndarray:
    """(N2, N3) nodal array -> flat VTK point order (x2 index fastest)."""
    return np.ascontiguousarray(np.asarray(f, dtype=np.float64).T).ravel()


def _data_array(parent, name: str | None, a: np.ndarray, ncomp: int, binary: bool, vtk_type: str):
    a = np.asarray(a)
    if vtk_type == "Float64":
        check_finite(a, f"VTK array {name}")
    el = ET.SubElement(parent, "DataArray", type=vtk_type)
    if name:
        el.set("Name", name)
    if ncomp != 1:
        el.set("NumberOfComponents", str(ncomp))
    if binary:
        data = np.ascontiguousarray(a, dtype=_NP_TYPE[vtk_type]).tobytes()
        header = np.array([len(data)], dtype="<u8").tobytes()
        el.set("format", "binary")
        el.text = base64.b64encode(header + data).decode("ascii")
    else:
        el.set("format", "ascii")
        flat = a.ravel()
        if vtk_type == "Float64":
            el.text = " ".join(repr(float(v)) for v in flat)
        else:
            el.text = " ".join(str(int(v)) for v in flat)
    if a.size:
        if ncomp == 1:
            lo, hi = np.min(a), np.max(a)
        else:
            mag = np.linalg.norm(a.reshape(-1, ncomp).astype(float), axis=1)
            lo, hi = np.min(mag), np.max(mag)
        text = (lambda v: repr(float(v))) if vtk_type == "Float64" or ncomp != 1 else \
            (lambda v: str(int(v)))
        el.set("RangeMin", text(lo))
        el.set("RangeMax", text(hi))
    return el


def _shape(a, name: str, shape: tuple) -> np.ndarray:
    a = np.asarray(a)
    if a.shape != shape:
        raise ValueError(f"result.{name} has shape {a.shape}, expected {shape}")
    return a


def _grids(result: Result) -> list[tuple[str, dict]]:
    """[(part, dict(X, U, scalars))] for the foundation and (Model B) the body."""
    N2, N3 = result.N2, result.N3
    X2, X3 = np.meshgrid(np.asarray(result.x2, float), np.asarray(result.x3, float),
                         indexing="ij")
    u = _shape(result.u, "u", (2, N2, N3))
    scal = {"u2": u[0], "u3": u[1], "x2": X2, "x3": X3}
    if result.u_bonded is not None:
        ub = _shape(result.u_bonded, "u_bonded", (2, N2, N3))
        scal.update(bonded_u2=ub[0], bonded_u3=ub[1])
    out = [("foundation", dict(X=_shape(result.X, "X", (2, N2, N3)),
                               U=_shape(result.U_cart, "U_cart", (2, N2, N3)), scalars=scal))]
    if result.body is not None:
        b = result.body
        xb = np.asarray(b["x3"], float)
        shape = (2, N2, len(xb))
        v = _shape(b["v"], "body['v']", shape)
        B2, B3 = np.meshgrid(np.asarray(result.x2, float), xb, indexing="ij")
        out.append(("body", dict(X=_shape(b["X"], "body['X']", shape),
                                 U=_shape(b["U_cart"], "body['U_cart']", shape),
                                 scalars={"v2": v[0], "v3": v[1], "x2": B2, "x3": B3})))
    return out


def _points(X) -> np.ndarray:
    """(2, n2, n3) positions -> (n2 * n3, 3) points (y, z, 0), x2 index fastest."""
    n2, n3 = X.shape[1:]
    P = np.zeros((n3, n2, 3))
    P[..., 0] = X[0].T
    P[..., 1] = X[1].T
    return P.reshape(-1, 3)


def _vtk_file(kind: str) -> ET.Element:
    return ET.Element("VTKFile", type=kind, version="1.0", byte_order="LittleEndian",
                      header_type="UInt64")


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


def _cells(parent, conn: np.ndarray, nodes_per_cell: int, vtk_cell: int, binary: bool) -> None:
    ncell = conn.shape[0]
    cells = ET.SubElement(parent, "Cells")
    _data_array(cells, "connectivity", conn.ravel(), 1, binary, "Int64")
    _data_array(cells, "offsets", nodes_per_cell * np.arange(1, ncell + 1), 1, binary, "Int64")
    _data_array(cells, "types", np.full(ncell, vtk_cell), 1, binary, "UInt8")


def _unstructured_xml(g: dict, binary: bool) -> bytes:
    n2, n3 = g["X"].shape[1:]
    i, j = np.meshgrid(np.arange(n2 - 1), np.arange(n3 - 1), indexing="ij")
    p = (j * n2 + i).ravel()
    conn = np.stack([p, p + 1, p + 1 + n2, p + n2], axis=1)   # VTK_QUAD, counter-clockwise
    root = _vtk_file("UnstructuredGrid")
    ug = ET.SubElement(root, "UnstructuredGrid")
    piece = ET.SubElement(ug, "Piece", NumberOfPoints=str(n2 * n3),
                          NumberOfCells=str(conn.shape[0]))
    _point_data(piece, g, binary)
    ET.SubElement(piece, "CellData")
    pts = ET.SubElement(piece, "Points")
    _data_array(pts, "Points", _points(g["X"]).reshape(-1), 3, binary, "Float64")
    _cells(piece, conn, 4, 9, binary)
    return _serialise(root)


def body_path(path: Path) -> Path:
    """``<stem>_body<suffix>`` beside ``path``: the overlying body's grid file (Model B)."""
    path = Path(path)
    return path.with_name(f"{path.stem}_body{path.suffix}")


def grid_files(result: Result, name: str, *, binary: bool = True,
               kind: str = "vts") -> list[tuple[str, bytes]]:
    """``[(file name, bytes)]`` of the grid files: ``name`` for the foundation and
    ``<stem>_body<suffix>`` for Model B's body; ``kind`` "vts" or "vtu"."""
    make = {"vts": _structured_xml, "vtu": _unstructured_xml}[kind]
    out = []
    for part, g in _grids(result):
        n = name if part == "foundation" else body_path(Path(name)).name
        out.append((n, make(g, binary)))
    return out


def _write(result, path, binary, kind) -> list[Path]:
    path = Path(path)
    out = []
    for n, data in grid_files(result, path.name, binary=binary, kind=kind):
        p = path.with_name(n)
        try:
            out.append(atomic_write_bytes(p, data))
        except OSError as exc:
            raise wrap_os_error(exc, p) from None
    return out


def write_vts(result: Result, path, *, binary: bool = True) -> list[Path]:
    """Write the foundation as a VTK XML StructuredGrid (``.vts``) on the physical
    cross-section, atomically; for Model B also the overlying body as ``<stem>_body.vts``.

    Points are (y, z, 0) in m, x² varying fastest (extent ``0 N2-1 0 N3-1 0 0``). Point data
    (Float64): u2 (rad), u3 (m), x2 (rad), x3 (m), bonded_u2 / bonded_u3 if ``u_bonded``
    (body: v2, v3, x2, x3) and the vector ``displacement`` = (U_y, U_z, 0) in m for ParaView's
    *Warp By Vector*. meshio cannot read StructuredGrid files: use :func:`write_vtu` for meshio.
    Returns the written paths, foundation first.
    """
    return _write(result, path, binary, "vts")


def write_vtu(result: Result, path, *, binary: bool = True) -> list[Path]:
    """Like :func:`write_vts` but as an UnstructuredGrid of VTK_QUAD cells (``.vtu``, body as
    ``<stem>_body.vtu``): the same points (same order) and point data. Readable by meshio
    (``meshio.read``) for conversion to other mesh formats, and by ParaView."""
    return _write(result, path, binary, "vtu")


def _contact_point_data(result: Result) -> tuple[np.ndarray, list[tuple]]:
    """Points (N2, 3) of the contact curve and its arrays [(name, data, ncomp, vtk type)]."""
    N2, N3 = result.N2, result.N3
    X = _shape(result.X, "X", (2, N2, N3))
    U = _shape(result.U_cart, "U_cart", (2, N2, N3))
    pts = np.zeros((N2, 3))
    pts[:, 0], pts[:, 1] = X[0, :, -1], X[1, :, -1]      # x3 = 0 is the foundation's top row
    arrays = []
    for key, val in (result.contact or {}).items():
        a = np.asarray(val)
        if a.shape != (N2,) or a.dtype.kind not in "biuf":
            continue
        if a.dtype.kind in "biu":
            arrays.append((key, a.astype(np.int32), 1, "Int32"))
        else:
            arrays.append((key, a.astype(np.float64), 1, "Float64"))
    D = np.zeros((N2, 3))
    D[:, 0], D[:, 1] = U[0, :, -1], U[1, :, -1]
    arrays.append(("displacement", D.ravel(), 3, "Float64"))
    if result.body is not None and "U_cart" in result.body:
        Ub = np.asarray(result.body["U_cart"])
        if Ub.ndim == 3 and Ub.shape[:2] == (2, N2):
            Db = np.zeros((N2, 3))
            Db[:, 0], Db[:, 1] = Ub[0, :, 0], Ub[1, :, 0]  # the body's bottom row x3 = 0
            arrays.append(("body_displacement", Db.ravel(), 3, "Float64"))
    return pts, arrays


def contact_curve_xml(result: Result, *, binary: bool = True, kind: str = "vtp") -> bytes:
    """The contact curve as VTK XML bytes: ``kind`` "vtp" (PolyData, one polyline) or "vtu"
    (UnstructuredGrid of N2 - 1 VTK_LINE cells); see the module docstring."""
    if kind not in ("vtp", "vtu"):
        raise ValueError(f"contact curve kind must be 'vtp' or 'vtu', not {kind!r}")
    pts, arrays = _contact_point_data(result)
    n = len(pts)
    scalars = "state" if any(a[0] == "state" for a in arrays) else arrays[0][0]
    if kind == "vtp":
        root = _vtk_file("PolyData")
        top = ET.SubElement(root, "PolyData")
        piece = ET.SubElement(top, "Piece", NumberOfPoints=str(n), NumberOfVerts="0",
                              NumberOfLines="1", NumberOfStrips="0", NumberOfPolys="0")
    else:
        root = _vtk_file("UnstructuredGrid")
        top = ET.SubElement(root, "UnstructuredGrid")
        piece = ET.SubElement(top, "Piece", NumberOfPoints=str(n), NumberOfCells=str(n - 1))
    pd = ET.SubElement(piece, "PointData", Scalars=scalars, Vectors="displacement")
    for name, a, ncomp, vtk_type in arrays:
        _data_array(pd, name, a, ncomp, binary, vtk_type)
    ET.SubElement(piece, "CellData")
    pe = ET.SubElement(piece, "Points")
    _data_array(pe, "Points", pts.ravel(), 3, binary, "Float64")
    if kind == "vtp":
        lines = ET.SubElement(piece, "Lines")
        _data_array(lines, "connectivity", np.arange(n), 1, binary, "Int64")
        _data_array(lines, "offsets", np.array([n]), 1, binary, "Int64")
    else:
        k = np.arange(n - 1)
        _cells(piece, np.stack([k, k + 1], axis=1), 2, 3, binary)
    return _serialise(root)


def write_contact_curve(result: Result, path, *, binary: bool = True) -> Path:
    """Write the contact curve to ``path`` atomically: ``.vtp`` (PolyData polyline, for
    ParaView) or ``.vtu`` (line cells, for meshio and ParaView), chosen by the suffix; see the
    module docstring for the arrays. Returns the Path."""
    path = Path(path)
    kind = path.suffix.lower().lstrip(".")
    if kind not in ("vtp", "vtu"):
        raise ValueError(f"contact curve file {path} must end in .vtp or .vtu")
    data = contact_curve_xml(result, binary=binary, kind=kind)
    try:
        return atomic_write_bytes(path, data)
    except OSError as exc:
        raise wrap_os_error(exc, path) from None
