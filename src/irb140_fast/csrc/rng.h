/* rng.h (private): the one pseudo-random generator of the C, xoshiro256** seeded by
 * splitmix64 (the simulator's measurement noise, the numerical IK's restarts). Not part of
 * the C interface: the cffi cdef reads only the public headers. */
#ifndef IRBF_RNG_H
#define IRBF_RNG_H

/* The 4-word state s of seed (splitmix64 steps). */
void irbfi_rng_seed(unsigned long long* s, unsigned long long seed);
/* A uniform double in (0, 1) (53 random bits, never 0 or 1); advances s. */
double irbfi_rng_uniform(unsigned long long* s);

#endif
