"""Fixtures of the report tests: a synthetic results folder and its report, built once."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from report.synthetic_results import make_results


@pytest.fixture(scope="session")
def results_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The synthetic results folder (read-only for the tests)."""
    return make_results(tmp_path_factory.mktemp("results"))


@pytest.fixture(scope="session")
def built(
    results_dir: Path, tmp_path_factory: pytest.TempPathFactory
) -> Iterator[tuple[Path, list[Path]]]:
    """The report of :func:`results_dir`, built once: (out folder, paths written)."""
    from d2cbrl.report import build_report

    out = tmp_path_factory.mktemp("report")
    yield out, build_report(results_dir, out)
