# Parameters of the `disturbance_observer` node (dobhsmic/nodes/disturbance_observer_node.py),
# in the format of generate_parameter_library (loaded by dobhsmic/nodes/parameters.py).
# Parameters without `default_value` are fields of dobhsmic.core.builder.ObserverSettings and
# take their defaults from there. README.md's parameter tables are generated from this file.
disturbance_observer:
  joint_names:
    type: string_array
    description: joint order of every vector (message order is ignored)
    read_only: true
    validation: {not_empty<>: [], unique<>: []}
  model_file:
    type: string
    description: nominal robot URDF (relative to the package share directory, or absolute)
    read_only: true
    validation: {not_empty<>: []}
  tool_frame:
    type: string
    description: frame of the estimated wrench (moment about its origin)
    read_only: true
    validation: {not_empty<>: []}
  arm:
    type: string
    description: "arm YAML (config/arms/NAME.yaml or a path; '' = none): joints by name, frames, drive data, tool mount for any URDF; with an arm the defaults of joint_names, model_file and tool_frame mean the arm's"
    read_only: true
  robot_description:
    type: string
    description: "URDF text (as robot_state_publisher takes it); '' = model_file, or the latched /robot_description topic when robot_description_timeout_s > 0"
    read_only: true
  robot_description_timeout_s:
    type: double
    default_value: 0.0
    unit: s
    description: wait this long at start-up for the latched /robot_description topic (0 = do not)
    read_only: true
    validation: {gt_eq<>: 0.0}
  gain_set:
    type: string
    description: gain set whose observer.k_i is K_I when gains_per_s is empty
    validation: {not_empty<>: []}
  gains_per_s:
    type: double_array
    unit: 1/s
    description: observer gains K_I (eq. 9) per joint ([] = the gain set's)
    validation: {element_gt<>: 0.0}
  dt_s:
    type: double
    unit: s
    description: sample period of the joint states (set at start-up)
    read_only: true
    validation: {gt<>: 0.0}
  friction:
    viscous_nm_s_rad:
      type: double_array
      unit: N m s/rad
      description: nominal viscous friction f1 (eq. 2) per joint
      validation: {lower_element_bounds<>: 0.0}
    coulomb_nm:
      type: double_array
      unit: N m
      description: nominal Coulomb friction f2 (eq. 2) per joint
      validation: {lower_element_bounds<>: 0.0}
    sign_velocity_rad_s:
      type: double
      unit: rad/s
      description: velocity scale of the smooth sign tanh(dq / scale) of eq. 2
      validation: {gt<>: 0.0}
  jacobian_damping:
    type: double
    description: maximum lambda^2 of the damped J^-T near singularities
    validation: {gt_eq<>: 0.0}
  compensation_file:
    type: string
    description: torque compensation table (.npz or .yaml, see TorqueCompensation); '' = none
  identified_model_file:
    type: string
    description: identified model of `dobhsmic identify` (inertial parameters, friction law,
      effort ripple; replaces friction.*); '' = none
    read_only: true
  identified_friction_law:
    type: string
    description: selected (the law the identification chose per joint) or eq2 (its eq. 2 fit)
    read_only: true
    validation: {one_of<>: [selected, eq2]}
  friction_velocity_window:
    type: int
    unit: samples
    description: velocity the friction is evaluated at, 0 = the velocity signal, m >= 1 = the
      encoder difference over m samples (free of the signal's noise)
    validation: {gt_eq<>: 0}
  contact_point_tool0_m:
    type: double_array
    unit: m
    description: estimate the wrench as a force through this tool0 point (the tool tip)
      from all joint residuals ([] = the full J^-T r of eq. 11)
  effort_noise_std_nm:
    type: double_array
    unit: N m
    description: effort noise per joint weighting the point-contact estimate ([] = the
      identified model's, else equal weights)
    validation: {element_gt<>: 0.0}
  publish_naive:
    type: bool
    default_value: true
    description: also publish ~/naive_wrench (direct J^-T estimate, no observer)
  input_sync:
    type: string
    default_value: exact
    description: "exact: every joint state in order (lockstep); latest: only the newest, best
      effort (real time: no backlog; the update integrates over the stamp interval)"
    read_only: true
    validation: {one_of<>: [exact, latest]}
  inputs:
    gap_s:
      type: double
      unit: s
      description: a longer stamp interval is a gap - the observer restarts warm (residual
        kept)
      validation: {gt<>: 0.0}
    max_future_s:
      type: double
      unit: s
      description: a joint state stamped further ahead than the elapsed wall time plus this
        is dropped (once the next sample shows it was not the stream moving on)
      validation: {gt<>: 0.0}
    effort_limit_factor:
      type: double
      description: joint states with an effort beyond this times the URDF effort limit are
        dropped
      validation: {gt_eq<>: 1.0}
