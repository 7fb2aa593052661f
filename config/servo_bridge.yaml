# Overrides of the `servo_bridge` node's parameters (dobhsmic run and launch/sim.launch.py
# load this file). Every parameter, its default, unit and constraints:
# sim_bridge/servo_bridge_parameters.yaml (README.md, "Parameters"). Nothing is overridden
# here (scenario exp3, lockstep); add `name: value` lines under ros__parameters to change one.
servo_bridge:
  ros__parameters: {}
