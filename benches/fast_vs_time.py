"""Agreement of the fast frequency-domain solver with time stepping (docs/montecarlo.md).

For the paper's tire at 4 kN with a 15 g unbalance at 0 and 90 deg from the high point of
a 0.2 mm first-order run-out, H1 of Fz and Fx at 20..200 km/h by both methods.
Run: ``python benches/fast_vs_time.py`` (prints a Markdown table; a few seconds).
"""

from __future__ import annotations

import math

import tirering as tr


def main() -> None:
    tire = tr.Tire.paper_205_55r16()
    print(
        "| speed (km/h) | unbalance angle | H1 Fz fast / time (N pp) | dev. | "
        "H1 Fx fast / time (N pp) | dev. |"
    )
    print("|---|---|---|---|---|---|")
    worst = 0.0
    for speed in range(20, 201, 20):
        for ang in (0.0, 90.0):
            kw = {
                "unbalance": tr.Unbalance(0.015, math.radians(ang)),
                "runout": tr.Runout.harmonic(0.2e-3, 0.0),
            }
            fast = tr.steady_harmonics(tire, float(speed), **kw)
            slow = tr.simulate(tire, float(speed), **kw)
            cells = []
            for s in ("fz", "fx"):
                a = fast.harmonics(s).peak_to_peak[0]
                b = slow.harmonics(s).peak_to_peak[0]
                dev = 100 * (a / b - 1)
                worst = max(worst, abs(dev))
                cells.append(f"{a:.2f} / {b:.2f} | {dev:+.2f} %")
            print(f"| {speed} | {ang:.0f} deg | " + " | ".join(cells) + " |")
    print(f"\nlargest deviation: {worst:.2f} %")


if __name__ == "__main__":
    main()
