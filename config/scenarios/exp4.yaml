# Experiment 4 (paper section 6.2.4, Fig. 13, Tables 4-6): the curved workpiece.
# 1. Planning: a sensor-fed proportional controller at -15 N follows the straight line A -> B
#    in X and Y (base frame) while keeping contact; the recorded tool path (linear in X and Y,
#    nonlinear in Z) becomes the planned trajectory.
# 2. Observer-fed HSMIC at -10 N along the planned trajectory, without compensation.
# 3. Iterative compensation (paper steps 1-3, `dobhsmic compensate`): up to
#    compensation.iterations runs; after each, the joint-torque compensation
#    J^T (F_observer - F_sensor_filtered) is accumulated offline into the observer's file.
# 4. HSMIC and the ordinary impedance controller with the same compensation.
# Workpiece: sphere cap of radius 1 m, apex (0.40, 0.0, 0.25) m; A = (0.30, -0.05) (tool down,
# as exp1), B = A + 150 mm along (1, 0.3, 0): Z drops 6.3 mm at A and about 1.9 mm at B
# (linear in X and Y, nonlinear in Z). The tool starts 0.75 mm into the surface (about -15 N).
name: exp4
description: observer-fed HSMIC on the curved workpiece with iterative compensation
profile: paper_like
seed: 0
workpiece:
  type: curved
  height_m: 0.25          # apex of the sphere cap (radius 1 m) in base_link
  params:
    apex_xy_m: [0.40, 0.0]
    radius_m: 1.0
start:
  tool_xy_m: [0.30, -0.05]
  penetration_m: 0.00075
motion:
  direction: [1.0, 0.3, 0.0]
  length_m: 0.150
  speed_m_s: 0.010
timing:
  engage_delay_s: 2.0
  ramp_s: 4.0
  window_start_s: 6.0
observer:
  model: nominal
controller:
  type: hsmic
  force_source: observer
  desired_force_n: -10.0
  gain_set: paper
planning:
  enabled: true
  controller: proportional
  force_source: sensor
  desired_force_n: -15.0
  gain_set: paper
compensation:
  iterations: 8
report:
  compare_impedance: true
