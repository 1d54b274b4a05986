/* Black-box tests of fj_status_str (fj_status.h). */
#include <string.h>

#include "fj_status.h"
#include "fj_test.h"

static const fj_status_t all_codes[] = {
    FJ_OK,
    FJ_ERR_NULL,
    FJ_ERR_NOT_FINITE,
    FJ_ERR_RANGE,
    FJ_ERR_UNSTABLE,
    FJ_ERR_UNKNOWN_PARAM,
    FJ_ERR_NOT_INTEGER,
    FJ_ERR_NUMERIC,
    FJ_ERR_NOT_READY,
};
#define N_CODES (sizeof all_codes / sizeof all_codes[0])

static void test_codes_have_distinct_nonempty_strings(void)
{
    for (size_t i = 0U; i < N_CODES; i++) {
        const char *s = fj_status_str(all_codes[i]);
        FJ_CHECK(s != NULL);
        FJ_CHECK((s != NULL) && (s[0] != '\0'));
        for (size_t j = 0U; j < i; j++) {
            const char *t = fj_status_str(all_codes[j]);
            FJ_CHECK((s != NULL) && (t != NULL) && (strcmp(s, t) != 0));
        }
    }
}

static void test_values_are_as_documented(void)
{
    /* fj_status.h: FJ_OK is zero; codes are the documented integers (the CAN wire carries them). */
    FJ_CHECK((int)FJ_OK == 0);
    FJ_CHECK((int)FJ_ERR_NULL == 1);
    FJ_CHECK((int)FJ_ERR_NOT_FINITE == 2);
    FJ_CHECK((int)FJ_ERR_RANGE == 3);
    FJ_CHECK((int)FJ_ERR_UNSTABLE == 4);
    FJ_CHECK((int)FJ_ERR_UNKNOWN_PARAM == 5);
    FJ_CHECK((int)FJ_ERR_NOT_INTEGER == 6);
    FJ_CHECK((int)FJ_ERR_NUMERIC == 7);
    FJ_CHECK((int)FJ_ERR_NOT_READY == 8);
    /* The header's example string. */
    FJ_CHECK(strcmp(fj_status_str(FJ_ERR_RANGE), "outside its documented range") == 0);
}

static void test_unknown_code(void)
{
    /* Not one of fj_status_t: still a non-NULL, non-empty string, different from every known one. */
    const fj_status_t unknown[] = {(fj_status_t)9, (fj_status_t)99, (fj_status_t)-1};
    for (size_t k = 0U; k < sizeof unknown / sizeof unknown[0]; k++) {
        const char *s = fj_status_str(unknown[k]);
        FJ_CHECK(s != NULL);
        FJ_CHECK((s != NULL) && (s[0] != '\0'));
        for (size_t i = 0U; i < N_CODES; i++) {
            FJ_CHECK((s != NULL) && (strcmp(s, fj_status_str(all_codes[i])) != 0));
        }
    }
}

int main(void)
{
    FJ_RUN(test_codes_have_distinct_nonempty_strings);
    FJ_RUN(test_values_are_as_documented);
    FJ_RUN(test_unknown_code);
    return FJ_TEST_END();
}
