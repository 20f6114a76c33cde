"""Identification + HSU forecast for an unseen tire design (docs/identify.md).

Measurements: 3 speeds x 2 signals (Fz, Fx) x orders 1-3; forecast: 12 speeds. The
tire design is new to the process, so its per-speed linear models (one per speed, all
orders at once) are built inside the timed call; a second identification of the same
design shows the cost of the least-squares algebra alone. Goal: <= 0.5 s cold.
Run: ``python benches/bench_identify.py [--repeat N]``.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
import pandas as pd

import tirering as tr

LOAD = 4000.0
SPEEDS = [40.0, 80.0, 120.0]
FORECAST = list(np.linspace(20.0, 240.0, 12))


def measurements(tire: tr.Tire) -> pd.DataFrame:
    """Harmonics of a tire with a 15 g unbalance, three orders of run-out and stiffness
    variation, from the fast solver, with 1 % / 0.01 rad noise."""
    src = {
        "unbalance": tr.Unbalance(0.015, 1.0),
        "runout": tr.Runout.harmonics([(1, 2e-4, 0.3), (2, 1e-4, 1.1), (3, 5e-5, -0.4)]),
        "stiffness_variation": tr.StiffnessVariation.harmonics(
            [(1, 0.03, 2.0), (2, 0.02, 0.5), (3, 0.01, 2.5)]
        ),
    }
    rng = np.random.default_rng(0)
    rows = []
    for v in SPEEDS:
        h = tr.steady_harmonics(tire, v, LOAD, n_harmonics=3, **src)
        for s in ("fz", "fx"):
            t = h.harmonics(s)
            for k in (1, 2, 3):
                pp = t.peak_to_peak[k - 1]
                rows.append(
                    {
                        "speed_kmh": v,
                        "signal": s,
                        "order": k,
                        "peak_to_peak": pp * (1 + 0.01 * rng.standard_normal()),
                        "phase": t.phase[k - 1] + 0.01 * rng.standard_normal(),
                        "sd_peak_to_peak": 0.01 * pp,
                        "sd_phase": 0.01,
                    }
                )
    return pd.DataFrame(rows)


def run(tire: tr.Tire, data: pd.DataFrame) -> tuple[float, float, tr.Identification]:
    t0 = time.perf_counter()
    res = tr.identify(tire, data, load=LOAD, orders=(1, 2, 3))
    t1 = time.perf_counter()
    res.predict(FORECAST)
    t2 = time.perf_counter()
    return t1 - t0, t2 - t1, res


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3, help="unseen designs to time")
    args = ap.parse_args()
    base = tr.Tire.paper_205_55r16()
    data = measurements(base)
    print(f"cores: {os.cpu_count()}, load average: {os.getloadavg()[0]:.1f}")
    print(
        "| design | identify cold (s) | forecast 12 speeds cold (s) | total cold (s) |"
        " identify warm (s) | forecast warm (s) |"
    )
    print("|---|---|---|---|---|---|")
    totals = []
    for i in range(args.repeat):
        tire = base.replace(k_tread_n=base.k_tread_n * (1.03 + 0.01 * i))  # unseen design
        ti, tp, _ = run(tire, data)
        wi, wp, res = run(tire, data)
        totals.append(ti + tp)
        print(
            f"| k_tread_n x {1.03 + 0.01 * i:.2f} | {ti:.3f} | {tp:.3f} | {ti + tp:.3f} |"
            f" {wi:.3f} | {wp:.3f} |"
        )
    print(
        f"\nmedian cold total: {np.median(totals):.3f} s (goal <= 0.5 s); "
        f"identifiable: {res.identifiable}, condition number {res.condition_number:.3g}"
    )


if __name__ == "__main__":
    main()
