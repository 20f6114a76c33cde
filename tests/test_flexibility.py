"""The flexibility kernel against the literal modal double sum and a time integration."""

import numpy as np
import pytest

import tirering as tr

from reference import modal, ring_response


@pytest.mark.parametrize("omega", [0.0, 104.0])
@pytest.mark.parametrize("n_min", [0, 2])
def test_kernel_equals_direct_double_sum(tire, omega, n_min):
    phi, t = tr.flexibility_matrix(
        tire, omega, n_min=n_min, n_max=40, window=0.3, node_spacing=0.004
    )
    rng = np.random.default_rng(1)
    q = rng.normal(size=(len(phi), 3)) * [1e4, 3e3, 50.0]
    got = (t @ q.ravel()).reshape(-1, 3)
    ref = ring_response(tire, omega, phi, phi, q, n_max=40)
    if n_min == 2:
        ref -= ring_response(tire, omega, phi, phi, q, n_max=1)
    assert np.max(np.abs(got - ref)) < 1e-10 * np.max(np.abs(ref))


def test_kernel_is_toeplitz(tire):
    phi, t = tr.flexibility_matrix(tire, 50.0, n_max=30, window=0.2, node_spacing=0.004)
    n = len(phi)
    blocks = t.reshape(n, 3, n, 3).transpose(0, 2, 1, 3)
    for d in (-5, 0, 3):
        diag = [blocks[j, j - d] for j in range(max(d, 0), min(n, n + d))]
        np.testing.assert_allclose(
            diag, np.broadcast_to(diag[0], np.shape(diag)), rtol=1e-13, atol=0
        )


def test_modal_sum_converges(tire):
    """The radial point-load compliance T_uu(0): once bending dominates (n > ~26) its
    terms decay like n^-4, so the truncation error falls like n_max^-3 (a factor 8
    per doubling) and is below 5e-4 of the total at the default n_max = 100."""
    t50, t100, t200, t400 = (tr.modal_block(tire, 0.0, n_max=n)[0, 0] for n in (50, 100, 200, 400))
    ratio = (t200 - t100) / (t400 - t200)
    assert 6.0 < ratio < 9.0
    assert abs(t400 - t100) < 5e-4 * abs(t400)
    assert abs(t100 - t50) > abs(t200 - t100)


def test_steady_state_equals_time_integration_of_rotating_modal_equations(tire):
    """Integrate m a'' + c a' + g b' + k a = F_a, m b'' - g a' + c b' + k b = F_b per mode
    (rotating frame) under a point load fixed in space, then compare the fixed-frame
    displacement after the transients with the closed-form kernel."""
    t = tire.replace(c_u=3000.0, c_v=900.0)
    omega, n_max = 60.0, 8
    n = np.arange(n_max + 1, dtype=float)
    m, g, c, k = modal(t, n, omega)
    phi_k = 0.1
    qu, qv, qb = 2.0e4, 5.0e3, 40.0
    p = qv + (1 - n**2) * qb
    norm = np.where(n == 0, 2 * np.pi, np.pi)

    def forces(time):
        th = n * (phi_k - omega * time)
        fa = (p * np.cos(th) + n * qu * np.sin(th)) / norm
        fb = (p * np.sin(th) - n * qu * np.cos(th)) / norm
        return fa, fb

    def rhs(time, y):
        a, b, da, db = y
        fa, fb = forces(time)
        dda = (fa - c * da - g * db - k * a) / m
        ddb = (fb - c * db + g * da - k * b) / m
        return np.array([da, db, dda, ddb])

    y = np.zeros((4, n_max + 1))
    dt, t_end = 2e-5, 0.6
    time = 0.0
    for _ in range(int(round(t_end / dt))):
        k1 = rhs(time, y)
        k2 = rhs(time + dt / 2, y + dt / 2 * k1)
        k3 = rhs(time + dt / 2, y + dt / 2 * k2)
        k4 = rhs(time + dt, y + dt * k3)
        y = y + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        time += dt
    a, b = y[0], y[1]
    phi = np.linspace(-0.5, 0.7, 13)
    theta = phi[:, None] - omega * time
    v = np.sum(a * np.cos(n * theta) + b * np.sin(n * theta), axis=1)
    u = np.sum(n * a * np.sin(n * theta) - n * b * np.cos(n * theta), axis=1)
    beta = np.sum((1 - n**2) * (a * np.cos(n * theta) + b * np.sin(n * theta)), axis=1) / t.R
    closed = np.array(
        [tr.modal_block(t, ph - phi_k, omega, n_max=n_max) @ [qu, qv, qb] for ph in phi]
    )
    for i, series in enumerate((u, v, beta)):
        scale = np.max(np.abs(closed[:, i]))
        assert np.max(np.abs(series - closed[:, i])) < 1e-5 * scale
