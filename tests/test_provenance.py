"""Every committed run traceable to committed code: the paper profile refuses a dirty source
tree unless told otherwise; ``--native-kernels`` reaches every run and worker."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

import d2cbrl.experiments.sweep as sweep_module
import d2cbrl.provenance as provenance
from d2cbrl.catalog import experiment_runs
from d2cbrl.cli import main
from d2cbrl.experiments.command import paper_profile_experiment
from test_cli import TINY

DIRTY = "a" * 40 + "+dirty"


@pytest.fixture
def dirty(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(provenance, "source_commit", lambda: DIRTY)


class _Reached(ValueError):
    pass


@pytest.fixture
def sweeps(monkeypatch: pytest.MonkeyPatch) -> list[dict[str, Any]]:
    """Stand in for run_sweep: record what it was given, then stop the command."""
    calls: list[dict[str, Any]] = []

    def fake(runs: Any, out: Any, **kwargs: Any) -> Any:
        calls.append({"runs": list(runs), **kwargs})
        raise _Reached("run_sweep reached")

    monkeypatch.setattr(sweep_module, "run_sweep", fake)
    return calls


def test_a_paper_sweep_from_a_dirty_tree_is_refused(
    dirty: None, sweeps: list[dict[str, Any]], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as stop:
        main(["sweep", "exp1-coords", "--out", str(tmp_path)])
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert "d2cbrl sweep: error: the d2cbrl source differs from its commit aaaaaaaaaaaa" in err
    assert "--allow-dirty" in err
    assert sweeps == [] and not any(tmp_path.iterdir())


def test_allow_dirty_and_other_profiles_pass_the_check(
    dirty: None, sweeps: list[dict[str, Any]], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    for extra in (["--allow-dirty"], ["--profile", "smoke"]):
        with pytest.raises(SystemExit):
            main(["sweep", "exp1-coords", "--out", str(tmp_path), *extra])
        assert "run_sweep reached" in capsys.readouterr().err
    assert len(sweeps) == 2


def test_native_kernels_reaches_every_run_and_the_workers(
    sweeps: list[dict[str, Any]], tmp_path: Path
) -> None:
    for extra in ([], ["--native-kernels"]):
        with pytest.raises(SystemExit):
            main(["sweep", "exp1-coords", "--profile", "smoke", "--out", str(tmp_path), *extra])
    pinned, native = sweeps
    assert [r.config.native_kernels for r in pinned["runs"]] == [False] * 3
    assert [r.config.native_kernels for r in native["runs"]] == [True] * 3
    assert pinned["runs"][0].run_id != native["runs"][0].run_id
    assert pinned["executor"].environ == {
        "ATEN_CPU_CAPABILITY": "avx2",
        "MKL_CBWR": "AVX2",
        "ONEDNN_MAX_CPU_ISA": "AVX2",
    }
    assert native["executor"].environ == {}


def test_paper_profile_runs_are_recognised_at_any_seed() -> None:
    run = experiment_runs("exp2", "paper")[5]
    assert paper_profile_experiment(run.config.replace(seed=40)) == "exp2"
    assert paper_profile_experiment(run.config.replace(native_kernels=True)) == "exp2"
    assert paper_profile_experiment(run.config.replace(episodes=7)) is None
    assert paper_profile_experiment(experiment_runs("exp2", "quick")[0].config) is None


def test_train_of_a_paper_run_from_a_dirty_tree_is_refused(
    dirty: None, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    paper = ["--algo", "idqn", "--global-coords", "--episodes", "300", "--out", str(tmp_path)]
    with pytest.raises(SystemExit) as stop:
        main(["train", *paper])
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert "d2cbrl train: error: the d2cbrl source differs" in err
    assert "a run of exp1-coords at the paper profile" in err
    assert not any(tmp_path.iterdir())
    # Not a paper-profile run: trains, and records the dirty commit and the diff's hash.
    assert main(["train", *TINY, "--out", str(tmp_path)]) == 0
