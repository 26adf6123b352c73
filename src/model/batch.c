/* Batch runs of scenario variants (atdrive/batch.h), parallel with OpenMP when the library is
 * built with it.
 *
 * The loop over variants is shared out dynamically one variant at a time: runs differ in
 * length (a variant that shifts more often takes longer), and a static split would leave one
 * core idle at the end. Each thread creates its own atd_ctx for the messages of its runs;
 * atd_run_scenario builds a fresh assembly per variant. Results are written at the variant's
 * index only, so their order and values do not depend on the schedule. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef _OPENMP
#include <omp.h>
#endif

#include "atdrive/batch.h"
#include "atdrive/status.h"

/* The row callback of variant i: the hook with the variant's index. */
typedef struct variant_rows {
    const atd_batch_hooks *hooks;
    size_t i;
} variant_rows;

static int variant_row(void *user, double t, const double *y, size_t ny, atd_row_kind kind)
{
    const variant_rows *vr = user;
    return vr->hooks->row(vr->hooks->user, vr->i, t, y, ny, kind);
}

/* One variant on the thread's own ctx (NULL when it could not be created). */
static void run_variant(atd_ctx *tctx, const atd_scenario *base, size_t i,
                        atd_variant_fn variant, void *user, const atd_batch_hooks *hooks,
                        atd_batch_result *res)
{
    memset(res, 0, sizeof *res);
    if (tctx == NULL) {
        res->status = ATD_ERR_NOMEM;
        snprintf(res->message, sizeof res->message, "out of memory for the thread's context");
        return;
    }
    atd_ctx_clear(tctx);
    /* The copy on the heap: a scenario holds the tables of a map engine and a table converter
     * inline (atd_scenario is some 180 KB), too much for the stack of a worker thread. */
    atd_scenario *s = malloc(sizeof *s);
    if (s == NULL) {
        res->status = ATD_ERR_NOMEM;
        snprintf(res->message, sizeof res->message, "out of memory for variant %zu", i);
        return;
    }
    *s = *base;
    int rc = variant != NULL ? variant(user, i, s) : ATD_OK;
    if (rc == ATD_OK) {
        variant_rows vr = {hooks, i};
        int rows = hooks != NULL && hooks->row != NULL;
        rc = atd_run_scenario(tctx, s, rows ? variant_row : NULL, rows ? &vr : NULL, &res->run);
    } else if (atd_ctx_status(tctx) == ATD_OK) {
        atd_ctx_error(tctx, rc, "the variant function returned %d", rc);
    }
    free(s);
    res->status = rc;
    if (rc != ATD_OK) {
        snprintf(res->message, sizeof res->message, "%s", atd_ctx_message(tctx));
    }
}

int atd_batch_parallel(void)
{
#ifdef _OPENMP
    return 1;
#else
    return 0;
#endif
}

int atd_run_batch(atd_ctx *ctx, const atd_scenario *base, size_t n, atd_variant_fn variant,
                  void *user, int threads, atd_batch_result *results)
{
    return atd_run_batch_hooked(ctx, base, n, variant, user, threads, NULL, results);
}

int atd_run_batch_hooked(atd_ctx *ctx, const atd_scenario *base, size_t n,
                         atd_variant_fn variant, void *user, int threads,
                         const atd_batch_hooks *hooks, atd_batch_result *results)
{
    if (base == NULL || (n > 0 && results == NULL) || threads < 0) {
        return atd_ctx_error(ctx, ATD_ERR_INVALID,
                             "atd_run_batch: needs a base scenario, results for the %zu variants "
                             "and threads >= 0 (got %d)", n, threads);
    }
    /* OpenMP's loop index is signed. */
    long count = (long)n;
    if ((size_t)count != n || count < 0) {
        return atd_ctx_error(ctx, ATD_ERR_INVALID, "atd_run_batch: %zu variants are too many",
                             n);
    }
#ifdef _OPENMP
    /* The pragma reads nthreads; the static analyser does not see OpenMP clauses. */
    /* NOLINTNEXTLINE(clang-analyzer-deadcode.DeadStores) */
    int nthreads = threads > 0 ? threads : omp_get_max_threads();
#pragma omp parallel num_threads(nthreads)
#endif
    {
        atd_ctx *tctx = atd_ctx_create();
#ifdef _OPENMP
#pragma omp for schedule(dynamic, 1)
#endif
        for (long i = 0; i < count; i++) {
            run_variant(tctx, base, (size_t)i, variant, user, hooks, &results[i]);
            if (hooks != NULL && hooks->done != NULL) {
#ifdef _OPENMP
#pragma omp critical(atd_batch_done)
#endif
                hooks->done(hooks->user, (size_t)i, &results[i]);
            }
        }
        atd_ctx_destroy(tctx);
    }
    for (size_t i = 0; i < n; i++) {
        if (results[i].status != ATD_OK) {
            return atd_ctx_error(ctx, results[i].status, "batch variant %zu of %zu failed: %s", i,
                                 n, results[i].message);
        }
    }
    return ATD_OK;
}
