"""The worked examples under examples/, run on their coarse grids.

examples/compression_garment.py: a stocking (a closed fabric tube prestretched 8.5 %) on the
ankle's cross-section given by points over skin, fat and muscle, both models, plus a 3D leg
segment and the equivalent circle. examples/capstan_strip.py: the open strip of a capstan test
at load ratios around Euler-Eytelwein's bound.

The stored numbers below were measured by running the examples on their coarse grids and are
kept as a regression check; they must stay where they are for reasons the tests check as well,
against closed forms: Lamé's compound cylinder on the equivalent circle (tests/garment_forms.py,
an implementation independent of the example's own), Laplace's law p = κT where the fabric
sticks, the pressure's gradation from the ankle up, the capstan law along the sliding strip and
the coefficient the capstan test infers.
"""

from __future__ import annotations

import contextlib
import io
import math
import runpy
from pathlib import Path

import numpy as np
import pytest

from garment_forms import ring

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

#: measured on the coarse grids (see the module docstring)
GARMENT = dict(p_mean_mmHg=20.186579, p_max_mmHg=27.510948, p_min_mmHg=13.44225,
               T_mean=96.785061, leg_p_ankle_mmHg=19.881305, leg_p_min_mmHg=15.050235,
               limiting_fraction_A=0.544728)
CAPSTAN = dict(T_top=36.47721, sliding_fraction=0.9875)


def _run(name, tmp_path_factory, plot=True):
    mod = runpy.run_path(str(EXAMPLES / f"{name}.py"))
    out = tmp_path_factory.mktemp(name)
    buf = io.StringIO()
    args = ["--grid", "coarse", "--out", str(out)] + ([] if plot else ["--no-plot"])
    with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(io.StringIO()):
        res = mod["main"](args)
    return mod, res, buf.getvalue(), out


@pytest.fixture(scope="module")
def garment(tmp_path_factory):
    return _run("compression_garment", tmp_path_factory)


@pytest.fixture(scope="module")
def capstan(tmp_path_factory):
    return _run("capstan_strip", tmp_path_factory, plot=False)


# ----------------------------------------------------------------------------- the garment
def test_garment_numbers_stay_where_the_physics_puts_them(garment):
    mod, res, text, _ = garment
    sm, r = res["summary"], res["result"]
    for key, value in GARMENT.items():
        assert sm[key] == pytest.approx(value, rel=1e-4), key
    # the equivalent circle against the compound cylinder of tests/garment_forms.py
    c = r["circle_case"]
    cf = ring(c.a, mod["TISSUE_LAYERS"], E=c.E, nu=c.nu, h=c.h, s=c.prestretch)
    assert sm["circle_p"] == pytest.approx(cf["p"], rel=0.01)
    assert sm["circle_T"] == pytest.approx(cf["T"], rel=0.01)
    assert sm["circle_u3"] == pytest.approx(cf["w"], rel=0.01)
    assert sm["circle_p_exact"] == pytest.approx(cf["p"], rel=1e-12)   # the example's own
    # Laplace's law where the fabric sticks (a membrane: p = κT node by node)
    stick = ~r["slide_B"]
    assert stick.sum() > 20 and sm["laplace_max_dev"] < 0.02
    # the pressure follows the curvature: its peak where the ankle is most curved (the section
    # is symmetric: both maxima tie to rounding, and either may be the argmax)
    assert np.corrcoef(r["p_B"], r["kappa"])[0, 1] > 0.95
    most_curved = r["x2"][np.isclose(r["kappa"], r["kappa"].max(), rtol=1e-9, atol=0)]
    peak = r["x2"][np.argmax(r["p_B"])]
    assert np.abs(most_curved - peak).min() <= 2 * np.diff(r["x2"])[0]
    # graduated compression: the ankle (x1 = -15 cm) carries the most, the class is at the ankle
    assert sm["leg_p_ankle_mmHg"] == pytest.approx(r["leg_p"].max())
    assert sm["leg_p_min_mmHg"] < 0.8 * sm["leg_p_ankle_mmHg"]
    assert sm["class_of_mean"] == mod["ral_class"](sm["p_mean_mmHg"]) == "I"
    assert r["A"].warnings == r["B"].warnings == r["leg"].warnings == []


def test_garment_table_and_figure(garment):
    mod, res, text, out = garment
    lines = text.splitlines()
    assert lines[1].split()[:4] == ["x2", "(deg)", "R", "(cm)"]
    rows = [ln for ln in lines if ln[:8].strip().lstrip("-").replace(".", "").isdigit()]
    assert len(rows) == 16
    top = next(ln for ln in rows if ln.split()[0] == "0.0").split()
    assert float(top[3]) == pytest.approx(res["result"]["p_B"][16], abs=0.006)
    assert f"mean pressure {res['summary']['p_mean_mmHg']:.2f} mmHg (RAL class I)" in text
    assert "Lame's compound cylinder" in text
    png = out / "compression_garment.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000
    assert (out / "compression_garment.pdf").read_bytes()[:4] == b"%PDF"


def test_ral_classes():
    mod = runpy.run_path(str(EXAMPLES / "compression_garment.py"))
    ral = mod["ral_class"]
    assert [ral(v) for v in (10, 18, 20, 22, 25, 33, 40, 47, 60)] == [
        "below I", "I", "I", "between I and II", "II", "between II and III", "III",
        "between III and IV", "IV"]


# ------------------------------------------------------------------- the measured lower leg
CALF = Path(__file__).resolve().parents[1] / "examples" / "measured_calf.py"
#: measured by running examples/measured_calf.py on its coarse grid (7 x 25 x 5 x 3)
CALF_STORED = dict(calf=23.8066, ankle=34.7392, slide=0.70270)


def test_measured_calf_example(tmp_path):
    """The leg from contours (surface = contours): the published calf girth is the first
    contour's perimeter; the narrower ankle gets the higher pressure; on top the pressure is
    Laplace's law of the garment's own tension there; the stored numbers stay."""
    mod = runpy.run_path(str(CALF))
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        res = mod["main"](["--out", str(tmp_path), "--no-plot"])
    r, rows = res["result"], res["rows"]
    assert r.solver.status == "converged" and "slides over the skin" in buf.getvalue()
    P = mod["calf_points"]()
    first = P[P[:, 0] == 0.0][:, 1:]
    closed = np.vstack([first, first[:1]])
    girth = np.sum(np.hypot(*np.diff(closed, axis=0).T))
    assert girth == pytest.approx(mod["CALF_GIRTH"], rel=2e-3)      # the polygon of 36 points
    assert rows["ankle"]["p_top_mmHg"] > 1.3 * rows["calf"]["p_top_mmHg"]
    for v in rows.values():
        assert v["p_top_mmHg"] == pytest.approx(v["laplace_mmHg"], rel=0.05)
        assert v["T_top"] < mod["GARMENT_TENSION"]          # friction holds some back
    assert rows["calf"]["p_top_mmHg"] == pytest.approx(CALF_STORED["calf"], rel=1e-4)
    assert rows["ankle"]["p_top_mmHg"] == pytest.approx(CALF_STORED["ankle"], rel=1e-4)
    assert r.limiting_fraction() == pytest.approx(CALF_STORED["slide"], rel=1e-4)


# ----------------------------------------------------------------------------- the capstan test
def test_capstan_strip_infers_the_coefficient_and_follows_the_capstan_law(capstan):
    mod, res, text, _ = capstan
    sm, r = res["summary"], res["result"]
    for key, value in CAPSTAN.items():
        assert sm[key] == pytest.approx(value, rel=1e-4), key
    nu_F = mod["NU_F"]
    assert sm["held"] == [0.5, 0.9, 0.97] and sm["refused"] == [1.03]
    assert sm["nu_F_low"] <= nu_F < sm["nu_F_high"]
    assert sm["nu_F_low"] == pytest.approx(math.log(0.97) / math.pi + nu_F, rel=1e-12)
    # where the strip slides, T(θ) = T_max e^{-ν_F (π - θ)} (Euler-Eytelwein, a thin strip)
    assert sm["capstan_max_dev"] < 0.02
    # the refusal names the bound; Model A converges above it
    refused = [t for t in r["tries"] if not t["held"]][0]
    assert "exceeds the capstan bound" in refused["message"]
    assert sm["A_status_above"] == "converged"
    assert "slides off: no static equilibrium exists" in text
