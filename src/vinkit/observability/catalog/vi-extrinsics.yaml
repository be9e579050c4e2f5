# Not from the papers, but the classical result of Mirzaei & Roumeliotis (IEEE T-RO 2008), Kelly &
# Sukhatme (IJRR 2011) and Martinelli (FnT 2013 Theorem 2, there in the local frame): camera + IMU in
# the global frame with unbiased accelerometer and gyroscope (known inputs A, Omega), known gravity,
# one point landmark l (a state, not pinned at the origin) and the unknown, constant camera-IMU
# extrinsics: translation p_BC (camera origin in the IMU frame) and rotation qc (camera -> IMU).
# 20-dimensional state [p, v, q, l, p_BC, qc]; the camera gives the projective bearing x/z, y/z of
# the landmark in the camera frame, P = C^T (R^T (l - p) - p_BC), C = R(qc).
# Expected: with general motion (generic A, Omega) the extrinsics p_BC, qc and the relative landmark
# l - p, the speed, roll and pitch are observable; the only symmetries are the global translation
#   [e_i, 0_3, 0_4, e_i, 0_3, 0_4], i = x, y, z
# and the yaw about gravity
#   [-p_y, p_x, 0, -v_y, v_x, 0, (-q_z, -q_y, q_x, q_t)/2, -l_y, l_x, 0, 0_3, 0_4]
# (rank 16).  Pure rotation about the IMU origin: see vi-extrinsics-rotation.
name: vi-extrinsics
description: "Camera + IMU in the global frame, one landmark, unknown camera-IMU extrinsics p_BC, qc (Mirzaei-Roumeliotis 2008, Kelly-Sukhatme 2011): global translation + yaw unobservable."
state: [p_x, p_y, p_z, v_x, v_y, v_z, q_t, q_x, q_y, q_z, l_x, l_y, l_z,
        pc_x, pc_y, pc_z, qc_t, qc_x, qc_y, qc_z]
inputs: {known: [A_x, A_y, A_z, Omega_x, Omega_y, Omega_z], unknown: []}
parameters: {g: 9.81}
definitions:
  # R = R(q) (Hamilton, q w q* = R w): IMU -> global
  R11: "q_t^2 + q_x^2 - q_y^2 - q_z^2"
  R12: "2*(q_x*q_y - q_t*q_z)"
  R13: "2*(q_x*q_z + q_t*q_y)"
  R21: "2*(q_x*q_y + q_t*q_z)"
  R22: "q_t^2 - q_x^2 + q_y^2 - q_z^2"
  R23: "2*(q_y*q_z - q_t*q_x)"
  R31: "2*(q_x*q_z - q_t*q_y)"
  R32: "2*(q_y*q_z + q_t*q_x)"
  R33: "q_t^2 - q_x^2 - q_y^2 + q_z^2"
  # C = R(qc): camera -> IMU
  C11: "qc_t^2 + qc_x^2 - qc_y^2 - qc_z^2"
  C12: "2*(qc_x*qc_y - qc_t*qc_z)"
  C13: "2*(qc_x*qc_z + qc_t*qc_y)"
  C21: "2*(qc_x*qc_y + qc_t*qc_z)"
  C22: "qc_t^2 - qc_x^2 + qc_y^2 - qc_z^2"
  C23: "2*(qc_y*qc_z - qc_t*qc_x)"
  C31: "2*(qc_x*qc_z - qc_t*qc_y)"
  C32: "2*(qc_y*qc_z + qc_t*qc_x)"
  C33: "qc_t^2 - qc_x^2 - qc_y^2 + qc_z^2"
  # E = R^T (l - p) - p_BC: landmark relative to the camera origin, IMU axes
  E_x: "R11*(l_x - p_x) + R21*(l_y - p_y) + R31*(l_z - p_z) - pc_x"
  E_y: "R12*(l_x - p_x) + R22*(l_y - p_y) + R32*(l_z - p_z) - pc_y"
  E_z: "R13*(l_x - p_x) + R23*(l_y - p_y) + R33*(l_z - p_z) - pc_z"
  # P = C^T E: landmark in the camera frame
  P_x: "C11*E_x + C21*E_y + C31*E_z"
  P_y: "C12*E_x + C22*E_y + C32*E_z"
  P_z: "C13*E_x + C23*E_y + C33*E_z"
dynamics:
  p_x: v_x
  p_y: v_y
  p_z: v_z
  # dv/dt = R A + [0, 0, -g]
  v_x: "R11*A_x + R12*A_y + R13*A_z"
  v_y: "R21*A_x + R22*A_y + R23*A_z"
  v_z: "R31*A_x + R32*A_y + R33*A_z - g"
  # dq/dt = q Omega / 2
  q_t: "-(q_x*Omega_x + q_y*Omega_y + q_z*Omega_z)/2"
  q_x: "(q_t*Omega_x + q_y*Omega_z - q_z*Omega_y)/2"
  q_y: "(q_t*Omega_y + q_z*Omega_x - q_x*Omega_z)/2"
  q_z: "(q_t*Omega_z + q_x*Omega_y - q_y*Omega_x)/2"
  l_x: "0"
  l_y: "0"
  l_z: "0"
  pc_x: "0"
  pc_y: "0"
  pc_z: "0"
  qc_t: "0"
  qc_x: "0"
  qc_y: "0"
  qc_z: "0"
outputs:
  h_u: "P_x/P_z"
  h_v: "P_y/P_z"
  h_q: "q_t^2 + q_x^2 + q_y^2 + q_z^2"
  h_qc: "qc_t^2 + qc_x^2 + qc_y^2 + qc_z^2"
checks:
  pc_x: pc_x
  pc_y: pc_y
  pc_z: pc_z
  qc_t: qc_t
  qc_x: qc_x
  qc_y: qc_y
  qc_z: qc_z
  dl_z: "l_z - p_z"
  range: "sqrt((l_x - p_x)^2 + (l_y - p_y)^2 + (l_z - p_z)^2)"
  V_x: "R11*v_x + R21*v_y + R31*v_z"
  v_z: v_z
  Q_r: "(q_t*q_x + q_y*q_z)/(1 - 2*(q_x^2 + q_y^2))"
  Q_p: "q_t*q_y - q_z*q_x"
  tan_yaw: "2*(q_t*q_z + q_x*q_y)/(1 - 2*(q_y^2 + q_z^2))"
  p_x: p_x
  dl_x: "l_x - p_x"
