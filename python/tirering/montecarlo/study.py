"""Study schema: the distributions of a Monte-Carlo study, validated from TOML or a dict.

Distributions (TOML or dict): a number (constant); ``{dist = "normal", mean, sd}``;
``{dist = "uniform", low, high}``; ``{dist = "rayleigh", scale}``;
``{dist = "lognormal", mu, sigma}``; or the string ``"uniform_angle"`` (0 to 2 pi).
The top-level fields are listed once, in :data:`STUDY_FIELDS`.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..casefile import read_toml
from ..errors import parameter_error, require_int, require_real
from ..machine import check_direction, check_drum_radius, min_drum_radius
from ..nonuniformity import Runout
from ..tire import Tire
from ..units import UNBALANCE_MASS_MAX, length_hint

OUTPUT_KINDS = ("fz", "fx")

#: The top-level fields of a study (TOML or dict), each with what it holds. A new field
#: is added here and read in :meth:`Study.from_dict`.
STUDY_FIELDS: dict[str, str] = {
    "speeds_kmh": "list of speeds (km/h)",
    "load": "vertical load (N), default 4000",
    "drum_radius": "radius of the drum road wheel (m), e.g. 0.4267 (854 mm); absent: flat road",
    "direction": "direction of rotation, 'forward' (default) or 'reverse' (SPEC §10)",
    "outputs": "table: harmonics = highest order reported (1..20, default 10)",
    "unbalance": "table: mass (kg), angle (rad), counterbalance (bool)",
    "runout": "list of {order, amplitude (m), angle (rad)} tread run-out harmonics",
    "rim_runout": "list of {order, amplitude (m), angle (rad)} rim run-out harmonics",
    "mounting_angle": "rim angle at tire theta = 0 (rad)",
    "stiffness_variation": "list of {order, amplitude (-), angle (rad)} tread-stiffness harmonics",
    "limits": "table: output column = limit (N) for exceedance",
    "tire": "'paper', a Tire TOML / MF-Tyre .tir path or a table of Tire fields",
    "tire_scatter": "table: Tire field = distribution of its relative deviation",
}


def _dist(name: str, spec: Any) -> tuple[str, float, float]:
    """Canonical (kind, a, b) of a distribution spec; ParameterError names the field."""
    if isinstance(spec, bool):
        raise parameter_error(name, spec, "a number, 'uniform_angle' or a {dist = ...} table")
    if isinstance(spec, int | float):
        if not math.isfinite(spec):
            raise parameter_error(name, spec, "finite")
        return ("constant", float(spec), 0.0)
    if spec == "uniform_angle":
        return ("uniform", 0.0, 2 * math.pi)
    if not isinstance(spec, Mapping) or "dist" not in spec:
        raise parameter_error(name, spec, "a number, 'uniform_angle' or a {dist = ...} table")
    kinds = {
        "normal": ("mean", "sd"),
        "uniform": ("low", "high"),
        "rayleigh": ("scale",),
        "lognormal": ("mu", "sigma"),
        "constant": ("value",),
    }
    kind = spec["dist"]
    if kind not in kinds:
        raise parameter_error(f"{name}.dist", kind, f"one of {sorted(kinds)}")
    keys = kinds[kind]
    extra = set(spec) - {"dist", *keys}
    if extra:
        raise parameter_error(f"{name}.{sorted(extra)[0]}", "...", f"only {keys} for {kind}")
    vals = []
    for k in keys:
        vals.append(require_real(f"{name}.{k}", spec.get(k), "a finite number"))
    if kind in ("normal",) and vals[1] < 0:
        raise parameter_error(f"{name}.sd", vals[1], ">= 0")
    if kind == "lognormal" and vals[1] < 0:
        raise parameter_error(f"{name}.sigma", vals[1], ">= 0")
    if kind == "rayleigh" and vals[0] < 0:
        raise parameter_error(f"{name}.scale", vals[0], ">= 0")
    if kind == "uniform" and not vals[1] > vals[0]:
        raise parameter_error(f"{name}.high", vals[1], f"> low = {vals[0]}")
    if kind == "constant":
        return ("constant", vals[0], 0.0)
    return (kind, vals[0], vals[1] if len(vals) > 1 else 0.0)


def _typical(d: tuple[str, float, float]) -> float:
    """The magnitude a distribution stands for, to tell a unit mistake (SPEC §8) from
    a sampled tail: a constant's value, a uniform's larger end, a normal's |mean|, a
    Rayleigh scale, a lognormal's median. Tails beyond a bound fail per sample."""
    kind, a, b = d
    if kind == "uniform":
        return max(abs(a), abs(b))
    if kind == "lognormal":
        return math.exp(a) if a < 700 else math.inf
    if kind == "normal":
        return abs(a) + b
    return abs(a)


def _check_magnitude(
    name: str, d: tuple[str, float, float], top: float, allowed: str, hint: str
) -> None:
    """Refuse a distribution whose typical magnitude is at or above ``top``."""
    v = _typical(d)
    if v >= top:
        raise parameter_error(name, v, f"{allowed} ({hint})" if hint else allowed)


def _check_angle(name: str, d: tuple[str, float, float]) -> None:
    """An angle (rad) whose typical magnitude exceeds 2 pi looks like degrees (SPEC §8)."""
    v = _typical(d)
    if v > 2 * math.pi:
        raise parameter_error(
            name, v, f"|angle| <= 2 pi rad ({v:g} looks like degrees: {math.radians(v):.6g} rad)"
        )


def _harmonics(name: str, items: Any, n_harmonics: int) -> list[tuple[int, tuple, tuple]]:
    if items is None:
        return []
    if not isinstance(items, Sequence) or isinstance(items, str):
        raise parameter_error(name, items, "a list of {order, amplitude, angle} tables")
    out = []
    for i, h in enumerate(items):
        where = f"{name}[{i}]"
        if not isinstance(h, Mapping):
            raise parameter_error(where, h, "a table with order, amplitude, angle")
        extra = set(h) - {"order", "amplitude", "angle"}
        if extra:
            raise parameter_error(f"{where}.{sorted(extra)[0]}", "...", "order, amplitude, angle")
        order = require_int(
            f"{where}.order",
            h.get("order"),
            f"an integer 1..{n_harmonics}",
            lambda v: 1 <= v <= n_harmonics,
        )
        if "amplitude" not in h:
            raise parameter_error(f"{where}.amplitude", None, "present")
        out.append(
            (
                order,
                _dist(f"{where}.amplitude", h["amplitude"]),
                _dist(f"{where}.angle", h.get("angle", "uniform_angle")),
            )
        )
    return out


@dataclass(frozen=True)
class Study:
    """A validated study. Build with :meth:`from_dict` or :meth:`from_toml`."""

    speeds_kmh: tuple[float, ...]
    load: float
    n_harmonics: int
    unbalance_mass: tuple
    unbalance_angle: tuple
    counterbalance: bool
    mounting_angle: tuple
    runout: tuple
    rim_runout: tuple
    stiffness_variation: tuple
    limits: Mapping[str, float] = field(default_factory=dict)
    tire_scatter: tuple = ()
    tire: Tire = field(default_factory=Tire.paper_205_55r16)
    source: Mapping[str, Any] = field(default_factory=dict, compare=False, repr=False)
    drum_radius: float | None = None
    direction: str = "forward"

    @classmethod
    def from_dict(cls, d: Mapping[str, Any], *, base_dir: Path | None = None) -> Study:
        """Validate a study dict (the TOML layout); a bad field is a ParameterError
        naming it."""
        for key in d:
            if key not in STUDY_FIELDS:
                raise parameter_error(key, "...", f"one of {sorted(STUDY_FIELDS)}")
        scatter = d.get("tire_scatter", {})
        if not isinstance(scatter, Mapping):
            raise parameter_error("tire_scatter", scatter, "a table of field = relative deviation")
        from ..tire import FIELD_DOCS

        for name in scatter:
            if name not in FIELD_DOCS:
                raise parameter_error(f"tire_scatter.{name}", "...", f"one of {list(FIELD_DOCS)}")
        speeds = d.get("speeds_kmh")
        if not isinstance(speeds, Sequence) or isinstance(speeds, str) or not speeds:
            raise parameter_error("speeds_kmh", speeds, "a non-empty list of speeds (km/h)")
        sp = [
            require_real(f"speeds_kmh[{i}]", v, "0 < speed <= 400 km/h", lambda v: 0 < v <= 400)
            for i, v in enumerate(speeds)
        ]
        load = require_real("load", d.get("load", 4000.0), "finite and > 0 N", lambda v: v > 0)
        outputs = d.get("outputs", {})
        if not isinstance(outputs, Mapping):
            raise parameter_error("outputs", outputs, "a table")
        if set(outputs) - {"harmonics"}:
            raise parameter_error(
                f"outputs.{sorted(set(outputs) - {'harmonics'})[0]}", "...", "only harmonics"
            )
        nh = require_int(
            "outputs.harmonics",
            outputs.get("harmonics", 10),
            "an integer 1..20",
            lambda v: 1 <= v <= 20,
        )
        unb = d.get("unbalance", {})
        if not isinstance(unb, Mapping):
            raise parameter_error("unbalance", unb, "a table with mass, angle, counterbalance")
        extra = set(unb) - {"mass", "angle", "counterbalance"}
        if extra:
            raise parameter_error(
                f"unbalance.{sorted(extra)[0]}", "...", "mass, angle, counterbalance"
            )
        mass = _dist("unbalance.mass", unb.get("mass", 0.0))
        if mass[0] == "constant" and mass[1] < 0:
            raise parameter_error("unbalance.mass", mass[1], ">= 0 kg")
        cb = unb.get("counterbalance", False)
        if not isinstance(cb, bool):
            raise parameter_error("unbalance.counterbalance", cb, "true or false")
        limits = d.get("limits", {})
        if not isinstance(limits, Mapping):
            raise parameter_error("limits", limits, "a table of output = limit (N)")
        for k, v in limits.items():
            if isinstance(v, bool) or not isinstance(v, int | float) or not v > 0:
                raise parameter_error(f"limits.{k}", v, "a positive limit in N")
        tire_spec = d.get("tire", "paper")
        if tire_spec == "paper":
            tire = Tire.paper_205_55r16()
        elif isinstance(tire_spec, str):
            path = Path(tire_spec)
            if base_dir is not None and not path.is_absolute():
                path = base_dir / path
            tire = Tire.from_file(path)
        elif isinstance(tire_spec, Mapping):
            tire = Tire.from_dict(tire_spec)
        else:
            raise parameter_error("tire", tire_spec, "'paper', a .toml/.tir path or a table")
        study = cls(
            speeds_kmh=tuple(sp),
            load=load,
            n_harmonics=nh,
            unbalance_mass=mass,
            unbalance_angle=_dist("unbalance.angle", unb.get("angle", "uniform_angle")),
            counterbalance=cb,
            mounting_angle=_dist("mounting_angle", d.get("mounting_angle", 0.0)),
            runout=tuple(_harmonics("runout", d.get("runout"), nh)),
            rim_runout=tuple(_harmonics("rim_runout", d.get("rim_runout"), nh)),
            stiffness_variation=tuple(
                _harmonics("stiffness_variation", d.get("stiffness_variation"), nh)
            ),
            limits=dict(limits),
            tire_scatter=tuple((k, _dist(f"tire_scatter.{k}", v)) for k, v in scatter.items()),
            tire=tire,
            source=dict(d),
            drum_radius=check_drum_radius(d.get("drum_radius")),
            direction=check_direction(d.get("direction", "forward")),
        )
        for name in study.limits:
            if name not in study.output_columns():
                raise parameter_error(f"limits.{name}", "...", f"one of {study.output_columns()}")
        study._check_magnitudes()
        return study

    def _check_magnitudes(self) -> None:
        """SPEC §8's magnitude rules, on each distribution's typical value: a run-out
        below the tread thickness (and below 0.05 m: a larger one looks like mm), an
        unbalance mass of at most 1 kg, angles within 2 pi rad, a stiffness-variation
        harmonic below 1. Samples drawn beyond a bound fail one by one."""
        _check_magnitude(
            "unbalance.mass",
            self.unbalance_mass,
            math.nextafter(UNBALANCE_MASS_MAX, math.inf),
            f"<= {UNBALANCE_MASS_MAX:g} kg",
            "grams? give kg: 15 g is 0.015",
        )
        _check_angle("unbalance.angle", self.unbalance_angle)
        if self.drum_radius is not None:
            low = min_drum_radius(self.tire)
            if self.drum_radius < low:
                raise parameter_error(
                    "drum_radius", self.drum_radius, f">= {low:.4g} m for this tire (or absent)"
                )
        for name, dev in self.tire_scatter:
            _check_magnitude(
                f"tire_scatter.{name}",
                dev,
                1.0,
                "a relative deviation of typical size < 1 (0.05 is 5 %)",
                "",
            )
        _check_angle("mounting_angle", self.mounting_angle)
        top = min(self.tire.h0, Runout._max_deviation or math.inf)
        for group in ("runout", "rim_runout"):
            for i, (_, amp, ang) in enumerate(getattr(self, group)):
                where = f"{group}[{i}]"
                _check_magnitude(
                    f"{where}.amplitude",
                    amp,
                    top,
                    f"< {top:g} m (the tread thickness h0 = {self.tire.h0:g} m)",
                    length_hint(_typical(amp)) if _typical(amp) >= 1e-3 else "",
                )
                _check_angle(f"{where}.angle", ang)
        for i, (_, amp, ang) in enumerate(self.stiffness_variation):
            where = f"stiffness_variation[{i}]"
            _check_magnitude(
                f"{where}.amplitude",
                amp,
                1.0,
                "< 1 (a fraction: 0.05 is 5 %; 1 + e(theta) > 0 everywhere)",
                "",
            )
            _check_angle(f"{where}.angle", ang)

    @classmethod
    def from_toml(cls, path: str | Path) -> Study:
        """Read and validate a study TOML file."""
        p = Path(path)
        data = read_toml(p, "study")
        return cls.from_dict(data, base_dir=p.parent)

    def core(self) -> dict[str, Any]:
        """The dict of distribution tuples the core reads."""
        return {
            "unbalance_mass": self.unbalance_mass,
            "unbalance_angle": self.unbalance_angle,
            "counterbalance": self.counterbalance,
            "mounting_angle": self.mounting_angle,
            "runout": list(self.runout),
            "rim_runout": list(self.rim_runout),
            "stiffness_variation": list(self.stiffness_variation),
            "tire_scatter": list(self.tire_scatter),
        }

    def output_columns(self) -> list[str]:
        """Output columns: ``{fz,fx}_h{k}_pp`` (harmonic peak-to-peak) and ``{fz,fx}_pp``
        (overall peak-to-peak over a revolution), all in N."""
        cols = []
        for s in OUTPUT_KINDS:
            cols += [f"{s}_h{k}_pp" for k in range(1, self.n_harmonics + 1)]
            cols.append(f"{s}_pp")
        return cols

    def fingerprint(self, seed: int, n: int, chunk_size: int) -> str:
        """A hash of everything that decides the rows of a run (the study, the tire, the
        machine, ``seed``, ``n`` and ``chunk_size``): a dataset resumes only the same run."""
        blob = json.dumps(
            [
                self.core(),
                self.speeds_kmh,
                self.load,
                self.n_harmonics,
                self.tire.to_dict(),
                self.drum_radius,
                self.direction,
                seed,
                n,
                chunk_size,
            ],
            sort_keys=True,
            default=str,
        )
        return hashlib.sha256(blob.encode()).hexdigest()
