"""`d2cbrl sweep`: help, listing, validation of every flag, a run, a failure, Ray missing."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

import d2cbrl.training as training
from d2cbrl.catalog import experiment_runs
from d2cbrl.cli import main


def _exit_code(argv: list[str]) -> int:
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    return int(exit_info.value.code or 0)


def test_help_lists_every_flag() -> None:
    result = subprocess.run(
        [sys.executable, "-m", "d2cbrl.cli", "sweep", "--help"], capture_output=True, text=True
    )
    assert result.returncode == 0
    for flag in (
        "--profile",
        "--seeds",
        "--where",
        "--out",
        "--executor",
        "--workers",
        "--address",
        "--ray-timeout",
        "--checkpoint-every",
        "--no-progress",
        "--list",
        "exp1-coords",
        "exp3",
    ):
        assert flag in result.stdout, flag


def test_list_shows_runs_per_profile_and_paper_artefacts(capsys: pytest.CaptureFixture) -> None:
    assert main(["sweep", "--list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    rows = {line.split()[0]: line.split() for line in lines[1:]}
    assert rows["exp1-coords"][1:7] == ["15", "9", "3", "table1", "fig3a", "fig3b"]
    assert rows["exp1-nocoords"][1:4] == ["15", "9", "3"]
    assert rows["exp2"][1:6] == ["60", "8", "4", "fig5a", "fig5b"]
    assert rows["exp3"][1:5] == ["480", "64", "32", "fig6"]


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["exp4"], "unknown experiment 'exp4'; choose from: exp1-coords, exp1-nocoords"),
        ([], "name an experiment"),
        (["exp2", "--profile", "fast"], "invalid choice: 'fast'"),
        (["exp2", "--executor", "slurm"], "invalid choice: 'slurm'"),
        (["exp2", "--seeds", "-1"], "expected an integer ≥ 0"),
        (["exp2", "--seeds", "1", "1"], "seeds must be distinct"),
        (["exp2", "--seeds", "x"], "expected an integer"),
        (["exp2", "--workers", "0"], "expected an integer ≥ 1"),
        (["exp2", "--checkpoint-every", "-2"], "expected an integer ≥ 0"),
        (["exp2", "--address", "auto"], "--address applies to --executor ray only"),
        (["exp2", "--ray-timeout", "5"], "--ray-timeout applies to --executor ray only"),
        (["exp2", "--executor", "ray", "--ray-timeout", "0"], "expected seconds > 0"),
        (["exp2", "--executor", "ray", "--address", "nohost"], "is not HOST:PORT"),
        (["exp2", "--executor", "serial", "--workers", "2"], "--workers applies to"),
        (["exp2", "--list", "--seeds", "1", "1"], "seeds must be distinct"),
        (["exp2", "--where", "env.n_agents"], "expected FIELD=VALUE, got 'env.n_agents'"),
        (["exp2", "--where", "=2"], "expected FIELD=VALUE, got '=2'"),
        (["exp2", "--where", "n_agents=2"], "--where n_agents=…: no config field 'n_agents'"),
        (
            ["exp2", "--where", "env.n_agents=4"],
            "--where env.n_agents=4: no run of these experiments matches (env.n_agents ∈ {2})",
        ),
        (
            ["exp2", "--where", "env.n_agents=two"],
            "--where env.n_agents=two: no run of these experiments matches (env.n_agents ∈ {2})",
        ),
        (
            ["exp3", "--where", "sharing=True", "--where", "sharing=False"],
            "no run of these experiments matches (sharing ∈ {False, True})",
        ),
    ],
)
def test_bad_values_exit_2_with_a_clear_message(
    argv: list[str], message: str, capsys: pytest.CaptureFixture, tmp_path: Path
) -> None:
    assert _exit_code(["sweep", *argv, "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert message in err
    assert "d2cbrl sweep: error: " in err  # every error names the subcommand
    assert not (tmp_path / "out").exists()


def test_a_folder_of_another_profile_is_a_sweep_error(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    (tmp_path / "exp1-coords").mkdir()
    (tmp_path / "exp1-coords" / "sweep.json").write_text('{"profile": "paper", "runs": []}')
    argv = ["sweep", "exp1-coords", "--profile", "smoke", "--executor", "serial"]
    assert _exit_code([*argv, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "d2cbrl sweep: error: " in err and "holds the 'paper' profile" in err


def test_list_with_a_profile_shows_every_run_and_what_varies(
    capsys: pytest.CaptureFixture, tmp_path: Path
) -> None:
    assert main(["sweep", "--list", "--profile", "quick", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    for name in ("exp1-coords", "exp1-nocoords", "exp2", "exp3"):
        runs = experiment_runs(name, "quick")
        seeds = " ".join(map(str, sorted({r.seed for r in runs})))
        assert seeds == ("0 1 2" if name.startswith("exp1") else "0 1")
        assert f"{name} (quick profile, {len(runs)} runs, seeds {seeds})" in out
        for run in runs:  # one line per run: id, seed, status, then its varying fields
            line = next(li for li in out.splitlines() if li.split()[:1] == [run.run_id])
            assert line.split() == [run.run_id, str(run.seed), "not", "started"] + [
                str(v) for v in run.label.values()
            ]
    exp3 = out.split("exp3 (quick profile")[1].splitlines()
    assert exp3[1].split()[:2] == ["every", "run:"]  # the fields every run of it sets
    for field in ("algo=d2cbrl", "episodes=45", "env.shift_every=15", "env.max_steps=50"):
        assert field in exp3[1].split()
    header = ["run_id", "seed", "status", "env.n_agents", "env.grid_size", "sharing"]
    assert exp3[2].split() == header


def test_ray_executor_without_ray_exits_2_saying_how_to_install(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture, tmp_path: Path
) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)
    argv = ["sweep", "exp1-coords", "--profile", "smoke", "--executor", "ray"]
    assert _exit_code([*argv, "--out", str(tmp_path)]) == 2
    assert "pip install 'd2cbrl[ray]'" in capsys.readouterr().err


def test_a_smoke_sweep_reports_its_groups_then_skips_on_rerun(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    argv = ["sweep", "exp1-coords", "--profile", "smoke", "--executor", "serial"]
    argv += ["--out", str(tmp_path), "--no-progress"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert f"results: {tmp_path / 'exp1-coords'}" in out
    assert "3 runs in" in out and "3 trained" in out
    for algo in ("idqn", "dqn_sh_cbr", "d2cbrl"):
        line = next(li for li in out.splitlines() if f"exp1-coords  algo={algo}: " in li)
        assert line.startswith(f"  exp1-coords  algo={algo}: 1/1 seeds  success ")
        assert "±" not in line  # one seed: its value, no spread
    assert main(argv) == 0
    assert "0 trained, 3 had finished before, 0 failed" in capsys.readouterr().out
    assert main([*argv, "--list"]) == 0
    listing = capsys.readouterr().out
    for run in experiment_runs("exp1-coords", "smoke"):
        assert f"  {run.run_id}  0     finished  {run.config.algo}\n" in listing + "\n"


def test_a_failed_run_exits_1_and_names_its_error_file(
    tmp_path: Path, capsys: pytest.CaptureFixture, monkeypatch: pytest.MonkeyPatch
) -> None:
    real = training.Episode

    def fails_for_idqn(env: Any, learner: Any, episode: int, **kwargs: Any) -> Any:
        if learner.config.algo == "idqn":
            raise RuntimeError("out of luck")
        return real(env, learner, episode, **kwargs)

    monkeypatch.setattr(training, "Episode", fails_for_idqn)
    argv = ["sweep", "exp1-coords", "--profile", "smoke", "--executor", "serial"]
    assert main([*argv, "--out", str(tmp_path), "--no-progress"]) == 1
    out = capsys.readouterr().out
    idqn = experiment_runs("exp1-coords", "smoke")[0]
    assert "2 trained, 0 had finished before, 1 failed" in out
    assert f"FAILED exp1-coords/{idqn.run_id}" in out and "RuntimeError: out of luck" in out
    assert str(tmp_path / "exp1-coords" / idqn.run_id / "error.txt") in out
    assert main([*argv, "--out", str(tmp_path), "--list"]) == 0
    assert "failed (see error.txt)" in capsys.readouterr().out


def test_where_sweeps_and_lists_only_its_slice_of_the_grid(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    argv = ["sweep", "exp3", "--profile", "smoke", "--out", str(tmp_path)]
    where = ["--where", "env.n_agents=2", "--where", "env.grid_size=6"]
    assert main([*argv, *where, "--list"]) == 0
    listed = capsys.readouterr().out
    every = experiment_runs("exp3", "smoke")
    inside = [r for r in every if (r.config.env.n_agents, r.config.env.grid_size) == (2, 6)]
    assert [r.config.sharing for r in inside] == [True, False]
    assert "exp3 (smoke profile, 2 runs, seeds 0)" in listed
    assert all((r.run_id in listed) == (r in inside) for r in every)
    assert main([*argv, *where, "--executor", "serial", "--no-progress"]) == 0
    assert "2 runs in" in capsys.readouterr().out
    trained = {p.name for p in (tmp_path / "exp3").iterdir() if (p / "summary.json").exists()}
    assert trained == {r.run_id for r in inside}
    sweep = (tmp_path / "exp3" / "sweep.json").read_text()
    assert all((r.run_id in sweep) == (r in inside) for r in every)  # a later slice adds more
    # Another slice of the same folder: the run it shares with the first is finished.
    assert main([*argv, "--where", "sharing=False", "--list"]) == 0
    listing = capsys.readouterr().out
    assert "exp3 (smoke profile, 16 runs, seeds 0)" in listing
    assert listing.count(" finished ") == 1
    # A boolean matches in any case; a float as --list prints it and by value.
    assert main([*argv, "--where", "sharing=false", "--list"]) == 0
    assert capsys.readouterr().out == listing
    exp2 = ["sweep", "exp2", "--profile", "smoke", "--out", str(tmp_path), "--list"]
    assert main([*exp2, "--where", "cbr.delta_zero=0.3"]) == 0
    by_list = capsys.readouterr().out
    assert "exp2 (smoke profile, 2 runs, seeds 0)" in by_list
    assert main([*exp2, "--where", "cbr.delta_zero=0.30"]) == 0
    assert capsys.readouterr().out == by_list


def test_the_command_that_continues_a_slice_keeps_its_where() -> None:
    from d2cbrl.cli import _build_parser
    from d2cbrl.experiments.command import _rerun_command

    argv = ["sweep", "exp3", "--seeds", "0", "--where", "env.n_agents=2", "--where", "sharing=True"]
    rerun = _rerun_command(_build_parser().parse_args(argv))
    assert rerun.startswith("d2cbrl sweep exp3 --profile paper --seeds 0 ")
    assert " --where env.n_agents=2 --where sharing=True " in rerun
