"""Identification, the calibration room: rigid-ring Tire fields freed by
``calibrate=`` jointly with the sources (SPEC §12, "calibrating the dynamics from a
sweep"): which fields, the data they need, their bounded scaled parameters, and their
identifiability table (as SPEC §11's fit).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd

from .._fit import BOUND, CONFOUNDED, DETERMINED, ZERO_ALLOWED
from ..errors import parameter_error
from ..tire import Tire
from .design import _Model

#: Tire fields ``calibrate=`` may free: the rigid ring and its damping (SPEC §12).
CALIBRATABLE = ("m_b", "k_bx", "k_bz", "k_bt", "I_b", "zeta_bx", "zeta_bz", "zeta_bt")
#: Distinct speeds per signal the data must span for a calibration (SPEC §12).
CALIBRATE_MIN_SPEEDS = 4
#: Step of the forward differences in the scaled tire parameters.
_CAL_STEP = 1e-3


class _Calib:
    """Freed Tire fields <-> scaled vector xi, bounded as SPEC §11 (``_fit``): fields that
    must be > 0 as xi = ln(p / start) within +-ln(BOUND); zero-allowed fields (damping)
    as xi = p / scale within [0, BOUND max(p / scale, 1)]. One forward model per xi."""

    def __init__(self, model: _Model, names: Sequence[str]) -> None:
        self.start, self.names, self.base = model.tire, tuple(names), model
        log, scale, lo, hi = [], [], [], []
        for n in self.names:
            v = float(getattr(self.start, n))
            if n in ZERO_ALLOWED:
                sc = v if v > 0 else 1.0
                log.append(False)
                scale.append(sc)
                lo.append(0.0)
                hi.append(BOUND * max(v / sc, 1.0))
            else:
                log.append(True)
                scale.append(v)
                lo.append(-math.log(BOUND))
                hi.append(math.log(BOUND))
        self.log, self.scale = np.array(log, bool), np.array(scale)
        self.lower, self.upper = np.array(lo), np.array(hi)
        self._models: dict[tuple[float, ...], _Model] = {}

    def x0(self) -> np.ndarray:
        v = np.array([float(getattr(self.start, n)) for n in self.names])
        return np.where(self.log, 0.0, v / self.scale)

    def values(self, xi: np.ndarray) -> np.ndarray:
        return np.where(self.log, self.scale * np.exp(xi), self.scale * xi)

    def tire(self, xi: np.ndarray) -> Tire:
        return self.start.replace(**dict(zip(self.names, map(float, self.values(xi)), strict=True)))

    def model(self, xi: np.ndarray) -> _Model:
        key = tuple(float(v) for v in xi)
        if not self.names:
            return self.base
        if key not in self._models:
            self._models[key] = self.base.replace(self.tire(np.asarray(key)))
        return self._models[key]

    def step(self, xi: np.ndarray, j: int) -> np.ndarray:
        """xi moved by the forward-difference step in parameter j (backwards at the
        upper bound)."""
        out = np.array(xi, float)
        h = _CAL_STEP * (1.0 if self.log[j] else max(1.0, abs(xi[j])))
        out[j] = xi[j] + h if xi[j] + h <= self.upper[j] else xi[j] - h
        return out


def _check_calibrate(calibrate: Any, m: pd.DataFrame) -> tuple[str, ...]:
    """The freed field names of ``calibrate`` (None, a comma-separated string or a
    sequence), checked against :data:`CALIBRATABLE` and the speeds of the data."""
    if calibrate is None:
        return ()
    if isinstance(calibrate, str):
        calibrate = tuple(c.strip() for c in calibrate.split(",") if c.strip())
    names = tuple(calibrate)
    for n in names:
        if n not in CALIBRATABLE:
            raise parameter_error("calibrate", n, f"Tire fields among {CALIBRATABLE}")
    if len(set(names)) != len(names):
        raise parameter_error("calibrate", names, "each field once")
    if not names:
        return ()
    short = []
    for s in sorted(set(m["signal"])):
        v = sorted(set(m.loc[m["signal"] == s, "speed_kmh"]))
        if len(v) < CALIBRATE_MIN_SPEEDS:
            short.append(f"{s} at {len(v)} ({', '.join(f'{x:g}' for x in v)} km/h)")
    if short:
        raise parameter_error(
            "calibrate",
            ",".join(names),
            f"measurements at >= {CALIBRATE_MIN_SPEEDS} speeds per signal to free Tire fields;"
            f" missing speeds: {'; '.join(short)}",
        )
    return names


def _calibration_table(
    calib: _Calib,
    xi: np.ndarray,
    cov_t: np.ndarray,
    cov_q: np.ndarray,
    labels: list[tuple[int, str]],
    keep: np.ndarray,
    vn: np.ndarray,
    groups: list[list[str]],
    nt: int,
) -> pd.DataFrame:
    """SPEC §11's identifiability table of the freed Tire fields."""
    values = calib.values(xi)
    sd = np.sqrt(np.maximum(np.diag(cov_q), 0.0))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov_q / np.outer(sd, sd)
    in_null = np.abs(vn[:nt]).max(axis=1) > 1e-3 if vn.shape[1] else np.zeros(nt, bool)
    rows = []
    for j, name in enumerate(calib.names):
        if in_null[j]:
            rel = math.inf
        elif calib.log[j]:
            rel = float(sd[j])  # s.e. of ln p is the relative s.e.
        else:
            rel = float(sd[j] * calib.scale[j] / values[j]) if values[j] > 0 else math.inf
        partners = {
            f"{labels[m][1]}" + (f" (H{labels[m][0]})" if labels[m][0] else "")
            for m in range(len(labels))
            if m != j and np.isfinite(corr[j, m]) and abs(corr[j, m]) > CONFOUNDED
        }
        for g in groups:
            if name in g:
                partners |= {n for n in g if n != name}
        rows.append(
            {
                "parameter": name,
                "start": float(getattr(calib.start, name)),
                "value": float(values[j]),
                "rel_se": rel,
                "determined": bool(rel < DETERMINED),
                "at_bound": bool(xi[j] <= calib.lower[j] + 1e-9 or xi[j] >= calib.upper[j] - 1e-9),
                "confounded_with": ", ".join(sorted(partners)),
            }
        )
    return pd.DataFrame(rows)
