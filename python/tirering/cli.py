"""The ``tirering`` command-line tool.

``tirering reproduce --out DIR`` runs the main job: the paper's results as figures
(PNG) and tables (CSV) in DIR, with ``summary.csv`` holding the headline numbers.
``tirering frequencies`` and ``tirering contact`` print single results.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import matplotlib.pyplot as plt
import pandas as pd
from tqdm import tqdm

from . import plot
from .contact import load_deflection, solve_contact
from .errors import ConvergenceError, ParameterError
from .modal import natural_frequencies, point_load_stiffness
from .tire import Tire

PAPER_LOADS = (2000.0, 3000.0, 4000.0, 5000.0, 6000.0)


def _load_tire(path: str | None) -> Tire:
    return Tire.from_toml(Path(path)) if path else Tire.paper_205_55r16()


def reproduce(out: Path, tire: Tire, speed_kmh: float = 0.0, quiet: bool = False) -> pd.DataFrame:
    """Write the paper-reproduction figures and tables into ``out``; return the summary."""
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    summary: list[dict[str, object]] = []

    def note(quantity: str, value: float, unit: str, what: str) -> None:
        summary.append({"quantity": quantity, "value": value, "unit": unit, "description": what})

    freqs = natural_frequencies(tire, n_max=10)
    freqs.to_csv(out / "natural_frequencies.csv", index=False)
    for n in range(4):
        note(f"f_{n}", float(freqs.f_rot_fwd[n]), "Hz", f"ring mode n={n} at rest")
    note("k_point", point_load_stiffness(tire), "N/m", "radial point-load stiffness R/T_uu(0)")

    results = []
    for load in tqdm(PAPER_LOADS, desc="contact (Fig. 3)", disable=quiet):
        if speed_kmh > 0:
            results.append(solve_contact(tire, load, speed_kmh=speed_kmh))
        else:
            results.append(solve_contact(tire, load, omega=0.0))
    fig = plot.contact_pressure(results)
    fig.savefig(out / "fig3_contact_pressure.png", dpi=150)
    plt.close(fig)
    pd.concat([c.to_frame().assign(load=c.fz) for c in results], ignore_index=True).to_csv(
        out / "fig3_contact_pressure.csv", index=False
    )

    table = load_deflection(tire, PAPER_LOADS)
    table.to_csv(out / "load_deflection.csv", index=False)
    fig = plot.load_deflection(table)
    fig.savefig(out / "load_deflection.png", dpi=150)
    plt.close(fig)

    nominal = results[PAPER_LOADS.index(4000.0)]
    note("deflection_4kN", nominal.deflection, "m", "deflection at 4 kN (R + h0 - R_l)")
    note("loaded_radius_4kN", nominal.loaded_radius, "m", "loaded radius at 4 kN")
    note("effective_radius_4kN", nominal.effective_radius, "m", "effective rolling radius at 4 kN")
    note("contact_length_4kN", nominal.contact_length, "m", "contact length at 4 kN")
    note("newton_iterations_4kN", nominal.iterations, "-", "Newton iterations, final contact solve")
    row = table[table.load == 4000.0].iloc[0]
    note("secant_stiffness_4kN", float(row.secant_stiffness), "N/m", "load / deflection")
    note("tangent_stiffness_4kN", float(row.tangent_stiffness), "N/m", "dFz/d(deflection)")
    rolling = solve_contact(tire, 4000.0, speed_kmh=120.0)
    note("fx_4kN_120kmh", rolling.fx, "N", "ISO Fx at 4 kN, 120 km/h (rolling resistance < 0)")
    note("pressure_centre_4kN_120kmh", rolling.pressure_centre, "rad", "< 0: toward leading edge")
    note("wall_time", time.perf_counter() - t0, "s", "time of this job")
    df = pd.DataFrame(summary)
    df.to_csv(out / "summary.csv", index=False)
    return df


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``tirering`` command."""
    parser = argparse.ArgumentParser(prog="tirering", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("reproduce", help="reproduce the paper's results into a folder")
    p.add_argument("--out", default="paper-results", help="output folder (default: paper-results)")
    p.add_argument("--tire", help="tire TOML file (default: the paper's 205/55R16)")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p = sub.add_parser("frequencies", help="print ring wave frequencies (Hz)")
    p.add_argument("--n-max", type=int, default=6)
    p.add_argument("--speed-kmh", type=float, default=0.0)
    p.add_argument("--tire")
    p = sub.add_parser("contact", help="solve one contact and print its resultants")
    p.add_argument("--load", type=float, default=4000.0, help="vertical load (N)")
    p.add_argument("--speed-kmh", type=float, default=0.0)
    p.add_argument("--tire")
    args = parser.parse_args(argv)
    try:
        tire = _load_tire(args.tire)
        if args.command == "reproduce":
            df = reproduce(Path(args.out), tire, quiet=args.quiet)
            print(df.to_string(index=False))
            print(f"wrote figures and tables to {Path(args.out).resolve()}")
        elif args.command == "frequencies":
            omega = args.speed_kmh / 3.6 / tire.free_radius
            print(natural_frequencies(tire, n_max=args.n_max, omega=omega).to_string(index=False))
        elif args.command == "contact":
            c = solve_contact(tire, args.load, speed_kmh=args.speed_kmh or None)
            for k in (
                "fz",
                "fx",
                "my",
                "deflection",
                "loaded_radius",
                "effective_radius",
                "contact_length",
                "iterations",
                "residual",
            ):
                print(f"{k:>17} = {getattr(c, k)}")
    except (ParameterError, ConvergenceError) as e:
        print(f"tirering: {type(e).__name__}: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
