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
given ``sd_*``, or unit weights when the noise is estimated from the residuals) and
every column of the whitened design matrix is scaled to unit Euclidean norm, so the
test does not depend on the units of the sources (m, kg, 1). A singular value below
``1e-8`` of the largest marks a direction the data cannot see; the sources with weight
in those directions are reported as confounded and not identifiable.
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

from .errors import parameter_error, require_real
from .nonuniformity import Runout, StiffnessVariation, Unbalance
from .rolling import Case, steady_harmonics
from .tire import Tire
from .units import SPEED_KMH_MAX, speed_kmh

#: Sources that can be identified, with their unit and the orders they act at.
SOURCES = ("unbalance", "runout", "rim_runout", "stiffness_variation")
UNITS = {"unbalance": "kg", "runout": "m", "rim_runout": "m", "stiffness_variation": "1"}
#: Default model error of the fast solver against time stepping, as a fraction of the
#: largest harmonic force at the speed (docs/identify.md).
MODEL_ERROR = 0.01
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
            if ph not in df.columns:
                raise parameter_error(ph, "missing", f"a phase column (rad) next to {pp}")
            part = pd.DataFrame(
                {
                    "speed_kmh": df["speed_kmh"].to_numpy(),
                    "signal": s,
                    "order": k,
                    "peak_to_peak": df[pp].to_numpy(),
                    "phase": df[ph].to_numpy(),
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


def _numeric(df: pd.DataFrame, col: str) -> np.ndarray:
    try:
        v = pd.to_numeric(df[col]).to_numpy(dtype=float)
    except (ValueError, TypeError):
        raise parameter_error(col, "non-numeric", "numbers") from None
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
    ``mounting_angle`` (rad), ``peak_to_peak`` (N), ``phase`` (rad, [0, 2 pi)) and, when
    given, ``sd_peak_to_peak`` (N) and ``sd_phase`` (rad).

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
        if deg in df.columns:
            df[rad] = np.deg2rad(_numeric(df, deg))
        elif rad in df.columns:
            _check_radians(rad, deg, _numeric(df, rad))
    if "phase" not in df.columns:
        raise parameter_error("phase", "missing", "a phase (rad) or phase_deg column")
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
    out["phase"] = np.mod(_numeric(df, "phase"), 2 * np.pi)
    for col in ("sd_peak_to_peak", "sd_phase"):
        if col in df.columns:
            v = _numeric(df, col)
            if np.any(v <= 0):
                raise parameter_error(col, float(v[v <= 0][0]), "> 0 (a standard deviation)")
            out[col] = v
    return out


def _force_scale(m: pd.DataFrame, mag: np.ndarray) -> np.ndarray:
    """Per row, the largest measured harmonic magnitude of the same kind (forces fz/fx,
    or the moment my) at the same speed, direction and mounting, over all orders: the
    scale of the fast solver's model error (its second-order terms couple the orders)."""
    keys = list(
        zip(
            m["speed_kmh"].to_numpy(),
            m["direction"].to_numpy(),
            m["mounting_angle"].to_numpy(),
            m["signal"].to_numpy() == "my",
            strict=True,
        )
    )
    top: dict[tuple, float] = {}
    for key, v in zip(keys, mag, strict=True):
        top[key] = max(top.get(key, 0.0), float(v))
    return np.array([top[key] for key in keys])


def _covariances(m: pd.DataFrame) -> np.ndarray | None:
    """2x2 covariance of (Re C, Im C) per row from the sd columns, or None.

    ``C = A e^{-i p}`` so ``dC = e^{-i p} (dA - i A dp)``: the amplitude error lies
    along C, the phase error across it. With only ``sd_peak_to_peak`` the error is
    taken as isotropic (A sd_phase = sd_A); with only ``sd_phase``, sd_A = A sd_phase."""
    has_a, has_p = "sd_peak_to_peak" in m.columns, "sd_phase" in m.columns
    if not (has_a or has_p):
        return None
    amp = m["peak_to_peak"].to_numpy() / 2.0
    sa = m["sd_peak_to_peak"].to_numpy() / 2.0 if has_a else None
    st = amp * m["sd_phase"].to_numpy() if has_p else None
    if sa is None:
        sa = st
    if st is None:
        st = sa
    assert sa is not None and st is not None
    # a phase error of a vanishing harmonic is meaningless: keep the across-error at
    # least 1e-6 of the along-error so the covariance stays invertible
    st = np.maximum(st, 1e-6 * sa)
    sa = np.maximum(sa, 1e-6 * st)
    p = m["phase"].to_numpy()
    c, s = np.cos(-p), np.sin(-p)
    rot = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)  # (n, 2, 2)
    diag = np.zeros((len(m), 2, 2))
    diag[:, 0, 0] = sa**2
    diag[:, 1, 1] = st**2
    return np.asarray(rot @ diag @ np.swapaxes(rot, -1, -2))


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
    ) -> None:
        self.tire, self.load, self.orders = tire, float(load), tuple(orders)
        self.drum_radius, self.counterbalance = drum_radius, counterbalance
        self.n_harmonics = max(self.orders)
        self._cache: dict[tuple[float, float], dict[str, np.ndarray]] = {}

    def _call(self, speed: float, case: Case) -> dict[str, np.ndarray]:
        kw: dict[str, Any] = {}
        if self.drum_radius is not None:
            kw["drum_radius"] = self.drum_radius
        try:
            h = steady_harmonics(
                self.tire,
                speed,
                self.load,
                unbalance=case.unbalance,
                counterbalance=case.counterbalance,
                runout=case.runout,
                stiffness_variation=case.stiffness_variation,
                n_harmonics=self.n_harmonics,
                **kw,
            )
        except TypeError:
            raise parameter_error(
                "drum_radius", self.drum_radius, "None (the fast solver has no drum yet)"
            ) from None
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
        for name in ("runout", "stiffness_variation"):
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


# ---------------------------------------------------------------- result


def _wrap(a: np.ndarray | float, period: float) -> Any:
    return np.mod(a, period)


@dataclass(frozen=True)
class Identification:
    """Result of :func:`identify`.

    ``sources``: one row per identified source and order with ``amplitude`` (kg for the
    unbalance mass, m for run-out, 1 for stiffness variation), ``angle`` (rad: material
    angle of the unbalance, or of order k's high point, in (-pi / k, pi / k]), their standard
    deviations, the phasor ``real``/``imag`` with ``sd_real``/``sd_imag`` and their
    correlation, ``identifiable`` and ``unit``. Sources that are not identifiable keep
    the minimum-norm values of their confounded group (finite, flagged
    ``identifiable=False``): only the combination the data see is meaningful.

    ``identifiable`` is True when no singular value of the scaled design matrix is below
    1e-8 of the largest (module docstring); ``confounded`` lists the groups of sources
    the data cannot separate (:class:`ConfoundedGroup`); ``condition_number`` is the
    ratio of the largest to the smallest singular value of the scaled design matrix,
    worst order (inf when rank-deficient); ``singular_values`` per order. ``sd_source``
    is ``"given"`` (from the sd columns, plus ``model_error``), ``"residuals"``
    (estimated from the residuals, ``noise_scale``), or ``"none"`` (no sd columns and
    no redundancy: the sd columns are 0). ``chi2``/``dof`` check the given sd;
    ``reference_mass`` is the unbalance mass held in the mass matrix of ``G``."""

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
    _model: _Model = field(repr=False)
    _solution: dict[int, tuple[list[str], np.ndarray, np.ndarray, np.ndarray]] = field(repr=False)
    _known: dict[tuple[str, int], complex] = field(repr=False)
    _mounting: float = field(repr=False, default=0.0)

    def phasor(self, source: str, order: int = 1) -> complex:
        """Identified (or known) phasor of a source at an order (0 when absent)."""
        names, x, _, _ = self._solution[order]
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
        return Case(
            unbalance=unb,
            counterbalance=self._model.counterbalance and unb is not None,
            runout=series.get("runout"),
            stiffness_variation=series.get("stiffness_variation"),
            rim_runout=series.get("rim_runout"),
            mounting_angle=self._mounting if "rim_runout" in series else 0.0,
        )

    def predict(
        self,
        speeds_kmh: Iterable[float],
        signals: Sequence[str] = ("fz", "fx"),
        direction: str = "forward",
        *,
        mounting_angle: float | None = None,
    ) -> pd.DataFrame:
        """Forecast of the harmonics at ``speeds_kmh`` from the identified and known
        sources: columns speed_kmh, signal, order, direction, peak_to_peak (N, 2 A_k),
        phase (rad), sd_peak_to_peak and sd_phase (propagated from the sources'
        covariance, first order), and ``determined`` (False when the forecast depends on
        a combination of sources the data could not see). ``mounting_angle`` (rad)
        defaults to the measurements' mounting when they hold one, else 0."""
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
        self._model.prewarm(speeds, self.reference_mass)
        rows = []
        for v in speeds:
            cols = self._model.columns(v, self.reference_mass)
            pred: dict[tuple[str, int], tuple[np.ndarray, np.ndarray, bool]] = {}
            for oi, k in enumerate(self.orders):
                names, x, cov, null = self._solution[k]
                for s in SIGNALS:
                    y = np.zeros(2)
                    for (src, kk), z in self._known.items():
                        if kk == k:
                            y += _block(cols, src, s, oi, k, direction, mount) @ [z.real, z.imag]
                    a = np.zeros((2, 2 * len(names)))
                    for i, src in enumerate(names):
                        a[:, 2 * i : 2 * i + 2] = _block(cols, src, s, oi, k, direction, mount)
                    det = True
                    if null.shape[1]:
                        seen = np.linalg.norm(a @ null)
                        det = bool(seen <= 1e-6 * max(float(np.linalg.norm(a)), 1e-300))
                    pred[(s, k)] = (y + a @ x, a @ cov @ a.T, det)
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
        """Text summary: sources, identifiability, confounded groups, noise."""
        lines = [
            f"identifiable: {self.identifiable}   condition number: {self.condition_number:.3g}",
            f"standard deviations: {self.sd_source}   chi2/dof: {self.chi2:.3g}/{self.dof}",
        ]
        for g in self.confounded:
            lines.append(f"confounded {g!r}")
        cols = ["source", "order", "amplitude", "sd_amplitude", "angle_deg", "sd_angle_deg"]
        t = self.sources.assign(
            angle_deg=np.rad2deg(self.sources["angle"]),
            sd_angle_deg=np.rad2deg(self.sources["sd_angle"]),
        )
        lines.append(t[cols + ["unit", "identifiable"]].to_string(index=False))
        return "\n".join(lines)


# ---------------------------------------------------------------- identify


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


def _solve_order(
    cov: np.ndarray | None,
    blocks: list[np.ndarray],
    y: np.ndarray,
    names: list[str],
) -> dict[str, Any]:
    """Weighted real least squares of one order. Returns the solution, its covariance
    (before any residual scaling), the null-space basis (unscaled variables) and the
    singular values of the scaled design matrix."""
    n = len(blocks)
    p = 2 * len(names)
    a = np.vstack(blocks) if blocks else np.zeros((2 * n, p))
    if cov is None:
        w = np.eye(2 * n)
    else:  # block-diagonal whitening L^-1 with cov = L L^T per measured harmonic
        w = np.zeros((2 * n, 2 * n))
        inv = np.linalg.inv(np.linalg.cholesky(cov))
        for i in range(n):
            w[2 * i : 2 * i + 2, 2 * i : 2 * i + 2] = inv[i]
    aw, yw = w @ a, w @ y
    norms = np.linalg.norm(aw, axis=0)
    d = np.where(norms > 0, 1.0 / np.where(norms > 0, norms, 1.0), 1.0)
    u, sv, vt = np.linalg.svd(aw * d, full_matrices=True)
    sv_full = np.zeros(p)
    sv_full[: len(sv)] = sv
    smax = sv_full.max() if p else 0.0
    keep = sv_full > RANK_TOL * smax if smax > 0 else np.zeros(p, bool)
    r = int(keep.sum())
    v = vt.T
    vr, vn = v[:, keep], v[:, ~keep]
    s_r = sv_full[keep]
    coef = (u[:, :r].T @ yw) / s_r if r else np.zeros(0)
    x = d * (vr @ coef)
    cov_x = (d[:, None] * vr / s_r**2) @ (vr.T * d[None, :]) if r else np.zeros((p, p))
    resid_w = yw - aw @ x
    return {
        "x": x,
        "cov": cov_x,
        "null": d[:, None] * vn,  # directions (unscaled) the data cannot see
        "null_scaled": vn,
        "sv": sv_full,
        "rank": r,
        "rss": float(resid_w @ resid_w),
        "resid": y - a @ x,
        "n_eq": 2 * n,
        "cond": 1.0 if p == 0 else (float(smax / sv_full.min()) if sv_full.min() > 0 else math.inf),
    }


def _groups(names: list[str], null_scaled: np.ndarray, order: int) -> list[ConfoundedGroup]:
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
    unbalance has a rim counterweight (SPEC §5). ``drum_radius`` (m): the machine's road
    wheel (None: the flat road). ``model_error``: the fast solver's error, a fraction of
    the force scale. Rank deficiency is reported (``identifiable``, ``confounded``),
    never raised."""
    if not isinstance(tire, Tire):
        raise parameter_error("tire", type(tire).__name__, "a tirering.Tire")
    load = require_real("load", load, "finite and > 0 N", lambda v: v > 0)
    if isinstance(orders, int):
        orders = (orders,)
    orders = tuple(orders)
    if not orders or any(
        isinstance(k, bool) or not isinstance(k, int | np.integer) or not 1 <= k <= 50
        for k in orders
    ):
        raise parameter_error("orders", orders, "integers 1..50")
    orders = tuple(sorted({int(k) for k in orders}))
    if isinstance(unknown, str):
        unknown = (unknown,)
    for u in unknown:
        if u not in SOURCES:
            raise parameter_error("unknown", u, f"among {SOURCES}")
    if drum_radius is not None:
        drum_radius = require_real("drum_radius", drum_radius, "None or > 0 m", lambda v: v > 0)
    m = read_measurements(measurements, orders)
    meas_c = (m["peak_to_peak"].to_numpy() / 2.0) * np.exp(-1j * m["phase"].to_numpy())
    model_error = require_real(
        "model_error", model_error, ">= 0 and < 1 (relative)", lambda v: 0 <= v < 1
    )
    cov = _covariances(m)
    if cov is not None and model_error > 0:
        extra = model_error * _force_scale(m, np.abs(meas_c))
        cov = cov + extra[:, None, None] ** 2 * np.eye(2)
    known_z, known_cb = _known_phasors(known, orders)
    mounts = np.unique(m["mounting_angle"].to_numpy())
    separate_rim = len(mounts) > 1
    mounting = float(mounts[0]) if len(mounts) == 1 else 0.0
    model = _Model(tire, load, orders, drum_radius, counterbalance or known_cb)
    m_known = abs(known_z.get(("unbalance", 1), 0j))
    model.prewarm(m["speed_kmh"].to_numpy(), m_known)
    m_ref = m_known

    speed_arr = m["speed_kmh"].to_numpy()
    signal_arr = m["signal"].to_numpy()
    order_arr = m["order"].to_numpy()
    dir_arr = m["direction"].to_numpy()
    mount_arr = m["mounting_angle"].to_numpy()

    def solve(m_ref: float) -> tuple[dict[int, dict[str, Any]], dict[int, list[str]]]:
        sols, names_k = {}, {}
        for oi, k in enumerate(orders):
            sel = np.flatnonzero(order_arr == k)
            names = _unknowns(unknown, k, separate_rim, set(known_z))
            names_k[k] = names
            blocks, ys = [], []
            for i in sel:
                cols = model.columns(float(speed_arr[i]), m_ref)
                args = (str(signal_arr[i]), oi, k, str(dir_arr[i]), float(mount_arr[i]))
                yk = np.array([meas_c[i].real, meas_c[i].imag])
                for (src, kk), z in known_z.items():
                    if kk == k:
                        yk = yk - _block(cols, src, *args) @ [z.real, z.imag]
                ys.append(yk)
                blocks.append(
                    np.hstack([_block(cols, src, *args) for src in names])
                    if names
                    else np.zeros((2, 0))
                )
            sols[k] = _solve_order(
                None if cov is None else cov[sel],
                blocks,
                np.concatenate(ys) if ys else np.zeros(0),
                names,
            )
            sols[k]["sel"] = sel
        return sols, names_k

    sols, names_k = solve(m_ref)
    # the unbalance mass also sits in the mass matrix: rebuild G with the estimated mass
    # (the per-speed linear models are cached, so a rebuild costs only the unit-source
    # responses); repeated (at most 3 times) until the mass moves by < 1e-4 relative
    for _ in range(3):
        if not (1 in orders and "unbalance" in names_k[1]):
            break
        i = names_k[1].index("unbalance")
        x1 = sols[1]["x"]
        m_est = abs(complex(x1[2 * i], x1[2 * i + 1]) + known_z.get(("unbalance", 1), 0j))
        m_est = min(m_est, 1.0)  # a confounded group's minimum-norm value may be large
        if math.isclose(m_est, m_ref, rel_tol=1e-4, abs_tol=1e-9):
            break
        m_ref = m_est
        sols, names_k = solve(m_ref)

    n_eq = sum(s["n_eq"] for s in sols.values())
    rank = sum(s["rank"] for s in sols.values())
    rss = sum(s["rss"] for s in sols.values())
    dof = n_eq - rank
    if cov is not None:
        sd_source, scale = "given", 1.0
    elif dof > 0:
        sd_source, scale = "residuals", math.sqrt(rss / dof)
    else:
        sd_source, scale = "none", 0.0

    rows, resid_rows, confounded = [], [], []
    solution = {}
    cond = 1.0
    for k in orders:
        s, names = sols[k], names_k[k]
        cov_x = s["cov"] * scale**2
        groups = _groups(names, s["null_scaled"], k)
        confounded += groups
        flagged = {n for g in groups for n in g}
        cond = max(cond, s["cond"])
        solution[k] = (names, s["x"], cov_x, s["null"])
        for i, src in enumerate(names):
            re, im = s["x"][2 * i], s["x"][2 * i + 1]
            c2 = cov_x[2 * i : 2 * i + 2, 2 * i : 2 * i + 2]
            amp = math.hypot(re, im)
            per = 2 * math.pi / (1 if src == "unbalance" else k)
            kk = 1 if src == "unbalance" else k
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
                    "identifiable": src not in flagged,
                }
            )
        fit = meas_c[s["sel"]] - (s["resid"][0::2] + 1j * s["resid"][1::2])
        sub = m.iloc[s["sel"]]
        resid_rows.append(
            pd.DataFrame(
                {
                    "speed_kmh": sub["speed_kmh"].to_numpy(),
                    "signal": sub["signal"].to_numpy(),
                    "order": k,
                    "direction": sub["direction"].to_numpy(),
                    "peak_to_peak": sub["peak_to_peak"].to_numpy(),
                    "phase": sub["phase"].to_numpy(),
                    "model_peak_to_peak": 2 * np.abs(fit),
                    "model_phase": np.mod(-np.angle(fit), 2 * np.pi),
                    "residual_real": s["resid"][0::2],
                    "residual_imag": s["resid"][1::2],
                }
            )
        )
    sources = pd.DataFrame(
        rows,
        columns=[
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
        ],
    )
    return Identification(
        sources=sources,
        identifiable=not confounded,
        confounded=confounded,
        condition_number=float(cond),
        singular_values={k: sols[k]["sv"] for k in orders},
        residuals=pd.concat(resid_rows, ignore_index=True),
        measurements=m,
        sd_source=sd_source,
        chi2=float(rss) if cov is not None else float(dof),
        dof=int(dof),
        noise_scale=float(scale),
        reference_mass=float(m_ref),
        model_error=float(model_error),
        load=load,
        orders=orders,
        _model=model,
        _solution=solution,
        _known=known_z,
        _mounting=mounting,
    )
