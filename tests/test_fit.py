"""Fitting a tire to targets (SPEC §11): round trips against independently computed
model targets, identifiability reporting, bad targets."""

import math

import numpy as np
import pandas as pd
import pytest

import tirering as tr
from tirering.cli import main
from tirering.fit import read_targets

#: A tire that is not the paper's: six fields changed by 10-50 %, same free radius.
CHANGES = {"EI": 1.4, "k_u": 0.75, "k_v": 1.3, "k_tread_n": 1.25, "k_tread_t": 0.8, "h0": 1.2}


def _truth(tire):
    t = tire.replace(**{k: getattr(tire, k) * f for k, f in CHANGES.items()})
    return t.replace(R=tire.free_radius - t.h0, name="truth")


def _coupled(tire, load):
    """Spindle quantities by the public API (not the fit's own model code)."""
    s = tr.static_state(tire, load, 0.0)
    return {
        "deflection": tire.free_radius - s["loaded_radius"],
        "vertical_stiffness": s["tangent_vertical_stiffness"],
        "contact_length": s["contact_length"],
        "effective_radius": s["effective_radius"],
        "coupled_frequency": sorted(s["coupled_frequencies_hz"]),
    }


def _frequencies(tire, n_max):
    return tr.natural_frequencies(tire, n_max=n_max).f_rot_fwd.to_numpy()


@pytest.fixture(scope="module")
def round_trip(tire):
    truth = _truth(tire)
    rows = [{"quantity": "free_radius", "value": truth.free_radius}]
    f = _frequencies(truth, 5)
    rows += [{"quantity": "frequency", "value": f[n], "n": n} for n in (0, 1, 2, 3, 5)]
    for load, names in (
        (2500.0, ("deflection", "contact_length")),
        (4000.0, ("vertical_stiffness", "effective_radius")),
        (5500.0, ("deflection", "contact_length")),
    ):
        c = _coupled(truth, load)
        rows += [{"quantity": q, "value": c[q], "load": load} for q in names]
    result = tr.fit_tire(pd.DataFrame(rows), start=tire)
    return truth, result


def test_round_trip_recovers_the_determined_parameters(round_trip, tire):
    truth, result = round_trip
    assert result.converged, result.message
    assert result.max_rel_error < 1e-6
    ident = result.identifiability.set_index("parameter")
    assert list(ident.index) == list(tr.fit.DEFAULT_FREE)
    determined = ident.index[ident.determined]
    assert len(determined) >= 4, result.report()
    for name in determined:
        assert getattr(result.tire, name) == pytest.approx(getattr(truth, name), rel=1e-4), name
        assert getattr(truth, name) != pytest.approx(getattr(tire, name), rel=0.05)  # moved
    assert set(result.undetermined) == set(ident.index[~ident.determined])
    # the constraint: R + h0 held at the free_radius target, R derived
    assert result.tire.free_radius == pytest.approx(truth.free_radius, rel=1e-14)


def test_round_trip_predicts_held_out_loads_and_modes(round_trip):
    truth, result = round_trip
    fitted = result.tire
    for load in (4000.0, 6500.0):
        a, b = _coupled(fitted, load), _coupled(truth, load)
        for q in ("deflection", "vertical_stiffness", "contact_length"):
            assert a[q] == pytest.approx(b[q], rel=0.01), (q, load)
        np.testing.assert_allclose(a["coupled_frequency"], b["coupled_frequency"], rtol=0.01)
    np.testing.assert_allclose(_frequencies(fitted, 8)[4:], _frequencies(truth, 8)[4:], rtol=0.01)


def test_residual_table_and_report(round_trip):
    _, result = round_trip
    res = result.residuals
    assert {"label", "quantity", "value", "model", "rel_error", "sd", "weight"} <= set(res)
    assert len(res) == 12 and res.rel_error.notna().all()
    row = res[res.label == "deflection@2500N"].iloc[0]
    assert row.rel_error == pytest.approx((row.model - row.value) / row.value, abs=1e-15)
    assert row.sd == pytest.approx(0.01 * row.value)  # default sd: 1 % of the value
    text = result.report()
    for label in res.label:
        assert label in text
    for name in result.free:
        assert name in text
    # no tolerance column: the first line says so (SPEC §11: report opens with it)
    assert text.splitlines()[0].startswith("tolerance: no row") and not result.out_of_tolerance


def test_ring_quantities_round_trip(tire):
    truth = tire.replace(k_u=tire.k_u * 1.3, k_tread_n=tire.k_tread_n * 0.8)
    ld = tr.load_deflection(truth, loads=(3000.0,))
    c5 = tr.solve_contact(truth, 5000.0, omega=0.0)
    targets = [
        {"quantity": "ring_deflection", "value": ld.deflection[0], "load": 3000.0},
        {"quantity": "ring_vertical_stiffness", "value": ld.tangent_stiffness[0], "load": 3000.0},
        {"quantity": "ring_contact_length", "value": c5.contact_length, "load": 5000.0},
    ]
    result = tr.fit_tire(targets, start=tire, free=["k_u", "k_tread_n"])
    assert result.converged and not result.undetermined, result.report()
    assert result.tire.k_u == pytest.approx(truth.k_u, rel=1e-4)
    assert result.tire.k_tread_n == pytest.approx(truth.k_tread_n, rel=1e-4)


def test_degenerate_targets_name_the_unidentified(tire):
    d = _coupled(tire.replace(k_u=tire.k_u * 1.2), 4000.0)["deflection"]
    free = ["EI", "k_u", "k_tread_n", "h0"]
    result = tr.fit_tire(
        [{"quantity": "deflection", "value": d, "load": 4000.0}], start=tire, free=free
    )
    assert abs(result.max_rel_error) < 1e-6  # one equation, four unknowns: met exactly
    assert len(result.undetermined) >= 3 and set(result.undetermined) <= set(free)
    ident = result.identifiability.set_index("parameter")
    assert not ident.loc[list(result.undetermined), "determined"].any()
    assert (ident.loc[list(result.undetermined), "rel_se"] >= 0.1).all()
    assert ident.confounded_with.str.len().gt(0).sum() >= 2  # they trade off against each other
    text = result.report()
    assert "NOT determined" in text
    for name in result.undetermined:
        assert name in text.split("NOT determined")[1]


def test_unaffected_target_is_named(tire):
    c = _coupled(tire, 4000.0)
    f3 = _frequencies(tire, 3)[3]
    targets = [
        {"quantity": "deflection", "value": c["deflection"] * 1.01, "load": 4000.0},
        {"quantity": "frequency", "value": f3 * 1.02, "n": 3},
    ]
    result = tr.fit_tire(targets, start=tire, free=["k_tread_n"])
    assert result.unaffected == ("frequency n=3",)
    assert "frequency n=3" in result.report().split("targets no free parameter affects")[1]
    # the frequency row keeps its (unfitted) residual, the deflection is met
    res = result.residuals.set_index("label")
    assert res.loc["frequency n=3", "rel_error"] == pytest.approx(1 / 1.02 - 1, rel=1e-9)
    assert abs(res.loc["deflection@4000N", "rel_error"]) < 1e-6


def test_csv_targets_and_weights(tire, tmp_path):
    f = _frequencies(tire.replace(k_u=tire.k_u * 1.1), 4)
    path = tmp_path / "targets.csv"
    path.write_text(
        "quantity,value,load,speed_kmh,n,sd,weight\n"
        f"frequency,{float(f[2])!r},,,2,,\n"
        f"frequency,{float(f[3])!r},,0,3,0.5,1\n"
        f"frequency,{1.5 * float(f[4])!r},,,4,,0\n"  # weight 0: reported, not fitted
    )
    result = tr.fit_tire(path, start=tire, free=["k_u"])
    assert result.tire.k_u == pytest.approx(tire.k_u * 1.1, rel=1e-6)
    res = result.residuals
    assert res.sd.iloc[1] == 0.5 and res.weight.iloc[2] == 0
    assert res.rel_error.iloc[2] == pytest.approx(1 / 1.5 - 1, rel=1e-6)
    # weights per quantity multiply the rows' weights
    with pytest.raises(tr.ParameterError) as info:
        tr.fit_tire(path, start=tire, free=["k_u"], weights={"frequency": 0.0})
    assert info.value.parameter == "weights"


BAD = [
    ({"quantity": "stiffness", "value": 1.0, "load": 1.0}, "quantity"),
    ({"quantity": "deflection", "value": 0.01, "load": -4000.0}, "load"),
    ({"quantity": "deflection", "value": 0.01}, "load"),
    ({"quantity": "deflection", "value": math.nan, "load": 4000.0}, "value"),
    ({"quantity": "deflection", "value": -0.01, "load": 4000.0}, "value"),
    ({"quantity": "deflection", "value": "abc", "load": 4000.0}, "value"),
    ({"quantity": "frequency", "value": 50.0}, "n"),
    ({"quantity": "frequency", "value": 50.0, "n": 2.5}, "n"),
    ({"quantity": "frequency", "value": 50.0, "n": 2, "load": 4000.0}, "load"),
    ({"quantity": "frequency", "value": 50.0, "n": 2, "speed_kmh": 60.0}, "speed_kmh"),
    ({"quantity": "coupled_frequency", "value": 50.0, "n": 4, "load": 4000.0}, "n"),
    ({"quantity": "deflection", "value": 0.01, "load": 4000.0, "n": 2}, "n"),
    ({"quantity": "deflection", "value": 0.01, "load": 4000.0, "sd": 0.0}, "sd"),
    ({"quantity": "deflection", "value": 0.01, "load": 4000.0, "weight": -1.0}, "weight"),
    ({"quantity": "deflection", "value": 0.01, "load": 4000.0, "speed_kmh": math.inf}, "speed_kmh"),
    ({"quantity": "effective_radius", "value": 0.5, "load": 4000.0}, "value"),
]


@pytest.mark.parametrize(("row", "column"), BAD)
def test_bad_targets_name_row_and_column(tire, row, column):
    good = {"quantity": "deflection", "value": 0.016, "load": 4000.0}
    with pytest.raises(tr.ParameterError) as info:
        tr.fit_tire([good, row], start=tire)
    err = info.value
    assert err.parameter == f"targets[1].{column}"
    assert (err.row, err.column) == (1, column)
    assert "row 1" in str(err) and column in str(err)


@pytest.mark.parametrize(
    ("kwargs", "parameter"),
    [
        ({"free": ["k_u", "nope"]}, "free"),
        ({"free": ["R"]}, "free"),  # R is derived from the free_radius target
        ({"free": ["k_u", "k_u"]}, "free"),
        ({"weights": {"nope": 1.0}}, "weights"),
        ({"weights": {"deflection": -1.0}}, "weights[deflection]"),
        ({"drum_radius": -1.0}, "drum_radius"),
        ({"start": "paper"}, "start"),
    ],
)
def test_bad_options(tire, kwargs, parameter):
    targets = [
        {"quantity": "free_radius", "value": tire.free_radius},
        {"quantity": "deflection", "value": 0.016, "load": 4000.0},
    ]
    with pytest.raises(tr.ParameterError) as info:
        tr.fit_tire(targets, **kwargs)
    assert info.value.parameter == parameter


def test_bad_target_tables(tmp_path):
    for bad, parameter in [
        (tmp_path / "missing.csv", "targets"),
        (pd.DataFrame({"quantity": ["deflection"]}), "targets"),
        ([], "targets"),
        (42, "targets"),
        ([{"quantity": "free_radius", "value": 0.3}], "targets"),  # nothing to fit
        (
            [
                {"quantity": "free_radius", "value": 0.3},
                {"quantity": "free_radius", "value": 0.31},
            ],
            "targets[1].value",
        ),
    ]:
        with pytest.raises(tr.ParameterError) as info:
            read_targets(bad)
        assert info.value.parameter == parameter


def test_unknown_quantity_lists_the_allowed():
    with pytest.raises(tr.ParameterError) as info:
        read_targets([{"quantity": "Deflexion", "value": 1.0, "load": 1.0}])
    for q in tr.fit.QUANTITIES:
        assert q in info.value.allowed


# ---------------------------------------------------------------------------- CLI


def _cli_fails(capsys, argv, *words):
    assert main(argv) == 2, argv
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("tirering: error: "), captured.err
    for w in words:
        assert w in lines[0], (w, lines[0])


def test_cli_fit_targets_csv(capsys, tmp_path, tire):
    f = _frequencies(tire.replace(k_u=tire.k_u * 1.2), 4)
    csv = tmp_path / "targets.csv"
    csv.write_text(
        "quantity,value,n\n" + "".join(f"frequency,{float(f[n])!r},{n}\n" for n in (2, 3, 4))
    )
    out = tmp_path / "my_tire.toml"
    argv = ["fit", str(csv), "--start", "paper", "--free", "k_u", "--out", str(out), "--quiet"]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "residuals:" in text and "identifiability" in text and "frequency n=3" in text
    fitted = tr.Tire.from_file(out)
    assert fitted.k_u == pytest.approx(tire.k_u * 1.2, rel=1e-6)
    assert fitted.EI == tire.EI  # not free: untouched


def test_cli_fit_mistakes(capsys, tmp_path):
    csv = tmp_path / "t.csv"
    csv.write_text("quantity,value,load\ndeflection,0.01,-5\n")
    out = str(tmp_path / "o.toml")
    _cli_fails(capsys, ["fit", "--out", out], "TARGETS.csv", "--tir")
    _cli_fails(capsys, ["fit", str(csv), "--tir", "x.tir", "--out", out], "TARGETS.csv")
    _cli_fails(capsys, ["fit", str(csv), "--out", str(tmp_path / "o.json")], "--out", ".toml")
    _cli_fails(capsys, ["fit", str(csv), "--out", out], "targets[0].load")
    _cli_fails(capsys, ["fit", str(tmp_path / "none.csv"), "--out", out], "no such file")
    _cli_fails(capsys, ["fit", "--tir", str(tmp_path / "none.tir"), "--out", out], "--tir")
    _cli_fails(capsys, ["fit", str(csv), "--start", "nope", "--out", out], "--start")
    _cli_fails(capsys, ["fit", str(csv), "--free", "k_u,,EI", "--out", out], "--free")
    assert not (tmp_path / "o.toml").exists()


@pytest.mark.parametrize(
    "row, column",
    [
        ({"quantity": "deflection", "value": 17.3, "load": 4000.0}, "value"),
        ({"quantity": "contact_length", "value": 115.0, "load": 4000.0}, "value"),
        ({"quantity": "vertical_stiffness", "value": 287.0, "load": 4000.0}, "value"),
        ({"quantity": "deflection", "value": 0.0173, "load": 4.0}, "load"),
        ({"quantity": "deflection", "value": 0.0173, "load": 1e9}, "load"),
    ],
)
def test_targets_in_another_unit_name_row_and_column(row, column):
    with pytest.raises(tr.ParameterError) as info:
        tr.fit.read_targets([{"quantity": "free_radius", "value": 0.3325}, row])
    e = info.value
    assert e.parameter == f"targets[1].{column}" and e.row == 1 and e.column == column
    assert "give" in e.allowed


def test_no_free_parameters_reports_the_start_against_the_targets(tire):
    """free=[] evaluates the start tire: its residual is the model's own value (zero
    for a target computed by the model), with an empty identifiability table."""
    c = tr.static_state(tire, 4000.0)
    rows = [{"quantity": "deflection", "value": float(c["deflection"]), "load": 4000.0}]
    r = tr.fit_tire(rows, start=tire, free=[])
    assert r.converged and r.tire == tire and r.undetermined == ()
    assert abs(r.residuals.rel_error.iloc[0]) < 1e-12
    assert list(r.identifiability.columns)[:2] == ["parameter", "start"]
