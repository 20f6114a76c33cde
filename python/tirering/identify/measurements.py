"""Identification, the measurements room: reading and checking the measured harmonics
(SPEC §12) into the long table every estimator works on, and that table as arrays
(:class:`_Data`).

A row is one harmonic ``C = A e^{-i p}`` of one signal at one speed, direction and
mounting (SPEC §7: ``F = mean + A cos(k psi - p)``); a row without a phase is
magnitude-only data.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..errors import parameter_error
from ..machine import DIRECTIONS
from ..rolling import SIGNALS
from ..units import SPEED_KMH_MAX
from .noise import _scale_groups


def _frame(measurements: Any) -> pd.DataFrame:
    if isinstance(measurements, str | Path):
        path = Path(measurements)
        if not path.is_file():
            raise parameter_error("measurements", str(path), "an existing CSV file")
        try:
            return pd.read_csv(path)
        except (OSError, UnicodeDecodeError, pd.errors.ParserError, pd.errors.EmptyDataError) as e:
            raise parameter_error(
                "measurements", str(path), f"a readable CSV file with a header line ({e})"
            ) from None
    if isinstance(measurements, pd.DataFrame):
        return measurements.copy()
    if isinstance(measurements, Sequence | Mapping):
        return pd.DataFrame(measurements)
    raise parameter_error(
        "measurements", type(measurements).__name__, "a DataFrame, a list of dicts or a CSV path"
    )


def _wide_to_long(df: pd.DataFrame, orders: Sequence[int]) -> pd.DataFrame:
    """The wide table of ``speed_sweep`` (``{s}_h{k}_pp``, ``{s}_h{k}_phase``) as long rows."""
    if "case" in df.columns and df["case"].nunique() > 1:
        raise parameter_error(
            "case", sorted(df["case"].unique())[:3], "one case per identification (filter it)"
        )
    if "ok" in df.columns:
        df = df[df["ok"].astype(bool)]
    extra = [c for c in ("direction", "mounting_angle", "mounting_angle_deg") if c in df.columns]
    rows = []
    for s in SIGNALS:
        for k in orders:
            pp, ph = f"{s}_h{k}_pp", f"{s}_h{k}_phase"
            if pp not in df.columns:
                continue
            part = pd.DataFrame(
                {
                    "speed_kmh": df["speed_kmh"].to_numpy(),
                    "signal": s,
                    "order": k,
                    "peak_to_peak": df[pp].to_numpy(),
                    # a magnitude-only report has no phase column
                    "phase": df[ph].to_numpy() if ph in df.columns else np.nan,
                }
            )
            for c in extra:
                part[c] = df[c].to_numpy()
            rows.append(part)
    if not rows:
        raise parameter_error(
            "measurements", list(df.columns)[:6], f"fz_h{{k}}_pp columns for orders {orders}"
        )
    return pd.concat(rows, ignore_index=True)


def _numeric(df: pd.DataFrame, col: str, empty_ok: bool = False) -> np.ndarray:
    """A numeric column; ``empty_ok``: empty cells (NaN) are allowed (a phase not
    reported), infinities are not."""
    try:
        v = pd.to_numeric(df[col]).to_numpy(dtype=float)
    except (ValueError, TypeError):
        raise parameter_error(col, "non-numeric", "numbers") from None
    if empty_ok:
        v = np.where(np.isnan(v), 0.0, v)
        if not np.all(np.isfinite(v)):
            raise parameter_error(col, float(v[~np.isfinite(v)][0]), "finite numbers or empty")
        return np.asarray(pd.to_numeric(df[col]).to_numpy(dtype=float))
    if not np.all(np.isfinite(v)):
        bad = df[col][~np.isfinite(v)].iloc[0]
        raise parameter_error(col, bad, "finite numbers (no NaN)")
    return v


def _check_radians(rad: str, deg: str, values: np.ndarray) -> None:
    """SPEC §8: an angle column in rad with |value| > 2 pi is refused with a hint at the
    degree column (degrees are given explicitly, never guessed)."""
    big = np.abs(values) > 2 * np.pi
    if np.any(big):
        v = float(values[big][0])
        raise parameter_error(
            rad,
            v,
            f"|{rad}| <= 2 pi rad ({v:g} looks like degrees: name the column {deg})",
        )


def read_measurements(measurements: Any, orders: Sequence[int] = (1,)) -> pd.DataFrame:
    """Check and normalise measured harmonics into the long table used by
    :func:`identify`: ``speed_kmh``, ``signal``, ``order``, ``direction``,
    ``mounting_angle`` (rad), ``peak_to_peak`` (N), ``phase`` (rad, [0, 2 pi); NaN where
    the row has no phase: magnitude-only data, SPEC §12) and, when given,
    ``sd_peak_to_peak`` (N) and ``sd_phase`` (rad).

    Accepts a DataFrame, a list of dicts or a CSV path, in the long form or as the wide
    table :func:`tirering.speed_sweep` returns. Phases are in rad (``phase``,
    ``sd_phase``) or degrees (``phase_deg``, ``sd_phase_deg``), never both."""
    orders = tuple(orders)
    df = _frame(measurements)
    if "speed_kmh" not in df.columns:
        raise parameter_error("speed_kmh", "missing", "a speed_kmh column (km/h)")
    if "signal" not in df.columns and any(c.endswith("_h1_pp") for c in df.columns):
        df = _wide_to_long(df, orders)
    for col in ("signal", "order", "peak_to_peak"):
        if col not in df.columns:
            raise parameter_error(col, "missing", "columns speed_kmh, signal, order, peak_to_peak")
    for rad, deg in (
        ("phase", "phase_deg"),
        ("sd_phase", "sd_phase_deg"),
        ("mounting_angle", "mounting_angle_deg"),
    ):
        if rad in df.columns and deg in df.columns:
            raise parameter_error(rad, f"{rad} and {deg}", f"one of {rad} (rad) or {deg}")
        empty_ok = rad == "phase"
        if deg in df.columns:
            df[rad] = np.deg2rad(_numeric(df, deg, empty_ok))
        elif rad in df.columns:
            v = _numeric(df, rad, empty_ok)
            _check_radians(rad, deg, np.nan_to_num(v))
    if "phase" not in df.columns:  # magnitude-only data (SPEC §12)
        df["phase"] = np.nan
    if len(df) == 0:
        raise parameter_error("measurements", "empty", "at least one measured harmonic")
    out = pd.DataFrame({"speed_kmh": _numeric(df, "speed_kmh")})
    if np.any(out["speed_kmh"] <= 0) or np.any(out["speed_kmh"] > SPEED_KMH_MAX):
        bad = out["speed_kmh"][(out["speed_kmh"] <= 0) | (out["speed_kmh"] > SPEED_KMH_MAX)]
        raise parameter_error("speed_kmh", float(bad.iloc[0]), f"> 0 and <= {SPEED_KMH_MAX} km/h")
    sig = np.char.lower(np.char.strip(df["signal"].to_numpy().astype(str)))
    if not np.isin(sig, SIGNALS).all():
        raise parameter_error("signal", sig[~np.isin(sig, SIGNALS)][0], f"one of {SIGNALS}")
    out["signal"] = sig
    order = _numeric(df, "order")
    if np.any(order != np.round(order)) or not np.isin(order, orders).all():
        odd = order[~np.isin(order, orders)] if not np.isin(order, orders).all() else order
        raise parameter_error("order", float(odd[0]), f"one of the identified orders {orders}")
    out["order"] = order.astype(int)
    if "direction" in df.columns:
        d = np.char.lower(np.char.strip(df["direction"].to_numpy().astype(str)))
        if not np.isin(d, DIRECTIONS).all():
            raise parameter_error("direction", d[~np.isin(d, DIRECTIONS)][0], str(DIRECTIONS))
        out["direction"] = d
    else:
        out["direction"] = "forward"
    out["mounting_angle"] = (
        _numeric(df, "mounting_angle") if "mounting_angle" in df.columns else 0.0
    )
    pp = _numeric(df, "peak_to_peak")
    if np.any(pp < 0):
        raise parameter_error("peak_to_peak", float(pp[pp < 0][0]), ">= 0 N (2 x amplitude)")
    out["peak_to_peak"] = pp
    out["phase"] = np.mod(_numeric(df, "phase", empty_ok=True), 2 * np.pi)
    for col in ("sd_peak_to_peak", "sd_phase"):
        if col in df.columns:
            v = _numeric(df, col)
            if np.any(v <= 0):
                raise parameter_error(col, float(v[v <= 0][0]), "> 0 (a standard deviation)")
            out[col] = v
    return out


@dataclass
class _Data:
    """The measurement rows as arrays, and what every estimator shares."""

    speed: np.ndarray
    signal: np.ndarray
    order: np.ndarray
    direction: np.ndarray
    mount: np.ndarray
    meas: np.ndarray  # complex C (NaN phase: magnitude-only rows, |C| holds)
    mag: np.ndarray  # |C|
    has_phase: np.ndarray
    scale_groups: np.ndarray

    @classmethod
    def of(cls, m: pd.DataFrame) -> _Data:
        """The arrays of a table from :func:`read_measurements`."""
        meas_c = (m["peak_to_peak"].to_numpy() / 2.0) * np.exp(-1j * m["phase"].to_numpy())
        return cls(
            speed=m["speed_kmh"].to_numpy(),
            signal=m["signal"].to_numpy(),
            order=m["order"].to_numpy(),
            direction=m["direction"].to_numpy(),
            mount=m["mounting_angle"].to_numpy(),
            meas=meas_c,
            mag=m["peak_to_peak"].to_numpy() / 2.0,
            has_phase=np.isfinite(m["phase"].to_numpy()),
            scale_groups=_scale_groups(m),
        )


def _sd_columns(m: pd.DataFrame) -> tuple[np.ndarray | None, np.ndarray | None]:
    """The ``sd_peak_to_peak`` and ``sd_phase`` columns, None where absent."""
    sd_pp = m["sd_peak_to_peak"].to_numpy() if "sd_peak_to_peak" in m.columns else None
    sd_ph = m["sd_phase"].to_numpy() if "sd_phase" in m.columns else None
    return sd_pp, sd_ph
