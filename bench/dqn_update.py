"""Benchmark: the batched N-agent DQN update against N separate CleanRL-style DQN updates.

    python bench/dqn_update.py

Both sides do the same work per agent and update (sample a minibatch of 32 from a replay of
500 transitions, online forward, target forward, Eq. 10 loss, backward, Adam step) on the
paper's network (F = 9, no coordinates), measured in the same run with one torch thread:

- batched: one :class:`d2cbrl.rl.BatchedDQN` update for all N agents (grouped convolutions,
  batched matmuls, one fused Adam, one [N, capacity, …] replay);
- naive: N independent agents, each with its own :class:`d2cbrl.rl.QNetwork`, target network,
  numpy replay and default (non-fused) ``torch.optim.Adam``, updated one after another.

It prints a Markdown table of milliseconds per agent-update (best of several interleaved
rounds), the speed-up, and the batched update's achieved GFLOP/s against this machine's
float32 matmul rate (a 512×512 @ 512×512 loop) measured in the same run. About 30 s.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
import torch

from d2cbrl.config import DQNConfig
from d2cbrl.rl import BatchedDQN, QNetwork, Transition, cbr_weighted_td_loss, td_target

VIEW_SIZE = 9
GRID_SIZE = 30
AGENT_COUNTS = (1, 2, 4, 8)
ROUNDS = 7  # interleaved timing rounds; the best is reported
UPDATES_PER_ROUND = 15
HYPER = DQNConfig()  # the paper's / DESIGN's values: batch 32, learning starts at 500


def network_flops_per_sample(view_size: int = VIEW_SIZE, n_actions: int = 4) -> dict[str, int]:
    """Multiply-add FLOPs (2 per MAC) of the Q-network's conv and linear layers, per sample."""
    out1, out2 = view_size - 2, view_size - 4
    layers = {
        "conv1": 2 * 16 * out1 * out1 * 4 * 9,
        "conv2": 2 * 32 * out2 * out2 * 16 * 9,
        "fc1": 2 * 32 * out2 * out2 * 256,
        "fc2": 2 * 256 * n_actions,
    }
    forward = sum(layers.values())
    # Backward: a weight gradient for every layer and an input gradient for every layer but
    # the first (the view needs none), each as costly as that layer's forward: ≈ 2× forward.
    backward = 2 * forward - layers["conv1"]
    return {"forward": forward, "backward": backward}


def update_flops(n_agents: int, batch_size: int = HYPER.batch_size) -> int:
    """FLOPs of one update of N agents: online forward + backward, and the target forward."""
    per_sample = network_flops_per_sample()
    return n_agents * batch_size * (2 * per_sample["forward"] + per_sample["backward"])


def matmul_gflops(size: int = 512, repeats: int = 40, rounds: int = 5) -> float:
    """This machine's float32 matmul rate (GFLOP/s, one thread), best of ``rounds``."""
    g = torch.Generator().manual_seed(0)
    a, b = torch.randn(size, size, generator=g), torch.randn(size, size, generator=g)
    for _ in range(5):
        a @ b
    best = min(_seconds(lambda: a @ b, repeats) for _ in range(rounds))
    return 2 * size**3 / best / 1e9


def _seconds(fn: Callable[[], object], repeats: int) -> float:
    """Mean wall-clock seconds of ``fn()`` over ``repeats`` calls."""
    start = time.perf_counter()
    for _ in range(repeats):
        fn()
    return (time.perf_counter() - start) / repeats


def random_transitions(rng: np.random.Generator, n_agents: int, count: int) -> list[Transition]:
    """``count`` steps of random transitions for N agents (views with 30% cells set)."""
    shape = (n_agents, 4, VIEW_SIZE, VIEW_SIZE)
    return [
        Transition(
            view=(rng.random(shape) < 0.3).astype(np.uint8),
            position=None,
            action=rng.integers(0, 4, n_agents),
            reward=rng.normal(size=n_agents).astype(np.float32),
            next_view=(rng.random(shape) < 0.3).astype(np.uint8),
            next_position=None,
            terminated=rng.random(n_agents) < 0.1,
            from_case=rng.random(n_agents) < 0.3,
        )
        for _ in range(count)
    ]


class NaiveAgent:
    """One agent's DQN as a CleanRL-style script would write it: its own modules, replay and
    default Adam, with the same Eq. 10 update as :meth:`BatchedDQN.update`."""

    def __init__(self, generator: torch.Generator, rng: np.random.Generator) -> None:
        self.online = QNetwork(VIEW_SIZE, generator=generator)
        self.target = QNetwork(VIEW_SIZE)
        self.target.load_state_dict(self.online.state_dict())
        self.optimizer = torch.optim.Adam(self.online.parameters(), lr=HYPER.lr)
        capacity = HYPER.replay_capacity
        self.view = np.zeros((capacity, 4, VIEW_SIZE, VIEW_SIZE), dtype=np.uint8)
        self.next_view = np.zeros_like(self.view)
        self.action = np.zeros(capacity, dtype=np.int64)
        self.reward = np.zeros(capacity, dtype=np.float32)
        self.terminated = np.zeros(capacity, dtype=bool)
        self.from_case = np.zeros(capacity, dtype=bool)
        self.size = 0
        self.n_updates = 0
        self.rng = rng

    def store(self, i: int, step: Transition) -> None:
        slot = self.size % HYPER.replay_capacity
        for name in ("view", "next_view", "action", "reward", "terminated", "from_case"):
            getattr(self, name)[slot] = getattr(step, name)[i]
        self.size = min(self.size + 1, HYPER.replay_capacity)

    def update(self) -> float:
        index = self.rng.integers(0, self.size, HYPER.batch_size)
        view = torch.from_numpy(self.view[index]).float()
        next_view = torch.from_numpy(self.next_view[index]).float()
        action = torch.from_numpy(self.action[index])
        q_taken = self.online(view).gather(1, action[:, None]).squeeze(1)
        with torch.no_grad():
            next_max = self.target(next_view).amax(1)
            target = td_target(
                torch.from_numpy(self.reward[index]),
                next_max,
                torch.from_numpy(self.terminated[index]),
                HYPER.gamma,
            )
        loss = cbr_weighted_td_loss(
            q_taken, target, torch.from_numpy(self.from_case[index]), HYPER.w_cbr
        )
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        self.optimizer.step()
        self.n_updates += 1
        if self.n_updates % HYPER.target_update_every == 0:
            self.target.load_state_dict(self.online.state_dict())
        return loss.item()


def measure(n_agents: int) -> tuple[float, float]:
    """Best seconds per agent-update of (batched, naive) for N agents, interleaved rounds."""
    steps = random_transitions(np.random.default_rng(n_agents), n_agents, HYPER.learning_starts)
    batched = BatchedDQN(
        n_agents,
        VIEW_SIZE,
        GRID_SIZE,
        global_coords=False,
        config=HYPER,
        torch_generator=torch.Generator().manual_seed(0),
        rng=np.random.default_rng(0),
    )
    generator = torch.Generator().manual_seed(0)
    naive = [NaiveAgent(generator, np.random.default_rng(i)) for i in range(n_agents)]
    everyone = np.ones(n_agents, dtype=bool)
    for step in steps:
        batched.store(step, everyone)
        for i, agent in enumerate(naive):
            agent.store(i, step)
    assert batched.ready()

    def naive_update() -> None:
        for agent in naive:
            agent.update()

    for _ in range(3):  # warm-up
        batched.update()
        naive_update()
    best_batched = best_naive = float("inf")
    for _ in range(ROUNDS):
        best_batched = min(best_batched, _seconds(batched.update, UPDATES_PER_ROUND))
        best_naive = min(best_naive, _seconds(naive_update, UPDATES_PER_ROUND))
    return best_batched / n_agents, best_naive / n_agents


def main() -> None:
    torch.set_num_threads(1)
    peak = matmul_gflops()
    flops = update_flops(1)
    print(
        f"torch {torch.__version__}, 1 thread; float32 matmul (512×512 @ 512×512): "
        f"{peak:.0f} GFLOP/s; one agent-update = {flops / 1e6:.1f} MFLOP "
        f"(online forward + backward + target forward, batch {HYPER.batch_size}, F = {VIEW_SIZE})"
    )
    print()
    print(
        "| N | batched ms / agent-update | naive ms / agent-update | speed-up "
        "| batched GFLOP/s | % of matmul rate |"
    )
    print("|---:|---:|---:|---:|---:|---:|")
    for n in AGENT_COUNTS:
        batched, naive = measure(n)
        gflops = flops / batched / 1e9
        print(
            f"| {n} | {batched * 1e3:.2f} | {naive * 1e3:.2f} | {naive / batched:.2f}× "
            f"| {gflops:.0f} | {100 * gflops / peak:.0f}% |"
        )


if __name__ == "__main__":
    main()
