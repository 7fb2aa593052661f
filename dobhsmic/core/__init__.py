"""Algorithm core: dynamics, friction, momentum observer, wrench transforms, HSMIC, IK.

Nothing in this package imports rclpy; the same classes run in-process and inside the nodes.
"""
