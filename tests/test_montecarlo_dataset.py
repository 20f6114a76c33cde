"""Studies as partitioned Parquet datasets: the sketch's stated error, summaries from the
dataset against the in-memory frame, workers writing (the client only sees metadata),
kill-and-resume on both backends, corrupt and foreign parts refused, URLs, circular
sensitivity."""

import math
import os
import signal
import subprocess
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from test_montecarlo import STUDY

import tirering as tr
from tirering import montecarlo as mc
from tirering.montecarlo import dataset, runner

ROOT = Path(__file__).resolve().parents[1]
N, CHUNK = 3000, 250  # 12 chunks x 2 speeds


@pytest.fixture(scope="module")
def study():
    return mc.Study.from_dict(STUDY)


@pytest.fixture(scope="module")
def frame(study):
    return mc.run(study, N, seed=7, chunk_size=N, progress=False)


@pytest.fixture(scope="module")
def written(study, tmp_path_factory):
    out = tmp_path_factory.mktemp("ds") / "study"
    r = mc.run(study, N, seed=7, chunk_size=CHUNK, out=out, progress=False)
    return r


def _order_statistic(x, q):
    x = np.sort(np.asarray(x)[np.isfinite(x)])
    return x[math.floor(q * (len(x) - 1))]


@pytest.mark.parametrize(
    "draw",
    [
        lambda g: g.lognormal(0.0, 2.0, 20000),
        lambda g: g.normal(0.0, 1.0, 20000),  # negatives and positives
        lambda g: np.concatenate([np.zeros(3000), g.rayleigh(50.0, 9000), [np.nan] * 5]),
    ],
)
def test_sketch_answers_the_order_statistic_within_its_relative_error(draw):
    g = np.random.default_rng(1)
    x = draw(g)
    alpha = 1e-3
    whole = mc.QuantileSketch(alpha)
    whole.add(x)
    pieces = [mc.QuantileSketch(alpha) for _ in range(7)]
    for p, part in zip(pieces, np.array_split(g.permutation(x), 7), strict=True):
        p.add(part)
    merged = mc.QuantileSketch(alpha)
    for p in reversed(pieces):
        merged.merge(p)
    assert merged.count == whole.count == np.isfinite(x).sum()
    worst = 0.0
    for q in (0.0, 1e-4, 0.01, 0.25, 0.5, 0.9, 0.99, 0.999, 1.0):
        exact = _order_statistic(x, q)
        got = whole.quantile(q)
        assert merged.quantile(q) == got  # merging in any order gives the same answer
        err = abs(got - exact)
        assert err <= alpha * abs(exact) * (1 + 1e-9) + (whole.min_value if exact == 0 else 0)
        worst = max(worst, err / abs(exact) if exact else 0.0)
    assert worst > alpha / 20, "a sketch that is exact here would not test its bound"
    with pytest.raises(tr.ParameterError):
        mc.QuantileSketch(0.0)
    with pytest.raises(tr.ParameterError):
        whole.merge(mc.QuantileSketch(1e-2))
    assert math.isnan(mc.QuantileSketch().quantile(0.5))


def test_dataset_rows_equal_the_in_memory_frame_bit_for_bit(written, frame):
    assert isinstance(written, mc.StudyResult) and written.complete
    assert written.rows == len(frame) == 2 * N
    pd.testing.assert_frame_equal(written.to_pandas(), frame)
    part = written.to_pandas(speed_kmh=150.0, samples=(250, 740))
    pd.testing.assert_frame_equal(
        part,
        frame[(frame.speed_kmh == 150.0) & frame["sample"].between(250, 739)].reset_index(
            drop=True
        ),
    )
    files = sorted(Path(written.path).glob("speed_kmh=*/chunk-*.parquet"))
    assert len(files) == 2 * (N // CHUNK)
    assert {f.parent.name for f in files} == {"speed_kmh=60.0", "speed_kmh=150.0"}
    assert written.bytes >= sum(f.stat().st_size for f in files)


def test_summaries_from_the_dataset_equal_the_frame(written, frame):
    limits = {"fz_h1_pp": 60.0, "fx_h1_pp": 25.0, "fz_pp": 100.0}
    a = mc.exceedance(written, limits)
    b = mc.exceedance(frame, limits)
    pd.testing.assert_frame_equal(a, b)  # exact counts
    for v, g in frame[frame.ok].groupby("speed_kmh"):
        row = a[(a.speed_kmh == v) & (a.output == "fz_h1_pp")].iloc[0]
        assert row["count"] == (g.fz_h1_pp > 60.0).sum() and row["n"] == len(g)
    qs = (0.001, 0.1, 0.5, 0.9, 0.99, 0.999)
    outs = ["fz_h1_pp", "fx_h1_pp", "fz_h2_pp", "fx_pp"]
    p = mc.percentiles(written, outs, q=qs)
    for _, row in p.iterrows():
        g = frame[frame.ok & (frame.speed_kmh == row.speed_kmh)]
        for c in outs:
            exact = _order_statistic(g[c].to_numpy(), row["quantile"])
            assert abs(row[c] - exact) <= 1e-3 * exact * (1 + 1e-9), (c, row["quantile"])
    s = written.summary.set_index(["speed_kmh", "output"])
    assert (
        s.loc[(150.0, "fz_h1_pp"), "exceed_count"]
        == b.set_index(["speed_kmh", "output"]).loc[(150.0, "fz_h1_pp"), "count"]
    )
    assert (s.n_ok == N).all() and (s.n_failed == 0).all()
    pd.testing.assert_frame_equal(
        mc.sensitivity(written, "fx_h1_pp", 150.0), mc.sensitivity(frame, "fx_h1_pp", 150.0)
    )
    counts, edges = mc.histogram_counts(written, "fz_h1_pp", 60.0, bins=30)
    ref, _ = np.histogram(frame[frame.speed_kmh == 60.0].fz_h1_pp, bins=edges)
    np.testing.assert_array_equal(counts, ref)
    assert counts.sum() == N
    fig = mc.histogram(written, "fz_h1_pp", 60.0, limit=60.0)
    assert fig.axes[0].get_title().endswith(f"({N} samples)")


def test_scanning_holds_at_most_one_part(study, tmp_path, monkeypatch):
    chunk = 20000
    mc.run(study, 5 * chunk, seed=8, chunk_size=chunk, out=tmp_path / "s", progress=False)
    seen = []
    original = dataset.StudyResult.batches

    def watched(self, columns, speed_kmh=None, filter=None, memory_pool=None):
        for b in original(self, columns, speed_kmh, filter, memory_pool):
            seen.append((len(next(iter(b.values()))), pa.total_allocated_bytes()))
            yield b

    monkeypatch.setattr(dataset.StudyResult, "batches", watched)
    base = pa.total_allocated_bytes()
    fresh = mc.StudyResult.open(tmp_path / "s")
    fresh.summary  # noqa: B018
    mc.exceedance(fresh, {"fz_h1_pp": 60.0})
    mc.sensitivity(fresh, "fz_h1_pp")
    assert len(seen) >= 3 * 2 * 5 and max(r for r, _ in seen) <= dataset.SCAN_ROWS < chunk
    # a chunk's rows in memory: chunk samples x speeds x columns x 8 bytes
    one_chunk = chunk * len(fresh.speeds_kmh) * len(fresh.column_names()) * 8
    held = max(m for _, m in seen) - base
    assert held < one_chunk, (held, one_chunk)


def test_run_with_out_returns_the_dataset_whatever_n(study, tmp_path):
    """With out= the answer is a StudyResult even for 50 samples (it was a DataFrame
    below 10**6 rows); without out= the same rows as a DataFrame."""
    small = mc.run(study, 50, seed=1, out=tmp_path / "a", progress=False)
    assert isinstance(small, mc.StudyResult) and small.rows == 50 * len(study.speeds_kmh)
    in_memory = mc.run(study, 50, seed=1, progress=False)
    assert isinstance(in_memory, pd.DataFrame)
    pd.testing.assert_frame_equal(small.to_pandas(), in_memory)
    assert isinstance(small.summary, pd.DataFrame)


def test_a_rerun_with_another_n_names_n_and_its_old_value(study, tmp_path):
    mc.run(study, 50, seed=1, out=tmp_path / "a", progress=False)
    for kwargs, name, old in (
        ({"n": 60, "seed": 1}, "n", "50"),
        ({"n": 50, "seed": 2}, "seed", "1"),
        ({"n": 50, "seed": 1, "chunk_size": 7}, "chunk_size", "10000"),
    ):
        with pytest.raises(tr.ParameterError) as info:
            mc.run(study, out=tmp_path / "a", progress=False, **kwargs)
        assert info.value.parameter == name
        assert str(info.value.allowed).startswith(old), info.value.allowed


def _snapshot(root):
    return {p: (p.stat().st_mtime_ns, p.read_bytes()) for p in Path(root).rglob("*") if p.is_file()}


def test_corrupt_or_foreign_parts_are_refused_and_nothing_is_overwritten(study, tmp_path):
    out = tmp_path / "s"
    mc.run(study, 1000, seed=3, chunk_size=250, out=out, progress=False)
    victim = out / "speed_kmh=60.0" / "chunk-000001.parquet"
    good = victim.read_bytes()

    def refused(why):
        before = _snapshot(out)
        with pytest.raises(tr.ParameterError) as info:
            mc.run(study, 1000, seed=3, chunk_size=250, out=out, progress=False)
        assert info.value.parameter == "out" and why in str(info.value)
        with pytest.raises(tr.ParameterError):
            mc.StudyResult.open(out)
        assert _snapshot(out) == before, "a refused dataset was modified"

    victim.write_bytes(good[: len(good) // 2])  # truncated
    refused("not a readable Parquet file")
    a, b = len(good) // 4, len(good) // 2
    victim.write_bytes(good[:a] + bytes(b - a) + good[b:])  # damaged pages, footer intact
    with pytest.raises(tr.ParameterError) as info:
        mc.StudyResult.open(out).to_pandas()  # found when the pages are read
    assert "corrupt" in str(info.value)
    pd.DataFrame({"sample": np.arange(250)}).to_parquet(victim)  # a foreign Parquet file
    refused("not written by tirering")
    other = tmp_path / "other"
    mc.run(study, 1000, seed=4, chunk_size=250, out=other, progress=False)
    victim.write_bytes((other / "speed_kmh=60.0" / "chunk-000001.parquet").read_bytes())
    refused("another study")
    victim.write_bytes((out / "speed_kmh=60.0" / "chunk-000002.parquet").read_bytes())
    refused("does not match its place")
    victim.write_bytes(good)
    (out / "speed_kmh=60.0" / "notes.txt").write_text("mine")
    refused("not part of a tirering study dataset")
    (out / "speed_kmh=60.0" / "notes.txt").unlink()
    pd.testing.assert_frame_equal(
        mc.run(study, 1000, seed=3, chunk_size=250, out=out, progress=False).to_pandas(),
        mc.run(study, 1000, seed=3, progress=False),
    )
    # a directory holding something else, a file, another run
    (tmp_path / "busy").mkdir()
    (tmp_path / "busy" / "thesis.tex").write_text("x")
    for path in (tmp_path / "busy", tmp_path / "busy" / "thesis.tex"):
        with pytest.raises(tr.ParameterError):
            mc.run(study, 10, out=path, progress=False)
    with pytest.raises(tr.ParameterError):
        mc.run(study, 1000, seed=5, chunk_size=250, out=out, progress=False)
    assert (tmp_path / "busy" / "thesis.tex").read_text() == "x"


def test_an_fsspec_url_is_a_place_to_write(study):
    url = "memory://tirering-test/study"
    r = mc.run(study, 300, seed=2, chunk_size=100, out=url, progress=False)
    assert isinstance(r, mc.StudyResult) and r.rows == 600
    pd.testing.assert_frame_equal(r.to_pandas(), mc.run(study, 300, seed=2, progress=False))
    assert mc.exceedance(url, {"fz_h1_pp": 60.0})["n"].tolist() == [300, 300]


def test_the_local_backend_does_not_import_dask(tmp_path):
    code = (
        "import sys, tirering.montecarlo as mc, test_montecarlo as t;"
        f"r = mc.run(mc.Study.from_dict(t.STUDY), 200, out=r'{tmp_path / 's'}',"
        " progress=False); mc.exceedance(r, {'fz_h1_pp': 1.0}); r.summary;"
        "print(sorted(m for m in sys.modules if m.split('.')[0] in ('dask', 'distributed')))"
    )
    env = {**os.environ, "PYTHONPATH": str(ROOT / "tests")}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


def test_dask_workers_write_and_the_client_sees_only_metadata(study, tmp_path, monkeypatch):
    from dask import distributed

    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        client.run(lambda: __import__("tirering.montecarlo"))  # warm the worker imports

        def forbidden(*a, **k):
            raise AssertionError("the client process evaluated or wrote a chunk")

        # in this (the client's) process only: the workers are other processes
        monkeypatch.setattr(runner, "evaluate_chunk", forbidden)
        monkeypatch.setattr(pq, "write_table", forbidden)
        chunk, n = 20000, 40000
        tracemalloc.start()
        r = mc.run(
            study, n, seed=6, chunk_size=chunk, out=tmp_path / "d", backend="dask",
            client=client, progress=False,
        )  # fmt: skip
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        monkeypatch.undo()
    one_chunk_in_memory = chunk * len(STUDY["speeds_kmh"]) * 25 * 8  # rows x ~25 columns
    assert peak < one_chunk_in_memory / 4, (peak, one_chunk_in_memory)
    assert isinstance(r, mc.StudyResult) and r.rows == 2 * n
    pd.testing.assert_frame_equal(r.to_pandas(), mc.run(study, n, seed=6, progress=False))


RESUME_SCRIPT = """
import sys
from tirering import montecarlo as mc
import test_montecarlo as t
kw = {}
if sys.argv[2] == "dask":
    from dask.distributed import Client, LocalCluster
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                           dashboard_address=None)
    kw = {"backend": "dask", "client": Client(cluster)}
mc.run(mc.Study.from_dict(t.STUDY), 20000, seed=9, chunk_size=250, out=sys.argv[1],
       progress=False, **kw)
"""


@pytest.mark.parametrize("backend", ["local", "dask"])
def test_kill_and_resume_loses_nothing_and_recomputes_only_unwritten_chunks(
    study, tmp_path, backend
):
    from dask import distributed

    out = tmp_path / "res"
    env = {**os.environ, "PYTHONPATH": str(ROOT / "tests")}
    proc = subprocess.Popen([sys.executable, "-c", RESUME_SCRIPT, str(out), backend], env=env)
    deadline = time.time() + 120
    while time.time() < deadline and len(list(out.glob("*/chunk-*.parquet"))) < 8:
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    before = {p: p.stat().st_mtime_ns for p in out.glob("*/chunk-*.parquet")}
    assert 8 <= len(before) < 160, "the run must be interrupted part-way"
    # a chunk written at one speed only is completed at the other, the first untouched
    half = out / "speed_kmh=150.0" / "chunk-000000.parquet"
    if half in before:
        half.unlink()
        del before[half]
    kw = {}
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        if backend == "dask":
            kw = {"backend": "dask", "client": client}
        df = mc.run(study, 20000, seed=9, chunk_size=250, out=out, progress=False, **kw).to_pandas()
    after = {p: p.stat().st_mtime_ns for p in out.glob("*/chunk-*.parquet")}
    assert len(after) == 160
    assert all(after[p] == t for p, t in before.items()), "a finished part was redone"
    assert not [p for p in out.rglob(".*") if p.is_file()], "temporary files left"
    reference = mc.run(study, 20000, seed=9, chunk_size=5000, progress=False)
    pd.testing.assert_frame_equal(df, reference)
    with pytest.raises(tr.ParameterError):
        mc.run(study, 20000, seed=10, chunk_size=250, out=out, progress=False)


def test_sensitivity_is_circular_for_angles_and_by_magnitude_for_signed_amplitudes():
    g = np.random.default_rng(3)
    n = 20000
    angle = g.uniform(0, 2 * np.pi, n)
    e = g.normal(0.0, 1.0, n)  # signed, zero-mean
    noise = g.uniform(0, 1, n)
    y = 3 * np.cos(angle - 0.3) + 2 * np.abs(e) + 0.1 * noise
    df = pd.DataFrame(
        {
            "sample": np.arange(n),
            "speed_kmh": 100.0,
            "runout_h1_angle": angle,
            "stiffness_variation_h1_amplitude": e,
            "unbalance_mass": noise,
            "fz_h1_pp": y,
            "ok": True,
            "error": "",
        }
    )
    s = mc.sensitivity(df, "fz_h1_pp").set_index("input").variance_share
    # shares from the closed form: Var(3 cos) = 4.5, Var(2|e|) = 4 (1 - 2/pi)
    var_a, var_e = 4.5, 4 * (1 - 2 / np.pi)
    total = var_a + var_e + 0.01 / 12
    assert s["runout_h1_angle"] == pytest.approx(var_a / total, abs=0.02)
    assert s["stiffness_variation_h1_amplitude"] == pytest.approx(var_e / total, abs=0.02)
    assert s["unbalance_mass"] < 0.01
    # what Spearman on the raw values would have said: next to nothing for both
    raw = df[["runout_h1_angle", "stiffness_variation_h1_amplitude", "fz_h1_pp"]].rank().corr()
    assert abs(raw.loc["stiffness_variation_h1_amplitude", "fz_h1_pp"]) < 0.05
    assert s.index[0] == "runout_h1_angle"
