"""Drum road wheel and direction of rotation (SPEC §10): independent geometry checks
(circle-circle intersection, chord of two circles), the flat-road limit, the mirror
rule for reverse rotation through every solver, the quasi-static run-out force on a
drum, and bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

import tirering as tr

LSU = 0.4267  # 854 mm road wheel
HSU = 0.8535  # 1.707 m road wheel
SURFACES = [None, HSU, LSU]
Y = 0.2e-3


def circle_intersection(free_radius: float, loaded_radius: float, drum_radius: float | None):
    """Independent geometry: the free tread circle (radius R + h0 about the wheel centre)
    against the drum circle (radius R_d, centre R_l + R_d below the wheel centre) or the
    line z = -R_l. Returns (wheel angle of the crossing, drum angle of the crossing,
    half chord)."""
    if drum_radius is None:
        c = math.sqrt(free_radius**2 - loaded_radius**2)
        return math.atan2(c, loaded_radius), 0.0, c
    d = loaded_radius + drum_radius
    a = (d * d + free_radius**2 - drum_radius**2) / (2.0 * d)  # along the line of centres
    c = math.sqrt(free_radius**2 - a * a)
    return math.atan2(c, a), math.atan2(c, d - a), c


# --- the tread law on its own: undeformed ring, R_e prescribed ----------------------


@pytest.mark.parametrize("drum_radius", SURFACES)
@pytest.mark.parametrize("deflection", [0.008, 0.018, 0.03])
def test_undeformed_ring_edges_are_the_circle_circle_intersection(tire, drum_radius, deflection):
    free = tire.R + tire.h0
    rl = free - deflection
    phi_x, alpha_x, c = circle_intersection(free, rl, drum_radius)
    # R_e that carries the stuck tip of the crossing angle to the crossing point: the arc
    # on the drum (the road length on the flat road) over the wheel angle
    arc = c if drum_radius is None else drum_radius * alpha_x
    re = arc / phi_x

    def gap(phi: float) -> float:
        us, _ = tr.tread_kinematics(tire, phi, rl, re, drum_radius=drum_radius)
        return float(us) - tire.h0

    entry = brentq(gap, -0.8, -1e-3, xtol=1e-15, rtol=1e-15)
    exit_ = brentq(gap, 1e-3, 0.8, xtol=1e-15, rtol=1e-15)
    assert entry == pytest.approx(-phi_x, abs=1e-10)
    assert exit_ == pytest.approx(phi_x, abs=1e-10)
    # the tip there lies on the belt normal: no shear
    _, vs = tr.tread_kinematics(tire, np.array([entry, exit_]), rl, re, drum_radius=drum_radius)
    assert np.max(np.abs(vs)) < 1e-10


def numpy_tread_law(tire, phi, rl, re, drum_radius, u):
    """SPEC §10 written out: stuck tip at X = R_d sin(s/R_d), Z = -R_l - 2 R_d
    sin^2(s/(2 R_d)), s = R_e phi, then SPEC §4 with X for R_e phi and -Z for R_l."""
    s = re * phi
    x, z = (
        (s, -rl + 0 * s)
        if drum_radius is None
        else (
            drum_radius * np.sin(s / drum_radius),
            -(rl + drum_radius) + drum_radius * np.cos(s / drum_radius),
        )
    )
    ub, vb, beta = u
    eta = phi + beta
    us = -z * np.cos(eta) + x * np.sin(eta) - (tire.R + ub) * np.cos(beta) - vb * np.sin(beta)
    vs = z * np.sin(eta) + x * np.cos(eta) + (tire.R + ub) * np.sin(beta) - vb * np.cos(beta)
    return us, vs


@pytest.mark.parametrize("drum_radius", SURFACES)
def test_tread_law_matches_the_drum_formulas_with_a_deformed_ring(tire, drum_radius):
    rng = np.random.default_rng(3)
    phi = np.linspace(-0.4, 0.4, 41)
    u = (rng.normal(0, 5e-3, 41), rng.normal(0, 2e-3, 41), rng.normal(0, 2e-2, 41))
    us, vs = tr.tread_kinematics(
        tire, phi, 0.315, 0.3262, drum_radius=drum_radius, u_b=u[0], v_b=u[1], beta=u[2]
    )
    us_ref, vs_ref = numpy_tread_law(tire, phi, 0.315, 0.3262, drum_radius, u)
    # the cosine form loses ~R_d * eps to cancellation; the core's sin^2 form does not
    tol = 1e-15 * (1.0 if drum_radius is None else drum_radius) + 1e-15
    np.testing.assert_allclose(us, us_ref, rtol=0, atol=20 * tol)
    np.testing.assert_allclose(vs, vs_ref, rtol=0, atol=20 * tol)


# --- the contact on a drum ----------------------------------------------------------


@pytest.fixture(scope="module")
def flat_4kn(tire):
    return tr.solve_contact(tire, 4000.0, omega=60.0)


def test_huge_drum_is_the_flat_road(tire, flat_4kn):
    big = tr.solve_contact(tire, 4000.0, omega=60.0, drum_radius=1e6)
    for name in ("deflection", "contact_length", "fz", "fx", "effective_radius", "my"):
        assert getattr(big, name) == pytest.approx(getattr(flat_4kn, name), rel=1e-6), name
    scale = np.max(np.abs(flat_4kn.line_load))
    assert np.max(np.abs(big.line_load - flat_4kn.line_load)) < 1e-6 * scale
    # displacement control too
    a = tr.solve_contact(tire, loaded_radius=0.315, omega=60.0)
    b = tr.solve_contact(tire, loaded_radius=0.315, omega=60.0, drum_radius=1e6)
    for name in ("fz", "fx", "contact_length", "effective_radius"):
        assert getattr(b, name) == pytest.approx(getattr(a, name), rel=1e-6), name
    assert flat_4kn.drum_radius is None and big.drum_radius == 1e6


def test_answers_converge_monotonically_to_the_flat_road(tire, flat_4kn):
    radii = [LSU, HSU, 2.0, 5.0, 20.0, 100.0, 1e3, 1e4]
    names = ("deflection", "contact_length", "fx", "effective_radius")
    errs = {k: [] for k in (*names, "line_load", "fz_at_radius")}
    fz_flat = tr.solve_contact(tire, loaded_radius=flat_4kn.loaded_radius).fz
    for rd in radii:
        c = tr.solve_contact(tire, 4000.0, omega=60.0, drum_radius=rd)
        for k in names:
            errs[k].append(abs(getattr(c, k) - getattr(flat_4kn, k)))
        errs["line_load"].append(np.max(np.abs(c.line_load - flat_4kn.line_load)))
        d = tr.solve_contact(tire, loaded_radius=flat_4kn.loaded_radius, drum_radius=rd)
        errs["fz_at_radius"].append(abs(d.fz - fz_flat))
    for k, e in errs.items():
        assert all(b < a for a, b in zip(e, e[1:], strict=False)), (k, e)
        # first order in the curvature 1/R_d
        assert e[-1] < 2e-3 * e[0], (k, e)


@pytest.mark.parametrize("drum_radius", SURFACES)
def test_near_rigid_ring_contact_length_is_the_chord_of_two_circles(tire, drum_radius):
    rigid = tire.replace(k_u=100 * tire.k_u, k_v=100 * tire.k_v, p0=100 * tire.p0, EI=100 * tire.EI)
    c = tr.solve_contact(rigid, 4000.0, drum_radius=drum_radius)
    _, _, half_chord = circle_intersection(tire.R + tire.h0, c.loaded_radius, drum_radius)
    assert c.contact_length == pytest.approx(2 * half_chord, rel=0.03)


def test_lsu_drum_shortens_the_contact_and_softens_the_tire(tire):
    flat = tr.load_deflection(tire, [4000.0])
    drum = tr.load_deflection(tire, [4000.0], drum_radius=LSU)
    ratio = drum.contact_length[0] / flat.contact_length[0]
    assert 0.72 < ratio < 0.78  # SPEC §10: about 0.75
    assert drum.deflection[0] > flat.deflection[0]
    st_flat = tr.static_state(tire, 4000.0, 10.0)
    st_drum = tr.static_state(tire, 4000.0, 10.0, drum_radius=LSU)
    drop = 1 - st_drum["tangent_vertical_stiffness"] / st_flat["tangent_vertical_stiffness"]
    assert 0.06 < drop < 0.12  # SPEC §10: roughly 9 %
    assert st_drum["contact_length"] == pytest.approx(0.75 * st_flat["contact_length"], rel=0.04)


# --- direction: the mirror rule -------------------------------------------------------


def mirrored(contact_line: np.ndarray) -> np.ndarray:
    return contact_line[::-1]


@pytest.mark.parametrize("drum_radius", [None, LSU])
def test_reverse_static_contact_is_the_mirror_image(tire, drum_radius):
    fwd = tr.solve_contact(tire, 4000.0, omega=80.0, drum_radius=drum_radius)
    rev = tr.solve_contact(tire, 4000.0, omega=80.0, drum_radius=drum_radius, direction="reverse")
    assert rev.direction == "reverse" and rev.omega < 0
    tol = 1e-9
    assert rev.fz == pytest.approx(fwd.fz, rel=tol)
    assert rev.fx == pytest.approx(-fwd.fx, rel=tol)
    assert rev.my == pytest.approx(-fwd.my, rel=tol)
    assert rev.pressure_centre == pytest.approx(-fwd.pressure_centre, rel=1e-7, abs=1e-12)
    assert rev.deflection == pytest.approx(fwd.deflection, rel=tol)
    assert rev.contact_length == pytest.approx(fwd.contact_length, rel=tol)
    assert rev.effective_radius == pytest.approx(fwd.effective_radius, rel=tol)
    assert rev.phi_entry == pytest.approx(-fwd.phi_entry, rel=tol)  # leading edge at phi > 0
    scale = np.max(np.abs(fwd.line_load))
    assert np.max(np.abs(rev.line_load - mirrored(fwd.line_load))) < tol * scale
    np.testing.assert_allclose(rev.u_b, mirrored(fwd.u_b), atol=tol * np.max(np.abs(fwd.u_b)))
    np.testing.assert_allclose(rev.v_b, -mirrored(fwd.v_b), atol=tol * np.max(np.abs(fwd.u_b)))
    # rolling resistance: the machine's axes, so Fx > 0 in reverse
    assert fwd.fx < 0 < rev.fx


SAMPLES = 1e-4 * np.array([0.3, 0.8, -0.2, 0.5, -0.9, 0.1, -0.4, 0.2, -0.6, 0.4, 0.1, -0.3])


def case(sign: float) -> dict:
    """A case with every kind of non-uniformity; ``sign=-1`` is its SPEC §10 mirror image,
    written out independently of the library: every material angle negated and the
    sampled trace reversed, values[(M - i) mod M]."""
    samples = SAMPLES if sign > 0 else np.roll(SAMPLES[::-1], 1)
    return {
        "unbalance": tr.Unbalance(0.015, sign * 0.9),
        "counterbalance": True,
        "runout": tr.Runout.harmonic(Y, sign * 0.7, 1) + tr.Runout.samples(samples),
        "stiffness_variation": tr.StiffnessVariation.harmonic(0.01, sign * 1.1, 2),
        "rim_runout": tr.Runout.harmonic(0.1e-3, sign * 0.4, 1),
        "mounting_angle": sign * 0.3,
    }


def test_mirrored_case_is_the_mirror_image():
    theta = np.linspace(0, 2 * np.pi, 17)
    for key in ("runout", "stiffness_variation", "rim_runout"):
        np.testing.assert_allclose(case(-1)[key](theta), case(1)[key](-theta), atol=1e-15)


def complex_harmonics(res, name: str) -> np.ndarray:
    h = res.harmonics(name)
    return h.amplitude.to_numpy() * np.exp(-1j * h.phase.to_numpy())


@pytest.mark.parametrize("drum_radius", [None, LSU])
def test_reverse_fast_solver_is_the_mirror_image(tire, drum_radius):
    rev = tr.steady_harmonics(tire, 90.0, drum_radius=drum_radius, direction="reverse", **case(1))
    fwd = tr.steady_harmonics(tire, 90.0, drum_radius=drum_radius, **case(-1))
    for name, sign in (("fz", 1.0), ("fx", -1.0), ("my", -1.0)):
        a, b = complex_harmonics(rev, name), sign * complex_harmonics(fwd, name)
        assert np.max(np.abs(a - b)) <= 1e-9 * np.max(np.abs(b)), name
        assert rev.mean(name) == pytest.approx(sign * fwd.mean(name), rel=1e-9)
    # not trivially so: the reverse run of the same (unmirrored) tire differs
    same = tr.steady_harmonics(tire, 90.0, drum_radius=drum_radius, **case(1))
    assert abs(complex_harmonics(same, "fz")[0] - complex_harmonics(rev, "fz")[0]) > 1.0


def test_reverse_time_stepping_is_the_mirror_image(tire):
    kw = {"drum_radius": LSU, "revolutions": 1}
    rev = tr.simulate(tire, 60.0, direction="reverse", **kw, **case(1))
    fwd = tr.simulate(tire, 60.0, **kw, **case(-1))
    assert rev.time.shape == fwd.time.shape and rev.revolutions == fwd.revolutions
    np.testing.assert_allclose(rev.time, fwd.time, rtol=1e-12)
    load = 4000.0
    # the harmonics (what a uniformity machine reports): to 1e-7 of the load
    for name, sign in (("fz", 1.0), ("fx", -1.0), ("my", -1.0)):
        a, b = complex_harmonics(rev, name), sign * complex_harmonics(fwd, name)
        assert np.max(np.abs(a - b)) < 1e-7 * load, name
    # the traces themselves (measured 1.4e-8 of the load on this drum, 2.3e-8 flat)
    tol = 1e-7 * load
    assert np.max(np.abs(rev.fz - fwd.fz)) < tol
    assert np.max(np.abs(rev.fx + fwd.fx)) < tol
    assert np.max(np.abs(rev.my + fwd.my)) < tol * tire.R
    assert np.max(np.abs(rev.x_b + fwd.x_b)) < tol / tire.k_bx
    assert rev.mean("fx") > 0 > fwd.mean("fx")  # machine axes: resistance reads Fx > 0


# --- the coupled model on a drum ------------------------------------------------------


def test_quasi_static_runout_on_a_drum_is_tangent_stiffness_times_runout(tire):
    st = tr.static_state(tire, 4000.0, 10.0, drum_radius=LSU)
    r = tr.simulate(tire, 10.0, drum_radius=LSU, runout=tr.Runout.harmonic(Y, 0.0, 1))
    h = r.harmonics("fz")
    assert h.amplitude[0] == pytest.approx(st["tangent_vertical_stiffness"] * Y, rel=0.03)
    assert min(h.phase[0], 2 * math.pi - h.phase[0]) < 0.05
    assert r.mean("fz") == pytest.approx(4000.0, rel=1e-4)


def test_tangent_stiffness_on_a_drum_is_consistent_with_its_jacobian(tire):
    st = tr.static_state(tire, 4000.0, 60.0, drum_radius=LSU)
    j = st["jacobian"]
    k = np.diag([tire.k_bx, tire.k_bz, tire.k_bt])
    dq = -np.linalg.solve(j - k, j[:, 1])
    assert st["tangent_vertical_stiffness"] == pytest.approx(-tire.k_bz * dq[1], rel=1e-6)
    # on a drum the belt translation and rotation are no longer one slip: columns differ
    assert abs(j[0, 0] * tire.R - j[0, 2]) > 1e-4 * abs(j[0, 2])


@pytest.mark.parametrize("speed", [20.0, 100.0, 200.0])
@pytest.mark.parametrize("angle_deg", [0.0, 90.0])
def test_fast_solver_agrees_with_time_stepping_on_the_lsu_drum(tire, speed, angle_deg):
    kw = {
        "unbalance": tr.Unbalance(0.015, math.radians(angle_deg)),
        "runout": tr.Runout.harmonic(Y, 0.0),
        "drum_radius": LSU,
    }
    fast = tr.steady_harmonics(tire, speed, **kw)
    slow = tr.simulate(tire, speed, **kw)
    for s in ("fz", "fx"):
        assert fast.harmonics(s).peak_to_peak[0] == pytest.approx(
            slow.harmonics(s).peak_to_peak[0], rel=0.02
        ), s


# --- the Machine value and bad input --------------------------------------------------


def test_machine_value_equals_the_plain_keywords(tire):
    a = tr.solve_contact(tire, 4000.0, omega=50.0, machine=tr.Machine.lsu("reverse"))
    b = tr.solve_contact(tire, 4000.0, omega=50.0, drum_radius=LSU, direction="reverse")
    assert a.fz == b.fz and a.fx == b.fx and a.contact_length == b.contact_length
    m = tr.Machine.hsu(load=3000.0)
    assert m.reversed().direction == "reverse" and m.reversed().reversed() == m
    st = tr.static_state(tire, speed_kmh=10.0, machine=m)
    assert st["load"] == 3000.0
    with pytest.raises(tr.ParameterError) as e:
        tr.solve_contact(tire, 4000.0, machine=m, drum_radius=LSU)
    assert e.value.parameter == "drum_radius"


BAD_RADII = [0.0, -0.4267, math.nan, math.inf, "0.4", True, 0.05, 1e-3]


@pytest.mark.parametrize("bad", BAD_RADII)
def test_bad_drum_radius_is_a_parameter_error_naming_it(tire, bad):
    calls = [
        lambda: tr.solve_contact(tire, 4000.0, drum_radius=bad),
        lambda: tr.load_deflection(tire, [4000.0], drum_radius=bad),
        lambda: tr.static_state(tire, 4000.0, 10.0, drum_radius=bad),
        lambda: tr.steady_harmonics(tire, 60.0, drum_radius=bad),
        lambda: tr.simulate(tire, 60.0, drum_radius=bad),
    ]
    for call in calls:
        with pytest.raises(tr.ParameterError) as e:
            call()
        assert e.value.parameter == "drum_radius"


def test_drum_bound_is_the_facing_half_of_the_drum(tire):
    bound = tr.min_drum_radius(tire)
    assert bound == pytest.approx(2 * (tire.R + tire.h0) * 0.4 / math.pi, rel=1e-12)
    tr.solve_contact(tire, 2000.0, drum_radius=1.01 * bound)  # accepted
    with pytest.raises(tr.ParameterError, match="drum_radius"):
        tr.solve_contact(tire, 2000.0, drum_radius=0.99 * bound)
    # a narrower window allows a smaller drum
    assert tr.min_drum_radius(tire, window=0.2) == pytest.approx(bound / 2, rel=1e-12)


@pytest.mark.parametrize("bad", ["backward", "", None, 1, "Forward"])
def test_bad_direction_is_a_parameter_error(tire, bad):
    for call in (
        lambda: tr.solve_contact(tire, 4000.0, direction=bad),
        lambda: tr.steady_harmonics(tire, 60.0, direction=bad),
        lambda: tr.simulate(tire, 60.0, direction=bad),
    ):
        with pytest.raises(tr.ParameterError) as e:
            call()
        assert e.value.parameter == "direction"


# --- the command line -----------------------------------------------------------------


def test_cli_harmonics_both_directions_side_by_side(capsys, tmp_path, tire):
    from tirering.cli import main

    csv = tmp_path / "both.csv"
    argv = ["harmonics", "--method", "fast", "--runout-mm", "0.2", "--unbalance-kg", "0.015"]
    argv += ["--unbalance-angle-deg", "90", "--speeds", "60", "--drum-radius", str(LSU)]
    assert main([*argv, "--both-directions", "--orders", "2", "--quiet", "--csv", str(csv)]) == 0
    out = capsys.readouterr().out
    assert "forward and reverse" in out and "drum R_d = 0.4267 m" in out
    import pandas as pd

    t = pd.read_csv(csv).set_index(["signal", "order"])
    kw = {"unbalance": tr.Unbalance(0.015, math.radians(90)), "runout": tr.Runout.harmonic(Y)}
    for direction in ("forward", "reverse"):
        ref = tr.steady_harmonics(tire, 60.0, drum_radius=LSU, direction=direction, **kw)
        for s in ("fz", "fx"):
            got = t.loc[(s, 1), f"peak_to_peak_{direction}"]
            assert got == pytest.approx(ref.harmonics(s).peak_to_peak[0], rel=1e-9)
    ratio = t.loc[("fx", 1), "reverse_over_forward"]
    assert ratio == pytest.approx(
        t.loc[("fx", 1), "peak_to_peak_reverse"] / t.loc[("fx", 1), "peak_to_peak_forward"]
    )


@pytest.mark.parametrize(
    "argv, word",
    [
        (["contact", "--drum-radius", "0.01"], "drum_radius"),
        (["contact", "--drum-radius", "-1"], "--drum-radius"),
        (["contact", "--drum-radius", "nan"], "--drum-radius"),
        (["contact", "--direction", "backward"], "--direction"),
        (
            ["harmonics", "--runout-mm", "0.2", "--both-directions", "--direction", "reverse"],
            "--both-directions",
        ),
    ],
)
def test_cli_machine_mistakes_are_one_line(capsys, argv, word):
    from tirering.cli import main

    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("tirering: error:") and word in err[0]


def test_cli_contact_on_a_drum_in_reverse(capsys, tire):
    from tirering.cli import main

    assert main(["contact", "--drum-radius", str(LSU), "--direction", "reverse"]) == 0
    out = capsys.readouterr().out
    c = tr.solve_contact(tire, 4000.0, drum_radius=LSU, direction="reverse")
    assert f"{c.contact_length:.6g}" in out and "reverse" in out


def test_montecarlo_study_on_a_drum(tire):
    from tirering.montecarlo.runner import evaluate_chunk
    from tirering.montecarlo.study import Study

    base = {"speeds_kmh": [60.0], "runout": [{"order": 1, "amplitude": Y, "angle": 0.0}]}
    base["unbalance"] = {"mass": 0.0}
    flat = evaluate_chunk(Study.from_dict(base), 1, 0, 3)
    drum = evaluate_chunk(Study.from_dict({**base, "drum_radius": LSU}), 1, 0, 3)
    ref = tr.steady_harmonics(tire, 60.0, drum_radius=LSU, runout=tr.Runout.harmonic(Y))
    np.testing.assert_allclose(drum.fz_h1_pp, ref.harmonics("fz").peak_to_peak[0], rtol=1e-9)
    assert np.all(drum.fz_h1_pp < 0.95 * flat.fz_h1_pp)  # the softer tire on the drum
    a, b = Study.from_dict(base), Study.from_dict({**base, "drum_radius": LSU})
    assert a.fingerprint(1, 3, 3) != b.fingerprint(1, 3, 3)
    with pytest.raises(tr.ParameterError) as e:
        Study.from_dict({**base, "drum_radius": -1.0})
    assert e.value.parameter == "drum_radius"
    with pytest.raises(tr.ParameterError) as e:
        Study.from_dict({**base, "direction": "sideways"})
    assert e.value.parameter == "direction"
