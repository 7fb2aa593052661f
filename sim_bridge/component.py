"""The servo bridge as a component of a composed process (:mod:`dobhsmic.nodes.container`).

``servo_bridge=sim_bridge.component:ServoBridgeNode``. Importing this module does what the
``servo_bridge`` executable does before its node exists (:mod:`sim_bridge.entry`):
``MUJOCO_GL`` defaults to ``disable`` (the bridge never renders) and the simulator's
kernels are compiled now, while a signal still ends the process at once, not in the node's
constructor.
"""

from __future__ import annotations

import os

os.environ.setdefault('MUJOCO_GL', 'disable')

from sim_bridge.servo_bridge_node import ServoBridgeNode  # noqa: E402
import sim_bridge.simulator  # noqa: E402,F401 - its kernels compile at import (seconds)

__all__ = ['ServoBridgeNode']
