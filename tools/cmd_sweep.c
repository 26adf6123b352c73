/* atdrive sweep SPEC: the runs of a sweep file over the cores (sweep_job.c:
 * atd_run_batch_hooked, OpenMP) or over MPI ranks (sweep_mpi.c), one row per run in one
 * table; this file holds the command line, the base scenario, the table and --resume, and
 * the end of the sweep (its results: sweep_output.c).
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
#include <unistd.h>

#include "atdrive/assembly.h"
#include "atdrive/io.h"
#include "atdrive/scenario.h"
#include "atdrive/status.h"
#include "cli.h"
#include "cli_output.h"
#include "cli_set.h"
#include "io/infile.h"
#include "sweep.h"
#include "sweep_job.h"

/* ---- setting up ------------------------------------------------------------------------ */

static void header(const sweep_job *job, char *buf, size_t len)
{
    size_t at = sweep_cat(buf, len, 0, "run");
    for (size_t f = 0; f < job->spec.n_factors; f++) {
        at = sweep_cat(buf, len, at, ",");
        at = sweep_cat(buf, len, at, job->spec.factors[f].key);
    }
    for (size_t m = 0; m < job->spec.n_metrics; m++) {
        at = sweep_cat(buf, len, at, ",");
        at = sweep_cat(buf, len, at, job->spec.metrics[m].name);
    }
    at = sweep_cat(buf, len, at, ",status,message\n");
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
                pl = sweep_cat(prefix, sizeof prefix, pl, ",");
                pl = sweep_cat(prefix, sizeof prefix, pl, job->plan.values[rows * job->plan.n_factors + f]);
            }
            pl = sweep_cat(prefix, sizeof prefix, pl, ",");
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
    sweep_job_progress(job, 1);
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
    double el = sweep_now_s() - job->t_begin;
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
        double *cells = sweep_read_back(job, &nc);
        if (cells == NULL) {
            return ATD_EXIT_FAIL;
        }
        if (job->spec.sensitivity) {
            rc = sweep_write_indices(job, cells, nc);
        }
#ifndef ATD_CLI_LIGHT
        if (rc == ATD_OK && a->mat) {
            rc = sweep_write_mat(job, cells, nc);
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
        rc = sweep_job_alloc(job);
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
    job->t_begin = sweep_now_s();
    if (size > 1) {
        /* Every rank takes part, or none does (a rank that failed to set up says so). */
        rc = sweep_mpi_run(job, rc == ATD_OK ? rank : -1 - rank, size);
    } else if (rc == ATD_OK) {
        for (size_t s = job->first; s < job->plan.n_runs && !atd_cli_interrupted &&
                                    !job->write_failed; s += CHUNK_RUNS) {
            size_t count = job->plan.n_runs - s < CHUNK_RUNS ? job->plan.n_runs - s : CHUNK_RUNS;
            sweep_job_chunk(job, s, count, job->threads);
        }
    }
    int status = ATD_EXIT_FAIL;
    if (rc == ATD_OK && rank == 0) {
        status = finish_table(job, &a, size);
    } else if (rc == ATD_OK) {
        status = ATD_EXIT_OK;
    }
    sweep_job_free(job);
    free(job);
    sweep_mpi_finish(status != ATD_EXIT_OK && !atd_cli_interrupted);
    return status;
}
