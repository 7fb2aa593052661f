"""sim_experiments.ros_path: the in-process twin of a path sent to the controller node.

The controller builds its reference from the ``nav_msgs/Path`` that ``send_path`` sends
(message -> poses and stamps -> :class:`~dobhsmic.core.path_requests.PathRequests` -> the
take-over at the first cycle); :func:`equivalent_reference` must give the same reference bit
for bit (the sliding-mode controller amplifies any rounding difference).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip('rclpy')

from dobhsmic.core.builder import ControllerSettings, build_trajectory  # noqa: E402
from dobhsmic.core.path_reference import PathReference  # noqa: E402
from dobhsmic.core.path_requests import PathRequests  # noqa: E402
from dobhsmic.core.path_settings import PathInputSettings  # noqa: E402

DOWN = np.diag([1.0, -1.0, -1.0])


def test_the_sent_path_and_its_in_process_twin_are_the_same_bits(tmp_path: Path) -> None:
    from dataclasses import replace

    from dobhsmic.nodes.path_messages import path_from_msg
    from dobhsmic.tools.send_path import path_message
    from sim_experiments.ros_path import STEP_S, equivalent_reference

    start = np.eye(4)
    start[:3, :3] = DOWN
    start[:3, 3] = (0.3, -0.05, 0.2493)
    xs = np.linspace(0.0, 0.02, 21)
    positions = np.column_stack([0.3 + xs, -0.05 + 0.3 * xs, 0.2493 - 0.01 * xs ** 2])
    file = tmp_path / 'planned_path.npz'
    np.savez(file, positions_m=positions, rotation=DOWN, speed_m_s=np.array(0.01))
    blend = 0.5
    args = argparse.Namespace(path=str(file), blend=blend, step=STEP_S, frame='base_link')
    # The controller's side: the message, its poses and stamps, the request at cycle 0.
    frame, stamps_ns, poses = path_from_msg(path_message(args, 0.0))
    settings = ControllerSettings()
    node_ref = PathReference(build_trajectory(replace(settings.trajectory, length_m=0.0),
                                              start))
    requests = PathRequests(PathInputSettings(check_reachable=False), 'base_link')
    requests.submit_path(frame, [ns * 1e-9 for ns in stamps_ns], poses, float('-inf'))
    verdicts = requests.cycle(node_ref, 0.0, 0.0, np.zeros(6), ik=None)  # type: ignore[arg-type]
    assert verdicts[0].accepted, verdicts[0].text
    twin = equivalent_reference(settings, start, file, blend)
    assert twin.duration_s == node_ref.duration_s
    for tau in np.linspace(0.0, twin.duration_s + 0.5, 737):
        a, b = node_ref.sample(float(tau)), twin.sample(float(tau))
        np.testing.assert_array_equal(a.pose, b.pose)
        np.testing.assert_array_equal(a.twist_tool0, b.twist_tool0)
        np.testing.assert_array_equal(a.accel_tool0, b.accel_tool0)
