# Harder than `paper_like` (issue 14, robustness): 1.5 x Coulomb friction, a higher and wider
# Stribeck peak (2 f_c up to 0.02 rad/s) and a stickier contact (friction coefficient 0.25).
name: harder_friction
physics_dt_s: 0.0005             # MuJoCo step; two physics steps per 1 ms control cycle
servo:
  position_bandwidth_hz: 20.0    # cascade position-P / velocity-PI, see sim_bridge/servo.py
  velocity_bandwidth_hz: 100.0
  velocity_integral_time_s: 0.02
  command_delay_cycles: 1        # a command is applied one control cycle after it arrives
  velocity_feedforward: true
signals:
  torque_noise_std_nm: [0.3, 0.4, 0.2, 0.05, 0.05, 0.03]
  torque_ripple_amplitude_nm: [0.3, 0.4, 0.2, 0.04, 0.04, 0.02]
  torque_ripple_harmonic: 6      # ripple a*sin(6*N*q + phi), N = reduction ratio
  encoder_bits_per_motor_rev: 17
  velocity_noise_std_rad_s: 0.002
friction:                        # true joint friction acting in the simulated joints
  coulomb_nm: [1.8, 2.25, 1.2, 0.375, 0.3, 0.18]
  viscous_nm_s_rad: [2.0, 2.0, 1.2, 0.3, 0.25, 0.15]
  stribeck_peak_ratio: 2.0       # static peak = 2 * coulomb
  stribeck_velocity_rad_s: 0.02
ft_sensor:
  force_noise_std_n: [0.15, 0.15, 0.3]
  torque_noise_std_nm: [0.005, 0.005, 0.008]
contact:
  normal_stiffness_n_m: 20000.0
  damping_ratio: 1.0             # critically damped
  friction_coefficient: 0.25
nominal_model:                   # what the observer and controller believe (eq. 2 friction)
  link_mass_scale: [1.05, 0.95, 1.06, 0.94, 1.05, 0.95]
  com_shift_m: 0.005             # each link centre of mass moved 5 mm (direction: see docs)
  tool_mass_kg: 0.42             # against 0.45 kg true
  coulomb_scale: 0.8             # f2 = 0.8 * true coulomb
  viscous_scale: 1.2             # f1 = 1.2 * true viscous
