"""Identification, the design room: the linear map from source phasors to measured
harmonics, taken from the fast solver (SPEC §12).

The fast (linearised) solver is linear in every source phasor once the mass matrix is
fixed, so a measured harmonic ``C = A e^{-i p}`` is ``C = sum_j G_j z_j`` with

- ``z = Y_k e^{i k theta_k}`` for tread run-out (m), rim run-out (m, its contribution
  turned by the mounting angle: ``z_rim e^{-i k theta_m}``) and stiffness variation
  ``e_k`` (1), each at order k;
- ``z = m_a e^{i theta_a}`` for the unbalance (kg), order 1 only.

Each ``G_j`` is taken from the fast solver by superposition as a real 2x2 block (two
real unit sources per complex unknown; the map is not assumed complex-analytic).
Reverse-direction runs use the mirror rule of SPEC §10: a reverse run is a forward run
of the mirrored tire (every angle -> -theta, so ``z -> conj(z)``) with Fx and My of
flipped sign. Known sources enter as the fixed response ``y0``.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import parameter_error
from ..nonuniformity import Runout, StiffnessVariation, Unbalance
from ..rolling import SIGNALS, Case, SteadyHarmonics, steady_harmonics
from ..tire import Tire
from ..units import UNBALANCE_MASS_MAX
from .measurements import _Data

#: Sources that can be identified, with their unit and the orders they act at.
SOURCES = ("unbalance", "runout", "rim_runout", "stiffness_variation")
UNITS = {"unbalance": "kg", "runout": "m", "rim_runout": "m", "stiffness_variation": "1"}
#: Flip of the reported sign per signal in a reverse run (SPEC §10 mirror rule).
_MIRROR_SIGN = {"fz": 1.0, "fx": -1.0, "my": -1.0}
# Unit-source sizes used for superposition (the fast solver is exactly linear in them;
# small enough to pass every magnitude check at any order).
_UNIT = {"runout": 1e-5, "stiffness_variation": 1e-3, "unbalance": 1e-6}


def _phasors(h: SteadyHarmonics, orders: Sequence[int]) -> dict[str, np.ndarray]:
    """Complex harmonics C_k = A_k e^{-i p_k} per signal at the given orders."""
    out = {}
    idx = np.asarray(orders) - 1
    for s in SIGNALS:
        t = h.harmonics(s)
        amp, ph = t["amplitude"].to_numpy(), t["phase"].to_numpy()
        out[s] = amp[idx] * np.exp(-1j * ph[idx])
    return out


class _Model:
    """Forward unit responses of the fast solver, per speed, with the mass matrix
    holding the reference unbalance mass ``m_ref``."""

    def __init__(
        self,
        tire: Tire,
        load: float,
        orders: Sequence[int],
        drum_radius: float | None,
        counterbalance: bool,
        sources: Iterable[str] = SOURCES,
    ) -> None:
        self.tire, self.load, self.orders = tire, float(load), tuple(orders)
        self.drum_radius, self.counterbalance = drum_radius, counterbalance
        self.n_harmonics = max(self.orders)
        # the run-out and stiffness unit responses are computed only where needed
        self.sources = frozenset(sources)
        self._cache: dict[tuple[float, float], dict[str, np.ndarray]] = {}

    def replace(self, tire: Tire) -> _Model:
        """The same machine and sources on another tire (a calibration step)."""
        return _Model(
            tire, self.load, self.orders, self.drum_radius, self.counterbalance, self.sources
        )

    def _call(self, speed: float, case: Case) -> dict[str, np.ndarray]:
        h = steady_harmonics(
            self.tire,
            speed,
            self.load,
            unbalance=case.unbalance,
            counterbalance=case.counterbalance,
            runout=case.runout,
            stiffness_variation=case.stiffness_variation,
            n_harmonics=self.n_harmonics,
            drum_radius=self.drum_radius,
        )
        return _phasors(h, self.orders)

    def columns(self, speed: float, m_ref: float) -> dict[str, np.ndarray]:
        """Per source, an array (signal, order, 2) of complex responses to the unit
        real (``[..., 0]``) and imaginary (``[..., 1]``) part of its phasor."""
        key = (float(speed), float(m_ref))
        if key in self._cache:
            return self._cache[key]
        m_u = _UNIT["unbalance"]
        mass = m_ref if m_ref > 0 else m_u
        cb = self.counterbalance

        def unb(angle: float) -> Unbalance:
            return Unbalance(mass=mass, angle=angle)

        base = self._call(speed, Case(unbalance=unb(0.0), counterbalance=cb))
        base_i = self._call(speed, Case(unbalance=unb(math.pi / 2), counterbalance=cb))
        n = self.n_harmonics + 1
        ones = tuple(1.0 if k in self.orders else 0.0 for k in range(n))
        zeros = (0.0,) * n
        cols: dict[str, np.ndarray] = {}
        zero = np.zeros((len(SIGNALS), len(self.orders), 2), complex)
        for name in ("runout", "stiffness_variation"):
            if name not in self.sources and not (name == "runout" and "rim_runout" in self.sources):
                cols[name] = zero
                continue
            amp = _UNIT[name]
            parts = []
            for c, s in ((ones, zeros), (zeros, ones)):
                cs = (tuple(amp * v for v in c), tuple(amp * v for v in s))
                case = (
                    Case(unbalance=unb(0.0), counterbalance=cb, runout=Runout(*cs))
                    if name == "runout"
                    else Case(
                        unbalance=unb(0.0),
                        counterbalance=cb,
                        stiffness_variation=StiffnessVariation(*cs),
                    )
                )
                r = self._call(speed, case)
                parts.append({sg: (r[sg] - base[sg]) / amp for sg in SIGNALS})
            cols[name] = np.stack([np.stack([parts[0][sg], parts[1][sg]], -1) for sg in SIGNALS], 0)
        order1 = np.asarray([1.0 if k == 1 else 0.0 for k in self.orders])
        cols["unbalance"] = np.stack(
            [
                np.stack([base[sg] / mass * order1, base_i[sg] / mass * order1], -1)
                for sg in SIGNALS
            ],
            0,
        )
        cols["rim_runout"] = cols["runout"]
        self._cache[key] = cols
        return cols

    def prewarm(self, speeds: Iterable[float], m_ref: float) -> None:
        """Build the per-speed linear models and unit responses in parallel threads (the
        binding releases the GIL while it builds)."""
        todo = sorted({float(v) for v in speeds} - {v for v, m in self._cache if m == m_ref})
        if len(todo) < 2:
            return
        workers = min(len(todo), os.cpu_count() or 1)
        with ThreadPoolExecutor(max_workers=workers) as ex:
            list(ex.map(lambda v: self.columns(v, m_ref), todo))


def _block(
    cols: dict[str, np.ndarray],
    source: str,
    signal: str,
    order_index: int,
    order: int,
    direction: str,
    mounting: float,
) -> np.ndarray:
    """Real 2x2 block: (Re C, Im C) of one measured harmonic per (Re z, Im z)."""
    g = cols[source][SIGNALS.index(signal), order_index]  # complex (2,)
    b = np.array([[g[0].real, g[1].real], [g[0].imag, g[1].imag]])
    if source == "rim_runout":
        # assembly phasor gets z_rim e^{-i k theta_m}
        a = -order * mounting
        b = b @ np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    if direction == "reverse":
        b = _MIRROR_SIGN[signal] * b @ np.diag([1.0, -1.0])
    return b


# ---------------------------------------------------------------- known sources


def _known_phasors(
    known: Any, orders: Sequence[int]
) -> tuple[dict[tuple[str, int], complex], bool]:
    """Known sources as phasors per (source, order), and the counterbalance flag."""
    items: list[Any]
    if known is None:
        items = []
    elif isinstance(known, Mapping):
        items = [Case(**known)]
    elif isinstance(known, Case | Runout | StiffnessVariation | Unbalance):
        items = [known]
    elif isinstance(known, Sequence):
        items = list(known)
    else:
        raise parameter_error(
            "known", type(known).__name__, "a Case, Runout, StiffnessVariation, Unbalance or list"
        )
    z: dict[tuple[str, int], complex] = {}
    counterbalance = False

    def add(src: str, k: int, v: complex) -> None:
        z[(src, k)] = z.get((src, k), 0j) + v

    def fourier(src: str, f: Any) -> None:
        for k in orders:
            if k < len(f.cos):
                add(src, k, complex(f.cos[k], f.sin[k]))

    def unbalance(u: Unbalance) -> None:
        if u.radius is not None:  # G holds the unbalance at the run's nominal R_e
            raise parameter_error(
                "known.unbalance.radius", u.radius, "None (at the nominal rolling radius)"
            )
        add("unbalance", 1, u.mass * complex(math.cos(u.angle), math.sin(u.angle)))

    for it in items:
        if isinstance(it, Unbalance):
            unbalance(it)
        elif isinstance(it, StiffnessVariation):
            fourier("stiffness_variation", it)
        elif isinstance(it, Runout):
            fourier("runout", it)
        elif isinstance(it, Case):
            if it.unbalance is not None:
                unbalance(it.unbalance)
            counterbalance = counterbalance or it.counterbalance
            if it.runout is not None:
                fourier("runout", it.runout)
            if it.stiffness_variation is not None:
                fourier("stiffness_variation", it.stiffness_variation)
            if it.rim_runout is not None:
                if it.mounting_angle != 0.0:
                    raise parameter_error(
                        "known.mounting_angle",
                        it.mounting_angle,
                        "0 (the mounting comes from the measurements' mounting_angle column)",
                    )
                fourier("rim_runout", it.rim_runout)
        else:
            raise parameter_error("known", type(it).__name__, "Case, Runout, ... objects")
    return z, counterbalance


# ---------------------------------------------------------------- the problem of one order


@dataclass
class _Order:
    """The linear problem of one order: the measurement rows ``sel``, the design ``a``
    (2n, 2p) for the source names ``names`` and the known sources' response ``y0``."""

    order: int
    sel: np.ndarray
    names: list[str]
    a: np.ndarray
    y0: np.ndarray


def _row(
    cols: dict[str, np.ndarray],
    signal: str,
    oi: int,
    k: int,
    direction: str,
    mount: float,
    names: Sequence[str],
    known: Mapping[tuple[str, int], complex],
) -> tuple[np.ndarray, np.ndarray]:
    """One harmonic's known-source response ``y0`` (2,) (Re C, Im C) and its design
    row block (2, 2p) for the source ``names``."""
    y = np.zeros(2)
    for (src, kk), z in known.items():
        if kk == k:
            y += _block(cols, src, signal, oi, k, direction, mount) @ [z.real, z.imag]
    a = np.zeros((2, 2 * len(names)))
    for i, src in enumerate(names):
        a[:, 2 * i : 2 * i + 2] = _block(cols, src, signal, oi, k, direction, mount)
    return y, a


def _response(
    cols: dict[str, np.ndarray],
    signal: str,
    oi: int,
    k: int,
    direction: str,
    mount: float,
    names: Sequence[str],
    x: np.ndarray,
    known: Mapping[tuple[str, int], complex],
) -> tuple[np.ndarray, np.ndarray]:
    """(Re C, Im C) of one harmonic and its design row block (2, 2p)."""
    y, a = _row(cols, signal, oi, k, direction, mount, names, known)
    return y + a @ x, a


def _assemble(
    model: _Model,
    data: _Data,
    orders: Sequence[int],
    names_k: Mapping[int, list[str]],
    known_z: Mapping[tuple[str, int], complex],
    m_ref: float,
) -> list[_Order]:
    """The linear problem of each order on ``model``'s tire."""
    parts = []
    for oi, k in enumerate(orders):
        sel = np.flatnonzero(data.order == k)
        names = names_k[k]
        a = np.zeros((2 * len(sel), 2 * len(names)))
        y0 = np.zeros(2 * len(sel))
        for r, i in enumerate(sel):
            cols = model.columns(float(data.speed[i]), m_ref)
            args = (str(data.signal[i]), oi, k, str(data.direction[i]), float(data.mount[i]))
            y0[2 * r : 2 * r + 2], a[2 * r : 2 * r + 2] = _row(cols, *args, names, known_z)
        parts.append(_Order(k, sel, names, a, y0))
    return parts


def _modelled(parts: list[_Order], xs: Sequence[np.ndarray], n_rows: int) -> np.ndarray:
    """Complex model harmonics of every measurement row."""
    c = np.zeros(n_rows, complex)
    for p, x in zip(parts, xs, strict=True):
        f = p.a @ x + p.y0
        c[p.sel] = f[0::2] + 1j * f[1::2]
    return c


def _unknowns(unknown: Sequence[str], order: int, separate_rim: bool, known_keys: set) -> list[str]:
    names = []
    for u in unknown:
        if u == "unbalance" and order != 1:
            continue
        if (u, order) in known_keys:
            continue
        names.append(u)
    if separate_rim and "runout" in names and "rim_runout" not in names:
        if ("rim_runout", order) not in known_keys:
            names.append("rim_runout")
    return names


def _unbalance_mass(
    names_k: Mapping[int, list[str]], xs: Mapping[int, np.ndarray], known: complex
) -> float | None:
    """The estimated plus known unbalance mass, or None when it is not estimated."""
    if 1 not in names_k or "unbalance" not in names_k[1]:
        return None
    i = names_k[1].index("unbalance")
    x1 = xs[1]
    # a confounded group's minimum-norm value may be large: stay within the core's limit
    return min(abs(complex(x1[2 * i], x1[2 * i + 1]) + known), UNBALANCE_MASS_MAX)
