"""The paper's CBR rules (Section V-A, Eqs. 4, 6, 7) as short pure functions.

:class:`~d2cbrl.cbr.case_base.CaseBase` is only storage around these functions; a
reader can check each one against its equation.

Numerical choice (not in the paper): trust values are rounded to
:data:`TRUST_DECIMALS` decimals after every update, so that repeated ±δ steps land
exactly on the decimal grid (0.5 − 4·0.1 is then exactly 0.1, not 0.09999…) and the
comparisons with θ_min behave as in exact arithmetic.
"""

from __future__ import annotations

from collections.abc import Collection, Iterable, Mapping, Sequence

import numpy as np
import numpy.typing as npt

from d2cbrl.cbr.case import Case

__all__ = [
    "TRUST_DECIMALS",
    "bounded_mask",
    "exact_case_index",
    "merge_temporary",
    "nearest_case_index",
    "replaces_existing",
    "retained_mask",
    "revise_trust",
    "revise_trust_after_collision",
]

TRUST_DECIMALS = 12
"""Trust values are rounded to this many decimals after each Revise (see module doc)."""


def revise_trust(
    trust: float,
    *,
    reused: bool,
    success: bool,
    delta_plus: float,
    delta_minus: float,
    delta_zero: float,
) -> float:
    """Eq. 6, one case: its trust after an episode, clipped to [0, 1].

    reused & success → +δ⁺; reused & failure → −δ⁻; not reused & success → −δ⁰
    (the decay that removes rarely used cases); not reused & failure → unchanged.
    """
    if reused and success:
        revised = trust + delta_plus
    elif reused:
        revised = trust - delta_minus
    elif success:
        revised = trust - delta_zero
    else:
        return trust
    return float(np.round(np.clip(revised, 0.0, 1.0), TRUST_DECIMALS))


def revise_trust_after_collision(
    trust: float,
    *,
    reused: bool,
    success: bool,
    collided: bool,
    delta_plus: float,
    delta_minus: float,
    delta_zero: float,
) -> float:
    """Eq. 6 under ``cbr.on_collision = "distrust"`` (beyond the paper,
    docs/design.md#distrust-on-collision), one case and one agent's episode.

    A case whose action ran the agent into an obstacle this episode (``collided``) is revised
    as reused in a failed episode, −δ⁻, whatever the episode's outcome: its action is known
    wrong on the current layout even when the agent reached the target afterwards. Every
    other case is revised by Eq. 6 (:func:`revise_trust`).
    """
    if collided:
        reused, success = True, False
    return revise_trust(
        trust,
        reused=reused,
        success=success,
        delta_plus=delta_plus,
        delta_minus=delta_minus,
        delta_zero=delta_zero,
    )


def merge_temporary(own_cases: Iterable[Case], others_cases: Iterable[Case]) -> list[Case]:
    """Eq. 7: ``TCB_i = OwnTCB_i ∪ OthersTCB_i``, own cases first, then others in receipt order.

    The union keeps duplicates; :meth:`CaseBase.retain` resolves them in this order
    (one case per problem, the shorter ``steps_to_go`` wins, the earlier one on a tie).
    """
    return [*own_cases, *others_cases]


def replaces_existing(candidate_steps_to_go: int, stored_steps_to_go: int) -> bool:
    """Retain: a candidate replaces the stored case of its problem only if it "yields better
    performance", i.e. strictly fewer steps to the target (a tie keeps the stored case)."""
    return candidate_steps_to_go < stored_steps_to_go


def retained_mask(trust: npt.NDArray[np.float64], theta_min: float) -> npt.NDArray[np.bool_]:
    """Retain: which cases survive — "cases with trust below θ_min are discarded"."""
    return np.asarray(trust) >= theta_min


def bounded_mask(
    trust: npt.NDArray[np.float64], last_used: npt.NDArray[np.int64], max_cases: int
) -> npt.NDArray[np.bool_]:
    """Bounded Retain (beyond the paper, docs/design.md#bounded-memories): which cases survive a cap
    of ``max_cases``.

    While more than ``max_cases`` cases are stored, evict the lowest trust first; among equal
    trust the least recently used (smallest ``last_used``, the episode of the case's last
    reuse, else of its retention); among those the earliest inserted (lowest row). Rows are in
    insertion order, so the result keeps the ``max_cases`` best by (trust, last use, row).
    """
    n = len(trust)
    keep = np.ones(n, dtype=np.bool_)
    if n > max_cases:
        order = np.lexsort((np.arange(n), last_used, trust))  # trust first, then last use, row
        keep[order[: n - max_cases]] = False
    return keep


def exact_case_index(
    rows: Mapping[bytes, int],
    trust: npt.NDArray[np.float64],
    problem: bytes,
    theta_min: float,
    barred: Collection[int] = (),
) -> int | None:
    """Eq. 4 with global coordinates: the row of the case whose problem equals ``problem``
    exactly, if its trust is >= θ_min and its row is not ``barred``; else None. O(1):
    ``rows`` maps problem → row.

    ``barred``: rows the agent may not retrieve (``cbr.on_collision = "distrust"``, beyond the
    paper); no other case matches exactly, so a barred hit is None (the DQN decides)."""
    row = rows.get(problem)
    if row is None or trust[row] < theta_min or row in barred:
        return None
    return row


def nearest_case_index(
    matrix: npt.NDArray[np.float32],
    sq_norms: npt.NDArray[np.float32],
    trust: npt.NDArray[np.float64],
    query: npt.NDArray[np.float32],
    theta_min: float,
    epsilon_d: float,
    *,
    ties_to_trust: bool = True,
    barred: Sequence[int] = (),
) -> int | None:
    """Eq. 4 without global coordinates: trust-filtered nearest neighbour within ε_d.

    ``argmin_{c: tv_c >= θ_min} ‖query − p_c‖``, returned only if that distance is
    strictly below ε_d. Equal distances go to the higher trust ("the most reliable case
    within a distance threshold", Section V-A), then to the lowest row (the earliest
    inserted case); ``ties_to_trust=False`` skips the trust step. Rows in ``barred``
    (``cbr.on_collision = "distrust"``, beyond the paper) are left out like untrusted ones:
    the answer is then the nearest case that is not barred, if within ε_d.

    Args:
        matrix: ``(n_cases, problem_size)`` float32 problems, one row per case.
        sq_norms: ``(n_cases,)`` float32 ``‖p_c‖²`` of the rows.
        trust: ``(n_cases,)`` trust values.
        query: ``(problem_size,)`` float32 problem of the current observation.

    The squared distances come from ``‖q‖² + ‖p‖² − 2·p·q`` (one matrix–vector product)
    and are compared with ε_d² (no square root). On 0/1 views every term is a small
    integer, exact in float32, so the comparison is exact.
    """
    if matrix.shape[0] == 0:
        return None
    sq_dist = sq_norms - 2.0 * (matrix @ query)  # (n_cases,)
    sq_dist += np.float32(query @ query)
    sq_dist[trust < theta_min] = np.inf
    if len(barred):
        sq_dist[list(barred)] = np.inf
    row = int(np.argmin(sq_dist))  # first minimum: the earliest inserted case
    if not sq_dist[row] < epsilon_d * epsilon_d:
        return None
    if ties_to_trust:
        tied = np.flatnonzero(sq_dist == sq_dist[row])  # (n_tied,) ascending rows
        row = int(tied[np.argmax(trust[tied])])  # first maximum: the oldest of the most trusted
    return row
