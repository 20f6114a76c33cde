"""Figures and tables of docs/identify.md.

Run ``python docs/identify_example.py`` to print the tables; ``--out FIG.png`` also
writes the forecast figure there (``--out docs/fig_identify_forecast.png`` refreshes the
one the page shows; without ``--out`` no file is written).

1. What each measurement set can separate: the rank test and the 1-sigma spread of each
   source for the paper's tire, from the identification itself (data from the fast
   solver, 1 % / 0.01 rad measurement noise, no model error).
2. A worked LSU -> HSU forecast: "measurements" by time stepping at 7 (LSU, 60 rpm),
   60 and 100 km/h with 1 % noise, forecast 20..240 km/h, checked against time
   stepping at 140, 180 and 220 km/h.
3. A worked magnitude-only forecast with the rim-belt stiffness calibrated: a published
   HSU report (H1 peak-to-peak of Fz and Fx at 40..200 km/h, no phase) of a tire whose
   k_bx is 20 % above the start tire's, by time stepping with 1 % noise; forecast at
   220 and 240 km/h against time stepping of the true tire.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
import pandas as pd

import tirering as tr
from tirering.plot import uniformity_forecast

LOAD = 4000.0
SRC = {
    "unbalance": tr.Unbalance(0.015, 1.0),
    "runout": tr.Runout.harmonic(2e-4, 0.3),
    "stiffness_variation": tr.StiffnessVariation.harmonic(0.03, 2.0),
}
MIRROR = {
    "unbalance": tr.Unbalance(0.015, -1.0),
    "runout": tr.Runout.harmonic(2e-4, -0.3),
    "stiffness_variation": tr.StiffnessVariation.harmonic(0.03, -2.0),
}
TRUE = {"unbalance": 0.015, "runout": 2e-4, "stiffness_variation": 0.03}


def rows(tire, speeds, signals, direction="forward"):
    src = SRC if direction == "forward" else MIRROR
    out = []
    for v in speeds:
        h = tr.steady_harmonics(tire, v, LOAD, **src)
        for s in signals:
            a = h.harmonics(s).iloc[0]
            flip = math.pi if (direction == "reverse" and s == "fx") else 0.0
            out.append(
                {
                    "speed_kmh": v,
                    "signal": s,
                    "order": 1,
                    "direction": direction,
                    "peak_to_peak": a.peak_to_peak,
                    "phase": (a.phase + flip) % (2 * math.pi),
                    "sd_peak_to_peak": 0.01 * a.peak_to_peak,
                    "sd_phase": 0.01,
                }
            )
    return out


def separation_table(tire) -> str:
    sets = [
        ("RFV at 7 km/h (LSU)", [7.0], ("fz",), ("forward",), None),
        ("RFV at 7 km/h + laser run-out", [7.0], ("fz",), ("forward",), "runout"),
        ("RFV at 7 km/h + run-out + balancer", [7.0], ("fz",), ("forward",), "both"),
        ("RFV at 7 km/h, both directions", [7.0], ("fz",), ("forward", "reverse"), None),
        (
            "RFV at 7 km/h, both directions + balancer",
            [7.0],
            ("fz",),
            ("forward", "reverse"),
            "unbalance",
        ),
        ("RFV + TFV at 7 km/h", [7.0], ("fz", "fx"), ("forward",), None),
        ("RFV at 40/80/120 km/h", [40.0, 80.0, 120.0], ("fz",), ("forward",), None),
        ("RFV + TFV at 40/80/120 km/h", [40.0, 80.0, 120.0], ("fz", "fx"), ("forward",), None),
        (
            "RFV + TFV at 40/80/120 + run-out",
            [40.0, 80.0, 120.0],
            ("fz", "fx"),
            ("forward",),
            "runout",
        ),
        (
            "RFV + TFV at 40/80/120, both dirs",
            [40.0, 80.0, 120.0],
            ("fz", "fx"),
            ("forward", "reverse"),
            None,
        ),
    ]
    lines = [
        "| measurement set | identifiable | condition | confounded | sd unbalance | sd run-out"
        " | sd stiffness |",
        "|---|---|---|---|---|---|---|",
    ]
    for label, speeds, signals, dirs, known in sets:
        data = pd.DataFrame([r for d in dirs for r in rows(tire, speeds, signals, d)])
        k = None
        if known == "runout":
            k = SRC["runout"]
        elif known == "unbalance":
            k = SRC["unbalance"]
        elif known == "both":
            k = [SRC["runout"], SRC["unbalance"]]
        res = tr.identify(tire, data, load=LOAD, known=k, model_error=0.0)
        cells = []
        for name in ("unbalance", "runout", "stiffness_variation"):
            r = res.sources[res.sources.source == name]
            if r.empty:
                cells.append("known")
            elif not bool(r.identifiable.iloc[0]):
                cells.append("—")
            else:
                sd = max(r.sd_real.iloc[0], r.sd_imag.iloc[0]) / TRUE[name]
                cells.append(f"{100 * sd:.3g} %")
        conf = "; ".join(" ~ ".join(g) for g in res.confounded) or "none"
        lines.append(
            f"| {label} | {res.identifiable} | {res.condition_number:.3g} | {conf} | "
            + " | ".join(cells)
            + " |"
        )
    return "\n".join(lines)


def worked_example(tire, figure: Path | None = None) -> str:
    """The worked example's report; the forecast figure is written to ``figure`` when
    given."""
    speeds = [7.0, 60.0, 100.0]
    check = [140.0, 180.0, 220.0]
    sweep = tr.speed_sweep(tire, speeds + check, LOAD, progress=False, **SRC)
    long = tr.read_measurements(sweep)
    long = long[long.signal != "my"].reset_index(drop=True)
    meas = long[long.speed_kmh.isin(speeds)].copy()
    rng = np.random.default_rng(1)
    meas["peak_to_peak"] *= 1 + 0.01 * rng.standard_normal(len(meas))
    meas["phase"] += 0.01 * rng.standard_normal(len(meas))
    meas["sd_peak_to_peak"] = 0.01 * meas["peak_to_peak"]
    meas["sd_phase"] = 0.01
    res = tr.identify(tire, meas, load=LOAD)
    fc = res.predict(np.arange(20.0, 241.0, 20.0))
    fig = uniformity_forecast(fc, res.measurements)
    ts = long[long.speed_kmh.isin(check)]
    ax = fig.axes[0]
    for i, s in enumerate(("fz", "fx")):
        g = ts[ts.signal == s]
        ax.plot(g.speed_kmh, g.peak_to_peak, "x", color=f"C{i}", ms=9, label=f"{s} time stepping")
    ax.legend(fontsize=8)
    if figure is not None:
        fig.savefig(figure, dpi=120)
    out = [res.report(), "", "forecast vs time stepping:"]
    p = res.predict(check).set_index(["speed_kmh", "signal"])
    for _, r in ts.iterrows():
        f = p.loc[(r.speed_kmh, r.signal)]
        out.append(
            f"{r.signal} {r.speed_kmh:.0f} km/h: forecast {f.peak_to_peak:.2f} +- "
            f"{f.sd_peak_to_peak:.2f} N, time stepping {r.peak_to_peak:.2f} N "
            f"({100 * (f.peak_to_peak / r.peak_to_peak - 1):+.2f} %, "
            f"{(f.peak_to_peak - r.peak_to_peak) / f.sd_peak_to_peak:+.2f} sd)"
        )
    out += ["", "sd of the forecast vs speed (N, peak-to-peak):"]
    for v, g in fc.groupby("speed_kmh"):
        d = g.set_index("signal")
        cells = [
            f"{s} {d.loc[s, 'peak_to_peak']:7.2f} +- {d.loc[s, 'sd_peak_to_peak']:5.2f}"
            for s in ("fz", "fx")
        ]
        out.append(f"{v:5.0f} km/h  " + "   ".join(cells))
    return "\n".join(out)


def magnitude_example(start) -> str:
    true = start.replace(k_bx=1.2 * start.k_bx)
    src = {k: SRC[k] for k in ("unbalance", "runout")}
    speeds = [40.0, 72.0, 104.0, 136.0, 168.0, 200.0]
    check = [220.0, 240.0]
    sweep = tr.speed_sweep(true, speeds + check, LOAD, progress=False, **src)
    long = tr.read_measurements(sweep)
    long = long[long.signal != "my"].reset_index(drop=True)
    report = long[long.speed_kmh.isin(speeds)][["speed_kmh", "signal", "order", "peak_to_peak"]]
    rng = np.random.default_rng(2)
    report = report.assign(
        peak_to_peak=report.peak_to_peak * (1 + 0.01 * rng.standard_normal(len(report)))
    )
    out = ["HSU report (peak-to-peak, N; no phase):", report.to_string(index=False), ""]
    ts = long[long.speed_kmh.isin(check)].set_index(["speed_kmh", "signal"])
    unknown = ("unbalance", "runout")
    for label, cal in (
        ("start tire, nothing calibrated", None),
        ("calibrate k_bx", ("k_bx",)),
        ("calibrate k_bx, k_bt", ("k_bx", "k_bt")),
    ):
        res = tr.identify(start, report, load=LOAD, unknown=unknown, calibrate=cal)
        out += [f"--- {label}", res.report()]
        p = res.predict(check).set_index(["speed_kmh", "signal"])
        for key, r in ts.iterrows():
            f = p.loc[key]
            out.append(
                f"{key[1]} {key[0]:.0f} km/h: forecast {f.peak_to_peak:.1f} +- "
                f"{f.sd_peak_to_peak:.1f} N, time stepping (true tire) {r.peak_to_peak:.1f} N "
                f"({100 * (f.peak_to_peak / r.peak_to_peak - 1):+.2f} %)"
            )
        out.append("")
    out.append(f"true k_bx {true.k_bx:.4g} N/m, k_bt {true.k_bt:.4g} N m/rad")
    return "\n".join(out)



def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--out", type=Path, metavar="FIG.png", help="write the forecast figure (default: none)"
    )
    args = parser.parse_args(argv)
    tire = tr.Tire.paper_205_55r16()
    print(separation_table(tire))
    print()
    print(worked_example(tire, args.out))
    print()
    print(magnitude_example(tire))
    if args.out is not None:
        print(f"wrote {args.out.resolve()}")


if __name__ == "__main__":
    main()
