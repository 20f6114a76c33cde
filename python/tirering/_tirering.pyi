"""Type stubs of the compiled core ``tirering._tirering`` (hand-written)."""

from typing import Any, Final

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
    "simulate_cases",
    "montecarlo_batch",
    "linear_response",
    "_raise_core_error",
    "_model_cache_len",
    "MODEL_CACHE_SIZE",
    "TIRE_FIELDS",
]

CORE_ERROR_VARIANTS: Final[list[str]]
MODEL_CACHE_SIZE: Final[int]
TIRE_FIELDS: Final[list[tuple[str, str, str, bool]]]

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
    n_max: int = 100,
    window: float = 0.4,
    node_spacing: float = 0.002,
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
def solve_contact(
    tire: Any,
    *,
    load: float | None = None,
    loaded_radius: float | None = None,
    omega: float | None = None,
    speed: float | None = None,
    effective_radius: float | None = None,
    window: float = 0.4,
    node_spacing: float = 0.002,
    n_max: int = 100,
    tread_moment: bool = True,
    tol: float = 1e-10,
    max_iterations: int = 50,
    method: str = "newton",
    drum_radius: float | None = None,
    direction: str = "forward",
) -> dict[str, Any]: ...
def tread_kinematics(
    tire: Any,
    phi: npt.NDArray[np.float64],
    loaded_radius: float,
    effective_radius: float,
    *,
    drum_radius: float | None = None,
    u_b: npt.NDArray[np.float64] | None = None,
    v_b: npt.NDArray[np.float64] | None = None,
    beta: npt.NDArray[np.float64] | None = None,
    window: float = 0.4,
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
def min_drum_radius(tire: Any, window: float = 0.4) -> float: ...
def fourier_from_samples(
    values: npt.NDArray[np.float64],
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
def rolling_setup(
    tire: Any,
    load: float,
    speed: float,
    *,
    window: float = 0.4,
    node_spacing: float = 0.002,
    n_max: int = 100,
    tread_moment: bool = True,
    tol: float = 1e-10,
    max_iterations: int = 50,
    drum_radius: float | None = None,
    direction: str = "forward",
) -> dict[str, Any]: ...
def simulate_cases(
    tire: Any,
    load: float,
    speed: float,
    cases: list[dict[str, Any]],
    *,
    dt: float | None = None,
    revolutions: int = 2,
    steady_tol: float = 1e-4,
    max_revolutions: int = 400,
    n_harmonics: int = 10,
    with_contact: bool = True,
    window: float = 0.4,
    node_spacing: float = 0.002,
    n_max: int = 100,
    tread_moment: bool = True,
    tol: float = 1e-10,
    max_iterations: int = 50,
    periodic_start: bool = True,
    drum_radius: float | None = None,
    direction: str = "forward",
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
    n_harmonics: int = 10,
    method: str = "linear",
    window: float = 0.4,
    node_spacing: float = 0.002,
    n_max: int = 100,
    tread_moment: bool = True,
    tol: float = 1e-10,
    max_iterations: int = 50,
    drum_radius: float | None = None,
    direction: str = "forward",
) -> dict[str, Any]: ...
def linear_response(
    tire: Any,
    load: float,
    speed: float,
    case: dict[str, Any],
    *,
    n_harmonics: int = 10,
    window: float = 0.4,
    node_spacing: float = 0.002,
    n_max: int = 100,
    tread_moment: bool = True,
    tol: float = 1e-10,
    max_iterations: int = 50,
    drum_radius: float | None = None,
    direction: str = "forward",
) -> dict[str, Any]: ...
def _raise_core_error(kind: str) -> None: ...
def _model_cache_len() -> int: ...
