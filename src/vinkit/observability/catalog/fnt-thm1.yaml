# FnT Theorem 1 (Sec. 2.4, from [36]): camera + IMU with biased accelerometer and gyroscope, unknown
# gravity magnitude g, known camera-IMU transformation (camera frame = IMU frame), one point feature
# at the global origin.  17-dimensional state [r, v, q, A_bias, Omega_bias, g], dynamics eq. (2.1).
# Expected: observable are the feature position in the local frame, the speed in the local frame,
# both biases, roll, pitch and g; the only symmetry is the rotation about the vertical (yaw).
name: fnt-thm1
description: "Camera + IMU, biases and g unknown, known extrinsics (FnT Theorem 1): only yaw unobservable."
state: [r_x, r_y, r_z, v_x, v_y, v_z, q_t, q_x, q_y, q_z,
        Abias_x, Abias_y, Abias_z, Obias_x, Obias_y, Obias_z, g]
inputs: {known: [A_x, A_y, A_z, Omega_x, Omega_y, Omega_z], unknown: []}
definitions:
  R11: "q_t^2 + q_x^2 - q_y^2 - q_z^2"
  R12: "2*(q_x*q_y - q_t*q_z)"
  R13: "2*(q_x*q_z + q_t*q_y)"
  R21: "2*(q_x*q_y + q_t*q_z)"
  R22: "q_t^2 - q_x^2 + q_y^2 - q_z^2"
  R23: "2*(q_y*q_z - q_t*q_x)"
  R31: "2*(q_x*q_z - q_t*q_y)"
  R32: "2*(q_y*q_z + q_t*q_x)"
  R33: "q_t^2 - q_x^2 - q_y^2 + q_z^2"
  a_x: "A_x - Abias_x"          # bias-corrected specific force (local frame)
  a_y: "A_y - Abias_y"
  a_z: "A_z - Abias_z"
  W_x: "Omega_x - Obias_x"      # bias-corrected angular speed (local frame)
  W_y: "Omega_y - Obias_y"
  W_z: "Omega_z - Obias_z"
  Fx: "R11*r_x + R21*r_y + R31*r_z"   # q* r q (feature in the local frame, up to sign)
  Fy: "R12*r_x + R22*r_y + R32*r_z"
  Fz: "R13*r_x + R23*r_y + R33*r_z"
dynamics:
  r_x: v_x
  r_y: v_y
  r_z: v_z
  v_x: "R11*a_x + R12*a_y + R13*a_z"
  v_y: "R21*a_x + R22*a_y + R23*a_z"
  v_z: "R31*a_x + R32*a_y + R33*a_z - g"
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
  g: "0"
outputs:
  h_u: "Fx/Fz"
  h_v: "Fy/Fz"
  h_q: "q_t^2 + q_x^2 + q_y^2 + q_z^2"
checks:
  F_x: Fx
  F_y: Fy
  F_z: Fz
  V_x: "R11*v_x + R21*v_y + R31*v_z"
  V_y: "R12*v_x + R22*v_y + R32*v_z"
  V_z: "R13*v_x + R23*v_y + R33*v_z"
  Abias_x: Abias_x
  Abias_y: Abias_y
  Abias_z: Abias_z
  Obias_x: Obias_x
  Obias_y: Obias_y
  Obias_z: Obias_z
  g: g
  Q_r: "(q_t*q_x + q_y*q_z)/(1 - 2*(q_x^2 + q_y^2))"
  Q_p: "q_t*q_y - q_z*q_x"
  tan_yaw: "2*(q_t*q_z + q_x*q_y)/(1 - 2*(q_y^2 + q_z^2))"
