"""Slot layout of the packed arguments of the compiled kernels (:mod:`mpcc.control.kernels`)
and the views that read blocks out of them.

The numbers are part of the cached compiled code: change them only together with
:mod:`mpcc.control.pack`.
"""

from __future__ import annotations

from numba import njit

from mpcc.control.linalg_nb import FASTMATH, Arr

OK, NOT_REALISABLE, BAD_SIZE, BAD_INPUT = 0, 1, 2, 3
"""Status of a kernel call (see :mod:`mpcc.control.kernels`): its low bits (``& CODE``).
NOT_REALISABLE (``exact``): C* cannot be realised at this posture; K_j is then exact's
weighted least squares."""
CODE = 7
"""Mask of a status' code; the bits above are flags a tick may add to it."""
SATURATED, JUMPED, RANK_DROP = 8, 16, 32
"""Flags of a tick: τ clipped at an effort limit; K_j moved by more than the jump threshold
(relative, Frobenius); the rank below its reference value."""
JACOBI_MAX = 12
"""Largest matrix of the paper fallback diagonalised by Jacobi rotations; LAPACK beyond."""

# -- integer slots ---------------------------------------------------------------------------
I_M1, I_M2, I_NVO, I_L, I_NINT, I_POSE, I_RIGID, I_T, I_NL = 0, 1, 2, 3, 4, 5, 6, 7, 8
I_LC = 9  # 2 entries: l_c of each arm
I_ROWS = 11  # 6 entries: the transmitted rows of each arm (3 per arm, -1 padded)
I_VOARM, I_VOLINK, I_PIV = 17, 18, 19  # offsets (in ip) of the lists / pivot scratch
# -- offsets of float constants (in fp) ------------------------------------------------------
F_BASES, F_LEN, F_GPL, F_VOOFF, F_GO, F_GOPINV, F_VINT = 20, 21, 22, 23, 24, 25, 26
F_TRANSFER, F_G, F_W, F_RIGID, F_CINV, F_C, F_SCAL, F_B, F_QREF = range(27, 36)
F_CL, F_CLI = 36, 37  # the lower Cholesky factor of C* and its inverse
S_LOGDET, S_KP, S_KI, S_RTOL = 0, 1, 2, 3  # entries of the F_SCAL block (kp, ki: NaN = default)
S_JUMP, S_RANK0 = 4, 5  # the jump threshold (relative) and the reference rank (NaN: none)
S_ALPHA = 6  # the K_j filter's gain per tick (1: no filter)
S_CNORM = 7  # ‖C*‖₂ for exact's least squares (0: the kernel computes it)
N_SCAL = 8
# -- offsets of workspace blocks (in ws) -----------------------------------------------------
W_P, W_PHI, W_POSE, W_TR, W_JO, W_BO, W_JVO, W_M, W_BETA, W_K, W_OUT, W_E = range(38, 50)
W_QI, W_A, W_AT, W_VH, W_DG, W_Q, W_RI, W_MID = range(50, 58)
W_BQ, W_VH2, W_DG2, W_Q1, W_WQ, W_GW, W_LW, W_X, W_RT, W_VH3, W_DG3, W_Z = range(58, 70)
W_EE, W_S, W_V, W_LAM, W_ZV, W_QS, W_KS, W_LS, W_MQ, W_F1, W_F2 = range(70, 81)
I_METHOD = 81  # the tick's method: 0 exact, 1 paper
F_TMAX, W_KPREV, W_SATMASK = 82, 83, 84  # effort limits (m,); K_j before the tick; clipped joints
W_KF = 85  # the filtered K_j (m, m) τ uses when S_ALPHA < 1
F_D = 86  # exact's residual scaling D (nl,): sqrt(block weight / C*_aa)
N_SLOTS = 87
O_KP, O_KI, O_RANK, O_ZERO, O_STATUS, O_JUMP = 0, 1, 2, 3, 4, 5  # entries of the W_OUT block
N_OUT = 6


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def _v1(a: Arr, ip: Arr, slot: int, n: int) -> Arr:
    o = ip[slot]
    return a[o : o + n]


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def _v2(a: Arr, ip: Arr, slot: int, r: int, c: int) -> Arr:
    o = ip[slot]
    return a[o : o + r * c].reshape((r, c))


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def _v3(a: Arr, ip: Arr, slot: int, n: int, r: int, c: int) -> Arr:
    o = ip[slot]
    return a[o : o + n * r * c].reshape((n, r, c))
