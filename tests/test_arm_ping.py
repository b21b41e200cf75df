"""``myolearn arm ping``: the servos that answer on a real-packet (virtual) bus, read only, in both protocols."""

from __future__ import annotations

import dynamixel_sdk as dxl
import pytest

from myolearn.arms.dynamixel_wire import _port_class
from myolearn.arms.ping import ping_servos
from myolearn.arms.virtual_dynamixel import VirtualDynamixelBus
from myolearn.cli import main


def _torque(port: str, protocol: int, sid: int) -> int:
    """The servo's Torque Enable register, read over the bus (AX: address 24, X: 64)."""
    h = _port_class()(port)
    assert h.openPort() and h.setBaudRate(1_000_000)
    try:
        value, res, _ = dxl.PacketHandler(float(protocol)).read1ByteTxRx(h, sid, 24 if protocol == 1 else 64)
        assert res == dxl.COMM_SUCCESS
        return value
    finally:
        h.closePort()


@pytest.mark.parametrize(
    "protocol,model,number,name",
    [(1, "ax12", 12, "AX-12A"), (1, "mx", 29, "MX-28"), (2, "x", 1020, "XM430-W350")],  # the e-manuals' numbers
)
def test_each_answering_servo_its_model_limits_and_position(protocol, model, number, name):
    full = 1023 if model == "ax12" else 4095
    limits = [(0, full), (100, full - 100), (7, 900)]
    with VirtualDynamixelBus(protocol, [1, 3, 9], [5, 600, 800], limits=limits, model=model) as vb:
        got = ping_servos(vb.port, protocol, [1, 2, 3, 9], timeout_ms=200)  # a loaded host
        assert got[2] is None  # no servo 2 on this bus
        assert [(s.id, s.model_number, s.model, s.limits, s.position) for s in (got[1], got[3], got[9])] == [
            (1, number, name, (0, full), 5),
            (3, number, name, (100, full - 100), 600),
            (9, number, name, (7, 900), 800),
        ]
        assert [_torque(vb.port, protocol, i) for i in (1, 3, 9)] == [0, 0, 0]  # nothing written: torque off


def test_the_command_against_a_profile_names_the_missing_servo(capsys):
    with VirtualDynamixelBus(1, [1, 2, 3, 4], [100, 512, 900, 300]) as vb:  # the Smart Arm's hand (5) is missing
        assert main(["arm", "ping", "--port", vb.port, "--profile", "smart_arm", "--timeout-ms", "200"]) == 1
        out, err = capsys.readouterr()
        assert "no answer from 1 of 5 servo(s): ids [5]" in err
        rows = {line.split()[0]: line.split() for line in out.splitlines()[2:]}
        assert rows["2"][:5] == ["2", "elbow", "AX-12A", "0-1023", "512"] and rows["2"][5] == "171-853"
        assert rows["5"][1:] == ["hand", "no", "answer"]
        assert (
            main(["arm", "ping", "--port", vb.port, "--protocol", "1", "--ids", "1", "4", "--timeout-ms", "200"]) == 0
        )


def test_bad_requests_are_refused_naming_them(tmp_path, capsys):
    assert main(["arm", "ping", "--port", str(tmp_path / "no-such-tty"), "--profile", "bento"]) == 2
    assert f"cannot open the port {tmp_path / 'no-such-tty'}" in capsys.readouterr().err
    assert main(["arm", "ping", "--port", "/dev/null"]) == 2
    assert "give --profile, or --protocol and --ids" in capsys.readouterr().err
    with pytest.raises(ValueError, match=r"servo ids are 0-252, got \[253\]"):
        ping_servos("/dev/null", 2, [253])
