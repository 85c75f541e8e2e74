"""``dpp paper``: the D++ paper's figures and tables re-run on this implementation.

Each section rebuilds one figure's scenario (the paper gives few
coordinates; each section says what was chosen), runs it, and sets the
paper's numbers beside ours with a picture in the paper's style (start, goal,
waypoints, OLD cells, path).  Times are simulated under the paper's cycle
model: one move per 20 ms control cycle, a cycle whose compute takes longer
counts its compute instead (:func:`cycle_model_s`).

``run_paper`` writes ``report.md``, ``report.html`` (images embedded),
``facts.json`` (the measured facts, machine readable) and the PNGs.
"""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..outputs import save_figure, write_text
from ..planners.base import Planner, TagsStates
from ..planners.optimal import plan
from ..planners.registry import make_planner, needs_known_map
from ..sensing.sensors import WindowSensor
from ..simulation.navigate import NavResult, Simulator, navigate, prepare_run
from ..simulation.scenarios import get_scenario
from ..visualisation.plot import render_run
from ..world.grid import BLOCKED, FREE, Grid
from ..world.io import data_path, load_map
from ..world.motion import Cell, DiffDrive
from ..world.objects import MovingObject
from .markup import to_html

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from ..system.experiments import Row

CYCLE_S = 0.020  # the paper's control cycle
FIRST_MOVE_REPEATS = 5
FIRST_MOVE_REPEATS_QUICK = 3
DYNAMIC_SEEDS = 100
DYNAMIC_SEEDS_QUICK = 5
BIG_SIZES = (1000, 4096)  # Fig. 11's "larger environment sizes"
BIG_SIZES_QUICK = (300,)
#: Fig. 15's ranges
RANGES = tuple(range(1, 21))
RANGES_QUICK = (1, 5, 10, 15, 20)
#: ranges whose cycle time is measured on a big map (full run): the largest that fits 20 ms
CYCLE_RANGES = (15, 50, 100, 200, 300, 500, 700, 1000)

#: one panel of Fig. 6's strip: the robot's cell, the OLD cells, the waypoint (if any)
_Frame = tuple[Cell, NDArray[np.bool_], Cell | None]


@dataclass
class Section:
    """One figure's part of the report."""

    key: str
    title: str
    lines: list[str] = field(default_factory=list)
    facts: dict[str, Any] = field(default_factory=dict)  # facts.json's, JSON
    images: list[str] = field(default_factory=list)

    def add(self, *text: str) -> None:
        """Append each of ``text`` as a paragraph of its own."""
        for t in text:
            self.lines.extend((t, ""))

    def markdown(self) -> str:
        """The section as Markdown: its title as a heading, then its paragraphs."""
        return f"## {self.title}\n\n" + "\n".join(self.lines)


@dataclass
class Run:
    """What every figure function receives: options, output folder, image writer."""

    out: Path
    quick: bool

    def picture(
        self, sec: Section, grid: Grid, result: NavResult, name: str, title: str, optimal: bool = False
    ) -> None:
        """Draw a run into the report's folder and add the picture to ``sec``.

        Parameters
        ----------
        sec : Section
            The section the picture goes in.
        grid : Grid
            The true map.
        result : NavResult
            The run drawn.
        name, title : str
            The picture's file name in the folder, and its caption.
        optimal : bool
            Also draw the known-map shortest path from the run's start to its goal.
        """
        best = plan(grid, result.start, result.goal).path if optimal else None
        render_run(grid, result, self.out / name, title=title, optimal_path=best, dpi=80)
        sec.images.append(name)
        sec.add(f"![{title}]({name})")


def cycle_model_s(result: NavResult) -> float:
    """Start-to-goal time under the paper's cycle model.

    Each decision takes one control cycle (or, for a robot with its own
    action durations, the simulated clock's time), and a decision whose
    compute exceeds the cycle adds the excess: the robot waited for it.
    """
    c = np.asarray(result.cycles.compute_s, dtype=float)
    return float(result.world_time_s + np.clip(c - result.cycle_time_s, 0.0, None).sum())


def _ms(s: float | None) -> str:
    return "-" if s is None else (f"{s * 1e3:.2f} ms" if s < 1 else f"{s:.2f} s")


def _ratio(x: float | None) -> str:
    return "-" if x is None else f"{x:.2f}x"


def _table(head: list[str], rows: Sequence[Sequence[object]]) -> str:
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(out)


def _optimal(grid: Grid, start: Cell, goal: Cell) -> float:
    """The known-map shortest length (every figure's map is solvable)."""
    length = plan(grid, start, goal).length
    if length is None:
        raise RuntimeError(f"{grid.name}: no path from {start} to {goal}")
    return length


def _drive(grid: Grid, start: Cell, goal: Cell, name: str, r: int = 10, **kw: Any) -> NavResult:
    planner = kw.pop("planner", None) or make_planner(
        name, detective_range=r, connectivity=kw.pop("connectivity", 8)
    )
    kw.setdefault("known_map", needs_known_map(name))
    return navigate(
        grid, start, goal, planner, kw.pop("sensor", None), progress=False, before_clock=prepare_run, **kw
    )


# -- Fig. 6 ------------------------------------------------------------------
def fig6(run: Run) -> Section:
    """Fig. 6: D++ with R = 1 on a 7x7 map, drawn cycle by cycle with its OLD cells.

    Parameters
    ----------
    run : Run
        ``--quick`` and the report's folder, where the section's pictures go.

    Returns
    -------
    Section
        The section: scenario, the paper's claim, our figures, pictures and facts.
    """
    sec = Section("6", "Fig. 6: D++ with a DETECTIVE RANGE of one cell, step by step")
    s = np.full((7, 7), FREE, dtype=np.uint8)
    s[3, 2:4] = BLOCKED
    grid = Grid(s, name="fig6")
    start, goal = (1, 5), (5, 1)
    sim = Simulator(grid, start, goal, make_planner("dpp", detective_range=1))
    frames: list[_Frame] = [(sim.here, np.zeros(s.shape, bool), None)]
    while sim.step():
        old = sim.planner.old_mask
        frames.append(
            (
                sim.here,
                np.zeros(s.shape, bool) if old is None else old.copy(),
                sim.log.waypoint[-1] if sim.log.waypoint else None,
            )
        )
    res = sim.result()
    sec.add(
        "**Scenario.** The paper's Fig. 6 shows a few cells with the goal up and to the right "
        f"of the robot; we use a 7x7 map with a two-cell wall in the way, start {start}, "
        f"goal {goal}, R = 1, unknown terrain.",
        "**Paper.** Each loop searches the one-cell window, puts the NEW cells in SELECT, takes "
        "the one nearest the goal as the waypoint, and moves there; with R = 1 the waypoint is "
        "the next cell, as in greedy best-first search.",
        f"**Ours.** {res.status} in {res.steps} moves, length {res.length:.2f}; each panel below "
        "is one loop: the window it searched (green outline), OLD cells (blue), the waypoint "
        "(orange), the path so far (red), the robot after the move (blue dot), the goal (star).",
    )
    name = "fig6_strip.png"
    _strip(grid, frames, goal, run.out / name)
    sec.images.append(name)
    sec.add(f"![Fig. 6 strip]({name})")
    widened = [k + 1 for k, r in enumerate(res.cycles.range_used) if r > 1]
    moved = [tuple(c) for c in res.trajectory[1:].tolist()]
    short = [k + 1 for k, (w, m) in enumerate(zip(res.cycles.waypoint, moved)) if w != m]
    sec.add(
        "**Difference.** Same behaviour: with R = 1 the waypoint is a neighbour of the robot "
        "and the robot steps round the wall greedily"
        + (
            f"; in loop {', '.join(map(str, short))} the waypoint is diagonal past the wall's "
            "corner, and since moves do not cut corners the robot takes the first of the two "
            "moves to it"
            if short
            else ""
        )
        + (
            f"; in loop {', '.join(map(str, widened))} the window held no NEW cell, so D++ "
            "widened its range (the paper's Fig. 5 rule)"
            if widened
            else ""
        )
        + "."
    )
    sec.facts = {"reached": res.status == "reached", "moves": res.steps, "widened_loops": widened}
    return sec


def _strip(grid: Grid, frames: list[_Frame], goal: Cell, path: Path) -> None:
    import matplotlib as mpl

    mpl.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    n = len(frames)
    fig, axes = plt.subplots(1, n, figsize=(1.8 * n, 2.1))
    for k, (ax, (here, old, wp)) in enumerate(zip(np.atleast_1d(axes), frames)):
        img = np.ones((grid.height, grid.width, 3))
        img[old] = (0.72, 0.85, 1.0)
        img[grid.state == BLOCKED] = (0.15, 0.15, 0.15)
        ax.imshow(img, interpolation="nearest")
        seen = frames[max(k - 1, 0)][0]  # the loop searched the window around where it started
        ax.add_patch(Rectangle((seen[0] - 1.5, seen[1] - 1.5), 3, 3, fill=False, ec="green", lw=1.2))
        if k:
            trail = np.array([f[0] for f in frames[: k + 1]])
            ax.plot(trail[:, 0], trail[:, 1], "-", color="crimson", lw=1.2)
        if wp is not None:
            ax.plot(*wp, "s", color="orange", ms=7)
        ax.plot(*here, "o", color="blue", ms=6)
        ax.plot(*goal, "*", color="gold", mec="black", ms=11)
        ax.set_xticks(np.arange(-0.5, grid.width), minor=True)
        ax.set_yticks(np.arange(-0.5, grid.height), minor=True)
        ax.grid(which="minor", color="#ccc", lw=0.5)
        ax.tick_params(which="both", length=0, labelbottom=False, labelleft=False)
        ax.set_title("start" if k == 0 else f"loop {k}", fontsize=8)
    fig.tight_layout()
    save_figure(fig, path, "dpp paper", dpi=80)
    plt.close(fig)


# -- Fig. 7 and 8 --------------------------------------------------------------
def fig7(run: Run) -> Section:
    """Fig. 7 and 8: D++ at R = 5 and R = 20 on the U-trap map, against the optimal path.

    Parameters
    ----------
    run : Run
        ``--quick`` and the report's folder, where the section's pictures go.

    Returns
    -------
    Section
        The section: scenario, the paper's claim, our figures, pictures and facts.
    """
    sec = Section("7", "Fig. 7 and 8: the same static map at R = 5 and R = 20")
    grid = load_map(data_path("u_trap.txt"))
    start, goal = (24, 24), (24, 3)
    sec.add(
        "**Scenario.** The paper does not give the map; we use the shipped `u_trap.txt` "
        f"(48x40, a U-shaped obstacle between start {start} and goal {goal}, the situation of "
        "the paper's Fig. 5), where a wider window should see the way round earlier. Unknown "
        "terrain, window sensor of the planner's range, 20 ms cycle.",
        "**Paper.** R = 5: about 4 s start to goal; R = 20: about 3 s and a shorter path.",
    )
    rows, facts = [], {}
    best = _optimal(grid, start, goal)
    for r in (5, 20):
        res = _drive(grid, start, goal, "dpp", r)
        t = cycle_model_s(res)
        rows.append(
            [
                r,
                res.status,
                res.steps,
                f"{res.length:.1f}",
                f"{best:.1f}",
                f"{t:.2f} s",
                _ms(max(res.cycles.compute_s)),
            ]
        )
        facts[f"R{r}"] = {
            "reached": res.status == "reached",
            "moves": res.steps,
            "length": res.length,
            "elapsed_s": t,
        }
        run.picture(
            sec,
            grid,
            res,
            f"fig7_R{r}.png",
            f"D++ R={r}: {res.steps} moves, length {res.length:.1f}, {t:.2f} s",
            optimal=True,
        )
    sec.lines.insert(
        4,
        _table(["R", "status", "moves", "length", "optimal", "elapsed (cycle model)", "slowest cycle"], rows)
        + "\n",
    )
    a, b = facts["R5"], facts["R20"]
    sec.add(
        f"**Difference.** R = 20 takes {b['elapsed_s']:.2f} s against {a['elapsed_s']:.2f} s "
        f"at R = 5 ({'shorter, as in the paper' if b['length'] < a['length'] else 'not shorter here'}); "
        "the absolute times depend on the map, which the paper does not give."
    )
    sec.facts = facts
    return sec


# -- Fig. 9 and 10 -------------------------------------------------------------
def fig9(run: Run) -> Section:
    """Fig. 9 and 10: D++ at R = 10 among nine randomly moving objects, over several seeds.

    Parameters
    ----------
    run : Run
        ``--quick`` and the report's folder, where the section's pictures go.

    Returns
    -------
    Section
        The section: scenario, the paper's claim, our figures, pictures and facts.
    """
    sec = Section("9", "Fig. 9 and 10: nine randomly moving objects, R = 10")
    sc = get_scenario("paper-dynamic")
    seeds = DYNAMIC_SEEDS_QUICK if run.quick else DYNAMIC_SEEDS
    grid = sc.make_grid()
    st = sc.settings
    sec.add(
        f"**Scenario.** The `paper-dynamic` scenario: {sc.description}; start {sc.start}, "
        f"goal {sc.goal} (opposite corners, so the robot must cross the cluster). Seeds 0 to "
        f"{seeds - 1} of the objects' random walks.",
        "**Paper.** One run: reached, no collisions, about 8 s.",
    )
    kw = {"clearance": st["clearance"], "cycle_s": st["cycle_ms"] / 1e3}
    # seed 0 is stepped by hand to record the objects' cells (same run as navigate's)
    first, trails, sizes = _drive_recording(
        grid, sc.start, sc.goal, st["range"], sc.make_objects(), seed=0, **kw
    )
    results = [first]
    for seed in range(1, seeds):
        results.append(
            _drive(grid, sc.start, sc.goal, "dpp", st["range"], objects=sc.make_objects(), seed=seed, **kw)
        )
    reached = sum(r.status == "reached" for r in results)
    coll = sum(r.collisions + r.object_collisions for r in results)
    times = np.array([cycle_model_s(r) for r in results])
    clear = [r.min_clearance for r in results if r.min_clearance is not None]
    sec.add(
        _table(
            [
                "seeds",
                "reached",
                "collisions (robot's + objects')",
                "elapsed median",
                "elapsed min-max",
                "min clearance",
            ],
            [
                [
                    seeds,
                    reached,
                    coll,
                    f"{np.median(times):.2f} s",
                    f"{times.min():.2f}-{times.max():.2f} s",
                    f"{min(clear):.2f}" if clear else "-",
                ]
            ],
        )
    )
    _render_with_objects(
        grid,
        first,
        trails,
        sizes,
        run.out / "fig10.png",
        f"D++ R=10 among {len(sizes)} moving objects (seed 0): {first.status}, {cycle_model_s(first):.2f} s",
    )
    sec.images.append("fig10.png")
    sec.add(
        "The robot's trajectory (red) and the objects' trails (grey), each object drawn where "
        "it started (hollow square) and where it was when the robot arrived (filled square).",
        "![Fig. 10](fig10.png)",
    )
    sec.add(
        f"**Difference.** {reached}/{seeds} reached with {coll} collisions; our median "
        f"{np.median(times):.2f} s against the paper's about 8 s: our map (60x60) is a guess at "
        "the paper's, so only the absence of collisions transfers."
    )
    sec.facts = {
        "seeds": seeds,
        "reached": reached,
        "collisions": coll,
        "elapsed_median_s": float(np.median(times)),
    }
    return sec


def _drive_recording(
    grid: Grid, start: Cell, goal: Cell, r: int, objects: list[MovingObject], *, seed: int, **kw: Any
) -> tuple[NavResult, NDArray[np.int_], list[int]]:
    """A D++ run with moving objects, stepped as ``navigate`` steps it, recording their cells.

    Returns the result, the objects' top-left cells after each cycle
    (``(cycles + 1, objects, 2)``, time 0 first) and their sizes.
    """
    sim = Simulator(
        grid, start, goal, make_planner("dpp", detective_range=r), objects=objects, seed=seed, **kw
    )
    obs = sim.world.objects
    trails = [[ob.position for ob in obs]]
    while sim.step():
        trails.append([ob.position for ob in obs])
    trails.append([ob.position for ob in obs])  # after the last cycle (the arrival)
    return sim.result(), np.asarray(trails, dtype=int).reshape(-1, len(obs), 2), [ob.size for ob in obs]


def _render_with_objects(
    grid: Grid, res: NavResult, trails: NDArray[np.int_], sizes: list[int], path: Path, title: str
) -> None:
    """Fig. 10's picture: ``render_run``'s, plus each object's trail, first and last cell."""
    from matplotlib.patches import Rectangle

    def objects(ax: Axes) -> None:
        for i, size in enumerate(sizes):
            c = trails[:, i] + (size - 1) / 2  # the block's centre
            ax.plot(
                c[:, 0],
                c[:, 1],
                "-",
                color="grey",
                lw=0.8,
                alpha=0.8,
                zorder=3,
                label="objects' trails" if i == 0 else None,
            )
            for (x, y), filled in ((trails[0, i], False), (trails[-1, i], True)):
                ax.add_patch(
                    Rectangle(
                        (x - 0.5, y - 0.5),
                        size,
                        size,
                        zorder=4,
                        lw=1.0,
                        ec="dimgrey",
                        fc="dimgrey" if filled else "none",
                    )
                )

    render_run(grid, res, path, title=title, dpi=80, draw=objects)


# -- Fig. 11 -------------------------------------------------------------------
def _first_move(grid: Grid, name: str, repeats: int, max_steps: int | None) -> tuple[float, int, NavResult]:
    start, goal = (0, grid.height - 1), (grid.width - 1, 0)
    times: list[float] = []
    res = None
    for _ in range(repeats):
        res = _drive(grid, start, goal, name, 10, sensor=WindowSensor(10), max_steps=max_steps)
        if res.first_move_s is None:  # every planner here decides at least once
            raise RuntimeError(f"{name} made no first move on {grid.name}")
        times.append(res.first_move_s)
    assert res is not None
    return float(np.median(times)), int(res.cycles.closed[0]), res


def fig11(run: Run) -> Section:
    """Fig. 11: the time before the first move of Dijkstra, A* (map known) and D++ R = 10 on an empty map.

    Larger empty maps are timed too, first move only.

    Parameters
    ----------
    run : Run
        ``--quick`` and the report's folder, where the section's pictures go.

    Returns
    -------
    Section
        The section: scenario, the paper's claim, our figures, pictures and facts.
    """
    sec = Section("11", "Fig. 11: first move on an empty map, Dijkstra, A* and D++ R = 10")
    reps = FIRST_MOVE_REPEATS_QUICK if run.quick else FIRST_MOVE_REPEATS
    big = BIG_SIZES_QUICK if run.quick else BIG_SIZES
    sec.add(
        "**Scenario.** As in the paper: 100x100 cells, no obstacles, start in the lower-left "
        "corner (0, 99), goal in the upper-right one (99, 0). Dijkstra and A* are given the map "
        "(their first move includes the whole search); D++ R = 10 drives in unknown terrain "
        "with a 10-cell window sensor. Time before the first move: from the planner's reset "
        f"to the end of its first decision, median of {reps} runs. "
        f"Also {' and '.join(f'{s}x{s}' for s in big)} (first move only).",
        "**Paper.** Dijkstra 12.1 s (all cells), A* 5.2 s (half the cells), D++ 20 ms (very "
        "few cells): ratios Dijkstra/D++ 605, A*/D++ 260.",
    )
    sizes = (100, *big)
    rows, facts = [], {}
    for size in sizes:
        grid = Grid.empty(size, size, name=f"empty{size}")
        per = {}
        for name in ("dijkstra", "astar", "dpp"):
            t, closed, res = _first_move(
                grid, name, reps if size == 100 else min(3, reps), None if size == 100 else 1
            )
            per[name] = {"first_move_s": t, "cells": closed}
            if size == 100:
                run.picture(
                    sec,
                    grid,
                    res,
                    f"fig11_{name}.png",
                    f"{name}: first move after {_ms(t)}, {closed} cells closed",
                )
        d = per["dpp"]["first_move_s"]
        for name, paper in (
            ("dijkstra", "12.1 s, all cells"),
            ("astar", "5.2 s, half the cells"),
            ("dpp", "20 ms, very few"),
        ):
            p = per[name]
            rows.append(
                [
                    f"{size}x{size}",
                    name,
                    paper if size == 100 else "-",
                    _ms(p["first_move_s"]),
                    p["cells"],
                    f"{p['cells'] / (size * size):.2%}",
                    f"{p['first_move_s'] / d:.2f}",
                ]
            )
        facts[str(size)] = per
    # the pictures come first; the table goes after the paper's numbers
    sec.lines.insert(
        4,
        _table(
            ["map", "planner", "paper", "ours: first move", "cells closed", "of the map", "time / D++'s"],
            rows,
        )
        + "\n",
    )
    f = facts["100"]
    sec.add(
        "**Difference.** D++ closes "
        f"{f['dpp']['cells']} cells against Dijkstra's {f['dijkstra']['cells']}, as in the paper, "
        f"but our A* closes only {f['astar']['cells']}: it breaks ties towards the goal, so on an "
        "empty map it walks the diagonal instead of filling half the map. Our compiled searches "
        f"take {_ms(f['dijkstra']['first_move_s'])} for the whole 100x100 map, so the paper's "
        "seconds (and its ratios) do not transfer; what does is that D++'s first move stays the "
        "same whatever the map size while Dijkstra's grows with it"
        f" ({_ms(facts[str(big[-1])]['dijkstra']['first_move_s'])} on {big[-1]}x{big[-1]} "
        f"against D++'s {_ms(facts[str(big[-1])]['dpp']['first_move_s'])}). The paper's ratios "
        "at 100x100 appear here only on bigger maps; A*'s first move grows with the map even "
        "though it closes few cells, because its reset and search arrays are map-sized."
    )
    sec.facts = facts
    return sec


# -- Fig. 12 and 13 ------------------------------------------------------------
def _bowl(w: int = 50, h: int = 50) -> Grid:
    s = np.full((h, w), FREE, dtype=np.uint8)
    s[h // 2, 8 : w - 8] = BLOCKED
    s[h // 2 : h // 2 + 8, 8] = BLOCKED
    s[h // 2 : h // 2 + 8, w - 9] = BLOCKED
    return Grid(s, name="stentz-bowl")


def fig12(run: Run) -> Section:
    """Fig. 12 and 13: D*, focused D* and D++ R = 10 discovering a long wall: cells located and path lengths.

    Parameters
    ----------
    run : Run
        ``--quick`` and the report's folder, where the section's pictures go.

    Returns
    -------
    Section
        The section: scenario, the paper's claim, our figures, pictures and facts.
    """
    sec = Section("12", "Fig. 12 and 13: D*, focused D* and D++ R = 10")
    grid = _bowl()
    start, goal = (25, 45), (25, 4)
    sec.add(
        "**Scenario.** Stentz's situations: a robot in unknown terrain with a long obstacle "
        "between it and the goal that it discovers only as it drives. We use a 50x50 map with "
        f"a 34-cell wall open at the ends with short arms towards the robot, start {start}, "
        f"goal {goal}; every planner starts with no map and a 10-cell window sensor.",
        "**Paper.** D++ locates fewer cells than D* and computes a similar path.",
    )
    rows, facts = [], {}
    best = _optimal(grid, start, goal)
    for name in ("dstar", "dstar-focused", "dpp"):
        planner = make_planner(name, detective_range=10)
        res = _drive(grid, start, goal, name, planner=planner, sensor=WindowSensor(10))
        located = _located(planner, res)
        rows.append(
            [
                name,
                res.status,
                located,
                res.expanded_total,
                f"{res.length:.1f}",
                f"{best:.1f}",
                _ms(res.first_move_s),
                _ms(float(max(res.cycles.compute_s))),
            ]
        )
        facts[name] = {
            "reached": res.status == "reached",
            "cells": located,
            "expansions": int(res.expanded_total),
            "length": res.length,
        }
        shown = res if res.old_mask is not None else _with_mask(res, _dstar_mask(planner, grid.state.shape))
        run.picture(
            sec, grid, shown, f"fig12_{name}.png", f"{name}: {located} cells located, length {res.length:.1f}"
        )
    sec.lines.insert(
        4,
        _table(
            [
                "planner",
                "status",
                "cells located (distinct)",
                "expansions (whole run)",
                "length",
                "optimal",
                "first move",
                "slowest cycle",
            ],
            rows,
        )
        + "\n",
    )
    d, s = facts["dpp"], facts["dstar"]
    fewer = d["cells"] < s["cells"]
    sec.add(
        "Cells located: for D* and focused D*, the cells its search ever tagged (OPEN or "
        "CLOSED, shown blue); for D++, its OLD cells. Expansions count a cell each time it "
        "is closed again: D++ searches its window afresh every cycle, D* repairs its one search."
    )
    sec.add(
        f"**Difference.** D++ located {d['cells']} distinct cells against basic D*'s "
        f"{s['cells']} and focused D*'s {facts['dstar-focused']['cells']} "
        f"({'fewer than D*, as in the paper' if fewer else 'not fewer than D*, unlike the paper'}), "
        f"but it expands cells {d['expansions']} times against D*'s {s['expansions']}; its path "
        f"is {d['length'] / best:.2f}x the optimal against D*'s {s['length'] / best:.2f}x."
    )
    sec.facts = facts
    return sec


def _dstar_mask(planner: Planner, shape: tuple[int, int]) -> NDArray[np.bool_] | None:
    if not isinstance(planner, TagsStates):  # D*'s tags: NEW (0), OPEN, CLOSED per cell
        return None
    mask: NDArray[np.bool_] = np.asarray(planner.t).reshape(shape) != 0
    return mask


def _located(planner: Planner, res: NavResult) -> int:
    """Distinct cells the planner's searches took in (see fig12)."""
    if res.old_mask is not None:
        return int(res.old_mask.sum())
    mask = _dstar_mask(planner, res.knowledge.shape)
    return int(mask.sum()) if mask is not None else int(res.expanded_total)


def _with_mask(res: NavResult, mask: NDArray[np.bool_] | None) -> NavResult:
    from dataclasses import replace

    return replace(res, old_mask=mask)


# -- Fig. 14 -------------------------------------------------------------------
def fig14(run: Run) -> Section:
    """Fig. 14: D++ R = 20 against artificial potential fields on a 32x32 maze.

    Parameters
    ----------
    run : Run
        ``--quick`` and the report's folder, where the section's pictures go.

    Returns
    -------
    Section
        The section: scenario, the paper's claim, our figures, pictures and facts.
    """
    sec = Section("14", "Fig. 14: a maze, D++ R = 20 against artificial potential fields")
    grid = load_map(data_path("maze-32-32-2.map"))
    start, goal = (1, 1), (30, 31)
    sec.add(
        "**Scenario.** The paper's maze is not given; we use the Moving AI `maze-32-32-2.map` "
        f"(32x32, corridors two cells wide) shipped with the package, start {start}, goal "
        f"{goal} (corner to corner), unknown terrain, window sensor of range 20.",
        "**Paper.** D++ R = 20 reaches the goal in about 4 s; APF gets stuck in a local area.",
    )
    rows, facts = [], {}
    for name in ("dpp", "apf"):
        res = _drive(grid, start, goal, name, 20)
        t = cycle_model_s(res)
        rows.append([name, res.status, res.steps, f"{res.length:.1f}", f"{t:.2f} s"])
        facts[name] = {"status": str(res.status), "moves": res.steps, "elapsed_s": t}
        run.picture(sec, grid, res, f"fig14_{name}.png", f"{name}: {res.status}, {res.steps} moves")
    sec.lines.insert(
        4, _table(["planner", "status", "moves", "length", "elapsed (cycle model)"], rows) + "\n"
    )
    sec.add(
        f"**Difference.** As in the paper, D++ reaches ({facts['dpp']['elapsed_s']:.2f} s on our "
        f"maze against about 4 s on the paper's) and APF ends {facts['apf']['status']}."
    )
    sec.facts = facts
    return sec


# -- Fig. 15 -------------------------------------------------------------------
def fig15(run: Run) -> Section:
    """Fig. 15: D++'s total time (moves plus cycles over budget) against R, on an empty and a random map.

    Parameters
    ----------
    run : Run
        ``--quick`` and the report's folder, where the section's pictures go.

    Returns
    -------
    Section
        The section: scenario, the paper's claim, our figures, pictures and facts.
    """
    from ..bench.common import dpp_cycles, random_grid

    sec = Section("15", "Fig. 15: total time against the DETECTIVE RANGE")
    maps = {"empty": Grid.empty(100, 100, name="empty100"), "20% random": random_grid(100, 0.2, 0)}
    start, goal = (0, 99), (99, 0)
    ranges = RANGES_QUICK if run.quick else RANGES
    sec.add(
        "**Scenario.** Fig. 11's map (100x100, empty, corner to corner), and the same with 20% "
        "random obstacles (`random_grid(100, 0.2, seed 0)`, corners free) since the empty map "
        f"leaves nothing for R to see; D++ with R = {', '.join(map(str, ranges))}, unknown "
        "terrain, window sensor of range R. Total time: one 20 ms cycle per move plus, for a "
        "cycle whose compute exceeds 20 ms, the excess.",
        "**Paper.** The time falls with R up to R = 15 and rises beyond, on a Core 2 Duo "
        "T6600: R = 15 is the best range for a 20 ms cycle.",
    )
    rows: list[list[object]] = []
    totals: dict[str, dict[int, float]] = {m: {} for m in maps}
    slow: dict[str, dict[int, float]] = {m: {} for m in maps}
    statuses: dict[str, dict[int, str]] = {m: {} for m in maps}
    for r in ranges:
        row: list[object] = [r]
        for m, grid in maps.items():
            res = _drive(grid, start, goal, "dpp", r)
            totals[m][r] = cycle_model_s(res)
            slow[m][r] = float(max(res.cycles.compute_s))
            statuses[m][r] = str(res.status)
            row += [res.status, res.steps, f"{totals[m][r]:.2f} s", _ms(slow[m][r])]
        rows.append(row)
    head = ["R"] + [f"{m}: {c}" for m in maps for c in ("status", "moves", "total", "slowest cycle")]
    sec.add(_table(head, rows))
    _line_plot(ranges, {m: [totals[m][r] for r in ranges] for m in maps}, run.out / "fig15.png")
    sec.images.append("fig15.png")
    sec.add("![Fig. 15](fig15.png)")
    best = {m: min(ranges, key=lambda r: (round(t[r], 6), r)) for m, t in totals.items()}
    fits = all(slow[m][r] <= CYCLE_S for m in maps for r in ranges)
    facts: dict[str, Any] = {"totals_s": totals, "slowest_cycle_s": slow, "best_r": best, "status": statuses}
    largest = ""
    if not run.quick:
        big = random_grid(2048, 0.2, 0)
        med = {r: float(np.median(dpp_cycles(big, r, 12))) for r in CYCLE_RANGES}
        ok = [r for r, t in med.items() if t <= CYCLE_S]
        facts["cycle_1024_s"] = med
        facts["largest_r_in_cycle"] = max(ok) if ok else None
        sec.add(
            "Median D++ cycle on a 2048x2048 map with 20% random obstacles: "
            + ", ".join(f"R = {r}: {_ms(t)}" for r, t in med.items())
            + "."
        )
        largest = (
            f" The largest R tried whose median cycle fits 20 ms on this machine is "
            f"{max(ok) if ok else 'none'} (of {CYCLE_RANGES[0]}-{CYCLE_RANGES[-1]})."
        )
    sec.add(
        f"**Difference.** {'Every R here fits the 20 ms cycle, so compute never adds time; ' if fits else ''}"
        f"the shortest total is at R = {best['empty']} on the empty map (flat: the robot walks "
        f"the diagonal whatever R) and R = {best['20% random']} on the random one, against the "
        f"paper's 15, where compute was what made larger R slower." + largest
    )
    sec.facts = facts
    return sec


def _line_plot(xs: Sequence[int], series: dict[str, list[float]], path: Path) -> None:
    import matplotlib as mpl

    mpl.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 3))
    for label, ys in series.items():
        ax.plot(xs, ys, "o-", label=label)
    ax.legend(fontsize=8)
    ax.set_xlabel("DETECTIVE RANGE R (cells)")
    ax.set_ylabel("start to goal (s)")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    save_figure(fig, path, "dpp paper", dpi=80)
    plt.close(fig)


# -- Table 2 -------------------------------------------------------------------
TABLE2_PLANNERS = (
    ("dijkstra", "slow; needs the whole map; optimal path"),
    ("astar", "faster than Dijkstra; needs the whole map; optimal path"),
    ("dstar", "handles change, but a long first global search"),
    ("dstar-focused", "(focused D*: as D*, a smaller first search)"),
    ("dstar-lite", "(not in the paper's table)"),
    ("apf", "fast; gets stuck in local minima"),
    ("dpp", "fast; adapts to unknown and changing maps; near-optimal path"),
)


def table2(run: Run) -> Section:
    """Table 2 made quantitative: each planner's first-move time, whether it solves the maze, and its path
    quality.

    Parameters
    ----------
    run : Run
        ``--quick`` and the report's folder, where the section's pictures go.

    Returns
    -------
    Section
        The section: scenario, the paper's claim, our figures, pictures and facts.
    """
    sec = Section("table2", "Table 2: the qualitative comparison, made quantitative")
    sec.add(
        "**Scenario.** The paper's Table 2 rates Dijkstra, A*, D*, APF and D++ on solving "
        "speed, adaptability and solution quality in words (its text: D++ has the best "
        "average). Our numbers per planner: solving speed = time before the first move on "
        "Fig. 11's 100x100 map; adaptability = reaches the goal on Fig. 14's maze (unknown "
        "terrain, except Dijkstra and A*, which need the map); quality = path length over the "
        "optimal on that maze."
    )
    empty = Grid.empty(100, 100)
    maze = load_map(data_path("maze-32-32-2.map"))
    best = _optimal(maze, (1, 1), (30, 31))
    rows: list[list[object]] = []
    facts: dict[str, dict[str, Any]] = {}
    for name, words in TABLE2_PLANNERS:
        t, cells, _ = _first_move(empty, name, 1 if run.quick else 3, 1)
        res = _drive(maze, (1, 1), (30, 31), name, 10)
        ok = res.status == "reached"
        rows.append(
            [
                name,
                words,
                _ms(t),
                cells,
                "map given" if needs_known_map(name) else "unknown",
                str(res.status),
                f"{res.length / best:.2f}" if ok else "-",
            ]
        )
        facts[name] = {
            "first_move_s": t,
            "cells": cells,
            "maze": str(res.status),
            "length_ratio": res.length / best if ok else None,
        }
    sec.add(
        _table(
            [
                "planner",
                "paper's words (our summary)",
                "first move 100x100",
                "cells",
                "terrain",
                "maze",
                "length / optimal",
            ],
            rows,
        )
    )
    d, ds = facts["dpp"], facts["dstar"]
    sec.add(
        "**Difference.** On adaptability and quality our numbers agree with the paper's words: "
        f"D++ reaches the maze in unknown terrain where APF ends {facts['apf']['maze']}, with a "
        f"path {_ratio(d['length_ratio'])} the optimal against D*'s "
        f"{_ratio(ds['length_ratio'])}. On solving speed they do not at this size: every "
        "compiled search here finishes within a millisecond on 100x100, and on an empty map A* "
        "and focused D* close as few cells as D++ (ties broken towards the goal); the gap the "
        "paper saw appears on bigger maps (Fig. 11)."
    )
    sec.facts = facts
    return sec


# -- Fig. 20-27 ----------------------------------------------------------------
def robot(run: Run) -> Section:
    """Fig. 20-27 in the grid world: the paper's robot experiments with the differential-drive model.

    Parameters
    ----------
    run : Run
        ``--quick`` and the report's folder, where the section's pictures go.

    Returns
    -------
    Section
        The section: scenario, the paper's claim, our figures, pictures and facts.
    """
    sec = Section("robot", "Fig. 20-24 and 25-27: the robot experiments (grid world)")
    sec.add(
        "This section shows the grid-world runs: the paper's differential-drive robot on 30 cm "
        "cells (`DiffDrive`: 0.6 s a cell forward, 0.5 s a quarter turn), 4-connected moves, "
        "a window sensor of the planner's range. The next section, \"Fig. 20-27 on the "
        "physical robot\", runs the same experiments with the paper's six IR rangers, in the "
        "grid simulation and on the MuJoCo robot on wheels (`--robot physics`) side by side, "
        "with pictures of the physical runs."
    )
    grid = load_map(data_path("fig20_maze.txt"))
    start, goal = (0, 0), (6, 5)
    rows, facts = [], {}
    for label, r, known in (
        ("Fig. 22 (R = 3)", 3, False),
        ("Fig. 23 (R = 20)", 20, False),
        ("Fig. 24 (R = 20, map known)", 20, True),
    ):
        res = _drive(grid, start, goal, "dpp", r, connectivity=4, robot=DiffDrive(), known_map=known)
        rows.append([label, res.status, res.steps, f"{res.world_time_s:.1f} s"])
        facts[label] = {"reached": res.status == "reached", "moves": res.steps}
        run.picture(
            sec,
            grid,
            res,
            f"fig2x_R{r}{'_known' if known else ''}.png",
            f"{label}: {res.status}, {res.steps} moves",
        )
    sec.lines.insert(
        2,
        "**Fig. 20-24 scenario.** The shipped `fig20_maze.txt` (7x6, the paper "
        f"gives no coordinates), start {start}, goal {goal}.\n\n"
        + _table(["figure", "status", "moves", "time"], rows)
        + "\n",
    )
    sc = get_scenario("paper-robot-dynamic")
    st = sc.settings
    res = _drive(
        sc.make_grid(),
        sc.start,
        sc.goal,
        "dpp",
        st["range"],
        connectivity=4,
        robot=DiffDrive(),
        objects=sc.make_objects(),
        clearance=st["clearance"],
    )
    facts["Fig. 27"] = {"reached": res.status == "reached", "collisions": res.collisions}
    sec.add(
        f"**Fig. 25-27 scenario.** `paper-robot-dynamic`: {sc.description}. Ours: {res.status}, "
        f"{res.steps} moves, {res.world_time_s:.1f} s, {res.collisions} collisions."
    )
    run.picture(sec, sc.make_grid(), res, "fig27.png", f"Fig. 27 (grid): {res.status}")
    m3, m20 = facts["Fig. 22 (R = 3)"]["moves"], facts["Fig. 23 (R = 20)"]["moves"]
    sec.add(
        "**Difference.** The paper finds R = 3 and R = 20 differ little because its IR sensors "
        "see less than 20 cells; our window sensor sees the whole range, yet "
        + (
            f"here too both take {m3} moves: the 7x6 maze is smaller than either window."
            if m3 == m20
            else f"R = 3 takes {m3} moves and R = 20 {m20}."
        )
    )
    sec.facts = facts
    return sec


# -- Fig. 20-27 on the physical robot -----------------------------------------------
def _optimal_4(row: Row) -> int:
    """Moves of a shortest 4-connected path between the row's ends on its scenario's map."""
    from ..simulation.scenarios import get_scenario

    sc = get_scenario("paper-robot-maze" if row.key != "fig27" else "paper-robot-dynamic")
    path = plan(sc.make_grid(), sc.start, sc.goal, connectivity=4).path
    return len(path) - 1


def _physics_available() -> bool:
    """Whether the physics body can run here (the physics extra's MuJoCo installed)."""
    from ..extras import available

    return available("physics", "mujoco")


def physical(run: Run) -> Section:
    """Fig. 20-27 twice: the grid simulation beside the MuJoCo robot driven through its firmware.

    Without the physics extra, the grid rows only, and a note of what is left out.

    Parameters
    ----------
    run : Run
        ``--quick`` and the report's folder, where the section's pictures go.

    Returns
    -------
    Section
        The section: scenario, the paper's claim, our figures, pictures and facts.
    """
    from ..system.experiments import EXPERIMENTS, run_experiments, table

    sec = Section("physical", "Fig. 20-27 on the physical robot: simulation versus real robot")
    sec.add(
        "**Scenario.** Each of the paper's robot runs twice, D++ with the paper's six IR "
        "rangers: in the grid simulation (`--robot diffdrive --sensor ir`: whole cells, exact "
        "motions) and on the physical robot (`--robot physics`: the same host loop driving the "
        "robot's firmware over an in-memory line, a MuJoCo body on wheels with encoders, a gyro "
        "and rangefinders). Fig. 24 starts from the map the Fig. 23 run learnt. Commands: "
        + "; ".join(f"`{ex.command('physics')}`" for ex in EXPERIMENTS)
        + "."
    )
    have = _physics_available()
    rows = run_experiments(("diffdrive", "physics") if have else ("diffdrive",))
    if not have:
        from ..extras import install_hint

        sec.add(
            "**Physical robot.** Not run: MuJoCo (the physics extra, "
            f"`{install_hint('physics')}`) is not installed here; the grid rows only."
        )
    sec.add("**Ours.**", table(rows))
    sec.facts = {"physics": have, "rows": [r.as_dict() for r in rows]}
    by = {(r.key, r.robot): r for r in rows}
    g22, g23, g24 = (by[(k, "diffdrive")] for k in ("fig22", "fig23", "fig24"))
    text = (
        "**Difference.** As in the paper, R = 3 and R = 20 drive the same way"
        if g22.trajectory == g23.trajectory
        else f"**Difference.** R = 3 takes {g22.moves} moves and R = 20 {g23.moves}"
    )
    text += (
        f": the rangers see five cells at most, so D++ plans on the same knowledge "
        f"({g22.known_cells} and {g23.known_cells} cells known at the end); the second run, "
        f"given the learnt map, takes {g24.moves} moves, the shortest path being "
        f"{_optimal_4(g24)} moves."
    )
    if have:
        phys = [r for r in rows if r.robot == "physics"]
        worst = max(phys, key=lambda r: r.pose_error_m)
        same = sum(
            by[(ex.key, "physics")].trajectory == by[(ex.key, "diffdrive")].trajectory for ex in EXPERIMENTS
        )
        slower = [p.time_s / by[(p.key, "diffdrive")].time_s for p in phys]
        span = (
            f"{min(slower):.2f}"
            if f"{min(slower):.2f}" == f"{max(slower):.2f}"
            else f"{min(slower):.2f} to {max(slower):.2f}"
        )
        text += (
            f" The physical robot drives the grid's path in {same} of {len(EXPERIMENTS)} "
            f"runs, {span} times as long (acceleration "
            f"limits and settling), with {sum(r.collisions for r in phys)} collisions; its "
            f"largest final pose error is {worst.pose_error_m * 1000:.0f} mm "
            f"({worst.figure})."
        )
    sec.add(text)
    if have:
        _physical_pictures(run, sec)
    return sec


#: The physical runs the report pictures: (scenario, D++ range, file, caption).
PHYSICAL_PICTURES = (
    ("paper-robot-maze", 3, "fig21_physical.png", "Fig. 21 (physical robot, R = 3)"),
    ("paper-robot-dynamic", 5, "fig26_physical.png", "Fig. 26 (physical robot, R = 5)"),
)


def _physical_pictures(run: Run, sec: Section) -> None:
    """The scene at the end of each pictured physical run, as the paper's photos (Fig. 21, 26)."""
    from ..errors import InputError
    from ..extras import MissingExtraError, require
    from ..planners.registry import make_planner
    from ..simulation.scenarios import get_scenario
    from ..system.embodied import run_embodied

    try:
        require("physics", "the pictures", "imageio")
        from ..physics import PhysicsBody
        from ..physics.render import check_rendering, save_scene_png

        check_rendering()
    except (InputError, MissingExtraError) as exc:
        sec.add(f"**Pictures.** Not drawn: {exc}")
        return
    sec.add(
        "**Pictures.** The paper photographs its robot in the maze (Fig. 21) and beside the "
        "moving object (Fig. 26). Ours are the MuJoCo scene at the end of each run, from "
        "above and at an angle, the robot's true path in red (`dpp navigate ... --robot "
        "physics --scene-png FILE.png`; `--animation FILE.gif` for the whole run)."
    )
    for name, r, file, caption in PHYSICAL_PICTURES:
        sc = get_scenario(name)
        planner = make_planner("dpp", detective_range=r, connectivity=4)
        res = run_embodied(
            sc.make_grid(), sc.start, sc.goal, planner, body="physics", objects=sc.make_objects()
        )
        assert res.body is not None and isinstance(res.body.instance, PhysicsBody)
        save_scene_png(res.body.instance, run.out / file, trail=res.body.true_trajectory)
        sec.images.append(file)
        sec.add(f"![{caption}: {res.status}, {res.steps} moves]({file})")


# -- Beyond the paper ------------------------------------------------------------
#: the repository's docs folder (absent from an installed package)
DOCS = Path(__file__).resolve().parents[3] / "docs"


#: the committed results' file naming the commit each suite was run at
BENCH_COMMITS = Path("results") / "bench" / "commits.json"


def _bench_commit(docs: Path, suite: str) -> str | None:
    """The commit ``suite``'s committed results were run at: the ``commit`` of its own
    result file (``results/bench/SUITE.json``) when it has one, else the entry in
    :data:`BENCH_COMMITS`; None when neither says."""
    import json

    for path, keys in (
        (docs / "results" / "bench" / f"{suite}.json", ("commit",)),
        (docs / BENCH_COMMITS, ("suites", suite)),
    ):
        try:
            value = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue
        for key in keys:
            value = value.get(key) if isinstance(value, dict) else None
        if isinstance(value, str) and value:
            return value
    return None


def _unknown_rows(path: Path) -> dict[str, list[dict[str, str]]]:
    """The ``unknown`` suite's csv rows per planner label ("dpp R=10", "rtaa k=441", ...)."""
    import csv

    runs: dict[str, list[dict[str, str]]] = {}
    with path.open(newline="", encoding="utf-8") as f:
        for r in csv.DictReader(f):
            label = r["planner"] + (f" R={r['detective_range']}" if r["planner"] == "dpp" else "")
            label += f" k={r['lookahead']}" if r.get("lookahead") else ""
            runs.setdefault(label, []).append(r)
    return runs


def beyond(run: Run, docs: Path | None = None) -> Section:
    """Beyond the paper: the committed ``dpp bench unknown`` results on Moving AI maps, read, not re-run.

    Parameters
    ----------
    run : Run
        The report's options.
    docs : Path, optional
        The documentation folder holding ``results/bench/unknown.csv`` (default: the
        repository's ``docs``); when the file is missing the section says so.

    Returns
    -------
    Section
        The section.
    """
    sec = Section("beyond", "Beyond the paper: the Moving AI evaluation")
    docs = DOCS if docs is None else docs
    path = docs / "results" / "bench" / "unknown.csv"
    sec.add(
        "**Scenario.** Where D++ stands on real benchmark maps: the committed run of "
        "`dpp bench unknown` (96 Moving AI problems on 8 maps, unknown terrain; every planner "
        "sees a window of half-width 10, D++ at R uses S = R). This section reads that run's "
        "file, it runs nothing; the paper has no such evaluation."
    )
    if not path.is_file():
        sec.add(
            f"**Ours.** Not available: `{path.name}` is not here (an installed package ships "
            "no docs folder); run `dpp bench unknown` or read docs/benchmarks.md in the "
            "repository."
        )
        sec.facts = {"available": False}
        return sec
    commit = _bench_commit(docs, "unknown")
    rows: list[list[object]] = []
    facts: dict[str, Any] = {"available": True, "commit": commit, "planners": {}}
    for label, runs in _unknown_rows(path).items():
        ok = [r for r in runs if r["status"] == "reached"]
        ratios = [float(r["length_ratio"]) for r in ok]
        first = [float(r["first_move_s"]) for r in runs if r["first_move_s"]]
        worst = max((float(r["cycle_max_s"]) for r in runs if r["cycle_max_s"]), default=None)
        med = float(np.median(ratios)) if ratios else None
        mean = float(np.mean(ratios)) if ratios else None
        fm = float(np.median(first)) if first else None
        rows.append(
            [
                label,
                f"{len(ok)}/{len(runs)}",
                "-" if med is None else f"{med:.3f}",
                "-" if mean is None else f"{mean:.3f}",
                "-" if fm is None else f"{fm * 1e3:.3f} ms",
                _ms(worst),
            ]
        )
        facts["planners"][label] = {
            "reached": len(ok),
            "runs": len(runs),
            "length_ratio_median": med,
            "length_ratio_mean": mean,
            "first_move_s": fm,
            "worst_cycle_s": worst,
        }
    sec.add(
        f"**Ours** (`docs/results/bench/unknown.csv`, of commit {commit or 'unknown'} as "
        "`docs/results/bench/commits.json` gives it). Lengths over reached runs; first move the median over "
        "runs, worst cycle the slowest single decision of any run, both on that machine.",
        _table(
            [
                "planner",
                "reached",
                "length / optimal (median)",
                "length / optimal (mean)",
                "first move (median)",
                "worst cycle",
            ],
            rows,
        ),
    )
    p = facts["planners"]
    d, over = p.get("dpp R=10"), [k for k, v in p.items() if (v["worst_cycle_s"] or 0) > CYCLE_S]
    if d is not None:
        others = [
            v["length_ratio_median"]
            for k, v in p.items()
            if not k.startswith("dpp") and v["length_ratio_median"] is not None
        ]
        sec.add(
            f"**Difference.** With the same window D++ R = 10 reaches "
            f"{d['reached']}/{d['runs']}, but its paths are longer (median "
            f"{d['length_ratio_median']:.3f} of the optimal against "
            f"{min(others):.3f} to {max(others):.3f} for the others"
            "); a wider range shortens them (R = 50, which sees a 101x101 window, drives "
            "the shortest); every planner's mean is well above its median, from a few long "
            "detours. Its first move stays well inside the paper's "
            "20 ms cycle; "
            + (
                f"the slowest single cycle exceeds 20 ms for {', '.join(over)}."
                if over
                else "no planner's slowest cycle exceeds 20 ms."
            )
            + " Every planner and map: docs/results/bench/unknown.md."
        )
    sec.facts = facts
    return sec


#: (key, function) in the report's order
FIGURES: tuple[tuple[str, Callable[[Run], Section]], ...] = (
    ("6", fig6),
    ("7", fig7),
    ("9", fig9),
    ("11", fig11),
    ("12", fig12),
    ("14", fig14),
    ("15", fig15),
    ("table2", table2),
    ("robot", robot),
    ("physical", physical),
    ("beyond", beyond),
)
ALIASES = {
    "8": "7",
    "10": "9",
    "13": "12",
    "t2": "table2",
    "table": "table2",
    **{str(n): "robot" for n in range(20, 28)},
}


def figure_key(text: str) -> str:
    """``"Fig. 11"``, ``"fig11"``, ``"11"``, ``"Table 2"`` ... -> the figure's key."""
    from ..errors import InputError

    k = text.lower().replace("fig.", "").replace("fig", "").replace(" ", "").replace("table", "t")
    k = {"t2": "table2"}.get(k, k)
    k = ALIASES.get(k, k)
    if k not in dict(FIGURES):
        raise InputError(
            f"paper: unknown figure {text!r} (choose from 6, 7, 9, 11, 12, 14, 15, "
            "table2, robot, physical, beyond)"
        )
    return k


def _warm() -> None:
    """One small untimed run of each planner and robot: no first call lands in a figure."""
    grid = load_map(data_path("u_trap.txt"))
    for name, _ in TABLE2_PLANNERS:
        for r in (5, 20):
            _drive(grid, (24, 24), (24, 3), name, r, max_steps=300)
    _drive(load_map(data_path("fig20_maze.txt")), (0, 0), (6, 5), "dpp", 3, connectivity=4, robot=DiffDrive())


def run_paper(
    out: str | Path, *, quick: bool = False, only: list[str] | None = None, progress: bool | None = None
) -> list[Section]:
    """Run the figures (all, or those in ``only``) and write the report into ``out``."""
    from tqdm import tqdm

    keys = [figure_key(o) for o in only] if only else [k for k, _ in FIGURES]
    todo = [(k, f) for k, f in FIGURES if k in keys]
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    run = Run(out, quick)
    if progress is None:
        progress = bool(getattr(sys.stderr, "isatty", lambda: False)())
    sections = []
    t0 = time.perf_counter()
    _warm()
    with tqdm(todo, desc="paper", unit="figure", file=sys.stderr, disable=not progress, leave=False) as bar:
        for key, f in bar:
            bar.set_postfix_str(key)
            sections.append(f(run))
    wall = time.perf_counter() - t0
    head = (
        "# The D++ paper, figure by figure\n\n"
        "P.-Y. Cheng et al., the D++ algorithm, re-run on dplusplus with `dpp paper"
        f"{' --quick' if quick else ''}` in {wall:.0f} s. Times are simulated under the "
        "paper's 20 ms cycle model; first-move times are measured on this machine and are "
        "the only wall-clock numbers.\n\n"
    )
    md = head + "\n".join(s.markdown() for s in sections)
    write_text(out / "report.md", md, "dpp paper")
    write_text(out / "report.html", to_html(md, "D++ paper report", out), "dpp paper")
    facts = {"quick": quick, "wall_s": wall, **{s.key: s.facts for s in sections}}
    write_text(out / "facts.json", json.dumps(facts, indent=1, default=str), "dpp paper")
    return sections


__all__ = ["FIGURES", "Section", "cycle_model_s", "figure_key", "run_paper"]
