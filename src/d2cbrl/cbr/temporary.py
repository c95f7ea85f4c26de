"""The two per-episode temporary memories of Section V-A (Eq. 5, Reuse).

* :class:`OwnTCB` — this episode's own executed (problem, action) pairs, loop-erased:
  revisiting a problem erases the loop back to its earlier visit, so the memory is the
  agent's trajectory with its detours cut out, each problem once, with the action of
  its last visit. ``steps_to_go`` of a pair is then its distance to the target along
  that loop-free path.
* :class:`OthersTCB` — the cases received from other agents this episode.

Both are cleared at the start of every episode.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator

from d2cbrl.cbr._checks import as_int
from d2cbrl.cbr.case import Case

__all__ = ["OthersTCB", "OwnTCB", "loop_erased"]


def loop_erased(pairs: Iterable[tuple[bytes, int]]) -> list[tuple[bytes, int]]:
    """Chronological loop erasure of a trajectory of (problem, action) pairs.

    Each time a problem recurs, everything from its earlier visit on is erased and the
    pair is appended again, so the result holds each problem once, with the action of
    its last visit: ``A,B,C,B → A,B`` (B with its second action). Reference version of
    what :meth:`OwnTCB.add` does incrementally.
    """
    path: list[tuple[bytes, int]] = []
    for problem, action in pairs:
        earlier = [i for i, (p, _) in enumerate(path) if p == problem]
        if earlier:
            del path[earlier[0] :]
        path.append((problem, action))
    return path


class OwnTCB:
    """This episode's own (problem, action) pairs, loop-erased (``OwnTCB_i`` of Eq. 5)."""

    __slots__ = ("_pairs", "_problem_size", "_row")

    def __init__(self) -> None:
        """An empty memory."""
        self._pairs: list[tuple[bytes, int]] = []
        self._row: dict[bytes, int] = {}  # problem -> index in _pairs
        self._problem_size: int | None = None  # fixed by the first add after a clear

    def add(self, problem: bytes, action: int) -> None:
        """Record that ``action`` was executed in ``problem``.

        A problem already present erases the loop back to it (that pair and all later
        ones), then the pair is appended, so the action of the last visit is kept.
        """
        if not isinstance(problem, bytes) or not problem:
            raise ValueError(f"problem must be non-empty bytes, got {type(problem).__name__}")
        if self._problem_size is not None and len(problem) != self._problem_size:
            raise ValueError(
                f"problem has {len(problem)} bytes, earlier problems have {self._problem_size}"
            )
        action = as_int(action, "action", minimum=0)
        loop_start = self._row.get(problem)
        if loop_start is not None:
            for erased, _ in self._pairs[loop_start:]:
                del self._row[erased]
            del self._pairs[loop_start:]
        self._problem_size = len(problem)
        self._row[problem] = len(self._pairs)
        self._pairs.append((problem, action))

    def to_cases(self, *, trust: float, source: int, episode: int) -> list[Case]:
        """The pairs as cases, in path order; ``steps_to_go = len − i`` (the last pair → 1).

        Meaningful after the agent reached the target: the last pair is the step onto it.
        """
        length = len(self._pairs)
        return [
            Case(problem, action, trust, length - i, source, episode)
            for i, (problem, action) in enumerate(self._pairs)
        ]

    def pairs(self) -> list[tuple[bytes, int]]:
        """A copy of the (problem, action) pairs, in path order."""
        return list(self._pairs)

    def clear(self) -> None:
        """Forget everything (start of an episode)."""
        self._pairs.clear()
        self._row.clear()
        self._problem_size = None

    def __len__(self) -> int:
        """Number of pairs on the loop-erased path."""
        return len(self._pairs)

    def __contains__(self, problem: object) -> bool:
        """Whether ``problem`` is on the loop-erased path."""
        return problem in self._row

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
        received = list(cases)
        for case in received:  # validate all before storing any
            if not isinstance(case, Case):
                raise ValueError(f"cases must be Case objects, got {type(case).__name__}")
        self._cases.extend(received)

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
