"""Python benchmark: tirering's compiled contact solve against a plain NumPy
implementation of the same computation (same grid, modes, Newton method, tolerance).

Run: ``python benches/bench_contact.py``. Prints median wall times and ratios; the
peer's answer is checked against tirering's before anything is timed.
"""

from __future__ import annotations

import statistics
import time

import numpy as np

import tirering as tr


def numpy_kernel(t: tr.Tire, omega: float, phi: np.ndarray, n_max: int) -> np.ndarray:
    """Dense 3N x 3N T by the modal sum, vectorised over modes and node offsets."""
    n = np.arange(n_max + 1, dtype=float)
    rho_a = t.rho * t.b * t.h
    sigma0a = t.p0 * t.b * t.R + rho_a * t.R**2 * omega**2
    m = rho_a * (1 + n**2)
    g = -4 * rho_a * n * omega
    c = t.c_v + t.c_u * n**2
    k = (
        (t.EI * n**2 / t.R**4 + sigma0a / t.R**2) * (1 - n**2) ** 2
        - (t.p0 * t.b / t.R) * (1 - n**2)
        + t.k_v
        + t.k_u * n**2
        - rho_a * (1 + n**2) * omega**2
    )
    re = k - m * (n * omega) ** 2 - g * n * omega
    im = c * n * omega
    amp = 1 / (np.where(n == 0, 2 * np.pi, np.pi) * np.hypot(re, im))
    chi = np.arctan2(im, re)
    delta = phi[:, None] - phi[None, :]
    psi = -n[None, None, :] * delta[:, :, None] + chi
    cs, sn = np.cos(psi) * amp, np.sin(psi) * amp
    p = 1 - n**2
    blocks = np.empty((len(phi), len(phi), 3, 3))
    blocks[..., 0, 0] = cs @ (n * n)
    blocks[..., 0, 1] = -(sn @ n)
    blocks[..., 0, 2] = -(sn @ (n * p))
    blocks[..., 1, 0] = sn @ n
    blocks[..., 1, 1] = cs.sum(axis=-1)
    blocks[..., 1, 2] = cs @ p
    blocks[..., 2, 0] = (sn @ (n * p)) / t.R
    blocks[..., 2, 1] = (cs @ p) / t.R
    blocks[..., 2, 2] = (cs @ (p * p)) / t.R
    return blocks.transpose(0, 2, 1, 3).reshape(3 * len(phi), 3 * len(phi))


def node_forces(t, phi, u, r_l, x_tip, h, kn, kt):
    """Tread kinematics, forces, generalised forces Q and Jacobians H (SPEC §4)."""
    ub, vb, beta = u[:, 0], u[:, 1], u[:, 2]
    eta = phi + beta
    sb, cb = np.sin(beta), np.cos(beta)
    se, ce = np.sin(eta), np.cos(eta)
    us = r_l * ce + x_tip * se - (t.R + ub) * cb - vb * sb
    vs = -r_l * se + x_tip * ce + (t.R + ub) * sb - vb * cb
    fn, ft = kn * (us - h), kt * vs
    q = np.stack(
        [(fn * cb - ft * sb) / t.R, (fn * sb + ft * cb) / t.R, (us * ft - vs * fn) / t.R**2], axis=1
    )
    dus = np.stack([-cb, -sb, vs], axis=1)
    dvs = np.stack([sb, -cb, -us], axis=1)
    dfn, dft = kn[:, None] * dus, kt * dvs
    dfu = dfn * cb[:, None] - dft * sb[:, None]
    dfv = dfn * sb[:, None] + dft * cb[:, None]
    dfu[:, 2] += -fn * sb - ft * cb
    dfv[:, 2] += fn * cb - ft * sb
    dm = dus * ft[:, None] + us[:, None] * dft - dvs * fn[:, None] - vs[:, None] * dfn
    jac = np.stack([dfu / t.R, dfv / t.R, dm / t.R**2], axis=1)
    # resultant on the ring, model axes [F_x, F_z, M_y]
    fzj = -fn * ce + ft * se
    fxj = fn * se + ft * ce
    sp, cp = np.sin(phi), np.cos(phi)
    px = (t.R + ub) * sp + vb * cp
    pz = -(t.R + ub) * cp + vb * sp
    myj = px * fzj - pz * fxj + q[:, 2] * t.R**2
    return us, q, jac, np.stack([fxj, fzj, myj], axis=1)


def contact(t, tmat, phi, u, r_l, x_tip, h, kn, kt, tol=1e-10, max_it=50):
    """Re-linearised Newton on the active nodes from the warm start ``u``, with
    np.linalg.solve each iteration: (U, resultant [F_x, F_z, M_y] model axes, iterations)."""
    active = node_forces(t, phi, u, r_l, x_tip, h, kn, kt)[0] < h
    for it in range(1, max_it + 1):
        a = np.flatnonzero(active)
        _, q, jac, _ = node_forces(t, phi[a], u[a], r_l, x_tip[a], h[a], kn[a], kt)
        idx = (3 * a[:, None] + np.arange(3)).ravel()
        t_aa = tmat[np.ix_(idx, idx)]
        ht = np.einsum("irs,isj->irj", jac, t_aa.reshape(len(a), 3, -1)).reshape(3 * len(a), -1)
        f = q - np.einsum("irs,is->ir", jac, u[a])
        qa = np.linalg.solve(np.eye(3 * len(a)) - ht, f.ravel())
        u_new = (tmat[:, idx] @ qa).reshape(-1, 3)
        du = np.max(np.abs((u_new - u) * [1, 1, t.R]))
        u = u_new
        proposed = node_forces(t, phi, u, r_l, x_tip, h, kn, kt)[0] < h
        if np.array_equal(proposed, active) and du < tol:
            res = node_forces(
                t, phi[active], u[active], r_l, x_tip[active], h[active], kn[active], kt
            )[3].sum(axis=0)
            return u, res, it
        active = proposed
    raise RuntimeError("numpy peer contact did not converge")


def numpy_contact(
    t: tr.Tire,
    tmat: np.ndarray,
    phi: np.ndarray,
    r_l: float,
    r_e: float,
    tol: float = 1e-10,
    max_it: int = 50,
) -> tuple[np.ndarray, np.ndarray, int]:
    """The uniform standalone contact from a cold start: (U, active set, iterations)."""
    ds = t.R * (phi[1] - phi[0])
    h = np.full(len(phi), t.h0)
    kn = np.full(len(phi), t.k_tread_n * ds)
    kt = t.k_tread_t * ds
    u, _, its = contact(
        t, tmat, phi, np.zeros((len(phi), 3)), r_l, r_e * phi, h, kn, kt, tol, max_it
    )
    active = node_forces(t, phi, u, r_l, r_e * phi, h, kn, kt)[0] < h
    return u, active, its


def median_time(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    tire = tr.Tire.paper_205_55r16()
    omega = 120 / 3.6 / 0.3265
    ref = tr.solve_contact(tire, 4000.0, omega=omega)
    phi = ref.phi
    tmat = numpy_kernel(tire, omega, phi, 100)
    _, t_core = tr.flexibility_matrix(tire, omega)
    assert np.max(np.abs(tmat - t_core)) < 1e-12 * np.max(np.abs(t_core)), "kernels differ"
    u, active, its = numpy_contact(tire, tmat, phi, ref.loaded_radius, ref.effective_radius)
    assert np.array_equal(active, ref.active)
    assert np.max(np.abs(u[:, 0] - ref.u_b)) < 1e-9, "peer solution differs"

    rows = []
    t_np = median_time(lambda: numpy_kernel(tire, omega, phi, 100), 20)
    t_rs = median_time(lambda: tr.flexibility_matrix(tire, omega), 20)
    rows.append(("kernel build (dense T, 129 nodes, n<=100)", t_np, t_rs))
    t_np = median_time(
        lambda: numpy_contact(tire, tmat, phi, ref.loaded_radius, ref.effective_radius), 20
    )
    t_rs = median_time(
        lambda: tr.solve_contact(
            tire,
            loaded_radius=ref.loaded_radius,
            effective_radius=ref.effective_radius,
            omega=omega,
        ),
        20,
    )
    rows.append((f"contact Newton, cold start ({its} it), incl. kernel for tirering", t_np, t_rs))
    t_np_total = t_np + rows[0][1]
    rows.append(("kernel + contact solve", t_np_total, t_rs))
    print(f"{'computation':58s} {'numpy (ms)':>11s} {'tirering (ms)':>14s} {'ratio':>7s}")
    for name, a, b in rows:
        print(f"{name:58s} {a * 1e3:11.3f} {b * 1e3:14.3f} {a / b:7.2f}")


if __name__ == "__main__":
    main()
