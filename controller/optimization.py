"""Configuration optimisation (Sec. 6.2, Fig. 4): improve the VKC-oriented manipulability of both arms in place.

The base is still and ``v`` is held (``χ̇ = 0`` with respect to the torso), and so is the relative pose of the hands;
together these fix both tool frames in the torso, so each 7-DoF arm (the PR2's) can only move along its
one-dimensional self motion. Each iteration solves one small QP (the structure of Table 2 with ``χ̇ = 0``) on a
persistent OSQP workspace:

    min_{q̇, ν}  W‖q̇‖² + Q_ν‖ν‖² + λ_k (∇γ_v1 · q̇_1 + ∇γ_v2 · q̇_2)
    s.t.        J_tei q̇_i − ν_i = V_tei^fb    (hold each tool frame; V^fb corrects integration drift at rate k)
                q̇ within the joint velocity limits and the position-limit velocity bounds,

``γ_vi`` is the paper's negative measure (13) and ``∇γ_vi`` its closed-form gradient (14), so the linear term
enlarges both ellipsoids. ``λ_k`` is rescaled every iteration so that the unconstrained step would move the joints at
``speed`` rad/s (plain gradient flow slows to a crawl as ``|∇γ_v|`` shrinks). Then ``q ← q + q̇ dt``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from controller.config import ControllerConfig
from controller.errors import InputError, ModelError
from controller.kinematics import RobotKinematics
from controller.limits import joint_velocity_bounds
from controller.manipulability import vkc_gradient_factor_14, vkc_manipulability_13
from controller.qp import QPWorkspace, solver_settings
from controller.qp_layout import hold_layout
from controller.rotations import log_map
from controller.rows import relative_rows
from controller.tick import TickKinematics, quat_fast
from controller.vkc import VirtualKinematicChain, relative_pose


@dataclass(frozen=True, eq=False)
class OptimizationResult:
    """Outcome of :func:`optimize_configuration`.

    Attributes:
        q_initial, q_final: configurations (nq,).
        gamma_v_initial, gamma_v_final: ``(γ_v1, γ_v2)`` of (13), the paper's negative values.
        ratio: ``γ_v_final / γ_v_initial`` per arm (the paper's Fig. 4: ×3.7 for one arm).
        history_gamma_v: ``γ_v`` per iteration (n+1)×2; history_q: configurations (n+1)×nq.
        tool_drift_m, tool_drift_rad: largest change of either tool frame's pose in the torso over the run.
        relative_drift_m, relative_drift_rad: largest change of the hands' relative pose over the run.
        iterations: iterations run.
    """

    q_initial: np.ndarray
    q_final: np.ndarray
    gamma_v_initial: np.ndarray
    gamma_v_final: np.ndarray
    ratio: np.ndarray
    history_gamma_v: np.ndarray
    history_q: np.ndarray
    tool_drift_m: float
    tool_drift_rad: float
    relative_drift_m: float
    relative_drift_rad: float
    iterations: int


def optimize_configuration(
    kin: RobotKinematics,
    q0,
    config: ControllerConfig | None = None,
    *,
    iterations: int = 4000,
    dt: float = 0.01,
    speed: float = 1.0,
    hold_gain: float = 50.0,
    tol: float = 1e-7,
    improve: bool = True,
    hold: str = "tools",
) -> OptimizationResult:
    """Move both arms along their self motion to improve ``γ_v`` of both arms, holding ``v`` and the relative pose.

    Args:
        kin: the robot; q0: start configuration (nq,).
        config: weights, limits and solver settings (joint velocity weight, position-limit margin/gain, eps).
        iterations: maximum iterations; dt: integration step [s]; speed: joint speed of the unconstrained gradient
            step [rad/s]; hold_gain: rate at which tool-pose drift is corrected [1/s];
        tol: stop when the total improvement of ``|γ_v1| + |γ_v2|`` over 20 iterations is below this.
        improve: False follows the gradient the other way (to construct a documented poor starting configuration:
            the worst point of a configuration's self motion).
        hold: ``"tools"`` (default) holds both tool frames in the torso (v and the relative pose; each arm moves
            along its one-dimensional self motion); ``"relative"`` holds only the hands' relative pose (9-10), the
            paper's literal "fixed relative pose": v may then move and turn in the torso (8 free directions).
    """
    if hold not in ("tools", "relative"):
        raise InputError(f"hold must be 'tools' or 'relative', got {hold!r}")
    config = ControllerConfig() if config is None else config
    q = kin.check_configuration(q0).copy()
    if iterations < 1 or not (dt > 0 and speed > 0 and hold_gain > 0):
        raise InputError("iterations must be ≥ 1 and dt, speed, hold_gain positive")
    vkc = VirtualKinematicChain.from_kinematics(kin)
    tick = TickKinematics(kin, vkc.T_bt)

    # rows 0-11: the held tool frames (rows 0-5 arm 1, 6-11 arm 2) or the relative pose (rows 0-5; 6-11 unused)
    na, m = kin.n_arm, 2 * kin.n_arm  # variables [q̇_1 na, q̇_2 na, ν 12] (controller.qp_layout.hold_layout)
    layout = hold_layout(na)
    qp = QPWorkspace.from_layout(layout, solver_settings(config))
    pat = qp.A
    i_rows = layout.blocks["hold"].ravel()
    hold_rows, bound_rows = layout.rows["hold"], layout.rows["joint bounds"]
    block = np.zeros((12, m))
    qp.P.data[:] = layout.P_diagonal(config)

    t = tick.compute(q)
    tools0 = [(t.p_te1.copy(), t.R_te1.copy()), (t.p_te2.copy(), t.R_te2.copy())]
    T1, T2 = np.eye(4), np.eye(4)
    T1[:3, :3], T1[:3, 3] = t.R_te1, t.p_te1
    T2[:3, :3], T2[:3, 3] = t.R_te2, t.p_te2
    p12_0, R12_0 = relative_pose(T1, T2)
    p12_0_list, Q12_0 = p12_0.tolist(), quat_fast(R12_0.tolist())
    v_max = kin.v_max[3:] * config.velocity_limit_scale
    history_g, history_q = [], []
    drift_m = drift_rad = rel_m = rel_rad = 0.0
    n = 0
    for n in range(iterations + 1):
        t = tick.compute(q)
        gamma_v = vkc_manipulability_13(t.det, t.det_tv2)
        history_g.append(gamma_v.copy())
        history_q.append(q.copy())
        for (p0, R0), p, R in zip(tools0, (t.p_te1, t.p_te2), (t.R_te1, t.R_te2), strict=True):
            drift_m = max(drift_m, float(np.linalg.norm(p - p0)))
            drift_rad = max(drift_rad, float(np.linalg.norm(log_map(R @ R0.T))))
        rel_m = max(rel_m, float(np.linalg.norm(t.p12 - p12_0)))
        rel_rad = max(rel_rad, float(np.linalg.norm(log_map(R12_0.T @ (t.R_te1.T @ t.R_te2)))))
        if n == iterations:
            break
        if n >= 20:
            gain_21 = np.sum(np.abs(history_g[-1])) - np.sum(np.abs(history_g[-21]))
            if (gain_21 if improve else -gain_21) < tol:
                break
        # (14): ∂γ_vi/∂q = −2|γ_i|/det(J_tv)² · |γ_i| g_i (the stable form, finite at a singular arm)
        grad = vkc_gradient_factor_14(np.array(t.gamma_list), t.det_tv2)[:, None] * tick.scaled_trace_contractions(t)
        g_norm = float(np.abs(grad).max())
        if not np.isfinite(g_norm) or g_norm == 0.0:
            break
        # unconstrained minimiser of W q̇² + λ g·q̇ is q̇ = −λ g / 2W: scale λ so that its largest joint speed is `speed`
        lam = 2.0 * config.joint_velocity_weight * speed / g_norm * (1.0 if improve else -1.0)
        if hold == "tools":
            for k, (p0, R0), p, R in zip((0, 6), tools0, (t.p_te1, t.p_te2), (t.R_te1, t.R_te2), strict=True):
                qp.l[k : k + 3] = -hold_gain * (p - p0)
                qp.l[k + 3 : k + 6] = hold_gain * log_map(R0 @ R.T)
            qp.u[hold_rows] = qp.l[hold_rows]
            block[0:6, 0:na] = t.J_te1
            block[6:12, na:m] = t.J_te2
        else:
            A_rel, b_rel, _, _ = relative_rows(t, p12_0_list, Q12_0, hold_gain, hold_gain)
            block[0:6] = A_rel
            qp.l[0:6] = qp.u[0:6] = b_rel
            qp.l[6:12] = qp.u[6:12] = 0.0  # unused rows: 0 · q̇ − ν = 0
        lo, hi = joint_velocity_bounds(
            q[3:],
            kin.q_lower[3:],
            kin.q_upper[3:],
            v_max,
            config.position_limit_margin,
            config.position_limit_gain,
            dt,
        )
        qp.l[bound_rows], qp.u[bound_rows] = lo, hi
        pat.data[i_rows] = block.ravel()
        qp.A_changed = True
        qp.q[layout.variables["arms"]] = lam * grad.ravel()
        x, ok, status = qp.solve()
        if not ok:
            raise RuntimeError(f"configuration optimisation: QP failed at iteration {n} ({status})")
        q[3:] += np.minimum(np.maximum(x[:m], lo), hi) * dt
    g = np.array(history_g)
    return OptimizationResult(
        q_initial=np.asarray(q0, dtype=float).copy(),
        q_final=q.copy(),
        gamma_v_initial=g[0],
        gamma_v_final=g[-1],
        ratio=g[-1] / g[0],
        history_gamma_v=g,
        history_q=np.array(history_q),
        tool_drift_m=drift_m,
        tool_drift_rad=drift_rad,
        relative_drift_m=rel_m,
        relative_drift_rad=rel_rad,
        iterations=n,
    )


#: Arm perturbation of the documented Fig. 4 start (a parameter of the paper's Sec. 6.2 experiment on a 7-joint arm,
#: left arm [rad]; the right arm gets the mirror image).
FIG4_PERTURBATION = np.array([0.3, 0.2, -0.6, 0.5, 0.4, -0.3, 0.2])


def arm_mirror(kin: RobotKinematics) -> np.ndarray:
    """Sign of each arm joint under the mirror image in the torso's x-z plane (left arm ↔ right arm), from the model.

    Reflecting a rotation by θ about ``a`` in a plane (matrix ``M``, det −1) gives the rotation by θ about ``−M a``.
    So if the right arm is the left arm's mirror image, joint k of the right arm at ``s_k θ`` mirrors joint k of the
    left arm at θ, with ``s_k = −a_r · M a_l`` (±1), the axes taken in the torso at zero arm angles. Raises
    :class:`~controller.errors.ModelError` when the arms are not mirror images of each other.
    """
    s = kin.compute(np.zeros(kin.nq))
    M = np.diag([1.0, -1.0, 1.0])
    signs = -np.einsum("ik,ij,jk->k", s.J_te2[3:], M, s.J_te1[3:])
    if not np.allclose(np.abs(signs), 1.0, atol=1e-9):
        raise ModelError(f"{kin.path}: the right arm is not the left arm mirrored in the torso's x-z plane")
    return np.sign(signs)


def fig4_start_configuration(kin: RobotKinematics, config: ControllerConfig | None = None) -> np.ndarray:
    """The documented starting configuration of the Sec. 6.2 experiment (a robot with 7-joint mirrored arms).

    The robot's home posture with the left arm moved by :data:`FIG4_PERTURBATION` and the right arm by its mirror
    image (:func:`arm_mirror`, so the grasp stays symmetric), then moved along its self motion (tool frames held) to
    the *worst* VKC manipulability reachable that way (``optimize_configuration(..., improve=False)``).
    """
    if kin.n_arm != FIG4_PERTURBATION.size:
        raise ModelError(f"the Sec. 6.2 start is defined for 7-joint arms; {kin.path} has {kin.n_arm}-joint arms")
    q = kin.home.copy()
    q[kin.left_arm] += FIG4_PERTURBATION
    q[kin.right_arm] += arm_mirror(kin) * FIG4_PERTURBATION
    return optimize_configuration(kin, q, config, improve=False).q_final


def __getattr__(name: str):
    if name == "ARM_MIRROR":  # the default robot's (the PR2's) mirror signs, for code written before arm_mirror(kin)
        return arm_mirror(RobotKinematics.from_mjcf())
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
