"""POGEMA's maps and rules behind the environment protocol (:mod:`d2cbrl.env.protocol`).

POGEMA (partially observable multi-agent pathfinding; PyPI ``pogema``, installed by the
``pogema`` extra) is the standard benchmark of its field. :class:`PogemaEnv` runs the real
package — ``pogema.integrations.pettingzoo.parallel_env(GridConfig(...))`` — and adapts what
it returns; it copies none of POGEMA's rules.

Env card
========

==============  ===========================================================================
agents          ``agent_0 … agent_{N-1}`` (POGEMA's ``player_i``); ``on_target="finish"``: an
                agent that reaches its target leaves the grid (and ``env.agents``)
actions         ``Discrete(5)``, POGEMA's: 0 wait, 1 up, 2 down, 3 left, 4 right
                (:data:`ACTION_NAMES`)
view            ``(3, F, F)`` uint8, POGEMA's observation as 0/1 bytes (``F = 2·obs_radius + 1
                = env.view_size``): 0 obstacles (the map edge shows as a one-cell ring of
                obstacles), 1 agents (the agent itself at the centre), 2 the agent's own target
                (clipped onto the view's border while out of sight)
position        with ``env.global_coords``: ``(row, col)`` on the map, ``Box(0, (H−1, W−1))``
reward          ``reward="paper"`` (default): −1 per step, +50 on reaching the target, −50 for
                a move into an obstacle (as ShiftGrid); ``"pogema"``: POGEMA's own (+1 on
                reaching the target, else 0)
collisions      POGEMA makes a move into an obstacle a silent stay; the adapter reports it as
                ``collision`` (a move off the map is a stay without one, as on ShiftGrid). A
                move blocked by another agent (POGEMA's ``collision_system``: ``priority``,
                ``block_both`` or ``soft``) is a ``conflict``, counted apart
infos           ``position``, ``layout``, ``shortest_path`` (BFS from the start to the agent's
                own target), ``collision``, ``conflict``, ``reached_target``
episode end     every agent at its target, or ``max_steps`` (POGEMA's ``max_episode_steps``):
                the agents still on the grid are truncated
==============  ===========================================================================

Tasks (``env.pogema.targets``): ``per_agent`` — POGEMA's MAPF task, each agent its own target
(its own target channel is part of its view, so a case means "in this view, with my target
there, this move worked"); ``shared`` — one target for the whole team, the paper's task on
POGEMA maps.

Layouts and the shift
    Layout ``k = episode // shift_every`` is a pure function of ``(seed, k)``: a POGEMA random
    map (``height × width``, ``density``) generated from a seed drawn for ``k`` — or the fixed
    ``map`` — with starts and targets placed by POGEMA (``per_agent``) or drawn uniformly
    from the cells that reach one target (``shared``). POGEMA rebuilds its grid from
    ``GridConfig.seed`` at every ``reset()`` (``reset(seed=…)`` does not change it), so the
    adapter sets the seed per layout, and caches the layout as an explicit ``GridConfig``
    (map, starts, targets) whose reset rebuilds nothing random.

Benchmark metrics
    POGEMA writes its end-of-episode metrics (``ISR``, ``CSR``, ``ep_length`` in ``finish``
    mode) only into agent 0's info, which its PettingZoo wrapper drops once agent 0 has left;
    the adapter steps the wrapped environment itself and keeps them in
    :attr:`PogemaEnv.episode_metrics`. ISR, CSR, sum of costs and makespan follow from the
    per-agent episode rows (success, length) exactly.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from d2cbrl.checks import as_int, is_int
from d2cbrl.env.core import bfs_distances
from d2cbrl.env.factory import PogemaMissingError
from d2cbrl.env.layouts import ENV_STREAM
from d2cbrl.env.protocol import Observation

if TYPE_CHECKING:
    from d2cbrl.config import EnvConfig

__all__ = ["ACTION_NAMES", "PogemaEnv", "parse_map", "require_pogema"]

#: POGEMA's actions, in the order of its ``GridConfig.MOVES``.
ACTION_NAMES = ("wait", "up", "down", "left", "right")
# (5, 2): (d_row, d_col) of each action; checked against POGEMA's MOVES when a layout is built.
MOVES = np.array([[0, 0], [-1, 0], [1, 0], [0, -1], [0, 1]], dtype=np.int64)
MOVES.flags.writeable = False
_MOVES = [tuple(move) for move in MOVES.tolist()]
POGEMA_STREAM = 2  # spawn key of the POGEMA layouts under ENV_STREAM (ShiftGrid uses 0 and 1)
MAX_LAYOUT_TRIES = 100  # placement redraws before a layout is declared impossible
CACHED_LAYOUTS = 2  # layouts kept built: the current one and the one before a resume's jump
STEP_REWARD, TARGET_REWARD, COLLISION_REWARD = -1.0, 50.0, -50.0  # the paper's (Section VI-A)
TARGETS = ("per_agent", "shared")
REWARDS = ("paper", "pogema")
COLLISION_SYSTEMS = ("priority", "block_both", "soft")
FREE, OBSTACLE = ".", "#"


@dataclass(frozen=True)
class _Pogema:
    """The parts of the pogema package the adapter uses."""

    GridConfig: Any
    Grid: Any
    parallel_env: Any
    generate_obstacles: Any


def require_pogema() -> _Pogema:
    """The pogema package's parts; :class:`PogemaMissingError` saying how to install it when
    it is missing."""
    try:
        from pogema import GridConfig
        from pogema.generator import generate_obstacles
        from pogema.grid import Grid
        from pogema.integrations.pettingzoo import parallel_env
    except ImportError as error:
        raise PogemaMissingError(
            "env.kind=pogema needs the pogema package: pip install 'd2cbrl[pogema]' "
            f"(pogema 1.4.0 needs Python < 3.13) — {error}"
        ) from None
    return _Pogema(GridConfig, Grid, parallel_env, generate_obstacles)


def parse_map(text: str, field: str = "env.pogema.map") -> np.ndarray:
    """``(H, W)`` bool obstacles of an ASCII map: rows of ``.`` (free) and ``#`` (obstacle),
    one per line (spaces within a line are ignored), or on one line separated by spaces (as
    POGEMA writes its maps); ValueError naming ``field`` for anything else."""
    if not isinstance(text, str):
        raise ValueError(f"{field} must be a string of '.' and '#' rows, got {text!r}")
    if "\n" in text.strip():
        rows = [line.replace(" ", "") for line in text.strip().splitlines() if line.strip()]
    else:
        rows = text.split()
    if not rows:
        raise ValueError(f"{field} is empty")
    for r, row in enumerate(rows):
        bad = set(row) - {FREE, OBSTACLE}
        if bad:
            raise ValueError(f"{field}: row {r} has {sorted(bad)}; only '.' and '#' are allowed")
        if len(row) != len(rows[0]):
            raise ValueError(f"{field}: row {r} has {len(row)} cells, row 0 has {len(rows[0])}")
    if len(rows) < 2 or len(rows[0]) < 2:
        raise ValueError(f"{field} must be at least 2×2, got {len(rows)}×{len(rows[0])}")
    return np.array([[c == OBSTACLE for c in row] for row in rows], dtype=bool)


@dataclass(frozen=True)
class _Layout:
    """One built layout: POGEMA's environment on an explicit GridConfig, and what steps need."""

    index: int
    env: Any  # pogema's PettingZoo ParallelEnv (its .pogema: the wrapped gymnasium env)
    obstacles: np.ndarray  # (H, W) bool, read-only
    obstacle_rows: list[list[bool]]  # the same, as lists (read by every step)
    starts: np.ndarray  # (N, 2) int64
    targets: np.ndarray  # (N, 2) int64
    shortest_path: tuple[int, ...]


class PogemaEnv(ParallelEnv[str, Observation, int]):
    """POGEMA behind the environment protocol (see the module's env card)."""

    metadata: dict[str, Any] = {  # noqa: RUF012  # PettingZoo reads it from the class
        "name": "d2cbrl_pogema_v0",
        "render_modes": ["ansi"],
        "is_parallelizable": True,
    }

    def __init__(
        self,
        *,
        n_agents: int = 2,
        view_size: int = 9,
        shift_every: int = 100,
        max_steps: int = 500,
        global_coords: bool = False,
        targets: str = "per_agent",
        height: int = 32,
        width: int = 32,
        density: float = 0.3,
        map: str | None = None,  # POGEMA's own name for it
        collision_system: str = "priority",
        reward: str = "paper",
        render_mode: str | None = None,
    ) -> None:
        self.n_agents = as_int(n_agents, "n_agents", minimum=1)
        self.view_size = as_int(view_size, "view_size", minimum=3)
        if self.view_size % 2 == 0:
            raise ValueError(
                f"view_size must be odd: POGEMA's views are 2·obs_radius + 1, got {view_size}"
            )
        self.obs_radius = self.view_size // 2
        self.shift_every = as_int(shift_every, "shift_every", minimum=1)
        self.max_steps = as_int(max_steps, "max_steps", minimum=1)
        if not isinstance(global_coords, bool):
            raise ValueError(f"global_coords must be a bool, got {global_coords!r}")
        self.global_coords = global_coords
        for name, value, choices in (
            ("targets", targets, TARGETS),
            ("reward", reward, REWARDS),
            ("collision_system", collision_system, COLLISION_SYSTEMS),
        ):
            if value not in choices:
                raise ValueError(f"pogema.{name} must be one of {choices}, got {value!r}")
        self.targets, self.reward, self.collision_system = targets, reward, collision_system
        self.density = float(density)
        self.fixed_map = None if map is None else parse_map(map)
        if self.fixed_map is None:
            self.height = as_int(height, "pogema.height", minimum=2)
            self.width = as_int(width, "pogema.width", minimum=2)
            if not 0 <= self.density < 1:
                raise ValueError(f"pogema.density must be in [0, 1), got {density!r}")
        else:
            self.height, self.width = self.fixed_map.shape
            free = int((~self.fixed_map).sum())
            needed = self.n_agents + 1 if targets == "shared" else 2 * self.n_agents
            if free < needed:
                raise ValueError(
                    f"env.pogema.map has {free} free cells; {self.n_agents} agents with "
                    f"{targets} targets need {needed}"
                )
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be None or one of {self.metadata['render_modes']} (POGEMA "
                f"draws text frames only), got {render_mode!r}"
            )
        self.render_mode = render_mode
        # Asked for after every argument is checked, so that a config can be checked (and a
        # POGEMA run's config.json read) where the package is missing (see EnvConfig).
        self._pogema = require_pogema()

        self.possible_agents = [f"agent_{i}" for i in range(self.n_agents)]
        self.agents: list[str] = []
        self._agent_index = {agent: i for i, agent in enumerate(self.possible_agents)}
        view = spaces.Box(0, 1, (3, self.view_size, self.view_size), dtype=np.uint8)
        entries: dict[str, spaces.Space[Any]] = {"view": view}
        if global_coords:
            high = np.array([self.height - 1, self.width - 1], dtype=np.int64)
            entries["position"] = spaces.Box(np.zeros(2, np.int64), high, dtype=np.int64)
        self.observation_spaces = {a: spaces.Dict(entries) for a in self.possible_agents}
        self.action_spaces = {a: spaces.Discrete(len(ACTION_NAMES)) for a in self.possible_agents}

        self._seed: int | None = None
        self._episode = -1
        self._layouts: OrderedDict[tuple[int, int], _Layout] = OrderedDict()
        self._layout: _Layout | None = None
        self._grid: Any = None  # POGEMA's Grid of the episode
        self._positions: list[tuple[int, int]] = []  # each agent's (row, col) on the map
        self._on_grid = [False] * self.n_agents
        self._live_names: frozenset[str] = frozenset()
        self.episode_metrics: dict[str, float] = {}

    @classmethod
    def from_config(cls, config: EnvConfig, render_mode: str | None = None) -> PogemaEnv:
        """The adapter of a run's ``config.env`` (``kind="pogema"``)."""
        p = config.pogema
        return cls(
            n_agents=config.n_agents,
            view_size=config.view_size,
            shift_every=config.shift_every,
            max_steps=config.max_steps,
            global_coords=config.global_coords,
            targets=p.targets,
            height=p.height,
            width=p.width,
            density=p.density,
            map=p.map,
            collision_system=p.collision_system,
            reward=p.reward,
            render_mode=render_mode,
        )

    # ------------------------------------------------------------------ PettingZoo API

    def observation_space(self, agent: str) -> spaces.Space[Any]:
        """The observation space of ``agent`` (the same object on every call)."""
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Space[Any]:
        """``Discrete(5)``: wait, up, down, left, right (the same object on every call)."""
        return self.action_spaces[agent]

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Observation], dict[str, dict[str, Any]]]:
        """Start an episode: a new run if ``seed`` is given, else the run's next episode;
        ``options={"episode": e}`` jumps to episode ``e`` (its layout, exactly)."""
        episode_option = None
        if options is not None:
            if not isinstance(options, Mapping):
                raise ValueError(f"options must be a dict or None, got {type(options).__name__}")
            if options.get("episode") is not None:
                episode_option = as_int(options["episode"], 'options["episode"]', minimum=0)
        if seed is not None and (not is_int(seed) or seed < 0):
            raise ValueError(f"seed must be None or an int >= 0, got {seed!r}")
        if seed is not None or self._seed is None:
            run_seed = int(seed) if seed is not None else int(np.random.SeedSequence().entropy)  # type: ignore[arg-type]  # OS entropy: an int
            episode = 0 if episode_option is None else episode_option
        else:
            run_seed = self._seed
            episode = self._episode + 1 if episode_option is None else episode_option

        layout = self._layout_for(run_seed, episode // self.shift_every)
        raw_obs, _ = layout.env.pogema.reset()
        self._seed, self._episode, self._layout = run_seed, episode, layout
        self._grid = layout.env.pogema.unwrapped.grid
        self._positions = [(int(r), int(c)) for r, c in layout.starts.tolist()]
        self._on_grid = [True] * self.n_agents
        self.agents = self.possible_agents[:]
        self._live_names = frozenset(self.agents)
        self.episode_metrics = {}
        everyone = list(range(self.n_agents))
        no = [False] * self.n_agents
        return self._observe(raw_obs, everyone), self._infos(everyone, no, no, no)

    def step(
        self, actions: Mapping[str, int | np.integer[Any]]
    ) -> tuple[
        dict[str, Observation],
        dict[str, float],
        dict[str, bool],
        dict[str, bool],
        dict[str, dict[str, Any]],
    ]:
        """Every active agent moves at once (POGEMA's step); obs, rewards, terminations,
        truncations and infos of the agents that acted."""
        chosen = self._parse_actions(actions)  # N ints; 0 (wait) for agents off the grid
        layout = self._layout
        assert layout is not None  # _parse_actions rejects a step before reset
        acting = [i for i in range(self.n_agents) if self._on_grid[i]]
        before = self._positions
        raw_obs, raw_rewards, terminated, truncated, raw_infos = layout.env.pogema.step(chosen)
        r = self.obs_radius
        after = [(x - r, y - r) for x, y in self._grid.positions_xy]  # on the map
        self._positions = after

        # Plain Python on purpose: for a handful of agents it is several times cheaper than
        # the same few operations as numpy calls, and the step is what a benchmark times.
        obstacles, height, width = layout.obstacle_rows, self.height, self.width
        collided, conflict, reached = [False] * self.n_agents, [False] * self.n_agents, []
        for i in acting:
            action = chosen[i]
            if action:
                row, col = before[i]
                d_row, d_col = _MOVES[action]
                row, col = row + d_row, col + d_col
                if 0 <= row < height and 0 <= col < width:  # off the map: a stay, no collision
                    collided[i] = obstacles[row][col]
                    conflict[i] = not collided[i] and after[i] == before[i]
        reached = [bool(terminated[i]) and self._on_grid[i] for i in range(self.n_agents)]
        if self.reward == "paper":
            rewards = [
                STEP_REWARD + TARGET_REWARD * reached[i] + COLLISION_REWARD * collided[i]
                for i in range(self.n_agents)
            ]
        else:
            rewards = [float(v) for v in raw_rewards]
        if raw_infos and "metrics" in raw_infos[0]:
            self.episode_metrics = dict(raw_infos[0]["metrics"])
        horizon = bool(all(truncated))

        observations = self._observe(raw_obs, acting)
        infos = self._infos(acting, collided, conflict, reached)
        names = self.possible_agents
        terminations = {names[i]: reached[i] for i in acting}
        truncations = {names[i]: horizon and not reached[i] for i in acting}
        reward_dict = {names[i]: rewards[i] for i in acting}
        self._on_grid = [on and not done for on, done in zip(self._on_grid, reached, strict=True)]
        self.agents = [] if horizon else [names[i] for i in acting if not reached[i]]
        self._live_names = frozenset(self.agents)
        return observations, reward_dict, terminations, truncations, infos

    def render(self) -> str | None:
        """POGEMA's text frame of the current state (``render_mode="ansi"``)."""
        if self.render_mode is None:
            return None
        if self._layout is None:
            raise ValueError("render() called before reset()")
        return str(self._layout.env.pogema.unwrapped.grid.render(mode="ansi"))

    def close(self) -> None:
        """Nothing to release."""

    @property
    def episode(self) -> int:
        """The current episode (−1 before the first reset)."""
        return self._episode

    @property
    def layout_index(self) -> int:
        """``episode // shift_every`` (−1 before the first reset)."""
        return -1 if self._layout is None else self._layout.index

    @property
    def run_seed(self) -> int | None:
        """The run's seed (drawn from entropy if ``reset`` got none); None before reset."""
        return self._seed

    @property
    def obstacles(self) -> np.ndarray:
        """``(H, W)`` bool obstacles of the current layout (read-only)."""
        if self._layout is None:
            raise ValueError("no layout before reset()")
        return self._layout.obstacles

    @property
    def targets_xy(self) -> np.ndarray:
        """``(N, 2)`` each agent's target ``(row, col)`` in the current layout."""
        if self._layout is None:
            raise ValueError("no layout before reset()")
        return self._layout.targets.copy()

    def __repr__(self) -> str:
        where = (
            "map=<fixed>"
            if self.fixed_map is not None
            else (f"height={self.height}, width={self.width}, density={self.density}")
        )
        return (
            f"PogemaEnv(n_agents={self.n_agents}, view_size={self.view_size}, {where}, "
            f"targets={self.targets!r}, shift_every={self.shift_every}, "
            f"max_steps={self.max_steps}, collision_system={self.collision_system!r}, "
            f"reward={self.reward!r}, global_coords={self.global_coords})"
        )

    # ------------------------------------------------------------------ layouts

    def _layout_for(self, run_seed: int, index: int) -> _Layout:
        key = (run_seed, index)
        cached = self._layouts.get(key)
        if cached is not None:
            self._layouts.move_to_end(key)
            return cached
        layout = self._build_layout(run_seed, index)
        self._layouts[key] = layout
        while len(self._layouts) > CACHED_LAYOUTS:
            self._layouts.popitem(last=False)
        return layout

    def _build_layout(self, run_seed: int, index: int) -> _Layout:
        """Layout ``index`` of run ``run_seed``: a pure function of the two."""
        grid_config_cls = self._pogema.GridConfig
        stream = np.random.SeedSequence(run_seed, spawn_key=(ENV_STREAM, POGEMA_STREAM, index))
        for child in stream.spawn(MAX_LAYOUT_TRIES):
            seed = int(child.generate_state(1, np.uint32)[0])
            placed = self._place(grid_config_cls, seed)
            if placed is not None:
                break
        else:
            source = "env.pogema.map" if self.fixed_map is not None else "env.pogema.density"
            raise ValueError(
                f"layout {index} of seed {run_seed}: no placement of {self.n_agents} agents with "
                f"reachable {self.targets} targets in {MAX_LAYOUT_TRIES} draws; lower "
                f"{source} or env.n_agents"
            )
        obstacles, starts, targets = placed
        config = grid_config_cls(
            map=obstacles.astype(int).tolist(),
            agents_xy=starts.tolist(),
            targets_xy=targets.tolist(),
            num_agents=self.n_agents,
            obs_radius=self.obs_radius,
            max_episode_steps=self.max_steps,
            collision_system=self.collision_system,
            on_target="finish",
            seed=seed,
        )
        if [list(m) for m in config.MOVES] != MOVES.tolist():
            raise RuntimeError(f"this pogema moves {config.MOVES}, the adapter knows {MOVES}")
        env = self._pogema.parallel_env(config)
        shortest = []
        for start, target in zip(starts, targets, strict=True):
            distances = bfs_distances(obstacles, (int(target[0]), int(target[1])))
            shortest.append(int(distances[start[0], start[1]]))
        obstacles.flags.writeable = False
        rows = obstacles.tolist()
        return _Layout(index, env, obstacles, rows, starts, targets, tuple(shortest))

    def _place(
        self, grid_config_cls: Any, seed: int
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """Obstacles, starts and targets drawn from ``seed``; None if this draw cannot place
        the team (too dense, or no target that every start reaches)."""
        size = {"height": self.height, "width": self.width}
        if self.fixed_map is None:
            draw = {**size, "density": self.density}
        else:
            draw = {"map": self.fixed_map.astype(int).tolist()}
        common = {"num_agents": self.n_agents, "obs_radius": self.obs_radius, "seed": seed}
        if self.targets == "per_agent":
            try:  # POGEMA's own generator places starts and targets (one component each)
                grid = self._pogema.Grid(grid_config_cls(**draw, **common))
            except OverflowError:
                return None
            obstacles = grid.get_obstacles(ignore_borders=True).astype(bool)
            starts = np.array(grid.get_agents_xy(ignore_borders=True), dtype=np.int64)
            targets = np.array(grid.get_targets_xy(ignore_borders=True), dtype=np.int64)
            if len(starts) != self.n_agents:
                return None
            return obstacles, starts, targets
        # shared: POGEMA's obstacles; one target and N starts that reach it, drawn uniformly.
        if self.fixed_map is None:
            config = grid_config_cls(**draw, **common)
            obstacles = self._pogema.generate_obstacles(config).astype(bool)
        else:
            obstacles = self.fixed_map.copy()
        rng = np.random.default_rng(seed)
        free = np.flatnonzero(~obstacles.ravel())
        if free.size < self.n_agents + 1:
            return None
        target_flat = int(rng.choice(free))
        target = divmod(target_flat, self.width)
        distances = bfs_distances(obstacles, target)
        reach = np.flatnonzero(distances.ravel() > 0)
        if reach.size < self.n_agents:
            return None
        chosen = rng.choice(reach, size=self.n_agents, replace=False)
        starts = np.stack(np.divmod(chosen, self.width), axis=1).astype(np.int64)
        targets = np.tile(np.array(target, dtype=np.int64), (self.n_agents, 1))
        return obstacles, starts, targets

    # ------------------------------------------------------------------ internals

    def _parse_actions(self, actions: object) -> list[int]:
        if self._layout is None:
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
        chosen = [0] * self.n_agents
        n_actions = len(ACTION_NAMES)
        for agent in self.agents:
            if agent not in actions:
                raise ValueError(f"missing action for active agent {agent!r}")
            action = actions[agent]
            if not is_int(action) or not 0 <= action < n_actions:
                raise ValueError(
                    f"action for {agent!r} must be an int in [0, {n_actions}), got {action!r}"
                )
            chosen[self._agent_index[agent]] = int(action)
        return chosen

    def _observe(self, raw: list[np.ndarray], indices: list[int]) -> dict[str, Observation]:
        observations: dict[str, Observation] = {}
        for i in indices:
            entry = {"view": raw[i].astype(np.uint8)}  # POGEMA's 0/1 floats as bytes
            if self.global_coords:
                entry["position"] = np.array(self._positions[i], dtype=np.int64)
            observations[self.possible_agents[i]] = entry
        return observations

    def _infos(
        self,
        indices: list[int],
        collided: list[bool],
        conflict: list[bool],
        reached: list[bool],
    ) -> dict[str, dict[str, Any]]:
        assert self._layout is not None
        index, shortest = self._layout.index, self._layout.shortest_path
        return {
            self.possible_agents[i]: {
                "position": self._positions[i],
                "layout": index,
                "shortest_path": shortest[i],
                "collision": collided[i],
                "conflict": conflict[i],
                "reached_target": reached[i],
            }
            for i in indices
        }
