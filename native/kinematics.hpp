// The kinematics of one compiled tick (controller/tick.py TickKinematics.compute, controller/vkc.py): one Pinocchio
// pass over the arm model (forward kinematics and joint Jacobians, the base joints locked), the tool frames in the
// torso, the virtual end-effector v and its re-anchored VKC χ with the Z-Y-X wrist's angular Jacobian, the base and
// world poses, and each arm's factorisation behind the measures (manipulability.hpp). Arms of n = 6 or 7 joints,
// n taken from the model.
#pragma once

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Core>

#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/multibody/data.hpp>
#include <pinocchio/multibody/model.hpp>

#include "manipulability.hpp"
#include "profile.hpp"
#include "rotations.hpp"

namespace vkc {

using ArmsJ = Eigen::Matrix<double, 12, Eigen::Dynamic, 0, 12, NARMS_MAX>;  // blockdiag(J_te1, J_te2)

// The arm model as controller.native._make_core describes it: joint k (Pinocchio order, 1-based in the model) has
// a parent joint, a type code (native._JOINT_TYPES), an axis (3) and a placement (R row-major 9, p 3); the two tool
// frames a parent joint and a placement; arm_q/arm_v map the controller's arm joints to the model's q/v indices;
// T_bt the torso in the base (R row-major, p); the arms' position limits and the 3 + 2n velocity limits.
struct ArmModelSpec {
    std::vector<int> parents, types;
    std::vector<double> axes, placements;
    std::vector<int> frame_parents;
    std::vector<double> frame_placements;
    std::vector<int> arm_q, arm_v;
    std::vector<double> T_bt, q_lower, q_upper, v_max;
};

// What one tick computes from q (controller.tick.Tick)
struct TickState {
    ArmsJ Jbd;            // blockdiag(J_te1, J_te2), rows [v_1; ω_1; v_2; ω_2], columns [arm 1 | arm 2]
    ArmJ J1, J2;          // each arm's torso-relative Jacobian (its own columns)
    ArmJ G1, G2;          // |γ_i| (J_iJ_iᵀ)⁻¹J_i = U diag(p) Vᵀ per arm (finite when singular)
    double gamma1 = 0, gamma2 = 0;  // |γ_i| of (12): Π σ
    double det1 = 0, det2 = 0;      // det J_iJ_iᵀ = |γ_i|²
    M3 R1, R2, Rv, R_wt;
    V3 t1, t2, tv, p12, p_wt, p_wv;
    Q4 Q1, Q12, Q_tv;
    double chi[6];
    M3 J_ang;             // the VKC wrist's angular Jacobian (J_tv's angular rows over the revolute χ)
    double det_tv2 = 0;   // det(J_tv)² = cos² b
    double x = 0, y = 0, cy = 1, sy = 0;  // base x, y and its yaw's cos, sin
};

class Kinematics {
  public:
    int n = 0;   // joints per arm (from the model)
    int nq = 0;  // 3 + 2n
    M3 R_bt;
    V3 p_bt;
    std::vector<double> q_lo, q_hi, v_max;  // 2n arm position limits, 3 + 2n velocity limits

    explicit Kinematics(const ArmModelSpec& s) {
        const size_t nj = s.parents.size();
        if (s.types.size() != nj || s.axes.size() != 3 * nj || s.placements.size() != 12 * nj)
            throw std::invalid_argument("joint arrays of inconsistent sizes");
        for (size_t k = 0; k < nj; k++) {
            const double* P = &s.placements[12 * k];
            pinocchio::SE3 M(rotation(P), Eigen::Vector3d(P[9], P[10], P[11]));
            Eigen::Vector3d axis(s.axes[3 * k], s.axes[3 * k + 1], s.axes[3 * k + 2]);
            const std::string name = "joint_" + std::to_string(k + 1);
            const auto parent = static_cast<pinocchio::JointIndex>(s.parents[k]);
            switch (s.types[k]) {
                case 0: model_.addJoint(parent, pinocchio::JointModelRX(), M, name); break;
                case 1: model_.addJoint(parent, pinocchio::JointModelRY(), M, name); break;
                case 2: model_.addJoint(parent, pinocchio::JointModelRZ(), M, name); break;
                case 3: model_.addJoint(parent, pinocchio::JointModelRevoluteUnaligned(axis), M, name); break;
                case 4: model_.addJoint(parent, pinocchio::JointModelPX(), M, name); break;
                case 5: model_.addJoint(parent, pinocchio::JointModelPY(), M, name); break;
                case 6: model_.addJoint(parent, pinocchio::JointModelPZ(), M, name); break;
                case 7: model_.addJoint(parent, pinocchio::JointModelPrismaticUnaligned(axis), M, name); break;
                default: throw std::invalid_argument("unsupported joint type code");
            }
        }
        if (model_.nq != model_.nv || model_.nq % 2 != 0 || model_.nq / 2 < 6 || model_.nq / 2 > NA_MAX)
            throw std::invalid_argument("the compiled core supports two arms of 6 or 7 one-dof joints, got " +
                                        std::to_string(model_.nq) + " joints");
        n = model_.nq / 2;
        nq = 3 + 2 * n;
        if (s.frame_parents.size() != 2 || s.frame_placements.size() != 24)
            throw std::invalid_argument("two tool frames expected");
        for (int f = 0; f < 2; f++) {
            const double* P = &s.frame_placements[12 * f];
            pinocchio::SE3 M(rotation(P), Eigen::Vector3d(P[9], P[10], P[11]));
            const auto parent = static_cast<pinocchio::JointIndex>(s.frame_parents[f]);
            fid_[f] = model_.addFrame(pinocchio::Frame("tool_" + std::to_string(f + 1), parent, M, pinocchio::OP_FRAME));
        }
        data_ = pinocchio::Data(model_);
        qa_ = Eigen::VectorXd::Zero(model_.nq);
        for (auto& J : Jf_) J.setZero(6, model_.nv);
        if (static_cast<int>(s.arm_q.size()) != 2 * n || static_cast<int>(s.arm_v.size()) != 2 * n)
            throw std::invalid_argument("arm index arrays of 2n expected");
        arm_q_ = s.arm_q, arm_v_ = s.arm_v;
        if (s.T_bt.size() != 12) throw std::invalid_argument("T_bt: 12 numbers (R row-major, p)");
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++) R_bt[i][j] = s.T_bt[3 * i + j];
        p_bt = {s.T_bt[9], s.T_bt[10], s.T_bt[11]};
        rotated_torso_ = false;
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++) rotated_torso_ |= R_bt[i][j] != (i == j ? 1.0 : 0.0);
        if (static_cast<int>(s.q_lower.size()) != 2 * n || static_cast<int>(s.q_upper.size()) != 2 * n ||
            static_cast<int>(s.v_max.size()) != nq)
            throw std::invalid_argument("limits: 2n arm position limits and 3 + 2n velocity limits expected");
        q_lo = s.q_lower, q_hi = s.q_upper, v_max = s.v_max;
    }

    // controller.tick.TickKinematics.compute
    void compute(const double* q, TickState& t, Profile& prof) {
        const int NA = n, NARMS = 2 * n;
        for (int i = 0; i < NARMS; i++) qa_[arm_q_[i]] = q[3 + i];
        pinocchio::computeJointJacobians(model_, data_, qa_);
        for (int f = 0; f < 2; f++) {
            Jf_[f].setZero();
            pinocchio::updateFramePlacement(model_, data_, fid_[f]);
            pinocchio::getFrameJacobian(model_, data_, fid_[f], pinocchio::LOCAL_WORLD_ALIGNED, Jf_[f]);
        }
        prof.lap(P_PINOCCHIO);
        t.Jbd.resize(12, NARMS);
        for (int j = 0; j < NARMS; j++)
            for (int i = 0; i < 6; i++) {
                t.Jbd(i, j) = Jf_[0](i, arm_v_[j]);
                t.Jbd(6 + i, j) = Jf_[1](i, arm_v_[j]);
            }
        const auto& H1 = data_.oMf[fid_[0]];
        const auto& H2 = data_.oMf[fid_[1]];
        M3 R1, R2;
        V3 t1, t2;
        for (int i = 0; i < 3; i++) {
            for (int j = 0; j < 3; j++) R1[i][j] = H1.rotation()(i, j), R2[i][j] = H2.rotation()(i, j);
            t1[i] = H1.translation()[i] - p_bt[i];
            t2[i] = H2.translation()[i] - p_bt[i];
        }
        if (rotated_torso_) {
            M3 R_tb;
            for (int i = 0; i < 3; i++)
                for (int j = 0; j < 3; j++) R_tb[i][j] = R_bt[j][i];
            ArmsJ J = t.Jbd;
            for (int blk = 0; blk < 4; blk++)
                for (int j = 0; j < NARMS; j++)
                    for (int i = 0; i < 3; i++)
                        t.Jbd(3 * blk + i, j) = R_tb[i][0] * J(3 * blk, j) + R_tb[i][1] * J(3 * blk + 1, j) +
                                                R_tb[i][2] * J(3 * blk + 2, j);
            R1 = matmul3(R_tb, R1);
            R2 = matmul3(R_tb, R2);
            t1 = matvec3(R_tb, t1);
            t2 = matvec3(R_tb, t2);
        }
        t.R1 = R1, t.R2 = R2, t.t1 = t1, t.t2 = t2;
        // virtual end-effector (vkc.virtual_end_effector): midpoint, half-way rotation Q_tv = Q1 ⊗ √(Q1⁻¹ ⊗ Q2)
        // (rotations.half_way_quat)
        Q4 Q1 = quat_fast(R1), Q2 = quat_fast(R2);
        Q4 Q12 = qmul({Q1[0], -Q1[1], -Q1[2], -Q1[3]}, Q2);
        if (Q12[0] < 0) Q12 = {-Q12[0], -Q12[1], -Q12[2], -Q12[3]};
        double h0 = 1.0 + Q12[0];
        double hn = std::sqrt(h0 * h0 + Q12[1] * Q12[1] + Q12[2] * Q12[2] + Q12[3] * Q12[3]);
        t.Q1 = Q1, t.Q12 = Q12;
        t.Q_tv = qmul(Q1, {h0 / hn, Q12[1] / hn, Q12[2] / hn, Q12[3] / hn});
        t.Rv = matrix_rows_from_quat(t.Q_tv);
        const M3& Rv = t.Rv;
        double dx = t2[0] - t1[0], dy = t2[1] - t1[1], dz = t2[2] - t1[2];
        t.tv = {0.5 * (t1[0] + t2[0]), 0.5 * (t1[1] + t2[1]), 0.5 * (t1[2] + t2[2])};
        t.p12 = {R1[0][0] * dx + R1[1][0] * dy + R1[2][0] * dz, R1[0][1] * dx + R1[1][1] * dy + R1[2][1] * dz,
                 R1[0][2] * dx + R1[1][2] * dy + R1[2][2] * dz};
        // re-anchored χ (Z-Y-X wrist, rotations.euler_zyx_from_rows) and the wrist's angular Jacobian
        double bb = std::asin(std::max(-1.0, std::min(1.0, -Rv[2][0])));
        double aa = std::atan2(Rv[1][0], Rv[0][0]);
        double cc = std::atan2(Rv[2][1], Rv[2][2]);
        double ca = std::cos(aa), sa = std::sin(aa), cb = std::cos(bb), sb = std::sin(bb);
        t.chi[0] = t.tv[0], t.chi[1] = t.tv[1], t.chi[2] = t.tv[2], t.chi[3] = aa, t.chi[4] = bb, t.chi[5] = cc;
        t.J_ang = {{{0.0, -sa, ca * cb}, {0.0, ca, sa * cb}, {1.0, 0.0, -sb}}};
        t.det_tv2 = cb * cb;
        // base pose and the world poses of torso and v
        t.x = q[0], t.y = q[1];
        t.cy = std::cos(q[2]), t.sy = std::sin(q[2]);
        const double cy = t.cy, sy = t.sy;
        const M3& B = R_bt;
        t.R_wt = {{{cy * B[0][0] - sy * B[1][0], cy * B[0][1] - sy * B[1][1], cy * B[0][2] - sy * B[1][2]},
                   {sy * B[0][0] + cy * B[1][0], sy * B[0][1] + cy * B[1][1], sy * B[0][2] + cy * B[1][2]},
                   {B[2][0], B[2][1], B[2][2]}}};
        const double bx = p_bt[0], by = p_bt[1], bz = p_bt[2];
        t.p_wt = {t.x + cy * bx - sy * by, t.y + sy * bx + cy * by, bz};
        const V3& u = t.tv;
        const M3& W = t.R_wt;
        t.p_wv = {t.p_wt[0] + W[0][0] * u[0] + W[0][1] * u[1] + W[0][2] * u[2],
                  t.p_wt[1] + W[1][0] * u[0] + W[1][1] * u[1] + W[1][2] * u[2],
                  t.p_wt[2] + B[2][0] * u[0] + B[2][1] * u[1] + B[2][2] * u[2]};
        // each arm's Jacobian (its own columns) and the factorisation behind the measures
        t.J1 = t.Jbd.block(0, 0, 6, NA);
        t.J2 = t.Jbd.block(6, NA, 6, NA);
        prof.lap(P_KINEMATICS);
        factor(t.J1, t.G1, t.gamma1);
        factor(t.J2, t.G2, t.gamma2);
        t.det1 = t.gamma1 * t.gamma1;
        t.det2 = t.gamma2 * t.gamma2;
        prof.lap(P_MEASURES);
    }

  private:
    pinocchio::Model model_;
    pinocchio::Data data_;
    pinocchio::FrameIndex fid_[2];
    Eigen::VectorXd qa_;
    std::vector<int> arm_q_, arm_v_;
    bool rotated_torso_ = false;
    Eigen::Matrix<double, 6, Eigen::Dynamic> Jf_[2];

    static Eigen::Matrix3d rotation(const double* P) {
        Eigen::Matrix3d R;
        R << P[0], P[1], P[2], P[3], P[4], P[5], P[6], P[7], P[8];
        return R;
    }
};

}  // namespace vkc
