"""``dobhsmic record -o BAG TOPIC...``: record topics into a crash-safe rosbag2 MCAP bag.

Written with :class:`dobhsmic.tools.bag_writer.BagWriter`: a message the recorder received
reaches the disk within 0.25 s, so a SIGKILL loses at most that (``dobhsmic bag repair BAG``
then rebuilds the summary and ``metadata.yaml``); Ctrl-C, SIGTERM and SIGHUP finish the bag
within :data:`STOP_TIMEOUT_S` even while the topics keep publishing (what was sent before the
signal is drained first, for at most :data:`DRAIN_MAX_S`). ``dobhsmic record`` prints a
progress line every ``--progress-interval`` s (messages received per topic, and how many of
them are on disk).

Messages are taken from generic ``raw=True`` subscriptions by the recorder's own loop (no
executor: about 40 us per message instead of 150 us through ``spin_once``), every queued
message of every topic per pass, written in receive order with the CDR bytes unchanged. The
bag timestamp is the middleware's reception time (system time) or, with ``use_sim_time``,
the latest ``/clock`` received before the message; the MCAP publish time is the sender's
source timestamp.

Topics are subscribed as early as possible: a topic of the dobhsmic contract
(:data:`CONTRACT_TOPIC_TYPES`) or given with ``--type`` at once (reliable), before its
publisher exists, so discovery matches it as the publisher appears; any other topic as soon
as the graph shows it (polled every :data:`GRAPH_POLL_S`). See
:class:`dobhsmic.tools.record_topics.TopicSubscriber` for the second subscription that covers
a slow discovery match and best-effort publishers. A bag connection is created once a
publisher is matched (or at the first message), with the publishers' offered QoS; what a
publisher sends before the recorder's side of the match is complete never reaches the
recorder (on a loaded host that took up to 1.8 s, measured) and is reported as missed.

The summary printed at the end (:class:`RecordSummary`) gives messages per topic, the bag
duration, the messages a late subscription missed (the first received message's publisher
sequence number minus one) and drops (gaps in the sequence numbers while one publisher
feeds the topic).

Library use::

    rec = Recorder('out/run_bag', ['/joint_states', '/disturbance_observer/wrench'])
    rec.start()
    ...
    counts = rec.stop()     # {'/joint_states': 1234, ...}; rec.summary has the rest
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass, field
import faulthandler
import os
from pathlib import Path
import signal
import sys
import threading
import time
from typing import Any

from dobhsmic.core.errors import ConfigError
from dobhsmic.tools import SignalStop
from dobhsmic.tools.bag_writer import BagError, BagWriter, default_typestore
from dobhsmic.tools.record_topics import (
    CONTRACT_TOPIC_TYPES,
    RESUBSCRIBE_S,
    SimClock,
    TopicSubscriber,
)

#: The recorder's stop (drain, last chunk, summary, metadata) is bounded by this.
STOP_TIMEOUT_S = 1.7
#: After the bag is finished, the ROS teardown (node, context) is waited for this long.
TEARDOWN_S = 5.0
#: Messages sent before the stop and still queued are taken for at most this long.
DRAIN_MAX_S = 1.2
#: Sleep between two passes that found nothing, s.
IDLE_SLEEP_S = 0.001
#: Graph poll period (missing topics, unmatched subscriptions, new bag connections).
GRAPH_POLL_S = 0.05
#: In the drain, a topic that delivered nothing for this long is taken as idle (its
#: publisher stopped or is slow), s.
DRAIN_QUIET_S = 0.5
#: Default period of the ``dobhsmic record`` progress line, s (0: none).
PROGRESS_INTERVAL_S = 5.0
__all__ = ['CONTRACT_TOPIC_TYPES', 'RecordSummary', 'Recorder', 'main']


@dataclass
class RecordSummary:
    """What a recording holds.

    Attributes:
        bag_file: The MCAP file.
        counts: Messages written per requested topic.
        duration_s: Bag time from the first to the last message.
        missed_at_start: Per topic, messages its publisher sent before the subscription matched.
        drops: Per topic, gaps in the publisher's sequence numbers while recording.
        resubscribed: Per topic, second subscriptions added (a slow discovery match; while
            two exist, messages of the topic may be written slightly out of order).
        write_errors: Messages that could not be written (bag already closed).
        in_bag: Topics with a bag connection (matched or received); a requested topic
            outside it never had a matched publisher.
        not_drained: Topics still behind (nothing received that was sent after the stop)
            when the drain ended at :data:`DRAIN_MAX_S`.
        chunks: Chunks written.
        stop_s: Time from the stop request to the finished bag, s.
        size_bytes: File size.
    """

    bag_file: Path
    counts: dict[str, int]
    duration_s: float = 0.0
    missed_at_start: dict[str, int] = field(default_factory=dict)
    drops: dict[str, int] = field(default_factory=dict)
    resubscribed: dict[str, int] = field(default_factory=dict)
    write_errors: int = 0
    in_bag: set[str] = field(default_factory=set)
    not_drained: list[str] = field(default_factory=list)
    chunks: int = 0
    stop_s: float = 0.0
    size_bytes: int = 0

    def lines(self) -> list[str]:
        """The summary as printed by ``dobhsmic record`` (one ``TOPIC: N messages`` each)."""
        out = [f'recorded {self.duration_s:.3f} s into {self.bag_file} '
               f'({self.size_bytes / 1e6:.2f} MB, {self.chunks} chunks; finished '
               f'{self.stop_s:.2f} s after the stop)']
        out += [f'{topic}: {n} messages' + ('' if topic in self.in_bag else
                                             ' (not in the bag: no publisher was matched)')
                for topic, n in self.counts.items()]
        for topic, n in self.missed_at_start.items():
            if n:
                out.append(f'  {topic}: its publisher sent {n} messages before the recorder '
                           'matched it')
        for topic, n in self.resubscribed.items():
            if n:
                out.append(f'  {topic}: subscribed a second time ({n}x; the first subscription '
                           'had not matched its publisher)')
        lost = {t: n for t, n in self.drops.items() if n}
        out.append('drops: ' + (', '.join(f'{t} {n}' for t, n in lost.items()) if lost
                                else "none (no gap in the publishers' sequence numbers)"))
        if self.not_drained:
            out.append(f'drain: stopped after {DRAIN_MAX_S} s with {", ".join(self.not_drained)}'
                       ' behind (messages sent just before the stop may be missing)')
        if self.write_errors:
            out.append(f'write errors: {self.write_errors} messages arrived after the bag '
                       'was closed')
        return out


class Recorder:
    """Records topics into a crash-safe rosbag2 MCAP bag from a background thread.

    The recorder has its own rclpy context and node, so it can run beside other
    nodes in the same process (tests, ``dobhsmic experiment --ros``).

    Args:
        bag_path: Bag directory to create (must not exist).
        topics: Topic names to record.
        use_sim_time: Stamp messages with ``/clock`` time instead of system time.
        node_name: Name of the recorder node.
        domain_id: ROS domain, or None for ``ROS_DOMAIN_ID``.
        types: ``{topic: 'pkg/msg/Type'}`` to subscribe at once (besides the contract's).
        gate_topic: One of the topics subscribed at once, subscribed only once every other
            such subscription has a matched publisher (or ``gate_timeout_s`` passed). A
            lockstep bridge that waits for its subscribers then starts only when the
            recorder is matched to everything (no first messages lost).
        gate_timeout_s: Upper bound of that wait.
        flush_interval_s: Chunk age after which it is written (the loss bound on SIGKILL).
    """

    def __init__(self, bag_path: str | Path, topics: list[str], *, use_sim_time: bool = False,
                 node_name: str = 'dobhsmic_recorder', domain_id: int | None = None,
                 types: dict[str, str] | None = None, gate_topic: str | None = None,
                 gate_timeout_s: float = 30.0, flush_interval_s: float = 0.25) -> None:
        if not topics:
            raise ConfigError('topics: expected at least one topic, got none')
        self.bag_path = Path(bag_path)
        if self.bag_path.exists():
            raise ConfigError(f'bag path: expected a new path, got existing {self.bag_path}')
        self.topics = list(dict.fromkeys('/' + t.lstrip('/') for t in topics))
        known = dict(CONTRACT_TOPIC_TYPES)
        known.update({'/' + k.lstrip('/'): v for k, v in (types or {}).items()})
        self._known = {t: known[t] for t in self.topics if t in known}
        self._gate = None if gate_topic is None else '/' + gate_topic.lstrip('/')
        if self._gate is not None and self._gate not in self._known:
            raise ConfigError(f'gate topic: expected one of the typed topics {list(self._known)},'
                              f' got {self._gate}')
        self._use_sim_time = use_sim_time
        self._node_name = node_name
        self._domain_id = domain_id
        self._gate_timeout_s = gate_timeout_s
        self.writer = BagWriter(self.bag_path, flush_interval_s=flush_interval_s)
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._ready = threading.Event()
        self._bag_closed = threading.Event()
        self._error: BaseException | None = None
        self._subs: dict[str, TopicSubscriber] = {}
        self._clock = SimClock() if use_sim_time else None
        self._clock_sub: TopicSubscriber | None = None
        self._not_drained: list[str] = []
        self._started_s = 0.0
        self.summary: RecordSummary | None = None

    @property
    def subscribed(self) -> dict[str, str]:
        """``{topic: type}`` of the topics subscribed so far."""
        return {t: s.type_name for t, s in list(self._subs.items())}

    @property
    def counts(self) -> dict[str, int]:
        """Messages received per topic so far."""
        subs = dict(self._subs)
        return {t: subs[t].count if t in subs else 0 for t in self.topics}

    def start(self, wait_for_topics_s: float = 0.0) -> None:
        """Open the bag and start recording in a background thread.

        Args:
            wait_for_topics_s: Block until every topic is subscribed (or this timeout).

        Raises:
            BagError: When the bag cannot be created.
        """
        default_typestore()  # loaded before the first topic connects, not in its way
        self.writer.open()
        self._started_s = time.monotonic()
        self._thread = threading.Thread(target=self._run, name='dobhsmic-recorder',
                                        daemon=True)
        self._thread.start()
        self._ready.wait(10.0)
        deadline = time.monotonic() + wait_for_topics_s
        while len(self._subs) < len(self.topics) and time.monotonic() < deadline:
            time.sleep(0.02)

    def progress_line(self) -> str:
        """One line: elapsed time, messages received per topic and how many are on disk."""
        counts = self.counts
        on_disk = sum(self.writer.on_disk_counts().values())
        return (f'progress: {time.monotonic() - self._started_s:.1f} s, '
                f'{sum(counts.values())} messages ({on_disk} on disk in '
                f'{self.writer.chunks_written} chunks); '
                + ', '.join(f'{t} {n}' for t, n in counts.items()))

    def stop(self, timeout_s: float = STOP_TIMEOUT_S,
             teardown_s: float = TEARDOWN_S) -> dict[str, int]:
        """Stop, finish the bag (within ``timeout_s``) and return the messages per topic.

        When the ROS thread does not finish the bag in time it is closed from here all the
        same (messages arriving later are counted as write errors). Then the ROS teardown
        (subscriptions, node, context) is waited for up to ``teardown_s``.
        """
        t0 = time.monotonic()
        self._stop.set()
        if self._thread is not None:
            self._bag_closed.wait(timeout_s)  # the ROS teardown may go on after it
        self.writer.close()
        self.summary = self._summarize()
        self.summary.stop_s = time.monotonic() - t0
        self.join(teardown_s)
        if self._error is not None:
            raise self._error
        return dict(self.summary.counts)

    def join(self, timeout_s: float) -> None:
        """Wait for the ROS thread's teardown (after :meth:`stop`)."""
        if self._thread is not None:
            self._thread.join(timeout_s)

    def alive(self) -> bool:
        """True while the ROS thread still runs (after a timed-out :meth:`stop`)."""
        return self._thread is not None and self._thread.is_alive()

    def __enter__(self) -> Recorder:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def _summarize(self) -> RecordSummary:
        subs = dict(self._subs)
        path = self.writer.file_path
        w = self.writer
        return RecordSummary(
            bag_file=path, counts=self.counts,
            duration_s=max(0, w.end_ns - w.start_ns) * 1e-9 if w.chunks_written else 0.0,
            missed_at_start={t: s.missed_at_start for t, s in subs.items()},
            drops={t: s.drops for t, s in subs.items()},
            resubscribed={t: s.resubscriptions for t, s in subs.items()},
            write_errors=sum(s.write_errors for s in subs.values()),
            in_bag={t for t, s in subs.items() if s.in_bag}, not_drained=self._not_drained,
            chunks=w.chunks_written, size_bytes=path.stat().st_size if path.exists() else 0)

    def _run(self) -> None:
        import rclpy
        from rclpy.signals import SignalHandlerOptions

        context = rclpy.Context()
        kwargs: dict[str, Any] = {}
        if self._domain_id is not None:
            kwargs['domain_id'] = self._domain_id
        node = None
        try:
            rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO,
                       **kwargs)
            node = rclpy.create_node(self._node_name, context=context, enable_rosout=False,
                                     start_parameter_services=False)
            if self._clock is not None:  # /clock taken first, recorded only when asked
                self._clock_sub = TopicSubscriber(self.writer, '/clock',
                                                  CONTRACT_TOPIC_TYPES['/clock'],
                                                  record='/clock' in self.topics)
                self._clock_sub.subscribe(node)
                if '/clock' in self.topics:
                    self._subs['/clock'] = self._clock_sub
            for topic, type_name in self._known.items():
                if topic != self._gate and topic not in self._subs:
                    self._add(node, topic, type_name)
            self._ready.set()
            self._spin(node, context)
            self._drain(context)
            self._connect_matched()  # a matched topic is in the bag, 0 messages or more
        except BaseException as exc:  # noqa: BLE001 - reported by stop()
            self._error = exc
        finally:
            self._ready.set()
            self.writer.close()  # the bag first: the ROS teardown can be slow on a loaded host
            self._bag_closed.set()
            for sub in self._all_subs():
                sub.destroy(node)
            if node is not None:
                node.destroy_node()
            context.try_shutdown()

    def _all_subs(self) -> list[TopicSubscriber]:
        subs = list(self._subs.values())
        if self._clock_sub is not None and self._clock_sub not in subs:
            subs.insert(0, self._clock_sub)
        return subs

    def _connect_matched(self) -> None:
        """Give every matched topic its bag connection (a topic matched is in the bag)."""
        for sub in self._all_subs():
            try:
                sub.connect_if_matched()
            except BagError:  # closed by a timed-out stop(): nothing more goes in
                return

    def _add(self, node: Any, topic: str, type_name: str, best_effort: bool = False) -> None:
        sub = TopicSubscriber(self.writer, topic, type_name)
        sub.subscribe(node, best_effort)
        self._subs[topic] = sub

    def _take_pass(self) -> int:
        """Take every queued message of every topic, write them in receive order.

        Returns:
            Messages taken.
        """
        batch: list[tuple[int, TopicSubscriber, bytes, dict[str, Any]]] = []
        for sub in self._all_subs():
            sub.take(batch)
        batch.sort(key=lambda item: item[0])
        clock = self._clock
        for received_ns, sub, data, info in batch:
            if sub is self._clock_sub and clock is not None:
                clock.update(data)
            if sub.recording:
                sub.record(data, info, received_ns if clock is None else clock.now_ns,
                           publish_ns=None if clock is not None else info.get(
                               'source_timestamp'))
        return len(batch)

    def _spin(self, node: Any, context: Any) -> None:
        gate_deadline = time.monotonic() + self._gate_timeout_s
        next_poll = 0.0
        while not self._stop.is_set() and context.ok():
            if not self._take_pass():
                time.sleep(IDLE_SLEEP_S)
            now = time.monotonic()
            if now < next_poll:
                continue
            next_poll = now + GRAPH_POLL_S
            self._connect_matched()
            gate = self._gate
            if gate is not None and gate not in self._subs and (
                    now > gate_deadline or all(s.matched() for s in self._subs.values())):
                self._add(node, gate, self._known[gate])
            if len(self._subs) < len(self.topics):
                self._poll_graph(node)
            for sub in list(self._subs.values()):
                if sub.refresh(node):
                    print(f'{sub.topic}: subscribed a second time (the first subscription had '
                          f'not matched its publisher {RESUBSCRIBE_S} s after the graph showed '
                          'it)', file=sys.stderr, flush=True)

    def _poll_graph(self, node: Any) -> None:
        graph = dict(node.get_topic_names_and_types())
        for topic in self.topics:
            if topic not in self._subs and topic != self._gate and graph.get(topic):
                infos = node.get_publishers_info_by_topic(topic)
                best_effort = bool(infos) and all(
                    int(i.qos_profile.reliability) == 2 for i in infos)  # BEST_EFFORT
                self._add(node, topic, graph[topic][0], best_effort)

    def _drain(self, context: Any) -> None:
        """Take what was sent before the stop and is still queued.

        Done when every topic that delivered messages has delivered one sent at or after
        the stop (source timestamps: one clock on one host) or been idle for
        :data:`DRAIN_QUIET_S` (its publisher stopped, or sends slowly), or after
        :data:`DRAIN_MAX_S` (the topics still behind are named in the summary). Empty queues
        alone are not a criterion: on a loaded machine the middleware's delivery lags the
        publishers (a few empty passes in a row do not mean that nothing is in transit).
        """
        stop_ns = time.time_ns()
        start = time.monotonic()
        while context.ok():
            taken = self._take_pass()
            now = time.monotonic()
            behind = [t for t, s in self._subs.items() if s.count and s.last_source_ns < stop_ns
                      and now - max(s.last_receive_s, start) < DRAIN_QUIET_S]
            if not behind:
                return
            if now - start >= DRAIN_MAX_S:
                self._not_drained = behind
                return
            if not taken:
                time.sleep(IDLE_SLEEP_S)


class _RecordSignals(SignalStop):
    SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``dobhsmic record``: record until Ctrl-C / SIGTERM / ``--duration``."""
    parser = argparse.ArgumentParser(prog='dobhsmic record',
                                     description='Record topics into a rosbag2 MCAP bag '
                                     '(crash-safe: `dobhsmic bag repair` recovers a killed one).')
    parser.add_argument('-o', '--output', required=True, help='bag directory to create')
    parser.add_argument('topics', nargs='+')
    parser.add_argument('--use-sim-time', action='store_true',
                        help='stamp messages with /clock time')
    parser.add_argument('--duration', type=float, default=None,
                        help='stop after this many wall-clock seconds')
    parser.add_argument('--type', dest='types', action='append', default=[],
                        metavar='TOPIC=TYPE', help='subscribe TOPIC as TYPE at once, without '
                        'waiting for the graph (repeatable; dobhsmic topics are known)')
    parser.add_argument('--gate', default=None, metavar='TOPIC',
                        help='subscribe this typed topic last, once the others are matched')
    parser.add_argument('--flush-interval', type=float, default=0.25, metavar='S',
                        help='write the open chunk at least this often (default 0.25 s)')
    parser.add_argument('--progress-interval', type=float, default=PROGRESS_INTERVAL_S,
                        metavar='S', help='print a progress line this often (default '
                        f'{PROGRESS_INTERVAL_S:g} s; 0: never)')
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    try:
        types = dict(t.split('=', 1) for t in args.types)
        rec = Recorder(args.output, args.topics, use_sim_time=args.use_sim_time, types=types,
                       gate_topic=args.gate, flush_interval_s=args.flush_interval)
        signals = _RecordSignals()
        rec.start()
    except (ConfigError, BagError, ValueError) as exc:
        print(f'dobhsmic record: {exc}', file=sys.stderr)
        return 2
    print(f'recording {", ".join(rec.topics)} into {rec.bag_path} (Ctrl-C to stop)',
          file=sys.stderr, flush=True)
    deadline = None if args.duration is None else time.monotonic() + args.duration
    stop = signals.event
    code = 0
    period = args.progress_interval
    next_progress = time.monotonic() + period
    try:
        while not stop.is_set() and (deadline is None or time.monotonic() < deadline):
            stop.wait(0.1 if period <= 0 else min(0.1, period))
            if 0 < period and time.monotonic() >= next_progress and not stop.is_set():
                next_progress = time.monotonic() + period
                print(rec.progress_line(), file=sys.stderr, flush=True)
    finally:
        try:
            rec.stop(teardown_s=0.0)  # the summary first, the ROS teardown after it
        except Exception as exc:  # noqa: BLE001 - reported, the bag is closed regardless
            print(f'dobhsmic record: recording failed: {exc!r}', file=sys.stderr)
            code = 1
        signals.restore()
    if rec.summary is not None:
        print('\n'.join(rec.summary.lines()), file=sys.stderr, flush=True)
    if rec.alive():  # the bag is finished; give the ROS teardown (slow when loaded) time
        rec.join(TEARDOWN_S)
    if rec.alive():  # stuck: the bag is complete, leave without the teardown
        print(f'dobhsmic record: the bag is complete but the ROS teardown did not finish in '
              f'{STOP_TIMEOUT_S + TEARDOWN_S} s; exiting without it. Its stack:',
              file=sys.stderr, flush=True)
        faulthandler.dump_traceback(file=sys.stderr, all_threads=True)
        sys.stderr.flush()
        os._exit(code)
    return code


if __name__ == '__main__':
    sys.exit(main())
