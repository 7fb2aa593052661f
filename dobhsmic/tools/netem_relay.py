"""Delay and loss between two network interfaces, in user space (for kernels without netem).

``python -m dobhsmic.tools.netem_relay IF_A IF_B --delay-ms 5 --loss 0.01 --seed 0`` bridges
two interfaces at the Ethernet level: every frame received on one (AF_PACKET raw socket) is
sent out of the other ``delay`` later, except a seeded fraction ``loss`` that is dropped.
Transparent to everything above (ARP, IPv4 multicast discovery, unicast DDS traffic), so
two network namespaces joined through it behave like two hosts on a slow, lossy link. Run it
where both interfaces live (typically a middle namespace with one end of two veth pairs;
``test/netns_lab.py`` builds that set-up). Root (CAP_NET_RAW) is needed.

Details:

- Frames are delayed first-in first-out per direction (a constant delay never reorders);
  the achieved hold time of every frame is measured and summarized on exit.
- IPv4/UDP frames get their UDP checksum set to 0 ("not computed", allowed by RFC 768 for
  IPv4): a frame captured from a veth still carries the sender's checksum offload state
  (the checksum is not filled in), and a frame re-sent from user space would otherwise be
  dropped by the receiver's UDP layer.
- Frames the relay sends itself (``PACKET_OUTGOING``) are never forwarded back.

This is what the repository's multi-host tests use (``tc qdisc ... netem`` is missing from
this kernel). Ctrl-C / SIGTERM prints the statistics as one JSON line and exits 0.
"""

from __future__ import annotations

import argparse
from collections import deque
from dataclasses import asdict, dataclass, field
import json
import os
import random
import select
import signal
import socket
import sys
import time
from typing import Any

from dobhsmic.core.errors import ConfigError

ETH_P_ALL = 0x0003
PACKET_OUTGOING = 4
MAX_FRAME = 65536


@dataclass
class DirectionStats:
    """Counters of one direction.

    Attributes:
        received: Frames received.
        forwarded: Frames sent on.
        dropped: Frames dropped on purpose (``loss``).
        send_errors: Frames the kernel refused to send.
        hold_s_sum: Sum of the achieved hold times of the forwarded frames.
        hold_s_max: Longest hold time.
        hold_s_min: Shortest hold time.
    """

    received: int = 0
    forwarded: int = 0
    dropped: int = 0
    send_errors: int = 0
    hold_s_sum: float = 0.0
    hold_s_max: float = 0.0
    hold_s_min: float = float('inf')
    _pending: deque[tuple[float, float, bytes]] = field(default_factory=deque, repr=False)

    def summary(self) -> dict[str, Any]:
        """Counters, loss fraction and hold times in ms."""
        out = {k: v for k, v in asdict(self).items() if not k.startswith('_')
               and not k.startswith('hold')}
        n = self.forwarded
        out['loss_fraction'] = self.dropped / self.received if self.received else 0.0
        out['hold_ms_mean'] = 1e3 * self.hold_s_sum / n if n else 0.0
        out['hold_ms_min'] = 1e3 * self.hold_s_min if n else 0.0
        out['hold_ms_max'] = 1e3 * self.hold_s_max
        return out


def zero_udp_checksum(frame: bytearray) -> None:
    """Set the UDP checksum of an IPv4/UDP Ethernet frame (first fragment) to 0, in place."""
    if len(frame) < 34 or frame[12:14] != b'\x08\x00' or frame[23] != 17:
        return
    ihl = (frame[14] & 0x0F) * 4
    frag_offset = ((frame[20] & 0x1F) << 8) | frame[21]
    if frag_offset == 0 and len(frame) >= 14 + ihl + 8:
        frame[14 + ihl + 6:14 + ihl + 8] = b'\0\0'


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
        self.loss = float(loss)
        self._rng = random.Random(seed)
        self.names = (if_a, if_b)
        self.socks = [self._open(if_a), self._open(if_b)]
        self.stats = {f'{if_a}->{if_b}': DirectionStats(), f'{if_b}->{if_a}': DirectionStats()}
        self._dirs = list(self.stats.values())
        self._running = True

    @staticmethod
    def _open(name: str) -> socket.socket:
        sock = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.htons(ETH_P_ALL))
        sock.bind((name, 0))
        sock.setblocking(False)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
        return sock

    def stop(self, *_: object) -> None:
        """Make :meth:`run` return (signal-handler compatible)."""
        self._running = False

    def run(self, duration_s: float | None = None) -> dict[str, Any]:
        """Relay until :meth:`stop` (or ``duration_s``); return the statistics."""
        end = None if duration_s is None else time.monotonic() + duration_s
        while self._running and (end is None or time.monotonic() < end):
            timeout = self._next_due() - time.monotonic()
            ready, _, _ = select.select(self.socks, [], [], min(max(timeout, 0.0), 0.05))
            now = time.monotonic()
            for sock in ready:
                self._receive(self.socks.index(sock), now)
            self._release(time.monotonic())
        return self.summary()

    def summary(self) -> dict[str, Any]:
        """Statistics per direction and the settings."""
        return {'delay_ms': 1e3 * self.delay_s, 'loss': self.loss,
                **{k: v.summary() for k, v in self.stats.items()}}

    def close(self) -> None:
        """Close the sockets."""
        for sock in self.socks:
            sock.close()

    def _next_due(self) -> float:
        due = [d._pending[0][0] for d in self._dirs if d._pending]
        return min(due) if due else time.monotonic() + 0.05

    def _receive(self, side: int, now: float) -> None:
        stats = self._dirs[side]
        sock = self.socks[side]
        while True:
            try:
                data, addr = sock.recvfrom(MAX_FRAME)
            except BlockingIOError:
                return
            if addr[2] == PACKET_OUTGOING:
                continue
            stats.received += 1
            if self.loss and self._rng.random() < self.loss:
                stats.dropped += 1
                continue
            frame = bytearray(data)
            zero_udp_checksum(frame)
            stats._pending.append((now + self.delay_s, now, bytes(frame)))

    def _release(self, now: float) -> None:
        for side, stats in enumerate(self._dirs):
            out = self.socks[1 - side]
            while stats._pending and stats._pending[0][0] <= now:
                _, received, frame = stats._pending.popleft()
                try:
                    out.send(frame)
                except OSError:
                    stats.send_errors += 1
                    continue
                hold = time.monotonic() - received
                stats.forwarded += 1
                stats.hold_s_sum += hold
                stats.hold_s_max = max(stats.hold_s_max, hold)
                stats.hold_s_min = min(stats.hold_s_min, hold)


def main(argv: list[str] | None = None) -> int:
    """Entry point: relay until Ctrl-C / SIGTERM / ``--duration``; print the statistics."""
    parser = argparse.ArgumentParser(prog='python -m dobhsmic.tools.netem_relay',
                                     description='Delay and drop Ethernet frames between two '
                                     'interfaces (user-space netem).')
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
