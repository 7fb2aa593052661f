"""Thin rclpy adapters around :mod:`dobhsmic.core` (the only place that imports rclpy).

- :mod:`dobhsmic.nodes.common`: parameter declaration and validation, joint-state checks,
  the Jazzy ``main()`` pattern.
- :mod:`dobhsmic.nodes.disturbance_observer_node`: the ``disturbance_observer`` executable.
- :mod:`dobhsmic.nodes.hsmic_controller_node`: the ``hsmic_controller`` executable.
"""
