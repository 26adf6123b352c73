/* Cycle files (docs/file-formats.md section 9): a speed trace as CSV with the unit of each
 * column in its header (time_s, speed_kmh | speed_m_s | speed_mph, optionally grade_percent |
 * grade_deg | grade), FASTSim's cycle CSV (cycSecs, cycMps, cycGrade, cycRoadType) as it is,
 * or a list of speeds one second apart without a header whose unit is the end of the file's
 * name (nedc_kmh.txt). Beside it an optional phase table NAME.phases.csv (phase, start_s,
 * end_s). Every problem is refused with the file, the line, the column, the value and what is
 * allowed; the rules of a trace are atd_cycle_validate's, applied here point by point so
 * that the message has the point's line. */
#define _POSIX_C_SOURCE 200809L

#include <ctype.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "atdrive/cycle.h"
#include "atdrive/io.h"
#include "atdrive/status.h"
#include "io/infile.h"
#include "io/textfile.h"
#include "model/scenario_internal.h"

#define CYCLE_MAX_BYTES ((size_t)16 << 20)
#define MAX_COLUMNS 8
#define FIELD_LEN 64
#define MPH (1609.344 / 3600.0)

typedef enum col_role { COL_TIME, COL_SPEED, COL_GRADE, COL_IGNORED } col_role;

/* A column the reader knows: its header name, role and conversion to SI (a grade in degrees
 * is converted by tan, marked by a scale of 0). */
typedef struct col_kind {
    const char *name;
    col_role role;
    double scale;
    const char *unit; /* for messages */
    double lo, hi;    /* allowed range in the column's unit */
} col_kind;

static const col_kind col_kinds[] = {
    {"time_s", COL_TIME, 1.0, "s", 0.0, ATD_CYCLE_MAX_TIME_S},
    {"speed_kmh", COL_SPEED, 1.0 / 3.6, "km/h", 0.0, 3.6 * ATD_CYCLE_MAX_SPEED_M_S},
    {"speed_m_s", COL_SPEED, 1.0, "m/s", 0.0, ATD_CYCLE_MAX_SPEED_M_S},
    {"speed_mph", COL_SPEED, MPH, "mph", 0.0, ATD_CYCLE_MAX_SPEED_M_S / MPH},
    {"grade_percent", COL_GRADE, 0.01, "%", -100.0 * ATD_CYCLE_MAX_GRADE,
     100.0 * ATD_CYCLE_MAX_GRADE},
    {"grade_deg", COL_GRADE, 0.0, "deg", -16.699244233993621, 16.699244233993621},
    {"grade", COL_GRADE, 1.0, "-", -ATD_CYCLE_MAX_GRADE, ATD_CYCLE_MAX_GRADE},
    /* FASTSim's cycle files (time s, speed m/s, grade rise over run, road type unused). */
    {"cycSecs", COL_TIME, 1.0, "s", 0.0, ATD_CYCLE_MAX_TIME_S},
    {"cycMps", COL_SPEED, 1.0, "m/s", 0.0, ATD_CYCLE_MAX_SPEED_M_S},
    {"cycGrade", COL_GRADE, 1.0, "-", -ATD_CYCLE_MAX_GRADE, ATD_CYCLE_MAX_GRADE},
    {"cycRoadType", COL_IGNORED, 1.0, "-", -INFINITY, INFINITY},
};
#define N_COL_KINDS (sizeof col_kinds / sizeof col_kinds[0])
#define ALLOWED_COLUMNS                                                                    \
    "time_s; speed_kmh, speed_m_s or speed_mph; optionally grade_percent, grade_deg or grade " \
    "(or FASTSim's cycSecs, cycMps, cycGrade, cycRoadType)"

/* The text of a file, line by line. */
typedef struct lines {
    const char *path;
    char *p;       /* the next line */
    unsigned line; /* number of the line last returned */
} lines;

/* The stem of path: its last component without the extension. */
static void stem_of(const char *path, char *out, size_t len)
{
    const char *base = strrchr(path, '/');
    base = base != NULL ? base + 1 : path;
    const char *dot = strrchr(base, '.');
    size_t n = dot != NULL && dot != base ? (size_t)(dot - base) : strlen(base);
    snprintf(out, len, "%.*s", (int)(n < len ? n : len - 1), base);
}

/* The growing trace being read. */
typedef struct trace {
    size_t n, cap;
    double *t, *v, *g;
    int has_grade;
} trace;

static int trace_push(atd_ctx *ctx, trace *tr, double t, double v, double g)
{
    if (tr->n == tr->cap) {
        size_t cap = tr->cap ? 2 * tr->cap : 2048;
        double *nt = realloc(tr->t, cap * sizeof *nt);
        if (nt != NULL) {
            tr->t = nt;
        }
        double *nv = nt != NULL ? realloc(tr->v, cap * sizeof *nv) : NULL;
        if (nv != NULL) {
            tr->v = nv;
        }
        double *ng = nv != NULL ? realloc(tr->g, cap * sizeof *ng) : NULL;
        if (ng != NULL) {
            tr->g = ng;
        }
        if (ng == NULL) {
            return atd_ctx_error(ctx, ATD_ERR_NOMEM, "out of memory reading a cycle");
        }
        tr->cap = cap;
    }
    tr->t[tr->n] = t;
    tr->v[tr->n] = v;
    tr->g[tr->n] = g;
    tr->n++;
    return ATD_OK;
}

/* The rules between a point and the one before it, with the point's line. */
static int check_point(atd_ctx *ctx, const lines *l, const trace *tr, const char *tname,
                       double t)
{
    if (tr->n >= ATD_CYCLE_MAX_POINTS) {
        return atd_ctx_error(ctx, ATD_ERR_RANGE, "%s:%u: more than %d points; allowed at most "
                             "%d", l->path, l->line, ATD_CYCLE_MAX_POINTS, ATD_CYCLE_MAX_POINTS);
    }
    if (tr->n == 0) {
        return ATD_OK;
    }
    double prev = tr->t[tr->n - 1];
    if (!(t > prev)) {
        return atd_ctx_error(ctx, ATD_ERR_RANGE, "%s:%u: %s = %.9g: times must increase; the "
                             "previous time is %.9g s", l->path, l->line, tname, t, prev);
    }
    if (t - prev > ATD_CYCLE_MAX_GAP_S) {
        return atd_ctx_error(ctx, ATD_ERR_RANGE, "%s:%u: %s = %.9g: a gap of %.9g s after "
                             "%.9g s; allowed at most %g s between points", l->path, l->line,
                             tname, t, t - prev, prev, ATD_CYCLE_MAX_GAP_S);
    }
    return ATD_OK;
}

/* A value of column k in its unit, checked against the column's range; *si gets it in SI. */
static int read_value(atd_ctx *ctx, const lines *l, const col_kind *k, const char *field,
                      double *si)
{
    char text[FIELD_LEN];
    atd_tx_shown(field, text, sizeof text);
    double v;
    if (field[0] == '\0') {
        return atd_ctx_error(ctx, ATD_ERR_MISSING, "%s:%u: %s: no value (a gap in the trace); "
                             "every point needs every column", l->path, l->line, k->name);
    }
    if (atd_tx_number(field, &v) != 1) {
        return atd_ctx_error(ctx, ATD_ERR_TYPE, "%s:%u: %s = '%s': not a finite number",
                             l->path, l->line, k->name, text);
    }
    if (!(v >= k->lo && v <= k->hi)) {
        return atd_ctx_error(ctx, ATD_ERR_RANGE, "%s:%u: %s = %.9g: out of range; allowed "
                             "[%.6g, %.6g] %s", l->path, l->line, k->name, v, k->lo, k->hi,
                             k->unit);
    }
    *si = k->scale != 0.0 ? v * k->scale : tan(v * 3.14159265358979323846 / 180.0);
    return ATD_OK;
}

/* The column kind a header name stands for; NULL, and the message, for a name without a
 * unit or one the reader does not know. */
static const col_kind *column_of(atd_ctx *ctx, const lines *l, const char *name)
{
    for (size_t i = 0; i < N_COL_KINDS; i++) {
        if (strcmp(name, col_kinds[i].name) == 0) {
            return &col_kinds[i];
        }
    }
    char text[FIELD_LEN];
    atd_tx_shown(name, text, sizeof text);
    static const char *const bare[] = {"time", "speed", "velocity", "t", "v"};
    for (size_t i = 0; i < sizeof bare / sizeof bare[0]; i++) {
        if (strcmp(name, bare[i]) == 0) {
            atd_ctx_error(ctx, ATD_ERR_MISSING, "%s:%u: column '%s' has no unit; the header "
                          "names each column with its unit: allowed " ALLOWED_COLUMNS, l->path,
                          l->line, text);
            return NULL;
        }
    }
    atd_ctx_error(ctx, ATD_ERR_UNKNOWN_KEY, "%s:%u: unknown column '%s'; allowed "
                  ALLOWED_COLUMNS, l->path, l->line, text);
    return NULL;
}

/* A file with a header line hdr (already split out of l). */
static int read_table(atd_ctx *ctx, lines *l, char *hdr, trace *tr)
{
    int commas = strchr(hdr, ',') != NULL;
    char *f[MAX_COLUMNS + 1];
    size_t nc = atd_tx_split(hdr, commas, f, MAX_COLUMNS);
    if (nc > MAX_COLUMNS) {
        return atd_ctx_error(ctx, ATD_ERR_RANGE, "%s:%u: more than %d columns; allowed "
                             ALLOWED_COLUMNS, l->path, l->line, MAX_COLUMNS);
    }
    const col_kind *cols[MAX_COLUMNS];
    int idx[COL_IGNORED] = {-1, -1, -1};
    for (size_t i = 0; i < nc; i++) {
        /* FASTSim's files may begin with a UTF-8 byte-order mark (removed before). */
        if ((cols[i] = column_of(ctx, l, f[i])) == NULL) {
            return atd_ctx_status(ctx);
        }
        col_role r = cols[i]->role;
        if (r != COL_IGNORED) {
            if (idx[r] >= 0) {
                return atd_ctx_error(ctx, ATD_ERR_INVALID, "%s:%u: columns '%s' and '%s' give "
                                     "the same quantity; allowed one of each", l->path, l->line,
                                     cols[idx[r]]->name, cols[i]->name);
            }
            idx[r] = (int)i;
        }
    }
    if (idx[COL_TIME] < 0 || idx[COL_SPEED] < 0) {
        return atd_ctx_error(ctx, ATD_ERR_MISSING, "%s:%u: the header has no %s column; "
                             "allowed " ALLOWED_COLUMNS, l->path, l->line,
                             idx[COL_TIME] < 0 ? "time" : "speed");
    }
    tr->has_grade = idx[COL_GRADE] >= 0;
    char *s;
    while ((s = atd_tx_next_line(&l->p, &l->line)) != NULL) {
        if (atd_tx_blank(s)) {
            continue;
        }
        char *v[MAX_COLUMNS + 1];
        size_t n = atd_tx_split(s, commas, v, MAX_COLUMNS);
        if (n != nc) {
            return atd_ctx_error(ctx, n < nc ? ATD_ERR_MISSING : ATD_ERR_RANGE,
                                 "%s:%u: %s%zu values; the header has %zu columns", l->path,
                                 l->line, n > MAX_COLUMNS ? "more than " : "",
                                 n > MAX_COLUMNS ? (size_t)MAX_COLUMNS : n, nc);
        }
        double t = 0.0, sp = 0.0, g = 0.0;
        int rc = read_value(ctx, l, cols[idx[COL_TIME]], v[idx[COL_TIME]], &t);
        if (rc == ATD_OK) {
            rc = check_point(ctx, l, tr, cols[idx[COL_TIME]]->name, t);
        }
        if (rc == ATD_OK) {
            rc = read_value(ctx, l, cols[idx[COL_SPEED]], v[idx[COL_SPEED]], &sp);
        }
        if (rc == ATD_OK && tr->has_grade) {
            rc = read_value(ctx, l, cols[idx[COL_GRADE]], v[idx[COL_GRADE]], &g);
        }
        if (rc == ATD_OK) {
            rc = trace_push(ctx, tr, t, sp, g);
        }
        if (rc != ATD_OK) {
            return rc;
        }
    }
    return ATD_OK;
}

/* A list of speeds 1 s apart from t = 0, the unit the end of the file's stem. */
/* The cycle's name is the stem without its unit (nedc_kmh.txt is cycle nedc). */
static int read_list(atd_ctx *ctx, lines *l, char *first, char *stem, trace *tr)
{
    static const col_kind units[] = {
        {"_kmh", COL_SPEED, 1.0 / 3.6, "km/h", 0.0, 3.6 * ATD_CYCLE_MAX_SPEED_M_S},
        {"_m_s", COL_SPEED, 1.0, "m/s", 0.0, ATD_CYCLE_MAX_SPEED_M_S},
        {"_mph", COL_SPEED, MPH, "mph", 0.0, ATD_CYCLE_MAX_SPEED_M_S / MPH},
    };
    const col_kind *u = NULL;
    size_t ls = strlen(stem);
    for (size_t i = 0; i < sizeof units / sizeof units[0]; i++) {
        size_t lu = strlen(units[i].name);
        if (ls > lu && strcmp(stem + ls - lu, units[i].name) == 0) {
            u = &units[i];
        }
    }
    if (u == NULL) {
        return atd_ctx_error(ctx, ATD_ERR_MISSING, "%s:%u: no header and no unit: a file of "
                             "speeds alone, one second apart, names their unit at the end of "
                             "its name (NAME_kmh, NAME_m_s or NAME_mph); otherwise give a "
                             "header with units: allowed " ALLOWED_COLUMNS, l->path, l->line);
    }
    stem[ls - strlen(u->name)] = '\0';
    col_kind named = *u;
    char key[16];
    snprintf(key, sizeof key, "speed%s", u->name);
    named.name = key;
    char *s = first;
    do {
        if (atd_tx_blank(s)) {
            continue;
        }
        for (char *p = s; *p != '\0'; p++) {
            if (*p == ',' || *p == ';') {
                *p = ' ';
            }
        }
        char *v[65];
        char *rest = s;
        /* Lines may hold any number of values: split them 64 at a time. */
        while (*rest != '\0') {
            size_t n = 0;
            char *p = rest;
            while (n < 64) {
                while (*p == ' ' || *p == '\t') {
                    p++;
                }
                if (*p == '\0') {
                    break;
                }
                v[n++] = p;
                while (*p != '\0' && *p != ' ' && *p != '\t') {
                    p++;
                }
                if (*p != '\0') {
                    *p++ = '\0';
                }
            }
            rest = p;
            for (size_t i = 0; i < n; i++) {
                double t = (double)tr->n, sp = 0.0;
                int rc = read_value(ctx, l, &named, v[i], &sp);
                if (rc == ATD_OK) {
                    rc = check_point(ctx, l, tr, "time_s", t);
                }
                if (rc == ATD_OK) {
                    rc = trace_push(ctx, tr, t, sp, 0.0);
                }
                if (rc != ATD_OK) {
                    return rc;
                }
            }
            if (n == 0) {
                break;
            }
        }
    } while ((s = atd_tx_next_line(&l->p, &l->line)) != NULL);
    return ATD_OK;
}

/* The phase table beside the cycle (phase,start_s,end_s), when there is one. */
static int read_phases(atd_ctx *ctx, const char *cycle_path, atd_cycle *c)
{
    char path[ATD_PATH_LEN + 16];
    const char *base = strrchr(cycle_path, '/');
    base = base != NULL ? base + 1 : cycle_path;
    const char *dot = strrchr(base, '.');
    size_t n = dot != NULL && dot != base ? (size_t)(dot - cycle_path) : strlen(cycle_path);
    if (n >= ATD_PATH_LEN) {
        return ATD_OK;
    }
    snprintf(path, sizeof path, "%.*s.phases.csv", (int)n, cycle_path);
    struct stat st;
    if (stat(path, &st) != 0) {
        return ATD_OK;
    }
    char *buf = NULL;
    size_t len = 0;
    int rc = atd_in_read_all(ctx, path, (size_t)1 << 20, &buf, &len);
    if (rc != ATD_OK) {
        return rc;
    }
    lines l = {path, buf, 0};
    char *s;
    int header = 0;
    double t0 = c->t_s[0], t1 = c->t_s[c->n - 1];
    while (rc == ATD_OK && (s = atd_tx_next_line(&l.p, &l.line)) != NULL) {
        if (atd_tx_blank(s)) {
            continue;
        }
        char *f[4];
        size_t nf = atd_tx_split(s, 1, f, 3);
        if (!header) {
            header = 1;
            if (nf != 3 || strcmp(f[0], "phase") != 0 || strcmp(f[1], "start_s") != 0 ||
                strcmp(f[2], "end_s") != 0) {
                rc = atd_ctx_error(ctx, ATD_ERR_MISSING, "%s:%u: expected the header "
                                   "'phase,start_s,end_s'", path, l.line);
            }
            continue;
        }
        double a = 0.0, b = 0.0;
        if (nf != 3 || atd_tx_number(f[1], &a) != 1 || atd_tx_number(f[2], &b) != 1 || f[0][0] == '\0' ||
            strlen(f[0]) >= ATD_CYCLE_PHASE_NAME_LEN) {
            rc = atd_ctx_error(ctx, ATD_ERR_TYPE, "%s:%u: expected NAME,START_S,END_S (a name "
                               "of 1 to %d characters and two numbers)", path, l.line,
                               ATD_CYCLE_PHASE_NAME_LEN - 1);
            break;
        }
        if (!atd_scenario_name_valid(f[0])) {
            char text[FIELD_LEN];
            atd_tx_shown(f[0], text, sizeof text);
            rc = atd_ctx_error(ctx, ATD_ERR_RANGE, "%s:%u: phase name '%s': allowed 1 to %d "
                               "characters of A-Z a-z 0-9 _ . - (it names summary columns)",
                               path, l.line, text, ATD_CYCLE_PHASE_NAME_LEN - 1);
            break;
        }
        if (c->n_phases == ATD_CYCLE_MAX_PHASES) {
            rc = atd_ctx_error(ctx, ATD_ERR_RANGE, "%s:%u: more than %d phases", path, l.line,
                               ATD_CYCLE_MAX_PHASES);
            break;
        }
        double prev = c->n_phases > 0 ? c->phase[c->n_phases - 1].end_s : t0;
        if (!(a >= prev && b > a && b <= t1)) {
            rc = atd_ctx_error(ctx, ATD_ERR_RANGE, "%s:%u: phase %s = [%.9g, %.9g] s: out of "
                               "range; allowed start >= %.9g s (the end of the phase before, "
                               "or the trace's start), start < end <= %.9g s (the trace's end)",
                               path, l.line, f[0], a, b, prev, t1);
            break;
        }
        atd_cycle_phase *p = &c->phase[c->n_phases++];
        snprintf(p->name, sizeof p->name, "%s", f[0]);
        p->start_s = a;
        p->end_s = b;
    }
    free(buf);
    return rc;
}

atd_cycle *atd_cycle_load(atd_ctx *ctx, const char *path)
{
    if (path == NULL || strlen(path) >= ATD_PATH_LEN) {
        atd_ctx_error(ctx, ATD_ERR_INVALID, "cycle path missing or longer than %d characters",
                      ATD_PATH_LEN - 1);
        return NULL;
    }
    char *buf = NULL;
    size_t len = 0;
    if (atd_in_read_all(ctx, path, CYCLE_MAX_BYTES, &buf, &len) != ATD_OK) {
        return NULL;
    }
    int rc = ATD_OK;
    if (len == 0) {
        rc = atd_ctx_error(ctx, ATD_ERR_MISSING, "%s: empty file; a cycle needs at least two "
                           "points", path);
    } else if (memchr(buf, '\0', len) != NULL) {
        rc = atd_ctx_error(ctx, ATD_ERR_PARSE, "%s: contains a NUL byte (not a text file)",
                           path);
    }
    char *text = buf;
    if (len >= 3 && memcmp(buf, "\xEF\xBB\xBF", 3) == 0) {
        text += 3;
    }
    lines l = {path, text, 0};
    char stem[ATD_NAME_LEN];
    stem_of(path, stem, sizeof stem);
    trace tr = {0};
    char *s = NULL;
    while (rc == ATD_OK && (s = atd_tx_next_line(&l.p, &l.line)) != NULL && atd_tx_blank(s)) {
    }
    if (rc == ATD_OK && s == NULL) {
        rc = atd_ctx_error(ctx, ATD_ERR_MISSING, "%s: no points; a cycle needs at least two",
                           path);
    }
    if (rc == ATD_OK) {
        while (*s == ' ' || *s == '\t') {
            s++;
        }
        rc = isalpha((unsigned char)*s) ? read_table(ctx, &l, s, &tr)
                                        : read_list(ctx, &l, s, stem, &tr);
    }
    if (rc == ATD_OK && tr.n < 2) {
        rc = atd_ctx_error(ctx, ATD_ERR_MISSING, "%s: %zu point%s; a cycle needs at least two",
                           path, tr.n, tr.n == 1 ? "" : "s");
    }
    free(buf);
    atd_cycle *c = NULL;
    if (rc == ATD_OK) {
        c = atd_cycle_create(ctx, atd_scenario_name_valid(stem) ? stem : "cycle", tr.n,
                             tr.has_grade);
    }
    if (c != NULL) {
        memcpy(c->t_s, tr.t, tr.n * sizeof *tr.t);
        memcpy(c->v_m_s, tr.v, tr.n * sizeof *tr.v);
        if (tr.has_grade) {
            memcpy(c->grade, tr.g, tr.n * sizeof *tr.g);
        }
        rc = read_phases(ctx, path, c);
        if (rc == ATD_OK) {
            rc = atd_cycle_validate(ctx, c);
        }
        if (rc != ATD_OK) {
            atd_cycle_destroy(c);
            c = NULL;
        }
    }
    free(tr.t);
    free(tr.v);
    free(tr.g);
    return c;
}
