"""Flat-road contact (SPEC §4): equilibrium of the returned state, symmetry, damping
effects, load control, convergence under refinement, Newton vs substitution."""

import numpy as np
import pytest

import tirering as tr

from reference import tread_forces


@pytest.fixture(scope="module")
def nominal(tire):
    return tr.solve_contact(tire, 4000.0)


@pytest.mark.parametrize("load", [1500.0, 4000.0, 6000.0])
def test_load_control_reaches_load(tire, load):
    c = tr.solve_contact(tire, load)
    assert abs(c.fz - load) < 1e-6 * load
    assert np.sum(c.line_load) * c.ds == pytest.approx(c.fz, rel=1e-12)
    assert c.deflection == pytest.approx(tire.free_radius - c.loaded_radius, abs=1e-15)


def test_solution_satisfies_spec_equations_independently(tire, nominal):
    """Recompute u_s, v_s, the active set and Q(U) with NumPy from SPEC §4, apply the
    dense kernel, and recover U: the returned state is a fixed point of U = T Q(U)."""
    c = nominal
    u = np.stack([c.u_b, c.v_b, c.beta], axis=1)
    us, vs, q, f = tread_forces(tire, c.phi, u, c.loaded_radius, c.effective_radius, c.ds)
    active = us < tire.h0
    np.testing.assert_array_equal(active, c.active)
    q[~active] = 0.0
    _, t = tr.flexibility_matrix(tire, 0.0)
    u_again = (t @ q.ravel()).reshape(-1, 3)
    assert np.max(np.abs(u_again - u)) < 1e-9 * np.max(np.abs(u))
    # u_s is a difference of terms of the size of the free radius (R_l cos eta, R + u_b):
    # a few units in their last place (both sides round sin/cos of eta differently) are
    # the floor of F_n = k'_E ds (u_s - h0), far below it at an edge node (|F_n| ~ 2 N
    # for a gap h0 - u_s of 3e-5 m, where 1e-12 of F_n is half a unit of R)
    floor = 8 * np.finfo(float).eps * tire.free_radius * tire.k_tread_n * c.ds
    np.testing.assert_allclose(c.f_n[active], f[active, 0], rtol=1e-12, atol=floor)
    eta = c.phi + c.beta
    fz = np.sum((-f[:, 0] * np.cos(eta) + f[:, 1] * np.sin(eta))[active])
    assert fz == pytest.approx(c.fz, rel=1e-12)


def test_rolling_radius_rule_entry_unsheared(tire, nominal):
    assert abs(nominal.entry_shear) < 1e-12
    # R_e lies between the loaded and the free radius.
    assert nominal.loaded_radius < nominal.effective_radius < tire.free_radius


@pytest.mark.parametrize("omega", [0.0, 120.0])
def test_undamped_contact_is_symmetric(undamped, omega):
    c = tr.solve_contact(undamped, 4000.0, omega=omega)
    assert abs(c.fx) < 1e-8 * c.fz
    assert abs(c.my) < 1e-8 * c.fz * undamped.R
    np.testing.assert_allclose(c.line_load, c.line_load[::-1], atol=1e-8 * c.line_load.max())
    np.testing.assert_allclose(c.u_b, c.u_b[::-1], atol=1e-12)
    np.testing.assert_allclose(c.v_b, -c.v_b[::-1], atol=1e-12)
    assert c.phi_entry == pytest.approx(-c.phi_exit, abs=1e-12)


def test_undamped_contact_does_not_depend_on_speed(undamped):
    a = tr.solve_contact(undamped, 4000.0, omega=0.0)
    b = tr.solve_contact(undamped, 4000.0, omega=150.0)
    np.testing.assert_allclose(a.line_load, b.line_load, atol=1e-7 * a.line_load.max())
    assert a.loaded_radius == pytest.approx(b.loaded_radius, abs=1e-12)


def test_damping_resists_rolling_and_moves_pressure_to_leading_edge(tire):
    rest = tr.solve_contact(tire, 4000.0, omega=0.0)
    slow = tr.solve_contact(tire, 4000.0, speed_kmh=40.0)
    fast = tr.solve_contact(tire, 4000.0, speed_kmh=120.0)
    assert abs(rest.fx) < 1e-8 * rest.fz
    assert fast.fx < slow.fx < 0.0  # ISO 8855: rolling resistance is Fx < 0
    assert fast.pressure_centre < slow.pressure_centre < 0.0  # leading edge at phi < 0
    assert fast.phi_entry < rest.phi_entry and fast.phi_exit < rest.phi_exit
    # speed_kmh solves omega = V / R_e as a fixed point
    assert fast.omega * fast.effective_radius == pytest.approx(120.0 / 3.6, rel=1e-12)


def test_grid_independence(tire, nominal):
    coarse = tr.solve_contact(tire, loaded_radius=nominal.loaded_radius, node_spacing=0.002)
    fine = tr.solve_contact(tire, loaded_radius=nominal.loaded_radius, node_spacing=0.001)
    assert abs(fine.fz - coarse.fz) < 0.005 * coarse.fz
    assert abs(fine.contact_length - coarse.contact_length) < 0.005 * coarse.contact_length
    assert abs(fine.effective_radius - coarse.effective_radius) < 1e-5


def test_modal_truncation_convergence(tire, nominal):
    rl = nominal.loaded_radius
    fz = [tr.solve_contact(tire, loaded_radius=rl, n_max=n).fz for n in (50, 100, 200)]
    assert abs(fz[2] - fz[1]) < abs(fz[1] - fz[0])
    assert abs(fz[2] - fz[1]) < 1e-4 * fz[2]


@pytest.mark.parametrize("speed_kmh", [None, 120.0])
@pytest.mark.parametrize("load", [2000.0, 4000.0, 6000.0])
def test_newton_converges_from_cold_start_in_at_most_8_iterations(tire, load, speed_kmh):
    ref = tr.solve_contact(tire, load)
    kw = {"omega": 120.0 / 3.6 / ref.effective_radius} if speed_kmh else {}
    c = tr.solve_contact(
        tire, loaded_radius=ref.loaded_radius, effective_radius=ref.effective_radius, **kw
    )
    assert c.iterations <= 8
    assert c.residual < 1e-10


def test_plain_substitution_diverges(tire, nominal):
    """SPEC §4: U <- T Q(U) diverges; the spectral radius of T_AA H_A at the solution,
    with H from finite differences of the NumPy tread forces, is far above 1."""
    with pytest.raises(tr.ConvergenceError) as info:
        tr.solve_contact(
            tire,
            loaded_radius=nominal.loaded_radius,
            effective_radius=nominal.effective_radius,
            method="substitution",
        )
    assert info.value.iterations > 0
    assert not info.value.residual < 1.0  # grew (or overflowed), never settled
    c = nominal
    a = np.flatnonzero(c.active)
    u = np.stack([c.u_b, c.v_b, c.beta], axis=1)
    h = np.zeros((len(a), 3, 3))
    for col, step in enumerate((1e-9, 1e-9, 1e-9 / tire.R)):
        du = np.zeros_like(u)
        du[:, col] = step
        qp = tread_forces(tire, c.phi, u + du, c.loaded_radius, c.effective_radius, c.ds)[2]
        qm = tread_forces(tire, c.phi, u - du, c.loaded_radius, c.effective_radius, c.ds)[2]
        h[:, :, col] = ((qp - qm) / (2 * step))[a]
    _, t = tr.flexibility_matrix(tire, 0.0)
    idx = (3 * a[:, None] + np.arange(3)).ravel()
    t_aa = t[np.ix_(idx, idx)]
    h_a = np.zeros((3 * len(a), 3 * len(a)))
    for i in range(len(a)):
        h_a[3 * i : 3 * i + 3, 3 * i : 3 * i + 3] = h[i]
    rho = np.max(np.abs(np.linalg.eigvals(t_aa @ h_a)))
    assert rho > 5.0


def test_tread_moment_flag(tire, nominal):
    off = tr.solve_contact(tire, 4000.0, tread_moment=False)
    assert off.fz == pytest.approx(4000.0, rel=1e-6)
    assert off.loaded_radius != pytest.approx(nominal.loaded_radius, abs=1e-9)


def test_load_deflection_table(tire):
    table = tr.load_deflection(tire, [2000.0, 4000.0])
    assert list(table.columns) == [
        "load",
        "deflection",
        "loaded_radius",
        "effective_radius",
        "contact_length",
        "secant_stiffness",
        "tangent_stiffness",
        "iterations",
    ]
    # independent tangent: finite difference between two load-controlled solves
    a = tr.solve_contact(tire, 3990.0)
    b = tr.solve_contact(tire, 4010.0)
    k_fd = 20.0 / (b.deflection - a.deflection)
    assert table.tangent_stiffness[1] == pytest.approx(k_fd, rel=1e-3)
    # a stiffening contact: tangent above secant, secant growing with load
    assert (table.tangent_stiffness > table.secant_stiffness).all()
    assert table.secant_stiffness[1] > table.secant_stiffness[0]
