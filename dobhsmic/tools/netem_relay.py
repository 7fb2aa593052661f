"""Delay and loss between two network interfaces, in user space (for kernels without netem).

``python -m dobhsmic.tools.netem_relay IF_A IF_B --delay-ms 5 --loss 0.01 --seed 0`` bridges
two interfaces at the Ethernet level: every frame received on one (AF_PACKET raw socket) is
sent out of the other ``delay`` later, except a seeded fraction ``loss`` that is dropped.
Transparent to everything above (ARP, IPv4 multicast discovery, unicast DDS traffic), so
two network namespaces joined through it behave like two hosts on a slow, lossy link. Run it
where both interfaces live (typically a middle namespace with one end of two veth pairs;
``test/netns_lab.py`` builds that set-up). Root (CAP_NET_RAW) is needed.

Details:

- The delay is counted from the KERNEL's receive time of each frame (``SO_TIMESTAMPNS``), not
  from when the relay got round to reading it: a relay woken late does not add its own
  latency to the emulated one. Frames are delayed first-in first-out per direction (a
  constant delay never reorders).
- The relay measures itself with those timestamps and reports them on exit, per direction:
  the achieved hold of every frame (kernel receive -> sent on; min / median / p99 / max),
  how long frames waited in the kernel before the relay read them (``wait_ms_*``: the relay
  falling behind shows there), frames held more than 1 ms beyond the delay (``late``),
  frames the kernel dropped before the relay could read them (``kernel_drops``,
  ``PACKET_STATISTICS``), frames the kernel refused to send (``send_errors``) and its own
  CPU time (``cpu_s``). Every frame lost on the link is accounted for: ``dropped`` (on
  purpose), ``kernel_drops`` or ``send_errors``.
- IPv4/UDP frames get their UDP checksum set to 0 ("not computed", allowed by RFC 768 for
  IPv4): a frame captured from a veth still carries the sender's checksum offload state
  (the checksum is not filled in), and a frame re-sent from user space would otherwise be
  dropped by the receiver's UDP layer.
- Frames the relay sends itself (``PACKET_OUTGOING``) are never forwarded back.
- An outage of the link: SIGUSR1 takes it down (every frame dropped, counted as
  ``outage_dropped``, frames already in flight are delivered), SIGUSR2 brings it back.
- Cost: one Python ``recvmsg`` and ``send`` per frame (about 20-40 us of CPU each on this
  machine; ``cpu_s`` reports it): run it under ``--fifo`` so that a loaded machine does
  not add its scheduling delays to the emulated ones.

This is what the repository's multi-host tests use (``tc qdisc ... netem`` is missing from
this kernel). Ctrl-C / SIGTERM prints the statistics as one JSON line and exits 0.
"""

from __future__ import annotations

import argparse
from array import array
from collections import deque
from dataclasses import dataclass, field
import json
import os
import random
import resource
import select
import signal
import socket
import struct
import sys
import time
from typing import Any

from dobhsmic.core.errors import ConfigError

ETH_P_ALL = 0x0003
PACKET_OUTGOING = 4
MAX_FRAME = 65536
SOL_PACKET = 263
PACKET_STATISTICS = 6
SO_TIMESTAMPNS = 35
"""Linux socket options (``<linux/if_packet.h>``, ``<asm/socket.h>``); Python's socket
module does not name them."""
_TIMESPEC = struct.Struct('@qq')
_ANC_SIZE = socket.CMSG_SPACE(_TIMESPEC.size)
LATE_MS = 1.0
"""A frame held more than this beyond the delay counts as ``late``, ms."""


def _quantiles_ms(values_ns: array, prefix: str) -> dict[str, float]:
    """``{prefix}min``, ``median``, ``p99``, ``max`` of ``values_ns`` in ms (0 if empty)."""
    if not values_ns:
        return {f'{prefix}{k}': 0.0 for k in ('min', 'median', 'p99', 'max')}
    v = sorted(values_ns)
    n = len(v)
    return {f'{prefix}min': v[0] * 1e-6, f'{prefix}median': v[n // 2] * 1e-6,
            f'{prefix}p99': v[min(n - 1, (99 * n) // 100)] * 1e-6, f'{prefix}max': v[-1] * 1e-6}


@dataclass
class DirectionStats:
    """Counters and the relay's own timestamps of one direction.

    Attributes:
        received: Frames received.
        forwarded: Frames sent on.
        dropped: Frames dropped on purpose (``loss``).
        outage_dropped: Frames dropped while the link was down (SIGUSR1 .. SIGUSR2).
        send_errors: Frames the kernel refused to send.
        kernel_drops: Frames the kernel dropped before the relay read them.
        late: Frames held more than :data:`LATE_MS` beyond the delay.
        hold_ns: Achieved hold of every forwarded frame (kernel receive -> sent), ns.
        wait_ns: Kernel receive -> read by the relay, of every received frame, ns.
    """

    received: int = 0
    forwarded: int = 0
    dropped: int = 0
    outage_dropped: int = 0
    send_errors: int = 0
    kernel_drops: int = 0
    late: int = 0
    hold_ns: array = field(default_factory=lambda: array('q'), repr=False)
    wait_ns: array = field(default_factory=lambda: array('q'), repr=False)
    _pending: deque[tuple[int, int, bytes]] = field(default_factory=deque, repr=False)

    def summary(self) -> dict[str, Any]:
        """Counters, loss fraction, hold and wait quantiles in ms."""
        out: dict[str, Any] = {k: getattr(self, k) for k in (
            'received', 'forwarded', 'dropped', 'outage_dropped', 'send_errors', 'kernel_drops',
            'late')}
        out['loss_fraction'] = self.dropped / self.received if self.received else 0.0
        out.update(_quantiles_ms(self.hold_ns, 'hold_ms_'))
        out['hold_ms_mean'] = (1e-6 * sum(self.hold_ns) / len(self.hold_ns)
                               if self.hold_ns else 0.0)
        out.update(_quantiles_ms(self.wait_ns, 'wait_ms_'))
        return out


def zero_udp_checksum(frame: bytearray) -> None:
    """Set the UDP checksum of an IPv4/UDP Ethernet frame (first fragment) to 0, in place."""
    if len(frame) < 34 or frame[12:14] != b'\x08\x00' or frame[23] != 17:
        return
    ihl = (frame[14] & 0x0F) * 4
    frag_offset = ((frame[20] & 0x1F) << 8) | frame[21]
    if frag_offset == 0 and len(frame) >= 14 + ihl + 8:
        frame[14 + ihl + 6:14 + ihl + 8] = b'\0\0'


def kernel_receive_ns(ancdata: list[tuple[int, int, bytes]], fallback_ns: int) -> int:
    """The ``SCM_TIMESTAMPNS`` receive time (CLOCK_REALTIME ns) in ``ancdata``, or the fallback."""
    for level, kind, data in ancdata:
        if level == socket.SOL_SOCKET and kind == SO_TIMESTAMPNS and len(data) >= _TIMESPEC.size:
            sec, nsec = _TIMESPEC.unpack_from(data)
            return sec * 1_000_000_000 + nsec
    return fallback_ns


class NetemRelay:
    """Forward frames between two interfaces with a delay and a seeded loss.

    Args:
        if_a: First interface.
        if_b: Second interface.
        delay_s: One-way delay added to every frame, s (>= 0).
        loss: Fraction of frames dropped, per direction, in [0, 1).
        seed: Seed of the drop decisions.
    """

    def __init__(self, if_a: str, if_b: str, delay_s: float = 0.0, loss: float = 0.0,
                 seed: int = 0) -> None:
        if delay_s < 0.0 or not 0.0 <= loss < 1.0:
            raise ConfigError(f'delay_s, loss: expected >= 0 and [0, 1), got {delay_s}, {loss}')
        self.delay_s = float(delay_s)
        self.delay_ns = int(round(delay_s * 1e9))
        self.late_ns = self.delay_ns + int(LATE_MS * 1e6)
        self.loss = float(loss)
        self._rng = random.Random(seed)
        self.names = (if_a, if_b)
        self.socks = [self._open(if_a), self._open(if_b)]
        self.stats = {f'{if_a}->{if_b}': DirectionStats(), f'{if_b}->{if_a}': DirectionStats()}
        self._dirs = list(self.stats.values())
        self._running = True
        self.link_up = True
        self._cpu0 = self._cpu_s()

    @staticmethod
    def _open(name: str) -> socket.socket:
        sock = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.htons(ETH_P_ALL))
        sock.bind((name, 0))
        sock.setblocking(False)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
        sock.setsockopt(socket.SOL_SOCKET, SO_TIMESTAMPNS, 1)
        return sock

    @staticmethod
    def _cpu_s() -> float:
        usage = resource.getrusage(resource.RUSAGE_SELF)
        return usage.ru_utime + usage.ru_stime

    def stop(self, *_: object) -> None:
        """Make :meth:`run` return (signal-handler compatible)."""
        self._running = False

    def set_link(self, up: bool) -> None:
        """Take the link down (``False``: every frame dropped) or bring it back."""
        self.link_up = bool(up)

    def run(self, duration_s: float | None = None) -> dict[str, Any]:
        """Relay until :meth:`stop` (or ``duration_s``); return the statistics."""
        end = None if duration_s is None else time.monotonic_ns() + int(duration_s * 1e9)
        while self._running and (end is None or time.monotonic_ns() < end):
            timeout = (self._next_due_ns() - time.monotonic_ns()) * 1e-9
            ready, _, _ = select.select(self.socks, [], [], min(max(timeout, 0.0), 0.05))
            for sock in ready:
                self._receive(self.socks.index(sock))
            self._release(time.monotonic_ns())
        return self.summary()

    def summary(self) -> dict[str, Any]:
        """Statistics per direction, the settings and the relay's CPU time."""
        for side, stats in enumerate(self._dirs):
            stats.kernel_drops += self._kernel_drops(side)
        return {'delay_ms': 1e3 * self.delay_s, 'loss': self.loss, 'late_ms': LATE_MS,
                'cpu_s': self._cpu_s() - self._cpu0,
                **{k: v.summary() for k, v in self.stats.items()}}

    def _kernel_drops(self, side: int) -> int:
        """Frames the kernel dropped on ``side``'s socket since the last call."""
        try:
            raw = self.socks[side].getsockopt(SOL_PACKET, PACKET_STATISTICS, 8)
        except OSError:
            return 0
        return int(struct.unpack('II', raw)[1])

    def close(self) -> None:
        """Close the sockets."""
        for sock in self.socks:
            sock.close()

    def _next_due_ns(self) -> int:
        due = [d._pending[0][0] for d in self._dirs if d._pending]
        return min(due) if due else time.monotonic_ns() + 50_000_000

    def _receive(self, side: int) -> None:
        stats = self._dirs[side]
        sock = self.socks[side]
        while True:
            try:
                data, ancdata, _, addr = sock.recvmsg(MAX_FRAME, _ANC_SIZE)
            except BlockingIOError:
                return
            if addr[2] == PACKET_OUTGOING:
                continue
            now = time.monotonic_ns()
            wall = time.time_ns()
            # The kernel's receive time, on the monotonic clock (never later than now).
            received = min(now, now - (wall - kernel_receive_ns(ancdata, wall)))
            stats.received += 1
            stats.wait_ns.append(now - received)
            if not self.link_up:
                stats.outage_dropped += 1
                continue
            if self.loss and self._rng.random() < self.loss:
                stats.dropped += 1
                continue
            frame = bytearray(data)
            zero_udp_checksum(frame)
            stats._pending.append((received + self.delay_ns, received, bytes(frame)))

    def _release(self, now: int) -> None:
        for side, stats in enumerate(self._dirs):
            out = self.socks[1 - side]
            while stats._pending and stats._pending[0][0] <= now:
                _, received, frame = stats._pending.popleft()
                try:
                    out.send(frame)
                except OSError:
                    stats.send_errors += 1
                    continue
                hold = time.monotonic_ns() - received
                stats.forwarded += 1
                stats.hold_ns.append(hold)
                if hold > self.late_ns:
                    stats.late += 1


def main(argv: list[str] | None = None) -> int:
    """Entry point: relay until Ctrl-C / SIGTERM / ``--duration``; print the statistics."""
    parser = argparse.ArgumentParser(prog='python -m dobhsmic.tools.netem_relay',
                                     description='Delay and drop Ethernet frames between two '
                                     'interfaces (user-space netem). SIGUSR1 / SIGUSR2: '
                                     'link down / up.')
    parser.add_argument('if_a')
    parser.add_argument('if_b')
    parser.add_argument('--delay-ms', type=float, default=0.0, help='one-way delay, ms')
    parser.add_argument('--loss', type=float, default=0.0, help='drop fraction, e.g. 0.01')
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--duration', type=float, default=None, help='stop after S seconds')
    parser.add_argument('--fifo', type=int, default=0, metavar='PRIORITY',
                        help='run under SCHED_FIFO at this priority (1-99; root), so a loaded '
                        'machine does not add its scheduling delays to the emulated ones')
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    if args.fifo:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(args.fifo))
        except (OSError, ValueError) as exc:
            print(f'netem_relay: SCHED_FIFO {args.fifo} refused ({exc}); running without',
                  file=sys.stderr)
    try:
        relay = NetemRelay(args.if_a, args.if_b, args.delay_ms * 1e-3, args.loss, args.seed)
    except (ConfigError, OSError) as exc:
        print(f'netem_relay: {exc}', file=sys.stderr)
        return 2
    signal.signal(signal.SIGINT, relay.stop)
    signal.signal(signal.SIGTERM, relay.stop)
    signal.signal(signal.SIGUSR1, lambda *_: relay.set_link(False))
    signal.signal(signal.SIGUSR2, lambda *_: relay.set_link(True))
    print(f'relaying {args.if_a} <-> {args.if_b}: delay {args.delay_ms} ms, loss {args.loss}',
          file=sys.stderr, flush=True)
    try:
        stats = relay.run(args.duration)
    finally:
        relay.close()
    print(json.dumps(stats), flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
