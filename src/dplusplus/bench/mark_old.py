"""Which cells should D++ mark OLD: every closed cell, or only observed ones?

Runs D++ with ``mark_old="closed"`` and ``mark_old="observed"`` side by side on
Moving AI problems in unknown terrain, with a sensor narrower than the
detective range (with equal ranges every closed cell is observed and the two
options coincide), and prints success rate, trajectory length over the
optimal length, and cells closed.

Usage: ``python -m dplusplus.bench.mark_old [--problems N] [--range R] [--sensor S] [--data DIR]``
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from typing import Any, TextIO

import numpy as np
from tqdm import tqdm

from ..errors import InputError
from ..planners.dpp import DPlusPlus
from ..sensing.sensors import WindowSensor
from ..simulation.navigate import navigate
from ..world.io import load_map
from ..world.movingai import read_scen, spread_evenly
from .common import movingai_dir, movingai_missing

MAPS = (
    "mapf/maze-32-32-2",
    "mapf/room-64-64-16",
    "mapf/random-64-64-10",
    "mapf/den312d",
    "mapf/warehouse-10-20-10-2-1",
    "mapf/Berlin_1_256",
)


def study(
    n_problems: int, r: int, s: int, out: TextIO = sys.stdout, data: str | None = None
) -> dict[str, Any]:
    """Run the comparison on ``n_problems`` per map (D++ range ``r``, window sensor ``s``),
    print the table to ``out`` and return its figures; ``data``: the Moving AI folder."""
    root = movingai_dir(data)
    if root is None:
        raise SystemExit(f"Moving AI data not found: {movingai_missing()}")
    # (map, reached, length / optimal, cells closed, steps) per run, by marking mode
    rows: dict[str, list[tuple[str, bool, float, int, int]]] = {m: [] for m in ("closed", "observed")}
    jobs = []
    for name in MAPS:
        grid = load_map(root / f"{name}.map")
        probs = read_scen(root / f"{name}-random-1.scen")
        jobs += [(name, grid, probs[i]) for i in spread_evenly(len(probs), n_problems)]
    for name, grid, p in tqdm(jobs, desc="mark_old", file=sys.stderr, disable=None):
        for mode, runs in rows.items():
            res = navigate(
                grid,
                p.start,
                p.goal,
                DPlusPlus(r, mark_old=mode),
                WindowSensor(s),
                max_steps=20 * (grid.width + grid.height) + 1000,
            )
            runs.append(
                (
                    name,
                    res.status == "reached",
                    res.length / p.optimal if p.optimal else 1.0,
                    res.expanded_total,
                    res.steps,
                )
            )
    print(
        f"D++ R={r}, window sensor S={s}, {len(jobs)} Moving AI problems "
        f"({n_problems} per map over {len(MAPS)} maps)",
        file=out,
    )
    print(
        f"{'mark_old':<9} {'reached':>8} {'length/optimal (median, mean)':>31} {'cells closed (median)':>22}",
        file=out,
    )
    summary = {}
    for mode, rs in rows.items():
        ok = [x for x in rs if x[1]]
        ratio = np.array([x[2] for x in ok])
        closed = np.array([x[3] for x in rs])
        summary[mode] = {
            "reached": len(ok),
            "runs": len(rs),
            "ratio_median": float(np.median(ratio)),
            "ratio_mean": float(ratio.mean()),
            "closed_median": float(np.median(closed)),
        }
        print(
            f"{mode:<9} {len(ok):>4}/{len(rs):<3} {np.median(ratio):>15.3f} {ratio.mean():>15.3f} "
            f"{np.median(closed):>22.0f}",
            file=out,
        )
    return summary


def main(argv: Sequence[str] | None = None) -> int:
    """Run the mark-old study from the command line and print its table.

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        0; bad input (such as a missing data folder) exits 2 with argparse's one line.
    """
    ap = argparse.ArgumentParser(prog="python -m dplusplus.bench.mark_old", description=__doc__)
    ap.add_argument("--problems", type=int, default=20, help="problems per map (default 20)")
    ap.add_argument("--range", type=int, default=10)
    ap.add_argument("--sensor", type=int, default=3)
    ap.add_argument(
        "--data",
        metavar="DIR",
        help="the Moving AI data folder (default: $DPP_MOVINGAI; to get it: scripts/get-movingai.sh)",
    )
    a = ap.parse_args(argv)
    try:
        study(a.problems, a.range, a.sensor, data=a.data)
    except InputError as exc:
        ap.error(str(exc))
    return 0


if __name__ == "__main__":
    sys.exit(main())
