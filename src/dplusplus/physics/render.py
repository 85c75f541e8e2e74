"""Offscreen pictures of a physics scene: PNGs from above and at an angle, and animations.

Rendering needs an OpenGL context without a display: MuJoCo's EGL back end
on Mesa (its software rasteriser when there is no GPU).  ``MUJOCO_GL`` is
set to ``egl`` before MuJoCo is imported unless the user set it (``osmesa``
works too).  On Debian/Ubuntu the packages are ``libegl1 libegl-mesa0
libgl1-mesa-dri``.  Nothing here runs unless a picture is asked for.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import InputError
from ._mujoco import load_mujoco
from .scene import GROUP_FENCE

if TYPE_CHECKING:
    from .body import PhysicsBody

mujoco = load_mujoco()

VIEWS = ("top", "angle")


def _camera(body: PhysicsBody, view: str, aspect: float) -> Any:
    if view not in VIEWS:
        raise InputError(f"view must be one of {', '.join(VIEWS)}, got {view!r}")
    h, w = body.grid.state.shape
    fx, fy = w * body.cell_m, h * body.cell_m
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = (fx / 2, -fy / 2, 0.0)
    fovy = math.radians(float(body.model.vis.global_.fovy))
    # Far enough that the whole floor (and its border wall) fits the picture.
    span = max(fy + 2 * body.cell_m, (fx + 2 * body.cell_m) / aspect)
    if view == "top":
        cam.elevation, cam.azimuth = -90.0, 90.0
        cam.distance = 0.5 * span / math.tan(fovy / 2) + 0.3
    else:
        cam.elevation, cam.azimuth = -50.0, 90.0
        cam.distance = 0.62 * span / math.tan(fovy / 2) + 0.3
    return cam


def _option() -> Any:
    """What is drawn: MuJoCo's default groups and the fence round the map."""
    opt = mujoco.MjvOption()
    opt.geomgroup[GROUP_FENCE] = 1
    return opt


def _renderer(body: PhysicsBody, width: int, height: int) -> Any:
    try:
        return mujoco.Renderer(body.model, height=height, width=width)
    except (RuntimeError, ImportError, OSError, AttributeError, mujoco.FatalError) as exc:
        # no OpenGL context: name what is missing
        raise InputError(f"offscreen rendering failed ({type(exc).__name__}: {exc}); it needs "
                         f"MUJOCO_GL=egl set before MuJoCo is first imported, and EGL (apt install "
                         f"libegl1 libegl-mesa0 libgl1-mesa-dri)") from None


def render(body: PhysicsBody, view: str = "angle", width: int = 640, height: int = 480) -> np.ndarray:
    """The scene as it is now, an RGB ``(height, width, 3)`` uint8 array."""
    r = _renderer(body, width, height)
    try:
        r.update_scene(body.data, camera=_camera(body, view, width / height), scene_option=_option())
        return r.render().copy()
    finally:
        r.close()


def save_png(body: PhysicsBody, path: str | Path, view: str = "angle", width: int = 640,
             height: int = 480) -> Path:
    """Write the scene as a PNG; returns the path."""
    import imageio.v3 as iio

    p = Path(path)
    iio.imwrite(p, render(body, view, width, height))
    return p


def render_states(body: PhysicsBody, states: Sequence[tuple[float, np.ndarray, np.ndarray]], *,
                  view: str = "angle", width: int = 480, height: int = 360) -> list[np.ndarray]:
    """Render recorded ``(time, qpos, mocap_pos)`` states, on a copy of the body's data."""
    data = mujoco.MjData(body.model)
    r = _renderer(body, width, height)
    cam = _camera(body, view, width / height)
    opt = _option()
    out = []
    try:
        for _, qpos, mocap in states:
            data.qpos[:] = qpos
            data.mocap_pos[:] = mocap
            mujoco.mj_forward(body.model, data)
            r.update_scene(data, camera=cam, scene_option=opt)
            out.append(r.render().copy())
    finally:
        r.close()
    return out


def save_animation(frames: Sequence[np.ndarray], path: str | Path, fps: int = 20) -> str:
    """Write frames as a GIF, or an MP4 (which needs the ``imageio-ffmpeg`` package)."""
    import imageio.v3 as iio

    if not frames:
        raise InputError("no frames to write")
    p = Path(path)
    if p.suffix.lower() == ".gif":
        iio.imwrite(p, np.stack(frames), duration=1000.0 / fps, loop=0)
    elif p.suffix.lower() == ".mp4":
        try:
            iio.imwrite(p, np.stack(frames), fps=fps, plugin="FFMPEG")
        except (ImportError, ValueError, RuntimeError) as exc:
            raise InputError(f"writing MP4 needs imageio-ffmpeg (pip install imageio-ffmpeg): {exc}") from None
    else:
        raise InputError(f"animation file must end in .gif or .mp4, got {p.name!r}")
    return str(p)
