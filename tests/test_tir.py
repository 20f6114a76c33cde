"""MF-Tyre .tir property files: the rigid-ring group (``fit=False``, SPEC §8) and the
whole tire with the flexible ring fitted to the file's MF 6.1 characteristics (§11)."""

import math
from pathlib import Path

import pytest

import tirering as tr
from tirering.fit import vertical_stiffness_report
from tirering.tir import read_tir

DATA = Path(__file__).parent / "data"
#: MIT-licensed MF 6.1 property file vendored from MFeval.jl (LICENSE-MFeval_julia.txt)
SHARED = DATA / "MagicFormula61_Parameters.tir"
FIXTURE = DATA / "small_rigid_ring.tir"


def test_real_mf61_file_rigid_ring_only(tire):
    t = tr.Tire.from_tir(SHARED, fit=False)
    assert t.m_b == 7.0 and t.I_b == 0.6
    assert t.k_bx == pytest.approx(7.0 * (2 * math.pi * 80.0) ** 2, rel=1e-12)
    assert t.k_bz == t.k_bx
    assert t.k_bt == pytest.approx(0.6 * (2 * math.pi * 70.0) ** 2, rel=1e-12)
    assert (t.zeta_bx, t.zeta_bz, t.zeta_bt) == (0.04, 0.04, 0.04)
    # the flexible ring is the base tire, untouched
    for f in ("b", "R", "k_u", "k_v", "EI", "h0", "k_tread_n", "p0"):
        assert getattr(t, f) == getattr(tire, f)
    assert t.metadata["FNOMIN"] == 6752.0
    assert t.metadata["VERTICAL_STIFFNESS"] == pytest.approx(314931.2969)
    assert t.metadata["UNLOADED_RADIUS"] == 0.3943
    assert t.metadata["NOMPRES"] == 260000.0 and t.metadata["WIDTH"] == 0.255


def test_fixture_and_unknown_sections():
    sections = read_tir(FIXTURE)
    assert sections["SOME_UNKNOWN_SECTION"]["WHATEVER"] == 12.0
    assert sections["UNITS"]["LENGTH"] == "meter"
    t = tr.Tire.from_tir(FIXTURE, fit=False)
    assert t.m_b == 6.9 and t.zeta_bt == 0.05
    assert t.k_bt == pytest.approx(0.70656 * (2 * math.pi * 9.87) ** 2)


def test_missing_key_is_named(tmp_path):
    text = FIXTURE.read_text().replace("FREQ_WINDUP", "FREQ_OTHER")
    path = tmp_path / "broken.tir"
    path.write_text(text)
    with pytest.raises(tr.ParameterError) as info:
        tr.Tire.from_tir(path)
    assert info.value.parameter == "FREQ_WINDUP"


def test_vertical_stiffness_report_uses_coupled_static_state():
    t = tr.Tire.from_tir(FIXTURE, fit=False)
    report = vertical_stiffness_report(t).set_index("quantity")
    row = report.iloc[0]
    k = tr.static_state(t, 4000.0, 0.0)["tangent_vertical_stiffness"]
    assert row.model == pytest.approx(k, rel=1e-12)
    assert row.tir == 2.5e5 and row.ratio == pytest.approx(k / 2.5e5)
    # the rim spring is in series: the coupled stiffness is below it
    assert k < t.k_bz


def test_tir_tire_round_trips_through_toml(tmp_path):
    t = tr.Tire.from_tir(FIXTURE, fit=False)
    back = tr.Tire.from_toml(t.to_toml())
    assert back == t and back.metadata["FNOMIN"] == 4000.0


# ------------------------------------------------ the whole tire fitted to the MF61 file


def _mf61(path):
    """MF 6.1 vertical and contact-patch formulas (SPEC §11), written out here."""
    s = read_tir(path)
    r0 = s["DIMENSION"]["UNLOADED_RADIUS"]
    fz0 = s["VERTICAL"]["FNOMIN"]
    cz = s["VERTICAL"]["VERTICAL_STIFFNESS"]
    q2 = s["VERTICAL"]["Q_FZ2"]
    q1 = math.sqrt((cz * r0 / fz0) ** 2 - 4 * q2)
    rho = r0 * (-q1 + math.sqrt(q1**2 + 4 * q2)) / (2 * q2)  # F_z(rho) = F_z0
    u = fz0 / (cz * r0)
    a = r0 * (s["CONTACT_PATCH"]["Q_RA2"] * u + s["CONTACT_PATCH"]["Q_RA1"] * math.sqrt(u))
    return {"R0": r0, "Fz0": fz0, "Cz": cz, "rho": rho, "2a": 2 * a}


@pytest.fixture(scope="module")
def mf61_fit():
    return tr.fit_tir(SHARED)


def test_mf61_whole_tire_geometry(mf61_fit):
    t = mf61_fit.tire
    sections = read_tir(SHARED)
    assert t.R + t.h0 == pytest.approx(sections["DIMENSION"]["UNLOADED_RADIUS"], rel=1e-15)
    width = sections["DIMENSION"]["WIDTH"]
    assert 0.5 * width <= t.b <= width  # the belt width, fitted (SPEC §11)
    start = mf61_fit.start
    assert start.b == pytest.approx(0.75 * width, rel=1e-15)
    assert t.rho * t.b * t.h == pytest.approx(start.rho * start.b * start.h, rel=1e-12)
    assert t.p0 == sections["OPERATING_CONDITIONS"]["NOMPRES"]
    assert t.R_c == sections["DIMENSION"]["RIM_RADIUS"]
    assert "b" in mf61_fit.free
    rigid = tr.Tire.from_tir(SHARED, fit=False)
    for f in ("m_b", "I_b", "k_bx", "k_bz", "k_bt", "zeta_bx", "zeta_bz", "zeta_bt"):
        assert getattr(t, f) == getattr(rigid, f), f


def test_mf61_coupled_state_matches_mf61_at_fnomin(mf61_fit):
    """Deflection and tangent stiffness of the coupled static state within 3 %, contact
    length within 5 % of the MF 6.1 formulas at FNOMIN (independent of the fit code)."""
    mf = _mf61(SHARED)
    st = tr.static_state(mf61_fit.tire, mf["Fz0"], 0.0)
    deflection = mf["R0"] - st["loaded_radius"]
    assert deflection == pytest.approx(mf["rho"], rel=0.03)
    assert st["tangent_vertical_stiffness"] == pytest.approx(mf["Cz"], rel=0.03)
    assert st["contact_length"] == pytest.approx(mf["2a"], rel=0.05)


def test_mf61_fit_says_what_it_fitted(mf61_fit):
    t = mf61_fit.tire
    summary = t.metadata["fit"]
    assert summary["free"] == ", ".join(mf61_fit.free)
    assert summary["max_rel_error"] == mf61_fit.max_rel_error
    res = mf61_fit.residuals
    assert set(res.quantity) == {
        "free_radius",
        "deflection",
        "ring_deflection",
        "vertical_stiffness",
        "contact_length",
        "effective_radius",
    }
    assert res.within_tolerance.dtype == bool and res.tolerance.notna().all()
    # the free radius is held exactly: its row is within its (rounding) tolerance
    assert bool(res.set_index("label").within_tolerance["free_radius"])
    # report() opens with the count of rows out of tolerance, naming them
    first = mf61_fit.report().splitlines()[0]
    out = mf61_fit.out_of_tolerance
    assert first.startswith(f"{len(out)} of {len(res)} rows out of tolerance")
    assert all(label in first for label in out)
    assert set(out) == set(res.label[~res.within_tolerance])
    for label in res.label:
        assert summary["rel_error"][label] == pytest.approx(
            float(res.set_index("label").rel_error[label]), abs=0
        )
    text = mf61_fit.report()
    assert "deflection@6752N" in text and "identifiability" in text
    # the same tire, once: Tire.from_tir and Tire.from_file reuse the cached fit
    assert tr.Tire.from_tir(SHARED) == t and tr.fit_tir(SHARED) is mf61_fit
    assert tr.Tire.from_file(SHARED) == t


def test_mf61_fitted_tire_round_trips_through_toml(mf61_fit, tmp_path):
    t = mf61_fit.tire
    back = tr.Tire.from_toml(t.to_toml(tmp_path / "mf61.toml"))
    assert back == t and back.metadata == t.metadata


def _without(text, keys):
    return "\n".join(
        line for line in text.splitlines() if line.split("=")[0].strip().upper() not in keys
    )


def test_mf52_file_without_belt_data_names_the_key(tmp_path):
    """An MF 5.2 file has no [STRUCTURAL] belt data: the first missing key is named."""
    belt = {"BELT_MASS", "BELT_IXX", "BELT_IYY", "FREQ_LONG", "FREQ_WINDUP", "DAMP_LONG"}
    path = tmp_path / "mf52.tir"
    path.write_text(_without(SHARED.read_text().replace("= 61 ", "= 52 "), belt))
    for fit in (True, False):
        with pytest.raises(tr.ParameterError) as info:
            tr.Tire.from_tir(path, fit=fit)
        assert info.value.parameter == "BELT_MASS"
        # every missing key at once, and the way round
        missing = ("BELT_MASS", "BELT_IYY", "FREQ_LONG", "FREQ_WINDUP", "DAMP_LONG")
        assert info.value.missing == missing
        assert all(key in info.value.allowed for key in missing)
        assert "fit=False" in info.value.allowed and "add" in info.value.allowed


@pytest.mark.parametrize("key", ["VERTICAL_STIFFNESS", "FNOMIN", "UNLOADED_RADIUS", "WIDTH"])
def test_missing_vertical_data_names_the_key(tmp_path, key):
    path = tmp_path / "no_key.tir"
    path.write_text(_without(SHARED.read_text(), {key}))
    with pytest.raises(tr.ParameterError) as info:
        tr.Tire.from_tir(path)
    assert info.value.parameter == key


def test_missing_fit_keys_are_named_at_once_with_the_way_round(tmp_path):
    path = tmp_path / "no_keys.tir"
    path.write_text(_without(SHARED.read_text(), {"FNOMIN", "VERTICAL_STIFFNESS", "WIDTH"}))
    with pytest.raises(tr.ParameterError) as info:
        tr.Tire.from_tir(path)
    assert info.value.missing == ("WIDTH", "FNOMIN", "VERTICAL_STIFFNESS")
    assert "fit=False" in info.value.allowed
    # the way round works: the rigid ring needs none of them
    assert tr.Tire.from_tir(path, fit=False).m_b == 7.0


def test_mf61_targets_follow_the_formulas():
    rows = {(r["quantity"], r["load"]): r for r in tr.fit.mf61_targets(SHARED)}
    mf = _mf61(SHARED)
    assert rows[("deflection", mf["Fz0"])]["value"] == pytest.approx(mf["rho"], rel=1e-12)
    assert rows[("vertical_stiffness", mf["Fz0"])]["value"] == pytest.approx(mf["Cz"], rel=1e-12)
    assert rows[("contact_length", mf["Fz0"])]["value"] == pytest.approx(mf["2a"], rel=1e-12)
    assert sorted(load for q, load in rows if q == "deflection") == [3376.0, 6752.0, 10128.0]
    # the load-deflection curve is the MF one: F_z(rho) at the three loads
    s = read_tir(SHARED)["VERTICAL"]
    q1 = math.sqrt((mf["Cz"] * mf["R0"] / mf["Fz0"]) ** 2 - 4 * s["Q_FZ2"])
    for fz in (3376.0, 6752.0, 10128.0):
        x = rows[("deflection", fz)]["value"] / mf["R0"]
        assert (q1 * x + s["Q_FZ2"] * x**2) * mf["Fz0"] == pytest.approx(fz, rel=1e-12)


def test_cli_fit_tir_writes_the_whole_tire(mf61_fit, capsys, tmp_path):
    from tirering.cli import main

    out = tmp_path / "mf61.toml"
    assert main(["fit", "--tir", str(SHARED), "--out", str(out), "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "deflection@6752N" in text and "identifiability" in text
    assert tr.Tire.from_file(out) == mf61_fit.tire


def _replace_value(text: str, key: str, value: str) -> str:
    out = []
    for line in text.splitlines():
        if line.split("=")[0].strip().upper() == key:
            line = f"{key} = {value}"
        out.append(line)
    return "\n".join(out) + "\n"


@pytest.mark.parametrize(
    "key, value, hint",
    [
        ("UNLOADED_RADIUS", "394.3", "mm"),
        ("WIDTH", "255", "mm"),
        ("NOMPRES", "260", "kPa"),
        ("FNOMIN", "6.752", "kN"),
        ("VERTICAL_STIFFNESS", "250", "N/mm"),
    ],
)
def test_unit_mistakes_in_a_tir_file_name_the_key_at_once(tmp_path, key, value, hint):
    """SPEC §8: a value in another unit is refused with a hint, before any fit (a
    radius in mm used to run a fit for many minutes)."""
    path = tmp_path / "mistake.tir"
    path.write_text(_replace_value(SHARED.read_text(), key, value))
    for fit in (True, False):
        with pytest.raises(tr.ParameterError) as info:
            tr.Tire.from_tir(path, fit=fit)
        assert info.value.parameter == key and hint in info.value.allowed


def test_non_si_units_section_is_refused(tmp_path):
    path = tmp_path / "mm.tir"
    path.write_text(_replace_value(SHARED.read_text(), "LENGTH", "'mm'"))
    with pytest.raises(tr.ParameterError) as info:
        read_tir(path)
    assert info.value.parameter == "UNITS.LENGTH" and "meter" in info.value.allowed


# ------------------------------------------ another tire size (tests/data/make_sized_tir.py)

#: 225/45R17 derived from the shared file: R0 0.3171 m, WIDTH 0.225 m, 2.5 bar, FNOMIN 4.8 kN.
OTHER_SIZE = DATA / "sized_225_45R17.tir"


def test_sized_files_are_what_the_script_derives():
    """The vendored sized files are the script's output (no hand edits), and their MF
    load-deflection curve has the shared file's shape relative to the nominal point."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("make_sized_tir", DATA / "make_sized_tir.py")
    assert spec is not None and spec.loader is not None
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    shared = SHARED.read_text(encoding="utf-8")
    shape = None
    for size, (name, values) in script.SIZES.items():
        path = DATA / name
        values = {**values, "Q_FZ2": script._q_fz2(values, shared)}
        assert path.read_text(encoding="utf-8") == script.derive(shared, size, values)
        s = read_tir(path)
        r0, width = s["DIMENSION"]["UNLOADED_RADIUS"], s["DIMENSION"]["WIDTH"]
        aspect, rim = s["DIMENSION"]["ASPECT_RATIO"], s["DIMENSION"]["RIM_RADIUS"]
        assert r0 == pytest.approx(rim + aspect * width, abs=1e-4)  # the ISO size code
        mf = _mf61(path)
        q1 = math.sqrt((mf["Cz"] * r0 / mf["Fz0"]) ** 2 - 4 * s["VERTICAL"]["Q_FZ2"])
        ratio = s["VERTICAL"]["Q_FZ2"] / q1**2
        shape = ratio if shape is None else shape
        assert ratio == pytest.approx(shape, rel=1e-3)


@pytest.fixture(scope="module")
def other_size_fit():
    return tr.fit_tir(OTHER_SIZE)


def test_other_size_whole_tire_meets_mf61_at_fnomin(other_size_fit):
    """SPEC §11 on a tire of another size: R + h0 = UNLOADED_RADIUS, b = WIDTH,
    p0 = NOMPRES, the file's rigid ring; the coupled static state at FNOMIN within 3 %
    (deflection, tangent stiffness) and 5 % (contact length) of the MF 6.1 formulas,
    written out independently of the fit code."""
    t = other_size_fit.tire
    s = read_tir(OTHER_SIZE)
    assert t.R + t.h0 == pytest.approx(s["DIMENSION"]["UNLOADED_RADIUS"], rel=1e-15)
    assert 0.5 * s["DIMENSION"]["WIDTH"] <= t.b <= s["DIMENSION"]["WIDTH"]
    assert t.p0 == s["OPERATING_CONDITIONS"]["NOMPRES"]
    assert t.m_b == s["INERTIA"]["BELT_MASS"] and t.I_b == s["INERTIA"]["BELT_IYY"]
    assert t.k_bz == pytest.approx(t.m_b * (2 * math.pi * s["STRUCTURAL"]["FREQ_LONG"]) ** 2)
    mf = _mf61(OTHER_SIZE)
    st = tr.static_state(t, mf["Fz0"], 0.0)
    assert mf["R0"] - st["loaded_radius"] == pytest.approx(mf["rho"], rel=0.03)
    assert st["tangent_vertical_stiffness"] == pytest.approx(mf["Cz"], rel=0.03)
    assert st["contact_length"] == pytest.approx(mf["2a"], rel=0.05)
    # not the shared file's tire: the fit followed the size
    shared_r0 = read_tir(SHARED)["DIMENSION"]["UNLOADED_RADIUS"]
    assert abs(t.free_radius / shared_r0 - 1) > 0.15
    summary = t.metadata["fit"]
    assert summary["within_tolerance"] is bool(
        other_size_fit.residuals.within_tolerance[other_size_fit.residuals.tolerance.notna()].all()
    )
