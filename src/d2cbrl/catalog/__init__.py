"""The catalog of experiments: each declared once — its grid, its profiles and its report page.

>>> from d2cbrl.catalog import get_experiment
>>> experiment = get_experiment("exp2")
>>> experiment.n_runs("paper"), experiment.page.reproduces
(60, 'Fig. 5')

:data:`ALL_EXPERIMENTS` is the one registry that ``d2cbrl sweep`` (which runs the grids),
``d2cbrl report`` (which lays out each experiment's page from its result files) and the README's
tables read. An :class:`~.grid.Experiment` holds its axes and profiles (:mod:`.grid`) and its
:class:`~.page.Page` (:mod:`.page`): the tables, figures and claims of its report section,
with the paper's published numbers (:mod:`.paper`). The paper's four experiments are declared
in :mod:`.paper_experiments`, the studies beyond it in :mod:`.studies`; adding a study is
adding one declaration there.

Data only: the catalog imports nothing of the package but the config, so every layer above
it (the sweep, the report) may read it.
"""

from __future__ import annotations

from collections.abc import Sequence

from d2cbrl.catalog.grid import PROFILES, Axis, Experiment, RunSpec, Scale, Variant, Variants
from d2cbrl.catalog.page import Page
from d2cbrl.catalog.paper_experiments import PAPER_EXPERIMENTS
from d2cbrl.catalog.studies import STUDIES
from d2cbrl.config import TrainConfig

__all__ = [
    "ALL_EXPERIMENTS",
    "PAPER_EXPERIMENTS",
    "PROFILES",
    "STUDIES",
    "Axis",
    "Experiment",
    "Page",
    "RunSpec",
    "Scale",
    "Variant",
    "Variants",
    "experiment_configs",
    "experiment_runs",
    "get_experiment",
    "page_of",
]

#: Every experiment a sweep can run: the paper's four, then the studies beyond them.
ALL_EXPERIMENTS: dict[str, Experiment] = {**PAPER_EXPERIMENTS, **STUDIES}


def get_experiment(name: str) -> Experiment:
    """The experiment called ``name``; ValueError naming the valid ones otherwise."""
    if name not in ALL_EXPERIMENTS:
        raise ValueError(
            f"unknown experiment {name!r}; choose one of: {', '.join(ALL_EXPERIMENTS)}"
        )
    return ALL_EXPERIMENTS[name]


def experiment_runs(
    name: str, profile: str = "paper", seeds: Sequence[int] | None = None
) -> list[RunSpec]:
    """Every :class:`RunSpec` of experiment ``name`` under ``profile`` (seed-major order).

    ``seeds`` replaces the profile's seeds ``0 … k−1``. Unknown names → ValueError.
    """
    return get_experiment(name).runs(profile, seeds)


def experiment_configs(
    name: str, profile: str = "paper", seeds: Sequence[int] | None = None
) -> list[TrainConfig]:
    """The configs of :func:`experiment_runs`, in the same order."""
    return [run.config for run in experiment_runs(name, profile, seeds)]


def page_of(name: str) -> Page | None:
    """The declared report page of experiment ``name``; None for an experiment the catalog
    does not hold or that declares none (the report then gives it a generic section)."""
    experiment = ALL_EXPERIMENTS.get(name)
    return None if experiment is None else experiment.page
