"""``dpp bench growth``: first-move latency and total planning time against map size.

The paper's Fig. 11 question: how long before the robot makes its first move,
and how does that grow with the environment?  Square maps of side 100, 256,
512, 1024, 2048 and 4096 (``--quick``: 100 and 256), empty and with 20%
random obstacles (``common.random_grid(size, 0.2, seed=0)``), start in the
lower-left corner ``(0, size - 1)``, goal in the upper-right one
``(size - 1, 0)`` (both free: ``random_grid`` clears the corners).

* ``dijkstra`` and ``astar``: known map (``navigate(..., known_map=True)``),
  so their first move includes the whole search;
* ``dstar-lite``, ``lss-lrta`` (lookahead ``LSS_LOOKAHEAD`` = 100
  expansions per search), ``dpp`` and ``dppm`` (D++M; both detective range
  10): unknown terrain, ``WindowSensor(10)``.

Per run: ``first_move_s`` (navigate's: from the planner's ``reset`` to the end of
the first decision, so it includes the reset and the first sensor reading, but
not making the map-sized knowledge, nor the preparation that the suite has
navigate run after it, just before the clock starts: ``before_clock=prepare_run``), ``first_decision_s`` (the planner's
compute for that first decision alone), ``setup_s`` (their difference) and
``total_planning_s`` (the sum of every cycle's compute).  Runs stop at
``max_steps = MAX_STEPS_FACTOR * size`` moves; a stopped run reports its
first move and the planning time up to that move (status ``step_limit``).
Every (planner, map) is run 7 times (``DEFAULT_REPEATS``; 3 with ``--quick``) and the
median is reported.

Cache control (Table 3): navigate makes the map-sized knowledge (5 bytes a
cell, 80 MB on 4096x4096) just before the planner's ``reset``.  That write
evicts the planners' code from the CPU caches on a big map only, so the suite
has navigate prepare the run after it (``prepare_run``, untimed): its planner's
tiny warm-up problems again (``warm_up_for``), then a tiny run's first cycle
through the simulator (``rehearse``:
the simulator's own code, the sensor reading, reset and decide called as the
run calls them), and times the first move with warm code whatever the map
size.  To show what the warm-up does, D++'s first move is also made by hand on
the smallest and the largest map (``first_move_by_hand``: navigate's set-up
writes - the world's copies, the knowledge - then ``reset``, one
``WindowSensor`` reading, ``decide``, timed as navigate times them),
``CONTROL_REPEATS`` times each, three ways: with the warm-up and the
rehearsal, as navigate makes it; without them (as navigate made it before
c43e24d: a cold start on a big map only); and cold on both sizes (the
largest map's knowledge size of other memory written between the knowledge
and the ``reset``, no warm-up).
The hand-made move leaves out the rest of navigate's bookkeeping, so its
times are close to navigate's own, not equal to them.
The flatness targets are judged on navigate's own runs, and on the cold pair:
equal caches, both cold.
"""

from __future__ import annotations

import gc
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TypedDict

import numpy as np
from numpy.typing import NDArray
from tqdm import tqdm

from ..outputs import save_figure
from ..planners.dpp import DPlusPlus
from ..planners.registry import make_planner, needs_known_map
from ..planners.warmup import warm_up
from ..sensing.knowledge import Knowledge
from ..sensing.sensors import WindowSensor
from ..simulation.navigate import navigate, prepare, prepare_run
from ..world.grid import Grid
from ..world.objects import DynamicWorld
from .common import random_grid
from .report import BenchContext, Row, SuiteResult, Target, fmt_ms, markdown_table

#: (density, size, planner): the runs :func:`medians` groups
Key = tuple[float, int, str]

SUITE = "growth"
SIZES = (100, 256, 512, 1024, 2048, 4096)
SIZES_QUICK = (100, 256)
DENSITIES = (0.0, 0.2)
SEED = 0
SENSOR_RANGE = 10
DETECTIVE_RANGE = 10
LSS_LOOKAHEAD = 100
MAX_STEPS_FACTOR = 4
#: runs per (planner, map) by size; sizes not listed: DEFAULT_REPEATS, or QUICK_REPEATS with
#: --quick (the median is reported)
REPEATS: dict[int, int] = {}
#: 7, not 3: with medians of 3, the ratio of D++'s first move on the largest map to
#: its first move on the smallest swung widely from one run of the suite to the next
DEFAULT_REPEATS = 7
QUICK_REPEATS = 3
#: a planner whose run on one size took longer than this (wall) skips the larger sizes
RUN_BUDGET_S = 120.0
FLAT_RATIO = 2.0
CONTROL_REPEATS = 7
#: A* and Dijkstra must grow more than this from the smallest map to the largest, or more than
#: half the maps' cell ratio where that is less (--quick: 100 to 256 is 6.6x the cells).
GROW_RATIO = 10.0
#: D++M's first move (navigate's first_move_s) on the largest map: at most this
DPPM_FIRST_MOVE_S = 1e-4
#: display names in the targets
DISPLAY = {"dpp": "D++", "dppm": "D++M"}


class PlannerOptions(TypedDict, total=False):
    """The keyword arguments of ``make_planner`` a growth run sets."""

    detective_range: int
    lookahead: int


#: (planner name, make_planner keyword arguments)
PLANNERS: tuple[tuple[str, PlannerOptions], ...] = (
    ("dijkstra", {}),
    ("astar", {}),
    ("dstar-lite", {}),
    ("lss-lrta", {"lookahead": LSS_LOOKAHEAD}),
    ("dpp", {"detective_range": DETECTIVE_RANGE}),
    ("dppm", {"detective_range": DETECTIVE_RANGE}),
)


def repeats_for(size: int, quick: bool) -> int:
    """Runs per (planner, map) of side ``size``."""
    return REPEATS.get(size, QUICK_REPEATS if quick else DEFAULT_REPEATS)


def make_map(size: int, density: float) -> Grid:
    """The square test map of side ``size``: empty for density 0, else the suite's seeded random obstacles."""
    if density == 0:
        return Grid.empty(size, size, name=f"empty{size}")
    return random_grid(size, density, SEED)


def corners(grid: Grid) -> tuple[tuple[int, int], tuple[int, int]]:
    """Lower-left start, upper-right goal; both checked free."""
    start, goal = (0, grid.height - 1), (grid.width - 1, 0)
    grid.check_cell(start, "start")
    grid.check_cell(goal, "goal")
    return start, goal


def one_run(grid: Grid, name: str, kwargs: PlannerOptions, max_steps: int) -> Row:
    """Navigate corner to corner with one planner and record its first-move and planning figures.

    Parameters
    ----------
    grid : Grid
        The map; the start is the lower-left corner, the goal the upper-right one.
    name : str
        The planner's registered name (known-map planners get the whole map).
    kwargs : PlannerOptions
        The planner's options.
    max_steps : int
        The decisions after which the run stops.

    Returns
    -------
    Row
        Status, moves, decisions, ``first_move_s``, ``first_decision_s`` and the setup
        between them, total and per-decision planning time, the longest cycle, expanded
        cells and wall time.
    """
    start, goal = corners(grid)
    planner = make_planner(name, **kwargs)
    known = needs_known_map(name)
    t0 = time.perf_counter()
    r = navigate(
        grid,
        start,
        goal,
        planner,
        WindowSensor(SENSOR_RANGE),
        max_steps=max_steps,
        known_map=known,
        before_clock=prepare_run,
    )
    wall = time.perf_counter() - t0
    c = np.asarray(r.cycles.compute_s)
    first_decision = float(c[0]) if c.size else None
    out = {
        "known_map": known,
        "status": r.status,
        "reached": r.status == "reached",
        "stopped_at_max_steps": r.status == "step_limit",
        "moves": r.steps,
        "decisions": int(c.size),
        "path_length": r.length,
        "first_move_s": r.first_move_s,
        "first_decision_s": first_decision,
        "setup_s": None
        if r.first_move_s is None or first_decision is None
        else r.first_move_s - first_decision,
        "total_planning_s": float(c.sum()),
        "planning_per_decision_s": float(c.mean()) if c.size else None,
        "max_cycle_s": float(c.max()) if c.size else None,
        "expanded_total": int(r.expanded_total),
        "wall_s": wall,
    }
    del r
    return out


def first_move_by_hand(
    grid: Grid, scratch: NDArray[np.uint8] | None, rewarm: bool = False
) -> tuple[float, float]:
    """D++'s first move made as navigate makes it, with ``scratch`` (if given)
    written between the knowledge and the planner's reset, then (if
    ``rewarm``) the warm-up and the rehearsal run again as navigate runs them.

    Returns ``(first_move_s, first_decision_s)`` as navigate counts them: from
    the reset to the end of the first decision, and that decision's compute
    alone.  Writing as much memory as the largest map's knowledge leaves the
    caches in the same state whatever ``grid``'s size (see the module docstring).
    """
    start, goal = corners(grid)
    planner = DPlusPlus(DETECTIVE_RANGE)  # made before the knowledge, as navigate's are
    sensor = WindowSensor(SENSOR_RANGE)
    world = DynamicWorld(grid)  # navigate's set-up writes: the world's copies, then the knowledge
    knowledge = Knowledge(grid.width, grid.height)
    if scratch is not None:
        scratch.fill(1)
    if rewarm:
        prepare(planner, sensor)
    t_start = time.perf_counter()
    planner.reset(grid.width, grid.height, start, goal)
    changed = sensor.observe(world.grid, knowledge, start[0], start[1])
    t0 = time.perf_counter()
    planner.decide(knowledge.state, start, changed)
    t1 = time.perf_counter()
    return t1 - t_start, t1 - t0


#: Table 3's ways of making the first move: (name, sweep the memory, run the warm-up and
#: the rehearsal again)
CONTROL_WAYS = (("as navigate", False, True), ("no warm-up", False, False), ("cold", True, False))


def cache_control(sizes: Sequence[int], bar: tqdm) -> list[Row]:
    """Table 3's medians: D++'s first move and first decision on the smallest
    and largest maps, in each of the ``CONTROL_WAYS``."""
    small, big = sizes[0], sizes[-1]
    one = Knowledge(1, 1)
    sweep_bytes = big * big * (one.state.itemsize + one.last_seen.itemsize)  # its knowledge's size
    scratch = np.ones(sweep_bytes, dtype=np.uint8)
    out = []
    for d in DENSITIES:
        for size in (small, big):
            grid = make_map(size, d)
            for way, swept, rewarm in CONTROL_WAYS:
                moves, times = [], []
                for _ in range(CONTROL_REPEATS):
                    move, decision = first_move_by_hand(grid, scratch if swept else None, rewarm)
                    moves.append(move)
                    times.append(decision)
                    bar.update()
                out.append(
                    {
                        "density": d,
                        "size": size,
                        "way": way,
                        "sweep_bytes": sweep_bytes if swept else 0,
                        "rewarm": rewarm,
                        "first_decision_s": float(np.median(times)),
                        "first_move_s": float(np.median(moves)),
                        "runs_s": [float(t) for t in times],
                        "first_move_runs_s": [float(t) for t in moves],
                    }
                )
            del grid
    return out


def _warm_planners() -> None:
    """One short run of each planner on a small map: nothing first-call lands in a timing."""
    warm_up()
    g = random_grid(32, 0.2, 1)
    for name, kw in PLANNERS:
        one_run(g, name, kw, 200)


def run(ctx: BenchContext) -> SuiteResult:
    """Run every planner on every size and density, repeated, and time D++'s first move by hand under
    controlled caches.

    A planner over the time budget at one size is skipped at the larger sizes of that density.

    Parameters
    ----------
    ctx : BenchContext
        ``--quick``, the output folder, workers and progress bars.

    Returns
    -------
    SuiteResult
        The rows, the Markdown table, the targets and the plots.
    """
    sizes = SIZES_QUICK if ctx.quick else SIZES
    _warm_planners()
    rows: list[Row] = []
    skipped: list[Row] = []
    jobs = [(d, s, name, kw) for d in DENSITIES for s in sizes for name, kw in PLANNERS]
    disable = ctx.tqdm_disable
    bar = tqdm(
        total=sum(repeats_for(s, ctx.quick) for _, s, _, _ in jobs),
        desc="growth runs",
        unit="run",
        file=sys.stderr,
        disable=disable,
        leave=False,
    )
    over_budget: set[tuple[float, str]] = set()
    grids: dict[tuple[float, int], Grid] = {}
    for density, size, name, kw in jobs:
        key = (density, size)
        if key not in grids:
            grids.clear()
            if size >= 1024:
                gc.collect()  # free the last big map and run before the next
            grids[key] = make_map(size, density)
        grid = grids[key]
        reps = repeats_for(size, ctx.quick)
        if (density, name) in over_budget:
            skipped.append(
                {
                    "planner": name,
                    "size": size,
                    "density": density,
                    "reason": f"a smaller size took > {RUN_BUDGET_S:g} s",
                }
            )
            bar.update(reps)
            continue
        start, goal = corners(grid)
        max_steps = MAX_STEPS_FACTOR * size
        for rep in range(reps):
            bar.set_postfix_str(f"{name} {size} d={density:g}")
            res = one_run(grid, name, kw, max_steps)
            rows.append(
                {
                    "suite": SUITE,
                    "map": "empty" if density == 0 else f"random{int(density * 100)}",
                    "size": size,
                    "width": size,
                    "height": size,
                    "density": density,
                    "seed": None if density == 0 else SEED,
                    "planner": name,
                    "detective_range": kw.get("detective_range"),
                    "lookahead": kw.get("lookahead"),
                    "sensor": "window",
                    "sensor_range": SENSOR_RANGE,
                    "repeat": rep,
                    "start_x": start[0],
                    "start_y": start[1],
                    "goal_x": goal[0],
                    "goal_y": goal[1],
                    "max_steps": max_steps,
                    "quick": bool(ctx.quick),
                    **res,
                }
            )
            bar.update()
            if res["wall_s"] > RUN_BUDGET_S:
                over_budget.add((density, name))
                bar.update(reps - rep - 1)
                break
    bar.close()
    grids.clear()
    gc.collect()
    bar = tqdm(
        total=len(DENSITIES) * 2 * len(CONTROL_WAYS) * CONTROL_REPEATS,
        desc="growth cache control",
        unit="run",
        file=sys.stderr,
        disable=disable,
        leave=False,
    )
    control = cache_control(sizes, bar)
    bar.close()

    med = medians(rows)
    targets = make_targets(med, sizes) + control_targets(control, sizes)
    table = make_table(med, sizes, skipped, ctx.quick) + "\n\n" + control_table(control, sizes)
    plots = _plots(ctx, med, sizes)
    extra = {
        "medians": [dict(zip(("density", "size", "planner"), k), **v) for k, v in med.items()],
        "skipped": skipped,
        "sizes": list(sizes),
        "lss_lookahead": LSS_LOOKAHEAD,
        "detective_range": DETECTIVE_RANGE,
        "sensor_range": SENSOR_RANGE,
        "max_steps_factor": MAX_STEPS_FACTOR,
        "repeats": {s: repeats_for(s, ctx.quick) for s in sizes},
        "cache_control": control,
        "control_repeats": CONTROL_REPEATS,
    }
    return SuiteResult(SUITE, rows, table, targets, plots, extra)


def _median_of(rs: list[Row], field: str) -> float | None:
    """Median of ``field`` over the runs ``rs`` that have it; None if none has."""
    v = [r[field] for r in rs if r[field] is not None]
    return float(np.median(v)) if v else None


def medians(rows: list[Row]) -> dict[Key, Row]:
    """{(density, size, planner): medians over the repeats, plus the first run's status}."""
    groups: dict[Key, list[Row]] = {}
    for r in rows:
        groups.setdefault((r["density"], r["size"], r["planner"]), []).append(r)
    out = {}
    for k, rs in groups.items():
        out[k] = {
            "runs": len(rs),
            "first_move_s": _median_of(rs, "first_move_s"),
            "first_decision_s": _median_of(rs, "first_decision_s"),
            "setup_s": _median_of(rs, "setup_s"),
            "total_planning_s": _median_of(rs, "total_planning_s"),
            "moves": rs[0]["moves"],
            "status": rs[0]["status"],
            "expanded_total": rs[0]["expanded_total"],
            "wall_s": _median_of(rs, "wall_s"),
        }
    return out


def make_targets(med: dict[Key, Row], sizes: Sequence[int]) -> list[Target]:
    """The growth targets: D++'s and D++M's first move on the largest map within ``FLAT_RATIO`` of the
    smallest.

    Parameters
    ----------
    med : dict
        The median row per (density, size, planner).
    sizes : sequence of int
        The sizes run, smallest first.
    """
    small, big = sizes[0], sizes[-1]
    targets = []

    def ratio(d: float, planner: str, field: str) -> tuple[float | None, Row | None, Row | None]:
        a, b = med.get((d, small, planner)), med.get((d, big, planner))
        if not a or not b or not a[field] or b[field] is None:
            return None, a, b
        return b[field] / a[field], a, b

    for d in DENSITIES:
        label = "empty" if d == 0 else f"{int(d * 100)}% random"
        for planner in ("dpp", "dppm"):
            for field, what in (
                ("first_decision_s", "first decision (planner compute)"),
                ("first_move_s", "first_move_s (incl. reset + first sensor reading)"),
            ):
                q, a, b = ratio(d, planner, field)
                if q is not None and a is not None and b is not None:
                    targets.append(
                        Target(
                            f"{DISPLAY[planner]} {what} {big}x{big} within {FLAT_RATIO:g}x of "
                            f"{small}x{small}, {label}",
                            q <= FLAT_RATIO,
                            f"{q:.2f}x",
                            f"{a[field] * 1e3:.3f} -> {b[field] * 1e3:.3f} ms",
                        )
                    )
        b = med.get((d, big, "dppm"))
        if b and b["first_move_s"] is not None:
            targets.append(
                Target(
                    f"D++M first_move_s {big}x{big} <= {DPPM_FIRST_MOVE_S * 1e3:g} ms, {label}",
                    b["first_move_s"] <= DPPM_FIRST_MOVE_S,
                    f"{b['first_move_s'] * 1e3:.3f} ms",
                    f"first decision {b['first_decision_s'] * 1e3:.3f} ms",
                )
            )
        grow = min(GROW_RATIO, (big / small) ** 2 / 2)
        for planner in ("astar", "dijkstra"):
            q, a, b = ratio(d, planner, "first_move_s")
            if q is not None and a is not None and b is not None:
                targets.append(
                    Target(
                        f"{planner} first move {big}x{big} > {grow:.3g}x its {small}x{small}, {label}",
                        q > grow,
                        f"{q:.0f}x",
                        f"{a['first_move_s'] * 1e3:.3f} -> {b['first_move_s'] * 1e3:.1f} ms",
                    )
                )
    return targets


def _control(control: list[Row], d: float, size: int, way: str) -> Row | None:
    return next((c for c in control if c["density"] == d and c["size"] == size and c["way"] == way), None)


def control_targets(control: list[Row], sizes: Sequence[int]) -> list[Target]:
    """The same flat-growth targets for D++'s first move made by hand with equally cold caches on both sizes."""
    small, big = sizes[0], sizes[-1]
    targets = []
    for d in DENSITIES:
        a, b = _control(control, d, small, "cold"), _control(control, d, big, "cold")
        if a is None or b is None:
            continue
        label = "empty" if d == 0 else f"{int(d * 100)}% random"
        for field, what in (("first_decision_s", "first decision"), ("first_move_s", "first_move_s")):
            q = b[field] / a[field]
            targets.append(
                Target(
                    f"D++ {what} {big}x{big} within {FLAT_RATIO:g}x of {small}x{small} with equal "
                    f"caches (both after sweeping {a['sweep_bytes'] / 2**20:.3g} MiB), {label}",
                    q <= FLAT_RATIO,
                    f"{q:.2f}x",
                    f"{a[field] * 1e3:.3f} -> {b[field] * 1e3:.3f} ms",
                )
            )
    return targets


def control_table(control: list[Row], sizes: Sequence[int]) -> str:
    """Table 3 in Markdown: D++'s first move on the smallest and largest maps, each way of warming the caches."""
    small, big = sizes[0], sizes[-1]
    sweep = max((c["sweep_bytes"] for c in control), default=0)
    head = ["map"] + [f"{size}, {way}" for size in (small, big) for way, _, _ in CONTROL_WAYS]
    body = []
    for d in DENSITIES:
        cells = []
        for size in (small, big):
            for way, _, _ in CONTROL_WAYS:
                c = _control(control, d, size, way)
                cells.append(f"{fmt_ms(c['first_move_s'])} ({fmt_ms(c['first_decision_s'])})" if c else "-")
        body.append(["empty" if d == 0 else f"{int(d * 100)}%", *cells])
    note = (
        f"Table 3: D++ (R = {DETECTIVE_RANGE}) first move, ms, as navigate counts first_move_s "
        f"(in brackets: the first decision's compute alone), median of {CONTROL_REPEATS}. "
        "'as navigate': the knowledge is made, then the warm-up runs again and a tiny "
        "run's first cycle is rehearsed (prepare), as the suite's navigate runs do; 'no warm-up': the knowledge "
        "only (the map's own knowledge is the only big write: a cold start on the big "
        "map alone); 'cold': "
        f"{sweep / 2**20:.3g} MiB (the {big}x{big} knowledge's size) of other memory written "
        "between the knowledge and the planner's reset, no warm-up, so both sizes start "
        "with the same cold caches."
    )
    return markdown_table(head, body) + "\n\n* " + note


def make_table(med: dict[Key, Row], sizes: Sequence[int], skipped: list[Row], quick: bool) -> str:
    """Tables 1 and 2 in Markdown: first-move latency, and total planning time over moves, per planner, map
    and size.

    Parameters
    ----------
    med : dict
        The median row per (density, size, planner); a missing key is shown as skipped.
    sizes : sequence of int
        The sizes run.
    skipped : list of Row
        The runs left out over the budget, named in a note.
    quick : bool
        Whether the repeats are the ``--quick`` ones (the note gives their counts).
    """
    head = ["planner", "map"] + [f"{s}" for s in sizes]
    t1, t2 = [], []
    for name, _ in PLANNERS:
        for d in DENSITIES:
            label = "empty" if d == 0 else f"{int(d * 100)}%"
            c1, c2 = [], []
            for s in sizes:
                v = med.get((d, s, name))
                if v is None:
                    c1.append("skipped")
                    c2.append("skipped")
                    continue
                c1.append(f"{fmt_ms(v['first_move_s'])} ({fmt_ms(v['first_decision_s'])})")
                flag = (
                    ""
                    if v["status"] == "reached"
                    else (f" {v['status']}" if v["status"] != "step_limit" else " stopped")
                )
                c2.append(f"{v['total_planning_s']:.3g} s / {v['moves']}{flag}")
            t1.append([name, label, *c1])
            t2.append([name, label, *c2])
    notes = [
        (
            "Table 1: first-move latency, ms: navigate's first_move_s (in brackets: the planner's "
            "compute for the first decision alone; the rest is setup: the planner's reset and the "
            "first sensor reading, after the map-sized knowledge is made). Median over the repeats "
            f"({', '.join(f'{s}: {repeats_for(s, quick)}' for s in sizes)})."
        ),
        (
            "Table 2: total planning time (sum of cycle compute) / moves; 'stopped': the run hit "
            f"max_steps = {MAX_STEPS_FACTOR} x size and the time is the time to that move."
        ),
        (
            f"dijkstra, astar: known map (first move = whole search); dstar-lite, lss-lrta "
            f"(lookahead {LSS_LOOKAHEAD}), dpp and dppm (R = {DETECTIVE_RANGE}): unknown terrain, "
            f"WindowSensor({SENSOR_RANGE}). Start (0, size-1), goal (size-1, 0); 20% maps: "
            f"bench.common.random_grid(size, 0.2, seed={SEED})."
        ),
    ]
    if skipped:
        notes.append(
            "Skipped: "
            + "; ".join(f"{s['planner']} {s['size']} d={s['density']:g} ({s['reason']})" for s in skipped)
        )
    if quick:
        notes.append("--quick: sizes 100 and 256 only.")
    return (
        markdown_table(head, t1)
        + "\n\n"
        + markdown_table(head, t2)
        + "\n\n"
        + "\n".join(f"* {n}" for n in notes)
    )


def _plots(ctx: BenchContext, med: dict[Key, Row], sizes: Sequence[int]) -> list[Path]:
    import matplotlib as mpl

    mpl.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(ctx.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for field, fname, ylabel, second in (
        ("first_move_s", "growth-first-move.png", "first-move latency (ms, log)", "first_decision_s"),
        ("total_planning_s", "growth-total-planning.png", "total planning time (ms, log)", None),
    ):
        fig, axes = plt.subplots(1, len(DENSITIES), figsize=(11, 4.5), sharey=True)
        for ax, d in zip(np.atleast_1d(axes), DENSITIES):
            for i, (name, _) in enumerate(PLANNERS):
                pts = [(s, med[(d, s, name)]) for s in sizes if (d, s, name) in med]
                color = f"C{i}"
                xs = [s for s, v in pts if v[field]]
                ax.plot(xs, [v[field] * 1e3 for _, v in pts if v[field]], "o-", color=color, label=name)
                if second:
                    ys = [(s, v[second]) for s, v in pts if v[second]]
                    ax.plot([s for s, _ in ys], [y * 1e3 for _, y in ys], "x:", color=color, alpha=0.7)
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xticks(list(sizes))
            ax.set_xticklabels([str(s) for s in sizes])
            ax.set_xlabel("map side (cells)")
            ax.set_title("empty map" if d == 0 else f"{int(d * 100)}% random obstacles")
            ax.grid(True, which="both", alpha=0.3)
        axes[0].set_ylabel(ylabel)
        axes[0].legend(
            fontsize=8,
            title="solid: navigate first_move_s\ndotted: first decision" if second else None,
            title_fontsize=7,
        )
        fig.suptitle(
            "Start lower-left, goal upper-right"
            + (" (first move)" if second else " (whole run, or to max_steps)")
        )
        fig.tight_layout()
        paths.append(out / fname)
        save_figure(fig, paths[-1], "dpp bench", dpi=110)
        plt.close(fig)
    return paths
