/* linalg.h (private): small dense linear algebra of the simulator. Not part of the C
 * interface: the cffi cdef reads only the public headers (irbf_model.h, sim.h). */
#ifndef IRBF_LINALG_H
#define IRBF_LINALG_H

/* LU with partial pivoting of the m x m row-major matrix a, in place; piv (m) the row swaps.
 * Returns 1, or 0 if a is singular (a zero or non-finite pivot). */
int irbfi_lu_factor(double* a, int* piv, int m);
/* Solve a x = b in place (b (m) becomes x) with the factors of irbfi_lu_factor. */
void irbfi_lu_solve(const double* a, const int* piv, int m, double* b);
/* LU with partial pivoting for many solves with one matrix (the Newton matrix of SDIRK3): as
 * irbfi_lu_factor, but perm (m) is the composed row order (row i of the factors is row
 * perm[i] of a) and the diagonal holds the reciprocals 1 / u_kk, so irbfi_lu_solve_perm
 * gathers b once and multiplies instead of dividing. Returns 1, or 0 if a is singular or
 * m is outside 1..IRBFI_LU_MAX. */
#define IRBFI_LU_MAX 48  /* largest m of the _perm pair: 3 IRBF_MAX_DOF (q, qd, z) */
int irbfi_lu_factor_perm(double* a, int* perm, int m);
/* Solve a x = b in place (b (m) becomes x) with the factors of irbfi_lu_factor_perm. */
void irbfi_lu_solve_perm(const double* a, const int* perm, int m, double* b);
/* The transposed inverse inv_t (m x m, row-major: row j is column j of a^-1) from the
 * factors of irbfi_lu_factor_perm. */
void irbfi_lu_inverse_t(const double* lu, const int* perm, int m, double* inv_t);
/* x = a^-1 b (b, x (m), distinct) from inv_t of irbfi_lu_inverse_t: a sum of the rows of
 * inv_t, independent lanes (vectorised) instead of substitutions that wait on each other. */
void irbfi_inverse_t_apply(const double* inv_t, int m, const double* b, double* x);
/* Cholesky factor L (lower, in place; the strict upper triangle is left as is) of the
 * symmetric positive definite m x m row-major a. Returns 1, or 0 if a is not (numerically)
 * positive definite or not finite. */
int irbfi_cholesky_factor(double* a, int m);
/* Solve L L^T X = B in place for B (m x cols, row-major), L from irbfi_cholesky_factor. */
void irbfi_cholesky_solve(const double* l, int m, double* b, int cols);
/* Rotation vector w (3) (|w| <= pi) of the row-major rotation matrix R (9). */
void irbfi_log_so3(const double* R, double* w);

#endif
