"""The case of the paper's Eq. 3, and how an observation becomes a case's problem.

A case is ``(p_j, s_j, tv_j, d_j)``: problem, solution (action), trust value and
performance data — here the number of steps from the problem's state to the target
along the successful trajectory it came from. We add provenance (which agent produced
it, in which episode) for analysis; no rule of the paper reads it.

Problems are ``bytes`` so that a case is immutable, hashable (the exact-match index)
and cheap to share between agents without copying.

A case's size in bytes (:func:`case_bytes`, for memory and bandwidth budgets) is its problem
plus its five numeric fields at 8 bytes each (action, steps_to_go, source, episode: int64;
trust: float64), as :class:`~d2cbrl.cbr.case_base.CaseBase` stores them; the case base's own
bookkeeping (indexes, the nearest-neighbour matrix, the last-use episode) is not counted.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from d2cbrl.checks import as_float, as_int

__all__ = ["CASE_FIELD_BYTES", "Case", "case_bytes", "make_problem", "problem_bytes"]

#: Bytes of a case besides its problem: action, trust, steps_to_go, source, episode, 8 each.
CASE_FIELD_BYTES = 5 * 8


@dataclass(frozen=True, slots=True)
class Case:
    """One case of a case base (Eq. 3): ``(p_j, s_j, tv_j, d_j)`` plus provenance.

    Attributes:
        problem: the problem ``p_j``: view bytes, plus the position when global
            coordinates are observed (see :func:`make_problem`).
        action: the solution ``s_j``, an action index.
        trust: the trust value ``tv_j`` in [0, 1].
        steps_to_go: ``d_j``, steps from this state to the target along the successful
            trajectory the case came from (>= 1: a state at the target takes no action).
        source: index of the agent that produced the case.
        episode: episode in which the case was produced.
    """

    problem: bytes
    action: int
    trust: float
    steps_to_go: int
    source: int
    episode: int

    def __post_init__(self) -> None:
        """Validate the fields; numpy scalars are converted to Python numbers."""
        if not isinstance(self.problem, bytes) or not self.problem:
            raise ValueError(f"problem must be non-empty bytes, got {type(self.problem).__name__}")
        # Frozen: numpy scalars are replaced through object.__setattr__, on purpose.
        for name in ("action", "source", "episode", "steps_to_go"):
            value = getattr(self, name)
            checked = as_int(value, name, minimum=1 if name == "steps_to_go" else 0)
            if checked is not value:
                object.__setattr__(self, name, checked)
        trust = as_float(self.trust, "trust", low=0.0, high=1.0)
        if trust is not self.trust:
            object.__setattr__(self, "trust", trust)


def make_problem(
    view: npt.NDArray[np.uint8], position: npt.NDArray[np.integer] | None = None
) -> bytes:
    """The problem ``p_j`` of an observation: the view's bytes, plus the position's.

    Args:
        view: ``(4, F, F)`` uint8 egocentric view (channels obstacle, target, other
            agents, outside-grid), values 0/1.
        position: ``(2,)`` integer (row, col), only when global coordinates are observed;
            appended as two little-endian int64 (16 bytes).

    Returns:
        ``4·F·F`` bytes, or ``4·F·F + 16`` with a position. Nearest-neighbour retrieval
        reads the bytes as one uint8 per cell, so it is meant for view-only problems.
    """
    if not isinstance(view, np.ndarray) or view.dtype != np.uint8:
        raise ValueError(f"view must be a uint8 numpy array, got {getattr(view, 'dtype', view)!r}")
    if view.ndim != 3 or view.shape[1] != view.shape[2] or view.size == 0:
        raise ValueError(f"view must have shape (channels, F, F), got {view.shape}")
    problem = np.ascontiguousarray(view).tobytes()
    if position is None:
        return problem
    pos = np.asarray(position)
    if pos.shape != (2,) or not np.issubdtype(pos.dtype, np.integer):
        raise ValueError(f"position must be 2 integers (row, col), got {position!r}")
    return problem + pos.astype("<i8").tobytes()


def problem_bytes(view_channels: int, view_size: int, global_coords: bool) -> int:
    """Length of :func:`make_problem`'s problem for a ``(C, F, F)`` view: ``C·F·F`` (C = 4 on
    ShiftGrid, 3 on POGEMA: the environment's :attr:`~d2cbrl.env.EnvSpec.view_channels`),
    plus 16 (two int64) with global coordinates."""
    return view_channels * view_size * view_size + (16 if global_coords else 0)


def case_bytes(view_channels: int, view_size: int, global_coords: bool) -> int:
    """Size in bytes of one case (see the module doc): problem plus :data:`CASE_FIELD_BYTES`."""
    return problem_bytes(view_channels, view_size, global_coords) + CASE_FIELD_BYTES
