/* The FMUs of `atdrive fmu` (docs/fmu.md), loaded as an importer loads them: the test exports
 * a rig and a driveline scenario with the command-line tool, unzips each FMU (libzip), checks
 * its model description against the model's own tables, dlopens its shared library and
 *  - runs model exchange (FMI 2.0) with the library's CVODE driver as the importer's
 *    integrator: the FMU's states, event indicators and event update behind an atd_model of
 *    the FMI calls, whose events the integrator locates itself; the outputs must match
 *    atd_run_scenario of the same scenario within 1e-4 of each column's scale;
 *  - runs co-simulation (FMI 2.0 and 3.0) with communication steps of 1, 10 and 100 output
 *    intervals, the outputs within 3e-2 of the scale (each step restarts the solver, whose
 *    error the tolerances bound per step, not per run);
 *  - runs two instances side by side in one process, and one after fmi2Reset: the same
 *    outputs as one alone, bit for bit;
 *  - sets a parameter (the vehicle's mass) and gets what atd_scenario_set_param gives;
 *  - makes the calls the standard forbids (wrong order, null pointers, values out of range,
 *    time going back, unknown references) and expects an error status with a message through
 *    the logger, and no crash. */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "atdrive/assembly.h"
#include "atdrive/io.h"
#include "atdrive/solver.h"
#include "atdrive/status.h"
#include "fmi2Functions.h"
#include "fmi3FunctionTypes.h"
#include "fmu/fmu.h"
#include "test_util.h"

#ifdef ATD_HAVE_LIBZIP
#include <zip.h>

#define MAX_ROWS 200000
#define MAX_Y 64

/* ---- the rows of a run --------------------------------------------------------------------- */

typedef struct rows {
    size_t n, ny;
    double *t;
    double *y; /* n * ny */
} rows;

/* How many of the n doubles differ in their bits (a NaN equals the same NaN). */
static size_t differing(const double *a, const double *b, size_t n)
{
    size_t d = 0;
    for (size_t i = 0; i < n; i++) {
        uint64_t ua = 0, ub = 0;
        memcpy(&ua, &a[i], sizeof ua);
        memcpy(&ub, &b[i], sizeof ub);
        d += ua != ub;
    }
    return d;
}

static void rows_add(rows *r, double t, const double *y, size_t ny)
{
    if (r->n >= MAX_ROWS) {
        return;
    }
    if (r->t == NULL) {
        r->t = malloc((size_t)MAX_ROWS * sizeof *r->t);
        r->y = malloc((size_t)MAX_ROWS * MAX_Y * sizeof *r->y);
    }
    r->ny = ny;
    r->t[r->n] = t;
    memcpy(r->y + r->n * MAX_Y, y, ny * sizeof *y);
    r->n++;
}

static void rows_free(rows *r)
{
    free(r->t);
    free(r->y);
    memset(r, 0, sizeof *r);
}

/* Sample rows only: a run's rows on its output grid. */
static int on_row(void *user, double t, const double *y, size_t ny, atd_row_kind kind)
{
    rows *r = user;
    if (kind == ATD_ROW_SAMPLE) {
        rows_add(r, t, y, ny);
    }
    return 0;
}

/* The index of the row of ref at time t, or ref->n. */
static size_t row_index(const rows *ref, double t)
{
    size_t lo = 0, hi = ref->n;
    while (lo < hi) {
        size_t mid = (lo + hi) / 2;
        if (ref->t[mid] < t - 1e-9) {
            lo = mid + 1;
        } else {
            hi = mid;
        }
    }
    return lo < ref->n && fabs(ref->t[lo] - t) < 1e-9 ? lo : ref->n;
}

/* The largest difference of got to ref at the times both have, relative to each column's
 * largest magnitude in ref; columns in skip (comma-separated names) are left out. A value is
 * compared with the reference's at its time and at the grid points either side, the smallest
 * difference counting: an event that moved by less than an output interval (a flag that
 * switches one row earlier) is not a difference. */
static double largest_difference(const rows *ref, const rows *got, const atd_var *vars,
                                 const char *skip, size_t *common, char *worst, size_t len)
{
    double scale[MAX_Y] = {0};
    for (size_t i = 0; i < ref->n; i++) {
        for (size_t j = 0; j < ref->ny; j++) {
            scale[j] = fmax(scale[j], fabs(ref->y[i * MAX_Y + j]));
        }
    }
    double w = 0.0;
    *common = 0;
    for (size_t i = 0; i < got->n; i++) {
        size_t at = row_index(ref, got->t[i]);
        if (at == ref->n) {
            continue;
        }
        (*common)++;
        for (size_t j = 0; j < ref->ny; j++) {
            char key[80];
            snprintf(key, sizeof key, ",%s,", vars[j].name);
            if (skip != NULL && strstr(skip, key) != NULL) {
                continue;
            }
            double d = INFINITY;
            for (size_t q = at > 0 ? at - 1 : at; q <= at + 1 && q < ref->n; q++) {
                d = fmin(d, fabs(got->y[i * MAX_Y + j] - ref->y[q * MAX_Y + j]));
            }
            d /= fmax(scale[j], 1e-9);
            if (d > w) {
                w = d;
                snprintf(worst, len, "%s at t = %.6g s", vars[j].name, got->t[i]);
            }
        }
    }
    return w;
}

/* ---- the FMU on disk ------------------------------------------------------------------------- */

typedef struct fmu_files {
    char dir[1024];     /* the unzipped FMU */
    char so[1200];
    char *xml;
} fmu_files;

static int unzip_all(const char *fmu, const char *dir)
{
    int err = 0;
    zip_t *z = zip_open(fmu, ZIP_RDONLY, &err);
    if (z == NULL) {
        return -1;
    }
    zip_int64_t n = zip_get_num_entries(z, 0);
    for (zip_int64_t i = 0; i < n; i++) {
        const char *name = zip_get_name(z, (zip_uint64_t)i, 0);
        char path[2048];
        snprintf(path, sizeof path, "%s/%s", dir, name);
        for (char *p = path + strlen(dir) + 1; *p != '\0'; p++) {
            if (*p == '/') {
                *p = '\0';
                mkdir(path, 0755);
                *p = '/';
            }
        }
        zip_file_t *f = zip_fopen_index(z, (zip_uint64_t)i, 0);
        FILE *out = fopen(path, "wb");
        if (f == NULL || out == NULL) {
            if (f != NULL) {
                zip_fclose(f);
            }
            if (out != NULL) {
                fclose(out);
            }
            zip_close(z);
            return -1;
        }
        char buf[65536];
        zip_int64_t got;
        while ((got = zip_fread(f, buf, sizeof buf)) > 0) {
            fwrite(buf, 1, (size_t)got, out);
        }
        zip_fclose(f);
        fclose(out);
    }
    zip_close(z);
    return 0;
}

static int export_fmu_with(const char *scenario, int fmi, const char *name, const char *extra,
                           fmu_files *ff)
{
    char fmu[1024], cmd[8192];
    snprintf(fmu, sizeof fmu, "%s/tests/fmu_work/%s.fmu", ATD_BINARY_DIR, name);
    snprintf(ff->dir, sizeof ff->dir, "%s/tests/fmu_work/%s", ATD_BINARY_DIR, name);
    snprintf(cmd, sizeof cmd,
             "mkdir -p '%s' && rm -rf '%s' && mkdir -p '%s' && '%s' fmu '%s/%s' --fmi %d --kind both "
             "%s --out '%s' > /dev/null",
             ff->dir, ff->dir, ff->dir, ATD_CLI, ATD_SOURCE_DIR, scenario, fmi, extra, fmu);
    /* the command-line tool as a user runs it */
    if (system(cmd) != 0 || unzip_all(fmu, ff->dir) != 0) { /* NOLINT(cert-env33-c) */
        fprintf(stderr, "export or unzip of %s failed\n", fmu);
        return -1;
    }
    char xml[1200];
    snprintf(xml, sizeof xml, "%s/modelDescription.xml", ff->dir);
    ff->xml = atd_test_read_text(xml);
    return ff->xml != NULL ? 0 : -1;
}

static int export_fmu(const char *scenario, int fmi, const char *name, fmu_files *ff)
{
    return export_fmu_with(scenario, fmi, name, "", ff);
}

/* Number of occurrences of needle in text. */
static size_t count(const char *text, const char *needle)
{
    size_t n = 0;
    for (const char *p = strstr(text, needle); p != NULL; p = strstr(p + 1, needle)) {
        n++;
    }
    return n;
}

/* The model description agrees with the model: variables in value-reference order, every
 * output column with its unit, the counts of the structure. */
static void check_description(const fmu_files *ff, int fmi, const atd_scenario *s,
                              const atd_model *m, size_t np)
{
    const char *x = ff->xml;
    atd_fmu_layout l = atd_fmu_layout_of(m, np);
    ATD_CHECK(atd_test_contains(x, fmi == 2 ? "fmiVersion=\"2.0\"" : "fmiVersion=\"3.0\""));
    ATD_CHECK(atd_test_contains(x, "<ModelExchange modelIdentifier=\""));
    ATD_CHECK(atd_test_contains(x, "<CoSimulation modelIdentifier=\""));
    size_t nvar = fmi == 2 ? count(x, "<ScalarVariable ")
                           : count(x, "<Float64 ") + count(x, "<Int32 ") + count(x, "<Boolean ");
    ATD_CHECK(nvar == l.count);
    /* every value reference once among the variables (FMI 3's structure names them again) */
    for (unsigned vr = 0; vr < l.count; vr++) {
        char want[64];
        snprintf(want, sizeof want, "valueReference=\"%u\"", vr);
        ATD_CHECK(fmi == 2 ? count(x, want) == 1 : count(x, want) >= 1);
    }
    for (size_t j = 0; j < m->ny; j++) {
        char want[256];
        snprintf(want, sizeof want, "name=\"%s\" valueReference=\"%u\"", m->output_vars[j].name,
                 l.y0 + (unsigned)j);
        ATD_CHECK(atd_test_contains(x, want));
    }
    if (fmi == 2) {
        char want[64];
        snprintf(want, sizeof want, "numberOfEventIndicators=\"%zu\"", m->ng);
        ATD_CHECK(atd_test_contains(x, want));
        ATD_CHECK(count(x, "derivative=\"") == m->nx);
        ATD_CHECK(count(x, "<Unknown index=") == m->ny + m->nx + m->ny + 2 * m->nx);
    } else {
        ATD_CHECK(count(x, "<EventIndicator ") == m->ng);
        ATD_CHECK(count(x, "<ContinuousStateDerivative ") == m->nx);
        ATD_CHECK(count(x, "<Output ") == m->ny);
    }
    ATD_CHECK(count(x, "causality=\"parameter\"") == np);
    ATD_CHECK(count(x, "causality=\"input\"") == m->nu);
    /* the tunable parameters (atd_param_info.tunable) and only they are variability
     * "tunable"; a driveline has some (the vehicle's mass among them), a rig its lock-up's
     * and the converter's losses */
    size_t ntun = 0;
    atd_ctx *ctx = atd_ctx_create();
    atd_assembly *a = atd_assembly_create(ctx, s);
    for (size_t k = 0; a != NULL && k < np; k++) {
        atd_param_info info;
        ATD_CHECK_STATUS(atd_assembly_param_info(a, k, &info), ATD_OK);
        char want[256];
        snprintf(want, sizeof want, "name=\"%s\" valueReference=\"%u\"", info.name,
                 l.p0 + (unsigned)k);
        const char *at = strstr(x, want);
        const char *end = at != NULL ? strchr(at, '>') : NULL;
        const char *var = at != NULL ? strstr(at, "variability=\"tunable\"") : NULL;
        ATD_CHECK(at != NULL && end != NULL);
        ATD_CHECK(info.tunable ? var != NULL && var < end : var == NULL || var > end);
        ntun += info.tunable ? 1 : 0;
    }
    ATD_CHECK(count(x, "variability=\"tunable\"") == ntun);
    ATD_CHECK(ntun > (s->kind == ATD_SCENARIO_DRIVELINE ? 20u : 5u) && ntun < np / 2);
    atd_assembly_destroy(a);
    atd_ctx_destroy(ctx);
    char stop[96];
    snprintf(stop, sizeof stop, "stopTime=\"%.17g\"", s->t_start_s + s->duration_s);
    ATD_CHECK(atd_test_contains(x, stop));
}

/* ---- the FMI 2 functions of a loaded library ---------------------------------------------- */

typedef struct fmi2_api {
    void *lib;
    fmi2InstantiateTYPE *Instantiate;
    fmi2FreeInstanceTYPE *FreeInstance;
    fmi2SetupExperimentTYPE *SetupExperiment;
    fmi2EnterInitializationModeTYPE *EnterInitializationMode;
    fmi2ExitInitializationModeTYPE *ExitInitializationMode;
    fmi2TerminateTYPE *Terminate;
    fmi2ResetTYPE *Reset;
    fmi2GetRealTYPE *GetReal;
    fmi2SetRealTYPE *SetReal;
    fmi2EnterEventModeTYPE *EnterEventMode;
    fmi2NewDiscreteStatesTYPE *NewDiscreteStates;
    fmi2EnterContinuousTimeModeTYPE *EnterContinuousTimeMode;
    fmi2CompletedIntegratorStepTYPE *CompletedIntegratorStep;
    fmi2SetTimeTYPE *SetTime;
    fmi2SetContinuousStatesTYPE *SetContinuousStates;
    fmi2GetDerivativesTYPE *GetDerivatives;
    fmi2GetEventIndicatorsTYPE *GetEventIndicators;
    fmi2GetContinuousStatesTYPE *GetContinuousStates;
    fmi2DoStepTYPE *DoStep;
    fmi2GetFMUstateTYPE *GetFMUstate;
    fmi2SetFMUstateTYPE *SetFMUstate;
    fmi2FreeFMUstateTYPE *FreeFMUstate;
    fmi2SerializedFMUstateSizeTYPE *SerializedFMUstateSize;
    fmi2SerializeFMUstateTYPE *SerializeFMUstate;
    fmi2DeSerializeFMUstateTYPE *DeSerializeFMUstate;
} fmi2_api;

static int load2(const char *so, fmi2_api *f)
{
    f->lib = dlopen(so, RTLD_NOW | RTLD_LOCAL);
    if (f->lib == NULL) {
        fprintf(stderr, "dlopen %s: %s\n", so, dlerror());
        return -1;
    }
#define SYM(name)                                                        \
    do {                                                                 \
        *(void **)(&f->name) = dlsym(f->lib, "fmi2" #name);              \
        if (f->name == NULL) {                                           \
            fprintf(stderr, "fmi2" #name " missing\n");                  \
            return -1;                                                   \
        }                                                                \
    } while (0)
    SYM(Instantiate);
    SYM(FreeInstance);
    SYM(SetupExperiment);
    SYM(EnterInitializationMode);
    SYM(ExitInitializationMode);
    SYM(Terminate);
    SYM(Reset);
    SYM(GetReal);
    SYM(SetReal);
    SYM(EnterEventMode);
    SYM(NewDiscreteStates);
    SYM(EnterContinuousTimeMode);
    SYM(CompletedIntegratorStep);
    SYM(SetTime);
    SYM(SetContinuousStates);
    SYM(GetDerivatives);
    SYM(GetEventIndicators);
    SYM(GetContinuousStates);
    SYM(DoStep);
    SYM(GetFMUstate);
    SYM(SetFMUstate);
    SYM(FreeFMUstate);
    SYM(SerializedFMUstateSize);
    SYM(SerializeFMUstate);
    SYM(DeSerializeFMUstate);
#undef SYM
    return 0;
}

/* The logger: counts the messages and keeps the last. */
typedef struct log_sink {
    int errors;
    char last[1024];
} log_sink;

static void logger2(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                    fmi2String category, fmi2String message, ...)
{
    log_sink *sink = env;
    (void)name;
    (void)category;
    va_list ap;
    va_start(ap, message);
    vsnprintf(sink->last, sizeof sink->last, message, ap);
    va_end(ap);
    if (status >= fmi2Error) {
        sink->errors++;
    }
}

static fmi2Component instantiate2(const fmi2_api *f, const fmu_files *ff, fmi2Type type,
                                  log_sink *sink, fmi2CallbackFunctions *cb)
{
    char uri[1200];
    snprintf(uri, sizeof uri, "file://%s/resources", ff->dir);
    cb->logger = logger2;
    cb->allocateMemory = calloc;
    cb->freeMemory = free;
    cb->stepFinished = NULL;
    cb->componentEnvironment = sink;
    return f->Instantiate("test", type, "{guid}", uri, cb, fmi2False, fmi2False);
}

/* ---- model exchange through an atd_model of the FMI calls ----------------------------------- */

typedef struct me_host {
    const fmi2_api *f;
    fmi2Component c;
    fmi2ValueReference yvr[MAX_Y];
    size_t ny;
    double next_event;
    int failed;
} me_host;

static int me_at(me_host *h, double t, const double *x, size_t nx)
{
    if (h->f->SetTime(h->c, t) != fmi2OK || h->f->SetContinuousStates(h->c, x, nx) != fmi2OK) {
        h->failed = 1;
        return -1;
    }
    return 0;
}

static size_t g_nx;

static int me_derivatives(void *self, double t, const double *x, double *dx)
{
    me_host *h = self;
    if (me_at(h, t, x, g_nx) != 0) {
        return -1;
    }
    return h->f->GetDerivatives(h->c, dx, g_nx) == fmi2OK ? 0 : -1;
}

static size_t g_ng;

static int me_indicators(void *self, double t, const double *x, double *g)
{
    me_host *h = self;
    if (me_at(h, t, x, g_nx) != 0) {
        return -1;
    }
    return h->f->GetEventIndicators(h->c, g, g_ng) == fmi2OK ? 0 : -1;
}

static int me_update(void *self, double t, double *x, const int *roots)
{
    me_host *h = self;
    (void)roots; /* the FMU works out itself which indicators crossed */
    if (h->f->EnterEventMode(h->c) != fmi2OK || me_at(h, t, x, g_nx) != 0) {
        return -1;
    }
    fmi2EventInfo info;
    do {
        if (h->f->NewDiscreteStates(h->c, &info) != fmi2OK) {
            return -1;
        }
    } while (info.newDiscreteStatesNeeded);
    h->next_event = info.nextEventTimeDefined ? info.nextEventTime : INFINITY;
    if (h->f->GetContinuousStates(h->c, x, g_nx) != fmi2OK ||
        h->f->EnterContinuousTimeMode(h->c) != fmi2OK) {
        return -1;
    }
    return 0;
}

static double me_next(void *self, double t)
{
    me_host *h = self;
    return h->next_event > t ? h->next_event : INFINITY;
}

static int me_outputs(void *self, double t, const double *x, double *y)
{
    me_host *h = self;
    if (me_at(h, t, x, g_nx) != 0) {
        return -1;
    }
    return h->f->GetReal(h->c, h->yvr, h->ny, y) == fmi2OK ? 0 : -1;
}

static int me_initialize(void *self, double t0, double *x) /* NOLINT(readability-non-const-parameter): atd_model_ops.initialize */
{
    (void)self;
    (void)t0;
    (void)x;
    return 0;
}

static void run_me(const fmi2_api *f, const fmu_files *ff, const atd_scenario *s,
                   const atd_model *m, size_t np, rows *out)
{
    log_sink sink = {0};
    fmi2CallbackFunctions cb;
    me_host h = {.f = f, .next_event = INFINITY};
    h.c = instantiate2(f, ff, fmi2ModelExchange, &sink, &cb);
    ATD_CHECK(h.c != NULL);
    if (h.c == NULL) {
        return;
    }
    atd_fmu_layout l = atd_fmu_layout_of(m, np);
    h.ny = m->ny;
    for (size_t j = 0; j < m->ny; j++) {
        h.yvr[j] = l.y0 + (fmi2ValueReference)j;
    }
    double x[64];
    ATD_CHECK_STATUS(f->SetupExperiment(h.c, fmi2False, 0.0, s->t_start_s, fmi2False, 0.0), fmi2OK);
    ATD_CHECK_STATUS(f->EnterInitializationMode(h.c), fmi2OK);
    ATD_CHECK_STATUS(f->ExitInitializationMode(h.c), fmi2OK);
    ATD_CHECK_STATUS(f->GetContinuousStates(h.c, x, m->nx), fmi2OK);
    g_nx = m->nx;
    g_ng = m->ng;
    atd_model_ops ops = {.initialize = me_initialize,
                         .derivatives = me_derivatives,
                         .event_indicators = me_indicators,
                         .event_update = me_update,
                         .next_time_event = me_next,
                         .outputs = me_outputs};
    atd_model host = *m;
    host.self = &h;
    host.ops = &ops;
    host.nu = 0;
    host.input_vars = NULL;
    host.input_info = NULL;
    atd_ctx *ctx = atd_ctx_create();
    host.ctx = ctx;
    int rc = atd_simulate(ctx, &host, s->t_start_s, s->t_start_s + s->duration_s,
                          s->output_interval_s, x, &s->solver, on_row, out, NULL);
    if (rc != ATD_OK) {
        fprintf(stderr, "model exchange run: %s (FMU: %s)\n", atd_ctx_message(ctx), sink.last);
    }
    ATD_CHECK_STATUS(rc, ATD_OK);
    ATD_CHECK(sink.errors == 0);
    ATD_CHECK_STATUS(f->Terminate(h.c), fmi2OK);
    f->FreeInstance(h.c);
    atd_ctx_destroy(ctx);
}

/* ---- co-simulation ---------------------------------------------------------------------------- */

/* Steps of `every` output intervals; rows at each communication point. With a profile, the
 * input uvr is set before every step to the profile's value at the middle of the step (the
 * host drives it; the other inputs still follow the scenario). */
static int run_cs2_input(const fmi2_api *f, fmi2Component c, const atd_scenario *s,
                         const atd_model *m, size_t np, int every, rows *out,
                         fmi2ValueReference uvr, const atd_profile *prof)
{
    atd_fmu_layout l = atd_fmu_layout_of(m, np);
    fmi2ValueReference yvr[MAX_Y];
    double y[MAX_Y];
    for (size_t j = 0; j < m->ny; j++) {
        yvr[j] = l.y0 + (fmi2ValueReference)j;
    }
    if (f->SetupExperiment(c, fmi2False, 0.0, s->t_start_s, fmi2True,
                           s->t_start_s + s->duration_s) != fmi2OK ||
        f->EnterInitializationMode(c) != fmi2OK || f->ExitInitializationMode(c) != fmi2OK) {
        return -1;
    }
    long n = (long)floor(s->duration_s / s->output_interval_s + 0.5);
    for (long k = 0;; k += every) {
        double t = s->t_start_s + (double)k * s->output_interval_s;
        if (f->GetReal(c, yvr, m->ny, y) != fmi2OK) {
            return -1;
        }
        rows_add(out, t, y, m->ny);
        if (k >= n) {
            break;
        }
        long next = k + every < n ? k + every : n;
        double h = s->t_start_s + (double)next * s->output_interval_s - t;
        if (prof != NULL) {
            double u = atd_profile_eval(prof, t + 0.5 * h);
            if (f->SetReal(c, &uvr, 1, &u) != fmi2OK) {
                return -1;
            }
        }
        if (f->DoStep(c, t, h, fmi2True) != fmi2OK) {
            return -1;
        }
        k = next - every;
    }
    return f->Terminate(c) == fmi2OK ? 0 : -1;
}

static int run_cs2(const fmi2_api *f, fmi2Component c, const atd_scenario *s, const atd_model *m,
                   size_t np, int every, rows *out)
{
    return run_cs2_input(f, c, s, m, np, every, out, 0, NULL);
}

/* ---- forbidden calls ---------------------------------------------------------------------------- */

static void check_errors2(const fmi2_api *f, const fmu_files *ff, const atd_scenario *s,
                          const atd_model *m, size_t np)
{
    atd_fmu_layout l = atd_fmu_layout_of(m, np);
    log_sink sink = {0};
    fmi2CallbackFunctions cb;
    fmi2Component c = instantiate2(f, ff, fmi2CoSimulation, &sink, &cb);
    ATD_CHECK(c != NULL);
    double v = 0.0;
    fmi2ValueReference vr = l.y0;
    /* no instance, null arrays */
    ATD_CHECK_STATUS(f->DoStep(NULL, 0.0, 0.1, fmi2True), fmi2Error);
    ATD_CHECK_STATUS(f->GetReal(NULL, &vr, 1, &v), fmi2Error);
    int before = sink.errors;
    ATD_CHECK_STATUS(f->GetReal(c, NULL, 1, &v), fmi2Error);
    /* wrong order: a step before initialization, outputs before it */
    ATD_CHECK_STATUS(f->DoStep(c, s->t_start_s, 0.1, fmi2True), fmi2Error);
    ATD_CHECK_STATUS(f->GetReal(c, &vr, 1, &v), fmi2Error);
    ATD_CHECK(sink.errors >= before + 3);
    ATD_CHECK(atd_test_contains(sink.last, "not allowed in instantiated"));
    /* a parameter out of its range, an unknown reference, a calculated variable set */
    fmi2ValueReference pvr = l.p0;
    double bad = -1.0e30;
    ATD_CHECK_STATUS(f->SetReal(c, &pvr, 1, &bad), fmi2Error);
    ATD_CHECK(atd_test_contains(sink.last, "out of range"));
    fmi2ValueReference unknown = l.count + 7;
    ATD_CHECK_STATUS(f->SetReal(c, &unknown, 1, &v), fmi2Error);
    ATD_CHECK(atd_test_contains(sink.last, "unknown value reference"));
    ATD_CHECK_STATUS(f->SetReal(c, &vr, 1, &v), fmi2Error);
    ATD_CHECK(atd_test_contains(sink.last, "not an input or a parameter"));
    double nan = NAN;
    fmi2ValueReference uvr = l.u0;
    ATD_CHECK_STATUS(f->SetReal(c, &uvr, 1, &nan), fmi2Error);
    /* a start time other than the scenario's */
    ATD_CHECK_STATUS(f->SetupExperiment(c, fmi2False, 0.0, s->t_start_s + 1.0, fmi2False, 0.0), fmi2OK);
    ATD_CHECK_STATUS(f->EnterInitializationMode(c), fmi2Error);
    ATD_CHECK(atd_test_contains(sink.last, "start time"));
    /* after a good start: a parameter is fixed, time must go on from the last step */
    ATD_CHECK_STATUS(f->Reset(c), fmi2OK);
    ATD_CHECK_STATUS(f->SetupExperiment(c, fmi2False, 0.0, s->t_start_s, fmi2False, 0.0), fmi2OK);
    ATD_CHECK_STATUS(f->EnterInitializationMode(c), fmi2OK);
    ATD_CHECK_STATUS(f->EnterInitializationMode(c), fmi2Error);
    ATD_CHECK_STATUS(f->ExitInitializationMode(c), fmi2OK);
    double p = 0.0;
    ATD_CHECK_STATUS(f->GetReal(c, &pvr, 1, &p), fmi2OK);
    ATD_CHECK_STATUS(f->SetReal(c, &pvr, 1, &p), fmi2Error);
    ATD_CHECK(atd_test_contains(sink.last, "fixed"));
    ATD_CHECK_STATUS(f->DoStep(c, s->t_start_s, 0.01, fmi2True), fmi2OK);
    ATD_CHECK_STATUS(f->DoStep(c, s->t_start_s, 0.01, fmi2True), fmi2Error);
    ATD_CHECK(atd_test_contains(sink.last, "time must go on"));
    ATD_CHECK_STATUS(f->DoStep(c, s->t_start_s + 0.01, -0.01, fmi2True), fmi2Error);
    ATD_CHECK_STATUS(f->DoStep(c, s->t_start_s + 0.01, 0.01, fmi2True), fmi2OK);
    /* model-exchange calls on a co-simulation instance, an unsupported one */
    ATD_CHECK_STATUS(f->SetTime(c, 0.0), fmi2Error);
    fmi2FMUstate state = NULL;
    ATD_CHECK_STATUS(f->GetFMUstate(c, NULL), fmi2Error);
    ATD_CHECK_STATUS(f->SetFMUstate(c, NULL), fmi2Error);
    ATD_CHECK(atd_test_contains(sink.last, "null FMU state"));
    ATD_CHECK_STATUS(f->GetFMUstate(c, &state), fmi2OK);
    ATD_CHECK_STATUS(f->FreeFMUstate(c, &state), fmi2OK);
    ATD_CHECK(state == NULL);
    ATD_CHECK_STATUS(f->Terminate(c), fmi2OK);
    ATD_CHECK_STATUS(f->DoStep(c, s->t_start_s + 0.02, 0.01, fmi2True), fmi2Error);
    f->FreeInstance(c);
    f->FreeInstance(NULL);

    /* model exchange: time going back, a discrete input outside event mode, null arguments */
    c = instantiate2(f, ff, fmi2ModelExchange, &sink, &cb);
    ATD_CHECK_STATUS(f->SetupExperiment(c, fmi2False, 0.0, s->t_start_s, fmi2False, 0.0), fmi2OK);
    ATD_CHECK_STATUS(f->EnterInitializationMode(c), fmi2OK);
    ATD_CHECK_STATUS(f->ExitInitializationMode(c), fmi2OK);
    ATD_CHECK_STATUS(f->NewDiscreteStates(c, NULL), fmi2Error);
    fmi2EventInfo ei;
    ATD_CHECK_STATUS(f->NewDiscreteStates(c, &ei), fmi2OK);
    ATD_CHECK_STATUS(f->EnterContinuousTimeMode(c), fmi2OK);
    ATD_CHECK_STATUS(f->SetTime(c, s->t_start_s + 0.01), fmi2OK);
    fmi2Boolean enter = fmi2False, term = fmi2False;
    ATD_CHECK_STATUS(f->CompletedIntegratorStep(c, fmi2True, &enter, &term), fmi2OK);
    ATD_CHECK_STATUS(f->SetTime(c, s->t_start_s), fmi2Error);
    ATD_CHECK(atd_test_contains(sink.last, "time goes back"));
    double dx[64];
    ATD_CHECK_STATUS(f->GetDerivatives(c, dx, m->nx + 1), fmi2Error);
    ATD_CHECK_STATUS(f->GetDerivatives(c, NULL, m->nx), fmi2Error);
    for (size_t k = 0; k < m->nu; k++) {
        if (m->input_info[k].discrete) {
            fmi2ValueReference dvr = l.u0 + (fmi2ValueReference)k;
            double one = m->input_info[k].max;
            ATD_CHECK_STATUS(f->SetReal(c, &dvr, 1, &one), fmi2Error);
            ATD_CHECK(atd_test_contains(sink.last, "event mode only"));
        }
    }
    f->FreeInstance(c);
}

/* ---- FMU state ------------------------------------------------------------------------------- */

/* The serialized state of the first scenario's FMU, refused by the second's (another FMU). */
static unsigned char *g_foreign;
static size_t g_foreign_len;

static void get_outputs2(const fmi2_api *f, fmi2Component c, const atd_model *m,
                         const atd_fmu_layout *l, double *y)
{
    fmi2ValueReference yvr[MAX_Y];
    for (size_t j = 0; j < m->ny; j++) {
        yvr[j] = l->y0 + (fmi2ValueReference)j;
    }
    ATD_CHECK_STATUS(f->GetReal(c, yvr, m->ny, y), fmi2OK);
}

/* Co-simulation from t over n steps of h, the outputs after each into y (n * ny). */
static void cs_steps(const fmi2_api *f, fmi2Component c, const atd_model *m,
                     const atd_fmu_layout *l, double t, double h, int n, double *y)
{
    for (int k = 0; k < n; k++) {
        ATD_CHECK_STATUS(f->DoStep(c, t + k * h, h, fmi2True), fmi2OK);
        get_outputs2(f, c, m, l, y + (size_t)k * m->ny);
    }
}

/* Model exchange from t over n explicit Euler steps of h as an importer that looks at the
 * end of its steps makes them (event mode where CompletedIntegratorStep or a time event asks
 * for it), the outputs after each into y. */
static void me_steps(const fmi2_api *f, fmi2Component c, const atd_model *m,
                     const atd_fmu_layout *l, double t, double h, int n, double *y,
                     double *next_event)
{
    double x[64], dx[64];
    size_t nx = m->nx;
    for (int k = 0; k < n; k++) {
        ATD_CHECK_STATUS(f->GetContinuousStates(c, x, nx), fmi2OK);
        ATD_CHECK_STATUS(f->GetDerivatives(c, dx, nx), fmi2OK);
        double tn = t + (k + 1) * h;
        for (size_t i = 0; i < nx; i++) {
            x[i] += h * dx[i];
        }
        ATD_CHECK_STATUS(f->SetTime(c, tn), fmi2OK);
        ATD_CHECK_STATUS(f->SetContinuousStates(c, x, nx), fmi2OK);
        fmi2Boolean enter = fmi2False, term = fmi2False;
        ATD_CHECK_STATUS(f->CompletedIntegratorStep(c, fmi2True, &enter, &term), fmi2OK);
        if (enter || tn >= *next_event) {
            fmi2EventInfo ei;
            ATD_CHECK_STATUS(f->EnterEventMode(c), fmi2OK);
            ATD_CHECK_STATUS(f->NewDiscreteStates(c, &ei), fmi2OK);
            ATD_CHECK_STATUS(f->EnterContinuousTimeMode(c), fmi2OK);
            *next_event = ei.nextEventTimeDefined ? ei.nextEventTime : INFINITY;
        }
        get_outputs2(f, c, m, l, y + (size_t)k * m->ny);
    }
}


/* Get the state at t1, run on to t2, set it back, run to t2 again: the same outputs bit for
 * bit; the state serialized and read into a second instance: the same again; a corrupted,
 * a truncated, a foreign block and one of the other interface refused with a message. */
static void test_state2(const fmi2_api *f, const fmu_files *ff, const atd_scenario *s,
                        const atd_model *m, size_t np, const char *tag, int first)
{
    atd_fmu_layout l = atd_fmu_layout_of(m, np);
    enum { N = 200 };
    size_t ny = m->ny;
    double *ya = malloc(sizeof(double) * N * ny), *yb = malloc(sizeof(double) * N * ny);
    double *yc = malloc(sizeof(double) * N * ny);
    ATD_CHECK(ya != NULL && yb != NULL && yc != NULL);
    double t0 = s->t_start_s, h = s->output_interval_s;
    double t1 = t0 + 0.2 * s->duration_s;
    log_sink sink = {0};
    fmi2CallbackFunctions cb;
    unsigned char *ser_me = NULL;
    size_t ser_me_len = 0;
    for (int cs = 1; cs >= 0; cs--) {
        fmi2Type type = cs ? fmi2CoSimulation : fmi2ModelExchange;
        fmi2Component c = instantiate2(f, ff, type, &sink, &cb);
        ATD_CHECK(c != NULL);
        ATD_CHECK_STATUS(f->SetupExperiment(c, fmi2False, 0.0, t0, fmi2False, 0.0), fmi2OK);
        ATD_CHECK_STATUS(f->EnterInitializationMode(c), fmi2OK);
        ATD_CHECK_STATUS(f->ExitInitializationMode(c), fmi2OK);
        double next = INFINITY;
        int n1 = (int)floor((t1 - t0) / h + 0.5);
        double *warm = malloc(sizeof(double) * (size_t)n1 * ny);
        if (cs) {
            cs_steps(f, c, m, &l, t0, h, n1, warm);
        } else {
            fmi2EventInfo ei;
            ATD_CHECK_STATUS(f->NewDiscreteStates(c, &ei), fmi2OK);
            ATD_CHECK_STATUS(f->EnterContinuousTimeMode(c), fmi2OK);
            next = ei.nextEventTimeDefined ? ei.nextEventTime : INFINITY;
            /* Euler needs small steps: a tenth of the output interval */
            h = 0.1 * s->output_interval_s;
            me_steps(f, c, m, &l, t0, h, n1, warm, &next);
            t1 = t0 + n1 * h;
        }
        free(warm);
        double next1 = next;
        fmi2FMUstate st = NULL;
        ATD_CHECK_STATUS(f->GetFMUstate(c, &st), fmi2OK);
        if (cs) {
            cs_steps(f, c, m, &l, t1, h, N, ya);
        } else {
            me_steps(f, c, m, &l, t1, h, N, ya, &next);
        }
        /* the same state block again: GetFMUstate on a state given overwrites it */
        fmi2FMUstate st2 = NULL;
        ATD_CHECK_STATUS(f->GetFMUstate(c, &st2), fmi2OK);
        ATD_CHECK_STATUS(f->GetFMUstate(c, &st2), fmi2OK);
        ATD_CHECK_STATUS(f->SetFMUstate(c, st), fmi2OK);
        next = next1;
        if (cs) {
            cs_steps(f, c, m, &l, t1, h, N, yb);
        } else {
            me_steps(f, c, m, &l, t1, h, N, yb, &next);
        }
        size_t d_set = differing(ya, yb, (size_t)N * ny);
        /* serialized, read back into a second instance */
        size_t len = 0;
        ATD_CHECK_STATUS(f->SerializedFMUstateSize(c, st, &len), fmi2OK);
        unsigned char *buf = malloc(len);
        ATD_CHECK(buf != NULL && len > 100);
        ATD_CHECK_STATUS(f->SerializeFMUstate(c, st, (fmi2Byte *)buf, len - 1), fmi2Error);
        ATD_CHECK(atd_test_contains(sink.last, "the state takes"));
        ATD_CHECK_STATUS(f->SerializeFMUstate(c, st, (fmi2Byte *)buf, len), fmi2OK);
        fmi2Component c2 = instantiate2(f, ff, type, &sink, &cb);
        ATD_CHECK(c2 != NULL);
        fmi2FMUstate st3 = NULL;
        ATD_CHECK_STATUS(f->DeSerializeFMUstate(c2, (const fmi2Byte *)buf, len, &st3), fmi2OK);
        ATD_CHECK_STATUS(f->SetFMUstate(c2, st3), fmi2OK);
        next = next1;
        if (cs) {
            cs_steps(f, c2, m, &l, t1, h, N, yc);
        } else {
            me_steps(f, c2, m, &l, t1, h, N, yc, &next);
        }
        size_t d_ser = differing(ya, yc, (size_t)N * ny);
        printf("%s %s: state at t = %g s, %d steps of %g s on: %zu of %zu outputs differ after "
               "SetFMUstate, %zu after the serialized state (%zu bytes) in a second instance\n",
               tag, cs ? "co-simulation" : "model exchange", t1, N, h, d_set, (size_t)N * ny,
               d_ser, len);
        ATD_CHECK(d_set == 0 && d_ser == 0);
        /* the run went somewhere: the outputs change over the steps */
        ATD_CHECK(differing(ya, ya + (size_t)(N - 1) * ny, ny) > 0);
        /* refused blocks: each with a message; the instance unchanged */
        double y_before[MAX_Y], y_after[MAX_Y];
        get_outputs2(f, c2, m, &l, y_before);
        fmi2FMUstate bad = NULL;
        unsigned char *copy = malloc(len);
        memcpy(copy, buf, len);
        copy[len / 2] ^= 0x40; /* a flipped bit in the body */
        ATD_CHECK_STATUS(f->DeSerializeFMUstate(c2, (const fmi2Byte *)copy, len, &bad), fmi2Error);
        ATD_CHECK(atd_test_contains(sink.last, "corrupted"));
        ATD_CHECK_STATUS(f->SetFMUstate(c2, copy), fmi2Error);
        ATD_CHECK(atd_test_contains(sink.last, "corrupted"));
        memcpy(copy, buf, len);
        ATD_CHECK_STATUS(f->DeSerializeFMUstate(c2, (const fmi2Byte *)copy, len - 8, &bad), fmi2Error);
        ATD_CHECK(atd_test_contains(sink.last, "corrupted"));
        copy[33] ^= 1; /* the tag: another FMU or build */
        ATD_CHECK_STATUS(f->DeSerializeFMUstate(c2, (const fmi2Byte *)copy, len, &bad), fmi2Error);
        ATD_CHECK(atd_test_contains(sink.last, "another FMU or another build"));
        memset(copy, 0x5a, len);
        ATD_CHECK_STATUS(f->DeSerializeFMUstate(c2, (const fmi2Byte *)copy, len, &bad), fmi2Error);
        ATD_CHECK(atd_test_contains(sink.last, "not a state of an atdrive FMU"));
        ATD_CHECK(bad == NULL);
        if (cs) {
            if (first) {
                g_foreign = malloc(len);
                memcpy(g_foreign, buf, len);
                g_foreign_len = len;
            } else if (g_foreign != NULL) {
                ATD_CHECK_STATUS(f->DeSerializeFMUstate(c2, (const fmi2Byte *)g_foreign,
                                                        g_foreign_len, &bad), fmi2Error);
                ATD_CHECK(atd_test_contains(sink.last, "another FMU"));
            }
        } else {
            ser_me = malloc(len);
            memcpy(ser_me, buf, len);
            ser_me_len = len;
        }
        get_outputs2(f, c2, m, &l, y_after);
        ATD_CHECK(differing(y_before, y_after, ny) == 0);
        free(copy);
        free(buf);
        ATD_CHECK_STATUS(f->FreeFMUstate(c, &st), fmi2OK);
        ATD_CHECK_STATUS(f->FreeFMUstate(c, &st2), fmi2OK);
        ATD_CHECK_STATUS(f->FreeFMUstate(c2, &st3), fmi2OK);
        ATD_CHECK_STATUS(f->FreeFMUstate(c2, NULL), fmi2OK);
        if (!cs) {
            /* a model-exchange state into a co-simulation instance */
            fmi2Component c3 = instantiate2(f, ff, fmi2CoSimulation, &sink, &cb);
            ATD_CHECK_STATUS(f->DeSerializeFMUstate(c3, (const fmi2Byte *)ser_me, ser_me_len,
                                                    &bad), fmi2Error);
            ATD_CHECK(atd_test_contains(sink.last, "model-exchange instance"));
            f->FreeInstance(c3);
        }
        f->FreeInstance(c2);
        f->FreeInstance(c);
        h = s->output_interval_s;
        t1 = t0 + 0.2 * s->duration_s;
    }
    free(ser_me);
    free(ya);
    free(yb);
    free(yc);
}

/* ---- tunable parameters ------------------------------------------------------------------------ */

static size_t output_index(const atd_model *m, const char *name)
{
    for (size_t j = 0; j < m->ny; j++) {
        if (strcmp(m->output_vars[j].name, name) == 0) {
            return j;
        }
    }
    ATD_CHECK(0);
    return 0;
}

/* The vehicle's mass, a tunable parameter, changed between two communication steps at t1:
 * the FMU's run is the library's run to t1, the parameter set on the running assembly
 * (atd_assembly_set_param keeps its modes) and the run on from t1, bit for bit; the car,
 * heavier, accelerates less from t1 on and falls behind the scenario's run. A fixed parameter in step mode and a tunable one in continuous-time mode are
 * refused with a message; in model exchange, a set in event mode changes the derivatives. */
static void test_tunable(atd_ctx *ctx, const char *path, const char *file, const char *name,
                         const atd_scenario *s, const atd_model *m, size_t np)
{
    fmu_files ff = {0};
    char tag[160];
    snprintf(tag, sizeof tag, "%s_tune", name);
    if (export_fmu(file, 2, tag, &ff) != 0) {
        ATD_CHECK(0);
        return;
    }
    const char *mi = strstr(ff.xml, "modelIdentifier=\"");
    char id[128] = "";
    if (mi != NULL) {
        sscanf(mi + strlen("modelIdentifier=\""), "%127[^\"]", id);
    }
    snprintf(ff.so, sizeof ff.so, "%s/binaries/linux64/%s.so", ff.dir, id);
    fmi2_api f;
    if (load2(ff.so, &f) != 0) {
        ATD_CHECK(0);
        free(ff.xml);
        return;
    }
    atd_assembly *a = atd_assembly_create(ctx, s);
    size_t k_mass = 0, k_ratio = 0;
    ATD_CHECK_STATUS(atd_assembly_param_index(a, "vehicle.mass_kg", &k_mass), ATD_OK);
    ATD_CHECK_STATUS(atd_assembly_param_index(a, "gearbox.final_drive_ratio", &k_ratio), ATD_OK);
    atd_fmu_layout l = atd_fmu_layout_of(m, np);
    fmi2ValueReference mvr = l.p0 + (fmi2ValueReference)k_mass;
    fmi2ValueReference rvr = l.p0 + (fmi2ValueReference)k_ratio;
    size_t j_acc = output_index(m, "acceleration_m_s2"), j_v = output_index(m, "vehicle_speed_m_s");
    fmi2ValueReference yvr[MAX_Y];
    for (size_t j = 0; j < m->ny; j++) {
        yvr[j] = l.y0 + (fmi2ValueReference)j;
    }
    double t0 = s->t_start_s, t1 = t0 + 3.0, t2 = t1 + 2.0, mass = 0.0, heavy = 0.0;
    double y1[MAX_Y], y1h[MAX_Y], y2[MAX_Y], lib2[MAX_Y];
    ATD_CHECK_STATUS(atd_assembly_get_param(a, "vehicle.mass_kg", &mass), ATD_OK);
    heavy = 1.5 * mass;

    log_sink sink = {0};
    fmi2CallbackFunctions cb;
    fmi2Component c = instantiate2(&f, &ff, fmi2CoSimulation, &sink, &cb);
    ATD_CHECK(c != NULL);
    ATD_CHECK_STATUS(f.SetupExperiment(c, fmi2False, 0.0, t0, fmi2False, 0.0), fmi2OK);
    ATD_CHECK_STATUS(f.EnterInitializationMode(c), fmi2OK);
    ATD_CHECK_STATUS(f.ExitInitializationMode(c), fmi2OK);
    ATD_CHECK_STATUS(f.DoStep(c, t0, t1 - t0, fmi2True), fmi2OK);
    ATD_CHECK_STATUS(f.GetReal(c, yvr, m->ny, y1), fmi2OK);
    /* a fixed parameter in step mode: refused, with its name and why */
    double ratio = 0.0;
    ATD_CHECK_STATUS(f.GetReal(c, &rvr, 1, &ratio), fmi2OK);
    ratio *= 1.1;
    ATD_CHECK_STATUS(f.SetReal(c, &rvr, 1, &ratio), fmi2Error);
    ATD_CHECK(atd_test_contains(sink.last, "gearbox.final_drive_ratio is fixed"));
    /* a tunable one out of its range: refused, the old value kept */
    double bad = -1.0;
    ATD_CHECK_STATUS(f.SetReal(c, &mvr, 1, &bad), fmi2Error);
    ATD_CHECK(atd_test_contains(sink.last, "out of range"));
    double got = 0.0;
    ATD_CHECK_STATUS(f.SetReal(c, &mvr, 1, &heavy), fmi2OK);
    ATD_CHECK_STATUS(f.GetReal(c, &mvr, 1, &got), fmi2OK);
    ATD_CHECK(got == heavy);
    ATD_CHECK_STATUS(f.GetReal(c, yvr, m->ny, y1h), fmi2OK);
    ATD_CHECK_STATUS(f.DoStep(c, t1, t2 - t1, fmi2True), fmi2OK);
    ATD_CHECK_STATUS(f.GetReal(c, yvr, m->ny, y2), fmi2OK);
    f.FreeInstance(c);
    /* the modes stay through the change (the gear, the lock-up clutch, the converter's) */
    const char *modes[] = {"gear", "lockup_state", "stator_held", "flow_mode", "fuel_cut"};
    for (size_t i = 0; i < sizeof modes / sizeof modes[0]; i++) {
        size_t j = output_index(m, modes[i]);
        ATD_CHECK(y1h[j] == y1[j]);
    }
    ATD_CHECK(y1[output_index(m, "gear")] >= 1.0);
    /* the mass changed and set back at t1: the run is the one without the change, bit for
     * bit (everything the model keeps between instants is carried through the rebuild) */
    double back[MAX_Y], plain[MAX_Y];
    for (int pass = 0; pass < 2; pass++) {
        c = instantiate2(&f, &ff, fmi2CoSimulation, &sink, &cb);
        ATD_CHECK_STATUS(f.SetupExperiment(c, fmi2False, 0.0, t0, fmi2False, 0.0), fmi2OK);
        ATD_CHECK_STATUS(f.EnterInitializationMode(c), fmi2OK);
        ATD_CHECK_STATUS(f.ExitInitializationMode(c), fmi2OK);
        ATD_CHECK_STATUS(f.DoStep(c, t0, t1 - t0, fmi2True), fmi2OK);
        if (pass == 1) {
            ATD_CHECK_STATUS(f.SetReal(c, &mvr, 1, &heavy), fmi2OK);
            ATD_CHECK_STATUS(f.SetReal(c, &mvr, 1, &mass), fmi2OK);
        }
        ATD_CHECK_STATUS(f.DoStep(c, t1, t2 - t1, fmi2True), fmi2OK);
        ATD_CHECK_STATUS(f.GetReal(c, yvr, m->ny, pass == 0 ? plain : back), fmi2OK);
        f.FreeInstance(c);
    }
    ATD_CHECK(differing(plain, back, m->ny) == 0);

    /* the library: the same two runs, the mass set on the running assembly between them */
    const atd_model *am = atd_assembly_model(a);
    double x[64];
    ATD_CHECK(am->nx <= 64);
    ATD_CHECK_STATUS(am->ops->initialize(am->self, t0, x), 0);
    ATD_CHECK_STATUS(atd_simulate(ctx, am, t0, t1, t1 - t0, x, &s->solver, NULL, NULL, NULL),
                     ATD_OK);
    ATD_CHECK_STATUS(atd_assembly_set_param(a, "gearbox.final_drive_ratio", ratio),
                     ATD_ERR_INVALID);
    ATD_CHECK(atd_test_contains(atd_ctx_message(ctx), "fixed once the model is initialized"));
    atd_ctx_clear(ctx);
    ATD_CHECK_STATUS(atd_assembly_set_param(a, "vehicle.mass_kg", heavy), ATD_OK);
    ATD_CHECK_STATUS(atd_simulate(ctx, am, t1, t2, t2 - t1, x, &s->solver, NULL, NULL, NULL),
                     ATD_OK);
    ATD_CHECK_STATUS(am->ops->outputs(am->self, t2, x, lib2), 0);
    size_t differ = differing(lib2, y2, m->ny);
    printf("%s: vehicle.mass_kg %g -> %g at t = %g s between two steps: %zu outputs of %zu "
           "differ at %g s from the library's run with the mass set at t1; acceleration at t1 "
           "%.6g -> %.6g m/s^2, speed %.6g -> %.6g m/s\n", tag, mass, heavy, t1, differ, m->ny,
           t2, y1[j_acc], y1h[j_acc], y1[j_v], y1h[j_v]);
    ATD_CHECK(differ == 0);
    /* the state stays (the speed), the heavier car accelerates less at once: the same
     * tractive force less a rolling resistance that grows with the mass, over more mass
     * (the rotating inertias stay), so less than the scenario's acceleration times m / m'
     * plus what the inertias add, and more than zero here */
    ATD_CHECK(y1h[j_v] == y1[j_v]);
    ATD_CHECK(y1[j_acc] > 0.1 && y1h[j_acc] > 0.0 && y1h[j_acc] < 0.8 * y1[j_acc]);
    /* and from t1 on it falls behind the run with the mass of the scenario */
    double x2[64];
    atd_assembly *b = atd_assembly_create(ctx, s);
    const atd_model *bm = atd_assembly_model(b);
    double ref2[MAX_Y];
    ATD_CHECK_STATUS(bm->ops->initialize(bm->self, t0, x2), 0);
    ATD_CHECK_STATUS(atd_simulate(ctx, bm, t0, t2, t2 - t0, x2, &s->solver, NULL, NULL, NULL),
                     ATD_OK);
    ATD_CHECK_STATUS(bm->ops->outputs(bm->self, t2, x2, ref2), 0);
    printf("%s: speed at %g s %.6g m/s, %.6g m/s without the change\n", tag, t2, y2[j_v],
           ref2[j_v]);
    ATD_CHECK(y2[j_v] < ref2[j_v] - 0.1);
    /* the assembly's state block: restored into a fresh assembly, it gives the same outputs;
     * a corrupted, truncated or foreign block is refused with a message and changes nothing */
    size_t slen = atd_assembly_state_size(a);
    unsigned char *blk = malloc(slen);
    ATD_CHECK_STATUS(atd_assembly_state_save(a, blk, slen - 1), ATD_ERR_RANGE);
    atd_ctx_clear(ctx);
    ATD_CHECK_STATUS(atd_assembly_state_save(a, blk, slen), ATD_OK);
    atd_assembly *r = atd_assembly_create(ctx, s);
    ATD_CHECK_STATUS(atd_assembly_set_param(r, "vehicle.mass_kg", heavy), ATD_OK);
    double yr[MAX_Y], ya2[MAX_Y];
    blk[slen - 3] ^= 0x10;
    ATD_CHECK_STATUS(atd_assembly_state_restore(r, blk, slen), ATD_ERR_INVALID);
    ATD_CHECK(atd_test_contains(atd_ctx_message(ctx), "corrupted"));
    atd_ctx_clear(ctx);
    blk[slen - 3] ^= 0x10;
    ATD_CHECK_STATUS(atd_assembly_state_restore(r, blk, slen - 1), ATD_ERR_INVALID);
    ATD_CHECK(atd_test_contains(atd_ctx_message(ctx), "corrupted"));
    atd_ctx_clear(ctx);
    ATD_CHECK_STATUS(atd_assembly_state_restore(r, "not a state", 12), ATD_ERR_INVALID);
    ATD_CHECK(atd_test_contains(atd_ctx_message(ctx), "not an assembly state"));
    atd_ctx_clear(ctx);
    blk[33] ^= 1; /* the build tag */
    ATD_CHECK_STATUS(atd_assembly_state_restore(r, blk, slen), ATD_ERR_INVALID);
    ATD_CHECK(atd_test_contains(atd_ctx_message(ctx), "another atdrive build"));
    atd_ctx_clear(ctx);
    blk[33] ^= 1;
    ATD_CHECK_STATUS(atd_assembly_state_restore(r, blk, slen), ATD_OK);
    ATD_CHECK_STATUS(atd_assembly_model(r)->ops->outputs(atd_assembly_model(r)->self, t2, x, yr), 0);
    ATD_CHECK_STATUS(am->ops->outputs(am->self, t2, x, ya2), 0);
    ATD_CHECK(differing(yr, ya2, m->ny) == 0);
    atd_assembly_destroy(r);
    free(blk);
    atd_assembly_destroy(b);

    /* model exchange: tunable in event mode, not in continuous-time mode */
    c = instantiate2(&f, &ff, fmi2ModelExchange, &sink, &cb);
    ATD_CHECK(c != NULL);
    ATD_CHECK_STATUS(f.SetupExperiment(c, fmi2False, 0.0, t0, fmi2False, 0.0), fmi2OK);
    ATD_CHECK_STATUS(f.EnterInitializationMode(c), fmi2OK);
    ATD_CHECK_STATUS(f.ExitInitializationMode(c), fmi2OK);
    fmi2EventInfo ei;
    ATD_CHECK_STATUS(f.NewDiscreteStates(c, &ei), fmi2OK);
    ATD_CHECK_STATUS(f.EnterContinuousTimeMode(c), fmi2OK);
    ATD_CHECK_STATUS(f.SetReal(c, &mvr, 1, &heavy), fmi2Error);
    ATD_CHECK(atd_test_contains(sink.last, "not in continuous-time mode"));
    double dx0[64], dx1[64];
    size_t nx = m->nx;
    ATD_CHECK_STATUS(f.GetDerivatives(c, dx0, nx), fmi2OK);
    ATD_CHECK_STATUS(f.EnterEventMode(c), fmi2OK);
    ATD_CHECK_STATUS(f.SetReal(c, &mvr, 1, &heavy), fmi2OK);
    ATD_CHECK_STATUS(f.NewDiscreteStates(c, &ei), fmi2OK);
    ATD_CHECK(ei.valuesOfContinuousStatesChanged == fmi2True);
    ATD_CHECK_STATUS(f.EnterContinuousTimeMode(c), fmi2OK);
    ATD_CHECK_STATUS(f.GetDerivatives(c, dx1, nx), fmi2OK);
    double xf[64];
    ATD_CHECK_STATUS(f.GetContinuousStates(c, xf, nx), fmi2OK);
    /* the same state; at rest with the engine idling, the derivatives may agree: compare
     * them with those of an assembly built with the heavy mass instead */
    atd_scenario *sh = atd_scenario_load(ctx, path);
    ATD_CHECK_STATUS(atd_scenario_set_param(ctx, sh, "vehicle.mass_kg", heavy), ATD_OK);
    atd_assembly *h = atd_assembly_create(ctx, sh);
    const atd_model *hm = atd_assembly_model(h);
    double xh[64], dxh[64];
    ATD_CHECK_STATUS(hm->ops->initialize(hm->self, t0, xh), 0);
    ATD_CHECK_STATUS(hm->ops->event_update(hm->self, t0, xh, NULL), 0);
    ATD_CHECK_STATUS(hm->ops->derivatives(hm->self, t0, xf, dxh), 0);
    ATD_CHECK(differing(dx1, dxh, nx) == 0);
    printf("%s: model exchange, the mass set in event mode at the start: the derivatives of "
           "the heavy car's assembly (%s those before)\n", tag,
           differing(dx0, dx1, nx) == 0 ? "the same as" : "not");
    atd_assembly_destroy(h);
    atd_scenario_destroy(sh);
    f.FreeInstance(c);
    atd_assembly_destroy(a);
    dlclose(f.lib);
    free(ff.xml);
}

/* ---- one scenario ------------------------------------------------------------------------------- */

static void test_scenario(const char *file, const char *name, const char *skip, double tol_me,
                          double tol_cs)
{
    atd_ctx *ctx = atd_ctx_create();
    char path[1024];
    snprintf(path, sizeof path, "%s/%s", ATD_SOURCE_DIR, file);
    atd_scenario *s = atd_scenario_load(ctx, path);
    ATD_CHECK(s != NULL);
    if (s == NULL) {
        fprintf(stderr, "%s\n", atd_ctx_message(ctx));
        atd_ctx_destroy(ctx);
        return;
    }
    atd_assembly *a = atd_assembly_create(ctx, s);
    const atd_model *m = atd_assembly_model(a);
    size_t np = atd_assembly_param_count(a);
    rows ref = {0};
    ATD_CHECK_STATUS(atd_run_scenario(ctx, s, on_row, &ref, NULL), ATD_OK);

    for (int fmi = 2; fmi <= 3; fmi++) {
        char tag[160];
        snprintf(tag, sizeof tag, "%s_fmi%d", name, fmi);
        fmu_files ff = {0};
        if (export_fmu(file, fmi, tag, &ff) != 0) {
            ATD_CHECK(0);
            continue;
        }
        check_description(&ff, fmi, s, m, np);
        char id[128];
        const char *mi = strstr(ff.xml, "modelIdentifier=\"");
        ATD_CHECK(mi != NULL);
        if (mi == NULL) {
            free(ff.xml);
            continue;
        }
        sscanf(mi + strlen("modelIdentifier=\""), "%127[^\"]", id);
        snprintf(ff.so, sizeof ff.so, "%s/binaries/%s/%s.so", ff.dir,
                 fmi == 2 ? "linux64" : "x86_64-linux", id);
        if (fmi == 2) {
            fmi2_api f;
            ATD_CHECK(load2(ff.so, &f) == 0);
            if (f.lib == NULL) {
                free(ff.xml);
                continue;
            }
            char worst[160] = "";
            size_t common = 0;
            rows me = {0};
            run_me(&f, &ff, s, m, np, &me);
            double d = largest_difference(&ref, &me, m->output_vars, skip, &common, worst, sizeof worst);
            printf("%s model exchange (CVODE as the importer): largest difference %.3g (%s), "
                   "%zu instants\n", tag, d, worst, common);
            ATD_CHECK(d <= tol_me && common > 10);
            rows_free(&me);
            static const int steps[] = {1, 10, 100};
            rows first = {0};
            for (size_t k = 0; k < 3; k++) {
                log_sink sink = {0};
                fmi2CallbackFunctions cb;
                fmi2Component c = instantiate2(&f, &ff, fmi2CoSimulation, &sink, &cb);
                rows cs = {0};
                ATD_CHECK(c != NULL && run_cs2(&f, c, s, m, np, steps[k], &cs) == 0);
                d = largest_difference(&ref, &cs, m->output_vars, skip, &common, worst, sizeof worst);
                printf("%s co-simulation, steps of %d output intervals: largest difference %.3g "
                       "(%s), %zu instants\n", tag, steps[k], d, worst, common);
                ATD_CHECK(d <= tol_cs && common > 2);
                if (k == 0) {
                    /* again after a reset, and two instances stepped in turns: bit for bit */
                    rows again = {0};
                    ATD_CHECK_STATUS(f.Reset(c), fmi2OK);
                    ATD_CHECK(run_cs2(&f, c, s, m, np, 1, &again) == 0);
                    ATD_CHECK(again.n == cs.n && again.y != NULL && cs.y != NULL &&
                              differing(again.y, cs.y, cs.n * MAX_Y) == 0);
                    rows_free(&again);
                    first = cs;
                    memset(&cs, 0, sizeof cs);
                }
                rows_free(&cs);
                f.FreeInstance(c);
            }
            /* two instances in one process, stepped in turns */
            {
                log_sink s1 = {0}, s2 = {0};
                fmi2CallbackFunctions cb1, cb2;
                fmi2Component c1 = instantiate2(&f, &ff, fmi2CoSimulation, &s1, &cb1);
                fmi2Component c2 = instantiate2(&f, &ff, fmi2CoSimulation, &s2, &cb2);
                atd_fmu_layout l = atd_fmu_layout_of(m, np);
                int ok = c1 != NULL && c2 != NULL;
                ok = ok && f.SetupExperiment(c1, fmi2False, 0, s->t_start_s, fmi2False, 0) == fmi2OK &&
                     f.SetupExperiment(c2, fmi2False, 0, s->t_start_s, fmi2False, 0) == fmi2OK &&
                     f.EnterInitializationMode(c1) == fmi2OK && f.EnterInitializationMode(c2) == fmi2OK &&
                     f.ExitInitializationMode(c1) == fmi2OK && f.ExitInitializationMode(c2) == fmi2OK;
                long n = (long)floor(s->duration_s / s->output_interval_s + 0.5);
                int same = 1;
                fmi2ValueReference yvr[MAX_Y];
                for (size_t j = 0; j < m->ny; j++) {
                    yvr[j] = l.y0 + (fmi2ValueReference)j;
                }
                double y1[MAX_Y], y2[MAX_Y];
                for (long k = 0; ok && k < n; k++) {
                    double t = s->t_start_s + (double)k * s->output_interval_s;
                    double h = s->t_start_s + (double)(k + 1) * s->output_interval_s - t;
                    ok = f.DoStep(c1, t, h, fmi2True) == fmi2OK && f.DoStep(c2, t, h, fmi2True) == fmi2OK &&
                         f.GetReal(c1, yvr, m->ny, y1) == fmi2OK && f.GetReal(c2, yvr, m->ny, y2) == fmi2OK;
                    same = same && memcmp(y1, y2, m->ny * sizeof *y1) == 0 &&
                           memcmp(y1, first.y + (size_t)(k + 1) * MAX_Y, m->ny * sizeof *y1) == 0;
                }
                ATD_CHECK(ok && same);
                f.FreeInstance(c1);
                f.FreeInstance(c2);
            }
            rows_free(&first);
            /* the rig's pump torque set by the host each step, the lock-up command left to the
             * scenario: the run of the profile within the error of a held input */
            if (s->kind == ATD_SCENARIO_RIG) {
                log_sink sink = {0};
                fmi2CallbackFunctions cb;
                fmi2Component c = instantiate2(&f, &ff, fmi2CoSimulation, &sink, &cb);
                atd_fmu_layout l = atd_fmu_layout_of(m, np);
                rows cs = {0};
                ATD_CHECK(c != NULL && run_cs2_input(&f, c, s, m, np, 1, &cs, l.u0,
                                                     &s->rig.pump_torque_Nm) == 0);
                d = largest_difference(&ref, &cs, m->output_vars, skip, &common, worst, sizeof worst);
                printf("%s co-simulation, the pump torque set by the host each step: largest "
                       "difference %.3g (%s)\n", tag, d, worst);
                ATD_CHECK(d <= tol_cs && common > 10 && sink.errors == 0);
                rows_free(&cs);
                f.FreeInstance(c);
            }
            check_errors2(&f, &ff, s, m, np);
            test_state2(&f, &ff, s, m, np, tag, s->kind == ATD_SCENARIO_RIG);
            dlclose(f.lib);
        } else {
            void *lib = dlopen(ff.so, RTLD_NOW | RTLD_LOCAL);
            ATD_CHECK(lib != NULL);
            if (lib == NULL) {
                free(ff.xml);
                continue;
            }
            fmi3InstantiateCoSimulationTYPE *inst = NULL;
            *(void **)(&inst) = dlsym(lib, "fmi3InstantiateCoSimulation");
            fmi3EnterInitializationModeTYPE *enter = NULL;
            *(void **)(&enter) = dlsym(lib, "fmi3EnterInitializationMode");
            fmi3ExitInitializationModeTYPE *exit_init = NULL;
            *(void **)(&exit_init) = dlsym(lib, "fmi3ExitInitializationMode");
            fmi3DoStepTYPE *step = NULL;
            *(void **)(&step) = dlsym(lib, "fmi3DoStep");
            fmi3GetFloat64TYPE *get = NULL;
            *(void **)(&get) = dlsym(lib, "fmi3GetFloat64");
            fmi3FreeInstanceTYPE *freei = NULL;
            *(void **)(&freei) = dlsym(lib, "fmi3FreeInstance");
            ATD_CHECK(inst != NULL && enter != NULL && exit_init != NULL && step != NULL &&
                      get != NULL && freei != NULL);
            char res[1200];
            snprintf(res, sizeof res, "%s/resources/", ff.dir);
            fmi3Instance c = inst("t3", "{token}", res, false, false, false, false, NULL, 0, NULL,
                                  NULL, NULL);
            ATD_CHECK(c != NULL);
            atd_fmu_layout l = atd_fmu_layout_of(m, np);
            fmi3ValueReference yvr[MAX_Y];
            double y[MAX_Y];
            for (size_t j = 0; j < m->ny; j++) {
                yvr[j] = l.y0 + (fmi3ValueReference)j;
            }
            rows cs = {0};
            int ok = c != NULL && enter(c, false, 0.0, s->t_start_s, false, 0.0) == fmi3OK &&
                     exit_init(c) == fmi3OK;
            long n = (long)floor(s->duration_s / s->output_interval_s + 0.5);
            for (long k = 0; ok && k <= n; k += 10) {
                double t = s->t_start_s + (double)k * s->output_interval_s;
                ok = get(c, yvr, m->ny, y, m->ny) == fmi3OK;
                rows_add(&cs, t, y, m->ny);
                long next = k + 10 < n ? k + 10 : n;
                if (k >= n) {
                    break;
                }
                fmi3Boolean ev = false, term = false, early = false;
                double last = 0.0;
                ok = ok && step(c, t, s->t_start_s + (double)next * s->output_interval_s - t, true,
                                &ev, &term, &early, &last) == fmi3OK;
                k = next - 10;
            }
            ATD_CHECK(ok);
            char worst[160] = "";
            size_t common = 0;
            double d = largest_difference(&ref, &cs, m->output_vars, skip, &common, worst, sizeof worst);
            printf("%s co-simulation, steps of 10 output intervals: largest difference %.3g (%s)\n",
                   tag, d, worst);
            ATD_CHECK(d <= tol_cs && common > 2);
            /* FMU state: got at the end, 20 steps on, set back, the same 20 steps again; the
             * serialized state in a second instance, the same again */
            {
                fmi3GetFMUStateTYPE *gst = NULL;
                fmi3SetFMUStateTYPE *sst = NULL;
                fmi3FreeFMUStateTYPE *fst = NULL;
                fmi3SerializedFMUStateSizeTYPE *zst = NULL;
                fmi3SerializeFMUStateTYPE *wst = NULL;
                fmi3DeserializeFMUStateTYPE *rst = NULL;
                *(void **)(&gst) = dlsym(lib, "fmi3GetFMUState");
                *(void **)(&sst) = dlsym(lib, "fmi3SetFMUState");
                *(void **)(&fst) = dlsym(lib, "fmi3FreeFMUState");
                *(void **)(&zst) = dlsym(lib, "fmi3SerializedFMUStateSize");
                *(void **)(&wst) = dlsym(lib, "fmi3SerializeFMUState");
                *(void **)(&rst) = dlsym(lib, "fmi3DeserializeFMUState");
                ATD_CHECK(gst != NULL && sst != NULL && fst != NULL && zst != NULL &&
                          wst != NULL && rst != NULL);
                double ys[3][20][MAX_Y];
                memset(ys, 0, sizeof ys); /* compared whole: the columns past ny too */
                double te = s->t_start_s + s->duration_s, hs = s->output_interval_s;
                fmi3FMUState st = NULL, st2 = NULL;
                ok = ok && gst(c, &st) == fmi3OK;
                size_t len = 0;
                ok = ok && zst(c, st, &len) == fmi3OK && len > 100;
                unsigned char *buf = malloc(len > 0 ? len : 1);
                ok = ok && buf != NULL && wst(c, st, buf, len) == fmi3OK;
                fmi3Instance c2 = inst("t3b", "{token}", res, false, false, false, false, NULL, 0,
                                       NULL, NULL, NULL);
                ok = ok && c2 != NULL && rst(c2, buf, len, &st2) == fmi3OK &&
                     sst(c2, st2) == fmi3OK;
                for (int pass = 0; ok && pass < 3; pass++) {
                    fmi3Instance ci = pass == 2 ? c2 : c;
                    if (pass == 1) {
                        ok = sst(c, st) == fmi3OK;
                    }
                    for (int k = 0; ok && k < 20; k++) {
                        fmi3Boolean e1 = false, e2 = false, e3 = false;
                        double last = 0.0;
                        ok = step(ci, te + k * hs, hs, true, &e1, &e2, &e3, &last) == fmi3OK &&
                             get(ci, yvr, m->ny, ys[pass][k], m->ny) == fmi3OK;
                    }
                }
                ATD_CHECK(ok);
                size_t nys = 20 * (size_t)MAX_Y;
                size_t d01 = differing(&ys[0][0][0], &ys[1][0][0], nys);
                size_t d02 = differing(&ys[0][0][0], &ys[2][0][0], nys);
                ATD_CHECK(d01 == 0 && d02 == 0);
                printf("%s: FMU state at the end (%zu bytes), 20 steps on: the same bit for bit "
                       "after SetFMUState and in a second instance: %s\n", tag, len,
                       d01 == 0 && d02 == 0 ? "yes" : "no");
                ATD_CHECK(fst(c, &st) == fmi3OK && st == NULL);
                ATD_CHECK(fst(c2, &st2) == fmi3OK);
                free(buf);
                if (c2 != NULL) {
                    freei(c2);
                }
            }
            /* a null instance, a null output argument */
            fmi3Boolean ev = false, term = false, early = false;
            ATD_CHECK_STATUS(step(NULL, 0.0, 0.1, true, &ev, &term, &early, NULL), fmi3Error);
            rows_free(&cs);
            freei(c);
            dlclose(lib);
        }
        free(ff.xml);
    }

    /* a parameter set by the importer: the run of the scenario with that value */
    if (s->kind == ATD_SCENARIO_DRIVELINE) {
        fmu_files ff = {0};
        char tag[160];
        snprintf(tag, sizeof tag, "%s_mass", name);
        if (export_fmu(file, 2, tag, &ff) == 0) {
            const char *mi = strstr(ff.xml, "modelIdentifier=\"");
            char id[128] = "";
            if (mi != NULL) {
                sscanf(mi + strlen("modelIdentifier=\""), "%127[^\"]", id);
            }
            snprintf(ff.so, sizeof ff.so, "%s/binaries/linux64/%s.so", ff.dir, id);
            fmi2_api f;
            if (load2(ff.so, &f) == 0) {
                size_t k = 0;
                ATD_CHECK_STATUS(atd_assembly_param_index(a, "vehicle.mass_kg", &k), ATD_OK);
                atd_fmu_layout l = atd_fmu_layout_of(m, np);
                log_sink sink = {0};
                fmi2CallbackFunctions cb;
                fmi2Component c = instantiate2(&f, &ff, fmi2CoSimulation, &sink, &cb);
                fmi2ValueReference pvr = l.p0 + (fmi2ValueReference)k;
                double mass = 1873.25;
                ATD_CHECK_STATUS(f.SetReal(c, &pvr, 1, &mass), fmi2OK);
                rows cs = {0}, heavy = {0};
                ATD_CHECK(run_cs2(&f, c, s, m, np, 1, &cs) == 0);
                atd_scenario *s2 = atd_scenario_load(ctx, path);
                ATD_CHECK_STATUS(atd_scenario_set_param(ctx, s2, "vehicle.mass_kg", mass), ATD_OK);
                ATD_CHECK_STATUS(atd_run_scenario(ctx, s2, on_row, &heavy, NULL), ATD_OK);
                char worst[160] = "";
                size_t common = 0;
                /* the states and the energies (a mode flag may switch one step apart: a
                 * slow crossing moves with the solver's tolerance) */
                const char *cont = ",energy_residual_J,torque_ratio,efficiency,stator_held,"
                                   "flow_mode,lockup_state,fuel_cut,idle_valve,gear,";
                double d = largest_difference(&heavy, &cs, m->output_vars, cont, &common, worst,
                                              sizeof worst);
                printf("%s: with the mass set, the largest difference is %s (%zu instants)\n", tag,
                       worst, common);
                double d0 = largest_difference(&ref, &cs, m->output_vars, cont, &common, worst,
                                               sizeof worst);
                printf("%s: vehicle.mass_kg = %g through fmi2SetReal: difference %.3g to the "
                       "run with that mass, %.3g to the run without\n", tag, mass, d, d0);
                /* The lock-up clutch locks 0.3 ms later in the steps of 10 ms: the ramping
                 * clutch torque one grid row apart is 3 % of its scale. */
                ATD_CHECK(d <= 5e-2 && d0 > 10.0 * d);
                rows_free(&cs);
                rows_free(&heavy);
                atd_scenario_destroy(s2);
                f.FreeInstance(c);
                dlclose(f.lib);
            }
            free(ff.xml);
        }
    }
    if (s->kind == ATD_SCENARIO_DRIVELINE) {
        test_tunable(ctx, path, file, name, s, m, np);
    }
    /* co-simulation with the fixed-step mode (--fixed-step), steps of ten grid steps: the
     * library's fixed-step run of the scenario on the same grid, to round-off */
    {
        fmu_files ff = {0};
        char tag[160];
        snprintf(tag, sizeof tag, "%s_fixed", name);
        if (export_fmu_with(file, 2, tag, "--fixed-step 1e-3", &ff) == 0) {
            const char *mi = strstr(ff.xml, "modelIdentifier=\"");
            char id[128] = "";
            if (mi != NULL) {
                sscanf(mi + strlen("modelIdentifier=\""), "%127[^\"]", id);
            }
            snprintf(ff.so, sizeof ff.so, "%s/binaries/linux64/%s.so", ff.dir, id);
            fmi2_api f;
            if (load2(ff.so, &f) == 0) {
                log_sink sink = {0};
                fmi2CallbackFunctions cb;
                fmi2Component c = instantiate2(&f, &ff, fmi2CoSimulation, &sink, &cb);
                rows cs = {0}, fixed = {0};
                ATD_CHECK(c != NULL && run_cs2(&f, c, s, m, np, 10, &cs) == 0);
                atd_scenario *s2 = atd_scenario_load(ctx, path);
                s2->solver.method = ATD_SOLVER_FIXED_STEP;
                s2->solver.fixed.step_s = 1e-3;
                ATD_CHECK_STATUS(atd_run_scenario(ctx, s2, on_row, &fixed, NULL), ATD_OK);
                char worst[160] = "";
                size_t common = 0;
                double d = largest_difference(&fixed, &cs, m->output_vars, skip, &common, worst,
                                              sizeof worst);
                printf("%s: co-simulation with the fixed step, steps of 10 output intervals: "
                       "largest difference %.3g to the fixed-step run (%s)\n", tag, d, worst);
                ATD_CHECK(d <= 1e-9 && common > 10);
                /* FMU state with the fixed step: after SetFMUstate the integrator starts again
                 * from the state, on the same grid (as after a discrete input's change: the
                 * initial event iteration, the indicators' signs afresh); two runs from one
                 * state are the same bit for bit, and the run that went on without a restart
                 * differs by the restart's effect (6.6e-8 of the magnitude on fig07) */
                fmi2Component c2 = instantiate2(&f, &ff, fmi2CoSimulation, &sink, &cb);
                atd_fmu_layout l = atd_fmu_layout_of(m, np);
                double h10 = 10.0 * s->output_interval_s, t0 = s->t_start_s, ta = t0 + 40 * h10;
                enum { NS = 30 };
                double *ya = malloc(sizeof(double) * NS * m->ny);
                double *yb = malloc(sizeof(double) * NS * m->ny);
                double *yc = malloc(sizeof(double) * NS * m->ny);
                double *yw = malloc(sizeof(double) * 40 * m->ny);
                ATD_CHECK_STATUS(f.SetupExperiment(c2, fmi2False, 0.0, t0, fmi2False, 0.0), fmi2OK);
                ATD_CHECK_STATUS(f.EnterInitializationMode(c2), fmi2OK);
                ATD_CHECK_STATUS(f.ExitInitializationMode(c2), fmi2OK);
                cs_steps(&f, c2, m, &l, t0, h10, 40, yw);
                fmi2FMUstate st = NULL;
                ATD_CHECK_STATUS(f.GetFMUstate(c2, &st), fmi2OK);
                cs_steps(&f, c2, m, &l, ta, h10, NS, ya);
                ATD_CHECK_STATUS(f.SetFMUstate(c2, st), fmi2OK);
                cs_steps(&f, c2, m, &l, ta, h10, NS, yb);
                ATD_CHECK_STATUS(f.SetFMUstate(c2, st), fmi2OK);
                cs_steps(&f, c2, m, &l, ta, h10, NS, yc);
                double worst_rel = 0.0;
                for (size_t i = 0; i < (size_t)NS * m->ny; i++) {
                    double scale = fmax(1e-3, fabs(ya[i]));
                    worst_rel = fmax(worst_rel, fabs(ya[i] - yb[i]) / scale);
                }
                size_t dbc = differing(yb, yc, (size_t)NS * m->ny);
                printf("%s: FMU state with the fixed step: %zu outputs differ between two runs "
                       "from one state; %.3g relative to the run without a restart\n", tag, dbc,
                       worst_rel);
                ATD_CHECK(dbc == 0 && worst_rel <= 1e-6);
                ATD_CHECK_STATUS(f.FreeFMUstate(c2, &st), fmi2OK);
                f.FreeInstance(c2);
                free(ya);
                free(yb);
                free(yc);
                free(yw);
                rows_free(&cs);
                rows_free(&fixed);
                atd_scenario_destroy(s2);
                f.FreeInstance(c);
                dlclose(f.lib);
            }
            free(ff.xml);
        }
    }
    rows_free(&ref);
    atd_assembly_destroy(a);
    atd_scenario_destroy(s);
    atd_ctx_destroy(ctx);
}

int main(void)
{
    /* Columns left out of the comparison: the energy residual (a difference of large sums,
     * at round-off) and the converter's ratios at a vanishing flow, where they are 0/0. */
    const char *skip = ",energy_residual_J,torque_ratio,efficiency,shaft_efficiency,";
    test_scenario("scenarios/fig04_rig_lockup.cfg", "rig_lockup", skip, 1e-4, 3e-2);
    test_scenario("scenarios/fig07_accel_lockup.cfg", "accel_lockup", skip, 1e-4, 3e-2);
    free(g_foreign);
    ATD_TEST_END();
}

#else

int main(void)
{
    printf("test_fmu: built without libzip, `atdrive fmu` is left out: nothing to test\n");
    return 0;
}

#endif
