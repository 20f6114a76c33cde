"""MF-Tyre / MF-Swift property files (``.tir``): the rigid-ring group of a Tire (SPEC §8).

Only these keys set parameters: BELT_MASS -> m_b, BELT_IYY -> I_b,
FREQ_LONG -> k_bx = k_bz = m_b (2 pi FREQ_LONG)^2, FREQ_WINDUP -> k_bt = I_b (2 pi
FREQ_WINDUP)^2, DAMP_LONG -> zeta_bx = zeta_bz, DAMP_WINDUP -> zeta_bt. UNLOADED_RADIUS,
WIDTH, NOMPRES, FNOMIN and VERTICAL_STIFFNESS are kept as metadata; the flexible ring
comes from ``base`` (default: the paper's tire) and is never rewritten silently.

:func:`mf61_targets` turns the file's MF 6.1 vertical, contact-patch and rolling-radius
characteristics (SPEC §11) into fit targets for the flexible ring.

This module is a parser only: it knows nothing of the model (the comparison of a
tire with its file lives in :mod:`tirering.fit`).
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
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

#: The [UNITS] every value read here assumes (MF-Tyre's SI set). A file in other units is
#: refused naming the entry; it is not converted key by key.
UNITS = {
    "LENGTH": ("meter", "metre", "m"),
    "FORCE": ("newton", "n"),
    "MASS": ("kg", "kilogram"),
    "TIME": ("second", "s", "sec"),
    "ANGLE": ("radian", "radians", "rad"),
    "PRESSURE": ("pascal", "pa"),
}
#: Plausible SI ranges of the keys read here, from a scooter tire to a truck tire, each
#: with a hint at the unit a value outside looks like (SPEC §8: refused, not guessed).
PLAUSIBLE: dict[str, tuple[float, float, str]] = {
    "UNLOADED_RADIUS": (0.1, 1.5, "m (mm? give metres: 394.3 mm is 0.3943)"),
    "WIDTH": (0.02, 1.0, "m (mm? give metres: 255 mm is 0.255)"),
    "NOMPRES": (2e4, 2e6, "Pa (kPa or bar? give Pa: 260 kPa is 260000)"),
    "FNOMIN": (50.0, 2e5, "N (kN? give N: 6.75 kN is 6750)"),
    "VERTICAL_STIFFNESS": (1e4, 1e8, "N/m (N/mm? give N/m: 300 N/mm is 300000)"),
    "BELT_MASS": (0.1, 500.0, "kg"),
    "BELT_IYY": (1e-3, 500.0, "kg m^2"),
    "FREQ_LONG": (1.0, 1000.0, "Hz"),
    "FREQ_WINDUP": (1.0, 1000.0, "Hz"),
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
    _check_units(sections)
    return sections


def _check_units(sections: dict[str, dict[str, float | str]]) -> None:
    """Refuse a file whose [UNITS] are not SI, and a key read here whose value lies
    outside :data:`PLAUSIBLE` (a unit mistake), naming the entry and the unit."""
    for entry, value in sections.get("UNITS", {}).items():
        names = UNITS.get(entry)
        if names is not None and str(value).strip().lower() not in names:
            raise parameter_error(
                f"UNITS.{entry}", value, f"'{names[0]}' (SI; convert the file to SI units)"
            )
    for key, (low, high, unit) in PLAUSIBLE.items():
        v = tir_value(sections, key, "")
        if isinstance(v, float) and math.isfinite(v) and v > 0 and not low <= v <= high:
            raise parameter_error(key, v, f"{low:g}..{high:g} {unit}")


def tir_value(sections: dict[str, dict[str, float | str]], key: str, section: str) -> Any:
    """``key`` from ``section`` (or, failing that, from any section); None if absent."""
    if key in sections.get(section, {}):
        return sections[section][key]
    for values in sections.values():
        if key in values:
            return values[key]
    return None


def rigid_ring_from_tir(path: str | Path) -> tuple[dict[str, float], dict[str, Any]]:
    """(rigid-ring parameters, metadata) from a ``.tir`` file; a missing or non-positive
    required key is a ParameterError naming every missing one (:func:`require_keys`)."""
    sections = read_tir(path)
    require_keys(sections, fit=False)
    vals: dict[str, float] = {}
    for key, section in REQUIRED.items():
        v = tir_value(sections, key, section)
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
        v = tir_value(sections, key, section)
        if v is not None:
            meta[key] = v
    return params, meta


def _number(sections: dict[str, dict[str, float | str]], key: str, section: str) -> float | None:
    v = tir_value(sections, key, section)
    if v is None:
        return None
    if isinstance(v, str) or not math.isfinite(v):
        raise parameter_error(key, v, "a finite number in the .tir file")
    return float(v)


def _required(sections: dict[str, dict[str, float | str]], key: str, section: str) -> float:
    v = _number(sections, key, section)
    if v is None or v <= 0:
        raise parameter_error(key, v, f"present in [{section}] of the .tir file and > 0")
    return v


#: Keys a whole-tire fit reads beyond :data:`REQUIRED` (the rigid ring), by section.
FIT_REQUIRED = {
    "UNLOADED_RADIUS": "DIMENSION",
    "WIDTH": "DIMENSION",
    "NOMPRES": "OPERATING_CONDITIONS",
    "FNOMIN": "VERTICAL",
    "VERTICAL_STIFFNESS": "VERTICAL",
}
#: Belt width b of a fit as fractions of WIDTH: (low, start, high) (SPEC §11).
WIDTH_RANGE = (0.5, 0.75, 1.0)


def require_keys(sections: dict[str, dict[str, float | str]], fit: bool) -> None:
    """Refuse a file that lacks a key the tire needs — the rigid ring's
    (:data:`REQUIRED`) and, with ``fit``, the fit's (:data:`FIT_REQUIRED`) — naming
    every missing key at once and the way round (SPEC §11). The error's
    ``parameter`` is the first missing key, ``.missing`` all of them."""
    needed = {**REQUIRED, **(FIT_REQUIRED if fit else {})}
    missing = [k for k, sec in needed.items() if not isinstance(tir_value(sections, k, sec), float)]
    if not missing:
        return
    where = ", ".join(f"[{needed[k]}] {k}" for k in missing)
    belt = [k for k in missing if k in REQUIRED]
    if belt:
        way = (
            "an MF-Swift (MF 6.1/6.2) file has them; for an MF 5.2 file add the belt keys "
            "(e.g. from a tire of similar size; Tire.from_tir(path, fit=False) needs them too)"
        )
    else:
        way = (
            "add them, or use Tire.from_tir(path, fit=False): the file's rigid ring on the "
            "base tire's flexible ring, no fit"
        )
    err = parameter_error(missing[0], None, f"present in the .tir file; missing: {where}; {way}")
    err.missing = tuple(missing)  # type: ignore[attr-defined]
    raise err


#: Target loads of :func:`mf61_targets`, as fractions of FNOMIN (SPEC §11).
LOAD_FRACTIONS = (0.5, 1.0, 1.5)
#: Weight of the rows at FNOMIN (the uniformity-test load) relative to 0.5 and 1.5 FNOMIN,
#: which shape the curve: the ring cannot follow every MF 6.1 curve at once.
NOMINAL_WEIGHT = 30.0
#: Quantities whose FNOMIN row weighs :data:`NOMINAL_WEIGHT`.
NOMINAL_ROWS = ("deflection", "vertical_stiffness", "contact_length", "effective_radius")
#: Tolerance of each MF 6.1 target (SPEC §11); the target's sd is a third of it.
TOLERANCE = {
    "free_radius": 1e-12,
    "ring_deflection": 1.0 / 3.0,
    "deflection": 0.03,
    "vertical_stiffness": 0.03,
    "contact_length": 0.05,
    "effective_radius": 0.10,
}


def mf61_targets(
    path: str | Path,
    load_fractions: Sequence[float] = LOAD_FRACTIONS,
    *,
    stiffness_at_every_load: bool = True,
) -> list[dict[str, Any]]:
    """Fit targets from the MF 6.1 formulas of a ``.tir`` file (SPEC §11), at nominal
    pressure and zero speed, loads ``load_fractions`` x FNOMIN (default 0.5, 1, 1.5):

    - ``free_radius`` = UNLOADED_RADIUS (R0);
    - ``deflection`` rho from F_z = (Q_FZ1 rho/R0 + Q_FZ2 (rho/R0)^2) F_z0 with
      Q_FZ1 = sqrt((C_z R0/F_z0)^2 - 4 Q_FZ2) unless the file gives a non-zero Q_FZ1
      (Q_FZ2 = 0 where absent), compared with the model's R + h0 - R_l. MF measures
      rho from R_Omega = Q_RE0 R0 (0.12 mm below R0 for the shared file, 0.5 % of rho
      at FNOMIN); the target is rho itself, the stricter of the two readings here;
    - ``ring_deflection`` of the standalone ring at F_z0 near rho (sd 10 %, tolerance a
      third: the ring alone within a factor 1.5 of the tire, SPEC §11);
    - ``vertical_stiffness`` at every load (at F_z0 only without ``stiffness_at_every_load``):
      dF_z/drho = sqrt(Q_FZ1^2 + 4 Q_FZ2 F_z/F_z0) F_z0/R0 (= C_z at F_z0 when Q_FZ1 is
      computed);
    - ``contact_length`` 2a, a = R0 (Q_RA2 F_z/(C_z R0) + Q_RA1 sqrt(F_z/(C_z R0))),
      where Q_RA1 and Q_RA2 are given;
    - ``effective_radius`` R_e = R0 Q_RE0 - (F_z0/C_z)(DREFF atan(BREFF F_z/F_z0)
      + FREFF F_z/F_z0), where BREFF, DREFF and FREFF are given (Q_RE0 = 1 if absent).

    Each row carries ``tolerance`` (SPEC §11: 3 %, 3 %, 5 %, 10 % of the drop), an sd
    of a third of it and a weight (:data:`NOMINAL_WEIGHT` at FNOMIN, 1 elsewhere). A
    missing or non-positive UNLOADED_RADIUS, FNOMIN or VERTICAL_STIFFNESS is a
    ParameterError naming the key."""
    sections = read_tir(path)
    r0 = _required(sections, "UNLOADED_RADIUS", "DIMENSION")
    fz0 = _required(sections, "FNOMIN", "VERTICAL")
    cz = _required(sections, "VERTICAL_STIFFNESS", "VERTICAL")
    q_fz2 = _number(sections, "Q_FZ2", "VERTICAL") or 0.0
    q_fz1 = _number(sections, "Q_FZ1", "VERTICAL") or 0.0
    if q_fz2 < 0:
        raise parameter_error("Q_FZ2", q_fz2, ">= 0")
    if q_fz1 == 0.0:
        disc = (cz * r0 / fz0) ** 2 - 4.0 * q_fz2
        if disc <= 0:
            raise parameter_error("Q_FZ2", q_fz2, f"< (C_z R0 / F_z0)^2 / 4 = {disc / 4 + q_fz2:g}")
        q_fz1 = math.sqrt(disc)
    elif q_fz1 < 0:
        raise parameter_error("Q_FZ1", q_fz1, "> 0")

    def row(quantity: str, value: float, load: float | None = None) -> dict[str, Any]:
        tol = TOLERANCE[quantity]
        scale = r0 - value if quantity == "effective_radius" else value
        return {
            "quantity": quantity,
            "value": value,
            "load": math.nan if load is None else load,
            "sd": scale * max(tol, 0.03) / 3.0,
            "weight": NOMINAL_WEIGHT if load == fz0 and quantity in NOMINAL_ROWS else 1.0,
            "tolerance": tol,
        }

    q_re0 = _number(sections, "Q_RE0", "VERTICAL") or 1.0
    rows = [row("free_radius", r0)]
    loads = [float(f) * fz0 for f in load_fractions]
    for fz in loads:
        f = fz / fz0
        x = 2.0 * f / (q_fz1 + math.sqrt(q_fz1**2 + 4.0 * q_fz2 * f))  # rho / R0
        rows.append(row("deflection", x * r0, fz))
        if fz == fz0:
            rows.append(row("ring_deflection", x * r0, fz))
    for fz in loads:  # dF_z/drho = (Q_FZ1 + 2 Q_FZ2 rho/R0) F_z0/R0 = C_z at F_z0
        k = math.sqrt(q_fz1**2 + 4.0 * q_fz2 * fz / fz0) * fz0 / r0
        if fz == fz0 or stiffness_at_every_load:
            rows.append(row("vertical_stiffness", k, fz))
    q_ra1 = _number(sections, "Q_RA1", "CONTACT_PATCH")
    q_ra2 = _number(sections, "Q_RA2", "CONTACT_PATCH")
    if q_ra1 is not None and q_ra2 is not None:
        for fz in loads:
            u = fz / (cz * r0)
            rows.append(row("contact_length", 2.0 * r0 * (q_ra2 * u + q_ra1 * math.sqrt(u)), fz))
    breff, dreff, freff = (_number(sections, k, "VERTICAL") for k in ("BREFF", "DREFF", "FREFF"))
    if breff is not None and dreff is not None and freff is not None:
        for fz in loads:
            f = fz / fz0
            re = r0 * q_re0 - (fz0 / cz) * (dreff * math.atan(breff * f) + freff * f)
            rows.append(row("effective_radius", re, fz))
    return rows
