"""Python benchmark of issue #8's six figures, measured side by side in one run.

1. time stepping per simulated revolution at 120 km/h against the plain NumPy peer of
   the same loop (``bench_simulate.peer_revolution``; its spindle Fz is checked against
   the core's before any time is reported);
2. the whole ``simulate()`` call to a steady answer at 120 km/h (setup included), and
   its ratio to the peer's time for the same number of revolutions;
3. the fast solver for a tire design it has not seen (coupled setup + linearisation +
   one response), per speed;
4. Monte-Carlo with tire-parameter scatter, tire-speed evaluations per second on one
   core (the exact per-sample path, and the opt-in first-order expansion);
5. one ``solve_contact(load=4000, speed_kmh=120)`` (load control + R_e rule + the speed
   fixed point);
6. ``tirering reproduce`` (a fresh process, figures and tables written).

Run: ``python benches/bench_speed.py`` (about a minute; ``--no-reproduce`` skips 6).
Times are medians of repeated calls where a call is short. The machine state (load
average, cores) is printed with the figures.
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from bench_simulate import peer_revolution  # noqa: E402

import tirering as tr  # noqa: E402
from tirering import montecarlo as mc  # noqa: E402

STUDY = Path(__file__).resolve().parents[1] / "examples" / "study.toml"


def median_time(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def unseen_tires(base: tr.Tire, count: int) -> list[tr.Tire]:
    """Designs no cache has seen: k_u and k_tread_n nudged by a different amount each."""
    return [
        base.replace(k_u=base.k_u * (1 + 1e-3 * (i + 1)), k_tread_n=base.k_tread_n * (1 - 1e-4 * i))
        for i in range(count)
    ]


def scatter_rate(study: mc.Study, method: str, k: int) -> float:
    scattered = mc.Study.from_dict(
        {
            **study.source,
            "tire_scatter": {"k_u": {"dist": "normal", "mean": 0.0, "sd": 0.05}},
        }
    )
    t0 = time.perf_counter()
    mc.run(scattered, k, seed=3, threads=1, chunk_size=k, method=method, progress=False)
    return k * len(study.speeds_kmh) / (time.perf_counter() - t0)


def main() -> None:
    tire = tr.Tire.paper_205_55r16()
    load_avg = os.getloadavg()
    m_a, y1 = 0.015, 0.2e-3
    kw = {"unbalance": tr.Unbalance(m_a), "runout": tr.Runout.harmonic(y1)}

    # 1 + 2: time stepping and the whole simulate() call
    tr.simulate(tire, 120.0, **kw)  # warm the process (imports, thread pool)
    sims = []
    t_sim = []
    for _ in range(3):
        t0 = time.perf_counter()
        sims.append(tr.simulate(tire, 120.0, **kw))
        t_sim.append(time.perf_counter() - t0)
    sim = sims[int(np.argsort(t_sim)[1])]
    t_simulate = statistics.median(t_sim)
    per_rev_core = sim.stepping_seconds / sim.revolutions
    st = tr.static_state(tire, 4000.0, 120.0)
    t0 = time.perf_counter()
    fz_peer = peer_revolution(tire, st, sim, m_a, y1)
    t_peer = time.perf_counter() - t0
    n = sim.steps_per_rev
    err = float(np.max(np.abs(fz_peer - sim.history_fz[: n + 1])))
    assert err < 1e-4, f"peer and core disagree by {err} N"

    # 3: fast solver for unseen designs
    designs = unseen_tires(tire, 5)
    t0 = time.perf_counter()
    for d in designs:
        tr.steady_harmonics(d, 120.0, **kw)
    t_fast = (time.perf_counter() - t0) / len(designs)

    # 4: tire-parameter scatter
    study = mc.Study.from_toml(STUDY)
    rate_exact = scatter_rate(study, "linear", 20)
    rate_first = scatter_rate(study, "first_order", 5000)

    # 5: one load-controlled contact solve at speed
    t_contact = median_time(lambda: tr.solve_contact(tire, 4000.0, speed_kmh=120.0), 7)

    # 6: tirering reproduce in a fresh process
    t_repro = float("nan")
    if "--no-reproduce" not in sys.argv:
        with tempfile.TemporaryDirectory() as d:
            t0 = time.perf_counter()
            subprocess.run(
                [str(Path(sys.executable).parent / "tirering"), "reproduce", "--out", d, "--quiet"],
                check=True,
                capture_output=True,
            )
            t_repro = time.perf_counter() - t0

    print(f"machine: {os.cpu_count()} cores, load average at start {load_avg[0]:.2f}")
    print(
        f"120 km/h: {n} steps/rev, {sim.revolutions} revolutions to the steady answer, "
        f"peer vs core spindle Fz max |diff| = {err:.1e} N"
    )
    print("| figure | measured |")
    print("|---|---|")
    print(
        f"| time stepping per revolution, 120 km/h | {per_rev_core * 1e3:.2f} ms/rev; "
        f"NumPy peer {t_peer * 1e3:.0f} ms/rev; {t_peer / per_rev_core:.0f}x |"
    )
    print(
        f"| whole simulate() to steady, 120 km/h | {t_simulate * 1e3:.0f} ms "
        f"({sim.revolutions} rev); {t_peer * sim.revolutions / t_simulate:.0f}x the peer's "
        f"{sim.revolutions} revolutions |"
    )
    print(f"| fast solver, unseen design, per speed | {t_fast * 1e3:.1f} ms |")
    print(
        f"| tire_scatter, evaluations/s/core | exact {rate_exact:.1f}; "
        f"first-order {rate_first:,.0f} |"
    )
    print(f"| solve_contact(load=4000, speed_kmh=120) | {t_contact * 1e3:.1f} ms |")
    print(f"| tirering reproduce | {t_repro:.1f} s |")


if __name__ == "__main__":
    main()
