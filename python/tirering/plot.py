"""Figures (matplotlib, headless-safe): contact pressure (paper Fig. 3) and load–deflection."""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import matplotlib

matplotlib.use("Agg", force=False)
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from .contact import ContactResult  # noqa: E402


def contact_pressure(results: Sequence[ContactResult], title: str | None = None) -> Figure:
    """Contact pressure (line load / width, kPa) along the road for several solutions,
    one curve per solution (load; speed, drum and direction where given): the paper's
    Fig. 3. Forward, the leading edge is on the left (x < 0)."""
    fig, ax = plt.subplots(figsize=(7.0, 4.2), constrained_layout=True)
    for c in results:
        mask = c.active
        # close each curve at the interpolated contact edges, where the pressure is 0
        x_mm = (
            np.concatenate(
                [[c.effective_radius * c.phi_entry], c.x[mask], [c.effective_radius * c.phi_exit]]
            )
            * 1e3
        )
        p_kpa = np.concatenate([[0.0], c.pressure[mask], [0.0]]) / 1e3
        label = f"{c.fz / 1e3:.0f} kN"
        if c.omega != 0:
            label += f", {c.omega:.0f} rad/s"
        if c.drum_radius is not None:
            label += f", drum R_d = {c.drum_radius:.4g} m"
        elif any(r.drum_radius is not None for r in results):
            label += ", flat road"
        if c.direction == "reverse":
            label += ", reverse"
        ax.plot(x_mm, p_kpa, marker=".", ms=3, label=label)
    ax.set_xlabel("position along the road (arc on a drum) R_e phi (mm)  [forward: leading < 0]")
    ax.set_ylabel("contact pressure (kPa)")
    ax.set_title(title or "Contact pressure distribution (paper Fig. 3)")
    ax.grid(True, alpha=0.3)
    ax.legend()
    return fig


def load_deflection(
    table: pd.DataFrame, vertical_stiffness: Iterable[float] | None = None
) -> Figure:
    """Load against deflection, with secant and tangent stiffness on a second axis."""
    fig, ax = plt.subplots(figsize=(6.0, 4.0), constrained_layout=True)
    ax.plot(table["deflection"] * 1e3, table["load"] / 1e3, "o-", label="Fz")
    ax.set_xlabel("deflection (mm)")
    ax.set_ylabel("load (kN)")
    ax.grid(True, alpha=0.3)
    ax2 = ax.twinx()
    ax2.plot(
        table["deflection"] * 1e3,
        table["secant_stiffness"] / 1e3,
        "s--",
        color="C1",
        label="secant",
    )
    ax2.plot(
        table["deflection"] * 1e3,
        table["tangent_stiffness"] / 1e3,
        "^--",
        color="C2",
        label="tangent",
    )
    ax2.set_ylabel("stiffness (kN/m)")
    lines = ax.get_lines() + ax2.get_lines()
    ax.legend(lines, [str(ln.get_label()) for ln in lines], loc="upper left")
    ax.set_title("Standalone ring on a flat road: load–deflection")
    return fig


def runout_trace(runout: Any, title: str = "Radial run-out (paper Fig. 4a)") -> Figure:
    """A run-out (a callable of the material angle) over one revolution, in mm."""
    theta = np.linspace(0.0, 2 * np.pi, 721)
    fig, ax = plt.subplots(figsize=(6.5, 3.6), constrained_layout=True)
    ax.plot(np.degrees(theta), np.asarray(runout(theta)) * 1e3)
    ax.set_xlabel("material angle theta (deg)")
    ax.set_ylabel("run-out (mm)")
    ax.set_xlim(0, 360)
    ax.grid(True, alpha=0.3)
    ax.set_title(title)
    return fig


def force_per_revolution(
    results: Mapping[str, Any],
    signal: str = "fz",
    title: str = "Radial force variation per revolution (paper Fig. 4b)",
) -> Figure:
    """Force minus mean over the first analysed revolution against wheel angle."""
    fig, ax = plt.subplots(figsize=(6.5, 3.8), constrained_layout=True)
    for label, r in results.items():
        n = r.steps_per_rev
        y = getattr(r, signal)[:n]
        psi = np.degrees(r.psi[:n] - r.psi[0])
        ax.plot(psi, y - y.mean(), label=label)
    ax.set_xlabel("wheel angle psi (deg)")
    ax.set_ylabel(f"{'Fz' if signal == 'fz' else 'Fx'} - mean (N)")
    ax.set_xlim(0, 360)
    ax.grid(True, alpha=0.3)
    ax.legend()
    ax.set_title(title)
    return fig


def harmonic_vs_speed(
    table: pd.DataFrame, cases: dict[str, str], order: int = 1, title: str = ""
) -> Figure:
    """Peak-to-peak of harmonic ``order`` of Fz (solid) and Fx (dashed) against speed,
    one colour per case; ``cases`` maps the table's case names to legend labels."""
    fig, ax = plt.subplots(figsize=(7.0, 4.2), constrained_layout=True)
    for i, (case, label) in enumerate(cases.items()):
        d = table[(table.case == case) & table.ok].sort_values("speed_kmh")
        ax.plot(d.speed_kmh, d[f"fz_h{order}_pp"], "-o", ms=3, color=f"C{i}", label=f"{label}: Fz")
        ax.plot(d.speed_kmh, d[f"fx_h{order}_pp"], "--s", ms=3, color=f"C{i}", label=f"{label}: Fx")
    ax.set_xlabel("speed (km/h)")
    ax.set_ylabel(f"H{order} peak-to-peak (N)")
    ax.set_yscale("log")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title)
    return fig


def fx_fz_diagram(
    results: Mapping[str, Any], title: str = "Spindle force diagram (paper Fig. 6)"
) -> Figure:
    """Fx - mean against Fz - mean over one revolution (ISO axes), one loop per result."""
    fig, ax = plt.subplots(figsize=(5.6, 5.2), constrained_layout=True)
    for label, r in results.items():
        n = r.steps_per_rev
        fx = r.fx[:n]
        fz = r.fz[:n]
        ax.plot(fx - fx.mean(), fz - fz.mean(), label=label)
    ax.set_xlabel("Fx - mean (N)  [forward +]")
    ax.set_ylabel("Fz - mean (N)  [up +]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title)
    return fig


def crossover_vs_angle(
    angles_deg: list[float],
    crossovers: list[float],
    title: str = "Speed where H1 of Fx overtakes Fz (paper Fig. 7)",
) -> Figure:
    """Crossover speed against the unbalance angle relative to the run-out high point."""
    fig, ax = plt.subplots(figsize=(5.6, 3.6), constrained_layout=True)
    ax.plot(angles_deg, crossovers, "o-")
    ax.set_xlabel("unbalance angle - run-out high point (deg)")
    ax.set_ylabel("crossover speed (km/h)")
    ax.grid(True, alpha=0.3)
    ax.set_title(title)
    return fig


# --- Monte-Carlo studies -------------------------------------------------------


def count_histogram(
    counts: np.ndarray,
    edges: np.ndarray,
    output: str,
    speed_kmh: float,
    limit: float | None = None,
) -> Figure:
    """Histogram of one output (N) at one speed (km/h) from its bin ``counts`` and bin
    ``edges`` (N; ``len(counts) + 1`` of them, as
    :func:`tirering.montecarlo.histogram_counts` returns them), with the ``limit`` (N)
    as a vertical line."""
    fig, ax = plt.subplots(figsize=(6, 3.8), constrained_layout=True)
    ax.stairs(counts, edges, fill=True)
    if limit is not None:
        ax.axvline(limit, color="C3", label=f"limit {limit:g} N")
        ax.legend()
    ax.set_xlabel(f"{output} (N)")
    ax.set_ylabel("samples")
    ax.set_title(f"{output} at {speed_kmh:g} km/h ({int(np.sum(counts))} samples)")
    return fig


def exceedance_plot(table: pd.DataFrame) -> Figure:
    """Exceedance probability against speed (km/h), one line per output/limit (N), from
    the table :func:`tirering.montecarlo.exceedance` returns. The axis is logarithmic
    above the smallest non-zero probability and linear below it (symlog), so a speed
    where no sample exceeds the limit shows as a point on 0."""
    fig, ax = plt.subplots(figsize=(6, 3.8), constrained_layout=True)
    positive = table.probability[table.probability > 0]
    zero = bool((table.probability == 0).any())
    for (name, lim), g in table.groupby(["output", "limit"]):
        ax.plot(g.speed_kmh, g.probability, "o-", label=f"{name} > {lim:g} N")
    ax.set_xlabel("speed (km/h)")
    ax.set_ylabel("exceedance probability")
    floor = float(positive.min()) if len(positive) else 1.0
    if len(positive):
        ax.set_yscale("symlog", linthresh=floor, linscale=0.5)
    if zero:
        ax.set_ylim(bottom=-0.2 * floor)  # the points on 0 whole, above the axis
        ax.text(0.01, 0.02, "0: no sample above the limit", transform=ax.transAxes, fontsize=8)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    return fig


# --- Identification and high-speed forecast -------------------------------------


def uniformity_forecast(
    forecast: pd.DataFrame,
    measured: pd.DataFrame | None = None,
    *,
    order: int = 1,
    signals: Sequence[str] = ("fz", "fx"),
    direction: str = "forward",
    title: str | None = None,
) -> Figure:
    """Predicted harmonic ``order`` of RFV (fz) and TFV (fx), peak-to-peak against speed,
    with its +-2 sd band (from :meth:`tirering.Identification.predict`) and the
    measured points (the identification's ``measurements``)."""
    fig, ax = plt.subplots(figsize=(6.4, 4.0), constrained_layout=True)
    names = {"fz": "RFV (Fz)", "fx": "TFV (Fx)", "my": "My"}
    for i, s in enumerate(signals):
        g = forecast[
            (forecast.signal == s) & (forecast.order == order) & (forecast.direction == direction)
        ].sort_values("speed_kmh")
        if g.empty:
            continue
        color = f"C{i}"
        pp, sd = g.peak_to_peak.to_numpy(), g.sd_peak_to_peak.to_numpy()
        ax.plot(g.speed_kmh, pp, "-o", ms=3, color=color, label=f"{names[s]} H{order} forecast")
        ax.fill_between(
            g.speed_kmh, np.maximum(pp - 2 * sd, 0.0), pp + 2 * sd, color=color, alpha=0.2
        )
        if measured is not None:
            m = measured[
                (measured.signal == s)
                & (measured.order == order)
                & (measured.get("direction", direction) == direction)
            ]
            if not m.empty:
                err = 2 * m.sd_peak_to_peak if "sd_peak_to_peak" in m else None
                ax.errorbar(
                    m.speed_kmh,
                    m.peak_to_peak,
                    yerr=err,
                    fmt="o",
                    color=color,
                    label=f"{names[s]} H{order} measured",
                )
    ax.set_xlabel("speed (km/h)")
    ax.set_ylabel(f"H{order} peak-to-peak (N)")
    ax.set_title(title or f"High-speed uniformity forecast, H{order}, band +-2 sd ({direction})")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return fig


# --- Fitting a tire (SPEC §11) ---------------------------------------------------

_FIT_PANELS = {
    "deflection": ("deflection", 1e3, "deflection (mm)"),
    "contact_length": ("contact_length", 1e3, "contact length (mm)"),
    "vertical_stiffness": ("tangent_vertical_stiffness", 1e-3, "tangent stiffness (kN/m)"),
    "effective_radius": ("effective_radius", 1e3, "effective rolling radius (mm)"),
}


def fit_load_grid(result: Any, n: int = 12) -> np.ndarray:
    """``n`` loads (N) from 0.25 to 1.15 times the range of the spindle targets of a
    :class:`tirering.fit.FitResult`: the default grid of :func:`fit_curves`' model."""
    res = result.residuals
    loads = res.load[res.quantity.isin(list(_FIT_PANELS))]
    if loads.empty:
        raise ValueError("no spindle quantity (deflection, contact_length, ...) among the targets")
    return np.linspace(0.25 * loads.min(), 1.15 * loads.max(), n)


def fit_curves(
    result: Any,
    model: pd.DataFrame,
    reference: pd.DataFrame | None = None,
    title: str | None = None,
) -> Figure:
    """Model against targets for a :class:`tirering.fit.FitResult`: one panel per
    spindle quantity among the targets (deflection, contact length, tangent stiffness,
    rolling radius) against load. Lines: ``model``, the fitted tire's coupled static
    states (columns ``load`` in N and ``deflection``, ``contact_length``,
    ``effective_radius`` in m, ``tangent_vertical_stiffness`` in N/m: one row per
    :func:`tirering.static_state` on e.g. :func:`fit_load_grid`); markers with +-sd
    bars: the targets; dashed: ``reference`` (columns quantity, load, value, e.g. the
    MF 6.1 curves from :func:`tirering.tir.mf61_targets` on a finer load grid)."""
    res = result.residuals
    shown = [q for q in _FIT_PANELS if (res.quantity == q).any()]
    if not shown:
        raise ValueError("no spindle quantity (deflection, contact_length, ...) among the targets")
    model = model.sort_values("load")
    fig, axes = plt.subplots(1, len(shown), figsize=(4.2 * len(shown), 3.6), squeeze=False)
    for ax, q in zip(axes[0], shown, strict=True):
        key, scale, label = _FIT_PANELS[q]
        ax.plot(model.load / 1e3, model[key] * scale, label="model (fitted)")
        rows = res[res.quantity == q]
        ax.errorbar(
            rows.load / 1e3,
            rows.value * scale,
            yerr=rows.sd * scale,
            fmt="o",
            capsize=3,
            label="targets",
        )
        if reference is not None:
            ref = reference[reference.quantity == q].sort_values("load")
            if len(ref):
                ax.plot(ref.load / 1e3, ref.value * scale, "--", color="0.4", label="reference")
        ax.set_xlabel("load (kN)")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0][0].legend()
    fig.suptitle(title or result.tire.name)
    fig.tight_layout()
    return fig
