/* Batch runs: many variants of one scenario in one process, spread over the cores with
 * OpenMP (src/model/batch.c). Every worker thread has its own atd_ctx; every variant its own
 * copy of the scenario and its own assembly, so nothing mutable is shared. Each variant's run
 * is deterministic and its result is stored at its index, so the results are the same
 * whatever the number of threads (apart from the wall-clock times). */
#ifndef ATDRIVE_BATCH_H
#define ATDRIVE_BATCH_H

#include "atdrive/export.h"

#include <stddef.h>

#include "atdrive/assembly.h"
#include "atdrive/scenario.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Turns s, a copy of the base scenario, into variant i (0 <= i < n): changes parameters,
 *  inputs or solver settings. Returns ATD_OK, or a status that fails that variant. It runs on
 *  worker threads, for several i at once: it may write only to s and read only data that
 *  nothing writes during the batch. The profiles of s share the base's point arrays: replace
 *  a profile by one whose arrays stay valid and unchanged until atd_run_batch returns, never
 *  write into them. */
typedef int (*atd_variant_fn)(void *user, size_t i, atd_scenario *s);

#define ATD_BATCH_MSG_LEN 256

/** The outcome of one variant. */
typedef struct atd_batch_result {
    int status;                      /**< ATD_OK or the status the variant failed with */
    char message[ATD_BATCH_MSG_LEN]; /**< the failure message (truncated), "" on success */
    atd_run_result run;              /**< counters, energy audit, final row, wall time */
} atd_batch_result;

/** Runs variants 0..n-1 of base (variant may be NULL: n copies of base) without output rows,
 *  on `threads` threads (0: OpenMP's default, normally one per core; 1: serial, as without
 *  OpenMP), and fills results[n]. Returns ATD_OK when every variant succeeded; otherwise the
 *  status of the first failing variant, with its index and message on ctx (the other
 *  variants still run and keep their results). */
ATD_API int atd_run_batch(atd_ctx *ctx, const atd_scenario *base, size_t n,
                          atd_variant_fn variant, void *user, int threads,
                          atd_batch_result *results);

/** What a batch calls besides the variant function (atd_run_batch_hooked); each may be NULL. */
typedef struct atd_batch_hooks {
    /** Each output row of variant i, on the thread that runs it (several variants at once:
     *  it may write only to data of variant i); a non-zero return stops that run, as a row
     *  callback of atd_run_scenario does. With it every variant's run has output rows (its
     *  output_interval_s), without it none. */
    int (*row)(void *user, size_t i, double t, const double *y, size_t ny, atd_row_kind kind);
    /** Variant i has finished with *result (stored at results[i] too): called once per
     *  variant, one call at a time (under a lock), in the order the variants finish, which
     *  depends on the schedule: a tool writes its results in index order from here (a
     *  progress line, a row of a table flushed as soon as its predecessors are). */
    void (*done)(void *user, size_t i, const atd_batch_result *result);
    void *user; /**< passed to row and done */
} atd_batch_hooks;

/** atd_run_batch with hooks (NULL: atd_run_batch itself). The results, and what row sees,
 *  do not depend on the number of threads. */
ATD_API int atd_run_batch_hooked(atd_ctx *ctx, const atd_scenario *base, size_t n,
                                 atd_variant_fn variant, void *user, int threads,
                                 const atd_batch_hooks *hooks, atd_batch_result *results);

/** Whether the library was built with OpenMP (batches can run in parallel). */
ATD_API int atd_batch_parallel(void);

#ifdef __cplusplus
}
#endif
#endif
