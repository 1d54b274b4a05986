/**
 * fj_test.h: the one C test harness of flexjoint (every test under tests/c: core, drive,
 * protocol, lcm), on the host and under QEMU semihosting alike (only <stdarg.h>, <stdio.h> and
 * <math.h>; no allocation, no setjmp, no global constructor).
 *
 *     static void test_something(void)
 *     {
 *         FJ_CHECK(1 + 1 == 2);
 *         FJ_CHECK_EQ_INT(count, 3);
 *         FJ_CHECK_NEAR(x, 1.0F, 1e-6F);
 *         FJ_CHECK_MSG(ok, "%s step %u", name, k);
 *     }
 *
 *     int main(void)
 *     {
 *         FJ_RUN(test_something);
 *         return FJ_TEST_END();
 *     }
 *
 *   FJ_CHECK(cond)              counts a pass, or a failure printed as
 *                               "file:line: FJ_CHECK(cond) failed"
 *   FJ_CHECK_EQ_INT(a, b)       integers compared as long long; a failure prints both values
 *   FJ_CHECK_NEAR(a, b, tol)    |a - b| <= tol in double (NaN never passes); a failure prints a, b,
 *                               |a - b| and tol
 *   FJ_CHECK_MSG(cond, fmt, ...) FJ_CHECK with a printf-style context (the vector's name, a step)
 *   FJ_RUN(fn)                  runs the test function void fn(void): prints "-- fn" before it,
 *                               and "-- fn: N of M checks failed" after it if any did
 *   FJ_TEST_END()               prints "P passed, F failed (checks; T tests run, U failing)" and
 *                               is the exit status: 0 when every check passed, 1 when one failed
 *                               or when no check ran at all (ctest's verdict)
 *
 * A check never stops its test: every failure of a run is listed. Each argument of a check is
 * evaluated exactly once. The checks are expressions of type void, usable wherever a statement
 * is (an if without braces included). The counters are per executable: one main per test file.
 */
#ifndef FJ_TEST_H
#define FJ_TEST_H

#include <math.h>
#include <stdarg.h>
#include <stdio.h>

#if defined(__GNUC__)
#define FJ_TEST_PRINTF_(fmt_index, first_arg) __attribute__((format(printf, fmt_index, first_arg)))
#else
#define FJ_TEST_PRINTF_(fmt_index, first_arg)
#endif

typedef struct {
    unsigned passed;       /* checks that passed, in the whole executable */
    unsigned failed;       /* checks that failed */
    unsigned tests;        /* test functions run by FJ_RUN */
    unsigned tests_failed; /* of which with at least one failed check */
} fj_test_counts_t;

static fj_test_counts_t fj_test_counts;

/* Counts one check; on failure prints "file:line: MACRO(expression) failed" without a newline and
 * returns 0, so that the caller can add the values. Not for direct use. */
static inline int fj_test_count_(int ok, const char *file, int line, const char *macro, const char *expr)
{
    if (ok != 0) {
        fj_test_counts.passed++;
        return 1;
    }
    fj_test_counts.failed++;
    (void)printf("%s:%d: %s(%s) failed", file, line, macro, expr);
    return 0;
}

static inline void fj_test_check_(int ok, const char *file, int line, const char *expr)
{
    if (fj_test_count_(ok, file, line, "FJ_CHECK", expr) == 0) {
        (void)printf("\n");
    }
}

static inline void fj_test_eq_int_(long long a, long long b, const char *file, int line, const char *expr)
{
    if (fj_test_count_((a == b) ? 1 : 0, file, line, "FJ_CHECK_EQ_INT", expr) == 0) {
        (void)printf(": %lld != %lld\n", a, b);
    }
}

static inline void fj_test_near_(double a, double b, double tol, const char *file, int line, const char *expr)
{
    const double diff = fabs(a - b);
    if (fj_test_count_((diff <= tol) ? 1 : 0, file, line, "FJ_CHECK_NEAR", expr) == 0) {
        (void)printf(": %.9g vs %.9g, |diff| %.3g > %.3g\n", a, b, diff, tol);
    }
}

static inline void fj_test_msg_(int ok, const char *file, int line, const char *expr, const char *fmt, ...)
    FJ_TEST_PRINTF_(5, 6);

static inline void fj_test_msg_(int ok, const char *file, int line, const char *expr, const char *fmt, ...)
{
    if (fj_test_count_(ok, file, line, "FJ_CHECK_MSG", expr) == 0) {
        va_list ap;
        va_start(ap, fmt);
        (void)printf(": ");
        (void)vprintf(fmt, ap);
        (void)printf("\n");
        va_end(ap);
    }
}

static inline void fj_test_run_(void (*fn)(void), const char *name)
{
    const unsigned passed = fj_test_counts.passed;
    const unsigned failed = fj_test_counts.failed;
    (void)printf("-- %s\n", name);
    fn();
    fj_test_counts.tests++;
    if (fj_test_counts.failed != failed) {
        fj_test_counts.tests_failed++;
        (void)printf("-- %s: %u of %u checks failed\n", name, fj_test_counts.failed - failed,
                     (fj_test_counts.passed - passed) + (fj_test_counts.failed - failed));
    }
}

static inline int fj_test_end_(void)
{
    (void)printf("%u passed, %u failed (checks; %u tests run, %u failing)\n", fj_test_counts.passed,
                 fj_test_counts.failed, fj_test_counts.tests, fj_test_counts.tests_failed);
    if ((fj_test_counts.passed + fj_test_counts.failed) == 0U) {
        (void)printf("no check ran\n");
        return 1;
    }
    return (fj_test_counts.failed == 0U) ? 0 : 1;
}

#define FJ_CHECK(cond)        fj_test_check_((cond) ? 1 : 0, __FILE__, __LINE__, #cond)
#define FJ_CHECK_EQ_INT(a, b) fj_test_eq_int_((long long)(a), (long long)(b), __FILE__, __LINE__, #a ", " #b)
#define FJ_CHECK_NEAR(a, b, tol)                                                                                       \
    fj_test_near_((double)(a), (double)(b), (double)(tol), __FILE__, __LINE__, #a ", " #b ", " #tol)
/* The format is part of the variadic arguments, so that C99 (at least one of them) holds. */
#define FJ_CHECK_MSG(cond, ...) fj_test_msg_((cond) ? 1 : 0, __FILE__, __LINE__, #cond, __VA_ARGS__)
#define FJ_RUN(fn)              fj_test_run_(fn, #fn)
#define FJ_TEST_END()           fj_test_end_()

#endif /* FJ_TEST_H */
