"""From measured force harmonics to non-uniformity sources, and on to a high-speed
uniformity forecast (SPEC §12).

The package's rooms, each building on the ones before it:

- :mod:`.noise`: the covariance of a measured harmonic (sd columns, relative noise,
  the model-error floor ``MODEL_ERROR``);
- :mod:`.measurements`: reading and checking the measured harmonics
  (:func:`read_measurements`);
- :mod:`.design`: the linear map from source phasors to harmonics, taken from the fast
  solver by superposition, with the mirror rule for reverse runs (``SOURCES``);
- :mod:`.linear`: weighted complex least squares per order, the rank test
  (``RANK_TOL``, :class:`ConfoundedGroup`) and the noise level from the residuals;
- :mod:`.calibrate`: Tire fields freed by ``calibrate=`` (``CALIBRATABLE``);
- :mod:`.magnitudes`: the non-linear fit of rows without a phase, its starts and
  local optima;
- :mod:`.result`: :class:`Identification`, its forecast (``predict``) and report;
- :mod:`.estimate`: :func:`identify`, which checks its arguments and runs the linear or
  the non-linear estimator.
"""

from .calibrate import CALIBRATABLE, CALIBRATE_MIN_SPEEDS
from .design import SOURCES, UNITS
from .estimate import DEFAULT_UNKNOWN, identify
from .linear import RANK_TOL, ConfoundedGroup
from .measurements import DIRECTIONS, SIGNALS, read_measurements
from .noise import MODEL_ERROR
from .result import Identification

__all__ = [
    "CALIBRATABLE",
    "CALIBRATE_MIN_SPEEDS",
    "DEFAULT_UNKNOWN",
    "DIRECTIONS",
    "MODEL_ERROR",
    "RANK_TOL",
    "SIGNALS",
    "SOURCES",
    "UNITS",
    "ConfoundedGroup",
    "Identification",
    "identify",
    "read_measurements",
]
