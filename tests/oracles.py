"""Readable references that only the tests use (the oracles of the per-block tests): each is the textbook form of
something the controller computes faster elsewhere, kept here so that ``controller/`` holds one implementation of
each equation."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from controller.rotations import cross


def transfer_twist(V: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Twist of another point of the same rigid body: ``[v + ω × r; ω]``, ``r`` from the old to the new origin
    (the reference of (8), :func:`controller.vkc.vkc_constraint_8`)."""
    return np.concatenate((V[:3] + cross(V[3:], r), V[3:]))


def trace_contraction(J: np.ndarray, B: np.ndarray) -> np.ndarray:
    """``g_j = Σ_{a,k} B[a,k] ∂J[a,k]/∂q_j`` for a revolute serial chain, in O(n) from the closed form of
    :func:`controller.manipulability.jacobian_derivative`: with ``a_k = v_k × b_k + ω_k × β_k`` and ``c_k = b_k × ω_k``
    (``B`` columns ``[b_k; β_k]``), ``g_j = ω_j · Σ_{k>j} a_k + v_j · Σ_{k≤j} c_k``."""
    v, w = J[:3], J[3:]
    bv, bw = B[:3], B[3:]
    a = cross(v, bv) + cross(w, bw)
    c = cross(bv, w)
    suffix = np.cumsum(a[:, ::-1], axis=1)[:, ::-1]  # Σ_{k≥j}
    after = np.zeros_like(a)
    after[:, :-1] = suffix[:, 1:]  # Σ_{k>j}
    prefix = np.cumsum(c, axis=1)
    return np.einsum("aj,aj->j", w, after) + np.einsum("aj,aj->j", v, prefix)


def extended_chain_forward(chain, q_base, chi) -> np.ndarray:
    """``T_wv`` of the extended chain (:class:`controller.vkc.VirtualKinematicChain`) at ``(q_b, χ)``, by
    Pinocchio's forward kinematics (the finite differences of ``C``)."""
    q = np.concatenate((q_base, chi))
    pin.framesForwardKinematics(chain.model, chain.data, q)
    return chain.data.oMf[chain.frame_id].homogeneous.copy()
