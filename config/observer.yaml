# Overrides of the `disturbance_observer` node's parameters (dobhsmic run and
# launch/sim.launch.py load this file). Every parameter, its default, unit and constraints:
# dobhsmic/nodes/disturbance_observer_parameters.yaml (README.md, "Parameters"). The defaults
# are the simulated arm's nominal model under the paper_like profile (its URDF and eq. 2
# friction, K_I of the paper's gain set), so nothing is overridden here. For the `ideal`
# profile, for example:
#   model_file: description/rb03a1_like.urdf
#   friction.coulomb_nm: [1.2, 1.5, 0.8, 0.25, 0.2, 0.12]
#   friction.viscous_nm_s_rad: [2.0, 2.0, 1.2, 0.3, 0.25, 0.15]
disturbance_observer:
  ros__parameters: {}
