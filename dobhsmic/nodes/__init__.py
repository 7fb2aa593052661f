"""Thin rclpy adapters around :mod:`dobhsmic.core`: the two algorithm nodes.

- :mod:`dobhsmic.nodes.disturbance_observer_node`: the ``disturbance_observer`` executable.
- :mod:`dobhsmic.nodes.hsmic_controller_node`: the ``hsmic_controller`` executable.
- :mod:`dobhsmic.nodes.parameters` / :mod:`dobhsmic.nodes.parameter_table`: each node's
  parameter schema (``<node>_parameters.yaml``), declared, validated and described.
- :mod:`dobhsmic.nodes.joint_state_filter`: joint-state input checks and stamp timing.
- :mod:`dobhsmic.nodes.process`: the Jazzy ``main()`` pattern for one or more nodes.

The ROS-side tools (:mod:`dobhsmic.tools`) build on these; the nodes never import them.
"""
