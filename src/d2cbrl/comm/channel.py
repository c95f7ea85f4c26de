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

import numbers
import typing
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Generic, Protocol

import numpy as np
import numpy.typing as npt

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


def _check_int(value: object, name: str, *, minimum: int, maximum: int | None = None) -> int:
    """``value`` as a Python int in ``[minimum, maximum]``, or ValueError naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    as_python_int = int(value)
    if as_python_int < minimum or (maximum is not None and as_python_int > maximum):
        upper = "" if maximum is None else f" and <= {maximum}"
        raise ValueError(f"{name} must be >= {minimum}{upper}, got {as_python_int}")
    return as_python_int


class Channel(Generic[CaseT]):
    """Broadcast of successful trajectories between ``n_agents`` agents (Eqs. 8–9).

    Args:
        n_agents: number of agents, indexed ``0 … n_agents − 1``.
        rng: generator for the drops (see the module doc for the draw pattern).
        drop_prob: probability that a message is lost, independently per receiver.
        delay: extra steps before delivery (0: received at the next step, as the paper).
        range_limit: maximum sender–receiver distance in cells, or None (unlimited).
        case_budget: maximum cases per message, or None (unlimited).
    """

    def __init__(
        self,
        n_agents: int,
        *,
        rng: np.random.Generator,
        drop_prob: float = 0.0,
        delay: int = 0,
        range_limit: float | None = None,
        case_budget: int | None = None,
    ) -> None:
        self.n_agents: int = _check_int(n_agents, "n_agents", minimum=1)
        if not isinstance(rng, np.random.Generator):
            raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        if (
            isinstance(drop_prob, bool)
            or not isinstance(drop_prob, numbers.Real)
            or not 0.0 <= drop_prob <= 1.0
        ):
            raise ValueError(f"drop_prob must be a number in [0, 1], got {drop_prob!r}")
        if range_limit is not None and (
            isinstance(range_limit, bool)
            or not isinstance(range_limit, numbers.Real)
            or not range_limit > 0.0  # also rejects NaN
        ):
            raise ValueError(f"range_limit must be a number > 0 or None, got {range_limit!r}")
        self.delay: int = _check_int(delay, "delay", minimum=0)
        self.case_budget: int | None = (
            None if case_budget is None else _check_int(case_budget, "case_budget", minimum=1)
        )
        self.drop_prob: float = float(drop_prob)
        self.range_limit: float | None = None if range_limit is None else float(range_limit)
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
        step = _check_int(step, "step", minimum=0)
        sender = _check_int(sender, "sender", minimum=0, maximum=self.n_agents - 1)
        if isinstance(cases, str | bytes) or not isinstance(cases, Sequence):
            raise ValueError(f"cases must be a sequence of cases, got {type(cases).__name__}")
        for case in cases:
            steps_to_go = getattr(case, "steps_to_go", None)
            if isinstance(steps_to_go, bool) or not isinstance(steps_to_go, numbers.Integral):
                raise ValueError(f"cases must have an integer steps_to_go, got {case!r}")
        where = np.asarray(positions, dtype=np.float64) if _is_numeric(positions) else None
        if where is None or where.shape != (self.n_agents, 2) or not np.isfinite(where).all():
            raise ValueError(
                f"positions must be finite numbers of shape ({self.n_agents}, 2), got {positions!r}"
            )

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
        step = _check_int(step, "step", minimum=0)
        due_now = [message for message in self._in_flight if message.due <= step]
        if not due_now:
            return {}
        self._in_flight = [message for message in self._in_flight if message.due > step]
        received: dict[int, list[CaseT]] = {}
        for message in due_now:
            received.setdefault(message.receiver, []).extend(message.cases)
            self._messages_received[message.receiver] += 1
        return dict(sorted(received.items()))

    def clear(self) -> None:
        """End of episode: messages still in flight are lost (counters are kept)."""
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


def _is_numeric(values: object) -> bool:
    """Whether ``values`` converts to a real-valued numpy array (bools excluded)."""
    try:
        array = np.asarray(values)
    except (TypeError, ValueError):
        return False
    return array.dtype.kind in "iuf"
