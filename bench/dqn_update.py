"""Benchmark: the batched N-agent DQN update against N separate CleanRL-style DQN updates.

    python bench/dqn_update.py

    python bench/dqn_update.py --bf16    # also: the update's passes in bfloat16

All sides do the same work per agent and update (sample a minibatch of 32 from a replay of
500 transitions, online forward, target forward, Eq. 10 loss, backward, Adam step) on the
paper's network (F = 9, no coordinates), measured in the same run with one torch thread:

- batched: one :class:`d2cbrl.rl.BatchedDQN` update for all N agents (im2col + batched
  matmuls with a hand-written backward on preallocated buffers, one fused Adam, one
  [N, capacity, …] replay);
- previous: the same, but forward and backward by autograd over grouped convolutions and
  ``baddbmm`` (d2cbrl's implementation before the im2col pass);
- naive: N independent agents, each with its own :class:`d2cbrl.rl.QNetwork`, target network,
  numpy replay and default (non-fused) ``torch.optim.Adam``, updated one after another.

It prints a Markdown table of milliseconds per agent-update (best of several interleaved
rounds), the speed-ups, and the batched update's achieved GFLOP/s against this machine's
float32 matmul rate (a 512×512 @ 512×512 loop, output preallocated) measured in the same run.
Times are the thread's CPU time (one thread, so its compute time): on a shared machine, wall
time also counts the time other processes hold the core. About a minute.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import numpy as np
import torch

from d2cbrl.config import DQNConfig
from d2cbrl.env import EnvSpec
from d2cbrl.rl import (
    BatchedDQN,
    BatchedQNetwork,
    QNetwork,
    Transition,
    cbr_weighted_td_loss,
    td_target,
)
from d2cbrl.rl.im2col import Im2colPass

VIEW_SIZE = 9
SHIFT_GRID = {"view_channels": 4, "n_actions": 4}  # the sizes of ShiftGrid's spaces
AGENT_COUNTS = (1, 2, 4, 8)
ROUNDS = 7  # interleaved timing rounds; the best is reported
UPDATES_PER_ROUND = 15
HYPER = DQNConfig()  # the paper's values (docs/design.md#dqn): batch 32, learning starts at 500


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
    out = torch.empty(size, size)
    for _ in range(5):
        torch.mm(a, b, out=out)
    best = min(_seconds(lambda: torch.mm(a, b, out=out), repeats) for _ in range(rounds))
    return 2 * size**3 / best / 1e9


def _seconds(fn: Callable[[], object], repeats: int) -> float:
    """Mean CPU seconds of this thread in ``fn()`` over ``repeats`` calls."""
    start = time.thread_time()
    for _ in range(repeats):
        fn()
    return (time.thread_time() - start) / repeats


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
        self.online = QNetwork(VIEW_SIZE, **SHIFT_GRID, generator=generator)
        self.target = QNetwork(VIEW_SIZE, **SHIFT_GRID)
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


class PreviousDQN(BatchedDQN):
    """:class:`BatchedDQN` with its update as it was before the im2col pass: forward and
    backward by autograd over :class:`BatchedQNetwork` (grouped convolutions, ``baddbmm``)."""

    def update(self) -> np.ndarray:
        h = self.config
        batch = self.replay.sample(h.batch_size, self._rng)
        q = self.online(batch.view.float(), batch.position)
        q_taken = q.gather(2, batch.action.unsqueeze(2)).squeeze(2)
        with torch.no_grad():
            next_q_max = self.target(batch.next_view.float(), batch.next_position).amax(dim=2)
            target = td_target(batch.reward, next_q_max, batch.terminated, h.gamma)
        losses = cbr_weighted_td_loss(q_taken, target, batch.from_case, h.w_cbr)
        self.optimizer.zero_grad(set_to_none=True)
        losses.sum().backward()
        self.optimizer.step()
        self._n_updates += 1
        if self._n_updates % h.target_update_every == 0:
            self.target.load_state_dict(self.online.state_dict())
        return losses.detach().numpy()


def _filled(cls: type[BatchedDQN], n_agents: int, steps: list[Transition]) -> BatchedDQN:
    dqn = cls(
        EnvSpec(n_agents, (4, VIEW_SIZE, VIEW_SIZE), 4, None),  # ShiftGrid's, no coordinates
        config=HYPER,
        torch_generator=torch.Generator().manual_seed(0),
        rng=np.random.default_rng(0),
    )
    everyone = np.ones(n_agents, dtype=bool)
    for step in steps:
        dqn.store(step, everyone)
    assert dqn.ready()
    return dqn


def measure(n_agents: int) -> tuple[float, float, float]:
    """Best seconds per agent-update of (batched, previous, naive), interleaved rounds."""
    steps = random_transitions(np.random.default_rng(n_agents), n_agents, HYPER.learning_starts)
    batched = _filled(BatchedDQN, n_agents, steps)
    previous = _filled(PreviousDQN, n_agents, steps)
    generator = torch.Generator().manual_seed(0)
    naive = [NaiveAgent(generator, np.random.default_rng(i)) for i in range(n_agents)]
    for step in steps:
        for i, agent in enumerate(naive):
            agent.store(i, step)

    def naive_update() -> None:
        for agent in naive:
            agent.update()

    contenders = (batched.update, previous.update, naive_update)
    for _ in range(3):  # warm-up
        for update in contenders:
            update()
    best = [float("inf")] * len(contenders)
    for _ in range(ROUNDS):
        for k, update in enumerate(contenders):
            best[k] = min(best[k], _seconds(update, UPDATES_PER_ROUND))
    return best[0] / n_agents, best[1] / n_agents, best[2] / n_agents


def bf16_passes(n_agents: int) -> tuple[float, float, float]:
    """Best seconds per agent of the update's passes (target forward, online forward and
    backward) in float32 and in bfloat16, and of the per-step conversions bfloat16 would add
    (float32 weights → bfloat16 copies, bfloat16 gradients → float32 for Adam)."""
    batch = HYPER.batch_size
    views = (torch.rand(n_agents, batch, 4, VIEW_SIZE, VIEW_SIZE) < 0.3).to(torch.uint8)

    def passes(dtype: torch.dtype) -> Callable[[], None]:
        online, target = (
            BatchedQNetwork(
                n_agents, VIEW_SIZE, **SHIFT_GRID, generator=torch.Generator().manual_seed(s)
            ).to(dtype)
            for s in (0, 1)
        )
        online_pass, target_pass = Im2colPass(online, batch), Im2colPass(target, batch)
        grad_q = torch.randn(n_agents, batch, 4).to(dtype)

        def run() -> None:
            target_pass.forward(views, None)
            online_pass.forward(views, None)
            online_pass.backward(grad_q)

        return run

    params = [
        p.detach()
        for p in BatchedQNetwork(
            n_agents, VIEW_SIZE, **SHIFT_GRID, generator=torch.Generator().manual_seed(0)
        ).parameters()
    ]
    shadows = [p.to(torch.bfloat16) for p in params]
    grads = [torch.empty_like(p) for p in params]

    def convert() -> None:
        torch._foreach_copy_(shadows, params)
        torch._foreach_copy_(grads, shadows)

    contenders = (passes(torch.float32), passes(torch.bfloat16), convert)
    best = [float("inf")] * len(contenders)
    for _ in range(ROUNDS):
        for k, fn in enumerate(contenders):
            best[k] = min(best[k], _seconds(fn, UPDATES_PER_ROUND))
    return best[0] / n_agents, best[1] / n_agents, best[2] / n_agents


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bf16", action="store_true", help="also time the passes in bfloat16")
    args = parser.parse_args()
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
        "| N | batched ms / agent-update | previous | naive | vs previous | vs naive "
        "| batched GFLOP/s | % of matmul rate |"
    )
    print("|---:|---:|---:|---:|---:|---:|---:|---:|")
    for n in AGENT_COUNTS:
        batched, previous, naive = measure(n)
        gflops = flops / batched / 1e9
        print(
            f"| {n} | {batched * 1e3:.2f} | {previous * 1e3:.2f} | {naive * 1e3:.2f} "
            f"| {previous / batched:.2f}× | {naive / batched:.2f}× "
            f"| {gflops:.0f} | {100 * gflops / peak:.0f}% |",
            flush=True,
        )
    if args.bf16:
        print("\n| N | passes float32 ms / agent | passes bfloat16 | speed-up | + conversions |")
        print("|---:|---:|---:|---:|---:|")
        for n in (2, 8):
            fp32, bf16, convert = bf16_passes(n)
            print(
                f"| {n} | {fp32 * 1e3:.2f} | {bf16 * 1e3:.2f} | {fp32 / bf16:.2f}× "
                f"| {convert * 1e3:.2f} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
