"""Tire parameter object: paper values, replace, dict/TOML round trip."""

import dataclasses

import pytest

import tirering as tr


def test_paper_values(tire):
    assert tire.k_tread_n == pytest.approx(3.3e5 / 0.0125)
    assert tire.k_tread_t == pytest.approx(3.93e5 / 0.0125)
    assert tire.I_b == pytest.approx(6.9 * 0.32**2)
    assert tire.rho_a == pytest.approx(1600 * 0.172 * 0.018)


def test_frozen_and_replace(tire):
    with pytest.raises(dataclasses.FrozenInstanceError):
        tire.k_u = 1.0  # type: ignore[misc]
    t2 = tire.replace(c_u=0.0)
    assert t2.c_u == 0.0 and tire.c_u == 200.0


def test_dict_and_toml_round_trip(tire, tmp_path):
    assert tr.Tire.from_dict(tire.to_dict()) == tire
    text = tire.to_toml()
    assert tr.Tire.from_toml(text) == tire
    path = tmp_path / "tire.toml"
    path.write_text(text)
    assert tr.Tire.from_toml(path) == tire
    assert tr.Tire.from_toml(str(path)) == tire


def test_toml_missing_field(tire):
    d = tire.to_dict()
    del d["k_u"]
    with pytest.raises(tr.ParameterError) as info:
        tr.Tire.from_dict(d)
    assert info.value.parameter == "k_u"
