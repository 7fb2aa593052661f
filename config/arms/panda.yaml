# Franka Emika Panda (7 joints + 2 finger joints) from the PyPI package example-robot-data
# (pinned in requirements.txt): kinematics, link inertias and effort limits from its URDF,
# which has no transmissions, so the drive data below fill them in. The fingers are locked
# in the model (rigid payload of the hand) and ignored in /joint_states.
name: panda
model:
  urdf: package://example-robot-data/robots/panda_description/urdf/panda.urdf
  joints: [panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5, panda_joint6,
           panda_joint7]
  base_frame: panda_link0
  locked_joints: {panda_finger_joint1: 0.0, panda_finger_joint2: 0.0}
  tool_mount:                     # the paper's tool held at the hand's TCP
    flange_link: panda_hand_tcp
    ft_sensor_frame: ft_sensor
    tool_frame: probe_tip
  drives:
    # Gear ratio and rotor inertia are not published by Franka; assumed values of the usual
    # order for 87 / 12 N m strain-wave joints (armature J_m N^2 = 0.06 / 0.018 kg m^2).
    reduction_ratio: [100.0, 100.0, 100.0, 100.0, 100.0, 100.0, 100.0]
    motor_inertia_kg_m2: [6.0e-6, 6.0e-6, 6.0e-6, 6.0e-6, 1.8e-6, 1.8e-6, 1.8e-6]
    # Nominal eq. 2 friction for a real Panda (the URDF's <dynamics damping="0.003"> is a
    # placeholder); of the order of published Panda identifications; identify your own arm.
    coulomb_nm: [0.5, 0.7, 0.5, 0.8, 0.3, 0.2, 0.2]
    viscous_nm_s_rad: [0.06, 0.2, 0.07, 0.2, 0.03, 0.04, 0.03]
simulation:
  builder: urdf
  # probe_tip at (0.35, 0.0, 0.15) m pointing down, elbow up, joint 7 at 45 deg.
  reference_q_rad: [0.0, -0.588, 0.0, -2.722, 0.0, 2.134, 0.785]
  profile_scaling:
    # joint1 base, joint2 shoulder, joint3 upper-arm roll (shoulder class), joint4 elbow,
    # joints 5-7 wrist -> RB03A1 joints 1, 2, 1, 3, 4, 5, 6.
    reference_joint: [0, 1, 0, 2, 3, 4, 5]
    rule: effort_ratio            # torque numbers x effort_limit / RB03A1 max torque
  # The scenarios' cell moved into the Panda's reach: exp3 starts at (0.35, 0.0) on a plate
  # at z = 0.15 m.
  cell_offset_m: [0.05, 0.05, -0.10]
