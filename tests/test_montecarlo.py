"""Monte-Carlo studies: validation, determinism, the fast solver against time stepping,
failures kept per sample, kill-and-resume, the Dask backend, summaries."""

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import tirering as tr
from tirering import montecarlo as mc

ROOT = Path(__file__).resolve().parents[1]
STUDY = {
    "speeds_kmh": [60, 150],
    "outputs": {"harmonics": 3},
    "unbalance": {"mass": {"dist": "rayleigh", "scale": 0.008}, "angle": "uniform_angle"},
    "runout": [
        {"order": 1, "amplitude": {"dist": "rayleigh", "scale": 0.1e-3}},
        {"order": 2, "amplitude": {"dist": "uniform", "low": 0.0, "high": 0.05e-3}},
    ],
    "rim_runout": [{"order": 1, "amplitude": {"dist": "rayleigh", "scale": 0.05e-3}}],
    "mounting_angle": "uniform_angle",
    "stiffness_variation": [{"order": 1, "amplitude": {"dist": "normal", "mean": 0, "sd": 0.01}}],
    "limits": {"fz_h1_pp": 60.0},
}


def _case_of(row):
    """The non-uniformities of one drawn sample of STUDY, rebuilt from its input columns."""
    return {
        "unbalance": tr.Unbalance(row.unbalance_mass, row.unbalance_angle),
        "runout": tr.Runout.harmonic(row.runout_h1_amplitude, row.runout_h1_angle, 1)
        + tr.Runout.harmonic(row.runout_h2_amplitude, row.runout_h2_angle, 2),
        "rim_runout": tr.Runout.harmonic(row.rim_runout_h1_amplitude, row.rim_runout_h1_angle, 1),
        "mounting_angle": row.mounting_angle,
        "stiffness_variation": tr.StiffnessVariation.harmonic(
            row.stiffness_variation_h1_amplitude, row.stiffness_variation_h1_angle, 1
        ),
    }


@pytest.fixture(scope="module")
def study():
    return mc.Study.from_dict(STUDY)


@pytest.mark.parametrize(
    ("patch", "field"),
    [
        ({"speeds_kmh": [60, -1]}, "speeds_kmh[1]"),
        ({"speeds_kmh": []}, "speeds_kmh"),
        ({"load": 0}, "load"),
        ({"whatever": 1}, "whatever"),
        ({"tire_scatter": {"nope": 0.05}}, "tire_scatter.nope"),
        ({"tire_scatter": {"k_u": {"dist": "normal", "mean": 0, "sd": -1}}}, "tire_scatter.k_u.sd"),
        (
            {"runout": [{"order": 1, "amplitude": {"dist": "rayleigh", "scale": -1}}]},
            "runout[0].amplitude.scale",
        ),
        ({"runout": [{"order": 0, "amplitude": 1e-4}]}, "runout[0].order"),
        (
            {"runout": [{"order": 1, "amplitude": {"dist": "weibull", "k": 2}}]},
            "runout[0].amplitude.dist",
        ),
        ({"unbalance": {"mass": -0.01}}, "unbalance.mass"),
        (
            {"unbalance": {"mass": {"dist": "uniform", "low": 0.01, "high": 0.0}}},
            "unbalance.mass.high",
        ),
        ({"limits": {"nope": 3.0}}, "limits.nope"),
        ({"outputs": {"harmonics": 0}}, "outputs.harmonics"),
    ],
)
def test_bad_study_names_the_field(patch, field):
    with pytest.raises(tr.ParameterError) as info:
        mc.Study.from_dict({**STUDY, **patch})
    assert info.value.parameter == field


def test_deterministic_across_threads_and_chunks(study):
    a = mc.run(study, 400, seed=11, threads=1, chunk_size=400, progress=False)
    b = mc.run(study, 400, seed=11, threads=2, chunk_size=37, progress=False)
    pd.testing.assert_frame_equal(a, b)
    c = mc.run(study, 400, seed=12, progress=False)
    assert not np.allclose(a.fz_h1_pp, c.fz_h1_pp)
    assert len(a) == 800 and a.ok.all()


def test_sample_outputs_equal_the_fast_solver_for_its_drawn_inputs(study):
    df = mc.run(study, 5, seed=3, progress=False)
    row = df[(df["sample"] == 4) & (df.speed_kmh == 150.0)].iloc[0]
    r = tr.steady_harmonics(
        study.tire,
        150.0,
        n_harmonics=3,
        **_case_of(row),
    )
    for k in (1, 2):
        assert row[f"fz_h{k}_pp"] == pytest.approx(r.harmonics("fz").peak_to_peak[k - 1], rel=1e-12)
    assert row.fx_pp == pytest.approx(r.peak_to_peak("fx"), rel=1e-12)


@pytest.mark.parametrize("speed", [20.0, 110.0, 200.0])
def test_fast_solver_matches_time_stepping_within_two_percent(tire, speed):
    kw = {"unbalance": tr.Unbalance(0.015, 0.8), "runout": tr.Runout.harmonic(0.2e-3, 0.0)}
    fast = tr.steady_harmonics(tire, speed, **kw)
    slow = tr.simulate(tire, speed, **kw)
    for s in ("fz", "fx"):
        a, b = fast.harmonics(s).amplitude[0], slow.harmonics(s).amplitude[0]
        assert abs(a - b) < 0.02 * b, (s, a, b)
        pa, pb = fast.harmonics(s).phase[0], slow.harmonics(s).phase[0]
        assert abs((pa - pb + math.pi) % (2 * math.pi) - math.pi) < 0.02


def test_failed_samples_are_kept_with_their_reason():
    bad = {
        **STUDY,
        "stiffness_variation": [
            {"order": 1, "amplitude": {"dist": "normal", "mean": 0, "sd": 0.8}}
        ],
    }
    df = mc.run(mc.Study.from_dict(bad), 200, seed=2, progress=False)
    failed = df[~df.ok]
    assert 0 < len(failed) < len(df)
    assert failed.error.str.contains("stiffness_variation").all()
    assert failed.fz_h1_pp.isna().all() and df[df.ok].fz_h1_pp.notna().all()


def test_summaries_against_a_population_with_a_closed_form(tire):
    """Only the unbalance mass scatters (uniform 0..20 g at a fixed angle): the linear
    model makes every output proportional to the mass (within 5e-4 relative, 1.2e-4 seen), so
    exceedance and percentiles follow from the drawn masses and from the uniform law,
    without the summaries' code."""
    lo, hi, n = 0.0, 0.02, 4000
    only_mass = {
        "speeds_kmh": [60, 150],
        "outputs": {"harmonics": 2},
        "unbalance": {"mass": {"dist": "uniform", "low": lo, "high": hi}, "angle": 0.4},
    }
    df = mc.run(mc.Study.from_dict(only_mass), n, seed=5, progress=False)
    for v in (60.0, 150.0):
        ref = tr.steady_harmonics(tire, v, unbalance=tr.Unbalance(0.01, 0.4), n_harmonics=2)
        c = ref.harmonics("fz").peak_to_peak[0] / 0.01  # N per kg
        g = df[df.speed_kmh == v]
        np.testing.assert_allclose(g.fz_h1_pp, c * g.unbalance_mass, rtol=5e-4)
        limit = c * 0.013
        ex = mc.exceedance(df, {"fz_h1_pp": limit}).set_index("speed_kmh").loc[v]
        assert ex.n == n
        # exact count; only a mass within the proportionality error of 13 g is ambiguous
        ambiguous = (np.abs(g.unbalance_mass / 0.013 - 1) < 5e-4).sum()
        assert abs(ex.probability * n - (g.unbalance_mass > 0.013).sum()) <= ambiguous
        p = (hi - 0.013) / (hi - lo)
        assert abs(ex.probability - p) < 4 * math.sqrt(p * (1 - p) / n)
        q = mc.percentiles(df, ["fz_h1_pp"], q=(0.1, 0.5, 0.9)).set_index("speed_kmh").loc[v]
        np.testing.assert_allclose(
            q.fz_h1_pp, c * np.quantile(g.unbalance_mass, q["quantile"]), rtol=5e-4
        )
        # and the uniform law's quantiles within sampling error (sd of a quantile of U)
        sd = (hi - lo) * np.sqrt(q["quantile"] * (1 - q["quantile"]) / n)
        assert (np.abs(q.fz_h1_pp / c - (lo + (hi - lo) * q["quantile"])) < 4 * sd).all()


def test_sensitivity_names_the_driver(study):
    df = mc.run(study, 2000, seed=5, progress=False)
    rank = mc.sensitivity(df, "fx_h1_pp", 150.0)
    # at speed the tangential force is driven by the unbalance mass
    assert rank.input[0] == "unbalance_mass"


def test_match_mounting_and_balance():
    t = tr.Runout.harmonic(0.1e-3, 0.7)
    r = tr.Runout.harmonic(0.1e-3, 2.0)
    m = mc.match_mounting(t, r)
    assembly = t + r.__class__(*_shift(r, m))
    assert assembly.amplitude(1) < 1e-12
    # the counterweight leaves no centrifugal force at any wheel position: sum the two
    # point masses' m r w^2 vectors in Cartesian components
    m_a, a, r_a, r_c = 0.015, 0.3, 0.3265, 0.2032
    m_c, c = mc.balance(m_a, a, r_a, r_c)
    assert m_c > 0 and 0 <= c < 2 * math.pi
    psi = np.linspace(0, 2 * np.pi, 13)
    for u in (np.cos, np.sin):
        f = m_a * r_a * u(a + psi) + m_c * r_c * u(c + psi)
        assert np.abs(f).max() < 1e-15
    # a balance that cancels is the only one: a 1 % lighter weight leaves 1 % of the force
    f = m_a * r_a * np.cos(a) + 0.99 * m_c * r_c * np.cos(c)
    assert abs(f) == pytest.approx(0.01 * m_a * r_a * abs(np.cos(a)), rel=1e-9)


def _shift(r, m):
    # series of theta -> r(theta + m): what the rim contributes at mounting angle m
    k = np.arange(len(r.cos))
    c, s = np.asarray(r.cos), np.asarray(r.sin)
    return (
        tuple(c * np.cos(k * m) + s * np.sin(k * m)),
        tuple(s * np.cos(k * m) - c * np.sin(k * m)),
    )


def test_dask_backend_gives_identical_results(study):
    from dask import distributed

    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None
    ) as cluster:
        with distributed.Client(cluster) as client:
            a = mc.run(
                study, 600, seed=4, chunk_size=150, backend="dask", client=client, progress=False
            )
    b = mc.run(study, 600, seed=4, chunk_size=600, progress=False)
    pd.testing.assert_frame_equal(a, b)


def test_tire_scatter_samples_match_their_own_tire(study):
    scattered = mc.Study.from_dict(
        {
            **STUDY,
            "speeds_kmh": [120],
            "tire_scatter": {
                "k_u": {"dist": "normal", "mean": 0, "sd": 0.05},
                "k_tread_n": {"dist": "uniform", "low": -0.1, "high": 0.1},
            },
        }
    )
    a = mc.run(scattered, 4, seed=8, threads=1, progress=False)
    b = mc.run(scattered, 4, seed=8, threads=2, chunk_size=3, progress=False)
    pd.testing.assert_frame_equal(a, b)
    # the non-uniformity draws do not depend on the scatter (drawn last)
    plain = mc.run(mc.Study.from_dict({**STUDY, "speeds_kmh": [120]}), 4, seed=8, progress=False)
    np.testing.assert_array_equal(a.unbalance_mass, plain.unbalance_mass)
    row = a.iloc[2]
    tire = study.tire.replace(
        k_u=study.tire.k_u * (1 + row.tire_k_u),
        k_tread_n=study.tire.k_tread_n * (1 + row.tire_k_tread_n),
    )
    r = tr.steady_harmonics(
        tire,
        120.0,
        n_harmonics=3,
        **_case_of(row),
    )
    assert row.fz_h1_pp == pytest.approx(r.harmonics("fz").peak_to_peak[0], rel=1e-12)
    with pytest.raises(tr.ParameterError) as info:
        mc.Study.from_dict({**STUDY, "tire_scatter": {"nonsense": 0.1}})
    assert info.value.parameter == "tire_scatter.nonsense"


def test_cli_montecarlo(tmp_path):
    from tirering.cli import main

    out = tmp_path / "r.parquet"
    study = str(ROOT / "examples" / "study.toml")
    assert main(["montecarlo", study, "--out", str(out), "--n", "300", "--quiet"]) == 0
    df = mc.StudyResult.open(out).to_pandas()
    assert len(df) == 900 and df.ok.all()
    assert (tmp_path / "r_exceedance.png").stat().st_size > 0


def test_time_stepping_is_selectable_and_agrees_on_a_population():
    small = mc.Study.from_dict({**STUDY, "speeds_kmh": [100], "stiffness_variation": []})
    fast = mc.run(small, 3, seed=21, progress=False)
    slow = mc.run(small, 3, seed=21, method="time", progress=False)
    np.testing.assert_array_equal(fast.unbalance_mass, slow.unbalance_mass)
    for s in ("fz_h1_pp", "fx_h1_pp"):
        np.testing.assert_allclose(fast[s], slow[s], rtol=0.02)
    with pytest.raises(tr.ParameterError):
        mc.run(small, 3, method="implicit", progress=False)


def test_match_mounting_on_predicted_rfv(tire):
    t = tr.Runout.harmonic(0.12e-3, 0.7)
    r = tr.Runout.harmonic(0.08e-3, 2.0)
    analytic = mc.match_mounting(t, r)
    angle, h1 = mc.match_mounting_rfv(tire, 10.0, t, r, steps=72)
    assert abs((angle - analytic + math.pi) % (2 * math.pi) - math.pi) < 0.02
    # opposite high points leave the difference of the amplitudes: k_t (0.12 - 0.08) mm
    k_t = tr.static_state(tire, 4000.0, 10.0)["tangent_vertical_stiffness"]
    assert h1 == pytest.approx(2 * k_t * 0.04e-3, rel=0.03)
    # with an unbalance at speed the optimum moves away from the run-out answer
    a2, _ = mc.match_mounting_rfv(tire, 150.0, t, r, unbalance=tr.Unbalance(0.02, 0.0), steps=72)
    assert abs((a2 - analytic + math.pi) % (2 * math.pi) - math.pi) > 0.05


# ---------------------------------------------------------------- the front door


def _no_dask(monkeypatch):
    """Make ``import dask`` fail as on an install without the [dask] extra."""
    import sys

    for name in list(sys.modules):
        if name == "dask" or name.startswith(("dask.", "distributed")):
            monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "dask", None)
    monkeypatch.setitem(sys.modules, "distributed", None)


def test_dask_missing_is_a_parameter_error_with_the_fix_before_any_work(
    monkeypatch, tmp_path, capsys
):
    _no_dask(monkeypatch)
    study = mc.Study.from_toml(Path(__file__).parents[1] / "examples" / "study.toml")
    with pytest.raises(tr.ParameterError) as info:
        mc.run(study, 100, out=tmp_path / "s", backend="dask", progress=True)
    assert info.value.parameter == "backend"
    assert "pip install 'tirering[dask]'" in str(info.value)
    assert not (tmp_path / "s").exists()  # no dataset begun
    assert "monte carlo" not in capsys.readouterr().err  # no progress bar started


def test_exceedance_plot_shows_a_zero_probability():
    """A speed where no sample exceeds the limit is a point on 0, inside the axes (a
    log axis dropped it)."""
    table = pd.DataFrame(
        {
            "output": ["fz_h1_pp"] * 3,
            "limit": [80.0] * 3,
            "speed_kmh": [60.0, 120.0, 180.0],
            "probability": [0.0, 1e-3, 0.2],
        }
    )
    fig = mc.exceedance_plot(table)
    ax = fig.axes[0]
    low, high = ax.get_ylim()
    assert low < 0.0 < 1e-3 < 0.2 < high
    (line,) = ax.get_lines()
    assert list(line.get_ydata()) == [0.0, 1e-3, 0.2] and line.get_marker() == "o"
    # the non-zero points keep a logarithmic spacing
    y = ax.transData.transform([(60.0, 1e-3), (60.0, 1e-2), (60.0, 1e-1)])[:, 1]
    assert y[1] - y[0] == pytest.approx(y[2] - y[1], rel=1e-6)
    assert any("0" in t.get_text() for t in ax.texts)
