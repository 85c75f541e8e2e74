"""ROS map_server maps: a YAML file plus a PGM/PNG image.

This follows nav2's ``nav2_map_server/src/map_io.cpp`` (``loadMapYaml``,
``loadMapFromFile``, ``saveMapToFile``; repository ros-navigation/navigation2).

Reading
-------
YAML keys: ``image`` (relative to the YAML file's folder unless absolute),
``resolution``, ``origin`` ``[x, y, yaw]``, ``free_thresh`` and
``occupied_thresh`` are required; ``negate`` (0/1, also true/false) is
required too, as in nav2; ``mode`` is optional: ``trinary`` (default),
``scale`` or ``raw``, case-insensitive.

For each pixel nav2 averages the R, G and B samples (gray images have three
equal ones), and in trinary mode, when the image has an alpha channel, the
alpha too::

    shade = mean(channels) / MaxRGB          # 0 black .. 1 white
    occ   = shade if negate else 1 - shade

Samples are taken on GraphicsMagick's 16-bit quantum scale (an 8-bit sample
``v`` is ``257 * v``, ``MaxRGB = 65535``) and divided in the same order, so the
floating-point values, and hence the threshold decisions, are nav2's exactly.

trinary
    ``occupied_thresh < occ`` -> 100, else ``occ < free_thresh`` -> 0, else
    -1.  Both comparisons are **strict**: a pixel exactly at a threshold is
    unknown.
scale
    A pixel that is not fully opaque -> -1; else as trinary for the two ends,
    and in between ``rint((occ - free) / (occupied - free) * 100)``.
raw
    ``round(shade * 255)`` if that is 0..100, else -1 (``negate`` and the
    thresholds are not used).

The resulting nav2 occupancy values (int8, -1..100) are kept in
``grid.meta["occupancy"]`` **in image orientation** (row 0 = top image row;
nav2's message stores rows bottom-up, we do not flip).  ``grid.state`` is
derived the way nav2's static costmap layer reads the map with its default
``lethal_cost_threshold`` 100 and ``trinary_costmap: true``: 100 -> ``BLOCKED``,
-1 -> ``UNKNOWN`` (as with ``track_unknown_space: true``; with the freespace
assumption planners treat it as free, which is what ``track_unknown_space:
false`` gives), any other value -> ``FREE``.  In trinary mode that is simply
occupied/free/unknown.

Writing
-------
:func:`write_ros_map` writes what nav2's map_saver writes in trinary mode:
free -> 254, occupied -> 0, unknown -> 205, an 8-bit gray image (binary P5
PGM by default) and a YAML file with ``image`` (basename), ``mode: trinary``,
``resolution``, ``origin``, ``negate: 0``, ``occupied_thresh`` and
``free_thresh``.  Floats are written at full precision (nav2 rounds them to
3 significant digits), so the map reads back unchanged.

The default ``free_thresh`` is 0.196 (ROS 1 map_saver's), not nav2's 0.25:
unknown gray 205 has ``occ = 50/255 = 0.196...``, which nav2 reads as *free*
when ``free_thresh`` is 0.25, so nav2's own defaults do not round-trip unknown
cells.  Pass ``free_thresh=0.25`` for byte-identical nav2 YAML.
"""

from __future__ import annotations

import io
import math
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from PIL import Image

from ..errors import InputError, quote, shorten
from ._files import MAX_YAML_BYTES, open_image, read_text
from .grid import BLOCKED, FREE, UNKNOWN, Grid, MapError, as_grid

__all__ = [
    "DEFAULT_RESOLUTION",
    "MODES",
    "OCC_FREE",
    "OCC_OCCUPIED",
    "OCC_UNKNOWN",
    "image_to_occupancy",
    "message_rows",
    "occupancy_to_state",
    "read_ros_map",
    "state_to_occupancy",
    "write_ros_map",
]

MODES: tuple[str, ...] = ("trinary", "scale", "raw")
OCC_FREE, OCC_OCCUPIED, OCC_UNKNOWN = 0, 100, -1  # nav2_util/occ_grid_values.hpp
#: Metres per cell for a map that carries no resolution (map_saver's default).
DEFAULT_RESOLUTION = 0.05

_MAX_RGB = 65535.0  # GraphicsMagick Q16, as nav2 is built on Debian/Ubuntu
_ALPHA_MODES = ("LA", "La", "PA", "RGBA", "RGBa")
_CHUNK_PIXELS = 2**20  # pixels converted at a time
_SAVE_GRAY = {FREE: 254, BLOCKED: 0, UNKNOWN: 205}  # map_saver, trinary mode


# -- YAML -----------------------------------------------------------------------
_MISSING = object()


#: The deepest nesting of lists and mappings a map YAML may have.  A map YAML nests two
#: deep (``origin: [x, y, theta]``); PyYAML composes nodes recursively, so a deeper
#: document would end in a RecursionError instead of a one-line error.
MAX_YAML_DEPTH: int = 32


class _StrictLoader(yaml.SafeLoader):  # type: ignore[misc]  # PyYAML ships no types: Any
    """PyYAML's safe loader, refusing aliases, duplicate keys and deep nesting.

    An alias (``*name``) can make a small file expand into billions of
    nodes (a "billion laughs" document); no map YAML needs one.  A repeated
    key would silently keep only its last value.  Nesting beyond
    :data:`MAX_YAML_DEPTH` is refused before the composer's recursion runs out.
    """

    _depth = 0

    def compose_node(self, parent: Any, index: Any) -> Any:
        if self._depth >= MAX_YAML_DEPTH:
            raise yaml.composer.ComposerError(
                None,
                None,
                f"nested more than {MAX_YAML_DEPTH} deep (a map YAML nests two deep)",
                self.peek_event().start_mark,
            )
        self._depth += 1
        try:
            return self._compose_node(parent, index)
        finally:
            self._depth -= 1

    def _compose_node(self, parent: Any, index: Any) -> Any:
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            raise yaml.composer.ComposerError(
                None,
                None,
                f"YAML aliases are not accepted in a map file (*{quote(event.anchor)[1:-1]})",
                event.start_mark,
            )
        return super().compose_node(parent, index)

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> Any:
        seen: set[Any] = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            try:
                duplicate = key in seen
                seen.add(key)
            except TypeError:  # unhashable: the base class reports it
                continue
            if duplicate:
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key {quote(key)}", key_node.start_mark
                )
        return super().construct_mapping(node, deep)


class _MapYaml:
    """A parsed map YAML with the line number of each top-level value."""

    def __init__(self, path: Path):
        self.path = path
        loader = _StrictLoader(read_text(path, MAX_YAML_BYTES))
        try:
            node = loader.get_single_node()
            data = loader.construct_document(node) if node is not None else None
        except yaml.MarkedYAMLError as exc:
            mark = exc.problem_mark or exc.context_mark
            raise MapError(
                path,
                f"invalid YAML: {shorten(str(exc.problem or exc.context), 120)}",
                mark.line + 1 if mark else None,
            ) from None
        except yaml.YAMLError as exc:
            raise MapError(path, f"invalid YAML: {shorten(str(exc), 120)}") from None
        finally:
            loader.dispose()
        if not isinstance(data, dict):
            raise MapError(path, "expected a mapping of map_server keys (image, resolution, origin, ...)", 1)
        self.data: dict[Any, Any] = data
        self.lines: dict[Any, int] = {
            key.value: value.start_mark.line + 1
            for key, value in node.value
            if isinstance(key, yaml.ScalarNode)
        }

    def error(self, key: str, message: str) -> MapError:
        return MapError(self.path, message, self.lines.get(key))

    def require(self, key: str) -> Any:
        if key not in self.data:
            raise MapError(self.path, f"missing required key '{key}'")
        return self.data[key]

    def finite(self, key: str, value: Any = _MISSING) -> float:
        number = self.number(key, value)
        if not math.isfinite(number):
            raise self.error(key, f"'{key}' must be a finite number, got {number}")
        return number

    def number(self, key: str, value: Any = _MISSING) -> float:
        # yaml-cpp's as<double>() converts any numeric scalar; PyYAML leaves
        # some (e.g. 5e-2, no dot) as strings, so accept numeric strings too.
        value = self.require(key) if value is _MISSING else value
        if not isinstance(value, bool):
            if isinstance(value, (int, float)):
                return float(value)
            if isinstance(value, str):
                try:
                    return float(value)
                except ValueError:
                    pass
        raise self.error(key, f"'{key}' must be a number, got {quote(value)}")

    def flag(self, key: str) -> bool:
        # nav2 tries as<int>() (any non-zero negates), then as<bool>().
        value = self.require(key)
        if isinstance(value, bool):
            return value
        if isinstance(value, int):
            return value != 0
        if isinstance(value, str):
            try:
                return int(value) != 0
            except ValueError:
                pass
        raise self.error(key, f"'{key}' must be 0 or 1 (or true/false), got {quote(value)}")


# -- pixels -> occupancy ----------------------------------------------------------
def _quanta(img: Image.Image) -> tuple[np.ndarray, np.ndarray | None]:
    """Sum of the R, G, B samples and the alpha samples, on the Q16 scale."""
    if img.mode in ("I;16", "I;16L", "I;16B", "I;16N", "I"):
        gray = np.asarray(img).astype(np.float64).clip(0.0, _MAX_RGB)
        return 3.0 * gray, None
    # Pillow keeps a tRNS colour key in info; GraphicsMagick gives such
    # images an alpha channel ("matte"), so convert them to RGBA as well.
    has_alpha = img.mode in _ALPHA_MODES or "transparency" in img.info
    if img.mode not in ("L", "LA", "RGB", "RGBA"):
        img = img.convert("RGBA" if has_alpha else "RGB")
    elif has_alpha and img.mode in ("L", "RGB"):
        img = img.convert("RGBA")
    samples = np.asarray(img, dtype=np.float64) * 257.0  # 8-bit -> Q16 quantum
    if img.mode == "L":
        return 3.0 * samples, None
    if img.mode == "LA":
        return 3.0 * samples[..., 0], samples[..., 1]
    if img.mode == "RGB":
        return samples.sum(axis=2), None
    return samples[..., :3].sum(axis=2), samples[..., 3]


def image_to_occupancy(
    img: Image.Image,
    mode: str = "trinary",
    negate: bool = False,
    occupied_thresh: float = 0.65,
    free_thresh: float = 0.25,
) -> np.ndarray:
    """nav2's occupancy values (int8, -1..100) for each pixel of ``img``.

    Vectorised version of the pixel loop in nav2's ``loadMapFromFile``; see the
    module docstring.  The result is in image orientation (row 0 = top).
    """
    if mode not in MODES:
        raise InputError(f"unknown map mode {quote(mode)}; expected one of {', '.join(MODES)}")
    width, height = img.size
    rows = max(1, _CHUNK_PIXELS // max(width, 1))
    if height <= rows:
        return _occupancy(img, mode, negate, occupied_thresh, free_thresh)
    # Row blocks bound the float64 temporaries on a big map; every pixel is
    # computed on its own, so the values are the same.
    out = np.empty((height, width), dtype=np.int8)
    for top in range(0, height, rows):
        block = img.crop((0, top, width, min(height, top + rows)))
        out[top : top + rows] = _occupancy(block, mode, negate, occupied_thresh, free_thresh)
    return out


def _occupancy(
    img: Image.Image, mode: str, negate: bool, occupied_thresh: float, free_thresh: float
) -> np.ndarray:
    rgb, alpha = _quanta(img)
    if mode == "trinary" and alpha is not None:
        shade = (rgb + alpha) / 4.0 / _MAX_RGB
    else:
        shade = rgb / 3.0 / _MAX_RGB
    occ = shade if negate else 1.0 - shade

    out = np.full(shade.shape, OCC_UNKNOWN, dtype=np.int8)
    if mode == "raw":
        value = np.floor(shade * 255.0 + 0.5)  # std::round; shade >= 0
        inside = (value >= OCC_FREE) & (value <= OCC_OCCUPIED)
        out[inside] = value[inside].astype(np.int8)
        return out
    if mode == "scale":
        with np.errstate(divide="ignore", invalid="ignore"):
            between = (occ - free_thresh) / (occupied_thresh - free_thresh) * 100.0
        np.copyto(
            out, np.rint(between).clip(OCC_FREE, OCC_OCCUPIED).astype(np.int8), where=np.isfinite(between)
        )
    # Assigned in reverse order of nav2's if/else chain, so its first test wins;
    # trinary pixels matching neither test stay unknown.
    out[occ < free_thresh] = OCC_FREE
    out[occupied_thresh < occ] = OCC_OCCUPIED
    if mode == "scale" and alpha is not None:
        out[alpha != _MAX_RGB] = OCC_UNKNOWN  # any transparency -> unknown
    return out


def occupancy_to_state(occupancy: np.ndarray) -> np.ndarray:
    """Cell states from nav2 occupancy values, as the static costmap layer does.

    ``>= 100`` (``lethal_cost_threshold``) -> ``BLOCKED``, -1 -> ``UNKNOWN``,
    anything else -> ``FREE`` (``trinary_costmap: true``).
    """
    occupancy = np.asarray(occupancy)
    state = np.empty(occupancy.shape, dtype=np.uint8)
    # two vectorised passes, no masked assignment (which branches per cell on a mixed
    # map): True (1) is BLOCKED and False (0) FREE, then UNKNOWN added where -1
    np.greater_equal(occupancy, OCC_OCCUPIED, out=state.view(np.bool_))
    state += np.equal(occupancy, OCC_UNKNOWN).view(np.uint8) * np.uint8(UNKNOWN)
    return state


def state_to_occupancy(state: np.ndarray) -> np.ndarray:
    """nav2 occupancy values (int8) for cell states: the trinary values map_saver reads back.

    ``FREE`` -> 0, ``BLOCKED`` -> 100, ``UNKNOWN`` -> -1; the inverse of
    :func:`occupancy_to_state` on those three values.  Same orientation as ``state``.
    """
    state = np.asarray(state)
    # vectorised compares, faster than a table lookup per cell: 100 where BLOCKED,
    # then -1 where UNKNOWN, 0 (FREE) elsewhere; the result is C-contiguous
    occupancy: np.ndarray = np.equal(state, BLOCKED).view(np.int8)
    occupancy *= np.int8(OCC_OCCUPIED)
    occupancy -= np.equal(state, UNKNOWN).view(np.int8)
    return occupancy


def message_rows(rows: np.ndarray) -> np.ndarray:
    """Image orientation (row 0 = top, as ``grid.state``) <-> ``nav_msgs/OccupancyGrid`` order.

    The message's cell ``(0, 0)`` is the map's lower-left cell, at ``origin``,
    and its rows go up (+y), so the rows are flipped; the flip is its own
    inverse, so the same call reads a message's rows back.  Cell centres in
    metres follow the same rule (:meth:`~dplusplus.world.grid.Grid.cell_to_world`).
    """
    return np.flipud(rows)


# -- public API -------------------------------------------------------------------
def read_ros_map(yaml_path: str | Path) -> Grid:
    """Read a ROS map_server map (YAML plus image) as nav2 does.

    Parameters
    ----------
    yaml_path : str or pathlib.Path
        The map's YAML file.

    Returns
    -------
    Grid
        ``state`` as described in the module docstring, ``resolution``,
        ``origin`` ``(x, y, yaw)``, ``name`` (the YAML file name) and ``meta``
        with ``occupancy`` (int8 nav2 values, image orientation), ``mode``,
        ``negate``, ``occupied_thresh``, ``free_thresh`` and ``image`` (path).

    Raises
    ------
    MapError
        Naming the YAML file (and the line, where there is one) for a missing
        or badly typed key, an unknown mode, or a missing or unreadable image.
    """
    yaml_path = Path(yaml_path)
    doc = _MapYaml(yaml_path)

    image_name = doc.require("image")
    if not isinstance(image_name, str) or not image_name.strip():
        raise doc.error("image", f"'image' must be a non-empty file name, got {quote(image_name)}")
    resolution = doc.finite("resolution")
    if not resolution > 0:
        raise doc.error("resolution", f"'resolution' must be positive, got {resolution}")
    origin = doc.require("origin")
    if not isinstance(origin, list) or len(origin) != 3:
        raise doc.error("origin", f"'origin' must be a list [x, y, yaw] of 3 numbers, got {quote(origin)}")
    x, y, yaw = (doc.finite("origin", v) for v in origin)
    # nav2's map_saver refuses thresholds outside 0 <= free < occupied <= 1;
    # the loader is held to the same rule, which every mode's arithmetic needs.
    free_thresh = doc.finite("free_thresh")
    occupied_thresh = doc.finite("occupied_thresh")
    for key, value in (("occupied_thresh", occupied_thresh), ("free_thresh", free_thresh)):
        if not 0.0 <= value <= 1.0:
            raise doc.error(key, f"'{key}' must be in [0, 1], got {value}")
    if not free_thresh < occupied_thresh:
        raise doc.error(
            "free_thresh",
            f"'free_thresh' ({free_thresh}) must be less than "
            f"'occupied_thresh' ({occupied_thresh}): "
            f"free_thresh < occupied_thresh",
        )
    mode = doc.data.get("mode", "trinary")
    mode = mode.lower() if isinstance(mode, str) else mode
    if mode not in MODES:
        raise doc.error("mode", f"unknown mode {quote(doc.data['mode'])} (expected trinary, scale or raw)")
    negate = doc.flag("negate")

    # nav2: relative names are relative to the YAML file's folder.
    image_path = Path(image_name) if Path(image_name).is_absolute() else yaml_path.parent / image_name
    if not image_path.exists():
        raise doc.error("image", f"image file not found: {shorten(str(image_path), 200)}")
    try:
        img = open_image(image_path)
    except MapError as exc:
        raise doc.error("image", f"image {image_path}: {exc.reason}") from None

    occupancy = image_to_occupancy(img, mode, negate, occupied_thresh, free_thresh)
    meta = {
        "format": "ros",
        "occupancy": occupancy,
        "mode": mode,
        "negate": negate,
        "occupied_thresh": occupied_thresh,
        "free_thresh": free_thresh,
        "image": str(image_path),
    }
    return Grid(
        occupancy_to_state(occupancy),
        resolution=resolution,
        origin=(x, y, yaw),
        name=yaml_path.name,
        meta=meta,
    )


def write_ros_map(
    grid: Grid,
    yaml_path: str | Path,
    image_format: str = "pgm",
    *,
    resolution: float | None = None,
    origin: tuple[float, float, float] | None = None,
    occupied_thresh: float = 0.65,
    free_thresh: float = 0.196,
    what: str = "save_map",
) -> Path:
    """Write ``grid`` as a trinary ROS map, as nav2's map_saver does.

    Both files go through :mod:`dplusplus.outputs`: the new pair replaces the old one
    only when both are complete (``what`` names the option or function in its errors).

    Parameters
    ----------
    grid : Grid
        The map.  Only ``grid.state`` is written (not ``meta["occupancy"]``).
    yaml_path : str or pathlib.Path
        The YAML file; the image goes beside it with the same stem.
    image_format : {"pgm", "png", "bmp"}
        Image type; ``pgm`` is binary (P5).
    resolution : float, optional
        Metres per cell; default ``grid.resolution``, else 0.05.
    origin : tuple of float, optional
        ``(x, y, yaw)``; default ``grid.origin``, else ``(0, 0, 0)``.
    occupied_thresh, free_thresh : float
        Written to the YAML.  nav2's saver defaults are 0.65 and 0.25; the
        free default here is 0.196 so that unknown cells read back as unknown
        (see the module docstring).

    Returns
    -------
    pathlib.Path
        The YAML path.

    Raises
    ------
    InputError
        For an unsupported image format, bad thresholds (nav2's checks:
        ``occupied_thresh <= 1``, ``free_thresh >= 0``, ``free < occupied``) or
        a non-positive resolution.
    """
    grid = as_grid(grid)
    image_format = image_format.lower().lstrip(".")
    if image_format not in ("pgm", "png", "bmp"):
        raise InputError(f"image_format must be 'pgm', 'png' or 'bmp', got {image_format!r}")
    if occupied_thresh > 1.0 or free_thresh < 0.0 or occupied_thresh <= free_thresh:
        raise InputError(
            "thresholds must satisfy 0 <= free_thresh < occupied_thresh <= 1, "
            f"got free {free_thresh}, occupied {occupied_thresh}"
        )
    if resolution is None:
        resolution = grid.resolution if grid.resolution is not None else DEFAULT_RESOLUTION
    if not (math.isfinite(resolution) and resolution > 0):
        raise InputError(f"resolution must be positive, got {resolution}")
    if origin is None:
        origin = grid.origin if grid.origin is not None else (0.0, 0.0, 0.0)
    if len(origin) != 3:
        raise InputError(f"origin must be (x, y, yaw), got {origin!r}")

    yaml_path = Path(yaml_path)
    image_path = yaml_path.with_suffix("." + image_format)
    gray = np.zeros(256, dtype=np.uint8)
    for state, value in _SAVE_GRAY.items():
        gray[state] = value
    from ..outputs import write_files

    # The image into memory first (Pillow's PGM writer does not report a full disk), then
    # the pair through the one writer: both files replace the old ones, or neither does.
    buffer = io.BytesIO()
    Image.fromarray(gray[grid.state]).save(
        buffer, format={"pgm": "PPM"}.get(image_format, image_format.upper())
    )

    doc = {
        "image": image_path.name,
        "mode": "trinary",
        "resolution": float(resolution),
        "origin": [float(v) for v in origin],
        "negate": 0,
        "occupied_thresh": float(occupied_thresh),
        "free_thresh": float(free_thresh),
    }
    text = yaml.safe_dump(doc, sort_keys=False, default_flow_style=None)
    write_files({image_path: buffer.getvalue(), yaml_path: text.encode("utf-8")}, what)
    return yaml_path
