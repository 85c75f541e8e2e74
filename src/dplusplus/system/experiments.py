"""The paper's robot experiments (Fig. 20-27), on the grid and on the physical robot.

Each experiment is a shipped scenario run by D++ at the paper's detective
range with the paper's six IR rangers, twice: in the grid simulation
(``dpp navigate --robot diffdrive --sensor ir``) and on the physical robot
(``dpp navigate --robot physics``).  Fig. 24 is a second run given the map
the Fig. 23 run learnt (``--knowledge-in``).  :func:`run_experiments` gives
one row per experiment and robot: the measured "simulation versus real robot" gap.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

from ..planners.registry import make_planner
from ..sensing.registry import make_sensor
from ..simulation.knowledge_file import learnt_map
from ..simulation.navigate import navigate, prepare_run
from ..simulation.scenarios import get_scenario
from ..world.grid import UNKNOWN, Grid
from ..world.motion import DiffDrive
from .embodied import run_embodied

#: The robots an experiment runs on: the grid simulation and the physics body.
ROBOTS = ("diffdrive", "physics")


@dataclass(frozen=True)
class Experiment:
    """One of the paper's robot runs.

    ``after`` names the experiment whose learnt map is this one's starting knowledge.
    """

    key: str
    figure: str
    scenario: str
    range: int
    after: str | None = None

    def command(self, robot: str) -> str:
        """The ``dpp navigate`` command line of this run."""
        sensor = " --sensor ir" if robot == "diffdrive" else ""
        line = f"dpp navigate --scenario {self.scenario} --range {self.range} --robot {robot}{sensor}"
        if self.after is not None:
            line += f" --knowledge-in {self.after}-{robot}.yaml"
        elif self.key == "fig23":
            line += f" --knowledge-out {self.key}-{robot}.yaml"
        return line


EXPERIMENTS = (
    Experiment("fig22", "Fig. 20-22", "paper-robot-maze", 3),
    Experiment("fig23", "Fig. 23", "paper-robot-maze", 20),
    Experiment("fig24", "Fig. 24", "paper-robot-maze", 20, after="fig23"),
    Experiment("fig27", "Fig. 25-27", "paper-robot-dynamic", 5),
)


@dataclass
class Row:
    """One experiment on one robot."""

    key: str
    figure: str
    robot: str
    status: str
    moves: int
    turns: int
    waits: int
    time_s: float
    collisions: int
    pose_error_m: float
    pose_error_deg: float
    pose_error_max_m: float
    known_cells: int
    trajectory: list[list[int]]

    def as_dict(self) -> dict[str, Any]:
        """The row as a JSON-ready dict of its fields."""
        return asdict(self)


def _run(ex: Experiment, robot: str, knowledge: Grid | None, seed: int = 0) -> tuple[Row, Grid]:
    """One run; returns (row, the knowledge it ends with)."""
    sc = get_scenario(ex.scenario)
    grid = sc.make_grid()
    planner = make_planner("dpp", detective_range=ex.range, connectivity=4)
    objects = sc.make_objects()
    if robot == "physics":
        r = run_embodied(
            grid, sc.start, sc.goal, planner, body="physics", objects=objects, seed=seed, knowledge=knowledge
        )
        assert r.body is not None
        nav, err, worst = r, r.body.pose_error_final, r.body.pose_error_max
    else:
        nav = navigate(
            grid,
            sc.start,
            sc.goal,
            planner,
            make_sensor("ir", ex.range, seed),
            robot=DiffDrive(),
            objects=objects,
            seed=seed,
            knowledge=knowledge,
            before_clock=prepare_run,
        )
        err = worst = (0.0, 0.0)
    actions = nav.actions or []
    row = Row(
        ex.key,
        ex.figure,
        robot,
        str(nav.status),
        nav.steps,
        sum(a in ("left", "right") for a in actions),
        actions.count("wait"),
        round(float(nav.sim_time_s), 3),
        int(nav.collisions + nav.object_collisions),
        round(err[0], 4),
        round(err[1], 2),
        round(worst[0], 4),
        int((nav.knowledge != UNKNOWN).sum()),
        nav.trajectory.tolist(),
    )
    return row, learnt_map(nav.knowledge, nav.trajectory)


def run_experiments(robots: tuple[str, ...] = ROBOTS, seed: int = 0) -> list[Row]:
    """Every experiment on every robot in ``robots``, in :data:`EXPERIMENTS` order."""
    rows: list[Row] = []
    for robot in robots:
        learnt: dict[str, Grid] = {}
        for ex in EXPERIMENTS:
            row, learnt[ex.key] = _run(ex, robot, learnt[ex.after] if ex.after else None, seed)
            rows.append(row)
    order = {ex.key: i for i, ex in enumerate(EXPERIMENTS)}
    return sorted(rows, key=lambda r: (order[r.key], robots.index(r.robot)))


def table(rows: list[Row]) -> str:
    """The rows as a Markdown table (the README's and the report's)."""
    head = [
        "figure",
        "robot",
        "reached",
        "moves",
        "turns",
        "time",
        "collisions",
        "final pose error",
        "largest pose error",
    ]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        phys = r.robot == "physics"
        err = f"{r.pose_error_m * 1000:.1f} mm, {r.pose_error_deg:.1f} deg" if phys else "-"
        worst = f"{r.pose_error_max_m * 1000:.1f} mm" if phys else "-"
        lines.append(
            f"| {r.figure} | {'physics' if phys else 'grid'} | "
            f"{'yes' if r.status == 'reached' else r.status} | {r.moves} | {r.turns} | "
            f"{r.time_s:.1f} s | {r.collisions} | {err} | {worst} |"
        )
    return "\n".join(lines)


__all__ = ["EXPERIMENTS", "ROBOTS", "Experiment", "Row", "run_experiments", "table"]


def main() -> None:
    """Print the table (``python -m dplusplus.system.experiments [grid]``)."""
    import sys

    robots = ("diffdrive",) if sys.argv[1:] == ["grid"] else ROBOTS
    print(table(run_experiments(robots)))


if __name__ == "__main__":
    main()
