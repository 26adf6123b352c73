/* The engine from maps in files (docs/file-formats.md, "engine maps"): the full-load curve
 * (.vfld), the fuel map (.vmap) and the throttle map, CSV tables with the unit of each column
 * in its header after VECTO's (VECTO user manual, European Commission, code.europa.eu/vecto),
 * and the engine group's keys that choose the model and name the files. Every problem is
 * refused with the file, the line, the column, the value and what is allowed. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "atdrive/engine.h"
#include "atdrive/status.h"
#include "core/params_internal.h"
#include "io/config.h"
#include "io/engine_map_file.h"
#include "io/infile.h"
#include "io/textfile.h"

#define MAP_MAX_BYTES ((size_t)4 << 20)
#define MAX_FIELDS 3
#define SPEED_MAX_RPM 30000.0
#define TORQUE_MAX_NM 1.0e5

typedef enum map_kind { MAP_FULL_LOAD, MAP_FUEL, MAP_THROTTLE } map_kind;

/* A column: accepted names (lower case, blanks squeezed) with their unit's factor to SI. */
typedef struct column_name {
    const char *name;
    double scale;
} column_name;

static const column_name speed_names[] = {{"engine speed [rpm]", ATD_RPM},
                                          {"engine speed [1/min]", ATD_RPM}};
static const column_name fl_names[] = {{"full load torque [nm]", 1.0}};
static const column_name mot_names[] = {{"motoring torque [nm]", 1.0}};
static const column_name torque_names[] = {{"torque [nm]", 1.0}};
static const column_name fuel_names[] = {{"fuel consumption [g/h]", 1.0 / 3.6e6},
                                         {"fuel consumption [kg/h]", 1.0 / 3.6e3}};
static const column_name throttle_names[] = {{"throttle [deg]", 1.0}};

typedef struct column_spec {
    const column_name *names;
    size_t n;
    const char *shown; /* for messages */
} column_spec;

#define SPEC(a, shown) {(a), sizeof(a) / sizeof((a)[0]), (shown)}
static const column_spec specs[3][MAX_FIELDS] = {
    {SPEC(speed_names, "engine speed [rpm]"), SPEC(fl_names, "full load torque [Nm]"),
     SPEC(mot_names, "motoring torque [Nm]")},
    {SPEC(speed_names, "engine speed [rpm]"), SPEC(torque_names, "torque [Nm]"),
     SPEC(fuel_names, "fuel consumption [g/h] or [kg/h]")},
    {SPEC(speed_names, "engine speed [rpm]"), SPEC(throttle_names, "throttle [deg]"),
     SPEC(torque_names, "torque [Nm]")},
};
static const char *const kind_key[3] = {"engine.full_load", "engine.fuel_map",
                                        "engine.throttle_map"};

/* The header field in lower case with runs of blanks made one. */
static void normalise(const char *s, char *out, size_t len)
{
    size_t k = 0;
    int blank = 0;
    for (; *s != '\0' && k + 1 < len; s++) {
        char c = *s;
        if (c == ' ' || c == '\t') {
            blank = 1;
            continue;
        }
        if (blank && k > 0 && k + 2 < len) {
            out[k++] = ' ';
        }
        blank = 0;
        out[k++] = (char)(c >= 'A' && c <= 'Z' ? c - 'A' + 'a' : c);
    }
    out[k] = '\0';
}

/* A comment or blank line: empty, '#', or VECTO's "c " text lines. */
static int skip_line(const char *s)
{
    while (*s == ' ' || *s == '\t') {
        s++;
    }
    return atd_tx_blank(s) || (s[0] == 'c' && (s[1] == ' ' || s[1] == '\0'));
}

typedef struct reader {
    atd_ctx *ctx;
    const char *path;
    map_kind kind;
    unsigned line;
} reader;

static int fail(const reader *r, const char *what, double v, const char *allowed)
{
    return atd_ctx_error(r->ctx, ATD_ERR_RANGE, "%s:%u: %s: %s %.9g; %s", r->path, r->line,
                         kind_key[r->kind], what, v, allowed);
}

static int read_header(const reader *r, char *line, double *scale)
{
    char *f[MAX_FIELDS + 1];
    size_t n = atd_tx_split(line, 1, f, MAX_FIELDS);
    if (n != MAX_FIELDS) {
        return atd_ctx_error(r->ctx, ATD_ERR_PARSE,
                             "%s:%u: %s: the header has %s%zu columns; expected 3: %s, %s, %s",
                             r->path, r->line, kind_key[r->kind], n > MAX_FIELDS ? "more than " : "",
                             n > MAX_FIELDS ? (size_t)MAX_FIELDS : n, specs[r->kind][0].shown,
                             specs[r->kind][1].shown, specs[r->kind][2].shown);
    }
    for (size_t c = 0; c < MAX_FIELDS; c++) {
        char norm[128];
        normalise(f[c], norm, sizeof norm);
        const column_spec *cs = &specs[r->kind][c];
        size_t k = 0;
        while (k < cs->n && strcmp(norm, cs->names[k].name) != 0) {
            k++;
        }
        if (k == cs->n) {
            return atd_ctx_error(r->ctx, ATD_ERR_PARSE,
                                 "%s:%u: %s: column %zu is \"%.60s\"; expected %s (a name "
                                 "with its unit in brackets)",
                                 r->path, r->line, kind_key[r->kind], c + 1, f[c], cs->shown);
        }
        scale[c] = cs->names[k].scale;
    }
    return ATD_OK;
}

/* One data line into v[3] in file units, each within its column's range. */
static int read_values(const reader *r, char *line, double *v)
{
    char *f[MAX_FIELDS + 1];
    size_t n = atd_tx_split(line, 1, f, MAX_FIELDS);
    if (n != MAX_FIELDS) {
        return atd_ctx_error(r->ctx, ATD_ERR_PARSE, "%s:%u: %s: %s%zu values; expected 3",
                             r->path, r->line, kind_key[r->kind], n > MAX_FIELDS ? "more than " : "",
                             n > MAX_FIELDS ? (size_t)MAX_FIELDS : n);
    }
    for (size_t c = 0; c < MAX_FIELDS; c++) {
        if (atd_tx_number(f[c], &v[c]) != 1) {
            return atd_ctx_error(r->ctx, ATD_ERR_PARSE,
                                 "%s:%u: %s: %s = \"%.40s\" is not a finite number", r->path,
                                 r->line, kind_key[r->kind], specs[r->kind][c].shown, f[c]);
        }
    }
    if (!(v[0] >= 0.0 && v[0] <= SPEED_MAX_RPM)) {
        return fail(r, "engine speed", v[0], "allowed [0, 30000] rpm");
    }
    for (size_t c = 1; c < MAX_FIELDS; c++) {
        int is_fuel = r->kind == MAP_FUEL && c == 2;
        int is_throttle = r->kind == MAP_THROTTLE && c == 1;
        if (is_fuel && !(v[c] >= 0.0)) {
            return fail(r, "fuel consumption", v[c], "allowed >= 0");
        }
        if (is_throttle && !(v[c] >= 0.0 && v[c] <= 90.0)) {
            return fail(r, "throttle", v[c], "allowed [0, 90] deg");
        }
        if (!is_fuel && !is_throttle && !(fabs(v[c]) <= TORQUE_MAX_NM)) {
            return fail(r, "torque", v[c], "allowed [-1e5, 1e5] N m");
        }
    }
    if (r->kind == MAP_FULL_LOAD && !(v[2] < v[1])) {
        return atd_ctx_error(r->ctx, ATD_ERR_RANGE,
                             "%s:%u: %s: motoring torque %.9g N m is not below the full-load "
                             "torque %.9g N m at %.9g rpm",
                             r->path, r->line, kind_key[r->kind], v[2], v[1], v[0]);
    }
    return ATD_OK;
}

/* Adds a point to the curve or map; checks the order (speeds increasing; in a map, rows of
 * one speed with y increasing). */
static int add_point(const reader *r, const double *v, const double *scale, atd_engine_map *m,
                     atd_engine_table *t)
{
    double w = v[0] * scale[0];
    if (r->kind == MAP_FULL_LOAD) {
        size_t n = m->n_full_load;
        if (n > 0 && !(w > m->fl_speed_rad_s[n - 1])) {
            return atd_ctx_error(r->ctx, ATD_ERR_RANGE,
                                 "%s:%u: %s: engine speed %.9g rpm does not increase on %.9g rpm "
                                 "of the line before; the speeds must increase",
                                 r->path, r->line, kind_key[r->kind], v[0],
                                 m->fl_speed_rad_s[n - 1] / scale[0]);
        }
        if (n == ATD_EMAP_SPEEDS_MAX) {
            return atd_ctx_error(r->ctx, ATD_ERR_RANGE, "%s:%u: %s: more than %d points",
                                 r->path, r->line, kind_key[r->kind], ATD_EMAP_SPEEDS_MAX);
        }
        m->fl_speed_rad_s[n] = w;
        m->fl_torque_Nm[n] = v[1] * scale[1];
        m->fl_motoring_Nm[n] = v[2] * scale[2];
        m->n_full_load = n + 1;
        return ATD_OK;
    }
    size_t k = t->n_speeds > 0 ? t->row_start[t->n_speeds] : 0;
    double y = v[1] * scale[1];
    int new_row = t->n_speeds == 0 || w != t->speed_rad_s[t->n_speeds - 1];
    if (!new_row && !(y > t->y[k - 1])) {
        return atd_ctx_error(r->ctx, ATD_ERR_RANGE,
                             "%s:%u: %s: %s %.9g does not increase on %.9g of the line before "
                             "at %.9g rpm; within one speed it must increase",
                             r->path, r->line, kind_key[r->kind], specs[r->kind][1].shown, v[1],
                             t->y[k - 1] / scale[1], v[0]);
    }
    if (new_row && t->n_speeds > 0 && !(w > t->speed_rad_s[t->n_speeds - 1])) {
        return atd_ctx_error(r->ctx, ATD_ERR_RANGE,
                             "%s:%u: %s: engine speed %.9g rpm is below %.9g rpm of the line "
                             "before; the rows of one speed follow each other, the speeds "
                             "increasing",
                             r->path, r->line, kind_key[r->kind], v[0],
                             t->speed_rad_s[t->n_speeds - 1] / scale[0]);
    }
    if (new_row && t->n_speeds > 0 && k - t->row_start[t->n_speeds - 1] < 2) {
        return atd_ctx_error(r->ctx, ATD_ERR_RANGE,
                             "%s:%u: %s: one point only at %.9g rpm, the speed before; each "
                             "speed needs at least 2",
                             r->path, r->line, kind_key[r->kind],
                             t->speed_rad_s[t->n_speeds - 1] / scale[0]);
    }
    if (k == ATD_EMAP_POINTS_MAX || (new_row && t->n_speeds == ATD_EMAP_SPEEDS_MAX)) {
        return atd_ctx_error(r->ctx, ATD_ERR_RANGE,
                             "%s:%u: %s: more than %d points or %d speeds", r->path, r->line,
                             kind_key[r->kind], ATD_EMAP_POINTS_MAX, ATD_EMAP_SPEEDS_MAX);
    }
    if (new_row) {
        t->speed_rad_s[t->n_speeds] = w;
        t->row_start[t->n_speeds] = k;
        t->n_speeds++;
    }
    t->y[k] = y;
    t->z[k] = v[2] * scale[2];
    t->row_start[t->n_speeds] = k + 1;
    return ATD_OK;
}

static int read_map(atd_ctx *ctx, const char *path, map_kind kind, atd_engine_map *m)
{
    if (m == NULL || path == NULL) {
        return atd_ctx_error(ctx, ATD_ERR_INVALID, "engine maps: NULL argument");
    }
    char *text = NULL;
    size_t len = 0;
    int rc = atd_in_read_all(ctx, path, MAP_MAX_BYTES, &text, &len);
    if (rc != ATD_OK) {
        return rc;
    }
    reader r = {ctx, path, kind, 0};
    atd_engine_table *t = kind == MAP_FUEL ? &m->fuel : kind == MAP_THROTTLE ? &m->throttle : NULL;
    if (t != NULL) {
        t->n_speeds = 0;
        t->row_start[0] = 0;
    } else {
        m->n_full_load = 0;
    }
    double scale[MAX_FIELDS] = {0};
    int have_header = 0;
    char *p = text;
    char *line;
    while (rc == ATD_OK && (line = atd_tx_next_line(&p, &r.line)) != NULL) {
        if (skip_line(line)) {
            continue;
        }
        if (!have_header) {
            rc = read_header(&r, line, scale);
            have_header = 1;
            continue;
        }
        double v[MAX_FIELDS] = {0}; /* read_values fills the fields of the kind */
        rc = read_values(&r, line, v);
        if (rc == ATD_OK) {
            rc = add_point(&r, v, scale, m, t);
        }
    }
    free(text);
    if (rc != ATD_OK) {
        return rc;
    }
    size_t count = t != NULL ? (t->n_speeds > 0 ? t->row_start[t->n_speeds] : 0) : m->n_full_load;
    size_t speeds = t != NULL ? t->n_speeds : m->n_full_load;
    if (!have_header || speeds < 2 ||
        (t != NULL && count - t->row_start[t->n_speeds - 1] < 2)) {
        return atd_ctx_error(ctx, ATD_ERR_MISSING,
                             "%s: %s: %s; needs a header (%s, %s, %s) and at least 2 speeds%s",
                             path, kind_key[kind],
                             !have_header ? "no header" : "too few points",
                             specs[kind][0].shown, specs[kind][1].shown, specs[kind][2].shown,
                             t != NULL ? " with at least 2 points each" : "");
    }
    return ATD_OK;
}

/* ---- The engine group of a scenario or parameter file ------------------------------------ */

static const char *const model_names[] = {"mean_value", "map"};
static const char *const file_keys[3] = {"full_load", "fuel_map", "throttle_map"};

static char *file_field(atd_engine_map *m, size_t k)
{
    return k == 0 ? m->full_load_file : k == 1 ? m->fuel_map_file : m->throttle_map_file;
}

int atd_engine_group_read(const atd_cfg *l, const config_setting_t *g, const atd_param_table *t,
                          atd_engine_params *p, atd_engine_map *m)
{
    const atd_param_table *mt = atd_engine_map_param_table();
    int given[3] = {0, 0, 0};
    const config_setting_t *model_at = NULL;
    int count = config_setting_length(g);
    for (int i = 0; i < count; i++) {
        const config_setting_t *s = config_setting_get_elem(g, (unsigned)i);
        const char *name = config_setting_name(s);
        int rc = ATD_OK;
        size_t k = 0;
        while (k < 3 && strcmp(name, file_keys[k]) != 0) {
            k++;
        }
        if (strcmp(name, "model") == 0) {
            size_t idx = 0;
            rc = atd_cfg_read_choice(l, s, model_names, 2, &idx);
            m->model = idx == 1 ? ATD_ENGINE_MAP : ATD_ENGINE_MEAN_VALUE;
            model_at = s;
        } else if (k < 3) {
            const char *rel = NULL;
            char resolved[ATD_EMAP_PATH_LEN];
            rc = atd_cfg_read_string(l, s, "a file name", &rel);
            if (rc == ATD_OK && rel[0] == '\0') {
                rc = atd_cfg_fail(l, s, ATD_ERR_RANGE, "%s = \"\": empty path; give a file",
                                  atd_cfg_key_path(s).s);
            }
            if (rc == ATD_OK) {
                const char *slash = strrchr(l->path, '/');
                int w = rel[0] == '/' || slash == NULL
                            ? snprintf(resolved, sizeof resolved, "%s", rel)
                            : snprintf(resolved, sizeof resolved, "%.*s/%s",
                                       (int)(slash - l->path), l->path, rel);
                if (w < 0 || (size_t)w >= sizeof resolved) {
                    rc = atd_cfg_fail(l, s, ATD_ERR_INVALID,
                                      "%s: the resolved path is longer than %zu characters",
                                      atd_cfg_key_path(s).s, sizeof resolved - 1);
                }
            }
            if (rc == ATD_OK) {
                rc = read_map(l->ctx, resolved, (map_kind)k, m);
                if (rc != ATD_OK) {
                    atd_ctx_prefix(l->ctx, "%s:%u: in %s = \"%s\": ", l->path, atd_cfg_line(s),
                                   atd_cfg_key_path(s).s, rel);
                }
            }
            if (rc == ATD_OK) {
                snprintf(file_field(m, k), ATD_EMAP_PATH_LEN, "%s", resolved);
                given[k] = 1;
            }
        } else if (atd_param_find(mt, name) != NULL) {
            /* Not one of the component table's entries: no origin to record. */
            atd_cfg quiet = {l->ctx, l->path, NULL, NULL};
            rc = atd_cfg_read_param(&quiet, s, mt, atd_param_find(mt, name), m);
        } else if (atd_param_find(t, name) != NULL) {
            rc = atd_cfg_read_param(l, s, t, atd_param_find(t, name), p);
        } else {
            atd_keyset ks = atd_cfg_table_keys(t);
            rc = atd_cfg_unknown_key(l, s, &ks);
        }
        if (rc != ATD_OK) {
            return rc;
        }
    }
    int any = given[0] || given[1] || given[2];
    if (m->model == ATD_ENGINE_MEAN_VALUE && any) {
        return atd_cfg_fail(l, g, ATD_ERR_INVALID,
                            "%s: full_load, fuel_map and throttle_map are the maps of the "
                            "engine from maps; they need model = \"map\"",
                            atd_cfg_key_path(g).s);
    }
    if (m->model == ATD_ENGINE_MAP) {
        for (size_t k = 0; k < 3; k++) {
            if (!given[k] && file_field(m, k)[0] == '\0') {
                return atd_cfg_missing(l, g, file_keys[k],
                                       "model = \"map\" needs full_load (.vfld), fuel_map "
                                       "(.vmap) and throttle_map");
            }
        }
        int rc = atd_engine_map_validate(l->ctx, m);
        if (rc != ATD_OK) {
            atd_ctx_prefix(l->ctx, "%s:%u: ", l->path,
                           atd_cfg_line(model_at != NULL ? model_at : g));
            return rc;
        }
    }
    return ATD_OK;
}
