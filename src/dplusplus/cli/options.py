"""The options that several commands share, declared once, and the help's closing texts.

The defaults come from :data:`~dplusplus.cli.args.DEFAULTS`.  Where ``filled`` is true the
parser leaves an option unset (None) and the command fills it (:func:`~dplusplus.cli.args.with_defaults`):
``navigate`` takes a ``--scenario``'s settings first.
"""

from __future__ import annotations

import argparse

from ..world.motion import MAX_ACTION_S
from .args import DEFAULTS, cell, cycle_ms, int_at_least, int_in, integer, nonneg_float, shown
from .args import ranger_noise as ranger_noise_type

FORMATTER = argparse.RawDescriptionHelpFormatter

MAP_FORMATS = """map formats, by file extension:
  .map              Moving AI
  .yaml, .yml       ROS map_server (the YAML names its image)
  .png, .bmp, .pgm  image: gray below --threshold is blocked
  .txt              ASCII: '.' free, '#' blocked"""
EXIT_CODES = """exit codes:
  0 found / reached    3 unreachable    5 stuck
  1 scen mismatch      4 step limit     6 link lost (drive)
  2 bad input, or an extra not installed (one line on stderr)
  7 pose conflict (drive): the robot reported a pose off the map, or one its
    commands cannot explain (one line on stderr)
  70 internal error, a bug (one line; DPP_DEBUG=1 shows the traceback)"""
SIZES = """size-like values (--range, --sensor-range, --clearance, --lookahead) beyond
what the map can need are clipped to it: distances to the map's diagonal,
ceil(hypot(width, height)); the lookahead to its number of cells."""

RECORD_HELP = (
    "write the run as a ROS 2 MCAP file (Foxglove, Rerun, ros2 bag; "
    "docs/recordings.md); needs the 'record' extra"
)
MONITOR_HELP = "show the run live on a running 'dpp monitor' ([HOST:]PORT, HOST 127.0.0.1 by default)"


def epilog(*parts: str) -> str:
    """Join help texts into one epilog, a blank line between each."""
    return "\n\n".join(parts)


def _default(name: str, filled: bool) -> object:
    return None if filled else DEFAULTS[name]


def planner_names() -> list[str]:
    """The registered planners' names, the choices of ``--algo``."""
    from ..planners.registry import PLANNERS

    return list(PLANNERS)


def sensor_names() -> list[str]:
    """The registered sensors' names, the choices of ``--sensor``."""
    from ..sensing.registry import SENSORS

    return list(SENSORS)


def scenario_names() -> list[str]:
    """The shipped scenarios' names, the choices of ``--scenario``."""
    from ..simulation.scenarios import SCENARIOS

    return list(SCENARIOS)


# -- the map -----------------------------------------------------------------
def map_options(sp: argparse.ArgumentParser, *, connectivity: bool = True) -> None:
    """``--threshold`` (images) and, for a planner on the map's cells, ``--connectivity``."""
    sp.add_argument(
        "--threshold",
        type=int_in(0, 256),
        default=DEFAULTS["threshold"],
        help=shown("images: gray below this is blocked (default {threshold})"),
    )
    if connectivity:
        sp.add_argument(
            "--connectivity",
            type=integer,
            choices=(8, 4),
            default=DEFAULTS["connectivity"],
            help="8 (diagonals, no corner cutting; default) or 4",
        )


def known_algo(sp: argparse.ArgumentParser) -> None:
    """``--algo`` of the searches on a known map (``plan``, ``scen``)."""
    sp.add_argument("--algo", choices=("astar", "dijkstra"), default=DEFAULTS["known_algo"])


# -- where the robot is ------------------------------------------------------
def cell_option(sp: argparse.ArgumentParser, flag: str, *, required: bool) -> None:
    """Add a cell option ``flag`` that takes ``X,Y`` (:func:`~dplusplus.cli.args.cell`).

    Parameters
    ----------
    sp : argparse.ArgumentParser
        The command's parser.
    flag : str
        The option, such as ``"--start"``.
    required : bool
        Whether the command refuses to run without it.
    """
    sp.add_argument(flag, type=cell, required=required, metavar="X,Y")


def start_goal(sp: argparse.ArgumentParser, *, required: bool) -> None:
    """Add ``--start X,Y`` and ``--goal X,Y``, both ``required`` or both optional."""
    cell_option(sp, "--start", required=required)
    cell_option(sp, "--goal", required=required)


def heading(sp: argparse.ArgumentParser) -> None:
    """Add ``--heading`` (N, E, S or W), required."""
    sp.add_argument("--heading", choices=("N", "E", "S", "W"), required=True)


# -- the planner and the run -------------------------------------------------
def planner_options(sp: argparse.ArgumentParser, *, sensing: bool) -> None:
    """``--algo``, ``--range`` and ``--clearance``; with ``sensing`` (``navigate``) the sensor's
    options and the planners' own between them, every default filled by the command."""
    sp.add_argument("--algo", choices=planner_names(), default=DEFAULTS["algo"])
    half_width = "half-width, cells; " if sensing else ""
    sp.add_argument(
        "--range",
        type=int_at_least(1),
        default=_default("range", sensing),
        metavar="R",
        help=shown(f"D++ detective range ({half_width}default {{range}})"),
    )
    if sensing:
        sp.add_argument(
            "--sensor",
            choices=sensor_names(),
            help=shown("{sensor} (default), los (line of sight) or ir (the paper's six infrared rays)"),
        )
        sp.add_argument(
            "--sensor-range",
            type=int_at_least(1),
            metavar="S",
            help="window half-width / line-of-sight radius (default: the detective range)",
        )
        sp.add_argument(
            "--mark-old",
            choices=("closed", "observed"),
            default=DEFAULTS["mark_old"],
            help="D++: which closed cells become OLD (default: all closed)",
        )
        sp.add_argument(
            "--lookahead",
            type=int_at_least(1),
            metavar="K",
            help="real-time planners (lrta, lss-lrta, rtaa): lookahead",
        )
    sp.add_argument(
        "--clearance",
        type=nonneg_float,
        default=_default("clearance", sensing),
        metavar="C",
        help=shown("keep C cells from known obstacles (default {clearance:g})"),
    )


def patience(sp: argparse.ArgumentParser) -> None:
    """Add ``--patience CYCLES``: how long a run with moving objects waits when no way is found."""
    sp.add_argument(
        "--patience",
        type=int_at_least(0),
        metavar="CYCLES",
        help=shown("with moving objects: cycles to wait when no way is found (default {patience})"),
    )


def give_way(sp: argparse.ArgumentParser) -> None:
    """Add ``--give-way WAITS``: the waits in a row at one cell before a give-way step."""
    sp.add_argument(
        "--give-way",
        type=int_at_least(0),
        default=DEFAULTS["give_way"],
        metavar="WAITS",
        help=shown(
            "waits in a row at one cell after which the robot steps back the way it came, "
            "one cell further each round, so that an object it holds up can come out, and "
            "forward again after as many there (default {give_way}; 0: never)"
        ),
    )


def cycle(sp: argparse.ArgumentParser) -> None:
    """Add ``--cycle-ms``: the control cycle, at most the motion model's longest action."""
    sp.add_argument(
        "--cycle-ms",
        type=cycle_ms,
        help=shown(f"control cycle (default {{cycle_ms:g}} ms, at most {MAX_ACTION_S * 1000:.0f})"),
    )


def max_steps(sp: argparse.ArgumentParser) -> None:
    """Add ``--max-steps N``: the number of decisions after which a run stops."""
    sp.add_argument(
        "--max-steps", type=int_at_least(0), help="stop after N decisions (default 4 x width x height)"
    )


# -- the outputs of a run ----------------------------------------------------
def outputs(sp: argparse.ArgumentParser, *, scene: bool = False) -> None:
    """``--png``, ``--json``, ``--record``, ``--monitor``; with ``scene`` (``navigate --robot
    physics``) the MuJoCo scene's pictures; then the knowledge files, in and out."""
    sp.add_argument("--png", help="write a picture of the run")
    sp.add_argument("--json", action="store_true")
    sp.add_argument("--record", metavar="RUN.mcap", help=RECORD_HELP)
    sp.add_argument("--monitor", metavar="[HOST:]PORT", help=MONITOR_HELP)
    if scene:
        sp.add_argument(
            "--animation",
            metavar="FILE.gif|.mp4",
            help="--robot physics: the run in "
            "the MuJoCo scene, seen at an angle, 4 frames a simulated second played at "
            "twice the speed (MP4 needs imageio-ffmpeg; docs/physical-robot.md)",
        )
        sp.add_argument(
            "--scene-png",
            metavar="FILE.png",
            help="--robot physics: the scene at the "
            "run's end from above and at an angle, side by side, the true path in red",
        )
    sp.add_argument(
        "--knowledge-in",
        metavar="FILE",
        help="start knowing what FILE says "
        "(a map of the same size, e.g. a --knowledge-out file; docs/knowledge-files.md)",
    )
    sp.add_argument(
        "--knowledge-out",
        metavar="FILE.yaml",
        help="save what the robot knows at the end as a ROS map (FILE.yaml + FILE.pgm; unknown cells kept)",
    )


# -- the link ----------------------------------------------------------------
def link_port(sp: argparse.ArgumentParser) -> None:
    """Add ``--port URL`` (required): the robot link's serial port, anything pyserial opens."""
    sp.add_argument(
        "--port",
        required=True,
        metavar="URL",
        help="/dev/ttyUSB0, /dev/pts/N, socket://HOST:PORT, rfc2217://..., anything pyserial opens",
    )


def _baud(text: str) -> int:
    """A ``--baud`` value: an integer, checked by the link's one rule for line speeds."""
    from ..errors import InputError
    from ..link.transport import check_baud  # pyserial: loaded only once a baud is given

    try:
        return check_baud(integer(text))
    except InputError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def baud(sp: argparse.ArgumentParser) -> None:
    """Add ``--baud``: the line speed, checked by the link's rule for baud rates."""
    sp.add_argument("--baud", type=_baud, default=DEFAULTS["baud"], help=shown("line speed (default {baud})"))


# -- the rangers -------------------------------------------------------------
RANGER_NOISE_HELP = (
    "{ranger_noise} (default: the readings as they are), sharp (the Sharp rangers' voltage noise, "
    "10-bit ADC, dropouts, spurious short and long readings; docs/worlds.md) or sharp:scale=K "
    "(K times the noise and the rates; also sigma_v=V, dropout=P, short=P, long=P, adc_bits=N)"
)


def ranger_noise(sp: argparse.ArgumentParser, applies: str) -> None:
    """``--ranger-noise PROFILE``; ``applies`` says to which of the command's robots."""
    sp.add_argument(
        "--ranger-noise",
        type=ranger_noise_type,
        default=DEFAULTS["ranger_noise"],
        metavar="PROFILE",
        help=f"{applies}: " + shown(RANGER_NOISE_HELP),
    )
