"""Every file the package writes goes through one writer (dplusplus.outputs): checked before
the run, written to a temporary file, renamed over the old one only when whole.  The
failures are real: a full tmpfs, /dev/full, a file-size limit, kill -9 during a run."""

from __future__ import annotations

import contextlib
import json
import os
import subprocess
import sys
import textwrap
import warnings
from pathlib import Path

import numpy as np
import pytest

from dplusplus.outputs import (
    CutOffWarning,
    OutputError,
    check_destination,
    partial_path,
    write_bytes,
    write_files,
)
from dplusplus.world.grid import Grid
from dplusplus.world.io import data_path, load_map, save_map
from helpers import needs_extra, run_dpp, spawn_dpp, subprocess_env, wait_until

MAZE = str(data_path("fig20_maze.txt"))
RUN = ("--start", "0,0", "--goal", "6,5")
TIMEOUT_S = 240.0


def errors_of(stderr: str) -> list[str]:
    """stderr without the one-off notice of a first run that compiles the kernels."""
    return [line for line in stderr.splitlines() if not line.startswith("dpp: compiling")]


def refused_before_the_run(d: subprocess.CompletedProcess, needle: str) -> None:
    """Exit 2, one line naming ``needle``, and nothing on stdout: no run happened."""
    lines = errors_of(d.stderr)
    assert d.returncode == 2, d.stderr
    assert len(lines) == 1 and needle in lines[0], lines
    assert d.stdout == ""


def failed_side_output(d: subprocess.CompletedProcess, needle: str) -> dict:
    """Exit 2, one line naming ``needle``, and the run's JSON on stdout all the same."""
    lines = errors_of(d.stderr)
    assert d.returncode == 2, d.stderr
    assert len(lines) == 1 and needle in lines[0], lines
    result: dict = json.loads(d.stdout)
    assert result["status"] == "reached"
    return result


def leftovers(folder: Path, keep: set[str]) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name not in keep)


@pytest.fixture
def small_disk(tmp_path):
    """A 2 MiB tmpfs (a disk that really fills); skipped where mounting is not allowed."""
    where = tmp_path / "disk"
    where.mkdir()
    p = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=2m", "tmpfs", str(where)], capture_output=True, check=False
    )
    if p.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {p.stderr.decode().strip()}")
    try:
        yield where
    finally:
        subprocess.run(["umount", "-l", str(where)], check=False)


def fill(disk: Path, leave: int = 0) -> None:
    """Fill ``disk`` until at most ``leave`` bytes are free."""
    with (disk / "filler").open("ab") as f, contextlib.suppress(OSError):
        while True:
            st = os.statvfs(disk)
            free = st.f_bavail * st.f_frsize - leave
            if free <= 0:
                break
            f.write(b"\0" * min(free, 1 << 16))
            f.flush()


@pytest.fixture(scope="module")
def big_map(tmp_path_factory) -> Path:
    """A map whose run records a few MB (many chunks): room for a kill or a full disk midway."""
    rng = np.random.default_rng(1)
    state = (rng.random((300, 300)) < 0.25).astype(np.uint8)
    state[0, 0] = state[-1, -1] = 0
    path = tmp_path_factory.mktemp("big") / "big.map"
    save_map(Grid(state), path)
    return path


BIG_RUN = ("--start", "0,0", "--goal", "299,299", "--cycle-ms", "0")


# -- the writer itself ----------------------------------------------------------------------
def test_a_write_cut_by_a_file_size_limit_keeps_the_old_file(tmp_path):
    target = tmp_path / "out.txt"
    target.write_bytes(b"old")
    code = textwrap.dedent(f"""
        import resource, signal
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # EFBIG rather than the signal
        resource.setrlimit(resource.RLIMIT_FSIZE, (1000, 1000))
        from dplusplus.outputs import OutputError, write_bytes
        try:
            write_bytes({str(target)!r}, b"x" * 5000, "test")
        except OutputError as exc:
            print(exc)
        else:
            print("written")
    """)
    p = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=subprocess_env(), check=False
    )
    assert p.returncode == 0, p.stderr
    assert "cannot write it (File too large)" in p.stdout and "the old out.txt is kept" in p.stdout
    assert target.read_bytes() == b"old"
    assert leftovers(tmp_path, {"out.txt"}) == []  # the temporary file is gone


def test_a_device_that_refuses_the_bytes_is_an_error_not_a_success():
    with pytest.raises(OutputError, match="No space left on device"):
        write_bytes("/dev/full", b"x" * 10, "test")
    assert write_bytes("/dev/null", b"x" * 10, "test") == Path("/dev/null")


def test_a_pair_is_written_both_or_neither(tmp_path):
    image, doc = tmp_path / "k.pgm", tmp_path / "k.yaml"
    image.write_bytes(b"old image")
    doc.symlink_to("/dev/full")  # the second file of the pair cannot be written
    with pytest.raises(OutputError, match="No space left on device"):
        write_files({image: b"new image", doc: b"new doc"}, "test")
    assert image.read_bytes() == b"old image"
    assert leftovers(tmp_path, {"k.pgm", "k.yaml"}) == []
    doc.unlink()
    write_files({image: b"new image", doc: b"new doc"}, "test")
    assert (image.read_bytes(), doc.read_bytes()) == (b"new image", b"new doc")


def test_a_link_to_a_file_is_kept_and_the_file_replaced(tmp_path):
    real, link = tmp_path / "real.txt", tmp_path / "link.txt"
    real.write_bytes(b"old")
    link.symlink_to(real)
    write_bytes(link, b"new", "test")
    assert link.is_symlink() and real.read_bytes() == b"new"


def test_destinations_are_refused_before_any_work(tmp_path):
    (tmp_path / "floor.png").write_bytes(b"map")
    for path, kwargs, needle in (
        (tmp_path, {}, "that is a folder"),
        (tmp_path / "out.xyz", {"suffixes": (".png",)}, "name it *.png"),
        (tmp_path / "no" / "out.png", {}, "no such folder"),
        (tmp_path / "floor.png", {"inputs": [("the map", tmp_path / "floor.png")]}, "overwrite the map"),
        (
            tmp_path / "k.yaml",
            {"inputs": [("the map", tmp_path / "k.pgm")], "beside": (".pgm",)},
            "overwrite",
        ),
    ):
        with pytest.raises(OutputError, match=needle.replace("*", r"\*")):
            check_destination(path, "--out", **kwargs)
    assert check_destination("/dev/null", "--png", (".png",)) == Path("/dev/null")  # a device: any name


# -- pictures ---------------------------------------------------------------------------------
def test_a_picture_over_its_map_is_refused_before_the_run(tmp_path):
    floor = tmp_path / "floor.png"
    save_map(load_map(MAZE), floor)
    before = floor.read_bytes()
    d = run_dpp("navigate", str(floor), *RUN, "--png", str(floor), "--json", timeout=TIMEOUT_S)
    refused_before_the_run(d, "would overwrite the map")
    assert floor.read_bytes() == before


def test_a_picture_of_an_unknown_format_or_a_folder_is_refused_before_the_run(tmp_path):
    d = run_dpp("navigate", MAZE, *RUN, "--png", str(tmp_path / "out.xyz"), "--json", timeout=TIMEOUT_S)
    refused_before_the_run(d, "name it *.png")
    folder = tmp_path / "adir"
    folder.mkdir()
    d = run_dpp("navigate", MAZE, *RUN, "--png", str(folder), timeout=TIMEOUT_S)
    refused_before_the_run(d, "that is a folder")
    assert leftovers(tmp_path, {"adir"}) == [] and list(folder.iterdir()) == []


def test_a_picture_onto_dev_full_fails_and_the_json_still_comes():
    d = run_dpp("navigate", MAZE, *RUN, "--png", "/dev/full", "--json", timeout=TIMEOUT_S)
    failed_side_output(d, "--png /dev/full: cannot write it (No space left on device)")


def test_a_picture_on_a_full_disk_keeps_the_old_one(small_disk):
    old = small_disk / "run.png"
    old.write_bytes(b"old picture")
    fill(small_disk)
    d = run_dpp("navigate", MAZE, *RUN, "--png", str(old), "--json", timeout=TIMEOUT_S)
    failed_side_output(d, "the old run.png is kept")
    assert old.read_bytes() == b"old picture"
    assert leftovers(small_disk, {"run.png", "filler"}) == []


# -- knowledge files --------------------------------------------------------------------------
def test_knowledge_on_a_full_disk_keeps_the_old_pair(small_disk, tmp_path):
    known = small_disk / "k.yaml"
    d = run_dpp("navigate", MAZE, *RUN, "--knowledge-out", str(known), timeout=TIMEOUT_S)
    assert d.returncode == 0, d.stderr
    before = known.read_bytes(), known.with_suffix(".pgm").read_bytes()
    fill(small_disk)
    d = run_dpp("navigate", MAZE, *RUN, "--knowledge-out", str(known), "--json", timeout=TIMEOUT_S)
    failed_side_output(d, "No space left on device")
    assert (known.read_bytes(), known.with_suffix(".pgm").read_bytes()) == before
    assert load_map(known).width == 7  # still a whole map
    assert leftovers(small_disk, {"k.yaml", "k.pgm", "filler"}) == []


def test_knowledge_onto_dev_full_leaves_no_half_pair(tmp_path):
    known = tmp_path / "k.yaml"
    known.symlink_to("/dev/full")
    d = run_dpp("navigate", MAZE, *RUN, "--knowledge-out", str(known), "--json", timeout=TIMEOUT_S)
    failed_side_output(d, "No space left on device")
    assert not known.with_suffix(".pgm").exists()  # the image was never put in place
    assert leftovers(tmp_path, {"k.yaml"}) == []


# -- the result on stdout ---------------------------------------------------------------------
def test_json_with_stdout_closed_is_exit_2_not_silence():
    p = subprocess.run(
        [sys.executable, "-m", "dplusplus.cli", "navigate", MAZE, *RUN, "--json"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        env=subprocess_env(),
        preexec_fn=lambda: os.close(1),
        timeout=TIMEOUT_S,
        check=False,
    )
    lines = errors_of(p.stderr)
    assert p.returncode == 2 and len(lines) == 1 and "standard output is closed" in lines[0], p.stderr


def test_json_onto_a_full_device_is_exit_2():
    with open("/dev/full", "w") as full:
        p = subprocess.run(
            [sys.executable, "-m", "dplusplus.cli", "navigate", MAZE, *RUN, "--json"],
            stdout=full,
            stderr=subprocess.PIPE,
            text=True,
            env=subprocess_env(),
            timeout=TIMEOUT_S,
            check=False,
        )
    lines = errors_of(p.stderr)
    assert p.returncode == 2 and len(lines) == 1, p.stderr
    assert "cannot write the result to the standard output (No space left on device)" in lines[0]


# -- recordings -------------------------------------------------------------------------------
def read_cut_off(path: Path) -> list[dict]:
    """The package's reader on a cut-off file: its frames, and the warning that says so."""
    from dplusplus.ros import read_frames

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        frames = list(read_frames(path))
    said = [w for w in caught if issubclass(w.category, CutOffWarning)]
    assert len(said) == 1 and "was cut off" in str(said[0].message)
    assert f"{len(frames)} frames" in str(said[0].message)
    return frames


def test_a_refused_port_keeps_the_old_recording(tmp_path):
    needs_extra("record", "rosbags", "mcap")
    keep = tmp_path / "keep.mcap"
    keep.write_bytes(b"an old recording")
    d = run_dpp(
        "drive",
        "--port",
        "socket://127.0.0.1:1",
        "--size",
        "7x6",
        *RUN,
        "--heading",
        "E",
        "--record",
        str(keep),
        timeout=TIMEOUT_S,
    )
    assert d.returncode == 2 and len(errors_of(d.stderr)) == 1, d.stderr
    assert keep.read_bytes() == b"an old recording"
    assert leftovers(tmp_path, {"keep.mcap"}) == []


def test_a_full_disk_during_a_run_keeps_the_old_recording(small_disk, big_map):
    needs_extra("record", "rosbags", "mcap")
    keep = small_disk / "keep.mcap"
    keep.write_bytes(b"an old recording")
    fill(small_disk, leave=600_000)  # room for a few chunks, not for the run
    d = run_dpp("navigate", str(big_map), *BIG_RUN, "--record", str(keep), "--json", timeout=TIMEOUT_S)
    failed_side_output(d, "--record")
    assert "No space left on device" in d.stderr and "keep.partial.mcap" in d.stderr
    assert keep.read_bytes() == b"an old recording"
    frames = read_cut_off(partial_path(keep))
    assert frames and [f["index"] for f in frames] == list(range(len(frames)))


def test_kill_9_during_a_run_leaves_a_readable_partial_recording(tmp_path, big_map, procs):
    needs_extra("record", "rosbags", "mcap")
    from mcap.exceptions import EndOfFile
    from mcap.reader import NonSeekingReader

    keep = tmp_path / "run.mcap"
    keep.write_bytes(b"an old recording")
    partial = partial_path(keep)
    p = subprocess.Popen(
        [sys.executable, "-m", "dplusplus.cli", "navigate", str(big_map), *BIG_RUN, "--record", str(keep)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env=subprocess_env(),
    )
    procs.append(p)
    # Killed once a few chunks (256 KiB each) are on disk, long before the run's end.
    wait_until(
        lambda: partial.exists() and partial.stat().st_size > 800_000, TIMEOUT_S, "a growing recording"
    )
    p.kill()
    p.wait()
    assert keep.read_bytes() == b"an old recording"
    frames = read_cut_off(partial)
    assert len(frames) > 10 and [f["index"] for f in frames] == list(range(len(frames)))
    assert all(f["status"] == "running" for f in frames)
    # The mcap library reads it as a stream, message by message, to where it was cut.
    topics: set[str] = set()
    with partial.open("rb") as f, contextlib.suppress(EndOfFile):
        for _, channel, _ in NonSeekingReader(f).iter_messages(log_time_order=False):
            topics.add(channel.topic)
    assert {"/map", "/robot_pose", "/dpp/cycle"} <= topics


def test_a_finished_recording_replaces_the_old_one_and_warns_of_nothing(tmp_path):
    needs_extra("record", "rosbags", "mcap")
    from dplusplus.ros import read_frames

    keep = tmp_path / "keep.mcap"
    keep.write_bytes(b"an old recording")
    d = run_dpp("navigate", MAZE, *RUN, "--record", str(keep), "--json", timeout=TIMEOUT_S)
    assert d.returncode == 0, d.stderr
    with warnings.catch_warnings():
        warnings.simplefilter("error", CutOffWarning)
        frames = list(read_frames(keep))
    assert frames[-1]["status"] == "reached"
    assert leftovers(tmp_path, {"keep.mcap"}) == []


def test_report_folders_and_files_are_checked_before_the_run(tmp_path):
    a_file = tmp_path / "a-file"
    a_file.write_text("kept")
    for argv, needle in (
        (("demo", "--out", str(a_file)), "dpp demo --out"),
        (("paper", "--quick", "--only", "6", "--out", str(a_file)), "dpp paper --out"),
        (("bench", "cycle", "--quick", "--out", str(a_file)), "bench --out"),
        (("bench", "--quick", "--json", str(tmp_path / "figures.txt")), "name it *.json"),
    ):
        d = run_dpp(*argv, timeout=TIMEOUT_S)
        refused_before_the_run(d, needle)
    assert a_file.read_text() == "kept" and leftovers(tmp_path, {"a-file"}) == []


def test_a_recording_cut_in_two_reads_to_its_cut_and_the_monitor_says_so(tmp_path, big_map, procs):
    needs_extra("record", "rosbags", "mcap")
    needs_extra("monitor")
    import select

    whole = tmp_path / "whole.mcap"
    d = run_dpp("navigate", str(big_map), *BIG_RUN, "--record", str(whole), "--json", timeout=TIMEOUT_S)
    assert d.returncode == 0, d.stderr
    data = whole.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) * 3 // 5])
    frames = read_cut_off(cut)
    from dplusplus.ros import read_frames

    assert frames == list(read_frames(whole))[: len(frames)] and len(frames) > 10
    # port 0: the system's free port (a port found free and closed may be taken again)
    p = spawn_dpp("monitor", str(cut), "--port", "0", stdout=subprocess.DEVNULL)
    procs.append(p)
    line, said = "", []
    while not line.startswith("dpp: warning"):
        ready, _, _ = select.select([p.stderr], [], [], TIMEOUT_S)
        assert ready, f"dpp monitor said nothing more after {said}"
        line = p.stderr.readline()
        said.append(line)
        assert line, f"dpp monitor ended (exit {p.wait()}) without a warning, having said {said}"
    assert f"{cut} was cut off" in line and f"{len(frames)} frames" in line


def test_a_killed_writers_temporary_file_is_removed_by_the_next_write(tmp_path):
    # A child that is gone: its PID names a process that no longer runs.
    child = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"], check=True, capture_output=True, text=True
    )
    dead = int(child.stdout)
    target = tmp_path / "out.json"
    litter = tmp_path / f".out.json.{dead}.tmp"
    litter.write_text("half a file")
    alive = tmp_path / f".out.json.{os.getppid()}.tmp"  # a running writer's: kept
    alive.write_text("being written")
    other = tmp_path / f".other.json.{dead}.tmp"  # another file's: not this write's business
    other.write_text("x")
    write_bytes(target, b"{}", "--json-out")
    assert target.read_bytes() == b"{}"
    assert not litter.exists()
    assert alive.exists() and other.exists()
