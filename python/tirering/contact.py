"""Flat-road contact of the flexible ring (SPEC §4): contact solve and load–deflection table."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from . import _tirering, units
from .errors import parameter_error, require_int, require_real
from .tire import Tire
from .units import KMH

#: Contact solution methods: Newton (the default) or plain substitution (SPEC §4).
METHODS = ("newton", "substitution")


@dataclass(frozen=True, eq=False)
class ContactResult:
    """A converged contact solution. Resultants in ISO 8855 axes: ``fz`` up (the
    load), ``fx`` forward (rolling resistance gives fx < 0), ``my`` about +Y (the
    forward-spin sense) about the ring centre. Node arrays run over the window
    angles ``phi`` (rad, leading edge at phi < 0)."""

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

    @property
    def x(self) -> np.ndarray:
        """Position of each node's stuck tip on the road, R_e phi (m, model x: rearward +)."""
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
    n_max: int = 100,
    window: float = 0.4,
    node_spacing: float = 0.002,
    tread_moment: bool = True,
    method: str = "newton",
    tol: float = 1e-10,
    max_iterations: int = 50,
) -> ContactResult:
    """Contact of the standalone ring (rim fixed, modes n >= 0) with a flat road.

    Give ``load`` (N; load control) or ``loaded_radius`` (m; displacement control), and
    the spin as ``omega`` (rad/s, default 0) or ``speed_kmh`` (omega = V / R_e solved as
    a fixed point). R_e is solved so that the tread enters the contact unsheared,
    unless ``effective_radius`` prescribes it. ``node_spacing`` is the largest arc
    length R dphi between nodes (m, <= 0.005), ``window`` the half-width of the node
    window (rad). ``method="substitution"`` runs plain substitution, which diverges for
    realistic tread stiffness (kept to show it). Raises ParameterError for bad input
    (including loads that lift off or bottom out the tread) and ConvergenceError.
    """
    tire = units.tire(tire)
    kwargs: dict[str, Any] = {}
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
    if speed_kmh is not None:
        kwargs["speed"] = units.speed_kmh(speed_kmh) * KMH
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
    d = _tirering.solve_contact(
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
    return ContactResult(width=tire.b, **d)


def load_deflection(
    tire: Tire,
    loads: Iterable[float] = (1000.0, 2000.0, 3000.0, 4000.0, 5000.0, 6000.0),
    *,
    omega: float = 0.0,
    step: float = 1e-5,
    **options: Any,
) -> pd.DataFrame:
    """Load–deflection table of the standalone ring on a flat road.

    Columns: load (N), deflection (m), loaded_radius, effective_radius, contact_length
    (m), secant_stiffness = load/deflection and tangent_stiffness = dFz/d(deflection)
    (N/m, central difference of two displacement-controlled solves at +/- ``step``),
    iterations (Newton iterations of the final solve)."""
    step = require_real("step", step, "finite and > 0 m", lambda v: v > 0)
    if isinstance(loads, str) or not isinstance(loads, Iterable):
        raise parameter_error("loads", loads, "a sequence of loads (N)")
    rows = []
    for load in loads:
        c = solve_contact(tire, load, omega=omega, **options)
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
