/* Driving a model (atdrive/model.h) through time with SUNDIALS CVODE (BDF, direct linear
 * solver, root finding for state events, stop times for time events). Output rows go to a
 * callback: one per output interval plus one before and one after each event. */
#ifndef ATDRIVE_SOLVER_H
#define ATDRIVE_SOLVER_H

#include "atdrive/export.h"

#include <signal.h>
#include <stddef.h>

#include "atdrive/context.h"
#include "atdrive/model.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Numerical kernels under CVODE. */
typedef enum atd_cvode_kernels {
    ATD_CVODE_TUNED = 0, /**< the library's own: vector arithmetic compiled with the library,
                              the model's Jacobian when it has one, and a direct solver that
                              factors only the coupled block of the Newton matrix (identity
                              rows and columns from frozen coordinates and accumulators are
                              split off exactly); the default */
    ATD_CVODE_STOCK = 1  /**< SUNDIALS' own: serial vector operations, difference-quotient
                              Jacobian, dense LU of the whole matrix (the reference the
                              benchmark compares with) */
} atd_cvode_kernels;

/** Solver settings. atd_solver_opts_default fills them. */
typedef struct atd_solver_opts {
    double rtol;              /**< relative tolerance [-], > 0; default 1e-8 */
    double atol;              /**< absolute tolerance, scaled per state by x_nominal [-];
                                   default 1e-8 */
    double max_step_s;        /**< largest step [s], > 0 (0: no limit); default 0 */
    double initial_step_s;    /**< first step [s] (0: solver's choice); default 0 */
    long max_num_steps;       /**< steps allowed between two outputs; default 100000 */
    int max_order;            /**< BDF order 1..5; default 5 */
    int max_events_per_instant; /**< event iterations allowed at one instant; default 50 */
    long max_events;          /**< events allowed in a run (0: no limit); default 1000000 */
    atd_cvode_kernels kernels; /**< numerical kernels; default ATD_CVODE_TUNED */
    const volatile sig_atomic_t *cancel; /**< when non-NULL and *cancel != 0 the run stops with
                                     ATD_ERR_INTERRUPTED; may be set from a signal handler */
} atd_solver_opts;

/** Counters of one run. */
typedef struct atd_solver_stats {
    long steps;            /**< internal steps */
    long rhs_evals;        /**< right-hand-side evaluations (incl. Jacobian difference quotients) */
    long jac_evals;        /**< Jacobian evaluations */
    long root_evals;       /**< event indicator evaluations */
    long error_test_fails; /**< local error test failures */
    long nonlin_fails;     /**< nonlinear convergence failures */
    long state_events;     /**< located state events (root instants) */
    long time_events;      /**< time events */
    long reinits;          /**< solver restarts after a discrete update changed x or modes */
    long rows;             /**< output rows delivered */
    long nonlin_iters;     /**< Newton iterations (each one linear solve) */
    long lin_setups;       /**< Newton matrix setups (each one factorisation) */
} atd_solver_stats;

/** Receives each output row y[ny] at time t. A non-zero return stops the run with that
 *  status (the callback should record its message on the ctx). */
typedef int (*atd_row_fn)(void *user, double t, const double *y, size_t ny, atd_row_kind kind);

ATD_API void atd_solver_opts_default(atd_solver_opts *o);

/** Integrates model from t0 to t_end starting at x (length nx, overwritten with the final
 *  state). Performs the initial event iteration, emits a row at t0, every output_interval_s
 *  and at every event, and a final row at t_end. stats may be NULL. On failure the ctx names
 *  the time, the mode and the state. */
ATD_API int atd_simulate(atd_ctx *ctx, const atd_model *model, double t0, double t_end,
                 double output_interval_s, double *x, const atd_solver_opts *opts,
                 atd_row_fn row, void *user, atd_solver_stats *stats);

#ifdef __cplusplus
}
#endif
#endif
