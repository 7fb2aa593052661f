"""Shared pytest set-up: DDS isolation for multi-process ROS tests.

Every test run gets a fresh ``ROS_DOMAIN_ID`` (random in 1..101 unless already set) and
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` (unless set), so concurrent runs on one host do
not see each other's nodes. Tests that start node processes are marked ``ros``
(``pytest -m 'not ros'`` skips them). The ``context`` fixture is a private rclpy context per
test module, for nodes run in the test process.

The README's test command runs the suite in two phases (see the Makefile): the pure-CPU test
modules on two ``pytest-xdist`` workers, then every test marked ``serial`` alone. A test is
``serial`` when it is marked ``ros``, ``realtime`` or ``fault``, or when its module's source
touches what a second worker on the same cores would disturb or share: DDS (``rclpy``),
threads, wall-clock waits and measurements, long-running processes, signals, scheduling
(:data:`SERIAL_HINTS`; :data:`PARALLEL_SAFE` lists the modules that only name such things).
New modules are thus serial by default as soon as they do any of it. Each xdist worker gets
its own ``ROS_DOMAIN_ID`` besides.
"""

from __future__ import annotations

from collections.abc import Iterator
import os
from pathlib import Path
import random
import re
from typing import Any

import pytest

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
if not os.environ.get('ROS_DOMAIN_ID'):
    os.environ['ROS_DOMAIN_ID'] = str(random.SystemRandom().randint(1, 101))
_WORKER = os.environ.get('PYTEST_XDIST_WORKER', '')
if _WORKER.startswith('gw'):  # a parallel-phase worker: a domain of its own, never shared
    os.environ['ROS_DOMAIN_ID'] = str(
        (int(os.environ['ROS_DOMAIN_ID']) + 1 + int(_WORKER[2:])) % 101 + 1)

SERIAL_MARKERS = ('ros', 'realtime', 'fault')
"""Tests with any of these markers run in the serial phase."""
SERIAL_HINTS = re.compile(r'rclpy|threading|Thread\(|time\.sleep|perf_counter|monotonic|'
                          r'time\.time\(|Popen|signal\.SIG|os\.kill|SCHED_|sched_')
"""A module whose source matches runs in the serial phase (see the module docstring)."""
PARALLEL_SAFE = frozenset({
    # names rclpy only in an import blocker and imports the node modules without a context;
    # runs ruff, mypy and colcon as subprocesses (CPU, no DDS, no clock).
    'test_package.py',
})
_SERIAL_MODULES: dict[Path, bool] = {}


def pytest_configure(config: pytest.Config) -> None:
    """Register the markers used by the test suite."""
    config.addinivalue_line('markers', 'ros: starts ROS 2 node processes (multi-process, DDS)')
    config.addinivalue_line('markers', 'serial: runs alone (set by conftest, see its docstring)')


def _serial_module(path: Path) -> bool:
    if path not in _SERIAL_MODULES:
        _SERIAL_MODULES[path] = path.name not in PARALLEL_SAFE and bool(
            SERIAL_HINTS.search(path.read_text(encoding='utf-8')))
    return _SERIAL_MODULES[path]


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Mark ``serial`` every test that must not share the machine with a second worker."""
    for item in items:
        if any(item.get_closest_marker(m) for m in SERIAL_MARKERS) or _serial_module(
                Path(str(item.fspath))):
            item.add_marker(pytest.mark.serial)


@pytest.fixture(scope='module')
def context() -> Iterator[Any]:
    """A private, initialised rclpy context for one test module (shut down after it)."""
    rclpy = pytest.importorskip('rclpy')
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    yield ctx
    ctx.try_shutdown()
