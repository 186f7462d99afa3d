/* The joint noise torque's rows (plant/noise.h): plant/noise.py's definition, the same operations
 * in the same order (compiled without contraction: -ffp-contract=off), so that every platform
 * and the Python give the same bits. Only + - * /, sqrt and exact operations (frexp, fmod, floor)
 * of the C library are used: IEEE arithmetic rounds those correctly everywhere, where libm's log,
 * sin and cos differ between platforms in the last bit. */
#include "noise.h"

#include <math.h>
#include <stdint.h>

#include "noise_constants.h"

#define N_OF(a) (sizeof(a) / sizeof((a)[0]))
#define TWO_64 18446744073709551616.0

/* (high, low) words of a * b, from 32-bit halves (no 128-bit type in C99). */
static uint64_t mulhilo(uint64_t a, uint64_t b, uint64_t *low)
{
    uint64_t a_lo = a & 0xffffffffu, a_hi = a >> 32, b_lo = b & 0xffffffffu, b_hi = b >> 32;
    uint64_t ll = a_lo * b_lo, hl = a_hi * b_lo, lh = a_lo * b_hi, hh = a_hi * b_hi;
    uint64_t cross = (ll >> 32) + (hl & 0xffffffffu) + lh;
    *low = (cross << 32) | (ll & 0xffffffffu);
    return hh + (hl >> 32) + (cross >> 32);
}

/* Philox4x64-10 of the counter c under the key (k0, k1), in place. */
static void philox(uint64_t c[4], uint64_t k0, uint64_t k1)
{
    int round;
    for (round = 0; round < 10; round++) {
        uint64_t lo0, lo1, hi0, hi1;
        if (round) {
            k0 += NOISE_PHILOX_W[0];
            k1 += NOISE_PHILOX_W[1];
        }
        hi0 = mulhilo(NOISE_PHILOX_M[0], c[0], &lo0);
        hi1 = mulhilo(NOISE_PHILOX_M[1], c[2], &lo1);
        c[0] = hi1 ^ c[1] ^ k0;
        c[1] = lo1;
        c[2] = hi0 ^ c[3] ^ k1;
        c[3] = lo0;
    }
}

/* The 64-bit words of an integral x >= 0, least significant first (x mod 2^(64 n)). */
static void words(double x, uint64_t *w, int n)
{
    int i;
    for (i = 0; i < n; i++) {
        double low = fmod(x, TWO_64);
        w[i] = (uint64_t)low;
        x = floor(x / TWO_64);
    }
}

static double horner(const double *c, int n, double z)
{
    double p = c[n - 1];
    int i;
    for (i = n - 2; i >= 0; i--)
        p = c[i] + z * p;
    return p;
}

/* ln(u), u in (0, 1]: noise.py's _log */
static double noise_log(double u)
{
    int e;
    double f = frexp(u, &e) * 2.0, s, ed;
    e -= 1;
    if (f > NOISE_SCALARS[2]) {
        f = f * 0.5;
        e += 1;
    }
    ed = (double)e;
    s = (f - 1.0) / (f + 1.0);
    return ed * NOISE_SCALARS[0] + (s * horner(NOISE_LOG, (int)N_OF(NOISE_LOG), s * s) + ed * NOISE_SCALARS[1]);
}

/* sin and cos of 2 pi a / 2^53, a < 2^53: noise.py's _sin_cos_turn */
static void sin_cos_turn(uint64_t a, double *sin_out, double *cos_out)
{
    uint64_t quadrant = a >> 51, rest = a & ((UINT64_C(1) << 51) - 1);
    int upper = rest > (UINT64_C(1) << 50);
    double x = (double)(upper ? (UINT64_C(1) << 51) - rest : rest) * 0x1p-51 * NOISE_SCALARS[3];
    double z = x * x, s = x * horner(NOISE_SIN, (int)N_OF(NOISE_SIN), z), c = horner(NOISE_COS, (int)N_OF(NOISE_COS), z);
    if (upper) {
        double swap = s;
        s = c;
        c = swap;
    }
    switch ((int)quadrant) {
    case 0: *sin_out = s; *cos_out = c; break;
    case 1: *sin_out = c; *cos_out = -s; break;
    case 2: *sin_out = -s; *cos_out = -c; break;
    default: *sin_out = -c; *cos_out = s; break;
    }
}

void plant_noise_row(double seed, double std, double j, double row[4])
{
    uint64_t c[4], key[2];
    int pair;
    words(j, c, 4);
    words(seed, key, 2);
    philox(c, key[0], key[1]);
    for (pair = 0; pair < 4; pair += 2) {
        double u = (double)((c[pair] >> 11) + 1) * 0x1p-53, r = sqrt(-2.0 * noise_log(u)), s, co;
        sin_cos_turn(c[pair + 1] >> 11, &s, &co);
        row[pair] = r * co * std;
        row[pair + 1] = r * s * std;
    }
}
