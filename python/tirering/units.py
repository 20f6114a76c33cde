"""Units and plausibility bounds of user-facing magnitudes (SPEC §1, §8), in one place.

Speeds enter the API in km/h only through arguments named ``*_kmh``; angles in rad
unless a keyword or a column says ``deg``. A magnitude that only makes sense in another
unit (a run-out of 0.5 "m", an angle of 90 "rad") is refused with a hint at the unit
instead of being guessed.
"""

from __future__ import annotations

import math
from typing import Any

from .errors import parameter_error, require_real

#: m/s per km/h.
KMH = 1.0 / 3.6
#: Highest speed (km/h) a rolling run, a sweep or a study accepts: above any tire's
#: rated speed (passenger tires are rated up to 300+ km/h).
SPEED_KMH_MAX = 400.0
#: Heaviest unbalance mass (kg) accepted: a wheel-balance weight is grams to ~0.2 kg.
UNBALANCE_MASS_MAX = 1.0
TWO_PI = 2.0 * math.pi


def speed_kmh(
    value: Any, *, name: str = "speed_kmh", allow_zero: bool = False, maximum: float | None = None
) -> float:
    """``value`` as a speed in km/h: finite, > 0 (>= 0 with ``allow_zero``) and at
    most :data:`SPEED_KMH_MAX` (or ``maximum``); otherwise a ParameterError."""
    top = SPEED_KMH_MAX if maximum is None else maximum
    low = ">= 0" if allow_zero else "> 0"
    return require_real(
        name,
        value,
        f"{low} and <= {top:g} km/h",
        (lambda v: 0 <= v <= top) if allow_zero else (lambda v: 0 < v <= top),
    )


def angle(name: str, value: Any = None, degrees: Any = None) -> float:
    """An angle in rad from ``value`` (rad) or ``degrees`` (deg), not both. A value in
    rad with |value| > 2 pi is refused with a hint: degrees are given explicitly."""
    if value is not None and degrees is not None:
        raise parameter_error(f"{name}_deg", degrees, f"not together with `{name}` (rad)")
    if degrees is not None:
        return math.radians(require_real(f"{name}_deg", degrees, "finite (deg)"))
    if value is None:
        return 0.0
    v = require_real(name, value, "finite (rad)")
    if abs(v) > TWO_PI:
        raise parameter_error(
            name,
            value,
            f"|{name}| <= 2 pi rad ({value!r} looks like degrees: pass"
            f" `{name.rsplit('.', 1)[-1]}_deg={value!r}`"
            f" or {math.radians(v):.6g} rad)",
        )
    return v


def length_hint(value: float) -> str:
    """The hint for a length in m that looks like one in mm."""
    return f"{value:g} looks like mm: give metres, {value:g}e-3"
