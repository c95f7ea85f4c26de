"""The numbers behind the curves: per-episode means, smoothing within layouts, seeds."""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

import matplotlib as mpl
import numpy as np
import pytest
from matplotlib.figure import Figure
from matplotlib.layout_engine import ConstrainedLayoutEngine

from d2cbrl import episodes
from d2cbrl.report import figures, paper_figures
from d2cbrl.report.conditions import load_experiment
from report.synthetic_results import base_config, write_run


def test_smoothing_never_mixes_two_layouts() -> None:
    values = np.array([0.0, 0.0, 0.0, 10.0, 10.0, 10.0])
    layouts = np.array([0, 0, 0, 1, 1, 1])
    smoothed = figures.smooth_within_layouts(values, layouts, 3)
    np.testing.assert_array_equal(smoothed, values)  # a jump at a shift stays a jump


def test_smoothing_is_a_centred_moving_average_shrinking_at_the_ends() -> None:
    values = np.array([1.0, 2.0, 6.0, 3.0, 8.0])
    smoothed = figures.smooth_within_layouts(values, np.zeros(5, dtype=np.int64), 3)
    np.testing.assert_allclose(smoothed, [1.5, 3.0, 11 / 3, 17 / 3, 5.5])
    np.testing.assert_array_equal(figures.smooth_within_layouts(values, np.zeros(5), 1), values)
    with pytest.raises(ValueError, match="window"):
        figures.smooth_within_layouts(values, np.zeros(5), 4)


@pytest.mark.parametrize(("shift_every", "window"), [(100, 9), (50, 5), (40, 3), (20, 1), (6, 1)])
def test_smoothing_window_is_at_most_a_tenth_of_a_layout(shift_every: int, window: int) -> None:
    assert figures.smoothing_window(shift_every) == window


def test_condition_curve_is_the_mean_and_std_over_seeds(tmp_path: Path) -> None:
    for seed in (0, 1, 2):
        write_run(tmp_path / "x", base_config(algo="d2cbrl", seed=seed))
    (condition,) = load_experiment(tmp_path / "x").conditions
    per_seed = []
    for run in condition.runs:
        rows = episodes.read_episodes_csv(run.path / "episodes.csv")
        returns = np.zeros(20)
        for row in rows:
            returns[int(row["episode"])] += float(row["return"]) / 2  # two agents
        per_seed.append(returns)
    curve = figures.condition_curve(condition, "return", window=1)
    np.testing.assert_array_equal(curve.episodes, np.arange(20))
    np.testing.assert_allclose(curve.mean, np.mean(per_seed, axis=0))
    np.testing.assert_allclose(curve.std, np.std(per_seed, axis=0, ddof=1))
    assert set(curve.n.tolist()) == {3}


def test_one_colour_per_algorithm_everywhere() -> None:
    colours = list(figures.ALGO_COLOURS.values())
    assert len(set(colours)) == len(colours)
    assert set(figures.ALGO_COLOURS) >= {("idqn", True), ("dqn_sh_cbr", True), ("d2cbrl", True)}


def test_bands_of_non_negative_quantities_stop_at_zero(tmp_path: Path) -> None:
    for seed, quality in ((0, 1.0), (1, 0.01), (2, 1.0)):  # one bad seed: a wide spread
        write_run(tmp_path / "x", base_config(algo="d2cbrl", seed=seed), quality=quality)
    (condition,) = load_experiment(tmp_path / "x").conditions

    def band_bottom(column: str) -> float:
        fig = figures.curves_figure([condition], column, title="t", ylabel="y", window=1)
        (band,) = fig.axes[0].collections
        return float(min(path.vertices[:, 1].min() for path in band.get_paths()))

    length = figures.condition_curve(condition, "length", window=1)
    reward = figures.condition_curve(condition, "return", window=1)
    assert np.any(length.mean - length.std < 0)  # the synthetic data does reach below 0
    assert band_bottom("length") == 0.0
    assert band_bottom("return") == pytest.approx(float(np.min(reward.mean - reward.std)))


def test_the_team_curve_uses_only_runs_that_have_the_team_column(tmp_path: Path) -> None:
    old = write_run(tmp_path / "exp2", base_config(algo="d2cbrl", seed=0))
    write_run(tmp_path / "exp2", base_config(algo="d2cbrl", seed=1), team=True)
    (condition,) = load_experiment(tmp_path / "exp2").conditions
    team = figures.condition_curve(condition, "team_case_base_size", window=1)
    assert team is not None and set(team.n) == {1}  # one of the two seeds has a team count
    (new_run,) = [r for r in condition.runs if r.path != old]
    _, per_agent, _ = figures.episode_means(new_run, "case_base_size")
    np.testing.assert_allclose(team.mean, 2 * per_agent)  # two agents: the sum of their bases
    assert len(paper_figures.fig5a_figure([condition], "t").axes) == 2  # per agent | team
    only_old = tmp_path / "old"
    write_run(only_old / "exp2", base_config(algo="d2cbrl", seed=0))
    (c,) = load_experiment(only_old / "exp2").conditions
    assert figures.condition_curve(c, "team_case_base_size") is None
    texts = [t.get_text() for t in paper_figures.fig5a_figure([c], "t").axes[1].texts]
    assert any("predate team_case_base_size" in t for t in texts)


def test_a_figure_is_laid_out_once_and_both_files_keep_that_layout(tmp_path: Path) -> None:
    """write_figure runs the constrained layout once, not once per file: the PNG is still the
    bytes of a plain constrained ``savefig``, and the PDF is written from the same layout."""
    runs = []

    class Counted(ConstrainedLayoutEngine):
        def execute(self, fig: Any) -> Any:
            runs.append(fig)
            return super().execute(fig)

    def make(layout: Any) -> Figure:
        fig = Figure(figsize=(4.0, 3.0), layout=layout)
        ax = fig.add_subplot()
        ax.plot([0, 1, 2], [3, 1, 2])
        ax.set_title("A long title that the layout has to make room for")
        ax.set_ylabel("y label")
        return fig

    png, pdf = figures.write_figure(lambda: make(Counted()), tmp_path, "f")
    assert len(runs) == 1
    assert (png.name, pdf.name) == ("f.png", "f.pdf")
    assert pdf.read_bytes().startswith(b"%PDF")
    with mpl.rc_context(figures._STYLE):
        plain = make("constrained")
        buffer = io.BytesIO()
        plain.savefig(buffer, format="png", dpi=figures.DPI, metadata={"Software": None})
    assert png.read_bytes() == buffer.getvalue()
    assert plain.axes[0].get_position().bounds != make(None).axes[0].get_position().bounds
