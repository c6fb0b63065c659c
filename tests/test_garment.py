"""A garment's prestretch (``prestretch``, ``relaxed_circumference``): the eigenstrain of both
models, checked against the closed forms of tests/garment_forms.py (the membrane ring on the
annulus; Model B's thick ring exactly), Laplace's law on a closed ellipse with friction, nothing
sliding on a closed circle, the energy of the shell's eigenstrain, and the refusals."""

from __future__ import annotations

import math

import numpy as np
import pytest

from garment_forms import ring, thick_ring
from shellfriction import Case, solve
from shellfriction.errors import ParameterError
from shellfriction.models.model_a import assemble

RING = dict(wrap="closed", profile="circle", a=2.0, L=1.0)
ONE_LAYER = [(1.0, 1000.0, 0.25)]


def _closed_form(c, **kw):
    return ring(c.a, ONE_LAYER, E=c.E, nu=c.nu, h=c.h, s=c.prestretch, **kw)


# ----------------------------------------------------------------------------- Model A
@pytest.mark.parametrize("bending, surface", [("off", "lower"), ("on", "lower"), ("on", "mid")])
def test_model_a_prestretched_ring_matches_the_closed_form(bending, surface):
    """Mean pressure, hoop tension and u³ within 1 % of the closed form, the pressure uniform
    to rounding, no tangential displacement, nothing sliding; the membrane: p = T/R exactly."""
    c = Case(**RING, N2=32, N3=9, prestretch=0.1, bending=bending, shell_surface=surface,
             nu_F=0.05)
    r = solve(c, model="shell")
    ct = r.contact
    cf = _closed_form(c, bending=bending == "on", surface=surface)
    assert ct["u3"].mean() == pytest.approx(cf["w"], rel=0.01)
    assert ct["pressure"].mean() == pytest.approx(cf["p"], rel=0.01)
    assert ct["tension"].mean() == pytest.approx(cf["T"], rel=0.01)
    assert np.ptp(ct["pressure"]) < 1e-10 * cf["p"]
    assert np.abs(ct["u2"]).max() * c.a < 1e-12 * abs(cf["w"])
    assert np.all(ct["state"] == 0)
    if bending == "off":
        assert np.allclose(ct["pressure"], ct["tension"] / c.a, rtol=1e-9)
        assert np.allclose(ct["laplace"], ct["pressure"], rtol=1e-9)


def test_relaxed_circumference_is_the_prestretch():
    s = 0.08
    worn = 2 * math.pi * 2.0
    a = Case(**RING, N2=16, N3=5, prestretch=s, bending="off")
    b = Case(**RING, N2=16, N3=5, relaxed_circumference=worn / (1 + s), bending="off")
    assert b.hoop_eigenstrain() == pytest.approx(a.hoop_eigenstrain(), rel=1e-12)
    ra, rb = solve(a, model="shell"), solve(b, model="shell")
    assert np.allclose(rb.contact["pressure"], ra.contact["pressure"], rtol=1e-10)


def test_shell_eigenstrain_load_is_the_gradient_of_its_energy():
    """J(w) = ½ (Mw - ε⁰)ᵀ W (Mw - ε⁰) + bending: ∇J = K w - f_s with f_s the shell's load."""
    c = Case(wrap="closed", a=2.0, b=2.5, N2=16, N3=5, prestretch=0.1, tau_axial=0.0)
    S = assemble(c)
    sh = S.shell
    f = sh.load(0.0, 0.0)
    rng = np.random.default_rng(1)
    w = rng.standard_normal(sh.n_dofs) * 1e-3
    dw = rng.standard_normal(sh.n_dofs)

    def J(v):
        return sum(sh.energies(v))

    t = 1e-6
    fd = (J(w + t * dw) - J(w - t * dw)) / (2 * t)
    assert fd == pytest.approx(dw @ (sh.K @ w - f), rel=1e-6)
    assert np.abs(f).max() > 0


# ----------------------------------------------------------------------------- Model B
@pytest.mark.parametrize("element", ["q1", "q1p0m", "q2p1"])
def test_model_b_prestretched_thick_ring_is_exact(element):
    """The body as a plane-strain annulus with a hoop eigenstrain: Lamé's solution with the
    particular part C r ln r (garment_forms.thick_ring), at the discretisation error."""
    c = Case(**RING, N2=32, N3=9, N3_body=5, prestretch=0.1, element=element)
    r = solve(c, model="two-body")
    ct = r.contact
    cf = thick_ring(c.a, ONE_LAYER, E=c.E, nu=c.nu, h=c.h, s=c.prestretch)
    tol = 1e-5 if element == "q2p1" else 5e-4
    assert ct["u3"].mean() == pytest.approx(cf["w"], rel=tol)
    assert ct["pressure"].mean() == pytest.approx(cf["p"], rel=tol)
    assert ct["tension"].mean() == pytest.approx(cf["T"], rel=tol)
    assert np.all(ct["state"] == 0) and np.abs(ct["u2"]).max() < 1e-12


def test_model_b_thin_ring_is_the_membrane():
    c = Case(**RING, N2=32, N3=9, N3_body=3, prestretch=0.1, h=0.01)
    ct = solve(c, model="two-body").contact
    cf = _closed_form(c)
    for key, ref in (("u3", cf["w"]), ("pressure", cf["p"]), ("tension", cf["T"])):
        assert ct[key].mean() == pytest.approx(ref, rel=0.03), key
    # the membrane limit of the thick ring: the gap closes like h/R
    assert abs(ct["pressure"].mean() / cf["p"] - 1) < 0.5 * c.h / c.a


# ----------------------------------------------------------------------------- friction
@pytest.mark.parametrize("model", ["shell", "two-body"])
def test_nothing_slides_on_a_closed_circle(model):
    c = Case(**RING, N2=32, N3=5, N3_body=3, prestretch=0.1, h=0.02, nu_F=1e-3)
    ct = solve(c, model=model).contact
    assert np.all(ct["state"] == 0)


@pytest.mark.parametrize("model", ["shell", "two-body"])
def test_closed_ellipse_obeys_laplace_where_bonded_and_follows_the_curvature(model):
    c = Case(wrap="closed", a=2.0, b=3.5, E_bar=200.0, N2=64, N3=9, N3_body=3, prestretch=0.1,
             h=0.02, nu_F=0.02, bending="off")
    r = solve(c, model=model)
    ct = r.contact
    bonded = ct["state"] == 0
    assert bonded.any() and not bonded.all()          # it slides somewhere, holds elsewhere
    dev = np.abs(ct["pressure"] - ct["laplace"]) / np.abs(ct["laplace"])
    assert dev[bonded].max() < 0.02
    kappa = c.a * c.b / (c.b**2 * np.sin(r.x2)**2 + c.a**2 * np.cos(r.x2)**2) ** 1.5
    assert np.corrcoef(ct["pressure"], kappa)[0, 1] > 0.95
    assert ct["pressure"][np.argmax(kappa)] > 3 * ct["pressure"][np.argmin(kappa)]


# ----------------------------------------------------------------------------- refusals
def test_prestretch_refusals_name_the_key():
    with pytest.raises(ParameterError, match="'prestretch'"):
        Case(prestretch=-0.1)
    with pytest.raises(ParameterError, match="'relaxed_circumference'.*prestretch"):
        Case(**RING, prestretch=0.1, relaxed_circumference=10.0)
    with pytest.raises(ParameterError, match="'relaxed_circumference'.*12.566"):
        Case(**RING, relaxed_circumference=13.0)
    open_arc = Case(relaxed_circumference=5.0)          # the open arc's length is 2 pi
    assert open_arc.hoop_eigenstrain() == pytest.approx(5.0 / (2 * math.pi) - 1, rel=1e-9)


def test_open_arc_prestretch_adds_to_the_end_loads():
    """Bonded (the unconstrained solution u_bonded is linear): the prestretch's field adds to
    the end loads'."""
    base = dict(N2=41, N3=9)
    both = solve(Case(**base, prestretch=0.02), model="shell").u_bonded
    ends = solve(Case(**base), model="shell").u_bonded
    pre = solve(Case(**base, prestretch=0.02, tau_0=0.0, tau_max=0.0), model="shell").u_bonded
    assert np.allclose(both, ends + pre, rtol=0, atol=1e-12 * np.abs(both).max())


# ----------------------------------------------------------------------------- warnings
@pytest.mark.parametrize("model, who", [("shell", "the shell"),
                                        ("two-body", "the overlying body")])
def test_strain_beyond_ten_percent_warns_in_one_line(model, who):
    from shellfriction.errors import ModelRangeWarning

    c = Case(**RING, N2=16, N3=5, N3_body=3, prestretch=0.2)
    with pytest.warns(ModelRangeWarning, match=f"largest strain of {who}"):
        r = solve(c, model=model)
    assert any("10 %" in w and "\n" not in w for w in r.warnings)
    quiet = solve(Case(**RING, N2=16, N3=5, N3_body=3, prestretch=0.05), model=model)
    assert quiet.warnings == []
    with pytest.warns(ModelRangeWarning, match="strain of the foundation"):
        soft = solve(Case(**RING, N2=16, N3=5, N3_body=3, prestretch=0.05, E_bar=30.0),
                     model=model)
    assert any("strain of the foundation" in w for w in soft.warnings)


def test_negative_pressure_warns_outside_the_loaded_ends():
    from shellfriction.models.validity import check_result
    from shellfriction.models.model_a import foundation_grid

    c = Case(**RING, N2=16, N3=5, prestretch=0.05)
    r = solve(c, model="shell")
    assert r.warnings == []
    r.contact["pressure"][3] = -0.5
    with pytest.warns(UserWarning, match="negative at 1 of 16 contact nodes"):
        check_result(c, r, foundation_grid(c))
    o = Case(N2=21, N3=7, prestretch=0.02)                   # open: its ends are left out
    ro = solve(o, model="shell")
    ro.warnings.clear()
    ro.contact["pressure"][[0, -1]] = -1.0
    check_result(o, ro, foundation_grid(o))
    assert not any("negative" in w for w in ro.warnings)


# ----------------------------------------------------------------------------- summaries
@pytest.mark.parametrize("model", ["shell", "two-body"])
def test_summary_carries_the_garment_loads(model):
    c = Case(wrap="closed", a=2.0, b=3.0, N2=32, N3=5, N3_body=3, prestretch=0.05, nu_F=0.05,
             bending="off")
    s = solve(c, model=model).summary()
    ld = s["loads"]
    assert ld["units"]["pressure"] == "Pa" and ld["units"]["tension"] == "N/m"
    p = np.asarray(s["contact"]["pressure"])
    assert ld["pressure_max"]["value"] == p.max() and ld["pressure_min"]["value"] == p.min()
    assert abs(np.sin(ld["pressure_max"]["x2"])) < 1e-12   # the top or bottom: largest κ
    assert "loaded_end" not in ld["pressure_max"]                         # no ends
    assert min(p) < ld["pressure_mean"] < max(p)
    T = np.asarray(s["contact"]["tension"])
    assert T.min() <= ld["tension_mean"] <= T.max() and 0 <= ld["sliding_fraction"] <= 1
    assert {"pressure", "tension", "laplace", "u2", "u3", "state"} <= set(s["contact"])
    assert np.allclose(s["contact"]["laplace"][:3], solve(c, model=model).contact["laplace"][:3])


def test_open_arc_summary_flags_a_peak_at_a_loaded_end():
    r = solve(Case(N2=21, N3=7), model="shell")
    ld = r.summary()["loads"]
    p = r.contact["pressure"]
    assert ld["pressure_min"]["loaded_end"] is True and ld["pressure_min"]["value"] == p.min()
    assert ld["pressure_min_inner"]["value"] == p[1:-1].min()
    assert ld["pressure_max"]["loaded_end"] is False



def test_sweeps_tabulate_the_loads_and_the_json_carries_units(tmp_path, capsys):
    from shellfriction import sweep
    from shellfriction.cli.commands import main

    s = sweep(Case(**RING, N2=16, N3=5, prestretch=0.05), "prestretch", [0.02, 0.05],
              task="shell", workers=1, progress=False)
    t = s.table()
    assert t["pressure_mean"][1] > t["pressure_mean"][0] > 0
    assert t["tension_mean"][1] > t["tension_mean"][0] and t["sliding_fraction"] == [0.0, 0.0]
    assert main(["solve", "--set", "wrap=closed", "--set", "N2=16", "--set", "N3=5", "--set",
                 "prestretch=0.05", "--json", "--units", "mmHg", "-q"]) == 0
    import json

    ld = json.loads(capsys.readouterr().out)["loads"]
    assert ld["units"]["pressure"] == "Pa" and ld["in_units"]["units"] == "mmHg"
    assert ld["in_units"]["pressure_mean"] == pytest.approx(ld["pressure_mean"] / 133.322387415)


def test_q2p1_under_model_a_distributed_loads_warns():
    """Measured: the pressure's even-odd oscillation on a closed ring stays at 74 % of p."""
    from shellfriction.errors import ModelRangeWarning

    c = Case(**RING, N2=32, N3=9, prestretch=0.1, bending="off", element="q2p1")
    with pytest.warns(ModelRangeWarning, match="q2p1"):
        r = solve(c, model="shell")
    assert np.ptp(r.contact["pressure"]) > 0.5 * r.contact["pressure"].mean()
    assert solve(c.replace(element="q1p0m"), model="shell").warnings == []
