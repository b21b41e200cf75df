"""A virtual Dynamixel bus on a pseudo-terminal: servos that answer the real protocol.

For testing a configuration, or the bus driver, without hardware: the
servos live in a process of their own behind a pty, and ``dynamixel-sdk``
talks to the pty's device exactly as to a USB adapter, so its real packets
are exercised. (A process, not a thread: the SDK busy-polls the port while
it waits for a status packet, and a servo thread would have to win the GIL
from it; on a loaded 2-core host that took hundreds of ms. The servo process
sleeps in ``select`` and answers as soon as the kernel wakes it.)

Supported: Protocol 1.0 with the AX-12 control table (``model="ax12"``) or
the MX one (``model="mx"``: the same addresses, 0-4095 over 360 degrees,
0.114 rpm per speed unit; the Bento Arm as brachIOplexus drives it), and
Protocol 2.0 with the X-series / MX(2.0) table; the PING, READ and WRITE
instructions, status packets with checksums (1.0) or CRC-16 and byte
stuffing (2.0). Motion is simulated: joint mode (1.0) moves towards the goal
position at the moving speed (0 means full speed); X-series velocity mode
(operating mode 1) turns at the goal velocity (0.229 rpm per unit), and
position mode (3) moves to the goal position. Each servo stops at its own
limits (think of them as mechanical stops; they may be wider than the
limits a driver enforces, so a test sees what the driver does). With torque
off a servo does not move.

Time is ``clock()`` (default :func:`time.monotonic`); a :class:`ManualClock`
(its time in shared memory, seen by the servo process) makes the motion
deterministic: the servos move only when the test advances the clock. The
servo process is forked, so any other clock must work in a forked child.

For tests of the driver's safety code: every executed WRITE is logged
(:meth:`VirtualDynamixelBus.writes`), the instructions each servo received
are counted (:attr:`VirtualDynamixelBus.requests`), and faults can be
injected: :meth:`~VirtualDynamixelBus.drop` (the servo stops answering, as
if unplugged), :meth:`~VirtualDynamixelBus.restore`,
:meth:`~VirtualDynamixelBus.lose` (the next n status packets are lost on the
wire, the instructions executed) and :meth:`~VirtualDynamixelBus.corrupt`
(the next n status packets arrive with a bad checksum or CRC).
"""

from __future__ import annotations

import multiprocessing
import os
import select
import threading
import time
import tty

__all__ = ["VirtualDynamixelBus", "ManualClock", "AX12", "XSERIES", "MODELS"]

# control-table addresses used here: (address, size)
AX12 = {
    "model": (0, 2),
    "id": (3, 1),
    "cw_limit": (6, 2),
    "ccw_limit": (8, 2),
    "torque": (24, 1),
    "goal_position": (30, 2),
    "moving_speed": (32, 2),
    "present_position": (36, 2),
    "present_speed": (38, 2),
}
XSERIES = {
    "model": (0, 2),
    "id": (7, 1),
    "operating_mode": (11, 1),
    "max_position": (48, 4),
    "min_position": (52, 4),
    "torque": (64, 1),
    "goal_velocity": (104, 4),
    "goal_position": (116, 4),
    "present_velocity": (128, 4),
    "present_position": (132, 4),
}
_SIGNED = {"goal_velocity", "present_velocity", "goal_position", "present_position"}  # signed in the 2.0 table

#: servo models: protocol, model number, largest count, degrees per count, rpm per speed unit
MODELS = {
    "ax12": (1, 12, 1023, 300 / 1024, 0.111),
    "mx": (1, 29, 4095, 360 / 4096, 0.114),
    "x": (2, 1020, 4095, 360 / 4096, 0.229),
}


class ManualClock:
    """A clock (s) that moves only when told: ``clock.advance(dt)``; pass it as ``clock=``."""

    def __init__(self, t: float = 0.0) -> None:
        self._t = multiprocessing.RawValue("d", float(t))  # shared with the (forked) servo process

    @property
    def t(self) -> float:
        return self._t.value

    def __call__(self) -> float:
        return self._t.value

    def advance(self, dt: float) -> float:
        if not dt >= 0:
            raise ValueError(f"a clock advances by dt >= 0 s, got {dt}")
        self._t.value += float(dt)
        return self._t.value


class _Servo:
    def __init__(self, sid: int, model: str, position: int, limits: tuple[int, int], clock) -> None:
        self.protocol, number, self.full, self.deg_per_count, self.rpm_per_unit = MODELS[model]
        protocol, self.id, self.clock = self.protocol, sid, clock
        self.table = bytearray(256 if protocol == 1 else 512)
        if protocol == 1:
            self._set("model", number)
            self._set("cw_limit", limits[0])
            self._set("ccw_limit", limits[1])
        else:
            self._set("model", number)
            self._set("operating_mode", 3)
            self._set("min_position", limits[0])
            self._set("max_position", limits[1])
        self._set("id", sid)
        self._set("present_position", position)
        self._set("goal_position", position)
        self.pos = float(position)
        self.last = clock()

    @property
    def spec(self):
        return AX12 if self.protocol == 1 else XSERIES

    def _get(self, name: str, signed: bool = False) -> int:
        a, n = self.spec[name]
        return int.from_bytes(self.table[a : a + n], "little", signed=signed)

    def _set(self, name: str, value: int, signed: bool = False) -> None:
        a, n = self.spec[name]
        self.table[a : a + n] = int(value).to_bytes(n, "little", signed=signed)

    def advance(self) -> None:
        now = self.clock()
        dt, self.last = max(now - self.last, 0.0), now
        vel_units = 0
        cps = self.rpm_per_unit * 360 / 60 / self.deg_per_count  # counts per second per speed unit
        if self._get("torque"):
            if self.protocol == 1:
                lo, hi = self._get("cw_limit"), self._get("ccw_limit")
                goal = min(max(self._get("goal_position"), lo), hi)
                speed = self._get("moving_speed") & 0x3FF or 1023
                step = speed * cps * dt
                d = goal - self.pos
                self.pos = goal if abs(d) <= step else self.pos + step * (1 if d > 0 else -1)
                vel_units = 0 if abs(d) <= step else (speed if d > 0 else 1024 + speed)
            else:
                lo, hi = self._get("min_position"), self._get("max_position")
                if self._get("operating_mode") == 1:
                    v = self._get("goal_velocity", signed=True)
                    self.pos = min(max(self.pos + v * cps * dt, lo), hi)
                    vel_units = v if lo < self.pos < hi else 0
                else:
                    goal = min(max(self._get("goal_position"), lo), hi)
                    step = 200 * cps * dt
                    d = goal - self.pos
                    self.pos = goal if abs(d) <= step else self.pos + step * (1 if d > 0 else -1)
        self._set("present_position", int(round(self.pos)))
        if self.protocol == 1:
            self._set("present_speed", vel_units)
        else:
            self._set("present_velocity", vel_units, signed=True)


def _crc16(data: bytes) -> int:
    """CRC-16 of Dynamixel Protocol 2.0 (polynomial 0x8005, no reflection, initial 0)."""
    crc = 0
    for b in data:
        crc ^= b << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x8005) & 0xFFFF if crc & 0x8000 else (crc << 1) & 0xFFFF
    return crc


def _stuff(params: bytes) -> bytes:
    out, i = bytearray(), 0
    while i < len(params):
        out.append(params[i])
        if i >= 2 and params[i - 2 : i + 1] == b"\xff\xff\xfd":
            out.append(0xFD)
        i += 1
    return bytes(out)


def _unstuff(params: bytes) -> bytes:
    return params.replace(b"\xff\xff\xfd\xfd", b"\xff\xff\xfd")


class _Engine:
    """The servos and the protocol (single-threaded: it runs in the servo process)."""

    def __init__(self, protocol: int, model: str, ids, positions, limits, clock) -> None:
        self.protocol, self.clock = protocol, clock
        self.servos = {i: _Servo(i, model, p, lim, clock) for i, p, lim in zip(ids, positions, limits, strict=True)}
        self.requests = {i: 0 for i in ids}  # instruction packets addressed to each servo
        self.log: list[tuple[int, float, int, int, bytes]] = []  # executed WRITEs: (seq, t, sid, address, data)
        self.packets = 0
        self._dropped: set[int] = set()
        self._lose: dict[int, int] = {}
        self._corrupt: dict[int, int] = {}

    def control(self, op: str, *args):
        """A request from the test process."""
        if op == "value":
            sid, name, signed = args
            s = self.servos[sid]
            s.advance()
            return s._get(name, signed)
        if op == "drop":
            self._dropped.add(args[0])
        elif op == "restore":
            self._dropped.discard(args[0])
        elif op == "lose":
            self._lose[args[0]] = self._lose.get(args[0], 0) + args[1]
        elif op == "corrupt":
            self._corrupt[args[0]] = self._corrupt.get(args[0], 0) + args[1]
        elif op in ("log", "requests", "packets"):
            return getattr(self, op)
        else:  # pragma: no cover - a programming error
            raise ValueError(f"unknown control request {op!r}")
        return None

    def serve(self, master: int, conn) -> None:
        """The servo process: answer packets on the pty and requests on ``conn`` until told to stop."""
        buf = bytearray()
        while True:
            r, _, _ = select.select([master, conn], [], [], 1.0)
            if conn in r:
                try:
                    msg = conn.recv()
                except EOFError:
                    return
                if msg[0] == "stop":
                    conn.send(None)
                    return
                try:
                    conn.send(("ok", self.control(*msg)))
                except Exception as e:  # pragma: no cover - reported to the caller
                    conn.send(("error", repr(e)))
            if master in r:
                try:
                    chunk = os.read(master, 4096)
                except OSError:
                    return
                buf += chunk
                while True:
                    pkt, buf = self._take(buf)
                    if pkt is None:
                        break
                    reply = self._faults(pkt[0], self._handle(*pkt))
                    if reply:
                        os.write(master, reply)

    # ------------------------------------------------------------------ protocol
    def _take(self, buf: bytearray):
        if self.protocol == 1:
            i = buf.find(b"\xff\xff")
            if i < 0 or len(buf) < i + 4:
                return None, buf
            sid, length = buf[i + 2], buf[i + 3]
            end = i + 4 + length
            if len(buf) < end:
                return None, buf
            body = bytes(buf[i + 2 : end - 1])
            if (~sum(body)) & 0xFF != buf[end - 1]:
                return None, buf[end:]  # bad checksum: ignored, as a servo does
            return (sid, body[2], body[3:]), buf[end:]
        i = buf.find(b"\xff\xff\xfd\x00")
        if i < 0 or len(buf) < i + 7:
            return None, buf
        sid = buf[i + 4]
        length = buf[i + 5] | buf[i + 6] << 8
        end = i + 7 + length
        if len(buf) < end:
            return None, buf
        crc = buf[end - 2] | buf[end - 1] << 8
        if _crc16(bytes(buf[i : end - 2])) != crc:
            return None, buf[end:]
        return (sid, buf[i + 7], _unstuff(bytes(buf[i + 8 : end - 2]))), buf[end:]

    def _status(self, sid: int, params: bytes, error: int = 0) -> bytes:
        self.packets += 1
        if self.protocol == 1:
            body = bytes([sid, len(params) + 2, error]) + params
            return b"\xff\xff" + body + bytes([(~sum(body)) & 0xFF])
        p = _stuff(bytes([0x55, error]) + params)
        head = b"\xff\xff\xfd\x00" + bytes([sid]) + (len(p) + 2).to_bytes(2, "little")
        crc = _crc16(head + p)
        return head + p + crc.to_bytes(2, "little")

    def _faults(self, sid: int, reply: bytes | None) -> bytes | None:
        """Apply the injected faults to a status packet of ``sid``."""
        if reply is None or sid not in self.servos:
            return reply
        if self._lose.get(sid, 0) > 0:
            self._lose[sid] -= 1
            return None
        if self._corrupt.get(sid, 0) > 0:
            self._corrupt[sid] -= 1
            return reply[:-1] + bytes([reply[-1] ^ 0x5A])
        return reply

    def _handle(self, sid: int, instr: int, params: bytes) -> bytes | None:
        targets = [i for i in self.servos if i not in self._dropped] if sid == 0xFE else [sid]
        if sid in self.requests:
            self.requests[sid] += 1
        if sid != 0xFE and (sid not in self.servos or sid in self._dropped):
            return None  # nobody answers
        out = b""
        for t in targets:
            s = self.servos[t]
            s.advance()
            if instr == 0x01:  # PING
                if self.protocol == 2:
                    out = self._status(t, bytes([s.table[0], s.table[1], 0x2D]))
                else:
                    out = self._status(t, b"")
            elif instr == 0x02:  # READ
                if self.protocol == 1:
                    a, n = params[0], params[1]
                else:
                    a, n = params[0] | params[1] << 8, params[2] | params[3] << 8
                out = self._status(t, bytes(s.table[a : a + n]))
            elif instr == 0x03:  # WRITE
                a, data = (params[0], params[1:]) if self.protocol == 1 else (params[0] | params[1] << 8, params[2:])
                s.table[a : a + len(data)] = data
                self.log.append((len(self.log), self.clock(), t, a, bytes(data)))
                out = self._status(t, b"")
            else:
                out = self._status(t, b"", error=0x02 if self.protocol == 2 else 0x40)  # instruction error
        return None if sid == 0xFE else out


class VirtualDynamixelBus:
    """Virtual servos behind a pty, in a process of their own. ``port`` is the device path to give the SDK.

    Parameters
    ----------
    protocol : 1 (AX-12 or MX table) or 2 (X-series / MX(2.0) table).
    ids : servo ids.
    positions : initial present positions (counts), one per id (default centre).
    limits : the servos' own (low, high) position limits in counts, one per id (default the full range).
    model : ``"ax12"`` (default for protocol 1) or ``"mx"``; protocol 2 is always ``"x"``.
    clock : the servos' time in seconds (default :func:`time.monotonic`; see :class:`ManualClock`).
    """

    def __init__(self, protocol: int, ids, positions=None, limits=None, model: str | None = None, clock=None) -> None:
        if protocol not in (1, 2):
            raise ValueError(f"protocol must be 1 or 2, got {protocol}")
        model = model or ("ax12" if protocol == 1 else "x")
        if model not in MODELS or MODELS[model][0] != protocol:
            raise ValueError(
                f"model {model!r} does not speak protocol {protocol} "
                f"(models: {', '.join(f'{k} ({v[0]})' for k, v in MODELS.items())})"
            )
        self.protocol, self.model, self.ids = protocol, model, list(ids)
        self.clock = clock or time.monotonic
        full = MODELS[model][2]
        positions = positions or [full // 2 + 1] * len(self.ids)
        limits = limits or [(0, full)] * len(self.ids)
        engine = _Engine(protocol, model, self.ids, positions, limits, self.clock)
        master, slave = os.openpty()
        tty.setraw(slave)
        self.port = os.ttyname(slave)
        self._slave = slave  # held open here: the pty lives while the bus does
        ctx = multiprocessing.get_context("fork")
        self._conn, child = ctx.Pipe()
        self._lock = threading.Lock()
        self._proc = ctx.Process(
            target=engine.serve, args=(master, child), daemon=True, name=f"virtual-dynamixel-{self.port}"
        )
        self._proc.start()
        os.close(master)  # the servo process has it
        child.close()

    def _ask(self, *msg):
        with self._lock:
            if not self._proc.is_alive():
                raise RuntimeError(f"the virtual bus on {self.port} has ended")
            self._conn.send(msg)
            status, value = self._conn.recv()
        if status != "ok":  # pragma: no cover - a programming error in a request
            raise RuntimeError(f"virtual bus request {msg!r} failed: {value}")
        return value

    # state seen from outside (tests)
    def value(self, sid: int, name: str, signed: bool | None = None) -> int:
        """A servo's control-table value by name, now (signed by default for 2.0 positions and velocities)."""
        if sid not in self.ids:
            raise KeyError(f"no virtual servo {sid}; ids are {self.ids}")
        return self._ask("value", sid, name, self._signed(name) if signed is None else signed)

    @property
    def requests(self) -> dict[int, int]:
        """Instruction packets addressed to each servo so far (answered or not)."""
        return self._ask("requests")

    @property
    def log(self) -> list[tuple[int, float, int, int, bytes]]:
        """Every executed WRITE so far: (seq, t, sid, address, data)."""
        return self._ask("log")

    @property
    def packets(self) -> int:
        """Status packets sent so far."""
        return self._ask("packets")

    def _signed(self, name: str) -> bool:
        return self.protocol == 2 and name in _SIGNED

    def writes(self, sid: int | None = None, name: str | None = None) -> list[tuple[int, float, int, str, int]]:
        """The executed WRITEs, in order, as (seq, t, sid, field, value): one row per control-table
        field a write covered whole (a 4-byte write at 30 on protocol 1 gives goal_position and
        moving_speed); only servo ``sid`` and field ``name`` if given."""
        spec = AX12 if self.protocol == 1 else XSERIES
        out = []
        for seq, t, s, a, data in self.log:
            if sid is not None and s != sid:
                continue
            for field, (fa, n) in spec.items():
                if (name is None or field == name) and a <= fa and fa + n <= a + len(data):
                    v = int.from_bytes(data[fa - a : fa - a + n], "little", signed=self._signed(field))
                    out.append((seq, t, s, field, v))
        return out

    # fault injection
    def drop(self, sid: int) -> None:
        """Servo ``sid`` stops answering (and stops executing instructions), as if unplugged."""
        self._ask("drop", sid)

    def restore(self, sid: int) -> None:
        """Servo ``sid`` answers again."""
        self._ask("restore", sid)

    def lose(self, sid: int, n: int = 1) -> None:
        """The next ``n`` status packets of servo ``sid`` are lost (the instructions are executed)."""
        self._ask("lose", sid, int(n))

    def corrupt(self, sid: int, n: int = 1) -> None:
        """The next ``n`` status packets of servo ``sid`` arrive with a bad checksum (1.0) or CRC (2.0)."""
        self._ask("corrupt", sid, int(n))

    def close(self) -> None:
        """Stop the servo process and close the pty (idempotent)."""
        if self._proc is None:
            return
        with self._lock:
            try:
                self._conn.send(("stop",))
                if self._conn.poll(5.0):
                    self._conn.recv()
            except (OSError, EOFError):  # pragma: no cover - already gone
                pass
            self._proc.join(timeout=5.0)
            if self._proc.is_alive():  # pragma: no cover - it did not stop: end it
                self._proc.terminate()
                self._proc.join(timeout=5.0)
            self._conn.close()
            self._proc = None
        try:
            os.close(self._slave)
        except OSError:  # pragma: no cover
            pass

    def __enter__(self) -> VirtualDynamixelBus:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
