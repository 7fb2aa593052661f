# Profile `ideal`: true = nominal, no noise, no ripple, no Stribeck. For unit and wiring tests.
name: ideal
physics_dt_s: 0.0005
servo:
  position_bandwidth_hz: 20.0
  velocity_bandwidth_hz: 100.0
  velocity_integral_time_s: 0.02
  command_delay_cycles: 1
  velocity_feedforward: true
signals:
  torque_noise_std_nm: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
  torque_ripple_amplitude_nm: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
  torque_ripple_harmonic: 6
  encoder_bits_per_motor_rev: 0  # 0 = no quantization
  velocity_noise_std_rad_s: 0.0
friction:
  coulomb_nm: [1.2, 1.5, 0.8, 0.25, 0.2, 0.12]
  viscous_nm_s_rad: [2.0, 2.0, 1.2, 0.3, 0.25, 0.15]
  stribeck_peak_ratio: 1.0       # no Stribeck rise
  stribeck_velocity_rad_s: 0.01
ft_sensor:
  force_noise_std_n: [0.0, 0.0, 0.0]
  torque_noise_std_nm: [0.0, 0.0, 0.0]
contact:
  normal_stiffness_n_m: 20000.0
  damping_ratio: 1.0
  friction_coefficient: 0.15
nominal_model:
  link_mass_scale: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
  com_shift_m: 0.0
  tool_mass_kg: 0.45
  coulomb_scale: 1.0
  viscous_scale: 1.0
