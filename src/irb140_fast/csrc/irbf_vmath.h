/* irbf_vmath.h: vector math for the generated kernels (header only, all static inline).
 *
 * irbf_sincos4 computes sin and cos of 4 doubles at once. The generated single-state
 * kernels call it on the joint angles (instead of one libm sincos per joint), and the batch
 * kernels on the lanes of IRBF_W states (see irbf_vsincos below), with the same operations
 * per element, so a batch row is bit-identical to the single-state call.
 *
 * Algorithm (fdlibm's, made branch-free): k = nearest integer to x 2/pi; r = x - k pi/2
 * by Cody-Waite reduction with pi/2 split in three 33-bit parts plus a tail (exact products
 * for |k| < 2^20), kept as a double-double r = y0 + y1; then fdlibm's minimax polynomials
 * for sin and cos on [-pi/4, pi/4] (degree 13 and 14, with the y1 correction); the quadrant
 * k mod 4 picks and signs the results. Accuracy, in ulps of the exact value, for
 * |x| <= IRBF_SINCOS_MAX: documented bound 2 ulp; measured max 1.05 ulp for |x| <= 1, 1.43
 * for |x| <= 2 pi, 1.50 for |x| <= 1e5 (4 million angles each; the largest errors are where
 * the result lies just below a power of two). tests/codegen/test_vsincos.py checks the bound
 * on millions of angles against long-double sinl/cosl. Outside that range, and for NaN/inf,
 * each such lane is recomputed by libm, so the results stay correct everywhere. Needs no
 * -ffast-math (the rounding constant must not be reassociated away) and no FMA.
 *
 * With GCC or clang the vectors are GCC vector extensions; elsewhere (or with
 * IRBF_NO_VECTOR_EXT) the same code runs per element on plain arrays. */
#ifndef IRBF_VMATH_H
#define IRBF_VMATH_H
#include <math.h>
#include <stdint.h>
#include <string.h>

#define IRBF_SINCOS_MAX 1.0e5

/* fdlibm constants (e_rem_pio2.c, k_sin.c, k_cos.c). */
#define IRBF_INVPIO2 6.36619772367581382433e-01
#define IRBF_PIO2_1 1.57079632673412561417e+00
#define IRBF_PIO2_2 6.07710050630396597660e-11
#define IRBF_PIO2_2T 2.02226624879595063154e-21
#define IRBF_PIO2_3 2.02226624871116645580e-21
#define IRBF_PIO2_3T 8.47842766036889956997e-32
#define IRBF_ROUND 6755399441055744.0 /* 1.5 * 2^52: x + it - it rounds x to an integer */
#define IRBF_S1 -1.66666666666666324348e-01
#define IRBF_S2 8.33333333332248946124e-03
#define IRBF_S3 -1.98412698298579493134e-04
#define IRBF_S4 2.75573137070700676789e-06
#define IRBF_S5 -2.50507602534068634195e-08
#define IRBF_S6 1.58969099521155010221e-10
#define IRBF_C1 4.16666666666666019037e-02
#define IRBF_C2 -1.38888888888741095749e-03
#define IRBF_C3 2.48015872894767294178e-05
#define IRBF_C4 -2.75573143513906633035e-07
#define IRBF_C5 2.08757232129817482790e-09
#define IRBF_C6 -1.13596475577881948265e-11

/* The body is written once, for any element type D (a double or a vector of doubles) with
 * its integer type I of the same size; AND/OR/XOR act on the bits through I. Reduction,
 * polynomials and selection, in the order fdlibm evaluates them. */
#define IRBF_SINCOS_BODY(D, I, x, s_out, c_out, BITS, DBL)                                    \
    do {                                                                                      \
        const D fr_ = (x) * IRBF_INVPIO2 + IRBF_ROUND;                                        \
        const I quad_ = BITS(fr_);                                                            \
        const D fn_ = fr_ - IRBF_ROUND;                                                       \
        D r_ = (x) - fn_ * IRBF_PIO2_1;                                                       \
        D w_ = fn_ * IRBF_PIO2_2;                                                             \
        D t_ = r_;                                                                            \
        r_ = t_ - w_;                                                                         \
        w_ = fn_ * IRBF_PIO2_2T - ((t_ - r_) - w_);                                           \
        t_ = r_;                                                                              \
        w_ = fn_ * IRBF_PIO2_3;                                                               \
        r_ = t_ - w_;                                                                         \
        w_ = fn_ * IRBF_PIO2_3T - ((t_ - r_) - w_);                                           \
        const D y0_ = r_ - w_;                                                                \
        const D y1_ = (r_ - y0_) - w_;                                                        \
        const D z_ = y0_ * y0_;                                                               \
        const D zz_ = z_ * z_;                                                                \
        const D rs_ = IRBF_S2 + z_ * (IRBF_S3 + z_ * IRBF_S4) + z_ * zz_ * (IRBF_S5 + z_ * IRBF_S6); \
        const D v_ = z_ * y0_;                                                                \
        const D sn_ = y0_ - ((z_ * (0.5 * y1_ - v_ * rs_) - y1_) - v_ * IRBF_S1);             \
        const D rc_ = z_ * (IRBF_C1 + z_ * (IRBF_C2 + z_ * IRBF_C3))                          \
                      + zz_ * zz_ * (IRBF_C4 + z_ * (IRBF_C5 + z_ * IRBF_C6));                \
        const D hz_ = 0.5 * z_;                                                               \
        const D wc_ = 1.0 - hz_;                                                              \
        const D cs_ = wc_ + (((1.0 - wc_) - hz_) + (z_ * rc_ - y0_ * y1_));                   \
        const I odd_ = -(quad_ & 1);               /* all ones in quadrants 1 and 3 */        \
        const I sns_ = (quad_ & 2) << 62;          /* sin < 0 in quadrants 2, 3 */            \
        const I cns_ = ((quad_ + 1) & 2) << 62;    /* cos < 0 in quadrants 1, 2 */            \
        const I sb_ = BITS(sn_), cb_ = BITS(cs_);                                             \
        (s_out) = DBL((((sb_ & ~odd_) | (cb_ & odd_)) ^ sns_));                               \
        (c_out) = DBL((((cb_ & ~odd_) | (sb_ & odd_)) ^ cns_));                               \
    } while (0)

static inline uint64_t irbf_bits_(double x)
{
    uint64_t u;
    memcpy(&u, &x, sizeof u);
    return u;
}

static inline double irbf_dbl_(uint64_t u)
{
    double x;
    memcpy(&x, &u, sizeof x);
    return x;
}

/* One element (the portable path, and the lanes' libm fallback test). */
static inline void irbf_sincos1(double x, double* s, double* c)
{
    if (!(fabs(x) <= IRBF_SINCOS_MAX)) { /* also NaN */
        *s = sin(x);
        *c = cos(x);
        return;
    }
    IRBF_SINCOS_BODY(double, uint64_t, x, *s, *c, irbf_bits_, irbf_dbl_);
}

#if (defined(__GNUC__) || defined(__clang__)) && !defined(IRBF_NO_VECTOR_EXT)
#define IRBF_VECTOR_EXT 1
/* Lanes of a batch kernel: one vector register of the lane instruction set (below), 8
 * doubles for AVX-512F, 4 for AVX2 (-DIRBF_LANE_AVX2). */
#ifdef IRBF_LANE_AVX2
#define IRBF_W 4
#define IRBF_LANE_ISA "avx2"
#else
#define IRBF_W 8
#define IRBF_LANE_ISA "avx512f"
#endif
typedef double irbf_vd __attribute__((vector_size(8 * IRBF_W)));
typedef uint64_t irbf_vi __attribute__((vector_size(8 * IRBF_W)));
typedef double irbf_v4d __attribute__((vector_size(32)));
typedef uint64_t irbf_v4i __attribute__((vector_size(32)));
#define IRBF_VBITS4_(v) ((irbf_v4i)(v))
#define IRBF_VDBL4_(v) ((irbf_v4d)(v))
#define IRBF_VBITS_(v) ((irbf_vi)(v))
#define IRBF_VDBL_(v) ((irbf_vd)(v))

/* sin and cos of x[0..3]. Pointers, not vector values, cross the call (no ABI warnings
 * when the caller is compiled without AVX); always inlined. */
static inline void irbf_sincos4(const double* x, double* s, double* c)
{
    irbf_v4d xv, sv, cv;
    memcpy(&xv, x, sizeof xv);
    IRBF_SINCOS_BODY(irbf_v4d, irbf_v4i, xv, sv, cv, IRBF_VBITS4_, IRBF_VDBL4_);
    memcpy(s, &sv, sizeof sv);
    memcpy(c, &cv, sizeof cv);
    for (int k = 0; k < 4; ++k)
        if (!(fabs(x[k]) <= IRBF_SINCOS_MAX)) {
            s[k] = sin(x[k]);
            c[k] = cos(x[k]);
        }
}

/* sin and cos of the IRBF_W lanes of *x (batch kernels). A macro, so that the vector code
 * is compiled for the instruction set of the function using it (target clones). */
#define irbf_vsincos(x, s, c)                                                                 \
    do {                                                                                      \
        const irbf_vd xv_ = (x);                                                              \
        irbf_vd sv_, cv_;                                                                     \
        IRBF_SINCOS_BODY(irbf_vd, irbf_vi, xv_, sv_, cv_, IRBF_VBITS_, IRBF_VDBL_);           \
        for (int k_ = 0; k_ < IRBF_W; ++k_)                                                   \
            if (!(fabs(xv_[k_]) <= IRBF_SINCOS_MAX)) {                                        \
                sv_[k_] = sin(xv_[k_]);                                                       \
                cv_[k_] = cos(xv_[k_]);                                                       \
            }                                                                                 \
        (s) = sv_;                                                                            \
        (c) = cv_;                                                                            \
    } while (0)

#define IRBF_INLINE inline __attribute__((always_inline))

/* x in every lane. */
#define irbf_vsplat(x) ((x) - (irbf_vd){0.0}) /* x - 0 is x, also for -0 and NaN */

#define irbf_vzero() irbf_vsplat(0.0)

/* Rows x[k*len .. k*len+len) of IRBF_W consecutive states into lanes k of v[0..len). */
static IRBF_INLINE void irbf_vgather(irbf_vd* v, const double* x, int len)
{
    for (int j = 0; j < len; ++j) {
        double lane[IRBF_W];
        for (int k = 0; k < IRBF_W; ++k) lane[k] = x[k * len + j];
        memcpy(&v[j], lane, sizeof lane);
    }
}

/* The inverse of irbf_vgather. */
static IRBF_INLINE void irbf_vscatter(double* x, const irbf_vd* v, int len)
{
    for (int j = 0; j < len; ++j) {
        double lane[IRBF_W];
        memcpy(lane, &v[j], sizeof lane);
        for (int k = 0; k < IRBF_W; ++k) x[k * len + j] = lane[k];
    }
}

/* acc += v[j] * 0.0 for every j: a lane of acc becomes NaN iff one of its entries is NaN or
 * inf (x * 0.0 is +-0 for finite x); branch-free, and no -ffinite-math-only needed. */
static IRBF_INLINE void irbf_vnonfinite(irbf_vd* acc, const irbf_vd* v, int len)
{
    for (int j = 0; j < len; ++j) *acc += v[j] * 0.0;
}

/* 1 if some lane of *acc is nonzero (NaN). */
static IRBF_INLINE int irbf_vany(const irbf_vd* acc)
{
    int bad = 0;
    for (int k = 0; k < IRBF_W; ++k) bad |= (*acc)[k] != 0.0;
    return bad;
}

/* The lane code of a batch kernel is compiled once, for IRBF_LANE_ISA only (a target
 * attribute), and runs only if the CPU has it (irbf_lanes_ok); elsewhere the batch is the
 * per-row loop. One version, not target clones: each clone recompiles the whole lane body,
 * and lane vectors wider than the registers (8 doubles on AVX2 or SSE2) were slower than the
 * per-row loop. AVX-512F includes FMA and GNU C modes contract a*b+c by default, so
 * contraction is turned off: a lane rounds as the single-state kernel does (bit-identical
 * rows). GCC only (clang has no optimize attribute): other compilers run the per-row loop.
 * IRBF_NO_CLONES (the sanitizer builds) compiles the lanes for the baseline instruction set
 * and always runs them, so they are checked there too. */
#if defined(IRBF_NO_CLONES)
#define IRBF_LANE_TARGET
#define irbf_lanes_ok() 1
#elif defined(__x86_64__) && !defined(__clang__) && defined(__has_attribute)
#if __has_attribute(target) && __has_attribute(optimize)
#define IRBF_LANE_TARGET __attribute__((target(IRBF_LANE_ISA), optimize("fp-contract=off")))
#define irbf_lanes_ok() __builtin_cpu_supports(IRBF_LANE_ISA)
#endif
#endif
#ifndef IRBF_LANE_TARGET
#define IRBF_LANE_TARGET
#define irbf_lanes_ok() 0
#endif

/* sign(x) per lane: -1, 0 or 1 (0 for NaN), as irbf_sign. */
#define irbf_vsign(x) __builtin_convertvector(((x) < 0.0) - ((x) > 0.0), irbf_vd)
#else
#define IRBF_VECTOR_EXT 0
static inline void irbf_sincos4(const double* x, double* s, double* c)
{
    for (int k = 0; k < 4; ++k) irbf_sincos1(x[k], &s[k], &c[k]);
}
#endif

/* sin and cos of x[0..n): groups of 4, the last one padded with zeros. */
static inline void irbf_sincos_n(const double* x, int n, double* s, double* c)
{
    int i = 0;
    for (; i + 4 <= n; i += 4) irbf_sincos4(x + i, s + i, c + i);
    if (i < n) {
        double xs[4] = {0.0, 0.0, 0.0, 0.0}, ss[4], cs[4];
        for (int k = 0; i + k < n; ++k) xs[k] = x[i + k];
        irbf_sincos4(xs, ss, cs);
        for (int k = 0; i + k < n; ++k) {
            s[i + k] = ss[k];
            c[i + k] = cs[k];
        }
    }
}

#endif
