"""Ring modes and free waves against SPEC §3 identities and an independent eigen-solve."""

import numpy as np
import pytest

import tirering as tr

from reference import modal


def test_frequencies_at_rest_match_spec(tire):
    f = tr.natural_frequencies(tire, n_max=3)
    np.testing.assert_allclose(f.f_rot_fwd, [31.09, 45.76, 66.04, 88.33], atol=0.006)
    np.testing.assert_allclose(f.f_fix_fwd, f.f_fix_bwd, rtol=1e-14)


def test_frequencies_at_rest_are_closed_form_sqrt_k_over_m(tire):
    m, _, _, k = modal(tire, np.arange(0, 21), 0.0)
    f = tr.natural_frequencies(tire, n_max=20)
    np.testing.assert_allclose(f.f_rot_fwd, np.sqrt(k / m) / (2 * np.pi), rtol=1e-12)


@pytest.mark.parametrize("omega", [0.0, 30.0, 101.0, 180.0])
def test_coefficients_match_spec_formulas(tire, omega):
    got = tr.modal_coefficients(tire, n_max=60, omega=omega)
    m, g, c, k = modal(tire, got.n.to_numpy(), omega)
    for name, ref in zip("mgck", (m, g, c, k), strict=True):
        np.testing.assert_allclose(got[name], ref, rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize("omega", [10.0, 101.0, 250.0])
def test_omega_squared_cancels(undamped, omega):
    """Every omega^2 term cancels in k_n - m_n n^2 omega^2 - g_n n omega (SPEC §3), so
    without damping the steady response to a load fixed in space, the kernel block
    T(delta) from the direct modal sum, does not depend on speed, mode by mode (one mode
    at a time, as a difference of two sums) and in total; the at-rest block is checked against the
    independent closed form R u / F = n^2 / (pi k_n) per mode at delta = 0."""
    _, _, _, k = modal(undamped, np.arange(0, 31), 0.0)

    def one_mode(n: int, w: float) -> np.ndarray:
        top = max(n + 1, 8)
        return tr.modal_block(undamped, 0.0, w, n_min=n, n_max=top) - tr.modal_block(
            undamped, 0.0, w, n_min=n + 1, n_max=top
        )

    for n in (1, 2, 5, 30):
        rest = one_mode(n, 0.0)
        spun = one_mode(n, omega)
        np.testing.assert_allclose(spun, rest, rtol=1e-9, atol=1e-12 * np.abs(rest).max())
        assert rest[0, 0] == pytest.approx(n**2 / (np.pi * k[n]), rel=1e-9)
    for delta in (0.0, 0.05, 0.3, 1.0):
        rest = tr.modal_block(undamped, delta, 0.0)
        spun = tr.modal_block(undamped, delta, omega)
        np.testing.assert_allclose(spun, rest, rtol=1e-9, atol=1e-12 * np.abs(rest).max())


@pytest.mark.parametrize("omega", [20.0, 101.0, 200.0])
def test_waves_match_eigenvalues_of_gyroscopic_system(tire, omega):
    """Independent check: eigenvalues of the undamped rotating-frame 2-DOF system
    M q'' + G q' + K q = 0 with G = [[0, g], [-g, 0]]."""
    f = tr.natural_frequencies(tire, n_max=12, omega=omega)
    m, g, _, k = modal(tire, np.arange(13), omega)
    for n in range(1, 13):
        a = np.zeros((4, 4))
        a[0:2, 2:4] = np.eye(2)
        a[2:4, 0:2] = -k[n] / m[n] * np.eye(2)
        a[2:4, 2:4] = -np.array([[0.0, g[n]], [-g[n], 0.0]]) / m[n]
        w = np.sort(np.abs(np.linalg.eigvals(a).imag))[::2]
        np.testing.assert_allclose(
            sorted([f.f_rot_fwd[n], f.f_rot_bwd[n]]), w / (2 * np.pi), rtol=1e-9
        )


@pytest.mark.parametrize("omega", [15.0, 101.0, 190.0])
def test_wave_identities(tire, omega):
    f = tr.natural_frequencies(tire, n_max=40, omega=omega)
    rest = tr.natural_frequencies(tire, n_max=40, omega=0.0)
    n = f.n.to_numpy(dtype=float)
    two_pi = 2 * np.pi
    np.testing.assert_allclose(
        (f.f_rot_bwd - f.f_rot_fwd) * two_pi, 4 * n * omega / (n**2 + 1), rtol=1e-9, atol=1e-9
    )
    np.testing.assert_allclose(
        f.f_fix_fwd * f.f_fix_bwd * two_pi**2, (rest.f_rot_fwd * two_pi) ** 2, rtol=1e-9
    )
    np.testing.assert_allclose(
        (f.f_fix_fwd - f.f_rot_fwd) * two_pi, n * omega, rtol=1e-9, atol=1e-9
    )


def test_undamped_kernel_is_speed_independent_damped_is_not(tire, undamped):
    _, t0 = tr.flexibility_matrix(undamped, 0.0)
    _, t1 = tr.flexibility_matrix(undamped, 160.0)
    assert np.max(np.abs(t0 - t1)) < 1e-9 * np.max(np.abs(t0))
    _, d0 = tr.flexibility_matrix(tire, 0.0)
    _, d1 = tr.flexibility_matrix(tire, 160.0)
    assert np.max(np.abs(d0 - d1)) > 1e-3 * np.max(np.abs(d0))
