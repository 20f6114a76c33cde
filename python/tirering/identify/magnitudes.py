"""Identification, the magnitudes room: the non-linear least-squares problem for rows
without a phase and for freed Tire fields (SPEC §12, "Magnitude-only data"), its
starts and the distinct local optima they reach.

One common angle per order is not observable from magnitudes: the largest source's
angle is fixed at 0 (the gauge); starts come from phase retrieval (alternating
projections) from random phases, and the noise level from the residuals.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd
from scipy.optimize import brentq, least_squares

from .calibrate import _Calib
from .design import _assemble, _modelled, _Order
from .linear import _wls
from .measurements import _Data
from .noise import _given_cov, _isotropic, _relative_sd


class _Nonlinear:
    """Least squares on magnitudes (rows without phase) and phasors (rows with one),
    with freed Tire fields: parameters ``q = [xi, w]``, ``xi`` the scaled Tire fields
    (:class:`_Calib`), ``w`` the source phasors' real and imaginary parts less, per
    order without any phase, the imaginary part of one reference source (the common
    angle the magnitudes cannot see)."""

    def __init__(
        self,
        calib: _Calib,
        data: _Data,
        orders: Sequence[int],
        names_k: Mapping[int, list[str]],
        known_z: Mapping[tuple[str, int], complex],
        m_ref: float,
        given: tuple[np.ndarray | None, np.ndarray | None] | None,
        floor: np.ndarray,
    ) -> None:
        self.calib, self.data, self.orders = calib, data, tuple(orders)
        self.names_k, self.known_z, self.m_ref = names_k, known_z, m_ref
        self.given, self.floor = given, floor
        self.n_rows = len(data.speed)
        self.mag_orders = {k for k in self.orders if not data.has_phase[data.order == k].any()}
        self.gauge: dict[int, int | None] = {k: None for k in self.orders}
        self.set_noise(1e-4)
        self._parts: dict[tuple[tuple[float, ...], float], list[_Order]] = {}

    # -- weights
    def set_noise(self, s2: float) -> None:
        """Whitening of every row for the relative noise variance ``s2`` (no sd
        columns) or from the sd columns (``given``), plus the model-error floor."""
        d, fl = self.data, self.floor
        self.s2 = s2
        ph = np.where(d.has_phase, np.angle(np.where(d.has_phase, d.meas, 1.0)) * -1.0, 0.0)
        if self.given is not None:
            sd_pp, sd_ph = self.given
            cov = _given_cov(2 * d.mag, ph, sd_pp, sd_ph)
            assert cov is not None
            if sd_pp is not None:
                var_m = (sd_pp / 2) ** 2
            else:
                assert sd_ph is not None
                var_m = (d.mag * sd_ph) ** 2
        else:
            shape = _relative_sd(d.scale_groups, d.mag) ** 2
            cov = _isotropic(np.sqrt(s2 * shape))
            var_m = s2 * shape
        cov = cov + _isotropic(fl) + 1e-30 * np.eye(2)
        self.lin = np.linalg.inv(np.linalg.cholesky(cov))
        self.wm = 1.0 / np.sqrt(var_m + fl**2 + 1e-30)

    # -- parameters
    def sizes(self) -> list[int]:
        return [2 * len(self.names_k[k]) - (self.gauge[k] is not None) for k in self.orders]

    def unpack(self, w: np.ndarray) -> list[np.ndarray]:
        xs, at = [], 0
        for k, n in zip(self.orders, self.sizes(), strict=True):
            g = self.gauge[k]
            part = w[at : at + n]
            at += n
            if g is not None:
                part = np.insert(part, 2 * g + 1, 0.0)
            xs.append(part)
        return xs

    def pack(self, xs: Sequence[np.ndarray]) -> np.ndarray:
        out = []
        for k, x in zip(self.orders, xs, strict=True):
            g = self.gauge[k]
            out.append(np.delete(x, 2 * g + 1) if g is not None else x)
        return np.concatenate(out) if out else np.zeros(0)

    def parts(self, xi: np.ndarray) -> list[_Order]:
        key = (tuple(float(v) for v in xi), self.m_ref)
        if key not in self._parts:
            model = self.calib.model(xi)
            model.prewarm(self.data.speed, self.m_ref)
            self._parts[key] = _assemble(
                model, self.data, self.orders, self.names_k, self.known_z, self.m_ref
            )
        return self._parts[key]

    # -- residuals
    def whiten(self, dc: np.ndarray, c: np.ndarray) -> np.ndarray:
        """Whitened residuals (or their derivatives ``dc`` at model values ``c``)."""
        d = self.data
        ph = d.has_phase
        re = np.stack([dc.real, dc.imag], -1)  # (..., n, 2)
        out_p = np.einsum("nij,...nj->...ni", self.lin[ph], re[..., ph, :])
        out_p = out_p.reshape(*dc.shape[:-1], -1)
        mod = np.abs(c[~ph])
        unit = np.where(mod > 0, np.conj(c[~ph]) / np.where(mod > 0, mod, 1.0), 1.0)
        out_m = (unit * dc[..., ~ph]).real * self.wm[~ph]
        return np.concatenate([out_p, out_m], -1)

    def raw(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Raw residuals (model - measured: the phasor, or the magnitude for rows
        without a phase) and the model harmonics."""
        nt = len(self.calib.names)
        c = _modelled(self.parts(q[:nt]), self.unpack(q[nt:]), self.n_rows)
        d = self.data
        dc = np.where(d.has_phase, c - np.nan_to_num(d.meas), 0.0)
        dm = np.abs(c) - d.mag
        return np.where(d.has_phase, dc, dm), c

    def residual(self, q: np.ndarray) -> np.ndarray:
        e, c = self.raw(q)
        d = self.data
        rp = np.stack([e[d.has_phase].real, e[d.has_phase].imag], -1)
        out_p = np.einsum("nij,nj->ni", self.lin[d.has_phase], rp).ravel()
        out_m = e[~d.has_phase].real * self.wm[~d.has_phase]
        return np.concatenate([out_p, out_m])

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        nt = len(self.calib.names)
        xi, xs = q[:nt], self.unpack(q[nt:])
        parts = self.parts(xi)
        c = _modelled(parts, xs, self.n_rows)
        cols = []
        for j in range(nt):
            xj = self.calib.step(xi, j)
            cj = _modelled(self.parts(xj), xs, self.n_rows)
            cols.append((cj - c) / (xj[j] - xi[j]))
        for p, k in zip(parts, self.orders, strict=True):
            g = self.gauge[k]
            for j in range(p.a.shape[1]):
                if g is not None and j == 2 * g + 1:
                    continue
                dc = np.zeros(self.n_rows, complex)
                dc[p.sel] = p.a[0::2, j] + 1j * p.a[1::2, j]
                cols.append(dc)
        if not cols:
            return np.zeros((len(self.residual(q)), 0))
        return self.whiten(np.stack(cols, 0), c).T

    def solve(self, q0: np.ndarray, free_theta: bool) -> tuple[np.ndarray, float]:
        """scipy.optimize.least_squares (trf) from ``q0``; the Tire fields held at
        their values in ``q0`` unless ``free_theta``."""
        nt = len(self.calib.names)
        if not free_theta:
            xi = q0[:nt]

            def f(w: np.ndarray) -> np.ndarray:
                return self.residual(np.concatenate([xi, w]))

            def jac(w: np.ndarray) -> np.ndarray:
                return self.jacobian(np.concatenate([xi, w]))[:, nt:]

            if len(q0) == nt:
                return q0, 0.5 * float(np.sum(f(q0[nt:]) ** 2))
            # Levenberg-Marquardt needs at least as many residuals as unknowns
            method = "lm" if len(f(q0[nt:])) >= len(q0) - nt else "trf"
            r = least_squares(f, q0[nt:], jac=jac, method=method, xtol=1e-12, ftol=1e-12)
            return np.concatenate([xi, r.x]), float(r.cost)
        lo = np.concatenate([self.calib.lower, np.full(len(q0) - nt, -np.inf)])
        hi = np.concatenate([self.calib.upper, np.full(len(q0) - nt, np.inf)])
        r = least_squares(
            self.residual,
            np.clip(q0, lo, hi),
            jac=self.jacobian,
            bounds=(lo, hi),
            method="trf",
            x_scale="jac",
            xtol=1e-10,
            ftol=1e-12,
        )
        return r.x, float(r.cost)

    # -- starts for the magnitude-only orders
    def phase_retrieval(self, xi: np.ndarray, rng: np.random.Generator) -> list[np.ndarray]:
        """Error reduction (alternating projections): random phases for the rows
        without one, the linear solution for those, the model's phases, repeated."""
        parts = self.parts(xi)
        d = self.data
        phase = np.where(
            d.has_phase, np.angle(np.nan_to_num(d.meas)), rng.uniform(0, 2 * np.pi, self.n_rows)
        )
        cov = np.linalg.inv(self.lin @ np.swapaxes(self.lin, -1, -2))
        xs: list[np.ndarray] = []
        for _ in range(40):
            target = np.where(d.has_phase, np.nan_to_num(d.meas), d.mag * np.exp(1j * phase))
            xs = []
            for p in parts:
                t = target[p.sel]
                y = np.stack([t.real, t.imag], -1).ravel() - p.y0
                xs.append(_wls(p.a, y[None], cov[p.sel][None])["x"][0])
            phase = np.angle(_modelled(parts, xs, self.n_rows))
        return xs

    def largest(self, parts: list[_Order], xs: Sequence[np.ndarray]) -> dict[int, int | None]:
        """Per magnitude-only order, the index of the source with the largest response
        over the measurements (the one whose angle is fixed at 0)."""
        out: dict[int, int | None] = {}
        for p, x, k in zip(parts, xs, self.orders, strict=True):
            if k not in self.mag_orders or not p.names:
                out[k] = None
                continue
            size = [
                float(np.linalg.norm(p.a[:, 2 * j : 2 * j + 2] @ x[2 * j : 2 * j + 2]))
                for j in range(len(p.names))
            ]
            out[k] = int(np.argmax(size))
        return out

    def regauge(
        self, xs: Sequence[np.ndarray], gauge: Mapping[int, int | None]
    ) -> list[np.ndarray]:
        """Turn each magnitude-only order's phasors so that its reference is real > 0
        (the magnitudes do not change)."""
        out = []
        for x, k in zip(xs, self.orders, strict=True):
            g = gauge[k]
            if g is None:
                out.append(np.array(x, float))
                continue
            z = x[0::2] + 1j * x[1::2]
            z = z * np.exp(-1j * np.angle(z[g]))
            y = np.empty_like(x)
            y[0::2], y[1::2] = z.real, z.imag
            y[2 * g + 1] = 0.0
            out.append(y)
        return out


def _excess_variance(nl: _Nonlinear, q: np.ndarray, s2: float) -> float:
    """The relative noise variance sigma^2 that makes the weighted residuals' sum of
    squares equal its degrees of freedom at ``q`` (Paule-Mandel, residuals held)."""
    e, _ = nl.raw(q)
    d = nl.data
    dof = len(nl.residual(q)) - nl.jacobian(q).shape[1]
    if dof <= 0:
        return s2
    shape = _relative_sd(d.scale_groups, d.mag) ** 2
    e2 = np.where(d.has_phase, np.abs(e) ** 2, e.real**2)
    fl = nl.floor**2

    def chi2(v: float) -> float:
        return float(np.sum(e2 / (v * shape + fl + 1e-300)))

    if chi2(0.0) <= dof:
        return 1e-12 * float(np.max(shape))
    hi = 1.0
    while chi2(hi) > dof:
        hi *= 10.0
    return float(brentq(lambda v: chi2(v) - dof, 0.0, hi, xtol=1e-14, rtol=1e-10))


def _starts_table(
    tried: list[tuple[float, list[np.ndarray]]],
    orders: Sequence[int],
    names_k: Mapping[int, list[str]],
    best: list[np.ndarray],
) -> pd.DataFrame:
    """One row per start: its cost, its distinct optimum (0 = the best; optima whose
    phasors agree to 1e-3 relative are one) and each source's amplitude and angle (rad,
    the largest source's angle fixed at 0)."""
    costs = np.array([c for c, _ in tried])
    order_idx = np.argsort(costs, kind="stable")
    reps: list[np.ndarray] = []
    optimum = np.zeros(len(tried), int)
    for i in order_idx:
        v = np.concatenate(tried[i][1])
        for r, ref in enumerate(reps):
            if np.linalg.norm(v - ref) <= 1e-3 * max(float(np.linalg.norm(ref)), 1e-300):
                optimum[i] = r
                break
        else:
            reps.append(v)
            optimum[i] = len(reps) - 1
    rows = []
    for i, (cost, xs) in enumerate(tried):
        row: dict[str, Any] = {"start": i, "cost": cost, "optimum": int(optimum[i])}
        for k, x in zip(orders, xs, strict=True):
            for j, name in enumerate(names_k[k]):
                row[f"amplitude {name} H{k}"] = math.hypot(x[2 * j], x[2 * j + 1])
                kk = 1 if name == "unbalance" else k
                row[f"angle {name} H{k}"] = math.atan2(x[2 * j + 1], x[2 * j]) / kk
        row["best"] = optimum[i] == 0
        rows.append(row)
    return pd.DataFrame(rows)
