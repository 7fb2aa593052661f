# Parameters of the `hsmic_controller` node (dobhsmic/nodes/hsmic_controller_node.py), in the
# format of generate_parameter_library (loaded by dobhsmic/nodes/parameters.py). Parameters
# without `default_value` are fields of dobhsmic.core.builder.ControllerSettings and take
# their defaults from there. README.md's parameter tables are generated from this file.
hsmic_controller:
  joint_names:
    type: string_array
    description: joint order of states and commands (message order is ignored)
    read_only: true
    validation: {not_empty<>: [], unique<>: []}
  model_file:
    type: string
    description: nominal robot URDF (relative to the package share directory, or absolute)
    read_only: true
    validation: {not_empty<>: []}
  tool_frame:
    type: string
    description: controlled frame (URDF frame name)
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
  controller_type:
    type: string
    description: hsmic, impedance, proportional, or none (follow the planned trajectory)
    validation: {one_of<>: [none, hsmic, impedance, proportional]}
  q_start:
    type: double_array
    unit: rad
    description: joints whose tool0 pose starts the trajectory and whose command is held
      first ([] = the first joint state)
  gain_set:
    type: string
    description: gain set name (config/gain_sets/NAME.yaml) or file
    validation: {not_empty<>: []}
  gains:
    selection:
      type: double_array
      description: override of the gain set's selection S, 1 = impedance, 0 = force axis ([] = the set's)
      validation: {size_one_of<>: [0, 6]}
    m_d:
      type: double_array
      unit: gain set units
      description: override of impedance.m_d ([] = the set's)
      validation: {size_one_of<>: [0, 6]}
    c_d:
      type: double_array
      unit: gain set units
      description: override of impedance.c_d ([] = the set's)
      validation: {size_one_of<>: [0, 6]}
    k_d:
      type: double_array
      unit: gain set units
      description: override of impedance.k_d ([] = the set's)
      validation: {size_one_of<>: [0, 6]}
    c1:
      type: double_array
      unit: 1/s
      description: override of sliding_mode.c1 ([] = the set's)
      validation: {size_one_of<>: [0, 6]}
    c2:
      type: double_array
      unit: gain set units
      description: override of sliding_mode.c2 ([] = the set's)
      validation: {size_one_of<>: [0, 6]}
    a:
      type: double_array
      unit: 1/s
      description: override of sliding_mode.a ([] = the set's)
      validation: {size_one_of<>: [0, 6]}
    d:
      type: double_array
      unit: gain set units
      description: override of sliding_mode.d ([] = the set's)
      validation: {size_one_of<>: [0, 6]}
    boundary_layer:
      type: double_array
      unit: gain set units
      description: override of sliding_mode.boundary_layer ([] = the set's)
      validation: {size_one_of<>: [0, 6]}
    kp:
      type: double_array
      unit: gain set units
      description: override of proportional.kp ([] = the set's)
      validation: {size_one_of<>: [0, 6]}
    epsilon:
      type: double
      unit: gain set units
      description: override of the switching gain epsilon (0 = the set's)
      validation: {gt_eq<>: 0.0}
  desired_force_n:
    type: double
    unit: N
    description: desired tool0 fz on the robot (pressing < 0; a pulling force > 0 is rejected,
      a contact with a workpiece cannot pull); settable at run time
    validation: {bounds<>: [-200.0, 0.0]}
  dt_s:
    type: double
    unit: s
    description: control cycle (set at start-up)
    read_only: true
    validation: {gt<>: 0.0}
  force_dims_feedforward:
    type: bool
    description: the reference's motion along force axes is a feed-forward (false = the
      paper's literal e_I = x - S x_d)
  trajectory:
    direction:
      type: double_array
      description: motion direction in base_link (normalised)
      validation: {fixed_size<>: 3}
    length_m:
      type: double
      unit: m
      description: motion length (0 = hold the start pose for duration_s)
      validation: {gt_eq<>: 0.0}
    speed_m_s:
      type: double
      unit: m/s
      description: cruise speed
      validation: {gt<>: 0.0}
    duration_s:
      type: double
      unit: s
      description: duration when length_m is 0
      validation: {gt<>: 0.0}
    profile:
      type: string
      description: time scaling
      validation: {one_of<>: [trapezoid, quintic]}
    blend_s:
      type: double
      unit: s
      description: trapezoid blend duration (smooth start and stop)
      validation: {gt<>: 0.0}
  startup:
    engage_delay_s:
      type: double
      unit: s
      description: the controller engages this long after the motion start
      validation: {gt_eq<>: 0.0}
    ramp_s:
      type: double
      unit: s
      description: ramped (limited) phase after engaging
      validation: {gt_eq<>: 0.0}
    max_adjust_speed_m_s:
      type: double
      unit: m/s
      description: translational adjustment speed limit
      validation: {gt<>: 0.0}
    max_adjust_rot_rad_s:
      type: double
      unit: rad/s
      description: rotational adjustment speed limit
      validation: {gt<>: 0.0}
  safety:
    force_limit_n:
      type: double
      unit: N
      description: "|fz| above this backs off along -Z of tool0 (latched until ~/reset)"
      validation: {gt<>: 0.0}
    backoff_speed_m_s:
      type: double
      unit: m/s
      description: retraction speed while backing off
      validation: {gt<>: 0.0}
    joint_speed_scale:
      type: double
      description: fraction of the joint speed limits a command may use
      validation: {gt<>: 0.0, lt_eq<>: 1.0}
    joint_limit_margin_rad:
      type: double
      unit: rad
      description: margin kept inside the joint limits
      validation: {gt_eq<>: 0.0}
  ik:
    max_iterations:
      type: int
      description: damped least-squares iterations per solve
      validation: {gt_eq<>: 1}
    tolerance_m:
      type: double
      unit: m
      description: position tolerance
      validation: {gt<>: 0.0}
    tolerance_rad:
      type: double
      unit: rad
      description: orientation tolerance
      validation: {gt<>: 0.0}
    damping:
      type: double
      description: lambda^2 added to J J^T
      validation: {gt_eq<>: 0.0}
    max_step_rad:
      type: double
      unit: rad
      description: largest joint change of one solve
      validation: {gt<>: 0.0}
    joint_margin_rad:
      type: double
      unit: rad
      description: distance the IK keeps from each joint limit
      validation: {gt_eq<>: 0.0}
    posture_gain:
      type: double
      description: arms with more than 6 joints, fraction of the start-posture error added in the Jacobian's null space per solve (0 = off)
      validation: {gt_eq<>: 0.0}
  wrench_source:
    type: string
    description: observer (tool0 estimate) or sensor (raw F/T reading, eq. 12)
    read_only: true
    validation: {one_of<>: [observer, sensor]}
  ft_sensor:
    theta_rad:
      type: double
      unit: rad
      description: eq. 12 theta', angle between the sensor and tool0 X axes
      read_only: true
    distance_m:
      type: double
      unit: m
      description: eq. 12 D', sensor origin to tool0 along Z
      read_only: true
      validation: {gt_eq<>: 0.0}
    payload_mass_kg:
      type: double
      unit: kg
      description: mass beyond the measuring plane (the flange shaft)
      read_only: true
      validation: {gt_eq<>: 0.0}
    payload_com_sensor_m:
      type: double_array
      unit: m
      description: its centre of mass in ft_sensor
      read_only: true
      validation: {fixed_size<>: 3}
    gravity_m_s2:
      type: double
      unit: m/s^2
      description: magnitude of gravity (along -Z of base_link)
      read_only: true
      validation: {gt_eq<>: 0.0}
  identified_model_file:
    type: string
    description: identified model of `dobhsmic identify` (its inertial parameters replace the
      nominal ones); '' = none
    read_only: true
  motion_start_s:
    type: double
    default_value: 0.0
    unit: s
    description: stamp (node clock) of the motion start
    validation: {gt_eq<>: 0.0}
  wrench_topic:
    type: string
    default_value: ''
    description: wrench topic ('' = /disturbance_observer/wrench or /ft_sensor/wrench by
      wrench_source)
    read_only: true
  input_sync:
    type: string
    default_value: latest
    description: exact (lockstep - the wrench stamp equals the joint state stamp) or latest
    read_only: true
    validation: {one_of<>: [exact, latest]}
  max_input_age_s:
    type: double
    default_value: 0.02
    unit: s
    description: hold the last command when the inputs are older (node clock); settable at
      run time
    validation: {bounds<>: [0.0, 10.0]}
  enabled:
    type: bool
    default_value: true
    description: start enabled (see ~/enable)
    read_only: true
  path:
    enabled:
      type: bool
      description: take paths from ~/path (nav_msgs/Path) and ~/setpoint
        (geometry_msgs/PoseStamped), serve ~/stop_path; verdicts on ~/path_state
      read_only: true
    base_frame:
      type: string
      description: required frame_id of paths and setpoints (with an arm, the default means
        the arm's base frame)
      read_only: true
      validation: {not_empty<>: []}
    max_speed_m_s:
      type: double
      unit: m/s
      description: a path faster than this anywhere is rejected
      validation: {gt<>: 0.0}
    max_angular_speed_rad_s:
      type: double
      unit: rad/s
      description: a path turning faster than this anywhere is rejected
      validation: {gt<>: 0.0}
    max_start_offset_m:
      type: double
      unit: m
      description: a path whose first pose is further from the current reference is rejected
      validation: {gt<>: 0.0}
    max_start_angle_rad:
      type: double
      unit: rad
      description: a path whose first pose is turned further from the current reference is
        rejected
      validation: {gt<>: 0.0}
    workspace_min_m:
      type: double_array
      unit: m
      description: lower corner of the allowed box in the base frame ([] = no box)
      validation: {size_one_of<>: [0, 3]}
    workspace_max_m:
      type: double_array
      unit: m
      description: upper corner of the allowed box in the base frame ([] = no box)
      validation: {size_one_of<>: [0, 3]}
    check_reachable:
      type: bool
      description: check IK along a path (inside the joint limits) before following it
    reach_check_step_s:
      type: double
      unit: s
      description: time between two reachability samples along a path
      validation: {gt<>: 0.0}
    reach_checks_per_cycle:
      type: int
      description: reachability samples per cycle with input_sync latest (0 = the whole check
        in one cycle); lockstep checks in the receiving cycle
      validation: {gt_eq<>: 0}
    max_poses:
      type: int
      description: largest number of poses in one path
      validation: {gt_eq<>: 2}
    max_lateness_s:
      type: double
      unit: s
      description: a path whose first stamp is older than this on arrival is rejected
      validation: {gt_eq<>: 0.0}
    stop_s:
      type: double
      unit: s
      description: deceleration time of ~/stop_path
      validation: {gt<>: 0.0}
    blend_s:
      type: double
      unit: s
      description: blend from the current reference into a new path (pose and velocity
        continuous)
      validation: {gt<>: 0.0}
  supervision:
    reengage_after_s:
      type: double
      unit: s
      description: a hold at least this long re-anchors the command at the measured pose and
        re-engages on resume (shorter ones continue in place)
      validation: {gt<>: 0.0}
    resume_ramp_s:
      type: double
      unit: s
      description: rate ramp of the path and replayed controller ramp after a re-engage
      validation: {gt<>: 0.0}
    max_estimate_step_n:
      type: double
      unit: N
      description: largest plausible change of the estimated fz per 1 ms sample (a larger
        one holds until the estimate is quiet again)
      validation: {gt<>: 0.0}
    jump_settle_s:
      type: double
      unit: s
      description: quiet time required after an implausible jump of the estimate
      validation: {gt_eq<>: 0.0}
    wrench_settle_s:
      type: double
      unit: s
      description: time a restarted wrench source gets before the loop resumes
      validation: {gt_eq<>: 0.0}
    wrench_gap_s:
      type: double
      unit: s
      description: a wrench stream interrupted longer than this counts as restarted
      validation: {gt<>: 0.0}
    max_press_lead_m:
      type: double
      unit: m
      description: lead of the command over the MEASURED pose along the pressing direction;
        bounds the force a stale or late loop can add whatever the estimate says (1 mm is 20
        N on a 20 kN/m workpiece, so -40 N stays far below a 150 N limit; the servo lag in
        normal operation is about 0.1 mm, so the bound does not act then)
      validation: {gt<>: 0.0}
    max_lateral_lead_m:
      type: double
      unit: m
      description: lead of the command over the measured pose along the other translations
        (3 mm covers the servo lag at the command speed bound; on a surface inclined by up
        to 18 deg it adds at most 1 mm along the normal)
      validation: {gt<>: 0.0}
    max_lead_rot_rad:
      type: double
      unit: rad
      description: rotational lead of the command over the measured pose (0.02 rad moves
        a point 50 mm from tool0 by 1 mm, the press lead)
      validation: {gt<>: 0.0}
    max_command_speed_m_s:
      type: double
      unit: m/s
      description: speed of the commanded tool position (path plus adjustment; 50 mm/s,
        5x the planned speeds, so a resumed or late loop cannot jump to catch up)
      validation: {gt<>: 0.0}
    backoff_distance_m:
      type: double
      unit: m
      description: the back-off retracts this far along the pressing direction, then holds
        until ~/reset
      validation: {gt<>: 0.0}
    report_throttle_s:
      type: double
      unit: s
      description: period of the log reminders of a steady hold (and of repeated transitions)
      validation: {gt<>: 0.0}
  inputs:
    gap_s:
      type: double
      unit: s
      description: a longer joint-state stamp interval is counted as a gap
      validation: {gt<>: 0.0}
    max_future_s:
      type: double
      unit: s
      description: a joint state or wrench stamped further ahead than the elapsed wall time
        plus this is dropped (once the next sample shows it was not the stream moving on)
      validation: {gt<>: 0.0}
    effort_limit_factor:
      type: double
      description: joint states with an effort beyond this times the URDF effort limit are
        dropped
      validation: {gt_eq<>: 1.0}
  realtime:
    priority:
      type: int
      default_value: 0
      description: SCHED_FIFO priority of the node's process, every thread (0 = normal
        scheduling); where not permitted a warning and normal scheduling
      read_only: true
      validation: {bounds<>: [0, 99]}
    cpus:
      type: string
      default_value: ''
      description: "CPUs the node's process is confined to, e.g. '1' or '0,1' ('' = any)"
      read_only: true
    lock_memory:
      type: bool
      default_value: false
      description: mlockall the process's memory (no page faults in the loop); where not
        permitted a warning
      read_only: true
