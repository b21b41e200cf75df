"""A Dynamixel servo bus through ``dynamixel-sdk``: Protocol 1.0 (AX-12) and 2.0 (X / MX(2.0), the Bento Arm).

Velocity commands, in each servo's own speed units, with the joint limits
enforced here (in position counts):

* Protocol 2.0 servos run in velocity mode (operating mode 1); a command
  that would push a joint past its limit is set to zero.
* AX-12 servos stay in joint mode (their wheel mode forgets the position):
  a velocity ``v`` becomes a goal position at the limit on the side of ``v``
  with moving speed ``|v|`` (0.111 rpm per unit), and ``v = 0`` holds the
  present position. The joint never passes its limits.

Torque is switched off on :meth:`DynamixelBus.close` (also on leaving a
``with`` block) and on any communication fault, which raises
:class:`DynamixelError` naming the servo and what the SDK reported. A lost
or corrupt status packet is first retried (``retries``, default 2), as
buses drop one now and then; a servo that keeps failing is a fault.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["DynamixelBus", "DynamixelError"]

_AX = {"torque": 24, "goal_position": 30, "moving_speed": 32, "present_position": 36, "present_speed": 38}
_X = {"operating_mode": 11, "torque": 64, "goal_velocity": 104, "goal_position": 116, "present_velocity": 128,
      "present_position": 132}


class DynamixelError(RuntimeError):
    """A servo did not answer, or answered with an error (torque has been switched off)."""


class DynamixelBus:
    """Servos ``ids`` on ``port`` (e.g. /dev/ttyUSB0) speaking ``protocol`` 1.0 or 2.0.

    Parameters
    ----------
    limits : per servo (low, high) position limits in counts (default: the full range).
    max_speed : largest velocity command magnitude (servo units).
    retries : how many times a transaction whose status packet was lost or
        corrupt is repeated before it counts as a fault (writes here are
        idempotent goal values; :attr:`retried` counts the repeats).
    """

    def __init__(self, port: str, protocol: float, ids: Sequence[int], *, baudrate: int = 1_000_000,
                 limits: Sequence[tuple[int, int]] | None = None, max_speed: int = 1023,
                 names: Sequence[str] | None = None, retries: int = 2) -> None:
        if protocol not in (1, 1.0, 2, 2.0):
            raise ValueError(f"protocol must be 1.0 or 2.0, got {protocol}")
        self.port_name, self.protocol, self.ids = port, float(protocol), list(ids)
        self.names = list(names) if names is not None else [f"servo{i}" for i in self.ids]
        full = 1023 if self.protocol == 1.0 else 4095
        self.limits = np.array(limits if limits is not None else [(0, full)] * len(self.ids), dtype=np.int64)
        if self.limits.shape != (len(self.ids), 2) or (self.limits[:, 0] >= self.limits[:, 1]).any():
            raise ValueError(f"limits must be one (low, high) pair per servo with low < high, got {limits}")
        self.max_speed, self.baudrate = int(max_speed), int(baudrate)
        self.retries, self.retried = int(retries), 0
        self._port = self._pk = None
        self._mode: int | None = None

    # ------------------------------------------------------------------ connection
    def open(self) -> DynamixelBus:
        import dynamixel_sdk as dxl

        self._dxl = dxl
        self._port = dxl.PortHandler(self.port_name)
        self._pk = dxl.PacketHandler(self.protocol)
        if not self._port.openPort():
            raise DynamixelError(f"cannot open {self.port_name}")
        if not self._port.setBaudRate(self.baudrate):
            self._port.closePort()
            raise DynamixelError(f"cannot set {self.baudrate} baud on {self.port_name}")
        try:
            for i in self.ids:
                _, res, err = self._pk.ping(self._port, i)
                self._check(i, "ping", res, err)
            if self.protocol == 2.0:
                self._mode = None
                self._set_mode(1)  # velocity control (switches the torque on)
            else:
                for i in self.ids:
                    self._w(1, i, _AX["torque"], 1)
        except DynamixelError:
            self.close()
            raise
        return self

    def close(self) -> None:
        """Torque off on every servo (best effort), then close the port."""
        if self._port is None:
            return
        addr = _X["torque"] if self.protocol == 2.0 else _AX["torque"]
        for i in self.ids:
            try:
                self._pk.write1ByteTxRx(self._port, i, addr, 0)
            except Exception:  # pragma: no cover - the bus may be gone
                pass
        self._port.closePort()
        self._port = None

    def __enter__(self) -> DynamixelBus:
        return self.open()

    def __exit__(self, *exc) -> None:
        self.close()

    def _check(self, sid: int, what: str, res: int, err: int) -> None:
        if res != self._dxl.COMM_SUCCESS or err:
            msg = self._pk.getTxRxResult(res) if res != self._dxl.COMM_SUCCESS else self._pk.getRxPacketError(err)
            name = self.names[self.ids.index(sid)] if sid in self.ids else sid
            try:
                self.close()
            finally:
                raise DynamixelError(f"servo {sid} ({name}) on {self.port_name}: {what} failed: {msg}; torque off")

    def _transact(self, call):
        """Run an SDK transaction, retrying a lost or corrupt status packet (``retries`` times)."""
        for attempt in range(self.retries + 1):
            out = call()
            res = out[-2]
            if res not in (self._dxl.COMM_RX_TIMEOUT, self._dxl.COMM_RX_CORRUPT) or attempt == self.retries:
                return out
            self.retried += 1

    def _w(self, size: int, sid: int, addr: int, value: int) -> None:
        fn = {1: self._pk.write1ByteTxRx, 2: self._pk.write2ByteTxRx, 4: self._pk.write4ByteTxRx}[size]
        res, err = self._transact(lambda: fn(self._port, sid, addr, int(value) & ((1 << (8 * size)) - 1)))
        self._check(sid, f"write of address {addr}", res, err)

    def _r(self, size: int, sid: int, addr: int, signed: bool = False) -> int:
        fn = {1: self._pk.read1ByteTxRx, 2: self._pk.read2ByteTxRx, 4: self._pk.read4ByteTxRx}[size]
        value, res, err = self._transact(lambda: fn(self._port, sid, addr))
        self._check(sid, f"read of address {addr}", res, err)
        if signed and value >= 1 << (8 * size - 1):
            value -= 1 << (8 * size)
        return int(value)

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
            raise DynamixelError(f"the bus on {self.port_name} is not open")

    # ------------------------------------------------------------------ I/O
    def read_positions(self) -> np.ndarray:
        """Present positions (counts)."""
        self._need_open()
        a, n = (_X["present_position"], 4) if self.protocol == 2.0 else (_AX["present_position"], 2)
        return np.array([self._r(n, i, a, signed=self.protocol == 2.0) for i in self.ids])

    def read_velocities(self) -> np.ndarray:
        """Present velocities (servo units, signed)."""
        self._need_open()
        if self.protocol == 2.0:
            return np.array([self._r(4, i, _X["present_velocity"], signed=True) for i in self.ids])
        raw = np.array([self._r(2, i, _AX["present_speed"]) for i in self.ids])
        return np.where(raw >= 1024, -(raw - 1024), raw)  # bit 10 is the CW direction

    def write_velocities(self, velocity: Sequence[float]) -> np.ndarray:
        """Command velocities (servo units); returns what was sent after the limits were enforced."""
        self._need_open()
        v = np.asarray(velocity, dtype=np.float64)
        if v.shape != (len(self.ids),) or not np.isfinite(v).all():
            raise ValueError(f"velocity must be {len(self.ids)} finite numbers, got {velocity!r}")
        v = np.clip(np.round(v), -self.max_speed, self.max_speed).astype(np.int64)
        pos = self.read_positions()
        if self.protocol == 2.0:
            self._set_mode(1)
            v = np.where(((pos >= self.limits[:, 1]) & (v > 0)) | ((pos <= self.limits[:, 0]) & (v < 0)), 0, v)
            for i, val in zip(self.ids, v, strict=True):
                self._w(4, i, _X["goal_velocity"], int(val))
        else:
            for k, (i, val) in enumerate(zip(self.ids, v, strict=True)):
                if val == 0:
                    self._w(2, i, _AX["goal_position"], int(pos[k]))
                else:
                    self._w(2, i, _AX["moving_speed"], int(abs(val)))
                    self._w(2, i, _AX["goal_position"], int(self.limits[k, 1] if val > 0 else self.limits[k, 0]))
        return v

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
