/* The designs and the Sobol estimators of atdrive sweep (tools/sweep_design.c): the order of
 * a full grid, the strata of a Latin hypercube (each of n strata of every factor holds exactly
 * one point; the same seed the same plan, another seed another), the layout of the Saltelli
 * design (A, B, then A with column i from B), and the indices of a linear function, whose
 * values are known exactly (f = x1 + 2 x2 with x uniform: S = ST = 1/5, 4/5, 0), with a block
 * of failed runs left out. The Ishigami case runs through the whole command in cli_sweep. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "atdrive/context.h"
#include "atdrive/status.h"
#include "sweep.h"
#include "test_util.h"

static void range_factor(sweep_factor *f, const char *key, double lo, double hi, size_t steps)
{
    memset(f, 0, sizeof *f);
    snprintf(f->key, sizeof f->key, "%s", key);
    f->is_range = 1;
    f->lo = lo;
    f->hi = hi;
    f->steps = steps;
}

static double value(const sweep_plan *p, size_t run, size_t f)
{
    return strtod(p->values[run * p->n_factors + f], NULL);
}

static void test_grid(atd_ctx *ctx, sweep_spec *spec)
{
    spec->design = SWEEP_GRID;
    spec->n_factors = 2;
    sweep_factor *a = &spec->factors[0];
    memset(a, 0, sizeof *a);
    snprintf(a->key, sizeof a->key, "gearbox.lockup_min_gear");
    char(*vals)[SWEEP_VALUE_LEN] = calloc(3, sizeof *vals);
    snprintf(vals[0], SWEEP_VALUE_LEN, "2");
    snprintf(vals[1], SWEEP_VALUE_LEN, "3");
    snprintf(vals[2], SWEEP_VALUE_LEN, "4");
    a->values = vals;
    a->n_values = 3;
    range_factor(&spec->factors[1], "vehicle.mass_kg", 1300.0, 1700.0, 3);
    sweep_plan p;
    ATD_CHECK_STATUS(sweep_plan_make(ctx, spec, &p), ATD_OK);
    ATD_CHECK(p.n_runs == 9);
    /* The last factor fastest; the range's ends exactly. */
    ATD_CHECK(strcmp(p.values[0], "2") == 0 && strcmp(p.values[1], "1300") == 0);
    ATD_CHECK(strcmp(p.values[2], "2") == 0 && strcmp(p.values[3], "1500") == 0);
    ATD_CHECK(strcmp(p.values[4], "2") == 0 && strcmp(p.values[5], "1700") == 0);
    ATD_CHECK(strcmp(p.values[6], "3") == 0 && strcmp(p.values[7], "1300") == 0);
    ATD_CHECK(strcmp(p.values[16], "4") == 0 && strcmp(p.values[17], "1700") == 0);
    sweep_plan_free(&p);
    free(vals);
    a->values = NULL;
}

static void test_lhs(atd_ctx *ctx, sweep_spec *spec)
{
    enum { N = 50 };
    spec->design = SWEEP_LHS;
    spec->samples = N;
    spec->seed = 11;
    spec->n_factors = 2;
    range_factor(&spec->factors[0], "x1", 0.0, 1.0, 0);
    range_factor(&spec->factors[1], "x2", 10.0, 20.0, 0);
    sweep_plan p, q, r;
    ATD_CHECK_STATUS(sweep_plan_make(ctx, spec, &p), ATD_OK);
    ATD_CHECK_STATUS(sweep_plan_make(ctx, spec, &q), ATD_OK);
    spec->seed = 12;
    ATD_CHECK_STATUS(sweep_plan_make(ctx, spec, &r), ATD_OK);
    ATD_CHECK(p.n_runs == N);
    for (size_t f = 0; f < 2; f++) {
        int seen[N] = {0};
        for (size_t j = 0; j < N; j++) {
            double u = (value(&p, j, f) - spec->factors[f].lo) /
                       (spec->factors[f].hi - spec->factors[f].lo);
            int s = (int)floor(u * N);
            ATD_CHECK(s >= 0 && s < N);
            if (s >= 0 && s < N) {
                seen[s]++;
            }
        }
        int once = 1;
        for (int s = 0; s < N; s++) {
            once = once && seen[s] == 1;
        }
        ATD_CHECK(once);
    }
    ATD_CHECK(memcmp(p.values, q.values, (size_t)N * 2 * sizeof *p.values) == 0);
    ATD_CHECK(memcmp(p.values, r.values, (size_t)N * 2 * sizeof *p.values) != 0);
    sweep_plan_free(&p);
    sweep_plan_free(&q);
    sweep_plan_free(&r);
}

static void test_saltelli(atd_ctx *ctx, sweep_spec *spec)
{
    enum { N = 1024, K = 3 };
    spec->design = SWEEP_SOBOL;
    spec->samples = N;
    spec->seed = 1;
    spec->sensitivity = 1;
    spec->n_factors = K;
    range_factor(&spec->factors[0], "x1", 0.0, 1.0, 0);
    range_factor(&spec->factors[1], "x2", 0.0, 1.0, 0);
    range_factor(&spec->factors[2], "x3", 0.0, 1.0, 0);
    sweep_plan p;
    ATD_CHECK_STATUS(sweep_plan_make(ctx, spec, &p), ATD_OK);
    ATD_CHECK(p.n_runs == (size_t)N * (K + 2) && p.n_base == N);
    int layout = 1;
    for (size_t j = 0; j < N; j++) {
        size_t a = j * (K + 2), b = a + 1;
        for (size_t i = 0; i < K; i++) {
            for (size_t c = 0; c < K; c++) {
                double want = value(&p, c == i ? b : a, c);
                layout = layout && value(&p, a + 2 + i, c) == want;
            }
        }
        /* A and B are two points (the sequence's two halves), not one. */
        int differ = 0;
        for (size_t c = 0; c < K; c++) {
            differ = differ || value(&p, a, c) != value(&p, b, c);
        }
        layout = layout && differ;
    }
    ATD_CHECK(layout);
    double *y = malloc(p.n_runs * sizeof *y);
    for (size_t r = 0; r < p.n_runs; r++) {
        y[r] = value(&p, r, 0) + 2.0 * value(&p, r, 1);
    }
    double s1[K], st[K], var = 0.0;
    ATD_CHECK(sweep_sobol_indices(y, N, K, s1, st, &var) == N);
    static const double exact[K] = {0.2, 0.8, 0.0};
    for (size_t i = 0; i < K; i++) {
        ATD_CHECK_CLOSE(s1[i], exact[i], 0.0, 0.02);
        ATD_CHECK_CLOSE(st[i], exact[i], 0.0, 0.02);
    }
    /* The variance of x1 + 2 x2: 1/12 + 4/12. */
    ATD_CHECK_CLOSE(var, 5.0 / 12.0, 0.03, 0.0);
    /* A failed run leaves its block out. */
    y[7 * (K + 2) + 3] = NAN;
    ATD_CHECK(sweep_sobol_indices(y, N, K, s1, st, &var) == N - 1);
    ATD_CHECK(isfinite(s1[0]) && isfinite(st[1]));
    printf("linear f: S1 %.4f %.4f %.4f, ST %.4f %.4f %.4f (exact 0.2 0.8 0)\n", s1[0], s1[1],
           s1[2], st[0], st[1], st[2]);
    free(y);
    sweep_plan_free(&p);
    const double half_pi = 1.57079632679489661923;
    ATD_CHECK_CLOSE(sweep_ishigami(half_pi, half_pi, 1.0), 8.1, 1e-15, 0.0);
}

int main(void)
{
    atd_ctx *ctx = atd_ctx_create();
    sweep_spec *spec = calloc(1, sizeof *spec);
    snprintf(spec->path, sizeof spec->path, "test.cfg");
    test_grid(ctx, spec);
    test_lhs(ctx, spec);
    test_saltelli(ctx, spec);
    free(spec);
    atd_ctx_destroy(ctx);
    ATD_TEST_END();
}
