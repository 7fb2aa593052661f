# Overrides of the `hsmic_controller` node's parameters (dobhsmic run and launch/sim.launch.py
# load this file). Every parameter, its default, unit and constraints:
# dobhsmic/nodes/hsmic_controller_parameters.yaml (README.md, "Parameters"). The defaults are
# the simulated cell's (the paper's gain set, -40 N, exp. 1-3 motion), so nothing is
# overridden here; add `name: value` lines under ros__parameters to change one.
hsmic_controller:
  ros__parameters: {}
