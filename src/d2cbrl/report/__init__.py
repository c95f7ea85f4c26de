"""The report layer: a results folder → every experiment's tables and figures, and an index.

>>> from d2cbrl.report import build_report
>>> paths = build_report("results", "results/report")   # doctest: +SKIP

Reads result files only (``config.json``, ``episodes.csv``, ``summary.json``): no torch, no
training code. What each experiment's section shows is declared in :mod:`d2cbrl.catalog`;
this layer makes it:

=========================  ====================================================================
module                     what
=========================  ====================================================================
:mod:`.conditions`         reading a results folder: runs → conditions → experiments, and the
                           one tidy table of per-run measures they carry
:mod:`.measures`           the per-run metrics (:data:`~.measures.METRICS`)
:mod:`.stats`              one metric over a condition's seeds (mean ± std, IQM, bootstrap CI)
:mod:`.table`              the table model and its Markdown, CSV and LaTeX renderings
:mod:`.cells`              how one cell reads, and its CSV row
:mod:`.metric_tables`      the long per-metric layout (Tables I/II, Fig. 5, the summaries)
:mod:`.claims`             the claims engine: a ``ClaimSpec`` → a ``ClaimRow``, one verdict
:mod:`.paper_tables`       Fig. 6's table per (N, G), Fig. 5's δ⁰ levels beside other runs
:mod:`.study_tables`       adaptation, stale cases, probability of improvement per setting
:mod:`.readme_tables`      the README's Experiment-1 and study tables
:mod:`.figures`            per-episode curves, panels, recovery per shift, writing figures
:mod:`.paper_figures`      Figs. 5a, 5b and 6
:mod:`.studies`            exp-comm's and exp-memory's figures
:mod:`.page`               a declared page → its tables and figures
:mod:`.build`              ``build_report``: every section, written, and ``report.md``
:mod:`.readme`, :mod:`.timing`  the README's blocks; the training-time table
=========================  ====================================================================

The CLI is :mod:`~d2cbrl.report.command`. ``build_report`` is loaded lazily, so importing the
package (as the CLI does to register ``d2cbrl report``) does not import matplotlib.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

__all__ = ["build_report"]

if TYPE_CHECKING:
    from d2cbrl.report.build import build_report


def __getattr__(name: str) -> Any:
    if name == "build_report":
        from d2cbrl.report.build import build_report

        return build_report
    raise AttributeError(f"module 'd2cbrl.report' has no attribute {name!r}")
