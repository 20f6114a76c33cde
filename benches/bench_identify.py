"""Identification + HSU forecast for an unseen tire design (docs/identify.md).

Measurements: 3 speeds x 2 signals (Fz, Fx) x orders 1-3; forecast: 12 speeds. The
tire design is new to the process, so its per-speed linear models (one per speed, all
orders at once) are built inside the timed call; a second identification of the same
design shows the cost of the least-squares algebra alone. Goal: <= 0.5 s cold.
Run: ``python benches/bench_identify.py [--repeat N]``.

``--coverage [N]``: the calibration study of the reported sd (docs/identify.md): the
share of 1-sd intervals that hold the true source component, with and without sd
columns, (a) on fast-solver data with 2 % / 0.02 rad noise (400 draws on one design),
(b) on time-stepping data of one source set with 1 % / 0.01 rad noise (400 draws), and
(c) over N source sets with random angles (time stepping of each at 40/80/120 km/h,
one noise draw each), where the fast solver's model error differs from set to set.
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


SPEEDS_COVERAGE = [40.0, 80.0, 120.0]


def _sources(u: float, r: float, e: float) -> dict:
    return {
        "unbalance": tr.Unbalance(0.015, u),
        "runout": tr.Runout.harmonic(2e-4, r),
        "stiffness_variation": tr.StiffnessVariation.harmonic(0.03, e),
    }


def _truth(u: float, r: float, e: float) -> np.ndarray:
    return np.array([0.015 * np.exp(1j * u), 2e-4 * np.exp(1j * r), 0.03 * np.exp(1j * e)])


def _hits(out: dict, z: np.ndarray) -> np.ndarray:
    """(D, 6) booleans: component inside its 1-sd interval (re, im per source)."""
    re = np.abs(out["real"] - z.real) < out["sd_real"]
    im = np.abs(out["imag"] - z.imag) < out["sd_imag"]
    return np.stack([re, im], -1).reshape(len(re), -1)


def _draws(res, clean, z, rel, sdp, n, given, rng) -> np.ndarray:
    pp0, ph0 = clean.peak_to_peak.to_numpy(), clean.phase.to_numpy()
    pp = pp0 * (1 + rel * rng.standard_normal((n, len(clean))))
    ph = ph0 + sdp * rng.standard_normal((n, len(clean)))
    kw = {"sd_peak_to_peak": rel * pp0[None], "sd_phase": sdp} if given else {}
    return _hits(res.refit(pp, ph, **kw), z)


def _time_stepping(tire: tr.Tire, src: dict) -> pd.DataFrame:
    sweep = tr.speed_sweep(tire, SPEEDS_COVERAGE, LOAD, progress=False, **src)
    long = tr.read_measurements(sweep)
    return long[long.signal != "my"].reset_index(drop=True)


def coverage(n_sets: int) -> None:
    tire = tr.Tire.paper_205_55r16()
    labels = [f"{s}.{p}" for s in ("unbalance", "runout", "stiffness") for p in ("re", "im")]
    print("| data | sd | " + " | ".join(labels) + " |")
    print("|---" * (len(labels) + 2) + "|")

    def row(name: str, given: bool, h: np.ndarray) -> None:
        cells = " | ".join(f"{100 * v:.1f} %" for v in h.mean(axis=0))
        print(f"| {name} | {'given' if given else 'residuals'} | {cells} |")

    rng = np.random.default_rng(1)
    angles = (1.0, 0.3, 2.0)
    lin = []
    for v in SPEEDS_COVERAGE:
        h = tr.steady_harmonics(tire, v, LOAD, **_sources(*angles))
        for s in ("fz", "fx"):
            t = h.harmonics(s).iloc[0]
            lin.append(
                {
                    "speed_kmh": v,
                    "signal": s,
                    "order": 1,
                    "peak_to_peak": t.peak_to_peak,
                    "phase": t.phase,
                }
            )
    lin_df = pd.DataFrame(lin)
    res = tr.identify(tire, lin_df, load=LOAD, model_error=0.0)
    for given in (True, False):
        row(
            "fast solver, 2 %, model_error=0",
            given,
            _draws(res, lin_df, _truth(*angles), 0.02, 0.02, 400, given, rng),
        )
    ts = _time_stepping(tire, _sources(*angles))
    res = tr.identify(tire, ts, load=LOAD)
    for given in (True, False):
        row(
            "time stepping, one source set, 1 %",
            given,
            _draws(res, ts, _truth(*angles), 0.01, 0.01, 400, given, rng),
        )
    hits: dict[bool, list[np.ndarray]] = {True: [], False: []}
    for _ in range(n_sets):
        ang = tuple(rng.uniform(-np.pi, np.pi, 3))
        ts = _time_stepping(tire, _sources(*ang))
        res = tr.identify(tire, ts, load=LOAD)
        for given in (True, False):
            hits[given].append(_draws(res, ts, _truth(*ang), 0.01, 0.01, 1, given, rng))
    for given in (True, False):
        row(f"time stepping, {n_sets} random source sets, 1 %", given, np.concatenate(hits[given]))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3, help="unseen designs to time")
    ap.add_argument(
        "--coverage",
        type=int,
        nargs="?",
        const=100,
        default=None,
        metavar="N",
        help="run the sd calibration study with N random source sets (default 100)",
    )
    args = ap.parse_args()
    if args.coverage is not None:
        coverage(args.coverage)
        return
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
