"""Benchmark: wall time of ``Tire.from_tir`` (the whole-tire fit of the shared MF 6.1
file, cache cleared each time) against the cost of its model evaluations, measured in
the same run: the number of coupled setups the fit used times the median time of one
setup at FNOMIN. Goal (issue #10): <= 10 s. Writes ``docs/fig_from_tir_time.png``.

Run: ``python benches/bench_from_tir.py [REPEATS]`` (default 3).
"""

from __future__ import annotations

import os
import statistics
import sys
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import tirering as tr  # noqa: E402
from tirering import _fit  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
MF61 = ROOT / "tests" / "data" / "MagicFormula61_Parameters.tir"


def main(repeats: int) -> None:
    load_before = os.getloadavg()
    walls, evals = [], []
    for _ in range(repeats):
        _fit._TIR_CACHE.clear()
        t0 = time.perf_counter()
        result = tr.fit_tir(MF61)
        walls.append(time.perf_counter() - t0)
        evals.append(result.evaluations)
    tire = result.tire
    fz0 = float(tire.metadata["FNOMIN"])
    setups = []
    for _ in range(5):
        t0 = time.perf_counter()
        tr.static_state(tire, fz0, 0.0)
        setups.append(time.perf_counter() - t0)
    t_setup = statistics.median(setups)
    wall = statistics.median(walls)
    n_setups = statistics.median(evals) * 3  # three loads per model evaluation
    serial = n_setups * t_setup
    print(f"machine: {os.cpu_count()} cores, load average {load_before} -> {os.getloadavg()}")
    print(f"from_tir wall time: median {wall:.2f} s of {repeats} (all: {walls})")
    print(f"model evaluations: {evals} (x 3 coupled setups), one setup {1e3 * t_setup:.1f} ms")
    print(f"serial model time {serial:.2f} s; wall / serial model time = {wall / serial:.2f}")
    print(f"goal 10 s: {'met' if wall <= 10 else 'NOT met'}")
    fig, ax = plt.subplots(figsize=(6, 3.2))
    ax.barh(["from_tir (wall)", "setups x t_setup"], [wall, serial], color=["C0", "C1"])
    ax.axvline(10.0, color="k", ls="--", label="goal 10 s")
    ax.set_xlabel("seconds")
    ax.set_title(
        f"Tire.from_tir(MF61): {statistics.median(evals):.0f} evaluations, "
        f"setup {1e3 * t_setup:.0f} ms (load avg {load_before[0]:.1f})",
        fontsize=9,
    )
    ax.legend()
    fig.tight_layout()
    fig.savefig(ROOT / "docs" / "fig_from_tir_time.png", dpi=120)


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 3)
