"""The config's ``device`` where the parts meet: the CLI flag, train(), the run folder and
loading a run's policy. CUDA tests are skipped without a GPU (this project's CI has none)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch

from d2cbrl.cli import _build_parser, config_from_args, main
from d2cbrl.io import atomic_write_json
from d2cbrl.learners import make_learner
from d2cbrl.runs import load_learner, run_streams
from d2cbrl.training import train
from tiny_configs import tiny

needs_cuda = pytest.mark.skipif(
    not torch.cuda.is_available(), reason="needs a CUDA GPU (torch.cuda.is_available() is False)"
)
without_cuda = pytest.mark.skipif(
    torch.cuda.is_available(), reason="checks the error on a machine without CUDA"
)


def _config_from(flags: list[str]):
    return config_from_args(_build_parser().parse_args(["train", *flags]))


def test_device_flag_reaches_the_learner() -> None:
    assert _config_from([]).device == "cpu"
    assert _config_from(["--device", "cpu"]).run_id() == _config_from([]).run_id()
    auto = _config_from(["--device", "auto"])  # resolved before the config is built
    assert auto.device == ("cuda" if torch.cuda.is_available() else "cpu")
    learner = make_learner(tiny(device=auto.device), run_streams(0)[1])
    assert learner.dqn.device.type == auto.device
    assert learner.dqn.online.fc1_weight.device.type == auto.device


@without_cuda
def test_cuda_without_a_gpu_fails_before_anything_runs(tmp_path: Path, capsys) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(["train", "--device", "cuda", "--episodes", "1", "--out", str(tmp_path)])
    assert exit_info.value.code == 2
    assert "device is 'cuda', but torch sees no GPU" in capsys.readouterr().err
    with pytest.raises(ValueError, match=r"^device is 'cuda'"):  # the Python API: same check
        train(tiny(device="cuda"), out_dir=tmp_path)
    assert not any(tmp_path.iterdir())  # nothing ran, nothing was written


def test_a_cuda_runs_policy_loads_on_the_cpu(tmp_path: Path) -> None:
    """load_learner builds the policy on the CPU whatever device trained it. Without a GPU the
    run is made on the CPU and its config.json then says cuda (model.pt is CPU tensors on every
    device, which the cuda test below checks)."""
    config = tiny(episodes=2)
    result = train(config, out_dir=tmp_path)
    assert result.run_dir is not None
    stored = json.loads((result.run_dir / "config.json").read_text())
    assert stored["config"]["device"] == "cpu"  # recorded in config.json
    stored["config"]["device"] = "cuda"
    atomic_write_json(result.run_dir / "config.json", stored)
    loaded_config, learner = load_learner(result.run_dir)
    assert loaded_config.device == "cuda"  # the run's own config, as stored
    assert learner.dqn.device.type == "cpu"


@needs_cuda
def test_train_on_cuda_records_the_device_and_saves_cpu_tensors(tmp_path: Path) -> None:
    cuda = train(tiny("d2cbrl", device="cuda"), out_dir=tmp_path)
    cpu = train(tiny("d2cbrl"), out_dir=tmp_path)
    assert cuda.run_dir is not None and cuda.run_id != cpu.run_id  # two results, two folders
    assert json.loads((cuda.run_dir / "config.json").read_text())["config"]["device"] == "cuda"
    assert len(cuda.episodes) == len(cpu.episodes)
    model = torch.load(cuda.run_dir / "model.pt", weights_only=True)  # tensors as saved
    dqn_state = model["learner"]["dqn"]
    saved = [*dqn_state["online"].values(), *dqn_state["target"].values()]
    saved += [v for s in dqn_state["optimizer"]["state"].values() for v in s.values()]
    assert all(tensor.device.type == "cpu" for tensor in saved)  # loads on any machine
    _, learner = load_learner(cuda.run_dir)
    assert learner.dqn.device.type == "cpu"
