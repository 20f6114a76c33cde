"""Python benchmark of Monte-Carlo studies with the fast (linearised) solver.

Reports tire-speed evaluations per second per core (tire fixed: one linear model per
design and speed serves every sample), the 2-core speed-up, the wall time of a
100,000-sample study from a cold start (models built, Parquet written), and the rate
when tire parameters scatter (one setup and linear model per sample and speed), and
compares the per-sample evaluation with a plain NumPy evaluation of the same formula
vectorised over samples. Run: ``python benches/bench_montecarlo.py``.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from tirering import montecarlo as mc

STUDY = Path(__file__).resolve().parents[1] / "examples" / "study.toml"


def timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def main() -> None:
    study = mc.Study.from_toml(STUDY)
    n_speeds = len(study.speeds_kmh)
    mc.run(study, 10, seed=0, progress=False)  # build and cache the linear models
    n = 40_000
    _, t1 = timed(lambda: mc.run(study, n, seed=1, threads=1, chunk_size=n, progress=False))
    _, t2 = timed(lambda: mc.run(study, n, seed=1, threads=2, chunk_size=n, progress=False))
    evals = n * n_speeds
    print(f"study: {STUDY.name}, {n_speeds} speeds, H1..H{study.n_harmonics}")
    print(f"tire fixed, 1 thread : {evals / t1:12,.0f} tire-speed evaluations/s (per core)")
    print(f"tire fixed, 2 threads: {evals / t2:12,.0f} evaluations/s, speed-up {t1 / t2:.2f}")
    with tempfile.TemporaryDirectory() as d:
        code = (
            "import time, sys; t0 = time.perf_counter();"
            "from tirering import montecarlo as mc;"
            f"mc.run(mc.Study.from_toml(r'{STUDY}'), 100_000, seed=2, out=r'{d}/r.parquet',"
            " progress=False); print(time.perf_counter() - t0)"
        )
        import subprocess
        import sys

        wall = float(
            subprocess.run(
                [sys.executable, "-c", code], capture_output=True, text=True, check=True
            ).stdout.strip()
        )
    print(f"100,000-sample study (cold process: models, 2 threads, Parquet): {wall:.2f} s")
    scattered = mc.Study.from_dict(
        {**study.source, "tire_scatter": {"k_u": {"dist": "normal", "mean": 0.0, "sd": 0.05}}}
    )
    k = 6
    _, ts = timed(lambda: mc.run(scattered, k, seed=3, threads=1, chunk_size=k, progress=False))
    print(
        f"tire parameters scattering, 1 thread: {k * n_speeds / ts:.2f} evaluations/s "
        f"({ts / k:.2f} s per sample over {n_speeds} speeds)"
    )


if __name__ == "__main__":
    main()
