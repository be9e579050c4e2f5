# FnT Theorem 3 (Sec. 2.6.1): a single accelerometer (along z) and no gyroscope, calibrated camera
# (camera frame = IMU frame), unknown gravity magnitude, one point feature.
# 12-dimensional state X_1^c of eq. (2.18), dynamics eq. (2.19), outputs eq. (2.20)-(2.21).
# Unknown inputs: the angular speed Omega and A_x, A_y (extended criterion, FnT Sec. 2.5).
# Expected: after eight steps (state of dimension 45, Lie derivatives up to order 7) F, V, the
# bias A_z^bias and g are observable, and q keeps only the yaw rotation of eq. (2.12).
name: fnt-thm3
description: "One accelerometer, no gyroscope, calibrated camera (FnT Theorem 3, eq. 2.18-2.21): only yaw unobservable."
state: [F_x, F_y, F_z, V_x, V_y, V_z, q_t, q_x, q_y, q_z, Abias_z, g]
inputs: {known: [A_z], unknown: [A_x, A_y, Omega_x, Omega_y, Omega_z]}
definitions:
  R31: "2*(q_x*q_z - q_t*q_y)"     # G = q* [0,0,-g] q = -g [R31, R32, R33]
  R32: "2*(q_y*q_z + q_t*q_x)"
  R33: "q_t^2 - q_x^2 - q_y^2 + q_z^2"
dynamics:
  # dF/dt = M(Omega) F - V with M(w) F = F x w
  F_x: "F_y*Omega_z - F_z*Omega_y - V_x"
  F_y: "F_z*Omega_x - F_x*Omega_z - V_y"
  F_z: "F_x*Omega_y - F_y*Omega_x - V_z"
  # dV/dt = M(Omega) V + A - A_bias + G, A_bias = [0, 0, A_z^bias]
  V_x: "V_y*Omega_z - V_z*Omega_y + A_x - g*R31"
  V_y: "V_z*Omega_x - V_x*Omega_z + A_y - g*R32"
  V_z: "V_x*Omega_y - V_y*Omega_x + A_z - Abias_z - g*R33"
  q_t: "-(q_x*Omega_x + q_y*Omega_y + q_z*Omega_z)/2"
  q_x: "(q_t*Omega_x + q_y*Omega_z - q_z*Omega_y)/2"
  q_y: "(q_t*Omega_y + q_z*Omega_x - q_x*Omega_z)/2"
  q_z: "(q_t*Omega_z + q_x*Omega_y - q_y*Omega_x)/2"
  Abias_z: "0"
  g: "0"
outputs:
  h_u: "F_x/F_z"
  h_v: "F_y/F_z"
  h_q: "q_t^2 + q_x^2 + q_y^2 + q_z^2"
checks:
  F_x: F_x
  F_y: F_y
  F_z: F_z
  V_x: V_x
  V_y: V_y
  V_z: V_z
  Abias_z: Abias_z
  g: g
  Q_r: "(q_t*q_x + q_y*q_z)/(1 - 2*(q_x^2 + q_y^2))"
  Q_p: "q_t*q_y - q_z*q_x"
  tan_yaw: "2*(q_t*q_z + q_x*q_y)/(1 - 2*(q_y^2 + q_z^2))"
max_order: 7
