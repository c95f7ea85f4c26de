"""An experiment grid as data: axes, profiles, and the runs they expand into.

An :class:`Experiment` declares a grid — its :class:`Axis` values — and, per profile, the
config overrides and the number of seeds (a :class:`Scale`), all written out as literals (the
paper's experiments in :mod:`.paper_experiments`, the studies in :mod:`.studies`; ``d2cbrl
sweep EXP --list --profile P`` prints them and every run), and its report page
(:mod:`.page`). :meth:`Experiment.runs` expands one into a :class:`RunSpec` per setting ×
seed (BenchMARL style), in a fixed order: seed-major, then the axes' product in declaration
order. A one-factor sweep is a :class:`Variants` axis: named settings, each a bundle of
overrides, where the axes' product would hold settings nobody asked for.

Profiles shrink an experiment without changing its structure (same algorithms, same axes, same
number of layouts and so of shifts per run): ``paper`` (the paper's settings), ``quick``
(minutes on a laptop) and ``smoke`` (seconds, for tests); :mod:`.paper_experiments` says how.

Seeds are ``0 … k−1``; the environment's layouts derive from the run seed alone
(:func:`d2cbrl.runs.run_streams`), so all settings run with one seed meet the same layouts
(paired comparisons).
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from d2cbrl.catalog.page import Page
from d2cbrl.config import TrainConfig

__all__ = ["PROFILES", "Axis", "Experiment", "RunSpec", "Scale", "Variant", "Variants"]

PROFILES = ("paper", "quick", "smoke")


@dataclass(frozen=True)
class Axis:
    """One dimension of an experiment grid.

    ``name`` is the key in each run's label (what the report groups and plots by), ``field``
    the dotted :class:`~d2cbrl.config.TrainConfig` field it sets, ``values`` its paper values.
    (A dimension whose values set several fields at once is a :class:`Variants`.)
    """

    name: str
    field: str
    values: tuple[Any, ...]

    @property
    def fields(self) -> tuple[str, ...]:
        """The dotted config fields the axis sets: its one field."""
        return (self.field,)

    def label_of(self, value: Any) -> Any:
        """What a run's label holds for ``value``: the value itself."""
        return value

    def changes(self, value: Any) -> dict[str, Any]:
        """The config overrides of ``value``: its one field."""
        return {self.field: value}


@dataclass(frozen=True)
class Variant:
    """One named setting of a :class:`Variants` axis: config overrides (dotted field → value)."""

    name: str
    overrides: Mapping[str, Any]


@dataclass(frozen=True)
class Variants:
    """A dimension of named settings, each its own bundle of overrides (one-factor sweeps and
    reference settings beside them). A run's label holds the variant's ``name``."""

    name: str
    values: tuple[Variant, ...]

    @property
    def fields(self) -> tuple[str, ...]:
        """Every dotted config field some variant sets, in order of first appearance."""
        return tuple(dict.fromkeys(f for v in self.values for f in v.overrides))

    def label_of(self, value: Variant) -> str:
        """The variant's name."""
        return value.name

    def changes(self, value: Variant) -> dict[str, Any]:
        """The variant's overrides."""
        return dict(value.overrides)


@dataclass(frozen=True)
class Scale:
    """The size of one profile of an experiment: its seeds and config overrides.

    ``overrides`` (dotted field → value) apply to every run, before the axes. ``axis_values``
    replaces the paper values of an axis (by axis name) where a profile must shrink the axis
    itself, e.g. Experiment 3's grid sizes; the axis and its number of values stay the same.
    """

    seeds: int
    overrides: Mapping[str, Any]
    axis_values: Mapping[str, tuple[Any, ...]] = field(default_factory=dict)


@dataclass(frozen=True)
class RunSpec:
    """One training run of an experiment: a setting (its ``label``) with one seed.

    ``label`` maps each axis name to its value in this run (the seed is not part of it), so
    the runs of one setting — one line of a table, one curve — share a label. Treat it as
    read-only.
    """

    experiment: str
    profile: str
    label: dict[str, Any]
    config: TrainConfig

    @property
    def seed(self) -> int:
        """The run seed (``config.seed``)."""
        return self.config.seed

    @property
    def run_id(self) -> str:
        """The run folder's name: the hash of the config."""
        return self.config.run_id()

    @property
    def setting(self) -> str:
        """The label as text, e.g. ``"algo=d2cbrl delta_zero=0.3"``."""
        return " ".join(f"{key}={value}" for key, value in self.label.items())


@dataclass(frozen=True)
class Experiment:
    """One experiment, declared once: a grid of settings, each run with several seeds per
    profile, and its report page (:class:`~d2cbrl.catalog.page.Page`; None: the report's
    generic section, a summary table and curves)."""

    name: str
    description: str
    axes: tuple[Axis | Variants, ...]
    profiles: Mapping[str, Scale]
    page: Page | None = None

    def __post_init__(self) -> None:
        if self.page is None:
            return
        grouped = [("settings", f) for f in self.page.settings]
        for entry in self.page.tables:
            for claim in getattr(entry, "claims", ()):
                grouped += [("cells", f) for f in claim.cells]
                grouped += [("along", claim.along)] if claim.along else []
        for what, name in grouped:
            if name not in self.fields:
                raise ValueError(
                    f"experiment {self.name!r}: its page's {what} field {name!r} is set by none "
                    f"of its axes ({', '.join(self.fields)})"
                )

    @property
    def fields(self) -> tuple[str, ...]:
        """The dotted config fields its axes set, in order."""
        return tuple(dict.fromkeys(f for axis in self.axes for f in axis.fields))

    @property
    def artefacts(self) -> tuple[str, ...]:
        """The paper's tables and figures it reproduces (``"table1"``, ``"fig3a"``; none
        beyond the paper), as ``sweep.json`` records them."""
        return () if self.page is None else self.page.artefacts

    def axis_values(self, profile: str) -> dict[str, tuple[Any, ...]]:
        """Each axis's values under ``profile`` (axis name → values)."""
        scale = self.scale(profile)
        return {axis.name: scale.axis_values.get(axis.name, axis.values) for axis in self.axes}

    def scale(self, profile: str) -> Scale:
        """The :class:`Scale` of ``profile``; ValueError naming the valid ones otherwise."""
        _check_profile(profile)
        return self.profiles[profile]

    def settings(self, profile: str = "paper") -> list[dict[str, Any]]:
        """The grid's settings as labels (axis name → value), the axes' product in order."""
        return [label for label, _ in self._grid(profile)]

    def _grid(self, profile: str) -> list[tuple[dict[str, Any], dict[str, Any]]]:
        """(label, config overrides) of every setting, the axes' product in order."""
        values = self.axis_values(profile)
        per_axis = [
            [(axis.name, axis.label_of(v), axis.changes(v)) for v in values[axis.name]]
            for axis in self.axes
        ]
        grid = []
        for combo in itertools.product(*per_axis):
            label = {name: value for name, value, _ in combo}
            changes = {f: v for _, _, overrides in combo for f, v in overrides.items()}
            grid.append((label, changes))
        return grid

    def n_runs(self, profile: str = "paper") -> int:
        """Settings × seeds under ``profile``."""
        return len(self.settings(profile)) * self.scale(profile).seeds

    def runs(self, profile: str = "paper", seeds: Sequence[int] | None = None) -> list[RunSpec]:
        """Every run, seed-major: all settings of seed 0, then of seed 1, …

        ``seeds`` replaces the profile's ``0 … k−1``.
        """
        scale = self.scale(profile)
        seed_list = list(range(scale.seeds)) if seeds is None else _checked_seeds(seeds)
        base = TrainConfig().replace(**scale.overrides)
        grid = self._grid(profile)
        out: list[RunSpec] = []
        for seed in seed_list:
            for label, changes in grid:
                config = base.replace(seed=seed, **changes)
                out.append(RunSpec(self.name, profile, dict(label), config))
        return out


def _check_profile(profile: str) -> None:
    if profile not in PROFILES:
        raise ValueError(f"unknown profile {profile!r}; choose one of: {', '.join(PROFILES)}")


def _checked_seeds(seeds: Sequence[int]) -> list[int]:
    values = list(seeds)
    if not values:
        raise ValueError("seeds must not be empty")
    for seed in values:
        if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**63:
            raise ValueError(f"seeds must be integers in [0, 2**63), got {seed!r}")
    if len(set(values)) != len(values):
        raise ValueError(f"seeds must be distinct, got {values}")
    return values
