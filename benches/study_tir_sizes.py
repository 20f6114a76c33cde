"""Study: ``Tire.from_tir`` across tire sizes (issue #10). Fits the shared MF 6.1 file
and the sized files derived from it (``tests/data/make_sized_tir.py``: 225/45R17,
265/70R17, 315/80R22.5) and prints, per file, the SPEC §11 checks at FNOMIN —
R + h0 = UNLOADED_RADIUS, b = WIDTH, deflection and tangent vertical stiffness of the
coupled static state within 3 %, contact length within 5 % of 2a — the largest error
off nominal, the undetermined parameters, evaluations and wall time. Slow (minutes for
the truck tire on a shared machine): a study, not a test.

Run: ``python benches/study_tir_sizes.py [FILE.tir ...]``.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import tirering as tr
from tirering.tir import read_tir

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data"
FILES = [
    DATA / "MagicFormula61_Parameters.tir",
    DATA / "sized_225_45R17.tir",
    DATA / "sized_265_70R17.tir",
    DATA / "sized_315_80R22.5.tir",
]


def main(files: list[Path]) -> None:
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()}")
    for path in files:
        t0 = time.perf_counter()
        result = tr.fit_tir(path)
        wall = time.perf_counter() - t0
        t, s = result.tire, read_tir(path)
        r = result.residuals.set_index("label")
        fz0 = float(s["VERTICAL"]["FNOMIN"])
        nominal = r[r.load == fz0]
        off = r[(r.load != fz0) & r.tolerance.notna()]
        print(f"\n{path.name}: {wall:.1f} s, {result.evaluations} evaluations")
        print(
            f"  R + h0 = {t.free_radius:.4f} (UNLOADED_RADIUS {s['DIMENSION']['UNLOADED_RADIUS']}),"
            f" b = {t.b} (WIDTH {s['DIMENSION']['WIDTH']}), p0 = {t.p0:g}"
        )
        for label, row in nominal.iterrows():
            ok = "ok" if abs(row.rel_error) <= row.tolerance else "NOT within"
            err, tol = 100 * row.rel_error, 100 * row.tolerance
            print(f"  {label:28s} {err:+7.2f} %  (tolerance {tol:g} %) {ok}")
        worst = off.rel_error.abs().idxmax()
        print(f"  worst off nominal: {worst} {100 * off.rel_error[worst]:+.2f} %")
        print(f"  undetermined: {', '.join(result.undetermined) or '-'}")


if __name__ == "__main__":
    main([Path(p) for p in sys.argv[1:]] or FILES)
