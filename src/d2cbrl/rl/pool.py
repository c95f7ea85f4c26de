"""Several runs' DQNs updated as one computation (``train_many``; issue: many runs per process).

A :class:`DQNPool` takes the :class:`~d2cbrl.rl.dqn.BatchedDQN` of K runs (N_k agents each)
and makes their Eq. 10 updates one batched forward and backward over all Σ N_k agents. It
does so without copying weights per step: the pool owns stacked parameter tensors for all
agents, and each run's online and target parameters become *views* into them (their
``.data`` is rebound to a slice along the agent dimension), as do their ``.grad`` tensors.
So each run keeps its own module, replay, minibatch ``rng``, Adam (over its own parameters,
with its own step count), target-copy clock and checkpoint format; only the arithmetic of the
update is shared.

Every agent's numbers in a batched matmul depend on that agent's matrices only, so a run
updated in a pool gives exactly the floats it gives alone (tested for byte-identical runs).
Runs that are not ready (replays still filling) or finished keep their slot in the
computation but are neither sampled nor stepped; :func:`d2cbrl.training.train_many` builds a
new pool whenever its set of runs changes.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
from torch import Tensor

from d2cbrl.rl.dqn import BatchedDQN, eq10_gradients
from d2cbrl.rl.im2col import Im2colPass
from d2cbrl.rl.network import BatchedQNetwork
from d2cbrl.rl.replay import ReplayBatch


def pool_key(dqn: BatchedDQN) -> tuple[object, ...]:
    """What DQNs must share to be updated together: shapes, the Eq. 10 constants, device."""
    h = dqn.config
    shapes = (dqn.spec.view_shape, dqn.n_actions, dqn.position_dim)
    return (*shapes, h.batch_size, h.gamma, h.w_cbr, str(dqn.device))


def _bind(net: BatchedQNetwork, pooled: BatchedQNetwork, start: int, *, grads: bool) -> None:
    """Make ``net``'s parameters (and, with ``grads``, their ``.grad``) views of agents
    ``start … start + net.n_agents`` of ``pooled``, keeping their current values."""
    pooled_params = dict(pooled.named_parameters())
    with torch.no_grad():
        for name, param in net.named_parameters():
            rows = param.shape[0] // net.n_agents  # agent-major stacking on dim 0
            block = slice(start * rows, (start + net.n_agents) * rows)
            target = pooled_params[name]
            target.data[block].copy_(param.data)
            param.data = target.data[block]
            if grads:
                assert target.grad is not None
                param.grad = target.grad[block]


class DQNPool:
    """One Eq. 10 update for the agents of several runs' DQNs (see the module docstring)."""

    def __init__(self, dqns: Sequence[BatchedDQN]) -> None:
        if not dqns:
            raise ValueError("a DQNPool needs at least one DQN")
        keys = {pool_key(dqn) for dqn in dqns}
        if len(keys) != 1:
            raise ValueError(f"DQNs of one pool must share {pool_key.__doc__}; got {keys}")
        first = dqns[0]
        self.dqns = list(dqns)
        self.n_agents = sum(dqn.n_agents for dqn in dqns)
        self._starts = np.cumsum([0] + [dqn.n_agents for dqn in dqns[:-1]]).tolist()
        batch_size = first.config.batch_size
        device = first.device

        def pooled_net() -> BatchedQNetwork:
            # The initial values are overwritten by the runs' weights below.
            return BatchedQNetwork(
                self.n_agents,
                first.view_size,
                view_channels=first.online.view_channels,
                position_dim=first.position_dim,
                n_actions=first.online.n_actions,
                generator=torch.Generator(),
            ).to(device)

        self.online = pooled_net()
        self.target = pooled_net().requires_grad_(False)
        for param in self.online.parameters():
            param.grad = torch.zeros_like(param)
        for dqn, start in zip(self.dqns, self._starts, strict=True):
            _bind(dqn.online, self.online, start, grads=True)
            _bind(dqn.target, self.target, start, grads=False)
        self._online_pass = Im2colPass(self.online, batch_size)
        self._target_pass = Im2colPass(self.target, batch_size)
        self._grad_q = torch.zeros(self.n_agents, batch_size, first.online.n_actions, device=device)
        self._batch: ReplayBatch | None = None  # all agents' minibatch, made at the first update

    def update(self, members: Sequence[int]) -> None:
        """One Eq. 10 step for every DQN whose index (in the pool's order) is in ``members``
        (each must be ready); the others are neither sampled nor changed."""
        if not members:
            return
        for k in members:
            dqn, start = self.dqns[k], self._starts[k]
            own_batch = dqn.sample_batch()
            if self._batch is None:
                self._batch = _zeros_like(own_batch, self.n_agents)
            block = slice(start, start + dqn.n_agents)
            for pooled, own in zip(self._batch, own_batch, strict=True):
                if pooled is not None and own is not None:  # positions: both or neither
                    pooled[block].copy_(own)
        h = self.dqns[0].config
        assert self._batch is not None
        eq10_gradients(
            self._online_pass,
            self._target_pass,
            self._batch,
            self._grad_q,
            gamma=h.gamma,
            w_cbr=h.w_cbr,
        )
        for k in members:
            self.dqns[k].apply_gradients()


def _zeros_like(batch: ReplayBatch, n_agents: int) -> ReplayBatch:
    """A zero minibatch like ``batch`` (leading dims (N_k, B)) for ``n_agents`` agents. Slots
    of runs that are not updated keep finite values: zeros, or an earlier minibatch."""

    def zeros(field: Tensor | None) -> Tensor | None:
        if field is None:
            return None
        return torch.zeros((n_agents, *field.shape[1:]), dtype=field.dtype, device=field.device)

    return ReplayBatch(*(zeros(field) for field in batch))  # type: ignore[arg-type]  # None: positions only


__all__ = ["DQNPool", "pool_key"]
