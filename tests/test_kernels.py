"""The pinned CPU kernels (d2cbrl.kernels): what is set, where, what is refused, what is
recorded — and that torch really dispatches to them."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from d2cbrl import kernels
from d2cbrl.experiments.executors import LocalExecutor, RayExecutor
from d2cbrl.training import train
from tiny_configs import tiny

PINNED_WORDS = "ATEN_CPU_CAPABILITY=avx2 MKL_CBWR=AVX2 ONEDNN_MAX_CPU_ISA=AVX2"


def _python(code: str, **environ: str) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k not in kernels.PINNED}
    env.update(environ)
    return subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120
    )


def test_the_pinned_environment_and_its_native_opt_out() -> None:
    assert kernels.environment() == {
        "ATEN_CPU_CAPABILITY": "avx2",
        "MKL_CBWR": "AVX2",
        "ONEDNN_MAX_CPU_ISA": "AVX2",
    }
    assert kernels.environment(native=True) == {}
    environ: dict[str, str] = {"MKL_CBWR": "COMPATIBLE", "OTHER": "kept"}
    kernels.pin(environ)
    assert environ == {**kernels.PINNED, "OTHER": "kept"}


def test_pin_before_torch_runs_makes_torch_dispatch_to_avx2() -> None:
    done = _python(
        "from d2cbrl import kernels; kernels.pin(); import torch; torch.ones(8).sum(); "
        "print(torch.backends.cpu.get_cpu_capability()); print(kernels.check(False))"
    )
    assert done.returncode == 0, done.stderr
    capability, record = done.stdout.splitlines()
    assert capability == "AVX2"
    assert "'native': False" in record and "'torch_cpu_capability': 'AVX2'" in record


def test_check_refuses_a_process_whose_torch_chose_other_kernels_first() -> None:
    """ATen reads its variable once, at its first operation: pinning after that is too late,
    and train must say so instead of training under a pinned run id."""
    done = _python(
        "import torch; torch.ones(8).sum(); from d2cbrl import kernels; kernels.check(False)",
        ATEN_CPU_CAPABILITY="default",
    )
    assert done.returncode != 0
    assert "KernelsNotPinned: torch runs DEFAULT CPU kernels, not the pinned AVX2" in done.stderr
    assert PINNED_WORDS in done.stderr and "native_kernels=True" in done.stderr


def test_a_native_run_is_refused_in_a_pinned_process(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("ATEN_CPU_CAPABILITY", "avx2")
    monkeypatch.delenv("MKL_CBWR", raising=False)
    with pytest.raises(kernels.KernelsNotPinned, match="native_kernels=True, but this process"):
        kernels.check(True)
    monkeypatch.delenv("ATEN_CPU_CAPABILITY")
    monkeypatch.delenv("ONEDNN_MAX_CPU_ISA", raising=False)
    record = kernels.check(True)
    assert record["native"] is True and record["ATEN_CPU_CAPABILITY"] is None


def test_native_kernels_enters_the_run_id_only_when_used() -> None:
    config = tiny()
    assert config.replace(native_kernels=False).run_id() == config.run_id()
    assert config.replace(native_kernels=True).run_id() != config.run_id()
    assert "native_kernels" in config.to_dict()


def test_config_json_records_every_segment_of_a_resumed_run(tmp_path: Path) -> None:
    """A run made in pieces names the commit, machine and kernels of each piece and the
    episode each began at; a fresh start forgets an earlier attempt's segments."""
    config = tiny(episodes=6)
    run_dir = tmp_path / config.run_id()
    first = train(config, out_dir=tmp_path, checkpoint_every=2)
    stored = json.loads((run_dir / "config.json").read_text())
    assert [s["first_episode"] for s in stored["segments"]] == [0]
    segment = stored["segments"][0]
    assert segment["kernels"] == {**kernels.record(False)}
    assert segment["kernels"]["torch_cpu_capability"] == "AVX2"
    assert segment["machine"] == stored["machine"] and segment["git_commit"] == stored["git_commit"]
    assert stored["kernels"] == segment["kernels"]

    # A resume at episode 4 appends a segment; a later resume at 2 drops the one at 4.
    from d2cbrl.runs import write_config

    write_config(run_dir, config, 4)
    write_config(run_dir, config, 2)
    segments = json.loads((run_dir / "config.json").read_text())["segments"]
    assert [s["first_episode"] for s in segments] == [0, 2]
    write_config(run_dir, config, 0)
    assert len(json.loads((run_dir / "config.json").read_text())["segments"]) == 1
    assert first.summary  # the run itself finished


def test_a_config_json_from_before_segments_becomes_an_unknown_first_segment(
    tmp_path: Path,
) -> None:
    from d2cbrl.runs import write_config

    config = tiny()
    legacy = {"run_id": config.run_id(), "config": config.to_dict(), "git_commit": "c" * 40}
    legacy["machine"] = {"cpu": "GenuineIntel", "torch_cpu_capability": "AVX512"}
    (tmp_path / "config.json").write_text(json.dumps(legacy))
    write_config(tmp_path, config, 150)
    segments = json.loads((tmp_path / "config.json").read_text())["segments"]
    assert segments[0] == {
        "first_episode": None,
        "git_commit": "c" * 40,
        "machine": {"cpu": "GenuineIntel", "torch_cpu_capability": "AVX512"},
    }
    assert segments[1]["first_episode"] == 150


def test_local_workers_set_their_environment_before_torch(monkeypatch: pytest.MonkeyPatch) -> None:
    for name in kernels.PINNED:
        monkeypatch.delenv(name, raising=False)  # the parent does not pin: the workers do
    probe = "__import__('torch').backends.cpu.get_cpu_capability()"
    done = list(
        LocalExecutor(1).map_unordered(eval, [probe, "__import__('os').environ['MKL_CBWR']"])
    )
    assert sorted(str(d.result) for d in done) == ["AVX2", "AVX2"]
    done = list(
        LocalExecutor(1, environ={"D2CBRL_PROBE": "seen"}).map_unordered(
            os.getenv, ["D2CBRL_PROBE"]
        )
    )
    assert done[0].result == "seen"


class _FakeRay:
    """Just enough of the ray module to see what a RayExecutor asks of it."""

    def __init__(self) -> None:
        self.options: dict[str, Any] = {}

    def is_initialized(self) -> bool:
        return True

    def remote(self, **options: Any) -> Any:
        self.options = options

        def wrap(fn: Any) -> Any:
            class Remote:
                @staticmethod
                def remote(item: Any) -> Any:
                    return fn(item)

            return Remote

        return wrap

    def wait(self, pending: list[Any], **_: Any) -> tuple[list[Any], list[Any]]:
        return pending[:1], pending[1:]

    def get(self, ref: Any) -> Any:
        return ref


@pytest.mark.parametrize(
    ("address", "native", "expected"),
    [
        ("auto", False, kernels.PINNED),  # a cluster's nodes have their own environment
        ("auto", True, None),
        (None, False, None),  # a local Ray inherits this (pinned) process's environment
    ],
)
def test_ray_tasks_get_the_pins_in_their_runtime_env(
    address: str | None, native: bool, expected: Any
) -> None:
    pytest.importorskip("ray")
    executor = RayExecutor(address=address, environ=kernels.environment(native))
    fake = _FakeRay()
    executor._ray = fake  # type: ignore[assignment]
    assert [d.result for d in executor.map_unordered(str, [7])] == ["7"]
    env = fake.options.get("runtime_env", {}).get("env_vars")
    assert env == expected and fake.options["num_cpus"] == 1
