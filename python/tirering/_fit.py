"""Engine of tire fitting (SPEC §11): targets, the model side of each quantity, bounded
least squares and the identifiability analysis.

It calls the compiled core directly and works on Tire *instances*
(``start.replace(...)``); :class:`tirering.tire.Tire` knows nothing of fitting
(``Tire.from_tir`` delegates to the fitter :mod:`tirering.fit` registers). The public
entry point with the default start is :func:`tirering.fit.fit_tire`.
"""

from __future__ import annotations

import dataclasses
import math
import os
import time
from collections import OrderedDict
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from scipy.optimize import least_squares
from tqdm import tqdm

from . import _tirering
from .errors import ConvergenceError, ParameterError, parameter_error, require_real
from .tir import PLAUSIBLE as TIR_PLAUSIBLE
from .tir import WIDTH_RANGE, mf61_targets, read_tir, require_keys, rigid_ring_from_tir, tir_value
from .tire import Tire
from .units import KMH, SPEED_KMH_MAX

#: quantity -> (model group, needs load, mode-number range or None, description)
QUANTITIES: dict[str, tuple[str, bool, tuple[int, int] | None, str]] = {
    "deflection": ("coupled", True, None, "R + h0 - R_l, fixed spindle (m)"),
    "vertical_stiffness": ("coupled", True, None, "tangent dFz/d(deflection), fixed spindle (N/m)"),
    "contact_length": ("coupled", True, None, "R_e (phi_exit - phi_entry), fixed spindle (m)"),
    "effective_radius": ("coupled", True, None, "R_e, fixed spindle (m); residual in the drop"),
    "coupled_frequency": ("coupled", True, (1, 3), "n-th lowest coupled rigid-ring mode (Hz)"),
    "ring_deflection": ("ring", True, None, "R + h0 - R_l, standalone ring (m)"),
    "ring_vertical_stiffness": ("ring", True, None, "tangent stiffness, standalone ring (N/m)"),
    "ring_contact_length": ("ring", True, None, "contact length, standalone ring (m)"),
    "free_radius": ("geometry", False, None, "R + h0 (m); a constraint R = value - h0"),
    "frequency": ("modal", False, (0, 2000), "ring wave frequency of mode n at rest (Hz)"),
}
#: Plausible SI range of each quantity's value and of a target load, for any road-vehicle
#: tire: a value outside looks like another unit and is refused with the hint (SPEC §8).
#: The ``ring_`` variants share the range of the quantity they are the standalone-ring
#: reading of; the stiffness range is the ``.tir`` file's VERTICAL_STIFFNESS one.
PLAUSIBLE: dict[str, tuple[float, float, str]] = {
    "deflection": (1e-5, 0.5, "m (mm? give metres: 17.3 mm is 0.0173)"),
    "contact_length": (1e-3, 1.5, "m (mm? give metres: 115 mm is 0.115)"),
    "effective_radius": (0.05, 1.5, "m (mm? give metres: 326 mm is 0.326)"),
    "free_radius": (0.05, 1.5, "m (mm? give metres: 332.5 mm is 0.3325)"),
    "vertical_stiffness": TIR_PLAUSIBLE["VERTICAL_STIFFNESS"],
    "coupled_frequency": (0.1, 5000.0, "Hz (rad/s? divide by 2 pi)"),
    "frequency": (0.1, 5000.0, "Hz (rad/s? divide by 2 pi)"),
    "load": (10.0, 2e5, "N (kN? give N: 4 kN is 4000)"),
}
for _q in ("deflection", "contact_length", "vertical_stiffness"):
    PLAUSIBLE[f"ring_{_q}"] = PLAUSIBLE[_q]
#: Default free fields (SPEC §11).
DEFAULT_FREE = ("EI", "k_u", "k_v", "k_tread_n", "k_tread_t", "h0")
#: Fields allowed to be zero (SPEC §8): fitted linearly with lower bound 0.
ZERO_ALLOWED = frozenset(name for name, _, _, zero in _tirering.TIRE_FIELDS if zero)
#: Fields scaled together by the pre-fit (one common factor) before the full fit.
_STIFFNESS = ("EI", "k_u", "k_v", "k_tread_n", "k_tread_t")
#: Relative standard error below which a free parameter is "determined".
DETERMINED = 0.10
#: |correlation| above which two free parameters are "confounded".
CONFOUNDED = 0.95
#: Default target uncertainty, relative to the value (to the drop for effective_radius).
DEFAULT_REL_SD = 0.01
#: Iterations between finite-difference Jacobians in the Broyden phase of a fit.
REFRESH = 3
#: The fit stops once every scaled residual is below this (in units of the row's sd).
MET = 1e-6
#: Log-space bound: a > 0 field stays within [start / BOUND, start * BOUND].
BOUND = 100.0
_COLUMNS = ("quantity", "value", "load", "speed_kmh", "n", "sd", "weight")
_RING_STEP = 1e-5  # m, displacement step of the standalone ring's tangent stiffness
_FD_STEP = 1e-4  # step of the forward differences in the scaled parameters


def _row_error(i: int, column: str, value: object, allowed: str) -> ParameterError:
    err = parameter_error(f"targets[{i}].{column}", value, f"{allowed} (row {i}, column {column})")
    err.row = i  # type: ignore[attr-defined]
    err.column = column  # type: ignore[attr-defined]
    return err


def _cell(frame: pd.DataFrame, i: int, column: str) -> float:
    """A numeric cell as a float (NaN when the column is absent or the cell empty)."""
    if column not in frame.columns:
        return math.nan
    v = frame[column].iloc[i]
    if v is None or (isinstance(v, str) and not v.strip()):
        return math.nan
    if isinstance(v, bool | np.bool_):
        raise _row_error(i, column, v, "a number")
    try:
        return float(v)
    except (TypeError, ValueError):
        raise _row_error(i, column, v, "a number") from None


def read_targets(targets: Any) -> pd.DataFrame:
    """Validated target table (SPEC §11) from a DataFrame, a list of dicts or a CSV path.

    Columns of the result: quantity, value, load, speed_kmh, n, sd, weight (defaults
    filled in: speed 0, sd = 1 % of the value — of the drop R + h0 - R_e for
    ``effective_radius``, filled in by the fit — weight 1), plus any extra columns
    given. A bad cell is a ParameterError naming its row (0-based) and column."""
    if isinstance(targets, str | Path):
        path = Path(targets)
        if not path.is_file():
            raise parameter_error("targets", str(targets), "a DataFrame, list of dicts or CSV file")
        try:
            frame = pd.read_csv(path, skipinitialspace=True, comment="#")
        except (ValueError, pd.errors.ParserError) as e:
            raise parameter_error("targets", str(targets), f"a readable CSV file ({e})") from None
    elif isinstance(targets, pd.DataFrame):
        frame = targets.reset_index(drop=True)
    elif isinstance(targets, Sequence) and all(isinstance(r, Mapping) for r in targets):
        frame = pd.DataFrame(list(targets))
    else:
        raise parameter_error(
            "targets", type(targets).__name__, "a DataFrame, list of dicts or CSV path"
        )
    frame.columns = [str(c).strip().lower() for c in frame.columns]
    for col in ("quantity", "value"):
        if col not in frame.columns:
            raise parameter_error("targets", list(frame.columns), f"a `{col}` column")
    if len(frame) == 0:
        raise parameter_error("targets", 0, "at least one target row")
    rows = []
    for i in range(len(frame)):
        q = frame["quantity"].iloc[i]
        q = q.strip().lower() if isinstance(q, str) else q
        if q not in QUANTITIES:
            raise _row_error(i, "quantity", q, f"one of {list(QUANTITIES)}")
        group, needs_load, n_range, _ = QUANTITIES[q]
        value = _cell(frame, i, "value")
        if not math.isfinite(value) or value <= 0:
            raise _row_error(i, "value", value, "finite and > 0 (SI units)")
        low, high, unit = PLAUSIBLE[q]
        if not low <= value <= high:
            raise _row_error(i, "value", value, f"{low:g}..{high:g} {unit} for {q}")
        load = _cell(frame, i, "load")
        if needs_load and (not math.isfinite(load) or load <= 0):
            raise _row_error(i, "load", load, f"finite and > 0 N for {q}")
        low, high, unit = PLAUSIBLE["load"]
        if needs_load and not low <= load <= high:
            raise _row_error(i, "load", load, f"{low:g}..{high:g} {unit}")
        if not needs_load and not math.isnan(load):
            raise _row_error(i, "load", load, f"empty: {q} is a property of the unloaded tire")
        speed = _cell(frame, i, "speed_kmh")
        speed = 0.0 if math.isnan(speed) else speed
        if not math.isfinite(speed) or speed < 0 or speed > SPEED_KMH_MAX:
            raise _row_error(
                i, "speed_kmh", speed, f"0 <= speed_kmh <= {SPEED_KMH_MAX:g} (default 0)"
            )
        if group in ("modal", "geometry") and speed != 0:
            raise _row_error(i, "speed_kmh", speed, f"0 or empty: {q} is at rest")
        n = _cell(frame, i, "n")
        if n_range is not None:
            if not math.isfinite(n) or n != int(n) or not n_range[0] <= n <= n_range[1]:
                raise _row_error(i, "n", n, f"an integer {n_range[0]}..{n_range[1]} for {q}")
        elif not math.isnan(n):
            raise _row_error(i, "n", n, f"empty: {q} has no mode number")
        sd = _cell(frame, i, "sd")
        if not math.isnan(sd) and (not math.isfinite(sd) or sd <= 0):
            raise _row_error(i, "sd", sd, "finite and > 0 (same unit as value; default 1 %)")
        weight = _cell(frame, i, "weight")
        weight = 1.0 if math.isnan(weight) else weight
        if not math.isfinite(weight) or weight < 0:
            raise _row_error(i, "weight", weight, "finite and >= 0 (default 1)")
        rows.append(
            {
                "quantity": q,
                "value": value,
                "load": load,
                "speed_kmh": speed,
                "n": n,
                "sd": sd,
                "weight": weight,
            }
        )
    out = pd.DataFrame(rows)
    extra = [c for c in frame.columns if c not in _COLUMNS]
    for c in extra:
        out[c] = frame[c].to_numpy()
    radii = out.loc[out.quantity == "free_radius", "value"].unique()
    if len(radii) > 1:
        i = int(out.index[out.quantity == "free_radius"][1])
        raise _row_error(i, "value", float(radii[1]), f"equal to the other free_radius {radii[0]}")
    fitted = out[(out.weight > 0) & (out.quantity != "free_radius")]
    if fitted.empty:
        raise parameter_error("targets", len(out), "at least one row with weight > 0")
    return out


def target_label(row: Mapping[str, Any]) -> str:
    """Short name of a target row, e.g. ``deflection@4000N`` or ``frequency n=2``."""
    q = str(row["quantity"])
    label = q
    if math.isfinite(row["load"]):
        label += f"@{row['load']:g}N"
    if row["speed_kmh"]:
        label += f",{row['speed_kmh']:g}km/h"
    if math.isfinite(row["n"]):
        label += f" n={int(row['n'])}"
    return label


# ---------------------------------------------------------------- the model side


class _Model:
    """Model values of the target rows for a tire: one coupled setup per (load, speed)
    of the spindle quantities, one standalone contact per (load, speed) of the ``ring_``
    quantities (+2 for a tangent stiffness), one wave-frequency listing."""

    def __init__(self, targets: pd.DataFrame, drum_radius: float | None) -> None:
        self.rows: list[tuple[str, float, float, int]] = [
            (str(q), float(load), float(v), -1 if math.isnan(n) else int(n))
            for q, load, v, n in zip(
                targets.quantity, targets.load, targets.speed_kmh, targets.n, strict=True
            )
        ]
        self.drum: dict[str, float] = {} if drum_radius is None else {"drum_radius": drum_radius}

        def keys(group: str) -> set[tuple[float, float]]:
            return {(load, v) for q, load, v, _ in self.rows if QUANTITIES[q][0] == group}

        self.coupled = sorted(keys("coupled"))
        self.ring = sorted(keys("ring"))
        self.ring_tangent = {
            (load, v) for q, load, v, _ in self.rows if q == "ring_vertical_stiffness"
        }
        self.n_max = max((n for q, _, _, n in self.rows if q == "frequency"), default=-1)

    def _call(self, fn: Callable[..., Any], *args: Any, **kwargs: Any) -> Any:
        return fn(*args, **kwargs, **self.drum)

    def _ring(self, tire: Tire, load: float, speed_kmh: float, tangent: bool) -> dict[str, float]:
        spin: dict[str, float] = {"speed": speed_kmh * KMH} if speed_kmh else {"omega": 0.0}
        c = self._call(_tirering.solve_contact, tire, load=load, **spin)
        out = {
            k: float(getattr(c, k)) for k in ("deflection", "contact_length", "effective_radius")
        }
        if tangent:
            om = {"omega": float(c.omega)}
            up = self._call(
                _tirering.solve_contact, tire, loaded_radius=c.loaded_radius + _RING_STEP, **om
            )
            down = self._call(
                _tirering.solve_contact, tire, loaded_radius=c.loaded_radius - _RING_STEP, **om
            )
            out["vertical_stiffness"] = (down.fz - up.fz) / (2 * _RING_STEP)
        return out

    def values(self, tire: Tire) -> np.ndarray:
        """Model value of every target row (raises the core's errors)."""
        coupled: dict[tuple[float, float], dict[str, Any]] = {}
        if self.coupled:  # every (load, speed) in one parallel core call
            points = self._call(
                _tirering.static_points,
                tire,
                [load for load, _ in self.coupled],
                [speed * KMH for _, speed in self.coupled],
            )
            for key, s in zip(self.coupled, points, strict=True):
                coupled[key] = {
                    "deflection": tire.R + tire.h0 - float(s.loaded_radius),
                    "vertical_stiffness": float(s.tangent_vertical_stiffness),
                    "contact_length": float(s.contact_length),
                    "effective_radius": float(s.effective_radius),
                    "freqs": np.asarray(s.coupled_frequencies_hz, dtype=float),
                }
        ring = {
            key: self._ring(tire, key[0], key[1], key in self.ring_tangent) for key in self.ring
        }
        freqs = None
        if self.n_max >= 0:
            freqs = _tirering.wave_frequencies(tire, self.n_max, 0.0).rot_fwd / (2 * math.pi)
        out = np.empty(len(self.rows))
        for i, (q, load, speed, n) in enumerate(self.rows):
            if q == "free_radius":
                out[i] = tire.R + tire.h0
            elif q == "frequency":
                assert freqs is not None
                out[i] = freqs[n]
            elif q == "coupled_frequency":
                out[i] = coupled[(load, speed)]["freqs"][n - 1]
            elif q.startswith("ring_"):
                out[i] = ring[(load, speed)][q[5:]]
            else:
                out[i] = coupled[(load, speed)][q]
        if not np.all(np.isfinite(out)):
            raise ConvergenceError("the model gave a non-finite target value")
        return out


# ------------------------------------------------------------- the parameters


@dataclass(frozen=True)
class _Space:
    """Free fields <-> the scaled vector x: ``log`` fields x = ln(p / start) within
    +-ln(BOUND); zero-allowed fields x = p / scale with 0 <= x <= BOUND."""

    start: Tire
    free: tuple[str, ...]
    log: np.ndarray
    scale: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    free_radius: float | None

    @classmethod
    def build(
        cls,
        start: Tire,
        free: Sequence[str],
        free_radius: float | None,
        bounds: Mapping[str, tuple[float, float]] | None = None,
    ) -> _Space:
        """``bounds``: name -> (low, high) values of a field, replacing the default
        [start / BOUND, start * BOUND] (or [0, BOUND start] of a zero-allowed one)."""
        bounds = bounds or {}
        log, scale, lo, hi = [], [], [], []
        for name in free:
            v = float(getattr(start, name))
            if name in bounds and name in ZERO_ALLOWED:
                low, high = bounds[name]
                s = v if v > 0 else 1.0
                if not 0 <= low <= v <= high:
                    raise parameter_error(
                        f"bounds[{name}]", (low, high), f"0 <= low <= {v} <= high"
                    )
                log.append(False)
                scale.append(s)
                lo.append(low / s)
                hi.append(high / s)
            elif name in bounds:
                low, high = bounds[name]
                if not 0 < low <= v <= high:
                    raise parameter_error(f"bounds[{name}]", (low, high), f"0 < low <= {v} <= high")
                log.append(True)
                scale.append(v)
                lo.append(math.log(low / v))
                hi.append(math.log(high / v))
            elif name in ZERO_ALLOWED:
                s = v if v > 0 else 1.0
                log.append(False)
                scale.append(s)
                lo.append(0.0)
                hi.append(BOUND * max(v / s, 1.0))
            else:
                log.append(True)
                scale.append(v)
                lo.append(-math.log(BOUND))
                hi.append(math.log(BOUND))
        return cls(
            start,
            tuple(free),
            np.array(log, dtype=bool),
            np.array(scale),
            np.array(lo),
            np.array(hi),
            free_radius,
        )

    def x0(self) -> np.ndarray:
        return np.where(self.log, 0.0, [getattr(self.start, n) for n in self.free] / self.scale)

    def values(self, x: np.ndarray) -> np.ndarray:
        return np.where(self.log, self.scale * np.exp(x), self.scale * x)

    def tire(self, x: np.ndarray) -> Tire:
        changes = dict(zip(self.free, (float(v) for v in self.values(x)), strict=True))
        if self.free_radius is not None:
            h0 = changes.get("h0", self.start.h0)
            changes["R"] = self.free_radius - h0
        if "b" in changes and "rho" not in changes:  # b moves, rho b h stays
            changes["rho"] = self.start.rho * self.start.b / changes["b"]
        for _ in range(len(self.free) + 1):
            try:
                return self.start.replace(**changes)
            except ParameterError as e:
                # a zero-allowed field fitted to a value too small to be a Tire field
                # (below Tire's MAGNITUDE) is its bound: zero
                name = str(getattr(e, "parameter", ""))
                j = self.free.index(name) if name in self.free else -1
                if j < 0 or self.log[j] or not 0 < changes[name] < 1e-6 * self.scale[j]:
                    raise
                changes[name] = 0.0
        raise AssertionError("unreachable")

    def relative_jacobian(self, jac: np.ndarray, x: np.ndarray) -> np.ndarray:
        """d r / d ln p from d r / d x (columns of linear fields scaled by p / scale;
        a linear field at 0 keeps d r / d(p/scale))."""
        p = self.values(x)
        factor = np.where(self.log, 1.0, np.where(p > 0, x, 1.0))
        return jac * factor


# ------------------------------------------------------------------- the result


@dataclass(frozen=True)
class FitResult:
    """Outcome of :func:`tirering.fit_tire`.

    ``tire`` the fitted tire, ``start`` the start; ``residuals`` the target rows plus
    ``label``, ``model``, ``rel_error`` (relative; for effective_radius relative in
    the drop R + h0 - R_e) and ``scaled`` (residual in units of the row's sd);
    ``identifiability`` one row per free parameter: start, value, rel_se (relative
    standard error from the Jacobian at the optimum and the targets' sd), determined
    (rel_se < 10 %), at_bound, confounded_with (|correlation| > 0.95 or a common
    null direction). ``undetermined`` names free parameters no target determines;
    ``unaffected`` names target rows no free parameter affects. ``converged`` and
    ``message`` come from the least-squares solver; ``evaluations`` counts model
    evaluations (each one coupled setup per load), ``seconds`` the wall time."""

    tire: Tire
    start: Tire
    free: tuple[str, ...]
    residuals: pd.DataFrame
    identifiability: pd.DataFrame
    converged: bool
    message: str
    undetermined: tuple[str, ...]
    unaffected: tuple[str, ...]
    cost: float
    evaluations: int
    seconds: float
    correlation: pd.DataFrame = field(repr=False)

    @property
    def max_rel_error(self) -> float:
        """Largest |rel_error| over the fitted rows (weight > 0)."""
        r = self.residuals
        fitted = r[(r.weight > 0) & (r.quantity != "free_radius")]
        return float(fitted.rel_error.abs().max())

    @property
    def out_of_tolerance(self) -> tuple[str, ...]:
        """Labels of the rows whose |rel_error| exceeds their ``tolerance`` (rows
        without a tolerance are not checked)."""
        r = self.residuals
        if "tolerance" not in r:
            return ()
        checked = r[r.tolerance.notna()]
        return tuple(checked.label[checked.rel_error.abs() > checked.tolerance])

    def tolerance_line(self) -> str:
        """One line: how many rows are out of tolerance, and which."""
        r = self.residuals
        checked = int(r.tolerance.notna().sum()) if "tolerance" in r else 0
        if not checked:
            return "tolerance: no row has one (a `tolerance` column sets it)"
        out = self.out_of_tolerance
        names = f": {', '.join(out)}" if out else ""
        return f"{len(out)} of {checked} rows out of tolerance{names}"

    def report(self) -> str:
        """Text: a first line saying how many rows are out of tolerance, convergence,
        the residual table, the identifiability table, and the undetermined parameters
        and unaffected targets by name."""
        res = self.residuals[
            ["label", "value", "model", "rel_error", "sd", "weight"]
            + (["tolerance", "within_tolerance"] if "tolerance" in self.residuals else [])
        ].copy()
        res["rel_error"] = res.rel_error.map(lambda v: f"{100 * v:+.3f} %")
        ident = self.identifiability.copy()
        ident["rel_se"] = ident.rel_se.map(lambda v: f"{100 * v:.3g} %" if math.isfinite(v) else v)
        lines = [
            self.tolerance_line(),
            f"fit: {'converged' if self.converged else 'NOT converged'} ({self.message}); "
            f"{self.evaluations} model evaluations in {self.seconds:.1f} s; "
            f"max |rel error| {100 * self.max_rel_error:.3f} %",
            "",
            "residuals:",
            res.to_string(index=False, float_format=lambda v: f"{v:.6g}"),
            "",
            "identifiability (relative standard error from the Jacobian and the targets' sd):",
            ident.to_string(index=False, float_format=lambda v: f"{v:.6g}"),
        ]
        if self.undetermined:
            lines += [
                "",
                "NOT determined by these targets (rel. s.e. >= 10 %, value is not "
                "measured): " + ", ".join(self.undetermined),
            ]
        if self.unaffected:
            lines += ["", "targets no free parameter affects: " + ", ".join(self.unaffected)]
        return "\n".join(lines)


# -------------------------------------------------------------------- the fit


class _Problem:
    """Scaled residuals r(x) = sqrt(w) rel_error / rel_sd over the fitted rows, with a
    cache, a penalty for parameter sets the model refuses, and a forward-difference
    Jacobian evaluated in parallel threads (the core releases the GIL)."""

    def __init__(self, targets: pd.DataFrame, space: _Space, model: _Model, bar: Any) -> None:
        self.targets, self.space, self.model, self.bar = targets, space, model, bar
        self.value = targets.value.to_numpy()
        self.is_re = (targets.quantity == "effective_radius").to_numpy()
        self.fitted = ((targets.weight > 0) & (targets.quantity != "free_radius")).to_numpy()
        self.sqrt_w = np.sqrt(targets.weight.to_numpy())
        self.cache: dict[bytes, tuple[np.ndarray, np.ndarray] | None] = {}
        self.evaluations = 0
        self.penalty = 1e3
        self.workers = max(1, min(os.cpu_count() or 1, 4))

    def free_radius(self, tire: Tire) -> float:
        fr = self.space.free_radius
        return fr if fr is not None else tire.R + tire.h0

    def rel_sd(self, tire: Tire) -> np.ndarray:
        """Relative sd per row (the drop's for effective_radius)."""
        sd = self.targets.sd.to_numpy()
        return np.where(np.isnan(sd), DEFAULT_REL_SD, sd / self.denominator(tire))

    def denominator(self, tire: Tire) -> np.ndarray:
        """|value|, or for effective_radius the target's drop R + h0 - R_e (> 0)."""
        return np.where(self.is_re, self.free_radius(tire) - self.value, np.abs(self.value))

    def rel_error(self, tire: Tire, model: np.ndarray) -> np.ndarray:
        diff = np.where(self.is_re, self.value - model, model - self.value)
        return diff / self.denominator(tire)

    def evaluate(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """(model values, rel errors) at x, or None where the model refuses x."""
        key = np.asarray(x, dtype=float).tobytes()
        if key not in self.cache:
            try:
                tire = self.space.tire(x)
                m = self.model.values(tire)
                self.cache[key] = (m, self.rel_error(tire, m))
            except (ParameterError, ConvergenceError):
                self.cache[key] = None
            self.evaluations += 1
            if self.bar is not None:
                self.bar.update(1)
        return self.cache[key]

    def residual(self, x: np.ndarray, rel_sd: np.ndarray) -> np.ndarray:
        e = self.evaluate(x)
        if e is None:
            return np.full(int(self.fitted.sum()), self.penalty)
        return (self.sqrt_w * e[1] / rel_sd)[self.fitted]

    def jacobian(self, x: np.ndarray, rel_sd: np.ndarray, rows: np.ndarray) -> np.ndarray:
        """d(rel_error / rel_sd)/dx on ``rows`` by forward differences (backward at an
        upper bound or where the forward point is refused)."""
        base = self.evaluate(x)
        if base is None:
            raise parameter_error("start", "the start tire", "a tire the model can load")
        steps = []
        for j in range(len(x)):
            h = _FD_STEP * (1.0 if self.space.log[j] else max(1.0, abs(x[j])))
            steps.append(-h if x[j] + h > self.space.upper[j] else h)
        points = []
        for j, h in enumerate(steps):
            xp = np.array(x, dtype=float)
            xp[j] += h
            points.append(xp)
        self._prefetch(points)
        cols = []
        for j, h in enumerate(steps):
            e = self.evaluate(points[j])
            if e is None:
                xp = np.array(x, dtype=float)
                xp[j] -= h
                e = self.evaluate(xp)
                h = -h
            if e is None:
                cols.append(np.zeros(len(rows)))
            else:
                cols.append(((e[1] - base[1]) / rel_sd / h)[rows])
        return np.column_stack(cols)

    def _prefetch(self, points: list[np.ndarray]) -> None:
        todo = [p for p in points if p.tobytes() not in self.cache]
        if self.workers > 1 and len(todo) > 1:
            with ThreadPoolExecutor(self.workers) as pool:
                list(pool.map(self.evaluate, todo))


def _least_squares(
    problem: _Problem,
    x0: np.ndarray,
    rel_sd: np.ndarray,
    broyden: bool,
) -> Any:
    """``scipy.optimize.least_squares`` (trf, bounds) on the scaled residuals. With
    ``broyden`` the Jacobian is a forward difference every ``REFRESH`` iterations and a
    Broyden rank-1 update in between (one model evaluation per iteration instead of
    1 + free); the caller polishes with ``broyden=False``."""
    fitted = problem.fitted
    w = problem.sqrt_w[fitted]
    state: dict[str, Any] = {"x": None, "f": None, "J": None, "age": 0}

    def fd(x: np.ndarray) -> np.ndarray:
        return w[:, None] * problem.jacobian(x, rel_sd, fitted)

    def jac(x: np.ndarray) -> np.ndarray:
        f = problem.residual(x, rel_sd)
        J = state["J"]
        if not broyden or J is None or state["age"] >= REFRESH:
            J, state["age"] = fd(x), 0
        else:
            step = x - state["x"]
            ss = float(step @ step)
            if ss > 0:
                J = J + np.outer(f - state["f"] - J @ step, step) / ss
            state["age"] += 1
        state.update(x=np.array(x), f=f, J=J)
        return J

    def met(intermediate_result: Any) -> None:
        if np.max(np.abs(intermediate_result.fun)) < MET:
            raise StopIteration

    return least_squares(
        lambda x: problem.residual(x, rel_sd),
        x0,
        jac=jac,
        bounds=(problem.space.lower, problem.space.upper),
        method="trf",
        x_scale=1.0,
        ftol=1e-10,
        xtol=1e-9,
        gtol=1e-10,
        max_nfev=40,
        callback=met,
    )


#: Start candidates screened before the local fit: multipliers on (EI, k_v, k_tread_n)
#: where free, each followed by the common stiffness factor of :func:`_prescale`. The
#: ring's static response has several local optima (stiff bending on a soft foundation,
#: or the reverse); the local fit starts from the best candidate.
SCREEN = ((1.0, 1.0, 1.0), (10.0, 0.01, 0.5), (30.0, 0.01, 0.5), (0.3, 1.0, 1.0), (3.0, 0.1, 1.0))


def _screen(problem: _Problem, rel_sd: np.ndarray) -> np.ndarray:
    """The best of the :data:`SCREEN` candidates (after :func:`_prescale` each) by cost;
    with fewer than three free stiffness fields only the start itself."""
    space = problem.space
    x0 = space.x0()
    names = ("EI", "k_v", "k_tread_n")
    idx = {n: space.free.index(n) for n in names if n in space.free}
    n_stiff = sum(n in _STIFFNESS for n in space.free)
    candidates = SCREEN if len(idx) >= 2 and n_stiff >= 3 else SCREEN[:1]
    best, best_cost = x0, math.inf
    for mult in candidates:
        x = np.array(x0, dtype=float)
        for name, m in zip(names, mult, strict=True):
            if name in idx:
                j = idx[name]
                x[j] = x[j] + math.log(m) if space.log[j] else x[j] * m
        x = _prescale(problem, np.clip(x, space.lower, space.upper), rel_sd)
        r = problem.residual(x, rel_sd)
        cost = float(r @ r)
        if cost < best_cost:
            best, best_cost = x, cost
    return best


def _prescale(problem: _Problem, x0: np.ndarray, rel_sd: np.ndarray) -> np.ndarray:
    """One common factor exp(s) on the free stiffness fields first: up to three
    Gauss-Newton steps on s (two model evaluations each), so that a start of another
    size or build is near the optimum before the full fit."""
    idx = [j for j, n in enumerate(problem.space.free) if n in _STIFFNESS]
    if len(idx) < 2:
        return x0
    space = problem.space
    limit = math.log(BOUND) / 2

    def point(s: float) -> np.ndarray:
        x = np.array(x0, dtype=float)
        for j in idx:
            x[j] = x0[j] + s if space.log[j] else x0[j] * math.exp(s)
        return np.clip(x, space.lower, space.upper)

    s, r = 0.0, problem.residual(point(0.0), rel_sd)
    h = 0.02
    for _ in range(3):
        g = (problem.residual(point(s + h), rel_sd) - r) / h
        if not np.all(np.isfinite(g)) or float(g @ g) == 0:
            break
        trial = float(np.clip(s - float(g @ r) / float(g @ g), -limit, limit))
        r_trial = problem.residual(point(trial), rel_sd)
        if float(r_trial @ r_trial) >= float(r @ r):
            break
        done = abs(trial - s) < 0.01
        s, r = trial, r_trial
        if done:
            break
    return point(s)


def _identifiability(
    space: _Space, x: np.ndarray, jac_rel: np.ndarray, labels: list[str]
) -> tuple[pd.DataFrame, pd.DataFrame, tuple[str, ...]]:
    """Relative standard errors, correlations and unaffected targets from
    J = d(rel_error/rel_sd)/d ln p over the rows with weight > 0."""
    free = list(space.free)
    k = len(free)
    row_norm = np.abs(jac_rel).max(axis=1) if k else np.zeros(len(labels))
    unaffected = tuple(lab for lab, v in zip(labels, row_norm, strict=True) if v < 1e-6)
    u, s, vt = np.linalg.svd(jac_rel, full_matrices=True) if k else (None, np.zeros(0), None)
    s_full = np.zeros(k)
    s_full[: len(s)] = s
    smax = s_full.max() if k else 0.0
    null = s_full <= 1e-9 * smax if smax > 0 else np.ones(k, dtype=bool)
    cov = np.zeros((k, k))
    in_null = np.zeros(k, dtype=bool)
    groups: list[set[int]] = []
    if k:
        assert vt is not None
        v = vt.T
        for m in range(k):
            if null[m]:
                members = {j for j in range(k) if abs(v[j, m]) > 1e-3}
                in_null[list(members)] = True
                if len(members) > 1:
                    groups.append(members)
            else:
                cov += np.outer(v[:, m], v[:, m]) / s_full[m] ** 2
    se = np.where(in_null, np.inf, np.sqrt(np.maximum(np.diag(cov), 0.0)))
    values = space.values(x)
    rel_se = np.array(
        [
            se[j] if space.log[j] or values[j] > 0 else math.inf
            for j in range(k)  # log fields: s.e. of ln p is the relative s.e.
        ]
    )
    with np.errstate(invalid="ignore", divide="ignore"):
        d = np.sqrt(np.diag(cov))
        corr = cov / np.outer(d, d)
    corr[~np.isfinite(corr)] = np.nan
    at_bound = (x <= space.lower + 1e-9) | (x >= space.upper - 1e-9)
    rows = []
    for j, name in enumerate(free):
        partners = {
            free[m]
            for m in range(k)
            if m != j and not np.isnan(corr[j, m]) and abs(corr[j, m]) > CONFOUNDED
        }
        for g in groups:
            if j in g:
                partners |= {free[m] for m in g if m != j}
        rows.append(
            {
                "parameter": name,
                "start": float(getattr(space.start, name)),
                "value": float(values[j]),
                "rel_se": float(rel_se[j]),
                "determined": bool(rel_se[j] < DETERMINED),
                "at_bound": bool(at_bound[j]),
                "confounded_with": ", ".join(sorted(partners)),
            }
        )
    columns = ["parameter", "start", "value", "rel_se", "determined", "at_bound", "confounded_with"]
    table = pd.DataFrame(rows, columns=columns)
    return table, pd.DataFrame(corr, index=free, columns=free), unaffected


def run_fit(
    targets: Any,
    start: Tire,
    free: Iterable[str] | None = None,
    weights: Mapping[str, float] | None = None,
    drum_radius: float | None = None,
    progress: bool | None = False,
    bounds: Mapping[str, tuple[float, float]] | None = None,
) -> FitResult:
    """The fit of :func:`tirering.fit_tire` from an explicit start tire; ``bounds``
    replaces the default range of some > 0 free fields (name -> (low, high))."""
    t0 = time.perf_counter()
    table = read_targets(targets)
    if weights is not None:
        if not isinstance(weights, Mapping):
            raise parameter_error("weights", weights, "a mapping quantity -> weight >= 0")
        for q, w in weights.items():
            if q not in QUANTITIES:
                raise parameter_error("weights", q, f"keys from {list(QUANTITIES)}")
            w = require_real(f"weights[{q}]", w, "finite and >= 0", lambda v: v >= 0)
            table.loc[table.quantity == q, "weight"] *= w
        if not ((table.weight > 0) & (table.quantity != "free_radius")).any():
            raise parameter_error("weights", dict(weights), "leaving a target with weight > 0")
    if drum_radius is not None:
        drum_radius = require_real("drum_radius", drum_radius, "None or > 0 m", lambda v: v > 0)
    if isinstance(free, str):
        free = (free,)
    free = DEFAULT_FREE if free is None else tuple(free)
    fields = [f.name for f in dataclasses.fields(start) if f.name not in ("name", "metadata")]
    for name in free:
        if name not in fields:
            raise parameter_error("free", name, f"Tire fields from {fields}")
    if len(set(free)) != len(free):
        raise parameter_error("free", list(free), "each field once")
    radii = table.loc[table.quantity == "free_radius", "value"]
    free_radius = float(radii.iloc[0]) if len(radii) else None
    if free_radius is not None and "R" in free:
        raise parameter_error("free", "R", "not free with a free_radius target (R = value - h0)")
    space = _Space.build(start, free, free_radius, bounds)
    fr = free_radius if free_radius is not None else start.R + start.h0
    for i in np.flatnonzero((table.quantity == "effective_radius").to_numpy()):
        if table.value.iloc[i] >= fr:
            raise _row_error(int(i), "value", table.value.iloc[i], f"< the free radius {fr:g} m")
    try:
        first = space.tire(space.x0())
    except ParameterError as e:
        raise parameter_error(
            "start", start.name, f"a valid start tire with R = free_radius - h0 ({e})"
        ) from None
    model = _Model(table, drum_radius)
    disable = None if progress is None else not progress
    with tqdm(desc="fit", unit="eval", delay=1.0, disable=disable, leave=False) as bar:
        problem = _Problem(table, space, model, bar)
        if problem.evaluate(space.x0()) is None:
            try:
                model.values(first)
            except (ParameterError, ConvergenceError) as e:
                raise parameter_error(
                    "start", start.name, f"a start tire the model can load at every target ({e})"
                ) from None
        rel_sd = problem.rel_sd(first)
        if free:
            x_start = _screen(problem, rel_sd)
            broyden = len(free) > 2
            sol = _least_squares(problem, x_start, rel_sd, broyden=broyden)
            if broyden and sol.status != -2:  # polish with finite differences only
                sol = _least_squares(problem, sol.x, rel_sd, broyden=False)
            x, converged, message = sol.x, bool(sol.success), str(sol.message)
            if sol.status == -2:  # stopped by `met`
                converged, message = True, f"every target met to {MET:g} sd"
            if problem.evaluate(x) is None:
                raise ConvergenceError("the fit ended at a tire the model refuses")
        else:
            x, converged, message = space.x0(), True, "no free parameters"
        tire = space.tire(x)
        rel_sd = problem.rel_sd(tire)
        fitted = problem.fitted
        jac = problem.jacobian(x, rel_sd, fitted) if free else np.zeros((int(fitted.sum()), 0))
    ev = problem.evaluate(x)
    assert ev is not None
    model_values, rel = ev
    res = table.copy()
    res.insert(0, "label", [target_label(r) for r in table.to_dict("records")])  # type: ignore[arg-type]
    res["sd"] = res.sd.fillna(pd.Series(rel_sd * problem.denominator(tire), index=res.index))
    res["model"] = model_values
    res["rel_error"] = rel
    res["scaled"] = rel / rel_sd
    if "tolerance" in res:
        res["within_tolerance"] = res.rel_error.abs() <= res.tolerance
    labels = list(res.label[fitted])
    ident, corr, unaffected = _identifiability(space, x, space.relative_jacobian(jac, x), labels)
    undetermined = tuple(ident.parameter[~ident.determined])
    cost = float(np.sum(problem.residual(x, rel_sd) ** 2) / 2)
    return FitResult(
        tire=tire,
        start=start,
        free=tuple(free),
        residuals=res,
        identifiability=ident,
        converged=converged,
        message=message,
        undetermined=undetermined,
        unaffected=unaffected,
        cost=cost,
        evaluations=problem.evaluations,
        seconds=time.perf_counter() - t0,
        correlation=corr,
    )


#: Free fields of a ``.tir`` fit: the default ones, the belt width b and the tread
#: softening (SPEC §11; docs/model.md "Tread softening").
TIR_FREE = (*DEFAULT_FREE, "b", "tread_softening")
#: Start and upper bound of the tread softening s of a ``.tir`` fit.
TIR_SOFTENING_START = 1.0
TIR_SOFTENING_MAX = 5.0


def tir_start(path: str | Path, base: Tire) -> Tire:
    """Start of a ``.tir`` fit: ``base``'s flexible ring scaled to the file's size —
    belt width b = 0.75 WIDTH (:data:`tirering.tir.WIDTH_RANGE`; the stiffnesses per
    unit length scaled with it), p0 = NOMPRES, R + h0 = UNLOADED_RADIUS with h0 scaled
    with the radius, tread softening :data:`TIR_SOFTENING_START` — and the file's
    rigid ring, with R_c = RIM_RADIUS where the file gives it. A file lacking a key the
    fit needs is refused naming every missing key (:func:`tirering.tir.require_keys`)."""
    sections = read_tir(path)
    require_keys(sections, fit=True)
    params, meta = rigid_ring_from_tir(path)
    r0 = tir_value(sections, "UNLOADED_RADIUS", "DIMENSION")
    width = tir_value(sections, "WIDTH", "DIMENSION")
    p0 = tir_value(sections, "NOMPRES", "OPERATING_CONDITIONS")
    for key, v in (("UNLOADED_RADIUS", r0), ("WIDTH", width), ("NOMPRES", p0)):
        if not isinstance(v, float) or not math.isfinite(v) or v <= 0:
            raise parameter_error(key, v, "present in the .tir file and > 0")
    assert isinstance(r0, float) and isinstance(width, float) and isinstance(p0, float)
    rim = tir_value(sections, "RIM_RADIUS", "DIMENSION")
    if isinstance(rim, float) and math.isfinite(rim):
        if not 0 < rim < r0:
            raise parameter_error("RIM_RADIUS", rim, f"0 < RIM_RADIUS < UNLOADED_RADIUS = {r0}")
        params["R_c"] = rim
    b = WIDTH_RANGE[1] * width
    w = b / base.b
    h0 = base.h0 * r0 / (base.R + base.h0)
    changes = {k: getattr(base, k) * w for k in _STIFFNESS}
    return dataclasses.replace(
        base,
        b=b,
        p0=p0,
        R=r0 - h0,
        h0=h0,
        tread_softening=TIR_SOFTENING_START,
        name=f"{Path(path).name} (ring fitted from {base.name})",
        metadata=meta,
        **changes,
        **params,
    )


#: Fitted ``.tir`` tires by (path, modification time, size, base): a study that names a
#: ``.tir`` tire fits it once. Bounded (oldest dropped first).
_TIR_CACHE: OrderedDict[tuple[str, int, int, Any], FitResult] = OrderedDict()
TIR_CACHE_SIZE = 16


def _fit_tir(path: str, base: Tire, progress: bool | None) -> FitResult:
    start = tir_start(path, base)
    width = float(tir_value(read_tir(path), "WIDTH", "DIMENSION"))
    low, _, high = WIDTH_RANGE
    bounds = {"b": (low * width, high * width), "tread_softening": (0.0, TIR_SOFTENING_MAX)}
    result = run_fit(mf61_targets(path), start, TIR_FREE, progress=progress, bounds=bounds)
    r = result.residuals
    summary: dict[str, Any] = {
        "converged": result.converged,
        "free": ", ".join(result.free),
        "undetermined": ", ".join(result.undetermined),
        "max_rel_error": result.max_rel_error,
        "within_tolerance": not result.out_of_tolerance,
    }
    summary["rel_error"] = {lab: float(v) for lab, v in zip(r.label, r.rel_error, strict=True)}
    meta = {**dict(start.metadata), "fit": summary}
    return dataclasses.replace(result, tire=dataclasses.replace(result.tire, metadata=meta))


def fit_tir(path: str | Path, base: Tire, progress: bool | None = False) -> FitResult:
    """Fit the flexible ring of ``base`` (scaled by :func:`tir_start`) to the MF 6.1
    characteristics of a ``.tir`` file (:func:`tirering.tir.mf61_targets`). Deterministic
    and cached per (path, modification time, size, base): a study naming a ``.tir`` tire
    fits it once. The fitted tire's ``metadata["fit"]`` summarises the fit."""
    p = Path(path).resolve()
    if not p.is_file():  # a folder or a missing file: the path is at fault, not the fit
        raise parameter_error("path", str(path), "an existing .tir file (not a folder)")
    st = p.stat()
    key = (str(p), st.st_mtime_ns, st.st_size, base)
    if key in _TIR_CACHE:
        _TIR_CACHE.move_to_end(key)
        return _TIR_CACHE[key]
    result = _fit_tir(str(p), base, progress)
    _TIR_CACHE[key] = result
    while len(_TIR_CACHE) > TIR_CACHE_SIZE:
        _TIR_CACHE.popitem(last=False)
    return result
