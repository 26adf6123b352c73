/* The library's output and text helpers at their edges: a MATLAB v5 struct beyond 4 GiB is
 * refused at once and with its reason, before a byte of it is read or written; a table
 * meant for one stops growing at that size; result files are created with the umask's mode,
 * never onto a FIFO, a link or a directory, and written whole; text is escaped for
 * terminals and checked as UTF-8; a plot whose range a double cannot span is refused and
 * one with malformed UTF-8 text is drawn. */
#define _XOPEN_SOURCE 700

#include <dirent.h>
#include <errno.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "atdrive/context.h"
#include "atdrive/status.h"
#include "writers/matfile.h"
#include "writers/outfile.h"
#include "writers/plot.h"
#include "writers/report.h"
#include "writers/text.h"
#include "test_util.h"
#include "test_tmpdir.h"

static char tmpdir[256];

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void path_in(char *buf, size_t len, const char *name)
{
    snprintf(buf, len, "%s/%s", tmpdir, name);
}

/* Entries of the test directory whose name contains part. */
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

static void test_mat_size(void)
{
    char path[512];
    path_in(path, sizeof path, "huge.mat");
    atd_ctx *ctx = atd_ctx_create();
    atd_mat *m = atd_mat_open(ctx, path);
    ATD_CHECK(m != NULL);
    /* 2^29 rows of one column are 4 GiB: refused before the column is read, so a column of
     * four values is enough (reading it would crash). */
    double four[4] = {1.5, 2.5, 3.5, 4.5};
    double *cols[1] = {four};
    const char *names[1] = {"x"};
    double t0 = now_s();
    int rc = m != NULL ? atd_mat_add_struct(m, "run", 1, names, cols, (size_t)1 << 29)
                       : ATD_ERR_INVALID;
    double took = now_s() - t0;
    ATD_CHECK_STATUS(rc, ATD_ERR_RANGE);
    const char *msg = atd_ctx_message(ctx);
    ATD_CHECK(atd_test_contains(msg, path));
    ATD_CHECK(atd_test_contains(msg, "less than 4 GiB"));
    ATD_CHECK(atd_test_contains(msg, "4294967296 bytes"));
    ATD_CHECK(atd_test_contains(msg, "536870912 rows"));
    ATD_CHECK(took < 1.0);
    printf("4 GiB struct refused in %.3f ms: %s\n", took * 1e3, msg);
    atd_mat_abort(m);
    ATD_CHECK(entries_with("huge.mat") == 0);

    /* The limit: every byte count of the struct stays 32-bit, and one more row breaks it. */
    size_t widths[3] = {1, 27, 42};
    for (size_t i = 0; i < 3; i++) {
        size_t n = widths[i], rows = atd_mat_max_rows(n);
        double bytes = (double)rows * (double)n * 8.0;
        ATD_CHECK(bytes < 4294967296.0 && bytes > 4294967296.0 - 1.0e5 * (double)n);
    }
    ATD_CHECK(atd_mat_max_rows(0) == 0);
    atd_ctx_destroy(ctx);
}

static void test_table_limit(void)
{
    static const atd_var cols[2] = {{"a", "-", "first"}, {"b", "-", "second"}};
    atd_ctx *ctx = atd_ctx_create();
    atd_table t;
    ATD_CHECK_STATUS(atd_table_init(&t, ctx, cols, 2), ATD_OK);
    ATD_CHECK(t.max_rows == atd_mat_max_rows(3));
    /* A small limit stands in for the 4 GiB one, which works the same way. */
    t.max_rows = 3;
    double y[2] = {1.0, 2.0};
    for (int k = 0; k < 3; k++) {
        ATD_CHECK_STATUS(atd_table_append(&t, 0.0, y, 2, ATD_ROW_SAMPLE), ATD_OK);
    }
    ATD_CHECK_STATUS(atd_table_append(&t, 0.0, y, 2, ATD_ROW_SAMPLE), ATD_ERR_RANGE);
    ATD_CHECK(t.nrows == 3);
    ATD_CHECK(atd_test_contains(atd_ctx_message(ctx), "a MATLAB v5 variable holds at most 4 GiB"));
    atd_table_free(&t);
    atd_ctx_destroy(ctx);
}

static void test_targets(void)
{
    atd_ctx *ctx = atd_ctx_create();
    char reg[512], fifo[512], link[512], dir[512], missing[512];
    path_in(reg, sizeof reg, "regular.txt");
    path_in(fifo, sizeof fifo, "a.fifo");
    path_in(link, sizeof link, "null.link");
    path_in(dir, sizeof dir, "a.dir");
    path_in(missing, sizeof missing, "missing.txt");
    FILE *f = fopen(reg, "w");
    if (f != NULL) {
        fputs("old\n", f);
        fclose(f);
    }
    ATD_CHECK(mkfifo(fifo, 0644) == 0);
    ATD_CHECK(symlink("/dev/null", link) == 0);
    ATD_CHECK(mkdir(dir, 0755) == 0);
    ATD_CHECK_STATUS(atd_out_check_target(ctx, reg), ATD_OK);
    ATD_CHECK_STATUS(atd_out_check_target(ctx, missing), ATD_OK);
    ATD_CHECK_STATUS(atd_out_check_target(ctx, fifo), ATD_ERR_IO);
    ATD_CHECK(atd_test_contains(atd_ctx_message(ctx), "it is a FIFO"));
    ATD_CHECK_STATUS(atd_out_check_target(ctx, link), ATD_ERR_IO);
    ATD_CHECK(atd_test_contains(atd_ctx_message(ctx), "symbolic link (to '/dev/null')"));
    ATD_CHECK_STATUS(atd_out_check_target(ctx, dir), ATD_ERR_IO);
    ATD_CHECK(atd_test_contains(atd_ctx_message(ctx), "it is a directory"));

    /* A whole write replaces the regular file; onto the FIFO it is refused. */
    ATD_CHECK_STATUS(atd_out_write(ctx, reg, "new contents\n", 13), ATD_OK);
    char *text = atd_test_read_text(reg);
    ATD_CHECK(text != NULL && strcmp(text, "new contents\n") == 0);
    free(text);
    ATD_CHECK_STATUS(atd_out_write(ctx, fifo, "x", 1), ATD_ERR_IO);
    struct stat st;
    ATD_CHECK(lstat(fifo, &st) == 0 && S_ISFIFO(st.st_mode));
    ATD_CHECK(lstat(link, &st) == 0 && S_ISLNK(st.st_mode));

    /* New files get 0666 less the umask, like any file a program creates. */
    static const mode_t masks[3] = {022, 077, 002};
    for (size_t i = 0; i < 3; i++) {
        mode_t old = umask(masks[i]);
        char tmpl[512];
        path_in(tmpl, sizeof tmpl, "mode.partial-XXXXXX");
        int fd = atd_out_mkstemp(tmpl);
        umask(old);
        ATD_CHECK(fd >= 0);
        ATD_CHECK(fd >= 0 && fstat(fd, &st) == 0 && (st.st_mode & 0777) == (0666 & ~masks[i]));
        if (fd >= 0) {
            close(fd);
            unlink(tmpl);
        }
    }
    ATD_CHECK(entries_with(".partial-") == 0);
    atd_ctx_destroy(ctx);
}

static void test_text(void)
{
    char buf[256];
    ATD_CHECK(strcmp(atd_text_escape("plain text", buf, sizeof buf), "plain text") == 0);
    ATD_CHECK(strcmp(atd_text_escape("a\x1b[31mb", buf, sizeof buf), "a\\x1b[31mb") == 0);
    ATD_CHECK(strcmp(atd_text_escape("tab\tnl\n", buf, sizeof buf), "tab\\x09nl\\x0a") == 0);
    /* U+009B (CSI) is a control; U+00E9, U+2013 and U+1F600 are text. */
    ATD_CHECK(strcmp(atd_text_escape("\xc2\x9b" "x", buf, sizeof buf), "\\xc2\\x9bx") == 0);
    ATD_CHECK(strcmp(atd_text_escape("\xc3\xa9\xe2\x80\x93\xf0\x9f\x98\x80", buf, sizeof buf),
                     "\xc3\xa9\xe2\x80\x93\xf0\x9f\x98\x80") == 0);
    ATD_CHECK(strcmp(atd_text_escape("\xff\xfe\x7f", buf, sizeof buf), "\\xff\\xfe\\x7f") == 0);
    ATD_CHECK(strcmp(atd_text_escape("abcdefghij", buf, 8), "abcd...") == 0);
    /* RFC 3629: no overlong forms, no surrogates, nothing above U+10FFFF, no cut sequence. */
    ATD_CHECK(atd_utf8_char("\xc0\x80") == 0);
    ATD_CHECK(atd_utf8_char("\xe0\x80\x80") == 0);
    ATD_CHECK(atd_utf8_char("\xed\xa0\x80") == 0);
    ATD_CHECK(atd_utf8_char("\xf4\x90\x80\x80") == 0);
    ATD_CHECK(atd_utf8_char("\xe2\x80") == 0);
    ATD_CHECK(atd_utf8_char("\xf0\x9f\x98\x80") == 4);
    ATD_CHECK(atd_utf8_char("\xef\xbf\xbd") == 3);
    ATD_CHECK(atd_utf8_char("") == 0);
}

static void test_plot_edges(void)
{
    atd_ctx *ctx = atd_ctx_create();
    char path[512];
    double x[3] = {0.0, 1.0, 2.0}, wide[3] = {-1e308, 0.0, 1e308}, y[3] = {1.0, 3.0, 2.0};
    atd_plot_series s = {x, wide, 3, "v", 0, ATD_PLOT_SOLID, 0.0};
    atd_plot_panel p = {0};
    p.xlabel = "x";
    p.ylabel = "y";
    p.series = &s;
    p.n_series = 1;
    atd_plot_figure fig = {"range", &p, 1, 0, 0};
    path_in(path, sizeof path, "wide.png");
    ATD_CHECK_STATUS(atd_plot_write(ctx, &fig, path), ATD_ERR_RANGE);
    ATD_CHECK(atd_test_contains(atd_ctx_message(ctx), "cannot be drawn"));
    ATD_CHECK(entries_with("wide.png") == 0);

    /* Malformed UTF-8 in every kind of text is drawn with U+FFFD. */
    s.y = y;
    s.label = "v\xff";
    p.title = "panel \xc3";
    p.xlabel = "x \xe2\x28\xa1";
    fig.title = "title \xff\xfe \x1b[2J";
    path_in(path, sizeof path, "utf8.svg");
    ATD_CHECK_STATUS(atd_plot_write(ctx, &fig, path), ATD_OK);
    char *svg = atd_test_read_text(path);
    ATD_CHECK(svg != NULL && strstr(svg, "</svg>") != NULL);
    free(svg);
    atd_ctx_destroy(ctx);
}

int main(void)
{
    if (atd_test_tmpdir_make(tmpdir, sizeof tmpdir, "test_outputs") != 0) {
        return 2;
    }
    test_mat_size();
    test_table_limit();
    test_targets();
    test_text();
    test_plot_edges();
    atd_test_tmpdir_finish(tmpdir);
    ATD_TEST_END();
}
