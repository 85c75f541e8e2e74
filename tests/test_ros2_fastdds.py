"""The Fast DDS test peer (tests/ros2_peer, built by scripts/build-ros2-peer.sh) as the rest of
a ROS 2 system: its CDR bytes equal rosbags' for the same messages (each distro's type store),
two peers hand a transient-local map over loopback whichever joins first, and a Cyclone DDS
participant (what dplusplus's node runs on) and the peer understand each other both ways.

Every participant is confined to loopback (the peer by its own configuration, Cyclone by
CYCLONE_LOOPBACK) and each test runs on a domain id of its own."""

from __future__ import annotations

import contextlib
import importlib.util
import json
import math
import os
import random
import shutil
import subprocess
import sys
import threading
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image

from dplusplus.world.rosmap import image_to_occupancy, message_rows
from helpers import REPO, fresh_domain, needs_extra, wait_until

pytestmark = pytest.mark.ros2

BUILD = REPO / "scripts" / "build-ros2-peer.sh"
#: Waits on a condition; Fast DDS announces itself every 3 s, so discovery alone may take that.
WAIT_S = 20.0
STAMP = (1712345678, 123456789)


def _build(distro: str) -> Path:
    out = subprocess.run(
        ["bash", str(BUILD), "--distro", distro],
        capture_output=True,
        text=True,
        timeout=1800,
        check=False,
        env={**os.environ, "DPP_PYTHON": sys.executable},
    )
    if out.returncode == 3:  # a tool or package is missing: the one line says which
        pytest.skip(out.stderr.strip())
    assert out.returncode == 0, out.stderr
    return Path(out.stdout.strip().splitlines()[-1])


@pytest.fixture(scope="session")
def peer() -> Path:
    """The peer built on the jazzy type store (the default)."""
    return _build("jazzy")


@pytest.fixture(scope="session")
def peers(peer: Path) -> dict[str, Path]:
    """The peer built on each distro's type store."""
    return {"jazzy": peer, "humble": _build("humble")}


@pytest.fixture
def domain() -> int:
    """A domain id of the test's own (0..200: every port stays below 65536)."""
    return fresh_domain()


class Running:
    """A peer process whose stdout JSON lines and stderr lines are collected as they come."""

    def __init__(self, argv: list[str]) -> None:
        self.proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.lines: list[dict[str, Any]] = []
        self.errors: list[str] = []
        self._threads = [
            threading.Thread(target=self._read, args=(self.proc.stdout, True), daemon=True),
            threading.Thread(target=self._read, args=(self.proc.stderr, False), daemon=True),
        ]
        for t in self._threads:
            t.start()

    def _read(self, stream: Any, is_json: bool) -> None:
        for line in stream:
            if is_json:
                self.lines.append(json.loads(line))
            else:
                self.errors.append(line.rstrip("\n"))

    def messages(self, topic: str) -> list[dict[str, Any]]:
        return [m for m in self.lines if m.get("topic") == topic]

    def finish(self, timeout: float = WAIT_S) -> dict[str, Any]:
        """Wait for the exit; the summary line (asserted to be the last)."""
        self.proc.wait(timeout=timeout)
        for t in self._threads:
            t.join(timeout=timeout)
        assert self.lines, self.errors
        assert self.lines[-1].get("summary") is True, self.lines
        return self.lines[-1]

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait(timeout=WAIT_S)


@pytest.fixture
def running():
    """Start peers with ``running(argv)``; each is killed (if still running) after the test."""
    started: list[Running] = []

    def start(argv: list[str]) -> Running:
        started.append(Running(argv))
        return started[-1]

    yield start
    for r in started:
        r.stop()


# -- the map -----------------------------------------------------------------------------
def write_pgm(path: Path, width: int, height: int, seed: int) -> np.ndarray:
    """A map_server-style PGM with free, occupied, unknown and in-between grays; its pixels."""
    rng = np.random.default_rng(seed)
    pixels = rng.choice(np.array([0, 254, 205, 100, 180, 230], dtype=np.uint8), size=(height, width))
    Image.fromarray(pixels, mode="L").save(path)
    return pixels


def expected_occupancy(pgm: Path) -> np.ndarray:
    """The message's data as nav2 reads the PGM (dplusplus's reader; thresholds 0.65 / 0.196)."""
    with Image.open(pgm) as img:
        occ = image_to_occupancy(img, occupied_thresh=0.65, free_thresh=0.196)
    return message_rows(occ).reshape(-1).astype(np.int8)


# -- rosbags' messages for the same values ---------------------------------------------------
def _quat(t: Any, yaw: float) -> Any:
    return t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))


def _pose(t: Any, x: float, y: float, yaw: float) -> Any:
    point = t["geometry_msgs/msg/Point"](x=x, y=y, z=0.0)
    return t["geometry_msgs/msg/Pose"](position=point, orientation=_quat(t, yaw))


def _header(t: Any, frame: str) -> Any:
    stamp = t["builtin_interfaces/msg/Time"](sec=STAMP[0], nanosec=STAMP[1])
    return t["std_msgs/msg/Header"](stamp=stamp, frame_id=frame)


def _stamp_arg() -> str:
    return f"{STAMP[0]}.{STAMP[1]:09d}"


def _dump(peer: Path, what: str, *argv: str) -> bytes:
    out = subprocess.run(
        [str(peer), "--dump", what, "--stamp", _stamp_arg(), *argv],
        capture_output=True,
        text=True,
        timeout=60,
        check=True,
    )
    return bytes.fromhex(json.loads(out.stdout)["cdr"])


@pytest.mark.parametrize("distro", ["jazzy", "humble"])
def test_peer_cdr_equals_rosbags(peers: dict[str, Path], distro: str, tmp_path: Path) -> None:
    """The bytes the peer's writers put on the wire (encapsulation header included) are
    rosbags' serialize_cdr of the same OccupancyGrid, PoseStamped, Path, Twist,
    PoseWithCovarianceStamped, TFMessage and TwistStamped."""
    needs_extra("record", "rosbags")
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores(f"ros2_{distro}"))
    t = store.types
    peer = peers[distro]
    rng = random.Random(distro)

    pgm = tmp_path / "map.pgm"
    write_pgm(pgm, 37, 23, seed=7)
    res, ox, oy, oyaw = 0.05, -1.25, 3.5, 0.3
    stamp = _header(t, "map").stamp
    info = t["nav_msgs/msg/MapMetaData"](
        map_load_time=stamp, resolution=res, width=37, height=23, origin=_pose(t, ox, oy, oyaw)
    )
    grid = t["nav_msgs/msg/OccupancyGrid"](header=_header(t, "map"), info=info, data=expected_occupancy(pgm))
    map_argv = ["--map", str(pgm), "--resolution", str(res), "--origin", f"{ox},{oy},{oyaw}"]
    assert _dump(peer, "map", *map_argv) == store.serialize_cdr(grid, "nav_msgs/msg/OccupancyGrid")

    gx, gy, gyaw = rng.uniform(-50, 50), rng.uniform(-50, 50), rng.uniform(-math.pi, math.pi)
    goal = t["geometry_msgs/msg/PoseStamped"](header=_header(t, "odom"), pose=_pose(t, gx, gy, gyaw))
    cdr = _dump(peer, "goal", "--goal", f"{gx!r},{gy!r},{gyaw!r}", "--frame", "odom")
    assert cdr == store.serialize_cdr(goal, "geometry_msgs/msg/PoseStamped")

    points = [(rng.uniform(-9, 9), rng.uniform(-9, 9), rng.uniform(-3, 3)) for _ in range(5)]
    poses = [t["geometry_msgs/msg/PoseStamped"](header=_header(t, "map"), pose=_pose(t, *p)) for p in points]
    path = t["nav_msgs/msg/Path"](header=_header(t, "map"), poses=poses)
    spec = ";".join(",".join(repr(v) for v in p) for p in points)
    assert _dump(peer, "path", "--path", spec) == store.serialize_cdr(path, "nav_msgs/msg/Path")

    vx, wz = rng.uniform(-1, 1), rng.uniform(-2, 2)
    vec = t["geometry_msgs/msg/Vector3"]
    twist = t["geometry_msgs/msg/Twist"](linear=vec(x=vx, y=0.0, z=0.0), angular=vec(x=0.0, y=0.0, z=wz))
    assert _dump(peer, "twist", "--twist", f"{vx!r},{wz!r}") == store.serialize_cdr(
        twist, "geometry_msgs/msg/Twist"
    )
    px, py, pyaw = rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(-3, 3)
    covariance = np.zeros(36)
    covariance[[0, 7, 35]] = 0.25, 0.25, (math.pi / 12) ** 2  # RViz's "2D Pose Estimate"
    with_cov = t["geometry_msgs/msg/PoseWithCovariance"](pose=_pose(t, px, py, pyaw), covariance=covariance)
    estimate = t["geometry_msgs/msg/PoseWithCovarianceStamped"](header=_header(t, "map"), pose=with_cov)
    cdr = _dump(peer, "initialpose", "--initialpose", f"{px!r},{py!r},{pyaw!r}")
    assert cdr == store.serialize_cdr(estimate, "geometry_msgs/msg/PoseWithCovarianceStamped")

    def transform(parent: str, child: str, x: float, y: float, yaw: float) -> Any:
        moved = t["geometry_msgs/msg/Transform"](translation=vec(x=x, y=y, z=0.0), rotation=_quat(t, yaw))
        return t["geometry_msgs/msg/TransformStamped"](
            header=_header(t, parent), child_frame_id=child, transform=moved
        )

    tf = t["tf2_msgs/msg/TFMessage"](
        transforms=[transform("map", "odom", 0.0, 0.0, 0.0), transform("odom", "base_link", px, py, pyaw)]
    )
    cdr = _dump(peer, "tf", "--tf", f"{px!r},{py!r},{pyaw!r}")
    assert cdr == store.serialize_cdr(tf, "tf2_msgs/msg/TFMessage")

    stamped = t["geometry_msgs/msg/TwistStamped"](header=_header(t, "base_link"), twist=twist)
    assert _dump(peer, "twist", "--twist", f"{vx!r},{wz!r}", "--twist-stamped") == store.serialize_cdr(
        stamped, "geometry_msgs/msg/TwistStamped"
    )


def test_ros2_idl_names_types_as_ros2_does(tmp_path: Path) -> None:
    """scripts/ros2_idl.py: rosidl's module and type names, dependencies before use, rosidl's
    base types, an IDL keyword escaped; an unknown distro or message: one line, exit 2."""
    needs_extra("record", "rosbags")
    script = REPO / "scripts" / "ros2_idl.py"
    out = tmp_path / "m.idl"
    run = [sys.executable, str(script), "--distro", "humble", str(out)]
    subprocess.run([*run, "nav_msgs/msg/OccupancyGrid"], check=True, timeout=120)
    text = out.read_text()
    assert "module nav_msgs { module msg { module dds_ {\nstruct OccupancyGrid_ {" in text
    assert "  sequence<octet> data;" in text  # int8[] as rosidl_generator_dds_idl maps it
    assert "  std_msgs::msg::dds_::Header_ header;" in text
    order = [text.index(f"struct {name}_ {{") for name in ("Time", "Header", "MapMetaData", "OccupancyGrid")]
    assert order == sorted(order)
    # No field of these stores is an IDL keyword; one would be written with IDL's escape.
    spec = importlib.util.spec_from_file_location("ros2_idl", script)
    assert spec is not None
    assert spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    from rosbags.typesys.store import Nodetype

    assert module._member("map", (Nodetype.BASE, ("int32", 0))) == "long _map;"
    assert module._member("maps", (Nodetype.BASE, ("int32", 0))) == "long maps;"
    for argv in (
        [sys.executable, str(script), "--distro", "nodistro", str(out)],
        [*run, "no_msgs/msg/Nothing"],
    ):
        bad = subprocess.run(argv, capture_output=True, text=True, timeout=120, check=False)
        assert bad.returncode == 2
        assert bad.stderr.count("\n") == 1, bad.stderr


def test_peer_rejects_bad_input_in_one_line(peer: Path) -> None:
    """A bad option value: one line on stderr, exit 2, no DDS traffic started."""
    for argv in (
        ["--domain", "7", "--goal", "1"],
        ["--domain", "300"],
        ["--domain", "1", "--map", "/nonexistent.pgm"],
        ["--domain", "1", "-r", "/map"],
        ["--domain", "1", "--expect", "/no_default_type"],
    ):
        out = subprocess.run([str(peer), *argv], capture_output=True, text=True, timeout=60, check=False)
        assert out.returncode == 2, (argv, out)
        assert len(out.stderr.strip().splitlines()) == 1, out.stderr
        assert out.stdout == ""


def test_build_is_idempotent_and_names_a_missing_tool(peer: Path, tmp_path: Path) -> None:
    """A second build changes nothing; without fastddsgen the script says so in one line, exit 3."""
    before = peer.stat().st_mtime_ns
    again = _build("jazzy")
    assert again == peer
    assert peer.stat().st_mtime_ns == before
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    for tool in ("bash", "dirname", "cmake", "c++"):
        found = shutil.which(tool)
        assert found is not None, tool
        (bin_dir / tool).symlink_to(found)
    out = subprocess.run(
        ["bash", str(BUILD)],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
        env={"PATH": str(bin_dir), "DPP_PYTHON": sys.executable},
    )
    assert out.returncode == 3, out
    assert out.stderr.count("\n") == 1
    assert "fastddsgen" in out.stderr


def _sockets(pid: int) -> list[tuple[str, str, int]]:
    """The process's internet sockets: (protocol, local address in /proc's hex, local port)."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        with contextlib.suppress(OSError):  # a descriptor closed meanwhile
            target = os.readlink(fd)
            if target.startswith("socket:["):
                inodes.add(target[8:-1])
    found = []
    for proto in ("udp", "udp6", "tcp", "tcp6"):
        for line in Path(f"/proc/net/{proto}").read_text().splitlines()[1:]:
            fields = line.split()
            if fields[9] in inodes:
                address, port = fields[1].split(":")
                found.append((proto, address, int(port, 16)))
    return found


@pytest.mark.skipif(not Path("/proc/net/udp").exists(), reason="reads Linux's /proc/net")
def test_peer_sockets_are_loopback_only(peer: Path, running, domain: int) -> None:
    """Every socket the peer opens is UDP bound to 127.0.0.1 (so it can neither receive from
    nor send to another interface), one of them at the well-known discovery port."""
    proc = running(
        [str(peer), "--domain", str(domain), "--goal", "1,2", "--expect", "/plan", "--timeout", "60"]
    )
    discovery = {7400 + 250 * domain + 10 + 2 * k for k in range(32)}
    wait_until(
        lambda: any(p in discovery for _, _, p in _sockets(proc.proc.pid)), WAIT_S, "the discovery socket"
    )
    sockets = _sockets(proc.proc.pid)
    assert sockets
    assert {(proto, address) for proto, address, _ in sockets} == {("udp", "0100007F")}, sockets


@pytest.mark.parametrize("late", [True, False], ids=["map-late", "map-early"])
def test_two_peers_hand_over_the_map(peer: Path, running, domain: int, tmp_path: Path, late: bool) -> None:
    """One peer publishes /map (transient local), another subscribes; the map arrives whole
    whether its writer joins after the reader or before it."""
    pgm = tmp_path / "map.pgm"
    write_pgm(pgm, 300, 200, seed=domain)
    data = expected_occupancy(pgm)
    pub_argv = [str(peer), "--domain", str(domain), "--map", str(pgm), "--resolution", "0.1"]
    pub_argv += [
        "--origin",
        "2,-3",
        "--frame",
        "world",
        "--stamp",
        _stamp_arg(),
        "--timeout",
        "60",
        "--verbose",
    ]
    sub_argv = [str(peer), "--domain", str(domain), "--expect", "/map", "--timeout", str(WAIT_S)]
    if late:
        sub = running(sub_argv)
        pub = running([*pub_argv, "--map-late-ms", "1500"])
    else:
        pub = running(pub_argv)
        wait_until(
            lambda: any(e.startswith("dpp_ros2_peer: published /map") for e in pub.errors),
            WAIT_S,
            "the map published",
        )
        sub = running(sub_argv)
    summary = sub.finish()
    assert summary["ok"] is True, (summary, sub.errors)
    (got,) = sub.messages("/map")
    assert (got["width"], got["height"], got["cells"]) == (300, 200, data.size)
    assert got["resolution"] == pytest.approx(0.1, rel=1e-7)  # a float32 field
    assert got["origin"] == [2.0, -3.0, 0.0]
    assert (got["frame_id"], got["stamp_sec"], got["stamp_nanosec"]) == ("world", *STAMP)
    assert got["crc32"] == zlib.crc32(data.tobytes())
    assert (got["free"], got["occupied"], got["unknown"]) == (
        int((data == 0).sum()),
        int((data == 100).sum()),
        int((data == -1).sum()),
    )
    pub.stop()


def test_peer_publishes_what_a_ros2_system_sends(peer: Path, running, domain: int) -> None:
    """Goal, pose estimate, /tf (map -> odom -> base_link), /cmd_vel and /plan from one peer
    reach another with their frames, stamps and values."""
    values = ["--goal", "4.5,-2,1.25", "--initialpose", "1,2,-0.5", "--tf", "0.75,0.5,3"]
    values += ["--twist", "0.3,-0.4", "--path", "0,0;1,0.5;2,1,0.7", "--frame", "world"]
    running([str(peer), "--domain", str(domain), *values, "--stamp", _stamp_arg(), "--timeout", "60"])
    topics = "/goal_pose,/initialpose,/tf,/cmd_vel,/plan"
    sub = running(
        [str(peer), "--domain", str(domain), "--expect", topics, "--count", "1", "--timeout", str(WAIT_S)]
    )
    summary = sub.finish()
    assert summary["ok"] is True, (summary, sub.errors)
    (goal, *_) = sub.messages("/goal_pose")
    assert (goal["frame_id"], goal["stamp_sec"], goal["stamp_nanosec"]) == ("world", *STAMP)
    assert goal["pose"] == pytest.approx([4.5, -2.0, 1.25])
    assert sub.messages("/initialpose")[0]["pose"] == pytest.approx([1.0, 2.0, -0.5])
    tf = sub.messages("/tf")[0]["transforms"]
    assert [(x["parent"], x["child"]) for x in tf] == [("world", "odom"), ("odom", "base_link")]
    assert tf[0]["xyyaw"] == [0.0, 0.0, 0.0]
    assert tf[1]["xyyaw"] == pytest.approx([0.75, 0.5, 3.0])
    cmd = sub.messages("/cmd_vel")[0]
    assert (cmd["linear"], cmd["angular"]) == ([0.3, 0.0, 0.0], [0.0, 0.0, -0.4])
    plan = sub.messages("/plan")[0]
    assert (plan["poses"], plan["frame_id"], plan["pose_frame_id"]) == (3, "world", "world")
    assert plan["first"] == [0.0, 0.0, 0.0]
    assert plan["last"] == pytest.approx([2.0, 1.0, 0.7])
    # Published once per matched subscriber (no --repeat-ms): exactly one each; /tf and
    # /cmd_vel are streams at --rate.
    received = summary["received"]
    assert (received["/goal_pose"], received["/initialpose"], received["/plan"]) == (1, 1, 1)
    assert min(received["/tf"], received["/cmd_vel"]) >= 1


def test_peer_remaps_what_it_publishes(peer: Path, running, domain: int) -> None:
    """``-r /goal_pose:=/robot1/goal_pose`` sends the goal on DDS topic rt/robot1/goal_pose."""
    argv = [str(peer), "--domain", str(domain), "--goal", "3,4", "-r", "/goal_pose:=/robot1/goal_pose"]
    running([*argv, "--timeout", "60"])
    sub = running(
        [str(peer), "--domain", str(domain), "--expect", "/robot1/goal_pose", "--timeout", str(WAIT_S)]
    )
    summary = sub.finish()
    assert summary["ok"] is True, (summary, sub.errors)
    assert sub.messages("/robot1/goal_pose")[0]["pose"] == [3.0, 4.0, 0.0]


# -- Cyclone DDS -------------------------------------------------------------------------
#: Cyclone confined to loopback: 127.0.0.1 only, no multicast, unicast discovery to
#: 127.0.0.1 at the ports of participant indices 0..31 (the peer's own range).
CYCLONE_LOOPBACK = """<CycloneDDS><Domain id="any">
  <General><Interfaces><NetworkInterface address="127.0.0.1"/></Interfaces>
    <AllowMulticast>false</AllowMulticast></General>
  <Discovery><ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>31</MaxAutoParticipantIndex>
    <Peers><Peer address="127.0.0.1"/></Peers></Discovery>
</Domain></CycloneDDS>"""


def cyclone_types() -> dict[str, Any]:
    """Minimal Cyclone IDL types for /map and /plan, named as ROS 2 names them."""
    import types as pytypes

    from cyclonedds.idl import IdlStruct
    from cyclonedds.idl.types import float32, float64, int8, int32, sequence, uint32

    made: dict[str, Any] = {}

    def struct(name: str, **fields: Any) -> None:
        # Built with real type objects: this module's annotations are strings (PEP 563),
        # which Cyclone would look up at module level.
        def body(ns: dict[str, Any]) -> None:
            ns["__annotations__"] = fields

        package = {"Time": "builtin_interfaces", "Header": "std_msgs"}.get(name, "geometry_msgs")
        package = "nav_msgs" if name in ("Path", "MapMetaData", "OccupancyGrid") else package
        cls = pytypes.new_class(name, (IdlStruct,), {"typename": f"{package}::msg::dds_::{name}_"}, body)
        made[name] = dataclass(cls)

    f64 = float64
    struct("Time", sec=int32, nanosec=uint32)
    struct("Header", stamp=made["Time"], frame_id=str)
    struct("Point", x=f64, y=f64, z=f64)
    struct("Quaternion", x=f64, y=f64, z=f64, w=f64)
    struct("Pose", position=made["Point"], orientation=made["Quaternion"])
    struct("PoseStamped", header=made["Header"], pose=made["Pose"])
    struct("Path", header=made["Header"], poses=sequence[made["PoseStamped"]])
    struct(
        "MapMetaData",
        map_load_time=made["Time"],
        resolution=float32,
        width=uint32,
        height=uint32,
        origin=made["Pose"],
    )
    struct("OccupancyGrid", header=made["Header"], info=made["MapMetaData"], data=sequence[int8])
    return made


@pytest.fixture
def cyclone(domain: int):
    """A Cyclone participant on the test's domain, loopback only; its QoS helper and types."""
    needs_extra("ros2", "cyclonedds")
    from cyclonedds.domain import Domain, DomainParticipant

    dom = Domain(domain, CYCLONE_LOOPBACK)
    participant = DomainParticipant(domain)
    yield participant, cyclone_types()
    del participant, dom


def _qos(map_topic: bool) -> Any:
    from cyclonedds.core import Policy, Qos
    from cyclonedds.util import duration

    # ROS 2's profiles, in XCDR1 (the encoding ROS 2's middlewares speak).
    return Qos(
        Policy.Reliability.Reliable(duration(seconds=1)),
        Policy.Durability.TransientLocal if map_topic else Policy.Durability.Volatile,
        Policy.History.KeepLast(1 if map_topic else 10),
        Policy.DataRepresentation(use_cdrv0_representation=True),
    )


def test_cyclone_takes_the_peers_map(peer: Path, cyclone, running, domain: int, tmp_path: Path) -> None:
    """A Cyclone reader joining after the peer published /map still gets it (transient local),
    with every cell, the metadata and the stamp the peer sent."""
    from cyclonedds.sub import DataReader
    from cyclonedds.topic import Topic

    participant, types = cyclone
    pgm = tmp_path / "map.pgm"
    write_pgm(pgm, 120, 80, seed=domain)
    data = expected_occupancy(pgm)
    argv = [
        str(peer),
        "--domain",
        str(domain),
        "--map",
        str(pgm),
        "--resolution",
        "0.25",
        "--origin",
        "1,2,0.5",
    ]
    pub = running([*argv, "--stamp", _stamp_arg(), "--timeout", "60", "--verbose"])
    wait_until(
        lambda: any(e.startswith("dpp_ros2_peer: published /map") for e in pub.errors),
        WAIT_S,
        "the map published",
    )
    reader = DataReader(
        participant, Topic(participant, "rt/map", types["OccupancyGrid"], qos=_qos(True)), qos=_qos(True)
    )
    got: list[Any] = []
    # take() also yields invalid samples (a writer's state change): only real maps count.
    wait_until(
        lambda: got.extend(s for s in reader.take(N=4) if isinstance(s, types["OccupancyGrid"])) or got,
        WAIT_S,
        "the peer's /map at Cyclone",
    )
    grid = got[0]
    assert (grid.header.frame_id, grid.header.stamp.sec, grid.header.stamp.nanosec) == ("map", *STAMP)
    assert (grid.info.width, grid.info.height) == (120, 80)
    assert grid.info.resolution == pytest.approx(0.25)
    assert (grid.info.origin.position.x, grid.info.origin.position.y) == (1.0, 2.0)
    assert grid.info.origin.orientation.z == pytest.approx(math.sin(0.25))
    assert np.array_equal(np.array(grid.data, dtype=np.int8), data)
    pub.stop()


def test_peer_takes_a_cyclone_plan(peer: Path, cyclone, running, domain: int) -> None:
    """A Path that Cyclone publishes on /plan reaches the peer with its frame, stamp, size and
    first and last pose."""
    from cyclonedds.pub import DataWriter
    from cyclonedds.topic import Topic

    participant, t = cyclone
    sub = running([str(peer), "--domain", str(domain), "--expect", "/plan", "--timeout", str(WAIT_S)])
    writer = DataWriter(
        participant, Topic(participant, "rt/plan", t["Path"], qos=_qos(False)), qos=_qos(False)
    )
    points = [(0.5 * i, -0.25 * i, 0.1 * i) for i in range(7)]
    header = t["Header"](stamp=t["Time"](sec=STAMP[0], nanosec=STAMP[1]), frame_id="map")

    def pose(x: float, y: float, yaw: float) -> Any:
        q = t["Quaternion"](x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))
        return t["PoseStamped"](
            header=header, pose=t["Pose"](position=t["Point"](x=x, y=y, z=0.0), orientation=q)
        )

    plan = t["Path"](header=header, poses=[pose(*p) for p in points])

    def sent_and_seen() -> bool:
        # A sample written at the instant of discovery can be missed: write until one arrives.
        writer.write(plan)
        return bool(sub.messages("/plan"))

    wait_until(sent_and_seen, WAIT_S, "the Cyclone /plan at the peer", interval=0.2)
    summary = sub.finish()
    assert summary["ok"] is True
    got = sub.messages("/plan")[0]
    assert (got["frame_id"], got["stamp_sec"], got["stamp_nanosec"], got["poses"]) == ("map", *STAMP, 7)
    assert got["first"] == pytest.approx(list(points[0]))
    assert got["last"] == pytest.approx(list(points[-1]))


def test_peer_takes_a_cyclone_map_late(peer: Path, cyclone, running, domain: int) -> None:
    """A map that Cyclone published before the peer joined (transient local, as a map server
    or a SLAM node publishes it) reaches the peer whole: the same CRC, size and metadata."""
    from cyclonedds.pub import DataWriter
    from cyclonedds.topic import Topic

    participant, t = cyclone
    writer = DataWriter(
        participant, Topic(participant, "rt/map", t["OccupancyGrid"], qos=_qos(True)), qos=_qos(True)
    )
    rng = np.random.default_rng(domain)
    data = rng.choice(np.array([-1, 0, 100, 37], dtype=np.int8), size=90 * 70)
    stamp = t["Time"](sec=STAMP[0], nanosec=STAMP[1])
    q = t["Quaternion"](x=0.0, y=0.0, z=math.sin(0.2), w=math.cos(0.2))
    origin = t["Pose"](position=t["Point"](x=-4.5, y=1.5, z=0.0), orientation=q)
    info = t["MapMetaData"](map_load_time=stamp, resolution=0.2, width=90, height=70, origin=origin)
    header = t["Header"](stamp=stamp, frame_id="map")
    writer.write(t["OccupancyGrid"](header=header, info=info, data=data.tolist()))
    sub = running([str(peer), "--domain", str(domain), "--expect", "/map", "--timeout", str(WAIT_S)])
    summary = sub.finish()
    assert summary["ok"] is True, (summary, sub.errors)
    (got,) = sub.messages("/map")
    assert (got["width"], got["height"], got["cells"], got["frame_id"]) == (90, 70, data.size, "map")
    assert (got["stamp_sec"], got["stamp_nanosec"]) == STAMP
    assert got["origin"] == pytest.approx([-4.5, 1.5, 0.4])
    assert got["resolution"] == pytest.approx(0.2, rel=1e-7)
    assert got["crc32"] == zlib.crc32(data.tobytes())
    assert (got["free"], got["occupied"], got["unknown"]) == (
        int((data == 0).sum()),
        int((data > 0).sum()),
        int((data < 0).sum()),
    )


def cyclone_types_from(distro: str) -> tuple[dict[str, Any], Any]:
    """Cyclone IDL types for every message of rosbags' type store, made from its definitions
    (``pkg/msg/Name`` -> a class named ``pkg::msg::dds_::Name_``), and a function making a
    message with every field zero or empty."""
    import types as pytypes

    from cyclonedds.idl import IdlStruct
    from cyclonedds.idl import types as idl
    from rosbags.typesys import Stores, get_typestore
    from rosbags.typesys.store import Nodetype

    fielddefs = get_typestore(Stores(f"ros2_{distro}")).fielddefs
    base = {
        "bool": bool,
        "byte": idl.uint8,
        "char": idl.uint8,
        "int8": idl.int8,
        "uint8": idl.uint8,
        "int16": idl.int16,
        "uint16": idl.uint16,
        "int32": idl.int32,
        "uint32": idl.uint32,
        "int64": idl.int64,
        "uint64": idl.uint64,
        "float32": idl.float32,
        "float64": idl.float64,
    }
    made: dict[str, Any] = {}

    def element(desc: Any) -> Any:
        kind, arg = desc
        if kind == Nodetype.NAME:
            return struct(arg)
        name, bound = arg
        if name == "string":
            return idl.bounded_str[bound] if bound else str
        return base[name]

    def field(desc: Any) -> Any:
        kind, arg = desc
        if kind == Nodetype.ARRAY:
            return idl.array[element(arg[0]), arg[1]]
        if kind == Nodetype.SEQUENCE:
            return idl.sequence[element(arg[0]), arg[1]] if arg[1] else idl.sequence[element(arg[0])]
        return element(desc)

    def struct(name: str) -> Any:
        if name not in made:
            fields = {fname: field(desc) for fname, desc in fielddefs[name][1]}
            *modules, short = name.split("/")

            def body(ns: dict[str, Any]) -> None:
                ns["__annotations__"] = fields

            kwds = {"typename": "::".join([*modules, "dds_", short + "_"])}
            made[name] = dataclass(pytypes.new_class(short, (IdlStruct,), kwds, body))
        return made[name]

    def zero(name: str, **values: Any) -> Any:
        out: dict[str, Any] = {}
        for fname, (kind, arg) in fielddefs[name][1]:
            if kind == Nodetype.NAME:
                out[fname] = zero(arg)
            elif kind == Nodetype.SEQUENCE:
                out[fname] = []
            elif kind == Nodetype.ARRAY:
                inner = arg[0]
                out[fname] = [zero(inner[1]) if inner[0] == Nodetype.NAME else 0 for _ in range(arg[1])]
            else:
                out[fname] = "" if arg[0] == "string" else (False if arg[0] == "bool" else 0)
        out.update(values)
        return struct(name)(**out)

    return {name: struct(name) for name in fielddefs}, zero


def test_peer_reads_markers_odometry_scans_and_clock(peer: Path, cyclone, running, domain: int) -> None:
    """What a node and a robot publish (MarkerArray, Odometry, LaserScan, Clock), in Cyclone
    types made from rosbags' jazzy definitions, reaches the peer with its values."""
    from cyclonedds.pub import DataWriter
    from cyclonedds.topic import Topic

    participant, _ = cyclone
    types, zero = cyclone_types_from("jazzy")
    stamp = zero("builtin_interfaces/msg/Time", sec=STAMP[0], nanosec=STAMP[1])
    header = zero("std_msgs/msg/Header", stamp=stamp, frame_id="map")
    points = [zero("geometry_msgs/msg/Point", x=float(i)) for i in range(5)]
    markers = zero(
        "visualization_msgs/msg/MarkerArray",
        markers=[
            zero("visualization_msgs/msg/Marker", header=header, ns="range", id=0, points=points[:2]),
            zero("visualization_msgs/msg/Marker", header=header, ns="old", id=1),
            zero("visualization_msgs/msg/Marker", header=header, ns="range", id=2, points=points),
        ],
    )
    yaw = 0.8
    q = zero("geometry_msgs/msg/Quaternion", z=math.sin(yaw / 2), w=math.cos(yaw / 2))
    pose = zero(
        "geometry_msgs/msg/Pose", position=zero("geometry_msgs/msg/Point", x=1.5, y=-2.0), orientation=q
    )
    odom_header = zero("std_msgs/msg/Header", stamp=stamp, frame_id="odom")
    twist = zero("geometry_msgs/msg/Twist", linear=zero("geometry_msgs/msg/Vector3", x=0.25))
    odom = zero(
        "nav_msgs/msg/Odometry",
        header=odom_header,
        child_frame_id="base_link",
        pose=zero("geometry_msgs/msg/PoseWithCovariance", pose=pose),
        twist=zero("geometry_msgs/msg/TwistWithCovariance", twist=twist),
    )
    scan = zero(
        "sensor_msgs/msg/LaserScan",
        header=zero("std_msgs/msg/Header", stamp=stamp, frame_id="base_scan"),
        angle_min=-1.5,
        angle_max=1.5,
        angle_increment=0.5,
        range_min=0.1,
        range_max=8.0,
        ranges=[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0],
    )
    clock = zero("rosgraph_msgs/msg/Clock", clock=stamp)
    sent = {
        "/dpp/markers": (markers, "visualization_msgs/msg/MarkerArray"),
        "/odom": (odom, "nav_msgs/msg/Odometry"),
        "/scan": (scan, "sensor_msgs/msg/LaserScan"),
        "/clock": (clock, "rosgraph_msgs/msg/Clock"),
    }
    sub = running([str(peer), "--domain", str(domain), "--expect", ",".join(sent), "--timeout", str(WAIT_S)])
    writers = {
        topic: DataWriter(
            participant, Topic(participant, "rt" + topic, types[name], qos=_qos(False)), qos=_qos(False)
        )
        for topic, (_, name) in sent.items()
    }

    def sent_and_seen() -> bool:
        # A sample written at the instant of discovery can be missed: write until each arrives.
        for topic, (message, _) in sent.items():
            if not sub.messages(topic):
                writers[topic].write(message)
        return all(sub.messages(topic) for topic in sent)

    wait_until(sent_and_seen, WAIT_S, "the Cyclone messages at the peer", interval=0.2)
    assert sub.finish()["ok"] is True
    got = sub.messages("/dpp/markers")[0]
    assert (got["markers"], got["ns"], got["points"], got["frame_id"]) == (3, ["old", "range"], 7, "map")
    assert (got["stamp_sec"], got["stamp_nanosec"]) == STAMP
    got = sub.messages("/odom")[0]
    assert (got["frame_id"], got["child_frame_id"]) == ("odom", "base_link")
    assert got["pose"] == pytest.approx([1.5, -2.0, yaw])
    assert got["linear"] == [0.25, 0.0, 0.0]
    got = sub.messages("/scan")[0]
    assert (got["frame_id"], got["ranges"], got["range_max"], got["angle_min"]) == ("base_scan", 7, 8.0, -1.5)
    got = sub.messages("/clock")[0]
    assert (got["stamp_sec"], got["stamp_nanosec"]) == STAMP
