"""Plain image maps (PNG, BMP, PGM): dark pixels are blocked.

This is the simple "draw a map in a paint program" format.  ROS maps, whose
image comes with a YAML file of thresholds, are read by
:mod:`dplusplus.world.rosmap` instead.
"""

from __future__ import annotations

import io
import numbers
from pathlib import Path

import numpy as np
from PIL import Image

from ..errors import InputError
from ._files import open_image
from .grid import BLOCKED, Grid, as_grid

__all__ = ["check_threshold", "read_image_map", "to_gray8", "write_image_map"]

#: Pillow's format name for each extension a map image is written with.
_IMAGE_FORMATS = {".png": "PNG", ".bmp": "BMP", ".pgm": "PPM"}
_SIXTEEN_BIT_MODES = ("I;16", "I;16L", "I;16B", "I;16N", "I")


def check_threshold(threshold: int) -> int:
    """Return ``threshold`` as an ``int`` after checking it lies in 0..256.

    0 makes every pixel free, 256 every pixel blocked.

    Raises
    ------
    InputError
        If it is not an integer in 0..256.
    """
    if isinstance(threshold, bool) or not isinstance(threshold, numbers.Integral):
        raise InputError(f"threshold must be an integer gray level 0..256, got {threshold!r}")
    if not 0 <= threshold <= 256:
        raise InputError(f"threshold must be in 0..256, got {threshold}")
    return int(threshold)


def to_gray8(img: Image.Image) -> np.ndarray:
    """8-bit gray levels of an image, as Pillow's ``"L"`` conversion gives them.

    Colour uses Pillow's ITU-R 601-2 luma; alpha is ignored.  16-bit gray
    images are scaled down (Pillow's own conversion would clip them at 255).
    """
    if img.mode in _SIXTEEN_BIT_MODES:
        gray: np.ndarray = (np.asarray(img).astype(np.int64).clip(0, 65535) >> 8).astype(np.uint8)
        return gray
    return np.asarray(img.convert("L"), dtype=np.uint8)


def read_image_map(path: str | Path, threshold: int = 128) -> Grid:
    """Read a PNG/BMP/PGM image as a map: ``gray < threshold`` is blocked.

    Parameters
    ----------
    path : str or pathlib.Path
        The image.
    threshold : int, optional
        Gray level 0..256 (after conversion to 8-bit grayscale) below which a
        pixel is ``BLOCKED``; other pixels are ``FREE``.

    Returns
    -------
    Grid
        Image row 0 (top) is grid row 0.

    Raises
    ------
    InputError
        If ``threshold`` is out of range.
    MapError
        If the file is missing, not a readable image, or larger than
        :data:`~dplusplus.world._files.MAX_CELLS` (refused from its header).
    """
    threshold = check_threshold(threshold)
    path = Path(path)
    gray = to_gray8(open_image(path))
    # BLOCKED is 1 and FREE 0, so the boolean mask's bytes are the states
    # (no int64 temporary on a big map).
    state = (gray < threshold).view(np.uint8)
    return Grid(state, name=path.name, meta={"format": "image", "threshold": threshold})


def write_image_map(grid: Grid, path: str | Path) -> None:
    """Write ``grid`` as a black-and-white image (format from the extension).

    Free cells are white (255), blocked cells black (0), so
    :func:`read_image_map` with any threshold in 1..255 reads it back.

    Raises
    ------
    InputError
        If the grid has ``UNKNOWN`` cells, which a two-level image cannot hold.
    TypeError
        If ``grid`` is not a :class:`~dplusplus.world.grid.Grid`.
    """
    grid = as_grid(grid)
    if (grid.state > BLOCKED).any():
        raise InputError("plain image maps cannot store UNKNOWN cells; use a ROS map (.yaml) instead")
    pixels = np.where(grid.state == BLOCKED, 0, 255).astype(np.uint8)
    from ..outputs import write_bytes

    # Into memory first: Pillow's file writers do not report every failed write (a full disk).
    buffer = io.BytesIO()
    Image.fromarray(pixels).save(buffer, format=_IMAGE_FORMATS.get(Path(path).suffix.lower(), "PNG"))
    write_bytes(path, buffer.getvalue(), "save_map")
