"""A team of N decentralised agents: DQN + case memory + (optional) channel.

The five algorithms are compositions, not subclasses (see :func:`make_learner`):

=================  ==============  ===============================  ==========================
algorithm          DQN             case memory                      channel carries
=================  ==============  ===============================  ==========================
``idqn``           per agent       :class:`NoCaseMemory`            nothing (no channel)
``dqn_sh_cbr``     per agent       :class:`SharedCaseMemory`        nothing (no channel)
``d2cbrl``         per agent       :class:`DistributedCaseMemory`   cases (``sharing=False``:
                                                                    no channel)
``shared_replay``  per agent       :class:`NoCaseMemory`            transitions
``param_sharing``  one for all     :class:`NoCaseMemory`            nothing (no channel)
=================  ==============  ===============================  ==========================

"Per agent": every agent keeps its own weights and replay; the N networks are evaluated and
trained as one batched computation (:class:`~d2cbrl.rl.BatchedDQN`), which is numerically the
same as N separate networks. "One for all": :class:`~d2cbrl.rl.shared.SharedDQN`, one network
and one replay for the team (its module docstring gives our reading of its replay and update
schedule). What a channel carries and where it lands: :mod:`d2cbrl.learners.sharing`.

:attr:`Learner.poolable` is True iff :attr:`Learner.dqn` is a plain per-agent
:class:`~d2cbrl.rl.BatchedDQN` of the run's N agents, whose update may be pooled with other
runs'; for ``param_sharing`` it is False (its ``dqn`` is a :class:`SharedDQN`).
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from typing import Any

import numpy as np
import torch

from d2cbrl.cbr import OthersTCB, OwnTCB, no_interference, problem_bytes
from d2cbrl.comm import Channel
from d2cbrl.config import CASE_LEARNERS, TrainConfig
from d2cbrl.env import EnvSpec, env_spec, make_env
from d2cbrl.learners.case_memory import (
    CaseMemory,
    DistributedCaseMemory,
    NoCaseMemory,
    SharedCaseMemory,
)
from d2cbrl.learners.selection import Choice, decay_epsilon, select_action
from d2cbrl.learners.sharing import CaseSharing, Sharing, TransitionSharing
from d2cbrl.rl import BatchedDQN, Transition
from d2cbrl.rl.shared import SharedDQN


def problem_size(spec: EnvSpec) -> int:
    """Length in bytes of a case problem: the ``(C, F, F)`` view, plus two int64 coordinates
    if the environment observes them (:func:`d2cbrl.cbr.make_problem`,
    :func:`d2cbrl.cbr.problem_bytes`)."""
    return problem_bytes(spec.view_channels, spec.view_size, spec.position_high is not None)


def run_env_spec(config: TrainConfig) -> EnvSpec:
    """The :class:`~d2cbrl.env.EnvSpec` of the run's environment, read from the spaces of the
    environment ``config.env`` builds (building one draws nothing)."""
    return env_spec(make_env(config.env))


def make_case_memory(config: TrainConfig, spec: EnvSpec) -> CaseMemory:
    """The case memory of ``config.algo``; exact retrieval (Eq. 4) iff global coordinates."""
    size = problem_size(spec)
    exact = spec.position_high is not None
    if config.algo not in CASE_LEARNERS:
        return NoCaseMemory()
    if config.algo == "dqn_sh_cbr":
        return SharedCaseMemory(size, exact=exact, cbr=config.cbr)
    return DistributedCaseMemory(spec.n_agents, size, exact=exact, cbr=config.cbr)


def make_dqn(
    config: TrainConfig,
    torch_generator: torch.Generator,
    rng: np.random.Generator,
    spec: EnvSpec | None = None,
) -> BatchedDQN | SharedDQN:
    """The DQN of ``config.algo``: one network for all agents (``param_sharing``), else one
    per agent. ``torch_generator`` draws the initial weights, ``rng`` the minibatches; ``spec``
    (default: :func:`run_env_spec`) sizes the network."""
    spec = run_env_spec(config) if spec is None else spec
    if config.algo == "param_sharing":
        return SharedDQN(
            spec,
            agent_id=config.agent_id,
            config=config.dqn,
            torch_generator=torch_generator,
            rng=rng,
            device=config.device,
        )
    return BatchedDQN(
        spec,
        config=config.dqn,
        torch_generator=torch_generator,
        rng=rng,
        device=config.device,
    )


def uses_channel(config: TrainConfig) -> bool:
    """Whether the run's agents broadcast: D²CBRL-DQN with sharing, and shared replay."""
    return (config.algo == "d2cbrl" and config.sharing) or config.algo == "shared_replay"


def _generator_state(rng: np.random.Generator) -> dict[str, Any]:
    return dict(rng.bit_generator.state)


class Learner:
    """All N agents of one run. The training loop (``d2cbrl.training``) talks to it only.

    ``spec`` (default: :func:`run_env_spec` of ``config``) gives the sizes read from the
    environment's spaces: view channels and side, number of actions, coordinate ranges.
    """

    def __init__(
        self, config: TrainConfig, seeds: np.random.SeedSequence, spec: EnvSpec | None = None
    ) -> None:
        env = config.env
        self.config = config
        self.spec = spec = run_env_spec(config) if spec is None else spec
        if spec.n_agents != env.n_agents:
            raise ValueError(f"spec has {spec.n_agents} agents, env.n_agents={env.n_agents}")
        self.n_agents = env.n_agents
        init_seed, replay_seed, action_seed, channel_seed = seeds.spawn(4)
        torch_generator = torch.Generator().manual_seed(
            int(init_seed.generate_state(1, np.uint64)[0])
        )
        self.dqn = make_dqn(config, torch_generator, np.random.default_rng(replay_seed), spec)
        self.poolable = isinstance(self.dqn, BatchedDQN)
        self.memory = make_case_memory(config, spec)
        self.rng = np.random.default_rng(action_seed)
        self.own_tcbs = [OwnTCB(config.cbr.t_init) for _ in range(env.n_agents)]
        self.others_tcbs = [OthersTCB() for _ in range(env.n_agents)]
        self._channel_rng = np.random.default_rng(channel_seed)
        self.channel: Channel | None = None
        self.sharing: Sharing | None = None
        if uses_channel(config):
            self.channel = Channel(env.n_agents, rng=self._channel_rng, config=config.channel)
            if isinstance(self.dqn, BatchedDQN) and config.algo == "shared_replay":
                self.sharing = TransitionSharing(env.n_agents, self.dqn)
            else:
                self.sharing = CaseSharing(self.own_tcbs, self.others_tcbs)
        self.reused: list[set[bytes]] = [set() for _ in range(env.n_agents)]
        # cbr.on_collision = "distrust" (beyond the paper): per agent, this episode's cases
        # whose action ran it into an obstacle; always empty under "keep".
        self.distrusted: list[set[bytes]] = [set() for _ in range(env.n_agents)]
        self._distrust = config.cbr.on_collision == "distrust" and self.memory.uses_cases
        self.interference = no_interference(env.n_agents)  # of the last Revise (the rows show it)
        # Without coordinates the agent knows "the same state" from its own displacement.
        self._erase_by_displacement = (
            spec.position_high is None and config.cbr.loop_erasure == "displacement"
        )
        self._start_cells = np.zeros((env.n_agents, 2), dtype=np.int64)
        self.epsilon_case = config.exploration.epsilon_case
        self.epsilon_dqn = config.exploration.epsilon_dqn
        self.episode = 0
        self.env_steps = 0  # transitions stored so far (line 25): the train_frequency clock

    # -- Algorithm 1, line 5: a new episode ------------------------------------------------

    def begin_episode(self, episode: int, cells: np.ndarray) -> None:
        """Clear the temporary memories; ``cells`` (N, 2) are the agents' start cells."""
        self.episode = episode
        self._start_cells[:] = cells
        self.interference = no_interference(self.n_agents)
        for own, others, reused in zip(self.own_tcbs, self.others_tcbs, self.reused, strict=True):
            own.clear()
            others.clear()
            reused.clear()
        for distrusted in self.distrusted:
            distrusted.clear()
        if self.channel is not None:
            self.channel.clear()
            self.channel.reset_counters()
        if self.sharing is not None:
            self.sharing.begin_episode()

    # -- Eq. 9: communication observation ---------------------------------------------------

    def receive(self, step: int) -> None:
        """Messages due at ``step`` reach the receivers: cases their ``others_tcb`` (Eq. 5,
        second line), transitions their replay."""
        if self.channel is not None and self.sharing is not None:
            self.sharing.file(self.channel.deliver(step))

    # -- Fig. 2: action selection -----------------------------------------------------------

    def select_actions(
        self,
        problems: Sequence[bytes | None],
        views: np.ndarray,
        positions: np.ndarray | None,
        *,
        explore: bool = True,
    ) -> list[Choice | None]:
        """Fig. 2 for every active agent (``problems[i] is None`` ⇒ agent i is done).

        ``views`` (N, C, F, F) uint8 and ``positions`` (N, 2) feed one batched forward pass,
        made the first time an agent reaches the DQN leaf. ``explore=False`` sets
        ε1 = ε2 = 0 (evaluation). An agent never retrieves a case it distrusts
        (:meth:`collided`).
        """
        epsilon_case = self.epsilon_case if explore else 0.0
        epsilon_dqn = self.epsilon_dqn if explore else 0.0
        greedy: list[np.ndarray] = []  # (N,) argmax Q, once computed

        def greedy_action(agent: int) -> int:
            if not greedy:
                greedy.append(self.dqn.greedy_actions(views, positions))
            return int(greedy[0][agent])

        choices: list[Choice | None] = []
        for agent, problem in enumerate(problems):
            if problem is None:
                choices.append(None)
                continue
            choices.append(
                select_action(
                    self.rng,
                    epsilon_case=epsilon_case,
                    epsilon_dqn=epsilon_dqn,
                    retrieve=(
                        functools.partial(
                            self.memory.retrieve, agent, problem, self.distrusted[agent]
                        )
                        if self.memory.uses_cases
                        else None
                    ),
                    greedy=functools.partial(greedy_action, agent),
                    n_actions=self.spec.n_actions,
                )
            )
        return choices

    # -- Eq. 5: Reuse -------------------------------------------------------------------------

    def reuse(
        self, problems: Sequence[bytes | None], choices: Sequence[Choice | None], cells: np.ndarray
    ) -> None:
        """Record each active agent's executed (problem, action) in its ``own_tcb`` and
        remember a reused case; ``cells`` (N, 2) are where the actions were taken."""
        for agent, (problem, choice) in enumerate(zip(problems, choices, strict=True)):
            if problem is None or choice is None:
                continue
            state = None  # with coordinates: the problem, which holds the cell
            if self._erase_by_displacement:
                state = (cells[agent] - self._start_cells[agent]).tobytes()
            self.own_tcbs[agent].add(problem, choice.action, state)
            if choice.case is not None:
                self.reused[agent].add(choice.case.problem)

    def collided(self, choices: Sequence[Choice | None], collision: np.ndarray) -> None:
        """The step's obstacle collisions, ``collision`` (N,) bool, after ``choices``. Under
        ``cbr.on_collision = "distrust"`` (beyond the paper, docs/design.md#distrust-on-collision)
        an agent distrusts, for the rest of the episode, a case whose action ran it into an
        obstacle: it retrieves it no more, and at Revise it counts for that agent as reused in
        a failed episode (:func:`~d2cbrl.cbr.rules.revise_trust_after_collision`). Under
        ``"keep"`` (the paper's algorithm) nothing changes."""
        if not self._distrust:
            return
        for agent, choice in enumerate(choices):
            if choice is not None and choice.case is not None and collision[agent]:
                self.distrusted[agent].add(choice.case.problem)

    # -- Algorithm 1, lines 25–26 -----------------------------------------------------------

    def store(self, transition: Transition, agent_mask: np.ndarray) -> None:
        """Line 25: the step's transition of every agent in ``agent_mask`` enters its replay
        (and, for shared replay, the agent's record of this episode)."""
        self.dqn.store(transition, agent_mask)
        self.env_steps += 1
        if self.sharing is not None:
            self.sharing.record(transition, agent_mask)

    def update(self) -> None:
        """Line 26, Eq. 10: one gradient step for every agent, once every replay is ready
        (with ``dqn.train_frequency = k``: at every k-th environment step only)."""
        if self.update_due():
            self.dqn.update()

    def update_due(self) -> bool:
        """Whether line 26 makes a gradient step now: every agent's replay is ready, and the
        run's environment steps so far are a multiple of ``dqn.train_frequency`` (1, always:
        Algorithm 1). A pooled update (:func:`d2cbrl.lockstep.train_many`) steps ``self.dqn``
        exactly when this holds."""
        frequency = self.config.dqn.train_frequency
        return (frequency == 1 or self.env_steps % frequency == 0) and self.dqn.ready()

    # -- Eq. 8: communication action ----------------------------------------------------------

    def communicate(self, step: int, agent: int, cells: np.ndarray) -> None:
        """``agent`` reached the target at ``step``: broadcast its ``own_tcb`` (or, for
        shared replay, its episode's transitions) once."""
        if self.channel is not None and self.sharing is not None:
            self.channel.broadcast(step, agent, self.sharing.message(agent, self.episode), cells)

    # -- Algorithm 1, lines 29–33 -----------------------------------------------------------

    def end_episode(self, success: list[bool]) -> None:
        """Messages still in flight arrive (or not, per the channel's config); Revise and
        Retain (Eqs. 6–7), with the Revise's :attr:`interference` measured first; then decay
        ε1 and ε2."""
        if self.channel is not None and self.sharing is not None:
            self.sharing.file(self.channel.flush())
        distrusted = self.distrusted if self._distrust else ()
        self.interference = self.memory.interference(self.reused, success, distrusted)  # pre-Revise
        self.memory.end_episode(
            self.episode, self.own_tcbs, self.others_tcbs, self.reused, success, distrusted
        )
        schedule = self.config.exploration
        self.epsilon_case = decay_epsilon(
            self.epsilon_case, decay=schedule.decay, floor=schedule.floor
        )
        self.epsilon_dqn = decay_epsilon(
            self.epsilon_dqn, decay=schedule.decay, floor=schedule.floor
        )

    # -- statistics ---------------------------------------------------------------------------

    def case_base_size(self, agent: int) -> int:
        """Cases ``agent`` can retrieve from."""
        return self.memory.size(agent)

    def cases_held(self, agent: int, layout_start: int) -> tuple[int, int]:
        """Of the cases ``agent`` can retrieve from: (stale — produced before episode
        ``layout_start`` —, received — produced by another agent)."""
        return self.memory.held(agent, layout_start)

    def team_case_base_size(self) -> int:
        """Cases the whole team stores (one shared base, or the sum of the N own bases)."""
        return self.memory.team_size()

    def messages(self) -> tuple[np.ndarray, np.ndarray]:
        """Per-agent messages sent and received this episode."""
        if self.channel is None:
            zeros = np.zeros(self.n_agents, dtype=np.int64)
            return zeros, zeros.copy()
        return self.channel.messages_sent.copy(), self.channel.messages_received.copy()

    # -- checkpoints --------------------------------------------------------------------------

    def state_dict(self) -> dict[str, Any]:
        """Everything needed to continue bit-identically, at an episode boundary."""
        state = {
            "dqn": self.dqn.state_dict(),
            "memory": self.memory.state_dict(),
            "action_rng": _generator_state(self.rng),
            "channel_rng": _generator_state(self._channel_rng),
            "epsilon_case": self.epsilon_case,
            "epsilon_dqn": self.epsilon_dqn,
        }
        if self.config.dqn.train_frequency != 1:  # only then does the step clock matter
            state["env_steps"] = self.env_steps
        return state

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Inverse of :meth:`state_dict`; validates before changing anything it can."""
        expected = {"dqn", "memory", "action_rng", "channel_rng", "epsilon_case", "epsilon_dqn"}
        if self.config.dqn.train_frequency != 1:
            expected.add("env_steps")
        if set(state) != expected:
            raise ValueError(f"learner checkpoint keys {sorted(state)} != {sorted(expected)}")
        self.dqn.load_state_dict(state["dqn"])
        self.memory.load_state_dict(state["memory"])
        self.rng.bit_generator.state = state["action_rng"]
        self._channel_rng.bit_generator.state = state["channel_rng"]
        self.epsilon_case = float(state["epsilon_case"])
        self.epsilon_dqn = float(state["epsilon_dqn"])
        self.env_steps = int(state.get("env_steps", 0))


def make_learner(
    config: TrainConfig, seeds: np.random.SeedSequence, spec: EnvSpec | None = None
) -> Learner:
    """The learner of ``config.algo`` with all its random streams spawned from ``seeds``,
    sized by ``spec`` (default: that of the environment ``config.env`` builds)."""
    return Learner(config, seeds, spec)


__all__ = [
    "Learner",
    "make_dqn",
    "make_learner",
    "problem_size",
    "run_env_spec",
    "uses_channel",
]
