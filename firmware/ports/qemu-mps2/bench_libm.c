/*
 * bench_libm.c: float32 elementary functions built from + - * / and integer operations only, for
 * fj_bench_portable (bench.c linked with -Wl,--wrap=expf,--wrap=sinf,...; CMakeLists.txt).
 *
 * The shipped builds take expf, sinf, cosf and tanhf from the C library: glibc on the host,
 * picolibc on Cortex-M4F. The two round the last bit differently now and then (sinf(-1) already
 * differs by one ULP), so their float32 outputs differ by a bounded amount. With these functions
 * in place on both machines, every remaining float32 operation is the core's own, and IEEE 754
 * single precision without contraction gives the same bits on both: `flexjoint bench` checks that
 * fj_bench_portable prints identical bits on the host and under QEMU.
 *
 * Accuracy: a few ULP over the arguments the controller sees (|x| < 1e4 for sin and cos); this is
 * a test instrument, not a libm. sqrtf and floorf need no stand-in: both are exact operations.
 */
#include <math.h>
#include <stdint.h>
#include <string.h>

float __wrap_expf(float x);
float __wrap_sinf(float x);
float __wrap_cosf(float x);
void __wrap_sincosf(float x, float *s, float *c);
float __wrap_tanhf(float x);

/* 2^n for -149 <= n <= 127, built from bits (normal powers directly, subnormal ones by halving). */
static float pow2(int32_t n)
{
    float scale = 1.0F;
    if (n < -126) {
        scale = 0x1p-126F;
        for (int32_t i = n; i < -126; i++) {
            scale *= 0.5F; /* exact: powers of two down to 2^-149 */
        }
        return scale;
    }
    const uint32_t bits = (uint32_t)(n + 127) << 23;
    memcpy(&scale, &bits, sizeof scale);
    return scale;
}

static int32_t round_to_int(float k) { return (int32_t)((k >= 0.0F) ? (k + 0.5F) : (k - 0.5F)); }

float __wrap_expf(float x)
{
    if (isnan(x)) {
        return x;
    }
    if (x > 88.72283F) {
        return HUGE_VALF;
    }
    if (x < -103.97208F) {
        return 0.0F;
    }
    /* x = n ln2 + r, |r| <= ln2 / 2; ln2 split so that n * LN2_HI is exact. */
    const float LN2_HI = 0.693145751953125F;
    const float LN2_LO = 1.428606765330187e-06F;
    const int32_t n = round_to_int(x * 1.44269504F);
    const float nf = (float)n;
    const float r = (x - nf * LN2_HI) - nf * LN2_LO;
    const float p =
        1.0F +
        r * (1.0F +
             r * (0.5F + r * (1.6666667e-1F +
                              r * (4.1666668e-2F + r * (8.3333338e-3F + r * (1.3888889e-3F + r * 1.9841270e-4F))))));
    if (n > 127) {
        return (p * pow2(127)) * 2.0F;
    }
    if (n < -126) {
        return (p * 0x1p-126F) * pow2(n + 126); /* one rounding, into the subnormal range */
    }
    return p * pow2(n);
}

/* sin and cos of r, |r| <= pi/4 (Taylor; the next terms are below 1e-9). */
static float sin_kernel(float r)
{
    const float r2 = r * r;
    return r + r * r2 * (-1.6666667e-1F + r2 * (8.3333338e-3F + r2 * (-1.9841270e-4F + r2 * 2.7557319e-6F)));
}

static float cos_kernel(float r)
{
    const float r2 = r * r;
    return 1.0F +
           r2 * (-0.5F + r2 * (4.1666668e-2F + r2 * (-1.3888889e-3F + r2 * (2.4801587e-5F + r2 * -2.7557319e-7F))));
}

void __wrap_sincosf(float x, float *s, float *c)
{
    if (!isfinite(x)) {
        *s = x - x;
        *c = x - x;
        return;
    }
    /* x = k pi/2 + r, pi/2 in three parts (Cody-Waite) so that k * part is exact for |k| < 2^15. */
    const float k_real = x * 0.63661977F;
    const int32_t k = round_to_int((k_real > 1.0e9F) ? 1.0e9F : ((k_real < -1.0e9F) ? -1.0e9F : k_real));
    const float kf = (float)k;
    const float r = ((x - kf * 1.5703125F) - kf * 4.8375129699707031e-4F) - kf * 7.5497899548918821e-8F;
    const float sr = sin_kernel(r);
    const float cr = cos_kernel(r);
    switch ((uint32_t)k & 3U) {
    case 0U:
        *s = sr;
        *c = cr;
        break;
    case 1U:
        *s = cr;
        *c = -sr;
        break;
    case 2U:
        *s = -sr;
        *c = -cr;
        break;
    default:
        *s = -cr;
        *c = sr;
        break;
    }
}

float __wrap_sinf(float x)
{
    float s;
    float c;
    __wrap_sincosf(x, &s, &c);
    return s;
}

float __wrap_cosf(float x)
{
    float s;
    float c;
    __wrap_sincosf(x, &s, &c);
    return c;
}

float __wrap_tanhf(float x)
{
    if (isnan(x)) {
        return x;
    }
    const float a = (x < 0.0F) ? -x : x;
    float t;
    if (a > 9.1F) {
        t = 1.0F;
    } else if (a >= 0.5F) {
        t = 1.0F - 2.0F / (__wrap_expf(2.0F * a) + 1.0F);
    } else { /* Taylor series up to a^13: no cancellation near 0 */
        const float a2 = a * a;
        t = a + a * a2 *
                    (-3.3333334e-1F +
                     a2 * (1.3333334e-1F +
                           a2 * (-5.3968254e-2F + a2 * (2.1869488e-2F + a2 * (-8.8632355e-3F + a2 * 3.5921280e-3F)))));
    }
    return (x < 0.0F) ? -t : t;
}
