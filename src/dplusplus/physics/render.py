"""Offscreen pictures of a physics scene: PNGs from above and at an angle, and animations.

A picture of the scene as it is now takes the body (its model and data); an
animation takes a :class:`~dplusplus.physics.recording.Recording` (the body's
:attr:`~dplusplus.physics.PhysicsBody.recording`), the one input of
:func:`render_recording` and :func:`save_run_animation`.

Rendering needs an OpenGL context without a display: MuJoCo's EGL back end
on Mesa (its software rasteriser when there is no GPU).  ``MUJOCO_GL`` is
set to ``egl`` before MuJoCo is imported unless the user set it (``osmesa``
works too).  On Debian/Ubuntu the packages are ``libegl1 libegl-mesa0
libgl1-mesa-dri``.  Nothing here runs unless a picture is asked for.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from ..errors import InputError
from ..extras import load, require
from ..world.grid import Grid
from ._mujoco import load_mujoco
from .recording import Frame, Recording
from .scene import GROUP_FENCE

if TYPE_CHECKING:
    from .body import PhysicsBody

mujoco = load_mujoco()

VIEWS = ("top", "angle")


def _imageio() -> Any:
    """``imageio.v3``, which writes the pictures (:class:`~dplusplus.extras.MissingExtraError`
    without it)."""
    return load("physics", "a picture of the scene", "imageio.v3")


class _Scene(Protocol):
    """What a camera frames and a renderer draws: a body or a recording."""

    model: Any
    grid: Grid
    cell_m: float


def _camera(body: _Scene, view: str, aspect: float) -> Any:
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


def _renderer(body: _Scene, width: int, height: int) -> Any:
    try:
        return mujoco.Renderer(body.model, height=height, width=width)
    except (RuntimeError, ImportError, OSError, AttributeError, mujoco.FatalError) as exc:
        # no OpenGL context: name what is missing
        raise InputError(
            f"offscreen rendering failed ({type(exc).__name__}: {exc}); it needs "
            f"MUJOCO_GL=egl set before MuJoCo is first imported, and EGL (apt install "
            f"libegl1 libegl-mesa0 libgl1-mesa-dri)"
        ) from None


def render(body: PhysicsBody, view: str = "angle", width: int = 640, height: int = 480) -> np.ndarray:
    """The scene as it is now, an RGB ``(height, width, 3)`` uint8 array."""
    r = _renderer(body, width, height)
    try:
        r.update_scene(body.data, camera=_camera(body, view, width / height), scene_option=_option())
        frame: np.ndarray = r.render().copy()
        return frame
    finally:
        r.close()


def save_png(
    body: PhysicsBody, path: str | Path, view: str = "angle", width: int = 640, height: int = 480
) -> Path:
    """Write the scene as a PNG; returns the path."""
    return _write_picture(render(body, view, width, height), path, "save_png")


def _write_picture(pixels: np.ndarray, path: str | Path, what: str, **kwargs: Any) -> Path:
    """Encode in memory, then write through :mod:`dplusplus.outputs` (a temporary file,
    renamed over the old one when whole; a failed write reported)."""
    from ..outputs import write_bytes

    iio = _imageio()
    suffix = Path(path).suffix.lower() or ".png"
    data = iio.imwrite(
        "<bytes>", pixels, extension=suffix if suffix in (".gif", ".png") else ".png", **kwargs
    )
    return write_bytes(path, data, what)


def render_states(
    scene: Recording | PhysicsBody,
    states: Sequence[Frame | tuple[float, np.ndarray, np.ndarray]],
    *,
    view: str = "angle",
    width: int = 480,
    height: int = 360,
) -> list[np.ndarray]:
    """Render ``(time, qpos, mocap_pos)`` states of ``scene``'s model, on fresh data of it."""
    data = mujoco.MjData(scene.model)
    r = _renderer(scene, width, height)
    cam = _camera(scene, view, width / height)
    opt = _option()
    out = []
    try:
        for _, qpos, mocap in states:
            data.qpos[:] = qpos
            data.mocap_pos[:] = mocap
            mujoco.mj_forward(scene.model, data)
            r.update_scene(data, camera=cam, scene_option=opt)
            out.append(r.render().copy())
    finally:
        r.close()
    return out


def render_recording(
    recording: Recording, *, view: str = "angle", width: int = 480, height: int = 360
) -> list[np.ndarray]:
    """Every frame of ``recording`` as an RGB ``(height, width, 3)`` uint8 array."""
    return render_states(recording, recording.frames, view=view, width=width, height=height)


def save_animation(frames: Sequence[np.ndarray], path: str | Path, fps: int = 20) -> str:
    """Write frames as a GIF, or an MP4 (which needs the ``imageio-ffmpeg`` package)."""
    iio = _imageio()
    if not frames:
        raise InputError("no frames to write")
    p = Path(path)
    if p.suffix.lower() == ".gif":
        _write_picture(np.stack(frames), p, "--animation", duration=1000.0 / fps, loop=0)
    elif p.suffix.lower() == ".mp4":
        from ..outputs import replacing_path

        require("physics", "an MP4 animation", "imageio_ffmpeg")
        try:
            with replacing_path(p, "--animation") as temp:  # ffmpeg writes a file of its own
                iio.imwrite(temp, np.stack(frames), fps=fps, plugin="FFMPEG")
        except (ValueError, RuntimeError) as exc:
            raise InputError(f"writing {p.name!r} failed: {exc}") from None
    else:
        raise InputError(f"animation file must end in .gif or .mp4, got {p.name!r}")
    return str(p)


# -- pictures of a whole run (``dpp navigate --robot physics --animation/--scene-png``) ----------
#: What each picture option writes.
ANIMATION_SUFFIXES = (".gif", ".mp4")
PNG_SUFFIXES = (".png",)
#: Frames per simulated second in a run's animation, and its speed-up when played: small
#: files (the maze's whole run well under 1 MB as a GIF) that still show each action.
ANIMATION_FPS, ANIMATION_SPEEDUP = 4, 2


def check_picture_path(
    path: str | Path,
    suffixes: Sequence[str],
    option: str,
    inputs: Sequence[tuple[str, str | Path | None]] = (),
) -> Path:
    """Refuse, before a run, a picture file of the wrong kind or in a place that cannot be written.

    Raises
    ------
    InputError
        One line naming the option and what is wrong.
    MissingExtraError
        imageio (or, for MP4, imageio-ffmpeg) not installed.
    """
    p = Path(path)
    if p.suffix.lower() not in suffixes:
        raise InputError(f"{option}: the file must end in {' or '.join(suffixes)}, got {p.name!r}")
    require("physics", f"{option}: a picture of the scene", "imageio")
    if p.suffix.lower() == ".mp4":
        require("physics", f"{option}: an MP4 animation", "imageio_ffmpeg")
    from ..outputs import check_destination

    return check_destination(p, option, suffixes, inputs=inputs, kind="the picture")


def check_rendering() -> None:
    """Make a tiny offscreen context now, so that a run asked for pictures fails before it starts.

    Raises
    ------
    InputError
        No OpenGL context: one line naming what is missing (see :func:`_renderer`).
    """
    model = mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom size='1'/></worldbody></mujoco>")
    try:
        r = mujoco.Renderer(model, height=8, width=8)
    except (RuntimeError, ImportError, OSError, AttributeError, mujoco.FatalError) as exc:
        raise InputError(
            f"offscreen rendering failed ({type(exc).__name__}: {exc}); it needs "
            f"MUJOCO_GL=egl set before MuJoCo is first imported, and EGL (apt install "
            f"libegl1 libegl-mesa0 libgl1-mesa-dri)"
        ) from None
    r.close()


def _trail(scene: Any, points: Sequence[Sequence[float]], height: float) -> None:
    """Draw the robot's true path (x, y in metres) as a red line a little above the floor."""
    rgba = np.array([0.85, 0.1, 0.1, 1.0], dtype=np.float32)
    for (x0, y0, *_), (x1, y1, *_) in itertools.pairwise(points):
        if scene.ngeom >= scene.maxgeom:
            return
        if math.hypot(x1 - x0, y1 - y0) < 1e-4:
            continue
        g = scene.geoms[scene.ngeom]
        mujoco.mjv_initGeom(
            g, mujoco.mjtGeom.mjGEOM_CAPSULE, np.zeros(3), np.zeros(3), np.eye(3).ravel(), rgba
        )
        mujoco.mjv_connector(
            g, mujoco.mjtGeom.mjGEOM_CAPSULE, 0.012, np.array([x0, y0, height]), np.array([x1, y1, height])
        )
        scene.ngeom += 1


def scene_picture(
    body: PhysicsBody, trail: Sequence[Sequence[float]] = (), width: int = 480, height: int = 360
) -> np.ndarray:
    """The scene as it is now from above (left) and at an angle (right), side by side.

    ``trail`` is the robot's true path, ``(x_m, y_m, ...)`` samples in the
    scene's coordinates (a run's ``true_trajectory``), drawn as a red line.
    """
    r = _renderer(body, width, height)
    opt = _option()
    out = []
    try:
        for view in VIEWS:
            r.update_scene(body.data, camera=_camera(body, view, width / height), scene_option=opt)
            _trail(r.scene, list(trail), 0.01)
            out.append(r.render().copy())
    finally:
        r.close()
    gap = np.full((height, 4, 3), 255, dtype=np.uint8)
    return np.concatenate([out[0], gap, out[1]], axis=1)


def save_scene_png(
    body: PhysicsBody,
    path: str | Path,
    trail: Sequence[Sequence[float]] = (),
    width: int = 480,
    height: int = 360,
) -> Path:
    """Write :func:`scene_picture` as a PNG (``2 * width + 4`` pixels wide); returns the path."""
    return _write_picture(scene_picture(body, trail, width, height), path, "--scene-png")


def save_run_animation(
    run: Recording | PhysicsBody,
    path: str | Path,
    *,
    view: str = "angle",
    width: int = 320,
    height: int = 240,
    fps: int = ANIMATION_FPS,
    speedup: float = ANIMATION_SPEEDUP,
) -> str:
    """Write a recording (or the recording of a body made with ``record=True``) as a GIF or MP4.

    The recording is thinned to ``fps`` frames per simulated second, its last
    frame kept, and played ``speedup`` times as fast.  This is the one way a
    run becomes an animation: :meth:`PhysicsBody.save_animation` is it with
    every frame kept, played at the simulated pace.
    """
    if not isinstance(run, Recording):
        if not run.record:
            raise InputError("an animation needs a body made with record=True")
        run = run.recording
    picked, period = run.thinned(fps)
    if not picked:
        raise InputError("no frames to write")
    frames = render_states(run, picked, view=view, width=width, height=height)
    play = max(1, round(speedup / period)) if period > 0 else fps
    return save_animation(frames, path, fps=play)
