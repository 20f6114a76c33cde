"""Python benchmark: one simulated revolution at 120 km/h, tirering's core against a
plain NumPy implementation of the same computation (same model, setup, grid, n >= 2
kernel, dt, Newmark coupling, run-out and unbalance), written straightforwardly:
Newton per step, warm-started from the previous step, with np.linalg.solve on the
active nodes each iteration.

Run: ``python benches/bench_simulate.py``. The peer's spindle forces are checked
against tirering's over the same revolution before any time is reported.
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from bench_contact import contact, numpy_kernel  # noqa: E402

import tirering as tr  # noqa: E402


def peer_revolution(tire, st, sim, m_a, y1):
    """One revolution of the coupled model, the way a NumPy user would write it."""
    omega, dt, n_steps = sim.omega, sim.dt, sim.steps_per_rev
    r_ua, r_l, r_e = st["effective_radius"], st["loaded_radius"], st["effective_radius"]
    phi = np.linspace(-0.4, 0.4, 129)
    ds = tire.R * (phi[1] - phi[0])
    # modes n >= 2 only: n = 0, 1 belong to the rigid ring
    tmat = numpy_kernel(tire, omega, phi, 100) - numpy_kernel(tire, omega, phi, 1)
    mass = np.array([tire.m_b + m_a, tire.m_b + m_a, tire.I_b + m_a * r_ua**2])
    k = np.array([tire.k_bx, tire.k_bz, tire.k_bt])
    c = (
        2
        * np.array([tire.zeta_bx, tire.zeta_bz, tire.zeta_bt])
        * np.sqrt(k * np.array([tire.m_b, tire.m_b, tire.I_b]))
    )
    jac = st["jacobian"]
    k_eff = np.diag(k) - jac + np.diag(2 * c / dt + 4 * mass / dt**2)
    kn0 = np.full(len(phi), tire.k_tread_n * ds)
    kt = tire.k_tread_t * ds

    def forces(time_, q, u):
        theta = phi - omega * time_ - q[2]
        h = tire.h0 + y1 * np.cos(theta)
        x_tip = r_e * phi - q[0] - tire.R * q[2]
        u, f, _ = contact(tire, tmat, phi, u, r_l + q[1], x_tip, h, kn0, kt)
        ang = omega * time_ + q[2]
        a = m_a * r_ua * omega**2
        return u, f + np.array([a * math.sin(ang), -a * math.cos(ang), 0.0])

    q = np.array(st["q0"], dtype=float)
    v = np.zeros(3)
    u = np.zeros((len(phi), 3))
    u, f = forces(0.0, q, u)
    acc = (f - k * q - c * v) / mass
    fz = [k[1] * q[1] + c[1] * v[1]]
    for step in range(1, n_steps + 1):
        time_ = step * dt
        u, f = forces(time_, q, u)
        rhs = f - jac @ q + mass * (4 * q / dt**2 + 4 * v / dt + acc) + c * (2 * q / dt + v)
        q_new = np.linalg.solve(k_eff, rhs)
        v_new = (q_new - q) * 2 / dt - v
        acc = (q_new - q) * 4 / dt**2 - v * 4 / dt - acc
        q, v = q_new, v_new
        fz.append(k[1] * q[1] + c[1] * v[1])
    return np.array(fz)


def main() -> None:
    tire = tr.Tire.paper_205_55r16()
    m_a, y1 = 0.015, 0.2e-3
    kw = {"unbalance": tr.Unbalance(m_a), "runout": tr.Runout.harmonic(y1)}
    t0 = time.perf_counter()
    st = tr.static_state(tire, 4000.0, 120.0)
    t_setup = time.perf_counter() - t0
    t0 = time.perf_counter()
    sim = tr.simulate(tire, 120.0, start="static", **kw)
    t_total = time.perf_counter() - t0
    per_rev_core = sim.stepping_seconds / sim.revolutions
    per_step_core = sim.stepping_seconds / (sim.revolutions * sim.steps_per_rev)

    t0 = time.perf_counter()
    fz_peer = peer_revolution(tire, st, sim, m_a, y1)
    t_peer = time.perf_counter() - t0
    n = sim.steps_per_rev
    err = np.max(np.abs(fz_peer - sim.history_fz[: n + 1]))
    assert err < 1e-4, f"peer and core disagree by {err} N"

    print(
        f"one revolution at 120 km/h: {n} steps of dt = {sim.dt:.3e} s, "
        f"{sim.revolutions} revolutions to steady state"
    )
    print(f"spindle Fz over the first revolution: peer vs core max |diff| = {err:.2e} N")
    print(f"{'':28s} {'per step (us)':>14s} {'per revolution (ms)':>20s}")
    print(f"{'numpy peer':28s} {t_peer / n * 1e6:14.1f} {t_peer * 1e3:20.1f}")
    print(f"{'tirering core':28s} {per_step_core * 1e6:14.1f} {per_rev_core * 1e3:20.2f}")
    print(f"ratio (peer / core): {t_peer / per_rev_core:.1f}x")
    print(
        f"tirering simulate() wall time incl. setup: {t_total:.3f} s "
        f"(coupled static setup alone: {t_setup:.3f} s)"
    )


if __name__ == "__main__":
    main()
