# FnT Theorem 5 (Sec. 2.6.3): a single accelerometer (along z) and no gyroscope, uncalibrated
# camera observing at least five features (outputs eq. 2.24-2.27, as for Theorem 4).
# 22-dimensional state X_1^u of eq. (2.28) with one feature; A_x and A_y are unknown.
# Expected: exactly one symmetry, the internal rotation about the accelerometer axis of eq. (2.29),
#   [0_3, V_y, -V_x, 0, -q_z/2, q_y/2, -q_x/2, q_t/2, 0, Y^c, -X^c, 0,
#    q^c_z/2, q^c_y/2, -q^c_x/2, -q^c_t/2, 0, 0, 0, 0];
# the features, A_z^bias, g and mu stay observable.
name: fnt-thm5
description: "One accelerometer, no gyroscope, uncalibrated camera, >= 5 features (FnT Theorem 5, eq. 2.28-2.29): internal rotation symmetry."
state: [F_x, F_y, F_z, V_x, V_y, V_z, q_t, q_x, q_y, q_z, Abias_z,
        X_c, Y_c, Z_c, qc_t, qc_x, qc_y, qc_z, g_x, g_y, g_z, mu]
inputs: {known: [A_z, cOmega_x, cOmega_y, cOmega_z], unknown: [A_x, A_y]}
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
  V_y: "V_z*W_x - V_x*W_z + A_y + G_y"
  V_z: "V_x*W_y - V_y*W_x + A_z - Abias_z + G_z"
  q_t: "-(q_x*W_x + q_y*W_y + q_z*W_z)/2"
  q_x: "(q_t*W_x + q_y*W_z - q_z*W_y)/2"
  q_y: "(q_t*W_y + q_z*W_x - q_x*W_z)/2"
  q_z: "(q_t*W_z + q_x*W_y - q_y*W_x)/2"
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
