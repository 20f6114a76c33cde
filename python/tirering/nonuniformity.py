"""Non-uniformities (SPEC §6): mass unbalance, radial run-out, stiffness variation.

Angles are material angles theta (rad): theta = 0 is the material point at the
contact centre at t = 0, and theta grows against the direction the contact sweeps.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import InitVar, dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import pandas as pd

from . import _tirering, units
from .errors import ParameterError, parameter_error, require_int, require_real
from .units import UNBALANCE_MASS_MAX, UNBALANCE_RADIUS_MAX, length_hint

#: Highest order of a run-out or stiffness series (SPEC §8: the harmonics reported).
MAX_ORDER = units.HARMONICS[1]
#: Most samples of one revolution accepted by ``samples``.
MAX_SAMPLES = 100_000


def _finite(name: str, value: Any, allowed: str = "finite") -> float:
    return require_real(name, value, allowed)


@dataclass(frozen=True)
class Unbalance:
    """A point mass on the tread: ``mass`` (kg, 0..1) at material angle ``angle`` (rad,
    |angle| <= 2 pi) or ``angle_deg`` (deg), at ``radius`` (m; default: the nominal
    effective rolling radius of the run)."""

    mass: float
    angle: float = 0.0
    radius: float | None = None
    angle_deg: InitVar[float | None] = None

    def __post_init__(self, angle_deg: float | None) -> None:
        allowed = f"finite, >= 0 and <= {UNBALANCE_MASS_MAX:g} kg"
        m = require_real("unbalance.mass", self.mass, allowed, lambda v: v >= 0)
        if m > UNBALANCE_MASS_MAX:
            hint = f" ({m:g} looks like grams: give kg, {m:g}e-3)" if m <= 1000 else ""
            raise parameter_error("unbalance.mass", self.mass, allowed + hint)
        object.__setattr__(self, "mass", m)
        given = self.angle if angle_deg is None or self.angle != 0.0 else None
        object.__setattr__(self, "angle", units.angle("unbalance.angle", given, angle_deg))
        if self.radius is not None:
            r = require_real("unbalance.radius", self.radius, "finite and > 0 m", lambda v: v > 0)
            if r > UNBALANCE_RADIUS_MAX:
                raise parameter_error(
                    "unbalance.radius",
                    self.radius,
                    f"<= {UNBALANCE_RADIUS_MAX:g} m ({length_hint(r)})",
                )
            object.__setattr__(self, "radius", r)


@dataclass(frozen=True)
class _Fourier:
    """A real Fourier series in theta: ``sum_k cos[k] cos(k theta) + sin[k] sin(k theta)``."""

    cos: tuple[float, ...] = ()
    sin: tuple[float, ...] = ()
    label: str = field(default="", compare=False)

    _name = "runout"
    #: Unit of the values, for messages.
    _unit = "m"
    #: Largest peak deviation accepted from the mean whatever the tire (None: no bound).
    _max_deviation: ClassVar[float | None] = 0.05

    def __post_init__(self) -> None:
        for key in ("cos", "sin"):
            raw = getattr(self, key)
            if isinstance(raw, str) or not hasattr(raw, "__len__"):
                raise parameter_error(f"{self._name}.{key}", raw, "a sequence of numbers")
            if len(raw) > MAX_SAMPLES // 2 + 1:
                raise parameter_error(
                    f"{self._name}.{key}", len(raw), f"at most {MAX_SAMPLES // 2 + 1} terms"
                )
            object.__setattr__(self, key, tuple(_finite(f"{self._name}.{key}", v) for v in raw))
        if len(self.cos) != len(self.sin):
            raise parameter_error(self._name, len(self.sin), "cos and sin of equal length")
        self._check_deviation()

    def deviation(self) -> float:
        """Largest |value - mean| over the revolution (sampled finely enough for the
        highest order present)."""
        n = len(self.cos)
        if n <= 1:
            return 0.0
        theta = np.linspace(0.0, 2 * np.pi, 16 * n + 64, endpoint=False)
        return float(np.max(np.abs(self(theta) - self.cos[0])))

    def _check_deviation(self) -> None:
        top = self._max_deviation
        if top is None:
            return
        d = self.deviation()
        worst = max([d] + [self.amplitude(k) for k in range(1, len(self.cos))])
        if worst >= top:
            raise parameter_error(
                f"{self._name}.amplitude", worst, f"< {top:g} {self._unit} ({length_hint(worst)})"
            )

    @classmethod
    def harmonic(
        cls, amplitude: float, angle: float = 0.0, order: int = 1, *, angle_deg: float | None = None
    ) -> Any:
        """``amplitude cos(order (theta - angle))``: the high point of this order at
        material angle ``angle`` (rad, |angle| <= 2 pi) or ``angle_deg`` (deg)."""
        amp = _finite(f"{cls._name}.amplitude", amplitude, f"finite ({cls._unit})")
        given = None if angle_deg is not None and angle == 0.0 else angle
        ang = units.angle(f"{cls._name}.angle", given, angle_deg)
        order = require_int(
            f"{cls._name}.order", order, f"an integer 1..{MAX_ORDER}", lambda v: 1 <= v <= MAX_ORDER
        )
        c = [0.0] * (order + 1)
        s = [0.0] * (order + 1)
        c[order] = amp * math.cos(order * ang)
        s[order] = amp * math.sin(order * ang)
        try:
            return cls(tuple(c), tuple(s), label=f"H{order} {amp:g} at {math.degrees(ang):g} deg")
        except ParameterError as e:
            if getattr(e, "parameter", None) != f"{cls._name}.amplitude":
                raise
            # the series check reports the peak it found: name the amplitude given
            raise parameter_error(e.parameter, amplitude, e.allowed) from None  # type: ignore[attr-defined]

    @classmethod
    def harmonics(cls, terms: Iterable[tuple[int, float, float]]) -> Any:
        """Sum of ``(order, amplitude, angle)`` terms (angle in rad)."""
        out = cls()
        for i, term in enumerate(terms):
            if isinstance(term, str) or not hasattr(term, "__len__") or len(term) != 3:
                raise parameter_error(
                    f"{cls._name}[{i}]", term, "an (order, amplitude, angle) triple"
                )
            order, amplitude, angle = term
            out = out + cls.harmonic(amplitude, angle, order)
        return out

    @classmethod
    def samples(cls, values: Any, *, time_ordered: bool = False) -> Any:
        """From M samples over one revolution at theta_i = 2 pi i / M (increasing theta),
        interpolated by the trigonometric (Fourier) interpolant. A trace recorded in
        time order runs in decreasing theta: pass ``time_ordered=True``."""
        try:
            raw = np.asarray(values)
            if np.iscomplexobj(raw):  # float() would drop the imaginary part silently
                raise parameter_error(cls._name, raw.dtype.name, "real samples (not complex)")
            arr = np.asarray(raw, dtype=float)
        except (TypeError, ValueError) as e:
            if isinstance(e, ParameterError):
                raise
            raise parameter_error(cls._name, type(values).__name__, "an array of numbers") from None
        if arr.ndim != 1:
            raise parameter_error(
                cls._name, arr.shape, "a 1-D array of samples over one revolution"
            )
        if arr.size < 3 or arr.size > MAX_SAMPLES:
            raise parameter_error(cls._name, arr.size, f"3..{MAX_SAMPLES} samples")
        if not np.all(np.isfinite(arr)):
            raise parameter_error(cls._name, "NaN/inf", "finite samples")
        cls._check_samples(arr)
        if time_ordered:
            arr = np.concatenate([arr[:1], arr[:0:-1]])
        c, s = _tirering.fourier_from_samples(np.ascontiguousarray(arr))
        return cls(tuple(c), tuple(s), label=f"{arr.size} samples")

    @classmethod
    def _check_samples(cls, arr: np.ndarray) -> None:
        """Refuse a trace of absolute radii: |mean| above the peak-to-peak variation."""
        mean, pp = float(np.mean(arr)), float(np.ptp(arr))
        if abs(mean) > pp:
            raise parameter_error(
                f"{cls._name}.mean",
                mean,
                f"|mean| <= peak-to-peak ({pp:g} {cls._unit}): absolute radii? subtract the mean",
            )

    @classmethod
    def from_csv(cls, path: str | Path, *, time_ordered: bool = False) -> Any:
        """Read a CSV with an angle column (equally spaced from 0 over one revolution)
        and a value column: the first two numeric columns. Units are read from the header
        names: ``angle_deg`` / ``angle_rad`` (default deg) and, for run-out, ``*_m``,
        ``*_mm``, ``*_um``, ``*_cm``, ``*_in`` or ``*_mil`` (default m); e.g.
        ``angle_deg,runout_mm``. For a stiffness variation ``*_pct`` or ``*_percent``
        reads percent (default: a fraction). A unit that is not one of these is refused."""
        try:
            df = pd.read_csv(path)
        except FileNotFoundError:
            raise parameter_error("path", str(path), "an existing CSV file") from None
        except (OSError, UnicodeDecodeError, pd.errors.ParserError, pd.errors.EmptyDataError) as e:
            raise parameter_error("path", str(path), f"a readable CSV file ({e})") from None
        num = df.select_dtypes("number")
        if num.shape[1] < 2 or len(num) != len(df.dropna(how="all")):
            raise parameter_error(
                "path", str(path), "a CSV with numeric angle and value columns and a header line"
            )
        a_name, v_name = (str(c).strip().lower() for c in num.columns[:2])
        angle = num.iloc[:, 0].to_numpy(float)
        values = num.iloc[:, 1].to_numpy(float) * cls._csv_scale(v_name)
        if a_name.endswith(("_rad", "(rad)", "[rad]")):
            angle = np.degrees(angle)
        elif not (a_name.endswith(("_deg", "(deg)", "[deg]")) or a_name in ("angle", "theta")):
            raise parameter_error(
                "angle", num.columns[0], "a first column named angle_deg, angle_rad or angle (deg)"
            )
        m = angle.size
        expected = np.arange(m) * 360.0 / m
        if (
            m < 3
            or not np.all(np.isfinite(angle))
            or np.max(np.abs(angle - expected)) > 1e-6 * 360.0
        ):
            raise parameter_error(
                "angle", f"{angle[:3]}...", f"equally spaced from 0 deg in steps of 360/{m}"
            )
        return cls.samples(values, time_ordered=time_ordered)

    #: Units a CSV value column may name at the end of its header (``runout_mm``,
    #: ``runout (mm)``, ``runout [mm]``), with the factor to the value's own unit.
    _csv_units: ClassVar[dict[str, float]] = {
        "m": 1.0,
        "mm": 1e-3,
        "um": 1e-6,
        "µm": 1e-6,
        "micron": 1e-6,
        "cm": 1e-2,
        "in": 0.0254,
        "inch": 0.0254,
        "mil": 25.4e-6,
    }

    @classmethod
    def _csv_scale(cls, column: str) -> float:
        """Factor to the value's unit from the unit named at the end of a value column's
        header. No unit named (``runout``, ``radial_runout``): the value's own unit. A
        bracketed unit, or a short ``_xx`` suffix, that is not one of :attr:`_csv_units`
        is refused rather than guessed (``runout_ft``, ``stiffness_mm``)."""
        name = column.strip()
        token, bracketed = None, False
        for open_, close in (("(", ")"), ("[", "]")):
            if name.endswith(close) and open_ in name:
                token, bracketed = name[name.rindex(open_) + 1 : -1].strip(), True
                break
        if token is None and "_" in name:
            token = name.rsplit("_", 1)[1]
        if token is None:
            return 1.0
        if token in cls._csv_units:
            return cls._csv_units[token]
        if bracketed or len(token) <= 3:
            raise parameter_error(
                "column",
                column,
                f"a {cls._name} column naming a unit from {sorted(cls._csv_units)}"
                f" (e.g. {cls._name}_{next(iter(k for k in cls._csv_units if k != 'm'))})"
                " or none",
            )
        return 1.0

    def __add__(self, other: Any) -> Any:
        if not isinstance(other, type(self)):
            return NotImplemented
        n = max(len(self.cos), len(other.cos))

        def pad(v: tuple[float, ...]) -> np.ndarray:
            return np.pad(np.asarray(v, dtype=float), (0, n - len(v)))

        label = " + ".join(x for x in (self.label, other.label) if x)
        return type(self)(
            tuple(pad(self.cos) + pad(other.cos)),
            tuple(pad(self.sin) + pad(other.sin)),
            label=label,
        )

    def __call__(self, theta: Any) -> np.ndarray:
        """Value at material angle(s) theta."""
        th = np.asarray(theta, dtype=float)
        k = np.arange(len(self.cos))
        return np.asarray(
            np.cos(np.multiply.outer(th, k)) @ np.asarray(self.cos, dtype=float)
            + np.sin(np.multiply.outer(th, k)) @ np.asarray(self.sin, dtype=float)
        )

    def amplitude(self, order: int) -> float:
        """Amplitude of one order."""
        if order >= len(self.cos):
            return 0.0
        return float(math.hypot(self.cos[order], self.sin[order]))


@dataclass(frozen=True)
class Runout(_Fourier):
    """Radial run-out (m) as a tread-thickness variation h0 -> h0 + y(theta)."""

    _name = "runout"


@dataclass(frozen=True)
class StiffnessVariation(_Fourier):
    """Relative radial tread-stiffness variation e(theta): k'_E -> k'_E (1 + e(theta)),
    with 1 + e(theta) > 0 everywhere."""

    _name = "stiffness_variation"
    _unit = "(fraction)"
    _max_deviation = None

    def _check_deviation(self) -> None:
        n = len(self.cos)
        if n == 0:
            return
        theta = np.linspace(0.0, 2 * np.pi, 16 * n + 64, endpoint=False)
        low = float(np.min(self(theta)))
        if not 1.0 + low > 0.0:
            raise parameter_error(
                f"{self._name}.amplitude",
                -low,
                "1 + e(theta) > 0 everywhere (a fraction: 0.05 is 5 %)",
            )

    @classmethod
    def _check_samples(cls, arr: np.ndarray) -> None:
        """The mean of a stiffness trace is a uniform stiffness change: no check."""

    _csv_units: ClassVar[dict[str, float]] = {
        "pct": 0.01,
        "percent": 0.01,
        "%": 0.01,
        "frac": 1.0,
        "fraction": 1.0,
    }
