"""The monitor's web server: one page, one WebSocket for pages, one for feeds.

* ``GET /`` is the page (``static/``: plain JavaScript and CSS, nothing from
  the network); ``/ws`` is the pages' WebSocket: the server sends the run's
  messages (:mod:`.encode`), a page sends commands (:func:`parse_command`).
* ``/feed`` is where ``dpp navigate --monitor`` and ``dpp drive --monitor``
  push their run's messages (:mod:`.feed`); the server passes them to every
  page, and the pages' commands back to the feed.
* With ``--demo`` the server runs a simulation itself (:class:`DemoSource`),
  a built-in map in a loop; with a recording it replays it (:class:`ReplaySource`).

Bound to anything but the loopback address, every WebSocket must present the
token printed in the page's URL (``?token=...``); without it the socket is
closed (policy violation, 1008) before any message.  Every page message is
validated; a bad one gets an ``error`` reply and changes nothing.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
import math
import secrets
from collections.abc import AsyncIterator, MutableMapping, Sequence
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

from ..errors import InputError
from ..extras import require
from ..navigation.frames import EVIDENCE_HIGH, EVIDENCE_LOW

try:
    from starlette.applications import Starlette
    from starlette.responses import FileResponse, Response
    from starlette.routing import Mount, Route, WebSocketRoute
    from starlette.staticfiles import StaticFiles
    from starlette.websockets import WebSocket, WebSocketDisconnect
except ImportError:  # without the monitor extra: MissingExtraError, naming it
    require("monitor", "the monitor", "starlette")
    raise

from .encode import FrameEncoder, Message, RunPicture, decode_tile, edit_of
from .playback import Playback
from .replay import Replay

STATIC = Path(__file__).with_name("static")
log = logging.getLogger("dplusplus.monitor")
#: The deepest nesting of lists and objects a message may have (a frame needs 3).
MAX_DEPTH = 8
#: Characters queued for one page beyond which it is too slow: it is closed, and reconnects.
MAX_BACKLOG = 64 * 2**20
#: The longest page message accepted, bytes; a longer one gets an error reply.
MAX_MESSAGE = 4096
#: Every command a page may send.
COMMANDS = ("play", "pause", "step", "speed", "restart", "obstacle", "goal", "seek")
SIM_CONTROLS = ("play", "pause", "step", "speed", "obstacle", "goal")
SPEEDS = (0.5, 2000.0)  # cycles per second
LOOPBACK = ("127.0.0.1", "localhost", "::1")


def _int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


class TooDeep(InputError):
    """A message nested deeper than :data:`MAX_DEPTH`: its connection is closed."""


def _depth(obj: object, limit: int) -> int:
    """How deep ``obj`` nests lists and objects, counted up to ``limit + 1`` (no recursion)."""
    level, deepest = [(obj, 1)], 0
    while level:
        item, d = level.pop()
        if isinstance(item, (list, dict)):
            deepest = max(deepest, d)
            if deepest > limit:
                break
            level.extend((v, d + 1) for v in (item.values() if isinstance(item, dict) else item))
    return deepest


def _json_object(text: str | bytes) -> tuple[dict[str, Any], object]:
    """A WebSocket message's JSON object and its ``"type"``; :class:`InputError` if it is none.

    Raises
    ------
    TooDeep
        For a message nested deeper than :data:`MAX_DEPTH` (Python's decoder
        would raise ``RecursionError`` for one nested about 1,000 deep).
    """
    try:
        msg = json.loads(text)
    except RecursionError:
        raise TooDeep(f"message nested too deep (at most {MAX_DEPTH} levels)") from None
    except (ValueError, UnicodeDecodeError) as e:
        raise InputError(f"malformed JSON: {e}") from None
    if _depth(msg, MAX_DEPTH) > MAX_DEPTH:
        raise TooDeep(f"message nested too deep (at most {MAX_DEPTH} levels)")
    if not isinstance(msg, dict):
        raise InputError('a message must be a JSON object with a "type"')
    return msg, msg.get("type")


def parse_command(text: str | bytes, size: tuple[int, int] | None, controls: Sequence[str]) -> Message:
    """A page's message, validated.

    Parameters
    ----------
    text : str or bytes
        The WebSocket message.
    size : (width, height) or None
        The current map's size (cells must lie on it).
    controls : sequence of str
        The commands the current source obeys.

    Raises
    ------
    InputError
        Saying what is wrong: too large, not JSON, not an object, an unknown
        type, a command the run does not take, a bad or off-map cell, a bad value.
    """
    if len(text) > MAX_MESSAGE:
        raise InputError(f"message too large ({len(text)} bytes; at most {MAX_MESSAGE})")
    msg, kind = _json_object(text)
    if kind not in COMMANDS:
        raise InputError(f"unknown message type {str(kind)[:40]!r}; known: {', '.join(COMMANDS)}")
    if kind not in controls:
        raise InputError(
            f"{kind!r} does not apply to this run"
            + (f" (it takes: {', '.join(controls)})" if controls else " (it takes no commands)")
        )
    if kind in ("obstacle", "goal"):
        cell = msg.get("cell")
        if not (isinstance(cell, list) and len(cell) == 2 and all(_int(v) for v in cell)):
            raise InputError(f'{kind}: "cell" must be [x, y], two integers')
        if size is None or not (0 <= cell[0] < size[0] and 0 <= cell[1] < size[1]):
            where = f"the {size[0]}x{size[1]} map" if size else "the map (no run yet)"
            raise InputError(f"{kind}: cell ({cell[0]}, {cell[1]}) is outside {where}")
        if "blocked" in msg and not isinstance(msg["blocked"], bool):
            raise InputError('obstacle: "blocked" must be true or false')
    elif kind == "speed":
        v = msg.get("value")
        if not (
            isinstance(v, (int, float))
            and not isinstance(v, bool)
            and math.isfinite(v)
            and SPEEDS[0] <= v <= SPEEDS[1]
        ):
            raise InputError(
                f'speed: "value" must be a number of cycles per second in [{SPEEDS[0]:g}, {SPEEDS[1]:g}]'
            )
    elif kind == "restart":
        from ..planners.registry import PLANNERS

        if msg.get("planner") not in PLANNERS:
            raise InputError(f'restart: "planner" must be one of {", ".join(PLANNERS)}')
        r = msg.get("range")
        if not (isinstance(r, int) and not isinstance(r, bool) and 1 <= r <= 1000):
            raise InputError('restart: "range" must be an integer in [1, 1000]')
    elif kind == "seek" and not (_int(msg.get("index")) and msg["index"] >= 0):
        raise InputError('seek: "index" must be an integer >= 0')
    return msg


#: The largest map side a feed may announce (cells).
MAX_SIDE = 4096
#: The longest text field a feed may send (a name, a status, an error).
MAX_TEXT = 500


def _cell_list(msg: Message, key: str, size: tuple[int, int], values: bool) -> None:
    """``msg[key]``: absent, null, or a list of on-map [x, y] (``values``: [x, y, v], v in 0..2)."""
    cells = msg.get(key)
    if cells is None:
        return
    n = 3 if values else 2
    if not isinstance(cells, list):
        raise InputError(f"{msg['type']}: {key!r} must be a list of cells")
    for c in cells:
        if not (isinstance(c, list) and len(c) == n and all(_int(v) for v in c)):
            raise InputError(f"{msg['type']}: {key!r} holds {str(c)[:40]}, not {n} integers")
        if not (0 <= c[0] < size[0] and 0 <= c[1] < size[1]):
            raise InputError(
                f"{msg['type']}: {key!r} cell ({c[0]}, {c[1]}) is outside the {size[0]}x{size[1]} map"
            )
        if values and not 0 <= c[2] <= 2:
            raise InputError(f"{msg['type']}: {key!r} cell value {c[2]} is not 0, 1 or 2")


def _evidence(msg: Message, size: tuple[int, int]) -> None:
    """``msg["evidence"]``: absent, null, or a list of on-map [x, y, level], each level an
    integer in :data:`~dplusplus.navigation.frames.EVIDENCE_LOW` .. ``EVIDENCE_HIGH``."""
    cells = msg.get("evidence")
    if cells is None:
        return
    if not isinstance(cells, list):
        raise InputError(f"{msg['type']}: 'evidence' must be a list of [x, y, level]")
    for c in cells:
        if not (isinstance(c, list) and len(c) == 3 and all(_int(v) for v in c)):
            raise InputError(f"{msg['type']}: 'evidence' holds {str(c)[:40]}, not 3 integers")
        if not (0 <= c[0] < size[0] and 0 <= c[1] < size[1]):
            raise InputError(
                f"{msg['type']}: 'evidence' cell ({c[0]}, {c[1]}) is outside the {size[0]}x{size[1]} map"
            )
        if not EVIDENCE_LOW <= c[2] <= EVIDENCE_HIGH:
            raise InputError(
                f"{msg['type']}: 'evidence' level {c[2]} is not in {EVIDENCE_LOW}..{EVIDENCE_HIGH}"
            )


def _pose(msg: Message, key: str, size: tuple[int, int]) -> None:
    """``msg[key]``: absent, null, or ``[x, y, heading]`` in cells, three finite numbers, x and y
    within one map side of the map (an estimate may drift off it; no further)."""
    v = msg.get(key)
    if v is None:
        return
    if not (isinstance(v, list) and len(v) == 3 and all(map(_number, v))):
        raise InputError(f"{msg['type']}: {key!r} must be [x, y, heading], three numbers")
    w, h = size
    if not (-w <= v[0] <= 2 * w and -h <= v[1] <= 2 * h):
        raise InputError(f"{msg['type']}: {key!r} ({v[0]}, {v[1]}) is far off the {w}x{h} map")


def _xy(msg: Message, key: str, size: tuple[int, int] | None, required: bool = False) -> None:
    v = msg.get(key)
    if v is None and not required:
        return
    if not (isinstance(v, list) and len(v) == 2 and all(_int(c) for c in v)):
        raise InputError(f"{msg['type']}: {key!r} must be [x, y], two integers")
    if size is not None and not (0 <= v[0] < size[0] and 0 <= v[1] < size[1]):
        raise InputError(f"{msg['type']}: {key!r} ({v[0]}, {v[1]}) is outside the {size[0]}x{size[1]} map")


def _number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _fields(msg: Message, checks: dict[str, tuple[str, Any]]) -> None:
    """Each present, non-null ``msg[key]`` passes its check (``(what it must be, test)``)."""
    for key, (what, ok) in checks.items():
        v = msg.get(key)
        if v is not None and not ok(v):
            raise InputError(f"{msg['type']}: {key!r} must be {what}, not {str(v)[:40]}")


def _scalars(v: Any) -> bool:
    """An object of numbers, text, booleans or nulls (the link's counters, compute times)."""
    return isinstance(v, dict) and all(
        isinstance(x, (int, float, str, bool, type(None))) and not (isinstance(x, str) and len(x) > MAX_TEXT)
        for x in v.values()
    )


_FRAME_CHECKS: dict[str, tuple[str, Any]] = {
    "index": ("an integer >= 0", lambda v: _int(v) and v >= 0),
    "t": ("a number", _number),
    "status": ("a short text", lambda v: isinstance(v, str) and len(v) <= MAX_TEXT),
    "heading": ("a number", _number),
    "old_reset": ("true or false", lambda v: isinstance(v, bool)),
    "window": (
        "[x0, y0, x1, y1], four integers",
        lambda v: isinstance(v, list) and len(v) == 4 and all(map(_int, v)),
    ),
    "beams": (
        "a list of [direction, length, hit]",
        lambda v: (
            isinstance(v, list)
            and all(
                isinstance(b, list)
                and len(b) == 3
                and _number(b[0])
                and _number(b[1])
                and isinstance(b[2], bool)
                for b in v
            )
        ),
    ),
    "steps": ("an integer >= 0", lambda v: _int(v) and v >= 0),
    "length": ("a number", _number),
    "compute": ("an object of numbers", _scalars),
    "closed": ("an integer", _int),
    "range_used": ("an integer", _int),
    "link": ("an object of counters", _scalars),
}


def parse_feed_message(text: str | bytes, size: tuple[int, int] | None) -> Message:
    """A feed's message (``run``, ``tiles``, ``frame``, ``world`` or ``error``), validated.

    Parameters
    ----------
    text : str or bytes
        The WebSocket message.
    size : (width, height) or None
        The current run's map size (a ``frame``/``world``'s cells must lie on
        it); a ``run`` message brings its own.

    Raises
    ------
    InputError
        Saying what is wrong: not JSON, not an object, an unknown type, a bad
        size, true map, tile, cell, path, window or any other field.
    TooDeep
        For a message nested deeper than :data:`MAX_DEPTH`.
    """
    msg, kind = _json_object(text)
    if kind not in ("run", "tiles", "frame", "world", "error"):
        raise InputError(
            f"unknown feed message type {str(kind)[:40]!r}; known: run, tiles, frame, world, error"
        )
    if kind == "error":
        return msg
    if kind == "run":
        w: Any = msg.get("width")
        h: Any = msg.get("height")
        if not (_int(w) and _int(h) and 1 <= w <= MAX_SIDE and 1 <= h <= MAX_SIDE):
            raise InputError(f'run: "width" and "height" must be integers in [1, {MAX_SIDE}]')
        size = (w, h)
        truth = msg.get("truth")
        if (
            truth is not None
            and truth != "tiles"
            and not (
                isinstance(truth, list)
                and len(truth) == h
                and all(isinstance(row, str) and len(row) == w and set(row) <= set("012") for row in truth)
            )
        ):
            raise InputError(f'run: "truth" must be null, "tiles" or {h} rows of {w} digits 0-2')
        controls = msg.get("controls", [])
        if not (isinstance(controls, list) and all(isinstance(c, str) for c in controls)):
            raise InputError('run: "controls" must be a list of command names')
        _fields(
            msg,
            {
                "mode": ("a short text", lambda v: isinstance(v, str) and len(v) <= MAX_TEXT),
                "name": ("a short text", lambda v: isinstance(v, str) and len(v) <= MAX_TEXT),
                "planner": ("a short text", lambda v: isinstance(v, str) and len(v) <= MAX_TEXT),
                "range": ("an integer", _int),
                "connectivity": ("4 or 8", lambda v: v in (4, 8) and _int(v)),
                "speed": ("a number > 0", lambda v: _number(v) and v > 0),
                "resolution": ("a number > 0", lambda v: _number(v) and v > 0),
                "origin": (
                    "[x, y, yaw]",
                    lambda v: isinstance(v, list) and len(v) == 3 and all(map(_number, v)),
                ),
            },
        )
        _xy(msg, "start", size, required=True)
        _xy(msg, "goal", size, required=True)
        return msg
    if size is None:
        raise InputError(f'{kind}: no run yet (a feed sends its "run" message first)')
    if kind == "tiles":
        decode_tile(msg, size)
        return msg
    _cell_list(msg, "truth", size, values=True)
    _xy(msg, "goal", size)
    if kind == "world":
        _fields(msg, {"status": ("a short text", lambda v: isinstance(v, str) and len(v) <= MAX_TEXT)})
        return msg
    _cell_list(msg, "changed", size, values=True)
    for key in ("old", "trail", "path", "select", "objects"):
        _cell_list(msg, key, size, values=False)
    _evidence(msg, size)
    _pose(msg, "true_pose", size)
    _pose(msg, "estimate", size)
    _fields(msg, _FRAME_CHECKS)
    _xy(msg, "waypoint", size)
    _xy(msg, "robot", size, required=True)
    return msg


def own_origin(
    origin: str, server: tuple[str, int] | None, host_header: str | None, token: str | None
) -> bool:
    """Whether a browser's ``Origin`` is the monitor's own page.

    The page is served at ``http://HOST:PORT``; on the loopback address
    ``localhost``, ``127.0.0.1`` and ``[::1]`` name the same server.  Off it,
    where the token guards every socket, a page reached by a host name (the
    ``Host`` header it sent) is its own origin too.
    """
    try:
        parts = urlsplit(origin)
        port = parts.port or {"http": 80, "https": 443}.get(parts.scheme)
    except ValueError:
        return False
    host = parts.hostname
    if parts.scheme not in ("http", "https") or host is None:
        return False
    if (
        server is not None
        and port == int(server[1])
        and (host == str(server[0]) or (host in LOOPBACK and str(server[0]) in LOOPBACK))
    ):
        return True
    return token is not None and host_header is not None and parts.netloc == host_header


def _message_text(event: MutableMapping[str, Any]) -> str | bytes | None:
    """The payload of a WebSocket receive event; ``None`` once the peer has gone."""
    if event["type"] == "websocket.disconnect":
        return None
    text = event.get("text")
    return text if text is not None else (event.get("bytes") or b"")


class _Page:
    """One page's socket and the messages waiting for it, which its own task sends: a page
    that is slow or gone never holds up the source or the other pages."""

    def __init__(self, ws: WebSocket) -> None:
        self.ws = ws
        self.queue: asyncio.Queue[str] = asyncio.Queue()
        self.queued = 0  # characters waiting

    def put(self, text: str) -> None:
        self.queued += len(text)
        self.queue.put_nowait(text)

    async def pump(self) -> None:
        """Send what is queued, in order, until the socket fails (the page has gone)."""
        while True:
            text = await self.queue.get()
            self.queued -= len(text)
            await self.ws.send_text(text)


def _reason(e: BaseException) -> str:
    if isinstance(e, WebSocketDisconnect):
        return f"closed, code {e.code}"
    return f"{type(e).__name__}: {e}"[:200] if str(e) else type(e).__name__


class Hub:
    """The pages, the current source of messages, and the picture so far."""

    def __init__(self, token: str | None = None) -> None:
        self.token = token
        self._pages: dict[WebSocket, _Page] = {}
        self.picture = RunPicture()
        self.source: Source | None = None
        self.feed: WebSocket | None = None

    @property
    def pages(self) -> set[WebSocket]:
        """The pages' sockets connected now."""
        return set(self._pages)

    def authorised(self, ws: WebSocket) -> bool:
        """The token (off the loopback address) is right."""
        if self.token is None:
            return True
        given = ws.query_params.get("token", "")
        return secrets.compare_digest(given.encode(), self.token.encode())

    @property
    def controls(self) -> tuple[str, ...]:
        """The commands the current source takes (none without a source), as the page shows them."""
        return self.source.controls if self.source is not None else ()

    @property
    def playing(self) -> bool | None:
        """Whether the source plays (``None``: no source, or one that cannot be paused)."""
        playing = getattr(self.source, "playing", None)
        return bool(playing) if playing is not None and "pause" in self.controls else None

    async def publish(self, msg: Message) -> None:
        """Take ``msg`` into the picture and send it to every page."""
        self.picture.apply(msg)
        await self.send_all(msg)

    async def send_all(self, msg: Message) -> None:
        """Queue ``msg`` for every page; never waits for a page, never fails.

        A page whose socket failed has already left (its task logged it); one
        whose backlog passed :data:`MAX_BACKLOG` is closed (code 1013, it
        reconnects and gets the whole picture) and forgotten, with a log line.
        """
        text = json.dumps(msg)
        for ws, page in list(self._pages.items()):
            if page.queued + len(text) > MAX_BACKLOG:
                self._leave(ws, f"too slow: {page.queued + len(text):,} characters waiting")
                asyncio.get_running_loop().create_task(self._close(ws, 1013, "too slow; reconnect"))
            else:
                page.put(text)

    @staticmethod
    async def _close(ws: WebSocket, code: int, reason: str) -> None:
        with contextlib.suppress(Exception):  # it may have gone already, in any of several ways
            await ws.close(code=code, reason=reason)

    def _leave(self, ws: WebSocket, why: str) -> bool:
        """Forget a page (once), with a log line; whether it was still there."""
        if self._pages.pop(ws, None) is None:
            return False
        log.info("a page left (%s); %d remain", why, len(self._pages))
        return True

    def page_origin_ok(self, ws: WebSocket) -> bool:
        """No ``Origin`` (not a browser), or the monitor's own page: another site may not drive a run."""
        origin = ws.headers.get("origin")
        if origin is None:
            return True
        server = ws.scope.get("server")
        return own_origin(origin, tuple(server) if server else None, ws.headers.get("host"), self.token)

    async def pages_changed(self) -> None:
        """Tell the feed how many pages watch (none: a paused run plays on)."""
        if self.feed is not None:
            with contextlib.suppress(Exception):  # a feed that has gone: its own handler ends it
                await self.feed.send_json({"type": "pages", "count": len(self._pages)})

    async def page(self, ws: WebSocket) -> None:
        """One page's WebSocket: the picture so far, then every message; its commands."""
        if not self.authorised(ws) or not self.page_origin_ok(ws):
            await ws.close(code=1008)
            return
        await ws.accept()
        from ..planners.registry import PLANNERS

        page = _Page(ws)
        hello = {
            "type": "hello",
            "planners": list(PLANNERS),
            "source": self.source.kind if self.source else None,
            "playing": self.playing,
        }
        for msg in (hello, *self.picture.snapshot()):  # queued with no await between: in order
            page.put(json.dumps(msg))
        self._pages[ws] = page
        log.info("a page connected; %d connected", len(self._pages))
        pump = asyncio.create_task(page.pump())
        await self.pages_changed()
        why = "closed"
        try:
            while (text := _message_text(await ws.receive())) is not None:
                try:
                    cmd = parse_command(text, self.picture.size, self.controls)
                    assert self.source is not None  # parse_command takes no command without one
                    await self.source.command(cmd)
                except TooDeep as e:
                    why = str(e)
                    await self._close(ws, 1008, str(e))
                    break
                except InputError as e:
                    page.put(json.dumps({"type": "error", "error": str(e)}))
                else:
                    page.put(json.dumps({"type": "ok", "command": cmd["type"]}))
                    if cmd["type"] in ("play", "pause", "step"):
                        if isinstance(self.source, FeedSource):  # the feed paces itself: the same rule
                            self.source.playing = cmd["type"] == "play"
                        await self.send_all({"type": "playback", "playing": self.playing})
                if pump.done():
                    break
        except Exception as e:  # noqa: BLE001 - however the socket failed, that page has left
            why = _reason(e)
        finally:
            failed = pump.exception() if pump.done() and not pump.cancelled() else None
            if failed is not None:  # the send failed first: that says why
                why = _reason(failed)
            pump.cancel()
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await pump
            if self._leave(ws, why):
                if not self._pages and isinstance(self.source, FeedSource):
                    self.source.playing = True  # the feed plays on once no page watches
                await self.pages_changed()

    async def feed_socket(self, ws: WebSocket) -> None:
        """A feed's WebSocket (``dpp navigate/drive --monitor``): its messages go to the pages."""
        # a browser page may not feed a run (no Origin: a program, dpp navigate/drive)
        if not self.authorised(ws) or ws.headers.get("origin") is not None:
            await ws.close(code=1008)
            return
        if not isinstance(self.source, (FeedSource, type(None))) or self.feed is not None:
            # accepted first, so that the feed is told why (a refusal before it is only "HTTP 403")
            await ws.accept()
            busy = self.source.kind if self.source is not None and self.feed is None else "another feed"
            await ws.close(code=1013, reason=f"this monitor shows another run ({busy})")
            return
        await ws.accept()
        self.feed = ws
        self.source = FeedSource(self, ws)
        log.info("a feed connected")
        await self.pages_changed()
        why = "closed"
        try:
            while (text := _message_text(await ws.receive())) is not None:
                try:
                    msg = parse_feed_message(text, self.picture.size)
                except TooDeep as e:
                    why = str(e)
                    await self._close(ws, 1008, str(e))
                    break
                except InputError as e:
                    log.info("a feed message refused: %s", e)
                    with contextlib.suppress(Exception):
                        await ws.send_json({"type": "error", "error": str(e)})
                    continue
                if msg["type"] == "run":
                    self.source.controls = tuple(c for c in msg.get("controls", ()) if c in COMMANDS)
                if msg["type"] != "error":
                    await self.publish(msg)
                else:
                    await self.send_all({"type": "error", "error": str(msg.get("error"))[:MAX_TEXT]})
        except Exception as e:  # noqa: BLE001 - however the socket failed, the feed has gone
            why = _reason(e)
        finally:
            log.info("the feed left (%s)", why)
            self.feed = None
            if isinstance(self.source, FeedSource):
                self.source.controls = ()
            await self.send_all({"type": "feed_closed"})


class Source:
    """Where the run's messages come from, and what obeys the pages' commands."""

    kind = "none"
    controls: tuple[str, ...] = ()

    async def command(self, cmd: Message) -> None:
        """Carry out a page's command; a source that takes none refuses every one.

        Raises
        ------
        InputError
            The command does not apply to this source.
        """
        raise InputError(f"{cmd['type']!r} does not apply to this run")


class FeedSource(Source):
    """A run in another process: the commands go to it over its WebSocket."""

    kind = "feed"

    def __init__(self, hub: Hub, ws: WebSocket) -> None:
        self.hub, self.ws = hub, ws
        self.playing = True

    async def command(self, cmd: Message) -> None:
        """Forward a page's command to the run feeding the monitor.

        Raises
        ------
        InputError
            The feed's socket has gone.
        """
        try:
            await self.ws.send_json({"type": "command", "command": cmd})
        except Exception:  # noqa: BLE001 - however the socket failed, the feed has gone
            raise InputError("the run feeding this monitor has gone") from None


class DemoSource(Source, Playback):
    """A simulation run by the server itself, in a loop, under the pages' control.

    Each cycle runs in a worker thread (a cycle may compile kernels the first
    time); the pages' commands act between cycles.
    """

    kind = "demo"
    controls = (*SIM_CONTROLS, "restart")

    def __init__(
        self,
        hub: Hub,
        *,
        map_name: str = "u_trap.txt",
        start: tuple[int, int] = (24, 24),
        goal: tuple[int, int] = (24, 3),
        planner: str = "dpp",
        detective_range: int = 5,
        speed: float = 20.0,
        hold_s: float = 3.0,
    ) -> None:
        from ..world.io import data_path, load_map

        self.hub = hub
        self.grid = load_map(data_path(map_name))
        self.start, self.goal = start, goal
        self.planner_name, self.detective_range = planner, detective_range
        self.speed, self.hold_s = speed, hold_s
        self.playing = True
        self.steps = 0  # single steps asked for while paused
        self.sim: Any = None
        self.encoder = FrameEncoder(self.controls)
        self._outbox: list[Message] = []
        self._lock = asyncio.Lock()
        self._wake = asyncio.Event()
        self._restart = True

    def _observe(self, sim: Any, frame: Any) -> None:  # in the worker thread
        if frame.index == 0:
            self._outbox += self.encoder.run_messages(sim, "demo", self.speed)
        self._outbox += self.encoder.frame_messages(sim, frame)

    async def _flush(self) -> None:
        out, self._outbox = self._outbox, []
        for msg in out:
            await self.hub.publish(msg)

    def _new_sim(self) -> Any:
        from ..planners.registry import make_planner, needs_known_map
        from ..simulation.navigate import Simulator, prepare_run
        from ..world.grid import FREE, Grid

        grid = self.grid
        if self.sim is not None:  # keep the obstacles added or removed so far
            state = self.sim.world.static.copy()
            state[self.start[1], self.start[0]] = FREE
            grid = Grid(state, name=self.grid.name)
        planner = make_planner(self.planner_name, detective_range=self.detective_range)
        return Simulator(
            grid,
            self.start,
            self.goal,
            planner,
            known_map=needs_known_map(self.planner_name),
            observers=[self._observe],
            before_clock=prepare_run,
        )

    async def _sleep(self, seconds: float) -> None:
        with contextlib.suppress(TimeoutError):
            await asyncio.wait_for(self._wake.wait(), seconds)
        self._wake.clear()

    async def run(self) -> None:
        """Run the simulation for ever (until cancelled)."""
        loop = asyncio.get_running_loop()
        ended_at: float | None = None
        while True:
            if self._restart:
                self._restart = False
                async with self._lock:
                    self.sim = await asyncio.to_thread(self._new_sim)
                await self._flush()
                ended_at = None
            if not self.sim.running:
                now = loop.time()
                ended_at = now if ended_at is None else ended_at
                if now - ended_at >= self.hold_s:
                    self._restart = True
                else:
                    await self._sleep(0.1)
                continue
            ended_at = None
            if self.playing or self.steps:
                self.steps = max(0, self.steps - 1)
                async with self._lock:
                    await asyncio.to_thread(self.sim.step)
                await self._flush()
                await self._sleep(1.0 / self.speed)
            else:
                await self._sleep(0.5)

    async def command(self, cmd: Message) -> None:
        """Carry out a page's command on the demo: restart with a planner and range, edit an obstacle or the
        goal, or a play control.

        Raises
        ------
        InputError
            An edit before the simulation exists, or one the simulation refuses.
        """
        kind = cmd["type"]
        if kind == "restart":
            self.planner_name, self.detective_range = cmd["planner"], int(cmd["range"])
            self._restart = True
        elif kind in ("obstacle", "goal"):
            async with self._lock:
                if self.sim is None:
                    raise InputError("no simulation yet")
                # the loop is held between cycles (the lock): the edit is carried out now
                outcome: list[InputError | None] = []
                self.sim.controls.put(edit_of(cmd), outcome.append)
                self.sim.carry_out_controls()
                if outcome and outcome[0] is not None:
                    raise outcome[0]
                if kind == "goal":
                    self.goal = self.sim.goal
                await self.hub.publish(self.encoder.world_message(self.sim.view))
        else:
            self.play_control(cmd)
        self._wake.set()


class ReplaySource(Source, Playback):
    """A recorded run, frame by frame, with a time slider (``seek``), read from the
    recording's index as it plays (:class:`~dplusplus.monitor.replay.Replay`)."""

    kind = "replay"
    controls = ("play", "pause", "step", "speed", "seek")

    def __init__(self, hub: Hub, replay: Replay, speed: float = 20.0) -> None:
        self.hub, self.replay = hub, replay
        self.speed, self.playing, self.steps = speed, False, 0
        self._wake = asyncio.Event()
        self._lock = asyncio.Lock()  # one reader of the file at a time: a seek or the next frame

    @property
    def pos(self) -> int:
        """The frame shown."""
        return self.replay.pos

    async def _show(self, index: int) -> None:
        """Frame ``index``, rebuilt from the checkpoint before it, sent whole."""
        async with self._lock:
            picture, messages = await asyncio.to_thread(self.replay.seek, index)
        self.hub.picture = picture
        for msg in messages:
            await self.hub.send_all(msg)

    async def run(self) -> None:
        """Play the recording: publish its frames at the set speed while playing or stepping, else wait."""
        await self._show(0)
        while True:
            if (self.playing or self.steps) and self.pos + 1 < self.replay.frames:
                self.steps = max(0, self.steps - 1)
                async with self._lock:
                    messages = await asyncio.to_thread(self.replay.next)
                for msg in messages or []:
                    await self.hub.publish(msg)
                delay = 1.0 / self.speed
            else:
                self.steps = 0
                delay = 0.5
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(self._wake.wait(), delay)
            self._wake.clear()

    async def command(self, cmd: Message) -> None:
        """Carry out a page's command: ``seek`` pauses and shows that frame; the rest are play controls."""
        kind = cmd["type"]
        if kind == "seek":
            self.playing = False
            await self._show(int(cmd["index"]))
        else:
            self.play_control(cmd)
        self._wake.set()


def _report_end(task: asyncio.Task[None]) -> None:
    """A source that stopped by an error says so (its pages would otherwise just see it freeze)."""
    if not task.cancelled() and task.exception() is not None:
        e = task.exception()
        log.error("the run's source stopped: %s: %s", type(e).__name__, e)


def create_app(hub: Hub, source: DemoSource | ReplaySource | None = None) -> Starlette:
    """The Starlette app of ``hub``; ``source`` (a demo, a replay) runs while the app does."""

    @contextlib.asynccontextmanager
    async def lifespan(app: Starlette) -> AsyncIterator[None]:
        task = None
        if source is not None:
            hub.source = source
            task = asyncio.create_task(source.run())
            task.add_done_callback(_report_end)
        try:
            yield
        finally:
            if task is not None:
                task.cancel()
                with contextlib.suppress(asyncio.CancelledError, Exception):
                    await task

    async def index(request: Any) -> FileResponse:
        return FileResponse(STATIC / "index.html", headers={"Cache-Control": "no-store"})

    async def favicon(request: Any) -> Response:
        return Response(status_code=204)

    return Starlette(
        routes=[
            Route("/", index),
            Route("/favicon.ico", favicon),
            WebSocketRoute("/ws", hub.page),
            WebSocketRoute("/feed", hub.feed_socket),
            Mount("/static", StaticFiles(directory=STATIC), name="static"),
        ],
        lifespan=lifespan,
    )


def new_token(host: str) -> str | None:
    """A random token for a server bound to ``host``; ``None`` on the loopback address."""
    return None if host in LOOPBACK else secrets.token_urlsafe(16)


__all__ = [
    "COMMANDS",
    "MAX_MESSAGE",
    "DemoSource",
    "FeedSource",
    "Hub",
    "ReplaySource",
    "Source",
    "create_app",
    "new_token",
    "own_origin",
    "parse_command",
    "parse_feed_message",
]
