"""The communication channel of D²CBRL-DQN (Section V-C, Eqs. 8–9), with a fault model.

Eq. 8: when agent ``i`` reaches the target at step ``t`` it broadcasts its own
temporary case base. Eq. 9: every other agent ``j`` receives it at step ``t + 1``.

Faults for robustness studies (all off by default, which is the paper's perfect
broadcast): each receiver independently loses a message with probability
``drop_prob``; a receiver farther than ``range_limit`` from the sender gets nothing;
delivery is ``delay`` steps later than ``t + 1``; a message carries at most
``case_budget`` cases, those nearest the target.

Random draws (deterministic given the generator): a broadcast with ``drop_prob > 0``
draws exactly one uniform per other agent, in increasing agent order, whatever their
range; with ``drop_prob == 0`` the generator is never touched.

The channel is generic over the case type: it only reads ``steps_to_go``, and it may not
import :mod:`d2cbrl.cbr` (the two packages are independent layers).
"""

from __future__ import annotations

import typing
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Generic, Protocol

import numpy as np
import numpy.typing as npt

from d2cbrl.config import ChannelConfig

__all__ = ["Channel", "RankedCase", "apply_case_budget", "delivery_step", "in_range"]


class RankedCase(Protocol):
    """What the channel needs of a case: its distance to the target (``d_j`` of Eq. 3)."""

    @property
    def steps_to_go(self) -> int:
        """Steps from the case's state to the target."""
        ...


if typing.TYPE_CHECKING:
    # A type-checker-only default, so that an unannotated ``Channel(...)`` is
    # ``Channel[Any]``; annotate ``Channel[Case]`` for full checking.
    from typing_extensions import TypeVar

    CaseT = TypeVar("CaseT", bound=RankedCase, default=Any)
else:
    CaseT = typing.TypeVar("CaseT", bound=RankedCase)


def delivery_step(step: int, delay: int) -> int:
    """Eq. 9: a message sent at step ``t`` is received at ``t + 1`` (never at ``t``), plus
    ``delay`` extra steps under the fault model."""
    return step + 1 + delay


def in_range(
    positions: npt.NDArray[np.float64], sender: int, range_limit: float | None
) -> npt.NDArray[np.bool_]:
    """``(n_agents,)`` whether each agent is within ``range_limit`` (Euclidean, inclusive)
    of ``sender``; all True without a limit. ``positions`` is ``(n_agents, 2)``."""
    if range_limit is None:
        return np.ones(len(positions), dtype=np.bool_)
    distance = np.linalg.norm(positions - positions[sender], axis=1)  # (n_agents,)
    return distance <= range_limit


def apply_case_budget(cases: Sequence[CaseT], case_budget: int | None) -> tuple[CaseT, ...]:
    """At most ``case_budget`` cases: those with the smallest ``steps_to_go`` (nearest the
    target; ties → earlier in the message), kept in their original order."""
    if case_budget is None or len(cases) <= case_budget:
        return tuple(cases)
    ranked = sorted(range(len(cases)), key=lambda i: (cases[i].steps_to_go, i))
    return tuple(cases[i] for i in sorted(ranked[:case_budget]))


@dataclass(frozen=True, slots=True)
class _InFlight(Generic[CaseT]):
    """One message on its way to one receiver."""

    due: int
    receiver: int
    cases: tuple[CaseT, ...]


class Channel(Generic[CaseT]):
    """Broadcast of successful trajectories between ``n_agents`` agents (Eqs. 8–9).

    Args:
        n_agents: number of agents, indexed ``0 … n_agents − 1``.
        rng: generator for the drops (see the module doc for the draw pattern).
        config: the fault model (validated there): ``drop_prob`` (a message is lost,
            independently per receiver), ``delay`` (extra steps before delivery; 0: the
            next step, as the paper), ``range_limit`` (max sender–receiver distance in
            cells, None: unlimited), ``case_budget`` (max cases per message, None:
            unlimited), ``in_flight_at_end`` (what :meth:`flush` does).
    """

    def __init__(
        self, n_agents: int, *, rng: np.random.Generator, config: ChannelConfig | None = None
    ) -> None:
        config = ChannelConfig() if config is None else config
        if not isinstance(config, ChannelConfig):
            raise ValueError(f"config must be a ChannelConfig, got {type(config).__name__}")
        if isinstance(n_agents, bool) or not isinstance(n_agents, int) or n_agents < 1:
            raise ValueError(f"n_agents must be an integer >= 1, got {n_agents!r}")
        if not isinstance(rng, np.random.Generator):
            raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        self.n_agents = n_agents
        self.config = config
        self.drop_prob = config.drop_prob
        self.delay = config.delay
        self.range_limit = config.range_limit
        self.case_budget = config.case_budget
        self._rng: np.random.Generator = rng
        self._in_flight: list[_InFlight[CaseT]] = []  # in send order
        self._messages_sent: npt.NDArray[np.int64] = np.zeros(self.n_agents, dtype=np.int64)
        self._messages_received: npt.NDArray[np.int64] = np.zeros(self.n_agents, dtype=np.int64)

    def broadcast(
        self, step: int, sender: int, cases: Sequence[CaseT], positions: npt.ArrayLike
    ) -> None:
        """Eq. 8: ``sender`` reached the target at env step ``step`` and sends ``cases``.

        Every other agent gets the message at :func:`delivery_step` unless it is dropped
        or out of range. The message is a snapshot: later changes to ``cases`` or to the
        sender's memories do not reach the receivers.

        Args:
            positions: ``(n_agents, 2)`` agent positions at send time (for the range limit).
        """
        where = np.asarray(positions, dtype=np.float64)
        message = apply_case_budget(cases, self.case_budget)
        receivers = np.array([j for j in range(self.n_agents) if j != sender], dtype=np.int64)
        delivered = in_range(where, sender, self.range_limit)[receivers]  # (n_agents - 1,)
        if self.drop_prob > 0.0:
            delivered &= self._rng.random(len(receivers)) >= self.drop_prob
        due = delivery_step(step, self.delay)
        self._messages_sent[sender] += 1
        for receiver in receivers[delivered]:
            self._in_flight.append(_InFlight(due, int(receiver), message))

    def deliver(self, step: int) -> dict[int, list[CaseT]]:
        """Messages due at ``step`` (or earlier, if a step was skipped), per receiver.

        Returns:
            ``{receiver: cases}`` for receivers that got at least one message, receivers
            ascending; a receiver's cases are its messages concatenated in send order.
        """
        due_now = [message for message in self._in_flight if message.due <= step]
        if not due_now:
            return {}
        self._in_flight = [message for message in self._in_flight if message.due > step]
        return self._hand_over(due_now)

    def flush(self) -> dict[int, list[CaseT]]:
        """End of episode: every message still in flight (the last finishers' broadcasts)
        is delivered now, as :meth:`deliver` would, or — ``in_flight_at_end="drop"``, Eq. 9
        read literally — lost. Either way nothing is left in flight."""
        pending, self._in_flight = self._in_flight, []
        if self.config.in_flight_at_end == "drop":
            return {}
        return self._hand_over(pending)

    def _hand_over(self, messages: list[_InFlight[CaseT]]) -> dict[int, list[CaseT]]:
        """``{receiver: cases}`` of ``messages``, receivers ascending, cases in send order."""
        received: dict[int, list[CaseT]] = {}
        for message in messages:
            received.setdefault(message.receiver, []).extend(message.cases)
            self._messages_received[message.receiver] += 1
        return dict(sorted(received.items()))

    def clear(self) -> None:
        """Forget anything still in flight (counters are kept)."""
        self._in_flight.clear()

    @property
    def in_flight(self) -> int:
        """Number of (message, receiver) deliveries still pending."""
        return len(self._in_flight)

    @property
    def messages_sent(self) -> npt.NDArray[np.int64]:
        """``(n_agents,)`` broadcasts made by each agent since :meth:`reset_counters`
        (a broadcast counts once, however many receivers get it)."""
        return self._messages_sent.copy()

    @property
    def messages_received(self) -> npt.NDArray[np.int64]:
        """``(n_agents,)`` messages delivered to each agent since :meth:`reset_counters`."""
        return self._messages_received.copy()

    def reset_counters(self) -> None:
        """Zero :attr:`messages_sent` and :attr:`messages_received`."""
        self._messages_sent[:] = 0
        self._messages_received[:] = 0

    def __repr__(self) -> str:
        return (
            f"Channel(n_agents={self.n_agents}, drop_prob={self.drop_prob}, delay={self.delay}, "
            f"range_limit={self.range_limit}, case_budget={self.case_budget})"
        )
