"""The report layer: a results folder → the paper's tables and figures (docs/design.md#run-folder).

>>> from d2cbrl.report import build_report
>>> paths = build_report("results", "results/report")   # doctest: +SKIP

Reads result files only (``config.json``, ``episodes.csv``, ``summary.json``): no torch, no
training code. Modules: :mod:`~d2cbrl.report.paper` (the paper's published numbers),
:mod:`~d2cbrl.report.conditions` (reading and grouping runs), :mod:`~d2cbrl.report.tables`,
:mod:`~d2cbrl.report.figures`, :mod:`~d2cbrl.report.build` and the CLI in
:mod:`~d2cbrl.report.command`. ``build_report`` is loaded lazily, so importing the package (as
the CLI does to register ``d2cbrl report``) does not import matplotlib.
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
