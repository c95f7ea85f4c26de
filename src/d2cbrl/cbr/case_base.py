"""The persistent case base ``CB_i`` and its Retrieve / Revise / Retain (Section V-A).

The rules themselves are the pure functions of :mod:`d2cbrl.cbr.rules`; this module is
the storage that makes them fast:

* cases live in parallel arrays in insertion order (row ``i`` = ``i``-th oldest case),
  plus a dict ``problem bytes → row`` for O(1) exact match and "one case per problem";
* without global coordinates, a contiguous float32 matrix of all problems and their
  squared norms, grown by capacity doubling and appended to incrementally, so that
  nearest-neighbour retrieval is one matrix–vector product;
* removals compact every array in place, preserving insertion order.

Bounded memories (beyond the paper, docs/design.md#bounded-memories): with ``config.max_cases = K``
Retain ends by
evicting cases until at most K remain (:func:`~d2cbrl.cbr.rules.bounded_mask`: lowest trust
first, then least recently used, then oldest), so the base holds ≤ K cases after every Retain.
A case's *last use* is the latest episode whose Revise listed it as reused (its action was
executed in that episode, after Retrieve returned it); a case never reused since it was
retained — entered, or was replaced by a better candidate — counts from its retention
episode, the ``episode`` of the case that was retained. Evictions compact the arrays, the
matrix and the exact-match index like any other removal. Unbounded (the default), nothing
of this runs and the base behaves exactly as before.
"""

from __future__ import annotations

from collections.abc import Collection, Iterable
from typing import Any

import numpy as np
import numpy.typing as npt

from d2cbrl.cbr.case import CASE_FIELD_BYTES, Case
from d2cbrl.cbr.rules import (
    bounded_mask,
    exact_case_index,
    nearest_case_index,
    replaces_existing,
    retained_mask,
    revise_trust_after_collision,
)
from d2cbrl.config import CBRConfig

__all__ = ["ADDED", "IGNORED", "REPLACED", "CaseBase"]

#: What :meth:`CaseBase.retain` did with each candidate (before θ_min and the bound remove
#: cases): not stored (its problem was stored with as few steps to go), added as a new
#: problem, or replaced the stored case of its problem.
IGNORED, ADDED, REPLACED = 0, 1, 2

_INITIAL_CAPACITY = 64
_STATE_VERSION = 2  # 2: + max_cases and last_used (bounded memories); a version 1 state still loads
_HYPERPARAMETERS = (
    "theta_min",
    "epsilon_d",
    "t_init",
    "delta_plus",
    "delta_minus",
    "delta_zero",
    "max_cases",
)
# state_dict array entries: name -> dtype (all shaped (n_cases,) except problems).
_STATE_ARRAYS: dict[str, type[np.generic]] = {
    "problems": np.uint8,
    "action": np.int64,
    "trust": np.float64,
    "steps_to_go": np.int64,
    "source": np.int64,
    "episode": np.int64,
    "last_used": np.int64,
}


def _sq_norms(problems: npt.NDArray[np.uint8]) -> npt.NDArray[np.float32]:
    """``(n,)`` squared norms of uint8 problems, summed exactly in int64 (order-independent,
    so incremental appends and a rebuild from a state_dict give identical values)."""
    return (problems.astype(np.int64) ** 2).sum(axis=-1).astype(np.float32)


class CaseBase:
    """A persistent case base: at most one case per problem, in insertion order.

    Args:
        problem_size: length in bytes of every problem.
        exact: True with global coordinates (Eq. 4 exact match), False for the
            trust-filtered nearest neighbour within ``config.epsilon_d``.
        config: θ_min, ε_d, t_init, δ⁺, δ⁻, δ⁰ and the retrieval tie rule (validated there).
    """

    def __init__(self, problem_size: int, *, exact: bool, config: CBRConfig | None = None) -> None:
        config = CBRConfig() if config is None else config
        if not isinstance(config, CBRConfig):
            raise ValueError(f"config must be a CBRConfig, got {type(config).__name__}")
        if isinstance(problem_size, bool) or not isinstance(problem_size, int) or problem_size < 1:
            raise ValueError(f"problem_size must be an integer >= 1, got {problem_size!r}")
        if not isinstance(exact, bool):
            raise ValueError(f"exact must be a bool, got {exact!r}")
        self.problem_size = problem_size
        self.exact = exact
        self.config = config
        self.theta_min = config.theta_min
        self.epsilon_d = config.epsilon_d
        self.t_init = config.t_init
        self.max_cases = config.max_cases
        self._allocate(_INITIAL_CAPACITY)

    # ------------------------------------------------------------------ storage

    def _allocate(self, capacity: int) -> None:
        """Empty storage with room for ``capacity`` cases."""
        self._n = 0
        self._problems: list[bytes] = []  # row -> problem
        self._rows: dict[bytes, int] = {}  # problem -> row
        self._action = np.zeros(capacity, dtype=np.int64)
        self._trust = np.zeros(capacity, dtype=np.float64)
        self._steps_to_go = np.zeros(capacity, dtype=np.int64)
        self._source = np.zeros(capacity, dtype=np.int64)
        self._episode = np.zeros(capacity, dtype=np.int64)
        self._last_used = np.zeros(capacity, dtype=np.int64)  # episode of last reuse/retention
        # Only nearest-neighbour retrieval needs the problems as vectors.
        matrix_rows = 0 if self.exact else capacity
        self._matrix = np.zeros((matrix_rows, self.problem_size), dtype=np.float32)
        self._sq_norms = np.zeros(matrix_rows, dtype=np.float32)

    def _grow(self) -> None:
        """Double the capacity (amortised O(1) appends)."""
        capacity = 2 * len(self._action)

        def grown(array: npt.NDArray[Any]) -> npt.NDArray[Any]:
            if len(array) == 0:  # the exact-mode matrix stays empty
                return array
            bigger = np.zeros((capacity, *array.shape[1:]), dtype=array.dtype)
            bigger[: self._n] = array[: self._n]
            return bigger

        self._action, self._trust = grown(self._action), grown(self._trust)
        self._steps_to_go, self._source = grown(self._steps_to_go), grown(self._source)
        self._episode, self._last_used = grown(self._episode), grown(self._last_used)
        self._matrix, self._sq_norms = grown(self._matrix), grown(self._sq_norms)

    def _write(self, row: int, case: Case) -> None:
        """Store ``case``'s solution and provenance in ``row``, with trust t_init, retained
        (so last used) in ``case.episode``."""
        self._action[row] = case.action
        self._trust[row] = self.t_init
        self._steps_to_go[row] = case.steps_to_go
        self._source[row] = case.source
        self._episode[row] = case.episode
        self._last_used[row] = case.episode

    def _append(self, case: Case) -> None:
        """Insert ``case`` as the newest row."""
        if self._n == len(self._action):
            self._grow()
        row = self._n
        self._write(row, case)
        if not self.exact:
            cells = np.frombuffer(case.problem, dtype=np.uint8)
            self._matrix[row] = cells
            self._sq_norms[row] = _sq_norms(cells)
        self._problems.append(case.problem)
        self._rows[case.problem] = row
        self._n += 1

    def _keep_rows(self, keep: npt.NDArray[np.bool_]) -> None:
        """Drop the rows where ``keep`` is False, compacting in insertion order."""
        kept = np.flatnonzero(keep)
        n_kept = len(kept)
        arrays = (
            self._action,
            self._trust,
            self._steps_to_go,
            self._source,
            self._episode,
            self._last_used,
        )
        for array in arrays:
            array[:n_kept] = array[kept]  # fancy indexing copies first: overlap is safe
        if not self.exact:
            self._matrix[:n_kept] = self._matrix[kept]
            self._sq_norms[:n_kept] = self._sq_norms[kept]
        self._problems = [self._problems[row] for row in kept]
        self._rows = {problem: row for row, problem in enumerate(self._problems)}
        self._n = n_kept

    def _case_at(self, row: int) -> Case:
        """The case stored in ``row``."""
        return Case(
            problem=self._problems[row],
            action=int(self._action[row]),
            trust=float(self._trust[row]),
            steps_to_go=int(self._steps_to_go[row]),
            source=int(self._source[row]),
            episode=int(self._episode[row]),
        )

    def _check_problem(self, problem: object, name: str) -> None:
        """ValueError unless ``problem`` is ``problem_size`` bytes."""
        if not isinstance(problem, bytes):
            raise ValueError(f"{name} must be bytes, got {type(problem).__name__}")
        if len(problem) != self.problem_size:
            raise ValueError(
                f"{name} has {len(problem)} bytes, this case base stores {self.problem_size}"
            )

    # ------------------------------------------------------------------ the CBR cycle

    def retrieve(self, problem: bytes, barred: Collection[bytes] = ()) -> Case | None:
        """Retrieve (Eq. 4): the case to reuse for ``problem``, or None.

        Exact mode: the case with exactly this problem, if trusted (trust >= θ_min).
        Nearest mode: among trusted cases, the nearest (Euclidean) to ``problem``, if
        closer than ε_d; ties go to the more trusted, then the earliest inserted case.
        Stored problems in ``barred`` are never returned (``cbr.on_collision = "distrust"``,
        beyond the paper): the answer is the one among the others.
        """
        n = self._n
        rows = [self._rows[p] for p in barred if p in self._rows] if barred else ()
        # Also right in nearest mode: problems are unique, so an exact hit is the one
        # case at distance 0 — the unique nearest — and the scan can be skipped.
        row = exact_case_index(self._rows, self._trust, problem, self.theta_min, rows)
        if row is None and not self.exact:
            query = np.frombuffer(problem, dtype=np.uint8).astype(np.float32)  # (problem_size,)
            row = nearest_case_index(
                self._matrix[:n],
                self._sq_norms[:n],
                self._trust[:n],
                query,
                self.theta_min,
                self.epsilon_d,
                ties_to_trust=self.config.retrieval_ties == "trust",
                barred=rows,
            )
        return None if row is None else self._case_at(row)

    def revise(
        self,
        reused: Collection[bytes],
        success: bool,
        *,
        episode: int | None = None,
        collided: Collection[bytes] = (),
    ) -> None:
        """Revise (Eq. 6) every stored case with one agent's episode outcome.

        Args:
            reused: problems (as stored, i.e. ``Case.problem`` of retrieved cases) whose
                action was executed this episode. Problems no longer in the base (e.g.
                removed by an earlier Retain of a shared base) are ignored.
            success: whether that agent reached the target.
            episode: the episode being revised: the reused cases' last use (for a bounded
                base's eviction; required when ``max_cases`` is set).
            collided: problems of reused cases whose action ran that agent into an obstacle
                (``cbr.on_collision = "distrust"``, beyond the paper): revised as reused in a
                failed episode (:func:`~d2cbrl.cbr.rules.revise_trust_after_collision`).
        """
        if episode is None and self.max_cases is not None:
            raise ValueError("revise needs the episode when the case base is bounded (max_cases)")
        reused_rows = {self._rows[p] for p in reused if p in self._rows}
        if episode is not None:
            for row in reused_rows:
                self._last_used[row] = max(int(self._last_used[row]), episode)
        collided_rows = {self._rows[p] for p in collided if p in self._rows}
        c = self.config
        for row in range(self._n):
            self._trust[row] = revise_trust_after_collision(
                float(self._trust[row]),
                reused=row in reused_rows,
                success=success,
                collided=row in collided_rows,
                delta_plus=c.delta_plus,
                delta_minus=c.delta_minus,
                delta_zero=c.delta_zero,
            )

    def retain(self, candidates: Iterable[Case]) -> npt.NDArray[np.int8]:
        """Retain: store candidates (one case per problem), then drop untrusted cases; return
        what happened to each candidate, in order (:data:`IGNORED`, :data:`ADDED` or
        :data:`REPLACED`).

        Candidates are processed in order (build them with
        :func:`~d2cbrl.cbr.rules.merge_temporary`, Eq. 7). A new problem enters with
        trust t_init (the candidate's own trust is ignored). A stored problem is replaced
        — action, steps_to_go, provenance, and trust reset to t_init, keeping its place
        in insertion order — only by a candidate with strictly smaller steps_to_go.
        Then every case with trust < θ_min is removed; finally, with ``max_cases`` set,
        cases are evicted down to ``max_cases`` (:func:`~d2cbrl.cbr.rules.bounded_mask`).
        """
        outcomes: list[int] = []
        for candidate in candidates:
            row = self._rows.get(candidate.problem)
            if row is None:
                self._append(candidate)
                outcomes.append(ADDED)
            elif replaces_existing(candidate.steps_to_go, int(self._steps_to_go[row])):
                self._write(row, candidate)
                outcomes.append(REPLACED)
            else:
                outcomes.append(IGNORED)
        keep = retained_mask(self._trust[: self._n], self.theta_min)
        if not keep.all():
            self._keep_rows(keep)
        if self.max_cases is not None and self._n > self.max_cases:
            self._keep_rows(
                bounded_mask(self._trust[: self._n], self._last_used[: self._n], self.max_cases)
            )
        return np.array(outcomes, dtype=np.int8)

    # ------------------------------------------------------------------ inspection

    def get(self, problem: bytes) -> Case | None:
        """The stored case of exactly this problem, whatever its trust, or None."""
        self._check_problem(problem, "problem")
        row = self._rows.get(problem)
        return None if row is None else self._case_at(row)

    def last_used(self, problem: bytes) -> int | None:
        """The episode of the stored case's last use (see the module doc), or None."""
        self._check_problem(problem, "problem")
        row = self._rows.get(problem)
        return None if row is None else int(self._last_used[row])

    def produced_before(self, episode: int) -> int:
        """Stored cases produced before ``episode`` (their ``Case.episode`` is earlier)."""
        return int(np.count_nonzero(self._episode[: self._n] < episode))

    def produced_by_others(self, agent: int) -> int:
        """Stored cases produced by an agent other than ``agent`` (``Case.source``)."""
        return int(np.count_nonzero(self._source[: self._n] != agent))

    def mean_trust(self, agent: int) -> tuple[float, float]:
        """Mean trust of the stored cases ``agent`` produced and of those another agent
        produced (``Case.source``); 0.0 for a kind the base holds none of."""
        trust, own = self._trust[: self._n], self._source[: self._n] == agent
        return (
            float(trust[own].mean()) if own.any() else 0.0,
            float(trust[~own].mean()) if (~own).any() else 0.0,
        )

    def nbytes(self) -> int:
        """The stored cases' size in bytes (:func:`~d2cbrl.cbr.case.case_bytes`: problem plus
        :data:`~d2cbrl.cbr.case.CASE_FIELD_BYTES` per case)."""
        return self._n * (self.problem_size + CASE_FIELD_BYTES)

    def cases(self) -> list[Case]:
        """All stored cases, oldest first."""
        return [self._case_at(row) for row in range(self._n)]

    def __len__(self) -> int:
        """Number of stored cases."""
        return self._n

    def __contains__(self, problem: object) -> bool:
        """Whether a case with exactly this problem is stored."""
        return problem in self._rows

    def __repr__(self) -> str:
        mode = "exact" if self.exact else f"nearest, epsilon_d={self.epsilon_d}"
        return f"CaseBase(len={self._n}, problem_size={self.problem_size}, {mode})"

    # ------------------------------------------------------------------ checkpoints

    def state_dict(self) -> dict[str, Any]:
        """Everything needed to restore the base: numpy arrays and Python primitives only.

        Arrays: ``problems`` ``(n_cases, problem_size)`` uint8; ``action``, ``steps_to_go``,
        ``source``, ``episode``, ``last_used`` ``(n_cases,)`` int64; ``trust`` ``(n_cases,)``
        float64.
        """
        n = self._n
        problems = np.frombuffer(b"".join(self._problems), dtype=np.uint8)
        state: dict[str, Any] = {
            "version": _STATE_VERSION,
            "problem_size": self.problem_size,
            "exact": self.exact,
            **{name: getattr(self.config, name) for name in _HYPERPARAMETERS},
            "problems": problems.reshape(n, self.problem_size).copy(),
            "action": self._action[:n].copy(),
            "trust": self._trust[:n].copy(),
            "steps_to_go": self._steps_to_go[:n].copy(),
            "source": self._source[:n].copy(),
            "episode": self._episode[:n].copy(),
            "last_used": self._last_used[:n].copy(),
        }
        return state

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore from :meth:`state_dict`; the base's configuration must match.

        Raises ValueError (before changing anything) on missing or unknown keys, a
        different configuration, or arrays of the wrong dtype, shape or values.
        """
        if not isinstance(state, dict):
            raise ValueError(f"state must be a dict, got {type(state).__name__}")
        state = _upgraded(state)
        expected = {"version", "problem_size", "exact", *_HYPERPARAMETERS, *_STATE_ARRAYS}
        if missing := sorted(expected - state.keys()):
            raise ValueError(f"state_dict is missing {missing}")
        if unknown := sorted(state.keys() - expected):
            raise ValueError(f"state_dict has unknown keys {unknown}")
        if state["version"] != _STATE_VERSION:
            raise ValueError(f"state_dict version {state['version']!r} is not {_STATE_VERSION}")
        for name in ("problem_size", "exact", *_HYPERPARAMETERS):
            mine = getattr(self.config if name in _HYPERPARAMETERS else self, name)
            if state[name] != mine:
                raise ValueError(
                    f"state_dict has {name}={state[name]!r}, this case base has {mine!r}"
                )
        for name, dtype in _STATE_ARRAYS.items():
            array = state[name]
            if not isinstance(array, np.ndarray) or array.dtype != dtype:
                raise ValueError(
                    f"state_dict[{name!r}] must be a numpy {np.dtype(dtype)} array, "
                    f"got {getattr(array, 'dtype', type(array).__name__)}"
                )
        problems = state["problems"]
        if problems.ndim != 2 or problems.shape[1] != self.problem_size:
            raise ValueError(
                f"state_dict['problems'] must have shape (n_cases, {self.problem_size}), "
                f"got {problems.shape}"
            )
        n = problems.shape[0]
        for name in ("action", "trust", "steps_to_go", "source", "episode", "last_used"):
            if state[name].shape != (n,):
                raise ValueError(
                    f"state_dict[{name!r}] must have shape ({n},), got {state[name].shape}"
                )
        trust = state["trust"]
        if not np.all((trust >= 0.0) & (trust <= 1.0)):  # also rejects NaN
            raise ValueError("state_dict['trust'] must lie in [0, 1]")
        minimums = (("action", 0), ("steps_to_go", 1), ("source", 0), ("episode", 0))
        for name, minimum in (*minimums, ("last_used", 0)):
            if n and state[name].min() < minimum:
                raise ValueError(f"state_dict[{name!r}] must be >= {minimum}")
        problem_list = [row.tobytes() for row in problems]
        if len(set(problem_list)) != n:
            raise ValueError("state_dict['problems'] must not repeat a problem")

        self._allocate(max(_INITIAL_CAPACITY, 1 << (n - 1).bit_length()))
        self._action[:n] = state["action"]
        self._trust[:n] = trust
        self._steps_to_go[:n] = state["steps_to_go"]
        self._source[:n] = state["source"]
        self._episode[:n] = state["episode"]
        self._last_used[:n] = state["last_used"]
        if not self.exact:
            self._matrix[:n] = problems  # cast to float32 on assignment
            self._sq_norms[:n] = _sq_norms(problems)
        self._problems = problem_list
        self._rows = {problem: row for row, problem in enumerate(problem_list)}
        self._n = n


def _upgraded(state: dict[str, Any]) -> dict[str, Any]:
    """A version 1 state (before bounded memories) as version 2: unbounded, and every case
    last used when it was retained. Other states are returned as they are."""
    if state.get("version") != 1 or "episode" not in state:
        return state
    return {
        **state,
        "version": _STATE_VERSION,
        "max_cases": None,
        "last_used": np.array(state["episode"], copy=True),
    }
