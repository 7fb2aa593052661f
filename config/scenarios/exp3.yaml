# Experiment 3 (paper section 6.2.3, Fig. 10, Table 3): HSMIC fed by the momentum observer;
# the F/T sensor is recorded for evaluation only. Same start pose and motion as exp1.
# `dobhsmic report` runs the three forces of report.desired_forces_n and, beside them, the
# ordinary impedance controller (report.compare_impedance).
name: exp3
description: observer-fed HSMIC on the planar workpiece
profile: paper_like
seed: 0
workpiece:
  type: planar
  height_m: 0.25          # top face of the plate in base_link
start:
  tool_xy_m: [0.30, -0.05]
  penetration_m: 0.0015
motion:
  direction: [1.0, 0.0, 0.0]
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
  desired_force_n: -30.0
  gain_set: paper
report:
  desired_forces_n: [-30.0, -40.0, -60.0]
  compare_impedance: true
