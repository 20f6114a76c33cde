"""The rolling non-uniform tire on a uniformity machine (SPEC §5, §7): spindle forces,
their harmonics, and speed sweeps."""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from tqdm import tqdm

from . import _tirering
from .errors import ConvergenceError, ParameterError, parameter_error, require_int, require_real
from .nonuniformity import Runout, StiffnessVariation, Unbalance
from .tire import Tire

KMH = 1.0 / 3.6
SIGNALS = ("fz", "fx", "my")


@dataclass(frozen=True)
class Case:
    """One set of non-uniformities (all optional)."""

    unbalance: Unbalance | None = None
    counterbalance: bool = False
    runout: Runout | None = None
    stiffness_variation: StiffnessVariation | None = None
    rim_runout: Runout | None = None
    mounting_angle: float = 0.0

    def to_core(self) -> dict[str, Any]:
        d: dict[str, Any] = {"counterbalance": bool(self.counterbalance)}
        d["mounting_angle"] = require_real("mounting_angle", self.mounting_angle, "finite (rad)")
        for key, series in (
            ("runout", self.runout),
            ("rim", self.rim_runout),
            ("stiffness", self.stiffness_variation),
        ):
            if series is not None:
                d[f"{key}_cos"] = list(series.cos)
                d[f"{key}_sin"] = list(series.sin)
        if self.unbalance is not None:
            d["unbalance_mass"] = self.unbalance.mass
            d["unbalance_angle"] = self.unbalance.angle
            d["unbalance_radius"] = self.unbalance.radius
        elif self.counterbalance:
            raise parameter_error("counterbalance", True, "False unless an unbalance is given")
        return d


class _Harmonics:
    """Harmonic tables of spindle forces; needs ``_harm`` and ``_pp``."""

    _harm: Mapping[str, tuple[float, np.ndarray, np.ndarray]]
    _pp: Mapping[str, float]

    def harmonics(self, name: str = "fz") -> pd.DataFrame:
        """Harmonics of ``fz``, ``fx`` or ``my``: columns order, amplitude (A_k >= 0),
        phase (p_k in [0, 2 pi), F = mean + sum A_k cos(k psi - p_k)) and
        peak_to_peak (= 2 A_k, the uniformity convention)."""
        if name not in SIGNALS:
            raise parameter_error("name", name, f"one of {SIGNALS}")
        _, amp, phase = self._harm[name]
        return pd.DataFrame(
            {
                "order": np.arange(1, len(amp) + 1),
                "amplitude": amp,
                "phase": phase,
                "peak_to_peak": 2.0 * amp,
            }
        )

    def mean(self, name: str = "fz") -> float:
        """Mean of a signal over the analysed revolutions."""
        return float(self._harm[name][0])

    def peak_to_peak(self, name: str = "fz") -> float:
        """Overall peak-to-peak (max - min) of a signal over the analysed revolutions."""
        return float(self._pp[name])


@dataclass(frozen=True)
class SimulationResult(_Harmonics):
    """Spindle forces of a steady rolling run, ISO 8855 axes: ``fz`` up (radial force),
    ``fx`` forward (tangential force), ``my`` about +Y (N m), over the analysed whole
    revolutions; ``psi`` is the wheel angle omega t (0 when theta = 0 is at the
    contact centre)."""

    speed_kmh: float
    omega: float
    dt: float
    steps_per_rev: int
    revolutions: int
    first_analysed: int
    highest_mode_hz: float
    dt_max: float
    loaded_radius: float
    effective_radius: float
    time: np.ndarray
    fx: np.ndarray
    fz: np.ndarray
    my: np.ndarray
    x_b: np.ndarray
    z_b: np.ndarray
    theta_b: np.ndarray
    history_time: np.ndarray
    history_fz: np.ndarray
    history_fx: np.ndarray
    _harm: Mapping[str, tuple[float, np.ndarray, np.ndarray]]
    _pp: Mapping[str, float]
    iterations_per_step: float
    refreshes: int
    stepping_seconds: float

    @property
    def psi(self) -> np.ndarray:
        """Wheel angle omega t (rad) of each sample."""
        return self.omega * self.time

    def summary(self, n: int = 10) -> dict[str, float]:
        """Flat row: for each signal s, ``s_mean``, ``s_pp`` (overall peak-to-peak),
        ``s_h{k}_pp`` (peak-to-peak of harmonic k = 2 A_k) and ``s_h1_phase`` (rad)."""
        row: dict[str, float] = {"speed_kmh": self.speed_kmh, "omega": self.omega}
        for s in SIGNALS:
            mean, amp, phase = self._harm[s]
            row[f"{s}_mean"] = float(mean)
            row[f"{s}_pp"] = float(self._pp[s])
            for k in range(min(n, len(amp))):
                row[f"{s}_h{k + 1}_pp"] = float(2.0 * amp[k])
            row[f"{s}_h1_phase"] = float(phase[0])
        return row


def _options(
    dt: float | None,
    revolutions: int,
    steady_tol: float,
    max_revolutions: int,
    n_harmonics: int,
    contact: bool,
    n_max: int,
    window: float,
    node_spacing: float,
) -> dict[str, Any]:
    for name, v in (
        ("revolutions", revolutions),
        ("max_revolutions", max_revolutions),
        ("n_harmonics", n_harmonics),
        ("n_max", n_max),
    ):
        require_int(name, v, "a non-negative integer", lambda v: v >= 0)
    if dt is not None and (isinstance(dt, bool) or not isinstance(dt, int | float)):
        raise parameter_error("dt", dt, "a positive number of seconds or None")
    return {
        "dt": None if dt is None else float(dt),
        "revolutions": revolutions,
        "steady_tol": float(steady_tol),
        "max_revolutions": max_revolutions,
        "n_harmonics": n_harmonics,
        "with_contact": bool(contact),
        "n_max": n_max,
        "window": float(window),
        "node_spacing": float(node_spacing),
    }


def _speed(speed_kmh: Any) -> float:
    return require_real("speed_kmh", speed_kmh, "finite and > 0 km/h", lambda v: v > 0)


def _harmonics_of(d: Mapping[str, Any]) -> tuple[dict[str, Any], dict[str, float]]:
    """Harmonics (mean, amplitudes, phases) and overall peak-to-peak from a core dict."""
    harm = {s: (d[f"{s}_mean"], d[f"{s}_amplitude"], d[f"{s}_phase"]) for s in SIGNALS}
    pp = dict(zip(("fx", "fz", "my"), (float(x) for x in d["peak_to_peak"]), strict=True))
    return harm, pp


def _result(speed_kmh: float, setup: Mapping[str, Any], d: Mapping[str, Any]) -> SimulationResult:
    harm, pp = _harmonics_of(d)
    return SimulationResult(
        speed_kmh=speed_kmh,
        omega=d["omega"],
        dt=d["dt"],
        steps_per_rev=d["steps_per_rev"],
        revolutions=d["revolutions"],
        first_analysed=d["first_analysed"],
        highest_mode_hz=d["highest_mode_hz"],
        dt_max=d["dt_max"],
        loaded_radius=setup["loaded_radius"],
        effective_radius=setup["effective_radius"],
        time=d["time"],
        fx=d["fx"],
        fz=d["fz"],
        my=d["my"],
        x_b=d["x_b"],
        z_b=d["z_b"],
        theta_b=d["theta_b"],
        history_time=d["history_time"],
        history_fz=d["history_fz"],
        history_fx=d["history_fx"],
        _harm=harm,
        _pp=pp,
        iterations_per_step=d["iterations_per_step"],
        refreshes=d["refreshes"],
        stepping_seconds=d["stepping_seconds"],
    )


def simulate_cases(
    tire: Tire,
    speed_kmh: float,
    cases: Sequence[Case],
    *,
    load: float = 4000.0,
    dt: float | None = None,
    revolutions: int = 2,
    steady_tol: float = 1e-4,
    max_revolutions: int = 400,
    n_harmonics: int = 10,
    contact: bool = True,
    n_max: int = 100,
    window: float = 0.4,
    node_spacing: float = 0.002,
) -> list[SimulationResult | Exception]:
    """Simulate several non-uniformity cases at one speed, sharing the coupled setup,
    in parallel in the core. A failed case is returned as its exception; the others
    are kept."""
    speed = _speed(speed_kmh)
    opts = _options(
        dt,
        revolutions,
        steady_tol,
        max_revolutions,
        n_harmonics,
        contact,
        n_max,
        window,
        node_spacing,
    )
    setup, out = _tirering.simulate_cases(
        tire, float(load), speed * KMH, [c.to_core() for c in cases], **opts
    )
    return [_result(speed, setup, d) if d["ok"] else d["exception"] for d in out]


def simulate(
    tire: Tire,
    speed_kmh: float,
    load: float = 4000.0,
    *,
    unbalance: Unbalance | None = None,
    counterbalance: bool = False,
    runout: Runout | None = None,
    stiffness_variation: StiffnessVariation | None = None,
    rim_runout: Runout | None = None,
    mounting_angle: float = 0.0,
    dt: float | None = None,
    revolutions: int = 2,
    steady_tol: float = 1e-4,
    max_revolutions: int = 400,
    n_harmonics: int = 10,
    contact: bool = True,
    n_max: int = 100,
    window: float = 0.4,
    node_spacing: float = 0.002,
) -> SimulationResult:
    """Spindle forces of the tire rolling at ``speed_kmh`` on a uniformity machine with a
    fixed spindle set for ``load`` (N) with the uniform tire.

    ``unbalance`` (with ``counterbalance=True`` a rim mass at its angle + pi,
    m_c R_c = m_a R_ua), ``runout`` (tread run-out), ``stiffness_variation``,
    ``rim_runout`` with ``mounting_angle`` (rim angle at tire theta = 0). ``dt`` (s)
    defaults to min(1e-4, 1/360 rev, a tenth of the highest coupled belt period) and is
    rounded down to whole steps per revolution; a larger ``dt`` than that bound is a
    ParameterError. The run stops once the harmonics of two consecutive revolutions
    agree to ``steady_tol``; then ``revolutions`` more are analysed. ``contact=False``
    leaves the belt on its rim springs alone (for checks)."""
    case = Case(unbalance, counterbalance, runout, stiffness_variation, rim_runout, mounting_angle)
    (r,) = simulate_cases(
        tire,
        speed_kmh,
        [case],
        load=load,
        dt=dt,
        revolutions=revolutions,
        steady_tol=steady_tol,
        max_revolutions=max_revolutions,
        n_harmonics=n_harmonics,
        contact=contact,
        n_max=n_max,
        window=window,
        node_spacing=node_spacing,
    )
    if isinstance(r, Exception):
        raise r
    return r


def speed_sweep(
    tire: Tire,
    speeds_kmh: Iterable[float],
    load: float = 4000.0,
    *,
    cases: Mapping[str, Case] | None = None,
    progress: bool = True,
    **case_and_options: Any,
) -> pd.DataFrame:
    """One row per speed (and per case, when ``cases`` maps names to :class:`Case`),
    with :meth:`SimulationResult.summary` columns: ``*_pp`` are peak-to-peak values,
    ``*_h{k}_pp`` harmonic peak-to-peak (2 A_k), ``*_h1_phase`` in rad. Without
    ``cases``, the keyword arguments of :func:`simulate` describe the one case. A
    failed speed is recorded with ``ok=False`` and its ``error``."""
    case_keys = {
        "unbalance",
        "counterbalance",
        "runout",
        "stiffness_variation",
        "rim_runout",
        "mounting_angle",
    }
    case_kw = {k: v for k, v in case_and_options.items() if k in case_keys}
    opts = {k: v for k, v in case_and_options.items() if k not in case_keys}
    named = dict(cases) if cases is not None else {"": Case(**case_kw)}
    if cases is not None and case_kw:
        raise parameter_error(next(iter(case_kw)), "...", "either `cases` or case keywords")
    rows = []
    speeds = [float(s) for s in speeds_kmh]
    for speed in tqdm(speeds, desc="speed sweep", unit="speed", disable=not progress):
        try:
            results: list[Any] = simulate_cases(
                tire, speed, list(named.values()), load=load, **opts
            )
        except (ParameterError, ConvergenceError) as e:
            results = [e] * len(named)
        for name, r in zip(named, results, strict=True):
            row: dict[str, Any] = {"case": name} if cases is not None else {}
            if isinstance(r, Exception):
                row.update({"speed_kmh": speed, "ok": False, "error": f"{type(r).__name__}: {r}"})
            else:
                row.update(r.summary())
                row["ok"] = True
            rows.append(row)
    return pd.DataFrame(rows)


def static_state(tire: Tire, load: float = 4000.0, speed_kmh: float = 0.0, **options: Any) -> dict:
    """The coupled static state of the uniform tire on the fixed spindle (SPEC §5
    setup): spindle height ``loaded_radius``, ``effective_radius``, ``omega``, the
    static belt state ``q0`` = [x_b, z_b, theta_b], the contact Jacobian, the tangent
    vertical stiffness at the fixed spindle (N/m) and the coupled belt frequencies (Hz)."""
    speed = require_real("speed_kmh", speed_kmh, "finite and >= 0 km/h", lambda v: v >= 0)
    return dict(_tirering.rolling_setup(tire, float(load), speed * KMH, **options))


@dataclass(frozen=True)
class SteadyHarmonics(_Harmonics):
    """Spindle-force harmonics from the linearised frequency-domain model (the fast
    solver of Monte-Carlo studies); same conventions as :class:`SimulationResult`."""

    speed_kmh: float
    _harm: Mapping[str, tuple[float, np.ndarray, np.ndarray]]
    _pp: Mapping[str, float]


def steady_harmonics(
    tire: Tire,
    speed_kmh: float,
    load: float = 4000.0,
    *,
    unbalance: Unbalance | None = None,
    counterbalance: bool = False,
    runout: Runout | None = None,
    stiffness_variation: StiffnessVariation | None = None,
    rim_runout: Runout | None = None,
    mounting_angle: float = 0.0,
    n_harmonics: int = 10,
) -> SteadyHarmonics:
    """Steady spindle-force harmonics by the coupled model linearised about its static
    rolling state and solved per harmonic (milliseconds once the per-speed model is
    built and cached; within 1 % of :func:`simulate` for H1 at the paper's settings)."""
    case = Case(unbalance, counterbalance, runout, stiffness_variation, rim_runout, mounting_angle)
    d = _tirering.linear_response(
        tire, float(load), _speed(speed_kmh) * KMH, case.to_core(), n_harmonics=n_harmonics
    )
    harm, pp = _harmonics_of(d)
    return SteadyHarmonics(float(speed_kmh), harm, pp)
