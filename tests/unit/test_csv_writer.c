/* The CSV writer's second thread (src/writers/csv.c): a long output is formatted and written
 * by the writer's thread (here always, ATD_CSV_THREAD_ALWAYS; by default only when a
 * processor is free), a short one (under one block of rows) by the caller. Whoever
 * formats it, the file is the same bytes as when the caller formats every row itself, for
 * outputs around and across the block and ring sizes, with NaN text, comments between rows
 * and very wide rows; every number reads back to its double. A write that fails in the
 * thread is reported with the caller's message, at a row soon after it or at the latest at
 * the commit, and leaves no file; an abort while the thread runs leaves nothing either. */
#define _XOPEN_SOURCE 700

#include <dirent.h>
#include <errno.h>
#include <math.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include "atdrive/context.h"
#include "atdrive/status.h"
#include "writers/csv.h"
#include "test_util.h"
#include "test_tmpdir.h"

static char tmpdir[256];

/* Values of one block of the writer (csv.c, ATD_CSV_BLOCK_VALUES) and its ring's blocks:
 * the sizes below are chosen around them. */
#define BLOCK_VALUES ((size_t)4096)
#define RING ((size_t)8)

static void path_in(char *buf, size_t len, const char *name)
{
    snprintf(buf, len, "%s/%s", tmpdir, name);
}

/* Files in tmpdir whose name holds part. */
static int entries_with(const char *part)
{
    DIR *d = opendir(tmpdir);
    int n = 0;
    struct dirent *e;
    while (d != NULL && (e = readdir(d)) != NULL) {
        n += strstr(e->d_name, part) != NULL;
    }
    if (d != NULL) {
        closedir(d);
    }
    return n;
}

/* A 64-bit generator (splitmix64), so that the values are the same on every run. */
static uint64_t next_u64(uint64_t *s)
{
    uint64_t z = (*s += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
}

/* Value i of a test row: the kinds a run writes (time, small integers, zeros, values of 16
 * or 17 digits) and the edges (NaN, infinities, subnormals, random bit patterns). */
static double value_of(uint64_t *s)
{
    uint64_t r = next_u64(s);
    double x;
    switch (r % 10) {
    case 0:
        return 0.0;
    case 1:
        return (double)(r >> 40) - 8000.0;
    case 2:
        return r % 97 == 0 ? NAN : r % 89 == 0 ? -INFINITY : INFINITY;
    case 3:
        memcpy(&x, &r, sizeof x);
        return isnan(x) ? 1.5 : x;
    case 4:
        return 5e-324 * (double)(r >> 50);
    default:
        return ((double)(r >> 11) / 9007199254740992.0 - 0.5) * 1e3;
    }
}

static char *slurp(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        return NULL;
    }
    size_t cap = 1 << 16, n = 0;
    char *buf = malloc(cap + 1);
    size_t k;
    while (buf != NULL && (k = fread(buf + n, 1, cap - n, f)) > 0) {
        n += k;
        if (n == cap) {
            char *bigger = realloc(buf, 2 * cap + 1);
            if (bigger == NULL) {
                free(buf);
                buf = NULL;
            }
            buf = bigger;
            cap *= 2;
        }
    }
    fclose(f);
    if (buf != NULL) {
        buf[n] = '\0';
    }
    *len = n;
    return buf;
}

/* Writes rows rows of ncols columns (a comment after row comment_at, if below rows) with the
 * thread allowed or not: ATD_OK and the file, or the status. */
static int write_file(atd_ctx *ctx, const char *path, size_t ncols, size_t rows,
                      size_t comment_at, atd_csv_thread mode, const char *nan_text)
{
    static atd_var cols[700];
    static char names[700][16];
    for (size_t i = 0; i < ncols; i++) {
        snprintf(names[i], sizeof names[i], i == 1 ? "q,\"%zu\"" : "c%zu", i);
        cols[i] = (atd_var){names[i], "-", "column"};
    }
    atd_csv *csv = atd_csv_open(ctx, path, cols, ncols);
    if (csv == NULL) {
        return atd_ctx_status(ctx);
    }
    atd_csv_set_thread(csv, mode);
    if (nan_text != NULL) {
        atd_csv_set_nan_text(csv, nan_text);
    }
    uint64_t seed = 12345 + ncols;
    double *row = malloc(ncols * sizeof *row);
    int rc = row != NULL ? ATD_OK : ATD_ERR_NOMEM;
    for (size_t r = 0; r < rows && rc == ATD_OK; r++) {
        for (size_t i = 0; i < ncols; i++) {
            row[i] = i == 0 ? 0.01 * (double)r : value_of(&seed);
        }
        rc = atd_csv_row(csv, row);
        if (rc == ATD_OK && r + 1 == comment_at) {
            rc = atd_csv_comment(csv, "a comment\nbetween rows");
        }
    }
    free(row);
    if (rc != ATD_OK) {
        atd_csv_abort(csv);
        return rc;
    }
    return atd_csv_commit(csv);
}

/* Every number of the file reads back to the value written (the same sequence of values),
 * NaN as nan_text. Returns the rows read, or -1 at the first difference. */
static long check_numbers(const char *text, size_t ncols, const char *nan_text, size_t comment_at)
{
    const char *p = strchr(text, '\n');
    uint64_t seed = 12345 + ncols;
    long r = 0;
    while (p != NULL && p[1] != '\0') {
        p++;
        if (*p == '#') {
            if ((size_t)r != comment_at) {
                return -1;
            }
            p = strchr(p, '\n');
            continue;
        }
        for (size_t i = 0; i < ncols; i++) {
            double want = i == 0 ? 0.01 * (double)r : value_of(&seed);
            const char *end = p + strcspn(p, ",\n");
            if (isnan(want)) {
                if ((size_t)(end - p) != strlen(nan_text) ||
                    strncmp(p, nan_text, (size_t)(end - p)) != 0) {
                    return -1;
                }
            } else {
                char *stop = NULL;
                double got = strtod(p, &stop);
                uint64_t got_bits, want_bits;
                memcpy(&got_bits, &got, sizeof got_bits);
                memcpy(&want_bits, &want, sizeof want_bits);
                if (stop != end || got_bits != want_bits) {
                    return -1;
                }
            }
            p = end;
            if (*p != (i + 1 < ncols ? ',' : '\n')) {
                return -1;
            }
            if (i + 1 < ncols) {
                p++;
            }
        }
        r++;
    }
    return r;
}

/* The file of the thread is the caller's, byte for byte, and it is right. */
static void test_same_file(void)
{
    atd_ctx *ctx = atd_ctx_create();
    static const size_t widths[] = {1, 3, 41, 600};
    for (size_t w = 0; w < sizeof widths / sizeof widths[0]; w++) {
        size_t ncols = widths[w];
        size_t block = BLOCK_VALUES / ncols > 0 ? BLOCK_VALUES / ncols : 1;
        const size_t sizes[] = {0,         1,         block - 1,        block,
                                block + 1, 2 * block, RING * block - 1, RING * block,
                                RING * block + 1,     5 * RING * block + 7};
        for (size_t k = 0; k < sizeof sizes / sizeof sizes[0]; k++) {
            size_t rows = sizes[k];
            if (ncols == 600 && rows > 3 * RING) {
                continue; /* wide rows: a block is one row; enough to cross the ring */
            }
            for (int variant = 0; variant < 3; variant++) {
                const char *nan_text = variant == 1 ? "" : "nan";
                size_t comment_at = variant == 2 ? rows / 2 + 1 : SIZE_MAX;
                char a[512], b[512];
                path_in(a, sizeof a, "thread.csv");
                path_in(b, sizeof b, "caller.csv");
                /* The default (the thread if a processor is free) now and then. */
                atd_csv_thread mode = k % 4 == 3 && variant == 0 ? ATD_CSV_THREAD_AUTO
                                                                 : ATD_CSV_THREAD_ALWAYS;
                int ra = write_file(ctx, a, ncols, rows, comment_at, mode, nan_text);
                int rb = write_file(ctx, b, ncols, rows, comment_at, ATD_CSV_THREAD_NEVER,
                                    nan_text);
                ATD_CHECK_STATUS(ra, ATD_OK);
                ATD_CHECK_STATUS(rb, ATD_OK);
                size_t na = 0, nb = 0;
                char *ta = slurp(a, &na), *tb = slurp(b, &nb);
                ATD_CHECK(ta != NULL && tb != NULL);
                if (ta != NULL && tb != NULL) {
                    int same = na == nb && memcmp(ta, tb, na) == 0;
                    if (!same) {
                        fprintf(stderr, "  %zu columns, %zu rows, variant %d: the files differ\n",
                                ncols, rows, variant);
                    }
                    ATD_CHECK(same);
                    long got = check_numbers(ta, ncols, nan_text,
                                             comment_at <= rows ? comment_at : SIZE_MAX);
                    if (got != (long)rows) {
                        fprintf(stderr, "  %zu columns, %zu rows, variant %d: %ld rows read "
                                "back right\n", ncols, rows, variant, got);
                    }
                    ATD_CHECK(got == (long)rows);
                }
                free(ta);
                free(tb);
            }
        }
    }
    ATD_CHECK(entries_with(".partial-") == 0);
    atd_ctx_destroy(ctx);
}

/* A write that fails in the thread (a file-size limit, SIGXFSZ ignored so that the write
 * fails with EFBIG) gives the caller's message, soon, and leaves no file. */
static void test_failed_write(void)
{
    struct sigaction ign, old_sa;
    memset(&ign, 0, sizeof ign);
    ign.sa_handler = SIG_IGN;
    sigaction(SIGXFSZ, &ign, &old_sa);
    struct rlimit old_rl, rl;
    getrlimit(RLIMIT_FSIZE, &old_rl);
    rl = old_rl;
    rl.rlim_cur = 200000;
    ATD_CHECK(setrlimit(RLIMIT_FSIZE, &rl) == 0);

    char msg[2][1024];
    for (int background = 1; background >= 0; background--) {
        atd_ctx *ctx = atd_ctx_create();
        char path[512];
        path_in(path, sizeof path, background ? "full_thread.csv" : "full_caller.csv");
        size_t ncols = 41, rows = 20000, r = 0;
        static const atd_var col = {"c", "-", "column"};
        atd_var cols[41];
        for (size_t i = 0; i < ncols; i++) {
            cols[i] = col;
        }
        atd_csv *csv = atd_csv_open(ctx, path, cols, ncols);
        ATD_CHECK(csv != NULL);
        atd_csv_set_thread(csv, background ? ATD_CSV_THREAD_ALWAYS : ATD_CSV_THREAD_NEVER);
        double row[41];
        uint64_t seed = 7;
        int rc = ATD_OK;
        for (r = 0; r < rows && rc == ATD_OK && csv != NULL; r++) {
            for (size_t i = 0; i < ncols; i++) {
                row[i] = value_of(&seed);
            }
            rc = atd_csv_row(csv, row);
        }
        /* 200 kB hold about 400 rows: the failure reaches a row well before the end (the
         * ring holds 8 blocks of 99 rows, the buffer 256 KiB). */
        ATD_CHECK_STATUS(rc, ATD_ERR_IO);
        ATD_CHECK(r < 3000);
        snprintf(msg[background], sizeof msg[background], "%s", atd_ctx_message(ctx));
        ATD_CHECK(strstr(msg[background], "File too large") != NULL);
        ATD_CHECK(strstr(msg[background], path) != NULL);
        /* The writer stays valid for the abort, and a second row repeats the error. */
        ATD_CHECK_STATUS(atd_csv_row(csv, row), ATD_ERR_IO);
        atd_csv_abort(csv);
        ATD_CHECK(access(path, F_OK) != 0);

        /* Failing late: an output of about 180 kB, beyond the limit only with its last
         * blocks, reported at a row or at the commit (the caller's buffer of 256 KiB holds it
         * all: it fails at the commit). */
        rl.rlim_cur = 150000;
        ATD_CHECK(setrlimit(RLIMIT_FSIZE, &rl) == 0);
        path_in(path, sizeof path, "full_commit.csv");
        csv = atd_csv_open(ctx, path, cols, ncols);
        ATD_CHECK(csv != NULL);
        atd_csv_set_thread(csv, background ? ATD_CSV_THREAD_ALWAYS : ATD_CSV_THREAD_NEVER);
        rc = ATD_OK;
        for (r = 0; r < 300 && rc == ATD_OK && csv != NULL; r++) {
            for (size_t i = 0; i < ncols; i++) {
                row[i] = value_of(&seed);
            }
            rc = atd_csv_row(csv, row);
        }
        if (background == 0) {
            ATD_CHECK_STATUS(rc, ATD_OK);
        }
        if (rc == ATD_OK) {
            ATD_CHECK_STATUS(atd_csv_commit(csv), ATD_ERR_IO);
        } else {
            atd_csv_abort(csv);
        }
        ATD_CHECK(strstr(atd_ctx_message(ctx), "File too large") != NULL);
        ATD_CHECK(access(path, F_OK) != 0);
        rl.rlim_cur = 200000;
        ATD_CHECK(setrlimit(RLIMIT_FSIZE, &rl) == 0);
        atd_ctx_destroy(ctx);
    }
    setrlimit(RLIMIT_FSIZE, &old_rl);
    sigaction(SIGXFSZ, &old_sa, NULL);
    /* The same message, up to the file names. */
    const char *a = strstr(msg[0], "(temporary file"), *b = strstr(msg[1], "(temporary file");
    ATD_CHECK(a != NULL && b != NULL);
    if (a != NULL && b != NULL) {
        ATD_CHECK(strcmp(strrchr(msg[0], ':'), strrchr(msg[1], ':')) == 0);
        ATD_CHECK(strncmp(msg[0], "writing '", 9) == 0 && strncmp(msg[1], "writing '", 9) == 0);
    }
    ATD_CHECK(entries_with(".partial-") == 0);
}

/* An abort while the thread has blocks in hand leaves nothing and does not wait for them to
 * be written; a writer reused after a comment starts its thread again. */
static void test_abort(void)
{
    atd_ctx *ctx = atd_ctx_create();
    char path[512];
    path_in(path, sizeof path, "aborted.csv");
    static const atd_var col = {"c", "-", "column"};
    atd_var cols[41];
    for (size_t i = 0; i < 41; i++) {
        cols[i] = col;
    }
    for (int k = 0; k < 20; k++) {
        atd_csv *csv = atd_csv_open(ctx, path, cols, 41);
        ATD_CHECK(csv != NULL);
        atd_csv_set_thread(csv, ATD_CSV_THREAD_ALWAYS);
        double row[41];
        uint64_t seed = 99 + (uint64_t)k;
        int rc = ATD_OK;
        for (int r = 0; r < 100 * k && rc == ATD_OK && csv != NULL; r++) {
            for (size_t i = 0; i < 41; i++) {
                row[i] = value_of(&seed);
            }
            rc = atd_csv_row(csv, row);
            if (k % 3 == 0 && r == 50 * k) {
                rc = atd_csv_comment(csv, "half way");
            }
        }
        ATD_CHECK_STATUS(rc, ATD_OK);
        atd_csv_abort(csv);
        ATD_CHECK(access(path, F_OK) != 0);
        ATD_CHECK(entries_with(".partial-") == 0);
    }
    atd_ctx_destroy(ctx);
}

int main(void)
{
    if (atd_test_tmpdir_make(tmpdir, sizeof tmpdir, "test_csv_writer") != 0) {
        return 2;
    }
    test_same_file();
    test_failed_write();
    test_abort();
    atd_test_tmpdir_finish(tmpdir);
    ATD_TEST_END();
}
