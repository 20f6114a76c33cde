"""Tire-wheel assembly: match mounting (the rim angle that cancels or minimises the
first-order run-out / RFV of the assembly) and balancing (the counterweight)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .errors import parameter_error
from .tire import Tire


def match_mounting(tire_runout: Any, rim_runout: Any, order: int = 1) -> float:
    """Mounting angle theta_m (rad, rim angle at tire theta = 0) that minimises the
    assembly run-out of ``order`` (and so its RFV harmonic): the rim's high point of
    that order placed opposite the tire's."""

    def coeff(r: Any) -> complex:
        # c cos(k theta) + s sin(k theta) = Re[(c - i s) e^{i k theta}]
        return complex(r.cos[order], -r.sin[order]) if order < len(r.cos) else 0j

    a_t, a_r = coeff(tire_runout), coeff(rim_runout)
    if a_t == 0 or a_r == 0:
        return 0.0
    # assembly coefficient a_t + a_r e^{i k theta_m} (rim shifted by theta_m); make the
    # two anti-parallel: k theta_m = arg(a_t) - arg(a_r) + pi
    return float(((np.angle(a_t) - np.angle(a_r) + np.pi) / order) % (2 * np.pi / order))


def balance(mass: float, angle: float, radius: float, rim_radius: float) -> tuple[float, float]:
    """Counterweight (kg, rim angle rad) that cancels a tread unbalance ``mass`` (kg) at
    ``angle`` (rad) and ``radius`` (m) with a weight on ``rim_radius`` (m): m_c R_c =
    m_a R_ua, opposite."""
    return mass * radius / rim_radius, (angle + math.pi) % (2 * math.pi)


def match_mounting_rfv(
    tire: Tire,
    speed_kmh: float,
    tire_runout: Any,
    rim_runout: Any,
    *,
    load: float = 4000.0,
    unbalance: Any = None,
    counterbalance: bool = False,
    signal: str = "fz",
    steps: int = 360,
) -> tuple[float, float]:
    """Mounting angle (rad) that minimises the predicted H1 peak-to-peak of ``signal``
    (default the RFV) at ``speed_kmh`` for the given tire and rim run-out and optional
    unbalance, by a scan of ``steps`` angles with the fast solver refined by a parabola
    through the best three, at ``load`` (N). Returns (angle, H1 peak-to-peak at it)."""
    from .rolling import steady_harmonics

    if isinstance(steps, bool) or not isinstance(steps, int) or steps < 8:
        raise parameter_error("steps", steps, "an integer >= 8")

    def h1(m: float) -> float:
        r = steady_harmonics(
            tire,
            speed_kmh,
            load,
            runout=tire_runout,
            rim_runout=rim_runout,
            mounting_angle=m,
            unbalance=unbalance,
            counterbalance=counterbalance,
            n_harmonics=1,
        )
        return float(r.harmonics(signal).peak_to_peak[0])

    grid = 2 * np.pi * np.arange(steps) / steps
    vals = np.array([h1(m) for m in grid])
    i = int(np.argmin(vals))
    y0, y1, y2 = vals[i - 1], vals[i], vals[(i + 1) % steps]
    denom = y0 - 2 * y1 + y2
    shift = 0.5 * (y0 - y2) / denom if denom > 0 else 0.0
    best = float((grid[i] + shift * 2 * np.pi / steps) % (2 * np.pi))
    return best, min(h1(best), float(y1))
