/* Driving an atd_model (atdrive/model.h) through time with SUNDIALS CVODE: BDF, a dense
 * direct linear solver with CVODE's difference-quotient Jacobian, root finding for state
 * events and stop times for time events. This is the only file that includes SUNDIALS.
 *
 * Event-handling algorithm
 * ------------------------
 * 1. Initial event iteration: event_update(t0, x, roots = NULL) settles the modes and may
 *    change x; then CVODE is initialised at (t0, x) and a SAMPLE row is emitted at t0.
 * 2. Each pass of the main loop asks the model for its next time event te (> t; events
 *    after t_end are ignored), sets CVODE's stop time to min(te, t_end) and integrates in
 *    CV_NORMAL mode towards target = min(t_out, stop time), where t_out = t0 + k*dt is the
 *    next output time (computed from k, never accumulated; the last one is exactly t_end).
 *    When the target lies within the same instant as t (ATD_CV_SAME_INSTANT_REL) nothing is
 *    integrated: CVODE refuses such short intervals and the state cannot change anyway.
 *    CVODE steps beyond an output time and interpolates; if the model announces a time
 *    event inside a step already taken, CVODE is restarted at t so that it can stop there.
 * 3. CV_ROOT_RETURN at t_r: CVODE's root information (+1 upward, -1 downward) goes to
 *    event_update. A PRE_EVENT row is emitted before the update and a POST_EVENT row after
 *    it. When the time event te falls in the same instant, it is handled in the same pass
 *    (event_update(roots) then event_update(NULL), both at max(t_r, te)), so it is never
 *    handled twice. CVODE sets its time to the stop time before it checks for roots, so a
 *    crossing exactly at te comes back as a root, not lost in the restart that follows.
 * 4. Reaching te: PRE row, event_update(NULL), POST row. Reaching t_out: SAMPLE row (after
 *    the event rows when both fall on one instant, so the sample shows the new modes).
 * 5. After every event CVODE is restarted with CVodeReInit at the event time and the
 *    possibly changed x: a mode change makes the right-hand side discontinuous, so the
 *    Nordsieck history must not be carried across it, even when x itself did not change.
 * 6. Re-detection: after CVodeReInit CVODE evaluates the indicators at the restart time and
 *    deactivates those that are exactly zero until they move away from zero. A model that
 *    places x exactly on the switching surface at an event (a clutch that locks sets the
 *    slip to 0) is therefore not woken again at the same instant. An indicator left a hair
 *    beyond zero may fire again within a few round-off units; every event update at one
 *    instant (|dt| <= ATD_CV_SAME_INSTANT_REL * max(1, |t|), measured from the previous
 *    update) counts towards max_events_per_instant, so a model that keeps toggling its mode
 *    (chattering) ends the run with ATD_ERR_EVENTS instead of looping; max_events bounds
 *    the whole run (Zeno behaviour).
 * 7. CVODE's counters restart at CVodeReInit; they are added to the run's statistics
 *    before every restart and at the end.
 *
 * Errors: CVODE's messages go to a handler that keeps them in the run instead of printing;
 * a failing run reports the CVODE flag name, CVODE's message, the callback that failed, the
 * time, the model's mode and the named state vector. On failure x holds the state at the
 * time reached. A NULL row callback is allowed when only the final state is wanted. */
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>

#include "atdrive/solver.h"
#include "atdrive/status.h"

/* Two times belong to one instant when they differ by at most this fraction of
 * max(1 s, |t|). It is far above CVODE's root-location round-off (about 100 units of
 * round-off of t) and far below any physical time scale of a driveline. */
#define ATD_CV_SAME_INSTANT_REL 1e-12

/* Buffer sizes of the pieces of an error message. */
#define ATD_CV_MSG_LEN 512
#define ATD_CV_PART_LEN 1024

typedef struct atd_cv_run {
    const atd_model *model;
    atd_ctx *ctx;
    atd_solver_opts opts;
    atd_row_fn row;
    void *user;

    /* SUNDIALS objects, created once per run and reused through CVodeReInit. */
    SUNContext sunctx;
    N_Vector xv;     /* wraps the caller's x: CVODE writes each result straight into it */
    N_Vector abstol; /* atol * x_nominal */
    SUNMatrix jac;
    SUNLinearSolver ls;
    void *mem;

    double *y;  /* ny outputs */
    int *roots; /* ng root flags */

    /* The last failure a callback reported to CVODE during the current CVode call. */
    const char *cb_name; /* "derivatives" or "event_indicators", NULL when none */
    int cb_status;
    double cb_t;
    size_t cb_index; /* component that was not finite, or SIZE_MAX */

    char cv_msg[ATD_CV_MSG_LEN]; /* CVODE's last error message */

    double t_instant; /* time of the last event update */
    int n_instant;    /* event updates in the current instant */
    long n_events;    /* events of the run */

    atd_solver_stats stats;
} atd_cv_run;

#if defined(__GNUC__)
#define ATD_CV_PRINTF(fmt_index, first_arg) __attribute__((format(printf, fmt_index, first_arg)))
#else
#define ATD_CV_PRINTF(fmt_index, first_arg)
#endif

static double same_instant_tol(double t)
{
    return ATD_CV_SAME_INSTANT_REL * fmax(1.0, fabs(t));
}

static double output_time(double t0, double t_end, double dt, long k)
{
    double t = t0 + (double)k * dt;
    return (t_end - t <= same_instant_tol(t_end)) ? t_end : t;
}

/* ---- messages ------------------------------------------------------------------------- */

static void describe_mode(const atd_cv_run *r, char *buf, size_t len)
{
    buf[0] = '\0';
    if (r->model->ops->describe_mode != NULL) {
        r->model->ops->describe_mode(r->model->self, buf, len);
        buf[len - 1] = '\0';
    }
    if (buf[0] == '\0') {
        snprintf(buf, len, "not described");
    }
}

static void describe_state(const atd_cv_run *r, char *buf, size_t len)
{
    const atd_model *m = r->model;
    const double *x = N_VGetArrayPointer(r->xv);
    size_t used = 0;
    buf[0] = '\0';
    for (size_t i = 0; i < m->nx && used < len; i++) {
        const char *sep = i > 0 ? ", " : "";
        int n = (m->state_names != NULL && m->state_names[i] != NULL)
                    ? snprintf(buf + used, len - used, "%s%s = %.9g", sep, m->state_names[i], x[i])
                    : snprintf(buf + used, len - used, "%sx[%zu] = %.9g", sep, i, x[i]);
        if (n < 0) {
            break;
        }
        used += (size_t)n;
    }
}

static void describe_roots(const atd_cv_run *r, const int *roots, int time_event, char *buf,
                           size_t len)
{
    size_t used = 0;
    buf[0] = '\0';
    if (time_event) {
        int n = snprintf(buf, len, "time event");
        used = n > 0 ? (size_t)n : 0;
    }
    for (size_t i = 0; roots != NULL && i < r->model->ng && used < len; i++) {
        if (roots[i] != 0) {
            int n = snprintf(buf + used, len - used, "%sg[%zu] %s", used ? ", " : "", i,
                             roots[i] > 0 ? "upward" : "downward");
            if (n < 0) {
                break;
            }
            used += (size_t)n;
        }
    }
    if (buf[0] == '\0') {
        snprintf(buf, len, "none");
    }
}

/* Records a failure on the run's ctx: what went wrong, then the time, the mode and the
 * state. With prefer_model, a status the model left on its own ctx wins, and the model's
 * message leads. */
static int fail(atd_cv_run *r, int status, int prefer_model, double t, const char *fmt, ...)
    ATD_CV_PRINTF(5, 6);

static int fail(atd_cv_run *r, int status, int prefer_model, double t, const char *fmt, ...)
{
    char what[ATD_CV_PART_LEN];
    char model_msg[ATD_CV_PART_LEN];
    char mode[ATD_CV_MSG_LEN];
    char state[ATD_CV_PART_LEN];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(what, sizeof what, fmt, ap);
    va_end(ap);
    model_msg[0] = '\0';
    if (prefer_model && r->model->ctx != NULL && atd_ctx_status(r->model->ctx) != ATD_OK) {
        status = atd_ctx_status(r->model->ctx);
        snprintf(model_msg, sizeof model_msg, "%s; ", atd_ctx_message(r->model->ctx));
    }
    describe_mode(r, mode, sizeof mode);
    describe_state(r, state, sizeof state);
    return atd_ctx_error(r->ctx, status, "%s%s [t = %.12g s; mode: %s; state: %s]", model_msg,
                         what, t, mode, state);
}

/* A failed CVode call: flag name, CVODE's message and the callback failure behind it. */
static int fail_cvode(atd_cv_run *r, const char *function, int flag, double t)
{
    char flag_name[64];
    char cause[ATD_CV_MSG_LEN];
    char *name = CVodeGetReturnFlagName(flag);
    snprintf(flag_name, sizeof flag_name, "%s", name != NULL ? name : "unknown flag");
    free(name);
    cause[0] = '\0';
    int fatal_callback = 0;
    if (r->cb_name != NULL) {
        if (r->cb_index != SIZE_MAX) {
            const char *const *names = r->model->state_names;
            if (strcmp(r->cb_name, "derivatives") == 0 && names != NULL &&
                names[r->cb_index] != NULL) {
                snprintf(cause, sizeof cause, "; %s gave a non-finite value for d(%s)/dt at t = %.12g s",
                         r->cb_name, names[r->cb_index], r->cb_t);
            } else {
                snprintf(cause, sizeof cause, "; %s gave a non-finite value in component %zu at t = %.12g s",
                         r->cb_name, r->cb_index, r->cb_t);
            }
        } else {
            snprintf(cause, sizeof cause, "; model %s returned %d at t = %.12g s", r->cb_name,
                     r->cb_status, r->cb_t);
        }
        fatal_callback = r->cb_status < 0;
    }
    return fail(r, ATD_ERR_SOLVER, fatal_callback, t, "CVODE %s failed with %s (%s)%s", function,
                flag_name, r->cv_msg[0] != '\0' ? r->cv_msg : "no message", cause);
}

/* ---- CVODE callbacks -------------------------------------------------------------------- */

static void cv_error_handler(int error_code, const char *module, const char *function,
                             char *msg, void *data)
{
    atd_cv_run *r = data;
    (void)module;
    /* Warnings (t + h == t, inactive roots) are not failures; when they lead to one, CVODE
     * reports an error as well. */
    if (error_code == CV_WARNING) {
        return;
    }
    snprintf(r->cv_msg, sizeof r->cv_msg, "%s: %s", function, msg);
}

static void note_callback_failure(atd_cv_run *r, const char *name, int status, double t,
                                  size_t index)
{
    r->cb_name = name;
    r->cb_status = status;
    r->cb_t = t;
    r->cb_index = index;
}

static int cv_rhs(sunrealtype t, N_Vector y, N_Vector ydot, void *data)
{
    atd_cv_run *r = data;
    const atd_model *m = r->model;
    double *dxdt = N_VGetArrayPointer(ydot);
    int rc = m->ops->derivatives(m->self, t, N_VGetArrayPointer(y), dxdt);
    if (rc != 0) {
        note_callback_failure(r, "derivatives", rc, t, SIZE_MAX);
        return rc;
    }
    /* A non-finite derivative is treated as recoverable: CVODE retries with a smaller step,
     * which is what a state running into a singularity needs. */
    for (size_t i = 0; i < m->nx; i++) {
        if (!isfinite(dxdt[i])) {
            note_callback_failure(r, "derivatives", 1, t, i);
            return 1;
        }
    }
    return 0;
}

static int cv_roots(sunrealtype t, N_Vector y, sunrealtype *g, void *data)
{
    atd_cv_run *r = data;
    const atd_model *m = r->model;
    int rc = m->ops->event_indicators(m->self, t, N_VGetArrayPointer(y), g);
    if (rc != 0) {
        note_callback_failure(r, "event_indicators", rc, t, SIZE_MAX);
        return rc;
    }
    for (size_t i = 0; i < m->ng; i++) {
        if (!isfinite(g[i])) {
            note_callback_failure(r, "event_indicators", -1, t, i);
            return -1;
        }
    }
    return 0;
}

/* ---- run steps -------------------------------------------------------------------------- */

static int emit(atd_cv_run *r, double t, atd_row_kind kind)
{
    const atd_model *m = r->model;
    if (r->row == NULL) {
        return ATD_OK;
    }
    if (m->ny > 0) {
        int rc = m->ops->outputs(m->self, t, N_VGetArrayPointer(r->xv), r->y);
        if (rc != 0) {
            return fail(r, ATD_ERR_MODEL, 1, t, "model outputs returned %d", rc);
        }
    }
    r->stats.rows++;
    int rc = r->row(r->user, t, r->y, m->ny, kind);
    if (rc != 0) {
        if (atd_ctx_status(r->ctx) == ATD_OK) {
            atd_ctx_error(r->ctx, rc, "output row callback returned %d at t = %.12g s", rc, t);
        }
        return rc;
    }
    return ATD_OK;
}

/* Adds CVODE's counters of the current segment to the run's statistics. The linear
 * solver's counters are only reset by the first CVode call after a (re)initialisation;
 * a segment without RHS evaluations has not been started and contributes nothing. */
static void absorb_counters(atd_cv_run *r)
{
    long nfe = 0, v = 0;
    if (CVodeGetNumRhsEvals(r->mem, &nfe) != CV_SUCCESS || nfe == 0) {
        return;
    }
    r->stats.rhs_evals += nfe;
    if (CVodeGetNumLinRhsEvals(r->mem, &v) == CV_SUCCESS) {
        r->stats.rhs_evals += v;
    }
    if (CVodeGetNumSteps(r->mem, &v) == CV_SUCCESS) {
        r->stats.steps += v;
    }
    if (CVodeGetNumJacEvals(r->mem, &v) == CV_SUCCESS) {
        r->stats.jac_evals += v;
    }
    if (CVodeGetNumGEvals(r->mem, &v) == CV_SUCCESS) {
        r->stats.root_evals += v;
    }
    if (CVodeGetNumErrTestFails(r->mem, &v) == CV_SUCCESS) {
        r->stats.error_test_fails += v;
    }
    if (CVodeGetNumNonlinSolvConvFails(r->mem, &v) == CV_SUCCESS) {
        r->stats.nonlin_fails += v;
    }
}

static int reinit(atd_cv_run *r, double t)
{
    absorb_counters(r);
    int flag = CVodeReInit(r->mem, t, r->xv);
    if (flag != CV_SUCCESS) {
        return fail_cvode(r, "CVodeReInit", flag, t);
    }
    r->stats.reinits++;
    return ATD_OK;
}

static int check_state_finite(atd_cv_run *r, double t, const char *after)
{
    const double *x = N_VGetArrayPointer(r->xv);
    for (size_t i = 0; i < r->model->nx; i++) {
        if (!isfinite(x[i])) {
            const char *name = r->model->state_names != NULL ? r->model->state_names[i] : NULL;
            return fail(r, ATD_ERR_MODEL, 0, t, "%s left state %zu (%s) non-finite", after, i,
                        name != NULL ? name : "unnamed");
        }
    }
    return ATD_OK;
}

/* One event update at t: the chattering guard, then the model's update. */
static int update(atd_cv_run *r, double t, const int *roots)
{
    const atd_model *m = r->model;
    if (r->n_instant > 0 && fabs(t - r->t_instant) <= same_instant_tol(t)) {
        r->n_instant++;
    } else {
        r->n_instant = 1;
    }
    r->t_instant = t;
    if (r->n_instant > r->opts.max_events_per_instant) {
        char fired[ATD_CV_MSG_LEN];
        describe_roots(r, roots, roots == NULL, fired, sizeof fired);
        return fail(r, ATD_ERR_EVENTS, 0, t,
                    "more than max_events_per_instant = %d event updates at one instant "
                    "(the model chatters; indicators that fired: %s)",
                    r->opts.max_events_per_instant, fired);
    }
    int changed = 0;
    int rc = m->ops->event_update(m->self, t, N_VGetArrayPointer(r->xv), roots, &changed);
    if (rc != 0) {
        return fail(r, ATD_ERR_MODEL, 1, t, "model event_update returned %d", rc);
    }
    return check_state_finite(r, t, "event_update");
}

/* An event instant: roots (may be NULL) and/or a time event, each with its own update,
 * between a PRE and a POST row; then CVODE restarts at t. */
static int handle_event(atd_cv_run *r, double t, const int *roots, int time_event)
{
    long n = (roots != NULL) + (time_event != 0);
    r->n_events += n;
    if (r->opts.max_events > 0 && r->n_events > r->opts.max_events) {
        char fired[ATD_CV_MSG_LEN];
        describe_roots(r, roots, time_event, fired, sizeof fired);
        return fail(r, ATD_ERR_EVENTS, 0, t,
                    "more than max_events = %ld events in the run (last: %s)",
                    r->opts.max_events, fired);
    }
    int status = emit(r, t, ATD_ROW_PRE_EVENT);
    if (status == ATD_OK && roots != NULL) {
        r->stats.state_events++;
        status = update(r, t, roots);
    }
    if (status == ATD_OK && time_event) {
        r->stats.time_events++;
        status = update(r, t, NULL);
    }
    if (status == ATD_OK) {
        status = emit(r, t, ATD_ROW_POST_EVENT);
    }
    if (status == ATD_OK) {
        status = reinit(r, t);
    }
    return status;
}

/* Integrates from t towards target with stop time tstop; *tret and *flag get CVODE's
 * answer. */
static int advance(atd_cv_run *r, double t, double target, double tstop, double *tret,
                   int *flag)
{
    /* CVODE may already have stepped beyond t (it interpolates outputs). If the model
     * announced a time event inside that step, CVODE cannot go back: restart at t, where x
     * holds the interpolated state. */
    double tn = t;
    if (CVodeGetCurrentTime(r->mem, &tn) == CV_SUCCESS && tn > tstop) {
        int status = reinit(r, t);
        if (status != ATD_OK) {
            return status;
        }
    }
    int rc = CVodeSetStopTime(r->mem, tstop);
    if (rc != CV_SUCCESS) {
        return fail_cvode(r, "CVodeSetStopTime", rc, t);
    }
    r->cb_name = NULL;
    r->cv_msg[0] = '\0';
    *tret = t;
    *flag = CVode(r->mem, target, r->xv, tret, CV_NORMAL);
    if (*flag < 0) {
        return fail_cvode(r, "CVode", *flag, *tret);
    }
    return ATD_OK;
}

static int integrate(atd_cv_run *r, double t0, double t_end, double dt)
{
    const atd_model *m = r->model;
    int status = update(r, t0, NULL);
    if (status != ATD_OK) {
        return status;
    }
    int flag = CVodeInit(r->mem, cv_rhs, t0, r->xv);
    if (flag != CV_SUCCESS) {
        return fail_cvode(r, "CVodeInit", flag, t0);
    }
    const char *step = "CVodeSVtolerances";
    flag = CVodeSVtolerances(r->mem, r->opts.rtol, r->abstol);
    if (flag == CV_SUCCESS) {
        step = "CVodeSetUserData";
        flag = CVodeSetUserData(r->mem, r);
    }
    if (flag == CV_SUCCESS) {
        step = "CVodeSetMaxNumSteps";
        flag = CVodeSetMaxNumSteps(r->mem, r->opts.max_num_steps);
    }
    if (flag == CV_SUCCESS) {
        step = "CVodeSetMaxOrd";
        flag = CVodeSetMaxOrd(r->mem, r->opts.max_order);
    }
    if (flag == CV_SUCCESS && r->opts.max_step_s > 0.0) {
        step = "CVodeSetMaxStep";
        flag = CVodeSetMaxStep(r->mem, r->opts.max_step_s);
    }
    if (flag == CV_SUCCESS && r->opts.initial_step_s > 0.0) {
        step = "CVodeSetInitStep";
        flag = CVodeSetInitStep(r->mem, r->opts.initial_step_s);
    }
    if (flag == CV_SUCCESS) {
        step = "CVodeSetLinearSolver";
        flag = CVodeSetLinearSolver(r->mem, r->ls, r->jac);
    }
    if (flag == CV_SUCCESS && m->ng > 0) {
        step = "CVodeRootInit";
        flag = CVodeRootInit(r->mem, (int)m->ng, cv_roots);
        /* Indicators that sit exactly at zero after an event are expected (a locked clutch
         * has zero slip); CVODE masks them and need not warn. */
        if (flag == CV_SUCCESS) {
            flag = CVodeSetNoInactiveRootWarn(r->mem);
        }
    }
    if (flag != CV_SUCCESS) {
        return fail_cvode(r, step, flag, t0);
    }

    status = emit(r, t0, ATD_ROW_SAMPLE);
    if (status != ATD_OK || t_end == t0) {
        return status;
    }

    double t = t0;
    long k = 1;
    double t_out = output_time(t0, t_end, dt, k);
    for (;;) {
        if (r->opts.cancel != NULL && *r->opts.cancel != 0) {
            return fail(r, ATD_ERR_INTERRUPTED, 0, t, "run interrupted by the cancel flag");
        }
        double te = m->ops->next_time_event != NULL ? m->ops->next_time_event(m->self, t)
                                                     : INFINITY;
        if (!(te > t)) {
            return fail(r, ATD_ERR_MODEL, 0, t,
                        "model next_time_event returned %.17g, not a time after t", te);
        }
        if (te > t_end) {
            te = INFINITY;
        }
        double tstop = fmin(te, t_end);
        double target = fmin(t_out, tstop);
        flag = CV_SUCCESS;
        if (target - t > same_instant_tol(t)) {
            double tret = t;
            status = advance(r, t, target, tstop, &tret, &flag);
            if (status != ATD_OK) {
                return status;
            }
            if (flag == CV_ROOT_RETURN) {
                flag = CVodeGetRootInfo(r->mem, r->roots);
                if (flag != CV_SUCCESS) {
                    return fail_cvode(r, "CVodeGetRootInfo", flag, tret);
                }
                int with_time = te - tret <= same_instant_tol(tret);
                t = with_time ? fmax(tret, te) : tret;
                status = handle_event(r, t, r->roots, with_time);
                if (status != ATD_OK) {
                    return status;
                }
                continue;
            }
            t = tret;
        } else {
            /* The target is this instant: nothing to integrate. */
            t = fmax(t, target);
        }
        if (te - t <= same_instant_tol(t)) {
            t = fmax(t, te);
            status = handle_event(r, t, NULL, 1);
            if (status != ATD_OK) {
                return status;
            }
        }
        if (t_out - t <= same_instant_tol(t)) {
            t = fmax(t, t_out);
            status = emit(r, t, ATD_ROW_SAMPLE);
            if (status != ATD_OK || t_out >= t_end) {
                return status;
            }
            t_out = output_time(t0, t_end, dt, ++k);
        }
    }
}

/* ---- setup and arguments ---------------------------------------------------------------- */

static int create_workspace(atd_cv_run *r, double *x)
{
    const atd_model *m = r->model;
    sunindextype nx = (sunindextype)m->nx;
    if (SUNContext_Create(NULL, &r->sunctx) != 0) {
        r->sunctx = NULL;
        return atd_ctx_error(r->ctx, ATD_ERR_NOMEM, "cannot create the SUNDIALS context");
    }
    r->xv = N_VMake_Serial(nx, x, r->sunctx);
    r->abstol = N_VNew_Serial(nx, r->sunctx);
    r->y = malloc((m->ny > 0 ? m->ny : 1) * sizeof *r->y);
    r->roots = malloc((m->ng > 0 ? m->ng : 1) * sizeof *r->roots);
    if (r->xv != NULL && r->abstol != NULL) {
        r->jac = SUNDenseMatrix(nx, nx, r->sunctx);
    }
    if (r->jac != NULL) {
        r->ls = SUNLinSol_Dense(r->xv, r->jac, r->sunctx);
    }
    r->mem = CVodeCreate(CV_BDF, r->sunctx);
    if (r->xv == NULL || r->abstol == NULL || r->y == NULL || r->roots == NULL ||
        r->jac == NULL || r->ls == NULL || r->mem == NULL) {
        return atd_ctx_error(r->ctx, ATD_ERR_NOMEM,
                             "cannot allocate the CVODE workspace for %zu states", m->nx);
    }
    CVodeSetErrHandlerFn(r->mem, cv_error_handler, r);
    double *abstol = N_VGetArrayPointer(r->abstol);
    for (size_t i = 0; i < m->nx; i++) {
        abstol[i] = r->opts.atol * (m->x_nominal != NULL ? m->x_nominal[i] : 1.0);
    }
    return ATD_OK;
}

static void destroy_workspace(atd_cv_run *r)
{
    if (r->mem != NULL) {
        CVodeFree(&r->mem);
    }
    if (r->ls != NULL) {
        SUNLinSolFree(r->ls);
    }
    if (r->jac != NULL) {
        SUNMatDestroy(r->jac);
    }
    if (r->abstol != NULL) {
        N_VDestroy(r->abstol);
    }
    if (r->xv != NULL) {
        N_VDestroy(r->xv); /* does not free the caller's x */
    }
    if (r->sunctx != NULL) {
        SUNContext_Free(&r->sunctx);
    }
    free(r->y);
    free(r->roots);
}

static int check_opts(atd_ctx *ctx, const atd_solver_opts *o)
{
    if (!(o->rtol > 0.0) || !isfinite(o->rtol)) {
        return atd_ctx_error(ctx, ATD_ERR_INVALID, "solver rtol = %g must be finite and > 0",
                             o->rtol);
    }
    if (!(o->atol > 0.0) || !isfinite(o->atol)) {
        return atd_ctx_error(ctx, ATD_ERR_INVALID, "solver atol = %g must be finite and > 0",
                             o->atol);
    }
    if (!(o->max_step_s >= 0.0) || !isfinite(o->max_step_s)) {
        return atd_ctx_error(ctx, ATD_ERR_INVALID,
                             "solver max_step_s = %g s must be finite and >= 0 (0: no limit)",
                             o->max_step_s);
    }
    if (!(o->initial_step_s >= 0.0) || !isfinite(o->initial_step_s)) {
        return atd_ctx_error(ctx, ATD_ERR_INVALID,
                             "solver initial_step_s = %g s must be finite and >= 0 "
                             "(0: solver's choice)", o->initial_step_s);
    }
    if (o->max_num_steps <= 0) {
        return atd_ctx_error(ctx, ATD_ERR_INVALID, "solver max_num_steps = %ld must be > 0",
                             o->max_num_steps);
    }
    if (o->max_order < 1 || o->max_order > 5) {
        return atd_ctx_error(ctx, ATD_ERR_INVALID,
                             "solver max_order = %d must lie in 1..5 (BDF)", o->max_order);
    }
    if (o->max_events_per_instant < 1) {
        return atd_ctx_error(ctx, ATD_ERR_INVALID,
                             "solver max_events_per_instant = %d must be >= 1",
                             o->max_events_per_instant);
    }
    if (o->max_events < 0) {
        return atd_ctx_error(ctx, ATD_ERR_INVALID,
                             "solver max_events = %ld must be >= 0 (0: no limit)",
                             o->max_events);
    }
    return ATD_OK;
}

static int check_model(atd_ctx *ctx, const atd_model *m, const double *x)
{
    if (m == NULL) {
        return atd_ctx_error(ctx, ATD_ERR_INVALID, "atd_simulate: model is NULL");
    }
    const atd_model_ops *ops = m->ops;
    if (ops == NULL || ops->derivatives == NULL || ops->event_update == NULL) {
        return atd_ctx_error(ctx, ATD_ERR_INVALID,
                             "atd_simulate: the model lacks its ops, derivatives or event_update");
    }
    if (m->nx == 0 || m->nx > INT_MAX || m->ng > INT_MAX) {
        return atd_ctx_error(ctx, ATD_ERR_INVALID,
                             "atd_simulate: model has nx = %zu states and ng = %zu indicators "
                             "(need 1 <= nx <= %d, ng <= %d)", m->nx, m->ng, INT_MAX, INT_MAX);
    }
    if (m->ng > 0 && ops->event_indicators == NULL) {
        return atd_ctx_error(ctx, ATD_ERR_INVALID,
                             "atd_simulate: model has %zu indicators but no event_indicators",
                             m->ng);
    }
    if (m->ny > 0 && ops->outputs == NULL) {
        return atd_ctx_error(ctx, ATD_ERR_INVALID,
                             "atd_simulate: model has %zu outputs but no outputs function", m->ny);
    }
    if (x == NULL) {
        return atd_ctx_error(ctx, ATD_ERR_INVALID, "atd_simulate: initial state x is NULL");
    }
    for (size_t i = 0; i < m->nx; i++) {
        const char *name = m->state_names != NULL && m->state_names[i] != NULL
                               ? m->state_names[i] : "unnamed";
        if (!isfinite(x[i])) {
            return atd_ctx_error(ctx, ATD_ERR_INVALID,
                                 "atd_simulate: initial state %zu (%s) = %g is not finite", i,
                                 name, x[i]);
        }
        if (m->x_nominal != NULL && (!(m->x_nominal[i] > 0.0) || !isfinite(m->x_nominal[i]))) {
            return atd_ctx_error(ctx, ATD_ERR_INVALID,
                                 "atd_simulate: nominal value %zu (%s) = %g must be finite and > 0",
                                 i, name, m->x_nominal[i]);
        }
    }
    return ATD_OK;
}

static int check_times(atd_ctx *ctx, double t0, double t_end, double dt)
{
    if (!isfinite(t0) || !isfinite(t_end)) {
        return atd_ctx_error(ctx, ATD_ERR_INVALID,
                             "atd_simulate: t0 = %g s and t_end = %g s must be finite", t0, t_end);
    }
    if (t_end < t0) {
        return atd_ctx_error(ctx, ATD_ERR_INVALID,
                             "atd_simulate: t_end = %.12g s lies before t0 = %.12g s", t_end, t0);
    }
    /* An interval above the time resolution also bounds the number of rows by about 2e12,
     * so that the output index k never overflows. */
    double resolution = same_instant_tol(fmax(fabs(t0), fabs(t_end)));
    if (!isfinite(dt) || !(dt > resolution)) {
        return atd_ctx_error(ctx, ATD_ERR_INVALID,
                             "atd_simulate: output_interval_s = %g s must be finite and > %g s",
                             dt, resolution);
    }
    return ATD_OK;
}

/* ---- public ------------------------------------------------------------------------------ */

void atd_solver_opts_default(atd_solver_opts *o)
{
    if (o == NULL) {
        return;
    }
    *o = (atd_solver_opts){
        .rtol = 1e-8,
        .atol = 1e-8,
        .max_step_s = 0.0,
        .initial_step_s = 0.0,
        .max_num_steps = 100000,
        .max_order = 5,
        .max_events_per_instant = 50,
        .max_events = 1000000,
        .cancel = NULL,
    };
}

int atd_simulate(atd_ctx *ctx, const atd_model *model, double t0, double t_end,
                 double output_interval_s, double *x, const atd_solver_opts *opts,
                 atd_row_fn row, void *user, atd_solver_stats *stats)
{
    if (stats != NULL) {
        memset(stats, 0, sizeof *stats);
    }
    atd_cv_run r;
    memset(&r, 0, sizeof r);
    if (opts != NULL) {
        r.opts = *opts;
    } else {
        atd_solver_opts_default(&r.opts);
    }
    int status = check_model(ctx, model, x);
    if (status == ATD_OK) {
        status = check_times(ctx, t0, t_end, output_interval_s);
    }
    if (status == ATD_OK) {
        status = check_opts(ctx, &r.opts);
    }
    if (status != ATD_OK) {
        return status;
    }
    /* Statuses found on the contexts afterwards belong to this run. */
    atd_ctx_clear(ctx);
    atd_ctx_clear(model->ctx);
    r.model = model;
    r.ctx = ctx;
    r.row = row;
    r.user = user;
    r.cb_index = SIZE_MAX;

    status = create_workspace(&r, x);
    if (status == ATD_OK) {
        status = integrate(&r, t0, t_end, output_interval_s);
        absorb_counters(&r);
    }
    destroy_workspace(&r);
    if (stats != NULL) {
        *stats = r.stats;
    }
    return status;
}
