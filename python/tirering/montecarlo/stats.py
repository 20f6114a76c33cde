"""Statistics of a study's results: percentiles, exceedance, input sensitivity, histograms.

Every function takes the in-memory DataFrame :func:`~tirering.montecarlo.run` returns or
a study dataset (a :class:`~tirering.montecarlo.StudyResult` or its path), which is
scanned batch by batch, never loaded whole. Exceedance counts are exact either way;
percentiles are exact for a DataFrame (linear interpolation) and from a
:class:`~tirering.montecarlo.sketch.QuantileSketch` for a dataset: the order statistic
of rank floor(q (n - 1)) within ``relative_error`` (default 1e-3) of its value.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from ..errors import parameter_error
from .dataset import SUMMARY_QUANTILES, StudyResult, summarize
from .sketch import QuantileSketch

if TYPE_CHECKING:
    from matplotlib.figure import Figure

Source = pd.DataFrame | StudyResult | str | Path
_NOT_INPUTS = {"sample", "speed_kmh", "ok", "error"}
__all__ = [
    "SUMMARY_QUANTILES",
    "exceedance",
    "histogram",
    "histogram_counts",
    "percentiles",
    "sensitivity",
    "summarize",
]


def _source(source: Source) -> pd.DataFrame | StudyResult:
    if isinstance(source, pd.DataFrame | StudyResult):
        return source
    if isinstance(source, str | Path):
        return StudyResult.open(source)
    raise parameter_error("source", type(source).__name__, "a DataFrame, StudyResult or path")


def _speeds(src: pd.DataFrame | StudyResult) -> list[float]:
    if isinstance(src, StudyResult):
        return list(src.speeds_kmh)
    return sorted(float(v) for v in src.loc[src.ok, "speed_kmh"].unique())


def _columns(src: pd.DataFrame | StudyResult) -> list[str]:
    return list(src.columns) if isinstance(src, pd.DataFrame) else src.column_names()


def _check(src: pd.DataFrame | StudyResult, names: Sequence[str], what: str) -> None:
    have = _columns(src)
    for c in names:
        if c not in have:
            raise parameter_error(what, c, f"one of {[h for h in have if h.endswith('_pp')]}")


def _batches(
    src: pd.DataFrame | StudyResult, columns: Sequence[str], speed_kmh: float
) -> Iterator[dict[str, np.ndarray]]:
    """Valid rows at one speed, batch by batch, as arrays of ``columns``."""
    cols = list(dict.fromkeys(["ok", *columns]))
    if isinstance(src, pd.DataFrame):
        g = src[src.speed_kmh == speed_kmh]
        batches: Iterator[dict[str, np.ndarray]] = iter([{c: g[c].to_numpy() for c in cols}])
    else:
        batches = src.batches(cols, speed_kmh)
    for b in batches:
        ok = b["ok"].astype(bool)
        yield {c: b[c][ok] for c in columns}


def percentiles(
    source: Source,
    outputs: Sequence[str],
    q: Sequence[float] = SUMMARY_QUANTILES,
    *,
    relative_error: float = 1e-3,
) -> pd.DataFrame:
    """Percentiles of each output per speed (failed samples excluded): columns
    ``speed_kmh``, ``quantile`` and one per output. Exact for a DataFrame; from a
    dataset, the sketch's answer within ``relative_error`` (a fraction of the value; see
    the module docstring)."""
    src = _source(source)
    _check(src, outputs, "outputs")
    qs = [float(v) for v in q]
    if isinstance(src, pd.DataFrame):
        ok = src[src.ok]
        t = ok.groupby("speed_kmh")[list(outputs)].quantile(np.asarray(qs, dtype=float))
        t.index.names = ["speed_kmh", "quantile"]
        return t.reset_index()
    rows = []
    for v in _speeds(src):
        sk = {c: QuantileSketch(relative_error) for c in outputs}
        for b in _batches(src, outputs, v):
            for c in outputs:
                sk[c].add(b[c])
        for p in qs:
            rows.append({"speed_kmh": v, "quantile": p, **{c: sk[c].quantile(p) for c in outputs}})
    return pd.DataFrame(rows)


def exceedance(source: Source, limits: Mapping[str, float]) -> pd.DataFrame:
    """P(output > limit) per speed and output: the exact ``count`` of valid samples
    above the limit, ``n`` valid samples, ``probability`` = count / n."""
    src = _source(source)
    _check(src, list(limits), "limits")
    rows = []
    for v in _speeds(src):
        n = 0
        counts = dict.fromkeys(limits, 0)
        for b in _batches(src, list(limits), v):
            n += len(next(iter(b.values()))) if b else 0
            for name, lim in limits.items():
                counts[name] += int(np.count_nonzero(b[name] > lim))
        for name, lim in limits.items():
            rows.append(
                {
                    "speed_kmh": v,
                    "output": name,
                    "limit": lim,
                    "probability": counts[name] / n if n else math.nan,
                    "n": n,
                    "count": counts[name],
                }
            )
    return pd.DataFrame(rows)


def _transform(name: str, x: np.ndarray) -> tuple[np.ndarray, str]:
    """What an input is binned on: an angle on the circle, an amplitude by magnitude
    (a signed amplitude and its negative are the same harmonic half a period apart)."""
    if name.endswith("angle"):
        return np.mod(x, 2 * math.pi), "angle (circular bins)"
    if name.endswith("amplitude"):
        return np.abs(x), "|amplitude| bins"
    return x, "bins"


def sensitivity(
    source: Source, output: str, speed_kmh: float | None = None, *, bins: int = 20
) -> pd.DataFrame:
    """Rank the random inputs by the share of the output's variance their value
    explains at one speed (default: the lowest): the binned correlation ratio
    Var(E[y | bin]) / Var(y) (a first-order Sobol index estimate; 0 to 1, biased up by
    about (bins - 1)/n). Angles are binned on the circle [0, 2 pi) and amplitudes by
    their magnitude, so a response to cos(theta - theta_0) or to |e| is found where a
    rank correlation with the raw value would miss it."""
    src = _source(source)
    _check(src, [output], "output")
    if isinstance(bins, bool) or not isinstance(bins, int) or bins < 2:
        raise parameter_error("bins", bins, "an integer >= 2")
    speeds = _speeds(src)
    v = float(speed_kmh) if speed_kmh is not None else (speeds[0] if speeds else math.nan)
    if v not in speeds:
        raise parameter_error("speed_kmh", speed_kmh, f"one of {speeds}")
    inputs = [c for c in _columns(src) if c not in _NOT_INPUTS and not c.endswith("_pp")]
    lo = dict.fromkeys(inputs, math.inf)
    hi = dict.fromkeys(inputs, -math.inf)
    for b in _batches(src, inputs, v):
        for c in inputs:
            t, _ = _transform(c, b[c])
            if t.size:
                lo[c], hi[c] = min(lo[c], float(t.min())), max(hi[c], float(t.max()))
    varying = [c for c in inputs if hi[c] > lo[c]]
    for c in varying:
        if c.endswith("angle"):
            lo[c], hi[c] = 0.0, 2 * math.pi
    count = {c: np.zeros(bins) for c in varying}
    total = {c: np.zeros(bins) for c in varying}
    n, s, s2 = 0, 0.0, 0.0
    for b in _batches(src, [output, *varying], v):
        y = b[output]
        n += y.size
        s += float(y.sum())
        s2 += float(np.dot(y, y))
        for c in varying:
            t, _ = _transform(c, b[c])
            k = np.clip(((t - lo[c]) / (hi[c] - lo[c]) * bins).astype(np.int64), 0, bins - 1)
            count[c] += np.bincount(k, minlength=bins)
            total[c] += np.bincount(k, weights=y, minlength=bins)
    var = s2 - s * s / n if n else 0.0
    rows = []
    for c in varying:
        full = count[c] > 0
        between = float(np.sum(total[c][full] ** 2 / count[c][full])) - s * s / n
        share = between / var if var > 0 else 0.0
        measure = _transform(c, np.zeros(0))[1]
        rows.append({"input": c, "variance_share": min(max(share, 0.0), 1.0), "measure": measure})
    table = pd.DataFrame(rows, columns=["input", "variance_share", "measure"])
    return table.sort_values("variance_share", ascending=False, ignore_index=True)


def histogram_counts(
    source: Source, output: str, speed_kmh: float, bins: int = 60
) -> tuple[np.ndarray, np.ndarray]:
    """Counts and bin edges of one output at one speed over [min, max] of its valid
    samples (two scans of a dataset)."""
    src = _source(source)
    _check(src, [output], "output")
    lo, hi = math.inf, -math.inf
    for b in _batches(src, [output], float(speed_kmh)):
        if b[output].size:
            lo, hi = min(lo, float(b[output].min())), max(hi, float(b[output].max()))
    if not lo <= hi:
        raise parameter_error("speed_kmh", speed_kmh, "a speed with valid samples")
    edges = np.linspace(lo, hi if hi > lo else lo + 1.0, bins + 1)
    counts = np.zeros(bins, dtype=np.int64)
    for b in _batches(src, [output], float(speed_kmh)):
        counts += np.histogram(b[output], bins=edges)[0]
    return counts, edges


def histogram(
    source: Source, output: str, speed_kmh: float, limit: float | None = None, bins: int = 60
) -> Figure:
    """Histogram (a matplotlib Figure) of one output (N) at one speed (km/h) from a
    study's DataFrame or dataset (scanned, not loaded: :func:`histogram_counts`), with
    the ``limit`` (N) as a vertical line."""
    from ..plot import count_histogram

    counts, edges = histogram_counts(source, output, speed_kmh, bins)
    return count_histogram(counts, edges, output, speed_kmh, limit)
