"""Exceptions of tirering.

``ParameterError`` (a ``ValueError``) is raised for bad input: it names the parameter
(``.parameter``), the value given (``.value``) and the allowed range (``.allowed``);
``.reason`` is one of ``invalid``, ``lift_off``, ``bottom_out``, ``window_edge``.
``ConvergenceError`` (a ``RuntimeError``) carries ``.iterations`` and ``.residual``.
Both classes are defined by the compiled core so that core errors map onto them
directly.
"""

import math
import numbers
from collections.abc import Callable
from typing import Any

import numpy as np

from ._tirering import ConvergenceError, ParameterError

__all__ = ["ConvergenceError", "ParameterError"]


def _scalar(value: Any) -> Any:
    """A 0-d array as its scalar; anything else unchanged."""
    return value[()] if isinstance(value, np.ndarray) and value.ndim == 0 else value


def as_real(value: Any) -> float | None:
    """``value`` as a float if it is a real number (Python or NumPy scalar, or a 0-d
    array; not a bool), else None. The result may be NaN or infinite."""
    value = _scalar(value)
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real):
        return None
    try:
        return float(value)
    except (OverflowError, ValueError):  # an int too large for a float
        return math.inf if value > 0 else -math.inf  # type: ignore[operator]


def as_int(value: Any) -> int | None:
    """``value`` as an int if it is an integer (Python or NumPy, or a 0-d integer
    array; not a bool), else None."""
    value = _scalar(value)
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Integral):
        return None
    return int(value)


def require_real(
    name: str, value: Any, allowed: str, ok: Callable[[float], bool] = lambda v: True
) -> float:
    """``value`` as a float if it is a finite real number (Python or NumPy scalar, not a
    bool) with ``ok(value)``; otherwise a ParameterError naming ``name`` with ``allowed``."""
    v = as_real(value)
    if v is None or not math.isfinite(v) or not ok(v):
        raise parameter_error(name, value, allowed)
    return v


def require_int(
    name: str, value: Any, allowed: str, ok: Callable[[int], bool] = lambda v: True
) -> int:
    """``value`` as an int if it is an integer (Python or NumPy, not a bool) with
    ``ok(value)``; otherwise a ParameterError naming ``name`` with ``allowed``."""
    v = as_int(value)
    if v is None or not ok(v):
        raise parameter_error(name, value, allowed)
    return v


def parameter_error(name: str, value: object, allowed: str) -> ParameterError:
    """Build a ParameterError raised by the Python layer, shaped like the core's."""
    err = ParameterError(f"parameter `{name}` = {value!r} is invalid: allowed {allowed}")
    err.parameter = name  # type: ignore[attr-defined]
    err.value = value  # type: ignore[attr-defined]
    err.allowed = allowed  # type: ignore[attr-defined]
    err.reason = "invalid"  # type: ignore[attr-defined]
    return err
