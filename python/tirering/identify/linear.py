"""Identification, the linear room: weighted real least squares on the phasors'
``[Re z, Im z]`` per order, the covariance of the solution, the rank test and the
noise level estimated from the residuals (SPEC §12).

Every equation pair is whitened by its 2x2 covariance (:mod:`.noise`: amplitude and
phase errors propagated to ``(Re C, Im C)``, or the estimated relative noise, plus the
model-error floor) and every column of the whitened design matrix is scaled to unit
Euclidean norm, so the rank test does not depend on the units of the sources (m, kg,
1). A singular value below ``RANK_TOL`` of the largest marks a direction the data
cannot see; the sources with weight in those directions are reported as confounded
and not identifiable.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from .design import _Order

#: Relative singular-value threshold of the rank test (SPEC §12).
RANK_TOL = 1e-8


class ConfoundedGroup(tuple[str, ...]):
    """Names of sources the data cannot separate at one order: a tuple of source
    names (so ``"runout" in group`` works) with the harmonic ``.order``."""

    order: int

    def __new__(cls, names: Iterable[str], order: int = 1) -> ConfoundedGroup:
        self = super().__new__(cls, tuple(names))
        self.order = int(order)
        return self

    def __repr__(self) -> str:
        return f"H{self.order}: " + " ~ ".join(self)


def _wls(a: np.ndarray, y: np.ndarray, cov: np.ndarray) -> dict[str, np.ndarray]:
    """Weighted real least squares of one order for D data sets at once.

    ``a`` (2n, p): the design; ``y`` (D, 2n): the data; ``cov`` (D, n, 2, 2): each
    measured harmonic's covariance. Each equation pair is whitened by its covariance,
    each column of the whitened design scaled to unit norm, and the rank decided on the
    singular values (RANK_TOL). Returns per data set the solution ``x`` (D, p), its
    covariance ``cov`` (D, p, p), the whitened residual sum of squares ``rss`` (D,),
    ``rank`` (D,), the singular values ``sv`` (D, p), the scaled right singular vectors
    ``v`` (D, p, p) with ``keep`` (D, p) and the column scaling ``d`` (D, p)."""
    n_eq, p = a.shape
    n, n_draws = n_eq // 2, y.shape[0]
    linv = np.linalg.inv(np.linalg.cholesky(cov))  # (D, n, 2, 2)
    aw = np.einsum("dnij,njp->dnip", linv, a.reshape(n, 2, p)).reshape(n_draws, n_eq, p)
    yw = np.einsum("dnij,dnj->dni", linv, y.reshape(n_draws, n, 2)).reshape(n_draws, n_eq)
    if p == 0:
        z = np.zeros((n_draws, 0))
        return {
            "x": z,
            "cov": np.zeros((n_draws, 0, 0)),
            "rss": np.sum(yw**2, axis=1),
            "rank": np.zeros(n_draws, int),
            "sv": z,
            "v": np.zeros((n_draws, 0, 0)),
            "keep": np.zeros((n_draws, 0), bool),
            "d": z,
        }
    norms = np.linalg.norm(aw, axis=1)
    d = np.where(norms > 0, 1.0 / np.where(norms > 0, norms, 1.0), 1.0)
    u, sv, vt = np.linalg.svd(aw * d[:, None, :], full_matrices=True)
    q = min(n_eq, p)
    s_full = np.zeros((n_draws, p))
    s_full[:, :q] = sv
    smax = s_full.max(axis=1, keepdims=True)
    keep = (s_full > RANK_TOL * smax) & (smax > 0)
    inv = np.where(keep, 1.0 / np.where(keep, s_full, 1.0), 0.0)
    v = np.swapaxes(vt, -1, -2)
    uty = np.zeros((n_draws, p))
    uty[:, :q] = np.einsum("dmq,dm->dq", u[:, :, :q], yw)
    x = d * np.einsum("dpq,dq->dp", v, inv * uty)
    dv = d[:, :, None] * v
    cov_x = np.einsum("dpq,dq,drq->dpr", dv, inv**2, dv)
    resid_w = yw - np.einsum("dmp,dp->dm", aw, x)
    return {
        "x": x,
        "cov": cov_x,
        "rss": np.sum(resid_w**2, axis=1),
        "rank": keep.sum(axis=1),
        "sv": s_full,
        "v": v,
        "keep": keep,
        "d": d,
    }


def _noise_variance(
    parts: list[_Order],
    y: list[np.ndarray],
    shape: list[np.ndarray],
    floor: list[np.ndarray],
    dof: np.ndarray,
) -> np.ndarray:
    """The measurement-noise variance sigma^2 (D,) when no sd columns are given: each
    harmonic's covariance is ``sigma^2 shape + floor`` (relative noise plus the model
    error), sigma^2 >= 0 chosen so that the weighted residual sum of squares of the
    re-solved problem equals its degrees of freedom (the Paule-Mandel estimator of an
    excess variance; chi2 falls monotonically with sigma^2). Without a model-error
    floor this is RSS / dof in the shape's weights."""

    def chi2(s2: np.ndarray) -> np.ndarray:
        tot = np.zeros_like(s2)
        for part, yk, sh, fl in zip(parts, y, shape, floor, strict=True):
            tot += _wls(part.a, yk, s2[:, None, None, None] * sh + fl)["rss"]
        return tot

    n_draws = y[0].shape[0]
    one = np.ones(n_draws)
    hi = chi2(one) / np.maximum(dof, 1)  # chi2(hi) <= dof: the floor only lowers it
    has_floor = any(np.any(f != 0) for f in floor)
    if not has_floor:
        return np.where(dof > 0, hi, 0.0)
    low = chi2(np.zeros(n_draws)) <= dof  # the model error alone explains the residuals
    lo_t, hi_t = np.zeros(n_draws), np.ones(n_draws)
    for _ in range(48):  # bisection on sigma^2 / hi in [0, 1]
        mid = 0.5 * (lo_t + hi_t)
        above = chi2(mid * hi) > dof
        lo_t = np.where(above, mid, lo_t)
        hi_t = np.where(above, hi_t, mid)
    return np.where(low | (dof <= 0), 0.0, 0.5 * (lo_t + hi_t) * hi)


def _linear_estimate(
    parts: list[_Order],
    y: list[np.ndarray],
    given: list[np.ndarray] | None,
    shape: list[np.ndarray],
    floor: list[np.ndarray],
) -> tuple[list[dict[str, np.ndarray]], np.ndarray, np.ndarray, np.ndarray]:
    """Per order the weighted solution for D data sets (``y[k]`` (D, 2n_k)), with each
    harmonic's covariance ``given + floor`` (sd columns) or ``sigma^2 shape + floor``
    (sigma from the residuals, :func:`_noise_variance`). Returns the per-order solutions
    (covariances final), sigma^2 (D,), chi2 (D,) and dof (D,)."""
    n_draws = y[0].shape[0] if y else 1
    if given is not None:
        sols = [_wls(p.a, yk, g + f) for p, yk, g, f in zip(parts, y, given, floor, strict=True)]
        s2 = np.ones(n_draws)
    else:
        first = [_wls(p.a, yk, sh + f) for p, yk, sh, f in zip(parts, y, shape, floor, strict=True)]
        dof = sum(2 * len(p.sel) - s["rank"] for p, s in zip(parts, first, strict=True))
        s2 = _noise_variance(parts, y, shape, floor, np.asarray(dof))
        no_noise = s2 == 0
        # sigma = 0 with no floor: keep the shape's weights for the estimate
        eff = np.where(no_noise, 1.0, s2) if not any(np.any(f) for f in floor) else s2
        sols = [
            _wls(p.a, yk, eff[:, None, None, None] * sh + f)
            for p, yk, sh, f in zip(parts, y, shape, floor, strict=True)
        ]
        if not any(np.any(f) for f in floor):
            for s_ in sols:
                s_["cov"] = s_["cov"] * np.where(no_noise, 0.0, 1.0)[:, None, None]
    dof = sum(2 * len(p.sel) - s["rank"] for p, s in zip(parts, sols, strict=True))
    chi2 = sum(s["rss"] for s in sols)
    return sols, s2, np.asarray(chi2, float), np.asarray(dof)


def _groups_of(
    labels: list[tuple[int, str]], null_scaled: np.ndarray
) -> list[tuple[int, list[str]]]:
    """Connected groups of parameters (``labels``: per column its order and entity name)
    coupled through the null space (``null_scaled``: its basis in the unscaled
    parameters, of the scaled design matrix or Jacobian); basis-independent: from the
    projector onto it."""
    if null_scaled.shape[1] == 0:
        return []
    ents = list(dict.fromkeys(labels))
    idx = {e: [i for i, lab in enumerate(labels) if lab == e] for e in ents}
    proj = null_scaled @ null_scaled.T
    w = np.array([[np.linalg.norm(proj[np.ix_(idx[a], idx[b])]) for b in ents] for a in ents])
    involved = [i for i in range(len(ents)) if w[i, i] > 1e-6]
    parent = {i: i for i in involved}

    def find(i: int) -> int:
        while parent[i] != i:
            i = parent[i]
        return i

    for i in involved:
        for j in involved:
            if i < j and w[i, j] > 1e-6:
                parent[find(j)] = find(i)
    out: dict[int, list[tuple[int, str]]] = {}
    for i in involved:
        out.setdefault(find(i), []).append(ents[i])
    return [(g[0][0], [e[1] for e in g]) for g in out.values()]


def _null_groups(names: list[str], null_scaled: np.ndarray, order: int) -> list[ConfoundedGroup]:
    """Connected groups of the sources of one order (two columns each: Re, Im)
    coupled through the null space."""
    labels = [(order, n) for n in names for _ in range(2)]
    return [ConfoundedGroup(g, order) for _, g in _groups_of(labels, null_scaled)]
