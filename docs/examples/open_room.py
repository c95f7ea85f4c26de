"""Your own world behind d2cbrl's environment protocol: an example that the tests train on.

``OpenRoom`` is an empty ``size × size`` room (no obstacles; the walls are its edge) in which
each of N agents has its own target; starts and targets are redrawn every ``shift_every``
episodes from ``(seed, layout)`` alone. It keeps the protocol of :mod:`d2cbrl.env.protocol`
(check it with :func:`d2cbrl.env.protocol_test`), so every learner of d2cbrl trains on it:

    env = OpenRoom(n_agents=2, size=7)
    config = TrainConfig().replace(**{"env.n_agents": 2, "env.view_size": 5,
                                      "env.shift_every": env.shift_every})
    learner = make_learner(config, run_streams(config.seed)[1], spec=env_spec(env))
    rows = [run_episode(env, learner, e, reset_seed=config.seed if e == 0 else None)
            for e in range(20)]

Its views have 2 channels (0: outside the room, 1: the agent's own target) and it has 5
actions (0 stay, 1 up, 2 down, 3 left, 4 right): the learners size their networks, cases and
replay from the spaces, not from ShiftGrid's 4 channels and 4 moves. Run ``python
docs/examples/open_room.py`` to train D²CBRL-DQN on it for a few episodes.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

MOVES = np.array([[0, 0], [-1, 0], [1, 0], [0, -1], [0, 1]], dtype=np.int64)
STEP, TARGET, BUMP = -1.0, 50.0, -50.0  # the paper's rewards


class OpenRoom(ParallelEnv):  # type: ignore[misc]
    """An empty room, one target per agent, a new layout every ``shift_every`` episodes."""

    metadata: dict[str, Any] = {"name": "open_room_v0", "render_modes": []}  # noqa: RUF012
    view_channels = 2

    def __init__(
        self, n_agents: int = 2, size: int = 7, view_size: int = 5, shift_every: int = 10,
        max_steps: int = 30,
    ) -> None:  # fmt: skip
        if view_size % 2 == 0 or size < 2 or n_agents < 1:
            raise ValueError("view_size must be odd, size >= 2 and n_agents >= 1")
        self.n, self.size, self.f = n_agents, size, view_size
        self.shift_every, self.max_steps = shift_every, max_steps
        self.possible_agents = [f"agent_{i}" for i in range(n_agents)]
        self.agents: list[str] = []
        view = spaces.Box(0, 1, (self.view_channels, view_size, view_size), dtype=np.uint8)
        self._obs_space = spaces.Dict({"view": view})
        self._act_space = spaces.Discrete(len(MOVES))
        self._seed, self._episode = 0, -1
        self.render_mode = None

    def observation_space(self, agent: str) -> spaces.Space[Any]:
        return self._obs_space

    def action_space(self, agent: str) -> spaces.Space[Any]:
        return self._act_space

    @property
    def episode(self) -> int:
        return self._episode

    @property
    def layout_index(self) -> int:
        return self._episode // self.shift_every

    def _layout(self) -> tuple[np.ndarray, np.ndarray]:
        """(starts, targets), (N, 2) each: distinct cells drawn from (seed, layout) alone."""
        rng = np.random.default_rng([self._seed, self.layout_index])
        cells = rng.choice(self.size * self.size, size=2 * self.n, replace=False)
        rows, cols = np.divmod(cells, self.size)
        both = np.stack([rows, cols], axis=1).astype(np.int64)
        return both[: self.n], both[self.n :]

    def _view(self, i: int) -> np.ndarray:
        r = self.f // 2
        rows = np.arange(self.pos[i, 0] - r, self.pos[i, 0] + r + 1)[:, None]
        cols = np.arange(self.pos[i, 1] - r, self.pos[i, 1] + r + 1)[None, :]
        view = np.zeros((2, self.f, self.f), dtype=np.uint8)
        view[0] = (rows < 0) | (rows >= self.size) | (cols < 0) | (cols >= self.size)
        view[1] = (rows == self.targets[i, 0]) & (cols == self.targets[i, 1])
        return view

    def _info(self, i: int, collision: bool = False, reached: bool = False) -> dict[str, Any]:
        return {"position": tuple(int(v) for v in self.pos[i]), "collision": collision,
                "reached_target": reached}  # fmt: skip

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Any], dict[str, dict[str, Any]]]:
        if seed is not None:
            self._seed, self._episode = int(seed), -1
        episode = (options or {}).get("episode")
        self._episode = self._episode + 1 if episode is None else int(episode)
        self.pos, self.targets = self._layout()
        self.t = 0
        self.agents = list(self.possible_agents)
        infos = {}
        for i, agent in enumerate(self.agents):
            infos[agent] = self._info(i)
            infos[agent]["shortest_path"] = int(np.abs(self.pos[i] - self.targets[i]).sum())
        return {a: {"view": self._view(i)} for i, a in enumerate(self.agents)}, infos

    def step(self, actions: dict[str, int]) -> tuple[dict[str, Any], ...]:
        unknown = set(actions) ^ set(self.agents)
        if unknown:
            raise ValueError(f"actions must be given for exactly the active agents: {unknown}")
        self.t += 1
        obs, rewards, terms, truncs, infos = {}, {}, {}, {}, {}
        for agent, action in actions.items():
            i = self.possible_agents.index(agent)
            moved = self.pos[i] + MOVES[int(action)]
            bump = bool(((moved < 0) | (moved >= self.size)).any())  # into the wall: stay
            if not bump:
                self.pos[i] = moved
            reached = bool((self.pos[i] == self.targets[i]).all())
            obs[agent] = {"view": self._view(i)}
            rewards[agent] = STEP + TARGET * reached + BUMP * bump
            terms[agent], truncs[agent] = reached, self.t >= self.max_steps and not reached
            infos[agent] = self._info(i, bump, reached)
        self.agents = [a for a in actions if not (terms[a] or truncs[a])]
        return obs, rewards, terms, truncs, infos

    def render(self) -> None:
        return None


if __name__ == "__main__":
    from d2cbrl.config import TrainConfig
    from d2cbrl.env import env_spec
    from d2cbrl.learners import make_learner
    from d2cbrl.runs import run_streams
    from d2cbrl.training import run_episode

    env = OpenRoom(n_agents=2, size=7)
    config = TrainConfig().replace(
        **{"algo": "d2cbrl", "env.n_agents": 2, "env.view_size": 5, "env.shift_every": 10}
    )
    learner = make_learner(config, run_streams(config.seed)[1], spec=env_spec(env))
    for e in range(30):
        rows = run_episode(env, learner, e, reset_seed=config.seed if e == 0 else None)
        print(e, [r["success"] for r in rows], [r["case_base_size"] for r in rows])
