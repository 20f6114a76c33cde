"""Benchmark: wall time of ``Tire.from_tir`` (the whole-tire fit, cache cleared each
time) for every file of the tire zoo (``tests/data/make_sized_tir.py``), with the number
of model evaluations (each one core call of three coupled setups, plus one standalone
contact for the ``ring_deflection`` row) and the median time of one coupled setup at
FNOMIN. Goal (SPEC §11): every fit within 10 s on 2 cores. Writes
``docs/fig_from_tir_time.png``.

Run: ``python benches/bench_from_tir.py [REPEATS] [FILE.tir ...]`` (default 1, the zoo).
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
sys.path.insert(0, str(ROOT / "benches"))
from study_tir_sizes import FILES  # noqa: E402


def main(repeats: int, files: list[Path]) -> None:
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()}")
    print("| file | from_tir wall (median) | evaluations | one setup at FNOMIN |")
    print("|---|---|---|---|")
    names, walls = [], []
    for path in files:
        times, evals = [], []
        for _ in range(repeats):
            _fit._TIR_CACHE.clear()
            t0 = time.perf_counter()
            result = tr.fit_tir(path)
            times.append(time.perf_counter() - t0)
            evals.append(result.evaluations)
        tire = result.tire
        fz0 = float(tire.metadata["FNOMIN"])
        setups = []
        for _ in range(3):
            t0 = time.perf_counter()
            tr.static_state(tire, fz0, 0.0)
            setups.append(time.perf_counter() - t0)
        wall = statistics.median(times)
        names.append(path.stem.replace("sized_", ""))
        walls.append(wall)
        print(
            f"| {path.name} | {wall:.1f} s | {statistics.median(evals):.0f} | "
            f"{1e3 * statistics.median(setups):.1f} ms |",
            flush=True,
        )
    print(f"load average after: {os.getloadavg()}")
    print(f"goal 10 s per fit: {'met' if max(walls) <= 10 else 'NOT met'} (max {max(walls):.1f} s)")
    fig, ax = plt.subplots(figsize=(6, 3.6))
    ax.barh(names, walls, color="C0")
    ax.axvline(10.0, color="k", ls="--", label="goal 10 s")
    ax.set_xlabel("Tire.from_tir wall time (s)")
    ax.set_title(f"tire zoo fits (load average {os.getloadavg()[0]:.1f})", fontsize=9)
    ax.legend()
    fig.tight_layout()
    fig.savefig(ROOT / "docs" / "fig_from_tir_time.png", dpi=120)


if __name__ == "__main__":
    args = sys.argv[1:]
    reps = int(args.pop(0)) if args and args[0].isdigit() else 1
    main(reps, [Path(p) for p in args] or FILES)
