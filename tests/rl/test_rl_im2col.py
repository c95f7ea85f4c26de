"""The update's im2col pass equals autograd over the batched network: outputs and every gradient."""

from __future__ import annotations

import pytest
import torch

from d2cbrl.rl import BatchedQNetwork
from d2cbrl.rl.im2col import Im2colPass


@pytest.mark.parametrize(
    ("n_agents", "view_size", "position_dim", "channels", "n_actions"),
    [(1, 9, 0, 4, 4), (3, 9, 2, 4, 4), (2, 5, 2, 4, 4), (2, 9, 0, 3, 5), (3, 7, 2, 3, 5)],
)
def test_forward_and_backward_equal_autograd(
    n_agents: int, view_size: int, position_dim: int, channels: int, n_actions: int
) -> None:
    g = torch.Generator().manual_seed(0)
    net = BatchedQNetwork(
        n_agents,
        view_size,
        view_channels=channels,
        n_actions=n_actions,
        position_dim=position_dim,
        generator=g,
    )
    batch = 6
    views = (torch.rand(n_agents, batch, channels, view_size, view_size, generator=g) < 0.3).to(
        torch.uint8
    )
    positions = torch.rand(n_agents, batch, position_dim, generator=g) if position_dim else None
    grad_q = torch.randn(n_agents, batch, n_actions, generator=g)

    expected_q = net(views.float(), positions)
    (expected_q * grad_q).sum().backward()
    expected = {name: p.grad.clone() for name, p in net.named_parameters() if p.grad is not None}
    net.zero_grad(set_to_none=True)

    im2col = Im2colPass(net, batch)
    for _ in range(2):  # buffers are reused: the second call must not see the first
        q = im2col.forward(views, positions)
        torch.testing.assert_close(q, expected_q.detach(), atol=1e-6, rtol=1e-5)
        im2col.backward(grad_q)
        assert set(expected) == {name for name, _ in net.named_parameters()}
        for name, param in net.named_parameters():
            assert param.grad is not None
            torch.testing.assert_close(param.grad, expected[name], atol=1e-6, rtol=1e-5)
    assert not views.float().requires_grad  # no input gradient is ever asked for


def test_backward_reattaches_gradients_after_zero_grad_to_none() -> None:
    net = BatchedQNetwork(
        2, 9, view_channels=4, n_actions=4, generator=torch.Generator().manual_seed(1)
    )
    im2col = Im2colPass(net, 4)
    views = torch.ones(2, 4, 4, 9, 9, dtype=torch.uint8)
    im2col.forward(views, None)
    im2col.backward(torch.ones(2, 4, 4))
    first = net.fc1_weight.grad
    assert first is not None
    net.zero_grad(set_to_none=True)
    im2col.forward(views, None)
    im2col.backward(torch.ones(2, 4, 4))
    assert net.fc1_weight.grad is first  # the same buffer, written again
