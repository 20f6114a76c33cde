"""Agreement of the lateral fast solver with time stepping (SPEC §13, issue #19).

The paper's tire at 4 kN with every out-of-plane source on at once — a constant
ply steer and conicity (so that the 0.2 mm first-order run-out's RFV modulates the
lateral force: RFV into LFV), a first-order ply steer, a second-order conicity, a 5 %
first-order lateral stiffness variation and a 15 g unbalance 50 mm off the centre
plane (couple unbalance) — H1 of Fy, Mx and Mz by both methods at 20..200 km/h, flat
road and the 854 mm drum, forward and reverse. The goal is 1.5 % on every H1.

Run: ``python benches/lateral_fast_vs_time.py`` (prints a Markdown table;
``--speeds 40 120`` for a subset).
"""

from __future__ import annotations

import argparse
import math

import tirering as tr

SIGNALS = ("fy", "mx", "mz")
GOAL = 1.5  # percent


def sources() -> dict[str, object]:
    """The assembly: every lateral source beside the in-plane run-out."""
    return {
        "runout": tr.Runout.harmonic(0.2e-3, 0.0),
        "unbalance": tr.Unbalance(0.015, math.radians(60.0), lateral_offset=0.05),
        "ply_steer": tr.PlySteer(angle=2e-3) + tr.PlySteer.harmonic(1e-3, 0.5),
        "conicity": tr.Conicity(angle=3e-3) + tr.Conicity.harmonic(1.5e-3, -0.8, order=2),
        "lateral_stiffness_variation": tr.StiffnessVariation.harmonic(0.05, 1.2),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--speeds", type=float, nargs="*", default=list(range(20, 201, 20)))
    args = parser.parse_args()
    tire = tr.Tire.paper_205_55r16()
    kw = sources()
    print(
        "| machine | direction | speed (km/h) | "
        + " | ".join(f"H1 {s} fast / time (pp) | dev." for s in SIGNALS)
        + " |"
    )
    print("|---|---|---|" + "---|---|" * len(SIGNALS))
    worst = 0.0
    for drum in (None, 0.4267):
        for direction in ("forward", "reverse"):
            for speed in args.speeds:
                common = {"drum_radius": drum, "direction": direction, **kw}
                fast = tr.steady_harmonics(tire, float(speed), **common)
                slow = tr.simulate(tire, float(speed), **common)
                cells = []
                for s in SIGNALS:
                    a = fast.harmonics(s).peak_to_peak[0]
                    b = slow.harmonics(s).peak_to_peak[0]
                    dev = 100 * (a / b - 1)
                    worst = max(worst, abs(dev))
                    cells.append(f"{a:.4g} / {b:.4g} | {dev:+.2f} %")
                machine = "flat" if drum is None else f"drum {2 * drum * 1000:.0f} mm"
                print(f"| {machine} | {direction} | {speed:.0f} | " + " | ".join(cells) + " |")
    print(f"\nlargest deviation: {worst:.2f} % (goal {GOAL} %)")


if __name__ == "__main__":
    main()
