"""The adaptation table and the recovery-per-shift figure of every experiment: their numbers
equal the metrics' (on the synthetic results) and hand-computed values (on hand-made runs)."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from d2cbrl import episodes, metrics
from d2cbrl.config import TrainConfig
from d2cbrl.io import atomic_write_json
from d2cbrl.report import build_report, figures
from d2cbrl.report.conditions import load_experiment
from d2cbrl.report.measures import METRICS
from episode_rows import Row, make_row
from report.synthetic_results import base_config, write_run

EXPERIMENTS = {
    "exp1-coords": "exp1_coords",
    "exp1-nocoords": "exp1_nocoords",
    "exp2": "exp2",
    "exp3": "exp3",
}
# summary.json key -> the adaptation table's scale (percent for rates)
SCALES = {
    "recovery_after_shift": 1.0,
    "zero_shot_success_after_shift": 100.0,
    "success_auc20_after_shift": 100.0,
    "post_shift_collisions": 1.0,
    "post_shift_case_collision_share": 100.0,
}


def _csv_rows(path: Path) -> list[dict[str, str]]:
    return list(csv.DictReader(io.StringIO(path.read_text())))


def _md_rows(path: Path) -> list[list[str]]:
    lines = [line for line in path.read_text().splitlines() if line.startswith("|")]
    return [[cell.strip() for cell in line.strip("|").split("|")] for line in lines[2:]]


def test_every_experiment_gets_an_adaptation_table_in_report_md(
    built: tuple[Path, list[Path]],
) -> None:
    out, _ = built
    text = (out / "report.md").read_text()
    for name, slug in EXPERIMENTS.items():
        assert f"### Adaptation after each shift ({name}; beyond the paper)" in text
        assert f"]({slug}_adaptation.csv)" in text and f"]({slug}_recovery.png)" in text
        header = _md_rows(out / f"{slug}_adaptation.md")
        assert len(header) == len(load_experiment(_results(out) / name).conditions)


def _results(out: Path) -> Path:
    line = next(x for x in (out / "report.md").read_text().splitlines() if "Results folder" in x)
    return Path(line.split("`")[1])


@pytest.mark.parametrize("name", sorted(EXPERIMENTS))
def test_adaptation_numbers_equal_the_runs_summaries(
    built: tuple[Path, list[Path]], name: str
) -> None:
    out, _ = built
    rows = _csv_rows(out / f"{EXPERIMENTS[name]}_adaptation.csv")
    exp = load_experiment(_results(out) / name)
    assert len(rows) == len(exp.conditions) * len(SCALES)
    md = {r[0]: r for r in _md_rows(out / f"{EXPERIMENTS[name]}_adaptation.md")}
    for condition in exp.conditions:
        # summary.json is metrics.summarize of the run, written when the run was made
        summaries = [json.loads((r.path / "summary.json").read_text()) for r in condition.runs]
        for column, (key, scale) in enumerate(SCALES.items(), start=3):
            (row,) = [r for r in rows if r["metric"] == key and r["condition"] == condition.label]
            values = [s[key] * scale for s in summaries if s[key] is not None]
            if not values:  # the synthetic runs have 17 columns: no case share
                assert key == "post_shift_case_collision_share"
                assert row["mean"] == "" and row["n_seeds"] == "0"
                assert md[condition.label][column] == "—"
                continue
            assert float(row["mean"]) == pytest.approx(np.mean(values), abs=1e-12)
            assert float(row["std"]) == pytest.approx(np.std(values, ddof=1), abs=1e-12)
            digits = METRICS[key].digits
            std_digits = max(digits - 1, 1)
            expected = f"{np.mean(values):.{digits}f} ± {np.std(values, ddof=1):.{std_digits}f}"
            assert md[condition.label][column] == expected
        assert md[condition.label][1:3] == ["2", "1"]  # seeds, shifts (20 episodes, shift at 10)


def test_the_recovery_figure_is_drawn_for_every_experiment(built: tuple[Path, list[Path]]) -> None:
    out, paths = built
    for slug in EXPERIMENTS.values():
        assert out / f"{slug}_recovery.png" in paths and out / f"{slug}_recovery.pdf" in paths
        with Image.open(out / f"{slug}_recovery.png") as image:
            assert image.format == "PNG" and image.size[0] > 900


# --------------------------------------------------------------------------------------------
# Hand-made runs: two seeds, two agents, three layouts of 12 episodes
# --------------------------------------------------------------------------------------------

# seed -> (agent, layout) -> successes of the layout's 12 episodes; a failure collides once,
# and agent 1's collisions come from a case's action.
ALL, NONE = [1] * 12, [0] * 12
LATE = [0, 0, 0] + [1] * 9  # windows of 10 hold 7, 8 successes: recovers at 11
HAND = {
    0: {(0, 1): LATE, (1, 1): NONE, (0, 2): ALL, (1, 2): ALL},  # recoveries 11, 12*, 10, 10
    1: {(0, 1): ALL, (1, 1): ALL, (0, 2): NONE, (1, 2): NONE},  # 10, 10, 12*, 12*
}


def hand_rows(seed: int) -> list[Row]:
    rows = []
    for episode in range(36):
        layout, t = divmod(episode, 12)
        for agent in (0, 1):
            success = 1 if layout == 0 else HAND[seed][(agent, layout)][t]
            rows.append(
                make_row(
                    episode,
                    agent,
                    success=success,
                    collisions=1 - success,
                    case_collisions=(1 - success) * agent,
                    layout=layout,
                )
            )
    return rows


def write_hand_run(experiment_dir: Path, config: TrainConfig, rows: list[Row]) -> None:
    run_dir = experiment_dir / config.run_id()
    atomic_write_json(
        run_dir / "config.json",
        {"run_id": config.run_id(), "config": config.to_dict(), "versions": {"python": "3"}},
    )
    episodes.write_episodes_csv(rows, run_dir / "episodes.csv")
    atomic_write_json(run_dir / "summary.json", metrics.summarize(rows))


def hand_config(seed: int) -> TrainConfig:
    return base_config(algo="d2cbrl", seed=seed, episodes=36, **{"env.shift_every": 12})


@pytest.fixture
def hand_results(tmp_path: Path) -> Path:
    for seed in HAND:
        write_hand_run(tmp_path / "hand", hand_config(seed), hand_rows(seed))
    return tmp_path


def test_recovery_per_shift_equals_the_hand_computed_curve(hand_results: Path) -> None:
    (condition,) = load_experiment(hand_results / "hand").conditions
    curve = figures.recovery_per_shift(condition)
    assert curve is not None
    assert curve.shift.tolist() == [1, 2]
    # shift 1: seed 0 (11 + 12) / 2 = 11.5, seed 1 10; shift 2: seed 0 10, seed 1 12
    assert curve.mean == pytest.approx([10.75, 11.0])
    assert curve.std == pytest.approx([1.5 / np.sqrt(2), 2 / np.sqrt(2)])
    assert curve.n.tolist() == [2, 2]


def test_the_adaptation_table_of_hand_made_runs(hand_results: Path) -> None:
    out = hand_results / "out"
    paths = build_report(hand_results / "hand", out)
    assert {p.name for p in paths} >= {
        "hand_adaptation.md",
        "hand_adaptation.csv",
        "hand_adaptation.tex",
        "hand_recovery.png",
        "hand_recovery.pdf",
    }
    ((label, seeds, shifts, recovery, zero_shot, auc, collisions, share),) = _md_rows(
        out / "hand_adaptation.md"
    )
    assert (label, seeds, shifts) == ("D²CBRL-DQN", "2", "2")
    assert recovery == "10.9 ± 0.2"  # per seed (11 + 12 + 10 + 10) / 4, (10 + 10 + 12 + 12) / 4
    assert zero_shot == "50.0 ± 0.0"  # seed 0: 0, 0, 1, 1; seed 1: 1, 1, 0, 0
    assert auc == "59.4 ± 13.3"  # seed 0: (9/12 + 0 + 1 + 1) / 4 = 68.75 %; seed 1: 50 %
    # first 10 episodes after each shift, per pair: seed 0: 0.3, 1, 0, 0; seed 1: 0, 0, 1, 1
    assert collisions == "0.412 ± 0.12"
    # from cases: seed 0: (0 + 1) / (0.3 + 1) = 76.9 %; seed 1: 1 / 2 = 50 %
    assert share == "63.5 ± 19.0"
    rows = {r["metric"]: r for r in _csv_rows(out / "hand_adaptation.csv")}
    assert float(rows["recovery_after_shift"]["mean"]) == pytest.approx(10.875)
    assert float(rows["post_shift_case_collision_share"]["mean"]) == pytest.approx(
        (100 / 1.3 + 50) / 2
    )
    tex = (out / "hand_adaptation.tex").read_text()
    assert "10.9 $\\pm$ 0.2" in tex and "\\toprule" in tex


def test_runs_without_a_shift_get_dashes_and_no_recovery_figure(tmp_path: Path) -> None:
    for seed in (0, 1):
        write_run(tmp_path / "short", base_config(algo="idqn", seed=seed, episodes=8))
    paths = build_report(tmp_path, tmp_path / "out")
    names = {p.name for p in paths}
    assert "short_adaptation.md" in names and "short_recovery.png" not in names
    ((_, seeds, shifts, *cells),) = _md_rows(tmp_path / "out" / "short_adaptation.md")
    assert (seeds, shifts) == ("0", "0") and cells == ["—"] * 5
    assert (
        "No recovery-per-shift figure: no run has a shift"
        in (tmp_path / "out" / "report.md").read_text()
    )


def test_the_stale_case_table_of_hand_made_runs(hand_results: Path) -> None:
    out = hand_results / "out"
    paths = build_report(hand_results / "hand", out, figures_too=False)
    assert out / "hand_stale_cases.md" in paths and out / "hand_stale_cases.tex" in paths
    ((label, seeds, *cells),) = _md_rows(out / "hand_stale_cases.md")
    assert (label, seeds) == ("D²CBRL-DQN", "2")
    # Each seed has one (agent 1, layout) pair that fails all 12 episodes, a case collision
    # each, among 4 pairs: 0.25 per agent-episode at every place 1-12; places 22+ do not exist.
    assert cells[-2:] == ["—", "—"]
    rows = _csv_rows(out / "hand_stale_cases.csv")
    assert [r["episodes_after_shift"] for r in rows] == ["1", "2–3", "4–6", "7–11", "12–21"]
    assert all(float(r["mean"]) == 0.25 and float(r["std"]) == 0.0 for r in rows)
    assert all(r["seeds"] == "2" for r in rows)


def test_learners_without_cases_get_no_stale_case_table(tmp_path: Path) -> None:
    for seed in (0, 1):
        write_hand_run(tmp_path / "plain", hand_config(seed).replace(algo="idqn"), hand_rows(seed))
    paths = build_report(tmp_path / "plain", tmp_path / "out", figures_too=False)
    assert not [p for p in paths if "stale_cases" in p.name]


def test_stale_reuse_and_stale_held_tables_follow_their_columns(tmp_path: Path) -> None:
    """After each shift of the hand runs, agent 0 acts on a stale case 3, 2, 1 times in the
    layout's first three episodes (then never) and holds 12 − t stale cases in episode t;
    agent 1 never. Per agent-episode: place 1 → 1.5 reuses; places 2–3 → (2 + 1) / 4 = 0.75;
    held: place 1 → 6, places 2–3 → (11 + 10) / 4 = 5.25. A run without the columns (the first
    schema) is left out; where none has them, there is no table."""
    for seed in HAND:
        rows = hand_rows(seed)
        for row in rows:
            t = row["episode"] % 12
            first = row["agent"] == 0 and row["layout"] >= 1
            row["n_case_stale"] = max(0, 3 - t) if first else 0
            row["stale_cases_held"] = 12 - t if first else 0
        write_hand_run(tmp_path / "hand", hand_config(seed), rows)
    old = [{k: v for k, v in r.items() if k in episodes.V1_COLUMNS} for r in hand_rows(0)]
    write_hand_run(tmp_path / "hand", hand_config(2), old)
    out = tmp_path / "out"
    build_report(tmp_path / "hand", out, figures_too=False)
    reuse = _csv_rows(out / "hand_stale_reuse.csv")
    held = _csv_rows(out / "hand_stale_held.csv")
    assert [float(r["mean"]) for r in reuse[:3]] == [1.5, 0.75, 0.0]
    assert [float(r["mean"]) for r in held[:2]] == [6.0, 5.25]
    assert {r["seeds"] for r in reuse + held} == {"2"}  # seed 2's run predates the columns
    write_hand_run(tmp_path / "old", hand_config(0), old)
    paths = build_report(tmp_path / "old", tmp_path / "out_old", figures_too=False)
    assert not [p for p in paths if "stale_reuse" in p.name or "stale_held" in p.name]
