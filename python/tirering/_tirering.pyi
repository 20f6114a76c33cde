"""Type stubs of the compiled core ``tirering._tirering`` (hand-written)."""

from typing import Any, Final, TypedDict, Unpack, final

import numpy as np
import numpy.typing as npt

class ParameterError(ValueError):
    """A parameter is out of its allowed range; `.parameter` names it, `.allowed` the range."""

class ConvergenceError(RuntimeError):
    """An iteration did not converge; `.iterations` and `.residual` say how far it got."""

__all__ = [
    "ParameterError",
    "ConvergenceError",
    "NonUniformity",
    "SignalHarmonics",
    "ContactSolution",
    "StaticSetup",
    "Simulation",
    "LinearResponse",
    "StaticPoint",
    "ModalTable",
    "WaveTable",
    "MonteCarloBatch",
    "CORE_ERROR_VARIANTS",
    "validate_tire",
    "paper_tire",
    "modal_coefficients",
    "wave_frequencies",
    "modal_block",
    "flexibility_matrix",
    "solve_contact",
    "tread_kinematics",
    "min_drum_radius",
    "fourier_from_samples",
    "rolling_setup",
    "static_points",
    "simulate_cases",
    "montecarlo_batch",
    "linear_response",
    "_raise_core_error",
    "_model_cache_len",
    "MODEL_CACHE_SIZE",
    "TIRE_FIELDS",
    "CONTACT_DEFAULTS",
    "ROLLING_DEFAULTS",
    "LIMITS",
]

CORE_ERROR_VARIANTS: Final[list[str]]
MODEL_CACHE_SIZE: Final[int]
TIRE_FIELDS: Final[list[tuple[str, str, str, bool]]]
CONTACT_DEFAULTS: Final[dict[str, Any]]
ROLLING_DEFAULTS: Final[dict[str, Any]]
LIMITS: Final[dict[str, int | float]]

@final
class NonUniformity:
    """One non-uniformity case as the core reads it (built by ``tirering.Case``)."""

    def __new__(
        cls,
        *,
        runout_cos: list[float] = ...,
        runout_sin: list[float] = ...,
        rim_runout_cos: list[float] = ...,
        rim_runout_sin: list[float] = ...,
        mounting_angle: float = 0.0,
        stiffness_cos: list[float] = ...,
        stiffness_sin: list[float] = ...,
        unbalance_mass: float = 0.0,
        unbalance_angle: float = 0.0,
        unbalance_radius: float | None = None,
        counterbalance: bool = False,
    ) -> NonUniformity: ...
    @property
    def runout_cos(self) -> list[float]: ...
    @property
    def runout_sin(self) -> list[float]: ...
    @property
    def rim_runout_cos(self) -> list[float]: ...
    @property
    def rim_runout_sin(self) -> list[float]: ...
    @property
    def mounting_angle(self) -> float: ...
    @property
    def stiffness_cos(self) -> list[float]: ...
    @property
    def stiffness_sin(self) -> list[float]: ...
    @property
    def unbalance_mass(self) -> float: ...
    @property
    def unbalance_angle(self) -> float: ...
    @property
    def unbalance_radius(self) -> float | None: ...
    @property
    def counterbalance(self) -> bool: ...

@final
class SignalHarmonics:
    """Mean, harmonics 1..K and overall peak-to-peak of one spindle-force signal."""

    @property
    def mean(self) -> float: ...
    @property
    def amplitude(self) -> npt.NDArray[np.float64]: ...
    @property
    def phase(self) -> npt.NDArray[np.float64]: ...
    @property
    def peak_to_peak(self) -> float: ...

@final
class ContactSolution:
    """A converged contact solution of the standalone ring."""

    @property
    def phi(self) -> npt.NDArray[np.float64]: ...
    @property
    def u_b(self) -> npt.NDArray[np.float64]: ...
    @property
    def v_b(self) -> npt.NDArray[np.float64]: ...
    @property
    def beta(self) -> npt.NDArray[np.float64]: ...
    @property
    def u_s(self) -> npt.NDArray[np.float64]: ...
    @property
    def v_s(self) -> npt.NDArray[np.float64]: ...
    @property
    def f_n(self) -> npt.NDArray[np.float64]: ...
    @property
    def f_t(self) -> npt.NDArray[np.float64]: ...
    @property
    def line_load(self) -> npt.NDArray[np.float64]: ...
    @property
    def active(self) -> npt.NDArray[np.bool_]: ...
    @property
    def ds(self) -> float: ...
    @property
    def fz(self) -> float: ...
    @property
    def fx(self) -> float: ...
    @property
    def my(self) -> float: ...
    @property
    def omega(self) -> float: ...
    @property
    def loaded_radius(self) -> float: ...
    @property
    def effective_radius(self) -> float: ...
    @property
    def deflection(self) -> float: ...
    @property
    def contact_length(self) -> float: ...
    @property
    def phi_entry(self) -> float: ...
    @property
    def phi_exit(self) -> float: ...
    @property
    def entry_shear(self) -> float: ...
    @property
    def residual(self) -> float: ...
    @property
    def drum_radius(self) -> float | None: ...
    @property
    def direction(self) -> str: ...
    @property
    def iterations(self) -> int: ...
    @property
    def total_iterations(self) -> int: ...

@final
class StaticSetup:
    """The coupled static state of the uniform tire on the fixed spindle."""

    @property
    def load(self) -> float: ...
    @property
    def speed(self) -> float: ...
    @property
    def omega(self) -> float: ...
    @property
    def loaded_radius(self) -> float: ...
    @property
    def effective_radius(self) -> float: ...
    @property
    def contact_length(self) -> float: ...
    @property
    def q0(self) -> npt.NDArray[np.float64]: ...
    @property
    def contact_force(self) -> npt.NDArray[np.float64]: ...
    @property
    def jacobian(self) -> npt.NDArray[np.float64]: ...
    @property
    def drum_radius(self) -> float | None: ...
    @property
    def direction(self) -> str: ...
    @property
    def tangent_vertical_stiffness(self) -> float | None: ...
    @property
    def coupled_frequencies_hz(self) -> npt.NDArray[np.float64] | None: ...

@final
class Simulation:
    """A steady time-stepping run of one case."""

    @property
    def omega(self) -> float: ...
    @property
    def dt(self) -> float: ...
    @property
    def steps_per_rev(self) -> int: ...
    @property
    def revolutions(self) -> int: ...
    @property
    def first_analysed(self) -> int: ...
    @property
    def shooting_jumps(self) -> int: ...
    @property
    def period(self) -> int: ...
    @property
    def discarded_revolutions(self) -> int: ...
    @property
    def highest_mode_hz(self) -> float: ...
    @property
    def dt_max(self) -> float: ...
    @property
    def iterations_per_step(self) -> float: ...
    @property
    def refreshes(self) -> int: ...
    @property
    def stepping_seconds(self) -> float: ...
    @property
    def time(self) -> npt.NDArray[np.float64]: ...
    @property
    def fx(self) -> npt.NDArray[np.float64]: ...
    @property
    def fz(self) -> npt.NDArray[np.float64]: ...
    @property
    def my(self) -> npt.NDArray[np.float64]: ...
    @property
    def x_b(self) -> npt.NDArray[np.float64]: ...
    @property
    def z_b(self) -> npt.NDArray[np.float64]: ...
    @property
    def theta_b(self) -> npt.NDArray[np.float64]: ...
    @property
    def history_time(self) -> npt.NDArray[np.float64]: ...
    @property
    def history_fz(self) -> npt.NDArray[np.float64]: ...
    @property
    def history_fx(self) -> npt.NDArray[np.float64]: ...
    @property
    def fz_harmonics(self) -> SignalHarmonics: ...
    @property
    def fx_harmonics(self) -> SignalHarmonics: ...
    @property
    def my_harmonics(self) -> SignalHarmonics: ...

@final
class LinearResponse:
    """Steady spindle-force harmonics of the linearised model."""

    @property
    def fz_harmonics(self) -> SignalHarmonics: ...
    @property
    def fx_harmonics(self) -> SignalHarmonics: ...
    @property
    def my_harmonics(self) -> SignalHarmonics: ...

@final
class StaticPoint:
    """One coupled static state of a `static_points` call."""

    @property
    def load(self) -> float: ...
    @property
    def speed(self) -> float: ...
    @property
    def loaded_radius(self) -> float: ...
    @property
    def effective_radius(self) -> float: ...
    @property
    def contact_length(self) -> float: ...
    @property
    def tangent_vertical_stiffness(self) -> float: ...
    @property
    def coupled_frequencies_hz(self) -> npt.NDArray[np.float64]: ...

@final
class ModalTable:
    """Modal coefficients of modes n = 0..n_max."""

    @property
    def n(self) -> npt.NDArray[np.int64]: ...
    @property
    def m(self) -> npt.NDArray[np.float64]: ...
    @property
    def g(self) -> npt.NDArray[np.float64]: ...
    @property
    def c(self) -> npt.NDArray[np.float64]: ...
    @property
    def k(self) -> npt.NDArray[np.float64]: ...

@final
class WaveTable:
    """Free-wave angular frequencies (rad/s) of modes n = 0..n_max."""

    @property
    def n(self) -> npt.NDArray[np.int64]: ...
    @property
    def rot_fwd(self) -> npt.NDArray[np.float64]: ...
    @property
    def rot_bwd(self) -> npt.NDArray[np.float64]: ...
    @property
    def fix_fwd(self) -> npt.NDArray[np.float64]: ...
    @property
    def fix_bwd(self) -> npt.NDArray[np.float64]: ...

@final
class MonteCarloBatch:
    """One Monte-Carlo batch; the per-speed fields are lists with one entry per speed."""

    @property
    def index(self) -> npt.NDArray[np.uint64]: ...
    @property
    def inputs(self) -> npt.NDArray[np.float64]: ...
    @property
    def input_names(self) -> list[str]: ...
    @property
    def fz_pp(self) -> list[npt.NDArray[np.float64]]: ...
    @property
    def fx_pp(self) -> list[npt.NDArray[np.float64]]: ...
    @property
    def fz_total_pp(self) -> list[npt.NDArray[np.float64]]: ...
    @property
    def fx_total_pp(self) -> list[npt.NDArray[np.float64]]: ...
    @property
    def error(self) -> list[list[str | None]]: ...
    @property
    def error_kind(self) -> list[list[str | None]]: ...
    @property
    def error_parameter(self) -> list[list[str | None]]: ...

class _ContactNumerics(TypedDict, total=False):
    """The contact keywords but `method` (defaults in CONTACT_DEFAULTS; None keeps the
    default)."""

    window: float | None
    node_spacing: float | None
    n_max: int | None
    tread_moment: bool | None
    tol: float | None
    max_iterations: int | None
    drum_radius: float | None
    direction: str | None

class _ContactOptions(_ContactNumerics, total=False):
    """The contact keywords (defaults in CONTACT_DEFAULTS; None keeps the default)."""

    method: str | None

class _BatchOptions(_ContactNumerics, total=False):
    """The contact keywords of a Monte-Carlo batch and n_harmonics."""

    n_harmonics: int | None

class _FastOptions(_ContactOptions, total=False):
    """The contact keywords and n_harmonics (default in ROLLING_DEFAULTS)."""

    n_harmonics: int | None

class _RollingOptions(_FastOptions, total=False):
    """The contact and time-stepping keywords (defaults in ROLLING_DEFAULTS)."""

    dt: float | None
    revolutions: int | None
    steady_tol: float | None
    max_revolutions: int | None
    with_contact: bool | None
    periodic_start: bool | None

class _GridOptions(TypedDict, total=False):
    """The contact keywords of the dense flexibility matrix."""

    n_max: int | None
    window: float | None
    node_spacing: float | None

class _TreadOptions(TypedDict, total=False):
    """The contact keywords of the tread law alone."""

    window: float | None
    drum_radius: float | None

def validate_tire(tire: Any) -> None: ...
def paper_tire() -> dict[str, float]: ...
def modal_coefficients(tire: Any, n_max: int, omega: float) -> ModalTable: ...
def wave_frequencies(tire: Any, n_max: int, omega: float) -> WaveTable: ...
def modal_block(
    tire: Any, omega: float, delta: float, n_min: int, n_max: int
) -> npt.NDArray[np.float64]: ...
def flexibility_matrix(
    tire: Any,
    omega: float,
    n_min: int = 0,
    **options: Unpack[_GridOptions],
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
def solve_contact(
    tire: Any,
    *,
    load: float | None = None,
    loaded_radius: float | None = None,
    omega: float | None = None,
    speed: float | None = None,
    effective_radius: float | None = None,
    **options: Unpack[_ContactOptions],
) -> ContactSolution: ...
def tread_kinematics(
    tire: Any,
    phi: npt.NDArray[np.float64],
    loaded_radius: float,
    effective_radius: float,
    *,
    u_b: npt.NDArray[np.float64] | None = None,
    v_b: npt.NDArray[np.float64] | None = None,
    beta: npt.NDArray[np.float64] | None = None,
    **options: Unpack[_TreadOptions],
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
def min_drum_radius(tire: Any, window: float | None = None) -> float: ...
def fourier_from_samples(
    values: npt.NDArray[np.float64],
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
def rolling_setup(
    tire: Any,
    load: float,
    speed: float,
    **options: Unpack[_ContactOptions],
) -> StaticSetup: ...
def static_points(
    tire: Any,
    loads: list[float],
    speeds: list[float],
    **options: Unpack[_ContactOptions],
) -> list[StaticPoint]: ...
def simulate_cases(
    tire: Any,
    load: float,
    speed: float,
    cases: list[NonUniformity],
    **options: Unpack[_RollingOptions],
) -> tuple[StaticSetup, list[Simulation | ParameterError | ConvergenceError]]: ...
def montecarlo_batch(
    tire: Any,
    load: float,
    speeds: list[float],
    study: dict[str, Any],
    seed: int,
    start: int,
    stop: int,
    *,
    threads: int | None = None,
    method: str = "linear",
    **options: Unpack[_BatchOptions],
) -> MonteCarloBatch: ...
def linear_response(
    tire: Any,
    load: float,
    speed: float,
    case: NonUniformity,
    **options: Unpack[_FastOptions],
) -> LinearResponse: ...
def _raise_core_error(kind: str) -> None: ...
def _model_cache_len() -> int: ...
