"""What the commands share when they run: the exit codes, the extras' check, the inputs
(map, cells, knowledge) and the one sequence of a run with its outputs (:func:`run_with_outputs`:
recording, run, knowledge out, picture, print or JSON, exit code), used by ``navigate``,
``navigate --robot physics`` and ``drive``.

Light at import: what a run needs is imported when it runs.
"""

from __future__ import annotations

import contextlib
import json
import sys
from collections.abc import Callable, Iterator, Sequence
from typing import TYPE_CHECKING, Any, TextIO

from ..extras import require
from .args import DEFAULTS

# the exit codes and the interrupt handler, read from here too
from .exits import EXIT_BAD_INPUT as EXIT_BAD_INPUT
from .exits import EXIT_INTERNAL as EXIT_INTERNAL
from .exits import EXIT_INTERRUPTED as EXIT_INTERRUPTED
from .exits import EXIT_LINK_LOST as EXIT_LINK_LOST
from .exits import EXIT_MISMATCH as EXIT_MISMATCH
from .exits import EXIT_OK as EXIT_OK
from .exits import EXIT_POSE_CONFLICT as EXIT_POSE_CONFLICT
from .exits import EXIT_STEP_LIMIT as EXIT_STEP_LIMIT
from .exits import EXIT_STUCK as EXIT_STUCK
from .exits import EXIT_TARGET_FAILED as EXIT_TARGET_FAILED
from .exits import EXIT_UNREACHABLE as EXIT_UNREACHABLE
from .exits import INTERRUPTS as INTERRUPTS
from .exits import NAV_EXIT as NAV_EXIT
from .exits import RUN_EXIT as RUN_EXIT
from .exits import terminate_as_interrupt as terminate_as_interrupt

if TYPE_CHECKING:
    import argparse

    from ..navigation.frames import Observer
    from ..physics import PhysicsBody
    from ..planners.base import Planner
    from ..ros.record import Recorder
    from ..world.grid import Grid
    from ..world.motion import Cell

#: ``--monitor``: the pace of a run shown live, in steps a second, where no cycle sets it.
MONITOR_SPEED = 50.0


# -- optional extras -----------------------------------------------------------
def require_extras(a: argparse.Namespace) -> None:
    """Every optional extra that the command and its options need, checked before any work
    starts (a map is read, a link opened, a run started): :class:`MissingExtraError`, one
    line naming the command, the option and the extra, exit 2.  ``dpp bench`` checks its
    suites itself (``BENCH_NEEDS``); ``dpp paper`` runs without the physics extra and
    says what it leaves out."""
    cmd = a.command
    if getattr(a, "record", None) and cmd in ("navigate", "drive"):
        require("record", f"{cmd} --record", "rosbags", "mcap")
    if getattr(a, "monitor", None) and cmd in ("navigate", "drive"):
        require("monitor", f"{cmd} --monitor", "websockets")
    body = (
        ("--robot", a.robot)
        if cmd == "navigate"
        else ("--body", a.body)
        if cmd == "robot-sim"
        else (None, None)
    )
    if body[1] == "physics":  # without it, pictures are refused as bad input
        require("physics", f"{cmd} {body[0]} physics", "mujoco")
        for option in ("animation", "scene_png"):
            path = getattr(a, option, None)
            if path:
                flag = "--" + option.replace("_", "-")
                require("physics", f"{cmd} {flag}", "imageio")
                if str(path).lower().endswith(".mp4"):
                    require("physics", f"{cmd} {flag} FILE.mp4", "imageio_ffmpeg")
    if cmd == "monitor":
        require("monitor", "monitor")
        if a.recording:
            require("record", "monitor RUN.mcap", "rosbags", "mcap")
    if cmd == "ros2":
        require("ros2", "ros2")
    if cmd == "robot-sim" and getattr(a, "ros2", False):
        require("ros2", "robot-sim --ros2")
    if cmd == "bench" and a.scheduler:
        require("bench", "bench --scheduler", "dask", "distributed")


# -- inputs --------------------------------------------------------------------
def load(path: str, threshold: int = DEFAULTS["threshold"]) -> Grid:
    """Read the map file at ``path``, whatever its format (:func:`~dplusplus.world.io.load_map`).

    Parameters
    ----------
    path : str
        The map file.
    threshold : int
        Image maps: the grey level below which a pixel is blocked.

    Raises
    ------
    InputError
        The file is missing, unreadable or not a map.
    """
    from ..world.io import load_map

    return load_map(path, threshold=threshold)


def check_cells(grid: Grid, *, allow_unknown: bool = False, **cells: tuple[int, int]) -> None:
    """Start and goal on the map (before anything is built): an InputError, exit 2."""
    for what, cell in cells.items():
        grid.check_cell(cell, what, allow_unknown=allow_unknown)


def knowledge_files(
    a: argparse.Namespace, width: int, height: int, start: Cell, goal: Cell, *, keep: str | None = None
) -> Grid | None:
    """``--knowledge-in FILE``: the starting knowledge (a map of the map's size that leaves
    the start and the goal free), or None; and ``--knowledge-out FILE``'s place checked
    before the run (it must not overwrite ``keep``, the map)."""
    knowledge = None
    if a.knowledge_in:
        from ..simulation.knowledge_file import load_knowledge

        knowledge = load_knowledge(a.knowledge_in, width, height, {"start": start, "goal": goal})
    if a.knowledge_out:
        from ..simulation.knowledge_file import check_knowledge_out

        check_knowledge_out(a.knowledge_out, keep=keep)
    return knowledge


def is_terminal(stream: TextIO) -> bool:
    """Whether ``stream`` is a terminal: False too for a stream without ``isatty`` or one closed."""
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):  # no isatty, or a closed stream
        return False


def planner_for(
    a: argparse.Namespace,
    reach: int,
    *,
    connectivity: int = 4,
    lookahead: int | None = None,
    mark_old: str | None = None,
) -> Planner:
    """The planner ``--algo`` names, for a robot that sees ``reach`` cells."""
    from ..planners.registry import make_planner

    return make_planner(
        a.algo,
        detective_range=reach,
        connectivity=connectivity,
        lookahead=lookahead,
        mark_old=mark_old or a.mark_old,
    )


# -- the run and its outputs -----------------------------------------------------
#: Each file a run may write: its option, the extensions its format takes, what it is,
#: and the extensions of the files written beside it.
OUTPUT_FILES: tuple[tuple[str, tuple[str, ...], str, tuple[str, ...]], ...] = (
    ("png", (".png",), "a picture is a PNG file", ()),
    ("record", (".mcap",), "a recording is an MCAP file", ()),
    (
        "knowledge_out",
        (".yaml", ".yml"),
        "a knowledge file is a ROS map (an image goes beside it)",
        (".pgm",),
    ),
    ("scene_png", (".png",), "a picture is a PNG file", ()),
    ("animation", (".gif", ".mp4"), "an animation is a GIF or MP4 file", ()),
)


def check_outputs(a: argparse.Namespace, inputs: Sequence[tuple[str, str | None]] = ()) -> None:
    """Every file the run will write, checked before any work by the rule of
    :func:`dplusplus.outputs.check_destination` (its folder exists and can be written, its
    extension is its format's, it is none of ``inputs`` nor another output), and the
    standard output open: one line, exit 2."""
    from ..outputs import check_destination, check_stdout

    check_stdout()
    taken = list(inputs)
    for name, suffixes, kind, beside in OUTPUT_FILES:
        path = getattr(a, name, None)
        if path:
            option = "--" + name.replace("_", "-")
            # The knowledge read at the start may be updated in place at the end.
            others = [t for t in taken if name != "knowledge_out" or t[0] != "--knowledge-in"]
            check_destination(path, option, suffixes, inputs=others, beside=beside, kind=kind)
            taken.append((option, path))


@contextlib.contextmanager
def recording(path: str | None, *, true_map: bool) -> Iterator[list[Recorder]]:
    """``--record``: the observers of a run, the recorder among them, finished on any exit.

    The file is checked and its temporary file created here, before the run (a bad path:
    one line, exit 2); it replaces an old file of that name only when the run has started
    and the recording is finished (docs/recordings.md).
    """
    if not path:
        yield []
        return
    from ..outputs import check_destination
    from ..ros.record import Recorder

    check_destination(path, "--record", (".mcap",), kind="a recording is an MCAP file")

    with Recorder(path, true_map=true_map) as recorder:
        yield [recorder]


def monitor_feeds(a: argparse.Namespace, mode: str, speed: float = MONITOR_SPEED) -> list[Observer]:
    """``--monitor [HOST:]PORT``: the observer that feeds a running ``dpp monitor``."""
    if not getattr(a, "monitor", None):
        return []
    require("monitor", f"{mode} --monitor", "websockets")
    from ..monitor.feed import MonitorFeed

    return [MonitorFeed(a.monitor, mode, speed=speed)]


def run_with_outputs(
    a: argparse.Namespace,
    grid: Grid,
    go: Callable[[list[Observer]], Any],
    summary: Callable[[Any], str],
    *,
    true_map: bool = True,
    speed: float = MONITOR_SPEED,
    pictures: Callable[[Any], None] | None = None,
    written: tuple[tuple[str, str | None], ...] = (),
) -> int:
    """Run ``go(observers)`` (the recorder and the monitor's feed among them) and write what
    the options ask for: the knowledge at the end, the picture of the run, ``pictures(r)``
    (a command's own), then the JSON or the ``summary(r)`` line, ``picture: FILE`` and each
    ``(label, file)`` of ``written``; the run's status gives the exit code.  ``r`` is the
    run's :class:`~dplusplus.navigation.result.NavResult`.  A run stopped from outside
    (Ctrl-C, SIGTERM) still writes them all, its status ``interrupted`` (exit 130).

    Every file goes through :mod:`dplusplus.outputs`; one that cannot be written keeps its
    old file, costs one line on stderr and exit 2, and the others, the JSON or the summary,
    are still written."""
    from ..outputs import emit, guarded

    check_outputs(a)
    failures: list[str] = []
    with terminate_as_interrupt(), recording(a.record, true_map=true_map) as observers:
        r = go(observers + monitor_feeds(a, a.command, speed))
        for observer in observers:
            guarded(lambda: observer.finish(r.status), failures)  # noqa: B023 - called at once
    if r.status == "interrupted":
        print("dpp: interrupted", file=sys.stderr)
    if a.knowledge_out:
        from ..simulation.knowledge_file import save_knowledge

        guarded(
            lambda: save_knowledge(r.knowledge, a.knowledge_out, cell_m=0.3, visited=r.trajectory), failures
        )
    if a.png:
        from ..visualisation.plot import render_run

        guarded(lambda: render_run(grid, r, a.png, what="--png"), failures)
    if pictures is not None:
        guarded(lambda: pictures(r), failures)
    if a.json:
        emit(json.dumps(r.to_json()))
    else:
        emit(summary(r))
        failed = " ".join(failures)
        for label, path in (("picture", a.png), *written):
            if path and f" {path}: " not in failed:
                emit(f"{label}: {path}")
    for failure in failures:
        print(f"dpp: error: {failure}", file=sys.stderr)
    if failures:
        return EXIT_BAD_INPUT
    return RUN_EXIT.get(str(r.status), EXIT_INTERNAL)


def progress_for(a: argparse.Namespace) -> bool | None:
    """Progress on a terminal's stderr, but not while JSON goes to a program."""
    return None if not a.json or is_terminal(sys.stdout) else False


# -- the MuJoCo scene's pictures -------------------------------------------------
def check_scene_pictures(a: argparse.Namespace) -> None:
    """``--animation``/``--scene-png``: the files' kinds, their places and EGL, before the run."""
    if not (a.animation or a.scene_png):
        return
    from ..physics.render import ANIMATION_SUFFIXES, PNG_SUFFIXES, check_picture_path, check_rendering

    inputs = (("the map", getattr(a, "map", None)), ("--knowledge-in", getattr(a, "knowledge_in", None)))
    if a.animation:
        check_picture_path(a.animation, ANIMATION_SUFFIXES, "--animation", inputs)
    if a.scene_png:
        check_picture_path(a.scene_png, PNG_SUFFIXES, "--scene-png", inputs)
    check_rendering()


def write_scene_pictures(
    a: argparse.Namespace, body: PhysicsBody, trail: Sequence[Sequence[float]] = ()
) -> None:
    """Write the pictures ``--scene-png`` (the true path ``trail`` drawn on it) and
    ``--animation`` asked for, of the physics body ``body``."""
    if not (a.animation or a.scene_png):
        return
    from ..physics.render import save_run_animation, save_scene_png

    if a.scene_png:
        save_scene_png(body, a.scene_png, trail=trail)
    if a.animation:
        save_run_animation(body, a.animation)
