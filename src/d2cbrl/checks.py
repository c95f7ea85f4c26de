"""Argument checks for the boundaries (constructors, files, user input), numpy only: each
returns the value as a plain Python type or raises ValueError naming the argument. Inner code
trusts what these have checked."""

from __future__ import annotations

import math
import numbers

import numpy as np


def is_int(value: object) -> bool:
    """Whether ``value`` is an integer (Python or numpy), bools excluded."""
    return isinstance(value, numbers.Integral) and not isinstance(value, bool | np.bool_)


def as_int(value: object, name: str, *, minimum: int) -> int:
    """``value`` as a Python int (numpy integers accepted) that is >= ``minimum``."""
    if type(value) is int:  # fast path: cases are built on every retrieval
        if value < minimum:
            raise ValueError(f"{name} must be >= {minimum}, got {value}")
        return value
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    as_python_int = int(value)
    if as_python_int < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {as_python_int}")
    return as_python_int


def as_float(
    value: object,
    name: str,
    *,
    low: float = -math.inf,
    high: float = math.inf,
    low_open: bool = False,
) -> float:
    """``value`` as a finite Python float in ``[low, high]`` (``(low, high]`` if ``low_open``)."""
    if type(value) is float and low < value < high:  # fast path; bounds, NaN, inf: below
        return value
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    as_python_float = float(value)
    too_low = as_python_float <= low if low_open else as_python_float < low
    if not math.isfinite(as_python_float) or too_low or as_python_float > high:
        bounds = f"{'(' if low_open else '['}{low}, {high}]"
        raise ValueError(f"{name} must be a finite number in {bounds}, got {value!r}")
    return as_python_float


def as_bool(value: object, name: str) -> bool:
    """``value`` as a Python bool (numpy bools accepted)."""
    if not isinstance(value, bool | np.bool_):
        raise ValueError(f"{name} must be a bool, got {value!r}")
    return bool(value)
