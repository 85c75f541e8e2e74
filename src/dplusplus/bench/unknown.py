"""``dpp bench unknown``: navigation in unknown terrain on Moving AI problems.

The robot starts knowing only the map's size and senses a square window
(:class:`~dplusplus.sensing.sensors.WindowSensor`) each cycle.  Every planner
runs the same problems; each (problem, planner) run is one task of
:func:`~dplusplus.bench.sweep.run_sweep`, so the suite runs on all local cores
or on a dask cluster (``--workers``, ``--scheduler``).

Problems
    Per map, a fixed sample (seeded by :data:`SEED` and the map's name, so
    adding a map leaves the others' samples alone) of :data:`PROBLEMS_PER_MAP`
    problems drawn from the upper half of the map's ``.scen`` buckets (the
    longer problems; the short ones say little about navigation).  The
    ``.scen`` optimum (known map, 8-connected, no corner cutting) is the
    reference length.

Planners and sensing
    * D++ at R = 5, 10, 15, 20, 50 with a window sensor of the same
      half-width S = R (the paper's DETECTIVE RANGE is what the robot sees);
    * replanning A*, D* Lite, LSS-LRTA* and RTAA*, all with S =
      :data:`BASELINE_SENSOR` = 10, i.e. the like-for-like comparison is
      D++ at R = 10.  D++ at larger R also *sees* more, so part of its
      shorter trajectories comes from sensing, not from planning.

Lookahead matching
    A D++ cycle is one Dijkstra search over its window: it closes every
    reachable cell of the (2R+1)^2 window (fewer near walls and map edges;
    more when Step 8 widens the window).  LSS-LRTA* and RTAA* get the same
    budget per search: lookahead k = (2R+1)^2 for R = 10 (k = 441) and for
    R = 20 (k = 1681).  They search only when they reach the end of the
    path their last search gave them, so per *move* they do much less work
    than D++; the table's closed-cell and compute columns show it.

Limits
    ``max_steps`` = 20 x optimal length + 1000 decisions; a run that hits it
    ends with ``step_limit`` and counts as a failure.  Length ratios, total
    compute and closed cells are over the *reached* runs only; the cycle
    times are the median over all runs of each run's median and 99th
    percentile (per-cycle times are not kept in the rows).
"""

from __future__ import annotations

import functools
import zlib
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..outputs import save_figure
from ..planners.registry import make_planner
from ..sensing.sensors import WindowSensor
from ..simulation.navigate import navigate, prepare_run
from ..world.grid import Grid
from ..world.io import load_map
from ..world.movingai import ScenProblem, read_scen
from .common import movingai_dir, movingai_missing
from .report import BenchContext, Row, SuiteResult, markdown_table
from .sweep import Task, count_errors, run_sweep, write_rows

SUITE = "unknown"

#: (label, map file, scenario file), relative to the Moving AI folder: mazes,
#: rooms, random clutter, game maps (dao, bg512), a warehouse and a city.
MAPS = (
    ("mapf/maze-32-32-2", "mapf/maze-32-32-2.map", "mapf/maze-32-32-2-random-1.scen"),
    ("mapf/room-64-64-16", "mapf/room-64-64-16.map", "mapf/room-64-64-16-random-1.scen"),
    ("mapf/random-64-64-10", "mapf/random-64-64-10.map", "mapf/random-64-64-10-random-1.scen"),
    ("mapf/den312d", "mapf/den312d.map", "mapf/den312d-random-1.scen"),
    (
        "mapf/warehouse-10-20-10-2-1",
        "mapf/warehouse-10-20-10-2-1.map",
        "mapf/warehouse-10-20-10-2-1-random-1.scen",
    ),
    ("street/Berlin_1_256", "street/Berlin_1_256.map", "street/Berlin_1_256.map.scen"),
    ("dao/lak303d", "dao/lak303d.map", "dao/lak303d.map.scen"),
    ("bg512/AR0011SR", "bg512/AR0011SR.map", "bg512/AR0011SR.map.scen"),
)
QUICK_MAPS = MAPS[:2]  # 32x32 and 64x64

SEED = 2024
PROBLEMS_PER_MAP = 12
PROBLEMS_QUICK = 2

RANGES = (5, 10, 15, 20, 50)
BASELINE_SENSOR = 10
#: (2R+1)^2 for R = 10 and R = 20: the cells one D++ window search closes at most.
LOOKAHEADS = ((2 * 10 + 1) ** 2, (2 * 20 + 1) ** 2)
STEP_FACTOR = 20
STEP_EXTRA = 1000


def planner_configs(quick: bool = False) -> list[Task]:
    """The planner settings of a sweep, as task parameters."""

    def cfg(planner: str, r: int | None = None, k: int | None = None) -> Task:
        return {
            "planner": planner,
            "detective_range": r,
            "lookahead": k,
            "sensor": r if planner == "dpp" else BASELINE_SENSOR,
        }

    if quick:
        return [
            cfg("dpp", 10),
            cfg("dppm", 10),
            cfg("astar-replan"),
            cfg("dstar-lite"),
            cfg("lss-lrta", k=LOOKAHEADS[0]),
            cfg("rtaa", k=LOOKAHEADS[0]),
        ]
    return (
        [cfg("dpp", r) for r in RANGES]
        + [cfg("dppm", r) for r in (5, 10)]
        + [cfg("astar-replan"), cfg("dstar-lite")]
        + [cfg(p, k=k) for p in ("lss-lrta", "rtaa") for k in LOOKAHEADS]
    )


def label(row: Row) -> str:
    """Short name of a row's planner setting, e.g. ``dpp R=10`` or ``rtaa k=441``."""
    name: str = row["planner"]
    if row.get("detective_range") is not None:
        return f"{name} R={row['detective_range']}"
    if row.get("lookahead") is not None:
        return f"{name} k={row['lookahead']}"
    return name


def sample_problems(problems: list[ScenProblem], n: int, name: str, seed: int = SEED) -> list[ScenProblem]:
    """``n`` problems from the upper half of the buckets, seeded by ``seed`` and ``name``.

    Returns them in ``.scen`` order.  The map's name enters the seed through a
    CRC (stable across runs and machines, unlike ``hash``).
    """
    buckets = sorted({p.bucket for p in problems})
    upper = set(buckets[len(buckets) // 2 :])
    pool = [p for p in problems if p.bucket in upper and p.optimal > 0]
    rng = np.random.default_rng([seed, zlib.crc32(name.encode())])
    pick = rng.choice(len(pool), size=min(n, len(pool)), replace=False)
    return [pool[i] for i in sorted(pick.tolist())]


def make_tasks(
    root: Path,
    quick: bool = False,
    maps: Sequence[tuple[str, str, str]] | None = None,
    problems_per_map: int | None = None,
    seed: int = SEED,
) -> list[Task]:
    """One task per (sampled problem, planner setting); maps missing under ``root`` are left out.

    ``seed`` draws the problem sample (:func:`sample_problems`): the suite's own by
    default, another one for a held-out sample of the same maps and buckets.
    """
    maps = maps if maps is not None else (QUICK_MAPS if quick else MAPS)
    n = problems_per_map or (PROBLEMS_QUICK if quick else PROBLEMS_PER_MAP)
    configs = planner_configs(quick)
    tasks: list[Task] = []
    for name, map_file, scen_file in maps:
        if not ((root / map_file).is_file() and (root / scen_file).is_file()):
            continue
        for p in sample_problems(read_scen(root / scen_file), n, name, seed):
            problem = {
                "map": map_file,
                "scen": scen_file,
                "index": p.index,
                "bucket": p.bucket,
                "optimal": p.optimal,
                "start": list(p.start),
                "goal": list(p.goal),
                "max_steps": int(STEP_FACTOR * p.optimal) + STEP_EXTRA,
            }
            tasks += [{**problem, **c} for c in configs]
    return tasks


@functools.lru_cache(maxsize=8)
def _grid(root: str, map_file: str) -> Grid:
    # A worker runs many tasks on the same few maps: parse each map once.
    return load_map(Path(root) / map_file)


def navigate_task(
    map: str,  # noqa: A002 - the sweep task's JSON key
    start: list[int],
    goal: list[int],
    planner: str,
    sensor: int,
    max_steps: int,
    detective_range: int | None = None,
    lookahead: int | None = None,
    optimal: float | None = None,
    scen: str | None = None,
    index: int | None = None,
    bucket: int | None = None,
) -> Row:
    """One navigation run in unknown terrain: the sweep's task function.

    Parameters
    ----------
    map : str
        Map file relative to the Moving AI folder of the host that runs the
        task (:func:`~dplusplus.bench.common.movingai_dir`), so tasks are
        machine-independent.
    start, goal : [x, y]
    planner : str
        A :func:`~dplusplus.planners.registry.make_planner` name.
    sensor : int
        Half-width of the window sensor.
    max_steps : int
        Decision limit of the run.
    detective_range, lookahead : int, optional
        D++'s R; LSS-LRTA*'s and RTAA*'s lookahead.
    optimal : float, optional
        The ``.scen`` optimum; gives ``length_ratio``.
    scen, index, bucket : optional
        Where the problem comes from (kept in the row, not used here).

    Returns
    -------
    dict
        status, steps, length, length_ratio (reached runs only), expanded_total,
        first_move_s, compute_s (sum of cycle times), cycles, cycle_median_s,
        cycle_p99_s, cycle_max_s.
    """
    root = movingai_dir()
    if root is None:
        raise FileNotFoundError(f"Moving AI data not found on this host: {movingai_missing()}")
    kwargs: dict[str, Any] = {} if detective_range is None else {"detective_range": detective_range}
    algo = make_planner(planner, lookahead=lookahead, **kwargs)
    (sx, sy), (gx, gy) = start, goal
    res = navigate(
        _grid(str(root), map),
        (sx, sy),
        (gx, gy),
        algo,
        WindowSensor(sensor),
        max_steps=max_steps,
        before_clock=prepare_run,
    )
    c = np.asarray(res.cycles.compute_s)
    stats = res.cycle_stats
    reached = res.status == "reached"
    return {
        "status": res.status,
        "steps": res.steps,
        "length": res.length,
        "length_ratio": res.length / optimal if reached and optimal else None,
        "expanded_total": res.expanded_total,
        "first_move_s": res.first_move_s,
        "compute_s": float(c.sum()),
        "cycles": int(c.size),
        "cycle_median_s": stats["median"],
        "cycle_p99_s": stats["p99"],
        "cycle_max_s": stats["max"],
    }


# -- the report ---------------------------------------------------------------
def _median(values: Sequence[float | None]) -> float | None:
    v = [x for x in values if x is not None]
    return float(np.median(v)) if v else None


def _fmt(x: float | None, scale: float = 1.0, digits: int = 2) -> str:
    return "-" if x is None else f"{x * scale:.{digits}f}"


def summarise(rows: list[Row]) -> dict[str, Row]:
    """Per planner setting (in first-appearance order): the table's figures."""
    groups: dict[str, list[Row]] = {}
    for r in rows:
        groups.setdefault(label(r), []).append(r)
    out = {}
    for name, rs in groups.items():
        ok = [r for r in rs if r.get("status") == "reached"]
        ratios = [r["length_ratio"] for r in ok if r.get("length_ratio") is not None]
        out[name] = {
            "sensor": rs[0].get("sensor"),
            "runs": len(rs),
            "reached": len(ok),
            "errors": count_errors(rs),
            "success": len(ok) / len(rs),
            "ratio_median": _median(ratios),
            "ratio_mean": float(np.mean(ratios)) if ratios else None,
            "first_move_median_s": _median([r.get("first_move_s") for r in rs]),
            "compute_median_s": _median([r["compute_s"] for r in ok]),
            "compute_mean_s": float(np.mean([r["compute_s"] for r in ok])) if ok else None,
            "closed_median": _median([r["expanded_total"] for r in ok]),
            "cycle_median_s": _median([r.get("cycle_median_s") for r in rs]),
            "cycle_p99_s": _median([r.get("cycle_p99_s") for r in rs]),
            "cycle_max_s": max(
                (r["cycle_max_s"] for r in rs if r.get("cycle_max_s") is not None), default=None
            ),
        }
    return out


def _table(summary: dict[str, Row]) -> str:
    headers = [
        "planner",
        "sensor S",
        "reached",
        "length/opt median",
        "length/opt mean",
        "first move ms (median)",
        "total compute ms (median)",
        "total compute ms (mean)",
        "cells closed (median)",
        "cycle median us",
        "cycle p99 us",
        "worst cycle ms",
    ]
    body = []
    for name, s in summary.items():
        body.append(
            [
                name,
                s["sensor"],
                f"{s['reached']}/{s['runs']} ({s['success']:.0%})",
                _fmt(s["ratio_median"], digits=3),
                _fmt(s["ratio_mean"], digits=3),
                _fmt(s["first_move_median_s"], 1e3, 3),
                _fmt(s["compute_median_s"], 1e3, 1),
                _fmt(s["compute_mean_s"], 1e3, 1),
                _fmt(s["closed_median"], digits=0),
                _fmt(s["cycle_median_s"], 1e6, 1),
                _fmt(s["cycle_p99_s"], 1e6, 1),
                _fmt(s["cycle_max_s"], 1e3, 2),
            ]
        )
    return markdown_table(headers, body)


def _per_map_table(rows: list[Row], names: list[str]) -> str:
    """Median length/optimal per map (columns: planner settings), reached runs."""
    maps = list(dict.fromkeys(r["map"] for r in rows))
    body = []
    for m in maps:
        cells = []
        for name in names:
            rs = [r for r in rows if r["map"] == m and label(r) == name]
            ok = [
                r["length_ratio"]
                for r in rs
                if r.get("status") == "reached" and r.get("length_ratio") is not None
            ]
            med = _median(ok)
            cells.append(f"{_fmt(med, digits=2)}" + ("" if len(ok) == len(rs) else f" ({len(ok)}/{len(rs)})"))
        body.append([Path(m).with_suffix("").as_posix(), *cells])
    return markdown_table(["map", *names], body)


def _paired(rows: list[Row], a: str, b: str) -> dict[str, int] | None:
    """``a`` against ``b`` on the problems both reached: shorter / compute wins."""

    def key(r: Row) -> tuple[str, int]:
        return r["map"], r["index"]

    ra = {key(r): r for r in rows if label(r) == a and r.get("status") == "reached"}
    rb = {key(r): r for r in rows if label(r) == b and r.get("status") == "reached"}
    both = sorted(set(ra) & set(rb))
    if not both:
        return None
    shorter = sum(ra[k]["length"] < rb[k]["length"] - 1e-9 for k in both)
    longer = sum(ra[k]["length"] > rb[k]["length"] + 1e-9 for k in both)
    cheaper = sum(ra[k]["compute_s"] < rb[k]["compute_s"] for k in both)
    return {"problems": len(both), "shorter": shorter, "longer": longer, "less_compute": cheaper}


def _notes(summary: dict[str, Row], rows: list[Row]) -> list[str]:
    """Plain statements of where D++ (R = 10, the like-for-like setting) stands."""
    ref = "dpp R=10"
    if ref not in summary:
        return []
    ranges = [n.split("R=")[1] for n in summary if n.startswith("dpp R=")]
    notes = [
        (
            f"Like-for-like comparison: {ref} and every baseline see a window of "
            f"half-width {BASELINE_SENSOR}; D++ at R = {', '.join(ranges)} uses S = R."
        )
    ]
    d = summary[ref]
    for other in [n for n in summary if not n.startswith("dpp R=")]:
        o = summary[other]
        pair = _paired(rows, ref, other)
        if o["ratio_median"] is None or d["ratio_median"] is None or pair is None:
            continue
        notes.append(
            f"{ref} vs {other}: median length/optimal {d['ratio_median']:.3f} vs {o['ratio_median']:.3f}, "
            f"total compute median {d['compute_median_s'] * 1e3:.1f} ms vs {o['compute_median_s'] * 1e3:.1f} ms "
            f"(mean {d['compute_mean_s'] * 1e3:.1f} ms vs {o['compute_mean_s'] * 1e3:.1f} ms), "
            f"success {d['success']:.0%} vs {o['success']:.0%}; on the {pair['problems']} problems both "
            f"reached D++ was shorter on {pair['shorter']}, longer on {pair['longer']}, "
            f"and used less compute on {pair['less_compute']}."
        )
    for name in summary:
        bad = [r for r in rows if label(r) == name and r.get("status") != "reached"]
        if bad:
            where = ", ".join(
                f"{Path(r['map']).stem} #{r['index']}: {r.get('status') or r.get('error')}" for r in bad[:6]
            )
            notes.append(
                f"{name} failed {len(bad)} of {summary[name]['runs']} runs ({where}"
                f"{', ...' if len(bad) > 6 else ''})."
            )
    notes.append(
        "Total compute is the sum of the planner's measured cycle times on this machine "
        "(the simulator's sensing and bookkeeping are not included); cells closed is the "
        "machine-independent measure of the same work."
    )
    notes.append("No targets: this suite locates D++ among the baselines, it does not pass or fail.")
    return notes


def _plots(ctx: BenchContext, rows: list[Row], names: list[str]) -> list[Path]:
    import matplotlib as mpl

    mpl.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(ctx.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ok = [r for r in rows if r.get("status") == "reached"]
    panels = (
        (
            "unknown-length-ratio.png",
            "length_ratio",
            1.0,
            "trajectory length / optimal length (reached runs)",
        ),
        ("unknown-compute.png", "compute_s", 1e3, "total planner compute per run (ms, reached runs)"),
    )
    paths = []
    for fname, key, scale, ylabel in panels:
        data = [[r[key] * scale for r in ok if label(r) == n and r.get(key) is not None] for n in names]
        keep = [(n, d) for n, d in zip(names, data) if d]
        if not keep:
            continue
        fig, ax = plt.subplots(figsize=(max(6.0, 0.75 * len(keep) + 2), 4.5))
        ax.boxplot([d for _, d in keep], whis=(5, 95), showmeans=True)
        ax.set_xticks(range(1, len(keep) + 1), [n for n, _ in keep], rotation=35, ha="right")
        ax.set_yscale("log")  # ratios span 1 to >10, compute spans orders of magnitude
        ax.set_ylabel(ylabel)
        ax.set_title(
            f"Unknown terrain, {len({(r['map'], r['index']) for r in rows})} Moving AI problems"
            f" (whiskers 5-95 %, triangles: means)",
            fontsize=9,
        )
        ax.grid(axis="y", which="both", alpha=0.3)
        fig.tight_layout()
        paths.append(out / fname)
        save_figure(fig, paths[-1], "dpp bench", dpi=110)
        plt.close(fig)
    return paths


def run(ctx: BenchContext) -> SuiteResult:
    """The suite: sample the problems, sweep every planner over them, summarise."""
    root = movingai_dir()
    if root is None:
        print(f"{SUITE}: skipped: data not found (the Moving AI folder: {movingai_missing()})", file=ctx.out)
        return SuiteResult(SUITE, [], "skipped: data not found")
    seed = SEED if ctx.sample_seed is None else ctx.sample_seed
    tasks = make_tasks(root, ctx.quick, seed=seed)
    rows = run_sweep(
        navigate_task, tasks, workers=ctx.workers, scheduler=ctx.scheduler, progress=ctx.progress, desc=SUITE
    )
    out = Path(ctx.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    jsonl = write_rows(rows, out / f"{SUITE}.jsonl")
    summary = summarise(rows)
    names = list(summary)
    n_problems = len({(r["map"], r["index"]) for r in rows})
    n_maps = len({r["map"] for r in rows})
    table = "\n".join(
        [
            (
                f"{n_problems} Moving AI problems on {n_maps} maps (upper half of the buckets, seed {seed}), "
                f"unknown terrain, window sensor; max steps {STEP_FACTOR} x optimal + {STEP_EXTRA}. "
                f"Lengths, compute and cells closed over reached runs; cycle figures are medians over "
                f"runs of each run's median / p99."
            ),
            "",
            _table(summary),
            "",
            "Median length/optimal per map (reached/runs where not all reached):",
            "",
            _per_map_table(rows, names),
        ]
    )
    notes = _notes(summary, rows)
    if notes:
        table += "\n\nNotes:\n\n" + "\n".join(f"- {n}" for n in notes)
    extra = {
        "summary": summary,
        "notes": notes,
        "rows_file": str(jsonl),
        "errors": count_errors(rows),
        "seed": seed,
        "problems_per_map": PROBLEMS_QUICK if ctx.quick else PROBLEMS_PER_MAP,
        "lookaheads": list(LOOKAHEADS),
        "baseline_sensor": BASELINE_SENSOR,
        "maps": sorted({r["map"] for r in rows}),
    }
    return SuiteResult(SUITE, rows, table, [], _plots(ctx, rows, names), extra)
