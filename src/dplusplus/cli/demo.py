"""``dpp demo``: D++ on a U-shaped trap, a maze and an open field."""

from __future__ import annotations

import argparse
from pathlib import Path

from .app import EXIT_OK, EXIT_UNREACHABLE
from .args import DEFAULTS, Subparsers, shown


def add_parser(sub: Subparsers) -> None:
    """Add the ``demo`` command and its options to the ``dpp`` parser.

    Parameters
    ----------
    sub : Subparsers
        The ``dpp`` parser's subcommands; the new parser's ``func`` is :func:`run`.
    """
    sp = sub.add_parser("demo", help="D++ on a U-shaped trap, a maze and an open field")
    sp.add_argument(
        "--out", default=DEFAULTS["demo_out"], help=shown("folder for the pictures (default ./{demo_out})")
    )
    sp.set_defaults(func=run)


def run(a: argparse.Namespace) -> int:
    """Run D++ on the demo maps, print a table of the runs and write their pictures.

    Parameters
    ----------
    a : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        EXIT_OK when every run reached its goal, else EXIT_UNREACHABLE.
    """
    from ..demo import run_demo
    from ..outputs import prepare_folder

    out = prepare_folder(Path(a.out).resolve(), "dpp demo --out")
    rows = run_demo(out)
    head = (
        f"{'map':<11} {'size':>7} {'R':>3} {'status':<11} {'moves':>5} {'length':>7} "
        f"{'optimal':>7} {'ratio':>5} {'1st move':>9} {'med cycle':>10} {'OLD cells':>9}"
    )
    print(head)
    print("-" * len(head))
    for case, r, best in rows:
        median = r.cycle_stats["median"]
        assert r.first_move_s is not None and r.old_mask is not None and median is not None  # D++ decides
        grid_size = f"{r.knowledge.shape[1]}x{r.knowledge.shape[0]}"
        print(
            f"{case.name:<11} {grid_size:>7} {case.detective_range:>3} {r.status:<11} "
            f"{r.steps:>5} {r.length:>7.1f} {best:>7.1f} {r.length / best:>5.2f} "
            f"{r.first_move_s * 1e3:>6.2f} ms {median * 1e6:>7.1f} us "
            f"{int(r.old_mask.sum()):>9}"
        )
    print(f"\npictures written to {out}")
    return EXIT_OK if all(r.status == "reached" for _, r, _ in rows) else EXIT_UNREACHABLE
