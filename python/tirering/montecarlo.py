"""Monte-Carlo non-uniformity studies over production populations.

A study gives distributions for the unbalance, the tread and rim run-out harmonics,
the mounting angle and the tread-stiffness variation, and the speeds and outputs.
Samples are evaluated by the linearised frequency-domain model of the coupled tire
(``linear`` in the core; validated against time stepping in ``docs/montecarlo.md``),
in Rust batches with rayon, the GIL released. Sample i always draws from its own random
stream seeded by (seed, i): results are identical for any thread count, chunk size or
backend. With ``out=`` every chunk is written to Parquet as it completes, and a study
started again continues from the chunks on disk.

Tire-parameter scatter (``[tire_scatter]``, e.g. ``k_u = {dist = "normal", mean = 0,
sd = 0.05}``) multiplies a Tire field by 1 + draw per sample; each sample then needs its
own coupled setup and linear model per speed (about 0.1–0.3 s), so such studies run at
a few samples per second per core instead of tens of thousands.

Distributions (TOML or dict): a number (constant); ``{dist = "normal", mean, sd}``;
``{dist = "uniform", low, high}``; ``{dist = "rayleigh", scale}``;
``{dist = "lognormal", mu, sigma}``; or the string ``"uniform_angle"`` (0 to 2 pi).
"""

from __future__ import annotations

import hashlib
import json
import math
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from tqdm import tqdm

from . import _tirering
from .errors import parameter_error, require_int, require_real
from .tire import Tire

KMH = 1.0 / 3.6
OUTPUT_KINDS = ("fz", "fx")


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

    @classmethod
    def from_dict(cls, d: Mapping[str, Any], *, base_dir: Path | None = None) -> Study:
        """Validate a study dict (the TOML layout); a bad field is a ParameterError
        naming it."""
        known = {
            "speeds_kmh",
            "load",
            "outputs",
            "unbalance",
            "runout",
            "rim_runout",
            "mounting_angle",
            "stiffness_variation",
            "limits",
            "tire",
            "tire_scatter",
        }
        for key in d:
            if key not in known:
                raise parameter_error(key, "...", f"one of {sorted(known)}")
        scatter = d.get("tire_scatter", {})
        if not isinstance(scatter, Mapping):
            raise parameter_error("tire_scatter", scatter, "a table of field = relative deviation")
        from .tire import FIELD_DOCS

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
            tire = Tire.from_tir(path) if path.suffix == ".tir" else Tire.from_toml(path)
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
        )
        for name in study.limits:
            if name not in study.output_columns():
                raise parameter_error(f"limits.{name}", "...", f"one of {study.output_columns()}")
        return study

    @classmethod
    def from_toml(cls, path: str | Path) -> Study:
        """Read and validate a study TOML file."""
        p = Path(path)
        try:
            data = tomllib.loads(p.read_text())
        except tomllib.TOMLDecodeError as e:
            raise parameter_error("study", str(p), f"valid TOML ({e})") from None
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
        blob = json.dumps(
            [
                self.core(),
                self.speeds_kmh,
                self.load,
                self.n_harmonics,
                self.tire.to_dict(),
                seed,
                n,
                chunk_size,
            ],
            sort_keys=True,
            default=str,
        )
        return hashlib.sha256(blob.encode()).hexdigest()


def evaluate_chunk(
    study: Study,
    seed: int,
    start: int,
    stop: int,
    threads: int | None = None,
    method: str = "linear",
) -> pd.DataFrame:
    """Samples ``start..stop`` as a DataFrame, one row per sample and speed: ``sample``,
    ``speed_kmh``, the drawn inputs, the outputs, ``ok`` and ``error`` (the reason a
    sample failed; its outputs are NaN, the others are kept)."""
    speeds = [v * KMH for v in study.speeds_kmh]
    d = _tirering.montecarlo_batch(
        study.tire,
        study.load,
        speeds,
        study.core(),
        int(seed),
        int(start),
        int(stop),
        threads=threads,
        n_harmonics=study.n_harmonics,
        method=method,
    )
    names = d["input_names"]
    inputs = pd.DataFrame(d["inputs"], columns=names)
    frames = []
    for s, v in enumerate(study.speeds_kmh):
        f = pd.DataFrame({"sample": d["index"].astype(np.int64), "speed_kmh": v})
        f = pd.concat([f, inputs], axis=1)
        for kind in OUTPUT_KINDS:
            h = d[f"{kind}_pp[{s}]"]
            for k in range(study.n_harmonics):
                f[f"{kind}_h{k + 1}_pp"] = h[:, k]
            f[f"{kind}_pp"] = d[f"{kind}_total_pp[{s}]"]
        err = d[f"error[{s}]"]
        f["ok"] = [e is None for e in err]
        f["error"] = [e or "" for e in err]
        frames.append(f)
    return pd.concat(frames, ignore_index=True)


def _chunks(n: int, chunk_size: int) -> list[tuple[int, int, int]]:
    return [(i, a, min(a + chunk_size, n)) for i, a in enumerate(range(0, n, chunk_size))]


def run(
    study: Study | Mapping[str, Any] | str | Path,
    n: int,
    seed: int = 0,
    *,
    backend: str = "local",
    client: Any = None,
    chunk_size: int = 10_000,
    out: str | Path | None = None,
    threads: int | None = None,
    method: str = "linear",
    progress: bool = True,
) -> pd.DataFrame:
    """Run ``n`` samples of a study (a :class:`Study`, a dict, or a TOML path).

    ``backend="local"`` evaluates chunk by chunk in this process (rayon, ``threads``);
    ``backend="dask"`` sends one task per chunk to a ``dask.distributed`` cluster
    (``client``: a Client or a scheduler address). With ``out`` (a ``.parquet`` path)
    each chunk is written to ``<out>.parts/`` as it completes; a run started again with
    the same study, seed, n and chunk size skips the chunks on disk (none is recomputed
    or lost), and the parts are finally combined into ``out``. ``method="time"``
    evaluates every sample by time stepping instead of the linearised solver (about a
    second per sample and speed; for checking the fast solver on a population)."""
    if not isinstance(study, Study):
        study = Study.from_toml(study) if isinstance(study, str | Path) else Study.from_dict(study)
    for name, v, lo in (("n", n, 1), ("chunk_size", chunk_size, 1), ("seed", seed, 0)):
        if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < lo:
            raise parameter_error(name, v, f"an integer >= {lo}")
    if seed >= 2**64:
        raise parameter_error("seed", seed, "< 2**64")
    if method not in ("linear", "time"):
        raise parameter_error("method", method, "'linear' or 'time'")
    if backend not in ("local", "dask"):
        raise parameter_error("backend", backend, "'local' or 'dask'")
    chunks = _chunks(int(n), int(chunk_size))
    parts: Path | None = None
    done: set[int] = set()
    if out is not None:
        parts = Path(str(out) + ".parts")
        parts.mkdir(parents=True, exist_ok=True)
        fp = study.fingerprint(int(seed), int(n), int(chunk_size)) + method
        marker = parts / "study.sha256"
        if marker.exists() and marker.read_text().strip() != fp:
            raise parameter_error(
                "out",
                str(out),
                "a new path, or the same study, seed, n and chunk_size as the run that wrote it",
            )
        marker.write_text(fp)
        done = {i for i, _, _ in chunks if (parts / f"chunk-{i:06d}.parquet").exists()}
    todo = [c for c in chunks if c[0] not in done]
    results: dict[int, pd.DataFrame] = {}

    def keep(i: int, df: pd.DataFrame) -> None:
        if parts is not None:
            tmp = parts / f"chunk-{i:06d}.parquet.tmp"
            df.to_parquet(tmp, index=False)
            tmp.replace(parts / f"chunk-{i:06d}.parquet")  # atomic: a chunk is whole or absent
        else:
            results[i] = df

    bar = tqdm(
        total=len(chunks), initial=len(done), desc="monte carlo", unit="chunk", disable=not progress
    )
    if backend == "local":
        for i, a, b in todo:
            keep(i, evaluate_chunk(study, seed, a, b, threads, method))
            bar.update()
    else:
        from dask.distributed import Client, as_completed

        own = None
        if client is None or isinstance(client, str):
            own = client = Client(client) if isinstance(client, str) else Client()
        futures = {
            client.submit(evaluate_chunk, study, seed, a, b, threads, method, pure=False): i
            for i, a, b in todo
        }
        for fut in as_completed(futures):
            keep(futures[fut], fut.result())
            bar.update()
        if own is not None:
            own.close()
    bar.close()
    if parts is not None:
        frames = [pd.read_parquet(parts / f"chunk-{i:06d}.parquet") for i, _, _ in chunks]
        df = pd.concat(frames, ignore_index=True)
        df.to_parquet(out, index=False)
    else:
        df = pd.concat([results[i] for i, _, _ in chunks], ignore_index=True)
    return df.sort_values(["speed_kmh", "sample"], ignore_index=True)


def percentiles(
    df: pd.DataFrame, outputs: Sequence[str], q: Sequence[float] = (0.5, 0.9, 0.99, 0.999)
) -> pd.DataFrame:
    """Percentiles of each output per speed (failed samples excluded)."""
    ok = df[df.ok]
    t = ok.groupby("speed_kmh")[list(outputs)].quantile(np.asarray(q, dtype=float))
    t.index.names = ["speed_kmh", "quantile"]
    return t.reset_index()


def exceedance(df: pd.DataFrame, limits: Mapping[str, float]) -> pd.DataFrame:
    """P(output > limit) per speed and output, with the number of valid samples."""
    rows = []
    for v, g in df[df.ok].groupby("speed_kmh"):
        for name, lim in limits.items():
            rows.append(
                {
                    "speed_kmh": v,
                    "output": name,
                    "limit": lim,
                    "probability": float((g[name] > lim).mean()),
                    "n": len(g),
                }
            )
    return pd.DataFrame(rows)


def sensitivity(df: pd.DataFrame, output: str, speed_kmh: float | None = None) -> pd.DataFrame:
    """Rank the random inputs by |Spearman rank correlation| (Pearson correlation of
    ranks) with an output, at one speed (default: the lowest). Angles enter through their
    cos and sin, the stronger kept."""
    ok = df[df.ok]
    v = speed_kmh if speed_kmh is not None else ok.speed_kmh.min()
    g = ok[ok.speed_kmh == v]
    skip = {"sample", "speed_kmh", "ok", "error"}
    outputs = {c for c in g.columns if c.endswith("_pp")}
    rows = []
    for c in g.columns:
        if c in skip or c in outputs or g[c].nunique() < 2:
            continue
        y = g[output].rank()
        if c.endswith("angle"):
            rho = max(abs(np.cos(g[c]).rank().corr(y)), abs(np.sin(g[c]).rank().corr(y)))
        else:
            rho = abs(g[c].rank().corr(y))
        rows.append({"input": c, "abs_spearman": float(rho)})
    return pd.DataFrame(rows).sort_values("abs_spearman", ascending=False, ignore_index=True)


def histogram(df: pd.DataFrame, output: str, speed_kmh: float, limit: float | None = None):
    """Histogram of one output at one speed (matplotlib Figure)."""
    import matplotlib.pyplot as plt

    g = df[df.ok & (df.speed_kmh == speed_kmh)]
    fig, ax = plt.subplots(figsize=(6, 3.8), constrained_layout=True)
    ax.hist(g[output], bins=60)
    if limit is not None:
        ax.axvline(limit, color="C3", label=f"limit {limit:g} N")
        ax.legend()
    ax.set_xlabel(f"{output} (N)")
    ax.set_ylabel("samples")
    ax.set_title(f"{output} at {speed_kmh:g} km/h ({len(g)} samples)")
    return fig


def exceedance_plot(table: pd.DataFrame):
    """Exceedance probability against speed, one line per output/limit."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.8), constrained_layout=True)
    for (name, lim), g in table.groupby(["output", "limit"]):
        ax.plot(g.speed_kmh, g.probability, "o-", label=f"{name} > {lim:g} N")
    ax.set_xlabel("speed (km/h)")
    ax.set_ylabel("exceedance probability")
    ax.set_yscale("log")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    return fig


def match_mounting(tire_runout: Any, rim_runout: Any, order: int = 1) -> float:
    """Mounting angle theta_m (rad, rim angle at tire theta = 0) that minimises the
    assembly run-out of ``order`` (and so its RFV harmonic): the rim's high point of
    that order placed opposite the tire's."""

    def coeff(r: Any) -> complex:
        # c cos(k theta) + s sin(k theta) = Re[(c - i s) e^{i k theta}]
        return complex(r.cos[order], -r.sin[order]) if order < len(r.cos) else 0j

    a_t, a_r = coeff(tire_runout), coeff(rim_runout)
    if a_t == 0 or a_r == 0:
        return 0.0
    # assembly coefficient a_t + a_r e^{i k theta_m} (rim shifted by theta_m); make the
    # two anti-parallel: k theta_m = arg(a_t) - arg(a_r) + pi
    return float(((np.angle(a_t) - np.angle(a_r) + np.pi) / order) % (2 * np.pi / order))


def balance(mass: float, angle: float, radius: float, rim_radius: float) -> tuple[float, float]:
    """Counterweight (kg, rim angle rad) that cancels a tread unbalance ``mass`` at
    ``angle`` and ``radius``: m_c R_c = m_a R_ua, opposite."""
    return mass * radius / rim_radius, (angle + math.pi) % (2 * math.pi)


def match_mounting_rfv(
    tire: Tire,
    speed_kmh: float,
    tire_runout: Any,
    rim_runout: Any,
    *,
    load: float = 4000.0,
    unbalance: Any = None,
    counterbalance: bool = False,
    signal: str = "fz",
    steps: int = 360,
) -> tuple[float, float]:
    """Mounting angle (rad) that minimises the predicted H1 peak-to-peak of ``signal``
    (default the RFV) at ``speed_kmh`` for the given tire and rim run-out and optional
    unbalance, by a scan of ``steps`` angles with the fast solver refined by a parabola
    through the best three. Returns (angle, H1 peak-to-peak at it)."""
    from .rolling import steady_harmonics

    if isinstance(steps, bool) or not isinstance(steps, int) or steps < 8:
        raise parameter_error("steps", steps, "an integer >= 8")

    def h1(m: float) -> float:
        r = steady_harmonics(
            tire,
            speed_kmh,
            load,
            runout=tire_runout,
            rim_runout=rim_runout,
            mounting_angle=m,
            unbalance=unbalance,
            counterbalance=counterbalance,
            n_harmonics=1,
        )
        return float(r.harmonics(signal).peak_to_peak[0])

    grid = 2 * np.pi * np.arange(steps) / steps
    vals = np.array([h1(m) for m in grid])
    i = int(np.argmin(vals))
    y0, y1, y2 = vals[i - 1], vals[i], vals[(i + 1) % steps]
    denom = y0 - 2 * y1 + y2
    shift = 0.5 * (y0 - y2) / denom if denom > 0 else 0.0
    best = float((grid[i] + shift * 2 * np.pi / steps) % (2 * np.pi))
    return best, min(h1(best), float(y1))
