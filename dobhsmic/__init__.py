"""dobhsmic: sensorless constant contact-force control for position-controlled 6-axis arms.

The algorithm core lives in :mod:`dobhsmic.core` and never imports rclpy; the ROS 2 nodes in
:mod:`dobhsmic.nodes` are thin adapters around it.
"""

__version__ = '0.1.0'
