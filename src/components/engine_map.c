/* The engine from maps (docs/model-engine.md, "engine from maps"): its tables, their
 * interpolation and validation (the steady maps of a mean-value engine in the same form,
 * atd_engine_map_from_engine, are in engine_map_export.c). The dynamics (torque lag,
 * idle control, fuel cut) are in engine.c beside the mean-value engine's, whose ECU logic
 * they share.
 *
 * Tables after VECTO's full-load and drag curve (.vfld) and fuel consumption map (.vmap)
 * (VECTO user manual, European Commission, code.europa.eu/vecto): the full-load and motoring
 * torques are linear in speed; a map is given per speed (rows of increasing torque or
 * throttle), linear within a row and linear in speed between rows, held at the ends. VECTO
 * triangulates a scattered fuel map (Delaunay); the rows here are what a test bed measures,
 * and interpolate without a triangulation. */
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>

#include "atdrive/engine.h"
#include "atdrive/status.h"
#include "core/params_internal.h"

void atd_engine_map_default(atd_engine_map *m)
{
    memset(m, 0, sizeof *m);
    m->model = ATD_ENGINE_MEAN_VALUE;
    m->torque_lag_s = 0.1;
    m->idle_torque_range_Nm = 60.0;
}

#define MAP_REAL(field, key, scale, lo, hi, lo_open, hi_open, unit, desc) \
    ATD_REAL(atd_engine_map, field, key, scale, lo, hi, lo_open, hi_open, unit, desc)

static const atd_param_desc map_entries[] = {
    MAP_REAL(torque_lag_s, "torque_lag_s", 1.0, 0.0, 10.0, 1, 0, "s",
             "map engine: time constant of the first-order lag of the brake torque behind "
             "its demand (model-engine.md, engine from maps)"),
    MAP_REAL(idle_torque_range_Nm, "idle_torque_range_Nm", 1.0, 0.0, 1000.0, 1, 0, "N m",
             "map engine: torque the idle valve adds when fully open (model-engine.md, engine "
             "from maps)"),
};
static const atd_param_table map_table = {"engine", map_entries,
                                          sizeof map_entries / sizeof map_entries[0]};

const atd_param_table *atd_engine_map_param_table(void)
{
    return &map_table;
}

/* Index i of the interval [x[i], x[i+1]] holding v (0 <= i <= n - 2) and the weight of
 * x[i+1] in [0, 1] (held at the ends). n >= 2. */
static size_t locate(const double *x, size_t n, double v, double *f)
{
    if (!(v > x[0])) {
        *f = 0.0;
        return 0;
    }
    if (v >= x[n - 1]) {
        *f = 1.0;
        return n - 2;
    }
    size_t lo = 0;
    size_t hi = n - 1;
    while (hi - lo > 1) {
        size_t mid = lo + (hi - lo) / 2;
        if (x[mid] <= v) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    *f = (v - x[lo]) / (x[lo + 1] - x[lo]);
    return lo;
}

/* Linear between two values with the weight f of the second; exactly b at f = 1. */
static double lerp(double a, double b, double f)
{
    return f == 1.0 ? b : a + f * (b - a);
}

double atd_engine_map_full_load(const atd_engine_map *m, double w_rad_s)
{
    double f;
    size_t i = locate(m->fl_speed_rad_s, m->n_full_load, w_rad_s, &f);
    return lerp(m->fl_torque_Nm[i], m->fl_torque_Nm[i + 1], f);
}

double atd_engine_map_motoring(const atd_engine_map *m, double w_rad_s)
{
    double f;
    size_t i = locate(m->fl_speed_rad_s, m->n_full_load, w_rad_s, &f);
    return lerp(m->fl_motoring_Nm[i], m->fl_motoring_Nm[i + 1], f);
}

static double row_eval(const atd_engine_table *t, size_t r, double y)
{
    size_t a = t->row_start[r];
    size_t n = t->row_start[r + 1] - a;
    double f;
    size_t i = locate(t->y + a, n, y, &f);
    return lerp(t->z[a + i], t->z[a + i + 1], f);
}

double atd_engine_table_eval(const atd_engine_table *t, double w_rad_s, double y)
{
    double f;
    size_t r = locate(t->speed_rad_s, t->n_speeds, w_rad_s, &f);
    if (f == 0.0) {
        return row_eval(t, r, y);
    }
    if (f == 1.0) {
        return row_eval(t, r + 1, y);
    }
    return lerp(row_eval(t, r, y), row_eval(t, r + 1, y), f);
}

/* ---- Validation ----------------------------------------------------------------------- */

static int table_shape(atd_ctx *ctx, const atd_engine_table *t, const char *file,
                       const char *what)
{
    if (t->n_speeds < 2 || t->n_speeds > ATD_EMAP_SPEEDS_MAX) {
        return atd_ctx_error(ctx, ATD_ERR_RANGE,
                             "%s (%s): %zu engine speeds; allowed 2 to %d", what, file,
                             t->n_speeds, ATD_EMAP_SPEEDS_MAX);
    }
    if (t->row_start[0] != 0 || t->row_start[t->n_speeds] > ATD_EMAP_POINTS_MAX) {
        return atd_ctx_error(ctx, ATD_ERR_RANGE, "%s (%s): more than %d points", what, file,
                             ATD_EMAP_POINTS_MAX);
    }
    for (size_t r = 0; r < t->n_speeds; r++) {
        double n_rpm = t->speed_rad_s[r] / ATD_RPM;
        if (!isfinite(t->speed_rad_s[r]) || (r > 0 && !(t->speed_rad_s[r] > t->speed_rad_s[r - 1]))) {
            return atd_ctx_error(ctx, ATD_ERR_RANGE,
                                 "%s (%s): engine speed %.9g rpm does not increase on the one "
                                 "before; the speeds must increase",
                                 what, file, n_rpm);
        }
        size_t a = t->row_start[r];
        size_t b = t->row_start[r + 1];
        if (b < a + 2) {
            return atd_ctx_error(ctx, ATD_ERR_RANGE,
                                 "%s (%s): %zu point%s at %.9g rpm; each speed needs at "
                                 "least 2",
                                 what, file, b > a ? b - a : 0, b == a + 1 ? "" : "s", n_rpm);
        }
        for (size_t k = a; k < b; k++) {
            if (!isfinite(t->y[k]) || !isfinite(t->z[k]) || (k > a && !(t->y[k] > t->y[k - 1]))) {
                return atd_ctx_error(ctx, ATD_ERR_RANGE,
                                     "%s (%s): at %.9g rpm the point (%.9g, %.9g) is not finite "
                                     "or does not increase on the one before",
                                     what, file, n_rpm, t->y[k], t->z[k]);
            }
        }
    }
    return ATD_OK;
}

/* The rows that interpolate at speed w: r0 and r1 (the same when w is a row's speed or
 * outside the rows). */
static void rows_at(const atd_engine_table *t, double w, size_t *r0, size_t *r1)
{
    double f;
    size_t r = locate(t->speed_rad_s, t->n_speeds, w, &f);
    *r0 = f == 1.0 ? r + 1 : r;
    *r1 = f == 0.0 ? r : r + 1;
}

/* The fuel map must reach from the motoring to the full-load torque at every speed of the
 * full-load range (VECTO's rule: no extrapolation). Checked at each speed of the curve and
 * of the map within the range, on both rows that interpolate there: between these speeds the
 * bounds are linear and the rows' ends are constants. */
static int check_cover(atd_ctx *ctx, const atd_engine_map *m, double w)
{
    const atd_engine_table *t = &m->fuel;
    double fl = atd_engine_map_full_load(m, w);
    double mot = atd_engine_map_motoring(m, w);
    size_t r[2];
    rows_at(t, w, &r[0], &r[1]);
    for (int k = 0; k < 2; k++) {
        double lo = t->y[t->row_start[r[k]]];
        double hi = t->y[t->row_start[r[k] + 1] - 1];
        if (lo > mot || hi < fl) {
            return atd_ctx_error(ctx, ATD_ERR_RANGE,
                                 "engine.fuel_map (%s): the row at %.9g rpm spans %.9g to "
                                 "%.9g N m, but at %.9g rpm the engine runs from its motoring "
                                 "torque %.9g N m to its full-load torque %.9g N m "
                                 "(engine.full_load, %s): the map must cover that range",
                                 m->fuel_map_file, t->speed_rad_s[r[k]] / ATD_RPM, lo, hi,
                                 w / ATD_RPM, mot, fl, m->full_load_file);
        }
    }
    return ATD_OK;
}

int atd_engine_map_validate(atd_ctx *ctx, const atd_engine_map *m)
{
    if (m == NULL) {
        return atd_ctx_error(ctx, ATD_ERR_INVALID, "atd_engine_map_validate: NULL map");
    }
    if (m->model == ATD_ENGINE_MEAN_VALUE) {
        return ATD_OK;
    }
    if (m->model != ATD_ENGINE_MAP) {
        return atd_ctx_error(ctx, ATD_ERR_RANGE, "engine.model = %d: allowed \"mean_value\" or "
                             "\"map\"", (int)m->model);
    }
    int rc = atd_params_check(ctx, &map_table, m);
    if (rc != ATD_OK) {
        return rc;
    }
    size_t n = m->n_full_load;
    if (n < 2 || n > ATD_EMAP_SPEEDS_MAX) {
        return atd_ctx_error(ctx, ATD_ERR_RANGE,
                             "engine.full_load (%s): %zu points; allowed 2 to %d",
                             m->full_load_file, n, ATD_EMAP_SPEEDS_MAX);
    }
    for (size_t i = 0; i < n; i++) {
        double w = m->fl_speed_rad_s[i];
        double fl = m->fl_torque_Nm[i];
        double mot = m->fl_motoring_Nm[i];
        if (!isfinite(w) || !isfinite(fl) || !isfinite(mot) ||
            (i > 0 && !(w > m->fl_speed_rad_s[i - 1])) || !(mot < fl)) {
            return atd_ctx_error(ctx, ATD_ERR_RANGE,
                                 "engine.full_load (%s): point %zu (%.9g rpm, %.9g N m, %.9g N "
                                 "m): the speeds must increase, the torques be finite and the "
                                 "motoring torque below the full-load torque",
                                 m->full_load_file, i + 1, w / ATD_RPM, fl, mot);
        }
    }
    rc = table_shape(ctx, &m->fuel, m->fuel_map_file, "engine.fuel_map");
    if (rc == ATD_OK) {
        rc = table_shape(ctx, &m->throttle, m->throttle_map_file, "engine.throttle_map");
    }
    if (rc != ATD_OK) {
        return rc;
    }
    const atd_engine_table *fu = &m->fuel;
    for (size_t k = 0; k < fu->row_start[fu->n_speeds]; k++) {
        if (!(fu->z[k] >= 0.0)) {
            return atd_ctx_error(ctx, ATD_ERR_RANGE,
                                 "engine.fuel_map (%s): fuel rate %.9g g/h at %.9g N m is "
                                 "negative; allowed >= 0",
                                 m->fuel_map_file, fu->z[k] * 3.6e6, fu->y[k]);
        }
    }
    const atd_engine_table *th = &m->throttle;
    for (size_t k = 0; k < th->row_start[th->n_speeds]; k++) {
        if (!(th->y[k] >= 0.0 && th->y[k] <= 90.0)) {
            return atd_ctx_error(ctx, ATD_ERR_RANGE,
                                 "engine.throttle_map (%s): throttle %.9g deg; allowed [0, 90]",
                                 m->throttle_map_file, th->y[k]);
        }
    }
    double w_lo = m->fl_speed_rad_s[0];
    double w_hi = m->fl_speed_rad_s[n - 1];
    if (fu->speed_rad_s[0] > w_lo || fu->speed_rad_s[fu->n_speeds - 1] < w_hi) {
        return atd_ctx_error(ctx, ATD_ERR_RANGE,
                             "engine.fuel_map (%s): speeds %.9g to %.9g rpm do not cover the "
                             "full-load curve's %.9g to %.9g rpm (%s)",
                             m->fuel_map_file, fu->speed_rad_s[0] / ATD_RPM,
                             fu->speed_rad_s[fu->n_speeds - 1] / ATD_RPM, w_lo / ATD_RPM,
                             w_hi / ATD_RPM, m->full_load_file);
    }
    for (size_t i = 0; i < n && rc == ATD_OK; i++) {
        rc = check_cover(ctx, m, m->fl_speed_rad_s[i]);
    }
    for (size_t r = 0; r < fu->n_speeds && rc == ATD_OK; r++) {
        double w = fu->speed_rad_s[r];
        if (w >= w_lo && w <= w_hi) {
            rc = check_cover(ctx, m, w);
        }
    }
    return rc;
}
