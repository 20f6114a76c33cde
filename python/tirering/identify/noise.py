"""Identification, the noise room: the covariance of each measured harmonic (SPEC §12).

Noise is the given ``sd_*`` columns, or a relative noise level (``|C|`` times one
common factor, estimated by the estimators from the residuals); either way plus a
floor for the fast solver's own error against time stepping (``model_error``, a
fraction of the largest force harmonic of the row's group; docs/identify.md gives
the measured deviations and the coverage of the reported sd).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

#: Default model error of the fast solver against time stepping, as a fraction of the
#: largest harmonic force at the speed (docs/identify.md).
MODEL_ERROR = 0.003


def _scale_groups(m: pd.DataFrame) -> np.ndarray:
    """Per row, the index of its model-error group: the same kind (forces fz/fx, or the
    moment my) at the same speed, direction and mounting, all orders together."""
    keys = pd.MultiIndex.from_arrays(
        [
            m["speed_kmh"].to_numpy(),
            m["direction"].to_numpy(),
            m["mounting_angle"].to_numpy(),
            m["signal"].to_numpy() == "my",
        ]
    )
    return np.asarray(pd.factorize(keys)[0])


def _force_scale(groups: np.ndarray, mag: np.ndarray) -> np.ndarray:
    """Per row (last axis), the largest measured harmonic magnitude of its group
    (:func:`_scale_groups`): the scale of the fast solver's model error (its
    second-order terms couple the orders). ``mag`` may have leading (draw) axes."""
    out = np.zeros_like(mag)
    for g in np.unique(groups):
        sel = groups == g
        out[..., sel] = mag[..., sel].max(axis=-1, keepdims=True)
    return out


def _rotated(phase: np.ndarray, along: np.ndarray, across: np.ndarray) -> np.ndarray:
    """2x2 covariances of (Re C, Im C) with sd ``along`` C and ``across`` it, for
    ``C = A e^{-i p}`` (arrays of any leading shape)."""
    c, s = np.cos(-phase), np.sin(-phase)
    rot = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)
    diag = np.zeros((*phase.shape, 2, 2))
    diag[..., 0, 0] = along**2
    diag[..., 1, 1] = across**2
    return np.asarray(rot @ diag @ np.swapaxes(rot, -1, -2))


def _given_cov(
    pp: np.ndarray, phase: np.ndarray, sd_pp: np.ndarray | None, sd_phase: np.ndarray | None
) -> np.ndarray | None:
    """2x2 covariance of (Re C, Im C) per row from the sd columns, or None.

    ``C = A e^{-i p}`` so ``dC = e^{-i p} (dA - i A dp)``: the amplitude error lies
    along C, the phase error across it. With only ``sd_peak_to_peak`` the error is
    taken as isotropic (A sd_phase = sd_A); with only ``sd_phase``, sd_A = A sd_phase."""
    if sd_pp is None and sd_phase is None:
        return None
    amp = pp / 2.0
    sa = sd_pp / 2.0 if sd_pp is not None else None
    st = amp * sd_phase if sd_phase is not None else None
    sa = st if sa is None else sa
    st = sa if st is None else st
    assert sa is not None and st is not None
    # a phase error of a vanishing harmonic is meaningless: keep the across-error at
    # least 1e-6 of the along-error so the covariance stays invertible
    st = np.maximum(st, 1e-6 * sa)
    sa = np.maximum(sa, 1e-6 * st)
    return _rotated(phase, sa, st)


def _isotropic(sd: np.ndarray) -> np.ndarray:
    """2x2 covariances sd^2 I (arrays of any leading shape)."""
    return np.asarray(sd[..., None, None] ** 2 * np.eye(2))


def _relative_sd(groups: np.ndarray, mag: np.ndarray) -> np.ndarray:
    """Per row, the sd of the relative noise at unit level: ``|C|``, kept at least 1e-6
    of its group's force scale (a vanishing harmonic keeps a finite weight)."""
    return np.asarray(np.maximum(mag, 1e-6 * _force_scale(groups, mag)))


def _covariance_parts(
    meas: np.ndarray,
    phase: np.ndarray,
    sd_pp: np.ndarray | None,
    sd_phase: np.ndarray | None,
    groups: np.ndarray,
    model_error: float,
) -> tuple[np.ndarray | None, np.ndarray, np.ndarray]:
    """Per row (leading draw axes allowed): the given covariance (or None), the shape of
    the relative noise ``|C|^2 I`` used without sd columns, and the model-error floor
    ``(model_error * force scale)^2 I``."""
    mag = np.abs(meas)
    scale = _force_scale(groups, mag)
    given = _given_cov(2 * mag, phase, sd_pp, sd_phase)
    shape = _isotropic(_relative_sd(groups, mag))
    floor = _isotropic(model_error * scale)
    return given, shape, floor
