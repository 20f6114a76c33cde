"""Write property files of other tire sizes, derived from the shared MF 6.1 file.

``python tests/data/make_sized_tir.py`` rewrites ``sized_*.tir`` (the tire zoo) beside
this script:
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


#: Where the values of :data:`SIZES` come from (also written into each file's header):
#: - UNLOADED_RADIUS, WIDTH, ASPECT_RATIO, RIM_RADIUS: the ISO 4000-1 / ETRTO size code
#:   (R0 = rim diameter / 2 + aspect ratio x section width; the nominal section width);
#:   RIM_WIDTH the ETRTO measuring rim of the size;
#: - NOMPRES: a typical placard pressure of the class (passenger 2.2-2.6 bar, SUV
#:   2.4 bar, light truck load range E 5.5 bar, truck 8.5 bar);
#: - FNOMIN: about 0.6-0.9 of the ETRTO/TRA maximum load of the size's usual load
#:   index at that pressure (the load index is in each entry's comment);
#: - VERTICAL_STIFFNESS: the published range for the class (passenger 150-330 kN/m,
#:   rising with rim size and falling with aspect ratio; light truck ~450 kN/m; truck
#:   ~800 kN/m at 8.5 bar) scaled with the pressure, about 1.4 p0 WIDTH per m of
#:   R0-dependent deflection as for the shared file's C_z / (p0 WIDTH) = 4.75;
#: - MASS, BELT_MASS, inertias: catalogue tire masses of the size; the belt (tread
#:   and belt package) about half of the tire mass, BELT_IYY = BELT_MASS x (0.93 R0)^2;
#: - FREQ_LONG, FREQ_WINDUP: MF-Swift's rigid-ring frequencies of the class (passenger
#:   75-90 Hz, SUV/light truck 65-70 Hz, truck 55-60 Hz).
#: They are test files for a fit across sizes, not measurements of a product.
SOURCES = (
    "dimensions from the ISO/ETRTO size code; NOMPRES a placard pressure of the class; "
    "FNOMIN ~0.6-0.9 of the load index's maximum load; VERTICAL_STIFFNESS, BELT_MASS, "
    "FREQ_* typical of the class (docs/tire.md); not a measured tire"
)


def _belt(mass: float, r0: float) -> dict[str, float]:
    """Tire and belt masses and inertias of a tire of ``mass`` kg and free radius r0."""
    belt = round(0.5 * mass, 2)
    return {
        "MASS": mass,
        "IXX": round(0.5 * mass * (0.8 * r0) ** 2, 3),
        "IYY": round(mass * (0.8 * r0) ** 2, 3),
        "BELT_MASS": belt,
        "BELT_IXX": round(0.5 * belt * (0.93 * r0) ** 2, 3),
        "BELT_IYY": round(belt * (0.93 * r0) ** 2, 3),
    }


def _size(
    width: float,
    aspect: float,
    rim_inch: float,
    rim_width_inch: float,
    *,
    pressure: float,
    fnomin: float,
    cz: float,
    mass: float,
    freq_long: float,
    freq_windup: float,
    fzmax: float,
    **extra: float,
) -> dict[str, float]:
    dims = _dimensions(width, aspect, rim_inch, rim_width_inch)
    return {
        **dims,
        "INFLPRES": pressure,
        "NOMPRES": pressure,
        **_belt(mass, dims["UNLOADED_RADIUS"]),
        "FNOMIN": fnomin,
        "VERTICAL_STIFFNESS": cz,
        "FREQ_LONG": freq_long,
        "FREQ_WINDUP": freq_windup,
        "FZMAX": fzmax,
        **extra,
    }


#: size -> (file name, key -> value): the tire zoo. Load index (LI) and its maximum
#: load per ETRTO in each comment.
SIZES: dict[str, tuple[str, dict[str, float]]] = {
    # LI 75: 387 kg = 3.8 kN
    "155/70R13": (
        "sized_155_70R13.tir",
        _size(
            0.155,
            0.70,
            13,
            4.5,
            pressure=220000,
            fnomin=2600,
            cz=150000,
            mass=6.0,
            freq_long=90,
            freq_windup=80,
            fzmax=7500,
        ),
    ),
    # LI 91: 615 kg = 6.0 kN
    "195/65R15": (
        "sized_195_65R15.tir",
        _size(
            0.195,
            0.65,
            15,
            6.0,
            pressure=230000,
            fnomin=4000,
            cz=205000,
            mass=8.5,
            freq_long=85,
            freq_windup=75,
            fzmax=11000,
        ),
    ),
    # LI 94: 670 kg = 6.6 kN
    "225/45R17": (
        "sized_225_45R17.tir",
        _size(
            0.225,
            0.45,
            17,
            7.5,
            pressure=250000,
            fnomin=4800,
            cz=265000,
            mass=10.5,
            freq_long=85,
            freq_windup=75,
            fzmax=13000,
        ),
    ),
    # LI 96: 710 kg = 7.0 kN
    "255/35R19": (
        "sized_255_35R19.tir",
        _size(
            0.255,
            0.35,
            19,
            9.0,
            pressure=260000,
            fnomin=5000,
            cz=320000,
            mass=11.5,
            freq_long=85,
            freq_windup=75,
            fzmax=14000,
        ),
    ),
    # SUV, LI 115: 1215 kg = 11.9 kN
    "265/70R17": (
        "sized_265_70R17.tir",
        _size(
            0.265,
            0.70,
            17,
            8.0,
            pressure=240000,
            fnomin=7500,
            cz=270000,
            mass=24.0,
            freq_long=70,
            freq_windup=60,
            fzmax=20000,
        ),
    ),
    # light truck, load range E, LI 120 at 5.5 bar: 1400 kg = 13.7 kN
    "LT245/75R16": (
        "sized_LT245_75R16.tir",
        _size(
            0.245,
            0.75,
            16,
            7.0,
            pressure=550000,
            fnomin=9000,
            cz=450000,
            mass=22.0,
            freq_long=68,
            freq_windup=60,
            fzmax=25000,
            PRESMAX=700000,
        ),
    ),
    # truck, LI 156 (single): 4000 kg = 39.2 kN
    "315/80R22.5": (
        "sized_315_80R22.5.tir",
        _size(
            0.315,
            0.80,
            22.5,
            9.0,
            pressure=850000,
            fnomin=35000,
            cz=785000,
            mass=65.0,
            freq_long=60,
            freq_windup=55,
            fzmax=80000,
            LONGVL=22.2,
            PRESMIN=600000,
            PRESMAX=1000000,
        ),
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
        f"tests/data/make_sized_tir.py\n$ sources: {SOURCES}\n"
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
