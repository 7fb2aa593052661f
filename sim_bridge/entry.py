"""Console-script entry point of the ``servo_bridge`` executable (``setup.py``).

Installs the stop handlers (:func:`dobhsmic.stop.install`) before it imports the node module
(MuJoCo, rclpy, compiled kernels), so that SIGINT/SIGTERM at any moment of the start-up ends
the process cleanly, and ignores further signals once the node has shut down.
``MUJOCO_GL`` defaults to ``disable``: the bridge never renders, and MuJoCo's GL probing
would otherwise start a child interpreter during the import (which a Ctrl-C to the process
group interrupts with a traceback of its own). The simulator (kernels compiled at import,
10 s on a loaded machine) is imported here too, not in the node's constructor, where a
signal only sets the stop request.
"""

from __future__ import annotations

import os

from dobhsmic import stop


def servo_bridge() -> int:
    """The ``servo_bridge`` executable."""
    stop.install(immediate=True)
    os.environ.setdefault('MUJOCO_GL', 'disable')
    from sim_bridge.servo_bridge_node import main
    import sim_bridge.simulator  # noqa: F401 - its kernels compile at import (seconds): here
    try:
        return main()
    finally:
        stop.ignore_further()
