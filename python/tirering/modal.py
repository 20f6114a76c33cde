"""Ring modes: modal coefficients, free-wave frequencies and the flexibility kernel (SPEC §3)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from . import _tirering
from .errors import require_int, require_real
from .tire import Tire


def _check_omega(omega: float) -> float:
    return require_real("omega", omega, "finite and >= 0 rad/s", lambda v: v >= 0)


def _modes(name: str, n: int, low: int) -> int:
    """A mode-number bound as an int in low..2000 (SPEC §8)."""
    return require_int(name, n, f"an integer {low}..2000", lambda v: low <= v <= 2000)


def _grid(window: float, node_spacing: float) -> tuple[float, float]:
    return (
        require_real("window", window, "0 < window <= pi/2 rad", lambda v: 0 < v <= np.pi / 2),
        require_real(
            "node_spacing", node_spacing, "1e-4 <= node_spacing <= 5e-3 m", lambda v: v > 0
        ),
    )


def modal_coefficients(tire: Tire, n_max: int = 10, omega: float = 0.0) -> pd.DataFrame:
    """m_n, g_n, c_n, k_n (per unit circumferential length) for n = 0..n_max at spin
    speed ``omega`` (rad/s), as a DataFrame with columns n, m, g, c, k."""
    d = _tirering.modal_coefficients(tire, _modes("n_max", n_max, 0), _check_omega(omega))
    return pd.DataFrame({k: d[k] for k in ("n", "m", "g", "c", "k")})


def natural_frequencies(tire: Tire, n_max: int = 6, omega: float = 0.0) -> pd.DataFrame:
    """Free-wave frequencies (Hz) of modes n = 0..n_max at spin speed ``omega`` (rad/s).

    Columns: n, f_rot_fwd, f_rot_bwd (rotating frame, S_n -/+ a_n) and f_fix_fwd,
    f_fix_bwd (fixed frame, (S_n - a_n) + n omega and (S_n + a_n) - n omega). The
    fixed-frame backward wave turns negative above the mode's critical speed.
    """
    d = _tirering.wave_frequencies(tire, _modes("n_max", n_max, 0), _check_omega(omega))
    two_pi = 2.0 * np.pi
    return pd.DataFrame(
        {
            "n": d["n"],
            "f_rot_fwd": d["rot_fwd"] / two_pi,
            "f_rot_bwd": d["rot_bwd"] / two_pi,
            "f_fix_fwd": d["fix_fwd"] / two_pi,
            "f_fix_bwd": d["fix_bwd"] / two_pi,
        }
    )


def flexibility_matrix(
    tire: Tire,
    omega: float = 0.0,
    *,
    n_min: int = 0,
    n_max: int = 100,
    window: float = 0.4,
    node_spacing: float = 0.002,
) -> tuple[np.ndarray, np.ndarray]:
    """The dense flexibility matrix T (3N x 3N, node-major [u, v, beta] per node) on the
    uniform window grid, with the node angles: ``phi, T = flexibility_matrix(tire)``.

    ``U = T @ Q`` with ``Q = [F_r/R, F_t/R, M/R^2]`` per node (SPEC §3)."""
    return _tirering.flexibility_matrix(
        tire,
        _check_omega(omega),
        _modes("n_min", n_min, 0),
        _modes("n_max", n_max, 8),
        *_grid(window, node_spacing),
    )


def modal_block(
    tire: Tire, delta: float, omega: float = 0.0, *, n_min: int = 0, n_max: int = 100
) -> np.ndarray:
    """The 3x3 block T(delta) of the flexibility kernel by the direct modal sum."""
    return _tirering.modal_block(
        tire,
        _check_omega(omega),
        require_real("delta", delta, "finite (rad)"),
        _modes("n_min", n_min, 0),
        _modes("n_max", n_max, 8),
    )


def point_load_stiffness(tire: Tire, n_max: int = 100) -> float:
    """Radial stiffness of the standalone ring (rim fixed) under a point load, R / T_uu(0) (N/m)."""
    return tire.R / float(modal_block(tire, 0.0, n_max=n_max)[0, 0])
