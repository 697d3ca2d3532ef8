/* OSQP's solution polishing is not part of the C sources the osqp wheel ships (they are the embedded subset). The
 * controller never polishes (solver_settings: polishing False), so polish() refuses: it reports a failed polish and
 * leaves the ADMM solution as it is. */
#ifndef VKC_POLISH_SHIM_H
#define VKC_POLISH_SHIM_H

#include "osqp.h"

#ifdef __cplusplus
extern "C" {
#endif

OSQPInt polish(OSQPSolver* solver);

#ifdef __cplusplus
}
#endif

#endif
