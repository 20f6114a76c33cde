"""Fuzz test of the public API and the CLI (issue #7).

2,000 random cases (fixed seed; case i draws from its own stream seeded by (SEED, i))
over Tire fields, natural_frequencies, modal_coefficients, modal_block,
flexibility_matrix, solve_contact, load_deflection, static_state, steady_harmonics,
short simulate runs, Runout / Unbalance / StiffnessVariation, speed_sweep and CLI argv:
sizes and values within SPEC §8's bounds (small ones, to keep the run short) and
outside them, NaN, inf, huge, wrong types and numpy scalars. Every case must end in a
finite result, a ``ParameterError`` (with ``.parameter``, ``.value``, ``.allowed``) or a
``ConvergenceError`` (with finite ``.iterations`` and ``.residual``); the CLI must exit 0,
or 2 with one ``tirering: error:`` line. The cases run in a subprocess, so an abort or a
hang is detected (and named by its case) instead of ending the test run.

Run ``python tests/test_fuzz.py SEED START STOP`` to replay cases by hand.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import json
import math
import os
import selectors
import subprocess
import sys
import tempfile
import time
import traceback
from pathlib import Path
from typing import Any

import numpy as np

SEED = 20261216
N_CASES = 2000
#: A case running longer than this is a hang.
CASE_TIMEOUT = 60.0

# ---------------------------------------------------------------- value generators


def _bad(rng: np.random.Generator) -> Any:
    """A value no numeric parameter accepts (or accepts only when it happens to fit)."""
    pool: list[Any] = [
        math.nan,
        math.inf,
        -math.inf,
        np.float64("nan"),
        np.float32("inf"),
        -1.0,
        0.0,
        -1e-300,
        1e308,
        1e30,
        1e-300,
        5e-324,
        -(2**70),
        2**64 - 1,
        "4000",
        "",
        None,
        True,
        np.bool_(False),
        [1.0],
        (1.0, 2.0),
        {"a": 1},
        np.array([1.0, 2.0]),
        np.array([]),
        1 + 1j,
        object(),
    ]
    return pool[int(rng.integers(len(pool)))]


def _wrap(rng: np.random.Generator, v: float) -> Any:
    """``v`` as a Python float or one of the numpy scalar kinds."""
    kind = int(rng.integers(6))
    if kind == 1:
        return np.float64(v)
    if kind == 2:
        return np.float32(v)
    if kind == 3:
        return np.array(v)
    if kind == 4 and float(v).is_integer() and abs(v) < 2**62:
        return np.int64(int(v))
    return float(v)


def _wrap_int(rng: np.random.Generator, v: int) -> Any:
    kind = int(rng.integers(4))
    return [int(v), np.int64(v), np.int32(v) if abs(v) < 2**31 else int(v), np.array(v)][kind]


def _real(rng: np.random.Generator, lo: float, hi: float, p_bad: float, log: bool = False) -> Any:
    if rng.random() < p_bad:
        return _bad(rng)
    v = math.exp(rng.uniform(math.log(lo), math.log(hi))) if log else rng.uniform(lo, hi)
    return _wrap(rng, v)


def _int(rng: np.random.Generator, lo: int, hi: int, p_bad: float) -> Any:
    if rng.random() < p_bad:
        pool: list[Any] = [-1, 0, 10**12, 2**64 - 1, 2.5, 8.0, math.nan, "8", None, True]
        return pool[int(rng.integers(len(pool)))]
    return _wrap_int(rng, int(rng.integers(lo, hi + 1)))


# ---------------------------------------------------------------- case generators


def _tire(rng: np.random.Generator, tr: Any, p_bad: float = 0.0) -> Any:
    """The paper's tire, perhaps with a few fields scaled by up to +/-30 % (valid), or
    (with p_bad) a field set to a bad value (the construction must then refuse it)."""
    base = tr.Tire.paper_205_55r16()
    changes: dict[str, Any] = {}
    for _ in range(int(rng.integers(0, 3))):
        name = list(tr.FIELD_DOCS)[int(rng.integers(len(tr.FIELD_DOCS)))]
        changes[name] = _wrap(rng, getattr(base, name) * rng.uniform(0.7, 1.3))
    if rng.random() < p_bad:
        name = list(tr.FIELD_DOCS)[int(rng.integers(len(tr.FIELD_DOCS)))]
        changes[name] = _bad(rng)
    return base.replace(**changes) if changes else base


def _series(rng: np.random.Generator, cls: Any, scale: float, p_bad: float) -> Any:
    how = int(rng.integers(4))
    order = _int(rng, 1, 6, p_bad / 3)
    if how == 0:
        return cls.harmonic(
            _real(rng, 0.0, scale, p_bad / 3), _real(rng, -6.0, 6.0, p_bad / 3), order
        )
    if how == 1:
        return cls.harmonic(
            _real(rng, 0.0, scale, p_bad / 3),
            order=order,
            angle_deg=_real(rng, -720, 720, p_bad / 3),
        )
    if how == 2:
        m = int(rng.integers(1, 40)) if rng.random() > p_bad else int(rng.integers(0, 3))
        values = rng.normal(0.0, scale / 3, m)
        if rng.random() < p_bad:
            values = values + rng.choice([0.3, np.nan, np.inf, 1e3])
        return cls.samples(values, time_ordered=bool(rng.integers(2)))
    terms = [
        (_int(rng, 1, 8, p_bad / 4), _real(rng, 0.0, scale / 2, p_bad / 4), _real(rng, 0, 6, 0.0))
        for _ in range(int(rng.integers(1, 4)))
    ]
    return cls.harmonics(terms)


def _case_kw(rng: np.random.Generator, tr: Any, p_bad: float) -> dict[str, Any]:
    kw: dict[str, Any] = {}
    if rng.random() < 0.5:
        if rng.random() < 0.5:
            kw["unbalance"] = tr.Unbalance(_real(rng, 0.0, 0.05, p_bad), _real(rng, -6, 6, p_bad))
        else:
            kw["unbalance"] = tr.Unbalance(
                _real(rng, 0.0, 0.05, p_bad), angle_deg=_real(rng, -360, 360, p_bad)
            )
        kw["counterbalance"] = bool(rng.integers(2))
    if rng.random() < 0.6:
        kw["runout"] = _series(rng, tr.Runout, 0.6e-3, p_bad)
    if rng.random() < 0.3:
        kw["rim_runout"] = _series(rng, tr.Runout, 0.4e-3, p_bad)
        if rng.random() < 0.5:
            kw["mounting_angle"] = _real(rng, -6, 6, p_bad)
        else:
            kw["mounting_angle_deg"] = _real(rng, -360, 360, p_bad)
    if rng.random() < 0.3:
        kw["stiffness_variation"] = _series(rng, tr.StiffnessVariation, 0.05, p_bad)
    if rng.random() < p_bad / 2:
        kw["counterbalance"] = _bad(rng)
    return kw


#: Speeds (km/h) of valid fast-solver calls: the per-speed linear model is cached.
FAST_SPEEDS = (60.0, 120.0)


def _gen(rng: np.random.Generator, tr: Any, tmp: Path) -> tuple[str, Any]:
    """(kind, thunk) of one case."""
    r = rng.random()
    p_bad = 0.35
    if r < 0.10:
        return "tire", lambda: _tire(rng, tr, p_bad=0.6)
    if r < 0.20:

        def frequencies() -> Any:
            return tr.natural_frequencies(
                _tire(rng, tr, 0.1), n_max=_int(rng, 0, 60, p_bad), omega=_real(rng, 0, 300, p_bad)
            )

        return "natural_frequencies", frequencies
    if r < 0.25:
        return "modal_coefficients", lambda: tr.modal_coefficients(
            _tire(rng, tr, 0.1), n_max=_int(rng, 0, 60, p_bad), omega=_real(rng, 0, 300, p_bad)
        )
    if r < 0.35:
        return "modal_block", lambda: tr.modal_block(
            _tire(rng, tr, 0.1),
            _real(rng, -3.2, 3.2, p_bad),
            _real(rng, 0, 300, p_bad),
            n_min=_int(rng, 0, 10, p_bad / 2),
            n_max=_int(rng, 8, 200, p_bad / 2),
        )
    if r < 0.40:
        ok = rng.random() > 0.6
        return "flexibility_matrix", lambda: tr.flexibility_matrix(
            tr.Tire.paper_205_55r16(),
            _real(rng, 0, 200, 0.0 if ok else p_bad),
            n_max=_int(rng, 8, 60, 0.0 if ok else p_bad),
            window=_real(rng, 0.05, 0.3, 0.0 if ok else p_bad),
            node_spacing=_real(rng, 3e-3, 5e-3, 0.0 if ok else p_bad),
        )
    if r < 0.50:
        ok = rng.random() > 0.7  # a valid solve costs ~0.1 s: keep them few
        q = 0.0 if ok else 0.5
        kw: dict[str, Any] = {
            "n_max": _int(rng, 8, 120, q),
            "window": _real(rng, 0.25, 0.6, q),
            "node_spacing": _real(rng, 2.5e-3, 5e-3, q),
        }
        if rng.random() < 0.5:
            kw["omega"] = _real(rng, 0, 150, q)
        elif rng.random() < 0.5:
            kw["speed_kmh"] = _real(rng, 5, 250, q)
        if rng.random() < 0.2:
            kw["max_iterations"] = _int(rng, 1, 60, q)
        if rng.random() < 0.2:
            kw["method"] = ["newton", "substitution", "magic", None][int(rng.integers(4))]
        if rng.random() < 0.8:
            load = _real(rng, 300.0, 9000.0, q)
            return "solve_contact", lambda: tr.solve_contact(_tire(rng, tr, q / 4), load, **kw)
        return "solve_contact", lambda: tr.solve_contact(
            _tire(rng, tr, q / 4), loaded_radius=_real(rng, 0.31, 0.332, q), **kw
        )
    if r < 0.53:
        ok = rng.random() > 0.7
        q = 0.0 if ok else 0.6
        loads = [_real(rng, 1000, 6000, q) for _ in range(int(rng.integers(1, 3)))]
        return "load_deflection", lambda: tr.load_deflection(
            tr.Tire.paper_205_55r16(), loads, step=_real(rng, 1e-6, 1e-4, q / 2), node_spacing=4e-3
        )
    if r < 0.58:
        ok = rng.random() > 0.7
        q = 0.0 if ok else 0.6
        return "static_state", lambda: tr.static_state(
            tr.Tire.paper_205_55r16(),
            _real(rng, 1000, 7000, q),
            0.0 if ok else _real(rng, 0, 200, q),
            n_max=_int(rng, 8, 100, q / 2),
            node_spacing=_real(rng, 3e-3, 5e-3, q / 2),
        )
    if r < 0.73:
        ok = rng.random() > 0.3
        speed = FAST_SPEEDS[int(rng.integers(2))] if ok else _real(rng, 0, 500, 0.7)
        return "steady_harmonics", lambda: tr.steady_harmonics(
            tr.Tire.paper_205_55r16(),
            speed,
            4000.0 if ok else _real(rng, 1000, 7000, 0.5),
            n_harmonics=_int(rng, 1, 12, 0.0 if ok else 0.4),
            **_case_kw(rng, tr, 0.1 if ok else p_bad),
        )
    if r < 0.78:
        # short time-stepping runs: a valid one costs about a second, so they are rare
        ok = rng.random() < 0.03
        q = 0.0 if ok else 0.5
        return "simulate", lambda: tr.simulate(
            tr.Tire.paper_205_55r16(),
            _real(rng, 60, 140, q),
            4000.0 if ok else _real(rng, 1000, 7000, q),
            dt=None if ok or rng.random() < 0.5 else _real(rng, 1e-5, 1e-4, q),
            revolutions=_int(rng, 1, 1, q),
            max_revolutions=_int(rng, 2, 4, q),
            n_harmonics=_int(rng, 1, 5, q),
            node_spacing=_real(rng, 3e-3, 4e-3, q) if rng.random() < 0.3 else 0.002,
            n_max=_int(rng, 40, 100, q) if rng.random() < 0.3 else 100,
            **_case_kw(rng, tr, 0.0 if ok else p_bad),
        )
    if r < 0.86:
        what = int(rng.integers(3))
        if what == 0:
            return "Unbalance", lambda: tr.Unbalance(
                _real(rng, 0, 1, p_bad), _real(rng, -6, 6, p_bad), _real(rng, 0.2, 0.4, p_bad / 2)
            )
        cls, scale = (tr.Runout, 0.5e-3) if what == 1 else (tr.StiffnessVariation, 0.1)
        return cls.__name__, lambda: _series(rng, cls, scale, p_bad)
    if r < 0.90:
        ok = rng.random() > 0.3
        speeds: Any = [FAST_SPEEDS[int(rng.integers(2))] for _ in range(int(rng.integers(1, 3)))]
        if not ok:
            speeds = [_real(rng, 1, 500, 0.5) for _ in range(int(rng.integers(0, 3)))]
            if rng.random() < 0.2:
                speeds = _bad(rng)
        return "speed_sweep", lambda: tr.speed_sweep(
            tr.Tire.paper_205_55r16(),
            speeds,
            4000.0,
            method="fast" if ok or rng.random() < 0.8 else "time",
            n_harmonics=_int(rng, 1, 8, 0.0 if ok else 0.3),
            progress=False,
            **_case_kw(rng, tr, 0.1 if ok else p_bad),
        )
    return "cli", lambda: _cli(rng, tmp)


def _token(rng: np.random.Generator) -> str:
    pool = ["nan", "inf", "-inf", "-1", "0", "1e6", "1e308", "abc", "", "2.5", "--", "-5e-3"]
    return pool[int(rng.integers(len(pool)))]


def _cli(rng: np.random.Generator, tmp: Path) -> tuple[int, str, str]:
    """Run ``main`` on a random argv; returns (status, stdout, stderr)."""
    from tirering.cli import main

    files = {
        "missing": str(tmp / "missing.toml"),
        "empty": str(tmp / "empty.toml"),
        "garbage": str(tmp / "garbage.toml"),
        "folder": str(tmp),
        "tir": str(tmp / "empty.tir"),
        "csv": str(tmp / "out.csv"),
        "badcsv": str(tmp / "no" / "out.csv"),
    }
    cmd = ["frequencies", "contact", "harmonics", "reproduce", "montecarlo", "nonsense", ""][
        int(rng.integers(7))
    ]
    argv = [cmd] if cmd else []
    bad_given = False

    def value(good: str) -> str:
        nonlocal bad_given
        if rng.random() < 0.4:
            bad_given = True
            return _token(rng)
        return good

    if cmd == "frequencies":
        argv += ["--n-max", value(str(int(rng.integers(0, 40))))]
        argv += ["--speed-kmh", value(f"{rng.uniform(0, 380):.3g}")]
    elif cmd == "contact":
        argv += ["--load", value(f"{rng.uniform(1000, 7000):.4g}")]
        if rng.random() < 0.5:
            argv += ["--speed-kmh", value(f"{rng.uniform(0, 200):.3g}")]
    elif cmd == "harmonics":
        argv += ["--method", "fast" if rng.random() < 0.9 else value("magic"), "--quiet"]
        argv += ["--speeds", value(",".join(str(FAST_SPEEDS[int(rng.integers(2))]) for _ in "ab"))]
        argv += ["--runout-mm", value(f"{rng.uniform(0, 1):.3g}")]
        if rng.random() < 0.5:
            argv += ["--unbalance-kg", value(f"{rng.uniform(0, 0.05):.3g}")]
            argv += ["--unbalance-angle-deg", value(f"{rng.uniform(-360, 360):.3g}")]
        if rng.random() < 0.3:
            argv += ["--orders", value(str(int(rng.integers(1, 8))))]
        if rng.random() < 0.3:
            argv += ["--csv", files["csv" if rng.random() < 0.5 else "badcsv"]]
    elif cmd == "reproduce":  # never a valid (minutes-long) run: always one mistake
        bad_speed = ["nan", "inf", "-1", "0", "1e6", "abc", "", "--"][int(rng.integers(8))]
        argv += ["--out", str(tmp / "repro"), "--quiet", "--speeds", bad_speed + ",10"]
        bad_given = True
    elif cmd == "montecarlo":
        argv += [files["missing"], "--out", files["csv"]]
        bad_given = True
    if rng.random() < 0.3:
        key = list(files)[int(rng.integers(5))]
        argv += ["--tire", files[key]]
        bad_given = True
    if rng.random() < 0.1:
        argv += ["--bogus", _token(rng)]
        bad_given = True
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = main(argv)
    return status, out.getvalue(), err.getvalue()


# ---------------------------------------------------------------- outcome checks


def _non_finite(obj: Any, path: str = "result", depth: int = 0) -> str | None:
    """Where a NaN/inf hides in a result, or None."""
    import pandas as pd

    if depth > 6:
        return None
    if isinstance(obj, bool | str | bytes | type(None)):
        return None
    if isinstance(obj, int | float | np.number):
        return None if math.isfinite(float(obj)) else path
    if isinstance(obj, np.ndarray):
        if obj.dtype.kind in "fc" and not np.all(np.isfinite(obj)):
            return path
        return None
    if isinstance(obj, pd.DataFrame):
        num = obj.select_dtypes("number")
        bad = [c for c in num.columns if not np.all(np.isfinite(num[c].to_numpy(float)))]
        return f"{path}[{bad[0]!r}]" if bad else None
    if isinstance(obj, dict):
        for k, v in obj.items():
            where = _non_finite(v, f"{path}[{k!r}]", depth + 1)
            if where:
                return where
        return None
    if isinstance(obj, list | tuple):
        for i, v in enumerate(obj):
            where = _non_finite(v, f"{path}[{i}]", depth + 1)
            if where:
                return where
        return None
    if dataclasses.is_dataclass(obj):
        for f in dataclasses.fields(obj):
            where = _non_finite(getattr(obj, f.name), f"{path}.{f.name}", depth + 1)
            if where:
                return where
        return None
    return None


def _outcome(kind: str, thunk: Any, tr: Any) -> str:
    """'ok', 'ParameterError', 'ConvergenceError' or 'BAD: ...'."""
    try:
        result = thunk()
    except tr.ParameterError as e:
        for attr in ("parameter", "value", "allowed"):
            if not hasattr(e, attr):
                return f"BAD: ParameterError without .{attr}: {e}"
        if not isinstance(e.parameter, str) or not e.parameter or not isinstance(e.allowed, str):
            return f"BAD: ParameterError with parameter={e.parameter!r} allowed={e.allowed!r}"
        return "ParameterError"
    except tr.ConvergenceError as e:
        its, res = getattr(e, "iterations", None), getattr(e, "residual", None)
        if not isinstance(its, int) or not isinstance(res, float) or not math.isfinite(res):
            return f"BAD: ConvergenceError with iterations={its!r} residual={res!r}: {e}"
        return "ConvergenceError"
    except Exception as e:  # anything else is a defect
        tb = traceback.format_exc(limit=-3).replace("\n", " | ")
        return f"BAD: {type(e).__name__}: {e} :: {tb}"
    if kind == "cli":
        status, out, err = result
        if status == 0:
            return "ok"
        lines = err.strip().splitlines()
        if status != 2 or len(lines) != 1 or not lines[0].startswith("tirering: error: "):
            return f"BAD: cli status {status}, stderr {err!r}"
        if out:
            return f"BAD: cli printed to stdout before its error: {out[:200]!r}"
        return "ParameterError"
    where = _non_finite(result)
    return f"BAD: non-finite value at {where}" if where else "ok"


def _worker(seed: int, start: int, stop: int) -> None:
    """Run cases start..stop-1, printing ``START i`` before and a JSON line after each."""
    import warnings

    import tirering as tr

    warnings.simplefilter("ignore")
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        (tmp / "empty.toml").write_text("")
        (tmp / "garbage.toml").write_bytes(b"\xff\xfe[tire\x00 = ")
        (tmp / "empty.tir").write_text("")
        for i in range(start, stop):
            print(f"START {i}", flush=True)
            rng = np.random.default_rng([seed, i])
            t0 = time.perf_counter()
            try:
                kind, thunk = _gen(rng, tr, tmp)
            except tr.ParameterError:  # the inputs of the case were refused while built
                kind, thunk = "build", lambda: None
            except Exception as e:
                kind, thunk = "build", lambda e=e: (_ for _ in ()).throw(e)
            outcome = _outcome(kind, thunk, tr)
            line = {"i": i, "kind": kind, "outcome": outcome, "s": time.perf_counter() - t0}
            print(json.dumps(line), flush=True)


# ---------------------------------------------------------------- the test


def _run_cases(seed: int, n: int) -> tuple[list[dict[str, Any]], list[str]]:
    """Run n cases in subprocesses; restart after an abort or a hang."""
    done: list[dict[str, Any]] = []
    problems: list[str] = []
    start = 0
    env = dict(os.environ, PYTHONFAULTHANDLER="1")
    while start < n:
        proc = subprocess.Popen(
            [sys.executable, __file__, str(seed), str(start), str(n)],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=env,
        )
        assert proc.stdout is not None
        sel = selectors.DefaultSelector()
        sel.register(proc.stdout, selectors.EVENT_READ)
        current: int | None = None
        deadline = time.monotonic() + CASE_TIMEOUT + 30.0  # import time on the first case
        hung = False
        while True:
            if not sel.select(timeout=max(0.0, deadline - time.monotonic())):
                hung = True
                proc.kill()
                break
            line = proc.stdout.readline()
            if not line:
                break
            if line.startswith("START "):
                current = int(line.split()[1])
                deadline = time.monotonic() + CASE_TIMEOUT
                continue
            rec = json.loads(line)
            done.append(rec)
            current = None
        proc.wait()
        err = proc.stderr.read() if proc.stderr else ""
        if current is None:
            if proc.returncode != 0:
                problems.append(f"worker ended with status {proc.returncode}: {err[-2000:]}")
            break
        what = f"hang (> {CASE_TIMEOUT:.0f} s)" if hung else f"abort (status {proc.returncode})"
        problems.append(f"case {current}: {what}: {err[-2000:]}")
        start = current + 1
    return done, problems


def test_fuzz_public_api_and_cli():
    done, problems = _run_cases(SEED, N_CASES)
    bad = [
        f"case {r['i']} ({r['kind']}): {r['outcome']}"
        for r in done
        if r["outcome"].startswith("BAD")
    ]
    assert not problems and not bad, "\n".join(problems + bad[:30])
    assert len(done) == N_CASES
    # the cases exercise both sides: results and refusals of every kind
    kinds: dict[str, set[str]] = {}
    for r in done:
        kinds.setdefault(r["kind"], set()).add(r["outcome"])
    for kind in ("natural_frequencies", "modal_block", "solve_contact", "steady_harmonics", "cli"):
        assert {"ok", "ParameterError"} <= kinds[kind], (kind, kinds[kind])
    for kind in ("tire", "simulate", "speed_sweep", "static_state", "flexibility_matrix"):
        assert "ParameterError" in kinds[kind] and len(kinds[kind]) >= 1, (kind, kinds[kind])
    assert "ok" in kinds["simulate"] or "ConvergenceError" in kinds["simulate"]


if __name__ == "__main__":
    _worker(int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]))
