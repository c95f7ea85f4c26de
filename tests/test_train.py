"""Algorithm 1 end to end: run folder, determinism, resume, the three learners' wiring."""

import csv
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch

from d2cbrl import TrainConfig, train
from d2cbrl.config import ALGORITHMS
from d2cbrl.episodes import EPISODE_COLUMNS
from d2cbrl.runs import load_learner, load_result, run_streams
from tiny_configs import tiny


@pytest.fixture
def tiny_config() -> TrainConfig:
    """The tiny D²CBRL-DQN run."""
    return tiny()


def _weights(run_dir: Path) -> dict[str, torch.Tensor]:
    _, learner = load_learner(run_dir)
    return {k: v.clone() for k, v in learner.dqn.online.state_dict().items()}


def test_run_folder_layout_and_columns(tmp_path: Path, tiny_config) -> None:
    result = train(tiny_config, out_dir=tmp_path)
    run_dir = tmp_path / tiny_config.run_id()
    assert result.run_dir == run_dir
    assert {p.name for p in run_dir.iterdir()} == {
        "config.json",
        "episodes.csv",
        "summary.json",
        "model.pt",
    }
    with open(run_dir / "episodes.csv") as handle:
        rows = list(csv.reader(handle))
    assert tuple(rows[0]) == EPISODE_COLUMNS
    assert len(rows) - 1 == tiny_config.episodes * tiny_config.env.n_agents
    conflicts = EPISODE_COLUMNS.index("conflicts")
    assert {row[conflicts] for row in rows[1:]} == {"0"}  # ShiftGrid's agents never block
    stored = json.loads((run_dir / "config.json").read_text())
    assert TrainConfig.from_dict(stored["config"]) == tiny_config
    assert "torch" in stored["versions"]
    assert stored["git_commit"] is None or len(stored["git_commit"].removesuffix("+dirty")) == 40
    # the CPU facts float results depend on (an AVX-512 machine rounds unlike an AVX2 one)
    assert stored["machine"]["torch_cpu_capability"] == torch.backends.cpu.get_cpu_capability()
    assert isinstance(stored["machine"]["cpu"], str) and stored["machine"]["cpu"]
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary == result.summary
    assert summary["n_episodes"] == tiny_config.episodes


def test_same_seed_is_bit_identical_and_other_seed_differs(tmp_path: Path) -> None:
    config = tiny(episodes=5)
    a = train(config, out_dir=tmp_path / "a")
    b = train(config, out_dir=tmp_path / "b")
    run = config.run_id()
    assert (tmp_path / "a" / run / "episodes.csv").read_bytes() == (
        tmp_path / "b" / run / "episodes.csv"
    ).read_bytes()
    assert a.summary == b.summary
    wa, wb = _weights(tmp_path / "a" / run), _weights(tmp_path / "b" / run)
    assert all(torch.equal(wa[k], wb[k]) for k in wa)
    other = train(config.replace(seed=4))
    assert other.episodes != a.episodes


def test_layouts_are_paired_across_algorithms() -> None:
    """Every algorithm run with one seed meets the same layouts (same shortest paths)."""
    paths = {
        algo: [(r["episode"], r["layout"], r["shortest_path"]) for r in train(tiny(algo)).episodes]
        for algo in ALGORITHMS
    }
    assert all(paths[algo] == paths["idqn"] for algo in ALGORITHMS)
    assert run_streams(3)[0] == run_streams(3)[0] != run_streams(4)[0]


def test_finished_run_is_not_redone(tmp_path: Path, tiny_config) -> None:
    first = train(tiny_config, out_dir=tmp_path)
    summary = tmp_path / tiny_config.run_id() / "summary.json"
    stamp = summary.stat().st_mtime_ns
    again = train(tiny_config, out_dir=tmp_path)
    assert summary.stat().st_mtime_ns == stamp
    assert again.episodes == first.episodes
    assert load_result(first.run_dir).summary == first.summary


def test_idqn_never_uses_cases_or_messages() -> None:
    rows = train(tiny("idqn")).episodes
    assert all(r["n_case"] == 0 and r["case_base_size"] == 0 for r in rows)
    assert all(r["messages_sent"] == 0 == r["messages_received"] for r in rows)
    assert all(r["n_random"] + r["n_dqn"] == r["length"] for r in rows)
    assert all(r["epsilon_case"] == 0.0 for r in rows)  # IDQN has no ε1
    assert rows[-1]["epsilon_dqn"] < rows[0]["epsilon_dqn"] == 0.9  # ε2 decays per episode


def test_branch_counts_add_up() -> None:
    for algo in ("dqn_sh_cbr", "d2cbrl"):
        for r in train(tiny(algo)).episodes:
            assert r["n_random"] + r["n_case"] + r["n_dqn"] == r["length"]


def _learning_config(algo: str, **changes: object) -> TrainConfig:
    """Enough episodes that agents succeed and cases accumulate."""
    return tiny(algo, episodes=25, **{"env.shift_every": 100, "env.max_steps": 60, **changes})


def test_d2cbrl_broadcasts_once_per_success_and_others_receive() -> None:
    rows = train(_learning_config("d2cbrl")).episodes
    assert sum(r["success"] for r in rows) > 0
    by_episode: dict[int, list[dict]] = {}
    for r in rows:
        by_episode.setdefault(r["episode"], []).append(r)
        assert r["messages_sent"] == r["success"]  # once, when the objective is reached
    received = 0
    for episode_rows in by_episode.values():
        a, b = episode_rows
        received += a["messages_received"] + b["messages_received"]
        # Eq. 9: the message arrives at the next step — only if the receiver's episode goes on.
        assert a["messages_received"] <= b["messages_sent"]
        assert b["messages_received"] <= a["messages_sent"]
    assert received > 0


def test_no_sharing_sends_nothing() -> None:
    rows = train(_learning_config("d2cbrl", sharing=False)).episodes
    assert sum(r["success"] for r in rows) > 0
    assert all(r["messages_sent"] == 0 == r["messages_received"] for r in rows)


def test_dqn_sh_cbr_agents_share_one_case_base() -> None:
    rows = train(_learning_config("dqn_sh_cbr")).episodes
    sizes: dict[int, set[int]] = {}
    for r in rows:
        sizes.setdefault(r["episode"], set()).add(r["case_base_size"])
    assert all(len(s) == 1 for s in sizes.values())
    assert max(max(s) for s in sizes.values()) > 0


def test_d2cbrl_case_bases_are_per_agent(tmp_path: Path) -> None:
    """Without sharing an agent's base holds only its own cases; with sharing, others' too."""
    sources = {}
    for sharing in (False, True):
        result = train(_learning_config("d2cbrl", sharing=sharing), out_dir=tmp_path)
        _, learner = load_learner(result.run_dir)
        bases = learner.memory.case_bases
        assert len(bases) == 2 and bases[0] is not bases[1]
        sources[sharing] = [{c.source for c in cb.cases()} for cb in bases]
    assert all(s <= {i} for i, s in enumerate(sources[False]))
    assert any(s - {i} for i, s in enumerate(sources[True]))


class _Killed(Exception):
    pass


def _cut_at_episode_5(config: TrainConfig, out: Path, monkeypatch) -> Path:
    """Train ``config`` into ``out`` with a checkpoint every 2 episodes until episode 5 dies
    (as a kill would); the run folder, left with its checkpoint and without summary.json."""
    import d2cbrl.training as train_module

    real = train_module.Episode

    def dies_at_episode_5(env, learner, episode, **kwargs):
        if episode == 5:
            raise _Killed
        return real(env, learner, episode, **kwargs)

    monkeypatch.setattr(train_module, "Episode", dies_at_episode_5)
    with pytest.raises(_Killed):
        train(config, out_dir=out, checkpoint_every=2)
    return out / config.run_id()


@pytest.mark.parametrize(
    "config",
    [
        tiny(episodes=7),
        tiny("shared_replay", episodes=7),
        tiny("param_sharing", episodes=7, agent_id=True),
        tiny(episodes=7, **{"dqn.train_frequency": 3}),
        tiny(episodes=7, **{"cbr.max_cases": 3}),
    ],
    ids=["d2cbrl", "shared_replay", "param_sharing", "train_frequency", "bounded_memory"],
)
def test_resume_in_process_matches_uninterrupted(
    tmp_path: Path, monkeypatch, config: TrainConfig
) -> None:

    full = train(config, out_dir=tmp_path / "full")
    run_dir = _cut_at_episode_5(config, tmp_path / "cut", monkeypatch)
    assert (run_dir / "checkpoint.pt").exists() and not (run_dir / "summary.json").exists()
    monkeypatch.undo()
    resumed = train(config, out_dir=tmp_path / "cut", checkpoint_every=2, resume=True)
    assert resumed.episodes == full.episodes and resumed.summary == full.summary
    for name in ("episodes.csv", "summary.json"):
        assert (run_dir / name).read_bytes() == (full.run_dir / name).read_bytes()
    assert not (run_dir / "checkpoint.pt").exists()
    a, b = _weights(run_dir), _weights(full.run_dir)
    assert all(torch.equal(a[k], b[k]) for k in a)


def test_a_run_resumed_from_an_older_checkpoint_keeps_the_columns_it_began_with(
    tmp_path: Path, monkeypatch
) -> None:
    """A checkpoint of format 2 (rows in the 19 columns before ``conflicts``) resumes under
    today's code: the run's table keeps those 19 columns, with the uninterrupted run's values."""
    from d2cbrl.checkpoint import load_checkpoint, save_checkpoint
    from d2cbrl.episodes import SCHEMAS, project_rows, write_episodes_csv

    config = tiny(algo="d2cbrl", episodes=8)
    full = train(config, out_dir=tmp_path / "full")
    run_dir = _cut_at_episode_5(config, tmp_path / "cut", monkeypatch)
    state = load_checkpoint(run_dir / "checkpoint.pt")
    old = SCHEMAS[1]
    columns = state.pop("columns")
    rows = project_rows([dict(zip(columns, r, strict=True)) for r in state["rows"]], old)
    state.update(format=2, rows=[[r[c] for c in old] for r in rows])
    save_checkpoint(run_dir / "checkpoint.pt", state)
    write_episodes_csv(project_rows(full.episodes[: 5 * 2], old), run_dir / "episodes.csv")
    monkeypatch.undo()
    resumed = train(config, out_dir=tmp_path / "cut", checkpoint_every=2, resume=True)
    assert resumed.episodes == project_rows(full.episodes, old)
    assert (run_dir / "episodes.csv").read_text().split("\n")[0] == ",".join(old)
    assert resumed.summary == full.summary


def _cli(out: Path, *extra: str) -> list[str]:
    return [
        sys.executable,
        "-m",
        "d2cbrl.cli",
        "train",
        "--algo",
        "d2cbrl",
        "--grid",
        "8",
        "--view",
        "5",
        "--obstacles",
        "4",
        "--shift-every",
        "5",
        "--max-steps",
        "60",
        "--episodes",
        "40",
        "--seed",
        "5",
        "--batch-size",
        "8",
        "--replay-capacity",
        "2000",
        "--learning-starts",
        "16",
        "--target-update-every",
        "20",
        "--out",
        str(out),
        "--no-progress",
        *extra,
    ]


def test_sigkill_and_resume_is_byte_identical(tmp_path: Path) -> None:
    subprocess.run(_cli(tmp_path / "ref"), check=True, capture_output=True)
    killed = tmp_path / "killed"
    proc = subprocess.Popen(
        _cli(killed, "--checkpoint-every", "3"),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 120
    checkpoints = []
    while time.monotonic() < deadline and proc.poll() is None:
        checkpoints = list(killed.glob("*/checkpoint.pt"))
        if checkpoints:
            time.sleep(0.3)  # land somewhere in the middle of the next episodes
            break
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert checkpoints, "the run finished before a checkpoint was seen; make it longer"
    run_dir = checkpoints[0].parent
    assert not (run_dir / "summary.json").exists()
    subprocess.run(
        _cli(killed, "--checkpoint-every", "3", "--resume"), check=True, capture_output=True
    )
    ref_dir = tmp_path / "ref" / run_dir.name
    for name in ("episodes.csv", "summary.json"):
        assert (run_dir / name).read_bytes() == (ref_dir / name).read_bytes(), name
    a, b = _weights(run_dir), _weights(ref_dir)
    assert all(torch.equal(a[k], b[k]) for k in a)


def test_bad_train_arguments() -> None:
    with pytest.raises(ValueError, match="config"):
        train({"algo": "d2cbrl"})  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="checkpoint_every"):
        train(tiny(), checkpoint_every=2)
    with pytest.raises(ValueError, match="checkpoint_every"):
        train(tiny(), out_dir=".", checkpoint_every=0)
    with pytest.raises(ValueError, match="resume"):
        train(tiny(), resume=True)


def test_corrupt_checkpoint_is_a_clear_error(tmp_path: Path) -> None:
    config = tiny()
    run_dir = tmp_path / config.run_id()
    run_dir.mkdir(parents=True)
    (run_dir / "checkpoint.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(ValueError, match="checkpoint"):
        train(config, out_dir=tmp_path, resume=True)


def test_np_arrays_survive_checkpoint_roundtrip(tmp_path: Path) -> None:
    from d2cbrl.checkpoint import load_checkpoint, save_checkpoint

    state = {
        "a": np.arange(6, dtype=np.uint8).reshape(2, 3),
        "b": [1, 2.5, "x", None],
        "c": {"t": torch.ones(2)},
        "rng": np.random.default_rng(0).bit_generator.state,
    }
    save_checkpoint(tmp_path / "x.pt", state)
    back = load_checkpoint(tmp_path / "x.pt")
    assert back["a"].dtype == np.uint8 and np.array_equal(back["a"], state["a"])
    assert back["b"] == state["b"] and back["rng"] == state["rng"]
    assert torch.equal(back["c"]["t"], torch.ones(2))
