"""A map's layers as bands of rows, one byte a cell, zlib-compressed and base64-encoded.

The monitor's ``tiles`` messages (:mod:`dplusplus.monitor.encode`) and the evidence a
recording carries (:mod:`dplusplus.ros.record`) are made and read here: a band holds at
most :data:`TILE_CELLS` cells, so that even a map that does not compress gives messages far
below the 1 MiB a WebSocket message may have.
"""

from __future__ import annotations

import base64
import binascii
import zlib
from typing import Any

import numpy as np

from ..errors import InputError
from .frames import EVIDENCE_HIGH, EVIDENCE_LOW, evidence_levels

Message = dict[str, Any]

#: An ``evidence`` tile's byte is the cell's evidence level minus this (so 0 .. 55).
EVIDENCE_OFFSET = EVIDENCE_LOW
#: The layers a ``tiles`` message may carry, and the largest value of a cell in each.
LAYERS = {"truth": 2, "knowledge": 2, "old": 1, "evidence": EVIDENCE_HIGH - EVIDENCE_LOW}
#: Cells in one ``tiles`` message: even incompressible, its base64 stays under 400 KB.
TILE_CELLS = 256 * 1024
#: A frame's list of changed (or newly OLD) cells longer than this goes out as tiles of the
#: whole layer instead: a list costs about 12 bytes a cell, a tile at most 1.4.
MAX_LIST_CELLS = 20_000


def tile_messages(layer: str, state: np.ndarray) -> list[Message]:
    """The ``tiles`` messages of one whole layer (``state[y, x]``, values 0..2), row bands in order."""
    h, w = state.shape
    rows = max(1, TILE_CELLS // max(1, w))
    out: list[Message] = []
    for y in range(0, h, rows):
        band = np.ascontiguousarray(state[y : y + rows], dtype=np.uint8)
        data = base64.b64encode(zlib.compress(band.tobytes(), 6)).decode("ascii")
        out.append({"type": "tiles", "layer": layer, "y": y, "rows": int(band.shape[0]), "data": data})
    return out


def decode_tile(msg: Message, size: tuple[int, int]) -> np.ndarray:
    """The rows of a ``tiles`` message, ``rows x width`` uint8, checked against a map of ``size``.

    Raises
    ------
    InputError
        For a bad layer, a band off the map, data that is not base64 of a zlib
        stream of exactly ``rows x width`` bytes (a longer stream is not
        inflated past that), or a cell value out of range.
    """
    w, h = size
    layer, y, rows, data = msg.get("layer"), msg.get("y", -1), msg.get("rows", 0), msg.get("data")
    if layer not in LAYERS:
        raise InputError(f'tiles: "layer" must be one of {", ".join(LAYERS)}')
    if not (_int(y) and _int(rows) and rows >= 1 and int(y) >= 0 and int(y) + int(rows) <= h):
        raise InputError(f'tiles: "y" and "rows" must be integers, a band of rows of the {w}x{h} map')
    if not isinstance(data, str):
        raise InputError('tiles: "data" must be base64 text')
    rows = int(rows)
    want = w * rows
    try:
        inflater = zlib.decompressobj()
        raw = inflater.decompress(base64.b64decode(data, validate=True), want)
        whole = inflater.eof and not inflater.unconsumed_tail
    except (binascii.Error, ValueError, zlib.error) as e:
        raise InputError(f"tiles: bad data ({e})") from None
    if len(raw) != want or not whole:
        raise InputError(f"tiles: the data is not {rows} rows of {w} cells")
    cells = np.frombuffer(raw, dtype=np.uint8).reshape(rows, w)
    if cells.size and int(cells.max()) > LAYERS[layer]:
        raise InputError(f"tiles: a {layer} cell value above {LAYERS[layer]}")
    return cells


def evidence_tiles(log_odds: np.ndarray) -> list[Message]:
    """The ``evidence`` layer's ``tiles``: each cell's level (:func:`evidence_levels`) minus
    :data:`EVIDENCE_OFFSET`, a byte."""
    return tile_messages("evidence", (evidence_levels(log_odds).astype(np.int16) - EVIDENCE_OFFSET))


def apply_evidence(levels: np.ndarray | None, info: dict[str, Any]) -> tuple[np.ndarray | None, bool]:
    """A recorded cycle's JSON (:mod:`dplusplus.ros.record`) applied to the evidence levels so far (``int8``, ``[y, x]``): its
    ``evidence_tiles`` (the whole picture) then its ``evidence`` (the cells that changed).
    Returns the levels (a new array after tiles) and whether any changed.

    Raises
    ------
    InputError
        For a tile that does not fit the recording's map.
    """
    size = (int(info["width"]), int(info["height"]))
    fresh = False
    for tile in info.pop("evidence_tiles", None) or []:
        if levels is None or levels.shape != (size[1], size[0]):
            levels = np.zeros((size[1], size[0]), dtype=np.int8)
        rows = decode_tile(tile, size)
        levels[tile["y"] : tile["y"] + tile["rows"]] = rows.astype(np.int16) + EVIDENCE_OFFSET
        fresh = True
    cells = info.get("evidence")
    if cells:
        if levels is None:
            levels = np.zeros((size[1], size[0]), dtype=np.int8)
        c = np.asarray(cells, dtype=np.int64)
        levels[c[:, 1], c[:, 0]] = c[:, 2]
        fresh = True
    return levels, fresh


def _int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


__all__ = [
    "EVIDENCE_OFFSET",
    "LAYERS",
    "MAX_LIST_CELLS",
    "TILE_CELLS",
    "Message",
    "apply_evidence",
    "decode_tile",
    "evidence_tiles",
    "tile_messages",
]
