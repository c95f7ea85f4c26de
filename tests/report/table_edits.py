"""Edits to a copy of a committed report's Markdown tables, for the tests that render a
results page from the cells a later seed could change."""

from __future__ import annotations

from pathlib import Path


def edit_row(folder: Path, name: str, row: str, column: str, value: str) -> None:
    """Set one cell of the first table of ``folder/name``: the row whose leading cells are
    ``row`` (a ``|``-joined key such as ``"4 | 10"``)."""
    path = folder / name
    lines = path.read_text(encoding="utf-8").split("\n")
    start = next(i for i, line in enumerate(lines) if line.startswith("|"))
    header = [cell.strip() for cell in lines[start].strip("|").split("|")]
    index = header.index(column)
    key = [part.strip() for part in row.split("|")]
    hits = 0
    for i in range(start + 2, len(lines)):
        if not lines[i].startswith("|"):
            break
        cells = [cell.strip() for cell in lines[i].strip().strip("|").split("|")]
        if cells[: len(key)] == key:
            cells[index] = value
            lines[i] = "| " + " | ".join(cells) + " |"
            hits += 1
    assert hits == 1, f"{name}: {hits} rows {key}"
    path.write_text("\n".join(lines), encoding="utf-8")
