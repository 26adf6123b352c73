/* atdrive engine-map [SCENARIO] --out DIR [--speeds-rpm MIN,MAX,N]: the mean-value engine's
 * steady maps in the format of the engine from maps (docs/file-formats.md, engine maps):
 * DIR/<name>.vfld (full load and motoring), DIR/<name>.vmap (fuel), DIR/<name>_throttle.csv
 * (torque versus throttle) and DIR/<name>_engine.cfg, the parameter file that selects the
 * engine from maps with these files (for atdrive cycle --params or a scenario's engine group).
 * Speeds in rpm to 15 digits (round by construction), the rest to 17: read back, they are
 * the same doubles. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "atdrive/engine.h"
#include "atdrive/io.h"
#include "atdrive/scenario.h"
#include "atdrive/status.h"
#include "cli.h"
#include "cli_output.h"
#include "writers/outfile.h"

#define RPM (3.14159265358979323846 / 30.0)
#define TEXT_MAX ((size_t)1 << 20)

static void em_usage(FILE *f)
{
    fprintf(f,
            "usage: atdrive engine-map [SCENARIO] [--params FILE] --out DIR\n"
            "                          [--speeds-rpm MIN,MAX,N]\n\n"
            "Writes the steady maps of the mean-value engine (of SCENARIO's engine group, or of\n"
            "the engine group of the parameter file FILE, else the paper's engine) in the\n"
            "format of the engine from maps: DIR/<name>.vfld (full\n"
            "load at 90 deg and motoring torque in the fuel cut), DIR/<name>.vmap (fuel rate\n"
            "over speed and torque), DIR/<name>_throttle.csv (torque over speed and throttle)\n"
            "and DIR/<name>_engine.cfg, a parameter file with engine.model = \"map\" naming\n"
            "them (atdrive cycle udds --params DIR/<name>_engine.cfg runs the map engine).\n"
            "<name> is the scenario's name, else \"engine\". --speeds-rpm: N speeds evenly from\n"
            "MIN to MAX (default 500,6500,25). docs/model-engine.md, engine from maps.\n");
}

/* A growing text buffer; the first failure sticks. */
typedef struct text {
    char *s;
    size_t n;
    int failed;
} text;

static void put(text *t, const char *fmt, ...) ATD_CLI_PRINTF(2, 3);
static void put(text *t, const char *fmt, ...)
{
    if (t->failed) {
        return;
    }
    va_list ap;
    va_start(ap, fmt);
    int w = vsnprintf(t->s + t->n, TEXT_MAX - t->n, fmt, ap);
    va_end(ap);
    if (w < 0 || (size_t)w >= TEXT_MAX - t->n) {
        t->failed = 1;
        return;
    }
    t->n += (size_t)w;
}

static int write_text(atd_ctx *ctx, const char *dir, const char *name, const char *suffix,
                      text *t)
{
    char path[4096];
    int w = snprintf(path, sizeof path, "%s/%s%s", dir, name, suffix);
    if (w < 0 || (size_t)w >= sizeof path) {
        return atd_ctx_error(ctx, ATD_ERR_INVALID, "engine-map: output path too long");
    }
    if (t->failed) {
        return atd_ctx_error(ctx, ATD_ERR_NOMEM, "engine-map: %s is longer than %zu bytes",
                             path, TEXT_MAX);
    }
    int rc = atd_out_write(ctx, path, t->s, t->n);
    if (rc == ATD_OK) {
        printf("wrote %s\n", path);
    }
    t->n = 0;
    return rc;
}

static void put_table(text *t, const atd_engine_table *tb, const char *header, double y_scale,
                      double z_scale)
{
    put(t, "%s\n", header);
    for (size_t r = 0; r < tb->n_speeds; r++) {
        for (size_t k = tb->row_start[r]; k < tb->row_start[r + 1]; k++) {
            put(t, "%.15g,%.17g,%.17g\n", tb->speed_rad_s[r] / RPM, tb->y[k] * y_scale,
                tb->z[k] * z_scale);
        }
    }
}

static int write_maps(atd_ctx *ctx, const atd_engine_map *m, const char *dir, const char *name,
                      const char *source)
{
    text t = {malloc(TEXT_MAX), 0, 0};
    if (t.s == NULL) {
        return atd_ctx_error(ctx, ATD_ERR_NOMEM, "engine-map: out of memory");
    }
    put(&t, "# full load and motoring torque of the mean-value engine of %s (atdrive "
            "engine-map)\n", source);
    put(&t, "engine speed [rpm],full load torque [Nm],motoring torque [Nm]\n");
    for (size_t i = 0; i < m->n_full_load; i++) {
        put(&t, "%.15g,%.17g,%.17g\n", m->fl_speed_rad_s[i] / RPM, m->fl_torque_Nm[i],
            m->fl_motoring_Nm[i]);
    }
    int rc = write_text(ctx, dir, name, ".vfld", &t);
    if (rc == ATD_OK) {
        put(&t, "# steady fuel rate of the mean-value engine of %s (atdrive engine-map)\n",
            source);
        put_table(&t, &m->fuel, "engine speed [rpm],torque [Nm],fuel consumption [g/h]", 1.0,
                  3.6e6);
        rc = write_text(ctx, dir, name, ".vmap", &t);
    }
    if (rc == ATD_OK) {
        put(&t, "# steady brake torque of the mean-value engine of %s over throttle, idle "
                "valve closed (atdrive engine-map)\n", source);
        put_table(&t, &m->throttle, "engine speed [rpm],throttle [deg],torque [Nm]", 1.0, 1.0);
        rc = write_text(ctx, dir, name, "_throttle.csv", &t);
    }
    if (rc == ATD_OK) {
        put(&t,
            "# The engine from maps with the steady maps of the mean-value engine of %s\n"
            "# (atdrive engine-map). The idle, fuel-cut and rev-limiter settings and the crank\n"
            "# inertia are the engine group's other keys (their defaults: the paper's).\n"
            "engine = {\n"
            "  model = \"map\";\n"
            "  full_load = \"%s.vfld\";\n"
            "  fuel_map = \"%s.vmap\";\n"
            "  throttle_map = \"%s_throttle.csv\";\n"
            "  torque_lag_s = %.17g;\n"
            "  idle_torque_range_Nm = %.17g;\n"
            "};\n",
            source, name, name, name, m->torque_lag_s, m->idle_torque_range_Nm);
        rc = write_text(ctx, dir, name, "_engine.cfg", &t);
    }
    free(t.s);
    return rc;
}

/* "MIN,MAX,N": three numbers separated by commas; 0, or -1 when it is not that. */
static int parse_speeds(const char *s, double *lo, double *hi, double *n)
{
    double *out[3] = {lo, hi, n};
    for (int k = 0; k < 3; k++) {
        char *end = NULL;
        *out[k] = strtod(s, &end);
        if (end == s || !isfinite(*out[k]) || *end != (k < 2 ? ',' : '\0')) {
            return -1;
        }
        s = end + 1;
    }
    return 0;
}

int atd_cmd_engine_map(int argc, char **argv)
{
    const char *scenario = NULL;
    const char *out = NULL;
    const char *params = NULL;
    double lo_rpm = 500.0;
    double hi_rpm = 6500.0;
    double n_speeds = 25.0;
    for (int i = 1; i < argc; i++) {
        const char *arg = argv[i];
        if (strcmp(arg, "--help") == 0 || strcmp(arg, "-h") == 0) {
            em_usage(stdout);
            return ATD_EXIT_OK;
        }
        if (strcmp(arg, "--out") == 0 && i + 1 < argc) {
            out = argv[++i];
        } else if (strcmp(arg, "--params") == 0 && i + 1 < argc) {
            params = argv[++i];
        } else if (strcmp(arg, "--speeds-rpm") == 0 && i + 1 < argc) {
            if (parse_speeds(argv[++i], &lo_rpm, &hi_rpm, &n_speeds) != 0 ||
                !(lo_rpm > 0.0 && hi_rpm > lo_rpm && hi_rpm <= 20000.0) ||
                !(n_speeds >= 2.0 && n_speeds <= ATD_EMAP_SPEEDS_MAX) ||
                n_speeds != floor(n_speeds)) {
                atd_cli_line(stderr,
                             "atdrive engine-map: --speeds-rpm MIN,MAX,N: 0 < MIN < MAX <= "
                             "20000 rpm and N an integer from 2 to %d",
                             ATD_EMAP_SPEEDS_MAX);
                return ATD_EXIT_USAGE;
            }
        } else if (arg[0] != '-' && scenario == NULL) {
            scenario = arg;
        } else {
            em_usage(stderr);
            return ATD_EXIT_USAGE;
        }
    }
    if (params != NULL && scenario != NULL) {
        atd_cli_line(stderr, "atdrive engine-map: give a SCENARIO or --params FILE, not both");
        return ATD_EXIT_USAGE;
    }
    if (out == NULL) {
        atd_cli_line(stderr, "atdrive engine-map: --out DIR is required");
        em_usage(stderr);
        return ATD_EXIT_USAGE;
    }
    atd_ctx *ctx = atd_ctx_create();
    if (ctx == NULL) {
        atd_cli_line(stderr, "atdrive: out of memory");
        return ATD_EXIT_FAIL;
    }
    atd_scenario *s = scenario != NULL ? atd_scenario_load(ctx, scenario)
                                       : atd_scenario_create(ctx, ATD_SCENARIO_DRIVELINE);
    atd_engine_map *m = calloc(1, sizeof *m);
    int rc = s == NULL ? ATD_ERR_INVALID : m == NULL ? ATD_ERR_NOMEM : ATD_OK;
    if (rc == ATD_ERR_NOMEM) {
        rc = atd_ctx_error(ctx, ATD_ERR_NOMEM, "engine-map: out of memory");
    }
    if (rc == ATD_OK && params != NULL) {
        rc = atd_params_load_all(ctx, params, s);
        scenario = params;
    }
    if (rc == ATD_OK && s->kind != ATD_SCENARIO_DRIVELINE) {
        rc = atd_ctx_error(ctx, ATD_ERR_INVALID,
                           "%s: a rig scenario has no engine; give a driveline scenario",
                           scenario);
    }
    if (rc == ATD_OK && s->engine_map.model != ATD_ENGINE_MEAN_VALUE) {
        rc = atd_ctx_error(ctx, ATD_ERR_INVALID,
                           "%s: engine.model = \"map\": engine-map writes the maps of the "
                           "mean-value engine",
                           scenario);
    }
    atd_engine eng;
    if (rc == ATD_OK) {
        rc = atd_engine_init(ctx, &eng, &s->engine);
    }
    if (rc == ATD_OK) {
        rc = atd_engine_map_from_engine(ctx, &eng, lo_rpm, hi_rpm,
                                        (size_t)n_speeds, m);
    }
    int said = 0; /* atd_cli_mkdirs has printed its message */
    if (rc == ATD_OK && atd_cli_mkdirs(out) != 0) {
        rc = ATD_ERR_IO;
        said = 1;
    } else if (rc == ATD_OK) {
        const char *name = scenario != NULL && params == NULL ? s->name : "engine";
        rc = write_maps(ctx, m, out, name, scenario != NULL ? scenario : "the paper's car");
    }
    if (rc == ATD_OK && fflush(stdout) != 0) {
        rc = atd_ctx_error(ctx, ATD_ERR_IO, "engine-map: cannot write to standard output");
    }
    if (rc != ATD_OK && !said) {
        atd_cli_report(ctx);
    }
    free(m);
    atd_scenario_destroy(s);
    atd_ctx_destroy(ctx);
    return rc == ATD_OK ? ATD_EXIT_OK : ATD_EXIT_FAIL;
}
