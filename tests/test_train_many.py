"""Many runs in lockstep with one batched update (``train_many``): each run is byte-identical
to training it alone, whatever runs it shares its updates with, and resumes on its own."""

import json
from pathlib import Path

import pytest
import torch

import d2cbrl.lockstep as lockstep
import d2cbrl.training as training
from d2cbrl.lockstep import train_many
from d2cbrl.rl import BatchedDQN
from d2cbrl.runs import load_learner
from d2cbrl.training import train
from tiny_configs import tiny

RUN_FILES = ("episodes.csv", "summary.json", "config.json")


def _flat(prefix: str, value: object) -> dict[str, object]:
    if isinstance(value, dict):
        out: dict[str, object] = {}
        for k, v in value.items():
            out |= _flat(f"{prefix}.{k}", v)
        return out
    if isinstance(value, list | tuple):
        out = {}
        for i, v in enumerate(value):
            out |= _flat(f"{prefix}.{i}", v)
        return out
    return {prefix: value}


def _learner_state(run_dir: Path) -> dict[str, object]:
    """The final model's DQN state, flattened: online and target weights, Adam moments and
    step counts, replay, minibatch rng."""
    _, learner = load_learner(run_dir)
    return _flat("dqn", learner.dqn.state_dict())


def _assert_same_run(a: Path, b: Path, resumed_at: int | None = None) -> None:
    """Run folders ``a`` and ``b`` hold the same run, byte for byte. ``resumed_at``: ``a`` was
    resumed at that episode, so its ``config.json`` records one more segment (first episode
    0, then ``resumed_at``) and is otherwise ``b``'s."""
    for name in RUN_FILES:
        if name == "config.json" and resumed_at is not None:
            config_a, config_b = (
                json.loads((a / name).read_text()),
                json.loads((b / name).read_text()),
            )
            segments = config_a.pop("segments")
            assert [s["first_episode"] for s in segments] == [0, resumed_at]
            assert segments[1] == config_b.pop("segments")[0] | {"first_episode": resumed_at}
            assert config_a == config_b
            continue
        assert (a / name).read_bytes() == (b / name).read_bytes(), name
    sa, sb = _learner_state(a), _learner_state(b)
    assert sa.keys() == sb.keys()
    assert any(isinstance(v, torch.Tensor) for v in sa.values())
    for key, a_value in sa.items():
        b_value = sb[key]
        if isinstance(a_value, torch.Tensor):
            assert torch.equal(a_value, b_value), key  # type: ignore[arg-type]
        else:
            assert a_value == b_value, key


# Different algorithms, seeds, lengths, team sizes and learning rates; one with coordinates
# (its networks differ in shape, so it gets a pool of its own).
MIXED = [
    tiny("idqn", seed=1, episodes=5),
    tiny("dqn_sh_cbr", seed=2, episodes=7),
    tiny("d2cbrl", seed=3, episodes=6, **{"env.n_agents": 3, "dqn.lr": 3e-4}),
    tiny("d2cbrl", seed=4, episodes=4, **{"env.global_coords": True}),
    tiny("param_sharing", seed=5, episodes=4),  # one network for all agents: updates alone
    tiny("shared_replay", seed=6, episodes=5),
]


@pytest.fixture(scope="module")
def alone(tmp_path_factory) -> Path:
    """Every config of MIXED trained on its own."""
    out = tmp_path_factory.mktemp("alone")
    for config in MIXED:
        train(config, out_dir=out)
    return out


@pytest.mark.parametrize(
    ("configs", "concurrent"),
    [(MIXED[2:3], None), (MIXED[:3], None), (MIXED, 2)],
    ids=["K=1", "K=3", "6 runs, 2 at a time"],
)
def test_each_run_is_byte_identical_to_running_it_alone(
    tmp_path: Path, alone: Path, configs, concurrent
) -> None:
    results = train_many(configs, out_dir=tmp_path, concurrent=concurrent)
    assert [r.run_id for r in results] == [c.run_id() for c in configs]
    for config, result in zip(configs, results, strict=True):
        assert result.summary == train(config, out_dir=alone).summary  # stored, not rerun
        _assert_same_run(tmp_path / config.run_id(), alone / config.run_id())


def test_updates_really_are_pooled(monkeypatch, tmp_path: Path) -> None:
    """Three runs of one shape: one pool of all their agents, no update of a run's own."""
    sizes: list[int] = []
    real_init = lockstep.DQNPool.__init__

    def recording_init(self, dqns):
        real_init(self, dqns)
        sizes.append(self.n_agents)

    monkeypatch.setattr(lockstep.DQNPool, "__init__", recording_init)
    monkeypatch.setattr(
        BatchedDQN, "update", lambda self: pytest.fail("a run updated alone inside train_many")
    )
    train_many(MIXED[:3], out_dir=tmp_path)
    assert sizes[0] == 2 + 2 + 3  # all agents of the three runs in one computation
    assert sizes == sorted(sizes, reverse=True)  # the pool shrinks as runs finish


def test_a_failing_run_is_reported_and_the_others_finish(
    monkeypatch, tmp_path: Path, alone: Path
) -> None:
    real = training.Episode
    bad = MIXED[1]

    def fails_for_one_run(env, learner, episode, **kwargs):
        if learner.config == bad and episode == 3:
            raise RuntimeError("boom")
        return real(env, learner, episode, **kwargs)

    monkeypatch.setattr(training, "Episode", fails_for_one_run)
    errors: list[tuple[int, str]] = []
    results = train_many(
        MIXED[:3], out_dir=tmp_path, on_error=lambda i, e: errors.append((i, str(e)))
    )
    assert errors == [(1, "boom")] and results[1] is None
    for config in (MIXED[0], MIXED[2]):
        _assert_same_run(tmp_path / config.run_id(), alone / config.run_id())
    with pytest.raises(RuntimeError, match="boom"):  # without on_error: the error stops all
        train_many(MIXED[:3], out_dir=tmp_path / "raise")


def test_interrupted_runs_resume_each_from_its_checkpoint(
    monkeypatch, tmp_path: Path, alone: Path
) -> None:
    real = training.Episode
    configs = MIXED[:3]

    def interrupted(env, learner, episode, **kwargs):
        if learner.config == configs[2] and episode == 5:
            raise KeyboardInterrupt  # the whole process stops, every run mid-way
        return real(env, learner, episode, **kwargs)

    monkeypatch.setattr(training, "Episode", interrupted)
    with pytest.raises(KeyboardInterrupt):
        train_many(configs, out_dir=tmp_path, checkpoint_every=2)
    assert (tmp_path / configs[1].run_id() / "checkpoint.pt").exists()
    assert (tmp_path / configs[0].run_id() / "summary.json").exists()  # 5 episodes: done
    monkeypatch.setattr(training, "Episode", real)
    train_many(configs, out_dir=tmp_path, checkpoint_every=2, resume=True)
    # run 0 had finished; runs 1 and 2 resume from their checkpoints after episode 4
    for config, resumed_at in zip(configs, (None, 4, 4), strict=True):
        _assert_same_run(tmp_path / config.run_id(), alone / config.run_id(), resumed_at)
        assert not (tmp_path / config.run_id() / "checkpoint.pt").exists()


def test_bad_arguments_are_named() -> None:
    with pytest.raises(ValueError, match="must differ"):
        train_many([tiny(), tiny()])
    with pytest.raises(ValueError, match="concurrent"):
        train_many([tiny()], concurrent=0)
    with pytest.raises(ValueError, match=r"configs\[1\]"):
        train_many([tiny(), {"algo": "idqn"}])  # type: ignore[list-item]
    with pytest.raises(ValueError, match="resume"):
        train_many([tiny()], resume=True)
