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

Run: ``python benches/bench_speed.py`` (a few minutes; ``--no-reproduce`` skips 6).
Short calls are repeated and the repetition with the least CPU time is reported. Wall
and CPU time are printed side by side, with the machine's load: on a shared machine
the CPU time of a single-threaded call is what it costs on a core of its own.
"""

from __future__ import annotations

import os

# the NumPy peer runs single-threaded, as the core's per-call figures do (set before
# NumPy is imported)
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import resource  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).parent))
from bench_simulate import peer_revolution  # noqa: E402

import tirering as tr  # noqa: E402
from tirering import montecarlo as mc  # noqa: E402

STUDY = Path(__file__).resolve().parents[1] / "examples" / "study.toml"


class Clock:
    """Wall and CPU time (this process and its children, every thread) of a block.

    The machine is shared: wall times carry the other users' load; the CPU time of a
    single-threaded call is what it costs on a core of its own."""

    def __enter__(self) -> Clock:
        self.w0 = time.perf_counter()
        self.c0 = _cpu()
        return self

    def __exit__(self, *exc: object) -> None:
        self.wall = time.perf_counter() - self.w0
        self.cpu = _cpu() - self.c0


def _cpu() -> float:
    # this process to the nanosecond (rusage counts in scheduler ticks, too coarse for
    # calls of a few milliseconds), plus the children (the reproduce subprocess)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.process_time() + kids.ru_utime + kids.ru_stime


def best(fn, repeat: int) -> Clock:
    """The repetition with the least CPU time."""
    clocks = []
    for _ in range(repeat):
        with Clock() as c:
            fn()
        clocks.append(c)
    return min(clocks, key=lambda c: c.cpu)


def unseen_tires(base: tr.Tire, count: int) -> list[tr.Tire]:
    """Designs no cache has seen: k_u and k_tread_n nudged by a different amount each."""
    return [
        base.replace(k_u=base.k_u * (1 + 1e-3 * (i + 1)), k_tread_n=base.k_tread_n * (1 - 1e-4 * i))
        for i in range(count)
    ]


def scatter_rate(study: mc.Study, method: str, k: int) -> tuple[float, float]:
    """Tire-speed evaluations per second, (wall, CPU), with k_u scattering, 1 thread."""
    scattered = mc.Study.from_dict(
        {
            **study.source,
            "tire_scatter": {"k_u": {"dist": "normal", "mean": 0.0, "sd": 0.05}},
        }
    )
    with Clock() as c:
        mc.run(scattered, k, seed=3, threads=1, chunk_size=k, method=method, progress=False)
    evals = k * len(study.speeds_kmh)
    return evals / c.wall, evals / c.cpu


def main() -> None:
    tire = tr.Tire.paper_205_55r16()
    load_avg = os.getloadavg()
    m_a, y1 = 0.015, 0.2e-3
    kw = {"unbalance": tr.Unbalance(m_a), "runout": tr.Runout.harmonic(y1)}

    # 1: time stepping per revolution: the run from the static start with 10 analysed
    # revolutions minus the same run with the default 2, over the revolutions it adds
    tr.simulate(tire, 120.0, **kw)  # warm the process (imports, thread pool)
    # (a build from before the periodic start has no `start`: it starts static)
    try:
        tr.simulate(tire, 20.0, start="static", **kw)
        static = {"start": "static", **kw}
    except TypeError:
        static = kw
    short = best(lambda: tr.simulate(tire, 120.0, **static), 3)
    long = best(lambda: tr.simulate(tire, 120.0, revolutions=10, **static), 3)
    sim_static = tr.simulate(tire, 120.0, **static)
    added = tr.simulate(tire, 120.0, revolutions=10, **static).revolutions - sim_static.revolutions
    rev_wall, rev_cpu = (long.wall - short.wall) / added, (long.cpu - short.cpu) / added
    st = tr.static_state(tire, 4000.0, 120.0)
    with Clock() as peer:
        fz_peer = peer_revolution(tire, st, sim_static, m_a, y1)
    n = sim_static.steps_per_rev
    err = float(np.max(np.abs(fz_peer - sim_static.history_fz[: n + 1])))
    assert err < 1e-4, f"peer and core disagree by {err} N"

    # 2: the whole simulate() call (default: the periodic start)
    sim = tr.simulate(tire, 120.0, **kw)
    whole = best(lambda: tr.simulate(tire, 120.0, **kw), 3)

    # 3: fast solver for designs it has not seen
    designs = iter(unseen_tires(tire, 5))
    fast = best(lambda: tr.steady_harmonics(next(designs), 120.0, **kw), 5)

    # 4: tire-parameter scatter
    study = mc.Study.from_toml(STUDY)
    exact = scatter_rate(study, "linear", 20)
    try:
        first = scatter_rate(study, "first_order", 5000)
    except tr.ParameterError:  # a build without the expansion
        first = (float("nan"), float("nan"))

    # 5: one load-controlled contact solve at speed
    contact = best(lambda: tr.solve_contact(tire, 4000.0, speed_kmh=120.0), 7)
    # (beside the six: a heavy load, where the undeformed ring's overlap covers the window)
    heavy = best(lambda: tr.solve_contact(tire, 6500.0, speed_kmh=120.0), 3)

    # 6: tirering reproduce in a fresh process
    repro = None
    if "--no-reproduce" not in sys.argv:
        exe = str(Path(sys.executable).parent / "tirering")
        with tempfile.TemporaryDirectory() as d, Clock() as repro:
            subprocess.run(
                [exe, "reproduce", "--out", d, "--quiet"], check=True, capture_output=True
            )

    print(
        f"machine: {os.cpu_count()} cores shared with other users, load average "
        f"{load_avg[0]:.1f} at start, {os.getloadavg()[0]:.1f} at the end; NumPy peer "
        "single-threaded BLAS"
    )
    print(
        f"120 km/h: {n} steps/rev; {sim.revolutions} revolutions to the steady answer from "
        f"the periodic start, {sim_static.revolutions} from the static start; peer vs core "
        f"spindle Fz over the first revolution: max |diff| = {err:.1e} N"
    )
    print("| figure | wall | CPU | ratio (peer / core, CPU) |")
    print("|---|---|---|---|")
    print(
        f"| time stepping per revolution, 120 km/h | {rev_wall * 1e3:.1f} ms | "
        f"{rev_cpu * 1e3:.1f} ms (peer {peer.cpu * 1e3:.0f} ms) | {peer.cpu / rev_cpu:.0f}x |"
    )
    print(
        f"| whole simulate() to steady, 120 km/h ({sim.revolutions} rev) | "
        f"{whole.wall * 1e3:.0f} ms | {whole.cpu * 1e3:.0f} ms | "
        f"{peer.cpu * sim_static.revolutions / whole.cpu:.0f}x the peer's "
        f"{sim_static.revolutions} revolutions from the static start |"
    )
    print(
        f"| fast solver, unseen design (setup + linear model + response) | "
        f"{fast.wall * 1e3:.1f} ms | {fast.cpu * 1e3:.1f} ms | |"
    )
    print(
        f"| tire_scatter, exact per sample, evaluations/s/core | {exact[0]:.0f} | "
        f"{exact[1]:.0f} | |"
    )
    print(
        f"| tire_scatter, first-order expansion, evaluations/s/core | {first[0]:,.0f} | "
        f"{first[1]:,.0f} | |"
    )
    print(
        f"| solve_contact(load=4000, speed_kmh=120) | {contact.wall * 1e3:.1f} ms | "
        f"{contact.cpu * 1e3:.1f} ms | |"
    )
    print(
        f"| (beside the six) solve_contact(load=6500, speed_kmh=120) | "
        f"{heavy.wall * 1e3:.1f} ms | {heavy.cpu * 1e3:.1f} ms | |"
    )
    if repro is not None:
        print(f"| tirering reproduce | {repro.wall:.1f} s | {repro.cpu:.1f} s | |")


if __name__ == "__main__":
    main()
