"""Argument checks shared by the metrics (a clear ValueError naming the argument)."""

from __future__ import annotations

import math
import numbers


def _check_window(window: int, name: str = "window") -> None:
    if isinstance(window, bool) or not isinstance(window, numbers.Integral) or window < 1:
        raise ValueError(f"{name} must be an integer >= 1, got {window!r}")


def _check_real(value: float, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite real number, got {value!r}")
    return float(value)


def _check_threshold(threshold: float, name: str = "threshold") -> None:
    if not 0.0 < _check_real(threshold, name) <= 1.0:
        raise ValueError(f"{name} must be in (0, 1], got {threshold!r}")


def _check_length_factor(length_factor: float) -> None:
    if _check_real(length_factor, "length_factor") <= 0.0:
        raise ValueError(f"length_factor must be > 0, got {length_factor!r}")
