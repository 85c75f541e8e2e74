"""Compare D++M with D* Lite problem by problem over several samples of the ``unknown`` suite.

For each sample seed (the problem sets of ``dpp bench unknown --sample-seed N``; 2024 is
the suite's own) both planners run the same problems (R = 10 for D++M, window sensor
S = 10 for both, the suite's step limit).  Printed per map and over all runs: the mean
length ratios and the paired difference D++M - D* Lite with its standard error, so that
a difference can be told from the sample's noise.  ``--dppm`` passes options to
``DPlusPlusM`` (e.g. ``'{"budget": 4000000}'`` for a budget no search reaches).

    PYTHONPATH=src .venv/bin/python scripts/dppm_samples.py [--seeds 2024,1,2] \\
        [--dppm '{"budget": 8192}'] [--maps maze-32-32-2,den312d] [--workers N] [--rows FILE.jsonl]

``--tail 1.25`` also lists every problem on which D++M's length exceeds 1.25x D* Lite's,
with the ``--baseline`` variant's ratio to D* Lite beside it: with a baseline of no budget
(``'{"budget": 4000000, "carry": 1}'``) a problem the baseline brings within the ratio is
the budget's, one it does not is the route's (the choice D++M makes with or without it).
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from dplusplus.bench.common import GET_DATA, movingai_dir, movingai_missing
from dplusplus.bench.sweep import run_sweep, write_rows
from dplusplus.bench.unknown import BASELINE_SENSOR, MAPS, _grid, make_tasks
from dplusplus.cli import int_at_least, pos_float  # the CLI's parsers
from dplusplus.planners.dppm import DPlusPlusM
from dplusplus.planners.registry import make_planner
from dplusplus.sensing.sensors import WindowSensor
from dplusplus.simulation.navigate import navigate, prepare_run

SEEDS = "2024,1,2,3,4,5,6,7,8,9"
#: The second suite: the unknown suite's maps and 512x512 mazes with corridors 8 and 32
#: cells wide (the data has no 16) and the 512x512 game map of rings and corridors.
WIDE = (
    *MAPS,
    ("maze/maze512-8-0", "maze/maze512-8-0.map", "maze/maze512-8-0.map.scen"),
    ("maze/maze512-32-0", "maze/maze512-32-0.map", "maze/maze512-32-0.map.scen"),
    ("bg512/AR0602SR", "bg512/AR0602SR.map", "bg512/AR0602SR.map.scen"),
)
SUITES = {"unknown": MAPS, "wide": WIDE}


def run(
    map: str,  # noqa: A002 - the sweep task's JSON key
    start: list[int],
    goal: list[int],
    max_steps: int,
    optimal: float,
    planner: str,
    options: dict,
    seed: int,
    index: int,
    variant: str = "",
) -> dict:
    """One run; the sweep's task function (``seed``, ``index``, ``variant`` only label the row)."""
    algo = DPlusPlusM(10, **options) if planner == "dppm" else make_planner(planner)
    res = navigate(
        _grid(str(movingai_dir()), map),
        (start[0], start[1]),
        (goal[0], goal[1]),
        algo,
        WindowSensor(BASELINE_SENSOR),
        max_steps=max_steps,
        before_clock=prepare_run,
    )
    reached = res.status == "reached"
    return {
        "status": res.status,
        "ratio": res.length / optimal if reached else None,
        "cells": res.expanded_total,
        "first_move_s": res.first_move_s,
        "compute_s": float(sum(res.cycles.compute_s)),
        "worst_cycle_s": max(res.cycles.compute_s, default=0.0),
        "worst_cycle_cells": max(res.cycles.closed, default=0),
    }


def _options(text: str) -> dict:
    try:
        value = json.loads(text)
    except json.JSONDecodeError as exc:
        raise argparse.ArgumentTypeError(f"not JSON: {exc}") from None
    if not isinstance(value, dict):
        raise argparse.ArgumentTypeError("must be a JSON object of DPlusPlusM options")
    try:
        DPlusPlusM(10, **value)
    except (TypeError, ValueError) as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return value


def _seeds(text: str) -> list[int]:
    try:
        return [int(s) for s in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a comma-separated list of integers: {text!r}") from None


def _p90_se(x: np.ndarray, rng: np.random.Generator) -> tuple[float, float]:
    """The 90th percentile and its bootstrap standard error (1,000 resamples)."""
    boot = np.percentile(rng.choice(x, size=(1000, x.size)), 90, axis=1)
    return float(np.percentile(x, 90)), float(boot.std(ddof=1))


def _line(name: str, a: np.ndarray, b: np.ndarray) -> str:
    d = a - b
    se = d.std(ddof=1) / np.sqrt(d.size) if d.size > 1 else float("nan")
    rng = np.random.default_rng(0)
    (pa, sa), (pb, sb) = _p90_se(a, rng), _p90_se(b, rng)
    return (
        f"{name:28s} {d.size:5d} {a.mean():8.4f} {b.mean():8.4f} {d.mean():+9.4f} {se:7.4f}"
        f" {pa:6.3f}+-{sa:5.3f} {pb:6.3f}+-{sb:5.3f} {(a / b).max():7.3f}"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--seeds", type=_seeds, default=_seeds(SEEDS), help=f"sample seeds, comma-separated (default {SEEDS})"
    )
    ap.add_argument(
        "--dppm",
        type=_options,
        default={},
        metavar="JSON",
        help="DPlusPlusM options as a JSON object (default: its defaults)",
    )
    ap.add_argument(
        "--maps",
        metavar="NAMES",
        help="only these of the suite's maps, comma-separated (e.g. maze-32-32-2,den312d)",
    )
    ap.add_argument(
        "--baseline",
        type=_options,
        default=None,
        metavar="JSON",
        help="also run D++M with these options on the same problems (e.g. an older default)",
    )
    ap.add_argument(
        "--problems",
        type=int_at_least(1),
        default=None,
        help="problems per map and sample (default: the suite's 12)",
    )
    ap.add_argument(
        "--suite",
        choices=sorted(SUITES),
        default="unknown",
        help="the maps: the unknown suite's, or those plus wide-corridor mazes and ring maps (wide)",
    )
    ap.add_argument(
        "--workers", type=int_at_least(1), default=None, help="worker processes (default: all cores)"
    )
    ap.add_argument("--rows", metavar="FILE", help="also write every run's row (JSON lines or .csv)")
    ap.add_argument(
        "--tail",
        type=pos_float,
        default=None,
        metavar="RATIO",
        help="also list every problem where D++M's length exceeds RATIO x D* Lite's, with the "
        "baseline's ratio beside it (e.g. 1.25)",
    )
    args = ap.parse_args()
    root = movingai_dir()
    if root is None:
        ap.error(f"Moving AI data not found: {movingai_missing()}")
    maps: tuple[tuple[str, str, str], ...] = SUITES[args.suite]
    if args.maps:
        wanted = args.maps.split(",")
        maps = tuple(m for m in maps if m[0].split("/")[-1] in wanted)
        unknown = set(wanted) - {m[0].split("/")[-1] for m in maps}
        if unknown:
            ap.error(f"--maps: not maps of the suite: {', '.join(sorted(unknown))}")
    variants = [("dppm", "dppm", args.dppm)]
    if args.baseline is not None:
        variants.append(("baseline", "dppm", args.baseline))
    variants.append(("dstar-lite", "dstar-lite", {}))
    tasks = []
    for seed in args.seeds:
        for t in make_tasks(root, maps=maps, seed=seed, problems_per_map=args.problems):
            if t["planner"] != "dstar-lite":  # one task per problem and variant below
                continue
            problem = {k: t[k] for k in ("map", "start", "goal", "max_steps", "optimal", "index")}
            tasks += [
                {**problem, "planner": p, "options": o, "seed": seed, "variant": v} for v, p, o in variants
            ]
    if not tasks:
        ap.error(f"none of the suite's maps and scenarios found under {root} ({GET_DATA})")
    rows = run_sweep(run, tasks, workers=args.workers, desc="dppm samples")
    if args.rows:
        write_rows(rows, args.rows)
    k = len(variants)
    groups = [rows[i : i + k] for i in range(0, len(rows), k)]
    failed = sum(any(r.get("ratio") is None for r in g) for g in groups)
    groups = [g for g in groups if all(r.get("ratio") is not None for r in g)]
    print(f"samples {','.join(map(str, args.seeds))}; D++M {json.dumps(args.dppm)}", end="")
    print(f", baseline D++M {json.dumps(args.baseline)}" if args.baseline is not None else "")
    for i in range(k - 1):
        for j in range(i + 1, k):
            _report(groups, i, j, variants[i][0], variants[j][0])
    if args.tail is not None:
        _tail(groups, args.tail, args.baseline is not None)
    if failed:
        print(f"{failed} problems left out: a run of some variant did not reach the goal")
    for v, _, _ in variants:
        mine = [r for r in rows if r.get("variant") == v and r.get("first_move_s") is not None]
        if mine:
            first = np.array([r["first_move_s"] for r in mine]) * 1e3
            print(
                f"{v}: first move median {np.median(first):.3f} ms, compute mean "
                f"{np.mean([r['compute_s'] for r in mine]) * 1e3:.1f} ms, cells mean "
                f"{np.mean([r['cells'] for r in mine]):.0f}, worst cycle "
                f"{max(r['worst_cycle_s'] for r in mine) * 1e3:.2f} ms, "
                f"most cells in a cycle {max(r['worst_cycle_cells'] for r in mine)}"
            )


def _report(groups: list[list[dict]], i: int, j: int, a: str, b: str) -> None:
    """The table of variant ``i`` against ``j`` per map and over all, and the worst problems."""
    print(f"{a} against {b}")
    print(
        f"{'map':28s} {'runs':>5s} {a[:8]:>8s} {b[:8]:>8s} {'paired':>9s} {'SE':>7s}"
        f" {'p90 ' + a[:8]:>12s} {'p90 ' + b[:8]:>12s} {'max a/b':>7s}"
    )
    pairs: dict[str, list[tuple[float, float]]] = {}
    for g in groups:
        pairs.setdefault(g[i]["map"].split("/")[-1], []).append((g[i]["ratio"], g[j]["ratio"]))
    every = []
    for name, p in pairs.items():
        ratios = np.array(p)
        every.append(ratios)
        print(_line(name, ratios[:, 0], ratios[:, 1]))
    if every:
        ratios = np.concatenate(every)
        print(_line("all", ratios[:, 0], ratios[:, 1]))
    worst = sorted(
        (
            g[i]["ratio"] / g[j]["ratio"],
            g[i]["map"],
            g[i]["seed"],
            g[i]["index"],
            g[i]["ratio"],
            g[j]["ratio"],
        )
        for g in groups
    )[-3:]
    for q, m, seed, index, ra, rb in reversed(worst):
        print(f"  worst: {m} seed {seed} #{index}: {a} {ra:.3f}, {b} {rb:.3f} ({q:.2f}x)")


def _tail(groups: list[list[dict]], ratio: float, baseline: bool) -> None:
    """Every problem where D++M's length exceeds ``ratio`` x D* Lite's, worst first, with the
    baseline's ratio to D* Lite and whether it is within ``ratio`` (``within``) or not."""
    rows = sorted(
        (g for g in groups if g[0]["ratio"] / g[-1]["ratio"] > ratio),
        key=lambda g: -g[0]["ratio"] / g[-1]["ratio"],
    )
    print(f"tail: {len(rows)} of {len(groups)} problems above {ratio:g}x D* Lite's length")
    for g in rows:
        line = (
            f"  {g[0]['map']} seed {g[0]['seed']} #{g[0]['index']}: dppm {g[0]['ratio']:.3f}, "
            f"dstar-lite {g[-1]['ratio']:.3f} ({g[0]['ratio'] / g[-1]['ratio']:.2f}x)"
        )
        if baseline:
            q = g[1]["ratio"] / g[-1]["ratio"]
            line += f"; baseline {g[1]['ratio']:.3f} ({q:.2f}x, {'within' if q <= ratio else 'not within'})"
        print(line)


if __name__ == "__main__":
    main()
