/* rng.c: the generator of rng.h, and the measurement noise (Gaussian by Box-Muller). */
#include <math.h>
#include <string.h>

#include "rng.h"
#include "sim_internal.h"

static unsigned long long rotl(unsigned long long x, int k) { return (x << k) | (x >> (64 - k)); }

void irbfi_rng_seed(unsigned long long* s, unsigned long long seed)
{
    for (int i = 0; i < 4; ++i) {  /* splitmix64 */
        unsigned long long z = (seed += 0x9E3779B97F4A7C15ULL);
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
        s[i] = z ^ (z >> 31);
    }
}

double irbfi_rng_uniform(unsigned long long* s)
{
    unsigned long long result = rotl(s[1] * 5, 7) * 9, t = s[1] << 17;
    s[2] ^= s[0]; s[3] ^= s[1]; s[1] ^= s[2]; s[0] ^= s[3];
    s[2] ^= t; s[3] = rotl(s[3], 45);
    return ((double)(result >> 11) + 0.5) * (1.0 / 9007199254740992.0);
}

static double rng_normal(unsigned long long* s)
{
    double u1 = irbfi_rng_uniform(s), u2 = irbfi_rng_uniform(s);
    return sqrt(-2.0 * log(u1)) * cos(6.283185307179586 * u2);
}

void irbf_sim_seed(irbf_sim_state* st, unsigned long long seed)
{
    irbfi_rng_seed(st->rng, seed);
    st->steps = 0;
    st->status = IRBF_SIM_OK;
    st->bad_joint = -1;
    st->bad_what = IRBF_BAD_Q;
    st->bad_time = 0.0;
    st->first_limit_time = -1.0;
    st->first_limit_joint = -1;
    memset(st->tau, 0, sizeof st->tau);
    memset(st->noise, 0, sizeof st->noise);
    memset(st->sat_time, 0, sizeof st->sat_time);
    memset(st->limit_time, 0, sizeof st->limit_time);
    st->jac_valid = 0;
    st->k_valid = 0;
    st->jacobians = 0;
    st->newton_iterations = 0;
    st->splits = 0;
    st->jac_hg = 0.0;
    st->newton_eta = 1.0;
}

void irbfi_draw_noise(const irbf_sim* s, irbf_sim_state* st)
{
    const int n = s->plant->n;
    for (int j = 0; j < n; ++j) {
        st->noise[j] = s->noise_q ? s->noise_q[j] * rng_normal(st->rng) : 0.0;
        st->noise[n + j] = s->noise_qd ? s->noise_qd[j] * rng_normal(st->rng) : 0.0;
    }
}
