/* atdrive run FILE [--out DIR] [--format csv|mat] [--columns LIST] [--every N]
 * [--interval S]: run a scenario, write DIR/<scenario>.csv (or .mat), print a summary (final
 * state, mode events, solver counters, energy audit). The output is written to a temporary
 * file and renamed when the run completed, or when it stopped part-way after some rows (a
 * failure or a signal): those rows are kept, marked incomplete, and the exit status says
 * which (tools/cli.h). Nothing is created, neither the file nor DIR, before the first row is
 * written: a run that fails before it leaves no trace. Rows stream to the file as they come;
 * a .mat file too (writers/matfile.h, atd_mat_stream), so memory does not grow with rows.
 *
 * Compiled twice (CMakeLists.txt): into atdrive-full whole, and with ATD_CLI_LIGHT into the
 * light atdrive without its MAT writer, since atdrive hands every run that writes a MAT file
 * to atdrive-full before the command starts (tools/atdrive.c). */
#define _POSIX_C_SOURCE 200809L

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <errno.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "atdrive/assembly.h"
#include "atdrive/io.h"
#include "atdrive/scenario.h"
#include "atdrive/status.h"
#include "cli.h"
#include "cli_set.h"
#include "cli_output.h"
#include "io/output.h"
#include "writers/csv.h"
#include "writers/matfile.h"
#include "writers/outfile.h"

#if defined(__GNUC__)
#define ATD_RUN_PRINTF(f, a) __attribute__((format(printf, f, a)))
#else
#define ATD_RUN_PRINTF(f, a)
#endif

/* Discrete-state columns whose changes make the event log. */
static const char *const mode_columns[] = {"stator_held", "flow_mode", "lockup_state",
                                           "turbine_held", "gear", "selector", "fuel_cut"};
#define N_MODE_COLUMNS (sizeof mode_columns / sizeof mode_columns[0])
/* Lines the event log prints at most; it says so when it stops there. */
#define MAX_LOGGED_EVENTS 40
/* A change that undoes the previous change of the same column within this time folds into
 * one line with it and the changes that continue the back and forth (a locked converter's
 * free stator oscillating against the torus flow passes the flow through zero twice a
 * period, for as long as the cruise lasts). */
#define ALTERNATION_WINDOW_S 2.0

/* One column's alternation: changes back and forth between the values a and b. */
typedef struct burst {
    double a, b, t0, t1;
    long n;
} burst;

/* A change that undoes the one before it is printed; the next that continues the back and
 * forth starts a burst, which one line sums up. */
#define UNDOS_PRINTED 1

/* The pseudo-column of the row kinds (io/output.h). */
static const atd_var event_kind_var = {ATD_COLUMN_EVENT_KIND, "-",
                                       "row kind: 0 sample, 1 before an event, 2 after it"};

typedef struct run_state {
    atd_ctx *ctx;
    const char *outdir, *path, *name;
    int mat;
    atd_csv *csv;
    atd_mat_stream *matf;
    int opened;          /* the output file exists (as its temporary) */
    size_t created_from; /* length of the first directory of outdir this run created; 0 none */
    const atd_var *vars;
    size_t ny;
    /* The columns written: sel.index[i] into the model's outputs, or the row kind. */
    atd_columns sel;
    atd_var cols[ATD_COLUMNS_MAX];
    size_t ncols;
    double values[ATD_COLUMNS_MAX];
    /* --every N: only every N-th sample row is written (event rows always); the last row,
     * when skipped, is held and written at the end. */
    long every, samples;
    double held[ATD_COLUMNS_MAX];
    int has_held;
    int mode_index[N_MODE_COLUMNS];
    double pre[N_MODE_COLUMNS];
    double last_from[N_MODE_COLUMNS], last_to[N_MODE_COLUMNS], last_t[N_MODE_COLUMNS];
    int has_last[N_MODE_COLUMNS];
    int undos[N_MODE_COLUMNS]; /* consecutive changes that undid the one before */
    burst bursts[N_MODE_COLUMNS];
    long logged, changes, rows;
    double t_last_row;
    int quiet, log_full;
} run_state;

/* Prints one event-log line unless the log is full; the first line past the limit says that
 * the log stops there. */
static void log_line(run_state *s, const char *fmt, ...) ATD_RUN_PRINTF(2, 3);

static void log_line(run_state *s, const char *fmt, ...)
{
    if (s->quiet || s->log_full) {
        return;
    }
    if (s->logged == MAX_LOGGED_EVENTS) {
        printf("  ... the event log stops here after %d lines; every event is in the output "
               "file\n", MAX_LOGGED_EVENTS);
        s->log_full = 1;
        return;
    }
    va_list ap;
    va_start(ap, fmt);
    vfprintf(stdout, fmt, ap);
    va_end(ap);
    s->logged++;
}

/* The summary line of column k's alternation, if it has one. */
static void flush_burst(run_state *s, size_t k)
{
    burst *b = &s->bursts[k];
    if (b->n > 0) {
        log_line(s, "  events t = %10.6f .. %.6f s  %-13s %g <-> %g: %ld more change%s back "
                    "and forth\n",
                 b->t0, b->t1, mode_columns[k], b->a, b->b, b->n, b->n == 1 ? "" : "s");
    }
    b->n = 0;
}

/* Before a line of column k: the bursts of the other columns end here, so that the log stays
 * in time order. */
static void flush_other_bursts(run_state *s, size_t k)
{
    for (size_t j = 0; j < N_MODE_COLUMNS; j++) {
        if (j != k) {
            flush_burst(s, j);
        }
    }
}

static void log_change(run_state *s, size_t k, double t, double from, double to)
{
    int undoes = s->has_last[k] && from == s->last_to[k] && to == s->last_from[k] &&
                 t - s->last_t[k] <= ALTERNATION_WINDOW_S;
    s->undos[k] = undoes ? s->undos[k] + 1 : 0;
    burst *b = &s->bursts[k];
    if (s->undos[k] > UNDOS_PRINTED) {
        if (b->n == 0) {
            flush_other_bursts(s, k);
            b->a = from;
            b->b = to;
            b->t0 = t;
        }
        b->n++;
        b->t1 = t;
    } else {
        flush_other_bursts(s, k);
        flush_burst(s, k);
        log_line(s, "  event t = %10.6f s  %-13s %g -> %g\n", t, mode_columns[k], from, to);
    }
    s->has_last[k] = 1;
    s->last_from[k] = from;
    s->last_to[k] = to;
    s->last_t[k] = t;
}

/* Creates the directories of s->outdir that are missing, remembering the first one made so
 * that a run that ends without output removes them again. */
static int make_outdir(run_state *s)
{
    char path[4096];
    size_t n = strlen(s->outdir);
    if (n == 0 || n >= sizeof path) {
        return atd_ctx_error(s->ctx, ATD_ERR_IO, "output directory '%.200s': invalid path",
                             s->outdir);
    }
    memcpy(path, s->outdir, n + 1);
    for (size_t i = 1; i <= n; i++) {
        if (path[i] != '/' && path[i] != '\0') {
            continue;
        }
        char c = path[i];
        path[i] = '\0';
        if (mkdir(path, 0777) == 0) {
            if (s->created_from == 0) {
                s->created_from = i;
            }
        } else if (errno != EEXIST) {
            return atd_ctx_error(s->ctx, ATD_ERR_IO, "cannot create output directory '%s': %s",
                                 path, strerror(errno));
        }
        path[i] = c;
    }
    struct stat st;
    if (stat(s->outdir, &st) != 0 || !S_ISDIR(st.st_mode)) {
        return atd_ctx_error(s->ctx, ATD_ERR_IO, "output path '%s' is not a directory",
                             s->outdir);
    }
    return ATD_OK;
}

/* Removes the directories make_outdir created (those still empty), deepest first. */
static void remove_created_dirs(run_state *s)
{
    if (s->created_from == 0) {
        return;
    }
    char path[4096];
    size_t n = strlen(s->outdir);
    memcpy(path, s->outdir, n + 1);
    while (n >= s->created_from) {
        path[n] = '\0';
        (void)rmdir(path);
        while (n > 0 && path[n - 1] == '/') {
            n--;
        }
        while (n > 0 && path[n - 1] != '/') {
            n--;
        }
        while (n > 0 && path[n - 1] == '/') {
            n--;
        }
        if (n == 0) {
            break;
        }
    }
    s->created_from = 0;
}

/* Before the run: what would keep the output from being created later, reported now (the
 * output directory, or the nearest of its parents that exists, must be a writable directory,
 * and the file's path must take a result), so that a long run does not end in an error. */
static int check_output_place(atd_ctx *ctx, const char *outdir, const char *path)
{
    char dir[4096];
    size_t n = strlen(outdir);
    if (n == 0 || n >= sizeof dir) {
        return atd_ctx_error(ctx, ATD_ERR_IO, "output directory '%.200s%s': invalid path (%zu "
                             "bytes; allowed 1 to %zu)", outdir, n > 200 ? "..." : "", n,
                             sizeof dir - 1);
    }
    memcpy(dir, outdir, n + 1);
    struct stat st;
    while (stat(dir, &st) != 0) {
        if (errno != ENOENT && errno != ENOTDIR) {
            return atd_ctx_error(ctx, ATD_ERR_IO, "output directory '%s': %s", dir,
                                 strerror(errno));
        }
        char *slash = strrchr(dir, '/');
        while (slash != NULL && slash > dir && slash[-1] == '/') {
            slash--;
        }
        if (slash == NULL) {
            snprintf(dir, sizeof dir, ".");
        } else if (slash == dir) {
            snprintf(dir, sizeof dir, "/");
        } else {
            *slash = '\0';
        }
    }
    if (!S_ISDIR(st.st_mode)) {
        return atd_ctx_error(ctx, ATD_ERR_IO, "cannot create output directory '%s': '%s' is "
                             "not a directory", outdir, dir);
    }
    if (access(dir, W_OK | X_OK) != 0) {
        return atd_ctx_error(ctx, ATD_ERR_IO, "cannot write into output directory '%s': %s",
                             dir, strerror(errno));
    }
    return atd_out_check_target(ctx, path);
}

/* The output file: opened with the first row. A .mat file always holds event_kind (the
 * last field when the selection does not place it). */
static int open_output(run_state *s)
{
    int rc = make_outdir(s);
    if (rc == ATD_OK && s->mat) {
        const char *names[ATD_COLUMNS_MAX + 1];
        for (size_t i = 0; i < s->ncols; i++) {
            names[i] = s->cols[i].name;
        }
        size_t n = s->ncols;
        if (!atd_columns_has_event_kind(&s->sel)) {
            names[n++] = ATD_COLUMN_EVENT_KIND;
        }
#ifdef ATD_CLI_LIGHT
        (void)n;
        (void)names;
        rc = atd_ctx_error(s->ctx, ATD_ERR_INVALID, "internal error: MAT files are written by "
                           "atdrive-full, to which atdrive hands such a run before it starts");
#else
        s->matf = atd_mat_stream_open(s->ctx, s->path, s->name, n, names);
        rc = s->matf != NULL ? ATD_OK : atd_ctx_status(s->ctx);
#endif
    } else if (rc == ATD_OK) {
        s->csv = atd_csv_open(s->ctx, s->path, s->cols, s->ncols);
        rc = s->csv != NULL ? ATD_OK : atd_ctx_status(s->ctx);
    }
    s->opened = rc == ATD_OK;
    return rc;
}

/* Writes one row of selected values (and, for a .mat file without event_kind among them,
 * the row kind after them). */
static int write_row(run_state *s, const double *v, double kind)
{
    if (!s->opened) {
        int rc = open_output(s);
        if (rc != ATD_OK) {
            return rc;
        }
    }
    s->rows++;
    s->has_held = 0;
    if (s->mat) {
        double row[ATD_COLUMNS_MAX + 1];
        memcpy(row, v, s->ncols * sizeof *v);
        row[s->ncols] = kind;
#ifdef ATD_CLI_LIGHT
        return ATD_ERR_INVALID;
#else
        return atd_mat_stream_row(s->matf, row);
#endif
    }
    return atd_csv_row(s->csv, v);
}

static int on_row(void *user, double t, const double *y, size_t ny, atd_row_kind kind)
{
    run_state *s = user;
    (void)ny;
    if (kind == ATD_ROW_PRE_EVENT) {
        for (size_t k = 0; k < N_MODE_COLUMNS; k++) {
            s->pre[k] = s->mode_index[k] >= 0 ? y[s->mode_index[k]] : 0.0;
        }
    } else if (kind == ATD_ROW_POST_EVENT) {
        for (size_t k = 0; k < N_MODE_COLUMNS; k++) {
            if (s->mode_index[k] < 0 || y[s->mode_index[k]] == s->pre[k]) {
                continue;
            }
            s->changes++;
            log_change(s, k, t, s->pre[k], y[s->mode_index[k]]);
        }
    }
    s->t_last_row = t;
    for (size_t i = 0; i < s->ncols; i++) {
        int c = s->sel.index[i];
        s->values[i] = c >= 0 ? y[c] : (double)kind;
    }
    if (kind == ATD_ROW_SAMPLE && s->samples++ % s->every != 0) {
        memcpy(s->held, s->values, s->ncols * sizeof *s->values);
        s->has_held = 1;
        return 0;
    }
    return write_row(s, s->values, (double)kind);
}

/* Writes or drops the output after a run that ended with rc and returns the exit status.
 * A complete run commits its file. A run that stopped part-way after it had written rows
 * keeps them under the final name, marked incomplete (the CSV's last line is a comment that
 * says when and why; a .mat file gets a second struct); one that stopped before any row
 * leaves nothing, not even the output directory. */
static int finish_output(run_state *st, atd_ctx *ctx, const atd_scenario *sc, int rc)
{
    int interrupted = rc == ATD_ERR_INTERRUPTED;
    if (rc != ATD_OK) {
        atd_cli_report(ctx);
    }
    /* A failed write (or allocation, or a .mat file grown to its format's limit) leaves the
     * output itself broken: it is removed. */
    int keep = rc == ATD_OK || (st->rows > 0 && rc != ATD_ERR_IO && rc != ATD_ERR_NOMEM &&
                                !(st->mat && rc == ATD_ERR_RANGE));
    int wrc = ATD_OK;
    /* The last row, when --every skipped it, ends the file. */
    if (keep && st->has_held) {
        wrc = write_row(st, st->held, (double)ATD_ROW_SAMPLE);
    }
    if (keep && wrc == ATD_OK && !st->opened) {
        wrc = open_output(st);
    }
    if (!keep || wrc != ATD_OK) {
        atd_csv_abort(st->csv);
#ifndef ATD_CLI_LIGHT
        atd_mat_stream_abort(st->matf);
#endif
    } else if (st->mat) {
#ifdef ATD_CLI_LIGHT
        wrc = ATD_ERR_INVALID;
#else
        wrc = rc == ATD_OK ? atd_mat_stream_commit(st->matf)
                           : atd_mat_stream_commit_incomplete(st->matf, st->t_last_row);
#endif
    } else {
        if (rc != ATD_OK) {
            char note[1400];
            if (interrupted) {
                snprintf(note, sizeof note,
                         "incomplete: the run was stopped by %s at t = %.9g s; the rows end "
                         "there", atd_cli_signal_name(), st->t_last_row);
            } else {
                snprintf(note, sizeof note, "incomplete: the run stopped at t = %.9g s (%s): %s",
                         st->t_last_row, atd_status_name(rc), atd_ctx_message(ctx));
            }
            wrc = atd_csv_comment(st->csv, note);
        }
        if (wrc == ATD_OK) {
            wrc = atd_csv_commit(st->csv);
        } else {
            atd_csv_abort(st->csv);
        }
    }
    st->csv = NULL;
    st->matf = NULL;
    if (!keep || wrc != ATD_OK) {
        if (wrc != ATD_OK) {
            atd_cli_report(ctx);
        }
        remove_created_dirs(st);
        atd_cli_line(stderr, "atdrive: no output written (%s not created)", st->path);
        if (rc == ATD_OK || wrc != ATD_OK) {
            return ATD_EXIT_FAIL;
        }
        return interrupted ? atd_cli_signal_status() : ATD_EXIT_FAIL;
    }
    if (rc == ATD_OK) {
        return ATD_EXIT_OK;
    }
    char how[ATD_MAT_NAME_MAX + 96];
    char ident[ATD_MAT_NAME_MAX + 1];
    if (st->mat && atd_mat_identifier(sc->name, ident, sizeof ident) == ATD_OK) {
        snprintf(how, sizeof how, "the file holds the struct %.52s_incomplete with stopped_at_s",
                 ident);
    } else {
        snprintf(how, sizeof how, "its last line is a comment starting \"# incomplete\"");
    }
    atd_cli_line(stderr, "atdrive: the %ld rows up to t = %.9g s are in %s, marked incomplete (%s)",
                 st->rows, st->t_last_row, st->path, how);
    return interrupted ? atd_cli_signal_status() : ATD_EXIT_INCOMPLETE;
}

static void run_usage(FILE *f)
{
    fprintf(f, "usage: atdrive run FILE [--out DIR] [--format csv|mat] [--columns LIST]\n"
               "                         [--every N] [--interval S] [--fixed-step H]\n"
               "                         [--fixed-events located|grid] [--set KEY=VALUE]...\n"
               "                         [--quiet]\n\n"
               "Runs the scenario FILE and writes DIR/<scenario name>.csv (default DIR: .):\n"
               "one row per output interval plus one before and one after every event. Prints\n"
               "the mode events, the final state, solver counters and the energy audit.\n"
               "Nothing is created (neither the file nor DIR) before the first row: a run that\n"
               "fails before it leaves nothing behind.\n"
               "--format mat writes DIR/<scenario name>.mat instead (MATLAB v5): one struct\n"
               "named after the scenario, one column vector per output, plus event_kind\n"
               "(0 sample, 1 before an event, 2 after it). It is written as the run goes:\n"
               "memory does not grow with the rows (a spill file beside it holds them until\n"
               "the end).\n"
               "--columns LIST writes only these outputs, comma-separated, in this order\n"
               "(overrides the scenario's columns key): time_s always comes first; 'all' is\n"
               "every output; 'event_kind' adds the row kind to a CSV file (a .mat file always\n"
               "has it, last unless placed). An unknown name is an error, nothing written.\n"
               "--every N writes every N-th sample row only (the first, then N later...), and\n"
               "always the rows before and after every event and the last row. The run is\n"
               "the same: the rows written are those of the full output, bit for bit.\n"
               "--interval S sets output_interval_s (same rules). This may change the results\n"
               "slightly (within the solver's tolerance): CVODE sizes its first step after\n"
               "every restart towards the next output time. To thin the output without that,\n"
               "use --every.\n"
               "--fixed-step H integrates with the fixed-step real-time mode (fourth-order\n"
               "Runge-Kutta, step H seconds) instead of CVODE.\n"
               "--fixed-events located (default) locates state events inside the steps; grid\n"
               "handles them at the end of the step that detects them (up to one step late,\n"
               "a bounded cost per step). Only with --fixed-step.\n"
               ATD_CLI_SET_HELP);
}

static void print_summary(const atd_scenario *sc, const atd_run_result *r, const atd_var *vars,
                          long changes)
{
    atd_cli_line(stdout, "scenario %s: %g s simulated in %.3f ms", sc->name, sc->duration_s,
                 r->wall_s * 1e3);
    printf("  mode changes: %ld; solver: %ld steps, %ld rhs, %ld jacobians, %ld state events, "
           "%ld time events\n",
           changes, r->stats.steps, r->stats.rhs_evals, r->stats.jac_evals,
           r->stats.state_events, r->stats.time_events);
    static const char *const shown[] = {
        "pump_speed_rad_s", "turbine_speed_rad_s", "engine_speed_rpm", "speed_ratio",
        "torque_ratio", "flow_m3_s", "vehicle_speed_kmh", "gear", "fuel_used_kg",
        "lockup_state", "shaft_efficiency"};
    printf("  final:");
    for (size_t i = 0; i < sizeof shown / sizeof shown[0]; i++) {
        int c = atd_var_find(vars, r->ny, shown[i]);
        if (c >= 0 && c < 64) {
            printf(" %s=%.6g", shown[i], r->final_row[c]);
        }
    }
    printf("\n  energy audit: input %.6g J", r->audit.input_J);
    for (size_t i = 0; i < r->audit.n_terms; i++) {
        printf(", %s %.6g", r->audit.terms[i].name, r->audit.terms[i].value_J);
    }
    double rel = r->audit.input_J != 0.0 ? fabs(r->audit.residual_J / r->audit.input_J) : 0.0;
    printf("\n  energy residual %.3g J (%.2e of the input)\n", r->audit.residual_J, rel);
}

/* The columns of the run: --columns, else the scenario's `columns` key, else every output. */
static int select_columns(run_state *st, const atd_scenario *sc, const char *columns)
{
    const char *text = columns != NULL ? columns : sc->columns;
    int given = columns != NULL || sc->columns[0] != '\0';
    char why[700];
    int rc = given ? atd_columns_parse(st->vars, st->ny, text, &st->sel, why, sizeof why)
                   : atd_columns_all(st->ny, &st->sel);
    if (rc != ATD_OK) {
        if (!given) {
            snprintf(why, sizeof why, "the model has more than %d outputs", ATD_COLUMNS_MAX);
        }
        /* A list from the file was checked when it was read: this one is --columns. */
        atd_cli_line(stderr, "atdrive run: --columns %.300s: %s", text, why);
        return rc;
    }
    st->ncols = st->sel.n;
    for (size_t i = 0; i < st->ncols; i++) {
        int c = st->sel.index[i];
        st->cols[i] = c >= 0 ? st->vars[c] : event_kind_var;
    }
    return ATD_OK;
}

static int run_command(int argc, char **argv, int parse_only)
{
    const char *file = NULL, *outdir = ".", *columns = NULL;
    int quiet = 0, mat = 0;
    double fixed_step_s = 0.0, interval_s = 0.0;
    long every = 1;
    const char *fixed_events = NULL;
    atd_cli_sets sets = {.n = 0};
    for (int i = 1; i < argc; i++) {
        int took = atd_cli_sets_take(&sets, "atdrive run", argc, argv, &i);
        if (took != 0) {
            if (took < 0) {
                return ATD_EXIT_USAGE;
            }
            continue;
        }
        if (strcmp(argv[i], "--help") == 0) {
            run_usage(stdout);
            return ATD_EXIT_OK;
        } else if (strcmp(argv[i], "--out") == 0 && i + 1 < argc) {
            outdir = argv[++i];
        } else if (strcmp(argv[i], "--format") == 0 && i + 1 < argc) {
            const char *fmt = argv[++i];
            if (strcmp(fmt, "csv") != 0 && strcmp(fmt, "mat") != 0) {
                atd_cli_line(stderr, "atdrive run: --format %s: allowed csv or mat", fmt);
                return ATD_EXIT_USAGE;
            }
            mat = strcmp(fmt, "mat") == 0;
        } else if (strcmp(argv[i], "--columns") == 0 && i + 1 < argc) {
            columns = argv[++i];
        } else if (strcmp(argv[i], "--every") == 0) {
            if (atd_cli_every("run", i + 1 < argc ? argv[++i] : NULL, &every) != 0) {
                return ATD_EXIT_USAGE;
            }
        } else if (strcmp(argv[i], "--interval") == 0) {
            if (atd_cli_interval("run", i + 1 < argc ? argv[++i] : NULL, &interval_s) != 0) {
                return ATD_EXIT_USAGE;
            }
        } else if (strcmp(argv[i], "--fixed-step") == 0) {
            if (atd_cli_number("--fixed-step", i + 1 < argc ? argv[++i] : NULL, 1e-9, 10.0,
                               &fixed_step_s) != 0) {
                return ATD_EXIT_USAGE;
            }
        } else if (strcmp(argv[i], "--fixed-events") == 0) {
            fixed_events = i + 1 < argc ? argv[++i] : "";
            if (strcmp(fixed_events, "located") != 0 && strcmp(fixed_events, "grid") != 0) {
                atd_cli_line(stderr, "atdrive run: --fixed-events '%s': allowed located or grid",
                        fixed_events);
                return ATD_EXIT_USAGE;
            }
        } else if (strcmp(argv[i], "--quiet") == 0) {
            quiet = 1;
        } else if (argv[i][0] != '-' && file == NULL) {
            file = argv[i];
        } else {
            atd_cli_line(stderr, "atdrive run: unexpected argument '%s'", argv[i]);
            run_usage(stderr);
            return ATD_EXIT_USAGE;
        }
    }
    if (file == NULL) {
        fprintf(stderr, "atdrive run: missing scenario FILE\n");
        run_usage(stderr);
        return ATD_EXIT_USAGE;
    }
    if (fixed_events != NULL && fixed_step_s == 0.0) {
        fprintf(stderr, "atdrive run: --fixed-events needs --fixed-step H\n");
        return ATD_EXIT_USAGE;
    }
    if (parse_only) {
        return ATD_CLI_ARGS_OK;
    }
    atd_ctx *ctx = atd_ctx_create();
    if (ctx == NULL) {
        return ATD_EXIT_FAIL;
    }
    atd_scenario *sc = atd_scenario_load(ctx, file);
    if (sc == NULL) {
        atd_cli_report(ctx);
        atd_ctx_destroy(ctx);
        return ATD_EXIT_FAIL;
    }
    if (atd_cli_sets_apply(ctx, "atdrive run", &sets, NULL, sc) != ATD_OK) {
        atd_scenario_destroy(sc);
        atd_ctx_destroy(ctx);
        return ATD_EXIT_FAIL;
    }
    run_state *st = calloc(1, sizeof *st);
    if (st == NULL) {
        atd_scenario_destroy(sc);
        atd_ctx_destroy(ctx);
        return ATD_EXIT_FAIL;
    }
    char path[4200];
    snprintf(path, sizeof path, "%s/%s.%s", outdir, sc->name, mat ? "mat" : "csv");
    st->ctx = ctx;
    st->outdir = outdir;
    st->path = path;
    st->name = sc->name;
    st->mat = mat;
    st->every = every;
    st->vars = atd_scenario_outputs_of(sc, &st->ny);
    st->quiet = quiet;
    for (size_t k = 0; k < N_MODE_COLUMNS; k++) {
        st->mode_index[k] = atd_var_find(st->vars, st->ny, mode_columns[k]);
    }
    int status = ATD_EXIT_OK;
    char why[400];
    if (select_columns(st, sc, columns) != ATD_OK) {
        status = ATD_EXIT_FAIL;
    } else if (interval_s > 0.0 &&
               atd_output_interval_check(interval_s, sc->t_start_s, sc->duration_s, why,
                                         sizeof why) != ATD_OK) {
        atd_cli_line(stderr, "atdrive run: --interval: %s (%s)", why, file);
        status = ATD_EXIT_FAIL;
    } else if (check_output_place(ctx, outdir, path) != ATD_OK) {
        atd_cli_report(ctx);
        atd_cli_line(stderr, "atdrive: no output written (%s not created)", path);
        status = ATD_EXIT_FAIL;
    }
    if (status != ATD_EXIT_OK) {
        free(st);
        atd_scenario_destroy(sc);
        atd_ctx_destroy(ctx);
        return status;
    }
    if (interval_s > 0.0) {
        sc->output_interval_s = interval_s;
    }
    /* The handler comes before the output file, so that an interrupt can only end the run
     * through its cleanup. */
    atd_cli_install_signal_handlers();
    sc->solver.cancel = &atd_cli_interrupted;
    if (fixed_step_s > 0.0) {
        sc->solver.method = ATD_SOLVER_FIXED_STEP;
        sc->solver.fixed.step_s = fixed_step_s;
    }
    sc->solver.fixed.events = fixed_events != NULL && strcmp(fixed_events, "grid") == 0
                                  ? ATD_FIXED_EVENTS_GRID
                                  : ATD_FIXED_EVENTS_LOCATED;
    atd_run_result res;
    int rc = atd_run_scenario(ctx, sc, on_row, st, &res);
    for (size_t k = 0; k < N_MODE_COLUMNS; k++) {
        flush_burst(st, k);
    }
    status = finish_output(st, ctx, sc, rc);
    if (status == ATD_EXIT_OK) {
        print_summary(sc, &res, st->vars, st->changes);
        atd_cli_line(stdout, "  wrote %s (%ld rows of %zu columns)", path, st->rows,
                     st->ncols + (mat && !atd_columns_has_event_kind(&st->sel)));
    }
    free(st);
    atd_scenario_destroy(sc);
    atd_ctx_destroy(ctx);
    return status;
}

int atd_cmd_run(int argc, char **argv)
{
    return run_command(argc, argv, 0);
}

int atd_cmd_run_parse_only(int argc, char **argv)
{
    return run_command(argc, argv, 1);
}
