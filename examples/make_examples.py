"""Writes the sample input files of the README and the docs into this folder, from the
model itself (run: ``python examples/make_examples.py``; deterministic, a few seconds).

- ``measurements.csv``: measured H1 harmonics of Fz and Fx (RFV, TFV) at 7, 60 and
  100 km/h, 4 kN, of the paper's tire with a 15 g unbalance at 60 deg, a 0.2 mm tread
  run-out at 30 deg and a 3 % stiffness variation at 115 deg (the fast solver, then 1 %
  / 0.6 deg Gaussian measurement noise, given as the sd columns); the input of
  ``tirering identify`` and :func:`tirering.identify`.
- ``laser.csv``: that tread run-out as a laser would trace it (``angle_deg``,
  ``runout_mm``, 360 points); a known run-out for the identification.
- ``targets.csv``: lab targets of the "lab tire" of docs/tire.md (the paper's tire with
  EI 2.8 N m^2, k_u 5.0e5, k_v 2.3e5, k'_E 3.3e7 N/m^2, h0 10.5 mm, the same free
  radius): deflection at 2..6 kN on the fixed spindle, the tangent stiffness and the
  rolling radius at 4 kN, contact lengths at 2, 4 and 6 kN, the free radius and the ring
  modes n = 1..6 of the free tire; exact model values with a 1 % sd (0.5 % for the
  modes); the input of ``tirering fit`` and :func:`tirering.fit_tire`.

``case.toml`` (a case file of ``tirering harmonics --case``) and ``study.toml`` (a
Monte-Carlo study) are written by hand: they document their formats.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

import tirering as tr

HERE = Path(__file__).resolve().parent
LOAD = 4000.0
SPEEDS_KMH = (7.0, 60.0, 100.0)
SOURCES = {
    "unbalance": tr.Unbalance(0.015, angle_deg=60.0),
    "runout": tr.Runout.harmonic(0.2e-3, angle_deg=30.0),
    "stiffness_variation": tr.StiffnessVariation.harmonic(0.03, angle_deg=115.0),
}
#: Relative sd of a measured peak-to-peak and sd of a measured phase (deg).
SD_PP, SD_PHASE_DEG = 0.01, 0.6


def measurements(tire: tr.Tire, seed: int = 17) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    rows = []
    for v in SPEEDS_KMH:
        h = tr.steady_harmonics(tire, v, LOAD, **SOURCES)
        for signal in ("fz", "fx"):
            first = h.harmonics(signal).iloc[0]
            pp = first.peak_to_peak * (1 + SD_PP * rng.standard_normal())
            phase = math.degrees(first.phase) + SD_PHASE_DEG * rng.standard_normal()
            rows.append(
                {
                    "speed_kmh": v,
                    "signal": signal,
                    "order": 1,
                    "peak_to_peak": round(pp, 3),
                    "phase_deg": round(phase % 360.0, 2),
                    "sd_peak_to_peak": round(SD_PP * pp, 3),
                    "sd_phase_deg": SD_PHASE_DEG,
                }
            )
    return pd.DataFrame(rows)


def laser() -> pd.DataFrame:
    angle = np.arange(360) * 1.0
    runout = SOURCES["runout"]
    return pd.DataFrame(
        {"angle_deg": angle, "runout_mm": np.round(1e3 * runout(np.radians(angle)), 6)}
    )


def targets(tire: tr.Tire) -> pd.DataFrame:
    lab = tire.replace(EI=2.8, k_u=5.0e5, k_v=2.3e5, k_tread_n=3.3e7, h0=0.0105)
    lab = lab.replace(R=tire.free_radius - lab.h0, name="lab tire")
    rows: list[dict[str, float | str]] = [
        {"quantity": "free_radius", "value": lab.free_radius, "sd": 1e-4}
    ]
    for load in (2000.0, 3000.0, 4000.0, 5000.0, 6000.0):
        s = tr.static_state(lab, load, 0.0)
        rows.append({"quantity": "deflection", "value": s.deflection, "load": load})
        if load in (2000.0, 4000.0, 6000.0):
            rows.append({"quantity": "contact_length", "value": s.contact_length, "load": load})
        if load == 4000.0:
            stiffness = s.tangent_vertical_stiffness
            rows.append({"quantity": "vertical_stiffness", "value": stiffness, "load": load})
            rows.append({"quantity": "effective_radius", "value": s.effective_radius, "load": load})
    f = tr.natural_frequencies(lab, n_max=6).f_rot_fwd.to_numpy()
    rows += [
        {"quantity": "frequency", "value": f[n], "n": n, "sd": 0.005 * f[n]} for n in range(1, 7)
    ]
    df = pd.DataFrame(rows)
    df["sd"] = df["sd"].fillna(0.01 * df["value"])
    df["n"] = df["n"].astype("Int64")
    return df[["quantity", "value", "load", "n", "sd"]]


def main() -> None:
    tire = tr.Tire.paper_205_55r16()
    files = {
        "measurements.csv": measurements(tire),
        "laser.csv": laser(),
        "targets.csv": targets(tire),
    }
    for name, frame in files.items():
        frame.to_csv(HERE / name, index=False, float_format="%.10g")
        print(f"wrote {HERE / name}")


if __name__ == "__main__":
    main()
