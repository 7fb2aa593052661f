"""One recorded topic: its raw subscription, bag connection and loss accounting.

Used by :class:`dobhsmic.tools.record.Recorder`. The bag connection is added (and flushed to
the file) as soon as a publisher is matched, with the publishers' offered QoS, or at the
first message: a topic the recorder matched is in the bag, with 0 messages if none arrived
(as ``ros2 bag info`` shows it). Loss accounting from the rmw message info: the
publisher's sequence number of the first message received (how many it sent before the
subscription matched) and the gaps between consecutive ones (messages lost while
recording). Gaps are only counted while one publisher feeds the topic (sequence numbers are
per publisher).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
import struct
import time
from typing import Any

from dobhsmic.tools.bag_metadata import default_qos, qos_from_rclpy
from dobhsmic.tools.bag_writer import BagConnection, BagError, BagWriter

#: Topics of the dobhsmic contract (docs/DESIGN): subscribed at once, before they appear.
CONTRACT_TOPIC_TYPES: dict[str, str] = {
    '/joint_states': 'sensor_msgs/msg/JointState',
    '/disturbance_observer/wrench': 'geometry_msgs/msg/WrenchStamped',
    '/disturbance_observer/naive_wrench': 'geometry_msgs/msg/WrenchStamped',
    '/disturbance_observer/joint_disturbance': 'sensor_msgs/msg/JointState',
    '/ft_sensor/wrench': 'geometry_msgs/msg/WrenchStamped',
    '/servo_bridge/contact_wrench': 'geometry_msgs/msg/WrenchStamped',
    '/forward_position_controller/commands': 'std_msgs/msg/Float64MultiArray',
    '/hsmic_controller/state': 'std_msgs/msg/Float64MultiArray',
    '/clock': 'rosgraph_msgs/msg/Clock',
}
#: Queue depth of a recording subscription (messages the recorder may lag behind).
QOS_DEPTH = 20000
#: Messages taken from one subscription per pass.
TAKE_BATCH = 500
#: A second subscription is added when the first matched nothing this long after the graph
#: showed a publisher.
RESUBSCRIBE_S = 0.1
#: With two subscriptions, the other one is removed once one has been matched this long.
RETIRE_S = 1.0


@dataclass
class _Subscription:
    handle: Any
    created: float
    best_effort: bool
    matched_since: float | None = None


class TopicSubscriber:
    """The subscription(s) of one recorded topic.

    Normally one subscription. A subscription created before its publisher existed is
    announced to it as old discovery history, which on a loaded host arrived up to 1.6 s
    late (measured); one created once the graph knows the publisher is announced at once.
    So :meth:`refresh` adds a second subscription when the first has matched nothing
    :data:`RESUBSCRIBE_S` after the graph showed a publisher (best effort when every
    publisher is: a reliable subscription cannot match those, as ``ros2 bag record``
    adapts); while two exist, messages are de-duplicated by (source timestamp, sequence
    number), and once one has been matched for :data:`RETIRE_S` the other is removed. No
    message that either received is lost.

    Args:
        writer: The open bag.
        topic: Topic name.
        type_name: ``pkg/msg/Type``.
        record: Write its messages (False: taken only, e.g. ``/clock`` for sim time).

    Attributes:
        count: Messages written.
        missed_at_start: First received sequence number minus one (0 when unknown).
        drops: Sequence-number gaps counted while recording.
        write_errors: Messages that arrived after the bag was closed.
        resubscriptions: Second subscriptions added.
        last_source_ns: Latest source (send) timestamp received, system time.
        last_receive_s: ``time.monotonic()`` of the latest message.
    """

    def __init__(self, writer: BagWriter, topic: str, type_name: str, *,
                 record: bool = True) -> None:
        self.writer = writer
        self.topic = topic
        self.type_name = type_name
        self.recording = record
        self.count = 0
        self.missed_at_start = 0
        self.drops = 0
        self.write_errors = 0
        self.resubscriptions = 0
        self._conn: BagConnection | None = None
        self._node: Any = None
        self._subs: list[_Subscription] = []
        self._seen: deque[tuple[Any, int]] = deque()
        self._seen_set: set[tuple[Any, int]] = set()
        self.last_source_ns = 0
        self.last_receive_s = 0.0
        self._first_seq: int | None = None
        self._last_seq: int | None = None
        self._single_publisher = True
        self._publisher_seen: float | None = None

    @property
    def best_effort(self) -> bool:
        """True when the (first) subscription is best effort."""
        return bool(self._subs) and self._subs[0].best_effort

    def subscribe(self, node: Any, best_effort: bool = False) -> None:
        """Create a raw subscription (reliable unless ``best_effort``)."""
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

        from dobhsmic.tools import import_message_type

        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=QOS_DEPTH,
                         reliability=(ReliabilityPolicy.BEST_EFFORT if best_effort
                                      else ReliabilityPolicy.RELIABLE),
                         durability=DurabilityPolicy.VOLATILE)
        self._node = node
        # Never spun by an executor: the recorder takes the messages itself (:meth:`take`).
        handle = node.create_subscription(import_message_type(self.type_name), self.topic,
                                          _never_called, qos, raw=True)
        self._subs.append(_Subscription(handle, time.monotonic(), best_effort))

    def destroy(self, node: Any) -> None:
        """Remove every subscription (no more callbacks)."""
        if node is not None:
            for sub in self._subs:
                node.destroy_subscription(sub.handle)
        self._subs.clear()

    def matched(self) -> bool:
        """True once at least one publisher is matched."""
        return any(s.handle.get_publisher_count() >= 1 for s in self._subs)

    def refresh(self, node: Any) -> bool:
        """Add or retire the second subscription (see the class docstring).

        Returns:
            True when a second subscription was added.
        """
        now = time.monotonic()
        for sub in self._subs:
            n = sub.handle.get_publisher_count()
            self._single_publisher = self._single_publisher and n <= 1
            sub.matched_since = (sub.matched_since or now) if n else None
        if len(self._subs) > 1:
            first = min((s for s in self._subs if s.matched_since is not None),
                        key=lambda s: s.matched_since or now, default=None)
            if first is not None and now - (first.matched_since or now) >= RETIRE_S:
                for sub in [s for s in self._subs if s is not first]:
                    node.destroy_subscription(sub.handle)
                self._subs = [first]
                self._seen.clear()
                self._seen_set.clear()
            return False
        if not self._subs or self._subs[0].matched_since is not None:
            self._publisher_seen = None
            return False
        infos = node.get_publishers_info_by_topic(self.topic)
        if not infos:
            self._publisher_seen = None
            return False
        self._publisher_seen = self._publisher_seen or now
        if now - self._publisher_seen < RESUBSCRIBE_S:
            return False
        self._publisher_seen = None
        self.resubscriptions += 1
        self.subscribe(node, all(int(i.qos_profile.reliability) == 2 for i in infos))
        return True

    @property
    def in_bag(self) -> bool:
        """True once the topic has its bag connection."""
        return self._conn is not None

    def connect_if_matched(self) -> None:
        """Add the bag connection once a publisher is matched (no-op before, or when done).

        Raises:
            BagError: When the bag is closed.
        """
        if self._conn is None and self.recording and self.matched():
            self._conn = self._connection()

    def _connection(self) -> BagConnection:
        infos = self._node.get_publishers_info_by_topic(self.topic) if self._node else []
        offered = [qos_from_rclpy(i.qos_profile) for i in infos] or [
            default_qos(reliable=not self.best_effort)]
        self._single_publisher = self._single_publisher and len(infos) <= 1
        return self.writer.add_connection(self.topic, self.type_name,
                                          offered_qos_profiles=offered)

    def _duplicate(self, info: Any, seq: Any) -> bool:
        """True for a message the other subscription delivered already."""
        if len(self._subs) < 2 or not isinstance(seq, int):
            return False
        key = (info.get('source_timestamp'), seq)
        if key in self._seen_set:
            return True
        self._seen.append(key)
        self._seen_set.add(key)
        if len(self._seen) > QOS_DEPTH:
            self._seen_set.discard(self._seen.popleft())
        return False

    def take(self, out: list[tuple[int, TopicSubscriber, bytes, dict[str, Any]]]) -> None:
        """Append ``(receive time ns, self, data, info)`` of every queued message to ``out``.

        At most :data:`TAKE_BATCH` per subscription, so one busy topic cannot starve the
        others. The receive time is the middleware's reception timestamp (system time).
        """
        for sub in self._subs:
            handle = sub.handle
            for _ in range(TAKE_BATCH):
                with handle.handle:
                    taken = handle.handle.take_message(handle.msg_type, handle.raw)
                if taken is None:
                    break
                data, info = taken
                received = info.get('received_timestamp')
                out.append((received if isinstance(received, int) and received > 0
                            else time.time_ns(), self, data, info))

    def record(self, data: bytes, info: Any, stamp_ns: int,
               publish_ns: int | None = None) -> None:
        """Account for and write one message (a duplicate of the other subscription: skip).

        Args:
            data: Serialized message.
            info: The middleware's message info.
            stamp_ns: Bag timestamp.
            publish_ns: MCAP publish time (default: ``stamp_ns``).
        """
        seq = info.get('publication_sequence_number')
        source = info.get('source_timestamp')
        self.last_receive_s = time.monotonic()
        if isinstance(source, int):
            self.last_source_ns = max(self.last_source_ns, source)
        if self._duplicate(info, seq):
            return
        if isinstance(seq, int) and seq > 0:
            self._account(seq)
        try:
            if self._conn is None:
                self._conn = self._connection()
            self.writer.write(self._conn, stamp_ns, data,
                              publish_ns if isinstance(publish_ns, int) else stamp_ns)
        except BagError:
            self.write_errors += 1
            return
        self.count += 1

    def _account(self, seq: int) -> None:
        if self._first_seq is None or seq < self._first_seq:
            self._first_seq = seq
            self.missed_at_start = seq - 1
        last = self._last_seq
        if last is not None and seq > last + 1 and self._single_publisher and len(
                self._subs) == 1:
            self.drops += seq - last - 1
        elif last is not None and seq <= last and len(self._subs) == 1:
            self._single_publisher = False  # another or a restarted publisher
        self._last_seq = seq if last is None else max(seq, last)


def _never_called(_: Any) -> None:  # pragma: no cover - the recorder takes messages itself
    raise RuntimeError('expected the recorder to take the messages, got an executor callback')


class SimClock:
    """Sim time from ``/clock`` messages, in receive order (for ``use_sim_time`` bags).

    A message is stamped with the latest ``/clock`` received before it, as a node clock
    with ``use_sim_time`` would give; 0 before the first ``/clock``.
    """

    def __init__(self) -> None:
        self.now_ns = 0

    def update(self, data: bytes) -> None:
        """Take one serialized ``rosgraph_msgs/msg/Clock`` (CDR: header, sec, nanosec)."""
        if len(data) < 12:
            return
        order = '<' if data[1] == 1 else '>'
        sec, nanosec = struct.unpack_from(f'{order}iI', data, 4)
        self.now_ns = sec * 1_000_000_000 + nanosec
