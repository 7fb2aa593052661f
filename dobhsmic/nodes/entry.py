"""Console-script entry points of the node executables (``setup.py``).

Each installs the stop handlers (:func:`dobhsmic.stop.install`) before it imports the node
module (numpy, Pinocchio, rclpy, compiled kernels: seconds), so that SIGINT/SIGTERM at any
moment of the start-up ends the process cleanly (exit code 0, no traceback), and ignores
further signals once the node has shut down (the interpreter's finalisation).
"""

from __future__ import annotations

from dobhsmic import stop


def disturbance_observer() -> int:
    """The ``disturbance_observer`` executable."""
    stop.install(immediate=True)
    from dobhsmic.nodes.disturbance_observer_node import main
    try:
        return main()
    finally:
        stop.ignore_further()


def hsmic_controller() -> int:
    """The ``hsmic_controller`` executable."""
    stop.install(immediate=True)
    from dobhsmic.nodes.hsmic_controller_node import main
    try:
        return main()
    finally:
        stop.ignore_further()


def container() -> int:
    """The ``dobhsmic_container`` executable (:mod:`dobhsmic.nodes.container`).

    The components' modules are imported while a signal still ends the process at once.
    """
    import sys

    stop.install(immediate=True)
    from dobhsmic.nodes.container import main
    try:
        return main(sys.argv[1:])
    finally:
        stop.ignore_further()
