/* Batch runs (atdrive/batch.h): variants of the paper's engine-braking scenario with
 * different vehicle masses and throttle angles give the same results on one thread and on
 * two (everything but the wall-clock time compared bit for bit), the same as single runs of
 * the variants, and a failing variant is reported by index without stopping the others. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "atdrive/batch.h"
#include "atdrive/io.h"
#include "atdrive/scenario.h"
#include "atdrive/status.h"
#include "test_util.h"

#define N_VARIANTS 12
#define FAILING 7

/* Read-only during a batch: one throttle profile per variant (the base profile's times with
 * the held angle changed), prepared before it starts. */
typedef struct variants {
    double t_s[N_VARIANTS][8];
    double angle_deg[N_VARIANTS][8];
    size_t n_points;
    int fail_one;
} variants;

static int make_variant(void *user, size_t i, atd_scenario *s)
{
    /* Not const: the profile points into v's arrays (it never writes through them). */
    variants *v = user;
    if (v->fail_one && i == FAILING) {
        return ATD_ERR_RANGE;
    }
    s->vehicle.mass_kg *= 0.93 + 0.0137 * (double)i;
    s->driveline.throttle_deg.n = v->n_points;
    s->driveline.throttle_deg.t_s = v->t_s[i];
    s->driveline.throttle_deg.value = v->angle_deg[i];
    return ATD_OK;
}

/* Everything of a run result but its wall time. */
/* The n doubles of a and b are the same bit for bit. */
static int same_bits(const double *a, const double *b, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        uint64_t x, y;
        memcpy(&x, &a[i], sizeof x);
        memcpy(&y, &b[i], sizeof y);
        if (x != y) {
            return 0;
        }
    }
    return 1;
}

static int same_result(const atd_batch_result *a, const atd_batch_result *b)
{
    atd_run_result ra = a->run, rb = b->run;
    ra.wall_s = rb.wall_s = 0.0;
    return a->status == b->status && strcmp(a->message, b->message) == 0 &&
           memcmp(&ra.stats, &rb.stats, sizeof ra.stats) == 0 &&
           same_bits(ra.final_row, rb.final_row, 64) && ra.ny == rb.ny &&
           ra.audit.residual_J == rb.audit.residual_J && ra.audit.input_J == rb.audit.input_J &&
           ra.t_end_s == rb.t_end_s;
}

/* The hooks: each variant's rows counted and its last row kept, from the worker threads;
 * done once per variant. */
typedef struct hooked {
    long rows[N_VARIANTS];
    double last[N_VARIANTS][64];
    int done[N_VARIANTS];
    int calls;
} hooked;

static int count_row(void *user, size_t i, double t, const double *y, size_t ny,
                     atd_row_kind kind)
{
    (void)t;
    (void)kind;
    hooked *h = user;
    h->rows[i]++;
    memcpy(h->last[i], y, (ny < 64 ? ny : 64) * sizeof *y);
    return 0;
}

static void count_done(void *user, size_t i, const atd_batch_result *r)
{
    hooked *h = user;
    h->done[i] += r->status == ATD_OK;
    h->calls++;
}

static void test_hooks(atd_ctx *ctx, const atd_scenario *base, variants *v,
                       const atd_batch_result *one)
{
    atd_batch_result *res = calloc(N_VARIANTS, sizeof *res);
    hooked *h1 = calloc(1, sizeof *h1), *h2 = calloc(1, sizeof *h2);
    atd_batch_hooks k1 = {count_row, count_done, h1}, k2 = {count_row, count_done, h2};
    ATD_CHECK_STATUS(atd_run_batch_hooked(ctx, base, N_VARIANTS, make_variant, v, 1, &k1, res),
                     ATD_OK);
    ATD_CHECK_STATUS(atd_run_batch_hooked(ctx, base, N_VARIANTS, make_variant, v, 2, &k2, res),
                     ATD_OK);
    ATD_CHECK(h1->calls == N_VARIANTS && h2->calls == N_VARIANTS);
    for (size_t i = 0; i < N_VARIANTS; i++) {
        ATD_CHECK(h1->done[i] == 1 && h2->done[i] == 1);
        /* Every row came to the hook; the rows and the last one do not depend on the threads,
         * and the last is the run's final row. */
        ATD_CHECK(h1->rows[i] > 100 && h1->rows[i] == (long)res[i].run.stats.rows);
        ATD_CHECK(h1->rows[i] == h2->rows[i]);
        ATD_CHECK(same_bits(h1->last[i], h2->last[i], 64));
        ATD_CHECK(same_bits(h1->last[i], res[i].run.final_row, res[i].run.ny));
        ATD_CHECK(res[i].run.final_row[0] == one[i].run.final_row[0]);
    }
    free(h1);
    free(h2);
    free(res);
}

int main(void)
{
    atd_ctx *ctx = atd_ctx_create();
    atd_scenario *base = atd_scenario_load(ctx, ATD_SOURCE_DIR "/scenarios/fig11_engine_braking.cfg");
    if (ctx == NULL || base == NULL) {
        fprintf(stderr, "%s\n", ctx ? atd_ctx_message(ctx) : "no context");
        return 1;
    }
    /* A shorter run keeps the test quick; the engine braking after 24 s is still in it. */
    base->duration_s = 30.0;
    variants *v = calloc(1, sizeof *v);
    const atd_profile *thr = &base->driveline.throttle_deg;
    ATD_CHECK(thr->n >= 2 && thr->n <= 8);
    v->n_points = thr->n;
    for (size_t i = 0; i < N_VARIANTS; i++) {
        for (size_t k = 0; k < thr->n; k++) {
            v->t_s[i][k] = thr->t_s[k];
            /* Scale the open-throttle angles: 12.1 .. 17.6 deg instead of 15. */
            v->angle_deg[i][k] = thr->value[k] * (0.8066 + 0.0333 * (double)i);
        }
    }

    atd_batch_result *one = calloc(N_VARIANTS, sizeof *one);
    atd_batch_result *two = calloc(N_VARIANTS, sizeof *two);
    ATD_CHECK_STATUS(atd_run_batch(ctx, base, N_VARIANTS, make_variant, v, 1, one), ATD_OK);
    ATD_CHECK_STATUS(atd_run_batch(ctx, base, N_VARIANTS, make_variant, v, 2, two), ATD_OK);
    int all_same = 1;
    for (size_t i = 0; i < N_VARIANTS; i++) {
        ATD_CHECK(one[i].status == ATD_OK);
        ATD_CHECK(one[i].run.stats.steps > 0 && one[i].run.ny > 0);
        all_same = all_same && same_result(&one[i], &two[i]);
    }
    ATD_CHECK(all_same);
    /* The variants differ: heavier cars are slower at the end. */
    ATD_CHECK(one[0].run.final_row[0] == base->duration_s);
    ATD_CHECK(!same_bits(one[0].run.final_row, one[1].run.final_row, 64));

    /* A variant run on its own gives the batch's result. */
    atd_scenario s3 = *base;
    ATD_CHECK_STATUS(make_variant(v, 3, &s3), ATD_OK);
    atd_batch_result single;
    memset(&single, 0, sizeof single);
    single.status = atd_run_scenario(ctx, &s3, NULL, NULL, &single.run);
    ATD_CHECK(single.status == ATD_OK && same_result(&single, &one[3]));

    /* A failing variant: its status and index come back, the others still ran. */
    v->fail_one = 1;
    ATD_CHECK_STATUS(atd_run_batch(ctx, base, N_VARIANTS, make_variant, v, 0, two),
                     ATD_ERR_RANGE);
    ATD_CHECK(strstr(atd_ctx_message(ctx), "variant 7 of 12") != NULL);
    ATD_CHECK(two[FAILING].status == ATD_ERR_RANGE && two[FAILING].message[0] != '\0');
    for (size_t i = 0; i < N_VARIANTS; i++) {
        if (i != FAILING) {
            ATD_CHECK(same_result(&one[i], &two[i]));
        }
    }

    v->fail_one = 0;
    test_hooks(ctx, base, v, one);

    /* Bad arguments; an empty batch. */
    ATD_CHECK_STATUS(atd_run_batch(ctx, NULL, 1, NULL, NULL, 1, one), ATD_ERR_INVALID);
    ATD_CHECK_STATUS(atd_run_batch(ctx, base, 1, NULL, NULL, -1, one), ATD_ERR_INVALID);
    ATD_CHECK_STATUS(atd_run_batch(ctx, base, 1, NULL, NULL, 1, NULL), ATD_ERR_INVALID);
    ATD_CHECK_STATUS(atd_run_batch(ctx, base, 0, NULL, NULL, 0, NULL), ATD_OK);
    printf("batch of %d variants: identical on 1 and 2 threads; built %s OpenMP\n", N_VARIANTS,
           atd_batch_parallel() ? "with" : "without");

    free(one);
    free(two);
    free(v);
    atd_scenario_destroy(base);
    atd_ctx_destroy(ctx);
    ATD_TEST_END();
}
