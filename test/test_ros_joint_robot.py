"""dobhsmic.tools.ros_joint_robot: a driver over topics as the procedures' robot."""

from typing import Any

import numpy as np
import pytest

from dobhsmic.core.errors import InputError

pytestmark = pytest.mark.ros


def test_commands_out_in_driver_order_samples_in_by_name(context: Any) -> None:
    from rclpy.node import Node
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    from dobhsmic.tools.ros_joint_robot import QOS, RosJointRobot

    model = ('a', 'b', 'c')
    driver_order = ['c', 'a', 'b']          # the forward controller's joints list
    driver = Node('fake_driver', context=context)
    js_pub = driver.create_publisher(JointState, '/joint_states', QOS)
    received: list[list[float]] = []
    state = {'t': 0}

    def on_command(msg: Float64MultiArray) -> None:
        received.append(list(msg.data))
        cmd = dict(zip(driver_order, msg.data))
        state['t'] += 1
        js = JointState()
        js.header.stamp.nanosec = state['t'] * 1_000_000
        js.name = ['finger', 'b', 'c', 'a']        # extra joint, another order
        js.position = [0.04, cmd['b'], cmd['c'], cmd['a']]
        js.velocity = [0.0, 0.2, 0.3, 0.1]
        js.effort = [5.0, 2.0, 3.0, 1.0]
        js_pub.publish(js)

    driver.create_subscription(Float64MultiArray, '/forward_position_controller/commands',
                               on_command, QOS)
    node = Node('procedure', context=context)
    robot = RosJointRobot(node, model, period_s=0.001, command_joint_names=driver_order,
                          timeout_s=5.0)
    robot._executor.add_node(driver)     # one process: spin the fake driver alongside
    try:
        sample = robot.command(np.array([0.1, 0.2, 0.3]))   # waits for the driver first
        assert received[-1] == [0.3, 0.1, 0.2]                   # driver order
        np.testing.assert_array_equal(sample.q_rad, [0.1, 0.2, 0.3])   # model order
        np.testing.assert_array_equal(sample.tau_nm, [1.0, 2.0, 3.0])
        second = robot.command(np.array([0.4, 0.5, 0.6]))
        assert second.t_s > sample.t_s
        np.testing.assert_array_equal(robot.read().q_rad, [0.4, 0.5, 0.6])
        with pytest.raises(InputError, match='3 finite numbers'):
            robot.command(np.array([0.0, np.nan, 0.0]))
    finally:
        robot._executor.remove_node(driver)
        robot.close()
        node.destroy_node()
        driver.destroy_node()


def test_command_order_must_cover_the_model(context: Any) -> None:
    from rclpy.node import Node

    from dobhsmic.tools.ros_joint_robot import RosJointRobot

    node = Node('procedure_bad_order', context=context)
    try:
        with pytest.raises(InputError, match='in any order'):
            RosJointRobot(node, ('a', 'b'), period_s=0.001, command_joint_names=['a', 'x'])
    finally:
        node.destroy_node()
