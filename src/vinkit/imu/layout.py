"""Slot layout of the kernels' workspace: one stack ``M`` of 3x3 slots and one ``V`` of 3-vectors.

Error-state blocks (CPI eq. 64; Model 2 adds the orientation clone of eq. 93):
``TH = dtheta, BG = b~_g, BE = dbeta, BA = b~_a, AL = dalpha, TC = clone``. The transition
``Phi``, noise ``Q``, covariance ``P`` and a scratch ``N`` are 6x6 grids of 3x3 blocks stored at
``PHI + 6 i + j`` (and ``QB``, ``PB``, ``NB``). ``J`` slots hold the Jacobians; ``RK`` holds the
current ``R_{k,tau}``.
"""

from __future__ import annotations

from numba import njit

TH, BG, BE, BA, AL, TC = range(6)
PHI, QB, PB, NB = 0, 36, 72, 108
# Jacobians: J_q (paper sign), J_beta, H_beta, J_alpha, H_alpha, scratch x2, O_beta, O_alpha,
# clone terms x2.
JQ, JBE, HBE, JAL, HAL, JS1, JS2, OBE, OAL, JC1, JC2 = range(144, 155)
# Scratch matrices and the current orientation.
DR, G1, G2, RG1, RG2, R1, TMP, TMP2, S00, S11, S12, S22, RK = range(155, 168)
N_MAT = 168
# Vectors: rate, acceleration held, gravity in frame k, integrals, quadrature samples, g_tau.
WV, AV, GK, G1A, G2A, U1, U2, Y1, Y2, GTAU = range(10)
N_VEC = 10


@njit(cache=True)
def blk(base: int, i: int, j: int) -> int:
    """Slot of block ``(i, j)`` of the grid starting at ``base``."""
    return base + 6 * i + j


def _slot(base: int, i: int, j: int) -> int:
    return base + 6 * i + j


F_TT, F_TG = _slot(PHI, TH, TH), _slot(PHI, TH, BG)
F_BT, F_BG, F_BA, F_BC = _slot(PHI, BE, TH), _slot(PHI, BE, BG), _slot(PHI, BE, BA), _slot(PHI, BE, TC)
F_AT, F_AG, F_AA, F_AC = _slot(PHI, AL, TH), _slot(PHI, AL, BG), _slot(PHI, AL, BA), _slot(PHI, AL, TC)
