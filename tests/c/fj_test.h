/**
 * fj_test.h: the smallest test harness that serves the core's C tests, on the host and under
 * QEMU semihosting alike (only <stdio.h> and <math.h>).
 *
 *     static void test_something(void) { FJ_CHECK(1 + 1 == 2); FJ_CHECK_NEAR(x, 1.0F, 1e-6F); }
 *     int main(void) { FJ_RUN(test_something); return fj_test_finish(); }
 *
 * fj_test_finish() prints "N passed, M failed" (checks, not functions) and returns the exit code.
 */
#ifndef FJ_TEST_H
#define FJ_TEST_H

#include <math.h>
#include <stdio.h>

static unsigned fj_test_passed;
static unsigned fj_test_failed;

static void fj_test_report(int ok, const char *file, int line, const char *what)
{
    if (ok) {
        fj_test_passed++;
    } else {
        fj_test_failed++;
        printf("%s:%d: check failed: %s\n", file, line, what);
    }
}

#define FJ_CHECK(cond) fj_test_report((cond) ? 1 : 0, __FILE__, __LINE__, #cond)
#define FJ_CHECK_NEAR(a, b, tol) \
    fj_test_report((fabs((double)(a) - (double)(b)) <= (double)(tol)) ? 1 : 0, __FILE__, __LINE__, #a " ~ " #b)
#define FJ_RUN(fn)                 \
    do {                           \
        printf("-- %s\n", #fn);    \
        fn();                      \
    } while (0)

static int fj_test_finish(void)
{
    printf("%u passed, %u failed\n", fj_test_passed, fj_test_failed);
    return (fj_test_failed == 0U) ? 0 : 1;
}

#endif /* FJ_TEST_H */
