"""The person's arms: an impedance between where the person means their hands to be and the table's far handle.

The person walks a path (:class:`vkc_gym.person.PersonPath`); their hands' *intended* pose follows it (the path's
position at the handle's height at reset, the path's yaw). The table's far handle is pulled towards that pose by a
spring-damper acting on the **relative** motion of hand and handle:

    f = K (p_des − p_h) + C (v_des − v_h) + f_support,        τ = K_r e_R + C_r (ω_des − ω_table)

with ``e_R`` the rotation vector taking the table's orientation to the intended one (its yaw follows the path's,
roll and pitch stay level), ``f_support`` the person's share of the table's weight (static balance of the table
between the robot's handles and the person's bar, recomputed for the episode's table mass), and the rotational
impedance that of two hands ``grip_width_m`` apart on the bar, each carrying half of ``K`` and ``C``:
``K_r = K w² / 4``, ``C_r = C w² / 4``.

This replaces a weld to a mocap body: MuJoCo's mocap bodies have zero velocity, so a weld's damping acts on the
table's *absolute* velocity, a damper to ground of some 8 kN·s/m (issue 13) that, not the robot's admittance,
damped the loop. Here the person yields like a human arm (stiffness and damping: :mod:`vkc_gym.interaction`'s
table, Tsuji et al. 1995, Takeda et al. 2004).

The wrench is applied to the table body (``xfrc_applied``, world frame, at the handle) and held for one control
tick (200 Hz; the arm's natural frequency with the table is ``√(K/m)`` ≈ 9 rad/s, ω·dt ≈ 0.05, well sampled).
The hands' own inertia is not modelled (it would add about 1–2 kg to the table's 10 kg).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from controller.errors import InputError
from controller.rotations import quat_multiply_floats

GRAVITY = 9.81


@dataclass(frozen=True)
class ArmImpedance:
    """The person's arm impedance (both arms together) [N/m, N·s/m], and the hands' spacing on the bar [m]."""

    stiffness_n_per_m: float = 800.0
    damping_ns_per_m: float = 40.0
    grip_width_m: float = 0.5

    def __post_init__(self):
        for name in ("stiffness_n_per_m", "damping_ns_per_m", "grip_width_m"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise InputError(f"ArmImpedance.{name} must be positive, got {v!r}")

    @property
    def rotational_stiffness(self) -> float:
        """``K_r = K w² / 4`` [N·m/rad]."""
        return self.stiffness_n_per_m * self.grip_width_m**2 / 4.0

    @property
    def rotational_damping(self) -> float:
        """``C_r = C w² / 4`` [N·m·s/rad]."""
        return self.damping_ns_per_m * self.grip_width_m**2 / 4.0


def arm_wrench(impedance: ArmImpedance, stretch, relative_velocity, rotation_error, relative_angular_velocity):
    """The arm's wrench on the handle without the weight support: ``(K s + C ṡ, K_r e_R + C_r ė_R)`` (two 3-tuples),
    from the stretch ``s = p_des − p_h`` [m], its rate [m/s], the rotation error [rad] and its rate [rad/s]."""
    gains = (
        impedance.stiffness_n_per_m,
        impedance.damping_ns_per_m,
        impedance.rotational_stiffness,
        impedance.rotational_damping,
    )
    return _arm_wrench(gains, stretch, relative_velocity, rotation_error, relative_angular_velocity)


def _arm_wrench(gains, stretch, relative_velocity, rotation_error, relative_angular_velocity):
    """:func:`arm_wrench` with the impedance as its four gains ``(K, C, K_r, C_r)``, in Python floats."""
    K, C, Kr, Cr = gains
    s0, s1, s2 = stretch
    v0, v1, v2 = relative_velocity
    e0, e1, e2 = rotation_error
    w0, w1, w2 = relative_angular_velocity
    f = (K * s0 + C * v0, K * s1 + C * v1, K * s2 + C * v2)
    return f, (Kr * e0 + Cr * w0, Kr * e1 + Cr * w1, Kr * e2 + Cr * w2)


def rotation_vector_between(q_from, q_to) -> tuple[float, float, float]:
    """The world-frame rotation vector ``θ k`` [rad] with ``R(θ k) R(q_from) = R(q_to)`` (unit w-first quaternions)."""
    w, x, y, z = q_from
    e = quat_multiply_floats(q_to, (w, -x, -y, -z))
    if e[0] < 0:
        e = tuple(-c for c in e)
    s = math.sqrt(e[1] * e[1] + e[2] * e[2] + e[3] * e[3])
    if s < 1e-12:
        return 2.0 * e[1], 2.0 * e[2], 2.0 * e[3]
    k = 2.0 * math.atan2(s, e[0]) / s
    return k * e[1], k * e[2], k * e[3]


class PersonArm:
    """Applies the arm's wrench to a :class:`~vkc_gym.scene.TableCarryScene`'s table every control tick.

    :meth:`reset` after the scene is placed (the person's weld must be off), then :meth:`apply` once per tick with
    the path sample index. After :meth:`apply`: :attr:`stretch` (``p_des − p_h``, world, [m]), :attr:`force`
    (the dynamic force ``K s + C ṡ`` the person feels, world [N]), :attr:`rotation_error` [rad].
    """

    def __init__(self, scene, impedance: ArmImpedance | None = None):
        self.scene = scene
        self.impedance = impedance if impedance is not None else ArmImpedance()
        m = scene.model
        self._table = int(scene.table_body)
        self._site = int(scene.person_site)
        self._vel = np.zeros(6)
        # the table frame's x positions of the robot's handles (mean) and the person's bar, for the weight share
        x_robot = float(np.mean([m.site_pos[h][0] for h in scene.handle_sites]))
        x_person = float(m.site_pos[self._site][0])
        self._x_robot, self._x_person = x_robot, x_person
        self.stretch = (0.0, 0.0, 0.0)
        self.force = (0.0, 0.0, 0.0)
        self.rotation_error = (0.0, 0.0, 0.0)
        self.support_n = 0.0
        #: the intended pose ``((x, y, z), yaw)`` of the latest :meth:`apply` (None before it)
        self.intended = None

    def support_share(self) -> float:
        """Fraction of the table's weight the person carries: the table's centre of mass between the robot's
        handles and the person's bar (static balance about the robot's grasp line)."""
        x_com = float(self.scene.model.body_ipos[self._table][0])
        return (x_com - self._x_robot) / (self._x_person - self._x_robot)

    def reset(self, path, impedance: ArmImpedance | None = None) -> None:
        """Anchor the intended pose: the path's first sample is the handle's position now, at its height now; the
        table's orientation now is the intended one at the path's first yaw."""
        if impedance is not None:
            self.impedance = impedance
        sc = self.scene
        m, d = sc.model, sc.data
        mujoco.mj_kinematics(m, d)
        self.path = path
        self._z0 = float(d.site_xpos[self._site][2])
        self._q_table0 = tuple(d.xquat[self._table].tolist())
        self._yaw0 = float(path.yaw[0])
        self.support_n = self.support_share() * float(m.body_mass[self._table]) * GRAVITY
        self.stretch = (0.0, 0.0, 0.0)
        self.force = (0.0, 0.0, 0.0)
        self.rotation_error = (0.0, 0.0, 0.0)
        self.intended = None
        self._write((0.0, 0.0, self.support_n), (0.0, 0.0, 0.0))  # the static hold, until the first apply()

    def intended_pose(self, k: int) -> tuple[tuple[float, float, float], float]:
        """The hands' intended position [m] and yaw [rad] at path sample ``k``."""
        x, y, yaw = self.path.state(k)[:3]
        return (x, y, self._z0), yaw

    def _bind(self, d) -> None:
        """Row views into ``d``'s buffers (the site's position, the table's quaternion, centre of mass and applied
        wrench), fetched once per MjData: each attribute access of MjData costs."""
        self._data = d
        self._views = (d.site_xpos[self._site], d.xquat[self._table], d.xipos[self._table], d.xfrc_applied[self._table])

    def __getstate__(self) -> dict:
        """Copy and pickle without the views into MjData's buffers (fetched again on first use)."""
        state = self.__dict__.copy()
        state["_data"] = None
        state.pop("_views", None)
        return state

    def apply(self, k: int) -> None:
        """Set the table's applied wrench for the coming tick from path sample ``k`` and the current state; the
        intended pose at ``k`` is then :attr:`intended` (:meth:`intended_pose`'s value)."""
        sc = self.scene
        m, d = sc.model, sc.data
        if d is not self.__dict__.get("_data"):
            self._bind(d)
        site_pos, table_quat, _, _ = self._views
        x, y, yaw, vx, vy, wz = self.path.state(k)
        self.intended = ((x, y, self._z0), yaw)
        px, py, pz = site_pos.tolist()
        mujoco.mj_objectVelocity(m, d, _OBJ_SITE, self._site, self._vel, 0)
        w0, w1, w2, v0, v1, v2 = self._vel.tolist()  # world-aligned: angular, then linear at the site
        stretch = (x - px, y - py, self._z0 - pz)
        rel_v = (vx - v0, vy - v1, -v2)
        half = 0.5 * (yaw - self._yaw0)
        q_des = quat_multiply_floats((math.cos(half), 0.0, 0.0, math.sin(half)), self._q_table0)
        e = rotation_vector_between(table_quat.tolist(), q_des)
        imp = self.impedance
        if imp is not self.__dict__.get("_gains_of"):  # K, C, K_r, C_r of the impedance in use
            K, C = imp.stiffness_n_per_m, imp.damping_ns_per_m
            self._gains = (K, C, imp.rotational_stiffness, imp.rotational_damping)
            self._gains_of = imp
        f, t = _arm_wrench(self._gains, stretch, rel_v, e, (-w0, -w1, wz - w2))
        self.stretch, self.force, self.rotation_error = stretch, f, e
        self._write((f[0], f[1], f[2] + self.support_n), t, (px, py, pz))

    def _write(self, f, t, site_pos=None) -> None:
        """``xfrc_applied`` of the table: the force ``f`` acting at the handle (``site_pos``: its position, 3 floats;
        None: read), plus the torque ``t`` (world)."""
        d = self.scene.data
        if d is not self.__dict__.get("_data"):
            self._bind(d)
        pos, _, com, xfrc = self._views
        fx, fy, fz = f
        px, py, pz = pos.tolist() if site_pos is None else site_pos
        cx, cy, cz = com.tolist()
        rx, ry, rz = px - cx, py - cy, pz - cz  # the force acts at the handle; xfrc_applied is at the centre of mass
        xfrc[:] = (
            fx,
            fy,
            fz,
            t[0] + ry * fz - rz * fy,
            t[1] + rz * fx - rx * fz,
            t[2] + rx * fy - ry * fx,
        )


_OBJ_SITE = mujoco.mjtObj.mjOBJ_SITE
