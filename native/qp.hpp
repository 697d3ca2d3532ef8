// One persistent OSQP workspace of the compiled core (controller.qp.QPWorkspace in C++): the pattern it is handed
// (controller.qp_layout.QPLayout: CSC indptr/indices of A with its constant entries, P diagonal, the slack variables,
// each row block's first row and each written block's data positions), set up on the first solve with that tick's
// data, then update_data_vec / update_data_mat and warm-started solves, with the recovery ladder of controller.qp.
// Or, selected (ControllerConfig.qp_solver = "eiquadprog", use_dense), the same QP solved by eiquadprog on its
// slack-condensed form (dense_qp.hpp; built when the eiquadprog wheel's headers were found, VKC_HAVE_EIQUADPROG),
// through the same checks, recovery ladder and statuses.
#pragma once

#include <cmath>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "profile.hpp"
#ifdef VKC_HAVE_EIQUADPROG
#include "dense_qp.hpp"
#endif

extern "C" {
#include "osqp.h"
}

namespace vkc {

// A QPLayout as the core is handed it (QPLayout.core_arrays)
struct LayoutSpec {
    int n = 0, m = 0;
    std::vector<int> indptr, indices, constant_positions, slack;
    std::vector<double> constant_values;
    std::map<std::string, int> rows;                 // row block → its first row
    std::map<std::string, int> vars;                 // variable block → its first variable
    std::map<std::string, std::vector<int>> blocks;  // written block → its data positions (row-major)

    int row(const std::string& name) const {
        auto it = rows.find(name);
        if (it == rows.end()) throw std::invalid_argument("QP layout: no row block '" + name + "'");
        return it->second;
    }
    int var(const std::string& name) const {
        auto it = vars.find(name);
        if (it == vars.end()) throw std::invalid_argument("QP layout: no variable block '" + name + "'");
        return it->second;
    }
    // the positions of written block `name`, which must have r × c entries
    std::vector<int> block(const std::string& name, int r, int c) const {
        auto it = blocks.find(name);
        if (it == blocks.end()) throw std::invalid_argument("QP layout: no written block '" + name + "'");
        if (static_cast<int>(it->second.size()) != r * c)
            throw std::invalid_argument("QP layout: block '" + name + "' has " + std::to_string(it->second.size()) +
                                        " entries, " + std::to_string(r * c) + " expected");
        return it->second;
    }
};

// The data of one ladder's nominal attempt and the answer that solved it (VKCCore.qp_data)
struct Captured {
    bool has = false;
    std::vector<double> P, q, A, l, u, x, y;
    std::vector<long long> A_indices, A_indptr;
};

// OSQP's settings by name (controller.qp.solver_settings' keys)
inline void apply_setting(OSQPSettings& s, const std::string& k, double v) {
    if (k == "eps_abs") s.eps_abs = v;
    else if (k == "eps_rel") s.eps_rel = v;
    else if (k == "eps_prim_inf") s.eps_prim_inf = v;
    else if (k == "eps_dual_inf") s.eps_dual_inf = v;
    else if (k == "max_iter") s.max_iter = static_cast<OSQPInt>(v);
    else if (k == "rho") s.rho = v;
    else if (k == "sigma") s.sigma = v;
    else if (k == "alpha") s.alpha = v;
    else if (k == "polishing") s.polishing = v != 0.0;
    else if (k == "warm_starting") s.warm_starting = v != 0.0;
    else if (k == "verbose") s.verbose = v != 0.0;
    else if (k == "check_termination") s.check_termination = static_cast<OSQPInt>(v);
    else if (k == "scaling") s.scaling = static_cast<OSQPInt>(v);
    else if (k == "adaptive_rho") s.adaptive_rho = v != 0.0;
    else if (k == "adaptive_rho_interval") s.adaptive_rho_interval = static_cast<OSQPInt>(v);
    else if (k == "adaptive_rho_tolerance") s.adaptive_rho_tolerance = v;
    else if (k == "scaled_termination") s.scaled_termination = v != 0.0;
    else throw std::invalid_argument("unknown OSQP setting " + k);
}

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
    std::vector<double> zeros_n, zeros_m, nominal_;
    Profile* prof = nullptr;  // the core's timers, and this QP's first part (P_QP1_UPDATE or P_QP2_UPDATE)
    int part = P_QP1_UPDATE;
    bool capture = false;  // test entry point: keep each ladder's nominal data and answer (Captured)
    Captured captured;
#ifdef VKC_HAVE_EIQUADPROG
    std::unique_ptr<DenseSolver> dense;  // set: eiquadprog solves this QP (use_dense), OSQP is not run
    std::vector<double> xd, yd;          // its answer (x, and OSQP's y when capturing)
#endif

    QP() { osqp_set_default_settings(&settings); }
    QP(const QP&) = delete;
    QP& operator=(const QP&) = delete;
    ~QP() { reset(); }

    bool ready() const { return n > 0; }

    // eiquadprog on the condensed form (dense_qp.hpp) instead of OSQP, or back; refused for a layout of a size
    // dense_qp.hpp does not instantiate
    void use_dense(bool on) {
#ifdef VKC_HAVE_EIQUADPROG
        if (!on) {
            dense.reset();
            return;
        }
        if (dense) return;
        const Condensation c(n, m, std::vector<int>(Ap.begin(), Ap.end()), std::vector<int>(Ai.begin(), Ai.end()),
                             slack);
        dense = make_dense_solver(c);
        if (!dense)
            throw std::invalid_argument("qp_solver 'eiquadprog': no fixed-size instantiation for a QP of " +
                                        std::to_string(c.nf) + " free variables, " + std::to_string(c.ne) +
                                        " condensed rows and " + std::to_string(2 * c.no) + " inequalities");
        dense->set_max_iter(static_cast<int>(settings.max_iter));
        xd.assign(n, 0.0), yd.assign(m, 0.0);
#else
        if (on)
            throw std::invalid_argument("qp_solver 'eiquadprog': this controller._core was built without the "
                                        "eiquadprog wheel's headers (pip install eiquadprog, then rebuild)");
#endif
    }

    // the pattern of the layout, its constant entries in place, the rest zero; P diagonal, zero
    void set_layout(const LayoutSpec& L) {
#ifdef VKC_HAVE_EIQUADPROG
        const bool was_dense = static_cast<bool>(dense);
        dense.reset();
#endif
        if (L.n <= 0 || L.m <= 0 || static_cast<int>(L.indptr.size()) != L.n + 1 || L.indptr[0] != 0 ||
            L.indptr[L.n] != static_cast<int>(L.indices.size()) ||
            L.constant_positions.size() != L.constant_values.size())
            throw std::invalid_argument("QP layout: inconsistent CSC pattern");
        reset();
        n = L.n, m = L.m;
        Ap.assign(L.indptr.begin(), L.indptr.end());
        Ai.assign(L.indices.begin(), L.indices.end());
        Ax.assign(Ai.size(), 0.0);
        for (size_t k = 0; k < L.constant_positions.size(); k++) Ax.at(L.constant_positions[k]) = L.constant_values[k];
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
        slack = L.slack;  // P is diagonal: its data index is the variable's
        for (int i : slack)
            if (i < 0 || i >= n) throw std::invalid_argument("QP layout: slack index out of range");
        nominal_.assign(slack.size(), 0.0);
#ifdef VKC_HAVE_EIQUADPROG
        if (was_dense) use_dense(true);
#endif
    }

    void set_P(const std::vector<double>& diagonal) {
        if (static_cast<int>(diagonal.size()) != n) throw std::invalid_argument("P diagonal of the wrong length");
        Px = diagonal;
        P_changed = true;
    }

    void reset() {
        if (solver) osqp_cleanup(solver);
        solver = nullptr;
        P_changed = A_changed = true;
        iterations = 0;
    }

    void update_settings() {
        if (solver && osqp_update_settings(solver, &settings) != 0) throw std::runtime_error("OSQP refused the settings");
#ifdef VKC_HAVE_EIQUADPROG
        if (dense) dense->set_max_iter(static_cast<int>(settings.max_iter));  // its active-set iterations
#endif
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
            for (size_t i = 0; i < slack.size(); i++) nominal_[i] = Px[slack[i]];
            for (size_t k = 0; k < relaxation.size(); k++) {
                for (size_t i = 0; i < slack.size(); i++) Px[slack[i]] = nominal_[i] * relaxation[k];
                P_changed = true;
                cold_start();
                ok = solve(x);
                its += iterations;
                if (ok) {
                    attempt = static_cast<int>(k) + 1;
                    break;
                }
            }
            for (size_t i = 0; i < slack.size(); i++) Px[slack[i]] = nominal_[i];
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
#ifdef VKC_HAVE_EIQUADPROG
        if (dense) {  // the condensation is the "factorisation" part, eiquadprog's run the "solve"
            const bool ok = dense->solve(Px.data(), q.data(), Ax.data(), l.data(), u.data(), xd.data(), yd.data(),
                                         capture, iterations, status, prof, part + 1);
            x = xd.data();
            double s = 0.0;
            for (int i = 0; i < n; i++) s += x[i];
            if (ok && !std::isfinite(s)) {
                status = "non-finite solution";
                return false;
            }
            return ok;
        }
#endif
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
        double s = 0.0;
        for (int i = 0; i < n; i++) s += x[i];
        const bool finite = std::isfinite(s);
        if (solver->info->status_val == OSQP_SOLVED && finite) {
            status = "ok";
            return true;
        }
        status = solver->info->status;
        if (status == "solved") status = "non-finite solution";
        osqp_warm_start(solver, zeros_n.data(), zeros_m.data());
        return false;
    }

  private:
    void capture_data() {
        captured.has = true;
        captured.P = Px, captured.q = q, captured.A = Ax, captured.l = l, captured.u = u;
        captured.A_indices.assign(Ai.begin(), Ai.end());
        captured.A_indptr.assign(Ap.begin(), Ap.end());
        captured.x.clear(), captured.y.clear();
    }

    void capture_answer(bool ok) {
#ifdef VKC_HAVE_EIQUADPROG
        if (ok && dense) {
            captured.x = xd, captured.y = yd;
            return;
        }
#endif
        if (!ok || !solver) return;
        captured.x.assign(solver->solution->x, solver->solution->x + n);
        captured.y.assign(solver->solution->y, solver->solution->y + m);
    }
};

}  // namespace vkc
