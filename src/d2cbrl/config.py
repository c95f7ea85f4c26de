"""The one validated configuration tree of a training run.

A run is fully defined by a frozen :class:`TrainConfig`: the CLI builds it from flags, the
experiment grids build it from data, and ``config.json`` stores it. Every field carries its CLI
flag and help text, so the schema lives in exactly one place. Construction validates every value
and raises a ``ValueError`` that names the field, before anything runs.

The defaults are the paper's (Section VI-A) and the project's (docs/design.md#environment,
docs/design.md#learners).
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import math
import types
import typing
from dataclasses import dataclass, field
from typing import Any, Literal, get_args, get_origin, get_type_hints

# The paper's three learners in the paper's order, then the two sharing baselines beyond the paper
# (docs/design.md#other-sharing-learners)
# (transitions, parameters); the report sorts conditions in this order.
ALGORITHMS = ("idqn", "dqn_sh_cbr", "d2cbrl", "shared_replay", "param_sharing")
Algorithm = Literal["idqn", "dqn_sh_cbr", "d2cbrl", "shared_replay", "param_sharing"]
#: The learners with a case memory, in the paper's order: DQN_Sh(CBR)'s one shared case base,
#: D²CBRL-DQN's one per agent (:func:`d2cbrl.learners.make_case_memory`); the others have none.
CASE_LEARNERS: tuple[Algorithm, ...] = ("dqn_sh_cbr", "d2cbrl")
#: What a shift changes (:data:`d2cbrl.env.layouts.SHIFT_SCHEDULES` builds each).
SHIFT_SCHEDULES = ("full_resample", "target_only", "obstacles_only", "drift_obstacles")
#: The environments a run can train on (``env.kind``): the paper's ShiftGrid, or POGEMA's maps.
ENV_KINDS = ("shift_grid", "pogema")
#: Fields of :class:`EnvConfig` that only ShiftGrid reads (POGEMA's map is ``env.pogema``).
SHIFT_GRID_ONLY = ("grid_size", "n_obstacles", "collision", "shift_schedule")


def _param(default: Any, flag: str, help: str, **extra: Any) -> Any:
    """A config field with its CLI flag and help text (the schema's single source).

    ``added=True`` marks a field added after runs were published: at its default it is left
    out of the run id (:func:`_id_data`), so that every earlier run keeps its id and folder.
    """
    return field(default=default, metadata={"flag": flag, "help": help, **extra})


def _section(cls: type) -> Any:
    """A nested config section added after runs were published: left out of the run id while
    every field of it holds its default (see :func:`_param`'s ``added``)."""
    return field(default_factory=cls, metadata={"added": True})


@functools.cache
def _field_types(cls: type) -> dict[str, Any]:
    """``typing.get_type_hints`` of a config class, evaluated once per class (reading a results
    folder builds hundreds of configs; evaluating their string annotations dominated it).
    The dict is shared: read it, never change it."""
    return get_type_hints(cls)


def _id_data(cls: type, data: dict[str, Any]) -> dict[str, Any]:
    """``data`` (a :meth:`TrainConfig.to_dict` tree of ``cls``) without the ``added`` fields
    and sections that hold their default: what the run id hashes."""
    hints = _field_types(cls)
    out: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        value = data[f.name]
        if dataclasses.is_dataclass(hints[f.name]):
            if f.metadata.get("added") and value == dataclasses.asdict(hints[f.name]()):
                continue
            value = _id_data(hints[f.name], value)
        elif f.metadata.get("added") and value == f.default:
            continue
        out[f.name] = value
    return out


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _is_number(value: Any) -> bool:
    return (_is_int(value) or isinstance(value, float)) and math.isfinite(value)


class _Validated:
    """Mixin: type-check every field against its annotation, then run ``_check``."""

    def __post_init__(self) -> None:
        cls: type = type(self)
        hints = _field_types(cls)
        for f in dataclasses.fields(self):  # type: ignore[arg-type]  # mixin used on dataclasses only
            value = getattr(self, f.name)
            _check_type(self._path(f.name), value, hints[f.name])
            if isinstance(value, float | int) and not isinstance(value, bool):
                if hints[f.name] in (float, float | None) and _is_int(value):
                    object.__setattr__(self, f.name, float(value))  # 1 → 1.0: one canonical form
        self._check()

    def _path(self, name: str) -> str:
        prefix = getattr(self, "_prefix", "")
        return f"{prefix}{name}"

    def _check(self) -> None:  # overridden where ranges apply
        pass

    def _require(self, name: str, ok: bool, expectation: str) -> None:
        if not ok:
            raise ValueError(
                f"{self._path(name)} must be {expectation}, got {getattr(self, name)!r}"
            )


def _check_type(path: str, value: Any, hint: Any) -> None:
    origin = get_origin(hint)
    if origin is Literal:
        if value not in get_args(hint):
            choices = ", ".join(map(str, get_args(hint)))
            raise ValueError(f"{path} must be one of {choices}, got {value!r}")
        return
    if origin in (types.UnionType, typing.Union):
        options = [a for a in get_args(hint) if a is not type(None)]
        if value is None:
            return
        hint = options[0]
    if isinstance(hint, type) and dataclasses.is_dataclass(hint):
        if not isinstance(value, hint):
            raise ValueError(f"{path} must be a {hint.__name__}, got {type(value).__name__}")
        return
    ok = {
        int: _is_int(value),
        float: _is_number(value),
        bool: isinstance(value, bool),
        str: isinstance(value, str),
    }.get(hint, True)
    if not ok:
        raise ValueError(f"{path} must be of type {hint.__name__}, got {value!r}")


def _first_changed(section: Any, names: tuple[str, ...] | None = None) -> str | None:
    """The first of ``names`` (default: all fields) of ``section`` not at its default."""
    for f in dataclasses.fields(section):
        if names is not None and f.name not in names:
            continue
        default = f.default_factory() if f.default_factory is not dataclasses.MISSING else f.default
        if getattr(section, f.name) != default:
            return f.name
    return None


@dataclass(frozen=True)
class PogemaConfig(_Validated):
    """POGEMA's maps and rules (``env.kind = "pogema"``; :mod:`d2cbrl.env.pogema`).

    The view is ``env.view_size`` (POGEMA's ``obs_radius`` is ``(view_size − 1) / 2``), the
    team ``env.n_agents``, the horizon ``env.max_steps``; the map and its starts and targets
    are redrawn every ``env.shift_every`` episodes.
    """

    _prefix = "env.pogema."
    targets: Literal["per_agent", "shared"] = _param(
        "per_agent",
        "--pogema-targets",
        "each agent its own target (per_agent, POGEMA's MAPF task) or one target for the whole "
        "team (shared, the paper's task)",
        choices=("per_agent", "shared"),
    )
    height: int = _param(32, "--pogema-height", "rows of a random map")
    width: int = _param(32, "--pogema-width", "columns of a random map")
    density: float = _param(0.3, "--pogema-density", "obstacle density of a random map")
    map: str | None = _param(
        None,
        "--pogema-map",
        "a fixed map instead of random ones: rows of '.' (free) and '#' (obstacle), one per line "
        "or separated by spaces on one line; its starts and targets are redrawn at every shift",
    )
    collision_system: Literal["priority", "block_both", "soft"] = _param(
        "priority",
        "--pogema-collisions",
        "POGEMA's rule for agents that want one cell: priority (lower index moves first), "
        "block_both or soft",
        choices=("priority", "block_both", "soft"),
    )
    reward: Literal["paper", "pogema"] = _param(
        "paper",
        "--pogema-reward",
        "paper: −1 per step, +50 on the target, −50 for bumping into an obstacle (as ShiftGrid); "
        "pogema: POGEMA's own (+1 on reaching the target, else 0)",
        choices=("paper", "pogema"),
    )

    def _check(self) -> None:
        if self.map is not None:
            fixed = _first_changed(self, ("height", "width", "density"))
            if fixed is not None:
                raise ValueError(
                    f"env.pogema.{fixed} applies to random maps only; env.pogema.map fixes the map"
                )
            return
        self._require("height", self.height >= 2, "≥ 2")
        self._require("width", self.width >= 2, "≥ 2")
        self._require("density", 0 <= self.density < 1, "in [0, 1)")


@dataclass(frozen=True)
class EnvConfig(_Validated):
    """The environment: ``kind`` picks ShiftGrid (docs/design.md#environment; its own fields
    ``grid_size``, ``n_obstacles``, ``collision``, ``shift_schedule``) or POGEMA (its own
    section ``pogema``); the other fields are shared by both. A field of the other kind, set to
    anything but its default, is an error naming it."""

    _prefix = "env."
    kind: Literal["shift_grid", "pogema"] = _param(
        "shift_grid",
        "--env-kind",
        "the world: ShiftGrid, the paper's (shift_grid), or POGEMA's maps (pogema; needs the "
        "pogema extra: pip install 'd2cbrl[pogema]')",
        choices=ENV_KINDS,
        added=True,
    )
    grid_size: int = _param(30, "--grid", "shift_grid: grid side G (G×G cells)")
    n_agents: int = _param(2, "--agents", "number of agents N")
    view_size: int = _param(9, "--view", "odd side F of the egocentric field of view")
    n_obstacles: int = _param(20, "--obstacles", "shift_grid: obstacles per layout")
    shift_every: int = _param(100, "--shift-every", "episodes per layout (n)")
    max_steps: int = _param(500, "--max-steps", "truncation horizon in steps")
    global_coords: bool = _param(
        False, "--global-coords", "add (row, col) to observations and case problems"
    )
    collision: Literal["stay", "terminate"] = _param(
        "stay",
        "--collision",
        "shift_grid: a collision stays put and goes on (stay) or ends the agent's episode "
        "(terminate)",
        choices=("stay", "terminate"),
    )
    shift_schedule: Literal["full_resample", "target_only", "obstacles_only", "drift_obstacles"] = (
        _param(
            "full_resample",
            "--shift-schedule",
            "shift_grid: what a shift changes: obstacles and target (full_resample, the paper's), "
            "the target "
            "only, the obstacles only, or 2 obstacles moved per shift (drift_obstacles)",
            choices=SHIFT_SCHEDULES,
            added=True,
        )
    )

    pogema: PogemaConfig = _section(PogemaConfig)

    def _check(self) -> None:
        if self.kind == "shift_grid":
            changed = _first_changed(self.pogema)
            if changed is not None:
                raise ValueError(f"env.pogema.{changed} applies to env.kind=pogema only")
        else:
            changed = _first_changed(self, SHIFT_GRID_ONLY)
            if changed is not None:
                raise ValueError(
                    f"env.{changed} applies to env.kind=shift_grid only (POGEMA's map is set "
                    "in env.pogema)"
                )
        # The environment owns its own rules (odd view, free cells, …): ask it, so the two
        # never disagree. Building one is cheap and draws nothing. POGEMA's adapter checks
        # every rule before it asks for the package, so a config (and a committed POGEMA run's
        # config.json, read by the report) is valid where the package is missing; training
        # asks for the package before it writes anything (d2cbrl.runs.prepare_process).
        from d2cbrl.env import PogemaMissingError, make_env

        try:
            make_env(self)
        except PogemaMissingError:
            pass
        except ValueError as error:
            raise ValueError(f"env: {error}") from None


@dataclass(frozen=True)
class DQNConfig(_Validated):
    """Per-agent DQN hyper-parameters (docs/design.md#dqn)."""

    _prefix = "dqn."
    lr: float = _param(1e-3, "--lr", "Adam learning rate α")
    gamma: float = _param(0.9, "--gamma", "discount factor γ")
    batch_size: int = _param(32, "--batch-size", "minibatch size B")
    replay_capacity: int = _param(20_000, "--replay-capacity", "replay transitions per agent")
    learning_starts: int = _param(
        500, "--learning-starts", "transitions every agent must hold before updates start"
    )
    target_update_every: int = _param(
        500, "--target-update-every", "updates between hard target-network copies"
    )
    w_cbr: float = _param(2.0, "--w-cbr", "Eq. 10 weight of samples whose action came from a case")
    train_frequency: int = _param(
        1,
        "--train-frequency",
        "environment steps per gradient update (1: one update per step, Algorithm 1; k: every "
        "k-th step, as SB3's train_freq / CleanRL's train_frequency)",
        added=True,
    )

    def _check(self) -> None:
        self._require("lr", self.lr > 0, "> 0")
        self._require("gamma", 0 <= self.gamma <= 1, "in [0, 1]")
        self._require("batch_size", self.batch_size >= 1, "≥ 1")
        self._require("replay_capacity", self.replay_capacity >= 1, "≥ 1")
        self._require(
            "replay_capacity", self.replay_capacity >= self.batch_size, "≥ dqn.batch_size"
        )
        self._require("learning_starts", self.learning_starts >= 1, "≥ 1")
        self._require(
            "learning_starts",
            self.learning_starts <= self.replay_capacity,
            "≤ dqn.replay_capacity",
        )
        self._require("target_update_every", self.target_update_every >= 1, "≥ 1")
        self._require("w_cbr", self.w_cbr >= 0, "≥ 0")
        self._require("train_frequency", self.train_frequency >= 1, "≥ 1")


@dataclass(frozen=True)
class ExplorationConfig(_Validated):
    """ε1 (random vs. consult the case base) and ε2 (random vs. argmax Q), Fig. 2."""

    _prefix = "exploration."
    epsilon_case: float = _param(0.9, "--epsilon-case", "initial ε1 (Fig. 2, first branch)")
    epsilon_dqn: float = _param(0.9, "--epsilon-dqn", "initial ε2 (Fig. 2, DQN fallback)")
    decay: float = _param(0.95, "--epsilon-decay", "multiplicative decay of ε1, ε2 per episode")
    floor: float = _param(0.01, "--epsilon-min", "lower bound of ε1 and ε2")

    def _check(self) -> None:
        for name in ("epsilon_case", "epsilon_dqn", "floor"):
            self._require(name, 0 <= getattr(self, name) <= 1, "in [0, 1]")
        self._require("decay", 0 < self.decay <= 1, "in (0, 1]")


@dataclass(frozen=True)
class CBRConfig(_Validated):
    """Case-base parameters: trust (Eq. 6), retention (Eq. 7) and retrieval (Eq. 4)."""

    _prefix = "cbr."
    t_init: float = _param(0.5, "--t-init", "trust of a newly retained case")
    delta_plus: float = _param(0.1, "--delta-plus", "δ⁺: trust gain, reused & success")
    delta_minus: float = _param(0.1, "--delta-minus", "δ⁻: trust loss, reused & failure")
    delta_zero: float = _param(0.1, "--delta-zero", "δ⁰: trust decay, not reused & success")
    theta_min: float = _param(0.1, "--theta-min", "θ_min: minimum trust to retrieve / keep")
    epsilon_d: float = _param(1.5, "--epsilon-d", "ε_d: nearest-neighbour distance threshold")
    retrieval_ties: Literal["trust", "oldest"] = _param(
        "trust",
        "--retrieval-ties",
        "nearest-neighbour ties: the more trusted case, then the oldest (trust), or the oldest",
        choices=("trust", "oldest"),
    )
    loop_erasure: Literal["displacement", "view"] = _param(
        "displacement",
        "--loop-erasure",
        "without coordinates, 'the same state' in own_tcb: same displacement since the episode "
        "start (displacement) or same view (view); with coordinates always the same problem",
        choices=("displacement", "view"),
    )
    max_cases: int | None = _param(
        None,
        "--max-cases",
        "per-agent cap K on each case base (dqn_sh_cbr: the one shared base); Retain evicts the "
        "lowest trust, then the least recently used (default: unbounded)",
        added=True,
    )
    on_collision: Literal["keep", "distrust"] = _param(
        "keep",
        "--on-collision",
        "a case whose action runs the agent into an obstacle: kept as it is, the paper's "
        "algorithm (keep), or barred from that agent's retrievals for the rest of the episode "
        "and revised as reused in a failed episode (distrust; beyond the paper, "
        "docs/design.md#distrust-on-collision)",
        choices=("keep", "distrust"),
        added=True,
    )

    def _check(self) -> None:
        for name in ("t_init", "delta_plus", "delta_minus", "delta_zero", "theta_min"):
            self._require(name, 0 <= getattr(self, name) <= 1, "in [0, 1]")
        self._require("epsilon_d", self.epsilon_d > 0, "> 0")
        self._require("max_cases", self.max_cases is None or self.max_cases >= 1, "≥ 1")


@dataclass(frozen=True)
class ChannelConfig(_Validated):
    """Fault model of the broadcast channel (defaults: the paper's perfect broadcast)."""

    _prefix = "channel."
    drop_prob: float = _param(0.0, "--drop-prob", "probability a message is lost per receiver")
    delay: int = _param(0, "--delay", "extra steps before a message arrives (0: next step)")
    range_limit: float | None = _param(
        None, "--range-limit", "max sender–receiver distance in cells (default: unlimited)"
    )
    case_budget: int | None = _param(
        None, "--case-budget", "max cases per message (default: unlimited)"
    )
    in_flight_at_end: Literal["deliver", "drop"] = _param(
        "deliver",
        "--in-flight-at-end",
        "messages still in flight when the episode ends: delivered before Revise/Retain "
        "(deliver) or lost, Eq. 9 read literally (drop)",
        choices=("deliver", "drop"),
    )

    def _check(self) -> None:
        self._require("drop_prob", 0 <= self.drop_prob <= 1, "in [0, 1]")
        self._require("delay", self.delay >= 0, "≥ 0")
        self._require("range_limit", self.range_limit is None or self.range_limit > 0, "> 0")
        self._require("case_budget", self.case_budget is None or self.case_budget >= 1, "≥ 1")


@dataclass(frozen=True)
class TrainConfig(_Validated):
    """Everything that defines one training run; its hash is the run id."""

    algo: Algorithm = _param(
        "d2cbrl",
        "--algo",
        "learner: idqn, dqn_sh_cbr, d2cbrl (the paper's), shared_replay (IDQN + broadcast of "
        "successful episodes' transitions) or param_sharing (one DQN for all agents)",
        choices=ALGORITHMS,
    )
    sharing: bool = _param(
        True, "--no-sharing", "d2cbrl only: turn the broadcast channel off", negate=True
    )
    agent_id: bool = _param(
        False,
        "--agent-id",
        "param_sharing only: append the agent's one-hot id to the shared network's input "
        "(default off: the agents are interchangeable)",
        added=True,
    )
    episodes: int = _param(300, "--episodes", "training episodes")
    seed: int = _param(0, "--seed", "run seed: the root of every random stream")
    device: Literal["cpu", "cuda"] = _param(
        "cpu",
        "--device",
        "torch device of the networks, Adam and the update; auto (CLI only) picks cuda when torch "
        "sees a GPU, else cpu. Float results differ across devices, so a device other than cpu "
        "enters the run id",
        choices=("auto", "cpu", "cuda"),
    )
    native_kernels: bool = _param(
        False,
        "--native-kernels",
        "run this CPU's own torch kernels instead of the AVX2 ones pinned on every CPU "
        "(faster on AVX-512, but other bytes than other machines: enters the run id; "
        "d2cbrl.kernels)",
        added=True,
    )
    env: EnvConfig = field(default_factory=EnvConfig)
    dqn: DQNConfig = field(default_factory=DQNConfig)
    exploration: ExplorationConfig = field(default_factory=ExplorationConfig)
    cbr: CBRConfig = field(default_factory=CBRConfig)
    channel: ChannelConfig = field(default_factory=ChannelConfig)

    def _check(self) -> None:
        self._require("episodes", self.episodes >= 1, "≥ 1")
        self._require("seed", 0 <= self.seed < 2**63, "in [0, 2**63)")
        if not self.sharing and self.algo != "d2cbrl":
            raise ValueError(
                f"sharing=False (--no-sharing) applies to d2cbrl only, not {self.algo}"
            )
        if self.agent_id and self.algo != "param_sharing":
            raise ValueError(
                f"agent_id=True (--agent-id) applies to param_sharing only, not {self.algo}"
            )

    # -- serialisation ---------------------------------------------------------------------

    def to_dict(self) -> dict[str, Any]:
        """Plain, JSON-ready nested dict."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> TrainConfig:
        """Inverse of :meth:`to_dict`; unknown or misspelt keys are errors, missing keys default."""
        return _from_dict(cls, data, "")

    def run_id(self) -> str:
        """Stable hash of the canonical config (12 hex digits).

        ``device`` enters it unless it is ``"cpu"``: a cuda run is a different result from a cpu
        run of the same config, and every cpu run keeps the id it had before the field existed.
        So do the fields marked ``added`` (``cbr.max_cases``, ``cbr.on_collision``,
        ``env.shift_schedule``, ``agent_id``, ``native_kernels``, …): only a value other than
        their default enters it.
        """
        data = _id_data(TrainConfig, self.to_dict())
        if data["device"] == "cpu":
            del data["device"]
        canonical = json.dumps(data, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(canonical.encode()).hexdigest()[:12]

    def replace(self, **changes: Any) -> TrainConfig:
        """A copy with top-level or dotted (``"env.grid_size"``, ``"env.pogema.density"``)
        fields changed, re-validated."""
        return _replace_nested(self, changes, "")


def _replace_nested(obj: Any, changes: dict[str, Any], prefix: str) -> Any:
    nested: dict[str, dict[str, Any]] = {}
    top: dict[str, Any] = {}
    for key, value in changes.items():
        section, _, name = key.partition(".")
        if name:
            nested.setdefault(section, {})[name] = value
        else:
            top[key] = value
    for section, values in nested.items():
        if not hasattr(obj, section) or not dataclasses.is_dataclass(getattr(obj, section)):
            raise ValueError(f"unknown config section {prefix + section!r}")
        top[section] = _replace_nested(getattr(obj, section), values, f"{prefix}{section}.")
    return _replace_checked(obj, top, prefix)


def section_type(dotted: str) -> type:
    """The dataclass of the config section ``dotted`` (``""`` the root, ``"env.pogema"``)."""
    cls: type = TrainConfig
    for name in filter(None, dotted.split(".")):
        cls = _field_types(cls)[name]
    return cls


def _replace_checked(obj: Any, values: dict[str, Any], prefix: str) -> Any:
    names = {f.name for f in dataclasses.fields(obj)}
    unknown = sorted(set(values) - names)
    if unknown:
        raise ValueError(f"unknown config field {prefix}{unknown[0]}")
    return dataclasses.replace(obj, **values)


def _from_dict(cls: type, data: Any, prefix: str) -> Any:
    if not isinstance(data, dict):
        raise ValueError(f"config {prefix or 'root'} must be a mapping, got {type(data).__name__}")
    hints = _field_types(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - names)
    if unknown:
        raise ValueError(f"unknown config field {prefix}{unknown[0]}")
    kwargs = {}
    for name, value in data.items():
        hint = hints[name]
        if dataclasses.is_dataclass(hint):
            value = _from_dict(hint, value, f"{prefix}{name}.")  # type: ignore[arg-type]  # a dataclass type
        kwargs[name] = value
    return cls(**kwargs)


def leaf_fields(cls: type = TrainConfig, prefix: str = "") -> list[tuple[str, dataclasses.Field]]:
    """All leaf fields of the tree as (dotted name, field), in declaration order (for the CLI)."""
    hints = _field_types(cls)
    out: list[tuple[str, dataclasses.Field]] = []
    for f in dataclasses.fields(cls):
        if dataclasses.is_dataclass(hints[f.name]):
            out.extend(leaf_fields(hints[f.name], f"{prefix}{f.name}."))
        else:
            out.append((f"{prefix}{f.name}", f))
    return out
