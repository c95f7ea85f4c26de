"""ShiftGrid: a decentralized multi-agent gridworld whose layout shifts every n episodes.

The environment of the paper's Section VI-A as a PettingZoo ``ParallelEnv``. ``N`` agents
look for one target on a ``G × G`` grid with static obstacles, each seeing only an ``F × F``
window around itself. Every ``shift_every`` episodes the obstacles and the target are
redrawn (a *distributional shift*); the agents' start cells stay fixed for the whole run.

Env card
--------

=====================  ===============================================================
API                    PettingZoo ``ParallelEnv`` (``parallel_to_aec`` gives the AEC form)
Import                 ``from d2cbrl.env import ShiftGrid``
Agents                 ``agent_0 … agent_{N-1}``, all act at once
Action space           ``Discrete(4)``
Observation space      ``Dict(view=Box(0, 1, (4, F, F), uint8))``, plus
                       ``position=Box(0, G-1, (2,), int64)`` when ``global_coords``
Reward range           ``[-51, 49]`` per agent and step
=====================  ===============================================================

Actions (:class:`~d2cbrl.env.core.Action`; coordinates are ``(row, col)``, row 0 on top)

=====  =========  ================
value  name       effect
=====  =========  ================
0      ``UP``     ``row - 1``
1      ``DOWN``   ``row + 1``
2      ``LEFT``   ``col - 1``
3      ``RIGHT``  ``col + 1``
=====  =========  ================

A move off the grid leaves the agent in place. A move into an obstacle leaves it in place and
is a *collision*; with ``collision="terminate"`` the colliding agent's episode also ends there,
unsuccessful (the default ``"stay"`` lets it continue). Agents never block each other and may
share a cell.

Rewards (per agent and step, Section VI-A)

==============================  ======
every step                      ``-1``
reaching the target             ``+50``
colliding with an obstacle      ``-50``
==============================  ======

Termination and truncation

- An agent that reaches the target is *terminated* and leaves the grid: it is no longer shown
  to the others and leaves ``env.agents`` after that step (PettingZoo's contract). With
  ``collision="terminate"`` so does an agent that collides (reward ``-51``, no success).
- After ``max_steps`` steps every agent still on the grid is *truncated* and ``env.agents``
  becomes empty. An agent that reaches the target on that last step is terminated, not
  truncated.

Observation

``view[c, i, j]`` shows cell ``(row - F//2 + i, col - F//2 + j)``, so the agent sits at
``view[:, F//2, F//2]``. Channels (:class:`~d2cbrl.env.core.ViewChannel`): 0 obstacle,
1 target, 2 other agents still on the grid (the centre shows agents sharing the agent's cell),
3 outside the grid (outside cells have only this channel set). ``position`` is the agent's
``(row, col)``.

Info (every agent, at reset and every step)

``position`` ``(row, col)``; ``layout`` the layout index; ``shortest_path`` the BFS length
from the agent's start to the target; ``collision`` / ``reached_target`` whether that
happened in this step (False at reset).

Layouts, seeding and resuming

- ``reset(seed=s)`` starts a run at episode 0. Each later ``reset()`` is the next episode.
  ``reset(seed=s, options={"episode": e})`` starts the run at episode ``e`` with exactly the
  layout and observations that ``e`` successive resets reach: the environment's whole state
  between episodes is ``(seed, episode)``. ``reset()`` before any seeded reset draws a seed
  from OS entropy (readable afterwards as ``env.run_seed``).
- Layout ``k = episode // shift_every`` is built by the :class:`~d2cbrl.env.layouts.ShiftSchedule`
  (default :class:`~d2cbrl.env.layouts.FullResample`, the paper's) as a pure function of
  ``(seed, k)``; the actions taken never influence it. Every layout has ``n_obstacles``
  obstacles, no overlap of obstacles, target and starts, and a 4-connected path from every
  start to the target.
- ``reset(options={"layout": layout})`` plays one episode on a hand-made
  :class:`~d2cbrl.env.layouts.Layout` (for tests and demonstrations; it must match ``G`` and
  ``N`` and be reachable); ``layout_index`` is ``-1`` meanwhile. Other option keys are ignored,
  as Gymnasium does.

Arguments

- ``grid_size`` (30): G ≥ 2.
- ``n_agents`` (2): N ≥ 1.
- ``view_size`` (9): F, odd, ``1 ≤ F ≤ 2G − 1`` (2G − 1 already shows the whole grid from
  any cell; a larger window would only add outside cells).
- ``n_obstacles`` (20): ``0 ≤ n_obstacles ≤ G² − N − 1`` (the cells left by starts and target).
- ``shift_every`` (100): episodes per layout, ≥ 1.
- ``max_steps`` (500): truncation horizon, ≥ 1 (the paper states none).
- ``global_coords`` (False): add ``position`` to the observation.
- ``collision`` (``"stay"``): what a collision does besides its penalty: ``"stay"`` (the agent
  stays put and goes on) or ``"terminate"`` (its episode ends, unsuccessful).
- ``render_mode`` (None): ``"rgb_array"`` or ``"ansi"``.
- ``shift_schedule`` (None → ``FullResample()``): what changes at a shift; a
  :class:`~d2cbrl.env.layouts.ShiftSchedule`, or the name of a built-in one
  (:data:`~d2cbrl.env.layouts.SHIFT_SCHEDULES`: ``"full_resample"``, ``"target_only"``,
  ``"obstacles_only"``, ``"drift_obstacles"``).

Invalid arguments, actions or options raise ``ValueError`` naming the problem, before any
state changes. Returned arrays are fresh every call; the layout's arrays are read-only.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from d2cbrl.checks import as_int, is_int
from d2cbrl.env.core import (
    Action,
    ViewChannel,
    move,
    padded_channels,
    reached_target,
    step_reward,
    view_at,
)
from d2cbrl.env.layouts import FullResample, Layout, LayoutSpec, ShiftSchedule, make_schedule
from d2cbrl.env.render import render_ansi, render_rgb

__all__ = ["ShiftGrid"]

N_ACTIONS = len(Action)
COLLISION_RULES = ("stay", "terminate")  # what a collision does besides its −50
Observation = dict[str, np.ndarray]


@dataclass(frozen=True)
class _CompiledLayout:
    """A layout with what every step needs precomputed."""

    layout: Layout
    index: int  # -1 for a hand-made layout
    padded: np.ndarray  # (4, G + 2p, G + 2p) uint8 static channels, read-only
    shortest_path: tuple[int, ...]  # (N,) BFS length from each start to the target


class ShiftGrid(ParallelEnv[str, Observation, int]):
    """Multi-agent gridworld with episodic distributional shift (see the module's env card)."""

    metadata: dict[str, Any] = {  # noqa: RUF012  # PettingZoo reads it from the class
        "name": "shift_grid_v0",
        "render_modes": ["rgb_array", "ansi"],
        "render_fps": 8,
        "is_parallelizable": True,
    }
    #: The name of each action, by its value (recordings write these).
    action_names: tuple[str, ...] = tuple(action.name.lower() for action in Action)
    #: C, the view's channels (:class:`~d2cbrl.env.core.ViewChannel`), known before one is built.
    view_channels: int = len(ViewChannel)

    def __init__(
        self,
        grid_size: int = 30,
        n_agents: int = 2,
        view_size: int = 9,
        n_obstacles: int = 20,
        shift_every: int = 100,
        max_steps: int = 500,
        global_coords: bool = False,
        collision: str = "stay",
        render_mode: str | None = None,
        shift_schedule: ShiftSchedule | str | None = None,
    ) -> None:
        self.grid_size = as_int(grid_size, "grid_size", minimum=2)
        self.n_agents = as_int(n_agents, "n_agents", minimum=1)
        self.view_size = as_int(view_size, "view_size", minimum=1)
        if self.view_size % 2 == 0:
            raise ValueError(f"view_size must be odd (the agent is the centre), got {view_size}")
        if self.view_size > 2 * self.grid_size - 1:
            raise ValueError(
                f"view_size must be <= 2*grid_size - 1 = {2 * self.grid_size - 1} "
                f"(that already shows the whole grid from any cell), got {view_size}"
            )
        self.n_obstacles = as_int(n_obstacles, "n_obstacles", minimum=0)
        free_cells = self.grid_size**2 - self.n_agents - 1
        if self.n_obstacles > free_cells:
            raise ValueError(
                f"n_obstacles={n_obstacles} exceeds the {free_cells} cells left by "
                f"{self.n_agents} start(s) and the target on a {self.grid_size}² grid"
            )
        self.shift_every = as_int(shift_every, "shift_every", minimum=1)
        self.max_steps = as_int(max_steps, "max_steps", minimum=1)
        if not isinstance(global_coords, bool):
            raise ValueError(f"global_coords must be a bool, got {global_coords!r}")
        self.global_coords = global_coords
        if collision not in COLLISION_RULES:
            raise ValueError(f"collision must be one of {COLLISION_RULES}, got {collision!r}")
        self.collision = collision
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be None or one of {self.metadata['render_modes']}, "
                f"got {render_mode!r}"
            )
        self.render_mode = render_mode
        if shift_schedule is None:
            shift_schedule = FullResample()
        elif isinstance(shift_schedule, str):
            shift_schedule = make_schedule(shift_schedule)
        elif not isinstance(shift_schedule, ShiftSchedule):
            raise ValueError(
                f"shift_schedule must have a layout(index, spec) method, got {shift_schedule!r}"
            )
        self.shift_schedule = shift_schedule

        self.possible_agents = [f"agent_{i}" for i in range(self.n_agents)]
        self.agents: list[str] = []
        self._agent_index = {agent: i for i, agent in enumerate(self.possible_agents)}
        # Built once: PettingZoo requires the same space object on every call.
        self.observation_spaces = {
            agent: self._make_observation_space() for agent in self.possible_agents
        }
        self.action_spaces = {agent: spaces.Discrete(N_ACTIONS) for agent in self.possible_agents}

        self._pad = self.view_size // 2
        self._spec: LayoutSpec | None = None
        self._compiled: _CompiledLayout | None = None
        self._episode = -1
        self._step_count = 0
        self._positions = np.zeros((self.n_agents, 2), dtype=np.int64)  # (N, 2)
        self._on_grid = np.zeros(self.n_agents, dtype=bool)  # (N,) not yet terminated
        self._live = np.zeros(0, dtype=np.int64)  # indices of the agents on the grid
        self._live_names: frozenset[str] = frozenset()
        self._padded = np.zeros((4, 1, 1), dtype=np.uint8)  # (4, G + 2p, G + 2p), per episode
        self._counts = np.zeros((self.grid_size, self.grid_size), dtype=np.int64)  # agents/cell

    def _make_observation_space(self) -> spaces.Dict:
        size = self.view_size
        entries: dict[str, spaces.Space[Any]] = {
            "view": spaces.Box(0, 1, (self.view_channels, size, size), dtype=np.uint8)
        }
        if self.global_coords:
            entries["position"] = spaces.Box(0, self.grid_size - 1, (2,), dtype=np.int64)
        return spaces.Dict(entries)

    # ------------------------------------------------------------------ PettingZoo API

    def observation_space(self, agent: str) -> spaces.Space[Any]:
        """The observation space of ``agent`` (the same object on every call)."""
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Space[Any]:
        """The action space of ``agent``: ``Discrete(4)`` (the same object on every call)."""
        return self.action_spaces[agent]

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Observation], dict[str, dict[str, Any]]]:
        """Start an episode: a new run if ``seed`` is given, else the run's next episode.

        Options: ``"episode"`` (int ≥ 0) jumps to that episode of the run; ``"layout"``
        (:class:`Layout`) plays this one episode on a hand-made layout.
        """
        episode_option, custom_layout = self._parse_options(options)
        if seed is not None and (not is_int(seed) or seed < 0):
            raise ValueError(f"seed must be None or an int >= 0, got {seed!r}")

        if seed is not None or self._spec is None:
            # Without a seed, draw entropy as Gymnasium does; keep it so the run is repeatable.
            run_seed = int(seed) if seed is not None else int(np.random.SeedSequence().entropy)  # type: ignore[arg-type]  # OS entropy: an int
            spec = LayoutSpec(run_seed, self.grid_size, self.n_agents, self.n_obstacles)
            episode = 0 if episode_option is None else episode_option
        else:
            spec = self._spec
            episode = self._episode + 1 if episode_option is None else episode_option

        if custom_layout is not None:
            compiled = self._compile(custom_layout, -1)
        else:
            index = episode // self.shift_every
            cached = self._compiled
            if cached is not None and cached.index == index and spec == self._spec:
                compiled = cached
            else:
                layout = self.shift_schedule.layout(index, spec)
                self._check_layout(layout, f"{self.shift_schedule!r}.layout({index})")
                compiled = self._compile(layout, index)

        # Everything validated and built: commit.
        self._spec = spec
        self._episode = episode
        self._compiled = compiled
        self._step_count = 0
        self._positions = compiled.layout.starts.copy()
        self._on_grid = np.ones(self.n_agents, dtype=bool)
        self._live = np.arange(self.n_agents)
        self._padded = compiled.padded.copy()
        self._counts = np.zeros((self.grid_size, self.grid_size), dtype=np.int64)
        self._move_occupancy(np.zeros((0, 2), dtype=np.int64), self._positions)
        self.agents = self.possible_agents[:]
        self._live_names = frozenset(self.agents)

        no_event = np.zeros(self.n_agents, dtype=bool)
        return self._observe(self._live), self._infos(self._live, no_event, no_event)

    def step(
        self, actions: Mapping[str, int | np.integer[Any]]
    ) -> tuple[
        dict[str, Observation],
        dict[str, float],
        dict[str, bool],
        dict[str, bool],
        dict[str, dict[str, Any]],
    ]:
        """Move every active agent at once; return obs, rewards, terminations, truncations, infos.

        ``actions`` must hold exactly one int in ``[0, 4)`` per agent in ``env.agents``. The
        returned dicts cover the agents that were active at the start of the step.
        """
        chosen = self._parse_actions(actions)  # (M,) in the order of self.agents
        compiled = self._compiled
        assert compiled is not None  # _parse_actions rejects a step before reset
        layout = compiled.layout

        acting = self._live  # (M,)
        before = self._positions[acting]  # (M, 2)
        after, collided = move(before, chosen, layout.obstacles)
        reached = reached_target(after, layout.target)
        rewards = step_reward(collided, reached)  # (M,)
        # Agents leaving the grid this step: at the target, or (terminate rule) at an obstacle.
        leaving = reached | collided if self.collision == "terminate" else reached

        self._positions[acting] = after
        self._step_count += 1
        truncated = self._step_count >= self.max_steps
        # Agents that leave the grid vanish from the others' views.
        self._move_occupancy(before, after[~leaving])
        self._on_grid[acting[leaving]] = False
        self._live = acting[~leaving]

        names = [self.possible_agents[i] for i in acting.tolist()]
        observations = self._observe(acting)
        infos = self._infos(acting, collided, reached)
        reached_list = leaving.tolist()
        terminations = dict(zip(names, reached_list, strict=True))
        truncations = {
            name: truncated and not done for name, done in zip(names, reached_list, strict=True)
        }
        reward_dict = dict(zip(names, rewards.tolist(), strict=True))

        self.agents = [] if truncated else [self.possible_agents[i] for i in self._live.tolist()]
        self._live_names = frozenset(self.agents)
        return observations, reward_dict, terminations, truncations, infos

    def render(self) -> np.ndarray | str | None:
        """The current frame: an ``(H, W, 3)`` uint8 array (``rgb_array``) or a str (``ansi``)."""
        if self.render_mode is None:
            gymnasium.logger.warn("render() called without a render_mode; returning None")
            return None
        if self._compiled is None:
            raise ValueError("render() called before reset()")
        layout = self._compiled.layout
        if self.render_mode == "rgb_array":
            return render_rgb(layout, self._positions, self._on_grid, view_size=self.view_size)
        header = (
            f"episode {self._episode}  layout {self._compiled.index}  "
            f"step {self._step_count}/{self.max_steps}"
        )
        return render_ansi(layout, self._positions, self._on_grid, header=header)

    def close(self) -> None:
        """Nothing to release: rendering keeps no window open."""

    # ------------------------------------------------------------------ public state

    @property
    def episode(self) -> int:
        """Index of the current episode in the run (−1 before the first reset)."""
        return self._episode

    @property
    def layout(self) -> Layout:
        """The current layout (read-only arrays)."""
        if self._compiled is None:
            raise ValueError("no layout before reset()")
        return self._compiled.layout

    @property
    def layout_index(self) -> int:
        """``episode // shift_every``; −1 before reset and while a hand-made layout is used."""
        return -1 if self._compiled is None else self._compiled.index

    @property
    def run_seed(self) -> int | None:
        """The run's seed (drawn from entropy if ``reset`` got none); None before reset."""
        return None if self._spec is None else self._spec.seed

    @property
    def step_count(self) -> int:
        """Steps taken in the current episode."""
        return self._step_count

    def __repr__(self) -> str:
        return (
            f"ShiftGrid(grid_size={self.grid_size}, n_agents={self.n_agents}, "
            f"view_size={self.view_size}, n_obstacles={self.n_obstacles}, "
            f"shift_every={self.shift_every}, max_steps={self.max_steps}, "
            f"global_coords={self.global_coords}, collision={self.collision!r}, "
            f"render_mode={self.render_mode!r}, "
            f"shift_schedule={self.shift_schedule!r})"
        )

    # ------------------------------------------------------------------ internals

    def _parse_options(self, options: object) -> tuple[int | None, Layout | None]:
        if options is None:
            return None, None
        if not isinstance(options, Mapping):
            raise ValueError(f"options must be a dict or None, got {type(options).__name__}")
        episode = options.get("episode")
        if episode is not None:
            episode = as_int(episode, 'options["episode"]', minimum=0)
        layout = options.get("layout")
        if layout is not None:
            self._check_layout(layout, 'options["layout"]')
        return episode, layout

    def _check_layout(self, layout: object, source: str) -> None:
        if not isinstance(layout, Layout):
            raise ValueError(f"{source} must be a Layout, got {type(layout).__name__}")
        if layout.grid_size != self.grid_size:
            raise ValueError(f"{source} is {layout.grid_size}² but grid_size={self.grid_size}")
        if layout.n_agents != self.n_agents:
            raise ValueError(f"{source} has {layout.n_agents} starts but n_agents={self.n_agents}")
        if not layout.reachable():
            raise ValueError(f"{source} has a start with no path to the target")

    def _compile(self, layout: Layout, index: int) -> _CompiledLayout:
        padded = padded_channels(layout.obstacles, layout.target, self.view_size)
        padded.flags.writeable = False
        distances = layout.distances()
        shortest = distances[layout.starts[:, 0], layout.starts[:, 1]]  # (N,)
        return _CompiledLayout(layout, index, padded, tuple(int(d) for d in shortest))

    def _parse_actions(self, actions: object) -> np.ndarray:
        if self._compiled is None:
            raise ValueError("step() called before reset()")
        if not self.agents:
            raise ValueError("step() called after the episode ended; call reset() first")
        if not isinstance(actions, Mapping):
            raise ValueError(f"actions must be a dict agent -> int, got {type(actions).__name__}")
        for agent in actions:
            if agent not in self._live_names:
                if agent in self._agent_index:
                    raise ValueError(f"action for {agent!r}, which is no longer active")
                raise ValueError(f"unknown agent id {agent!r}; agents are {self.possible_agents}")
        chosen = []
        for agent in self.agents:
            if agent not in actions:
                raise ValueError(f"missing action for active agent {agent!r}")
            action = actions[agent]
            if not is_int(action):
                raise ValueError(
                    f"action for {agent!r} must be an int in [0, {N_ACTIONS}), "
                    f"got {action!r} ({type(action).__name__})"
                )
            if not 0 <= action < N_ACTIONS:
                raise ValueError(f"action for {agent!r} must be in [0, {N_ACTIONS}), got {action}")
            chosen.append(int(action))
        return np.array(chosen, dtype=np.int64)

    def _move_occupancy(self, left: np.ndarray, entered: np.ndarray) -> None:
        """Agents at the ``(K, 2)`` cells ``left`` go, agents at ``entered`` arrive."""
        np.subtract.at(self._counts, (left[:, 0], left[:, 1]), 1)
        np.add.at(self._counts, (entered[:, 0], entered[:, 1]), 1)
        touched = np.concatenate([left, entered])  # (K + L, 2)
        occupied = self._counts[touched[:, 0], touched[:, 1]] > 0
        self._padded[ViewChannel.AGENTS, touched[:, 0] + self._pad, touched[:, 1] + self._pad] = (
            occupied
        )

    def _observe(self, indices: np.ndarray) -> dict[str, Observation]:
        centre = self._pad
        positions = self._positions.tolist()
        observations: dict[str, Observation] = {}
        for i in indices.tolist():
            row, col = positions[i]
            view = view_at(self._padded, row, col, self.view_size)  # (4, F, F) copy
            # The agent is not one of the "other agents": its centre shows only cell-mates.
            view[ViewChannel.AGENTS, centre, centre] = self._counts[row, col] > self._on_grid[i]
            entry = {"view": view}
            if self.global_coords:
                entry["position"] = np.array((row, col), dtype=np.int64)
            observations[self.possible_agents[i]] = entry
        return observations

    def _infos(
        self, indices: np.ndarray, collided: np.ndarray, reached: np.ndarray
    ) -> dict[str, dict[str, Any]]:
        assert self._compiled is not None
        layout_index = self._compiled.index
        shortest = self._compiled.shortest_path
        positions = self._positions.tolist()
        infos: dict[str, dict[str, Any]] = {}
        for k, i in enumerate(indices.tolist()):
            infos[self.possible_agents[i]] = {
                "position": (positions[i][0], positions[i][1]),
                "layout": layout_index,
                "shortest_path": shortest[i],
                "collision": bool(collided[k]),
                "reached_target": bool(reached[k]),
            }
        return infos
