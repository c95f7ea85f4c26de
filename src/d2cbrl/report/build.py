"""``build_report``: a results folder → every experiment's tables and figures, and an index.

Each experiment folder found (its id from ``sweep.json``, else the folder's name) gets the
section its declaration in :mod:`d2cbrl.catalog` lays out — the paper's Tables I–II and
Figs. 3–6 for ``exp1-*``, ``exp2`` and ``exp3`` (:mod:`d2cbrl.catalog.paper_experiments`), the
studies' tables and figures (:mod:`d2cbrl.catalog.studies`) — made by :mod:`.page`. An
experiment without a declared page gets ``<name>_table`` (every metric per condition) and
``<name>_reward`` / ``<name>_steps`` curves. Every experiment also gets, beyond the paper,
``<name>_adaptation`` (recovery, zero-shot success, AUC20, post-shift collisions and their
share from cases), the figure ``<name>_recovery`` of recovery per shift per condition, and
(where a learner has cases) the after-shift tables of
:data:`~d2cbrl.report.study_tables.AFTER_SHIFT_TABLES` — ``<name>_stale_cases`` (collisions on
a case's action), ``<name>_stale_reuse`` (steps acted on a stale case) and ``<name>_stale_held``
(stale cases held), by episode after each shift, each where its runs have the column; and
(where such a learner's runs have the interference columns) ``<name>_interference``, how often
other agents' outcomes move the trust of the cases an agent reused in Revise and whether that
goes with failure; ``<name>`` is the experiment's id as a file stem (``exp1_coords``).

Tables are written as ``.md``, ``.csv`` and ``.tex``, figures as ``.png`` and ``.pdf``, all
flat in the output folder beside ``report.md``, and every file atomically. With Experiment 1
in the folder, ``readme_tables.md`` holds the README's results table (:mod:`.readme`).
Where experiment folders hold a sweep's ``timings.csv``, ``timings`` is the training time of
each experiment (:mod:`.timing`).
"""

from __future__ import annotations

import importlib.metadata
import re
from collections.abc import Callable, Sequence
from pathlib import Path

from d2cbrl.catalog import page_of
from d2cbrl.catalog.page import MAX_CURVES
from d2cbrl.io import atomic_write_bytes
from d2cbrl.report import figures, readme, timing
from d2cbrl.report.conditions import ExperimentResults, load_results
from d2cbrl.report.interference import interference_table
from d2cbrl.report.page import generic_page, make_figures, make_tables, recovery_figure
from d2cbrl.report.study_tables import AFTER_SHIFT_TABLES, adaptation_table, stale_case_table
from d2cbrl.report.table import Table, render_csv, render_latex, render_markdown

__all__ = ["build_report"]


def _slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "_", name).strip("_").lower() or "runs"


def _setting(e: ExperimentResults) -> str:
    """The config fields that matter for comparing with the paper, over all conditions."""
    env = [c.config.env for c in e.conditions]
    grids = [x for x in env if x.kind == "shift_grid"]
    maps = [x.pogema for x in env if x.kind == "pogema"]
    parts: list[tuple[str, set[str]]] = []
    if grids:
        parts.append(("grid G", {str(x.grid_size) for x in grids}))
    if maps:
        parts.append(("POGEMA map", {"fixed" if p.map else f"{p.height}×{p.width}" for p in maps}))
        parts.append(("density", {f"{p.density:g}" for p in maps if p.map is None}))
        parts.append(("targets", {p.targets.replace("_", "-") for p in maps}))
    parts.append(("agents N", {str(x.n_agents) for x in env}))
    if grids:
        parts.append(("obstacles", {str(x.n_obstacles) for x in grids}))
    parts += [
        ("episodes", {str(c.config.episodes) for c in e.conditions}),
        ("shift every", {str(x.shift_every) for x in env}),
        ("max steps", {str(x.max_steps) for x in env}),
        ("global coords", {"yes" if x.global_coords else "no" for x in env}),
    ]
    frequencies = {str(c.config.dqn.train_frequency) for c in e.conditions}
    if frequencies != {"1"}:
        parts.append(("steps per update", frequencies))
    parts = [(name, values) for name, values in parts if values]
    return "; ".join(f"{name} {', '.join(sorted(v, key=_natural))}" for name, v in parts)


def _natural(text: str) -> tuple[int, float | str]:
    try:
        return (0, float(text))
    except ValueError:
        return (1, text)


def _profile_note(e: ExperimentResults) -> str:
    if e.profile == "paper":
        return (
            "Profile `paper`: the paper's settings (docs/design.md#experiments), so its "
            "numbers compare directly."
        )
    if e.profile:
        return (
            f"Profile `{e.profile}`: fewer seeds and episodes and/or a smaller grid than the "
            "paper's, so compare with the paper's numbers in trend, not in value."
        )
    return "Profile unknown (no sweep.json); check the setting above against the paper's."


def _skipped_note(e: ExperimentResults) -> list[str]:
    lines = []
    if e.unfinished:
        shown = ", ".join(f"`{r}`" for r in e.unfinished[:5])
        more = f" and {len(e.unfinished) - 5} more" if len(e.unfinished) > 5 else ""
        lines.append(
            f"Skipped {len(e.unfinished)} unfinished run(s) (no summary.json): {shown}{more}."
        )
    for run, why in e.unreadable:
        lines.append(f"Skipped finished run `{run}`, unreadable: {why}")
    if e.not_started:
        lines.append(f"{e.not_started} run(s) listed in sweep.json have not started.")
    return lines


def _found_table(experiments: Sequence[ExperimentResults]) -> list[str]:
    lines = [
        "| Experiment | Reproduces | Profile | Conditions | Finished | Skipped (unfinished)"
        " | Unreadable | Not started | Seeds |",
        "|:---|:---|:---|---:|---:|---:|---:|---:|:---|",
    ]
    for e in experiments:
        page = page_of(e.name)
        seeds = ", ".join(map(str, e.seeds)) or "—"
        lines.append(
            f"| `{e.name}` | {(page.reproduces if page else '') or '—'} | {e.profile or 'unknown'} "
            f"| {len(e.conditions)} | {e.n_finished} | {len(e.unfinished)} "
            f"| {len(e.unreadable)} | {e.not_started} | {seeds} |"
        )
    return lines


def _write_table(table: Table, out: Path, written: list[Path], heading: str) -> list[str]:
    """Write ``table`` as Markdown, CSV and LaTeX into ``out`` (adding the paths to
    ``written``); return its section of ``report.md``."""
    for suffix, text in (
        ("md", render_markdown(table)),
        ("csv", render_csv(table)),
        ("tex", render_latex(table)),
    ):
        path = out / f"{table.name}.{suffix}"
        atomic_write_bytes(path, text.encode("utf-8"))
        written.append(path)
    return [
        f"{heading} {table.title}",
        "",
        render_markdown(table, title=False),
        f"Files: [{table.name}.md]({table.name}.md) · [CSV]({table.name}.csv) · "
        f"[LaTeX]({table.name}.tex)",
        "",
    ]


def _version() -> str:
    try:
        return importlib.metadata.version("d2cbrl")
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


def build_report(
    results_dir: str | Path,
    out_dir: str | Path,
    *,
    figures_too: bool = True,
    log: Callable[[str], None] | None = None,
) -> list[Path]:
    """Write the tables and figures of every experiment in ``results_dir`` and an index
    ``report.md`` into ``out_dir``; return the paths written (``report.md`` last).

    Raises a ValueError when ``results_dir`` does not exist or holds no finished run, or when
    ``out_dir`` cannot be a folder. ``figures_too=False`` writes the tables only. ``log``
    receives a warning line per unreadable run (naming its folder, the file and why) and a
    line per experiment with unfinished runs.
    """
    experiments = load_results(results_dir)
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ValueError(f"output folder {out} exists and is not a folder")
    written: list[Path] = []
    used: set[str] = set()
    made: dict[str, Table] = {}  # every table written, by name (the README's blocks reuse them)
    sections: list[str] = []
    for e in experiments:
        if log is not None:
            for run, why in e.unreadable:
                log(f"warning: skipped run {e.path / run}: {why}")
            if e.unfinished:
                log(f"{e.name}: skipped {len(e.unfinished)} unfinished run(s) (no summary.json)")
        if not e.conditions:
            sections += [f"## `{e.name}`", "", "No finished run yet.", *_skipped_note(e), ""]
            continue
        declared = page_of(e.name) if e.name not in used else None
        slug = _slug(e.name)
        while slug in used:
            slug += "_"
        used |= {slug, e.name}
        page = generic_page(e.name, slug) if declared is None else declared
        heading = f"## {page.title} (`{e.name}`)" if declared else f"## `{e.name}`"
        sections += [heading, ""]
        if page.reproduces:
            sections.append(f"Reproduces the paper's {page.reproduces}.  ")
        sections += [f"Setting: {_setting(e)}.  ", _profile_note(e)]
        skipped = _skipped_note(e)
        if skipped:
            sections += ["", *[f"{line}  " for line in skipped[:-1]], skipped[-1]]
        sections.append("")
        adaptation = adaptation_table(
            e, f"{slug}_adaptation", f"Adaptation after each shift ({e.name}; beyond the paper)"
        )
        after_shift = [
            stale_case_table(
                e,
                f"{slug}_{suffix}",
                f"{label} by episode after each shift ({e.name}; beyond the paper)",
                column,
                what,
            )
            for suffix, column, label, what in AFTER_SHIFT_TABLES
        ]
        interference = interference_table(
            e,
            f"{slug}_interference",
            f"Interference among agents in Revise ({e.name}; beyond the paper)",
        )
        for table in [
            *make_tables(page, e, experiments),
            adaptation,
            *(t for t in after_shift if t.rows),
            *([interference] if interference.rows else []),
        ]:
            sections += _write_table(table, out, written, "###")
            made[table.name] = table
        if figures_too:
            makers = make_figures(page, e)
            if not makers:
                why = (
                    f"{len(e.conditions)} conditions are more than {MAX_CURVES} curves can "
                    "show readably"
                    if len(e.conditions) > MAX_CURVES
                    else "no D²CBRL-DQN run"
                )
                sections += [f"No figures: {why}; see the table.", ""]
            recovery, why_not = recovery_figure(page, e, slug)
            if why_not:
                sections += [f"No recovery-per-shift figure: {why_not}; see the table.", ""]
            for name, caption, make in [*makers, *recovery]:
                written += figures.write_figure(make, out, name)
                sections += [
                    f"### {caption}",
                    "",
                    f"![{caption}]({name}.png)",
                    "",
                    f"[{name}.png]({name}.png) · [PDF]({name}.pdf)",
                    "",
                ]
    if timing.has_timings(experiments):
        made["timings"] = timing.timing_table(experiments)
        sections += _write_table(made["timings"], out, written, "##")
    found = readme.blocks(experiments, made)
    if found:
        path = out / "readme_tables.md"
        atomic_write_bytes(path, readme.render(found).encode("utf-8"))
        written.append(path)
        sections += [
            "## The README's tables",
            "",
            "[readme_tables.md](readme_tables.md): "
            + ", ".join(f"`{key}`" for key in found)
            + ", as the README shows them between its `<!-- results:KEY:… -->` markers.",
            "",
        ]
    header = [
        "# d2cbrl report",
        "",
        f"Results folder: `{Path(results_dir)}` · built by `d2cbrl report` (d2cbrl {_version()}).",
        "Ours: mean ± sample std over seeds, and the interquartile mean (IQM) with a 95 % "
        "percentile-bootstrap CI; the paper's published numbers beside them.",
        "",
        *_found_table(experiments),
        "",
    ]
    report = out / "report.md"
    atomic_write_bytes(report, ("\n".join(header + sections).rstrip() + "\n").encode("utf-8"))
    written.append(report)
    return written
