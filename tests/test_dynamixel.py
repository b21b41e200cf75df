"""The Dynamixel bus driver against virtual servos answering the real protocol on a pty."""

from __future__ import annotations

import time

import numpy as np
import pytest

pytest.importorskip("dynamixel_sdk")

from myolearn.arms.dynamixel import DynamixelBus, DynamixelError  # noqa: E402
from myolearn.arms.virtual_dynamixel import VirtualDynamixelBus, _crc16  # noqa: E402


def test_crc16_matches_the_sdk():
    from dynamixel_sdk import PacketHandler

    pk = PacketHandler(2.0)
    data = [0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x07, 0x00, 0x02, 0x84, 0x00, 0x04, 0x00]
    assert _crc16(bytes(data)) == pk.updateCRC(0, data, len(data)) == 0x151D  # the manual's READ example


def test_protocol_2_velocity_control_within_limits():
    with VirtualDynamixelBus(2, ids=[1, 2], positions=[2048, 2048], limits=[(1000, 2200), (0, 4095)]) as vb:
        with DynamixelBus(vb.port, 2.0, [1, 2], limits=[(1000, 2200), (0, 4095)], names=["elbow", "hand"]) as bus:
            assert vb.value(1, "operating_mode") == 1 and vb.value(1, "torque") == 1
            assert bus.read_positions().tolist() == [2048, 2048]
            sent = bus.write_velocities([20, -10])  # 0.229 rpm per unit: about 313 and 156 counts/s
            assert sent.tolist() == [20, -10]
            time.sleep(0.2)
            p = bus.read_positions()
            assert 2048 < p[0] <= 2200 and p[1] < 2048
            v = bus.read_velocities()
            assert v[0] in (20, 0) and v[1] == -10  # servo 1 may already rest at its limit on a slow machine
            time.sleep(0.6)  # servo 1 reaches its 2200 limit and stops there
            for _ in range(3):
                sent = bus.write_velocities([20, 0])
            assert bus.read_positions()[0] == 2200 and sent[0] == 0
            c = bus.write_positions([5000, 3000])  # clipped into the limits
            assert c.tolist() == [2200, 3000] and vb.value(2, "operating_mode") == 3
        assert vb.value(1, "torque") == 0 and vb.value(2, "torque") == 0  # torque off on exit


def test_protocol_1_ax12_velocity_via_joint_mode():
    with VirtualDynamixelBus(1, ids=[3], positions=[512], limits=[(200, 800)]) as vb:
        with DynamixelBus(vb.port, 1.0, [3], limits=[(300, 700)]) as bus:
            bus.write_velocities([300])
            time.sleep(0.3)
            p = bus.read_positions()[0]
            assert 512 < p <= 700 and vb.value(3, "goal_position") == 700  # never past the limit
            assert bus.read_velocities()[0] in (0, 300)
            bus.write_velocities([0])
            held = bus.read_positions()[0]
            time.sleep(0.2)
            assert abs(bus.read_positions()[0] - held) <= 1
            bus.write_velocities([-1023])
            time.sleep(1.0)
            assert bus.read_positions()[0] == 300
        assert vb.value(3, "torque") == 0


def test_fault_raises_and_names_the_servo():
    with VirtualDynamixelBus(2, ids=[1]) as vb:
        with pytest.raises(DynamixelError, match="servo 7 .* ping failed"):
            DynamixelBus(vb.port, 2.0, [1, 7]).open()
        bus = DynamixelBus(vb.port, 2.0, [1]).open()
        with pytest.raises(ValueError, match="finite"):
            bus.write_velocities([np.nan])
        bus.close()
        with pytest.raises(DynamixelError, match="not open"):
            bus.read_positions()
