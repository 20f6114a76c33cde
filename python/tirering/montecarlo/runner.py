"""Runner: evaluates a study chunk by chunk (Rust batches, rayon, the GIL released),
locally or on a Dask cluster, with Parquet checkpoint and resume."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from tqdm import tqdm

from .. import _tirering
from ..errors import parameter_error
from ..rolling import KMH
from .study import OUTPUT_KINDS, Study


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
