"""The planar kernels' packed arguments, declared once (:data:`PLANAR`), the slot
constants generated from it, the tick's statuses and modes, and the block views.

:data:`PLANAR` is the reference for the layout of :mod:`mpcc.control.kernels`: each
slot's name, shape (in the sizes below) and meaning. The module constants ``I_*``,
``F_*``, ``W_*`` and :data:`N_SLOTS` are its slot numbers; :class:`mpcc.control.pack.
PackedChain` allocates the blocks from the same declaration. How to add a slot:
docs/controller.md, "The kernels' memory layout".

Sizes: ``m`` joints, ``nl`` point-block rows (3 per virtual object, 3 for the object),
``nvo`` virtual objects, ``L`` transmitted rows, ``nint = L - 3`` internal forces,
``T = 6 nvo + L`` rows of the paper's G, and ``sz = max(T, m, nl)``, ``v1 = max(nvo, 1)``,
``i1 = max(nint, 1)``, ``npiv = 2 max(m, nl, T) + 2``.
"""

from __future__ import annotations

from enum import IntEnum, IntFlag

from numba import njit

from mpcc.control.layout import Entry, Layout, n_slots, numbers
from mpcc.control.linalg_nb import FASTMATH, Arr


class Status(IntEnum):
    """The code of a tick's status (``status & CODE``)."""

    OK = 0
    """K_j and τ computed."""
    NOT_REALISABLE = 1
    """``exact``: C* cannot be realised at this posture (K_j is exact's weighted least
    squares), or the stiffness came out non-finite (K_j keeps its last value)."""
    BAD_SIZE = 2
    """q, dq or τ has not m entries; nothing computed."""
    BAD_INPUT = 3
    """q or dq has a NaN or an infinity; nothing computed."""


class Flag(IntFlag):
    """The flags a tick adds above a status' code (``status & ~CODE``)."""

    SATURATED = 8
    """τ clipped at an effort limit."""
    JUMPED = 16
    """K_j moved by more than the jump threshold (relative, Frobenius)."""
    RANK_DROP = 32
    """The rank below its reference value (or NOT_REALISABLE)."""
    HELD = 64
    """Spatial: τ came out non-finite; the caller returns the hold torque."""
    FEEDFORWARD_CUT = 128
    """Spatial, with SATURATED: at a clipped joint g(q) + τ_o alone exceeds the limit."""


class Method(IntEnum):
    """The tick's method (slot ``I_METHOD``)."""

    EXACT = 0
    PAPER = 1


def describe(status: int) -> str:
    """A status' code and flags by name, e.g. ``"NOT_REALISABLE|RANK_DROP"``."""
    flags = [f.name for f in Flag if status & f and f.name]
    return "|".join([Status(status & CODE).name, *flags])


# the compiled kernels read plain ints
OK, NOT_REALISABLE, BAD_SIZE, BAD_INPUT = (int(s) for s in Status)
SATURATED, JUMPED, RANK_DROP = int(Flag.SATURATED), int(Flag.JUMPED), int(Flag.RANK_DROP)
CODE = 7
"""Mask of a status' code; the bits above are :class:`Flag`."""
JACOBI_MAX = 12
"""Largest matrix of the paper fallback diagonalised by Jacobi rotations; LAPACK beyond."""

S_LOGDET, S_KP, S_KI, S_RTOL = 0, 1, 2, 3  # entries of the F_SCAL block (kp, ki: NaN = default)
S_JUMP, S_RANK0 = 4, 5  # the jump threshold (relative) and the reference rank (NaN: none)
S_ALPHA = 6  # the K_j filter's gain per tick (1: no filter)
S_CNORM = 7  # ‖C*‖₂ for exact's least squares (0: the kernel computes it)
N_SCAL = 8
O_KP, O_KI, O_RANK, O_ZERO, O_STATUS, O_JUMP = 0, 1, 2, 3, 4, 5  # entries of the W_OUT block
N_OUT = 6

_SCRATCH = "(sz, sz)"
PLANAR = Layout(
    ints=(
        Entry("I_M1", "()", "joints of arm 1"),
        Entry("I_M2", "()", "joints of arm 2"),
        Entry("I_NVO", "()", "virtual objects, nvo"),
        Entry("I_L", "()", "transmitted rows, L"),
        Entry("I_NINT", "()", "internal-force dimension, nint = L - 3"),
        Entry("I_POSE", "()", "the pose rule, a PoseMode"),
        Entry("I_RIGID", "()", "the arm whose tip carries the object (PoseMode.RIGID), else -1"),
        Entry("I_T", "()", "rows of the paper's G, T"),
        Entry("I_NL", "()", "point-block rows, nl"),
        Entry("I_LC", "(2,)", "transmitted rows of each arm, l_c"),
        Entry("I_ROWS", "(6,)", "the transmitted rows of each arm (3 per arm, -1 padded)"),
        Entry("I_METHOD", "()", "the tick's method, a Method"),
    ),
    lists=(
        Entry("I_VOARM", "(v1,)", "arm of each virtual object"),
        Entry("I_VOLINK", "(v1,)", "1-based link of each virtual object"),
        Entry("I_PIV", "(npiv,)", "integer scratch: pivots and permutations"),
    ),
    consts=(
        Entry("F_BASES", "(2, 3)", "arm bases [x, y, angle], m and rad"),
        Entry("F_LEN", "(m,)", "link lengths, m"),
        Entry("F_GPL", "(2, 3)", "grasp placements on the object [x, y, angle]"),
        Entry("F_VOOFF", "(nvo,)", "each virtual object's distance from its joint, m"),
        Entry("F_GO", "(L, 3)", "the grasp matrix G_o"),
        Entry("F_GOPINV", "(3, L)", "its pseudo-inverse"),
        Entry("F_VINT", "(L, i1)", "orthonormal basis of null(G_oᵀ): internal forces"),
        Entry("F_TRANSFER", "(nvo, 3, 3)", "each virtual object's fixed transfer map"),
        Entry("F_G", "(T, nl)", "the paper's concatenated grasp matrix G"),
        Entry("F_W", "(T,)", "the diagonal of the paper's W"),
        Entry("F_RIGID", "(3,)", "the object's pose in the rigid tip's frame"),
        Entry("F_CINV", "(nl, nl)", "C*⁻¹, N/m"),
        Entry("F_C", "(nl, nl)", "C*, the desired compliance, m/N"),
        Entry("F_SCAL", "(N_SCAL,)", "scalars: the S_* entries"),
        Entry("F_B", "(m, m)", "B_j, joint damping, N·m·s/rad"),
        Entry("F_QREF", "(m,)", "q_ref, rad"),
        Entry("F_CL", "(nl, nl)", "the lower Cholesky factor of C*"),
        Entry("F_CLI", "(nl, nl)", "its inverse"),
        Entry("F_TMAX", "(m,)", "effort limits, N·m (inf: none)"),
        Entry("F_D", "(nl,)", "exact's residual scaling D: sqrt(block weight / C*_aa)"),
    ),
    work=(
        Entry("W_P", "(m + 2, 2)", "joint and tip positions of both arms, m"),
        Entry("W_PHI", "(m,)", "absolute link angles, rad"),
        Entry("W_POSE", "(3,)", "the object's pose [x, y, angle]"),
        Entry("W_TR", "(2, 3)", "the transmission frames"),
        Entry("W_JO", "(2, 3, m)", "the tips' Jacobians J_oa, transmission axes"),
        Entry("W_BO", "(L, m)", "β_o, the transmitted rows"),
        Entry("W_JVO", "(v1, 3, m)", "the virtual objects' Jacobians J_vo"),
        Entry("W_M", "(nl, m)", "the point map M_θ"),
        Entry("W_BETA", "(T, m)", "the paper's β"),
        Entry("W_K", "(m, m)", "K_j, N·m/rad"),
        Entry("W_OUT", "(N_OUT,)", "the tick's facts: the O_* entries"),
        Entry("W_E", "(m,)", "q_ref - q, rad"),
        Entry("W_QI", "(m, i1)", "orthonormal basis of the internal motions"),
        Entry("W_A", "(nl, m)", "exact: M_θ on the allowed motions"),
        Entry("W_AT", "(nl, m)", "exact: Cholesky factor / QR scratch"),
        Entry("W_VH", "(m, nl)", "Householder vectors"),
        Entry("W_DG", "(nl,)", "Householder scalars"),
        Entry("W_Q", "(m, nl)", "exact: W A; the true compliance's Y"),
        Entry("W_RI", "(nl, nl)", "exact: an inverse Cholesky factor"),
        Entry("W_MID", "(nl, nl)", "exact: C*⁻¹ - k_p L⁻ᵀL⁻¹"),
        Entry("W_BQ", _SCRATCH, "paper: β's QR"),
        Entry("W_VH2", _SCRATCH, "paper: its Householder vectors"),
        Entry("W_DG2", _SCRATCH, "paper: its Householder scalars"),
        Entry("W_Q1", _SCRATCH, "paper: P, K_j = P Pᵀ"),
        Entry("W_WQ", _SCRATCH, "paper: L_H⁻¹"),
        Entry("W_GW", _SCRATCH, "paper: H = EᵀE"),
        Entry("W_LW", _SCRATCH, "paper: Cholesky factor of H or S"),
        Entry("W_X", _SCRATCH, "paper: Qᵀ W G"),
        Entry("W_RT", _SCRATCH, "paper: R_1ᵀ"),
        Entry("W_VH3", _SCRATCH, "paper: Householder vectors of R_1ᵀ"),
        Entry("W_DG3", _SCRATCH, "paper: their scalars; the eigenvalue cut"),
        Entry("W_Z", _SCRATCH, "paper: Π Z products"),
        Entry("W_EE", _SCRATCH, "paper: E = Tm⁻ᵀ X"),
        Entry("W_S", _SCRATCH, "paper: S = E C* Eᵀ"),
        Entry("W_V", _SCRATCH, "paper: S's eigenvectors"),
        Entry("W_LAM", _SCRATCH, "paper: S's eigenvalues"),
        Entry("W_ZV", _SCRATCH, "paper: congruence scratch"),
        Entry("W_QS", _SCRATCH, "true compliance: Q of β_oᵀ V_int"),
        Entry("W_KS", _SCRATCH, "true compliance: Qsᵀ K Qs"),
        Entry("W_LS", _SCRATCH, "true compliance: its Cholesky factor"),
        Entry("W_MQ", _SCRATCH, "true compliance: K Qs"),
        Entry("W_F1", _SCRATCH, "paper: L_Hᵀ L_C"),
        Entry("W_F2", _SCRATCH, "paper: L_H⁻¹ L_C⁻ᵀ"),
        Entry("W_KPREV", "(m, m)", "K_j before the tick, N·m/rad"),
        Entry("W_SATMASK", "(m,)", "1.0 at the joints the last tick clipped"),
        Entry("W_LSQ", "(lsq,)", "exact's least squares without the SVD (kernel_lsq_schur)"),
        Entry("W_KF", "(m, m)", "the filtered K_j τ uses when S_ALPHA < 1, N·m/rad"),
    ),
)
"""The planar layout: the reference (module docstring)."""

SLOTS: dict[str, int] = numbers(PLANAR)
"""Slot number per name."""
globals().update(SLOTS)
N_SLOTS = n_slots(PLANAR)


def __getattr__(name: str) -> int:
    """Slot constants are generated from :data:`PLANAR`; anything else is not here."""
    raise AttributeError(f"{__name__} has no slot {name!r}; the slots are {', '.join(SLOTS)}")


@njit(cache=True)
def lsq_workspace_size(nl: int, m: int) -> int:
    """Floats of the workspace :func:`mpcc.control.kernel_lsq_schur.schur_stiffness` takes
    for nl coordinates and m joints (a bound over n_int): the ``W_LSQ`` block's size."""
    return 5 * nl * m + 3 * m * m + 4 * nl * nl + 4 * m + 8


def sizes(m: int, nl: int, nvo: int, L: int) -> dict[str, int]:
    """The sizes the shapes of :data:`PLANAR` are written in (module docstring)."""
    nint, T = L - 3, 6 * nvo + L
    return {
        "m": m,
        "nl": nl,
        "nvo": nvo,
        "L": L,
        "nint": nint,
        "T": T,
        "sz": max(T, m, nl),
        "v1": max(nvo, 1),
        "i1": max(nint, 1),
        "npiv": 2 * max(m, nl, T) + 2,
        "lsq": lsq_workspace_size(nl, m),
        "N_SCAL": N_SCAL,
        "N_OUT": N_OUT,
    }


# -- views: a block of a packed array, by its slot ---------------------------------------
@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def vector_view(a: Arr, ip: Arr, slot: int, n: int) -> Arr:
    """The block at ``ip[slot]`` of ``a`` as a vector ``(n,)``."""
    o = ip[slot]
    return a[o : o + n]


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def matrix_view(a: Arr, ip: Arr, slot: int, r: int, c: int) -> Arr:
    """The block at ``ip[slot]`` of ``a`` as a matrix ``(r, c)``."""
    o = ip[slot]
    return a[o : o + r * c].reshape((r, c))


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def stack_view(a: Arr, ip: Arr, slot: int, n: int, r: int, c: int) -> Arr:
    """The block at ``ip[slot]`` of ``a`` as n matrices ``(n, r, c)``."""
    o = ip[slot]
    return a[o : o + n * r * c].reshape((n, r, c))


_v1, _v2, _v3 = vector_view, matrix_view, stack_view  # the kernels' short names
