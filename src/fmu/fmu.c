/* The instance layer of atdrive's FMUs: see fmu.h.
 *
 * The assembly is driven through the model interface (atdrive/model.h) exactly as the
 * library's own solvers drive it. One model sits between the two, the instance's: it feeds
 * the inputs before every evaluation. As long as the importer has set no input, it feeds
 * nothing and the assembly reads the scenario's profiles itself, with their breakpoints as
 * time events: the run of the FMU is the scenario's. From the first input set on, the
 * assembly takes every input from the host (atdrive/model.h); the instance then passes the
 * importer's values of the inputs it set and the scenario's profile values of the others,
 * and reports the breakpoints of those profiles as its time events, so that an input left
 * unconnected still follows the scenario.
 *
 * Model exchange: the importer's solver integrates the states; the instance keeps the sign
 * of each event indicator since the last event instant (solver/root_locate.h, the rule of
 * the library's CVODE driver) and gives the event update the indicators that crossed. A
 * crossing the importer did not stop for is reported by CompletedIntegratorStep as a request
 * for event mode, so that no mode switch is lost. Co-simulation: every communication step is
 * a run of atd_simulate with the scenario's solver settings (CVODE with located events, or
 * the fixed-step mode), from the state the step starts with. */
#include "fmu/fmu_internal.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "atdrive/status.h"
#include "model/scenario_blob.h"

const char *const atd_fmu_st_names[] = {"instantiated", "initialization mode", "event mode",
                                       "continuous-time mode", "step mode", "terminated",
                                       "error"};

/* ---- messages ------------------------------------------------------------------------- */

void atd_fmu_say(atd_fmu *f, atd_fmu_status status, const char *category, const char *fmt, ...)
{
    if (f->log == NULL || (status == ATD_FMU_OK && !f->logging_on)) {
        return;
    }
    char msg[2048];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    f->log(f->log_user, status, category, msg);
}

atd_fmu_status atd_fmu_fail(atd_fmu *f, const char *fmt, ...)
{
    char msg[2048];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    if (f->log != NULL) {
        f->log(f->log_user, ATD_FMU_ERROR, "logStatusError", msg);
    }
    return ATD_FMU_ERROR;
}

/* A failure of the model or the solver (message on the ctx): the instance is in error. */
atd_fmu_status atd_fmu_model_fail(atd_fmu *f, const char *what, int rc)
{
    f->st = ST_ERROR;
    const char *msg = atd_ctx_status(f->ctx) != ATD_OK ? atd_ctx_message(f->ctx) : "";
    atd_fmu_fail(f, "%s failed (%d) at t = %.17g s: %s", what, rc, f->t, msg);
    atd_ctx_clear(f->ctx);
    return ATD_FMU_ERROR;
}

/* ATD_FMU_OK when the instance is in one of the states of mask, otherwise an error naming
 * the function and the state. */
atd_fmu_status atd_fmu_allowed(atd_fmu *f, unsigned mask, const char *function)
{
    if ((mask & IN(f->st)) != 0) {
        return ATD_FMU_OK;
    }
    return atd_fmu_fail(f, "%s is not allowed in %s", function, atd_fmu_st_names[f->st]);
}

atd_fmu_status atd_fmu_check_instantiated(atd_fmu *f, const char *function)
{
    return atd_fmu_allowed(f, IN(ST_INSTANTIATED), function);
}

atd_fmu_status atd_fmu_unsupported(atd_fmu *f, const char *function)
{
    return atd_fmu_fail(f, "%s is not supported by this FMU (docs/fmu.md)", function);
}

/* ---- the instance's model --------------------------------------------------------------- */

const atd_model *atd_fmu_inner(const atd_fmu *f)
{
    return atd_assembly_model(f->a);
}

/* The inputs at t: the importer's for the inputs it set, the scenario's profiles for the
 * others. Nothing while no input is set (the assembly reads its profiles itself). */
static int feed(atd_fmu *f, double t)
{
    if (!f->any_conn) {
        return 0;
    }
    for (size_t k = 0; k < f->lay.nu; k++) {
        if (!f->conn[k]) {
            f->u[k] = f->uprof[k] != NULL ? atd_profile_eval(f->uprof[k], t) : 0.0;
        }
    }
    const atd_model *m = atd_fmu_inner(f);
    return m->ops->set_inputs(m->self, t, f->u);
}

static int w_initialize(void *self, double t0, double *x)
{
    atd_fmu *f = self;
    const atd_model *m = atd_fmu_inner(f);
    int rc = feed(f, t0);
    return rc != 0 ? rc : m->ops->initialize(m->self, t0, x);
}

static int w_set_inputs(void *self, double t, const double *u)
{
    const atd_model *m = atd_fmu_inner(self);
    return m->ops->set_inputs(m->self, t, u);
}

static int w_derivatives(void *self, double t, const double *x, double *dxdt)
{
    atd_fmu *f = self;
    const atd_model *m = atd_fmu_inner(f);
    int rc = feed(f, t);
    return rc != 0 ? rc : m->ops->derivatives(m->self, t, x, dxdt);
}

static int w_indicators(void *self, double t, const double *x, double *g)
{
    atd_fmu *f = self;
    const atd_model *m = atd_fmu_inner(f);
    int rc = feed(f, t);
    return rc != 0 ? rc : m->ops->event_indicators(m->self, t, x, g);
}

static int w_event_update(void *self, double t, double *x, const int *roots)
{
    atd_fmu *f = self;
    const atd_model *m = atd_fmu_inner(f);
    int rc = feed(f, t);
    return rc != 0 ? rc : m->ops->event_update(m->self, t, x, roots);
}

double atd_fmu_next_time_event(void *self, double t)
{
    atd_fmu *f = self;
    const atd_model *m = atd_fmu_inner(f);
    double te = m->ops->next_time_event != NULL ? m->ops->next_time_event(m->self, t) : INFINITY;
    if (f->any_conn) {
        for (size_t k = 0; k < f->lay.nu; k++) {
            if (!f->conn[k] && f->uprof[k] != NULL) {
                te = fmin(te, atd_profile_next_break(f->uprof[k], t));
            }
        }
    }
    return te;
}

static int w_outputs(void *self, double t, const double *x, double *y)
{
    atd_fmu *f = self;
    const atd_model *m = atd_fmu_inner(f);
    int rc = feed(f, t);
    return rc != 0 ? rc : m->ops->outputs(m->self, t, x, y);
}

static int w_energy_audit(void *self, double t, const double *x, atd_energy_audit *audit)
{
    const atd_model *m = atd_fmu_inner(self);
    return m->ops->energy_audit(m->self, t, x, audit);
}

void atd_fmu_describe_mode(void *self, char *buf, size_t len)
{
    const atd_model *m = atd_fmu_inner(self);
    if (m->ops->describe_mode != NULL) {
        m->ops->describe_mode(m->self, buf, len);
    } else if (len > 0) {
        buf[0] = '\0';
    }
}

static int w_jacobian(void *self, double t, const double *x, const double *dxdt, double *jac)
{
    atd_fmu *f = self;
    const atd_model *m = atd_fmu_inner(f);
    int rc = feed(f, t);
    return rc != 0 ? rc : m->ops->jacobian(m->self, t, x, dxdt, jac);
}

/* The instance's model from the assembly's: its sizes and names, the callbacks above. */
void atd_fmu_wrap_model(atd_fmu *f)
{
    const atd_model *m = atd_fmu_inner(f);
    f->ops = (atd_model_ops){.initialize = w_initialize,
                             .set_inputs = m->ops->set_inputs != NULL ? w_set_inputs : NULL,
                             .derivatives = w_derivatives,
                             .event_indicators = w_indicators,
                             .event_update = w_event_update,
                             .next_time_event = atd_fmu_next_time_event,
                             .outputs = w_outputs,
                             .energy_audit = m->ops->energy_audit != NULL ? w_energy_audit : NULL,
                             .describe_mode = atd_fmu_describe_mode,
                             .jacobian = m->ops->jacobian != NULL ? w_jacobian : NULL};
    f->wrap = *m;
    f->wrap.self = f;
    f->wrap.ops = &f->ops;
    f->wrap.ctx = f->ctx;
}

void atd_fmu_invalidate(atd_fmu *f)
{
    f->dx_valid = f->g_valid = f->y_valid = 0;
}

/* ---- create, build, destroy ------------------------------------------------------------- */

static unsigned char *read_file(atd_fmu *f, const char *path, size_t *len)
{
    FILE *fp = fopen(path, "rb");
    if (fp == NULL) {
        atd_fmu_fail(f, "cannot open the FMU's scenario '%s'", path);
        return NULL;
    }
    unsigned char *buf = NULL;
    size_t cap = 0, n = 0;
    for (;;) {
        if (n == cap) {
            size_t ncap = cap == 0 ? 65536 : 2 * cap;
            unsigned char *nb = realloc(buf, ncap);
            if (nb == NULL) {
                free(buf);
                fclose(fp);
                atd_fmu_fail(f, "out of memory reading '%s'", path);
                return NULL;
            }
            buf = nb;
            cap = ncap;
        }
        size_t got = fread(buf + n, 1, cap - n, fp);
        n += got;
        if (got == 0) {
            break;
        }
    }
    int bad = ferror(fp);
    fclose(fp);
    if (bad) {
        free(buf);
        atd_fmu_fail(f, "cannot read the FMU's scenario '%s'", path);
        return NULL;
    }
    *len = n;
    return buf;
}

/* A fresh assembly from the scenario with every parameter the importer set, applied
 * together (values that must agree, such as the gear ratios, may be set one by one). */
atd_fmu_status atd_fmu_build(atd_fmu *f)
{
    atd_assembly *a = atd_assembly_create(f->ctx, f->scn);
    if (a == NULL) {
        return atd_fmu_model_fail(f, "building the assembly", -1);
    }
    size_t n = 0;
    for (size_t k = 0; k < f->lay.np; k++) {
        if (f->pset[k]) {
            f->pnames[n] = f->pinfo[k].name;
            f->pvals[n] = f->pval[k];
            n++;
        }
    }
    if (n > 0 && atd_assembly_set_params(a, n, f->pnames, f->pvals) != ATD_OK) {
        atd_assembly_destroy(a);
        f->st = ST_ERROR;
        atd_fmu_fail(f, "the parameters set do not make a valid model: %s",
                     atd_ctx_message(f->ctx));
        atd_ctx_clear(f->ctx);
        return ATD_FMU_ERROR;
    }
    atd_assembly_destroy(f->a);
    f->a = a;
    atd_fmu_wrap_model(f);
    f->built_dirty = 0;
    f->initialized = 0;
    atd_fmu_invalidate(f);
    return ATD_FMU_OK;
}

static const atd_profile *input_profile(const atd_scenario *s, const char *name)
{
    if (s->kind == ATD_SCENARIO_RIG) {
        if (strcmp(name, "pump_torque_Nm") == 0) {
            return &s->rig.pump_torque_Nm;
        }
        if (strcmp(name, "lockup_command") == 0) {
            return &s->rig.lockup_command;
        }
        return NULL;
    }
    if (strcmp(name, "throttle_deg") == 0) {
        return &s->driveline.throttle_deg;
    }
    if (strcmp(name, "brake_Nm") == 0) {
        return &s->driveline.brake_Nm;
    }
    if (strcmp(name, "selector") == 0) {
        return &s->driveline.selector;
    }
    return NULL;
}

void *atd_fmu_alloc_n(size_t n, size_t size, int *ok)
{
    void *p = calloc(n > 0 ? n : 1, size);
    if (p == NULL) {
        *ok = 0;
    }
    return p;
}

void atd_fmu_destroy(atd_fmu *f)
{
    if (f == NULL) {
        return;
    }
    atd_fixed_destroy(f->fx);
    atd_assembly_destroy(f->a);
    atd_scenario_destroy(f->scn);
    atd_ctx_destroy(f->ctx);
    free(f->x);
    free(f->dx);
    free(f->g);
    free(f->y);
    free(f->u);
    free(f->pval);
    free(f->pset);
    free(f->pinfo);
    free((void *)f->pnames);
    free(f->pvals);
    free(f->conn);
    free((void *)f->uprof);
    free(f->roots);
    free(f->sref);
    free(f);
}

atd_fmu *atd_fmu_create(const char *instance_name, const char *resource_dir, int cs,
                        atd_fmu_log_fn log, void *log_user, int logging_on)
{
    atd_fmu *f = calloc(1, sizeof *f);
    if (f == NULL) {
        if (log != NULL) {
            log(log_user, ATD_FMU_FATAL, "logStatusFatal", "out of memory");
        }
        return NULL;
    }
    snprintf(f->name, sizeof f->name, "%s", instance_name != NULL ? instance_name : "");
    f->log = log;
    f->log_user = log_user;
    f->logging_on = logging_on;
    f->cs = cs;
    f->ctx = atd_ctx_create();
    if (f->ctx == NULL) {
        atd_fmu_fail(f, "out of memory");
        atd_fmu_destroy(f);
        return NULL;
    }
    if (resource_dir == NULL || resource_dir[0] == '\0') {
        atd_fmu_fail(f, "no resource location: the FMU's scenario is in its resources folder");
        atd_fmu_destroy(f);
        return NULL;
    }
    char path[4096];
    size_t rl = strlen(resource_dir);
    int w = snprintf(path, sizeof path, "%s%s%s", resource_dir,
                     resource_dir[rl - 1] == '/' ? "" : "/", ATD_FMU_SCENARIO_FILE);
    if (w < 0 || (size_t)w >= sizeof path) {
        atd_fmu_fail(f, "resource location too long");
        atd_fmu_destroy(f);
        return NULL;
    }
    size_t len = 0;
    unsigned char *blob = read_file(f, path, &len);
    if (blob == NULL) {
        atd_fmu_destroy(f);
        return NULL;
    }
    f->scn = atd_scenario_blob_read(f->ctx, blob, len);
    free(blob);
    if (f->scn == NULL) {
        atd_fmu_fail(f, "%s: %s", path, atd_ctx_message(f->ctx));
        atd_fmu_destroy(f);
        return NULL;
    }
    f->a = atd_assembly_create(f->ctx, f->scn);
    if (f->a == NULL) {
        atd_fmu_fail(f, "cannot build the model: %s", atd_ctx_message(f->ctx));
        atd_fmu_destroy(f);
        return NULL;
    }
    atd_fmu_wrap_model(f);
    const atd_model *m = atd_fmu_inner(f);
    f->lay = atd_fmu_layout_of(m, atd_assembly_param_count(f->a));
    int ok = 1;
    f->x = atd_fmu_alloc_n(f->lay.nx, sizeof *f->x, &ok);
    f->dx = atd_fmu_alloc_n(f->lay.nx, sizeof *f->dx, &ok);
    f->g = atd_fmu_alloc_n(f->lay.ng, sizeof *f->g, &ok);
    f->y = atd_fmu_alloc_n(f->lay.ny, sizeof *f->y, &ok);
    f->u = atd_fmu_alloc_n(f->lay.nu, sizeof *f->u, &ok);
    f->pval = atd_fmu_alloc_n(f->lay.np, sizeof *f->pval, &ok);
    f->pset = atd_fmu_alloc_n(f->lay.np, sizeof *f->pset, &ok);
    f->pinfo = atd_fmu_alloc_n(f->lay.np, sizeof(atd_param_info), &ok);
    f->pnames = atd_fmu_alloc_n(f->lay.np, sizeof *f->pnames, &ok);
    f->pvals = atd_fmu_alloc_n(f->lay.np, sizeof *f->pvals, &ok);
    f->conn = atd_fmu_alloc_n(f->lay.nu, sizeof *f->conn, &ok);
    /* an array of pointers */
    /* NOLINTNEXTLINE(bugprone-sizeof-expression) */
    f->uprof = atd_fmu_alloc_n(f->lay.nu, sizeof *f->uprof, &ok);
    f->roots = atd_fmu_alloc_n(f->lay.ng, sizeof *f->roots, &ok);
    f->sref = atd_fmu_alloc_n(f->lay.ng, sizeof *f->sref, &ok);
    if (!ok) {
        atd_fmu_fail(f, "out of memory");
        atd_fmu_destroy(f);
        return NULL;
    }
    for (size_t k = 0; k < f->lay.np; k++) {
        atd_assembly_param_info(f->a, k, &f->pinfo[k]);
    }
    for (size_t k = 0; k < f->lay.nu; k++) {
        f->uprof[k] = input_profile(f->scn, m->input_vars[k].name);
    }
    f->rs.ng = f->lay.ng;
    f->rs.sref = f->sref;
    f->rs.zero_is_crossing = 1;
    f->opts = f->scn->solver;
    f->t0 = f->t = f->t_floor = f->scn->t_start_s;
    f->st = ST_INSTANTIATED;
    return f;
}

void atd_fmu_set_logging(atd_fmu *f, int on)
{
    f->logging_on = on;
}

atd_fmu_status atd_fmu_reset(atd_fmu *f)
{
    memset(f->pset, 0, f->lay.np > 0 ? f->lay.np : 1);
    memset(f->conn, 0, f->lay.nu > 0 ? f->lay.nu : 1);
    f->any_conn = 0;
    f->t0 = f->t = f->t_floor = f->scn->t_start_s;
    f->first_update = 0;
    atd_fixed_destroy(f->fx);
    f->fx = NULL;
    atd_ctx_clear(f->ctx);
    f->st = ST_INSTANTIATED;
    if (atd_fmu_build(f) != ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    f->st = ST_INSTANTIATED;
    return ATD_FMU_OK;
}

size_t atd_fmu_nx(const atd_fmu *f)
{
    return f->lay.nx;
}

size_t atd_fmu_ng(const atd_fmu *f)
{
    return f->lay.ng;
}

double atd_fmu_time(const atd_fmu *f)
{
    return f->t;
}

/* ---- initialization ---------------------------------------------------------------------- */

/* The initial state at t0 from the parameters and inputs set so far (again when a parameter
 * changed since). */
atd_fmu_status atd_fmu_ensure_initialized(atd_fmu *f)
{
    if (f->built_dirty && atd_fmu_build(f) != ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    if (!f->initialized) {
        int rc = f->wrap.ops->initialize(f, f->t0, f->x);
        if (rc != 0) {
            return atd_fmu_model_fail(f, "the initial state", rc);
        }
        f->initialized = 1;
        f->first_update = 1;
        f->t = f->t_floor = f->t0;
        atd_fmu_invalidate(f);
    }
    return ATD_FMU_OK;
}

atd_fmu_status atd_fmu_enter_init(atd_fmu *f, double t_start, int stop_defined, double t_stop)
{
    if (atd_fmu_allowed(f, IN(ST_INSTANTIATED), "EnterInitializationMode") != ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    if (isnan(t_start)) {
        t_start = f->scn->t_start_s;
    }
    if (!isfinite(t_start) || fabs(t_start - f->scn->t_start_s) > 1e-9 * fmax(1.0, fabs(t_start))) {
        /* The profiles and the initial state are defined from the scenario's start. */
        return atd_fmu_fail(
            f, "start time %.17g s: this FMU starts at the scenario's start time %.17g s", t_start,
            f->scn->t_start_s);
    }
    if (stop_defined && !(t_stop > t_start)) {
        return atd_fmu_fail(f, "stop time %.17g s is not after the start time %.17g s", t_stop,
                            t_start);
    }
    f->st = ST_INIT;
    return ATD_FMU_OK;
}

atd_fmu_status atd_fmu_exit_init(atd_fmu *f)
{
    if (atd_fmu_allowed(f, IN(ST_INIT), "ExitInitializationMode") != ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    if (atd_fmu_ensure_initialized(f) != ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    if (f->cs) {
        /* The initial event iteration, as atd_simulate makes it at the start of a run. */
        int rc = f->wrap.ops->event_update(f, f->t, f->x, NULL);
        if (rc != 0) {
            return atd_fmu_model_fail(f, "the initial event iteration", rc);
        }
        f->first_update = 0;
        atd_fmu_invalidate(f);
        f->st = ST_STEP;
    } else {
        f->st = ST_EVENT;
    }
    return ATD_FMU_OK;
}

atd_fmu_status atd_fmu_terminate(atd_fmu *f)
{
    if (atd_fmu_allowed(f, IN(ST_EVENT) | IN(ST_CONTINUOUS) | IN(ST_STEP) | IN(ST_INIT),
                        "Terminate") != ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    f->st = ST_TERMINATED;
    return ATD_FMU_OK;
}
