"""Which CPU kernels torch runs: one instruction set on every x86-64 CPU, so that one seed
gives the same bytes on any machine.

torch chooses its CPU kernels by the instruction set of the processor — ATen's vectorised
kernels, MKL's BLAS and oneDNN's convolutions each dispatch to AVX2, AVX-512, … code, and
those round differently. One rounding that decides an action is enough: two machines then
train different trajectories from the same seed (measured: quick Experiment 1 runs made on an
AVX-512 CPU part from an AVX2 CPU's from episode 6–36). So d2cbrl pins all three libraries to
AVX2, which every x86-64 CPU made in the last decade has, through the variables each reads
when it first runs a kernel (:data:`PINNED`)::

    ATEN_CPU_CAPABILITY=avx2  MKL_CBWR=AVX2  ONEDNN_MAX_CPU_ISA=AVX2

The ``d2cbrl`` command sets them before torch loads; its sweep workers get them before they
import torch (:func:`environment`, handed to the executors), Ray tasks through their
``runtime_env``. From Python, call :func:`pin` before torch runs its first operation (or
export the three variables in the shell); :func:`~d2cbrl.training.train` pins too and refuses
a process whose torch already chose other kernels. On an AVX2 CPU pinning changes no byte and
costs nothing; on an AVX-512 CPU it gives up the wider kernels. ``native_kernels=True``
(``--native-kernels``) keeps the machine's own kernels — faster there, other bytes — and so
enters the run id. What was in force is recorded in each run's ``config.json``
(:func:`record`). This module imports torch only inside :func:`record` and :func:`check`.
"""

from __future__ import annotations

import os
from collections.abc import MutableMapping
from typing import Any

__all__ = ["PINNED", "PINNED_CAPABILITY", "KernelsNotPinned", "check", "environment", "pin"]

#: The variables that fix torch's CPU kernels, and their pinned values.
PINNED: dict[str, str] = {
    "ATEN_CPU_CAPABILITY": "avx2",  # ATen's vectorised kernels (read at the first dispatch)
    "MKL_CBWR": "AVX2",  # MKL's conditional numerical reproducibility: its BLAS code path
    "ONEDNN_MAX_CPU_ISA": "AVX2",  # oneDNN (mkldnn): convolutions, the DQN's grouped conv
}
#: What ``torch.backends.cpu.get_cpu_capability()`` reports once the pinning is in force.
PINNED_CAPABILITY = "AVX2"


class KernelsNotPinned(ValueError):
    """torch in this process runs other kernels than the pinned ones, too late to change."""


def _assignments(variables: dict[str, str]) -> str:
    """``A=1 B=2``: variables as a shell would set them, for messages."""
    return " ".join(f"{name}={value}" for name, value in variables.items())


def environment(native: bool = False) -> dict[str, str]:
    """The variables a process must start with: :data:`PINNED`, or none when ``native``."""
    return {} if native else dict(PINNED)


def pin(environ: MutableMapping[str, str] | None = None) -> None:
    """Set :data:`PINNED` in ``environ`` (default: this process's environment, so that torch
    reads it when it first runs a kernel, and child processes inherit it). Call it before
    anything runs a torch operation; afterwards it cannot change torch's choice
    (:func:`check` says so)."""
    (os.environ if environ is None else environ).update(PINNED)


def record(native: bool) -> dict[str, Any]:
    """What is in force in this process, for ``config.json``: whether the run asked for the
    machine's native kernels, the three variables as set (None where unset), and the
    instruction set ATen dispatches to."""
    import torch

    return {
        "native": native,
        **{name: os.environ.get(name) for name in PINNED},
        "torch_cpu_capability": torch.backends.cpu.get_cpu_capability(),
    }


def check(native: bool) -> dict[str, Any]:
    """Make sure this process runs the kernels a run asked for; returns :func:`record`.

    Pinned (``native`` False): set the variables now if they are not (in time when torch has
    not yet run an operation), then confirm that ATen dispatches to AVX2; if torch had chosen
    other kernels already, raise :class:`KernelsNotPinned` before anything is trained. Native:
    nothing is changed; a process that holds the pinned values (and so would run the pinned
    kernels under a native run id) is refused the same way.
    """
    if not native:
        if any(os.environ.get(name) != value for name, value in PINNED.items()):
            pin()
        in_force = record(native)
        if in_force["torch_cpu_capability"] != PINNED_CAPABILITY:
            raise KernelsNotPinned(
                f"torch runs {in_force['torch_cpu_capability']} CPU kernels, not the pinned "
                f"{PINNED_CAPABILITY} that give one seed the same bytes on every CPU (torch ran "
                "an operation before they were pinned, or this CPU lacks AVX2): call "
                "d2cbrl.kernels.pin() before anything uses torch, or export "
                + _assignments(PINNED)
                + ", or set native_kernels=True (--native-kernels) to run this CPU's own kernels"
            )
        return in_force
    pinned = {name: value for name, value in PINNED.items() if os.environ.get(name) == value}
    if pinned:
        raise KernelsNotPinned(
            "native_kernels=True, but this process pins torch's CPU kernels ("
            + _assignments(pinned)
            + "): start it without them (unset them; a LocalExecutor or RayExecutor with "
            "environ=d2cbrl.kernels.environment(native=True))"
        )
    return record(native)
