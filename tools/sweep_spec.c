/* The sweep file (docs/file-formats.md section 11): libconfig on the strict reader of the
 * scenario files (src/io/config.c: file checks, unknown keys with "did you mean", types and
 * ranges, each message with the file, line, key path, value and what is allowed). The keys
 * the factors set and the columns the metrics read are checked against the base scenario when
 * the sweep starts (cmd_sweep.c), with the same lines. */
#define _POSIX_C_SOURCE 200809L
#include <libconfig.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "atdrive/scenario.h"
#include "atdrive/status.h"
#include "io/config.h"
#include "sweep.h"
#include "writers/fmtdouble.h"

static atd_param_desc int_desc(const char *key, double lo, double hi)
{
    atd_param_desc d;
    memset(&d, 0, sizeof d);
    d.key = key;
    d.kind = ATD_PARAM_INT;
    d.scale = 1.0;
    d.min = lo;
    d.max = hi;
    d.unit = "-";
    d.description = key;
    return d;
}

/* An integer setting in [lo, hi] (the reader's integer rules: no real, no overflow). */
static int read_int(const atd_cfg *l, const config_setting_t *s, double lo, double hi, int *out)
{
    atd_param_desc d = int_desc("value", lo, hi);
    atd_param_table t = {"", &d, 1};
    d.offset = 0;
    return atd_cfg_read_param(l, s, &t, &d, out);
}

static int read_real_any(const atd_cfg *l, const config_setting_t *s, double *out)
{
    atd_param_desc d;
    memset(&d, 0, sizeof d);
    d.key = "value";
    d.kind = ATD_PARAM_REAL;
    d.scale = 1.0;
    d.min = -1e300;
    d.max = 1e300;
    d.unit = "";
    return atd_cfg_read_real(l, s, &d, out);
}

/* A name of the table: 1 to 63 characters of A-Z a-z 0-9 _ . - (a CSV header cell, a MAT
 * field once made an identifier). */
static int name_ok(const char *n)
{
    size_t len = strlen(n);
    if (len == 0 || len >= 64) {
        return 0;
    }
    for (const char *c = n; *c != '\0'; c++) {
        int ok = (*c >= 'A' && *c <= 'Z') || (*c >= 'a' && *c <= 'z') || (*c >= '0' && *c <= '9') ||
                 *c == '_' || *c == '.' || *c == '-' || *c == '[' || *c == ']';
        if (!ok) {
            return 0;
        }
    }
    return 1;
}

static int read_name(const atd_cfg *l, const config_setting_t *s, const char *what, char *out,
                     size_t len)
{
    const char *v = NULL;
    int rc = atd_cfg_read_string(l, s, what, &v);
    if (rc != ATD_OK) {
        return rc;
    }
    if (!name_ok(v) || strlen(v) >= len) {
        return atd_cfg_fail(l, s, ATD_ERR_RANGE, "%s = \"%s\": not a valid %s; allowed 1 to 63 "
                            "characters of A-Z a-z 0-9 _ . - [ ]", atd_cfg_key_path(s).s,
                            atd_cfg_value_text(s).s, what);
    }
    snprintf(out, len, "%s", v);
    return ATD_OK;
}

/* One value of a factor's list: a number (its shortest text), a boolean, a name. */
static int read_value(const atd_cfg *l, const config_setting_t *e, char out[SWEEP_VALUE_LEN])
{
    int type = config_setting_type(e);
    if (type == CONFIG_TYPE_BOOL) {
        snprintf(out, SWEEP_VALUE_LEN, "%s", config_setting_get_bool(e) ? "true" : "false");
        return ATD_OK;
    }
    if (type == CONFIG_TYPE_STRING) {
        const char *v = config_setting_get_string(e);
        if (!name_ok(v)) {
            return atd_cfg_fail(l, e, ATD_ERR_RANGE, "%s = \"%s\": not a valid value; allowed a "
                                "number, true, false or a name of 1 to 63 characters of A-Z a-z "
                                "0-9 _ . -", atd_cfg_key_path(e).s, atd_cfg_value_text(e).s);
        }
        snprintf(out, SWEEP_VALUE_LEN, "%s", v);
        return ATD_OK;
    }
    double v = 0.0;
    int rc = read_real_any(l, e, &v);
    if (rc == ATD_OK) {
        atd_fmt_double(v, out);
    }
    return rc;
}

static int read_factor(const atd_cfg *l, const config_setting_t *g, sweep_design design,
                       sweep_factor *f)
{
    static const char *const keys[] = {"key", "values", "range", "steps"};
    int rc = atd_cfg_open_group(l, g, "{ key = \"group.key\"; values = [ ... ]; } or { key = "
                                "...; range = [lo, hi]; steps = n; }", keys, 4);
    if (rc != ATD_OK) {
        return rc;
    }
    f->line = atd_cfg_line(g);
    const config_setting_t *key = atd_cfg_member(g, "key");
    const config_setting_t *values = atd_cfg_member(g, "values");
    const config_setting_t *range = atd_cfg_member(g, "range");
    const config_setting_t *steps = atd_cfg_member(g, "steps");
    if (key == NULL) {
        return atd_cfg_missing(l, g, "key", "the parameter the factor sets, as in --set");
    }
    if ((rc = read_name(l, key, "parameter name", f->key, sizeof f->key)) != ATD_OK) {
        return rc;
    }
    if ((values == NULL) == (range == NULL)) {
        return values == NULL
                   ? atd_cfg_missing(l, g, "values", "a factor has values = [ ... ] or range = "
                                     "[lo, hi]")
                   : atd_cfg_not_here(l, range, "a factor has values or a range, not both");
    }
    if (values != NULL) {
        if (steps != NULL) {
            return atd_cfg_not_here(l, steps, "only used with range");
        }
        if ((rc = atd_cfg_expect_array(l, values, "values")) != ATD_OK) {
            return rc;
        }
        int n = config_setting_length(values);
        if (n < 1 || n > SWEEP_MAX_VALUES) {
            return atd_cfg_fail(l, values, ATD_ERR_RANGE, "%s has %d values; allowed 1 to %d",
                                atd_cfg_key_path(values).s, n, SWEEP_MAX_VALUES);
        }
        f->values = calloc((size_t)n, sizeof *f->values);
        if (f->values == NULL) {
            return atd_ctx_error(l->ctx, ATD_ERR_NOMEM, "out of memory");
        }
        f->n_values = (size_t)n;
        for (int i = 0; i < n && rc == ATD_OK; i++) {
            rc = read_value(l, config_setting_get_elem(values, (unsigned)i), f->values[i]);
        }
        return rc;
    }
    if ((rc = atd_cfg_expect_array(l, range, "two numbers [lo, hi]")) != ATD_OK) {
        return rc;
    }
    if (config_setting_length(range) != 2) {
        return atd_cfg_fail(l, range, ATD_ERR_RANGE, "%s has %d elements; allowed 2 ([lo, hi])",
                            atd_cfg_key_path(range).s, config_setting_length(range));
    }
    f->is_range = 1;
    rc = read_real_any(l, config_setting_get_elem(range, 0), &f->lo);
    if (rc == ATD_OK) {
        rc = read_real_any(l, config_setting_get_elem(range, 1), &f->hi);
    }
    if (rc == ATD_OK && !(f->lo < f->hi)) {
        return atd_cfg_fail(l, range, ATD_ERR_RANGE, "%s = [%g, %g]: lo must be below hi",
                            atd_cfg_key_path(range).s, f->lo, f->hi);
    }
    if (rc != ATD_OK) {
        return rc;
    }
    if (design == SWEEP_GRID) {
        if (steps == NULL) {
            return atd_cfg_missing(l, g, "steps", "a range in a grid needs its number of values, "
                                   "allowed [2, 1000]");
        }
        int n = 0;
        rc = read_int(l, steps, 2, SWEEP_MAX_VALUES, &n);
        f->steps = (size_t)n;
        return rc;
    }
    if (steps != NULL) {
        return atd_cfg_not_here(l, steps, "only used in a grid (a sampled design draws the "
                                "range uniformly)");
    }
    return ATD_OK;
}

static int read_metric(const atd_cfg *l, const config_setting_t *g, sweep_metric *m)
{
    static const char *const keys[] = {"name", "final", "max", "min", "mean",
                                       "time_to", "value", "falling", "l_per_100km"};
    static const metric_kind kinds[] = {METRIC_FINAL, METRIC_MAX, METRIC_MIN, METRIC_MEAN,
                                        METRIC_TIME_TO};
    int rc = atd_cfg_open_group(l, g, "{ name = \"...\"; final | max | min | mean | time_to = "
                                "\"column\"; ... } or { name = ...; l_per_100km = true; }",
                                keys, sizeof keys / sizeof keys[0]);
    if (rc != ATD_OK) {
        return rc;
    }
    m->line = atd_cfg_line(g);
    const config_setting_t *name = atd_cfg_member(g, "name");
    if (name == NULL) {
        return atd_cfg_missing(l, g, "name", "the metric's column in the table");
    }
    if ((rc = read_name(l, name, "metric name", m->name, sizeof m->name)) != ATD_OK) {
        return rc;
    }
    int found = 0;
    const config_setting_t *which = NULL;
    for (size_t i = 0; i < 5; i++) {
        const config_setting_t *c = atd_cfg_member(g, keys[1 + i]);
        if (c != NULL) {
            found++;
            which = c;
            m->kind = kinds[i];
        }
    }
    const config_setting_t *econ = atd_cfg_member(g, "l_per_100km");
    if (econ != NULL) {
        found++;
        int on = 0;
        if ((rc = atd_cfg_read_bool(l, econ, &on)) != ATD_OK) {
            return rc;
        }
        if (!on) {
            return atd_cfg_not_here(l, econ, "write l_per_100km = true, or leave it out");
        }
        m->kind = METRIC_L_100KM;
        snprintf(m->column, sizeof m->column, "fuel_used_kg");
    }
    if (found != 1) {
        return atd_cfg_fail(l, g, ATD_ERR_INVALID, "%s: a metric has exactly one of final, max, "
                            "min, mean, time_to (= \"column\") or l_per_100km = true; it has %d",
                            atd_cfg_key_path(g).s, found);
    }
    if (which != NULL &&
        (rc = read_name(l, which, "column name", m->column, sizeof m->column)) != ATD_OK) {
        return rc;
    }
    const config_setting_t *value = atd_cfg_member(g, "value");
    const config_setting_t *falling = atd_cfg_member(g, "falling");
    if (m->kind == METRIC_TIME_TO) {
        if (value == NULL) {
            return atd_cfg_missing(l, g, "value", "the value time_to waits for");
        }
        if ((rc = read_real_any(l, value, &m->value)) != ATD_OK) {
            return rc;
        }
        if (falling != NULL && (rc = atd_cfg_read_bool(l, falling, &m->falling)) != ATD_OK) {
            return rc;
        }
    } else if (value != NULL || falling != NULL) {
        return atd_cfg_not_here(l, value != NULL ? value : falling, "only used with time_to");
    }
    return ATD_OK;
}

/* "DIR/" of the sweep file (with its slash), "" for a bare name. */
static void dir_of(const char *path, char *out, size_t len)
{
    const char *slash = strrchr(path, '/');
    size_t n = slash != NULL ? (size_t)(slash - path) + 1 : 0;
    snprintf(out, len, "%.*s", (int)n, path);
}

static int read_top(const atd_cfg *l, const config_setting_t *root, sweep_spec *spec)
{
    static const char *const keys[] = {"name", "description", "scenario", "model", "design",
                                       "samples", "seed", "sensitivity", "set", "factors",
                                       "metrics", "series"};
    atd_keyset ks = atd_cfg_names(keys, sizeof keys / sizeof keys[0]);
    int rc = atd_cfg_check_keys(l, root, &ks);
    const config_setting_t *m;
    if (rc == ATD_OK && (m = atd_cfg_member(root, "description")) != NULL) {
        const char *d = NULL;
        rc = atd_cfg_read_string(l, m, "free text", &d);
    }
    if (rc == ATD_OK && (m = atd_cfg_member(root, "name")) != NULL) {
        const char *n = NULL;
        rc = atd_cfg_read_string(l, m, "the output file stem", &n);
        if (rc == ATD_OK && (!name_ok(n) || strchr(n, '[') != NULL || strchr(n, ']') != NULL ||
                             strcmp(n, ".") == 0 || strcmp(n, "..") == 0)) {
            rc = atd_cfg_fail(l, m, ATD_ERR_RANGE, "name = \"%s\": not a valid name; allowed 1 "
                              "to 63 characters of A-Z a-z 0-9 _ . -", atd_cfg_value_text(m).s);
        }
        if (rc == ATD_OK) {
            snprintf(spec->name, sizeof spec->name, "%s", n);
        }
    }
    if (rc == ATD_OK && (m = atd_cfg_member(root, "model")) != NULL) {
        static const char *const models[] = {"simulation", "ishigami"};
        size_t k = 0;
        rc = atd_cfg_read_choice(l, m, models, 2, &k);
        spec->model = k == 0 ? SWEEP_SIMULATION : SWEEP_ISHIGAMI;
    }
    m = atd_cfg_member(root, "scenario");
    if (rc == ATD_OK && m == NULL && spec->model == SWEEP_SIMULATION) {
        rc = atd_cfg_missing(l, root, "scenario", "the base scenario file, relative to the "
                             "sweep file's folder");
    }
    if (rc == ATD_OK && m != NULL) {
        const char *p = NULL;
        rc = atd_cfg_read_string(l, m, "a scenario file", &p);
        if (rc == ATD_OK) {
            char dir[SWEEP_PATH_LEN];
            dir_of(spec->path, dir, sizeof dir);
            int w = p[0] == '/' ? snprintf(spec->scenario, sizeof spec->scenario, "%s", p)
                                : snprintf(spec->scenario, sizeof spec->scenario, "%s%s", dir, p);
            if (w < 0 || (size_t)w >= sizeof spec->scenario) {
                rc = atd_cfg_fail(l, m, ATD_ERR_RANGE, "scenario: path too long");
            }
        }
    }
    if (rc == ATD_OK && (m = atd_cfg_member(root, "design")) != NULL) {
        static const char *const designs[] = {"grid", "lhs", "sobol"};
        size_t k = 0;
        rc = atd_cfg_read_choice(l, m, designs, 3, &k);
        spec->design = (sweep_design)k;
    }
    m = atd_cfg_member(root, "samples");
    if (rc == ATD_OK && spec->design != SWEEP_GRID) {
        int n = 0;
        rc = m == NULL ? atd_cfg_missing(l, root, "samples", "the number of points of the "
                                         "design, allowed [1, 1000000]")
                       : read_int(l, m, 1, 1e6, &n);
        spec->samples = (size_t)n;
    } else if (rc == ATD_OK && m != NULL) {
        rc = atd_cfg_not_here(l, m, "only used with design = \"lhs\" or \"sobol\"");
    }
    if (rc == ATD_OK && (m = atd_cfg_member(root, "seed")) != NULL) {
        int v = 0;
        rc = spec->design == SWEEP_GRID
                 ? atd_cfg_not_here(l, m, "only used with design = \"lhs\" or \"sobol\"")
                 : read_int(l, m, 0, (double)INT_MAX, &v);
        spec->seed = (unsigned long)v;
    }
    if (rc == ATD_OK && (m = atd_cfg_member(root, "sensitivity")) != NULL) {
        rc = atd_cfg_read_bool(l, m, &spec->sensitivity);
        if (rc == ATD_OK && spec->sensitivity && spec->design != SWEEP_SOBOL) {
            rc = atd_cfg_not_here(l, m, "Sobol indices need design = \"sobol\"");
        }
    }
    if (rc == ATD_OK && (m = atd_cfg_member(root, "set")) != NULL) {
        rc = atd_cfg_expect_array(l, m, "\"KEY=VALUE\" strings");
        int n = rc == ATD_OK ? config_setting_length(m) : 0;
        if (rc == ATD_OK && n > SWEEP_MAX_SETS) {
            rc = atd_cfg_fail(l, m, ATD_ERR_RANGE, "set has %d values; allowed at most %d", n,
                              SWEEP_MAX_SETS);
        }
        for (int i = 0; i < n && rc == ATD_OK; i++) {
            const config_setting_t *e = config_setting_get_elem(m, (unsigned)i);
            const char *v = NULL;
            rc = atd_cfg_read_string(l, e, "KEY=VALUE", &v);
            if (rc == ATD_OK && (strchr(v, '=') == NULL || v[0] == '=' ||
                                 strlen(v) >= sizeof spec->sets[0])) {
                rc = atd_cfg_fail(l, e, ATD_ERR_RANGE, "%s = \"%s\": expected \"KEY=VALUE\" "
                                  "(\"vehicle.mass_kg=1600\")", atd_cfg_key_path(e).s,
                                  atd_cfg_value_text(e).s);
            }
            if (rc == ATD_OK) {
                snprintf(spec->sets[spec->n_sets++], sizeof spec->sets[0], "%s", v);
            }
        }
    }
    return rc;
}

static int read_lists(const atd_cfg *l, const config_setting_t *root, sweep_spec *spec)
{
    const config_setting_t *fs = atd_cfg_member(root, "factors");
    if (fs == NULL) {
        return atd_cfg_missing(l, root, "factors", "a list ( { key = ...; values = ...; }, ... )");
    }
    int rc = atd_cfg_expect_array(l, fs, "factor groups");
    int n = rc == ATD_OK ? config_setting_length(fs) : 0;
    if (rc == ATD_OK && (n < 1 || n > SWEEP_MAX_FACTORS)) {
        rc = atd_cfg_fail(l, fs, ATD_ERR_RANGE, "factors has %d factors; allowed 1 to %d", n,
                          SWEEP_MAX_FACTORS);
    }
    for (int i = 0; i < n && rc == ATD_OK; i++) {
        rc = read_factor(l, config_setting_get_elem(fs, (unsigned)i), spec->design,
                         &spec->factors[i]);
        spec->n_factors = (size_t)i + 1;
        for (int j = 0; j < i && rc == ATD_OK; j++) {
            if (strcmp(spec->factors[j].key, spec->factors[i].key) == 0) {
                rc = atd_cfg_fail(l, config_setting_get_elem(fs, (unsigned)i), ATD_ERR_INVALID,
                                  "factors: '%s' is a factor twice", spec->factors[i].key);
            }
        }
    }
    const config_setting_t *ms = rc == ATD_OK ? atd_cfg_member(root, "metrics") : NULL;
    if (rc == ATD_OK && ms == NULL) {
        rc = atd_cfg_missing(l, root, "metrics", "a list ( { name = ...; final = \"column\"; }, "
                             "... )");
    }
    if (rc == ATD_OK) {
        rc = atd_cfg_expect_array(l, ms, "metric groups");
    }
    n = rc == ATD_OK ? config_setting_length(ms) : 0;
    if (rc == ATD_OK && (n < 1 || n > SWEEP_MAX_METRICS)) {
        rc = atd_cfg_fail(l, ms, ATD_ERR_RANGE, "metrics has %d metrics; allowed 1 to %d", n,
                          SWEEP_MAX_METRICS);
    }
    for (int i = 0; i < n && rc == ATD_OK; i++) {
        rc = read_metric(l, config_setting_get_elem(ms, (unsigned)i), &spec->metrics[i]);
        spec->n_metrics = (size_t)i + 1;
        for (int j = 0; j < i && rc == ATD_OK; j++) {
            if (strcmp(spec->metrics[j].name, spec->metrics[i].name) == 0) {
                rc = atd_cfg_fail(l, config_setting_get_elem(ms, (unsigned)i), ATD_ERR_INVALID,
                                  "metrics: two metrics are named '%s'", spec->metrics[i].name);
            }
        }
    }
    const config_setting_t *ss = rc == ATD_OK ? atd_cfg_member(root, "series") : NULL;
    if (ss != NULL) {
        rc = atd_cfg_expect_array(l, ss, "run indices");
        n = rc == ATD_OK ? config_setting_length(ss) : 0;
        if (rc == ATD_OK && n > SWEEP_MAX_SERIES) {
            rc = atd_cfg_fail(l, ss, ATD_ERR_RANGE, "series has %d runs; allowed at most %d", n,
                              SWEEP_MAX_SERIES);
        }
        for (int i = 0; i < n && rc == ATD_OK; i++) {
            int k = 0;
            rc = read_int(l, config_setting_get_elem(ss, (unsigned)i), 0, SWEEP_MAX_RUNS - 1, &k);
            spec->series[spec->n_series++] = (size_t)k;
        }
    }
    return rc;
}

int sweep_spec_load(atd_ctx *ctx, const char *path, sweep_spec *spec)
{
    memset(spec, 0, sizeof *spec);
    if (strlen(path) >= sizeof spec->path) {
        return atd_ctx_error(ctx, ATD_ERR_INVALID, "sweep file path too long");
    }
    snprintf(spec->path, sizeof spec->path, "%s", path);
    /* The default name: the file's without folder and extension. */
    const char *base = strrchr(path, '/');
    base = base != NULL ? base + 1 : path;
    const char *dot = strrchr(base, '.');
    size_t n = dot != NULL && dot != base ? (size_t)(dot - base) : strlen(base);
    snprintf(spec->name, sizeof spec->name, "%.*s", (int)(n < 63 ? n : 63), base);
    config_t cfg;
    int rc = atd_cfg_read(ctx, path, &cfg);
    if (rc != ATD_OK) {
        return rc;
    }
    atd_cfg l = {ctx, path, NULL, NULL};
    const config_setting_t *root = config_root_setting(&cfg);
    rc = read_top(&l, root, spec);
    if (rc == ATD_OK) {
        rc = read_lists(&l, root, spec);
    }
    if (rc == ATD_OK && spec->model == SWEEP_ISHIGAMI) {
        /* The analytic check: x1, x2, x3 on [-pi, pi] and the metric f. */
        static const char *const xs[] = {"x1", "x2", "x3"};
        int ok = spec->n_factors == 3 && spec->n_metrics >= 1;
        for (size_t i = 0; ok && i < 3; i++) {
            ok = strcmp(spec->factors[i].key, xs[i]) == 0 && spec->factors[i].is_range;
        }
        if (!ok) {
            rc = atd_cfg_fail(&l, NULL, ATD_ERR_INVALID, "model = \"ishigami\" takes the range "
                              "factors x1, x2, x3 in this order and evaluates each metric as "
                              "f(x1, x2, x3)");
        }
    }
    config_destroy(&cfg);
    if (rc != ATD_OK) {
        sweep_spec_free(spec);
    }
    return rc;
}

void sweep_spec_free(sweep_spec *spec)
{
    for (size_t i = 0; i < SWEEP_MAX_FACTORS; i++) {
        free(spec->factors[i].values);
        spec->factors[i].values = NULL;
    }
}
