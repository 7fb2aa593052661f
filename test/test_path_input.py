"""The controller node's path topics (dobhsmic.nodes.path_input) on a virtual clock.

The node's callbacks are called directly (no DDS), the commands it sends recorded; with
``controller_type: none`` the command is the IK of the reference, so the tool pose of the
sent command shows what the reference did.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')
from geometry_msgs.msg import PoseStamped, WrenchStamped  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from dobhsmic.nodes.path_messages import path_to_msg, pose_to_msg  # noqa: E402

Q_TEST = np.array([0.0, 0.405688623745745, 0.0328761305715929, 0.0, 1.1322315724775585, 0.0])
NAMES = [f'joint_{i}' for i in range(1, 7)]
START_NS = 10**9


class Rig:
    """A controller node, its virtual clock, a fake arm that reaches every command."""

    def __init__(self, node: Any) -> None:
        self.node = node
        self.ns = START_NS
        node.get_clock = lambda: self
        node.filter._clock = lambda: self.ns * 1e-9
        node.wrench_input._clock = lambda: self.ns * 1e-9
        self.sent: list[np.ndarray] = []
        self.states: list[str] = []
        node.pub_cmd.publish = lambda m: self.sent.append(np.array(m.data))
        node.paths.pub_state.publish = lambda m: self.states.append(m.data)
        self.q = Q_TEST.copy()

    def now(self) -> Rig:
        return self

    @property
    def nanoseconds(self) -> int:
        return self.ns

    def cycle(self, wrench: bool = True) -> None:
        self.ns += 10**6
        if wrench:
            w = WrenchStamped()
            w.header.stamp.sec, w.header.stamp.nanosec = divmod(self.ns, 10**9)
            self.node._on_wrench(w)
        js = JointState()
        js.header.stamp.sec, js.header.stamp.nanosec = divmod(self.ns, 10**9)
        js.name = list(NAMES)
        js.position = [float(v) for v in self.q]
        js.velocity = [0.0] * 6
        js.effort = [0.0] * 6
        self.node._on_joint_state(js)
        if self.sent:
            self.q = self.sent[-1].copy()   # an ideal arm

    def x_mm(self, k: int = -1) -> float:
        return float(self.node.dynamics.frame_pose(self.sent[k])[0, 3]) * 1e3


@pytest.fixture
def rig(context: Any) -> Iterator[Rig]:
    from dobhsmic.nodes.hsmic_controller_node import HsmicControllerNode

    node = HsmicControllerNode(context=context, parameter_overrides=[
        Parameter('controller_type', value='none'),
        Parameter('trajectory.length_m', value=0.0),
        Parameter('q_start', value=Q_TEST.tolist())])
    yield Rig(node)
    node.destroy_node()


def _path(rig: Rig, t0_s: float, duration_s: float, dx_m: float, frame: str = 'base_link',
          k: int = 21) -> Any:
    start = rig.node.dynamics.frame_pose(Q_TEST)
    stamps, poses = [], []
    for s in np.linspace(0.0, 1.0, k):
        pose = start.copy()
        pose[0, 3] += dx_m * (3 * s * s - 2 * s ** 3)      # smooth start and stop
        poses.append(pose)
        stamps.append(int(round((t0_s + s * duration_s) * 1e9)))
    return path_to_msg(frame, stamps, poses)


def test_a_path_sent_before_the_first_joint_state_starts_at_its_stamp(rig: Rig) -> None:
    rig.node.paths._on_path(_path(rig, 1.1, 1.0, 0.02))   # sample time 1.1 s .. 2.1 s
    assert rig.states[-1].startswith('path queued: 21 poses')
    x0 = float(rig.node.dynamics.frame_pose(Q_TEST)[0, 3]) * 1e3
    for _ in range(1200):
        rig.cycle()
    assert rig.states[-1].startswith('path accepted: 21 poses over 1.000 s')
    assert rig.x_mm(50) == pytest.approx(x0, abs=1e-6)       # waits for its first stamp
    assert rig.x_mm(600) == pytest.approx(x0 + 10.0, abs=0.05)   # halfway at 1.6 s
    assert rig.x_mm() == pytest.approx(x0 + 20.0, abs=1e-3)
    assert rig.node.paths.describe()['path_accepted'] == 1


def test_a_bad_path_is_rejected_with_its_reason_and_changes_nothing(rig: Rig) -> None:
    for _ in range(5):
        rig.cycle()
    rig.node.paths._on_path(_path(rig, 1.01, 1.0, 0.02, frame='world'))
    rig.node.paths._on_path(_path(rig, 1.01, 0.1, 0.02))      # 200 mm/s peak
    for _ in range(300):
        rig.cycle()
    assert rig.states == [
        "path rejected: frame: expected frame_id 'base_link', got 'world'",
        rig.states[1]]
    assert rig.states[1].startswith('path rejected: speed: expected at most 0.05 m/s')
    np.testing.assert_array_equal(rig.sent[-1], rig.sent[0])
    assert rig.node.paths.describe()['path_rejected'] == 2


@pytest.mark.parametrize('gap', [60, 400])
def test_a_path_replaced_during_a_hold_resumes_bumplessly(rig: Rig, gap: int) -> None:
    rig.node.paths._on_path(_path(rig, 1.0, 2.0, 0.02))
    for _ in range(800):
        rig.cycle()
    for _ in range(gap):                    # the wrench stops: hold after max_input_age_s
        rig.cycle(wrench=False)
    assert rig.node.last_output.mode == 'hold'
    held = rig.sent[-1]
    # A new path from where the reference stands, to 10 mm further, sent during the hold.
    pose = rig.node.pipeline.trajectory.sample(rig.node.last_output.tau_s).pose
    stamps = [rig.ns + 10**6, rig.ns + 10**6 + 10**9]
    far = pose.copy()
    far[0, 3] += 0.005
    rig.node.paths._on_path(path_to_msg('base_link', stamps, [pose, far]))
    for _ in range(1300):
        rig.cycle()
    assert rig.states[-1].startswith('path accepted: 2 poses')
    # 60 cycles: a short hold, continued in place; 400: re-engaged at the measured pose.
    assert rig.node.pipeline.clock.reengages == (gap == 400)
    steps = np.array([np.max(np.abs(b - a)) for a, b in zip(rig.sent[799 + gap:],
                                                            rig.sent[800 + gap:])])
    before = np.array([np.max(np.abs(b - a)) for a, b in zip(rig.sent[300:700],
                                                             rig.sent[301:701])])
    # No step at the resume and the take-over: no cycle moves more than the path's cruise does.
    assert steps.max() <= 1.5 * before.max()
    np.testing.assert_array_equal(rig.sent[799 + gap], held)
    # At the new path's end (a re-engage keeps the measured offset from the frozen reference:
    # the one cycle of motion the hold cut off, 15 um at 15 mm/s).
    assert rig.node.dynamics.frame_pose(rig.sent[-1])[0, 3] == pytest.approx(far[0, 3],
                                                                           abs=2e-5)


def test_stop_decelerates_and_setpoints_stream(rig: Rig) -> None:
    rig.node.paths._on_path(_path(rig, 1.0, 2.0, 0.02))
    for _ in range(1000):
        rig.cycle()
    response = rig.node.paths._on_stop(Trigger.Request(), Trigger.Response())
    assert response.success
    for _ in range(700):
        rig.cycle()
    assert rig.states[-1].startswith('stop: nav_msgs/Path (21 poses, 2.000 s) decelerating')
    np.testing.assert_array_equal(rig.sent[-1], rig.sent[-150])   # at rest after stop_s
    assert rig.x_mm() < rig.x_mm(0) + 15.0                         # stopped before the end
    # A setpoint stream from there: 2 mm up in 0.25 s, then 2 mm along y (8 mm/s).
    pose = rig.node.dynamics.frame_pose(rig.sent[-1])
    for k, (dy, dz) in enumerate(((0.0, 0.002), (0.002, 0.002))):
        msg = PoseStamped()
        msg.header.frame_id = 'base_link'
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(rig.ns + (k + 1) * 250 * 10**6,
                                                                10**9)
        target = pose.copy()
        target[1, 3] += dy
        target[2, 3] += dz
        msg.pose = pose_to_msg(target)
        rig.node.paths._on_setpoint(msg)
    for _ in range(700):
        rig.cycle()
    assert rig.states[-1].startswith('setpoint accepted')
    np.testing.assert_allclose(rig.node.dynamics.frame_pose(rig.sent[-1])[:3, 3],
                               target[:3, 3], atol=1e-6)
