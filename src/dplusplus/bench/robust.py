"""``dpp bench robust``: the robot half under ranger noise.

D++ (R = 3, 4-connected) drives a robot body through the robot's firmware on
maps it does not know, with its six Sharp rangers at four noise levels
(:mod:`dplusplus.sensing.noise`): ``none``, ``sharp`` (the datasheets'
model), ``sharp:scale=2`` and ``sharp:scale=4`` (twice and four times its
voltage noise and event rates).  The bodies:

* ``grid``: the whole-cell grid body, the Python firmware over the link in
  process (:func:`~dplusplus.system.embodied.run_embodied`);
* ``physics``: the MuJoCo body the same way (the ``physics`` extra; its rows
  are left out, with a note, without it);
* ``simavr``: the firmware image in simavr's core with the wheel-level grid
  body (``dpp robot-sim --firmware`` and the host over its pseudo-terminal);
  it runs in real time, so it takes the paper's maze only and few seeds, and
  only where avr-gcc and simavr are installed
  (:func:`dplusplus.system.hil.tools_missing`).

The problems are the paper's maze (scenario ``paper-robot-maze``) and
12 x 10-cell crops of three Moving AI maps (a maze, rooms, an arena), each
from its first free cell to the free cell furthest from it on foot; the crops
are left out, with a note, without the data.

Per body and noise level, over the seeded runs: how many reached the goal
(the host said so and the body's true cell is the goal); *false reached* (the
host said reached while the body's true cell is not the goal); the collisions the robot caused; the final map's *false walls*
(believed BLOCKED, truly free) and *missed walls* (believed FREE, truly
blocked); moves and simulated time against the noise-free run of the same
problem and seed; the physics body's worst pose error.

Targets: no false reached anywhere; at the Sharp profile 100 % reached and
no robot collisions on every body; at twice its noise at least 95 % reached.
Four times the noise is reported without a target.
"""

from __future__ import annotations

import json
import math
import os
import select
import subprocess
import sys
import time
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..world.grid import BLOCKED, FREE, Grid
from .common import available, movingai_dir, movingai_missing
from .report import BenchContext, Row, SuiteResult, Target, markdown_table

if TYPE_CHECKING:
    from ..navigation.result import NavResult

#: The noise levels, mildest first (``--ranger-noise`` profiles).
NOISES = ("none", "sharp", "sharp:scale=2", "sharp:scale=4")
#: The bodies, in the table's order.
BODIES = ("grid", "physics", "simavr")
#: D++'s range and connectivity: the paper's robot.
RANGE, CONNECTIVITY = 3, 4
#: Seeds per problem and noise level (full, --quick); simavr's runs are in real time.
SEEDS, QUICK_SEEDS = 5, 2
HIL_SEEDS, QUICK_HIL_SEEDS = 2, 1
#: A crop's size, cells, and the maps it is taken from: (path under the data folder, origin).
CROP_W, CROP_H = 12, 10
CROPS = (
    ("mapf/maze-32-32-2.map", (1, 1)),
    ("mapf/room-64-64-16.map", (10, 10)),
    ("dao/arena.map", (10, 10)),
)
#: Reached at twice the Sharp profile's noise: the least share, %.
TARGET_REACHED_2X_PCT = 95.0
#: How long the harness may take to print its pseudo-terminal, and a run over it, s.
HIL_START_S, HIL_RUN_S = 240.0, 600.0


@dataclass(frozen=True)
class Problem:
    """One navigation problem: the true map, start, goal and starting heading."""

    name: str
    grid: Grid
    start: tuple[int, int]
    goal: tuple[int, int]
    heading: str = "E"
    path: Path | None = None  # a map file of it, for the firmware's robot-sim


@dataclass(frozen=True)
class Outcome:
    """What one run tells the suite: the host's verdict and the simulator's truth."""

    status: str
    steps: int
    sim_time_s: float
    collisions: int
    true_cell: tuple[int, int]
    knowledge: NDArray[np.uint8]
    pose_error_m: float = 0.0
    pose_error_deg: float = 0.0


def paper_maze() -> Problem:
    """The paper's 7 x 6 maze (scenario ``paper-robot-maze``)."""
    from ..simulation.scenarios import get_scenario
    from ..world.io import data_path

    sc = get_scenario("paper-robot-maze")
    return Problem("paper maze 7x6", sc.make_grid(), sc.start, sc.goal, "E", data_path("fig20_maze.txt"))


def _far_cell(state: NDArray[np.uint8], start: tuple[int, int]) -> tuple[int, int]:
    """The free cell furthest on foot (4-connected) from ``start``; the last such in BFS order."""
    h, w = state.shape
    dist = np.full((h, w), -1, dtype=np.int64)
    dist[start[1], start[0]] = 0
    queue, last = deque([start]), start
    while queue:
        x, y = last = queue.popleft()
        for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            nx, ny = x + dx, y + dy
            if 0 <= nx < w and 0 <= ny < h and state[ny, nx] == FREE and dist[ny, nx] < 0:
                dist[ny, nx] = dist[y, x] + 1
                queue.append((nx, ny))
    return last


def crop_problem(root: Path, rel: str, origin: tuple[int, int]) -> Problem:
    """A :data:`CROP_W` x :data:`CROP_H` window of the Moving AI map ``root / rel`` at ``origin``:
    from its first free cell (row by row) to the free cell furthest from it.

    Raises
    ------
    ValueError
        If the window's start and goal are not connected (4-connected A* says so) or it has
        fewer than two free cells.
    """
    from ..planners.optimal import GridSearch
    from ..world.io import load_map

    whole = load_map(root / rel)
    x0, y0 = origin
    state = np.ascontiguousarray(whole.state[y0 : y0 + CROP_H, x0 : x0 + CROP_W], dtype=np.uint8)
    free = np.argwhere(state == FREE)
    if len(free) < 2:
        raise ValueError(f"{rel} at {origin}: fewer than two free cells")
    start = (int(free[0][1]), int(free[0][0]))
    goal = _far_cell(state, start)
    path, _ = GridSearch(connectivity=CONNECTIVITY).search(state, start, goal)
    if path is None or goal == start:
        raise ValueError(f"{rel} at {origin}: no start and goal connected")
    stem = Path(rel).stem
    return Problem(f"{stem} {CROP_W}x{CROP_H}@{x0},{y0}", Grid(state, name=stem), start, goal)


def problems(notes: list[str]) -> list[Problem]:
    """The paper's maze and, with the Moving AI data, the crops (else a note says why not)."""
    out = [paper_maze()]
    root = movingai_dir()
    if root is None:
        notes.append(f"Moving AI crops left out: {movingai_missing()}")
        return out
    for rel, origin in CROPS:
        if not (root / rel).is_file():
            notes.append(f"crop left out: no {rel} under {root}")
            continue
        out.append(crop_problem(root, rel, origin))
    return out


def cell_of(x_m: float, y_m: float, cell_mm: int = 300) -> tuple[int, int]:
    """The cell a true pose (the physics scene's metres: y up, rows below 0) is in."""
    c = cell_mm / 1000.0
    return math.floor(x_m / c), math.floor(-y_m / c)


def outcome_of(result: NavResult, cell_mm: int = 300) -> Outcome:
    """An :class:`Outcome` of a run in process (a :class:`~dplusplus.navigation.result.NavResult`
    with its body's report).

    The true cell is the body's own at the end when the report holds the body, else its last
    true pose sampled (the one taken at the final STOP).
    """
    from ..system.embodied import true_pose

    assert result.body is not None, "a run with a simulated body"
    body = result.body
    x_m, y_m = true_pose(body.instance)[:2] if body.instance is not None else body.true_trajectory[-1][:2]
    return Outcome(
        status=str(result.status),
        steps=result.steps,
        sim_time_s=float(result.sim_time_s),
        collisions=int(result.collisions),
        true_cell=cell_of(x_m, y_m, cell_mm),
        knowledge=np.asarray(result.knowledge, dtype=np.uint8),
        pose_error_m=float(body.pose_error_max[0]),
        pose_error_deg=float(body.pose_error_max[1]),
    )


def score(problem: Problem, body: str, noise: str, seed: int, out: Outcome, wall_s: float = 0.0) -> Row:
    """One run's row: the host's verdict against the truth."""
    truth = problem.grid.state
    know = out.knowledge
    said = out.status == "reached"
    at_goal = tuple(out.true_cell) == tuple(problem.goal)
    return {
        "body": body,
        "noise": noise,
        "problem": problem.name,
        "seed": seed,
        "start": list(problem.start),
        "goal": list(problem.goal),
        "status": out.status,
        # reached counts the body truly at the goal; the host's word alone is not a reach
        "reached": said and at_goal,
        "true_cell": list(out.true_cell),
        # the host's word against the body's true cell: a wrong "reached" is the worst outcome
        "false_reached": said and not at_goal,
        "collisions": out.collisions,
        "false_walls": int(np.count_nonzero((know == BLOCKED) & (truth == FREE))),
        "missed_walls": int(np.count_nonzero((know == FREE) & (truth != FREE))),
        "moves": out.steps,
        "sim_time_s": round(out.sim_time_s, 3),
        "pose_error_max_m": round(out.pose_error_m, 6),
        "pose_error_max_deg": round(out.pose_error_deg, 4),
        "wall_s": round(wall_s, 3),
    }


def run_in_process(problem: Problem, body: str, noise: str, seed: int) -> Row:
    """One run of the grid or physics body in process."""
    from ..planners.dpp import DPlusPlus
    from ..sensing.noise import parse_profile
    from ..system.embodied import run_embodied

    t0 = time.perf_counter()
    res = run_embodied(
        problem.grid,
        problem.start,
        problem.goal,
        DPlusPlus(RANGE, connectivity=CONNECTIVITY),
        body=body,
        heading=problem.heading,
        seed=seed,
        ranger_noise=parse_profile(noise),
        progress=False,
    )
    return score(problem, body, noise, seed, outcome_of(res), time.perf_counter() - t0)


def firmware_image(notes: list[str]) -> Path | None:
    """The firmware image, built by ``make -C firmware`` of this checkout; None with a note
    when the tools, the checkout's firmware folder or the build is missing."""
    from ..system.hil import tools_missing

    missing = tools_missing()
    if missing:
        notes.append(f"simavr rows left out: missing {', '.join(missing)}")
        return None
    fw = Path(__file__).resolve().parents[3] / "firmware"
    if not (fw / "Makefile").is_file():
        notes.append(f"simavr rows left out: no firmware folder at {fw} (a source checkout has it)")
        return None
    made = subprocess.run(["make", "-C", str(fw)], capture_output=True, text=True, timeout=600, check=False)
    elf = fw / "build" / "dpp_robot.elf"
    if made.returncode != 0 or not elf.is_file():
        tail = (made.stderr.strip().splitlines() or ["no output"])[-1]
        notes.append(f"simavr rows left out: make -C firmware failed: {tail[:200]}")
        return None
    return elf


def run_simavr(problem: Problem, noise: str, seed: int, elf: Path) -> Row:
    """One run of the firmware image in simavr: ``dpp robot-sim --firmware`` in a child
    process (the harness and its body), the host here over its pseudo-terminal."""
    from ..planners.dpp import DPlusPlus
    from ..system.host import drive

    assert problem.path is not None, "the firmware's robot-sim reads the map from a file"
    env = dict(os.environ)
    # the child imports this very package, wherever it was imported from
    pkg_root = str(Path(__file__).resolve().parents[2])
    env["PYTHONPATH"] = os.pathsep.join([pkg_root, *filter(None, [env.get("PYTHONPATH")])])
    argv = [sys.executable, "-m", "dplusplus.cli", "robot-sim", str(problem.path)]
    argv += ["--start", f"{problem.start[0]},{problem.start[1]}", "--heading", problem.heading]
    argv += ["--pty", "--firmware", str(elf), "--seed", str(seed), "--ranger-noise", noise]
    t0 = time.perf_counter()
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        assert proc.stdout is not None
        ready, _, _ = select.select([proc.stdout], [], [], HIL_START_S)
        if not ready:
            raise RuntimeError("robot-sim --firmware printed no port")
        port = proc.stdout.readline().strip()
        res = drive(
            port,
            (problem.grid.width, problem.grid.height),
            problem.start,
            problem.goal,
            problem.heading,
            DPlusPlus(RANGE, connectivity=CONNECTIVITY),
        )
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
    lines = out.strip().splitlines()
    if proc.returncode != 0 or not lines:
        raise RuntimeError(f"robot-sim --firmware ended {proc.returncode}: {err.strip()[-200:]}")
    summary = json.loads(lines[-1])
    cell = summary["pose"]["cell"]
    got = Outcome(
        status=str(res.status),
        steps=res.steps,
        sim_time_s=float(res.sim_time_s),
        # the body's own count: it knows what the robot hit, the host only what it was told
        collisions=int(summary["collisions"]),
        true_cell=(int(cell[0]), int(cell[1])),
        knowledge=np.asarray(res.knowledge, dtype=np.uint8),
    )
    return score(problem, "simavr", noise, seed, got, time.perf_counter() - t0)


def add_clean_ratios(rows: list[Row]) -> None:
    """Each run's moves and simulated time over those of the noise-free run of the same body,
    problem and seed (None where either did not reach)."""
    clean = {(r["body"], r["problem"], r["seed"]): r for r in rows if r["noise"] == "none"}
    for r in rows:
        ref = clean.get((r["body"], r["problem"], r["seed"]))
        ok = ref is not None and r["reached"] and ref["reached"] and ref["moves"] > 0
        r["moves_vs_clean"] = round(r["moves"] / ref["moves"], 4) if ok and ref else None
        r["time_vs_clean"] = (
            round(r["sim_time_s"] / ref["sim_time_s"], 4) if ok and ref and ref["sim_time_s"] > 0 else None
        )


def summarise(rows: Sequence[Row]) -> list[Row]:
    """One line per body and noise level, in the table's order."""
    out = []
    for body in BODIES:
        for noise in NOISES:
            rs = [r for r in rows if r["body"] == body and r["noise"] == noise]
            if not rs:
                continue
            reached = sum(bool(r["reached"]) for r in rs)
            moves = [r["moves_vs_clean"] for r in rs if r.get("moves_vs_clean") is not None]
            times = [r["time_vs_clean"] for r in rs if r.get("time_vs_clean") is not None]
            out.append(
                {
                    "body": body,
                    "noise": noise,
                    "runs": len(rs),
                    "problems": len({r["problem"] for r in rs}),
                    "reached": reached,
                    "reached_pct": 100.0 * reached / len(rs),
                    "false_reached": sum(bool(r["false_reached"]) for r in rs),
                    "collisions": sum(int(r["collisions"]) for r in rs),
                    "false_walls": sum(int(r["false_walls"]) for r in rs),
                    "missed_walls": sum(int(r["missed_walls"]) for r in rs),
                    "moves_vs_clean": float(np.mean(moves)) if moves else None,
                    "time_vs_clean": float(np.mean(times)) if times else None,
                    "pose_error_max_m": max(float(r["pose_error_max_m"]) for r in rs),
                    "pose_error_max_deg": max(float(r["pose_error_max_deg"]) for r in rs),
                }
            )
    return out


def check_targets(rows: Sequence[Row], summary: Sequence[Row]) -> list[Target]:
    """The suite's targets over the runs ``rows`` and their ``summary``."""
    bad = [r for r in rows if r["false_reached"]]
    where = "; ".join(
        f"{r['body']} {r['noise']} {r['problem']} seed {r['seed']}: at {tuple(r['true_cell'])}"
        for r in bad[:4]
    )
    targets = [
        Target(
            "no false reached",
            not bad,
            f"{len(bad)} of {len(rows)} runs",
            where + (f"; {len(bad) - 4} more" if len(bad) > 4 else ""),
        )
    ]
    for s in summary:
        level, body = s["noise"], s["body"]
        pct = f"{s['reached']} of {s['runs']} ({s['reached_pct']:.0f} %)"
        if level == "sharp":
            targets.append(Target(f"{body}, sharp: 100 % reached", s["reached"] == s["runs"], pct))
            targets.append(
                Target(f"{body}, sharp: 0 robot collisions", s["collisions"] == 0, str(s["collisions"]))
            )
        elif level == "sharp:scale=2":
            targets.append(
                Target(
                    f"{body}, sharp:scale=2: >= {TARGET_REACHED_2X_PCT:g} % reached",
                    s["reached_pct"] >= TARGET_REACHED_2X_PCT,
                    pct,
                )
            )
    return targets


def _ratio(v: float | None) -> str:
    return "-" if v is None else f"{v:.2f}x"


def table(summary: Sequence[Row]) -> str:
    """The Markdown table: one line per body and noise level."""
    headers = [
        "body",
        "noise",
        "runs",
        "reached",
        "false reached",
        "collisions",
        "false walls",
        "missed walls",
        "moves vs clean",
        "time vs clean",
        "max pose error",
    ]
    lines = [
        [
            s["body"],
            s["noise"],
            f"{s['runs']} ({s['problems']} maps)",
            f"{s['reached']} ({s['reached_pct']:.0f} %)",
            s["false_reached"],
            s["collisions"],
            s["false_walls"],
            s["missed_walls"],
            _ratio(s["moves_vs_clean"]),
            _ratio(s["time_vs_clean"]),
            (
                f"{s['pose_error_max_m'] * 1000:.1f} mm / {s['pose_error_max_deg']:.2f} deg"
                if s["body"] == "physics"
                else "-"
            ),
        ]
        for s in summary
    ]
    return markdown_table(headers, lines)


def run_suite(ctx: BenchContext, bodies: Sequence[str] = BODIES) -> SuiteResult:
    """The suite over ``bodies`` (a subset of :data:`BODIES`; the tests take the grid body alone)."""
    notes: list[str] = []
    probs = problems(notes)
    seeds = range(QUICK_SEEDS if ctx.quick else SEEDS)
    kept = []
    for body in bodies:
        if body == "physics" and not available("mujoco"):
            notes.append("physics rows left out: the physics extra (mujoco) is not installed")
            continue
        kept.append(body)
    rows: list[Row] = []
    t0 = time.perf_counter()
    for body in kept:
        if body == "simavr":
            elf = firmware_image(notes)
            if elf is None:
                continue
            hil_seeds = range(QUICK_HIL_SEEDS if ctx.quick else HIL_SEEDS)
            # real time: the paper's maze alone
            rows += [run_simavr(probs[0], n, s, elf) for n in NOISES for s in hil_seeds]
            continue
        rows += [run_in_process(p, body, n, s) for p in probs for n in NOISES for s in seeds]
    wall = time.perf_counter() - t0
    add_clean_ratios(rows)
    summary = summarise(rows)
    targets = check_targets(rows, summary)
    text = table(summary)
    text += (
        f"\n\nD++ R = {RANGE}, {CONNECTIVITY}-connected; problems: "
        + ", ".join(f"{p.name} {p.start}->{p.goal}" for p in probs)
        + f" (simavr: {probs[0].name} only); runs took {wall:.0f} s wall. "
        "False walls: believed blocked, truly free; missed walls: believed free, truly blocked "
        "(summed over the runs, at their end). Moves and time vs clean: mean over the runs "
        "that reached, against the noise-free run of the same body, problem and seed."
    )
    if notes:
        text += "\n\n" + "\n".join(f"Note: {n}." for n in notes)
    return SuiteResult(
        "robust",
        rows,
        text,
        targets,
        extra={"summary": summary, "notes": notes, "wall_s": round(wall, 1)},
    )


def run(ctx: BenchContext) -> SuiteResult:
    """Drive D++ through the firmware at every noise level on every body of ``BODIES``.

    A body whose extra or tool is missing has its rows left out, with a note.

    Parameters
    ----------
    ctx : BenchContext
        ``--quick``, the output folder, workers and progress bars.

    Returns
    -------
    SuiteResult
        The rows, the Markdown table, the targets and the plots.
    """
    return run_suite(ctx)
