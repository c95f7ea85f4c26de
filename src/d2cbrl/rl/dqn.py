"""N independent DQN agents (docs/design.md#dqn) trained as one batched computation.

Each agent has its own online and target Q-network, replay buffer and Adam moments; they are
stored stacked (:class:`~d2cbrl.rl.network.BatchedQNetwork`,
:class:`~d2cbrl.rl.replay.BatchedReplay`) so that one :meth:`BatchedDQN.update` makes one
Eq. 10 gradient step for every agent at once. The optimised loss is the sum over agents of
each agent's Eq. 10 mean: agent ``i``'s parameters receive exactly the gradient of agent
``i``'s own loss, so the result equals N separately trained DQNs (tested to float tolerance).

Update schedule (Algorithm 1, line 26; our documented choice for N agents): after every
environment step, every agent makes one update, all together, from the first step at which
*every* agent's replay holds ``learning_starts`` transitions. Agents that already reached
the target keep learning from their replay. All agents therefore share one Adam step count
and one target-copy clock.

Device (the run config's ``device``): the online and target networks, the Adam moments, the
update's preallocated buffers and every tensor of the update and of the greedy forward live on
it. Everything else — replay storage, the minibatch draw, case memories, the environment — is
numpy on the CPU, and this class is the one boundary between the two: a minibatch crosses to
the device once per update (one copy per field, indices drawn by the numpy ``rng``), the views
of an action step once per step, and the results (losses, actions) come back as numpy. The
weights are initialised on the CPU from the CPU ``torch_generator`` and then moved, so a run
starts from identical weights on every device; :meth:`BatchedDQN.state_dict` is CPU tensors,
and :meth:`BatchedDQN.load_state_dict` takes a state saved on any device. On the CPU every
move is a no-op, so results there are exactly those of a CPU-only implementation.
"""

from __future__ import annotations

import copy
import dataclasses
from typing import Any

import numpy as np
import torch
from torch import Tensor

from d2cbrl.checks import as_int
from d2cbrl.config import DQNConfig
from d2cbrl.env.protocol import EnvSpec
from d2cbrl.rl.device import resolve_device
from d2cbrl.rl.im2col import Im2colPass
from d2cbrl.rl.loss import cbr_weighted_td_loss, td_target
from d2cbrl.rl.network import BatchedQNetwork, normalise_position
from d2cbrl.rl.replay import BatchedReplay, ReplayBatch, Transition

POSITION_DIM = 2  # (row, col) when global coordinates are observed
STATE_FORMAT = "d2cbrl.rl.BatchedDQN/1"
# Checkpoints written before the environment's sizes were read from its spaces were all of
# ShiftGrid: 4 view channels, 4 actions, a square grid of side "grid_size".
_LEGACY_CHANNELS = _LEGACY_ACTIONS = 4
_ADDED_HYPER = {"train_frequency": 1}  # DQNConfig fields newer than some checkpoints


def eq10_gradients(
    online: Im2colPass,
    target: Im2colPass,
    batch: ReplayBatch,
    grad_q: Tensor,
    *,
    gamma: float,
    w_cbr: float,
) -> Tensor:
    """Eq. 10 on ``batch`` (leading dims (N, B)): write ∂L_i/∂θ_i of every agent's loss into
    the ``.grad`` of ``online``'s parameters and return the (N,) losses.

    ``grad_q`` (N, B, n_actions) is a scratch buffer for ∂L/∂Q(s, ·). Agents share no
    parameters, so the gradient of the sum of the losses is each agent's own gradient, and each
    agent's numbers do not depend on which other agents are in the batch.
    """
    action = batch.action.unsqueeze(2)  # (N, B, 1)
    q = online.forward(batch.view, batch.position)  # (N, B, n_actions)
    q_taken = q.gather(2, action).squeeze(2).requires_grad_()  # (N, B): Q(s_i, a_i)
    next_q = target.forward(batch.next_view, batch.next_position)
    y = td_target(batch.reward, next_q.amax(dim=2), batch.terminated, gamma)  # (N, B)
    losses = cbr_weighted_td_loss(q_taken, y, batch.from_case, w_cbr)  # (N,)
    (grad_taken,) = torch.autograd.grad(losses.sum(), q_taken)  # ∂L/∂Q(s_i, a_i), Eq. 10
    online.backward(grad_q.zero_().scatter_(2, action, grad_taken.unsqueeze(2)))
    return losses.detach()


class BatchedDQN:
    """N agents' DQNs: act greedily for all agents in one forward, store one step for all
    agents, and make one Eq. 10 update for all agents at once.

    ``spec`` gives the sizes, read from the environment's spaces (:func:`d2cbrl.env.env_spec`):
    N agents, ``(C, F, F)`` views, A actions, and the coordinate ranges the positions are
    normalised by (per axis; None: no coordinates observed).
    ``config`` is the run's validated :class:`~d2cbrl.config.DQNConfig`; ``device`` the run's
    ``device`` (``"auto"`` is resolved here too; a missing GPU is a ValueError naming
    ``device``, raised before anything is built). ``extra_inputs`` widens the position input
    by that many features after the (normalised) coordinates, for a wrapper that acts and
    stores through :attr:`online` and :attr:`replay` itself with its own inputs (the
    parameter-sharing DQN's agent id, :class:`~d2cbrl.rl.shared.SharedDQN`); with it,
    :meth:`greedy_actions` and :meth:`store` are not to be used. Inputs of the
    per-step methods (:meth:`greedy_actions`, :meth:`store`, :meth:`update`) are trusted: they
    come from the environment and the learner, which validate them where they enter.
    """

    def __init__(
        self,
        spec: EnvSpec,
        *,
        config: DQNConfig,
        torch_generator: torch.Generator,
        rng: np.random.Generator,
        device: str = "cpu",
        extra_inputs: int = 0,
    ) -> None:
        if not isinstance(spec, EnvSpec):
            raise ValueError(f"spec must be an EnvSpec, got {type(spec).__name__}")
        if spec.position_high is not None and min(spec.position_high) < 1:
            raise ValueError(f"spec.position_high must be ≥ 1 per axis, got {spec.position_high}")
        self.extra_inputs = as_int(extra_inputs, "extra_inputs", minimum=0)
        self.device = resolve_device(device)
        self.spec = spec
        self.n_agents = n_agents = spec.n_agents
        self.view_size = view_size = spec.view_size
        self.n_actions = spec.n_actions
        self.position_high = spec.position_high
        self.global_coords = spec.position_high is not None
        self.config = config
        self.position_dim = (POSITION_DIM if self.global_coords else 0) + self.extra_inputs
        self.online = BatchedQNetwork(
            n_agents,
            view_size,
            view_channels=spec.view_channels,
            position_dim=self.position_dim,
            n_actions=spec.n_actions,
            generator=torch_generator,
        ).to(self.device)  # drawn on the CPU: the same initial weights on every device
        self.target = copy.deepcopy(self.online).requires_grad_(False)
        # fused: one kernel over all stacked tensors (about 2× the per-tensor loop on CPU).
        self.optimizer = torch.optim.Adam(self.online.parameters(), lr=config.lr, fused=True)
        self.replay = BatchedReplay(
            n_agents, config.replay_capacity, spec.view_shape, self.position_dim
        )
        self._rng = rng  # draws the replay minibatches
        self._n_updates = 0
        # The update's forward and backward passes, on buffers allocated once.
        self._online_pass = Im2colPass(self.online, config.batch_size)
        self._target_pass = Im2colPass(self.target, config.batch_size)
        # ∂L/∂Q(s, ·), (N, B, n_actions)
        self._grad_q = torch.zeros(n_agents, config.batch_size, spec.n_actions, device=self.device)

    @property
    def n_updates(self) -> int:
        """Gradient steps made so far (shared by all agents)."""
        return self._n_updates

    # ----------------------------------------------------------------------------------- acting
    def _normalised(self, positions: np.ndarray | None) -> np.ndarray | None:
        """Raw (N, 2) grid coordinates → (N, 2) float32 in [0, 1]; None without coordinates."""
        if positions is None or self.position_high is None:
            return None
        return normalise_position(positions, self.position_high)

    def greedy_actions(self, views: np.ndarray, positions: np.ndarray | None) -> np.ndarray:
        """argmax_a Q_online(s, a) for every agent: ``views`` (N, C, F, F) uint8, ``positions``
        (N, 2) raw grid coordinates or None → (N,) int64. Ties go to the lowest action index."""
        view_in = torch.tensor(views, dtype=torch.float32).to(self.device)
        position = self._normalised(positions)
        position_in = None
        if position is not None:
            position_in = torch.from_numpy(position).unsqueeze(1).to(self.device)
        with torch.no_grad():
            q = self.online(view_in.unsqueeze(1), position_in)  # (N, 1, n_actions)
        return q[:, 0].argmax(dim=1).cpu().numpy()  # torch.argmax returns the first maximum

    # ---------------------------------------------------------------------------------- storing
    def store(self, transition: Transition, agent_mask: np.ndarray) -> None:
        """Store one transition (s, a, r, s', terminated, f) for each agent in ``agent_mask``.

        ``transition`` has leading dim N and raw grid positions (None without global
        coordinates); ``from_case`` is Eq. 10's f (the action came from a case).
        """
        normalised = transition._replace(
            position=self._normalised(transition.position),
            next_position=self._normalised(transition.next_position),
        )
        self.replay.add(normalised, agent_mask)

    # --------------------------------------------------------------------------------- learning
    def ready(self) -> bool:
        """True once every agent's replay holds at least ``learning_starts`` transitions."""
        return self.replay.min_size() >= self.config.learning_starts

    def update(self) -> np.ndarray:
        """One Eq. 10 gradient step for every agent; returns the (N,) per-agent losses.

        Raises RuntimeError before :meth:`ready`. Every ``target_update_every`` updates the
        target networks become exact copies of the online networks. The forward and backward
        passes are :class:`~d2cbrl.rl.im2col.Im2colPass` (batched matmuls, hand-written
        backward); the loss and its gradient with respect to Q are Eq. 10 itself, by autograd.
        """
        if not self.ready():
            raise RuntimeError(
                f"update() before every agent holds {self.config.learning_starts} transitions "
                f"(replay sizes {self.replay.sizes().tolist()}); check ready() first"
            )
        losses = eq10_gradients(
            self._online_pass,
            self._target_pass,
            self.sample_batch(),
            self._grad_q,
            gamma=self.config.gamma,
            w_cbr=self.config.w_cbr,
        )
        self.apply_gradients()
        return losses.cpu().numpy()

    def sample_batch(self) -> ReplayBatch:
        """A minibatch of ``batch_size`` transitions per agent, drawn by this DQN's ``rng``, on
        the device."""
        return self._to_device(self.replay.sample(self.config.batch_size, self._rng))

    def apply_gradients(self) -> None:
        """The Adam step from the gradients in the online parameters' ``.grad``; then, every
        ``target_update_every`` updates, the target networks become exact copies."""
        self.optimizer.step()
        self._n_updates += 1
        if self._n_updates % self.config.target_update_every == 0:
            self.target.load_state_dict(self.online.state_dict())  # hard copy, in place

    def _to_device(self, batch: ReplayBatch) -> ReplayBatch:
        """The CPU minibatch on the device: one copy per field (none on the CPU)."""
        device = self.device
        return ReplayBatch(
            view=batch.view.to(device),
            position=None if batch.position is None else batch.position.to(device),
            action=batch.action.to(device),
            reward=batch.reward.to(device),
            next_view=batch.next_view.to(device),
            next_position=None if batch.next_position is None else batch.next_position.to(device),
            terminated=batch.terminated.to(device),
            from_case=batch.from_case.to(device),
        )

    # ---------------------------------------------------------------------------- checkpointing
    def _config(self) -> dict[str, Any]:
        return {
            "n_agents": self.n_agents,
            "view_size": self.view_size,
            "view_channels": self.spec.view_channels,
            "n_actions": self.n_actions,
            "position_high": None if self.position_high is None else list(self.position_high),
            "global_coords": self.global_coords,
            # Only when used, so that checkpoints written before the field stay loadable.
            **({"extra_inputs": self.extra_inputs} if self.extra_inputs else {}),
            # Plain Python numbers (a numpy float is a float too), for weights_only loading;
            # the key is "hyper" as before, so that earlier checkpoints stay loadable.
            "hyper": {
                k: float(v) if isinstance(v, float) else v
                for k, v in dataclasses.asdict(self.config).items()
            },
        }

    def state_dict(self) -> dict[str, Any]:
        """Everything needed to continue bit-identically, as torch tensors and Python
        primitives only (loads with ``torch.load(weights_only=True)``); a snapshot, not views.

        The torch generator is not included: it is only used to initialise the weights. Tensors
        are on the CPU whatever the device, so a checkpoint loads anywhere.
        """
        return {
            "format": STATE_FORMAT,
            "config": self._config(),
            "online": _cpu_copy(self.online.state_dict()),
            "target": _cpu_copy(self.target.state_dict()),
            "optimizer": _cpu_copy(self.optimizer.state_dict()),
            "replay": self.replay.state_dict(),
            "n_updates": self._n_updates,
            "rng": _plain(self._rng.bit_generator.state),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore :meth:`state_dict`'s output; ValueError, before any change, on a mismatch.

        Tensors may be on any device: torch copies weights and Adam moments onto this DQN's.
        """
        if not isinstance(state, dict):
            raise ValueError(f"state must be a dict, got {type(state).__name__}")
        keys = {"format", "config", "online", "target", "optimizer", "replay", "n_updates", "rng"}
        if set(state) != keys:
            raise ValueError(f"state has keys {sorted(state)}, expected {sorted(keys)}")
        if state["format"] != STATE_FORMAT:
            raise ValueError(f"state format is {state['format']!r}, expected {STATE_FORMAT!r}")
        if not isinstance(state["config"], dict):
            raise ValueError("state config must be a dict")
        config = self._config()
        saved = _with_legacy_sizes(state["config"])
        for key, value in config.items():
            if saved.get(key) != value:
                raise ValueError(
                    f"state was saved with {key}={saved.get(key)!r}, this DQN has {key}={value!r}"
                )
        for name in ("online", "target"):
            _check_tensors(f"{name} weights", state[name], self.online.state_dict())
        _check_optimizer(state["optimizer"], self.optimizer.state_dict())
        as_int(state["n_updates"], "n_updates", minimum=0)
        rng_state = state["rng"]
        expected_bits = type(self._rng.bit_generator).__name__
        if not isinstance(rng_state, dict) or rng_state.get("bit_generator") != expected_bits:
            raise ValueError(f"rng state must be a {expected_bits} state dict")
        # Validates the replay first, so a bad one changes nothing; then everything else.
        self.replay.load_state_dict(state["replay"])
        self.online.load_state_dict(state["online"])
        self.target.load_state_dict(state["target"])
        self.optimizer.load_state_dict(state["optimizer"])
        self._n_updates = int(state["n_updates"])
        self._rng.bit_generator.state = rng_state


def _with_legacy_sizes(saved: dict[str, Any]) -> dict[str, Any]:
    """A saved DQN config with what checkpoints from before it was stored had: ShiftGrid's 4
    channels and 4 actions, coordinates normalised by its side − 1, and the defaults of
    hyper-parameters added since."""
    hyper = saved.get("hyper")
    if isinstance(hyper, dict):  # fields added later held their defaults before
        saved = {**saved, "hyper": {**_ADDED_HYPER, **hyper}}
    if "view_channels" in saved:
        return saved
    side = saved.get("grid_size")
    high = [side - 1, side - 1] if saved.get("global_coords") and isinstance(side, int) else None
    legacy = {k: v for k, v in saved.items() if k != "grid_size"}
    legacy.update(view_channels=_LEGACY_CHANNELS, n_actions=_LEGACY_ACTIONS, position_high=high)
    return legacy


def _cpu_copy(value: Any) -> Any:
    """A deep copy of a (nested) state dict with every tensor a detached copy on the CPU."""
    if isinstance(value, Tensor):
        return value.detach().to("cpu", copy=True)
    if isinstance(value, dict):
        return {k: _cpu_copy(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_cpu_copy(v) for v in value]
    return copy.deepcopy(value)


def _plain(value: Any) -> Any:
    """A numpy bit-generator state with arrays and numpy scalars made Python primitives."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, np.ndarray | np.generic):
        return value.tolist()
    return value


def _check_tensors(name: str, given: object, expected: dict[str, Tensor]) -> None:
    if not isinstance(given, dict) or set(given) != set(expected):
        raise ValueError(f"{name} must have the keys {sorted(expected)}")
    for key, tensor in expected.items():
        value = given[key]
        if not isinstance(value, Tensor) or value.shape != tensor.shape:
            got = tuple(value.shape) if isinstance(value, Tensor) else type(value).__name__
            raise ValueError(f"{name} {key} must have shape {tuple(tensor.shape)}, got {got}")


def _check_optimizer(given: object, expected: dict[str, Any]) -> None:
    if not isinstance(given, dict) or set(given) != {"state", "param_groups"}:
        raise ValueError("optimizer state must be a dict with 'state' and 'param_groups'")
    groups = given["param_groups"]
    expected_params = [group["params"] for group in expected["param_groups"]]
    if not isinstance(groups, list) or [g.get("params") for g in groups] != expected_params:
        raise ValueError("optimizer state is for different parameters")
