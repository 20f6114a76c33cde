"""The study dataset: a partitioned Parquet dataset written where the chunks are computed.

Layout under the ``out`` directory (a local path or a URL pyarrow or fsspec understands)::

    _tirering_study.json            what was run: fingerprint, n, seed, chunk size, speeds
    speed_kmh=60.0/chunk-000000.parquet
    speed_kmh=60.0/chunk-000001.parquet
    speed_kmh=120.0/chunk-000000.parquet
    ...

one file per chunk and speed (hive partitioning on ``speed_kmh``; the column itself lives
in the directory name). Every part carries, in its Parquet footer, the study fingerprint,
its chunk, speed and row count, so a part is checked by reading its footer alone: a part
that is unreadable, claims another place or was written by another study (or not by
tirering) is refused with a :class:`~tirering.ParameterError` naming the file, before
anything is written. A part is written to a hidden temporary name and renamed (local
file systems), so it is whole or absent; object stores write an object at once.
"""

from __future__ import annotations

import json
import math
import re
import uuid
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.dataset as pads
import pyarrow.fs as pafs
import pyarrow.parquet as pq

from ..errors import parameter_error
from .sketch import QuantileSketch

STUDY_FILE = "_tirering_study.json"
FORMAT = "tirering-study-dataset/1"
META_KEY = b"tirering.part"
_PART = re.compile(r"chunk-(\d{6,})\.parquet")
#: Rows per batch when a dataset is scanned, and per Parquet row group when a part is
#: written: a scan holds a few batches of the columns it reads, whatever the chunk size.
SCAN_ROWS = 8192
PARTITIONING = pads.partitioning(pa.schema([("speed_kmh", pa.float64())]), flavor="hive")


def filesystem(out: str | Path) -> tuple[pafs.FileSystem, str]:
    """The file system and root path of ``out``: a local path, or a URL (``s3://``,
    ``gs://``, ``hdfs://`` through pyarrow; any other scheme through fsspec)."""
    text = str(out)
    if "://" not in text:
        return pafs.LocalFileSystem(), str(Path(text).resolve())
    try:
        fs, path = pafs.FileSystem.from_uri(text)
        return fs, path.rstrip("/")
    except (pa.ArrowInvalid, pa.ArrowNotImplementedError, ValueError):
        pass
    try:
        import fsspec
    except ImportError:
        raise parameter_error("out", text, "a local path or a URL pyarrow reads") from None
    fsspec_fs, path = fsspec.core.url_to_fs(text)
    return pafs.PyFileSystem(pafs.FSSpecHandler(fsspec_fs)), path.rstrip("/")


def speed_dir(speed_kmh: float) -> str:
    """The partition directory of a speed (exact: ``repr`` round-trips a float)."""
    return f"speed_kmh={float(speed_kmh)!r}"


def part_name(chunk: int) -> str:
    """The file name of chunk ``chunk``'s part (in each speed's folder)."""
    return f"chunk-{chunk:06d}.parquet"


def _refuse(path: str, why: str) -> Exception:
    return parameter_error(
        "out",
        path,
        f"a part written by this study; {why} (nothing was overwritten: remove the file "
        "or choose a new out)",
    )


@dataclass(frozen=True)
class RunInfo:
    """What a dataset holds: the run's identity (the contents of ``_tirering_study.json``)."""

    fingerprint: str
    n: int
    seed: int
    chunk_size: int
    method: str
    speeds_kmh: tuple[float, ...]
    outputs: tuple[str, ...]
    limits: Mapping[str, float] = field(default_factory=dict)

    @property
    def n_chunks(self) -> int:
        """Number of chunks of the run."""
        return -(-self.n // self.chunk_size)

    def chunk_rows(self, chunk: int) -> int:
        """Samples in chunk ``chunk`` (the last may be short)."""
        return min(self.chunk_size, self.n - chunk * self.chunk_size)

    def to_json(self) -> str:
        """The run's identity as the JSON of ``_tirering_study.json``."""
        d = {"format": FORMAT, **self.__dict__, "limits": dict(self.limits)}
        return json.dumps(d, indent=1)

    @classmethod
    def from_json(cls, text: str, where: str) -> RunInfo:
        """The run's identity from the JSON ``text`` read at ``where``; a file that is not
        one is a ParameterError naming ``where``."""
        try:
            d = json.loads(text)
            if d.pop("format") != FORMAT:
                raise ValueError("format")
            d["speeds_kmh"] = tuple(float(v) for v in d["speeds_kmh"])
            d["outputs"] = tuple(d["outputs"])
            return cls(**d)
        except (ValueError, KeyError, TypeError):
            raise _refuse(where, f"{STUDY_FILE} is not a tirering study description") from None


def _read_text(fs: pafs.FileSystem, path: str) -> str:
    with fs.open_input_stream(path) as f:
        return bytes(f.read()).decode()


def _write_bytes(fs: pafs.FileSystem, path: str, data: bytes) -> None:
    with fs.open_output_stream(path) as f:
        f.write(data)


def read_part_footer(fs: pafs.FileSystem, path: str) -> dict[str, Any]:
    """The tirering entry of a part's footer; refuses an unreadable or foreign file."""
    try:
        with fs.open_input_file(path) as f:
            md = pq.read_metadata(f)
    except (pa.ArrowException, OSError) as e:
        raise _refuse(path, f"it is not a readable Parquet file ({e})") from None
    raw = (md.metadata or {}).get(META_KEY)
    if raw is None:
        raise _refuse(path, "it was not written by tirering")
    try:
        meta = dict(json.loads(raw))
    except ValueError:
        raise _refuse(path, "its tirering footer is corrupt") from None
    meta["num_rows"] = md.num_rows
    return meta


def existing_parts(fs: pafs.FileSystem, root: str, info: RunInfo) -> dict[tuple[int, float], int]:
    """The parts on disk, (chunk, speed) -> rows, each checked by its footer; anything in
    the dataset that is not a part of this run (other than hidden temporary files) is
    refused."""
    speeds = {speed_dir(v): v for v in info.speeds_kmh}
    found: dict[tuple[int, float], int] = {}
    for entry in fs.get_file_info(pafs.FileSelector(root, recursive=True)):
        rel = entry.path[len(root) :].lstrip("/")
        parts = rel.split("/")
        name = parts[-1]
        if rel == STUDY_FILE or name.startswith("."):
            continue
        if len(parts) == 1 and entry.type == pafs.FileType.Directory and name in speeds:
            continue
        m = _PART.fullmatch(name)
        if len(parts) != 2 or parts[0] not in speeds or m is None:
            raise _refuse(entry.path, "it is not part of a tirering study dataset")
        chunk, speed = int(m.group(1)), speeds[parts[0]]
        meta = read_part_footer(fs, entry.path)
        if meta.get("fingerprint") != info.fingerprint:
            raise _refuse(entry.path, "it was written by another study, seed, n or chunk size")
        if (
            meta.get("chunk") != chunk
            or meta.get("speed_kmh") != speed
            or chunk >= info.n_chunks
            or meta["num_rows"] != info.chunk_rows(chunk)
        ):
            raise _refuse(entry.path, "its footer does not match its place in the dataset")
        found[(chunk, speed)] = meta["num_rows"]
    return found


def prepare(out: str | Path, info: RunInfo) -> dict[tuple[int, float], int]:
    """Create (or check, to resume) the dataset at ``out`` for a run; the parts already
    written."""
    fs, root = filesystem(out)
    where = fs.get_file_info(root)
    study_path = f"{root}/{STUDY_FILE}"
    if where.type == pafs.FileType.File:
        raise parameter_error("out", str(out), "a directory for the study dataset, not a file")
    if where.type == pafs.FileType.Directory:
        if fs.get_file_info(study_path).type == pafs.FileType.File:
            on_disk = RunInfo.from_json(_read_text(fs, study_path), study_path)
            if on_disk.fingerprint != info.fingerprint:
                raise _other_run(out, on_disk, info)
        elif fs.get_file_info(pafs.FileSelector(root)):
            raise parameter_error(
                "out", str(out), "an empty or new directory, or a tirering study dataset"
            )
    fs.create_dir(root, recursive=True)
    found = existing_parts(fs, root, info)
    if fs.get_file_info(study_path).type != pafs.FileType.File:
        _write_bytes(fs, study_path, info.to_json().encode())
    return found


def _other_run(out: str | Path, on_disk: RunInfo, info: RunInfo) -> Exception:
    """The ParameterError for a dataset written by another run: it names the first
    run parameter that differs and the value the dataset was written with."""
    for name in ("n", "seed", "chunk_size", "method", "speeds_kmh"):
        old, new = getattr(on_disk, name), getattr(info, name)
        if old != new:
            return parameter_error(
                name,
                new,
                f"{old!r}, the {name} of the run that wrote {out} (resume it with that), or a"
                " new --out / out= path",
            )
    return parameter_error(
        "out",
        str(out),
        "a new path, or the same study (distributions, tire, load, limits) as the run"
        " that wrote it",
    )


def write_part(out: str, info: RunInfo, chunk: int, speed_kmh: float, frame: pd.DataFrame) -> int:
    """Write one chunk's rows at one speed (``speed_kmh`` dropped: it is the partition);
    the bytes written."""
    fs, root = filesystem(out)
    directory = f"{root}/{speed_dir(speed_kmh)}"
    fs.create_dir(directory, recursive=True)
    table = pa.Table.from_pandas(frame.drop(columns="speed_kmh"), preserve_index=False)
    meta = {
        "fingerprint": info.fingerprint,
        "chunk": chunk,
        "speed_kmh": float(speed_kmh),
    }
    table = table.replace_schema_metadata(
        {**(table.schema.metadata or {}), META_KEY: json.dumps(meta).encode()}
    )
    final = f"{directory}/{part_name(chunk)}"
    local = isinstance(fs, pafs.LocalFileSystem)
    target = f"{directory}/.{part_name(chunk)}.{uuid.uuid4().hex}.tmp" if local else final
    pq.write_table(table, target, filesystem=fs, write_page_checksum=True, row_group_size=SCAN_ROWS)
    if local:
        fs.move(target, final)  # atomic rename: the part is whole or absent
    return int(fs.get_file_info(final).size)


def remove_temporaries(out: str | Path) -> None:
    """Delete temporary files left by writers that were killed (after a complete run,
    when no writer of it is active)."""
    fs, root = filesystem(out)
    for entry in fs.get_file_info(pafs.FileSelector(root, recursive=True)):
        name = entry.path.rsplit("/", 1)[-1]
        if entry.type == pafs.FileType.File and name.startswith(".") and name.endswith(".tmp"):
            fs.delete_file(entry.path)


@dataclass(frozen=True, eq=False)
class StudyResult:
    """A study written as a dataset: its ``path``, ``rows`` (one per sample and speed),
    what was run (``info``), and the summaries computed from the files without loading
    them whole (:attr:`summary`, and :func:`~tirering.montecarlo.percentiles` /
    ``exceedance`` / ``sensitivity`` / ``histogram`` accept it as their source)."""

    path: str
    info: RunInfo
    rows: int
    bytes: int = field(repr=False)

    @classmethod
    def open(cls, out: str | Path) -> StudyResult:
        """Open and check a dataset written by :func:`~tirering.montecarlo.run`."""
        fs, root = filesystem(out)
        study_path = f"{root}/{STUDY_FILE}"
        if fs.get_file_info(study_path).type != pafs.FileType.File:
            raise parameter_error("out", str(out), f"a study dataset (with {STUDY_FILE})")
        info = RunInfo.from_json(_read_text(fs, study_path), study_path)
        found = existing_parts(fs, root, info)
        total = sum(
            e.size
            for e in fs.get_file_info(pafs.FileSelector(root, recursive=True))
            if e.type == pafs.FileType.File
        )
        return cls(str(out), info, sum(found.values()), int(total))

    @property
    def complete(self) -> bool:
        """Whether every chunk is written at every speed."""
        return self.rows == self.info.n * len(self.info.speeds_kmh)

    @property
    def n(self) -> int:
        """Number of samples of the run."""
        return self.info.n

    @property
    def speeds_kmh(self) -> tuple[float, ...]:
        """The study's speeds (km/h)."""
        return self.info.speeds_kmh

    def dataset(self) -> pads.Dataset:
        """The pyarrow dataset (``speed_kmh`` a float64 partition column)."""
        fs, root = filesystem(self.path)
        options = pads.ParquetFragmentScanOptions(
            pre_buffer=False,  # read as batches are consumed, not whole parts ahead
            page_checksum_verification=True,  # a damaged page is an error, not numbers
        )
        fmt = pads.ParquetFileFormat(default_fragment_scan_options=options)
        return pads.dataset(root, filesystem=fs, format=fmt, partitioning=PARTITIONING)

    @contextmanager
    def _reading(self) -> Iterator[None]:
        try:
            yield
        except (pa.ArrowException, OSError) as e:
            raise parameter_error(
                "out", self.path, f"a readable tirering study dataset (a part is corrupt: {e})"
            ) from None

    def batches(
        self,
        columns: Sequence[str],
        speed_kmh: float | None = None,
        filter: pads.Expression | None = None,
        memory_pool: pa.MemoryPool | None = None,
    ) -> Iterator[dict[str, np.ndarray]]:
        """The rows batch by batch (:data:`SCAN_ROWS` at a time, one part after the
        other), as numpy arrays of ``columns``."""
        expr = filter
        if speed_kmh is not None:
            at = pads.field("speed_kmh") == float(speed_kmh)
            expr = at if expr is None else expr & at
        scanner = self.dataset().scanner(
            columns=list(columns),
            filter=expr,
            batch_size=SCAN_ROWS,
            batch_readahead=0,
            fragment_readahead=1,
            use_threads=False,
            memory_pool=memory_pool,
        )
        with self._reading():
            for batch in scanner.to_batches():
                if batch.num_rows:
                    # own copies: the Arrow buffers go back to the pool before the next read
                    arrays = {c: np.array(batch.column(c), copy=True) for c in columns}
                    del batch
                    yield arrays

    def column_names(self) -> list[str]:
        """Columns in the order of the in-memory frame (``speed_kmh`` second)."""
        names = [c for c in self.dataset().schema.names if c != "speed_kmh"]
        return names[:1] + ["speed_kmh"] + names[1:]

    def to_pandas(
        self,
        columns: Sequence[str] | None = None,
        *,
        speed_kmh: float | None = None,
        samples: tuple[int, int] | None = None,
    ) -> pd.DataFrame:
        """Load rows (all, one speed, or samples ``start <= sample < stop``) as the
        DataFrame :func:`~tirering.montecarlo.run` returns in memory: sorted by speed
        and sample."""
        cols = list(columns) if columns is not None else self.column_names()
        expr = None
        if speed_kmh is not None:
            expr = pads.field("speed_kmh") == float(speed_kmh)
        if samples is not None:
            s = (pads.field("sample") >= int(samples[0])) & (pads.field("sample") < int(samples[1]))
            expr = s if expr is None else expr & s
        with self._reading():
            df = self.dataset().to_table(columns=cols, filter=expr).to_pandas()
        keys = [k for k in ("speed_kmh", "sample") if k in df.columns]
        return df.sort_values(keys, ignore_index=True) if keys else df

    @cached_property
    def summary(self) -> pd.DataFrame:
        """Per speed and output: valid and failed sample counts, the 50/90/99/99.9 %
        percentiles (sketch, relative error 1e-3) and, for the study's limits, the exact
        exceedance count and probability. Computed on first access by one scan."""
        return summarize(self)


#: Percentiles of :attr:`StudyResult.summary`.
SUMMARY_QUANTILES = (0.5, 0.9, 0.99, 0.999)


def summarize(result: StudyResult, relative_error: float = 1e-3) -> pd.DataFrame:
    """Per speed and output of a dataset: ``n_ok``, ``n_failed``, percentiles ``p50``
    .. ``p99.9`` (sketch, within ``relative_error``, a fraction of the value) and, where
    the study sets a limit, the exact ``exceed_count`` and ``exceed_probability``. One
    scan per speed."""
    outputs = list(result.info.outputs)
    rows = []
    for v in result.speeds_kmh:
        sk = {c: QuantileSketch(relative_error) for c in outputs}
        above = dict.fromkeys(outputs, 0)
        n_all = 0
        for b in result.batches(["ok", *outputs], v):
            n_all += b["ok"].size
            ok = b["ok"].astype(bool)
            for c in outputs:
                x = b[c][ok]
                sk[c].add(x)
                if c in result.info.limits:
                    above[c] += int(np.count_nonzero(x > result.info.limits[c]))
        for c in outputs:
            n_ok = sk[c].count
            row: dict[str, object] = {
                "speed_kmh": v,
                "output": c,
                "n_ok": n_ok,
                "n_failed": n_all - n_ok,
            }
            row.update({f"p{100 * p:g}": sk[c].quantile(p) for p in SUMMARY_QUANTILES})
            lim = result.info.limits.get(c)
            row["limit"] = lim if lim is not None else math.nan
            row["exceed_count"] = above[c] if lim is not None else 0
            row["exceed_probability"] = above[c] / n_ok if lim is not None and n_ok else math.nan
            rows.append(row)
    return pd.DataFrame(rows)
