"""MF-Tyre .tir property files set the rigid-ring group only (SPEC §8)."""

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


def test_real_mf61_file(tire):
    t = tr.Tire.from_tir(SHARED)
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
    t = tr.Tire.from_tir(FIXTURE)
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
    t = tr.Tire.from_tir(FIXTURE)
    report = vertical_stiffness_report(t).set_index("quantity")
    row = report.iloc[0]
    k = tr.static_state(t, 4000.0, 0.0)["tangent_vertical_stiffness"]
    assert row.model == pytest.approx(k, rel=1e-12)
    assert row.tir == 2.5e5 and row.ratio == pytest.approx(k / 2.5e5)
    # the rim spring is in series: the coupled stiffness is below it
    assert k < t.k_bz


def test_tir_tire_round_trips_through_toml(tmp_path):
    t = tr.Tire.from_tir(FIXTURE)
    back = tr.Tire.from_toml(t.to_toml())
    assert back == t and back.metadata["FNOMIN"] == 4000.0
