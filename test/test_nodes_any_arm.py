"""The nodes on another arm (the Panda) from the latched robot description.

The bridge simulates the Panda (fingers in /joint_states, its nominal URDF on the latched
/robot_description); the observer and the controller build the Panda's model from that topic
and pick its joints by name.
"""

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

pytestmark = pytest.mark.ros


def _panda_scenario(tmp_path: Path) -> Path:
    from dobhsmic.core.paths import share_file

    raw = yaml.safe_load(share_file('config/scenarios/exp3.yaml').read_text())
    raw['arm'] = 'panda'
    path = tmp_path / 'exp3_panda.yaml'
    path.write_text(yaml.safe_dump(raw))
    return path


def test_bridge_and_observer_on_the_panda(tmp_path: Path, context: Any) -> None:
    from rclpy.parameter import Parameter

    from dobhsmic.nodes.disturbance_observer_node import DisturbanceObserverNode
    from dobhsmic.nodes.hsmic_controller_node import HsmicControllerNode
    from sim_bridge.servo_bridge_node import ServoBridgeNode

    bridge = ServoBridgeNode(context=context, parameter_overrides=[
        Parameter('scenario', value=str(_panda_scenario(tmp_path)))])
    observer = controller = None
    try:
        bridge.publish_signals()
        js = bridge._js
        assert list(js.name) == [f'panda_joint{i}' for i in range(1, 8)] + [
            'panda_finger_joint1', 'panda_finger_joint2']
        assert len(js.position) == len(js.velocity) == len(js.effort) == 9
        gains = [1.0, 10.0, 1.0, 5.0, 0.5, 1.0, 0.01]
        observer = DisturbanceObserverNode(context=context, parameter_overrides=[
            Parameter('arm', value='panda'), Parameter('robot_description_timeout_s', value=5.0),
            Parameter('gains_per_s', value=gains)])
        assert observer.dynamics.n == 7 and observer.dynamics.tool_frame == 'probe_tip'
        est = observer.process(observer.filter.accept(js))      # fingers ignored
        assert np.all(np.isfinite(est.wrench_tool0))
        # At rest in contact: about the start contact force (-30 N) after the observer's rise
        # is not reached in one step, but the naive estimate sees it at once.
        assert est.naive_wrench_tool0[2] == pytest.approx(-30.0, abs=6.0)
        controller = HsmicControllerNode(context=context, parameter_overrides=[
            Parameter('arm', value='panda'), Parameter('robot_description_timeout_s', value=5.0)])
        assert controller.dynamics.n == 7
        np.testing.assert_array_equal(controller.dynamics.mass_matrix(np.zeros(7)),
                                      observer.dynamics.mass_matrix(np.zeros(7)))
    finally:
        for node in (controller, observer, bridge):
            if node is not None:
                node.destroy_node()
