"""Bad input, tried as a new user would: each case ends in one clear error line.

Files are made in ``tmp_path``; devices and FIFOs are refused from their
``stat`` before they are opened; oversized files and maps are refused from
their size or header, without being read whole.
"""

from __future__ import annotations

import ast
import math
import os
import struct
import subprocess
import sys
import threading
import warnings
import zlib
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import dplusplus.world as world_pkg
from dplusplus import plan
from dplusplus.errors import InputError
from dplusplus.planners.base import Problem
from dplusplus.world import (
    BLOCKED,
    FREE,
    UNKNOWN,
    Grid,
    MapError,
    as_grid,
    load_map,
    read_ascii_map,
    read_image_map,
    read_movingai_map,
    read_ros_map,
    read_scen,
    scen_map_path,
)
from dplusplus.world._files import (
    MAX_CELLS,
    MAX_FILE_BYTES,
    MAX_SCEN_BYTES,
    MAX_SIDE,
    MAX_YAML_BYTES,
)

HERE = Path(__file__).resolve().parent
MAPS = HERE / "data" / "maps"
SRC = Path(world_pkg.__file__).resolve().parent
BOM = b"\xef\xbb\xbf"
TINY_MAP = b"type octile\nheight 2\nwidth 3\nmap\n...\n.@.\n"
SCEN_LINE = "0\tmaps/x/tiny.map\t3\t2\t0\t0\t2\t1\t2.41421356\n"
ROS_KEYS = {
    "image": "m.pgm",
    "resolution": "0.05",
    "origin": "[0.0, 0.0, 0.0]",
    "negate": "0",
    "occupied_thresh": "0.65",
    "free_thresh": "0.196",
}


# -- helpers ----------------------------------------------------------------------
def _one_line(err: BaseException, *words: str) -> str:
    """Assert the message is one short line naming every word; return it."""
    text = str(err)
    assert "\n" not in text and len(text) < 400, text[:500]
    for word in words:
        assert word in text, (word, text)
    return text


def _raises(kind: type[BaseException], call, *words: str) -> str:
    with pytest.raises(kind) as info:
        call()
    return _one_line(info.value, *words)


def _within(call, seconds: float = 30.0):
    """Run ``call`` in a thread so a regression that blocks fails instead of hanging."""
    box: dict[str, object] = {}

    def run():
        try:
            box["value"] = call()
        except BaseException as exc:  # noqa: BLE001 - handed back to the test
            box["error"] = exc

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    thread.join(seconds)
    assert not thread.is_alive(), "the reader blocked"
    if "error" in box:
        raise box["error"]  # type: ignore[misc]
    return box.get("value")


def _ros_yaml(folder: Path, name: str = "m.yaml", write_image: bool = True, **keys: str) -> Path:
    if write_image:
        Image.fromarray(np.array([[0, 255]], dtype=np.uint8)).save(folder / "m.pgm")
    values = {**ROS_KEYS, **keys}
    path = folder / name
    path.write_text("".join(f"{k}: {v}\n" for k, v in values.items()), encoding="utf-8")
    return path


def _png_header_only(path: Path, width: int, height: int) -> Path:
    """A PNG whose IHDR declares ``width`` x ``height`` 8-bit gray, with one tiny IDAT."""

    def chunk(kind: bytes, data: bytes) -> bytes:
        return (
            struct.pack(">I", len(data))
            + kind
            + data
            + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)
        )

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    path.write_bytes(
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", ihdr)
        + chunk(b"IDAT", zlib.compress(b"\x00" * 16))
        + chunk(b"IEND", b"")
    )
    return path


READERS = {
    ".map": read_movingai_map,
    ".scen": read_scen,
    ".yaml": read_ros_map,
    ".png": read_image_map,
    ".txt": read_ascii_map,
}


# -- structure --------------------------------------------------------------------
def _world_imports(module: Path) -> set[str]:
    """The ``dplusplus.world`` modules ``module`` imports, at any depth of its code."""
    found: set[str] = set()
    for node in ast.walk(ast.parse(module.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.level == 1:
            if node.module:
                found.add(node.module.split(".")[0])
            else:
                found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and (node.module or "").startswith("dplusplus.world."):
            found.add(node.module.split(".")[2])
    return found


def test_world_modules_import_no_cycle():
    # Lazy imports count: no module may import one that imports it back.
    graph = {p.stem: _world_imports(p) for p in SRC.glob("*.py") if p.stem != "__init__"}
    assert "io" not in set().union(*(deps for name, deps in graph.items() if name != "io"))

    def reaches(start: str, target: str, seen: set[str]) -> bool:
        for dep in graph.get(start, ()):
            if dep == target or (dep not in seen and reaches(dep, target, seen | {dep})):
                return True
        return False

    cycles = [name for name in graph if reaches(name, name, {name})]
    assert cycles == []


# -- files that are not regular files ---------------------------------------------
@pytest.mark.parametrize("suffix", sorted(READERS))
def test_fifo_is_refused_without_blocking(tmp_path, suffix):
    fifo = tmp_path / f"pipe{suffix}"
    os.mkfifo(fifo)
    with pytest.raises(MapError) as info:
        _within(lambda: READERS[suffix](fifo))
    _one_line(info.value, str(fifo), "FIFO")
    if suffix != ".scen":
        with pytest.raises(MapError) as info:
            _within(lambda: load_map(fifo))
        _one_line(info.value, "FIFO")


@pytest.mark.parametrize("device", ["/dev/zero", "/dev/urandom"])
@pytest.mark.parametrize("suffix", sorted(READERS))
def test_devices_are_refused(tmp_path, device, suffix):
    if not os.path.exists(device):
        pytest.skip(f"{device} does not exist on this platform")
    link = tmp_path / f"dev{suffix}"
    link.symlink_to(device)
    _raises(MapError, lambda: _within(lambda: READERS[suffix](link)), str(link), "device")
    _raises(MapError, lambda: _within(lambda: load_map(device)), device, "device")


@pytest.mark.parametrize("suffix", sorted(READERS))
def test_directory_is_refused(tmp_path, suffix):
    folder = tmp_path / f"folder{suffix}"
    folder.mkdir()
    _raises(MapError, lambda: READERS[suffix](folder), "directory")


def test_ros_image_that_is_a_fifo(tmp_path):
    path = _ros_yaml(tmp_path, write_image=False, image="pipe.pgm")
    os.mkfifo(tmp_path / "pipe.pgm")
    _raises(MapError, lambda: _within(lambda: read_ros_map(path)), "pipe.pgm", "FIFO")


# -- size caps --------------------------------------------------------------------
def _sparse(path: Path, size: int) -> Path:
    with open(path, "wb") as f:
        f.truncate(size)  # sparse: costs no disk and no time
    return path


@pytest.mark.parametrize(
    ("suffix", "limit"),
    [
        (".map", MAX_FILE_BYTES),
        (".txt", MAX_FILE_BYTES),
        (".png", MAX_FILE_BYTES),
        (".scen", MAX_SCEN_BYTES),
        (".yaml", MAX_YAML_BYTES),
    ],
)
def test_oversized_file_is_refused_from_its_size(tmp_path, suffix, limit):
    path = _sparse(tmp_path / f"big{suffix}", limit + 1)
    _raises(MapError, lambda: READERS[suffix](path), str(path), f"{limit + 1:,} bytes")


def test_caps_hold_the_largest_map():
    # A Moving AI map of MAX_CELLS cells with CRLF rows fits in the byte cap.
    side = int(MAX_CELLS**0.5)
    assert side * (side + 2) + 100 <= MAX_FILE_BYTES
    assert 4 * MAX_CELLS <= MAX_FILE_BYTES  # an uncompressed 32-bit BMP
    assert MAX_SIDE * MAX_SIDE >= MAX_CELLS


def test_movingai_header_too_large_is_refused_before_reading_rows(tmp_path):
    path = tmp_path / "huge.map"
    path.write_bytes(b"type octile\nheight 100000\nwidth 100000\nmap\n...\n")
    _raises(MapError, lambda: read_movingai_map(path), "100000x100000", "largest supported")
    path.write_bytes(b"type octile\nheight 1\nwidth %d\nmap\n.\n" % (MAX_SIDE + 1))
    _raises(MapError, lambda: read_movingai_map(path), "cells a side")


def test_ascii_too_many_rows_is_refused(tmp_path):
    path = tmp_path / "tall.txt"
    path.write_bytes(b".\n" * (MAX_SIDE + 1))
    _raises(MapError, lambda: read_ascii_map(path), f"1x{MAX_SIDE + 1}", "largest supported")


def test_ascii_of_newlines_only_is_empty(tmp_path):
    path = tmp_path / "blank.txt"
    path.write_bytes(b"\n" * 1_000_000)
    _raises(MapError, lambda: read_ascii_map(path), "empty map")


@pytest.mark.parametrize(
    ("width", "height"), [(12000, 12000), (20000, 20000), (int(MAX_CELLS**0.5) + 1, int(MAX_CELLS**0.5))]
)
def test_image_too_large_is_refused_from_its_header(tmp_path, width, height):
    # 12000x12000 is over Pillow's warning limit, 20000x20000 over its error limit.
    path = _png_header_only(tmp_path / "huge.png", width, height)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # Pillow's DecompressionBombWarning must not escape
        _raises(MapError, lambda: read_image_map(path), str(path), "largest")
        _raises(MapError, lambda: load_map(path), "largest")
        yaml_path = _ros_yaml(tmp_path, write_image=False, image="huge.png")
        _raises(MapError, lambda: read_ros_map(yaml_path), "huge.png", "largest")


def test_image_just_within_the_limit_is_decoded(tmp_path):
    # The header-only PNG of an allowed size passes the size check and then
    # fails as truncated: the check does not refuse allowed sizes.
    path = _png_header_only(tmp_path / "ok.png", 64, 64)
    _raises(MapError, lambda: read_image_map(path), "cannot read image")


# -- long lines are quoted short ---------------------------------------------------
def test_huge_first_line_is_quoted_short(tmp_path):
    long_line = b"x" * 5_000_000
    path = tmp_path / "long.map"
    path.write_bytes(long_line + b"\n" + TINY_MAP)
    text = _raises(MapError, lambda: read_movingai_map(path), "bad header line", "...")
    assert "x" * 61 not in text
    path = tmp_path / "long.scen"
    path.write_bytes(long_line + b"\n")
    _raises(MapError, lambda: read_scen(path), "version")
    path.write_bytes(b"version 1\n0\tm.map\t3\t2\t" + long_line + b"\t0\t2\t1\t2.4\n")
    text = _raises(MapError, lambda: read_scen(path), "field 5", "...")
    assert "x" * 61 not in text


def test_long_yaml_values_are_quoted_short(tmp_path):
    path = _ros_yaml(tmp_path, resolution="a" * 10_000)
    text = _raises(MapError, lambda: read_ros_map(path), "'resolution' must be a number", "...")
    assert "a" * 61 not in text


# -- ROS YAML ---------------------------------------------------------------------
def test_yaml_alias_bomb_is_refused(tmp_path):
    lines = ['a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    for i, name in enumerate("bcdefghi"):
        prev = "abcdefghi"[i]
        lines.append(f"{name}: &{name} [" + ",".join([f"*{prev}"] * 9) + "]")
    lines.append("image: *i")
    path = tmp_path / "bomb.yaml"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    _raises(MapError, lambda: _within(lambda: read_ros_map(path)), str(path), "alias")


def test_yaml_duplicate_key_is_refused(tmp_path):
    path = _ros_yaml(tmp_path)
    path.write_text(path.read_text() + "resolution: 0.1\n", encoding="utf-8")
    text = _raises(MapError, lambda: read_ros_map(path), "duplicate key 'resolution'")
    assert text.startswith(f"{path}:7:")


@pytest.mark.parametrize(
    ("keys", "words"),
    [
        ({"occupied_thresh": "1.5"}, ["'occupied_thresh'", "[0, 1]"]),
        ({"occupied_thresh": "-0.5"}, ["'occupied_thresh'", "[0, 1]"]),
        ({"free_thresh": "-0.1"}, ["'free_thresh'", "[0, 1]"]),
        ({"free_thresh": "0.7"}, ["'free_thresh'", "less than", "'occupied_thresh'"]),
        ({"free_thresh": "0.65"}, ["'free_thresh'", "less than"]),
        ({"free_thresh": ".nan"}, ["'free_thresh'", "finite"]),
        ({"origin": "[.nan, 0.0, 0.0]"}, ["'origin'", "finite"]),
        ({"origin": "[0.0, .inf, 0.0]"}, ["'origin'", "finite"]),
        ({"resolution": ".inf"}, ["'resolution'", "finite"]),
        ({"resolution": ".nan"}, ["'resolution'", "finite"]),
    ],
)
def test_yaml_bad_numbers_are_refused(tmp_path, keys, words):
    path = _ros_yaml(tmp_path, **keys)
    _raises(MapError, lambda: read_ros_map(path), str(path), *words)


def test_yaml_thresholds_at_the_ends_are_accepted(tmp_path):
    grid = read_ros_map(_ros_yaml(tmp_path, free_thresh="0", occupied_thresh="1"))
    # occ 1.0 (black) is not above 1, occ 0.0 (white) not below 0: both unknown.
    assert grid.state.tolist() == [[UNKNOWN, UNKNOWN]]


# -- byte-order marks, one rule -----------------------------------------------------
def test_bom_is_accepted_in_every_text_format(tmp_path):
    (tmp_path / "tiny.map").write_bytes(BOM + TINY_MAP)
    grid = read_movingai_map(tmp_path / "tiny.map")
    assert grid.state.tolist() == [[FREE, FREE, FREE], [FREE, BLOCKED, FREE]]
    (tmp_path / "t.scen").write_bytes(BOM + ("version 1\n" + SCEN_LINE).encode())
    assert read_scen(tmp_path / "t.scen")[0].goal == (2, 1)
    (tmp_path / "t.txt").write_bytes(BOM + b"..#\n")
    assert read_ascii_map(tmp_path / "t.txt").state.tolist() == [[FREE, FREE, BLOCKED]]
    path = _ros_yaml(tmp_path)
    path.write_bytes(BOM + path.read_bytes())
    assert read_ros_map(path).state.tolist() == [[BLOCKED, FREE]]


# -- .scen whose map is elsewhere ----------------------------------------------------
def test_scen_map_not_beside_points_to_the_map_option(tmp_path):
    path = tmp_path / "one.scen"
    path.write_text("version 1\n" + SCEN_LINE, encoding="utf-8")
    _raises(
        MapError,
        lambda: scen_map_path(path, read_scen(path)),
        "not found beside the .scen",
        "--map MAP",
        str(tmp_path / "tiny.map"),
    )


# -- Grid construction ----------------------------------------------------------------
@pytest.mark.parametrize(
    ("array", "words"),
    [
        (np.array([[0.0, 1.5]]), ["non-integral"]),
        (np.array([[0.0, np.nan]]), ["NaN"]),
        (np.array([[0.0, np.inf]]), ["NaN or infinity"]),
        (np.array([[True, False]]), ["boolean", "Grid.from_passable"]),
        (np.array([[0, 3]], dtype=np.uint8), ["FREE (0), BLOCKED (1) or UNKNOWN (2)", "to 3"]),
        (np.array([[0, -1]]), ["from -1"]),
        (np.array([[0, 256]]), ["to 256"]),
        (np.array([["0", "1"]]), ["numbers"]),
        (np.zeros(4, dtype=np.uint8), ["2-D"]),
        (np.zeros((0, 3), dtype=np.uint8), ["non-empty"]),
    ],
)
def test_grid_refuses_ambiguous_arrays(array, words):
    _raises(InputError, lambda: Grid(array), *words)


def test_grid_accepts_integral_arrays():
    state = np.array([[FREE, BLOCKED], [UNKNOWN, FREE]], dtype=np.uint8)
    grid = Grid(state)
    assert grid.state is state  # a C-contiguous uint8 array is used, not copied
    for other in (state.astype(np.int64), state.astype(np.float32), state.tolist()):
        assert np.array_equal(Grid(other).state, state)
        assert Grid(other).state.dtype == np.uint8
    passable = np.array([[True, False]])
    assert Grid.from_passable(passable).state.tolist() == [[FREE, BLOCKED]]


# -- cells --------------------------------------------------------------------------
@pytest.mark.parametrize(
    "cell", [(5.5, 16.2), (5.0, 1.0), (5, 16, 0), (True, 0), (1,), "5,16", None, 5, (np.float64(1), 2)]
)
def test_cells_must_be_two_integers(cell):
    grid = Grid.empty(20, 20)
    _raises(InputError, lambda: Problem(grid, cell, (0, 0)), "start", "pair of integers")
    _raises(InputError, lambda: plan(grid, (0, 0), cell), "goal", "pair of integers")


def test_numpy_integer_cells_are_accepted():
    grid = Grid.empty(20, 20)
    problem = Problem(grid, (np.int64(5), np.uint8(16)), np.array([3, 4]))
    assert (problem.start, problem.goal) == ((5, 16), (3, 4))
    assert all(type(v) is int for v in problem.start + problem.goal)


def test_cell_off_the_map_and_blocked():
    grid = Grid(np.array([[FREE, BLOCKED]], dtype=np.uint8))
    _raises(InputError, lambda: Problem(grid, (2, 0), (0, 0)), "start (2, 0)", "outside")
    _raises(InputError, lambda: Problem(grid, (0, 0), (1, 0)), "goal (1, 0)", "blocked")


@pytest.mark.parametrize(
    ("value", "words"),
    [
        ("maps/arena.map", ["got str", "dpp.load_map(path)"]),
        (Path("maps/arena.map"), ["load_map"]),
        (np.zeros((3, 3), dtype=np.uint8), ["got ndarray", "Grid.from_passable"]),
        (None, ["got NoneType"]),
    ],
)
def test_a_grid_is_expected(value, words):
    _raises(TypeError, lambda: Problem(value, (0, 0), (1, 1)), "expected a dplusplus.Grid", *words)
    _raises(TypeError, lambda: plan(value, (0, 0), (1, 1)), "expected a dplusplus.Grid")
    _raises(TypeError, lambda: as_grid(value, "map"), "map: expected")


# -- one rule for UNKNOWN start and goal ------------------------------------------------
def _unknown_grid() -> Grid:
    state = np.zeros((3, 4), dtype=np.uint8)
    state[0, 0] = UNKNOWN
    state[2, 3] = UNKNOWN
    return Grid(state)


def test_unknown_start_or_goal_needs_allow_unknown():
    grid = _unknown_grid()
    _raises(InputError, lambda: Problem(grid, (0, 0), (1, 1)), "start (0, 0)", "unknown cell")
    _raises(InputError, lambda: Problem(grid, (1, 1), (3, 2)), "goal (3, 2)", "unknown cell")
    _raises(InputError, lambda: plan(grid, (1, 1), (3, 2)), "goal (3, 2)", "unknown cell")
    assert Problem(grid, (0, 0), (3, 2), allow_unknown=True).start == (0, 0)
    result = plan(grid, (0, 0), (3, 2), allow_unknown=True)
    assert result.found and tuple(result.path[0]) == (0, 0) and tuple(result.path[-1]) == (3, 2)


def test_blocked_goal_is_refused_even_with_allow_unknown():
    grid = Grid(np.array([[FREE, BLOCKED, UNKNOWN]], dtype=np.uint8))
    _raises(InputError, lambda: plan(grid, (0, 0), (1, 0), allow_unknown=True), "goal (1, 0)", "blocked")


# -- errors from world/ are InputErrors -------------------------------------------------
def test_world_validation_raises_input_error(tmp_path):
    from dplusplus.world import save_map
    from dplusplus.world.image import check_threshold
    from dplusplus.world.rosmap import image_to_occupancy, write_ros_map

    grid = Grid(np.array([[FREE, UNKNOWN]], dtype=np.uint8))
    cases = [
        lambda: check_threshold(300),
        lambda: load_map(MAPS / "tiny.map", threshold=-1),
        lambda: save_map(grid, tmp_path / "x.gif"),
        lambda: save_map(grid, tmp_path / "x.map"),
        lambda: save_map(grid, tmp_path / "x.png"),
        lambda: write_ros_map(grid, tmp_path / "x.yaml", free_thresh=0.9),
        lambda: write_ros_map(grid, tmp_path / "x.yaml", "jpg"),
        lambda: image_to_occupancy(Image.new("L", (1, 1)), "binary"),
        lambda: grid.cell_to_world(0, 0),
    ]
    for case in cases:
        _raises(InputError, case)


# -- the CLI: exit 2, one line, no traceback ----------------------------------------------
def _cli(tmp_path: Path, map_path: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(SRC.parents[1])}
    return subprocess.run(
        [sys.executable, "-m", "dplusplus.cli", "plan", str(map_path), "--start", "0,0", "--goal", "1,1"],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
        cwd=tmp_path,
        check=False,
    )


def test_cli_bad_files_exit_2_on_one_line(tmp_path):
    fifo = tmp_path / "pipe.map"
    os.mkfifo(fifo)
    bomb = tmp_path / "bomb.yaml"
    bomb.write_text('a: &a ["x","x","x"]\nb: &b [*a,*a,*a]\nimage: *b\n', encoding="utf-8")
    long_line = tmp_path / "long.map"
    long_line.write_bytes(b"y" * 5_000_000 + b"\n")
    cases = {
        fifo: "FIFO",
        Path("/dev/zero"): "device",
        bomb: "alias",
        _png_header_only(tmp_path / "huge.png", 12000, 12000): "largest",
        long_line: "bad header line",
    }
    for path, word in cases.items():
        run = _cli(tmp_path, path)
        lines = run.stderr.strip().splitlines()
        assert run.returncode == 2, (path, run.stderr[:500])
        assert len(lines) == 1 and word in lines[0], (path, run.stderr[:500])
        assert "Traceback" not in run.stderr and "Warning" not in run.stderr
        assert len(run.stdout) == 0


def test_scen_problem_on_an_unknown_cell_follows_the_same_rule(tmp_path):
    from dplusplus.world import check_scen_against_map

    path = tmp_path / "u.scen"
    path.write_text("version 1\n0\tu.map\t4\t3\t1\t1\t3\t2\t2.8\n", encoding="utf-8")
    problems = read_scen(path)
    _raises(
        MapError,
        lambda: check_scen_against_map(path, problems, _unknown_grid()),
        f"{path}:2:",
        "goal (3, 2)",
        "unknown cell",
    )
    check_scen_against_map(path, problems, _unknown_grid(), allow_unknown=True)


# -- the public API: the documented exception, naming the parameter -------------------
def _api_cases():
    import dplusplus as dpp

    grid = Grid.empty(5, 5)
    return [
        ("Grid resolution NaN", lambda: Grid.empty(5, 5, resolution=float("nan")), ValueError, "resolution"),
        ("Grid resolution < 0", lambda: Grid.empty(5, 5, resolution=-0.05), ValueError, "resolution"),
        ("Grid resolution str", lambda: Grid.empty(5, 5, resolution="0.05"), TypeError, "resolution"),
        ("Grid origin of two", lambda: Grid.empty(5, 5, origin=(0.0, 0.0)), TypeError, "origin"),
        ("Grid origin str", lambda: Grid.empty(5, 5, origin="0,0,0"), TypeError, "origin"),
        ("Grid origin inf", lambda: Grid.empty(5, 5, origin=(0.0, math.inf, 0.0)), ValueError, "origin"),
        ("Grid.empty too many cells", lambda: Grid.empty(100_000, 100_000), ValueError, f"{MAX_CELLS:,}"),
        ("Grid too long a side", lambda: Grid(np.zeros((1, MAX_SIDE + 1), np.uint8)), ValueError, "a side"),
        ("Grid.empty bool size", lambda: Grid.empty(True, 3), TypeError, "width and height"),
        (
            "plan allow_unknown str",
            lambda: plan(grid, (0, 0), (4, 4), allow_unknown="no"),
            TypeError,
            "allow_unknown",
        ),
        (
            "Problem allow_unknown int",
            lambda: Problem(grid, (0, 0), (4, 4), allow_unknown=1),
            TypeError,
            "allow_unknown",
        ),
        ("DPlusPlus(True)", lambda: dpp.DPlusPlus(True), TypeError, "detective_range"),
        ("DPlusPlus(2.5)", lambda: dpp.DPlusPlus(2.5), TypeError, "detective_range"),
        ("DPlusPlus(0)", lambda: dpp.DPlusPlus(0), ValueError, "detective_range"),
        ("DPlusPlusM budget 1e15", lambda: dpp.DPlusPlusM(budget=10**15), ValueError, "budget"),
        ("DPlusPlusM budget x carry", lambda: dpp.DPlusPlusM(budget=2**20, carry=8), ValueError, "carry"),
        ("DPlusPlusM range True", lambda: dpp.DPlusPlusM(True), TypeError, "range"),
        ("DPlusPlusM memory str", lambda: dpp.DPlusPlusM(3, memory="off"), TypeError, "memory"),
        ("LSSLRTAStar lookahead", lambda: dpp.LSSLRTAStar(lookahead=False), TypeError, "lookahead"),
        ("WindowSensor(True)", lambda: dpp.WindowSensor(True), TypeError, "sensor range"),
        ("LineOfSightSensor(1.5)", lambda: dpp.LineOfSightSensor(1.5), TypeError, "sensor radius"),
        ("save_map(array)", lambda: dpp.save_map(np.zeros((3, 3)), "out.map"), TypeError, "Grid"),
        ("save_map(path 3)", lambda: dpp.save_map(grid, 3), TypeError, "path"),
        (
            "write_ros_map(array)",
            lambda: world_pkg.write_ros_map(np.zeros((3, 3)), "o.yaml"),
            TypeError,
            "Grid",
        ),
    ]


API_CASES = _api_cases()


@pytest.mark.parametrize(("call", "kind", "word"), [c[1:] for c in API_CASES], ids=[c[0] for c in API_CASES])
def test_the_api_refuses_bad_values_with_the_documented_type(tmp_path, monkeypatch, call, kind, word):
    monkeypatch.chdir(tmp_path)  # nothing may be written, wherever it would go
    _raises(kind, call, word)
    # every such error is also bad input for the command line: one line, exit 2
    with pytest.raises(InputError):
        call()
    assert list(tmp_path.iterdir()) == []


def test_the_readers_and_grids_share_one_size_rule(tmp_path):
    from dplusplus.world import grid as grid_module

    side = MAX_SIDE + 1
    path = tmp_path / "long.txt"
    path.write_text("." * side + "\n", encoding="utf-8")
    from_file = _raises(MapError, lambda: read_ascii_map(path), "a side")
    from_array = _raises(InputError, lambda: Grid(np.zeros((1, side), np.uint8)), "a side")
    assert grid_module.size_problem(side, 1) in from_file and grid_module.size_problem(side, 1) in from_array
    assert MAX_CELLS == grid_module.MAX_CELLS == 67_108_864
    assert Grid(np.zeros((1, MAX_SIDE), np.uint8)).width == MAX_SIDE  # the limit itself is a map


@pytest.mark.parametrize("body", ["[" * 5000 + "]" * 5000, "{a: " * 3000 + "1" + "}" * 3000])
def test_a_deeply_nested_map_yaml_is_one_line(tmp_path, body):
    path = tmp_path / "deep.yaml"
    path.write_text(f"image: {body}\n", encoding="utf-8")
    _raises(MapError, lambda: _within(lambda: read_ros_map(path)), "nested more than")


def test_a_map_yaml_nested_as_deep_as_allowed_is_read(tmp_path):
    from dplusplus.world.rosmap import MAX_YAML_DEPTH

    # the document's mapping is one level, the key's lists the others
    deepest = MAX_YAML_DEPTH - 1
    path = _ros_yaml(tmp_path, extra="[" * deepest + "]" * deepest)
    assert read_ros_map(path).width == 2
    path = _ros_yaml(tmp_path, extra="[" * (deepest + 1) + "]" * (deepest + 1))
    _raises(MapError, lambda: read_ros_map(path), "nested more than")
