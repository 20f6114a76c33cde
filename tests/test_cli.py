"""The command-line tool's main job writes its figures and tables, consistent with the API."""

import argparse
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import tirering as tr
from tirering.cli import build_parser, main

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


def test_reproduce_writes_figures_and_summary(tmp_path, tire, capsys):
    out = tmp_path / "results"
    assert main(["reproduce", "--out", str(out), "--quiet", "--speeds", "80,120"]) == 0
    for name in FIGURES + TABLES:
        assert (out / name).stat().st_size > 0, name
    said = capsys.readouterr().out.splitlines()[-1]
    assert str(out.resolve()) in said
    assert all(p.name in said for p in out.iterdir())  # every file written is named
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


def _fails(capsys, argv, *words):
    """``main(argv)`` exits 2 with one ``tirering: error:`` line naming ``words``."""
    assert main(argv) == 2, argv
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("tirering: error: "), captured.err
    assert "Traceback" not in captured.err and captured.out == ""
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


def test_cli_reports_bad_input(capsys):
    _fails(capsys, ["contact", "--load", "-5"], "--load")


@pytest.mark.parametrize(
    "argv, words",
    [
        (["contact", "--speed-kmh", "-50"], ["--speed-kmh", "km/h"]),
        (["contact", "--speed-kmh", "nan"], ["--speed-kmh"]),
        (["contact", "--load", "abc"], ["--load", "abc"]),
        (["contact", "--load", "inf"], ["--load"]),
        (["contact", "--load", "1e6"], []),  # bottoms out (core7: names `load`)
        (["contact", "--bogus"], ["--bogus"]),
        (["frequencies", "--speed-kmh", "1e6"], ["--speed-kmh", "400"]),
        (["frequencies", "--n-max", "10000000"], ["--n-max"]),
        (["frequencies", "--n-max", "-1"], ["--n-max"]),
        (["frequencies", "--n-max", "2.5"], ["--n-max"]),
        ([], ["COMMAND"]),
        (["nonsense"], ["nonsense"]),
        (["harmonics"], ["non-uniformity"]),
        (["harmonics", "--runout-mm", "0.2", "--speeds", "0,60"], ["--speeds"]),
        (["harmonics", "--runout-mm", "0.2", "--speeds", ""], ["--speeds"]),
        (["harmonics", "--runout-mm", "0.2", "--speeds", "60,,80"], ["--speeds"]),
        (["harmonics", "--runout-mm", "0.2", "--method", "magic"], ["--method"]),
        (["harmonics", "--runout-mm", "20", "--method", "fast"], ["runout", "h0"]),
        (["harmonics", "--unbalance-kg", "15"], ["--unbalance-kg"]),
        (["harmonics", "--counterbalance", "--runout-mm", "0.1"], ["--counterbalance"]),
        (["harmonics", "--stiffness-variation", "2"], ["--stiffness-variation"]),
        (["harmonics", "--runout-mm", "0.2", "--case", "none.toml"], ["--case"]),
        (["harmonics", "--case", "none.toml"], ["none.toml"]),
        (["montecarlo", "missing-study.toml", "--out", "x.parquet"], ["missing-study.toml"]),
        (["montecarlo", "missing-study.toml"], ["--out"]),
    ],
)
def test_every_mistake_is_one_line_and_exit_2(capsys, argv, words):
    _fails(capsys, argv, *words)


@pytest.mark.parametrize("command", ["contact", "frequencies", "harmonics", "reproduce"])
def test_bad_tire_files_are_one_line(capsys, tmp_path, command):
    extra = ["--runout-mm", "0.1", "--method", "fast"] if command == "harmonics" else []
    extra += ["--out", str(tmp_path / "out")] if command == "reproduce" else []
    _fails(capsys, [command, "--tire", str(tmp_path / "none.toml"), *extra], "none.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[tire\nb = ")
    _fails(capsys, [command, "--tire", str(bad), *extra], "bad.toml")
    empty = tmp_path / "empty.toml"
    empty.write_text("")
    _fails(capsys, [command, "--tire", str(empty), *extra], "tire")
    binary = tmp_path / "binary.toml"
    binary.write_bytes(b"\xff\xfe\x00[tire]")
    _fails(capsys, [command, "--tire", str(binary), *extra])
    wrong = tmp_path / "wrong.toml"
    wrong.write_text("[tire]\nb = 'wide'\n")
    _fails(capsys, [command, "--tire", str(wrong), *extra])
    tir = tmp_path / "empty.tir"
    tir.write_text("")
    _fails(capsys, [command, "--tire", str(tir), *extra])
    _fails(capsys, [command, "--tire", str(tmp_path), *extra])
    assert not (tmp_path / "out").exists()


def test_reproduce_with_a_failing_speed_writes_nothing(capsys, tmp_path):
    out = tmp_path / "results"
    _fails(capsys, ["reproduce", "--out", str(out), "--quiet", "--speeds", "0,10"], "--speeds")
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []


def test_tire_option_takes_toml_and_tir_alike(capsys, tmp_path, tire):
    toml = tmp_path / "t.toml"
    toml.write_text(tire.replace(EI=3.0).to_toml())
    assert main(["frequencies", "--tire", str(toml), "--n-max", "3"]) == 0
    out = capsys.readouterr().out
    f = tr.natural_frequencies(tire.replace(EI=3.0), n_max=3)
    assert f"{f.f_rot_fwd[3]:.6f}" in out
    tir = Path(__file__).parent / "data" / "small_rigid_ring.tir"
    assert main(["contact", "--tire", str(tir)]) == 0
    out = capsys.readouterr().out
    c = tr.solve_contact(tr.Tire.from_tir(tir), 4000.0)
    assert f"{c.deflection:.6g} m" in out


def _table(out):
    """The frequency table printed by ``frequencies`` as {n: [4 values]}."""
    rows = {}
    for line in out.splitlines()[2:]:
        parts = line.split()
        if parts and parts[0].isdigit():
            rows[int(parts[0])] = [float(x) for x in parts[1:]]
    return rows


def test_frequencies_are_reported_up_to_the_speed_bound(capsys, tire):
    """The help's bound (400 km/h) holds: past omega = w0_1 (~338 km/h here) the n = 1
    rotating-frame forward wave is w0_1 - omega < 0 (SPEC §3: S_1 = w0_1, a_1 = omega),
    printed with its sign and a note naming that speed; the fixed-frame frequencies stay
    positive with product w0_n^2."""
    assert main(["frequencies", "--n-max", "6"]) == 0
    rest = _table(capsys.readouterr().out)
    w0 = {n: 2 * math.pi * rest[n][0] for n in rest}
    assert rest[1][0] == pytest.approx(45.76, abs=0.01)  # SPEC §3's f_1
    v_c = w0[1] * tire.free_radius * 3.6  # km/h, independent of units.KMH
    for v in (120.0, 300.0, 330.0, 400.0):
        assert main(["frequencies", "--n-max", "6", "--speed-kmh", f"{v:g}"]) == 0
        out = capsys.readouterr().out
        rows = _table(out)
        omega = v / 3.6 / tire.free_radius
        assert rows[1][0] == pytest.approx((w0[1] - omega) / (2 * math.pi), abs=2e-6)
        for n, (_, _, fix_fwd, fix_bwd) in rows.items():
            assert fix_fwd > 0 and fix_bwd > 0
            assert fix_fwd * fix_bwd == pytest.approx(rest[n][0] ** 2, rel=1e-5)
        if v < v_c:
            assert "note" not in out and all(min(r) > 0 for r in rows.values())
        else:
            assert rows[1][0] < 0 and all(min(r) > 0 for n, r in rows.items() if n != 1)
            assert f"above {v_c:.4g} km/h" in out
    _fails(capsys, ["frequencies", "--speed-kmh", "400.5"], "400")


def test_contact_prints_values_with_units(capsys, tire):
    assert main(["contact", "--load", "3000", "--speed-kmh", "50"]) == 0
    out = capsys.readouterr().out
    c = tr.solve_contact(tire, 3000.0, speed_kmh=50.0)
    assert f"Fz (load) = {c.fz:.6g} N" in out
    assert f"deflection = {c.deflection:.6g} m" in out
    assert f"omega = {c.omega:.6g} rad/s" in out and "speed = " not in out


def test_every_option_has_help_with_its_default():
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    for name, p in sub.choices.items():
        for action in p._actions:
            if isinstance(action, argparse._HelpAction):
                continue
            assert action.help, (name, action.dest)
            assert "default" in action.help or action.required or not action.option_strings, (
                name,
                action.dest,
                action.help,
            )


def test_harmonics_fast_matches_the_api_and_writes_csv(capsys, tmp_path, tire):
    csv = tmp_path / "h.csv"
    argv = ["harmonics", "--method", "fast", "--speeds", "40,100", "--orders", "3", "--quiet"]
    argv += ["--runout-mm", "0.2", "--runout-angle-deg", "30", "--unbalance-kg", "0.015"]
    argv += ["--unbalance-angle-deg", "90", "--counterbalance", "--csv", str(csv)]
    assert main(argv) == 0
    table = pd.read_csv(csv)
    assert len(table) == 2 * 3 * 3 and set(table.signal) == {"fz", "fx", "my"}
    for v in (40.0, 100.0):
        ref = tr.steady_harmonics(
            tire,
            v,
            runout=tr.Runout.harmonic(0.2e-3, math.radians(30)),
            unbalance=tr.Unbalance(0.015, math.pi / 2),
            counterbalance=True,
        )
        for s in ("fz", "fx"):
            h = ref.harmonics(s)
            got = table[(table.speed_kmh == v) & (table.signal == s)].set_index("order")
            np.testing.assert_allclose(got.peak_to_peak[1], h.peak_to_peak[0], rtol=1e-9)
            np.testing.assert_allclose(got.phase_deg[1], math.degrees(h.phase[0]), atol=1e-7)
    assert (table.phase_deg >= 0).all() and (table.phase_deg < 360).all()


def test_harmonics_case_file_equals_options(capsys, tmp_path):
    case = tmp_path / "case.toml"
    case.write_text(
        "mounting_angle_deg = 45\n"
        "[unbalance]\nmass_g = 15\nangle_deg = 90\n"
        "[[runout]]\norder = 1\namplitude_mm = 0.2\nangle_deg = 30\n"
        "[[runout]]\norder = 2\namplitude_m = 0.05e-3\nangle_deg = 10\n"
        "[[rim_runout]]\norder = 1\namplitude_mm = 0.1\nangle_deg = 0\n"
    )
    base = ["harmonics", "--method", "fast", "--speeds", "80", "--quiet", "--orders", "2"]
    assert main([*base, "--case", str(case), "--csv", str(tmp_path / "a.csv")]) == 0
    capsys.readouterr()
    a = pd.read_csv(tmp_path / "a.csv")
    ref = tr.steady_harmonics(
        tr.Tire.paper_205_55r16(),
        80.0,
        unbalance=tr.Unbalance(0.015, angle_deg=90),
        runout=tr.Runout.harmonics([(1, 0.2e-3, math.radians(30)), (2, 0.05e-3, math.radians(10))]),
        rim_runout=tr.Runout.harmonic(0.1e-3),
        mounting_angle=math.pi / 4,
    )
    got = a[a.signal == "fz"].set_index("order").peak_to_peak
    np.testing.assert_allclose(got, ref.harmonics("fz").peak_to_peak[:2], rtol=1e-9)
    bad = tmp_path / "bad.toml"
    for text, word in (
        ("[unbalance]\nmass_kg = 0.01\nangel_deg = 3\n", "angel_deg"),
        ("[[runout]]\norder = 1\n", "amplitude"),
        ("[[runout]]\norder = 1\namplitude = 0.5\n", "mm"),
        ("runout = 3\n", "runout"),
        ("speed = 3\n", "speed"),
        ("[unbalance]\nmass_kg = 0.01\nangle = 90\n", "deg"),
        ("[[runout]\n", "TOML"),
    ):
        bad.write_text(text)
        _fails(capsys, [*base, "--case", str(bad)], word)


def test_harmonics_csv_into_a_missing_folder_fails_before_work(capsys, tmp_path):
    target = tmp_path / "no" / "h.csv"
    _fails(capsys, ["harmonics", "--runout-mm", "0.2", "--csv", str(target)], "folder")
    assert not target.parent.exists()


def test_harmonics_time_stepping(capsys, tmp_path, tire):
    csv = tmp_path / "t.csv"
    argv = ["harmonics", "--speeds", "60", "--runout-mm", "0.2", "--quiet", "--orders", "1"]
    assert main([*argv, "--csv", str(csv)]) == 0
    t = pd.read_csv(csv)
    fast = tr.steady_harmonics(tire, 60.0, runout=tr.Runout.harmonic(0.2e-3))
    fz = float(t[t.signal == "fz"].peak_to_peak.iloc[0])
    assert fz == pytest.approx(fast.harmonics("fz").peak_to_peak[0], rel=0.02)


def test_identify_plot_format_checked_before_any_work(capsys, tmp_path):
    meas = tmp_path / "m.csv"
    meas.write_text("speed_kmh,signal,order,peak_to_peak,phase\n60,fz,1,100,1.0\n")
    _fails(capsys, ["identify", str(meas), "--plot", str(tmp_path / "x.txt")], "--plot", ".png")
    assert not (tmp_path / "x.txt").exists()


def test_progress_bars_only_on_a_terminal(monkeypatch):
    """A failing command in a pipe or a log answers in one line: no bar is drawn when
    stderr is not a terminal (pytest's capture is not one), and --quiet always wins."""
    from tirering.cli import show_progress

    args = build_parser().parse_args(["harmonics", "--runout-mm", "0.2"])
    assert show_progress(args) is False
    monkeypatch.setattr("sys.stderr.isatty", lambda: True)
    assert show_progress(args) is True
    args = build_parser().parse_args(["harmonics", "--runout-mm", "0.2", "--quiet"])
    assert show_progress(args) is False


def _files(folder):
    return sorted(p.relative_to(folder) for p in folder.rglob("*"))


@pytest.mark.parametrize(
    ("argv", "flag"),
    [
        (["frequencies", "--tire", "{d}"], "--tire"),
        (["harmonics", "--case", "{d}"], "--case"),
        (["montecarlo", "{d}", "--out", "{t}/o"], "study"),
        (["identify", "{d}"], "measurements"),
        (["identify", "{m}", "--known-runout", "{d}"], "--known-runout"),
        (["fit", "{d}", "--out", "{t}/t.toml"], "TARGETS"),
        (["fit", "--tir", "{d}", "--out", "{t}/t.toml"], "--tir"),
        (["fit", "{m}", "--start", "{d}", "--out", "{t}/t.toml"], "--start"),
    ],
)
def test_a_folder_given_for_an_input_file_is_named(capsys, tmp_path, argv, flag):
    """Each input file flag answers a folder with "is a folder, not a file" (not "no such
    file"), and nothing is written."""
    d = tmp_path / "folder"
    d.mkdir()
    m = tmp_path / "m.csv"
    m.write_text("speed_kmh,signal,order,peak_to_peak\n60,fz,1,10\n")
    before = _files(tmp_path)
    argv = [a.format(d=d, t=tmp_path, m=m) for a in argv]
    _fails(capsys, argv, flag, "is a folder, not a file")
    assert _files(tmp_path) == before


def test_wrong_kinds_of_output_are_refused_before_any_work(capsys, tmp_path):
    """A .tir flag given another file, a figure in a format matplotlib cannot write, a
    study dataset onto an existing file or an unknown URL protocol: one error line,
    nothing written."""
    other = tmp_path / "t.toml"
    other.write_text("[tire]\n")
    m = tmp_path / "m.csv"
    m.write_text("speed_kmh,signal,order,peak_to_peak\n60,fz,1,10\n")
    study = Path(__file__).parents[1] / "examples" / "study.toml"
    before = _files(tmp_path)
    _fails(capsys, ["fit", "--tir", str(other), "--out", str(tmp_path / "o.toml")], "not a .tir")
    _fails(capsys, ["identify", str(m), "--plot", str(tmp_path / "f.txt")], "--plot", ".png")
    _fails(
        capsys, ["montecarlo", str(study), "--out", str(m), "--n", "10"], "--out", "not a folder"
    )
    _fails(capsys, ["montecarlo", str(study), "--out", "nosuch://x/y", "--n", "10"], "nosuch")
    assert _files(tmp_path) == before


def test_runout_mm_refusal_speaks_mm_without_a_metres_hint(capsys):
    # 13 mm exceeds the tread thickness (12.5 mm): the answer is in the flag's unit
    assert main(["harmonics", "--runout-mm", "13", "--method", "fast"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("tirering: error: --runout-mm: 13 mm") and "12.5 mm" in err
    assert "looks like mm" not in err and "metres" not in err


def test_contact_window_edge_names_no_missing_cli_option(capsys):
    assert main(["contact", "--load", "1e6"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "`window`" not in err and "--load" in err


# ---------------------------------------------------------------- the front door

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.mark.parametrize(
    "argv, words",
    [
        (["contact", "--drum-radius", "427"], ["--drum-radius", "looks like mm", "0.427"]),
        (["fit", "--tir", "x.tir", "--out", "t.toml", "--drum-radius", "854"], ["0.854"]),
        (
            ["harmonics", "--unbalance-kg", "0.015", "--unbalance-angle-deg", "1e9"],
            ["--unbalance-angle-deg", "360"],
        ),
        (["harmonics", "--runout-mm", "0.2", "--runout-angle-deg", "-400"], ["-360"]),
        (["contact", "--load", "4"], ["--load", "looks like kN", "--load 4000"]),
        (["harmonics", "--runout-mm", "0.2", "--load", "4"], ["--load", "kN"]),
        (["harmonics", "--unbalance-kg", "15"], ["--unbalance-kg", "grams", "0.015"]),
        (
            ["identify", "m.csv", "--known-unbalance-kg", "15"],
            ["--known-unbalance-kg", "grams", "0.015"],
        ),
    ],
)
def test_a_value_in_the_wrong_unit_is_one_line_with_the_fix(capsys, argv, words):
    _fails(capsys, argv, *words)


def test_a_rerun_into_another_run_names_the_flag_and_its_old_value(capsys, tmp_path):
    out = tmp_path / "s"
    study = str(EXAMPLES / "study.toml")
    assert main(["montecarlo", study, "--out", str(out), "--n", "40", "--quiet"]) == 0
    capsys.readouterr()
    before = sorted(p.name for p in out.rglob("*"))
    line = _fails(capsys, ["montecarlo", study, "--out", str(out), "--n", "50", "--quiet"])
    assert "--n 40" in line and "50" in line, line
    line = _fails(capsys, ["montecarlo", study, "--out", str(out), "--n", "40", "--seed", "3"])
    assert "--seed 0" in line, line
    assert sorted(p.name for p in out.rglob("*")) == before


def test_montecarlo_names_every_file_it_writes(capsys, tmp_path):
    out = tmp_path / "s"
    assert main(["montecarlo", str(EXAMPLES / "study.toml"), "--out", str(out), "--n", "40"]) == 0
    said = capsys.readouterr().out
    written = [p for p in tmp_path.iterdir() if p != out]
    assert {p.name for p in written} == {"s_exceedance.csv", "s_exceedance.png", "s_histogram.png"}
    for p in [out, *written]:
        assert str(p.resolve()) in said, p


def test_dask_missing_is_one_line_with_the_fix(capsys, tmp_path, monkeypatch):
    import sys

    for name in list(sys.modules):
        if name == "dask" or name.startswith("dask."):
            monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "dask", None)
    out = tmp_path / "s"
    argv = ["montecarlo", str(EXAMPLES / "study.toml"), "--out", str(out), "--scheduler", "x:1"]
    _fails(capsys, argv, "--scheduler", "pip install 'tirering[dask]'")
    assert not out.exists()


def _targets_file(tmp_path, bad_line):
    """A targets CSV (header on line 1, a blank line 3) whose line ``bad_line`` holds a
    negative deflection."""
    lines = [
        "quantity,value,load",
        "deflection,0.017,4000",
        "",
        "contact_length,0.115,4000",
        "deflection,0.020,5000",
    ]
    q, _, load = lines[bad_line - 1].split(",")
    lines[bad_line - 1] = f"{q},-1.0,{load}"
    path = tmp_path / "targets.csv"
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.mark.parametrize("bad_line", [2, 4, 5])
def test_a_bad_target_row_is_named_by_its_line_in_the_file(capsys, tmp_path, bad_line):
    path = _targets_file(tmp_path, bad_line)
    line = _fails(capsys, ["fit", str(path), "--out", str(tmp_path / "t.toml")], "value")
    assert f"line {bad_line}," in line, line


def _closed_stdout(argv, cwd):
    """Run the CLI with a stdout whose reader has gone (as ``| head`` after its lines)."""
    import os
    import subprocess
    import sys

    read, write = os.pipe()
    os.close(read)
    try:
        p = subprocess.run(
            [sys.executable, "-m", "tirering.cli", *argv],
            cwd=cwd,
            stdout=write,
            stderr=subprocess.PIPE,
            text=True,
            timeout=300,
        )
    finally:
        os.close(write)
    return p


def test_a_closed_pipe_is_harmless(tmp_path):
    p = _closed_stdout(["contact", "--load", "4000"], tmp_path)
    assert p.returncode == 0 and p.stderr == "", p.stderr
    argv = [
        str(EXAMPLES / "measurements.csv"),
        "--known-runout",
        str(EXAMPLES / "laser.csv"),
        "--predict",
        "20:240:110",
        "--out",
        "f.csv",
        "--plot",
        "f.png",
    ]
    p = _closed_stdout(["identify", *argv], tmp_path)
    assert p.returncode == 0 and p.stderr == "", p.stderr
    assert pd.read_csv(tmp_path / "f.csv").speed_kmh.nunique() == 3
    assert (tmp_path / "f.png").stat().st_size > 0


def test_both_directions_fit_80_columns(capsys, tmp_path):
    csv = tmp_path / "h.csv"
    argv = ["harmonics", "--runout-mm", "0.2", "--unbalance-kg", "0.015", "--method", "fast"]
    assert main([*argv, "--both-directions", "--csv", str(csv)]) == 0
    lines = capsys.readouterr().out.splitlines()
    table = lines[1:-1]  # between the title line and the "wrote" line
    assert len(table) == 1 + 3 * 5 and all(len(t) <= 80 for t in table), max(map(len, table))
    full = pd.read_csv(csv)  # the file keeps every column
    assert {"mean_forward", "overall_peak_to_peak_reverse"} <= set(full.columns)
    row = full[(full.signal == "fz") & (full.order == 1)].iloc[0]
    assert f"{row.peak_to_peak_forward:.5g}" in table[1]


def test_solve_contact_at_0_kmh_is_at_rest(tire):
    a = tr.solve_contact(tire, 4000.0, speed_kmh=0.0)
    b = tr.solve_contact(tire, 4000.0)
    assert a.omega == 0.0
    for name in ("deflection", "fx", "fz", "my", "effective_radius", "contact_length"):
        assert getattr(a, name) == getattr(b, name), name
    np.testing.assert_array_equal(a.pressure, b.pressure)


def test_a_one_speed_forecast_plot_marks_its_point():
    from tirering.plot import uniformity_forecast

    fc = pd.DataFrame(
        {
            "speed_kmh": [120.0, 120.0],
            "signal": ["fz", "fx"],
            "order": [1, 1],
            "direction": ["forward", "forward"],
            "peak_to_peak": [60.0, 100.0],
            "sd_peak_to_peak": [2.0, 3.0],
        }
    )
    fig = uniformity_forecast(fc)
    lines = [ln for ln in fig.axes[0].get_lines() if "forecast" in str(ln.get_label())]
    assert len(lines) == 2 and all(ln.get_marker() not in (None, "", "None") for ln in lines)


def test_identify_example_writes_no_figure_unless_asked(tmp_path, monkeypatch):
    """``python docs/identify_example.py`` leaves the tracked figure alone; ``--out``
    writes the figure there (the time-stepping sweep swapped for the fast solver here)."""
    import functools
    import importlib.util
    import types

    root = Path(__file__).resolve().parents[1]
    spec = importlib.util.spec_from_file_location(
        "identify_example", root / "docs/identify_example.py"
    )
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    fast = types.SimpleNamespace(**{n: getattr(tr, n) for n in tr.__all__})
    fast.speed_sweep = functools.partial(tr.speed_sweep, method="fast")
    monkeypatch.setattr(mod, "tr", fast)
    monkeypatch.setattr(mod, "separation_table", lambda tire: "")
    monkeypatch.chdir(tmp_path)
    tracked = root / "docs" / "fig_identify_forecast.png"
    before = tracked.stat().st_mtime_ns, tracked.read_bytes()
    mod.main([])
    assert (tracked.stat().st_mtime_ns, tracked.read_bytes()) == before
    assert list(tmp_path.iterdir()) == []
    mod.main(["--out", str(tmp_path / "f.png")])
    assert (tmp_path / "f.png").stat().st_size > 0
