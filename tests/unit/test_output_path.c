/* The output path of a run: the column selection and interval rules shared by the scenario
 * file and `atdrive run` (io/output.h), and the .mat file written as a run goes
 * (atd_mat_stream): what libmatio reads back is what was written, across chunk boundaries,
 * with the marker of an incomplete run; it is the same file, byte for byte, that the
 * one-shot writer makes of the same columns; a failed or aborted stream leaves nothing; and
 * the heap it takes does not grow with the rows it writes. */
#define _XOPEN_SOURCE 700

#include <dirent.h>
#include <errno.h>
#include <matio.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "atdrive/assembly.h"
#include "atdrive/context.h"
#include "atdrive/status.h"
#include "io/output.h"
#include "writers/matfile.h"
#include "test_util.h"
#include "test_tmpdir.h"

static char tmpdir[256];

/* The heap, counted. The stream's columns wait in spill files that are mapped at the
 * commit, and the pages of a mapped file count in the resident size (VmHWM) once touched,
 * though the kernel may drop them at any time: the resident size no longer tells whether the
 * writer holds the rows. So this program replaces malloc, calloc, realloc, free and the
 * aligned forms for the whole process, libmatio and zlib included, with the C library's own
 * (glibc's __libc_* entry points) plus a count of the bytes held (malloc_usable_size) and of
 * their peak. Not under AddressSanitizer, which brings its own allocator; and only with glibc.
 * The program is single-threaded. The replacements are exported (the build hides symbols by
 * default), or the shared libraries would not see them. */
#if defined(__SANITIZE_ADDRESS__)
#define HEAP_COUNTED 0
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define HEAP_COUNTED 0
#endif
#endif
#if !defined(HEAP_COUNTED) && defined(__GLIBC__)
#define HEAP_COUNTED 1
#endif
#ifndef HEAP_COUNTED
#define HEAP_COUNTED 0
#endif

#if HEAP_COUNTED
#include <malloc.h>

/* Bytes held and their peak; volatile since the compiler takes malloc for a function
 * without side effects and might otherwise read them before the call. */
static volatile long long heap_now, heap_peak;

extern void *__libc_malloc(size_t n);
extern void *__libc_calloc(size_t n, size_t size);
extern void *__libc_realloc(void *p, size_t n);
extern void __libc_free(void *p);
extern void *__libc_memalign(size_t align, size_t n);
extern void *__libc_valloc(size_t n);
extern void *__libc_pvalloc(size_t n);

#define HEAP_EXPORT __attribute__((visibility("default")))

static void *counted(void *p)
{
    if (p != NULL) {
        heap_now += (long long)malloc_usable_size(p);
        heap_peak = heap_now > heap_peak ? heap_now : heap_peak;
    }
    return p;
}

HEAP_EXPORT void *malloc(size_t n)
{
    return counted(__libc_malloc(n));
}

HEAP_EXPORT void *calloc(size_t n, size_t size)
{
    return counted(__libc_calloc(n, size));
}

HEAP_EXPORT void free(void *p)
{
    if (p != NULL) {
        heap_now -= (long long)malloc_usable_size(p);
        __libc_free(p);
    }
}

HEAP_EXPORT void *realloc(void *p, size_t n)
{
    long long old = p != NULL ? (long long)malloc_usable_size(p) : 0;
    void *q = __libc_realloc(p, n);
    /* glibc's realloc(p, 0) frees p and returns NULL; a failure leaves p as it was. */
    if (q != NULL || n == 0) {
        heap_now -= old;
    }
    return counted(q);
}

HEAP_EXPORT void *memalign(size_t align, size_t n)
{
    return counted(__libc_memalign(align, n));
}

HEAP_EXPORT void *aligned_alloc(size_t align, size_t n)
{
    return counted(__libc_memalign(align, n));
}

HEAP_EXPORT int posix_memalign(void **out, size_t align, size_t n)
{
    void *p = counted(__libc_memalign(align, n));
    if (p == NULL) {
        return ENOMEM;
    }
    *out = p;
    return 0;
}

HEAP_EXPORT void *valloc(size_t n)
{
    return counted(__libc_valloc(n));
}

HEAP_EXPORT void *pvalloc(size_t n)
{
    return counted(__libc_pvalloc(n));
}
#endif

static void path_in(char *buf, size_t len, const char *name)
{
    snprintf(buf, len, "%s/%s", tmpdir, name);
}

static int entries(void)
{
    DIR *d = opendir(tmpdir);
    int n = 0;
    struct dirent *e;
    while (d != NULL && (e = readdir(d)) != NULL) {
        n += e->d_name[0] != '.';
    }
    if (d != NULL) {
        closedir(d);
    }
    return n;
}

static void test_columns(void)
{
    size_t ny = 0;
    const atd_var *vars = atd_scenario_outputs(ATD_SCENARIO_DRIVELINE, &ny);
    atd_columns c;
    char why[600];
    int gear = atd_var_find(vars, ny, "gear");
    int rpm = atd_var_find(vars, ny, "engine_speed_rpm");
    int t = atd_var_find(vars, ny, "time_s");
    ATD_CHECK(gear > 0 && rpm > 0 && t >= 0);
    /* The order given, time_s first whether named or not, event_kind where it is named. */
    ATD_CHECK_STATUS(atd_columns_parse(vars, ny, "gear, engine_speed_rpm,event_kind", &c, why,
                                       sizeof why), ATD_OK);
    ATD_CHECK(c.n == 4 && c.index[0] == t && c.index[1] == gear && c.index[2] == rpm &&
              c.index[3] == ATD_COLUMN_EVENT_INDEX);
    ATD_CHECK(atd_columns_has_event_kind(&c));
    ATD_CHECK_STATUS(atd_columns_parse(vars, ny, "gear,time_s", &c, why, sizeof why), ATD_OK);
    ATD_CHECK(c.n == 2 && c.index[0] == t && c.index[1] == gear);
    ATD_CHECK(!atd_columns_has_event_kind(&c));
    ATD_CHECK_STATUS(atd_columns_parse(vars, ny, "all,event_kind", &c, why, sizeof why), ATD_OK);
    ATD_CHECK(c.n == ny + 1 && c.index[ny] == ATD_COLUMN_EVENT_INDEX);
    atd_columns all;
    ATD_CHECK_STATUS(atd_columns_all(ny, &all), ATD_OK);
    ATD_CHECK(all.n == ny && memcmp(all.index, c.index, ny * sizeof *c.index) == 0);
    /* Errors name the column and what is near it. */
    ATD_CHECK_STATUS(atd_columns_parse(vars, ny, "gear,engin_speed_rpm", &c, why, sizeof why),
                     ATD_ERR_UNKNOWN_KEY);
    ATD_CHECK(atd_test_contains(why, "'engin_speed_rpm'") &&
              atd_test_contains(why, "did you mean 'engine_speed_rpm'"));
    ATD_CHECK_STATUS(atd_columns_parse(vars, ny, "event_knd", &c, why, sizeof why),
                     ATD_ERR_UNKNOWN_KEY);
    ATD_CHECK(atd_test_contains(why, "'event_kind'"));
    ATD_CHECK_STATUS(atd_columns_parse(vars, ny, "qqqqqq", &c, why, sizeof why),
                     ATD_ERR_UNKNOWN_KEY);
    ATD_CHECK(atd_test_contains(why, "not an output"));
    ATD_CHECK_STATUS(atd_columns_parse(vars, ny, "gear,gear", &c, why, sizeof why),
                     ATD_ERR_INVALID);
    ATD_CHECK(atd_test_contains(why, "'gear' is named twice"));
    ATD_CHECK_STATUS(atd_columns_parse(vars, ny, "all,gear", &c, why, sizeof why),
                     ATD_ERR_INVALID);
    ATD_CHECK_STATUS(atd_columns_parse(vars, ny, "gear,", &c, why, sizeof why), ATD_ERR_INVALID);
    ATD_CHECK(atd_test_contains(why, "empty column name"));
    ATD_CHECK_STATUS(atd_columns_parse(vars, ny, "", &c, why, sizeof why), ATD_ERR_INVALID);
    char longname[200];
    memset(longname, 'x', sizeof longname - 1);
    longname[sizeof longname - 1] = '\0';
    ATD_CHECK_STATUS(atd_columns_parse(vars, ny, longname, &c, why, sizeof why),
                     ATD_ERR_UNKNOWN_KEY);
}

static void test_interval(void)
{
    char why[400];
    ATD_CHECK_STATUS(atd_output_interval_check(0.01, 0.0, 50.0, why, sizeof why), ATD_OK);
    ATD_CHECK_STATUS(atd_output_interval_check(50.0, 0.0, 50.0, why, sizeof why), ATD_OK);
    ATD_CHECK_STATUS(atd_output_interval_check(50.5, 0.0, 50.0, why, sizeof why), ATD_ERR_RANGE);
    ATD_CHECK(atd_test_contains(why, "allowed (0, 50] s"));
    ATD_CHECK_STATUS(atd_output_interval_check(0.0, 0.0, 50.0, why, sizeof why), ATD_ERR_RANGE);
    ATD_CHECK_STATUS(atd_output_interval_check(-1.0, 0.0, 50.0, why, sizeof why), ATD_ERR_RANGE);
    ATD_CHECK_STATUS(atd_output_interval_check(NAN, 0.0, 50.0, why, sizeof why), ATD_ERR_RANGE);
    ATD_CHECK_STATUS(atd_output_interval_check(1e-7, 0.0, 50.0, why, sizeof why), ATD_ERR_RANGE);
    ATD_CHECK(atd_test_contains(why, "at most 1e+08 rows"));
    /* Far from t = 0 the time resolution (1e-12 of the time) is the bound. */
    ATD_CHECK_STATUS(atd_output_interval_check(1e-6, 1e7, 1.0, why, sizeof why), ATD_ERR_RANGE);
    ATD_CHECK(atd_test_contains(why, "time resolution"));
}

/* Column c of row r of the test data: distinct, not all compressible. */
static double value(size_t r, size_t c)
{
    return (double)r * 0.001 + (double)c * 1000.0 + (double)((r * 2654435761u + c) % 977);
}

/* Writes nrows rows of nf columns through a stream; ATD_OK or the first failure. */
static int stream_rows(atd_ctx *ctx, const char *path, size_t nf, size_t nrows,
                       const double *stop)
{
    const char *names[] = {"time_s", "a_rad_s", "b_Nm", "event_kind"};
    atd_mat_stream *s = atd_mat_stream_open(ctx, path, "stream-run", nf, names);
    if (s == NULL) {
        return atd_ctx_status(ctx);
    }
    double row[4];
    for (size_t r = 0; r < nrows; r++) {
        for (size_t c = 0; c < nf; c++) {
            row[c] = value(r, c);
        }
        int rc = atd_mat_stream_row(s, row);
        if (rc != ATD_OK) {
            atd_mat_stream_abort(s);
            return rc;
        }
    }
    ATD_CHECK(atd_mat_stream_rows(s) == nrows);
    return stop != NULL ? atd_mat_stream_commit_incomplete(s, *stop) : atd_mat_stream_commit(s);
}

/* Whether the file holds the struct stream_run of nf fields with the test data, as libmatio
 * reads it, and (with stop) the marker struct after it. */
static int reads_back(const char *path, size_t nf, size_t nrows, const double *stop)
{
    mat_t *m = Mat_Open(path, MAT_ACC_RDONLY);
    if (m == NULL) {
        return 0;
    }
    int ok = 1;
    matvar_t *v = Mat_VarReadNext(m);
    ok = v != NULL && strcmp(v->name, "stream_run") == 0 && v->class_type == MAT_C_STRUCT &&
         Mat_VarGetNumberOfFields(v) == nf;
    for (size_t c = 0; ok && c < nf; c++) {
        const matvar_t *f = Mat_VarGetStructFieldByIndex(v, c, 0);
        ok = f != NULL && f->class_type == MAT_C_DOUBLE && f->dims[0] == nrows &&
             f->dims[1] == 1;
        const double *d = ok ? f->data : NULL;
        for (size_t r = 0; ok && r < nrows; r++) {
            ok = d[r] == value(r, c);
        }
    }
    Mat_VarFree(v);
    v = ok ? Mat_VarReadNext(m) : NULL;
    if (stop != NULL) {
        ok = ok && v != NULL && strcmp(v->name, "stream_run_incomplete") == 0;
        const matvar_t *f = ok ? Mat_VarGetStructFieldByIndex(v, 0, 0) : NULL;
        ok = ok && f != NULL && f->dims[0] == 1 && ((const double *)f->data)[0] == *stop;
        Mat_VarFree(v);
        v = ok ? Mat_VarReadNext(m) : NULL;
    }
    ok = ok && v == NULL;
    Mat_VarFree(v);
    Mat_Close(m);
    return ok;
}

static long status_kb(const char *key)
{
    FILE *f = fopen("/proc/self/status", "r");
    char line[256];
    long kb = -1;
    size_t n = strlen(key);
    while (f != NULL && fgets(line, sizeof line, f) != NULL) {
        if (strncmp(line, key, n) == 0) {
            kb = strtol(line + n, NULL, 10);
        }
    }
    if (f != NULL) {
        fclose(f);
    }
    return kb;
}

static void test_stream(atd_ctx *ctx)
{
    char path[512], one[512];
    path_in(path, sizeof path, "stream.mat");
    /* Across chunk boundaries, an exact chunk, none at all, and a handful of rows. */
    const size_t counts[] = {0, 1, 5, ATD_MAT_CHUNK_ROWS, (size_t)3 * ATD_MAT_CHUNK_ROWS + 17};
    for (size_t i = 0; i < sizeof counts / sizeof counts[0]; i++) {
        ATD_CHECK_STATUS(stream_rows(ctx, path, 4, counts[i], NULL), ATD_OK);
        ATD_CHECK(reads_back(path, 4, counts[i], NULL));
        ATD_CHECK(entries() == 1); /* neither the temporary nor the spill file is left */
    }
    double stop = 12.5;
    ATD_CHECK_STATUS(stream_rows(ctx, path, 3, (size_t)2 * ATD_MAT_CHUNK_ROWS + 3, &stop), ATD_OK);
    ATD_CHECK(reads_back(path, 3, (size_t)2 * ATD_MAT_CHUNK_ROWS + 3, &stop));
    ATD_CHECK(entries() == 1);

    /* The same columns through the one-shot writer: the same file, byte for byte. */
    size_t n = (size_t)2 * ATD_MAT_CHUNK_ROWS + 99;
    ATD_CHECK_STATUS(stream_rows(ctx, path, 4, n, NULL), ATD_OK);
    double *cols[4];
    const char *names[] = {"time_s", "a_rad_s", "b_Nm", "event_kind"};
    for (size_t c = 0; c < 4; c++) {
        cols[c] = malloc(n * sizeof *cols[c]);
        for (size_t r = 0; cols[c] != NULL && r < n; r++) {
            cols[c][r] = value(r, c);
        }
    }
    path_in(one, sizeof one, "oneshot.mat");
    atd_mat *m = atd_mat_open(ctx, one);
    ATD_CHECK(m != NULL);
    if (m != NULL && cols[0] && cols[1] && cols[2] && cols[3]) {
        ATD_CHECK_STATUS(atd_mat_add_struct(m, "stream-run", 4, names, cols, n), ATD_OK);
        ATD_CHECK_STATUS(atd_mat_commit(m), ATD_OK);
        char *a = NULL, *b = NULL;
        FILE *fa = fopen(path, "rb"), *fb = fopen(one, "rb");
        long la = -1, lb = -2;
        if (fa && fb) {
            fseek(fa, 0, SEEK_END);
            fseek(fb, 0, SEEK_END);
            la = ftell(fa);
            lb = ftell(fb);
            rewind(fa);
            rewind(fb);
            a = malloc((size_t)la);
            b = malloc((size_t)lb);
        }
        ATD_CHECK(la == lb && a != NULL && b != NULL &&
                  fread(a, 1, (size_t)la, fa) == (size_t)la &&
                  fread(b, 1, (size_t)lb, fb) == (size_t)lb && memcmp(a, b, (size_t)la) == 0);
        free(a);
        free(b);
        if (fa) {
            fclose(fa);
        }
        if (fb) {
            fclose(fb);
        }
    } else {
        atd_mat_abort(m);
    }
    for (size_t c = 0; c < 4; c++) {
        free(cols[c]);
    }
    remove(one);

    /* Refused names; an abort leaves nothing. */
    const char *clash[] = {"a-b", "a_b"};
    ATD_CHECK(atd_mat_stream_open(ctx, path, "x", 2, clash) == NULL);
    ATD_CHECK(atd_ctx_status(ctx) == ATD_ERR_INVALID);
    ATD_CHECK(atd_mat_stream_open(ctx, path, "", 2, names) == NULL);
    remove(path);
    atd_mat_stream *s = atd_mat_stream_open(ctx, path, "x", 4, names);
    ATD_CHECK(s != NULL);
    double row[4] = {1, 2, 3, 0};
    for (size_t r = 0; s != NULL && r < (size_t)2 * ATD_MAT_CHUNK_ROWS; r++) {
        (void)atd_mat_stream_row(s, row);
    }
    atd_mat_stream_abort(s);
    ATD_CHECK(entries() == 0);
    /* A directory that does not exist: the reason, and nothing made. */
    char bad[600];
    snprintf(bad, sizeof bad, "%s/missing/x.mat", tmpdir);
    ATD_CHECK(atd_mat_stream_open(ctx, bad, "x", 4, names) == NULL);
    ATD_CHECK(atd_test_contains(atd_ctx_message(ctx), "missing/x.mat"));
    ATD_CHECK(entries() == 0);
}

#if HEAP_COUNTED
/* The peak of the heap above what it held before, while nrows rows of nf columns are
 * streamed and committed. */
static long long stream_heap_peak(atd_ctx *ctx, const char *path, size_t nf, size_t nrows)
{
    long long before = heap_now;
    heap_peak = heap_now;
    ATD_CHECK_STATUS(stream_rows(ctx, path, nf, nrows, NULL), ATD_OK);
    return heap_peak - before;
}
#endif

/* The heap does not grow with the rows: 10x the rows, the same peak within 64 KiB, under
 * 1 MiB (holding the rows would take 32 MB more; the chunk is 4 x 4096 x 8 bytes = 128 KiB,
 * zlib's deflate state about 260 KiB). What is counted is every
 * allocation of the process (see HEAP_COUNTED above), not the resident size, which counts
 * the pages of the mapped spill files. */
static void test_bounded(atd_ctx *ctx)
{
    char path[512];
    path_in(path, sizeof path, "big.mat");
#if HEAP_COUNTED
    /* The meter sees what is held: 32 MB allocated raise the peak by as much. */
    heap_peak = heap_now;
    long long before = heap_now;
    char *volatile block = malloc((size_t)32 << 20);
    ATD_CHECK(block != NULL && heap_peak - before >= (long long)32 << 20);
    free(block);
    ATD_CHECK(heap_now == before);
    long long small = stream_heap_peak(ctx, path, 4, 100000);
    long long big = stream_heap_peak(ctx, path, 4, 1000000);
    fprintf(stderr, "peak heap while streaming: %lld bytes for 1e5 rows, %lld bytes for 1e6 "
            "rows of 4 columns\n", small, big);
    long long chunk = (long long)ATD_MAT_CHUNK_ROWS * 4 * 8;
    ATD_CHECK(small > chunk && big > chunk);
    ATD_CHECK(big < (long long)1 << 20 && big - small < (long long)64 << 10);
#else
    ATD_CHECK_STATUS(stream_rows(ctx, path, 4, 1000000, NULL), ATD_OK);
    fprintf(stderr, "heap not counted (AddressSanitizer or not glibc): rows only written\n");
#endif
    fprintf(stderr, "resident: peak %ld kB, of which now file pages %ld kB\n",
            status_kb("VmHWM:"), status_kb("RssFile:"));
    ATD_CHECK(reads_back(path, 4, 1000000, NULL));
    ATD_CHECK(entries() == 1); /* no spill or read-back file left */
    remove(path);
}

int main(void)
{
    if (atd_test_tmpdir_make(tmpdir, sizeof tmpdir, "test_output_path") != 0) {
        return 2;
    }
    atd_ctx *ctx = atd_ctx_create();
    if (ctx == NULL) {
        return 2;
    }
    test_columns();
    test_interval();
    test_stream(ctx);
    test_bounded(ctx);
    atd_ctx_destroy(ctx);
    atd_test_tmpdir_finish(tmpdir);
    ATD_TEST_END();
}
