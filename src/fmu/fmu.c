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
#include "fmu/fmu.h"

#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "atdrive/status.h"
#include "atdrive/version.h"
#include "model/scenario_blob.h"
#include "solver/root_locate.h"

/* The states of an instance (FMI 2.0 section 3.2.3, FMI 3.0 section 3.1 and 4.1). */
typedef enum fmu_state {
    ST_INSTANTIATED = 0,
    ST_INIT,
    ST_EVENT,      /* model exchange: event mode */
    ST_CONTINUOUS, /* model exchange: continuous-time mode */
    ST_STEP,       /* co-simulation: step mode */
    ST_TERMINATED,
    ST_ERROR
} fmu_state;

static const char *const state_names[] = {"instantiated", "initialization mode", "event mode",
                                          "continuous-time mode", "step mode", "terminated",
                                          "error"};

#define IN(s) (1u << (s))

struct atd_fmu {
    char name[128];
    atd_fmu_log_fn log;
    void *log_user;
    int logging_on;
    int cs;
    atd_ctx *ctx;
    atd_scenario *scn;
    atd_assembly *a;
    atd_model wrap;     /* the instance's model around the assembly's */
    atd_model_ops ops;  /* its callbacks */
    atd_fmu_layout lay;
    fmu_state st;
    double t0, t, t_floor;
    double *x, *dx, *g, *y, *u;
    double *pval;               /* parameter values set by the importer */
    unsigned char *pset;        /* 1: pval[k] set */
    atd_param_info *pinfo;      /* np */
    const char **pnames;        /* np, scratch for atd_assembly_set_params */
    double *pvals;              /* np, scratch */
    unsigned char *conn;        /* 1: input k set by the importer */
    const atd_profile **uprof;  /* the scenario's profile of input k, or NULL */
    int any_conn;
    int *roots;
    int *sref;
    atd_root_search rs;
    int built_dirty;     /* parameters set since the assembly was built */
    int initialized;     /* the model's initialize has run */
    int first_update;    /* the initial event iteration is still to come */
    int dx_valid, g_valid, y_valid;
    atd_solver_opts opts;
    /* Co-simulation with the fixed-step mode: one integrator for the run, restarted only
     * where a discrete input changed or a step left its grid. */
    atd_fixed *fx;
    double fx_t0;    /* the time of its last start: its grid is fx_t0 + k*step_s */
    int fx_restart;  /* 1: start it again at the next step */
};

/* ---- messages ------------------------------------------------------------------------- */

static void say(atd_fmu *f, atd_fmu_status status, const char *category, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));

static void say(atd_fmu *f, atd_fmu_status status, const char *category, const char *fmt, ...)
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

/* An error: the message, and the status returned to the importer. */
static atd_fmu_status fail(atd_fmu *f, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

static atd_fmu_status fail(atd_fmu *f, const char *fmt, ...)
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
static atd_fmu_status model_fail(atd_fmu *f, const char *what, int rc)
{
    f->st = ST_ERROR;
    const char *msg = atd_ctx_status(f->ctx) != ATD_OK ? atd_ctx_message(f->ctx) : "";
    fail(f, "%s failed (%d) at t = %.17g s: %s", what, rc, f->t, msg);
    atd_ctx_clear(f->ctx);
    return ATD_FMU_ERROR;
}

/* ATD_FMU_OK when the instance is in one of the states of mask, otherwise an error naming
 * the function and the state. */
static atd_fmu_status allowed(atd_fmu *f, unsigned mask, const char *function)
{
    if ((mask & IN(f->st)) != 0) {
        return ATD_FMU_OK;
    }
    return fail(f, "%s is not allowed in %s", function, state_names[f->st]);
}

atd_fmu_status atd_fmu_check_instantiated(atd_fmu *f, const char *function)
{
    return allowed(f, IN(ST_INSTANTIATED), function);
}

atd_fmu_status atd_fmu_unsupported(atd_fmu *f, const char *function)
{
    return fail(f, "%s is not supported by this FMU (docs/fmu.md)", function);
}

/* ---- the instance's model --------------------------------------------------------------- */

static const atd_model *inner(const atd_fmu *f)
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
    const atd_model *m = inner(f);
    return m->ops->set_inputs(m->self, t, f->u);
}

static int w_initialize(void *self, double t0, double *x)
{
    atd_fmu *f = self;
    const atd_model *m = inner(f);
    int rc = feed(f, t0);
    return rc != 0 ? rc : m->ops->initialize(m->self, t0, x);
}

static int w_set_inputs(void *self, double t, const double *u)
{
    const atd_model *m = inner(self);
    return m->ops->set_inputs(m->self, t, u);
}

static int w_derivatives(void *self, double t, const double *x, double *dxdt)
{
    atd_fmu *f = self;
    const atd_model *m = inner(f);
    int rc = feed(f, t);
    return rc != 0 ? rc : m->ops->derivatives(m->self, t, x, dxdt);
}

static int w_indicators(void *self, double t, const double *x, double *g)
{
    atd_fmu *f = self;
    const atd_model *m = inner(f);
    int rc = feed(f, t);
    return rc != 0 ? rc : m->ops->event_indicators(m->self, t, x, g);
}

static int w_event_update(void *self, double t, double *x, const int *roots)
{
    atd_fmu *f = self;
    const atd_model *m = inner(f);
    int rc = feed(f, t);
    return rc != 0 ? rc : m->ops->event_update(m->self, t, x, roots);
}

static double w_next_time_event(void *self, double t)
{
    atd_fmu *f = self;
    const atd_model *m = inner(f);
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
    const atd_model *m = inner(f);
    int rc = feed(f, t);
    return rc != 0 ? rc : m->ops->outputs(m->self, t, x, y);
}

static int w_energy_audit(void *self, double t, const double *x, atd_energy_audit *audit)
{
    const atd_model *m = inner(self);
    return m->ops->energy_audit(m->self, t, x, audit);
}

static void w_describe_mode(void *self, char *buf, size_t len)
{
    const atd_model *m = inner(self);
    if (m->ops->describe_mode != NULL) {
        m->ops->describe_mode(m->self, buf, len);
    } else if (len > 0) {
        buf[0] = '\0';
    }
}

static int w_jacobian(void *self, double t, const double *x, const double *dxdt, double *jac)
{
    atd_fmu *f = self;
    const atd_model *m = inner(f);
    int rc = feed(f, t);
    return rc != 0 ? rc : m->ops->jacobian(m->self, t, x, dxdt, jac);
}

/* The instance's model from the assembly's: its sizes and names, the callbacks above. */
static void wrap_model(atd_fmu *f)
{
    const atd_model *m = inner(f);
    f->ops = (atd_model_ops){.initialize = w_initialize,
                             .set_inputs = m->ops->set_inputs != NULL ? w_set_inputs : NULL,
                             .derivatives = w_derivatives,
                             .event_indicators = w_indicators,
                             .event_update = w_event_update,
                             .next_time_event = w_next_time_event,
                             .outputs = w_outputs,
                             .energy_audit = m->ops->energy_audit != NULL ? w_energy_audit : NULL,
                             .describe_mode = w_describe_mode,
                             .jacobian = m->ops->jacobian != NULL ? w_jacobian : NULL};
    f->wrap = *m;
    f->wrap.self = f;
    f->wrap.ops = &f->ops;
    f->wrap.ctx = f->ctx;
}

static void invalidate(atd_fmu *f)
{
    f->dx_valid = f->g_valid = f->y_valid = 0;
}

/* ---- create, build, destroy ------------------------------------------------------------- */

static unsigned char *read_file(atd_fmu *f, const char *path, size_t *len)
{
    FILE *fp = fopen(path, "rb");
    if (fp == NULL) {
        fail(f, "cannot open the FMU's scenario '%s'", path);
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
                fail(f, "out of memory reading '%s'", path);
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
        fail(f, "cannot read the FMU's scenario '%s'", path);
        return NULL;
    }
    *len = n;
    return buf;
}

/* A fresh assembly from the scenario with every parameter the importer set, applied
 * together (values that must agree, such as the gear ratios, may be set one by one). */
static atd_fmu_status build(atd_fmu *f)
{
    atd_assembly *a = atd_assembly_create(f->ctx, f->scn);
    if (a == NULL) {
        return model_fail(f, "building the assembly", -1);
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
        fail(f, "the parameters set do not make a valid model: %s", atd_ctx_message(f->ctx));
        atd_ctx_clear(f->ctx);
        return ATD_FMU_ERROR;
    }
    atd_assembly_destroy(f->a);
    f->a = a;
    wrap_model(f);
    f->built_dirty = 0;
    f->initialized = 0;
    invalidate(f);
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

static void *alloc_n(size_t n, size_t size, int *ok)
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
        fail(f, "out of memory");
        atd_fmu_destroy(f);
        return NULL;
    }
    if (resource_dir == NULL || resource_dir[0] == '\0') {
        fail(f, "no resource location: the FMU's scenario is in its resources folder");
        atd_fmu_destroy(f);
        return NULL;
    }
    char path[4096];
    size_t rl = strlen(resource_dir);
    int w = snprintf(path, sizeof path, "%s%s%s", resource_dir,
                     resource_dir[rl - 1] == '/' ? "" : "/", ATD_FMU_SCENARIO_FILE);
    if (w < 0 || (size_t)w >= sizeof path) {
        fail(f, "resource location too long");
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
        fail(f, "%s: %s", path, atd_ctx_message(f->ctx));
        atd_fmu_destroy(f);
        return NULL;
    }
    f->a = atd_assembly_create(f->ctx, f->scn);
    if (f->a == NULL) {
        fail(f, "cannot build the model: %s", atd_ctx_message(f->ctx));
        atd_fmu_destroy(f);
        return NULL;
    }
    wrap_model(f);
    const atd_model *m = inner(f);
    f->lay = atd_fmu_layout_of(m, atd_assembly_param_count(f->a));
    int ok = 1;
    f->x = alloc_n(f->lay.nx, sizeof *f->x, &ok);
    f->dx = alloc_n(f->lay.nx, sizeof *f->dx, &ok);
    f->g = alloc_n(f->lay.ng, sizeof *f->g, &ok);
    f->y = alloc_n(f->lay.ny, sizeof *f->y, &ok);
    f->u = alloc_n(f->lay.nu, sizeof *f->u, &ok);
    f->pval = alloc_n(f->lay.np, sizeof *f->pval, &ok);
    f->pset = alloc_n(f->lay.np, sizeof *f->pset, &ok);
    f->pinfo = alloc_n(f->lay.np, sizeof(atd_param_info), &ok);
    f->pnames = alloc_n(f->lay.np, sizeof *f->pnames, &ok);
    f->pvals = alloc_n(f->lay.np, sizeof *f->pvals, &ok);
    f->conn = alloc_n(f->lay.nu, sizeof *f->conn, &ok);
    /* an array of pointers */
    f->uprof = alloc_n(f->lay.nu, sizeof *f->uprof, &ok); /* NOLINT(bugprone-sizeof-expression) */
    f->roots = alloc_n(f->lay.ng, sizeof *f->roots, &ok);
    f->sref = alloc_n(f->lay.ng, sizeof *f->sref, &ok);
    if (!ok) {
        fail(f, "out of memory");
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
    if (build(f) != ATD_FMU_OK) {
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
static atd_fmu_status ensure_initialized(atd_fmu *f)
{
    if (f->built_dirty && build(f) != ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    if (!f->initialized) {
        int rc = f->wrap.ops->initialize(f, f->t0, f->x);
        if (rc != 0) {
            return model_fail(f, "the initial state", rc);
        }
        f->initialized = 1;
        f->first_update = 1;
        f->t = f->t_floor = f->t0;
        invalidate(f);
    }
    return ATD_FMU_OK;
}

atd_fmu_status atd_fmu_enter_init(atd_fmu *f, double t_start, int stop_defined, double t_stop)
{
    if (allowed(f, IN(ST_INSTANTIATED), "EnterInitializationMode") != ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    if (isnan(t_start)) {
        t_start = f->scn->t_start_s;
    }
    if (!isfinite(t_start) || fabs(t_start - f->scn->t_start_s) > 1e-9 * fmax(1.0, fabs(t_start))) {
        /* The profiles and the initial state are defined from the scenario's start. */
        return fail(f, "start time %.17g s: this FMU starts at the scenario's start time %.17g s",
                    t_start, f->scn->t_start_s);
    }
    if (stop_defined && !(t_stop > t_start)) {
        return fail(f, "stop time %.17g s is not after the start time %.17g s", t_stop, t_start);
    }
    f->st = ST_INIT;
    return ATD_FMU_OK;
}

atd_fmu_status atd_fmu_exit_init(atd_fmu *f)
{
    if (allowed(f, IN(ST_INIT), "ExitInitializationMode") != ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    if (ensure_initialized(f) != ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    if (f->cs) {
        /* The initial event iteration, as atd_simulate makes it at the start of a run. */
        int rc = f->wrap.ops->event_update(f, f->t, f->x, NULL);
        if (rc != 0) {
            return model_fail(f, "the initial event iteration", rc);
        }
        f->first_update = 0;
        invalidate(f);
        f->st = ST_STEP;
    } else {
        f->st = ST_EVENT;
    }
    return ATD_FMU_OK;
}

atd_fmu_status atd_fmu_terminate(atd_fmu *f)
{
    if (allowed(f, IN(ST_EVENT) | IN(ST_CONTINUOUS) | IN(ST_STEP) | IN(ST_INIT), "Terminate") !=
        ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    f->st = ST_TERMINATED;
    return ATD_FMU_OK;
}

/* ---- values ------------------------------------------------------------------------------ */

static atd_fmu_status eval_outputs(atd_fmu *f)
{
    if (!f->y_valid) {
        int rc = f->wrap.ops->outputs(f, f->t, f->x, f->y);
        if (rc != 0) {
            return model_fail(f, "the outputs", rc);
        }
        f->y_valid = 1;
    }
    return ATD_FMU_OK;
}

static atd_fmu_status eval_derivatives(atd_fmu *f)
{
    if (!f->dx_valid) {
        int rc = f->wrap.ops->derivatives(f, f->t, f->x, f->dx);
        if (rc < 0) {
            return model_fail(f, "the derivatives", rc);
        }
        if (rc > 0) {
            say(f, ATD_FMU_DISCARD, "logStatusDiscard",
                "the derivatives at t = %.17g s cannot be evaluated at this state: %s", f->t,
                atd_ctx_message(f->ctx));
            atd_ctx_clear(f->ctx);
            return ATD_FMU_DISCARD;
        }
        f->dx_valid = 1;
    }
    return ATD_FMU_OK;
}

static atd_fmu_status eval_indicators(atd_fmu *f)
{
    if (!f->g_valid && f->lay.ng > 0) {
        int rc = f->wrap.ops->event_indicators(f, f->t, f->x, f->g);
        if (rc != 0) {
            return model_fail(f, "the event indicators", rc);
        }
    }
    f->g_valid = 1;
    return ATD_FMU_OK;
}

/* The kind of the variable vr: 'r', 'i', 'b', or 0 for none. */
static char kind_of(const atd_fmu *f, unsigned vr)
{
    if (vr < f->lay.p0) {
        return 'r';
    }
    if (vr >= f->lay.count) {
        return 0;
    }
    atd_param_kind k = f->pinfo[vr - f->lay.p0].kind;
    if (k == ATD_PARAM_BOOL) {
        return 'b';
    }
    return k == ATD_PARAM_INT || k == ATD_PARAM_LONG ? 'i' : 'r';
}

static const char *kind_word(char kind)
{
    return kind == 'r' ? "real" : kind == 'i' ? "integer" : "boolean";
}

static atd_fmu_status check_refs(atd_fmu *f, char kind, const unsigned *vr, size_t n,
                                 const void *v, const char *what)
{
    if (n > 0 && (vr == NULL || v == NULL)) {
        return fail(f, "%s: null value reference or value array for %zu values", what, n);
    }
    for (size_t i = 0; i < n; i++) {
        char k = kind_of(f, vr[i]);
        if (k == 0) {
            return fail(f, "%s: unknown value reference %u (this FMU has 0 to %u)", what, vr[i],
                        f->lay.count - 1);
        }
        if (k != kind) {
            return fail(f, "%s: value reference %u is a %s variable, not a %s one", what, vr[i],
                        kind_word(k), kind_word(kind));
        }
    }
    return ATD_FMU_OK;
}

static int in_block(unsigned vr, unsigned lo, size_t n, size_t *index)
{
    if (vr >= lo && vr < lo + n) {
        *index = vr - lo;
        return 1;
    }
    return 0;
}

atd_fmu_status atd_fmu_get(atd_fmu *f, char kind, const unsigned *vr, size_t n, double *v)
{
    if (allowed(f, ~(IN(ST_INSTANTIATED)), "Get") != ATD_FMU_OK ||
        check_refs(f, kind, vr, n, v, "Get") != ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    if (f->st == ST_INIT && ensure_initialized(f) != ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    atd_fmu_status status = ATD_FMU_OK;
    for (size_t i = 0; i < n && status == ATD_FMU_OK; i++) {
        size_t k = 0;
        if (vr[i] == 0) {
            v[i] = f->t;
        } else if (in_block(vr[i], f->lay.y0, f->lay.ny, &k)) {
            status = eval_outputs(f);
            v[i] = f->y[k];
        } else if (in_block(vr[i], f->lay.u0, f->lay.nu, &k)) {
            v[i] = f->conn[k] || f->uprof[k] == NULL ? f->u[k] : atd_profile_eval(f->uprof[k], f->t);
        } else if (in_block(vr[i], f->lay.x0, f->lay.nx, &k)) {
            v[i] = f->x[k];
        } else if (in_block(vr[i], f->lay.dx0, f->lay.nx, &k)) {
            status = eval_derivatives(f);
            v[i] = f->dx[k];
        } else if (in_block(vr[i], f->lay.g0, f->lay.ng, &k)) {
            status = eval_indicators(f);
            v[i] = f->g[k];
        } else if (in_block(vr[i], f->lay.p0, f->lay.np, &k)) {
            if (f->pset[k]) {
                v[i] = f->pval[k];
            } else if (atd_assembly_get_param_at(f->a, k, &v[i]) != ATD_OK) {
                status = model_fail(f, "reading a parameter", -1);
            }
        }
    }
    return status;
}

static atd_fmu_status set_param(atd_fmu *f, size_t k, double value)
{
    const atd_param_info *p = &f->pinfo[k];
    int before = (IN(f->st) & (IN(ST_INSTANTIATED) | IN(ST_INIT))) != 0;
    if (!before && !p->tunable) {
        return fail(f, "parameter %s is fixed: it can be set before ExitInitializationMode "
                    "only (now in %s)", p->name, state_names[f->st]);
    }
    if (!before && f->st != ST_EVENT && f->st != ST_STEP) {
        return fail(f, "parameter %s is tunable: it can change in event mode (model "
                    "exchange) or between communication steps (co-simulation), not in %s",
                    p->name, state_names[f->st]);
    }
    int open_lo = p->min_open ? value <= p->min : value < p->min;
    int open_hi = p->max_open ? value >= p->max : value > p->max;
    if (!isfinite(value) || open_lo || open_hi) {
        return fail(f, "parameter %s = %.17g: out of range; allowed %s%.17g, %.17g%s %s", p->name,
                    value, p->min_open ? "(" : "[", p->min, p->max, p->max_open ? ")" : "]",
                    p->unit);
    }
    if (p->kind != ATD_PARAM_REAL && value != floor(value)) {
        return fail(f, "parameter %s = %.17g: must be %s", p->name, value,
                    p->kind == ATD_PARAM_BOOL ? "false or true" : "an integer");
    }
    double current = 0.0;
    if (f->pset[k]) {
        current = f->pval[k];
    } else if (atd_assembly_get_param_at(f->a, k, &current) != ATD_OK) {
        return model_fail(f, "reading a parameter", -1);
    }
    /* Setting a parameter to the value it has (the start value of modelDescription.xml, say)
     * changes nothing, so that the run stays the scenario's bit for bit. */
    if (value == current) {
        return ATD_FMU_OK;
    }
    if (!before) {
        /* A tunable parameter during the run: the assembly rebuilt with it, its modes kept;
         * a discontinuity of the equations, so the next step or event update starts as a run
         * does (the initial event iteration, the integrator started again). */
        const char *name = p->name;
        if (atd_assembly_set_params(f->a, 1, &name, &value) != ATD_OK) {
            atd_fmu_status s = fail(f, "parameter %s = %.17g at t = %.17g s: %s", p->name,
                                    value, f->t, atd_ctx_message(f->ctx));
            atd_ctx_clear(f->ctx);
            return s;
        }
        wrap_model(f);
        invalidate(f);
        f->fx_restart = 1;
        if (!f->cs) {
            f->first_update = 1;
        }
    } else {
        f->built_dirty = 1;
    }
    f->pval[k] = value;
    f->pset[k] = 1;
    return ATD_FMU_OK;
}

static atd_fmu_status set_input(atd_fmu *f, size_t k, double value)
{
    const atd_model *m = inner(f);
    const atd_var *var = &m->input_vars[k];
    const atd_input_info *info = &m->input_info[k];
    if (f->st == ST_TERMINATED || f->st == ST_ERROR) {
        return fail(f, "input %s cannot be set in %s", var->name, state_names[f->st]);
    }
    if (info->discrete && f->st == ST_CONTINUOUS) {
        return fail(f, "input %s is discrete: it can change in event mode only (FMI model "
                    "exchange), not in continuous-time mode", var->name);
    }
    if (!isfinite(value) || value < info->min || value > info->max ||
        (info->discrete && value != info->min && value != info->max)) {
        return fail(f, "input %s = %.17g at t = %.17g s: allowed %s %.17g%s%.17g%s %s", var->name,
                    value, f->t, info->discrete ? "the values" : "[", info->min,
                    info->discrete ? " and " : ", ", info->max, info->discrete ? "" : "]",
                    var->unit);
    }
    if (!f->conn[k] || (info->discrete && f->u[k] != value)) {
        /* A discrete input's change acts through the initial update of a new segment; an
         * input connected for the first time changes where the inputs and their time events
         * come from. */
        f->fx_restart = 1;
    }
    f->u[k] = value;
    f->conn[k] = 1;
    f->any_conn = 1;
    invalidate(f);
    return ATD_FMU_OK;
}

atd_fmu_status atd_fmu_set(atd_fmu *f, char kind, const unsigned *vr, size_t n, const double *v)
{
    if (check_refs(f, kind, vr, n, v, "Set") != ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    for (size_t i = 0; i < n; i++) {
        size_t k = 0;
        atd_fmu_status s = ATD_FMU_OK;
        if (in_block(vr[i], f->lay.u0, f->lay.nu, &k)) {
            s = set_input(f, k, v[i]);
        } else if (in_block(vr[i], f->lay.p0, f->lay.np, &k)) {
            s = set_param(f, k, v[i]);
        } else {
            s = fail(f, "Set: value reference %u is not an input or a parameter (it is "
                     "calculated by the FMU)", vr[i]);
        }
        if (s != ATD_FMU_OK) {
            return s;
        }
    }
    return ATD_FMU_OK;
}

/* ---- model exchange ---------------------------------------------------------------------- */

atd_fmu_status atd_fmu_set_time(atd_fmu *f, double t)
{
    if (allowed(f, IN(ST_EVENT) | IN(ST_CONTINUOUS), "SetTime") != ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    double tol = 1e-12 * fmax(1.0, fabs(f->t_floor));
    if (!isfinite(t) || t < f->t_floor - tol) {
        return fail(f, "SetTime(%.17g): time goes back before the last completed step or event "
                    "at %.17g s", t, f->t_floor);
    }
    if (t != f->t) {
        f->t = t;
        invalidate(f);
    }
    return ATD_FMU_OK;
}

static atd_fmu_status check_array(atd_fmu *f, const void *p, size_t n, size_t want,
                                  const char *what)
{
    if (n > 0 && p == NULL) {
        return fail(f, "%s: null array", what);
    }
    if (n != want) {
        return fail(f, "%s: %zu values, this FMU has %zu", what, n, want);
    }
    return ATD_FMU_OK;
}

atd_fmu_status atd_fmu_set_states(atd_fmu *f, const double *x, size_t nx)
{
    if (allowed(f, IN(ST_CONTINUOUS) | IN(ST_EVENT), "SetContinuousStates") != ATD_FMU_OK ||
        check_array(f, x, nx, f->lay.nx, "SetContinuousStates") != ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    for (size_t i = 0; i < nx; i++) {
        if (!isfinite(x[i])) {
            return fail(f, "SetContinuousStates: state %zu (%s) = %g is not finite", i,
                        inner(f)->state_names[i], x[i]);
        }
    }
    if (nx > 0 && memcmp(f->x, x, nx * sizeof *x) != 0) {
        memcpy(f->x, x, nx * sizeof *x);
        invalidate(f);
    }
    return ATD_FMU_OK;
}

static const unsigned me_after_init =
    IN(ST_INIT) | IN(ST_EVENT) | IN(ST_CONTINUOUS) | IN(ST_TERMINATED) | IN(ST_ERROR);

atd_fmu_status atd_fmu_get_states(atd_fmu *f, double *x, size_t nx)
{
    if (allowed(f, me_after_init, "GetContinuousStates") != ATD_FMU_OK ||
        check_array(f, x, nx, f->lay.nx, "GetContinuousStates") != ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    if (f->st == ST_INIT && ensure_initialized(f) != ATD_FMU_OK) {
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
    const atd_model *m = inner(f);
    for (size_t i = 0; i < nx; i++) {
        x[i] = m->x_nominal != NULL ? m->x_nominal[i] : 1.0;
    }
    return ATD_FMU_OK;
}

atd_fmu_status atd_fmu_get_derivatives(atd_fmu *f, double *dx, size_t nx)
{
    if (allowed(f, me_after_init, "GetDerivatives") != ATD_FMU_OK ||
        check_array(f, dx, nx, f->lay.nx, "GetDerivatives") != ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    if (f->st == ST_INIT && ensure_initialized(f) != ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    atd_fmu_status s = eval_derivatives(f);
    if (s == ATD_FMU_OK && nx > 0) {
        memcpy(dx, f->dx, nx * sizeof *dx);
    }
    return s;
}

atd_fmu_status atd_fmu_get_indicators(atd_fmu *f, double *g, size_t ng)
{
    if (allowed(f, me_after_init, "GetEventIndicators") != ATD_FMU_OK ||
        check_array(f, g, ng, f->lay.ng, "GetEventIndicators") != ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    if (f->st == ST_INIT && ensure_initialized(f) != ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    atd_fmu_status s = eval_indicators(f);
    if (s == ATD_FMU_OK && ng > 0) {
        memcpy(g, f->g, ng * sizeof *g);
    }
    return s;
}

atd_fmu_status atd_fmu_completed_step(atd_fmu *f, int *enter_event_mode)
{
    if (allowed(f, IN(ST_CONTINUOUS), "CompletedIntegratorStep") != ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    if (enter_event_mode == NULL) {
        return fail(f, "CompletedIntegratorStep: null output argument");
    }
    if (eval_indicators(f) != ATD_FMU_OK) {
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
    if (allowed(f, IN(ST_CONTINUOUS) | IN(ST_EVENT), "EnterEventMode") != ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    f->st = ST_EVENT;
    f->t_floor = f->t;
    return ATD_FMU_OK;
}

atd_fmu_status atd_fmu_update_discrete(atd_fmu *f, int *states_changed, double *next_time)
{
    if (allowed(f, IN(ST_EVENT), "NewDiscreteStates/UpdateDiscreteStates") != ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    if (states_changed == NULL || next_time == NULL) {
        return fail(f, "NewDiscreteStates/UpdateDiscreteStates: null output argument");
    }
    const int *roots = NULL;
    if (!f->first_update && f->lay.ng > 0) {
        if (eval_indicators(f) != ATD_FMU_OK) {
            return ATD_FMU_ERROR;
        }
        if (atd_root_crossed(&f->rs, f->g)) {
            atd_root_directions(&f->rs, f->g, f->roots);
            roots = f->roots;
        }
    }
    int rc = f->wrap.ops->event_update(f, f->t, f->x, roots);
    if (rc != 0) {
        return model_fail(f, "the event update", rc);
    }
    if (f->logging_on) {
        char mode[256];
        w_describe_mode(f, mode, sizeof mode);
        mode[sizeof mode - 1] = '\0';
        say(f, ATD_FMU_OK, "logEvents", "event update at t = %.17g s (%s): %s", f->t,
            f->first_update ? "initial" : roots != NULL ? "state event" : "time event", mode);
    }
    f->first_update = 0;
    invalidate(f);
    if (eval_indicators(f) != ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    atd_root_reset(&f->rs, f->g);
    for (size_t i = 0; i < f->lay.nx; i++) {
        if (!isfinite(f->x[i])) {
            f->st = ST_ERROR;
            return fail(f, "the event update at t = %.17g s left state %s non-finite", f->t,
                        inner(f)->state_names[i]);
        }
    }
    /* Reported after every update, whether it projected the states or not: an update that
     * switches a mode changes the right-hand side, and importers restart their solver on this
     * flag alone (fmusim does); a solver that went on would integrate the old mode. */
    *states_changed = 1;
    *next_time = w_next_time_event(f, f->t);
    return ATD_FMU_OK;
}

atd_fmu_status atd_fmu_enter_continuous_mode(atd_fmu *f)
{
    if (allowed(f, IN(ST_EVENT), "EnterContinuousTimeMode") != ATD_FMU_OK) {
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
            return model_fail(f, "the fixed-step integrator", -1);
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
            return model_fail(f, "the step", rc);
        }
        f->fx_t0 = f->t;
        f->fx_restart = 0;
    }
    double tol = 1e-9 * step;
    while (atd_fixed_time(f->fx) < t_end - tol) {
        int rc = atd_fixed_step(f->fx);
        if (rc != ATD_OK) {
            f->fx_restart = 1;
            return model_fail(f, "the step", rc);
        }
    }
    memcpy(f->x, atd_fixed_state(f->fx), f->lay.nx * sizeof *f->x);
    f->t = t_end;
    f->t_floor = t_end;
    invalidate(f);
    return ATD_FMU_OK;
}

atd_fmu_status atd_fmu_do_step(atd_fmu *f, double t, double h)
{
    if (allowed(f, IN(ST_STEP), "DoStep") != ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    double tol = 1e-9 * fmax(1.0, fabs(f->t));
    if (!isfinite(t) || fabs(t - f->t) > tol) {
        return fail(f, "DoStep at currentCommunicationPoint %.17g s: the FMU is at %.17g s "
                    "(time must go on from the last step)", t, f->t);
    }
    if (!isfinite(h) || !(h > 0.0)) {
        return fail(f, "DoStep: communication step size %.17g s must be finite and > 0", h);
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
        return model_fail(f, "the step", rc);
    }
    f->t = t_end;
    f->t_floor = t_end;
    f->fx_restart = 1;
    invalidate(f);
    return ATD_FMU_OK;
}

/* ---- FMU state ----------------------------------------------------------------------------
 *
 * An FMU state is one flat block, the same bytes in memory and serialized (fmu.h):
 *   0  "ATDFMUST", uint32 format version, uint32 1 for co-simulation
 *  16  uint64 size of the block
 *  24  uint64 FNV-1a of the bytes from 40 on (a corrupted block is refused)
 *  32  uint64 tag: FNV-1a of the atdrive version and the instance's counts (nx, nu, ng, np,
 *      ny), so that a block of another FMU or another build is refused
 *  40  the instance: its state, time, flags; x, the inputs, the parameters set, the
 *      indicators' reference signs; then the assembly's state (atd_assembly_state_save),
 *      size-prefixed, empty before the model's initialize. */

#define FMU_STATE_VERSION 1u
#define FMU_STATE_HEADER 40u

static const char fmu_state_magic[8] = {'A', 'T', 'D', 'F', 'M', 'U', 'S', 'T'};

static uint64_t fnv64(uint64_t h, const void *p, size_t n)
{
    const unsigned char *b = p;
    for (size_t i = 0; i < n; i++) {
        h ^= b[i];
        h *= 1099511628211ULL;
    }
    return h;
}

#define FNV64_BASIS 14695981039346656037ULL

/* FNV-1a of the 8 bytes of v, least significant first. */
static uint64_t fnv64_u(uint64_t h, uint64_t v)
{
    for (int i = 0; i < 8; i++) {
        h ^= (v >> (8 * i)) & 0xffu;
        h *= 1099511628211ULL;
    }
    return h;
}

static uint64_t state_tag(const atd_fmu *f)
{
    const char *v = atd_version();
    uint64_t h = fnv64(FNV64_BASIS, v, strlen(v));
    const size_t counts[5] = {f->lay.nx, f->lay.nu, f->lay.ng, f->lay.np, f->lay.ny};
    for (int i = 0; i < 5; i++) {
        h = fnv64_u(h, (uint64_t)counts[i]);
    }
    return h;
}

/* The instance's fields in the block, in this order (put or get by one walk). */
typedef struct cursor {
    unsigned char *p;
    const unsigned char *q;
    size_t at;
} cursor;

static void io(cursor *c, void *v, size_t n)
{
    if (n == 0) {
        return;
    }
    if (c->p != NULL) {
        memcpy(c->p + c->at, v, n);
    } else if (c->q != NULL) {
        memcpy(v, c->q + c->at, n);
    }
    c->at += n;
}

typedef struct fmu_snap {
    int32_t st, initialized, first_update, any_conn, n_unsigned, wake_pending;
    double t, t_floor;
    uint64_t model_len;
} fmu_snap;

/* The walk over the body: snap, then the arrays of the instance (or of a scratch copy). */
static void walk(cursor *c, fmu_snap *s, double *x, double *u, double *pval, unsigned char *conn,
                 unsigned char *pset, int *sref, const atd_fmu_layout *l)
{
    io(c, s, sizeof *s);
    io(c, x, l->nx * sizeof *x);
    io(c, u, l->nu * sizeof *u);
    io(c, pval, l->np * sizeof *pval);
    io(c, conn, l->nu);
    io(c, pset, l->np);
    io(c, sref, l->ng * sizeof *sref);
}

static size_t body_size(const atd_fmu_layout *l)
{
    return sizeof(fmu_snap) + (l->nx + l->nu + l->np) * sizeof(double) + l->nu + l->np +
           l->ng * sizeof(int);
}

atd_fmu_status atd_fmu_state_get(atd_fmu *f, void **state)
{
    if (allowed(f, ~IN(ST_ERROR), "GetFMUstate") != ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    if (state == NULL) {
        return fail(f, "GetFMUstate: null FMU state pointer");
    }
    fmu_snap s = {(int32_t)f->st, f->initialized, f->first_update, f->any_conn,
                  (int32_t)f->rs.n_unsigned, f->rs.wake_pending, f->t, f->t_floor, 0};
    s.model_len = f->initialized ? atd_assembly_state_size(f->a) : 0;
    size_t total = FMU_STATE_HEADER + body_size(&f->lay) + (size_t)s.model_len;
    unsigned char *b = realloc(*state, total);
    if (b == NULL) {
        return fail(f, "GetFMUstate: out of memory (%zu bytes)", total);
    }
    *state = b;
    cursor c = {b + FMU_STATE_HEADER, NULL, 0};
    walk(&c, &s, f->x, f->u, f->pval, f->conn, f->pset, f->sref, &f->lay);
    if (s.model_len > 0 && atd_assembly_state_save(f->a, b + FMU_STATE_HEADER + c.at,
                                                   (size_t)s.model_len) != ATD_OK) {
        return model_fail(f, "saving the model's state", -1);
    }
    uint32_t version = FMU_STATE_VERSION, cs = (uint32_t)f->cs;
    uint64_t size = total, tag = state_tag(f);
    uint64_t sum = fnv64(FNV64_BASIS, b + FMU_STATE_HEADER, total - FMU_STATE_HEADER);
    memcpy(b, fmu_state_magic, 8);
    memcpy(b + 8, &version, 4);
    memcpy(b + 12, &cs, 4);
    memcpy(b + 16, &size, 8);
    memcpy(b + 24, &sum, 8);
    memcpy(b + 32, &tag, 8);
    return ATD_FMU_OK;
}

size_t atd_fmu_state_bytes(const void *state)
{
    uint64_t size = 0;
    if (state != NULL && memcmp(state, fmu_state_magic, 8) == 0) {
        memcpy(&size, (const unsigned char *)state + 16, 8);
    }
    return (size_t)size;
}

atd_fmu_status atd_fmu_state_check(atd_fmu *f, const void *state, size_t len,
                                   const char *function)
{
    const unsigned char *b = state;
    if (b == NULL) {
        return fail(f, "%s: null FMU state", function);
    }
    if (len < FMU_STATE_HEADER || memcmp(b, fmu_state_magic, 8) != 0) {
        return fail(f, "%s: not a state of an atdrive FMU (%zu bytes, no \"ATDFMUST\" header)",
                    function, len);
    }
    uint32_t version, cs;
    uint64_t size, sum, tag;
    memcpy(&version, b + 8, 4);
    memcpy(&cs, b + 12, 4);
    memcpy(&size, b + 16, 8);
    memcpy(&sum, b + 24, 8);
    memcpy(&tag, b + 32, 8);
    if (version != FMU_STATE_VERSION || tag != state_tag(f)) {
        return fail(f, "%s: a state of another FMU or another build of it (format %u; this is "
                    "atdrive %s, format %u, with %zu states, %zu inputs, %zu parameters)",
                    function, (unsigned)version, atd_version(), FMU_STATE_VERSION, f->lay.nx,
                    f->lay.nu, f->lay.np);
    }
    if (cs != (uint32_t)f->cs) {
        return fail(f, "%s: a state of a %s instance; this one is %s", function,
                    cs ? "co-simulation" : "model-exchange",
                    f->cs ? "co-simulation" : "model exchange");
    }
    size_t body = body_size(&f->lay);
    if (size != len || size < FMU_STATE_HEADER + body ||
        fnv64(FNV64_BASIS, b + FMU_STATE_HEADER, len - FMU_STATE_HEADER) != sum) {
        return fail(f, "%s: the FMU state is corrupted (%zu bytes, %llu recorded, or its "
                    "checksum does not match)", function, len, (unsigned long long)size);
    }
    fmu_snap s;
    memcpy(&s, b + FMU_STATE_HEADER, sizeof s);
    if (FMU_STATE_HEADER + body + s.model_len != size || s.st < ST_INSTANTIATED ||
        s.st >= ST_ERROR || (s.model_len > 0) != (s.initialized != 0)) {
        return fail(f, "%s: the FMU state is corrupted (its fields do not agree)", function);
    }
    return ATD_FMU_OK;
}

atd_fmu_status atd_fmu_state_set(atd_fmu *f, const void *state)
{
    if (atd_fmu_state_check(f, state, atd_fmu_state_bytes(state), "SetFMUstate") != ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    const unsigned char *b = state;
    const atd_fmu_layout *l = &f->lay;
    /* read into scratch, build the assembly, and only then change the instance */
    int ok = 1;
    double *x = alloc_n(l->nx, sizeof *x, &ok), *u = alloc_n(l->nu, sizeof *u, &ok);
    double *pval = alloc_n(l->np, sizeof *pval, &ok);
    unsigned char *conn = alloc_n(l->nu, 1, &ok), *pset = alloc_n(l->np, 1, &ok);
    int *sref = alloc_n(l->ng, sizeof *sref, &ok);
    fmu_snap s = {0};
    atd_assembly *a = NULL;
    atd_fmu_status status = ATD_FMU_OK;
    if (!ok) {
        status = fail(f, "SetFMUstate: out of memory");
    }
    if (status == ATD_FMU_OK) {
        cursor c = {NULL, b + FMU_STATE_HEADER, 0};
        walk(&c, &s, x, u, pval, conn, pset, sref, l);
        size_t n = 0;
        for (size_t k = 0; k < l->np; k++) {
            if (pset[k]) {
                f->pnames[n] = f->pinfo[k].name;
                f->pvals[n] = pval[k];
                n++;
            }
        }
        a = atd_assembly_create(f->ctx, f->scn);
        if (a == NULL || (n > 0 && atd_assembly_set_params(a, n, f->pnames, f->pvals) != ATD_OK) ||
            (s.model_len > 0 &&
             atd_assembly_state_restore(a, b + FMU_STATE_HEADER + c.at, (size_t)s.model_len) !=
                 ATD_OK)) {
            status = fail(f, "SetFMUstate: %s", atd_ctx_message(f->ctx));
            atd_ctx_clear(f->ctx);
        }
    }
    if (status == ATD_FMU_OK) {
        atd_assembly_destroy(f->a);
        f->a = a;
        a = NULL;
        wrap_model(f);
        f->st = (fmu_state)s.st;
        f->initialized = s.initialized;
        f->first_update = s.first_update;
        f->any_conn = s.any_conn;
        f->rs.n_unsigned = (size_t)s.n_unsigned;
        f->rs.wake_pending = s.wake_pending;
        f->t = s.t;
        f->t_floor = s.t_floor;
        memcpy(f->x, x, l->nx * sizeof *x);
        memcpy(f->u, u, l->nu * sizeof *u);
        memcpy(f->pval, pval, l->np * sizeof *pval);
        memcpy(f->conn, conn, l->nu);
        memcpy(f->pset, pset, l->np);
        memcpy(f->sref, sref, l->ng * sizeof *sref);
        f->built_dirty = 0;
        /* the fixed-step integrator starts again from the state (its grid from its time) */
        f->fx_restart = 1;
        invalidate(f);
    }
    atd_assembly_destroy(a);
    free(x);
    free(u);
    free(pval);
    free(conn);
    free(pset);
    free(sref);
    return status;
}

atd_fmu_status atd_fmu_state_free(atd_fmu *f, void **state)
{
    (void)f;
    if (state != NULL) {
        free(*state);
        *state = NULL;
    }
    return ATD_FMU_OK;
}

atd_fmu_status atd_fmu_state_size(atd_fmu *f, const void *state, size_t *size)
{
    if (size == NULL) {
        return fail(f, "SerializedFMUstateSize: null size argument");
    }
    if (atd_fmu_state_check(f, state, atd_fmu_state_bytes(state), "SerializedFMUstateSize") !=
        ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    *size = atd_fmu_state_bytes(state);
    return ATD_FMU_OK;
}

atd_fmu_status atd_fmu_state_serialize(atd_fmu *f, const void *state, void *buf, size_t size)
{
    if (atd_fmu_state_check(f, state, atd_fmu_state_bytes(state), "SerializeFMUstate") !=
        ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    size_t n = atd_fmu_state_bytes(state);
    if (buf == NULL || size < n) {
        return fail(f, "SerializeFMUstate: a buffer of %zu bytes; the state takes %zu "
                    "(SerializedFMUstateSize)", buf == NULL ? (size_t)0 : size, n);
    }
    memcpy(buf, state, n);
    return ATD_FMU_OK;
}

atd_fmu_status atd_fmu_state_deserialize(atd_fmu *f, const void *buf, size_t size, void **state)
{
    if (state == NULL) {
        return fail(f, "DeSerializeFMUstate: null FMU state pointer");
    }
    if (atd_fmu_state_check(f, buf, size, "DeSerializeFMUstate") != ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    unsigned char *b = malloc(size);
    if (b == NULL) {
        return fail(f, "DeSerializeFMUstate: out of memory (%zu bytes)", size);
    }
    memcpy(b, buf, size);
    *state = b;
    return ATD_FMU_OK;
}
