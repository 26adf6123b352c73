/* The runs of a sweep and their rows (atd_run_batch_hooked, OpenMP): the accumulators of a
 * run's metrics, a run's row of the table, the rows handed to the table in run order
 * (sweep_job_put), the series of chosen runs. The API of sweep.h that the command
 * (cmd_sweep.c) and the MPI driver (sweep_mpi.c) both use. docs/sweeps.md. */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "atdrive/batch.h"
#include "atdrive/scenario.h"
#include "atdrive/status.h"
#include "cli.h"
#include "cli_output.h"
#include "sweep.h"
#include "sweep_job.h"
#include "writers/fmtdouble.h"
#include "writers/outfile.h"

/* Rows of a run between two calls of the serve hook (about 5 ms of a launch). */
#define SERVE_EVERY_ROWS 64

/* ---- small helpers --------------------------------------------------------------------- */

double sweep_now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

size_t sweep_cat(char *buf, size_t len, size_t at, const char *s)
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
    at = sweep_cat(row, len, at, "\"");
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
    return sweep_cat(row, len, at, "\"");
}

/* Row k of the table: run, factors, metrics, status, message; with its newline. */
static void format_row(const sweep_job *job, size_t k, int status, const double *v,
                       const char *msg, char *row, size_t len)
{
    char num[ATD_FMT_DOUBLE_MAX + 1];
    snprintf(row, len, "%zu", k);
    size_t at = strlen(row);
    for (size_t f = 0; f < job->spec.n_factors; f++) {
        at = sweep_cat(row, len, at, ",");
        at = sweep_cat(row, len, at, job->plan.values[k * job->plan.n_factors + f]);
    }
    for (size_t m = 0; m < job->spec.n_metrics; m++) {
        at = sweep_cat(row, len, at, ",");
        if (status == ATD_OK && isfinite(v[m])) {
            atd_fmt_double(v[m], num);
            at = sweep_cat(row, len, at, num);
        }
    }
    at = sweep_cat(row, len, at, ",");
    at = sweep_cat(row, len, at, status == ATD_OK ? "ok" : atd_status_name(status));
    at = sweep_cat(row, len, at, ",");
    at = put_message(row, len, at, status == ATD_OK ? "" : msg);
    sweep_cat(row, len, at, "\n");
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

void sweep_job_progress(sweep_job *job, int last)
{
    if (!job->progress) {
        return;
    }
    double t = sweep_now_s();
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

void sweep_job_chunk(sweep_job *job, size_t start, size_t count, int threads)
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
    sweep_job_chunk(job, k, 1, 1);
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
    sweep_job_progress(job, 0);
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

/* ---- the job's memory ------------------------------------------------------------------ */

int sweep_job_alloc(sweep_job *job)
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

void sweep_job_free(sweep_job *job)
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
