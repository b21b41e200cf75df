"""Which servos answer on a Dynamixel bus: their ids, models, position limits and positions (``myolearn arm ping``).

It only reads: a ping and reads of each servo's model, position limits and
present position. Nothing is written, so the torque stays as it was (off on
a bus just powered) and nothing moves. The registers (Dynamixel e-manuals):

============  =======================  ==========================  ================
protocol      limits (low, high)       present position            sizes
============  =======================  ==========================  ================
1.0 (AX, MX)  CW 6, CCW 8 angle limit  36                          2 bytes each
2.0 (X, MX2)  Min 52, Max 48           132 (signed)                4 bytes each
============  =======================  ==========================  ================
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from .dynamixel_wire import _port_class, _signed

__all__ = ["ServoInfo", "ping_servos", "MODEL_NAMES"]

#: model numbers (the control table's address 0) of the servos the arms use and their neighbours
MODEL_NAMES = {
    12: "AX-12A",
    18: "AX-18A",
    300: "AX-12W",
    29: "MX-28",
    310: "MX-64",
    320: "MX-106",
    30: "MX-28 (2.0)",
    311: "MX-64 (2.0)",
    321: "MX-106 (2.0)",
    350: "XL-320",
    1060: "XL430-W250",
    1000: "XH430-W350",
    1010: "XH430-W210",
    1020: "XM430-W350",
    1030: "XM430-W210",
    1120: "XM540-W270",
    1130: "XM540-W150",
}
_REGISTERS = {1: ((6, 8, 36), 2), 2: ((52, 48, 132), 4)}


@dataclass(frozen=True)
class ServoInfo:
    """One servo that answered: ``id``, ``model_number`` and its ``model`` name, its own position ``limits``
    (low, high, counts) and ``position`` (counts)."""

    id: int
    model_number: int
    model: str
    limits: tuple[int, int]
    position: int


def ping_servos(
    port: str,
    protocol: int,
    ids: Iterable[int],
    baudrate: int = 1_000_000,
    timeout_ms: float = 10.0,
    retries: int = 2,
) -> dict[int, ServoInfo | None]:
    """Ping each id on ``port`` (a device path) and read what answered; None for an id that did not answer.

    ``timeout_ms``: ms to wait for a status packet beyond its transmit time; each ping or read is tried
    ``1 + retries`` times before the servo counts as not answering (a noisy bus loses a packet now and then).

    Raises ``ValueError`` for a protocol other than 1 or 2 or an id outside 0-252, and ``OSError`` naming the
    port when it cannot be opened or set to ``baudrate``.
    """
    import dynamixel_sdk as dxl

    if protocol not in (1, 2):
        raise ValueError(f"protocol must be 1 or 2, got {protocol!r}")
    ids = [int(i) for i in ids]
    bad = [i for i in ids if not 0 <= i <= 252]
    if bad:
        raise ValueError(f"servo ids are 0-252, got {bad}")
    handler = _port_class()(port)
    handler.timeout_ms = float(timeout_ms)
    try:
        opened = handler.openPort()
    except OSError as e:  # pyserial's SerialException: no such device, no permission
        raise OSError(f"cannot open the port {port}: {e.strerror or e}") from None
    if not opened:
        raise OSError(f"cannot open the port {port}")
    try:
        if not handler.setBaudRate(int(baudrate)):
            raise OSError(f"cannot set the port {port} to {baudrate} bit/s")
        pk = dxl.PacketHandler(float(protocol))
        (lo_at, hi_at, pos_at), size = _REGISTERS[protocol]
        read = pk.read2ByteTxRx if size == 2 else pk.read4ByteTxRx

        def tried(f, *a):
            for _ in range(1 + max(0, int(retries))):
                got = f(handler, *a)
                if got[1] == dxl.COMM_SUCCESS:
                    break
            return got

        out: dict[int, ServoInfo | None] = {}
        for i in ids:
            number, res, err = tried(pk.ping, i)
            if res != dxl.COMM_SUCCESS:
                out[i] = None
                continue
            if protocol == 1:  # a 1.0 ping's status carries no model number: read it
                number, res, err = tried(pk.read2ByteTxRx, i, 0)
            values = [tried(read, i, a) for a in (lo_at, hi_at, pos_at)]
            if res != dxl.COMM_SUCCESS or any(r != dxl.COMM_SUCCESS for _, r, _ in values):
                out[i] = None  # it answered the ping, then not a read: counted as not answering
                continue
            lo, hi, pos = (_signed(v, size) if size == 4 else int(v) for v, _, _ in values)
            out[i] = ServoInfo(i, int(number), MODEL_NAMES.get(int(number), f"model {int(number)}"), (lo, hi), pos)
        return out
    finally:
        handler.closePort()
