"""Units and plausibility bounds of user-facing magnitudes (SPEC §1, §8), in one place.

Speeds enter the API in km/h only through arguments named ``*_kmh``; angles in rad
unless a keyword or a column says ``deg``. A magnitude that only makes sense in another
unit (a run-out of 0.5 "m", an angle of 90 "rad") is refused with a hint at the unit
instead of being guessed.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any

from . import _tirering
from .errors import parameter_error, require_int, require_real

#: m/s per km/h.
KMH = 1.0 / 3.6
#: Highest speed (km/h) a rolling run, a sweep or a study accepts: above any tire's
#: rated speed (passenger tires are rated up to 300+ km/h).
SPEED_KMH_MAX = 400.0
#: Heaviest unbalance mass (kg) accepted: a wheel-balance weight is grams to ~0.2 kg
#: (the core's bound, limits.rs).
UNBALANCE_MASS_MAX = float(_tirering.LIMITS["MAX_UNBALANCE_MASS"])
#: Largest radius (m) an unbalance mass may sit at (the core's bound, limits.rs).
UNBALANCE_RADIUS_MAX = float(_tirering.LIMITS["MAX_UNBALANCE_RADIUS"])
TWO_PI = 2.0 * math.pi


def speed_kmh(
    value: Any, *, name: str = "speed_kmh", allow_zero: bool = False, maximum: float | None = None
) -> float:
    """``value`` as a speed in km/h: finite, > 0 (>= 0 with ``allow_zero``) and at
    most :data:`SPEED_KMH_MAX` (or ``maximum``, km/h); otherwise a ParameterError."""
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


def core_fields(cls: Any, core: object, exclude: tuple[str, ...] = ()) -> dict[str, Any]:
    """The values of the dataclass ``cls``'s public fields read from the same-named
    getters of a core result pyclass (the one place a result crosses the seam; a
    field the core adds appears by adding it to ``cls``)."""
    return {
        f.name: getattr(core, f.name)
        for f in dataclasses.fields(cls)
        if f.init and not f.name.startswith("_") and f.name not in exclude
    }


def length_hint(value: float) -> str:
    """The hint for a length ``value`` (m) that looks like one in mm."""
    return f"{value:g} looks like mm: give metres, {value:g}e-3"


# ---------------------------------------------------------------- size bounds (SPEC §8)
# The core's (``rust/tirering-core/src/limits.rs``, exported as ``_tirering.LIMITS``),
# checked in Python before the core allocates anything.

#: The core's size bounds by their constant names (``MIN_N_MAX``, ``MAX_STEPS`` ...).
LIMITS: Mapping[str, Any] = MappingProxyType(dict(_tirering.LIMITS))
#: Modes of the kernel and the contact (a frequency listing may start at 0).
N_MAX_KERNEL = (LIMITS["MIN_N_MAX"], LIMITS["MAX_N_MAX"])
N_MAX_LISTING = (0, LIMITS["MAX_N_LISTING"])
#: Arc length R dphi between contact nodes (m).
NODE_SPACING = (LIMITS["MIN_NODE_SPACING"], LIMITS["MAX_NODE_SPACING"])
#: Largest half-width of the contact window (rad).
WINDOW_MAX = math.pi / 2
#: Harmonic orders reported.
HARMONICS = (1, LIMITS["MAX_HARMONICS"])
#: Smallest time step (s) and most time steps of one call.
DT_MIN = LIMITS["MIN_DT"]
MAX_STEPS = LIMITS["MAX_STEPS"]
#: Most Newton iterations of one contact solve.
MAX_ITERATIONS = LIMITS["MAX_ITERATIONS"]
#: Most revolutions of one rolling run (transient and analysed).
MAX_REVOLUTIONS = LIMITS["MAX_REVOLUTIONS"]

# ---------------------------------------------------------------- option defaults
#: Defaults of the contact options (window, node_spacing, n_max, tread_moment, tol,
#: max_iterations, method, drum_radius, direction), from the core's
#: ``ContactOptions::default()``.
CONTACT_DEFAULTS: Mapping[str, Any] = MappingProxyType(dict(_tirering.CONTACT_DEFAULTS))
#: Defaults of the time-stepping options (dt, revolutions, steady_tol,
#: max_revolutions, n_harmonics, with_contact, periodic_start), from the core's
#: ``RollingOptions::default()``.
ROLLING_DEFAULTS: Mapping[str, Any] = MappingProxyType(dict(_tirering.ROLLING_DEFAULTS))


def n_max(value: Any, bounds: tuple[int, int] = N_MAX_KERNEL, name: str = "n_max") -> int:
    """A mode-number bound within ``bounds``."""
    lo, hi = bounds
    return require_int(name, value, f"an integer {lo}..{hi}", lambda v: lo <= v <= hi)


def window(value: Any) -> float:
    """Half-width of the contact node window (rad), 0 < window <= pi/2."""
    return require_real("window", value, "0 < window <= pi/2 rad", lambda v: 0 < v <= WINDOW_MAX)


def node_spacing(value: Any) -> float:
    """Largest arc length between contact nodes (m), within :data:`NODE_SPACING`."""
    lo, hi = NODE_SPACING
    return require_real(
        "node_spacing", value, f"{lo:g} <= node_spacing <= {hi:g} m", lambda v: lo <= v <= hi
    )


def n_harmonics(value: Any) -> int:
    """Number of harmonic orders reported, within :data:`HARMONICS`."""
    lo, hi = HARMONICS
    return require_int("n_harmonics", value, f"an integer {lo}..{hi}", lambda v: lo <= v <= hi)


def tire(value: Any) -> Any:
    """``value`` if it is a :class:`tirering.Tire`, else a ParameterError."""
    from .tire import Tire

    if not isinstance(value, Tire):
        raise parameter_error("tire", type(value).__name__, "a tirering.Tire")
    return value


def max_omega(tire: Any) -> float:
    """Highest spin (rad/s) accepted for ``tire``: :data:`SPEED_KMH_MAX` at the ring
    radius R (a little above that speed at the tread)."""
    return SPEED_KMH_MAX * KMH / float(tire.R)
