// The compiled core's dense QP solve (ControllerConfig.qp_solver = "eiquadprog"): eiquadprog's fixed-size
// Goldfarb-Idnani active-set solver (eiquadprog-rt.hpp, header-only, from the eiquadprog wheel) on the slack-condensed
// form of a layout's QP (controller.qp_layout). The QP is OSQP's, min ½ xᵀPx + qᵀx s.t. l ≤ Ax ≤ u with P diagonal;
// every slack variable of the layout has one entry c in A, in an equality row a·x + c ν = b of its own, so it is
// eliminated, ν = (b − a·x)/c, and its cost ½ w ν² becomes ½ (w/c²)(a·x − b)² on the other (free) variables:
//     H = diag(P_free) + Aₑᵀ W Aₑ,  g = q_free − Aₑᵀ W b,  W = diag(w/c²),
// the same minimiser exactly; the other rows (bounds, a differential base's wheel rows) stay as inequalities
// (eiquadprog's CI x + ci0 ≥ 0: a·x − l ≥ 0 and u − a·x ≥ 0). H and g are scaled to trace(H) = n_free before the
// solve (the minimiser unchanged): eiquadprog stops when its total violation is at most n_I ε trace(H) trace(L⁻ᵀ)
// 100, which the slack weights (1e4 to 1e6) would otherwise push above OSQP's own tolerance (benchmarks/dense_qp,
// docs/benchmarks.md). The slacks are recovered from x. One implementation: the QP of qp.hpp calls it.
#pragma once

#include <Eigen/Dense>
#include <eiquadprog/eiquadprog-rt.hpp>

#include "profile.hpp"

#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace vkc {

// the slack condensation of one layout, from its CSC pattern and slack variables (built once, at set_layout)
struct Condensation {
    int n = 0, m = 0, nf = 0, ne = 0, no = 0;      // variables, rows, free variables, condensed rows, other rows
    std::vector<int> free;                        // free variables, in order
    std::vector<int> slack_col, slack_row, slack_pos;  // per condensed row: its slack, the row, the slack's entry
    std::vector<int> other;                       // the other rows, in order
    struct Entry {
        int pos, row, col;  // A's data position → row (condensed or other index), free column
    };
    std::vector<Entry> eq_entries, other_entries;

    Condensation() = default;
    Condensation(int n_, int m_, const std::vector<int>& indptr, const std::vector<int>& indices,
                 const std::vector<int>& slack)
        : n(n_), m(m_) {
        std::vector<int> is_slack(n, 0), row_eq(m, -1), free_index(n, -1);
        for (int j : slack) is_slack.at(j) = 1;
        for (int j = 0; j < n; j++) {
            if (!is_slack[j]) {
                free_index[j] = nf++;
                free.push_back(j);
                continue;
            }
            if (indptr[j + 1] - indptr[j] != 1)
                throw std::invalid_argument("eiquadprog: slack variable " + std::to_string(j) +
                                            " has not exactly one entry in A (the condensed form needs its own row)");
            const int p = indptr[j], r = indices[p];
            if (row_eq[r] >= 0)
                throw std::invalid_argument("eiquadprog: row " + std::to_string(r) + " has two slack variables");
            row_eq[r] = ne++;
            slack_col.push_back(j), slack_row.push_back(r), slack_pos.push_back(p);
        }
        std::vector<int> row_other(m, -1);
        for (int r = 0; r < m; r++)
            if (row_eq[r] < 0) row_other[r] = no++, other.push_back(r);
        for (int j = 0; j < n; j++) {
            if (is_slack[j]) continue;
            for (int p = indptr[j]; p < indptr[j + 1]; p++) {
                const int r = indices[p];
                if (row_eq[r] >= 0) eq_entries.push_back({p, row_eq[r], free_index[j]});
                else other_entries.push_back({p, row_other[r], free_index[j]});
            }
        }
    }
};

// One QP's dense solver: the condensed data written in, eiquadprog solved, the full x (and OSQP's y) written out
class DenseSolver {
  public:
    virtual ~DenseSolver() = default;
    // (ok); status "ok" or why not, in OSQP's words where OSQP has them; x (n) and, when `duals`, y (m, OSQP's
    // sign: Px + q + Aᵀy = 0) written; iterations: eiquadprog's active-set iterations
    virtual bool solve(const double* P, const double* q, const double* A, const double* l, const double* u,
                       double* x, double* y, bool duals, int& iterations, std::string& status, Profile* prof,
                       int part) = 0;
    virtual void set_max_iter(int max_iter) = 0;
};

template <int NF, int NE, int NI>
class RtDenseSolver final : public DenseSolver {
  public:
    EIGEN_MAKE_ALIGNED_OPERATOR_NEW
    explicit RtDenseSolver(const Condensation& c) : c_(c) {
        Ae_.setZero(), CI_.setZero(), ce0_.setZero();
        qp_.reset(new eiquadprog::solvers::RtEiquadprog<NF, 0, NI>());
    }

    void set_max_iter(int max_iter) override { qp_->setMaxIter(max_iter); }

    bool solve(const double* P, const double* q, const double* A, const double* l, const double* u, double* x,
               double* y, bool duals, int& iterations, std::string& status, Profile* prof, int part) override {
        const Condensation& c = c_;
        for (int e = 0; e < NE; e++) {
            const int r = c.slack_row[e], j = c.slack_col[e];
            if (l[r] != u[r] || q[j] != 0.0) {
                iterations = 0;
                status = "eiquadprog: a slack's row is not an equality or the slack has a linear cost";
                return false;
            }
            const double cr = A[c.slack_pos[e]];
            w_[e] = P[j] / (cr * cr);
            b_[e] = l[r];
        }
        for (const auto& en : c.eq_entries) Ae_(en.row, en.col) = A[en.pos];
        H_.noalias() = Ae_.transpose() * w_.asDiagonal() * Ae_;
        for (int i = 0; i < NF; i++) H_(i, i) += P[c.free[i]], g_[i] = q[c.free[i]];
        g_.noalias() -= Ae_.transpose() * w_.cwiseProduct(b_);
        const double scale = NF / H_.trace();
        H_ *= scale, g_ *= scale;
        const int NO = NI / 2;
        for (const auto& en : c.other_entries) CI_(en.row, en.col) = A[en.pos], CI_(NO + en.row, en.col) = -A[en.pos];
        for (int o = 0; o < NO; o++) {
            const int r = c.other[o];
            ci0_[o] = l[r] > -BIG ? -l[r] : BIG;  // no bound: a row never violated
            ci0_[NO + o] = u[r] < BIG ? u[r] : BIG;
        }
        prof->lap(part);  // the condensed data
        const auto st = qp_->solve_quadprog(H_, g_, CE_, ce0_, CI_, ci0_, xs_);
        iterations = qp_->getIteratios();
        if (st != eiquadprog::solvers::RT_EIQUADPROG_OPTIMAL) {
            status = st == eiquadprog::solvers::RT_EIQUADPROG_INFEASIBLE        ? "primal infeasible"
                     : st == eiquadprog::solvers::RT_EIQUADPROG_MAX_ITER_REACHED ? "maximum iterations reached"
                     : st == eiquadprog::solvers::RT_EIQUADPROG_UNBOUNDED       ? "dual infeasible"
                                                                                 : "eiquadprog: redundant equalities";
            prof->lap(part + 1);
            return false;
        }
        for (int i = 0; i < NF; i++) x[c.free[i]] = xs_[i];
        r_.noalias() = b_ - Ae_ * xs_;
        for (int e = 0; e < NE; e++) x[c.slack_col[e]] = r_[e] / A[c.slack_pos[e]];
        if (duals) {
            for (int i = 0; i < c.m; i++) y[i] = 0.0;
            for (int e = 0; e < NE; e++) {  // the slack's stationarity: w ν + c y = 0
                const double cr = A[c.slack_pos[e]];
                y[c.slack_row[e]] = -P[c.slack_col[e]] * x[c.slack_col[e]] / cr;
            }
            const auto& mult = qp_->getLagrangeMultipliers();
            const auto& act = qp_->getActiveSet();
            for (int a = 0; a < qp_->getActiveSetSize(); a++) {  // Hx + g = CIᵀ μ: y = μ_upper − μ_lower
                const int k = act[a];
                y[c.other[k % NO]] += (k < NO ? -mult[a] : mult[a]) / scale;
            }
        }
        status = "ok";
        prof->lap(part + 1);  // the solve and the answer
        return true;
    }

  private:
    static constexpr double BIG = 1e20;  // |bound| at or above this is no bound (OSQP's infinity is 1e30)
    Condensation c_;
    std::unique_ptr<eiquadprog::solvers::RtEiquadprog<NF, 0, NI>> qp_;
    Eigen::Matrix<double, NE, NF> Ae_;
    Eigen::Matrix<double, NE, 1> w_, b_, r_;
    Eigen::Matrix<double, NF, NF> H_;
    Eigen::Matrix<double, NF, 1> g_, xs_;
    Eigen::Matrix<double, 0, NF> CE_;
    Eigen::Matrix<double, 0, 1> ce0_;
    Eigen::Matrix<double, NI, NF> CI_;
    Eigen::Matrix<double, NI, 1> ci0_;
};

// The fixed sizes (free variables, condensed rows, inequalities 2 × other rows) of the layouts of
// controller.qp_layout for arms of 6 and 7 joints: QP 1 (9, 6, 18; a differential base's two wheel rows: 22),
// QP 2 (2n, 18, 4n), the master-slave QP (3 + 2n, 12, 2(3 + 2n); wheels: + 4). nullptr for another size.
inline std::unique_ptr<DenseSolver> make_dense_solver(const Condensation& c) {
    const int nf = c.nf, ne = c.ne, ni = 2 * c.no;
#define VKC_DENSE(NF, NE, NI) \
    if (nf == NF && ne == NE && ni == NI) return std::make_unique<RtDenseSolver<NF, NE, NI>>(c);
    VKC_DENSE(9, 6, 18)
    VKC_DENSE(9, 6, 22)
    VKC_DENSE(12, 18, 24)
    VKC_DENSE(14, 18, 28)
    VKC_DENSE(15, 12, 30)
    VKC_DENSE(15, 12, 34)
    VKC_DENSE(17, 12, 34)
    VKC_DENSE(17, 12, 38)
#undef VKC_DENSE
    return nullptr;
}

}  // namespace vkc
