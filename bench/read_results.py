"""Reading episode tables: the plain-form reader against the general path, in one run.

``episodes.read_episodes`` reads a file in the form ``write_episodes_csv`` writes (ASCII
digits, no quotes or spaces) with one regex over the text and ``int``/``float`` per cell;
any other file goes through the general path (pandas as text, then every cell checked, so
that an error names its line and column). This reads every committed episode table under
``results/`` both ways, checks that the two frames are the same to the bit, and prints the
time of each and their ratio (measured in this run, on this machine).

Run: ``python bench/read_results.py`` (≈ 1–2 min) from the repository's root.
"""

from __future__ import annotations

import platform
import time
from pathlib import Path
from unittest import mock

import numpy as np
import pandas as pd

from d2cbrl import episodes

ROOT = Path(__file__).resolve().parents[1]


def same(a: pd.DataFrame, b: pd.DataFrame) -> bool:
    """Same columns, dtypes and values to the bit."""
    return list(a.columns) == list(b.columns) and all(
        a[c].dtype == b[c].dtype
        and np.array_equal(a[c].to_numpy().view(np.int64), b[c].to_numpy().view(np.int64))
        for c in a.columns
    )


def read_all(files: list[Path]) -> tuple[float, list[pd.DataFrame]]:
    start = time.perf_counter()
    frames = [episodes.read_episodes(path) for path in files]
    return time.perf_counter() - start, frames


def main() -> None:
    files = sorted(ROOT.glob("results/*/*/*/episodes.csv*"))
    if not files:
        raise SystemExit("no episode table under results/: run this from a checkout with results")
    print(f"pandas {pd.__version__}, numpy {np.__version__}, Python {platform.python_version()}")
    print()
    print("| files | rows | plain reader (s) | general path (s) | general / plain | same frames |")
    print("|---:|---:|---:|---:|---:|---|")
    plain_s, plain = read_all(files)
    with mock.patch.object(episodes, "_read_plain_rows", lambda body, schema: None):
        general_s, general = read_all(files)
    rows = sum(len(frame) for frame in plain)
    agree = all(same(a, b) for a, b in zip(plain, general, strict=True))
    print(
        f"| {len(files)} | {rows:,} | {plain_s:.1f} | {general_s:.1f} | "
        f"{general_s / plain_s:.1f}× | {'yes' if agree else 'NO'} |"
    )
    if not agree:
        raise SystemExit("the two paths read different frames")


if __name__ == "__main__":
    main()
