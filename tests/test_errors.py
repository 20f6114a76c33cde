"""Error mapping (core variant -> Python class) and bad input handling."""

import math

import numpy as np
import pytest

import tirering as tr
from tirering import _tirering

EXPECTED = {
    "InvalidParameter": (tr.ParameterError, "invalid"),
    "LiftOff": (tr.ParameterError, "lift_off"),
    "BottomOut": (tr.ParameterError, "bottom_out"),
    "WindowEdge": (tr.ParameterError, "window_edge"),
    "InvalidChoice": (tr.ParameterError, "invalid"),
    "Interrupted": (KeyboardInterrupt, None),
    "NoConvergence": (tr.ConvergenceError, None),
}


def test_every_core_variant_is_mapped():
    assert set(_tirering.CORE_ERROR_VARIANTS) == set(EXPECTED)


@pytest.mark.parametrize("variant", sorted(EXPECTED))
def test_variant_maps_to_its_class(variant):
    cls, reason = EXPECTED[variant]
    with pytest.raises(cls) as info:
        _tirering._raise_core_error(variant)
    e = info.value
    if cls is tr.ParameterError:
        assert isinstance(e, ValueError)
        assert e.reason == reason
        assert e.parameter in str(e)
        assert e.allowed in str(e)
        assert str(e.value) in str(e)
    elif cls is KeyboardInterrupt:
        assert "interrupted" in str(e)
    else:
        assert isinstance(e, RuntimeError)
        assert e.iterations == 7 and e.residual == 0.25


def test_unknown_variant_name_is_a_parameter_error():
    with pytest.raises(tr.ParameterError) as info:
        _tirering._raise_core_error("NoSuchVariant")
    assert info.value.parameter == "kind" and info.value.value == "NoSuchVariant"


@pytest.mark.parametrize(
    ("call", "parameter"),
    [
        (lambda t: _tirering.solve_contact(t), "load"),
        (lambda t: _tirering.solve_contact(t, load=4000.0, loaded_radius=0.31), "load"),
        (lambda t: _tirering.solve_contact(t, load=4000.0, omega=1.0, speed=1.0), "speed"),
        (lambda t: _tirering.solve_contact(t, load=4000.0, method="bisection"), "method"),
        (
            lambda t: _tirering.montecarlo_batch(t, 4000.0, [10.0], {}, 1, 0, 1, method="x"),
            "method",
        ),
        (lambda t: _tirering.montecarlo_batch(t, 4000.0, [10.0], {}, 1, 5, 1), "stop"),
        (
            lambda t: _tirering.montecarlo_batch(t, 4000.0, [10.0], {}, 1, 0, 1, threads=0),
            "threads",
        ),
        (
            lambda t: _tirering.montecarlo_batch(
                t, 4000.0, [10.0], {"unbalance_mass": ("weibull", 1.0, 1.0)}, 1, 0, 1
            ),
            "distribution",
        ),
    ],
)
def test_binding_input_errors_carry_parameter_value_allowed(tire, call, parameter):
    """Defect #4: no bare ParameterError: every one names the parameter, the value and
    the allowed range, and is raised through the one error map."""
    with pytest.raises(tr.ParameterError) as info:
        call(tire)
    e = info.value
    assert e.parameter == parameter
    assert e.allowed and e.allowed in str(e)
    assert e.value is not None


FIELDS = list(tr.FIELD_DOCS)
# SPEC §8 (zeta_* covers the lateral ones), §11 (tread_softening = 0: the linear tread)
# and §13 (k_tread_y = 0: no lateral tread)
MAY_BE_ZERO = {"c_u", "c_v", "EI", "p0", "k_u", "k_v", "k_tread_y", "tread_softening"} | {
    "zeta_bx",
    "zeta_bz",
    "zeta_bt",
    "zeta_by",
    "zeta_bgamma",
    "zeta_bpsi",
}


def test_core_field_table_is_the_tire_and_the_spec():
    """The core defines the tire's fields once (name, doc, unit, may_be_zero); the
    Python Tire carries exactly those fields, and zero is allowed where SPEC §8 says."""
    table = _tirering.TIRE_FIELDS
    assert (
        [f[0] for f in table] == FIELDS == list(tr.Tire.paper_205_55r16().to_dict())[: len(table)]
    )
    assert {f[0] for f in table if f[3]} == MAY_BE_ZERO
    assert all(doc and unit for _, doc, unit, _ in table)


@pytest.mark.parametrize("name", FIELDS)
@pytest.mark.parametrize("bad", [-1.0, math.nan, math.inf, -math.inf])
def test_bad_parameter_is_named(tire, name, bad):
    with pytest.raises(tr.ParameterError) as info:
        tire.replace(**{name: bad})
    assert info.value.parameter == name
    assert name in str(info.value)


@pytest.mark.parametrize("name", FIELDS)
def test_zero_allowed_only_where_spec_says(tire, name):
    if name in MAY_BE_ZERO:
        tire.replace(**{name: 0.0})
    else:
        with pytest.raises(tr.ParameterError) as info:
            tire.replace(**{name: 0.0})
        assert info.value.parameter == name
        assert "> 0" in info.value.allowed


def test_inconsistent_geometry(tire):
    with pytest.raises(tr.ParameterError, match="h0"):
        tire.replace(h0=0.5)


def test_non_numeric_parameter(tire):
    with pytest.raises(tr.ParameterError):
        tire.replace(k_u="stiff")
    with pytest.raises(tr.ParameterError):
        tire.replace(rubbish=1.0)


def test_lift_off(tire):
    with pytest.raises(tr.ParameterError) as info:
        tr.solve_contact(tire, loaded_radius=tire.free_radius + 1e-3)
    assert info.value.reason == "lift_off" and info.value.parameter == "loaded_radius"
    with pytest.raises(tr.ParameterError) as info:
        tr.solve_contact(tire, -10.0)
    assert info.value.parameter == "load"


def test_bottom_out(tire):
    soft = tire.replace(k_tread_n=2.0e5)
    with pytest.raises(tr.ParameterError) as info:
        tr.solve_contact(soft, 4000.0)
    assert info.value.reason == "bottom_out" and info.value.parameter == "load"


def test_contact_reaching_window_edge(tire):
    with pytest.raises(tr.ParameterError) as info:
        tr.solve_contact(tire, 4000.0, window=0.12)
    assert info.value.reason == "window_edge"


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"n_max": 7}, "n_max"),
        ({"node_spacing": 0.0051}, "node_spacing"),
        ({"node_spacing": math.nan}, "node_spacing"),
        ({"window": -0.1}, "window"),
        ({"omega": -1.0}, "omega"),
        ({"omega": math.inf}, "omega"),
        ({"speed_kmh": -1.0}, "speed"),  # 0 km/h is at rest, as omitted (test_cli.py)
        ({"effective_radius": -0.3}, "effective_radius"),
        ({"tol": 0.0}, "tol"),
        ({"max_iterations": 0}, "max_iterations"),
    ],
)
def test_bad_solver_options(tire, kwargs, name):
    with pytest.raises(tr.ParameterError) as info:
        tr.solve_contact(tire, 4000.0, **kwargs)
    assert info.value.parameter.startswith(name)


def test_bad_method_and_controls(tire):
    with pytest.raises(tr.ParameterError, match="method"):
        tr.solve_contact(tire, 4000.0, method="magic")
    with pytest.raises(tr.ParameterError):
        tr.solve_contact(tire)  # neither load nor loaded_radius
    with pytest.raises(tr.ParameterError):
        tr.solve_contact(tire, 4000.0, loaded_radius=0.31)


def test_non_convergence_carries_iterations_and_residual(tire):
    with pytest.raises(tr.ConvergenceError) as info:
        tr.solve_contact(tire, loaded_radius=0.315, effective_radius=0.3265, max_iterations=2)
    assert info.value.iterations == 2
    assert np.isfinite(info.value.residual) and info.value.residual > 0


def test_unstable_ring_is_refused(tire):
    with pytest.raises(tr.ParameterError) as info:
        tr.solve_contact(tire.replace(k_v=0.0), 4000.0)
    assert info.value.parameter == "k_v"
