# ICRA 2011 (Martinelli), Sec. II-III: camera + IMU (3 accelerometers, 3 gyroscopes), one point
# feature at the origin of the global frame, known extrinsics (camera frame = IMU frame), unbiased
# measurements.  Dynamics eq. (1), camera eq. (2), unit-quaternion constraint eq. (3).
# Expected (Sec. III): a single symmetry, the rotation about the vertical of eq. (4),
#   [-2 r_y, 2 r_x, 0, -2 v_y, 2 v_x, 0, -q_z, -q_y, q_x, q_t];
# observable: |r|, F = q* r q, V = q* v q, q* q, Q_r, Q_p (eq. 5), m_1, m_2 (eq. 17); yaw is not.
name: icra2011
description: "Monocular camera + IMU, one feature, known extrinsics (ICRA 2011 eq. 1-3): yaw symmetry (eq. 4)."
state: [r_x, r_y, r_z, v_x, v_y, v_z, q_t, q_x, q_y, q_z]
inputs: {known: [A_x, A_y, A_z, Omega_x, Omega_y, Omega_z], unknown: []}
parameters: {g: 9.81}
definitions:
  # R = rotation matrix of q (Hamilton, q w q* = R w): local (IMU/camera) -> global
  R11: "q_t^2 + q_x^2 - q_y^2 - q_z^2"
  R12: "2*(q_x*q_y - q_t*q_z)"
  R13: "2*(q_x*q_z + q_t*q_y)"
  R21: "2*(q_x*q_y + q_t*q_z)"
  R22: "q_t^2 - q_x^2 + q_y^2 - q_z^2"
  R23: "2*(q_y*q_z - q_t*q_x)"
  R31: "2*(q_x*q_z - q_t*q_y)"
  R32: "2*(q_y*q_z + q_t*q_x)"
  R33: "q_t^2 - q_x^2 - q_y^2 + q_z^2"
  # q* r q = R^T r: the feature position in the local frame up to its sign (F = -q* r q)
  Fx: "R11*r_x + R21*r_y + R31*r_z"
  Fy: "R12*r_x + R22*r_y + R32*r_z"
  Fz: "R13*r_x + R23*r_y + R33*r_z"
dynamics:
  r_x: v_x
  r_y: v_y
  r_z: v_z
  # dv/dt = q A q* + a_g with a_g = [0, 0, -g]
  v_x: "R11*A_x + R12*A_y + R13*A_z"
  v_y: "R21*A_x + R22*A_y + R23*A_z"
  v_z: "R31*A_x + R32*A_y + R33*A_z - g"
  # dq/dt = q Omega / 2
  q_t: "-(q_x*Omega_x + q_y*Omega_y + q_z*Omega_z)/2"
  q_x: "(q_t*Omega_x + q_y*Omega_z - q_z*Omega_y)/2"
  q_y: "(q_t*Omega_y + q_z*Omega_x - q_x*Omega_z)/2"
  q_z: "(q_t*Omega_z + q_x*Omega_y - q_y*Omega_x)/2"
outputs:
  h_u: "Fx/Fz"
  h_v: "Fy/Fz"
  h_q: "q_t^2 + q_x^2 + q_y^2 + q_z^2"
checks:
  norm_r: "sqrt(r_x^2 + r_y^2 + r_z^2)"
  F_x: Fx
  F_y: Fy
  F_z: Fz
  V_x: "R11*v_x + R21*v_y + R31*v_z"
  V_y: "R12*v_x + R22*v_y + R32*v_z"
  V_z: "R13*v_x + R23*v_y + R33*v_z"
  Q_r: "(q_t*q_x + q_y*q_z)/(1 - 2*(q_x^2 + q_y^2))"
  Q_p: "q_t*q_y - q_z*q_x"
  m_1: "(q_x^2 + q_y^2)/(q_t*q_y - q_x*q_z)"
  m_2: "(q_x^2 + q_y^2)/(q_t*q_x + q_y*q_z)"
  tan_yaw: "2*(q_t*q_z + q_x*q_y)/(1 - 2*(q_y^2 + q_z^2))"
  r_x: r_x
