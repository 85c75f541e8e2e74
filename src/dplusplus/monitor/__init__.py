"""``dpp monitor``: the host's live monitor of navigation, in the browser.

A local web page (a canvas, plain JavaScript, nothing from the network) that
shows a run as it goes: the map, the robot's knowledge, D++'s OLD cells,
DETECTIVE RANGE, SELECT cells and WAYPOINT, the planned path, the trail, the
robot and its heading, the IR beams, the moving objects and the goal, with the
cycle figures beside it.  It is fed by ``dpp navigate --monitor``, ``dpp drive
--monitor``, its own demo simulation (``--demo``) or a recording.  See
docs/monitor.md.

Needs the ``monitor`` extra (starlette, uvicorn, websockets; ``pip install -e
'.[monitor]'`` in a clone); it is imported only when used, and without it
:func:`serve` raises :class:`~dplusplus.extras.MissingExtraError`.
"""

from __future__ import annotations

import socket
import sys
from collections.abc import Generator
from contextlib import contextmanager
from typing import Any, TextIO

from ..errors import InputError
from ..extras import require

EXTRA = "monitor"


def bind(host: str, port: int) -> socket.socket:
    """A listening TCP socket on ``host:port`` (port 0: a free one).

    Raises
    ------
    InputError
        When the address cannot be used (in use, not this machine's, bad name).
    """
    try:
        info = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)[0]
        sock = socket.socket(info[0], socket.SOCK_STREAM)
    except (OSError, UnicodeError) as e:
        raise InputError(f"monitor: cannot use host {host!r}: {e}") from None
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind(info[4])
        sock.listen(64)
    except OSError as e:
        sock.close()
        raise InputError(f"monitor: cannot listen on {host}:{port}: {e.strerror or e}") from None
    sock.set_inheritable(True)
    return sock


def serve(
    *,
    host: str = "127.0.0.1",
    port: int = 8765,
    demo: bool = False,
    recording: str | None = None,
    out: TextIO | None = None,
) -> int:
    """Serve the monitor until SIGINT or SIGTERM; the page's URL is the first line on ``out``.

    Parameters
    ----------
    host, port : str, int
        Where to listen (port 0: a free one).  Off the loopback address every
        WebSocket needs the random token printed in the URL.
    demo : bool
        Run a built-in map in a loop in the server.
    recording : str, optional
        Replay this recording (``dpp navigate --record``) with a time slider.

    Returns
    -------
    int
        0 once interrupted.
    """
    require(EXTRA, "the monitor")
    if recording:
        require("record", "the monitor's replay of a recording")
    import uvicorn

    from .server import DemoSource, Hub, ReplaySource, create_app, new_token

    out = out if out is not None else sys.stdout
    _log_to_stderr()
    replay = _open_recording(recording) if recording else None
    sock = bind(host, port)
    token = new_token(host)
    hub = Hub(token)
    source: DemoSource | ReplaySource | None = None
    if demo:
        source = DemoSource(hub)
    elif replay is not None:
        source = ReplaySource(hub, replay)
    app = create_app(hub, source)
    shown = f"[{host}]" if ":" in host else host
    print(
        f"http://{shown}:{sock.getsockname()[1]}/" + (f"?token={token}" if token else ""),
        file=out,
        flush=True,
    )
    config = uvicorn.Config(
        app, log_level="warning", ws_max_size=1 << 20, lifespan="on", timeout_graceful_shutdown=1
    )
    _quiet_server_class()(config).run(sockets=[sock])
    return 0


def _log_to_stderr() -> None:
    """The monitor's log lines (pages and feeds that come and go, messages refused) on stderr."""
    import logging

    logger = logging.getLogger("dplusplus.monitor")
    if not logger.handlers:
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter("dpp monitor: %(message)s"))
        logger.addHandler(handler)
        logger.setLevel(logging.INFO)
        logger.propagate = False


def _open_recording(path: str) -> Any:
    """A recording's index (:class:`~dplusplus.monitor.replay.Replay`), read from a regular file only."""
    from .replay import Replay

    return Replay.open(path)


def _quiet_server_class() -> type:
    import uvicorn

    # uvicorn is an extra: where it is not installed (the plain tier) its Server is Any
    class QuietServer(uvicorn.Server):  # type: ignore[misc, unused-ignore]
        """uvicorn's server, ending with exit 0 on SIGINT / SIGTERM (it re-raises them)."""

        @contextmanager
        def capture_signals(self) -> Generator[None, None, None]:
            import signal
            import threading

            if threading.current_thread() is not threading.main_thread():
                yield
                return
            handled = (signal.SIGINT, signal.SIGTERM)
            old = {sig: signal.signal(sig, self.handle_exit) for sig in handled}
            try:
                yield
            finally:
                for sig, handler in old.items():
                    signal.signal(sig, handler)

    return QuietServer


__all__ = ["EXTRA", "bind", "serve"]
