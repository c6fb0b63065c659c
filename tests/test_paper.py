"""The comparison study: the paper's six trend claims on a coarse grid, the report, the files."""

import json
from dataclasses import replace

import numpy as np
import pytest

from shellfriction import Case
from shellfriction.cli import main
from shellfriction.paper import CLAIMS, check_claims, run_paper, trend

COARSE = dict(N2=41, N3=9, N3_body=5)

# a few values per sweep, spanning the paper's ranges (ν = δν·ν̄ < ½, δb inside the valid range)
SWEEPS = {"nu_F": [0.1, 0.5, 2.0, 10.0], "delta_tau": [1.0, 2.0, 3.0, 4.0],
          "delta_h": [1 / 32, 1 / 16, 1 / 8, 1 / 4], "delta_E": [1.0, 4.0, 16.0, 64.0],
          "delta_nu": [0.4, 0.9, 1.4, 1.9], "delta_b": [0.8, 1.0, 1.4, 1.8]}


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    rep = run_paper(out, base=replace(Case(), **COARSE), sweeps=SWEEPS, workers=2,
                    progress=False)
    return out, rep


@pytest.mark.parametrize("fig,param,sign,claim", CLAIMS)
def test_trend_claims_of_the_paper(study, fig, param, sign, claim):
    """Each of the paper's claims (section 3.2) against the sweep data: the direction of the
    trend of both relative errors (a fitted slope of log error), not a tuned number."""
    _, rep = study
    (c,) = [c for c in rep["claims"] if c["param"] == param]
    for comp in ("u2", "u3"):
        assert c[comp]["sign"] == sign, (param, comp, c[comp])
    assert c["borne_out"]


def test_report_and_files(study):
    out, rep = study
    for fig in (4, 5):
        for kind in ("fields", "contact"):
            assert (out / f"fig{fig}_{kind}.png").stat().st_size > 10_000
            assert (out / f"fig{fig}_{kind}.pdf").read_bytes()[:4] == b"%PDF"
        assert (out / f"fig{fig}_contact.csv").exists()
    for fig, param, _, _ in CLAIMS:
        assert (out / f"fig{fig}_{param}.png").exists()
        assert len((out / f"fig{fig}_{param}.csv").read_text().splitlines()) == 1 + len(SWEEPS[param])
    text = (out / "report.md").read_text()
    assert "1.79e-04" in text and "borne out" in text
    assert json.loads((out / "report.json").read_text())["failed_cases"] == []
    assert 0 < rep["default_relative_error"]["u2"] < 1


def test_trend_helper_reads_direction():
    assert trend([1, 2, 3, 4], [4, 3, 2, 1])["sign"] == -1
    assert trend([1, 2, 3, 4], [1, 2, 3, 5])["sign"] == 1
    assert trend([1, 2], [1, 2])["sign"] == 0          # too few points to say
    t = {"nu_F": {"values": [0.1, 1, 10], "rel_u2": [0.3, 0.2, 0.1], "rel_u3": [0.3, None, 0.1]}}
    (c,) = check_claims(t)
    assert c["u2"]["sign"] == -1
    assert c["u3"]["n"] == 2 and c["u3"]["sign"] == 0    # a failed point leaves too few
    assert not c["borne_out"]


def test_compare_json_at_coarse_grid(capsys):
    rc = main(["compare", "--json", "--set", "N2=41", "--set", "N3=9", "--set", "N3_body=5"])
    assert rc == 0
    s = json.loads(capsys.readouterr().out)
    for comp in ("u2", "u3"):
        assert 0 < s["relative_error"][comp] < 1
        assert np.isfinite(s["max_norm_error"][comp])
    assert s["shell"]["model"] == "shell" and s["two_body"]["model"] == "two-body"
