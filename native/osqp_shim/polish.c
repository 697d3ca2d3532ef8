#include "polish.h"

OSQPInt polish(OSQPSolver* solver) {
    solver->info->status_polish = OSQP_POLISH_FAILED;
    return 0; /* not an error: the unpolished ADMM solution stands */
}
