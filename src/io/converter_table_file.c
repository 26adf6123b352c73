/* Converter table files (docs/file-formats.md section 8c): the steady characteristic of a
 * table converter as CSV, one header line of column names that end in their unit, then one
 * row per speed ratio; `#` comment lines and blank lines are skipped. `atdrive map` and
 * `atdrive map --export csv` write such files, and so does a test bench. Every problem is
 * refused with the file, the line, the column and the value; the rules of a table are
 * atd_converter_table_check's, reported at the line of the row that breaks one. */
#define _POSIX_C_SOURCE 200809L

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "atdrive/io.h"
#include "atdrive/status.h"
#include "io/infile.h"
#include "io/textfile.h"

#define TABLE_MAX_BYTES ((size_t)4 << 20)
#define MAX_COLUMNS 24
#define RPM (3.14159265358979323846 / 30.0)

/* What a column is for. The capacity columns are alternatives, used in this order of
 * preference: the signed ones first (defined where no torque is transmitted too), then the
 * capacity factor K, whose sign the speed ratio gives (drive up to SR 1, coast above). */
typedef enum col_role {
    COL_SR,
    COL_TR,
    COL_KSTAR,     /* T_p/w_p^2, signed */
    COL_T1000,     /* pump torque at 1000 rpm, signed (VECTO's input torque) */
    COL_PUMP_T,    /* pump torque at the pump speed of the column COL_PUMP_W */
    COL_K_RAD,     /* K in rad/s/sqrt(N m) */
    COL_K_RPM,     /* K in rpm/sqrt(N m) */
    COL_PUMP_W,    /* pump speed [rad/s] (with COL_PUMP_T) */
    COL_IGNORED
} col_role;

typedef struct col_kind {
    const char *name;
    col_role role;
    double lo, hi; /* plausible range in the column's unit */
    const char *unit;
} col_kind;

static const col_kind col_kinds[] = {
    {"speed_ratio", COL_SR, -1.0, 10.0, "-"},
    {"torque_ratio", COL_TR, 0.0, 10.0, "-"},
    {"torque_coefficient_Nm_s2_rad2", COL_KSTAR, -1.0, 1.0, "N m s^2/rad^2"},
    {"pump_torque_at_1000rpm_Nm", COL_T1000, -1.0e4, 1.0e4, "N m"},
    {"pump_torque_Nm", COL_PUMP_T, -1.0e5, 1.0e5, "N m"},
    {"capacity_factor_rad_s_sqrtNm", COL_K_RAD, 2.0, 200.0, "rad/s/sqrt(N m)"},
    {"capacity_factor_rpm_sqrtNm", COL_K_RPM, 20.0, 2000.0, "rpm/sqrt(N m)"},
    {"pump_speed_rad_s", COL_PUMP_W, 1.0e-3, 1.0e4, "rad/s"},
    /* The other columns of `atdrive map` and its CSV export, and of measured files. */
    {"efficiency", COL_IGNORED, 0, 0, "-"},
    {"turbine_speed_rad_s", COL_IGNORED, 0, 0, "rad/s"},
    {"turbine_torque_Nm", COL_IGNORED, 0, 0, "N m"},
    {"stator_torque_Nm", COL_IGNORED, 0, 0, "N m"},
    {"flow_m3_s", COL_IGNORED, 0, 0, "m3/s"},
    {"flow_mode", COL_IGNORED, 0, 0, "-"},
    {"stator_held", COL_IGNORED, 0, 0, "-"},
    {"stator_speed_rad_s", COL_IGNORED, 0, 0, "rad/s"},
    {"pump_speed_rpm_at_100Nm", COL_IGNORED, 0, 0, "rpm"},
};
#define N_COL_KINDS (sizeof col_kinds / sizeof col_kinds[0])
#define ALLOWED_COLUMNS                                                                    \
    "speed_ratio, torque_ratio and one of torque_coefficient_Nm_s2_rad2, "                \
    "pump_torque_at_1000rpm_Nm, pump_torque_Nm with pump_speed_rad_s, "                    \
    "capacity_factor_rad_s_sqrtNm, capacity_factor_rpm_sqrtNm (the other columns of "      \
    "`atdrive map` are accepted and not used)"

/* The header: each column's kind (index into col_kinds), and which capacity column is used. */
typedef struct header {
    size_t n;
    int kind[MAX_COLUMNS];
    int col[COL_IGNORED]; /* column of each role, -1 none */
    col_role capacity;
} header;

static int read_header(atd_ctx *ctx, const char *path, unsigned line, char *text, header *h)
{
    char *f[MAX_COLUMNS];
    size_t n = atd_tx_split(text, 1, f, MAX_COLUMNS);
    if (n > MAX_COLUMNS) {
        return atd_ctx_error(ctx, ATD_ERR_PARSE, "%s:%u: more than %d columns in the header",
                             path, line, MAX_COLUMNS);
    }
    h->n = n;
    for (int r = 0; r < COL_IGNORED; r++) {
        h->col[r] = -1;
    }
    for (size_t i = 0; i < n; i++) {
        size_t k = 0;
        while (k < N_COL_KINDS && strcmp(f[i], col_kinds[k].name) != 0) {
            k++;
        }
        char name[64];
        atd_tx_shown(f[i], name, sizeof name);
        if (k == N_COL_KINDS) {
            return atd_ctx_error(ctx, ATD_ERR_PARSE,
                                 "%s:%u: column %zu \"%s\": not a column of a converter table "
                                 "(each name ends in its unit); allowed %s",
                                 path, line, i + 1, name, ALLOWED_COLUMNS);
        }
        for (size_t j = 0; j < i; j++) {
            if (h->kind[j] == (int)k) {
                return atd_ctx_error(ctx, ATD_ERR_PARSE,
                                     "%s:%u: column \"%s\" given twice (columns %zu and %zu)",
                                     path, line, name, j + 1, i + 1);
            }
        }
        h->kind[i] = (int)k;
        if (col_kinds[k].role != COL_IGNORED) {
            h->col[col_kinds[k].role] = (int)i;
        }
    }
    const char *missing = h->col[COL_SR] < 0 ? "speed_ratio"
                          : h->col[COL_TR] < 0 ? "torque_ratio"
                                               : NULL;
    if (missing != NULL) {
        return atd_ctx_error(ctx, ATD_ERR_PARSE, "%s:%u: no column %s; a converter table has %s",
                             path, line, missing, ALLOWED_COLUMNS);
    }
    static const col_role order[] = {COL_KSTAR, COL_T1000, COL_PUMP_T, COL_K_RAD, COL_K_RPM};
    h->capacity = COL_IGNORED;
    for (size_t k = 0; k < sizeof order / sizeof order[0] && h->capacity == COL_IGNORED; k++) {
        if (h->col[order[k]] >= 0 && (order[k] != COL_PUMP_T || h->col[COL_PUMP_W] >= 0)) {
            h->capacity = order[k];
        }
    }
    if (h->capacity == COL_IGNORED) {
        return atd_ctx_error(ctx, ATD_ERR_PARSE,
                             "%s:%u: no capacity column%s; a converter table has %s", path, line,
                             h->col[COL_PUMP_T] >= 0 ? " (pump_torque_Nm needs pump_speed_rad_s)"
                                                     : "",
                             ALLOWED_COLUMNS);
    }
    return ATD_OK;
}

/* The value of a column in its plausible range, or the message. */
static int check_range(atd_ctx *ctx, const char *path, unsigned line, const col_kind *ck,
                       double v)
{
    if (v >= ck->lo && v <= ck->hi) {
        return ATD_OK;
    }
    const char *hint = "";
    if (ck->role == COL_K_RPM && v >= 2.0 && v < 20.0) {
        hint = " (a capacity factor in rad/s/sqrt(N m)? name the column "
               "capacity_factor_rad_s_sqrtNm)";
    } else if (ck->role == COL_K_RAD && v > 200.0 && v <= 2000.0) {
        hint = " (a capacity factor in rpm/sqrt(N m)? name the column "
               "capacity_factor_rpm_sqrtNm)";
    }
    return atd_ctx_error(ctx, ATD_ERR_RANGE,
                         "%s:%u: %s = %.9g %s: outside the plausible range [%g, %g] %s%s", path,
                         line, ck->name, v, ck->unit, ck->lo, ck->hi, ck->unit, hint);
}

/* One data row into row i of t. */
static int read_row(atd_ctx *ctx, const char *path, unsigned line, char *text, const header *h,
                    atd_converter_table *t, size_t i)
{
    char *f[MAX_COLUMNS];
    size_t n = atd_tx_split(text, 1, f, MAX_COLUMNS);
    if (n != h->n) {
        return atd_ctx_error(ctx, ATD_ERR_PARSE, "%s:%u: %zu cells; the header has %zu columns",
                             path, line, n > MAX_COLUMNS ? (size_t)MAX_COLUMNS + 1 : n, h->n);
    }
    double val[COL_IGNORED];
    for (int r = 0; r < COL_IGNORED; r++) {
        val[r] = NAN;
        int c = h->col[r];
        if (c < 0) {
            continue;
        }
        int used = r == COL_SR || r == COL_TR || r == (int)h->capacity ||
                   (r == COL_PUMP_W && h->capacity == COL_PUMP_T);
        if (!used) {
            continue;
        }
        const col_kind *ck = &col_kinds[h->kind[c]];
        int got = atd_tx_number(f[c], &val[r]);
        char cell[64];
        atd_tx_shown(f[c], cell, sizeof cell);
        if (got < 0) {
            return atd_ctx_error(ctx, ATD_ERR_PARSE, "%s:%u: %s = \"%s\": not a number", path,
                                 line, ck->name, cell);
        }
        if (got == 0 && r != COL_TR && r != COL_K_RAD && r != COL_K_RPM) {
            return atd_ctx_error(ctx, ATD_ERR_PARSE, "%s:%u: %s is empty; it is defined on every "
                                 "row", path, line, ck->name);
        }
        if (got > 0 && (r == COL_K_RAD || r == COL_K_RPM) && !(val[r] > 0.0)) {
            return atd_ctx_error(ctx, ATD_ERR_RANGE,
                                 "%s:%u: %s = %.9g: a capacity factor must be > 0 where it is "
                                 "defined (an empty cell where no torque is transmitted)",
                                 path, line, ck->name, val[r]);
        }
        if (got > 0) {
            int rc = check_range(ctx, path, line, ck, val[r]);
            if (rc != ATD_OK) {
                return rc;
            }
        }
    }
    double sr = val[COL_SR], c;
    switch (h->capacity) {
    case COL_KSTAR:
        c = val[COL_KSTAR];
        break;
    case COL_T1000:
        c = val[COL_T1000] / ((1000.0 * RPM) * (1000.0 * RPM));
        break;
    case COL_PUMP_T:
        c = val[COL_PUMP_T] / (val[COL_PUMP_W] * val[COL_PUMP_W]);
        break;
    default: {
        /* K = w_p/sqrt|T_p|: empty where no torque is transmitted; the pump drives in drive
         * (up to SR 1) and is driven in coast (above). */
        double k = h->capacity == COL_K_RAD ? val[COL_K_RAD] : val[COL_K_RPM] * RPM;
        c = isnan(k) ? 0.0 : (sr > 1.0 ? -1.0 : 1.0) / (k * k);
        break;
    }
    }
    double tr = val[COL_TR];
    if (isnan(tr)) {
        if (c != 0.0) {
            return atd_ctx_error(ctx, ATD_ERR_PARSE,
                                 "%s:%u: torque_ratio is empty where the pump torque is not zero "
                                 "(SR %.9g); it may be empty only where no torque is transmitted",
                                 path, line, sr);
        }
        /* It multiplies a zero torque; 1 is its value on both sides of the dead band of a
         * converter whose stator free-wheels there (as the VECTO export writes it). */
        tr = 1.0;
    }
    t->speed_ratio[i] = sr;
    t->torque_ratio[i] = tr;
    t->torque_coeff[i] = c;
    return ATD_OK;
}

int atd_converter_table_load(atd_ctx *ctx, const char *path, atd_converter_table *out)
{
    char *text = NULL;
    size_t len = 0;
    int rc = atd_in_read_all(ctx, path, TABLE_MAX_BYTES, &text, &len);
    if (rc != ATD_OK) {
        return rc;
    }
    atd_converter_table *t = malloc(sizeof *t);
    unsigned *lines = malloc(ATD_CONVERTER_TABLE_MAX_ROWS * sizeof *lines);
    if (t == NULL || lines == NULL) {
        free(t);
        free(lines);
        free(text);
        return atd_ctx_error(ctx, ATD_ERR_NOMEM, "out of memory reading '%s'", path);
    }
    t->n = 0;
    header h = {0};
    int have_header = 0;
    unsigned line = 0;
    char *p = text, *s;
    while (rc == ATD_OK && (s = atd_tx_next_line(&p, &line)) != NULL) {
        if (atd_tx_blank(s)) {
            continue;
        }
        if (!have_header) {
            rc = read_header(ctx, path, line, s, &h);
            have_header = 1;
            continue;
        }
        if (t->n == ATD_CONVERTER_TABLE_MAX_ROWS) {
            rc = atd_ctx_error(ctx, ATD_ERR_RANGE, "%s:%u: more than %d rows", path, line,
                               ATD_CONVERTER_TABLE_MAX_ROWS);
            break;
        }
        rc = read_row(ctx, path, line, s, &h, t, t->n);
        if (rc == ATD_OK && t->n > 0 && !(t->speed_ratio[t->n] > t->speed_ratio[t->n - 1])) {
            double a = t->speed_ratio[t->n - 1], b = t->speed_ratio[t->n];
            rc = atd_ctx_error(ctx, ATD_ERR_RANGE,
                               "%s:%u: speed_ratio = %.9g %s the one on line %u (%.9g); the "
                               "speed ratios must increase strictly",
                               path, line, b, a == b ? "repeats" : "is below", lines[t->n - 1], a);
        }
        if (rc == ATD_OK) {
            lines[t->n++] = line;
        }
    }
    if (rc == ATD_OK && !have_header) {
        rc = atd_ctx_error(ctx, ATD_ERR_PARSE, "%s: no header line; a converter table has %s",
                           path, ALLOWED_COLUMNS);
    }
    if (rc == ATD_OK) {
        size_t bad = 0;
        rc = atd_converter_table_check(ctx, t, &bad);
        if (rc != ATD_OK && bad > 0) {
            atd_ctx_prefix(ctx, "%s:%u: ", path, lines[bad - 1]);
        } else if (rc != ATD_OK) {
            atd_ctx_prefix(ctx, "%s: ", path);
        }
    }
    if (rc == ATD_OK) {
        *out = *t;
    }
    free(t);
    free(lines);
    free(text);
    return rc;
}
