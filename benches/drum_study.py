"""The drum road wheel and both directions (SPEC §10): the numbers and the figure of
docs/model.md, "Drum road wheel".

- the contact at 2, 4, 6 kN on the flat road and the 1.707 m and 854 mm drums
  (deflection, contact length, R_e, ring tangent stiffness; coupled tangent stiffness);
- the contact pressure figure at 4 kN (docs/fig_drum_contact_pressure.png);
- fast solver against time stepping on the 854 mm drum (the table of docs/montecarlo.md);
- H1 of the tangential force in both directions vs speed, 15 g at 90 deg from the high
  point of a 0.2 mm first-order run-out, 854 mm drum;
- with ``--refinement``: grid refinement of the reported harmonics (issue #20): every
  harmonic of Fz, Fx and My above 1 % of its H1 at the default node spacing (2 mm)
  against a 4x finer one (0.5 mm), 4 kN with a 0.2 mm first-order run-out, on the flat
  road and both drums, both directions, 20-200 km/h, time stepping (the fast solver's
  scan over the grid is the core test
  `speed.rs::fast_solver_harmonics_converge_under_grid_refinement`: its Python entry
  takes no node spacing); a row per case with the largest change in units of what the
  requirement allows (< 5 % or 0.05 N: <= 1 passes).

Run: ``python benches/drum_study.py [--out docs]`` (a few seconds; prints Markdown);
``--refinement`` adds the refinement scan (several minutes: the 0.5 mm time-stepping
runs cost 4-9 s each); ``--speeds 20,120,200`` narrows it.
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


#: The refinement requirement: a harmonic above THRESHOLD of its H1 changes by less
#: than RELATIVE of itself or ABSOLUTE newtons (peak to peak).
THRESHOLD, RELATIVE, ABSOLUTE = 0.01, 0.05, 0.05


def refinement_change(coarse, fine, signals=("fz", "fx", "my")) -> tuple[float, str]:
    """The largest change of a reported harmonic from ``coarse`` to ``fine`` in units of
    what the requirement allows (<= 1 passes), and which harmonic it is."""
    worst, which = 0.0, ""
    for s in signals:
        a = coarse.harmonics(s).peak_to_peak.to_numpy()
        b = fine.harmonics(s).peak_to_peak.to_numpy()
        h1 = max(a[0], b[0])
        for k, (x, y) in enumerate(zip(a, b, strict=True)):
            if max(x, y) <= THRESHOLD * h1:
                continue
            score = abs(x - y) / max(RELATIVE * max(x, y), ABSOLUTE)
            if score > worst:
                worst, which = score, f"{s} H{k + 1} {x:.3f} -> {y:.3f} N"
    return worst, which


def refinement(tire: tr.Tire, speeds: list[float]) -> None:
    print(
        "\n| road | direction | speed (km/h) | solver | largest change / allowed | "
        "harmonic (2 mm -> 0.5 mm) |"
    )
    print("|---|---|---|---|---|---|")
    failed = 0
    runout = tr.Runout.harmonic(0.2e-3, 0.0)
    for name, rd in SURFACES.items():
        for direction in ("forward", "reverse"):
            for speed in speeds:
                kw = {"runout": runout, "drum_radius": rd, "direction": direction}
                coarse = tr.simulate(tire, speed, 4000.0, node_spacing=2e-3, **kw)
                fine = tr.simulate(tire, speed, 4000.0, node_spacing=0.5e-3, **kw)
                score, which = refinement_change(coarse, fine)
                failed += score > 1.0
                print(f"| {name} | {direction} | {speed:.0f} | time | {score:.2f} | {which} |")
    print(f"\ncases beyond the requirement: {failed}")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", default="docs", help="folder for the figure (default: docs)")
    p.add_argument("--refinement", action="store_true", help="add the refinement scan")
    p.add_argument(
        "--speeds",
        default="20,40,60,80,100,120,140,160,180,200",
        help="speeds of the refinement scan (km/h, comma-separated)",
    )
    p.add_argument("--only-refinement", action="store_true", help="the refinement scan alone")
    args = p.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    tire = tr.Tire.paper_205_55r16()
    if args.refinement or args.only_refinement:
        refinement(tire, [float(v) for v in args.speeds.split(",")])
        if args.only_refinement:
            return
    contact_table(tire)
    pressure_figure(tire, out)
    fast_vs_time(tire, tr.LSU_DRUM_RADIUS)
    both_directions(tire, tr.LSU_DRUM_RADIUS)


if __name__ == "__main__":
    main()
