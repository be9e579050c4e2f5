# FnT Theorem 2 (Sec. 2.4.2): camera + IMU, biased accelerometer and gyroscope, unknown gravity
# magnitude and unknown camera-IMU transformation (R^c, q^c), one point feature.
# 24-dimensional state X_n of eq. (2.4), dynamics eq. (2.5), outputs eq. (2.6)-(2.7).
# Expected: a single symmetry w_s^Rotz = [0_6, -q_z, -q_y, q_x, q_t, 0_14] (eq. 2.12, yaw); the
# feature, V, both biases, roll, pitch, g, R^c and q^c are observable.  The paper's direct symbolic
# rank took 101,734 s in Matlab.
name: fnt-thm2
description: "Camera + IMU, biases, g and camera-IMU extrinsics unknown (FnT Theorem 2, eq. 2.4-2.7): only yaw unobservable."
state: [F_x, F_y, F_z, V_x, V_y, V_z, q_t, q_x, q_y, q_z,
        Abias_x, Abias_y, Abias_z, Obias_x, Obias_y, Obias_z,
        X_c, Y_c, Z_c, qc_t, qc_x, qc_y, qc_z, g]
inputs: {known: [A_x, A_y, A_z, Omega_x, Omega_y, Omega_z], unknown: []}
definitions:
  # third row of R(q) (q w q* = R w): G = q* [0,0,-g] q = -g [R31, R32, R33]
  R31: "2*(q_x*q_z - q_t*q_y)"
  R32: "2*(q_y*q_z + q_t*q_x)"
  R33: "q_t^2 - q_x^2 - q_y^2 + q_z^2"
  # C = R(q^c): camera -> local; R_{q^c} w = q^c* w q^c = C^T w (local -> camera)
  C11: "qc_t^2 + qc_x^2 - qc_y^2 - qc_z^2"
  C12: "2*(qc_x*qc_y - qc_t*qc_z)"
  C13: "2*(qc_x*qc_z + qc_t*qc_y)"
  C21: "2*(qc_x*qc_y + qc_t*qc_z)"
  C22: "qc_t^2 - qc_x^2 + qc_y^2 - qc_z^2"
  C23: "2*(qc_y*qc_z - qc_t*qc_x)"
  C31: "2*(qc_x*qc_z - qc_t*qc_y)"
  C32: "2*(qc_y*qc_z + qc_t*qc_x)"
  C33: "qc_t^2 - qc_x^2 - qc_y^2 + qc_z^2"
  W_x: "Omega_x - Obias_x"                 # Omega - Omega_bias (local frame)
  W_y: "Omega_y - Obias_y"
  W_z: "Omega_z - Obias_z"
  cW_x: "C11*W_x + C21*W_y + C31*W_z"      # ^c Omega = R_{q^c} (Omega - Omega_bias)
  cW_y: "C12*W_x + C22*W_y + C32*W_z"
  cW_z: "C13*W_x + C23*W_y + C33*W_z"
  U_x: "V_x + W_y*Z_c - W_z*Y_c"           # V + (Omega - Omega_bias) x R^c
  U_y: "V_y + W_z*X_c - W_x*Z_c"
  U_z: "V_z + W_x*Y_c - W_y*X_c"
  cU_x: "C11*U_x + C21*U_y + C31*U_z"      # R_{q^c} [V + (Omega - Omega_bias) x R^c]
  cU_y: "C12*U_x + C22*U_y + C32*U_z"
  cU_z: "C13*U_x + C23*U_y + C33*U_z"
dynamics:
  # d cF/dt = M(^c Omega) cF - R_{q^c}[V + (Omega - Omega_bias) x R^c], M(w) F = F x w
  F_x: "F_y*cW_z - F_z*cW_y - cU_x"
  F_y: "F_z*cW_x - F_x*cW_z - cU_y"
  F_z: "F_x*cW_y - F_y*cW_x - cU_z"
  # dV/dt = M(Omega - Omega_bias) V + A - A_bias + G
  V_x: "V_y*W_z - V_z*W_y + A_x - Abias_x - g*R31"
  V_y: "V_z*W_x - V_x*W_z + A_y - Abias_y - g*R32"
  V_z: "V_x*W_y - V_y*W_x + A_z - Abias_z - g*R33"
  # dq/dt = q (Omega - Omega_bias) / 2
  q_t: "-(q_x*W_x + q_y*W_y + q_z*W_z)/2"
  q_x: "(q_t*W_x + q_y*W_z - q_z*W_y)/2"
  q_y: "(q_t*W_y + q_z*W_x - q_x*W_z)/2"
  q_z: "(q_t*W_z + q_x*W_y - q_y*W_x)/2"
  Abias_x: "0"
  Abias_y: "0"
  Abias_z: "0"
  Obias_x: "0"
  Obias_y: "0"
  Obias_z: "0"
  X_c: "0"
  Y_c: "0"
  Z_c: "0"
  qc_t: "0"
  qc_x: "0"
  qc_y: "0"
  qc_z: "0"
  g: "0"
outputs:
  h_u: "F_x/F_z"
  h_v: "F_y/F_z"
  h_q: "q_t^2 + q_x^2 + q_y^2 + q_z^2"
  h_p: "qc_t^2 + qc_x^2 + qc_y^2 + qc_z^2"
checks:
  F_x: F_x
  F_y: F_y
  F_z: F_z
  V_x: V_x
  V_y: V_y
  V_z: V_z
  Abias_x: Abias_x
  Abias_y: Abias_y
  Abias_z: Abias_z
  Obias_x: Obias_x
  Obias_y: Obias_y
  Obias_z: Obias_z
  X_c: X_c
  Y_c: Y_c
  Z_c: Z_c
  qc_t: qc_t
  qc_x: qc_x
  qc_y: qc_y
  qc_z: qc_z
  g: g
  Q_r: "(q_t*q_x + q_y*q_z)/(1 - 2*(q_x^2 + q_y^2))"
  Q_p: "q_t*q_y - q_z*q_x"
  tan_yaw: "2*(q_t*q_z + q_x*q_y)/(1 - 2*(q_y^2 + q_z^2))"
