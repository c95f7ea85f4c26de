"""The channel's faults reach a D²CBRL-DQN run (beyond the paper)."""

import pytest

from d2cbrl.training import train
from tiny_configs import tiny

MESSAGE_COUNTERS = ("messages_sent", "messages_received")


@pytest.mark.parametrize("coords", [False, True])
def test_drop_probability_one_behaves_exactly_as_no_sharing(coords: bool) -> None:
    """Every message lost ≡ no channel: every column of every row equal, except the message
    counters (the senders still send; nobody receives). Drops draw from the channel's own
    stream, so no other random draw moves."""
    changes = {"env.global_coords": coords, "episodes": 8}
    dropped = train(tiny("d2cbrl", **changes, **{"channel.drop_prob": 1.0}), threads=1).episodes
    alone = train(tiny("d2cbrl", sharing=False, **changes), threads=1).episodes
    shared = train(tiny("d2cbrl", **changes), threads=1).episodes
    strip = [[{k: v for k, v in row.items() if k not in MESSAGE_COUNTERS} for row in rows]
             for rows in (dropped, alone, shared)]  # fmt: skip
    assert strip[0] == strip[1]
    assert strip[0] != strip[2]  # sharing does change the run: the test can fail
    assert sum(row["messages_sent"] for row in dropped) > 0
    assert all(row["messages_received"] == 0 for row in dropped)


def test_shared_replay_with_every_message_lost_is_idqn() -> None:
    """Shared replay over a channel that drops everything adds no transition to any replay:
    the run is IDQN's, row for row, but for the message counters."""
    changes = {"episodes": 8}
    dropped = train(tiny("shared_replay", **changes, **{"channel.drop_prob": 1.0}), threads=1)
    alone = train(tiny("idqn", **changes), threads=1)
    shared = train(tiny("shared_replay", **changes), threads=1)
    strip = [[{k: v for k, v in row.items() if k not in MESSAGE_COUNTERS} for row in run.episodes]
             for run in (dropped, alone, shared)]  # fmt: skip
    assert strip[0] == strip[1]
    assert strip[0] != strip[2]  # the transitions that do arrive change the run
    assert sum(row["messages_sent"] for row in dropped.episodes) > 0
    assert all(row["messages_received"] == 0 for row in dropped.episodes)
