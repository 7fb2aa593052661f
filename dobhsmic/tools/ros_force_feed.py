"""The observer node and an F/T sensor over topics as the procedures' ``ForceFeed``.

The protocol is :class:`dobhsmic.core.contact_pass.ForceFeed`: for each joint sample the
observer's wrench (``/disturbance_observer/wrench``, tool0, stamped with the joint state it
was computed from) and the F/T sensor's raw reading (``/ft_sensor/wrench``, sensor frame),
and a way to load a new compensation table into the observer.

* ``sync='exact'`` (lockstep simulation, or a driver whose sensor is stamped with the joint
  state): wait until both messages with the sample's stamp have arrived;
* ``sync='latest'`` (real time): the newest message with a stamp not after the sample's,
  at most ``max_age_s`` older than it.

A table is loaded by writing it to ``<table_stem>_iter<k>.npz`` and setting the observer
node's ``compensation_file`` parameter (``SetParameters``; a new value of that parameter
alone is hot-loaded, the observer keeping its state). Spinning goes through
:meth:`RosJointRobot.spin_until`, the one executor of the procedure's node.
"""

from __future__ import annotations

from collections import OrderedDict
from pathlib import Path
import time
from typing import Any

from geometry_msgs.msg import WrenchStamped
import numpy as np
from numpy.typing import NDArray
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

from dobhsmic.core.errors import ConfigError, DobhsmicError, require
from dobhsmic.core.identification.robot_interface import JointSample
from dobhsmic.core.observer import TorqueCompensation
from dobhsmic.nodes.common import stamp_to_ns, wrench_from_msg
from dobhsmic.tools.ros_joint_robot import RosJointRobot

Array = NDArray[np.float64]
QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
SYNCS = ('exact', 'latest')
KEEP = 200
"""Messages kept per topic (by stamp)."""


class TableLoadError(DobhsmicError):
    """The observer node did not accept the new ``compensation_file``."""


class _Stamped:
    """The last :data:`KEEP` wrenches of one topic by stamp (ns)."""

    def __init__(self) -> None:
        self.by_stamp: OrderedDict[int, Array] = OrderedDict()

    def add(self, msg: WrenchStamped) -> None:
        self.by_stamp[stamp_to_ns(msg.header.stamp)] = wrench_from_msg(msg)
        while len(self.by_stamp) > KEEP:
            self.by_stamp.popitem(last=False)

    def newest_until(self, stamp_ns: int) -> tuple[int, Array] | None:
        for stamp in reversed(self.by_stamp):
            if stamp <= stamp_ns:
                return stamp, self.by_stamp[stamp]
        return None


def set_observer_table(node: Node, robot: RosJointRobot | None, observer: str, path: str,
                       timeout_s: float = 5.0) -> str:
    """Set ``compensation_file`` of ``observer`` through its SetParameters service.

    Args:
        node: The procedure's node.
        robot: Its robot (spins the node), or None to spin the node on its own.
        observer: The observer node's name (e.g. ``/disturbance_observer``).
        path: The table file (absolute).
        timeout_s: Wall time for the service, s.

    Returns:
        A log line.

    Raises:
        TableLoadError: No service, no answer, or the value rejected.
    """
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    import rclpy

    client = node.create_client(SetParameters, f'{observer.rstrip("/")}/set_parameters')
    try:
        if not client.wait_for_service(timeout_sec=timeout_s):
            raise TableLoadError(f'{observer}: expected a set_parameters service, got none '
                                 f'(table {path} written, not loaded)')
        value = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=path)
        future = client.call_async(SetParameters.Request(
            parameters=[Parameter(name='compensation_file', value=value)]))
        if robot is None:
            rclpy.spin_until_future_complete(node, future, timeout_sec=timeout_s)
        else:
            robot.spin_until(future.done, timeout_s, f'{observer} set_parameters')
        result = future.result()
    finally:
        node.destroy_client(client)
    if result is None or not result.results or not result.results[0].successful:
        reason = '' if result is None or not result.results else result.results[0].reason
        raise TableLoadError(f'{observer}: expected compensation_file accepted, got '
                             f'{reason or "no answer"} (table {path})')
    return f'{observer}: compensation_file = {path} (loaded)'


class RosForceFeed:
    """Observer wrench and F/T reading over topics (module docstring)."""

    def __init__(self, node: Node, *, table_stem: str | Path,
                 observer: str = '/disturbance_observer',
                 observer_topic: str = '/disturbance_observer/wrench',
                 ft_topic: str = '/ft_sensor/wrench', sync: str = 'exact',
                 max_age_s: float = 0.01, timeout_s: float = 2.0) -> None:
        """Subscribe on ``node``.

        Args:
            node: The procedure's node.
            table_stem: Path stem of the per-iteration table files.
            observer: The observer node's name (its ``compensation_file`` is set).
            observer_topic: The observer's wrench topic (tool0).
            ft_topic: The F/T sensor's raw wrench topic (sensor frame).
            sync: ``'exact'`` or ``'latest'`` (module docstring).
            max_age_s: ``latest``: the oldest message accepted for a sample, s.
            timeout_s: Wall time to wait for a message, s.
        """
        require(sync in SYNCS, ConfigError, f'sync: expected one of {list(SYNCS)}, got {sync!r}')
        self.node = node
        self.robot: RosJointRobot | None = None
        self.observer = observer
        self.table_stem = Path(table_stem)
        self.sync = sync
        self.max_age_ns = int(round(max_age_s * 1e9))
        self.timeout_s = float(timeout_s)
        self._obs = _Stamped()
        self._ft = _Stamped()
        self._subs = [node.create_subscription(WrenchStamped, topic, source.add, QOS)
                      for topic, source in ((observer_topic, self._obs), (ft_topic, self._ft))]
        self.topics = (observer_topic, ft_topic)

    def wait_for_publishers(self, timeout_s: float) -> None:
        """Wait until both topics have a matched publisher.

        Call it before ``/joint_states`` is subscribed: a lockstep driver publishes its
        first state once, when its subscribers are there, and the first wrenches must not
        be missed.

        Raises:
            SampleTimeoutError: A topic without a publisher after ``timeout_s``.
        """
        from dobhsmic.tools.ros_joint_robot import SampleTimeoutError

        deadline = time.monotonic() + timeout_s
        while True:
            missing = [t for t, sub in zip(self.topics, self._subs)
                       if not sub.get_publisher_count()]
            if not missing:
                return
            if time.monotonic() > deadline:
                raise SampleTimeoutError(f'{", ".join(missing)}: expected a publisher within '
                                         f'{timeout_s:g} s, got none (observer or sensor '
                                         'not running?)')
            time.sleep(0.02)

    def attach(self, robot: RosJointRobot) -> None:
        """Spin through ``robot``'s executor from now on."""
        self.robot = robot

    def _robot(self) -> RosJointRobot:
        if self.robot is None:
            raise ConfigError('RosForceFeed: expected attach(robot) before use, got no robot')
        return self.robot

    def _pick(self, source: _Stamped, stamp_ns: int) -> Array | None:
        if self.sync == 'exact':
            return source.by_stamp.get(stamp_ns)
        found = source.newest_until(stamp_ns)
        if found is None or stamp_ns - found[0] > self.max_age_ns:
            return None
        return found[1]

    def wrenches(self, sample: JointSample) -> tuple[Array, Array]:
        """The observer's wrench and the raw F/T reading for ``sample`` (waits for them)."""
        stamp = int(round(sample.t_s * 1e9))
        got: dict[str, Array] = {}

        def ready() -> bool:
            for key, source in (('obs', self._obs), ('ft', self._ft)):
                if key not in got:
                    value = self._pick(source, stamp)
                    if value is not None:
                        got[key] = value
            return len(got) == 2

        if not ready():
            missing = [t for k, t in zip(('obs', 'ft'), self.topics) if k not in got]
            self._robot().spin_until(ready, self.timeout_s,
                                  f'{", ".join(missing)} for the joint state at '
                                  f'{sample.t_s:.6f} s ({self.sync})')
        return got['obs'], got['ft']

    def load_compensation(self, table: TorqueCompensation, iteration: int) -> str:
        """Write ``<table_stem>_iter<k>.npz`` and set it as the observer's table."""
        path = table.save(self.table_stem.with_name(f'{self.table_stem.name}_iter{iteration}'))
        return set_observer_table(self.node, self._robot(), self.observer, str(path.resolve()),
                                  self.timeout_s + 3.0)

    def summary(self) -> dict[str, Any]:
        """Messages held per topic (for the log)."""
        return {self.topics[0]: len(self._obs.by_stamp), self.topics[1]: len(self._ft.by_stamp)}
