/* The end of a sweep: the table read back as numbers, the Sobol indices of its metrics
 * (DIR/<name>_sobol.csv) and the MAT file of its columns (DIR/<name>.mat). docs/sweeps.md. */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "atdrive/status.h"
#include "cli.h"
#include "cli_output.h"
#include "io/infile.h"
#include "sweep.h"
#include "sweep_job.h"
#include "writers/fmtdouble.h"
#include "writers/matfile.h"
#include "writers/outfile.h"

/* ---- the end: Sobol indices, MAT ---------------------------------------------------------- */

/* The table's cells as numbers: [run][column] for the factor and metric columns (true 1,
 * false 0, a name or an empty cell NaN) and the status (0 ok, 1 failed). */
double *sweep_read_back(sweep_job *job, size_t *ncols)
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

int sweep_write_indices(sweep_job *job, const double *cells, size_t nc)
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
int sweep_write_mat(sweep_job *job, const double *cells, size_t nc)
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
