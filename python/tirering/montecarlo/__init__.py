"""Monte-Carlo non-uniformity studies over production populations.

A study gives distributions for the unbalance, the tread and rim run-out harmonics,
the mounting angle and the tread-stiffness variation, and the speeds and outputs.
Samples are evaluated by the linearised frequency-domain model of the coupled tire
(``linear`` in the core; validated against time stepping in ``docs/montecarlo.md``),
in Rust batches with rayon, the GIL released. Sample i always draws from its own random
stream seeded by (seed, i): results are identical for any thread count, chunk size or
backend. With ``out=`` the study is a partitioned Parquet dataset written by whoever
computes each chunk (:mod:`.dataset`), summarised without loading it whole
(:mod:`.stats`, :mod:`.sketch`), and a study started again continues from the chunks
on disk.

Tire-parameter scatter (``[tire_scatter]``, e.g. ``k_u = {dist = "normal", mean = 0,
sd = 0.05}``) multiplies a Tire field by 1 + draw per sample; each sample then needs its
own coupled setup and linear model per speed (about 0.1–0.3 s), so such studies run at
a few samples per second per core instead of tens of thousands.

Rooms: :mod:`.study` (the schema), :mod:`.runner` (evaluation, backends),
:mod:`.dataset` (the Parquet dataset, resume, :class:`StudyResult`), :mod:`.stats`
(summaries), :mod:`.sketch` (the mergeable quantile sketch); plots live in
:mod:`tirering.plot`, match mounting and balancing in :mod:`tirering.assembly`
(re-exported here).
"""

from ..assembly import balance, match_mounting, match_mounting_rfv
from ..plot import exceedance_plot
from .dataset import StudyResult
from .runner import evaluate_chunk, run
from .sketch import QuantileSketch
from .stats import (
    exceedance,
    histogram,
    histogram_counts,
    percentiles,
    sensitivity,
    summarize,
)
from .study import OUTPUT_KINDS, STUDY_FIELDS, Study

__all__ = [
    "QuantileSketch",
    "StudyResult",
    "histogram_counts",
    "summarize",
    "OUTPUT_KINDS",
    "STUDY_FIELDS",
    "Study",
    "balance",
    "evaluate_chunk",
    "exceedance",
    "exceedance_plot",
    "histogram",
    "match_mounting",
    "match_mounting_rfv",
    "percentiles",
    "run",
    "sensitivity",
]
