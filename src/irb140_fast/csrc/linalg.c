/* linalg.c: small dense linear algebra (LU) and the SO(3) logarithm (see linalg.h). */
#include <math.h>

#include "linalg.h"

/* LU with partial pivoting of the m x m row-major matrix a, in place. 0 if singular. */
int irbfi_lu_factor(double* a, int* piv, int m)
{
    for (int k = 0; k < m; ++k) {
        int p = k;
        for (int i = k + 1; i < m; ++i)
            if (fabs(a[i * m + k]) > fabs(a[p * m + k])) p = i;
        piv[k] = p;
        if (!(fabs(a[p * m + k]) > 0.0) || !isfinite(a[p * m + k])) return 0;
        if (p != k)
            for (int j = 0; j < m; ++j) {
                double tmp = a[k * m + j]; a[k * m + j] = a[p * m + j]; a[p * m + j] = tmp;
            }
        for (int i = k + 1; i < m; ++i) {
            double l = a[i * m + k] /= a[k * m + k];
            for (int j = k + 1; j < m; ++j) a[i * m + j] -= l * a[k * m + j];
        }
    }
    return 1;
}

/* Solve with the factors of lu_factor: every row swap first (the factorisation swapped whole
 * rows, multipliers included), then L and U. */
void irbfi_lu_solve(const double* a, const int* piv, int m, double* b)
{
    for (int k = 0; k < m; ++k) {
        double tmp = b[k]; b[k] = b[piv[k]]; b[piv[k]] = tmp;
    }
    for (int k = 0; k < m; ++k)
        for (int i = k + 1; i < m; ++i) b[i] -= a[i * m + k] * b[k];
    for (int k = m - 1; k >= 0; --k) {
        for (int j = k + 1; j < m; ++j) b[k] -= a[k * m + j] * b[j];
        b[k] /= a[k * m + k];
    }
}

int irbfi_lu_factor_perm(double* a, int* perm, int m)
{
    if (m < 1 || m > IRBFI_LU_MAX) return 0;
    for (int i = 0; i < m; ++i) perm[i] = i;
    for (int k = 0; k < m; ++k) {
        int p = k;
        for (int i = k + 1; i < m; ++i)
            if (fabs(a[i * m + k]) > fabs(a[p * m + k])) p = i;
        if (!(fabs(a[p * m + k]) > 0.0) || !isfinite(a[p * m + k])) return 0;
        if (p != k) {
            int tp = perm[k]; perm[k] = perm[p]; perm[p] = tp;
            for (int j = 0; j < m; ++j) {
                double tmp = a[k * m + j]; a[k * m + j] = a[p * m + j]; a[p * m + j] = tmp;
            }
        }
        const double inv = 1.0 / a[k * m + k];
        a[k * m + k] = inv;
        for (int i = k + 1; i < m; ++i) {
            double l = a[i * m + k] *= inv;
            for (int j = k + 1; j < m; ++j) a[i * m + j] -= l * a[k * m + j];
        }
    }
    return 1;
}

/* Row-oriented substitutions (a dot product per row, contiguous in the row-major factors),
 * two partial sums per row so the additions need not wait on each other. */
void irbfi_lu_solve_perm(const double* a, const int* perm, int m, double* b)
{
    double x[IRBFI_LU_MAX];
    for (int i = 0; i < m; ++i) x[i] = b[perm[i]];
    for (int i = 1; i < m; ++i) {
        const double* row = a + i * m;
        double s0 = x[i], s1 = 0.0;
        int k = 0;
        for (; k + 1 < i; k += 2) { s0 -= row[k] * x[k]; s1 -= row[k + 1] * x[k + 1]; }
        if (k < i) s0 -= row[k] * x[k];
        x[i] = s0 + s1;
    }
    for (int i = m - 1; i >= 0; --i) {
        const double* row = a + i * m;
        double s0 = x[i], s1 = 0.0;
        int j = i + 1;
        for (; j + 1 < m; j += 2) { s0 -= row[j] * x[j]; s1 -= row[j + 1] * x[j + 1]; }
        if (j < m) s0 -= row[j] * x[j];
        x[i] = (s0 + s1) * row[i];
    }
    for (int i = 0; i < m; ++i) b[i] = x[i];
}

void irbfi_lu_inverse_t(const double* lu, const int* perm, int m, double* inv_t)
{
    for (int j = 0; j < m; ++j) {
        double* col = inv_t + j * m;
        for (int i = 0; i < m; ++i) col[i] = i == j ? 1.0 : 0.0;
        irbfi_lu_solve_perm(lu, perm, m, col);
    }
}

void irbfi_inverse_t_apply(const double* restrict inv_t, int m, const double* restrict b,
                           double* restrict x)
{
    for (int i = 0; i < m; ++i) x[i] = 0.0;
    for (int j = 0; j < m; ++j) {
        const double bj = b[j], *row = inv_t + j * m;
        for (int i = 0; i < m; ++i) x[i] += row[i] * bj;
    }
}

int irbfi_cholesky_factor(double* a, int m)
{
    for (int j = 0; j < m; ++j) {
        double d = a[j * m + j];
        for (int k = 0; k < j; ++k) d -= a[j * m + k] * a[j * m + k];
        if (!(d > 0.0) || !isfinite(d)) return 0;
        d = sqrt(d);
        a[j * m + j] = d;
        for (int i = j + 1; i < m; ++i) {
            double v = a[i * m + j];
            for (int k = 0; k < j; ++k) v -= a[i * m + k] * a[j * m + k];
            a[i * m + j] = v / d;
        }
    }
    return 1;
}

/* Forward substitution with L, then back substitution with L^T, all columns of B at once
 * (row operations on the row-major B). */
void irbfi_cholesky_solve(const double* l, int m, double* b, int cols)
{
    for (int i = 0; i < m; ++i) {
        double* bi = b + i * cols;
        for (int k = 0; k < i; ++k) {
            const double lik = l[i * m + k], *bk = b + k * cols;
            for (int c = 0; c < cols; ++c) bi[c] -= lik * bk[c];
        }
        for (int c = 0; c < cols; ++c) bi[c] /= l[i * m + i];
    }
    for (int i = m - 1; i >= 0; --i) {
        double* bi = b + i * cols;
        for (int k = i + 1; k < m; ++k) {
            const double lki = l[k * m + i], *bk = b + k * cols;
            for (int c = 0; c < cols; ++c) bi[c] -= lki * bk[c];
        }
        for (int c = 0; c < cols; ++c) bi[c] /= l[i * m + i];
    }
}

/* Rotation vector (|w| <= pi) of the row-major rotation R, as cartesian.log_so3. */
void irbfi_log_so3(const double* R, double* w)
{
    double v[3] = {0.5 * (R[7] - R[5]), 0.5 * (R[2] - R[6]), 0.5 * (R[3] - R[1])};
    double s = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);  /* sin(theta) */
    double c = 0.5 * (R[0] + R[4] + R[8] - 1.0);                /* cos(theta) */
    double th = atan2(s, c);
    if (c > -0.9) {  /* well away from pi: the skew part is accurate */
        double f = s > 1e-300 ? th / s : 1.0;
        for (int i = 0; i < 3; ++i) w[i] = f * v[i];
        return;
    }
    /* Near pi the axis comes from the symmetric part: R + R^T = 2c I + 2(1 - c) a a^T. */
    double B[9];
    int k = 0;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
            B[i * 3 + j] = 0.5 * (R[i * 3 + j] + R[j * 3 + i]) - (i == j ? c : 0.0);
    if (B[4] > B[k * 4]) k = 1;
    if (B[8] > B[k * 4]) k = 2;
    double scale = sqrt(B[k * 4] * (1.0 - c)), a[3], norm = 0.0, dot = 0.0;
    for (int i = 0; i < 3; ++i) {
        a[i] = B[i * 3 + k] / scale;
        norm += a[i] * a[i];
    }
    norm = sqrt(norm);
    for (int i = 0; i < 3; ++i) {
        a[i] /= norm;
        dot += a[i] * v[i];
    }
    for (int i = 0; i < 3; ++i) w[i] = (dot < 0.0 ? -a[i] : a[i]) * th;
}
