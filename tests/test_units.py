"""Units typed wrong are refused with a hint, degrees are accepted where the user says so
(SPEC §8, issue #7 defect 5), numpy scalars are numbers, and result objects behave
(defect 8)."""

import math

import numpy as np
import pandas as pd
import pytest

import tirering as tr


def _raises(fn, parameter, *words):
    with pytest.raises(tr.ParameterError) as info:
        fn()
    e = info.value
    assert e.parameter == parameter, (e.parameter, str(e))
    for w in words:
        assert w in str(e), (w, str(e))
    return e


# ------------------------------------------------------------------ run-out magnitudes


def test_runout_in_mm_typed_as_metres_is_refused_with_a_hint(tire):
    _raises(lambda: tr.Runout.harmonic(amplitude=0.5), "runout.amplitude", "mm", "0.5e-3")
    _raises(
        lambda: tr.steady_harmonics(tire, 60.0, rim_runout=tr.Runout.harmonic(0.2)),
        "runout.amplitude",
        "mm",
    )


@pytest.mark.parametrize("key", ["runout", "rim_runout"])
def test_runout_above_h0_or_the_static_deflection_is_refused(tire, key):
    # 20 mm passes the tire-independent bound but not this tire's h0 = 12.5 mm
    e = _raises(
        lambda: tr.steady_harmonics(tire, 60.0, **{key: tr.Runout.harmonic(0.02)}),
        f"{key}.amplitude",
        "h0",
    )
    assert e.value == pytest.approx(0.02)
    # at 500 N the static deflection (about 3 mm) is below h0 and sets the bound
    d = tr.static_state(tire, 500.0).deflection
    assert d < tire.h0
    _raises(
        lambda: tr.steady_harmonics(tire, 60.0, 500.0, **{key: tr.Runout.harmonic(1.2 * d)}),
        f"{key}.amplitude",
        "deflection",
    )
    # a mean (uniform radius change) counts with the deviation
    big_mean = tr.Runout((0.9 * tire.h0, 0.0), (0.0, 0.2 * tire.h0))
    _raises(lambda: tr.steady_harmonics(tire, 60.0, **{key: big_mean}), f"{key}.amplitude")
    # an ordinary 1 mm run-out is accepted
    r = tr.steady_harmonics(tire, 60.0, **{key: tr.Runout.harmonic(1e-3)})
    assert 0 < r.harmonics("fz").peak_to_peak[0] < 1000


def test_trace_of_absolute_radii_is_refused(tmp_path):
    theta = 2 * np.pi * np.arange(64) / 64
    radii = 0.3165 + 0.2e-3 * np.cos(theta)
    _raises(lambda: tr.Runout.samples(radii), "runout.mean", "absolute radii", "subtract")
    csv = tmp_path / "radii.csv"
    pd.DataFrame({"angle_deg": np.degrees(theta), "radius_m": radii}).to_csv(csv, index=False)
    _raises(lambda: tr.Runout.from_csv(csv), "runout.mean", "absolute radii")
    # the same trace with its mean removed is accepted and keeps the H1 amplitude
    ok = tr.Runout.samples(radii - radii.mean())
    assert ok.amplitude(1) == pytest.approx(0.2e-3, rel=1e-12)
    assert abs(ok.cos[0]) < 1e-15


@pytest.mark.parametrize(
    "header, angle_factor, value_factor",
    [
        ("angle_deg,runout_mm", 1.0, 1e3),
        ("angle_rad,runout_m", math.pi / 180, 1.0),
        ("angle_deg,runout_um", 1.0, 1e6),
        ("angle,runout", 1.0, 1.0),
    ],
)
def test_csv_header_names_the_units(tmp_path, header, angle_factor, value_factor):
    m = 36
    theta = 2 * np.pi * np.arange(m) / m
    y = 0.2e-3 * np.cos(theta - 0.7) + 0.05e-3 * np.cos(3 * (theta - 0.2))
    csv = tmp_path / "trace.csv"
    rows = "".join(
        f"{float(np.degrees(t) * angle_factor)!r},{float(v * value_factor)!r}\n"
        for t, v in zip(theta, y, strict=True)
    )
    csv.write_text(header + "\n" + rows)
    r = tr.Runout.from_csv(csv)
    np.testing.assert_allclose(r(theta), y, atol=1e-12)
    assert r.amplitude(1) == pytest.approx(0.2e-3, rel=1e-9)


@pytest.mark.parametrize(
    "text",
    [
        "",
        "angle_deg,runout_m\n",
        "angle_deg\n0\n120\n240\n",
        "angle_deg,runout_m\n0,0\n10,0\n50,0\n",
        "angle_deg,runout_m\n0,0\n120,x\n240,0\n",
        "position,runout_m\n0,0\n120,1e-4\n240,0\n",
        "angle_deg,runout_m\n0,0\n120,nan\n240,0\n",
    ],
)
def test_bad_csv_files_are_parameter_errors(tmp_path, text):
    csv = tmp_path / "bad.csv"
    csv.write_text(text)
    with pytest.raises(tr.ParameterError):
        tr.Runout.from_csv(csv)


def test_missing_csv_is_a_parameter_error(tmp_path):
    _raises(lambda: tr.Runout.from_csv(tmp_path / "none.csv"), "path")


def test_stiffness_variation_keeps_the_stiffness_positive():
    _raises(lambda: tr.StiffnessVariation.harmonic(1.0), "stiffness_variation.amplitude")
    _raises(
        lambda: tr.StiffnessVariation.harmonics([(1, 0.6, 0.0), (3, 0.6, 0.0)]),
        "stiffness_variation.amplitude",
    )
    ok = tr.StiffnessVariation.harmonics([(1, 0.6, 0.0), (2, 0.3, 1.0)])
    theta = np.linspace(0, 2 * np.pi, 1000)
    assert np.min(1 + ok(theta)) > 0


def test_the_mean_of_a_trace_shifts_the_mean_forces_and_no_harmonic(tire):
    """SPEC §8: the mean of a run-out is a uniform radius change: with the spindle fixed
    it adds k_t * mean to the mean Fz (k_t the tangent vertical stiffness of the
    coupled static state) and leaves every harmonic alone (to first order)."""
    y = tr.Runout.harmonic(0.2e-3, angle_deg=120)
    shift = 1e-4
    k_t = tr.static_state(tire, 4000.0, 60.0).tangent_vertical_stiffness
    base = tr.simulate(tire, 60.0, runout=y)
    up = tr.simulate(tire, 60.0, runout=y + tr.Runout((shift,), (0.0,)))
    down = tr.simulate(tire, 60.0, runout=y + tr.Runout((-shift,), (0.0,)))
    assert up.mean("fz") - base.mean("fz") == pytest.approx(k_t * shift, rel=0.02)
    assert base.mean("fz") - down.mean("fz") == pytest.approx(k_t * shift, rel=0.02)
    h = base.harmonics("fz")
    for r in (up, down):
        g = r.harmonics("fz")
        # a mean mistaken for a harmonic would move H1 by ~k_t * shift = 28 N
        assert abs(g.peak_to_peak[0] - h.peak_to_peak[0]) < 0.01 * h.peak_to_peak[0]
        assert abs(g.phase[0] - h.phase[0]) < 2e-3
        assert np.all(np.abs(g.peak_to_peak[1:] - h.peak_to_peak[1:]) < 0.2)


# ------------------------------------------------------------------ angles


def test_angles_in_degrees_are_explicit():
    e = _raises(lambda: tr.Unbalance(0.02, 90), "unbalance.angle", "deg", "angle_deg=90")
    assert e.value == 90
    assert tr.Unbalance(0.02, angle_deg=90).angle == pytest.approx(math.pi / 2)
    assert tr.Unbalance(0.02, -2 * math.pi).angle == pytest.approx(-2 * math.pi)
    _raises(lambda: tr.Unbalance(0.02, 1.0, angle_deg=90), "unbalance.angle_deg")
    _raises(lambda: tr.Runout.harmonic(1e-4, 7.0), "runout.angle", "deg")
    a = tr.Runout.harmonic(1e-4, order=2, angle_deg=400.0)
    b = tr.Runout.harmonic(1e-4, math.radians(40.0), 2)
    np.testing.assert_allclose(a.cos, b.cos, atol=1e-18)
    np.testing.assert_allclose(a.sin, b.sin, atol=1e-18)
    s = tr.StiffnessVariation.harmonic(0.05, angle_deg=30)
    np.testing.assert_allclose(s.cos, tr.StiffnessVariation.harmonic(0.05, math.pi / 6).cos)
    assert tr.Case(mounting_angle_deg=90).mounting_angle == pytest.approx(math.pi / 2)
    _raises(lambda: tr.Case(mounting_angle=100.0), "mounting_angle", "deg")
    _raises(lambda: tr.Case(mounting_angle=1.0, mounting_angle_deg=3.0), "mounting_angle_deg")


def test_mounting_angle_deg_in_the_solvers_equals_radians(tire):
    rim = tr.Runout.harmonic(0.2e-3)
    a = tr.steady_harmonics(tire, 80.0, rim_runout=rim, mounting_angle_deg=60.0)
    b = tr.steady_harmonics(tire, 80.0, rim_runout=rim, mounting_angle=math.pi / 3)
    np.testing.assert_allclose(a.harmonics("fz").phase, b.harmonics("fz").phase, atol=1e-12)


def test_unbalance_mass_is_bounded():
    e = _raises(lambda: tr.Unbalance(15.0), "unbalance.mass", "grams", "15e-3")
    assert e.allowed.startswith("finite, >= 0 and <= 1 kg")
    _raises(lambda: tr.Unbalance(1.01), "unbalance.mass")
    _raises(lambda: tr.Unbalance(-1e-3), "unbalance.mass")
    _raises(lambda: tr.Unbalance(math.nan), "unbalance.mass")
    assert tr.Unbalance(1.0).mass == 1.0 and tr.Unbalance(0.0).mass == 0.0


# ------------------------------------------------------------------ numpy scalars


@pytest.mark.parametrize(
    "wrap",
    [float, np.float64, np.float32, lambda v: np.array(v), lambda v: np.array(v, np.float32)],
)
def test_numpy_scalars_are_numbers(tire, wrap):
    def w(v):
        return wrap(v)

    assert tr.Unbalance(w(0.015), w(1.0)).mass == pytest.approx(0.015, rel=1e-6)
    assert tr.Runout.harmonic(w(2e-4), w(0.5), np.int64(2)).amplitude(2) == pytest.approx(
        2e-4, rel=1e-6
    )
    f = tr.natural_frequencies(tire, n_max=np.int64(3), omega=w(10.0))
    assert f.f_rot_fwd.to_numpy() == pytest.approx(
        tr.natural_frequencies(tire, 3, 10.0).f_rot_fwd.to_numpy(), rel=1e-6
    )
    c = tr.solve_contact(tire, w(4000.0), n_max=np.int64(100))
    assert c.fz == pytest.approx(4000.0, rel=1e-6)
    t = tire.replace(EI=w(2.5))
    assert isinstance(t.EI, float) and t.EI == 2.5
    h = tr.steady_harmonics(
        tire, w(60.0), w(4000.0), runout=tr.Runout.harmonic(w(2e-4)), n_harmonics=np.int64(3)
    )
    ref = tr.steady_harmonics(tire, 60.0, 4000.0, runout=tr.Runout.harmonic(2e-4), n_harmonics=3)
    np.testing.assert_allclose(h.harmonics().peak_to_peak, ref.harmonics().peak_to_peak, 1e-5)
    block = tr.modal_block(tire, w(0.1), w(0.0), n_max=np.int64(50))
    assert np.all(np.isfinite(block))


@pytest.mark.parametrize("bad", [True, np.bool_(True), "1", None, 1 + 0j, [1.0], np.array([1.0])])
def test_non_numbers_are_refused(tire, bad):
    with pytest.raises(tr.ParameterError):
        tr.solve_contact(tire, bad)
    with pytest.raises(tr.ParameterError):
        tr.natural_frequencies(tire, n_max=bad)
    with pytest.raises(tr.ParameterError):
        tr.Unbalance(bad)


def test_integers_are_not_truncated_floats(tire):
    _raises(lambda: tr.natural_frequencies(tire, n_max=2.5), "n_max")
    _raises(lambda: tr.modal_coefficients(tire, n_max=3.0), "n_max")
    _raises(lambda: tr.modal_block(tire, 0.0, n_max=50.5), "n_max")
    _raises(lambda: tr.Runout.harmonic(1e-4, order=1.5), "runout.order")


# ------------------------------------------------------------------ result objects


def test_static_state_is_a_typed_result_with_speed_kmh(tire):
    st = tr.static_state(tire, 4000.0, 72.0)
    assert isinstance(st, tr.StaticState)
    assert st.speed_kmh == 72.0 and st["speed"] == pytest.approx(20.0, rel=1e-12)
    assert st["tangent_vertical_stiffness"] == st.tangent_vertical_stiffness
    assert st.deflection == pytest.approx(tire.free_radius - st.loaded_radius, rel=1e-12)
    assert st.omega == pytest.approx(20.0 / st.effective_radius, rel=1e-9)
    for key in ("load", "speed", "omega", "loaded_radius", "effective_radius", "q0"):
        assert key in st and st[key] is not None
    assert "nonsense" not in st
    with pytest.raises(KeyError):
        st["nonsense"]
    _raises(lambda: tr.static_state(tire, 4000.0, -1.0), "speed_kmh")
    _raises(lambda: tr.static_state(tire, 4000.0, 1e6), "speed_kmh", "400")


def test_result_objects_compare_by_identity_and_repr_is_short(tire):
    r = tr.steady_harmonics(tire, 60.0, runout=tr.Runout.harmonic(2e-4))
    s = tr.steady_harmonics(tire, 60.0, runout=tr.Runout.harmonic(2e-4))
    assert r == r and r != s  # no "truth value of an array is ambiguous"
    assert "_harm" not in repr(r) and "_pp" not in repr(r)
    c = tr.solve_contact(tire, 4000.0)
    assert c == c and c != tr.solve_contact(tire, 4000.0)
    assert "array" not in repr(c) and len(repr(c)) < 1000
    st = tr.static_state(tire, 4000.0)
    assert st == st and "array" not in repr(st)


def test_speed_sweep_has_explicit_keywords(tire):
    with pytest.raises(TypeError):
        tr.speed_sweep(tire, [60.0], unbalence=tr.Unbalance(0.015), progress=False)
    _raises(lambda: tr.speed_sweep(tire, [60.0], method="quick", progress=False), "method")
    _raises(lambda: tr.speed_sweep(tire, [], progress=False), "speeds_kmh")
    _raises(lambda: tr.speed_sweep(tire, [60.0, 500.0], progress=False), "speeds_kmh[1]")
    _raises(
        lambda: tr.speed_sweep(
            tire, [60.0], cases={"a": tr.Case()}, runout=tr.Runout.harmonic(1e-4), progress=False
        ),
        "cases",
    )


def test_speed_sweep_reports_a_phase_for_every_order(tire):
    """The sweep's ``*_h{k}_phase`` and ``*_h{k}_pp`` columns against an independent
    DFT of the time trace: F = mean + sum A_k cos(k psi - p_k) (SPEC §7)."""
    runout = tr.Runout.harmonics([(1, 0.2e-3, 0.4), (2, 0.08e-3, 1.3), (3, 0.05e-3, 2.0)])
    kw = {"runout": runout, "unbalance": tr.Unbalance(0.015, 2.0), "n_harmonics": 4}
    df = tr.speed_sweep(tire, [40.0], progress=False, **kw)
    r = tr.simulate(tire, 40.0, **kw)
    for s in ("fz", "fx", "my"):
        for k in range(1, 5):
            assert f"{s}_h{k}_phase" in df.columns and f"{s}_h{k}_pp" in df.columns
        assert f"{s}_h5_pp" not in df.columns
    psi = r.psi - r.psi[0]
    n = len(psi)
    whole = (psi[-1] + psi[1]) / (2 * np.pi)  # the samples span whole revolutions
    assert whole == pytest.approx(round(whole), rel=1e-9) and round(whole) >= 1
    for s in ("fz", "fx"):
        x = getattr(r, s)
        for k in (1, 2, 3):
            # C_k = (2/N) sum F e^{-i k psi} = A_k e^{-i p_k} (SPEC §12)
            c = 2.0 / n * np.sum(x * np.exp(-1j * k * r.psi))
            assert df[f"{s}_h{k}_pp"].iloc[0] == pytest.approx(2 * abs(c), rel=1e-6)
            phase = float(-np.angle(c)) % (2 * np.pi)
            d = (df[f"{s}_h{k}_phase"].iloc[0] - phase + np.pi) % (2 * np.pi) - np.pi
            assert abs(d) < 1e-6
    # the run-out high point at theta = 0.4 meets the contact centre at psi = -0.4:
    # the peak of Fz's H1 is there (p_1 = 2 pi - 0.4, to the belt's small phase lag)
    assert (df.fz_h1_phase.iloc[0] - (2 * np.pi - 0.4)) % (2 * np.pi) < 0.1
    fast = tr.speed_sweep(tire, [40.0], method="fast", progress=False, **kw)
    ref = tr.steady_harmonics(tire, 40.0, **kw)
    np.testing.assert_allclose(
        [fast[f"fz_h{k}_phase"].iloc[0] for k in range(1, 5)], ref.harmonics("fz").phase
    )
    assert fast.ok.all() and (fast.error == "").all()


# ------------------------------------------------------------------ found by tests/test_fuzz.py


def test_absurd_tire_magnitudes_are_refused(tire):
    """A finite but absurd field (p0 = 1e308 Pa) used to give k_n = inf."""
    _raises(lambda: tire.replace(p0=1e308), "p0", "Pa")
    _raises(lambda: tire.replace(h=1e-300), "h", "1e-09")
    assert tire.replace(c_u=0.0).c_u == 0.0  # zero stays allowed where SPEC §8 allows it


def test_spin_is_bounded_by_the_speed_limit(tire):
    top = 400.0 / 3.6 / tire.R
    _raises(lambda: tr.modal_coefficients(tire, 5, omega=1e308), "omega")
    _raises(lambda: tr.natural_frequencies(tire, 5, omega=1.01 * top), "omega", "rad/s")
    _raises(lambda: tr.solve_contact(tire, 4000.0, omega=1e6), "omega")
    assert np.all(np.isfinite(tr.natural_frequencies(tire, 50, omega=top).to_numpy()))


def test_modal_block_is_periodic_in_delta_even_for_huge_delta(tire):
    """T(delta) is 2 pi periodic; delta = 1e308 used to return NaN."""
    for k in (1, 7, -3):
        np.testing.assert_allclose(
            tr.modal_block(tire, 0.3 + 2 * np.pi * k), tr.modal_block(tire, 0.3), rtol=1e-9
        )
    big = 1e308
    np.testing.assert_allclose(
        tr.modal_block(tire, big), tr.modal_block(tire, math.remainder(big, 2 * np.pi)), rtol=1e-12
    )


def test_solve_contact_needs_exactly_one_of_load_and_loaded_radius(tire):
    _raises(lambda: tr.solve_contact(tire), "load", "exactly one")
    _raises(lambda: tr.solve_contact(tire, 4000.0, loaded_radius=0.32), "load", "exactly one")
    _raises(lambda: tr.load_deflection(tire, [None]), "load")
    _raises(lambda: tr.natural_frequencies(None), "tire")
    _raises(lambda: tr.steady_harmonics("paper", 60.0), "tire")


def test_diverging_substitution_reports_a_finite_residual(tire, nominal_contact):
    """Plain substitution diverges (SPEC §4); its ConvergenceError used to carry an
    infinite residual. It now stops once the iterate moves by metres."""
    with pytest.raises(tr.ConvergenceError) as info:
        tr.solve_contact(
            tire,
            loaded_radius=nominal_contact.loaded_radius,
            effective_radius=nominal_contact.effective_radius,
            method="substitution",
        )
    e = info.value
    assert math.isfinite(e.residual) and e.residual >= 1.0
    assert 0 < e.iterations < 50  # stopped on divergence, not at the iteration limit


@pytest.fixture(scope="module")
def nominal_contact(tire):
    return tr.solve_contact(tire, 4000.0)


# ------------------------------------------- unit mistakes in CSV headers, studies, measurements


@pytest.mark.parametrize(
    "header, factor",
    [("runout_cm", 1e-2), ("runout_in", 0.0254), ("runout (mm)", 1e-3), ("radial_runout", 1.0)],
)
def test_csv_other_length_units_are_converted(tmp_path, header, factor):
    theta = np.arange(36) * 10.0
    y = 0.2e-3 * np.cos(np.radians(theta - 40.0))
    csv = tmp_path / "trace.csv"
    csv.write_text(
        f"angle_deg,{header}\n"
        + "".join(f"{float(t)!r},{float(v / factor)!r}\n" for t, v in zip(theta, y, strict=True))
    )
    assert tr.Runout.from_csv(csv).amplitude(1) == pytest.approx(0.2e-3, rel=1e-9)


@pytest.mark.parametrize(
    "cls, header",
    [
        (tr.Runout, "runout_ft"),
        (tr.Runout, "runout [furlong]"),
        (tr.Runout, "runout_pct"),
        (tr.StiffnessVariation, "stiffness_mm"),
        (tr.StiffnessVariation, "stiffness (m)"),
    ],
)
def test_csv_unknown_or_foreign_unit_is_refused(tmp_path, cls, header):
    csv = tmp_path / "trace.csv"
    csv.write_text(f"angle_deg,{header}\n0,0.01\n120,-0.005\n240,-0.005\n")
    _raises(lambda: cls.from_csv(csv), "column", "unit")


def _study(**fields):
    from tirering import montecarlo as mc

    return mc.Study.from_dict({"speeds_kmh": [60.0], **fields})


@pytest.mark.parametrize(
    "fields, parameter, hint",
    [
        ({"unbalance": {"mass": 15.0}}, "unbalance.mass", "grams"),
        ({"unbalance": {"mass": {"dist": "rayleigh", "scale": 8.0}}}, "unbalance.mass", "grams"),
        ({"unbalance": {"mass": 0.01, "angle": 90.0}}, "unbalance.angle", "degrees"),
        ({"mounting_angle": 180.0}, "mounting_angle", "degrees"),
        ({"runout": [{"order": 1, "amplitude": 0.2}]}, "runout[0].amplitude", "mm"),
        (
            {"rim_runout": [{"order": 1, "amplitude": {"dist": "rayleigh", "scale": 0.08}}]},
            "rim_runout[0].amplitude",
            "mm",
        ),
        (
            {"runout": [{"order": 2, "amplitude": 1e-4, "angle": 45.0}]},
            "runout[0].angle",
            "degrees",
        ),
        (
            {"stiffness_variation": [{"order": 1, "amplitude": 1.5}]},
            "stiffness_variation[0]",
            "5 %",
        ),
        (
            {"tire_scatter": {"EI": {"dist": "normal", "mean": 0.0, "sd": 5.0}}},
            "tire_scatter.EI",
            "5 %",
        ),
        ({"drum_radius": 0.01}, "drum_radius", "this tire"),
        ({"outputs": {"harmonics": 2, "harmoncs": 3}}, "outputs.harmoncs", "harmonics"),
    ],
)
def test_study_refuses_unit_mistakes_up_front(fields, parameter, hint):
    """SPEC §8's magnitude rules hold for a study's distributions as for a single run:
    a unit mistake is one ParameterError when the study is read, not a batch of failed
    or nonsense samples."""
    with pytest.raises(tr.ParameterError) as info:
        _study(**fields)
    assert info.value.parameter.startswith(parameter), (info.value.parameter, parameter)
    assert hint in str(info.value) and info.value.allowed


def test_study_keeps_plausible_magnitudes():
    s = _study(
        unbalance={"mass": {"dist": "rayleigh", "scale": 0.01}, "angle": "uniform_angle"},
        runout=[{"order": 1, "amplitude": {"dist": "rayleigh", "scale": 0.2e-3}}],
        mounting_angle=3.0,
        stiffness_variation=[{"order": 1, "amplitude": 0.05}],
        tire_scatter={"EI": {"dist": "normal", "mean": 0.0, "sd": 0.05}},
        drum_radius=0.8534 / 2,
    )
    assert s.drum_radius == pytest.approx(0.4267)


def test_study_file_not_text_is_a_parameter_error(tmp_path):
    from tirering import montecarlo as mc

    p = tmp_path / "study.toml"
    p.write_bytes(b"\xff\xfe\x00binary")
    _raises(lambda: mc.Study.from_toml(p), "study", "UTF-8")
    _raises(lambda: mc.Study.from_toml(tmp_path), "study", "readable")
    _raises(lambda: mc.Study.from_toml(tmp_path / "none.toml"), "study", "readable")


@pytest.mark.parametrize("column", ["phase", "mounting_angle", "sd_phase"])
def test_measurement_angles_in_degrees_under_a_rad_column_are_refused(column):
    row = {"speed_kmh": 60.0, "signal": "fz", "order": 1, "peak_to_peak": 100.0, "phase": 1.0}
    row[column] = 90.0
    e = _raises(lambda: tr.read_measurements([row]), column, f"{column}_deg")
    assert "degrees" in e.allowed


@pytest.mark.parametrize("kind", ["missing", "folder", "binary", "empty"])
def test_measurement_files_that_cannot_be_read_are_parameter_errors(tmp_path, kind):
    path = {"missing": tmp_path / "none.csv", "folder": tmp_path}.get(kind, tmp_path / "m.csv")
    if kind == "binary":
        path.write_bytes(b"\xff\xfe\x00\x01")
    if kind == "empty":
        path.write_text("")
    _raises(lambda: tr.read_measurements(path), "measurements")


def test_min_drum_radius_checks_its_inputs(tire):
    _raises(lambda: tr.min_drum_radius(None), "tire")
    _raises(lambda: tr.min_drum_radius(tire, window=0.0), "window")
    # R_d >= 2 (R + h0) window / pi (docs/model.md)
    assert tr.min_drum_radius(tire, window=0.3) == pytest.approx(
        2 * (tire.R + tire.h0) * 0.3 / math.pi, rel=1e-12
    )
