"""The report pages declared in the catalog: checked where they are declared, names unique."""

from __future__ import annotations

import pytest

from d2cbrl.catalog import ALL_EXPERIMENTS, PAPER_EXPERIMENTS, Axis, Experiment, Scale, page_of
from d2cbrl.catalog.page import ClaimSpec, ClaimsTable, MetricsTable, Page, learner


def test_a_claim_spec_names_a_known_statistic() -> None:
    with pytest.raises(ValueError, match="statistic must be one of"):
        ClaimSpec("t", "average_reward", "median", "reward", ours=learner("d2cbrl"))
    with pytest.raises(ValueError, match="statistic must be one of"):  # a seeds statistic
        ClaimSpec("t", "average_reward", "difference", "reward", ours={}, baseline={}, cells=("x",))


def test_only_a_value_claim_goes_without_a_baseline() -> None:
    with pytest.raises(ValueError, match="baseline is None exactly for 'value'"):
        ClaimSpec("t", "success_rate", "difference", "pp", ours=learner("d2cbrl"))
    with pytest.raises(ValueError, match="baseline is None exactly for 'value'"):
        ClaimSpec("t", "success_rate", "value", "pp", ours={}, baseline={})


def test_a_trend_claim_names_its_field() -> None:
    with pytest.raises(ValueError, match="along is set exactly for 'spearman_rho'"):
        ClaimSpec("t", "success_rate", "spearman_rho", "rho", ours={}, baseline={}, cells=("a",))


def test_a_claims_table_does_not_mix_seeds_and_cells() -> None:
    seeds = ClaimSpec("a", "success_rate", "value", "pp", ours={})
    cells = ClaimSpec("b", "success_rate", "mean", "pp", ours={}, baseline={}, cells=("x",))
    with pytest.raises(ValueError, match="all over seeds or all across cells"):
        ClaimsTable("c", "C", (seeds, cells))


def _experiment(page: Page) -> Experiment:
    return Experiment(
        name="exp-test",
        description="d",
        axes=(Axis("n_agents", "env.n_agents", (2, 4)),),
        profiles={"paper": Scale(1, {}), "quick": Scale(1, {}), "smoke": Scale(1, {})},
        page=page,
    )


def test_a_page_groups_only_by_fields_its_axes_set() -> None:
    assert _experiment(Page("T", settings=("env.n_agents",))).fields == ("env.n_agents",)
    with pytest.raises(ValueError, match=r"settings field 'env\.grid_size' is set by none"):
        _experiment(Page("T", settings=("env.grid_size",)))
    claim = ClaimSpec(
        "t", "success_rate", "mean", "pp", ours={}, baseline={}, cells=("env.grid_size",)
    )
    with pytest.raises(ValueError, match=r"cells field 'env\.grid_size'"):
        _experiment(Page("T", tables=(ClaimsTable("c", "C", (claim,)),)))


def test_page_table_names_the_declared_ones() -> None:
    page = Page("T", tables=(MetricsTable("a_table", "A", ("success_rate",)),))
    assert page.table("a_table").name == "a_table"
    with pytest.raises(ValueError, match="it has: a_table"):
        page.table("nope")


def test_the_paper_artefacts_are_the_pages() -> None:
    assert PAPER_EXPERIMENTS["exp1-coords"].artefacts == ("table1", "fig3a", "fig3b")
    assert ALL_EXPERIMENTS["readings-coords"].artefacts == ()  # no page: the generic section
    assert page_of("readings-coords") is None and page_of("nope") is None


def test_every_file_a_page_names_is_its_own() -> None:
    """Tables and figures are written flat into one folder: no two entries share a name."""
    names: list[str] = []
    for experiment in ALL_EXPERIMENTS.values():
        if experiment.page is not None:
            names += [t.name for t in experiment.page.tables]
            names += [getattr(f, "name", getattr(f, "stem", "")) for f in experiment.page.figures]
    assert len(names) == len(set(names))
