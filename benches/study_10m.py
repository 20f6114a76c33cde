"""Production-scale benchmark (not in CI): a 10^7-sample study (examples/study.toml, 3
speeds) on a dask ``LocalCluster`` of 2 worker processes writing the dataset themselves.

Reports the wall time, the peak resident memory of the client process (which also hosts
the scheduler) and of each worker, the rows and bytes written; then checks that the
dataset's rows for the first 10^5 samples equal a local in-memory run of them bit for
bit, that the exceedance counts from the dataset scan equal pyarrow's own filtered
counts, and that the percentiles are within the sketch's stated error of the exact order
statistics. Run (about 10 minutes on 2 cores; check the disk first)::

    nice -n 10 python benches/study_10m.py --out /work/tmp/study-10m [--n 10000000]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import shutil
import threading
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.dataset as pads

from tirering import montecarlo as mc

STUDY = Path(__file__).resolve().parents[1] / "examples" / "study.toml"
BYTES_PER_ROW = 200  # measured at 10^6 samples: ~190 B per row (snappy Parquet)


def peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # KiB on Linux


def vm_hwm_mb(pid: int) -> float:
    """Peak resident memory of a process so far (VmHWM), MB."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024.0
    return math.nan


def sample_progress(log: Path, out: Path, pids: list[int], stop: threading.Event) -> None:
    """Every 15 s, append the peak RSS so far of the client and workers and the parts on
    disk to ``log`` (figures survive a run stopped before the end)."""
    t0 = time.perf_counter()
    while not stop.wait(15.0):
        parts = sum(1 for _ in out.glob("speed_kmh=*/chunk-*.parquet"))
        row = {
            "t_s": round(time.perf_counter() - t0, 1),
            "parts": parts,
            "client_hwm_mb": vm_hwm_mb(os.getpid()),
            "worker_hwm_mb": [vm_hwm_mb(p) for p in pids],
        }
        with log.open("a") as f:
            f.write(json.dumps(row) + "\n")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=10_000_000)
    ap.add_argument("--chunk-size", type=int, default=100_000)
    ap.add_argument("--out", required=True)
    ap.add_argument("--seed", type=int, default=12)
    ap.add_argument("--check-samples", type=int, default=100_000)
    ap.add_argument(
        "--verify-only",
        action="store_true",
        help="no run: check the dataset at --out as it stands (it may be incomplete)",
    )
    args = ap.parse_args()
    study = mc.Study.from_toml(STUDY)
    if args.verify_only:
        result = mc.StudyResult.open(args.out)
        figures = {"rows": result.rows, "bytes": result.bytes, "complete": result.complete}
        verify(study, result, args, figures)
        return
    from dask.distributed import Client, LocalCluster

    rows = args.n * len(study.speeds_kmh)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    free = shutil.disk_usage(out.parent).free
    need = rows * BYTES_PER_ROW
    print(f"disk: {free / 1e9:.1f} GB free, about {need / 1e9:.1f} GB needed")
    if free < 2 * need:
        raise SystemExit("not enough free disk for the study (with a factor 2 margin)")
    figures: dict[str, object] = {"n": args.n, "speeds": len(study.speeds_kmh)}
    with (
        LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        Client(cluster) as client,
    ):
        pids = list(client.run(os.getpid).values())
        stop = threading.Event()
        log = Path(str(out) + ".progress.jsonl")
        threading.Thread(target=sample_progress, args=(log, out, pids, stop), daemon=True).start()
        t0 = time.perf_counter()
        result = mc.run(
            study,
            args.n,
            args.seed,
            backend="dask",
            client=client,
            chunk_size=args.chunk_size,
            out=out,
            threads=1,
        )
        figures["wall_s"] = time.perf_counter() - t0
        workers = client.run(lambda: resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0)
        figures["worker_peak_rss_mb"] = sorted(workers.values())
        stop.set()
    assert isinstance(result, mc.StudyResult)
    figures["rows"] = result.rows
    figures["bytes"] = result.bytes
    figures["client_peak_rss_mb_after_run"] = peak_rss_mb()
    verify(study, result, args, figures)


def verify(
    study: mc.Study, result: mc.StudyResult, args: argparse.Namespace, figures: dict
) -> None:
    """Summaries from the dataset, then the three checks against independent answers."""
    t0 = time.perf_counter()
    summary = result.summary
    figures["summary_scan_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    ex = mc.exceedance(result, study.limits)
    figures["exceedance_scan_s"] = time.perf_counter() - t0
    figures["client_peak_rss_mb_after_summaries"] = peak_rss_mb()
    print(summary.to_string(index=False))
    print(ex.to_string(index=False))

    # 1. the first samples equal a local in-memory run bit for bit
    k = args.check_samples
    local = mc.run(study, k, args.seed, progress=False)
    pd.testing.assert_frame_equal(result.to_pandas(samples=(0, k)), local)
    figures["first_samples_bit_identical"] = k
    # 2. exceedance counts against pyarrow's own filtered count over the whole dataset
    d = result.dataset()
    for _, row in ex.iterrows():
        at = (pads.field("speed_kmh") == row.speed_kmh) & pads.field("ok")
        exact = d.count_rows(filter=at & (pads.field(row.output) > row.limit))
        assert exact == row["count"], (row.to_dict(), exact)
        assert d.count_rows(filter=at) == row["n"]
    figures["exceedance_counts_exact"] = True
    # 3. percentiles against exact order statistics (one column at one speed in memory)
    worst = 0.0
    for v in study.speeds_kmh:
        for c in ("fz_h1_pp", "fx_h1_pp", "fz_pp"):
            x = result.to_pandas([c], speed_kmh=v)[c].to_numpy()
            x = x[np.isfinite(x)]
            for q in (0.5, 0.9, 0.99, 0.999):
                r = math.floor(q * (len(x) - 1))
                exact = float(np.partition(x, r)[r])
                at = (summary.speed_kmh == v) & (summary.output == c)
                got = float(summary.loc[at, f"p{100 * q:g}"].iloc[0])
                worst = max(worst, abs(got - exact) / exact)
    assert worst <= 1e-3 * (1 + 1e-9), worst
    figures["percentile_worst_relative_error"] = worst
    print(json.dumps(figures, indent=1))


if __name__ == "__main__":
    main()
