/* Minimal test harness: checks count passes and failures, print the failing expression with
 * its values, and ATD_TEST_END prints "N passed, N failed" and sets the exit code. */
#ifndef ATD_TEST_UTIL_H
#define ATD_TEST_UTIL_H

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int atd_test_passed_;
static int atd_test_failed_;

#define ATD_CHECK(cond)                                                              \
    do {                                                                             \
        if (cond) {                                                                  \
            atd_test_passed_++;                                                      \
        } else {                                                                     \
            atd_test_failed_++;                                                      \
            fprintf(stderr, "%s:%d: check failed: %s\n", __FILE__, __LINE__, #cond); \
        }                                                                            \
    } while (0)

/* |actual - expected| <= tol_abs + tol_rel*|expected|; NaN always fails. */
#define ATD_CHECK_CLOSE(actual, expected, tol_rel, tol_abs)                            \
    do {                                                                               \
        double a_ = (actual), e_ = (expected);                                         \
        if (fabs(a_ - e_) <= (tol_abs) + (tol_rel)*fabs(e_)) {                         \
            atd_test_passed_++;                                                        \
        } else {                                                                       \
            atd_test_failed_++;                                                        \
            fprintf(stderr, "%s:%d: %s = %.12g, expected %.12g (rel %.3g, abs %.3g)\n", \
                    __FILE__, __LINE__, #actual, a_, e_, (double)(tol_rel),            \
                    (double)(tol_abs));                                                \
        }                                                                              \
    } while (0)

#define ATD_CHECK_STATUS(expr, expected)                                                \
    do {                                                                                \
        int s_ = (expr);                                                                \
        if (s_ == (expected)) {                                                         \
            atd_test_passed_++;                                                         \
        } else {                                                                        \
            atd_test_failed_++;                                                         \
            fprintf(stderr, "%s:%d: %s returned %d, expected %d\n", __FILE__, __LINE__, \
                    #expr, s_, (int)(expected));                                        \
        }                                                                               \
    } while (0)

#define ATD_TEST_END()                                                          \
    do {                                                                        \
        printf("%d passed, %d failed\n", atd_test_passed_, atd_test_failed_);  \
        return (atd_test_failed_ == 0 && atd_test_passed_ > 0) ? 0 : 1;         \
    } while (0)

/* Whether needle occurs in haystack. */
static inline int atd_test_contains(const char *haystack, const char *needle)
{
    return strstr(haystack, needle) != NULL;
}

/* The whole file as a NUL-terminated string (malloc'd), or NULL. */
static inline char *atd_test_read_text(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        return NULL;
    }
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *buf = n >= 0 ? malloc((size_t)n + 1) : NULL;
    if (buf != NULL) {
        size_t got = fread(buf, 1, (size_t)n, f);
        buf[got] = '\0';
    }
    fclose(f);
    return buf;
}

#endif
