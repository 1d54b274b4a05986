/* replay_main.c: runs a fuzz target once on each input file, for builds without libFuzzer (the
 * preset "asan": any compiler, ASan and UBSan). Arguments are files or directories (every regular
 * file in them, in name order). Exit status 0 when every input ran; a violated invariant or a
 * sanitizer report aborts, as under libFuzzer. */
#define _POSIX_C_SOURCE 200809L

#include <dirent.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "fj_fuzz.h"

static int run_file(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        (void)fprintf(stderr, "replay: cannot open %s\n", path);
        return 1;
    }
    static uint8_t buf[1U << 20];
    const size_t n = fread(buf, 1U, sizeof buf, f);
    const int too_big = (n == sizeof buf) && (fgetc(f) != EOF);
    (void)fclose(f);
    if (too_big) {
        (void)fprintf(stderr, "replay: %s is larger than %zu bytes\n", path, sizeof buf);
        return 1;
    }
    (void)LLVMFuzzerTestOneInput(buf, n);
    return 0;
}

static int compare_names(const void *a, const void *b)
{
    return strcmp(*(const char *const *)a, *(const char *const *)b);
}

static int run_dir(const char *dir, unsigned *count)
{
    DIR *d = opendir(dir);
    if (d == NULL) {
        (void)fprintf(stderr, "replay: cannot open directory %s\n", dir);
        return 1;
    }
    char *names[4096];
    size_t n = 0U;
    const struct dirent *e;
    while (((e = readdir(d)) != NULL) && (n < sizeof names / sizeof names[0])) {
        if (e->d_name[0] != '.') {
            const size_t len = strlen(dir) + strlen(e->d_name) + 2U;
            names[n] = malloc(len);
            if (names[n] != NULL) {
                (void)snprintf(names[n], len, "%s/%s", dir, e->d_name);
                n++;
            }
        }
    }
    (void)closedir(d);
    qsort(names, n, sizeof names[0], compare_names);
    int rc = 0;
    for (size_t i = 0U; i < n; i++) {
        struct stat st;
        if ((stat(names[i], &st) == 0) && S_ISREG(st.st_mode)) {
            rc |= run_file(names[i]);
            (*count)++;
        }
        free(names[i]);
    }
    return rc;
}

int main(int argc, char **argv)
{
    int rc = 0;
    unsigned count = 0U;
    for (int i = 1; i < argc; i++) {
        struct stat st;
        if (stat(argv[i], &st) != 0) {
            (void)fprintf(stderr, "replay: no such file or directory: %s\n", argv[i]);
            rc = 1;
        } else if (S_ISDIR(st.st_mode)) {
            rc |= run_dir(argv[i], &count);
        } else {
            rc |= run_file(argv[i]);
            count++;
        }
    }
    printf("replay: %u inputs, %s\n", count, (rc == 0) ? "all ran" : "errors");
    return rc;
}
