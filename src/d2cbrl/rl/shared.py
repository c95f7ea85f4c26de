"""Parameter sharing: one DQN for all N agents (the standard MARL baseline, not in the paper).

:class:`SharedDQN` is a one-network :class:`~d2cbrl.rl.BatchedDQN` (``n_agents=1``) that every
agent acts with and that learns from every agent's experience. Each agent's view is one sample:

- **acting**: the N agents' views are one minibatch of N samples through the one network;
- **storing**: one replay receives every acting agent's transition of the step, in increasing
  agent order; its capacity is ``N × dqn.replay_capacity`` (the team's total replay memory, as
  with N per-agent buffers, so each agent's experience is kept about as long as in IDQN);
- **updating** (our reading of "one update per env step"): after every environment step, one
  Eq. 10 gradient step on ``dqn.batch_size`` samples drawn uniformly from the shared replay —
  the same number of gradient steps and the same minibatch size B per step as *one* IDQN agent,
  so the network sees B samples per step, not N·B. Updates start once the shared replay holds
  ``N × dqn.learning_starts`` transitions (as IDQN, where every agent must hold
  ``learning_starts``: at the same step when all agents act every step).
- **agent id** (``agent_id=True``): the agent's one-hot index (N features) is appended to the
  network's position input, after the normalised coordinates when those are used. Off by
  default: the agents are interchangeable (same actions, same reward, same goal), so one
  policy for all of them needs no identity, and without it the network is IDQN's own.

Everything else — the network, the im2col update, the loss, the target copies, the checkpoint
format of the inner DQN — is :class:`~d2cbrl.rl.BatchedDQN`'s, unchanged.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import torch

from d2cbrl.checks import as_int
from d2cbrl.config import DQNConfig
from d2cbrl.env.protocol import EnvSpec
from d2cbrl.rl.dqn import BatchedDQN
from d2cbrl.rl.network import BatchedQNetwork, normalise_position
from d2cbrl.rl.replay import Transition

STATE_FORMAT = "d2cbrl.rl.SharedDQN/1"

__all__ = ["SharedDQN", "agent_features", "shared_dqn_config"]


def shared_dqn_config(config: DQNConfig, n_agents: int) -> DQNConfig:
    """The one network's hyper-parameters: replay capacity and learning start scaled by N
    (the team's total), everything else — B, α, γ, target copies, w_cbr — as given."""
    return dataclasses.replace(
        config,
        replay_capacity=config.replay_capacity * n_agents,
        learning_starts=config.learning_starts * n_agents,
    )


def agent_features(
    positions: np.ndarray | None,
    position_high: tuple[int, int] | None,
    n_agents: int,
    *,
    agent_id: bool,
) -> np.ndarray | None:
    """The network's non-view input of each of the N agents, (N, P) float32, or None if P = 0:
    the coordinates normalised per axis by ``position_high`` (if ``positions`` is given), then
    the one-hot agent id (if ``agent_id``)."""
    parts = []
    if positions is not None and position_high is not None:
        parts.append(normalise_position(positions, position_high))
    if agent_id:
        parts.append(np.eye(n_agents, dtype=np.float32))
    if not parts:
        return None
    return np.concatenate(parts, axis=1)


class SharedDQN:
    """One DQN acting for, storing for and updated from all ``n_agents`` agents.

    The same per-step interface as :class:`~d2cbrl.rl.BatchedDQN` (:meth:`greedy_actions`,
    :meth:`store`, :meth:`ready`, :meth:`update`, checkpoints), so the learner composes either.
    ``config`` is the run's per-agent :class:`~d2cbrl.config.DQNConfig`; the shared network's
    is :func:`shared_dqn_config` of it.
    """

    def __init__(
        self,
        spec: EnvSpec,
        *,
        agent_id: bool,
        config: DQNConfig,
        torch_generator: torch.Generator,
        rng: np.random.Generator,
        device: str = "cpu",
    ) -> None:
        if not isinstance(spec, EnvSpec):
            raise ValueError(f"spec must be an EnvSpec, got {type(spec).__name__}")
        self.n_agents = as_int(spec.n_agents, "n_agents", minimum=1)
        self.agent_id = bool(agent_id)
        self.position_high = spec.position_high
        self.global_coords = spec.position_high is not None
        self.inner = BatchedDQN(
            spec._replace(n_agents=1),
            config=shared_dqn_config(config, self.n_agents),
            torch_generator=torch_generator,
            rng=rng,
            device=device,
            extra_inputs=self.n_agents if self.agent_id else 0,
        )
        self.device = self.inner.device
        self.config = self.inner.config

    @property
    def online(self) -> BatchedQNetwork:
        """The one online network (a one-agent :class:`~d2cbrl.rl.BatchedQNetwork`)."""
        return self.inner.online

    @property
    def n_updates(self) -> int:
        """Gradient steps made so far."""
        return self.inner.n_updates

    def _features(self, positions: np.ndarray | None) -> np.ndarray | None:
        return agent_features(positions, self.position_high, self.n_agents, agent_id=self.agent_id)

    def greedy_actions(self, views: np.ndarray, positions: np.ndarray | None) -> np.ndarray:
        """argmax_a Q(s_i, a) of the one network for each agent's view (N samples, one
        forward): ``views`` (N, C, F, F) uint8, ``positions`` (N, 2) raw or None → (N,)."""
        view_in = torch.tensor(views, dtype=torch.float32).to(self.device).unsqueeze(0)
        features = self._features(positions)
        feature_in = None
        if features is not None:
            feature_in = torch.from_numpy(features).unsqueeze(0).to(self.device)
        with torch.no_grad():
            q = self.inner.online(view_in, feature_in)  # (1, N, n_actions)
        return q[0].argmax(dim=1).cpu().numpy()

    def store(self, transition: Transition, agent_mask: np.ndarray) -> None:
        """Every agent in ``agent_mask``'s transition enters the one replay, agents ascending."""
        features = self._features(transition.position)
        next_features = self._features(transition.next_position)
        mask = np.ones(1, dtype=bool)
        for agent in np.flatnonzero(agent_mask):
            row = slice(int(agent), int(agent) + 1)
            self.inner.replay.add(
                Transition(
                    view=transition.view[row],
                    position=None if features is None else features[row],
                    action=transition.action[row],
                    reward=transition.reward[row],
                    next_view=transition.next_view[row],
                    next_position=None if next_features is None else next_features[row],
                    terminated=transition.terminated[row],
                    from_case=transition.from_case[row],
                ),
                mask,
            )

    def ready(self) -> bool:
        """True once the shared replay holds ``N × dqn.learning_starts`` transitions."""
        return self.inner.ready()

    def update(self) -> np.ndarray:
        """One Eq. 10 gradient step of the one network on B samples of the shared replay;
        returns its loss as a (1,) array."""
        return self.inner.update()

    def state_dict(self) -> dict[str, Any]:
        """The inner DQN's state (weights, Adam, the shared replay, its rng) and the layout."""
        return {
            "format": STATE_FORMAT,
            "n_agents": self.n_agents,
            "agent_id": self.agent_id,
            "dqn": self.inner.state_dict(),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Inverse of :meth:`state_dict`; ValueError, before any change, on a mismatch."""
        if not isinstance(state, dict) or set(state) != {"format", "n_agents", "agent_id", "dqn"}:
            raise ValueError("shared DQN state must have keys agent_id, dqn, format, n_agents")
        if state["format"] != STATE_FORMAT:
            raise ValueError(f"state format is {state['format']!r}, expected {STATE_FORMAT!r}")
        for key in ("n_agents", "agent_id"):
            if state[key] != getattr(self, key):
                raise ValueError(
                    f"state was saved with {key}={state[key]!r}, "
                    f"this DQN has {key}={getattr(self, key)!r}"
                )
        self.inner.load_state_dict(state["dqn"])
