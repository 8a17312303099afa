/* Shared helpers of the environment FMUs (Disturbances, Instruments, Schedule): the seeded
 * pseudo-random generator, the Gaussian variates and the sample-instant
 * arithmetic. Header-only (static inline) so that each FMU stays one model file + this header;
 * no global state.
 *
 * Pseudo-random numbers (docs/environment-fmus.md has the full statement):
 *   * generator: xoshiro256** 1.0 (D. Blackman, S. Vigna, "Scrambled linear pseudorandom
 *     number generators", ACM TOMS 47(4), 2021; reference code prng.di.unimi.it), 256-bit state;
 *   * seeding: the four state words are the first four outputs of splitmix64 (Steele, Lea,
 *     Flood 2014; the seeding Vigna recommends) started at
 *         x0 = ((uint64)(uint32)seed << 32) | ((uint64)stream << 16) | channel
 *     with stream 1 = Disturbances, 2 = Instruments and channel = 1..n, so every channel of
 *     every block has its own stream and the same seed gives unrelated streams in the two blocks;
 *   * uniform variates: U = (next() >> 11) * 2^-53 in [0, 1) (53 random bits);
 *   * Gaussian variates: Marsaglia's polar method (Marsaglia & Bray 1964): a = 2U1 - 1,
 *     b = 2U2 - 1, s = a^2 + b^2, rejected unless 0 < s < 1; f = sqrt(-2 ln(s) / s) gives the
 *     two independent N(0,1) variates a f (returned first) and b f (kept as the spare and
 *     returned by the next call). Only +, -, *, /, sqrt (all exactly rounded in IEEE 754) and
 *     log are used: the sequence is bit-identical on every platform with IEEE-754 doubles, no
 *     floating-point contraction (-std=c99 implies -ffp-contract=off in GCC) and a libm whose
 *     log agrees; identical across tools and runs on the same platform.
 *
 * The generator state (4 x 64 bit) lives in the FMU state xs[] as eight doubles, each holding a
 * 32-bit half exactly, followed by the spare flag and the spare variate: RNG_NDOUBLES doubles.
 */
#ifndef NEUROCOSIM_ENV_COMMON_H
#define NEUROCOSIM_ENV_COMMON_H

#include <math.h>
#include <stdint.h>

#include "model.h"

#define RNG_NDOUBLES 10
#define RNG_STREAM_DISTURBANCES 1u
#define RNG_STREAM_INSTRUMENTS 2u
#define ENV_MAX_SAMPLES_PER_STEP 10000000.0   /* per channel and doStep: a guard, not a limit of use */

typedef struct {
    uint64_t s[4];
    int hasSpare;
    double spare;
} Rng;

static inline uint64_t rng_rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

static inline uint64_t rng_splitmix64(uint64_t *x)
{
    uint64_t z = (*x += UINT64_C(0x9E3779B97F4A7C15));
    z = (z ^ (z >> 30)) * UINT64_C(0xBF58476D1CE4E5B9);
    z = (z ^ (z >> 27)) * UINT64_C(0x94D049BB133111EB);
    return z ^ (z >> 31);
}

static inline void rng_seed(Rng *r, int32_t seed, uint32_t stream, uint32_t channel)
{
    uint64_t x = ((uint64_t)(uint32_t)seed << 32) | ((uint64_t)(stream & 0xFFFFu) << 16) |
                 (uint64_t)(channel & 0xFFFFu);
    int i;
    for (i = 0; i < 4; i++) r->s[i] = rng_splitmix64(&x);
    r->hasSpare = 0;
    r->spare = 0.0;
}

/* xoshiro256** 1.0 */
static inline uint64_t rng_next(Rng *r)
{
    uint64_t *s = r->s;
    const uint64_t result = rng_rotl(s[1] * 5, 7) * 9;
    const uint64_t t = s[1] << 17;
    s[2] ^= s[0];
    s[3] ^= s[1];
    s[1] ^= s[2];
    s[0] ^= s[3];
    s[2] ^= t;
    s[3] = rng_rotl(s[3], 45);
    return result;
}

static inline double rng_uniform(Rng *r)
{
    return (double)(rng_next(r) >> 11) * 0x1.0p-53;
}

/* N(0, 1) by Marsaglia's polar method */
static inline double rng_gauss(Rng *r)
{
    double a, b, s, f;
    if (r->hasSpare) {
        r->hasSpare = 0;
        return r->spare;
    }
    do {
        a = 2.0 * rng_uniform(r) - 1.0;
        b = 2.0 * rng_uniform(r) - 1.0;
        s = a * a + b * b;
    } while (s >= 1.0 || s == 0.0);
    f = sqrt(-2.0 * log(s) / s);
    r->spare = b * f;
    r->hasSpare = 1;
    return a * f;
}

static inline void rng_store(const Rng *r, double *x)
{
    int i;
    for (i = 0; i < 4; i++) {
        x[2 * i] = (double)(uint32_t)(r->s[i] >> 32);
        x[2 * i + 1] = (double)(uint32_t)(r->s[i] & 0xFFFFFFFFu);
    }
    x[8] = r->hasSpare ? 1.0 : 0.0;
    x[9] = r->spare;
}

/* double holding a 32-bit half -> the half; anything else (a corrupt state) -> 0, never UB */
static inline uint64_t rng_half(double x)
{
    return (x >= 0.0 && x < 4294967296.0) ? (uint64_t)(uint32_t)x : 0u;
}

static inline void rng_load(Rng *r, const double *x)
{
    int i;
    for (i = 0; i < 4; i++)
        r->s[i] = (rng_half(x[2 * i]) << 32) | rng_half(x[2 * i + 1]);
    r->hasSpare = x[8] != 0.0;
    r->spare = x[9];
}

/* ---- sample instants t = k * interval ------------------------------------------------------ */

/* Tolerance for "the instant k*interval has been reached at time t": communication points are
 * sums of step sizes, so they carry rounding errors (the glue accepts 1e-9 relative). */
static inline double env_time_eps(double t, double interval)
{
    return fmin(1e-9 * fmax(1.0, fabs(t)), 1e-6 * interval);
}

/* Index of the first sample instant after the one taken at the start time t0. */
static inline double env_first_next_index(double t0, double interval)
{
    return floor((t0 + env_time_eps(t0, interval)) / interval) + 1.0;
}

/* Number of sample instants k*interval, k >= next, reached by time tEnd (an estimate, used to
 * refuse absurd steps before anything is changed). */
static inline double env_samples_until(double next, double tEnd, double interval)
{
    double last = floor((tEnd + env_time_eps(tEnd, interval)) / interval);
    return last >= next ? last - next + 1.0 : 0.0;
}

static inline int env_instant_reached(double k, double interval, double tEnd)
{
    return k * interval <= tEnd + env_time_eps(tEnd, interval);
}

/* Refuse (Error, before anything changes) a step to tEnd that would span more than
 * ENV_MAX_SAMPLES_PER_STEP sample instants of one channel. Channel i's next sample index is
 * states[i * stride + offset], its interval v[intervalVr0 + i]; `what` names the samples. */
static inline Status env_check_step_length(ModelInstance *inst, double h, int nChannels,
                                           size_t stride, size_t offset, unsigned intervalVr0,
                                           const char *what)
{
    const double tEnd = inst->time + h;
    int i;
    for (i = 0; i < nChannels; i++) {
        double interval = inst->v[intervalVr0 + (unsigned)i];
        double n = env_samples_until(inst->xs[(size_t)i * stride + offset], tEnd, interval);
        if (!(n <= ENV_MAX_SAMPLES_PER_STEP)) {
            logMessage(inst, Error, "logStatusError",
                       "communication step h = %g s spans %g %s of channel %d (interval %g s); "
                       "at most %g per doStep: use shorter communication steps",
                       h, n, what, i + 1, interval, ENV_MAX_SAMPLES_PER_STEP);
            return Error;
        }
    }
    return OK;
}


static inline int env_all_finite(const double *a, int n)
{
    int i;
    for (i = 0; i < n; i++)
        if (!isfinite(a[i])) return 0;
    return 1;
}

#endif
