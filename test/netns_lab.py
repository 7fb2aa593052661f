"""Two "hosts" on one machine: network namespaces joined through the user-space netem relay.

::

    ns A (10.R.0.1/24)  veth a0 ── a1  ┐                    ┌  b1 ── b0 veth  ns B (10.R.0.2/24)
                                       └ ns M: netem_relay ─┘

``A`` and ``B`` each have a loopback and one interface in one subnet; ``M`` holds the other
ends of the two veth pairs and runs :mod:`dobhsmic.tools.netem_relay` between them (delay,
seeded loss). IPv6 is off on the veths (no router or multicast-listener chatter through the
relay). Names carry the process id, so parallel runs do not collide. Root is needed;
:func:`unavailable` gives the reason when this machine cannot do it.

DDS in the namespaces: ``FASTDDS_BUILTIN_TRANSPORTS=UDPv4`` (otherwise Fast DDS would talk
through shared memory, which namespaces do not separate, and bypass the relay) and
``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET`` (multicast discovery through the relay), or static
peers (:meth:`NetnsLab.ros_env`).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
import shutil
import signal
import subprocess
import sys
import time
from typing import Any

DDS_PROFILE = Path(__file__).resolve().parents[1] / 'config' / 'fastdds_multihost.xml'
PROFILE_VARIABLES = ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')
"""Fast DDS 2.x (Jazzy) and 3.x read the profile file named by these."""


def _ip(*args: str, check: bool = True) -> subprocess.CompletedProcess[str]:
    return subprocess.run(['ip', *args], capture_output=True, text=True, check=check,
                          timeout=30)


def unavailable() -> str | None:
    """Why network namespaces cannot be used here, or None."""
    if os.name != 'posix' or shutil.which('ip') is None:
        return 'the ip command (iproute2) is not installed'
    if os.geteuid() != 0:
        return 'network namespaces need root'
    name = f'dbxprobe{os.getpid() % 100000}'
    try:
        result = _ip('netns', 'add', name, check=False)
        if result.returncode != 0:
            return f'ip netns add failed: {result.stderr.strip()}'
        veth = _ip('link', 'add', f'{name[:9]}x', 'type', 'veth', 'peer', 'name',
                   f'{name[:9]}y', check=False)
        if veth.returncode != 0:
            return f'veth pairs unavailable: {veth.stderr.strip()}'
        _ip('link', 'del', f'{name[:9]}x', check=False)
    finally:
        _ip('netns', 'del', name, check=False)
    return None


class NetnsLab:
    """Create, use and remove the namespaces (a context manager).

    Args:
        delay_ms: One-way delay of the relay, ms.
        loss: Drop fraction of the relay, per direction.
        seed: Seed of the drops.
        fifo: SCHED_FIFO priority of the relay (0: normal scheduling).
    """

    def __init__(self, delay_ms: float = 0.0, loss: float = 0.0, seed: int = 0,
                 fifo: int = 20) -> None:
        tag = f'{os.getpid() % 100000}'
        self.ns = {'a': f'dbx{tag}a', 'b': f'dbx{tag}b', 'm': f'dbx{tag}m'}
        self.ifs = {k: f'dx{tag}{k}' for k in ('a0', 'a1', 'b0', 'b1')}
        octet = 100 + os.getpid() % 150
        self.addr = {'a': f'10.{octet}.0.1', 'b': f'10.{octet}.0.2'}
        self.delay_ms = delay_ms
        self.loss = loss
        self.seed = seed
        self.fifo = fifo
        self.relay: subprocess.Popen[str] | None = None
        self.relay_stats: dict[str, Any] = {}
        self.udp_before: dict[str, dict[str, int]] = {}

    def __enter__(self) -> NetnsLab:
        try:
            self.up()
        except BaseException:
            self.down()
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        self.down()

    def exec_argv(self, host: str, argv: list[str]) -> list[str]:
        """``argv`` run inside namespace ``host`` ('a', 'b' or 'm')."""
        return ['ip', 'netns', 'exec', self.ns[host], *argv]

    def ros_env(self, base: dict[str, str] | None = None, static_peers: bool = False,
                host: str = 'a', dds_profile: bool = False) -> dict[str, str]:
        """Environment for ROS processes in the namespaces (see the module docstring).

        ``dds_profile``: with the shipped Fast DDS profile (:data:`DDS_PROFILE`, the README's
        multi-host section), else Fast DDS's defaults.
        """
        env = dict(os.environ if base is None else base)
        env['FASTDDS_BUILTIN_TRANSPORTS'] = 'UDPv4'
        for name in PROFILE_VARIABLES:
            if dds_profile:
                env[name] = str(DDS_PROFILE)
            else:
                env.pop(name, None)
        if static_peers:
            env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
            env['ROS_STATIC_PEERS'] = self.addr['b' if host == 'a' else 'a']
        else:
            env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'SUBNET'
            env.pop('ROS_STATIC_PEERS', None)
        return env

    def up(self) -> None:
        """Create the namespaces, veth pairs, addresses and routes; start the relay."""
        for ns in self.ns.values():
            _ip('netns', 'add', ns)
            _ip('-n', ns, 'link', 'set', 'lo', 'up')
        for side in ('a', 'b'):
            inner, outer = self.ifs[f'{side}0'], self.ifs[f'{side}1']
            _ip('link', 'add', inner, 'netns', self.ns[side], 'type', 'veth', 'peer', 'name',
                outer, 'netns', self.ns['m'])
            for ns, dev in ((self.ns[side], inner), (self.ns['m'], outer)):
                subprocess.run(['ip', 'netns', 'exec', ns, 'sysctl', '-q', '-w',
                                f'net.ipv6.conf.{dev}.disable_ipv6=1'], capture_output=True,
                               check=False, timeout=30)
                _ip('-n', ns, 'link', 'set', dev, 'up')
            _ip('-n', self.ns[side], 'addr', 'add', f'{self.addr[side]}/24', 'dev', inner)
            _ip('-n', self.ns[side], 'route', 'add', 'default', 'dev', inner)
        self.udp_before = {host: self.udp_counters(host) for host in ('a', 'b')}
        self.start_relay()

    def udp_counters(self, host: str) -> dict[str, int]:
        """The kernel's UDP counters of namespace ``host`` (``/proc/net/snmp``, ``Udp:``).

        ``RcvbufErrors`` counts datagrams dropped because a receiving socket (a DDS
        participant's) was full; ``InCsumErrors`` those with a bad checksum.
        """
        text = subprocess.run(self.exec_argv(host, ['cat', '/proc/net/snmp']),
                              capture_output=True, text=True, check=True, timeout=30).stdout
        rows = [ln.split()[1:] for ln in text.splitlines() if ln.startswith('Udp:')]
        return dict(zip(rows[0], (int(v) for v in rows[1]))) if len(rows) >= 2 else {}

    def udp_errors(self) -> dict[str, dict[str, int]]:
        """Receive errors per namespace since :meth:`up`.

        ``RcvbufErrors``, ``InErrors``, ``InCsumErrors`` of :meth:`udp_counters`.
        """
        out = {}
        for host, before in self.udp_before.items():
            now = self.udp_counters(host)
            out[host] = {k: now.get(k, 0) - before.get(k, 0)
                         for k in ('InErrors', 'RcvbufErrors', 'InCsumErrors')}
        return out

    def start_relay(self) -> None:
        """Start the relay in namespace M (waits until it has its sockets)."""
        argv = [sys.executable, '-m', 'dobhsmic.tools.netem_relay', self.ifs['a1'],
                self.ifs['b1'], '--delay-ms', str(self.delay_ms), '--loss', str(self.loss),
                '--seed', str(self.seed), '--fifo', str(self.fifo)]
        self.relay = subprocess.Popen(self.exec_argv('m', argv), stdout=subprocess.PIPE,
                                      stderr=subprocess.PIPE, text=True,
                                      cwd=Path(__file__).resolve().parents[1])
        assert self.relay.stderr is not None
        line = self.relay.stderr.readline()
        if 'SCHED_FIFO' in line:  # refused: reported, runs without
            line = self.relay.stderr.readline()
        if 'relaying' not in line:
            raise RuntimeError(f'netem relay did not start: {line}{self.relay.stderr.read()}')

    def set_link(self, up: bool) -> None:
        """Take the link down (every frame dropped) or bring it back (the relay's signals)."""
        if self.relay is not None and self.relay.poll() is None:
            self.relay.send_signal(signal.SIGUSR2 if up else signal.SIGUSR1)

    def stop_relay(self) -> dict[str, Any]:
        """Stop the relay; return its statistics (and the namespaces' ``udp_errors``)."""
        if self.relay is None:
            return self.relay_stats
        udp = self.udp_errors()
        if self.relay.poll() is None:
            self.relay.send_signal(signal.SIGTERM)
        try:
            out, _ = self.relay.communicate(timeout=10)
            lines = [ln for ln in out.splitlines() if ln.startswith('{')]
            self.relay_stats = json.loads(lines[-1]) if lines else {}
            self.relay_stats['udp_errors'] = udp
        except subprocess.TimeoutExpired:
            self.relay.kill()
            self.relay.communicate()
        self.relay = None
        return self.relay_stats

    def down(self) -> None:
        """Stop the relay and delete the namespaces (their veths go with them)."""
        self.stop_relay()
        for ns in self.ns.values():
            _ip('netns', 'del', ns, check=False)
        time.sleep(0.05)


_RECEIVER = """
import json, socket, sys, time
sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
sock.bind(('0.0.0.0', int(sys.argv[1])))
print('ready', flush=True)
sock.settimeout(float(sys.argv[2]))
delays = {}
try:
    while True:
        data = sock.recv(64)
        now = time.time_ns()
        seq, sent = (int(x) for x in data.split(b' '))
        delays[seq] = (now - sent) * 1e-6
        sock.settimeout(1.0)
except socket.timeout:
    pass
print(json.dumps(delays))
"""

_SENDER = """
import socket, sys, time
sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
n, period = int(sys.argv[3]), 1.0 / float(sys.argv[4])
t0 = time.monotonic()
for i in range(n):
    sock.sendto(b'%d %d' % (i, time.time_ns()), (sys.argv[1], int(sys.argv[2])))
    delay = t0 + (i + 1) * period - time.monotonic()
    if delay > 0:
        time.sleep(delay)
"""


def measure_udp(lab: NetnsLab, n: int = 2000, rate_hz: float = 1000.0,
                port: int = 47999) -> dict[str, Any]:
    """One-way delay and loss of ``n`` UDP datagrams from A to B through the relay.

    Both namespaces share the kernel's clock, so the receive time minus the send time
    stamped in each datagram is the one-way delay itself.

    Returns:
        ``sent``, ``received``, ``loss`` (fraction) and the delay quantiles in ms.
    """
    import numpy as np

    rx = subprocess.Popen(lab.exec_argv('b', [sys.executable, '-c', _RECEIVER, str(port),
                                              '30']), stdout=subprocess.PIPE, text=True)
    assert rx.stdout is not None
    assert rx.stdout.readline().strip() == 'ready'
    subprocess.run(lab.exec_argv('a', [sys.executable, '-c', _SENDER, lab.addr['b'],
                                       str(port), str(n), str(rate_hz)]),
                   check=True, timeout=120)
    out, _ = rx.communicate(timeout=60)
    delays = json.loads(out.strip().splitlines()[-1])
    d = np.array(sorted(delays.values()))
    q = (lambda p: float(np.quantile(d, p))) if len(d) else (lambda p: float('nan'))
    return {'sent': n, 'received': len(d), 'loss': 1.0 - len(d) / n, 'delay_ms_min': q(0.0),
            'delay_ms_median': q(0.5), 'delay_ms_p99': q(0.99), 'delay_ms_max': q(1.0)}


def directions(stats: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """The per-direction entries (``'IF->IF'``) of the relay's statistics."""
    return {k: v for k, v in stats.items() if '->' in k and isinstance(v, dict)}


_STREAM = """
import json, sys, time
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray
role, n = sys.argv[1], int(sys.argv[2])
rclpy.init()
node = rclpy.create_node('netns_stream_' + role)
qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
if role == 'pub':
    pub = node.create_publisher(Float64MultiArray, '/netns_stream', qos)
    t0 = time.monotonic()
    while pub.get_subscription_count() == 0 and time.monotonic() - t0 < 60:
        rclpy.spin_once(node, timeout_sec=0.05)
    time.sleep(0.5)
    msg = Float64MultiArray(data=[0.0] * 17)
    t0 = time.monotonic()
    for i in range(n):
        msg.data[0] = float(i)
        pub.publish(msg)
        delay = t0 + (i + 1) * 1e-3 - time.monotonic()
        if delay > 0:
            time.sleep(delay)
    time.sleep(1.0)  # repairs of the last samples
else:
    got = []
    node.create_subscription(Float64MultiArray, '/netns_stream',
                             lambda m: got.append((int(m.data[0]), time.monotonic())), qos)
    print('ready', flush=True)
    t0 = time.monotonic()
    while time.monotonic() - t0 < 60 and (not got or got[-1][0] < n - 1
                                         or time.monotonic() - got[-1][1] < 0.5):
        rclpy.spin_once(node, timeout_sec=0.01)
        if got and time.monotonic() - got[-1][1] > 3.0:
            break
    gaps = [b[1] - a[1] for a, b in zip(got, got[1:])]
    print(json.dumps({'received': len({g[0] for g in got}),
                      'max_gap_ms': 1e3 * max(gaps) if gaps else None}), flush=True)
node.destroy_node()
rclpy.shutdown()
"""


def measure_reliable_stream(lab: NetnsLab, env: dict[str, str], n: int = 2000,
                            priority: int = 0) -> dict[str, Any]:
    """A reliable 1 kHz stream (writer history 100) from B to A; what A received.

    Args:
        lab: The namespaces.
        env: Environment of both processes (:meth:`NetnsLab.ros_env`).
        n: Samples sent.
        priority: SCHED_FIFO priority of both processes (0: normal scheduling).

    Returns:
        ``sent``, ``received`` (distinct samples) and ``max_gap_ms`` between deliveries.
    """
    prefix = ['chrt', '-f', str(priority)] if priority else []
    rx = subprocess.Popen(lab.exec_argv('a', [*prefix, sys.executable, '-c', _STREAM, 'sub',
                                              str(n)]), stdout=subprocess.PIPE, env=env,
                          text=True)
    assert rx.stdout is not None
    assert rx.stdout.readline().strip() == 'ready'
    subprocess.run(lab.exec_argv('b', [*prefix, sys.executable, '-c', _STREAM, 'pub', str(n)]),
                   env=env, check=True, timeout=120)
    out, _ = rx.communicate(timeout=90)
    return {'sent': n, **json.loads(out.strip().splitlines()[-1])}
