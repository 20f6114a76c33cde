"""A mergeable quantile sketch with a stated relative error (DDSketch, Masson, Rim and Lee,
VLDB 2019), for percentiles of studies too large to hold in memory.

A value x > 0 is counted in bucket i = ceil(log_gamma x), gamma = (1 + alpha)/(1 - alpha),
which holds the values in (gamma^(i-1), gamma^i]; the bucket answers 2 gamma^i/(gamma + 1),
within relative error alpha of every value in it. Negative values are mirrored, values
with |x| < ``min_value`` share a zero bucket (answered as 0). Two sketches of the same
alpha merge by adding their bucket counts, so per-batch or per-chunk sketches combine
into the sketch of the whole in any order, with the same answer.

Error: for q in [0, 1] the answer is the order statistic of 0-based rank
r = floor(q (n - 1)) of the n values added (NaN excluded), x_(r), to within
alpha |x_(r)| (or ``min_value`` absolute when |x_(r)| < min_value).
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import parameter_error


class _Store:
    """Dense bucket counts from bucket index ``offset`` on."""

    __slots__ = ("counts", "offset")

    def __init__(self) -> None:
        self.offset = 0
        self.counts = np.zeros(0, dtype=np.int64)

    def add(self, index: np.ndarray) -> None:
        if index.size == 0:
            return
        lo, hi = int(index.min()), int(index.max())
        self._cover(lo, hi)
        self.counts += np.bincount(index - self.offset, minlength=self.counts.size)

    def add_counts(self, offset: int, counts: np.ndarray) -> None:
        if counts.size == 0:
            return
        self._cover(offset, offset + counts.size - 1)
        self.counts[offset - self.offset : offset - self.offset + counts.size] += counts

    def _cover(self, lo: int, hi: int) -> None:
        if self.counts.size == 0:
            self.offset, self.counts = lo, np.zeros(hi - lo + 1, dtype=np.int64)
            return
        new_lo = min(lo, self.offset)
        new_hi = max(hi, self.offset + self.counts.size - 1)
        if new_lo == self.offset and new_hi == self.offset + self.counts.size - 1:
            return
        grown = np.zeros(new_hi - new_lo + 1, dtype=np.int64)
        grown[self.offset - new_lo : self.offset - new_lo + self.counts.size] = self.counts
        self.offset, self.counts = new_lo, grown


class QuantileSketch:
    """Relative-error quantile sketch; see the module docstring for the error bound."""

    def __init__(self, relative_error: float = 1e-3, min_value: float = 1e-9) -> None:
        if not (isinstance(relative_error, float | int) and 0 < relative_error < 0.5):
            raise parameter_error("relative_error", relative_error, "0 < relative_error < 0.5")
        if not (isinstance(min_value, float | int) and 0 < min_value < math.inf):
            raise parameter_error("min_value", min_value, "finite and > 0")
        self.relative_error = float(relative_error)
        self.min_value = float(min_value)
        self._gamma = (1 + self.relative_error) / (1 - self.relative_error)
        self._log_gamma = math.log(self._gamma)
        self._pos = _Store()
        self._neg = _Store()
        self.zeros = 0
        self.count = 0
        self.min = math.inf
        self.max = -math.inf

    def add(self, values: np.ndarray) -> None:
        """Count the finite values of an array (NaN skipped)."""
        x = np.asarray(values, dtype=np.float64).ravel()
        x = x[np.isfinite(x)]
        if x.size == 0:
            return
        self.count += int(x.size)
        self.min = min(self.min, float(x.min()))
        self.max = max(self.max, float(x.max()))
        big = np.abs(x) >= self.min_value
        self.zeros += int(x.size - np.count_nonzero(big))
        for store, part in ((self._pos, x[big & (x > 0)]), (self._neg, -x[big & (x < 0)])):
            store.add(np.ceil(np.log(part) / self._log_gamma).astype(np.int64))

    def merge(self, other: QuantileSketch) -> None:
        """Add another sketch's counts (same relative error and min_value)."""
        if (other.relative_error, other.min_value) != (self.relative_error, self.min_value):
            raise parameter_error(
                "other", other.relative_error, f"a sketch with relative_error {self.relative_error}"
            )
        self._pos.add_counts(other._pos.offset, other._pos.counts)
        self._neg.add_counts(other._neg.offset, other._neg.counts)
        self.zeros += other.zeros
        self.count += other.count
        self.min = min(self.min, other.min)
        self.max = max(self.max, other.max)

    def quantile(self, q: float) -> float:
        """The value of rank floor(q (n - 1)), within the stated error; NaN if empty."""
        if not 0.0 <= q <= 1.0:
            raise parameter_error("q", q, "0 <= q <= 1")
        if self.count == 0:
            return math.nan
        rank = math.floor(q * (self.count - 1))
        # ascending order: negative buckets from the largest magnitude down, zero, positive
        neg = self._neg.counts[::-1]
        n_neg = int(neg.sum())
        if rank < n_neg:
            j = int(np.searchsorted(np.cumsum(neg), rank, side="right"))
            i = self._neg.offset + self._neg.counts.size - 1 - j
            value = -self._representative(i)
        elif rank < n_neg + self.zeros:
            value = 0.0
        else:
            cum = np.cumsum(self._pos.counts)
            j = int(np.searchsorted(cum, rank - n_neg - self.zeros, side="right"))
            value = self._representative(self._pos.offset + j)
        # the true value lies in [min, max]: clamping never moves the answer away from it
        return float(min(max(value, self.min), self.max))

    def _representative(self, i: int) -> float:
        return 2.0 * math.exp(i * self._log_gamma) / (self._gamma + 1.0)
