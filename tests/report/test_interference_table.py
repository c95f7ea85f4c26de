"""The interference table: its cells are the per-run interference metrics, aggregated over seeds,
for the case learners whose runs have the columns (docs/design.md#interference)."""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np
import pytest

from d2cbrl import episodes, metrics
from d2cbrl.config import TrainConfig
from d2cbrl.io import atomic_write_json
from d2cbrl.report import build_report
from episode_rows import Row, make_row
from report.synthetic_results import base_config
from test_interference import hand_rows


def quiet_rows() -> list[Row]:
    """Every agent reuses a case and succeeds, without interference."""
    return [make_row(e, a, layout=e // 2, cases_reused=1) for e in range(4) for a in range(2)]


def write(folder: Path, config: TrainConfig, rows: list[Row]) -> None:
    run_dir = folder / config.run_id()
    atomic_write_json(
        run_dir / "config.json",
        {"run_id": config.run_id(), "config": config.to_dict(), "versions": {"python": "3"}},
    )
    episodes.write_episodes_csv(rows, run_dir / "episodes.csv")
    atomic_write_json(run_dir / "summary.json", metrics.summarize(rows))


def config(algo: str, seed: int) -> TrainConfig:
    return base_config(algo=algo, seed=seed, episodes=4, **{"env.shift_every": 2})


def md_rows(path: Path) -> list[list[str]]:
    lines = [line for line in path.read_text().splitlines() if line.startswith("|")]
    return [[cell.strip() for cell in line.strip("|").split("|")] for line in lines[2:]]


def test_the_interference_table_of_hand_made_runs(tmp_path: Path) -> None:
    folder = tmp_path / "hand"
    write(folder, config("dqn_sh_cbr", 0), hand_rows())
    write(folder, config("dqn_sh_cbr", 1), quiet_rows())
    write(folder, config("idqn", 0), quiet_rows())  # no cases: not shown
    old = [{c: r[c] for c in episodes.SCHEMAS[3]} for r in quiet_rows()]
    write(folder, config("d2cbrl", 0), old)  # written before the columns: left out
    paths = build_report(folder, tmp_path / "out", figures_too=False)
    assert tmp_path / "out" / "hand_interference.md" in paths
    ((label, seeds, *cells),) = md_rows(tmp_path / "out" / "hand_interference.md")
    assert (label, seeds) == ("DQN_Sh(CBR)", "2")
    # Seed 0 (hand_rows): 87.5 % reused, 50 % with interference; seed 1: 100 %, 0 %.
    assert cells[:2] == ["93.8 ± 8.8", "25.0 ± 35.4"]
    # Success with interference: seed 0's 50 % (seed 1 has none); without: 100 % in both.
    # After a success: with, seed 0's 100 %; without, seed 0's 0 % and seed 1's 100 %.
    assert cells[5:7] == ["50.0 / 100.0", "100.0 / 50.0"]
    trend = metrics.rank_trend([0.5, 0.5, 0.0, 0.0], [0.5, 0.25, 0.0, 0.0])
    assert cells[7] == f"{trend.rho:.2f} (n = 4, p = {trend.p_increasing:.3f})"
    text = (tmp_path / "out" / "hand_interference.csv").read_text()
    data = {r["measure"]: r for r in csv.DictReader(io.StringIO(text))}
    assert float(data["opposed"]["mean"]) == pytest.approx(np.mean([2 / 8, 0.0]))
    assert float(data["decayed"]["mean"]) == pytest.approx(np.mean([3 / 8, 0.0]))
    assert float(data["trust_removed"]["mean"]) == pytest.approx(0.3 / 16)
    assert float(data["rho_layout"]["mean"]) == pytest.approx(trend.rho)


def test_no_interference_table_without_the_columns(tmp_path: Path) -> None:
    old = [{c: r[c] for c in episodes.SCHEMAS[3]} for r in quiet_rows()]
    write(tmp_path / "old", config("dqn_sh_cbr", 0), old)
    paths = build_report(tmp_path / "old", tmp_path / "out", figures_too=False)
    assert not [p for p in paths if "interference" in p.name]
