"""Identification of non-uniformity sources from force harmonics (SPEC §12)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

import tirering as tr
from tirering.identify import identify, read_measurements

LOAD = 4000.0
UNB = (0.015, 1.0)  # kg, rad
RUN = (2e-4, 0.3)  # m, rad
STIFF = (0.03, 2.0)  # 1, rad
TRUTH = {
    "unbalance": UNB[0] * np.exp(1j * UNB[1]),
    "runout": RUN[0] * np.exp(1j * RUN[1]),
    "stiffness_variation": STIFF[0] * np.exp(1j * STIFF[1]),
}


def _sources(sign: float = 1.0) -> dict:
    """The test tire's sources; ``sign=-1`` mirrors every angle (SPEC §10)."""
    return {
        "unbalance": tr.Unbalance(UNB[0], sign * UNB[1]),
        "runout": tr.Runout.harmonic(RUN[0], sign * RUN[1]),
        "stiffness_variation": tr.StiffnessVariation.harmonic(STIFF[0], sign * STIFF[1]),
    }


def _linear_rows(tire, speeds, signals=("fz", "fx"), direction="forward", orders=(1,), **src):
    """Measured harmonics computed independently of the identification: the fast solver
    run on the true sources (the mirrored tire for reverse, Fx sign-flipped)."""
    rows = []
    for v in speeds:
        h = tr.steady_harmonics(tire, v, LOAD, n_harmonics=max(orders), **src)
        for s in signals:
            t = h.harmonics(s)
            for k in orders:
                a = t.iloc[k - 1]
                phase = a.phase
                if direction == "reverse" and s in ("fx", "my"):
                    phase = (phase + math.pi) % (2 * math.pi)
                rows.append(
                    {
                        "speed_kmh": v,
                        "signal": s,
                        "order": k,
                        "peak_to_peak": a.peak_to_peak,
                        "phase": phase,
                        "direction": direction,
                    }
                )
    return pd.DataFrame(rows)


def _phasor(res, source, order=1):
    r = res.sources.set_index(["source", "order"]).loc[(source, order)]
    return complex(r.real, r.imag), r


# ---------------------------------------------------------------- (a) time stepping


@pytest.fixture(scope="module")
def sweep(tire) -> pd.DataFrame:
    """Time stepping of the test tire at 40..200 km/h (speed_sweep's wide table)."""
    return tr.speed_sweep(
        tire, [40.0, 80.0, 120.0, 160.0, 200.0], LOAD, progress=False, **_sources()
    )


def test_model_error_covers_time_stepping(tire, sweep):
    """Noise-free time-stepping data at 40/80/120 km/h: the fast solver's own error is
    all there is, and the truth lies within 2 sd (1.5 measured; 2.9-4 sd with the model
    error ignored) of every estimated component, with the noise estimated from the
    residuals and with (tiny) sd columns. With 1 % / 0.01 rad noise on top, no component
    is covered by 1 sd in fewer than 52 % of 300 draws (measured 57-88 %; without the
    model-error term 23-45 % for run-out and stiffness variation, and 44-52 % from the
    residuals with unit weights)."""
    long = read_measurements(sweep, orders=(1,))
    clean = long[(long.signal != "my") & (long.speed_kmh <= 120)].reset_index(drop=True)
    for sd in ({}, {"sd_peak_to_peak": 1e-4 * clean.peak_to_peak, "sd_phase": 1e-4}):
        res = identify(tire, clean.assign(**sd), load=LOAD)
        for name, z in TRUTH.items():
            est, row = _phasor(res, name)
            assert abs(z.real - est.real) < 2 * row.sd_real, (name, sd.keys(), z, est, row)
            assert abs(z.imag - est.imag) < 2 * row.sd_imag, (name, sd.keys(), z, est, row)
    res = identify(tire, clean, load=LOAD)
    for given in (True, False):
        hits = _coverage(res, clean, TRUTH, 0.01, 0.01, 300, given, seed=7)
        assert min(hits.values()) >= 0.52, (given, hits)
    bare = identify(tire, clean, load=LOAD, model_error=0.0)
    hits = _coverage(bare, clean, TRUTH, 0.01, 0.01, 300, True, seed=7)
    assert min(hits.values()) < 0.5, hits  # the test can tell the difference


def test_round_trip_against_time_stepping(tire, sweep):
    """Measurements from time stepping at 40/80/120 km/h (speed_sweep's wide table),
    1 % / 0.01 rad noise: sources back within 2 sd, HSU forecast at 160 and 200 km/h
    within its 2 sd and 5 % of time stepping."""
    long = read_measurements(sweep, orders=(1,))
    long = long[long.signal != "my"].reset_index(drop=True)
    low = long[long.speed_kmh <= 120].copy()
    high = long[long.speed_kmh > 120].set_index(["speed_kmh", "signal"])
    rng = np.random.default_rng(11)
    rel, sd_phase = 0.01, 0.01
    low["peak_to_peak"] *= 1 + rel * rng.standard_normal(len(low))
    low["phase"] += sd_phase * rng.standard_normal(len(low))
    low["sd_peak_to_peak"] = rel * low["peak_to_peak"]
    low["sd_phase"] = sd_phase
    res = identify(tire, low, load=LOAD)
    assert res.identifiable and res.sd_source == "given"
    for name, z in TRUTH.items():
        est, row = _phasor(res, name)
        assert abs(z.real - est.real) < 2 * row.sd_real, (name, z, est, row.sd_real)
        assert abs(z.imag - est.imag) < 2 * row.sd_imag, (name, z, est, row.sd_imag)
    # the unbalance (speed squared) is well determined; run-out and stiffness variation
    # act nearly alike, so their spread is set by the fast solver's model error (1 %)
    for name, frac in (("unbalance", 0.05), ("runout", 0.5)):
        row = _phasor(res, name)[1]
        assert max(row.sd_real, row.sd_imag) < frac * abs(TRUTH[name]), (name, row)
    pred = res.predict([160.0, 200.0]).set_index(["speed_kmh", "signal"])
    for key, row in pred.iterrows():
        truth = high.loc[key, "peak_to_peak"]
        assert abs(row.peak_to_peak - truth) < 2 * row.sd_peak_to_peak, (key, row, truth)
        assert abs(row.peak_to_peak / truth - 1) < 0.05
        assert row.determined
    # the forecast's phase too
    for key, row in pred.iterrows():
        d = (row.phase - high.loc[key, "phase"] + math.pi) % (2 * math.pi) - math.pi
        assert abs(d) < 2 * row.sd_phase + 1e-12


# ---------------------------------------------------------------- (b) calibration


def _coverage(res, clean, truth, rel, sd_phase, n_draws, given, seed):
    """Fraction of draws whose 1-sd interval holds the true component, per source and
    real/imaginary part, for noise of ``rel`` on the peak-to-peak and ``sd_phase`` (rad),
    all draws solved at once on the identification's design matrix."""
    rng = np.random.default_rng(seed)
    pp0, ph0 = clean["peak_to_peak"].to_numpy(), clean["phase"].to_numpy()
    pp = pp0 * (1 + rel * rng.standard_normal((n_draws, len(clean))))
    ph = ph0 + sd_phase * rng.standard_normal((n_draws, len(clean)))
    kw = {"sd_peak_to_peak": rel * pp0[None], "sd_phase": sd_phase} if given else {}
    out = res.refit(pp, ph, **kw)
    z = np.array([truth[n] for n in res.sources.source])
    return {
        f"{n}.{part}": float(
            np.mean(np.abs(out[part] - getattr(z, part))[:, i] < out[f"sd_{part}"][:, i])
        )
        for i, n in enumerate(res.sources.source)
        for part in ("real", "imag")
    }


@pytest.mark.parametrize("given", [True, False])
def test_reported_sd_is_calibrated(tire, given):
    """Data from the linear model with 2 % / 0.02 rad noise: each real component of each
    source falls inside its reported 1 sd interval 60-76 % of 400 draws, with the sd
    columns and with the noise estimated from the residuals (6 degrees of freedom:
    P(|t_6| < 1) = 64 %)."""
    clean = _linear_rows(tire, [40.0, 80.0, 120.0], **_sources())
    res = identify(tire, clean, load=LOAD, model_error=0.0)
    assert res.dof == 6
    hits = _coverage(res, clean, TRUTH, 0.02, 0.02, 400, given, seed=2026)
    assert set(hits) == {f"{n}.{p}" for n in TRUTH for p in ("real", "imag")}
    for key, h in hits.items():
        assert 0.60 <= h <= 0.76, (key, h, given)


def test_refit_of_one_data_set_is_identify(tire):
    """``refit`` on the design of an identification gives what ``identify`` gives for
    the same data, with and without sd columns."""
    clean = _linear_rows(tire, [40.0, 80.0, 120.0], **_sources())
    rng = np.random.default_rng(4)
    m = clean.assign(peak_to_peak=clean.peak_to_peak * (1 + 0.02 * rng.standard_normal(len(clean))))
    for sd in ({}, {"sd_peak_to_peak": 0.02 * m.peak_to_peak, "sd_phase": 0.02}):
        res = identify(tire, m.assign(**sd), load=LOAD)
        out = res.refit(
            m.peak_to_peak.to_numpy()[None],
            m.phase.to_numpy()[None],
            **{k: np.asarray(v)[None] if k == "sd_peak_to_peak" else v for k, v in sd.items()},
        )
        np.testing.assert_allclose(out["real"][0], res.sources.real, rtol=1e-9, atol=1e-15)
        np.testing.assert_allclose(out["sd_imag"][0], res.sources.sd_imag, rtol=1e-9)


# ---------------------------------------------------------------- magnitudes, calibration


def _magnitudes(tire, speeds, rel=0.0, seed=0, **src):
    """Peak-to-peak only (no phase column) of Fz and Fx H1 from the fast solver."""
    m = _linear_rows(tire, speeds, **src).drop(columns=["phase", "direction"])
    rng = np.random.default_rng(seed)
    m["peak_to_peak"] *= 1 + rel * rng.standard_normal(len(m))
    return m


def test_magnitudes_only_recover_the_sources_up_to_one_angle(tire):
    """Noise-free magnitudes at 4 speeds, unbalance and run-out unknown: the amplitudes
    and the angle between the sources come back; the largest source's angle is fixed
    at 0 and said; every start is in the table, the best is the true optimum."""
    src = {k: v for k, v in _sources().items() if k != "stiffness_variation"}
    m = _magnitudes(tire, [40.0, 80.0, 120.0, 160.0], **src)
    res = identify(tire, m, load=LOAD, unknown=("unbalance", "runout"), starts=6)
    assert res.magnitudes_only and res.fixed_angle == {1: "unbalance"}
    assert "fixed at 0" in res.report()
    s = res.sources.set_index("source")
    assert s.loc["unbalance", "angle"] == 0.0 and s.loc["unbalance", "angle_fixed"]
    assert s.loc["unbalance", "amplitude"] == pytest.approx(UNB[0], rel=1e-5)
    assert s.loc["runout", "amplitude"] == pytest.approx(RUN[0], rel=1e-5)
    assert s.loc["runout", "angle"] == pytest.approx(RUN[1] - UNB[1], abs=1e-5)
    assert len(res.starts) == 6 and res.starts.best.any()
    spread = res.spread()
    assert spread.cost.iloc[0] == pytest.approx(res.starts.cost.min())
    assert spread.starts.sum() == 6
    # the forecast is the fast solver on the true sources (the common angle drops out)
    pred = res.predict([220.0]).set_index("signal")
    direct = tr.steady_harmonics(tire, 220.0, LOAD, **src)
    for sig in ("fz", "fx"):
        pp = direct.harmonics(sig).peak_to_peak.iloc[0]
        assert pred.loc[sig, "peak_to_peak"] == pytest.approx(pp, rel=1e-5)
    # the same data with a phase column, told to use the magnitudes only
    with_phase = _linear_rows(tire, [40.0, 80.0, 120.0, 160.0], **src)
    again = identify(
        tire, with_phase, load=LOAD, unknown=("unbalance", "runout"), magnitudes_only=True
    )
    np.testing.assert_allclose(again.sources.amplitude, res.sources.amplitude, rtol=1e-5)


def test_calibrate_k_bx_from_a_magnitude_sweep(tire):
    """SPEC §12's check: k_bx 20 % above the start, magnitude-only Fz/Fx H1 at 6 speeds
    40-200 km/h with 1 % noise from the model with the true k_bx: k_bx back within 5 %,
    the 240 km/h forecast within 3 %. Freed as well, k_bt (+20 % moves Fx H1 by only
    0.3-0.6 %) is reported as not determined."""
    true = tire.replace(k_bx=1.2 * tire.k_bx)
    src = {k: v for k, v in _sources().items() if k != "stiffness_variation"}
    m = _magnitudes(true, list(np.linspace(40.0, 200.0, 6)), rel=0.01, seed=3, **src)
    unknown = ("unbalance", "runout")
    res = identify(tire, m, load=LOAD, unknown=unknown, calibrate=("k_bx",))
    cal = res.calibration.set_index("parameter")
    assert cal.loc["k_bx", "value"] == pytest.approx(true.k_bx, rel=0.05)
    assert cal.loc["k_bx", "determined"] and cal.loc["k_bx", "rel_se"] < 0.10
    assert res.tire.k_bx == cal.loc["k_bx", "value"]
    direct = tr.steady_harmonics(true, 240.0, LOAD, **src)
    pred = res.predict([240.0]).set_index("signal")
    for sig in ("fz", "fx"):
        pp = direct.harmonics(sig).peak_to_peak.iloc[0]
        assert pred.loc[sig, "peak_to_peak"] == pytest.approx(pp, rel=0.03), sig
    # the premise: +20 % on k_bt moves Fx H1 by well under the 1 % noise
    stiff_bt = true.replace(k_bt=1.2 * true.k_bt)
    for v in (120.0, 200.0):
        a, b = (
            tr.steady_harmonics(t, v, LOAD, **src).harmonics("fx").peak_to_peak.iloc[0]
            for t in (true, stiff_bt)
        )
        assert abs(b / a - 1) < 0.01, (v, b / a)
    both = identify(tire, m, load=LOAD, unknown=unknown, calibrate=("k_bx", "k_bt"))
    cal = both.calibration.set_index("parameter")
    assert not cal.loc["k_bt", "determined"] and cal.loc["k_bt", "rel_se"] > 0.10
    assert "k_bt" in both.report()


def test_calibrate_with_phases_recovers_k_bx_exactly(tire):
    """Noise-free phasors (from the fast solver on a tire with k_bx 20 % up) at 5 speeds,
    all three sources unknown: k_bx comes back to 1e-4 and the sources to 1e-4."""
    true = tire.replace(k_bx=1.2 * tire.k_bx)
    m = _linear_rows(true, [40.0, 80.0, 120.0, 160.0, 200.0], **_sources())
    res = identify(tire, m, load=LOAD, calibrate="k_bx")
    assert res.tire.k_bx == pytest.approx(true.k_bx, rel=1e-4)
    assert not res.magnitudes_only and res.fixed_angle == {}
    for name, z in TRUTH.items():
        assert abs(_phasor(res, name)[0] - z) < 1e-4 * abs(z), name


def test_magnitudes_too_few_are_reported_not_raised(tire):
    """One magnitude, two complex sources: rank-deficient, reported, finite."""
    src = {k: v for k, v in _sources().items() if k != "stiffness_variation"}
    m = _magnitudes(tire, [40.0], **src)[lambda d: d.signal == "fz"]
    res = identify(tire, m, load=LOAD, unknown=("unbalance", "runout"), starts=2)
    assert not res.identifiable and res.sd_source == "none"
    assert [set(g) for g in res.confounded] == [{"unbalance", "runout"}]
    assert np.isfinite(res.sources.select_dtypes("number").to_numpy()).all()


def test_calibrate_refused_without_four_speeds_per_signal(tire, good):
    with pytest.raises(tr.ParameterError) as e:
        identify(tire, good, load=LOAD, calibrate=("k_bx",))
    assert e.value.parameter == "calibrate"
    assert "fx at 2 (40, 80 km/h)" in str(e.value) and "fz at 2" in str(e.value)
    with pytest.raises(tr.ParameterError) as e:
        identify(tire, good, load=LOAD, calibrate=("EI",))
    assert e.value.parameter == "calibrate"


# ---------------------------------------------------------------- exactness


def test_noise_free_linear_data_recovered_exactly_orders_1_to_3(tire):
    """Superposition check: linear-model data for three orders (run-out and stiffness at
    every order, unbalance at order 1) come back to the true phasors."""
    runout = tr.Runout.harmonics([(1, 2e-4, 0.3), (2, 1e-4, 1.1), (3, 5e-5, -0.4)])
    stiff = tr.StiffnessVariation.harmonics([(1, 0.03, 2.0), (2, 0.02, 0.5), (3, 0.01, 2.5)])
    unb = tr.Unbalance(0.02, 4.0)
    m = _linear_rows(
        tire,
        [40.0, 100.0, 160.0],
        orders=(1, 2, 3),
        unbalance=unb,
        runout=runout,
        stiffness_variation=stiff,
    )
    res = identify(tire, m, load=LOAD, orders=(1, 2, 3))
    assert res.identifiable
    for k in (1, 2, 3):
        z, _ = _phasor(res, "runout", k)
        assert abs(z - complex(runout.cos[k], runout.sin[k])) < 1e-6 * abs(z)
        z, _ = _phasor(res, "stiffness_variation", k)
        assert abs(z - complex(stiff.cos[k], stiff.sin[k])) < 1e-6 * abs(z)
    z, row = _phasor(res, "unbalance", 1)
    assert abs(z - 0.02 * np.exp(4j)) < 1e-6
    assert row.amplitude == pytest.approx(0.02, rel=1e-6)
    assert row.angle == pytest.approx(4.0 - 2 * math.pi, abs=1e-6)  # in (-pi, pi]
    assert res.reference_mass == pytest.approx(0.02, rel=1e-3)
    assert (res.residuals[["residual_real", "residual_imag"]].abs().to_numpy() < 1e-6).all()
    assert not res.sources.select_dtypes("number").isna().any().any()
    # the forecast equals the fast solver run on the true sources
    direct = tr.steady_harmonics(
        tire, 220.0, LOAD, n_harmonics=3, unbalance=unb, runout=runout, stiffness_variation=stiff
    )
    pred = res.predict([220.0], ("fz", "fx"))
    for s in ("fz", "fx"):
        t = direct.harmonics(s)
        p = pred[pred.signal == s].set_index("order")
        for k in (1, 2, 3):
            assert p.loc[k, "peak_to_peak"] == pytest.approx(t.iloc[k - 1].peak_to_peak, rel=1e-6)


def test_forecast_of_one_signal_equals_its_rows_of_the_full_forecast(tire):
    """``predict(signals="fz")`` (one signal by name) and ``("my",)`` give the rows, the
    propagated sd and the model-error share, of those signals in the full forecast: the
    model-error scale is the largest harmonic of the kind at that speed, whichever
    signals are asked for."""
    m = _linear_rows(tire, [40.0, 100.0, 160.0], **_sources())
    res = identify(tire, m, load=LOAD)
    full = res.predict([60.0, 200.0], ("fz", "fx", "my"))
    cols = ["peak_to_peak", "phase", "sd_peak_to_peak", "sd_phase"]
    for signals in ("fz", ("fx",), ("my",)):
        one = res.predict([60.0, 200.0], signals)
        name = signals if isinstance(signals, str) else signals[0]
        assert set(one.signal) == {name}
        ref = full[full.signal == name].reset_index(drop=True)
        np.testing.assert_allclose(one[cols].to_numpy(), ref[cols].to_numpy(), rtol=1e-12)
        assert (one.sd_peak_to_peak > 0).all()


def test_residual_noise_estimate_when_no_sd_columns(tire):
    clean = _linear_rows(tire, [40.0, 80.0, 120.0], **_sources())
    rng = np.random.default_rng(5)
    m = clean.copy()
    m["peak_to_peak"] *= 1 + 0.02 * rng.standard_normal(len(m))
    res = identify(tire, m, load=LOAD, model_error=0.0)
    assert res.sd_source == "residuals" and res.dof == 6
    # the relative noise: 2 % on the peak-to-peak only, so ~1.4 % per component
    assert 0.005 < res.noise_scale < 0.05
    assert (res.sources["sd_real"] > 0).all()
    exact = identify(tire, clean, load=LOAD, model_error=0.0)
    assert exact.noise_scale < 1e-6
    # with the model-error floor, 2 % noise on the peak-to-peak only is within what
    # the floor explains at these speeds or above it; either way the sd are > 0
    floor = identify(tire, m, load=LOAD)
    assert (floor.sources["sd_real"] > 0).all()


# ---------------------------------------------------------------- known sources, mountings


def test_known_runout_is_subtracted(tire):
    src = _sources()
    m = _linear_rows(tire, [30.0, 90.0], signals=("fz",), **src)
    res = identify(tire, m, load=LOAD, known=src["runout"])
    assert set(res.sources.source) == {"unbalance", "stiffness_variation"}
    assert res.identifiable
    for name in ("unbalance", "stiffness_variation"):
        z, _ = _phasor(res, name)
        assert abs(z - TRUTH[name]) < 1e-6 * abs(TRUTH[name])
    # the Case form with the balancer's unbalance known too
    case = tr.Case(unbalance=src["unbalance"], runout=src["runout"])
    res = identify(tire, m, load=LOAD, known=case)
    assert list(res.sources.source) == ["stiffness_variation"]
    assert abs(_phasor(res, "stiffness_variation")[0] - TRUTH["stiffness_variation"]) < 1e-8


def test_two_mountings_separate_tread_and_rim_runout(tire):
    rim = tr.Runout.harmonic(1e-4, 2.5)
    tread = tr.Runout.harmonic(*RUN)
    frames = []
    for mount in (0.0, 2.0):
        f = _linear_rows(tire, [30.0, 90.0], runout=tread, rim_runout=rim, mounting_angle=mount)
        f["mounting_angle"] = mount
        frames.append(f)
    res = identify(tire, pd.concat(frames), load=LOAD, unknown=("runout",))
    assert res.identifiable
    assert abs(_phasor(res, "runout")[0] - TRUTH["runout"]) < 1e-6 * RUN[0]
    assert abs(_phasor(res, "rim_runout")[0] - 1e-4 * np.exp(2.5j)) < 1e-6 * 1e-4
    # one mounting: the assembly run-out y + y_rim(theta + theta_m) at that mounting
    one = identify(tire, frames[1], load=LOAD, unknown=("runout",))
    assert list(one.sources.source) == ["runout"]
    assembly = TRUTH["runout"] + 1e-4 * np.exp(2.5j) * np.exp(-1j * 2.0)
    assert abs(_phasor(one, "runout")[0] - assembly) < 1e-6 * RUN[0]


# ---------------------------------------------------------------- (c) rank deficiency


def test_rfv_at_one_speed_is_reported_rank_deficient(tire):
    m = _linear_rows(tire, [10.0], signals=("fz",), **_sources())
    res = identify(tire, m, load=LOAD)
    assert res.identifiable is False
    groups = [set(g) for g in res.confounded]
    assert any({"runout", "stiffness_variation", "unbalance"} <= g for g in groups)
    assert not res.sources["identifiable"].any()
    numeric = res.sources.select_dtypes("number").to_numpy()
    assert np.isfinite(numeric).all()
    assert res.singular_values[1].min() < 1e-8 * res.singular_values[1].max()
    # a forecast at another speed depends on what the data did not see
    pred = res.predict([100.0])
    assert not pred["determined"].any()
    assert np.isfinite(pred.select_dtypes("number").to_numpy()).all()
    # with the unbalance known the data still cannot split run-out and stiffness
    res = identify(tire, m, load=LOAD, unknown=("runout", "stiffness_variation"))
    assert [set(g) for g in res.confounded] == [{"runout", "stiffness_variation"}]
    assert res.confounded[0].order == 1


# ---------------------------------------------------------------- (e) both directions


def test_reverse_runs_separate_runout_from_stiffness(tire):
    """RFV at one speed forward only: run-out and stiffness variation confounded; the
    same speed run in both directions separates them (the patch's fore-aft asymmetry
    turns their relative phase the other way in reverse)."""
    fwd = _linear_rows(tire, [60.0], signals=("fz",), **_sources())
    rev = _linear_rows(tire, [60.0], signals=("fz",), direction="reverse", **_sources(-1.0))
    unknown = ("runout", "stiffness_variation")
    known = _sources()["unbalance"]
    one = identify(tire, fwd, load=LOAD, unknown=unknown, known=known)
    assert not one.identifiable
    both = identify(tire, pd.concat([fwd, rev]), load=LOAD, unknown=unknown, known=known)
    assert both.identifiable
    for name in unknown:
        assert abs(_phasor(both, name)[0] - TRUTH[name]) < 1e-5 * abs(TRUTH[name])
    # a reverse forecast of an identified tire is the forward one of the mirror image
    pred = both.predict([150.0], direction="reverse").set_index("signal")
    mirror = tr.steady_harmonics(
        tire,
        150.0,
        LOAD,
        runout=_sources(-1.0)["runout"],
        stiffness_variation=_sources(-1.0)["stiffness_variation"],
        unbalance=_sources(-1.0)["unbalance"],
    )
    for s, flip in (("fz", 0.0), ("fx", math.pi)):
        h = mirror.harmonics(s).iloc[0]
        assert pred.loc[s, "peak_to_peak"] == pytest.approx(h.peak_to_peak, rel=1e-6)
        d = (pred.loc[s, "phase"] - h.phase - flip + math.pi) % (2 * math.pi) - math.pi
        assert abs(d) < 1e-6


# ---------------------------------------------------------------- (d) bad input


@pytest.fixture(scope="module")
def good(tire) -> pd.DataFrame:
    return _linear_rows(tire, [40.0, 80.0], **_sources())


@pytest.mark.parametrize(
    ("change", "parameter"),
    [
        (lambda m: m.drop(columns="peak_to_peak"), "peak_to_peak"),
        (lambda m: m.drop(columns="signal"), "signal"),
        (lambda m: m.assign(phase_deg=np.rad2deg(m.phase)), "phase"),
        (lambda m: m.assign(order=2), "order"),
        (
            lambda m: m.assign(peak_to_peak=np.where(m.index == 1, np.nan, m.peak_to_peak)),
            "peak_to_peak",
        ),
        (lambda m: m.assign(speed_kmh=np.where(m.index == 0, 0.0, m.speed_kmh)), "speed_kmh"),
        (lambda m: m.assign(speed_kmh=np.where(m.index == 0, 450.0, m.speed_kmh)), "speed_kmh"),
        (lambda m: m.assign(speed_kmh=np.where(m.index == 0, -5.0, m.speed_kmh)), "speed_kmh"),
        (lambda m: m.assign(signal="fy"), "signal"),
        (lambda m: m.assign(direction="sideways"), "direction"),
        (lambda m: m.assign(peak_to_peak=-m.peak_to_peak), "peak_to_peak"),
        (lambda m: m.assign(sd_peak_to_peak=0.0), "sd_peak_to_peak"),
        (lambda m: m.assign(sd_phase=np.nan), "sd_phase"),
        (lambda m: m.iloc[:0], "measurements"),
    ],
)
def test_bad_measurements_raise_parameter_error(tire, good, change, parameter):
    with pytest.raises(tr.ParameterError) as e:
        identify(tire, change(good.copy()), load=LOAD)
    assert e.value.parameter == parameter


def test_bad_arguments_raise_parameter_error(tire, good):
    cases = [
        ({"load": -1.0}, "load"),
        ({"unknown": ("runout", "tread_wear")}, "unknown"),
        ({"orders": (0,)}, "orders"),
        ({"model_error": -0.1}, "model_error"),
        ({"known": 3.0}, "known"),
        ({"known": tr.Unbalance(0.01, 0.0, radius=0.3)}, "known.unbalance.radius"),
    ]
    for kw, name in cases:
        args = {"load": LOAD, **kw}
        with pytest.raises(tr.ParameterError) as e:
            identify(tire, good, **args)
        assert e.value.parameter == name
    res = identify(tire, good, load=LOAD)
    with pytest.raises(tr.ParameterError) as e:
        res.predict([100.0, 500.0])
    assert e.value.parameter == "speeds_kmh"
    with pytest.raises(tr.ParameterError) as e:
        res.predict([100.0], direction="backward")
    assert e.value.parameter == "direction"


def test_phase_in_degrees_and_csv(tire, good, tmp_path):
    deg = good.drop(columns="phase").assign(phase_deg=np.rad2deg(good.phase))
    path = tmp_path / "m.csv"
    deg.to_csv(path, index=False)
    a = identify(tire, good, load=LOAD)
    b = identify(tire, path, load=LOAD)
    np.testing.assert_allclose(a.sources["real"], b.sources["real"], rtol=1e-9)


# ---------------------------------------------------------------- CLI


def test_cli_identify_writes_forecast_and_plot(tire, tmp_path, capsys):
    from tirering.cli import main

    src = _sources()
    m = _linear_rows(tire, [40.0, 80.0, 120.0], **src)
    m["sd_peak_to_peak"] = 0.01 * m["peak_to_peak"]
    m["sd_phase"] = 0.01
    meas = tmp_path / "measurements.csv"
    m.drop(columns="phase").assign(phase_deg=np.rad2deg(m.phase)).to_csv(meas, index=False)
    theta = np.arange(72) * 5.0
    runout = tmp_path / "runout.csv"
    pd.DataFrame({"angle_deg": theta, "runout_m": src["runout"](np.deg2rad(theta))}).to_csv(
        runout, index=False
    )
    out, png = tmp_path / "forecast.csv", tmp_path / "forecast.png"
    argv = [
        "identify",
        str(meas),
        "--known-runout",
        str(runout),
        "--predict",
        "20:240:20",
        "--out",
        str(out),
        "--plot",
        str(png),
    ]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "identifiable: True" in text and "stiffness_variation" in text
    fc = pd.read_csv(out)
    assert sorted(fc.speed_kmh.unique()) == pytest.approx(np.arange(20.0, 241.0, 20.0))
    assert png.stat().st_size > 10_000
    # the same as the API with the run-out known
    res = identify(tire, m, load=LOAD, known=tr.Runout.from_csv(runout))
    ref = res.predict(np.arange(20.0, 241.0, 20.0))
    np.testing.assert_allclose(fc.peak_to_peak, ref.peak_to_peak, rtol=1e-9)
    np.testing.assert_allclose(fc.sd_peak_to_peak, ref.sd_peak_to_peak, rtol=1e-9)


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        (["--predict", "240:20:20"], "--predict"),
        (["--predict", "20:500:20"], "--predict"),
        (["--unknown", "runout,wear"], "--unknown"),
        (["--known-runout", "nope.csv"], "--known-runout"),
    ],
)
def test_cli_identify_mistakes_exit_2_with_one_line(tire, tmp_path, capsys, good, extra, needle):
    from tirering.cli import main

    meas = tmp_path / "m.csv"
    good.to_csv(meas, index=False)
    assert main(["identify", str(meas), *extra]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("tirering: error:") and needle in err[0]


def test_cli_identify_bad_column_is_a_parameter_error(tmp_path, capsys, good):
    from tirering.cli import main

    meas = tmp_path / "m.csv"
    good.assign(speed_kmh=500.0).to_csv(meas, index=False)
    assert main(["identify", str(meas)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("tirering: error: ParameterError") and "speed_kmh" in err


def test_cli_identify_magnitudes_and_calibration(tire, tmp_path, capsys):
    """A magnitude-only CSV (no phase column) with ``--calibrate k_bx``: the forecast
    is the API's; ``--magnitudes-only`` ignores a phase column."""
    from tirering.cli import main

    src = {k: v for k, v in _sources().items() if k != "stiffness_variation"}
    m = _magnitudes(tire, [40.0, 80.0, 120.0, 160.0], rel=0.01, seed=1, **src)
    meas, out = tmp_path / "hsu.csv", tmp_path / "fc.csv"
    m.to_csv(meas, index=False)
    argv = ["identify", str(meas), "--unknown", "unbalance,runout", "--calibrate", "k_bx"]
    assert main([*argv, "--predict", "240", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "fixed at 0" in text and "k_bx" in text
    res = identify(tire, m, load=LOAD, unknown=("unbalance", "runout"), calibrate=("k_bx",))
    ref = res.predict([240.0])
    np.testing.assert_allclose(pd.read_csv(out).peak_to_peak, ref.peak_to_peak, rtol=1e-9)
    with_phase = tmp_path / "with_phase.csv"
    _linear_rows(tire, [40.0, 80.0], **src).to_csv(with_phase, index=False)
    assert main(["identify", str(with_phase), "--magnitudes-only", "--unknown", "runout"]) == 0
    assert "magnitude-only H1" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("extra", "needle"),
    [(["--calibrate", "EI"], "--calibrate"), (["--calibrate", "k_bx"], "calibrate")],
)
def test_cli_calibrate_mistakes_exit_2_with_one_line(tmp_path, capsys, good, extra, needle):
    from tirering.cli import main

    meas = tmp_path / "m.csv"
    good.to_csv(meas, index=False)
    assert main(["identify", str(meas), *extra]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("tirering: error:") and needle in err[0]
