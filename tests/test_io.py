"""netCDF / VTK / JSON output of results (shellfriction.results.files and its modules atomic, json_io,
netcdf_io, vtk_io; provenance)."""

import base64
import copy
import datetime
import errno
import json
import os
import re
import shutil
import stat
import subprocess
import sys
import textwrap
import xml.etree.ElementTree as ET
from importlib.metadata import version as dist_version
from pathlib import Path

import numpy as np
import pytest

from shellfriction.infra import atomic
from shellfriction.config import case as config
from shellfriction.results import files as io, ncwrite, netcdf as netcdf_io, provenance
from shellfriction.models import model_a as shell_model
from shellfriction.models.model_b import solver as two_body
from shellfriction.errors import ParameterError, ShellFrictionError, SolverError
from shellfriction.results.result import SolverInfo

xr = pytest.importorskip("xarray")

CASE = dict(a=2., b=2., L=1., E_bar=1000., nu_bar=.25, E=8000., nu=.25, h=.125, nu_F=1.,
            tau_0=1., tau_max=1., f0_3=0., N2=41, N3=11)
ROOT = Path(__file__).resolve().parents[1]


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
    case = config.Case(**CASE)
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
def two_body_fake():
    res, case = make_shell_result()
    return make_two_body(res, case)


@pytest.fixture(scope="module")
def model_b():
    """A real Model B solve on a coarse grid."""
    return two_body.solve(config.Case(N2=41, N3=11, N3_body=5))


@pytest.fixture(scope="module")
def model_a():
    """A real Model A solve of a validated Case (parameters = Case.to_dict())."""
    return shell_model.solve(config.Case(N2=41, N3=11))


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
    if res.x1 is None:
        assert r.x1 is None and r.dim == 2
    else:
        assert_same_arrays(r.x1, res.x1)
        assert r.dim == 3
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
    assert r.extra == json.loads(json.dumps(res.extra))
    assert r.summary() == json.loads(json.dumps(res.summary(), default=str)) | {
        "parameters": json_params(res)}


def expected_variables(res) -> list:
    """Every netCDF variable a result must give (written out here, independently of the
    writer's tables): coordinates, field components, contact and body arrays."""
    if res.x1 is None:
        comps, cart, extra = ("2", "3"), ("y", "z"), ["x2", "x3"]
    else:
        comps, cart, extra = ("1", "2", "3"), ("x", "y", "z"), ["x1", "x2", "x3"]
    names = extra + list(cart) + [f"u{c}" for c in comps] + [f"U_{a}" for a in cart]
    if res.u_bonded is not None:
        names += [f"bonded_u{c}" for c in comps]
    names += [f"contact_{k}" for k, v in res.contact.items() if np.ndim(v) >= 1]
    if res.body is not None:
        names += ["x3_body"] + [f"v{c}" for c in comps] + [f"body_{a}" for a in cart]
        names += [f"body_U_{a}" for a in cart]
        names += [f"body_{k}" for k in res.body if k not in ("x3", "v", "X", "U_cart")]
    return names


def tree(d: Path) -> dict:
    """{relative path: bytes} of every file under d, and every directory as None."""
    out = {}
    for p in sorted(d.rglob("*")):
        out[p.relative_to(d).as_posix()] = None if p.is_dir() else p.read_bytes()
    return out


def one_line(exc) -> str:
    text = str(exc)
    assert text and "\n" not in text, repr(text)
    return text


# ====================================================================================== netCDF
@pytest.mark.parametrize("engine", ENGINES)
def test_netcdf_round_trip_shell(shell, tmp_path, engine):
    p = io.write_netcdf(shell, tmp_path / "r.nc", engine=engine)
    assert p == tmp_path / "r.nc" and p.is_file()
    assert not list(tmp_path.glob("*.part"))
    r = io.read_netcdf(p, engine=engine)
    assert_results_equal(r, shell)
    assert r.provenance["software"] == "shellfriction" and r.provenance["date"]


def test_netcdf_round_trip_through_xarrays_writer(shell, model_b, tmp_path, monkeypatch):
    # where h5netcdf cannot be used directly (only netCDF4 installed), the file goes through
    # xarray's writer: the same result comes back
    monkeypatch.setattr(ncwrite, "available", lambda: False)
    for i, res in enumerate((shell, model_b)):
        p = io.write_netcdf(res, tmp_path / f"{i}.nc")
        assert_results_equal(io.read_netcdf(p), res)
        out = io.write_result(res, tmp_path / f"set{i}")
        assert_results_equal(io.read_netcdf(out["netcdf"]), res)


def test_netcdf_round_trip_default_engine(shell, two_body_fake, model_a, model_b, tmp_path):
    for i, res in enumerate((shell, two_body_fake, model_a, model_b)):
        p = io.write_netcdf(res, tmp_path / f"{i}.nc")
        assert_results_equal(io.read_netcdf(p), res)


def test_dataset_layout(shell, two_body_fake):
    ds = io.to_dataset(shell)
    assert dict(ds.sizes) == {"x2": 41, "x3": 11}
    assert ds["u2"].attrs["units"] == "rad" and ds["u3"].attrs["units"] == "m"
    assert ds["U_y"].attrs["units"] == "m" and "long_name" in ds["U_z"].attrs
    assert {"y", "z"} <= set(ds.coords) and ds["y"].dims == ("x2", "x3")
    assert {"bonded_u2", "bonded_u3", "contact_multiplier", "contact_traction_T"} <= set(ds)
    st = ds["contact_state"]
    assert st.dtype == np.int8 and st.dims == ("x2",)
    assert list(st.attrs["flag_values"]) == [0, 1, 2]
    assert st.attrs["flag_meanings"] == "bonded limiting apex"
    a = ds.attrs
    assert a["model"] == "shell" and a["Conventions"] == "CF-1.10"
    assert a["shellfriction_version"] and "date_created" in a
    assert json.loads(a["parameters"]) == json_params(shell)
    assert not [k for k in a if k.startswith("param_")]      # the parameters once, in JSON
    assert json.loads(a["solver"])["status"] == shell.solver.status
    assert json.loads(a["extra"]) == shell.extra

    db = io.to_dataset(two_body_fake)
    assert dict(db.sizes) == {"x2": 41, "x3": 11, "x3_body": 5}
    for name in ("v2", "v3", "body_U_y", "body_U_z"):
        assert db[name].dims == ("x2", "x3_body")
    assert {"body_y", "body_z"} <= set(db.coords)
    assert db["body_slip"].dims == ("x2",)
    assert {"contact_traction", "contact_pressure"} <= set(db)
    assert "bonded_u2" not in db and "contact_multiplier" not in db
    assert db["contact_state"].attrs["flag_meanings"] == "stick slip"
    assert list(db["contact_state"].attrs["flag_values"]) == [0, 1]


EXPECTED_UNITS = {
    "shell": {"contact_x2": "rad", "contact_u2": "rad", "contact_u3": "m", "contact_state": "1",
              "contact_gap": "m", "contact_multiplier": "N m-1", "contact_traction_T": "N m-2",
              "contact_traction_N": "N m-2", "bonded_u2": "rad", "bonded_u3": "m",
              "contact_pressure": "N m-2", "contact_shear": "N m-2", "contact_tension": "N m-1",
              "contact_laplace": "N m-2"},
    "two-body": {"contact_v2": "rad", "contact_v3": "m", "contact_friction_force": "N",
                 "contact_in_tension": "1", "contact_multiplier": "N m-1",
                 "contact_traction": "N m-2", "contact_pressure": "N m-2", "contact_gap": "m",
                 "contact_shear": "N m-2", "contact_tension": "N m-1", "contact_laplace": "N m-2",
                 "v2": "rad", "v3": "m", "body_slip": "m", "x3_body": "m", "body_y": "m"},
}


@pytest.mark.parametrize("which", ["model_a", "model_b"])
def test_every_variable_has_units_and_long_name(request, tmp_path, which):
    """Opened from the file with xarray: every variable and coordinate of both models carries
    a UDUNITS string and a described long_name; tractions say what they are per."""
    res = request.getfixturevalue(which)
    p = io.write_netcdf(res, tmp_path / "r.nc")
    with xr.open_dataset(p, engine=io.netcdf_engine()) as ds:
        names = list(ds.variables)
        assert sorted(names) == sorted(expected_variables(res))
        for name in names:
            attrs = ds[name].attrs
            assert isinstance(attrs.get("units"), str) and attrs["units"].strip(), name
            ln = attrs.get("long_name")
            assert isinstance(ln, str) and 10 < len(ln) <= 80, name     # xarray shows it whole
            assert "no description recorded" not in ln, name

        def text(name):                             # the long sentence, where there is one
            return ds[name].attrs.get("description", ds[name].attrs["long_name"])
        for name, unit in EXPECTED_UNITS[res.model].items():
            assert ds[name].attrs["units"] == unit, name
        for name in names:
            if ds[name].attrs["units"] == "N m-2":
                assert "per unit area of the contact surface" in text(name)
        if res.model == "two-body":
            assert "per metre of cylinder" in text("contact_multiplier")
            assert ds["contact_in_tension"].attrs["flag_meanings"] == "compression tension"
            assert ds["contact_state"].attrs["flag_meanings"] == "stick slip"
        else:
            assert ds["contact_state"].attrs["flag_meanings"] == "bonded limiting apex"
        meanings = ds["contact_state"].attrs["flag_meanings"].split()
        assert list(ds["contact_state"].attrs["flag_values"]) == list(range(len(meanings)))
        assert set(np.unique(ds["contact_state"].values)) <= set(range(len(meanings)))
    # every contact array the model produces is described (a new key needs its metadata)
    assert set(res.contact) <= set(netcdf_io.CONTACT_META[res.model])


def test_cf_units():
    assert netcdf_io.cf_units("N/m^2") == "N m-2"
    assert netcdf_io.cf_units("N/m^3") == "N m-3"
    assert netcdf_io.cf_units("") == "1" and netcdf_io.cf_units("-") == "1"
    assert netcdf_io.cf_units("Pa") == "Pa" and netcdf_io.cf_units("m") == "m"
    assert netcdf_io.cf_units("kg m/s^2") == "kg m s-2"
    assert netcdf_io.cf_units("1/m") == "m-1"
    assert netcdf_io.cf_units(None) is None


def test_parameters_carry_units(model_a):
    ds = io.to_dataset(model_a)
    a = ds.attrs
    units = json.loads(a["parameter_units"])
    for key, unit in config.UNITS.items():
        assert key in model_a.parameters
        assert units[key] == netcdf_io.cf_units(unit)
        if model_a.parameters[key] is None:          # e.g. a_end: "the same as a" (JSON null)
            assert json.loads(a["parameters"])[key] is None
            continue
        assert json.loads(a["parameters"])[key] == model_a.parameters[key]
    assert units["tau_0"] == "N m-2" and units["E_bar"] == "Pa" and units["nu_F"] == "1"
    assert units["a"] == "m" and units["N2"] == "1" and units["f0_3"] == "N m-3"


def test_global_attributes_and_provenance(model_b, tmp_path):
    paths = io.write_result(model_b, tmp_path)
    with xr.open_dataset(paths["netcdf"], engine=io.netcdf_engine()) as ds:
        a = dict(ds.attrs)
    version = provenance.package_version()
    assert a["Conventions"] == "CF-1.10"
    assert a["source"] == f"shellfriction {version}"
    assert "Model B" in a["title"] and "institution" not in a
    assert re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ written by shellfriction \S+ "
                        r"\(shellfriction\.results\.files\)", a["history"])
    prov = json.loads(a["provenance"])
    when = datetime.datetime.fromisoformat(prov["date"].replace("Z", "+00:00"))
    assert when.utcoffset() == datetime.timedelta(0)
    assert abs((datetime.datetime.now(datetime.timezone.utc) - when).total_seconds()) < 600
    assert prov["version"] == version
    assert prov["python"] == ".".join(map(str, sys.version_info[:3]))
    assert prov["numpy"] == np.__version__ and prov["scipy"] == dist_version("scipy")
    s = prov["solver"]
    assert s["method"] == model_b.solver.method and s["status"] == "converged"
    from shellfriction.solvers.linear.factorize import available_backends

    assert s["tol"] == model_b.extra["tol"] and s["linear_solver"] in available_backends()
    assert a["provenance_solver_method"] == model_b.solver.method
    assert a["provenance_python"] == prov["python"]
    assert ("provenance_git_revision" in a) == (prov["git_revision"] is not None)
    # the same provenance in the JSON file and back from read_netcdf
    assert json.loads(paths["json"].read_text())["provenance"] == prov
    assert io.read_netcdf(paths["netcdf"]).provenance == prov


def test_model_recorded_provenance_wins(shell, tmp_path):
    res = copy.deepcopy(shell)
    res.provenance = {"date": "2001-02-03T04:05:06Z", "solver": {"linear_solver": "mine"}}
    prov = io.result_provenance(res)
    assert prov["date"] == "2001-02-03T04:05:06Z"
    assert prov["solver"]["linear_solver"] == "mine"
    assert prov["solver"]["method"] == shell.solver.method
    assert prov["solver"]["kkt_residuals"] == shell.solver.kkt
    assert io.read_netcdf(io.write_netcdf(res, tmp_path / "p.nc")).provenance == prov


@pytest.mark.skipif(shutil.which("git") is None, reason="git not installed")
def test_git_revision(tmp_path, monkeypatch):
    provenance.git_revision.cache_clear()
    try:
        rev, dirty = provenance.git_revision()
        if (ROOT / ".git").exists():
            assert re.fullmatch(r"[0-9a-f]{40}", rev) and isinstance(dirty, bool)
            ok = subprocess.run(["git", "-C", str(ROOT), "cat-file", "-e", f"{rev}^{{commit}}"],
                                capture_output=True)
            assert ok.returncode == 0
        # a package directory that git does not track (e.g. installed into a venv that sits
        # inside some repository) reports no revision
        repo = tmp_path / "repo"
        (repo / "pkg").mkdir(parents=True)
        (repo / "pkg" / "__init__.py").write_text("")
        subprocess.run(["git", "init", "-q", str(repo)], check=True)
        monkeypatch.setattr(provenance, "_PKG_DIR", repo / "pkg")
        provenance.git_revision.cache_clear()
        assert provenance.git_revision() == (None, None)
        # no git at all: no revision, no failure
        monkeypatch.setattr(shutil, "which", lambda name: None)
        provenance.git_revision.cache_clear()
        assert provenance.git_revision() == (None, None)
        assert provenance.collect()["git_revision"] is None
    finally:
        monkeypatch.undo()
        provenance.git_revision.cache_clear()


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
    def boom(path, spec):
        if hasattr(path, "write"):               # the in-memory file of the h5netcdf writer
            path.write(b"CDF partial")
        else:
            with open(path, "wb") as f:
                f.write(b"CDF partial")
        raise OSError(errno.ENOSPC, "disk full")

    monkeypatch.setattr(ncwrite, "write_spec", boom)
    final = tmp_path / "r.nc"
    with pytest.raises(OSError, match="disk full") as ei:
        io.write_netcdf(shell, final)
    assert isinstance(ei.value, io.OutputError) and ei.value.errno == errno.ENOSPC
    assert str(final) in one_line(ei.value)
    assert not final.exists()
    assert list(tmp_path.iterdir()) == []

    final.write_bytes(b"old complete file")                    # an existing file survives
    with pytest.raises(OSError):
        io.write_netcdf(shell, final)
    assert final.read_bytes() == b"old complete file"
    assert [p.name for p in tmp_path.iterdir()] == ["r.nc"]


def test_missing_io_extra_is_actionable(shell, tmp_path, monkeypatch):
    # the file is written by h5netcdf alone: without xarray it is still written
    monkeypatch.setitem(sys.modules, "xarray", None)
    io.write_netcdf(shell, tmp_path / "r.nc")
    (tmp_path / "r.nc").unlink()
    # without h5netcdf (and netCDF4) too, the error names the extra and nothing is written
    monkeypatch.setitem(sys.modules, "h5netcdf", None)
    monkeypatch.setitem(sys.modules, "netCDF4", None)
    with pytest.raises(ImportError, match=r"shellfriction\[io\]"):
        io.write_netcdf(shell, tmp_path / "r.nc")
    with pytest.raises(ImportError, match=r"shellfriction\[io\]"):
        io.write_result(shell, tmp_path / "out")
    assert list(tmp_path.iterdir()) == []


def assert_to_xarray_is_the_file(res, path, monkeypatch):
    """``res.to_xarray()`` is the dataset of the netCDF file (values, dtypes and attributes of
    every variable and of the file), and it holds the interface pressure as a data variable."""
    monkeypatch.setattr(provenance, "utc_now", lambda: "2001-02-03T04:05:06Z")   # one clock
    ds = res.to_xarray()
    assert isinstance(ds, xr.Dataset)
    io.write_netcdf(res, path)
    with xr.open_dataset(path, engine=io.netcdf_engine()) as f:
        stored = f.load()
    assert ds.identical(stored)
    assert sorted(ds.variables) == sorted(expected_variables(res))
    assert "contact_pressure" in ds.data_vars
    p = ds["contact_pressure"]
    assert p.attrs["units"] == "N m-2" and "pressure" in p.attrs["long_name"]
    assert p.dims == (("x2",) if res.dim == 2 else ("x1", "x2"))
    assert_same_arrays(p.values, res.contact["pressure"])
    assert np.abs(p.values).max() > 0                           # a real, nonzero pressure
    assert io.read_netcdf(path).provenance == json.loads(ds.attrs["provenance"])


@pytest.mark.parametrize("which", ["model_a", "model_b"])
def test_to_xarray_is_the_netcdf_dataset_with_the_pressure(request, tmp_path, monkeypatch,
                                                            which):
    res = request.getfixturevalue(which)
    assert_to_xarray_is_the_file(res, tmp_path / "r.nc", monkeypatch)


def test_to_xarray_without_xarray_is_actionable(shell, monkeypatch):
    monkeypatch.setitem(sys.modules, "xarray", None)
    with pytest.raises(ImportError, match=r"shellfriction\[io\]"):
        shell.to_xarray()


def test_read_rejects_foreign_dataset(tmp_path):
    p = tmp_path / "other.nc"
    xr.Dataset({"a": ("x", np.arange(3.0))}).to_netcdf(p, engine=io.netcdf_engine())
    with pytest.raises(ValueError, match="not a shellfriction result"):
        io.read_netcdf(p)


# ============================================================================ no NaN or inf
def test_json_refuses_nonfinite_naming_the_key_path(tmp_path):
    for obj, where in (({"a": {"b": [1.0, 2.0, float("nan")]}}, "a.b[2]"),
                       ({"solver": {"kkt": {"stat": np.float64(np.inf)}}}, "solver.kkt.stat"),
                       ({"u": np.array([[0.0, 1.0], [-np.inf, 2.0]])}, "u[1][0]"),
                       ([np.float32(np.nan)], "[0]")):
        with pytest.raises(io.NonFiniteError) as ei:
            io.dumps(obj)
        assert ei.value.where == where and where in one_line(ei.value)
        assert isinstance(ei.value, SolverError) and isinstance(ei.value, ValueError)
        p = tmp_path / "x.json"
        with pytest.raises(io.NonFiniteError, match=re.escape(str(p))):
            io.write_json(p, obj)
        assert list(tmp_path.iterdir()) == []
    with pytest.raises(io.NonFiniteError):
        io.dumps({"x": float("inf")})


def test_json_null_rule_and_conversions(tmp_path):
    obj = {"a": np.float64(np.nan), "b": np.int64(3), "c": (1, 2), "f": lambda: 0,
           "arr": np.array([1.0, np.inf]), "p": Path("x/y"), "s": {2, 1}}
    q = io.write_json(tmp_path / "x.json", obj, nonfinite="null")
    assert json.loads(q.read_text()) == {"a": None, "b": 3, "c": [1, 2], "arr": [1.0, None],
                                         "p": "x/y", "s": [1, 2]}
    assert "NaN" not in q.read_text() and "Infinity" not in q.read_text()
    with pytest.raises(ValueError, match="nonfinite"):
        io.dumps({}, nonfinite="zero")
    # the rule the command line's --json printer and the sweeps use: NaN / inf as null
    assert io.to_jsonable({"a": float("nan"), "b": [np.inf]}, nonfinite="null") == \
        {"a": None, "b": [None]}
    with pytest.raises(ValueError, match="nonfinite"):
        io.dumps({}, nonfinite="keep")                           # no non-standard JSON


def test_nonfinite_result_is_refused_by_every_writer(shell, tmp_path):
    bad = copy.deepcopy(shell)
    bad.contact["traction_T"][5] = np.nan
    with pytest.raises(io.NonFiniteError) as ei:
        io.write_result(bad, tmp_path / "out")
    assert "contact.traction_T" in one_line(ei.value) and "x2 index 5" in str(ei.value)
    assert list(tmp_path.iterdir()) == []                     # not even the directory
    with pytest.raises(io.NonFiniteError):
        io.write_contact_curve(bad, tmp_path / "c.vtp")
    bad = copy.deepcopy(shell)
    bad.u[1, 3, 2] = np.inf
    with pytest.raises(io.NonFiniteError, match=r"result\.u at component index 1, x2 index 3, "
                                                r"x3 index 2"):
        io.write_netcdf(bad, tmp_path / "r.nc")
    with pytest.raises(io.NonFiniteError, match="VTK array u3"):
        io.write_vts(bad, tmp_path / "r.vts")
    bad = copy.deepcopy(shell)
    bad.solver.kkt = dict(bad.solver.kkt, stationarity=float("nan"))
    with pytest.raises(io.NonFiniteError, match=r"solver\.kkt\.stationarity"):
        io.write_result(bad, tmp_path / "out")
    assert list(tmp_path.iterdir()) == []


# ====================================================================== atomic single files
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


def test_atomic_write_text(tmp_path):
    p = io.atomic_write_text(tmp_path / "x.txt", "héllo\n")
    assert p.read_text(encoding="utf-8") == "héllo\n"
    assert [x.name for x in tmp_path.iterdir()] == ["x.txt"]


# ============================================================================ the result set
def test_write_result(shell, two_body_fake, tmp_path):
    out = tmp_path / "new" / "dir"
    paths = io.write_result(shell, out)
    assert set(paths) == {"netcdf", "vts", "vtp", "json"}
    assert paths["netcdf"] == out / "shell.nc" and paths["vts"] == out / "shell.vts"
    assert paths["vtp"] == out / "shell_contact.vtp"
    assert sorted(p.name for p in out.iterdir()) == ["shell.json", "shell.nc",
                                                     "shell.vts", "shell_contact.vtp"]
    summary = json.loads(paths["json"].read_text())
    expected = shell.summary()
    expected["parameters"] = json_params(shell)
    prov = summary.pop("provenance")
    assert summary == json.loads(json.dumps(expected))
    assert prov == io.read_netcdf(paths["netcdf"]).provenance
    paths_b = io.write_result(two_body_fake, out, stem="caseB", vtu=True)
    assert paths_b["vts_body"] == out / "caseB_body.vts"
    assert paths_b["vtu_contact"] == out / "caseB_contact.vtu"
    assert set(paths_b) == {"netcdf", "vts", "vts_body", "vtp", "json", "vtu", "vtu_body",
                            "vtu_contact"}
    assert all(p.is_file() for p in paths_b.values())
    assert not list(out.glob("*.part")) and not list(out.glob(".*"))
    assert_results_equal(io.read_netcdf(paths_b["netcdf"]), two_body_fake)
    with pytest.raises(ParameterError, match="stem"):
        io.write_result(shell, out, stem="../escape")


def test_write_result_model_b_files(model_b, tmp_path):
    paths = io.write_result(model_b, tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "two-body.json", "two-body.nc", "two-body.vts", "two-body_body.vts",
        "two-body_contact.vtp"]
    assert set(paths) == {"netcdf", "vts", "vts_body", "vtp", "json"}


def _previous_set(shell, out):
    io.write_result(shell, out)
    return tree(out)


def _assert_untouched(out, before):
    after = tree(out)
    assert after == before, sorted(set(after) ^ set(before))


def test_full_disk_at_each_file_leaves_the_previous_set(shell, tmp_path, monkeypatch):
    """ENOSPC in the middle of the k-th file (the low-level writer writes half of it first):
    no partial file, no temporary directory, the previous complete set byte for byte."""
    out = tmp_path / "out"
    before = _previous_set(shell, out)
    n_files = len(before)
    real_open = open
    for k in range(n_files):
        calls = []

        class Full:
            def __init__(self, f):
                self.f = f

            def write(self, data):
                self.f.write(bytes(data)[: len(data) // 2])
                raise OSError(errno.ENOSPC, "No space left on device")

            def __enter__(self):
                return self

            def __exit__(self, *exc):
                self.f.close()

        def fake_open(path, mode="r", *a, **kw):
            f = real_open(path, mode, *a, **kw)
            if "w" in mode:
                calls.append(Path(path).name)
                if len(calls) - 1 == k:
                    return Full(f)
            return f

        monkeypatch.setattr(io, "open", fake_open, raising=False)
        with pytest.raises(io.OutputError) as ei:
            io.write_result(shell, out)
        monkeypatch.undo()
        err = ei.value
        assert isinstance(err, OSError) and isinstance(err, ShellFrictionError)
        assert err.errno == errno.ENOSPC
        line = one_line(err)
        assert "No space left on device" in line
        assert err.filename == str(out / calls[k])
        assert err.filename in line and atomic.STAGE_PREFIX not in line
        _assert_untouched(out, before)
    assert len(calls) == n_files and sorted(calls) == sorted(before)  # the last file failed


def test_netcdf_library_failure_is_one_clean_error(shell, tmp_path, monkeypatch):
    """h5py reports a failed write(2) as a RuntimeError with the C errno inside its text."""
    out = tmp_path / "out"
    before = _previous_set(shell, out)

    def hdf5_full(path, spec):
        raise RuntimeError("Can't write data (file write failed: time = now\n, filename = "
                           "'x.nc', file descriptor = 3, errno = 28, error message = 'No space "
                           "left on device', buf = 0x1)")

    monkeypatch.setattr(ncwrite, "write_spec", hdf5_full)
    for write in (lambda: io.write_result(shell, out),
                  lambda: io.write_netcdf(shell, out / "a.nc")):
        with pytest.raises(io.OutputError) as ei:
            write()
        assert ei.value.errno == errno.ENOSPC
        assert "No space left on device (reported by HDF5)" in one_line(ei.value)
        _assert_untouched(out, before)


def test_failure_while_moving_into_place_rolls_back(shell, tmp_path, monkeypatch):
    out = tmp_path / "out"
    before = _previous_set(shell, out)
    # the fresh set differs from the old one (other numbers), so a mix would be visible
    res = copy.deepcopy(shell)
    res.u = res.u * 2.0
    real_replace = os.replace
    for k in range(len(before)):
        moved = []

        def fake_replace(src, dst, *a, **kw):
            if Path(dst).parent == out and Path(src).parent.name.startswith(atomic.STAGE_PREFIX):
                if len(moved) == k:
                    raise OSError(errno.EIO, "Input/output error")
                moved.append(dst)
            return real_replace(src, dst, *a, **kw)

        monkeypatch.setattr(os, "replace", fake_replace)
        with pytest.raises(io.OutputError, match="Input/output error"):
            io.write_result(res, out)
        monkeypatch.undo()
        assert len(moved) == k
        _assert_untouched(out, before)
    io.write_result(res, out)                    # and without the fault it goes through
    assert io.read_netcdf(out / "shell.nc").u[0, 3, 4] == res.u[0, 3, 4]


@pytest.mark.parametrize("blocked", ["shell.nc", "shell_contact.vtp", "shell.json"])
def test_a_name_blocked_by_a_directory(shell, tmp_path, blocked):
    out = tmp_path / "out"
    (out / blocked).mkdir(parents=True)
    with pytest.raises(io.OutputError) as ei:
        io.write_result(shell, out)
    assert ei.value.errno == errno.EISDIR
    assert str(out / blocked) in one_line(ei.value) and "directory" in str(ei.value)
    assert tree(out) == {blocked: None}
    # with a previous complete set beside it, that set stays
    shutil.rmtree(out)
    before = _previous_set(shell, out)
    (out / "shell.vts").unlink()
    (out / "shell.vts").mkdir()
    before = tree(out)
    with pytest.raises(io.OutputError, match="shell.vts"):
        io.write_result(shell, out)
    _assert_untouched(out, before)


def test_a_name_blocked_by_a_read_only_file(shell, tmp_path):
    out = tmp_path / "out"
    before = _previous_set(shell, out)
    (out / "shell.json").chmod(0o444)
    before = tree(out)
    with pytest.raises(io.OutputError) as ei:
        io.write_result(shell, out)
    assert ei.value.errno == errno.EACCES
    line = one_line(ei.value)
    assert str(out / "shell.json") in line and "read-only" in line
    _assert_untouched(out, before)


def test_output_directory_problems(shell, tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(io.OutputError) as ei:
        io.write_result(shell, f)
    assert ei.value.errno == errno.ENOTDIR and str(f) in one_line(ei.value)
    with pytest.raises(io.OutputError, match="not a directory"):
        io.write_result(shell, f / "sub")
    # directories created for a set that then fails are removed again
    (tmp_path / "a").mkdir()
    (tmp_path / "a" / "b").mkdir()
    deep = tmp_path / "a" / "b" / "new" / "deeper"

    def fail(stage):
        (stage / "plot.png").write_bytes(b"partial")
        raise OSError(errno.ENOSPC, "No space left on device")

    with pytest.raises(io.OutputError, match="No space left"):
        io.write_result(shell, deep, also=fail)
    assert tree(tmp_path) == {"a": None, "a/b": None, "file": b"x"}


def test_interrupt_leaves_nothing(shell, tmp_path):
    out = tmp_path / "out"
    before = _previous_set(shell, out)

    def interrupted(stage):
        (stage / "fig.png").write_bytes(b"half a figure")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        io.write_result(shell, out, also=interrupted)
    _assert_untouched(out, before)


def test_also_files_join_the_set(shell, tmp_path):
    def plots(stage):
        (stage / "shell_fields.png").write_bytes(b"png")
        (stage / "figs").mkdir()
        (stage / "figs" / "contact.pdf").write_bytes(b"pdf")

    paths = io.write_result(shell, tmp_path, also=plots)
    assert paths["shell_fields.png"].read_bytes() == b"png"
    assert paths["figs/contact.pdf"] == tmp_path / "figs" / "contact.pdf"
    assert (tmp_path / "figs" / "contact.pdf").read_bytes() == b"pdf"
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_write_result_set_is_one_set(shell, model_b, tmp_path, monkeypatch):
    out = tmp_path / "cmp"
    written = io.write_result_set({"shell": shell, "two-body": model_b}, out,
                                  json_files={"compare.json": {"rel": 0.25}})
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted(written) and "compare.json" in names and "two-body_body.vts" in names
    before = tree(out)
    real_open = open

    def full_at_the_second_body(path, mode="r", *a, **kw):
        if "w" in mode and Path(path).name == "two-body_body.vts":
            raise OSError(errno.ENOSPC, "No space left on device")
        return real_open(path, mode, *a, **kw)

    monkeypatch.setattr(io, "open", full_at_the_second_body, raising=False)
    with pytest.raises(io.OutputError, match=re.escape(str(out / "two-body_body.vts"))):
        io.write_result_set({"shell": shell, "two-body": model_b}, out,
                            json_files={"compare.json": {"rel": 0.5}})
    monkeypatch.undo()
    _assert_untouched(out, before)
    with pytest.raises(io.NonFiniteError, match="compare.json"):
        io.write_result_set({"shell": shell}, out, json_files={"compare.json": {"r": np.nan}})
    _assert_untouched(out, before)


def test_stale_staging_directories_are_removed(shell, tmp_path):
    host = atomic._host()
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale = tmp_path / f"{atomic.STAGE_PREFIX}{host}.{dead.pid}.abc"
    live = tmp_path / f"{atomic.STAGE_PREFIX}{host}.{os.getppid()}.def"
    other = tmp_path / f"{atomic.STAGE_PREFIX}otherhost.{dead.pid}.ghi"
    for d in (stale, live, other):
        d.mkdir()
        (d / "shell.nc").write_bytes(b"partial")
    io.write_result(shell, tmp_path)
    assert not stale.exists() and live.exists() and other.exists()


def test_a_real_file_size_limit(shell, tmp_path):
    """A real OS write failure (RLIMIT_FSIZE: EFBIG) in a child process: nothing changes."""
    pytest.importorskip("resource")
    out = tmp_path / "out"
    before = _previous_set(shell, out)
    size = max(len(v) for v in before.values() if v)
    script = textwrap.dedent(f"""
        import pickle, resource, signal, sys
        from shellfriction.results import files as io
        res = pickle.load(open(sys.argv[1], "rb"))
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, ({size // 2}, {size // 2}))
        try:
            io.write_result(res, sys.argv[2])
        except io.OutputError as exc:
            print(exc.errno, exc.filename)
            print(exc)
            sys.exit(7)
    """)
    res = copy.deepcopy(shell)
    res.parameters = json_params(res)
    import pickle

    pkl = tmp_path / "res.pkl"
    pkl.write_bytes(pickle.dumps(res))
    before = tree(out)
    proc = subprocess.run([sys.executable, "-c", script, str(pkl), str(out)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 7, proc.stderr
    code, filename = proc.stdout.splitlines()[0].split(" ", 1)
    assert int(code) == errno.EFBIG and Path(filename).parent == out
    assert filename in proc.stdout.splitlines()[1]
    _assert_untouched(out, before)


def test_output_error_pickles():
    import pickle

    e = io.OutputError("cannot write /x/y.nc: No space left on device", "/x/y.nc",
                       errno.ENOSPC)
    f = pickle.loads(pickle.dumps(e))
    assert str(f) == str(e) and f.errno == errno.ENOSPC and f.filename == "/x/y.nc"


# ======================================================================================= VTK
_TYPES = {"Float64": "<f8", "Int64": "<i8", "Int32": "<i4", "UInt8": "u1"}


def _decode(el, header):
    n = int(el.get("NumberOfComponents", "1"))
    if el.get("format") == "ascii":
        a = np.array(el.text.split(), dtype=_TYPES[el.get("type")])
    else:
        raw = base64.b64decode(el.text.strip())
        hs = np.dtype(header).itemsize
        nbytes = int(np.frombuffer(raw[:hs], header)[0])
        assert len(raw) == hs + nbytes
        a = np.frombuffer(raw[hs:hs + nbytes], _TYPES[el.get("type")])
    return a.reshape(-1, n) if n > 1 else a


def _read_vtk_xml(path):
    """Independent little reader: the root, the piece, the points and {name: point array}."""
    root = ET.parse(path).getroot()
    assert root.tag == "VTKFile" and root.get("byte_order") == "LittleEndian"
    header = {"UInt64": "<u8", "UInt32": "<u4"}[root.get("header_type", "UInt32")]
    piece = root.find(f"{root.get('type')}/Piece")
    pdata = {el.get("Name"): _decode(el, header) for el in piece.find("PointData")}
    pts = _decode(piece.find("Points/DataArray"), header)
    for el in root.iter("DataArray"):            # every array's declared range is right
        if el.get("RangeMin") is not None:
            a = _decode(el, header).astype(float)
            a = np.linalg.norm(a, axis=1) if a.ndim == 2 else a
            assert float(el.get("RangeMin")) == pytest.approx(a.min(), rel=1e-15, abs=0)
            assert float(el.get("RangeMax")) == pytest.approx(a.max(), rel=1e-15, abs=0)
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
    assert pts.shape == (41 * 11, 3)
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


def test_vts_body_for_model_b(model_b, tmp_path):
    paths = io.write_vts(model_b, tmp_path / "m.vts")
    assert paths == [tmp_path / "m.vts", tmp_path / "m_body.vts"]
    _, piece, pts, pd = _read_vtk_xml(paths[1])
    assert piece.get("Extent") == "0 40 0 4 0 0"
    assert np.array_equal(pts, _expected_points(model_b.body["X"]))
    assert np.array_equal(pd["v2"], model_b.body["v"][0].T.ravel())
    assert np.array_equal(pd["displacement"][:, 1], model_b.body["U_cart"][1].T.ravel())


@pytest.mark.parametrize("which", ["model_a", "model_b"])
@pytest.mark.parametrize("binary", [True, False])
def test_contact_curve_vtp(request, tmp_path, which, binary):
    res = request.getfixturevalue(which)
    p = io.write_contact_curve(res, tmp_path / "c.vtp", binary=binary)
    root, piece, pts, pd = _read_vtk_xml(p)
    N2 = res.N2
    assert root.get("type") == "PolyData"
    assert piece.get("NumberOfPoints") == str(N2) and piece.get("NumberOfLines") == "1"
    header = "<u8"
    conn = _decode(piece.find("Lines/DataArray[@Name='connectivity']"), header)
    offs = _decode(piece.find("Lines/DataArray[@Name='offsets']"), header)
    assert np.array_equal(conn, np.arange(N2)) and np.array_equal(offs, [N2])
    assert np.array_equal(pts[:, 0], res.X[0, :, -1]) and np.array_equal(pts[:, 1],
                                                                          res.X[1, :, -1])
    assert not pts[:, 2].any()
    assert set(pd) == set(res.contact) | {"displacement"} | (
        {"body_displacement"} if res.body is not None else set())
    for key, val in res.contact.items():
        a = np.asarray(val)
        assert np.array_equal(pd[key], a.astype(pd[key].dtype)), key
        assert pd[key].dtype == (np.int32 if a.dtype.kind in "biu" else np.float64), key
    types = {el.get("Name"): el.get("type") for el in piece.find("PointData")}
    assert types["state"] == "Int32" and types["u2"] == "Float64"
    assert np.array_equal(pd["displacement"][:, :2], res.U_cart[:, :, -1].T)
    if res.body is not None:
        assert np.array_equal(pd["body_displacement"][:, :2], res.body["U_cart"][:, :, 0].T)
        assert types["in_tension"] == "Int32" and {"traction", "pressure", "multiplier",
                                                "friction_force"} <= set(pd)
    else:
        assert {"traction_T", "traction_N", "multiplier"} <= set(pd)
    assert pd["state"].sum() == int(np.sum(res.contact["state"])) > 0


def test_vtk_against_meshio(model_b, tmp_path):
    """meshio reads UnstructuredGrid only: check the shared encoder through the .vtu twins
    (grids and the contact curve), whose points and point data must equal the .vts/.vtp."""
    meshio = pytest.importorskip("meshio")
    for binary in (True, False):
        paths = io.write_result(model_b, tmp_path / str(binary), vtu=True, binary=binary)
        for s, u in ((paths["vts"], paths["vtu"]), (paths["vts_body"], paths["vtu_body"]),
                     (paths["vtp"], paths["vtu_contact"])):
            _, _, pts, pd = _read_vtk_xml(s)
            m = meshio.read(u)
            assert np.array_equal(m.points, pts)
            assert set(m.point_data) == set(pd)
            for k in pd:
                assert np.array_equal(np.asarray(m.point_data[k]).reshape(pd[k].shape), pd[k])
            n2 = model_b.N2
            if u == paths["vtu_contact"]:
                lines = m.cells_dict["line"]
                assert lines.shape == (n2 - 1, 2) and list(lines[-1]) == [n2 - 2, n2 - 1]
            else:
                quads = m.cells_dict["quad"]
                assert quads.shape == ((n2 - 1) * (pts.shape[0] // n2 - 1), 4)
                assert list(quads[0]) == [0, 1, n2 + 1, n2]
        # what the vtk_io docstring says: meshio refuses StructuredGrid and PolyData
        for p, kind in ((paths["vts"], "StructuredGrid"), (paths["vtp"], "PolyData")):
            with pytest.raises(meshio.ReadError, match=f"Expected type UnstructuredGrid, "
                                                       f"found {kind}"):
                meshio.vtu.read(p)


def test_vtk_library_reads_the_files(model_b, tmp_path):
    """With the VTK library installed (not a dependency): its own XML readers agree."""
    vtk = pytest.importorskip("vtk")
    from vtk.util.numpy_support import vtk_to_numpy

    paths = io.write_result(model_b, tmp_path)
    for key, reader_cls, n_points in (("vts", vtk.vtkXMLStructuredGridReader, 41 * 11),
                                      ("vts_body", vtk.vtkXMLStructuredGridReader, 41 * 5),
                                      ("vtp", vtk.vtkXMLPolyDataReader, 41)):
        r = reader_cls()
        r.SetFileName(str(paths[key]))
        r.Update()
        out = r.GetOutput()
        assert out.GetNumberOfPoints() == n_points
        _, _, pts, pd = _read_vtk_xml(paths[key])
        assert np.array_equal(vtk_to_numpy(out.GetPoints().GetData()), pts)
        for name, a in pd.items():
            assert np.array_equal(vtk_to_numpy(out.GetPointData().GetArray(name)), a)
    assert out.GetNumberOfLines() == 1


@pytest.mark.skipif(shutil.which("udunits2") is None, reason="udunits2 (udunits-bin) not installed")
def test_units_are_udunits_strings(model_a, model_b):
    """Every units string of both files (variables and parameters) parses with UDUNITS-2;
    tractions are pressures (convertible to Pa)."""
    units = set()
    for res in (model_a, model_b):
        ds = io.to_dataset(res)
        units |= {ds[n].attrs["units"] for n in ds.variables}
        units |= set(json.loads(ds.attrs["parameter_units"]).values())
    assert {"m", "rad", "N m-2", "N m-1", "N", "1", "Pa", "N m-3"} <= units
    for u in sorted(units):
        p = subprocess.run(["udunits2", "-H", u, "-W", u], capture_output=True, text=True)
        assert p.returncode == 0 and "ERROR" not in (p.stdout + p.stderr).upper(), (u, p.stderr)
    p = subprocess.run(["udunits2", "-H", "N m-2", "-W", "Pa"], capture_output=True, text=True)
    assert p.returncode == 0 and "1 N m-2 = 1 Pa" in p.stdout


@pytest.mark.parametrize("dim,model", [(2, "shell"), (2, "two-body"), (3, "shell"),
                                       (3, "two-body")])
def test_direct_netcdf_writer_is_xarrays_file(dim, model):
    """The file that shellfriction writes with h5netcdf directly reads back, in xarray, as the
    Dataset that xarray's own writer gives for the same result: dimensions, variables, dtypes,
    coordinates (the CF coordinates attribute) and attributes."""
    import io as stdio

    pytest.importorskip("h5netcdf")
    from shellfriction import Case, solve
    from shellfriction.results.dataset import dataset_spec, to_dataset

    case = Case(N2=33, N3=9, N3_body=3) if dim == 2 else \
        Case(dim=3, N1=5, N2=9, N3=5, N3_body=3)
    r = solve(case, model=model)
    prov = {"software": "shellfriction", "version": "test"}
    ds = to_dataset(r, provenance=prov)
    theirs = stdio.BytesIO()
    ds.to_netcdf(theirs, engine="h5netcdf", format="NETCDF4",
                 encoding={n: {"_FillValue": None} for n in ds.variables})
    ours = ncwrite.spec_bytes(dataset_spec(r, provenance=prov))
    a = xr.open_dataset(stdio.BytesIO(theirs.getvalue()), engine="h5netcdf").load()
    b = xr.open_dataset(stdio.BytesIO(bytes(ours)), engine="h5netcdf").load()
    for d in (a, b):                     # the write times
        for k in ("history", "date_created"):
            d.attrs.pop(k)
    assert a.identical(b)
    assert list(a.coords) == list(b.coords) and list(a.data_vars) == list(b.data_vars)


def test_writing_a_result_set_imports_neither_xarray_nor_dask(tmp_path):
    """The netCDF file is written without xarray, whose writer imports dask.array and
    dask.distributed where dask is installed (half a second on every command with --out)."""
    pytest.importorskip("h5netcdf")
    code = ("import sys; from shellfriction import Case, solve; "
            "from shellfriction.results.files import write_result; "
            f"write_result(solve(Case(N2=17, N3=5)), {str(tmp_path)!r}); "
            "print(sorted({m.split('.')[0] for m in sys.modules} & {'xarray', 'dask', "
            "'distributed', 'pandas'}))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "[]"
    assert (tmp_path / "shell.nc").exists()
