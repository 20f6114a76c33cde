"""Study: ``Tire.from_tir`` across the tire zoo (``tests/data/make_sized_tir.py``: the
shared MF 6.1 file and seven sizes from 155/70R13 to 315/80R22.5). Fits each file and
prints, per file and load (0.5, 1, 1.5 FNOMIN), the errors of the coupled static state
against the MF 6.1 formulas — deflection, tangent vertical stiffness, contact length,
R_e drop (SPEC §11 tolerances 3, 3, 5, 10 %) — the standalone ring's deflection at
FNOMIN against the coupled one, the fitted belt width b / WIDTH, evaluations and wall
time, and a markdown table for docs/tire.md. Slow: a study, not a test.

Run: ``python benches/study_tir_sizes.py [FILE.tir ...]``.
"""

from __future__ import annotations

import math
import os
import sys
import time
from pathlib import Path

import tirering as tr
from tirering.tir import read_tir

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data"
FILES = [DATA / "MagicFormula61_Parameters.tir"] + [
    DATA / name
    for name in (
        "sized_155_70R13.tir",
        "sized_195_65R15.tir",
        "sized_225_45R17.tir",
        "sized_255_35R19.tir",
        "sized_265_70R17.tir",
        "sized_LT245_75R16.tir",
        "sized_315_80R22.5.tir",
    )
]
FRACTIONS = (0.5, 1.0, 1.5)
TOLERANCE = {"defl": 0.03, "Cz": 0.03, "2a": 0.05, "Re": 0.10}


def mf61(path: Path, fz: float) -> dict[str, float]:
    """The MF 6.1 characteristics at load ``fz`` (SPEC §11), written out here."""
    s = read_tir(path)
    v, c = s["VERTICAL"], s["CONTACT_PATCH"]
    r0, fz0, cz = s["DIMENSION"]["UNLOADED_RADIUS"], v["FNOMIN"], v["VERTICAL_STIFFNESS"]
    q2 = v.get("Q_FZ2", 0.0)
    q1 = math.sqrt((cz * r0 / fz0) ** 2 - 4 * q2)
    f = fz / fz0
    x = (-q1 + math.sqrt(q1**2 + 4 * q2 * f)) / (2 * q2) if q2 else f / q1
    u = fz / (cz * r0)
    a = r0 * (c["Q_RA2"] * u + c["Q_RA1"] * math.sqrt(u))
    re = r0 * v.get("Q_RE0", 1.0) - (fz0 / cz) * (
        v["DREFF"] * math.atan(v["BREFF"] * f) + v["FREFF"] * f
    )
    return {
        "R0": r0,
        "defl": x * r0,
        "Cz": math.sqrt(q1**2 + 4 * q2 * f) * fz0 / r0,
        "2a": 2 * a,
        "drop": r0 - re,
    }


def errors(tire: tr.Tire, path: Path, fz: float) -> dict[str, float]:
    """Relative errors of the coupled static state at ``fz`` against MF 6.1."""
    mf = mf61(path, fz)
    st = tr.static_state(tire, fz, 0.0)
    return {
        "defl": (tire.free_radius - st["loaded_radius"]) / mf["defl"] - 1,
        "Cz": st["tangent_vertical_stiffness"] / mf["Cz"] - 1,
        "2a": st["contact_length"] / mf["2a"] - 1,
        "Re": (tire.free_radius - st["effective_radius"]) / mf["drop"] - 1,
    }


def main(files: list[Path]) -> None:
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()}")
    table = []
    for path in files:
        t0 = time.perf_counter()
        result = tr.fit_tir(path)
        wall = time.perf_counter() - t0
        t, s = result.tire, read_tir(path)
        fz0 = float(s["VERTICAL"]["FNOMIN"])
        width = float(s["DIMENSION"]["WIDTH"])
        try:
            ring = tr.solve_contact(t, fz0, omega=0.0).deflection
        except (tr.ConvergenceError, tr.ParameterError):  # the standalone ring fails
            ring = math.nan
        coupled = t.free_radius - tr.static_state(t, fz0, 0.0)["loaded_radius"]
        print(f"\n{path.name}: {wall:.1f} s, {result.evaluations} evaluations")
        print(
            f"  b = {t.b:.4g} m = {t.b / width:.3f} WIDTH, ring/coupled deflection "
            f"{ring / coupled:.2f}, k_u {t.k_u:.3g}, k_v {t.k_v:.3g}"
        )
        cells, out = [], 0
        for frac in FRACTIONS:
            e = errors(t, path, frac * fz0)
            bad = [k for k, v in e.items() if abs(v) > TOLERANCE[k]]
            out += len(bad)
            text = " / ".join(
                f"{'**' if k in bad else ''}{100 * v:+.1f}{'**' if k in bad else ''}"
                for k, v in e.items()
            )
            print(f"  {frac:.1f} FNOMIN: defl / Cz / 2a / R_e drop = {text} %")
            cells.append(text)
        name = (
            path.stem.replace("sized_", "").replace("_", "/", 1)
            if "sized_" in path.name
            else path.stem
        )
        table.append(
            f"| {name} | {' | '.join(cells)} | {t.b / width:.2f} | {ring / coupled:.2f} | "
            f"{out} | {result.evaluations} |"
        )
    print("\n| file | 0.5 F_z0 | 1.0 F_z0 | 1.5 F_z0 | b/WIDTH | ring/coupled defl | out | evals |")
    print("|---|---|---|---|---|---|---|---|")
    print("\n".join(table))


if __name__ == "__main__":
    main([Path(p) for p in sys.argv[1:]] or FILES)
