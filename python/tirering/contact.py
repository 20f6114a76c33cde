"""Contact of the flexible ring with the flat road or a drum (SPEC §4, §10): contact
solve, load–deflection table and the tread law on its own."""

from __future__ import annotations

import inspect
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from . import _tirering, units
from .errors import parameter_error, require_int, require_real
from .machine import Machine, check_drum_radius, resolve
from .tire import Tire
from .units import CONTACT_DEFAULTS as _DEFAULTS
from .units import KMH

#: Contact solution methods: Newton (the default) or plain substitution (SPEC §4).
METHODS = ("newton", "substitution")


@dataclass(frozen=True, eq=False)
class ContactResult:
    """A converged contact solution. Resultants in ISO 8855 axes: ``fz`` up (the
    load), ``fx`` forward (rolling resistance gives fx < 0), ``my`` about +Y (the
    forward-spin sense) about the ring centre. Node arrays run over the window
    angles ``phi`` (rad; the leading edge is at phi < 0 forward, phi > 0 in reverse).
    ``drum_radius`` (m, None: flat road) and ``direction`` name the machine; ``omega``
    is signed (< 0 in reverse)."""

    fz: float
    fx: float
    my: float
    omega: float
    deflection: float
    loaded_radius: float
    effective_radius: float
    contact_length: float
    phi_entry: float
    phi_exit: float
    entry_shear: float
    drum_radius: float | None
    direction: str
    iterations: int
    total_iterations: int
    residual: float
    ds: float
    width: float
    phi: np.ndarray = field(repr=False)
    line_load: np.ndarray = field(repr=False)
    u_b: np.ndarray = field(repr=False)
    v_b: np.ndarray = field(repr=False)
    beta: np.ndarray = field(repr=False)
    u_s: np.ndarray = field(repr=False)
    v_s: np.ndarray = field(repr=False)
    f_n: np.ndarray = field(repr=False)
    f_t: np.ndarray = field(repr=False)
    active: np.ndarray = field(repr=False)

    @classmethod
    def from_core(cls, solution: _tirering.ContactSolution, width: float) -> ContactResult:
        """The result of the core's solution (every field read by its name) on a ring
        of ``width`` (m)."""
        return cls(width=width, **units.core_fields(cls, solution, exclude=("width",)))

    @property
    def x(self) -> np.ndarray:
        """Arc position of each node's stuck tip along the road (or the drum surface)
        from the contact centre, R_e phi (m, model x: rearward +)."""
        return self.effective_radius * self.phi

    @property
    def pressure(self) -> np.ndarray:
        """Contact pressure, line load / ring width (Pa)."""
        return self.line_load / self.width

    @property
    def pressure_centre(self) -> float:
        """Load-weighted mean node angle (rad); < 0 means shifted to the leading edge."""
        return float(np.sum(self.phi * self.line_load) / np.sum(self.line_load))

    def to_frame(self) -> pd.DataFrame:
        """One row per node: phi, x, line_load, pressure, displacements, tread forces, active."""
        return pd.DataFrame(
            {
                "phi": self.phi,
                "x": self.x,
                "line_load": self.line_load,
                "pressure": self.pressure,
                "u_b": self.u_b,
                "v_b": self.v_b,
                "beta": self.beta,
                "u_s": self.u_s,
                "v_s": self.v_s,
                "f_n": self.f_n,
                "f_t": self.f_t,
                "active": self.active,
            }
        )


def solve_contact(
    tire: Tire,
    load: float | None = None,
    *,
    loaded_radius: float | None = None,
    omega: float | None = None,
    speed_kmh: float | None = None,
    effective_radius: float | None = None,
    n_max: int = _DEFAULTS["n_max"],
    window: float = _DEFAULTS["window"],
    node_spacing: float = _DEFAULTS["node_spacing"],
    tread_moment: bool = _DEFAULTS["tread_moment"],
    method: str = _DEFAULTS["method"],
    tol: float = _DEFAULTS["tol"],
    max_iterations: int = _DEFAULTS["max_iterations"],
    drum_radius: float | None = None,
    direction: str = "forward",
    machine: Machine | None = None,
) -> ContactResult:
    """Contact of the standalone ring (rim fixed, modes n >= 0) with the flat road or a
    drum of radius ``drum_radius`` (m), turning ``direction`` ("forward" | "reverse"); or
    give a :class:`~tirering.Machine` as ``machine`` (not both; its load is used when
    neither ``load`` nor ``loaded_radius`` is given).

    Give ``load`` (N; load control) or ``loaded_radius`` (m; displacement control; on a drum
    along the line of centres), and the spin as ``omega`` (rad/s, default 0; a magnitude,
    ``direction`` gives its sense) or ``speed_kmh`` (omega = V / R_e solved as a fixed
    point; V is the drum surface speed on a drum). R_e is solved so that the tread enters
    the contact unsheared, unless ``effective_radius`` (m) prescribes it. ``tol`` (m) bounds
    the last Newton step's max|dU|. ``node_spacing`` is
    the largest arc length R dphi between nodes (m, within :data:`units.NODE_SPACING`),
    ``window`` the half-width of the node window (rad). ``method="substitution"`` runs
    plain substitution, which diverges for realistic tread stiffness (kept to show it).
    Raises ParameterError for bad input (including loads that lift off or bottom out the
    tread) and ConvergenceError.
    """
    tire = units.tire(tire)
    kwargs, machine_load = resolve(drum_radius, direction, machine, load)
    if loaded_radius is None:
        load = machine_load
    if (load is None) == (loaded_radius is None):
        raise parameter_error(
            "load", load, "exactly one of `load` (N) and `loaded_radius` (m), a finite number"
        )
    if load is not None:
        kwargs["load"] = require_real("load", load, "finite and > 0 N", lambda v: v > 0)
    if loaded_radius is not None:
        kwargs["loaded_radius"] = require_real(
            "loaded_radius", loaded_radius, "finite and > 0 m", lambda v: v > 0
        )
    if omega is not None and speed_kmh is not None:
        raise parameter_error("speed_kmh", speed_kmh, "not together with omega")
    if omega is not None:
        top = units.max_omega(tire)
        kwargs["omega"] = require_real(
            "omega", omega, f"finite, >= 0 and <= {top:.4g} rad/s", lambda v: 0 <= v <= top
        )
    if speed_kmh is not None and units.speed_kmh(speed_kmh, allow_zero=True) > 0:
        kwargs["speed"] = units.speed_kmh(speed_kmh) * KMH  # 0 km/h: at rest, as omitted
    if effective_radius is not None:
        kwargs["effective_radius"] = require_real(
            "effective_radius", effective_radius, "finite and > 0 m", lambda v: v > 0
        )
    n_max = units.n_max(n_max)
    max_iterations = require_int(
        "max_iterations",
        max_iterations,
        f"an integer 1..{units.MAX_ITERATIONS}",
        lambda v: 1 <= v <= units.MAX_ITERATIONS,
    )
    if not isinstance(tread_moment, bool | np.bool_):
        raise parameter_error("tread_moment", tread_moment, "True or False")
    if method not in METHODS:
        raise parameter_error("method", method, f"one of {METHODS}")
    solution = _tirering.solve_contact(
        tire,
        window=units.window(window),
        node_spacing=units.node_spacing(node_spacing),
        n_max=n_max,
        tread_moment=bool(tread_moment),
        tol=require_real("tol", tol, "finite and > 0", lambda v: v > 0),
        max_iterations=max_iterations,
        method=method,
        **kwargs,
    )
    return ContactResult.from_core(solution, tire.b)


def load_deflection(
    tire: Tire,
    loads: Iterable[float] = (1000.0, 2000.0, 3000.0, 4000.0, 5000.0, 6000.0),
    *,
    omega: float = 0.0,
    step: float = 1e-5,
    **options: Any,
) -> pd.DataFrame:
    """Load–deflection table of the standalone ring on the flat road, or on the drum
    (``drum_radius``, ``direction`` or ``machine`` among the ``options``), spinning at
    ``omega`` (rad/s).

    Columns: load (N), deflection (m), loaded_radius, effective_radius, contact_length
    (m), secant_stiffness = load/deflection and tangent_stiffness = dFz/d(deflection)
    (N/m, central difference of two displacement-controlled solves at +/- ``step``),
    iterations (Newton iterations of the final solve)."""
    step = require_real("step", step, "finite and > 0 m", lambda v: v > 0)
    if isinstance(loads, str) or not isinstance(loads, Iterable):
        raise parameter_error("loads", loads, "a sequence of loads (N)")
    loads = list(loads)
    if not loads:
        raise parameter_error("loads", loads, "at least one load (N)")
    allowed = [
        k
        for k, p in inspect.signature(solve_contact).parameters.items()
        if p.kind is p.KEYWORD_ONLY and k not in ("loaded_radius", "omega", "speed_kmh")
    ]
    for key in options:
        if key not in allowed:
            raise parameter_error(key, key, f"a keyword of solve_contact: {', '.join(allowed)}")
    rows = []
    for load in loads:
        c = solve_contact(tire, load, omega=omega, **options)
        if step >= c.deflection:
            # the +step solve would lift the ring off the road: the step is at fault
            raise parameter_error(
                "step", step, f"0 < step < {c.deflection:.6g} m (the deflection at {load} N)"
            )
        up = solve_contact(tire, loaded_radius=c.loaded_radius + step, omega=omega, **options)
        down = solve_contact(tire, loaded_radius=c.loaded_radius - step, omega=omega, **options)
        rows.append(
            {
                "load": float(load),
                "deflection": c.deflection,
                "loaded_radius": c.loaded_radius,
                "effective_radius": c.effective_radius,
                "contact_length": c.contact_length,
                "secant_stiffness": c.fz / c.deflection,
                "tangent_stiffness": (down.fz - up.fz) / (2.0 * step),
                "iterations": c.iterations,
            }
        )
    return pd.DataFrame(rows)


def tread_kinematics(
    tire: Tire,
    phi: Any,
    loaded_radius: float,
    effective_radius: float,
    *,
    drum_radius: float | None = None,
    u_b: Any = None,
    v_b: Any = None,
    beta: Any = None,
    window: float = _DEFAULTS["window"],
) -> tuple[np.ndarray, np.ndarray]:
    """The tread law on its own (SPEC §4, §10), the one every solver uses: tread height
    ``u_s`` and tip shear ``v_s`` (m) at angles ``phi`` (rad) of tips stuck to the flat
    road, or to the drum ``drum_radius`` (m), at ``loaded_radius`` (m) below the ring
    centre with rolling radius ``effective_radius`` (m), the ring displaced by ``u_b``, ``v_b``,
    ``beta`` (like ``phi``; zero if not given). A node is in contact where ``u_s < h0``.
    ``window`` only sets the bound on the drum radius."""
    tire = units.tire(tire)
    top = units.LIMITS["MAX_TRACE_SAMPLES"]
    try:
        shape = np.shape(phi)
        count = int(np.prod(shape))
        ph = np.atleast_1d(np.asarray(phi, dtype=float)).ravel() if count <= top else None
    except (TypeError, ValueError):
        raise parameter_error("phi", phi, "finite angles (rad)") from None
    if ph is None:  # checked before the work and its outputs
        raise parameter_error("phi", f"{count} angles", f"at most {top} angles")
    if ph.size == 0 or not np.all(np.isfinite(ph)):
        raise parameter_error("phi", phi, "finite angles (rad), at least one")
    if np.max(np.abs(ph)) > units.WINDOW_MAX:
        bad = float(ph[np.argmax(np.abs(ph))])
        raise parameter_error(
            "phi", bad, "|phi| <= pi/2 rad: tips on the road side of the ring (degrees? use rad)"
        )
    cols = {}
    for name, v in (("u_b", u_b), ("v_b", v_b), ("beta", beta)):
        if v is not None:
            try:
                arr = np.asarray(v, dtype=float)
            except (TypeError, ValueError):
                raise parameter_error(name, v, "finite values, one per angle") from None
            if arr.size not in (1, ph.size) or not np.all(np.isfinite(arr)):
                raise parameter_error(name, v, "finite values, one per angle")
            cols[name] = np.ascontiguousarray(np.broadcast_to(arr.ravel(), ph.shape))
    us, vs = _tirering.tread_kinematics(
        tire,
        np.ascontiguousarray(ph),
        require_real("loaded_radius", loaded_radius, "finite and > 0 m", lambda v: v > 0),
        require_real("effective_radius", effective_radius, "finite and > 0 m", lambda v: v > 0),
        drum_radius=check_drum_radius(drum_radius),
        window=require_real("window", window, "0 < window <= pi/2 rad"),
        **cols,
    )
    return us.reshape(shape), vs.reshape(shape)
