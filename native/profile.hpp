// The compiled core's per-part timers (VKCCore.set_profile, python -m controller.bench --profile). Off (the default)
// each lap is one predictable branch. Parts: the Pinocchio pass, the rest of the kinematics (virtual end-effector,
// VKC, poses), the measures (per-arm SVD and the trace contractions of (12)/(14)), the QP rows, each QP's update
// (vectors and checks), factorisation (OSQP's matrix update and KKT refactorisation, or its set-up) and solve (ADMM
// iterations), the output.
#pragma once

#include <chrono>

namespace vkc {

enum Part {
    P_PINOCCHIO,
    P_KINEMATICS,
    P_MEASURES,
    P_ROWS,
    P_QP1_UPDATE,
    P_QP1_FACTOR,
    P_QP1_SOLVE,
    P_QP2_UPDATE,
    P_QP2_FACTOR,
    P_QP2_SOLVE,
    P_OUTPUT,
    N_PARTS
};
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

}  // namespace vkc
