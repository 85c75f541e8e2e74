"""Pictures of a physical robot's run: ``--animation`` and ``--scene-png`` as a user meets them."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

# MuJoCo picks its OpenGL back end when first imported: offscreen EGL, unless chosen.
os.environ.setdefault("MUJOCO_GL", "egl")
pytestmark = pytest.mark.physics
pytest.importorskip("mujoco", reason="needs the physics extra (mujoco is not installed)")
iio = pytest.importorskip("imageio.v3", reason="needs the physics extra (imageio is not installed)")

from dplusplus.errors import InputError
from dplusplus.planners.registry import make_planner
from dplusplus.system.embodied import run_embodied
from dplusplus.world.grid import Grid
from helpers import drive_argv, needs_extra, robot_sim_argv, run_dpp, start_robot_sim, subprocess_env

TIMEOUT_S = 300
DYNAMIC = ("navigate", "--scenario", "paper-robot-dynamic", "--robot", "physics")


def _one_line(p: subprocess.CompletedProcess) -> str:
    lines = [x for x in p.stderr.splitlines() if not x.startswith("dpp: compiling")]
    assert len(lines) == 1 and "Traceback" not in p.stderr, p.stderr
    return lines[0]


def _not_uniform(img: np.ndarray) -> None:
    assert len(np.unique(img.reshape(-1, img.shape[-1]), axis=0)) > 20
    gray = img[..., :3].mean(axis=-1)
    assert (gray < 100).mean() > 0.02 and (gray > 170).mean() > 0.02  # walls and floor


@pytest.fixture(scope="module")
def dynamic_run(tmp_path_factory):
    """One run of the moving-object scenario with both pictures; (dir, JSON, stdout lines)."""
    d = tmp_path_factory.mktemp("pictures")
    p = run_dpp(
        *DYNAMIC,
        "--animation",
        str(d / "run.gif"),
        "--scene-png",
        str(d / "scene.png"),
        "--json",
        timeout=TIMEOUT_S,
    )
    assert p.returncode == 0, p.stderr
    return d, json.loads(p.stdout)


def test_the_animation_is_a_gif_of_the_whole_run(dynamic_run):
    d, out = dynamic_run
    assert out["status"] == "reached"
    frames = iio.imread(d / "run.gif", index=None)
    assert frames.ndim == 4 and frames.shape[1:3] == (240, 320)
    # The run takes seconds of simulated time: several frames, four a simulated second.
    assert len(frames) >= 4 * int(out["sim_time_s"]) - 1
    _not_uniform(frames[0])
    # The robot and the object move: the first and last frames differ.
    assert np.abs(frames[0].astype(int) - frames[-1].astype(int)).max() > 50
    assert (d / "run.gif").stat().st_size < 500_000


def test_the_scene_png_shows_it_from_above_and_at_an_angle(dynamic_run):
    d, _ = dynamic_run
    img = iio.imread(d / "scene.png")
    assert img.shape == (360, 2 * 480 + 4, 3)
    top, angle = img[:, :480], img[:, 484:]
    _not_uniform(top)
    _not_uniform(angle)
    assert np.abs(top.astype(int) - angle.astype(int)).mean() > 10  # two different views
    # The true path is drawn in red.
    red = (img[..., 0] > 150) & (img[..., 1] < 80) & (img[..., 2] < 80)
    assert red.sum() > 100


def test_an_mp4_animation_reads_back(tmp_path):
    needs_extra("physics", "imageio_ffmpeg")
    p = run_dpp(*DYNAMIC, "--animation", str(tmp_path / "run.mp4"), timeout=TIMEOUT_S)
    assert p.returncode == 0, p.stderr
    assert "animation: " in p.stdout
    frames = iio.imread(tmp_path / "run.mp4", index=None)
    assert len(frames) > 10
    _not_uniform(frames[len(frames) // 2])


@pytest.mark.parametrize(
    ("option", "name", "says"),
    [
        ("--animation", "run.png", "name it *.gif or *.mp4"),
        ("--scene-png", "scene.gif", "name it *.png"),
        ("--scene-png", "no-such-dir/scene.png", "no such folder"),
        ("--animation", "no-such-dir/run.gif", "no such folder"),
    ],
)
def test_a_bad_picture_file_is_one_line_before_the_run(tmp_path, option, name, says):
    target = tmp_path / name
    p = run_dpp(*DYNAMIC, option, str(target), "--knowledge-out", str(tmp_path / "k.yaml"), timeout=TIMEOUT_S)
    assert p.returncode == 2 and p.stdout == ""
    line = _one_line(p)
    assert option in line and says in line
    # Refused before the run: nothing was written, the knowledge file neither.
    assert not target.exists() and not (tmp_path / "k.yaml").exists()


def test_without_egl_the_pictures_are_one_line_naming_it(tmp_path):
    env = subprocess_env()
    # libglvnd finds no EGL vendor library: no EGL, as on a machine without libegl-mesa0.
    env.update(
        MUJOCO_GL="egl",
        __EGL_VENDOR_LIBRARY_FILENAMES=str(tmp_path / "none.json"),
        __EGL_VENDOR_LIBRARY_DIRS=str(tmp_path),
    )
    p = subprocess.run(
        [sys.executable, "-m", "dplusplus.cli", *DYNAMIC, "--scene-png", str(tmp_path / "scene.png")],
        capture_output=True,
        text=True,
        timeout=TIMEOUT_S,
        env=env,
        check=False,
    )
    assert p.returncode == 2 and p.stdout == ""
    line = _one_line(p)
    assert "EGL" in line and "libegl1" in line
    assert not (tmp_path / "scene.png").exists()


def test_pictures_need_the_physics_body(tmp_path):
    p = run_dpp(
        "navigate",
        "--scenario",
        "paper-robot-maze",
        "--animation",
        str(tmp_path / "run.gif"),
        timeout=TIMEOUT_S,
    )
    assert p.returncode == 2 and "--robot physics" in _one_line(p)
    p = run_dpp("robot-sim", "--help", timeout=TIMEOUT_S)
    assert "--animation" in p.stdout and "--scene-png" in p.stdout
    floor = tmp_path / "floor.txt"
    floor.write_text("....\n" * 3)
    p = run_dpp(
        "robot-sim",
        str(floor),
        "--start",
        "0,1",
        "--heading",
        "E",
        "--pty",
        "--scene-png",
        str(tmp_path / "s.png"),
        timeout=TIMEOUT_S,
    )
    assert p.returncode == 2 and "--body physics" in _one_line(p)
    with pytest.raises(InputError, match="physics"):
        run_embodied(
            Grid.empty(4, 3),
            (0, 1),
            (3, 1),
            make_planner("dpp", detective_range=3, connectivity=4, lookahead=None, mark_old="closed"),
            body="grid",
            record=True,
        )


@pytest.mark.slow
def test_robot_sim_writes_the_pictures_when_it_ends(procs, tmp_path):
    floor = tmp_path / "floor.txt"
    floor.write_text("......\n" * 3)
    gif, png = tmp_path / "run.gif", tmp_path / "scene.png"
    robot, url = start_robot_sim(
        procs,
        *robot_sim_argv(
            "--listen",
            "127.0.0.1:0",
            "--body",
            "physics",
            "--animation",
            str(gif),
            "--scene-png",
            str(png),
            world=floor,
            start="0,1",
        ),
        timeout=TIMEOUT_S,
    )
    assert url.startswith("socket://"), robot.stderr.read()
    drive = run_dpp(*drive_argv(url, size="6x3", start="0,1", goal="3,1"), timeout=TIMEOUT_S)
    assert drive.returncode == 0, drive.stderr
    # The host sent STOP and closed: robot-sim ends, writing the pictures.
    out, err = robot.communicate(timeout=TIMEOUT_S)
    assert robot.returncode == 0 and "Traceback" not in err, err
    assert json.loads(out.strip().splitlines()[-1])["pose"]["cell"] == [3, 1]
    frames = iio.imread(gif, index=None)
    assert len(frames) > 5
    _not_uniform(frames[0])
    assert np.abs(frames[0].astype(int) - frames[-1].astype(int)).max() > 50  # it drove
    assert iio.imread(png).shape == (360, 964, 3)


def test_the_paper_report_shows_the_physical_runs(tmp_path):
    from dplusplus.report.paper import run_paper

    sections = {s.key: s for s in run_paper(tmp_path, quick=True, only=["robot", "physical"], progress=False)}
    assert "fig21_physical.png" in sections["physical"].images
    assert "fig26_physical.png" in sections["physical"].images
    for name in ("fig21_physical.png", "fig26_physical.png"):
        img = iio.imread(tmp_path / name)
        assert img.shape == (360, 964, 3)
        _not_uniform(img)
    md = (tmp_path / "report.md").read_text(encoding="utf-8")
    assert "has not landed" not in md and "on the physical robot" in sections["robot"].markdown()
