"""Type stubs of the compiled core ``tirering._tirering`` (hand-written)."""

from typing import Any, Final, TypedDict, Unpack

import numpy as np
import numpy.typing as npt

class ParameterError(ValueError):
    """A parameter is out of its allowed range; `.parameter` names it, `.allowed` the range."""

class ConvergenceError(RuntimeError):
    """An iteration did not converge; `.iterations` and `.residual` say how far it got."""

__all__ = [
    "ParameterError",
    "ConvergenceError",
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
def modal_coefficients(tire: Any, n_max: int, omega: float) -> dict[str, npt.NDArray[Any]]: ...
def wave_frequencies(tire: Any, n_max: int, omega: float) -> dict[str, npt.NDArray[Any]]: ...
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
) -> dict[str, Any]: ...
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
) -> dict[str, Any]: ...
def static_points(
    tire: Any,
    loads: list[float],
    speeds: list[float],
    **options: Unpack[_ContactOptions],
) -> list[dict[str, Any]]: ...
def simulate_cases(
    tire: Any,
    load: float,
    speed: float,
    cases: list[dict[str, Any]],
    **options: Unpack[_RollingOptions],
) -> tuple[dict[str, Any], list[dict[str, Any]]]: ...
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
) -> dict[str, Any]: ...
def linear_response(
    tire: Any,
    load: float,
    speed: float,
    case: dict[str, Any],
    **options: Unpack[_FastOptions],
) -> dict[str, Any]: ...
def _raise_core_error(kind: str) -> None: ...
def _model_cache_len() -> int: ...
