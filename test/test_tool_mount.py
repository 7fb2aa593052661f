"""dobhsmic.core.tool_mount: the paper's tool appended to a flange as URDF links."""

import numpy as np
import pinocchio as pin
import pytest

from dobhsmic.core.errors import ConfigError, ModelError
from dobhsmic.core.tool_mount import ToolMount

URDF = """<robot name="one">
  <link name="base"/>
  <link name="arm"><inertial><mass value="1.0"/><inertia ixx="0.01" ixy="0" ixz="0"
    iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="arm"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="1"/></joint>
  <link name="flange"/>
  <joint name="flange_joint" type="fixed"><parent link="arm"/><child link="flange"/>
    <origin xyz="0.5 0 0" rpy="0 1.5707963267948966 0"/></joint>
</robot>
"""


def test_tool_frames_sit_where_eq12_puts_them() -> None:
    mount = ToolMount(flange_link='flange', tool_frame='tip')
    model = pin.buildModelFromXML(mount.attach(URDF))
    data = model.createData()
    pin.framesForwardKinematics(model, data, np.zeros(1))

    def pose(name: str) -> pin.SE3:
        return data.oMf[model.getFrameId(name)]

    flange_tip = pose('flange').inverse() * pose('tip')
    np.testing.assert_allclose(flange_tip.translation, [0, 0, 0.146], atol=1e-12)
    np.testing.assert_allclose(flange_tip.rotation, np.eye(3), atol=1e-12)
    sensor = pose('flange').inverse() * pose('ft_sensor')
    yaw = np.radians(-120.0)
    np.testing.assert_allclose(sensor.rotation[:2, :2],
                               [[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]],
                               atol=1e-12)
    total = sum(model.inertias[i].mass for i in range(model.njoints))
    assert total == pytest.approx(1.0 + mount.mass_kg, abs=1e-12)


def test_clashing_or_missing_links_are_rejected() -> None:
    with pytest.raises(ModelError, match='flange_link'):
        ToolMount(flange_link='nope').attach(URDF)
    with pytest.raises(ModelError, match='already in the URDF'):
        ToolMount(flange_link='flange', tool_frame='arm').attach(URDF)
    with pytest.raises(ConfigError, match='unknown'):
        ToolMount.from_mapping({'flange_link': 'flange', 'shaft_lenght_m': 0.1})
    with pytest.raises(ConfigError, match='> 0'):
        ToolMount(flange_link='flange', shaft_mass_kg=0.0)


def test_a_urdf_that_carries_the_tool_is_used_as_it_is() -> None:
    mount = ToolMount(flange_link='flange', tool_frame='tip')
    once = mount.attach(URDF)
    assert mount.attach(once) == once
