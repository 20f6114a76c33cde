"""MF-Tyre / MF-Swift property files (``.tir``): the rigid-ring group of a Tire (SPEC §8).

Only these keys set parameters: BELT_MASS -> m_b, BELT_IYY -> I_b,
FREQ_LONG -> k_bx = k_bz = m_b (2 pi FREQ_LONG)^2, FREQ_WINDUP -> k_bt = I_b (2 pi
FREQ_WINDUP)^2, DAMP_LONG -> zeta_bx = zeta_bz, DAMP_WINDUP -> zeta_bt. UNLOADED_RADIUS,
WIDTH, NOMPRES, FNOMIN and VERTICAL_STIFFNESS are kept as metadata; the flexible ring
comes from ``base`` (default: the paper's tire) and is never rewritten silently.

This module is a parser only: it knows nothing of the model (the comparison of a
tire with its file lives in :mod:`tirering.fit`).
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

from .errors import parameter_error

REQUIRED = {
    "BELT_MASS": "INERTIA",
    "BELT_IYY": "INERTIA",
    "FREQ_LONG": "STRUCTURAL",
    "FREQ_WINDUP": "STRUCTURAL",
    "DAMP_LONG": "STRUCTURAL",
    "DAMP_WINDUP": "STRUCTURAL",
}
METADATA = {
    "UNLOADED_RADIUS": "DIMENSION",
    "WIDTH": "DIMENSION",
    "NOMPRES": "OPERATING_CONDITIONS",
    "FNOMIN": "VERTICAL",
    "VERTICAL_STIFFNESS": "VERTICAL",
}

_LINE = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*=\s*(.*?)\s*$")


def read_tir(path: str | Path) -> dict[str, dict[str, float | str]]:
    """Parse a ``.tir`` file into {SECTION: {KEY: value}}; numbers become floats,
    quoted values strings; ``$`` starts a comment; lines outside ``KEY = value`` are
    ignored."""
    sections: dict[str, dict[str, float | str]] = {}
    current = ""
    text = Path(path).read_text(encoding="utf-8", errors="replace")
    for raw in text.splitlines():
        line = raw.strip()
        if not line or line.startswith(("$", "!")):
            continue
        if line.startswith("[") and "]" in line:
            current = line[1 : line.index("]")].strip().upper()
            sections.setdefault(current, {})
            continue
        m = _LINE.match(line)
        if not m:
            continue
        key, value = m.group(1).upper(), m.group(2)
        if value.startswith("'"):
            end = value.find("'", 1)
            sections.setdefault(current, {})[key] = value[1 : end if end > 0 else None].strip()
            continue
        value = value.split("$", 1)[0].strip()
        try:
            sections.setdefault(current, {})[key] = float(value)
        except ValueError:
            sections.setdefault(current, {})[key] = value
    return sections


def _lookup(sections: dict[str, dict[str, float | str]], key: str, section: str) -> Any:
    if key in sections.get(section, {}):
        return sections[section][key]
    for values in sections.values():
        if key in values:
            return values[key]
    return None


def rigid_ring_from_tir(path: str | Path) -> tuple[dict[str, float], dict[str, Any]]:
    """(rigid-ring parameters, metadata) from a ``.tir`` file; a missing or non-positive
    required key is a ParameterError naming it."""
    sections = read_tir(path)
    vals: dict[str, float] = {}
    for key, section in REQUIRED.items():
        v = _lookup(sections, key, section)
        allowed = "present in the .tir file as a number"
        if v is None or isinstance(v, str) or not math.isfinite(v):
            raise parameter_error(key, v, allowed)
        if v < 0 or (v == 0 and not key.startswith("DAMP")):
            raise parameter_error(key, v, "> 0" if not key.startswith("DAMP") else ">= 0")
        vals[key] = float(v)
    m_b, i_b = vals["BELT_MASS"], vals["BELT_IYY"]
    w_long = 2 * math.pi * vals["FREQ_LONG"]
    w_wind = 2 * math.pi * vals["FREQ_WINDUP"]
    params = {
        "m_b": m_b,
        "I_b": i_b,
        "k_bx": m_b * w_long**2,
        "k_bz": m_b * w_long**2,
        "k_bt": i_b * w_wind**2,
        "zeta_bx": vals["DAMP_LONG"],
        "zeta_bz": vals["DAMP_LONG"],
        "zeta_bt": vals["DAMP_WINDUP"],
    }
    meta: dict[str, Any] = {"source": str(path)}
    for key, section in METADATA.items():
        v = _lookup(sections, key, section)
        if v is not None:
            meta[key] = v
    return params, meta
