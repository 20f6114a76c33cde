"""The ``tirering`` command-line tool.

``tirering reproduce --out DIR`` runs the paper's results as figures (PNG) and tables
(CSV) into DIR; ``tirering harmonics`` prints one tire's spindle-force harmonics;
``tirering frequencies`` and ``tirering contact`` print single results;
``tirering montecarlo`` runs a study. Every mistake is answered by one line
``tirering: error: ...`` on stderr and exit status 2, with nothing written.

Adding a sub-command: write ``def name(args) -> None`` decorated with
``@command("name", "help", *options)`` where each option is an ``add_*`` helper below
(or a function taking the sub-parser); raise :class:`CliError` for a mistake.
"""

from __future__ import annotations

import argparse
import io
import math
import os
import shutil
import sys
import tempfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NoReturn

import pandas as pd

from . import units
from .casefile import read_case
from .contact import solve_contact
from .errors import ConvergenceError, ParameterError
from .machine import DIRECTIONS
from .modal import natural_frequencies
from .nonuniformity import Runout, StiffnessVariation, Unbalance
from .rolling import METHODS, NOMINAL_LOAD, SIGNALS, Case, speed_sweep, static_state
from .tire import Tire

PROG = "tirering"
DEFAULT_LOAD = NOMINAL_LOAD
#: The range of a harmonic order, as help texts show it.
_ORDERS = "{}..{}".format(*units.HARMONICS)


class CliError(Exception):
    """A user mistake: printed as one ``tirering: error: ...`` line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    """argparse that reports a usage mistake as a CliError (one line) instead of
    printing the usage and exiting."""

    def error(self, message: str) -> NoReturn:
        name = self.prog.removeprefix(PROG).strip()
        raise CliError(f"{name}: {message}" if name else message)


Option = Callable[[argparse.ArgumentParser], None]


@dataclass(frozen=True)
class _Command:
    help: str
    options: tuple[Option, ...]
    run: Callable[[argparse.Namespace], None]


COMMANDS: dict[str, _Command] = {}


def command(name: str, help: str, *options: Option) -> Callable[..., Any]:
    """Register ``run(args)`` as sub-command ``name`` with its option helpers."""

    def register(run: Callable[[argparse.Namespace], None]) -> Callable[[argparse.Namespace], None]:
        COMMANDS[name] = _Command(help, options, run)
        return run

    return register


# ---------------------------------------------------------------- shared options and values


def add_tire(p: argparse.ArgumentParser) -> None:
    """``--tire FILE``: a TOML or .tir tire (default: the paper's)."""
    p.add_argument(
        "--tire",
        metavar="FILE",
        help="tire file: TOML with a [tire] table, or an MF-Tyre/MF-Swift .tir"
        " (default: the paper's 205/55R16)",
    )


#: Smallest load (N) the CLI takes: a load below it is refused as one typed in kN.
LOAD_MIN = 100.0
#: Largest drum radius (m) the CLI takes: the largest road wheels are ~1 m in radius, so
#: a larger value is refused as one typed in mm.
DRUM_RADIUS_MAX = 5.0
#: Largest |angle| (deg) an ``--*-angle-deg`` option takes.
ANGLE_DEG_MAX = 360.0


def add_load(p: argparse.ArgumentParser) -> None:
    """``--load`` (N), at least LOAD_MIN; a smaller value is refused as one typed in kN."""
    p.add_argument(
        "--load",
        type=_real(
            "--load",
            "N",
            low=LOAD_MIN,
            low_inclusive=True,
            hint=lambda v: (
                f"{v:g} looks like kN: give newtons, --load {v * 1e3:g}" if 0 < v <= 30 else ""
            ),
        ),
        default=DEFAULT_LOAD,
        help=f"vertical load on the fixed spindle, N, >= {LOAD_MIN:g} (default: {DEFAULT_LOAD:g})",
    )


def add_machine(p: argparse.ArgumentParser) -> None:
    """``--drum-radius`` and ``--direction``: the machine (SPEC §10)."""
    p.add_argument(
        "--drum-radius",
        type=_drum_radius,
        default=None,
        metavar="M",
        help="radius of the drum road wheel, m: 0.4267 for an 854 mm LSU drum, 0.8535 for a"
        " 1.707 m HSU drum (default: the flat road)",
    )
    p.add_argument(
        "--direction",
        choices=DIRECTIONS,
        default="forward",
        help="direction of rotation; reverse is the mirror image (default: forward)",
    )


def _road_text(drum_radius: float | None) -> str:
    return "flat road" if drum_radius is None else f"drum R_d = {drum_radius:g} m"


def add_quiet(p: argparse.ArgumentParser) -> None:
    """``--quiet``: no progress bars."""
    p.add_argument(
        "--quiet", action="store_true", help="no progress bars (default: shown on a terminal)"
    )


def show_progress(args: argparse.Namespace) -> bool:
    """Progress bars go to stderr only when it is a terminal and --quiet is not given,
    so a command that fails in a pipe or a log still answers in exactly one line."""
    return not args.quiet and sys.stderr.isatty()


def add_speeds(default: tuple[float, ...] | None, shown: str) -> Option:
    """``--speeds`` (km/h); ``default`` None lets the command choose (``shown`` in help)."""

    def add(p: argparse.ArgumentParser) -> None:
        p.add_argument(
            "--speeds",
            type=_speeds,
            default=default,
            metavar="V1,V2,...",
            help=f"comma-separated speeds, km/h, each 0 < v <= {units.SPEED_KMH_MAX:g}"
            f" (default: {shown})",
        )

    return add


def _real(
    flag: str,
    unit: str,
    low: float | None = None,
    high: float | None = None,
    *,
    low_inclusive: bool = False,
    hint: Callable[[float], str] | None = None,
) -> Callable[[str], float]:
    """An argparse type: a finite number in [low, high] (low exclusive unless said);
    ``hint(value)`` is appended to the error of a value out of range (the likely unit
    mistake, or "")."""

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise CliError(f"{flag}: not a number: {text!r}") from None
        bad_low = low is not None and (v < low if low_inclusive else v <= low)
        bad_high = high is not None and v > high
        if not math.isfinite(v) or bad_low or bad_high:
            lo = "" if low is None else f"{'>=' if low_inclusive else '>'} {low:g}"
            hi = "" if high is None else f"<= {high:g}"
            rng = " and ".join(x for x in (lo, hi) if x) or "finite"
            more = hint(v) if hint is not None and math.isfinite(v) else ""
            tail = f" ({more})" if more else ""
            raise CliError(f"{flag}: {text} is out of range: allowed {rng} {unit}".rstrip() + tail)
        return v

    return parse


def _mm_hint(flag: str) -> Callable[[float], str]:
    """The hint for a length in m typed in mm."""
    return lambda v: f"{v:g} looks like mm: give metres, {flag} {v * 1e-3:g}" if v > 0 else ""


def _angle_deg(flag: str) -> Callable[[str], float]:
    """An angle in degrees, |angle| <= ANGLE_DEG_MAX."""
    return _real(flag, "deg", -ANGLE_DEG_MAX, ANGLE_DEG_MAX, low_inclusive=True)


def _grams_hint(flag: str) -> Callable[[float], str]:
    """The hint for a mass in kg typed in grams."""
    return lambda v: f"grams? give kg: {v:g} g is {flag} {v * 1e-3:g}" if v >= 1.0 else ""


def _drum_radius(text: str) -> float:
    """``--drum-radius`` (m): > 0 and at most DRUM_RADIUS_MAX; the tire's own lower
    bound is the library's check."""
    return _real("--drum-radius", "m", 0.0, DRUM_RADIUS_MAX, hint=_mm_hint("--drum-radius"))(text)


def _int(flag: str, low: int, high: int) -> Callable[[str], int]:
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise CliError(f"{flag}: not an integer: {text!r}") from None
        if not low <= v <= high:
            raise CliError(f"{flag}: {v} is out of range: allowed {low}..{high}")
        return v

    return parse


def _speed_kmh(flag: str, allow_zero: bool) -> Callable[[str], float]:
    return _real(flag, "km/h", 0.0, units.SPEED_KMH_MAX, low_inclusive=allow_zero)


def _speeds(text: str) -> tuple[float, ...]:
    parse = _speed_kmh("--speeds", allow_zero=False)
    items = [t.strip() for t in text.split(",")]
    if not items or any(not t for t in items):
        raise CliError(f"--speeds: not a comma-separated list of speeds in km/h: {text!r}")
    return tuple(parse(t) for t in items)


def load_tire(path: str | None) -> Tire:
    """The tire of ``--tire``: TOML or ``.tir`` (:meth:`Tire.from_file`; default: the
    paper's tire)."""
    if path is None:
        return Tire.paper_205_55r16()
    return _tire_file("--tire", path)


def _tire_file(flag: str, path: str) -> Tire:
    """The tire in the TOML or ``.tir`` file ``path`` given with ``flag``; a file that
    is not a tire file, or cannot be read, is one CLI error line naming the flag."""
    p = _input_file(flag, path)
    try:
        return Tire.from_file(p)
    except ParameterError as e:
        if getattr(e, "parameter", None) == "path":
            raise CliError(f"{flag}: {path}: not a .toml or .tir tire file") from None
        raise
    except (OSError, UnicodeDecodeError, ValueError, TypeError, KeyError) as e:
        raise CliError(f"{flag}: cannot read {path}: {e}") from None


def _input_file(flag: str, path: str, suffix: str | None = None) -> Path:
    """An input file that exists (not a folder) and, with ``suffix``, ends in it."""
    p = Path(path)
    if p.is_dir():
        raise CliError(f"{flag}: {path} is a folder, not a file")
    if not p.is_file():
        raise CliError(f"{flag}: no such file: {path}")
    if suffix is not None and p.suffix.lower() != suffix:
        raise CliError(f"{flag}: {path} is not a {suffix} file")
    return p


def _writable(flag: str, path: str) -> Path:
    """An output path whose folder exists (checked before any work)."""
    p = Path(path)
    if p.is_dir():
        raise CliError(f"{flag}: {path} is a folder, not a file")
    if not p.parent.is_dir():
        raise CliError(f"{flag}: folder does not exist: {p.parent}")
    return p


def _check_figure_format(flag: str, path: Path) -> None:
    """A figure file name whose suffix matplotlib can write (checked before any work)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    formats = FigureCanvasAgg(Figure()).get_supported_filetypes()
    if path.suffix.lower().lstrip(".") not in formats:
        raise CliError(f"{flag}: {path} must end in one of .{', .'.join(sorted(formats))}")


def _dataset_folder(flag: str, path: str) -> str:
    """The output dataset of a study: a URL whose protocol fsspec knows, or a local folder
    (new or existing) whose parent exists (checked before any work)."""
    if "://" in path:
        import fsspec

        protocol = path.split("://", 1)[0]
        try:
            fsspec.get_filesystem_class(protocol)
        except (ValueError, ImportError) as e:
            raise CliError(f"{flag}: {path}: protocol {protocol!r} is not available: {e}") from None
        return path
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise CliError(f"{flag}: {path} is a file, not a folder for the dataset")
    if not p.parent.is_dir():
        raise CliError(f"{flag}: folder does not exist: {p.parent}")
    return path


def _print_table(df: pd.DataFrame) -> None:
    print(df.to_string(index=False))


# ---------------------------------------------------------------- sub-commands


def _reproduce_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--out",
        default="paper-results",
        metavar="DIR",
        help="output folder, created or replaced file by file (default: paper-results)",
    )


@command(
    "reproduce",
    "reproduce the paper's results (figures, tables) into a folder",
    _reproduce_options,
    add_tire,
    add_speeds(None, "10,20,...,200"),
    add_quiet,
)
def reproduce(args: argparse.Namespace) -> None:
    """``tirering reproduce``: the paper's figures and tables into ``--out``."""
    from .paper import SPEEDS
    from .paper import reproduce as run

    tire = load_tire(args.tire)
    speeds = SPEEDS if args.speeds is None else args.speeds
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise CliError(f"--out: {out} exists and is not a folder")
    parent = out.resolve().parent
    if not parent.is_dir():
        raise CliError(f"--out: folder does not exist: {parent}")
    with tempfile.TemporaryDirectory(dir=parent, prefix=f".{out.name}-") as tmp:
        df = run(Path(tmp), tire, quiet=not show_progress(args), speeds=tuple(speeds))
        failed = df.loc[df.quantity == "failed_runs", "value"]
        if len(failed) and float(failed.iloc[0]) > 0:
            sweep = pd.read_csv(Path(tmp) / "speed_sweep.csv")
            bad = sweep[~sweep.ok]
            first = bad.iloc[0]
            raise CliError(
                f"{int(failed.iloc[0])} runs failed (first: {first.case} at"
                f" {first.speed_kmh:g} km/h: {first.error}); nothing written"
            )
        out.mkdir(exist_ok=True)
        names = sorted(f.name for f in Path(tmp).iterdir())
        for name in names:
            shutil.move(str(Path(tmp) / name), out / name)
    _print_table(df)
    print(f"wrote figures and tables to {out.resolve()}: {', '.join(names)}")


def _frequencies_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--n-max",
        type=_int("--n-max", *units.N_MAX_LISTING),
        default=6,
        help="highest mode number listed, {}..{} (default: 6)".format(*units.N_MAX_LISTING),
    )
    p.add_argument(
        "--speed-kmh",
        type=_speed_kmh("--speed-kmh", allow_zero=True),
        default=0.0,
        help=f"rolling speed, km/h, 0..{units.SPEED_KMH_MAX:g}; spin omega = V/(R + h0)"
        " (default: 0)",
    )


@command(
    "frequencies",
    "print the ring's free-wave frequencies (Hz) per mode, in the rotating and the fixed frame",
    _frequencies_options,
    add_tire,
)
def frequencies(args: argparse.Namespace) -> None:
    """``tirering frequencies``: the ring's wave frequencies (Hz) per mode."""
    tire = load_tire(args.tire)
    omega = args.speed_kmh * units.KMH / tire.free_radius
    f = natural_frequencies(tire, n_max=args.n_max, omega=omega)
    cols = [c for c in f.columns if c != "n"]
    print(
        f"free-wave frequencies (Hz) of {tire.name} at {args.speed_kmh:g} km/h"
        f" (omega = {omega:.4g} rad/s)"
    )
    _print_table(f.rename(columns={c: f"{c} (Hz)" for c in cols}))
    if args.n_max >= 1 and f.f_rot_fwd[1] < 0:
        # S_n^2 - a_n^2 = w0_n^2 + omega^2 n^2 ((n^2 - 1)^2 - 4) / (n^2 + 1)^2 (SPEC §3)
        # vanishes only for n = 1 (S_1 = w0_1, a_1 = omega), at omega = w0_1; the
        # fixed-frame frequencies, whose product is w0_n^2, never change sign.
        w1 = 2.0 * math.pi * float(natural_frequencies(tire, n_max=1).f_rot_fwd[1])
        v1 = w1 * tire.free_radius / units.KMH
        print(
            f"note: f_rot_fwd < 0 for n = 1: above {v1:.4g} km/h (omega = w0_1 ="
            f" {w1:.4g} rad/s) the n = 1 forward wave runs backward relative to the tread"
            " in the rotating frame; in the fixed frame both n = 1 waves stay at"
            f" {w1 / (2.0 * math.pi):.4g} Hz and no frequency changes sign"
        )


def _contact_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--speed-kmh",
        type=_speed_kmh("--speed-kmh", allow_zero=True),
        default=0.0,
        help=f"rolling speed, km/h, 0..{units.SPEED_KMH_MAX:g}; 0 is at rest (default: 0)",
    )


#: (attribute of ContactResult, label, unit) printed by ``tirering contact``.
CONTACT_LINES = (
    ("fz", "Fz (load)", "N"),
    ("fx", "Fx", "N"),
    ("my", "My", "N m"),
    ("deflection", "deflection", "m"),
    ("loaded_radius", "loaded radius", "m"),
    ("effective_radius", "effective radius", "m"),
    ("contact_length", "contact length", "m"),
    ("omega", "omega", "rad/s"),
    ("iterations", "Newton iterations", ""),
    ("residual", "residual max|dU|", "m"),
)


@command(
    "contact",
    "solve one standalone-ring contact on the flat road or a drum and print its resultants",
    add_load,
    _contact_options,
    add_machine,
    add_tire,
)
def contact(args: argparse.Namespace) -> None:
    """``tirering contact``: one standalone-ring contact and its resultants."""
    tire = load_tire(args.tire)
    c = solve_contact(
        tire,
        args.load,
        speed_kmh=args.speed_kmh or None,
        drum_radius=args.drum_radius,
        direction=args.direction,
    )
    print(
        f"contact of {tire.name}, {args.load:g} N at {args.speed_kmh:g} km/h,"
        f" {_road_text(args.drum_radius)}, {args.direction} (ISO 8855 axes)"
    )
    for attr, label, unit in CONTACT_LINES:
        value = getattr(c, attr)
        text = f"{value}" if isinstance(value, int) else f"{value:.6g}"
        print(f"{label:>20} = {text} {unit}".rstrip())


def _harmonics_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--method",
        choices=METHODS,
        default="time",
        help="time: time stepping (simulate); fast: the linearised model (default: time)",
    )
    p.add_argument(
        "--case",
        metavar="FILE",
        help="TOML case file of non-uniformities (tables [unbalance], [[runout]],"
        " [[rim_runout]], [[stiffness_variation]], key mounting_angle_deg); not together with"
        " the non-uniformity options below (default: none)",
    )
    g = p.add_argument_group("non-uniformities (default: none)")
    g.add_argument(
        "--unbalance-kg",
        type=_real(
            "--unbalance-kg",
            "kg",
            0.0,
            units.UNBALANCE_MASS_MAX,
            low_inclusive=True,
            hint=_grams_hint("--unbalance-kg"),
        ),
        help=f"unbalance mass on the tread, kg, 0..{units.UNBALANCE_MASS_MAX:g}, e.g. 0.015"
        " (default: none)",
    )
    g.add_argument(
        "--unbalance-angle-deg",
        type=_angle_deg("--unbalance-angle-deg"),
        default=0.0,
        help="material angle of the unbalance, deg (default: 0)",
    )
    g.add_argument(
        "--counterbalance",
        action="store_true",
        help="add the rim counterweight opposite the unbalance (default: off)",
    )
    for key, what in (("runout", "tread"), ("rim-runout", "rim")):
        g.add_argument(
            f"--{key}-mm",
            type=_real(f"--{key}-mm", "mm", 0.0, low_inclusive=True),
            help=f"{what} run-out amplitude, mm, a cosine of one order (default: none)",
        )
        g.add_argument(
            f"--{key}-angle-deg",
            type=_angle_deg(f"--{key}-angle-deg"),
            default=0.0,
            help=f"material angle of the {what} run-out high point, deg (default: 0)",
        )
        g.add_argument(
            f"--{key}-order",
            type=_int(f"--{key}-order", *units.HARMONICS),
            default=1,
            help=f"order of the {what} run-out, {_ORDERS} (default: 1)",
        )
    g.add_argument(
        "--mounting-angle-deg",
        type=_angle_deg("--mounting-angle-deg"),
        default=0.0,
        help="rim angle at tire angle 0, deg (default: 0)",
    )
    g.add_argument(
        "--stiffness-variation",
        type=_real("--stiffness-variation", "", 0.0, 1.0, low_inclusive=True),
        help="tread radial stiffness variation amplitude, a fraction: 0.05 = 5 %% (default: none)",
    )
    g.add_argument(
        "--stiffness-angle-deg",
        type=_angle_deg("--stiffness-angle-deg"),
        default=0.0,
        help="material angle of the stiffest point, deg (default: 0)",
    )
    g.add_argument(
        "--stiffness-order",
        type=_int("--stiffness-order", *units.HARMONICS),
        default=1,
        help=f"order of the stiffness variation, {_ORDERS} (default: 1)",
    )
    p.add_argument(
        "--orders",
        type=_int("--orders", *units.HARMONICS),
        default=5,
        help=f"harmonic orders reported, 1..N, {_ORDERS} (default: 5)",
    )
    p.add_argument(
        "--both-directions",
        action="store_true",
        help="run forward and reverse and show them side by side (default: --direction only)",
    )
    p.add_argument(
        "--csv", metavar="FILE", help="also write the table to this CSV file (default: print only)"
    )


#: Options that describe non-uniformities (exclusive with --case).
_CASE_OPTIONS = (
    "unbalance_kg",
    "runout_mm",
    "rim_runout_mm",
    "stiffness_variation",
)


@command(
    "harmonics",
    "print one tire's spindle-force harmonics (Fz, Fx, My: peak-to-peak and phase per order)",
    add_tire,
    add_load,
    add_speeds((60.0,), "60"),
    _harmonics_options,
    add_machine,
    add_quiet,
)
def harmonics(args: argparse.Namespace) -> None:
    """``tirering harmonics``: spindle-force harmonics per speed and order."""
    csv = _writable("--csv", args.csv) if args.csv else None
    if args.both_directions and args.direction != "forward":
        raise CliError("--direction: not together with --both-directions (which runs both)")
    tire = load_tire(args.tire)
    if args.case is not None:
        given = [o for o in _CASE_OPTIONS if getattr(args, o) is not None]
        if given or args.counterbalance:
            flag = "--" + (given[0] if given else "counterbalance").replace("_", "-")
            raise CliError(f"{flag}: not together with --case (put it in the case file)")
        case = read_case(_input_file("--case", args.case))
    else:
        case = _case_from_options(args)
    if case == Case():
        raise CliError(
            "no non-uniformity given: use --case or e.g. --runout-mm 0.2 or --unbalance-kg 0.015"
        )
    try:
        case.check(tire, args.load)  # a mistake fails before any progress is shown
    except ParameterError as e:
        raise _runout_in_mm(e, args, tire) if args.case is None else e from None
    directions = DIRECTIONS if args.both_directions else (args.direction,)
    tables = []
    for direction in directions:
        df = speed_sweep(
            tire,
            args.speeds,
            args.load,
            cases={"": case},
            drum_radius=args.drum_radius,
            direction=direction,
            method=args.method,
            n_harmonics=max(args.orders, 1),
            progress=show_progress(args),
        )
        if not df.ok.all():
            bad = df[~df.ok].iloc[0]
            raise CliError(f"the run at {bad.speed_kmh:g} km/h ({direction}) failed: {bad.error}")
        tables.append(harmonics_table(df, args.orders))
    table = tables[0] if len(tables) == 1 else side_by_side(*tables)
    turning = "forward and reverse" if args.both_directions else args.direction
    print(
        f"spindle-force harmonics of {tire.name}, {args.load:g} N,"
        f" {_road_text(args.drum_radius)}, {turning},"
        f" method {args.method}; peak-to-peak = 2 x amplitude, phase: F = mean +"
        " sum A_k cos(k psi - p_k), psi counted in the running direction"
    )
    _print_table(compact_both(table) if args.both_directions else table)
    if csv is not None:
        table.to_csv(csv, index=False)
        print(f"wrote {len(table)} rows to {csv.resolve()}")


def _runout_in_mm(e: ParameterError, args: argparse.Namespace, tire: Tire) -> Exception:
    """A run-out amplitude refused by the case check, said in the unit of its flag
    (``--runout-mm``, ``--rim-runout-mm``: mm, so no "looks like mm" hint)."""
    name = getattr(e, "parameter", "")
    key = name.removesuffix(".amplitude")
    if key not in ("runout", "rim_runout") or getattr(args, f"{key}_mm", None) is None:
        return e
    deflection = static_state(tire, args.load, 0.0).deflection
    limit = min(tire.h0, deflection)
    flag = "--" + key.replace("_", "-") + "-mm"
    return CliError(
        f"{flag}: {1e3 * float(e.value):g} mm is out of range: allowed |value| < "  # type: ignore[attr-defined]
        f"{1e3 * limit:.4g} mm, below the tread thickness h0 = {1e3 * tire.h0:.4g} mm and the"
        f" static deflection {1e3 * deflection:.4g} mm at {args.load:g} N"
    )


def harmonics_table(sweep: pd.DataFrame, orders: int) -> pd.DataFrame:
    """Long table from a :func:`speed_sweep` frame: one row per speed, signal and order
    with peak-to-peak (N or N m), phase (deg) and the signal's mean and overall
    peak-to-peak."""
    rows = []
    for _, r in sweep.iterrows():
        for s in SIGNALS:
            unit = "N m" if s == "my" else "N"
            for k in range(1, orders + 1):
                rows.append(
                    {
                        "speed_kmh": r.speed_kmh,
                        "signal": s,
                        "unit": unit,
                        "order": k,
                        "peak_to_peak": r[f"{s}_h{k}_pp"],
                        "phase_deg": _phase_deg(r, s, k),
                        "mean": r[f"{s}_mean"],
                        "overall_peak_to_peak": r[f"{s}_pp"],
                    }
                )
    return pd.DataFrame(rows)


#: Columns of :func:`harmonics_table` that identify a row.
_KEYS = ["speed_kmh", "signal", "unit", "order"]


def side_by_side(forward: pd.DataFrame, reverse: pd.DataFrame) -> pd.DataFrame:
    """Two :func:`harmonics_table` frames (forward, reverse) as one: the value columns
    suffixed ``_forward`` and ``_reverse``, and ``reverse_over_forward``, the ratio of
    the harmonic peak-to-peak values."""
    both = forward.merge(reverse, on=_KEYS, suffixes=("_forward", "_reverse"))
    ratio = both["peak_to_peak_reverse"] / both["peak_to_peak_forward"].where(
        both["peak_to_peak_forward"] > 0
    )
    return both.assign(reverse_over_forward=ratio)


#: Columns of :func:`side_by_side` printed by ``--both-directions`` and their short
#: headers (the CSV keeps every column).
_COMPACT = {
    "speed_kmh": "km/h",
    "signal": "signal",
    "unit": "unit",
    "order": "k",
    "peak_to_peak_forward": "pp fwd",
    "phase_deg_forward": "deg fwd",
    "peak_to_peak_reverse": "pp rev",
    "phase_deg_reverse": "deg rev",
    "reverse_over_forward": "rev/fwd",
}


def compact_both(table: pd.DataFrame) -> pd.DataFrame:
    """A :func:`side_by_side` table as printed (within 80 columns): speed, signal, unit,
    order, the harmonic peak-to-peak and phase (deg) of both directions and their ratio,
    each number to 5 significant digits."""
    out = table[list(_COMPACT)].rename(columns=_COMPACT)
    for c in ("pp fwd", "deg fwd", "pp rev", "deg rev", "rev/fwd"):
        out[c] = [f"{v:.5g}" for v in out[c]]
    return out


def _phase_deg(row: Any, signal: str, k: int) -> float:
    """Phase of harmonic k in deg, [0, 360); 0 for a harmonic that is numerically zero
    (its phase is meaningless)."""
    scale = abs(row[f"{signal}_mean"]) + row[f"{signal}_pp"]
    if row[f"{signal}_h{k}_pp"] <= 1e-9 * scale:
        return 0.0
    return math.degrees(row[f"{signal}_h{k}_phase"]) % 360.0


def _case_from_options(args: argparse.Namespace) -> Case:
    unbalance = (
        Unbalance(args.unbalance_kg, angle_deg=args.unbalance_angle_deg)
        if args.unbalance_kg is not None
        else None
    )
    if args.counterbalance and unbalance is None:
        raise CliError("--counterbalance: needs --unbalance-kg")

    def runout(key: str) -> Runout | None:
        mm = getattr(args, f"{key}_mm")
        if mm is None:
            return None
        limit_mm = 1e3 * (Runout._max_deviation or 0.05)
        if not abs(mm) < limit_mm:
            flag = "--" + key.replace("_", "-") + "-mm"
            raise CliError(f"{flag}: {mm:g} mm is out of range: allowed |value| < {limit_mm:g} mm")
        return Runout.harmonic(
            mm * 1e-3,
            order=getattr(args, f"{key}_order"),
            angle_deg=getattr(args, f"{key}_angle_deg"),
        )

    sv = (
        StiffnessVariation.harmonic(
            args.stiffness_variation,
            order=args.stiffness_order,
            angle_deg=args.stiffness_angle_deg,
        )
        if args.stiffness_variation is not None
        else None
    )
    return Case(
        unbalance=unbalance,
        counterbalance=args.counterbalance,
        runout=runout("runout"),
        stiffness_variation=sv,
        rim_runout=runout("rim_runout"),
        mounting_angle_deg=args.mounting_angle_deg,
    )


def _montecarlo_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("study", help="study TOML file (required)")
    p.add_argument(
        "--out",
        required=True,
        metavar="DIR",
        help="output dataset: a folder (or URL) of Parquet parts, one per chunk and speed; "
        "a run started again resumes it; required",
    )
    p.add_argument(
        "--n", type=_int("--n", 1, 10**9), default=10_000, help="number of samples (default: 10000)"
    )
    p.add_argument(
        "--seed", type=_int("--seed", 0, 2**63 - 1), default=0, help="random seed (default: 0)"
    )
    p.add_argument(
        "--chunk-size",
        type=_int("--chunk-size", 1, 10**7),
        default=10_000,
        help="samples per chunk written (default: 10000)",
    )
    p.add_argument(
        "--threads",
        type=_int("--threads", 1, 4096),
        default=None,
        help="worker threads (default: all cores)",
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="dask.distributed scheduler address (default: run locally)",
    )


@command(
    "montecarlo",
    "run a Monte-Carlo study (TOML) into Parquet",
    _montecarlo_options,
    add_quiet,
)
def montecarlo(args: argparse.Namespace) -> None:
    """``tirering montecarlo``: a study into a dataset, its percentiles and, with limits,
    the exceedance table and figures beside ``--out`` (each file named as written)."""
    from . import montecarlo as mc
    from .montecarlo.runner import DASK_MISSING, require_dask

    if args.scheduler:
        try:
            require_dask()
        except ParameterError:
            raise CliError(f"--scheduler: {DASK_MISSING}") from None
    _input_file("study", args.study)
    out = Path(_dataset_folder("--out", args.out))
    study = mc.Study.from_toml(args.study)
    try:
        result = mc.run(
            study,
            args.n,
            args.seed,
            chunk_size=args.chunk_size,
            out=args.out,
            threads=args.threads,
            progress=show_progress(args),
            backend="dask" if args.scheduler else "local",
            client=args.scheduler,
        )
    except ParameterError as e:
        raise _other_run(e, args) from None
    columns = [c for c in study.output_columns() if "h1" in c or c in ("fz_pp", "fx_pp")]
    print("percentiles (N; from the dataset, within 0.1 %):")
    _print_table(mc.percentiles(result, columns, q=(0.5, 0.9, 0.99)))
    print(f"wrote {result.rows} rows ({result.bytes / 1e6:.1f} MB) to {result.path}")
    stem = out.with_suffix("")
    if study.limits:
        ex = mc.exceedance(result, study.limits)
        _print_table(ex)
        first = next(iter(study.limits))
        files = {
            Path(f"{stem}_exceedance.csv"): lambda p: ex.to_csv(p, index=False),
            Path(f"{stem}_exceedance.png"): lambda p: mc.exceedance_plot(ex).savefig(p, dpi=120),
            Path(f"{stem}_histogram.png"): lambda p: mc.histogram(
                result, first, max(study.speeds_kmh), study.limits[first]
            ).savefig(p, dpi=120),
        }
        for path, write in files.items():
            write(path)
            print(f"wrote {path.resolve()}")


#: Run parameters of a study dataset by their CLI flags.
_RUN_FLAGS = {"n": "--n", "seed": "--seed", "chunk_size": "--chunk-size"}


def _other_run(e: ParameterError, args: argparse.Namespace) -> Exception:
    """A dataset written by another run, said with the CLI flag whose value differs."""
    name = getattr(e, "parameter", "")
    if name not in _RUN_FLAGS:
        return e
    allowed = str(getattr(e, "allowed", ""))
    old = allowed.split(",", 1)[0]
    flag = _RUN_FLAGS[name]
    return CliError(
        f"{flag}: {args.out} was written with {flag} {old}, not {getattr(e, 'value', '?')}:"
        f" give {flag} {old} to resume it, or another --out"
    )


def _speed_range(text: str) -> tuple[float, ...]:
    """``START:STOP:STEP`` (km/h, STOP included) or a comma-separated list of speeds."""
    if ":" not in text:
        return _speeds(text)
    parts = text.split(":")
    if len(parts) != 3:
        raise CliError(f"--predict: not START:STOP:STEP in km/h: {text!r}")
    start, stop = (_speed_kmh("--predict", allow_zero=False)(t) for t in parts[:2])
    step = _real("--predict", "km/h (step)", 0.0)(parts[2])
    if stop < start:
        raise CliError(f"--predict: STOP {stop:g} is below START {start:g}")
    n = int(math.floor((stop - start) / step + 1e-9)) + 1
    if n > 1000:
        raise CliError(f"--predict: {n} speeds; allowed at most 1000")
    return tuple(start + i * step for i in range(n))


def _names(flag: str, allowed: Sequence[str]) -> Callable[[str], tuple[str, ...]]:
    def parse(text: str) -> tuple[str, ...]:
        items = tuple(t.strip() for t in text.split(",") if t.strip())
        bad = [t for t in items if t not in allowed]
        if not items or bad:
            raise CliError(f"{flag}: {bad[0] if bad else text!r} is not among {', '.join(allowed)}")
        return items

    return parse


def _orders(text: str) -> tuple[int, ...]:
    parse = _int("--orders", *units.HARMONICS)
    return tuple(parse(t.strip()) for t in text.split(","))


def _identify_options(p: argparse.ArgumentParser) -> None:
    from .identify import CALIBRATABLE, DEFAULT_UNKNOWN, MODEL_ERROR, SOURCES

    p.add_argument(
        "measurements",
        help="CSV of measured harmonics: speed_kmh, signal (fz|fx|my), order, peak_to_peak (N),"
        " phase (rad) or phase_deg; optional direction, sd_peak_to_peak, sd_phase[_deg],"
        " mounting_angle[_deg] (or the wide table of a speed sweep)",
    )
    p.add_argument(
        "--known-runout",
        metavar="FILE",
        help="measured tread/assembly run-out: CSV of angle (deg) and run-out (m) (default: none)",
    )
    p.add_argument(
        "--known-rim-runout",
        metavar="FILE",
        help="measured rim run-out: CSV of rim angle (deg) and run-out (m) (default: none)",
    )
    p.add_argument(
        "--known-unbalance-kg",
        type=_real(
            "--known-unbalance-kg",
            "kg",
            0.0,
            units.UNBALANCE_MASS_MAX,
            low_inclusive=True,
            hint=_grams_hint("--known-unbalance-kg"),
        ),
        help="a balancer's unbalance mass, kg (default: unknown)",
    )
    p.add_argument(
        "--known-unbalance-angle-deg",
        type=_angle_deg("--known-unbalance-angle-deg"),
        default=0.0,
        help="material angle of the known unbalance, deg (default: 0)",
    )
    p.add_argument(
        "--unknown",
        type=_names("--unknown", SOURCES),
        default=DEFAULT_UNKNOWN,
        metavar="S1,S2,...",
        help=f"sources to identify, among {', '.join(SOURCES)}"
        f" (default: {','.join(DEFAULT_UNKNOWN)})",
    )
    p.add_argument(
        "--orders",
        type=_orders,
        default=None,
        metavar="K1,K2,...",
        help="harmonic orders to identify (default: every order in the measurements)",
    )
    p.add_argument(
        "--counterbalance",
        action="store_true",
        help="the unknown unbalance has a rim counterweight opposite it (default: off)",
    )
    p.add_argument(
        "--model-error",
        type=_real("--model-error", "(relative)", 0.0, 1.0, low_inclusive=True),
        default=MODEL_ERROR,
        help=f"fast-solver model error, a fraction of the force scale (default: {MODEL_ERROR:g})",
    )
    p.add_argument(
        "--magnitudes-only",
        action="store_true",
        help="fit the peak-to-peak magnitudes only, ignoring any phase column (default: the"
        " file's columns decide: rows without a phase are fitted on their magnitudes)",
    )
    p.add_argument(
        "--calibrate",
        type=_names("--calibrate", CALIBRATABLE),
        default=None,
        metavar="F1,F2,...",
        help=f"Tire fields to calibrate with the sources, among {', '.join(CALIBRATABLE)}"
        " (data at >= 4 speeds per signal; default: none)",
    )
    p.add_argument(
        "--predict",
        type=_speed_range,
        default=None,
        metavar="START:STOP:STEP",
        help="forecast speeds, km/h, e.g. 20:240:20 or 100,150,200"
        " (default: 20:240:20 when --out or --plot is given)",
    )
    p.add_argument("--out", metavar="FILE", help="write the forecast to this CSV (default: none)")
    p.add_argument(
        "--sources", metavar="FILE", help="write the sources table to this CSV (default: none)"
    )
    p.add_argument(
        "--plot", metavar="FILE", help="figure of the H1 RFV/TFV forecast, PNG (default: none)"
    )


@command(
    "identify",
    "identify non-uniformity sources from measured force harmonics and forecast HSU",
    _identify_options,
    add_tire,
    add_load,
)
def identify_command(args: argparse.Namespace) -> None:
    """``tirering identify``: sources from measured harmonics and the HSU forecast."""
    from .identify import identify, read_measurements
    from .plot import uniformity_forecast

    outs = {
        f: _writable(f"--{f}", getattr(args, f))
        for f in ("out", "sources", "plot")
        if getattr(args, f) is not None
    }
    if "plot" in outs:
        _check_figure_format("--plot", outs["plot"])
    _input_file("measurements", args.measurements)
    tire = load_tire(args.tire)
    try:
        table = pd.read_csv(args.measurements)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as e:
        raise CliError(f"measurements: cannot read {args.measurements}: {e}") from None
    orders = args.orders
    if orders is None:
        if "order" in table.columns:
            orders = tuple(
                sorted({int(k) for k in pd.to_numeric(table["order"], "coerce").dropna()})
            )
        else:
            orders = (1,)
        orders = orders or (1,)
    known: list[Any] = []
    for flag, key in (
        ("--known-runout", "known_runout"),
        ("--known-rim-runout", "known_rim_runout"),
    ):
        path = getattr(args, key)
        if path is None:
            continue
        r = Runout.from_csv(_input_file(flag, path))
        known.append(r if key == "known_runout" else Case(rim_runout=r))
    if args.known_unbalance_kg is not None:
        known.append(Unbalance(args.known_unbalance_kg, angle_deg=args.known_unbalance_angle_deg))
    measured = read_measurements(table, orders)
    res = identify(
        tire,
        measured,
        load=args.load,
        known=known or None,
        unknown=args.unknown,
        orders=orders,
        counterbalance=args.counterbalance,
        model_error=args.model_error,
        magnitudes_only=args.magnitudes_only,
        calibrate=args.calibrate,
    )
    print(f"identification for {tire.name}, {args.load:g} N, orders {', '.join(map(str, orders))}")
    print(res.report())
    speeds = args.predict
    if speeds is None and ("out" in outs or "plot" in outs):
        speeds = _speed_range("20:240:20")
    if "sources" in outs:
        res.sources.to_csv(outs["sources"], index=False)
        print(f"wrote {len(res.sources)} sources to {outs['sources'].resolve()}")
    if speeds is None:
        return
    fc = res.predict(speeds)
    print("forecast (peak-to-peak and its sd in N, phase in rad):")
    _print_table(fc)
    if "out" in outs:
        fc.to_csv(outs["out"], index=False)
        print(f"wrote {len(fc)} rows to {outs['out'].resolve()}")
    if "plot" in outs:
        fig = uniformity_forecast(fc, res.measurements)
        fig.savefig(outs["plot"], dpi=120)
        print(f"wrote {outs['plot'].resolve()}")


def _fit_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "targets",
        nargs="?",
        metavar="TARGETS.csv",
        help="measured targets: CSV with columns quantity, value, load, speed_kmh, n, sd,"
        " weight (SPEC §11)",
    )
    p.add_argument(
        "--tir",
        metavar="FILE",
        help="instead of TARGETS: a whole tire from an MF-Tyre .tir file (ring fitted to its"
        " MF 6.1 characteristics; default: none, give TARGETS)",
    )
    p.add_argument(
        "--start",
        default="paper",
        metavar="paper|FILE",
        help="start tire (with --tir: the flexible ring to scale): 'paper' or a .toml/.tir"
        " file (default: paper)",
    )
    p.add_argument(
        "--free",
        metavar="F1,F2,...",
        help="comma-separated Tire fields to fit (default: EI,k_u,k_v,k_tread_n,k_tread_t,h0)",
    )
    p.add_argument("--out", required=True, metavar="TIRE.toml", help="fitted tire (TOML; required)")
    p.add_argument(
        "--drum-radius",
        type=_drum_radius,
        default=None,
        help="targets measured on a drum of this radius, m (default: flat road)",
    )


def _target_line(e: ParameterError, path: Path) -> Exception:
    """A bad cell of a targets file, said with the file's line number (the header is
    line 1; blank lines, which the reader skips, are counted)."""
    row = getattr(e, "row", None)
    if not isinstance(row, int):
        return e
    lines = path.read_text(encoding="utf-8", errors="replace").splitlines()
    filled = [i + 1 for i, text in enumerate(lines) if text.strip()]
    if row + 1 >= len(filled):
        return e
    column = getattr(e, "column", "?")
    allowed = str(getattr(e, "allowed", "")).split(" (row ")[0]
    value = getattr(e, "value", "?")
    return CliError(
        f"TARGETS: {path} line {filled[row + 1]}, column {column} ({e.parameter}):"  # type: ignore[attr-defined]
        f" {value!r} is invalid: allowed {allowed}"
    )


def _start_tire(text: str) -> Tire:
    if text == "paper":
        return Tire.paper_205_55r16()
    if not Path(text).exists():
        raise CliError(f"--start: not 'paper' and no such file: {text}")
    return _tire_file("--start", text)


@command(
    "fit",
    "fit a tire to measured targets (CSV) or build a whole tire from a .tir file",
    _fit_options,
    add_quiet,
)
def fit(args: argparse.Namespace) -> None:
    """``tirering fit``: a tire fitted to targets (CSV) or built from a .tir file."""
    from .fit import fit_tir, fit_tire

    if (args.targets is None) == (args.tir is None):
        raise CliError("give either TARGETS.csv or --tir FILE")
    out = _writable("--out", args.out)
    if out.suffix.lower() != ".toml":
        raise CliError(f"--out: {args.out} must end in .toml")
    start = _start_tire(args.start)
    progress = show_progress(args)
    if args.tir is not None:
        if args.free is not None or args.drum_radius is not None:
            raise CliError("--free and --drum-radius go with TARGETS.csv, not with --tir")
        tir = _input_file("--tir", args.tir, ".tir")
        result = fit_tir(tir, start, progress=progress)
    else:
        _input_file("TARGETS", args.targets)
        free = None
        if args.free is not None:
            free = [f.strip() for f in args.free.split(",")]
            if not all(free):
                raise CliError(f"--free: not a comma-separated list of fields: {args.free!r}")
        try:
            result = fit_tire(
                args.targets,
                start=start,
                free=free,
                drum_radius=args.drum_radius,
                progress=progress,
            )
        except ParameterError as e:
            raise _target_line(e, Path(args.targets)) from None
    print(result.report())
    result.tire.to_toml(out)
    print(f"wrote {out.resolve()}")


# ---------------------------------------------------------------- entry point


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every registered sub-command."""
    parser = _Parser(prog=PROG, description=__doc__.split("\n\n")[0] if __doc__ else None)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, cmd in COMMANDS.items():
        p = sub.add_parser(name, help=cmd.help, description=cmd.help)
        for add in cmd.options:
            add(p)
    return parser


def error_line(e: BaseException) -> str:
    """The one line printed for a failure."""
    text = " ".join(str(e).split()) or type(e).__name__
    if isinstance(e, ParameterError | ConvergenceError):
        # the library's hint names the API option `window`, which the CLI does not have
        text = text.replace(" (raise `window` or lower the load)", " (give a smaller --load)")
        text = text.replace(" (raise `window`)", "; give a smaller --load")
        text = f"{type(e).__name__}: {text}"
    return f"{PROG}: error: {text}"


class _PipeSafe(io.TextIOBase):
    """stdout that turns a closed reader (``tirering ... | head``) into silence: the
    first BrokenPipeError points the stream's file descriptor at /dev/null and every
    later line is dropped, so the command finishes its work and writes its files."""

    def __init__(self, stream: Any) -> None:
        self._stream = stream
        self.broken = False

    def _closed_reader(self) -> None:
        self.broken = True
        try:  # the interpreter's final flush of the real stdout then succeeds
            null = os.open(os.devnull, os.O_WRONLY)
            os.dup2(null, self._stream.fileno())
            os.close(null)
        except (OSError, ValueError, AttributeError, io.UnsupportedOperation):
            pass

    def write(self, text: str) -> int:
        if not self.broken:
            try:
                self._stream.write(text)
                self._stream.flush()
            except BrokenPipeError:
                self._closed_reader()
        return len(text)

    def flush(self) -> None:
        if not self.broken:
            try:
                self._stream.flush()
            except BrokenPipeError:
                self._closed_reader()

    def isatty(self) -> bool:
        return bool(self._stream.isatty())


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``tirering`` command: 0 on success, 2 on any mistake. A
    reader that stops early (a pipe into ``head``) does not stop the work."""
    stdout = sys.stdout
    sys.stdout = _PipeSafe(stdout)
    try:
        return _main(argv)
    finally:
        sys.stdout.flush()
        sys.stdout = stdout


def _main(argv: Sequence[str] | None) -> int:
    try:
        args = build_parser().parse_args(argv)
        COMMANDS[args.command].run(args)
    except (CliError, ParameterError, ConvergenceError, OSError) as e:
        print(error_line(e), file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{PROG}: error: interrupted", file=sys.stderr)
        return 130
    except Exception as e:  # a defect, still answered in one line
        text = " ".join(str(e).split())
        print(
            f"{PROG}: error: unexpected {type(e).__name__}: {text} (please report)", file=sys.stderr
        )
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
