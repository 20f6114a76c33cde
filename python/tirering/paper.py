"""Reproduction of the paper's results (SPEC §9): figures 3–7 and a summary table.

Settings: the paper's 205/55R16 tire, nominal load 4000 N on a fixed spindle, speeds
10–200 km/h, unbalance 15 g, run-out 0.2 mm of order 1. The paper's measured run-out
trace (Fig. 4a) is not published numerically; :data:`MEASURED_LIKE` is a documented
multi-harmonic trace of similar size used in its place.
"""

from __future__ import annotations

import math
import os
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from tqdm import tqdm

from . import plot
from .contact import load_deflection, solve_contact
from .errors import ConvergenceError, ParameterError
from .modal import natural_frequencies, point_load_stiffness
from .nonuniformity import Runout, Unbalance
from .rolling import Case, SimulationResult, simulate_cases, static_state
from .tire import Tire

LOAD = 4000.0
FIG3_LOADS = (2000.0, 3000.0, 4000.0, 5000.0, 6000.0)
SPEEDS = tuple(float(v) for v in range(10, 201, 10))
M_A = 0.015
Y1 = 0.2e-3
RELATIVE_ANGLES_DEG = (0.0, 90.0, 180.0, 270.0)

#: Stand-in for the paper's measured run-out (Fig. 4a): orders 1–4, (order, m, rad),
#: sampled at 128 points and used through the trigonometric interpolant.
MEASURED_TERMS = [(1, 0.20e-3, 0.0), (2, 0.06e-3, 0.9), (3, 0.04e-3, 3.5), (4, 0.02e-3, 1.7)]


def measured_like() -> Runout:
    """The documented multi-harmonic 'measured' trace, as 128 samples."""
    theta = 2 * np.pi * np.arange(128) / 128
    y = sum(a * np.cos(k * (theta - ang)) for k, a, ang in MEASURED_TERMS)
    return Runout.samples(np.asarray(y))


def crossover(table: pd.DataFrame, case: str) -> float:
    """Lowest speed (km/h, linear interpolation) above which H1 of Fx exceeds H1 of Fz."""
    d = table[(table.case == case) & table.ok].sort_values("speed_kmh")
    diff = (d.fx_h1_pp - d.fz_h1_pp).to_numpy()
    v = d.speed_kmh.to_numpy()
    for i in range(1, len(v)):
        if diff[i - 1] < 0 <= diff[i]:
            return float(v[i - 1] - diff[i - 1] * (v[i] - v[i - 1]) / (diff[i] - diff[i - 1]))
    return math.nan


def reproduce(
    out: Path, tire: Tire | None = None, *, quiet: bool = False, speeds: tuple[float, ...] = SPEEDS
) -> pd.DataFrame:
    """Write the paper-reproduction figures (PNG) and tables (CSV) into ``out`` and
    return the summary table (also written as ``summary.csv``)."""
    tire = tire or Tire.paper_205_55r16()
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    rows: list[dict[str, Any]] = []

    def note(quantity: str, value: float, unit: str, what: str) -> None:
        rows.append({"quantity": quantity, "value": value, "unit": unit, "description": what})

    def save(fig: Any, name: str) -> None:
        fig.savefig(out / name, dpi=140)
        plt.close(fig)

    # The time stepping is nearly all of the work: every run is submitted first, so that
    # the modal, contact and plotting work below (Python, mostly holding the GIL) overlaps
    # with it. Each simulate_cases call releases the GIL and runs its cases on the core's
    # thread pool; keeping several speeds in flight keeps every core busy to the end (one
    # speed's cases alone leave cores idle while its slowest case finishes). The slowest
    # runs (the lowest speeds: most steps per revolution) go first.
    meas = measured_like()
    cases: dict[str, Case] = {
        "unbalanced": Case(unbalance=Unbalance(M_A)),
        "counterbalanced": Case(unbalance=Unbalance(M_A), counterbalance=True),
        "runout": Case(runout=Runout.harmonic(Y1, 0.0)),
    }
    for a in RELATIVE_ANGLES_DEG:
        cases[f"runout+unbalance@{a:.0f}"] = Case(
            unbalance=Unbalance(M_A, math.radians(a)), runout=Runout.harmonic(Y1, 0.0)
        )

    def at_speed(v: float) -> list[Any]:
        try:
            return simulate_cases(tire, v, list(cases.values()), load=LOAD)
        except (ParameterError, ConvergenceError) as e:  # the setup at this speed failed
            return [e] * len(cases)

    pool = ThreadPoolExecutor(max_workers=max(2, os.cpu_count() or 1))
    fig4_speeds = (10.0, 80.0)
    fig4_runs = {
        v: pool.submit(simulate_cases, tire, v, [Case(runout=meas)], load=LOAD) for v in fig4_speeds
    }
    sweep_runs = {v: pool.submit(at_speed, v) for v in sorted(speeds)}

    # On an error or Ctrl-C here, the queued runs are dropped rather than waited for.
    try:
        # ring modes and the standalone contact (Fig. 3)
        freqs = natural_frequencies(tire, n_max=10)
        freqs.to_csv(out / "natural_frequencies.csv", index=False)
        for n in range(4):
            note(f"f_{n}", float(freqs.f_rot_fwd[n]), "Hz", f"ring mode n={n} at rest")
        note("k_point", point_load_stiffness(tire), "N/m", "radial point-load stiffness R/T_uu(0)")
        contacts = [
            solve_contact(tire, load)
            for load in tqdm(FIG3_LOADS, desc="Fig. 3 contact", disable=quiet)
        ]
        save(plot.contact_pressure(contacts), "fig3_contact_pressure.png")
        pd.concat([c.to_frame().assign(load=c.fz) for c in contacts], ignore_index=True).to_csv(
            out / "fig3_contact_pressure.csv", index=False
        )
        table = load_deflection(tire, FIG3_LOADS)
        table.to_csv(out / "load_deflection.csv", index=False)
        save(plot.load_deflection(table), "load_deflection.png")
        c4 = contacts[FIG3_LOADS.index(LOAD)]
        note("deflection_4kN", c4.deflection, "m", "standalone ring, 4 kN (R + h0 - R_l)")
        note("contact_length_4kN", c4.contact_length, "m", "standalone ring, 4 kN")
        note("effective_radius_4kN", c4.effective_radius, "m", "standalone ring, 4 kN, at rest")
        row4 = table[table.load == LOAD].iloc[0]
        note("tangent_stiffness_4kN", float(row4.tangent_stiffness), "N/m", "standalone ring")
        centre_dip = [float(c.line_load[len(c.phi) // 2] / c.line_load.max()) for c in contacts]
        note("centre_to_peak_6kN", centre_dip[-1], "-", "line load at centre / max (1 = no dip)")

        # the fixed-spindle setup
        st = static_state(tire, LOAD, 120.0)
        note("spindle_height_120kmh", st["loaded_radius"], "m", "coupled static state, 4 kN")
        note("effective_radius_120kmh", st["effective_radius"], "m", "nominal R_e at 120 km/h")
        note(
            "tangent_vertical_stiffness",
            st["tangent_vertical_stiffness"],
            "N/m",
            "coupled static state on the fixed spindle, 120 km/h",
        )
        for i, f in enumerate(st["coupled_frequencies_hz"]):
            note(f"coupled_mode_{i + 1}", float(f), "Hz", "belt modes with the contact")

        # Fig. 4: run-out only
        save(
            plot.runout_trace(meas, "'Measured-like' run-out (stand-in for paper Fig. 4a)"),
            "fig4a_runout.png",
        )
        pd.DataFrame(
            {
                "angle_deg": np.arange(128) * 360 / 128,
                "runout_m": meas(2 * np.pi * np.arange(128) / 128),
            }
        ).to_csv(out / "fig4a_runout.csv", index=False)
        fig4 = {}
        for v, run in fig4_runs.items():
            (r,) = run.result()
            assert isinstance(r, SimulationResult)
            fig4[f"{v:.0f} km/h"] = r
        save(plot.force_per_revolution(fig4), "fig4b_radial_force.png")
        h4 = fig4["10 km/h"].harmonics("fz")
        h4.to_csv(out / "fig4b_harmonics_10kmh.csv", index=False)
        note(
            "fig4b_rfv_pp_10kmh",
            fig4["10 km/h"].peak_to_peak("fz"),
            "N",
            "overall peak-to-peak of Fz, measured-like run-out, 10 km/h",
        )
        note("fig4b_rfv_h1_pp_10kmh", float(h4.peak_to_peak[0]), "N", "H1 peak-to-peak, 10 km/h")

        for _ in tqdm(
            as_completed(sweep_runs.values()),
            total=len(sweep_runs),
            desc="Figs. 5-7 speed sweep",
            disable=quiet,
        ):
            pass
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown()

    # Figs. 5–7: one sweep, every case sharing the setup at each speed
    sweep_rows = []
    keep: dict[tuple[str, float], SimulationResult] = {}
    swept = [sweep_runs[v].result() for v in speeds]
    for v, results in zip(speeds, swept, strict=True):
        for name, r in zip(cases, results, strict=True):
            if isinstance(r, Exception):
                sweep_rows.append({"case": name, "speed_kmh": v, "ok": False, "error": str(r)})
                continue
            sweep_rows.append({"case": name, **r.summary(), "ok": True})
            if v in (80.0, 120.0):
                keep[(name, v)] = r
    sweep = pd.DataFrame(sweep_rows)
    sweep.to_csv(out / "speed_sweep.csv", index=False)
    save(
        plot.harmonic_vs_speed(
            sweep,
            {"unbalanced": "15 g unbalanced", "counterbalanced": "counterbalanced"},
            title="H1 vs speed, unbalanced vs counterbalanced (paper Fig. 5)",
        ),
        "fig5_unbalance_vs_speed.png",
    )
    fig6 = {
        f"{n}, {v:.0f} km/h": keep[(n, v)]
        for n in ("unbalanced", "counterbalanced")
        for v in (80.0, 120.0)
        if (n, v) in keep
    }
    save(plot.fx_fz_diagram(fig6), "fig6_fx_fz_diagram.png")
    save(
        plot.harmonic_vs_speed(
            sweep,
            {"runout": "0.2 mm run-out only", "runout+unbalance@0": "run-out + 15 g at high point"},
            title="Run-out plus unbalance vs speed (paper Fig. 7)",
        ),
        "fig7_runout_unbalance_vs_speed.png",
    )
    xs = [crossover(sweep, f"runout+unbalance@{a:.0f}") for a in RELATIVE_ANGLES_DEG]
    save(plot.crossover_vs_angle(list(RELATIVE_ANGLES_DEG), xs), "fig7b_crossover_vs_angle.png")

    def at(case: str, v: float, col: str) -> float:
        d = sweep[(sweep.case == case) & (sweep.speed_kmh == v) & sweep.ok]
        return float(d[col].iloc[0]) if len(d) else math.nan

    for v in (40.0, 80.0, 120.0, 200.0):
        if v not in speeds:
            continue
        for case in ("unbalanced", "counterbalanced", "runout", "runout+unbalance@0"):
            for sig in ("fz", "fx"):
                note(
                    f"{case}_{sig}_h1_pp_{v:.0f}",
                    at(case, v, f"{sig}_h1_pp"),
                    "N",
                    f"H1 peak-to-peak of {sig}, {case}, {v:.0f} km/h",
                )
    for a, x in zip(RELATIVE_ANGLES_DEG, xs, strict=True):
        note(
            f"crossover_speed_{a:.0f}deg",
            x,
            "km/h",
            f"Fx H1 overtakes Fz H1, unbalance {a:.0f} deg from the run-out high point",
        )
    failed = int((~sweep.ok).sum())
    note("failed_runs", failed, "-", "sweep runs that raised (recorded in speed_sweep.csv)")
    note("wall_time", time.perf_counter() - t0, "s", "time of this job")
    summary = pd.DataFrame(rows)
    summary.to_csv(out / "summary.csv", index=False)
    return summary
