/* The one entry point of SuiteSparse AMD that OSQP's QDLDL interface calls, for building OSQP's own C sources
 * (shipped in the osqp wheel without AMD) into vkc-gym's compiled controller core. amd_order.c implements it as an
 * exact minimum-degree ordering: adequate for the controller's KKT systems (≤ a few hundred rows, ordered once at
 * set-up). Only the ordering differs from the osqp wheel's solver; the factorisation and ADMM are OSQP's code. */
#ifndef VKC_AMD_SHIM_H
#define VKC_AMD_SHIM_H

#include "osqp_api_types.h"

#define AMD_INFO 20
#define AMD_OK 0
#define AMD_OUT_OF_MEMORY (-1)
#define AMD_INVALID (-2)

#ifdef __cplusplus
extern "C" {
#endif

/* P (n) receives a fill-reducing permutation of the symmetric pattern of the CSC matrix (Ap, Ai) (upper, lower or
 * both triangles; the diagonal is ignored). Control and Info are accepted for AMD's signature and ignored. */
OSQPInt amd_order(OSQPInt n, const OSQPInt Ap[], const OSQPInt Ai[], OSQPInt P[], OSQPFloat Control[],
                  OSQPFloat Info[]);
OSQPInt amd_l_order(OSQPInt n, const OSQPInt Ap[], const OSQPInt Ai[], OSQPInt P[], OSQPFloat Control[],
                    OSQPFloat Info[]);

#ifdef __cplusplus
}
#endif

#endif
