"""``dpp bench``: the core speed figures, measured side by side in one run.

* D++ median and p99 cycle time at R = 5, 15, 50 on a 128x128 and a
  4096x4096 map with 20% random obstacles (seeded), and the ratio between
  the two sizes;
* our A* and Dijkstra on 512x512 and 1024x1024 Moving AI maps (median time
  per problem, cells expanded per second), and pyastar2d on the same A*
  problems, with how often its paths are longer than the optimum.

Targets are checked and printed here, never asserted in unit tests.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from .. import __version__
from ..extras import install_hint
from ..outputs import write_text
from ..planners.warmup import warm_up
from ..world.io import load_map
from ..world.movingai import read_scen, spread_evenly
from . import known
from .common import available, dpp_cycles, machine, movingai_dir, movingai_missing, random_grid
from .report import Row, Target

__all__ = ["KNOWN_MAPS", "known_map_suite", "movingai_dir", "random_grid", "run_bench"]

RANGES = (5, 15, 50)
TARGET_R15_MEDIAN_S = 0.2e-3
TARGET_SIZE_RATIO = 1.5
TARGET_PYASTAR_RATIO = 3.0
# Stricter targets, printed next to the ones above.
TARGET_R15_STRICT_S = 50e-6
TARGET_PYASTAR_STRICT = 1.0

# (label, map file, scenario file) relative to the Moving AI folder.
KNOWN_MAPS = (
    ("512x512 bg512/AR0011SR", "bg512/AR0011SR.map", "bg512/AR0011SR.map.scen"),
    ("512x512 maze/maze512-4-0", "maze/maze512-4-0.map", "maze/maze512-4-0.map.scen"),
    ("1024x1024 street/Berlin_0_1024", "street/Berlin_0_1024.map", "street/Berlin_0_1024.map.scen"),
)


def known_map_suite(
    root: Path, n_problems: int, maps: Sequence[tuple[str, str, str]] = KNOWN_MAPS
) -> list[Row]:
    """Our A*, our Dijkstra and pyastar2d on the same Moving AI problems, timed
    as the ``known`` suite times them (A* and pyastar2d side by side)."""
    has_pyastar = available("pyastar2d")
    rows = []
    for label, map_file, scen_file in maps:
        if not (root / map_file).is_file():
            continue
        grid = load_map(root / map_file)
        probs = read_scen(root / scen_file)
        probs = [probs[i] for i in spread_evenly(len(probs), n_problems)]
        row = {"map": label, "problems": len(probs)}
        runs = (
            known.run_astar_side_by_side(grid, probs)
            if has_pyastar
            else {"dpp-astar": known.run_ours("astar", grid, probs)}
        )
        runs["dpp-dijkstra"] = known.run_ours("dijkstra", grid, probs)
        for algo in ("astar", "dijkstra"):
            recs = [rec for _, rec in runs[f"dpp-{algo}"][1]]
            t = np.array([rec["query_s"] for rec in recs])
            exp = np.array([rec["expanded"] for rec in recs])
            ok = sum(
                rec["length"] is not None and abs(rec["length"] - p.optimal) <= 0.01
                for rec, p in zip(recs, probs)
            )
            row[algo] = {
                "median_s": float(np.median(t)),
                "cells_per_s": float(exp.sum() / t.sum()),
                "optimal": int(ok),
            }
        if has_pyastar:
            recs = [rec for _, rec in runs["pyastar2d"][1]]
            row["pyastar2d"] = {
                "median_s": float(np.median([rec["query_s"] for rec in recs])),
                # no path (length None) counts as longer than the optimum
                "longer_than_optimal": int(
                    sum(
                        rec["length"] is None or rec["length"] > p.optimal + 0.01
                        for rec, p in zip(recs, probs)
                    )
                ),
                "paths_cutting_corners": int(sum((rec["corner_cuts"] or 0) > 0 for rec in recs)),
            }
        rows.append(row)
    return rows


def run_bench(quick: bool = False, json_path: str | None = None, out: TextIO | None = None) -> list[Target]:
    """Run the benchmark, print the tables (to ``out``, default stdout), optionally write JSON.

    Returns its targets, passed or not (``dpp bench`` exits 1 if one failed)."""
    out = sys.stdout if out is None else out
    warm_up()
    sizes = (128, 1024) if quick else (128, 4096)
    cycles = 40 if quick else 400
    n_problems = 5 if quick else 100
    info = machine()
    print(
        f"dplusplus {__version__} bench{' --quick' if quick else ''} on {info['machine']}, "
        f"Python {info['python']}, {info['cpus']} cores",
        file=out,
    )
    report: dict[str, Any] = {"version": __version__, "quick": quick, "dpp": [], "known": []}

    print(f"\nD++ cycle time, 20% random obstacles, {cycles} cycles per run", file=out)
    print(
        f"{'R':>4} " + " ".join(f"{f'{s}x{s} median':>17} {'p99':>9}" for s in sizes) + f" {'ratio':>6}",
        file=out,
    )
    grids = {s: random_grid(s) for s in sizes}
    med15 = ratio15 = None
    worst_ratio = 0.0
    for r in RANGES:
        meds, cells = [], []
        for s in sizes:
            c = dpp_cycles(grids[s], r, cycles)
            meds.append(float(np.median(c)))
            cells.append(f"{meds[-1] * 1e6:>14.1f} us {np.percentile(c, 99) * 1e6:>6.1f} us")
            report["dpp"].append(
                {
                    "range": r,
                    "size": s,
                    "cycles": int(c.size),
                    "median_s": meds[-1],
                    "p99_s": float(np.percentile(c, 99)),
                }
            )
        ratio = meds[1] / meds[0]
        worst_ratio = max(worst_ratio, ratio)
        if r == 15:
            med15, ratio15 = meds[0], ratio
        print(f"{r:>4} " + " ".join(cells) + f" {ratio:>6.2f}", file=out)
    if med15 is None or ratio15 is None:
        raise RuntimeError("RANGES must include R=15, the range the targets are for")

    root = movingai_dir()
    known = []
    if root is None:
        print(f"\nknown-map A*/Dijkstra: skipped, Moving AI data not found: {movingai_missing()}", file=out)
    else:
        maps = KNOWN_MAPS[:1] if quick else KNOWN_MAPS
        known = known_map_suite(root, n_problems, maps)
        report["known"] = known
        print(
            f"\nKnown-map planners on Moving AI problems ({n_problems} per map, spread over the "
            f"buckets): median time per problem",
            file=out,
        )
        print(
            f"{'map':<32} {'A*':>10} {'A* cells/s':>11} {'Dijkstra':>10} {'Dij cells/s':>11} "
            f"{'pyastar2d':>10} {'A*/pyastar':>10}  pyastar2d paths",
            file=out,
        )
        for row in known:
            a, d, py = row["astar"], row["dijkstra"], row.get("pyastar2d")
            pys = (
                (
                    f"{py['median_s'] * 1e3:>7.2f} ms {a['median_s'] / py['median_s']:>10.2f}  "
                    f"{py['longer_than_optimal']} of {row['problems']} longer than optimal, "
                    f"{py['paths_cutting_corners']} cut corners"
                )
                if py
                else f"{'-':>10} {'-':>10}  (pyastar2d not installed: the bench extra, {install_hint('bench')})"
            )
            print(
                f"{row['map']:<32} {a['median_s'] * 1e3:>7.2f} ms {a['cells_per_s']:>11.3g} "
                f"{d['median_s'] * 1e3:>7.2f} ms {d['cells_per_s']:>11.3g} {pys}",
                file=out,
            )
            print(
                f"{'':<32} A* optimal on {a['optimal']}/{row['problems']}, "
                f"Dijkstra on {d['optimal']}/{row['problems']}",
                file=out,
            )

    print("\nTargets", file=out)
    checks = [
        (
            f"D++ R=15 median cycle < {TARGET_R15_MEDIAN_S * 1e3:g} ms on {sizes[0]}x{sizes[0]}",
            med15 < TARGET_R15_MEDIAN_S,
            f"{med15 * 1e6:.1f} us",
        ),
        (
            f"D++ R=15 {sizes[1]}x{sizes[1]} within {TARGET_SIZE_RATIO}x of {sizes[0]}x{sizes[0]}",
            ratio15 <= TARGET_SIZE_RATIO,
            f"{ratio15:.2f}x",
        ),
        (
            f"D++ R=15 median cycle < {TARGET_R15_STRICT_S * 1e6:g} us on {sizes[0]}x{sizes[0]}",
            med15 < TARGET_R15_STRICT_S,
            f"{med15 * 1e6:.1f} us",
        ),
    ]
    for row in known:
        if "pyastar2d" in row:
            q = row["astar"]["median_s"] / row["pyastar2d"]["median_s"]
            checks.append(
                (
                    f"A* within {TARGET_PYASTAR_RATIO:g}x of pyastar2d on {row['map']}",
                    q <= TARGET_PYASTAR_RATIO,
                    f"{q:.2f}x",
                )
            )
            checks.append(
                (f"A* at least as fast as pyastar2d on {row['map']}", q <= TARGET_PYASTAR_STRICT, f"{q:.2f}x")
            )
    for name, ok, value in checks:
        print(f"  [{'PASS' if ok else 'FAIL'}] {name}: {value}", file=out)
    report["targets"] = [{"target": n, "pass": bool(ok), "value": v} for n, ok, v in checks]
    targets = [Target(n, bool(ok), v) for n, ok, v in checks]
    if json_path:
        Path(json_path).parent.mkdir(parents=True, exist_ok=True)  # as the other suites do
        write_text(json_path, json.dumps(report, indent=2), "dpp bench --json")
        print(f"\nfigures written to {json_path}", file=out)
    return targets
