"""Rolling non-uniform tire (SPEC §5–7): closed forms, quasi-static limit, refinement,
symmetry between equivalent inputs, and bad input."""

import itertools
import math

import numpy as np
import pytest

import tirering as tr

Y = 0.2e-3


def belt_response(k, m, zeta, m_b, omega, force):
    """Closed-form steady spindle-force amplitude of a damped SDOF belt on its spring
    driven by a rotating force of amplitude `force`: |k + i c w| / |k - m w^2 + i c w|."""
    c = 2 * zeta * math.sqrt(k * m_b)
    return force * abs(complex(k, c * omega)) / abs(complex(k - m * omega**2, c * omega))


@pytest.mark.parametrize("speed", [60.0, 150.0])
def test_unbalance_without_contact_matches_closed_form(tire, speed):
    m_a = 0.015
    r = tr.simulate(tire, speed, unbalance=tr.Unbalance(m_a), contact=False, steady_tol=1e-9)
    w = r.omega
    force = m_a * r.effective_radius * w**2
    m = tire.m_b + m_a
    fx = belt_response(tire.k_bx, m, tire.zeta_bx, tire.m_b, w, force)
    fz = belt_response(tire.k_bz, m, tire.zeta_bz, tire.m_b, w, force)
    hz, hx = r.harmonics("fz"), r.harmonics("fx")
    assert hz.amplitude[0] == pytest.approx(fz, rel=1e-3)
    assert hx.amplitude[0] == pytest.approx(fx, rel=1e-3)
    # unbalance at theta_a = 0 sits at the contact centre at psi = 0: it pulls the belt
    # down (Fz phase ~ pi) and, turning forward, rearward a quarter turn later.
    c = 2 * tire.zeta_bz * math.sqrt(tire.k_bz * tire.m_b)
    lag = np.angle(complex(tire.k_bz, c * w) / complex(tire.k_bz - m * w**2, c * w))
    assert hz.phase[0] == pytest.approx((math.pi - lag) % (2 * math.pi), abs=2e-3)
    assert r.harmonics("my").amplitude[0] < 1e-9
    assert hz.amplitude[1:].max() < 1e-6 * hz.amplitude[0]


def test_counterbalance_cancels_with_rigid_rim_springs(tire):
    stiff = tire.replace(k_bx=1e11, k_bz=1e11)
    m_a = 0.015
    a = tr.simulate(stiff, 120.0, unbalance=tr.Unbalance(m_a), contact=False)
    b = tr.simulate(stiff, 120.0, unbalance=tr.Unbalance(m_a), counterbalance=True, contact=False)
    force = m_a * a.effective_radius * a.omega**2
    assert a.harmonics("fz").amplitude[0] == pytest.approx(force, rel=1e-5)
    # residual force M w^2 / (k - M w^2) of the unbalance: -> 0 as k -> infinity
    bound = force * (stiff.m_b + m_a) * a.omega**2 / 1e11
    assert b.harmonics("fz").amplitude[0] < 1.5 * bound + 1e-9
    assert b.harmonics("fx").amplitude[0] < 1.5 * bound + 1e-9


@pytest.fixture(scope="module")
def slow_runout(tire):
    return tr.simulate(tire, 10.0, runout=tr.Runout.harmonic(Y, 0.0, 1))


def test_quasi_static_runout_h1_is_tangent_stiffness_times_amplitude(tire, slow_runout):
    st = tr.static_state(tire, 4000.0, 10.0)
    k_t = st["tangent_vertical_stiffness"]
    h = slow_runout.harmonics("fz")
    assert h.amplitude[0] == pytest.approx(k_t * Y, rel=0.03)
    # the high point at theta = 0 passes the contact centre at psi = 0: force maximum there
    assert min(h.phase[0], 2 * math.pi - h.phase[0]) < 0.05
    assert slow_runout.mean("fz") == pytest.approx(4000.0, rel=1e-4)


def test_tangent_stiffness_is_consistent_with_contact_jacobian(tire):
    """k_t from finite differences of the coupled static solve equals the value implied
    by the contact Jacobian dF_c/dq and the rim springs: with G(q, R_l) = F_c - K q = 0,
    dq/dR_l = -(J - K)^-1 J e_z and k_t = -k_bz dz_b/dR_l."""
    st = tr.static_state(tire, 4000.0, 60.0)
    j = st["jacobian"]
    k = np.diag([tire.k_bx, tire.k_bz, tire.k_bt])
    dq = -np.linalg.solve(j - k, j[:, 1])
    assert st["tangent_vertical_stiffness"] == pytest.approx(-tire.k_bz * dq[1], rel=1e-6)
    # springs in series, nearly: rim spring and the n >= 2 ring's contact stiffness
    series = 1.0 / (1.0 / tire.k_bz + 1.0 / -j[1, 1])
    assert st["tangent_vertical_stiffness"] == pytest.approx(series, rel=0.02)
    # the coupled windup/fore-aft modes of SPEC §5: near 50 and 136 Hz
    f = st["coupled_frequencies_hz"]
    assert 45 < f[0] < 56 and 125 < f[2] < 145


def test_spindle_height_holds_the_nominal_load_for_the_uniform_tire(tire):
    r = tr.simulate(tire, 80.0)
    assert r.mean("fz") == pytest.approx(4000.0, rel=1e-8)
    assert r.peak_to_peak("fz") < 1e-3
    assert r.mean("fx") < 0  # rolling resistance, ISO 8855


@pytest.fixture(scope="module")
def combined(tire):
    kw = {"unbalance": tr.Unbalance(0.015), "runout": tr.Runout.harmonic(Y)}
    return kw, tr.simulate(tire, 120.0, **kw)


def test_halving_dt_changes_h1_by_less_than_one_percent(tire, combined):
    kw, base = combined
    fine = tr.simulate(tire, 120.0, dt=base.dt / 2, **kw)
    for s in ("fz", "fx"):
        a, b = base.harmonics(s).amplitude[0], fine.harmonics(s).amplitude[0]
        assert abs(a - b) < 0.01 * b


def test_more_modes_or_nodes_change_h1_by_less_than_one_percent(tire, combined):
    kw, base = combined
    for opts in ({"n_max": 200}, {"node_spacing": 0.001}):
        other = tr.simulate(tire, 120.0, **kw, **opts)
        for s in ("fz", "fx"):
            a, b = base.harmonics(s).amplitude[0], other.harmonics(s).amplitude[0]
            assert abs(a - b) < 0.01 * b, (opts, s)


def test_harmonics_do_not_depend_on_revolutions_analysed(tire, combined):
    kw, base = combined
    one = tr.simulate(tire, 120.0, revolutions=1, **kw)
    three = tr.simulate(tire, 120.0, revolutions=3, **kw)
    for s in ("fz", "fx"):
        ref = base.harmonics(s).amplitude[0]
        assert one.harmonics(s).amplitude[0] == pytest.approx(ref, rel=1e-3)
        assert three.harmonics(s).amplitude[0] == pytest.approx(ref, rel=1e-3)
    assert len(three.time) == 3 * three.steps_per_rev
    assert three.time[0] == pytest.approx(three.first_analysed * 2 * math.pi / three.omega)


def test_rim_runout_with_mounting_angle_equals_tire_runout(tire):
    m = 0.7
    a = tr.simulate(tire, 60.0, rim_runout=tr.Runout.harmonic(Y, 0.0), mounting_angle=m)
    b = tr.simulate(tire, 60.0, runout=tr.Runout.harmonic(Y, -m))
    np.testing.assert_allclose(a.fz, b.fz, rtol=0, atol=1e-4)
    # match mounting: rim high point opposite the tire high point cancels order 1
    c = tr.simulate(
        tire,
        60.0,
        runout=tr.Runout.harmonic(Y, 0.0),
        rim_runout=tr.Runout.harmonic(Y, 0.0),
        mounting_angle=math.pi,
    )
    assert c.harmonics("fz").amplitude[0] < 1e-3 * a.harmonics("fz").amplitude[0]


def test_runout_high_point_angle_shifts_the_force_phase(tire):
    a = tr.simulate(tire, 60.0, runout=tr.Runout.harmonic(Y, 0.0))
    b = tr.simulate(tire, 60.0, runout=tr.Runout.harmonic(Y, 1.0))
    ha, hb = a.harmonics("fz"), b.harmonics("fz")
    assert hb.amplitude[0] == pytest.approx(ha.amplitude[0], rel=1e-6)
    # the high point at theta = 1 reaches the contact (theta = -psi) at psi = -1
    assert (hb.phase[0] - ha.phase[0]) % (2 * math.pi) == pytest.approx(2 * math.pi - 1.0, abs=1e-6)


def test_sampled_runout_equals_its_harmonics(tire):
    theta = 2 * np.pi * np.arange(36) / 36
    y = Y * np.cos(theta - 0.3) + 0.05e-3 * np.cos(3 * (theta - 1.1))
    a = tr.simulate(tire, 60.0, runout=tr.Runout.samples(y))
    b = tr.simulate(
        tire, 60.0, runout=tr.Runout.harmonic(Y, 0.3) + tr.Runout.harmonic(0.05e-3, 1.1, 3)
    )
    # same physics; differences only from the 1e-10 m contact tolerance: a step's forces
    # are accepted within one sub-tolerance correction, which the tread springs under
    # the patch (k'_E times the contact length, ~3e6 N/m) turn into ~3e-4 N
    patch = tr.solve_contact(tire, 4000.0).contact_length
    np.testing.assert_allclose(a.fz, b.fz, rtol=0, atol=tire.k_tread_n * patch * 1e-10)
    h = a.harmonics("fz")
    assert h.amplitude[2] > 10 * h.amplitude[1]  # order 3 of the run-out shows as H3


def test_stiffness_variation_order_two_gives_h2(tire):
    r = tr.simulate(tire, 60.0, stiffness_variation=tr.StiffnessVariation.harmonic(0.05, 0.0, 2))
    h = r.harmonics("fz")
    assert h.amplitude[1] > 1.0
    assert h.amplitude[1] > 20 * max(h.amplitude[0], h.amplitude[2])


def test_speed_sweep_rows_and_failed_case_is_kept(tire):
    with pytest.raises(tr.ParameterError, match="stiffness_variation"):
        tr.StiffnessVariation.harmonic(1.5)  # 1 + e(theta) < 0 somewhere
    bad = tr.Case(runout=tr.Runout.harmonic(0.02))  # 20 mm: more than h0 = 12.5 mm
    good = tr.Case(unbalance=tr.Unbalance(0.015))
    df = tr.speed_sweep(tire, [60.0, 120.0], cases={"good": good, "bad": bad}, progress=False)
    assert len(df) == 4
    assert df[df.case == "good"].ok.all() and not df[df.case == "bad"].ok.any()
    assert df[df.case == "bad"].error.str.contains("runout.amplitude").all()
    g = df[df.case == "good"].set_index("speed_kmh")
    assert g.fz_h1_pp[120.0] > g.fz_h1_pp[60.0]


def test_runout_beyond_the_tread_gets_a_mm_hint_only_when_far_beyond(tire):
    """13 mm and 40 mm given in metres are too large (h0 = 12.5 mm) but not absurd: the
    refusal names the limit and does not guess mm. At a light load the static deflection
    is the limit and 0.03 (over 4x it) gets the hint."""
    for value in (0.013, 0.04):
        with pytest.raises(tr.ParameterError) as e:
            tr.simulate(tire, 60.0, runout=tr.Runout.harmonic(value))
        assert e.value.parameter == "runout.amplitude" and e.value.value == value
        assert "looks like mm" not in str(e.value)
    light = 600.0
    with pytest.raises(tr.ParameterError) as e:
        tr.simulate(tire, 60.0, load=light, runout=tr.Runout.harmonic(0.03))
    deflection = tr.solve_contact(tire, light).deflection
    assert 0.03 >= 4 * deflection
    assert "looks like mm" in str(e.value)


def test_bad_rolling_inputs(tire):
    with pytest.raises(tr.ParameterError, match="unbalance.mass"):
        tr.Unbalance(-0.01)
    with pytest.raises(tr.ParameterError):
        tr.Runout.samples(np.zeros((4, 4)))
    with pytest.raises(tr.ParameterError):
        tr.Runout.samples([0.0, np.nan, 0.0, 1e-4])
    with pytest.raises(tr.ParameterError):
        tr.Runout.samples([1e-4, 0.0])
    with pytest.raises(tr.ParameterError) as info:
        tr.simulate(tire, 120.0, dt=5e-3)
    assert info.value.parameter == "dt" and "Hz" in info.value.allowed
    with pytest.raises(tr.ParameterError) as info:
        tr.simulate(tire, 120.0, dt=-1e-5)
    assert info.value.parameter == "dt"
    for bad_speed in (0.0, -10.0, math.nan):
        with pytest.raises(tr.ParameterError) as info:
            tr.simulate(tire, bad_speed)
        assert info.value.parameter == "speed_kmh"
    with pytest.raises(tr.ParameterError):
        tr.simulate(tire, 120.0, counterbalance=True)


def test_sampled_runout_time_ordered_and_csv(tmp_path):
    theta = 2 * np.pi * np.arange(12) / 12
    y = Y * np.cos(theta - 0.4)
    a = tr.Runout.samples(y)
    # the same trace recorded in time order (decreasing theta)
    trace = Y * np.cos(-theta - 0.4)
    b = tr.Runout.samples(trace, time_ordered=True)
    np.testing.assert_allclose(a.cos, b.cos, atol=1e-18)
    np.testing.assert_allclose(a.sin, b.sin, atol=1e-18)
    path = tmp_path / "runout.csv"
    path.write_text(
        "angle_deg,runout_m\n" + "".join(f"{30 * i},{float(v)!r}\n" for i, v in enumerate(y))
    )
    c = tr.Runout.from_csv(path)
    np.testing.assert_allclose(c.cos, a.cos, atol=1e-18)
    assert c(0.4) == pytest.approx(Y, rel=1e-12)
    bad = tmp_path / "bad.csv"
    bad.write_text("angle_deg,runout_m\n0,0\n10,0\n50,0\n")
    with pytest.raises(tr.ParameterError):
        tr.Runout.from_csv(bad)


def _rev_harmonics(signal, n, revs):
    """Complex harmonics 1..10 of whole revolutions `revs` (1-based) of a history."""
    s = np.asarray(signal)
    return [np.fft.rfft(s[(r - 1) * n : r * n])[1:11] * 2 / n for r in revs]


@pytest.mark.parametrize("speed", [20.0, 120.0, 200.0])
def test_every_analysed_revolution_agrees_with_the_one_before_it(tire, speed):
    # the window is the last `revolutions` revolutions, and the steady criterion holds
    # for each of them against its predecessor, recomputed here from the history
    kw = {"unbalance": tr.Unbalance(0.015), "runout": tr.Runout.harmonic(1e-3, 1.5)}
    r = tr.simulate(tire, speed, revolutions=3, **kw)
    n = r.steps_per_rev
    assert r.first_analysed == r.revolutions - 3
    assert len(r.time) == 3 * n and r.time[0] == pytest.approx(r.first_analysed * n * r.dt)
    assert np.array_equal(r.fz, np.asarray(r.history_fz)[r.first_analysed * n : r.revolutions * n])
    scale = max(
        r.harmonics("fz").amplitude.max(),
        r.harmonics("fx").amplitude.max(),
        r.harmonics("my").amplitude.max() / tire.R,
    )
    # the criterion's scale is each revolution's own largest harmonic; the window's
    # differs from it by ~steady_tol of itself
    allowed = 1e-4 * scale * 1.001 + 1e-8 * 4000.0
    revs = range(r.first_analysed, r.revolutions + 1)
    for h in (r.history_fz, r.history_fx):
        per_rev = _rev_harmonics(h, n, revs)
        for a, b in itertools.pairwise(per_rev):
            assert np.abs(b - a).max() <= allowed
    # fewer revolutions than the static start, which needs no shooting
    static = tr.simulate(tire, speed, revolutions=3, start="static", **kw)
    assert static.shooting_jumps == 0
    assert r.revolutions <= static.revolutions
    if speed >= 120:
        assert r.shooting_jumps >= 1 and 2 * r.revolutions <= static.revolutions
        assert r.revolutions <= 6


def test_the_shooting_jump_is_exact_for_the_linear_belt(tire):
    # contact=False: M q'' + C q' + K q = F(t) is linear, so one Newton step on the
    # periodic orbit lands on it: the revolutions after the jump repeat to roundoff and
    # follow the closed-form forced response of each DOF, z = Re[X e^{i psi}]
    m_a, angle = 0.02, 0.6
    r = tr.simulate(tire, 150.0, unbalance=tr.Unbalance(m_a, angle), contact=False)
    assert r.shooting_jumps == 1
    assert r.revolutions == 4  # jump after revolution 1; 3 vs 2 and 4 vs 3 compared
    n, w = r.steps_per_rev, r.omega
    fz = np.asarray(r.history_fz)
    force = m_a * r.effective_radius * w**2
    assert np.abs(fz[2 * n : 3 * n] - fz[3 * n : 4 * n]).max() < 1e-9 * force
    assert np.abs(fz[n : 2 * n] - fz[2 * n : 3 * n]).max() < 1e-9 * force
    m, k = tire.m_b + m_a, tire.k_bz
    c = 2 * tire.zeta_bz * math.sqrt(tire.k_bz * tire.m_b)
    # the unbalance pulls down at psi = 0 (theta_a at the contact centre when psi = angle)
    x = -force * np.exp(1j * angle) / complex(k - m * w**2, c * w)
    psi = w * np.asarray(r.history_time)[n:]
    closed = np.real(complex(k, c * w) * x * np.exp(1j * psi))
    assert np.abs(fz[n:] - closed).max() < 1e-4 * force
    # the static start of the same belt: no jump, its transient left to decay
    plain = tr.simulate(
        tire, 150.0, unbalance=tr.Unbalance(m_a, angle), contact=False, start="static"
    )
    assert plain.shooting_jumps == 0 and plain.revolutions > r.revolutions + 2


def _complex_harmonics(r, name):
    h = r.harmonics(name)
    return h.amplitude.to_numpy() * np.exp(-1j * h.phase.to_numpy())


def test_shooting_stops_when_a_jump_does_not_converge_the_orbit(tire):
    # near lift-off (5.5 mm run-out at 1200 N: nodes leave and rejoin the contact every
    # revolution) the linearised one-revolution map is poor: a Newton jump shrinks the
    # transient by about 1x instead of the 12-400x of a good map, so shooting stops after
    # such a jump and the transient decays by itself (without that rule: 19 jumps over
    # 39 revolutions, none of them compared across a jump)
    kw = {"runout": tr.Runout.harmonic(5.5e-3)}
    r = tr.simulate(tire, 120.0, 1200.0, **kw)
    assert r.shooting_jumps <= 2 and r.revolutions <= 20
    # and the answer is that of a run to a 100x tighter criterion
    ref = tr.simulate(tire, 120.0, 1200.0, steady_tol=1e-6, **kw)
    for name, lever in (("fz", 1.0), ("fx", 1.0), ("my", tire.R)):
        a, b = _complex_harmonics(r, name), _complex_harmonics(ref, name)
        scale = np.abs(_complex_harmonics(ref, "fz")).max()
        assert np.abs(a - b).max() / lever <= 2e-4 * scale


def test_a_cycle_of_a_marginal_edge_node_is_a_steady_state(tire):
    # 120 km/h, 6 kN, 2 mm of run-out: a trailing-edge node switches every other
    # revolution and consecutive revolutions differ by ~1.1e-4 of the largest harmonic,
    # just above steady_tol, from either start (it was a ConvergenceError after 400
    # revolutions). The window is then whole cycles, each revolution agreeing with the
    # one a period earlier, and both starts give the same harmonics.
    kw = {"runout": tr.Runout.harmonic(2e-3)}
    runs = [tr.simulate(tire, 120.0, 6000.0, start=s, **kw) for s in ("periodic", "static")]
    for r in runs:
        assert r.period == 2 and len(r.fz) == 2 * r.steps_per_rev
        n, p = r.steps_per_rev, r.period
        revs = range(r.first_analysed - p + 1, r.revolutions + 1)
        per_rev = _rev_harmonics(r.history_fz, n, revs)
        scale = np.abs(per_rev[-1]).max()
        for i in range(p, len(per_rev)):
            assert np.abs(per_rev[i] - per_rev[i - p]).max() <= 1e-4 * scale * 1.01
    for name in ("fz", "fx", "my"):
        a, b = (_complex_harmonics(r, name) for r in runs)
        scale = np.abs(_complex_harmonics(runs[1], "fz")).max()
        assert np.abs(a - b).max() <= 2e-4 * scale


def test_a_periodic_start_next_to_a_cycle_is_steady_and_cheaper_than_static(tire):
    # 120 km/h, 5 kN, 15 g + 1 mm: the jumps landed next to a cycle of a marginal edge
    # node and consecutive revolutions kept differing by ~1e-3 of Fx's H1 for 400
    # revolutions. Now a cycle (or, should the change stop falling at every lag up to
    # 4, a rerun without jumps, counted in discarded_revolutions) ends it, with the
    # harmonics of a static start run to a 100x tighter tolerance.
    kw = {"unbalance": tr.Unbalance(0.015), "runout": tr.Runout.harmonic(1e-3)}
    r = tr.simulate(tire, 120.0, 5000.0, **kw)
    static = tr.simulate(tire, 120.0, 5000.0, start="static", **kw)
    ref = tr.simulate(tire, 120.0, 5000.0, start="static", steady_tol=1e-6, **kw)
    assert r.revolutions + r.discarded_revolutions <= static.revolutions
    for name in ("fz", "fx", "my"):
        a, b = _complex_harmonics(r, name), _complex_harmonics(ref, name)
        assert np.abs(a - b).max() <= 2e-4 * np.abs(_complex_harmonics(ref, "fz")).max()


def test_max_revolutions_three(tire):
    kw = {"unbalance": tr.Unbalance(0.015), "runout": tr.Runout.harmonic(Y)}
    # at low speed the periodic start is steady at once: 3 revolutions, no jump
    slow = tr.simulate(tire, 20.0, max_revolutions=3, **kw)
    assert slow.revolutions == 3 and slow.shooting_jumps == 0 and slow.first_analysed == 1
    # at 120 km/h the jump needs 4 (none is tried when the window would not fit after
    # it), and 3 revolutions without it do not agree: the error says so
    with pytest.raises(tr.ConvergenceError) as e:
        tr.simulate(tire, 120.0, max_revolutions=3, **kw)
    assert e.value.iterations == 3
    assert math.isfinite(e.value.residual) and e.value.residual > 0
    one = tr.simulate(tire, 120.0, max_revolutions=3, revolutions=1, **kw)
    assert one.revolutions == 3 and one.shooting_jumps == 1 and one.first_analysed == 2


def test_case_check_solves_nothing_for_a_small_runout(tire, monkeypatch):
    """Case.check decides a run-out below h0 and load / k_bz (a lower bound of the
    static deflection: the rim springs alone give it) without a contact solve; a
    larger one is compared with the static deflection, which is above that bound."""
    from tirering import rolling

    def no_solve(*args, **kwargs):
        raise AssertionError("Case.check solved a contact")

    monkeypatch.setattr(rolling, "_static_deflection", no_solve)
    small = tr.Runout.harmonic(0.9 * 4000.0 / tire.k_bz, 0.3)
    tr.Case(runout=small, rim_runout=small).check(tire, 4000.0)
    monkeypatch.undo()
    assert rolling._static_deflection(tire, 4000.0) > 4000.0 / tire.k_bz
    with pytest.raises(tr.ParameterError) as e:
        tr.Case(rim_runout=tr.Runout.harmonic(0.004, 0.0)).check(tire, 500.0)
    assert e.value.parameter == "rim_runout.amplitude"
