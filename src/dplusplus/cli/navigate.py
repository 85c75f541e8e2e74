"""``dpp navigate``: a robot through an unknown (and dynamic) map, a point, the diffdrive or
(``--robot physics``) the MuJoCo robot in process."""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING

from .app import (
    MONITOR_SPEED,
    check_cells,
    check_outputs,
    check_scene_pictures,
    knowledge_files,
    load,
    planner_for,
    progress_for,
    run_with_outputs,
    write_scene_pictures,
)
from .args import DEFAULTS, BadInput, Subparsers, int_at_least, pos_float, shown, with_defaults
from .options import (
    EXIT_CODES,
    FORMATTER,
    MAP_FORMATS,
    SIZES,
    cycle,
    epilog,
    give_way,
    map_options,
    max_steps,
    outputs,
    patience,
    planner_options,
    ranger_noise,
    scenario_names,
    start_goal,
)

if TYPE_CHECKING:
    from ..navigation.frames import Observer
    from ..navigation.result import NavResult
    from ..planners.base import Planner

ROBOTS = ("point", "diffdrive", "physics")


def add_parser(sub: Subparsers) -> None:
    """Add the ``navigate`` command and its options to the ``dpp`` parser.

    Parameters
    ----------
    sub : Subparsers
        The ``dpp`` parser's subcommands; the new parser's ``func`` is :func:`run`.
    """
    sp = sub.add_parser(
        "navigate",
        help="drive a robot through an unknown (and dynamic) map",
        formatter_class=FORMATTER,
        epilog=epilog(MAP_FORMATS, SIZES, EXIT_CODES),
    )
    sp.add_argument("map", nargs="?", help="the map (optional with --scenario)")
    start_goal(sp, required=False)
    sp.add_argument(
        "--scenario",
        choices=sorted(scenario_names()),
        help="take map, start, goal, objects and settings from a shipped scenario",
    )
    planner_options(sp, sensing=True)
    sp.add_argument("--dynamic", type=int_at_least(0), metavar="N", help="add N randomly walking objects")
    sp.add_argument(
        "--dyn-speed",
        type=pos_float,
        metavar="CELLS_PER_S",
        help=shown(
            "their speed (default {dyn_speed:g} cells/s, the paper's one cell per 100 ms); "
            "objects taking more than 100 steps per robot action are refused"
        ),
    )
    sp.add_argument(
        "--dyn-push",
        choices=("wait", "shove"),
        default=DEFAULTS["dyn_push"],
        help=shown(
            "--robot physics: objects wait for the robot as for each other (wait), or are "
            "kinematic and shove it (shove) (default {dyn_push})"
        ),
    )
    sp.add_argument(
        "--seed", type=int_at_least(0), help=shown("seed for objects and sensor noise (default {seed})")
    )
    ranger_noise(sp, "--sensor ir and --robot physics")
    patience(sp)
    give_way(sp)
    sp.add_argument(
        "--robot",
        choices=ROBOTS,
        help=shown(
            "{robot} (default, 8-connected), diffdrive (the paper's robot: 4-connected, "
            "90-degree turns) or physics (that robot on wheels in MuJoCo, its IR rangers, "
            "in process; the physics extra)"
        ),
    )
    cycle(sp)
    max_steps(sp)
    outputs(sp, scene=True)
    map_options(sp)
    sp.set_defaults(func=run)


def run(a: argparse.Namespace) -> int:
    """Drive a robot through an unknown map (a file or a ``--scenario``) and write the outputs asked for.

    Scenario settings fill the options the command line left unset, then the defaults;
    size-like options are clipped to what the map can need.  ``--robot physics`` runs the
    host against the MuJoCo body, otherwise the grid simulator.

    Parameters
    ----------
    a : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The run's exit code: EXIT_OK when reached, or the code of how it ended.

    Raises
    ------
    InputError
        No map and no scenario, no start or goal, a cell off the map, or an option
        value the run cannot take.
    """
    from ..planners.registry import needs_known_map
    from ..sensing.extent import clip_count, clip_reach
    from ..sensing.noise import parse_profile
    from ..sensing.registry import make_sensor
    from ..simulation.navigate import navigate, prepare_run
    from ..simulation.scenarios import get_scenario, random_objects
    from ..world.motion import DiffDrive, PointRobot

    # Scenario values fill what the command line left unset; then the defaults.
    check_outputs(a, (("the map", a.map), ("--knowledge-in", a.knowledge_in)))
    scenario = get_scenario(a.scenario) if a.scenario else None
    sensor_given = a.sensor  # before the defaults: a physics body has its own sensors
    a = with_defaults(a, scenario.settings if scenario else {})
    if a.map:
        grid = load(a.map, a.threshold)
    elif scenario:
        grid = scenario.make_grid()
    else:
        raise BadInput("navigate: a MAP is needed (or --scenario NAME)")
    start = a.start or (scenario.start if scenario else None)
    goal = a.goal or (scenario.goal if scenario else None)
    if start is None or goal is None:
        raise BadInput("navigate: --start and --goal are needed (or --scenario NAME)")
    check_cells(grid, start=start, goal=goal)
    # One rule for every size-like option: what the map cannot need is clipped.
    w, h = grid.width, grid.height
    reach = clip_reach(a.range, w, h)
    sensor_reach = clip_reach(a.sensor_range if a.sensor_range is not None else a.range, w, h)
    lookahead = clip_count(a.lookahead, w, h) if a.lookahead is not None else None
    clearance = clip_reach(a.clearance, w, h)
    objects = scenario.make_objects() if scenario and not a.map else []
    if a.dynamic:
        taken = [c for ob in objects for c in ob.cells()]  # the scenario's own objects
        objects += random_objects(grid, a.dynamic, a.dyn_speed, a.seed, avoid=(start, goal), taken=taken)
    cycle_s = a.cycle_ms / 1000.0
    knowledge = knowledge_files(a, w, h, start, goal, keep=a.map)
    noise = parse_profile(a.ranger_noise)
    if a.robot == "physics":
        from ..system.embodied import run_embodied

        planner = _physics_planner(a, sensor_given, reach, lookahead)

        def embodied(observers: list[Observer]) -> NavResult:
            return run_embodied(
                grid,
                start,
                goal,
                planner,
                body="physics",
                clearance=clearance,
                max_steps=a.max_steps,
                objects=objects,
                seed=a.seed,
                patience=a.patience,
                give_way=a.give_way,
                wait_s=cycle_s,
                knowledge=knowledge,
                observers=observers,
                record=bool(a.animation),
                ranger_noise=noise,
                on_conflict=_say_conflict,
                objects_wait=a.dyn_push == "wait",
            )

        return run_with_outputs(
            a,
            grid,
            embodied,
            _physics_summary,
            pictures=lambda r: write_scene_pictures(a, r.body.instance, trail=r.body.true_trajectory),
            written=(("scene", a.scene_png), ("animation", a.animation)),
        )
    if a.animation or a.scene_png:
        raise BadInput(
            "navigate: --animation and --scene-png picture the MuJoCo scene: they need "
            "--robot physics (--png pictures any run)"
        )
    diffdrive = a.robot == "diffdrive"
    motion = DiffDrive(wait_s=cycle_s) if diffdrive else PointRobot(cycle_s)
    planner = planner_for(a, reach, connectivity=4 if diffdrive else a.connectivity, lookahead=lookahead)
    if a.sensor != "ir" and not noise.is_none:
        raise BadInput(
            f"navigate: --ranger-noise is for the IR rangers; --sensor {a.sensor} has none "
            "(give --sensor ir, or --robot physics)"
        )
    sensor = make_sensor(
        a.sensor, sensor_reach, a.seed, **({"ranger_noise": noise} if a.sensor == "ir" else {})
    )
    progress = progress_for(a)

    def simulated(observers: list[Observer]) -> NavResult:
        return navigate(
            grid,
            start,
            goal,
            planner,
            sensor,
            cycle_s=cycle_s,
            max_steps=a.max_steps,
            known_map=needs_known_map(a.algo),
            objects=objects,
            seed=a.seed,
            clearance=clearance,
            robot=motion,
            patience=a.patience,
            give_way=a.give_way,
            progress=progress,
            knowledge=knowledge,
            observers=observers,
            before_clock=prepare_run,
        )

    return run_with_outputs(
        a,
        grid,
        simulated,
        lambda r: _summary(r, bool(objects), a.clearance),
        speed=1.0 / cycle_s if cycle_s > 0 else MONITOR_SPEED,
    )


def _say_conflict(reason: str) -> None:
    """The one line on stderr of a run that ended ``pose_conflict`` (exit 7)."""
    print(f"dpp: navigate: pose conflict: {reason}", file=sys.stderr)


def _physics_planner(
    a: argparse.Namespace, sensor_given: str | None, reach: int, lookahead: int | None
) -> Planner:
    """``--robot physics``: its options checked, its body and pictures ready; its planner."""
    from ..planners.registry import needs_known_map
    from ..system.embodied import require_body

    if sensor_given not in (None, "ir"):
        raise BadInput(
            f"navigate: --robot physics senses with its own IR rangers; "
            f"--sensor {sensor_given} is not for it (give --sensor ir or none)"
        )
    if needs_known_map(a.algo):
        raise BadInput(
            f"navigate: {a.algo} needs the whole map in advance; a robot body knows what its sensors see"
        )
    require_body("physics")
    check_scene_pictures(a)
    return planner_for(a, reach, connectivity=4, lookahead=lookahead)


def _summary(r: NavResult, objects: bool, clearance: float) -> str:
    c = r.cycle_stats
    fm = f"{r.first_move_s * 1e3:.3f} ms" if r.first_move_s is not None else "-"
    med = f"{c['median'] * 1e6:.1f} us" if c["median"] is not None else "-"
    extra = ""
    if objects:
        extra = (
            f", {r.collisions} robot-caused and {r.object_collisions} object-caused "
            f"collisions, {r.waits} waits"
        )
    if r.min_clearance is not None and clearance:
        extra += f", min clearance {r.min_clearance:.2f}"
    return (
        f"{r.algo}: {r.status}, {r.steps} moves, length {r.length:.3f}, "
        f"{r.expanded_total} cells closed, first move {fm}, median cycle {med}, "
        f"simulated time {r.sim_time_s:.2f} s{extra}"
    )


def _physics_summary(r: NavResult) -> str:
    n = r
    assert r.body is not None
    turns = sum(x in ("left", "right") for x in n.actions or [])
    pm, pd = r.body.pose_error_final
    mm, md = r.body.pose_error_max
    return (
        f"{n.algo}: {n.status}, {n.steps} moves, {turns} turns, length {n.length:.3f}, "
        f"simulated time {n.sim_time_s:.2f} s, {n.collisions} collisions, final pose "
        f"error {pm * 1000:.0f} mm {pd:.1f} deg (max {mm * 1000:.0f} mm {md:.1f} deg)"
    )
