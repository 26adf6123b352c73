/* The instance layer of atdrive's FMUs (fmu.h): model exchange (the importer integrates; the
 * instance keeps the indicators' signs and runs the event updates) and the co-simulation step
 * (a run of atd_simulate, or the run's fixed-step integrator, per communication step). */
#include "fmu/fmu_internal.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "atdrive/status.h"

/* ---- model exchange ---------------------------------------------------------------------- */

atd_fmu_status atd_fmu_set_time(atd_fmu *f, double t)
{
    if (atd_fmu_allowed(f, IN(ST_EVENT) | IN(ST_CONTINUOUS), "SetTime") != ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    double tol = 1e-12 * fmax(1.0, fabs(f->t_floor));
    if (!isfinite(t) || t < f->t_floor - tol) {
        return atd_fmu_fail(f,
                            "SetTime(%.17g): time goes back before the last completed step "
                            "or event at %.17g s",
                            t, f->t_floor);
    }
    if (t != f->t) {
        f->t = t;
        atd_fmu_invalidate(f);
    }
    return ATD_FMU_OK;
}

static atd_fmu_status check_array(atd_fmu *f, const void *p, size_t n, size_t want,
                                  const char *what)
{
    if (n > 0 && p == NULL) {
        return atd_fmu_fail(f, "%s: null array", what);
    }
    if (n != want) {
        return atd_fmu_fail(f, "%s: %zu values, this FMU has %zu", what, n, want);
    }
    return ATD_FMU_OK;
}

atd_fmu_status atd_fmu_set_states(atd_fmu *f, const double *x, size_t nx)
{
    if (atd_fmu_allowed(f, IN(ST_CONTINUOUS) | IN(ST_EVENT), "SetContinuousStates") != ATD_FMU_OK ||
        check_array(f, x, nx, f->lay.nx, "SetContinuousStates") != ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    for (size_t i = 0; i < nx; i++) {
        if (!isfinite(x[i])) {
            return atd_fmu_fail(f, "SetContinuousStates: state %zu (%s) = %g is not finite", i,
                                atd_fmu_inner(f)->state_names[i], x[i]);
        }
    }
    if (nx > 0 && memcmp(f->x, x, nx * sizeof *x) != 0) {
        memcpy(f->x, x, nx * sizeof *x);
        atd_fmu_invalidate(f);
    }
    return ATD_FMU_OK;
}

static const unsigned me_after_init =
    IN(ST_INIT) | IN(ST_EVENT) | IN(ST_CONTINUOUS) | IN(ST_TERMINATED) | IN(ST_ERROR);

atd_fmu_status atd_fmu_get_states(atd_fmu *f, double *x, size_t nx)
{
    if (atd_fmu_allowed(f, me_after_init, "GetContinuousStates") != ATD_FMU_OK ||
        check_array(f, x, nx, f->lay.nx, "GetContinuousStates") != ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    if (f->st == ST_INIT && atd_fmu_ensure_initialized(f) != ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    if (nx > 0) {
        memcpy(x, f->x, nx * sizeof *x);
    }
    return ATD_FMU_OK;
}

atd_fmu_status atd_fmu_get_nominals(atd_fmu *f, double *x, size_t nx)
{
    if (check_array(f, x, nx, f->lay.nx, "GetNominalsOfContinuousStates") != ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    const atd_model *m = atd_fmu_inner(f);
    for (size_t i = 0; i < nx; i++) {
        x[i] = m->x_nominal != NULL ? m->x_nominal[i] : 1.0;
    }
    return ATD_FMU_OK;
}

atd_fmu_status atd_fmu_get_derivatives(atd_fmu *f, double *dx, size_t nx)
{
    if (atd_fmu_allowed(f, me_after_init, "GetDerivatives") != ATD_FMU_OK ||
        check_array(f, dx, nx, f->lay.nx, "GetDerivatives") != ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    if (f->st == ST_INIT && atd_fmu_ensure_initialized(f) != ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    atd_fmu_status s = atd_fmu_eval_derivatives(f);
    if (s == ATD_FMU_OK && nx > 0) {
        memcpy(dx, f->dx, nx * sizeof *dx);
    }
    return s;
}

atd_fmu_status atd_fmu_get_indicators(atd_fmu *f, double *g, size_t ng)
{
    if (atd_fmu_allowed(f, me_after_init, "GetEventIndicators") != ATD_FMU_OK ||
        check_array(f, g, ng, f->lay.ng, "GetEventIndicators") != ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    if (f->st == ST_INIT && atd_fmu_ensure_initialized(f) != ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    atd_fmu_status s = atd_fmu_eval_indicators(f);
    if (s == ATD_FMU_OK && ng > 0) {
        memcpy(g, f->g, ng * sizeof *g);
    }
    return s;
}

atd_fmu_status atd_fmu_completed_step(atd_fmu *f, int *enter_event_mode)
{
    if (atd_fmu_allowed(f, IN(ST_CONTINUOUS), "CompletedIntegratorStep") != ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    if (enter_event_mode == NULL) {
        return atd_fmu_fail(f, "CompletedIntegratorStep: null output argument");
    }
    if (atd_fmu_eval_indicators(f) != ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    /* An indicator that has crossed since the last event instant asks for event mode. */
    *enter_event_mode = atd_root_crossed(&f->rs, f->g);
    if (!*enter_event_mode) {
        atd_root_adopt(&f->rs, f->g);
    }
    f->t_floor = f->t;
    return ATD_FMU_OK;
}

atd_fmu_status atd_fmu_enter_event_mode(atd_fmu *f)
{
    if (atd_fmu_allowed(f, IN(ST_CONTINUOUS) | IN(ST_EVENT), "EnterEventMode") != ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    f->st = ST_EVENT;
    f->t_floor = f->t;
    return ATD_FMU_OK;
}

atd_fmu_status atd_fmu_update_discrete(atd_fmu *f, int *states_changed, double *next_time)
{
    if (atd_fmu_allowed(f, IN(ST_EVENT), "NewDiscreteStates/UpdateDiscreteStates") != ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    if (states_changed == NULL || next_time == NULL) {
        return atd_fmu_fail(f, "NewDiscreteStates/UpdateDiscreteStates: null output argument");
    }
    const int *roots = NULL;
    if (!f->first_update && f->lay.ng > 0) {
        if (atd_fmu_eval_indicators(f) != ATD_FMU_OK) {
            return ATD_FMU_ERROR;
        }
        if (atd_root_crossed(&f->rs, f->g)) {
            atd_root_directions(&f->rs, f->g, f->roots);
            roots = f->roots;
        }
    }
    int rc = f->wrap.ops->event_update(f, f->t, f->x, roots);
    if (rc != 0) {
        return atd_fmu_model_fail(f, "the event update", rc);
    }
    if (f->logging_on) {
        char mode[256];
        atd_fmu_describe_mode(f, mode, sizeof mode);
        mode[sizeof mode - 1] = '\0';
        atd_fmu_say(f, ATD_FMU_OK, "logEvents", "event update at t = %.17g s (%s): %s", f->t,
            f->first_update ? "initial" : roots != NULL ? "state event" : "time event", mode);
    }
    f->first_update = 0;
    atd_fmu_invalidate(f);
    if (atd_fmu_eval_indicators(f) != ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    atd_root_reset(&f->rs, f->g);
    for (size_t i = 0; i < f->lay.nx; i++) {
        if (!isfinite(f->x[i])) {
            f->st = ST_ERROR;
            return atd_fmu_fail(f, "the event update at t = %.17g s left state %s non-finite", f->t,
                                atd_fmu_inner(f)->state_names[i]);
        }
    }
    /* Reported after every update, whether it projected the states or not: an update that
     * switches a mode changes the right-hand side, and importers restart their solver on this
     * flag alone (fmusim does); a solver that went on would integrate the old mode. */
    *states_changed = 1;
    *next_time = atd_fmu_next_time_event(f, f->t);
    return ATD_FMU_OK;
}

atd_fmu_status atd_fmu_enter_continuous_mode(atd_fmu *f)
{
    if (atd_fmu_allowed(f, IN(ST_EVENT), "EnterContinuousTimeMode") != ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    if (f->first_update) {
        /* The importer went on without the initial event iteration: make it here. */
        int changed = 0;
        double next = INFINITY;
        if (atd_fmu_update_discrete(f, &changed, &next) != ATD_FMU_OK) {
            return ATD_FMU_ERROR;
        }
    }
    f->st = ST_CONTINUOUS;
    return ATD_FMU_OK;
}

/* ---- co-simulation ----------------------------------------------------------------------- */

/* A communication step to t_end with the run's fixed-step integrator, when t_end is on its
 * grid; ATD_FMU_DISCARD when it is not (the caller then runs the step on its own). */
static atd_fmu_status fixed_step_to(atd_fmu *f, double t_end)
{
    double step = f->opts.fixed.step_s;
    if (f->fx == NULL) {
        f->fx = atd_fixed_create(f->ctx, &f->wrap, &f->opts);
        if (f->fx == NULL) {
            return atd_fmu_model_fail(f, "the fixed-step integrator", -1);
        }
        f->fx_restart = 1;
    }
    double k = f->fx_restart ? (t_end - f->t) / step : (t_end - f->fx_t0) / step;
    if (k < 0.5 || fabs(k - nearbyint(k)) > 1e-6) {
        f->fx_restart = 1;
        return ATD_FMU_DISCARD;
    }
    if (f->fx_restart) {
        int rc = atd_fixed_start(f->fx, f->t, INFINITY, step, f->x, NULL, NULL);
        if (rc != ATD_OK) {
            return atd_fmu_model_fail(f, "the step", rc);
        }
        f->fx_t0 = f->t;
        f->fx_restart = 0;
    }
    double tol = 1e-9 * step;
    while (atd_fixed_time(f->fx) < t_end - tol) {
        int rc = atd_fixed_step(f->fx);
        if (rc != ATD_OK) {
            f->fx_restart = 1;
            return atd_fmu_model_fail(f, "the step", rc);
        }
    }
    memcpy(f->x, atd_fixed_state(f->fx), f->lay.nx * sizeof *f->x);
    f->t = t_end;
    f->t_floor = t_end;
    atd_fmu_invalidate(f);
    return ATD_FMU_OK;
}

atd_fmu_status atd_fmu_do_step(atd_fmu *f, double t, double h)
{
    if (atd_fmu_allowed(f, IN(ST_STEP), "DoStep") != ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    double tol = 1e-9 * fmax(1.0, fabs(f->t));
    if (!isfinite(t) || fabs(t - f->t) > tol) {
        return atd_fmu_fail(f,
                            "DoStep at currentCommunicationPoint %.17g s: the FMU is at %.17g s "
                            "(time must go on from the last step)",
                            t, f->t);
    }
    if (!isfinite(h) || !(h > 0.0)) {
        return atd_fmu_fail(f, "DoStep: communication step size %.17g s must be finite and > 0", h);
    }
    double t_end = f->t + h;
    if (f->opts.method == ATD_SOLVER_FIXED_STEP) {
        atd_fmu_status s = fixed_step_to(f, t_end);
        if (s != ATD_FMU_DISCARD) {
            return s;
        }
    }
    atd_solver_opts o = f->opts;
    if (o.method == ATD_SOLVER_FIXED_STEP && o.fixed.step_s > t_end - f->t &&
        o.fixed.step_s - (t_end - f->t) <= 1e-9 * o.fixed.step_s) {
        /* a communication step of one fixed step, shortened by the rounding of t + h */
        o.fixed.step_s = t_end - f->t;
    }
    int rc = atd_simulate(f->ctx, &f->wrap, f->t, t_end, h, f->x, &o, NULL, NULL, NULL);
    if (rc != ATD_OK) {
        return atd_fmu_model_fail(f, "the step", rc);
    }
    f->t = t_end;
    f->t_floor = t_end;
    f->fx_restart = 1;
    atd_fmu_invalidate(f);
    return ATD_FMU_OK;
}
