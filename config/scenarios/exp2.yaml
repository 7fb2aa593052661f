# Experiment 2 (paper section 6.2.2, Fig. 8): HSMIC fed by the F/T sensor (transformed to
# tool0 by eq. 12). The observer runs beside it for the record but is not used.
# Same start pose and motion as exp1 (see exp1.yaml for the choice of pose and penetration).
# One desired force per run: `dobhsmic experiment exp2.yaml --set controller.desired_force_n=-60`;
# `dobhsmic report` runs the three forces of report.desired_forces_n.
name: exp2
description: sensor-fed HSMIC on the planar workpiece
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
  force_source: sensor
  desired_force_n: -30.0
  gain_set: paper
report:
  desired_forces_n: [-30.0, -40.0, -60.0]
