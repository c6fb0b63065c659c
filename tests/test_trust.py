"""Trust (issue: nothing passes for a success): extreme values are either refused by the case's
stated ranges, naming the parameter and the reason, or solved in normalised units with finite
residuals and finite files; the normalisation is exact (scale invariance)."""

import json
import warnings

import numpy as np
import pytest

from shellfriction import Case, solve
from shellfriction.errors import ParameterError

GRID = dict(N2=31, N3=9, N3_body=5)


@pytest.mark.parametrize("kw, key", [
    (dict(h=1e-300), "h"), (dict(tau_0=1e308), "tau_0"), (dict(nu_F=1e-8), "nu_F"),
    (dict(E=1e20), "E"), (dict(E_bar=1e308), "E"), (dict(E=1e-300), "E"),
    (dict(f0_3=-1e300), "f0_3"), (dict(epsilon=1e-300), "epsilon"), (dict(a=1e-300), "a"),
    (dict(tau_axial=1e9, dim=3), "tau_axial")])
def test_values_that_once_crashed_are_refused_with_their_range(kw, key):
    """h = 1e-300 reported "converged" with a NaN residual, τ₀ = 1e308 blamed a missing clamp,
    ν_F = 1e-8, E = 1e20, Ē = 1e308 (Model A) and E = 1e-300 (Model B) crashed: each is now
    refused by the case in one line that names the parameter, the valid range and why."""
    with pytest.raises(ParameterError) as ei:
        Case(**GRID, **kw)
    assert ei.value.name == key
    msg = str(ei.value)
    assert "valid range" in msg and "\n" not in msg


@pytest.mark.parametrize("model", ["shell", "two-body"])
@pytest.mark.parametrize("kw", [
    dict(E_bar=1e12, E=1e14, tau_0=1e8, tau_max=1e8), dict(E_bar=1e-3, E=8e-3, tau_0=1e-9,
                                                          tau_max=1e-9),
    dict(nu_F=1e-6), dict(nu_F=1e6), dict(h=1e-9), dict(epsilon=1e-14), dict(E=1e-3 * 1000),
    dict(tau_0=1e6, tau_max=1e6)])
def test_extreme_but_valid_values_solve_with_finite_residuals(model, kw):
    warnings.simplefilter("ignore")
    r = solve(Case(**GRID, **kw), model=model)
    assert r.solver.status == "converged"
    assert all(np.isfinite(v) for v in r.solver.kkt.values())
    assert all(np.isfinite(v) for v in r.solver.residual_history)
    assert np.all(np.isfinite(r.u)) and np.abs(r.u).max() > 0
    json.dumps(r.summary(), allow_nan=False)


@pytest.mark.parametrize("model", ["shell", "two-body"])
def test_moduli_and_loads_scaled_together_give_the_same_displacements(model):
    """The problem depends on the loads over the moduli only (Model B's ε is a length, kept):
    E, Ē, τ all times 1e9 gives the same displacements; Model A is linear in the loads."""
    base = Case(**GRID)
    big = base.replace(E_bar=base.E_bar * 1e9, E=base.E * 1e9, tau_0=base.tau_0 * 1e9,
                       tau_max=base.tau_max * 1e9)
    a, b = solve(base, model=model), solve(big, model=model)
    np.testing.assert_allclose(b.u, a.u, rtol=0, atol=1e-10 * np.abs(a.u).max())
    np.testing.assert_allclose(b.contact["multiplier"], 1e9 * a.contact["multiplier"],
                               rtol=0, atol=1e-10 * 1e9 * np.abs(a.contact["multiplier"]).max())
    if model == "shell":
        c = solve(base.replace(tau_0=1e-7, tau_max=1e-7), model=model)
        np.testing.assert_allclose(c.u, 1e-7 * a.u, rtol=0, atol=1e-17 * np.abs(a.u).max())
        assert np.array_equal(c.contact["state"], a.contact["state"])
