/* The .mat stream's refusal at the format's limit (atd_mat_stream_row): a MATLAB v5
 * variable holds less than 4 GiB, so a run that would outgrow it stops at the first row
 * beyond atd_mat_max_rows(nfields) with ATD_ERR_RANGE and a message that names the limit,
 * the file and the ways out, and leaves no file behind. Writing 4 GiB in a test would cost
 * a minute and the disk space, so this program links the stream against a limit of its own:
 * -Wl,--wrap=atd_mat_max_rows (tests/CMakeLists.txt) sends the stream's call here, which
 * answers a small number of rows (above one chunk, so that the rows before the limit spill
 * to the temporary file as in a long run); every other caller keeps the real limit. */
#define _XOPEN_SOURCE 700

#include <dirent.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "atdrive/context.h"
#include "atdrive/status.h"
#include "writers/matfile.h"
#include "test_util.h"

#define LIMIT_ROWS ((size_t)ATD_MAT_CHUNK_ROWS + 904)

size_t __real_atd_mat_max_rows(size_t nfields);
size_t __wrap_atd_mat_max_rows(size_t nfields);

size_t __wrap_atd_mat_max_rows(size_t nfields)
{
    return nfields > 0 ? LIMIT_ROWS : 0;
}

/* Files in dir (not . and ..). */
static int entries(const char *dir)
{
    DIR *d = opendir(dir);
    int n = 0;
    if (d == NULL) {
        return -1;
    }
    for (const struct dirent *e; (e = readdir(d)) != NULL;) {
        n += strcmp(e->d_name, ".") != 0 && strcmp(e->d_name, "..") != 0;
    }
    closedir(d);
    return n;
}

int main(void)
{
    /* The real limit of three columns: 4 GiB over 24 bytes a row, less the headers. */
    size_t real = __real_atd_mat_max_rows(3);
    ATD_CHECK(real > 170000000u && real < 179000000u);

    char dir[] = "/tmp/atd_mat_limit_XXXXXX";
    ATD_CHECK(mkdtemp(dir) != NULL);
    char path[300];
    snprintf(path, sizeof path, "%s/long.mat", dir);
    atd_ctx *ctx = atd_ctx_create();
    static const char *const names[] = {"time_s", "a", "b"};
    atd_mat_stream *s = atd_mat_stream_open(ctx, path, "long", 3, names);
    ATD_CHECK(s != NULL);
    if (s != NULL) {
        double row[3] = {0.0, 1.0, 2.0};
        int rc = ATD_OK;
        size_t written = 0;
        for (; written < LIMIT_ROWS && rc == ATD_OK; written++) {
            row[0] = (double)written;
            rc = atd_mat_stream_row(s, row);
        }
        ATD_CHECK_STATUS(rc, ATD_OK);
        ATD_CHECK(atd_mat_stream_rows(s) == LIMIT_ROWS);
        /* The row beyond the limit is refused, with the limit, the columns, the file. */
        ATD_CHECK_STATUS(atd_mat_stream_row(s, row), ATD_ERR_RANGE);
        const char *msg = atd_ctx_message(ctx);
        char want[400];
        snprintf(want, sizeof want, "more than %zu output rows of 3 columns for '%s'",
                 LIMIT_ROWS, path);
        ATD_CHECK(strstr(msg, want) != NULL);
        ATD_CHECK(strstr(msg, "holds at most 4 GiB") != NULL &&
                  strstr(msg, "write CSV instead") != NULL);
        ATD_CHECK(atd_mat_stream_rows(s) == LIMIT_ROWS);
        /* It stays refused; the run then aborts the stream: nothing is left. */
        ATD_CHECK_STATUS(atd_mat_stream_row(s, row), ATD_ERR_RANGE);
        ATD_CHECK(entries(dir) >= 1); /* the temporary file while the stream is open */
        atd_mat_stream_abort(s);
        ATD_CHECK(entries(dir) == 0);
    }
    rmdir(dir);
    atd_ctx_destroy(ctx);
    ATD_TEST_END();
}
