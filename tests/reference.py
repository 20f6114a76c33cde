"""Independent NumPy implementations of SPEC §3–4, written from the equations, for tests.

Nothing here calls the compiled core."""

from __future__ import annotations

import numpy as np

import tirering as tr


def modal(t: tr.Tire, n: np.ndarray, omega: float) -> tuple[np.ndarray, ...]:
    """m_n, g_n, c_n, k_n of SPEC §3."""
    n = np.asarray(n, dtype=float)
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
    return m, g, c, k


def ring_response(
    t: tr.Tire, omega: float, phi: np.ndarray, phi_k: np.ndarray, q: np.ndarray, n_max: int
) -> np.ndarray:
    """[u_b, v_b, beta] at angles ``phi`` for loads ``q[k] = (Q_u, Q_v, Q_beta)`` fixed at
    ``phi_k``, by the literal double sum of SPEC §3 eq. 5 (n = 1..n_max) plus the n = 0 term."""
    out = np.zeros((len(phi), 3))
    for n in range(1, n_max + 1):
        m, g, c, k = (float(x[0]) for x in modal(t, np.array([n]), omega))
        re = k - m * (n * omega) ** 2 - g * n * omega
        im = c * n * omega
        a = 1.0 / (np.pi * np.hypot(re, im))
        chi = np.arctan2(im, re)
        for pk, (qu, qv, qb) in zip(phi_k, q, strict=True):
            psi = n * (pk - phi) + chi
            p = qv + (1 - n**2) * qb
            v = a * (p * np.cos(psi) + n * qu * np.sin(psi))
            u = a * (-n * p * np.sin(psi) + n**2 * qu * np.cos(psi))
            out[:, 0] += u
            out[:, 1] += v
            out[:, 2] += (1 - n**2) * v / t.R
    for _qu, qv, qb in q:
        v0 = (qv + qb) / (2 * np.pi * t.k_v)
        out[:, 1] += v0
        out[:, 2] += v0 / t.R
    return out


def tread_forces(
    t: tr.Tire,
    phi: np.ndarray,
    u: np.ndarray,
    r_l: float,
    r_e: float,
    ds: float,
    moment: bool = True,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """u_s, v_s and generalised forces Q (N/m) of SPEC §4 at every node, as if all
    nodes were in contact; returns (u_s, v_s, Q, [F_n, F_t])."""
    ub, vb, beta = u[:, 0], u[:, 1], u[:, 2]
    eta = phi + beta
    us = r_l * np.cos(eta) + r_e * phi * np.sin(eta) - (t.R + ub) * np.cos(beta) - vb * np.sin(beta)
    vs = (
        -r_l * np.sin(eta) + r_e * phi * np.cos(eta) + (t.R + ub) * np.sin(beta) - vb * np.cos(beta)
    )
    fn = t.k_tread_n * ds * (us - t.h0)
    ft = t.k_tread_t * ds * vs
    fu = fn * np.cos(beta) - ft * np.sin(beta)
    fv = fn * np.sin(beta) + ft * np.cos(beta)
    mm = us * ft - vs * fn if moment else np.zeros_like(fn)
    q = np.stack([fu / t.R, fv / t.R, mm / t.R**2], axis=1)
    return us, vs, q, np.stack([fn, ft], axis=1)
