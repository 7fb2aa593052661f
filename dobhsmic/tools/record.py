"""``dobhsmic record -o BAG TOPIC...``: record topics into a rosbag2 MCAP bag.

Written with ``rosbags.rosbag2.Writer`` (rosbag2 format version 9, storage ``mcap``), so
``ros2 bag info/play`` reads it: ``metadata.yaml`` holds the message counts, the duration and
each topic's offered QoS (taken from the publishers found in the graph). Messages are taken
with generic ``raw=True`` subscriptions (the serialized CDR bytes are written unchanged), one
per topic as soon as the topic's type appears in the graph. The bag timestamp of a message is
its receive time in the recorder's clock (system time, or sim time with ``use_sim_time``).

Library use::

    rec = Recorder('out/run_bag', ['/joint_states', '/disturbance_observer/wrench'])
    rec.start()
    ...
    summary = rec.stop()     # {'/joint_states': 1234, ...}

The bag is closed cleanly on ``stop()``, on Ctrl-C and on SIGTERM.
"""

from __future__ import annotations

import argparse
from pathlib import Path
import sys
import threading
import time
from typing import Any

from dobhsmic.core.errors import ConfigError
from dobhsmic.tools import SignalStop

QOS_DEPTH = 20000


def _rosbags_qos(profile: Any) -> Any:
    """Convert an rclpy QoSProfile into a ``rosbags.interfaces.Qos``."""
    from rosbags.interfaces import (
        Qos,
        QosDurability,
        QosHistory,
        QosLiveliness,
        QosReliability,
        QosTime,
    )

    def dur(d: Any) -> Any:
        ns = int(d.nanoseconds)
        if ns >= 0x7FFFFFFFFFFFFFFF or ns <= 0:
            return QosTime(sec=0x7FFFFFFF if ns else 0, nsec=0x7FFFFFFF if ns else 0)
        return QosTime(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000)

    return Qos(
        history=QosHistory(int(profile.history)),
        depth=int(profile.depth),
        reliability=QosReliability(int(profile.reliability)),
        durability=QosDurability(int(profile.durability)),
        deadline=dur(profile.deadline),
        lifespan=dur(profile.lifespan),
        liveliness=QosLiveliness(int(profile.liveliness)),
        liveliness_lease_duration=dur(profile.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions))


class Recorder:
    """Records topics into a rosbag2 MCAP bag from a background thread.

    The recorder has its own rclpy context, node and executor, so it can run beside other
    nodes in the same process (tests, ``dobhsmic experiment --ros``).

    Args:
        bag_path: Bag directory to create (must not exist).
        topics: Topic names to record.
        use_sim_time: Stamp messages with ``/clock`` time instead of system time.
        node_name: Name of the recorder node.
        domain_id: ROS domain, or None for ``ROS_DOMAIN_ID``.
        types: ``{topic: 'pkg/msg/Type'}`` of topics to subscribe at once (reliable), without
            waiting for them to appear in the graph.
        gate_topic: One of ``types``, subscribed only once every other subscription of
            ``types`` has a matched publisher (or ``gate_timeout_s`` passed). A lockstep
            bridge that waits for its subscribers then starts only when the recorder is
            matched to everything (no first messages lost).
        gate_timeout_s: Upper bound of that wait.
    """

    def __init__(self, bag_path: str | Path, topics: list[str], *, use_sim_time: bool = False,
                 node_name: str = 'dobhsmic_recorder', domain_id: int | None = None,
                 types: dict[str, str] | None = None, gate_topic: str | None = None,
                 gate_timeout_s: float = 30.0) -> None:
        if not topics:
            raise ConfigError('topics: expected at least one topic, got none')
        self.bag_path = Path(bag_path)
        if self.bag_path.exists():
            raise ConfigError(f'bag path: expected a new path, got existing {self.bag_path}')
        self.topics = ['/' + t.lstrip('/') for t in topics]
        self._use_sim_time = use_sim_time
        self._node_name = node_name
        self._domain_id = domain_id
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._ready = threading.Event()
        self._error: BaseException | None = None
        self.counts: dict[str, int] = {t: 0 for t in self.topics}
        self._known_types = {'/' + k.lstrip('/'): v for k, v in (types or {}).items()}
        self._gate = None if gate_topic is None else '/' + gate_topic.lstrip('/')
        self._gate_timeout_s = gate_timeout_s
        self._subscriptions: dict[str, Any] = {}
        self.subscribed: dict[str, str] = {}

    def start(self, wait_for_topics_s: float = 0.0) -> None:
        """Start recording in a background thread.

        Args:
            wait_for_topics_s: Block until every topic is subscribed (or this timeout).
        """
        self._thread = threading.Thread(target=self._run, name='dobhsmic-recorder',
                                        daemon=True)
        self._thread.start()
        self._ready.wait(5.0)
        deadline = time.monotonic() + wait_for_topics_s
        while len(self.subscribed) < len(self.topics) and time.monotonic() < deadline:
            time.sleep(0.02)

    def stop(self) -> dict[str, int]:
        """Stop, close the bag and return the number of messages written per topic."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(10.0)
        if self._error is not None:
            raise self._error
        return dict(self.counts)

    def __enter__(self) -> Recorder:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def _run(self) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.parameter import Parameter
        from rclpy.signals import SignalHandlerOptions
        from rosbags.rosbag2 import StoragePlugin, Writer
        from rosbags.typesys import Stores, get_typestore

        typestore = get_typestore(Stores.ROS2_JAZZY)
        context = rclpy.Context()
        kwargs: dict[str, Any] = {}
        if self._domain_id is not None:
            kwargs['domain_id'] = self._domain_id
        writer = Writer(self.bag_path, version=9, storage_plugin=StoragePlugin.MCAP)
        node = None
        ex = None
        try:
            rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO,
                       **kwargs)
            node = rclpy.create_node(
                self._node_name, context=context,
                parameter_overrides=[Parameter('use_sim_time', value=self._use_sim_time)])
            ex = SingleThreadedExecutor(context=context)
            ex.add_node(node)
            writer.open()
            self._ready.set()
            connections: dict[str, Any] = {}
            for topic, type_name in self._known_types.items():
                if topic in self.topics and topic != self._gate:
                    self._subscribe(node, writer, typestore, connections, topic, type_name, [])
            gate_deadline = time.monotonic() + self._gate_timeout_s
            last_poll = 0.0
            while not self._stop.is_set() and context.ok():
                now = time.monotonic()
                gate = self._gate
                if gate is not None and gate not in connections and (
                        now > gate_deadline or all(
                            sub.get_publisher_count() >= 1
                            for sub in self._subscriptions.values())):
                    self._subscribe(node, writer, typestore, connections, gate,
                                    self._known_types[gate], [])
                if now - last_poll > 0.1 and len(connections) < len(self.topics):
                    last_poll = now
                    graph = dict(node.get_topic_names_and_types())
                    for topic in self.topics:
                        if topic in connections or not graph.get(topic):
                            continue
                        type_name = graph[topic][0]
                        infos = node.get_publishers_info_by_topic(topic)
                        self._subscribe(node, writer, typestore, connections, topic,
                                        type_name, infos)
                ex.spin_once(timeout_sec=0.02)
            # Drain what is already queued: until 0.2 s pass without a new message.
            total = -1
            quiet_until = time.monotonic() + 0.2
            while time.monotonic() < quiet_until and context.ok():
                ex.spin_once(timeout_sec=0.02)
                if sum(self.counts.values()) != total:
                    total = sum(self.counts.values())
                    quiet_until = time.monotonic() + 0.2
        except BaseException as exc:  # noqa: BLE001 - reported by stop()
            self._error = exc
            self._ready.set()
        finally:
            if ex is not None:
                ex.shutdown()
            if node is not None:
                node.destroy_node()
            try:
                writer.close()
            except Exception as exc:  # noqa: BLE001 - writer never opened
                self._error = self._error or exc
            context.try_shutdown()

    def _subscribe(self, node: Any, writer: Any, typestore: Any, connections: dict[str, Any],
                   topic: str, type_name: str, infos: list[Any]) -> None:
        """Add the bag connection and a raw subscription for one topic.

        The subscription is reliable unless a publisher found in the graph is best effort
        (then best effort), as ``ros2 bag record`` adapts; with no publisher known yet it is
        reliable (a reliable subscription only matches reliable publishers).
        """
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

        from dobhsmic.tools import import_message_type

        offered = [_rosbags_qos(i.qos_profile) for i in infos]
        reliable = all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
        latched = bool(infos) and all(
            i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
        qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST, depth=QOS_DEPTH,
            reliability=(ReliabilityPolicy.RELIABLE if reliable
                         else ReliabilityPolicy.BEST_EFFORT),
            durability=(DurabilityPolicy.TRANSIENT_LOCAL if latched
                        else DurabilityPolicy.VOLATILE))
        if not offered:
            offered = [_rosbags_qos(qos)]
        conn = writer.add_connection(topic, type_name, typestore=typestore,
                                     offered_qos_profiles=offered)
        connections[topic] = conn
        self._subscriptions[topic] = node.create_subscription(
            import_message_type(type_name), topic,
            self._make_callback(writer, conn, topic, node), qos, raw=True)
        self.subscribed[topic] = type_name

    def _make_callback(self, writer: Any, conn: Any, topic: str, node: Any) -> Any:
        clock = node.get_clock()

        def callback(data: bytes) -> None:
            writer.write(conn, clock.now().nanoseconds, data)
            self.counts[topic] += 1

        return callback


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``dobhsmic record``: record until Ctrl-C / SIGTERM / ``--duration``."""
    parser = argparse.ArgumentParser(prog='dobhsmic record',
                                     description='Record topics into a rosbag2 MCAP bag.')
    parser.add_argument('-o', '--output', required=True, help='bag directory to create')
    parser.add_argument('topics', nargs='+')
    parser.add_argument('--use-sim-time', action='store_true',
                        help='stamp messages with /clock time')
    parser.add_argument('--duration', type=float, default=None,
                        help='stop after this many wall-clock seconds')
    parser.add_argument('--type', dest='types', action='append', default=[],
                        metavar='TOPIC=TYPE', help='subscribe TOPIC as TYPE at once, without '
                        'waiting for the graph (repeatable)')
    parser.add_argument('--gate', default=None, metavar='TOPIC',
                        help='subscribe this --type topic last, once the others are matched')
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    try:
        types = dict(t.split('=', 1) for t in args.types)
        rec = Recorder(args.output, args.topics, use_sim_time=args.use_sim_time, types=types,
                       gate_topic=args.gate)
    except ConfigError as exc:
        print(f'dobhsmic record: {exc}', file=sys.stderr)
        return 2
    signals = SignalStop()
    stop = signals.event
    rec.start()
    print(f'recording {", ".join(rec.topics)} into {rec.bag_path} (Ctrl-C to stop)',
          file=sys.stderr, flush=True)
    deadline = None if args.duration is None else time.monotonic() + args.duration
    try:
        while not stop.is_set() and (deadline is None or time.monotonic() < deadline):
            stop.wait(0.1)
    finally:
        signals.restore()
        counts = rec.stop()
    for topic, n in counts.items():
        print(f'{topic}: {n} messages', file=sys.stderr, flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
