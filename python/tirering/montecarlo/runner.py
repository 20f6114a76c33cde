"""Runner: evaluates a study chunk by chunk (Rust batches, rayon, the GIL released),
locally or on a Dask cluster; with ``out`` each chunk is written as a dataset part by
whoever computed it (the Dask workers themselves), and a run started again resumes."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, overload

import numpy as np
import pandas as pd
from tqdm import tqdm

from .. import _tirering
from ..errors import parameter_error
from ..rolling import KMH
from . import dataset
from .dataset import RunInfo, StudyResult
from .study import OUTPUT_KINDS, Study

#: The one line that says how to get the Dask backend.
DASK_MISSING = "Dask is not installed: pip install 'tirering[dask]'"


def require_dask() -> None:
    """Raise a ParameterError naming ``backend`` with the install command when
    ``dask.distributed`` cannot be imported (checked before any work)."""
    try:
        import dask.distributed  # noqa: F401
    except ImportError:
        raise parameter_error("backend", "dask", f"'local' ({DASK_MISSING})") from None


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
        drum_radius=study.drum_radius,
        direction=study.direction,
    )
    names = d.input_names
    inputs = pd.DataFrame(d.inputs, columns=names)
    frames = []
    for s, v in enumerate(study.speeds_kmh):
        f = pd.DataFrame({"sample": d.index.astype(np.int64), "speed_kmh": v})
        f = pd.concat([f, inputs], axis=1)
        for kind in OUTPUT_KINDS:
            h = getattr(d, f"{kind}_pp")[s]
            for k in range(study.n_harmonics):
                f[f"{kind}_h{k + 1}_pp"] = h[:, k]
            f[f"{kind}_pp"] = getattr(d, f"{kind}_total_pp")[s]
        err = d.error[s]
        f["ok"] = [e is None for e in err]
        f["error"] = [e or "" for e in err]
        frames.append(f)
    return pd.concat(frames, ignore_index=True)


def _chunks(n: int, chunk_size: int) -> list[tuple[int, int, int]]:
    return [(i, a, min(a + chunk_size, n)) for i, a in enumerate(range(0, n, chunk_size))]


@dataclass(frozen=True)
class ChunkWritten:
    """All a writer sends back for a chunk: where it is and what it holds."""

    chunk: int
    rows: int
    bytes: int


def write_chunk(
    study: Study,
    info: RunInfo,
    out: str,
    chunk: int,
    start: int,
    stop: int,
    speeds_kmh: tuple[float, ...],
    threads: int | None,
) -> ChunkWritten:
    """Evaluate samples ``start..stop`` and write their parts at ``speeds_kmh`` (the
    speeds not yet on disk) into the dataset ``out``; runs where the work happens (a
    Dask worker, or this process), so the rows never travel."""
    df = evaluate_chunk(study, info.seed, start, stop, threads, info.method)
    rows = size = 0
    for v in speeds_kmh:
        part = df[df.speed_kmh == v]
        size += dataset.write_part(out, info, chunk, v, part)
        rows += len(part)
    return ChunkWritten(chunk, rows, size)


@overload
def run(
    study: Study | Mapping[str, Any] | str | Path,
    n: int,
    seed: int = 0,
    *,
    backend: str = "local",
    client: Any = None,
    chunk_size: int = 10_000,
    out: None = None,
    threads: int | None = None,
    method: str = "linear",
    progress: bool = True,
) -> pd.DataFrame: ...


@overload
def run(
    study: Study | Mapping[str, Any] | str | Path,
    n: int,
    seed: int = 0,
    *,
    backend: str = "local",
    client: Any = None,
    chunk_size: int = 10_000,
    out: str | Path,
    threads: int | None = None,
    method: str = "linear",
    progress: bool = True,
) -> StudyResult: ...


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
) -> pd.DataFrame | StudyResult:
    """Run ``n`` samples of a study (a :class:`Study`, a dict, or a TOML path).

    ``backend="local"`` evaluates chunk by chunk in this process (rayon, ``threads``; no
    Dask import); ``backend="dask"`` sends one task per chunk to a ``dask.distributed``
    cluster (``client``: a Client or a scheduler address); without Dask installed it is
    a ParameterError naming the fix (``pip install 'tirering[dask]'``) before any work.
    ``method="time"`` evaluates every sample by time stepping instead of the linearised
    solver (tens of
    milliseconds per sample and speed; for checking the fast solver on a population).
    With tire-parameter scatter, ``method="linear"`` builds each sample's own setup and
    linear model (exact); ``method="first_order"`` (opt-in) evaluates the linear model
    expanded to first order in the scattered fields about the study's tire (derivatives
    by central differences of fresh setups, once per chunk and speed; the error is of
    second order in the scatter), hundreds of times faster.

    Without ``out`` the rows are gathered into one DataFrame (sorted by speed and
    sample) and returned. With ``out`` (a directory path, or a URL pyarrow or fsspec understands
    that every worker can reach) each chunk is written as a partitioned Parquet dataset
    (:mod:`tirering.montecarlo.dataset`) by whoever computed it: with Dask, the workers
    write and send back only the chunk's row count and size. A run started again with
    the same study, seed, n, chunk size and method computes only the chunks not fully
    written; a part of another run, a foreign or a corrupt file is refused with a
    ParameterError and nothing is overwritten. The result is then always a
    :class:`StudyResult` (path, rows, ``summary``, ``.to_pandas()`` for the rows)."""
    if not isinstance(study, Study):
        study = Study.from_toml(study) if isinstance(study, str | Path) else Study.from_dict(study)
    for name, v, lo in (("n", n, 1), ("chunk_size", chunk_size, 1), ("seed", seed, 0)):
        if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < lo:
            raise parameter_error(name, v, f"an integer >= {lo}")
    if seed >= 2**64:
        raise parameter_error("seed", seed, "< 2**64")
    if method not in ("linear", "first_order", "time"):
        raise parameter_error("method", method, "'linear', 'first_order' or 'time'")
    if backend not in ("local", "dask"):
        raise parameter_error("backend", backend, "'local' or 'dask'")
    if backend == "dask":
        require_dask()
    n, seed, chunk_size = int(n), int(seed), int(chunk_size)
    chunks = _chunks(n, chunk_size)
    bar = tqdm(total=len(chunks), desc="monte carlo", unit="chunk", disable=not progress)
    own = None
    if backend == "dask":
        from dask.distributed import Client, as_completed

        if client is None or isinstance(client, str):
            own = client = Client(client) if isinstance(client, str) else Client()
    try:
        if out is None:
            results: dict[int, pd.DataFrame] = {}
            if backend == "local":
                for i, a, b in chunks:
                    results[i] = evaluate_chunk(study, seed, a, b, threads, method)
                    bar.update()
            else:
                futures = {
                    client.submit(evaluate_chunk, study, seed, a, b, threads, method, pure=False): i
                    for i, a, b in chunks
                }
                for fut in as_completed(futures):
                    results[futures[fut]] = fut.result()
                    bar.update()
            df = pd.concat([results[i] for i, _, _ in chunks], ignore_index=True)
            return df.sort_values(["speed_kmh", "sample"], ignore_index=True)
        info = RunInfo(
            fingerprint=study.fingerprint(seed, n, chunk_size) + method,
            n=n,
            seed=seed,
            chunk_size=chunk_size,
            method=method,
            speeds_kmh=tuple(float(v) for v in study.speeds_kmh),
            outputs=tuple(study.output_columns()),
            limits=dict(study.limits),
        )
        # absolute, so a worker with another working directory writes to the same place
        target = str(out) if "://" in str(out) else str(Path(out).resolve())
        found = dataset.prepare(target, info)
        todo = []
        for i, a, b in chunks:
            missing = tuple(v for v in info.speeds_kmh if (i, v) not in found)
            if missing:
                todo.append((i, a, b, missing))
        bar.update(len(chunks) - len(todo))
        if backend == "local":
            for i, a, b, missing in todo:
                write_chunk(study, info, target, i, a, b, missing, threads)
                bar.update()
        else:
            writers = [
                client.submit(
                    write_chunk, study, info, target, i, a, b, missing, threads, pure=False
                )
                for i, a, b, missing in todo
            ]
            for fut in as_completed(writers):
                written = fut.result()
                if not isinstance(written, ChunkWritten):  # the rows never come back
                    raise TypeError(f"a writer returned {type(written).__name__}")
                fut.release()
                bar.update()
        dataset.remove_temporaries(target)
    finally:
        bar.close()
        if own is not None:
            own.close()
    return StudyResult.open(target)
