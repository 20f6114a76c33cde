"""Identification, the result room: :class:`Identification` (the sources table, the
identifiability, the residuals) and what it answers: the phasors, a :class:`Case`,
the spread of a magnitude fit, a re-fit of other data on the same design, the
high-speed forecast with its propagated sd, and the text report.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from ..errors import parameter_error, require_real
from ..machine import DIRECTIONS
from ..nonuniformity import Runout, StiffnessVariation, Unbalance
from ..rolling import SIGNALS, Case
from ..tire import Tire
from ..units import speed_kmh
from .calibrate import _Calib
from .design import UNITS, _Model, _modelled, _Order, _response
from .linear import ConfoundedGroup, _linear_estimate
from .measurements import _Data
from .noise import _covariance_parts


@dataclass(frozen=True)
class Identification:
    """Result of :func:`identify`.

    ``sources``: one row per identified source and order with ``amplitude`` (kg for the
    unbalance mass, m for run-out, 1 for stiffness variation), ``angle`` (rad: material
    angle of the unbalance, or of order k's high point, in (-pi / k, pi / k]), their standard
    deviations, the phasor ``real``/``imag`` with ``sd_real``/``sd_imag`` and their
    correlation, ``identifiable``, ``unit`` and ``angle_fixed`` (magnitude-only data:
    the source whose angle is set to 0, since one common angle per order is not
    observable; its ``sd_imag`` is 0). Sources that are not identifiable keep the
    minimum-norm values of their confounded group (finite, flagged
    ``identifiable=False``): only the combination the data see is meaningful.

    ``identifiable`` is True when no singular value of the scaled design matrix (or of
    the scaled Jacobian, for magnitudes or a calibration) is below 1e-8 of the largest
    (module docstring); ``confounded`` lists the groups the data cannot separate
    (:class:`ConfoundedGroup`); ``condition_number`` is the ratio of the largest to the
    smallest singular value, worst order (inf when rank-deficient); ``singular_values``
    per order (key 0: of the joint scaled Jacobian of a magnitude fit or calibration).
    ``sd_source`` is ``"given"`` (sd columns plus ``model_error``), ``"residuals"``
    (relative noise ``noise_scale`` estimated from the residuals, plus ``model_error``)
    or ``"none"`` (no sd columns and no redundancy: the sd columns are 0).
    ``chi2``/``dof`` check the given sd; ``reference_mass`` is the unbalance mass held
    in the mass matrix of ``G``.

    ``magnitudes_only``: no row of some order had a phase (``fixed_angle`` names, per
    such order, the source whose angle is 0); ``starts``: one row per start of the
    magnitude fit (cost, whether it reached the best optimum, the amplitudes and angles
    it found; ``spread()`` summarises the distinct local optima). ``calibration``: the
    freed Tire fields (``calibrate=``) with start, value, rel_se, determined (rel_se <
    10 %), at_bound and confounded_with (|correlation| > 0.95), as SPEC §11; ``tire``:
    the tire with the calibrated values (the input tire when nothing was freed)."""

    sources: pd.DataFrame
    identifiable: bool
    confounded: list[ConfoundedGroup]
    condition_number: float
    singular_values: dict[int, np.ndarray]
    residuals: pd.DataFrame
    measurements: pd.DataFrame
    sd_source: str
    chi2: float
    dof: int
    noise_scale: float
    reference_mass: float
    model_error: float
    load: float
    orders: tuple[int, ...]
    tire: Tire
    magnitudes_only: bool = False
    fixed_angle: dict[int, str] = field(default_factory=dict)
    starts: pd.DataFrame | None = None
    calibration: pd.DataFrame | None = None
    _calib: _Calib | None = field(repr=False, default=None)
    _xi: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))
    _names: dict[int, list[str]] = field(repr=False, default_factory=dict)
    _x: dict[int, np.ndarray] = field(repr=False, default_factory=dict)
    _cov: np.ndarray = field(repr=False, default_factory=lambda: np.zeros((0, 0)))
    _null: np.ndarray = field(repr=False, default_factory=lambda: np.zeros((0, 0)))
    _model: _Model | None = field(repr=False, default=None)
    _known: dict[tuple[str, int], complex] = field(repr=False, default_factory=dict)
    _mounting: float = field(repr=False, default=0.0)
    _parts: list[_Order] = field(repr=False, default_factory=list)
    _scale_groups: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0, int))

    def phasor(self, source: str, order: int = 1) -> complex:
        """Identified (or known) phasor of a source at an order (0 when absent)."""
        names, x = self._names[order], self._x[order]
        z = self._known.get((source, order), 0j)
        if source in names:
            i = names.index(source)
            z += complex(x[2 * i], x[2 * i + 1])
        return z

    def case(self) -> Case:
        """The identified plus known sources as a :class:`Case` (for :func:`simulate`)."""
        n = max(self.orders) + 1
        series: dict[str, Any] = {}
        for src, cls in (
            ("runout", Runout),
            ("rim_runout", Runout),
            ("stiffness_variation", StiffnessVariation),
        ):
            c, s = [0.0] * n, [0.0] * n
            for k in self.orders:
                z = self.phasor(src, k)
                c[k], s[k] = z.real, z.imag
            if any(c) or any(s):
                series[src] = cls(tuple(c), tuple(s))
        zu = self.phasor("unbalance", 1) if 1 in self.orders else 0j
        unb = Unbalance(mass=abs(zu), angle=math.atan2(zu.imag, zu.real)) if zu else None
        assert self._model is not None
        return Case(
            unbalance=unb,
            counterbalance=self._model.counterbalance and unb is not None,
            runout=series.get("runout"),
            stiffness_variation=series.get("stiffness_variation"),
            rim_runout=series.get("rim_runout"),
            mounting_angle=self._mounting if "rim_runout" in series else 0.0,
        )

    def spread(self) -> pd.DataFrame | None:
        """The distinct local optima of the magnitude fit (one row each: cost, how many
        starts reached it, and each source's amplitude), best first; None for data with
        phases."""
        if self.starts is None:
            return None
        amp = [c for c in self.starts.columns if c.startswith(("amplitude ", "angle "))]
        g = self.starts.groupby("optimum")
        out = g[["cost", *amp]].first()
        out.insert(1, "starts", g.size())
        return out.sort_values("cost").reset_index()

    def refit(
        self,
        peak_to_peak: np.ndarray,
        phase: np.ndarray,
        sd_peak_to_peak: np.ndarray | None = None,
        sd_phase: np.ndarray | None = None,
    ) -> dict[str, np.ndarray]:
        """The linear estimate for other measured values on the same design matrix
        (same rows, tire, reference mass and model error): ``peak_to_peak`` and
        ``phase`` (rad) of shape (D, rows of ``measurements``), for D data sets at once
        (resampling and coverage studies). With ``sd_*`` (same shape) the covariance is
        given; without, it is estimated from each set's residuals as :func:`identify`
        does. Returns arrays ``real``, ``imag``, ``sd_real``, ``sd_imag`` of shape
        (D, rows of ``sources``) and ``noise_scale`` (D,). Phase data only, no
        calibration."""
        if self.magnitudes_only or self._calib is not None:
            raise parameter_error(
                "refit", "magnitude-only or calibrated", "an identification from phasors"
            )
        n = len(self.measurements)
        pp = np.atleast_2d(np.asarray(peak_to_peak, float))
        ph = np.atleast_2d(np.asarray(phase, float))
        if pp.shape[-1] != n or ph.shape != pp.shape:
            raise parameter_error("peak_to_peak", pp.shape, f"arrays of shape (D, {n})")
        sd_pp = None if sd_peak_to_peak is None else np.broadcast_to(sd_peak_to_peak, pp.shape)
        sd_ph = None if sd_phase is None else np.broadcast_to(sd_phase, pp.shape)
        meas = pp / 2 * np.exp(-1j * ph)
        given, shape, floor = _covariance_parts(
            meas, ph, sd_pp, sd_ph, self._scale_groups, self.model_error
        )
        y = []
        for p in self._parts:
            c = meas[:, p.sel]
            y.append(np.stack([c.real, c.imag], -1).reshape(len(pp), -1) - p.y0)
        sols, s2, _, _ = _linear_estimate(
            self._parts,
            y,
            None if given is None else [given[:, p.sel] for p in self._parts],
            [shape[:, p.sel] for p in self._parts],
            [floor[:, p.sel] for p in self._parts],
        )
        x = np.concatenate([s["x"] for s in sols], axis=1)
        var = np.concatenate([np.diagonal(s["cov"], axis1=1, axis2=2) for s in sols], axis=1)
        sd = np.sqrt(np.maximum(var, 0.0))
        return {
            "real": x[:, 0::2],
            "imag": x[:, 1::2],
            "sd_real": sd[:, 0::2],
            "sd_imag": sd[:, 1::2],
            "noise_scale": np.sqrt(s2) if given is None else np.ones(len(pp)),
        }

    def predict(
        self,
        speeds_kmh: Iterable[float],
        signals: Sequence[str] = ("fz", "fx"),
        direction: str = "forward",
        *,
        mounting_angle: float | None = None,
    ) -> pd.DataFrame:
        """Forecast of the harmonics at ``speeds_kmh`` from the identified and known
        sources (and the calibrated tire): columns speed_kmh, signal, order, direction,
        peak_to_peak (N, 2 A_k), phase (rad), sd_peak_to_peak and sd_phase (propagated
        from the covariance of the sources and calibrated fields, first order, plus the
        model error), and ``determined`` (False when the forecast depends on a
        combination the data could not see). ``mounting_angle`` (rad) defaults to the
        measurements' mounting when they hold one, else 0."""
        speeds = [speed_kmh(v, name="speeds_kmh") for v in speeds_kmh]
        if isinstance(signals, str):
            signals = (signals,)  # one signal given by name
        elif not isinstance(signals, Iterable):
            raise parameter_error("signals", signals, f"a sequence of signals among {SIGNALS}")
        signals = tuple(signals)
        for s in signals:
            if s not in SIGNALS:
                raise parameter_error("signals", s, f"among {SIGNALS}")
        if direction not in DIRECTIONS:
            raise parameter_error("direction", direction, str(DIRECTIONS))
        mount = (
            self._mounting
            if mounting_angle is None
            else require_real("mounting_angle", mounting_angle, "finite (rad)")
        )
        calib, xi = self._calib, self._xi
        model = calib.model(xi) if calib is not None else self._model
        assert model is not None
        nt = len(xi)
        shifted = [calib.step(xi, j) for j in range(nt)] if calib is not None else []
        models = [calib.model(s) for s in shifted] if calib is not None else []
        for mdl in [model, *models]:
            mdl.prewarm(speeds, self.reference_mass)
        offsets, at = {}, nt
        for k in self.orders:
            offsets[k] = at
            at += len(self._x[k])
        n_par = at
        rows = []
        for v in speeds:
            cols = model.columns(v, self.reference_mass)
            cols_t = [mdl.columns(v, self.reference_mass) for mdl in models]
            pred: dict[tuple[str, int], tuple[np.ndarray, np.ndarray, bool]] = {}
            for oi, k in enumerate(self.orders):
                names, x = self._names[k], self._x[k]
                for s in SIGNALS:
                    args = (s, oi, k, direction, mount, names, x, self._known)
                    y, a = _response(cols, *args)
                    full = np.zeros((2, n_par))
                    full[:, offsets[k] : offsets[k] + len(x)] = a
                    for j, cj in enumerate(cols_t):
                        yj, _ = _response(cj, *args)
                        full[:, j] = (yj - y) / (shifted[j][j] - xi[j])
                    det = True
                    if self._null.shape[1]:
                        seen = np.linalg.norm(full @ self._null)
                        det = bool(seen <= 1e-6 * max(float(np.linalg.norm(full)), 1e-300))
                    pred[(s, k)] = (y, full @ self._cov @ full.T, det)
            # the model-error scale: the largest force (or moment) harmonic at this speed
            top = {
                kind: max(float(np.hypot(*pred[(s, k)][0])) for s in sigs for k in self.orders)
                for kind, sigs in (("force", ("fz", "fx")), ("my", ("my",)))
            }
            for k in self.orders:
                for s in signals:
                    y, cy, det = pred[(s, k)]
                    scale = top["my" if s == "my" else "force"]
                    cy = cy + (self.model_error * scale) ** 2 * np.eye(2)
                    amp = float(np.hypot(*y))
                    if amp > 0:
                        gr = y / amp
                        gp = np.array([y[1], -y[0]]) / amp**2  # d(-arg C)
                        sd_a = math.sqrt(max(gr @ cy @ gr, 0.0))
                        sd_p = min(math.sqrt(max(gp @ cy @ gp, 0.0)), math.pi)
                    else:
                        sd_a, sd_p = math.sqrt(max(np.trace(cy) / 2, 0.0)), math.pi
                    rows.append(
                        {
                            "speed_kmh": v,
                            "signal": s,
                            "order": k,
                            "direction": direction,
                            "peak_to_peak": 2 * amp,
                            "phase": float(np.mod(-math.atan2(y[1], y[0]), 2 * math.pi)),
                            "sd_peak_to_peak": 2 * sd_a,
                            "sd_phase": sd_p,
                            "determined": det,
                        }
                    )
        return pd.DataFrame(rows)

    def report(self) -> str:
        """Text summary: sources, identifiability, confounded groups, noise, and for
        magnitude-only data the fixed angle and the local optima, for a calibration
        the identifiability table of the freed Tire fields."""
        lines = [
            f"identifiable: {self.identifiable}   condition number: {self.condition_number:.3g}",
            f"standard deviations: {self.sd_source}   chi2/dof: {self.chi2:.3g}/{self.dof}",
        ]
        for g in self.confounded:
            lines.append(f"confounded {g!r}")
        for k, src in self.fixed_angle.items():
            lines.append(
                f"magnitude-only H{k}: one common angle is not observable;"
                f" the angle of {src} (the largest source) is fixed at 0"
            )
        spread = self.spread()
        if spread is not None and self.starts is not None:
            lines.append(
                f"starts: {len(self.starts)}, distinct local optima: {len(spread)}"
                f" (best cost {spread.cost.iloc[0]:.4g}"
                + (f", next {spread.cost.iloc[1]:.4g}" if len(spread) > 1 else "")
                + ")"
            )
        cols = ["source", "order", "amplitude", "sd_amplitude", "angle_deg", "sd_angle_deg"]
        t = self.sources.assign(
            angle_deg=np.rad2deg(self.sources["angle"]),
            sd_angle_deg=np.rad2deg(self.sources["sd_angle"]),
        )
        lines.append(t[cols + ["unit", "identifiable"]].to_string(index=False))
        if self.calibration is not None:
            lines.append("calibrated Tire fields (relative standard error; determined < 10 %):")
            lines.append(self.calibration.to_string(index=False))
        return "\n".join(lines)


def _source_rows(
    orders: Sequence[int],
    names_k: Mapping[int, list[str]],
    xs: Mapping[int, np.ndarray],
    covs: Mapping[int, np.ndarray],
    flagged: Mapping[int, set[str]],
    gauge: Mapping[int, int | None],
) -> pd.DataFrame:
    """The ``sources`` table: per order and source its phasor, amplitude and angle
    with their sd (first order from the phasor's covariance) and flags."""
    rows = []
    for k in orders:
        names, x, cov_x = names_k[k], xs[k], covs[k]
        for i, src in enumerate(names):
            re, im = x[2 * i], x[2 * i + 1]
            c2 = cov_x[2 * i : 2 * i + 2, 2 * i : 2 * i + 2]
            amp = math.hypot(re, im)
            kk = 1 if src == "unbalance" else k
            per = 2 * math.pi / kk
            if amp > 0:
                ga = np.array([re, im]) / amp
                gt = np.array([-im, re]) / (amp**2 * kk)
                sd_a = math.sqrt(max(ga @ c2 @ ga, 0.0))
                sd_t = min(math.sqrt(max(gt @ c2 @ gt, 0.0)), per / 2)
            else:
                sd_a, sd_t = math.sqrt(max(np.trace(c2) / 2, 0.0)), per / 2
            sre, sim = math.sqrt(max(c2[0, 0], 0.0)), math.sqrt(max(c2[1, 1], 0.0))
            rows.append(
                {
                    "source": src,
                    "order": k,
                    "amplitude": amp,
                    "angle": math.atan2(im, re) / kk,
                    "sd_amplitude": sd_a,
                    "sd_angle": sd_t,
                    "real": re,
                    "imag": im,
                    "sd_real": sre,
                    "sd_imag": sim,
                    "corr_real_imag": float(c2[0, 1] / (sre * sim)) if sre * sim > 0 else 0.0,
                    "unit": UNITS[src],
                    "identifiable": src not in flagged.get(k, set()),
                    "angle_fixed": gauge.get(k) == i,
                }
            )
    return pd.DataFrame(rows, columns=_SOURCE_COLUMNS)


_SOURCE_COLUMNS = [
    "source",
    "order",
    "amplitude",
    "angle",
    "sd_amplitude",
    "sd_angle",
    "real",
    "imag",
    "sd_real",
    "sd_imag",
    "corr_real_imag",
    "unit",
    "identifiable",
    "angle_fixed",
]


def _residual_table(
    data: _Data, m: pd.DataFrame, parts: list[_Order], xs: Sequence[np.ndarray]
) -> pd.DataFrame:
    """The ``residuals`` table: per measurement row the model harmonic and the
    residual, by order."""
    fit = _modelled(parts, xs, len(m))
    res = np.where(data.has_phase, np.nan_to_num(data.meas) - fit, data.mag - np.abs(fit))
    return (
        pd.DataFrame(
            {
                "speed_kmh": m["speed_kmh"].to_numpy(),
                "signal": m["signal"].to_numpy(),
                "order": m["order"].to_numpy(),
                "direction": m["direction"].to_numpy(),
                "peak_to_peak": m["peak_to_peak"].to_numpy(),
                "phase": m["phase"].to_numpy(),
                "model_peak_to_peak": 2 * np.abs(fit),
                "model_phase": np.mod(-np.angle(fit), 2 * np.pi),
                # measured - model (the phasor; magnitude-only rows: the magnitude)
                "residual_real": res.real,
                "residual_imag": res.imag,
            }
        )
        .sort_values(["order"], kind="stable")
        .reset_index(drop=True)
    )
