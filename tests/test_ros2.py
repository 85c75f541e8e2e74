"""``dpp ros2`` and ``robot-sim --ros2``: ROS 2 over DDS, Python peer to Python peer on loopback.

Every participant is confined to 127.0.0.1 (``loopback=True``) on a random
``ROS_DOMAIN_ID`` of its own test; waits are on conditions, 10 s or more.
"""

from __future__ import annotations

import random
import socket
import struct
import subprocess
import sys
import threading
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("cyclonedds", reason="needs the ros2 extra (cyclonedds is not installed)")
pytest.importorskip("rosbags", reason="needs the ros2 extra (rosbags is not installed)")

from dplusplus.ros import convert, dds
from dplusplus.ros.node import NodeOptions, PlanNode
from dplusplus.ros.participant import Participant, wait_for
from dplusplus.world.grid import BLOCKED, FREE, UNKNOWN, Grid
from dplusplus.world.io import data_path, load_map
from helpers import fresh_domain, robot_sim_argv, spawn_dpp, subprocess_env

WAIT_S = 15.0
MAZE = str(data_path("fig20_maze.txt"))

#: Every message type the node and the robot use.
USED = (
    "nav_msgs/msg/OccupancyGrid",
    "nav_msgs/msg/Path",
    "nav_msgs/msg/Odometry",
    "geometry_msgs/msg/PoseStamped",
    "geometry_msgs/msg/PoseWithCovarianceStamped",
    "geometry_msgs/msg/Twist",
    "geometry_msgs/msg/TwistStamped",
    "tf2_msgs/msg/TFMessage",
    "sensor_msgs/msg/LaserScan",
    "visualization_msgs/msg/MarkerArray",
    "rosgraph_msgs/msg/Clock",
    "rmw_dds_common/msg/ParticipantEntitiesInfo",
)

_INT_RANGES = {
    "int8": (-128, 127),
    "uint8": (0, 255),
    "byte": (0, 255),
    "char": (0, 255),
    "int16": (-(2**15), 2**15 - 1),
    "uint16": (0, 2**16 - 1),
    "int32": (-(2**31), 2**31 - 1),
    "uint32": (0, 2**32 - 1),
    "int64": (-(2**63), 2**63 - 1),
    "uint64": (0, 2**64 - 1),
}
_DTYPES = {**{k: np.dtype(k if k not in ("byte", "char") else "uint8") for k in _INT_RANGES}}
_DTYPES.update(float32=np.dtype("float32"), float64=np.dtype("float64"), bool=np.dtype("bool"))


def random_message(typename: str, distro: str, rng: random.Random) -> object:
    """A message of ``typename`` with every field random (strings, sizes, values)."""
    from rosbags.interfaces import Nodetype

    store = dds.typestore(distro)

    def base(name: str, bound: int) -> object:
        if name == "string":
            return "".join(rng.choice("abc_/XYZ019 ") for _ in range(rng.randint(0, min(bound or 9, 9))))
        if name == "bool":
            return rng.random() < 0.5
        if name in _INT_RANGES:
            return rng.randint(*_INT_RANGES[name])
        value = rng.uniform(-1e3, 1e3)
        return float(np.float32(value)) if name == "float32" else value

    def value(desc: tuple) -> object:
        kind, rest = desc
        if kind == Nodetype.BASE:
            return base(*rest)
        if kind == Nodetype.NAME:
            return message(rest)
        sub, count = rest
        n = count if kind == Nodetype.ARRAY else rng.randint(0, count or 5)
        if sub[0] == Nodetype.BASE and sub[1][0] in _DTYPES:
            return np.array([base(sub[1][0], 0) for _ in range(n)], dtype=_DTYPES[sub[1][0]])
        return [value(sub) for _ in range(n)]

    def message(name: str) -> object:
        _, fields = store.fielddefs[name]
        return store.types[name](**{f: value(d) for f, d in fields})

    return message(typename)


@pytest.fixture
def domain(monkeypatch) -> int:
    """A random ROS domain for the test (also in ROS_DOMAIN_ID for its child processes)."""
    d = fresh_domain()
    monkeypatch.setenv("ROS_DOMAIN_ID", str(d))
    return d


@pytest.fixture
def peers(domain) -> Iterator[list[Participant]]:
    """The participants a test makes (closed after it)."""
    made: list[Participant] = []
    yield made
    for p in made:
        p.close()


def peer(peers: list[Participant], domain: int, name: str = "peer", **kw: object) -> Participant:
    p = Participant(name, domain=domain, loopback=True, **kw)  # type: ignore[arg-type]
    peers.append(p)
    return p


class Running:
    """A node spinning in a thread until the test ends."""

    def __init__(self, node: PlanNode) -> None:
        self.node, self.stop = node, threading.Event()
        self.thread = threading.Thread(target=node.run, args=(self.stop,), daemon=True)
        self.thread.start()

    def close(self) -> None:
        self.stop.set()
        self.thread.join(timeout=WAIT_S)


@pytest.fixture
def nodes() -> Iterator[list[Running]]:
    made: list[Running] = []
    yield made
    for r in made:
        r.close()


def start_node(nodes: list[Running], peers: list[Participant], domain: int, **options: object) -> PlanNode:
    remaps = options.pop("remaps", ())
    p = peer(peers, domain, "dpp_planner", remaps=remaps)
    node = PlanNode(p, NodeOptions(**options), warn=lambda line: None)  # type: ignore[arg-type]
    nodes.append(Running(node))
    return node


def wall_map() -> Grid:
    """A 60x50 map at 0.1 m, origin (-1, -2): a wall across row 20 from x 5 to 54."""
    state = np.zeros((50, 60), dtype=np.uint8)
    state[20, 5:55] = BLOCKED
    return convert.with_geometry(Grid(state), resolution=0.1, origin=(-1.0, -2.0, 0.0))


def initial_pose(grid: Grid, cell: tuple[int, int]) -> object:
    ps = convert.pose_stamped(grid, cell)
    return dds.make(
        "geometry_msgs/msg/PoseWithCovarianceStamped",
        header=ps.header,
        pose=dds.make("geometry_msgs/msg/PoseWithCovariance", pose=ps.pose),
    )


class World:
    """The rest of a ROS 2 system for the node: a map, a pose estimate, goals; the plans back."""

    def __init__(self, p: Participant, grid: Grid, prefix: str = "") -> None:
        self.grid = grid
        self.map = p.writer(f"{prefix}map", "nav_msgs/msg/OccupancyGrid", dds.LATCHED)
        self.initial = p.writer(f"{prefix}initialpose", "geometry_msgs/msg/PoseWithCovarianceStamped")
        self.goal = p.writer(f"{prefix}goal_pose", "geometry_msgs/msg/PoseStamped")
        self.plan = p.reader(f"{prefix}plan", "nav_msgs/msg/Path")
        assert wait_for(
            lambda: (
                self.map.matched() and self.initial.matched() and self.goal.matched() and self.plan.matched()
            ),
            WAIT_S,
        ), "the node was not discovered"
        self.plans: list[object] = []

    def send_map(self, grid: Grid | None = None) -> None:
        self.grid = grid or self.grid
        self.map.write(convert.occupancy_grid(self.grid))

    def next_plan(self, timeout: float = WAIT_S) -> object:
        got = wait_for(self.plan.take, timeout)
        assert got, f"no /plan within {timeout:g} s"
        return got[-1]


# -- types ------------------------------------------------------------------------------
@pytest.mark.parametrize("distro", dds.DISTROS)
@pytest.mark.parametrize("typename", USED)
def test_the_dds_bytes_are_rosbags_cdr_and_read_back(typename, distro):
    rng = random.Random(f"{typename}{distro}")
    for _ in range(3):
        msg = random_message(typename, distro, rng)
        wire = dds.serialize(msg, distro)
        assert wire == dds.rosbags_serialize(msg, distro)
        assert wire[:4] == b"\x00\x01\x00\x00"  # XCDR1 (CDR), little endian
        back = dds.from_dds(dds.dds_type(typename, distro).deserialize(wire), typename, distro)
        assert dds.rosbags_serialize(back, distro) == wire


def test_types_and_topics_have_ros_2_names(peers, domain):
    assert (
        dds.dds_type("nav_msgs/msg/OccupancyGrid").__idl_typename__ == "nav_msgs::msg::dds_::OccupancyGrid_"
    )
    p = peer(peers, domain, "namer", namespace="robot1", remaps=[("/robot1/map", "/shared/map")])
    w = p.writer("plan", "nav_msgs/msg/Path")
    assert w.entity.topic.name == "rt/robot1/plan"
    r = p.reader("map", "nav_msgs/msg/OccupancyGrid", dds.LATCHED)
    assert r.entity.topic.name == "rt/shared/map"


def test_a_big_map_serialises_through_numpy_and_equals_rosbags():
    msg = dds.make("nav_msgs/msg/OccupancyGrid")
    msg.info.width = msg.info.height = 1024
    msg.data = np.random.default_rng(1).integers(-1, 101, 1024 * 1024).astype(np.int8)
    wire = dds.serialize(msg)
    assert wire == dds.rosbags_serialize(msg)
    back = dds.from_dds(
        dds.dds_type("nav_msgs/msg/OccupancyGrid").deserialize(wire), "nav_msgs/msg/OccupancyGrid"
    )
    assert np.array_equal(back.data, msg.data)


@pytest.mark.parametrize(
    ("name", "ns", "remaps", "want"),
    [
        ("map", "/", [], "/map"),
        ("map", "robot1", [], "/robot1/map"),
        ("/tf", "robot1", [], "/tf"),
        ("map", "/", [("/map", "/robot1/map")], "/robot1/map"),
        ("map", "/r", [("map", "other")], "/r/other"),
        ("~/x", "/r", [], "/r/node/x"),
    ],
)
def test_names_resolve_as_ros_resolves_them(name, ns, remaps, want):
    assert dds.resolve(name, ns, remaps, "node") == want


@pytest.mark.parametrize("bad", ["map", "a:=", ":=b", "1a:=b", "a b:=c"])
def test_a_bad_remapping_is_refused(bad):
    from dplusplus.errors import InputError

    with pytest.raises(InputError):
        dds.parse_remap(bad)


# -- the node ---------------------------------------------------------------------------
def test_a_map_a_pose_estimate_and_a_goal_give_a_plan(peers, nodes, domain):
    node = start_node(nodes, peers, domain, planner="astar")
    world = World(peer(peers, domain), wall_map())
    world.send_map()
    world.initial.write(initial_pose(world.grid, (3, 45)))
    assert wait_for(lambda: node.maps and node.robot_pose(), WAIT_S)
    world.goal.write(convert.pose_stamped(world.grid, (50, 5)))
    plan = world.next_plan()
    cells = convert.cells_of_path(world.grid, plan)
    assert plan.header.frame_id == "map"
    assert cells[0] == (3, 45) and cells[-1] == (50, 5)
    assert all(world.grid.state[y, x] != BLOCKED for x, y in cells)
    steps = np.abs(np.diff(np.asarray(cells), axis=0))
    assert steps.max() == 1  # neighbours all the way
    assert plan.header.stamp.sec > 1_600_000_000  # the wall clock without use_sim_time


def test_d_plus_plus_plans_from_the_robot_towards_its_waypoint(peers, nodes, domain):
    node = start_node(nodes, peers, domain, planner="dpp", detective_range=5)
    world = World(peer(peers, domain), wall_map())
    markers = peers[-1].reader("dpp/markers", "visualization_msgs/msg/MarkerArray")
    world.send_map()
    world.initial.write(initial_pose(world.grid, (3, 45)))
    assert wait_for(lambda: node.maps and node.robot_pose(), WAIT_S)
    world.goal.write(convert.pose_stamped(world.grid, (50, 5)))
    cells = convert.cells_of_path(world.grid, world.next_plan())
    assert cells[0] == (3, 45) and len(cells) > 1
    assert max(abs(x - 3) for x, _ in cells) <= 5 and max(abs(y - 45) for _, y in cells) <= 5
    got = wait_for(markers.take, WAIT_S)
    assert got, "no /dpp/markers"
    by_ns = {m.ns: m for m in got[-1].markers}
    assert set(by_ns) == {"old", "select", "waypoint", "detective_range"}
    assert len(by_ns["detective_range"].points) == 5  # the window's outline, closed
    wp = by_ns["waypoint"].points
    assert len(wp) == 1 and convert.cell_of_pose(world.grid, wp[0]) == cells[-1]


@pytest.mark.parametrize(
    ("goal", "words"), [((30, 20), "in a wall"), ((80, 5), "off the map")], ids=["wall", "off-map"]
)
def test_a_goal_in_a_wall_or_off_the_map_warns_once_and_gives_no_plan(peers, nodes, domain, goal, words):
    node = start_node(nodes, peers, domain, planner="astar", rate=20.0)
    world = World(peer(peers, domain), wall_map())
    world.send_map()
    world.initial.write(initial_pose(world.grid, (3, 45)))
    assert wait_for(lambda: node.maps and node.robot_pose(), WAIT_S)
    x, y = convert.with_geometry(world.grid).cell_to_world(*goal)
    world.goal.write(
        dds.make(
            "geometry_msgs/msg/PoseStamped",
            header=convert.header(0),
            pose=dds.make("geometry_msgs/msg/Pose", position=dds.make("geometry_msgs/msg/Point", x=x, y=y)),
        )
    )
    assert wait_for(lambda: node.goals == 1 and node.warnings, WAIT_S), node.warnings
    assert len(node.warnings) == 1 and words in node.warnings[0], node.warnings
    cycles = node.cycles
    assert wait_for(lambda: node.cycles >= cycles + 5, WAIT_S)
    world.plan.take()
    plans = node.plans
    assert wait_for(lambda: node.cycles >= cycles + 10, WAIT_S)
    assert node.plans == plans and len(node.warnings) == 1  # no plan, no repeated warning
    world.goal.write(convert.pose_stamped(world.grid, (50, 5)))  # a good goal plans again
    assert convert.cells_of_path(world.grid, world.next_plan())[-1] == (50, 5)


def test_remapped_topics_carry_the_node(peers, nodes, domain):
    node = start_node(
        nodes, peers, domain, planner="astar", remaps=[("/map", "/robot1/map"), ("plan", "/robot1/plan")]
    )
    p = peer(peers, domain)
    grid = wall_map()
    m = p.writer("/robot1/map", "nav_msgs/msg/OccupancyGrid", dds.LATCHED)
    plain_map = p.writer("map", "nav_msgs/msg/OccupancyGrid", dds.LATCHED)
    plan = p.reader("/robot1/plan", "nav_msgs/msg/Path")
    goal = p.writer("goal_pose", "geometry_msgs/msg/PoseStamped")
    initial = p.writer("initialpose", "geometry_msgs/msg/PoseWithCovarianceStamped")
    assert m.entity.topic.name == "rt/robot1/map"
    assert wait_for(lambda: m.matched() and plan.matched() and goal.matched() and initial.matched(), WAIT_S)
    assert plain_map.matched() == 0  # the node reads /robot1/map only
    m.write(convert.occupancy_grid(grid))
    initial.write(initial_pose(grid, (3, 45)))
    assert wait_for(lambda: node.maps and node.robot_pose(), WAIT_S)
    goal.write(convert.pose_stamped(grid, (50, 5)))
    got = wait_for(plan.take, WAIT_S)
    assert got and convert.cells_of_path(grid, got[-1])[-1] == (50, 5)


def test_a_map_of_another_size_and_a_peer_that_returns(peers, nodes, domain):
    node = start_node(nodes, peers, domain, planner="astar")
    first = peer(peers, domain, "first")
    world = World(first, wall_map())
    world.send_map()
    world.initial.write(initial_pose(world.grid, (3, 45)))
    assert wait_for(lambda: node.maps and node.robot_pose(), WAIT_S)
    world.goal.write(convert.pose_stamped(world.grid, (50, 5)))
    world.next_plan()
    first.close()  # the peer leaves: the node keeps going
    assert wait_for(lambda: node.r_map.matched() == 0, WAIT_S)
    cycles = node.cycles
    assert wait_for(lambda: node.cycles > cycles + 2, WAIT_S)
    state = np.zeros((40, 90), dtype=np.uint8)
    state[:30, 45] = BLOCKED
    bigger = convert.with_geometry(Grid(state), resolution=0.05, origin=(0.0, 0.0, 0.0))
    again = World(peer(peers, domain, "again"), bigger)
    again.send_map()
    assert wait_for(lambda: node.grid is not None and node.grid.width == 90, WAIT_S)
    again.initial.write(initial_pose(bigger, (5, 35)))
    assert wait_for(lambda: node.robot_pose() and node._cell(*node.robot_pose()[:2]) == (5, 35), WAIT_S)
    again.goal.write(convert.pose_stamped(bigger, (80, 5)))
    plan = wait_for(
        lambda: next(
            (p for p in again.plan.take() if convert.cells_of_path(bigger, p)[-1:] == [(80, 5)]), None
        ),
        WAIT_S,
    )
    assert plan is not None
    cells = convert.cells_of_path(bigger, plan)
    assert cells[0] == (5, 35) and any(y >= 30 for x, y in cells if x == 45)  # under the wall's end


def test_ros_discovery_info_names_the_node(peers, nodes, domain):
    start_node(nodes, peers, domain)
    p = peer(peers, domain, "graph")
    topic = dds._cyclone("cyclonedds.topic").Topic(
        p.dp, "ros_discovery_info", dds.dds_type("rmw_dds_common/msg/ParticipantEntitiesInfo")
    )
    reader = dds._cyclone("cyclonedds.sub").DataReader(p.dp, topic, qos=dds.LATCHED.qos())

    def node_seen() -> bool:
        for s in reader.take(N=50):
            for n in getattr(s, "node_entities_info_seq", []):
                if n.node_name == "dpp_planner" and len(n.writer_gid_seq) >= 2:
                    return True
        return False

    assert wait_for(node_seen, WAIT_S)


# -- loopback only ----------------------------------------------------------------------
def _interfaces() -> list[str]:
    """The interfaces up, but loopback."""

    def up(name: str) -> bool:
        state = Path(f"/sys/class/net/{name}/operstate")
        return not state.exists() or state.read_text(encoding="ascii").strip() != "down"

    return [name for _, name in socket.if_nameindex() if name != "lo" and up(name)]


def test_a_loopback_participant_sends_nothing_off_loopback(peers, domain):
    """Every frame on the other interfaces is captured (a raw socket) while two participants
    discover each other and exchange a map: none is RTPS (UDP) to or from this domain's ports."""
    try:
        sockets = []
        for name in _interfaces():
            s = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.ntohs(0x0003))
            s.bind((name, 0))
            s.setblocking(False)
            sockets.append(s)
    except PermissionError:
        pytest.skip("capturing frames needs root (CAP_NET_RAW)")
    if not sockets:
        pytest.skip("no interface but loopback")
    low, high = 7400 + 250 * domain, 7400 + 250 * domain + 249  # RTPS ports of the domain
    ours = 0
    seen = 0

    def drain() -> None:
        nonlocal ours, seen
        for s in sockets:
            while True:
                try:
                    frame = s.recv(65535)
                except BlockingIOError:
                    break
                seen += 1
                if len(frame) < 42 or frame[12:14] != b"\x08\x00" or frame[23] != 17:
                    continue
                ihl = (frame[14] & 0x0F) * 4
                sport, dport = struct.unpack("!HH", frame[14 + ihl : 18 + ihl])
                # RTPS by its magic, not by port alone: another program's ephemeral port
                # (a DNS lookup's) may fall in the domain's range
                rtps = frame[22 + ihl : 26 + ihl] == b"RTPS"
                ours += rtps and (low <= sport <= high or low <= dport <= high)

    a = peer(peers, domain, "a")
    b = peer(peers, domain, "b")
    w = a.writer("map", "nav_msgs/msg/OccupancyGrid", dds.LATCHED)
    r = b.reader("map", "nav_msgs/msg/OccupancyGrid", dds.LATCHED)
    assert wait_for(lambda: w.matched() and r.matched(), WAIT_S, every=drain)
    w.write(convert.occupancy_grid(wall_map()))
    assert wait_for(r.take, WAIT_S, every=drain)
    drain()
    for s in sockets:
        s.close()
    assert ours == 0, f"{ours} of {seen} frames off loopback were this domain's DDS traffic"


# -- end to end -------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("ros2_map", ["built", "true"])
def test_robot_sim_ros2_driven_by_dpp_ros2_reaches_the_goal_on_the_maze(peers, domain, procs, ros2_map):
    grid = convert.with_geometry(load_map(MAZE))
    procs.append(spawn_dpp(*robot_sim_argv("--ros2", "--ros2-map", ros2_map, "--loopback")))
    procs.append(spawn_dpp("ros2", "--drive", "--loopback", "--range", "3", "--rate", "10"))
    p = peer(peers, domain, "goal_giver")
    goal = p.writer("goal_pose", "geometry_msgs/msg/PoseStamped")
    odom = p.reader("odom", "nav_msgs/msg/Odometry", dds.SENSOR)
    plan = p.reader("plan", "nav_msgs/msg/Path")
    assert wait_for(lambda: goal.matched() and odom.take() and plan.matched(), 30.0), [
        pr.poll() for pr in procs
    ]
    goal.write(convert.pose_stamped(grid, (6, 5)))
    at: list[tuple[int, int]] = []

    def arrived() -> bool:
        for o in odom.take(256):
            at.append(convert.cell_of_pose(grid, o.pose.pose))
        return bool(at) and at[-1] == (6, 5)

    assert wait_for(arrived, 90.0), (at[-1:], [pr.poll() for pr in procs])
    assert all(grid.state[y, x] != BLOCKED for x, y in at)
    for pr in procs:
        pr.terminate()
    for pr in procs:
        _out, err = pr.communicate(timeout=WAIT_S)
        assert pr.returncode == 0, err
        assert "Traceback" not in err, err


@pytest.mark.slow
def test_dpp_ros2_refuses_bad_input_on_one_line(tmp_path: Path):
    for argv, words in [
        (["ros2", "-r", "map"], "FROM:=TO"),
        (["ros2", "-p", "speed:=3"], "unknown parameter"),
        (["ros2", "--namespace", "9bad"], "namespace"),
    ]:
        p = subprocess.run(
            [sys.executable, "-m", "dplusplus.cli", *argv],
            capture_output=True,
            text=True,
            timeout=60,
            env=subprocess_env(),
            cwd=tmp_path,
            check=False,
        )
        lines = p.stderr.splitlines()
        assert p.returncode == 2 and len(lines) == 1 and words in lines[0], p.stderr
    env = dict(subprocess_env(), ROS_DOMAIN_ID="999")
    p = subprocess.run(
        [sys.executable, "-m", "dplusplus.cli", "ros2", "--duration", "1"],
        capture_output=True,
        text=True,
        timeout=60,
        env=env,
        check=False,
    )
    assert p.returncode == 2 and "0..232" in p.stderr and len(p.stderr.splitlines()) == 1, p.stderr


def test_the_node_answers_every_goal(peers, nodes, domain):
    """A run of goals one after another, each answered by a plan to it (none lost)."""
    node = start_node(nodes, peers, domain, planner="astar")
    world = World(peer(peers, domain), wall_map())
    world.send_map()
    world.initial.write(initial_pose(world.grid, (3, 45)))
    assert wait_for(lambda: node.maps and node.robot_pose(), WAIT_S)
    free = [
        (x, y)
        for y in range(50)
        for x in range(60)
        if world.grid.state[y, x] != BLOCKED and (x, y) != (3, 45)
    ]
    rng = random.Random(3)
    for goal in rng.sample(free, 30):
        world.goal.write(convert.pose_stamped(world.grid, goal))
        got = wait_for(
            lambda goal=goal: next(
                (p for p in world.plan.take() if convert.cells_of_path(world.grid, p)[-1:] == [goal]), None
            ),
            WAIT_S,
        )
        assert got is not None, f"no plan to {goal}"
    assert node.goals == 30


@pytest.mark.parametrize("width", [16, 13, 4096])
def test_changed_cells_are_the_cells_that_differ(width):
    from dplusplus.ros.node import changed_cells

    rng = np.random.default_rng(width)
    old = rng.integers(0, 3, (37, width)).astype(np.uint8)
    new = old.copy()
    flat = rng.integers(0, old.size, 50)
    new.reshape(-1)[flat] = (new.reshape(-1)[flat] + 1) % 3
    xs, ys = changed_cells(old, new)
    want_y, want_x = np.nonzero(old != new)
    assert np.array_equal(xs, want_x) and np.array_equal(ys, want_y)
    assert len(changed_cells(old, old.copy())[0]) == 0


def test_every_int8_occupancy_value_maps_as_nav2_reads_it():
    from dplusplus.world.rosmap import occupancy_to_state, state_to_occupancy

    values = np.arange(-128, 128, dtype=np.int8).reshape(16, 16)
    want = np.where(values == -1, UNKNOWN, np.where(values >= 100, BLOCKED, FREE))
    assert np.array_equal(occupancy_to_state(values), want)
    assert np.array_equal(occupancy_to_state(values.astype(np.int16)), want)
    states = np.array([[FREE, BLOCKED, UNKNOWN]], dtype=np.uint8)
    assert state_to_occupancy(states).tolist() == [[0, 100, -1]]


def test_a_stop_whose_interrupt_a_library_lost_still_ends_the_node(peers, domain, monkeypatch):
    """SIGTERM handled inside a ctypes callback (a kernel's loading in the first cycle) is
    dropped by CPython; the node still stops at its next spin, not after its duration."""
    import ctypes
    import signal
    import time

    from dplusplus.interrupts import terminate_as_interrupt

    node = PlanNode(peer(peers, domain, "dpp_planner"), NodeOptions(), warn=lambda line: None)
    spin, spins = node.spin_once, []

    def spin_after_a_lost_signal() -> bool:
        spins.append(1)
        if len(spins) == 1:
            ctypes.CFUNCTYPE(None)(lambda: signal.raise_signal(signal.SIGTERM))()
        return spin()

    monkeypatch.setattr(node, "spin_once", spin_after_a_lost_signal)
    t0 = time.monotonic()
    with terminate_as_interrupt(), pytest.raises(KeyboardInterrupt):
        node.run(duration=30.0)
    assert len(spins) == 1 and time.monotonic() - t0 < 10.0
