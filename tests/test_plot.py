"""Headless smoke tests of the figures (shellfriction.plot)."""

import copy
import math
import struct
import sys
from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("matplotlib")

from shellfriction import plot, shell_model  # noqa: E402
from shellfriction.geometry import Ellipse, FoundationChart  # noqa: E402

CASE = dict(a=2., b=2., L=1., E_bar=1000., nu_bar=.25, E=8000., nu=.25, h=.125, nu_F=1.,
            tau_0=1., tau_max=1., f0_3=0., N2=41, N3=11)


@pytest.fixture(scope="module")
def results():
    case = SimpleNamespace(**CASE)
    case.chart = lambda: FoundationChart(Ellipse(case.a, case.b), case.L)
    res = shell_model.solve(case)
    b = copy.deepcopy(res)                      # a fake Model B result
    b.model, b.u_bonded = "two-body", None
    x3b = np.linspace(0.0, case.h, 4)
    X2, X3 = np.meshgrid(b.x2, x3b, indexing="ij")
    v = np.repeat(res.u[:, :, -1:], 4, axis=2) * 1.05
    b.body = dict(x3=x3b, v=v, X=case.chart().X(X2, X3), U_cart=v, slip=res.contact["gap"])
    b.contact["traction"] = b.contact.pop("traction_T")
    b.contact["pressure"] = b.contact.pop("traction_N")
    del b.contact["multiplier"]
    return res, b


def png_size(path):
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


def check_pair(paths, figsize):
    assert len(paths) == 2
    png, pdf = paths
    assert png.suffix == ".png" and pdf.suffix == ".pdf"
    assert png.stat().st_size > 1000
    assert png_size(png) == (round(figsize[0] * plot.DPI), round(figsize[1] * plot.DPI))
    assert pdf.read_bytes()[:4] == b"%PDF"
    assert not list(png.parent.glob("*.part"))


def test_plot_result_both_models(results, tmp_path):
    for res in results:
        paths = plot.plot_result(res, tmp_path / "figs")
        names = [p.name for p in paths]
        assert names == [f"{res.model}_fields.png", f"{res.model}_fields.pdf",
                         f"{res.model}_contact.png", f"{res.model}_contact.pdf"]
        check_pair(paths[:2], plot.FIGSIZE_FIELDS)
        check_pair(paths[2:], plot.FIGSIZE_CONTACT)
    if "matplotlib.pyplot" in sys.modules:     # nothing left open in pyplot
        assert sys.modules["matplotlib.pyplot"].get_fignums() == []


def test_plot_contact_suffix_and_no_intervals(results, tmp_path):
    res = copy.deepcopy(results[0])
    res.contact["state"] = np.zeros_like(res.contact["state"])   # all bonded
    paths = plot.plot_contact(res, tmp_path / "c.png")           # suffix is stripped
    assert paths == [tmp_path / "c.png", tmp_path / "c.pdf"]
    check_pair(paths, plot.FIGSIZE_CONTACT)


def test_plot_sweep_variants(tmp_path):
    nan = math.nan
    table = {"values": [0.05, 0.1, 0.2, None, 0.8], "rel_u2": [1e-1, 3e-2, None, 1e-2, 2e-3],
             "rel_u3": [2e-1, nan, 1e-2, 1e-2, "failed"]}
    check_pair(plot.plot_sweep(table, tmp_path / "s1", "h", log=True), plot.FIGSIZE_SWEEP)
    rows = [{"value": 1.0, "rel_u2": 0.1, "rel_u3": 0.2}, None,
            {"value": 2.0, "rel_u2": None, "rel_u3": 0.1}, {"value": -1.0, "rel_u2": 0.0}]
    check_pair(plot.plot_sweep(rows, tmp_path / "s2", "nu_F", logy=False), plot.FIGSIZE_SWEEP)
    failed = {"values": [1, 2], "rel_u2": [None, None], "rel_u3": [nan, nan]}
    check_pair(plot.plot_sweep(failed, tmp_path / "s3", "E", log=True), plot.FIGSIZE_SWEEP)
    with pytest.raises(ValueError, match="values"):
        plot.plot_sweep({"rel_u2": [1]}, tmp_path / "s4", "E")


def test_missing_matplotlib_is_actionable(results, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    with pytest.raises(ImportError, match=r"shellfriction\[plot\]"):
        plot.plot_fields(results[0], tmp_path / "f")
    assert list(tmp_path.iterdir()) == []
