"""Stop-and-wait on a fake clock: every command executed exactly once and in
order under drops, bit flips, duplicates, delays, reordering and outages."""

from __future__ import annotations

import heapq
import random

import pytest

from dplusplus.link.arq import (
    CommandDone,
    FakeClock,
    HelloReceived,
    HostLink,
    ReportReceived,
    RobotLink,
    ack_timeout,
    hello_timeout,
    is_newer,
    next_seq,
)
from dplusplus.link.faults import FaultLayer, FaultSpec, FaultyLink
from dplusplus.link.framing import wrap
from dplusplus.link.messages import (
    PROTOCOL_VERSION,
    Ack,
    AckStatus,
    Cmd,
    HostHello,
    Op,
    Report,
    RobotHello,
    SensorSpec,
    VersionError,
    encode,
)

HELLO = RobotHello(
    300, [SensorSpec(a, 200, 1500) for a in (0, 45, -45)] + [SensorSpec(a, 40, 300) for a in (0, 90, -90)]
)


class Reordering(FaultLayer):
    """A line that holds each frame back at random, so later frames may overtake it
    (harsher than a serial line, which keeps order)."""

    def push(self, data: bytes, now: float) -> None:
        if self.in_outage(now):
            return
        for seg in self._damage(data).split(b"\x00"):
            if seg:
                due = now + self.rng.uniform(0.0, self.spec.delay)
                heapq.heappush(self._queue, (due, self.rng.random(), b"\x00" + seg + b"\x00"))

    def pull(self, now: float) -> bytes:
        out = b""
        while self._queue and self._queue[0][0] <= now:
            out += heapq.heappop(self._queue)[2]
        return out

    def next_due(self):
        return self._queue[0][0] if self._queue else None


def run_case(
    seed: int,
    spec: FaultSpec,
    *,
    n_cmds: int = 5,
    baud: int = 9600,
    reorder: bool = False,
    busy_s: float = 0.03,
    limit: float = 900.0,
):
    """Host and robot on a fake clock over a faulty link; returns both logs and stats."""
    rng = random.Random(seed)
    clock = FakeClock()
    if reorder:
        a_to_b, b_to_a = Reordering(spec, f"{seed}a"), Reordering(spec, f"{seed}b")
        a_to_b._queue, b_to_a._queue = [], []
    else:
        link = FaultyLink(spec, seed, baud=baud)
        a_to_b, b_to_a = link.a_to_b, link.b_to_a
    robot_log: list = []
    busy_until = [0.0]

    def on_command(cmd: Cmd, seq: int) -> AckStatus:
        if clock() < busy_until[0]:
            return AckStatus.BUSY
        status = AckStatus.REFUSED if rng.random() < 0.1 else AckStatus.OK
        robot_log.append((seq, cmd, status))
        if status == AckStatus.OK:
            busy_until[0] = clock() + busy_s * cmd.count
        return status

    host = HostLink(baud, keepalive=0.5)
    robot = RobotLink(HELLO, on_command)
    cmds = [Cmd(rng.choice(list(Op)), rng.randint(1, 3)) for _ in range(n_cmds)]
    host.hello(0.0)
    next_report, sent, done = 0.0, 0, []
    for _ in range(200_000):  # a bound, so a bug fails instead of hanging
        now = clock()
        data = a_to_b.pull(now)
        if data:
            robot.receive(data, now)
        data = b_to_a.pull(now)
        if data:
            done += [e for e in host.receive(data, now) if isinstance(e, CommandDone)]
        host.poll(now)
        if host.ready and host.pending is None:
            if sent == n_cmds:
                break
            host.send_command(cmds[sent], now)
            sent += 1
        if now >= next_report:
            robot.send_report(Report(x=sent))
            next_report = now + 0.3
        a_to_b.push(host.data_to_send(), now)
        b_to_a.push(robot.data_to_send(), now)
        later = [
            t
            for t in (host.next_deadline(), a_to_b.next_due(), b_to_a.next_due(), next_report)
            if t is not None
        ]
        clock.t = max(now, min(later))
        assert clock.t < limit, f"seed {seed}: stuck at {sent}/{n_cmds} commands"
    else:
        raise AssertionError(f"seed {seed}: time stands still at {clock()}")
    return cmds, host, robot, robot_log, done, clock()


def _spec(rng: random.Random) -> FaultSpec:
    outages = ((rng.uniform(0, 5), rng.uniform(0.5, 3)),) if rng.random() < 0.2 else ()
    return FaultSpec(
        drop=rng.uniform(0, 0.05),
        flip=rng.uniform(0, 0.02),
        dup=rng.uniform(0, 0.2),
        delay=rng.uniform(0, 0.3),
        outages=outages,
    )


@pytest.mark.parametrize("reorder", [False, True], ids=["serial", "reordering"])
def test_exactly_once_in_order_under_faults(reorder):
    totals = {"retransmissions": 0, "duplicates": 0, "healed": 0, "crc": 0, "stale": 0, "outages": 0}
    cases = 3000 if not reorder else 1500
    for seed in range(cases):
        cmds, host, robot, robot_log, done, _ = run_case(seed, _spec(random.Random(seed)), reorder=reorder)
        assert [c for _, c, _ in host.log] == cmds, seed  # in order, none missing
        assert host.log == robot_log, seed  # once each, same verdicts
        assert [(d.seq, d.cmd, d.status) for d in done] == host.log
        totals["retransmissions"] += host.stats.retransmissions
        totals["duplicates"] += robot.stats.duplicates
        totals["healed"] += host.stats.healed_acks
        totals["crc"] += host.stats.crc_errors + robot.stats.crc_errors
        totals["stale"] += robot.stats.stale + host.stats.stale
        totals["outages"] += host.stats.outages
    # the faults did exercise every recovery path; only a line that reorders makes
    # stale frames (an old copy arriving after a newer one)
    stale = totals.pop("stale")
    assert all(v > 0 for v in totals.values()), totals
    assert (stale > 0) == reorder, stale


def test_clean_link_sends_each_command_once():
    _cmds, host, robot, robot_log, done, _t = run_case(1, FaultSpec(), n_cmds=20, busy_s=0.0)
    assert host.log == robot_log and len(done) == 20
    assert host.stats.retransmissions == 0 and robot.stats.duplicates == 0
    assert host.stats.crc_errors == robot.stats.crc_errors == 0


def _pair():
    log = []
    robot = RobotLink(HELLO, lambda c, s: log.append((s, c)) or AckStatus.OK)
    host = HostLink(9600)
    host.hello(0.0)
    robot.receive(host.data_to_send(), 0.0)
    assert isinstance(host.receive(robot.data_to_send(), 0.01)[0], HelloReceived)
    return host, robot, log


def test_duplicate_is_acked_again_not_executed_again():
    host, robot, log = _pair()
    seq = host.send_command(Cmd(Op.FORWARD), 0.0)
    frame = host.data_to_send()
    robot.receive(frame, 0.0)
    robot.data_to_send()  # this ACK is lost
    robot.receive(frame, 0.2)  # the host's resend
    assert log == [(seq, Cmd(Op.FORWARD))] and robot.stats.duplicates == 1
    events = host.receive(robot.data_to_send(), 0.21)
    assert events == [CommandDone(seq, Cmd(Op.FORWARD), AckStatus.OK)]


def test_lost_ack_heals_from_report():
    host, robot, _log = _pair()
    seq = host.send_command(Cmd(Op.LEFT), 0.0)
    robot.receive(host.data_to_send(), 0.0)
    robot.data_to_send()  # ACK lost
    robot.send_report(Report(x=5))
    events = host.receive(robot.data_to_send(), 0.05)
    assert isinstance(events[0], ReportReceived) and events[0].report.last_cmd_seq == seq
    assert events[1] == CommandDone(seq, Cmd(Op.LEFT), AckStatus.OK, healed=True)
    assert host.stats.healed_acks == 1 and host.pending is None


def test_retransmission_timeout_backs_off_and_is_capped():
    host, _robot, _log = _pair()
    t0 = ack_timeout(9600)
    assert t0 == pytest.approx((10 + 10 + 41) * 10 / 9600 + 0.05)
    host.send_command(Cmd(Op.RIGHT), 0.0)
    host.data_to_send()
    sends, now = [], 0.0
    while len(sends) < 8:
        now = host.next_deadline()
        host.poll(now)
        if host.data_to_send():
            sends.append(now)
    gaps = [b - a for a, b in zip([0.0, *sends], sends)]
    assert gaps[0] == pytest.approx(t0) and gaps[1] == pytest.approx(2 * t0)
    assert gaps[-1] == pytest.approx(1.0) and max(gaps) <= 1.0 + 1e-9
    assert host.stats.retransmissions == 8
    fresh = HostLink(9600)
    fresh.hello(10.0)  # the HELLOs are longer frames
    assert fresh.next_deadline() == pytest.approx(10.0 + hello_timeout(9600))
    assert hello_timeout(9600) == pytest.approx((9 + 54 + 41) * 10 / 9600 + 0.05)


def test_busy_leaves_seq_unconsumed():
    state = {"busy": True}
    log = []

    def handler(cmd, seq):
        if state["busy"]:
            return AckStatus.BUSY
        log.append(seq)
        return AckStatus.OK

    robot, host = RobotLink(HELLO, handler), HostLink(9600)
    host.hello(0.0)
    robot.receive(host.data_to_send(), 0.0)
    host.receive(robot.data_to_send(), 0.0)
    seq = host.send_command(Cmd(Op.FORWARD), 0.0)
    robot.receive(host.data_to_send(), 0.0)
    assert host.receive(robot.data_to_send(), 0.01) == [] and host.pending == seq
    state["busy"] = False
    host.poll(host.next_deadline())
    robot.receive(host.data_to_send(), 0.2)
    assert log == [seq] and robot.last_seq == seq
    assert host.receive(robot.data_to_send(), 0.21)[0].status == AckStatus.OK


def test_stale_copy_of_an_older_command_is_ignored():
    host, robot, log = _pair()
    s1 = host.send_command(Cmd(Op.FORWARD), 0.0)
    old = host.data_to_send()
    robot.receive(old, 0.0)
    host.receive(robot.data_to_send(), 0.01)
    host.send_command(Cmd(Op.LEFT), 0.02)
    robot.receive(host.data_to_send(), 0.02)
    robot.receive(old, 0.5)  # a late copy of command 1
    assert [s for s, _ in log] == [s1, next_seq(s1)] and robot.stats.stale == 1


def test_host_numbers_from_robots_last_seq_after_reconnect():
    host, robot, log = _pair()
    for op in (Op.FORWARD, Op.LEFT, Op.RIGHT):
        host.send_command(Cmd(op), 0.0)
        robot.receive(host.data_to_send(), 0.0)
        host.receive(robot.data_to_send(), 0.0)
    fresh = HostLink(9600)  # a host restarted mid-run
    fresh.hello(1.0)
    robot.receive(fresh.data_to_send(), 1.0)
    fresh.receive(robot.data_to_send(), 1.0)
    seq = fresh.send_command(Cmd(Op.STOP, 0), 1.0)
    robot.receive(fresh.data_to_send(), 1.0)
    assert seq == 4 and [s for s, _ in log] == [1, 2, 3, 4]


def test_seq_wraps_past_255_without_zero():
    assert next_seq(255) == 1 and next_seq(0) == 1 and next_seq(7) == 8
    host, robot, log = _pair()
    for i in range(600):
        host.send_command(Cmd(Op.FORWARD), float(i))
        robot.receive(host.data_to_send(), float(i))
        host.receive(robot.data_to_send(), float(i))
    assert len(log) == 600 and 0 not in [s for s, _ in log]
    assert is_newer(3, 250) and not is_newer(250, 3) and not is_newer(5, 5)


def test_old_report_does_not_replace_newer():
    host, robot, _ = _pair()
    robot.send_report(Report(x=1))
    first = robot.data_to_send()
    robot.send_report(Report(x=2))
    host.receive(robot.data_to_send(), 0.1)
    host.receive(first, 0.2)
    assert host.latest_report.x == 2 and host.stats.stale == 1


def test_outage_is_counted_with_its_seconds():
    host, robot, _ = _pair()  # last valid frame at t=0.01
    robot.send_report(Report())
    host.receive(robot.data_to_send(), 3.01)
    assert host.stats.outages == 1 and host.stats.outage_s == pytest.approx(3.0)
    assert host.stats_at(10.0).outages == 2 and host.stats.outages == 1
    assert host.silence(4.0) == pytest.approx(0.99)


def test_host_refuses_other_protocol_version():
    host = HostLink(9600)
    host.hello(0.0)
    body = bytes([0x81, 1, 0, PROTOCOL_VERSION + 1, 0x2C, 0x01, 0])
    from dplusplus.link.framing import crc16

    frame = body + crc16(body).to_bytes(2, "little")
    with pytest.raises(VersionError, match="version"):
        host.receive(wrap(frame), 0.1)
    assert not host.ready


def test_robot_answers_unknown_version_hello_with_its_own():
    robot = RobotLink(HELLO, lambda c, s: AckStatus.OK)
    from dplusplus.link.framing import crc16

    body = bytes([0x01, 0, 0, 99])
    robot.receive(wrap(body + crc16(body).to_bytes(2, "little")), 0.0)
    out = robot.data_to_send()
    host = HostLink()
    host.hello(0.0)
    host.data_to_send()
    host.receive(out, 0.0)
    assert host.robot_hello == HELLO


def test_wrong_direction_frames_are_counted_not_obeyed():
    host, robot, log = _pair()
    host.receive(wrap(encode(Cmd(Op.FORWARD), 1, 0)), 0.1)
    robot.receive(wrap(encode(Ack(1), 1, 0)), 0.1)
    robot.receive(wrap(encode(HostHello(), 0, 0)), 0.1)
    assert host.stats.bad_frames == 1 and robot.stats.bad_frames == 1 and log == []
