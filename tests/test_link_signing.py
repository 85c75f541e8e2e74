"""Optional frame signing (MAVLink 2 style): signed links carry every command once,
and refuse unsigned, forged, wrongly keyed and replayed frames."""

from __future__ import annotations

import pytest

from dplusplus.link import AckStatus, Cmd, FakeClock, Heading, HostLink, Op
from dplusplus.link.arq import RobotLink
from dplusplus.link.framing import FrameDecoder, wrap
from dplusplus.link.messages import Ack, RobotHello, decode, encode
from dplusplus.link.signing import MAC_BYTES, SIGNATURE_BYTES, SIGNED, Signer, read_key, stamp_of
from dplusplus.planners.base import Status
from dplusplus.planners.registry import make_planner
from dplusplus.robot.firmware import Firmware
from dplusplus.robot.grid_body import GridBody
from dplusplus.system.host import Host
from dplusplus.world.io import data_path, load_map
from helpers import FirmwareLine

KEY = bytes(range(32))
OTHER = bytes(range(1, 33))


def frames(data: bytes) -> list[bytes]:
    return list(FrameDecoder().feed(data))


def test_a_signed_frame_is_the_plain_frame_plus_stamp_and_mac():
    plain = encode(Cmd(Op.FORWARD, 1), 1, 4)
    signer = Signer(KEY, wall_clock=lambda: 1_700_000_000.0)
    signed = signer.sign(plain)
    assert len(signed) == len(plain) + SIGNATURE_BYTES
    assert signed[0] == plain[0] | SIGNED and signed[1:5] == plain[1:5]
    stamp = int.from_bytes(signed[5:11], "little")
    assert stamp == stamp_of(1_700_000_000.0) == signer.sent_stamp
    assert Signer(KEY).verify(signed) == plain  # the peer gets the frame that was signed


@pytest.mark.parametrize("why", ["unsigned", "mac", "replay", "key"])
def test_a_signed_link_refuses_what_it_cannot_trust(why):
    host, robot = Signer(KEY, wall_clock=lambda: 1_700_000_000.0), Signer(KEY)
    plain = encode(Cmd(Op.LEFT, 1), 1, 0)
    first = host.sign(plain)
    robot.verify(first)
    if why == "unsigned":
        frame = plain
    elif why == "mac":  # a forgery: content changed, CRC made good again
        from dplusplus.link.framing import crc16

        body = bytearray(host.sign(plain)[:-2])
        body[3] = Op.RIGHT
        frame = bytes(body) + crc16(bytes(body)).to_bytes(2, "little")
    elif why == "replay":
        frame = first
    else:
        frame = Signer(OTHER, wall_clock=lambda: 1_800_000_000.0).sign(plain)
    with pytest.raises(Exception) as exc:
        robot.verify(frame)
    assert exc.value.reason == {"key": "mac"}.get(why, why)


def test_signed_links_settle_commands_and_count_the_forgery():
    ran = []
    clock = FakeClock(1_700_000_000.0)
    host = HostLink(9600, signer=Signer(KEY, wall_clock=clock))
    robot = RobotLink(
        RobotHello(300, ()), lambda c, s: (ran.append((s, c)), AckStatus.OK)[1], signer=Signer(KEY)
    )
    host.hello(clock())
    robot.receive(host.data_to_send(), clock())
    host.receive(robot.data_to_send(), clock())
    assert host.ready
    # a forged, unsigned CMD with the robot's next seq and a good CRC: not executed
    robot.receive(wrap(encode(Cmd(Op.RIGHT, 1), 1, 0)), clock())
    assert robot.stats.unsigned == 1 and ran == [] and robot.data_to_send() == b""
    seq = host.send_command(Cmd(Op.LEFT, 1), clock())
    first = host.data_to_send()
    robot.receive(first, clock())
    acks = [decode(Signer(KEY).verify(f))[0] for f in frames(robot.data_to_send())]
    assert acks == [Ack(seq, AckStatus.OK)] and ran == [(1, Cmd(Op.LEFT, 1))]
    robot.receive(first, clock())  # the same signed bytes again: a replay, refused
    assert robot.stats.replays == 1 and ran == [(1, Cmd(Op.LEFT, 1))]
    # the host's retransmission is signed afresh: a duplicate, re-acked, not re-run
    clock.advance(1.0)
    host.poll(clock())
    robot.receive(host.data_to_send(), clock())
    assert robot.stats.duplicates == 1 and len(ran) == 1


def test_a_signed_run_reaches_and_an_unsigned_host_is_not_heard():
    grid = load_map(str(data_path("fig20_maze.txt")))

    def run(host_key: bytes | None):
        clock = FakeClock()
        body = GridBody(grid, 0, 0, Heading.E, turn_s=0.5, forward_s=0.6)
        fw = Firmware(body, 0, 0, Heading.E, signer=Signer(KEY))
        host = Host(
            FirmwareLine(fw, clock, "drop=0.05,flip=0.005", 2),
            (grid.width, grid.height),
            (0, 0),
            (6, 5),
            "E",
            make_planner("dpp", detective_range=3, connectivity=4),
            link_timeout=2.0,
            clock=clock,
            signer=None
            if host_key is None
            else Signer(host_key, wall_clock=lambda: 1_700_000_000.0 + clock()),
        )
        return host.run(), fw

    r, fw = run(KEY)
    assert r.status is Status.REACHED and [tuple(c) for c in r.commands] == [
        (s, c.op.name, c.count, st.name.lower()) for s, c, st in fw.log
    ]
    assert r.link["bad_macs"] == r.link["unsigned"] == 0
    r, fw = run(None)  # unsigned frames are refused by a signed robot: nothing answers
    assert r.status is Status.LINK_LOST and fw.link.stats.unsigned > 0 and fw.log == []
    r, fw = run(OTHER)
    assert r.status is Status.LINK_LOST and fw.link.stats.bad_macs > 0 and fw.log == []


def test_keys_are_hex_and_long_enough():
    assert read_key(KEY.hex() + "\n") == KEY
    for bad in ("zz", "00" * 8):
        with pytest.raises(ValueError):
            read_key(bad)
    with pytest.raises(ValueError):
        Signer(b"short")
    assert MAC_BYTES == 6


def test_the_protocol_document_s_signed_example_is_what_the_signer_sends():
    import re
    from pathlib import Path

    doc = (Path(__file__).resolve().parents[1] / "docs" / "protocol.md").read_text()
    section = doc[doc.index("### 4.6 Signing") : doc.index("## 5. Worked example")]
    frame_hex, wire_hex = re.findall(r"^(?:frame|wire): +([0-9a-f ]+)$", section, re.MULTILINE)
    signer = Signer(KEY, wall_clock=lambda: 1767225600.0)  # 2026-01-01 00:00 UTC
    signed = signer.sign(encode(Cmd(Op.FORWARD, 1), 1, 4))
    assert signed == bytes.fromhex(frame_hex) and wrap(signed) == bytes.fromhex(wire_hex)
    assert Signer(KEY).verify(signed) == encode(Cmd(Op.FORWARD, 1), 1, 4)


def test_drive_and_robot_sim_sign_with_a_key_file_and_refuse_a_bad_one(procs, tmp_path):
    import json
    import signal

    from helpers import drive_argv, robot_sim_argv, run_dpp, start_robot_sim

    key = tmp_path / "link.key"
    key.write_text(KEY.hex() + "\n")
    fast = ("--turn-s", "0.05", "--forward-s", "0.05")
    p, port = start_robot_sim(
        procs, *robot_sim_argv("--listen=127.0.0.1:0", *fast, "--key-file", str(key)), timeout=90
    )
    unsigned = run_dpp(*drive_argv(port, "--link-timeout", "1"), timeout=90)
    assert unsigned.returncode == 6, unsigned.stderr  # a signed robot does not hear it
    d = run_dpp(*drive_argv(port, "--key-file", str(key)), timeout=90)
    assert d.returncode == 0, d.stderr
    got = json.loads(d.stdout)
    out, err = p.communicate(timeout=30)
    assert p.returncode == 0 and "Traceback" not in err, err
    s = json.loads(out.strip().splitlines()[-1])
    assert got["status"] == "reached" and s["log"] == got["commands"] and s["stop_received"]
    assert s["link"]["unsigned"] > 0 and got["link"]["unsigned"] == 0
    short = tmp_path / "short.key"
    short.write_text("00" * 8)
    bad = run_dpp(*drive_argv("loop://", "--key-file", str(short)), timeout=90)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "--key-file" in bad.stderr
    if p.poll() is None:
        p.send_signal(signal.SIGTERM)
