"""The user-space netem relay's own bookkeeping (no root needed).

The link itself (delay, loss, the relay's timestamps) is tested in test_netns_hosts.py.
"""

from __future__ import annotations

from array import array
import socket
import struct

from dobhsmic.tools.netem_relay import (
    LATE_MS,
    SO_TIMESTAMPNS,
    DirectionStats,
    kernel_receive_ns,
    zero_udp_checksum,
)


def test_kernel_receive_time_is_read_from_the_timestamp_message() -> None:
    stamp = struct.pack('@qq', 1_797_000_000, 123_456_789)
    other = (socket.SOL_SOCKET, 1, b'\0' * 16)
    assert kernel_receive_ns([other, (socket.SOL_SOCKET, SO_TIMESTAMPNS, stamp)], 7) == (
        1_797_000_000 * 1_000_000_000 + 123_456_789)
    # No timestamp (or a truncated one): the caller's fallback.
    assert kernel_receive_ns([], 7) == 7
    assert kernel_receive_ns([(socket.SOL_SOCKET, SO_TIMESTAMPNS, stamp[:8])], 7) == 7


def test_direction_summary_quantiles_in_ms() -> None:
    stats = DirectionStats(received=102, forwarded=100, dropped=2)
    stats.hold_ns = array('q', [5_000_000 + 10_000 * i for i in range(100)])  # 5.00..5.99 ms
    stats.wait_ns = array('q', [20_000] * 100)
    out = stats.summary()
    assert out['hold_ms_min'] == 5.0 and abs(out['hold_ms_max'] - 5.99) < 1e-9
    assert abs(out['hold_ms_median'] - 5.5) < 1e-9 and abs(out['hold_ms_p99'] - 5.99) < 1e-9
    assert abs(out['hold_ms_mean'] - 5.495) < 1e-9
    assert out['wait_ms_max'] == 0.02 and out['loss_fraction'] == 2 / 102
    assert LATE_MS == 1.0
    empty = DirectionStats().summary()
    assert empty['hold_ms_median'] == 0.0 and empty['loss_fraction'] == 0.0


def test_udp_checksum_zeroed_on_first_fragments_only() -> None:
    eth = b'\0' * 12 + b'\x08\x00'
    ip = bytes([0x45, 0, 0, 28, 0, 0, 0, 0, 64, 17, 0, 0]) + b'\0' * 8
    udp = b'\x1c\xe8\x1c\xe9\x00\x08\xab\xcd'
    frame = bytearray(eth + ip + udp)
    zero_udp_checksum(frame)
    assert frame[-2:] == b'\0\0'
    later = bytearray(eth + ip + udp)
    later[20:22] = b'\x00\x10'  # fragment offset 16 x 8 bytes: no UDP header in it
    zero_udp_checksum(later)
    assert later[-2:] == b'\xab\xcd'
    tcp = bytearray(eth + ip + udp)
    tcp[23] = 6
    zero_udp_checksum(tcp)
    assert tcp[-2:] == b'\xab\xcd'
