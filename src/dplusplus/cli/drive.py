"""``dpp drive`` (the host, over a serial link) and ``dpp robot-sim`` (a simulated robot on a
pty or a TCP socket for it)."""

from __future__ import annotations

import argparse
import sys
from functools import partial
from typing import TYPE_CHECKING

from .app import (
    check_cells,
    check_outputs,
    check_scene_pictures,
    knowledge_files,
    load,
    planner_for,
    run_with_outputs,
    write_scene_pictures,
)
from .args import DEFAULTS, BadInput, Subparsers, int_at_least, nonneg_float, pos_float, shown, size
from .options import (
    EXIT_CODES,
    FORMATTER,
    MAP_FORMATS,
    baud,
    cell_option,
    epilog,
    heading,
    link_port,
    map_options,
    max_steps,
    outputs,
    planner_options,
    ranger_noise,
)
from .ros2 import ros_names, ros_options, stop_on_signals

if TYPE_CHECKING:
    from ..link.signing import Signer
    from ..navigation.frames import Observer
    from ..navigation.result import NavResult

FAULTS_HELP = (
    "faults on both directions, seeded: drop=P (a frame loses one byte), "
    "flip=P (per byte, one bit flipped), dup=P (a frame sent twice), "
    "delay=S (up to S s late, in order), outage=D@T (D s of silence from T s "
    "after the host's first byte; repeatable); on the robot's input only: cut=T (it hears "
    "nothing from T s on), flood=B (B garbage bytes a second), echo=T (from T s on the line "
    "loops the host's bytes back); e.g. drop=0.1,flip=0.01,outage=3@20"
)
ROBOT_SIM_OUTPUT = """\
It prints the device path (--pty) or socket://HOST:PORT (--listen) as its first
line, serves one host at a time, and ends when the host has sent STOP and closed
the line, or on SIGTERM/SIGINT; it then prints one JSON line (the commands it
executed, collisions, pose, state, watchdog stops, link counters)."""


def add_parser(sub: Subparsers) -> None:
    """``robot-sim``, then ``drive``."""
    _add_robot_sim_parser(sub)
    _add_drive_parser(sub)


def _add_robot_sim_parser(sub: Subparsers) -> None:
    sp = sub.add_parser(
        "robot-sim",
        help="a simulated robot on a pty or a TCP socket (for dpp drive)",
        formatter_class=FORMATTER,
        epilog=epilog(MAP_FORMATS, ROBOT_SIM_OUTPUT),
    )
    sp.add_argument("map")
    cell_option(sp, "--start", required=True)
    heading(sp)
    where = sp.add_mutually_exclusive_group(required=True)
    where.add_argument("--pty", action="store_true", help="create a pseudo-terminal pair")
    where.add_argument(
        "--listen",
        metavar="HOST:PORT",
        help="serve on TCP (HOST defaults to 127.0.0.1; port 0 picks a free one)",
    )
    where.add_argument(
        "--ros2",
        action="store_true",
        help="be a ROS 2 robot instead (extra [ros2]): cmd_vel in; odom, /tf, scan (and map) out",
    )
    baud(sp)
    sp.add_argument("--faults", metavar="SPEC", help=FAULTS_HELP)
    key_file(sp)
    sp.add_argument(
        "--seed",
        type=int_at_least(0),
        default=DEFAULTS["seed"],
        help=shown("seeds the faults and the rangers' noise (default {seed})"),
    )
    ranger_noise(sp, "the simulated robot (with --firmware: without the ADC step, the firmware's own)")
    sp.add_argument(
        "--turn-s",
        type=pos_float,
        default=DEFAULTS["turn_s"],
        help=shown("a 90-degree turn, s (default {turn_s:g})"),
    )
    sp.add_argument(
        "--forward-s",
        type=pos_float,
        default=DEFAULTS["forward_s"],
        help=shown("one cell forward, s (default {forward_s:g})"),
    )
    sp.add_argument(
        "--watchdog",
        type=pos_float,
        default=DEFAULTS["watchdog"],
        help=shown("stop after this many seconds without a valid frame (default {watchdog:.1f})"),
    )
    sp.add_argument(
        "--firmware",
        metavar="ELF",
        help="run this firmware image in simavr "
        "(firmware/build/dpp_robot.elf, from make -C firmware) instead of the "
        "Python robot; the motion times and the watchdog are then the firmware's",
    )
    sp.add_argument(
        "--body",
        choices=("grid", "physics"),
        default=DEFAULTS["body"],
        help=shown(
            "{body}: whole cells, exact (default); physics: the MuJoCo robot, real time "
            "(the physics extra; see docs/physics.md)"
        ),
    )
    sp.add_argument(
        "--animation",
        metavar="FILE.gif|.mp4",
        help="--body physics: the robot's run, written when robot-sim ends (as navigate's --animation)",
    )
    sp.add_argument(
        "--scene-png",
        metavar="FILE.png",
        help="--body physics: the scene when robot-sim ends, from above and at an angle",
    )
    sp.add_argument(
        "--ros2-map",
        choices=("none", "true", "built"),
        default="none",
        help="--ros2: publish map: none (default), the true map, or the one its scans build",
    )
    sp.add_argument("--beams", type=int_at_least(3), default=180, help="--ros2: lidar beams (default 180)")
    sp.add_argument(
        "--scan-range", type=pos_float, metavar="M", help="--ros2: lidar range (default 20 cells)"
    )
    sp.add_argument("--stamped", action="store_true", help="--ros2: cmd_vel is TwistStamped")
    ros_options(sp)
    map_options(sp, connectivity=False)
    sp.set_defaults(func=run_robot_sim)


def key_file(sp: argparse.ArgumentParser) -> None:
    """``--key-file FILE``: sign the link (docs/protocol.md 4.6)."""
    sp.add_argument(
        "--key-file",
        metavar="FILE",
        help="sign every frame with the shared key in FILE (hex, 16 bytes or more) and refuse "
        "unsigned frames; both ends need the same key (docs/protocol.md 4.6)",
    )


def key_of(a: argparse.Namespace) -> bytes | None:
    """The shared key in ``--key-file`` (None without)."""
    if not a.key_file:
        return None
    from ..link.signing import read_key

    try:
        with open(a.key_file, encoding="ascii") as f:
            return read_key(f.read())
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise BadInput(f"--key-file {a.key_file}: {getattr(exc, 'strerror', None) or exc}") from None


def signer_of(a: argparse.Namespace, *, clock: bool) -> Signer | None:
    """The link's :class:`~dplusplus.link.signing.Signer` for ``--key-file`` (None without)."""
    key = key_of(a)
    if key is None:
        return None
    import time

    from ..link.signing import Signer

    return Signer(key, wall_clock=time.time if clock else None)


def _add_drive_parser(sub: Subparsers) -> None:
    sp = sub.add_parser(
        "drive",
        help="drive a robot (or dpp robot-sim) over a serial link",
        formatter_class=FORMATTER,
        epilog=EXIT_CODES,
    )
    link_port(sp)
    sp.add_argument("--size", type=size, required=True, metavar="WxH", help="the map's size, cells")
    cell_option(sp, "--start", required=True)
    heading(sp)
    cell_option(sp, "--goal", required=True)
    planner_options(sp, sensing=False)
    baud(sp)
    sp.add_argument(
        "--link-timeout",
        type=pos_float,
        default=DEFAULTS["link_timeout"],
        metavar="S",
        help=shown(
            "seconds a request (HELLO, command, keep-alive PING) may go unanswered, or the line "
            "stay silent, before the link is lost, exit 6 (default {link_timeout:g})"
        ),
    )
    max_steps(sp)
    key_file(sp)
    sp.add_argument(
        "--range-tolerance",
        type=nonneg_float,
        default=DEFAULTS["range_tolerance"],
        metavar="CM",
        help=shown(
            "expert override, no longer needed: widens the occupancy grid's hit region "
            "(how far a reading may be from the cell entry it names) beyond its own 5 cm, "
            "which covers the firmware's ADC and a robot on wheels off its cell's centre "
            "(default {range_tolerance:g}: no widening; docs/physical-robot.md)"
        ),
    )
    outputs(sp)
    sp.set_defaults(func=run)


def run(a: argparse.Namespace) -> int:
    """``dpp drive``."""
    from ..planners.registry import needs_known_map
    from ..sensing.extent import clip_reach
    from ..system.host import drive
    from ..world.grid import Grid

    check_outputs(a, (("--knowledge-in", a.knowledge_in),))
    w, h = a.size
    grid = Grid.empty(w, h)
    check_cells(grid, start=a.start, goal=a.goal)
    if needs_known_map(a.algo):
        raise BadInput(f"drive: {a.algo} needs the whole map in advance; the host knows only its size")
    knowledge = knowledge_files(a, w, h, a.start, a.goal)
    planner = planner_for(a, clip_reach(a.range, w, h), mark_old=DEFAULTS["mark_old"])
    signer = signer_of(a, clock=True)

    def over_the_link(observers: list[Observer]) -> NavResult:
        return drive(
            a.port,
            (w, h),
            a.start,
            a.goal,
            a.heading,
            planner,
            clearance=clip_reach(a.clearance, w, h),
            baud=a.baud,
            link_timeout=a.link_timeout,
            max_steps=a.max_steps,
            knowledge=knowledge,
            range_tolerance_cm=a.range_tolerance,
            observers=observers,
            on_conflict=_say_conflict,
            signer=signer,
        )

    return run_with_outputs(a, grid, over_the_link, _summary, true_map=False)


def run_ros2_robot(a: argparse.Namespace) -> int:
    """``dpp robot-sim MAP --ros2``: the grid robot as a ROS 2 robot."""
    if a.body != "grid" or a.firmware or a.faults:
        raise BadInput(
            "robot-sim --ros2 simulates the grid body: without --body physics, --firmware, --faults"
        )
    from ..ros.participant import Participant
    from ..ros.robot import RobotOptions, RosRobot

    grid = load(a.map, a.threshold)
    check_cells(grid, start=a.start)
    names = ros_names(a, "dpp_robot_sim")
    options = RobotOptions(beams=a.beams, scan_range=a.scan_range, stamped=a.stamped, map_mode=a.ros2_map)
    options.check()
    heading_deg = {"E": 0.0, "N": 90.0, "W": 180.0, "S": 270.0}[a.heading]
    with Participant(
        names["name"], names["namespace"], loopback=a.loopback, distro=a.distro, remaps=names["remaps"]
    ) as participant:
        robot = RosRobot(participant, grid, a.start, heading_deg, options)
        print(
            f"dpp robot-sim: ROS 2 robot {participant.namespace.rstrip('/')}/{participant.name} on "
            f"domain {participant.domain_id} at cell {a.start[0]},{a.start[1]}",
            flush=True,
        )
        robot.run(stop_on_signals(), a.duration)
    return 0


def _say_conflict(reason: str) -> None:
    """The one line on stderr of a run that ended ``pose_conflict`` (exit 7)."""
    print(f"dpp: drive: pose conflict: {reason}", file=sys.stderr)


def _summary(r: NavResult) -> str:
    n, link = r, r.link
    assert link is not None  # a run over the link
    where = ""
    if r.robot is not None:
        where = f", robot last at ({r.robot['cell'][0]}, {r.robot['cell'][1]}) facing {r.robot['heading']}"
    return (
        f"{n.algo}: {n.status}, {n.steps} moves, {len(n.actions or [])} actions, "
        f"{link['frames_sent']} frames sent, {link['retransmissions']} retransmissions, "
        f"{link['crc_errors']} CRC errors, {link['outages']} outages "
        f"({link['outage_s']:.1f} s), wall {link['wall_s']:.1f} s{where}"
    )


def run_robot_sim(a: argparse.Namespace) -> int:
    """``dpp robot-sim``."""
    from ..link.faults import FaultSpec
    from ..sensing.noise import parse_profile
    from ..system.sim import RobotSim, parse_listen, run

    if a.ros2:
        return run_ros2_robot(a)
    faults = FaultSpec.parse(a.faults or "")
    listen = parse_listen(a.listen) if a.listen else None
    noise = parse_profile(a.ranger_noise)
    grid = load(a.map, a.threshold)
    check_cells(grid, start=a.start)
    sim: RobotSim
    pictures = bool(a.animation or a.scene_png)
    if pictures and (a.body != "physics" or a.firmware):
        raise BadInput(
            "robot-sim: --animation and --scene-png picture the MuJoCo scene: "
            "they need --body physics (without --firmware)"
        )
    signer = signer_of(a, clock=False)
    if a.firmware:
        from ..system.hil import KEY_MAX_BYTES, HilSim

        key = key_of(a)
        if key is not None and len(key) > KEY_MAX_BYTES:
            raise BadInput(
                f"robot-sim: --key-file: the firmware's EEPROM holds a key of {KEY_MAX_BYTES} bytes at most"
            )

        sim = HilSim(
            grid,
            a.start,
            a.heading,
            firmware=a.firmware,
            baud=a.baud,
            faults=faults,
            seed=a.seed,
            body=a.body,
            ranger_noise=noise,
            key=key,
        )
    else:
        if pictures:
            from ..system.embodied import require_body

            require_body("physics")
            check_scene_pictures(a)
        sim = RobotSim(
            grid,
            a.start,
            a.heading,
            baud=a.baud,
            faults=faults,
            seed=a.seed,
            turn_s=a.turn_s,
            forward_s=a.forward_s,
            watchdog=a.watchdog,
            body=a.body,
            ranger_noise=noise,
            signer=signer,
        )
    finish = None  # what robot-sim does when it ends: write the pictures
    if pictures:
        from ..physics import PhysicsBody

        body = sim.body
        assert isinstance(body, PhysicsBody)  # checked above: --body physics
        body.record = bool(a.animation)  # the body keeps its poses from its next step on
        finish = partial(write_scene_pictures, a, body)
    return run(sim, pty=a.pty, listen=listen, finish=finish)
