/* linalg.h (private): small dense linear algebra of the simulator. Not part of the C
 * interface: the cffi cdef reads only the public headers (irbf_model.h, sim.h). */
#ifndef IRBF_LINALG_H
#define IRBF_LINALG_H

/* LU with partial pivoting of the m x m row-major matrix a, in place; piv (m) the row swaps.
 * Returns 1, or 0 if a is singular (a zero or non-finite pivot). */
int irbfi_lu_factor(double* a, int* piv, int m);
/* Solve a x = b in place (b (m) becomes x) with the factors of irbfi_lu_factor. */
void irbfi_lu_solve(const double* a, const int* piv, int m, double* b);
/* Rotation vector w (3) (|w| <= pi) of the row-major rotation matrix R (9). */
void irbfi_log_so3(const double* R, double* w);

#endif
