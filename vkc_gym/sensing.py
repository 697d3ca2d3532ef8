"""The wrench at the virtual end-effector ``v`` from the two wrist force/torque sensors, with the static load tared.

MuJoCo's ``force``/``torque`` sensors at ``l/r_wrist_ft_site`` (the palm origin, palm frame ``s_i``) report the
wrench the wrist exerts on the gripper subtree. The wrench the environment (the table) applies to the robot
through gripper ``i`` is its opposite, ``−[f_i; τ_i]`` (up to the gripper's own inertia and weight, which the
tare removes). Both are moved to ``v`` and summed, in world-aligned axes:

    f_w = −Σ R_wsi f_i,        τ_w = −Σ (R_wsi τ_i + (p_wsi − p_wv) × R_wsi f_i)

(the paper's ``h^v`` before it is rotated into ``v``'s frame).

**Static load removal (tare).** With the table held and the person still, the sensors carry the robot's share of
the table's weight and the grippers' own weight: a vertical force and a moment about a horizontal axis, both fixed
in a *gravity-aligned* frame ``g`` at ``v`` (``z_g`` = world up, ``x_g`` = ``v``'s x axis projected on the floor,
i.e. ``v``'s yaw). :meth:`WristWrenchSensing.tare` averages the load in ``g`` over a settling window at reset;
:meth:`WristWrenchSensing.measure` subtracts it in ``g`` and returns

    h^v = blkdiag(R_wvᵀ R_wg, R_wvᵀ R_wg) (h^g − h^g_0),

so the tared load follows the robot as it turns (it is invariant to yaw, as gravity is) and is exact while the
table stays level relative to ``v``.

**Sensor errors.** :attr:`WristWrenchSensing.reading_error` (``None`` or 12 floats: left force, left torque, right
force, right torque, each in its sensor frame [N, N·m]) is added to the simulated readings by :meth:`measure` and
:meth:`wrench_v` (the noise and bias drift of :class:`vkc_gym.interaction.FTSensorNoise`); the tare and
:meth:`measure_reference` read the noise-free sensors.
"""

from __future__ import annotations

import math

import numpy as np

from controller.errors import InputError
from controller.rotations import cross, half_way_quat, matrix_rows_from_quat, quat_from_elements, rotation_z


def virtual_end_effector(p_w1, R_w1, p_w2, R_w2) -> tuple[np.ndarray, np.ndarray]:
    """World pose ``(p_wv, R_wv)`` of ``v`` from the world poses of the tool frames: the midpoint and the half-way
    rotation ``R_w1 · R(k, θ/2)``, ``(k, θ)`` the axis-angle of ``R_w1ᵀ R_w2`` (method.md, "Virtual end-effector";
    the controller's :func:`controller.vkc.virtual_end_effector` in Python floats, tested equal)."""
    p, R = _v_pose_floats(
        np.asarray(p_w1).tolist(), np.ravel(R_w1).tolist(), np.asarray(p_w2).tolist(), np.ravel(R_w2).tolist()
    )
    return np.array(p), np.array(R)


def _v_pose_floats(p1, r1, p2, r2):
    """:func:`virtual_end_effector` on Python floats (positions as 3 floats, rotations as 9 row-major floats), with
    the scalar functions of :mod:`controller.rotations`: the midpoint and ``Q_v = Q_1 ⊗ √Q_12``."""
    _, Q_v = half_way_quat(quat_from_elements(*r1), quat_from_elements(*r2))
    pv = (0.5 * (p1[0] + p2[0]), 0.5 * (p1[1] + p2[1]), 0.5 * (p1[2] + p2[2]))
    return pv, matrix_rows_from_quat(Q_v)


def yaw_frame(R_wv: np.ndarray) -> np.ndarray:
    """Gravity-aligned frame ``R_wg``: z up, x along the floor projection of ``v``'s x axis."""
    return rotation_z(math.atan2(R_wv[1, 0], R_wv[0, 0]))


def wrench_at_point(forces_s, torques_s, R_ws, p_ws, p_wv) -> np.ndarray:
    """The wrench applied *to the robot* at the point ``p_wv``, world-aligned ``[f_w; τ_w]`` (6,), from the wrist
    sensors' readings ``forces_s[i]``, ``torques_s[i]`` (sensor frames ``R_ws[i]``, origins ``p_ws[i]``)."""
    h = np.zeros(6)
    for f, tau, R, p in zip(forces_s, torques_s, R_ws, p_ws):
        fi = R @ f
        h[:3] -= fi
        h[3:] -= R @ tau + cross(p - p_wv, fi)
    return h


class WristWrenchSensing:
    """Reads a :class:`~vkc_gym.scene.TableCarryScene`'s wrist sensors and gives the tared wrench at ``v``.

    Call :meth:`tare_sample` every tick of the settling window and :meth:`tare` at its end; then :meth:`measure`.
    """

    def __init__(self, scene):
        self.scene = scene
        self._tare_sum = np.zeros(6)
        self._tare_n = 0
        self.h_g0 = np.zeros(6)
        self._tool_sites = tuple(int(i) for i in scene.tool_sites)
        self._ft_sites = tuple(int(i) for i in scene.ft_sites)
        self._ft_adr = tuple(int(a) for pair in scene.ft_adr for a in pair)
        self._data = None
        #: added to the readings by :meth:`measure` / :meth:`wrench_v` (module docstring); None: exact sensors
        self.reading_error: list[float] | None = None

    def __getstate__(self) -> dict:
        """Copy and pickle without the views into MjData's buffers (a copy's would be arrays of their own, no
        longer the copied MjData's): they are fetched again on first use."""
        state = self.__dict__.copy()
        state["_data"] = None
        state.pop("_views", None)
        return state

    def v_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """World pose ``(p_wv, R_wv)`` of ``v`` from the simulated tool frames."""
        d = self.scene.data
        a, b = self.scene.tool_sites
        return virtual_end_effector(
            d.site_xpos[a], d.site_xmat[a].reshape(3, 3), d.site_xpos[b], d.site_xmat[b].reshape(3, 3)
        )

    def raw_world(self, p_wv: np.ndarray) -> np.ndarray:
        """Untared wrench on the robot at ``p_wv``, world-aligned (6,): :func:`wrench_at_point`, unrolled for speed."""
        d = self.scene.data
        s = d.sensordata
        (fa, ta), (fb, tb) = self.scene.ft_adr
        sa, sb = self.scene.ft_sites
        Ra = d.site_xmat[sa].reshape(3, 3)
        Rb = d.site_xmat[sb].reshape(3, 3)
        f_a = Ra @ s[fa : fa + 3]
        f_b = Rb @ s[fb : fb + 3]
        tau = Ra @ s[ta : ta + 3] + Rb @ s[tb : tb + 3]
        tau += cross(d.site_xpos[sa] - p_wv, f_a) + cross(d.site_xpos[sb] - p_wv, f_b)
        h = np.empty(6)
        h[:3] = f_a + f_b
        h[3:] = tau
        return -h

    @staticmethod
    def _to_frame(R: np.ndarray, h: np.ndarray) -> np.ndarray:
        """Re-express a wrench (same point) in a frame with rotation ``R`` (world → frame: ``Rᵀ``)."""
        return np.concatenate([R.T @ h[:3], R.T @ h[3:]])

    def reset_tare(self) -> None:
        self.h_g0 = np.zeros(6)
        self._tare_sum[:] = 0.0
        self._tare_n = 0

    def tare_sample(self) -> None:
        """Accumulate the current load, in the gravity-aligned frame at ``v``, for :meth:`tare`."""
        p_wv, R_wv = self.v_pose()
        self._tare_sum += self._to_frame(yaw_frame(R_wv), self.raw_world(p_wv))
        self._tare_n += 1

    def tare(self) -> np.ndarray:
        """Fix the static load ``h^g_0`` as the mean of the samples (returns it, [N, N·m] in ``g``)."""
        if self._tare_n == 0:
            raise InputError("tare() needs at least one tare_sample()")
        self.h_g0 = self._tare_sum / self._tare_n
        return self.h_g0.copy()

    def measure(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(h^v, p_wv, R_wv)``: the tared wrench at ``v`` in ``v``'s frame [N, N·m] (6,), and ``v``'s pose.

        The same formulas as :meth:`measure_reference` (:meth:`v_pose`, :meth:`raw_world`, the tare in ``g``) in
        Python floats (:meth:`wrench_v`), since numpy's per-call overhead would dominate these 3-vectors (tested
        equal)."""
        h, pv, Rv = self._measure_floats()
        return np.array(h), np.array(pv), np.array(Rv)

    def wrench_v(self) -> list[float]:
        """The tared wrench ``h^v`` of :meth:`measure` as 6 Python floats (with :attr:`reading_error`, if set): the
        per-tick path."""
        return self._measure_floats()[0]

    def wrench_v_pair(self, reading_error, force_only: bool = False) -> tuple[list[float], list[float]]:
        """``(h^v exact, h^v with reading_error)``: :meth:`wrench_v` without and with ``reading_error`` (12 floats,
        as :attr:`reading_error`) added to the readings, from one evaluation of the frames (the same arithmetic as
        two :meth:`wrench_v` calls, bitwise): the per-tick path of a noisy sensor, which needs both. With
        ``force_only`` the exact one is its force alone (3 floats: the same as the first three of 6)."""
        frames = self._frames()
        sd = self._views[2].tolist()
        exact = self._wrench_from(sd, frames, torque=not force_only)
        for a, e in zip(self._error_adr, reading_error):
            sd[a] += e
        return exact, self._wrench_from(sd, frames)

    def _measure_floats(self):
        """:meth:`measure` in Python floats, straight-line: ``(h^v (6 floats), p_wv (3), R_wv (3 rows))``."""
        frames = self._frames()
        sd = self._views[2].tolist()
        err = self.reading_error
        if err is not None:
            for a, e in zip(self._error_adr, err):
                sd[a] += e
        return self._wrench_from(sd, frames), frames[0], frames[1]

    def _frames(self):
        """What the wrench at ``v`` needs of the current state besides the readings: ``(p_wv, R_wv (3 rows),
        per sensor (its rotation's 9 row-major floats, p_si − p_wv), cos and sin of v's yaw)``."""
        d = self.scene.data
        if d is not self._data:  # the views into MjData's buffers, fetched once (each attribute access costs)
            self._data = d
            self._views = (d.site_xpos, d.site_xmat, d.sensordata)
            fa, ta, fb, tb = self._ft_adr
            self._error_adr = (fa, fa + 1, fa + 2, ta, ta + 1, ta + 2, fb, fb + 1, fb + 2, tb, tb + 1, tb + 2)
        xpos, xmat, _ = self._views
        (ia, ib), (sa, sb) = self._tool_sites, self._ft_sites
        # v: the tools' midpoint and half-way rotation (from the site matrices, as virtual_end_effector: the palms'
        # xquat would save two conversions but differ in the last bit, which OSQP's stopping test can amplify)
        pv, Rv = _v_pose_floats(xpos[ia].tolist(), xmat[ia].tolist(), xpos[ib].tolist(), xmat[ib].tolist())
        pvx, pvy, pvz = pv
        sensors = []
        for site in (sa, sb):
            px, py, pz = xpos[site].tolist()
            sensors.append((xmat[site].tolist(), px - pvx, py - pvy, pz - pvz))
        v00, v10 = Rv[0][0], Rv[1][0]
        n = math.hypot(v00, v10)
        return pv, Rv, sensors, v00 / n, v10 / n

    def _wrench_from(self, sd, frames, torque: bool = True) -> list[float]:
        """The tared ``h^v`` (6 floats) from the sensor data ``sd`` (a list) and :meth:`_frames`; without ``torque``
        its force alone (3 floats, the same as with it: the force does not depend on the torques)."""
        _, Rv, sensors, c, s = frames
        fa, ta, fb, tb = self._ft_adr
        # wrench on the robot at v, world axes: f = −Σ R_si f_i, τ = −Σ (R_si τ_i + (p_si − p_v) × R_si f_i)
        Fx = Fy = Fz = Tx = Ty = Tz = 0.0
        for (rot, rx, ry, rz), f0, t0 in zip(sensors, (fa, fb), (ta, tb)):
            r00, r01, r02, r10, r11, r12, r20, r21, r22 = rot
            f1, f2, f3 = sd[f0 : f0 + 3]
            wx = r00 * f1 + r01 * f2 + r02 * f3
            wy = r10 * f1 + r11 * f2 + r12 * f3
            wz = r20 * f1 + r21 * f2 + r22 * f3
            Fx -= wx
            Fy -= wy
            Fz -= wz
            if torque:
                t1, t2, t3 = sd[t0 : t0 + 3]
                Tx -= r00 * t1 + r01 * t2 + r02 * t3 + (ry * wz - rz * wy)
                Ty -= r10 * t1 + r11 * t2 + r12 * t3 + (rz * wx - rx * wz)
                Tz -= r20 * t1 + r21 * t2 + r22 * t3 + (rx * wy - ry * wx)
        # g: yaw frame of v's x axis; h^g = blkdiag(R_wgᵀ) h_w − h^g_0; h^v = blkdiag(R_vg) h^g, R_vg = R_wvᵀ R_wg
        (v00, v01, v02), (v10, v11, v12), (v20, v21, v22) = Rv
        g0, g1, g2, g3, g4, g5 = self.h_g0.tolist()
        out = []
        parts = ((Fx, Fy, Fz, g0, g1, g2), (Tx, Ty, Tz, g3, g4, g5)) if torque else ((Fx, Fy, Fz, g0, g1, g2),)
        for X, Y, Z, o0, o1, o2 in parts:
            gx = c * X + s * Y - o0
            gy = -s * X + c * Y - o1
            gz = Z - o2
            wx, wy = c * gx - s * gy, s * gx + c * gy  # back to world axes (R_wg h^g), then into v: R_wvᵀ
            out += (v00 * wx + v10 * wy + v20 * gz, v01 * wx + v11 * wy + v21 * gz, v02 * wx + v12 * wy + v22 * gz)
        return out

    def measure_reference(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`measure` with numpy, from :meth:`v_pose` and :meth:`raw_world` (the readable reference)."""
        p_wv, R_wv = self.v_pose()
        h_w = self.raw_world(p_wv)
        # R_wg is a yaw rotation: h^g = blkdiag(R_wgᵀ) h_w, then h^v = blkdiag(R_wvᵀ R_wg) (h^g − h^g_0)
        x = R_wv[:, 0]
        n = math.hypot(x[0], x[1])
        c, s = x[0] / n, x[1] / n
        R_wg = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        h_g = (h_w.reshape(2, 3) @ R_wg).ravel() - self.h_g0
        R_gv = R_wg.T @ R_wv
        return (h_g.reshape(2, 3) @ R_gv).ravel(), p_wv, R_wv
