"""The typed seam between Python and the core: frozen pyclasses whose getters match
the .pyi (stubtest), the Python results built from them field by field, and the case
handed over as a typed NonUniformity."""

from __future__ import annotations

import dataclasses
import subprocess
import sys

import numpy as np
import pytest

import tirering as tr
from tirering import _tirering
from tirering.contact import ContactResult
from tirering.rolling import SIGNALS, SimulationResult, StaticState

#: The pyclasses of the seam (stubtest checks their getters against the .pyi).
PYCLASSES = [
    _tirering.NonUniformity,
    _tirering.SignalHarmonics,
    _tirering.ContactSolution,
    _tirering.StaticSetup,
    _tirering.Simulation,
    _tirering.LinearResponse,
    _tirering.StaticPoint,
    _tirering.ModalTable,
    _tirering.WaveTable,
    _tirering.MonteCarloBatch,
]
#: Integer arrays among the getters (mode numbers, sample indices, active flags).
_NOT_FLOAT = {"active", "n", "index"}


def test_stubs_match_the_compiled_module():
    """Every getter, class and function of _tirering is in the .pyi and the other way
    round (a getter added without its stub, or a stub without its getter, fails)."""
    run = subprocess.run(
        [sys.executable, "-m", "mypy.stubtest", "tirering._tirering"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert run.returncode == 0, run.stdout + run.stderr


def _instances(tire):
    case = tr.Case(unbalance=tr.Unbalance(0.02, 0.5)).nonuniformity
    setup, (sim,) = _tirering.simulate_cases(tire, 4000.0, 20.0, [case], revolutions=3)
    return {
        "NonUniformity": case,
        "SignalHarmonics": sim.fz_harmonics,
        "ContactSolution": _tirering.solve_contact(tire, load=4000.0),
        "StaticSetup": setup,
        "Simulation": sim,
        "LinearResponse": _tirering.linear_response(tire, 4000.0, 20.0, case),
        "StaticPoint": _tirering.static_points(tire, [4000.0], [20.0])[0],
        "ModalTable": _tirering.modal_coefficients(tire, 5, 0.0),
        "WaveTable": _tirering.wave_frequencies(tire, 5, 0.0),
        "MonteCarloBatch": _tirering.montecarlo_batch(
            tire, 4000.0, [10.0, 20.0], {"unbalance_mass": ("uniform", 0.0, 0.02)}, 1, 0, 3
        ),
    }


def test_pyclasses_are_frozen_and_typed(tire):
    """Every getter reads; none writes; arrays are float64 numpy arrays."""
    objects = _instances(tire)
    assert sorted(objects) == sorted(c.__name__ for c in PYCLASSES)
    for name, obj in objects.items():
        getters = [k for k in dir(type(obj)) if not k.startswith("_")]
        assert getters, name
        for key in getters:
            value = getattr(obj, key)
            if isinstance(value, np.ndarray) and key not in _NOT_FLOAT:
                assert value.dtype == np.float64, (name, key)
            with pytest.raises(AttributeError):
                setattr(obj, key, value)


def test_python_results_read_every_field_from_the_core(tire):
    """Each public result field is the same-named getter's value: the arrays are the
    core's numpy arrays, not copies, and scalars are equal."""
    core = _tirering.solve_contact(tire, load=4000.0)
    r = ContactResult.from_core(core, tire.b)
    for f in dataclasses.fields(ContactResult):
        if f.name == "width":
            continue
        value = getattr(core, f.name)
        if isinstance(value, np.ndarray):
            assert getattr(r, f.name) is value
        else:
            assert getattr(r, f.name) == value
    assert core.phi.dtype == np.float64 and core.active.dtype == np.bool_
    assert r.width == tire.b
    setup = _tirering.rolling_setup(tire, 4000.0, 20.0)
    st = StaticState.from_core(72.0, tire.free_radius, setup)
    assert st.deflection == tire.free_radius - setup.loaded_radius
    assert st.jacobian.shape == (3, 3) and st.q0.shape == (3,)
    assert st.coupled_frequencies_hz is setup.coupled_frequencies_hz


def test_simulation_result_from_core(tire):
    case = tr.Case(unbalance=tr.Unbalance(0.02, 0.5))
    setup, (sim,) = _tirering.simulate_cases(
        tire, 4000.0, 20.0, [case.nonuniformity], revolutions=3, n_harmonics=4
    )
    assert setup.tangent_vertical_stiffness is None  # not computed for a run
    r = SimulationResult.from_core(72.0, setup, sim)
    assert r.fz is sim.fz and r.history_fx is sim.history_fx
    assert r.loaded_radius == setup.loaded_radius and r.direction == "forward"
    for s in SIGNALS:
        h = getattr(sim, f"{s}_harmonics")
        assert len(h.amplitude) == len(h.phase) == 4
        assert r.mean(s) == h.mean and r.peak_to_peak(s) == h.peak_to_peak
        assert np.array_equal(r.harmonics(s).amplitude, h.amplitude)
    # the overall peak-to-peak is that of the analysed history
    assert r.peak_to_peak("fz") == pytest.approx(np.ptp(r.fz), rel=1e-12)


def test_case_hands_the_core_its_coefficients():
    ru = tr.Runout.harmonic(1e-4, 0.3, 2)
    rim = tr.Runout.harmonic(5e-5, -0.2)
    sv = tr.StiffnessVariation.harmonic(0.02, 1.0)
    case = tr.Case(tr.Unbalance(0.01, 0.4, 0.2), True, ru, sv, rim, mounting_angle=0.7)
    nu = case.nonuniformity
    assert nu.runout_cos == list(ru.cos) and nu.runout_sin == list(ru.sin)
    assert nu.rim_runout_cos == list(rim.cos) and nu.rim_runout_sin == list(rim.sin)
    assert nu.stiffness_cos == list(sv.cos) and nu.stiffness_sin == list(sv.sin)
    assert (nu.unbalance_mass, nu.unbalance_angle, nu.unbalance_radius) == (0.01, 0.4, 0.2)
    assert nu.counterbalance and nu.mounting_angle == 0.7
    empty = tr.Case().nonuniformity
    assert empty.runout_cos == [] and empty.unbalance_mass == 0.0
    assert empty.unbalance_radius is None and not empty.counterbalance


def test_a_failed_case_is_its_exception_in_place(tire):
    good = tr.Case(unbalance=tr.Unbalance(0.02, 0.5)).nonuniformity
    bad = _tirering.NonUniformity(unbalance_mass=-1.0)
    _, runs = _tirering.simulate_cases(tire, 4000.0, 20.0, [bad, good], revolutions=3)
    assert isinstance(runs[0], tr.ParameterError)
    assert runs[0].parameter.startswith("unbalance")
    assert isinstance(runs[1], _tirering.Simulation)


def test_static_point_is_the_setup_at_that_point(tire):
    """A StaticPoint holds the coupled static state that rolling_setup computes for the
    same load and speed (the fit's targets and static_state agree)."""
    p = _tirering.static_points(tire, [3000.0, 5000.0], [0.0, 25.0])[1]
    s = _tirering.rolling_setup(tire, 5000.0, 25.0)
    assert (p.load, p.speed) == (5000.0, 25.0)
    for key in ("loaded_radius", "effective_radius", "contact_length"):
        assert getattr(p, key) == pytest.approx(getattr(s, key), rel=1e-12, abs=0.0)
    assert s.coupled_frequencies_hz is not None
    np.testing.assert_allclose(p.coupled_frequencies_hz, s.coupled_frequencies_hz, rtol=1e-12)
    assert np.all(np.diff(p.coupled_frequencies_hz) > 0)


def test_monte_carlo_batch_has_one_entry_per_speed(tire):
    """Per-speed fields are lists over the speeds of (samples x orders) arrays, and each
    harmonic's peak-to-peak 2 A_k is at most twice the same sample's overall range
    (|A_k| <= 2 max |f - c| with c the mid-range, so 2 A_k <= 2 (max - min))."""
    study = {"unbalance_mass": ("uniform", 0.005, 0.02)}
    b = _tirering.montecarlo_batch(tire, 4000.0, [10.0, 20.0, 30.0], study, 3, 2, 6)
    assert list(b.index) == [2, 3, 4, 5] and b.inputs.shape == (4, len(b.input_names))
    for field in ("fz_pp", "fx_pp", "fz_total_pp", "fx_total_pp", "error", "error_kind"):
        assert len(getattr(b, field)) == 3, field
    for s in range(3):
        assert b.fz_pp[s].shape == (4, 10) and b.error[s] == [None] * 4
        assert np.all(np.isfinite(b.fz_pp[s])) and np.all(b.fz_total_pp[s] > 0)
        assert np.all(b.fz_pp[s].max(axis=1) <= 2 * b.fz_total_pp[s] * (1 + 1e-12))
