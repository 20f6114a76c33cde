"""Grid refinement of the time-stepping harmonics (issue #20): every harmonic of Fz, Fx
and My above 1 % of its H1 changes by less than 5 % of itself (or 0.05 N peak to peak)
from the default node spacing (2 mm) to a 4x finer one (0.5 mm).

The drum case is the one the issue reports (paper tire, 120 km/h, 4 kN, 0.2 mm
first-order run-out, 854 mm drum: Fx H3 4.85 N at 2 mm, 1.51 N at 0.5 mm, larger than
the 3.26 N H1). It fails for the reason docs/model.md gives under "Grid refinement of
the harmonics" (the trailing edge's tangential traction summed over whole node cells)
and is marked as an expected failure, strictly: once the edges are integrated within
a cell it passes and the marker has to go. The wider scan is
``python benches/drum_study.py --only-refinement``.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
import pandas as pd
import pytest

import tirering as tr

RUNOUT = tr.Runout.harmonic(0.2e-3, 0.0)


class _Harmonics(Protocol):
    def harmonics(self, name: str = "fz") -> pd.DataFrame: ...


def refinement_score(coarse: _Harmonics, fine: _Harmonics) -> float:
    """Largest change of a reported harmonic above 1 % of its H1, in units of what
    refinement may move it (5 % of itself or 0.05 N pp): <= 1 passes."""
    worst = 0.0
    for signal in ("fz", "fx", "my"):
        a = coarse.harmonics(signal).peak_to_peak.to_numpy()
        b = fine.harmonics(signal).peak_to_peak.to_numpy()
        big = np.maximum(a, b)
        keep = big > 0.01 * max(a[0], b[0])
        allowed = np.maximum(0.05 * big, 0.05)
        if keep.any():
            worst = max(worst, float(np.max(np.abs(a - b)[keep] / allowed[keep])))
    return worst


def test_the_score_sees_a_change_and_ignores_small_harmonics() -> None:
    class Fake:
        def __init__(self, pp: list[float]) -> None:
            self.pp = pp

        def harmonics(self, name: str = "fz") -> pd.DataFrame:
            return pd.DataFrame({"peak_to_peak": self.pp})

    same = Fake([10.0, 0.05, 0.0])
    assert refinement_score(same, same) == 0.0
    # H2 below 1 % of H1 does not count; H1 moved by 1 N of 11 is 1 / 0.55 of the allowed
    assert refinement_score(Fake([10.0, 0.09]), Fake([11.0, 0.0])) == pytest.approx(1.0 / 0.55)


@pytest.mark.xfail(
    strict=True,
    reason="issue #20: trailing-edge traction summed over whole node cells "
    "(docs/model.md, grid refinement of the harmonics)",
)
def test_drum_harmonics_converge_under_refinement() -> None:
    tire = tr.Tire.paper_205_55r16()
    runs = [
        tr.simulate(
            tire, 120.0, 4000.0, runout=RUNOUT, drum_radius=tr.LSU_DRUM_RADIUS, node_spacing=ds
        )
        for ds in (2e-3, 0.5e-3)
    ]
    assert refinement_score(*runs) <= 1.0
