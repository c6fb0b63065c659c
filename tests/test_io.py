"""netCDF / VTK / JSON output of results (shellfriction.io)."""

import base64
import copy
import json
import os
import stat
import sys
import xml.etree.ElementTree as ET
from types import SimpleNamespace

import numpy as np
import pytest

from shellfriction import io, shell_model
from shellfriction.geometry import Ellipse, FoundationChart
from shellfriction.results import SolverInfo

xr = pytest.importorskip("xarray")

CASE = dict(a=2., b=2., L=1., E_bar=1000., nu_bar=.25, E=8000., nu=.25, h=.125, nu_F=1.,
            tau_0=1., tau_max=1., f0_3=0., N2=41, N3=11)


def _engines():
    out = []
    for eng, mods in (("h5netcdf", ("h5netcdf", "h5py")), ("netcdf4", ("netCDF4",))):
        try:
            for m in mods:
                __import__(m)
        except ImportError:
            continue
        out.append(eng)
    return out


ENGINES = _engines()


def make_shell_result():
    case = SimpleNamespace(**CASE)
    case.chart = lambda: FoundationChart(Ellipse(case.a, case.b), case.L)
    return shell_model.solve(case), case


def make_two_body(res, case, n3b=5):
    """A fake Model B result: Model A's fields plus an overlying-body dict."""
    b = copy.deepcopy(res)
    b.model = "two-body"
    b.u_bonded = None
    x3b = np.linspace(0.0, case.h, n3b)
    X2, X3 = np.meshgrid(b.x2, x3b, indexing="ij")
    Xb = case.chart().X(X2, X3)
    top = res.u[:, :, -1:]
    v = np.repeat(top, n3b, axis=2) * np.array([1.1, 1.0])[:, None, None] \
        + 1e-6 * X3[None] * np.array([1.0, -2.0])[:, None, None]
    b.body = dict(x3=x3b, v=v, X=Xb, U_cart=0.5 * v + 1e-7, slip=res.contact["gap"] * 0.3)
    c = b.contact
    c.pop("multiplier")
    c["traction"] = c.pop("traction_T")
    c["pressure"] = c.pop("traction_N")
    return b


@pytest.fixture(scope="module")
def shell():
    return make_shell_result()[0]


@pytest.fixture(scope="module")
def two_body():
    res, case = make_shell_result()
    return make_two_body(res, case)


def json_params(res):
    return {k: v for k, v in res.parameters.items() if not callable(v)}


def assert_same_arrays(a, b):
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape and a.dtype == b.dtype, (a.shape, b.shape, a.dtype, b.dtype)
    assert np.array_equal(a, b)


def assert_results_equal(r, res):
    assert r.model == res.model
    assert r.parameters == json_params(res)
    for name in ("x2", "x3", "u", "X", "U_cart"):
        assert_same_arrays(getattr(r, name), getattr(res, name))
    if res.u_bonded is None:
        assert r.u_bonded is None
    else:
        assert_same_arrays(r.u_bonded, res.u_bonded)
    assert set(r.contact) == set(res.contact)
    for k in res.contact:
        assert_same_arrays(r.contact[k], res.contact[k])
    assert r.contact["state"].dtype == np.int8
    if res.body is None:
        assert r.body is None
    else:
        assert set(r.body) == set(res.body)
        for k in res.body:
            assert_same_arrays(r.body[k], res.body[k])
    assert isinstance(r.solver, SolverInfo)
    assert r.solver == res.solver
    assert r.extra == res.extra
    assert r.summary() == json.loads(json.dumps(res.summary(), default=str)) | {
        "parameters": json_params(res)}


# ------------------------------------------------------------------------------- netCDF
@pytest.mark.parametrize("engine", ENGINES)
def test_netcdf_round_trip_shell(shell, tmp_path, engine):
    p = io.write_netcdf(shell, tmp_path / "r.nc", engine=engine)
    assert p == tmp_path / "r.nc" and p.is_file()
    assert not list(tmp_path.glob("*.part"))
    assert_results_equal(io.read_netcdf(p, engine=engine), shell)


def test_netcdf_round_trip_default_engine(shell, two_body, tmp_path):
    for res in (shell, two_body):
        p = io.write_netcdf(res, tmp_path / f"{res.model}.nc")
        assert_results_equal(io.read_netcdf(p), res)


def test_dataset_layout(shell, two_body):
    ds = io.to_dataset(shell)
    assert dict(ds.sizes) == {"x2": 41, "x3": 11}
    assert ds["u2"].attrs["units"] == "rad" and ds["u3"].attrs["units"] == "m"
    assert ds["U_y"].attrs["units"] == "m" and "long_name" in ds["U_z"].attrs
    assert {"y", "z"} <= set(ds.coords) and ds["y"].dims == ("x2", "x3")
    assert {"bonded_u2", "bonded_u3", "contact_multiplier", "contact_traction_T"} <= set(ds)
    st = ds["contact_state"]
    assert st.dtype == np.int8 and st.dims == ("x2",)
    assert list(st.attrs["flag_values"]) == [0, 1]
    assert st.attrs["flag_meanings"] == "bonded limiting_equilibrium"
    a = ds.attrs
    assert a["model"] == "shell" and a["Conventions"] == "CF-1.8"
    assert a["shellfriction_version"] and "date_created" in a
    assert json.loads(a["parameters"]) == json_params(shell)
    assert a["param_E_bar"] == 1000.0 and a["param_N2"] == 41
    assert "param_chart" not in a
    assert json.loads(a["solver"])["status"] == shell.solver.status
    assert json.loads(a["extra"]) == shell.extra

    db = io.to_dataset(two_body)
    assert dict(db.sizes) == {"x2": 41, "x3": 11, "x3_body": 5}
    for name in ("v2", "v3", "body_U_y", "body_U_z"):
        assert db[name].dims == ("x2", "x3_body")
    assert {"body_y", "body_z"} <= set(db.coords)
    assert db["body_slip"].dims == ("x2",)
    assert {"contact_traction", "contact_pressure"} <= set(db)
    assert "bonded_u2" not in db and "contact_multiplier" not in db


def test_generic_contact_and_body_entries(shell, tmp_path):
    res = copy.deepcopy(shell)
    res.contact["flag"] = np.arange(res.N2) % 3 == 0           # bool array
    res.contact["count"] = 7                                   # not an (N2,) array
    res.u_bonded = None
    res.parameters = json_params(res) | {"flag": True, "points": [[0.0, 1.0, 2.0]]}
    r = io.read_netcdf(io.write_netcdf(res, tmp_path / "g.nc"))
    assert_same_arrays(r.contact["flag"], res.contact["flag"])
    assert r.contact["count"] == 7 and r.u_bonded is None and r.body is None
    assert r.parameters == res.parameters


def test_failure_mid_write_leaves_nothing(shell, tmp_path, monkeypatch):
    def boom(self, path, *a, **kw):
        with open(path, "wb") as f:
            f.write(b"CDF partial")
        raise OSError("disk full")

    monkeypatch.setattr(xr.Dataset, "to_netcdf", boom)
    final = tmp_path / "r.nc"
    with pytest.raises(OSError, match="disk full"):
        io.write_netcdf(shell, final)
    assert not final.exists()
    assert list(tmp_path.iterdir()) == []

    final.write_bytes(b"old complete file")                    # an existing file survives
    with pytest.raises(OSError):
        io.write_netcdf(shell, final)
    assert final.read_bytes() == b"old complete file"
    assert [p.name for p in tmp_path.iterdir()] == ["r.nc"]


def test_missing_xarray_is_actionable(shell, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "xarray", None)
    with pytest.raises(ImportError, match=r"shellfriction\[io\]"):
        io.write_netcdf(shell, tmp_path / "r.nc")
    assert list(tmp_path.iterdir()) == []


def test_read_rejects_foreign_dataset(tmp_path):
    p = tmp_path / "other.nc"
    xr.Dataset({"a": ("x", np.arange(3.0))}).to_netcdf(p, engine=io.netcdf_engine())
    with pytest.raises(ValueError, match="not a shellfriction result"):
        io.read_netcdf(p)


# ------------------------------------------------------------------------- atomic helpers
def test_atomic_path_success_and_failure(tmp_path):
    target = tmp_path / "t.csv"
    with io.atomic_path(target) as tmp:
        assert tmp.parent == tmp_path and tmp.name.endswith(".part") and tmp.exists()
        tmp.write_text("a,b\n")
        assert not target.exists()
    assert target.read_text() == "a,b\n"
    assert not list(tmp_path.glob("*.part"))
    mode = stat.S_IMODE(target.stat().st_mode)
    umask = os.umask(0)
    os.umask(umask)
    assert mode == 0o666 & ~umask

    with pytest.raises(RuntimeError):
        with io.atomic_path(target) as tmp:
            tmp.write_text("half")
            raise RuntimeError("writer failed")
    assert target.read_text() == "a,b\n"
    assert [p.name for p in tmp_path.iterdir()] == ["t.csv"]


def test_atomic_write_text_and_json(tmp_path):
    p = io.atomic_write_text(tmp_path / "x.txt", "héllo\n")
    assert p.read_text(encoding="utf-8") == "héllo\n"
    q = io.write_json(tmp_path / "x.json", {"a": np.float64(np.nan), "b": np.int64(3),
                                            "c": (1, 2), "f": lambda: 0})
    assert json.loads(q.read_text()) == {"a": None, "b": 3, "c": [1, 2]}
    assert sorted(x.name for x in tmp_path.iterdir()) == ["x.json", "x.txt"]


# ------------------------------------------------------------------------------------ VTK
def _read_vtk_xml(path):
    """Independent little reader: {name: array} of the point data, and the points."""
    root = ET.parse(path).getroot()
    assert root.tag == "VTKFile"
    header = {"UInt64": "<u8", "UInt32": "<u4"}[root.get("header_type", "UInt32")]
    types = {"Float64": "<f8", "Int64": "<i8", "UInt8": "u1"}

    def decode(el):
        n = int(el.get("NumberOfComponents", "1"))
        if el.get("format") == "ascii":
            a = np.array(el.text.split(), dtype=types[el.get("type")])
        else:
            raw = base64.b64decode(el.text.strip())
            hs = np.dtype(header).itemsize
            nbytes = int(np.frombuffer(raw[:hs], header)[0])
            a = np.frombuffer(raw[hs:hs + nbytes], types[el.get("type")])
        return a.reshape(-1, n) if n > 1 else a

    piece = root.find(f"{root.get('type')}/Piece")
    pdata = {el.get("Name"): decode(el) for el in piece.find("PointData")}
    pts = decode(piece.find("Points/DataArray"))
    return root, piece, pts, pdata


def _expected_points(X):
    return np.column_stack([X[0].T.ravel(), X[1].T.ravel(), np.zeros(X[0].size)])


@pytest.mark.parametrize("binary", [True, False])
def test_vts_parses_back(shell, tmp_path, binary):
    paths = io.write_vts(shell, tmp_path / "f.vts", binary=binary)
    assert paths == [tmp_path / "f.vts"]
    root, piece, pts, pd = _read_vtk_xml(paths[0])
    assert root.get("type") == "StructuredGrid"
    assert piece.get("Extent") == "0 40 0 10 0 0"
    assert np.array_equal(pts, _expected_points(shell.X))
    assert np.array_equal(pd["u2"], shell.u[0].T.ravel())
    assert np.array_equal(pd["u3"], shell.u[1].T.ravel())
    assert np.array_equal(pd["bonded_u3"], shell.u_bonded[1].T.ravel())
    disp = pd["displacement"]
    assert disp.shape == (41 * 11, 3) and not disp[:, 2].any()
    assert np.array_equal(disp[:, :2], np.column_stack([shell.U_cart[0].T.ravel(),
                                                        shell.U_cart[1].T.ravel()]))
    assert piece.find("PointData").get("Vectors") == "displacement"
    assert not list(tmp_path.glob("*.part"))


def test_vts_body_for_model_b(two_body, tmp_path):
    paths = io.write_vts(two_body, tmp_path / "m.vts")
    assert paths == [tmp_path / "m.vts", tmp_path / "m_body.vts"]
    _, piece, pts, pd = _read_vtk_xml(paths[1])
    assert piece.get("Extent") == "0 40 0 4 0 0"
    assert np.array_equal(pts, _expected_points(two_body.body["X"]))
    assert np.array_equal(pd["v2"], two_body.body["v"][0].T.ravel())
    assert np.array_equal(pd["displacement"][:, 1], two_body.body["U_cart"][1].T.ravel())


def test_vtk_against_meshio(two_body, tmp_path):
    """meshio reads no .vts, so check the shared encoder through the .vtu twin: meshio's
    independent decoder must give the .vts points and point data."""
    meshio = pytest.importorskip("meshio")
    for binary in (True, False):
        vts = io.write_vts(two_body, tmp_path / f"a{binary}.vts", binary=binary)
        vtu = io.write_vtu(two_body, tmp_path / f"a{binary}.vtu", binary=binary)
        for s, u in zip(vts, vtu):
            _, _, pts, pd = _read_vtk_xml(s)
            m = meshio.read(u)
            assert np.array_equal(m.points, pts)
            assert set(m.point_data) == set(pd)
            for k in pd:
                assert np.array_equal(np.asarray(m.point_data[k]).reshape(pd[k].shape), pd[k])
            quads = m.cells_dict["quad"]
            n2 = two_body.N2
            assert quads.shape == ((n2 - 1) * (pts.shape[0] // n2 - 1), 4)
            assert list(quads[0]) == [0, 1, n2 + 1, n2]


# ------------------------------------------------------------------------------- bundle
def test_write_result(shell, two_body, tmp_path):
    out = tmp_path / "new" / "dir"
    paths = io.write_result(shell, out)
    assert set(paths) == {"netcdf", "vts", "json"}
    assert paths["netcdf"] == out / "shell.nc" and paths["vts"] == out / "shell.vts"
    summary = json.loads(paths["json"].read_text())
    expected = shell.summary()
    expected["parameters"] = json_params(shell)
    assert summary == json.loads(json.dumps(expected))
    paths_b = io.write_result(two_body, out, stem="caseB")
    assert paths_b["vts_body"] == out / "caseB_body.vts"
    assert all(p.is_file() for p in paths_b.values())
    assert not list(out.glob("*.part"))
    assert_results_equal(io.read_netcdf(paths_b["netcdf"]), two_body)
