# The paper's gain set (section 6.2.3; DESIGN.md section 8), with its unit convention made
# explicit. The paper gives no units. Worked through eqs. 17-21 along Z (S_z = 0):
#   K_vz = C2^-1 (C_d/M_d + A) = 10 (1 - 0.2) = 8,  K_fz = C2^-1 M_d^-1 = 2,
# so on the sliding surface (eq. 14) 5 z'' + 5 z' = F_d - F_e: a commanded velocity of
# 0.2 (F_hat - F_d) per newton after a 1 s lag. Against the 20 kN/m workpiece (20 N/mm) that
# is s^2 + s + 4 = 0 with translations in MILLIMETRES (slow, stable, as the paper reports);
# in metres it would be s^2 + s + 4000 = 0, unstable behind a 20 Hz position servo.
# Hence translation_unit: mm. The controller multiplies the translational components of the
# pose error e, twists, accelerations, s and z by 1000 at its boundary; rotations stay in
# rad, forces in N, moments in N m. M_x and C_x of eq. 6 come from the dynamics in SI; eq. 30
# is evaluated in controller units with M_u = U M_x U^-1, C_u = U C_x U^-1 (U = diag(1000,
# 1000, 1000, 1, 1, 1); dobhsmic/core/hsmic.py). The torque-like quantity T_A' of eq. 30 on a
# translational row is therefore M_x (kg) times mm/s^2 = mN, so D s and epsilon are in mN on
# the translational rows (D: mN/(mm/s) = N/(m/s)) and in N m on the rotational rows. The
# numbers below are the paper's, unchanged; only their units are stated here.
# (The paper's C2 lists five entries; the sixth, 0.001, follows DESIGN.md section 8.)
name: paper
description: Gains of the paper, section 6.2.3, translations in mm.
translation_unit: mm
units:
  translation: mm                 # must equal translation_unit
  rotation: rad
  force: N
  moment: N m
  time: s
  # Rows 1-3 (translations) / rows 4-6 (rotations) of each diagonal gain:
  m_d: N/(mm/s^2) | N m/(rad/s^2)
  c_d: N/(mm/s) | N m/(rad/s)
  k_d: N/mm | N m/rad
  c1: 1/s
  c2: (mm/s) per unit z | (rad/s) per unit z
  a: 1/s
  d: mN/(mm/s) = N/(m/s) | N m/(rad/s)   (acts through M_u = U M_x U^-1, see hsmic.py)
  epsilon: mN | N m
  boundary_layer: mm/s | rad/s  (width of sat(s/phi); 0 = sgn(s) as in the paper)
  proportional_kp: (mm/s)/N | (rad/s)/(N m)
  observer_k_i: 1/s
# S: 1 = impedance (position) control, 0 = force control. Z of tool0 is force controlled.
selection: [1, 1, 0, 1, 1, 1]
impedance:                        # eqs. 13-16
  m_d: [100, 100, 5, 100, 100, 100]
  c_d: [5, 5, 5, 5, 5, 5]
  k_d: [5, 5, 5, 5, 5, 5]
sliding_mode:                     # eqs. 17-23
  c1: [0.1, 0.1, 0.1, 0, 0, 0]
  c2: [0.001, 0.001, 0.1, 0.001, 0.001, 0.001]
  a: [-0.1, -0.1, -0.2, 0, 0, 0]
  d: [0.5, 0.5, 1, 0.1, 0.1, 0.1]
  epsilon: 0.01
  boundary_layer: [0, 0, 0, 0, 0, 0]
proportional:                     # sensor-fed P controller (planning trajectory of exp. 4)
  kp: [0, 0, 0.2, 0, 0, 0]        # 0.2 mm/s per N: pole at 4 1/s on 20 N/mm
observer:
  k_i: [1, 10, 5, 0.5, 1, 0.01]   # K_I of eq. 9 (paper: K_f)
