// Small exact rotation helpers of the compiled core: each mirrors the function of controller/rotations.py of the
// same name, operation by operation (so both backends round alike).
#pragma once

#include <array>
#include <cmath>

namespace vkc {

using M3 = std::array<std::array<double, 3>, 3>;
using V3 = std::array<double, 3>;
using Q4 = std::array<double, 4>;

// rotations.matmul3
inline M3 matmul3(const M3& A, const M3& B) {
    M3 C;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) C[i][j] = A[i][0] * B[0][j] + A[i][1] * B[1][j] + A[i][2] * B[2][j];
    return C;
}

// rotations.matvec3
inline V3 matvec3(const M3& A, const V3& x) {
    V3 y;
    for (int i = 0; i < 3; i++) y[i] = A[i][0] * x[0] + A[i][1] * x[1] + A[i][2] * x[2];
    return y;
}

// rotations.quat_from_elements: (w, x, y, z), w ≥ 0
inline Q4 quat_from_elements(double r00, double r01, double r02, double r10, double r11, double r12, double r20,
                             double r21, double r22) {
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

// rotations.quat_fast
inline Q4 quat_fast(const M3& r) {
    return quat_from_elements(r[0][0], r[0][1], r[0][2], r[1][0], r[1][1], r[1][2], r[2][0], r[2][1], r[2][2]);
}

// rotations.quat_multiply_floats
inline Q4 qmul(const Q4& a, const Q4& b) {
    return {a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3], a[0] * b[1] + b[0] * a[1] + a[2] * b[3] - a[3] * b[2],
            a[0] * b[2] + b[0] * a[2] + a[3] * b[1] - a[1] * b[3], a[0] * b[3] + b[0] * a[3] + a[1] * b[2] - a[2] * b[1]};
}

// rotations.matrix_rows_from_quat
inline M3 matrix_rows_from_quat(const Q4& Q) {
    double w = Q[0], x = Q[1], y = Q[2], z = Q[3];
    return {{{1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)},
             {2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)},
             {2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)}}};
}

// (Δε, M, *Q short way) of (5)-(6): rotations.qerror_rows
inline void qerror_rows(const Q4& Q, Q4 Qd, V3& err, M3& M, Q4& Qd_out) {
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

// N *ω, the feed-forward term of (6): rotations.qerror_feedforward_times
inline V3 qerror_feedforward_times(const Q4& Q, Q4 Qd, const V3& w) {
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

// Python's float modulo (the result has the divisor's sign): the angle wrap of the posture term
inline double py_mod(double a, double b) {
    double r = std::fmod(a, b);
    if (r != 0.0) {
        if ((b < 0) != (r < 0)) r += b;
    } else {
        r = std::copysign(0.0, b);
    }
    return r;
}

}  // namespace vkc
