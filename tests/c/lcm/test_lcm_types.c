/* The C types generated from protocol/lcm/flexjoint.lcm: encode a tick_t, decode it back, and
 * (with a file argument) write the bytes so that tests/python/test_lcm.py decodes them in Python. */
#include <stdio.h>
#include <string.h>

#include "fjlcm_tick_t.h"
#include "fj_test.h"

int main(int argc, char **argv)
{
    fjlcm_tick_t m;
    memset(&m, 0, sizeof m);
    m.step = 42;
    m.t = 0.25;
    m.x_true[0] = 0.5;
    m.u_applied = 1.5;
    m.drive_state = 2;
    m.latency_us = 61.0F;
    unsigned char buf[1024];
    const int n = fjlcm_tick_t_encode(buf, 0, (int)sizeof buf, &m);
    FJ_CHECK(n == fjlcm_tick_t_encoded_size(&m));
    fjlcm_tick_t back;
    FJ_CHECK(fjlcm_tick_t_decode(buf, 0, n, &back) == n);
    FJ_CHECK(back.step == 42 && back.drive_state == 2);
    FJ_CHECK_NEAR(back.t, 0.25, 0.0);
    FJ_CHECK_NEAR(back.x_true[0], 0.5, 0.0);
    fjlcm_tick_t_decode_cleanup(&back);
    if (argc > 1) {
        FILE *f = fopen(argv[1], "wb");
        FJ_CHECK(f != NULL);
        if (f != NULL) {
            FJ_CHECK(fwrite(buf, 1U, (size_t)n, f) == (size_t)n);
            fclose(f);
        }
    }
    return FJ_TEST_END();
}
