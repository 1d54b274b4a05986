/**
 * fj_fuzz.h: what the fuzz targets share: the libFuzzer entry point, a check that aborts (so
 * that libFuzzer and the replay runner both report it as a crash, with the input saved), and a
 * reader that takes fixed-size fields from the fuzz input (zero-filled past its end).
 *
 * Every target is built two ways (tests/fuzz/CMakeLists.txt): with libFuzzer (preset "fuzz",
 * clang) and with replay_main.c (preset "asan", any compiler), which runs each file of the
 * corpus and of tests/fuzz/regressions/ once, as a ctest.
 */
#ifndef FJ_FUZZ_H
#define FJ_FUZZ_H

#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* A violated invariant: name it and abort (libFuzzer saves the input as crash-<sha1>). */
#define FJ_FUZZ_CHECK(cond)                                                                                            \
    do {                                                                                                               \
        if (!(cond)) {                                                                                                 \
            (void)fprintf(stderr, "%s:%d: fuzz invariant violated: %s\n", __FILE__, __LINE__, #cond);                  \
            abort();                                                                                                   \
        }                                                                                                              \
    } while (0)

typedef struct {
    const uint8_t *data;
    size_t size;
    size_t pos;
} fj_fuzz_in_t;

static inline int fj_fuzz_more(const fj_fuzz_in_t *in) { return in->pos < in->size; }

static inline uint8_t fj_fuzz_u8(fj_fuzz_in_t *in)
{
    if (in->pos >= in->size) {
        return 0U;
    }
    return in->data[in->pos++];
}

static inline uint16_t fj_fuzz_u16(fj_fuzz_in_t *in)
{
    const uint16_t lo = fj_fuzz_u8(in);
    const uint16_t hi = fj_fuzz_u8(in);
    return (uint16_t)(lo | (uint16_t)(hi << 8));
}

static inline uint32_t fj_fuzz_u32(fj_fuzz_in_t *in)
{
    const uint32_t lo = fj_fuzz_u16(in);
    const uint32_t hi = fj_fuzz_u16(in);
    return lo | (hi << 16);
}

/* Any 32-bit pattern as a float: NaNs, infinities, subnormals and -0 included. */
static inline float fj_fuzz_f32(fj_fuzz_in_t *in)
{
    const uint32_t bits = fj_fuzz_u32(in);
    float f;
    memcpy(&f, &bits, sizeof f);
    return f;
}

static inline int32_t fj_fuzz_i32(fj_fuzz_in_t *in)
{
    const uint32_t bits = fj_fuzz_u32(in);
    int32_t v;
    memcpy(&v, &bits, sizeof v);
    return v;
}

/* Exact equality of floats, bit for bit (no -Wfloat-equal, and NaN equals the same NaN). */
static inline int fj_fuzz_same_float(float a, float b) { return memcmp(&a, &b, sizeof a) == 0; }

/* Exactly +0 or -0. */
static inline int fj_fuzz_is_zero(float v) { return !(fabsf(v) > 0.0F) && !isnan(v); }

#endif /* FJ_FUZZ_H */
