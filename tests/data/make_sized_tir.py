"""Write property files of other tire sizes, derived from the shared MF 6.1 file.

``python tests/data/make_sized_tir.py`` rewrites ``sized_*.tir`` beside this script:
the shared ``MagicFormula61_Parameters.tir`` (MIT, MFeval.jl) with the keys of
:data:`SIZES` replaced consistently per size — dimensions from the ISO size code
(UNLOADED_RADIUS = rim radius + aspect ratio x width), pressure, nominal load and
vertical stiffness of such a tire, the belt's mass, inertia and frequencies, and
the validity ranges. The dimensionless MF coefficients (Q_FZ2, Q_RA1/2, BREFF, DREFF,
FREFF, ...) are kept, except Q_FZ2, scaled with (C_z R0 / F_z0)^2 so that the load-deflection
curve has the shared file's shape relative to its nominal point (Q_FZ2 / Q_FZ1^2 kept).
These are test files for a fit across sizes, not measurements.
"""

from __future__ import annotations

import re
from pathlib import Path

HERE = Path(__file__).resolve().parent
SHARED = HERE / "MagicFormula61_Parameters.tir"
INCH = 0.0254


def _dimensions(width: float, aspect: float, rim_inch: float, rim_width_inch: float) -> dict:
    rim_radius = rim_inch * INCH / 2
    return {
        "UNLOADED_RADIUS": round(rim_radius + aspect * width, 4),
        "WIDTH": width,
        "ASPECT_RATIO": aspect,
        "RIM_RADIUS": round(rim_radius, 5),
        "RIM_WIDTH": round(rim_width_inch * INCH, 4),
    }


#: size -> (file name, key -> value).
SIZES: dict[str, tuple[str, dict[str, float]]] = {
    "225/45R17": (
        "sized_225_45R17.tir",
        {
            **_dimensions(0.225, 0.45, 17, 7.5),
            "INFLPRES": 250000,
            "NOMPRES": 250000,
            "MASS": 10.5,
            "IXX": 0.3,
            "IYY": 0.52,
            "BELT_MASS": 5.5,
            "BELT_IXX": 0.19,
            "BELT_IYY": 0.34,
            "FNOMIN": 4800,
            "VERTICAL_STIFFNESS": 265000,
            "FREQ_LONG": 85,
            "FREQ_WINDUP": 75,
            "FZMAX": 13000,
        },
    ),
    "265/70R17": (
        "sized_265_70R17.tir",
        {
            **_dimensions(0.265, 0.70, 17, 8.0),
            "INFLPRES": 240000,
            "NOMPRES": 240000,
            "MASS": 24.0,
            "IXX": 0.75,
            "IYY": 1.35,
            "BELT_MASS": 11.0,
            "BELT_IXX": 0.7,
            "BELT_IYY": 1.3,
            "FNOMIN": 7500,
            "VERTICAL_STIFFNESS": 270000,
            "FREQ_LONG": 70,
            "FREQ_WINDUP": 60,
            "FZMAX": 20000,
        },
    ),
    "315/80R22.5": (
        "sized_315_80R22.5.tir",
        {
            **_dimensions(0.315, 0.80, 22.5, 9.0),
            "LONGVL": 22.2,
            "INFLPRES": 850000,
            "NOMPRES": 850000,
            "MASS": 65.0,
            "IXX": 5.5,
            "IYY": 10.0,
            "BELT_MASS": 40.0,
            "BELT_IXX": 4.6,
            "BELT_IYY": 9.0,
            "FNOMIN": 35000,
            "VERTICAL_STIFFNESS": 785000,
            "FREQ_LONG": 60,
            "FREQ_WINDUP": 55,
            "PRESMIN": 600000,
            "PRESMAX": 1000000,
            "FZMAX": 80000,
        },
    ),
}


def derive(text: str, size: str, values: dict[str, float]) -> str:
    """``text`` with each key of ``values`` set (the line's comment kept)."""
    for key, value in values.items():
        pattern = re.compile(rf"^({key}\s*=\s*)([-+0-9.eE]+)(.*)$", re.MULTILINE)
        text, n = pattern.subn(
            lambda m, v=value: f"{m.group(1)}{v!s:<15}{m.group(3).lstrip()}", text
        )
        if n != 1:
            raise KeyError(f"{key}: {n} lines in the shared file")
    header = (
        f"$ {size}: derived from MagicFormula61_Parameters.tir (MIT, MFeval.jl) by "
        "tests/data/make_sized_tir.py\n"
    )
    return header + text


def _q_fz2(values: dict[str, float], shared: str) -> float:
    """Q_FZ2 with Q_FZ2 / Q_FZ1^2 of the shared file (Q_FZ1 from C_z, R0, F_z0)."""

    def key(name: str, text: str) -> float:
        m = re.search(rf"^{name}\s*=\s*([-+0-9.eE]+)", text, re.MULTILINE)
        assert m is not None, name
        return float(m.group(1))

    ratio = (values["VERTICAL_STIFFNESS"] * values["UNLOADED_RADIUS"] / values["FNOMIN"]) / (
        key("VERTICAL_STIFFNESS", shared) * key("UNLOADED_RADIUS", shared) / key("FNOMIN", shared)
    )
    return round(key("Q_FZ2", shared) * ratio**2, 4)


def main() -> None:
    shared = SHARED.read_text(encoding="utf-8")
    for size, (name, values) in SIZES.items():
        values = {**values, "Q_FZ2": _q_fz2(values, shared)}
        (HERE / name).write_text(derive(shared, size, values), encoding="utf-8")
        print(f"{size}: {name}")


if __name__ == "__main__":
    main()
