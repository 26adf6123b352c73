/* Scenario files: the grammar of a scenario (format in docs/file-formats.md) on the strict
 * reader of config.c.
 *
 * The reader knows what may stand where (keys, types, which keys go with which choice, a
 * profile or its constant) and checks each value against its descriptor as it reads it, so
 * that the message has the value's line. The scenario's rules themselves are
 * atd_scenario_validate's (src/model/scenario.c), applied to what was read with a locator
 * that turns the key paths of its messages into the file and line that set them: a scenario
 * file is refused by the same rules as a scenario built in code.
 *
 * Component parameters are applied in the order: compiled-in defaults, the group of the file
 * named in `parameters`, the scenario's own group of the same name. Last, a scenario's start
 * is tried as a run would try it (section "The start of a run"), so that `check` refuses what
 * `run` would. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "atdrive/assembly.h"
#include "atdrive/cycle.h"
#include "atdrive/io.h"
#include "atdrive/status.h"
#include "core/params_internal.h"
#include "io/config.h"
#include "io/engine_map_file.h"
#include "io/output.h"
#include "io/params_file.h"
#include "io/scenario_read.h"
#include "model/assembly_internal.h"
#include "model/scenario_internal.h"

#define MAX_COMPONENTS 8
#define RANGE_LEN 128

/* ------------------------------------------------------------------------------------------
 * Where values come from */

/* Where each component parameter of a scenario got its value: the file (0 the scenario,
 * 1 + i the parameter file of component i) and the line, 0 while it holds its default. */
typedef struct origin {
    unsigned char file;
    unsigned line;
} origin;

typedef struct reader {
    atd_cfg cfg;                     /* the scenario file; cfg.user is this reader */
    const config_setting_t *root;
    size_t n_comp;
    char files[MAX_COMPONENTS + 1][ATD_CFG_PATH_LEN];
    origin *at[MAX_COMPONENTS];      /* per component, one entry per descriptor of its table */
    /* The component whose values are being read (-1: none) and the file they come from. */
    int comp;
    unsigned char file;
    /* Where each component's parameters were set last (file index, line; 0: defaults). */
    unsigned char comp_file[MAX_COMPONENTS];
    unsigned comp_line[MAX_COMPONENTS];
    char spelled[ATD_CFG_KEY_LEN];   /* the locator's answer */
} reader;

static void on_value(void *user, const atd_param_table *t, const atd_param_desc *d,
                     unsigned line)
{
    reader *r = user;
    if (r->comp >= 0) {
        r->at[r->comp][d - t->entries] = (origin){r->file, line};
    }
}

/* The place that set a key path of the scenario (atd_scenario_locator): a component group
 * is placed where its parameters were set last; another key is looked up in the file
 * ("rig.pump_torque.time_s[2]"), and when the file does not hold it, its nearest enclosing
 * group is named. */
static const char *locate(void *user, const char *key, char *where, size_t len)
{
    reader *r = user;
    const atd_component *c = atd_component_find(key);
    if (c != NULL) {
        size_t k = 0;
        const atd_component *all = atd_components(&k);
        k = (size_t)(c - all);
        if (r->comp_line[k] > 0) {
            snprintf(where, len, "%s:%u: ", r->files[r->comp_file[k]], r->comp_line[k]);
        } else {
            snprintf(where, len, "%s: ", r->cfg.path);
        }
        return key;
    }
    const config_setting_t *s = r->root, *deepest = NULL;
    char token[ATD_CFG_KEY_LEN];
    const char *p = key;
    int whole = 1;
    while (*p != '\0' && whole) {
        size_t n = strcspn(p, ".[");
        snprintf(token, sizeof token, "%.*s", (int)n, p);
        p += n;
        s = atd_cfg_member(s, token);
        while (s != NULL && *p == '[') {
            unsigned idx = (unsigned)strtoul(p + 1, NULL, 10);
            int type = config_setting_type(s);
            deepest = s;
            s = type == CONFIG_TYPE_ARRAY || type == CONFIG_TYPE_LIST
                    ? config_setting_get_elem(s, idx) : NULL;
            const char *close = strchr(p, ']');
            p = close != NULL ? close + 1 : p + strlen(p);
        }
        if (s == NULL) {
            whole = 0;
            break;
        }
        deepest = s;
        if (*p == '.') {
            p++;
        }
    }
    const config_setting_t *at = whole ? s : deepest;
    unsigned line = atd_cfg_line(at);
    if (line > 0) {
        snprintf(where, len, "%s:%u: ", r->cfg.path, line);
    } else {
        snprintf(where, len, "%s: ", r->cfg.path);
    }
    if (!whole) {
        return NULL;
    }
    snprintf(r->spelled, sizeof r->spelled, "%s", atd_cfg_key_path(s).s);
    return r->spelled;
}

/* ------------------------------------------------------------------------------------------
 * Keys of a section: its descriptor table's and the grammar's own */

#define MAX_SECTION_KEYS 32

/* Every member of g must be a key of t or one of extra[n_extra]. */
int atd_sf_check_section_keys(const atd_cfg *l, const config_setting_t *g,
                              const atd_param_table *t, const char *const *extra, size_t n_extra)
{
    const char *names[MAX_SECTION_KEYS];
    size_t n = 0;
    for (size_t i = 0; i < n_extra && n < MAX_SECTION_KEYS; i++) {
        names[n++] = extra[i];
    }
    for (size_t i = 0; t != NULL && i < t->count && n < MAX_SECTION_KEYS; i++) {
        names[n++] = t->entries[i].key;
    }
    atd_keyset ks = atd_cfg_names(names, n);
    return atd_cfg_check_keys(l, g, &ks);
}

const char *atd_sf_range_of(const atd_param_table *t, const char *key, char *buf, size_t len)
{
    const atd_param_desc *d = atd_param_find(t, key);
    return d != NULL ? atd_param_range_text(d, buf, len) : "";
}

/* ------------------------------------------------------------------------------------------
 * Profiles */

static int profile_value(const atd_cfg *l, const config_setting_t *e, const atd_profile_spec *ps,
                         double *v)
{
    if (ps->choices != NULL) {
        size_t k = 0;
        int rc = atd_cfg_read_choice(l, e, ps->choices, ps->n_choices, &k);
        if (rc == ATD_OK) {
            *v = ps->choice_values[k];
        }
        return rc;
    }
    int rc = atd_cfg_read_real(l, e, &ps->value, v);
    if (rc == ATD_OK) {
        *v *= ps->value.scale;
    }
    return rc;
}

/* The one key of g among keys[0..n-1]: its index in *which and the setting; none or two of
 * them: the message (what: "breakpoint times [s]"). */
static const config_setting_t *one_of(const atd_cfg *l, const config_setting_t *g,
                                      const atd_param_desc *keys, size_t n, const char *what,
                                      size_t *which, int *rc)
{
    const config_setting_t *found = NULL;
    for (size_t k = 0; k < n; k++) {
        const config_setting_t *m = atd_cfg_member(g, keys[k].key);
        if (m != NULL && found != NULL) {
            *rc = atd_cfg_fail(l, m, ATD_ERR_INVALID, "%s: give one of %s and %s, not both",
                               atd_cfg_key_path(m).s, keys[*which].key, keys[k].key);
            return NULL;
        }
        if (m != NULL) {
            found = m;
            *which = k;
        }
    }
    if (found == NULL) {
        char list[160] = "";
        for (size_t k = 0; k < n; k++) {
            size_t used = strlen(list);
            snprintf(list + used, sizeof list - used, "%s%s", k ? " or " : "", keys[k].key);
        }
        *rc = atd_cfg_missing(l, g, list, what);
    }
    return found;
}

int atd_sf_read_profile_of(const atd_cfg *l, const config_setting_t *g,
                           const atd_profile_spec *ps, const atd_sf_profile_keys *keys,
                           atd_profile *out, size_t *which_x, size_t *which_y)
{
    const atd_param_desc *xs = keys != NULL ? keys->x : atd_profile_time_desc();
    size_t nx = keys != NULL ? keys->n_x : 1;
    const atd_param_desc *ys = keys != NULL ? keys->y : &ps->value;
    size_t ny = keys != NULL ? keys->n_y : 1;
    char shape[128];
    snprintf(shape, sizeof shape, "{ %s = [ ... ]; %s = [ ... ]; }", xs[0].key, ys[0].key);
    const char *names[2 * ATD_SF_PROFILE_KEYS_MAX];
    size_t n = 0;
    for (size_t k = 0; k < nx && n < 2 * ATD_SF_PROFILE_KEYS_MAX; k++) {
        names[n++] = xs[k].key;
    }
    for (size_t k = 0; k < ny && n < 2 * ATD_SF_PROFILE_KEYS_MAX; k++) {
        names[n++] = ys[k].key;
    }
    int rc = atd_cfg_open_group(l, g, shape, names, n);
    if (rc != ATD_OK) {
        return rc;
    }
    size_t ix = 0, iy = 0;
    const char *x_what = keys != NULL ? "breakpoints, an array" : "breakpoint times [s], an array";
    const char *y_what = keys != NULL ? "values at the breakpoints, an array"
                                      : "values at the breakpoint times, an array";
    const config_setting_t *ts = one_of(l, g, xs, nx, x_what, &ix, &rc);
    const config_setting_t *vs = ts != NULL ? one_of(l, g, ys, ny, y_what, &iy, &rc) : NULL;
    if (ts == NULL || vs == NULL) {
        return rc;
    }
    char xwhat[64];
    snprintf(xwhat, sizeof xwhat, keys != NULL ? "numbers in %s" : "times in %s", xs[ix].unit);
    int choices = keys == NULL && ps->choices != NULL;
    if ((rc = atd_cfg_expect_array(l, ts, xwhat)) != ATD_OK ||
        (rc = atd_cfg_expect_array(l, vs, choices ? ps->choice_text : "numbers")) != ATD_OK) {
        return rc;
    }
    int len = config_setting_length(ts);
    if (config_setting_length(vs) != len) {
        return atd_cfg_fail(l, vs, ATD_ERR_RANGE,
                            "%s has %d elements but %s has %d; they must have the same length",
                            atd_cfg_key_path(vs).s, config_setting_length(vs),
                            atd_cfg_key_path(ts).s, len);
    }
    size_t cap = len > 0 ? (size_t)len : 1u;
    atd_profile p = {(size_t)len, malloc(cap * sizeof(double)), malloc(cap * sizeof(double))};
    if (p.t_s == NULL || p.value == NULL) {
        atd_profile_free(&p);
        return atd_ctx_error(l->ctx, ATD_ERR_NOMEM, "out of memory reading %s",
                             atd_cfg_key_path(g).s);
    }
    for (int i = 0; i < len && rc == ATD_OK; i++) {
        rc = atd_cfg_read_real(l, config_setting_get_elem(ts, (unsigned)i), &xs[ix], &p.t_s[i]);
        p.t_s[i] *= xs[ix].scale;
    }
    for (int i = 0; i < len && rc == ATD_OK; i++) {
        const config_setting_t *e = config_setting_get_elem(vs, (unsigned)i);
        if (keys == NULL) {
            rc = profile_value(l, e, ps, &p.value[i]);
        } else if ((rc = atd_cfg_read_real(l, e, &ys[iy], &p.value[i])) == ATD_OK) {
            p.value[i] *= ys[iy].scale;
        }
    }
    if (rc != ATD_OK) {
        atd_profile_free(&p);
        return rc;
    }
    atd_profile_free(out);
    *out = p;
    if (which_x != NULL) {
        *which_x = ix;
    }
    if (which_y != NULL) {
        *which_y = iy;
    }
    return ATD_OK;
}

/* A group { time_s = [...]; <value key> = [...]; } into out (replaced on success only). The
 * number of points and the order of the times are rules of atd_scenario_validate. */
int atd_sf_read_profile(const atd_cfg *l, const config_setting_t *g, const atd_profile_spec *ps,
                        atd_profile *out)
{
    return atd_sf_read_profile_of(l, g, ps, NULL, out, NULL, NULL);
}

static int set_constant(const atd_cfg *l, atd_profile *out, double v)
{
    return atd_profile_set_constant(out, v) == ATD_OK
               ? ATD_OK
               : atd_ctx_error(l->ctx, ATD_ERR_NOMEM, "out of memory");
}

/* The profile group of ps in block, or its constant form (a number under the scalar key, or
 * a name under the profile's own key); neither: out unchanged. */
int atd_sf_read_input(const atd_cfg *l, const config_setting_t *block, const atd_profile_spec *ps,
                      atd_profile *out)
{
    const char *key = strrchr(ps->path, '.') + 1;
    const config_setting_t *g = atd_cfg_member(block, key);
    const config_setting_t *c =
        ps->scalar_path != NULL ? atd_cfg_member(block, strrchr(ps->scalar_path, '.') + 1) : NULL;
    if (g != NULL && c != NULL) {
        atd_cfg_key kg = atd_cfg_key_path(g);
        return atd_cfg_fail(l, c, ATD_ERR_INVALID,
                            "%s: give either %s (a profile) or %s (a constant), not both",
                            atd_cfg_key_path(c).s, kg.s, atd_cfg_key_path(c).s);
    }
    double v = 0.0;
    int rc = ATD_OK;
    if (g != NULL && ps->choices != NULL && config_setting_type(g) == CONFIG_TYPE_STRING) {
        if ((rc = profile_value(l, g, ps, &v)) == ATD_OK) {
            rc = set_constant(l, out, v);
        }
    } else if (g != NULL) {
        rc = atd_sf_read_profile(l, g, ps, out);
    } else if (c != NULL && (rc = profile_value(l, c, ps, &v)) == ATD_OK) {
        rc = set_constant(l, out, v);
    }
    return rc;
}

/* ------------------------------------------------------------------------------------------
 * Sections */

static int read_name(const atd_cfg *l, const config_setting_t *root, atd_scenario *s)
{
    const config_setting_t *n = atd_cfg_member(root, "name");
    if (n != NULL) {
        const char *name;
        int rc = atd_cfg_read_string(l, n, "the output file stem", &name);
        if (rc == ATD_OK && !atd_scenario_name_valid(name)) {
            rc = atd_cfg_fail(l, n, ATD_ERR_RANGE,
                              "name = %s: not a valid output file stem; allowed "
                              ATD_SCENARIO_NAME_RULE, atd_cfg_value_text(n).s);
        }
        if (rc == ATD_OK) {
            snprintf(s->name, sizeof s->name, "%s", name);
        }
        return rc;
    }
    /* Without a name the file's stem serves: scenarios/fig04_rig_lockup.cfg -> fig04_rig_lockup. */
    const char *base = strrchr(l->path, '/');
    base = base ? base + 1 : l->path;
    char stem[ATD_NAME_LEN];
    snprintf(stem, sizeof stem, "%s", base);
    char *dot = strrchr(stem, '.');
    if (dot != NULL && dot != stem) {
        *dot = '\0';
    }
    if (!atd_scenario_name_valid(stem) || strlen(base) >= ATD_NAME_LEN) {
        return atd_cfg_fail(l, NULL, ATD_ERR_MISSING,
                            "no 'name' given and the file name stem \"%s\" is not a valid name "
                            "(" ATD_SCENARIO_NAME_RULE "); add name = \"...\";", stem);
    }
    snprintf(s->name, sizeof s->name, "%s", stem);
    return ATD_OK;
}

/* Whether the scenario drives a cycle (driveline.cycle): then duration_s and t_start_s may
 * be left to the cycle. */
static int has_cycle(const config_setting_t *root)
{
    const config_setting_t *d = atd_cfg_member(root, "driveline");
    return d != NULL && config_setting_is_group(d) && atd_cfg_member(d, "cycle") != NULL;
}

/* Start, duration and output interval (their relations are atd_scenario_validate's). A
 * scenario that drives a cycle without duration_s gets its times from the cycle
 * (read_cycle), and its interval checked there. */
static int read_times(const atd_cfg *l, const config_setting_t *root, atd_scenario *s)
{
    const atd_param_table *top = atd_scenario_top_table();
    char range[RANGE_LEN], what[192];
    int rc = atd_cfg_read_key(l, root, top, "t_start_s", s);
    if (rc == ATD_OK && atd_cfg_member(root, "duration_s") == NULL && has_cycle(root)) {
        return atd_cfg_read_key(l, root, top, "output_interval_s", s);
    }
    if (rc == ATD_OK && atd_cfg_member(root, "duration_s") == NULL) {
        snprintf(what, sizeof what, "simulated time; allowed %s",
                 atd_sf_range_of(top, "duration_s", range, sizeof range));
        return atd_cfg_missing(l, root, "duration_s", what);
    }
    if (rc == ATD_OK) {
        rc = atd_cfg_read_key(l, root, top, "duration_s", s);
    }
    if (rc == ATD_OK) {
        rc = atd_cfg_read_key(l, root, top, "output_interval_s", s);
    }
    if (rc != ATD_OK || atd_cfg_member(root, "output_interval_s") != NULL) {
        return rc;
    }
    /* The default interval serves a short run as its duration; a long one must give its own
     * when the default would write too many rows. */
    if (s->output_interval_s > s->duration_s) {
        s->output_interval_s = s->duration_s;
    } else if (s->duration_s / s->output_interval_s > ATD_SCENARIO_OUTPUT_MAX_ROWS) {
        snprintf(what, sizeof what, "the default %g s gives more than %.0e rows over this "
                 "duration_s", s->output_interval_s, ATD_SCENARIO_OUTPUT_MAX_ROWS);
        rc = atd_cfg_missing(l, root, "output_interval_s", what);
    }
    return rc;
}

static int read_solver(const atd_cfg *l, const config_setting_t *g, atd_solver_opts *o)
{
    int rc = atd_cfg_expect_group(l, g, "{ rtol = ...; atol = ...; ... }");
    return rc == ATD_OK ? atd_cfg_read_group(l, g, atd_scenario_solver_table(), o) : rc;
}

/* Joins the scenario's directory and a referenced path (absolute paths stay as they are). */
int atd_sf_resolve_path(const atd_cfg *l, const config_setting_t *s, const char *ref, char *out,
                        size_t len)
{
    const char *slash = strrchr(l->path, '/');
    int w;
    if (ref[0] == '/' || slash == NULL) {
        w = snprintf(out, len, "%s", ref);
    } else {
        w = snprintf(out, len, "%.*s/%s", (int)(slash - l->path), l->path, ref);
    }
    if (w < 0 || (size_t)w >= len) {
        return atd_cfg_fail(l, s, ATD_ERR_INVALID,
                            "%s: the resolved path is longer than %zu characters",
                            atd_cfg_key_path(s).s, len - 1);
    }
    return ATD_OK;
}

/* Parameters of component k: the referenced file, then the scenario's own group. */
static int read_component(reader *r, const config_setting_t *refs, size_t k, atd_scenario *s)
{
    const atd_cfg *l = &r->cfg;
    size_t n = 0;
    const atd_component *c = &atd_components(&n)[k];
    const config_setting_t *ref = atd_cfg_member(refs, c->group);
    const config_setting_t *ovr = atd_cfg_member(r->root, c->group);
    void *params = atd_component_params(s, c);
    const atd_param_table *t = c->table();
    if (s->kind == ATD_SCENARIO_RIG && !c->in_rig) {
        if (ref != NULL || ovr != NULL) {
            return atd_cfg_fail(l, ref ? ref : ovr, ATD_ERR_INVALID,
                                "%s: a rig scenario has no %s (it uses only converter and "
                                "lockup parameters); remove it or set kind = \"driveline\"",
                                atd_cfg_key_path(ref ? ref : ovr).s, c->group);
        }
        return ATD_OK;
    }
    if (ref != NULL) {
        const char *rel;
        char resolved[ATD_CFG_PATH_LEN];
        int rc = atd_cfg_read_string(l, ref, "a parameter file path", &rel);
        if (rc == ATD_OK && rel[0] == '\0') {
            rc = atd_cfg_fail(l, ref, ATD_ERR_RANGE,
                              "%s = \"\": empty path; give a parameter file",
                              atd_cfg_key_path(ref).s);
        }
        if (rc == ATD_OK) {
            rc = atd_sf_resolve_path(l, ref, rel, resolved, sizeof resolved);
        }
        if (rc != ATD_OK) {
            return rc;
        }
        unsigned char file = (unsigned char)(k + 1);
        snprintf(r->files[file], sizeof r->files[file], "%s", resolved);
        r->comp = (int)k;
        r->file = file;
        unsigned group_line = 0;
        rc = strcmp(c->group, "engine") == 0
                 ? atd_param_file_read_engine(l->ctx, resolved, t, params, &s->engine_map,
                                              &group_line, on_value, r)
                 : atd_param_file_read(l->ctx, resolved, t, params, &group_line, on_value, r);
        r->comp = -1;
        if (rc != ATD_OK) {
            atd_ctx_prefix(l->ctx, "%s:%u: in %s = \"%s\": ", l->path, atd_cfg_line(ref),
                           atd_cfg_key_path(ref).s, rel);
            return rc;
        }
        r->comp_file[k] = file;
        r->comp_line[k] = group_line;
    }
    if (ovr != NULL) {
        int rc = atd_cfg_expect_group(l, ovr, "of parameters { key = value; ... }");
        r->comp = (int)k;
        r->file = 0;
        if (rc == ATD_OK) {
            /* The scenario's engine group also reads the engine's map files, its converter
             * group chooses the converter model. */
            if (strcmp(c->group, "engine") == 0) {
                rc = atd_engine_group_read(l, ovr, t, params, &s->engine_map);
            } else if (params == (void *)&s->converter) {
                rc = atd_sf_read_converter(l, ovr, t, s);
            } else {
                rc = atd_cfg_read_group(l, ovr, t, params);
            }
        }
        r->comp = -1;
        if (rc != ATD_OK) {
            return rc;
        }
        r->comp_file[k] = 0;
        r->comp_line[k] = atd_cfg_line(ovr);
    }
    return ATD_OK;
}

static const char *const scenario_keys[] = {
    "name",      "description", "kind",    "t_start_s", "duration_s", "output_interval_s",
    "columns",   "solver",    "parameters",  "converter", "lockup",  "engine",     "gearbox",
    "vehicle",   "driver",      "rig",         "driveline"};

/* columns = ["time_s", "gear", ...]: the output columns, checked against the outputs of the
 * scenario's kind (io/output.h) and kept comma-separated in s->columns. */
static int read_columns(const atd_cfg *l, const config_setting_t *m, atd_scenario *s)
{
    int type = config_setting_type(m);
    int seq = type == CONFIG_TYPE_ARRAY || type == CONFIG_TYPE_LIST;
    int n = seq ? config_setting_length(m) : 0;
    if (n == 0) {
        return atd_cfg_fail(l, m, ATD_ERR_TYPE, "%s = %s: expected a non-empty array of "
                            "output names (strings), got %s", atd_cfg_key_path(m).s,
                            atd_cfg_value_text(m).s, seq ? "an empty one" : atd_cfg_type_name(type));
    }
    size_t used = 0;
    for (int i = 0; i < n; i++) {
        const config_setting_t *e = config_setting_get_elem(m, (unsigned)i);
        const char *v = NULL;
        int rc = atd_cfg_read_string(l, e, "an output name", &v);
        if (rc != ATD_OK) {
            return rc;
        }
        size_t len = strlen(v);
        if (strchr(v, ',') != NULL || used + len + 2 > sizeof s->columns) {
            return atd_cfg_fail(l, e, ATD_ERR_INVALID, "%s = \"%s\": %s",
                                atd_cfg_key_path(e).s, v,
                                strchr(v, ',') != NULL ? "one output name per string (no commas)"
                                                       : "too many columns");
        }
        if (used > 0) {
            s->columns[used++] = ',';
        }
        memcpy(s->columns + used, v, len + 1);
        used += len;
    }
    size_t ny = 0;
    const atd_var *vars = atd_scenario_outputs_of(s, &ny);
    atd_columns sel;
    char why[600];
    int rc = atd_columns_parse(vars, ny, s->columns, &sel, why, sizeof why);
    if (rc != ATD_OK) {
        s->columns[0] = '\0';
        return atd_cfg_fail(l, m, rc, "%s: %s", atd_cfg_key_path(m).s, why);
    }
    return ATD_OK;
}

/* Fills s (which holds the defaults) from a parsed scenario file. */
static int read_scenario(reader *r, atd_scenario *s)
{
    static const char *const kinds[] = {"rig", "driveline"};
    const atd_cfg *l = &r->cfg;
    const config_setting_t *root = r->root;
    atd_keyset ks = atd_cfg_names(scenario_keys, sizeof scenario_keys / sizeof scenario_keys[0]);
    int rc = atd_cfg_check_keys(l, root, &ks);
    if (rc != ATD_OK) {
        return rc;
    }
    const config_setting_t *m = atd_cfg_member(root, "kind");
    if (m == NULL) {
        return atd_cfg_missing(l, root, "kind", "allowed values \"rig\", \"driveline\"");
    }
    size_t k = 0;
    if ((rc = atd_cfg_read_choice(l, m, kinds, 2, &k)) != ATD_OK) {
        return rc;
    }
    s->kind = k == 0 ? ATD_SCENARIO_RIG : ATD_SCENARIO_DRIVELINE;
    const char *own = kinds[k];
    const char *other = kinds[1 - k];
    const config_setting_t *block = atd_cfg_member(root, own);
    const config_setting_t *wrong = atd_cfg_member(root, other);
    if (wrong != NULL) {
        return atd_cfg_fail(l, wrong, ATD_ERR_INVALID,
                            "group '%s' is given but kind = \"%s\": it belongs only in a %s "
                            "scenario", other, own, other);
    }
    if (block == NULL) {
        char what[96];
        snprintf(what, sizeof what, "the %s inputs, a group; required with kind = \"%s\"", own,
                 own);
        return atd_cfg_missing(l, root, own, what);
    }
    if ((m = atd_cfg_member(root, "description")) != NULL) {
        const char *unused;
        rc = atd_cfg_read_string(l, m, "a free-text description", &unused);
    }
    if (rc == ATD_OK) {
        rc = read_name(l, root, s);
    }
    if (rc == ATD_OK) {
        rc = read_times(l, root, s);
    }
    if (rc == ATD_OK && (m = atd_cfg_member(root, "solver"))) {
        rc = read_solver(l, m, &s->solver);
    }
    const config_setting_t *refs = atd_cfg_member(root, "parameters");
    if (rc == ATD_OK && refs != NULL) {
        atd_keyset groups = atd_param_file_groups();
        rc = atd_cfg_expect_group(l, refs, "{ converter = \"file.cfg\"; ... }");
        if (rc == ATD_OK) {
            rc = atd_cfg_check_keys(l, refs, &groups);
        }
    }
    for (size_t i = 0; i < r->n_comp && rc == ATD_OK; i++) {
        rc = read_component(r, refs, i, s);
    }
    if (rc == ATD_OK) {
        rc = s->kind == ATD_SCENARIO_RIG ? atd_sf_read_rig(l, block, s) : atd_sf_read_driveline(l, block, s);
    }
    /* After the kind's block: a driveline that drives a cycle has the driver's columns too. */
    if (rc == ATD_OK && (m = atd_cfg_member(root, "columns"))) {
        rc = read_columns(l, m, s);
    }
    return rc;
}

/* ------------------------------------------------------------------------------------------
 * The start of a run
 *
 * What `atdrive run` would refuse before its first step is tried on a throwaway assembly
 * (atd_assembly_try_start), so that `check` and `run` apply one set of rules and the refusal
 * names a file and a line. The model's message says what went wrong but not which value of
 * the files caused it: each parameter a file set is put back to its default, one at a time,
 * and the first one that lets the scenario start is named. */

/* "1e-300 m", "[2.8, 1.6] -": the value of d in params as a file would give it. */
static void param_with_unit(const atd_param_desc *d, const void *params, char *buf, size_t len)
{
    char v[224];
    atd_param_value_text(d, params, 9, v, sizeof v);
    int array = d->kind == ATD_PARAM_REAL_ARRAY;
    snprintf(buf, len, "%s%s%s%s%s", array ? "[" : "", v, array ? "]" : "",
             d->kind == ATD_PARAM_REAL || array ? " " : "",
             d->kind == ATD_PARAM_REAL || array ? d->unit : "");
}

/* Looks for a parameter set by a file whose default lets s start. 1 and the message on ctx
 * when found; 0 otherwise. */
static int blame_parameter(atd_ctx *ctx, const reader *r, const atd_scenario *s,
                           const char *why)
{
    /* Shallow copies: the trial shares the profiles of s and is never destroyed. */
    atd_scenario *trial = malloc(sizeof *trial), *def = calloc(1, sizeof *def);
    atd_ctx *scratch = atd_ctx_create();
    int found = 0;
    if (trial != NULL) {
        *trial = *s;
    }
    size_t n_comp = 0;
    const atd_component *comps = atd_components(&n_comp);
    for (size_t c = 0; c < n_comp && trial && def && scratch && !found; c++) {
        const atd_component *comp = &comps[c];
        if (s->kind == ATD_SCENARIO_RIG && !comp->in_rig) {
            continue;
        }
        const atd_param_table *t = comp->table();
        unsigned char *params = atd_component_params(trial, comp);
        unsigned char *defaults = atd_component_params(def, comp);
        comp->set_defaults(defaults);
        for (size_t k = 0; k < t->count && !found; k++) {
            const atd_param_desc *d = &t->entries[k];
            origin o = r->at[c][k];
            if (o.line == 0) {
                continue;
            }
            atd_param_copy(d, params, defaults);
            /* The default must make a valid scenario too, or it clears nothing. */
            found = atd_scenario_validate(scratch, trial) == ATD_OK &&
                    atd_assembly_try_start(scratch, trial) == ATD_OK;
            atd_param_copy(d, params, atd_component_params_const(s, comp));
            if (found) {
                char value[256], fallback[256];
                param_with_unit(d, params, value, sizeof value);
                param_with_unit(d, defaults, fallback, sizeof fallback);
                atd_ctx_error(ctx, ATD_ERR_RANGE,
                              "%s:%u: %s.%s = %s: with this value the %s cannot start (the "
                              "model reports: %s); with the default %s it can",
                              r->files[o.file], o.line, t->group, d->key, value,
                              s->kind == ATD_SCENARIO_RIG ? "rig" : "driveline", why, fallback);
            }
        }
    }
    free(trial);
    free(def);
    atd_ctx_destroy(scratch);
    return found;
}

/* Refuses a scenario that cannot start, naming the file and line of the cause (the value
 * found by blame_parameter, else the rig or driveline group). */
static int check_start(const reader *r, const atd_scenario *s)
{
    atd_ctx *ctx = r->cfg.ctx;
    int rc = atd_assembly_try_start(ctx, s);
    if (rc == ATD_OK) {
        return ATD_OK;
    }
    char why[ATD_CFG_MSG_LEN];
    snprintf(why, sizeof why, "%s", atd_ctx_message(ctx));
    if (blame_parameter(ctx, r, s, why)) {
        return atd_ctx_status(ctx);
    }
    const char *kind = s->kind == ATD_SCENARIO_RIG ? "rig" : "driveline";
    return atd_cfg_fail(&r->cfg, atd_cfg_member(r->root, kind), rc,
                        "%s: the %s cannot start with the inputs and parameters given (no "
                        "single parameter set in the files is to blame): %s", kind, kind, why);
}

/* ------------------------------------------------------------------------------------------
 * Loading */

/* Loads a scenario from an already parsed file into *out: read, validate, try the start. */
static int scenario_from_config(atd_ctx *ctx, const char *path, const config_t *cfg,
                                atd_scenario **out)
{
    *out = NULL;
    if (strlen(path) >= ATD_PATH_LEN) {
        return atd_ctx_error(ctx, ATD_ERR_INVALID,
                             "scenario path longer than %d characters: '%.64s...'",
                             ATD_PATH_LEN - 1, path);
    }
    atd_scenario *s = calloc(1, sizeof *s);
    reader *r = calloc(1, sizeof *r);
    if (s == NULL || r == NULL) {
        free(s);
        free(r);
        return atd_ctx_error(ctx, ATD_ERR_NOMEM, "out of memory loading '%s'", path);
    }
    r->cfg = (atd_cfg){ctx, path, on_value, r};
    r->root = config_root_setting(cfg);
    r->comp = -1;
    snprintf(r->files[0], sizeof r->files[0], "%s", path);
    const atd_component *comps = atd_components(&r->n_comp);
    int rc = r->n_comp <= MAX_COMPONENTS
                 ? ATD_OK
                 : atd_ctx_error(ctx, ATD_ERR_INVALID, "more components than the reader holds");
    for (size_t c = 0; c < r->n_comp && rc == ATD_OK; c++) {
        r->at[c] = calloc(comps[c].table()->count, sizeof *r->at[c]);
        if (r->at[c] == NULL) {
            rc = atd_ctx_error(ctx, ATD_ERR_NOMEM, "out of memory loading '%s'", path);
        }
    }
    if (rc == ATD_OK) {
        rc = atd_scenario_defaults(ctx, s, ATD_SCENARIO_RIG);
    }
    if (rc == ATD_OK) {
        rc = read_scenario(r, s);
    }
    if (rc == ATD_OK) {
        atd_scenario_locator loc = {locate, r};
        rc = atd_scenario_validate_at(ctx, s, &loc);
    }
    if (rc == ATD_OK) {
        rc = check_start(r, s);
    }
    for (size_t c = 0; c < r->n_comp && c < MAX_COMPONENTS; c++) {
        free(r->at[c]);
    }
    free(r);
    if (rc != ATD_OK) {
        atd_scenario_destroy(s);
        return rc;
    }
    snprintf(s->path, sizeof s->path, "%s", path);
    *out = s;
    return ATD_OK;
}

atd_scenario *atd_scenario_load(atd_ctx *ctx, const char *path)
{
    config_t cfg;
    if (atd_cfg_read(ctx, path, &cfg) != ATD_OK) {
        return NULL;
    }
    atd_scenario *s;
    (void)scenario_from_config(ctx, path, &cfg, &s);
    config_destroy(&cfg);
    return s;
}

atd_scenario *atd_scenario_load_text(atd_ctx *ctx, const char *name, const char *text,
                                     size_t len)
{
    if (name == NULL || name[0] == '\0' || text == NULL) {
        (void)atd_ctx_error(ctx, ATD_ERR_INVALID, "scenario text: %s given",
                            text == NULL ? "no text" : "no name");
        return NULL;
    }
    config_t cfg;
    if (atd_cfg_parse(ctx, name, text, len, &cfg) != ATD_OK) {
        return NULL;
    }
    atd_scenario *s;
    (void)scenario_from_config(ctx, name, &cfg, &s);
    config_destroy(&cfg);
    if (s != NULL) {
        s->path[0] = '\0'; /* not read from a file */
    }
    return s;
}

/* ------------------------------------------------------------------------------------------
 * atdrive check */

/* A scenario has `kind`; a file with any scenario-only key (duration_s, rig, ...) is taken
 * for a scenario too, so that it hears about its missing kind rather than about keys a
 * parameter file may not hold. */
static int looks_like_scenario(const config_setting_t *root)
{
    atd_keyset scen = atd_cfg_names(scenario_keys, sizeof scenario_keys / sizeof scenario_keys[0]);
    atd_keyset comp = atd_param_file_groups();
    int n = config_setting_length(root);
    for (int i = 0; i < n; i++) {
        const char *name = config_setting_name(config_setting_get_elem(root, (unsigned)i));
        if (atd_cfg_has_key(&scen, name) && !atd_cfg_has_key(&comp, name)) {
            return 1;
        }
    }
    return 0;
}

int atd_check_file(atd_ctx *ctx, const char *path, char *summary, size_t len)
{
    return atd_check_file_keep(ctx, path, summary, len, NULL);
}

int atd_check_file_keep(atd_ctx *ctx, const char *path, char *summary, size_t len,
                        atd_scenario **scenario)
{
    if (scenario != NULL) {
        *scenario = NULL;
    }
    if (summary != NULL && len > 0) {
        summary[0] = '\0';
    }
    /* A cycle file (docs/file-formats.md section 9) is known by its extension: it is no
     * libconfig file. */
    size_t pl = strlen(path);
    if (pl > 4 && (strcmp(path + pl - 4, ".csv") == 0 || strcmp(path + pl - 4, ".txt") == 0)) {
        atd_cycle *c = atd_cycle_load(ctx, path);
        if (c == NULL) {
            return atd_ctx_status(ctx);
        }
        int graded = 0;
        for (size_t i = 0; c->grade != NULL && i < c->n; i++) {
            graded = graded || c->grade[i] != 0.0;
        }
        if (summary != NULL && len > 0) {
            snprintf(summary, len, "cycle %s: %zu points, %g s, %.3f km%s, %zu phase%s", c->name,
                     c->n, atd_cycle_duration(c), atd_cycle_distance(c, c->t_s[c->n - 1]) / 1e3,
                     graded ? ", with a grade" : "", c->n_phases,
                     c->n_phases == 1 ? "" : "s");
        }
        atd_cycle_destroy(c);
        return ATD_OK;
    }
    config_t cfg;
    int rc = atd_cfg_read(ctx, path, &cfg);
    if (rc != ATD_OK) {
        return rc;
    }
    const config_setting_t *root = config_root_setting(&cfg);
    if (looks_like_scenario(root)) {
        atd_scenario *s;
        rc = scenario_from_config(ctx, path, &cfg, &s);
        if (rc == ATD_OK) {
            if (summary != NULL && len > 0) {
                snprintf(summary, len, "scenario %s (%s), %g s", s->name,
                         s->kind == ATD_SCENARIO_RIG ? "rig" : "driveline", s->duration_s);
            }
            if (scenario != NULL) {
                *scenario = s;
            } else {
                atd_scenario_destroy(s);
            }
        }
    } else {
        rc = atd_param_file_check(ctx, path, root, summary, len);
    }
    config_destroy(&cfg);
    return rc;
}
