"""The batched Q-network equals N separate single-agent networks; init follows PyTorch's default."""

from __future__ import annotations

import pytest
import torch
from torch import nn

from d2cbrl.rl import BatchedQNetwork, QNetwork, default_init_

SHIFT_GRID = {"view_channels": 4, "n_actions": 4}  # ShiftGrid's spaces
POGEMA = {"view_channels": 3, "n_actions": 5}  # POGEMA's (obstacles, agents, target; wait + 4)


def _inputs(n: int, batch: int, view_size: int, position_dim: int, seed: int = 0, channels=4):
    g = torch.Generator().manual_seed(seed)
    views = (torch.rand(n, batch, channels, view_size, view_size, generator=g) < 0.3).float()
    positions = torch.rand(n, batch, position_dim, generator=g) if position_dim else None
    return views, positions


def test_default_init_draws_pytorchs_default_distributions() -> None:
    with torch.random.fork_rng():
        torch.manual_seed(7)
        conv = nn.Conv2d(16, 32, 3)
        linear = nn.Linear(800, 256)
    assert conv.bias is not None and linear.bias is not None
    expected = (conv.weight, conv.bias, linear.weight, linear.bias)
    mine = [torch.empty_like(t) for t in expected]
    generator = torch.Generator().manual_seed(7)
    default_init_(mine[0], mine[1], generator)
    default_init_(mine[2], mine[3], generator)
    for got, reference in zip(mine, expected, strict=True):
        assert torch.equal(got, reference)


def test_init_does_not_touch_the_global_torch_rng() -> None:
    before = torch.random.get_rng_state()
    BatchedQNetwork(2, 9, **SHIFT_GRID, generator=torch.Generator().manual_seed(0))
    QNetwork(9, **SHIFT_GRID, generator=torch.Generator().manual_seed(0))
    assert torch.equal(torch.random.get_rng_state(), before)


def test_agent_i_starts_as_the_ith_network_drawn_from_the_generator() -> None:
    batched = BatchedQNetwork(
        3, 9, **SHIFT_GRID, position_dim=2, generator=torch.Generator().manual_seed(4)
    )
    generator = torch.Generator().manual_seed(4)
    for i in range(3):
        single = QNetwork(9, **SHIFT_GRID, position_dim=2, generator=generator)
        got = batched.agent_module(i).state_dict()
        for name, tensor in single.state_dict().items():
            assert torch.equal(got[name], tensor), name
    a0, a1 = batched.agent_module(0), batched.agent_module(1)
    assert not torch.equal(a0.fc1.weight, a1.fc1.weight)  # agents are not clones


@pytest.mark.parametrize("n_agents", [1, 3])
@pytest.mark.parametrize("position_dim", [0, 2])
@pytest.mark.parametrize("view_size", [5, 9])
@pytest.mark.parametrize("sizes", [SHIFT_GRID, POGEMA], ids=["shift_grid", "pogema"])
def test_forward_equals_separate_networks(
    n_agents: int, position_dim: int, view_size: int, sizes: dict[str, int]
) -> None:
    net = BatchedQNetwork(
        n_agents,
        view_size,
        **sizes,
        position_dim=position_dim,
        generator=torch.Generator().manual_seed(1),
    )
    views, positions = _inputs(
        n_agents, 6, view_size, position_dim, channels=sizes["view_channels"]
    )
    q = net(views, positions)
    assert q.shape == (n_agents, 6, sizes["n_actions"])
    assert net.conv1_weight.shape == (n_agents * 16, sizes["view_channels"], 3, 3)
    for i in range(n_agents):
        expected = net.agent_module(i)(views[i], None if positions is None else positions[i])
        torch.testing.assert_close(q[i], expected, atol=1e-5, rtol=1e-5)


def test_gradient_of_summed_losses_is_each_agents_own_gradient() -> None:
    net = BatchedQNetwork(
        3, 9, **SHIFT_GRID, position_dim=2, generator=torch.Generator().manual_seed(2)
    )
    singles = [net.agent_module(i) for i in range(3)]
    views, positions = _inputs(3, 5, 9, 2)
    assert positions is not None
    net(views, positions).square().mean(dim=(1, 2)).sum().backward()
    for i, single in enumerate(singles):
        single(views[i], positions[i]).square().mean().backward()
        assert single.conv1.weight.grad is not None and net.conv1_weight.grad is not None
        torch.testing.assert_close(
            net.conv1_weight.grad[16 * i : 16 * (i + 1)], single.conv1.weight.grad
        )
        assert single.fc1.weight.grad is not None and net.fc1_weight.grad is not None
        torch.testing.assert_close(net.fc1_weight.grad[i].T, single.fc1.weight.grad)


def test_agent_module_holds_a_copy() -> None:
    net = BatchedQNetwork(2, 9, **SHIFT_GRID, generator=torch.Generator().manual_seed(3))
    module = net.agent_module(1)
    before = net.fc2_weight.detach().clone()
    with torch.no_grad():
        module.fc2.weight.add_(1.0)
    assert torch.equal(net.fc2_weight, before)
    with torch.no_grad():
        net.conv1_weight.add_(1.0)
    assert not torch.equal(module.conv1.weight, net.agent_module(1).conv1.weight)


def test_bad_construction_raises_value_error() -> None:
    g = torch.Generator().manual_seed(0)
    with pytest.raises(ValueError, match="n_agents"):
        BatchedQNetwork(0, 9, **SHIFT_GRID, generator=g)
    with pytest.raises(ValueError, match="view_size"):
        BatchedQNetwork(2, 3, **SHIFT_GRID, generator=g)
    with pytest.raises(ValueError, match="view_channels"):
        BatchedQNetwork(2, 9, view_channels=0, n_actions=4, generator=g)
    with pytest.raises(ValueError, match="n_actions"):
        BatchedQNetwork(2, 9, view_channels=4, n_actions=0, generator=g)
    with pytest.raises(ValueError, match="generator"):
        BatchedQNetwork(2, 9, **SHIFT_GRID, generator=None)
    net = BatchedQNetwork(2, 9, **SHIFT_GRID, position_dim=2, generator=g)
    with pytest.raises(ValueError, match="agent index"):
        net.agent_module(2)
