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


def _positive_int(value: object, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or int(value) < 1:
        raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
    return int(value)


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
        self.n_agents = _positive_int(n_agents, "n_agents")
        self.capacity = _positive_int(capacity, "capacity")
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

    def _checked(self, name: str, value: object) -> np.ndarray | None:
        """``value`` as an (N, …) array of field ``name``'s dtype, or ValueError naming it."""
        dtype, kind = _FIELDS[name]
        if kind == "position" and self.position_dim == 0:
            if value is not None:
                raise ValueError(f"{name} must be None when position_dim == 0")
            return None
        if value is None:
            raise ValueError(f"{name} is required (position_dim={self.position_dim})")
        array = np.asarray(value)
        expected = (self.n_agents, *self._shapes[kind])
        if array.shape != expected:
            raise ValueError(f"{name} must have shape {expected}, got {array.shape}")
        if dtype is np.int64 and not np.issubdtype(array.dtype, np.integer):
            raise ValueError(f"{name} must hold integers, got dtype {array.dtype}")
        if dtype is np.bool_ and array.dtype != np.bool_:
            raise ValueError(f"{name} must be a bool array, got dtype {array.dtype}")
        if dtype is np.uint8 and array.dtype != np.uint8:
            raise ValueError(f"{name} must be a uint8 array, got dtype {array.dtype}")
        if dtype is np.float32 and not np.all(np.isfinite(array)):
            raise ValueError(f"{name} must be finite")
        return array

    def add(
        self,
        agent_mask: np.ndarray,
        view: np.ndarray,
        position: np.ndarray | None,
        action: np.ndarray,
        reward: np.ndarray,
        next_view: np.ndarray,
        next_position: np.ndarray | None,
        terminated: np.ndarray,
        from_case: np.ndarray,
    ) -> None:
        """Store one transition for each agent whose ``agent_mask`` entry is True.

        Every array has leading dim N (rows of masked-out agents are ignored); positions are
        None when ``position_dim == 0``. The data is copied into the buffer.
        """
        mask = np.asarray(agent_mask)
        if mask.shape != (self.n_agents,) or mask.dtype != np.bool_:
            raise ValueError(
                f"agent_mask must be a bool array of shape ({self.n_agents},), "
                f"got {mask.dtype} {mask.shape}"
            )
        given = {
            "view": view,
            "position": position,
            "action": action,
            "reward": reward,
            "next_view": next_view,
            "next_position": next_position,
            "terminated": terminated,
            "from_case": from_case,
        }
        checked = {name: self._checked(name, value) for name, value in given.items()}  # all first
        rows = np.flatnonzero(mask)  # (M,) agents storing this step
        slots = self._next_slot[rows]  # (M,)
        for name, array in checked.items():  # a loop over the 8 fields, not over agents
            if array is not None:
                self._storage[name][rows, slots] = array[rows]
        self._next_slot[rows] = (slots + 1) % self.capacity
        self._size[rows] = np.minimum(self._size[rows] + 1, self.capacity)

    def sample(self, batch_size: int, rng: np.random.Generator) -> ReplayBatch:
        """``batch_size`` transitions per agent, drawn uniformly with replacement from that
        agent's filled slots (one ``rng.integers`` call for all agents). Copies, not views."""
        batch_size = _positive_int(batch_size, "batch_size")
        if np.any(self._size == 0):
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
