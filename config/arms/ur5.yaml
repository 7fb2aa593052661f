# Universal Robots UR5 from the PyPI package example-robot-data (pinned in requirements.txt):
# kinematics, link inertias and effort limits from its URDF. That URDF's transmissions say
# mechanicalReduction 1 and no rotor inertia, so the drive data below override them.
name: ur5
model:
  urdf: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
  joints: [shoulder_pan_joint, shoulder_lift_joint, elbow_joint, wrist_1_joint, wrist_2_joint,
           wrist_3_joint]
  base_frame: base_link           # ROS-Industrial's `base` is base_link turned by 180 deg
  tool_mount:                     # the paper's tool (F/T sensor + flange shaft) on the flange
    flange_link: tool0            # UR flange frame (Z out of the flange)
    ft_sensor_frame: ft_sensor
    tool_frame: probe_tip         # the controlled frame (tool0 is taken by the UR flange)
  drives:
    # Harmonic drives of 101:1 on every joint (UR CB-series); assumed, not from a datasheet.
    reduction_ratio: [101.0, 101.0, 101.0, 101.0, 101.0, 101.0]
    # Rotor inertia (motor side), assumed: the RB03A1-like arm's motor class for the 150 N m
    # joints, a smaller motor for the 28 N m wrists (armature J_m N^2 = 0.143 / 0.046 kg m^2).
    motor_inertia_kg_m2: [1.4e-5, 1.4e-5, 1.4e-5, 4.5e-6, 4.5e-6, 4.5e-6]
    # Nominal eq. 2 friction for a real UR5 (used when the nodes run against one; in the
    # simulation the observer's friction comes from the profile as for every arm). Values of
    # the order published for UR5 joint identification; identify your own arm.
    coulomb_nm: [2.0, 2.0, 1.5, 0.6, 0.6, 0.5]
    viscous_nm_s_rad: [3.0, 3.0, 2.0, 0.5, 0.5, 0.4]
simulation:
  builder: urdf
  # probe_tip at (0.30, 0.25, 0.10) m pointing down (elbow up, wrist 2 at -90 deg).
  reference_q_rad: [0.4110, -1.7320, 2.2090, -2.0490, -1.5708, -1.1590]
  profile_scaling:
    # shoulder pan, shoulder lift, elbow -> RB03A1 joints 1-3; wrists 1-3 -> joints 4-6.
    reference_joint: [0, 1, 2, 3, 4, 5]
    rule: effort_ratio            # torque numbers x effort_limit / RB03A1 max torque
  # The scenarios' cell (written for the RB03A1-like arm) moved into the UR5's reach: exp3
  # starts at (0.30, 0.25) on a plate at z = 0.10 m.
  cell_offset_m: [0.0, 0.30, -0.15]
