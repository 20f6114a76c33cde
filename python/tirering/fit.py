"""Fitting a tire to measurements (SPEC §11) and comparing a tire with its ``.tir`` file."""

from __future__ import annotations

import math

import pandas as pd

from .errors import parameter_error
from .rolling import static_state
from .tire import Tire

__all__ = ["vertical_stiffness_report"]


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
