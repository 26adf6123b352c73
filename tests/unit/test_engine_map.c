/* The engine from maps (docs/model-engine.md, engine from maps): built from the mean-value
 * engine's own steady maps (atd_engine_map_from_engine, what `atdrive engine-map` writes), it
 * reproduces the mean-value engine's steady torque and fuel exactly at the map nodes and
 * within the interpolation error stated below between them; its torque lag, fuel cut, idle
 * control and rev limiter follow the mean-value engine's ECU rules (the same hysteresis); the
 * files are read back to the same doubles, and bad files get a message with file, line and
 * value. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "atdrive/context.h"
#include "atdrive/engine.h"
#include "atdrive/io.h"
#include "atdrive/scenario.h"
#include "atdrive/status.h"
#include "core/params_internal.h"
#include "test_util.h"

static atd_engine mv;
static atd_engine me;
static atd_engine_map map;

static void build(void)
{
    atd_engine_params p;
    atd_engine_params_default(&p);
    ATD_CHECK_STATUS(atd_engine_init(NULL, &mv, &p), ATD_OK);
    ATD_CHECK_STATUS(atd_engine_map_from_engine(NULL, &mv, 500.0, 6500.0, 25, &map), ATD_OK);
    ATD_CHECK_STATUS(atd_engine_init_map(NULL, &me, &p, &map), ATD_OK);
    ATD_CHECK(me.map == &map);
}

typedef struct steady {
    double torque, fuel;
} steady;

static steady at(const atd_engine *e, double alpha, double w, int cut, double valve)
{
    double x[ATD_ENG_NX];
    atd_engine_out o;
    int rc = atd_engine_steady_at_speed(NULL, e, alpha, w, cut, valve, x, &o);
    ATD_CHECK_STATUS(rc, ATD_OK);
    return (steady){o.torque_Nm, o.injected_fuel_kg_s};
}

/* At every node of the throttle map (25 speeds x 24 throttles) the torque and the fuel are
 * the mean-value engine's to the last bit; full load and motoring at the curve's nodes too. */
static void test_nodes_exact(void)
{
    int exact = 1;
    for (size_t r = 0; r < map.throttle.n_speeds; r++) {
        double w = map.throttle.speed_rad_s[r];
        for (size_t k = map.throttle.row_start[r]; k < map.throttle.row_start[r + 1]; k++) {
            steady a = at(&mv, map.throttle.y[k], w, 0, 0.0);
            steady b = at(&me, map.throttle.y[k], w, 0, 0.0);
            exact &= a.torque == b.torque && a.fuel == b.fuel;
        }
        steady mot_mv = at(&mv, 0.0, w, 1, mv.p.dashpot_valve);
        steady mot_me = at(&me, 0.0, w, 1, mv.p.dashpot_valve);
        exact &= mot_mv.torque == mot_me.torque && mot_me.fuel == 0.0;
        exact &= at(&mv, 90.0, w, 0, 0.0).torque == atd_engine_map_full_load(&map, w);
    }
    ATD_CHECK(exact);
}

/* Between the nodes (mid-throttle at each speed, mid-speed at each throttle) the linear
 * interpolation errs by at most 3.2 N m in torque (measured 3.16, at 625 rpm where the
 * full-load curve bends), 3.8 % in fuel from 10 N m of brake torque on, and up to 17 % at a
 * nearly closed throttle at speed (negative brake torque): there the fuel is set by the
 * choked throttle and barely depends on the torque, the map's axis. */
static void test_between_nodes(void)
{
    double max_dt = 0.0;
    double max_df = 0.0;
    double max_df_open = 0.0; /* from 10 N m of brake torque on */
    const atd_engine_table *t = &map.throttle;
    for (size_t r = 0; r + 1 < t->n_speeds; r++) {
        for (size_t k = t->row_start[r]; k + 1 < t->row_start[r + 1]; k++) {
            double w_mid = 0.5 * (t->speed_rad_s[r] + t->speed_rad_s[r + 1]);
            double a_mid = 0.5 * (t->y[k] + t->y[k + 1]);
            const double pts[2][2] = {{t->speed_rad_s[r], a_mid}, {w_mid, t->y[k]}};
            for (int q = 0; q < 2; q++) {
                steady a = at(&mv, pts[q][1], pts[q][0], 0, 0.0);
                steady b = at(&me, pts[q][1], pts[q][0], 0, 0.0);
                max_dt = fmax(max_dt, fabs(a.torque - b.torque));
                double df = fabs(b.fuel / a.fuel - 1.0);
                max_df = fmax(max_df, df);
                if (a.torque >= 10.0) {
                    max_df_open = fmax(max_df_open, df);
                }
            }
        }
    }
    printf("between nodes: max |torque error| %.4g N m, max |fuel error| %.4g %% (%.4g %% from "
           "10 N m on)\n",
           max_dt, 100.0 * max_df, 100.0 * max_df_open);
    ATD_CHECK(max_dt < 3.2);
    ATD_CHECK(max_df < 0.175);
    ATD_CHECK(max_df_open < 0.038);
}

/* Idle: the valve that holds the load, the PI linear there, the lagged torque at the load. */
static void test_idle(void)
{
    double x[ATD_ENG_NX];
    atd_engine_modes m;
    ATD_CHECK_STATUS(atd_engine_idle_steady(NULL, &me, 15.0, x, &m), ATD_OK);
    ATD_CHECK_CLOSE(x[ATD_ENG_X_FUEL_LAG], 15.0, 1e-12, 1e-12);
    ATD_CHECK(m.isc == ATD_ISC_LINEAR && m.throttle_closed && !m.fuel_cut);
    double dx[ATD_ENG_NX];
    atd_engine_out o;
    atd_engine_derivatives(&me, &m, 0.0, me.p.idle_speed_rad_s, x, dx, &o);
    ATD_CHECK_CLOSE(dx[ATD_ENG_X_FUEL_LAG], 0.0, 0.0, 1e-9);
    ATD_CHECK_CLOSE(dx[ATD_ENG_X_ISC_INTEGRATOR], 0.0, 0.0, 1e-12);
    ATD_CHECK(dx[ATD_ENG_X_MANIFOLD_PRESSURE] == 0.0 && dx[ATD_ENG_X_FILM_MASS] == 0.0);
    /* The idle fuel within 5 % of the mean-value engine's at the same load. */
    double xm[ATD_ENG_NX];
    atd_engine_modes mm;
    ATD_CHECK_STATUS(atd_engine_idle_steady(NULL, &mv, 15.0, xm, &mm), ATD_OK);
    atd_engine_out om;
    atd_engine_derivatives(&mv, &mm, 0.0, mv.p.idle_speed_rad_s, xm, NULL, &om);
    printf("idle at 15 N m: fuel %.6g g/s (map) against %.6g g/s (mean-value)\n",
           1e3 * o.injected_fuel_kg_s, 1e3 * om.injected_fuel_kg_s);
    ATD_CHECK_CLOSE(o.injected_fuel_kg_s, om.injected_fuel_kg_s, 0.05, 0.0);
    /* A load beyond the open valve: no steady state. */
    ATD_CHECK_STATUS(atd_engine_idle_steady(NULL, &me, 500.0, x, &m), ATD_ERR_NO_STEADY_STATE);
}

/* The ECU rules, the mean-value engine's: the closed-throttle hysteresis (closed below 1 deg,
 * open again only above it, closed again only below 0.5 deg), the fuel cut on at 1500 rpm
 * and off at 1200 rpm with the dash-pot preset, the rev limiter; the map engine never
 * misfires. In the cut the demand is the motoring torque and no fuel flows. */
static void test_ecu(void)
{
    double x[ATD_ENG_NX] = {0.0, 0.0, 50.0, 0.2, 0.0};
    atd_engine_modes m = {0, 0, ATD_ISC_FROZEN, 0, 0};
    double w = 2000.0 * ATD_RPM;
    atd_engine_update_modes(&me, &m, 0.7, w, x);
    ATD_CHECK(!m.throttle_closed); /* 0.7 deg: still open (hysteresis) */
    atd_engine_update_modes(&me, &m, 0.4, w, x);
    ATD_CHECK(m.throttle_closed && m.fuel_cut && m.isc == ATD_ISC_DASHPOT);
    ATD_CHECK(x[ATD_ENG_X_ISC_INTEGRATOR] == me.p.dashpot_valve);
    double dx[ATD_ENG_NX];
    atd_engine_out o;
    atd_engine_derivatives(&me, &m, 0.4, w, x, dx, &o);
    ATD_CHECK(o.injected_fuel_kg_s == 0.0 && dx[ATD_ENG_X_FUEL_USED] == 0.0);
    ATD_CHECK_CLOSE(dx[ATD_ENG_X_FUEL_LAG],
                    (atd_engine_map_motoring(&map, w) - 50.0) / map.torque_lag_s, 1e-14, 0.0);
    ATD_CHECK(o.torque_Nm == 50.0); /* the torque lags */
    atd_engine_update_modes(&me, &m, 0.7, 1300.0 * ATD_RPM, x);
    ATD_CHECK(m.throttle_closed && m.fuel_cut); /* inside both bands */
    atd_engine_update_modes(&me, &m, 0.7, 1200.0 * ATD_RPM, x);
    ATD_CHECK(m.throttle_closed && !m.fuel_cut && !m.misfire);
    atd_engine_update_modes(&me, &m, 1.0, 1200.0 * ATD_RPM, x);
    ATD_CHECK(!m.throttle_closed && m.isc == ATD_ISC_FROZEN);
    double g[ATD_ENG_NG];
    atd_engine_indicators(&me, &m, 30.0, 6600.0 * ATD_RPM, x, g);
    ATD_CHECK(g[ATD_ENG_G_REV_LIMIT] < 0.0 && g[ATD_ENG_G_MISFIRE] > 0.0);
    atd_engine_update_modes(&me, &m, 30.0, 6600.0 * ATD_RPM, x);
    ATD_CHECK(m.rev_cut);
    atd_engine_derivatives(&me, &m, 30.0, 6600.0 * ATD_RPM, x, dx, &o);
    ATD_CHECK(o.injected_fuel_kg_s == 0.0);
    /* Fired at part throttle: fuel from the map at the demand, torque towards it. */
    m = (atd_engine_modes){0, 0, ATD_ISC_FROZEN, 0, 0};
    x[ATD_ENG_X_ISC_INTEGRATOR] = 0.0;
    atd_engine_derivatives(&me, &m, 20.0, w, x, dx, &o);
    double demand = atd_engine_table_eval(&map.throttle, w, 20.0);
    ATD_CHECK_CLOSE(dx[ATD_ENG_X_FUEL_LAG], (demand - 50.0) / map.torque_lag_s, 1e-14, 0.0);
    ATD_CHECK(o.injected_fuel_kg_s == atd_engine_table_eval(&map.fuel, w, demand));
}

/* ---- files ---------------------------------------------------------------------------- */

static char dir[64];

static void write_file(const char *name, const char *text)
{
    char path[256];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE *f = fopen(path, "w");
    ATD_CHECK(f != NULL);
    if (f != NULL) {
        ATD_CHECK(fputs(text, f) >= 0);
        ATD_CHECK(fclose(f) == 0);
    }
}

static const char *const good_vfld = "engine speed [rpm],full load torque [Nm],motoring torque [Nm]\n"
                                     "800,100,-20\n3000,150,-30\n6000,120,-50\n";
static const char *const good_vmap = "c VECTO-style comment\n"
                                     "engine speed [rpm], torque [Nm], fuel consumption [g/h]\n"
                                     "800,-20,500\n800,100,3000\n"
                                     "3000,-30,900\n3000,150,12000\n"
                                     "6000,-50,2000\n6000,150,25000\n";
static const char *const good_thr = "engine speed [rpm],throttle [deg],torque [Nm]\n"
                                    "800,0,10\n800,90,100\n6000,0,-30\n6000,90,120\n";

/* A scenario with the engine from the three files; NULL (message in ctx) when refused. */
static atd_scenario *load(atd_ctx *ctx, const char *vfld, const char *vmap, const char *thr,
                          const char *extra)
{
    write_file("e.vfld", vfld);
    write_file("e.vmap", vmap);
    write_file("t.csv", thr);
    char cfg[1024];
    snprintf(cfg, sizeof cfg,
             "name = \"m\";\nkind = \"driveline\";\nduration_s = 1.0;\n"
             "engine = {\n  model = \"map\";\n  full_load = \"e.vfld\";\n"
             "  fuel_map = \"e.vmap\";\n  throttle_map = \"t.csv\";\n%s};\n"
             "driveline = {\n  start = \"idle_drive\";\n  throttle_deg = 0.0;\n};\n",
             extra);
    write_file("s.cfg", cfg);
    char path[256];
    snprintf(path, sizeof path, "%s/s.cfg", dir);
    return atd_scenario_load(ctx, path);
}

static void expect_refused(const char *vfld, const char *vmap, const char *thr,
                           const char *extra, const char *needle1, const char *needle2)
{
    atd_ctx *ctx = atd_ctx_create();
    atd_scenario *s = load(ctx, vfld, vmap, thr, extra);
    ATD_CHECK(s == NULL);
    const char *msg = atd_ctx_message(ctx);
    int ok = atd_test_contains(msg, needle1) && atd_test_contains(msg, needle2);
    if (!ok) {
        fprintf(stderr, "message: %s\n(expected '%s' and '%s')\n", msg, needle1, needle2);
    }
    ATD_CHECK(ok);
    atd_scenario_destroy(s);
    atd_ctx_destroy(ctx);
}

static void test_file_round_trip(void);

static void test_files(void)
{
    snprintf(dir, sizeof dir, "/tmp/atd_emap_XXXXXX");
    if (mkdtemp(dir) == NULL) {
        ATD_CHECK(0);
        return;
    }
    atd_ctx *ctx = atd_ctx_create();
    atd_scenario *s = load(ctx, good_vfld, good_vmap, good_thr, "  torque_lag_s = 0.2;\n");
    ATD_CHECK(s != NULL);
    if (s == NULL) {
        fprintf(stderr, "%s\n", atd_ctx_message(ctx));
    } else {
        const atd_engine_map *m = &s->engine_map;
        ATD_CHECK(m->model == ATD_ENGINE_MAP && m->n_full_load == 3 && m->fuel.n_speeds == 3);
        ATD_CHECK(m->torque_lag_s == 0.2);
        ATD_CHECK(m->fl_speed_rad_s[1] == 3000.0 * ATD_RPM);
        ATD_CHECK_CLOSE(m->fuel.z[1], 3000.0 / 3.6e6, 1e-15, 0.0);
        /* Linear in torque within a row, then in speed: (800 rpm, 40 N m) = 1750 g/h. */
        ATD_CHECK_CLOSE(atd_engine_table_eval(&m->fuel, 800.0 * ATD_RPM, 40.0) * 3.6e6, 1750.0,
                        1e-12, 0.0);
        ATD_CHECK_CLOSE(atd_engine_map_full_load(m, 1900.0 * ATD_RPM), 125.0, 1e-12, 0.0);
        ATD_CHECK_STATUS(atd_scenario_validate(ctx, s), ATD_OK);
    }
    atd_scenario_destroy(s);
    atd_ctx_destroy(ctx);

    expect_refused("engine speed [rpm],full load torque [Nm],motoring torque [Nm]\n"
                   "800,100,-20\n800,150,-30\n",
                   good_vmap, good_thr, "", "e.vfld:3", "does not increase");
    expect_refused(good_vfld,
                   "engine speed [rpm],torque [Nm],fuel consumption [g/h]\n800,-20,-1\n",
                   good_thr, "", "e.vmap:2", "fuel consumption -1");
    expect_refused(good_vfld,
                   "engine speed [rpm],torque [Nm],fuel consumption [g/h]\n"
                   "800,-20,500\n800,90,3000\n3000,-30,900\n3000,150,12000\n"
                   "6000,-50,2000\n6000,150,25000\n",
                   good_thr, "", "s.cfg:5", "must cover");
    expect_refused(good_vfld, "engine speed,torque [Nm],fuel consumption [g/h]\n", good_thr, "",
                   "e.vmap:1", "expected engine speed [rpm]");
    expect_refused(good_vfld, good_vmap,
                   "engine speed [rpm],throttle [deg],torque [Nm]\n800,0,-5\n800,95,100\n", "",
                   "t.csv:3", "throttle 95");
    expect_refused(good_vfld, good_vmap,
                   "engine speed [rpm],throttle [deg],torque [Nm]\n800,0,nan\n", "",
                   "t.csv:2", "not a finite number");
    expect_refused(good_vfld, good_vmap, good_thr, "  torque_lag_s = 0.0;\n", "torque_lag_s",
                   "s.cfg:");
    test_file_round_trip();
    const char *const files[] = {"e.vfld", "e.vmap", "t.csv", "s.cfg"};
    for (size_t i = 0; i < sizeof files / sizeof files[0]; i++) {
        char path[256];
        snprintf(path, sizeof path, "%s/%s", dir, files[i]);
        remove(path);
    }
    remove(dir);
}

/* The map written as `atdrive engine-map` writes it (speeds in rpm to 15 digits, the rest to
 * 17) reads back as the same doubles: the engine from the files is the mean-value engine's at
 * every node, to the last bit. */
static void put_table(FILE *f, const atd_engine_table *t, const char *header, double z_scale)
{
    fprintf(f, "%s\n", header);
    for (size_t r = 0; r < t->n_speeds; r++) {
        for (size_t k = t->row_start[r]; k < t->row_start[r + 1]; k++) {
            fprintf(f, "%.15g,%.17g,%.17g\n", t->speed_rad_s[r] / ATD_RPM, t->y[k],
                    t->z[k] * z_scale);
        }
    }
}

static int same_values(const double *a, const double *b, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        if (a[i] != b[i]) {
            return 0;
        }
    }
    return 1;
}

static void test_file_round_trip(void)
{
    char path[256];
    snprintf(path, sizeof path, "%s/e.vfld", dir);
    FILE *f = fopen(path, "w");
    ATD_CHECK(f != NULL);
    if (f == NULL) {
        return;
    }
    fprintf(f, "engine speed [rpm],full load torque [Nm],motoring torque [Nm]\n");
    for (size_t i = 0; i < map.n_full_load; i++) {
        fprintf(f, "%.15g,%.17g,%.17g\n", map.fl_speed_rad_s[i] / ATD_RPM, map.fl_torque_Nm[i],
                map.fl_motoring_Nm[i]);
    }
    ATD_CHECK(fclose(f) == 0);
    snprintf(path, sizeof path, "%s/e.vmap", dir);
    f = fopen(path, "w");
    ATD_CHECK(f != NULL);
    if (f == NULL) {
        return;
    }
    put_table(f, &map.fuel, "engine speed [rpm],torque [Nm],fuel consumption [g/h]", 3.6e6);
    ATD_CHECK(fclose(f) == 0);
    snprintf(path, sizeof path, "%s/t.csv", dir);
    f = fopen(path, "w");
    ATD_CHECK(f != NULL);
    if (f == NULL) {
        return;
    }
    put_table(f, &map.throttle, "engine speed [rpm],throttle [deg],torque [Nm]", 1.0);
    ATD_CHECK(fclose(f) == 0);
    char cfg[512];
    snprintf(cfg, sizeof cfg,
             "name = \"m\";\nkind = \"driveline\";\nduration_s = 1.0;\n"
             "engine = {\n  model = \"map\";\n  full_load = \"e.vfld\";\n"
             "  fuel_map = \"e.vmap\";\n  throttle_map = \"t.csv\";\n"
             "  idle_torque_range_Nm = %.17g;\n};\n"
             "driveline = {\n  start = \"idle_drive\";\n  throttle_deg = 0.0;\n};\n",
             map.idle_torque_range_Nm);
    write_file("s.cfg", cfg);
    snprintf(path, sizeof path, "%s/s.cfg", dir);
    atd_ctx *ctx = atd_ctx_create();
    atd_scenario *s = atd_scenario_load(ctx, path);
    ATD_CHECK(s != NULL);
    if (s == NULL) {
        fprintf(stderr, "%s\n", atd_ctx_message(ctx));
        atd_ctx_destroy(ctx);
        return;
    }
    const atd_engine_map *m = &s->engine_map;
    size_t nf = map.fuel.row_start[map.fuel.n_speeds];
    size_t nt = map.throttle.row_start[map.throttle.n_speeds];
    int same = m->n_full_load == map.n_full_load && m->fuel.n_speeds == map.fuel.n_speeds &&
               m->throttle.n_speeds == map.throttle.n_speeds &&
               m->fuel.row_start[m->fuel.n_speeds] == nf &&
               m->throttle.row_start[m->throttle.n_speeds] == nt;
    if (same) {
        same = same_values(m->fl_speed_rad_s, map.fl_speed_rad_s, map.n_full_load) &&
               same_values(m->fl_torque_Nm, map.fl_torque_Nm, map.n_full_load) &&
               same_values(m->fl_motoring_Nm, map.fl_motoring_Nm, map.n_full_load) &&
               same_values(m->throttle.speed_rad_s, map.throttle.speed_rad_s,
                           map.throttle.n_speeds) &&
               same_values(m->throttle.y, map.throttle.y, nt) &&
               same_values(m->throttle.z, map.throttle.z, nt) &&
               same_values(m->fuel.y, map.fuel.y, nf);
    }
    ATD_CHECK(same);
    /* The fuel in g/h and back: within a unit of round-off, not always the same double. */
    double max_rel = 0.0;
    for (size_t k = 0; same && k < nf; k++) {
        max_rel = fmax(max_rel, fabs(m->fuel.z[k] / map.fuel.z[k] - 1.0));
    }
    ATD_CHECK(max_rel <= 4.0 * 2.220446049250313e-16);
    atd_engine ef;
    ATD_CHECK_STATUS(atd_engine_init_map(ctx, &ef, &s->engine, m), ATD_OK);
    int exact = 1;
    for (size_t r = 0; r < m->throttle.n_speeds; r++) {
        for (size_t k = m->throttle.row_start[r]; k < m->throttle.row_start[r + 1]; k++) {
            exact &= at(&ef, m->throttle.y[k], m->throttle.speed_rad_s[r], 0, 0.0).torque ==
                     at(&mv, map.throttle.y[k], map.throttle.speed_rad_s[r], 0, 0.0).torque;
        }
    }
    ATD_CHECK(exact);
    atd_scenario_destroy(s);
    atd_ctx_destroy(ctx);
}

int main(void)
{
    build();
    test_nodes_exact();
    test_between_nodes();
    test_idle();
    test_ecu();
    test_files();
    ATD_TEST_END();
}
