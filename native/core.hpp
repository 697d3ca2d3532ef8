// vkc-gym's compiled controller core: the whole VKC tick in one call (controller/native.py drives it through the
// bindings of bindings.cpp; this header knows no Python).
//
// It is the compiled twin of the readable Python path (controller/tick.py, controller/rows.py, controller/limits.py,
// controller/vkc_controller.py, controller/master_slave.py, controller/controller_base.py), written operation by
// operation in the same order so that both give the same joint velocities to rounding (tests/test_native.py:
// recorded episodes replayed to both, 1e-12 per tick and per QP part at a fixed OSQP ρ; the equivalence as measured
// is in controller/native.py). One tick: the kinematics (kinematics.hpp: one Pinocchio pass, the virtual
// end-effector and its re-anchored VKC, the per-arm SVD behind the measures), the task rows of QP 1, the VKC
// constraint (8) and relative-pose rows (9-10) of QP 2 (rows.hpp), the gradient (14) (manipulability.hpp), both
// OSQP updates and solves (qp.hpp: OSQP's own C sources, persistent and warm-started), the documented fallback and
// the command. The base is the model's: holonomic (QP variables q̇_b = (ẋ, ẏ, ψ̇)) or differential
// (set_differential_base: u_b = (v_forward, v_sideways ≡ 0, ψ̇) in base axes, the wheels' rim-speed rows, the
// wheel-polygon clip; controller/controller_base.py). Arms of 6 or 7 joints, n from the model.
//
// Every QP's structure is handed over once from Python (set_layout, set_master: controller.qp_layout), and so are
// the configuration and the numbers derived from it (set_config: the keys of config_keys() and one P diagonal per
// QP, controller.native.config_dict); the core builds no pattern and holds no default of its own. A tick takes flat
// arrays in and writes one flat array out (the layout is OUT_* below, mirrored by controller/native.py).
#pragma once

#include <algorithm>
#include <cmath>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "kinematics.hpp"
#include "manipulability.hpp"
#include "profile.hpp"
#include "qp.hpp"
#include "rotations.hpp"
#include "rows.hpp"

namespace vkc {

// ---- the output layout of one tick (controller/native.py mirrors it): fixed-size parts first, then q̇ (3 + 2n) and
// J_arms (6 × 2n)
constexpr int OUT_CHI_DOT = 0;  // 6
constexpr int OUT_MANIP = 6;    // |γ_1|, |γ_2|, |γ_v1|, |γ_v2|
constexpr int OUT_ITERS = 10;   // QP 1, QP 2 iterations
constexpr int OUT_ERRORS = 12;  // 12: Δt_wv, Δε_tv, Δp_12, Δε_12
constexpr int OUT_P_WV = 24;    // 3
constexpr int OUT_R_WV = 27;    // 9, row-major
constexpr int OUT_P_TV = 36;    // 3
constexpr int OUT_R_TV = 39;    // 9, row-major
constexpr int OUT_DET = 48;     // det J_1J_1ᵀ, det J_2J_2ᵀ
constexpr int OUT_T1 = 50;      // 3: t_te1 (torso frame)
constexpr int OUT_T2 = 53;      // 3: t_te2
constexpr int OUT_QDOT = 56;    // 3 + 2n, then OUT_J = OUT_QDOT + 3 + 2n: J_arms = [J_te1 | J_te2] (6 × 2n, row-major)
constexpr int RESET_SIZE = 22;  // p_12 3, R_12 9, χ_0 6, |γ_i(q_0)| 2, |γ_vi(q_0)| 2

// ---- the flag a tick returns (0: both QPs solved at their nominal attempt, no reference clipped)
constexpr int FLAG_QP1_FAILED = 1, FLAG_QP2_FAILED = 2, FLAG_QP1_RECOVERED = 4, FLAG_QP2_RECOVERED = 8,
              FLAG_TASK_CLIPPED = 16, FLAG_REL_CLIPPED = 32;

// The configuration as controller.native.config_dict hands it over: numbers (a scalar is one number) and words
struct ConfigValues {
    std::map<std::string, std::vector<double>> numbers;
    std::map<std::string, std::string> words;
};

// The keys set_config reads besides one "P <layout name>" per QP: the ControllerConfig fields the compiled path
// consumes directly, then the numbers Python derives from the others once (controller.native.config_dict)
inline const std::vector<std::string>& config_keys() {
    static const std::vector<std::string> keys = {
        "gain_translation", "gain_orientation", "gain_relative_translation", "gain_relative_orientation",
        "feedforward", "vkc_posture_gain", "manipulability_gain", "manipulability_gain_scaling",
        "admittance_damping", "vkc_velocity_limit", "position_limit_gain", "fallback_scale",
        "reference_twist_limit", "qp_solver",
        // derived: the scaled base, arm and wheel velocity limits, the position limits less their margin, the
        // posture term's −2 k_p Q_χ
        "base_max", "arm_v_max", "joint_upper", "joint_lower", "rim_max", "posture_scale"};
    return keys;
}

class VKCCore {
  public:
    explicit VKCCore(const ArmModelSpec& spec) : kin_(spec), n_(kin_.n), nq_(kin_.nq) {
        qp1_.prof = qp2_.prof = qpm_.prof = &prof_;
        qp2_.part = P_QP2_UPDATE;
    }

    int n_arm() const { return n_; }
    int nq() const { return nq_; }
    int out_size() const { return OUT_QDOT + nq_ + 12 * n_; }

    // A differential-drive base (the model's vkc_base_type, controller.controller_base): QP 1's and the master-slave
    // QP's base variables become u_b = (v_forward, v_sideways, ψ̇) in base axes, v_sideways bounded by 0, and the
    // layouts' two wheel rows bound the wheels' rim speeds, |v_forward ± ψ̇ b/2| ≤ r ω_max. half_track: b/2 [m] (the
    // wheel polygon of the command's clip). Call before set_layout/set_master and set_config.
    void set_differential_base(double half_track) {
        if (configured_ || qp1_.ready() || qpm_.ready())
            throw std::runtime_error("VKCCore: set_differential_base before the layouts and set_config");
        if (!(half_track > 0.0) || !std::isfinite(half_track))
            throw std::invalid_argument("the half track b/2 must be a positive finite number");
        differential_ = true;
        half_track_ = half_track;
    }

    // The VKC controller's two QPs: "qp1" (controller.qp_layout.qp1_layout) and "qp2" (qp2_layout)
    void set_layout(const std::string& name, const LayoutSpec& L) {
        if (master_) throw std::runtime_error("VKCCore: a master-slave core has one QP (set_master)");
        if (name == "qp1") {
            const int wheels = differential_ ? 2 : 0;
            if (L.n != 15 || L.m != 15 + wheels) throw std::invalid_argument("qp1 layout: 15 variables, 15 + wheels rows");
            qp1_.set_layout(L);
            task1_pos_ = L.block("task", 6, 9);
            row1_task_ = L.row("task"), row1_base_ = L.row("base bounds"), row1_vkc_ = L.row("vkc bounds");
            row1_wheels_ = differential_ ? L.row("wheels") : -1;
            var1_base_ = L.var("base"), var1_vkc_ = L.var("vkc");
        } else if (name == "qp2") {
            if (L.n != 2 * n_ + 18 || L.m != 18 + 2 * n_) throw std::invalid_argument("qp2 layout: 2n + 18 variables and rows");
            qp2_.set_layout(L);
            vkc2_pos_ = L.block("vkc", 6, 2 * n_);
            rel2_pos_ = L.block("relative", 6, 2 * n_);
            row2_vkc_ = L.row("vkc"), row2_rel_ = L.row("relative"), row2_bounds_ = L.row("joint bounds");
            var2_arms_ = L.var("arms");
        } else {
            throw std::invalid_argument("VKCCore.set_layout: 'qp1' or 'qp2', got '" + name + "'");
        }
        layout_names_[name == "qp1" ? 0 : 1] = name;
    }

    // Make this core the master-slave controller's (Table 3, controller/master_slave.py) with master arm 1 (left) or
    // 2 (right) and its one QP's layout (controller.qp_layout.master_slave_layout). Call before set_config.
    void set_master(int arm, const LayoutSpec& L) {
        if (arm != 1 && arm != 2) throw std::invalid_argument("master arm: 1 (left) or 2 (right)");
        if (qp1_.ready() || qp2_.ready()) throw std::runtime_error("VKCCore: set_master on a core with the VKC QPs");
        const int wheels = differential_ ? 2 : 0;
        if (L.n != nq_ + 12 || L.m != nq_ + 12 + wheels)
            throw std::invalid_argument("master-slave layout: 3 + 2n + 12 variables, as many rows + wheels");
        master_ = arm;
        qpm_.set_layout(L);
        qpm_.relaxation = qp1_.relaxation;
        qpm_.settings = qp1_.settings;
        ms_task_pos_ = L.block("task", 6, 3 + n_);
        ms_rel_pos_ = L.block("relative", 6, 2 * n_);
        rowm_task_ = L.row("task"), rowm_rel_ = L.row("relative"), rowm_base_ = L.row("base bounds");
        rowm_bounds_ = L.row("joint bounds"), rowm_wheels_ = differential_ ? L.row("wheels") : -1;
        varm_base_ = L.var("base"), varm_arms_ = L.var("arms");
        layout_names_[0] = "master-slave";
        layout_names_[1].clear();
    }

    void set_settings(const std::vector<std::pair<std::string, double>>& settings) {
        for (QP* qp : {&qp1_, &qp2_, &qpm_}) {
            for (const auto& [k, v] : settings) apply_setting(qp->settings, k, v);
            qp->update_settings();
        }
    }

    // The configuration (controller.native.config_dict): exactly the keys of config_keys() and "P <name>" of each
    // QP's layout, refused with the key named when one is missing or unknown
    void set_config(const ConfigValues& d) {
        if (!(master_ ? qpm_.ready() : qp1_.ready() && qp2_.ready()))
            throw std::runtime_error("VKCCore: set the QP layouts before set_config");
        std::vector<std::string> keys = config_keys();
        for (const std::string& name : layout_names_)
            if (!name.empty()) keys.push_back("P " + name);
        for (const auto& [k, v] : d.numbers)
            if (std::find(keys.begin(), keys.end(), k) == keys.end())
                throw std::invalid_argument("VKCCore.set_config: unknown key '" + k + "'");
        for (const auto& [k, v] : d.words)
            if (k != "manipulability_gain_scaling" && k != "qp_solver")
                throw std::invalid_argument("VKCCore.set_config: unknown key '" + k + "'");
        auto num = [&](const std::string& k, size_t size) -> const std::vector<double>& {
            auto it = d.numbers.find(k);
            if (it == d.numbers.end()) throw std::invalid_argument("VKCCore.set_config: missing key '" + k + "'");
            if (it->second.size() != size)
                throw std::invalid_argument("VKCCore.set_config: '" + k + "' has " + std::to_string(it->second.size()) +
                                            " numbers, " + std::to_string(size) + " expected");
            return it->second;
        };
        auto one = [&](const std::string& k) { return num(k, 1)[0]; };
        auto copy = [&](const std::string& k, double* out, size_t size) {
            const auto& v = num(k, size);
            std::copy(v.begin(), v.end(), out);
        };
        RowGains& g = gains_;
        g.kt = one("gain_translation");
        g.ko = one("gain_orientation");
        g.krt = one("gain_relative_translation");
        g.kro = one("gain_relative_orientation");
        g.feedforward = one("feedforward") != 0.0;
        copy("admittance_damping", g.damping, 6);
        copy("reference_twist_limit", g.twist_limit, 2);
        posture_gain_ = one("vkc_posture_gain");
        manip_gain_ = one("manipulability_gain");
        copy("vkc_velocity_limit", vkc_limit_, 6);
        pos_gain_ = one("position_limit_gain");
        fallback_ = one("fallback_scale");
        auto w = d.words.find("manipulability_gain_scaling");
        if (w == d.words.end()) throw std::invalid_argument("VKCCore.set_config: missing key 'manipulability_gain_scaling'");
        if (w->second != "paper" && w->second != "reset")
            throw std::invalid_argument("unknown manipulability_gain_scaling " + w->second);
        paper_scaling_ = w->second == "paper";
        // the QP solver: OSQP (the reference) or eiquadprog on the condensed form (qp.hpp, dense_qp.hpp)
        auto solver = d.words.find("qp_solver");
        if (solver == d.words.end()) throw std::invalid_argument("VKCCore.set_config: missing key 'qp_solver'");
        if (solver->second != "osqp" && solver->second != "eiquadprog")
            throw std::invalid_argument("unknown qp_solver " + solver->second);
        for (QP* qp : {&qp1_, &qp2_, &qpm_})
            if (qp->ready()) qp->use_dense(solver->second == "eiquadprog");
        copy("base_max", base_max_, 3);
        copy("arm_v_max", arm_v_max_, 2 * n_);
        copy("joint_upper", lim_up_, 2 * n_);
        copy("joint_lower", lim_dn_, 2 * n_);
        rim_max_ = one("rim_max");
        copy("posture_scale", posture_scale_, 6);
        if (master_) {
            qpm_.set_P(num("P master-slave", qpm_.n));
        } else {
            qp1_.set_P(num("P qp1", qp1_.n));
            qp2_.set_P(num("P qp2", qp2_.n));
            if (posture_gain_ == 0.0)
                for (int i = 0; i < 6; i++) qp1_.q[var1_vkc_ + i] = 0.0;  // no posture term: no linear cost on χ̇
            // constant bounds of QP 1 (VKCController._write_constant_bounds)
            for (int i = 0; i < 3; i++) qp1_.l[row1_base_ + i] = -base_max_[i], qp1_.u[row1_base_ + i] = base_max_[i];
            for (int i = 0; i < 6; i++) qp1_.l[row1_vkc_ + i] = -vkc_limit_[i], qp1_.u[row1_vkc_ + i] = vkc_limit_[i];
            if (differential_)
                for (int i = 0; i < 2; i++) qp1_.l[row1_wheels_ + i] = -rim_max_, qp1_.u[row1_wheels_ + i] = rim_max_;
        }
        configured_ = true;
    }

    // reset(q0): measure and hold the relative pose and χ_0 at q0, clear the last command and the solvers.
    // out (RESET_SIZE): p_12 (3), R_12 (9, row-major), χ_0 (6), |γ_i(q_0)| (2), |γ_vi(q_0)| (2).
    void reset(const double* q, double* o) {
        const bool timing = prof_.on;  // a reset is not a tick
        prof_.on = false;
        kin_.compute(q, t_, prof_);
        prof_.on = timing;
        const TickState& t = t_;
        double R12[9];
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++)  // R_te1ᵀ R_te2
                R12[3 * i + j] = t.R1[0][i] * t.R2[0][j] + t.R1[1][i] * t.R2[1][j] + t.R1[2][i] * t.R2[2][j];
        set_relative(t.p12.data(), R12);
        for (int i = 0; i < 6; i++) chi0_[i] = t.chi[i];
        gamma0_[0] = t.gamma1, gamma0_[1] = t.gamma2;
        gamma_v0_[0] = t.det1 / t.det_tv2, gamma_v0_[1] = t.det2 / t.det_tv2;
        has_chi0_ = true;
        for (double& v : last_qdot_) v = 0.0;
        for (double& v : last_chi_dot_) v = 0.0;
        qp1_.reset();
        qp2_.reset();
        qpm_.reset();
        for (int i = 0; i < 3; i++) o[i] = t.p12[i];
        for (int i = 0; i < 9; i++) o[3 + i] = R12[i];
        for (int i = 0; i < 6; i++) o[12 + i] = chi0_[i];
        for (int i = 0; i < 2; i++) o[18 + i] = gamma0_[i], o[20 + i] = gamma_v0_[i];
    }

    // the held relative pose of the hands: p_e1e2 (3), R_e1e2 (9, row-major)
    void set_relative(const double* p, const double* R) {
        for (int i = 0; i < 3; i++) rel_p_[i] = p[i];
        rel_Q_ = quat_from_elements(R[0], R[1], R[2], R[3], R[4], R[5], R[6], R[7], R[8]);
        has_relative_ = true;
    }

    // χ_0 given (the VKC at the configuration the controller first saw, when a task brought its own relative pose)
    // with the arms' measures there, |γ_i(q_0)| and |γ_vi(q_0)| (the "reset" gain scaling)
    void set_chi0(const double* chi0, const double* gamma0, const double* gamma_v0) {
        for (int i = 0; i < 6; i++) chi0_[i] = chi0[i];
        for (int i = 0; i < 2; i++) gamma0_[i] = gamma0[i], gamma_v0_[i] = gamma_v0[i];
        has_chi0_ = true;
    }

    // controller.qp.RELAXATION, controller.controller_base.GAMMA_FLOOR and VKC_DET_FLOOR (one source each, given once)
    void set_constants(const std::vector<double>& relaxation, double gamma_floor, double vkc_det_floor) {
        qp1_.relaxation = qp2_.relaxation = qpm_.relaxation = relaxation;
        gamma_floor_ = gamma_floor;
        vkc_det_floor_ = vkc_det_floor;
    }

    int attempt(int qp) const { return master_ ? qpm_.attempt : qp == 1 ? qp1_.attempt : qp2_.attempt; }

    // the status the last ladder of QP `qp` reported (its nominal attempt's, "ok" when that solved)
    const std::string& status(int qp) const {
        return master_ ? qpm_.nominal_status : qp == 1 ? qp1_.nominal_status : qp2_.nominal_status;
    }

    // One tick: q (3 + 2n), the task of `kind` (rows.hpp: 0 PoseTask 18 numbers, 1 VelocityTask 6, 2 AdmittanceTask
    // 6), dt [s]; writes out (out_size(), the OUT_* layout) and returns the flag (FLAG_*).
    int step(const double* q, int kind, const double* task, double dt, double* out) {
        if (!configured_ || !has_relative_ || !has_chi0_) throw std::runtime_error("VKCCore: reset first");
        prof_.start();
        if (master_) return step_master_slave(q, kind, task, dt, out);
        const int NA = n_, NARMS = 2 * n_;
        kin_.compute(q, t_, prof_);
        const TickState& t = t_;
        double errs[12];

        // ---- QP 1 task rows (rows.vkc_task_rows)
        double A[6][9], b[6];
        vkc_task_rows(kind, task, t, gains_, kin_.R_bt, A, b, errs);
        if (differential_) base_columns_to_base_axes(t, A);
        const bool clipped_task = clip_twist(b, gains_.twist_limit);
        for (int i = 0; i < 6; i++)
            for (int j = 0; j < 9; j++) qp1_.Ax[task1_pos_[9 * i + j]] = A[i][j];
        qp1_.A_changed = true;
        for (int i = 0; i < 6; i++) qp1_.l[row1_task_ + i] = qp1_.u[row1_task_ + i] = b[i];
        if (posture_gain_ > 0.0) {
            double d[6];
            for (int i = 0; i < 6; i++) d[i] = chi0_[i] - t.chi[i];
            for (int i = 3; i < 6; i++) d[i] = py_mod(d[i] + M_PI, TWO_PI) - M_PI;
            for (int i = 0; i < 6; i++) qp1_.q[var1_vkc_ + i] = posture_scale_[i] * d[i];
        }
        // joint bounds (JointVelocityBounds) into QP 2's joint-bound rows
        double lo[NARMS_MAX], hi[NARMS_MAX];
        joint_bounds(q + 3, dt, NARMS, lim_up_, lim_dn_, arm_v_max_, pos_gain_, lo, hi);
        for (int i = 0; i < NARMS; i++) qp2_.l[row2_bounds_ + i] = lo[i], qp2_.u[row2_bounds_ + i] = hi[i];
        // relative rows (9-10)
        double A_rel[6][NARMS_MAX], b_rel[6];
        relative_rows(t, n_, rel_p_, rel_Q_, gains_.krt, gains_.kro, A_rel, b_rel, errs + 6);
        const bool clipped_rel = clip_twist(b_rel, gains_.twist_limit);
        const double d1 = t.det1, d2 = t.det2;
        const double gamma_v[2] = {-d1 / t.det_tv2, -d2 / t.det_tv2};
        prof_.lap(P_ROWS);

        auto finish = [&](int flag) {
            out[OUT_MANIP] = std::sqrt(d1);
            out[OUT_MANIP + 1] = std::sqrt(d2);
            out[OUT_MANIP + 2] = -gamma_v[0];
            out[OUT_MANIP + 3] = -gamma_v[1];
            out[OUT_ITERS] = qp1_.iterations;
            out[OUT_ITERS + 1] = (flag & FLAG_QP1_FAILED) ? 0 : qp2_.iterations;
            for (int i = 0; i < 12; i++) out[OUT_ERRORS + i] = errs[i];
            write_poses(out);
            for (int i = 0; i < nq_; i++) last_qdot_[i] = out[OUT_QDOT + i];
            for (int i = 0; i < 6; i++) last_chi_dot_[i] = out[OUT_CHI_DOT + i];
            prof_.lap(P_OUTPUT);
            return flag;
        };

        const double* x1;
        if (!qp1_.solve_with_recovery(x1)) {
            fallback(lo, hi, out);
            return finish(FLAG_QP1_FAILED);
        }
        double qdot_b[3], chi_dot[6];
        const double* u_b = x1 + var1_base_;
        if (differential_)
            differential_command(u_b, qdot_b);
        else
            for (int i = 0; i < 3; i++) qdot_b[i] = std::min(std::max(u_b[i], -base_max_[i]), base_max_[i]);
        for (int i = 0; i < 6; i++) chi_dot[i] = std::min(std::max(x1[var1_vkc_ + i], -vkc_limit_[i]), vkc_limit_[i]);

        // ---- QP 2: (8) V_tv = J_tv χ̇ moved to each tool origin
        V3 w = matvec3(t.J_ang, {chi_dot[3], chi_dot[4], chi_dot[5]});
        double rows[18];
        const V3* tools[2] = {&t.t1, &t.t2};
        for (int a = 0; a < 2; a++) {
            const V3& p = *tools[a];
            double rx = p[0] - t.tv[0], ry = p[1] - t.tv[1], rz = p[2] - t.tv[2];
            rows[6 * a + 0] = chi_dot[0] + w[1] * rz - w[2] * ry;
            rows[6 * a + 1] = chi_dot[1] + w[2] * rx - w[0] * rz;
            rows[6 * a + 2] = chi_dot[2] + w[0] * ry - w[1] * rx;
            rows[6 * a + 3] = w[0];
            rows[6 * a + 4] = w[1];
            rows[6 * a + 5] = w[2];
        }
        for (int i = 0; i < 6; i++) rows[12 + i] = b_rel[i];
        // the written blocks (qp2_layout): "vkc" = [J_te1 | J_te2], "relative" = A_rel
        for (int i = 0; i < 6; i++)
            for (int j = 0; j < NARMS; j++) {
                qp2_.Ax[vkc2_pos_[NARMS * i + j]] = j < NA ? t.J1(i, j) : t.J2(i, j - NA);
                qp2_.Ax[rel2_pos_[NARMS * i + j]] = A_rel[i][j];
            }
        qp2_.A_changed = true;
        for (int i = 0; i < 12; i++) qp2_.l[row2_vkc_ + i] = qp2_.u[row2_vkc_ + i] = rows[i];
        for (int i = 0; i < 6; i++) qp2_.l[row2_rel_ + i] = qp2_.u[row2_rel_ + i] = rows[12 + i];
        prof_.lap(P_ROWS);
        // (14): ∂γ_vi/∂q = 2 γ_vi g_i, weight λ
        double g[NARMS_MAX];
        trace_contraction(t.J1, t.G1, g);
        trace_contraction(t.J2, t.G2, g + NA);
        double k1, k2;
        gradient_coefficients(k1, k2);
        double* q2 = qp2_.q.data() + var2_arms_;
        for (int i = 0; i < NA; i++) q2[i] = g[i] * k1;
        for (int i = 0; i < NA; i++) q2[NA + i] = g[NA + i] * k2;
        prof_.lap(P_MEASURES);
        const double* x2;
        if (!qp2_.solve_with_recovery(x2)) {
            fallback(lo, hi, out);
            return finish(FLAG_QP2_FAILED | (qp1_.attempt > 0 ? FLAG_QP1_RECOVERED : 0));
        }
        for (int i = 0; i < 3; i++) out[OUT_QDOT + i] = qdot_b[i];
        for (int i = 0; i < NARMS; i++) out[OUT_QDOT + 3 + i] = std::min(std::max(x2[var2_arms_ + i], lo[i]), hi[i]);
        for (int i = 0; i < 6; i++) out[OUT_CHI_DOT + i] = chi_dot[i];
        return finish((qp1_.attempt > 0 ? FLAG_QP1_RECOVERED : 0) | (qp2_.attempt > 0 ? FLAG_QP2_RECOVERED : 0) |
                      (clipped_task ? FLAG_TASK_CLIPPED : 0) | (clipped_rel ? FLAG_REL_CLIPPED : 0));
    }

    // ---- test entry point: the QP data of the last tick (tests/test_native.py; controller.native.qp_data).
    // set_capture(true): from the next tick on, every QP ladder keeps a copy of its nominal attempt's data and
    // of the answer that solved it (QP::captured); the normal tick, capture off, copies nothing.
    void set_capture(bool on) { qp1_.capture = qp2_.capture = qpm_.capture = on; }

    // The captures of each QP that ran since the last call (the master-slave controller's one QP is "qp1"),
    // consumed; and |γ_i| g_i of both arms (TickKinematics.scaled_trace_contractions) with, for the VKC controller,
    // the (c_1, c_2) of (14) (ControllerBase._gradient_coefficients), both from the last tick's state
    struct QPData {
        Captured qp1, qp2;
        std::vector<double> gradient, gradient_coefficients;
    };
    QPData qp_data() {
        QPData d;
        QP& first = master_ ? qpm_ : qp1_;
        d.qp1 = first.captured, first.captured = Captured{};
        if (!master_) d.qp2 = qp2_.captured, qp2_.captured = Captured{};
        d.gradient.resize(2 * n_);
        trace_contraction(t_.J1, t_.G1, d.gradient.data());
        trace_contraction(t_.J2, t_.G2, d.gradient.data() + n_);
        if (!master_) {
            double k1, k2;
            gradient_coefficients(k1, k2);
            d.gradient_coefficients = {k1, k2};
        }
        return d;
    }

    // ---- the per-part timers (profile.hpp; python -m controller.bench --profile): set_profile(on) clears them
    void set_profile(bool on) {
        prof_.on = on;
        prof_.clear();
    }
    const Profile& profile() const { return prof_; }

  private:
    static constexpr double TWO_PI = 2.0 * M_PI;
    Kinematics kin_;
    const int n_, nq_;  // joints per arm, 3 + 2n
    bool configured_ = false;
    RowGains gains_;
    double posture_gain_ = 0, manip_gain_ = 0, pos_gain_ = 0, fallback_ = 0;
    double vkc_limit_[6] = {};
    bool paper_scaling_ = false;  // manipulability_gain_scaling == "paper"
    double base_max_[3] = {}, arm_v_max_[NARMS_MAX] = {}, lim_up_[NARMS_MAX] = {}, lim_dn_[NARMS_MAX] = {};
    double posture_scale_[6] = {};
    bool differential_ = false;  // set_differential_base
    double half_track_ = 0, rim_max_ = 0;  // b/2, r ω_max
    QP qp1_, qp2_, qpm_;  // the VKC controller's two QPs; the master-slave controller's one
    std::string layout_names_[2];
    int master_ = 0;      // 0: the VKC controller; 1, 2: the master-slave controller with this master arm
    // the layouts' data positions of the written blocks (row-major) and first rows of the row blocks
    std::vector<int> task1_pos_, vkc2_pos_, rel2_pos_, ms_task_pos_, ms_rel_pos_;
    int row1_task_ = 0, row1_base_ = 0, row1_vkc_ = 0, row1_wheels_ = -1;
    int row2_vkc_ = 0, row2_rel_ = 0, row2_bounds_ = 0;
    int rowm_task_ = 0, rowm_rel_ = 0, rowm_base_ = 0, rowm_bounds_ = 0, rowm_wheels_ = -1;
    int var1_base_ = 0, var1_vkc_ = 0, var2_arms_ = 0, varm_base_ = 0, varm_arms_ = 0;  // first variables
    TickState t_;
    Profile prof_;
    double rel_p_[3] = {};
    Q4 rel_Q_ = {1, 0, 0, 0};
    bool has_relative_ = false;
    double chi0_[6] = {};
    double gamma0_[2] = {1, 1}, gamma_v0_[2] = {1, 1};
    double gamma_floor_ = 0, vkc_det_floor_ = 0;  // set_constants
    bool has_chi0_ = false;
    double last_qdot_[3 + NARMS_MAX] = {};
    double last_chi_dot_[6] = {};

    // ControllerBase._gradient_coefficients(t, vkc=True)
    void gradient_coefficients(double& k1, double& k2) const {
        const TickState& t = t_;
        const double lam = manip_gain_;
        if (paper_scaling_) {
            k1 = -2.0 * lam * t.gamma1 / t.det_tv2, k2 = -2.0 * lam * t.gamma2 / t.det_tv2;
            return;
        }
        const double det = std::max(t.det_tv2, vkc_det_floor_);  // the VKC wrist's own singularity, bounded
        const double b1 = -2.0 * lam * t.gamma1 / det, b2 = -2.0 * lam * t.gamma2 / det;
        const double floor2 = gamma_floor_ * gamma_floor_;
        k1 = b1 / (2.0 * std::max(gamma_v0_[0], floor2));
        k2 = b2 / (2.0 * std::max(gamma_v0_[1], floor2));
    }

    // Differential base: ControllerBase._clip_base (u_b scaled uniformly into the wheel polygon
    // |v_forward| + |ψ̇| b/2 ≤ r ω_max, then clipped into the box) and _base_velocity_to_world (q̇_b = T(ψ) u_b)
    void differential_command(const double* u_b, double* qdot_b) const {
        double u[3] = {u_b[0], u_b[1], u_b[2]};
        const double rim = std::abs(u[0]) + std::abs(u[2]) * half_track_;  // the faster wheel's rim speed
        if (rim > rim_max_) {
            const double k = rim_max_ / rim;
            u[0] *= k;
            u[2] *= k;
        }
        for (int i = 0; i < 3; i++) u[i] = std::min(std::max(u[i], -base_max_[i]), base_max_[i]);
        const double c = t_.cy, s = t_.sy;
        qdot_b[0] = c * u[0] - s * u[1];
        qdot_b[1] = s * u[0] + c * u[1];
        qdot_b[2] = u[2];
    }

    // last good command × fallback_scale, clipped into this tick's limits (ControllerBase._fallback)
    void fallback(const double* lo, const double* hi, double* out) const {
        const double k = fallback_;
        if (differential_) {  // clipped in base axes at this tick's yaw (no sideways velocity), then back
            const double c = t_.cy, s = t_.sy;
            const double q0 = k * last_qdot_[0], q1 = k * last_qdot_[1], q2 = k * last_qdot_[2];
            const double u[3] = {c * q0 + s * q1, c * q1 - s * q0, q2};
            differential_command(u, out + OUT_QDOT);
        } else {
            for (int i = 0; i < 3; i++)
                out[OUT_QDOT + i] = std::min(std::max(k * last_qdot_[i], -base_max_[i]), base_max_[i]);
        }
        for (int i = 0; i < 2 * n_; i++)
            out[OUT_QDOT + 3 + i] = std::min(std::max(k * last_qdot_[3 + i], lo[i]), hi[i]);
        for (int i = 0; i < 6; i++) out[OUT_CHI_DOT + i] = k * last_chi_dot_[i];
    }

    void write_poses(double* out) const {
        const TickState& t = t_;
        for (int i = 0; i < 3; i++) {
            out[OUT_P_WV + i] = t.p_wv[i];
            out[OUT_P_TV + i] = t.tv[i];
            for (int j = 0; j < 3; j++) {
                out[OUT_R_TV + 3 * i + j] = t.Rv[i][j];
                out[OUT_R_WV + 3 * i + j] = t.R_wt[i][0] * t.Rv[0][j] + t.R_wt[i][1] * t.Rv[1][j] + t.R_wt[i][2] * t.Rv[2][j];
            }
        }
        out[OUT_DET] = t.det1;
        out[OUT_DET + 1] = t.det2;
        const int NA = n_, NARMS = 2 * n_, out_j = OUT_QDOT + nq_;
        for (int i = 0; i < 6; i++)
            for (int j = 0; j < NA; j++) {
                out[out_j + NARMS * i + j] = t.J1(i, j);
                out[out_j + NARMS * i + NA + j] = t.J2(i, j);
            }
        for (int i = 0; i < 3; i++) out[OUT_T1 + i] = t.t1[i], out[OUT_T2 + i] = t.t2[i];
    }

    // MasterSlaveController.step: the task rows of rows.task_rows over [q̇_b, q̇_master] with v rigidly on the
    // master's tool, the relative rows, the bounds, Yoshikawa's (12) gradient, one QP with the recovery ladder
    int step_master_slave(const double* q, int kind, const double* task, double dt, double* out) {
        const int NA = n_, NARMS = 2 * n_, cols = 3 + n_;
        kin_.compute(q, t_, prof_);
        const TickState& t = t_;
        const bool left = master_ == 1;
        const ArmJ& J_te = left ? t.J1 : t.J2;
        const V3& t_te = left ? t.t1 : t.t2;
        const M3& W = t.R_wt;
        // the master's world Jacobian over [base, master arm] (Tick.world_jacobian) and its tool position (p_we)
        V3 p_we;
        for (int i = 0; i < 3; i++) p_we[i] = t.p_wt[i] + (W[i][0] * t_te[0] + W[i][1] * t_te[1] + W[i][2] * t_te[2]);
        double Jm[6][3 + NA_MAX] = {};
        Jm[0][0] = Jm[1][1] = Jm[5][2] = 1.0;
        Jm[0][2] = t.y - p_we[1];
        Jm[1][2] = p_we[0] - t.x;
        for (int j = 0; j < NA; j++)
            for (int blk = 0; blk < 2; blk++)
                for (int i = 0; i < 3; i++)
                    Jm[3 * blk + i][3 + j] = W[i][0] * J_te(3 * blk, j) + W[i][1] * J_te(3 * blk + 1, j) +
                                             W[i][2] * J_te(3 * blk + 2, j);
        // J_v = J_m moved to v's origin: v += ω × (p_wv − p_we)
        const double r[3] = {t.p_wv[0] - p_we[0], t.p_wv[1] - p_we[1], t.p_wv[2] - p_we[2]};
        double Jv[6][3 + NA_MAX];
        std::memcpy(Jv, Jm, sizeof(Jm));
        for (int j = 0; j < cols; j++) {
            const double w0 = Jm[3][j], w1 = Jm[4][j], w2 = Jm[5][j];
            Jv[0][j] = Jm[0][j] + (w1 * r[2] - w2 * r[1]);
            Jv[1][j] = Jm[1][j] + (w2 * r[0] - w0 * r[2]);
            Jv[2][j] = Jm[2][j] + (w0 * r[1] - w1 * r[0]);
        }
        double A[6][3 + NA_MAX], b[6], errs[12] = {};
        task_rows(kind, task, t, gains_, J_te, Jv, cols, A, b, errs);
        if (differential_) base_columns_to_base_axes(t, A);
        const bool clipped_task = clip_twist(b, gains_.twist_limit);
        double A_rel[6][NARMS_MAX], b_rel[6];
        relative_rows(t, n_, rel_p_, rel_Q_, gains_.krt, gains_.kro, A_rel, b_rel, errs + 6);
        const bool clipped_rel = clip_twist(b_rel, gains_.twist_limit);
        double lo[NARMS_MAX], hi[NARMS_MAX];
        joint_bounds(q + 3, dt, NARMS, lim_up_, lim_dn_, arm_v_max_, pos_gain_, lo, hi);
        QP& qp = qpm_;
        for (int i = 0; i < 6; i++) {
            for (int j = 0; j < cols; j++) qp.Ax[ms_task_pos_[cols * i + j]] = A[i][j];
            for (int j = 0; j < NARMS; j++) qp.Ax[ms_rel_pos_[NARMS * i + j]] = A_rel[i][j];
        }
        qp.A_changed = true;
        for (int i = 0; i < 6; i++) {
            qp.l[rowm_task_ + i] = qp.u[rowm_task_ + i] = b[i];
            qp.l[rowm_rel_ + i] = qp.u[rowm_rel_ + i] = b_rel[i];
        }
        for (int i = 0; i < 3; i++) qp.l[rowm_base_ + i] = -base_max_[i], qp.u[rowm_base_ + i] = base_max_[i];
        for (int i = 0; i < NARMS; i++) qp.l[rowm_bounds_ + i] = lo[i], qp.u[rowm_bounds_ + i] = hi[i];
        if (differential_)
            for (int i = 0; i < 2; i++) qp.l[rowm_wheels_ + i] = -rim_max_, qp.u[rowm_wheels_ + i] = rim_max_;
        prof_.lap(P_ROWS);
        // Yoshikawa (12) of both arms: ∂γ_i/∂q = −|γ_i| g_i, coefficients of ControllerBase._gradient_coefficients
        double g[NARMS_MAX];
        trace_contraction(t.J1, t.G1, g);
        trace_contraction(t.J2, t.G2, g + NA);
        const double lam = manip_gain_;
        double k1 = -lam, k2 = -lam;
        if (!paper_scaling_) {
            k1 = -lam / std::max(gamma0_[0], gamma_floor_);
            k2 = -lam / std::max(gamma0_[1], gamma_floor_);
        }
        for (int i = 0; i < NA; i++) qp.q[varm_arms_ + i] = k1 * g[i], qp.q[varm_arms_ + NA + i] = k2 * g[NA + i];
        prof_.lap(P_MEASURES);
        const double* x;
        const bool ok = qp.solve_with_recovery(x);
        const double d1 = t.det1, d2 = t.det2;
        out[OUT_MANIP] = std::sqrt(d1);
        out[OUT_MANIP + 1] = std::sqrt(d2);
        out[OUT_MANIP + 2] = d1 / t.det_tv2;
        out[OUT_MANIP + 3] = d2 / t.det_tv2;
        out[OUT_ITERS] = qp.iterations;
        out[OUT_ITERS + 1] = 0;
        for (int i = 0; i < 12; i++) out[OUT_ERRORS + i] = errs[i];
        write_poses(out);
        int flag;
        if (!ok) {
            fallback(lo, hi, out);
            flag = FLAG_QP1_FAILED;
        } else {
            const double* u_b = x + varm_base_;
            if (differential_)
                differential_command(u_b, out + OUT_QDOT);
            else
                for (int i = 0; i < 3; i++) out[OUT_QDOT + i] = std::min(std::max(u_b[i], -base_max_[i]), base_max_[i]);
            for (int i = 0; i < NARMS; i++)
                out[OUT_QDOT + 3 + i] = std::min(std::max(x[varm_arms_ + i], lo[i]), hi[i]);
            for (int i = 0; i < 6; i++) out[OUT_CHI_DOT + i] = 0.0;
            flag = (qp.attempt > 0 ? FLAG_QP1_RECOVERED : 0) | (clipped_task ? FLAG_TASK_CLIPPED : 0) |
                   (clipped_rel ? FLAG_REL_CLIPPED : 0);
        }
        for (int i = 0; i < nq_; i++) last_qdot_[i] = out[OUT_QDOT + i];
        for (int i = 0; i < 6; i++) last_chi_dot_[i] = out[OUT_CHI_DOT + i];
        prof_.lap(P_OUTPUT);
        return flag;
    }
};

}  // namespace vkc
