# The project's RB03A1-like arm (paper Table 1). Its URDF carries everything in standard
# <transmission> elements (mechanicalReduction, motorInertia) and <limit effort>, so the
# `drives` section is empty; the simulator builds it from config/robot/rb03a1_like.yaml exactly
# as it always has (builder: spec).
name: rb03a1_like
model:
  urdf: description/rb03a1_like_nominal_paper_like.urdf   # the nominal model of paper_like
  joints: [joint_1, joint_2, joint_3, joint_4, joint_5, joint_6]
  base_frame: base_link
  tool_frame: tool0
  ft_sensor_frame: ft_sensor
simulation:
  builder: spec
  spec_file: config/robot/rb03a1_like.yaml
  # tool0 at (0.40, 0.0, 0.25) m pointing down (sim_bridge.world.REFERENCE_TOOL_DOWN_Q)
  reference_q_rad: [0.0, 0.405688623745745, 0.0328761305715929, 0.0, 1.1322315724775585, 0.0]
  profile_scaling:
    reference_joint: [0, 1, 2, 3, 4, 5]
    rule: none
  cell_offset_m: [0.0, 0.0, 0.0]   # the scenarios are written for this arm
