/* Assembly dispatch (rig or driveline) and the one-call scenario runner. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "atdrive/status.h"
#include "model/assembly_internal.h"

int atd_assembly_build(atd_ctx *ctx, const atd_scenario *s, atd_assembly *a)
{
    a->kind = s->kind;
    switch (s->kind) {
    case ATD_SCENARIO_RIG:
        return atd_rig_build(ctx, s, a);
    case ATD_SCENARIO_DRIVELINE:
        return atd_driveline_build(ctx, s, a);
    default:
        return atd_ctx_error(ctx, ATD_ERR_INVALID, "unknown scenario kind %d", (int)s->kind);
    }
}

/* The assembly of a valid scenario. */
static atd_assembly *assembly_build(atd_ctx *ctx, const atd_scenario *scenario)
{
    atd_assembly *a = calloc(1, sizeof *a);
    if (a == NULL) {
        atd_ctx_error(ctx, ATD_ERR_NOMEM, "out of memory");
        return NULL;
    }
    if (atd_assembly_build(ctx, scenario, a) != ATD_OK) {
        free(a);
        return NULL;
    }
    return a;
}

/* A scenario built in code is checked as one read from a file: by atd_scenario_validate. */
atd_assembly *atd_assembly_create(atd_ctx *ctx, const atd_scenario *scenario)
{
    if (scenario == NULL) {
        atd_ctx_error(ctx, ATD_ERR_INVALID, "atd_assembly_create: no scenario");
        return NULL;
    }
    if (atd_scenario_validate(ctx, scenario) != ATD_OK) {
        return NULL;
    }
    return assembly_build(ctx, scenario);
}

void atd_assembly_destroy(atd_assembly *a)
{
    if (a) {
        if (a->destroy) {
            a->destroy(a->impl);
        }
        free(a);
    }
}

const atd_model *atd_assembly_model(const atd_assembly *a)
{
    return &a->model;
}

const atd_var *atd_scenario_outputs(atd_scenario_kind kind, size_t *ny)
{
    return kind == ATD_SCENARIO_RIG ? atd_rig_outputs(ny) : atd_driveline_outputs(ny);
}

const atd_var *atd_scenario_outputs_of(const atd_scenario *s, size_t *ny)
{
    return s->kind == ATD_SCENARIO_RIG ? atd_rig_outputs(ny) : atd_driveline_outputs_of(s, ny);
}

const atd_var *atd_scenario_inputs(atd_scenario_kind kind, size_t *nu)
{
    return kind == ATD_SCENARIO_RIG ? atd_rig_inputs(nu) : atd_driveline_inputs(nu);
}

/* Keeps the last row for the result and forwards rows to the caller. */
typedef struct run_sink {
    atd_row_fn row;
    void *user;
    atd_run_result *result;
} run_sink;

static int run_row(void *user, double t, const double *y, size_t ny, atd_row_kind kind)
{
    run_sink *s = user;
    if (s->result) {
        size_t n = ny < 64 ? ny : 64;
        memcpy(s->result->final_row, y, n * sizeof *y);
        s->result->ny = ny;
    }
    return s->row ? s->row(s->user, t, y, ny, kind) : 0;
}

static double now_s(void)
{
    struct timespec ts;
    timespec_get(&ts, TIME_UTC);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* A run whose energy audit does not close has not solved the model (a fixed step far too
 * large, a solver pushed past its accuracy): it fails instead of succeeding. The residual is
 * measured against the energy that flowed (atd_audit_scale). */
static int check_audit(atd_ctx *ctx, const atd_scenario *s, const atd_energy_audit *a,
                       double t_end)
{
    double limit = s->solver.max_energy_residual;
    double scale = atd_audit_scale(a);
    double rel = scale > 0.0 ? fabs(a->residual_J) / scale : 0.0;
    if (limit <= 0.0 || (isfinite(a->residual_J) && rel <= limit)) {
        return ATD_OK;
    }
    return atd_ctx_error(ctx, ATD_ERR_SOLVER,
                         "the energy audit does not close at t = %.9g s: residual %.6g J is "
                         "%.3g of the energy that flowed (%.6g J); allowed %g "
                         "(solver.max_energy_residual). The integration did not solve the "
                         "model: %s",
                         t_end, a->residual_J, rel, scale, limit,
                         s->solver.method == ATD_SOLVER_FIXED_STEP
                             ? "try a smaller --fixed-step"
                             : "try tighter solver.rtol and solver.atol");
}

int atd_run_scenario(atd_ctx *ctx, const atd_scenario *scenario, atd_row_fn row, void *user,
                     atd_run_result *result)
{
    atd_assembly *a = atd_assembly_create(ctx, scenario);
    if (a == NULL) {
        return atd_ctx_status(ctx) != ATD_OK ? atd_ctx_status(ctx) : ATD_ERR_INVALID;
    }
    const atd_model *m = atd_assembly_model(a);
    /* The state, then room for one row of outputs. */
    double *x = calloc(m->nx + m->ny, sizeof *x);
    if (x == NULL) {
        atd_assembly_destroy(a);
        return atd_ctx_error(ctx, ATD_ERR_NOMEM, "out of memory");
    }
    if (result) {
        memset(result, 0, sizeof *result);
    }
    double t0 = scenario->t_start_s;
    int rc = m->ops->initialize(m->self, t0, x);
    if (rc == ATD_OK) {
        run_sink sink = {row, user, result};
        double t_end = t0 + scenario->duration_s;
        double start = now_s();
        /* Without a row callback no row is needed but the last: the outputs are then
         * evaluated once, at the end, instead of at every output time. */
        rc = atd_simulate(ctx, m, t0, t_end, scenario->output_interval_s, x, &scenario->solver,
                          row != NULL ? run_row : NULL, &sink,
                          result ? &result->stats : NULL);
        if (rc == ATD_OK && row == NULL && result != NULL && m->ny > 0) {
            double *y = x + m->nx;
            rc = m->ops->outputs(m->self, t_end, x, y);
            if (rc == ATD_OK) {
                run_row(&sink, t_end, y, m->ny, ATD_ROW_SAMPLE);
            } else {
                rc = atd_ctx_error(ctx, ATD_ERR_MODEL, "model outputs returned %d at t = %.12g s",
                                   rc, t_end);
            }
        }
        if (result) {
            result->wall_s = now_s() - start;
            result->t_end_s = t_end;
        }
        if (rc == ATD_OK && m->ops->energy_audit) {
            atd_energy_audit audit;
            m->ops->energy_audit(m->self, t_end, x, &audit);
            if (result) {
                result->audit = audit;
            }
            rc = check_audit(ctx, scenario, &audit, t_end);
        }
    }
    free(x);
    atd_assembly_destroy(a);
    return rc;
}

int atd_assembly_try_start(atd_ctx *ctx, const atd_scenario *s)
{
    atd_assembly *a = assembly_build(ctx, s);
    if (a == NULL) {
        return atd_ctx_status(ctx) != ATD_OK ? atd_ctx_status(ctx) : ATD_ERR_INVALID;
    }
    const atd_model *m = atd_assembly_model(a);
    double *x = calloc(2 * m->nx + m->ny + 1, sizeof *x);
    int rc = x == NULL ? atd_ctx_error(ctx, ATD_ERR_NOMEM, "out of memory") : ATD_OK;
    if (rc == ATD_OK) {
        rc = m->ops->initialize(m->self, s->t_start_s, x);
    }
    const char *const *names = m->state_names;
    for (size_t i = 0; i < m->nx && rc == ATD_OK; i++) {
        if (!isfinite(x[i])) {
            rc = atd_ctx_error(ctx, ATD_ERR_MODEL, "the initial %s is %g",
                               names != NULL && names[i] != NULL ? names[i] : "state", x[i]);
        }
    }
    double *dxdt = x != NULL ? x + m->nx : NULL;
    if (rc == ATD_OK && m->ops->derivatives(m->self, s->t_start_s, x, dxdt) != 0) {
        rc = atd_ctx_status(ctx) != ATD_OK ? atd_ctx_status(ctx)
                                           : atd_ctx_error(ctx, ATD_ERR_MODEL,
                                                           "the derivatives fail at the start");
    }
    for (size_t i = 0; i < m->nx && rc == ATD_OK; i++) {
        if (!isfinite(dxdt[i])) {
            rc = atd_ctx_error(ctx, ATD_ERR_MODEL, "d(%s)/dt is %g at the start",
                               names != NULL && names[i] != NULL ? names[i] : "state", dxdt[i]);
        }
    }
    /* The solver's first step factors the Jacobian (the model's own, when it has one). */
    double *jac = NULL;
    if (rc == ATD_OK && m->ops->jacobian != NULL && m->nx > 0) {
        jac = calloc(m->nx * m->nx, sizeof *jac);
    }
    if (jac != NULL && m->ops->jacobian(m->self, s->t_start_s, x, dxdt, jac) == 0) {
        for (size_t i = 0; i < m->nx * m->nx && rc == ATD_OK; i++) {
            if (!isfinite(jac[i])) {
                size_t row = i / m->nx, col = i % m->nx;
                const char *f = names != NULL && names[row] != NULL ? names[row] : "state";
                const char *v = names != NULL && names[col] != NULL ? names[col] : "state";
                rc = atd_ctx_error(ctx, ATD_ERR_MODEL,
                                   "the Jacobian entry of d(%s)/dt by %s is %g at the start", f,
                                   v, jac[i]);
            }
        }
    }
    free(jac);
    free(x);
    atd_assembly_destroy(a);
    return rc;
}

int atd_scenario_try_start(atd_ctx *ctx, const atd_scenario *s)
{
    int rc = s != NULL ? atd_scenario_validate(ctx, s)
                       : atd_ctx_error(ctx, ATD_ERR_INVALID, "atd_scenario_try_start: no scenario");
    return rc == ATD_OK ? atd_assembly_try_start(ctx, s) : rc;
}
