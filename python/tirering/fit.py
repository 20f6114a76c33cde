"""Fitting a tire to measurements (SPEC §11) and comparing a tire with its ``.tir`` file.

:func:`fit_tire` adjusts free Tire fields so that the model reproduces measured targets
(bounded non-linear least squares, ``scipy.optimize.least_squares``); :func:`fit_tir`
does it for the MF 6.1 characteristics of a property file (what ``Tire.from_tir`` uses).
The engine lives in ``tirering._fit``; this module installs it as the fit behind
``Tire.from_tir`` (:func:`tirering.tire.set_tir_fitter`), so that ``tire.py`` imports
nothing of fitting.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import pandas as pd

from . import _fit
from ._fit import DEFAULT_FREE, QUANTITIES, FitResult, read_targets
from .errors import parameter_error
from .rolling import static_state
from .tir import mf61_targets
from .tire import Tire, set_tir_fitter

__all__ = [
    "DEFAULT_FREE",
    "QUANTITIES",
    "FitResult",
    "fit_tir",
    "fit_tire",
    "mf61_targets",
    "read_targets",
    "vertical_stiffness_report",
]


def fit_tire(
    targets: Any,
    *,
    start: Tire | None = None,
    free: Iterable[str] | None = None,
    weights: Mapping[str, float] | None = None,
    drum_radius: float | None = None,
    progress: bool | None = False,
) -> FitResult:
    """Fit the ``free`` Tire fields (default EI, k_u, k_v, k_tread_n, k_tread_t, h0)
    of ``start`` (default: the paper's tire) to measured ``targets`` (SPEC §11).

    ``targets``: a DataFrame, list of dicts or CSV path with columns ``quantity``,
    ``value`` (SI) and where needed ``load`` (N), ``speed_kmh`` (default 0), ``n``
    (mode number), ``sd`` (default 1 % of the value; of the drop R + h0 - R_e for
    ``effective_radius``) and ``weight`` (default 1; 0 = report only). Quantities
    (:data:`QUANTITIES`): ``deflection``, ``vertical_stiffness``, ``contact_length``,
    ``effective_radius``, ``coupled_frequency`` (the tire on the fixed spindle, SPEC
    §5 coupled static state), ``ring_deflection``, ``ring_vertical_stiffness``,
    ``ring_contact_length`` (the standalone ring), ``frequency`` (ring wave mode ``n``
    at rest) and ``free_radius`` (a constraint: R = value - h0). ``weights``
    multiplies the rows' weights per quantity. Fields that must be > 0 are fitted in
    log space within [start/100, start*100], zero-allowed ones linearly with bound 0.
    ``progress``: a tqdm bar for fits longer than a second (None: when on a terminal).
    ``drum_radius`` (m): the targets were measured on a drum of that radius.

    Bad targets are ParameterErrors naming the row and column. The result names the
    free parameters the targets do not determine and the targets no free parameter
    affects (:class:`FitResult`)."""
    start = start if start is not None else Tire.paper_205_55r16()
    if not isinstance(start, Tire):
        raise parameter_error("start", type(start).__name__, "a Tire")
    return _fit.run_fit(targets, start, free, weights, drum_radius, progress)


def fit_tir(
    path: str | Path, base: Tire | None = None, *, progress: bool | None = False
) -> FitResult:
    """The fit behind ``Tire.from_tir(path, base)``: the flexible ring of ``base``
    (default: the paper's tire) scaled to the file's size and fitted to its MF 6.1
    characteristics (:func:`tirering.tir.mf61_targets`); ``.tire`` is the whole tire.
    Deterministic and cached per file (path, modification time, size) and base."""
    base = base if base is not None else Tire.paper_205_55r16()
    return _fit.fit_tir(path, base, progress)


set_tir_fitter(lambda path, base: _fit.fit_tir(path, base).tire)


def vertical_stiffness_report(tire: Tire, load: float | None = None) -> pd.DataFrame:
    """Compare the model's static vertical stiffness (tangent, of the coupled static
    state on the fixed spindle, at FNOMIN or ``load``) with the file's
    VERTICAL_STIFFNESS. Columns: quantity, model, tir, ratio (model / tir)."""

    meta = dict(tire.metadata)
    fz = load if load is not None else meta.get("FNOMIN")
    if fz is None:
        raise parameter_error("load", None, "given, or FNOMIN in the tire's metadata")
    st = static_state(tire, float(fz), 0.0)
    k_model = st["tangent_vertical_stiffness"]
    k_tir = meta.get("VERTICAL_STIFFNESS")
    rows = [
        {
            "quantity": f"vertical stiffness at {float(fz):.0f} N (N/m)",
            "model": k_model,
            "tir": k_tir,
            "ratio": k_model / k_tir if k_tir else math.nan,
        },
        {
            "quantity": "free radius (m)",
            "model": tire.free_radius,
            "tir": meta.get("UNLOADED_RADIUS"),
            "ratio": tire.free_radius / meta["UNLOADED_RADIUS"]
            if meta.get("UNLOADED_RADIUS")
            else math.nan,
        },
        {
            "quantity": "deflection at that load (m)",
            "model": tire.free_radius - st["loaded_radius"],
            "tir": float(fz) / k_tir if k_tir else None,
            "ratio": math.nan,
        },
    ]
    return pd.DataFrame(rows)
