"""Issue 7, binding half: the keyword options of every binding call are read in one
place (``rust/tirering-py/src/convert.rs``) into the core's option structs, whose
``Default`` holds each default once; Python derives its defaults and size bounds from
the exported ``CONTACT_DEFAULTS``, ``ROLLING_DEFAULTS`` and ``LIMITS``. The per-process
linear-model cache keeps at most ``MODEL_CACHE_SIZE`` models."""

import inspect
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import tirering as tr
from tirering import _tirering, units

COARSE = {"n_max": 8, "node_spacing": 5e-3}


def _calls(t):
    """Every binding call that takes ``**options``, with its positional arguments."""
    return {
        "solve_contact": lambda **kw: _tirering.solve_contact(t, load=4000.0, **kw),
        "rolling_setup": lambda **kw: _tirering.rolling_setup(t, 4000.0, 10.0, **kw),
        "simulate_cases": lambda **kw: _tirering.simulate_cases(t, 4000.0, 10.0, [], **kw),
        "linear_response": lambda **kw: _tirering.linear_response(
            t, 4000.0, 10.0, _tirering.NonUniformity(), **kw
        ),
        "montecarlo_batch": lambda **kw: _tirering.montecarlo_batch(
            t, 4000.0, [10.0], {}, 1, 0, 1, **kw
        ),
        "flexibility_matrix": lambda **kw: _tirering.flexibility_matrix(t, 0.0, **kw),
        "tread_kinematics": lambda **kw: _tirering.tread_kinematics(
            t, np.zeros(3), 0.3, 0.31, **kw
        ),
    }


def test_defaults_are_the_cores():
    """The exported defaults are SPEC §8's (window ±0.4 rad, R dphi 2 mm, n_max 100,
    Newton to 1e-10 m) and the time-stepping ones of SPEC §5 / §7."""
    c = _tirering.CONTACT_DEFAULTS
    assert (c["window"], c["node_spacing"], c["n_max"], c["tol"]) == (0.4, 0.002, 100, 1e-10)
    assert c["method"] == "newton" and c["tread_moment"] is True
    assert c["drum_radius"] is None and c["direction"] == "forward"
    r = _tirering.ROLLING_DEFAULTS
    assert r["dt"] is None and r["n_harmonics"] == 10 and r["periodic_start"] is True
    assert set(c).isdisjoint(r)


@pytest.mark.parametrize(
    "func",
    [
        tr.solve_contact,
        tr.simulate,
        tr.simulate_cases,
        tr.speed_sweep,
        tr.static_state,
        tr.steady_harmonics,
        tr.flexibility_matrix,
        tr.tread_kinematics,
        tr.modal_block,
        tr.min_drum_radius,
    ],
)
def test_python_signature_defaults_are_the_bindings(func):
    """Every Python keyword named like a core option defaults to the core's value
    (``contact`` is the public name of ``with_contact``; ``method`` is the contact
    method only in solve_contact, elsewhere the solver)."""
    core = {**_tirering.CONTACT_DEFAULTS, **_tirering.ROLLING_DEFAULTS}
    core["contact"] = core["with_contact"]
    if func is not tr.solve_contact:
        del core["method"]
    checked = 0
    for name, p in inspect.signature(func).parameters.items():
        if name in core and p.default is not inspect.Parameter.empty:
            assert p.default == core[name], (func.__name__, name)
            checked += 1
    assert checked >= 1


def test_omitted_none_and_explicit_defaults_give_the_same_solution(tire):
    """Omitting a keyword, passing None and passing the default are the same call; a
    different value is read (the result changes)."""
    base = _tirering.solve_contact(tire, load=4000.0)
    explicit = _tirering.solve_contact(tire, load=4000.0, **_tirering.CONTACT_DEFAULTS)
    nones = _tirering.solve_contact(tire, load=4000.0, **dict.fromkeys(_tirering.CONTACT_DEFAULTS))
    for other in (explicit, nones):
        assert other.fz == base.fz and np.array_equal(other.phi, base.phi)
    coarse = _tirering.solve_contact(tire, load=4000.0, node_spacing=0.004)
    assert len(coarse.phi) < len(base.phi)
    # the contact resultant balances the load whatever the grid
    assert coarse.fz == pytest.approx(4000.0, rel=1e-9)


def test_time_stepping_options_are_read(tire):
    """``n_harmonics`` and ``periodic_start`` reach the core (harmonic count; the
    static start needs more revolutions than the periodic one)."""
    case = _tirering.NonUniformity(unbalance_mass=0.02)
    _, (fast,) = _tirering.simulate_cases(tire, 4000.0, 20.0, [case], n_harmonics=3)
    assert len(fast.fz_harmonics.amplitude) == 3
    _, (slow,) = _tirering.simulate_cases(
        tire, 4000.0, 20.0, [case], n_harmonics=3, periodic_start=False
    )
    assert slow.first_analysed > fast.first_analysed
    amp = slow.fz_harmonics.amplitude[0]
    assert amp == pytest.approx(fast.fz_harmonics.amplitude[0], rel=1e-3)


@pytest.mark.parametrize(
    "name",
    [
        "solve_contact",
        "rolling_setup",
        "simulate_cases",
        "linear_response",
        "montecarlo_batch",
        "flexibility_matrix",
        "tread_kinematics",
    ],
)
def test_unknown_keyword_is_a_parameter_error_naming_it(tire, name):
    with pytest.raises(tr.ParameterError) as e:
        _calls(tire)[name](windw=0.3)
    assert e.value.parameter == "windw" and e.value.value == "windw"
    assert "window" in e.value.allowed


@pytest.mark.parametrize(
    ("name", "key"),
    [
        ("rolling_setup", "dt"),  # a time-stepping option on the static setup
        ("linear_response", "revolutions"),  # ... and on the fast solver
        ("montecarlo_batch", "steady_tol"),
        ("tread_kinematics", "n_max"),  # the tread law has no modes
        ("flexibility_matrix", "tol"),  # the dense matrix has no iteration
    ],
)
def test_keyword_the_call_does_not_read_is_refused(tire, name, key):
    """A keyword valid elsewhere but not read by this call is refused, not ignored."""
    with pytest.raises(tr.ParameterError) as e:
        _calls(tire)[name](**{key: 1})
    assert e.value.parameter == key


@pytest.mark.parametrize(
    ("key", "bad"),
    [
        ("window", "wide"),
        ("n_max", -1),
        ("n_max", 3.5),
        ("n_max", 10**30),
        ("tread_moment", "yes"),
        ("direction", 3),
        ("direction", "sideways"),
        ("method", "bisection"),
        ("drum_radius", "big"),
    ],
)
def test_wrong_type_or_choice_is_a_parameter_error(tire, key, bad):
    with pytest.raises(tr.ParameterError) as e:
        _tirering.solve_contact(tire, load=4000.0, **{key: bad})
    assert e.value.parameter == key
    assert e.value.allowed
    assert str(bad) in str(e.value.value)  # the value given, not a placeholder


def test_rolling_keyword_of_the_wrong_type_is_a_parameter_error(tire):
    for key, bad in (("periodic_start", "no"), ("dt", "small"), ("revolutions", -2)):
        with pytest.raises(tr.ParameterError) as e:
            _tirering.simulate_cases(tire, 4000.0, 10.0, [], **{key: bad})
        assert e.value.parameter == key


def test_python_bounds_are_the_cores_limits():
    """units.py reads its bounds from the core's LIMITS (SPEC §8 numbers)."""
    lim = _tirering.LIMITS
    assert units.N_MAX_KERNEL == (8, 2000) == (lim["MIN_N_MAX"], lim["MAX_N_MAX"])
    assert units.NODE_SPACING == (1e-4, 5e-3)
    assert units.HARMONICS == (1, 50)
    assert units.DT_MIN == 1e-7 and units.MAX_STEPS == 10**7
    assert all(isinstance(v, int | float) and v > 0 for v in lim.values())
    # every constant of limits.rs is exported (the file is read as text here)
    src = Path(__file__).parents[1] / "rust" / "tirering-core" / "src" / "limits.rs"
    consts = set(re.findall(r"pub const (\w+)", src.read_text()))
    assert consts == set(lim)
    with pytest.raises(TypeError):
        units.LIMITS["MAX_N_MAX"] = 1  # type: ignore[index]


def test_kmh_factor_is_written_once():
    """m/s per km/h, checked against its definition (1000 m / 3600 s)."""
    assert units.KMH * 3600.0 == pytest.approx(1000.0, rel=1e-15)


def test_linear_model_cache_is_bounded_and_hits_do_not_grow_it():
    """More than MODEL_CACHE_SIZE distinct designs leave exactly that many models; a
    repeated design is a hit (the count stays). Run in a fresh process so that the
    count starts at zero."""
    script = textwrap.dedent(
        f"""
        import tirering as tr
        from tirering import _tirering as T
        t = tr.Tire.paper_205_55r16()
        kw = dict({COARSE!r}, n_harmonics=1)
        size = T.MODEL_CACHE_SIZE
        counts = [T._model_cache_len()]
        T.linear_response(t, 4000.0, 20.0, T.NonUniformity(), **kw)
        counts.append(T._model_cache_len())
        T.linear_response(t, 4000.0, 20.0, T.NonUniformity(unbalance_mass=0.01), **kw)  # same model
        counts.append(T._model_cache_len())
        T.linear_response(t, 4100.0, 20.0, T.NonUniformity(), **kw)  # another load: another model
        counts.append(T._model_cache_len())
        speeds = [21.0 + 0.1 * i for i in range(size + 6)]
        T.montecarlo_batch(t, 4000.0, speeds, {{}}, 1, 0, 1, **kw)
        counts.append(T._model_cache_len())
        T.montecarlo_batch(t, 4000.0, speeds[-3:], {{}}, 1, 0, 1, **kw)  # recent: hits
        counts.append(T._model_cache_len())
        T.linear_response(t, 4000.0, 99.0, T.NonUniformity(), **kw)  # new: evicts the oldest
        counts.append(T._model_cache_len())
        print(size, *counts)
        """
    )
    out = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=300, check=True
    )
    size, *counts = map(int, out.stdout.split())
    assert size == 64
    assert counts == [0, 1, 1, 2, size, size, size]


@pytest.mark.parametrize(
    ("call", "parameter"),
    [
        (lambda t: tr.load_deflection(t, []), "loads"),
        (lambda t: tr.load_deflection(t, iter([])), "loads"),
        (lambda t: tr.load_deflection(t, [4000.0], windw=0.3), "windw"),
        (lambda t: tr.load_deflection(t, [4000.0], loaded_radius=0.3), "loaded_radius"),
        (lambda t: tr.simulate_cases(t, 50.0, []), "cases"),
        (lambda t: tr.tread_kinematics(t, [], 0.3, 0.31), "phi"),
        (lambda t: tr.tread_kinematics(t, "a", 0.3, 0.31), "phi"),
        (lambda t: tr.tread_kinematics(t, [0.0], 0.3, 0.31, u_b=["x"]), "u_b"),
    ],
)
def test_empty_and_foreign_inputs_are_parameter_errors(tire, call, parameter):
    """Empty sequences, strings for numbers and keywords a call does not take are
    ParameterErrors naming the input, not an empty result or a foreign exception."""
    with pytest.raises(tr.ParameterError) as e:
        call(tire)
    assert e.value.parameter == parameter
    assert e.value.allowed


def test_load_deflection_passes_the_contact_keywords_on(tire):
    """The keywords load_deflection accepts are solve_contact's: a coarser grid reaches
    the contact (fewer nodes, the same load)."""
    fine = tr.load_deflection(tire, [4000.0])
    coarse = tr.load_deflection(tire, [4000.0], node_spacing=0.004)
    assert coarse.deflection[0] == pytest.approx(fine.deflection[0], rel=0.02)
    assert coarse.deflection[0] != fine.deflection[0]


@pytest.fixture(scope="module")
def paper():
    return tr.Tire.paper_205_55r16()


def test_iteration_cap_is_a_convergence_error_not_a_load_limit(paper):
    with pytest.raises(tr.ConvergenceError) as info:
        tr.solve_contact(paper, load=4000.0, max_iterations=1)
    assert info.value.iterations == 1 and np.isfinite(info.value.residual)


def test_given_effective_radius_beyond_free_radius_is_blamed(paper):
    with pytest.raises(tr.ParameterError) as info:
        tr.solve_contact(paper, load=4000.0, effective_radius=5.0)
    assert info.value.parameter == "effective_radius" and info.value.value == 5.0
    assert f"{paper.free_radius:g}" in info.value.allowed


def test_load_deflection_step_beyond_the_deflection_names_step(paper):
    with pytest.raises(tr.ParameterError) as info:
        tr.load_deflection(paper, [4000.0], step=1.0, node_spacing=4e-3)
    assert info.value.parameter == "step" and info.value.value == 1.0


def test_size_messages_have_no_rust_range_syntax(paper):
    with pytest.raises(tr.ParameterError) as info:
        tr.simulate(paper, 60.0, 4000.0, max_revolutions=0)
    assert "..=" not in str(info.value) and "<=" in info.value.allowed


def test_harmonic_refusal_reports_the_amplitude_given():
    with pytest.raises(tr.ParameterError) as info:
        tr.StiffnessVariation.harmonic(-1.0)
    assert info.value.value == -1.0
    with pytest.raises(tr.ParameterError) as info:
        tr.Runout.harmonic(-0.06)
    assert info.value.value == -0.06


def test_complex_samples_are_refused():
    with pytest.raises(tr.ParameterError) as info:
        tr.Runout.samples(np.array([1e-4 + 1e-5j, 0.0, -1e-4]))
    assert info.value.parameter == "runout"


def test_fit_tir_of_a_folder_names_path(tmp_path, paper):
    with pytest.raises(tr.ParameterError) as info:
        tr.fit_tir(tmp_path, paper)
    assert info.value.parameter == "path"


def test_tread_kinematics_bounds_its_angles(tire):
    """Angles beyond the road side of the ring (degrees typed as rad) and more angles
    than a trace may hold are refused before any work (SPEC §8)."""
    for phi in ([10.0], [0.1, -2.0]):
        with pytest.raises(tr.ParameterError) as info:
            tr.tread_kinematics(tire, phi, 0.315, 0.3262)
        assert info.value.parameter == "phi" and "pi/2" in info.value.allowed
    top = tr.units.LIMITS["MAX_TRACE_SAMPLES"]
    with pytest.raises(tr.ParameterError) as info:
        tr.tread_kinematics(tire, np.zeros(top + 1), 0.315, 0.3262)
    assert info.value.parameter == "phi" and str(top) in info.value.allowed
    us, vs = tr.tread_kinematics(tire, np.linspace(-0.4, 0.4, 5), 0.315, 0.3262)
    assert us.shape == vs.shape == (5,) and np.all(np.isfinite(us))
