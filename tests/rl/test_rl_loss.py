"""Eq. 10's per-sample weights and the TD target's termination mask, on hand-computed values."""

from __future__ import annotations

import torch

from d2cbrl.rl import cbr_weighted_td_loss, td_target


def test_eq10_weights_case_samples_by_w_cbr_and_others_by_one() -> None:
    q_taken = torch.tensor([[1.0, 2.0, 3.0, 4.0], [1.0, 2.0, 3.0, 4.0]])  # (N=2, B=4)
    target = torch.zeros(2, 4)
    from_case = torch.tensor([[True, False, True, False], [False, False, False, True]])
    losses = cbr_weighted_td_loss(q_taken, target, from_case, w_cbr=2.0)
    # agent 0: (2·1 + 4 + 2·9 + 16) / 4; agent 1: (1 + 4 + 9 + 2·16) / 4
    torch.testing.assert_close(losses, torch.tensor([40 / 4, 46 / 4]))
    half = cbr_weighted_td_loss(q_taken, target, from_case, w_cbr=0.5)
    torch.testing.assert_close(half, torch.tensor([(0.5 + 4 + 4.5 + 16) / 4, (1 + 4 + 9 + 8) / 4]))


def test_eq10_with_w_cbr_one_is_the_plain_mean_squared_td_error() -> None:
    g = torch.Generator().manual_seed(0)
    q, y = torch.randn(3, 7, generator=g), torch.randn(3, 7, generator=g)
    from_case = torch.rand(3, 7, generator=g) < 0.5
    torch.testing.assert_close(cbr_weighted_td_loss(q, y, from_case, 1.0), ((q - y) ** 2).mean(1))


def test_eq10_is_semi_gradient_no_gradient_reaches_the_target() -> None:
    q = torch.tensor([[3.0, 1.0]], requires_grad=True)
    y = torch.tensor([[1.0, 1.0]], requires_grad=True)
    cbr_weighted_td_loss(q, y, torch.tensor([[True, False]]), 2.0).sum().backward()
    assert y.grad is None
    assert q.grad is not None
    # d/dq of (1/2)·(2·(q0 − 1)² + (q1 − 1)²) = (2·(q0 − 1), q1 − 1)
    torch.testing.assert_close(q.grad, torch.tensor([[4.0, 0.0]]))


def test_td_target_cuts_bootstrap_only_on_termination() -> None:
    reward = torch.tensor([[1.0, 1.0, -1.0]])
    next_max = torch.tensor([[10.0, 10.0, 5.0]])
    terminated = torch.tensor([[False, True, False]])  # a truncated step is simply not terminated
    y = td_target(reward, next_max, terminated, gamma=0.9)
    torch.testing.assert_close(y, torch.tensor([[1.0 + 9.0, 1.0, -1.0 + 4.5]]))
