"""``dpp bench physics``: how fast the MuJoCo robot body simulates.

The real-time factor is simulated seconds per wall second of
:class:`~dplusplus.physics.PhysicsBody` carrying out a run's actions (the
physics steps, the 100 Hz motion layer and a reading of the six rangers
after every action, as a host takes them), rendering off:

* the paper's 7 x 6 maze (``fig20_maze.txt``, (0, 0) facing east to (6, 5)),
  with the actions D++ (R = 3, IR sensors) takes on the grid;
* a 64 x 64 map with 20 % random obstacles, corner to corner, the same way.

The actions are decided on the grid simulation (``navigate --robot
diffdrive --sensor ir``) and replayed on the body; the body's own result
(where it ended, contacts, bumps, pose error) is reported beside the speed.
Building the scene is timed apart.  Target: at least 50 x real time.
"""

from __future__ import annotations

import os
import platform
import time

from ..link.messages import Heading, Op
from ..world.grid import Grid
from ..world.io import data_path, load_map
from .common import random_grid
from .report import BenchContext, Row, SuiteResult, Target, markdown_table

TARGET_RTF = 50.0
_OPS = {"forward": Op.FORWARD, "left": Op.LEFT, "right": Op.RIGHT}


def grid_actions(
    grid: Grid, start: tuple[int, int], goal: tuple[int, int], heading: str, r: int = 3
) -> tuple[list[str], str, tuple[int, int]]:
    """D++ (range ``r``) with IR sensors on the grid: its actions, status and last cell."""
    from ..planners.dpp import DPlusPlus
    from ..sensing.ir import IRSensor
    from ..simulation.navigate import navigate, prepare_run
    from ..world.motion import DiffDrive

    res = navigate(
        grid,
        start,
        goal,
        DPlusPlus(r, connectivity=4),
        IRSensor(),
        robot=DiffDrive(heading=heading),
        before_clock=prepare_run,
    )
    last = tuple(int(v) for v in res.trajectory[-1])
    return [a for a in (res.actions or []) if a != "wait"], str(res.status), (last[0], last[1])


def cell_after(start: tuple[int, int], heading: str, actions: list[str]) -> tuple[int, int]:
    """The grid robot's cell after ``actions`` from ``start`` facing ``heading``."""
    from ..world.motion import DiffDrive

    motion, here = DiffDrive(heading=heading), start
    for a in actions:
        here = motion.apply(a, here, here)
    return here


def replay(grid: Grid, start: tuple[int, int], heading: str, actions: list[str]) -> Row:
    """Carry ``actions`` out on a fresh physics body; speed and outcome."""
    from ..physics import PhysicsBody

    t0 = time.perf_counter()
    body = PhysicsBody(grid, start[0], start[1], Heading[heading])
    build = time.perf_counter() - t0
    cpu0, t0 = time.process_time(), time.perf_counter()
    for a in actions:
        body.start(_OPS[a], 0.0)
        body.done(0.0)
        body.ranges_mm()
    wall, cpu = time.perf_counter() - t0, time.process_time() - cpu0
    rep = body.report()
    return {
        "actions": len(actions),
        "sim_s": round(body.sim_time, 3),
        "wall_s": round(wall, 4),
        "cpu_s": round(cpu, 4),
        "rtf": body.sim_time / wall,
        "rtf_cpu": body.sim_time / cpu,
        "build_s": round(build, 4),
        "geoms": int(body.model.ngeom),
        "end_cell": [body.x, body.y],
        "collisions": body.collisions,
        "object_contacts": body.contacts["object"],
        "bumps": body.bumps,
        "pose_error_max_m": rep["pose_error_max"]["m"],
        "pose_error_max_deg": rep["pose_error_max"]["deg"],
        "mujoco": rep["mujoco"],
    }


def _commit() -> str:
    """The source tree's git commit (short), or "unknown" outside a checkout."""
    import subprocess
    from pathlib import Path

    try:
        out = subprocess.run(
            ["git", "-C", str(Path(__file__).resolve().parent), "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            timeout=10,
            check=False,
        )
    except OSError:
        return "unknown"
    return out.stdout.strip() or "unknown"


def run(ctx: BenchContext) -> SuiteResult:
    """Measure the MuJoCo body's real-time factor replaying the grid robot's actions on the maze and a 64x64
    map.

    The best of the repeats is kept, with the machine's load average beside it.

    Parameters
    ----------
    ctx : BenchContext
        ``--quick``, the output folder, workers and progress bars.

    Returns
    -------
    SuiteResult
        The rows, the Markdown table, the targets and the plots.
    """
    from ..physics._mujoco import load_mujoco

    load_mujoco()  # one line naming the extra when it is missing
    maze = load_map(data_path("fig20_maze.txt"))
    big = random_grid(64, 0.2, seed=1)
    cases = [("fig20 maze 7x6", maze, (0, 0), (6, 5), "E"), ("random 64x64", big, (1, 62), (62, 1), "E")]
    rows, targets = [], []
    load_before = os.getloadavg()
    for name, grid, start, goal, heading in cases:
        actions, status, last = grid_actions(grid, start, goal, heading)
        if ctx.quick:
            actions = actions[:60]
            last = cell_after(start, heading, actions)  # where the grid robot was then
        replay(grid, start, heading, actions[:2])  # loads MuJoCo's code: not timed
        reps = [replay(grid, start, heading, actions) for _ in range(1 if ctx.quick else 3)]
        best = max(reps, key=lambda r: r["rtf"])
        rows.append(
            {
                "case": name,
                "map": f"{grid.width}x{grid.height}",
                "start": list(start),
                "goal": list(goal),
                "grid_status": status,
                "grid_end": list(last),
                "runs": len(reps),
                **best,
                "rtf_median": sorted(r["rtf"] for r in reps)[len(reps) // 2],
            }
        )
        targets.append(
            Target(
                f"{name}: >= {TARGET_RTF:g}x real time",
                best["rtf"] >= TARGET_RTF,
                f"{best['rtf']:.0f}x",
                f"{best['sim_s']:.1f} s simulated in {best['wall_s']:.2f} s wall, best of {len(reps)}",
            )
        )
    load_after = os.getloadavg()
    table = markdown_table(
        [
            "case",
            "actions",
            "sim s",
            "wall s",
            "RTF (wall)",
            "RTF (CPU)",
            "scene build s",
            "geoms",
            "grid end",
            "body end",
            "collisions",
            "bumps",
            "max pose error",
        ],
        [
            [
                r["case"],
                r["actions"],
                f"{r['sim_s']:.1f}",
                f"{r['wall_s']:.3f}",
                f"{r['rtf']:.0f}x",
                f"{r['rtf_cpu']:.0f}x",
                f"{r['build_s']:.3f}",
                r["geoms"],
                tuple(r["grid_end"]),
                tuple(r["end_cell"]),
                r["collisions"],
                r["bumps"],
                f"{r['pose_error_max_m'] * 1000:.1f} mm / {r['pose_error_max_deg']:.2f} deg",
            ]
            for r in rows
        ],
    )
    commit = _commit()
    loads = (
        f"commit {commit}, {platform.machine()} {platform.platform()}, Python "
        f"{platform.python_version()}, MuJoCo {rows[0]['mujoco']}; load average "
        f"{load_before[0]:.2f} before, {load_after[0]:.2f} after, on {os.cpu_count()} CPUs. "
        f"RTF (wall): simulated s per wall s, best of the runs; RTF (CPU): per CPU s of this "
        f"process (the machine's load does not enter it)."
    )
    return SuiteResult(
        "physics",
        rows,
        table + f"\n\n{loads}",
        targets,
        extra={"loadavg_before": load_before, "loadavg_after": load_after, "commit": commit},
    )
