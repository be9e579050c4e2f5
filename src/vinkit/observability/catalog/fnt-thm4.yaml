# FnT Theorem 4 (Sec. 2.6.2): two accelerometers (along y and z) and no gyroscope, uncalibrated
# camera observing at least five features, so that it gives its orientation, its angular speed in its
# own frame and its position and speed up to the scale 1/mu (outputs eq. 2.24-2.27).
# 23-dimensional state X_2^u of eq. (2.22) with one feature, dynamics eq. (2.23); A_x is unknown.
# The camera speed output (eq. 2.25) contains the known angular speed, which the analysis therefore
# treats as a measured state.
# Expected: the whole state is observable (after adding A_x and its first time derivative).
name: fnt-thm4
description: "Two accelerometers, no gyroscope, uncalibrated camera, >= 5 features (FnT Theorem 4, eq. 2.22-2.27): observable."
state: [F_x, F_y, F_z, V_x, V_y, V_z, q_t, q_x, q_y, q_z, Abias_y, Abias_z,
        X_c, Y_c, Z_c, qc_t, qc_x, qc_y, qc_z, g_x, g_y, g_z, mu]
inputs: {known: [A_y, A_z, cOmega_x, cOmega_y, cOmega_z], unknown: [A_x]}
definitions:
  R11: "q_t^2 + q_x^2 - q_y^2 - q_z^2"     # R(q): IMU -> global (q w q* = R w)
  R12: "2*(q_x*q_y - q_t*q_z)"
  R13: "2*(q_x*q_z + q_t*q_y)"
  R21: "2*(q_x*q_y + q_t*q_z)"
  R22: "q_t^2 - q_x^2 + q_y^2 - q_z^2"
  R23: "2*(q_y*q_z - q_t*q_x)"
  R31: "2*(q_x*q_z - q_t*q_y)"
  R32: "2*(q_y*q_z + q_t*q_x)"
  R33: "q_t^2 - q_x^2 - q_y^2 + q_z^2"
  C11: "qc_t^2 + qc_x^2 - qc_y^2 - qc_z^2" # C = R(q^c): camera -> IMU; R_{q^c} = C^T
  C12: "2*(qc_x*qc_y - qc_t*qc_z)"
  C13: "2*(qc_x*qc_z + qc_t*qc_y)"
  C21: "2*(qc_x*qc_y + qc_t*qc_z)"
  C22: "qc_t^2 - qc_x^2 + qc_y^2 - qc_z^2"
  C23: "2*(qc_y*qc_z - qc_t*qc_x)"
  C31: "2*(qc_x*qc_z - qc_t*qc_y)"
  C32: "2*(qc_y*qc_z + qc_t*qc_x)"
  C33: "qc_t^2 - qc_x^2 - qc_y^2 + qc_z^2"
  W_x: "C11*cOmega_x + C12*cOmega_y + C13*cOmega_z"   # Omega = C ^cOmega (IMU frame)
  W_y: "C21*cOmega_x + C22*cOmega_y + C23*cOmega_z"
  W_z: "C31*cOmega_x + C32*cOmega_y + C33*cOmega_z"
  G_x: "R11*g_x + R21*g_y + R31*g_z"       # G = q* g q (gravity in the IMU frame)
  G_y: "R12*g_x + R22*g_y + R32*g_z"
  G_z: "R13*g_x + R23*g_y + R33*g_z"
  U_x: "V_x + W_y*Z_c - W_z*Y_c"           # V + Omega x R^c
  U_y: "V_y + W_z*X_c - W_x*Z_c"
  U_z: "V_z + W_x*Y_c - W_y*X_c"
  cU_x: "C11*U_x + C21*U_y + C31*U_z"      # ^cV = R_{q^c} [V + Omega x R^c]
  cU_y: "C12*U_x + C22*U_y + C32*U_z"
  cU_z: "C13*U_x + C23*U_y + C33*U_z"
dynamics:
  F_x: "F_y*cOmega_z - F_z*cOmega_y - cU_x" # M(^cOmega) ^cF - ^cV (eq. 2.23)
  F_y: "F_z*cOmega_x - F_x*cOmega_z - cU_y"
  F_z: "F_x*cOmega_y - F_y*cOmega_x - cU_z"
  V_x: "V_y*W_z - V_z*W_y + A_x + G_x"
  V_y: "V_z*W_x - V_x*W_z + A_y - Abias_y + G_y"
  V_z: "V_x*W_y - V_y*W_x + A_z - Abias_z + G_z"
  q_t: "-(q_x*W_x + q_y*W_y + q_z*W_z)/2"
  q_x: "(q_t*W_x + q_y*W_z - q_z*W_y)/2"
  q_y: "(q_t*W_y + q_z*W_x - q_x*W_z)/2"
  q_z: "(q_t*W_z + q_x*W_y - q_y*W_x)/2"
  Abias_y: "0"
  Abias_z: "0"
  X_c: "0"
  Y_c: "0"
  Z_c: "0"
  qc_t: "0"
  qc_x: "0"
  qc_y: "0"
  qc_z: "0"
  g_x: "0"
  g_y: "0"
  g_z: "0"
  mu: "0"
outputs:
  h_Fx: "mu*F_x"                           # eq. 2.24
  h_Fy: "mu*F_y"
  h_Fz: "mu*F_z"
  h_Vx: "mu*cU_x"                          # eq. 2.25
  h_Vy: "mu*cU_y"
  h_Vz: "mu*cU_z"
  h_t: "q_t*qc_t - q_x*qc_x - q_y*qc_y - q_z*qc_z"   # q q^c (eq. 2.26)
  h_x: "q_t*qc_x + qc_t*q_x + q_y*qc_z - q_z*qc_y"
  h_y: "q_t*qc_y + qc_t*q_y + q_z*qc_x - q_x*qc_z"
  h_z: "q_t*qc_z + qc_t*q_z + q_x*qc_y - q_y*qc_x"
  h_q: "q_t^2 + q_x^2 + q_y^2 + q_z^2"     # eq. 2.27
  h_qc: "qc_t^2 + qc_x^2 + qc_y^2 + qc_z^2"
checks:
  F_x: F_x
  F_y: F_y
  F_z: F_z
  Abias_z: Abias_z
  Abias_y: Abias_y
  g_x: g_x
  g_y: g_y
  g_z: g_z
  mu: mu
  g_norm: "g_x^2 + g_y^2 + g_z^2"
  V_z: V_z
  V_x: V_x
  q_t: q_t
  X_c: X_c
  Z_c: Z_c
  qc_t: qc_t
max_order: 2
