"""The in-process run's bag: its series as rosbag2 MCAP with the topics of the ROS run.

Message ``k`` of every topic carries the sim time of cycle ``k`` in its header and as the bag
timestamp, so ``dobhsmic analyze`` and any rosbag2 reader treat it like a recorded ROS run.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
import shutil
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dobhsmic.core.supervisor import STATE_LABELS

Array = NDArray[np.float64]

TOPIC_JOINT_STATES = '/joint_states'
TOPIC_OBSERVER_WRENCH = '/disturbance_observer/wrench'
TOPIC_FT_SENSOR = '/ft_sensor/wrench'
TOPIC_CONTACT = '/servo_bridge/contact_wrench'
TOPIC_COMMANDS = '/forward_position_controller/commands'
TOPIC_STATE = '/hsmic_controller/state'
TOPIC_TYPES = {
    TOPIC_JOINT_STATES: 'sensor_msgs/msg/JointState',
    TOPIC_OBSERVER_WRENCH: 'geometry_msgs/msg/WrenchStamped',
    TOPIC_FT_SENSOR: 'geometry_msgs/msg/WrenchStamped',
    TOPIC_CONTACT: 'geometry_msgs/msg/WrenchStamped',
    TOPIC_COMMANDS: 'std_msgs/msg/Float64MultiArray',
    TOPIC_STATE: 'std_msgs/msg/Float64MultiArray',
}
"""The message type of each topic of a run's bag, in connection order."""


def _stamp(typestore: Any, t_s: float) -> Any:
    ns = int(round(t_s * 1e9))
    time_cls = typestore.types['builtin_interfaces/msg/Time']
    return time_cls(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def _wrench_msg(typestore: Any, t_s: float, frame: str, w: Array) -> Any:
    t = typestore.types
    header = t['std_msgs/msg/Header'](stamp=_stamp(typestore, t_s), frame_id=frame)
    vec = t['geometry_msgs/msg/Vector3']
    wrench = t['geometry_msgs/msg/Wrench'](force=vec(x=float(w[0]), y=float(w[1]),
                                                     z=float(w[2])),
                                           torque=vec(x=float(w[3]), y=float(w[4]),
                                                      z=float(w[5])))
    return t['geometry_msgs/msg/WrenchStamped'](header=header, wrench=wrench)


def _array_msg(typestore: Any, values: Array, labels: Sequence[str] = ()) -> Any:
    t = typestore.types
    dims = [t['std_msgs/msg/MultiArrayDimension'](label=','.join(labels), size=len(values),
                                                  stride=len(values))] if labels else []
    layout = t['std_msgs/msg/MultiArrayLayout'](dim=dims, data_offset=0)
    return t['std_msgs/msg/Float64MultiArray'](layout=layout,
                                               data=np.asarray(values, dtype=np.float64))


def write_bag(path: Path, series: Mapping[str, Array], joint_names: Sequence[str]) -> Path:
    """Write the recorded series as a rosbag2 MCAP bag with the topics of the ROS run.

    Message ``k`` of every topic carries the sim time of cycle ``k`` in its header (and as
    the bag timestamp): ``/joint_states`` (encoder position, velocity signal, effort),
    ``/disturbance_observer/wrench`` (tool0), ``/ft_sensor/wrench`` (raw, ft_sensor frame),
    ``/servo_bridge/contact_wrench`` (exact, tool0), ``/forward_position_controller/commands``
    and ``/hsmic_controller/state`` (Float64MultiArray, the node's layout
    :data:`dobhsmic.core.supervisor.STATE_LABELS`: force error, s, z, phase, reason, tau, t,
    labels in the layout).

    Args:
        path: Bag directory to create (``DIR/run.mcap``); an existing one is replaced.
        series: The arrays of :class:`RunResult.series`.
        joint_names: Joint order of the vectors.

    Returns:
        The bag directory.
    """
    from rosbags.typesys import Stores, get_typestore

    from dobhsmic.tools.bag_writer import BagWriter

    if path.exists():
        shutil.rmtree(path) if path.is_dir() else path.unlink()
    store = get_typestore(Stores.ROS2_JAZZY)
    types_ = store.types
    t_s = series['t_s']
    with BagWriter(path) as writer:  # crash-safe: chunks on disk every 0.25 s
        conns = {topic: writer.add_connection(topic, msgtype, typestore=store)
                 for topic, msgtype in TOPIC_TYPES.items()}
        names = list(joint_names)
        joint_state = types_['sensor_msgs/msg/JointState']
        header_cls = types_['std_msgs/msg/Header']
        state = np.column_stack([series['force_error_n'], series['s'], series['z'],
                                 series['phase'], series['reason'], series['tau_s'],
                                 t_s]).astype(np.float64)
        for k in range(len(t_s)):
            t = float(t_s[k])
            ns = int(round(t * 1e9))
            js = joint_state(header=header_cls(stamp=_stamp(store, t), frame_id=''),
                             name=names, position=np.asarray(series['q'][k], dtype=float),
                             velocity=np.asarray(series['dq'][k], dtype=float),
                             effort=np.asarray(series['tau'][k], dtype=float))
            msgs = (
                (TOPIC_JOINT_STATES, js, 'sensor_msgs/msg/JointState'),
                (TOPIC_OBSERVER_WRENCH,
                 _wrench_msg(store, t, 'tool0', series['observer_wrench'][k]),
                 'geometry_msgs/msg/WrenchStamped'),
                (TOPIC_FT_SENSOR, _wrench_msg(store, t, 'ft_sensor', series['ft_raw'][k]),
                 'geometry_msgs/msg/WrenchStamped'),
                (TOPIC_CONTACT, _wrench_msg(store, t, 'tool0', series['contact_tool0'][k]),
                 'geometry_msgs/msg/WrenchStamped'),
                (TOPIC_COMMANDS, _array_msg(store, series['command'][k]),
                 'std_msgs/msg/Float64MultiArray'),
                (TOPIC_STATE, _array_msg(store, state[k], STATE_LABELS),
                 'std_msgs/msg/Float64MultiArray'),
            )
            for topic, msg, msgtype in msgs:
                writer.write(conns[topic], ns, store.serialize_cdr(msg, msgtype))
    return path
