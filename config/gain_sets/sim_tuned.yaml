# A gain set tuned for the simulated RB03A1-like arm (paper_like profile), beside the paper's
# set (paper.yaml). Same structure and unit convention: translations in MILLIMETRES inside the
# controller, rotations in rad, forces in N, moments in N m. Select it with
# `--set controller.gain_set=sim_tuned`; results name it (metrics.json: gain_set).
#
# Design (DESIGN.md sections 7-8; numbers checked on exp2/exp3 in simulation, see docs/results_notes.md):
# - Force axis Z (S_z = 0), on the sliding surface eq. 14: M_d z'' + C_d z' = F_hat - F_d,
#   against the 20 N/mm workpiece: M_d s^2 + C_d s + 20 = 0. M_d = 20 / 16^2 = 0.078125,
#   C_d = 2 sqrt(20 M_d) = 2.5: critically damped at 16 rad/s (2.5 Hz), well below the 20 Hz
#   (126 rad/s) position servo with its 1-cycle delay (about 9 deg of phase at 16 rad/s).
#   The paper set is s^2 + s + 4 (2 rad/s, damping ratio 0.25).
# - Impedance axes X, Y: K_d = 50 N/mm, M_d = 0.5, C_d = 10 (critically damped, 10 rad/s);
#   rotations: K_d = 200 N m/rad, M_d = 2, C_d = 40 (critically damped, 10 rad/s). The paper's
#   5 N m/rad, M_d = 100 rotational impedance is a 28 s, 11 %-damped mode that lets the tool
#   tilt; a tilted tool turns the path's X friction into tool-Z force.
# - Realisation of eqs. 17-21 (free: C1, C2, A; eq. 21 keeps the surface dynamics exact):
#   C1 = 0 and A = -C_d / M_d make K_vz - C2^-1 C1 = 0, so the noisy measured twist
#   (white noise 0.002 rad/s per joint, ~1 mm/s at tool0) no longer enters z through eq. 17; it
#   only enters through s in the reaching term. (The paper's K_vz = 8 along Z integrates that
#   noise into z: +-0.4 N of force ripple at 1 Hz.)
# - Reaching term D: about 2 1/s against the Cartesian inertia at the work pose
#   (M_x diagonal ~ [10.4, 4.9, 4.4] kg, [0.27, 0.57, 0.0035] kg m^2); it removes the offset
#   between commanded and equivalent velocity (servo lag, ramp clamp) slowly enough that the
#   measured-twist noise stays out of the command.
# - epsilon = 0.01 with a boundary layer: sat(s / phi) instead of sgn(s) (chattering), phi of
#   about the measured-twist noise (1 mm/s, 0.01-0.02 rad/s).
# - Observer K_I: the paper's (the observer is not retuned here, so exp3/exp4 compare the
#   controllers on the same estimate).
# - Tested and NOT adopted (exp2 at -40 N, seed 0): a faster force loop along Z,
#   critically damped at 30 rad/s (M_d,z = 20/30^2 = 0.0222, C_d,z = 1.333, A_z = -60). It lowers
#   the exp2 RMSE from 0.071 to 0.047 N but the end-of-motion excursion only from 0.42 to
#   0.33 N (the target is 0.2 N): that excursion is a 30-50 ms stick-slip event of the contact
#   and joint friction as the tool comes to rest, shorter than the 10 Hz filter and any
#   force loop the 20 Hz position servo allows; and a faster loop on the observer-fed runs
#   (exp3/exp4) passes more of the observer's noise. The 16 rad/s loop stays.
# Units of D, epsilon and phi follow hsmic.py (eq. 30 is evaluated in controller units with
# M_u = U M_x U^-1): D s and epsilon are generalised forces in U-scaled units, i.e. mN for the
# translational rows (D: mN/(mm/s) = N/(m/s)), N m for the rotational rows.
name: sim_tuned
description: Gains tuned for the simulated arm (critically damped force loop), translations in mm.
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
impedance:                        # eqs. 13-16 (also the ordinary impedance baseline)
  m_d: [0.5, 0.5, 0.078125, 2, 2, 2]
  c_d: [10, 10, 2.5, 40, 40, 40]
  k_d: [50, 50, 0, 200, 200, 200]   # k_d along Z is unused (S_z = 0)
sliding_mode:                     # eqs. 17-23
  c1: [0, 0, 0, 0, 0, 0]
  c2: [0.001, 0.001, 0.1, 0.001, 0.001, 0.001]
  a: [-20, -20, -32, -20, -20, -20]   # = -C_d / M_d per axis
  d: [20, 10, 8.6, 0.54, 1.1, 0.007]
  epsilon: 0.01
  boundary_layer: [1, 1, 1, 0.01, 0.01, 0.02]
proportional:                     # sensor-fed P controller (planning trajectory of exp. 4)
  kp: [0, 0, 0.2, 0, 0, 0]        # 0.2 mm/s per N: pole at 4 1/s on 20 N/mm (as paper)
observer:
  k_i: [1, 10, 5, 0.5, 1, 0.01]   # K_I of eq. 9: the paper's
