"""Identification, the entry room: :func:`identify` checks its arguments, builds the
problem (measurements, known and unknown sources, the fast solver's design) and runs
one of the two estimators: the linear one when every row has a phase and no Tire
field is freed, else the non-linear one on magnitudes and freed fields (SPEC §12).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..errors import parameter_error, require_int, require_real
from ..tire import Tire
from ..units import HARMONICS
from .calibrate import _Calib, _calibration_table, _check_calibrate
from .design import SOURCES, _assemble, _known_phasors, _Model, _Order, _unbalance_mass, _unknowns
from .linear import RANK_TOL, ConfoundedGroup, _groups_of, _linear_estimate, _null_groups
from .magnitudes import _excess_variance, _Nonlinear, _starts_table
from .measurements import _Data, _sd_columns, read_measurements
from .noise import MODEL_ERROR, _covariance_parts, _force_scale
from .result import Identification, _residual_table, _source_rows

#: Sources identified by default.
DEFAULT_UNKNOWN = ("unbalance", "runout", "stiffness_variation")


def identify(
    tire: Tire,
    measurements: Any,
    *,
    load: float,
    known: Any = None,
    unknown: Sequence[str] = DEFAULT_UNKNOWN,
    orders: Sequence[int] = (1,),
    drum_radius: float | None = None,
    counterbalance: bool = False,
    model_error: float = MODEL_ERROR,
    magnitudes_only: bool = False,
    calibrate: Sequence[str] | None = None,
    starts: int = 8,
    seed: int = 0,
) -> Identification:
    """Identify non-uniformity sources from measured spindle-force harmonics (SPEC §12).

    ``measurements``: see :func:`read_measurements` (long or wide table, CSV path).
    ``load`` (N) is the machine's nominal load (fixed spindle set from it at each
    speed). ``known``: measured sources subtracted, not estimated (a :class:`Runout` -
    the tread or assembly run-out at the measured mounting -, :class:`Unbalance`,
    :class:`StiffnessVariation`, a :class:`Case` whose ``rim_runout`` is the rim's own
    run-out, or a list of these). ``unknown``: among ``unbalance`` (order 1 only),
    ``runout``, ``rim_runout``, ``stiffness_variation``; with more than one mounting angle
    in the data the run-out is split into tread (``runout``) and ``rim_runout``,
    otherwise ``runout`` is the assembly run-out. ``counterbalance``: the unknown
    unbalance has a rim counterweight (SPEC §5). ``drum_radius`` (m): the machine's
    road wheel (None: the flat road). ``model_error``: the fast solver's
    error against time stepping, a fraction of the largest force harmonic at the speed
    (docs/identify.md), in every harmonic's covariance. Rank deficiency is reported
    (``identifiable``, ``confounded``), never raised.

    Rows without a phase (no phase column, empty cells, or ``magnitudes_only=True``)
    are fitted on their magnitudes by non-linear least squares: one common angle per
    order is then not observable and the largest source's angle is fixed at 0
    (``fixed_angle``); ``starts`` random starts (reproducible from ``seed``), the best
    kept, the local optima in ``starts``/``spread()``. ``calibrate``: Tire fields among
    :data:`CALIBRATABLE` freed jointly with the sources (data at >= 4 speeds per signal),
    their identifiability table in ``calibration`` and the tire in ``tire``."""
    if not isinstance(tire, Tire):
        raise parameter_error("tire", type(tire).__name__, "a tirering.Tire")
    load = require_real("load", load, "finite and > 0 N", lambda v: v > 0)
    if isinstance(orders, int):
        orders = (orders,)
    orders = tuple(orders)
    lo_k, hi_k = HARMONICS
    if not orders or any(
        isinstance(k, bool) or not isinstance(k, int | np.integer) or not lo_k <= k <= hi_k
        for k in orders
    ):
        raise parameter_error("orders", orders, f"integers {lo_k}..{hi_k}")
    orders = tuple(sorted({int(k) for k in orders}))
    if isinstance(unknown, str):
        unknown = (unknown,)
    for u in unknown:
        if u not in SOURCES:
            raise parameter_error("unknown", u, f"among {SOURCES}")
    if drum_radius is not None:
        drum_radius = require_real("drum_radius", drum_radius, "None or > 0 m", lambda v: v > 0)
    model_error = require_real(
        "model_error", model_error, ">= 0 and < 1 (relative)", lambda v: 0 <= v < 1
    )
    starts = int(require_int("starts", starts, "an integer 1..1000", lambda v: 1 <= v <= 1000))
    seed = int(require_int("seed", seed, "an integer >= 0", lambda v: v >= 0))
    m = read_measurements(measurements, orders)
    if magnitudes_only:
        m["phase"] = np.nan
    names_cal = _check_calibrate(calibrate, m)
    data = _Data.of(m)
    sd_pp, sd_ph = _sd_columns(m)
    known_z, known_cb = _known_phasors(known, orders)
    mounts = np.unique(data.mount)
    separate_rim = len(mounts) > 1
    mounting = float(mounts[0]) if len(mounts) == 1 else 0.0
    names_k = {k: _unknowns(unknown, k, separate_rim, set(known_z)) for k in orders}
    needed = {n for v in names_k.values() for n in v} | {s for s, _ in known_z}
    model = _Model(tire, load, orders, drum_radius, counterbalance or known_cb, needed)
    m_known = abs(known_z.get(("unbalance", 1), 0j))
    model.prewarm(data.speed, m_known)
    common = {
        "measurements": m,
        "model_error": float(model_error),
        "load": load,
        "orders": orders,
        "_known": known_z,
        "_mounting": mounting,
        "_names": names_k,
        "_scale_groups": data.scale_groups,
    }
    if data.has_phase.all() and not names_cal:
        return _identify_linear(
            model, data, orders, names_k, known_z, m_known, sd_pp, sd_ph, common
        )
    return _identify_nonlinear(
        _Calib(model, names_cal),
        data,
        orders,
        names_k,
        known_z,
        m_known,
        sd_pp,
        sd_ph,
        starts,
        seed,
        common,
    )


def _identify_linear(
    model: _Model,
    data: _Data,
    orders: tuple[int, ...],
    names_k: dict[int, list[str]],
    known_z: dict[tuple[str, int], complex],
    m_known: float,
    sd_pp: np.ndarray | None,
    sd_ph: np.ndarray | None,
    common: dict[str, Any],
) -> Identification:
    meas = data.meas
    phase = -np.angle(meas)
    given, shape, floor = _covariance_parts(
        meas, phase, sd_pp, sd_ph, data.scale_groups, common["model_error"]
    )

    def solve(m_ref: float) -> tuple[list[_Order], list[dict[str, np.ndarray]], Any, Any, Any]:
        parts = _assemble(model, data, orders, names_k, known_z, m_ref)
        y = [
            (np.stack([meas[p.sel].real, meas[p.sel].imag], -1).ravel() - p.y0)[None] for p in parts
        ]
        sols, s2, chi2, dof = _linear_estimate(
            parts,
            y,
            None if given is None else [given[p.sel][None] for p in parts],
            [shape[p.sel][None] for p in parts],
            [floor[p.sel][None] for p in parts],
        )
        return parts, sols, s2, chi2, dof

    m_ref = m_known
    parts, sols, s2, chi2, dof = solve(m_ref)
    # the unbalance mass also sits in the mass matrix: rebuild G with the estimated mass
    # (the per-speed linear models are cached, so a rebuild costs only the unit-source
    # responses); repeated (at most 3 times) until the mass moves by < 1e-4 relative
    for _ in range(3):
        xs = {p.order: s["x"][0] for p, s in zip(parts, sols, strict=True)}
        m_est = _unbalance_mass(names_k, xs, known_z.get(("unbalance", 1), 0j))
        if m_est is None or math.isclose(m_est, m_ref, rel_tol=1e-4, abs_tol=1e-9):
            break
        m_ref = m_est
        parts, sols, s2, chi2, dof = solve(m_ref)

    n_dof = int(dof[0])
    if given is not None:
        sd_source, noise = "given", 1.0
    elif n_dof > 0:
        sd_source, noise = "residuals", float(math.sqrt(s2[0]))
    else:
        sd_source, noise = "none", 0.0
    xs, covs, flagged, confounded, null_blocks = {}, {}, {}, [], []
    cond = 1.0
    for p, s in zip(parts, sols, strict=True):
        k = p.order
        xs[k] = s["x"][0]
        covs[k] = s["cov"][0] * (0.0 if sd_source == "none" else 1.0)
        keep = s["keep"][0]
        vn = s["v"][0][:, ~keep]
        groups = _null_groups(p.names, vn, k)
        confounded += groups
        flagged[k] = {n for g in groups for n in g}
        sv = s["sv"][0]
        if len(sv):
            cond = max(cond, float(sv.max() / sv.min()) if sv.min() > 0 else math.inf)
        null_blocks.append(s["d"][0][:, None] * vn)
    sources = _source_rows(orders, names_k, xs, covs, flagged, {})
    n_par = sum(len(x) for x in xs.values())
    cov_full = np.zeros((n_par, n_par))
    null_full = np.zeros((n_par, sum(b.shape[1] for b in null_blocks)))
    at, atn = 0, 0
    for k, b in zip(orders, null_blocks, strict=True):
        n = len(xs[k])
        cov_full[at : at + n, at : at + n] = covs[k]
        null_full[at : at + n, atn : atn + b.shape[1]] = b
        at, atn = at + n, atn + b.shape[1]
    resid = _residual_table(data, common["measurements"], parts, [xs[k] for k in orders])
    return Identification(
        sources=sources,
        identifiable=not confounded,
        confounded=confounded,
        condition_number=float(cond),
        singular_values={p.order: s["sv"][0] for p, s in zip(parts, sols, strict=True)},
        residuals=resid,
        sd_source=sd_source,
        chi2=float(chi2[0]),
        dof=n_dof,
        noise_scale=noise if sd_source == "residuals" else 1.0 if sd_source == "given" else 0.0,
        reference_mass=float(m_ref),
        tire=model.tire,
        _x=xs,
        _cov=cov_full,
        _null=null_full,
        _model=model,
        _parts=parts,
        **common,
    )


def _identify_nonlinear(
    calib: _Calib,
    data: _Data,
    orders: tuple[int, ...],
    names_k: dict[int, list[str]],
    known_z: dict[tuple[str, int], complex],
    m_known: float,
    sd_pp: np.ndarray | None,
    sd_ph: np.ndarray | None,
    n_starts: int,
    seed: int,
    common: dict[str, Any],
) -> Identification:
    given = None if sd_pp is None and sd_ph is None else (sd_pp, sd_ph)
    floor = common["model_error"] * _force_scale(data.scale_groups, data.mag)
    nl = _Nonlinear(calib, data, orders, names_k, known_z, m_known, given, floor)
    nt = len(calib.names)
    xi0 = calib.x0()
    s2 = 1e-4  # relative noise before it is estimated: 1 %

    # 1. the sources on the start tire: several starts where magnitudes are all there is
    rng = np.random.default_rng(seed)
    tried: list[tuple[float, list[np.ndarray]]] = []
    for _ in range(n_starts if nl.mag_orders else 1):
        nl.gauge = {k: None for k in orders}
        xs = nl.phase_retrieval(xi0, rng)
        nl.gauge = nl.largest(nl.parts(xi0), xs)
        xs = nl.regauge(xs, nl.gauge)
        q, cost = nl.solve(np.concatenate([xi0, nl.pack(xs)]), free_theta=False)
        xs = nl.unpack(q[nt:])
        gauge = nl.largest(nl.parts(xi0), xs)
        tried.append((cost, nl.regauge(xs, gauge)))
    best = min(range(len(tried)), key=lambda i: tried[i][0])
    xs = tried[best][1]

    def fit(xs: list[np.ndarray], xi: np.ndarray) -> tuple[np.ndarray, list[np.ndarray], float]:
        nl.gauge = nl.largest(nl.parts(xi), xs)
        xs = nl.regauge(xs, nl.gauge)
        q, cost = nl.solve(np.concatenate([xi, nl.pack(xs)]), free_theta=bool(nt))
        xs = nl.unpack(q[nt:])
        return q[:nt], nl.regauge(xs, nl.largest(nl.parts(q[:nt]), xs)), cost

    # 2. the unbalance mass in the mass matrix, the noise from the residuals, the Tire
    # fields: refitted jointly (twice: the weights follow the estimated noise)
    xi = xi0
    for _ in range(2):
        m_est = _unbalance_mass(
            names_k, dict(zip(orders, xs, strict=True)), known_z.get(("unbalance", 1), 0j)
        )
        if m_est is not None:
            nl.m_ref = m_est
        if given is None:
            nl.gauge = nl.largest(nl.parts(xi), xs)
            q = np.concatenate([xi, nl.pack(xs)])
            s2 = _excess_variance(nl, q, s2)
            nl.set_noise(s2)
        xi, xs, cost = fit(xs, xi)

    # 3. the covariance in the final gauge
    nl.gauge = nl.largest(nl.parts(xi), xs)
    xs = nl.regauge(xs, nl.gauge)
    q = np.concatenate([xi, nl.pack(xs)])
    jac = nl.jacobian(q)
    r = nl.residual(q)
    chi2 = float(r @ r)
    norms = np.linalg.norm(jac, axis=0)
    d = np.where(norms > 0, 1.0 / np.where(norms > 0, norms, 1.0), 1.0)
    _, sv, vt = np.linalg.svd(jac * d, full_matrices=True)
    n_q = jac.shape[1]
    s_full = np.zeros(n_q)
    s_full[: len(sv)] = sv
    smax = s_full.max() if n_q else 0.0
    keep = s_full > RANK_TOL * smax if smax > 0 else np.zeros(n_q, bool)
    v = vt.T
    inv = np.where(keep, 1.0 / np.where(keep, s_full, 1.0), 0.0)
    cov_q = (d[:, None] * v * inv**2) @ (v.T * d[None, :])
    dof = len(r) - int(keep.sum())
    if given is not None:
        sd_source = "given"
    elif dof > 0:
        sd_source = "residuals"
    else:
        sd_source, cov_q = "none", cov_q * 0.0
    # expand the gauge-free vector to [xi, x_1, x_2, ...] (fixed components: variance 0)
    index, at = list(range(nt)), nt
    labels: list[tuple[int, str]] = [(0, n) for n in calib.names]
    full_len = nt + sum(2 * len(names_k[k]) for k in orders)
    pos = nt
    for k in orders:
        g = nl.gauge[k]
        for j in range(2 * len(names_k[k])):
            if g is not None and j == 2 * g + 1:
                pos += 1
                continue
            index.append(pos)
            labels.append((k, names_k[k][j // 2]))
            pos += 1
    cov_full = np.zeros((full_len, full_len))
    cov_full[np.ix_(index, index)] = cov_q
    vn = v[:, ~keep]
    null_full = np.zeros((full_len, vn.shape[1]))
    null_full[index] = d[:, None] * vn
    groups = _groups_of(labels, vn)
    free = set(calib.names)
    confounded = [ConfoundedGroup(grp, ko) for ko, grp in groups if not set(grp) & free]
    cal_groups = [grp for _, grp in groups if set(grp) & free]
    flagged: dict[int, set[str]] = {}
    for ko, grp in groups:
        for name in grp:
            if name not in free:
                flagged.setdefault(ko, set()).add(name)
    xs_d = dict(zip(orders, xs, strict=True))
    covs, at = {}, nt
    for k in orders:
        n = 2 * len(names_k[k])
        covs[k] = cov_full[at : at + n, at : at + n]
        at += n
    sources = _source_rows(orders, names_k, xs_d, covs, flagged, nl.gauge)
    calibration = None
    if nt:
        calibration = _calibration_table(
            calib, xi, cov_q[:nt, :nt], cov_q, labels, keep, vn, cal_groups, nt
        )
        if any(set(g) - set(calib.names) for g in cal_groups):
            confounded += [ConfoundedGroup(g, 0) for g in cal_groups]
    starts_table = None
    fixed = {k: names_k[k][g] for k, g in nl.gauge.items() if g is not None}
    if nl.mag_orders:
        starts_table = _starts_table(tried, orders, names_k, xs)
    parts = nl.parts(xi)
    tire_hat = calib.tire(xi) if nt else calib.start
    return Identification(
        sources=sources,
        identifiable=not confounded and bool(keep.all()),
        confounded=confounded,
        condition_number=float(smax / s_full.min())
        if n_q and s_full.min() > 0
        else (1.0 if not n_q else math.inf),
        singular_values={0: s_full},
        residuals=_residual_table(data, common["measurements"], parts, xs),
        sd_source=sd_source,
        chi2=chi2,
        dof=int(dof),
        noise_scale=float(math.sqrt(s2)) if sd_source == "residuals" else 1.0 if given else 0.0,
        reference_mass=float(nl.m_ref),
        tire=tire_hat,
        magnitudes_only=bool(nl.mag_orders),
        fixed_angle=fixed,
        starts=starts_table,
        calibration=calibration,
        _calib=calib if nt else None,
        _xi=np.asarray(xi, float),
        _x=xs_d,
        _cov=cov_full,
        _null=null_full,
        _model=calib.model(xi),
        _parts=parts,
        **common,
    )
