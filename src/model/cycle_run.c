/* Running a drive cycle (atd_cycle_run): the run, and its results per span from the rows.
 *
 * Fuel and distance of a span are the changes of the fuel_used_kg and distance_m states
 * between its ends (linear between rows: the span ends fall on output times). Times in gear
 * and in lock-up (and in the engine's fuel cut) add up the row intervals with the mode of the row that begins each interval
 * (the two rows of an event instant bound an interval of zero length). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "atdrive/assembly.h"
#include "atdrive/cycle.h"
#include "atdrive/status.h"

enum { C_T, C_V, C_FUEL, C_DIST, C_GEAR, C_LOCK, C_CUT, C_NCOL };

typedef struct collector {
    atd_row_fn row;
    void *user;
    int col[C_NCOL];
    size_t n, cap;
    double *x[C_NCOL];
    int failed;
} collector;

static int collect(void *user, double t, const double *y, size_t ny, atd_row_kind kind)
{
    collector *c = user;
    if (c->n == c->cap) {
        size_t cap = c->cap ? 2 * c->cap : 16384;
        for (int k = 0; k < C_NCOL; k++) {
            double *p = realloc(c->x[k], cap * sizeof *p);
            if (p == NULL) {
                c->failed = 1;
                return -1;
            }
            c->x[k] = p;
        }
        c->cap = cap;
    }
    for (int k = 0; k < C_NCOL; k++) {
        c->x[k][c->n] = k == C_T ? t : y[c->col[k]];
    }
    c->n++;
    return c->row != NULL ? c->row(c->user, t, y, ny, kind) : 0;
}

/* Column x at time t: linear between rows (the later row of an event instant). */
static double at_time(const collector *c, const double *x, double t)
{
    const double *ts = c->x[C_T];
    size_t lo = 0, hi = c->n;
    while (lo < hi) {
        size_t mid = lo + (hi - lo) / 2;
        if (ts[mid] <= t) {
            lo = mid + 1;
        } else {
            hi = mid;
        }
    }
    if (lo == 0) {
        return x[0];
    }
    if (lo == c->n) {
        return x[c->n - 1];
    }
    size_t i = lo - 1;
    double f = (t - ts[i]) / (ts[i + 1] - ts[i]);
    return x[i] + f * (x[i + 1] - x[i]);
}

static int span_results(atd_ctx *ctx, const atd_cycle *cy, const atd_scenario *s,
                        const collector *c, atd_cycle_span *sp)
{
    double a = sp->start_s, b = sp->end_s;
    sp->distance_m = at_time(c, c->x[C_DIST], b) - at_time(c, c->x[C_DIST], a);
    sp->fuel_kg = at_time(c, c->x[C_FUEL], b) - at_time(c, c->x[C_FUEL], a);
    sp->fuel_L = sp->fuel_kg / s->engine.fuel_density_kg_L;
    double km = sp->distance_m / 1000.0;
    sp->l_per_100km = km > 0.0 ? 100.0 * sp->fuel_L / km : 0.0;
    /* 1 mile = 1.609344 km, 1 US gallon = 3.785411784 L. */
    sp->mpg_us = sp->fuel_L > 0.0 ? (sp->distance_m / 1609.344) / (sp->fuel_L / 3.785411784)
                                  : 0.0;
    sp->km_per_L = sp->fuel_L > 0.0 ? km / sp->fuel_L : 0.0;
    sp->co2_g_km = km > 0.0 ? 1000.0 * sp->fuel_kg * ATD_CYCLE_CARBON_FRACTION *
                                  ATD_CYCLE_CO2_PER_C / km
                            : 0.0;
    double *v = malloc(c->n * sizeof *v);
    if (v == NULL) {
        return atd_ctx_error(ctx, ATD_ERR_NOMEM, "out of memory for the cycle results");
    }
    for (size_t i = 0; i < c->n; i++) {
        v[i] = c->x[C_V][i];
    }
    int rc = atd_trace_quality_compute(ctx, cy, &s->vehicle, c->x[C_T], v, c->n, a, b,
                                       &sp->quality);
    free(v);
    return rc;
}

int atd_cycle_run(atd_ctx *ctx, const atd_cycle *cy, const atd_scenario *s, atd_row_fn row,
                  void *user, atd_cycle_result *out)
{
    memset(out, 0, sizeof *out);
    if (cy == NULL || s == NULL || s->driveline.speed_trace_m_s.n == 0) {
        return atd_ctx_error(ctx, ATD_ERR_INVALID, "atd_cycle_run: no cycle, or a scenario "
                             "without its speed trace (atd_cycle_apply)");
    }
    size_t ny = 0;
    const atd_var *vars = atd_scenario_outputs_of(s, &ny);
    static const char *const names[C_NCOL] = {"time_s", "vehicle_speed_m_s", "fuel_used_kg",
                                              "distance_m", "gear", "lockup_state",
                                              "fuel_cut"};
    collector c = {.row = row, .user = user};
    for (int k = 0; k < C_NCOL; k++) {
        c.col[k] = atd_var_find(vars, ny, names[k]);
        if (k != C_T && c.col[k] < 0) {
            return atd_ctx_error(ctx, ATD_ERR_INVALID, "atd_cycle_run: the model has no "
                                 "output '%s'", names[k]);
        }
    }
    int rc = atd_run_scenario(ctx, s, collect, &c, &out->run);
    if (rc == ATD_OK && c.failed) {
        rc = atd_ctx_error(ctx, ATD_ERR_NOMEM, "out of memory keeping the rows of cycle %s",
                           cy->name);
    }
    if (rc == ATD_OK && c.n < 2) {
        rc = atd_ctx_error(ctx, ATD_ERR_INVALID, "cycle %s: the run gave %zu rows", cy->name,
                           c.n);
    }
    out->rows = c.n;
    out->n_gears = s->gearbox.n_gears;
    out->fuel_density_kg_L = s->engine.fuel_density_kg_L;
    if (rc == ATD_OK) {
        const double *t = c.x[C_T], *g = c.x[C_GEAR], *l = c.x[C_LOCK], *cut = c.x[C_CUT];
        for (size_t i = 0; i + 1 < c.n; i++) {
            double dt = t[i + 1] - t[i];
            int gi = (int)g[i];
            if (gi >= 0 && gi <= ATD_MAX_GEARS) {
                out->time_in_gear_s[gi] += dt;
            }
            out->time_locked_s += l[i] == 2.0 ? dt : 0.0;
            out->time_slipping_s += l[i] == 1.0 ? dt : 0.0;
            out->time_fuel_cut_s += cut[i] != 0.0 ? dt : 0.0;
            out->shifts += g[i] > 0.0 && g[i + 1] > 0.0 && g[i + 1] != g[i];
            out->lockups += l[i] != 2.0 && l[i + 1] == 2.0;
        }
        out->n_spans = 1 + cy->n_phases;
        atd_cycle_span *sp = &out->span[0];
        strcpy(sp->name, "cycle");
        sp->start_s = cy->t_s[0];
        sp->end_s = cy->t_s[cy->n - 1];
        for (size_t k = 0; k < cy->n_phases; k++) {
            atd_cycle_span *p = &out->span[1 + k];
            memcpy(p->name, cy->phase[k].name, sizeof p->name);
            p->start_s = cy->phase[k].start_s;
            p->end_s = cy->phase[k].end_s;
        }
        for (size_t k = 0; k < out->n_spans && rc == ATD_OK; k++) {
            rc = span_results(ctx, cy, s, &c, &out->span[k]);
        }
    }
    for (int k = 0; k < C_NCOL; k++) {
        free(c.x[k]);
    }
    return rc;
}
