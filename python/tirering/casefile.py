"""The TOML files of tirering: the case file of non-uniformities (``tirering harmonics
--case``) and the reading of any TOML input (case files, Monte-Carlo studies).

A case file::

    mounting_angle_deg = 0            # or mounting_angle (rad)
    [unbalance]
    mass_kg = 0.015                   # or mass_g, or mass (kg)
    angle_deg = 90                    # or angle (rad)
    counterbalance = false
    radius = 0.3                      # optional, m (default: the tread radius)
    [[runout]]                        # tread run-out terms; likewise [[rim_runout]]
    order = 1
    amplitude_mm = 0.2                # or amplitude_m / amplitude (m)
    angle_deg = 0                     # or angle (rad)
    [[stiffness_variation]]
    order = 1
    amplitude = 0.02                  # a fraction (or amplitude_pct, %)

A run-out may instead be ``runout = {csv = "trace.csv"}`` (columns angle_deg,
runout_mm ..., the path relative to the case file; ``time_ordered = true`` for a trace
in time order). Every mistake is a :class:`~tirering.ParameterError` naming the key
(``case.unbalance.angel_deg``) and what is allowed.
"""

from __future__ import annotations

import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from .errors import parameter_error
from .nonuniformity import Runout, StiffnessVariation, Unbalance
from .rolling import Case

__all__ = ["CASE_KEYS", "TERM_KEYS", "case_from_mapping", "read_case", "read_toml"]

#: Top-level keys of a case file.
CASE_KEYS = (
    "mounting_angle",
    "mounting_angle_deg",
    "unbalance",
    "runout",
    "rim_runout",
    "stiffness_variation",
)

#: Keys of an ``[unbalance]`` table.
UNBALANCE_KEYS = ("mass_kg", "mass_g", "mass", "angle", "angle_deg", "counterbalance", "radius")

#: Keys of a harmonic term (``[[runout]]`` ...) with the factor of its amplitude to SI
#: (m for a run-out, a fraction for a stiffness variation); None for a non-amplitude.
TERM_KEYS: Mapping[str, float | None] = {
    "order": None,
    "amplitude": 1.0,
    "amplitude_m": 1.0,
    "amplitude_mm": 1e-3,
    "amplitude_pct": 1e-2,
    "angle": None,
    "angle_deg": None,
}


def read_toml(path: str | Path, what: str) -> dict[str, Any]:
    """The TOML file ``path`` as a dict; a missing, unreadable or invalid file is a
    ParameterError naming ``what`` (``"case"``, ``"study"``)."""
    p = Path(path)
    try:
        return tomllib.loads(p.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as e:
        raise parameter_error(what, str(p), f"valid TOML ({e})") from None
    except UnicodeDecodeError:
        raise parameter_error(what, str(p), "a UTF-8 text (TOML) file") from None
    except OSError as e:
        raise parameter_error(what, str(p), f"a readable TOML file ({e.strerror})") from None


def read_case(path: str | Path) -> Case:
    """The :class:`~tirering.Case` of the case file ``path`` (format: this module's
    docstring); a CSV a run-out names is read relative to the file."""
    return case_from_mapping(read_toml(path, "case"), Path(path).parent)


def case_from_mapping(data: Mapping[str, Any], base: Path | None = None) -> Case:
    """The :class:`~tirering.Case` of a case file's table ``data`` (the layout of this
    module's docstring); ``base`` is the folder a run-out's ``csv`` is relative to."""
    base = Path(".") if base is None else base
    for key in data:
        if key not in CASE_KEYS:
            raise parameter_error(f"case.{key}", "...", f"one of {list(CASE_KEYS)}")
    unbalance = None
    counterbalance = False
    if "unbalance" in data:
        u = data["unbalance"]
        if not isinstance(u, Mapping):
            raise parameter_error("case.unbalance", u, "a table with mass_kg, angle_deg")
        for key in u:
            if key not in UNBALANCE_KEYS:
                raise parameter_error(f"case.unbalance.{key}", "...", f"one of {UNBALANCE_KEYS}")
        masses = [k for k in ("mass_kg", "mass_g", "mass") if k in u]
        if len(masses) != 1:
            raise parameter_error("case.unbalance", dict(u), "exactly one of mass_kg, mass_g")
        mass = u[masses[0]]
        if masses[0] == "mass_g":
            mass = _number("case.unbalance.mass_g", mass) * 1e-3
        counterbalance = u.get("counterbalance", False)
        if not isinstance(counterbalance, bool):
            raise parameter_error("case.unbalance.counterbalance", counterbalance, "true or false")
        unbalance = Unbalance(
            mass, u.get("angle", 0.0), u.get("radius"), angle_deg=u.get("angle_deg")
        )
    return Case(
        unbalance=unbalance,
        counterbalance=counterbalance,
        runout=_series(Runout, "runout", data.get("runout"), base),
        stiffness_variation=_series(
            StiffnessVariation, "stiffness_variation", data.get("stiffness_variation"), base
        ),
        rim_runout=_series(Runout, "rim_runout", data.get("rim_runout"), base),
        mounting_angle=data.get("mounting_angle", 0.0),
        mounting_angle_deg=data.get("mounting_angle_deg"),
    )


def _number(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise parameter_error(name, value, "a number")
    return float(value)


def _series(cls: Any, name: str, spec: Any, base: Path) -> Any:
    """A run-out or stiffness variation from a list of terms or ``{csv = ...}``."""
    if spec is None:
        return None
    where = f"case.{name}"
    if isinstance(spec, Mapping):
        if "csv" not in spec or set(spec) - {"csv", "time_ordered"}:
            raise parameter_error(where, dict(spec), "a table of csv (and time_ordered)")
        csv = Path(str(spec["csv"]))
        csv = csv if csv.is_absolute() else base / csv
        if not csv.is_file():
            raise parameter_error(f"{where}.csv", str(csv), "an existing CSV file")
        return cls.from_csv(csv, time_ordered=bool(spec.get("time_ordered", False)))
    if not isinstance(spec, list) or not spec:
        raise parameter_error(where, spec, f"a list of [[{name}]] terms or {{csv = ...}}")
    out = None
    for i, term in enumerate(spec):
        at = f"{where}[{i}]"
        if not isinstance(term, Mapping):
            raise parameter_error(at, term, "a table with order, amplitude, angle_deg")
        for key in term:
            if key not in TERM_KEYS:
                raise parameter_error(f"{at}.{key}", "...", f"one of {list(TERM_KEYS)}")
        amps = [k for k in term if k.startswith("amplitude")]
        if len(amps) != 1:
            raise parameter_error(at, dict(term), "exactly one amplitude key")
        factor = TERM_KEYS[amps[0]]
        assert factor is not None
        h = cls.harmonic(
            _number(f"{at}.{amps[0]}", term[amps[0]]) * factor,
            term.get("angle", 0.0),
            term.get("order", 1),
            angle_deg=term.get("angle_deg"),
        )
        out = h if out is None else out + h
    return out
