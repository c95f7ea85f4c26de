"""What becomes of received cases, and the failures no case took part in (d2cbrl.metrics.received),
on hand-made rows."""

import pytest

from d2cbrl import metrics
from d2cbrl.episodes import SCHEMAS
from episode_rows import make_row


def _rows() -> list[dict]:
    """Two agents, two episodes. Agent 1 receives 6 cases then 4 (3 and 1 added, 2 and 0
    replacing a stored one); its case steps: 4 of 8 on received cases, then 0 of 2. It holds
    received cases in both episodes (trust 0.4, then 0.6) and own cases in the first only
    (trust 0.7); agent 0 holds only its own (0.5, 0.3)."""
    return [
        make_row(0, 0, success=1, n_case=0, case_base_size=3, own_cases_trust=0.5),
        make_row(0, 1, success=0, n_case=8, n_case_received=4, cases_received=6,
                 received_added=3, received_replaced=2, case_base_size=5,
                 received_cases_held=3, own_cases_trust=0.7, received_cases_trust=0.4),
        make_row(1, 0, success=0, n_case=0, case_base_size=2, own_cases_trust=0.3),
        make_row(1, 1, success=0, n_case=2, cases_received=4, received_added=1,
                 case_base_size=4, received_cases_held=4, received_cases_trust=0.6),
    ]  # fmt: skip


def test_received_cases_of_a_run() -> None:
    summary = metrics.received_cases(_rows())
    assert summary == metrics.ReceivedCases(
        received=10 / 4,
        added_share=4 / 10,
        replaced_share=2 / 10,
        step_share=4 / 10,
        received_trust=pytest.approx(0.5),  # (0.4 + 0.6) / 2: the rows that hold any
        own_trust=pytest.approx(
            0.5
        ),  # (0.5 + 0.7 + 0.3) / 3: agent 1 holds none of its own at the end
    )


def test_received_cases_without_a_denominator_and_of_older_tables() -> None:
    quiet = [make_row(0, 0, n_case=0, case_base_size=0), make_row(0, 1, n_case=0)]
    assert metrics.received_cases(quiet) == metrics.ReceivedCases(0.0, None, None, None, None, None)
    before = SCHEMAS[-2]  # the schema before these columns
    assert metrics.received_cases([make_row(0, 0, schema=before)]) is None


def test_case_free_agent_episodes_their_success_and_share_of_failures() -> None:
    # agent 0 used no case in both episodes (won one, lost one); agent 1 used cases and lost both
    assert metrics.case_free(_rows()) == metrics.CaseFree(
        share=2 / 4, success=1 / 2, of_failures=pytest.approx(1 / 3)
    )
    assert metrics.case_free([make_row(0, 0, success=1, n_case=2)]) == metrics.CaseFree(
        0.0, None, None
    )
    v1 = [
        make_row(0, 0, v1=True, success=0, n_case=0),
        make_row(0, 1, v1=True, success=0, n_case=3),
    ]
    assert metrics.case_free(v1) == metrics.CaseFree(0.5, 0.0, 0.5)  # the first schema suffices
