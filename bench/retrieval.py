"""Case retrieval speed: the vectorised CaseBase against two references, in one run.

Nearest-neighbour retrieval (Eq. 4, no global coordinates) over 10², 10³ and 10⁴ cases
of F = 9 views (4·9·9 = 324 cells, random sparse 0/1), for

* ``CaseBase.retrieve``: ‖q‖² + ‖p‖² − 2·p·q on a contiguous float32 matrix (one
  matrix–vector product), returning a ``Case``;
* a naive numpy reference: ``((P − q)**2).sum(axis=1)`` (difference and sum), then the
  same trust filter, argmin and radius test;
* a pure-Python loop over the cases (10² and 10³ only: it is far slower);

plus exact-match retrieval (with global coordinates) against a vectorised linear scan.
All three nearest variants must return the same case for every query. Times are per
query; the ratios are what to compare (measured in this run, on this machine).

Run: ``python bench/retrieval.py`` (≈ 10–30 s). BLAS is limited to one thread, as in a
training worker process.
"""

# The BLAS thread variables must be set before numpy is imported, hence imports after code:
# ruff: noqa: E402

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # must precede the numpy import

import math
import platform
import time
from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from d2cbrl.cbr import Case, CaseBase

VIEW_CELLS = 4 * 9 * 9  # F = 9
DENSITY = 0.05  # fraction of 1-cells in a random view
SIZES = (100, 1_000, 10_000)
LOOP_SIZES = (100, 1_000)
N_QUERIES = 200
N_LOOP_QUERIES = 10
REPEATS = 5


def random_problems(rng: np.random.Generator, n: int) -> npt.NDArray[np.uint8]:
    """``(n, VIEW_CELLS)`` distinct random sparse 0/1 problems."""
    rows: dict[bytes, None] = {}
    while len(rows) < n:
        batch = (rng.random((n, VIEW_CELLS)) < DENSITY).astype(np.uint8)
        rows.update(dict.fromkeys(row.tobytes() for row in batch))
    return np.frombuffer(b"".join(list(rows)[:n]), dtype=np.uint8).reshape(n, VIEW_CELLS)


def queries_near(rng: np.random.Generator, problems: npt.NDArray[np.uint8], n: int) -> list[bytes]:
    """Stored problems with 1–3 cells flipped: some within ε_d = 1.5, some not, none exact."""
    stored = {row.tobytes() for row in problems}
    out: list[bytes] = []
    while len(out) < n:
        query = problems[rng.integers(len(problems))].copy()
        flip = rng.choice(VIEW_CELLS, size=int(rng.integers(1, 4)), replace=False)
        query[flip] ^= 1
        if query.tobytes() not in stored:
            out.append(query.tobytes())
    return out


def per_query_ms(function: Callable[[bytes], object], queries: list[bytes]) -> float:
    """Best-of-REPEATS mean time per query, in milliseconds."""
    best = math.inf
    for _ in range(REPEATS):
        start = time.perf_counter()
        for query in queries:
            function(query)
        best = min(best, (time.perf_counter() - start) / len(queries))
    return best * 1e3


def naive_numpy(
    matrix: npt.NDArray[np.float32], trust: npt.NDArray[np.float64], theta_min: float, eps: float
) -> Callable[[bytes], int | None]:
    """Reference: difference-and-sum squared distances, then the same filter and radius."""

    def retrieve(problem: bytes) -> int | None:
        query = np.frombuffer(problem, dtype=np.uint8).astype(np.float32)
        sq_dist = ((matrix - query) ** 2).sum(axis=1)  # (n_cases,)
        sq_dist[trust < theta_min] = np.inf
        row = int(np.argmin(sq_dist))
        return row if sq_dist[row] < eps * eps else None

    return retrieve


def python_loop(
    problems: list[bytes], trust: list[float], theta_min: float, eps: float
) -> Callable[[bytes], int | None]:
    """Reference: Eq. 4 as a plain Python loop over cases and cells."""

    def retrieve(problem: bytes) -> int | None:
        best, best_sq = None, math.inf
        for row, stored in enumerate(problems):
            if trust[row] < theta_min:
                continue
            sq = sum((a - b) * (a - b) for a, b in zip(stored, problem, strict=True))
            if sq < best_sq:
                best, best_sq = row, sq
        return best if best_sq < eps * eps else None

    return retrieve


def build(problems: npt.NDArray[np.uint8], *, exact: bool) -> tuple[CaseBase, float]:
    """A case base holding ``problems`` (in order), and the Retain time in ms."""
    size = problems.shape[1]
    base = CaseBase(size, exact=exact)
    candidates = [
        Case(row.tobytes(), i % 4, 0.5, 1 + i % 50, 0, 0) for i, row in enumerate(problems)
    ]
    start = time.perf_counter()
    base.retain(candidates)
    return base, (time.perf_counter() - start) * 1e3


def row_of(base: CaseBase) -> Callable[[bytes], int | None]:
    """CaseBase.retrieve, mapped to the row of the returned case (for comparing answers)."""
    rows = {case.problem: row for row, case in enumerate(base.cases())}

    def retrieve(problem: bytes) -> int | None:
        found = base.retrieve(problem)
        return None if found is None else rows[found.problem]

    return retrieve


def main() -> None:
    """Measure and print the Markdown tables."""
    rng = np.random.default_rng(0)
    total_start = time.perf_counter()
    print(
        f"numpy {np.__version__}, Python {platform.python_version()}, {os.cpu_count()} CPUs, "
        f"BLAS threads={os.environ['OPENBLAS_NUM_THREADS']}; {VIEW_CELLS}-cell views, "
        f"density {DENSITY}, ε_d = 1.5; per-query times, best of {REPEATS}\n"
    )
    print("Nearest-neighbour retrieval (no global coordinates)\n")
    print(
        "| cases | CaseBase (ms) | naive numpy (ms) | naive / CaseBase "
        "| Python loop (ms) | loop / CaseBase | found | retain all (ms) |"
    )
    print("|---:|---:|---:|---:|---:|---:|---:|---:|")
    for n in SIZES:
        problems = random_problems(rng, n)
        base, retain_ms = build(problems, exact=False)
        queries = queries_near(rng, problems, N_QUERIES)
        trust = np.full(n, base.t_init)
        ours = row_of(base)
        naive = naive_numpy(problems.astype(np.float32), trust, base.theta_min, base.epsilon_d)
        answers = [ours(q) for q in queries]
        if answers != [naive(q) for q in queries]:
            raise AssertionError(f"CaseBase and the naive reference disagree at n={n}")
        ours_ms = per_query_ms(base.retrieve, queries)
        naive_ms = per_query_ms(naive, queries)
        loop_cells = "—", "—"
        if n in LOOP_SIZES:
            loop = python_loop(
                [row.tobytes() for row in problems], trust.tolist(), base.theta_min, base.epsilon_d
            )
            few = queries[:N_LOOP_QUERIES]
            if [loop(q) for q in few] != answers[:N_LOOP_QUERIES]:
                raise AssertionError(f"CaseBase and the Python loop disagree at n={n}")
            loop_ms = per_query_ms(loop, few)
            loop_cells = f"{loop_ms:.3f}", f"{loop_ms / ours_ms:.0f}×"
        found = sum(a is not None for a in answers) / len(answers)
        print(
            f"| {n:,} | {ours_ms:.4f} | {naive_ms:.4f} | {naive_ms / ours_ms:.1f}× "
            f"| {loop_cells[0]} | {loop_cells[1]} | {found:.0%} | {retain_ms:.1f} |"
        )

    print("\nExact-match retrieval (global coordinates: view + position, 340 bytes)\n")
    print("| cases | CaseBase hit (µs) | CaseBase miss (µs) | linear scan (µs) | scan / hit |")
    print("|---:|---:|---:|---:|---:|")
    for n in SIZES:
        views = random_problems(rng, n)
        positions = rng.integers(0, 30, size=(n, 2)).astype("<i8")
        problems = np.concatenate([views, positions.view(np.uint8)], axis=1)
        base, _ = build(problems, exact=True)
        hits = [problems[i].tobytes() for i in rng.integers(n, size=N_QUERIES)]
        misses = queries_near(rng, problems, N_QUERIES)

        def scan(problem: bytes, table: npt.NDArray[np.uint8] = problems) -> int | None:
            rows = np.flatnonzero((table == np.frombuffer(problem, np.uint8)).all(axis=1))
            return int(rows[0]) if len(rows) else None

        if [row_of(base)(q) for q in hits[:20]] != [scan(q) for q in hits[:20]]:
            raise AssertionError(f"exact lookup and the scan disagree at n={n}")
        hit_us = per_query_ms(base.retrieve, hits) * 1e3
        miss_us = per_query_ms(base.retrieve, misses) * 1e3
        scan_us = per_query_ms(scan, hits) * 1e3
        print(f"| {n:,} | {hit_us:.2f} | {miss_us:.2f} | {scan_us:.1f} | {scan_us / hit_us:.0f}× |")
    print(f"\n(total {time.perf_counter() - total_start:.1f} s)")


if __name__ == "__main__":
    main()
