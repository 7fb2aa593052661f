"""dobhsmic.nodes.robot_description: the model from the parameter, the latched topic or a file."""

from typing import Any

import numpy as np
import pytest

from dobhsmic.core.errors import ConfigError

pytestmark = pytest.mark.ros


def test_latched_topic_reaches_a_late_joiner(context: Any) -> None:
    from rclpy.node import Node
    from std_msgs.msg import String

    from dobhsmic.core.urdf_source import load_urdf_text
    from dobhsmic.nodes.robot_description import LATCHED_QOS, load_node_model

    text = load_urdf_text('package://example-robot-data/robots/ur_description/urdf/'
                          'ur5_robot.urdf')
    publisher_node = Node('fake_robot_state_publisher', context=context)
    pub = publisher_node.create_publisher(String, '/robot_description', LATCHED_QOS)
    pub.publish(String(data=text))              # published before the model node exists
    node = Node('model_user', context=context)
    try:
        model, source = load_node_model(node, parameter_text='', model_file='', arm='ur5',
                                        topic_timeout_s=5.0)
        assert source == 'topic /robot_description'
        assert model.n == 6 and model.tool_frame == 'probe_tip'   # the arm YAML's tool
        from_param, source = load_node_model(node, parameter_text=text, model_file='',
                                             arm='ur5', topic_timeout_s=0.0)
        assert source == 'parameter robot_description'
        q = np.linspace(-0.5, 0.5, 6)
        np.testing.assert_array_equal(model.dynamics().mass_matrix(q),
                                      from_param.dynamics().mass_matrix(q))
    finally:
        node.destroy_node()
        publisher_node.destroy_node()


def test_no_source_is_a_clear_error(context: Any) -> None:
    from rclpy.node import Node

    from dobhsmic.nodes.robot_description import load_node_model

    node = Node('model_user_without_source', context=context)
    try:
        with pytest.raises(ConfigError, match='expected a robot_description parameter'):
            load_node_model(node, parameter_text='', model_file='', arm='',
                            topic_timeout_s=0.2)
        model, source = load_node_model(
            node, parameter_text='', model_file='description/rb03a1_like_nominal_paper_like.urdf',
            arm='', topic_timeout_s=0.0)
        assert model.n == 6 and source.endswith('.urdf')
    finally:
        node.destroy_node()
