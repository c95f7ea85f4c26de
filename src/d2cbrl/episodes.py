"""The episode table: its schema, its validation and ``episodes.csv`` (docs/design.md#metrics).

The training loop logs one row per agent and episode with the columns of
:data:`EPISODE_COLUMNS`. Columns added later (:data:`COLUMN_ADDITIONS`) are absent from the
files written before them: every schema of :func:`is_schema` is read, and a table of any of
them is valid (the added columns are then absent, never invented). A run keeps the schema it
started with (:func:`project_rows`), so a run resumed under newer code stays one table.

A table is validated once, where it enters — :func:`check_table` on rows or columns,
:func:`read_table` on a file — and comes back as :class:`Episodes`, which every metric
accepts without checking it again.

``episodes.csv`` is written with the ``csv`` module (ints as ints, floats as ``repr``: the same
rows always give the same bytes, and reading gives them back exactly). A file in that plain
form is read with one regex and ``int``/``float`` per cell; anything else goes through pandas,
cell by cell, which names the file, line and column of what it refuses.
A path ending in ``.gz`` is gzip-compressed (without a timestamp, so the bytes are stable).
"""

from __future__ import annotations

import csv
import functools
import gzip
import io
import numbers
import os
import re
import zlib
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any, TypeAlias

import numpy as np
import numpy.typing as npt
import pandas as pd

from d2cbrl.io import atomic_write_bytes

__all__ = [
    "ADDED_COLUMNS",
    "COLUMN_ADDITIONS",
    "EPISODE_COLUMNS",
    "EPISODE_FILES",
    "FLOAT_COLUMNS",
    "INT_COLUMNS",
    "NON_NEGATIVE_COLUMNS",
    "SCHEMAS",
    "V1_COLUMNS",
    "EpisodeArrays",
    "EpisodeRow",
    "EpisodeTable",
    "Episodes",
    "append_episode_rows",
    "check_table",
    "episodes_file",
    "is_schema",
    "project_rows",
    "read_episodes",
    "read_episodes_csv",
    "read_table",
    "table_to_arrays",
    "write_episodes_csv",
]

#: The columns of the episode table, in file order (one row per agent and episode).
#: ``case_base_size`` is the agent's own case base (for ``dqn_sh_cbr`` the one shared base),
#: ``team_case_base_size`` the cases the whole team holds (the shared base, or the sum of the
#: N bases; 0 for ``idqn``); ``case_collisions`` the collisions on steps whose action came
#: from a case; ``conflicts`` the steps on which another agent blocked the agent's move (an
#: environment that reports no ``conflict`` info, such as ShiftGrid, where agents never block
#: each other, has none). Of the ``n_case`` steps, ``n_case_stale`` reused a case produced
#: before the episode's layout began (a stale case: the world it was made in has shifted) and
#: ``n_case_received`` a case another agent produced; ``stale_cases_held`` and
#: ``received_cases_held`` count those kinds among the cases the agent can retrieve from at the
#: episode's end (its own base; for ``dqn_sh_cbr`` the shared one).
#: ``cases_opposed``, ``cases_decayed_in_use`` and ``trust_interference`` measure what the episode's
#: Revise (Eq. 6) does to the cases the agent reused through the *other* agents' outcomes
#: (:mod:`d2cbrl.cbr.interference`, docs/design.md#interference): the reused problems another agent
#: reused with the opposite outcome; those another agent's success decayed by δ⁰; the trust the
#: others' Revise steps removed from them (after clipping, summed). For ``d2cbrl`` each base is
#: revised by its owner only: the two counts are of copies of the problem in other agents' bases,
#: the trust is 0; for ``idqn`` (and an episode that does not learn) all three are 0.
#: ``cases_received`` counts the cases delivered to the agent in the episode (its
#: ``others_tcb``), ``received_added`` and ``received_replaced`` those of them that the
#: episode's Retain added as a new problem or let replace the stored case of their problem
#: (the rest were not stored: their problem was stored with as few steps to go);
#: ``own_cases_trust`` and ``received_cases_trust`` are the mean trust, after Retain, of the
#: cases the agent can retrieve from that it produced and that another agent produced (0.0
#: where it holds none of that kind; ``received_cases_held`` says how many).
EPISODE_COLUMNS: tuple[str, ...] = (
    "episode",
    "agent",
    "return",
    "length",
    "success",
    "collisions",
    "case_collisions",
    "conflicts",
    "n_random",
    "n_case",
    "n_case_stale",
    "n_case_received",
    "n_dqn",
    "cases_reused",
    "cases_opposed",
    "cases_decayed_in_use",
    "trust_interference",
    "case_base_size",
    "team_case_base_size",
    "stale_cases_held",
    "received_cases_held",
    "cases_received",
    "received_added",
    "received_replaced",
    "own_cases_trust",
    "received_cases_trust",
    "messages_sent",
    "messages_received",
    "epsilon_case",
    "epsilon_dqn",
    "layout",
    "shortest_path",
)

#: The columns added after the first schema, one group per addition, oldest first. A valid
#: table holds the first schema's columns plus whole groups (any of them: code of another
#: branch may have added one and not another), in :data:`EPISODE_COLUMNS` order: a file
#: written before a column existed simply lacks it, and reading never invents it.
COLUMN_ADDITIONS: tuple[frozenset[str], ...] = (
    frozenset({"case_collisions", "team_case_base_size"}),
    frozenset({"conflicts"}),
    frozenset({"n_case_stale", "n_case_received", "stale_cases_held", "received_cases_held"}),
    frozenset({"cases_opposed", "cases_decayed_in_use", "trust_interference"}),
    frozenset(
        {
            "cases_received",
            "received_added",
            "received_replaced",
            "own_cases_trust",
            "received_cases_trust",
        }
    ),
)

#: Every added column (absent from older files).
ADDED_COLUMNS: frozenset[str] = frozenset().union(*COLUMN_ADDITIONS)

#: The first schema (17 columns), still read and written.
V1_COLUMNS: tuple[str, ...] = tuple(c for c in EPISODE_COLUMNS if c not in ADDED_COLUMNS)

#: The schemas d2cbrl has written, oldest first (the last is :data:`EPISODE_COLUMNS`): the
#: first schema's columns and those of the first ``k`` additions, in file order.
SCHEMAS: tuple[tuple[str, ...], ...] = tuple(
    tuple(c for c in EPISODE_COLUMNS if c not in frozenset().union(*COLUMN_ADDITIONS[k:]))
    for k in range(len(COLUMN_ADDITIONS) + 1)
)


def is_schema(columns: Sequence[str]) -> bool:
    """Whether ``columns`` are a valid table's, in order: the first schema's plus whole
    additions, in :data:`EPISODE_COLUMNS` order."""
    names = frozenset(columns)
    if len(names) != len(columns) or not names >= set(V1_COLUMNS):
        return False
    if not all(group <= names or not group & names for group in COLUMN_ADDITIONS):
        return False
    return tuple(columns) == tuple(c for c in EPISODE_COLUMNS if c in names)


#: Columns holding real numbers; written with ``repr`` so that a CSV round trip is exact.
#: ``return`` is real so that reward shaping other than the paper's integers stays loggable.
FLOAT_COLUMNS: frozenset[str] = frozenset(
    {
        "return",
        "trust_interference",
        "own_cases_trust",
        "received_cases_trust",
        "epsilon_case",
        "epsilon_dqn",
    }
)

#: Columns holding integers (counts, indices, 0/1 flags).
INT_COLUMNS: frozenset[str] = frozenset(EPISODE_COLUMNS) - FLOAT_COLUMNS

#: Columns that can never be negative: every one but the episode return.
NON_NEGATIVE_COLUMNS: frozenset[str] = frozenset(EPISODE_COLUMNS) - {"return"}

#: The names a run folder's episode table may have, in the order they are looked for.
EPISODE_FILES: tuple[str, ...] = ("episodes.csv", "episodes.csv.gz")

EpisodeRow: TypeAlias = Mapping[str, int | float]
#: Column name → 1-D array (int64 for :data:`INT_COLUMNS`, float64 for :data:`FLOAT_COLUMNS`).
EpisodeArrays: TypeAlias = dict[str, npt.NDArray[Any]]
#: What :func:`check_table` (and so every metric) accepts: rows, or columns.
EpisodeTable: TypeAlias = Sequence[EpisodeRow] | Mapping[str, npt.ArrayLike]


# ---------------------------------------------------------------------------------------------
# Schema and validation
# ---------------------------------------------------------------------------------------------


def _schema(names: set[str] | frozenset[str], where: str) -> tuple[str, ...]:
    """The schema whose columns are exactly ``names``, or a ValueError naming the first
    missing (against the schema ``names`` is closest to) or unknown column."""
    schema = tuple(c for c in EPISODE_COLUMNS if c in names)
    if len(schema) == len(names) and is_schema(schema):
        return schema
    reference = _closest_schema(names)
    missing = [c for c in reference if c not in names]
    if missing:
        raise ValueError(f"{where}: missing column {missing[0]!r} (missing: {missing})")
    extra = sorted(set(names) - set(EPISODE_COLUMNS))
    raise ValueError(f"{where}: unknown column {extra[0]!r} (unknown: {extra})")


def _closest_schema(names: set[str] | frozenset[str]) -> tuple[str, ...]:
    """The schema of the first columns and of every addition ``names`` has a column of (what
    a table with those columns should have been)."""
    groups = [group for group in COLUMN_ADDITIONS if group & names]
    wanted = set(V1_COLUMNS).union(*groups)
    return tuple(c for c in EPISODE_COLUMNS if c in wanted)


def _rows_schema(rows: Sequence[object]) -> tuple[str, ...]:
    """The one schema of all ``rows`` (ValueError naming the first row that differs)."""
    schema = EPISODE_COLUMNS
    for i, row in enumerate(rows):
        if not isinstance(row, Mapping):
            raise ValueError(f"row {i} must be a mapping column -> value, got {row!r}")
        if i == 0:
            schema = _schema(set(row), "row 0")
        elif len(row) != len(schema) or not all(c in row for c in schema):
            other = _schema(set(row), f"row {i}")
            raise ValueError(f"row {i} has the columns of another schema than row 0: {other}")
    return schema


def _as_column(name: str, values: npt.ArrayLike) -> npt.NDArray[Any]:
    """One column as a 1-D int64 or float64 array; integral floats are accepted in int columns."""
    arr = np.asarray(values)
    if arr.ndim != 1:
        raise ValueError(f"column {name!r} must be 1-D, got shape {arr.shape}")
    if arr.dtype.kind not in "biuf":
        raise ValueError(f"column {name!r} must be numeric, got dtype {arr.dtype}")
    if name in FLOAT_COLUMNS:
        return arr.astype(np.float64)
    if arr.dtype.kind == "f":
        bad = np.flatnonzero(~np.isfinite(arr) | (arr != np.round(arr)))
        if bad.size:
            i = int(bad[0])
            raise ValueError(f"column {name!r} must hold integers, got {arr[i]!r} at row {i}")
    return arr.astype(np.int64)


def table_to_arrays(rows: Sequence[EpisodeRow]) -> EpisodeArrays:
    """Rows → one typed 1-D array per column of their schema (no check across rows).

    Every row must have the columns of one schema (ValueError naming the first missing or
    unknown column and the row). Int columns become int64 (integral floats and bools are
    accepted), float columns float64. An empty sequence gives empty :data:`EPISODE_COLUMNS`.
    """
    schema = _rows_schema(rows)
    return {name: _as_column(name, [row[name] for row in rows]) for name in schema}


class Episodes(Mapping[str, npt.NDArray[Any]]):
    """A validated, read-only episode table: column name → 1-D array (see :func:`check_table`).

    Holds the columns of one schema; :meth:`has` says whether an added column is present.
    """

    __slots__ = ("_columns", "n_rows")

    def __init__(self, columns: EpisodeArrays, _checked: object = None) -> None:
        if _checked is not _TOKEN:
            raise TypeError("Episodes are made by check_table or read_table")
        self._columns = columns
        self.n_rows = next(iter(columns.values())).shape[0]

    def __getitem__(self, name: str) -> npt.NDArray[Any]:
        return self._columns[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._columns)

    def __len__(self) -> int:
        return len(self._columns)

    def has(self, name: str) -> bool:
        """Whether the table holds column ``name`` (the :data:`ADDED_COLUMNS` may be absent)."""
        return name in self._columns


_TOKEN = object()


def check_table(table: EpisodeTable | Episodes) -> Episodes:
    """Validate a table once: rows or columns → :class:`Episodes` (returned as is if it is one).

    Valid: the columns of one schema, of equal length, not empty; one row per (agent,
    episode) and every agent has a row in every episode; all agents of an episode share its
    layout; ``success`` ∈ {0, 1}; ``length`` and ``shortest_path`` ≥ 0. A ValueError names
    the first violation.
    """
    if isinstance(table, Episodes):
        return table
    if isinstance(table, Mapping):
        schema = _schema(set(table), "table")
        a = {name: _as_column(name, table[name]) for name in schema}
        lengths = {name: arr.shape[0] for name, arr in a.items()}
        if len(set(lengths.values())) > 1:
            raise ValueError(f"table columns differ in length: {lengths}")
    elif isinstance(table, str | bytes) or not isinstance(table, Sequence):
        raise ValueError(f"table must be a sequence of rows or a mapping of columns, got {table!r}")
    else:
        a = table_to_arrays(table)
    _check_rows(a)
    return Episodes(a, _TOKEN)


def _check_rows(a: EpisodeArrays) -> None:
    n_rows = a["episode"].shape[0]
    if n_rows == 0:
        raise ValueError("table is empty: no (agent, episode) rows")
    bad = np.flatnonzero((a["success"] != 0) & (a["success"] != 1))
    if bad.size:
        raise ValueError(
            f"column 'success' must be 0 or 1, got {a['success'][bad[0]]} at row {bad[0]}"
        )
    for name in ("length", "shortest_path"):
        bad = np.flatnonzero(a[name] < 0)
        if bad.size:
            raise ValueError(f"column {name!r} must be >= 0, got {a[name][bad[0]]} at row {bad[0]}")
    pairs = np.stack([a["agent"], a["episode"]], axis=1)  # (n_rows, 2)
    unique_pairs, counts = np.unique(pairs, axis=0, return_counts=True)
    if np.any(counts > 1):
        agent, episode = unique_pairs[np.argmax(counts > 1)]
        raise ValueError(f"table has more than one row for agent {agent} in episode {episode}")
    agents = np.unique(a["agent"])
    episodes, episode_index = np.unique(a["episode"], return_inverse=True)
    if n_rows != agents.size * episodes.size:
        raise ValueError(
            f"table is not rectangular: {n_rows} rows for {agents.size} agents × "
            f"{episodes.size} episodes (every agent needs a row in every episode)"
        )
    layout_min = np.full(episodes.size, np.iinfo(np.int64).max, dtype=np.int64)
    layout_max = np.full(episodes.size, np.iinfo(np.int64).min, dtype=np.int64)
    np.minimum.at(layout_min, episode_index, a["layout"])
    np.maximum.at(layout_max, episode_index, a["layout"])
    mixed = np.flatnonzero(layout_min != layout_max)
    if mixed.size:
        raise ValueError(f"agents disagree on the layout of episode {episodes[mixed[0]]}")


def project_rows(rows: Sequence[EpisodeRow], schema: Sequence[str]) -> list[dict[str, int | float]]:
    """``rows`` restricted to the columns of ``schema`` (:func:`is_schema`), in its order:
    how a run that began under an older schema keeps it for the rows made after a resume.
    ValueError if ``schema`` is not a schema or a row lacks one of its columns."""
    if not is_schema(tuple(schema)):
        raise ValueError(f"not an episode-table schema: {list(schema)}")
    for i, row in enumerate(rows):
        missing = [c for c in schema if c not in row]
        if missing:
            raise ValueError(f"row {i} lacks column {missing[0]!r} of the schema")
    return [{c: row[c] for c in schema} for row in rows]


# ---------------------------------------------------------------------------------------------
# Writing episodes.csv
# ---------------------------------------------------------------------------------------------


def _format_value(name: str, value: object, row: int) -> str:
    """One cell: ints as ints, floats as ``repr`` (shortest exact round-trip form)."""
    if name in FLOAT_COLUMNS:
        if isinstance(value, numbers.Real | np.bool_):
            return repr(float(value))  # float() first: numpy scalars repr as np.float64(…)
    elif isinstance(value, numbers.Integral | np.bool_):
        return str(int(value))
    elif isinstance(value, numbers.Real) and float(value).is_integer():
        return str(int(float(value)))
    kind = "a real number" if name in FLOAT_COLUMNS else "an integer"
    raise ValueError(f"row {row}: column {name!r} must be {kind}, got {value!r}")


def _csv_text(
    header: Sequence[str] | None, rows: Sequence[EpisodeRow], schema: Sequence[str]
) -> str:
    """Rows as CSV text (header first unless None); every cell validated before any is written.

    Line ends are "\\n", not csv's default "\\r\\n": the same bytes on every platform.
    """
    cells = [[_format_value(name, row[name], i) for name in schema] for i, row in enumerate(rows)]
    text = io.StringIO(newline="")
    writer = csv.writer(text, lineterminator="\n")
    if header is not None:
        writer.writerow(header)
    writer.writerows(cells)
    return text.getvalue()


def _encode(path: Path, text: str) -> bytes:
    data = text.encode("utf-8")
    return gzip.compress(data, mtime=0) if path.suffix == ".gz" else data


def write_episodes_csv(rows: Sequence[EpisodeRow], path: str | os.PathLike[str]) -> None:
    """Write the episode table to ``path`` atomically (temp file + fsync + ``os.replace``).

    Header = the rows' schema (:func:`is_schema`; :data:`EPISODE_COLUMNS` for no rows);
    int columns as ints, float
    columns as
    ``repr(float)``, so the same rows always give the same bytes. All rows are validated first;
    on a ValueError nothing is written. ``*.gz``: gzip-compressed.
    """
    target = Path(path)
    schema = _rows_schema(rows)
    atomic_write_bytes(target, _encode(target, _csv_text(schema, rows, schema)))


def append_episode_rows(rows: Sequence[EpisodeRow], path: str | os.PathLike[str]) -> None:
    """Append rows to ``path`` in the format of :func:`write_episodes_csv`.

    A new or empty file, or one holding only a header, gets the header of the rows' schema
    first. Otherwise the file must have that header and end with a complete line (ValueError
    otherwise, nothing written), so appending in chunks gives the same bytes as writing all
    rows at once. Not for ``*.gz`` files.
    """
    target = Path(path)
    if target.suffix == ".gz":
        raise ValueError(f"{target}: cannot append to a compressed file")
    if not rows:
        return
    schema = _rows_schema(rows)
    data = target.read_bytes() if target.exists() else b""
    first_line, _, rest = data.partition(b"\n")
    if not rest:  # new, empty or header only: (re)start it with this schema's header
        if data:
            header = next(csv.reader([first_line.decode("utf-8", errors="replace")]), [])
            _check_header(header, target)
        atomic_write_bytes(target, _csv_text(schema, rows, schema).encode("utf-8"))
        return
    header = next(csv.reader([first_line.decode("utf-8", errors="replace")]), [])
    if _check_header(header, target) != schema:
        raise ValueError(f"{target}: header {header} does not match the rows' columns {schema}")
    if not data.endswith(b"\n"):
        raise ValueError(f"{target}: ends in a partial line; refusing to append to it")
    with target.open("a", newline="", encoding="utf-8") as stream:
        stream.write(_csv_text(None, rows, schema))


# ---------------------------------------------------------------------------------------------
# Reading episodes.csv
# ---------------------------------------------------------------------------------------------


def _check_header(header: list[str], path: Path) -> tuple[str, ...]:
    """The schema of a file's header (ValueError naming the file otherwise)."""
    if is_schema(header):
        return tuple(header)
    if len(set(header)) != len(header):
        duplicated = sorted({c for c in header if header.count(c) > 1})
        raise ValueError(f"{path}: header repeats column(s) {duplicated}")
    schema = _schema(set(header), f"{path}: header")
    raise ValueError(f"{path}: header columns are out of order: {header}, expected {list(schema)}")


def _read_bytes(path: Path) -> bytes:
    try:
        data = path.read_bytes()
        return gzip.decompress(data) if path.suffix == ".gz" else data
    except FileNotFoundError:
        raise ValueError(f"{path} does not exist") from None
    except (OSError, EOFError, zlib.error) as error:  # gzip: truncated or not gzip
        raise ValueError(f"{path} cannot be read: {error}") from None


def _bad_cell(path: Path, line: int, name: str, text: str) -> ValueError:
    kind = "a real number" if name in FLOAT_COLUMNS else "an integer"
    return ValueError(f"{path}: line {line}: column {name!r} must be {kind}, got {text!r}")


def read_episodes(path: str | os.PathLike[str]) -> pd.DataFrame:
    """Read a file written by :func:`write_episodes_csv` / :func:`append_episode_rows` (or its
    ``.gz``) as a DataFrame: int columns int64, float columns float64, file order.

    A missing, unknown, repeated or misordered header column, a row with the wrong number of
    fields, a cell that does not parse or a last line without its line end (a truncated file)
    gives a ValueError naming the file, line and column.
    """
    source = Path(path)
    data = _read_bytes(source)
    if not data:
        raise ValueError(f"{source}: file is empty, expected the header {list(EPISODE_COLUMNS)}")
    if not data.endswith(b"\n"):
        raise ValueError(f"{source}: ends in a partial line (truncated?)")
    first_line, _, body = data.partition(b"\n")
    schema = _check_header(next(csv.reader([first_line.decode("utf-8", errors="replace")])), source)
    plain = _read_plain_rows(body, schema)
    if plain is not None:
        return plain
    try:
        text = pd.read_csv(io.BytesIO(data), dtype=str, skip_blank_lines=False)
    except pd.errors.ParserError as error:  # a row with too many fields
        found = re.search(r"Expected (\d+) fields in line (\d+), saw (\d+)", str(error))
        if found is None:
            raise ValueError(f"{source}: {error}") from None
        expected, line, fields = found.groups()
        raise ValueError(
            f"{source}: line {line} has {fields} fields, expected {expected}"
        ) from None
    missing = text.isna().to_numpy()  # (n_rows, n_columns): empty cells and absent fields
    rows_with_gaps = np.flatnonzero(missing.any(axis=1))
    if rows_with_gaps.size:
        i = int(rows_with_gaps[0])
        present = int((~missing[i]).sum())
        if missing[i, present:].all():  # the row ends early
            raise ValueError(f"{source}: line {i + 2} has {present} fields, expected {len(schema)}")
        raise _bad_cell(source, i + 2, schema[int(np.argmax(missing[i]))], "")
    columns: dict[str, Any] = {}
    for name in schema:
        cells = text[name]
        if name in FLOAT_COLUMNS:
            ok = cells.map(_parses_as_float)
        else:
            ok = cells.str.fullmatch(r"[+-]?\d+")
        if not ok.all():
            i = int(np.flatnonzero(~ok.to_numpy(dtype=bool))[0])
            raise _bad_cell(source, i + 2, name, cells.iloc[i])
        columns[name] = cells.astype(np.float64 if name in FLOAT_COLUMNS else np.int64)
    return pd.DataFrame(columns)


#: A cell of the plain form that :func:`write_episodes_csv` writes: ASCII digits, no quotes or
#: spaces; an int fits in int64 (at most 18 digits), a float is a decimal with an optional
#: exponent (``repr`` of a finite float). Anything else is read by the general path.
_PLAIN_CELL = {
    int: r"[+-]?[0-9]{1,18}",
    float: r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?",
}


@functools.cache
def _plain_body(schema: tuple[str, ...]) -> re.Pattern[str]:
    """Zero or more complete lines of plain cells, one per column of ``schema``."""
    row = ",".join(_PLAIN_CELL[float if name in FLOAT_COLUMNS else int] for name in schema)
    return re.compile(f"(?:{row}\n)*")


def _read_plain_rows(body: bytes, schema: tuple[str, ...]) -> pd.DataFrame | None:
    """The rows after the header when every cell has the plain form (one regex over the
    whole text, then ``int``/``float`` per cell: the same values as the general path, several
    times faster); None otherwise, for the general path to read (and name what is wrong)."""
    if not body.isascii():
        return None
    text = body.decode("ascii")
    if _plain_body(schema).fullmatch(text) is None:
        return None
    cells = text.replace("\n", ",").split(",")[:-1]  # the last line end leaves one empty
    width = len(schema)
    columns: dict[str, Any] = {}
    for j, name in enumerate(schema):
        kind, dtype = (float, np.float64) if name in FLOAT_COLUMNS else (int, np.int64)
        columns[name] = np.array(list(map(kind, cells[j::width])), dtype=dtype)
    return pd.DataFrame(columns)


def _parses_as_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def read_episodes_csv(path: str | os.PathLike[str]) -> list[dict[str, int | float]]:
    """:func:`read_episodes` as one dict per row (int columns as int, float columns as float)."""
    rows: list[dict[str, int | float]] = read_episodes(path).to_dict("records")
    return rows


def read_table(path: str | os.PathLike[str]) -> Episodes:
    """:func:`read_episodes`, then :func:`check_table`; errors name the file."""
    frame = read_episodes(path)
    try:
        return check_table({name: frame[name].to_numpy() for name in frame.columns})
    except ValueError as error:
        raise ValueError(f"{path}: {error}") from None


def episodes_file(run_dir: str | os.PathLike[str]) -> Path:
    """The episode table of a run folder: ``episodes.csv``, else ``episodes.csv.gz``; the
    plain name when neither exists (so that reading it says so)."""
    folder = Path(run_dir)
    for name in EPISODE_FILES:
        if (folder / name).is_file():
            return folder / name
    return folder / EPISODE_FILES[0]
