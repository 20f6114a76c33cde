"""Figures (matplotlib, headless-safe): contact pressure (paper Fig. 3) and load–deflection."""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import matplotlib

matplotlib.use("Agg", force=False)
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from .contact import ContactResult  # noqa: E402


def contact_pressure(results: Sequence[ContactResult], title: str | None = None) -> Figure:
    """Contact pressure (line load / width, kPa) along the road for several solutions,
    one curve per load: the paper's Fig. 3. Leading edge on the left (x < 0)."""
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
        if c.omega > 0:
            label += f", {c.omega:.0f} rad/s"
        ax.plot(x_mm, p_kpa, marker=".", ms=3, label=label)
    ax.set_xlabel("position along the contact x = R_e phi (mm)  [leading edge < 0]")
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
