"""Tests for d2cbrl.episodes: the table's schema, its validation and episodes.csv."""

from __future__ import annotations

import gzip
import math
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import d2cbrl.episodes as episodes_module
from d2cbrl.episodes import (
    COLUMN_ADDITIONS,
    EPISODE_COLUMNS,
    FLOAT_COLUMNS,
    SCHEMAS,
    V1_COLUMNS,
    Episodes,
    append_episode_rows,
    check_table,
    episodes_file,
    is_schema,
    project_rows,
    read_episodes,
    read_episodes_csv,
    read_table,
    table_to_arrays,
    write_episodes_csv,
)
from episode_rows import Row, make_row


def simple_table() -> list[Row]:
    return [make_row(e, a, case_base_size=e + a) for e in range(3) for a in range(2)]


# --------------------------------------------------------------------------------------------
# Validation
# --------------------------------------------------------------------------------------------


def test_rows_with_a_missing_or_unknown_column_are_rejected() -> None:
    row = make_row(0, 0)
    del row["collisions"]
    with pytest.raises(ValueError, match="missing column 'collisions'"):
        table_to_arrays([make_row(0, 1), row])
    with pytest.raises(ValueError, match="unknown column 'reward'"):
        table_to_arrays([{**make_row(0, 0), "reward": 1.0}])
    renamed = make_row(0, 0)
    renamed["steps"] = renamed.pop("length")
    with pytest.raises(ValueError, match="missing column 'length'"):
        check_table([renamed])


def test_table_to_arrays_types_columns() -> None:
    arrays = table_to_arrays([make_row(0, 0, success=True, length=7.0), make_row(1, 0)])
    assert tuple(arrays) == EPISODE_COLUMNS
    for name, column in arrays.items():
        assert column.dtype == (np.float64 if name in FLOAT_COLUMNS else np.int64), name
    assert arrays["success"].tolist() == [1, 1]
    assert arrays["length"].tolist() == [7, 10]
    with pytest.raises(ValueError, match="'length' must hold integers"):
        table_to_arrays([make_row(0, 0, length=7.5)])


@pytest.mark.parametrize(
    ("rows", "message"),
    [
        ([make_row(0, 0), make_row(0, 0)], "more than one row for agent 0 in episode 0"),
        ([make_row(0, 0), make_row(0, 1), make_row(1, 0)], "not rectangular"),
        ([make_row(0, 0, layout=0), make_row(0, 1, layout=1)], "layout of episode 0"),
        ([make_row(0, 0, success=2)], "'success' must be 0 or 1"),
        ([make_row(0, 0, length=-1)], "'length' must be >= 0"),
    ],
)
def test_malformed_tables_are_rejected(rows: list[Row], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        check_table(rows)


def test_column_arrays_of_different_lengths_are_rejected() -> None:
    arrays = table_to_arrays(simple_table())
    arrays["return"] = arrays["return"][:-1]
    with pytest.raises(ValueError, match="differ in length"):
        check_table(arrays)


# --------------------------------------------------------------------------------------------
# episodes.csv
# --------------------------------------------------------------------------------------------


def csv_rows() -> list[Row]:
    rows = []
    for e in range(3):
        for agent in range(2):
            rows.append(
                make_row(
                    e,
                    agent,
                    length=17 + e,
                    success=agent,
                    epsilon_case=0.9 * 0.95**e,
                    epsilon_dqn=1.0 / 3.0 + agent,
                    **{"return": [-0.0, 0.1, -123.456789, 1e-300, 2.5, -7.0][2 * e + agent]},
                )
            )
    return rows


def test_csv_round_trip_is_lossless(tmp_path: Path) -> None:
    path = tmp_path / "episodes.csv"
    rows = csv_rows()
    write_episodes_csv(rows, path)
    back = read_episodes_csv(path)
    assert back == rows
    for original, read in zip(rows, back, strict=True):
        for name in EPISODE_COLUMNS:
            assert type(read[name]) is (float if name in FLOAT_COLUMNS else int), name
            assert read[name] == original[name]
    assert math.copysign(1.0, back[0]["return"]) == -1.0  # -0.0 survives


def test_csv_rewrite_is_byte_identical(tmp_path: Path) -> None:
    first, second = tmp_path / "a.csv", tmp_path / "b.csv"
    write_episodes_csv(csv_rows(), first)
    write_episodes_csv(read_episodes_csv(first), second)
    assert first.read_bytes() == second.read_bytes()
    data = first.read_bytes()
    assert data.split(b"\n")[0] == ",".join(EPISODE_COLUMNS).encode()
    assert b"\r" not in data  # "\n" line ends on every platform


def test_csv_format_ignores_value_types(tmp_path: Path) -> None:
    """numpy scalars, bools and integral floats in int columns give the same bytes."""
    plain, numpy_typed = tmp_path / "plain.csv", tmp_path / "numpy.csv"
    rows = csv_rows()
    write_episodes_csv(rows, plain)
    converted = [
        {
            k: (np.float64(v) if k in FLOAT_COLUMNS else np.int64(v) if k != "length" else float(v))
            for k, v in r.items()
        }
        for r in rows
    ]
    converted[0]["success"] = False
    write_episodes_csv(converted, numpy_typed)
    assert plain.read_bytes() == numpy_typed.read_bytes()
    assert "np." not in plain.read_text()


def test_csv_writer_rejects_bad_rows_and_keeps_the_old_file(tmp_path: Path) -> None:
    path = tmp_path / "episodes.csv"
    write_episodes_csv(csv_rows(), path)
    before = path.read_bytes()
    bad = [*csv_rows(), make_row(3, 0, length=2.5)]
    with pytest.raises(ValueError, match="row 6: column 'length' must be an integer"):
        write_episodes_csv(bad, path)
    missing = make_row(3, 0)
    del missing["layout"]
    with pytest.raises(ValueError, match="missing column 'layout'"):
        write_episodes_csv([missing], path)
    with pytest.raises(ValueError, match="'epsilon_dqn' must be a real number"):
        write_episodes_csv([make_row(3, 0, epsilon_dqn="0.5")], path)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["episodes.csv"]  # no temp files left


def test_append_then_read(tmp_path: Path) -> None:
    path = tmp_path / "episodes.csv"
    rows = csv_rows()
    append_episode_rows(rows[:2], path)  # new file: header first
    append_episode_rows(rows[2:5], path)
    append_episode_rows([], path)
    append_episode_rows(rows[5:], path)
    assert read_episodes_csv(path) == rows
    whole = tmp_path / "whole.csv"
    write_episodes_csv(rows, whole)
    assert path.read_bytes() == whole.read_bytes()


def test_append_refuses_a_foreign_or_truncated_file(tmp_path: Path) -> None:
    foreign = tmp_path / "foreign.csv"
    foreign.write_text("episode,agent,reward\n1,0,3\n")
    with pytest.raises(ValueError, match="header"):
        append_episode_rows(csv_rows(), foreign)
    assert foreign.read_text() == "episode,agent,reward\n1,0,3\n"
    truncated = tmp_path / "truncated.csv"
    write_episodes_csv(csv_rows(), truncated)
    truncated.write_bytes(truncated.read_bytes()[:-5])  # a crash mid-row
    with pytest.raises(ValueError, match="partial line"):
        append_episode_rows(csv_rows(), truncated)


def write_text(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "episodes.csv"
    path.write_text(text)
    return path


def test_reader_rejects_a_bad_header(tmp_path: Path) -> None:
    header = list(V1_COLUMNS)
    good_line = "0,0,1.0,5,1,0,0,0,5,0,0,0,0,0.5,0.5,0,5\n"
    cases = {
        "missing column 'collisions'": [c for c in header if c != "collisions"],
        "unknown column 'steps'": [*header, "steps"],
        "missing column 'return'": ["reward" if c == "return" else c for c in header],
        "out of order": [header[1], header[0], *header[2:]],
        "repeats": [*header[:-1], "episode"],
    }
    for message, columns in cases.items():
        path = write_text(tmp_path, ",".join(columns) + "\n" + good_line)
        with pytest.raises(ValueError, match=message):
            read_episodes_csv(path)
    with pytest.raises(ValueError, match="empty"):
        read_episodes_csv(write_text(tmp_path, ""))


def test_reader_rejects_malformed_rows(tmp_path: Path) -> None:
    header = ",".join(V1_COLUMNS) + "\n"  # a file from before the added columns
    good = "0,0,1.0,5,1,0,0,0,5,0,0,0,0,0.5,0.5,0,5\n"
    assert len(read_episodes_csv(write_text(tmp_path, header + good))) == 1
    short = good.rsplit(",", 1)[0] + "\n"
    with pytest.raises(ValueError, match="line 3 has 16 fields, expected 17"):
        read_episodes_csv(write_text(tmp_path, header + good + short))
    with pytest.raises(
        ValueError, match=re.escape("line 2: column 'length' must be an integer, got '5.5'")
    ):
        read_episodes_csv(write_text(tmp_path, header + good.replace(",5,1,", ",5.5,1,", 1)))
    with pytest.raises(ValueError, match="line 2: column 'return' must be a real number"):
        read_episodes_csv(write_text(tmp_path, header + good.replace("1.0", "x", 1)))
    with pytest.raises(ValueError, match="line 3 has 18 fields, expected 17"):
        read_episodes_csv(write_text(tmp_path, header + good + good.replace("\n", ",1\n")))
    with pytest.raises(ValueError, match="line 2: column 'layout' must be an integer, got ''"):
        read_episodes_csv(write_text(tmp_path, header + good.replace(",0,5\n", ",,5\n")))
    with pytest.raises(ValueError, match="line 3 has 0 fields"):
        read_episodes_csv(write_text(tmp_path, header + good + "\n" + good))


def test_a_truncated_file_is_named_and_refused(tmp_path: Path) -> None:
    path = tmp_path / "episodes.csv"
    write_episodes_csv(csv_rows(), path)
    path.write_bytes(path.read_bytes()[:-3])  # cut inside the last row
    with pytest.raises(ValueError, match=re.escape(f"{path}: ends in a partial line")):
        read_episodes(path)
    packed = tmp_path / "episodes.csv.gz"
    write_episodes_csv(csv_rows(), packed)
    packed.write_bytes(packed.read_bytes()[:-12])
    with pytest.raises(ValueError, match=re.escape(f"{packed} cannot be read")):
        read_episodes(packed)


def _general_read(path: Path, monkeypatch: pytest.MonkeyPatch) -> pd.DataFrame:
    """``read_episodes`` with the plain-form reader declining every file."""
    with monkeypatch.context() as patch:
        patch.setattr(episodes_module, "_read_plain_rows", lambda body, schema: None)
        return read_episodes(path)


def _same_frames(a: pd.DataFrame, b: pd.DataFrame) -> bool:
    """Same columns, dtypes, index and values to the bit (-0.0 is not 0.0)."""
    return (
        list(a.columns) == list(b.columns)
        and a.index.equals(b.index)
        and all(
            a[c].dtype == b[c].dtype
            and np.array_equal(a[c].to_numpy().view(np.int64), b[c].to_numpy().view(np.int64))
            for c in a.columns
        )
    )


def _v1_line(ret: str, length: str, eps_case: str, eps_dqn: str) -> str:
    return f"0,1,{ret},{length},1,0,0,0,5,0,0,0,0,{eps_case},{eps_dqn},0,5\n"


def test_the_plain_form_is_read_fast_to_the_same_values_as_the_general_path(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Every file the writer makes has the plain form: one regex and ``int``/``float`` per
    cell read it, and give what the general (pandas, cell-checking) path gives, to the bit."""
    header = ",".join(V1_COLUMNS) + "\n"
    lines = [
        _v1_line("0.1", "+7", "-0.0", "1e-320"),  # a subnormal
        _v1_line("2.2250738585072011e-308", "007", "1.7976931348623157e308", "1E+5"),
        _v1_line(".5", "-0", "5.", "5"),
        _v1_line("1e999", "123456789012345678", "-850.0", "0.8122499999999999"),  # inf
    ]
    path = write_text(tmp_path, header + "".join(lines))
    body = path.read_bytes().partition(b"\n")[2]
    plain = episodes_module._read_plain_rows(body, tuple(V1_COLUMNS))
    assert plain is not None, "the plain reader declined a file in the writer's form"
    assert _same_frames(read_episodes(path), _general_read(path, monkeypatch))
    assert read_episodes(path)["length"].tolist() == [7, 7, 0, 123456789012345678]
    assert math.copysign(1.0, read_episodes(path)["epsilon_case"][0]) == -1.0
    assert read_episodes(path)["return"][3] == math.inf
    header_only = write_text(tmp_path, header)
    assert _same_frames(read_episodes(header_only), _general_read(header_only, monkeypatch))
    assert read_episodes(header_only)["length"].dtype == np.int64
    written = tmp_path / "written.csv"
    write_episodes_csv(csv_rows(), written)
    assert (
        episodes_module._read_plain_rows(
            written.read_bytes().partition(b"\n")[2], tuple(EPISODE_COLUMNS)
        )
        is not None
    )


@pytest.mark.parametrize(
    ("ret", "length", "why"),
    [
        (" 1.5", "5", "a space float() ignores"),
        ("1_0.5", "5", "an underscore float() accepts"),
        ('"1.5"', "5", "a quoted cell"),
        ("1.5", "\u0663", "a non-ASCII digit int() accepts"),
        ("inf", "5", "a word float() accepts"),
    ],
)
def test_what_is_not_plain_goes_the_general_way_and_reads_as_before(
    ret: str, length: str, why: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A cell outside the plain form is declined by the fast reader and read (or refused,
    naming the file, line and column) by the general path exactly as before it existed."""
    header = ",".join(V1_COLUMNS) + "\n"
    path = tmp_path / "episodes.csv"
    path.write_text(header + _v1_line(ret, length, "0.5", "0.25"), encoding="utf-8")
    body = path.read_bytes().partition(b"\n")[2]
    assert episodes_module._read_plain_rows(body, tuple(V1_COLUMNS)) is None, why
    assert _same_frames(read_episodes(path), _general_read(path, monkeypatch))
    crlf = tmp_path / "crlf.csv"
    crlf.write_bytes(path.read_bytes().replace(b"\n", b"\r\n"))
    assert (
        episodes_module._read_plain_rows(crlf.read_bytes().partition(b"\n")[2], tuple(V1_COLUMNS))
        is None
    )
    path.write_text(header + _v1_line(ret, "5.0", "0.5", "0.25"), encoding="utf-8")
    with pytest.raises(ValueError, match=re.escape(f"{path}: line 2: column 'length'")):
        read_episodes(path)


# --------------------------------------------------------------------------------------------
# Both schemas, and .gz
# --------------------------------------------------------------------------------------------


def test_a_v1_table_round_trips_without_inventing_the_added_columns(tmp_path: Path) -> None:
    rows = [make_row(e, a, v1=True, collisions=e) for e in range(2) for a in range(2)]
    path = tmp_path / "episodes.csv"
    write_episodes_csv(rows, path)
    assert path.read_text().split("\n")[0] == ",".join(V1_COLUMNS)
    assert read_episodes_csv(path) == rows
    table = read_table(path)
    assert isinstance(table, Episodes)
    assert not table.has("case_collisions") and not table.has("team_case_base_size")
    assert tuple(read_episodes(path).columns) == V1_COLUMNS


def test_the_current_schema_puts_the_added_columns_beside_their_kin() -> None:
    assert EPISODE_COLUMNS.index("case_collisions") == EPISODE_COLUMNS.index("collisions") + 1
    assert EPISODE_COLUMNS.index("conflicts") == EPISODE_COLUMNS.index("case_collisions") + 1
    assert (
        EPISODE_COLUMNS.index("team_case_base_size") == EPISODE_COLUMNS.index("case_base_size") + 1
    )
    reused = EPISODE_COLUMNS.index("cases_reused")
    assert EPISODE_COLUMNS[reused + 1 : reused + 4] == (
        "cases_opposed",
        "cases_decayed_in_use",
        "trust_interference",
    )
    held = EPISODE_COLUMNS.index("received_cases_held")
    assert EPISODE_COLUMNS[held + 1 : held + 6] == (
        "cases_received",
        "received_added",
        "received_replaced",
        "own_cases_trust",
        "received_cases_trust",
    )
    assert len(V1_COLUMNS) == 17 and len(EPISODE_COLUMNS) == 32


def test_every_schema_is_the_first_plus_the_additions_up_to_one() -> None:
    assert SCHEMAS[0] == V1_COLUMNS and SCHEMAS[-1] == EPISODE_COLUMNS
    assert [len(s) for s in SCHEMAS] == [17, 19, 20, 24, 27, 32]
    assert "conflicts" not in SCHEMAS[1] and "case_collisions" in SCHEMAS[1]
    assert "trust_interference" not in SCHEMAS[3] and "n_case_stale" in SCHEMAS[3]
    assert "cases_received" not in SCHEMAS[4] and "trust_interference" in SCHEMAS[4]


def test_trust_interference_is_written_as_a_real_number_the_counts_as_integers(
    tmp_path: Path,
) -> None:
    rows = [make_row(0, 0, cases_opposed=2, cases_decayed_in_use=1, trust_interference=0.3),
            make_row(0, 1)]  # fmt: skip
    path = tmp_path / "episodes.csv"
    write_episodes_csv(rows, path)
    assert path.read_text().split("\n")[1].count(",2,1,0.3,") == 1
    assert read_episodes_csv(path) == rows


@pytest.mark.parametrize("schema", SCHEMAS, ids=[str(len(s)) for s in SCHEMAS])
def test_a_table_of_every_schema_round_trips(schema: tuple[str, ...], tmp_path: Path) -> None:
    rows = [make_row(e, a, schema=schema, collisions=e + a) for e in range(2) for a in range(2)]
    path = tmp_path / "episodes.csv"
    write_episodes_csv(rows, path)
    assert path.read_text().split("\n")[0] == ",".join(schema)
    assert read_episodes_csv(path) == rows
    assert tuple(read_table(path)) == schema


def test_an_addition_is_whole_or_absent_and_any_whole_ones_make_a_schema(tmp_path: Path) -> None:
    header = [c for c in EPISODE_COLUMNS if c != "team_case_base_size"]  # half an addition
    path = write_text(tmp_path, ",".join(header) + "\n")
    with pytest.raises(ValueError, match="missing column 'team_case_base_size'"):
        read_episodes(path)
    later_only = [c for c in EPISODE_COLUMNS if c not in COLUMN_ADDITIONS[0]]
    assert is_schema(later_only) and not is_schema(later_only[::-1])
    rows = [make_row(0, a, schema=later_only, conflicts=a) for a in range(2)]
    write_episodes_csv(rows, path)
    assert read_episodes_csv(path) == rows


def test_project_rows_keeps_a_schema_and_refuses_what_is_not_one() -> None:
    rows = [make_row(0, 0, conflicts=3), make_row(0, 1)]
    projected = project_rows(rows, SCHEMAS[1])
    assert [tuple(r) for r in projected] == [SCHEMAS[1]] * 2
    assert projected[0]["collisions"] == rows[0]["collisions"]
    with pytest.raises(ValueError, match="not an episode-table schema"):
        project_rows(rows, ("episode", "agent"))
    with pytest.raises(ValueError, match="row 0 lacks column 'conflicts'"):
        project_rows([make_row(0, 0, schema=SCHEMAS[1])], EPISODE_COLUMNS)


def test_rows_of_two_schemas_are_not_one_table(tmp_path: Path) -> None:
    rows = [make_row(0, 0), make_row(0, 1, v1=True)]
    with pytest.raises(ValueError, match="row 1 has the columns of another schema"):
        write_episodes_csv(rows, tmp_path / "episodes.csv")
    with pytest.raises(ValueError, match="row 1 has the columns of another schema"):
        check_table(rows)
    path = tmp_path / "v1.csv"
    write_episodes_csv([make_row(0, 0, v1=True)], path)
    with pytest.raises(ValueError, match="does not match the rows' columns"):
        append_episode_rows([make_row(1, 0)], path)


def test_a_header_only_file_takes_the_schema_of_the_first_rows(tmp_path: Path) -> None:
    """train writes the header, then appends: a v1 writer must still give a clean v1 file."""
    path, whole = tmp_path / "episodes.csv", tmp_path / "whole.csv"
    rows = [make_row(e, 0, v1=True) for e in range(3)]
    write_episodes_csv([], path)  # the current header
    append_episode_rows(rows[:1], path)
    append_episode_rows(rows[1:], path)
    write_episodes_csv(rows, whole)
    assert path.read_bytes() == whole.read_bytes()


def test_gz_files_round_trip_with_stable_bytes(tmp_path: Path) -> None:
    run = tmp_path / "run"
    assert episodes_file(run) == run / "episodes.csv"  # neither exists: the plain name
    packed = run / "episodes.csv.gz"
    write_episodes_csv(csv_rows(), packed)
    first = packed.read_bytes()
    write_episodes_csv(csv_rows(), packed)
    assert packed.read_bytes() == first  # no timestamp in the gzip header
    assert episodes_file(run) == packed
    assert read_episodes_csv(packed) == csv_rows()
    plain = run / "episodes.csv"
    write_episodes_csv(csv_rows(), plain)
    assert gzip.decompress(first) == plain.read_bytes()
    assert episodes_file(run) == plain  # the plain file first
    with pytest.raises(ValueError, match="compressed"):
        append_episode_rows(csv_rows(), packed)


def test_episodes_are_made_by_check_table_only() -> None:
    with pytest.raises(TypeError):
        Episodes({"episode": np.zeros(1)})
    checked = check_table(csv_rows())
    assert check_table(checked) is checked
    assert checked.n_rows == 6 and tuple(checked) == EPISODE_COLUMNS
