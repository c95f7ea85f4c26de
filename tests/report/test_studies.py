"""Report sections of the studies beyond the paper, on synthetic results: exp-comm and
exp-memory."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from d2cbrl.report import build_report, page
from d2cbrl.report.conditions import load_experiment
from d2cbrl.report.measures import METRICS
from d2cbrl.report.stats import aggregate
from d2cbrl.report.studies import comm_fault, fault_figure, memory_figure
from report.synthetic_results import SEEDS, base_config, write_run, write_sweep

FAULTS = [{"channel.drop_prob": 1.0}, {"channel.range_limit": 4.0}, {"channel.case_budget": 3}]


@pytest.fixture(scope="module")
def studies_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("studies")
    comm = [base_config(algo="d2cbrl", seed=s, **f) for f in [{}, *FAULTS] for s in SEEDS]
    comm += [base_config(algo="d2cbrl", sharing=False, seed=s) for s in SEEDS]
    comm += [base_config(algo="dqn_sh_cbr", seed=s) for s in SEEDS]
    comm += [
        base_config(algo="shared_replay", seed=s, **f)
        for f in [{}, FAULTS[0], FAULTS[2]]
        for s in SEEDS
    ]
    comm += [base_config(algo="idqn", seed=s) for s in SEEDS]
    for i, config in enumerate(comm):
        write_run(root / "exp-comm", config, quality=0.3 + 0.05 * (i // 2), team=True)
    write_sweep(root / "exp-comm", "exp-comm", comm)
    memory = [
        base_config(algo=a, seed=s, **{"cbr.max_cases": k, "cbr.delta_zero": d})
        for a in ("dqn_sh_cbr", "d2cbrl")
        for k, d in ((None, 0.1), (20, 0.1), (None, 0.3))
        for s in SEEDS
    ]
    for config in memory:
        write_run(root / "exp-memory", config, team=True)
    write_sweep(root / "exp-memory", "exp-memory", memory)
    return root


def test_comm_fault_reads_the_fault_from_the_config(studies_dir: Path) -> None:
    e = load_experiment(studies_dir / "exp-comm")
    found = sorted(
        ((c.algo, *f) for c in e.conditions if (f := comm_fault(c)) is not None),
        key=str,
    )
    assert found == sorted(
        [("d2cbrl", "perfect", None), ("d2cbrl", "drop_prob", 1.0),
         ("d2cbrl", "range_limit", 4.0), ("d2cbrl", "case_budget", 3),
         ("shared_replay", "perfect", None), ("shared_replay", "drop_prob", 1.0),
         ("shared_replay", "case_budget", 3)],
        key=str,
    )  # fmt: skip
    refs = [c for c in e.conditions if comm_fault(c) is None]
    assert {(c.algo, c.sharing) for c in refs} == {
        ("d2cbrl", False),
        ("dqn_sh_cbr", True),
        ("idqn", True),
    }


def test_fault_figure_plots_each_fault_against_the_references(studies_dir: Path) -> None:
    e = load_experiment(studies_dir / "exp-comm")
    fig = fault_figure(e, "faults")
    axes = fig.axes
    assert len(axes) == 4 * 4  # success, reward, recovery, KiB sent × drop, delay, range, budget
    drop = axes[0]  # success against the drop probability: 0, 1
    assert [t.get_text() for t in drop.get_xticklabels()] == ["0", "1"]
    assert [t.get_text() for t in axes[1].get_xticklabels()] == ["0"]  # no delay run here
    assert [t.get_text() for t in axes[2].get_xticklabels()] == ["4", "∞"]  # unlimited last
    references = [line for line in drop.get_lines() if line.get_linestyle() == "--"]
    no_sharing = next(c for c in e.conditions if not c.sharing)
    expected = aggregate(no_sharing, "success_rate")
    assert expected is not None
    assert len(references) == 3  # no sharing, IDQN, DQN_Sh(CBR)
    assert any(np.allclose(r.get_ydata(), expected.mean) for r in references)
    # one line per sharing learner, each through its own levels
    learners = [line for line in drop.get_lines() if line.get_marker() == "o"]
    assert [len(line.get_xdata()) for line in learners] == [2, 2]  # D²CBRL-DQN, shared replay
    by_range = [line for line in axes[2].get_lines() if line.get_marker() == "o"]
    assert [list(line.get_xdata()) for line in by_range] == [[0, 1], [1]]  # shared: ∞ only
    shared = next(c for c in e.conditions if comm_fault(c) == ("perfect", None)
                  and c.algo == "shared_replay")  # fmt: skip
    assert np.allclose(by_range[1].get_ydata(), np.mean([
        METRICS["success_rate"].per_run(run) for run in shared.runs
    ]))  # fmt: skip


def test_sent_bytes_bound_and_stored_bytes_on_a_run(studies_dir: Path) -> None:
    e = load_experiment(studies_dir / "exp-comm")
    budget = next(
        c for c in e.conditions if comm_fault(c) == ("case_budget", 3) and c.algo == "d2cbrl"
    )
    run = budget.runs[0]
    table = run.table
    case_kib = (4 * 9 * 9 + 40) / 1024  # the default 9×9 view, no coordinates
    expected = (table["messages_sent"] * np.minimum(table["length"], 3)).sum() * case_kib / 20
    assert METRICS["sent_kib_bound"].per_run(run) == pytest.approx(expected)
    assert expected > 0
    stored = METRICS["stored_kib"].per_run(run)
    assert stored == pytest.approx(run.value("stored_cases") * case_kib)
    # shared replay sends transitions: two views and five 8-byte fields each
    transitions = next(
        c for c in e.conditions if comm_fault(c) == ("case_budget", 3) and c.algo != "d2cbrl"
    ).runs[0]
    table = transitions.table
    transition_kib = (2 * 4 * 9 * 9 + 40) / 1024
    expected = (table["messages_sent"] * np.minimum(table["length"], 3)).sum() * transition_kib
    assert METRICS["sent_kib_bound"].per_run(transitions) == pytest.approx(expected / 20)


def test_memory_table_and_figure(studies_dir: Path) -> None:
    e = load_experiment(studies_dir / "exp-memory")
    table = page.table(e, "exp_memory_table")
    assert table is not None
    assert {row[0] for row in table.rows} >= {"Stored KiB (per agent)", "Success Rate (%)"}
    fig = memory_figure(e, "memory")
    lines = [line for line in fig.axes[0].get_lines() if line.get_marker() == "o"]
    assert len(lines) == 2 and all(len(line.get_xdata()) == 2 for line in lines)  # K = ∞, 20
    # Beside the caps, a dashed line per learner through the decay rules (δ⁰ = 0.1, 0.3,
    # unbounded): the unbounded default run is a point of both lines.
    decay = [line for line in fig.axes[0].get_lines() if line.get_marker() == "s"]
    assert len(decay) == 2 and all(line.get_linestyle() == "--" for line in decay)
    for caps, rule in zip(lines, decay, strict=True):
        assert len(rule.get_xdata()) == 2 and rule.get_xdata()[0] == caps.get_xdata()[0]
    texts = sorted(t.get_text() for t in fig.axes[0].texts)
    assert texts == sorted(["K=∞", "K=20", "δ⁰=0.1", "δ⁰=0.3"] * 2)
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert legend == ["DQN_Sh(CBR)", "D²CBRL-DQN", "DQN_Sh(CBR), decay δ⁰", "D²CBRL-DQN, decay δ⁰"]


def test_build_report_writes_the_study_sections(studies_dir: Path, tmp_path: Path) -> None:
    written = {p.name for p in build_report(studies_dir, tmp_path)}
    assert {"exp_comm_table.md", "exp_comm_faults.png", "exp_memory_table.md"} <= written
    assert "exp_memory_memory.png" in written
    report = (tmp_path / "report.md").read_text()
    assert "## Unreliable radios (`exp-comm`)" in report
    assert "## Bounded memories (`exp-memory`)" in report


def test_the_readme_block_of_exp_comm_adds_the_bytes_sent(studies_dir: Path) -> None:
    from d2cbrl.report import readme

    e = load_experiment(studies_dir / "exp-comm")
    found = readme.blocks([e])
    assert list(found) == ["exp-comm-smoke"]
    lines = found["exp-comm-smoke"].splitlines()
    assert "Sent KiB / episode (≤)" in lines[0] and "Success Rate (%)" in lines[0]
    assert len(lines) == 2 + len(e.conditions)


def test_the_fault_figure_shows_the_kib_sent_along_each_fault(studies_dir: Path) -> None:
    e = load_experiment(studies_dir / "exp-comm")
    budget_column = fault_figure(e, "faults").axes[3 * 4 + 3]  # last row, case budget
    d2 = next(line for line in budget_column.get_lines() if line.get_marker() == "o")
    by_fault = {comm_fault(c): c for c in e.conditions if c.algo == "d2cbrl"}
    sent = [
        np.mean([METRICS["sent_kib_bound"].per_run(run) for run in by_fault[fault].runs])
        for fault in (("case_budget", 3), ("perfect", None))  # budget 3 first, unlimited last
    ]
    assert np.allclose(d2.get_ydata(), sent)
    assert sent[0] < sent[1]  # a budget of 3 cases sends less
