"""Slot layout of the spatial tick's packed arguments (:mod:`mpcc.control.spatial_kernels`).

The spatial tick takes the planar kernels' two arrays (``ip`` int64, ``fp`` float64; the
workspace follows the constants in ``fp``) with the planar slots of
:mod:`mpcc.control.kernel_slots` for everything the shared stiffness kernels read (sizes,
C*, W, G, V_int, B_j, q_ref, M_θ, β_o, β, K_j and their scratch) and the spatial slots
below, numbered after :data:`~mpcc.control.kernel_slots.N_SLOTS`.

Placements are stored as 12 floats: the rotation row by row, then the translation.
The numbers are part of the cached compiled code: change them only together with
:mod:`mpcc.control.spatial_pack`.
"""

from __future__ import annotations

from mpcc.control.kernel_slots import N_SLOTS

HELD = 64
"""Flag of a spatial tick: τ came out non-finite (a stiffness divided by ~0, or τ
overflowing); the tick did nothing after it (no jump, filter or clipping) and the caller
returns the hold torque (:mod:`mpcc.control.safety`)."""
FEEDFORWARD_CUT = 128
"""Flag of a spatial tick (with SATURATED): at a clipped joint the feed-forward g(q) + τ_o
alone exceeds the effort limit."""

# -- integer slots: sizes and offsets (in ip) of integer lists --------------------------
(
    I_NJ,  # the model's joints (all one-degree-of-freedom revolute, any fixed axis)
    I_NF,  # frames evaluated: the two tips (grasp order), then the virtual objects'
    I_SRIGID,  # the rigid grasp whose tip carries the object, -1: Kabsch fit
    I_JPAR,  # (n_j,) parent joint, -1 for the world
    I_JCOL,  # (n_j,) the joint's column in the robot's joint order
    I_FPAR,  # (n_f,) parent joint of each frame
    I_GROWS,  # (2,) transmitted rows of each grasp (rows of H)
    I_VOSIDE,  # (n_vo, 4) own grasp, other grasp, first and last+1 distal joint
    W_QLAST,  # (m,) workspace: the last finite q, rad (NaN before any tick)
) = range(N_SLOTS, N_SLOTS + 9)
# -- float constants (in fp) -------------------------------------------------------------
(
    F_JPL,  # (n_j, 12) joint placements in the parent joint's frame
    F_INER,  # (n_j, 4) link mass (kg) and centre of mass (m, joint frame)
    F_GRAV,  # (3,) gravity, m/s^2, world
    F_FPL,  # (n_f, 12) frame placements in the parent joint's frame
    F_H,  # (L, 6) the grasps' H stacked
    F_SGPL,  # (2, 12) object -> transmission frame of each grasp
    F_STRANS,  # (n_vo, 6, 6) the virtual arms' transfer maps
    F_T2O,  # (12,) rigid tip -> object at q_0
    F_REFP,  # (8, 3) the tips' points at q_0 (Kabsch)
    F_POSE0,  # (12,) the object's placement at q_0
    F_ALEN,  # (1,) a, the Kabsch points' distance along the tip axes, m
    F_TAUO,  # (m,) the object's feed-forward tau_o, N·m
) = range(N_SLOTS + 9, N_SLOTS + 21)
# -- workspace (in fp, after the constants) ----------------------------------------------
(
    W_OMI,  # (n_j, 12) joint placements, world
    W_OMF,  # (n_f, 12) frame placements, world
    W_JL,  # (n_f, 6, m) frame Jacobians, LOCAL
    W_SUB,  # (n_j, 4) subtree mass and first moment (gravity)
    W_GRAVT,  # (m,) g(q), N·m
    W_SPOSE,  # (12,) the object's placement
    W_STR,  # (2, 12) transmission frames, world
    W_TIPJ,  # (2, 6, m) the tips' Jacobians, transmission axes
    W_KPTS,  # (8, 3) the tips' points now (Kabsch)
    W_TMP,  # (6, m) scratch
    W_T12,  # (12,) scratch placement
) = range(N_SLOTS + 21, N_SLOTS + 32)
F_AXIS = N_SLOTS + 32  # (n_j, 3) each joint's unit axis in its own frame (float constant)
W_SATCOUNT = N_SLOTS + 33  # (m + 1,) workspace: per joint the clipped ticks; the ff cuts
# -- workspace of the row-oriented paper kernel (mpcc.control.kernel_spatial_paper) -------
(
    W_PA,  # (m + nl, T) [(W beta)^T; (W G)^T], then L and the reflected (W G)^T
    W_PV,  # (min(m, T), T) the LQ's reflection vectors
    W_PZ,  # (m, m + 1) the RZ reflection vectors
    W_PN,  # (m + nl + T,) scratch vector
) = range(N_SLOTS + 34, N_SLOTS + 38)
N_SPATIAL_SLOTS = N_SLOTS + 38
