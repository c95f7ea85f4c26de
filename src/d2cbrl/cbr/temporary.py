"""The two per-episode temporary memories of Section V-A (Eq. 5, Reuse).

* :class:`OwnTCB` — this episode's own executed (problem, action) pairs, loop-erased:
  revisiting a *state* erases the loop back to its earlier visit, so the memory is the
  agent's trajectory with its detours cut out, each state once, with the action of
  its last visit. ``steps_to_go`` of a pair is then its distance to the target along
  that loop-free path. "The same state" is the same cell (docs/design.md#loop-erasure): with global
  coordinates the problem holds the position, so it is the problem; without them the
  caller passes the agent's displacement since the episode start as the ``state`` key,
  since distinct cells often show identical views.
* :class:`OthersTCB` — the cases received from other agents this episode.

Both are cleared at the start of every episode.
"""

from __future__ import annotations

from collections.abc import Hashable, Iterable, Iterator

from d2cbrl.cbr.case import Case

__all__ = ["OthersTCB", "OwnTCB", "loop_erased"]


def loop_erased(
    pairs: Iterable[tuple[bytes, int]], states: Iterable[Hashable] | None = None
) -> list[tuple[bytes, int]]:
    """Chronological loop erasure of a trajectory of (problem, action) pairs.

    Each time a state recurs, everything from its earlier visit on is erased and the
    pair is appended again, so the result holds each state once, with the action of
    its last visit: ``A,B,C,B → A,B`` (B with its second action). The state of a pair is
    its problem unless ``states`` gives one key per pair. Reference version of what
    :meth:`OwnTCB.add` does incrementally.
    """
    pairs = list(pairs)
    keys = [p for p, _ in pairs] if states is None else list(states)
    path: list[tuple[Hashable, bytes, int]] = []
    for key, (problem, action) in zip(keys, pairs, strict=True):
        earlier = [i for i, (k, _, _) in enumerate(path) if k == key]
        if earlier:
            del path[earlier[0] :]
        path.append((key, problem, action))
    return [(problem, action) for _, problem, action in path]


class OwnTCB:
    """This episode's own (problem, action) pairs, loop-erased (``OwnTCB_i`` of Eq. 5)."""

    __slots__ = ("_keys", "_pairs", "_row", "t_init")

    def __init__(self, t_init: float = 0.5) -> None:
        """An empty memory whose cases will carry trust ``t_init`` (Retain's entry trust)."""
        self.t_init = t_init
        self._pairs: list[tuple[bytes, int]] = []
        self._keys: list[Hashable] = []  # the state of each pair
        self._row: dict[Hashable, int] = {}  # state -> index in _pairs

    def add(self, problem: bytes, action: int, state: Hashable | None = None) -> None:
        """Record that ``action`` was executed in ``problem`` (at ``state``, default the
        problem itself).

        A state already present erases the loop back to it (that pair and all later
        ones), then the pair is appended, so the action of the last visit is kept.
        """
        key = problem if state is None else state
        loop_start = self._row.get(key)
        if loop_start is not None:
            for erased in self._keys[loop_start:]:
                del self._row[erased]
            del self._pairs[loop_start:]
            del self._keys[loop_start:]
        self._row[key] = len(self._pairs)
        self._pairs.append((problem, action))
        self._keys.append(key)

    def to_cases(self, *, source: int, episode: int) -> list[Case]:
        """The pairs as cases with trust ``t_init``, in path order; ``steps_to_go = len − i``
        (the last pair → 1).

        Meaningful after the agent reached the target: the last pair is the step onto it.
        """
        length = len(self._pairs)
        return [
            Case(problem, action, self.t_init, length - i, source, episode)
            for i, (problem, action) in enumerate(self._pairs)
        ]

    def pairs(self) -> list[tuple[bytes, int]]:
        """A copy of the (problem, action) pairs, in path order."""
        return list(self._pairs)

    def clear(self) -> None:
        """Forget everything (start of an episode)."""
        self._pairs.clear()
        self._keys.clear()
        self._row.clear()

    def __len__(self) -> int:
        """Number of pairs on the loop-erased path."""
        return len(self._pairs)

    def __contains__(self, state: object) -> bool:
        """Whether ``state`` (a problem, when added without a state key) is on the path."""
        return state in self._row

    def __repr__(self) -> str:
        return f"OwnTCB(len={len(self)})"


class OthersTCB:
    """Cases received from other agents this episode (``OthersTCB_i`` of Eq. 5)."""

    __slots__ = ("_cases",)

    def __init__(self) -> None:
        """An empty memory."""
        self._cases: list[Case] = []

    def receive(self, cases: Iterable[Case]) -> None:
        """Append received cases, in receipt order (duplicates are kept; Retain resolves them)."""
        self._cases.extend(cases)

    def cases(self) -> list[Case]:
        """A copy of the received cases, in receipt order."""
        return list(self._cases)

    def clear(self) -> None:
        """Forget everything (start of an episode)."""
        self._cases.clear()

    def __len__(self) -> int:
        """Number of received cases."""
        return len(self._cases)

    def __iter__(self) -> Iterator[Case]:
        """The received cases, in receipt order."""
        return iter(list(self._cases))

    def __repr__(self) -> str:
        return f"OthersTCB(len={len(self)})"
