"""The test machine (SPEC §10): the road wheel (a drum of radius ``drum_radius``, or the
flat road) and the direction of rotation.

Every solver takes the plain keywords ``drum_radius=None`` (m; ``None`` is the flat road)
and ``direction="forward" | "reverse"``; a :class:`Machine` bundles them, with the
nominal load a machine is run at, for calls that repeat them::

    lsu = tr.Machine.lsu()                       # 854 mm drum, forward
    tr.simulate(tire, 10.0, machine=lsu, runout=...)
    tr.simulate(tire, 10.0, machine=lsu.reversed(), runout=...)

The geometric bound on the drum radius depends on the tire and the node window and is
checked by the core (``tirering._tirering.min_drum_radius``; see docs/model.md).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

from . import _tirering, units
from .errors import parameter_error, require_real
from .units import CONTACT_DEFAULTS

#: Directions of rotation: "forward" spins in +theta (material moves toward +phi, the
#: leading edge of the contact at phi < 0); "reverse" is the opposite spin.
DIRECTIONS = ("forward", "reverse")
#: Low-speed uniformity machines: 854 mm road wheel (radius, m).
LSU_DRUM_RADIUS = 0.4267
#: High-speed uniformity and rolling-resistance machines: 1.707 m road wheel (radius, m).
HSU_DRUM_RADIUS = 0.8535

_DRUM_ALLOWED = "finite and > 0 m (None: the flat road)"


def check_drum_radius(drum_radius: Any) -> float | None:
    """``drum_radius`` (m) as a float (or None); a ParameterError naming ``drum_radius``
    unless it is a finite real number > 0. The tire-dependent lower bound is the
    core's (:func:`min_drum_radius`)."""
    if drum_radius is None:
        return None
    return require_real("drum_radius", drum_radius, _DRUM_ALLOWED, lambda v: v > 0)


def check_direction(direction: Any) -> str:
    """``direction`` if it is ``"forward"`` or ``"reverse"``; else a ParameterError."""
    if not isinstance(direction, str) or direction not in DIRECTIONS:
        raise parameter_error("direction", direction, "'forward' or 'reverse'")
    return direction


def min_drum_radius(tire: Any, window: float = CONTACT_DEFAULTS["window"]) -> float:
    """The smallest drum radius the model accepts for ``tire`` and node ``window``
    (rad): every window node's stuck tip must lie on the half of the drum that faces
    the wheel, R_d >= 2 (R + h0) window / pi (docs/model.md, "Drum road wheel")."""
    return float(_tirering.min_drum_radius(units.tire(tire), units.window(window)))


@dataclass(frozen=True)
class Machine:
    """A uniformity machine: road wheel, direction of rotation and nominal load.

    ``drum_radius`` (m; None = flat road), ``direction`` ("forward" | "reverse"),
    ``load`` (N; the nominal load the spindle is set from, used by calls whose ``load``
    is not given)."""

    drum_radius: float | None = None
    direction: str = "forward"
    load: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "drum_radius", check_drum_radius(self.drum_radius))
        check_direction(self.direction)
        if self.load is not None:
            object.__setattr__(
                self, "load", require_real("load", self.load, "finite and > 0 N", lambda v: v > 0)
            )

    @classmethod
    def flat(cls, direction: str = "forward", load: float | None = None) -> Machine:
        """The flat road (SPEC §4); ``load`` (N) as in :class:`Machine`."""
        return cls(None, direction, load)

    @classmethod
    def lsu(cls, direction: str = "forward", load: float | None = None) -> Machine:
        """A low-speed uniformity machine: 854 mm road wheel (R_d = 0.4267 m); ``load``
        (N) as in :class:`Machine`."""
        return cls(LSU_DRUM_RADIUS, direction, load)

    @classmethod
    def hsu(cls, direction: str = "forward", load: float | None = None) -> Machine:
        """A high-speed uniformity machine: 1.707 m road wheel (R_d = 0.8535 m); ``load``
        (N) as in :class:`Machine`."""
        return cls(HSU_DRUM_RADIUS, direction, load)

    def reversed(self) -> Machine:
        """The same machine turning the other way."""
        return replace(self, direction="reverse" if self.direction == "forward" else "forward")


def resolve(
    drum_radius: Any = None,
    direction: Any = "forward",
    machine: Machine | None = None,
    load: Any = None,
    default_load: float | None = None,
) -> tuple[dict[str, Any], float | None]:
    """The core's machine options ``{"drum_radius": ..., "direction": ...}`` and the load
    from the plain keywords or a :class:`Machine` (not both), with ``load`` falling back to
    ``machine.load`` and then ``default_load`` (N)."""
    if machine is not None:
        if not isinstance(machine, Machine):
            raise parameter_error("machine", machine, "a tirering.Machine or None")
        if drum_radius is not None or direction != "forward":
            name = "drum_radius" if drum_radius is not None else "direction"
            raise parameter_error(
                name,
                drum_radius if drum_radius is not None else direction,
                "either `machine` or the `drum_radius`/`direction` keywords",
            )
        drum_radius, direction = machine.drum_radius, machine.direction
        if load is None:
            load = machine.load
    if load is None:
        load = default_load
    return (
        {"drum_radius": check_drum_radius(drum_radius), "direction": check_direction(direction)},
        load,
    )
