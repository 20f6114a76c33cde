"""Statistics of a study's results: percentiles, exceedance, input sensitivity."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd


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
