/* atdrive sweep: the sweep file (sweep_spec.c), its design of runs and the Sobol indices
 * (sweep_design.c), the runs and their rows (sweep_job.c), the command and its table
 * (cmd_sweep.c), the results at the end (sweep_output.c), over MPI ranks when built with
 * MPI (sweep_mpi.c). Format and use: docs/sweeps.md, docs/file-formats.md section 11. */
#ifndef ATD_SWEEP_H
#define ATD_SWEEP_H

#include <stddef.h>
#include <stdio.h>

#include "atdrive/context.h"
#include "atdrive/scenario.h"

#define SWEEP_MAX_FACTORS 32
#define SWEEP_MAX_METRICS 64
#define SWEEP_MAX_SERIES 64
#define SWEEP_MAX_SETS 64
#define SWEEP_MAX_VALUES 1000
#define SWEEP_MAX_RUNS 10000000
#define SWEEP_KEY_LEN 128
#define SWEEP_VALUE_LEN 64
#define SWEEP_PATH_LEN 4096
/* Longest row of the table: the run index, the factors, the metrics, status, message. */
#define SWEEP_ROW_LEN (32 + SWEEP_MAX_FACTORS * SWEEP_VALUE_LEN + SWEEP_MAX_METRICS * 32 + 600)

typedef enum sweep_design { SWEEP_GRID = 0, SWEEP_LHS = 1, SWEEP_SOBOL = 2 } sweep_design;
/* What a run evaluates: the base scenario, or the Ishigami function of the factors x1, x2,
 * x3 (the analytic check of the Sobol estimators, docs/sweeps.md). */
typedef enum sweep_model { SWEEP_SIMULATION = 0, SWEEP_ISHIGAMI = 1 } sweep_model;

typedef enum metric_kind {
    METRIC_FINAL = 0, /* the column's last value */
    METRIC_MAX,       /* its largest value */
    METRIC_MIN,       /* its smallest value */
    METRIC_MEAN,      /* its time average (trapezoids over the rows) */
    METRIC_TIME_TO,   /* the first time it reaches `value` (rising, or falling), interpolated */
    METRIC_L_100KM    /* fuel economy: fuel_used_kg / fuel density / distance_m [L/100 km] */
} metric_kind;

typedef struct sweep_factor {
    char key[SWEEP_KEY_LEN];
    /* Either a list of values (their text as --set takes it) ... */
    size_t n_values;
    char (*values)[SWEEP_VALUE_LEN];
    /* ... or a range [lo, hi]: `steps` values evenly spaced in a grid, uniform in a sampled
     * design. */
    int is_range;
    double lo, hi;
    size_t steps;
    unsigned line; /* of the factor's group in the sweep file */
} sweep_factor;

typedef struct sweep_metric {
    char name[SWEEP_KEY_LEN];
    metric_kind kind;
    char column[SWEEP_KEY_LEN];
    double value;   /* METRIC_TIME_TO: the threshold */
    int falling;    /* METRIC_TIME_TO: crossing downwards */
    int col;        /* the column's index in the outputs (METRIC_L_100KM: fuel) */
    int col2;       /* METRIC_L_100KM: distance_m */
    unsigned line;  /* of the metric's group in the sweep file */
} sweep_metric;

typedef struct sweep_spec {
    char path[SWEEP_PATH_LEN];
    char name[ATD_NAME_LEN];
    char scenario[SWEEP_PATH_LEN]; /* the base scenario, resolved from the sweep file's folder */
    sweep_model model;
    sweep_design design;
    size_t samples;
    unsigned long seed;
    int sensitivity;
    size_t n_sets;
    char sets[SWEEP_MAX_SETS][SWEEP_KEY_LEN + SWEEP_VALUE_LEN];
    size_t n_factors;
    sweep_factor factors[SWEEP_MAX_FACTORS];
    size_t n_metrics;
    sweep_metric metrics[SWEEP_MAX_METRICS];
    size_t n_series;
    size_t series[SWEEP_MAX_SERIES];
} sweep_spec;

/* Reads and checks a sweep file (messages with file, line, key, value and range on ctx). */
int sweep_spec_load(atd_ctx *ctx, const char *path, sweep_spec *spec);
void sweep_spec_free(sweep_spec *spec);

/* The runs of a sweep: n_runs rows of n_factors value texts. */
typedef struct sweep_plan {
    size_t n_runs, n_factors;
    char (*values)[SWEEP_VALUE_LEN]; /* [run * n_factors + factor] */
    size_t n_base;                   /* Sobol with sensitivity: the base samples N */
} sweep_plan;

/* The design of spec: a full grid (the last factor fastest), a Latin hypercube of `samples`
 * points (gsl_rng mt19937 seeded with `seed`), or `samples` points of the Sobol sequence
 * (gsl_qrng_sobol, the first `seed` points skipped); with sensitivity the Saltelli design of
 * N = samples base points: for each j the runs A_j, B_j, then A_j with factor i from B_j for
 * i = 1..k (N (k + 2) runs). */
int sweep_plan_make(atd_ctx *ctx, const sweep_spec *spec, sweep_plan *plan);
void sweep_plan_free(sweep_plan *plan);
/* The value of factor f at u in [0, 1): the range's point, or the list's element. */
void sweep_factor_value(const sweep_factor *f, double u, char out[SWEEP_VALUE_LEN]);

/* First-order and total Sobol indices of one metric from the Saltelli design's results y
 * (n_base * (k + 2), in the plan's order; NaN values, from failed runs, leave their block
 * out): S1 by Saltelli (2010), ST by Jansen (1999). Returns the blocks used (0: none). */
size_t sweep_sobol_indices(const double *y, size_t n_base, size_t k, double *s1, double *st,
                           double *variance);

/* The Ishigami function (a = 7, b = 0.1). */
double sweep_ishigami(double x1, double x2, double x3);

/* ---- the runs (sweep_job.c), used by the command and the MPI driver ---------------------- */

typedef struct sweep_job sweep_job;

/* Evaluates run k and formats its row of the table (with its newline) into row[len]. */
int sweep_job_run(sweep_job *job, size_t k, char *row, size_t len);
/* While sweep_job_run runs, serve(user) is called every few dozen output rows (NULL: never):
 * rank 0 answers the other ranks from there during its own long runs. */
void sweep_job_serve(sweep_job *job, void (*serve)(void *user), void *user);
/* Hands row k (from any rank) to the writer of the table on this process. */
int sweep_job_put(sweep_job *job, size_t k, const char *row);
/* The first run the table lacks (resume) and the number of runs. */
size_t sweep_job_first(const sweep_job *job);
size_t sweep_job_count(const sweep_job *job);
/* Whether the run was stopped by a signal. */
int sweep_job_stopped(void);

/* The MPI driver (sweep_mpi.c). sweep_mpi_init returns the number of ranks (1 without MPI or
 * outside mpirun) and this rank; sweep_mpi_run hands the runs out from rank 0 (dynamic: one
 * at a time, each rank with two in hand) and gathers the rows on rank 0, which writes them. */
int sweep_mpi_init(int *argc, char ***argv, int *rank);
int sweep_mpi_run(sweep_job *job, int rank, int size);
void sweep_mpi_finish(int failed);
/* Whether this tool was built with MPI. */
int sweep_mpi_built(void);

#endif
