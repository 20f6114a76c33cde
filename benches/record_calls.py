"""Bit-identity recorder: a fixed set of public-API calls of tirering, every returned
number kept, so two builds can be compared bit for bit.

    python record_calls.py --out answers.pkl            # record (about 2-3 min, 1 core)
    python record_calls.py --compare old.pkl new.pkl    # per call: identical or first diff
    python record_calls.py --list                       # the call ids

A call's result is flattened into ``{path: value}`` (numbers and arrays as numpy arrays,
DataFrames as their columns plus the column names, dataclass-like results by their
public fields, harmonic results by ``summary()`` and ``harmonics(s)``); a raised
ParameterError / ConvergenceError is recorded as its type, ``.parameter``, ``.value``
and ``.allowed``. Wall-clock fields (``seconds``, ``stepping_seconds``) are left out.
Keys present in only one file are reported as "new" / "gone" and are not failures;
within a call, sub-keys present in only one file (an added output such as ``fy``) are
reported as added, not as a difference. Exit status 1 when a common key differs.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import pickle
import sys
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

SKIP = {"seconds", "stepping_seconds"}
ROOT = Path(__file__).resolve().parent


def _tir_path() -> Path:
    for base in (Path.cwd(), ROOT.parent / "main", Path("/work/main")):
        p = base / "tests" / "data" / "MagicFormula61_Parameters.tir"
        if p.is_file():
            return p
    raise SystemExit("tests/data/MagicFormula61_Parameters.tir not found (run from a checkout)")


# ---------------------------------------------------------------- flattening


def flat(obj: Any, prefix: str = "", out: dict[str, Any] | None = None) -> dict[str, Any]:
    """``obj`` as {path: numpy array | str}."""
    out = {} if out is None else out
    key = prefix or "."
    if obj is None:
        out[key] = "None"
    elif isinstance(obj, str):
        out[key] = "str:" + obj
    elif isinstance(obj, bool | np.bool_ | int | float | np.number | complex):
        out[key] = np.asarray(obj)
    elif isinstance(obj, np.ndarray):
        if obj.dtype.kind not in "biufcmM":
            for i, v in enumerate(obj.ravel()):
                flat(v, f"{prefix}[{i}]", out)
            out[key + "#shape"] = np.asarray(obj.shape)
        else:
            out[key] = obj.copy()
    elif isinstance(obj, pd.DataFrame):
        out[key + "#columns"] = "str:" + repr([str(c) for c in obj.columns])
        out[key + "#index"] = "str:" + repr(list(obj.index)[:5]) + f" n={len(obj)}"
        for c in obj.columns:
            if str(c) in SKIP:
                continue
            arr = obj[c].to_numpy()
            if arr.dtype.kind in "biufcmM":
                out[f"{prefix}.{c}"] = arr.copy()
            else:  # strings, objects, categoricals: compared by their repr
                out[f"{prefix}.{c}"] = "str:" + repr(list(arr))
    elif isinstance(obj, pd.Series):
        flat(obj.to_frame(), prefix, out)
    elif hasattr(obj, "summary") and hasattr(obj, "harmonics") and hasattr(obj, "speed_kmh"):
        # SimulationResult / SteadyHarmonics: the public view only
        flat(obj.summary(), prefix + ".summary", out)
        for s in ("fz", "fx", "my"):
            flat(obj.harmonics(s), f"{prefix}.harmonics_{s}", out)
        if dataclasses.is_dataclass(obj):
            for f in dataclasses.fields(obj):
                if not f.name.startswith("_") and f.name not in SKIP:
                    flat(getattr(obj, f.name), f"{prefix}.{f.name}", out)
    elif dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        out[key + "#type"] = "str:" + type(obj).__name__
        for f in dataclasses.fields(obj):
            if not f.name.startswith("_") and f.name not in SKIP:
                flat(getattr(obj, f.name), f"{prefix}.{f.name}", out)
    elif isinstance(obj, Mapping):
        for k, v in obj.items():
            if str(k) not in SKIP:
                flat(v, f"{prefix}[{k!r}]", out)
    elif isinstance(obj, list | tuple):
        out[key + "#len"] = np.asarray(len(obj))
        for i, v in enumerate(obj):
            flat(v, f"{prefix}[{i}]", out)
    elif isinstance(obj, BaseException):
        out[key + "#exception"] = "str:" + type(obj).__name__
        out[key + "#message"] = "str:" + str(obj)
        for a in ("parameter", "value", "allowed", "reason", "iterations", "residual"):
            if hasattr(obj, a):
                out[f"{key}.{a}"] = "str:" + repr(getattr(obj, a))
    else:
        out[key] = "str:" + repr(obj)
    return out


# ---------------------------------------------------------------- the calls


def calls() -> list[tuple[str, Callable[[], Any]]]:
    import tirering as tr
    import tirering.montecarlo as mc
    from tirering import Runout, StiffnessVariation, Unbalance

    paper = tr.Tire.paper_205_55r16()
    soft = paper.replace(k_tread_n=paper.k_tread_n * 0.7, EI=paper.EI * 1.5)
    stiff = paper.replace(k_u=paper.k_u * 1.3, k_v=paper.k_v * 0.8, p0=paper.p0 * 1.1)
    damped = paper.replace(c_u=paper.c_u * 2.0 + 1.0, zeta_bz=paper.zeta_bz * 1.5)
    tires = {"paper": paper, "soft": soft, "stiff": stiff, "damped": damped}
    c: list[tuple[str, Callable[[], Any]]] = []

    def add(name: str, f: Callable[[], Any]) -> None:
        c.append((name, f))

    # -- tires and modal
    for tn, t in tires.items():
        add(f"tire.{tn}", lambda t=t: t)
        add(f"tire.{tn}.to_toml", lambda t=t: t.to_toml())
    add("tire.from_tir.nofit", lambda: tr.Tire.from_tir(_tir_path(), fit=False))
    for tn, t in tires.items():
        add(f"natural_frequencies.{tn}", lambda t=t: tr.natural_frequencies(t))
        add(f"natural_frequencies.{tn}.omega80", lambda t=t: tr.natural_frequencies(t, 8, 80.0))
        add(f"modal_coefficients.{tn}", lambda t=t: tr.modal_coefficients(t, 12, 30.0))
        add(f"point_load_stiffness.{tn}", lambda t=t: tr.point_load_stiffness(t))
    add("flexibility_matrix.0", lambda: tr.flexibility_matrix(paper))
    add("flexibility_matrix.w50", lambda: tr.flexibility_matrix(paper, 50.0, n_max=40))
    add(
        "flexibility_matrix.win", lambda: tr.flexibility_matrix(soft, window=0.6, node_spacing=4e-3)
    )
    add("modal_block.0", lambda: tr.modal_block(paper, 0.01))
    add("modal_block.w", lambda: tr.modal_block(stiff, 0.02, 60.0, n_min=1, n_max=30))
    add("min_drum_radius", lambda: tr.min_drum_radius(paper))

    # -- contact
    for tn, t in tires.items():
        for load in (1500.0, 4000.0, 7000.0):
            add(f"contact.{tn}.{load:g}", lambda t=t, load=load: tr.solve_contact(t, load))
    for load in (2000.0, 4000.0, 6500.0):
        for v in (30.0, 100.0, 160.0):
            add(
                f"contact.speed.{load:g}.{v:g}",
                lambda load=load, v=v: tr.solve_contact(paper, load, speed_kmh=v),
            )
    for w in (20.0, 60.0, 120.0):
        add(f"contact.omega.{w:g}", lambda w=w: tr.solve_contact(paper, 4000.0, omega=w))
    for lr in (0.300, 0.305, 0.310):
        add(f"contact.lr.{lr:g}", lambda lr=lr: tr.solve_contact(paper, loaded_radius=lr))
        add(
            f"contact.lr.{lr:g}.v80",
            lambda lr=lr: tr.solve_contact(paper, loaded_radius=lr, speed_kmh=80.0),
        )
    add("contact.drum.lsu", lambda: tr.solve_contact(paper, 4000.0, machine=tr.Machine.lsu()))
    add(
        "contact.drum.hsu.v",
        lambda: tr.solve_contact(paper, 5000.0, speed_kmh=100.0, machine=tr.Machine.hsu()),
    )
    add("contact.drum.r1", lambda: tr.solve_contact(paper, 4000.0, drum_radius=1.0, omega=50.0))
    add(
        "contact.drum.lr",
        lambda: tr.solve_contact(paper, loaded_radius=0.305, drum_radius=tr.LSU_DRUM_RADIUS),
    )
    add(
        "contact.machine.load",
        lambda: tr.solve_contact(paper, machine=tr.Machine.flat(load=3500.0)),
    )
    add(
        "contact.reverse",
        lambda: tr.solve_contact(paper, 4000.0, speed_kmh=60.0, direction="reverse"),
    )
    add(
        "contact.reverse.drum",
        lambda: tr.solve_contact(paper, 4000.0, omega=40.0, machine=tr.Machine.lsu("reverse")),
    )
    add("contact.window", lambda: tr.solve_contact(paper, 4000.0, window=0.6))
    add("contact.spacing", lambda: tr.solve_contact(paper, 4000.0, node_spacing=3e-3))
    add("contact.nmax", lambda: tr.solve_contact(paper, 4000.0, n_max=60))
    add(
        "contact.nmax.win",
        lambda: tr.solve_contact(soft, 5000.0, n_max=80, window=0.5, node_spacing=4e-3),
    )
    add("contact.re", lambda: tr.solve_contact(paper, 4000.0, omega=50.0, effective_radius=0.31))
    add("contact.tread_moment", lambda: tr.solve_contact(paper, 4000.0, tread_moment=False))
    add("contact.tol", lambda: tr.solve_contact(paper, 4000.0, tol=1e-6, max_iterations=80))
    add(
        "contact.substitution",
        lambda: tr.solve_contact(
            paper.replace(k_tread_n=paper.k_tread_n * 0.01, k_tread_t=paper.k_tread_t * 0.01),
            3000.0,
            method="substitution",
        ),
    )
    add("contact.frame", lambda: tr.solve_contact(paper, 4000.0).to_frame())
    add("contact.derived", lambda: _derived(tr.solve_contact(paper, 3000.0, speed_kmh=50.0)))

    # -- load-deflection, tread law
    add("load_deflection.paper", lambda: tr.load_deflection(paper))
    add("load_deflection.soft.w", lambda: tr.load_deflection(soft, (2000.0, 5000.0), omega=40.0))
    add(
        "load_deflection.drum",
        lambda: tr.load_deflection(paper, (3000.0,), machine=tr.Machine.lsu()),
    )
    add(
        "load_deflection.opts",
        lambda: tr.load_deflection(stiff, (4000.0,), step=2e-5, window=0.6, n_max=50),
    )
    phi = np.linspace(-0.2, 0.2, 41)
    add("tread.flat", lambda: tr.tread_kinematics(paper, phi, 0.30, 0.305))
    add("tread.drum", lambda: tr.tread_kinematics(paper, phi, 0.30, 0.305, drum_radius=0.854))
    add(
        "tread.ring",
        lambda: tr.tread_kinematics(
            soft, phi.reshape(1, -1), 0.301, 0.306, u_b=1e-3 * phi, v_b=2e-4, beta=1e-3 * phi**2
        ),
    )
    add("tread.scalar", lambda: tr.tread_kinematics(paper, 0.05, 0.30, 0.305))

    # -- static state
    for tn, t in tires.items():
        add(f"static.{tn}", lambda t=t: tr.static_state(t, 4000.0))
    add("static.v100", lambda: tr.static_state(paper, 5000.0, 100.0))
    add("static.drum", lambda: tr.static_state(paper, 4000.0, 60.0, machine=tr.Machine.lsu()))
    add("static.reverse", lambda: tr.static_state(paper, 4000.0, 60.0, direction="reverse"))
    add("static.opts", lambda: tr.static_state(paper, 3000.0, 30.0, n_max=50, window=0.6))
    add("static.items", lambda: {k: tr.static_state(paper, 3500.0)[k] for k in ("speed", "load")})

    # -- non-uniformity objects
    ru = Runout.harmonic(1e-4, 0.3) + Runout.harmonic(5e-5, 1.0, 2)
    sv = StiffnessVariation.harmonic(0.02, 1.5)
    rim = Runout.harmonic(6e-5, -0.7)
    theta = np.linspace(0.0, 2 * np.pi, 72, endpoint=False)
    samples = Runout.samples(1e-4 * np.cos(theta - 0.4) + 3e-5 * np.sin(3 * theta))
    add("runout.eval", lambda: ru(theta))
    add("runout.samples", lambda: (samples.cos, samples.sin, samples.deviation()))
    add("runout.amplitude", lambda: [ru.amplitude(k) for k in (1, 2, 3)])
    add("sv.eval", lambda: sv(theta))
    add("case", lambda: tr.Case(Unbalance(0.01, 0.5), True, ru, sv, rim, mounting_angle_deg=30.0))

    # -- time stepping (short runs)
    short = {"revolutions": 3, "max_revolutions": 60}
    ub = Unbalance(0.02, 0.4)
    sims = {
        "unb60": dict(speed_kmh=60.0, unbalance=ub),
        "unb120": dict(speed_kmh=120.0, unbalance=Unbalance(0.015, 1.0)),
        "cb90": dict(speed_kmh=90.0, unbalance=ub, counterbalance=True),
        "runout80": dict(speed_kmh=80.0, runout=ru),
        "samples100": dict(speed_kmh=100.0, runout=samples),
        "rim70": dict(speed_kmh=70.0, rim_runout=rim, mounting_angle=0.8),
        "rimdeg": dict(speed_kmh=70.0, rim_runout=rim, runout=ru, mounting_angle_deg=45.0),
        "sv90": dict(speed_kmh=90.0, stiffness_variation=sv),
        "drum80": dict(speed_kmh=80.0, unbalance=ub, runout=ru, machine=tr.Machine.lsu()),
        "reverse80": dict(speed_kmh=80.0, runout=ru, unbalance=ub, direction="reverse"),
        "static_start": dict(speed_kmh=100.0, unbalance=ub, start="static", revolutions=3),
        "nocontact": dict(speed_kmh=60.0, unbalance=ub, contact=False),
        "dt": dict(speed_kmh=60.0, unbalance=ub, dt=5e-5),
        "load6k": dict(speed_kmh=100.0, runout=ru, load=6000.0),
        "soft": dict(speed_kmh=90.0, unbalance=ub, tire=soft),
    }
    for name, kw in sims.items():
        kw = {**short, **kw}
        t = kw.pop("tire", paper)
        v = kw.pop("speed_kmh")
        add(f"simulate.{name}", lambda t=t, v=v, kw=kw: tr.simulate(t, v, **kw))
    add(
        "simulate_cases",
        lambda: tr.simulate_cases(
            paper,
            90.0,
            [
                tr.Case(unbalance=ub),
                tr.Case(runout=ru),
                tr.Case(runout=Runout.harmonic(0.013, 0.0)),  # refused: beyond h0
                tr.Case(stiffness_variation=sv, rim_runout=rim, mounting_angle=1.0),
            ],
            **short,
        ),
    )

    # -- fast solver
    speeds = (20.0, 50.0, 80.0, 110.0, 140.0, 170.0, 200.0)
    cases = {
        "unb": dict(unbalance=ub),
        "cb": dict(unbalance=ub, counterbalance=True),
        "ru": dict(runout=ru),
        "samples": dict(runout=samples),
        "sv": dict(stiffness_variation=sv),
        "rim": dict(rim_runout=rim, mounting_angle=0.9),
        "all": dict(unbalance=ub, runout=ru, stiffness_variation=sv, rim_runout=rim),
    }
    for cn, kw in cases.items():
        for v in speeds:
            add(
                f"steady.{cn}.{v:g}", lambda v=v, kw=kw: tr.steady_harmonics(paper, v, 4000.0, **kw)
            )
    for tn, t in tires.items():
        add(f"steady.{tn}.all", lambda t=t: tr.steady_harmonics(t, 100.0, **cases["all"]))
    for load in (2500.0, 6000.0):
        add(
            f"steady.load{load:g}",
            lambda load=load: tr.steady_harmonics(paper, 90.0, load, **cases["all"]),
        )
    add("steady.nh", lambda: tr.steady_harmonics(paper, 90.0, n_harmonics=4, **cases["all"]))
    add(
        "steady.drum",
        lambda: tr.steady_harmonics(paper, 90.0, machine=tr.Machine.lsu(), **cases["all"]),
    )
    add(
        "steady.hsu",
        lambda: tr.steady_harmonics(paper, 150.0, drum_radius=tr.HSU_DRUM_RADIUS, **cases["ru"]),
    )
    add(
        "steady.reverse",
        lambda: tr.steady_harmonics(paper, 90.0, direction="reverse", **cases["all"]),
    )
    add(
        "steady.reverse.drum",
        lambda: tr.steady_harmonics(paper, 90.0, machine=tr.Machine.lsu("reverse"), **cases["all"]),
    )
    add(
        "steady.deg",
        lambda: tr.steady_harmonics(paper, 90.0, rim_runout=rim, mounting_angle_deg=60.0),
    )

    # -- sweeps
    add(
        "sweep.fast",
        lambda: tr.speed_sweep(
            paper, [40, 80, 120, 160], method="fast", progress=False, **cases["all"]
        ),
    )
    add(
        "sweep.fast.cases",
        lambda: tr.speed_sweep(
            paper,
            [60, 130],
            method="fast",
            progress=False,
            cases={
                "a": tr.Case(unbalance=ub),
                "b": tr.Case(runout=ru),
                "bad": tr.Case(runout=Runout.harmonic(0.013, 0)),
            },
        ),
    )
    add(
        "sweep.fast.drum",
        lambda: tr.speed_sweep(
            paper, [70, 140], method="fast", machine=tr.Machine.lsu(), progress=False, runout=ru
        ),
    )
    add(
        "sweep.time",
        lambda: tr.speed_sweep(
            paper, [60, 100], method="time", progress=False, unbalance=ub, **short
        ),
    )
    add(
        "sweep.time.cases",
        lambda: tr.speed_sweep(
            paper,
            [80],
            progress=False,
            cases={"u": tr.Case(unbalance=ub), "r": tr.Case(runout=ru)},
            **short,
        ),
    )

    # -- identify on synthetic data (the fast solver's own harmonics)
    def synthetic(orders: tuple[int, ...] = (1,), mount: float = 0.0) -> pd.DataFrame:
        rows = []
        truth = dict(
            unbalance=Unbalance(0.015, 1.0),
            runout=Runout.harmonic(2e-4, 0.3) + Runout.harmonic(8e-5, 0.9, 2),
            stiffness_variation=StiffnessVariation.harmonic(0.03, 2.0),
        )
        for v in (40.0, 80.0, 120.0, 160.0):
            h = tr.steady_harmonics(paper, v, 4000.0, n_harmonics=max(orders), **truth)
            for s in ("fz", "fx"):
                t = h.harmonics(s)
                for k in orders:
                    a = t.iloc[k - 1]
                    rows.append(
                        dict(
                            speed_kmh=v,
                            signal=s,
                            order=k,
                            peak_to_peak=a.peak_to_peak,
                            phase=a.phase,
                        )
                    )
        return pd.DataFrame(rows)

    m1 = synthetic()
    m3 = synthetic((1, 2))
    add("identify.o1", lambda: _ident(tr.identify(paper, m1, load=4000.0)))
    add(
        "identify.o12",
        lambda: _ident(
            tr.identify(
                paper, m3, load=4000.0, orders=(1, 2), unknown=("runout", "stiffness_variation")
            )
        ),
    )
    add(
        "identify.known",
        lambda: _ident(
            tr.identify(
                paper,
                m1,
                load=4000.0,
                known=Runout.harmonic(2e-4, 0.3),
                unknown=("unbalance", "stiffness_variation"),
            )
        ),
    )
    add("read_measurements", lambda: tr.read_measurements(m3, orders=(1, 2)))

    # -- fit (small)
    truth = paper.replace(k_u=paper.k_u * 1.2, k_tread_n=paper.k_tread_n * 0.9)
    ld = tr.load_deflection(truth, loads=(3000.0,))
    c5 = tr.solve_contact(truth, 5000.0)
    targets = [
        {"quantity": "ring_deflection", "value": float(ld.deflection[0]), "load": 3000.0},
        {
            "quantity": "ring_vertical_stiffness",
            "value": float(ld.tangent_stiffness[0]),
            "load": 3000.0,
        },
        {"quantity": "ring_contact_length", "value": c5.contact_length, "load": 5000.0},
        {"quantity": "frequency", "value": 85.0, "n": 1, "weight": 0.0},
    ]
    add("fit_tire.ring", lambda: _fit(tr.fit_tire(targets, start=paper, free=["k_u", "k_tread_n"])))
    st = tr.static_state(truth, 4000.0)
    coupled = [
        {"quantity": "deflection", "value": st.deflection, "load": 4000.0},
        {"quantity": "contact_length", "value": st.contact_length, "load": 4000.0},
    ]
    add(
        "fit_tire.coupled",
        lambda: _fit(tr.fit_tire(coupled, start=paper, free=["k_u", "k_tread_n"])),
    )

    # -- Monte Carlo (fast solver, no out=)
    study = {
        "speeds_kmh": [60, 150],
        "outputs": {"harmonics": 3},
        "unbalance": {"mass": {"dist": "rayleigh", "scale": 0.008}, "angle": "uniform_angle"},
        "runout": [
            {"order": 1, "amplitude": {"dist": "rayleigh", "scale": 0.1e-3}},
            {"order": 2, "amplitude": {"dist": "uniform", "low": 0.0, "high": 0.05e-3}},
        ],
        "rim_runout": [{"order": 1, "amplitude": {"dist": "rayleigh", "scale": 0.05e-3}}],
        "mounting_angle": "uniform_angle",
        "stiffness_variation": [
            {"order": 1, "amplitude": {"dist": "normal", "mean": 0, "sd": 0.01}}
        ],
        "limits": {"fz_h1_pp": 60.0},
    }
    add("mc.run", lambda: mc.run(mc.Study.from_dict(study), 200, seed=7, progress=False))
    add(
        "mc.run.drum",
        lambda: mc.run(
            mc.Study.from_dict({**study, "drum_radius": 0.854}), 50, seed=3, progress=False
        ),
    )
    add(
        "mc.percentiles",
        lambda: mc.percentiles(
            mc.run(mc.Study.from_dict(study), 200, seed=7, progress=False), ["fz_h1_pp", "fx_h1_pp"]
        ),
    )

    # -- bad inputs: exception type, .parameter, .value, .allowed
    bad: dict[str, Callable[[], Any]] = {
        "load.neg": lambda: tr.solve_contact(paper, -1.0),
        "load.none": lambda: tr.solve_contact(paper),
        "load.both": lambda: tr.solve_contact(paper, 4000.0, loaded_radius=0.3),
        "window.big": lambda: tr.solve_contact(paper, 4000.0, window=2.0),
        "window.zero": lambda: tr.solve_contact(paper, 4000.0, window=0.0),
        "spacing": lambda: tr.solve_contact(paper, 4000.0, node_spacing=1.0),
        "n_max": lambda: tr.solve_contact(paper, 4000.0, n_max=1),
        "n_max.float": lambda: tr.solve_contact(paper, 4000.0, n_max=20.5),
        "max_iterations": lambda: tr.solve_contact(paper, 4000.0, max_iterations=0),
        "method": lambda: tr.solve_contact(paper, 4000.0, method="magic"),
        "tol": lambda: tr.solve_contact(paper, 4000.0, tol=-1.0),
        "tread_moment": lambda: tr.solve_contact(paper, 4000.0, tread_moment="yes"),
        "omega.big": lambda: tr.solve_contact(paper, 4000.0, omega=1e6),
        "omega.speed": lambda: tr.solve_contact(paper, 4000.0, omega=1.0, speed_kmh=3.0),
        "overload": lambda: tr.solve_contact(paper, 25000.0),
        "drum.neg": lambda: tr.solve_contact(paper, 4000.0, drum_radius=-1.0),
        "direction": lambda: tr.solve_contact(paper, 4000.0, direction="sideways"),
        "machine.both": lambda: tr.solve_contact(
            paper, 4000.0, drum_radius=1.0, machine=tr.Machine.lsu()
        ),
        "phi.big": lambda: tr.tread_kinematics(paper, [0.0, 2.0], 0.3, 0.305),
        "phi.nan": lambda: tr.tread_kinematics(paper, [np.nan], 0.3, 0.305),
        "ub.len": lambda: tr.tread_kinematics(paper, [0.0, 0.1], 0.3, 0.305, u_b=[1.0, 2.0, 3.0]),
        "speed.zero": lambda: tr.simulate(paper, 0.0, unbalance=ub),
        "speed.big": lambda: tr.steady_harmonics(paper, 500.0, unbalance=ub),
        "speed.slow": lambda: tr.simulate(paper, 0.01, unbalance=ub),
        "dt.small": lambda: tr.simulate(paper, 60.0, unbalance=ub, dt=1e-12),
        "dt.big": lambda: tr.simulate(paper, 60.0, unbalance=ub, dt=0.1),
        "revolutions": lambda: tr.simulate(paper, 60.0, unbalance=ub, revolutions=0),
        "max_revolutions": lambda: tr.simulate(paper, 60.0, unbalance=ub, max_revolutions=-1),
        "steady_tol": lambda: tr.simulate(paper, 60.0, unbalance=ub, steady_tol=0.0),
        "start": lambda: tr.simulate(paper, 60.0, unbalance=ub, start="warm"),
        "contact": lambda: tr.simulate(paper, 60.0, unbalance=ub, contact=1),
        "n_harmonics": lambda: tr.steady_harmonics(paper, 60.0, unbalance=ub, n_harmonics=0),
        "sim.window": lambda: tr.simulate(paper, 60.0, unbalance=ub, window=3.0),
        "sim.n_max": lambda: tr.simulate(paper, 60.0, unbalance=ub, n_max=100000),
        "static.window": lambda: tr.static_state(paper, 4000.0, window=-1.0),
        "static.speed": lambda: tr.static_state(paper, 4000.0, -5.0),
        "runout.mm": lambda: tr.simulate(paper, 60.0, runout=Runout.harmonic(0.3, 0.0)),
        "runout.h0": lambda: tr.steady_harmonics(paper, 60.0, runout=Runout.harmonic(0.013, 0.0)),
        "rim.defl": lambda: tr.steady_harmonics(
            paper, 60.0, 500.0, rim_runout=Runout.harmonic(0.004, 0.0)
        ),
        "runout.mean": lambda: tr.steady_harmonics(
            paper, 60.0, runout=Runout.harmonics([(0, 0.02, 0.0)])
        ),
        "counterbalance": lambda: tr.Case(counterbalance=True),
        "mount.deg": lambda: tr.Case(mounting_angle=90.0),
        "unbalance.mass": lambda: tr.steady_harmonics(paper, 60.0, unbalance=Unbalance(50.0, 0.0)),
        "unbalance.radius": lambda: tr.steady_harmonics(
            paper, 60.0, unbalance=Unbalance(0.01, 0.0, 5.0)
        ),
        "sv.big": lambda: tr.steady_harmonics(
            paper, 60.0, stiffness_variation=StiffnessVariation.harmonic(2.0, 0.0)
        ),
        "sweep.method": lambda: tr.speed_sweep(paper, [60], method="slow", progress=False),
        "sweep.speeds": lambda: tr.speed_sweep(paper, [], progress=False),
        "cases.empty": lambda: tr.simulate_cases(paper, 60.0, []),
        "cases.type": lambda: tr.simulate_cases(paper, 60.0, [1]),
        "tire.neg": lambda: paper.replace(EI=-1.0),
        "tire.h0": lambda: paper.replace(h0=1.0),
        "tire.unknown": lambda: paper.replace(nope=1.0),
        "nf.nmax": lambda: tr.natural_frequencies(paper, 100000),
        "nf.omega": lambda: tr.natural_frequencies(paper, 6, -1.0),
        "flex.window": lambda: tr.flexibility_matrix(paper, window=5.0),
        "block.delta": lambda: tr.modal_block(paper, float("nan")),
        "converge.contact": lambda: tr.solve_contact(paper, 4000.0, max_iterations=1),
        "converge.simulate": lambda: tr.simulate(
            paper, 100.0, unbalance=ub, start="static", revolutions=3, max_revolutions=4
        ),
        "sweep.time.converge": lambda: tr.speed_sweep(
            paper, [100], progress=False, unbalance=ub, revolutions=3, max_revolutions=3
        ),
        "ld.step": lambda: tr.load_deflection(paper, (1000.0,), step=1.0),
        "ld.key": lambda: tr.load_deflection(paper, (1000.0,), speed_kmh=3.0),
        "identify.orders": lambda: tr.identify(paper, m1, load=4000.0, orders=(0,)),
        "identify.load": lambda: tr.identify(paper, m1, load=-4.0),
        "fit.free": lambda: tr.fit_tire(targets, start=paper, free=["nope"]),
        "mc.n": lambda: mc.run(mc.Study.from_dict(study), 0, progress=False),
        "from_tir.path": lambda: tr.Tire.from_tir("/nonexistent.tir", fit=False),
    }
    for name, f in bad.items():
        add(f"bad.{name}", f)
    return c


def _derived(r: Any) -> dict[str, Any]:
    return {"x": r.x, "pressure": r.pressure, "pressure_centre": r.pressure_centre}


def _ident(res: Any) -> dict[str, Any]:
    return {
        "sources": res.sources,
        "identifiable": res.identifiable,
        "condition_number": res.condition_number,
        "singular_values": res.singular_values,
        "residuals": res.residuals,
        "sd_source": res.sd_source,
        "chi2": res.chi2,
        "dof": res.dof,
        "confounded": [repr(g) for g in res.confounded],
    }


def _fit(res: Any) -> dict[str, Any]:
    return {
        "tire": res.tire,
        "free": res.free,
        "residuals": res.residuals,
        "identifiability": res.identifiability,
        "converged": res.converged,
        "message": res.message,
        "undetermined": res.undetermined,
        "unaffected": res.unaffected,
        "cost": res.cost,
        "evaluations": res.evaluations,
    }


def record(only: str | None = None) -> dict[str, Any]:
    import tirering as tr

    answers: dict[str, Any] = {}
    timing: dict[str, float] = {}
    for name, f in calls():
        if only and only not in name:
            continue
        t0 = time.perf_counter()
        try:
            value = flat(f())
        except (tr.ParameterError, tr.ConvergenceError) as e:
            value = flat(e)
        except Exception as e:  # an unexpected exception is an answer too
            value = {".#unexpected": f"str:{type(e).__name__}: {e}"}
        timing[name] = time.perf_counter() - t0
        answers[name] = value
    return {"answers": answers, "timing": timing}


# ---------------------------------------------------------------- comparison


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, str) or isinstance(b, str):
        return isinstance(a, str) and isinstance(b, str) and a == b
    a, b = np.asarray(a), np.asarray(b)
    if a.shape != b.shape or a.dtype != b.dtype:
        return False
    if a.dtype.kind not in "biufcmM":
        return bool(repr(a.tolist()) == repr(b.tolist()))
    return a.tobytes() == b.tobytes()


def _diff(a: Any, b: Any) -> str:
    if isinstance(a, str) or isinstance(b, str):
        return f"{str(a)[:200]!r} != {str(b)[:200]!r}"
    a, b = np.asarray(a), np.asarray(b)
    if a.shape != b.shape:
        return f"shape {a.shape} != {b.shape}"
    if a.dtype != b.dtype:
        note = f"dtype {a.dtype} != {b.dtype}"
        if not (a.dtype.kind in "biufc" and b.dtype.kind in "biufc"):
            return note
    else:
        note = ""
    if a.dtype.kind not in "biufc":
        return note or "values differ"
    x, y = (
        a.astype(complex if "c" in a.dtype.kind + b.dtype.kind else float),
        b.astype(complex if "c" in a.dtype.kind + b.dtype.kind else float),
    )
    d = np.abs(x - y)
    d = np.where(np.isnan(x) & np.isnan(y), 0.0, d)
    scale = np.maximum(np.abs(x), np.abs(y))
    rel = np.where(scale > 0, d / np.where(scale > 0, scale, 1), 0.0)
    return f"{note} max abs {np.nanmax(d):.3e}, max rel {np.nanmax(rel):.3e}".strip()


def compare(path_a: str, path_b: str, verbose: bool = True) -> int:
    a = pickle.load(open(path_a, "rb"))["answers"]
    b = pickle.load(open(path_b, "rb"))["answers"]
    same = differ = 0
    for key in a:
        if key not in b:
            print(f"GONE       {key} (only in {path_a})")
    for key in b:
        if key not in a:
            print(f"NEW        {key} (only in {path_b})")
    for key in a:
        if key not in b:
            continue
        va, vb = a[key], b[key]
        bad = [k for k in va if k in vb and not _same(va[k], vb[k])]
        added = [k for k in vb if k not in va]
        removed = [k for k in va if k not in vb]
        if bad or removed:
            differ += 1
            first = bad[0] if bad else None
            what = f"{first}: {_diff(va[first], vb[first])}" if first else ""
            if removed:
                what += f" {len(removed)} sub-keys gone (e.g. {removed[0]})"
            print(f"DIFFERENT  {key}: {len(bad)} of {len(va)} values differ; first {what}")
        else:
            same += 1
            if verbose:
                extra = f" (+{len(added)} new sub-keys, e.g. {added[0]})" if added else ""
                print(f"identical  {key}{extra}")
    common = same + differ
    print(f"\n{common} common calls: {same} identical bit for bit, {differ} different;")
    print(f"{len(set(b) - set(a))} new, {len(set(a) - set(b))} gone")
    return 1 if differ else 0


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", help="record into this pickle")
    p.add_argument("--compare", nargs=2, metavar=("A", "B"))
    p.add_argument("--list", action="store_true")
    p.add_argument("--only", help="record only call ids containing this")
    p.add_argument("-q", "--quiet", action="store_true", help="compare: list differences only")
    args = p.parse_args()
    if args.compare:
        return compare(*args.compare, verbose=not args.quiet)
    if args.list:
        for name, _ in calls():
            print(name)
        return 0
    if not args.out:
        p.error("give --out, --compare or --list")
    t0 = time.perf_counter()
    rec = record(args.only)
    import tirering

    rec["meta"] = {
        "tirering": getattr(tirering, "__file__", ""),
        "threads": os.environ.get("RAYON_NUM_THREADS", ""),
        "python": sys.version,
    }
    with open(args.out, "wb") as f:
        pickle.dump(rec, f)
    n = len(rec["answers"])
    slow = sorted(rec["timing"].items(), key=lambda kv: -kv[1])[:5]
    print(f"{n} calls recorded in {time.perf_counter() - t0:.1f} s -> {args.out}")
    print("slowest: " + ", ".join(f"{k} {v:.2f} s" for k, v in slow))
    return 0


if __name__ == "__main__":
    sys.exit(main())
