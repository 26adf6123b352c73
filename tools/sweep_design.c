/* The runs of a sweep (tools/sweep.h) and the Sobol indices of its results.
 *
 * Designs. A full grid takes every combination of the factors' values, the last factor
 * varying fastest. A Latin hypercube of n points splits each factor's [0, 1) into n strata,
 * draws one point in each and pairs the strata of the factors by independent random
 * permutations (McKay, Beckman and Conover 1979), from GSL's mt19937 seeded with `seed`. A
 * Sobol design takes the points of GSL's Sobol sequence (gsl_qrng_sobol; Bratley and Fox 1988,
 * Antonov and Saleev 1979), skipping the first `seed` of them. A point u in [0, 1)^k becomes
 * the factors' values: lo + u (hi - lo) for a range, element floor(u n) of a list of n.
 *
 * Sensitivity (Saltelli 2002, 2010). With N base samples the Sobol sequence in 2k dimensions
 * gives two matrices A (its first k coordinates) and B (the last k); the runs are, for each
 * j, A_j, B_j and A_j with its coordinate i taken from B_j (AB_j^i, i = 1..k): N (k + 2) runs.
 * With f the metric and V the variance of the 2N values f(A_j), f(B_j):
 *   first order  S_i  = mean_j f(B_j) (f(AB_j^i) - f(A_j)) / V      (Saltelli et al. 2010)
 *   total        ST_i = mean_j (f(A_j) - f(AB_j^i))^2 / (2 V)       (Jansen 1999)
 * A. Saltelli et al., "Variance based sensitivity analysis of model output. Design and
 * estimator for the total sensitivity index", Comput. Phys. Commun. 181 (2010) 259-270,
 * table 2 (b) and (f). */
#include <gsl/gsl_qrng.h>
#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "atdrive/status.h"
#include "sweep.h"
#include "writers/fmtdouble.h"

void sweep_factor_value(const sweep_factor *f, double u, char out[SWEEP_VALUE_LEN])
{
    if (f->is_range) {
        atd_fmt_double(f->lo + u * (f->hi - f->lo), out);
        return;
    }
    size_t i = (size_t)floor(u * (double)f->n_values);
    if (i >= f->n_values) {
        i = f->n_values - 1;
    }
    memcpy(out, f->values[i], SWEEP_VALUE_LEN);
}

static size_t factor_levels(const sweep_factor *f)
{
    return f->is_range ? f->steps : f->n_values;
}

static int make_grid(atd_ctx *ctx, const sweep_spec *spec, sweep_plan *plan)
{
    size_t n = 1;
    for (size_t i = 0; i < spec->n_factors; i++) {
        size_t lv = factor_levels(&spec->factors[i]);
        if (n > SWEEP_MAX_RUNS / lv) {
            return atd_ctx_error(ctx, ATD_ERR_RANGE, "%s: the grid has more than %d runs",
                                 spec->path, SWEEP_MAX_RUNS);
        }
        n *= lv;
    }
    if (n == 0 || spec->n_factors == 0) {
        return atd_ctx_error(ctx, ATD_ERR_INVALID, "%s: no factors", spec->path);
    }
    plan->n_runs = n;
    plan->values = calloc(n * spec->n_factors, sizeof *plan->values);
    if (plan->values == NULL) {
        return atd_ctx_error(ctx, ATD_ERR_NOMEM, "out of memory for %zu runs", n);
    }
    for (size_t r = 0; r < n; r++) {
        size_t rest = r;
        for (size_t i = spec->n_factors; i-- > 0;) {
            const sweep_factor *f = &spec->factors[i];
            size_t lv = factor_levels(f);
            size_t level = rest % lv;
            rest /= lv;
            char *out = plan->values[r * spec->n_factors + i];
            if (f->is_range) {
                /* The ends exactly: lo, then lo + k (hi - lo) / (steps - 1), hi last. */
                double v = level + 1 == lv ? f->hi
                                           : f->lo + (double)level * (f->hi - f->lo) /
                                                         (double)(lv - 1);
                atd_fmt_double(v, out);
            } else {
                memcpy(out, f->values[level], SWEEP_VALUE_LEN);
            }
        }
    }
    return ATD_OK;
}

static int make_lhs(atd_ctx *ctx, const sweep_spec *spec, sweep_plan *plan)
{
    size_t n = spec->samples, k = spec->n_factors;
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    size_t *perm = malloc(n * sizeof *perm);
    plan->n_runs = n;
    plan->values = calloc(n * k, sizeof *plan->values);
    if (rng == NULL || perm == NULL || plan->values == NULL) {
        gsl_rng_free(rng);
        free(perm);
        return atd_ctx_error(ctx, ATD_ERR_NOMEM, "out of memory for %zu runs", n);
    }
    gsl_rng_set(rng, spec->seed);
    for (size_t i = 0; i < k; i++) {
        for (size_t j = 0; j < n; j++) {
            perm[j] = j;
        }
        gsl_ran_shuffle(rng, perm, n, sizeof *perm);
        for (size_t j = 0; j < n; j++) {
            double u = ((double)perm[j] + gsl_rng_uniform(rng)) / (double)n;
            sweep_factor_value(&spec->factors[i], u, plan->values[j * k + i]);
        }
    }
    free(perm);
    gsl_rng_free(rng);
    return ATD_OK;
}

static int make_sobol(atd_ctx *ctx, const sweep_spec *spec, sweep_plan *plan)
{
    size_t k = spec->n_factors, n = spec->samples;
    size_t dim = spec->sensitivity ? 2 * k : k;
    size_t per = spec->sensitivity ? k + 2 : 1;
    if (dim > 40) {
        return atd_ctx_error(ctx, ATD_ERR_RANGE, "%s: a Sobol design of %zu factors needs %zu "
                             "dimensions; GSL's Sobol sequence has at most 40 (with "
                             "sensitivity: at most 20 factors)", spec->path, k, dim);
    }
    if (n > SWEEP_MAX_RUNS / per) {
        return atd_ctx_error(ctx, ATD_ERR_RANGE, "%s: %zu samples of %zu runs each exceed %d runs",
                             spec->path, n, per, SWEEP_MAX_RUNS);
    }
    gsl_qrng *q = gsl_qrng_alloc(gsl_qrng_sobol, (unsigned)dim);
    plan->n_runs = n * per;
    plan->n_base = spec->sensitivity ? n : 0;
    plan->values = calloc(plan->n_runs * k, sizeof *plan->values);
    if (q == NULL || plan->values == NULL) {
        gsl_qrng_free(q);
        return atd_ctx_error(ctx, ATD_ERR_NOMEM, "out of memory for %zu runs", plan->n_runs);
    }
    double u[40];
    for (unsigned long s = 0; s < spec->seed; s++) {
        gsl_qrng_get(q, u);
    }
    for (size_t j = 0; j < n; j++) {
        gsl_qrng_get(q, u);
        for (size_t r = 0; r < per; r++) {
            /* r = 0: A_j; 1: B_j; 2 + i: A_j with coordinate i from B_j. */
            char(*row)[SWEEP_VALUE_LEN] = &plan->values[(j * per + r) * k];
            for (size_t i = 0; i < k; i++) {
                int from_b = spec->sensitivity && (r == 1 || r == 2 + i);
                sweep_factor_value(&spec->factors[i], u[from_b ? k + i : i], row[i]);
            }
        }
    }
    gsl_qrng_free(q);
    return ATD_OK;
}

int sweep_plan_make(atd_ctx *ctx, const sweep_spec *spec, sweep_plan *plan)
{
    memset(plan, 0, sizeof *plan);
    plan->n_factors = spec->n_factors;
    switch (spec->design) {
    case SWEEP_LHS:
        return make_lhs(ctx, spec, plan);
    case SWEEP_SOBOL:
        return make_sobol(ctx, spec, plan);
    case SWEEP_GRID:
    default:
        return make_grid(ctx, spec, plan);
    }
}

void sweep_plan_free(sweep_plan *plan)
{
    free(plan->values);
    plan->values = NULL;
}

size_t sweep_sobol_indices(const double *y, size_t n_base, size_t k, double *s1, double *st,
                           double *variance)
{
    size_t per = k + 2, used = 0;
    double sum = 0.0, sum2 = 0.0;
    /* The mean and variance of f(A) and f(B) over the complete blocks (two passes). */
    for (size_t j = 0; j < n_base; j++) {
        const double *b = &y[j * per];
        int ok = 1;
        for (size_t r = 0; r < per; r++) {
            ok = ok && isfinite(b[r]);
        }
        if (ok) {
            sum += b[0] + b[1];
            used++;
        }
    }
    for (size_t i = 0; i < k; i++) {
        s1[i] = NAN;
        st[i] = NAN;
    }
    *variance = NAN;
    if (used < 2) {
        return used;
    }
    double mean = sum / (2.0 * (double)used);
    for (size_t j = 0; j < n_base; j++) {
        const double *b = &y[j * per];
        int ok = 1;
        for (size_t r = 0; r < per; r++) {
            ok = ok && isfinite(b[r]);
        }
        if (ok) {
            sum2 += (b[0] - mean) * (b[0] - mean) + (b[1] - mean) * (b[1] - mean);
        }
    }
    double v = sum2 / (2.0 * (double)used - 1.0);
    *variance = v;
    for (size_t i = 0; i < k; i++) {
        double a1 = 0.0, a2 = 0.0;
        for (size_t j = 0; j < n_base; j++) {
            const double *b = &y[j * per];
            int ok = 1;
            for (size_t r = 0; r < per; r++) {
                ok = ok && isfinite(b[r]);
            }
            if (ok) {
                double fa = b[0], fb = b[1], fab = b[2 + i];
                a1 += fb * (fab - fa);
                a2 += (fa - fab) * (fa - fab);
            }
        }
        if (v > 0.0) {
            s1[i] = a1 / (double)used / v;
            st[i] = a2 / (2.0 * (double)used) / v;
        }
    }
    return used;
}

double sweep_ishigami(double x1, double x2, double x3)
{
    const double a = 7.0, b = 0.1;
    double s2 = sin(x2);
    return sin(x1) + a * s2 * s2 + b * x3 * x3 * x3 * x3 * sin(x1);
}
