"""A virtual Dynamixel bus on a pseudo-terminal: servos that answer the real protocol.

For testing a configuration, or the bus driver, without hardware: the
servos live in a thread behind a pty, and ``dynamixel-sdk`` talks to the
pty's device exactly as to a USB adapter, so its real packets are exercised.

Supported: Protocol 1.0 with the AX-12 control table and Protocol 2.0 with
the X-series / MX(2.0) table (the Bento Arm's servos); the PING, READ and
WRITE instructions, status packets with checksums (1.0) or CRC-16 and byte
stuffing (2.0). Motion is simulated: AX-12 joint mode moves towards the goal
position at the moving speed (0.111 rpm per unit; 0 means full speed);
X-series velocity mode (operating mode 1) turns at the goal velocity
(0.229 rpm per unit) within the position limits, and position mode (3)
moves to the goal position. With torque off a servo does not move.
"""

from __future__ import annotations

import os
import select
import threading
import time
import tty

__all__ = ["VirtualDynamixelBus", "AX12", "XSERIES"]

# control-table addresses used here: (address, size)
AX12 = {"model": (0, 2), "id": (3, 1), "cw_limit": (6, 2), "ccw_limit": (8, 2), "torque": (24, 1),
        "goal_position": (30, 2), "moving_speed": (32, 2), "present_position": (36, 2), "present_speed": (38, 2)}
XSERIES = {"model": (0, 2), "id": (7, 1), "operating_mode": (11, 1), "max_position": (48, 4), "min_position": (52, 4),
           "torque": (64, 1), "goal_velocity": (104, 4), "goal_position": (116, 4), "present_velocity": (128, 4),
           "present_position": (132, 4)}


class _Servo:
    def __init__(self, sid: int, protocol: int, position: int, limits: tuple[int, int]) -> None:
        self.protocol, self.id = protocol, sid
        self.table = bytearray(256 if protocol == 1 else 512)
        self.t = self.table
        if protocol == 1:
            self._set("model", 12)
            self._set("cw_limit", limits[0])
            self._set("ccw_limit", limits[1])
        else:
            self._set("model", 1020)
            self._set("operating_mode", 3)
            self._set("min_position", limits[0])
            self._set("max_position", limits[1])
        self._set("id", sid)
        self._set("present_position", position)
        self._set("goal_position", position)
        self.pos = float(position)
        self.last = time.monotonic()

    @property
    def spec(self):
        return AX12 if self.protocol == 1 else XSERIES

    def _get(self, name: str, signed: bool = False) -> int:
        a, n = self.spec[name]
        return int.from_bytes(self.table[a:a + n], "little", signed=signed)

    def _set(self, name: str, value: int, signed: bool = False) -> None:
        a, n = self.spec[name]
        self.table[a:a + n] = int(value).to_bytes(n, "little", signed=signed)

    def advance(self) -> None:
        now = time.monotonic()
        dt, self.last = now - self.last, now
        vel_units = 0
        if self._get("torque"):
            if self.protocol == 1:
                lo, hi = self._get("cw_limit"), self._get("ccw_limit")
                goal = min(max(self._get("goal_position"), lo), hi)
                speed = self._get("moving_speed") & 0x3FF or 1023
                # 0.111 rpm per speed unit, 1024 position units per 300 degrees
                step = speed * 0.111 * 360 / 60 / (300 / 1024) * dt
                d = goal - self.pos
                self.pos = goal if abs(d) <= step else self.pos + step * (1 if d > 0 else -1)
                vel_units = 0 if abs(d) <= step else (speed if d > 0 else 1024 + speed)
            else:
                lo, hi = self._get("min_position"), self._get("max_position")
                if self._get("operating_mode") == 1:
                    v = self._get("goal_velocity", signed=True)
                    self.pos = min(max(self.pos + v * 0.229 * 4096 / 60 * dt, lo), hi)
                    vel_units = v if lo < self.pos < hi else 0
                else:
                    goal = min(max(self._get("goal_position"), lo), hi)
                    step = 200 * 0.229 * 4096 / 60 * dt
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
        if i >= 2 and params[i - 2:i + 1] == b"\xff\xff\xfd":
            out.append(0xFD)
        i += 1
    return bytes(out)


def _unstuff(params: bytes) -> bytes:
    return params.replace(b"\xff\xff\xfd\xfd", b"\xff\xff\xfd")


class VirtualDynamixelBus:
    """Virtual servos behind a pty. ``port`` is the device path to give the SDK.

    Parameters
    ----------
    protocol : 1 (AX-12 table) or 2 (X-series table).
    ids : servo ids.
    positions : initial present positions (counts), one per id (default centre).
    limits : (low, high) position limits in counts, one per id.
    """

    def __init__(self, protocol: int, ids, positions=None, limits=None) -> None:
        if protocol not in (1, 2):
            raise ValueError(f"protocol must be 1 or 2, got {protocol}")
        self.protocol = protocol
        full = 1023 if protocol == 1 else 4095
        positions = positions or [full // 2 + 1] * len(ids)
        limits = limits or [(0, full)] * len(ids)
        self.servos = {i: _Servo(i, protocol, p, lim) for i, p, lim in zip(ids, positions, limits, strict=True)}
        self.master, slave = os.openpty()
        tty.setraw(slave)
        self.port = os.ttyname(slave)
        self._slave = slave
        self._stop = threading.Event()
        self.packets = 0
        self._thread = threading.Thread(target=self._serve, daemon=True)
        self._thread.start()

    # state seen from outside (tests)
    def value(self, sid: int, name: str, signed: bool = False) -> int:
        s = self.servos[sid]
        s.advance()
        return s._get(name, signed)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        for fd in (self.master, self._slave):
            try:
                os.close(fd)
            except OSError:
                pass

    def __enter__(self) -> VirtualDynamixelBus:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ------------------------------------------------------------------ protocol
    def _serve(self) -> None:
        buf = bytearray()
        while not self._stop.is_set():
            r, _, _ = select.select([self.master], [], [], 0.05)
            if not r:
                continue
            try:
                chunk = os.read(self.master, 4096)
            except OSError:
                return
            buf += chunk
            while True:
                pkt, buf = self._take(buf)
                if pkt is None:
                    break
                reply = self._handle(*pkt)
                if reply:
                    os.write(self.master, reply)

    def _take(self, buf: bytearray):
        if self.protocol == 1:
            i = buf.find(b"\xff\xff")
            if i < 0 or len(buf) < i + 4:
                return None, buf
            sid, length = buf[i + 2], buf[i + 3]
            end = i + 4 + length
            if len(buf) < end:
                return None, buf
            body = bytes(buf[i + 2:end - 1])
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
        if _crc16(bytes(buf[i:end - 2])) != crc:
            return None, buf[end:]
        return (sid, buf[i + 7], _unstuff(bytes(buf[i + 8:end - 2]))), buf[end:]

    def _status(self, sid: int, params: bytes, error: int = 0) -> bytes:
        self.packets += 1
        if self.protocol == 1:
            body = bytes([sid, len(params) + 2, error]) + params
            return b"\xff\xff" + body + bytes([(~sum(body)) & 0xFF])
        p = _stuff(bytes([0x55, error]) + params)
        head = b"\xff\xff\xfd\x00" + bytes([sid]) + (len(p) + 2).to_bytes(2, "little")
        crc = _crc16(head + p)
        return head + p + crc.to_bytes(2, "little")

    def _handle(self, sid: int, instr: int, params: bytes) -> bytes | None:
        targets = list(self.servos) if sid in (0xFE,) else [sid]
        if sid != 0xFE and sid not in self.servos:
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
                out = self._status(t, bytes(s.table[a:a + n]))
            elif instr == 0x03:  # WRITE
                a, data = (params[0], params[1:]) if self.protocol == 1 else (params[0] | params[1] << 8, params[2:])
                s.table[a:a + len(data)] = data
                out = self._status(t, b"")
            else:
                out = self._status(t, b"", error=0x02 if self.protocol == 2 else 0x40)  # instruction error
        return None if sid == 0xFE else out
