"""tirering: spindle force variations of a non-uniform rolling tire from a
flexible–rigid ring model (Rust core, Python front end).

Quick use::

    import tirering as tr
    tire = tr.Tire.paper_205_55r16()
    tr.natural_frequencies(tire)
    c = tr.solve_contact(tire, load=4000.0, omega=0.0)
"""

from .contact import ContactResult, load_deflection, solve_contact, tread_kinematics
from .errors import ConvergenceError, ParameterError
from .fit import FitResult, fit_tir, fit_tire
from .identify import Identification, identify, read_measurements
from .machine import HSU_DRUM_RADIUS, LSU_DRUM_RADIUS, Machine, min_drum_radius
from .modal import (
    flexibility_matrix,
    modal_block,
    modal_coefficients,
    natural_frequencies,
    point_load_stiffness,
)
from .nonuniformity import Runout, StiffnessVariation, Unbalance
from .rolling import (
    Case,
    SimulationResult,
    StaticState,
    SteadyHarmonics,
    simulate,
    simulate_cases,
    speed_sweep,
    static_state,
    steady_harmonics,
)
from .tire import FIELD_DOCS, Tire

__version__ = "0.1.0"

__all__ = [
    "FIELD_DOCS",
    "Identification",
    "identify",
    "read_measurements",
    "HSU_DRUM_RADIUS",
    "LSU_DRUM_RADIUS",
    "Machine",
    "min_drum_radius",
    "tread_kinematics",
    "Case",
    "Runout",
    "SimulationResult",
    "StaticState",
    "StiffnessVariation",
    "Unbalance",
    "simulate",
    "simulate_cases",
    "speed_sweep",
    "static_state",
    "steady_harmonics",
    "SteadyHarmonics",
    "ContactResult",
    "ConvergenceError",
    "FitResult",
    "fit_tir",
    "fit_tire",
    "ParameterError",
    "Tire",
    "flexibility_matrix",
    "load_deflection",
    "modal_block",
    "modal_coefficients",
    "natural_frequencies",
    "point_load_stiffness",
    "solve_contact",
]
