"""Experience replay for N agents at once: one preallocated ring buffer per agent.

Storage is ``[N, capacity, …]`` numpy arrays (views as uint8), so storing a step for all agents
is one masked assignment and sampling a minibatch for all agents is one
``rng.integers`` call plus one advanced-indexing gather per field — no loop over agents.
Each agent's buffer fills from slot 0 and, once full, overwrites its oldest transition.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import torch
from torch import Tensor

from d2cbrl.checks import as_int


class Transition(NamedTuple):
    """One environment step for every agent, as stored: every field has leading dim N.

    The fields are those of :class:`ReplayBatch`. Positions are raw grid coordinates when
    given to :meth:`d2cbrl.rl.BatchedDQN.store` (which normalises them), or None without global
    coordinates; rows of agents that did not act are ignored by the mask they are stored with.
    """

    view: np.ndarray  # (N, 4, F, F) uint8: s
    position: np.ndarray | None  # (N, 2) grid coordinates of s, or None
    action: np.ndarray  # (N,) int: a
    reward: np.ndarray  # (N,) float32: r
    next_view: np.ndarray  # (N, 4, F, F) uint8: s'
    next_position: np.ndarray | None  # (N, 2) grid coordinates of s', or None
    terminated: np.ndarray  # (N,) bool; truncation is not termination
    from_case: np.ndarray  # (N,) bool: the action came from a case (f of Eq. 10)


class ReplayBatch(NamedTuple):
    """A minibatch for every agent; every field has leading dims (N, B)."""

    view: Tensor  # (N, B, 4, F, F) uint8
    position: Tensor | None  # (N, B, P) float32, or None when position_dim == 0
    action: Tensor  # (N, B) int64
    reward: Tensor  # (N, B) float32
    next_view: Tensor  # (N, B, 4, F, F) uint8
    next_position: Tensor | None  # (N, B, P) float32, or None
    terminated: Tensor  # (N, B) bool; truncation is not termination
    from_case: Tensor  # (N, B) bool: the action came from a case (f_i of Eq. 10)


# Field name → (dtype, per-transition shape key). "view" fields have the view shape,
# "position" fields (position_dim,), scalars ().
_FIELDS: dict[str, tuple[type[np.generic], str]] = {
    "view": (np.uint8, "view"),
    "position": (np.float32, "position"),
    "action": (np.int64, "scalar"),
    "reward": (np.float32, "scalar"),
    "next_view": (np.uint8, "view"),
    "next_position": (np.float32, "position"),
    "terminated": (np.bool_, "scalar"),
    "from_case": (np.bool_, "scalar"),
}


class BatchedReplay:
    """N per-agent replay ring buffers of ``capacity`` transitions in shared ``[N, capacity, …]``
    arrays. Positions are stored as given (the DQN stores them normalised)."""

    def __init__(
        self,
        n_agents: int,
        capacity: int,
        view_shape: tuple[int, int, int],
        position_dim: int = 0,
    ) -> None:
        self.n_agents = as_int(n_agents, "n_agents", minimum=1)
        self.capacity = as_int(capacity, "capacity", minimum=1)
        if len(view_shape) != 3 or not all(
            isinstance(d, int | np.integer) and not isinstance(d, bool) and d >= 1
            for d in view_shape
        ):
            raise ValueError(f"view_shape must be three positive integers, got {view_shape!r}")
        if isinstance(position_dim, bool) or not isinstance(position_dim, int) or position_dim < 0:
            raise ValueError(f"position_dim must be an integer >= 0, got {position_dim!r}")
        self.view_shape = tuple(int(d) for d in view_shape)
        self.position_dim = position_dim
        self._shapes = {"view": self.view_shape, "position": (position_dim,), "scalar": ()}
        # np.zeros is lazily committed by the OS: an agent's memory is paid as it fills.
        self._storage: dict[str, np.ndarray] = {
            name: np.zeros((self.n_agents, self.capacity, *self._shapes[kind]), dtype=dtype)
            for name, (dtype, kind) in _FIELDS.items()
            if kind != "position" or position_dim > 0
        }
        self._next_slot = np.zeros(self.n_agents, dtype=np.int64)  # (N,) ring-buffer write index
        self._size = np.zeros(self.n_agents, dtype=np.int64)  # (N,) filled slots
        self._agent_rows = np.arange(self.n_agents)[:, None]  # (N, 1) for gathering (N, B)

    def sizes(self) -> np.ndarray:
        """Transitions held per agent, (N,) int64 (a copy)."""
        return self._size.copy()

    def min_size(self) -> int:
        """The fewest transitions any agent holds."""
        return int(self._size.min())

    def add(self, transition: Transition, agent_mask: np.ndarray) -> None:
        """Store ``transition``'s row for each agent whose ``agent_mask`` entry is True.

        Every array has leading dim N and the storage's per-transition shape; positions are
        None when ``position_dim == 0``. The data is copied into the buffer. Not validated:
        this runs every step, on data the environment and the learner already checked.
        """
        rows = np.flatnonzero(agent_mask)  # (M,) agents storing this step
        slots = self._next_slot[rows]  # (M,)
        for name, storage in self._storage.items():  # a loop over the 8 fields, not over agents
            storage[rows, slots] = getattr(transition, name)[rows]
        self._next_slot[rows] = (slots + 1) % self.capacity
        self._size[rows] = np.minimum(self._size[rows] + 1, self.capacity)

    def sample(self, batch_size: int, rng: np.random.Generator) -> ReplayBatch:
        """``batch_size`` transitions per agent, drawn uniformly with replacement from that
        agent's filled slots (one ``rng.integers`` call for all agents). Copies, not views."""
        if self._size.min() == 0:
            empty = np.flatnonzero(self._size == 0).tolist()
            raise ValueError(f"cannot sample: the replay of agents {empty} is empty")
        index = rng.integers(0, self._size[:, None], size=(self.n_agents, batch_size))  # (N, B)
        gathered = {
            name: torch.from_numpy(array[self._agent_rows, index])  # (N, B, …), a fresh copy
            for name, array in self._storage.items()
        }
        return ReplayBatch(
            view=gathered["view"],
            position=gathered.get("position"),
            action=gathered["action"],
            reward=gathered["reward"],
            next_view=gathered["next_view"],
            next_position=gathered.get("next_position"),
            terminated=gathered["terminated"],
            from_case=gathered["from_case"],
        )

    def state_dict(self) -> dict[str, Tensor]:
        """Contents and pointers as torch tensors (copies); only the filled prefix is saved."""
        filled = int(self._size.max())
        state = {
            name: torch.from_numpy(array[:, :filled].copy())
            for name, array in self._storage.items()
        }
        state["next_slot"] = torch.from_numpy(self._next_slot.copy())
        state["size"] = torch.from_numpy(self._size.copy())
        return state

    def load_state_dict(self, state: dict[str, Tensor]) -> None:
        """Restore :meth:`state_dict`'s output; ValueError (before any change) on a mismatch."""
        if not isinstance(state, dict):
            raise ValueError(f"replay state must be a dict, got {type(state).__name__}")
        expected_keys = {*self._storage, "next_slot", "size"}
        if set(state) != expected_keys:
            raise ValueError(
                f"replay state has keys {sorted(state)}, expected {sorted(expected_keys)}"
            )
        arrays = {name: _as_numpy(value, f"replay {name}") for name, value in state.items()}
        size, next_slot = arrays["size"], arrays["next_slot"]
        for name, array in (("size", size), ("next_slot", next_slot)):
            if array.shape != (self.n_agents,) or not np.issubdtype(array.dtype, np.integer):
                raise ValueError(f"replay {name} must be {self.n_agents} integers")
        if np.any(size < 0) or np.any(size > self.capacity):
            raise ValueError(f"replay size must be in [0, {self.capacity}], got {size.tolist()}")
        if np.any(next_slot < 0) or np.any(next_slot >= self.capacity):
            raise ValueError(f"replay next_slot must be in [0, {self.capacity})")
        if np.any((size < self.capacity) & (next_slot != size)):
            raise ValueError("replay next_slot must equal size for agents whose buffer is not full")
        filled = int(size.max())
        for name, storage in self._storage.items():
            shape = (self.n_agents, filled, *storage.shape[2:])
            if arrays[name].shape != shape or arrays[name].dtype != storage.dtype:
                raise ValueError(
                    f"replay {name} must be {storage.dtype} of shape {shape}, "
                    f"got {arrays[name].dtype} {arrays[name].shape}"
                )
        for name, storage in self._storage.items():
            # Slots at or beyond an agent's size are never read (they are written before they
            # are sampled), so they are left as they are rather than committing memory to zero.
            storage[:, :filled] = arrays[name]
        self._size[:] = size
        self._next_slot[:] = next_slot


def _as_numpy(value: object, name: str) -> np.ndarray:
    if not isinstance(value, Tensor):
        raise ValueError(f"{name} must be a torch tensor, got {type(value).__name__}")
    return value.numpy()
