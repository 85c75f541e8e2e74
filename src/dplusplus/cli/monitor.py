"""``dpp monitor``: the live monitor in the browser."""

from __future__ import annotations

import argparse

from .args import DEFAULTS, BadInput, Subparsers, int_in, shown

EPILOG = """\
It prints the page's URL as its first line and serves until interrupted
(SIGINT/SIGTERM, exit 0).  Off 127.0.0.1 the URL carries a random token that
every connection needs.  Needs the monitor extra (pip install -e '.[monitor]' in a clone);
a recording needs the record extra too."""


def add_parser(sub: Subparsers) -> None:
    """Add the ``monitor`` command and its options to the ``dpp`` parser.

    Parameters
    ----------
    sub : Subparsers
        The ``dpp`` parser's subcommands; the new parser's ``func`` is :func:`run`.
    """
    sp = sub.add_parser(
        "monitor",
        help="the live monitor in the browser (fed by navigate/drive --monitor, a demo, or a recording)",
        epilog=EPILOG,
    )
    sp.add_argument("recording", nargs="?", metavar="RUN.mcap", help="replay this recording")
    sp.add_argument("--demo", action="store_true", help="run a built-in map in a loop in the server")
    sp.add_argument("--host", default=DEFAULTS["host"], help=shown("address to listen on (default {host})"))
    sp.add_argument(
        "--port",
        type=int_in(0, 65535),
        default=DEFAULTS["monitor_port"],
        help=shown("port (default {monitor_port}; 0 picks a free one)"),
    )
    sp.set_defaults(func=run)


def run(a: argparse.Namespace) -> int:
    """Serve the live monitor until interrupted: fed by runs, a looping demo or a recording.

    Parameters
    ----------
    a : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The server's exit code (0 once interrupted).

    Raises
    ------
    InputError
        Both a recording and ``--demo`` are given.
    """
    from ..monitor import serve

    if a.demo and a.recording:
        raise BadInput("monitor: give a recording or --demo, not both")
    return serve(host=a.host, port=a.port, demo=a.demo, recording=a.recording)
