"""``exp-pogema``: exp-sharing's learners on POGEMA's random maps, as data (its grid and
profiles); its configs are checked without the pogema package."""

from __future__ import annotations

import pytest

from d2cbrl.catalog import STUDIES, experiment_runs, page_of

LEARNERS = {
    ("idqn", True),
    ("param_sharing", True),
    ("shared_replay", True),
    ("dqn_sh_cbr", True),
    ("d2cbrl", True),
    ("d2cbrl", False),
}


@pytest.mark.parametrize(("profile", "seeds"), [("paper", 5), ("quick", 3), ("smoke", 1)])
def test_the_grid_is_six_learners_two_tasks_two_team_sizes(profile: str, seeds: int) -> None:
    runs = experiment_runs("exp-pogema", profile)
    assert len(runs) == 6 * 2 * 2 * seeds
    assert len({r.run_id for r in runs}) == len(runs)
    assert {r.seed for r in runs} == set(range(seeds))
    cells = {
        (r.config.algo, r.config.sharing, r.config.env.pogema.targets, r.config.env.n_agents)
        for r in runs
    }
    assert cells == {
        (algo, sharing, targets, n)
        for algo, sharing in LEARNERS
        for targets in ("shared", "per_agent")
        for n in (2, 8)
    }
    for run in runs:
        env = run.config.env
        assert env.kind == "pogema" and env.pogema.density == 0.3  # POGEMA's default density
        assert env.pogema.map is None  # random maps, a new one every shift_every episodes
        assert run.config.episodes // env.shift_every >= 2  # at least one shift per run


def test_the_paper_profile_is_32_by_32_a_new_map_every_100_episodes_algorithm_1() -> None:
    for run in experiment_runs("exp-pogema", "paper"):
        c = run.config
        assert (c.env.pogema.height, c.env.pogema.width) == (32, 32)
        assert (c.episodes, c.env.shift_every, c.env.max_steps) == (500, 100, 500)
        assert c.dqn.train_frequency == 1 and c.env.view_size == 9


def test_the_quick_profile_updates_every_4th_step_at_n_8_only() -> None:
    runs = experiment_runs("exp-pogema", "quick")
    for run in runs:
        c = run.config
        assert (c.env.pogema.height, c.episodes, c.env.shift_every, c.env.max_steps) == (
            12,
            60,
            30,
            48,
        )
        assert c.dqn.train_frequency == (4 if c.env.n_agents == 8 else 1)
        # ε reaches the paper's value just before the first shift, as in the other quick rows
        assert c.exploration.decay**c.env.shift_every == pytest.approx(0.95**100)
    assert runs[0].label == {"learner": "idqn", "targets": "shared", "n_agents": "N=2"}


def test_its_page_compares_per_setting_with_the_benchmark_metrics() -> None:
    page = page_of("exp-pogema")
    assert page is not None and page is STUDIES["exp-pogema"].page
    assert page.settings == ("env.pogema.targets", "env.n_agents")
    table = page.table("exp_pogema_table")
    assert {"isr", "csr", "sum_of_costs", "makespan", "conflicts"} <= set(table.metrics)
    assert {"success_rate", "average_reward", "recovery_after_shift"} <= set(table.metrics)
    per_agent = page.table("exp_pogema_poi_per_agent")
    assert per_agent.where == {"env.pogema.targets": "per_agent"} and per_agent.overall_only
    assert page.readme_tables == ("exp_pogema_poi_per_agent",)
