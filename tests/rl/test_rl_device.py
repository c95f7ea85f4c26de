"""BatchedDQN on a torch device: what lives there, the CPU boundary, and cuda against cpu.

The CUDA tests need a GPU and are skipped without one (this project's CI has none).
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from d2cbrl.rl import BatchedDQN
from d2cbrl.rl.device import resolve_device

from .conftest import MakeDQN, MakeStep

needs_cuda = pytest.mark.skipif(
    not torch.cuda.is_available(), reason="needs a CUDA GPU (torch.cuda.is_available() is False)"
)
without_cuda = pytest.mark.skipif(
    torch.cuda.is_available(), reason="checks the error on a machine without CUDA"
)


def _device_tensors(dqn: BatchedDQN) -> dict[str, torch.Tensor]:
    """Every tensor the update and the greedy forward work on, by name."""
    tensors = {f"online.{k}": v for k, v in dqn.online.state_dict().items()}
    tensors |= {f"target.{k}": v for k, v in dqn.target.state_dict().items()}
    for i, state in dqn.optimizer.state.items():
        tensors |= {f"adam.{i}.{k}": v for k, v in state.items() if isinstance(v, torch.Tensor)}
    for name, im2col in (("online_pass", dqn._online_pass), ("target_pass", dqn._target_pass)):
        for attr, value in vars(im2col).items():
            if isinstance(value, torch.Tensor):
                tensors[f"{name}.{attr}"] = value
        tensors |= {f"{name}.grad.{k}": v for k, v in im2col._grads.items()}
    tensors["grad_q"] = dqn._grad_q
    return tensors


def _state_tensors(value: object, path: str = "") -> dict[str, torch.Tensor]:
    if isinstance(value, torch.Tensor):
        return {path: value}
    if isinstance(value, dict):
        out: dict[str, torch.Tensor] = {}
        for key, item in value.items():
            out |= _state_tensors(item, f"{path}.{key}")
        return out
    if isinstance(value, list | tuple):
        out = {}
        for i, item in enumerate(value):
            out |= _state_tensors(item, f"{path}.{i}")
        return out
    return {}


def test_resolve_device_names_the_field() -> None:
    assert resolve_device("cpu") == torch.device("cpu")
    expected_auto = "cuda" if torch.cuda.is_available() else "cpu"
    assert resolve_device("auto").type == expected_auto
    with pytest.raises(ValueError, match="device must be one of auto, cpu, cuda, got 'tpu'"):
        resolve_device("tpu")


@without_cuda
def test_cuda_without_a_gpu_is_an_error_naming_device(make_dqn: MakeDQN) -> None:
    with pytest.raises(ValueError, match="device is 'cuda', but torch sees no GPU"):
        resolve_device("cuda")
    with pytest.raises(ValueError, match=r"^device is 'cuda'"):
        make_dqn(2, device="cuda")


def test_default_device_is_the_cpu_and_everything_lives_there(make_dqn: MakeDQN) -> None:
    dqn = make_dqn(2, global_coords=True, fill=30)
    dqn.update()  # creates the Adam moments and the gradient buffers
    assert dqn.device == torch.device("cpu")
    tensors = _device_tensors(dqn)
    assert any(name.startswith("adam.") for name in tensors)
    assert any(".grad." in name for name in tensors)
    assert {name: t.device.type for name, t in tensors.items()} == dict.fromkeys(tensors, "cpu")


def _trained_pair(make_dqn: MakeDQN, updates: int) -> tuple[BatchedDQN, BatchedDQN]:
    """The same DQN (weights, replay, minibatch draws) on the CPU and on cuda, trained alike."""
    pair = []
    for device in ("cpu", "cuda"):
        dqn = make_dqn(3, global_coords=True, fill=40, target_update_every=3, device=device)
        for _ in range(updates):
            dqn.update()
        pair.append(dqn)
    return pair[0], pair[1]


@needs_cuda
def test_cuda_starts_from_the_cpu_weights_and_everything_lives_there(make_dqn: MakeDQN) -> None:
    cpu, cuda = _trained_pair(make_dqn, updates=0)
    for key, value in cpu.online.state_dict().items():
        assert torch.equal(cuda.online.state_dict()[key].cpu(), value), key  # drawn on the CPU
    cuda.update()
    tensors = _device_tensors(cuda)
    assert {name: t.device.type for name, t in tensors.items()} == dict.fromkeys(tensors, "cuda")


@needs_cuda
def test_cuda_trains_like_the_cpu(make_dqn: MakeDQN, make_step: MakeStep) -> None:
    cpu, cuda = _trained_pair(make_dqn, updates=8)  # crosses two target copies
    for key, value in cpu.online.state_dict().items():
        torch.testing.assert_close(cuda.online.state_dict()[key].cpu(), value, rtol=1e-4, atol=1e-5)
    for key, value in cpu.target.state_dict().items():
        torch.testing.assert_close(cuda.target.state_dict()[key].cpu(), value, rtol=1e-4, atol=1e-5)
    step = make_step(np.random.default_rng(5), 3, global_coords=True)
    greedy_cpu = cpu.greedy_actions(step.view, step.position)
    greedy_cuda = cuda.greedy_actions(step.view, step.position)
    assert isinstance(greedy_cuda, np.ndarray) and greedy_cuda.dtype == greedy_cpu.dtype
    with torch.no_grad():  # float noise may flip only a near tie: compare where there is none
        views = torch.tensor(step.view, dtype=torch.float32).unsqueeze(1)
        positions = torch.from_numpy(cpu._normalised(step.position)).unsqueeze(1)
        top2 = cpu.online(views, positions)[:, 0].topk(2, dim=1).values
    clear = (top2[:, 0] - top2[:, 1] > 1e-3).numpy()
    np.testing.assert_array_equal(greedy_cuda[clear], greedy_cpu[clear])
    assert isinstance(cuda.update(), np.ndarray)


@needs_cuda
def test_cuda_checkpoint_is_cpu_tensors_and_loads_on_the_cpu(make_dqn: MakeDQN) -> None:
    _, cuda = _trained_pair(make_dqn, updates=4)
    state = cuda.state_dict()
    devices = {path: t.device.type for path, t in _state_tensors(state).items()}
    assert devices and set(devices.values()) == {"cpu"}, devices
    on_cpu = make_dqn(3, global_coords=True, target_update_every=3, seed=1, rng_seed=0)
    on_cpu.load_state_dict(state)
    for key, value in cuda.online.state_dict().items():
        assert torch.equal(on_cpu.online.state_dict()[key], value.cpu()), key
    losses_cuda, losses_cpu = cuda.update(), on_cpu.update()  # both continue from one state
    np.testing.assert_allclose(losses_cpu, losses_cuda, rtol=1e-4, atol=1e-6)
    assert all(  # the Adam moments were moved onto the CPU
        v.device.type == "cpu"
        for s in on_cpu.optimizer.state.values()
        for v in s.values()
        if isinstance(v, torch.Tensor)
    )
