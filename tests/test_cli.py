"""The command-line tool's main job writes its figures and tables, consistent with the API."""

import pandas as pd
import pytest

import tirering as tr
from tirering.cli import main


def test_reproduce_writes_figures_and_summary(tmp_path, tire):
    out = tmp_path / "results"
    assert main(["reproduce", "--out", str(out), "--quiet"]) == 0
    for name in (
        "fig3_contact_pressure.png",
        "load_deflection.png",
        "summary.csv",
        "load_deflection.csv",
        "natural_frequencies.csv",
        "fig3_contact_pressure.csv",
    ):
        assert (out / name).stat().st_size > 0, name
    summary = pd.read_csv(out / "summary.csv").set_index("quantity")
    assert summary.loc["f_0", "value"] == pytest.approx(31.09, abs=0.006)
    direct = tr.solve_contact(tire, 4000.0)
    assert summary.loc["deflection_4kN", "value"] == pytest.approx(direct.deflection, rel=1e-9)
    assert summary.loc["fx_4kN_120kmh", "value"] < 0


def test_cli_reports_bad_input(capsys):
    assert main(["contact", "--load", "-5"]) == 2
    assert "ParameterError" in capsys.readouterr().err
