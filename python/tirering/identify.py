"""From measured force harmonics to non-uniformity sources, and on to a high-speed
uniformity forecast (SPEC §12).

The fast (linearised) solver is linear in every source phasor once the mass matrix is
fixed, so a measured harmonic ``C = A e^{-i p}`` (SPEC §7: ``F = mean + A cos(k psi - p)``)
is ``C = sum_j G_j z_j`` with

- ``z = Y_k e^{i k theta_k}`` for tread run-out (m), rim run-out (m, its contribution
  turned by the mounting angle: ``z_rim e^{-i k theta_m}``) and stiffness variation
  ``e_k`` (1), each at order k;
- ``z = m_a e^{i theta_a}`` for the unbalance (kg), order 1 only.

Each ``G_j`` is taken from the fast solver by superposition as a real 2x2 block (two
real unit sources per complex unknown; the map is not assumed complex-analytic).
Reverse-direction runs use the mirror rule of SPEC §10: a reverse run is a forward run
of the mirrored tire (every angle -> -theta, so ``z -> conj(z)``) with Fx and My of
flipped sign. The weighted real least-squares problem on ``[Re z, Im z]`` is solved per
order with a 2x2 covariance per measured harmonic (amplitude and phase errors
propagated to ``(Re C, Im C)``).

Scaling for the rank test: every equation pair is whitened by its covariance (the
given ``sd_*`` or the estimated relative noise, plus the model-error floor) and
every column of the whitened design matrix is scaled to unit Euclidean norm, so the
test does not depend on the units of the sources (m, kg, 1). A singular value below
``1e-8`` of the largest marks a direction the data cannot see; the sources with weight
in those directions are reported as confounded and not identifiable.

Noise: the given ``sd_*`` columns, or a relative noise level estimated from the
residuals; either way plus a floor for the fast solver's own error against time
stepping (``model_error``; docs/identify.md gives the measured deviations and the
coverage of the reported sd).

Rows without a phase are fitted on their magnitudes by non-linear least squares (one
common angle per order unobservable: the largest source's angle is fixed at 0; several
starts), and ``calibrate=`` frees rigid-ring Tire fields jointly with the sources
(SPEC §12, "Magnitude-only data; calibrating the dynamics from a sweep").
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from scipy.optimize import brentq, least_squares

from ._fit import BOUND, CONFOUNDED, DETERMINED, ZERO_ALLOWED
from .errors import parameter_error, require_int, require_real
from .nonuniformity import Runout, StiffnessVariation, Unbalance
from .rolling import Case, steady_harmonics
from .tire import Tire
from .units import HARMONICS, SPEED_KMH_MAX, UNBALANCE_MASS_MAX, speed_kmh

#: Sources that can be identified, with their unit and the orders they act at.
SOURCES = ("unbalance", "runout", "rim_runout", "stiffness_variation")
UNITS = {"unbalance": "kg", "runout": "m", "rim_runout": "m", "stiffness_variation": "1"}
#: Default model error of the fast solver against time stepping, as a fraction of the
#: largest harmonic force at the speed (docs/identify.md).
MODEL_ERROR = 0.003
#: Sources identified by default.
DEFAULT_UNKNOWN = ("unbalance", "runout", "stiffness_variation")
SIGNALS = ("fz", "fx", "my")
DIRECTIONS = ("forward", "reverse")
#: Relative singular-value threshold of the rank test (SPEC §12).
RANK_TOL = 1e-8
#: Flip of the reported sign per signal in a reverse run (SPEC §10 mirror rule).
_MIRROR_SIGN = {"fz": 1.0, "fx": -1.0, "my": -1.0}
# Unit-source sizes used for superposition (the fast solver is exactly linear in them;
# small enough to pass every magnitude check at any order).
_UNIT = {"runout": 1e-5, "stiffness_variation": 1e-3, "unbalance": 1e-6}


class ConfoundedGroup(tuple[str, ...]):
    """Names of sources the data cannot separate at one order: a tuple of source
    names (so ``"runout" in group`` works) with the harmonic ``.order``."""

    order: int

    def __new__(cls, names: Iterable[str], order: int = 1) -> ConfoundedGroup:
        self = super().__new__(cls, tuple(names))
        self.order = int(order)
        return self

    def __repr__(self) -> str:
        return f"H{self.order}: " + " ~ ".join(self)


# ---------------------------------------------------------------- measurements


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


def _scale_groups(m: pd.DataFrame) -> np.ndarray:
    """Per row, the index of its model-error group: the same kind (forces fz/fx, or the
    moment my) at the same speed, direction and mounting, all orders together."""
    keys = pd.MultiIndex.from_arrays(
        [
            m["speed_kmh"].to_numpy(),
            m["direction"].to_numpy(),
            m["mounting_angle"].to_numpy(),
            m["signal"].to_numpy() == "my",
        ]
    )
    return np.asarray(pd.factorize(keys)[0])


def _force_scale(groups: np.ndarray, mag: np.ndarray) -> np.ndarray:
    """Per row (last axis), the largest measured harmonic magnitude of its group
    (:func:`_scale_groups`): the scale of the fast solver's model error (its
    second-order terms couple the orders). ``mag`` may have leading (draw) axes."""
    out = np.zeros_like(mag)
    for g in np.unique(groups):
        sel = groups == g
        out[..., sel] = mag[..., sel].max(axis=-1, keepdims=True)
    return out


def _rotated(phase: np.ndarray, along: np.ndarray, across: np.ndarray) -> np.ndarray:
    """2x2 covariances of (Re C, Im C) with sd ``along`` C and ``across`` it, for
    ``C = A e^{-i p}`` (arrays of any leading shape)."""
    c, s = np.cos(-phase), np.sin(-phase)
    rot = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)
    diag = np.zeros((*phase.shape, 2, 2))
    diag[..., 0, 0] = along**2
    diag[..., 1, 1] = across**2
    return np.asarray(rot @ diag @ np.swapaxes(rot, -1, -2))


def _given_cov(
    pp: np.ndarray, phase: np.ndarray, sd_pp: np.ndarray | None, sd_phase: np.ndarray | None
) -> np.ndarray | None:
    """2x2 covariance of (Re C, Im C) per row from the sd columns, or None.

    ``C = A e^{-i p}`` so ``dC = e^{-i p} (dA - i A dp)``: the amplitude error lies
    along C, the phase error across it. With only ``sd_peak_to_peak`` the error is
    taken as isotropic (A sd_phase = sd_A); with only ``sd_phase``, sd_A = A sd_phase."""
    if sd_pp is None and sd_phase is None:
        return None
    amp = pp / 2.0
    sa = sd_pp / 2.0 if sd_pp is not None else None
    st = amp * sd_phase if sd_phase is not None else None
    sa = st if sa is None else sa
    st = sa if st is None else st
    assert sa is not None and st is not None
    # a phase error of a vanishing harmonic is meaningless: keep the across-error at
    # least 1e-6 of the along-error so the covariance stays invertible
    st = np.maximum(st, 1e-6 * sa)
    sa = np.maximum(sa, 1e-6 * st)
    return _rotated(phase, sa, st)


def _isotropic(sd: np.ndarray) -> np.ndarray:
    """2x2 covariances sd^2 I (arrays of any leading shape)."""
    return np.asarray(sd[..., None, None] ** 2 * np.eye(2))


def _sd_columns(m: pd.DataFrame) -> tuple[np.ndarray | None, np.ndarray | None]:
    sd_pp = m["sd_peak_to_peak"].to_numpy() if "sd_peak_to_peak" in m.columns else None
    sd_ph = m["sd_phase"].to_numpy() if "sd_phase" in m.columns else None
    return sd_pp, sd_ph


# ---------------------------------------------------------------- design matrix


def _phasors(h: Any, orders: Sequence[int]) -> dict[str, np.ndarray]:
    """Complex harmonics C_k = A_k e^{-i p_k} per signal at the given orders."""
    out = {}
    for s in SIGNALS:
        _, amp, ph = h._harm[s]
        idx = np.asarray(orders) - 1
        out[s] = np.asarray(amp)[idx] * np.exp(-1j * np.asarray(ph)[idx])
    return out


class _Model:
    """Forward unit responses of the fast solver, per speed, with the mass matrix
    holding the reference unbalance mass ``m_ref``."""

    def __init__(
        self,
        tire: Tire,
        load: float,
        orders: Sequence[int],
        drum_radius: float | None,
        counterbalance: bool,
        sources: Iterable[str] = SOURCES,
    ) -> None:
        self.tire, self.load, self.orders = tire, float(load), tuple(orders)
        self.drum_radius, self.counterbalance = drum_radius, counterbalance
        self.n_harmonics = max(self.orders)
        # the run-out and stiffness unit responses are computed only where needed
        self.sources = frozenset(sources)
        self._cache: dict[tuple[float, float], dict[str, np.ndarray]] = {}

    def replace(self, tire: Tire) -> _Model:
        """The same machine and sources on another tire (a calibration step)."""
        return _Model(
            tire, self.load, self.orders, self.drum_radius, self.counterbalance, self.sources
        )

    def _call(self, speed: float, case: Case) -> dict[str, np.ndarray]:
        h = steady_harmonics(
            self.tire,
            speed,
            self.load,
            unbalance=case.unbalance,
            counterbalance=case.counterbalance,
            runout=case.runout,
            stiffness_variation=case.stiffness_variation,
            n_harmonics=self.n_harmonics,
            drum_radius=self.drum_radius,
        )
        return _phasors(h, self.orders)

    def columns(self, speed: float, m_ref: float) -> dict[str, np.ndarray]:
        """Per source, an array (signal, order, 2) of complex responses to the unit
        real (``[..., 0]``) and imaginary (``[..., 1]``) part of its phasor."""
        key = (float(speed), float(m_ref))
        if key in self._cache:
            return self._cache[key]
        m_u = _UNIT["unbalance"]
        mass = m_ref if m_ref > 0 else m_u
        cb = self.counterbalance

        def unb(angle: float) -> Unbalance:
            return Unbalance(mass=mass, angle=angle)

        base = self._call(speed, Case(unbalance=unb(0.0), counterbalance=cb))
        base_i = self._call(speed, Case(unbalance=unb(math.pi / 2), counterbalance=cb))
        n = self.n_harmonics + 1
        ones = tuple(1.0 if k in self.orders else 0.0 for k in range(n))
        zeros = (0.0,) * n
        cols: dict[str, np.ndarray] = {}
        zero = np.zeros((len(SIGNALS), len(self.orders), 2), complex)
        for name in ("runout", "stiffness_variation"):
            if name not in self.sources and not (name == "runout" and "rim_runout" in self.sources):
                cols[name] = zero
                continue
            amp = _UNIT[name]
            parts = []
            for c, s in ((ones, zeros), (zeros, ones)):
                cs = (tuple(amp * v for v in c), tuple(amp * v for v in s))
                case = (
                    Case(unbalance=unb(0.0), counterbalance=cb, runout=Runout(*cs))
                    if name == "runout"
                    else Case(
                        unbalance=unb(0.0),
                        counterbalance=cb,
                        stiffness_variation=StiffnessVariation(*cs),
                    )
                )
                r = self._call(speed, case)
                parts.append({sg: (r[sg] - base[sg]) / amp for sg in SIGNALS})
            cols[name] = np.stack([np.stack([parts[0][sg], parts[1][sg]], -1) for sg in SIGNALS], 0)
        order1 = np.asarray([1.0 if k == 1 else 0.0 for k in self.orders])
        cols["unbalance"] = np.stack(
            [
                np.stack([base[sg] / mass * order1, base_i[sg] / mass * order1], -1)
                for sg in SIGNALS
            ],
            0,
        )
        cols["rim_runout"] = cols["runout"]
        self._cache[key] = cols
        return cols

    def prewarm(self, speeds: Iterable[float], m_ref: float) -> None:
        """Build the per-speed linear models and unit responses in parallel threads (the
        binding releases the GIL while it builds)."""
        todo = sorted({float(v) for v in speeds} - {v for v, m in self._cache if m == m_ref})
        if len(todo) < 2:
            return
        workers = min(len(todo), os.cpu_count() or 1)
        with ThreadPoolExecutor(max_workers=workers) as ex:
            list(ex.map(lambda v: self.columns(v, m_ref), todo))


def _block(
    cols: dict[str, np.ndarray],
    source: str,
    signal: str,
    order_index: int,
    order: int,
    direction: str,
    mounting: float,
) -> np.ndarray:
    """Real 2x2 block: (Re C, Im C) of one measured harmonic per (Re z, Im z)."""
    g = cols[source][SIGNALS.index(signal), order_index]  # complex (2,)
    b = np.array([[g[0].real, g[1].real], [g[0].imag, g[1].imag]])
    if source == "rim_runout":
        # assembly phasor gets z_rim e^{-i k theta_m}
        a = -order * mounting
        b = b @ np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    if direction == "reverse":
        b = _MIRROR_SIGN[signal] * b @ np.diag([1.0, -1.0])
    return b


# ---------------------------------------------------------------- known sources


def _known_phasors(
    known: Any, orders: Sequence[int]
) -> tuple[dict[tuple[str, int], complex], bool]:
    """Known sources as phasors per (source, order), and the counterbalance flag."""
    items: list[Any]
    if known is None:
        items = []
    elif isinstance(known, Mapping):
        items = [Case(**known)]
    elif isinstance(known, Case | Runout | StiffnessVariation | Unbalance):
        items = [known]
    elif isinstance(known, Sequence):
        items = list(known)
    else:
        raise parameter_error(
            "known", type(known).__name__, "a Case, Runout, StiffnessVariation, Unbalance or list"
        )
    z: dict[tuple[str, int], complex] = {}
    counterbalance = False

    def add(src: str, k: int, v: complex) -> None:
        z[(src, k)] = z.get((src, k), 0j) + v

    def fourier(src: str, f: Any) -> None:
        for k in orders:
            if k < len(f.cos):
                add(src, k, complex(f.cos[k], f.sin[k]))

    def unbalance(u: Unbalance) -> None:
        if u.radius is not None:  # G holds the unbalance at the run's nominal R_e
            raise parameter_error(
                "known.unbalance.radius", u.radius, "None (at the nominal rolling radius)"
            )
        add("unbalance", 1, u.mass * complex(math.cos(u.angle), math.sin(u.angle)))

    for it in items:
        if isinstance(it, Unbalance):
            unbalance(it)
        elif isinstance(it, StiffnessVariation):
            fourier("stiffness_variation", it)
        elif isinstance(it, Runout):
            fourier("runout", it)
        elif isinstance(it, Case):
            if it.unbalance is not None:
                unbalance(it.unbalance)
            counterbalance = counterbalance or it.counterbalance
            if it.runout is not None:
                fourier("runout", it.runout)
            if it.stiffness_variation is not None:
                fourier("stiffness_variation", it.stiffness_variation)
            if it.rim_runout is not None:
                if it.mounting_angle != 0.0:
                    raise parameter_error(
                        "known.mounting_angle",
                        it.mounting_angle,
                        "0 (the mounting comes from the measurements' mounting_angle column)",
                    )
                fourier("rim_runout", it.rim_runout)
        else:
            raise parameter_error("known", type(it).__name__, "Case, Runout, ... objects")
    return z, counterbalance


# ---------------------------------------------------------------- the estimators


def _wls(a: np.ndarray, y: np.ndarray, cov: np.ndarray) -> dict[str, np.ndarray]:
    """Weighted real least squares of one order for D data sets at once.

    ``a`` (2n, p): the design; ``y`` (D, 2n): the data; ``cov`` (D, n, 2, 2): each
    measured harmonic's covariance. Each equation pair is whitened by its covariance,
    each column of the whitened design scaled to unit norm, and the rank decided on the
    singular values (RANK_TOL). Returns per data set the solution ``x`` (D, p), its
    covariance ``cov`` (D, p, p), the whitened residual sum of squares ``rss`` (D,),
    ``rank`` (D,), the singular values ``sv`` (D, p), the scaled right singular vectors
    ``v`` (D, p, p) with ``keep`` (D, p) and the column scaling ``d`` (D, p)."""
    n_eq, p = a.shape
    n, n_draws = n_eq // 2, y.shape[0]
    linv = np.linalg.inv(np.linalg.cholesky(cov))  # (D, n, 2, 2)
    aw = np.einsum("dnij,njp->dnip", linv, a.reshape(n, 2, p)).reshape(n_draws, n_eq, p)
    yw = np.einsum("dnij,dnj->dni", linv, y.reshape(n_draws, n, 2)).reshape(n_draws, n_eq)
    if p == 0:
        z = np.zeros((n_draws, 0))
        return {
            "x": z,
            "cov": np.zeros((n_draws, 0, 0)),
            "rss": np.sum(yw**2, axis=1),
            "rank": np.zeros(n_draws, int),
            "sv": z,
            "v": np.zeros((n_draws, 0, 0)),
            "keep": np.zeros((n_draws, 0), bool),
            "d": z,
        }
    norms = np.linalg.norm(aw, axis=1)
    d = np.where(norms > 0, 1.0 / np.where(norms > 0, norms, 1.0), 1.0)
    u, sv, vt = np.linalg.svd(aw * d[:, None, :], full_matrices=True)
    q = min(n_eq, p)
    s_full = np.zeros((n_draws, p))
    s_full[:, :q] = sv
    smax = s_full.max(axis=1, keepdims=True)
    keep = (s_full > RANK_TOL * smax) & (smax > 0)
    inv = np.where(keep, 1.0 / np.where(keep, s_full, 1.0), 0.0)
    v = np.swapaxes(vt, -1, -2)
    uty = np.zeros((n_draws, p))
    uty[:, :q] = np.einsum("dmq,dm->dq", u[:, :, :q], yw)
    x = d * np.einsum("dpq,dq->dp", v, inv * uty)
    dv = d[:, :, None] * v
    cov_x = np.einsum("dpq,dq,drq->dpr", dv, inv**2, dv)
    resid_w = yw - np.einsum("dmp,dp->dm", aw, x)
    return {
        "x": x,
        "cov": cov_x,
        "rss": np.sum(resid_w**2, axis=1),
        "rank": keep.sum(axis=1),
        "sv": s_full,
        "v": v,
        "keep": keep,
        "d": d,
    }


@dataclass
class _Order:
    """The linear problem of one order: the measurement rows ``sel``, the design ``a``
    (2n, 2p) for the source names ``names`` and the known sources' response ``y0``."""

    order: int
    sel: np.ndarray
    names: list[str]
    a: np.ndarray
    y0: np.ndarray


def _noise_variance(
    parts: list[_Order],
    y: list[np.ndarray],
    shape: list[np.ndarray],
    floor: list[np.ndarray],
    dof: np.ndarray,
) -> np.ndarray:
    """The measurement-noise variance sigma^2 (D,) when no sd columns are given: each
    harmonic's covariance is ``sigma^2 shape + floor`` (relative noise plus the model
    error), sigma^2 >= 0 chosen so that the weighted residual sum of squares of the
    re-solved problem equals its degrees of freedom (the Paule-Mandel estimator of an
    excess variance; chi2 falls monotonically with sigma^2). Without a model-error
    floor this is RSS / dof in the shape's weights."""

    def chi2(s2: np.ndarray) -> np.ndarray:
        tot = np.zeros_like(s2)
        for part, yk, sh, fl in zip(parts, y, shape, floor, strict=True):
            tot += _wls(part.a, yk, s2[:, None, None, None] * sh + fl)["rss"]
        return tot

    n_draws = y[0].shape[0]
    one = np.ones(n_draws)
    hi = chi2(one) / np.maximum(dof, 1)  # chi2(hi) <= dof: the floor only lowers it
    has_floor = any(np.any(f != 0) for f in floor)
    if not has_floor:
        return np.where(dof > 0, hi, 0.0)
    low = chi2(np.zeros(n_draws)) <= dof  # the model error alone explains the residuals
    lo_t, hi_t = np.zeros(n_draws), np.ones(n_draws)
    for _ in range(48):  # bisection on sigma^2 / hi in [0, 1]
        mid = 0.5 * (lo_t + hi_t)
        above = chi2(mid * hi) > dof
        lo_t = np.where(above, mid, lo_t)
        hi_t = np.where(above, hi_t, mid)
    return np.where(low | (dof <= 0), 0.0, 0.5 * (lo_t + hi_t) * hi)


def _linear_estimate(
    parts: list[_Order],
    y: list[np.ndarray],
    given: list[np.ndarray] | None,
    shape: list[np.ndarray],
    floor: list[np.ndarray],
) -> tuple[list[dict[str, np.ndarray]], np.ndarray, np.ndarray, np.ndarray]:
    """Per order the weighted solution for D data sets (``y[k]`` (D, 2n_k)), with each
    harmonic's covariance ``given + floor`` (sd columns) or ``sigma^2 shape + floor``
    (sigma from the residuals, :func:`_noise_variance`). Returns the per-order solutions
    (covariances final), sigma^2 (D,), chi2 (D,) and dof (D,)."""
    n_draws = y[0].shape[0] if y else 1
    if given is not None:
        sols = [_wls(p.a, yk, g + f) for p, yk, g, f in zip(parts, y, given, floor, strict=True)]
        s2 = np.ones(n_draws)
    else:
        first = [_wls(p.a, yk, sh + f) for p, yk, sh, f in zip(parts, y, shape, floor, strict=True)]
        dof = sum(2 * len(p.sel) - s["rank"] for p, s in zip(parts, first, strict=True))
        s2 = _noise_variance(parts, y, shape, floor, np.asarray(dof))
        no_noise = s2 == 0
        # sigma = 0 with no floor: keep the shape's weights for the estimate
        eff = np.where(no_noise, 1.0, s2) if not any(np.any(f) for f in floor) else s2
        sols = [
            _wls(p.a, yk, eff[:, None, None, None] * sh + f)
            for p, yk, sh, f in zip(parts, y, shape, floor, strict=True)
        ]
        if not any(np.any(f) for f in floor):
            for s_ in sols:
                s_["cov"] = s_["cov"] * np.where(no_noise, 0.0, 1.0)[:, None, None]
    dof = sum(2 * len(p.sel) - s["rank"] for p, s in zip(parts, sols, strict=True))
    chi2 = sum(s["rss"] for s in sols)
    return sols, s2, np.asarray(chi2, float), np.asarray(dof)


def _null_groups(names: list[str], null_scaled: np.ndarray, order: int) -> list[ConfoundedGroup]:
    """Connected groups of sources coupled through the null space (basis-independent:
    from the projector onto it)."""
    if null_scaled.shape[1] == 0:
        return []
    proj = null_scaled @ null_scaled.T
    m = len(names)
    w = np.array(
        [
            [np.linalg.norm(proj[2 * i : 2 * i + 2, 2 * j : 2 * j + 2]) for j in range(m)]
            for i in range(m)
        ]
    )
    tol = 1e-6
    involved = [i for i in range(m) if w[i, i] > tol]
    parent = {i: i for i in involved}

    def find(i: int) -> int:
        while parent[i] != i:
            i = parent[i]
        return i

    for i in involved:
        for j in involved:
            if i < j and w[i, j] > tol:
                parent[find(j)] = find(i)
    groups: dict[int, list[str]] = {}
    for i in involved:
        groups.setdefault(find(i), []).append(names[i])
    return [ConfoundedGroup(g, order) for g in groups.values()]


# ---------------------------------------------------------------- calibration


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


# ---------------------------------------------------------------- the problem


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


def _assemble(
    model: _Model,
    data: _Data,
    orders: Sequence[int],
    names_k: Mapping[int, list[str]],
    known_z: Mapping[tuple[str, int], complex],
    m_ref: float,
) -> list[_Order]:
    """The linear problem of each order on ``model``'s tire."""
    parts = []
    for oi, k in enumerate(orders):
        sel = np.flatnonzero(data.order == k)
        names = names_k[k]
        a = np.zeros((2 * len(sel), 2 * len(names)))
        y0 = np.zeros(2 * len(sel))
        for r, i in enumerate(sel):
            cols = model.columns(float(data.speed[i]), m_ref)
            args = (str(data.signal[i]), oi, k, str(data.direction[i]), float(data.mount[i]))
            for (src, kk), z in known_z.items():
                if kk == k:
                    y0[2 * r : 2 * r + 2] += _block(cols, src, *args) @ [z.real, z.imag]
            for j, src in enumerate(names):
                a[2 * r : 2 * r + 2, 2 * j : 2 * j + 2] = _block(cols, src, *args)
        parts.append(_Order(k, sel, names, a, y0))
    return parts


def _modelled(parts: list[_Order], xs: Sequence[np.ndarray], n_rows: int) -> np.ndarray:
    """Complex model harmonics of every measurement row."""
    c = np.zeros(n_rows, complex)
    for p, x in zip(parts, xs, strict=True):
        f = p.a @ x + p.y0
        c[p.sel] = f[0::2] + 1j * f[1::2]
    return c


def _unknowns(unknown: Sequence[str], order: int, separate_rim: bool, known_keys: set) -> list[str]:
    names = []
    for u in unknown:
        if u == "unbalance" and order != 1:
            continue
        if (u, order) in known_keys:
            continue
        names.append(u)
    if separate_rim and "runout" in names and "rim_runout" not in names:
        if ("rim_runout", order) not in known_keys:
            names.append("rim_runout")
    return names


def _unbalance_mass(
    names_k: Mapping[int, list[str]], xs: Mapping[int, np.ndarray], known: complex
) -> float | None:
    """The estimated plus known unbalance mass, or None when it is not estimated."""
    if 1 not in names_k or "unbalance" not in names_k[1]:
        return None
    i = names_k[1].index("unbalance")
    x1 = xs[1]
    # a confounded group's minimum-norm value may be large: stay within the core's limit
    return min(abs(complex(x1[2 * i], x1[2 * i + 1]) + known), UNBALANCE_MASS_MAX)


# ---------------------------------------------------------------- non-linear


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
            shape = np.maximum(d.mag, 1e-6 * _force_scale(d.scale_groups, d.mag)) ** 2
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


def _response(
    cols: dict[str, np.ndarray],
    signal: str,
    oi: int,
    k: int,
    direction: str,
    mount: float,
    names: Sequence[str],
    x: np.ndarray,
    known: Mapping[tuple[str, int], complex],
) -> tuple[np.ndarray, np.ndarray]:
    """(Re C, Im C) of one harmonic and its design row block (2, 2p)."""
    y = np.zeros(2)
    for (src, kk), z in known.items():
        if kk == k:
            y += _block(cols, src, signal, oi, k, direction, mount) @ [z.real, z.imag]
    a = np.zeros((2, 2 * len(names)))
    for i, src in enumerate(names):
        a[:, 2 * i : 2 * i + 2] = _block(cols, src, signal, oi, k, direction, mount)
    return y + a @ x, a


def _source_rows(
    orders: Sequence[int],
    names_k: Mapping[int, list[str]],
    xs: Mapping[int, np.ndarray],
    covs: Mapping[int, np.ndarray],
    flagged: Mapping[int, set[str]],
    gauge: Mapping[int, int | None],
) -> pd.DataFrame:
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


# ---------------------------------------------------------------- result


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
                            "phase": float(_wrap(-math.atan2(y[1], y[0]), 2 * math.pi)),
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


def _wrap(a: np.ndarray | float, period: float) -> Any:
    return np.mod(a, period)


def _covariance_parts(
    meas: np.ndarray,
    phase: np.ndarray,
    sd_pp: np.ndarray | None,
    sd_phase: np.ndarray | None,
    groups: np.ndarray,
    model_error: float,
) -> tuple[np.ndarray | None, np.ndarray, np.ndarray]:
    """Per row (leading draw axes allowed): the given covariance (or None), the shape of
    the relative noise ``|C|^2 I`` used without sd columns, and the model-error floor
    ``(model_error * force scale)^2 I``."""
    mag = np.abs(meas)
    scale = _force_scale(groups, mag)
    given = _given_cov(2 * mag, phase, sd_pp, sd_phase)
    shape = _isotropic(np.maximum(mag, 1e-6 * scale))
    floor = _isotropic(model_error * scale)
    return given, shape, floor


# ---------------------------------------------------------------- identify


def _groups_of(
    labels: list[tuple[int, str]], null_scaled: np.ndarray
) -> list[tuple[int, list[str]]]:
    """Connected groups of parameters (``labels``: per column its order and entity name)
    coupled through the null space of the scaled Jacobian."""
    if null_scaled.shape[1] == 0:
        return []
    ents = list(dict.fromkeys(labels))
    idx = {e: [i for i, lab in enumerate(labels) if lab == e] for e in ents}
    proj = null_scaled @ null_scaled.T
    w = np.array([[np.linalg.norm(proj[np.ix_(idx[a], idx[b])]) for b in ents] for a in ents])
    involved = [i for i in range(len(ents)) if w[i, i] > 1e-6]
    parent = {i: i for i in involved}

    def find(i: int) -> int:
        while parent[i] != i:
            i = parent[i]
        return i

    for i in involved:
        for j in involved:
            if i < j and w[i, j] > 1e-6:
                parent[find(j)] = find(i)
    out: dict[int, list[tuple[int, str]]] = {}
    for i in involved:
        out.setdefault(find(i), []).append(ents[i])
    return [(g[0][0], [e[1] for e in g]) for g in out.values()]


def identify(
    tire: Tire,
    measurements: Any,
    *,
    load: float,
    known: Any = None,
    unknown: Sequence[str] = DEFAULT_UNKNOWN,
    orders: Sequence[int] = (1,),
    drum_radius: float | None = None,
    counterbalance: bool = False,
    model_error: float = MODEL_ERROR,
    magnitudes_only: bool = False,
    calibrate: Sequence[str] | None = None,
    starts: int = 8,
    seed: int = 0,
) -> Identification:
    """Identify non-uniformity sources from measured spindle-force harmonics (SPEC §12).

    ``measurements``: see :func:`read_measurements` (long or wide table, CSV path).
    ``load`` (N) is the machine's nominal load (fixed spindle set from it at each
    speed). ``known``: measured sources subtracted, not estimated (a :class:`Runout` -
    the tread or assembly run-out at the measured mounting -, :class:`Unbalance`,
    :class:`StiffnessVariation`, a :class:`Case` whose ``rim_runout`` is the rim's own
    run-out, or a list of these). ``unknown``: among ``unbalance`` (order 1 only),
    ``runout``, ``rim_runout``, ``stiffness_variation``; with more than one mounting angle
    in the data the run-out is split into tread (``runout``) and ``rim_runout``,
    otherwise ``runout`` is the assembly run-out. ``counterbalance``: the unknown
    unbalance has a rim counterweight (SPEC §5). ``drum_radius`` (m): the machine's
    road wheel (None: the flat road). ``model_error``: the fast solver's
    error against time stepping, a fraction of the largest force harmonic at the speed
    (docs/identify.md), in every harmonic's covariance. Rank deficiency is reported
    (``identifiable``, ``confounded``), never raised.

    Rows without a phase (no phase column, empty cells, or ``magnitudes_only=True``)
    are fitted on their magnitudes by non-linear least squares: one common angle per
    order is then not observable and the largest source's angle is fixed at 0
    (``fixed_angle``); ``starts`` random starts (reproducible from ``seed``), the best
    kept, the local optima in ``starts``/``spread()``. ``calibrate``: Tire fields among
    :data:`CALIBRATABLE` freed jointly with the sources (data at >= 4 speeds per signal),
    their identifiability table in ``calibration`` and the tire in ``tire``."""
    if not isinstance(tire, Tire):
        raise parameter_error("tire", type(tire).__name__, "a tirering.Tire")
    load = require_real("load", load, "finite and > 0 N", lambda v: v > 0)
    if isinstance(orders, int):
        orders = (orders,)
    orders = tuple(orders)
    lo_k, hi_k = HARMONICS
    if not orders or any(
        isinstance(k, bool) or not isinstance(k, int | np.integer) or not lo_k <= k <= hi_k
        for k in orders
    ):
        raise parameter_error("orders", orders, f"integers {lo_k}..{hi_k}")
    orders = tuple(sorted({int(k) for k in orders}))
    if isinstance(unknown, str):
        unknown = (unknown,)
    for u in unknown:
        if u not in SOURCES:
            raise parameter_error("unknown", u, f"among {SOURCES}")
    if drum_radius is not None:
        drum_radius = require_real("drum_radius", drum_radius, "None or > 0 m", lambda v: v > 0)
    model_error = require_real(
        "model_error", model_error, ">= 0 and < 1 (relative)", lambda v: 0 <= v < 1
    )
    starts = int(require_int("starts", starts, "an integer 1..1000", lambda v: 1 <= v <= 1000))
    seed = int(require_int("seed", seed, "an integer >= 0", lambda v: v >= 0))
    m = read_measurements(measurements, orders)
    if magnitudes_only:
        m["phase"] = np.nan
    names_cal = _check_calibrate(calibrate, m)
    meas_c = (m["peak_to_peak"].to_numpy() / 2.0) * np.exp(-1j * m["phase"].to_numpy())
    data = _Data(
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
    sd_pp, sd_ph = _sd_columns(m)
    known_z, known_cb = _known_phasors(known, orders)
    mounts = np.unique(data.mount)
    separate_rim = len(mounts) > 1
    mounting = float(mounts[0]) if len(mounts) == 1 else 0.0
    names_k = {k: _unknowns(unknown, k, separate_rim, set(known_z)) for k in orders}
    needed = {n for v in names_k.values() for n in v} | {s for s, _ in known_z}
    model = _Model(tire, load, orders, drum_radius, counterbalance or known_cb, needed)
    m_known = abs(known_z.get(("unbalance", 1), 0j))
    model.prewarm(data.speed, m_known)
    common = {
        "measurements": m,
        "model_error": float(model_error),
        "load": load,
        "orders": orders,
        "_known": known_z,
        "_mounting": mounting,
        "_names": names_k,
        "_scale_groups": data.scale_groups,
    }
    if data.has_phase.all() and not names_cal:
        return _identify_linear(
            model, data, orders, names_k, known_z, m_known, sd_pp, sd_ph, common
        )
    return _identify_nonlinear(
        _Calib(model, names_cal),
        data,
        orders,
        names_k,
        known_z,
        m_known,
        sd_pp,
        sd_ph,
        starts,
        seed,
        common,
    )


def _identify_linear(
    model: _Model,
    data: _Data,
    orders: tuple[int, ...],
    names_k: dict[int, list[str]],
    known_z: dict[tuple[str, int], complex],
    m_known: float,
    sd_pp: np.ndarray | None,
    sd_ph: np.ndarray | None,
    common: dict[str, Any],
) -> Identification:
    meas = data.meas
    phase = -np.angle(meas)
    given, shape, floor = _covariance_parts(
        meas, phase, sd_pp, sd_ph, data.scale_groups, common["model_error"]
    )

    def solve(m_ref: float) -> tuple[list[_Order], list[dict[str, np.ndarray]], Any, Any, Any]:
        parts = _assemble(model, data, orders, names_k, known_z, m_ref)
        y = [
            (np.stack([meas[p.sel].real, meas[p.sel].imag], -1).ravel() - p.y0)[None] for p in parts
        ]
        sols, s2, chi2, dof = _linear_estimate(
            parts,
            y,
            None if given is None else [given[p.sel][None] for p in parts],
            [shape[p.sel][None] for p in parts],
            [floor[p.sel][None] for p in parts],
        )
        return parts, sols, s2, chi2, dof

    m_ref = m_known
    parts, sols, s2, chi2, dof = solve(m_ref)
    # the unbalance mass also sits in the mass matrix: rebuild G with the estimated mass
    # (the per-speed linear models are cached, so a rebuild costs only the unit-source
    # responses); repeated (at most 3 times) until the mass moves by < 1e-4 relative
    for _ in range(3):
        xs = {p.order: s["x"][0] for p, s in zip(parts, sols, strict=True)}
        m_est = _unbalance_mass(names_k, xs, known_z.get(("unbalance", 1), 0j))
        if m_est is None or math.isclose(m_est, m_ref, rel_tol=1e-4, abs_tol=1e-9):
            break
        m_ref = m_est
        parts, sols, s2, chi2, dof = solve(m_ref)

    n_dof = int(dof[0])
    if given is not None:
        sd_source, noise = "given", 1.0
    elif n_dof > 0:
        sd_source, noise = "residuals", float(math.sqrt(s2[0]))
    else:
        sd_source, noise = "none", 0.0
    xs, covs, flagged, confounded, null_blocks = {}, {}, {}, [], []
    cond = 1.0
    for p, s in zip(parts, sols, strict=True):
        k = p.order
        xs[k] = s["x"][0]
        covs[k] = s["cov"][0] * (0.0 if sd_source == "none" else 1.0)
        keep = s["keep"][0]
        vn = s["v"][0][:, ~keep]
        groups = _null_groups(p.names, vn, k)
        confounded += groups
        flagged[k] = {n for g in groups for n in g}
        sv = s["sv"][0]
        if len(sv):
            cond = max(cond, float(sv.max() / sv.min()) if sv.min() > 0 else math.inf)
        null_blocks.append(s["d"][0][:, None] * vn)
    sources = _source_rows(orders, names_k, xs, covs, flagged, {})
    n_par = sum(len(x) for x in xs.values())
    cov_full = np.zeros((n_par, n_par))
    null_full = np.zeros((n_par, sum(b.shape[1] for b in null_blocks)))
    at, atn = 0, 0
    for k, b in zip(orders, null_blocks, strict=True):
        n = len(xs[k])
        cov_full[at : at + n, at : at + n] = covs[k]
        null_full[at : at + n, atn : atn + b.shape[1]] = b
        at, atn = at + n, atn + b.shape[1]
    resid = _residual_table(data, common["measurements"], parts, [xs[k] for k in orders])
    return Identification(
        sources=sources,
        identifiable=not confounded,
        confounded=confounded,
        condition_number=float(cond),
        singular_values={p.order: s["sv"][0] for p, s in zip(parts, sols, strict=True)},
        residuals=resid,
        sd_source=sd_source,
        chi2=float(chi2[0]),
        dof=n_dof,
        noise_scale=noise if sd_source == "residuals" else 1.0 if sd_source == "given" else 0.0,
        reference_mass=float(m_ref),
        tire=model.tire,
        _x=xs,
        _cov=cov_full,
        _null=null_full,
        _model=model,
        _parts=parts,
        **common,
    )


def _residual_table(
    data: _Data, m: pd.DataFrame, parts: list[_Order], xs: Sequence[np.ndarray]
) -> pd.DataFrame:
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


def _identify_nonlinear(
    calib: _Calib,
    data: _Data,
    orders: tuple[int, ...],
    names_k: dict[int, list[str]],
    known_z: dict[tuple[str, int], complex],
    m_known: float,
    sd_pp: np.ndarray | None,
    sd_ph: np.ndarray | None,
    n_starts: int,
    seed: int,
    common: dict[str, Any],
) -> Identification:
    given = None if sd_pp is None and sd_ph is None else (sd_pp, sd_ph)
    floor = common["model_error"] * _force_scale(data.scale_groups, data.mag)
    nl = _Nonlinear(calib, data, orders, names_k, known_z, m_known, given, floor)
    nt = len(calib.names)
    xi0 = calib.x0()
    s2 = 1e-4  # relative noise before it is estimated: 1 %

    # 1. the sources on the start tire: several starts where magnitudes are all there is
    rng = np.random.default_rng(seed)
    tried: list[tuple[float, list[np.ndarray]]] = []
    for _ in range(n_starts if nl.mag_orders else 1):
        nl.gauge = {k: None for k in orders}
        xs = nl.phase_retrieval(xi0, rng)
        nl.gauge = nl.largest(nl.parts(xi0), xs)
        xs = nl.regauge(xs, nl.gauge)
        q, cost = nl.solve(np.concatenate([xi0, nl.pack(xs)]), free_theta=False)
        xs = nl.unpack(q[nt:])
        gauge = nl.largest(nl.parts(xi0), xs)
        tried.append((cost, nl.regauge(xs, gauge)))
    best = min(range(len(tried)), key=lambda i: tried[i][0])
    xs = tried[best][1]

    def fit(xs: list[np.ndarray], xi: np.ndarray) -> tuple[np.ndarray, list[np.ndarray], float]:
        nl.gauge = nl.largest(nl.parts(xi), xs)
        xs = nl.regauge(xs, nl.gauge)
        q, cost = nl.solve(np.concatenate([xi, nl.pack(xs)]), free_theta=bool(nt))
        xs = nl.unpack(q[nt:])
        return q[:nt], nl.regauge(xs, nl.largest(nl.parts(q[:nt]), xs)), cost

    # 2. the unbalance mass in the mass matrix, the noise from the residuals, the Tire
    # fields: refitted jointly (twice: the weights follow the estimated noise)
    xi = xi0
    for _ in range(2):
        m_est = _unbalance_mass(
            names_k, dict(zip(orders, xs, strict=True)), known_z.get(("unbalance", 1), 0j)
        )
        if m_est is not None:
            nl.m_ref = m_est
        if given is None:
            nl.gauge = nl.largest(nl.parts(xi), xs)
            q = np.concatenate([xi, nl.pack(xs)])
            s2 = _excess_variance(nl, q, s2)
            nl.set_noise(s2)
        xi, xs, cost = fit(xs, xi)

    # 3. the covariance in the final gauge
    nl.gauge = nl.largest(nl.parts(xi), xs)
    xs = nl.regauge(xs, nl.gauge)
    q = np.concatenate([xi, nl.pack(xs)])
    jac = nl.jacobian(q)
    r = nl.residual(q)
    chi2 = float(r @ r)
    norms = np.linalg.norm(jac, axis=0)
    d = np.where(norms > 0, 1.0 / np.where(norms > 0, norms, 1.0), 1.0)
    _, sv, vt = np.linalg.svd(jac * d, full_matrices=True)
    n_q = jac.shape[1]
    s_full = np.zeros(n_q)
    s_full[: len(sv)] = sv
    smax = s_full.max() if n_q else 0.0
    keep = s_full > RANK_TOL * smax if smax > 0 else np.zeros(n_q, bool)
    v = vt.T
    inv = np.where(keep, 1.0 / np.where(keep, s_full, 1.0), 0.0)
    cov_q = (d[:, None] * v * inv**2) @ (v.T * d[None, :])
    dof = len(r) - int(keep.sum())
    if given is not None:
        sd_source = "given"
    elif dof > 0:
        sd_source = "residuals"
    else:
        sd_source, cov_q = "none", cov_q * 0.0
    # expand the gauge-free vector to [xi, x_1, x_2, ...] (fixed components: variance 0)
    index, at = list(range(nt)), nt
    labels: list[tuple[int, str]] = [(0, n) for n in calib.names]
    full_len = nt + sum(2 * len(names_k[k]) for k in orders)
    pos = nt
    for k in orders:
        g = nl.gauge[k]
        for j in range(2 * len(names_k[k])):
            if g is not None and j == 2 * g + 1:
                pos += 1
                continue
            index.append(pos)
            labels.append((k, names_k[k][j // 2]))
            pos += 1
    cov_full = np.zeros((full_len, full_len))
    cov_full[np.ix_(index, index)] = cov_q
    vn = v[:, ~keep]
    null_full = np.zeros((full_len, vn.shape[1]))
    null_full[index] = d[:, None] * vn
    groups = _groups_of(labels, vn)
    free = set(calib.names)
    confounded = [ConfoundedGroup(grp, ko) for ko, grp in groups if not set(grp) & free]
    cal_groups = [grp for _, grp in groups if set(grp) & free]
    flagged: dict[int, set[str]] = {}
    for ko, grp in groups:
        for name in grp:
            if name not in free:
                flagged.setdefault(ko, set()).add(name)
    xs_d = dict(zip(orders, xs, strict=True))
    covs, at = {}, nt
    for k in orders:
        n = 2 * len(names_k[k])
        covs[k] = cov_full[at : at + n, at : at + n]
        at += n
    sources = _source_rows(orders, names_k, xs_d, covs, flagged, nl.gauge)
    calibration = None
    if nt:
        calibration = _calibration_table(
            calib, xi, cov_q[:nt, :nt], cov_q, labels, keep, vn, cal_groups, nt
        )
        if any(set(g) - set(calib.names) for g in cal_groups):
            confounded += [ConfoundedGroup(g, 0) for g in cal_groups]
    starts_table = None
    fixed = {k: names_k[k][g] for k, g in nl.gauge.items() if g is not None}
    if nl.mag_orders:
        starts_table = _starts_table(tried, orders, names_k, xs)
    parts = nl.parts(xi)
    tire_hat = calib.tire(xi) if nt else calib.start
    return Identification(
        sources=sources,
        identifiable=not confounded and bool(keep.all()),
        confounded=confounded,
        condition_number=float(smax / s_full.min())
        if n_q and s_full.min() > 0
        else (1.0 if not n_q else math.inf),
        singular_values={0: s_full},
        residuals=_residual_table(data, common["measurements"], parts, xs),
        sd_source=sd_source,
        chi2=chi2,
        dof=int(dof),
        noise_scale=float(math.sqrt(s2)) if sd_source == "residuals" else 1.0 if given else 0.0,
        reference_mass=float(nl.m_ref),
        tire=tire_hat,
        magnitudes_only=bool(nl.mag_orders),
        fixed_angle=fixed,
        starts=starts_table,
        calibration=calibration,
        _calib=calib if nt else None,
        _xi=np.asarray(xi, float),
        _x=xs_d,
        _cov=cov_full,
        _null=null_full,
        _model=calib.model(xi),
        _parts=parts,
        **common,
    )


def _excess_variance(nl: _Nonlinear, q: np.ndarray, s2: float) -> float:
    """The relative noise variance sigma^2 that makes the weighted residuals' sum of
    squares equal its degrees of freedom at ``q`` (Paule-Mandel, residuals held)."""
    e, _ = nl.raw(q)
    d = nl.data
    dof = len(nl.residual(q)) - nl.jacobian(q).shape[1]
    if dof <= 0:
        return s2
    shape = np.maximum(d.mag, 1e-6 * _force_scale(d.scale_groups, d.mag)) ** 2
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
