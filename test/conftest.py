"""Shared pytest set-up: DDS isolation for multi-process ROS tests.

Every test run gets a fresh ``ROS_DOMAIN_ID`` (random in 1..101 unless already set) and
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` (unless set), so concurrent runs on one host do
not see each other's nodes. Tests that start node processes are marked ``ros``
(``pytest -m 'not ros'`` skips them). The ``context`` fixture is a private rclpy context per
test module, for nodes run in the test process.
"""

from __future__ import annotations

from collections.abc import Iterator
import os
import random
from typing import Any

import pytest

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
if not os.environ.get('ROS_DOMAIN_ID'):
    os.environ['ROS_DOMAIN_ID'] = str(random.SystemRandom().randint(1, 101))


def pytest_configure(config: pytest.Config) -> None:
    """Register the markers used by the test suite."""
    config.addinivalue_line('markers', 'ros: starts ROS 2 node processes (multi-process, DDS)')


@pytest.fixture(scope='module')
def context() -> Iterator[Any]:
    """A private, initialised rclpy context for one test module (shut down after it)."""
    rclpy = pytest.importorskip('rclpy')
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    yield ctx
    ctx.try_shutdown()
