"""The command-line tool's main job writes its figures and tables, consistent with the API."""

import pandas as pd
import pytest

import tirering as tr
from tirering.cli import main

FIGURES = (
    "fig3_contact_pressure.png",
    "load_deflection.png",
    "fig4a_runout.png",
    "fig4b_radial_force.png",
    "fig5_unbalance_vs_speed.png",
    "fig6_fx_fz_diagram.png",
    "fig7_runout_unbalance_vs_speed.png",
    "fig7b_crossover_vs_angle.png",
)
TABLES = ("summary.csv", "speed_sweep.csv", "load_deflection.csv", "natural_frequencies.csv")


def test_reproduce_writes_figures_and_summary(tmp_path, tire):
    out = tmp_path / "results"
    assert main(["reproduce", "--out", str(out), "--quiet", "--speeds", "80,120"]) == 0
    for name in FIGURES + TABLES:
        assert (out / name).stat().st_size > 0, name
    summary = pd.read_csv(out / "summary.csv").set_index("quantity")
    assert summary.loc["f_0", "value"] == pytest.approx(31.09, abs=0.006)
    assert summary.loc["deflection_4kN", "value"] == pytest.approx(
        tr.solve_contact(tire, 4000.0).deflection, rel=1e-9
    )
    direct = tr.simulate(tire, 120.0, unbalance=tr.Unbalance(0.015))
    assert summary.loc["unbalanced_fx_h1_pp_120", "value"] == pytest.approx(
        direct.harmonics("fx").peak_to_peak[0], rel=1e-6
    )
    assert summary.loc["failed_runs", "value"] == 0
    sweep = pd.read_csv(out / "speed_sweep.csv")
    assert set(sweep.speed_kmh) == {80.0, 120.0} and sweep.ok.all()


def test_cli_reports_bad_input(capsys):
    assert main(["contact", "--load", "-5"]) == 2
    assert "ParameterError" in capsys.readouterr().err
