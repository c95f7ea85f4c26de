"""End-to-end training throughput: batched learner vs. a naive per-agent reference, same run.

Both trainers run the very same Algorithm 1 loop (``d2cbrl.training.run_episode``) on the same
environment and seeds; only the DQN differs:

* **batched** — ours: the N agents' networks as one grouped-conv / bmm computation, one fused
  Adam, one forward for all agents when acting;
* **naive** — the CleanRL/SB3 style a user would otherwise write: one ``nn.Module`` and one
  default ``torch.optim.Adam`` per agent, one forward per agent per step, per-agent replay.

Printed: environment agent-steps per second for N ∈ {2, 4, 8} and the ratio, plus the batched
update's achieved GFLOP/s against this machine's float32 matmul rate measured in the same run.

Times are the thread's CPU time (everything runs in one thread with one torch thread): on a
shared machine, wall time also counts the time other processes hold the core.

``--envs`` instead compares environments (needs the ``pogema`` extra): the batched D²CBRL-DQN
trained on ShiftGrid (G = 30, 20 obstacles) and on POGEMA through d2cbrl's adapter (a 32×32
random map of density 0.3, per-agent targets) at the same N ∈ {2, 8}, 9×9 view, horizon and
DQN settings, interleaved; printed: environment steps (one update each) and agent-steps per
CPU-second, and POGEMA ÷ ShiftGrid (the project's target: within 10 %).

    python bench/train_throughput.py            # ~4 minutes on 2 cores
    python bench/train_throughput.py --quick    # ~1 minute
    python bench/train_throughput.py --envs     # ~2 minutes
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from d2cbrl.config import TrainConfig
from d2cbrl.learners import make_learner
from d2cbrl.rl import BatchedDQN, Transition
from d2cbrl.training import make_env, run_episode, run_streams


class NaiveDQN:
    """Reference: N independent single-agent DQNs (same math as BatchedDQN, no batching)."""

    def __init__(self, batched: BatchedDQN, rng: np.random.Generator) -> None:
        hyper = batched.config
        self.hyper = hyper
        self.n_agents = batched.n_agents
        high = batched.position_high or (1, 1)  # coordinates are normalised per axis
        self.high = torch.tensor(high, dtype=torch.float32)
        self.global_coords = batched.global_coords
        self.online = [batched.online.agent_module(i) for i in range(self.n_agents)]
        self.target = [batched.online.agent_module(i) for i in range(self.n_agents)]
        for net in self.target:
            net.requires_grad_(False)
        self.optimizers = [torch.optim.Adam(m.parameters(), lr=hyper.lr) for m in self.online]
        cap = hyper.replay_capacity
        self.buffers = [
            {
                "view": np.zeros((cap, *batched.spec.view_shape), np.uint8),
                "next_view": np.zeros((cap, *batched.spec.view_shape), np.uint8),
                "position": np.zeros((cap, 2), np.float32),
                "next_position": np.zeros((cap, 2), np.float32),
                "action": np.zeros(cap, np.int64),
                "reward": np.zeros(cap, np.float32),
                "terminated": np.zeros(cap, np.float32),
                "from_case": np.zeros(cap, np.float32),
            }
            for _ in range(self.n_agents)
        ]
        self.sizes = [0] * self.n_agents
        self.pointers = [0] * self.n_agents
        self.rng = rng
        self.n_updates = 0

    def _pos(self, position: np.ndarray | None) -> torch.Tensor | None:
        if not self.global_coords or position is None:
            return None
        return torch.as_tensor(position, dtype=torch.float32) / self.high

    def greedy_actions(self, views: np.ndarray, positions: np.ndarray | None) -> np.ndarray:
        out = np.zeros(self.n_agents, dtype=np.int64)
        with torch.no_grad():
            for i, net in enumerate(self.online):  # one forward per agent
                view = torch.as_tensor(views[i : i + 1], dtype=torch.float32)
                pos = None if positions is None else self._pos(positions[i : i + 1])
                out[i] = int(net(view, pos).argmax(dim=1)[0])
        return out

    def store(self, t: Transition, mask: np.ndarray) -> None:
        view, position, action, reward, next_view, next_position, terminated, from_case = t
        for i in np.flatnonzero(mask):
            b, p = self.buffers[i], self.pointers[i]
            b["view"][p], b["next_view"][p] = view[i], next_view[i]
            if position is not None:
                b["position"][p], b["next_position"][p] = position[i], next_position[i]
            b["action"][p], b["reward"][p] = action[i], reward[i]
            b["terminated"][p], b["from_case"][p] = terminated[i], from_case[i]
            self.pointers[i] = (p + 1) % self.hyper.replay_capacity
            self.sizes[i] = min(self.sizes[i] + 1, self.hyper.replay_capacity)

    def ready(self) -> bool:
        return min(self.sizes) >= self.hyper.learning_starts

    def update(self) -> np.ndarray:
        h = self.hyper
        losses = np.zeros(self.n_agents)
        # Same draws as BatchedReplay.sample, so both trainers see the same minibatches.
        sizes = np.array(self.sizes)[:, None]
        index = self.rng.integers(0, sizes, size=(self.n_agents, h.batch_size))  # (N, B)
        for i in range(self.n_agents):  # one forward/backward/optimizer step per agent
            idx = index[i]
            b = self.buffers[i]
            view = torch.as_tensor(b["view"][idx], dtype=torch.float32)
            next_view = torch.as_tensor(b["next_view"][idx], dtype=torch.float32)
            pos = self._pos(b["position"][idx] * self.high.numpy())
            next_pos = self._pos(b["next_position"][idx] * self.high.numpy())
            action = torch.as_tensor(b["action"][idx])
            reward = torch.as_tensor(b["reward"][idx])
            terminated = torch.as_tensor(b["terminated"][idx])
            weight = 1 + torch.as_tensor(b["from_case"][idx]) * (h.w_cbr - 1)
            with torch.no_grad():
                target = (
                    reward
                    + h.gamma
                    * (1 - terminated)
                    * self.target[i](next_view, next_pos).max(dim=1).values
                )
            q = self.online[i](view, pos).gather(1, action[:, None])[:, 0]
            loss = (weight * (q - target) ** 2).mean()
            self.optimizers[i].zero_grad()
            loss.backward()
            self.optimizers[i].step()
            losses[i] = float(loss.detach())
        self.n_updates += 1
        if self.n_updates % h.target_update_every == 0:
            for online, target in zip(self.online, self.target, strict=True):
                target.load_state_dict(online.state_dict())
        return losses


def bench_config(n_agents: int) -> TrainConfig:
    """The paper's environment (G=30, F=9, 20 obstacles) with a shorter horizon."""
    return TrainConfig().replace(
        **{
            "algo": "d2cbrl",
            "seed": 0,
            "episodes": 1000,
            "env.n_agents": n_agents,
            "env.max_steps": 150,
            "dqn.learning_starts": 64,
        }
    )


def run_trainer(
    config: TrainConfig, *, naive: bool, episodes: int
) -> tuple[list[dict[str, int | float]], float]:
    """Rows of ``episodes`` episodes after one warm-up episode, and the seconds they took.

    Both trainers start from the same weights, seeds and minibatch draws, so they take (up to
    float rounding) the same trajectories: the same work, timed two ways.
    """
    env_seed, seeds = run_streams(config.seed)
    learner = make_learner(config, seeds)
    if naive:
        rng = np.random.default_rng()
        rng.bit_generator.state = learner.dqn._rng.bit_generator.state  # same minibatches
        learner.dqn = NaiveDQN(learner.dqn, rng)  # type: ignore[assignment]  # duck-typed stand-in
    env = make_env(config)
    run_episode(env, learner, 0, reset_seed=env_seed)  # warm-up: fills the replay
    rows: list[dict[str, int | float]] = []
    start = time.thread_time()
    for episode in range(1, episodes + 1):
        rows += run_episode(env, learner, episode)
    return rows, time.thread_time() - start


def pogema_config(n_agents: int) -> TrainConfig:
    """:func:`bench_config` on POGEMA: a 32×32 random map of density 0.3, per-agent targets."""
    return bench_config(n_agents).replace(
        **{
            "env.kind": "pogema",
            "env.pogema.height": 32,
            "env.pogema.width": 32,
            "env.pogema.density": 0.3,
            "env.pogema.targets": "per_agent",
        }
    )


WARM_UP_EPISODES = 20  # at most, until every agent's replay is ready


def training_rates(config: TrainConfig, episodes: int) -> tuple[float, float, float]:
    """Environment steps and agent-steps per CPU-second of the batched trainer on ``config``,
    and the share of those steps that made an update.

    Warm-up episodes run until every agent's replay holds ``learning_starts`` transitions (an
    agent that reaches its target early fills its replay slowly), so that the timed steps all
    pay the update that dominates training on either environment.
    """
    env_seed, seeds = run_streams(config.seed)
    learner = make_learner(config, seeds)
    env = make_env(config)
    episode = 0
    run_episode(env, learner, episode, reset_seed=env_seed)
    while not learner.dqn.ready():
        episode += 1
        if episode == WARM_UP_EPISODES:
            raise RuntimeError(f"replays not ready after {episode} warm-up episodes")
        run_episode(env, learner, episode)
    updates = learner.dqn.n_updates
    rows: list[dict[str, int | float]] = []
    start = time.thread_time()
    for e in range(episode + 1, episode + 1 + episodes):
        rows += run_episode(env, learner, e)
    seconds = time.thread_time() - start
    by_episode: dict[int, int] = {}
    for r in rows:  # an episode lasts as long as its longest-acting agent
        index = int(r["episode"])
        by_episode[index] = max(by_episode.get(index, 0), int(r["length"]))
    env_steps = sum(by_episode.values())
    agent_steps = sum(int(r["length"]) for r in rows)
    return env_steps / seconds, agent_steps / seconds, (learner.dqn.n_updates - updates) / env_steps


def compare_envs(rounds: int, episodes: int) -> None:
    """The ``--envs`` table: training on POGEMA vs ShiftGrid at the same N and view."""
    print(
        f"torch {torch.__version__}, 1 thread; batched D²CBRL-DQN, F=9, ≤150 steps/episode, "
        f"updates from step 64; ShiftGrid G=30 with 20 obstacles vs POGEMA 32×32 density 0.3 "
        f"(per-agent targets); {episodes} timed episodes once every replay is ready, best of "
        f"{rounds} interleaved rounds\n"
    )
    print(
        "| N | ShiftGrid env-steps/s | POGEMA env-steps/s | POGEMA ÷ ShiftGrid (target ≥ 0.9) "
        "| ShiftGrid agent-steps/s | POGEMA agent-steps/s | updates / env-step |"
    )
    print("|---:|---:|---:|---:|---:|---:|---:|")
    for n in (2, 8):
        grid, pogema = (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
        for _ in range(rounds):  # interleaved, so machine noise hits both alike
            grid = max(grid, training_rates(bench_config(n), episodes))
            pogema = max(pogema, training_rates(pogema_config(n), episodes))
        print(
            f"| {n} | {grid[0]:,.0f} | {pogema[0]:,.0f} | {pogema[0] / grid[0]:.2f}× "
            f"| {grid[1]:,.0f} | {pogema[1]:,.0f} | {grid[2]:.2f} / {pogema[2]:.2f} |",
            flush=True,
        )


def throughput(n_agents: int, naive: bool, episodes: int) -> float:
    """Agent-steps per second of one trainer on the benchmark configuration."""
    rows, seconds = run_trainer(bench_config(n_agents), naive=naive, episodes=episodes)
    return sum(int(r["length"]) for r in rows) / seconds


def update_gflops(n_agents: int, repeats: int) -> float:
    """Achieved GFLOP/s of BatchedDQN.update (forward + backward + target forward)."""
    config = bench_config(n_agents)
    _, seeds = run_streams(0)
    dqn = make_learner(config, seeds).dqn
    f = config.env.view_size
    rng = np.random.default_rng(0)
    mask = np.ones(n_agents, dtype=bool)
    for _ in range(config.dqn.learning_starts):
        views = rng.integers(0, 2, (n_agents, 4, f, f), dtype=np.uint8)
        dqn.store(
            Transition(
                view=views,
                position=None,
                action=rng.integers(0, 4, n_agents),
                reward=np.zeros(n_agents, np.float32),
                next_view=views,
                next_position=None,
                terminated=np.zeros(n_agents, bool),
                from_case=np.zeros(n_agents, bool),
            ),
            mask,
        )
    for _ in range(5):
        dqn.update()
    start = time.thread_time()
    for _ in range(repeats):
        dqn.update()
    per_update = (time.thread_time() - start) / repeats
    c1 = (f - 2) ** 2 * 16 * 4 * 9  # MACs per sample, conv 4→16
    c2 = (f - 4) ** 2 * 32 * 16 * 9  # conv 16→32
    fc = (f - 4) ** 2 * 32 * 256 + 256 * 4
    forward = 2 * (c1 + c2 + fc)  # FLOPs per sample
    batch = config.dqn.batch_size
    flops = n_agents * batch * (3 * forward + forward)  # online fwd+bwd (≈3×) + target fwd
    return flops / per_update / 1e9


def matmul_gflops(seconds: float = 1.0) -> float:
    """This machine's float32 matmul rate (512×512 @ 512×512, output preallocated)."""
    a, b, out = torch.randn(512, 512), torch.randn(512, 512), torch.empty(512, 512)
    for _ in range(3):
        torch.mm(a, b, out=out)
    count, start = 0, time.thread_time()
    while time.thread_time() - start < seconds:
        torch.mm(a, b, out=out)
        count += 1
    return count * 2 * 512**3 / (time.thread_time() - start) / 1e9


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="shorter measurements")
    parser.add_argument("--rounds", type=int, default=None, help="interleaved rounds (best kept)")
    parser.add_argument("--envs", action="store_true", help="compare ShiftGrid and POGEMA instead")
    args = parser.parse_args()
    torch.set_num_threads(1)
    rounds = args.rounds or (1 if args.quick else 2)
    episodes = 1 if args.quick else 3
    if args.envs:
        compare_envs(rounds, episodes)
        return
    print(
        f"torch {torch.__version__}, 1 thread; G=30, F=9, 20 obstacles, ≤150 steps/episode; "
        f"{episodes} timed episodes, best of {rounds} interleaved rounds\n"
    )
    print("| N | batched agent-steps/s | naive agent-steps/s | batched / naive |")
    print("|---:|---:|---:|---:|")
    for n in (2, 4, 8):
        ours = ref = 0.0
        for _ in range(rounds):  # interleaved, so machine noise hits both alike
            ours = max(ours, throughput(n, naive=False, episodes=episodes))
            ref = max(ref, throughput(n, naive=True, episodes=episodes))
        print(f"| {n} | {ours:,.0f} | {ref:,.0f} | {ours / ref:.2f}× |", flush=True)
    peak = matmul_gflops()
    print("\n| N | batched update GFLOP/s | float32 matmul GFLOP/s | fraction of matmul rate |")
    print("|---:|---:|---:|---:|")
    for n in (2, 8):
        achieved = update_gflops(n, repeats=50 if args.quick else 200)
        print(f"| {n} | {achieved:.1f} | {peak:.1f} | {achieved / peak:.0%} |")


if __name__ == "__main__":
    main()
