/* Count unwrapping: protocol/vectors/unwrap.json, and a long random walk against int64 truth. */
#include <stdint.h>

#include "fj_proto.h"
#include "fj_test.h"
#include "fj_unwrap.h"
#include "fj_vectors_unwrap.h"

static void test_vectors(void)
{
    for (size_t c = 0; c < FJV_UNWRAP_COUNT; ++c) {
        const fjv_unwrap_t *v = &fjv_unwrap[c];
        fj_unwrap_t u;
        fj_unwrap_init(&u, v->bits);
        FJ_CHECK_EQ_INT(fj_unwrap_value(&u), 0);
        for (size_t k = 0; k < v->count; ++k) {
            const int32_t got = fj_unwrap_update(&u, fjv_unwrap_raw[v->first + k]);
            FJ_CHECK_MSG(got == fjv_unwrap_expected[v->first + k], "%s step %u: %ld", v->name, (unsigned)k, (long)got);
            FJ_CHECK(fj_unwrap_value(&u) == got);
        }
    }
}

static uint32_t lcg(uint32_t *s)
{
    *s = *s * 1664525U + 1013904223U;
    return *s >> 8U;
}

/* The drive's view: counts go through the Sensor frame (20 bits), come back unwrapped. */
static void test_random_walk_through_frames(void)
{
    uint32_t seed = 12345U;
    int64_t truth = -300000; /* starts inside [-2^19, 2^19) as required */
    fj_unwrap_t u;
    fj_unwrap_init(&u, (uint8_t)FJ_PROTO_COUNT_BITS);
    unsigned mismatches = 0;
    for (unsigned i = 0; i < 20000; ++i) {
        /* steps up to +/-400000 counts (< 2^19) */
        truth += (int64_t)(lcg(&seed) % 800001U) - 400000;
        fj_proto_msg_t m = {.node = 1, .cmd = FJ_CMD_SENSOR};
        m.u.sensor.current_code = 2048;
        m.u.sensor.link_counts = (int32_t)truth;
        m.u.sensor.motor_counts = (int32_t)(-truth);
        fj_can_frame_t f;
        fj_proto_msg_t d;
        FJ_CHECK(fj_proto_encode(&m, &f) == FJ_PROTO_OK);
        FJ_CHECK(fj_proto_decode(&f, 1, &d) == FJ_PROTO_OK);
        if ((int64_t)fj_unwrap_update(&u, d.u.sensor.link_counts) != truth) {
            mismatches++;
        }
        if (truth > 2000000000 || truth < -2000000000) {
            truth = 0;
            fj_unwrap_init(&u, (uint8_t)FJ_PROTO_COUNT_BITS);
        }
    }
    FJ_CHECK_EQ_INT(mismatches, 0);
}

static void test_edges(void)
{
    fj_unwrap_t u;
    fj_unwrap_init(&u, 0); /* clamped to 2 bits */
    FJ_CHECK_EQ_INT(u.bits, 2);
    fj_unwrap_init(&u, 40); /* clamped to 32 */
    FJ_CHECK_EQ_INT(u.bits, 32);
    FJ_CHECK_EQ_INT(fj_unwrap_update(&u, INT32_MAX), INT32_MAX);
    FJ_CHECK_EQ_INT(fj_unwrap_update(&u, INT32_MIN), INT32_MIN); /* +1, wraps like int32 */
    FJ_CHECK_EQ_INT(fj_sign_extend(0xFFFFFU, 20), -1);
    FJ_CHECK_EQ_INT(fj_sign_extend(0x7FFFFU, 20), 524287);
    FJ_CHECK_EQ_INT(fj_sign_extend(0x80000U, 20), -524288);
    FJ_CHECK_EQ_INT(fj_sign_extend(0xFFF80000U, 20), -524288);
    FJ_CHECK_EQ_INT(fj_sign_extend(0x80000000U, 32), INT32_MIN);
    FJ_CHECK_EQ_INT(fj_unwrap_update(NULL, 5), 0);
    FJ_CHECK_EQ_INT(fj_unwrap_value(NULL), 0);
    fj_unwrap_init(NULL, 20);
}

int main(void)
{
    FJ_RUN(test_vectors);
    FJ_RUN(test_random_walk_through_frames);
    FJ_RUN(test_edges);
    return FJ_TEST_END();
}
