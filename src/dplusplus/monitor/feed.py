"""A run in this process feeding a running ``dpp monitor`` (``--monitor [HOST:]PORT``).

:class:`MonitorFeed` is an observer (:mod:`dplusplus.navigation.frames`): it
sends each frame to the monitor's ``/feed`` WebSocket and, between cycles (its
``between``, a :class:`~dplusplus.navigation.control.Pacer`), takes the pages'
commands that the monitor passes back: pause, play, single step and speed pace
the run; a click's obstacle or goal goes into the run's control queue, which the
loop carries out at once (the run itself is never changed by the feed).  A monitor that cannot be reached or goes away never stops
the run: the feed says so on stderr once and the run goes on without it.
A run paused from a page plays on once no page is connected any more (the
monitor tells the feed how many pages watch).
"""

from __future__ import annotations

import contextlib
import json
import re
import sys
import time
from collections.abc import Iterator
from typing import TYPE_CHECKING, Any, TextIO
from urllib.parse import parse_qs, urlsplit

from ..errors import InputError, parse_int, quote
from ..extras import require

try:
    from websockets.exceptions import ConnectionClosed, WebSocketException
except ImportError:  # without the monitor extra: MissingExtraError, naming it
    require("monitor", "the monitor's feed", "websockets")
    raise

from .encode import FrameEncoder, edit_of
from .playback import Playback

if TYPE_CHECKING:
    from ..navigation.control import SimView
    from ..navigation.frames import Frame

DEFAULT_HOST = "127.0.0.1"
#: What the pages may do to a run whose world is not the host's (a physics body): pace it.
PACE_CONTROLS = ("play", "pause", "step", "speed")
CONNECT_TIMEOUT_S = 3.0


def parse_address(text: str) -> tuple[str, int, str | None]:
    """``[HOST:]PORT``, or the URL ``dpp monitor`` printed, as (host, port, token).

    Raises
    ------
    InputError
        For anything else (one line naming the expected form).
    """
    token = None
    if "://" in text:
        parts = urlsplit(text)
        try:
            port_text = str(parts.port or "")
        except ValueError:  # urllib's own check: a port that is not a number in 0-65535
            port_text = ""
        host = parts.hostname or DEFAULT_HOST
        tokens = parse_qs(parts.query).get("token")
        token = tokens[0] if tokens else None
    else:
        m = re.fullmatch(r"(?:\[?([^\[\]]*?)\]?:)?([0-9]+)", text.strip())
        if not m:
            raise InputError(f"--monitor: expected [HOST:]PORT or the monitor's URL, got {text!r}")
        host, port_text = m.group(1) or DEFAULT_HOST, m.group(2)
    port = parse_int(port_text)
    if port is None or not 1 <= port <= 65535:
        raise InputError(f"--monitor: expected a port in 1..65535, got {quote(text)}")
    return host, port, token


class MonitorFeed(Playback):
    """An observer that shows the run on a ``dpp monitor``.

    Parameters
    ----------
    address : str
        ``[HOST:]PORT`` or the monitor's URL (with its token).
    mode : str
        ``"navigate"`` (a simulation: the pages may pace it, add obstacles and
        move the goal) or ``"drive"`` (a robot: the pages only watch; its
        knowledge is shown, not a true map).
    speed : float
        Cycles per second shown while the pages have not chosen a speed
        (``navigate``; a robot runs at its own pace).
    err : file
        Where the one note about a lost monitor goes.
    """

    def __init__(
        self, address: str, mode: str = "navigate", *, speed: float = 50.0, err: TextIO | None = None
    ) -> None:
        self.host, self.port, self.token = parse_address(address)
        self.mode = mode
        controls = ("play", "pause", "step", "speed", "obstacle", "goal") if mode == "navigate" else ()
        self.encoder = FrameEncoder(controls, truth=mode == "navigate")
        self.edits = mode == "navigate"
        self.speed = speed if mode == "navigate" else 0.0
        self.playing, self.steps = True, 0
        self.err = err if err is not None else sys.stderr
        self._ws: Any = None
        self._stack = contextlib.ExitStack()  # the connection, entered as websockets asks
        self._dead = False
        self._last = 0.0

    @property
    def url(self) -> str:
        """The monitor's feed address, ``ws://HOST:PORT/feed`` with the token when there is one."""
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"ws://{host}:{self.port}/feed" + (f"?token={self.token}" if self.token else "")

    def _lost(self, why: str) -> None:
        if not self._dead:
            print(
                f"dpp: monitor at {self.host}:{self.port}: {why}; the run goes on without it",
                file=self.err,
                flush=True,
            )
        self._dead = True
        self.close()

    @staticmethod
    def _why(e: Exception) -> str:
        """Why the connection ended: the monitor's reason when it gave one (busy: code 1013)."""
        if isinstance(e, ConnectionClosed) and e.rcvd is not None and e.rcvd.reason:
            return (
                f"refused: {e.rcvd.reason}" if e.rcvd.code == 1013 else f"connection lost ({e.rcvd.reason})"
            )
        return f"connection lost ({type(e).__name__})"

    def close(self) -> None:
        """Close the connection (the run has ended)."""
        self._ws = None
        with contextlib.suppress(OSError, WebSocketException):  # already gone
            self._stack.close()

    def _send(self, msg: dict[str, Any]) -> None:
        if self._ws is None:  # lost (and said so) during this frame's messages
            return
        try:
            self._ws.send(json.dumps(msg))
        except (OSError, WebSocketException) as e:
            self._lost(self._why(e))

    def __call__(self, sim: SimView, frame: Frame) -> None:
        if self._dead:
            return
        if self._ws is None:
            try:
                from websockets.sync.client import connect

                self._ws = self._stack.enter_context(
                    connect(self.url, open_timeout=CONNECT_TIMEOUT_S, max_size=1 << 20)
                )
            except (OSError, WebSocketException) as e:
                self._lost(f"cannot connect ({e})")
                return
        if frame.index == 0:
            # a robot's world (a physics body) is not the host's to edit: pacing only
            self.edits = self.mode == "navigate" and sim.truth is sim.grid
            if self.mode == "navigate" and not self.edits:
                self.encoder.controls = PACE_CONTROLS
            for msg in self.encoder.run_messages(sim, self.mode, self.speed or None):
                self._send(msg)
        for msg in self.encoder.frame_messages(sim, frame):
            if self._ws is None:
                break
            self._send(msg)
        if not sim.running:
            self.close()

    def between(self, sim: SimView) -> Iterator[None]:
        """Between two cycles (:class:`~dplusplus.navigation.control.Pacer`): the pages'
        commands, then the pause or pace before the next cycle.  An obstacle or goal goes
        into the run's control queue, carried out by the loop at the next yield."""
        if self._ws is None or not sim.running:
            return
        while self._ws is not None:
            due = self._last + (1.0 / self.speed if self.speed > 0 else 0.0)
            wait = 0.0 if self.steps else (None if not self.playing else max(0.0, due - time.monotonic()))
            try:
                text = self._ws.recv(timeout=0.5 if wait is None else wait)
            except TimeoutError:
                if wait is None:  # paused: keep waiting
                    continue
                break
            except (OSError, WebSocketException) as e:
                self._lost(self._why(e))
                return
            if self._command(sim, text):
                yield  # the loop carries out the queued edit, then its reply is sent
        if self.steps:
            self.steps -= 1
        self._last = time.monotonic()
        if not sim.running:
            self.close()

    def _command(self, sim: SimView, text: str | bytes) -> bool:
        """One command passed on by the monitor (it validated it against the map); returns
        whether an edit was queued for the loop."""
        try:
            msg = json.loads(text)
        except ValueError:
            return False
        if isinstance(msg, dict) and msg.get("type") == "pages":
            if msg.get("count") == 0:  # no page left to press play: a paused run must not wait for ever
                self.playing, self.steps = True, 0
            return False
        cmd = msg.get("command") if isinstance(msg, dict) and msg.get("type") == "command" else None
        if not isinstance(cmd, dict):
            return False
        kind = cmd.get("type")
        if self.play_control(cmd):
            return False
        if kind in ("obstacle", "goal") and not self.edits:
            self._send(
                {
                    "type": "error",
                    "error": f"{kind!r} does not apply to a robot's run "
                    f"(it takes: {', '.join(self.encoder.controls)})",
                }
            )
            return False
        if kind not in ("obstacle", "goal"):
            return False
        try:
            edit = edit_of(cmd)
        except (KeyError, TypeError, ValueError) as e:
            self._send({"type": "error", "error": str(e)})
            return False

        def reply(error: InputError | None) -> None:
            if error is not None:
                self._send({"type": "error", "error": str(error)})
            elif self._ws is not None:
                self._send(self.encoder.world_message(sim))

        sim.controls.put(edit, reply)
        return True


__all__ = ["MonitorFeed", "parse_address"]
