"""Exceptions of tirering.

``ParameterError`` (a ``ValueError``) is raised for bad input: it names the parameter
(``.parameter``), the value given (``.value``) and the allowed range (``.allowed``);
``.reason`` is one of ``invalid``, ``lift_off``, ``bottom_out``, ``window_edge``.
``ConvergenceError`` (a ``RuntimeError``) carries ``.iterations`` and ``.residual``.
Both classes are defined by the compiled core so that core errors map onto them
directly.
"""

import math
from collections.abc import Callable
from typing import Any

from ._tirering import ConvergenceError, ParameterError

__all__ = ["ConvergenceError", "ParameterError"]


def require_real(
    name: str, value: Any, allowed: str, ok: Callable[[float], bool] = lambda v: True
) -> float:
    """``value`` as a float if it is a finite real number (not a bool) with ``ok(value)``;
    otherwise a ParameterError naming ``name`` with ``allowed``."""
    if (
        isinstance(value, bool)
        or not isinstance(value, int | float)
        or not math.isfinite(value)
        or not ok(float(value))
    ):
        raise parameter_error(name, value, allowed)
    return float(value)


def require_int(
    name: str, value: Any, allowed: str, ok: Callable[[int], bool] = lambda v: True
) -> int:
    """``value`` as an int if it is an integer (not a bool) with ``ok(value)``; otherwise
    a ParameterError naming ``name`` with ``allowed``."""
    if isinstance(value, bool) or not isinstance(value, int) or not ok(value):
        raise parameter_error(name, value, allowed)
    return int(value)


def parameter_error(name: str, value: object, allowed: str) -> ParameterError:
    """Build a ParameterError raised by the Python layer, shaped like the core's."""
    err = ParameterError(f"parameter `{name}` = {value!r} is invalid: allowed {allowed}")
    err.parameter = name  # type: ignore[attr-defined]
    err.value = value  # type: ignore[attr-defined]
    err.allowed = allowed  # type: ignore[attr-defined]
    err.reason = "invalid"  # type: ignore[attr-defined]
    return err
