"""A Dynamixel servo bus through ``dynamixel-sdk``: Protocol 1.0 (AX-12, MX) and 2.0 (X-series, MX(2.0)).

Velocity commands, in each servo's own speed units, with the joint limits
enforced here (in position counts):

* Protocol 2.0 servos run in velocity mode (operating mode 1), where the
  servo itself does not stop at its position limits. A command that would
  push a joint past its limit is set to zero; given
  ``counts_per_s_per_unit`` (the profile's speed unit in counts per second),
  a command towards a limit is also cropped so that, held for ``horizon_s``
  seconds, it would just reach the limit: the joint approaches the limit
  geometrically and does not overshoot it when commands come at least every
  ``horizon_s``.
* Protocol 1.0 servos (AX-12, MX in joint mode, as brachIOplexus drives the
  Bento Arm) stay in joint mode (their wheel mode forgets the position): a
  velocity ``v`` becomes a goal position at the limit on the side of ``v``
  with moving speed ``|v|`` (one 4-byte write of goal position and moving
  speed), and ``v = 0`` holds the present position (clipped into the limits:
  a joint found outside them is brought back at ``recover_speed``, and a
  command further out is zero). Every goal written lies within the limits,
  so the joint never passes them.

**Timeouts.** The SDK's ``PortHandler`` waits for a status packet for the
packet's transmit time plus ``2 * LATENCY_TIMER + 2`` ms, with a
``LATENCY_TIMER`` of 16 ms fixed for USB adapters (34 ms in all). Here the
port is a subclass of the SDK's ``PortHandler`` whose ``setPacketTimeout``
(the hook the SDK's packet handlers call before every receive) asks for the
transmit time plus ``timeout_ms`` through the SDK's own
``setPacketTimeoutMillis``: the default 34 ms is the SDK's; on a
low-latency adapter (an FTDI with its latency timer at 1 ms, or the virtual
bus) a few ms find a dead servo within a few ms. Measured on the virtual bus
(5 servos, Protocol 2.0, this project's 2-core host, 20 runs each): with
``timeout_ms=3`` the three tries end 10.1 ms (median; 9.9-13.1) after the
read began and the error is raised at 17.1 ms (13.7-18.0), once the others
are stopped; with 5 ms, 16.2 and 22.9 ms; with the SDK's 34 ms, 105 and
141 ms. A timeout must exceed the bus's worst answer: on the virtual bus of
this loaded shared host 5 ms once failed three tries in a row in 20,000
transactions (a false fault); 20 ms gave no retry in 40,000.

**Faults.** A lost or corrupt status packet is retried (``retries``, default
2; :attr:`DynamixelBus.retried` counts the repeats, per servo in
:attr:`DynamixelBus.retried_by_id`); the writes here are idempotent goal
values. A servo that still fails, or answers with an error, is a fault: the
other servos get zero velocity first (protocol 2.0: goal velocity 0; 1.0:
goal = present position), then the torque goes off on every servo (the
failed one last, with one try; the others with the usual retries), the port
is closed, and :class:`DynamixelError` names the servo (id
and joint name), the port and what failed. :meth:`DynamixelBus.close` does
the same safe stop (zero velocity, torque off) and is idempotent.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence

import numpy as np

__all__ = ["DynamixelBus", "DynamixelError", "SDK_TIMEOUT_MS"]

_AX = {"torque": 24, "goal_position": 30, "moving_speed": 32, "present_position": 36, "present_speed": 38}
_X = {
    "operating_mode": 11,
    "torque": 64,
    "goal_velocity": 104,
    "goal_position": 116,
    "present_velocity": 128,
    "present_position": 132,
}

#: the SDK's own status-packet wait beyond the transmit time: 2 * LATENCY_TIMER (16 ms) + 2 ms
SDK_TIMEOUT_MS = 34.0


class DynamixelError(RuntimeError):
    """A servo did not answer, or answered with an error (the bus has been stopped and its torque switched off).

    Attributes: ``sid`` (servo id or None), ``joint`` (its name or None), ``port``, ``what`` (the transaction).
    """

    def __init__(
        self, message: str, sid: int | None = None, joint: str | None = None, port: str = "", what: str = ""
    ) -> None:
        super().__init__(message)
        self.sid, self.joint, self.port, self.what = sid, joint, port, what


@functools.lru_cache(maxsize=1)
def _port_class():
    import dynamixel_sdk as dxl

    class TimedPortHandler(dxl.PortHandler):
        """The SDK's PortHandler waiting ``timeout_ms`` (ms) beyond a status packet's transmit time."""

        timeout_ms = SDK_TIMEOUT_MS

        def setPacketTimeout(self, packet_length):  # noqa: N802 - the SDK's name
            self.setPacketTimeoutMillis(self.tx_time_per_byte * packet_length + self.timeout_ms)

    return TimedPortHandler


class DynamixelBus:
    """Servos ``ids`` on ``port`` (e.g. /dev/ttyUSB0) speaking ``protocol`` 1.0 or 2.0.

    Parameters
    ----------
    limits : per servo (low, high) position limits in counts (default: the full range).
    max_speed : largest velocity command magnitude (servo speed units).
    names : joint name per servo (for messages).
    retries : how many times a transaction whose status packet was lost or
        corrupt is repeated before it counts as a fault.
    timeout_ms : how long (ms) to wait for a status packet beyond its
        transmit time (34 ms: the SDK's default).
    counts_per_s_per_unit : position counts per second per speed unit, for
        cropping Protocol 2.0 commands near a limit (None: gate only at the limit).
    horizon_s : the longest expected time (s) between velocity commands, for that cropping.
    recover_speed : Protocol 1.0 moving speed (units) bringing back a joint found outside its limits.
    """

    def __init__(
        self,
        port: str,
        protocol: float,
        ids: Sequence[int],
        *,
        baudrate: int = 1_000_000,
        limits: Sequence[tuple[int, int]] | None = None,
        max_speed: int = 1023,
        names: Sequence[str] | None = None,
        retries: int = 2,
        timeout_ms: float = SDK_TIMEOUT_MS,
        counts_per_s_per_unit: float | None = None,
        horizon_s: float = 0.02,
        recover_speed: int = 20,
    ) -> None:
        if protocol not in (1, 1.0, 2, 2.0):
            raise ValueError(f"protocol must be 1.0 or 2.0, got {protocol}")
        self.port_name, self.protocol, self.ids = port, float(protocol), [int(i) for i in ids]
        if not self.ids or len(set(self.ids)) != len(self.ids) or not all(0 <= i <= 252 for i in self.ids):
            raise ValueError(f"ids must be distinct servo ids in 0..252, got {list(ids)}")
        self.names = list(names) if names is not None else [f"servo{i}" for i in self.ids]
        if len(self.names) != len(self.ids):
            raise ValueError(f"one name per servo: {len(self.ids)} ids but names {self.names}")
        full = 1023 if self.protocol == 1.0 else 4095
        self.limits = np.array(limits if limits is not None else [(0, full)] * len(self.ids), dtype=np.int64)
        if (
            self.limits.shape != (len(self.ids), 2)
            or (self.limits[:, 0] >= self.limits[:, 1]).any()
            or (self.limits < 0).any()
            or (self.protocol == 1.0 and (self.limits > 4095).any())
        ):
            raise ValueError(f"limits must be one (low, high) count pair per servo with 0 <= low < high, got {limits}")
        if not 1 <= int(max_speed) <= 1023:
            raise ValueError(f"max_speed must be in 1..1023 speed units, got {max_speed}")
        if not timeout_ms > 0 or retries < 0 or not horizon_s > 0:
            raise ValueError(
                f"timeout_ms and horizon_s must be > 0 and retries >= 0, got {timeout_ms}, {horizon_s}, {retries}"
            )
        if counts_per_s_per_unit is not None and not counts_per_s_per_unit > 0:
            raise ValueError(f"counts_per_s_per_unit must be > 0, got {counts_per_s_per_unit}")
        self.max_speed, self.baudrate = int(max_speed), int(baudrate)
        self.retries, self.retried = int(retries), 0
        self.retried_by_id = {i: 0 for i in self.ids}
        self._timeout_ms, self.horizon_s = float(timeout_ms), float(horizon_s)
        self.counts_per_s_per_unit = counts_per_s_per_unit
        self.recover_speed = int(np.clip(recover_speed, 1, self.max_speed))
        self.faulted: DynamixelError | None = None
        self._port = self._pk = None
        self._mode: int | None = None

    # ------------------------------------------------------------------ connection
    @property
    def timeout_ms(self) -> float:
        """Status-packet timeout (ms) beyond the transmit time; may be changed while the bus is open."""
        return self._timeout_ms

    @timeout_ms.setter
    def timeout_ms(self, value: float) -> None:
        if not value > 0:
            raise ValueError(f"timeout_ms must be > 0, got {value}")
        self._timeout_ms = float(value)
        if self._port is not None:
            self._port.timeout_ms = self._timeout_ms

    @property
    def is_open(self) -> bool:
        return self._port is not None

    def open(self) -> DynamixelBus:
        """Open the port, ping every servo, switch the torque on (2.0: in velocity mode); returns self."""
        import dynamixel_sdk as dxl

        if self._port is not None:
            return self
        self._dxl = dxl
        port = _port_class()(self.port_name)
        port.timeout_ms = self.timeout_ms
        self._pk = dxl.PacketHandler(self.protocol)
        try:
            opened = port.openPort()
        except Exception as e:  # pyserial raises on a missing device
            raise DynamixelError(f"cannot open {self.port_name}: {e}", port=self.port_name, what="open") from e
        if not opened:
            raise DynamixelError(f"cannot open {self.port_name}", port=self.port_name, what="open")
        if not port.setBaudRate(self.baudrate):
            port.closePort()
            raise DynamixelError(
                f"cannot set {self.baudrate} baud on {self.port_name}", port=self.port_name, what="baud rate"
            )
        self._port = port
        self.faulted = None
        for i in self.ids:
            _, res, err = self._transact(i, lambda i=i: self._pk.ping(self._port, i))
            self._check(i, "ping", res, err)
        if self.protocol == 2.0:
            self._mode = None
            self._set_mode(1)  # velocity control (switches the torque on)
        else:
            for i in self.ids:
                self._w(1, i, _AX["torque"], 1)
        return self

    def close(self) -> None:
        """Zero velocity, then torque off on every servo, then close the port. Idempotent."""
        if self._port is None:
            return
        try:
            self._safe_stop(skip=None)
        finally:
            self._port.closePort()
            self._port = None

    def __enter__(self) -> DynamixelBus:
        return self.open()

    def __exit__(self, *exc) -> None:
        self.close()

    def _name(self, sid: int) -> str:
        return self.names[self.ids.index(sid)] if sid in self.ids else f"servo{sid}"

    # ------------------------------------------------------------------ faults
    def _try(self, call, tries: int):
        """Up to ``tries`` tries of a transaction, no fault (for stopping): its output, or None if all failed."""
        for _ in range(tries):
            try:
                out = call()
            except Exception:  # pragma: no cover - the port may be gone
                return None
            if out[-2] == self._dxl.COMM_SUCCESS and not out[-1]:
                return out
        return None

    def _safe_stop(self, skip: int | None) -> None:
        """Zero velocity on every servo but ``skip``, then torque off on every servo, ``skip`` last.

        The answering servos get the usual retries; ``skip`` (the one that failed) one try.
        """
        pk, port, n = self._pk, self._port, self.retries + 1
        for k, i in enumerate(self.ids):
            if i == skip:
                continue
            if self.protocol == 2.0 and self._mode != 3:
                self._try(lambda i=i: pk.write4ByteTxRx(port, i, _X["goal_velocity"], 0), n)
            elif self.protocol == 2.0:
                out = self._try(lambda i=i: pk.read4ByteTxRx(port, i, _X["present_position"]), n)
                if out is not None:
                    goal = int(np.clip(_signed(out[0], 4), *self.limits[k]))
                    self._try(lambda i=i, g=goal: pk.write4ByteTxRx(port, i, _X["goal_position"], g), n)
            else:
                out = self._try(lambda i=i: pk.read2ByteTxRx(port, i, _AX["present_position"]), n)
                if out is not None:
                    goal = int(np.clip(out[0], *self.limits[k]))
                    self._try(lambda i=i, g=goal: pk.write2ByteTxRx(port, i, _AX["goal_position"], g), n)
        addr = _X["torque"] if self.protocol == 2.0 else _AX["torque"]
        for i in self.ids:
            if i != skip:
                self._try(lambda i=i: pk.write1ByteTxRx(port, i, addr, 0), n)
        if skip in self.ids:
            self._try(lambda: pk.write1ByteTxRx(port, skip, addr, 0), 1)

    def _check(self, sid: int, what: str, res: int, err: int) -> None:
        if res == self._dxl.COMM_SUCCESS and not err:
            return
        if res != self._dxl.COMM_SUCCESS:
            msg = f"{self._pk.getTxRxResult(res)} (after {self.retries + 1} tries, {self.timeout_ms:g} ms each)"
        else:
            msg = f"the servo reported {self._pk.getRxPacketError(err)}"
        name = self._name(sid)
        error = DynamixelError(
            f"servo {sid} ({name}) on {self.port_name}: {what} failed: {msg}; the other servos "
            "were given zero velocity and every servo's torque switched off",
            sid=sid,
            joint=name,
            port=self.port_name,
            what=what,
        )
        self.faulted = error
        try:
            self._safe_stop(skip=sid)
        finally:
            self._port.closePort()
            self._port = None
        raise error

    def _transact(self, sid: int, call):
        """Run an SDK transaction, retrying a lost or corrupt status packet (``retries`` times)."""
        for attempt in range(self.retries + 1):
            out = call()
            res = out[-2]
            if res not in (self._dxl.COMM_RX_TIMEOUT, self._dxl.COMM_RX_CORRUPT) or attempt == self.retries:
                return out
            self.retried += 1
            self.retried_by_id[sid] = self.retried_by_id.get(sid, 0) + 1

    def _w(self, size: int, sid: int, addr: int, value: int) -> None:
        fn = {1: self._pk.write1ByteTxRx, 2: self._pk.write2ByteTxRx, 4: self._pk.write4ByteTxRx}[size]
        res, err = self._transact(sid, lambda: fn(self._port, sid, addr, int(value) & ((1 << (8 * size)) - 1)))
        self._check(sid, f"write of address {addr}", res, err)

    def _r(self, size: int, sid: int, addr: int, signed: bool = False) -> int:
        fn = {1: self._pk.read1ByteTxRx, 2: self._pk.read2ByteTxRx, 4: self._pk.read4ByteTxRx}[size]
        value, res, err = self._transact(sid, lambda: fn(self._port, sid, addr))
        self._check(sid, f"read of address {addr}", res, err)
        return _signed(value, size) if signed else int(value)

    def _read_block(self, sid: int, addr: int, length: int) -> bytes:
        data, res, err = self._transact(sid, lambda: self._pk.readTxRx(self._port, sid, addr, length))
        self._check(sid, f"read of {length} bytes at address {addr}", res, err)
        return bytes(data)

    def _set_mode(self, mode: int) -> None:
        """Protocol 2.0 operating mode (1 velocity, 3 position); the mode changes only with torque off."""
        if self._mode == mode:
            return
        for i in self.ids:
            self._w(1, i, _X["torque"], 0)
            self._w(1, i, _X["operating_mode"], mode)
            self._w(1, i, _X["torque"], 1)
        self._mode = mode

    def _need_open(self) -> None:
        if self._port is None:
            why = f" (it stopped on a fault: {self.faulted})" if self.faulted is not None else ""
            raise DynamixelError(f"the bus on {self.port_name} is not open{why}", port=self.port_name)

    # ------------------------------------------------------------------ I/O
    def read_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Present positions (counts) and velocities (speed units, signed): one read per servo."""
        self._need_open()
        pos, vel = np.zeros(len(self.ids), np.int64), np.zeros(len(self.ids), np.int64)
        for k, i in enumerate(self.ids):
            if self.protocol == 2.0:
                b = self._read_block(i, _X["present_velocity"], 8)
                vel[k] = int.from_bytes(b[0:4], "little", signed=True)
                pos[k] = int.from_bytes(b[4:8], "little", signed=True)
            else:
                b = self._read_block(i, _AX["present_position"], 4)
                pos[k] = int.from_bytes(b[0:2], "little")
                raw = int.from_bytes(b[2:4], "little")
                vel[k] = -(raw - 1024) if raw >= 1024 else raw  # bit 10 is the CW (decreasing) direction
        return pos, vel

    def read_positions(self) -> np.ndarray:
        """Present positions (counts)."""
        self._need_open()
        a, n = (_X["present_position"], 4) if self.protocol == 2.0 else (_AX["present_position"], 2)
        return np.array([self._r(n, i, a, signed=self.protocol == 2.0) for i in self.ids], dtype=np.int64)

    def read_velocities(self) -> np.ndarray:
        """Present velocities (servo units, signed)."""
        return self.read_state()[1]

    def crop(self, velocity: Sequence[float], positions: np.ndarray) -> np.ndarray:
        """What :meth:`write_velocities` sends for ``velocity`` (units) with the joints at ``positions`` (counts)."""
        v = np.asarray(velocity, dtype=np.float64)
        if v.shape != (len(self.ids),) or not np.isfinite(v).all():
            raise ValueError(
                f"velocity must be {len(self.ids)} finite numbers (one per servo {self.ids}), got {velocity!r}"
            )
        v = np.clip(np.round(v), -self.max_speed, self.max_speed).astype(np.int64)
        lo, hi = self.limits[:, 0], self.limits[:, 1]
        pos = np.asarray(positions, dtype=np.int64)
        v = np.where(((pos >= hi) & (v > 0)) | ((pos <= lo) & (v < 0)), 0, v)  # at or past a limit: not further
        if self.protocol == 1.0 or self.counts_per_s_per_unit is None:
            return v  # (1.0: the goal positions, at the limits, do the rest)
        reach = self.counts_per_s_per_unit * self.horizon_s  # counts moved per unit within the horizon
        up = np.maximum(np.floor((hi - pos) / reach), 0).astype(np.int64)
        down = np.minimum(np.ceil((lo - pos) / reach), 0).astype(np.int64)
        return np.clip(v, down, up)

    def write_velocities(self, velocity: Sequence[float], positions: Sequence[int] | None = None) -> np.ndarray:
        """Command velocities (servo units); returns what was sent after the limits were enforced.

        ``positions`` (counts) are the joints' present positions if just read
        (default: read them now).
        """
        self._need_open()
        pos = self.read_positions() if positions is None else np.asarray(positions, dtype=np.int64)
        v = self.crop(velocity, pos)
        if self.protocol == 2.0:
            self._set_mode(1)
            for i, val in zip(self.ids, v, strict=True):
                self._w(4, i, _X["goal_velocity"], int(val))
            return v
        for k, (i, val) in enumerate(zip(self.ids, v, strict=True)):
            lo, hi = (int(x) for x in self.limits[k])
            if val == 0:
                goal = min(max(int(pos[k]), lo), hi)
                if goal == pos[k]:
                    self._w(2, i, _AX["goal_position"], goal)
                else:  # outside its limits: back in, slowly
                    self._w(4, i, _AX["goal_position"], goal | self.recover_speed << 16)
            else:  # goal position and moving speed in one write (addresses 30-33)
                self._w(4, i, _AX["goal_position"], (hi if val > 0 else lo) | int(abs(val)) << 16)
        return v

    def stop(self) -> None:
        """Zero velocity on every servo (2.0 position mode, or 1.0: hold the present position)."""
        self._need_open()
        if self.protocol == 2.0 and self._mode == 1:
            for i in self.ids:
                self._w(4, i, _X["goal_velocity"], 0)
        elif self.protocol == 2.0:
            self.write_positions(self.read_positions())
        else:
            self.write_velocities(np.zeros(len(self.ids)))

    def write_positions(self, counts: Sequence[float]) -> np.ndarray:
        """Goal positions (counts), clipped into the limits; returns what was sent."""
        self._need_open()
        c = np.asarray(counts, dtype=np.float64)
        if c.shape != (len(self.ids),) or not np.isfinite(c).all():
            raise ValueError(f"positions must be {len(self.ids)} finite numbers, got {counts!r}")
        c = np.clip(np.round(c), self.limits[:, 0], self.limits[:, 1]).astype(np.int64)
        if self.protocol == 2.0:
            self._set_mode(3)
            for i, val in zip(self.ids, c, strict=True):
                self._w(4, i, _X["goal_position"], int(val))
        else:
            for i, val in zip(self.ids, c, strict=True):
                self._w(2, i, _AX["goal_position"], int(val))
        return c


def _signed(value: int, size: int) -> int:
    value = int(value)
    return value - (1 << (8 * size)) if value >= 1 << (8 * size - 1) else value
