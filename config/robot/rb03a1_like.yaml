# RB03A1-like 6-axis arm: the single source of truth for the URDF (Pinocchio) and the MJCF
# (MuJoCo). Regenerate the shipped files with `make description` after editing.
# Lengths in metres, masses in kilograms, angles in degrees where the key says _deg.
name: rb03a1_like
# Modified (Craig) Denavit-Hartenberg parameters, one row per joint:
# [alpha_{i-1} (deg), a_{i-1} (m), d_i (m), theta offset (deg)]
mdh:
  - [0.0, 0.0, 0.3625, 0.0]
  - [-90.0, 0.045, 0.0, -90.0]
  - [0.0, 0.240, 0.0, 0.0]
  - [-90.0, 0.0245, 0.276, 0.0]
  - [90.0, 0.0, 0.0, 0.0]
  - [-90.0, 0.0, 0.0, 0.0]
flange_offset_m: 0.092          # d6: wrist centre to flange face along joint-6 axis
# Paper Table 1.
joint_range_deg:
  - [-150.0, 150.0]
  - [-51.0, 144.0]
  - [-131.0, 64.0]
  - [-150.0, 150.0]
  - [-120.0, 120.0]
  - [-360.0, 360.0]
max_speed_deg_s: [375.0, 375.0, 419.0, 600.0, 600.0, 750.0]
reduction_ratio: [81.075, 80.9656, 72.4678, 51.0363, 40.5047, 39.7193]
# Motor rotor inertia (kg m^2, motor side); armature = J_m * N^2 on the joint side.
motor_inertia_kg_m2: [1.3e-5, 1.3e-5, 6.0e-6, 2.5e-6, 2.5e-6, 2.0e-6]
# Peak joint torque the drive can apply (N m): torque saturation and URDF effort limit.
max_torque_nm: [180.0, 180.0, 90.0, 25.0, 25.0, 15.0]
base_mass_kg: 6.5
# Each moving link is modelled as solid primitives in its own joint frame.
# shape: cylinder (radius, length along axis) or box (size x y z); centre and axis in the
# link frame. Inertia follows from the primitive, so it is physically valid by construction.
links:
  - name: link_1
    mass_kg: 5.2
    shape: {type: cylinder, radius: 0.075, length: 0.20, centre: [0.0, 0.0, -0.10], axis: z}
  - name: link_2
    mass_kg: 5.6
    shape: {type: box, size: [0.24, 0.09, 0.11], centre: [0.12, 0.0, -0.03]}
  - name: link_3
    mass_kg: 3.4
    shape: {type: box, size: [0.10, 0.14, 0.12], centre: [0.012, 0.04, 0.0]}
  - name: link_4
    mass_kg: 2.1
    shape: {type: cylinder, radius: 0.045, length: 0.20, centre: [0.0, 0.0, -0.13], axis: z}
  - name: link_5
    mass_kg: 1.2
    shape: {type: box, size: [0.07, 0.07, 0.09], centre: [0.0, 0.0, 0.0]}
  - name: link_6
    mass_kg: 0.35
    shape: {type: cylinder, radius: 0.035, length: 0.03, centre: [0.0, 0.0, 0.077], axis: z}
# The tool of paper Fig. 2: F/T sensor housing on the flange, flange shaft on the sensor.
tool:
  sensor_housing: {mass_kg: 0.30, radius: 0.035}   # flange face to measuring plane
  sensor_frame_offset_m: 0.02     # measuring plane of the sensor above the flange face
  sensor_yaw_deg: -120.0          # R(tool0 -> ft_sensor) = Rz(-theta'), eq. 12 with theta' = 120
  shaft: {mass_kg: 0.15, radius: 0.010, length_m: 0.126, tip_radius: 0.012}  # D' = 0.126 m
