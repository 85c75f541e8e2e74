"""``dpp paper``: the D++ paper's figures and tables re-run into a report."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..extras import MissingExtraError, require
from .app import EXIT_OK, is_terminal
from .args import DEFAULTS, Subparsers, shown


def add_parser(sub: Subparsers) -> None:
    """Add the ``paper`` command and its options to the ``dpp`` parser.

    Parameters
    ----------
    sub : Subparsers
        The ``dpp`` parser's subcommands; the new parser's ``func`` is :func:`run`.
    """
    sp = sub.add_parser("paper", help="re-run the D++ paper's figures and tables into a report")
    sp.add_argument("--quick", action="store_true", help="fewer seeds, ranges and sizes (under a minute)")
    sp.add_argument(
        "--out", default=DEFAULTS["paper_out"], help=shown("folder for the report (default ./{paper_out})")
    )
    sp.add_argument(
        "--only",
        action="append",
        metavar="FIG",
        help="only this figure (6, 7, 9, 11, 12, 14, 15, table2, robot, physical; repeatable)",
    )
    sp.set_defaults(func=run)


def run(a: argparse.Namespace) -> int:
    """Re-run the paper's figures and tables into ``report.md`` and ``report.html`` under ``--out``.

    Without the physics extra, says on stderr that the physical robot's runs are left out
    and writes the rest.

    Parameters
    ----------
    a : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        EXIT_OK.
    """
    from ..report.paper import figure_key, run_paper

    # The physical robot's runs are one section's second half: without the physics extra
    # the report still has every figure, the grid rows of that section, and says what it
    # left out; so does this line, before the run.
    if not a.only or "physical" in {figure_key(o) for o in a.only}:
        try:
            require("physics", "the physical robot (Fig. 20-27, --robot physics)", "mujoco")
        except MissingExtraError as e:
            print(f"dpp: paper: the grid rows only: {e}", file=sys.stderr)
    from ..outputs import prepare_folder

    out = prepare_folder(Path(a.out).resolve(), "dpp paper --out")
    sections = run_paper(out, quick=a.quick, only=a.only, progress=is_terminal(sys.stderr))
    for s in sections:
        print(s.title)
    print(f"\nreport written to {out / 'report.md'} and {out / 'report.html'}")
    return EXIT_OK
