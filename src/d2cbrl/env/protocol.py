"""What Algorithm 1's loop needs from an environment: the one environment protocol.

Any multi-agent grid world that satisfies :class:`EpisodicGridEnv` can be trained on by every
learner of d2cbrl; :class:`~d2cbrl.env.ShiftGrid` (the paper's world) and
:class:`~d2cbrl.env.pogema.PogemaEnv` (POGEMA maps) do. The contract, in full:

API
    A PettingZoo ``ParallelEnv``: ``possible_agents`` is fixed for the environment's life;
    ``agents`` holds the agents still acting and only shrinks within an episode (an agent that
    is terminated or truncated leaves it after the step that reported it). ``step`` takes one
    int action per agent in ``agents`` and returns dicts over the agents that acted.

Episodes and layouts
    ``reset(seed=s, options={"episode": e})`` puts the environment at episode ``e`` of run
    ``s``; ``reset()`` advances to the next episode. The layout of episode ``e`` is layout
    ``k = e // shift_every``, a pure function of ``(s, k)`` — never of the actions taken — so a
    run resumed from a checkpoint meets exactly the layouts of an uninterrupted one, and every
    algorithm run with one seed meets the same ones (paired comparisons). ``episode`` and
    ``layout_index`` (``k``) are readable after a reset.

Observations (every agent, at reset and after every step it acted in)
    A dict: ``"view"`` an egocentric ``(C, F, F)`` uint8 array of 0/1 with the agent at the
    centre ``[:, F // 2, F // 2]``; and ``"position"`` its ``(row, col)`` (int64) when the
    environment observes global coordinates, else absent. The observation space is a
    ``spaces.Dict`` with a ``"view"`` ``Box`` of that shape and, with coordinates, a
    ``"position"`` ``Box`` whose ``high`` is ``(rows − 1, cols − 1)``.

Actions
    ``spaces.Discrete(A)``: the learners act in ``[0, A)``.

Infos (every agent that is observed)
    ``position`` ``(row, col)``, ``collision`` (bool: the agent bumped into an obstacle in this
    step), ``reached_target`` (bool: it reached its target in this step), both False at reset;
    ``shortest_path`` at reset: the length of its shortest path from its start to its target
    (the convergence metric's yardstick). Environments may add more keys (POGEMA's adapter adds
    agent–agent ``conflict``).

Frames (optional)
    ``metadata["render_modes"]`` lists what ``render()`` can draw; recordings and GIFs need
    ``"rgb_array"`` (an ``(H, W, 3)`` uint8 array) and are refused before a run starts where the
    environment lacks it. An ``action_names`` tuple (the name of each action by its value), if
    present, names the actions in a recording's step trace.

Nothing else is read: the number of view channels ``C``, the view side ``F``, the number of
actions ``A`` and the coordinate ranges come from the spaces (:func:`env_spec`), never from
constants, and the learners' networks, replay, case problems and checkpoints are sized by them.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, NamedTuple, Protocol, runtime_checkable

import numpy as np
from gymnasium import spaces

__all__ = ["EnvSpec", "EpisodicGridEnv", "Observation", "env_spec", "protocol_test"]

#: One agent's observation: ``{"view": (C, F, F) uint8, "position": (2,) int64 (optional)}``.
Observation = dict[str, np.ndarray]


@runtime_checkable
class EpisodicGridEnv(Protocol):
    """A PettingZoo ``ParallelEnv`` with the episode and layout contract of this module."""

    possible_agents: list[str]
    agents: list[str]

    def observation_space(self, agent: str) -> spaces.Space[Any]:
        """The agent's ``spaces.Dict`` (``"view"``, optional ``"position"``)."""
        ...

    def action_space(self, agent: str) -> spaces.Space[Any]:
        """The agent's ``spaces.Discrete(A)``."""
        ...

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Observation], dict[str, dict[str, Any]]]:
        """Episode ``options["episode"]`` of run ``seed``, or the next episode."""
        ...

    def step(
        self, actions: Mapping[str, int]
    ) -> tuple[
        dict[str, Observation],
        dict[str, float],
        dict[str, bool],
        dict[str, bool],
        dict[str, dict[str, Any]],
    ]:
        """One simultaneous move of every agent in ``agents``."""
        ...

    def render(self) -> np.ndarray | str | None:
        """The current frame (``rgb_array``: an ``(H, W, 3)`` uint8 array)."""
        ...

    @property
    def episode(self) -> int:
        """The current episode index (−1 before the first reset)."""
        ...

    @property
    def layout_index(self) -> int:
        """``episode // shift_every``, the current layout's index."""
        ...


class EnvSpec(NamedTuple):
    """The sizes the learners are built with, read from an environment's spaces."""

    n_agents: int
    view_shape: tuple[int, int, int]  # (C, F, F)
    n_actions: int  # A: actions are 0 … A − 1
    position_high: tuple[int, int] | None  # (rows − 1, cols − 1); None without coordinates

    @property
    def view_channels(self) -> int:
        """C, the number of view channels."""
        return self.view_shape[0]

    @property
    def view_size(self) -> int:
        """F, the side of the square view."""
        return self.view_shape[1]

    @property
    def view_bytes(self) -> int:
        """C·F·F, the bytes of one view (and of a case problem without coordinates)."""
        c, f, _ = self.view_shape
        return c * f * f


def env_spec(env: EpisodicGridEnv) -> EnvSpec:
    """The :class:`EnvSpec` of ``env``, read from its first agent's spaces (every agent must
    have the same); ValueError naming what does not follow the protocol."""
    agents = list(env.possible_agents)
    if not agents:
        raise ValueError("environment has no possible_agents")
    first = agents[0]
    observation, action = env.observation_space(first), env.action_space(first)
    for agent in agents[1:]:
        if env.observation_space(agent) != observation or env.action_space(agent) != action:
            raise ValueError(f"agent {agent!r} has other spaces than {first!r}")
    if not isinstance(observation, spaces.Dict) or "view" not in observation.spaces:
        raise ValueError(f"observation space must be a Dict with a 'view', got {observation}")
    view = observation.spaces["view"]
    if not isinstance(view, spaces.Box) or view.dtype != np.uint8 or len(view.shape) != 3:
        raise ValueError(f"observation 'view' must be a (C, F, F) uint8 Box, got {view}")
    c, f, f2 = (int(v) for v in view.shape)
    if f != f2 or f % 2 == 0:
        raise ValueError(f"observation 'view' must be (C, F, F) with F odd, got {view.shape}")
    extra = set(observation.spaces) - {"view", "position"}
    if extra:
        raise ValueError(f"observation has keys {sorted(extra)} beyond 'view' and 'position'")
    position_high = None
    if "position" in observation.spaces:
        position = observation.spaces["position"]
        if not isinstance(position, spaces.Box) or position.shape != (2,):
            raise ValueError(f"observation 'position' must be a (2,) Box, got {position}")
        if (position.low != 0).any() or (position.high < 1).any():
            raise ValueError(
                f"observation 'position' must range over [0, high ≥ 1], got {position}"
            )
        position_high = (int(position.high[0]), int(position.high[1]))
    if not isinstance(action, spaces.Discrete) or int(action.start) != 0:
        raise ValueError(f"action space must be Discrete(A) starting at 0, got {action}")
    return EnvSpec(len(agents), (c, f, f), int(action.n), position_high)


def protocol_test(
    env: EpisodicGridEnv, *, seed: int = 0, episodes: int = 3, steps: int = 30
) -> None:
    """Check that ``env`` keeps the contract of this module (like PettingZoo's ``api_test``,
    which it complements); AssertionError naming the first breach.

    Plays ``episodes`` episodes of at most ``steps`` random steps from ``reset(seed=seed)``,
    then jumps back with ``options={"episode": e}`` and asserts the same first observations and
    infos: the layout is a function of ``(seed, e)`` alone.
    """
    spec = env_spec(env)
    rng = np.random.default_rng(seed)
    firsts = []
    for e in range(episodes):
        observations, infos = env.reset(seed=seed) if e == 0 else env.reset()
        assert env.episode == e, f"after {e + 1} resets env.episode is {env.episode}"
        assert list(env.agents) == list(env.possible_agents), "reset must activate every agent"
        _check_observed(spec, observations, infos, env.agents, at_reset=True)
        firsts.append((observations, infos, env.layout_index))
        agents = list(env.agents)
        for _ in range(steps):
            if not env.agents:
                break
            actions = {a: int(rng.integers(spec.n_actions)) for a in env.agents}
            observations, rewards, terminations, truncations, infos = env.step(actions)
            assert set(rewards) == set(actions), "step must reward exactly the agents that acted"
            _check_observed(spec, observations, infos, list(actions), at_reset=False)
            left = [a for a in actions if terminations[a] or truncations[a]]
            assert set(env.agents) <= set(agents), "env.agents may only shrink within an episode"
            assert not set(left) & set(env.agents), "a finished agent must leave env.agents"
            agents = list(env.agents)
    for e in reversed(range(episodes)):
        observations, infos = env.reset(seed=seed, options={"episode": e})
        expected_obs, expected_infos, layout = firsts[e]
        assert env.episode == e and env.layout_index == layout, f"episode {e}: wrong layout"
        for agent in env.possible_agents:
            for key, value in expected_obs[agent].items():
                assert np.array_equal(observations[agent][key], value), (
                    f"episode {e}: reset(options={{'episode': {e}}}) shows {agent} another {key}"
                )
            for key in ("position", "shortest_path"):
                assert infos[agent][key] == expected_infos[agent][key], (
                    f"episode {e}: reset(options={{'episode': {e}}}) gives {agent} another {key}"
                )


def _check_observed(
    spec: EnvSpec,
    observations: dict[str, Observation],
    infos: dict[str, dict[str, Any]],
    agents: list[str],
    *,
    at_reset: bool,
) -> None:
    assert set(observations) == set(agents), "observations must cover the agents that acted"
    for agent in agents:
        obs, info = observations[agent], infos[agent]
        view = obs["view"]
        assert view.shape == spec.view_shape and view.dtype == np.uint8, (
            f"{agent}: view {view.shape} {view.dtype}, spaces say {spec.view_shape} uint8"
        )
        assert ((view == 0) | (view == 1)).all(), f"{agent}: view must hold 0/1"
        assert ("position" in obs) == (spec.position_high is not None), (
            f"{agent}: 'position' must be observed exactly when the space has it"
        )
        for key in ("position", "collision", "reached_target"):
            assert key in info, f"{agent}: info lacks {key!r}"
        if at_reset:
            assert "shortest_path" in info, f"{agent}: info at reset lacks 'shortest_path'"
            assert not info["collision"] and not info["reached_target"], (
                f"{agent}: collision / reached_target must be False at reset"
            )
        if "position" in obs:
            assert tuple(int(v) for v in obs["position"]) == tuple(info["position"]), (
                f"{agent}: observed position differs from info['position']"
            )
