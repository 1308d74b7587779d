"""The spatial tick's packed arguments, declared once (:data:`SPATIAL`), and the slot
constants generated from it.

The spatial tick (:mod:`mpcc.control.spatial_kernels`) takes the planar kernels' two
arrays (``ip`` int64, ``fp`` float64; the workspace follows the constants in ``fp``).
:data:`SPATIAL` lists its blocks in memory order: an entry named like a planar slot
(:data:`mpcc.control.kernel_slots.PLANAR`) is that slot, with the spatial shape, for
everything the shared stiffness kernels read (sizes, C*, W, G, V_int, B_j, q_ref, M_θ,
β_o, β, K_j and their scratch); the others are numbered from
:data:`~mpcc.control.kernel_slots.N_SLOTS`. :class:`mpcc.control.spatial_pack.SpatialPack`
allocates from the same declaration. How to add a slot: docs/controller.md.

Sizes: those of :func:`mpcc.control.kernel_slots.sizes` with 6-D blocks (``nl = 6 nvo +
6``, ``nint = L - 6``, ``T = 12 nvo + L``), and ``nj`` the model's joints, ``nf = 2 + nvo``
the frames evaluated. Placements are 12 floats: the rotation row by row, then the
translation.
"""

from __future__ import annotations

from mpcc.control.kernel_slots import N_OUT, N_SCAL, N_SLOTS, SLOTS, Flag, lsq_workspace_size
from mpcc.control.layout import Entry, Layout, n_slots, numbers

HELD = int(Flag.HELD)
"""Flag of a spatial tick: τ came out non-finite (a stiffness divided by ~0, or τ
overflowing); the tick did nothing after it (no jump, filter or clipping) and the caller
returns the hold torque (:mod:`mpcc.control.safety`)."""
FEEDFORWARD_CUT = int(Flag.FEEDFORWARD_CUT)
"""Flag of a spatial tick (with SATURATED): at a clipped joint the feed-forward g(q) + τ_o
alone exceeds the effort limit."""

_SCRATCH = "(sz, sz)"
SPATIAL = Layout(
    first=N_SLOTS,
    ints=(
        Entry("I_NJ", "()", "the model's joints (revolute, any fixed axis)"),
        Entry("I_NF", "()", "frames evaluated: the two tips (grasp order), then the VOs'"),
        Entry("I_SRIGID", "()", "the rigid grasp whose tip carries the object, -1: Kabsch"),
    ),
    lists=(
        Entry("I_JPAR", "(nj,)", "parent joint, -1 for the world"),
        Entry("I_JCOL", "(nj,)", "the joint's column in the robot's joint order"),
        Entry("I_FPAR", "(nf,)", "parent joint of each frame"),
        Entry("I_GROWS", "(2,)", "transmitted rows of each grasp (rows of H)"),
        Entry("I_VOSIDE", "(nvo, 4)", "own grasp, other grasp, first and last+1 distal joint"),
        Entry("I_PIV", "(npiv,)", "planar: integer scratch"),
    ),
    consts=(
        Entry("F_JPL", "(nj, 12)", "joint placements in the parent joint's frame"),
        Entry("F_INER", "(nj, 4)", "link mass (kg) and centre of mass (m, joint frame)"),
        Entry("F_AXIS", "(nj, 3)", "each joint's unit axis in its own frame"),
        Entry("F_GRAV", "(3,)", "gravity, m/s², world"),
        Entry("F_FPL", "(nf, 12)", "frame placements in the parent joint's frame"),
        Entry("F_H", "(L, 6)", "the grasps' H stacked"),
        Entry("F_SGPL", "(2, 12)", "object -> transmission frame of each grasp"),
        Entry("F_STRANS", "(v1, 6, 6)", "the virtual arms' transfer maps"),
        Entry("F_T2O", "(12,)", "rigid tip -> object at q_0"),
        Entry("F_REFP", "(8, 3)", "the tips' points at q_0 (Kabsch), m"),
        Entry("F_POSE0", "(12,)", "the object's placement at q_0"),
        Entry("F_ALEN", "(1,)", "a, the Kabsch points' distance along the tip axes, m"),
        Entry("F_D", "(nl,)", "planar: exact's residual scaling D (6-D blocks)"),
        Entry("F_TAUO", "(m,)", "the object's feed-forward τ_o, N·m"),
        Entry("F_GOPINV", "(6, L)", "planar: G_o's pseudo-inverse"),
        Entry("F_VINT", "(L, i1)", "planar: internal forces"),
        Entry("F_G", "(T, nl)", "planar: the paper's G"),
        Entry("F_W", "(T,)", "planar: the paper's W"),
        Entry("F_CINV", "(nl, nl)", "planar: C*⁻¹"),
        Entry("F_C", "(nl, nl)", "planar: C*"),
        Entry("F_SCAL", "(N_SCAL,)", "planar: scalars"),
        Entry("F_B", "(m, m)", "planar: B_j"),
        Entry("F_QREF", "(m,)", "planar: q_ref"),
        Entry("F_CL", "(nl, nl)", "planar: C*'s Cholesky factor"),
        Entry("F_CLI", "(nl, nl)", "planar: its inverse"),
        Entry("F_TMAX", "(m,)", "planar: effort limits"),
    ),
    work=(
        Entry("W_OMI", "(nj, 12)", "joint placements, world"),
        Entry("W_OMF", "(nf, 12)", "frame placements, world"),
        Entry("W_JL", "(nf, 6, m)", "frame Jacobians, LOCAL"),
        Entry("W_SUB", "(nj, 4)", "subtree mass and first moment (gravity)"),
        Entry("W_GRAVT", "(m,)", "g(q), N·m"),
        Entry("W_SPOSE", "(12,)", "the object's placement"),
        Entry("W_STR", "(2, 12)", "transmission frames, world"),
        Entry("W_TIPJ", "(2, 6, m)", "the tips' Jacobians, transmission axes"),
        Entry("W_KPTS", "(8, 3)", "the tips' points now (Kabsch), m"),
        Entry("W_TMP", "(6, m)", "scratch"),
        Entry("W_T12", "(12,)", "scratch placement"),
        Entry("W_BO", "(L, m)", "planar: β_o"),
        Entry("W_M", "(nl, m)", "planar: M_θ"),
        Entry("W_BETA", "(T, m)", "planar: β"),
        Entry("W_K", "(m, m)", "planar: K_j"),
        Entry("W_OUT", "(N_OUT,)", "planar: the tick's facts"),
        Entry("W_E", "(m,)", "planar: q_ref - q"),
        Entry("W_QI", "(m, i1)", "planar: internal motions"),
        Entry("W_A", "(nl, m)", "planar"),
        Entry("W_AT", "(m, nl)", "planar"),
        Entry("W_VH", "(m, nl)", "planar"),
        Entry("W_DG", "(nl,)", "planar"),
        Entry("W_Q", "(m, nl)", "planar"),
        Entry("W_RI", "(nl, nl)", "planar"),
        Entry("W_MID", "(nl, nl)", "planar"),
        Entry("W_KPREV", "(m, m)", "planar: K_j before the tick"),
        Entry("W_KF", "(m, m)", "planar: the filtered K_j"),
        Entry("W_SATMASK", "(m,)", "planar: the joints the last tick clipped"),
        Entry("W_QLAST", "(m,)", "the last finite q, rad (NaN before any tick)"),
        Entry("W_SATCOUNT", "(m + 1,)", "per joint the clipped ticks; the feed-forward cuts"),
        Entry("W_LSQ", "(lsq,)", "exact's least squares without the SVD (kernel_lsq_schur)"),
        Entry("W_PA", "(m + nl, T)", "paper: [(Wβ)ᵀ; (WG)ᵀ], then L and the reflected (WG)ᵀ"),
        Entry("W_PV", "(min(m, T), T)", "paper: the LQ's reflection vectors"),
        Entry("W_PZ", "(m, m + 1)", "paper: the RZ reflection vectors"),
        Entry("W_PN", "(m + nl + T,)", "paper: scratch vector"),
        *(
            Entry(name, _SCRATCH, "planar: scratch")
            for name in SLOTS
            if SLOTS["W_BQ"] <= SLOTS[name] <= SLOTS["W_F2"]
        ),
    ),
)
"""The spatial layout: the reference (module docstring)."""

SPATIAL_SLOTS: dict[str, int] = {k: v for k, v in numbers(SPATIAL, SLOTS).items() if k not in SLOTS}
"""Slot number per name of the spatial slots (the shared planar ones are in
:data:`~mpcc.control.kernel_slots.SLOTS`)."""
globals().update(SPATIAL_SLOTS)
N_SPATIAL_SLOTS = n_slots(SPATIAL, SLOTS)


def __getattr__(name: str) -> int:
    """Slot constants are generated from :data:`SPATIAL`; anything else is not here."""
    raise AttributeError(
        f"{__name__} has no slot {name!r}; the slots are {', '.join(SPATIAL_SLOTS)}"
    )


def spatial_sizes(m: int, nvo: int, L: int, nj: int) -> dict[str, int]:
    """The sizes the shapes of :data:`SPATIAL` are written in (module docstring)."""
    nl, nint, T = 6 * nvo + 6, L - 6, 12 * nvo + L
    return {
        "m": m,
        "nl": nl,
        "nvo": nvo,
        "L": L,
        "nint": nint,
        "T": T,
        "nj": nj,
        "nf": 2 + nvo,
        "sz": max(T, m, nl),
        "v1": max(nvo, 1),
        "i1": max(nint, 1),
        "npiv": 2 * max(m, nl, T) + 2,
        "lsq": lsq_workspace_size(nl, m),
        "N_SCAL": N_SCAL,
        "N_OUT": N_OUT,
    }
