// vkc-gym's compiled controller core: the whole VKC tick in one call (controller/native.py binds it).
//
// It is the compiled twin of the readable Python path (controller/tick.py + controller/vkc_controller.py), written
// operation by operation in the same order so that both give the same joint velocities to rounding
// (tests/test_native.py: recorded episodes replayed to both, 1e-12 per tick and per QP part at a fixed OSQP ρ; the
// equivalence as measured is in controller/native.py). One Pinocchio pass (forward kinematics and joint Jacobians of
// the arms, base joints locked), the virtual end-effector and its re-anchored VKC,
// the task rows of QP 1, the VKC constraint (8) and relative-pose rows (9-10) of QP 2, the per-arm Cholesky
// factorisation behind the manipulability measures, the gradient (14), both OSQP updates and solves (OSQP's own C
// sources, persistent and warm-started), the documented fallback and the command. The base is the model's: holonomic
// (QP variables q̇_b = (ẋ, ẏ, ψ̇)) or differential (set_differential_base: u_b = (v_forward, v_sideways ≡ 0, ψ̇) in base
// axes, the wheels' rim-speed rows, the wheel-polygon clip; controller/controller_base.py).
//
// Configuration crosses the boundary once (construction, set_config, set_settings); a tick takes flat arrays in and
// writes one flat array out (the layout is OUT_* below, mirrored by controller/native.py). The Python layer checks the
// inputs before calling and builds the command; it adds no math.

#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/SVD>

#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/multibody/data.hpp>
#include <pinocchio/multibody/model.hpp>

extern "C" {
#include "osqp.h"
}

namespace nb = nanobind;

using Vec = nb::ndarray<const double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using Mat33 = nb::ndarray<const double, nb::shape<3, 3>, nb::c_contig, nb::device::cpu>;
using Out = nb::ndarray<double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;

namespace {

constexpr int NA = 7;        // joints per arm (checked against the model at construction)
constexpr int NARMS = 2 * NA;
constexpr int NQ = 3 + NARMS;  // base x, y, yaw, left arm, right arm

// ---- the output layout of one tick (controller/native.py mirrors it)
constexpr int OUT_QDOT = 0;             // 17
constexpr int OUT_CHI_DOT = 17;         // 6
constexpr int OUT_MANIP = 23;           // |γ_1|, |γ_2|, |γ_v1|, |γ_v2|
constexpr int OUT_ITERS = 27;           // QP 1, QP 2 iterations
constexpr int OUT_ERRORS = 29;          // 12: Δt_wv, Δε_tv, Δp_12, Δε_12
constexpr int OUT_P_WV = 41;            // 3
constexpr int OUT_R_WV = 44;            // 9, row-major
constexpr int OUT_P_TV = 53;            // 3
constexpr int OUT_R_TV = 56;            // 9, row-major
constexpr int OUT_DET = 65;             // det J_1J_1ᵀ, det J_2J_2ᵀ
constexpr int OUT_J = 67;               // 84: J_arms = [J_te1 | J_te2] (6×14, row-major)
constexpr int OUT_T1 = 151;             // 3: t_te1 (torso frame)
constexpr int OUT_T2 = 154;             // 3: t_te2
constexpr int OUT_SIZE = 157;
constexpr int RESET_SIZE = 22;          // p_12 3, R_12 9, χ_0 6, |γ_i(q_0)| 2, |γ_vi(q_0)| 2

// ---- the flag a tick returns (0: both QPs solved at their nominal attempt, no reference clipped)
constexpr int FLAG_QP1_FAILED = 1, FLAG_QP2_FAILED = 2, FLAG_QP1_RECOVERED = 4, FLAG_QP2_RECOVERED = 8,
              FLAG_TASK_CLIPPED = 16, FLAG_REL_CLIPPED = 32;

using M3 = std::array<std::array<double, 3>, 3>;
using V3 = std::array<double, 3>;
using Q4 = std::array<double, 4>;
using Mat6x7 = Eigen::Matrix<double, 6, NA>;
using Mat6 = Eigen::Matrix<double, 6, 6>;

// ------------------------------------------------------------------------------------------- small exact helpers
// Each mirrors the Python function of controller/tick.py of the same name, operation by operation.
M3 matmul3(const M3& A, const M3& B) {
    M3 C;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) C[i][j] = A[i][0] * B[0][j] + A[i][1] * B[1][j] + A[i][2] * B[2][j];
    return C;
}

V3 matvec3(const M3& A, const V3& x) {
    V3 y;
    for (int i = 0; i < 3; i++) y[i] = A[i][0] * x[0] + A[i][1] * x[1] + A[i][2] * x[2];
    return y;
}

Q4 quat_from_elements(double r00, double r01, double r02, double r10, double r11, double r12, double r20, double r21,
                      double r22) {
    double tr = r00 + r11 + r22;
    double w, x, y, z, s;
    if (tr > 0.0) {
        s = 2.0 * std::sqrt(1.0 + tr);
        w = 0.25 * s, x = (r21 - r12) / s, y = (r02 - r20) / s, z = (r10 - r01) / s;
    } else if (r00 > r11 && r00 > r22) {
        s = 2.0 * std::sqrt(1.0 + r00 - r11 - r22);
        w = (r21 - r12) / s, x = 0.25 * s, y = (r01 + r10) / s, z = (r02 + r20) / s;
    } else if (r11 > r22) {
        s = 2.0 * std::sqrt(1.0 + r11 - r00 - r22);
        w = (r02 - r20) / s, x = (r01 + r10) / s, y = 0.25 * s, z = (r12 + r21) / s;
    } else {
        s = 2.0 * std::sqrt(1.0 + r22 - r00 - r11);
        w = (r10 - r01) / s, x = (r02 + r20) / s, y = (r12 + r21) / s, z = 0.25 * s;
    }
    double n = std::sqrt(w * w + x * x + y * y + z * z);
    if (w < 0) n = -n;
    return {w / n, x / n, y / n, z / n};
}

Q4 quat_fast(const M3& r) {
    return quat_from_elements(r[0][0], r[0][1], r[0][2], r[1][0], r[1][1], r[1][2], r[2][0], r[2][1], r[2][2]);
}

Q4 qmul(const Q4& a, const Q4& b) {
    return {a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3], a[0] * b[1] + b[0] * a[1] + a[2] * b[3] - a[3] * b[2],
            a[0] * b[2] + b[0] * a[2] + a[3] * b[1] - a[1] * b[3], a[0] * b[3] + b[0] * a[3] + a[1] * b[2] - a[2] * b[1]};
}

M3 matrix_rows_from_quat(const Q4& Q) {
    double w = Q[0], x = Q[1], y = Q[2], z = Q[3];
    return {{{1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)},
             {2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)},
             {2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)}}};
}

// (Δε, M, *Q short way) of (5)-(6): controller.tick.qerror_rows
void qerror_rows(const Q4& Q, Q4 Qd, V3& err, M3& M, Q4& Qd_out) {
    if (Q[0] * Qd[0] + Q[1] * Qd[1] + Q[2] * Qd[2] + Q[3] * Qd[3] < 0) Qd = {-Qd[0], -Qd[1], -Qd[2], -Qd[3]};
    double e = Q[0], x = Q[1], y = Q[2], z = Q[3];
    double ed = Qd[0], xd = Qd[1], yd = Qd[2], zd = Qd[3];
    err = {e * xd - ed * x - (y * zd - z * yd), e * yd - ed * y - (z * xd - x * zd), e * zd - ed * z - (x * yd - y * xd)};
    M = {{{-0.5 * (xd * x + ed * e - zd * z - yd * y), -0.5 * (xd * y + ed * z + zd * e + yd * x),
           -0.5 * (xd * z - ed * y + zd * x - yd * e)},
          {-0.5 * (yd * x - zd * e - ed * z + xd * y), -0.5 * (yd * y - zd * z + ed * e - xd * x),
           -0.5 * (yd * z + zd * y + ed * x + xd * e)},
          {-0.5 * (zd * x + yd * e + xd * z + ed * y), -0.5 * (zd * y + yd * z - xd * e - ed * x),
           -0.5 * (zd * z - yd * y - xd * x + ed * e)}}};
    Qd_out = Qd;
}

// N *ω, the feed-forward term of (6): controller.tick.qerror_feedforward_times
V3 qerror_feedforward_times(const Q4& Q, Q4 Qd, const V3& w) {
    if (Q[0] * Qd[0] + Q[1] * Qd[1] + Q[2] * Qd[2] + Q[3] * Qd[3] < 0) Qd = {-Qd[0], -Qd[1], -Qd[2], -Qd[3]};
    double e = Q[0], x = Q[1], y = Q[2], z = Q[3];
    double ed = Qd[0], xd = Qd[1], yd = Qd[2], zd = Qd[3];
    const double G[3][3] = {{e, z, -y}, {-z, e, x}, {y, -x, e}};
    const double Gd[3][3] = {{ed, zd, -yd}, {-zd, ed, xd}, {yd, -xd, ed}};
    const double eps[3] = {x, y, z}, epsd[3] = {xd, yd, zd};
    V3 out;
    for (int i = 0; i < 3; i++) {
        double row[3];
        for (int j = 0; j < 3; j++)
            row[j] = 0.5 * (eps[i] * epsd[j] + G[i][0] * Gd[0][j] + G[i][1] * Gd[1][j] + G[i][2] * Gd[2][j]);
        out[i] = row[0] * w[0] + row[1] * w[1] + row[2] * w[2];
    }
    return out;
}

// Python's float modulo (result has the divisor's sign)
double py_mod(double a, double b) {
    double r = std::fmod(a, b);
    if (r != 0.0) {
        if ((b < 0) != (r < 0)) r += b;
    } else {
        r = std::copysign(0.0, b);
    }
    return r;
}

// (b, clipped): the six right-hand sides [linear; angular] of task or relative-pose rows, each half scaled down
// (direction kept) to the norm limit (controller.rows.clip_twist)
bool clip_twist(double b[6], const double limit[2]) {
    const double n_lin = std::sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2]);
    const double n_ang = std::sqrt(b[3] * b[3] + b[4] * b[4] + b[5] * b[5]);
    if (n_lin <= limit[0] && n_ang <= limit[1]) return false;
    const double sl = n_lin > limit[0] ? limit[0] / n_lin : 1.0;
    const double ra = n_ang > limit[1] ? limit[1] / n_ang : 1.0;
    for (int i = 0; i < 3; i++) b[i] = b[i] * sl, b[3 + i] = b[3 + i] * ra;
    return true;
}

// ------------------------------------------------------------------------------------------ per-part timers
// VKCCore.set_profile(true) turns them on (python -m controller.bench --profile); off (the default) each lap is one
// predictable branch. Parts: the Pinocchio pass, the rest of the kinematics (virtual end-effector, VKC, poses), the
// measures (per-arm SVD and the trace contractions of (12)/(14)), the QP rows, each QP's update (vectors and checks),
// factorisation (OSQP's matrix update and KKT refactorisation, or its set-up) and solve (ADMM iterations), the output.
enum Part { P_PINOCCHIO, P_KINEMATICS, P_MEASURES, P_ROWS, P_QP1_UPDATE, P_QP1_FACTOR, P_QP1_SOLVE,
            P_QP2_UPDATE, P_QP2_FACTOR, P_QP2_SOLVE, P_OUTPUT, N_PARTS };
constexpr const char* PART_NAMES[N_PARTS] = {"pinocchio", "kinematics", "measures", "rows", "qp1 update",
                                             "qp1 factorisation", "qp1 solve", "qp2 update", "qp2 factorisation",
                                             "qp2 solve", "output"};

struct Profile {
    using clock = std::chrono::steady_clock;
    bool on = false;
    clock::time_point last;
    double ns[N_PARTS] = {};
    long long ticks = 0;
    void start() {
        if (on) last = clock::now(), ticks++;
    }
    void lap(int part) {  // the time since the last lap (or start) is this part's
        if (!on) return;
        const clock::time_point now = clock::now();
        ns[part] += std::chrono::duration<double, std::nano>(now - last).count();
        last = now;
    }
    void clear() {
        for (double& v : ns) v = 0.0;
        ticks = 0;
    }
};

// ---------------------------------------------------------------------------------------------- OSQP workspace
// controller.qp.QPWorkspace in C: a fixed CSC pattern, set up on the first solve with the data of that tick, then
// update_data_vec / update_data_mat + warm-started solves.
struct QP {
    int n = 0, m = 0;
    std::vector<OSQPInt> Pp, Pi, Ap, Ai;
    std::vector<double> Px, Ax, q, l, u;
    OSQPSettings settings{};
    OSQPSolver* solver = nullptr;
    bool P_changed = true, A_changed = true;
    int iterations = 0;
    std::string status = "ok";          // of the last attempt
    std::string nominal_status = "ok";  // of the last ladder's nominal attempt
    int attempt = 0;                    // the last ladder's successful attempt (0 nominal, k relaxed), −1 none
    std::vector<int> slack;             // slack variables (diagonal P entries), relaxed by the ladder
    std::vector<double> relaxation;     // controller.qp.RELAXATION
    std::vector<double> zeros_n, zeros_m;
    Profile* prof = nullptr;  // the core's timers, and this QP's first part (P_QP1_UPDATE or P_QP2_UPDATE)
    int part = P_QP1_UPDATE;

    QP() { osqp_set_default_settings(&settings); }
    QP(const QP&) = delete;
    QP& operator=(const QP&) = delete;
    ~QP() { reset(); }

    // pattern from per-column row lists (rows ascending), values zero
    void set_A(int rows, const std::vector<std::vector<int>>& columns) {
        m = rows;
        n = static_cast<int>(columns.size());
        Ap.assign(1, 0);
        Ai.clear();
        for (const auto& col : columns) {
            for (int i : col) Ai.push_back(i);
            Ap.push_back(static_cast<OSQPInt>(Ai.size()));
        }
        Ax.assign(Ai.size(), 0.0);
        Pp.resize(n + 1);
        Pi.resize(n);
        for (int j = 0; j <= n; j++) Pp[j] = j;
        for (int j = 0; j < n; j++) Pi[j] = j;
        Px.assign(n, 0.0);
        q.assign(n, 0.0);
        l.assign(m, 0.0);
        u.assign(m, 0.0);
        zeros_n.assign(n, 0.0);
        zeros_m.assign(m, 0.0);
    }

    void reset() {
        if (solver) osqp_cleanup(solver);
        solver = nullptr;
        P_changed = A_changed = true;
        iterations = 0;
    }

    void update_settings() {
        if (solver && osqp_update_settings(solver, &settings) != 0) throw std::runtime_error("OSQP refused the settings");
    }

    // forget the previous solution and the adapted ρ (QPWorkspace.cold_start)
    void cold_start() {
        if (!solver) return;
        osqp_warm_start(solver, zeros_n.data(), zeros_m.data());
        osqp_update_rho(solver, settings.rho);
    }

    // QPWorkspace.solve_with_recovery: nominal, then every slack weight × relaxation[k−1], cold-started
    bool solve_with_recovery(const double*& x) {
        if (capture) capture_data();
        bool ok = solve(x);
        attempt = 0;
        nominal_status = status;
        if (ok) {
            if (capture) capture_answer(true);
            return true;
        }
        int its = iterations;
        if (!slack.empty()) {
            std::vector<double> nominal(slack.size());
            for (size_t i = 0; i < slack.size(); i++) nominal[i] = Px[slack[i]];
            for (size_t k = 0; k < relaxation.size(); k++) {
                for (size_t i = 0; i < slack.size(); i++) Px[slack[i]] = nominal[i] * relaxation[k];
                P_changed = true;
                cold_start();
                ok = solve(x);
                its += iterations;
                if (ok) {
                    attempt = static_cast<int>(k) + 1;
                    break;
                }
            }
            for (size_t i = 0; i < slack.size(); i++) Px[slack[i]] = nominal[i];
            P_changed = true;
        }
        iterations = its;
        if (capture) capture_answer(ok);
        if (!ok) {
            attempt = -1;
            cold_start();
        }
        return ok;
    }

    // ---- test entry point (VKCCore.set_capture / VKCCore.qp_data, controller.native.CompiledBackend.qp_data):
    // with `capture` on, each ladder keeps a copy of the data of its nominal attempt (P, q, A in the fixed CSC
    // pattern, l, u) and the answer (x, y) of the attempt that solved; off (the default), nothing is copied.
    bool capture = false;
    bool captured = false;  // a ladder ran since the last VKCCore.qp_data
    std::vector<double> cap_Px, cap_q, cap_Ax, cap_l, cap_u, cap_x, cap_y;

    void capture_data() {
        cap_Px = Px, cap_q = q, cap_Ax = Ax, cap_l = l, cap_u = u;
        cap_x.clear(), cap_y.clear();
        captured = true;
    }

    void capture_answer(bool ok) {
        if (!ok || !solver) return;
        cap_x.assign(solver->solution->x, solver->solution->x + n);
        cap_y.assign(solver->solution->y, solver->solution->y + m);
    }

    nb::object captured_data() {
        if (!captured) return nb::none();
        captured = false;
        nb::dict d;
        d["P"] = cap_Px, d["q"] = cap_q, d["A"] = cap_Ax, d["l"] = cap_l, d["u"] = cap_u;
        d["A_indices"] = std::vector<long long>(Ai.begin(), Ai.end());
        d["A_indptr"] = std::vector<long long>(Ap.begin(), Ap.end());
        d["x"] = cap_x.empty() ? nb::none() : nb::cast(cap_x);
        d["y"] = cap_y.empty() ? nb::none() : nb::cast(cap_y);
        return d;
    }

    // (ok); x is the solution when ok. status: "ok" or why not (QPWorkspace.solve).
    bool solve(const double*& x) {
        double sum = 0.0;
        bool crossed = false;
        for (int i = 0; i < m; i++) sum += l[i], crossed |= l[i] > u[i];
        for (int i = 0; i < m; i++) sum += u[i];
        for (double v : Ax) sum += v;
        for (double v : Px) sum += v;
        for (double v : q) sum += v;
        if (!std::isfinite(sum) || crossed) {
            iterations = 0;
            status = "invalid QP data (non-finite, or a lower bound above its upper bound)";
            return false;
        }
        prof->lap(part);  // the update: this attempt's checks
        if (!solver) {
            OSQPCscMatrix P, A;
            OSQPCscMatrix_set_data(&P, n, n, n, Px.data(), Pi.data(), Pp.data());
            OSQPCscMatrix_set_data(&A, m, n, static_cast<OSQPInt>(Ax.size()), Ax.data(), Ai.data(), Ap.data());
            OSQPInt flag = osqp_setup(&solver, &P, q.data(), &A, l.data(), u.data(), m, n, &settings);
            if (flag != 0) {
                reset();
                status = "OSQP error: set-up failed with exit flag " + std::to_string(flag);
                return false;
            }
            osqp_update_rho(solver, settings.rho);  // as osqp.OSQP.setup does when rho is given
            P_changed = A_changed = false;
        } else {
            osqp_update_data_vec(solver, q.data(), l.data(), u.data());
            prof->lap(part);
            if (P_changed || A_changed) {
                osqp_update_data_mat(solver, P_changed ? Px.data() : nullptr, nullptr, n,
                                     A_changed ? Ax.data() : nullptr, nullptr, static_cast<OSQPInt>(Ax.size()));
                P_changed = A_changed = false;
            }
        }
        prof->lap(part + 1);  // the factorisation: OSQP's set-up, or its matrix update (KKT refactorisation)
        osqp_solve(solver);
        prof->lap(part + 2);
        iterations = static_cast<int>(solver->info->iter);
        x = solver->solution->x;
        bool finite = true;
        double s = 0.0;
        for (int i = 0; i < n; i++) s += x[i];
        finite = std::isfinite(s);
        if (solver->info->status_val == OSQP_SOLVED && finite) {
            status = "ok";
            return true;
        }
        status = solver->info->status;
        if (status == "solved") status = "non-finite solution";
        osqp_warm_start(solver, zeros_n.data(), zeros_m.data());
        return false;
    }
};

void apply_settings(OSQPSettings& s, nb::dict d) {
    for (auto [key, value] : d) {
        std::string k = nb::cast<std::string>(key);
        if (k == "eps_abs") s.eps_abs = nb::cast<double>(value);
        else if (k == "eps_rel") s.eps_rel = nb::cast<double>(value);
        else if (k == "eps_prim_inf") s.eps_prim_inf = nb::cast<double>(value);
        else if (k == "eps_dual_inf") s.eps_dual_inf = nb::cast<double>(value);
        else if (k == "max_iter") s.max_iter = nb::cast<int>(value);
        else if (k == "rho") s.rho = nb::cast<double>(value);
        else if (k == "sigma") s.sigma = nb::cast<double>(value);
        else if (k == "alpha") s.alpha = nb::cast<double>(value);
        else if (k == "polishing") s.polishing = nb::cast<bool>(value);
        else if (k == "warm_starting") s.warm_starting = nb::cast<bool>(value);
        else if (k == "verbose") s.verbose = nb::cast<bool>(value);
        else if (k == "check_termination") s.check_termination = nb::cast<int>(value);
        else if (k == "scaling") s.scaling = nb::cast<int>(value);
        else if (k == "adaptive_rho") s.adaptive_rho = nb::cast<bool>(value);
        else if (k == "adaptive_rho_interval") s.adaptive_rho_interval = nb::cast<int>(value);
        else if (k == "adaptive_rho_tolerance") s.adaptive_rho_tolerance = nb::cast<double>(value);
        else if (k == "scaled_termination") s.scaled_termination = nb::cast<bool>(value);
        else throw nb::value_error(("unknown OSQP setting " + k).c_str());
    }
}

// --------------------------------------------------------------------------------------------------- the tick
struct TickState {
    Eigen::Matrix<double, 12, NARMS> Jbd;  // blockdiag(J_te1, J_te2), rows [v_1; ω_1; v_2; ω_2]
    Mat6x7 J1, J2;                           // each arm's torso-relative Jacobian (its own columns)
    Mat6x7 G1, G2;                           // |γ_i| (J_iJ_iᵀ)⁻¹J_i = U diag(p) Vᵀ per arm (finite when singular)
    double gamma1 = 0, gamma2 = 0;           // |γ_i| of (12): Π σ
    double det1 = 0, det2 = 0;               // det J_iJ_iᵀ = |γ_i|²
    M3 R1, R2, Rv, R_wt;
    V3 t1, t2, tv, p12, p_wt, p_wv;
    Q4 Q1, Q12, Q_tv;
    double chi[6];
    M3 J_ang;
    double det_tv2 = 0;
    double x = 0, y = 0, cy = 1, sy = 0;
};

struct Config {
    double kt = 1, ko = 1, krt = 10, kro = 10;
    bool feedforward = false;
    double base_weight[3], vkc_weight[6], qp1_slack = 1e4, posture_gain = 0;
    double joint_weight = 1, vkc_slack = 1e4, rel_slack = 1e6, manip_gain = 1;
    double damping[6], vkc_limit[6];
    double vel_scale = 1, margin = 0.02, pos_gain = 5, fallback = 0.5;
    double twist_limit[2] = {10, 10};
    bool paper_scaling = false;  // manipulability_gain_scaling == "paper"
};

template <typename T>
void read_vec(nb::dict d, const char* key, T* out, int n) {
    nb::object v = d[key];
    for (int i = 0; i < n; i++) out[i] = nb::cast<double>(v[nb::int_(i)]);
}

class VKCCore {
  public:
    // The arm model: joint i (1-based, Pinocchio order) has parent, type code, axis and placement (R row-major, p);
    // frames: the two tool frames' parent joint and placement. T_bt: torso in the base (R row-major, p).
    VKCCore(nb::ndarray<const int, nb::ndim<1>, nb::c_contig> parents, nb::ndarray<const int, nb::ndim<1>, nb::c_contig> types,
            nb::ndarray<const double, nb::ndim<2>, nb::c_contig> axes,
            nb::ndarray<const double, nb::ndim<2>, nb::c_contig> placements,
            nb::ndarray<const int, nb::ndim<1>, nb::c_contig> frame_parents,
            nb::ndarray<const double, nb::ndim<2>, nb::c_contig> frame_placements,
            nb::ndarray<const int, nb::ndim<1>, nb::c_contig> arm_q, nb::ndarray<const int, nb::ndim<1>, nb::c_contig> arm_v,
            nb::ndarray<const double, nb::ndim<1>, nb::c_contig> T_bt, nb::ndarray<const double, nb::ndim<1>, nb::c_contig> q_lower,
            nb::ndarray<const double, nb::ndim<1>, nb::c_contig> q_upper,
            nb::ndarray<const double, nb::ndim<1>, nb::c_contig> v_max) {
        const size_t nj = parents.shape(0);
        if (types.shape(0) != nj || axes.shape(0) != nj || placements.shape(0) != nj || axes.shape(1) != 3 ||
            placements.shape(1) != 12)
            throw nb::value_error("joint arrays of inconsistent sizes");
        for (size_t k = 0; k < nj; k++) {
            const double* P = &placements(k, 0);
            pinocchio::SE3 M(se3_rotation(P), Eigen::Vector3d(P[9], P[10], P[11]));
            Eigen::Vector3d axis(axes(k, 0), axes(k, 1), axes(k, 2));
            const std::string name = "joint_" + std::to_string(k + 1);
            const auto parent = static_cast<pinocchio::JointIndex>(parents(k));
            switch (types(k)) {
                case 0: model_.addJoint(parent, pinocchio::JointModelRX(), M, name); break;
                case 1: model_.addJoint(parent, pinocchio::JointModelRY(), M, name); break;
                case 2: model_.addJoint(parent, pinocchio::JointModelRZ(), M, name); break;
                case 3: model_.addJoint(parent, pinocchio::JointModelRevoluteUnaligned(axis), M, name); break;
                case 4: model_.addJoint(parent, pinocchio::JointModelPX(), M, name); break;
                case 5: model_.addJoint(parent, pinocchio::JointModelPY(), M, name); break;
                case 6: model_.addJoint(parent, pinocchio::JointModelPZ(), M, name); break;
                case 7: model_.addJoint(parent, pinocchio::JointModelPrismaticUnaligned(axis), M, name); break;
                default: throw nb::value_error("unsupported joint type code");
            }
        }
        if (model_.nq != NARMS || model_.nv != NARMS)
            throw nb::value_error("the compiled core supports two 7-joint arms (14 one-dof joints)");
        if (frame_parents.shape(0) != 2 || frame_placements.shape(0) != 2 || frame_placements.shape(1) != 12)
            throw nb::value_error("two tool frames expected");
        for (int f = 0; f < 2; f++) {
            const double* P = &frame_placements(f, 0);
            pinocchio::SE3 M(se3_rotation(P), Eigen::Vector3d(P[9], P[10], P[11]));
            const auto parent = static_cast<pinocchio::JointIndex>(frame_parents(f));
            fid_[f] = model_.addFrame(pinocchio::Frame("tool_" + std::to_string(f + 1), parent, M, pinocchio::OP_FRAME));
        }
        data_ = pinocchio::Data(model_);
        qa_ = Eigen::VectorXd::Zero(model_.nq);
        if (arm_q.shape(0) != NARMS || arm_v.shape(0) != NARMS) throw nb::value_error("arm index arrays of 14 expected");
        for (int i = 0; i < NARMS; i++) arm_q_[i] = arm_q(i), arm_v_[i] = arm_v(i);
        if (T_bt.shape(0) != 12) throw nb::value_error("T_bt: 12 numbers (R row-major, p)");
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++) R_bt_[i][j] = T_bt(3 * i + j);
        p_bt_ = {T_bt(9), T_bt(10), T_bt(11)};
        rotated_torso_ = false;
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++) rotated_torso_ |= R_bt_[i][j] != (i == j ? 1.0 : 0.0);
        if (q_lower.shape(0) != NARMS || q_upper.shape(0) != NARMS || v_max.shape(0) != NQ)
            throw nb::value_error("limits: 14 arm position limits and 17 velocity limits expected");
        for (int i = 0; i < NARMS; i++) q_lo_[i] = q_lower(i), q_hi_[i] = q_upper(i);
        for (int i = 0; i < NQ; i++) v_max_[i] = v_max(i);
        build_qp1_pattern();
        build_qp2_pattern();
        qp1_.prof = qp2_.prof = qpm_.prof = &prof_;
        qp2_.part = P_QP2_UPDATE;
    }

    // A differential-drive base (the model's vkc_base_type, controller.controller_base): QP 1's and the master-slave
    // QP's base variables become u_b = (v_forward, v_sideways, ψ̇) in base axes, v_sideways bounded by 0, and two
    // more rows bound the wheels' rim speeds, |v_forward ± ψ̇ b/2| ≤ r ω_max. radius r [m], separation b [m] and
    // velocity limit ω_max [rad/s] come from the model (RobotDescription). Call before set_master and set_config.
    void set_differential_base(double radius, double separation, double velocity_limit) {
        if (configured_ || master_) throw std::runtime_error("VKCCore: set_differential_base before set_master/set_config");
        if (!(radius > 0.0 && separation > 0.0 && velocity_limit > 0.0) || !std::isfinite(radius) ||
            !std::isfinite(separation) || !std::isfinite(velocity_limit))
            throw nb::value_error("the wheel radius, separation and velocity limit must be positive finite numbers");
        differential_ = true;
        wheel_radius_ = radius;
        wheel_velocity_limit_ = velocity_limit;
        half_track_ = 0.5 * separation;  // b/2
        build_qp1_pattern();
    }

    void set_settings(nb::dict settings) {
        apply_settings(qp1_.settings, settings);
        apply_settings(qp2_.settings, settings);
        apply_settings(qpm_.settings, settings);
        qp1_.update_settings();
        qp2_.update_settings();
        qpm_.update_settings();
    }

    void set_config(nb::dict d) {
        Config& c = c_;
        c.kt = nb::cast<double>(d["gain_translation"]);
        c.ko = nb::cast<double>(d["gain_orientation"]);
        c.krt = nb::cast<double>(d["gain_relative_translation"]);
        c.kro = nb::cast<double>(d["gain_relative_orientation"]);
        c.feedforward = nb::cast<bool>(d["feedforward"]);
        read_vec(d, "base_weight", c.base_weight, 3);
        read_vec(d, "vkc_weight", c.vkc_weight, 6);
        c.qp1_slack = nb::cast<double>(d["qp1_slack_weight"]);
        c.posture_gain = nb::cast<double>(d["vkc_posture_gain"]);
        c.joint_weight = nb::cast<double>(d["joint_velocity_weight"]);
        c.vkc_slack = nb::cast<double>(d["vkc_slack_weight"]);
        c.rel_slack = nb::cast<double>(d["relative_slack_weight"]);
        c.manip_gain = nb::cast<double>(d["manipulability_gain"]);
        read_vec(d, "admittance_damping", c.damping, 6);
        read_vec(d, "vkc_velocity_limit", c.vkc_limit, 6);
        c.vel_scale = nb::cast<double>(d["velocity_limit_scale"]);
        c.margin = nb::cast<double>(d["position_limit_margin"]);
        c.pos_gain = nb::cast<double>(d["position_limit_gain"]);
        c.fallback = nb::cast<double>(d["fallback_scale"]);
        read_vec(d, "reference_twist_limit", c.twist_limit, 2);
        const std::string scaling = nb::cast<std::string>(d["manipulability_gain_scaling"]);
        if (scaling != "paper" && scaling != "reset")
            throw nb::value_error(("unknown manipulability_gain_scaling " + scaling).c_str());
        c.paper_scaling = scaling == "paper";
        // _write_weights
        for (int i = 0; i < 3; i++) qp1_.Px[i] = 2.0 * c.base_weight[i];
        for (int i = 0; i < 6; i++) qp1_.Px[3 + i] = 2.0 * c.vkc_weight[i];
        for (int i = 0; i < 6; i++) qp1_.Px[9 + i] = 2.0 * c.qp1_slack;
        qp1_.P_changed = true;
        for (int i = 0; i < 14; i++) qp2_.Px[i] = 2.0 * c.joint_weight;
        for (int i = 0; i < 12; i++) qp2_.Px[14 + i] = 2.0 * c.vkc_slack;
        for (int i = 0; i < 6; i++) qp2_.Px[26 + i] = 2.0 * c.rel_slack;
        qp2_.P_changed = true;
        if (master_) {
            for (int i = 0; i < 3; i++) qpm_.Px[i] = 2.0 * c.base_weight[i];
            for (int i = 0; i < NARMS; i++) qpm_.Px[3 + i] = 2.0 * c.joint_weight;
            for (int i = 0; i < 6; i++) qpm_.Px[NQ + i] = 2.0 * c.qp1_slack;
            for (int i = 0; i < 6; i++) qpm_.Px[NQ + 6 + i] = 2.0 * c.rel_slack;
            qpm_.P_changed = true;
        }
        for (int i = 0; i < 6; i++) posture_scale_[i] = -2.0 * c.posture_gain * c.vkc_weight[i];
        if (c.posture_gain == 0.0)
            for (int i = 3; i < 9; i++) qp1_.q[i] = 0.0;
        // _scale_limits
        for (int i = 0; i < 3; i++) base_max_[i] = v_max_[i] * c.vel_scale;
        if (differential_) {
            base_max_[1] = 0.0;  // bounds in base axes: forward, sideways (none), yaw
            rim_max_ = wheel_radius_ * wheel_velocity_limit_ * c.vel_scale;  // r ω_max [m/s]
        }
        for (int i = 0; i < NARMS; i++) arm_v_max_[i] = v_max_[3 + i] * c.vel_scale;
        for (int i = 0; i < NARMS; i++) {
            lim_up_[i] = q_hi_[i] - c.margin;
            lim_dn_[i] = q_lo_[i] + c.margin;
        }
        // constant bounds of QP 1
        for (int i = 0; i < 3; i++) qp1_.l[6 + i] = -base_max_[i], qp1_.u[6 + i] = base_max_[i];
        for (int i = 0; i < 6; i++) qp1_.l[9 + i] = -c.vkc_limit[i], qp1_.u[9 + i] = c.vkc_limit[i];
        if (differential_)
            for (int i = 15; i < 17; i++) qp1_.l[i] = -rim_max_, qp1_.u[i] = rim_max_;
        configured_ = true;
    }

    // reset(q0): measure and hold the relative pose and χ_0 at q0, clear the last command and the solvers.
    // out: p_12 (3), R_12 (9, row-major), χ_0 (6).
    void reset(nb::ndarray<const double, nb::ndim<1>, nb::c_contig> q, nb::ndarray<double, nb::ndim<1>, nb::c_contig> out) {
        check_len(q, NQ, "q");
        check_len(out, RESET_SIZE, "out");
        const bool timing = prof_.on;  // a reset is not a tick
        prof_.on = false;
        compute(q.data());
        prof_.on = timing;
        const TickState& t = t_;
        double R12[9];
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++)  // R_te1ᵀ R_te2
                R12[3 * i + j] = t.R1[0][i] * t.R2[0][j] + t.R1[1][i] * t.R2[1][j] + t.R1[2][i] * t.R2[2][j];
        set_relative_values(t.p12.data(), R12);
        for (int i = 0; i < 6; i++) chi0_[i] = t.chi[i];
        gamma0_[0] = t.gamma1, gamma0_[1] = t.gamma2;
        gamma_v0_[0] = t.det1 / t.det_tv2, gamma_v0_[1] = t.det2 / t.det_tv2;
        has_chi0_ = true;
        for (double& v : last_qdot_) v = 0.0;
        for (double& v : last_chi_dot_) v = 0.0;
        qp1_.reset();
        qp2_.reset();
        qpm_.reset();
        double* o = out.data();
        for (int i = 0; i < 3; i++) o[i] = t.p12[i];
        for (int i = 0; i < 9; i++) o[3 + i] = R12[i];
        for (int i = 0; i < 6; i++) o[12 + i] = chi0_[i];
        for (int i = 0; i < 2; i++) o[18 + i] = gamma0_[i], o[20 + i] = gamma_v0_[i];
    }

    void set_relative(nb::ndarray<const double, nb::ndim<1>, nb::c_contig> p, nb::ndarray<const double, nb::ndim<1>, nb::c_contig> R) {
        check_len(p, 3, "p_e1e2");
        check_len(R, 9, "R_e1e2");
        set_relative_values(p.data(), R.data());
    }

    // χ_0 given (the VKC at the configuration the controller first saw, when a task brought its own relative pose)
    // with the arms' measures there, |γ_i(q_0)| and |γ_vi(q_0)| (the "reset" gain scaling)
    void set_chi0(Vec chi0, Vec gamma0, Vec gamma_v0) {
        check_len(chi0, 6, "chi0");
        check_len(gamma0, 2, "gamma0");
        check_len(gamma_v0, 2, "gamma_v0");
        for (int i = 0; i < 6; i++) chi0_[i] = chi0(i);
        for (int i = 0; i < 2; i++) gamma0_[i] = gamma0(i), gamma_v0_[i] = gamma_v0(i);
        has_chi0_ = true;
    }

    // controller.qp.RELAXATION and controller.controller_base.GAMMA_FLOOR (one source each, given once)
    void set_constants(nb::ndarray<const double, nb::ndim<1>, nb::c_contig> relaxation, double gamma_floor,
                       double vkc_det_floor) {
        qp1_.relaxation.assign(relaxation.data(), relaxation.data() + relaxation.shape(0));
        qp2_.relaxation = qpm_.relaxation = qp1_.relaxation;
        gamma_floor_ = gamma_floor;
        vkc_det_floor_ = vkc_det_floor;
    }

    int attempt(int qp) const { return master_ ? qpm_.attempt : qp == 1 ? qp1_.attempt : qp2_.attempt; }

    // One tick with a PoseTask (p_wv, R_tv, v_wv, ω_tv). Returns 0 (both QPs solved), 1 (QP 1 failed) or
    // 2 (QP 2 failed); out: the OUT_* layout.
    int step_pose(Vec q, Vec p_wv, Mat33 R_tv, Vec v_wv, Vec omega_tv, double dt, Out out) {
        check_len(q, NQ, "q");
        check_len(p_wv, 3, "p_wv");
        check_len(v_wv, 3, "v_wv");
        check_len(omega_tv, 3, "omega_tv");
        check_len(out, OUT_SIZE, "out");
        double task[18];
        for (int i = 0; i < 3; i++) {
            task[i] = p_wv(i), task[12 + i] = v_wv(i), task[15 + i] = omega_tv(i);
            for (int j = 0; j < 3; j++) task[3 + 3 * i + j] = R_tv(i, j);
        }
        const double* qd = q.data();
        double* o = out.data();
        nb::gil_scoped_release release;  // pure C++ from here: no Python object is touched
        return step(qd, 0, task, dt, o);
    }

    // One tick with a VelocityTask (kind 1, V_bv) or an AdmittanceTask (kind 2, h_v); see step_pose.
    int step_twist(Vec q, int kind, Vec twist, double dt, Out out) {
        check_len(q, NQ, "q");
        check_len(twist, 6, "twist");
        check_len(out, OUT_SIZE, "out");
        if (kind != 1 && kind != 2) throw nb::value_error("kind: 1 (VelocityTask) or 2 (AdmittanceTask)");
        const double *qd = q.data(), *td = twist.data();
        double* o = out.data();
        nb::gil_scoped_release release;  // pure C++ from here: no Python object is touched
        return step(qd, kind, td, dt, o);
    }

    // Make this core the master-slave controller's (Table 3, controller/master_slave.py) with master arm 1 (left) or
    // 2 (right): one QP over [q̇_b 3, q̇_1 7, q̇_2 7, ν_task 6, ν_rel 6]. Call before set_config.
    void set_master(int arm) {
        if (arm != 1 && arm != 2) throw nb::value_error("master arm: 1 (left) or 2 (right)");
        master_ = arm;
        // rows 0-5 task over the base and master columns (| −I slack), 6-11 relative over the arms (| −I slack),
        // 12-28 bounds on q̇_b and the arms; a differential base: 29-30 its wheels' speed limits over (v_forward, ψ̇)
        std::vector<std::vector<int>> cols;
        for (int j = 0; j < NQ; j++) {
            const bool master_col = j < 3 || (arm == 1 ? j < 3 + NA : j >= 3 + NA);
            std::vector<int> col;
            if (master_col)
                for (int i = 0; i < 6; i++) col.push_back(i);
            if (j >= 3)
                for (int i = 6; i < 12; i++) col.push_back(i);
            col.push_back(12 + j);
            if (differential_ && (j == 0 || j == 2)) col.push_back(NQ + 12), col.push_back(NQ + 13);
            cols.push_back(col);
        }
        for (int j = 0; j < 12; j++) cols.push_back({j});
        qpm_.set_A(differential_ ? NQ + 14 : NQ + 12, cols);
        qpm_.slack.clear();
        for (int j = NQ; j < NQ + 12; j++) qpm_.slack.push_back(j);
        qpm_.relaxation = qp1_.relaxation;
        qpm_.settings = qp1_.settings;
        // data positions of the entries the tick writes, and the constant ones
        ms_task_pos_.assign(6 * (3 + NA), -1);
        ms_rel_pos_.assign(6 * NARMS, -1);
        int k = 0;
        for (int j = 0; j < NQ; j++) {
            for (int r = qpm_.Ap[j]; r < qpm_.Ap[j + 1]; r++, k++) {
                const int i = qpm_.Ai[r];
                if (i < 6) {
                    const int mc = j < 3 ? j : 3 + (j - 3) % NA;  // column of J_v (base 0-2, master arm 3-9)
                    ms_task_pos_[6 * mc + i] = k;
                } else if (i < 12) {
                    ms_rel_pos_[6 * (j - 3) + (i - 6)] = k;
                } else if (i < NQ + 12) {
                    qpm_.Ax[k] = 1.0;
                } else {
                    qpm_.Ax[k] = wheel_entry(i - NQ - 12, j);
                }
            }
        }
        for (int j = 0; j < 12; j++) qpm_.Ax[k + j] = -1.0;
    }

    int step(const double* q, int kind, const double* task, double dt, double* out) {
        if (!configured_ || !has_relative_ || !has_chi0_) throw std::runtime_error("VKCCore: reset first");
        prof_.start();
        if (master_) return step_master_slave(q, kind, task, dt, out);
        const Config& c = c_;
        compute(q);
        const TickState& t = t_;
        double errs[12];

        // ---- QP 1 task rows (vkc_task_rows)
        double A[6][9];
        double b[6];
        for (int k = 0; k < 6; k++) errs[k] = 0.0;
        if (kind == 0) {
            C_rows(A);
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
            const M3& R_bt = R_bt_;
            M3 RJ = matmul3(R_bt, t.J_ang);
            const double rows[6][9] = {
                {cc, s, cc * c02 + s * c12, R_bt[0][0], R_bt[0][1], R_bt[0][2], 0.0, 0.0, 0.0},
                {-s, cc, cc * c12 - s * c02, R_bt[1][0], R_bt[1][1], R_bt[1][2], 0.0, 0.0, 0.0},
                {0.0, 0.0, 0.0, R_bt[2][0], R_bt[2][1], R_bt[2][2], 0.0, 0.0, 0.0},
                {0.0, 0.0, 0.0, 0.0, 0.0, 0.0, RJ[0][0], RJ[0][1], RJ[0][2]},
                {0.0, 0.0, 0.0, 0.0, 0.0, 0.0, RJ[1][0], RJ[1][1], RJ[1][2]},
                {0.0, 0.0, 1.0, 0.0, 0.0, 0.0, RJ[2][0], RJ[2][1], RJ[2][2]}};
            std::memcpy(A, rows, sizeof(A));
            for (int i = 0; i < 6; i++) b[i] = task[i];
        } else {
            double V[6];
            for (int i = 0; i < 6; i++) V[i] = task[i] / c.damping[i];
            M3 R_wv = matmul3(t.R_wt, t.Rv);
            V3 v1 = matvec3(R_wv, {V[0], V[1], V[2]}), v2 = matvec3(R_wv, {V[3], V[4], V[5]});
            for (int i = 0; i < 3; i++) b[i] = v1[i], b[3 + i] = v2[i];
            C_rows(A);
        }
        if (differential_) base_columns_to_base_axes(A);
        const bool clipped_task = clip_twist(b, c.twist_limit);
        // write into QP 1: column j holds rows 0-5 (task), 6+j (bound), then (differential, columns 0 and 2) 15-16
        for (int j = 0; j < 9; j++)
            for (int i = 0; i < 6; i++) qp1_.Ax[task1_pos_[6 * j + i]] = A[i][j];
        qp1_.A_changed = true;
        for (int i = 0; i < 6; i++) qp1_.l[i] = qp1_.u[i] = b[i];
        if (c.posture_gain > 0.0) {
            double d[6];
            for (int i = 0; i < 6; i++) d[i] = chi0_[i] - t.chi[i];
            for (int i = 3; i < 6; i++) d[i] = py_mod(d[i] + M_PI, TWO_PI) - M_PI;
            for (int i = 0; i < 6; i++) qp1_.q[3 + i] = posture_scale_[i] * d[i];
        }
        // joint bounds (JointVelocityBounds) into QP 2's rows 18-31
        double lo[NARMS], hi[NARMS];
        joint_bounds(q + 3, dt, lo, hi);
        for (int i = 0; i < NARMS; i++) qp2_.l[18 + i] = lo[i], qp2_.u[18 + i] = hi[i];
        // relative rows (9-10)
        double A_rel[6][NARMS], b_rel[6];
        relative_rows(A_rel, b_rel, errs + 6);
        const bool clipped_rel = clip_twist(b_rel, c.twist_limit);
        double d1 = t.det1, d2 = t.det2;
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
            for (int i = 0; i < NQ; i++) last_qdot_[i] = out[OUT_QDOT + i];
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
        if (differential_)
            differential_command(x1, qdot_b);
        else
            for (int i = 0; i < 3; i++) qdot_b[i] = std::min(std::max(x1[i], -base_max_[i]), base_max_[i]);
        for (int i = 0; i < 6; i++) chi_dot[i] = std::min(std::max(x1[3 + i], -c.vkc_limit[i]), c.vkc_limit[i]);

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
        // column j: its arm's six VKC rows, the six relative rows, its bound
        for (int j = 0; j < NARMS; j++) {
            double* col = &qp2_.Ax[13 * j];
            for (int i = 0; i < 6; i++) col[i] = j < NA ? t.J1(i, j) : t.J2(i, j - NA);
            for (int i = 0; i < 6; i++) col[6 + i] = A_rel[i][j];
        }
        qp2_.A_changed = true;
        for (int i = 0; i < 18; i++) qp2_.l[i] = qp2_.u[i] = rows[i];
        prof_.lap(P_ROWS);
        // (14): ∂γ_vi/∂q = 2 γ_vi g_i, weight λ
        double g[NARMS];
        trace_contraction(t.J1, t.G1, g);
        trace_contraction(t.J2, t.G2, g + NA);
        double k1, k2;
        gradient_coefficients(k1, k2);
        for (int i = 0; i < NA; i++) qp2_.q[i] = g[i] * k1;
        for (int i = 0; i < NA; i++) qp2_.q[NA + i] = g[NA + i] * k2;
        prof_.lap(P_MEASURES);
        const double* x2;
        if (!qp2_.solve_with_recovery(x2)) {
            fallback(lo, hi, out);
            return finish(FLAG_QP2_FAILED | (qp1_.attempt > 0 ? FLAG_QP1_RECOVERED : 0));
        }
        for (int i = 0; i < 3; i++) out[OUT_QDOT + i] = qdot_b[i];
        for (int i = 0; i < NARMS; i++) out[OUT_QDOT + 3 + i] = std::min(std::max(x2[i], lo[i]), hi[i]);
        for (int i = 0; i < 6; i++) out[OUT_CHI_DOT + i] = chi_dot[i];
        return finish((qp1_.attempt > 0 ? FLAG_QP1_RECOVERED : 0) | (qp2_.attempt > 0 ? FLAG_QP2_RECOVERED : 0) |
                      (clipped_task ? FLAG_TASK_CLIPPED : 0) | (clipped_rel ? FLAG_REL_CLIPPED : 0));
    }

    // the status the last ladder of QP `qp` reported (its nominal attempt's, "ok" when that solved)
    std::string status(int qp) const {
        return master_ ? qpm_.nominal_status : qp == 1 ? qp1_.nominal_status : qp2_.nominal_status;
    }

    // ---- test entry point: the QP data of the last tick (tests/test_native.py; controller.native.qp_data).
    // set_capture(true): from the next tick on, every QP ladder keeps a copy of its nominal attempt's data and
    // of the answer that solved it (QP::capture_data); the normal tick, capture off, copies nothing.
    void set_capture(bool on) { qp1_.capture = qp2_.capture = qpm_.capture = on; }

    // ---- the per-part timers (Profile; python -m controller.bench --profile): set_profile(on) clears them;
    // profile() is {part: total ns since then, "ticks": ticks timed}
    void set_profile(bool on) {
        prof_.on = on;
        prof_.clear();
    }

    nb::dict profile() const {
        nb::dict d;
        for (int i = 0; i < N_PARTS; i++) d[PART_NAMES[i]] = prof_.ns[i];
        d["ticks"] = prof_.ticks;
        return d;
    }

    // {"qp1", "qp2": {P, q, A (CSC data), A_indices, A_indptr, l, u, x, y} of each QP that ran since the last
    // call, else None (the master-slave controller's one QP is "qp1"); "gradient": |γ_i| g_i of both arms (14,
    // TickKinematics.scaled_trace_contractions) and, for the VKC controller, "gradient_coefficients" (c_1, c_2)
    // of (14) (ControllerBase._gradient_coefficients), both from the last tick's state}. Consumes the captures.
    nb::dict qp_data() {
        nb::dict d;
        d["qp1"] = master_ ? qpm_.captured_data() : qp1_.captured_data();
        d["qp2"] = master_ ? nb::none() : qp2_.captured_data();
        std::vector<double> g(NARMS);
        trace_contraction(t_.J1, t_.G1, g.data());
        trace_contraction(t_.J2, t_.G2, g.data() + NA);
        d["gradient"] = g;
        if (master_) {
            d["gradient_coefficients"] = nb::none();
        } else {
            double k1, k2;
            gradient_coefficients(k1, k2);
            d["gradient_coefficients"] = std::vector<double>{k1, k2};
        }
        return d;
    }

  private:
    static constexpr double TWO_PI = 2.0 * M_PI;
    pinocchio::Model model_;
    pinocchio::Data data_;
    pinocchio::FrameIndex fid_[2];
    Eigen::VectorXd qa_;
    int arm_q_[NARMS], arm_v_[NARMS];
    M3 R_bt_;
    V3 p_bt_;
    bool rotated_torso_ = false;
    double q_lo_[NARMS], q_hi_[NARMS], v_max_[NQ];
    Config c_;
    bool configured_ = false;
    double base_max_[3], arm_v_max_[NARMS], lim_up_[NARMS], lim_dn_[NARMS], posture_scale_[6];
    bool differential_ = false;  // set_differential_base
    double wheel_radius_ = 0, wheel_velocity_limit_ = 0, half_track_ = 0, rim_max_ = 0;  // r, ω_max, b/2, r ω_max
    std::vector<int> task1_pos_;  // data positions of QP 1's task block, entry (i, j) at 6 j + i
    QP qp1_, qp2_, qpm_;  // the VKC controller's two QPs; the master-slave controller's one
    int master_ = 0;      // 0: the VKC controller; 1, 2: the master-slave controller with this master arm
    std::vector<int> ms_task_pos_, ms_rel_pos_;
    TickState t_;
    Profile prof_;
    double rel_p_[3];
    Q4 rel_Q_;
    bool has_relative_ = false;
    double chi0_[6];
    double gamma0_[2] = {1, 1}, gamma_v0_[2] = {1, 1};
    double gamma_floor_ = 1e-6;
    double vkc_det_floor_ = 0.25;
    bool has_chi0_ = false;
    double last_qdot_[NQ] = {};
    double last_chi_dot_[6] = {};
    Eigen::Matrix<double, 6, Eigen::Dynamic> Jf_[2];

    template <typename A>
    static void check_len(const A& a, size_t n, const char* name) {
        if (a.shape(0) != n) throw nb::value_error((std::string(name) + ": wrong length").c_str());
    }

    static Eigen::Matrix3d se3_rotation(const double* P) {
        Eigen::Matrix3d R;
        R << P[0], P[1], P[2], P[3], P[4], P[5], P[6], P[7], P[8];
        return R;
    }

    void set_relative_values(const double* p, const double* R) {
        for (int i = 0; i < 3; i++) rel_p_[i] = p[i];
        rel_Q_ = quat_from_elements(R[0], R[1], R[2], R[3], R[4], R[5], R[6], R[7], R[8]);
        has_relative_ = true;
    }

    // the wheel row r (0: v + ψ̇ b/2, 1: v − ψ̇ b/2) entry of base column j (0: v_forward, 2: ψ̇)
    double wheel_entry(int r, int j) const { return j == 0 ? 1.0 : (r == 0 ? half_track_ : -half_track_); }

    void build_qp1_pattern() {
        // QP 1 over [q̇_b 3, χ̇ 6, ν 6]: rows 0-5 task (| −I slack), rows 6-14 bounds on q̇_b, χ̇; a differential base
        // adds rows 15-16 over (v_forward, ψ̇), its wheels' speed limits (controller.vkc_controller)
        std::vector<std::vector<int>> cols1;
        for (int j = 0; j < 9; j++) {
            std::vector<int> col = {0, 1, 2, 3, 4, 5, 6 + j};
            if (differential_ && (j == 0 || j == 2)) col.push_back(15), col.push_back(16);
            cols1.push_back(col);
        }
        for (int j = 0; j < 6; j++) cols1.push_back({j});
        qp1_.set_A(differential_ ? 17 : 15, cols1);
        task1_pos_.assign(6 * 9, -1);
        for (int j = 0; j < 9; j++)
            for (int k = qp1_.Ap[j]; k < qp1_.Ap[j + 1]; k++) {
                const int i = static_cast<int>(qp1_.Ai[k]);
                if (i < 6) task1_pos_[6 * j + i] = k;
                else if (i < 15) qp1_.Ax[k] = 1.0;
                else qp1_.Ax[k] = wheel_entry(i - 15, j);
            }
        for (int j = 0; j < 6; j++) qp1_.Ax[qp1_.Ap[9 + j]] = -1.0;
        qp1_.slack.clear();
        for (int j = 9; j < 15; j++) qp1_.slack.push_back(j);  // P is diagonal: data index = variable
    }

    void build_qp2_pattern() {
        // QP 2 over [q̇_1 7, q̇_2 7, ν_vkc 12, ν_rel 6]: rows 0-11 VKC (8), 12-17 relative, 18-31 joint bounds
        std::vector<std::vector<int>> cols2;
        for (int j = 0; j < NARMS; j++) {
            std::vector<int> col;
            for (int i = 0; i < 6; i++) col.push_back(j < NA ? i : 6 + i);
            for (int i = 12; i < 18; i++) col.push_back(i);
            col.push_back(18 + j);
            cols2.push_back(col);
        }
        for (int j = 0; j < 12; j++) cols2.push_back({j});
        for (int j = 0; j < 6; j++) cols2.push_back({12 + j});
        qp2_.set_A(32, cols2);
        for (int j = 0; j < NARMS; j++) qp2_.Ax[13 * j + 12] = 1.0;
        for (int j = 0; j < 18; j++) qp2_.Ax[13 * NARMS + j] = -1.0;
        for (int j = NARMS; j < NARMS + 18; j++) qp2_.slack.push_back(j);
    }

    // controller.tick.TickKinematics.compute
    void compute(const double* q) {
        TickState& t = t_;
        for (int i = 0; i < NARMS; i++) qa_[arm_q_[i]] = q[3 + i];
        pinocchio::computeJointJacobians(model_, data_, qa_);
        for (int f = 0; f < 2; f++) {
            Jf_[f].setZero(6, model_.nv);
            pinocchio::updateFramePlacement(model_, data_, fid_[f]);
            pinocchio::getFrameJacobian(model_, data_, fid_[f], pinocchio::LOCAL_WORLD_ALIGNED, Jf_[f]);
        }
        prof_.lap(P_PINOCCHIO);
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
            t1[i] = H1.translation()[i] - p_bt_[i];
            t2[i] = H2.translation()[i] - p_bt_[i];
        }
        if (rotated_torso_) {
            M3 R_tb;
            for (int i = 0; i < 3; i++)
                for (int j = 0; j < 3; j++) R_tb[i][j] = R_bt_[j][i];
            Eigen::Matrix<double, 12, NARMS> J = t.Jbd;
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
        // virtual end-effector: midpoint, half-way rotation Q_tv = Q1 ⊗ √(Q1⁻¹ ⊗ Q2)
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
        // re-anchored χ (Z-Y-X wrist) and the wrist's angular Jacobian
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
        const M3& B = R_bt_;
        t.R_wt = {{{cy * B[0][0] - sy * B[1][0], cy * B[0][1] - sy * B[1][1], cy * B[0][2] - sy * B[1][2]},
                   {sy * B[0][0] + cy * B[1][0], sy * B[0][1] + cy * B[1][1], sy * B[0][2] + cy * B[1][2]},
                   {B[2][0], B[2][1], B[2][2]}}};
        const double bx = p_bt_[0], by = p_bt_[1], bz = p_bt_[2];
        t.p_wt = {t.x + cy * bx - sy * by, t.y + sy * bx + cy * by, bz};
        const V3& u = t.tv;
        const M3& W = t.R_wt;
        t.p_wv = {t.p_wt[0] + W[0][0] * u[0] + W[0][1] * u[1] + W[0][2] * u[2],
                  t.p_wt[1] + W[1][0] * u[0] + W[1][1] * u[1] + W[1][2] * u[2],
                  t.p_wt[2] + B[2][0] * u[0] + B[2][1] * u[1] + B[2][2] * u[2]};
        // each arm's Jacobian (its own columns) and the factorisation behind the measures
        t.J1 = t.Jbd.block<6, NA>(0, 0);
        t.J2 = t.Jbd.block<6, NA>(6, NA);
        prof_.lap(P_KINEMATICS);
        factor(t.J1, t.G1, t.gamma1);
        factor(t.J2, t.G2, t.gamma2);
        t.det1 = t.gamma1 * t.gamma1;
        t.det2 = t.gamma2 * t.gamma2;
        prof_.lap(P_MEASURES);
    }

    // SVD J = U diag(σ) Vᵀ (controller.tick: dgesvd per arm): |γ| = Π σ (as leave_one_out_list's p_0 σ_0) and
    // G = U diag(p) Vᵀ with p_k = Π_{i≠k} σ_i
    static void factor(const Mat6x7& J, Mat6x7& G, double& gamma) {
        Eigen::JacobiSVD<Mat6x7> svd(J, Eigen::ComputeFullU | Eigen::ComputeFullV);
        const auto& sv = svd.singularValues();
        const double a = sv[0], b = sv[1], c = sv[2], d = sv[3], e = sv[4], f = sv[5];
        const double ab = a * b, de = d * e, abc = ab * c, def = de * f;
        const double p[6] = {b * c * def, a * c * def, ab * def, abc * e * f, abc * d * f, abc * de};
        gamma = p[0] * a;
        const Mat6& U = svd.matrixU();
        const auto& V = svd.matrixV();
        for (int i = 0; i < 6; i++)
            for (int j = 0; j < NA; j++) {
                double s = 0.0;
                for (int k = 0; k < 6; k++) s += U(i, k) * p[k] * V(j, k);
                G(i, j) = s;
            }
    }

    // g_j = ω_j · Σ_{k>j} (v_k × b_k + ω_k × β_k) + v_j · Σ_{k≤j} b_k × ω_k  (controller.tick.trace_contraction)
    static void trace_contraction(const Mat6x7& J, const Mat6x7& B, double* g) {
        Eigen::Vector3d a[NA], c[NA];
        for (int k = 0; k < NA; k++) {
            Eigen::Vector3d v = J.col(k).head<3>(), w = J.col(k).tail<3>(), b = B.col(k).head<3>(),
                            beta = B.col(k).tail<3>();
            a[k] = v.cross(b) + w.cross(beta);
            c[k] = b.cross(w);
        }
        Eigen::Vector3d sa = Eigen::Vector3d::Zero(), sc = Eigen::Vector3d::Zero();
        double ga[NA];
        for (int j = NA - 1; j >= 0; j--) {  // Σ_{k>j} a_k
            ga[j] = J.col(j).tail<3>().dot(sa);
            sa += a[j];
        }
        for (int j = 0; j < NA; j++) {  // Σ_{k≤j} c_k
            sc += c[j];
            g[j] = ga[j] + J.col(j).head<3>().dot(sc);
        }
    }

    // MasterSlaveController.step: the task rows of controller.rows.task_rows over [q̇_b, q̇_master] with v rigidly on
    // the master's tool, the relative rows, the bounds, Yoshikawa's (12) gradient, one QP with the recovery ladder
    int step_master_slave(const double* q, int kind, const double* task, double dt, double* out) {
        const Config& c = c_;
        compute(q);
        const TickState& t = t_;
        const bool left = master_ == 1;
        const Mat6x7& J_te = left ? t.J1 : t.J2;
        const V3& t_te = left ? t.t1 : t.t2;
        const M3& W = t.R_wt;
        // the master's world Jacobian over [base, master arm] (Tick.world_jacobian) and its tool position (p_we)
        V3 p_we;
        for (int i = 0; i < 3; i++) p_we[i] = t.p_wt[i] + (W[i][0] * t_te[0] + W[i][1] * t_te[1] + W[i][2] * t_te[2]);
        double Jm[6][3 + NA] = {};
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
        double Jv[6][3 + NA];
        std::memcpy(Jv, Jm, sizeof(Jm));
        for (int j = 0; j < 3 + NA; j++) {
            const double w0 = Jm[3][j], w1 = Jm[4][j], w2 = Jm[5][j];
            Jv[0][j] = Jm[0][j] + (w1 * r[2] - w2 * r[1]);
            Jv[1][j] = Jm[1][j] + (w2 * r[0] - w0 * r[2]);
            Jv[2][j] = Jm[2][j] + (w0 * r[1] - w1 * r[0]);
        }
        double A[6][3 + NA], b[6], errs[12] = {};
        if (kind == 0) {
            M3 R_des;
            for (int i = 0; i < 3; i++)
                for (int j = 0; j < 3; j++) R_des[i][j] = task[3 + 3 * i + j];
            Q4 Q_des = quat_fast(R_des);
            V3 err_o;
            M3 M;
            qerror_rows(t.Q_tv, Q_des, err_o, M, Q_des);
            for (int j = 0; j < 3 + NA; j++) {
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
            for (int j = 0; j < 3 + NA; j++)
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
            std::memcpy(A, Jv, sizeof(Jv));
        }
        if (differential_) base_columns_to_base_axes(A);
        const bool clipped_task = clip_twist(b, c.twist_limit);
        double A_rel[6][NARMS], b_rel[6];
        relative_rows(A_rel, b_rel, errs + 6);
        const bool clipped_rel = clip_twist(b_rel, c.twist_limit);
        double lo[NARMS], hi[NARMS];
        joint_bounds(q + 3, dt, lo, hi);
        QP& qp = qpm_;
        for (int j = 0; j < 3 + NA; j++)
            for (int i = 0; i < 6; i++) qp.Ax[ms_task_pos_[6 * j + i]] = A[i][j];
        for (int j = 0; j < NARMS; j++)
            for (int i = 0; i < 6; i++) qp.Ax[ms_rel_pos_[6 * j + i]] = A_rel[i][j];
        qp.A_changed = true;
        for (int i = 0; i < 6; i++) qp.l[i] = qp.u[i] = b[i], qp.l[6 + i] = qp.u[6 + i] = b_rel[i];
        for (int i = 0; i < 3; i++) qp.l[12 + i] = -base_max_[i], qp.u[12 + i] = base_max_[i];
        for (int i = 0; i < NARMS; i++) qp.l[15 + i] = lo[i], qp.u[15 + i] = hi[i];
        if (differential_)
            for (int i = NQ + 12; i < NQ + 14; i++) qp.l[i] = -rim_max_, qp.u[i] = rim_max_;
        prof_.lap(P_ROWS);
        // Yoshikawa (12) of both arms: ∂γ_i/∂q = −|γ_i| g_i, coefficients of ControllerBase._gradient_coefficients
        double g[NARMS];
        trace_contraction(t.J1, t.G1, g);
        trace_contraction(t.J2, t.G2, g + NA);
        const double lam = c.manip_gain;
        double k1 = -lam, k2 = -lam;
        if (!c.paper_scaling) {
            k1 = -lam / std::max(gamma0_[0], gamma_floor_);
            k2 = -lam / std::max(gamma0_[1], gamma_floor_);
        }
        for (int i = 0; i < NA; i++) qp.q[3 + i] = k1 * g[i], qp.q[3 + NA + i] = k2 * g[NA + i];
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
            if (differential_)
                differential_command(x, out + OUT_QDOT);
            else
                for (int i = 0; i < 3; i++) out[OUT_QDOT + i] = std::min(std::max(x[i], -base_max_[i]), base_max_[i]);
            for (int i = 0; i < NARMS; i++) out[OUT_QDOT + 3 + i] = std::min(std::max(x[3 + i], lo[i]), hi[i]);
            for (int i = 0; i < 6; i++) out[OUT_CHI_DOT + i] = 0.0;
            flag = (qp.attempt > 0 ? FLAG_QP1_RECOVERED : 0) | (clipped_task ? FLAG_TASK_CLIPPED : 0) |
                   (clipped_rel ? FLAG_REL_CLIPPED : 0);
        }
        for (int i = 0; i < NQ; i++) last_qdot_[i] = out[OUT_QDOT + i];
        for (int i = 0; i < 6; i++) last_chi_dot_[i] = out[OUT_CHI_DOT + i];
        prof_.lap(P_OUTPUT);
        return flag;
    }

    // ControllerBase._gradient_coefficients(t, vkc=True)
    void gradient_coefficients(double& k1, double& k2) const {
        const TickState& t = t_;
        const double lam = c_.manip_gain;
        if (c_.paper_scaling) {
            k1 = -2.0 * lam * t.gamma1 / t.det_tv2, k2 = -2.0 * lam * t.gamma2 / t.det_tv2;
            return;
        }
        const double det = std::max(t.det_tv2, vkc_det_floor_);  // the VKC wrist's own singularity, bounded
        const double b1 = -2.0 * lam * t.gamma1 / det, b2 = -2.0 * lam * t.gamma2 / det;
        const double floor2 = gamma_floor_ * gamma_floor_;
        k1 = b1 / (2.0 * std::max(gamma_v0_[0], floor2));
        k2 = b2 / (2.0 * std::max(gamma_v0_[1], floor2));
    }

    void C_rows(double A[6][9]) const {
        const TickState& t = t_;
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

    // controller.vkc_controller.relative_rows: A = G · blockdiag(J_te1, J_te2), b, errors (Δp_12, Δε_12)
    void relative_rows(double A[6][NARMS], double b[6], double* errs) const {
        const TickState& t = t_;
        V3 err_o;
        M3 M;
        Q4 Qd;
        qerror_rows(t.Q12, rel_Q_, err_o, M, Qd);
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
            for (int j = 0; j < NARMS; j++) {
                double s = 0.0;
                for (int k = 0; k < 12; k++) s += G[i][k] * t.Jbd(k, j);
                A[i][j] = s;
            }
        V3 err_p = {x - rel_p_[0], y - rel_p_[1], z - rel_p_[2]};
        for (int i = 0; i < 3; i++) b[i] = -c_.krt * err_p[i], b[3 + i] = -c_.kro * err_o[i];
        for (int i = 0; i < 3; i++) errs[i] = err_p[i], errs[3 + i] = err_o[i];
    }

    // controller.vkc_controller.JointVelocityBounds
    void joint_bounds(const double* qa, double dt, double* lo, double* hi) const {
        const double inv_dt = 1.0 / dt;
        const double slow = std::min(c_.pos_gain, inv_dt), fast = std::max(c_.pos_gain, inv_dt);
        for (int i = 0; i < NARMS; i++) {
            double ru = lim_up_[i] - qa[i], rd = lim_dn_[i] - qa[i];
            double xu = ru * (ru >= 0.0 ? slow : fast);
            double xd = rd * (-rd >= 0.0 ? slow : fast);
            double v = arm_v_max_[i];
            hi[i] = std::min(std::max(xu, -v), v);
            lo[i] = std::min(std::max(xd, -v), v);
            lo[i] = std::min(lo[i], hi[i]);
        }
    }

    // Differential base, ControllerBase._base_columns_to_base_axes: A[:, :2] ← A[:, :2] R_z(ψ) (rows over u_b)
    template <int N>
    void base_columns_to_base_axes(double (&A)[6][N]) const {
        const double c = t_.cy, s = t_.sy;
        for (int i = 0; i < 6; i++) {
            const double a0 = A[i][0];
            A[i][0] = c * a0 + s * A[i][1];
            A[i][1] = c * A[i][1] - s * a0;
        }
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

    // last good command × fallback_scale, clipped into this tick's limits
    void fallback(const double* lo, const double* hi, double* out) const {
        const double k = c_.fallback;
        if (differential_) {  // clipped in base axes at this tick's yaw (no sideways velocity), then back
            const double c = t_.cy, s = t_.sy;
            const double q0 = k * last_qdot_[0], q1 = k * last_qdot_[1], q2 = k * last_qdot_[2];
            const double u[3] = {c * q0 + s * q1, c * q1 - s * q0, q2};
            differential_command(u, out + OUT_QDOT);
        } else {
            for (int i = 0; i < 3; i++)
                out[OUT_QDOT + i] = std::min(std::max(k * last_qdot_[i], -base_max_[i]), base_max_[i]);
        }
        for (int i = 0; i < NARMS; i++)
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
        for (int i = 0; i < 6; i++)
            for (int j = 0; j < NA; j++) {
                out[OUT_J + NARMS * i + j] = t.J1(i, j);
                out[OUT_J + NARMS * i + NA + j] = t.J2(i, j);
            }
        for (int i = 0; i < 3; i++) out[OUT_T1 + i] = t.t1[i], out[OUT_T2 + i] = t.t2[i];
    }
};

}  // namespace

NB_MODULE(_core, m) {
    m.doc() = "vkc-gym's compiled controller tick (see controller/native.py)";
    m.attr("OUT_SIZE") = OUT_SIZE;
    m.attr("RESET_SIZE") = RESET_SIZE;
    m.attr("NQ") = NQ;
    nb::class_<VKCCore>(m, "VKCCore")
        .def(nb::init<nb::ndarray<const int, nb::ndim<1>, nb::c_contig>, nb::ndarray<const int, nb::ndim<1>, nb::c_contig>,
                      nb::ndarray<const double, nb::ndim<2>, nb::c_contig>, nb::ndarray<const double, nb::ndim<2>, nb::c_contig>,
                      nb::ndarray<const int, nb::ndim<1>, nb::c_contig>, nb::ndarray<const double, nb::ndim<2>, nb::c_contig>,
                      nb::ndarray<const int, nb::ndim<1>, nb::c_contig>, nb::ndarray<const int, nb::ndim<1>, nb::c_contig>,
                      nb::ndarray<const double, nb::ndim<1>, nb::c_contig>, nb::ndarray<const double, nb::ndim<1>, nb::c_contig>,
                      nb::ndarray<const double, nb::ndim<1>, nb::c_contig>, nb::ndarray<const double, nb::ndim<1>, nb::c_contig>>())
        .def("set_settings", &VKCCore::set_settings)
        .def("set_config", &VKCCore::set_config)
        .def("reset", &VKCCore::reset)
        .def("set_relative", &VKCCore::set_relative)
        .def("set_chi0", &VKCCore::set_chi0)
        .def("step_pose", &VKCCore::step_pose)
        .def("step_twist", &VKCCore::step_twist)
        .def("set_constants", &VKCCore::set_constants)
        .def("set_master", &VKCCore::set_master)
        .def("set_differential_base", &VKCCore::set_differential_base)
        .def("attempt", &VKCCore::attempt)
        .def("status", &VKCCore::status)
        .def("set_capture", &VKCCore::set_capture)
        .def("qp_data", &VKCCore::qp_data)
        .def("set_profile", &VKCCore::set_profile)
        .def("profile", &VKCCore::profile);
}
