/* Exact minimum-degree ordering on the elimination graph (see amd.h). O(n^2) memory and O(n^3) time worst case:
 * fine for the controller's small KKT systems, run once per OSQP set-up. Ties go to the lowest index, so the
 * ordering is deterministic. */
#include <stdlib.h>
#include <string.h>

#include "amd.h"

OSQPInt amd_order(OSQPInt n, const OSQPInt Ap[], const OSQPInt Ai[], OSQPInt P[], OSQPFloat Control[],
                  OSQPFloat Info[]) {
    (void)Control;
    (void)Info;
    if (n < 0 || !Ap || !Ai || !P) return AMD_INVALID;
    if (n == 0) return AMD_OK;
    unsigned char* adj = (unsigned char*)calloc((size_t)n * (size_t)n, 1);
    unsigned char* done = (unsigned char*)calloc((size_t)n, 1);
    OSQPInt* degree = (OSQPInt*)calloc((size_t)n, sizeof(OSQPInt));
    OSQPInt* nbr = (OSQPInt*)malloc((size_t)n * sizeof(OSQPInt));
    if (!adj || !done || !degree || !nbr) {
        free(adj), free(done), free(degree), free(nbr);
        return AMD_OUT_OF_MEMORY;
    }
    for (OSQPInt j = 0; j < n; j++) {
        for (OSQPInt k = Ap[j]; k < Ap[j + 1]; k++) {
            OSQPInt i = Ai[k];
            if (i < 0 || i >= n) {
                free(adj), free(done), free(degree), free(nbr);
                return AMD_INVALID;
            }
            if (i != j) adj[(size_t)i * n + j] = adj[(size_t)j * n + i] = 1;
        }
    }
    for (OSQPInt i = 0; i < n; i++)
        for (OSQPInt j = 0; j < n; j++) degree[i] += adj[(size_t)i * n + j];
    for (OSQPInt step = 0; step < n; step++) {
        OSQPInt best = -1;
        for (OSQPInt i = 0; i < n; i++)
            if (!done[i] && (best < 0 || degree[i] < degree[best])) best = i;
        P[step] = best;
        done[best] = 1;
        /* eliminate best: its remaining neighbours become a clique */
        OSQPInt m = 0;
        for (OSQPInt j = 0; j < n; j++)
            if (!done[j] && adj[(size_t)best * n + j]) nbr[m++] = j;
        for (OSQPInt a = 0; a < m; a++) {
            OSQPInt u = nbr[a];
            adj[(size_t)u * n + best] = adj[(size_t)best * n + u] = 0;
            degree[u]--;
            for (OSQPInt b = a + 1; b < m; b++) {
                OSQPInt v = nbr[b];
                if (!adj[(size_t)u * n + v]) {
                    adj[(size_t)u * n + v] = adj[(size_t)v * n + u] = 1;
                    degree[u]++;
                    degree[v]++;
                }
            }
        }
    }
    free(adj), free(done), free(degree), free(nbr);
    return AMD_OK;
}

OSQPInt amd_l_order(OSQPInt n, const OSQPInt Ap[], const OSQPInt Ai[], OSQPInt P[], OSQPFloat Control[],
                    OSQPFloat Info[]) {
    return amd_order(n, Ap, Ai, P, Control, Info);
}
