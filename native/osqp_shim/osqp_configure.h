/* OSQP build configuration of vkc-gym's compiled core (what OSQP's CMake would generate): the built-in algebra,
 * full (non-embedded) API so the workspace is set up at run time, double precision, int indices, no printing,
 * no profiling. */
#ifndef OSQP_CONFIGURE_H
#define OSQP_CONFIGURE_H
#define OSQP_ALGEBRA_BUILTIN
#endif
