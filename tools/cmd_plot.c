/* atdrive plot CSV --x COL --y COL[,COL...] [--out FILE.png|.svg] [--title T]: draws columns
 * of any CSV file atdrive wrote (a run, the converter map) as one panel of line series. Axis
 * labels take the unit and description from the model's variable tables when the column is
 * one of theirs. Cells must be numbers (nan and inf are accepted and break the line). */
#define _POSIX_C_SOURCE 200809L

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "atdrive/assembly.h"
#include "atdrive/status.h"
#include "cli.h"
#include "io/plot.h"

/* Columns one plot may draw against x. */
#define PLOT_MAX_Y 16
#define LABEL_LEN 256

typedef struct csv_data {
    char **names;       /* header fields */
    size_t ncols;
    int want[PLOT_MAX_Y + 1]; /* column indices: x first, then the y columns */
    size_t nwant;
    double *v[PLOT_MAX_Y + 1]; /* values of the wanted columns */
    size_t nrows, cap;
} csv_data;

static void plot_usage(FILE *f)
{
    fprintf(f, "usage: atdrive plot CSV --x COL --y COL[,COL...] [--out FILE] [--title TEXT]\n\n"
               "Draws the columns --y (comma-separated, at most %d) of a CSV file written by\n"
               "atdrive against the column --x, as one panel with a legend. FILE ends in .png\n"
               "or .svg (default: the CSV's name with .png). nan and inf cells break the lines.\n",
               PLOT_MAX_Y);
}

static void data_free(csv_data *d)
{
    for (size_t i = 0; i < d->ncols; i++) {
        free(d->names[i]);
    }
    free(d->names);
    for (size_t k = 0; k < d->nwant; k++) {
        free(d->v[k]);
    }
}

/* Splits the header line into fields; a field may be quoted (RFC 4180, "" for a quote). */
static int parse_header(csv_data *d, const char *line, const char *file)
{
    size_t cap = 16;
    d->names = malloc(cap * sizeof *d->names);
    const char *c = line;
    while (d->names != NULL) {
        size_t len = strlen(c), k = 0;
        char *field = malloc(len + 1);
        if (field == NULL) {
            break;
        }
        if (*c == '"') {
            for (c++; *c && !(*c == '"' && c[1] != '"'); c++) {
                field[k++] = *c;
                c += *c == '"';
            }
            c += *c == '"';
        } else {
            while (*c && *c != ',' && *c != '\n' && *c != '\r') {
                field[k++] = *c++;
            }
        }
        field[k] = '\0';
        if (d->ncols == cap) {
            char **n = realloc(d->names, 2 * cap * sizeof *n);
            if (n == NULL) {
                free(field);
                break;
            }
            d->names = n;
            cap *= 2;
        }
        /* The loop runs only while d->names is not NULL. */
        /* cppcheck-suppress nullPointerRedundantCheck */
        d->names[d->ncols++] = field;
        if (*c != ',') {
            return 0;
        }
        c++;
    }
    fprintf(stderr, "atdrive plot: out of memory reading the header of '%s'\n", file);
    return -1;
}

static int find_col(const csv_data *d, const char *name)
{
    for (size_t i = 0; i < d->ncols; i++) {
        if (strcmp(d->names[i], name) == 0) {
            return (int)i;
        }
    }
    return -1;
}

static void unknown_column(const csv_data *d, const char *name, const char *file)
{
    fprintf(stderr, "atdrive plot: '%s' has no column '%s'; available columns:", file, name);
    for (size_t i = 0; i < d->ncols; i++) {
        fprintf(stderr, "%s %s", i ? "," : "", d->names[i]);
    }
    fputc('\n', stderr);
}

/* Parses one data line, keeping the wanted cells. */
static int parse_row(csv_data *d, char *line, long lineno, const char *file)
{
    if (d->nrows == d->cap) {
        size_t cap = d->cap ? 2 * d->cap : 1024;
        for (size_t k = 0; k < d->nwant; k++) {
            double *n = realloc(d->v[k], cap * sizeof *n);
            if (n == NULL) {
                fprintf(stderr, "atdrive plot: out of memory at line %ld of '%s'\n", lineno,
                        file);
                return -1;
            }
            d->v[k] = n;
        }
        d->cap = cap;
    }
    char *c = line;
    for (size_t col = 0; col < d->ncols; col++) {
        char *end = c;
        while (*end && *end != ',' && *end != '\n' && *end != '\r') {
            end++;
        }
        char sep = *end;
        *end = '\0';
        char *num_end = NULL;
        errno = 0;
        double v = strtod(c, &num_end);
        if (num_end == c || *num_end != '\0') {
            fprintf(stderr, "atdrive plot: '%s' line %ld, column %zu (%s): '%s' is not a "
                            "number\n", file, lineno, col + 1, d->names[col], c);
            return -1;
        }
        for (size_t k = 0; k < d->nwant; k++) {
            if ((size_t)d->want[k] == col) {
                d->v[k][d->nrows] = v;
            }
        }
        if ((sep != ',') != (col + 1 == d->ncols)) {
            fprintf(stderr, "atdrive plot: '%s' line %ld has %s fields than the header's %zu\n",
                    file, lineno, sep == ',' ? "more" : "fewer", d->ncols);
            return -1;
        }
        c = end + 1;
    }
    d->nrows++;
    return 0;
}

static int read_csv(csv_data *d, const char *file, const char *xcol, char **ycols, size_t ny)
{
    FILE *f = fopen(file, "r");
    if (f == NULL) {
        fprintf(stderr, "atdrive plot: cannot open '%s': %s\n", file, strerror(errno));
        return -1;
    }
    char *line = NULL;
    size_t cap = 0;
    long lineno = 0;
    int rc = 0;
    ssize_t len;
    while (rc == 0 && (len = getline(&line, &cap, f)) >= 0) {
        lineno++;
        if (lineno == 1) {
            rc = parse_header(d, line, file);
            for (size_t k = 0; rc == 0 && k <= ny; k++) {
                const char *name = k == 0 ? xcol : ycols[k - 1];
                int c = find_col(d, name);
                if (c < 0) {
                    unknown_column(d, name, file);
                    rc = -1;
                }
                d->want[d->nwant++] = c;
            }
            continue;
        }
        if (strspn(line, " \t\r\n") == (size_t)len) {
            continue;
        }
        rc = parse_row(d, line, lineno, file);
    }
    if (rc == 0 && ferror(f)) {
        fprintf(stderr, "atdrive plot: error reading '%s': %s\n", file, strerror(errno));
        rc = -1;
    }
    if (rc == 0 && lineno == 0) {
        fprintf(stderr, "atdrive plot: '%s' is empty (no header line)\n", file);
        rc = -1;
    }
    if (rc == 0 && d->nrows == 0) {
        fprintf(stderr, "atdrive plot: '%s' has a header but no data rows\n", file);
        rc = -1;
    }
    free(line);
    fclose(f);
    return rc;
}

/* The model's description of a column, if it is one of the rig or driveline outputs. */
static const atd_var *known_var(const char *name)
{
    static const atd_scenario_kind kinds[2] = {ATD_SCENARIO_DRIVELINE, ATD_SCENARIO_RIG};
    for (int k = 0; k < 2; k++) {
        size_t n;
        const atd_var *v = atd_scenario_outputs(kinds[k], &n);
        int i = atd_var_find(v, n, name);
        if (i >= 0) {
            return &v[i];
        }
    }
    return NULL;
}

static void axis_label(char *buf, size_t len, const char *name)
{
    const atd_var *v = known_var(name);
    if (v != NULL) {
        snprintf(buf, len, "%s: %s [%s]", name, v->description, v->unit);
    } else {
        snprintf(buf, len, "%s", name);
    }
}

/* Splits a comma-separated list in place. */
static size_t split_list(char *list, char **out, size_t max)
{
    size_t n = 0;
    for (char *tok = strtok(list, ","); tok != NULL; tok = strtok(NULL, ",")) {
        if (n == max) {
            return max + 1;
        }
        out[n++] = tok;
    }
    return n;
}

int atd_cmd_plot(int argc, char **argv)
{
    const char *file = NULL, *xcol = NULL, *ylist = NULL, *out = NULL, *title = NULL;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        const char *val = i + 1 < argc ? argv[i + 1] : NULL;
        /* argv[i] is never NULL for i < argc, whatever the analyser assumes of val. */
        /* NOLINTNEXTLINE(clang-analyzer-core.NonNullParamChecker) */
        if (strcmp(a, "--help") == 0) {
            plot_usage(stdout);
            return ATD_EXIT_OK;
        } else if (strcmp(a, "--x") == 0 && val != NULL) {
            xcol = argv[++i];
        } else if (strcmp(a, "--y") == 0 && val != NULL) {
            ylist = argv[++i];
        } else if (strcmp(a, "--out") == 0 && val != NULL) {
            out = argv[++i];
        } else if (strcmp(a, "--title") == 0 && val != NULL) {
            title = argv[++i];
        } else if (a[0] != '-' && file == NULL) {
            file = a;
        } else {
            fprintf(stderr, "atdrive plot: unknown or incomplete argument '%s'\n", a);
            plot_usage(stderr);
            return ATD_EXIT_USAGE;
        }
    }
    if (file == NULL || xcol == NULL || ylist == NULL) {
        fprintf(stderr, "atdrive plot: needs a CSV file, --x COL and --y COL[,COL...]\n");
        plot_usage(stderr);
        return ATD_EXIT_USAGE;
    }
    size_t ylen = strlen(ylist);
    char *ycopy = malloc(ylen + 1);
    char outbuf[4200];
    if (ycopy == NULL) {
        fprintf(stderr, "atdrive: out of memory\n");
        return ATD_EXIT_FAIL;
    }
    memcpy(ycopy, ylist, ylen + 1);
    char *ycols[PLOT_MAX_Y + 1];
    size_t ny = split_list(ycopy, ycols, PLOT_MAX_Y);
    if (ny == 0 || ny > PLOT_MAX_Y) {
        fprintf(stderr, "atdrive plot: --y needs 1 to %d comma-separated column names\n",
                PLOT_MAX_Y);
        free(ycopy);
        return ATD_EXIT_USAGE;
    }
    if (out == NULL) {
        const char *dot = strrchr(file, '.'), *slash = strrchr(file, '/');
        size_t stem = dot != NULL && (slash == NULL || dot > slash) ? (size_t)(dot - file)
                                                                    : strlen(file);
        snprintf(outbuf, sizeof outbuf, "%.*s.png", (int)(stem < 4000 ? stem : 4000), file);
        out = outbuf;
    }
    csv_data d;
    memset(&d, 0, sizeof d);
    int rc = read_csv(&d, file, xcol, ycols, ny);
    if (rc == 0) {
        atd_plot_series s[PLOT_MAX_Y];
        for (size_t k = 0; k < ny; k++) {
            s[k] = (atd_plot_series){d.v[0], d.v[k + 1], d.nrows, ycols[k], (int)k,
                                     (atd_plot_style)(k / ATD_PLOT_NCOLORS % 4), 0.0};
        }
        char xl[LABEL_LEN], yl[LABEL_LEN];
        axis_label(xl, sizeof xl, xcol);
        if (ny == 1) {
            axis_label(yl, sizeof yl, ycols[0]);
        } else {
            const atd_var *v0 = known_var(ycols[0]);
            int same = v0 != NULL;
            for (size_t k = 1; k < ny && same; k++) {
                const atd_var *v = known_var(ycols[k]);
                same = v != NULL && strcmp(v->unit, v0->unit) == 0;
            }
            snprintf(yl, sizeof yl, same ? "[%s]" : "%s", same ? v0->unit : "value");
        }
        atd_plot_panel p = {0};
        p.xlabel = xl;
        p.ylabel = yl;
        p.series = s;
        p.n_series = ny;
        atd_plot_figure fig = {title != NULL ? title : file, &p, 1, 0, 0};
        atd_ctx *ctx = atd_ctx_create();
        if (ctx == NULL) {
            fprintf(stderr, "atdrive: out of memory\n");
            rc = -1;
        } else if (atd_plot_write(ctx, &fig, out) != ATD_OK) {
            atd_cli_report(ctx);
            rc = -1;
        } else {
            printf("wrote %s (%zu rows, %zu series)\n", out, d.nrows, ny);
        }
        atd_ctx_destroy(ctx);
    }
    data_free(&d);
    free(ycopy);
    return rc == 0 ? ATD_EXIT_OK : ATD_EXIT_FAIL;
}
