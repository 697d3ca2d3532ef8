// The QP rows of one compiled tick (controller/rows.py, controller/limits.py and the base helpers of
// controller/controller_base.py), each mirroring its Python function operation by operation: the task rows of
// QP 1 (6)-(7)/(18)/(19), the master-slave task rows, the relative-pose rows (9)-(10), the reference clip, the
// joint velocity bounds, a differential base's columns in base axes.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstring>

#include "kinematics.hpp"
#include "rotations.hpp"

namespace vkc {

// (b, clipped): the six right-hand sides [linear; angular] of task or relative-pose rows, each half scaled down
// (direction kept) to the norm limit (rows.clip_twist)
inline bool clip_twist(double b[6], const double limit[2]) {
    const double n_lin = std::sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2]);
    const double n_ang = std::sqrt(b[3] * b[3] + b[4] * b[4] + b[5] * b[5]);
    if (n_lin <= limit[0] && n_ang <= limit[1]) return false;
    const double sl = n_lin > limit[0] ? limit[0] / n_lin : 1.0;
    const double ra = n_ang > limit[1] ? limit[1] / n_ang : 1.0;
    for (int i = 0; i < 3; i++) b[i] = b[i] * sl, b[3 + i] = b[3 + i] * ra;
    return true;
}

// The gains and limits the rows read (VKCCore.set_config)
struct RowGains {
    double kt = 0, ko = 0, krt = 0, kro = 0;  // gain_translation, _orientation, _relative_translation, _orientation
    bool feedforward = false;
    double damping[6] = {};                   // admittance_damping
    double twist_limit[2] = {};               // reference_twist_limit
};

// C = the base-VKC Jacobian of the extended chain over [q̇_b, χ̇] (controller.tick.Tick.C_rows)
inline void C_rows(const TickState& t, double A[6][9]) {
    const M3& W = t.R_wt;
    M3 RJ = matmul3(W, t.J_ang);
    const double rows[6][9] = {{1.0, 0.0, t.y - t.p_wv[1], W[0][0], W[0][1], W[0][2], 0.0, 0.0, 0.0},
                               {0.0, 1.0, t.p_wv[0] - t.x, W[1][0], W[1][1], W[1][2], 0.0, 0.0, 0.0},
                               {0.0, 0.0, 0.0, W[2][0], W[2][1], W[2][2], 0.0, 0.0, 0.0},
                               {0.0, 0.0, 0.0, 0.0, 0.0, 0.0, RJ[0][0], RJ[0][1], RJ[0][2]},
                               {0.0, 0.0, 0.0, 0.0, 0.0, 0.0, RJ[1][0], RJ[1][1], RJ[1][2]},
                               {0.0, 0.0, 1.0, 0.0, 0.0, 0.0, RJ[2][0], RJ[2][1], RJ[2][2]}};
    std::memcpy(A, rows, sizeof(rows));
}

// The task of a tick: kind 0 a PoseTask (task = p_wv 3, R_tv 9 row-major, v_wv 3, ω_tv 3), 1 a VelocityTask (V_bv 6),
// 2 an AdmittanceTask (h_v 6)

// QP 1's task rows over [q̇_b, χ̇] (rows.vkc_task_rows) and the errors (Δt_wv, Δε_tv) into errs[0:6]
inline void vkc_task_rows(int kind, const double* task, const TickState& t, const RowGains& c, const M3& R_bt,
                          double A[6][9], double b[6], double* errs) {
    for (int k = 0; k < 6; k++) errs[k] = 0.0;
    if (kind == 0) {
        C_rows(t, A);
        M3 R_des;
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++) R_des[i][j] = task[3 + 3 * i + j];
        Q4 Q_des = quat_fast(R_des);
        V3 err_o;
        M3 M;
        qerror_rows(t.Q_tv, Q_des, err_o, M, Q_des);
        M3 MJ = matmul3(M, t.J_ang);
        for (int r = 0; r < 3; r++) {
            for (int j = 0; j < 6; j++) A[3 + r][j] = 0.0;
            for (int j = 0; j < 3; j++) A[3 + r][6 + j] = MJ[r][j];
        }
        V3 err_t = {t.p_wv[0] - task[0], t.p_wv[1] - task[1], t.p_wv[2] - task[2]};
        for (int i = 0; i < 3; i++) b[i] = -c.kt * err_t[i];
        for (int i = 0; i < 3; i++) b[3 + i] = -c.ko * err_o[i];
        if (c.feedforward) {
            V3 w = {task[15], task[16], task[17]};
            V3 nn = qerror_feedforward_times(t.Q_tv, Q_des, w);
            for (int i = 0; i < 3; i++) b[i] = b[i] + task[12 + i];
            for (int i = 0; i < 3; i++) b[3 + i] = b[3 + i] - nn[i];
        }
        for (int i = 0; i < 3; i++) errs[i] = err_t[i], errs[3 + i] = err_o[i];
    } else if (kind == 1) {
        double x = t.x, y = t.y, cc = t.cy, s = t.sy;
        double c02 = y - t.p_wv[1], c12 = t.p_wv[0] - x;
        M3 RJ = matmul3(R_bt, t.J_ang);
        const double rows[6][9] = {
            {cc, s, cc * c02 + s * c12, R_bt[0][0], R_bt[0][1], R_bt[0][2], 0.0, 0.0, 0.0},
            {-s, cc, cc * c12 - s * c02, R_bt[1][0], R_bt[1][1], R_bt[1][2], 0.0, 0.0, 0.0},
            {0.0, 0.0, 0.0, R_bt[2][0], R_bt[2][1], R_bt[2][2], 0.0, 0.0, 0.0},
            {0.0, 0.0, 0.0, 0.0, 0.0, 0.0, RJ[0][0], RJ[0][1], RJ[0][2]},
            {0.0, 0.0, 0.0, 0.0, 0.0, 0.0, RJ[1][0], RJ[1][1], RJ[1][2]},
            {0.0, 0.0, 1.0, 0.0, 0.0, 0.0, RJ[2][0], RJ[2][1], RJ[2][2]}};
        std::memcpy(A, rows, sizeof(rows));
        for (int i = 0; i < 6; i++) b[i] = task[i];
    } else {  // (19): V_bv^v = D⁻¹ h^v, in the world
        double V[6];
        for (int i = 0; i < 6; i++) V[i] = task[i] / c.damping[i];
        M3 R_wv = matmul3(t.R_wt, t.Rv);
        V3 v1 = matvec3(R_wv, {V[0], V[1], V[2]}), v2 = matvec3(R_wv, {V[3], V[4], V[5]});
        for (int i = 0; i < 3; i++) b[i] = v1[i], b[3 + i] = v2[i];
        C_rows(t, A);
    }
}

// The master-slave task rows over [q̇_b, q̇_master] (rows.task_rows) from v's world Jacobian J_v (6 × (3 + n)) and
// the master tool's torso-relative Jacobian J_te (v turns with it relative to the torso); errors into errs[0:6]
inline void task_rows(int kind, const double* task, const TickState& t, const RowGains& c, const ArmJ& J_te,
                      const double Jv[6][3 + NA_MAX], int cols, double A[6][3 + NA_MAX], double b[6], double* errs) {
    for (int k = 0; k < 6; k++) errs[k] = 0.0;
    const M3& W = t.R_wt;
    if (kind == 0) {
        M3 R_des;
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++) R_des[i][j] = task[3 + 3 * i + j];
        Q4 Q_des = quat_fast(R_des);
        V3 err_o;
        M3 M;
        qerror_rows(t.Q_tv, Q_des, err_o, M, Q_des);
        for (int j = 0; j < cols; j++) {
            for (int i = 0; i < 3; i++) A[i][j] = Jv[i][j];
            for (int i = 0; i < 3; i++)  // M J_ω, J_ω = [0 | J_te angular rows]
                A[3 + i][j] = j < 3 ? 0.0 : M[i][0] * J_te(3, j - 3) + M[i][1] * J_te(4, j - 3) + M[i][2] * J_te(5, j - 3);
        }
        V3 err_t = {t.p_wv[0] - task[0], t.p_wv[1] - task[1], t.p_wv[2] - task[2]};
        for (int i = 0; i < 3; i++) b[i] = -c.kt * err_t[i], b[3 + i] = -c.ko * err_o[i];
        if (c.feedforward) {
            V3 nn = qerror_feedforward_times(t.Q_tv, Q_des, {task[15], task[16], task[17]});
            for (int i = 0; i < 3; i++) b[i] += task[12 + i], b[3 + i] -= nn[i];
        }
        for (int i = 0; i < 3; i++) errs[i] = err_t[i], errs[3 + i] = err_o[i];
    } else if (kind == 1) {  // blockdiag(R_bw) J_v
        const double cy = t.cy, sy = t.sy;
        const double R_bw[3][3] = {{cy, sy, 0.0}, {-sy, cy, 0.0}, {0.0, 0.0, 1.0}};
        for (int j = 0; j < cols; j++)
            for (int blk = 0; blk < 2; blk++)
                for (int i = 0; i < 3; i++)
                    A[3 * blk + i][j] = R_bw[i][0] * Jv[3 * blk][j] + R_bw[i][1] * Jv[3 * blk + 1][j] +
                                        R_bw[i][2] * Jv[3 * blk + 2][j];
        for (int i = 0; i < 6; i++) b[i] = task[i];
    } else {
        double V[6];
        for (int i = 0; i < 6; i++) V[i] = task[i] / c.damping[i];
        M3 R_wv;
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++) R_wv[i][j] = W[i][0] * t.Rv[0][j] + W[i][1] * t.Rv[1][j] + W[i][2] * t.Rv[2][j];
        V3 v1 = matvec3(R_wv, {V[0], V[1], V[2]}), v2 = matvec3(R_wv, {V[3], V[4], V[5]});
        for (int i = 0; i < 3; i++) b[i] = v1[i], b[3 + i] = v2[i];
        for (int i = 0; i < 6; i++)
            for (int j = 0; j < cols; j++) A[i][j] = Jv[i][j];
    }
}

// The relative-pose rows (9)-(10) (rows.relative_rows): A = G · blockdiag(J_te1, J_te2) (6 × 2n), b, and the errors
// (Δp_12, Δε_12) into errs[0:6], for the held relative pose (p_des, Q_des)
inline void relative_rows(const TickState& t, int n, const double p_des[3], const Q4& Q_des, double krt, double kro,
                          double A[6][NARMS_MAX], double b[6], double* errs) {
    V3 err_o;
    M3 M;
    Q4 Qd;
    qerror_rows(t.Q12, Q_des, err_o, M, Qd);
    M3 rt;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) rt[i][j] = t.R1[j][i];
    const double x = t.p12[0], y = t.p12[1], z = t.p12[2];
    M3 S = {{{0.0, -z, y}, {z, 0.0, -x}, {-y, x, 0.0}}};
    M3 SR = matmul3(S, rt), MR = matmul3(M, rt);
    double G[6][12];
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) {
            G[i][j] = -rt[i][j];
            G[i][3 + j] = SR[i][j];
            G[i][6 + j] = rt[i][j];
            G[i][9 + j] = 0.0;
            G[3 + i][j] = 0.0;
            G[3 + i][3 + j] = -MR[i][j];
            G[3 + i][6 + j] = 0.0;
            G[3 + i][9 + j] = MR[i][j];
        }
    }
    for (int i = 0; i < 6; i++)
        for (int j = 0; j < 2 * n; j++) {
            double s = 0.0;
            for (int k = 0; k < 12; k++) s += G[i][k] * t.Jbd(k, j);
            A[i][j] = s;
        }
    V3 err_p = {x - p_des[0], y - p_des[1], z - p_des[2]};
    for (int i = 0; i < 3; i++) b[i] = -krt * err_p[i], b[3 + i] = -kro * err_o[i];
    for (int i = 0; i < 3; i++) errs[i] = err_p[i], errs[3 + i] = err_o[i];
}

// controller.limits.JointVelocityBounds: the 2n arm joints' bounds at qa (upper/lower: the position limits with the
// margin, v_max the scaled velocity limits, gain position_limit_gain [1/s])
inline void joint_bounds(const double* qa, double dt, int count, const double* upper, const double* lower,
                         const double* v_max, double gain, double* lo, double* hi) {
    const double inv_dt = 1.0 / dt;
    const double slow = std::min(gain, inv_dt), fast = std::max(gain, inv_dt);
    for (int i = 0; i < count; i++) {
        double ru = upper[i] - qa[i], rd = lower[i] - qa[i];
        double xu = ru * (ru >= 0.0 ? slow : fast);
        double xd = rd * (-rd >= 0.0 ? slow : fast);
        double v = v_max[i];
        hi[i] = std::min(std::max(xu, -v), v);
        lo[i] = std::min(std::max(xd, -v), v);
        lo[i] = std::min(lo[i], hi[i]);
    }
}

// Differential base, ControllerBase._base_columns_to_base_axes: A[:, :2] ← A[:, :2] R_z(ψ) (rows over u_b)
template <int N>
inline void base_columns_to_base_axes(const TickState& t, double (&A)[6][N]) {
    const double c = t.cy, s = t.sy;
    for (int i = 0; i < 6; i++) {
        const double a0 = A[i][0];
        A[i][0] = c * a0 + s * A[i][1];
        A[i][1] = c * A[i][1] - s * a0;
    }
}

}  // namespace vkc
