"""A seeded fault layer for one direction of a link: frames that lose a byte,
bit flips, duplicated frames, delays and outages.

``drop`` is a rate per frame (a frame loses one of its bytes, as when a UART
misses a start bit), so ``drop=0.1`` loses about one frame in ten whatever its
length; ``flip`` is a rate per byte (a bit error rate times eight), so long
frames are hit more often than short ones, as on a noisy radio.

It sits between any two endpoints: bytes go in with :meth:`FaultLayer.push`
and come out, possibly damaged and later, from :meth:`FaultLayer.pull`.  The
order of bytes is kept, as on a serial line; a delay holds back a frame and
everything after it.  :class:`FaultyLink` pairs two layers, one per direction.
"""

from __future__ import annotations

import math
import random
from collections import deque
from dataclasses import dataclass, field, replace

from ..errors import InputError, parse_float

_KEYS = ("drop", "flip", "dup", "delay", "outage", "cut", "flood", "echo")
#: Keys whose value is a count or a time, not a probability.
_NOT_PROBABILITIES = ("delay", "cut", "flood", "echo")
#: Seconds between two bursts of ``flood``.
FLOOD_EVERY_S = 1.0


@dataclass(frozen=True)
class FaultSpec:
    """What to inject.

    Attributes
    ----------
    drop : float
        Probability that a frame loses one of its bytes (per frame).
    flip : float
        Probability that a byte has one of its bits flipped (per byte).
    dup : float
        Probability that a frame (its leading 0x00s, its bytes and the 0x00
        that closes it) is sent twice.
    delay : float
        Extra latency per frame, uniform in [0, delay] seconds.
    outages : tuple of (start_s, duration_s)
        Spans, measured from the layer's start, in which every byte is lost.
    cut : float, optional
        From this many seconds after the layer's start on, every byte is lost
        for good (a line that fails one way, when only one direction has it).
    flood : float
        Bytes of random garbage thrown into the line in a burst every
        :data:`FLOOD_EVERY_S` (they take the line's time too) ...
    flood_start : float
        ... from this many seconds after the layer's start on.
    echo : float, optional
        From this many seconds on, the far end loops what it receives back to
        the sender and neither hears nor speaks itself (handled by the endpoint
        that owns the layers, ``dpp robot-sim``).
    """

    drop: float = 0.0
    flip: float = 0.0
    dup: float = 0.0
    delay: float = 0.0
    outages: tuple[tuple[float, float], ...] = field(default_factory=tuple)
    cut: float | None = None
    flood: float = 0.0
    flood_start: float = 0.0
    echo: float | None = None

    @classmethod
    def parse(cls, text: str) -> FaultSpec:
        """Parse ``drop=0.1,flip=0.01,dup=0.02,delay=0.05,outage=3@20``.

        ``outage=D@T`` is a D-second outage starting T seconds in; it may be
        given more than once.  ``cut=T`` loses every byte from T seconds on,
        ``flood=B@T`` throws in B garbage bytes a second from T s on (``@T``
        optional: from the start), ``echo=T`` loops the
        line back from T seconds on.  An empty string (or ``none``) means no faults.

        Raises
        ------
        InputError
            One line naming the part that does not parse.
        """
        values: dict[str, float] = {}
        outages: list[tuple[float, float]] = []
        text = text.strip()
        if text.lower() in ("", "none"):
            return cls()
        for part in text.split(","):
            key, eq, value = part.strip().partition("=")
            key = key.strip().lower()
            if not eq or key not in _KEYS:
                raise InputError(
                    f"--faults: {part.strip()!r} is not one of "
                    f"{', '.join(k + '=' for k in _KEYS)} (e.g. drop=0.1,outage=3@20)"
                )
            if key == "outage":
                dur, at, start = value.partition("@")
                if not at:
                    raise InputError(f"--faults: outage={value} must be DURATION@START, e.g. 3@20")
                d, t = _number(dur, "outage duration"), _number(start, "outage start")
                outages.append((t, d))
                continue
            if key == "flood" and "@" in value:
                size, _, start = value.partition("@")
                values["flood_start"] = _number(start, "flood start")
                value = size
            if key in values:
                raise InputError(f"--faults: {key}= is given twice")
            x = _number(value, key)
            if key not in _NOT_PROBABILITIES and x > 1:
                raise InputError(f"--faults: {key}={value} is a probability, it must be in [0, 1]")
            values[key] = x
        return cls(outages=tuple(outages), **values)

    def __str__(self) -> str:
        keys = ("drop", "flip", "dup", "delay")
        parts = [f"{k}={getattr(self, k):g}" for k in keys if getattr(self, k)]
        parts += [f"flood={self.flood:g}@{self.flood_start:g}"] if self.flood else []
        parts += [f"outage={d:g}@{t:g}" for t, d in self.outages]
        parts += [f"{k}={getattr(self, k):g}" for k in ("cut", "echo") if getattr(self, k) is not None]
        return ",".join(parts) or "none"

    @property
    def clean(self) -> bool:
        """True when nothing is injected."""
        return not (
            self.drop
            or self.flip
            or self.dup
            or self.delay
            or self.outages
            or self.flood
            or self.cut is not None
            or self.echo is not None
        )

    def one_way(self) -> FaultSpec:
        """The faults without those that act on one direction only (``cut``, ``flood``,
        ``echo``): what ``dpp robot-sim`` puts on the robot's output, the whole spec
        going on its input."""
        return replace(self, cut=None, flood=0.0, flood_start=0.0, echo=None)


def _number(text: str, what: str) -> float:
    x = parse_float(text.strip())
    if x is None:
        raise InputError(f"--faults: {what} {text.strip()!r} is not a number")
    if not math.isfinite(x) or x < 0:
        raise InputError(f"--faults: {what} {text.strip()!r} must be a finite number >= 0")
    return x


@dataclass
class FaultCounts:
    """What a layer did."""

    bytes_in: int = 0
    bytes_out: int = 0
    bytes_dropped: int = 0
    frames_hit: int = 0
    bits_flipped: int = 0
    frames_duplicated: int = 0
    bytes_lost_in_outage: int = 0
    bytes_cut: int = 0
    bytes_flooded: int = 0


class FaultLayer:
    """One direction of a faulty line.

    Parameters
    ----------
    spec : FaultSpec or str
        The faults (a string is parsed with :meth:`FaultSpec.parse`).
    seed : int or str
        Seeds the layer's own random generator: the same seed, the same faults.
    start : float
        The clock reading that outages are measured from.
    baud : float, optional
        If given, the layer also models the line's speed: a byte takes 10 bit
        times, one after another (for runs on a fake clock).
    """

    def __init__(
        self,
        spec: FaultSpec | str = FaultSpec(),
        seed: int | str = 0,
        *,
        start: float = 0.0,
        baud: float | None = None,
    ) -> None:
        self.spec = FaultSpec.parse(spec) if isinstance(spec, str) else spec
        self.rng = random.Random(f"faults:{seed}")
        self.start = start
        self.byte_s = 10.0 / baud if baud else 0.0
        self.counts = FaultCounts()
        self._queue: deque[tuple[float, bytes]] = deque()
        self._free = start  # when the line (or the FIFO) is next free
        self._in_body = False  # the last byte pushed was inside a frame's body
        self._floods = 0  # flood bursts thrown in so far

    def in_outage(self, now: float) -> bool:
        """True while an outage of the spec is on."""
        t = now - self.start
        return any(s <= t < s + d for s, d in self.spec.outages)

    def is_cut(self, now: float) -> bool:
        """True once the spec's ``cut`` has come."""
        return self.spec.cut is not None and now - self.start >= self.spec.cut

    def _next_flood(self) -> float | None:
        if not self.spec.flood:
            return None
        return self.start + self.spec.flood_start + self._floods * FLOOD_EVERY_S

    def _flood(self, now: float) -> None:
        """Throw in the garbage bursts due by ``now``; they hold the line as bytes do."""
        due = self._next_flood()
        while due is not None and due <= now:
            burst = self.rng.randbytes(int(self.spec.flood))
            self._floods += 1
            self.counts.bytes_flooded += len(burst)
            self._free = max(due, self._free) + len(burst) * self.byte_s
            self._queue.append((self._free, burst))
            self._in_body = bool(burst) and burst[-1] != 0
            due = self._next_flood()

    def _hits(self, p: float, n: int) -> list[int]:
        """Indices in ``range(n)`` hit by an event of probability ``p`` each.

        Draws the geometric gaps between hits, not one number per byte.
        """
        if p <= 0.0:
            return []
        if p >= 1.0:
            return list(range(n))
        out: list[int] = []
        i, log_q = -1, math.log1p(-p)
        while True:
            i += 1 + int(math.log(1.0 - self.rng.random()) / log_q)
            if i >= n:
                return out
            out.append(i)

    def _damage(self, seg: bytes, new_frame: bool = True) -> bytes:
        """Flip bits (per byte); drop one byte of a frame that starts in ``seg`` (per frame)."""
        spec = self.spec
        if not (spec.drop or spec.flip):
            return seg
        out = bytearray(seg)
        for i in self._hits(spec.flip, len(out)):
            out[i] ^= 1 << self.rng.randrange(8)
            self.counts.bits_flipped += 1
        if new_frame and spec.drop and out and self.rng.random() < spec.drop:
            del out[self.rng.randrange(len(out))]
            self.counts.bytes_dropped += 1
            self.counts.frames_hit += 1
        return bytes(out)

    def push(self, data: bytes, now: float) -> None:
        """Send ``data`` into the line at time ``now``."""
        if not data:
            return
        data = bytes(data)
        self._flood(now)
        self.counts.bytes_in += len(data)
        if self.is_cut(now):
            self.counts.bytes_cut += len(data)
            return
        if self.in_outage(now):
            self.counts.bytes_lost_in_outage += len(data)
            return
        segments, begin = [], 0
        while begin < len(data):
            # a frame: leading 0x00s, its stuffed bytes, up to and with its closing 0x00;
            # a piece that continues the body of the last push's frame is no new frame
            new_frame = not (begin == 0 and self._in_body and data[0] != 0)
            body = begin
            while body < len(data) and data[body] == 0:
                body += 1
            end = data.find(b"\x00", body)
            end = len(data) if end < 0 else end + 1
            segments.append((data[begin:end], new_frame and body < end))
            begin = end
        self._in_body = data[-1] != 0
        for seg, new_frame in segments:
            copies = 2 if self.spec.dup and self.rng.random() < self.spec.dup else 1
            self.counts.frames_duplicated += copies - 1
            for _ in range(copies):
                piece = self._damage(seg, new_frame)
                due = now + (self.rng.uniform(0.0, self.spec.delay) if self.spec.delay else 0.0)
                due = max(due, self._free) + len(piece) * self.byte_s
                self._free = due
                if piece:
                    self._queue.append((due, piece))

    def pull(self, now: float) -> bytes:
        """The bytes that have come out of the line by ``now``."""
        self._flood(now)
        out = bytearray()
        while self._queue and self._queue[0][0] <= now:
            out += self._queue.popleft()[1]
        self.counts.bytes_out += len(out)
        return bytes(out)

    def next_due(self) -> float | None:
        """When the next bytes come out, or the next flood burst goes in (None: neither)."""
        times = [t for t in (self._queue[0][0] if self._queue else None, self._next_flood()) if t is not None]
        return min(times) if times else None


class FaultyLink:
    """Both directions between endpoints A and B, each with its own seeded layer."""

    def __init__(
        self,
        spec: FaultSpec | str = FaultSpec(),
        seed: int = 0,
        *,
        start: float = 0.0,
        baud: float | None = None,
    ) -> None:
        self.a_to_b = FaultLayer(spec, f"{seed}:ab", start=start, baud=baud)
        self.b_to_a = FaultLayer(spec, f"{seed}:ba", start=start, baud=baud)

    def next_due(self) -> float | None:
        """When either direction next lets bytes out or floods (None: neither has anything due)."""
        times = [t for t in (self.a_to_b.next_due(), self.b_to_a.next_due()) if t is not None]
        return min(times) if times else None
