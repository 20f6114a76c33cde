"""Non-uniformities (SPEC §6): mass unbalance, radial run-out, stiffness variation.

Angles are material angles theta (rad): theta = 0 is the material point at the
contact centre at t = 0, and theta grows against the direction the contact sweeps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from . import _tirering
from .errors import parameter_error, require_int, require_real


def _finite(name: str, value: Any, allowed: str = "finite") -> float:
    return require_real(name, value, allowed)


@dataclass(frozen=True)
class Unbalance:
    """A point mass on the tread: ``mass`` (kg, >= 0) at material angle ``angle``
    (rad), at ``radius`` (m; default: the nominal effective rolling radius of the run)."""

    mass: float
    angle: float = 0.0
    radius: float | None = None

    def __post_init__(self) -> None:
        m = _finite("unbalance.mass", self.mass, "finite and >= 0 kg")
        if m < 0:
            raise parameter_error("unbalance.mass", self.mass, "finite and >= 0 kg")
        _finite("unbalance.angle", self.angle)
        if self.radius is not None and not (_finite("unbalance.radius", self.radius) > 0):
            raise parameter_error("unbalance.radius", self.radius, "finite and > 0 m")


@dataclass(frozen=True)
class _Fourier:
    """A real Fourier series in theta: ``sum_k cos[k] cos(k theta) + sin[k] sin(k theta)``."""

    cos: tuple[float, ...] = ()
    sin: tuple[float, ...] = ()
    label: str = field(default="", compare=False)

    _name = "runout"

    def __post_init__(self) -> None:
        if len(self.cos) != len(self.sin):
            raise parameter_error(self._name, len(self.sin), "cos and sin of equal length")
        for v in (*self.cos, *self.sin):
            _finite(self._name, v)

    @classmethod
    def harmonic(cls, amplitude: float, angle: float = 0.0, order: int = 1) -> Any:
        """``amplitude cos(order (theta - angle))``: the high point of this order at
        material angle ``angle``."""
        amp = _finite(f"{cls._name}.amplitude", amplitude)
        ang = _finite(f"{cls._name}.angle", angle)
        require_int(f"{cls._name}.order", order, "an integer >= 1", lambda v: v >= 1)
        c = [0.0] * (order + 1)
        s = [0.0] * (order + 1)
        c[order] = amp * math.cos(order * ang)
        s[order] = amp * math.sin(order * ang)
        return cls(tuple(c), tuple(s), label=f"H{order} {amp:g} at {ang:g} rad")

    @classmethod
    def harmonics(cls, terms: list[tuple[int, float, float]]) -> Any:
        """Sum of ``(order, amplitude, angle)`` terms."""
        out = cls()
        for order, amplitude, angle in terms:
            out = out + cls.harmonic(amplitude, angle, order)
        return out

    @classmethod
    def samples(cls, values: Any, *, time_ordered: bool = False) -> Any:
        """From M samples over one revolution at theta_i = 2 pi i / M (increasing theta),
        interpolated by the trigonometric (Fourier) interpolant. A trace recorded in
        time order runs in decreasing theta: pass ``time_ordered=True``."""
        arr = np.asarray(values, dtype=float)
        if arr.ndim != 1:
            raise parameter_error(
                cls._name, arr.shape, "a 1-D array of samples over one revolution"
            )
        if arr.size < 3:
            raise parameter_error(cls._name, arr.size, "at least 3 samples")
        if not np.all(np.isfinite(arr)):
            raise parameter_error(cls._name, "NaN/inf", "finite samples")
        if time_ordered:
            arr = np.concatenate([arr[:1], arr[:0:-1]])
        c, s = _tirering.fourier_from_samples(np.ascontiguousarray(arr))
        return cls(tuple(c), tuple(s), label=f"{arr.size} samples")

    @classmethod
    def from_csv(cls, path: str | Path, *, time_ordered: bool = False) -> Any:
        """Read a CSV with an angle column (degrees, equally spaced from 0 over one
        revolution) and a run-out column (m): the first two numeric columns."""
        df = pd.read_csv(path)
        num = df.select_dtypes("number")
        if num.shape[1] < 2:
            raise parameter_error("path", str(path), "a CSV with angle (deg) and value columns")
        angle = num.iloc[:, 0].to_numpy(float)
        values = num.iloc[:, 1].to_numpy(float)
        m = angle.size
        expected = np.arange(m) * 360.0 / m
        if m < 3 or np.max(np.abs(angle - expected)) > 1e-6 * 360.0:
            raise parameter_error(
                "angle", f"{angle[:3]}...", f"equally spaced from 0 deg in steps of 360/{m}"
            )
        return cls.samples(values, time_ordered=time_ordered)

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
    """Relative radial tread-stiffness variation e(theta): k'_E -> k'_E (1 + e(theta))."""

    _name = "stiffness_variation"
