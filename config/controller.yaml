# Parameters of the `hsmic_controller` node (dobhsmic/nodes/hsmic_controller_node.py).
# The gains are the paper's set, loaded by name from config/gain_sets/paper.yaml (units there:
# translations in mm). A `gains.*` entry overrides one entry of the set ([] = keep the set's).
hsmic_controller:
  ros__parameters:
    joint_names: [joint_1, joint_2, joint_3, joint_4, joint_5, joint_6]
    model_file: description/rb03a1_like_nominal_paper_like.urdf
    tool_frame: tool0
    controller_type: hsmic           # hsmic | impedance | proportional
    gain_set: paper                  # config/gain_sets/paper.yaml
    gains.selection: []
    gains.m_d: []
    gains.c_d: []
    gains.k_d: []
    gains.c1: []
    gains.c2: []
    gains.a: []
    gains.d: []
    gains.boundary_layer: []
    gains.kp: []
    gains.epsilon: 0.0               # 0 = the set's epsilon
    desired_force_n: -40.0           # tool0 fz on the robot, N (pressing < 0); runtime-settable
    dt_s: 0.001
    motion_start_s: 0.0              # node-clock stamp of the motion start (bridge sim time 0)
    # Planned trajectory (experiments 1-3): from the tool0 pose at the first joint state,
    # 150 mm along base X at 10 mm/s, orientation kept.
    trajectory.direction: [1.0, 0.0, 0.0]
    trajectory.length_m: 0.15
    trajectory.speed_m_s: 0.01
    trajectory.duration_s: 30.0      # used only when length_m is 0
    trajectory.profile: trapezoid
    trajectory.blend_s: 0.5
    # Start-up (DESIGN.md section 5): engage 2 s after the motion start, ramp for 4 s.
    startup.engage_delay_s: 2.0
    startup.ramp_s: 4.0
    startup.max_adjust_speed_m_s: 0.01
    startup.max_adjust_rot_rad_s: 0.1
    # Safety: |fz| above force_limit_n backs the tool off along -Z (latched until ~/reset).
    safety.force_limit_n: 150.0
    safety.backoff_speed_m_s: 0.005
    safety.joint_speed_scale: 1.0    # fraction of the paper's Table 1 joint speed limits
    safety.joint_limit_margin_rad: 0.0
    wrench_source: observer          # observer | sensor (experiment 2: /ft_sensor/wrench)
    wrench_topic: ''                 # '' = /disturbance_observer/wrench or /ft_sensor/wrench
    ft_sensor.theta_rad: 2.0943951023931953   # eq. 12 theta' = 120 deg
    ft_sensor.distance_m: 0.126               # eq. 12 D'
    ft_sensor.payload_mass_kg: 0.15           # flange shaft beyond the sensor
    ft_sensor.payload_com_m: [0.0, 0.0, 0.063]
    input_sync: latest               # exact in lockstep (dobhsmic run sets it)
    max_input_age_s: 0.02            # hold the last command when inputs are older (node clock)
    enabled: true
