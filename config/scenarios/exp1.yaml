# Experiment 1 (paper section 6.2.1, Fig. 7): observer against the F/T sensor, all six axes.
# The tool starts in contact with the planar workpiece and follows a linear motion along
# base X at 10 mm/s for 150 mm; no force controller runs (the reference is followed as
# planned), only the momentum observer.
#
# Start pose: tool pointing down (tool0 Z = -base Z, tool0 X = base X; the simulator's
# tool_down_pose) at x = 0.30 m, y = -0.05 m on the plate's top face z = 0.25 m (base_link),
# the simulator's reference working height; the motion ends at x = 0.45 m. Along the path the
# Jacobian condition number stays between 11 and 16, joint 5 between 60 and 71 degrees (far
# from the wrist singularity at 0), joint 1 moves from -9.5 to -6.3 degrees and every joint
# stays well inside its range.
#
# Initial penetration: the planned tool tip runs 1.5 mm below the surface, so at the contact
# stiffness of the paper_like profile (20 kN/m) the contact force is about -30 N in tool0 Z at
# the start (minus what the position servo yields under the load).
name: exp1
description: observer vs filtered F/T sensor on the planar workpiece, no force controller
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
  engage_delay_s: 2.0      # DESIGN.md section 5 (no controller here; kept for the record)
  ramp_s: 4.0
  window_start_s: 6.0
observer:
  model: nominal
controller:
  type: none
  force_source: observer
  desired_force_n: -30.0
  gain_set: paper
report:
  # Observer variants `dobhsmic report` runs for experiment 1 (each labelled in metrics.json
  # and RESULTS.md; `paper` = the paper's K_I, no compensation, is always run first). Each is
  # a list of --set overrides of this scenario.
  observer_variants:
    # The paper's K_I with the sensor-free low-speed model-error compensation: the same
    # motion 20 mm above the plate, its observer residual loaded as TorqueCompensation.
    paper_calibrated: [observer.free_space_calibration=true]
    # The paper's K_I with a wider smooth sign (tanh(dq / 4 mrad/s), twice the 2 mrad/s
    # velocity noise) in the nominal eq. 2 friction; f1, f2 unchanged.
    paper_sgn4mrad: [observer.sign_velocity_rad_s=0.004]
    # A faster observer gain set (time constants 0.1-0.2 s on every joint) with the
    # calibration: settles sooner, passes more noise and ripple.
    fast_ki_calibrated: ['observer.k_i=[5, 10, 10, 5, 5, 5]',
                         observer.free_space_calibration=true]
    # The sensor-free identification of the robot (issue 14, `dobhsmic identify`, once per
    # robot, no per-path run): identified inertial parameters, the friction law the sweeps
    # select (eq. 2 + Stribeck), the effort ripple, friction at the encoder velocity.
    identified: [observer.identified_model=auto, observer.friction_velocity_window=10]
    # The same with the eq. 2 fit of the same sweeps (the paper's friction law, identified).
    identified_eq2: [observer.identified_model=auto, observer.identified_friction_law=eq2,
                     observer.friction_velocity_window=10]
    # The stop-transient remedy: identified model, point-contact wrench estimate (a force
    # through the tool tip from all six residuals) and K_I = 10 on every joint.
    identified_fast: [observer.identified_model=auto, observer.friction_velocity_window=10,
                      'observer.contact_point_tool0_m=[0, 0, 0]',
                      'observer.k_i=[10, 10, 10, 10, 10, 10]']
    # Its two parts apart (issue 14, item 3): the point-contact estimate alone with the
    # paper's K_I (less noise than eq. 11's J^-T r), and with K_I = 5 on every joint.
    identified_contact: [observer.identified_model=auto, observer.friction_velocity_window=10,
                         'observer.contact_point_tool0_m=[0, 0, 0]']
    identified_contact_k5: [observer.identified_model=auto, observer.friction_velocity_window=10,
                            'observer.contact_point_tool0_m=[0, 0, 0]',
                            'observer.k_i=[5, 5, 5, 5, 5, 5]']
