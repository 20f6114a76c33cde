"""The drum road wheel and both directions (SPEC §10): the numbers and the figure of
docs/model.md, "Drum road wheel".

- the contact at 2, 4, 6 kN on the flat road and the 1.707 m and 854 mm drums
  (deflection, contact length, R_e, ring tangent stiffness; coupled tangent stiffness);
- the contact pressure figure at 4 kN (docs/fig_drum_contact_pressure.png);
- fast solver against time stepping on the 854 mm drum (the table of docs/montecarlo.md);
- H1 of the tangential force in both directions vs speed, 15 g at 90 deg from the high
  point of a 0.2 mm first-order run-out, 854 mm drum.

Run: ``python benches/drum_study.py [--out docs]`` (a few seconds; prints Markdown).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import tirering as tr
from tirering import plot

SURFACES = {
    "flat road": None,
    "1.707 m drum": tr.HSU_DRUM_RADIUS,
    "854 mm drum": tr.LSU_DRUM_RADIUS,
}


def contact_table(tire: tr.Tire) -> None:
    print(
        "| surface | load (N) | deflection (mm) | contact length (mm) | R_e (mm) | "
        "ring k_t (kN/m) | coupled k_t (kN/m) |"
    )
    print("|---|---|---|---|---|---|---|")
    for name, rd in SURFACES.items():
        table = tr.load_deflection(tire, [2000.0, 4000.0, 6000.0], drum_radius=rd)
        for row in table.itertuples():
            st = tr.static_state(tire, row.load, 10.0, drum_radius=rd)
            print(
                f"| {name} | {row.load:.0f} | {1e3 * row.deflection:.3f} | "
                f"{1e3 * row.contact_length:.2f} | {1e3 * row.effective_radius:.3f} | "
                f"{row.tangent_stiffness / 1e3:.1f} | "
                f"{st['tangent_vertical_stiffness'] / 1e3:.1f} |"
            )


def pressure_figure(tire: tr.Tire, out: Path) -> None:
    results = [tr.solve_contact(tire, 4000.0, drum_radius=rd) for rd in SURFACES.values()]
    fig = plot.contact_pressure(results, title="Contact pressure at 4 kN: flat road and drums")
    path = out / "fig_drum_contact_pressure.png"
    fig.savefig(path, dpi=120)
    print(f"\nwrote {path}")


def fast_vs_time(tire: tr.Tire, drum_radius: float) -> None:
    print(
        "\n| speed (km/h) | unbalance angle | H1 Fz fast / time (N pp) | dev. | "
        "H1 Fx fast / time (N pp) | dev. |"
    )
    print("|---|---|---|---|---|---|")
    worst = 0.0
    for speed in range(20, 201, 20):
        for ang in (0.0, 90.0):
            kw = {
                "unbalance": tr.Unbalance(0.015, math.radians(ang)),
                "runout": tr.Runout.harmonic(0.2e-3, 0.0),
                "drum_radius": drum_radius,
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


def both_directions(tire: tr.Tire, drum_radius: float) -> None:
    print(
        "\n| speed (km/h) | H1 Fx forward (N pp) | H1 Fx reverse (N pp) | reverse/forward | "
        "H1 Fz forward | H1 Fz reverse |"
    )
    print("|---|---|---|---|---|---|")
    kw = {
        "unbalance": tr.Unbalance(0.015, math.radians(90.0)),
        "runout": tr.Runout.harmonic(0.2e-3, 0.0),
        "drum_radius": drum_radius,
    }
    for speed in (10, 20, 40, 60, 80, 100, 120, 140, 160, 180, 200):
        f = tr.simulate(tire, float(speed), **kw)
        r = tr.simulate(tire, float(speed), direction="reverse", **kw)
        fx_f, fx_r = f.harmonics("fx").peak_to_peak[0], r.harmonics("fx").peak_to_peak[0]
        fz_f, fz_r = f.harmonics("fz").peak_to_peak[0], r.harmonics("fz").peak_to_peak[0]
        print(
            f"| {speed} | {fx_f:.2f} | {fx_r:.2f} | {fx_r / fx_f:.3f} | {fz_f:.2f} | {fz_r:.2f} |"
        )


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", default="docs", help="folder for the figure (default: docs)")
    args = p.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    tire = tr.Tire.paper_205_55r16()
    contact_table(tire)
    pressure_figure(tire, out)
    fast_vs_time(tire, tr.LSU_DRUM_RADIUS)
    both_directions(tire, tr.LSU_DRUM_RADIUS)


if __name__ == "__main__":
    main()
