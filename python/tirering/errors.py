"""Exceptions of tirering.

``ParameterError`` (a ``ValueError``) is raised for bad input: it names the parameter
(``.parameter``), the value given (``.value``) and the allowed range (``.allowed``);
``.reason`` is one of ``invalid``, ``lift_off``, ``bottom_out``, ``window_edge``.
``ConvergenceError`` (a ``RuntimeError``) carries ``.iterations`` and ``.residual``.
Both classes are defined by the compiled core so that core errors map onto them
directly.
"""

from ._tirering import ConvergenceError, ParameterError

__all__ = ["ConvergenceError", "ParameterError"]


def parameter_error(name: str, value: object, allowed: str) -> ParameterError:
    """Build a ParameterError raised by the Python layer, shaped like the core's."""
    err = ParameterError(f"parameter `{name}` = {value!r} is invalid: allowed {allowed}")
    err.parameter = name  # type: ignore[attr-defined]
    err.value = value  # type: ignore[attr-defined]
    err.allowed = allowed  # type: ignore[attr-defined]
    err.reason = "invalid"  # type: ignore[attr-defined]
    return err
