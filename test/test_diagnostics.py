"""NodeDiagnostics / RateMeter: DiagnosticArray content on /diagnostics."""

from __future__ import annotations

from typing import Any

import pytest


def test_rate_meter_counts_per_interval() -> None:
    from dobhsmic.nodes.diagnostics import RateMeter

    now = [0.0]
    meter = RateMeter(clock=lambda: now[0])
    meter.tick(500)
    now[0] = 0.5
    assert meter.rate() == pytest.approx(1000.0)
    now[0] = 1.5
    meter.tick(10)
    assert meter.rate() == pytest.approx(10.0)


def test_status_message_carries_level_name_and_values(context: Any) -> None:
    import rclpy

    from dobhsmic.nodes.diagnostics import WARN, NodeDiagnostics

    node = rclpy.create_node('diag_probe', context=context)
    try:
        diag = NodeDiagnostics(node, 'control loop', lambda: (
            WARN, 'holding (wrench_stale)', {'late_cycles': 3, 'input_age_ms': 12.5,
                                             'backoff_latched': False}))
        status = diag.status()
        assert status.level == WARN and status.name == 'diag_probe: control loop'
        assert status.hardware_id == 'diag_probe' and status.message == 'holding (wrench_stale)'
        assert {kv.key: kv.value for kv in status.values} == {
            'late_cycles': '3', 'input_age_ms': '12.5', 'backoff_latched': 'false'}
        diag.publish()
        assert diag.published == 1
    finally:
        node.destroy_node()
