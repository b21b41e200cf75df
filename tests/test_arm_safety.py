"""What stops the arm when the loop dies: the servos' Bus Watchdog (Protocol 2.0), the driver's programming of it
and of the limits, the supervisor process (both protocols), ``kill -9`` of a real driving process, the virtual bus
on the command line, and the order of the session's safe stop.

The Bus Watchdog's rules are the ROBOTIS X-series e-manual's ("Bus Watchdog(98)"): checked here on the virtual
servos through raw SDK packets, with a manual clock (no test sleeps).
"""

from __future__ import annotations

import importlib.util
import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("dynamixel_sdk")

from dynamixel_sdk import COMM_SUCCESS, PacketHandler, PortHandler  # noqa: E402

from myolearn.arms.dynamixel import DynamixelBus, DynamixelError  # noqa: E402
from myolearn.arms.profiles import BENTO_ARM  # noqa: E402
from myolearn.arms.supervisor import ArmSupervisor  # noqa: E402
from myolearn.arms.virtual_dynamixel import ManualClock, VirtualDynamixelBus  # noqa: E402
from myolearn.arms.virtual_servo import VirtualServo  # noqa: E402
from myolearn.runtime.live.arms import DynamixelArm  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
X_CPS = 0.229 / 60 * 4096  # X-series: counts per second per velocity unit
T = 200.0  # ms: status timeout for the tests that do not time the bus

_spec = importlib.util.spec_from_file_location("kill_test", ROOT / "tools" / "kill_test.py")
kill_test = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(kill_test)


class Raw:
    """Raw Protocol 2.0 transactions on a port: (value or None, error number) each."""

    def __init__(self, port: str) -> None:
        self.port, self.pk = PortHandler(port), PacketHandler(2.0)
        assert self.port.openPort() and self.port.setBaudRate(1_000_000)

    def w(self, sid: int, addr: int, size: int, value: int) -> int:
        fn = {1: self.pk.write1ByteTxRx, 4: self.pk.write4ByteTxRx}[size]
        res, err = fn(self.port, sid, addr, value & ((1 << (8 * size)) - 1))
        assert res == COMM_SUCCESS
        return err

    def r(self, sid: int, addr: int, size: int) -> int:
        fn = {1: self.pk.read1ByteTxRx, 4: self.pk.read4ByteTxRx}[size]
        value, res, err = fn(self.port, sid, addr)
        assert res == COMM_SUCCESS and err == 0
        return value

    def close(self) -> None:
        self.port.closePort()


# ---------------------------------------------------------------------------- the Bus Watchdog, per the e-manual
def test_bus_watchdog_as_the_e_manual_describes_it():
    clock = ManualClock()
    with VirtualDynamixelBus(2, ids=[1, 2], positions=[1000, 1000], clock=clock) as vb:
        raw = Raw(vb.port)
        raw.w(1, 11, 1, 1)  # 1. velocity mode (torque off: EEPROM writable), torque on
        raw.w(1, 64, 1, 1)
        assert raw.w(1, 104, 4, 50) == 0  # 2. goal velocity 50: it turns
        assert raw.w(1, 98, 1, 5) == 0  # 3. Bus Watchdog 5 x 20 ms = 100 ms
        clock.advance(0.100)  # an interval of exactly the set value: not larger, still running
        assert vb.value(1, "bus_watchdog") == 5 and vb.value(1, "present_velocity") == 50
        clock.advance(0.001)  # 4. larger: it stopped at 100 ms after the last packet, at once
        assert vb.value(1, "bus_watchdog") == -1  # 5. Bus Watchdog Error
        assert vb.value(1, "present_velocity") == 0
        assert vb.value(1, "present_position") == round(1000 + 50 * X_CPS * 0.100)
        clock.advance(1.0)
        assert vb.value(1, "present_position") == round(1000 + 50 * X_CPS * 0.100)  # stays stopped
        assert raw.w(1, 104, 4, 150) == 0x04  # 6. the Goal values are read-only: Data Range Error
        assert raw.w(1, 116, 4, 2000) == 0x04 and vb.value(1, "goal_velocity") == 50  # (not written)
        assert raw.w(1, 98, 1, 3) == 0x04  # (only 0 clears it: this model's choice, the e-manual is silent)
        assert raw.w(1, 98, 1, 0) == 0 and vb.value(1, "bus_watchdog") == 0  # 7. cleared
        assert raw.w(1, 104, 4, 150) == 0  # 8. writable again: it turns
        clock.advance(0.5)  # watchdog off: no stop however silent
        assert vb.value(1, "present_velocity") == 150
        assert raw.w(1, 98, 1, 128) == 0x04 and raw.w(1, 98, 1, 0xFF) == 0x04  # -128 and -1 are not settings
        # every instruction packet on the bus counts, whatever its id; with torque off nothing is watched
        assert raw.w(1, 98, 1, 5) == 0
        for _ in range(5):
            clock.advance(0.09)
            raw.r(2, 132, 4)  # servo 2's present position
        assert vb.value(1, "bus_watchdog") == 5 and vb.value(2, "bus_watchdog") == 0
        raw.w(1, 64, 1, 0)
        clock.advance(1.0)
        assert vb.value(1, "bus_watchdog") == 5  # torque off: not monitored
        raw.close()


def test_bus_watchdog_in_position_mode_holds_where_it_is():
    clock = ManualClock()
    with VirtualDynamixelBus(2, ids=[1], positions=[1000], clock=clock) as vb:
        raw = Raw(vb.port)
        raw.w(1, 64, 1, 1)  # position mode (3, the factory default)
        raw.w(1, 98, 1, 2)  # 40 ms
        raw.w(1, 116, 4, 3000)  # far: the virtual servo moves 200 units (3125 counts/s)
        clock.advance(0.05)
        here = vb.value(1, "present_position")
        assert here == round(1000 + 200 * X_CPS * 0.04) and vb.value(1, "bus_watchdog") == -1
        clock.advance(1.0)
        assert vb.value(1, "present_position") == here
        raw.close()


def test_eeprom_is_locked_while_the_torque_is_on():
    with VirtualDynamixelBus(2, ids=[1]) as vb:
        raw = Raw(vb.port)
        assert raw.w(1, 52, 4, 100) == 0 and raw.w(1, 11, 1, 1) == 0  # torque off: written
        raw.w(1, 64, 1, 1)
        for addr, size, value in ((11, 1, 3), (48, 4, 3000), (52, 4, 200)):
            assert raw.w(1, addr, size, value) == 0x07  # Access Error: the ROM lock
        assert (vb.value(1, "operating_mode"), vb.value(1, "min_position")) == (1, 100)
        assert raw.w(1, 98, 1, 4) == 0 and raw.w(1, 104, 4, 10) == 0  # RAM: written
        raw.close()


def test_velocity_mode_does_not_honour_the_position_limits():
    clock = ManualClock()
    with VirtualDynamixelBus(2, ids=[1], positions=[2000], clock=clock) as vb:  # stops: 0..4095
        raw = Raw(vb.port)
        raw.w(1, 48, 4, 2100)  # Max Position Limit
        raw.w(1, 11, 1, 1)
        raw.w(1, 64, 1, 1)
        raw.w(1, 104, 4, 100)
        clock.advance(0.5)
        assert vb.value(1, "present_position") == round(2000 + 100 * X_CPS * 0.5) > 2100
        raw.close()


# ---------------------------------------------------------------------------- the driver programs it
def test_open_programs_and_checks_the_watchdog_and_the_limits_and_clears_a_latched_error():
    clock = ManualClock()
    lim = [(1100, 2900), (1300, 2700)]
    with VirtualDynamixelBus(2, ids=[1, 2], positions=[2000, 2000], clock=clock) as vb:
        old = DynamixelBus(vb.port, 2.0, [1, 2], limits=lim, timeout_ms=T).open()
        old.write_velocities([100, -100])
        clock.advance(0.2)  # the old session went silent: its servos stopped themselves
        assert [vb.value(i, "bus_watchdog") for i in (1, 2)] == [-1, -1]
        old._port.closePort()  # (it died: no stop of its own)
        with DynamixelBus(vb.port, 2.0, [1, 2], limits=lim, timeout_ms=T) as bus:
            assert bus.watchdog_ms == 80
            for i, (lo, hi) in zip((1, 2), lim, strict=True):
                got = [vb.value(i, n) for n in ("bus_watchdog", "min_position", "max_position", "operating_mode")]
                assert got == [4, lo, hi, 1] and vb.value(i, "torque") == 1 and vb.value(i, "goal_velocity") == 0
            assert bus.write_velocities([50, 50]).tolist() == [50, 50]  # the latched error was cleared


def test_a_servo_that_does_not_keep_its_limits_is_refused(monkeypatch):
    write = VirtualServo.write

    def stubborn(self, address, data):  # servo 2 ignores writes of its Max Position Limit
        return 0 if (self.id == 2 and address == 48) else write(self, address, data)

    monkeypatch.setattr(VirtualServo, "write", stubborn)  # (before the servo process forks)
    with VirtualDynamixelBus(2, ids=[1, 2]) as vb:
        bus = DynamixelBus(vb.port, 2.0, [1, 2], limits=[(1000, 3000)] * 2, names=["elbow", "hand"], timeout_ms=T)
        with pytest.raises(DynamixelError, match=r"servo 2 \(hand\).*max_position \(address 48\) reads 4095, not 3000"):
            bus.open()
        assert not bus.is_open and [vb.value(i, "torque") for i in (1, 2)] == [0, 0]


def test_a_goal_refused_by_the_watchdog_is_a_fault_saying_so():
    clock = ManualClock()
    with VirtualDynamixelBus(2, ids=[1, 2], clock=clock) as vb:
        bus = DynamixelBus(vb.port, 2.0, [1, 2], names=["elbow", "hand"], timeout_ms=T).open()
        bus.write_velocities([20, 20])
        clock.advance(0.081)
        with pytest.raises(DynamixelError, match=r"servo 1 \(elbow\).*Bus Watchdog stopped it.*more than 80 ms"):
            bus.write_velocities([20, 20], positions=[2048, 2048])
        assert [vb.value(i, "torque") for i in (1, 2)] == [0, 0]
    with pytest.raises(ValueError, match="watchdog_ms must be a multiple of 20 ms"):
        DynamixelBus("/dev/null", 2.0, [1], watchdog_ms=30)


@pytest.mark.parametrize("seed", range(6))
def test_the_watchdog_stop_does_not_carry_a_joint_past_its_limit(seed):
    """Full speed towards a limit at 100 Hz; the loop dies after a random step: the joint stops short of it."""
    clock, dt, hi = ManualClock(), 0.01, 2400
    steps = random.Random(seed).randrange(8, 25)  # (the approach: the last 15 steps before the limit)
    with VirtualDynamixelBus(2, ids=[1], positions=[2000], clock=clock) as vb:
        bus = DynamixelBus(vb.port, 2.0, [1], limits=[(1000, hi)], counts_per_s_per_unit=X_CPS, horizon_s=dt)
        bus.timeout_ms = T
        bus.open()
        for _ in range(steps):
            bus.write_velocities([200])
            clock.advance(dt)
        bus.read_positions()  # the next step's read; then silence
        clock.advance(1.0)
        assert vb.value(1, "bus_watchdog") == -1 and vb.value(1, "present_position") <= hi


# ---------------------------------------------------------------------------- the supervisor
def test_a_normal_close_stops_the_supervisor_first_and_it_never_touches_the_bus():
    with VirtualDynamixelBus(1, ids=[1, 2]) as vb:
        arm = DynamixelArm("smart_arm", vb.port, joints={"shoulder_rotation": 1, "elbow": 2}, timeout_ms=T)
        with arm:
            proc = arm.supervisor.proc
            arm.read()
            arm.command([100, -100], "ax12")
            start = len(vb.log)
        assert proc.returncode == 0 and arm.supervisor.proc is None
        # the arm's own stop only: one zero (goal = present) and one torque off per servo
        assert sorted((w[2], w[3]) for w in vb.writes() if w[0] >= start) == sorted(
            [(1, "goal_position"), (2, "goal_position"), (1, "torque"), (2, "torque")]
        )


def test_a_supervisor_that_cannot_start_is_an_error_before_any_command():
    with VirtualDynamixelBus(1, ids=[2]) as vb:
        arm = DynamixelArm("smart_arm", vb.port, joints={"elbow": 2}, timeout_ms=T)
        arm.supervisor.config["port"] = "/nonexistent/ttyUSB9"
        with pytest.raises(DynamixelError, match="supervisor on /nonexistent/ttyUSB9 did not start"):
            arm.open()
        assert not arm.bus.is_open and vb.log == []  # the bus was not even opened


def test_an_arm_dropped_without_close_is_stopped_by_its_supervisor():
    import gc

    with VirtualDynamixelBus(1, ids=[1, 2], positions=[512, 512]) as vb:
        arm = DynamixelArm("smart_arm", vb.port, joints={"shoulder_rotation": 1, "elbow": 2}, timeout_ms=T).open()
        arm.read()
        arm.command([100, -100], "ax12")
        proc = arm.supervisor.proc
        del arm
        gc.collect()
        assert proc.wait(timeout=30) == 0  # it stopped the arm, then exited
        assert [vb.value(i, "torque") for i in (1, 2)] == [0, 0]


def test_a_forked_child_of_the_loop_does_not_hold_its_pipe():
    with VirtualDynamixelBus(1, ids=[1]) as vb:
        sup = ArmSupervisor(vb.port, 1.0, [1], [(0, 1023)], timeout_ms=T).start()
        pid = os.fork()
        if pid == 0:  # the child: its copy of the write end was closed at the fork, and is never written to
            os._exit(0 if sup._w is None and not sup._finalizer.alive else 1)
        assert os.waitpid(pid, 0)[1] == 0 and sup._w is not None
        sup.close()


def _kill_report(profile: str, kills: int, seed: int, supervise: bool = True, tmp: Path | None = None):
    rng = random.Random(seed)
    return [kill_test.one_kill(profile, rng, supervise=supervise, tmp=tmp) for _ in range(kills)]


@pytest.mark.slow
@pytest.mark.parametrize("profile", ["smart_arm", "bento", "bento_mx2"])
def test_kill_9_of_the_driving_process_stops_every_joint_within_100_ms(profile, tmp_path):
    for r in _kill_report(profile, 3, seed=hash(profile) % 1000, tmp=tmp_path):
        assert max(r["stop_ms"].values()) <= 100.0, r
        assert not r["passed"], r["passed"][:3]
        assert "zero velocity and torque off sent to servos" in r["supervisor"][0], r


@pytest.mark.slow
def test_kill_9_without_a_supervisor_the_bus_watchdog_alone_stops_protocol_2(tmp_path):
    for r in _kill_report("bento_mx2", 3, seed=7, supervise=False, tmp=tmp_path):
        assert max(r["stop_ms"].values()) <= 100.0, r  # 80 ms and the log's 5 ms
        assert not r["passed"], r["passed"][:3]


@pytest.mark.slow
def test_a_hung_loop_is_killed_by_the_supervisor_then_the_arm_stopped(tmp_path):
    """SIGSTOP (a hung loop) while moving: after the heartbeat timeout the supervisor SIGKILLs it, then stops."""
    log = tmp_path / "bus.jsonl"
    with VirtualDynamixelBus(1, ids=[1, 2, 3, 4, 5], positions=[512] * 5, log=str(log)) as vb:
        code = (
            "import sys, time; from myolearn.runtime.live.arms import DynamixelArm\n"
            f"arm = DynamixelArm('smart_arm', {vb.port!r}, timeout_ms=20.0, heartbeat_timeout_s=0.3)\n"
            "arm.open()\n"
            "while True:\n"
            "    arm.read(); arm.command([20, -20, 20, -20, 20], 'ax12'); print('step', flush=True)\n"
            "    time.sleep(0.02)\n"
        )
        drv = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        for _ in range(random.Random(3).randint(5, 30)):
            assert drv.stdout.readline(), drv.stderr.read()
        t_stop = time.monotonic()
        os.kill(drv.pid, signal.SIGSTOP)
        assert drv.wait(timeout=30) == -signal.SIGKILL  # the supervisor killed it
        recs = kill_test.wait_logged(log, t_stop + 0.3 + kill_test.WINDOW_S)
        stops = kill_test.stop_times(recs, t_stop, [1, 2, 3, 4, 5])
        assert all(0.3 <= s <= 0.3 + 0.1 for s in stops.values()), stops  # the timeout, then within 100 ms
        assert all(vb.value(i, "torque") == 0 for i in range(1, 6))
        assert "sent no command for" in kill_test._read_for(drv.stderr, 5.0)


# ---------------------------------------------------------------------------- `myolearn arm virtual`
def test_cli_arm_virtual_serves_a_profile_and_logs_its_servos(tmp_path):
    log = tmp_path / "bus.jsonl"
    p = subprocess.Popen(
        [sys.executable, "-m", "myolearn.cli", "arm", "virtual", "--profile", "bento_mx2", "--log", str(log)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        line = p.stdout.readline()
        assert line.startswith("port: /dev/pts/"), (line, p.stderr.read() if p.poll() is not None else "")
        port = line.split(": ", 1)[1].strip()
        with DynamixelBus(port, 2.0, list(BENTO_ARM.ids), limits=BENTO_ARM.count_limits, timeout_ms=T) as bus:
            assert bus.read_positions().tolist() == [(lo + hi) // 2 for lo, hi in BENTO_ARM.count_limits]
            bus.write_velocities([10, 0, 0, 0, 0])
        recs = kill_test.wait_logged(log, time.monotonic() + 0.02)  # (its bus time is this host's monotonic clock)
        assert {"t", "id", "position", "goal_velocity", "torque", "watchdog"} <= set(recs[-1])
        assert any(r.get("write") == 104 and r["id"] == 1 and r["goal_velocity"] == 10 for r in recs)
        assert all(r["torque"] == 0 for r in recs[-5:]) and {r["id"] for r in recs} == set(BENTO_ARM.ids)
        ticks = sorted({r["t"] for r in recs if "write" not in r})
        assert np.allclose(np.diff(ticks[:50]), 0.005)  # every 5 ms of bus time
    finally:
        p.send_signal(signal.SIGTERM)
        assert p.wait(timeout=30) == 0


def test_a_pause_before_the_first_command_is_not_a_dead_loop():
    """Between the open and the loop's first command (a console starting) the joints hold at goal 0; the first
    command re-arms the watchdog, and from then on a silence stops the servo."""
    clock = ManualClock()
    with VirtualDynamixelBus(2, ids=[1], clock=clock) as vb:
        with DynamixelBus(vb.port, 2.0, [1], timeout_ms=T) as bus:
            clock.advance(1.0)
            assert vb.value(1, "bus_watchdog") == -1 and vb.value(1, "present_velocity") == 0
            assert bus.write_velocities([30]).tolist() == [30] and vb.value(1, "bus_watchdog") == 4
            clock.advance(0.081)
            assert vb.value(1, "bus_watchdog") == -1


@pytest.mark.slow
@pytest.mark.parametrize("profile", ["smart_arm", "bento", "bento_mx2"])
def test_kill_9_of_myolearn_live_stops_the_arm_within_100_ms(profile, tmp_path):
    """`myolearn live` driving the arm on a virtual bus, killed at a random command: every joint stops within
    100 ms of bus time, none passes its limit."""
    from myolearn.arms.profiles import get_profile

    p = get_profile(profile)
    log = tmp_path / "bus.jsonl"
    goal = 104 if p.protocol == 2.0 else 30
    full, mid = [(0, p.full_range)] * 5, [(lo + hi) // 2 for lo, hi in p.count_limits]
    with VirtualDynamixelBus(
        int(p.protocol), p.ids, mid, full, model=kill_test.model_of(p), log=str(log), rt_priority=kill_test.RT_SERVOS
    ) as vb:
        cfg = tmp_path / "c.json"
        arm = {"kind": "dynamixel", "profile": profile, "port": vb.port, "timeout_ms": 20.0}
        loop = {"watchdog_periods": 1000, "realtime": False}
        preset = "pilarski2011/goal" if profile == "smart_arm" else "vasan2017/lfd"  # (the presets of each arm)
        cfg.write_text(json.dumps({"preset": preset, "rate": 50.0, "loop": loop, "arm": arm}))
        live = subprocess.Popen(
            [sys.executable, "-m", "myolearn.cli", "live", "--no-console", "--config", str(cfg)],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
        )
        at, deadline = random.Random(profile).randint(100, 400), time.monotonic() + 120
        while sum(1 for r in kill_test.read_log(log) if r.get("write") == goal) < at:  # the session's commands
            assert live.poll() is None, kill_test._read_for(live.stderr, 1.0)
            assert time.monotonic() < deadline, "the live session did not command the arm within 120 s"
            time.sleep(0.01)
        t_kill = time.monotonic()
        live.kill()
        live.wait()
        recs = kill_test.wait_logged(log, t_kill + kill_test.WINDOW_S)
        assert any(kill_test.moving(r) for r in recs if r["t"] < t_kill), "the session never moved the arm"
        stops = kill_test.stop_times(recs, t_kill, p.ids)
        assert max(stops.values()) <= 0.100, (stops, [r for r in recs if r["t"] >= t_kill][-5:])
        assert not kill_test.passed_limits(recs, p)
        assert "zero velocity and torque off sent" in kill_test._read_for(live.stderr, 5.0)
        assert all(vb.value(i, "torque") == 0 for i in p.ids)


def test_a_packet_after_a_corrupt_one_in_the_same_read_is_answered():
    """A dead process's half-sent packet before the supervisor's: the servo drops the bad one and answers the next
    (it did not, until more bytes came: each stop then lost a timeout)."""
    import select

    with VirtualDynamixelBus(1, ids=[1], positions=[300]) as vb:
        fd = os.open(vb.port, os.O_RDWR | os.O_NOCTTY)
        good = bytes([0xFF, 0xFF, 1, 4, 0x02, 36, 2])  # READ 2 bytes at 36 (present position)
        good += bytes([(~sum(good[2:])) & 0xFF])
        bad = bytes([0xFF, 0xFF, 1, 4, 0x02, 36, 2, 0x00])  # the same with a wrong checksum
        os.write(fd, bad + good)
        deadline, answer = time.monotonic() + 30, b""
        while len(answer) < 8 and time.monotonic() < deadline:
            if select.select([fd], [], [], 0.1)[0]:
                answer += os.read(fd, 64)
        os.close(fd)
        assert answer[:7] == bytes([0xFF, 0xFF, 1, 4, 0, 300 & 0xFF, 300 >> 8]) and vb.bad == 1


def test_the_logs_reader_leaves_a_line_being_appended_for_later(tmp_path, monkeypatch):
    """The reader meets half a line, then the servo process finishes it: the rest is not read as a line (the
    race that once failed a kill test), and a torn line inside the log is still an error."""

    class Growing:  # what iterating a file gives while its writer appends: the line's rest arrives after it
        def __init__(self, lines):
            self.lines = lines

        def __enter__(self):
            return self

        def __exit__(self, *a):
            return False

        def __iter__(self):
            return iter(self.lines)

        def read(self, n=-1):
            return "x"  # more follows

    log = tmp_path / "log"
    log.write_text("")
    monkeypatch.setattr("builtins.open", lambda *a, **k: Growing(['{"t": 0.1}\n', '{"t": 0.2, "i', 'd": 2}\n']))
    assert kill_test.read_log(log) == [{"t": 0.1}]
    monkeypatch.setattr("builtins.open", lambda *a, **k: Growing(['{"t": 0.1}\n', '{"t": 0.2, "i\n', '{"t": 3}\n']))
    with pytest.raises(json.JSONDecodeError):
        kill_test.read_log(log)
