"""A recording (``--record RUN.mcap``) as the monitor's messages, for ``dpp monitor RUN.mcap``.

:class:`Replay` reads the file in one streaming pass to index it: the log
time of each frame's ``/dpp/cycle`` message, its compute time and range,
and every :data:`CHECKPOINT_EVERY` frames a checkpoint of the picture (the
knowledge, OLD cells and true map, zlib-compressed, the trail).  A frame is
then shown by restoring the checkpoint before it and reading on from the
MCAP's chunk index up to it (:meth:`Replay.seek`); playing reads on from
there (:meth:`Replay.next`).  Memory is bounded by the map and the
checkpoints, never cells x frames: past :data:`CHECKPOINT_BYTES` of
checkpoints, every other one is dropped and the spacing doubles.

The messages are those of :mod:`.encode`: ``run``, ``tiles`` (the true map,
the knowledge at the start, a large change) and one ``frame`` per cycle.
"""

from __future__ import annotations

import bisect
import json
import os
import stat
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ..navigation.tiles import EVIDENCE_OFFSET, apply_evidence
from ..planners.dpp import detective_window
from ..world.grid import BLOCKED, Grid
from .encode import MAX_LIST_CELLS, Message, RunPicture, tile_messages

REPLAY_CONTROLS = ("play", "pause", "step", "speed", "seek")
#: Frames between two checkpoints at first (a seek reads at most this many frames' messages).
CHECKPOINT_EVERY = 32
#: The most bytes of checkpoints kept; beyond it they are thinned.
CHECKPOINT_BYTES = 64 * 2**20


def _regular_file(path: Path) -> None:
    """Refuse, from its ``stat`` (which never blocks), anything but a regular file."""
    try:
        st = os.stat(path)
    except OSError as exc:
        raise InputError(f"cannot read the recording {path}: {exc.strerror or exc}") from None
    if not stat.S_ISREG(st.st_mode):
        kind = (
            "a directory"
            if stat.S_ISDIR(st.st_mode)
            else "a FIFO (named pipe)"
            if stat.S_ISFIFO(st.st_mode)
            else "a device"
            if stat.S_ISCHR(st.st_mode) or stat.S_ISBLK(st.st_mode)
            else "not a regular file"
        )
        raise InputError(f"monitor: {path} is {kind}, not a recording")


@dataclass
class _State:
    """What the messages read so far add up to."""

    geo: Grid | None = None
    known: np.ndarray | None = None
    old: np.ndarray | None = None
    truth: np.ndarray | None = None
    evidence: np.ndarray | None = None  # the host's evidence levels, int8, once recorded
    robot: list[int] | None = None
    trajectory: list[list[int]] = field(default_factory=list)
    plan: list[list[int]] | None = None
    plan_raw: tuple[str, bytes] | None = None  # the last /plan, decoded only when needed
    indexing: bool = False  # the first pass: no lists of what changed are needed
    previous: list[int] | None = None  # the robot's cell at the previous frame
    # what changed since the last frame
    changed: list[list[int]] = field(default_factory=list)
    fresh_old: list[list[int]] = field(default_factory=list)
    truth_changed: list[list[int]] = field(default_factory=list)
    evidence_changed: list[list[int]] = field(default_factory=list)
    tiles: set[str] = field(default_factory=set)


@dataclass
class _Checkpoint:
    index: int
    time: int  # log time of the frame's /dpp/cycle message
    known: bytes | None
    old: bytes | None
    truth: bytes | None
    evidence: bytes | None  # the levels minus EVIDENCE_OFFSET, a byte a cell
    robot: list[int] | None
    previous: list[int] | None
    trajectory: np.ndarray
    plan: np.ndarray | None

    @property
    def nbytes(self) -> int:
        layers = (self.known, self.old, self.truth, self.evidence)
        return sum(len(b) for b in layers if b) + self.trajectory.nbytes


def _z(a: np.ndarray | None) -> bytes | None:
    return None if a is None else zlib.compress(np.ascontiguousarray(a, dtype=np.uint8).tobytes(), 1)


def _unz(b: bytes | None, shape: tuple[int, int], dtype: Any = np.uint8) -> np.ndarray | None:
    return (
        None if b is None else np.frombuffer(zlib.decompress(b), dtype=np.uint8).reshape(shape).astype(dtype)
    )


def _levels(stored: np.ndarray | None) -> np.ndarray | None:
    """Evidence levels from a checkpoint's bytes (each the level minus ``EVIDENCE_OFFSET``)."""
    return None if stored is None else (stored + EVIDENCE_OFFSET).astype(np.int8)


class Replay:
    """A recording, indexed for replay in bounded memory.

    Use :meth:`open`; then :attr:`run` (the ``run`` message), :attr:`frames`
    (how many), :meth:`seek` and :meth:`next`.
    """

    def __init__(self, path: Path, stream: Any, reader: Any) -> None:
        self.path, self._stream, self._reader = path, stream, reader
        self.times: list[int] = []
        self.compute: list[float | None] = []
        self.ranges: list[int] = []
        self.checkpoints: list[_Checkpoint] = []
        self.every = CHECKPOINT_EVERY
        self.first: dict[str, Any] | None = None
        self.run: Message = {}
        self.state = _State()
        self._geo: Grid | None = None
        self.pos = -1
        self._iter: Any = None

    # -- opening: one pass ----------------------------------------------------------------
    @classmethod
    def open(cls, path: str | Path) -> Replay:
        """Index the recording at ``path``.

        Raises
        ------
        InputError
            If it is not a regular file, cannot be read, is not a recording or
            holds no frames.
        """
        from ..ros.messages import require
        from ..ros.record import CutOffReader, is_cut_off, warn_cut_off

        reader_mod = require("mcap.reader")
        path = Path(path)
        _regular_file(path)
        try:
            # O_NONBLOCK: should the file have turned into a FIFO since the stat, no wait
            fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
        except OSError as exc:
            raise InputError(f"cannot read the recording {path}: {exc.strerror or exc}") from None
        stream = os.fdopen(fd, "rb")
        try:
            if not stat.S_ISREG(os.fstat(fd).st_mode):
                raise InputError(f"monitor: {path} is not a regular file, not a recording")
            cut = is_cut_off(stream)
            reader = CutOffReader(stream) if cut else reader_mod.make_reader(stream)
            replay = cls(path, stream, reader)
            replay._index()
            if cut and replay.times:  # each seek reads from the file's start: it has no index
                warn_cut_off(path, len(replay.times))
        except InputError:
            stream.close()
            raise
        except Exception as exc:  # noqa: BLE001 - the mcap reader and the decoders raise many types
            stream.close()
            raise InputError(f"{path}: not a readable recording ({type(exc).__name__}: {exc})") from None
        if not replay.times:
            stream.close()
            raise InputError(f"monitor: {path} holds no frames")
        return replay

    def _index(self) -> None:
        state = _State(indexing=True)
        for schema, channel, message in self._reader.iter_messages(log_time_order=True):
            info = self._take(state, schema, channel, message)
            if info is None:
                continue
            if self.first is None:
                self.first = info
            index = len(self.times)
            self.times.append(int(message.log_time))
            self.compute.append(None if info.get("compute_s") is None else float(info["compute_s"]))
            self.ranges.append(int(info.get("range_used") or 0))
            if index % self.every == 0:
                self._checkpoint(state, index)
            self._settle(state, info)
        self._geo = state.geo
        if self.first is not None:
            self.run = self._run_message(self.first)

    def _checkpoint(self, state: _State, index: int) -> None:
        self._decode_paths(state)
        self.checkpoints.append(
            _Checkpoint(
                index,
                self.times[index],
                _z(state.known),
                _z(state.old),
                _z(state.truth),
                None if state.evidence is None else _z(state.evidence.astype(np.int16) - EVIDENCE_OFFSET),
                state.robot,
                state.previous,  # the frame's own cycle is read again from here: the cell before it
                np.asarray(state.trajectory, dtype=np.int32).reshape(-1, 2),
                None if state.plan is None else np.asarray(state.plan, dtype=np.int32),
            )
        )
        if sum(c.nbytes for c in self.checkpoints) > CHECKPOINT_BYTES and len(self.checkpoints) > 2:
            self.every *= 2
            self.checkpoints = [c for c in self.checkpoints if c.index % self.every == 0]

    def _run_message(self, first: dict[str, Any]) -> Message:
        r_set = min((r for r in self.ranges if r > 0), default=0)
        return {
            "type": "run",
            "mode": "replay",
            "width": int(first["width"]),
            "height": int(first["height"]),
            "name": "recording",
            "truth": "tiles" if self.checkpoints[0].truth is not None else None,
            "start": self.checkpoints[0].trajectory[0].tolist()
            if len(self.checkpoints[0].trajectory)
            else list(first["robot"]),
            "goal": list(first["goal"]),
            "planner": first.get("algo", "?"),
            "range": r_set,
            "connectivity": 8,
            "controls": list(REPLAY_CONTROLS),
            "speed": 20.0,
            "frames": len(self.times),
            "resolution": first.get("resolution"),
            "origin": first.get("origin"),
        }

    # -- reading messages into the state ----------------------------------------------------
    @staticmethod
    def _take(state: _State, schema: Any, channel: Any, message: Any) -> dict[str, Any] | None:
        """Apply one MCAP message to ``state``; a cycle's JSON once its frame is complete."""
        from ..ros import convert
        from ..ros.messages import deserialize

        topic = channel.topic
        if topic in ("/map", "/map_true", "/dpp/old"):
            grid = convert.grid_from_occupancy(deserialize(message.data, schema.name))
            state.geo = grid
            if topic == "/map":
                if state.known is None or state.known.shape != grid.state.shape:
                    state.tiles.add("knowledge")
                elif not state.indexing:
                    ys, xs = np.nonzero(grid.state != state.known)
                    state.changed += np.column_stack([xs, ys, grid.state[ys, xs]]).tolist()
                state.known = grid.state.copy()
            elif topic == "/map_true":
                if state.truth is None or state.truth.shape != grid.state.shape:
                    state.tiles.add("truth")
                else:
                    ys, xs = np.nonzero(grid.state != state.truth)
                    state.truth_changed += np.column_stack([xs, ys, grid.state[ys, xs]]).tolist()
                state.truth = grid.state.copy()
            else:
                old = grid.state == BLOCKED
                if state.old is None or old.shape != state.old.shape or bool((state.old & ~old).any()):
                    state.tiles.add("old")  # reset (or first): the whole layer
                else:
                    ys, xs = np.nonzero(old & ~state.old)
                    state.fresh_old += np.column_stack([xs, ys]).tolist()
                state.old = old
            return None
        if state.geo is None:
            return None
        if topic == "/robot_pose":
            state.robot = list(convert.cell_of_pose(state.geo, deserialize(message.data, schema.name).pose))
        elif topic == "/plan":
            state.plan_raw = (schema.name, message.data)
        elif topic == "/dpp/cycle":
            info: dict[str, Any] = json.loads(deserialize(message.data, schema.name).data)
            if state.known is not None and info["changed"]:
                c = np.asarray(info["changed"], dtype=np.int64)
                state.known[c[:, 1], c[:, 0]] = c[:, 2]
                state.changed += info["changed"]
            if state.old is not None and info["select"]:
                c = np.asarray(info["select"], dtype=np.int64)
                state.old[c[:, 1], c[:, 0]] = True
                state.fresh_old += info["select"]
            here = state.robot if state.robot is not None else info["robot"]
            # the trail from the cycles' cells: decoding /trajectory would cost its length every frame
            if not state.trajectory or state.trajectory[-1] != here:
                state.trajectory.append(list(here))
            info["robot"] = here
            if info.get("evidence_tiles"):  # the whole picture (taken out of info below)
                state.tiles.add("evidence")
            elif not state.indexing and info.get("evidence"):
                state.evidence_changed += info["evidence"]
            state.evidence, _ = apply_evidence(state.evidence, info)
            return info
        return None

    @staticmethod
    def _decode_paths(state: _State) -> None:
        """Decode the last /plan, if not yet."""
        from ..ros import convert
        from ..ros.messages import deserialize

        if state.plan_raw is not None and state.geo is not None:
            cells = convert.cells_of_path(state.geo, deserialize(state.plan_raw[1], state.plan_raw[0]))
            state.plan = [list(c) for c in cells] or None
            state.plan_raw = None

    @staticmethod
    def _settle(state: _State, info: dict[str, Any]) -> None:
        """The frame is out: what changed since it starts again."""
        state.changed, state.fresh_old, state.truth_changed = [], [], []
        state.evidence_changed = []
        state.tiles = set()
        state.previous = list(info["robot"])

    def _messages(self, state: _State, info: dict[str, Any], index: int) -> list[Message]:
        """The ``tiles`` and ``frame`` messages of frame ``index`` (``info``: its cycle)."""
        self._decode_paths(state)
        w, h = int(info["width"]), int(info["height"])
        out: list[Message] = []
        tiles = set(state.tiles)
        if len(state.changed) > MAX_LIST_CELLS:
            tiles.add("knowledge")
        if len(state.fresh_old) > MAX_LIST_CELLS:
            tiles.add("old")
        if len(state.evidence_changed) > MAX_LIST_CELLS:
            tiles.add("evidence")
        layers = {"truth": state.truth, "knowledge": state.known, "old": state.old}
        for name in ("truth", "knowledge", "old"):
            layer = layers[name]
            if name in tiles and layer is not None:
                out += tile_messages(name, layer.astype(np.uint8))
        evidence: list[list[int]] | None = None
        if state.evidence is not None:
            evidence = state.evidence_changed
            if "evidence" in tiles:
                out += tile_messages("evidence", state.evidence.astype(np.int16) - EVIDENCE_OFFSET)
                evidence = []
        done = [c for c in self.compute[: index + 1] if c is not None]
        c = np.asarray(done)
        r = self.ranges[index]
        at = state.previous if state.previous is not None else info["robot"]  # where it decided
        window = list(detective_window(int(at[0]), int(at[1]), r, w, h)) if r > 0 and index > 0 else None
        beams = [
            [
                (float(info["heading_deg"]) + float(reading["angle_deg"])) % 360.0,
                float(reading["cm"]) / (float(info.get("resolution") or 0.3) * 100.0),
                True,
            ]
            for reading in info.get("ranges") or []
            if reading.get("cm") is not None
        ]
        out.append(
            {
                "type": "frame",
                "index": index,
                "t": float(info["t"]),
                "status": info["status"],
                "robot": list(info["robot"]),
                "heading": float(info["heading_deg"]),
                "goal": list(info["goal"]),
                "changed": [] if "knowledge" in tiles else state.changed,
                "truth": [] if "truth" in tiles else state.truth_changed,
                "old": [] if "old" in tiles else state.fresh_old,
                "old_reset": False,
                "path": state.plan,
                "window": window,
                "select": info.get("select"),
                "waypoint": info.get("waypoint"),
                "beams": beams,
                "objects": info.get("objects") or [],
                "evidence": evidence,
                "true_pose": info.get("true_pose"),
                "estimate": info.get("estimate"),
                "steps": int(info["steps"]),
                "length": float(info["length"]),
                "compute": {
                    "last": info.get("compute_s"),
                    "median": float(np.median(c)) if c.size else None,
                    "p99": float(np.percentile(c, 99)) if c.size else None,
                },
                "closed": info.get("closed"),
                "range_used": r if index > 0 else None,
                "link": None,
            }
        )
        return out

    # -- showing frames -----------------------------------------------------------------------
    @property
    def frames(self) -> int:
        """The number of frames in the recording."""
        return len(self.times)

    def _restore(self, cp: _Checkpoint) -> _State:
        w, h = int(self.run["width"]), int(self.run["height"])
        return _State(
            geo=None,
            known=_unz(cp.known, (h, w)),
            old=_unz(cp.old, (h, w), bool),
            truth=_unz(cp.truth, (h, w)),
            evidence=_levels(_unz(cp.evidence, (h, w), np.int16)),
            robot=cp.robot,
            trajectory=cp.trajectory.tolist(),
            plan=None if cp.plan is None else cp.plan.tolist(),
            previous=cp.previous,
        )

    def _read_on(self, after: int, until: int | None) -> Any:
        """The MCAP's messages logged after ``after`` (ns) and, if given, up to ``until``."""
        return iter(
            self._reader.iter_messages(
                starting_at=after + 1, ending_before=None if until is None else until + 1
            )
        )

    def seek(self, index: int) -> tuple[RunPicture, list[Message]]:
        """Frame ``index`` (clamped to the recording): its picture, and the messages that
        draw it whole on a page (the ``run``, the layers as ``tiles``, the frame with its trail)."""
        index = max(0, min(index, self.frames - 1))
        cp = self.checkpoints[bisect.bisect_right([c.index for c in self.checkpoints], index) - 1]
        # the checkpoint is taken before its frame's own changes: read that frame again
        state = self._restore(cp)
        state.geo = self._geometry()
        start = self.times[cp.index - 1] if cp.index > 0 else -1
        messages = self._read_on(start, self.times[index])
        frame: Message | None = None
        i = cp.index
        for schema, channel, message in messages:
            info = self._take(state, schema, channel, message)
            if info is None:
                continue
            if i == index:
                frame = self._messages(state, info, i)[-1]
            self._settle(state, info)
            i += 1
            if i > index:
                break
        assert frame is not None
        self.state, self.pos, self._iter = state, index, None
        picture = self._picture(state, frame)
        return picture, picture.snapshot()

    def next(self) -> list[Message] | None:
        """The messages of the frame after the one shown, or ``None`` at the end."""
        if self.pos + 1 >= self.frames:
            return None
        if self._iter is None:
            self._iter = self._read_on(self.times[self.pos], None)
        for schema, channel, message in self._iter:
            info = self._take(self.state, schema, channel, message)
            if info is not None:
                self.pos += 1
                out = self._messages(self.state, info, self.pos)
                self._settle(self.state, info)
                return out
        return None

    def _geometry(self) -> Grid:
        assert self._geo is not None
        return self._geo

    def _picture(self, state: _State, frame: Message) -> RunPicture:
        picture = RunPicture()
        picture.apply(dict(self.run))
        assert picture.knowledge is not None
        if state.known is not None:
            picture.knowledge[:] = state.known
        if state.old is not None:
            picture.old = state.old.copy()
        if state.truth is not None:
            picture.truth = state.truth.copy()
        if state.evidence is not None:
            picture.evidence = state.evidence.copy()
        picture.trail = [list(c) for c in state.trajectory] or [list(frame["robot"])]
        picture.last, picture.frames = frame, frame["index"] + 1
        return picture

    def close(self) -> None:
        """Close the recording's file."""
        self._stream.close()


__all__ = ["CHECKPOINT_BYTES", "CHECKPOINT_EVERY", "REPLAY_CONTROLS", "Replay"]
