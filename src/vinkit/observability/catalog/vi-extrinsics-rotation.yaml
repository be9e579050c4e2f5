# Variant of vi-extrinsics (same frames and notation) for the degenerate motion "pure rotation
# about the IMU origin": the IMU position p is constant and v = 0, so v leaves the state and the
# specific force is no longer a free input: the accelerometer reads R^T [0, 0, g], a function of q,
# which becomes an output; only Omega stays a (known) input.  17-dimensional state [p, q, l, p_BC, qc].
# Expected (by hand): besides the global translation and the yaw of vi-extrinsics, the scaling
# (p, l, p_BC) -> s (p, l, p_BC) keeps p constant and the camera-frame bearing unchanged, so a
# fifth symmetry [p, 0_4, l, p_BC, 0_4] appears: the magnitude |p_BC| (together with the landmark
# depth) is unobservable, while the direction of p_BC, qc, roll and pitch stay observable (rank 12).
name: vi-extrinsics-rotation
description: "vi-extrinsics under pure rotation about the IMU origin (v = 0, accelerometer = R^T g): translation, yaw and scale of p_BC/landmark unobservable."
state: [p_x, p_y, p_z, q_t, q_x, q_y, q_z, l_x, l_y, l_z,
        pc_x, pc_y, pc_z, qc_t, qc_x, qc_y, qc_z]
inputs: {known: [Omega_x, Omega_y, Omega_z], unknown: []}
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
  # pure rotation about the IMU origin: p constant, v = 0
  p_x: "0"
  p_y: "0"
  p_z: "0"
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
  # the accelerometer now measures a function of the state: R^T [0, 0, g]
  h_A_x: "g*R31"
  h_A_y: "g*R32"
  h_A_z: "g*R33"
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
  pc_norm: "sqrt(pc_x^2 + pc_y^2 + pc_z^2)"
  pc_dir_y: "pc_y/pc_x"
  pc_dir_z: "pc_z/pc_x"
  range_over_pc: "((l_x - p_x)^2 + (l_y - p_y)^2 + (l_z - p_z)^2)/(pc_x^2 + pc_y^2 + pc_z^2)"
  range: "sqrt((l_x - p_x)^2 + (l_y - p_y)^2 + (l_z - p_z)^2)"
  Q_r: "(q_t*q_x + q_y*q_z)/(1 - 2*(q_x^2 + q_y^2))"
  Q_p: "q_t*q_y - q_z*q_x"
  tan_yaw: "2*(q_t*q_z + q_x*q_y)/(1 - 2*(q_y^2 + q_z^2))"
  p_x: p_x
  dl_x: "l_x - p_x"
