/* atdrive fmu SCENARIO --fmi 2|3 --kind me|cs|both --out NAME.fmu: exports the scenario's
 * assembly as an FMU (docs/fmu.md). The archive holds modelDescription.xml, written here from
 * the model's own tables (the output columns of the CSV, the inputs, the states, the
 * parameter tables with their units and ranges, the start values of the scenario's files),
 * the FMU's shared library (atdrive_fmu.so, built beside this program) under the FMI
 * version's platform folder, and the scenario itself in resources/ (model/scenario_blob.h),
 * from which every instance rebuilds the assembly. Written with libzip; a build without it
 * leaves the command out and says so. */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "atdrive/assembly.h"
#include "atdrive/io.h"
#include "atdrive/status.h"
#include "atdrive/version.h"
#include "cli.h"
#include "cli_output.h"
#include "fmu/fmu.h"
#include "model/scenario_blob.h"

#ifdef ATD_HAVE_LIBZIP
#include <zip.h>
#endif

#ifndef ATD_FMU_LIBRARY_NAME
#define ATD_FMU_LIBRARY_NAME "atdrive_fmu.so"
#endif

static void fmu_usage(FILE *f)
{
    fprintf(f,
            "usage: atdrive fmu SCENARIO --fmi 2|3 --kind me|cs|both --out NAME.fmu\n"
            "                   [--fixed-step H]\n\n"
            "Exports the scenario's rig or driveline as a Functional Mock-up Unit: FMI 2.0\n"
            "or 3.0, model exchange (me: the importer's solver integrates the states and\n"
            "locates the mode switches from the event indicators), co-simulation (cs: each\n"
            "communication step runs atdrive's own solver, the scenario's solver settings)\n"
            "or both. Every parameter of the scenario's parameter tables is an FMI parameter\n"
            "(start values from its files), every output column an output; the inputs follow\n"
            "the scenario's profiles until the importer sets them.\n"
            "--fixed-step H: co-simulation steps with the fixed-step real-time mode (RK4,\n"
            "step H seconds, events located) instead of CVODE; a communication step must\n"
            "then be at least H, and a multiple of H keeps the grid. docs/fmu.md.\n");
}

typedef struct export_spec {
    int fmi;     /* 2 or 3 */
    int me, cs;  /* the interfaces */
#ifdef ATD_HAVE_LIBZIP
    char id[128]; /* modelIdentifier */
    char token[40];
#endif
} export_spec;

#ifdef ATD_HAVE_LIBZIP

/* ---- a growing text buffer ------------------------------------------------------------------ */

typedef struct xbuf {
    char *s;
    size_t n, cap;
    int failed;
} xbuf;

static void xprintf(xbuf *b, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

static void xprintf(xbuf *b, const char *fmt, ...)
{
    if (b->failed) {
        return;
    }
    for (;;) {
        va_list ap;
        va_start(ap, fmt);
        int w = vsnprintf(b->s + b->n, b->cap - b->n, fmt, ap);
        va_end(ap);
        if (w < 0) {
            b->failed = 1;
            return;
        }
        if ((size_t)w < b->cap - b->n) {
            b->n += (size_t)w;
            return;
        }
        size_t ncap = 2 * b->cap + (size_t)w + 1;
        char *ns = realloc(b->s, ncap);
        if (ns == NULL) {
            b->failed = 1;
            return;
        }
        b->s = ns;
        b->cap = ncap;
    }
}

/* text made safe inside a double-quoted XML attribute */
static const char *esc(const char *text, char *out, size_t len)
{
    size_t n = 0;
    for (const char *p = text != NULL ? text : ""; *p != '\0' && n + 7 < len; p++) {
        const char *rep = NULL;
        switch (*p) {
        case '&': rep = "&amp;"; break;
        case '<': rep = "&lt;"; break;
        case '>': rep = "&gt;"; break;
        case '"': rep = "&quot;"; break;
        default: break;
        }
        if (rep != NULL) {
            size_t k = strlen(rep);
            memcpy(out + n, rep, k);
            n += k;
        } else if ((unsigned char)*p >= 0x20) {
            out[n++] = *p;
        }
    }
    out[n] = '\0';
    return out;
}

/* ---- modelDescription.xml ---------------------------------------------------------------- */

static int has_unit(const char *unit)
{
    return unit != NULL && unit[0] != '\0' && strcmp(unit, "-") != 0;
}

/* Adds unit to the list units[*n] (at most max) when it is a unit and not there yet. */
static void collect_unit(const char **units, size_t *n, size_t max, const char *unit)
{
    if (!has_unit(unit)) {
        return;
    }
    for (size_t i = 0; i < *n; i++) {
        if (strcmp(units[i], unit) == 0) {
            return;
        }
    }
    if (*n < max) {
        units[(*n)++] = unit;
    }
}

static void unit_attr(xbuf *b, const char *unit)
{
    char e[256];
    if (has_unit(unit)) {
        xprintf(b, " unit=\"%s\"", esc(unit, e, sizeof e));
    }
}

/* One variable: the element (ScalarVariable with its type child for FMI 2, the typed element
 * for FMI 3) with name, value reference, description, causality, variability, initial; then
 * type attributes in attrs (start, min, max, derivative). */
static void variable(xbuf *b, const export_spec *x, const char *type, const char *name,
                     unsigned vr, const char *description, const char *causality,
                     const char *variability, const char *initial, const char *unit,
                     const char *attrs)
{
    char en[512], ed[1024];
    esc(name, en, sizeof en);
    esc(description, ed, sizeof ed);
    if (x->fmi == 2) {
        xprintf(b, "    <ScalarVariable name=\"%s\" valueReference=\"%u\" description=\"%s\" "
                   "causality=\"%s\" variability=\"%s\"",
                en, vr, ed, causality, variability);
        if (initial != NULL) {
            xprintf(b, " initial=\"%s\"", initial);
        }
        xprintf(b, ">\n      <%s", type);
        if (strcmp(type, "Real") == 0) {
            unit_attr(b, unit);
        }
        xprintf(b, "%s/>\n    </ScalarVariable>\n", attrs);
    } else {
        const char *t3 = strcmp(type, "Real") == 0 ? "Float64"
                         : strcmp(type, "Integer") == 0 ? "Int32" : "Boolean";
        xprintf(b, "    <%s name=\"%s\" valueReference=\"%u\" description=\"%s\" "
                   "causality=\"%s\" variability=\"%s\"",
                t3, en, vr, ed, causality, variability);
        if (initial != NULL) {
            xprintf(b, " initial=\"%s\"", initial);
        }
        if (strcmp(type, "Real") == 0) {
            unit_attr(b, unit);
        }
        xprintf(b, "%s/>\n", attrs);
    }
}

/* The index of a variable in ModelVariables (FMI 2, from 1) or its value reference (FMI 3). */
static unsigned ref(const export_spec *x, unsigned vr)
{
    return x->fmi == 2 ? vr + 1 : vr;
}

static void structure_entry(xbuf *b, const export_spec *x, const char *fmi3_element, unsigned vr)
{
    if (x->fmi == 2) {
        xprintf(b, "      <Unknown index=\"%u\"/>\n", ref(x, vr));
    } else {
        xprintf(b, "    <%s valueReference=\"%u\"/>\n", fmi3_element, vr);
    }
}

static int model_description(atd_ctx *ctx, const atd_scenario *s, const atd_assembly *a,
                             const export_spec *x, xbuf *b)
{
    const atd_model *m = atd_assembly_model(a);
    size_t np = atd_assembly_param_count(a);
    atd_fmu_layout l = atd_fmu_layout_of(m, np);
    char e1[1024], e2[256], attrs[512];

    xprintf(b, "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    const char *kind = s->kind == ATD_SCENARIO_RIG ? "converter dynamometer rig" : "automatic driveline";
    snprintf(e1, sizeof e1, "atdrive %s of scenario %.127s", kind, s->name);
    char desc[1200];
    esc(e1, desc, sizeof desc);
    if (x->fmi == 2) {
        xprintf(b, "<fmiModelDescription fmiVersion=\"2.0\" modelName=\"%s\" guid=\"%s\" "
                   "description=\"%s\" generationTool=\"atdrive %s\" "
                   "variableNamingConvention=\"flat\" numberOfEventIndicators=\"%zu\">\n",
                esc(s->name, e2, sizeof e2), x->token, desc, atd_version(), l.ng);
        if (x->me) {
            xprintf(b, "  <ModelExchange modelIdentifier=\"%s\" canGetAndSetFMUstate=\"true\" "
                       "canSerializeFMUstate=\"true\" canNotUseMemoryManagementFunctions=\"true\"/>\n",
                    x->id);
        }
        if (x->cs) {
            xprintf(b, "  <CoSimulation modelIdentifier=\"%s\" "
                       "canHandleVariableCommunicationStepSize=\"true\" canGetAndSetFMUstate=\"true\" "
                       "canSerializeFMUstate=\"true\" canNotUseMemoryManagementFunctions=\"true\"/>\n",
                    x->id);
        }
    } else {
        xprintf(b, "<fmiModelDescription fmiVersion=\"3.0\" modelName=\"%s\" "
                   "instantiationToken=\"%s\" description=\"%s\" generationTool=\"atdrive %s\" "
                   "variableNamingConvention=\"flat\">\n",
                esc(s->name, e2, sizeof e2), x->token, desc, atd_version());
        if (x->me) {
            xprintf(b, "  <ModelExchange modelIdentifier=\"%s\" canGetAndSetFMUState=\"true\" "
                       "canSerializeFMUState=\"true\"/>\n", x->id);
        }
        if (x->cs) {
            xprintf(b, "  <CoSimulation modelIdentifier=\"%s\" "
                       "canHandleVariableCommunicationStepSize=\"true\" hasEventMode=\"false\" "
                       "canGetAndSetFMUState=\"true\" canSerializeFMUState=\"true\"/>\n", x->id);
        }
    }

    /* Units: every unit of an output, an input or a parameter. */
    const char *units[512];
    size_t nunits = 0;
    for (size_t j = 0; j < l.ny; j++) {
        collect_unit(units, &nunits, 512, m->output_vars[j].unit);
    }
    for (size_t k = 0; k < l.nu; k++) {
        collect_unit(units, &nunits, 512, m->input_vars[k].unit);
    }
    for (size_t k = 0; k < np; k++) {
        atd_param_info info;
        atd_assembly_param_info(a, k, &info);
        collect_unit(units, &nunits, 512, info.unit);
    }
    if (nunits > 0) {
        xprintf(b, "  <UnitDefinitions>\n");
        for (size_t i = 0; i < nunits; i++) {
            xprintf(b, "    <Unit name=\"%s\"/>\n", esc(units[i], e2, sizeof e2));
        }
        xprintf(b, "  </UnitDefinitions>\n");
    }
    xprintf(b, "  <LogCategories>\n"
               "    <Category name=\"logEvents\" description=\"every event update: time, kind, "
               "the modes after it\"/>\n"
               "    <Category name=\"logStatusError\" description=\"errors: forbidden calls, "
               "values out of range, model and solver failures\"/>\n"
               "    <Category name=\"logStatusDiscard\" description=\"evaluations refused at a "
               "state\"/>\n"
               "  </LogCategories>\n");
    xprintf(b, "  <DefaultExperiment startTime=\"%.17g\" stopTime=\"%.17g\" tolerance=\"%.17g\" "
               "stepSize=\"%.17g\"/>\n",
            s->t_start_s, s->t_start_s + s->duration_s, s->solver.rtol, s->output_interval_s);

    xprintf(b, "  <ModelVariables>\n");
    variable(b, x, "Real", "time", 0, "simulation time [s]", "independent", "continuous", NULL,
             "s", "");
    for (size_t j = 0; j < l.ny; j++) {
        const atd_var *v = &m->output_vars[j];
        variable(b, x, "Real", v->name, l.y0 + (unsigned)j, v->description, "output",
                 "continuous", NULL, v->unit, "");
    }
    for (size_t k = 0; k < l.nu; k++) {
        const atd_var *v = &m->input_vars[k];
        const atd_input_info *info = &m->input_info[k];
        char name[160];
        snprintf(name, sizeof name, "input.%s", v->name);
        double start = 0.0;
        const atd_profile *p = NULL;
        if (s->kind == ATD_SCENARIO_RIG) {
            p = strcmp(v->name, "pump_torque_Nm") == 0 ? &s->rig.pump_torque_Nm
                : strcmp(v->name, "lockup_command") == 0 ? &s->rig.lockup_command : NULL;
        } else {
            p = strcmp(v->name, "throttle_deg") == 0 ? &s->driveline.throttle_deg
                : strcmp(v->name, "brake_Nm") == 0 ? &s->driveline.brake_Nm
                : strcmp(v->name, "selector") == 0 ? &s->driveline.selector : NULL;
        }
        if (p != NULL) {
            start = atd_profile_eval(p, s->t_start_s);
        }
        start = fmin(fmax(start, info->min), info->max);
        snprintf(e1, sizeof e1, "%s; until set, the scenario's profile", v->description);
        snprintf(attrs, sizeof attrs, " start=\"%.17g\" min=\"%.17g\" max=\"%.17g\"", start,
                 info->min, info->max);
        variable(b, x, "Real", name, l.u0 + (unsigned)k, e1, "input",
                 info->discrete ? "discrete" : "continuous", NULL, v->unit, attrs);
    }
    for (size_t i = 0; i < l.nx; i++) {
        char name[160];
        snprintf(name, sizeof name, "state.%s", m->state_names[i]);
        variable(b, x, "Real", name, l.x0 + (unsigned)i, "continuous state of the model",
                 "local", "continuous", "calculated", NULL, "");
    }
    for (size_t i = 0; i < l.nx; i++) {
        char name[180];
        snprintf(name, sizeof name, "der(state.%s)", m->state_names[i]);
        snprintf(attrs, sizeof attrs, " derivative=\"%u\"", ref(x, l.x0 + (unsigned)i));
        variable(b, x, "Real", name, l.dx0 + (unsigned)i, "time derivative of the state",
                 "local", "continuous", "calculated", NULL, attrs);
    }
    for (size_t i = 0; i < l.ng; i++) {
        char name[64];
        snprintf(name, sizeof name, "event_indicator_%zu", i);
        const char *what = m->indicator_names != NULL && m->indicator_names[i] != NULL
                               ? m->indicator_names[i] : "mode switch";
        snprintf(e1, sizeof e1, "event indicator: %s (its sign change is the event)", what);
        variable(b, x, "Real", name, l.g0 + (unsigned)i, e1, "local", "continuous", "calculated",
                 NULL, "");
    }
    for (size_t k = 0; k < np; k++) {
        atd_param_info info;
        double v = 0.0;
        if (atd_assembly_param_info(a, k, &info) != ATD_OK ||
            atd_assembly_get_param_at(a, k, &v) != ATD_OK) {
            return atd_ctx_status(ctx);
        }
        const char *type = info.kind == ATD_PARAM_BOOL ? "Boolean"
                           : info.kind == ATD_PARAM_INT || info.kind == ATD_PARAM_LONG ? "Integer"
                                                                                      : "Real";
        if (info.kind == ATD_PARAM_BOOL) {
            snprintf(attrs, sizeof attrs, " start=\"%s\"", v != 0.0 ? "true" : "false");
        } else if (strcmp(type, "Integer") == 0) {
            double lo = fmax(info.min, (double)INT32_MIN), hi = fmin(info.max, (double)INT32_MAX);
            snprintf(attrs, sizeof attrs, " start=\"%.0f\" min=\"%.0f\" max=\"%.0f\"", v, ceil(lo),
                     floor(hi));
        } else {
            int w = snprintf(attrs, sizeof attrs, " start=\"%.17g\"", v);
            if (isfinite(info.min) && w > 0) {
                w += snprintf(attrs + w, sizeof attrs - (size_t)w, " min=\"%.17g\"", info.min);
            }
            if (isfinite(info.max) && w > 0) {
                snprintf(attrs + w, sizeof attrs - (size_t)w, " max=\"%.17g\"", info.max);
            }
        }
        variable(b, x, type, info.name, l.p0 + (unsigned)k, info.description, "parameter",
                 info.tunable ? "tunable" : "fixed", "exact", info.unit, attrs);
    }
    xprintf(b, "  </ModelVariables>\n");

    /* The structure: outputs, derivatives and initial unknowns, in this order, each by index
     * ascending; FMI 3 also lists the event indicators. No dependencies are given: every
     * output and derivative may depend on every state and input. */
    xprintf(b, "  <ModelStructure>\n");
    if (x->fmi == 2) {
        xprintf(b, "    <Outputs>\n");
    }
    for (size_t j = 0; j < l.ny; j++) {
        structure_entry(b, x, "Output", l.y0 + (unsigned)j);
    }
    if (x->fmi == 2) {
        xprintf(b, "    </Outputs>\n    <Derivatives>\n");
    }
    for (size_t i = 0; i < l.nx; i++) {
        structure_entry(b, x, "ContinuousStateDerivative", l.dx0 + (unsigned)i);
    }
    if (x->fmi == 2) {
        xprintf(b, "    </Derivatives>\n    <InitialUnknowns>\n");
    }
    for (size_t j = 0; j < l.ny; j++) {
        structure_entry(b, x, "InitialUnknown", l.y0 + (unsigned)j);
    }
    for (size_t i = 0; i < 2 * l.nx; i++) {
        structure_entry(b, x, "InitialUnknown", l.x0 + (unsigned)i);
    }
    if (x->fmi == 2) {
        xprintf(b, "    </InitialUnknowns>\n");
    } else {
        for (size_t i = 0; i < l.ng; i++) {
            structure_entry(b, x, "EventIndicator", l.g0 + (unsigned)i);
        }
    }
    xprintf(b, "  </ModelStructure>\n</fmiModelDescription>\n");
    if (b->failed) {
        return atd_ctx_error(ctx, ATD_ERR_NOMEM, "modelDescription.xml: out of memory");
    }
    return ATD_OK;
}

/* A token for guid / instantiationToken: FNV-1a of the description without it and of the
 * scenario, written as a UUID. */
static void make_token(const char *text, size_t n, const unsigned char *blob, size_t blen,
                       char out[40])
{
    uint64_t h1 = 1469598103934665603ULL, h2 = 1099511628211ULL * 31u;
    for (size_t i = 0; i < n; i++) {
        h1 = (h1 ^ (unsigned char)text[i]) * 1099511628211ULL;
    }
    for (size_t i = 0; i < blen; i++) {
        h2 = (h2 ^ blob[i]) * 1099511628211ULL;
    }
    snprintf(out, 40, "{%08x-%04x-%04x-%04x-%012llx}", (unsigned)(h1 >> 32),
             (unsigned)(h1 >> 16) & 0xffffu, (unsigned)h1 & 0xffffu, (unsigned)(h2 >> 48),
             (unsigned long long)(h2 & 0xffffffffffffULL));
}

/* The scenario name as a C identifier (modelIdentifier names the shared library). */
static void identifier(const char *name, char *out, size_t len)
{
    size_t n = 0;
    if (!((name[0] >= 'A' && name[0] <= 'Z') || (name[0] >= 'a' && name[0] <= 'z') ||
          name[0] == '_')) {
        out[n++] = 'm';
        out[n++] = '_';
    }
    for (const char *p = name; *p != '\0' && n + 1 < len; p++) {
        int ok = (*p >= 'A' && *p <= 'Z') || (*p >= 'a' && *p <= 'z') || (*p >= '0' && *p <= '9');
        out[n++] = '_';
        if (ok) {
            out[n - 1] = *p;
        }
    }
    out[n] = '\0';
}

/* The FMU library: beside this program (the build tree, and the installed libexec folder). */
static int library_path(char *out, size_t len)
{
    char self[4096];
    ssize_t n = readlink("/proc/self/exe", self, sizeof self - 1);
    if (n <= 0) {
        return -1;
    }
    self[n] = '\0';
    char *slash = strrchr(self, '/');
    if (slash != NULL) {
        *slash = '\0';
    }
    int w = snprintf(out, len, "%s/%s", self, ATD_FMU_LIBRARY_NAME);
    return w > 0 && (size_t)w < len ? 0 : -1;
}

static int zip_add_buffer(zip_t *z, const char *name, const void *data, size_t len)
{
    zip_source_t *src = zip_source_buffer(z, data, len, 0);
    if (src == NULL) {
        return -1;
    }
    if (zip_file_add(z, name, src, ZIP_FL_OVERWRITE | ZIP_FL_ENC_UTF_8) < 0) {
        zip_source_free(src);
        return -1;
    }
    return 0;
}

static int write_fmu(const char *out, const export_spec *x, const char *xml, size_t xml_len,
                     const unsigned char *blob, size_t blob_len, const char *lib)
{
    int err = 0;
    zip_t *z = zip_open(out, ZIP_CREATE | ZIP_TRUNCATE, &err);
    if (z == NULL) {
        zip_error_t ze;
        zip_error_init_with_code(&ze, err);
        atd_cli_line(stderr, "atdrive fmu: cannot create '%s': %s", out, zip_error_strerror(&ze));
        zip_error_fini(&ze);
        return -1;
    }
    char bin[256];
    snprintf(bin, sizeof bin, "binaries/%s/%s.so", x->fmi == 2 ? "linux64" : "x86_64-linux",
             x->id);
    zip_source_t *libsrc = zip_source_file(z, lib, 0, -1);
    int bad = zip_add_buffer(z, "modelDescription.xml", xml, xml_len) != 0 ||
              zip_add_buffer(z, "resources/" ATD_FMU_SCENARIO_FILE, blob, blob_len) != 0 ||
              libsrc == NULL || zip_file_add(z, bin, libsrc, ZIP_FL_OVERWRITE) < 0;
    if (bad) {
        atd_cli_line(stderr, "atdrive fmu: cannot add to '%s': %s", out, zip_strerror(z));
        zip_discard(z);
        return -1;
    }
    if (zip_close(z) != 0) {
        atd_cli_line(stderr, "atdrive fmu: cannot write '%s': %s", out, zip_strerror(z));
        zip_discard(z);
        return -1;
    }
    return 0;
}
#endif

int atd_cmd_fmu(int argc, char **argv)
{
    const char *scenario = NULL, *out = NULL;
    export_spec x = {.fmi = 0};
    const char *kind = NULL;
    double fixed_step = 0.0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (strcmp(a, "--help") == 0 || strcmp(a, "-h") == 0) {
            fmu_usage(stdout);
            return ATD_EXIT_OK;
        }
        if ((strcmp(a, "--fmi") == 0 || strcmp(a, "--kind") == 0 || strcmp(a, "--out") == 0 ||
             strcmp(a, "--fixed-step") == 0) &&
            i + 1 >= argc) {
            atd_cli_line(stderr, "atdrive fmu: %s needs a value", a);
            return ATD_EXIT_USAGE;
        }
        if (strcmp(a, "--fmi") == 0) {
            const char *v = argv[++i];
            x.fmi = strcmp(v, "2") == 0 ? 2 : strcmp(v, "3") == 0 ? 3 : -1;
            if (x.fmi < 0) {
                atd_cli_line(stderr, "atdrive fmu: --fmi '%s': allowed 2 (FMI 2.0) or 3 (FMI 3.0)", v);
                return ATD_EXIT_USAGE;
            }
        } else if (strcmp(a, "--fixed-step") == 0) {
            if (atd_cli_number("--fixed-step", argv[++i], 1e-9, 1e3, &fixed_step) != 0) {
                return ATD_EXIT_USAGE;
            }
        } else if (strcmp(a, "--kind") == 0) {
            kind = argv[++i];
        } else if (strcmp(a, "--out") == 0) {
            out = argv[++i];
        } else if (a[0] == '-') {
            atd_cli_line(stderr, "atdrive fmu: unknown option '%s' (see atdrive fmu --help)", a);
            return ATD_EXIT_USAGE;
        } else if (scenario == NULL) {
            scenario = a;
        } else {
            atd_cli_line(stderr, "atdrive fmu: one scenario file only ('%s' and '%s')", scenario, a);
            return ATD_EXIT_USAGE;
        }
    }
    if (kind == NULL) {
        kind = "both";
    }
    x.me = strcmp(kind, "me") == 0 || strcmp(kind, "both") == 0;
    x.cs = strcmp(kind, "cs") == 0 || strcmp(kind, "both") == 0;
    if (!x.me && !x.cs) {
        atd_cli_line(stderr, "atdrive fmu: --kind '%s': allowed me, cs or both", kind);
        return ATD_EXIT_USAGE;
    }
    if (scenario == NULL || out == NULL || x.fmi == 0) {
        fmu_usage(stderr);
        return ATD_EXIT_USAGE;
    }
    size_t olen = strlen(out);
    if (olen < 5 || strcmp(out + olen - 4, ".fmu") != 0) {
        atd_cli_line(stderr, "atdrive fmu: --out '%s': the file name must end in .fmu", out);
        return ATD_EXIT_USAGE;
    }
#ifndef ATD_HAVE_LIBZIP
    (void)fixed_step;
    atd_cli_line(stderr, "atdrive fmu: this atdrive was built without libzip, which writes the "
                 "FMU archive (Debian libzip-dev; configure again)");
    return ATD_EXIT_FAIL;
#else
    char lib[4200];
    if (library_path(lib, sizeof lib) != 0 || access(lib, R_OK) != 0) {
        atd_cli_line(stderr, "atdrive fmu: the FMU library '%s' is missing (it is built and "
                     "installed beside %s)", lib, "atdrive-full");
        return ATD_EXIT_FAIL;
    }
    atd_ctx *ctx = atd_ctx_create();
    if (ctx == NULL) {
        atd_cli_line(stderr, "atdrive fmu: out of memory");
        return ATD_EXIT_FAIL;
    }
    int status = ATD_EXIT_FAIL;
    atd_scenario *s = atd_scenario_load(ctx, scenario);
    atd_assembly *a = s != NULL ? atd_assembly_create(ctx, s) : NULL;
    unsigned char *blob = NULL;
    size_t blob_len = 0;
    xbuf b = {0};
    if (s != NULL && fixed_step > 0.0) {
        s->solver.method = ATD_SOLVER_FIXED_STEP;
        s->solver.fixed.step_s = fixed_step;
    }
    if (a == NULL || atd_scenario_blob_write(ctx, s, &blob, &blob_len) != ATD_OK) {
        atd_cli_report(ctx);
        goto done;
    }
    identifier(s->name, x.id, sizeof x.id);
    /* The token hashes the description written with a blank one, then the real one is
     * written: the same scenario and options give the same token. */
    snprintf(x.token, sizeof x.token, "{00000000-0000-0000-0000-000000000000}");
    if (model_description(ctx, s, a, &x, &b) != ATD_OK) {
        atd_cli_report(ctx);
        goto done;
    }
    make_token(b.s, b.n, blob, blob_len, x.token);
    b.n = 0;
    if (model_description(ctx, s, a, &x, &b) != ATD_OK) {
        atd_cli_report(ctx);
        goto done;
    }
    if (write_fmu(out, &x, b.s, b.n, blob, blob_len, lib) != 0) {
        goto done;
    }
    const atd_model *m = atd_assembly_model(a);
    printf("fmu %s: FMI %d.0 %s, %zu states, %zu event indicators, %zu inputs, %zu outputs, "
           "%zu parameters\n",
           out, x.fmi, x.me && x.cs ? "model exchange and co-simulation" : x.me ? "model exchange" : "co-simulation",
           m->nx, m->ng, m->nu, m->ny, atd_assembly_param_count(a));
    status = ATD_EXIT_OK;
done:
    free(b.s);
    free(blob);
    atd_assembly_destroy(a);
    atd_scenario_destroy(s);
    atd_ctx_destroy(ctx);
    return status;
#endif
}
