/**
 * fj_proto_test: the smallest test harness that does the job (protocol tests; the core tests
 * have their own tests/c/fj_test.h).
 *
 *   CHECK(cond)            counts a pass, or prints file:line and the condition and counts a fail
 *   CHECK_EQ_INT(a, b)     the same for integers, printing both values
 *   CHECK_MSG(cond, ...)   with a printf-style context (e.g. the vector's name)
 *   return FJ_TEST_DONE(); prints "N passed, M failed" and returns non-zero on any failure
 */
#ifndef FJ_PROTO_TEST_H
#define FJ_PROTO_TEST_H

#include <stdio.h>

static unsigned fj_test_passed;
static unsigned fj_test_failed;

#define CHECK_MSG(cond, ...)                                                        \
    do {                                                                            \
        if (cond) {                                                                 \
            fj_test_passed++;                                                       \
        } else {                                                                    \
            fj_test_failed++;                                                       \
            printf("%s:%d: CHECK(%s) failed: ", __FILE__, __LINE__, #cond);         \
            printf(__VA_ARGS__);                                                    \
            printf("\n");                                                           \
        }                                                                           \
    } while (0)

#define CHECK(cond) CHECK_MSG(cond, "%s", "")

#define CHECK_EQ_INT(a, b)                                                          \
    CHECK_MSG((long long)(a) == (long long)(b), "%lld != %lld", (long long)(a), (long long)(b))

#define FJ_TEST_DONE()                                              \
    (printf("%u passed, %u failed\n", fj_test_passed, fj_test_failed), \
     (fj_test_failed != 0u) ? 1 : 0)

#endif /* FJ_PROTO_TEST_H */
