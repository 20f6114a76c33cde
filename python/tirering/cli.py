"""The ``tirering`` command-line tool.

``tirering reproduce --out DIR`` runs the main job: the paper's results as figures
(PNG) and tables (CSV) in DIR, with ``summary.csv`` holding the headline numbers.
``tirering frequencies`` and ``tirering contact`` print single results.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from .contact import solve_contact
from .errors import ConvergenceError, ParameterError
from .modal import natural_frequencies
from .paper import reproduce
from .tire import Tire


def _load_tire(path: str | None) -> Tire:
    return Tire.from_toml(Path(path)) if path else Tire.paper_205_55r16()


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``tirering`` command."""
    parser = argparse.ArgumentParser(prog="tirering", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("reproduce", help="reproduce the paper's results into a folder")
    p.add_argument("--out", default="paper-results", help="output folder (default: paper-results)")
    p.add_argument("--tire", help="tire TOML file (default: the paper's 205/55R16)")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.add_argument("--speeds", help="comma-separated speeds in km/h (default: 10,20,...,200)")
    p = sub.add_parser("montecarlo", help="run a Monte-Carlo study (TOML) into Parquet")
    p.add_argument("study", help="study TOML file")
    p.add_argument("--out", required=True, help="output .parquet (resumes from <out>.parts)")
    p.add_argument("--n", type=int, default=10_000, help="samples (default 10000)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--chunk-size", type=int, default=10_000)
    p.add_argument("--threads", type=int, default=None)
    p.add_argument("--scheduler", help="dask.distributed scheduler address (default: local)")
    p.add_argument("--quiet", action="store_true")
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
        tire = _load_tire(getattr(args, "tire", None))
        if args.command == "reproduce":
            kw = {}
            if args.speeds:
                try:
                    kw["speeds"] = tuple(float(v) for v in args.speeds.split(","))
                except ValueError:
                    parser.error(f"--speeds: not a comma-separated list of numbers: {args.speeds}")
            df = reproduce(Path(args.out), tire, quiet=args.quiet, **kw)
            print(df.to_string(index=False))
            print(f"wrote figures and tables to {Path(args.out).resolve()}")
        elif args.command == "montecarlo":
            from . import montecarlo as mc

            study = mc.Study.from_toml(args.study)
            df = mc.run(
                study,
                args.n,
                args.seed,
                chunk_size=args.chunk_size,
                out=args.out,
                threads=args.threads,
                progress=not args.quiet,
                backend="dask" if args.scheduler else "local",
                client=args.scheduler,
            )
            print(
                mc.percentiles(
                    df,
                    [
                        c
                        for c in study.output_columns()
                        if "h1" in c or c.endswith("s_pp") or c in ("fz_pp", "fx_pp")
                    ],
                    q=(0.5, 0.9, 0.99),
                ).to_string(index=False)
            )
            stem = Path(args.out).with_suffix("")
            if study.limits:
                ex = mc.exceedance(df, study.limits)
                print(ex.to_string(index=False))
                ex.to_csv(f"{stem}_exceedance.csv", index=False)
                fig = mc.exceedance_plot(ex)
                fig.savefig(f"{stem}_exceedance.png", dpi=120)
                first = next(iter(study.limits))
                fig = mc.histogram(df, first, max(study.speeds_kmh), study.limits[first])
                fig.savefig(f"{stem}_histogram.png", dpi=120)
            print(f"wrote {len(df)} rows to {Path(args.out).resolve()}")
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
