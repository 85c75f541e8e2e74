"""``dpp ros2``: plan (and drive) for a ROS 2 robot, as a ROS 2 node on DDS (extra [ros2])."""

from __future__ import annotations

import argparse
import signal
import threading
from typing import Any

from .args import DEFAULTS, BadInput, Subparsers, int_at_least, pos_float, shown
from .options import epilog, planner_names

EPILOG = """\
Topics (names before the namespace and remappings): in map, goal_pose, initialpose, odom,
/tf, /tf_static (and /clock with use_sim_time); out plan, dpp/markers, cmd_vel (with
--drive). Remap as ROS does: -r /map:=/robot1/map, -r __ns:=/robot1, -r __node:=NAME;
-p use_sim_time:=true. The domain is ROS_DOMAIN_ID (default 0). Runs until interrupted
(SIGINT/SIGTERM, exit 0) or for --duration seconds. See docs/ros2.md."""

DISTROS = ("humble", "jazzy", "kilted")


def ros_options(sp: argparse.ArgumentParser) -> None:
    """The options every ROS 2 participant of ours takes: distro, loopback, names, remaps."""
    sp.add_argument(
        "--distro", choices=DISTROS, default="jazzy", help="message definitions of (default jazzy)"
    )
    sp.add_argument(
        "--loopback",
        action="store_true",
        help="confine DDS to 127.0.0.1 (no multicast; peers on this machine only)",
    )
    sp.add_argument("--namespace", default="", metavar="NS", help="the node's namespace (as -r __ns:=NS)")
    sp.add_argument("--ros-args", action="store_true", help="ignored: ROS's marker before -r and -p")
    sp.add_argument(
        "-r",
        "--remap",
        action="append",
        default=[],
        metavar="FROM:=TO",
        help="rename a topic (repeatable); __ns:=NS and __node:=NAME set the namespace and name",
    )
    sp.add_argument(
        "-p",
        "--param",
        action="append",
        default=[],
        metavar="NAME:=VALUE",
        help="a parameter: use_sim_time:=true|false",
    )
    sp.add_argument("--use-sim-time", action="store_true", help="stamp with /clock's time")
    sp.add_argument("--duration", type=pos_float, metavar="S", help="stop after S seconds")


def add_parser(sub: Subparsers) -> None:
    """Add the ``ros2`` command and its options to the ``dpp`` parser.

    Parameters
    ----------
    sub : Subparsers
        The ``dpp`` parser's subcommands; the new parser's ``func`` is :func:`run`.
    """
    sp = sub.add_parser(
        "ros2",
        help="a ROS 2 node that plans for a ROS 2 robot: /map, /goal_pose in; /plan, /cmd_vel out",
        epilog=epilog(EPILOG),
    )
    sp.add_argument("--algo", choices=planner_names(), default=DEFAULTS["algo"])
    sp.add_argument(
        "--range",
        type=int_at_least(1),
        default=DEFAULTS["range"],
        metavar="R",
        help=shown("D++ detective range, cells (default {range})"),
    )
    sp.add_argument("--connectivity", type=int, choices=(8, 4), default=DEFAULTS["connectivity"])
    sp.add_argument("--lookahead", type=int_at_least(1), metavar="K", help="real-time planners: lookahead")
    sp.add_argument(
        "--rate", type=pos_float, default=5.0, metavar="HZ", help="planning cycles a second (default 5)"
    )
    sp.add_argument("--drive", action="store_true", help="publish cmd_vel from the path follower")
    sp.add_argument("--stamped", action="store_true", help="cmd_vel as geometry_msgs/TwistStamped")
    sp.add_argument("--max-speed", type=pos_float, default=0.25, metavar="M/S", help="(default 0.25)")
    sp.add_argument("--max-turn", type=pos_float, default=1.0, metavar="RAD/S", help="(default 1.0)")
    sp.add_argument("--goal-tolerance", type=pos_float, metavar="M", help="(default half a cell)")
    sp.add_argument("--map-frame", default="map")
    sp.add_argument("--odom-frame", default="odom")
    sp.add_argument("--base-frame", default="base_link")
    sp.add_argument("--node-name", default="dpp_planner", metavar="NAME")
    ros_options(sp)
    sp.set_defaults(func=run)


def ros_names(a: argparse.Namespace, default_name: str) -> dict[str, Any]:
    """The node's name, namespace, remappings and use_sim_time from the ROS-style options."""
    from ..ros import dds

    name = getattr(a, "node_name", None) or default_name
    namespace = a.namespace
    remaps: list[tuple[str, str]] = []
    for rule in a.remap:
        src, sep, dst = rule.partition(":=")
        if sep and src == "__ns":
            namespace = dst
        elif sep and src in ("__node", "__name"):
            name = dst
        else:
            remaps.append(dds.parse_remap(rule))
    sim_time = bool(a.use_sim_time)
    for param in a.param:
        key, sep, value = param.partition(":=")
        if not sep:
            raise BadInput(f"a parameter is NAME:=VALUE, got {param!r}")
        if key != "use_sim_time":
            raise BadInput(f"unknown parameter {key!r}; known: use_sim_time")
        if value.lower() not in ("true", "false"):
            raise BadInput(f"use_sim_time is true or false, got {value!r}")
        sim_time = value.lower() == "true"
    dds.namespace_of(namespace)
    return {"name": name, "namespace": namespace, "remaps": remaps, "use_sim_time": sim_time}


def stop_on_signals() -> threading.Event:
    """An event set by SIGINT or SIGTERM (the node then stops the robot and leaves)."""
    stop = threading.Event()

    def handler(signum: int, frame: object) -> None:
        stop.set()

    signal.signal(signal.SIGINT, handler)
    signal.signal(signal.SIGTERM, handler)
    return stop


def run(a: argparse.Namespace) -> int:
    """Run the ROS 2 planning node on DDS until a signal or ``--duration`` stops it.

    Parameters
    ----------
    a : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        0 once stopped.

    Raises
    ------
    InputError
        Node options out of range, or a bad ``--param``.
    """
    from ..ros.node import NodeOptions, PlanNode
    from ..ros.participant import Participant

    names = ros_names(a, "dpp_planner")
    options = NodeOptions(
        planner=a.algo,
        detective_range=a.range,
        connectivity=a.connectivity,
        lookahead=a.lookahead,
        rate=a.rate,
        drive=a.drive,
        stamped=a.stamped,
        max_speed=a.max_speed,
        max_turn=a.max_turn,
        goal_tolerance=a.goal_tolerance,
        map_frame=a.map_frame,
        odom_frame=a.odom_frame,
        base_frame=a.base_frame,
        use_sim_time=names["use_sim_time"],
    )
    options.check()
    with Participant(
        names["name"],
        names["namespace"],
        loopback=a.loopback,
        distro=a.distro,
        remaps=names["remaps"],
    ) as participant:
        node = PlanNode(participant, options)
        stop = stop_on_signals()
        print(
            f"dpp ros2: node {participant.namespace.rstrip('/')}/{participant.name} on domain "
            f"{participant.domain_id}: {participant.resolve('map')} -> {participant.resolve('plan')}",
            flush=True,
        )
        node.run(stop, a.duration)
    return 0
