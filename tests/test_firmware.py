"""The firmware's protocol, parser and IR tables, compiled natively with gcc
(``firmware/build/fw_native``) and checked against the Python side's bytes both ways:
what :mod:`dplusplus.link` encodes the C parser accepts, and what the C side sends
:mod:`dplusplus.link` decodes into the very message it would have encoded itself."""

from __future__ import annotations

import binascii
import itertools
import random
import shutil
import subprocess
from pathlib import Path

import pytest
from cobs import cobs  # type: ignore[import-untyped]

from dplusplus.link.framing import FrameDecoder, crc16, wrap
from dplusplus.link.messages import (
    PROTOCOL_VERSION,
    Ack,
    AckStatus,
    Cmd,
    Heading,
    HostHello,
    Op,
    Ping,
    Pong,
    RangerModel,
    Report,
    RobotHello,
    RobotState,
    SensorSpec,
    VersionError,
    decode,
    encode,
)
from dplusplus.robot.firmware import RANGE_INVALID, RANGE_NONE, sensor_specs
from dplusplus.sensing.ir import PAPER_BEAMS

REPO = Path(__file__).resolve().parents[1]
FW = REPO / "firmware"
NATIVE = FW / "build" / "fw_native"

pytestmark = pytest.mark.skipif(
    shutil.which("gcc") is None or shutil.which("make") is None,
    reason="the native firmware tests need gcc and make",
)


@pytest.fixture(scope="module")
def native() -> Path:
    subprocess.run(["make", "-C", str(FW), "build/fw_native"], check=True, capture_output=True, timeout=300)
    return NATIVE


def run(native: Path, *lines: str) -> list[str]:
    """Feed the command lines to one fw_native process; its output lines."""
    out = subprocess.run(
        [str(native)], input="\n".join(lines) + "\n", capture_output=True, text=True, timeout=60, check=True
    )
    return out.stdout.splitlines()


def tx_frames(lines: list[str]) -> list[bytes]:
    """The decoded frames of every ``tx`` line, in order (each line is one whole wire frame)."""
    dec = FrameDecoder()
    frames: list[bytes] = []
    for line in lines:
        if line.startswith("tx "):
            got = dec.feed(bytes.fromhex(line[3:]))
            assert len(got) == 1, line
            frames += got
    return frames


def rx(frame: bytes) -> str:
    return "rx " + wrap(frame).hex()


def test_crc_is_ccitt_false_as_binascii(native):
    rng = random.Random(7)
    data = [b"123456789", b"\x00", b"\xff" * 40] + [rng.randbytes(rng.randint(1, 60)) for _ in range(40)]
    got = run(native, *(f"crc {d.hex()}" for d in data))
    assert got[0] == "crc 29b1"
    assert got == [f"crc {binascii.crc_hqx(d, 0xFFFF):04x}" for d in data]


def test_cobs_matches_the_protocol_table_and_the_cobs_package(native):
    table = {
        "00": "0101",
        "0000": "010101",
        "11220033": "03112202 33".replace(" ", ""),
        "11223344": "0511223344",
        "11000000": "0211010101",
    }
    got = run(native, *(f"enc {k}" for k in table))
    assert got == [f"enc {v}" for v in table.values()]
    rng = random.Random(3)
    data = [bytes(rng.choice([0, 0, 1, 2, 255]) for _ in range(rng.randint(1, 253))) for _ in range(30)] + [
        b"\x01" * 253,
        b"\x00" * 253,
    ]
    enc = run(native, *(f"enc {d.hex()}" for d in data))
    assert enc == [f"enc {cobs.encode(d).hex()}" for d in data]
    dec = run(native, *(f"dec {cobs.encode(d).hex()}" for d in data), "dec 0511", "dec 03110022")
    assert dec[:-2] == [f"dec {d.hex()}" for d in data]
    assert dec[-2:] == ["dec error", "dec error"]  # a code past the end; a zero inside


def test_worked_example_both_ways(native):
    """docs/protocol.md section 5: the host's CMD in, the robot's ACK out, byte for byte."""
    cmd = encode(Cmd(Op.FORWARD, 1), 1, 4)
    assert cmd.hex() == "0201040101ebdc"
    lines = run(native, "rx " + "00080201040101ebdc00")
    assert lines[0] == "exec 1 1"
    assert lines[1] == "tx " + wrap(encode(Ack(1, AckStatus.OK), 1, 1)).hex()
    assert decode(tx_frames(lines)[0]) == (Ack(1, AckStatus.OK), 1, 1)


def test_hello_ping_and_report_decode_in_python_to_what_python_encodes(native):
    long, short = RangerModel.SHARP_GP2Y0A02YK0F, RangerModel.SHARP_GP2D120
    hello = RobotHello(
        300,
        tuple(
            SensorSpec(round(b.angle_deg), round(b.min_cm * 10), round(b.max_cm * 10), model)
            for b, model in zip(PAPER_BEAMS, (long, long, long, short, short, short))
        ),
    )
    assert hello.sensors == sensor_specs(PAPER_BEAMS)  # the Python firmware's own HELLO
    report = Report(
        RobotState.MOVING,
        2,
        5,
        Heading.E,
        1234,
        1230,
        -9000,
        (812, 0, 455, 0, 120, RANGE_INVALID),
        proximity=True,
    )
    lines = run(
        native,
        rx(encode(HostHello(), 0, 0)),
        rx(encode(Ping(0xBEEF), 0, 0)),
        "report 1 1 2 5 1 1234 1230 -9000 812 0 455 0 120 65535",
    )
    frames = tx_frames(lines)
    assert frames == [encode(hello, 1, 0), encode(Pong(0xBEEF), 2, 0), encode(report, 3, 0)]
    assert [decode(f)[0] for f in frames] == [hello, Pong(0xBEEF), report]
    # the same REPORT layout as docs/protocol.md's example, from the C side
    doc = run(native, "report 1 0 2 5 1 1234 1230 -9000 812 0 455 0 120 0")
    assert (
        tx_frames(doc)[0][3:-2]
        == Report(RobotState.MOVING, 2, 5, Heading.E, 1234, 1230, -9000, (812, 0, 455, 0, 120, 0)).pack()
    )


def test_seq_rule_duplicates_are_re_acked_not_re_executed(native):
    def f(seq, op=Op.FORWARD, n=1):
        return rx(encode(Cmd(op, n), seq, 0))

    lines = run(
        native,
        f(1),
        f(1),  # new, then a duplicate: re-acked, not run
        f(3),  # not last + 1: stale, ignored
        "status 1",
        f(2),  # busy: not consumed ...
        "status 2",
        f(2),  # ... so the same seq runs again (refused)
        f(2),  # a duplicate of 2: re-acked with its status
        f(2, Op.LEFT),  # seq 2 with other content: a conflict, not a duplicate ...
        f(2, Op.FORWARD, 2),  # ... nor is another count
        "stats",
    )
    execs = [line for line in lines if line.startswith("exec")]
    assert execs == ["exec 1 1", "exec 1 1", "exec 1 1"]
    acks = [decode(fr)[0] for fr in tx_frames(lines)]
    assert acks == [
        Ack(1),
        Ack(1),
        Ack(2, AckStatus.BUSY),
        Ack(2, AckStatus.REFUSED),
        Ack(2, AckStatus.REFUSED),
        Ack(2, AckStatus.CONFLICT),
        Ack(2, AckStatus.CONFLICT),
    ]
    sent, received, crc, bad, dups, stale, _garbage, last, conflicts = map(int, lines[-1].split()[1:])
    assert (sent, received, dups, stale, last, conflicts) == (7, 8, 2, 1, 2, 2) and crc == bad == 0


def test_seq_wraps_from_255_to_1(native):
    lines = ["status 0"]
    for seq in [*list(range(1, 256)), 1, 2]:
        lines.append(rx(encode(Cmd(Op.LEFT, 1), seq, 0)))
    lines.append(rx(encode(Cmd(Op.LEFT, 1), 0, 0)))  # 0 is never a command
    out = run(native, *lines, "stats")
    assert sum(line.startswith("exec") for line in out) == 257
    assert out[-1].split()[8] == "2"  # last_seq


def test_bad_frames_are_counted_and_never_acted_on(native):
    good = bytearray(encode(Cmd(Op.FORWARD, 1), 1, 0))
    flipped = bytes(good[:3]) + bytes([good[3] ^ 0x04]) + bytes(good[4:])

    def raw(body):
        return rx(body + crc16(body).to_bytes(2, "little"))

    lines = run(
        native,
        rx(flipped),  # CRC error
        raw(bytes([0x02, 1, 0, 7, 1])),  # op out of range
        raw(bytes([0x02, 1, 0, 1])),  # CMD payload too short
        raw(bytes([0x55, 1, 0, 1, 1])),  # unknown type
        raw(bytes([0x82, 1, 0, 1, 0])),  # a robot-to-host ACK coming back
        "rx 0005112200",  # does not unstuff: 3 garbage bytes
        "stats",
    )
    assert not [line for line in lines if line.startswith(("exec", "tx"))]
    sent, received, crc, bad, _dups, _stale, garbage, last, _conflicts = map(int, lines[-1].split()[1:])
    assert (crc, bad, sent, received, last) == (1, 4, 0, 0, 0) and garbage == 3


def test_hello_of_another_version_still_gets_our_hello(native):
    body = bytes([0x01, 0, 0, 1])  # a version-1 host
    lines = run(native, rx(body + crc16(body).to_bytes(2, "little")))
    (frame,) = tx_frames(lines)
    assert frame[0] == 0x81 and frame[3] == PROTOCOL_VERSION == 2
    # its own version-2 HELLO, which a version-1 host refuses, naming the version
    assert decode(frame)[0] == RobotHello(300, sensor_specs(PAPER_BEAMS))
    with pytest.raises(VersionError, match="version 1"):
        decode(encode(RobotHello(300, (), version=1), 1, 0))  # and a version-2 host a version-1 robot


def adc_code(mv: int) -> int:
    """The ATmega's 10-bit conversion against a 5 V reference."""
    return min(1023, mv * 1024 // 5000)


@pytest.mark.parametrize(("kind", "window"), [(0, (200, 1500)), (1, (40, 300))])
def test_ir_tables_round_trip_and_window(native, kind, window):
    lo, hi = window
    mms = [*list(range(lo, hi + 1, 7)), hi]
    mv = [int(line.split()[1]) for line in run(native, *(f"irmv {kind} {d}" for d in mms))]
    assert all(a >= b for a, b in itertools.pairwise(mv))  # farther, lower voltage
    back = [int(line.split()[1]) for line in run(native, *(f"ir {kind} {v}" for v in mv))]
    assert all(d <= b <= d + 3 for d, b in zip(mms, back))  # the table inverts itself
    via_adc = [int(line.split()[1]) for line in run(native, *(f"adc {kind} {adc_code(v)}" for v in mv))]
    # quantisation errs long, never short, by at most one ADC step; within that step of
    # the maximum range a reading falls off the end of the table (nothing in range)
    step = 25 if kind == 0 else 5
    for d, r in zip(mms, via_adc):
        if r == RANGE_NONE:
            assert d > hi - step, d
        else:
            assert d <= r <= min(hi, d + step), (d, r)
    none, peak = run(native, f"irmv {kind} 0", f"irmv {kind} 65535")
    edge = run(native, f"ir {kind} {int(none.split()[1])}", f"ir {kind} {int(peak.split()[1])}")
    assert edge == [f"ir {RANGE_NONE}", f"ir {RANGE_INVALID}"]


def drive_into(native: Path, wall: int, ms: int = 4000) -> tuple[list, tuple[int, int, int]]:
    """One FORWARD (seq 1) on fw_native's plant with a wall ``wall`` ticks ahead: the
    messages the firmware sent, then its cell and mean encoder count."""
    lines = run(native, f"drive 1 {wall} {ms}", rx(encode(Cmd(Op.FORWARD, 1), 1, 0)))
    robot = [line for line in lines if line.startswith("robot ")]
    x, y, mean = map(int, robot[0].split()[1:])
    return [decode(f)[0] for f in tx_frames(lines)], (x, y, mean)


def test_a_forward_on_open_floor_reaches_the_next_cell(native):
    (ack, report, dup), (x, y, mean) = drive_into(native, 100_000)
    assert ack == Ack(1, AckStatus.OK) and (x, y) == (1, 0) and abs(mean - 999) <= 3
    assert (report.x, report.y, report.state) == (1, 0, RobotState.IDLE)
    assert report.last_status == AckStatus.OK and dup == Ack(1, AckStatus.OK)


@pytest.mark.parametrize("wall", [0, 500, 900])
def test_a_forward_that_stalls_is_bumped_and_backs_off_to_its_cell(native, wall):
    """The wheels stop turning short of the next cell (a wall at ``wall`` ticks, 999 a
    cell): the firmware says bumped, keeps its cell, and backs off to its centre."""
    (ack, report, dup), (x, y, mean) = drive_into(native, wall)
    assert ack == Ack(1, AckStatus.OK)  # accepted: the front ranger saw nothing
    assert (x, y) == (0, 0) and abs(mean) <= 3
    assert (report.x, report.y, report.state, report.last_cmd_seq) == (0, 0, RobotState.IDLE, 1)
    assert report.last_status == AckStatus.BUMPED
    assert dup == Ack(1, AckStatus.BUMPED)  # a late copy is re-acked with what happened


#: The key of docs/protocol.md 4.6's worked example.
KEY = bytes(range(32))


def test_hmac_sha256_matches_python_s_for_every_key_length(native):
    """The vendored SHA-256 and the RFC 2104 HMAC on it give hashlib's digest, keys short
    and longer than a block (hashed first) alike, messages across the padding's edges."""
    import hashlib
    import hmac

    rng = random.Random(11)
    for key in (KEY, rng.randbytes(16), rng.randbytes(64), rng.randbytes(65), rng.randbytes(100)):
        msgs = [b"", b"abc", *(rng.randbytes(n) for n in (55, 56, 63, 64, 65, 119, 200))]
        got = run(native, f"key {key.hex()}", *(f"hmac {m.hex()}" for m in msgs))
        assert got == [f"hmac {hmac.new(key, m, hashlib.sha256).hexdigest()}" for m in msgs]


def test_signed_worked_example_is_executed_and_answered_signed(native):
    """docs/protocol.md 4.6: the host's signed CMD is executed; the robot's ACK is signed
    with the next timestamp and the host's Signer accepts it."""
    from dplusplus.link.signing import Signer

    host = Signer(KEY, wall_clock=lambda: 1767225600.0)  # 2026-01-01 00:00 UTC
    cmd = host.sign(encode(Cmd(Op.FORWARD, 1), 1, 4))
    assert cmd.hex() == "420104010100e03cd6921f44fd6c8e7d6a8b52"
    lines = run(native, f"key {KEY.hex()}", rx(cmd), "sigstats")
    assert lines[0] == "exec 1 1"
    (ack,) = tx_frames(lines)
    assert ack[0] == 0x82 | 0x40 and int.from_bytes(ack[-14:-8], "little") == 0x1F92D63CE000 + 1
    assert decode(host.verify(ack)) == (Ack(1, AckStatus.OK), 1, 1)
    assert lines[-1] == "sigstats 0 0 0 34715520000000 34715520000001"


def test_a_keyed_firmware_refuses_unsigned_forged_and_replayed_frames(native):
    """Counted as the Python RobotLink counts them (unsigned, bad_macs, replays), never
    executed, never answered; the CRC is checked first."""
    from dplusplus.link.signing import Signer

    host = Signer(KEY, wall_clock=lambda: 1767225600.0)
    first = host.sign(encode(Cmd(Op.FORWARD, 1), 1, 0))
    forged = Signer(bytes(32), wall_clock=lambda: 1767225700.0).sign(encode(Cmd(Op.LEFT, 1), 2, 0))
    tampered = bytearray(host.sign(encode(Cmd(Op.RIGHT, 1), 2, 0)))
    tampered[3] = Op.LEFT  # the op changed after signing, the CRC made good again
    tampered[-2:] = crc16(bytes(tampered[:-2])).to_bytes(2, "little")
    damaged = bytearray(host.sign(encode(Cmd(Op.RIGHT, 1), 2, 0)))
    damaged[4] ^= 0x10
    lines = run(
        native,
        f"key {KEY.hex()}",
        rx(encode(Cmd(Op.FORWARD, 1), 1, 0)),  # unsigned
        rx(first),
        rx(first),  # a replay: the same timestamp
        rx(forged),
        rx(bytes(tampered)),
        rx(bytes(damaged)),
        "sigstats",
        "stats",
    )
    assert [line for line in lines if line.startswith("exec")] == ["exec 1 1"]
    assert len(tx_frames(lines)) == 1  # the one ACK
    assert lines[-2].split()[1:4] == ["1", "2", "1"]  # unsigned, bad_macs, replays
    sent, received, crc, bad, *_ = map(int, lines[-1].split()[1:])
    assert (sent, received, crc, bad) == (1, 1, 1, 0)


def mac_steps(rounds: int) -> int:
    """The link_steps of one MAC in slices of ``rounds``: two compressions of 64 rounds, each
    begun by a step of its own, and the step that reads the digest out."""
    return 1 + 2 * -(-64 // rounds)


@pytest.mark.parametrize("rounds", [1, 7, 16, 64])
def test_macs_in_slices_sign_and_verify_the_bytes_of_the_whole_ones(native, rounds):
    """On a sliced link (the firmware's loop: ``MAC_ROUNDS_PER_PASS`` rounds a pass) the
    signed CMD is held until its MAC is checked, then executed; its ACK and a REPORT are
    sent once theirs is done: the same bytes as a MAC in one go, in as many steps as the
    slices make."""
    from dplusplus.link.signing import Signer

    host = Signer(KEY, wall_clock=lambda: 1767225600.0)
    cmd = rx(host.sign(encode(Cmd(Op.FORWARD, 1), 1, 4)))
    report = "report 1 0 2 5 1 1234 1230 -9000 812 0 455 0 120 0"
    whole = run(native, f"key {KEY.hex()}", cmd, report, "sigstats")
    sliced = run(native, f"key {KEY.hex()}", f"slice {rounds}", cmd, "steps", report, "steps", "sigstats")
    assert sliced == [
        *whole[:2],
        f"steps {2 * mac_steps(rounds)}",
        whole[2],
        f"steps {mac_steps(rounds)}",
        whole[3],
    ]
    ack, rep = tx_frames(whole)
    assert decode(host.verify(ack)) == (Ack(1, AckStatus.OK), 1, 1)
    assert isinstance(decode(host.verify(rep))[0], Report)


def test_a_sliced_link_refuses_unsigned_forged_and_replayed_frames_as_the_whole_one(native):
    """The refusals do not depend on the slicing: the same counters, the one command run."""
    from dplusplus.link.signing import Signer

    host = Signer(KEY, wall_clock=lambda: 1767225600.0)
    first = host.sign(encode(Cmd(Op.FORWARD, 1), 1, 0))
    forged = Signer(bytes(32), wall_clock=lambda: 1767225700.0).sign(encode(Cmd(Op.LEFT, 1), 2, 0))
    tampered = bytearray(host.sign(encode(Cmd(Op.RIGHT, 1), 2, 0)))
    tampered[3] = Op.LEFT
    tampered[-2:] = crc16(bytes(tampered[:-2])).to_bytes(2, "little")
    frames = [encode(Cmd(Op.FORWARD, 1), 1, 0), first, first, forged, bytes(tampered)]
    lines = [*(rx(f) for f in frames), "sigstats", "stats"]
    whole = run(native, f"key {KEY.hex()}", *lines)
    sliced = run(native, f"key {KEY.hex()}", "slice 16", *lines, "steps")
    assert sliced[:-1] == whole
    assert [line for line in whole if line.startswith("exec")] == ["exec 1 1"]
    assert whole[-2].split()[1:4] == ["1", "2", "1"]  # unsigned, bad_macs, replays
    # MACs checked: the first CMD, its replay, the forged and the tampered; one ACK signed
    assert sliced[-1] == f"steps {5 * mac_steps(16)}"


def test_a_sliced_link_checks_frames_of_several_blocks_as_the_whole_one(native):
    """Signed frames whose MAC spans two to four SHA-256 blocks (longer than any the host
    sends, of no type the robot knows): under the right key each is checked good and then
    refused as a bad frame, under another counted as a bad MAC, alike in slices and whole."""
    from dplusplus.link.signing import Signer

    good = Signer(KEY, wall_clock=lambda: 1767225600.0)
    other = Signer(bytes(32), wall_clock=lambda: 1767225600.0)
    rng = random.Random(5)
    frames = []
    for n in (60, 120, 200):
        frame = bytes([0x05, 0, 0]) + rng.randbytes(n)
        frame += crc16(frame).to_bytes(2, "little")
        frames += [good.sign(frame), other.sign(frame)]
    lines = [*(rx(f) for f in frames), "sigstats", "stats"]
    whole = run(native, f"key {KEY.hex()}", *lines)
    sliced = run(native, f"key {KEY.hex()}", "slice 5", *lines)
    assert sliced == whole
    assert whole[-2].split()[1:4] == ["0", "3", "0"]  # unsigned, bad_macs, replays
    sent, received, crc, bad, *_ = map(int, whole[-1].split()[1:])
    assert (sent, received, crc, bad) == (0, 0, 0, 3)
