// The dense-QP micro-benchmark (benchmarks/dense_qp, docs/benchmarks.md): replays the compiled controller's captured
// per-tick QPs, each QP's ticks in sequence from reset, through OSQP (as controller._core runs it) and the dense
// solvers whose wheels ship C++ (eiquadprog 1.3.2 fast and rt, ProxQP dense 0.8.0), and writes each solver's answers
// and times. The statistics and the bound are computed in Python (benchmarks/dense_qp/__init__.py).
//
// A QP is OSQP's form: min ½ xᵀPx + qᵀx s.t. l ≤ Ax ≤ u, P diagonal (its CSC data is the diagonal), A in a fixed CSC
// pattern. Two dense forms of it are solved:
//   direct     rows with l == u are equalities, the others two-sided inequalities (eiquadprog: two rows each,
//              ±a·x against l and u; ProxQP: a row of C with l ≤ Cx ≤ u, or a box bound when the row is one
//              variable's);
//   condensed  every equality row whose own slack column (one entry in A, in that row, q = 0) is eliminated,
//              ν = (b − a·x)/c, so that the slack's cost ½ w ν² becomes ½ (w/c²)(a·x − b)² on the other variables:
//              H = diag(P_free) + Σ (w/c²) a aᵀ, g = q_free − Σ (w/c²) b a, and only the bounds are left (every
//              inequality row of our layout is one variable's bound). Exact: the same minimiser.
// OSQP runs as native/vkc_core.cpp's QP does: set up with the first tick's data, then osqp_update_data_vec and
// osqp_update_data_mat (P only when it changed, A every tick), warm-started from the previous tick's answer; a failed
// solve is warm-started from zeros afterwards (the core's recovery ladder is not replayed: the capture records
// whether the nominal attempt solved, and the Python side leaves those ticks out of the comparison).
//
// Input (little-endian, written by benchmarks/dense_qp): int64 count; per QP int64 n, m, nnz, T, A_indices[nnz],
// A_indptr[n+1], then doubles P[T n], q[T n], A[T nnz], l[T m], u[T m]. Settings: argv key=value (OSQP's names).
// Output: per QP, per solver (SOLVERS order): doubles x[T n], y[T m] (OSQP's sign: Px + q + Aᵀy = 0), time[T] [ns],
// ok[T] (1 solved, 0 failed, −1 not run: a size the fixed-size instantiations do not cover or a layout the condensed
// form does not take), iterations[T].
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <eiquadprog/eiquadprog-fast.hpp>
#include <eiquadprog/eiquadprog-rt.hpp>
#include <proxsuite/proxqp/dense/dense.hpp>

#include "dense_qp.hpp"  // the compiled core's condensed eiquadprog-rt solve (native/)
#include "osqp.h"

using Eigen::MatrixXd;
using Eigen::VectorXd;

static const char* SOLVERS[] = {
    "osqp",
    "eiquadprog-fast",
    "eiquadprog-rt",
    "proxqp",
    "eiquadprog-fast condensed",
    "eiquadprog-rt condensed",
    "proxqp condensed",
};
static constexpr int NSOLVERS = 7;
static constexpr double INF = 1e20;
// eiquadprog accepts an answer when its total constraint violation is at most nI · ε_machine · trace(H) · trace(L⁻ᵀ)
// · 100 (eiquadprog-rt.hxx; H = LLᵀ): the slack weights (2e4, 2e6) make that 7.6e-5 on QP 2's direct form and
// 7.2e-6 on its condensed form, above OSQP's ε_prim (~1e-6). The product scales as √α under H → αH, so the condensed
// form hands eiquadprog H and g scaled to trace(H) = n (the minimiser unchanged): measured 7e-10 to 2.5e-8 on our
// QPs (QP 1, QP 2, the master-slave QP). eiquadprog_normalise=0 turns it off.
static bool EIQ_NORMALISE = true;  // |bound| ≥ this is no bound (OSQP_INFTY is 1e30)

struct Settings {
    double eps_abs = 1e-6, eps_rel = 1e-6, rho = 0.1, alpha = 1.6, sigma = 1e-6;
    int max_iter = 4000, check_termination = 25, scaling = 10, adaptive_rho = 1, adaptive_rho_interval = 0;
    int polishing = 0, warm_starting = 1;
    int rounds = 3, block = 50;
};

struct Tick {
    const double *P, *q, *A, *l, *u;
};

// one QP's ticks and what each solver answered
struct Sequence {
    int64_t n, m, nnz, T;
    std::vector<int64_t> Ai, Ap;
    std::vector<double> P, q, A, l, u;
    Tick tick(int64_t t) const {
        return {&P[t * n], &q[t * n], &A[t * nnz], &l[t * m], &u[t * m]};
    }
    MatrixXd dense_A(const Tick& k) const {
        MatrixXd D = MatrixXd::Zero(m, n);
        for (int64_t j = 0; j < n; j++)
            for (int64_t p = Ap[j]; p < Ap[j + 1]; p++) D(Ai[p], j) = k.A[p];
        return D;
    }
};

struct Answer {
    std::vector<double> x, y, time, ok, iters;
    void resize(const Sequence& s) {
        x.assign(s.T * s.n, NAN), y.assign(s.T * s.m, NAN);
        time.assign(s.T, NAN), ok.assign(s.T, -1.0), iters.assign(s.T, 0.0);
    }
};

// a solver of one sequence: state across ticks, solve(t) writes x, y (OSQP's sign) and returns ok, its iterations
struct Solver {
    virtual ~Solver() = default;
    virtual bool supported() const { return true; }
    virtual bool solve(const Tick& k, double* x, double* y, int& iters) = 0;
};

// ------------------------------------------------------------------------------------------------------ OSQP
struct OsqpSolver : Solver {
    const Sequence& s;
    OSQPSettings st{};
    OSQPSolver* solver = nullptr;
    std::vector<OSQPInt> Pp, Pi, Ap, Ai;
    std::vector<double> lastP, zeros_n, zeros_m;
    OsqpSolver(const Sequence& seq, const Settings& c) : s(seq) {
        osqp_set_default_settings(&st);
        st.eps_abs = c.eps_abs, st.eps_rel = c.eps_rel, st.rho = c.rho, st.alpha = c.alpha, st.sigma = c.sigma;
        st.max_iter = c.max_iter, st.check_termination = c.check_termination, st.scaling = c.scaling;
        st.adaptive_rho = c.adaptive_rho, st.adaptive_rho_interval = c.adaptive_rho_interval;
        st.polishing = c.polishing, st.warm_starting = c.warm_starting, st.verbose = 0;
        for (int64_t j = 0; j <= s.n; j++) Pp.push_back(static_cast<OSQPInt>(j));
        for (int64_t j = 0; j < s.n; j++) Pi.push_back(static_cast<OSQPInt>(j));
        for (auto v : s.Ap) Ap.push_back(static_cast<OSQPInt>(v));
        for (auto v : s.Ai) Ai.push_back(static_cast<OSQPInt>(v));
        zeros_n.assign(s.n, 0.0), zeros_m.assign(s.m, 0.0);
    }
    ~OsqpSolver() override {
        if (solver) osqp_cleanup(solver);
    }
    bool solve(const Tick& k, double* x, double* y, int& iters) override {
        const OSQPInt n = static_cast<OSQPInt>(s.n), m = static_cast<OSQPInt>(s.m);
        if (!solver) {
            OSQPCscMatrix P, A;
            OSQPCscMatrix_set_data(&P, n, n, n, const_cast<double*>(k.P), Pi.data(), Pp.data());
            OSQPCscMatrix_set_data(&A, m, n, static_cast<OSQPInt>(s.nnz), const_cast<double*>(k.A), Ai.data(),
                                   Ap.data());
            if (osqp_setup(&solver, &P, k.q, &A, k.l, k.u, m, n, &st) != 0) throw std::runtime_error("osqp_setup");
            osqp_update_rho(solver, st.rho);  // as the core (and osqp.OSQP.setup with rho given)
        } else {
            osqp_update_data_vec(solver, k.q, k.l, k.u);
            const bool P_changed = !std::equal(lastP.begin(), lastP.end(), k.P);
            osqp_update_data_mat(solver, P_changed ? k.P : nullptr, nullptr, n, k.A, nullptr,
                                 static_cast<OSQPInt>(s.nnz));
        }
        lastP.assign(k.P, k.P + s.n);
        osqp_solve(solver);
        iters = static_cast<int>(solver->info->iter);
        std::copy(solver->solution->x, solver->solution->x + s.n, x);
        std::copy(solver->solution->y, solver->solution->y + s.m, y);
        const bool ok = solver->info->status_val == OSQP_SOLVED;
        if (!ok) osqp_warm_start(solver, zeros_n.data(), zeros_m.data());
        return ok;
    }
};

// ------------------------------------------------------------------------------------------ the dense forms
// direct: equality rows E (l == u), inequality rows I (two-sided, either side may be infinite)
struct DirectForm {
    std::vector<int> eq, in;                 // rows
    std::vector<int> in_lo, in_hi;           // inequality rows with a finite lower / upper side
    std::vector<int> box_row, box_col;       // inequality rows on a single variable (ProxQP's box), coefficient 1
    std::vector<int> gen;                    // the other inequality rows (ProxQP's C)
    int nci() const { return static_cast<int>(in_lo.size() + in_hi.size()); }
};

DirectForm direct_form(const Sequence& s) {
    DirectForm f;
    const Tick k = s.tick(0);
    std::vector<int> count(s.m, 0), col(s.m, -1);
    std::vector<double> coef(s.m, 0.0);
    for (int64_t j = 0; j < s.n; j++)
        for (int64_t p = s.Ap[j]; p < s.Ap[j + 1]; p++) count[s.Ai[p]]++, col[s.Ai[p]] = j, coef[s.Ai[p]] = k.A[p];
    for (int i = 0; i < s.m; i++) {
        if (k.l[i] == k.u[i]) {
            f.eq.push_back(i);
            continue;
        }
        f.in.push_back(i);
        if (k.l[i] > -INF) f.in_lo.push_back(i);
        if (k.u[i] < INF) f.in_hi.push_back(i);
        if (count[i] == 1 && coef[i] == 1.0) f.box_row.push_back(i), f.box_col.push_back(col[i]);
        else f.gen.push_back(i);
    }
    return f;
}

// the direct form's dense matrices of one tick: H = diag(P), g = q, CE x + ce0 = 0, CI x + ci0 ≥ 0 (eiquadprog)
struct DirectData {
    MatrixXd H, CE, CI, A;
    VectorXd g, ce0, ci0;
};

void fill_direct(const Sequence& s, const DirectForm& f, const Tick& k, DirectData& d) {
    const int n = static_cast<int>(s.n);
    d.H.setZero(n, n);
    for (int j = 0; j < n; j++) d.H(j, j) = k.P[j];
    d.g = Eigen::Map<const VectorXd>(k.q, n);
    d.A = s.dense_A(k);
    d.CE.resize(f.eq.size(), n), d.ce0.resize(f.eq.size());
    for (size_t r = 0; r < f.eq.size(); r++) d.CE.row(r) = d.A.row(f.eq[r]), d.ce0[r] = -k.l[f.eq[r]];
    d.CI.resize(f.nci(), n), d.ci0.resize(f.nci());
    int r = 0;
    for (int i : f.in_lo) d.CI.row(r) = d.A.row(i), d.ci0[r++] = -k.l[i];
    for (int i : f.in_hi) d.CI.row(r) = -d.A.row(i), d.ci0[r++] = k.u[i];
}

// OSQP's y from eiquadprog's active set (Hx + g = CEᵀu_E + CIᵀu_I): y_eq = −u, y = u_hi − u_lo
template <class Mult, class Act>
void eiquadprog_y(const DirectForm& f, int nact, const Mult& u, const Act& act, double* y, int m) {
    std::fill(y, y + m, 0.0);
    const int nlo = static_cast<int>(f.in_lo.size());
    for (int a = 0; a < nact; a++) {
        const int c = act[a];
        if (c < 0) y[f.eq[-c - 1]] = -u[a];
        else if (c < nlo) y[f.in_lo[c]] -= u[a];
        else y[f.in_hi[c - nlo]] += u[a];
    }
}

// condensed: slack columns eliminated
struct CondensedForm {
    bool ok = false;
    std::vector<int> free;          // the remaining variables (columns)
    std::vector<int> slack_row;     // per eliminated slack: its equality row
    std::vector<int> slack_col;     // and its column
    std::vector<int> slack_p;       // its entry in A's data
    std::vector<int> free_index;    // column → index among free (−1 for a slack)
    DirectForm box;                 // the bounds on free variables: rows, and their variable among free
};

CondensedForm condensed_form(const Sequence& s, const DirectForm& direct) {
    CondensedForm c;
    const Tick k = s.tick(0);
    std::vector<int> is_eq(s.m, 0), slack_of_row(s.m, -1);
    for (int i : direct.eq) is_eq[i] = 1;
    c.free_index.assign(s.n, -1);
    for (int64_t j = 0; j < s.n; j++) {
        const bool single = s.Ap[j + 1] - s.Ap[j] == 1;
        const int row = single ? static_cast<int>(s.Ai[s.Ap[j]]) : -1;
        if (single && is_eq[row] && slack_of_row[row] < 0 && k.q[j] == 0.0) {
            slack_of_row[row] = static_cast<int>(j);
            c.slack_row.push_back(row), c.slack_col.push_back(j), c.slack_p.push_back(s.Ap[j]);
        } else {
            c.free_index[j] = static_cast<int>(c.free.size());
            c.free.push_back(j);
        }
    }
    for (int i : direct.eq)
        if (slack_of_row[i] < 0) return c;  // an equality without its own slack: not this layout
    for (size_t r = 0; r < direct.box_row.size(); r++) {
        const int fi = c.free_index[direct.box_col[r]];
        if (fi < 0) return c;  // a bound on a slack
        c.box.box_row.push_back(direct.box_row[r]), c.box.box_col.push_back(fi);
    }
    if (!direct.gen.empty()) return c;  // a general inequality row: not this layout
    c.ok = true;
    return c;
}

// the condensed QP of one tick: H (nf×nf), g, the bounds lb ≤ x_free ≤ ub
struct CondensedData {
    MatrixXd H, CI;
    VectorXd g, ci0, lb, ub;
    MatrixXd Ae;  // the equality rows over the free columns
    VectorXd b, w_c2;
    double scale = 1.0;  // eiquadprog's H and g are the QP's × scale: its multipliers are y × scale
};

void fill_condensed(const Sequence& s, const CondensedForm& c, const Tick& k, CondensedData& d, bool with_ci) {
    const int nf = static_cast<int>(c.free.size()), ne = static_cast<int>(c.slack_row.size());
    d.Ae.setZero(ne, nf);
    std::vector<int> eq_index(s.m, -1);
    for (int r = 0; r < ne; r++) eq_index[c.slack_row[r]] = r;
    for (int64_t j = 0; j < s.n; j++) {
        const int fi = c.free_index[j];
        if (fi < 0) continue;
        for (int64_t p = s.Ap[j]; p < s.Ap[j + 1]; p++) {
            const int r = eq_index[s.Ai[p]];
            if (r >= 0) d.Ae(r, fi) = k.A[p];
        }
    }
    d.b.resize(ne), d.w_c2.resize(ne);
    for (int r = 0; r < ne; r++) {
        const double cr = k.A[c.slack_p[r]];
        d.w_c2[r] = k.P[c.slack_col[r]] / (cr * cr);
        d.b[r] = k.l[c.slack_row[r]];
    }
    d.H.noalias() = d.Ae.transpose() * d.w_c2.asDiagonal() * d.Ae;
    d.g.resize(nf);
    for (int i = 0; i < nf; i++) d.H(i, i) += k.P[c.free[i]], d.g[i] = k.q[c.free[i]];
    d.g.noalias() -= d.Ae.transpose() * (d.w_c2.cwiseProduct(d.b));
    d.lb = VectorXd::Constant(nf, -INF), d.ub = VectorXd::Constant(nf, INF);
    for (size_t r = 0; r < c.box.box_row.size(); r++) {
        const int i = c.box.box_col[r], row = c.box.box_row[r];
        d.lb[i] = std::max(d.lb[i], k.l[row]), d.ub[i] = std::min(d.ub[i], k.u[row]);
    }
    if (with_ci) {  // eiquadprog: H, g scaled to trace(H) = nf (the same minimiser; see EIQ_NORMALISE)
        d.scale = EIQ_NORMALISE ? nf / d.H.trace() : 1.0;
        d.H *= d.scale, d.g *= d.scale;
    }
    if (with_ci) {  // eiquadprog: x ≥ lb and −x ≥ −ub, in the order of box rows (lower sides, then upper)
        const int nb = static_cast<int>(c.box.box_row.size());
        d.CI.setZero(2 * nb, nf), d.ci0.resize(2 * nb);
        for (int r = 0; r < nb; r++) {
            const int i = c.box.box_col[r], row = c.box.box_row[r];
            d.CI(r, i) = 1.0, d.ci0[r] = -k.l[row];
            d.CI(nb + r, i) = -1.0, d.ci0[nb + r] = k.u[row];
        }
    }
}

// the full x and OSQP's y of a condensed answer: ν = (b − a·x_f)/c; y_eq = −w ν / c (the slack's stationarity);
// y of a bound row from the bound's multiplier (mult_lo, mult_hi ≥ 0 per box row: y = hi − lo)
void expand_condensed(const Sequence& s, const CondensedForm& c, const Tick& k, const CondensedData& d,
                      const VectorXd& xf, const VectorXd& box_y, double* x, double* y) {
    std::fill(y, y + s.m, 0.0);
    for (size_t i = 0; i < c.free.size(); i++) x[c.free[i]] = xf[i];
    const VectorXd r = d.b - d.Ae * xf;
    for (size_t e = 0; e < c.slack_row.size(); e++) {
        const double cr = k.A[c.slack_p[e]];
        const double nu = r[e] / cr;
        x[c.slack_col[e]] = nu;
        y[c.slack_row[e]] = -k.P[c.slack_col[e]] * nu / cr;
    }
    for (size_t b = 0; b < c.box.box_row.size(); b++) y[c.box.box_row[b]] = box_y[b];
}

// --------------------------------------------------------------------------------------------- eiquadprog
struct EiqFast : Solver {
    const Sequence& s;
    DirectForm f;
    DirectData d;
    eiquadprog::solvers::EiquadprogFast qp;
    VectorXd xs;
    EiqFast(const Sequence& seq, const DirectForm& form) : s(seq), f(form) {
        qp.reset(s.n, f.eq.size(), f.nci());
    }
    bool solve(const Tick& k, double* x, double* y, int& iters) override {
        fill_direct(s, f, k, d);
        const auto st = qp.solve_quadprog(d.H, d.g, d.CE, d.ce0, d.CI, d.ci0, xs);
        iters = qp.getIteratios();
        std::copy(xs.data(), xs.data() + s.n, x);
        eiquadprog_y(f, static_cast<int>(qp.getActiveSetSize()), qp.getLagrangeMultipliers(), qp.getActiveSet(), y,
                     static_cast<int>(s.m));
        return st == eiquadprog::solvers::EIQUADPROG_FAST_OPTIMAL;
    }
};

struct EiqFastCondensed : Solver {
    const Sequence& s;
    CondensedForm c;
    CondensedData d;
    eiquadprog::solvers::EiquadprogFast qp;
    VectorXd xs, box_y;
    EiqFastCondensed(const Sequence& seq, const CondensedForm& form) : s(seq), c(form) {
        if (c.ok) qp.reset(c.free.size(), 0, 2 * c.box.box_row.size());
    }
    bool supported() const override { return c.ok; }
    bool solve(const Tick& k, double* x, double* y, int& iters) override {
        fill_condensed(s, c, k, d, true);
        const MatrixXd CE(0, c.free.size());
        const VectorXd ce0(0);
        const auto st = qp.solve_quadprog(d.H, d.g, CE, ce0, d.CI, d.ci0, xs);
        iters = qp.getIteratios();
        const int nb = static_cast<int>(c.box.box_row.size());
        box_y.setZero(nb);
        const auto& u = qp.getLagrangeMultipliers();
        const auto& act = qp.getActiveSet();
        for (size_t a = 0; a < qp.getActiveSetSize(); a++)
            box_y[act[a] % nb] += (act[a] < nb ? -u[a] : u[a]) / d.scale;
        expand_condensed(s, c, k, d, xs, box_y, x, y);
        return st == eiquadprog::solvers::EIQUADPROG_FAST_OPTIMAL;
    }
};

// fixed sizes: the instantiations below cover the PR2's layouts (7-joint arms): VKC QP 1 (15 variables, 6 equality
// rows, 9 bounds), QP 2 (32, 18, 14), the master-slave QP (29, 12, 17); condensed: the core's (native/dense_qp.hpp)
template <int N, int NE, int NI>
struct EiqRt : Solver {
    const Sequence& s;
    DirectForm f;
    DirectData d;
    std::unique_ptr<eiquadprog::solvers::RtEiquadprog<N, NE, NI>> qp;
    Eigen::Matrix<double, N, N> H;
    Eigen::Matrix<double, N, 1> g, xs;
    Eigen::Matrix<double, NE, N> CE;
    Eigen::Matrix<double, NE, 1> ce0;
    Eigen::Matrix<double, NI, N> CI;
    Eigen::Matrix<double, NI, 1> ci0;
    EiqRt(const Sequence& seq, const DirectForm& form)
        : s(seq), f(form), qp(new eiquadprog::solvers::RtEiquadprog<N, NE, NI>()) {}
    bool solve(const Tick& k, double* x, double* y, int& iters) override {
        // written straight into the fixed-size matrices (what a core with this layout would do)
        H.setZero();
        for (int j = 0; j < N; j++) H(j, j) = k.P[j], g[j] = k.q[j];
        CE.setZero(), CI.setZero();
        std::vector<int> eq_r(s.m, -1), lo_r(s.m, -1), hi_r(s.m, -1);
        for (int r = 0; r < NE; r++) eq_r[f.eq[r]] = r, ce0[r] = -k.l[f.eq[r]];
        const int nlo = static_cast<int>(f.in_lo.size());
        for (int r = 0; r < nlo; r++) lo_r[f.in_lo[r]] = r, ci0[r] = -k.l[f.in_lo[r]];
        for (size_t r = 0; r < f.in_hi.size(); r++) hi_r[f.in_hi[r]] = nlo + r, ci0[nlo + r] = k.u[f.in_hi[r]];
        for (int64_t j = 0; j < s.n; j++)
            for (int64_t p = s.Ap[j]; p < s.Ap[j + 1]; p++) {
                const int i = static_cast<int>(s.Ai[p]);
                if (eq_r[i] >= 0) CE(eq_r[i], j) = k.A[p];
                if (lo_r[i] >= 0) CI(lo_r[i], j) = k.A[p];
                if (hi_r[i] >= 0) CI(hi_r[i], j) = -k.A[p];
            }
        const auto st = qp->solve_quadprog(H, g, CE, ce0, CI, ci0, xs);
        iters = qp->getIteratios();
        std::copy(xs.data(), xs.data() + N, x);
        eiquadprog_y(f, qp->getActiveSetSize(), qp->getLagrangeMultipliers(), qp->getActiveSet(), y,
                     static_cast<int>(s.m));
        return st == eiquadprog::solvers::RT_EIQUADPROG_OPTIMAL;
    }
};

// "eiquadprog-rt condensed" is the compiled core's own solve (native/dense_qp.hpp, ControllerConfig.qp_solver =
// "eiquadprog": its condensation, scaling and answer), on the slacks the condensed form above found
struct CoreCondensed : Solver {
    const Sequence& s;
    CondensedForm c;
    std::unique_ptr<vkc::DenseSolver> qp;
    vkc::Profile prof;  // off
    std::string status;
    CoreCondensed(const Sequence& seq, const CondensedForm& form) : s(seq), c(form) {
        if (!c.ok) return;
        const std::vector<int> indptr(s.Ap.begin(), s.Ap.end()), indices(s.Ai.begin(), s.Ai.end());
        qp = vkc::make_dense_solver(vkc::Condensation(static_cast<int>(s.n), static_cast<int>(s.m), indptr, indices,
                                                      c.slack_col));
    }
    bool supported() const override { return static_cast<bool>(qp); }
    bool solve(const Tick& k, double* x, double* y, int& iters) override {
        return qp->solve(k.P, k.q, k.A, k.l, k.u, x, y, true, iters, status, &prof, 0);
    }
};

struct Unsupported : Solver {
    bool supported() const override { return false; }
    bool solve(const Tick&, double*, double*, int&) override { return false; }
};

std::unique_ptr<Solver> make_rt(const Sequence& s, const DirectForm& f) {
    const int n = static_cast<int>(s.n), ne = static_cast<int>(f.eq.size()), ni = f.nci();
    if (n == 15 && ne == 6 && ni == 18) return std::make_unique<EiqRt<15, 6, 18>>(s, f);
    if (n == 32 && ne == 18 && ni == 28) return std::make_unique<EiqRt<32, 18, 28>>(s, f);
    if (n == 29 && ne == 12 && ni == 34) return std::make_unique<EiqRt<29, 12, 34>>(s, f);
    return std::make_unique<Unsupported>();
}

std::unique_ptr<Solver> make_rt_condensed(const Sequence& s, const CondensedForm& c) {
    return std::make_unique<CoreCondensed>(s, c);
}

// ------------------------------------------------------------------------------------------------- ProxQP
namespace pq = proxsuite::proxqp;

void proxqp_settings(pq::dense::QP<double>& qp, const Settings& c) {
    qp.settings.eps_abs = c.eps_abs;
    qp.settings.eps_rel = c.eps_rel;
    qp.settings.max_iter = c.max_iter;
    qp.settings.verbose = false;
    qp.settings.initial_guess = pq::InitialGuessStatus::WARM_START_WITH_PREVIOUS_RESULT;
}

// direct form: equality rows as A x = b, bound rows as ProxQP's box, other inequality rows as l ≤ Cx ≤ u
struct Prox : Solver {
    const Sequence& s;
    DirectForm f;
    DirectData d;
    pq::dense::QP<double> qp;
    MatrixXd Ae, C;
    VectorXd b, cl, cu, lb, ub;
    bool initialised = false;
    Prox(const Sequence& seq, const DirectForm& form, const Settings& c)
        : s(seq), f(form), qp(s.n, f.eq.size(), f.gen.size(), true, pq::HessianType::Dense) {
        proxqp_settings(qp, c);
    }
    bool solve(const Tick& k, double* x, double* y, int& iters) override {
        const int n = static_cast<int>(s.n);
        fill_direct(s, f, k, d);
        Ae.resize(f.eq.size(), n), b.resize(f.eq.size());
        for (size_t r = 0; r < f.eq.size(); r++) Ae.row(r) = d.A.row(f.eq[r]), b[r] = k.l[f.eq[r]];
        C.resize(f.gen.size(), n), cl.resize(f.gen.size()), cu.resize(f.gen.size());
        for (size_t r = 0; r < f.gen.size(); r++) C.row(r) = d.A.row(f.gen[r]), cl[r] = k.l[f.gen[r]], cu[r] = k.u[f.gen[r]];
        lb = VectorXd::Constant(n, -INF), ub = VectorXd::Constant(n, INF);
        for (size_t r = 0; r < f.box_row.size(); r++) {
            const int j = f.box_col[r], i = f.box_row[r];
            lb[j] = std::max(lb[j], k.l[i]), ub[j] = std::min(ub[j], k.u[i]);
        }
        if (!initialised) qp.init(d.H, d.g, Ae, b, C, cl, cu, lb, ub), initialised = true;
        else qp.update(d.H, d.g, Ae, b, C, cl, cu, lb, ub);
        qp.solve();
        iters = static_cast<int>(qp.results.info.iter);
        std::copy(qp.results.x.data(), qp.results.x.data() + n, x);
        std::fill(y, y + s.m, 0.0);
        for (size_t r = 0; r < f.eq.size(); r++) y[f.eq[r]] = qp.results.y[r];
        for (size_t r = 0; r < f.gen.size(); r++) y[f.gen[r]] = qp.results.z[r];
        // box multipliers follow the C rows, one per variable; a variable bounded by several rows: the tightest
        for (size_t r = 0; r < f.box_row.size(); r++) y[f.box_row[r]] = qp.results.z[f.gen.size() + f.box_col[r]];
        return qp.results.info.status == pq::QPSolverOutput::PROXQP_SOLVED;
    }
};

struct ProxCondensed : Solver {
    const Sequence& s;
    CondensedForm c;
    CondensedData d;
    std::unique_ptr<pq::dense::QP<double>> qp;
    bool initialised = false;
    ProxCondensed(const Sequence& seq, const CondensedForm& form, const Settings& st) : s(seq), c(form) {
        if (!c.ok) return;
        qp = std::make_unique<pq::dense::QP<double>>(c.free.size(), 0, 0, true, pq::HessianType::Dense);
        proxqp_settings(*qp, st);
    }
    bool supported() const override { return c.ok; }
    bool solve(const Tick& k, double* x, double* y, int& iters) override {
        fill_condensed(s, c, k, d, false);
        const int nf = static_cast<int>(c.free.size());
        const MatrixXd E(0, nf), C(0, nf);
        const VectorXd e(0);
        if (!initialised) qp->init(d.H, d.g, E, e, C, e, e, d.lb, d.ub), initialised = true;
        else qp->update(d.H, d.g, E, e, C, e, e, d.lb, d.ub);
        qp->solve();
        iters = static_cast<int>(qp->results.info.iter);
        VectorXd box_y(c.box.box_row.size());
        for (size_t r = 0; r < c.box.box_row.size(); r++) box_y[r] = qp->results.z[c.box.box_col[r]];
        expand_condensed(s, c, k, d, qp->results.x, box_y, x, y);
        return qp->results.info.status == pq::QPSolverOutput::PROXQP_SOLVED;
    }
};

// ------------------------------------------------------------------------------------------------- the run
std::vector<std::unique_ptr<Solver>> make_solvers(const Sequence& s, const Settings& c) {
    const DirectForm f = direct_form(s);
    const CondensedForm cf = condensed_form(s, f);
    std::vector<std::unique_ptr<Solver>> v;
    v.push_back(std::make_unique<OsqpSolver>(s, c));
    v.push_back(std::make_unique<EiqFast>(s, f));
    v.push_back(make_rt(s, f));
    v.push_back(std::make_unique<Prox>(s, f, c));
    v.push_back(std::make_unique<EiqFastCondensed>(s, cf));
    v.push_back(make_rt_condensed(s, cf));
    v.push_back(std::make_unique<ProxCondensed>(s, cf, c));
    return v;
}

// every round replays the sequence from reset with fresh solvers, in blocks of `block` ticks per solver, the order
// of the solvers rotating from block to block; a tick's time is its fastest round's (the answers are the last
// round's: every solver is deterministic)
void run(const Sequence& s, const Settings& c, std::vector<Answer>& out) {
    out.assign(NSOLVERS, Answer{});
    for (auto& a : out) a.resize(s);
    std::vector<double> best(NSOLVERS * s.T, INFINITY);
    for (int round = 0; round < c.rounds; round++) {
        auto solvers = make_solvers(s, c);
        int b = 0;
        for (int64_t start = 0; start < s.T; start += c.block, b++) {
            for (int o = 0; o < NSOLVERS; o++) {
                const int i = (b + o + round) % NSOLVERS;
                Solver& sv = *solvers[i];
                if (!sv.supported()) continue;
                Answer& a = out[i];
                for (int64_t t = start; t < std::min<int64_t>(start + c.block, s.T); t++) {
                    const Tick k = s.tick(t);
                    int iters = 0;
                    const auto t0 = std::chrono::steady_clock::now();
                    const bool ok = sv.solve(k, &a.x[t * s.n], &a.y[t * s.m], iters);
                    const auto t1 = std::chrono::steady_clock::now();
                    const double ns = std::chrono::duration<double, std::nano>(t1 - t0).count();
                    best[i * s.T + t] = std::min(best[i * s.T + t], ns);
                    a.ok[t] = ok ? 1.0 : 0.0;
                    a.iters[t] = iters;
                }
            }
        }
    }
    for (int i = 0; i < NSOLVERS; i++)
        for (int64_t t = 0; t < s.T; t++) out[i].time[t] = best[i * s.T + t];
}

template <class T>
void read(std::ifstream& f, T* p, size_t n) {
    f.read(reinterpret_cast<char*>(p), static_cast<std::streamsize>(n * sizeof(T)));
    if (!f) throw std::runtime_error("the input file is shorter than its header says");
}

void write(std::ofstream& f, const std::vector<double>& v) {
    f.write(reinterpret_cast<const char*>(v.data()), static_cast<std::streamsize>(v.size() * sizeof(double)));
}

int main(int argc, char** argv) {
    if (argc < 3) {
        std::fprintf(stderr, "usage: dense_qp IN OUT [key=value ...]  (or --solvers)\n");
        return 2;
    }
    if (std::string(argv[1]) == "--solvers") {
        for (auto name : SOLVERS) std::printf("%s\n", name);
        return 0;
    }
    Settings c;
    for (int i = 3; i < argc; i++) {
        std::string a = argv[i];
        const auto eq = a.find('=');
        if (eq == std::string::npos) throw std::runtime_error("not key=value: " + a);
        const std::string k = a.substr(0, eq);
        const double v = std::atof(a.c_str() + eq + 1);
        if (k == "eps_abs") c.eps_abs = v;
        else if (k == "eps_rel") c.eps_rel = v;
        else if (k == "rho") c.rho = v;
        else if (k == "alpha") c.alpha = v;
        else if (k == "sigma") c.sigma = v;
        else if (k == "max_iter") c.max_iter = static_cast<int>(v);
        else if (k == "check_termination") c.check_termination = static_cast<int>(v);
        else if (k == "scaling") c.scaling = static_cast<int>(v);
        else if (k == "adaptive_rho") c.adaptive_rho = static_cast<int>(v);
        else if (k == "adaptive_rho_interval") c.adaptive_rho_interval = static_cast<int>(v);
        else if (k == "polishing") c.polishing = static_cast<int>(v);
        else if (k == "warm_starting") c.warm_starting = static_cast<int>(v);
        else if (k == "rounds") c.rounds = static_cast<int>(v);
        else if (k == "block") c.block = static_cast<int>(v);
        else if (k == "eiquadprog_normalise") EIQ_NORMALISE = v != 0.0;
        else if (k != "verbose") throw std::runtime_error("unknown setting " + k);
    }
    std::ifstream in(argv[1], std::ios::binary);
    if (!in) throw std::runtime_error(std::string("cannot read ") + argv[1]);
    int64_t count = 0;
    read(in, &count, 1);
    std::ofstream out(argv[2], std::ios::binary);
    for (int64_t q = 0; q < count; q++) {
        Sequence s;
        int64_t h[4];
        read(in, h, 4);
        s.n = h[0], s.m = h[1], s.nnz = h[2], s.T = h[3];
        s.Ai.resize(s.nnz), s.Ap.resize(s.n + 1);
        read(in, s.Ai.data(), s.nnz), read(in, s.Ap.data(), s.n + 1);
        s.P.resize(s.T * s.n), s.q.resize(s.T * s.n), s.A.resize(s.T * s.nnz), s.l.resize(s.T * s.m),
            s.u.resize(s.T * s.m);
        read(in, s.P.data(), s.P.size()), read(in, s.q.data(), s.q.size()), read(in, s.A.data(), s.A.size());
        read(in, s.l.data(), s.l.size()), read(in, s.u.data(), s.u.size());
        std::vector<Answer> answers;
        run(s, c, answers);
        for (const auto& a : answers) write(out, a.x), write(out, a.y), write(out, a.time), write(out, a.ok), write(out, a.iters);
    }
    return out ? 0 : 1;
}
