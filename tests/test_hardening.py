"""Issue 7, core half: the defects found by trying the library, each checked where it
failed (time stepping with run-out at the contact centre, sizes, NaN, bottoming out),
and Ctrl-C during long detached calls."""

import math
import os
import re
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

import tirering as tr
from tirering import _tirering


def _h1(result, name="fz"):
    row = result.harmonics(name).iloc[0]
    return float(row["amplitude"]), float(row["phase"])


@pytest.mark.parametrize("angle_deg", [0.0, 330.0])
def test_runout_high_point_at_contact_centre_rolls_like_the_fast_solver(tire, angle_deg):
    """Defect #1: 0.5 mm of run-out starting at the contact centre raised "load = 0:
    the tread lifts off" (the band solver started from forces evaluated under the
    run-out but displacements of the uniform tire). Time stepping and the fast solver
    must now agree; 0.5 mm x ~2.9e5 N/m is ~140 N."""
    runout = tr.Runout.harmonic(amplitude=0.5e-3, angle_deg=angle_deg)
    sim = tr.simulate(tire, 60.0, 4000.0, runout=runout)
    fast = tr.steady_harmonics(tire, 60.0, 4000.0, runout=runout)
    (a_sim, p_sim), (a_fast, p_fast) = _h1(sim), _h1(fast)
    assert 120.0 < a_fast < 170.0
    assert a_sim == pytest.approx(a_fast, rel=0.01)
    assert abs(math.remainder(p_sim - p_fast, 2 * math.pi)) < 0.01


@pytest.mark.parametrize(
    ("call", "parameter"),
    [
        (lambda t: _tirering.wave_frequencies(t, 10**12, 0.0), "n_max"),
        (lambda t: _tirering.modal_coefficients(t, 2001, 0.0), "n_max"),
        (lambda t: _tirering.flexibility_matrix(t, 0.0, n_max=2**64 - 1), "n_max"),
        (lambda t: _tirering.flexibility_matrix(t, 0.0, n_max=2001), "n_max"),
        (lambda t: _tirering.flexibility_matrix(t, 0.0, node_spacing=1e-4), "node_spacing"),
        (lambda t: _tirering.modal_block(t, 0.0, 0.1, 0, 2**40), "n_max"),
        (lambda t: _tirering.solve_contact(t, load=4000.0, node_spacing=1e-9), "node_spacing"),
        (lambda t: _tirering.solve_contact(t, load=4000.0, n_max=10**9), "n_max"),
        (lambda t: _tirering.solve_contact(t, load=4000.0, max_iterations=10**9), "max_iterations"),
        (lambda t: _tirering.solve_contact(t, load=4000.0, window=2.0), "window"),
        (lambda t: _tirering.rolling_setup(t, 4000.0, 10.0, n_max=5), "n_max"),
        (
            lambda t: _tirering.simulate_cases(
                t, 4000.0, 10.0, [_tirering.NonUniformity()], dt=1e-9
            ),
            "dt",
        ),
        (
            lambda t: _tirering.simulate_cases(
                t, 4000.0, 10.0, [_tirering.NonUniformity()], n_harmonics=51
            ),
            "n_harmonics",
        ),
        (
            lambda t: _tirering.simulate_cases(
                t, 4000.0, 10.0, [_tirering.NonUniformity()], revolutions=10**12
            ),
            "revolutions",
        ),
        (
            lambda t: _tirering.simulate_cases(
                t, 4000.0, 10.0, [_tirering.NonUniformity()], max_revolutions=10**12
            ),
            "max_revolutions",
        ),
        (
            lambda t: _tirering.linear_response(
                t, 4000.0, 10.0, _tirering.NonUniformity(), n_harmonics=10**6
            ),
            "n_harmonics",
        ),
        (lambda t: _tirering.montecarlo_batch(t, 4000.0, [10.0], {}, 1, 0, 10**12), "stop"),
        (lambda t: _tirering.montecarlo_batch(t, 4000.0, [10.0] * 5000, {}, 1, 0, 1), "speeds"),
        (lambda t: _tirering.montecarlo_batch(t, 4000.0, [], {}, 1, 0, 1), "speeds"),
        (
            lambda t: _tirering.montecarlo_batch(t, 4000.0, [10.0], {}, 1, 0, 1, threads=10**6),
            "threads",
        ),
        (
            lambda t: _tirering.montecarlo_batch(t, 4000.0, [10.0], {}, 1, 0, 1, n_harmonics=0),
            "n_harmonics",
        ),
    ],
)
def test_size_like_inputs_are_bounded_before_allocating(tire, call, parameter):
    """Defect #2: these hung (GIL held) or aborted on allocation; now each is a
    ParameterError naming the size and its range (SPEC §8), answered at once."""
    with pytest.raises(tr.ParameterError) as info:
        call(tire)
    assert info.value.parameter == parameter
    assert info.value.allowed


def test_nan_inputs_are_parameter_errors(tire):
    """Defect #3: modal_block(delta=nan) returned a NaN matrix."""
    with pytest.raises(tr.ParameterError) as info:
        _tirering.modal_block(tire, 0.0, math.nan, 0, 100)
    assert info.value.parameter == "delta"
    for bad in (math.nan, math.inf):
        with pytest.raises(tr.ParameterError) as info:
            _tirering.modal_coefficients(tire, 10, bad)
        assert info.value.parameter == "omega"
    block = _tirering.modal_block(tire, 0.0, 0.3, 0, 100)
    assert np.isfinite(block).all()


def test_convergence_error_residual_is_finite(tire):
    """Defect #3: ConvergenceError.residual could be NaN (steady state not reached)."""
    case = _tirering.NonUniformity(unbalance_mass=0.015)
    (_, runs) = _tirering.simulate_cases(
        tire, 4000.0, 20.0, [case], max_revolutions=3, steady_tol=1e-12
    )
    e = runs[0]
    assert isinstance(e, tr.ConvergenceError)
    assert math.isfinite(e.residual) and e.residual > 0.0


@pytest.mark.parametrize("load", [1e6, 3e4])
def test_bottoming_load_names_the_largest_load_the_tread_carries(tire, load):
    """Defect #6: solve_contact(load=1e6) gave a ConvergenceError after 50 iterations;
    it is a ParameterError naming `load` and the largest load carried, and that load
    is carried while a little more is not. (30 kN was a ConvergenceError: the load
    control's plain Newton cycled at 8.4 kN on its way.)"""
    with pytest.raises(tr.ParameterError) as info:
        tr.solve_contact(tire, load)
    e = info.value
    # the paper tire's contact reaches the +/-0.4 rad window before the tread bottoms out
    assert e.parameter == "load" and e.value == load
    assert e.reason in {"bottom_out", "window_edge"}
    match = re.search(r"load <= ([0-9.]+) N, the largest load carried", e.allowed)
    assert match, e.allowed
    largest = float(match.group(1))
    assert 1e4 < largest < 1e6
    carried = tr.solve_contact(tire, 0.99 * largest)
    assert carried.fz == pytest.approx(0.99 * largest, rel=1e-8)
    with pytest.raises(tr.ParameterError) as more:
        tr.solve_contact(tire, 1.02 * largest)
    assert more.value.parameter == "load"
    soft = tire.replace(k_tread_n=2.0e5)
    with pytest.raises(tr.ParameterError) as info:
        tr.solve_contact(soft, 4000.0)
    assert info.value.reason == "bottom_out" and "largest load carried" in info.value.allowed


def test_monte_carlo_failures_keep_the_structured_error(tire):
    """Defect #4: a failed sample keeps its error kind and parameter, not only a string."""
    study = {
        "unbalance_mass": ("constant", 0.01, 0.0),
        "tire_scatter": [("k_bz", ("constant", -2.0, 0.0))],
    }
    d = _tirering.montecarlo_batch(tire, 4000.0, [20.0], study, 1, 0, 2)
    assert d.error_kind[0] == ["InvalidParameter", "InvalidParameter"]
    assert d.error_parameter[0] == ["k_bz", "k_bz"]
    assert all(m is not None and "k_bz" in m for m in d.error[0])


_CHILD = textwrap.dedent(
    """
    import signal, sys, time
    # A process started from a non-interactive shell's background job inherits SIGINT
    # ignored, and Python then installs no KeyboardInterrupt handler: restore the
    # interactive default so the test checks the library, not how it was launched.
    signal.signal(signal.SIGINT, signal.default_int_handler)
    import tirering as tr
    from tirering import _tirering
    tire = tr.Tire.paper_205_55r16()
    job = sys.argv[1]
    print("start", flush=True)
    t0 = time.monotonic()
    try:
        if job == "simulate":
            # 10 km/h with dt = 1e-6 s: ~7.4e5 steps per revolution, >= 3.7e6 in all
            case = _tirering.NonUniformity(unbalance_mass=0.015)
            _, runs = _tirering.simulate_cases(tire, 4000.0, 10 / 3.6, [case], dt=1e-6)
            print("finished", type(runs[0]).__name__, flush=True)
        else:
            # a study evaluated by time stepping: 6400 samples, minutes in all
            study = {"unbalance_mass": ("uniform", 0.0, 0.02)}
            _tirering.montecarlo_batch(tire, 4000.0, [20.0], study, 1, 0, 6400, method="time")
            print("finished", flush=True)
    except KeyboardInterrupt:
        print("interrupted", time.monotonic() - t0, flush=True)
    """
)


@pytest.mark.parametrize("job", ["simulate", "study"])
def test_long_detached_calls_stop_on_sigint(job):
    """A long call (10^6+ time steps; a study of time-stepped samples) answers Ctrl-C:
    the KeyboardInterrupt arrives about a second after SIGINT, long before the work
    could have finished (minutes), and the work did not complete."""
    proc = subprocess.Popen(
        [sys.executable, "-c", _CHILD, job],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert proc.stdout is not None
        assert proc.stdout.readline().strip() == "start"
        time.sleep(3.0)  # well inside the work (setup ~1 s, then stepping)
        assert proc.poll() is None, "the work ended before the signal"
        sent = time.monotonic()
        os.kill(proc.pid, signal.SIGINT)
        out, err = proc.communicate(timeout=30)
        answered = time.monotonic() - sent
    finally:
        if proc.poll() is None:
            proc.kill()
    assert "interrupted" in out, (out, err)
    assert "finished" not in out
    assert answered < 5.0, answered
