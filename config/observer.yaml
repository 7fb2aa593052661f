# Parameters of the `disturbance_observer` node (dobhsmic/nodes/disturbance_observer_node.py).
# Load with `--ros-args --params-file config/observer.yaml` (dobhsmic run and
# launch/sim.launch.py do). Every value is validated; an invalid one is rejected with a reason.
disturbance_observer:
  ros__parameters:
    joint_names: [joint_1, joint_2, joint_3, joint_4, joint_5, joint_6]
    # Nominal model of the paper_like profile (DESIGN.md section 7). For the `ideal` profile
    # use description/rb03a1_like.urdf and the true friction below.
    model_file: description/rb03a1_like_nominal_paper_like.urdf
    tool_frame: tool0                # frame of ~/wrench (moment about its origin)
    # K_I of eq. 9 per joint, 1/s: the paper's set (config/gain_sets/paper.yaml observer.k_i).
    gains_per_s: [1.0, 10.0, 5.0, 0.5, 1.0, 0.01]
    dt_s: 0.001                      # joint-state period, s
    # Nominal eq. 2 friction of paper_like: f2 = 0.8 f_c (N m), f1 = 1.2 f_v (N m s/rad).
    friction.coulomb_nm: [0.96, 1.2, 0.64, 0.2, 0.16, 0.096]
    friction.viscous_nm_s_rad: [2.4, 2.4, 1.44, 0.36, 0.3, 0.18]
    friction.sign_velocity_rad_s: 0.001   # smooth sign tanh(dq / scale), rad/s
    jacobian_damping: 0.0001         # maximum lambda^2 of the damped J^-T
    compensation_file: ''            # '' = none; .npz/.yaml TorqueCompensation table
    publish_naive: true              # also publish ~/naive_wrench (J^-T estimate, no observer)
