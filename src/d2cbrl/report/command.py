"""``d2cbrl report RESULTS [--out DIR]``: the paper's tables and figures from a results folder."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

__all__ = ["register"]


def register(sub: Any) -> None:
    """Add ``d2cbrl report`` to the subcommands of the ``d2cbrl`` parser."""
    parser = sub.add_parser(
        "report",
        help="tables and figures (Table I/II, Figs. 3–6) from a results folder",
        description="Turn a results folder (<results>/<experiment>/<run_id>/{config.json, "
        "episodes.csv, summary.json}) into Markdown/CSV/LaTeX tables and PNG/PDF figures named "
        "after the paper's (table1, fig3a, …), with the paper's numbers beside ours, and an "
        "index report.md, and readme_tables.md (the README's results table). Run folders are "
        "found at any depth. Unfinished runs (no summary.json) are skipped and counted; a finished "
        "run with an unreadable file is skipped with a warning naming the file.",
    )
    parser.add_argument("results", type=Path, metavar="RESULTS", help="the results folder")
    parser.add_argument(
        "--out",
        type=Path,
        default=None,
        metavar="DIR",
        help="where to write the report (default: RESULTS/report)",
    )
    parser.add_argument(
        "--no-figures", action="store_true", help="write the tables and report.md only"
    )
    parser.add_argument(
        "--pages",
        type=Path,
        default=None,
        metavar="DIR",
        help="also write the documentation's results pages of RESULTS' profile into DIR "
        "(docs/results in this repository), rendered from the report's files",
    )
    parser.add_argument(
        "--templates",
        type=Path,
        default=Path("docs/templates/results"),
        metavar="DIR",
        help="the page templates, one folder per profile (default: %(default)s)",
    )

    def handler(args: argparse.Namespace, _main_parser: argparse.ArgumentParser) -> int:
        return _cmd_report(args, parser)  # errors show this subcommand's usage

    parser.set_defaults(handler=handler, subparser=parser)


def _cmd_report(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    # Imported here so that `d2cbrl --help` and the other subcommands never load matplotlib.
    from d2cbrl.report.build import build_report

    out = args.out if args.out is not None else args.results / "report"
    try:
        if args.pages is not None:  # checked before the report is built
            from d2cbrl.report import pages

            profile = pages.profile_of(args.results)
        paths = build_report(
            args.results,
            out,
            figures_too=not args.no_figures,
            log=lambda line: print(line, file=sys.stderr),
        )
        if args.pages is not None:
            paths += pages.write_pages(out, args.templates, args.pages, profile)
    except (ValueError, OSError) as error:  # bad paths, no finished run, unwritable output
        parser.error(str(error))
    for path in paths:
        print(path)
    return 0
