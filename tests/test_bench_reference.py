"""The throughput benchmark's naive reference really does the same math as our trainer.

Same seeds, same initial weights, same minibatch draws: the naive per-agent trainer (one module
and one default Adam per agent) and the batched one take the same trajectories. This pins both
the fairness of `bench/train_throughput.py` and the batched DQN's equivalence end to end.
"""

from tiny_configs import tiny
from train_throughput import run_trainer  # bench/ is on pytest's pythonpath


def test_naive_reference_takes_the_same_trajectories() -> None:
    config = tiny("d2cbrl", **{"env.max_steps": 30})
    batched, _ = run_trainer(config, naive=False, episodes=2)
    naive, _ = run_trainer(config, naive=True, episodes=2)
    assert sum(r["n_dqn"] for r in batched) > 0  # the greedy branch was exercised
    assert naive == batched
