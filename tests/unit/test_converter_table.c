/* The table converter (docs/model.md section 1b, include/atdrive/converter_table.h): at its
 * rows it gives the table exactly (and the dynamic model's steady point the table was made
 * from), linearly between them; in the paper's driveline runs the converter torques of every
 * row are the table's at the row's speeds (without lag), the energy audit closes with and
 * without lag, the lock-up clutch locks it (SR exactly 1; also in the clutch's hard cases of
 * tests/scenarios), engine braking runs on the coast rows; a bad table file or converter group
 * is refused with file, line and value. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "atdrive/assembly.h"
#include "atdrive/converter.h"
#include "atdrive/converter_table.h"
#include "atdrive/io.h"
#include "atdrive/scenario.h"
#include "atdrive/status.h"
#include "test_rows.h"
#include "test_util.h"

#define RPM (3.14159265358979323846 / 30.0)

/* The dynamic CR-V converter's steady characteristic at 2000 rpm on SR 0..2 in steps of
 * 0.05, as a table: K* = T_p/w_p^2 and TR (1 where no torque is transmitted). */
static void crv_table(atd_converter_table *t)
{
    atd_converter tc;
    atd_converter_params p;
    atd_converter_params_default(&p);
    ATD_CHECK_STATUS(atd_converter_init(NULL, &tc, &p), ATD_OK);
    double wp = 2000.0 * RPM;
    t->n = 41;
    for (size_t i = 0; i < t->n; i++) {
        double sr = 0.05 * (double)i;
        atd_converter_steady_point pt;
        ATD_CHECK_STATUS(atd_converter_steady(&tc, wp, sr * wp, &pt), ATD_OK);
        t->speed_ratio[i] = sr;
        t->torque_coeff[i] = pt.pump_torque_Nm / (wp * wp);
        t->torque_ratio[i] = isnan(pt.torque_ratio) ? 1.0 : pt.torque_ratio;
    }
}

static void test_nodes(void)
{
    static atd_converter_table t;
    crv_table(&t);
    ATD_CHECK_STATUS(atd_converter_table_check(NULL, &t, NULL), ATD_OK);
    atd_converter tc;
    atd_converter_params p;
    atd_converter_params_default(&p);
    ATD_CHECK_STATUS(atd_converter_init(NULL, &tc, &p), ATD_OK);
    double worst = 0.0;
    for (size_t i = 0; i < t.n; i++) {
        /* At every row, at two pump speeds: the table's torques, which are the dynamic
         * model's steady ones (it is homogeneous of degree 2 in speed). */
        for (int k = 0; k < 2; k++) {
            double wp = (k == 0 ? 2000.0 : 1371.0) * RPM;
            double tp, tt;
            atd_converter_table_eval(&t, wp, t.speed_ratio[i] * wp, &tp, &tt);
            double want = t.torque_coeff[i] * wp * wp;
            ATD_CHECK_CLOSE(tp, want, 1e-12, 1e-12);
            ATD_CHECK_CLOSE(tt, t.torque_ratio[i] * want, 1e-12, 1e-12);
            atd_converter_steady_point pt;
            ATD_CHECK_STATUS(atd_converter_steady(&tc, wp, t.speed_ratio[i] * wp, &pt), ATD_OK);
            ATD_CHECK_CLOSE(tp, pt.pump_torque_Nm, 1e-11, 1e-9);
            ATD_CHECK_CLOSE(tt, -pt.turbine_torque_Nm, 1e-11, 1e-9);
            worst = fmax(worst, fabs(tp - pt.pump_torque_Nm));
        }
    }
    printf("table rows against the dynamic model's steady points: largest pump torque "
           "difference %.3g N m\n", worst);
    /* Exactly at a row given as w_t/w_p (no rounding of the speed ratio): exact. */
    double tp, tt;
    atd_converter_table_eval(&t, 100.0, 50.0, &tp, &tt);
    ATD_CHECK(tp == t.torque_coeff[10] * 100.0 * 100.0);
    /* Linear between rows, in K* and in TR. */
    double wp = 150.0, sr = 0.3 + 0.0123;
    atd_converter_table_eval(&t, wp, sr * wp, &tp, &tt);
    double f = (sr - 0.3) / 0.05;
    double c = t.torque_coeff[6] + f * (t.torque_coeff[7] - t.torque_coeff[6]);
    double tr = t.torque_ratio[6] + f * (t.torque_ratio[7] - t.torque_ratio[6]);
    ATD_CHECK_CLOSE(tp, c * wp * wp, 1e-12, 0.0);
    ATD_CHECK_CLOSE(tt / tp, tr, 1e-12, 0.0);
    /* Beyond the ends: the end rows' values; at rest: nothing. */
    atd_converter_table_eval(&t, 100.0, -30.0, &tp, &tt);
    ATD_CHECK(tp == t.torque_coeff[0] * 100.0 * 100.0);
    atd_converter_table_eval(&t, 100.0, 350.0, &tp, &tt);
    ATD_CHECK(tp == t.torque_coeff[40] * 100.0 * 100.0 && tp < 0.0 && tt < 0.0);
    atd_converter_table_eval(&t, 0.0, 10.0, &tp, &tt);
    ATD_CHECK(tp == 0.0 && tt == 0.0);
    /* Coast: the pump is driven (T_p < 0) and the loss T_p w_p (1 - SR TR) >= 0. */
    atd_converter_table_eval(&t, 100.0, 130.0, &tp, &tt);
    ATD_CHECK(tp < 0.0 && tp * 100.0 - tt * 130.0 > 0.0);
}

/* A paper scenario with the table converter of crv_table and lag lag_s. */
static atd_scenario *table_scenario(atd_ctx *ctx, const char *file, double lag_s)
{
    atd_scenario *s = rows_load(ctx, file);
    if (s != NULL) {
        s->converter_model.kind = ATD_CONVERTER_TABLE;
        s->converter_model.lag_s = lag_s;
        crv_table(&s->converter_model.table);
    }
    return s;
}

static void test_runs(atd_ctx *ctx)
{
    static const char *const files[] = {"fig07_accel_lockup.cfg", "fig07_accel_no_lockup.cfg",
                                        "fig11_engine_braking.cfg", "fig11_neutral_coast.cfg"};
    for (size_t f = 0; f < 4; f++) {
        for (int lag = 0; lag < 2; lag++) {
            atd_scenario *s = table_scenario(ctx, files[f], lag ? 0.08 : 0.0);
            ATD_CHECK(s != NULL);
            if (s == NULL) {
                continue;
            }
            ATD_CHECK_STATUS(atd_scenario_validate(ctx, s), ATD_OK);
            rows r = {.skind = ATD_SCENARIO_DRIVELINE};
            atd_run_result res;
            int rc = atd_run_scenario(ctx, s, rows_collect, &r, &res);
            ATD_CHECK_STATUS(rc, ATD_OK);
            if (rc != ATD_OK) {
                fprintf(stderr, "%s\n", atd_ctx_message(ctx));
            }
            double rel = fabs(res.audit.residual_J) / atd_audit_scale(&res.audit);
            printf("%s, table converter, lag %g s: engine work %.6g J, fluid loss %.6g J, "
                   "residual %.3g (relative)\n",
                   files[f], s->converter_model.lag_s, res.audit.input_J,
                   res.audit.terms[1].value_J, rel);
            ATD_CHECK(rel <= 1e-6);
            int locked = 0, coast = 0;
            double worst = 0.0;
            for (size_t i = 0; i < r.n; i++) {
                double wp = rows_at(&r, i, "engine_speed_rad_s");
                double wt = rows_at(&r, i, "turbine_speed_rad_s");
                double tc = rows_at(&r, i, "lockup_torque_Nm");
                double tp = rows_at(&r, i, "pump_torque_Nm") - tc;
                double tt = rows_at(&r, i, "turbine_torque_Nm") - tc;
                ATD_CHECK(rows_at(&r, i, "flow_m3_s") == 0.0);
                ATD_CHECK(rows_at(&r, i, "stator_speed_rad_s") == 0.0);
                if (!lag) {
                    double ep, et;
                    atd_converter_table_eval(&s->converter_model.table, wp, wt, &ep, &et);
                    worst = fmax(worst, fmax(fabs(tp - ep), fabs(tt - et)));
                }
                if (rows_at(&r, i, "lockup_state") == 2.0) {
                    locked++;
                    ATD_CHECK(wt == wp);
                }
                if (tp < 0.0 && wt > wp) {
                    coast++;
                }
            }
            if (!lag) {
                /* The rows' converter torques are the table's at the rows' speeds. */
                ATD_CHECK(worst <= 1e-9);
            }
            if (f == 0) {
                /* Lock-up in 3rd and 4th: locked for most of the second half. */
                ATD_CHECK(locked > 1000);
                ATD_CHECK(res.audit.terms[2].value_J > 0.0);
            } else {
                ATD_CHECK(locked == 0);
            }
            if (f == 2) {
                /* Engine braking on the coast rows: pump torque < 0 at SR > 1. */
                ATD_CHECK(coast > 500);
            }
            rows_free(&r);
            atd_scenario_destroy(s);
        }
    }
}

/* The lock-up clutch's hard cases with the table converter: a weak clutch that breaks away
 * and locks again, a clutch that slips while coasting, a neutral rev-up, braking while
 * locked (tests/scenarios/regress_*.cfg, found with the dynamic converter), with and without
 * a lag: each run reaches its end with its audit closed, SR exactly 1 while locked and a slip
 * loss that never falls. */
static void test_lockup_cases(atd_ctx *ctx)
{
    static const char *const files[] = {"regress_breakaway_driveline.cfg",
                                        "regress_slip_coast.cfg", "regress_neutral_revup.cfg",
                                        "regress_brake_locked.cfg"};
    for (size_t f = 0; f < 4; f++) {
        for (int lag = 0; lag < 2; lag++) {
            char path[1024];
            snprintf(path, sizeof path, "%s/tests/scenarios/%s", ATD_SOURCE_DIR, files[f]);
            atd_scenario *s = atd_scenario_load(ctx, path);
            ATD_CHECK(s != NULL);
            if (s == NULL) {
                fprintf(stderr, "%s\n", atd_ctx_message(ctx));
                continue;
            }
            s->converter_model.kind = ATD_CONVERTER_TABLE;
            s->converter_model.lag_s = lag ? 0.05 : 0.0;
            crv_table(&s->converter_model.table);
            rows r = {.skind = ATD_SCENARIO_DRIVELINE};
            atd_run_result res;
            int rc = atd_run_scenario(ctx, s, rows_collect, &r, &res);
            ATD_CHECK_STATUS(rc, ATD_OK);
            if (rc != ATD_OK) {
                fprintf(stderr, "%s: %s\n", files[f], atd_ctx_message(ctx));
            }
            double rel = fabs(res.audit.residual_J) / atd_audit_scale(&res.audit);
            int locked = 0, slip_falls = 0;
            double slip_prev = 0.0;
            for (size_t i = 0; i < r.n; i++) {
                if (rows_at(&r, i, "lockup_state") == 2.0) {
                    locked++;
                    ATD_CHECK(rows_at(&r, i, "speed_ratio") == 1.0);
                }
                double slip = rows_at(&r, i, "slip_loss_J");
                slip_falls += slip < slip_prev - 1e-9;
                slip_prev = slip;
            }
            printf("%s, table converter, lag %g s: t_end %g s, %d rows locked, residual %.3g\n",
                   files[f], s->converter_model.lag_s, res.t_end_s, locked, rel);
            ATD_CHECK(rel <= 1e-5);
            ATD_CHECK(slip_falls == 0);
            ATD_CHECK(res.t_end_s == s->t_start_s + s->duration_s);
            rows_free(&r);
            atd_scenario_destroy(s);
        }
    }
}

/* The rig (paper Fig. 3) with the table converter: the stall start at the table's K*(0), the
 * lock-up at SR 0.90 with SR exactly 1 once locked and no torque-ratio dip (the table has no
 * flow to accelerate), the audit closed; with and without a lag. */
static void test_rig(atd_ctx *ctx)
{
    for (int lag = 0; lag < 2; lag++) {
        atd_scenario *s = rows_load(ctx, "fig04_rig_lockup.cfg");
        ATD_CHECK(s != NULL);
        if (s == NULL) {
            continue;
        }
        s->converter_model.kind = ATD_CONVERTER_TABLE;
        s->converter_model.lag_s = lag ? 0.05 : 0.0;
        crv_table(&s->converter_model.table);
        ATD_CHECK_STATUS(atd_scenario_validate(ctx, s), ATD_OK);
        rows r = {.skind = ATD_SCENARIO_RIG};
        atd_run_result res;
        ATD_CHECK_STATUS(atd_run_scenario(ctx, s, rows_collect, &r, &res), ATD_OK);
        double rel = fabs(res.audit.residual_J) / atd_audit_scale(&res.audit);
        printf("fig04_rig_lockup, table converter, lag %g s: residual %.3g\n",
               s->converter_model.lag_s, rel);
        ATD_CHECK(rel <= 1e-6);
        /* Stall at 50 N m: w_p = sqrt(50/K*(0)), the turbine held. */
        ATD_CHECK_CLOSE(rows_at(&r, 0, "pump_speed_rad_s"),
                        sqrt(50.0 / s->converter_model.table.torque_coeff[0]), 1e-12, 0.0);
        ATD_CHECK(rows_at(&r, 0, "turbine_held") == 1.0);
        int locked = 0;
        double min_tr = 2.0;
        for (size_t i = 0; i < r.n; i++) {
            ATD_CHECK(rows_at(&r, i, "flow_m3_s") == 0.0);
            if (rows_at(&r, i, "lockup_state") == 2.0) {
                locked++;
                ATD_CHECK(rows_at(&r, i, "speed_ratio") == 1.0);
                ATD_CHECK(rows_at(&r, i, "shaft_efficiency") == 1.0);
            }
            if (rows_at(&r, i, "lockup_state") >= 1.0) {
                min_tr = fmin(min_tr, rows_at(&r, i, "torque_ratio"));
            }
        }
        ATD_CHECK(locked > 1000);
        ATD_CHECK(min_tr > 0.99);
        rows_free(&r);
        atd_scenario_destroy(s);
    }
}

static void write_file(const char *path, const char *text)
{
    FILE *f = fopen(path, "w");
    ATD_CHECK(f != NULL);
    if (f != NULL) {
        ATD_CHECK(fputs(text, f) >= 0);
        ATD_CHECK(fclose(f) == 0);
    }
}

/* A table file that loads, and one that is refused with each of the words in want. */
static void expect_load(atd_ctx *ctx, const char *name, const char *text, int status,
                        const char *want1, const char *want2)
{
    char path[512];
    snprintf(path, sizeof path, "%s/tct_%s.csv", ATD_BINARY_DIR, name);
    write_file(path, text);
    static atd_converter_table t;
    t.n = 7;
    int rc = atd_converter_table_load(ctx, path, &t);
    ATD_CHECK_STATUS(rc, status);
    if (status != ATD_OK) {
        const char *msg = atd_ctx_message(ctx);
        printf("%s: %s\n", name, msg);
        ATD_CHECK(atd_test_contains(msg, path));
        ATD_CHECK(want1 == NULL || atd_test_contains(msg, want1));
        ATD_CHECK(want2 == NULL || atd_test_contains(msg, want2));
        ATD_CHECK(t.n == 7); /* unchanged */
    }
}

#define HEAD_K "speed_ratio,torque_ratio,capacity_factor_rpm_sqrtNm\n"

static void test_files(atd_ctx *ctx)
{
    /* K in rpm: drive rows positive, empty K where no torque, coast rows negative. */
    char path[512];
    snprintf(path, sizeof path, "%s/tct_good.csv", ATD_BINARY_DIR);
    write_file(path, "# a measured characteristic\n" HEAD_K "0,2.0,144.4\n0.5,1.5,150\n"
                     "0.9,1.0,200\n1.0,,\n1.2,1.0,300\n");
    static atd_converter_table t;
    ATD_CHECK_STATUS(atd_converter_table_load(ctx, path, &t), ATD_OK);
    ATD_CHECK(t.n == 5);
    double k0 = 144.4 * RPM;
    ATD_CHECK_CLOSE(t.torque_coeff[0], 1.0 / (k0 * k0), 1e-15, 0.0);
    ATD_CHECK(t.torque_coeff[3] == 0.0 && t.torque_ratio[3] == 1.0);
    ATD_CHECK(t.torque_coeff[4] < 0.0);
    /* The map export loads as it is, its signed coefficient used. */
    expect_load(ctx, "export",
                "speed_ratio,torque_ratio,capacity_factor_rad_s_sqrtNm,capacity_factor_rpm_sqrtNm,"
                "torque_coefficient_Nm_s2_rad2,efficiency,pump_torque_at_1000rpm_Nm,flow_mode,"
                "stator_held\n0,1.8,18.4,176,0.0029,0,32.2,1,1\n1,,,,0,,0,0,0\n"
                "1.5,1,20,190,-0.0025,0.66,-27,-1,0\n",
                ATD_OK, NULL, NULL);
    expect_load(ctx, "order", HEAD_K "0,2,144\n0.6,1.5,150\n0.5,1.4,151\n1,1,300\n",
                ATD_ERR_RANGE, ":4:", "increase strictly");
    expect_load(ctx, "duplicate", HEAD_K "0,2,144\n0.5,1.5,150\n0.5,1.4,151\n1,1,300\n",
                ATD_ERR_RANGE, ":4:", "repeats");
    expect_load(ctx, "k_zero", HEAD_K "0,2,144\n0.5,1.5,0\n1,1,300\n", ATD_ERR_RANGE, ":3:",
                "> 0");
    expect_load(ctx, "k_unit", HEAD_K "0,2,14.4\n0.5,1.5,15\n1,1,30\n", ATD_ERR_RANGE, ":2:",
                "capacity_factor_rad_s_sqrtNm");
    expect_load(ctx, "tr_negative", HEAD_K "0,-0.1,144\n1,1,300\n", ATD_ERR_RANGE, ":2:",
                "torque_ratio");
    expect_load(ctx, "unknown_column", "speed_ratio,torque_ratio,capacity_factor\n0,2,144\n",
                ATD_ERR_PARSE, ":1:", "not a column");
    expect_load(ctx, "no_capacity", "speed_ratio,torque_ratio\n0,2\n1,1\n", ATD_ERR_PARSE, ":1:",
                "no capacity column");
    expect_load(ctx, "not_number", HEAD_K "0,2,144\n0.5,x,150\n", ATD_ERR_PARSE, ":3:",
                "not a number");
    expect_load(ctx, "tr_empty", HEAD_K "0,,144\n1,1,300\n", ATD_ERR_PARSE, ":2:",
                "torque_ratio is empty");
    expect_load(ctx, "short", HEAD_K "0.2,2,144\n0.6,1.2,200\n0.7,1,\n", ATD_ERR_RANGE, "cover",
                NULL);
    expect_load(ctx, "creates_energy", HEAD_K "0,2,144\n0.9,1.2,200\n1,1,300\n", ATD_ERR_RANGE,
                ":3:", "SR*TR");
    expect_load(ctx, "cells", HEAD_K "0,2,144\n0.5,1.5\n", ATD_ERR_PARSE, ":3:", "cells");
    /* Drive rows only, torque at the last one: beyond it SR*TR > 1 (ADVISOR's 4L60E file). */
    char adv[512];
    snprintf(adv, sizeof adv, "%s/data/converters/gm_4l60e_drive.csv", ATD_SOURCE_DIR);
    ATD_CHECK_STATUS(atd_converter_table_load(ctx, adv, &t), ATD_ERR_RANGE);
    ATD_CHECK(atd_test_contains(atd_ctx_message(ctx), "gm_4l60e_drive.csv:30:"));
    ATD_CHECK(atd_test_contains(atd_ctx_message(ctx), "add coast rows"));
    printf("4L60E drive rows: %s\n", atd_ctx_message(ctx));
    /* Passive at both rows, not between them: TR 1 from the coupling (SR 1, K* > 0) to a row
     * without torque at SR 1.1 puts SR*TR > 1 under a pump torque > 0. */
    expect_load(ctx, "between", HEAD_K "0,2,144\n1,1,300\n1.1,1,\n1.3,1,300\n", ATD_ERR_RANGE,
                ":4:", "between");
}

/* A scenario file with the given converter group. */
static void expect_scenario(atd_ctx *ctx, const char *name, const char *kind_block,
                            const char *converter, int ok, const char *want)
{
    char path[512], text[4096];
    snprintf(path, sizeof path, "%s/tcs_%s.cfg", ATD_BINARY_DIR, name);
    snprintf(text, sizeof text,
             "name = \"%s\";\nkind = \"%s\";\nduration_s = 1.0;\n%s\nconverter = %s;\n", name,
             strncmp(kind_block, "rig", 3) == 0 ? "rig" : "driveline",
             strcmp(kind_block, "rig") == 0 ? "rig = { pump_torque_Nm = 100.0; };"
             : strcmp(kind_block, "rig_state") == 0
                 ? "rig = { start = \"state\"; pump_torque_Nm = 100.0; initial_pump_speed_rpm = "
                   "1500.0; initial_turbine_speed_rpm = 0.0; initial_flow_m3_s = 0.01; };"
                 : "driveline = { throttle_deg = 5.0; };",
             converter);
    write_file(path, text);
    atd_scenario *s = atd_scenario_load(ctx, path);
    ATD_CHECK((s != NULL) == ok);
    if (s == NULL) {
        printf("%s: %s\n", name, atd_ctx_message(ctx));
        ATD_CHECK(atd_test_contains(atd_ctx_message(ctx), path));
        ATD_CHECK(want == NULL || atd_test_contains(atd_ctx_message(ctx), want));
    } else {
        ATD_CHECK(s->converter_model.kind == ATD_CONVERTER_TABLE);
        ATD_CHECK(s->converter_model.lag_s == 0.05);
        rows r = {.skind = s->kind};
        ATD_CHECK_STATUS(atd_run_scenario(ctx, s, rows_collect, &r, NULL), ATD_OK);
        ATD_CHECK(r.n > 0);
        rows_free(&r);
    }
    atd_scenario_destroy(s);
}

static void test_scenario_files(atd_ctx *ctx)
{
    expect_scenario(ctx, "table_ok", "driveline",
                    "{ model = \"table\"; table = \"tct_good.csv\"; lag_s = 0.05; "
                    "pump_inertia_kg_m2 = 0.1; }",
                    1, NULL);
    expect_scenario(ctx, "no_table", "driveline", "{ model = \"table\"; }", 0, "table");
    expect_scenario(ctx, "table_dynamic", "driveline",
                    "{ model = \"dynamic\"; table = \"tct_good.csv\"; }", 0,
                    "only used with converter.model = \"table\"");
    expect_scenario(ctx, "bad_model", "driveline", "{ model = \"map\"; }", 0, "\"table\"");
    expect_scenario(ctx, "bad_lag", "driveline",
                    "{ model = \"table\"; table = \"tct_good.csv\"; lag_s = -1.0; }", 0, "lag_s");
    expect_scenario(ctx, "bad_file", "driveline",
                    "{ model = \"table\"; table = \"tct_order.csv\"; }", 0, "tct_order.csv:4:");
    expect_scenario(ctx, "rig_flow", "rig_state",
                    "{ model = \"table\"; table = \"tct_good.csv\"; }", 0, "no torus flow");
    expect_scenario(ctx, "missing_file", "driveline",
                    "{ model = \"table\"; table = \"tct_none.csv\"; }", 0, "tct_none.csv");
    expect_scenario(ctx, "rig", "rig",
                    "{ model = \"table\"; table = \"tct_good.csv\"; lag_s = 0.05; }", 1, NULL);
}

int main(void)
{
    atd_ctx *ctx = atd_ctx_create();
    test_nodes();
    test_runs(ctx);
    test_lockup_cases(ctx);
    test_rig(ctx);
    test_files(ctx);
    test_scenario_files(ctx);
    atd_ctx_destroy(ctx);
    ATD_TEST_END();
}
