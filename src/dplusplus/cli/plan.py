"""``dpp plan`` (a shortest path on a known map) and ``dpp scen`` (a Moving AI ``.scen``
file's problems against their optimal lengths)."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from .app import EXIT_MISMATCH, EXIT_OK, EXIT_UNREACHABLE, load
from .args import DEFAULTS, BadInput, Subparsers, int_at_least, nonneg_float, shown
from .options import EXIT_CODES, FORMATTER, MAP_FORMATS, epilog, known_algo, map_options, start_goal


def add_parser(sub: Subparsers) -> None:
    """Add the ``plan`` command (a path on a known map) and ``scen`` (a Moving AI .scen checked).

    Parameters
    ----------
    sub : Subparsers
        The ``dpp`` parser's subcommands; ``plan`` runs :func:`run`, ``scen`` :func:`run_scen`.
    """
    sp = sub.add_parser(
        "plan",
        help="shortest path on a known map",
        formatter_class=FORMATTER,
        epilog=epilog(MAP_FORMATS, EXIT_CODES),
    )
    sp.add_argument("map")
    start_goal(sp, required=True)
    known_algo(sp)
    sp.add_argument("--allow-unknown", action="store_true", help="let paths cross unknown cells")
    sp.add_argument("--json", action="store_true")
    map_options(sp)
    sp.set_defaults(func=run)

    sp = sub.add_parser(
        "scen",
        help="check a Moving AI .scen file against its optimal lengths",
        formatter_class=FORMATTER,
        epilog=epilog(MAP_FORMATS, EXIT_CODES),
    )
    sp.add_argument("scen")
    sp.add_argument("--map", help="the map (default: the file the .scen names, beside it)")
    known_algo(sp)
    sp.add_argument(
        "--limit",
        type=int_at_least(1),
        help="run N problems spread evenly over the file (first and last included)",
    )
    sp.add_argument(
        "--tolerance",
        type=nonneg_float,
        default=DEFAULTS["tolerance"],
        help=shown("allowed |length - optimal| (default {tolerance:g})"),
    )
    sp.add_argument("--json", action="store_true", help="one JSON object per problem per line")
    sp.set_defaults(func=run_scen)


def run(a: argparse.Namespace) -> int:
    """``dpp plan``."""
    from ..outputs import emit
    from ..planners.base import Problem

    grid = load(a.map, a.threshold)
    problem = Problem(grid, a.start, a.goal, allow_unknown=a.allow_unknown)
    from ..planners.optimal import GridSearch  # after the input checks: this imports numba
    from ..planners.warmup import warm_up

    planner = GridSearch(a.algo, connectivity=a.connectivity, allow_unknown=a.allow_unknown)
    warm_up(planners=(a.algo,))
    r = planner.plan(problem)
    if a.json:
        emit(json.dumps(r.to_json()))
    elif r.found:
        emit(
            f"{r.algo}: found, length {r.length:.5f}, {len(r.path)} cells, "
            f"{r.expanded} expanded, {r.plan_time_s * 1e3:.3f} ms"
        )
    else:
        emit(f"{r.algo}: unreachable ({r.expanded} expanded, {r.plan_time_s * 1e3:.3f} ms)")
    return EXIT_OK if r.found else EXIT_UNREACHABLE


def run_scen(a: argparse.Namespace) -> int:
    """``dpp scen``."""
    import numpy as np
    from tqdm import tqdm

    from ..outputs import emit
    from ..planners.optimal import GridSearch
    from ..planners.warmup import warm_up
    from ..world.movingai import check_scen_against_map, read_scen, scen_map_path, spread_evenly

    problems = read_scen(a.scen)
    if not problems:
        raise BadInput(f"{a.scen}: no problems in the file")
    map_path = Path(a.map) if a.map else scen_map_path(a.scen, problems)
    grid = load(str(map_path))
    check_scen_against_map(a.scen, problems, grid)
    chosen = [problems[i] for i in spread_evenly(len(problems), a.limit)]
    planner = GridSearch(a.algo)
    warm_up(planners=(a.algo,))
    n_bad = n_unreach = 0
    max_diff = 0.0
    times: list[float] = []
    t_all = time.perf_counter()
    bar = tqdm(
        total=len(chosen), desc=Path(a.scen).name, unit="problem", file=sys.stderr, disable=None, leave=False
    )
    results = planner.plan_many(grid, ((p.start, p.goal) for p in chosen))
    for p, r in zip(chosen, results):
        times.append(r.plan_time_s)
        if r.found and r.length is not None:  # found: it has a length
            diff = abs(r.length - p.optimal)
            max_diff = max(max_diff, diff)
            bad = diff > a.tolerance
        else:
            n_unreach += 1
            bad = True
        n_bad += bad
        if a.json:
            row = r.to_json()
            row["index"] = p.index
            row["optimal"] = p.optimal
            emit(json.dumps(row))
        elif bad:
            emit(
                f"mismatch: problem {p.index} (line {p.line}) {p.start}->{p.goal}: "
                f"{r.length if r.found else 'unreachable'} vs optimal {p.optimal}"
            )
        bar.update()
    bar.close()
    wall = time.perf_counter() - t_all
    summary = (
        f"{Path(a.scen).name} on {map_path.name} ({grid.width}x{grid.height}), {a.algo}: "
        f"{len(chosen)} of {len(problems)} problems, {len(chosen) - n_bad} match within "
        f"{a.tolerance:g}, {n_bad} mismatch ({n_unreach} unreachable), max |diff| "
        f"{max_diff:.2e}, median {np.median(times) * 1e3:.3f} ms/problem, "
        f"total {wall:.2f} s"
    )
    if a.json:
        print(summary, file=sys.stderr)
    else:
        emit(summary)
    return EXIT_MISMATCH if n_bad else EXIT_OK
