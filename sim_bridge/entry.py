"""Console-script entry point of the ``servo_bridge`` executable (``setup.py``).

Installs the stop handlers (:func:`dobhsmic.stop.install`) before it imports the node module
(MuJoCo, rclpy), so that SIGINT/SIGTERM at any moment of the start-up ends the process
cleanly. ``MUJOCO_GL`` defaults to ``disable``: the bridge never renders, and MuJoCo's GL
probing would otherwise start a child interpreter during the import (which a Ctrl-C to the
process group interrupts with a traceback of its own).
"""

from __future__ import annotations

import os

from dobhsmic import stop


def servo_bridge() -> int:
    """The ``servo_bridge`` executable."""
    stop.install()
    os.environ.setdefault('MUJOCO_GL', 'disable')
    from sim_bridge.servo_bridge_node import main
    return main()
