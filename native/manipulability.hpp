// The arms' manipulability measures of the compiled core (controller/manipulability.py, controller/tick.py): the
// per-arm SVD behind Yoshikawa's |γ_i| of (12) and the stable factor of its gradient, and the trace contraction of
// (12)/(14). Arms of n = 6 or 7 joints (6 × n Jacobians, six singular values).
#pragma once

#include <Eigen/Core>
#include <Eigen/SVD>

namespace vkc {

constexpr int NA_MAX = 7;           // the most joints per arm the core runs (6 and 7 are supported)
constexpr int NARMS_MAX = 2 * NA_MAX;
using ArmJ = Eigen::Matrix<double, 6, Eigen::Dynamic, 0, 6, NA_MAX>;  // one arm's 6 × n Jacobian

// SVD J = U diag(σ) Vᵀ (controller.manipulability.arm_svd, LAPACK's dgesvd per arm in Python): |γ| = Π σ (as
// leave_one_out_products' p_0 σ_0) and G = U diag(p) Vᵀ with p_k = Π_{i≠k} σ_i (scaled_pinv_transpose: |γ| (JJᵀ)⁻¹J,
// finite when the arm is singular)
inline void factor(const ArmJ& J, ArmJ& G, double& gamma) {
    Eigen::JacobiSVD<ArmJ> svd(J, Eigen::ComputeFullU | Eigen::ComputeFullV);
    const auto& sv = svd.singularValues();
    const double a = sv[0], b = sv[1], c = sv[2], d = sv[3], e = sv[4], f = sv[5];
    const double ab = a * b, de = d * e, abc = ab * c, def = de * f;
    const double p[6] = {b * c * def, a * c * def, ab * def, abc * e * f, abc * d * f, abc * de};
    gamma = p[0] * a;
    const auto& U = svd.matrixU();
    const auto& V = svd.matrixV();
    const int n = static_cast<int>(J.cols());
    G.resize(6, n);
    for (int i = 0; i < 6; i++)
        for (int j = 0; j < n; j++) {
            double s = 0.0;
            for (int k = 0; k < 6; k++) s += U(i, k) * p[k] * V(j, k);
            G(i, j) = s;
        }
}

// g_j = ω_j · Σ_{k>j} (v_k × b_k + ω_k × β_k) + v_j · Σ_{k≤j} b_k × ω_k  (controller.tick.trace_contraction); with
// B = |γ| (JJᵀ)⁻¹J it is |γ| g, the stable form of ∂γ/∂q = −|γ| g of (12) and of (14)
inline void trace_contraction(const ArmJ& J, const ArmJ& B, double* g) {
    const int n = static_cast<int>(J.cols());
    Eigen::Vector3d a[NA_MAX], c[NA_MAX];
    for (int k = 0; k < n; k++) {
        Eigen::Vector3d v = J.col(k).head<3>(), w = J.col(k).tail<3>(), b = B.col(k).head<3>(),
                        beta = B.col(k).tail<3>();
        a[k] = v.cross(b) + w.cross(beta);
        c[k] = b.cross(w);
    }
    Eigen::Vector3d sa = Eigen::Vector3d::Zero(), sc = Eigen::Vector3d::Zero();
    double ga[NA_MAX];
    for (int j = n - 1; j >= 0; j--) {  // Σ_{k>j} a_k
        ga[j] = J.col(j).tail<3>().dot(sa);
        sa += a[j];
    }
    for (int j = 0; j < n; j++) {  // Σ_{k≤j} c_k
        sc += c[j];
        g[j] = ga[j] + J.col(j).head<3>().dot(sc);
    }
}

}  // namespace vkc
