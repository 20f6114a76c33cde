"""The rolling non-uniform tire on a uniformity machine (SPEC §5, §7): spindle forces,
their harmonics, and speed sweeps."""

from __future__ import annotations

import functools
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import InitVar, dataclass, field, fields
from typing import Any

import numpy as np
import pandas as pd
from tqdm import tqdm

from . import _tirering, units
from .errors import ConvergenceError, ParameterError, parameter_error, require_int, require_real
from .machine import Machine, resolve
from .nonuniformity import Runout, StiffnessVariation, Unbalance
from .tire import Tire
from .units import CONTACT_DEFAULTS as _CONTACT
from .units import KMH
from .units import ROLLING_DEFAULTS as _ROLLING

SIGNALS = ("fz", "fx", "my")
#: Solvers of :func:`speed_sweep`: time stepping (:func:`simulate`) or the linearised
#: frequency-domain model (:func:`steady_harmonics`).
METHODS = ("time", "fast")
#: Nominal load (N) of a run when neither ``load`` nor a Machine's load is given (SPEC §9).
NOMINAL_LOAD = 4000.0


@dataclass(frozen=True)
class Case:
    """One set of non-uniformities (all optional); ``mounting_angle`` (rad) or
    ``mounting_angle_deg`` (deg) is the rim angle at tire material angle theta = 0."""

    unbalance: Unbalance | None = None
    counterbalance: bool = False
    runout: Runout | None = None
    stiffness_variation: StiffnessVariation | None = None
    rim_runout: Runout | None = None
    mounting_angle: float = 0.0
    mounting_angle_deg: InitVar[float | None] = None

    def __post_init__(self, mounting_angle_deg: float | None) -> None:
        for name, kind in (
            ("unbalance", Unbalance),
            ("runout", Runout),
            ("stiffness_variation", StiffnessVariation),
            ("rim_runout", Runout),
        ):
            value = getattr(self, name)
            if value is not None and not isinstance(value, kind):
                raise parameter_error(name, value, f"a tirering.{kind.__name__} or None")
        if not isinstance(self.counterbalance, bool | np.bool_):
            raise parameter_error("counterbalance", self.counterbalance, "True or False")
        object.__setattr__(self, "counterbalance", bool(self.counterbalance))
        if self.counterbalance and self.unbalance is None:
            raise parameter_error("counterbalance", True, "False unless an unbalance is given")
        given = (
            self.mounting_angle
            if mounting_angle_deg is None or self.mounting_angle != 0.0
            else None
        )
        angle = units.angle("mounting_angle", given, mounting_angle_deg)
        object.__setattr__(self, "mounting_angle", angle)

    def check(self, tire: Tire, load: float) -> None:
        """Refuse a run-out (tread or rim) whose largest change of the radius (its mean,
        a uniform radius change, plus its deviation from the mean) is not below both the
        tread thickness h0 and the static deflection at ``load`` (N; SPEC §8). No contact
        is solved for a run-out below h0 and load / k_bz (a lower bound of the static
        deflection); only a larger one is compared with the flat-road static
        deflection at rest."""
        for name, runout in (("runout", self.runout), ("rim_runout", self.rim_runout)):
            if runout is None or not runout.cos:
                continue
            worst = max(
                [abs(runout.cos[0]) + runout.deviation()]
                + [runout.amplitude(k) for k in range(1, len(runout.cos))]
            )
            # the static deflection exceeds the rim springs' share load / k_bz (the
            # contact in series adds to it): below both bounds no solve is needed
            if worst < tire.h0 and worst < load / tire.k_bz:
                continue
            deflection = _static_deflection(tire, load)
            if worst < tire.h0 and worst < deflection:
                continue
            limit = min(tire.h0, deflection)
            # the mm hint only where the value is far beyond the limit (0.2 for 0.2 mm),
            # not for a run-out that is a little too large (13 mm against h0 = 12.5 mm)
            hint = f"; {units.length_hint(worst)}" if worst >= 4 * limit else ""
            raise parameter_error(
                f"{name}.amplitude",
                worst,
                f"< {limit:.4g} m, below the tread thickness h0 = {tire.h0:.4g} m and the"
                f" static deflection {deflection:.4g} m at {load:g} N{hint}",
            )

    @property
    def nonuniformity(self) -> _tirering.NonUniformity:
        """The case as the core's typed :class:`~tirering._tirering.NonUniformity`."""
        kw: dict[str, Any] = {
            "counterbalance": self.counterbalance,
            "mounting_angle": self.mounting_angle,
        }
        for key, series in (
            ("runout", self.runout),
            ("rim_runout", self.rim_runout),
            ("stiffness", self.stiffness_variation),
        ):
            if series is not None:
                kw[f"{key}_cos"] = list(series.cos)
                kw[f"{key}_sin"] = list(series.sin)
        if self.unbalance is not None:
            kw["unbalance_mass"] = self.unbalance.mass
            kw["unbalance_angle"] = self.unbalance.angle
            kw["unbalance_radius"] = self.unbalance.radius
        return _tirering.NonUniformity(**kw)


@functools.lru_cache(maxsize=32)
def _static_deflection(tire: Tire, load: float) -> float:
    """Static deflection R + h0 - R_l of the coupled state at rest (for magnitude checks)."""
    return static_state(tire, load, 0.0).deflection


class _Harmonics:
    """Harmonic tables of spindle forces; needs ``speed_kmh``, ``_harm`` and ``_pp``."""

    speed_kmh: float
    _harm: Mapping[str, tuple[float, np.ndarray, np.ndarray]]
    _pp: Mapping[str, float]

    def harmonics(self, name: str = "fz") -> pd.DataFrame:
        """Harmonics of ``fz``, ``fx`` or ``my``: columns order, amplitude (A_k >= 0),
        phase (p_k in [0, 2 pi), F = mean + sum A_k cos(k psi - p_k)) and
        peak_to_peak (= 2 A_k, the uniformity convention)."""
        _, amp, phase = self._harm[_signal(name)]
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
        return float(self._harm[_signal(name)][0])

    def peak_to_peak(self, name: str = "fz") -> float:
        """Overall peak-to-peak (max - min) of a signal over the analysed revolutions."""
        return float(self._pp[_signal(name)])

    def summary(self, n: int | None = None) -> dict[str, float]:
        """Flat row: ``speed_kmh`` and, for each signal s, ``s_mean``, ``s_pp`` (overall
        peak-to-peak), and for each order k = 1..n (default: every computed order)
        ``s_h{k}_pp`` (peak-to-peak of harmonic k = 2 A_k) and ``s_h{k}_phase`` (p_k, rad)."""
        row: dict[str, float] = {"speed_kmh": float(self.speed_kmh)}
        for s in SIGNALS:
            mean, amp, phase = self._harm[s]
            row[f"{s}_mean"] = float(mean)
            row[f"{s}_pp"] = float(self._pp[s])
            top = len(amp) if n is None else min(require_int("n", n, "an integer >= 1"), len(amp))
            for k in range(top):
                row[f"{s}_h{k + 1}_pp"] = float(2.0 * amp[k])
                row[f"{s}_h{k + 1}_phase"] = float(phase[k])
        return row


def _signal(name: Any) -> str:
    if name not in SIGNALS:
        raise parameter_error("name", name, f"one of {SIGNALS}")
    return str(name)


@dataclass(frozen=True, eq=False)
class SimulationResult(_Harmonics):
    """Spindle forces of a steady rolling run, ISO 8855 axes: ``fz`` up (radial force),
    ``fx`` forward (tangential force), ``my`` about +Y (N m), over the analysed whole
    revolutions; ``psi`` is the wheel angle omega t (0 when theta = 0 is at the
    contact centre). ``period`` is 1, or 2-4 when the steady state is a cycle of that
    many revolutions (a marginal trailing-edge node switching at the 1e-4 level): the
    analysed window is then whole cycles. ``discarded_revolutions`` counts the revolutions
    of a first run that stalled after a shooting jump and was run again without jumps
    (0 otherwise; ``revolutions`` counts the run kept)."""

    speed_kmh: float
    omega: float
    dt: float
    steps_per_rev: int
    revolutions: int
    first_analysed: int
    shooting_jumps: int
    period: int
    discarded_revolutions: int
    highest_mode_hz: float
    dt_max: float
    loaded_radius: float
    effective_radius: float
    time: np.ndarray = field(repr=False)
    fx: np.ndarray = field(repr=False)
    fz: np.ndarray = field(repr=False)
    my: np.ndarray = field(repr=False)
    x_b: np.ndarray = field(repr=False)
    z_b: np.ndarray = field(repr=False)
    theta_b: np.ndarray = field(repr=False)
    history_time: np.ndarray = field(repr=False)
    history_fz: np.ndarray = field(repr=False)
    history_fx: np.ndarray = field(repr=False)
    _harm: Mapping[str, tuple[float, np.ndarray, np.ndarray]] = field(repr=False)
    _pp: Mapping[str, float] = field(repr=False)
    iterations_per_step: float
    refreshes: int
    stepping_seconds: float
    drum_radius: float | None = None
    direction: str = "forward"

    @property
    def psi(self) -> np.ndarray:
        """Wheel angle |omega| t (rad) of each sample: rotation in the running direction
        (``omega`` is signed, < 0 in reverse)."""
        return abs(self.omega) * self.time

    @classmethod
    def from_core(
        cls, speed_kmh: float, setup: _tirering.StaticSetup, sim: _tirering.Simulation
    ) -> SimulationResult:
        """The result of the core's run ``sim`` on ``setup`` at ``speed_kmh``."""
        harm, pp = _harmonics_of(sim)
        spindle = {
            key: getattr(setup, key)
            for key in ("loaded_radius", "effective_radius", "drum_radius", "direction")
        }
        exclude = ("speed_kmh", *spindle)
        fields = units.core_fields(cls, sim, exclude=exclude)
        return cls(speed_kmh=speed_kmh, _harm=harm, _pp=pp, **fields, **spindle)

    def summary(self, n: int | None = None) -> dict[str, float]:
        """:meth:`_Harmonics.summary` with ``omega`` (rad/s) after ``speed_kmh``."""
        row = super().summary(n)
        return {"speed_kmh": row.pop("speed_kmh"), "omega": self.omega, **row}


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
    start: str = "periodic",
) -> dict[str, Any]:
    """Time-stepping options as the core reads them, within SPEC §8's bounds."""
    if start not in ("periodic", "static"):
        raise parameter_error("start", start, "'periodic' or 'static'")
    top = units.MAX_REVOLUTIONS
    revolutions = require_int(
        "revolutions", revolutions, f"an integer 1..{top}", lambda v: 1 <= v <= top
    )
    max_revolutions = require_int(
        "max_revolutions", max_revolutions, f"an integer 0..{top}", lambda v: 0 <= v <= top
    )
    if dt is not None:
        dt = require_real(
            "dt", dt, f"a time step >= {units.DT_MIN:g} s or None", lambda v: v >= units.DT_MIN
        )
    if not isinstance(contact, bool | np.bool_):
        raise parameter_error("contact", contact, "True or False")
    return {
        "dt": dt,
        "revolutions": revolutions,
        "steady_tol": require_real("steady_tol", steady_tol, "finite and > 0", lambda v: v > 0),
        "max_revolutions": max_revolutions,
        "n_harmonics": units.n_harmonics(n_harmonics),
        "with_contact": bool(contact),
        "n_max": units.n_max(n_max),
        "window": units.window(window),
        "node_spacing": units.node_spacing(node_spacing),
        "periodic_start": start == "periodic",
    }


def _check_steps(tire: Tire, speed_kmh: float, opts: Mapping[str, Any]) -> None:
    """Refuse a run whose analysed revolutions alone exceed SPEC §8's 10^7 time steps
    (the default dt is at most 1e-4 s), before anything is allocated."""
    dt = opts["dt"] if opts["dt"] is not None else 1e-4
    period = 2 * np.pi * tire.free_radius / (speed_kmh * KMH)
    steps = (opts["revolutions"] + 1) * period / dt
    if steps > units.MAX_STEPS:
        slowest = (
            (opts["revolutions"] + 1) * 2 * np.pi * tire.free_radius / (units.MAX_STEPS * dt * KMH)
        )
        raise parameter_error(
            "speed_kmh",
            speed_kmh,
            f">= {slowest:.3g} km/h with dt = {dt:g} s and {opts['revolutions']} analysed"
            f" revolutions (at most {units.MAX_STEPS:.0e} time steps per call)",
        )


def _n_harmonics(n: Any) -> int:
    return units.n_harmonics(n)


def _speed(speed_kmh: Any) -> float:
    return units.speed_kmh(speed_kmh)


def _load(load: Any) -> float:
    return require_real("load", load, "finite and > 0 N", lambda v: v > 0)


def _harmonics_of(
    core: _tirering.Simulation | _tirering.LinearResponse,
) -> tuple[dict[str, Any], dict[str, float]]:
    """Harmonics (mean, amplitudes, phases) and overall peak-to-peak per signal from a
    core result's ``{signal}_harmonics``."""
    harm: dict[str, Any] = {}
    pp: dict[str, float] = {}
    for s in SIGNALS:
        h = getattr(core, f"{s}_harmonics")
        harm[s] = (h.mean, h.amplitude, h.phase)
        pp[s] = h.peak_to_peak
    return harm, pp


def simulate_cases(
    tire: Tire,
    speed_kmh: float,
    cases: Sequence[Case],
    *,
    load: float | None = None,
    drum_radius: float | None = None,
    direction: str = "forward",
    machine: Machine | None = None,
    dt: float | None = None,
    revolutions: int = _ROLLING["revolutions"],
    steady_tol: float = _ROLLING["steady_tol"],
    max_revolutions: int = _ROLLING["max_revolutions"],
    n_harmonics: int = _ROLLING["n_harmonics"],
    contact: bool = _ROLLING["with_contact"],
    n_max: int = _CONTACT["n_max"],
    window: float = _CONTACT["window"],
    node_spacing: float = _CONTACT["node_spacing"],
    start: str = "periodic",
) -> list[SimulationResult | Exception]:
    """Simulate several non-uniformity cases at one speed, sharing the coupled setup,
    in parallel in the core. A failed case is returned as its exception; the others
    are kept. Input that is wrong for every case (tire, speed, load, options) raises.
    The machine keywords and ``load`` (default: the machine's, else 4000 N) are those of
    :func:`simulate`."""
    tire = units.tire(tire)
    speed = _speed(speed_kmh)
    mach, load = resolve(drum_radius, direction, machine, load, NOMINAL_LOAD)
    load = _load(load)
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
        start,
    )
    return _run_cases(tire, speed, cases, load, mach, opts)


def _run_cases(
    tire: Tire,
    speed: float,
    cases: Sequence[Case],
    load: float,
    mach: Mapping[str, Any],
    opts: Mapping[str, Any],
) -> list[SimulationResult | Exception]:
    """:func:`simulate_cases` on validated arguments (``opts`` from :func:`_options`)."""
    _check_steps(tire, speed, opts)
    if isinstance(cases, Case | str) or not isinstance(cases, Sequence):
        raise parameter_error("cases", cases, "a sequence of tirering.Case")
    if not cases:
        raise parameter_error("cases", cases, "at least one tirering.Case")
    checked: list[Case | Exception] = []
    for c in cases:
        if not isinstance(c, Case):
            raise parameter_error("cases", c, "a sequence of tirering.Case")
        try:
            c.check(tire, load)
            checked.append(c)
        except ParameterError as e:
            checked.append(e)
    valid = [c for c in checked if isinstance(c, Case)]
    if not valid:
        return [c for c in checked if isinstance(c, Exception)]
    setup, out = _tirering.simulate_cases(
        tire, load, speed * KMH, [c.nonuniformity for c in valid], **opts, **mach
    )
    results = iter(out)
    return [c if isinstance(c, Exception) else _one(speed, setup, next(results)) for c in checked]


def _one(
    speed: float, setup: _tirering.StaticSetup, r: _tirering.Simulation | Exception
) -> SimulationResult | Exception:
    return r if isinstance(r, Exception) else SimulationResult.from_core(speed, setup, r)


def simulate(
    tire: Tire,
    speed_kmh: float,
    load: float | None = None,
    *,
    unbalance: Unbalance | None = None,
    counterbalance: bool = False,
    runout: Runout | None = None,
    stiffness_variation: StiffnessVariation | None = None,
    rim_runout: Runout | None = None,
    mounting_angle: float = 0.0,
    mounting_angle_deg: float | None = None,
    drum_radius: float | None = None,
    direction: str = "forward",
    machine: Machine | None = None,
    dt: float | None = None,
    revolutions: int = _ROLLING["revolutions"],
    steady_tol: float = _ROLLING["steady_tol"],
    max_revolutions: int = _ROLLING["max_revolutions"],
    n_harmonics: int = _ROLLING["n_harmonics"],
    contact: bool = _ROLLING["with_contact"],
    n_max: int = _CONTACT["n_max"],
    window: float = _CONTACT["window"],
    node_spacing: float = _CONTACT["node_spacing"],
    start: str = "periodic",
) -> SimulationResult:
    """Spindle forces of the tire rolling at ``speed_kmh`` (0 < v <= 400 km/h) on a
    uniformity machine with a fixed spindle set for ``load`` (N; default the machine's,
    else 4000 N) with the uniform tire, on the flat road or a drum of radius
    ``drum_radius`` (m; the speed is then the drum surface speed), turning ``direction``
    ("forward" | "reverse", SPEC §10), or on ``machine`` (a :class:`~tirering.Machine`,
    instead of those two keywords).

    ``unbalance`` (with ``counterbalance=True`` a rim mass at its angle + pi,
    m_c R_c = m_a R_ua), ``runout`` (tread run-out), ``stiffness_variation``,
    ``rim_runout`` with ``mounting_angle`` (rad; or ``mounting_angle_deg``: the rim
    angle at tire theta = 0). A run-out must deviate from its mean by less than h0 and
    the static deflection; its mean is a uniform radius change (it shifts the mean
    forces, no harmonic). ``dt`` (s) defaults to min(1e-4, 1/360 rev, a tenth of the
    highest coupled belt period) and is rounded down to whole steps per revolution; a
    larger ``dt`` than that bound is a ParameterError. The analysed window is the last
    ``revolutions`` revolutions, each of whose harmonics 1..10 agrees to ``steady_tol`` (a
    fraction of the largest harmonic) with the revolution before it (3 revolutions at
    least). ``start="periodic"`` (default)
    starts the belt on the periodic motion the fast solver predicts and corrects that
    start by shooting (a Newton step on the periodic orbit at a revolution boundary,
    counted in ``shooting_jumps``) while the transient it removes is significant;
    ``start="static"`` starts it at rest in the static state (the same harmonics within
    ``steady_tol``, after more revolutions). ``contact=False`` leaves the belt on its rim
    springs alone (for checks)."""
    case = Case(
        unbalance,
        counterbalance,
        runout,
        stiffness_variation,
        rim_runout,
        mounting_angle,
        mounting_angle_deg,
    )
    (r,) = simulate_cases(
        tire,
        speed_kmh,
        [case],
        load=load,
        drum_radius=drum_radius,
        direction=direction,
        machine=machine,
        dt=dt,
        revolutions=revolutions,
        steady_tol=steady_tol,
        max_revolutions=max_revolutions,
        n_harmonics=n_harmonics,
        contact=contact,
        n_max=n_max,
        window=window,
        node_spacing=node_spacing,
        start=start,
    )
    if isinstance(r, Exception):
        raise r
    return r


def speed_sweep(
    tire: Tire,
    speeds_kmh: Iterable[float],
    load: float | None = None,
    *,
    cases: Mapping[str, Case] | None = None,
    unbalance: Unbalance | None = None,
    counterbalance: bool = False,
    runout: Runout | None = None,
    stiffness_variation: StiffnessVariation | None = None,
    rim_runout: Runout | None = None,
    mounting_angle: float = 0.0,
    mounting_angle_deg: float | None = None,
    drum_radius: float | None = None,
    direction: str = "forward",
    machine: Machine | None = None,
    method: str = "time",
    n_harmonics: int = _ROLLING["n_harmonics"],
    dt: float | None = None,
    revolutions: int = _ROLLING["revolutions"],
    steady_tol: float = _ROLLING["steady_tol"],
    max_revolutions: int = _ROLLING["max_revolutions"],
    contact: bool = _ROLLING["with_contact"],
    n_max: int = _CONTACT["n_max"],
    window: float = _CONTACT["window"],
    node_spacing: float = _CONTACT["node_spacing"],
    progress: bool = True,
) -> pd.DataFrame:
    """One row per speed (and per case, when ``cases`` maps names to :class:`Case`; a
    ``case`` column then names it), with the :meth:`SimulationResult.summary` columns:
    ``speed_kmh``, ``omega`` (time stepping only), and for s in fz, fx, my ``s_mean``,
    ``s_pp`` (overall peak-to-peak), ``s_h{k}_pp`` (harmonic peak-to-peak, 2 A_k, N or
    N m) and ``s_h{k}_phase`` (p_k, rad, SPEC §7) for every k = 1..``n_harmonics``; then
    ``ok`` and ``error``. Without ``cases``, the case keywords of :func:`simulate`
    describe the one case. ``method="time"`` steps in time (:func:`simulate`; the time
    options ``dt`` .. ``node_spacing`` apply), ``"fast"`` uses the linearised model
    (:func:`steady_harmonics`). A failed speed or case is recorded with ``ok=False`` and
    its ``error``; the others are kept. ``load``, ``drum_radius``, ``direction`` and
    ``machine`` as in :func:`simulate`."""
    tire = units.tire(tire)
    if method not in METHODS:
        raise parameter_error("method", method, f"one of {METHODS}")
    mach, load = resolve(drum_radius, direction, machine, load, NOMINAL_LOAD)
    load = _load(load)
    n_harmonics = _n_harmonics(n_harmonics)
    one = Case(
        unbalance,
        counterbalance,
        runout,
        stiffness_variation,
        rim_runout,
        mounting_angle,
        mounting_angle_deg,
    )
    if cases is not None:
        if one != Case():
            raise parameter_error("cases", "...", "either `cases` or case keywords, not both")
        if not isinstance(cases, Mapping) or not cases:
            raise parameter_error("cases", cases, "a non-empty mapping of name -> tirering.Case")
        for name, c in cases.items():
            if not isinstance(c, Case):
                raise parameter_error(f"cases[{name!r}]", c, "a tirering.Case")
        named = dict(cases)
    else:
        named = {"": one}
    if isinstance(speeds_kmh, str) or not isinstance(speeds_kmh, Iterable):
        raise parameter_error("speeds_kmh", speeds_kmh, "a sequence of speeds (km/h)")
    speeds = list(speeds_kmh)
    if not speeds:
        raise parameter_error("speeds_kmh", speeds, "at least one speed (km/h)")
    speeds = [units.speed_kmh(v, name=f"speeds_kmh[{i}]") for i, v in enumerate(speeds)]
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
    rows = []
    for speed in tqdm(speeds, desc="speed sweep", unit="speed", disable=not progress):
        results: list[Any]
        if method == "time":
            try:
                results = _run_cases(tire, speed, list(named.values()), load, mach, opts)
            except (ParameterError, ConvergenceError) as e:
                results = [e] * len(named)
        else:
            results = []
            for c in named.values():
                try:
                    results.append(_steady(tire, speed, load, c, n_harmonics, mach))
                except (ParameterError, ConvergenceError) as e:
                    results.append(e)
        for name, r in zip(named, results, strict=True):
            row: dict[str, Any] = {"case": name} if cases is not None else {}
            if isinstance(r, Exception):
                row.update({"speed_kmh": speed, "ok": False, "error": f"{type(r).__name__}: {r}"})
            else:
                row.update(r.summary())
                row.update({"ok": True, "error": ""})
            rows.append(row)
    return pd.DataFrame(rows)


@dataclass(frozen=True, eq=False)
class StaticState:
    """The coupled static state of the uniform tire on the fixed spindle (SPEC §5 setup).

    ``state["key"]`` reads the same values under the earlier dict keys (``speed`` is
    m/s there)."""

    load: float
    speed_kmh: float
    omega: float
    loaded_radius: float
    effective_radius: float
    deflection: float
    contact_length: float
    tangent_vertical_stiffness: float
    q0: np.ndarray = field(repr=False)
    contact_force: np.ndarray = field(repr=False)
    jacobian: np.ndarray = field(repr=False)
    coupled_frequencies_hz: np.ndarray = field(repr=False)
    drum_radius: float | None = None
    direction: str = "forward"

    @classmethod
    def from_core(
        cls, speed_kmh: float, free_radius: float, setup: _tirering.StaticSetup
    ) -> StaticState:
        """The state of the core's ``setup`` at ``speed_kmh`` of a tire of unloaded
        radius ``free_radius`` (m)."""
        fields = units.core_fields(cls, setup, exclude=("speed_kmh", "deflection"))
        deflection = free_radius - setup.loaded_radius
        return cls(speed_kmh=speed_kmh, deflection=deflection, **fields)

    @property
    def speed(self) -> float:
        """Speed (m/s)."""
        return self.speed_kmh * KMH

    def keys(self) -> list[str]:
        """The names ``state[...]`` accepts."""
        return ["speed", *(f.name for f in fields(self))]

    def __getitem__(self, key: str) -> Any:
        if key not in self.keys():
            raise KeyError(key)
        return getattr(self, key)

    def __contains__(self, key: object) -> bool:
        return key in self.keys()

    def __iter__(self) -> Iterator[str]:
        return iter(self.keys())


def static_state(
    tire: Tire,
    load: float | None = None,
    speed_kmh: float = 0.0,
    *,
    drum_radius: float | None = None,
    direction: str = "forward",
    machine: Machine | None = None,
    n_max: int = _CONTACT["n_max"],
    window: float = _CONTACT["window"],
    node_spacing: float = _CONTACT["node_spacing"],
) -> StaticState:
    """The coupled static state of the uniform tire on the fixed spindle (SPEC §5
    setup) at ``load`` (N) and ``speed_kmh`` (0..400 km/h): spindle height
    ``loaded_radius`` and ``deflection`` R + h0 - R_l (m), ``effective_radius`` (m),
    ``omega`` (rad/s), the static belt state ``q0`` = [x_b, z_b, theta_b], the contact
    force and Jacobian, the tangent vertical stiffness at the fixed spindle (N/m) and
    the coupled belt frequencies (Hz); on the flat road or the drum (``drum_radius``, m)
    / direction / machine given (``load`` defaults to the machine's, else 4000 N)."""
    mach, load = resolve(drum_radius, direction, machine, load, NOMINAL_LOAD)
    speed = units.speed_kmh(speed_kmh, allow_zero=True)
    setup = _tirering.rolling_setup(
        units.tire(tire),
        _load(load),
        speed * KMH,
        n_max=units.n_max(n_max),
        window=units.window(window),
        node_spacing=units.node_spacing(node_spacing),
        **mach,
    )
    return StaticState.from_core(speed, tire.free_radius, setup)


@dataclass(frozen=True, eq=False)
class SteadyHarmonics(_Harmonics):
    """Spindle-force harmonics from the linearised frequency-domain model (the fast
    solver of Monte-Carlo studies); same conventions as :class:`SimulationResult`."""

    speed_kmh: float
    _harm: Mapping[str, tuple[float, np.ndarray, np.ndarray]] = field(repr=False)
    _pp: Mapping[str, float] = field(repr=False)


def _steady(
    tire: Tire,
    speed: float,
    load: float,
    case: Case,
    n_harmonics: int,
    machine: Mapping[str, Any],
) -> SteadyHarmonics:
    case.check(tire, load)
    r = _tirering.linear_response(
        tire, load, speed * KMH, case.nonuniformity, n_harmonics=n_harmonics, **machine
    )
    harm, pp = _harmonics_of(r)
    return SteadyHarmonics(speed, harm, pp)


def steady_harmonics(
    tire: Tire,
    speed_kmh: float,
    load: float | None = None,
    *,
    unbalance: Unbalance | None = None,
    counterbalance: bool = False,
    runout: Runout | None = None,
    stiffness_variation: StiffnessVariation | None = None,
    rim_runout: Runout | None = None,
    mounting_angle: float = 0.0,
    mounting_angle_deg: float | None = None,
    n_harmonics: int = _ROLLING["n_harmonics"],
    drum_radius: float | None = None,
    direction: str = "forward",
    machine: Machine | None = None,
) -> SteadyHarmonics:
    """Steady spindle-force harmonics by the coupled model linearised about its static
    rolling state and solved per harmonic (milliseconds once the per-speed model is
    built and cached; within 1 % of :func:`simulate` for H1 at the paper's settings).
    Arguments as :func:`simulate`."""
    case = Case(
        unbalance,
        counterbalance,
        runout,
        stiffness_variation,
        rim_runout,
        mounting_angle,
        mounting_angle_deg,
    )
    mach, load = resolve(drum_radius, direction, machine, load, NOMINAL_LOAD)
    return _steady(
        units.tire(tire), _speed(speed_kmh), _load(load), case, _n_harmonics(n_harmonics), mach
    )
