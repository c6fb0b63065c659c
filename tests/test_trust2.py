"""Trust, second round (issue 24): files never steer where we write, no false verdicts, every
exit path is one line with a documented code. One test per defect found by the hostile pass;
each fails on the code before its fix."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from shellfriction import Case
from helpers import run
from shellfriction.errors import ParameterError

TINY = ("--set", "N2=21", "--set", "N3=7", "--set", "N3_body=3")
SRC = str(Path(__file__).resolve().parents[1] / "src")


def one_error(rc, err, code=2, key=None):
    """The run failed with ``code`` and exactly one line on stderr (naming ``key``)."""
    lines = err.strip().splitlines()
    assert rc == code, err
    assert len(lines) == 1 and lines[0].startswith("shellfriction: "), err
    assert "Traceback" not in err
    if key is not None:
        assert f"'{key}'" in lines[0], lines[0]
    return lines[0]


def cli(*argv, stdout=subprocess.PIPE, env=None, timeout=120, **kw):
    """The command line in a subprocess (this checkout's package)."""
    e = dict(os.environ, PYTHONPATH=SRC, **(env or {}))
    return subprocess.run([sys.executable, "-m", "shellfriction", *map(str, argv)],
                          stdout=stdout, stderr=subprocess.PIPE, text=True, env=e,
                          timeout=timeout, **kw)


def snapshot(root: Path) -> dict:
    """{relative path: sha256} of every file under ``root``."""
    return {p.relative_to(root).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in root.rglob("*") if p.is_file()}


@pytest.fixture(scope="module")
def result_nc(tmp_path_factory):
    """A real Model A result file (21 x 7)."""
    pytest.importorskip("xarray")
    from shellfriction import solve
    from shellfriction.results.files import write_result

    d = tmp_path_factory.mktemp("res")
    return write_result(solve(Case(N2=21, N3=7)), d)["netcdf"]


def crafted(src: Path, dst: Path, attrs=None, edit=None) -> Path:
    """A copy of a result file with some global attributes replaced and/or its dataset edited
    (``edit(ds)`` returns the dataset to write)."""
    import xarray as xr

    from shellfriction.results.netcdf import netcdf_engine

    with xr.open_dataset(src, engine=netcdf_engine(), mask_and_scale=False,
                         decode_times=False) as ds:
        ds = ds.load()
    ds.attrs.update(attrs or {})
    if edit is not None:
        ds = edit(ds)
    ds.to_netcdf(dst, engine=netcdf_engine())
    return dst


# ======================================================== 1. nothing read from a file is a path
@pytest.mark.parametrize("model", ["/ABS/pwn", "../pwn_rel", "shell\nwrote /etc/passwd",
                                   "two-body/../../pwn"])
def test_a_result_file_whose_model_names_a_path_writes_nothing(tmp_path, capsys, result_nc,
                                                               model):
    """`plot` named its figures after the file's `model` attribute: an absolute path wrote
    there, '../x' escaped the directory, a newline forged the "wrote" lines."""
    inner = tmp_path / "in"
    inner.mkdir()
    model = model.replace("/ABS", str(tmp_path / "abs"))
    f = crafted(result_nc, inner / "x.nc", {"model": model})
    rc, out, err = run(capsys, "plot", f)
    line = one_error(rc, err, key="path")
    assert "attribute 'model'" in line
    assert not [ln for ln in err.splitlines() if ln.startswith("wrote")]
    assert sorted(p.name for p in tmp_path.rglob("*") if p.is_file()) == ["x.nc"]


def test_plot_result_refuses_a_model_that_is_not_a_model(tmp_path, result_nc):
    """The figures' names come from a validated model name even for a Result built by hand."""
    pytest.importorskip("matplotlib")
    from shellfriction.plotting.figures import plot_result
    from shellfriction.results.files import read_netcdf

    res = read_netcdf(result_nc)
    res.model = "../escape"
    with pytest.raises(ParameterError, match="result.model"):
        plot_result(res, tmp_path / "figs")
    assert not any(tmp_path.parent.glob("escape*"))


def _sweep_dir(tmp_path) -> Path:
    from shellfriction import sweep

    out = tmp_path / "sw" / "d"
    sweep(Case(N2=21, N3=7), "nu_F", [1.0, 2.0], task="shell", out=out, workers=1,
          progress=False)
    return out


def test_a_sweep_manifest_or_table_whose_param_is_a_path_writes_nothing(tmp_path, capsys):
    """A manifest's `param` (or table.csv's first column) such as x/../../pwn/P wrote the
    sweep's figure outside the sweep's directory."""
    pytest.importorskip("matplotlib")
    out = _sweep_dir(tmp_path)
    man = json.loads((out / "manifest.json").read_text())
    man["param"] = "x/../../pwn/P"
    (out / "manifest.json").write_text(json.dumps(man))
    before = snapshot(tmp_path)
    one_error(*run(capsys, "plot", out)[::2], key="path")
    (out / "manifest.json").unlink()
    table = (out / "table.csv").read_text().splitlines()
    table[0] = "x/../../pwn/P" + table[0][len("nu_F"):]
    (out / "table.csv").write_text("\n".join(table) + "\n")
    line = one_error(*run(capsys, "plot", out)[::2], key="param")
    assert "x/../../pwn/P" in line
    after = snapshot(tmp_path)
    assert not any("pwn" in k for k in after)
    assert set(after) == set(before) - {"sw/d/manifest.json"}


def test_a_variable_key_that_is_not_a_plain_name_is_refused(tmp_path, result_nc):
    from shellfriction.results.files import read_netcdf

    def edit(ds):
        ds["contact_gap"].attrs["shellfriction_key"] = "contact/../../x"
        return ds
    with pytest.raises(ValueError, match="shellfriction_key"):
        read_netcdf(crafted(result_nc, tmp_path / "k.nc", edit=edit))


# =========================================== 2. what a file declares is checked before it loads
def _declaring(tmp_path, n2, n3, names=("u2", "u3", "U_y", "U_z", "y", "z")) -> Path:
    """A small file declaring (unwritten) variables on x2 x x3 = n2 x n3."""
    h5netcdf = pytest.importorskip("h5netcdf")
    p = tmp_path / f"declares_{n2}x{n3}.nc"
    with h5netcdf.File(p, "w") as f:
        f.dimensions = {"x2": n2, "x3": n3}
        f.attrs["model"] = "shell"
        f.attrs["parameters"] = json.dumps({"N2": n2, "N3": n3})
        for n in ("x2", "x3"):
            f.create_variable(n, (n,), float)
        for n in names:
            f.create_variable(n, ("x2", "x3"), float)
    assert p.stat().st_size < 100_000
    return p


def test_a_file_declaring_12_gb_is_refused_before_anything_is_read(tmp_path, capsys):
    """An 80 kB netCDF declaring a 40000 x 40000 variable made `plot` allocate 11.9 GiB; one
    declaring 12 GB on the grid's own dimensions is refused by the memory check (a fake
    machine with 4 GiB) and a 40000-node dimension by the grid's range."""
    from shellfriction.errors import ResourceError
    from shellfriction.results.files import read_netcdf

    big = _declaring(tmp_path, 20001, 20001, ("u2", "u3", "U_y", "U_z"))    # 12.8 GB
    t0 = time.perf_counter()
    with pytest.raises(ResourceError, match="declare 11.9 GiB"):
        read_netcdf(big, max_bytes=4 * 2**30)
    assert time.perf_counter() - t0 < 5
    with pytest.raises(ValueError, match="dimension 'x2' has length 40000"):
        read_netcdf(_declaring(tmp_path, 40000, 40000, ("u2",)))
    rc, out, err = run(capsys, "plot", _declaring(tmp_path, 40000, 40000, ("u2",)))
    one_error(rc, err)


def test_a_foreign_dimension_is_refused_before_anything_is_read(tmp_path, result_nc):
    h5netcdf = pytest.importorskip("h5netcdf")
    from shellfriction.results.files import read_netcdf

    p = tmp_path / "junk.nc"
    shutil.copy(result_nc, p)
    with h5netcdf.File(p, "a") as f:
        f.dimensions["big_a"] = 40000
        f.dimensions["big_b"] = 40000
        f.create_variable("junk", ("big_a", "big_b"), float)
    assert p.stat().st_size < 200_000
    with pytest.raises(ValueError, match="dimension 'big_a'"):
        read_netcdf(p)


@pytest.mark.parametrize("edit, match", [
    (lambda ds: ds.assign(u2=ds["u2"] * np.nan), "variable 'u2' holds"),
    (lambda ds: ds.assign(contact_state=ds["contact_state"] * 0 + 7), "flag value"),
])
def test_nan_fields_and_foreign_state_flags_are_one_line(tmp_path, capsys, result_nc, edit,
                                                         match):
    """All-NaN fields and state flags outside the flag set gave empty or garbage figures."""
    def keep_attrs(ds):
        out = edit(ds)
        for k in ("u2", "contact_state"):
            out[k].attrs = ds[k].attrs
        return out
    f = crafted(result_nc, tmp_path / "v.nc", edit=keep_attrs)
    line = one_error(*run(capsys, "plot", f, "--out", tmp_path / "figs")[::2], key="path")
    assert match in line
    assert not (tmp_path / "figs").exists() or not any((tmp_path / "figs").iterdir())


@pytest.mark.parametrize("attrs, match", [
    ({"parameters": "[1, 2]"}, "'parameters' is not a JSON dict"),
    ({"parameters": '{"epsilon": "tiny"}'}, "epsilon = 'tiny'"),
    ({"solver": '{"status": "converged", "iterations": "many"}'}, "iterations = 'many'"),
    ({"extra": "not json"}, "'extra' is not JSON"),
    ({"warnings": '[1, 2]'}, "'warnings' is not a JSON list of strings"),
    ({"contact_other": '"x"'}, "'contact_other' is not a JSON dict"),
    ({"shellfriction_format": "two"}, "'shellfriction_format' is not an integer"),
])
def test_a_malformed_attribute_is_one_line_with_status_2(tmp_path, capsys, result_nc, attrs,
                                                         match):
    """A malformed attribute in a result file ended with exit status 1 (a traceback's worth)."""
    f = crafted(result_nc, tmp_path / "m.nc", attrs)
    line = one_error(*run(capsys, "plot", f, "--out", tmp_path / "figs")[::2], key="path")
    assert match in line


# ====================================================================== 4. no mixed output
def test_paper_into_a_used_directory_changes_nothing_before_refusing(tmp_path):
    """`paper --out P --quick` then `paper --out P` rewrote Figs. 4-5, CSVs and plots at the new
    grid before the sweep conflict was found: now every sweep directory is checked first."""
    from shellfriction import sweep
    from shellfriction.studies.paper import run_paper
    from shellfriction.studies.sweep import SweepConflictError

    out = tmp_path / "P"
    sweep(Case(N2=21, N3=7, N3_body=3), "nu_F", [1.0], task="compare", out=out / "sweeps" /
          "nu_F", workers=1, progress=False)
    (out / "report.md").write_text("the old report\n")
    before = snapshot(out)
    t0 = time.perf_counter()
    with pytest.raises(SweepConflictError, match="N2 = 21 there, 31 here"):
        run_paper(out, base=Case(N2=31, N3=7, N3_body=3), sweeps={"nu_F": [1.0]},
                  thickness_study=False, workers=1, progress=False)
    assert time.perf_counter() - t0 < 5                  # nothing was computed
    assert snapshot(out) == before


@pytest.fixture
def quick_figures(monkeypatch):
    """Every figure of plot_result written as a small placeholder PNG and PDF (the names and
    the set they belong to are what these tests check, not the drawing)."""
    from shellfriction.plotting import figures

    def styled(build, path, *args, **kw):
        path = Path(path)
        out = [path.with_name(path.name + ".png"), path.with_name(path.name + ".pdf")]
        for p in out:
            p.write_bytes(f"{path.name} {args[0].dim}D\n".encode())
        return out
    monkeypatch.setattr(figures, "_styled", styled)
    return figures


def test_solve_plot_interrupted_while_plotting_leaves_the_previous_set(tmp_path, capsys,
                                                                       monkeypatch,
                                                                       quick_figures):
    """`solve --out D --plot` interrupted during plotting left new result files beside old
    figures: the figures are staged with the result set."""
    figures = quick_figures
    d = tmp_path / "D"
    assert run(capsys, "solve", *TINY, "--out", d, "--plot", "-q")[0] == 0
    before = snapshot(d)
    real = figures.plot_contact

    def interrupted(*a, **kw):
        real(*a, **kw)
        raise KeyboardInterrupt
    monkeypatch.setattr(figures, "plot_contact", interrupted)
    rc, out, err = run(capsys, "solve", *TINY, "--set", "nu_F=0.5", "--out", d, "--plot")
    assert rc == 130
    assert snapshot(d) == before
    assert not [p for p in d.iterdir() if p.name.startswith(".")]


def test_a_plane_set_after_a_3d_one_leaves_no_figure_of_the_3d_result(tmp_path, capsys,
                                                                       quick_figures):
    """A 3D run followed by a 2D one left `shell_deformed.png` of the 3D result; a run without
    --plot after one with it left the old figures: the set clears the files it owns."""
    d = tmp_path / "D"
    r3 = ("--set", "dim=3", "--set", "N1=5", "--set", "N2=9", "--set", "N3=5")
    assert run(capsys, "solve", *r3, "--out", d, "--plot", "-q")[0] == 0
    assert (d / "shell_deformed.png").exists()
    assert run(capsys, "solve", *TINY, "--out", d, "--plot", "-q")[0] == 0
    names = {p.name for p in d.iterdir()}
    assert "shell_deformed.png" not in names and "shell_deformed.pdf" not in names
    assert (d / "shell_fields.png").read_text() == "shell_fields 2D\n"
    assert run(capsys, "solve", *TINY, "--out", d, "-q")[0] == 0
    assert sorted(p.name for p in d.iterdir()) == ["shell.json", "shell.nc", "shell.vts",
                                                   "shell_contact.vtp"]


def test_compare_out_writes_one_set(tmp_path, capsys):
    d = tmp_path / "C"
    assert run(capsys, "compare", *TINY, "--out", d, "-q")[0] == 0
    assert {"shell.nc", "two-body.nc", "compare.json"} <= {p.name for p in d.iterdir()}


# ============================================ 7. inputs that contradict each other are refused
@pytest.mark.parametrize("argv, key", [
    (("solve", "--set", "tau_max=5", "--set", "delta_tau=2"), "delta_tau"),
    (("solve", "--set", "delta_tau=2", "--set", "tau_max=5"), "delta_tau"),
    (("solve", "--set", "profile=circle", "--set", "delta_b=1.2"), "delta_b"),
    (("solve", "--set", "tau_0=0", "--set", "delta_tau=2"), "delta_tau"),
    (("sweep", "--param", "delta_b", "--values", "1,1.2", "--set", "profile=circle"), "delta_b"),
    (("sweep", "--param", "b", "--values", "2,3", "--set", "profile=circle"), "b"),
    (("sweep", "--param", "delta_tau", "--values", "1,2", "--set", "tau_0=0"), "delta_tau"),
    (("sweep", "--param", "nu_F", "--values", "1,nan"), "--values"),
    (("sweep", "--param", "nu_F", "--values", "inf"), "--values"),
])
def test_contradictions_and_meaningless_inputs_exit_2(tmp_path, capsys, argv, key):
    """tau_max=5 with delta_tau=2 lost the 5, delta_b on a circle swept identical rows, a
    delta_tau sweep with tau_0 = 0 recorded 0/0 as 0, --values nan exited 3."""
    extra = ("--out", tmp_path / "s", "--task", "shell", "--workers", "1") \
        if argv[0] == "sweep" else ()
    rc, out, err = run(capsys, *argv, *TINY, *extra)
    one_error(rc, err, key=key)
    assert not (tmp_path / "s").exists()


def test_out_empty_is_refused(tmp_path, capsys, monkeypatch):
    """--out "" wrote into the current directory."""
    monkeypatch.chdir(tmp_path)
    for cmd in ("solve", "compare"):
        rc, out, err = run(capsys, cmd, *TINY, "--out", "")
        assert rc == 2 and "--out" in err and len(err.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("values, why", [("0.1,1", "got a str"), ([], "no case"),
                                         ([1.0, float("nan")], "nan is not finite"),
                                         ((v for v in ()), "no case")])
def test_the_python_sweep_refuses_a_string_or_no_values(tmp_path, values, why):
    """sweep(case, "nu_F", "0.1,1") ran five one-character cases; [] was "complete"."""
    from shellfriction import sweep

    with pytest.raises(ParameterError, match=why) as ei:
        sweep(Case(N2=21, N3=7), "nu_F", values, task="shell", out=tmp_path / "s",
              workers=1, progress=False)
    assert ei.value.name == "values"
    assert not (tmp_path / "s").exists()


def test_a_delta_key_overrides_a_case_files_target():
    """A case file's b is a base that --set delta_b replaces (later wins); only two overrides
    that set the same key contradict each other."""
    from shellfriction.config.sources import build_case

    assert build_case(None, {"delta_tau": 2.0}).tau_max == 2.0
    with pytest.raises(ParameterError, match="tau_max = 5"):
        build_case(None, ["tau_max=5", "delta_tau=2"])


# ================================================================= 8. every exit path
def test_a_case_file_that_never_ends_exits_2_at_once():
    """`solve /dev/zero` read until MemoryError."""
    if not os.path.exists("/dev/zero"):
        pytest.skip("no /dev/zero")
    t0 = time.perf_counter()
    p = cli("solve", "/dev/zero", timeout=60)
    assert p.returncode == 2 and "at most 4 MiB" in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1
    assert time.perf_counter() - t0 < 30


def test_a_full_stdout_is_one_line_with_status_2():
    """`> /dev/full` ended with exit status 1 and a traceback-like message."""
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full")
    with open("/dev/full", "w") as full:
        p = cli("solve", *TINY[:4], "--json", stdout=full)
    assert p.returncode == 2
    assert p.stderr.strip() == "shellfriction: error: cannot write the output to stdout: No " \
        "space left on device"


def test_a_closed_pipe_is_quiet():
    """`| head`: stdout closed early ends quietly with 128 + SIGPIPE."""
    r, w = os.pipe()
    os.close(r)
    try:
        p = cli("solve", "--set", "N2=401", "--set", "N3=5", "--json", stdout=w)
    finally:
        os.close(w)
    assert p.returncode == 141 and p.stderr == ""


def test_an_overflowing_blas_thread_count_exits_2(capsys, monkeypatch):
    monkeypatch.setenv("SHELLFRICTION_BLAS_THREADS", "99999999999999999999")
    one_error(*run(capsys, "solve", *TINY)[::2], key="SHELLFRICTION_BLAS_THREADS")


def test_ctrl_c_while_starting_is_one_line(capsys, monkeypatch):
    """Ctrl-C during the first imports printed a traceback: the command line starts without
    numpy (the package imports its API on first use), and an interrupt while the parser and
    the libraries load is one line with status 130."""
    from shellfriction.cli import commands

    def interrupted():
        raise KeyboardInterrupt
    monkeypatch.setattr(commands, "build_parser", interrupted)
    rc, out, err = run(capsys, "solve")
    assert rc == 130 and err == "shellfriction: interrupted\n"
    code = "import sys, shellfriction.cli.commands; print('numpy' in sys.modules)"
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       env=dict(os.environ, PYTHONPATH=SRC), timeout=60)
    assert p.stdout.strip() == "False", p.stderr


def test_ctrl_c_in_a_real_start_gives_no_traceback():
    p = subprocess.Popen([sys.executable, "-m", "shellfriction", "solve", *TINY[:4]],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         env=dict(os.environ, PYTHONPATH=SRC))
    time.sleep(0.8)                       # past the interpreter's own start, in the imports
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=60)
    assert "Traceback" not in err
    assert p.returncode in (0, 130, -signal.SIGINT), err


class _Silent:
    """A TCP listener that accepts connections and never says anything."""

    def __init__(self):
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(8)
        self.port = self.sock.getsockname()[1]
        self.conns = []
        threading.Thread(target=self._accept, daemon=True).start()

    def _accept(self):
        while True:
            try:
                c, _ = self.sock.accept()
            except OSError:
                return
            self.conns.append(c)

    def close(self):
        for c in self.conns:
            c.close()
        self.sock.close()


def _closed_port() -> int:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


@pytest.mark.parametrize("command", ["sweep", "paper"])
def test_schedulers_that_are_garbage_unreachable_or_silent_exit_2_quickly(tmp_path, capsys,
                                                                          monkeypatch, command):
    """`--scheduler garbage` ended with exit 1 (in `paper` after the Figs. 4-5 work), an
    unreachable one with exit 1 after 30 s, a silent listener hung: each is now refused before
    anything is computed or written, within the handshake timeout."""
    monkeypatch.setenv("SHELLFRICTION_SCHEDULER_TIMEOUT", "1")
    silent = _Silent()
    try:
        for address, why in (("garbage", "host:port"),
                             (f"tcp://127.0.0.1:{_closed_port()}", "cannot connect"),
                             (f"tcp://127.0.0.1:{silent.port}", "no Dask handshake within 1 s")):
            out = tmp_path / f"o{abs(hash(address))}"
            argv = ["sweep", "--param", "nu_F", "--values", "1", *TINY, "--task", "shell"] \
                if command == "sweep" else ["paper", "--quick"]
            t0 = time.perf_counter()
            line = one_error(*run(capsys, *argv, "--out", out, "--scheduler", address)[::2],
                             key="scheduler")
            assert why in line
            assert time.perf_counter() - t0 < 20
            assert not out.exists()
    finally:
        silent.close()


# ====================================================== messages name the real key and ratio
def test_a_constant_3d_surface_is_named_surface(capsys):
    """A constant 3D formula surface was reported as 'profile' = 'ellipse'."""
    rc, out, err = run(capsys, "solve", "--set", "dim=3", "--set", "surface=formula",
                       "--set", "surface_x=1", "--set", "surface_y=2", "--set", "surface_z=3",
                       "--set", "N1=5", "--set", "N2=9", "--set", "N3=5")
    one_error(rc, err, key="surface")
