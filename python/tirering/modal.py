"""Ring modes: modal coefficients, free-wave frequencies and the flexibility kernel (SPEC §3)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from . import _tirering, units
from .errors import require_real
from .tire import Tire
from .units import CONTACT_DEFAULTS


def _check_omega(omega: float, tire: Tire | None = None) -> float:
    """A spin speed (rad/s) >= 0 and, given the tire, at most the spin of
    :data:`units.SPEED_KMH_MAX` at the ring radius R."""
    top = units.max_omega(tire) if tire is not None else math.inf
    return require_real(
        "omega", omega, f"finite, >= 0 and <= {top:.4g} rad/s", lambda v: 0 <= v <= top
    )


def _modes(name: str, n: int, low: int) -> int:
    """A mode-number bound as an int from ``low`` to the core's largest (SPEC §8)."""
    return units.n_max(n, (low, units.N_MAX_KERNEL[1]), name)


def modal_coefficients(tire: Tire, n_max: int = 10, omega: float = 0.0) -> pd.DataFrame:
    """m_n, g_n, c_n, k_n (per unit circumferential length) for n = 0..n_max at spin
    speed ``omega`` (rad/s), as a DataFrame with columns n, m, g, c, k."""
    d = _tirering.modal_coefficients(
        units.tire(tire), _modes("n_max", n_max, 0), _check_omega(omega, tire)
    )
    return pd.DataFrame({k: getattr(d, k) for k in ("n", "m", "g", "c", "k")})


def natural_frequencies(tire: Tire, n_max: int = 6, omega: float = 0.0) -> pd.DataFrame:
    """Free-wave frequencies (Hz) of modes n = 0..n_max at spin speed ``omega`` (rad/s).

    Columns: n, f_rot_fwd, f_rot_bwd (rotating frame, S_n -/+ a_n) and f_fix_fwd,
    f_fix_bwd (fixed frame, (S_n - a_n) + n omega and (S_n + a_n) - n omega). The
    fixed-frame frequencies stay positive at every speed (their product is w0_n^2);
    the one sign change is the rotating-frame forward wave of n = 1, S_1 - a_1 =
    w0_1 - omega, which is negative (the wave runs backward relative to the tread)
    above omega = w0_1.
    """
    d = _tirering.wave_frequencies(
        units.tire(tire), _modes("n_max", n_max, 0), _check_omega(omega, tire)
    )
    two_pi = 2.0 * np.pi
    return pd.DataFrame(
        {
            "n": d.n,
            "f_rot_fwd": d.rot_fwd / two_pi,
            "f_rot_bwd": d.rot_bwd / two_pi,
            "f_fix_fwd": d.fix_fwd / two_pi,
            "f_fix_bwd": d.fix_bwd / two_pi,
        }
    )


def flexibility_matrix(
    tire: Tire,
    omega: float = 0.0,
    *,
    n_min: int = 0,
    n_max: int = CONTACT_DEFAULTS["n_max"],
    window: float = CONTACT_DEFAULTS["window"],
    node_spacing: float = CONTACT_DEFAULTS["node_spacing"],
) -> tuple[np.ndarray, np.ndarray]:
    """The dense flexibility matrix T (3N x 3N, node-major [u, v, beta] per node) on the
    uniform window grid, with the node angles: ``phi, T = flexibility_matrix(tire)``.

    ``U = T @ Q`` with ``Q = [F_r/R, F_t/R, M/R^2]`` per node (SPEC §3), at the spin
    ``omega`` (rad/s)."""
    return _tirering.flexibility_matrix(
        units.tire(tire),
        _check_omega(omega, tire),
        _modes("n_min", n_min, 0),
        n_max=_modes("n_max", n_max, units.N_MAX_KERNEL[0]),
        window=units.window(window),
        node_spacing=units.node_spacing(node_spacing),
    )


def modal_block(
    tire: Tire,
    delta: float,
    omega: float = 0.0,
    *,
    n_min: int = 0,
    n_max: int = CONTACT_DEFAULTS["n_max"],
) -> np.ndarray:
    """The 3x3 block T(delta) of the flexibility kernel by the direct modal sum, at the
    angle ``delta`` (rad) between load and response and the spin ``omega`` (rad/s)."""
    return _tirering.modal_block(
        units.tire(tire),
        _check_omega(omega, tire),
        # T is 2 pi periodic in delta: reduce exactly (a huge delta would lose cos/sin)
        math.remainder(require_real("delta", delta, "finite (rad)"), 2 * math.pi),
        _modes("n_min", n_min, 0),
        _modes("n_max", n_max, units.N_MAX_KERNEL[0]),
    )


def point_load_stiffness(tire: Tire, n_max: int = CONTACT_DEFAULTS["n_max"]) -> float:
    """Radial stiffness of the standalone ring (rim fixed) under a point load, R / T_uu(0) (N/m)."""
    return units.tire(tire).R / float(modal_block(tire, 0.0, n_max=n_max)[0, 0])
