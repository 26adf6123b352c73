/* The state of a sweep's runs, shared by the runs and their rows (sweep_job.c), the command
 * (cmd_sweep.c: its command line, the table and --resume) and the results written at the end
 * (sweep_output.c). The API the MPI driver uses is in sweep.h. */
#ifndef ATD_SWEEP_JOB_H
#define ATD_SWEEP_JOB_H

#include <stddef.h>
#include <stdio.h>

#include "atdrive/batch.h"
#include "atdrive/scenario.h"
#include "sweep.h"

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

/* The monotonic clock [s]. */
double sweep_now_s(void);
/* Appends s to buf[len] at `at` (truncating); returns the new end. */
size_t sweep_cat(char *buf, size_t len, size_t at, const char *s);
/* The progress line on stderr (when job->progress; at most every 0.25 s unless last). */
void sweep_job_progress(sweep_job *job, int last);
/* Runs start .. start + count - 1 (count <= CHUNK_RUNS) on `threads` threads. */
void sweep_job_chunk(sweep_job *job, size_t start, size_t count, int threads);
/* The accumulators of a chunk's runs; and freeing everything the job holds. */
int sweep_job_alloc(sweep_job *job);
void sweep_job_free(sweep_job *job);

/* sweep_output.c: the table's cells as numbers ([run][column]: run, factors, metrics, failed
 * 0/1), the Sobol indices DIR/<name>_sobol.csv and the MAT file DIR/<name>.mat. */
double *sweep_read_back(sweep_job *job, size_t *ncols);
int sweep_write_indices(sweep_job *job, const double *cells, size_t nc);
#ifndef ATD_CLI_LIGHT
int sweep_write_mat(sweep_job *job, const double *cells, size_t nc);
#endif

#endif
