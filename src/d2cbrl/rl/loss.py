"""The DQN learning target and the paper's CBR-weighted loss (Eq. 10), for any leading dims."""

from __future__ import annotations

from torch import Tensor


def td_target(
    reward: Tensor, next_q_target_max: Tensor, terminated: Tensor, gamma: float
) -> Tensor:
    """DQN target ``y = r + γ·(1 − terminated)·max_a Q_target(s', a)``.

    Only termination (reaching the target) cuts the bootstrap; a truncated episode (the
    ``max_steps`` horizon) still bootstraps from ``s'``, whose value is not zero.
    All inputs share one shape, e.g. (N, B); ``terminated`` is bool or 0/1.
    """
    not_terminated = 1.0 - terminated.to(reward.dtype)
    return reward + gamma * not_terminated * next_q_target_max


def cbr_weighted_td_loss(
    q_taken: Tensor, td_target: Tensor, from_case: Tensor, w_cbr: float
) -> Tensor:
    """Eq. 10: ``L = (1/B) Σ_i (1 + f_i·(w_CBR − 1)) · (Q(s_i, a_i) − y_i)²`` per agent.

    ``q_taken``, ``td_target``, ``from_case`` (f_i: the action came from a case) are (…, B);
    the result has the leading dims, e.g. (N, B) → (N,). ``td_target`` is a constant of the
    loss (semi-gradient TD), so no gradient flows into it.
    """
    weight = 1.0 + from_case.to(q_taken.dtype) * (w_cbr - 1.0)  # w_CBR where f=1, 1 where f=0
    return (weight * (q_taken - td_target.detach()).square()).mean(dim=-1)
