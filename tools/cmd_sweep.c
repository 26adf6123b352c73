/* atdrive sweep SPEC: the runs of a sweep file over the cores (atd_run_batch_hooked, OpenMP)
 * or over MPI ranks (sweep_mpi.c), one row per run in one table.
 *
 * The table, DIR/<name>.csv, is written in run order as the runs finish: a row waits until
 * the rows before it are written, and every row is flushed, so that a sweep killed at any
 * moment leaves a table of its first runs, and perhaps a last line cut short. --resume reads
 * it back, checks that its header and the factors of every row are this sweep's, drops a cut
 * line and continues with the first run it lacks: no run is lost, none is written twice.
 * Each run is deterministic and its row depends on nothing but its index, so the table is the
 * same byte for byte whatever the number of threads or ranks and however often it was
 * resumed. A run that fails writes its status and message in its row, and the sweep goes
 * on. docs/sweeps.md. */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "atdrive/assembly.h"
#include "atdrive/batch.h"
#include "atdrive/io.h"
#include "atdrive/scenario.h"
#include "atdrive/status.h"
#include "cli.h"
#include "cli_output.h"
#include "cli_set.h"
#include "io/infile.h"
#include "sweep.h"
#include "writers/fmtdouble.h"
#include "writers/matfile.h"
#include "writers/outfile.h"

/* Rows of a run between two calls of the serve hook (about 5 ms of a launch). */
#define SERVE_EVERY_ROWS 64
/* Runs handed to one batch call: their accumulators are allocated per chunk. */
#define CHUNK_RUNS 4096
/* The largest table --resume reads back. */
#define TABLE_MAX_BYTES ((size_t)4 << 30)

/* What a run gathers from its rows. */
typedef struct run_acc {
    double *v;        /* n_metrics values */
    double *sum;      /* METRIC_MEAN: the integral so far */
    double *prev;     /* the previous row's value of each metric's column */
    double t0, tprev;
    long rows;
    double fuel_density_kg_L;
    char msg[ATD_BATCH_MSG_LEN];
    /* The full series of a chosen run: rows * ny values. */
    double *series;
    size_t series_rows, series_cap;
    int keep_series;
} run_acc;

struct sweep_job {
    atd_ctx *ctx;
    sweep_spec spec;
    sweep_plan plan;
    atd_scenario *base;
    const atd_var *vars;
    size_t ny;
    const char *outdir;
    char table_path[SWEEP_PATH_LEN + 256];
    FILE *table;
    int write_failed;
    size_t first, next_write;
    char **pending; /* [k - first]: rows finished and not yet written */
    /* The chunk being run. */
    size_t chunk_start;
    run_acc *acc;
    /* Where a finished row goes: the table (put), or a caller's buffer (capture). */
    char *capture;
    size_t capture_len;
    int capturing;
    /* Called from the rows of a captured run (rank 0 under MPI). */
    void (*serve)(void *user);
    void *serve_user;
    long serve_rows;
    /* Progress. */
    int progress, quiet, threads;
    size_t done, failed;
    double t_begin, t_shown;
};

/* ---- small helpers --------------------------------------------------------------------- */

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static size_t cat(char *buf, size_t len, size_t at, const char *s)
{
    if (at + 1 >= len) {
        return at;
    }
    int w = snprintf(buf + at, len - at, "%s", s);
    size_t n = w > 0 ? (size_t)w : 0;
    return at + n < len ? at + n : len - 1;
}

static int is_series(const sweep_spec *spec, size_t k)
{
    for (size_t i = 0; i < spec->n_series; i++) {
        if (spec->series[i] == k) {
            return 1;
        }
    }
    return 0;
}

/* ---- the runs ---------------------------------------------------------------------------- */

static void acc_reset(run_acc *a, size_t nm)
{
    for (size_t m = 0; m < nm; m++) {
        a->v[m] = NAN;
        a->sum[m] = 0.0;
        a->prev[m] = NAN;
    }
    a->rows = 0;
    a->msg[0] = '\0';
    a->fuel_density_kg_L = NAN;
    a->series_rows = 0;
}

/* The metrics of one row. */
static void acc_row(const sweep_spec *spec, run_acc *a, double t, const double *y)
{
    for (size_t m = 0; m < spec->n_metrics; m++) {
        const sweep_metric *mt = &spec->metrics[m];
        double x = y[mt->col];
        switch (mt->kind) {
        case METRIC_FINAL:
        case METRIC_L_100KM:
            a->v[m] = x;
            break;
        case METRIC_MAX:
            a->v[m] = a->rows == 0 || x > a->v[m] ? x : a->v[m];
            break;
        case METRIC_MIN:
            a->v[m] = a->rows == 0 || x < a->v[m] ? x : a->v[m];
            break;
        case METRIC_MEAN:
            if (a->rows > 0) {
                a->sum[m] += 0.5 * (x + a->prev[m]) * (t - a->tprev);
            }
            break;
        case METRIC_TIME_TO:
            if (isnan(a->v[m])) {
                double p = a->prev[m], c = mt->value;
                int hit = mt->falling ? x <= c : x >= c;
                if (hit && a->rows == 0) {
                    a->v[m] = t;
                } else if (hit) {
                    /* Between the rows, linearly; at an event's pair of rows, the instant. */
                    int was = mt->falling ? p <= c : p >= c;
                    a->v[m] = was || x == p ? t : a->tprev + (c - p) / (x - p) * (t - a->tprev);
                }
            }
            break;
        default:
            break;
        }
        a->prev[m] = x;
    }
    if (a->rows == 0) {
        a->t0 = t;
    }
    a->tprev = t;
    a->rows++;
}

static void acc_finish(const sweep_spec *spec, run_acc *a, const double *last, size_t ny)
{
    for (size_t m = 0; m < spec->n_metrics; m++) {
        const sweep_metric *mt = &spec->metrics[m];
        if (mt->kind == METRIC_MEAN) {
            double span = a->tprev - a->t0;
            a->v[m] = a->rows == 0 ? NAN : span > 0.0 ? a->sum[m] / span : a->prev[m];
        } else if (mt->kind == METRIC_L_100KM) {
            double fuel = a->v[m];
            double dist = mt->col2 >= 0 && (size_t)mt->col2 < ny ? last[mt->col2] : NAN;
            a->v[m] = dist > 0.0 ? fuel / a->fuel_density_kg_L / (dist / 1.0e5) : NAN;
        }
    }
}

static int on_row(void *user, size_t i, double t, const double *y, size_t ny, atd_row_kind kind)
{
    (void)kind;
    sweep_job *job = user;
    run_acc *a = &job->acc[i];
    acc_row(&job->spec, a, t, y);
    /* One run on this thread (sweep_job_run): the others may be served between its rows. */
    if (job->capturing && job->serve != NULL && ++job->serve_rows % SERVE_EVERY_ROWS == 0) {
        job->serve(job->serve_user);
    }
    if (a->keep_series) {
        if (a->series_rows == a->series_cap) {
            size_t cap = a->series_cap > 0 ? 2 * a->series_cap : 1024;
            double *p = realloc(a->series, cap * ny * sizeof *p);
            if (p == NULL) {
                snprintf(a->msg, sizeof a->msg, "out of memory for the series of the run");
                return ATD_ERR_NOMEM;
            }
            a->series = p;
            a->series_cap = cap;
        }
        memcpy(a->series + a->series_rows * ny, y, ny * sizeof *y);
        a->series_rows++;
    }
    return 0;
}

/* Variant i of the chunk: the base with the factors of run chunk_start + i. */
static int make_variant(void *user, size_t i, atd_scenario *s)
{
    sweep_job *job = user;
    size_t k = job->chunk_start + i;
    run_acc *a = &job->acc[i];
    if (atd_cli_interrupted) {
        return ATD_ERR_INTERRUPTED;
    }
    atd_ctx *local = atd_ctx_create();
    if (local == NULL) {
        snprintf(a->msg, sizeof a->msg, "out of memory");
        return ATD_ERR_NOMEM;
    }
    int rc = ATD_OK;
    for (size_t f = 0; f < job->spec.n_factors && rc == ATD_OK; f++) {
        rc = atd_scenario_set_param_text(local, s, job->spec.factors[f].key,
                                         job->plan.values[k * job->plan.n_factors + f]);
    }
    if (rc == ATD_OK && s->kind == ATD_SCENARIO_DRIVELINE) {
        rc = atd_scenario_get_param(local, s, "engine.fuel_density_kg_L", &a->fuel_density_kg_L);
    }
    if (rc != ATD_OK) {
        snprintf(a->msg, sizeof a->msg, "%s", atd_ctx_message(local));
    }
    atd_ctx_destroy(local);
    return rc;
}

/* The CSV cell of a message: quoted, its quotes doubled, line breaks made spaces. */
static size_t put_message(char *row, size_t len, size_t at, const char *msg)
{
    at = cat(row, len, at, "\"");
    for (const char *c = msg; *c != '\0' && at + 4 < len; c++) {
        if (*c == '"') {
            row[at++] = '"';
            row[at++] = '"';
        } else {
            if (*c == '\n' || *c == '\r') {
                row[at++] = ' ';
            } else {
                row[at++] = *c;
            }
        }
    }
    row[at] = '\0';
    return cat(row, len, at, "\"");
}

/* Row k of the table: run, factors, metrics, status, message; with its newline. */
static void format_row(const sweep_job *job, size_t k, int status, const double *v,
                       const char *msg, char *row, size_t len)
{
    char num[ATD_FMT_DOUBLE_MAX + 1];
    snprintf(row, len, "%zu", k);
    size_t at = strlen(row);
    for (size_t f = 0; f < job->spec.n_factors; f++) {
        at = cat(row, len, at, ",");
        at = cat(row, len, at, job->plan.values[k * job->plan.n_factors + f]);
    }
    for (size_t m = 0; m < job->spec.n_metrics; m++) {
        at = cat(row, len, at, ",");
        if (status == ATD_OK && isfinite(v[m])) {
            atd_fmt_double(v[m], num);
            at = cat(row, len, at, num);
        }
    }
    at = cat(row, len, at, ",");
    at = cat(row, len, at, status == ATD_OK ? "ok" : atd_status_name(status));
    at = cat(row, len, at, ",");
    at = put_message(row, len, at, status == ATD_OK ? "" : msg);
    cat(row, len, at, "\n");
}

/* The series of run k as DIR/<name>_run<k>.csv. */
static void write_series(sweep_job *job, size_t k, const run_acc *a)
{
    char path[SWEEP_PATH_LEN + 300];
    snprintf(path, sizeof path, "%s/%s_run%zu.csv", job->outdir, job->spec.name, k);
    atd_outfile o;
    if (atd_out_open(job->ctx, &o, path) != ATD_OK) {
        atd_cli_report(job->ctx);
        atd_ctx_clear(job->ctx);
        return;
    }
    FILE *f = o.f;
    int ok = 1;
    for (size_t c = 0; ok && c < job->ny; c++) {
        ok = fprintf(f, "%s%s", c ? "," : "", job->vars[c].name) > 0;
    }
    ok = ok && fputc('\n', f) != EOF;
    char num[ATD_FMT_DOUBLE_MAX + 1];
    for (size_t r = 0; ok && r < a->series_rows; r++) {
        for (size_t c = 0; ok && c < job->ny; c++) {
            double x = a->series[r * job->ny + c];
            if (isfinite(x)) {
                atd_fmt_double(x, num);
            } else {
                num[0] = '\0';
            }
            ok = fprintf(f, "%s%s", c ? "," : "", num) >= 0;
        }
        ok = ok && fputc('\n', f) != EOF;
    }
    if (!ok) {
        atd_cli_line(stderr, "atdrive sweep: cannot write the series of run %zu to %s: %s", k,
                     path, strerror(errno));
        atd_out_discard(&o);
    } else if (atd_out_commit(job->ctx, &o) != ATD_OK) {
        atd_cli_report(job->ctx);
    }
    atd_ctx_clear(job->ctx);
}

static void show_progress(sweep_job *job, int last)
{
    if (!job->progress) {
        return;
    }
    double t = now_s();
    if (!last && t - job->t_shown < 0.25) {
        return;
    }
    job->t_shown = t;
    size_t total = job->plan.n_runs - job->first;
    double el = t - job->t_begin;
    double rate = el > 0.0 ? (double)job->done / el : 0.0;
    double left = rate > 0.0 ? (double)(total - job->done) / rate : 0.0;
    fprintf(stderr, "\rsweep %s: %zu/%zu runs", job->spec.name, job->done, total);
    if (job->failed > 0) {
        fprintf(stderr, " (%zu failed)", job->failed);
    }
    fprintf(stderr, ", %.1f runs/s, %.0f s left   %s", rate, left, last ? "\n" : "");
    fflush(stderr);
}

/* A run of the chunk has finished (one call at a time). */
static void on_done(void *user, size_t i, const atd_batch_result *res)
{
    sweep_job *job = user;
    size_t k = job->chunk_start + i;
    run_acc *a = &job->acc[i];
    int status = res->status;
    if (status != ATD_OK && atd_cli_interrupted) {
        return; /* stopped, not failed: the run is left to --resume */
    }
    if (status == ATD_OK) {
        acc_finish(&job->spec, a, res->run.final_row, res->run.ny < 64 ? res->run.ny : 64);
    }
    const char *msg = a->msg[0] != '\0' ? a->msg : res->message;
    char row[SWEEP_ROW_LEN];
    format_row(job, k, status, a->v, msg, row, sizeof row);
    if (status == ATD_OK && a->keep_series) {
        write_series(job, k, a);
    }
    if (job->capturing) {
        snprintf(job->capture, job->capture_len, "%s", row);
        return;
    }
    sweep_job_put(job, k, row);
}

/* The Ishigami check: each metric is f(x1, x2, x3). */
static void run_analytic(sweep_job *job, size_t start, size_t count)
{
    for (size_t i = 0; i < count; i++) {
        size_t k = start + i;
        double x[3];
        for (size_t f = 0; f < 3; f++) {
            x[f] = strtod(job->plan.values[k * job->plan.n_factors + f], NULL);
        }
        double y = sweep_ishigami(x[0], x[1], x[2]);
        for (size_t m = 0; m < job->spec.n_metrics; m++) {
            job->acc[i].v[m] = y;
        }
        atd_batch_result res;
        memset(&res, 0, sizeof res);
        on_done(job, i, &res);
    }
}

/* Runs start .. start + count - 1 (count <= CHUNK_RUNS) on `threads` threads. */
static void run_chunk(sweep_job *job, size_t start, size_t count, int threads)
{
    job->chunk_start = start;
    for (size_t i = 0; i < count; i++) {
        acc_reset(&job->acc[i], job->spec.n_metrics);
        job->acc[i].keep_series = is_series(&job->spec, start + i);
    }
    if (job->spec.model == SWEEP_ISHIGAMI) {
        run_analytic(job, start, count);
        return;
    }
    if (count == 0) {
        return;
    }
    atd_batch_result *res = malloc(count * sizeof *res);
    if (res == NULL) {
        atd_cli_line(stderr, "atdrive sweep: out of memory for %zu runs", count);
        job->write_failed = 1;
        return;
    }
    atd_batch_hooks hooks = {on_row, on_done, job};
    /* Failed runs are in their rows; the batch's own summary of them is not needed. */
    (void)atd_run_batch_hooked(job->ctx, job->base, count, make_variant, job, threads, &hooks,
                               res);
    atd_ctx_clear(job->ctx);
    free(res);
}

int sweep_job_run(sweep_job *job, size_t k, char *row, size_t len)
{
    job->capturing = 1;
    job->capture = row;
    job->capture_len = len;
    row[0] = '\0';
    run_chunk(job, k, 1, 1);
    job->capturing = 0;
    return row[0] != '\0' ? ATD_OK : ATD_ERR_INTERRUPTED;
}

void sweep_job_serve(sweep_job *job, void (*serve)(void *user), void *user)
{
    job->serve = serve;
    job->serve_user = user;
}

int sweep_job_put(sweep_job *job, size_t k, const char *row)
{
    if (k < job->next_write || k >= job->plan.n_runs || job->pending[k - job->first] != NULL) {
        return ATD_OK; /* written already: never twice */
    }
    size_t n = strlen(row);
    char *copy = malloc(n + 1);
    if (copy == NULL) {
        job->write_failed = 1;
        return ATD_ERR_NOMEM;
    }
    memcpy(copy, row, n + 1);
    job->pending[k - job->first] = copy;
    /* A run that succeeded ends its row with an empty message after "ok". */
    static const char ok_end[] = ",ok,\"\"\n";
    job->done++;
    job->failed += n < sizeof ok_end - 1 || strcmp(row + n - (sizeof ok_end - 1), ok_end) != 0;
    show_progress(job, 0);
    while (job->next_write < job->plan.n_runs && job->pending[job->next_write - job->first]) {
        char **p = &job->pending[job->next_write - job->first];
        if (!job->write_failed) {
            size_t len = strlen(*p);
            if (fwrite(*p, 1, len, job->table) != len || fflush(job->table) != 0) {
                atd_cli_line(stderr, "atdrive sweep: cannot write %s: %s", job->table_path,
                             strerror(errno));
                job->write_failed = 1;
            }
        }
        free(*p);
        *p = NULL;
        job->next_write++;
    }
    return job->write_failed ? ATD_ERR_IO : ATD_OK;
}

size_t sweep_job_first(const sweep_job *job)
{
    return job->first;
}

size_t sweep_job_count(const sweep_job *job)
{
    return job->plan.n_runs;
}

int sweep_job_stopped(void)
{
    return atd_cli_interrupted != 0;
}

/* ---- setting up ------------------------------------------------------------------------ */

static void header(const sweep_job *job, char *buf, size_t len)
{
    size_t at = cat(buf, len, 0, "run");
    for (size_t f = 0; f < job->spec.n_factors; f++) {
        at = cat(buf, len, at, ",");
        at = cat(buf, len, at, job->spec.factors[f].key);
    }
    for (size_t m = 0; m < job->spec.n_metrics; m++) {
        at = cat(buf, len, at, ",");
        at = cat(buf, len, at, job->spec.metrics[m].name);
    }
    at = cat(buf, len, at, ",status,message\n");
    (void)at;
}

/* The base scenario: the file, the sweep's set, the command line's --set; the factors' keys
 * and the metrics' columns checked against it. */
static int setup_base(sweep_job *job, const atd_cli_sets *sets)
{
    sweep_spec *sp = &job->spec;
    if (sp->model == SWEEP_ISHIGAMI) {
        return ATD_OK;
    }
    job->base = atd_scenario_load(job->ctx, sp->scenario);
    if (job->base == NULL) {
        atd_cli_line(stderr, "atdrive sweep: %s: base scenario: %s", sp->path,
                     atd_ctx_message(job->ctx));
        return ATD_ERR_INVALID;
    }
    for (size_t i = 0; i < sp->n_sets; i++) {
        char key[SWEEP_KEY_LEN + SWEEP_VALUE_LEN];
        snprintf(key, sizeof key, "%s", sp->sets[i]);
        char *eq = strchr(key, '=');
        *eq = '\0';
        if (atd_scenario_set_param_text(job->ctx, job->base, key, eq + 1) != ATD_OK) {
            atd_cli_line(stderr, "atdrive sweep: %s: set \"%s\": %s", sp->path, sp->sets[i],
                         atd_ctx_message(job->ctx));
            return ATD_ERR_INVALID;
        }
    }
    if (atd_cli_sets_apply(job->ctx, "atdrive sweep", sets, NULL, job->base) != ATD_OK) {
        return ATD_ERR_INVALID;
    }
    if (atd_scenario_validate(job->ctx, job->base) != ATD_OK) {
        atd_cli_line(stderr, "atdrive sweep: %s: with its set values: %s", sp->path,
                     atd_ctx_message(job->ctx));
        return ATD_ERR_INVALID;
    }
    /* Each factor's value in run 0 on a copy: an unknown key or a value out of range is the
     * sweep file's error, not every run's. */
    atd_scenario *tmp = malloc(sizeof *tmp);
    if (tmp == NULL) {
        return ATD_ERR_NOMEM;
    }
    int rc = ATD_OK;
    for (size_t f = 0; f < sp->n_factors && rc == ATD_OK; f++) {
        memcpy(tmp, job->base, sizeof *tmp);
        if (atd_scenario_set_param_text(job->ctx, tmp, sp->factors[f].key,
                                        job->plan.values[f]) != ATD_OK) {
            atd_cli_line(stderr, "atdrive sweep: %s:%u: factors[%zu].key = \"%s\": %s", sp->path,
                         sp->factors[f].line, f, sp->factors[f].key, atd_ctx_message(job->ctx));
            rc = ATD_ERR_INVALID;
        }
    }
    free(tmp);
    job->vars = atd_scenario_outputs_of(job->base, &job->ny);
    for (size_t m = 0; m < sp->n_metrics && rc == ATD_OK; m++) {
        sweep_metric *mt = &sp->metrics[m];
        mt->col = atd_var_find(job->vars, job->ny, mt->column);
        mt->col2 = mt->kind == METRIC_L_100KM ? atd_var_find(job->vars, job->ny, "distance_m") : -1;
        if (mt->col < 0 || (mt->kind == METRIC_L_100KM && mt->col2 < 0)) {
            atd_cli_line(stderr, "atdrive sweep: %s:%u: metrics[%zu] (%s): '%s' is not an output "
                         "column of this %s scenario (docs/file-formats.md section 6)%s", sp->path,
                         mt->line, m, mt->name, mt->column,
                         job->base->kind == ATD_SCENARIO_RIG ? "rig" : "driveline",
                         mt->kind == METRIC_L_100KM ? "; l_per_100km needs a driveline" : "");
            rc = ATD_ERR_INVALID;
        }
        if (mt->kind == METRIC_L_100KM && (size_t)mt->col2 >= 64) {
            mt->col2 = -1;
        }
    }
    /* Cancelled by the signal handler (a stopped run is left to --resume). */
    job->base->solver.cancel = &atd_cli_interrupted;
    return rc;
}

/* Opens the table: anew, or (resume) after the rows it holds, checked against the plan. */
static int open_table(sweep_job *job, int resume, int force)
{
    char head[SWEEP_ROW_LEN];
    header(job, head, sizeof head);
    struct stat st;
    int exists = stat(job->table_path, &st) == 0;
    if (exists && !S_ISREG(st.st_mode)) {
        atd_cli_line(stderr, "atdrive sweep: %s exists and is not a regular file", job->table_path);
        return ATD_ERR_IO;
    }
    if (exists && !resume && !force) {
        atd_cli_line(stderr, "atdrive sweep: %s exists: --resume continues it, --force starts "
                     "it anew", job->table_path);
        return ATD_ERR_IO;
    }
    if (!exists || !resume) {
        job->table = fopen(job->table_path, "w");
        if (job->table == NULL || fputs(head, job->table) == EOF || fflush(job->table) != 0) {
            atd_cli_line(stderr, "atdrive sweep: cannot write %s: %s", job->table_path,
                         strerror(errno));
            return ATD_ERR_IO;
        }
        return ATD_OK;
    }
    char *buf = NULL;
    size_t n = 0;
    if (atd_in_read_all(job->ctx, job->table_path, TABLE_MAX_BYTES, &buf, &n) != ATD_OK) {
        atd_cli_report(job->ctx);
        return ATD_ERR_IO;
    }
    size_t hl = strlen(head);
    int rc = ATD_OK;
    size_t at = 0, rows = 0;
    if (n < hl || memcmp(buf, head, hl) != 0) {
        atd_cli_line(stderr, "atdrive sweep: --resume: %s does not start with this sweep's "
                     "header (its factors and metrics): it belongs to another sweep", job->table_path);
        rc = ATD_ERR_INVALID;
    } else {
        at = hl;
        char prefix[SWEEP_ROW_LEN];
        while (rc == ATD_OK && at < n) {
            const char *nl = memchr(buf + at, '\n', n - at);
            if (nl == NULL) {
                break; /* a line cut short by the kill: dropped */
            }
            if (rows >= job->plan.n_runs) {
                rc = ATD_ERR_INVALID;
                atd_cli_line(stderr, "atdrive sweep: --resume: %s has more rows than the sweep's "
                             "%zu runs", job->table_path, job->plan.n_runs);
                break;
            }
            /* The run index and the factors of row `rows` must be the plan's. */
            size_t pl = (size_t)snprintf(prefix, sizeof prefix, "%zu", rows);
            for (size_t f = 0; f < job->spec.n_factors; f++) {
                pl = cat(prefix, sizeof prefix, pl, ",");
                pl = cat(prefix, sizeof prefix, pl, job->plan.values[rows * job->plan.n_factors + f]);
            }
            pl = cat(prefix, sizeof prefix, pl, ",");
            if ((size_t)(nl - (buf + at)) < pl || memcmp(buf + at, prefix, pl) != 0) {
                atd_cli_line(stderr, "atdrive sweep: --resume: %s: line %zu is not run %zu of "
                             "this sweep (its index and factors differ): it belongs to another "
                             "sweep", job->table_path, rows + 2, rows);
                rc = ATD_ERR_INVALID;
                break;
            }
            at = (size_t)(nl - buf) + 1;
            rows++;
        }
    }
    free(buf);
    if (rc != ATD_OK) {
        return rc;
    }
    /* Drop a cut line, then append. */
    if (truncate(job->table_path, (off_t)at) != 0 ||
        (job->table = fopen(job->table_path, "a")) == NULL) {
        atd_cli_line(stderr, "atdrive sweep: cannot continue %s: %s", job->table_path,
                     strerror(errno));
        return ATD_ERR_IO;
    }
    job->first = rows;
    job->next_write = rows;
    return ATD_OK;
}

/* ---- the end: Sobol indices, MAT ---------------------------------------------------------- */

/* The table's cells as numbers: [run][column] for the factor and metric columns (true 1,
 * false 0, a name or an empty cell NaN) and the status (0 ok, 1 failed). */
static double *read_back(sweep_job *job, size_t *ncols)
{
    size_t nc = 1 + job->spec.n_factors + job->spec.n_metrics + 1;
    char *buf = NULL;
    size_t n = 0;
    if (atd_in_read_all(job->ctx, job->table_path, TABLE_MAX_BYTES, &buf, &n) != ATD_OK) {
        atd_cli_report(job->ctx);
        return NULL;
    }
    double *v = calloc(job->plan.n_runs * nc, sizeof *v);
    for (size_t i = 0; v != NULL && i < job->plan.n_runs * nc; i++) {
        v[i] = NAN;
    }
    const char *p = memchr(buf, '\n', n);
    for (size_t r = 0; v != NULL && p != NULL && r < job->plan.n_runs; r++) {
        p++;
        for (size_t c = 0; c < nc; c++) {
            const char *e = p;
            while (*e != ',' && *e != '\n' && *e != '\0') {
                e++;
            }
            double x = NAN;
            if (c + 1 == nc) {
                x = strncmp(p, "ok,", 3) == 0 ? 0.0 : 1.0;
            } else if (e - p == 4 && strncmp(p, "true", 4) == 0) {
                x = 1.0;
            } else if (e - p == 5 && strncmp(p, "false", 5) == 0) {
                x = 0.0;
            } else if (e > p) {
                char *end = NULL;
                x = strtod(p, &end);
                x = end == e ? x : NAN;
            }
            v[r * nc + c] = x;
            p = *e == ',' ? e + 1 : e;
        }
        p = strchr(p, '\n');
        if (p == NULL && r + 1 < job->plan.n_runs) {
            free(v);
            v = NULL;
        }
    }
    free(buf);
    *ncols = nc;
    return v;
}

static int write_indices(sweep_job *job, const double *cells, size_t nc)
{
    size_t k = job->spec.n_factors, nb = job->plan.n_base;
    char path[SWEEP_PATH_LEN + 300];
    snprintf(path, sizeof path, "%s/%s_sobol.csv", job->outdir, job->spec.name);
    double *y = malloc(job->plan.n_runs * sizeof *y);
    atd_outfile o;
    memset(&o, 0, sizeof o);
    if (y == NULL || atd_out_open(job->ctx, &o, path) != ATD_OK) {
        free(y);
        atd_cli_report(job->ctx);
        return ATD_ERR_IO;
    }
    FILE *f = o.f;
    int ok = fputs("metric,factor,first_order,total,variance,samples\n", f) != EOF;
    if (!job->quiet) {
        printf("Sobol indices (Saltelli 2010 first order, Jansen total; %zu base samples):\n", nb);
    }
    char a[ATD_FMT_DOUBLE_MAX + 1], b[ATD_FMT_DOUBLE_MAX + 1], c[ATD_FMT_DOUBLE_MAX + 1];
    for (size_t m = 0; ok && m < job->spec.n_metrics; m++) {
        for (size_t r = 0; r < job->plan.n_runs; r++) {
            y[r] = cells[r * nc + 1 + k + m];
        }
        double s1[SWEEP_MAX_FACTORS], st[SWEEP_MAX_FACTORS], var = NAN;
        size_t used = sweep_sobol_indices(y, nb, k, s1, st, &var);
        for (size_t i = 0; ok && i < k; i++) {
            a[0] = b[0] = c[0] = '\0';
            if (isfinite(s1[i])) {
                atd_fmt_double(s1[i], a);
            }
            if (isfinite(st[i])) {
                atd_fmt_double(st[i], b);
            }
            if (isfinite(var)) {
                atd_fmt_double(var, c);
            }
            ok = fprintf(f, "%s,%s,%s,%s,%s,%zu\n", job->spec.metrics[m].name,
                         job->spec.factors[i].key, a, b, c, used) > 0;
            if (!job->quiet) {
                printf("  %-20s %-40s S1 %8.4f  ST %8.4f\n", job->spec.metrics[m].name,
                       job->spec.factors[i].key, s1[i], st[i]);
            }
        }
    }
    free(y);
    if (!ok) {
        atd_cli_line(stderr, "atdrive sweep: cannot write %s: %s", path, strerror(errno));
        atd_out_discard(&o);
        return ATD_ERR_IO;
    }
    if (atd_out_commit(job->ctx, &o) != ATD_OK) {
        atd_cli_report(job->ctx);
        return ATD_ERR_IO;
    }
    if (!job->quiet) {
        atd_cli_line(stdout, "  wrote %s", path);
    }
    return ATD_OK;
}

#ifndef ATD_CLI_LIGHT
static int write_mat(sweep_job *job, const double *cells, size_t nc)
{
    char path[SWEEP_PATH_LEN + 300];
    snprintf(path, sizeof path, "%s/%s.mat", job->outdir, job->spec.name);
    const char *names[1 + SWEEP_MAX_FACTORS + SWEEP_MAX_METRICS + 1];
    double *cols[1 + SWEEP_MAX_FACTORS + SWEEP_MAX_METRICS + 1];
    size_t n = job->plan.n_runs;
    double *data = malloc(n * nc * sizeof *data);
    if (data == NULL) {
        return ATD_ERR_NOMEM;
    }
    names[0] = "run";
    for (size_t f = 0; f < job->spec.n_factors; f++) {
        names[1 + f] = job->spec.factors[f].key;
    }
    for (size_t m = 0; m < job->spec.n_metrics; m++) {
        names[1 + job->spec.n_factors + m] = job->spec.metrics[m].name;
    }
    names[nc - 1] = "failed";
    for (size_t c = 0; c < nc; c++) {
        cols[c] = data + c * n;
        for (size_t r = 0; r < n; r++) {
            cols[c][r] = cells[r * nc + c];
        }
    }
    atd_mat *mf = atd_mat_open(job->ctx, path);
    int rc = mf != NULL ? atd_mat_add_struct(mf, job->spec.name, nc, names, cols, n)
                        : atd_ctx_status(job->ctx);
    rc = rc == ATD_OK ? atd_mat_commit(mf) : (atd_mat_abort(mf), rc);
    free(data);
    if (rc != ATD_OK) {
        atd_cli_report(job->ctx);
        return rc;
    }
    if (!job->quiet) {
        atd_cli_line(stdout, "  wrote %s", path);
    }
    return ATD_OK;
}
#endif

/* ---- the command ------------------------------------------------------------------------- */

static void sweep_usage(FILE *f)
{
    fprintf(f,
            "usage: atdrive sweep SPEC [--out DIR] [--threads N] [--resume | --force]\n"
            "                     [--format csv|mat] [--set KEY=VALUE]... [--quiet]\n\n"
            "Runs the sweep file SPEC (docs/sweeps.md, docs/file-formats.md section 11): a base\n"
            "scenario, factors (lists, ranges; a full grid, a Latin hypercube or a Sobol\n"
            "sequence) and metrics per run (final values, extremes, means, times to a value,\n"
            "fuel economy). Writes DIR/<name>.csv (default DIR: .), one row per run with its\n"
            "factors, metrics, status and message, in run order, each row flushed as soon as\n"
            "the rows before it are written; with sensitivity = true also DIR/<name>_sobol.csv\n"
            "(first-order and total Sobol indices of each metric); the runs named in series as\n"
            "DIR/<name>_run<k>.csv. A failed run writes its error in its row and the sweep\n"
            "goes on. The table is the same byte for byte whatever the threads or ranks.\n"
            "--threads N: OpenMP threads (default: OMP_NUM_THREADS, else one per core).\n"
            "--resume: continue DIR/<name>.csv from its first missing run (after a kill or an\n"
            "interrupt); the rows it holds must be this sweep's. --force: start it anew.\n"
            "--format mat: also DIR/<name>.mat (struct <name>, one column per factor and\n"
            "metric, failed 0/1).\n"
            "Under mpirun -np N (when built with MPI) rank 0 hands the runs out one at a\n"
            "time and writes the table; every rank runs.\n"
            "A progress line (runs done, rate, time left) on a terminal's stderr.\n"
            ATD_CLI_SET_HELP "This build: %s.\n",
            sweep_mpi_built() ? "with MPI" : "without MPI (one machine)");
}

typedef struct sweep_args {
    const char *spec, *outdir;
    int threads, resume, force, mat, quiet;
    atd_cli_sets sets;
} sweep_args;

static int parse_sweep_args(int argc, char **argv, sweep_args *a)
{
    *a = (sweep_args){.outdir = "."};
    for (int i = 1; i < argc; i++) {
        const char *arg = argv[i];
        const char *val = i + 1 < argc ? argv[i + 1] : NULL;
        int took = atd_cli_sets_take(&a->sets, "atdrive sweep", argc, argv, &i);
        if (took != 0) {
            if (took < 0) {
                return ATD_EXIT_USAGE;
            }
            continue;
        }
        if (strcmp(arg, "--help") == 0 || strcmp(arg, "-h") == 0) {
            sweep_usage(stdout);
            return ATD_EXIT_OK;
        } else if (strcmp(arg, "--out") == 0 && val != NULL) {
            a->outdir = val;
            i++;
        } else if (strcmp(arg, "--threads") == 0) {
            double t = 0.0;
            if (atd_cli_number("--threads", val, 1.0, 1024.0, &t) != 0 || t != floor(t)) {
                if (t != floor(t)) {
                    atd_cli_line(stderr, "atdrive sweep: --threads %s: allowed a whole number "
                                 "in [1, 1024]", val);
                }
                return ATD_EXIT_USAGE;
            }
            a->threads = (int)t;
            i++;
        } else if (strcmp(arg, "--format") == 0 && val != NULL) {
            if (strcmp(val, "csv") != 0 && strcmp(val, "mat") != 0) {
                atd_cli_line(stderr, "atdrive sweep: --format %s: allowed csv or mat", val);
                return ATD_EXIT_USAGE;
            }
            a->mat = strcmp(val, "mat") == 0;
            i++;
        } else if (strcmp(arg, "--resume") == 0) {
            a->resume = 1;
        } else if (strcmp(arg, "--force") == 0) {
            a->force = 1;
        } else if (strcmp(arg, "--quiet") == 0) {
            a->quiet = 1;
        } else if (arg[0] != '-' && a->spec == NULL) {
            a->spec = arg;
        } else {
            atd_cli_line(stderr, "atdrive sweep: unexpected argument '%s'", arg);
            sweep_usage(stderr);
            return ATD_EXIT_USAGE;
        }
    }
    if (a->spec == NULL) {
        fprintf(stderr, "atdrive sweep: missing sweep file SPEC\n");
        sweep_usage(stderr);
        return ATD_EXIT_USAGE;
    }
    if (a->resume && a->force) {
        fprintf(stderr, "atdrive sweep: --resume continues a table, --force starts it anew: "
                        "not both\n");
        return ATD_EXIT_USAGE;
    }
    return -1;
}

static void job_free(sweep_job *job)
{
    if (job->acc != NULL) {
        for (size_t i = 0; i < CHUNK_RUNS; i++) {
            free(job->acc[i].v);
            free(job->acc[i].series);
        }
        free(job->acc);
    }
    if (job->pending != NULL) {
        for (size_t k = job->first; k < job->plan.n_runs; k++) {
            free(job->pending[k - job->first]);
        }
        free(job->pending);
    }
    if (job->table != NULL) {
        fclose(job->table);
    }
    atd_scenario_destroy(job->base);
    sweep_plan_free(&job->plan);
    sweep_spec_free(&job->spec);
    atd_ctx_destroy(job->ctx);
}

static int alloc_acc(sweep_job *job)
{
    size_t nm = job->spec.n_metrics;
    job->acc = calloc(CHUNK_RUNS, sizeof *job->acc);
    for (size_t i = 0; job->acc != NULL && i < CHUNK_RUNS; i++) {
        job->acc[i].v = malloc(3 * nm * sizeof(double));
        if (job->acc[i].v == NULL) {
            return ATD_ERR_NOMEM;
        }
        job->acc[i].sum = job->acc[i].v + nm;
        job->acc[i].prev = job->acc[i].v + 2 * nm;
    }
    return job->acc != NULL ? ATD_OK : ATD_ERR_NOMEM;
}

/* The end of the sweep on the rank that writes the table. */
static int finish_table(sweep_job *job, const sweep_args *a, int size)
{
    int complete = job->next_write == job->plan.n_runs && !job->write_failed;
    if (job->table != NULL && fclose(job->table) != 0 && !job->write_failed) {
        atd_cli_line(stderr, "atdrive sweep: cannot write %s: %s", job->table_path, strerror(errno));
        job->write_failed = 1;
        complete = 0;
    }
    job->table = NULL;
    show_progress(job, 1);
    if (job->write_failed) {
        return ATD_EXIT_FAIL;
    }
    if (!complete) {
        atd_cli_line(stderr, "atdrive sweep: stopped by %s after %zu of %zu runs: %s holds runs 0 "
                     "to %zu; atdrive sweep --resume continues", atd_cli_signal_name(),
                     job->next_write, job->plan.n_runs, job->table_path,
                     job->next_write > 0 ? job->next_write - 1 : 0);
        return atd_cli_signal_status();
    }
    double el = now_s() - job->t_begin;
    if (!a->quiet) {
        char where[64];
        if (size > 1) {
            snprintf(where, sizeof where, "%d MPI ranks", size);
        } else {
            snprintf(where, sizeof where, "%d thread%s", job->threads, job->threads == 1 ? "" : "s");
        }
        atd_cli_line(stdout, "sweep %s: %zu runs (%zu this time, %zu failed) in %.3f s (%.1f "
                     "runs/s) on %s", job->spec.name, job->plan.n_runs, job->done, job->failed, el,
                     el > 0.0 ? (double)job->done / el : 0.0, where);
        atd_cli_line(stdout, "  wrote %s", job->table_path);
    }
    int rc = ATD_OK;
    if (job->spec.sensitivity || a->mat) {
        size_t nc = 0;
        double *cells = read_back(job, &nc);
        if (cells == NULL) {
            return ATD_EXIT_FAIL;
        }
        if (job->spec.sensitivity) {
            rc = write_indices(job, cells, nc);
        }
#ifndef ATD_CLI_LIGHT
        if (rc == ATD_OK && a->mat) {
            rc = write_mat(job, cells, nc);
        }
#endif
        free(cells);
    }
    return rc == ATD_OK ? ATD_EXIT_OK : ATD_EXIT_FAIL;
}

int atd_cmd_sweep(int argc, char **argv)
{
    int rank = 0;
    int size = sweep_mpi_init(&argc, &argv, &rank);
    sweep_args a;
    int st = parse_sweep_args(argc, argv, &a);
    if (st >= 0) {
        sweep_mpi_finish(st != ATD_EXIT_OK);
        return st;
    }
    sweep_job *job = calloc(1, sizeof *job);
    if (job == NULL || (job->ctx = atd_ctx_create()) == NULL) {
        free(job);
        sweep_mpi_finish(1);
        return ATD_EXIT_FAIL;
    }
    job->outdir = a.outdir;
    job->quiet = a.quiet || rank != 0;
    job->progress = rank == 0 && !a.quiet && isatty(STDERR_FILENO);
    job->threads = a.threads > 0 ? a.threads : 0;
    int rc = sweep_spec_load(job->ctx, a.spec, &job->spec);
    if (rc != ATD_OK) {
        atd_cli_report(job->ctx);
    }
    if (rc == ATD_OK && (rc = sweep_plan_make(job->ctx, &job->spec, &job->plan)) != ATD_OK) {
        atd_cli_report(job->ctx);
    }
    for (size_t i = 0; rc == ATD_OK && i < job->spec.n_series; i++) {
        if (job->spec.series[i] >= job->plan.n_runs) {
            atd_cli_line(stderr, "atdrive sweep: %s: series[%zu] = %zu: no such run; allowed 0 "
                         "to %zu", a.spec, i, job->spec.series[i], job->plan.n_runs - 1);
            rc = ATD_ERR_RANGE;
        }
    }
    atd_cli_install_signal_handlers();
    if (rc == ATD_OK) {
        rc = setup_base(job, &a.sets);
    }
    if (rc == ATD_OK) {
        rc = alloc_acc(job);
    }
    snprintf(job->table_path, sizeof job->table_path, "%s/%s.csv", a.outdir, job->spec.name);
    if (rc == ATD_OK && rank == 0) {
        rc = atd_cli_mkdirs(a.outdir) == 0 ? open_table(job, a.resume, a.force) : ATD_ERR_IO;
    }
    if (rc == ATD_OK && rank == 0) {
        job->pending = calloc(job->plan.n_runs - job->first + 1, sizeof *job->pending);
        rc = job->pending != NULL ? ATD_OK : ATD_ERR_NOMEM;
    }
    if (job->threads == 0) {
        const char *env = getenv("OMP_NUM_THREADS");
        long t = env != NULL ? strtol(env, NULL, 10) : 0;
        long cores = sysconf(_SC_NPROCESSORS_ONLN);
        job->threads = t > 0 ? (int)t : cores > 0 ? (int)cores : 1;
    }
    job->t_begin = now_s();
    if (size > 1) {
        /* Every rank takes part, or none does (a rank that failed to set up says so). */
        rc = sweep_mpi_run(job, rc == ATD_OK ? rank : -1 - rank, size);
    } else if (rc == ATD_OK) {
        for (size_t s = job->first; s < job->plan.n_runs && !atd_cli_interrupted &&
                                    !job->write_failed; s += CHUNK_RUNS) {
            size_t count = job->plan.n_runs - s < CHUNK_RUNS ? job->plan.n_runs - s : CHUNK_RUNS;
            run_chunk(job, s, count, job->threads);
        }
    }
    int status = ATD_EXIT_FAIL;
    if (rc == ATD_OK && rank == 0) {
        status = finish_table(job, &a, size);
    } else if (rc == ATD_OK) {
        status = ATD_EXIT_OK;
    }
    job_free(job);
    free(job);
    sweep_mpi_finish(status != ATD_EXIT_OK && !atd_cli_interrupted);
    return status;
}
