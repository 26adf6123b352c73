/* Scenario and parameter files, time profiles, `atdrive check` and the CSV writer.
 *
 * Files are written into a fresh mkdtemp directory laid out like the repository:
 *   <tmp>/params/   parameter files referenced by scenarios ("../params/...")
 *   <tmp>/scen/     scenario files, good and bad
 * Every bad input asserts its status and that the message names the file, the line (where the
 * problem has one), the key and what is allowed. */
#define _XOPEN_SOURCE 700

#include <dirent.h>
#include <fcntl.h>
#include <ftw.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "atdrive/assembly.h"
#include "atdrive/io.h"
#include "atdrive/scenario.h"
#include "atdrive/status.h"
#include "core/params_internal.h"
#include "model/scenario_internal.h"
#include "writers/csv.h"
#include "test_util.h"

static char tmp_root[256];

static void path_in(char *buf, size_t len, const char *rel)
{
    snprintf(buf, len, "%s/%s", tmp_root, rel);
}

static void write_bytes(const char *rel, const char *data, size_t n)
{
    char path[512];
    path_in(path, sizeof path, rel);
    FILE *f = fopen(path, "wb");
    if (f == NULL || fwrite(data, 1, n, f) != n || fclose(f) != 0) {
        fprintf(stderr, "cannot write %s\n", path);
        exit(2);
    }
}

static void write_text(const char *rel, const char *text)
{
    write_bytes(rel, text, strlen(text));
}

static int remove_entry(const char *path, const struct stat *st, int flag, struct FTW *ftw)
{
    (void)st;
    (void)flag;
    (void)ftw;
    return remove(path);
}

/* Message check: prints the message when a needle is missing, so failures explain themselves. */
static void check_message(atd_ctx *ctx, const char *what, const char *needle)
{
    const char *msg = atd_ctx_message(ctx);
    if (needle == NULL) {
        return;
    }
    if (strstr(msg, needle) != NULL) {
        ATD_CHECK(1);
    } else {
        ATD_CHECK(strstr(msg, needle) != NULL);
        fprintf(stderr, "  case %s: message lacks \"%s\":\n  %s\n", what, needle, msg);
    }
}

/* ---------------------------------------------------------------------------------------- */

static void test_profiles(void)
{
    /* A ramp 0 -> 10 over [0, 1], a step to 20 at 1, a ramp to 40 at 3. */
    double t[] = {0.0, 1.0, 1.0, 3.0};
    double v[] = {0.0, 10.0, 20.0, 40.0};
    atd_profile p = {4, t, v};
    ATD_CHECK_CLOSE(atd_profile_eval(&p, -2.5), 0.0, 0, 0);
    ATD_CHECK_CLOSE(atd_profile_eval(&p, 0.0), 0.0, 0, 0);
    ATD_CHECK_CLOSE(atd_profile_eval(&p, 0.385), 3.85, 1e-14, 0);
    ATD_CHECK_CLOSE(atd_profile_eval(&p, 0.999), 9.99, 1e-12, 0);
    ATD_CHECK_CLOSE(atd_profile_eval(&p, 1.0), 20.0, 0, 0); /* right-continuous step */
    ATD_CHECK_CLOSE(atd_profile_eval(&p, 2.385), 33.85, 1e-14, 0);
    ATD_CHECK_CLOSE(atd_profile_eval(&p, 3.0), 40.0, 0, 0);
    ATD_CHECK_CLOSE(atd_profile_eval(&p, 1e6), 40.0, 0, 0);
    ATD_CHECK_CLOSE(atd_profile_next_break(&p, -1.0), 0.0, 0, 0);
    ATD_CHECK_CLOSE(atd_profile_next_break(&p, 0.0), 1.0, 0, 0);
    ATD_CHECK_CLOSE(atd_profile_next_break(&p, 0.5), 1.0, 0, 0);
    ATD_CHECK_CLOSE(atd_profile_next_break(&p, 1.0), 3.0, 0, 0);
    ATD_CHECK(isinf(atd_profile_next_break(&p, 3.0)));
    ATD_CHECK(isinf(atd_profile_next_break(&p, 7.0)));

    /* A step at the very first point: before it the first value, from it on the second. */
    double ts[] = {2.0, 2.0};
    double vs[] = {1.0, 0.0};
    atd_profile s = {2, ts, vs};
    ATD_CHECK_CLOSE(atd_profile_eval(&s, 1.999), 1.0, 0, 0);
    ATD_CHECK_CLOSE(atd_profile_eval(&s, 2.0), 0.0, 0, 0);
    ATD_CHECK_CLOSE(atd_profile_next_break(&s, 1.0), 2.0, 0, 0);
    ATD_CHECK(isinf(atd_profile_next_break(&s, 2.0)));

    atd_profile c = {0, NULL, NULL};
    ATD_CHECK_CLOSE(atd_profile_eval(&c, 1.0), 0.0, 0, 0); /* empty profile */
    ATD_CHECK(isinf(atd_profile_next_break(&c, 1.0)));
    ATD_CHECK_STATUS(atd_profile_set_constant(&c, 2.385), ATD_OK);
    ATD_CHECK(c.n == 1);
    ATD_CHECK_CLOSE(atd_profile_eval(&c, -1e9), 2.385, 0, 0);
    ATD_CHECK_CLOSE(atd_profile_eval(&c, 1e9), 2.385, 0, 0);
    ATD_CHECK(isinf(atd_profile_next_break(&c, 0.0)));
    ATD_CHECK_STATUS(atd_profile_copy(&c, &p), ATD_OK);
    ATD_CHECK(c.n == 4 && c.t_s != t && c.value != v);
    ATD_CHECK_CLOSE(atd_profile_eval(&c, 2.385), 33.85, 1e-14, 0);
    atd_profile_free(&c);
    ATD_CHECK(c.n == 0 && c.t_s == NULL && c.value == NULL);
    atd_profile_free(&c);
}

/* ---------------------------------------------------------------------------------------- */

static const char lockup_file[] =
    "# lock-up parameters for the tests\n"
    "lockup = {\n"
    "  apply_pressure_bar = 5.0;\n"
    "  ramp_time_s = 0.8;\n"
    "  faces = 3;\n"
    "};\n";

static const char sedan_file[] =
    "vehicle = {\n"
    "  mass_kg = 1500;\n"
    "  drag_coeff = 0.31;\n"
    "};\n"
    "gearbox = {\n"
    "  ratios = [2.8, 1.6, 1.1, 0.8];\n"
    "  downshift_speeds_kmh = [9.0, 20.0, 38.5];\n"
    "  upshift_min_engine_speed_rpm = 1200.0;\n"
    "};\n";

static const char rig_file[] =
    "name = \"fig04_rig_lockup\";\n"
    "description = \"Dyno rig with lock-up at SR 0.9\";\n"
    "kind = \"rig\";\n"
    "duration_s = 5;   # an integer where a real is expected\n"
    "output_interval_s = 0.001;\n"
    "solver = { rtol = 1e-6; max_order = 3; max_events = 5000L; max_step_s = 0.01; };\n"
    "parameters = { lockup = \"../params/lockup_test.cfg\"; };\n"
    "converter = { pump_exit_angle_deg = 20.5; density_kg_m3 = 850.0; "
    "fluid_inertia_length_m = 0.30; };\n"
    "lockup = { ramp_time_s = 0.25; };\n"
    "rig = {\n"
    "  start = \"state\";\n"
    "  initial_pump_speed_rpm = 1500.0;\n"
    "  initial_turbine_speed_rpm = 300;\n"
    "  initial_flow_m3_s = 0.0213;\n"
    "  pump_torque = { time_s = [0.0, 2.0]; torque_Nm = [50.0, 100.0]; };\n"
    "  turbine_load_Nm = -87.5;\n"
    "  turbine_brake = false;\n"
    "  lockup = { trigger = \"speed_ratio\"; speed_ratio = 0.90; };\n"
    "};\n";

static const char driveline_file[] =
    "kind = \"driveline\";\n"
    "t_start_s = -1.0;\n"
    "duration_s = 30.0;\n"
    "parameters = {\n"
    "  vehicle = \"../params/sedan.cfg\";\n"
    "  gearbox = \"../params/sedan.cfg\";\n"
    "};\n"
    "gearbox = { upshift_speeds_kmh = [16.0, 31.0, 52.0]; };\n"
    "vehicle = { mass_kg = 1417.5; };\n"
    "driveline = {\n"
    "  start = \"idle_drive\";\n"
    "  throttle = { time_s = [0.0, 5.0]; angle_deg = [0.0, 15.0]; };\n"
    "  brake_Nm = 12.5;\n"
    "  selector = { time_s = [0.0, 24.0, 24.0]; position = [\"D\", \"D\", \"N\"]; };\n"
    "  lockup_enabled = false;\n"
    "};\n";

static void test_valid_rig(atd_ctx *ctx)
{
    char path[512];
    path_in(path, sizeof path, "scen/fig04.cfg");
    write_text("scen/fig04.cfg", rig_file);
    atd_scenario *s = atd_scenario_load(ctx, path);
    ATD_CHECK(s != NULL);
    if (s == NULL) {
        fprintf(stderr, "  %s\n", atd_ctx_message(ctx));
        return;
    }
    ATD_CHECK(strcmp(s->name, "fig04_rig_lockup") == 0);
    ATD_CHECK(strcmp(s->path, path) == 0);
    ATD_CHECK(s->kind == ATD_SCENARIO_RIG);
    ATD_CHECK_CLOSE(s->t_start_s, 0.0, 0, 0);
    ATD_CHECK_CLOSE(s->duration_s, 5.0, 0, 0);
    ATD_CHECK_CLOSE(s->output_interval_s, 0.001, 0, 0);
    ATD_CHECK_CLOSE(s->solver.rtol, 1e-6, 0, 0);
    ATD_CHECK(s->solver.max_order == 3);
    ATD_CHECK(s->solver.max_events == 5000);
    ATD_CHECK_CLOSE(s->solver.max_step_s, 0.01, 0, 0);
    atd_solver_opts def;
    atd_solver_opts_default(&def);
    ATD_CHECK_CLOSE(s->solver.atol, def.atol, 0, 0); /* untouched keys keep the defaults */
    ATD_CHECK(s->solver.max_num_steps == def.max_num_steps);

    /* Converter overrides: degrees in the file, radians inside. */
    ATD_CHECK_CLOSE(s->converter.pump_exit_angle_rad, 20.5 * ATD_PI / 180.0, 1e-15, 0);
    ATD_CHECK_CLOSE(s->converter.density_kg_m3, 850.0, 0, 0);
    ATD_CHECK_CLOSE(s->converter.fluid_inertia_length_m, 0.30, 0, 0);
    atd_converter_params tcdef;
    atd_converter_params_default(&tcdef);
    ATD_CHECK_CLOSE(s->converter.pump_radius_m, tcdef.pump_radius_m, 0, 0);

    /* Lock-up: file (bar -> Pa), then the scenario's override of ramp_time_s. */
    ATD_CHECK_CLOSE(s->lockup.apply_pressure_Pa, 5.0e5, 1e-15, 0);
    ATD_CHECK(s->lockup.faces == 3);
    ATD_CHECK_CLOSE(s->lockup.ramp_time_s, 0.25, 0, 0);
    ATD_CHECK_CLOSE(s->lockup.friction_coeff, 0.12, 0, 0);

    /* Rig inputs: rpm -> rad/s. */
    ATD_CHECK(s->rig.start == ATD_RIG_START_STATE);
    ATD_CHECK_CLOSE(s->rig.initial_pump_speed_rad_s, 1500.0 * ATD_PI / 30.0, 1e-15, 0);
    ATD_CHECK_CLOSE(s->rig.initial_turbine_speed_rad_s, 300.0 * ATD_PI / 30.0, 1e-15, 0);
    ATD_CHECK_CLOSE(s->rig.initial_flow_m3_s, 0.0213, 0, 0);
    ATD_CHECK(s->rig.pump_torque_Nm.n == 2);
    ATD_CHECK_CLOSE(atd_profile_eval(&s->rig.pump_torque_Nm, 0.77), 69.25, 1e-14, 0);
    ATD_CHECK_CLOSE(atd_profile_eval(&s->rig.pump_torque_Nm, 4.0), 100.0, 0, 0);
    ATD_CHECK_CLOSE(s->rig.turbine_load_Nm, -87.5, 0, 0);
    ATD_CHECK(s->rig.turbine_brake == 0);
    ATD_CHECK(s->rig.lockup_trigger == ATD_LOCKUP_AT_SPEED_RATIO);
    ATD_CHECK_CLOSE(s->rig.lockup_speed_ratio, 0.90, 0, 0);

    char summary[128];
    ATD_CHECK_STATUS(atd_check_file(ctx, path, summary, sizeof summary), ATD_OK);
    ATD_CHECK(strcmp(summary, "scenario fig04_rig_lockup (rig), 5 s") == 0);
    atd_scenario_destroy(s);
}

static void test_valid_driveline(atd_ctx *ctx)
{
    char path[512];
    path_in(path, sizeof path, "scen/accel.cfg");
    write_text("scen/accel.cfg", driveline_file);
    atd_scenario *s = atd_scenario_load(ctx, path);
    ATD_CHECK(s != NULL);
    if (s == NULL) {
        fprintf(stderr, "  %s\n", atd_ctx_message(ctx));
        return;
    }
    ATD_CHECK(strcmp(s->name, "accel") == 0); /* no name: the file's stem */
    ATD_CHECK(s->kind == ATD_SCENARIO_DRIVELINE);
    ATD_CHECK_CLOSE(s->t_start_s, -1.0, 0, 0);
    ATD_CHECK_CLOSE(s->duration_s, 30.0, 0, 0);
    ATD_CHECK_CLOSE(s->output_interval_s, 0.01, 0, 0); /* default */

    /* Referenced file (relative to the scenario's directory) then overrides; km/h -> m/s. */
    ATD_CHECK_CLOSE(s->vehicle.mass_kg, 1417.5, 0, 0);    /* override beats the file */
    ATD_CHECK_CLOSE(s->vehicle.drag_coeff, 0.31, 0, 0);   /* from the file */
    ATD_CHECK_CLOSE(s->vehicle.tyre_radius_m, 0.3, 0, 0); /* default */
    ATD_CHECK(s->gearbox.n_upshift == 3 && s->gearbox.n_downshift == 3);
    ATD_CHECK_CLOSE(s->gearbox.upshift_speed_m_s[0], 16.0 / 3.6, 1e-15, 0);
    ATD_CHECK_CLOSE(s->gearbox.upshift_speed_m_s[2], 52.0 / 3.6, 1e-15, 0);
    ATD_CHECK_CLOSE(s->gearbox.downshift_speed_m_s[2], 38.5 / 3.6, 1e-15, 0);
    ATD_CHECK_CLOSE(s->gearbox.upshift_min_engine_speed_rad_s, 1200.0 * ATD_PI / 30.0, 1e-15,
                    0);
    ATD_CHECK(s->gearbox.n_gears == 4);
    ATD_CHECK_CLOSE(s->gearbox.ratio[3], 0.8, 0, 0);

    /* Inputs: degrees stay degrees; the selector steps to neutral at 24 s. */
    const atd_driveline_def *d = &s->driveline;
    ATD_CHECK_CLOSE(atd_profile_eval(&d->throttle_deg, 2.385), 7.155, 1e-14, 0);
    ATD_CHECK_CLOSE(atd_profile_eval(&d->throttle_deg, 29.0), 15.0, 0, 0);
    ATD_CHECK_CLOSE(atd_profile_next_break(&d->throttle_deg, 0.0), 5.0, 0, 0);
    ATD_CHECK_CLOSE(atd_profile_eval(&d->brake_Nm, 3.0), 12.5, 0, 0);
    ATD_CHECK(atd_profile_eval(&d->selector, 23.999) == ATD_SELECTOR_DRIVE);
    ATD_CHECK(atd_profile_eval(&d->selector, 24.0) == ATD_SELECTOR_NEUTRAL);
    ATD_CHECK(atd_profile_eval(&d->selector, 29.0) == ATD_SELECTOR_NEUTRAL);
    ATD_CHECK_CLOSE(atd_profile_next_break(&d->selector, 1.0), 24.0, 0, 0);
    ATD_CHECK(isinf(atd_profile_next_break(&d->selector, 24.0)));
    ATD_CHECK(d->lockup_enabled == 0);
    ATD_CHECK(d->start == ATD_DRIVELINE_START_IDLE_DRIVE);

    char summary[128];
    ATD_CHECK_STATUS(atd_check_file(ctx, path, summary, sizeof summary), ATD_OK);
    ATD_CHECK(strcmp(summary, "scenario accel (driveline), 30 s") == 0);
    /* The same check keeping its scenario: the one atd_scenario_load reads. */
    atd_scenario *kept = NULL;
    summary[0] = '\0';
    ATD_CHECK_STATUS(atd_check_file_keep(ctx, path, summary, sizeof summary, &kept), ATD_OK);
    ATD_CHECK(strcmp(summary, "scenario accel (driveline), 30 s") == 0);
    ATD_CHECK(kept != NULL);
    if (kept != NULL) {
        ATD_CHECK(strcmp(kept->name, s->name) == 0 && kept->kind == s->kind);
        ATD_CHECK(kept->duration_s == s->duration_s && kept->t_start_s == s->t_start_s);
        ATD_CHECK(kept->vehicle.mass_kg == s->vehicle.mass_kg);
        ATD_CHECK(kept->gearbox.ratio[3] == s->gearbox.ratio[3]);
        ATD_CHECK(atd_profile_eval(&kept->driveline.throttle_deg, 2.385) ==
                  atd_profile_eval(&s->driveline.throttle_deg, 2.385));
        atd_scenario_destroy(kept);
    }
    atd_scenario_destroy(s);

    /* Scalar and string forms of the inputs; the rig's stall start and time trigger. */
    write_text("scen/consts.cfg",
               "kind = \"driveline\"; duration_s = 2.0;\n"
               "driveline = { throttle_deg = 45; selector = \"N\"; };\n");
    path_in(path, sizeof path, "scen/consts.cfg");
    s = atd_scenario_load(ctx, path);
    ATD_CHECK(s != NULL);
    if (s != NULL) {
        ATD_CHECK_CLOSE(atd_profile_eval(&s->driveline.throttle_deg, 1.0), 45.0, 0, 0);
        ATD_CHECK(atd_profile_eval(&s->driveline.selector, 1.0) == ATD_SELECTOR_NEUTRAL);
        ATD_CHECK_CLOSE(atd_profile_eval(&s->driveline.brake_Nm, 1.0), 0.0, 0, 0);
        ATD_CHECK(s->driveline.lockup_enabled == 1);
        ATD_CHECK_CLOSE(s->output_interval_s, 0.01, 0, 0);
        atd_scenario_destroy(s);
    }
    write_text("scen/timed.cfg",
               "kind = \"rig\"; duration_s = 3.0; t_start_s = 1.0;\n"
               "rig = { pump_torque_Nm = 80.0; lockup = { trigger = \"time\"; time_s = 2.5; }; "
               "};\n");
    path_in(path, sizeof path, "scen/timed.cfg");
    s = atd_scenario_load(ctx, path);
    ATD_CHECK(s != NULL);
    if (s != NULL) {
        ATD_CHECK(s->rig.start == ATD_RIG_START_STALL);
        ATD_CHECK(s->rig.lockup_trigger == ATD_LOCKUP_AT_TIME);
        ATD_CHECK_CLOSE(s->rig.lockup_time_s, 2.5, 0, 0);
        ATD_CHECK_CLOSE(atd_profile_eval(&s->rig.pump_torque_Nm, 3.0), 80.0, 0, 0);
        ATD_CHECK_CLOSE(s->rig.turbine_load_Nm, -100.0, 0, 0);
        ATD_CHECK(s->rig.turbine_brake == 1);
        atd_scenario_destroy(s);
    }
}

static void test_rolling_start(atd_ctx *ctx)
{
    char path[512];
    write_text("scen/rolling.cfg",
               "kind = \"driveline\"; duration_s = 20.0;\n"
               "driveline = { start = \"rolling_neutral\"; initial_speed_kmh = 100.0;\n"
               "  selector = { time_s = [0.0, 2.0, 2.0]; position = [\"N\", \"N\", \"D\"]; }; };\n");
    path_in(path, sizeof path, "scen/rolling.cfg");
    atd_scenario *s = atd_scenario_load(ctx, path);
    ATD_CHECK(s != NULL);
    if (s != NULL) {
        ATD_CHECK(s->driveline.start == ATD_DRIVELINE_START_ROLLING_NEUTRAL);
        ATD_CHECK_CLOSE(s->driveline.initial_speed_m_s, 100.0 / 3.6, 1e-15, 0);
        ATD_CHECK(atd_profile_eval(&s->driveline.selector, 2.0) == ATD_SELECTOR_DRIVE);
        atd_scenario_destroy(s);
    }
}

/* The repository's scenario files load, with their parameter files found relative to them. */
static void test_repo_scenarios(atd_ctx *ctx)
{
    static const char *const names[] = {"fig04_rig_lockup",   "fig04_rig_open",
                                        "fig07_accel_lockup", "fig07_accel_no_lockup",
                                        "fig11_engine_braking", "fig11_neutral_coast"};
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++) {
        char path[1024];
        snprintf(path, sizeof path, "%s/scenarios/%s.cfg", ATD_SOURCE_DIR, names[i]);
        atd_scenario *s = atd_scenario_load(ctx, path);
        ATD_CHECK(s != NULL);
        if (s == NULL) {
            fprintf(stderr, "  %s\n", atd_ctx_message(ctx));
            continue;
        }
        ATD_CHECK(strcmp(s->name, names[i]) == 0);
        ATD_CHECK(s->kind == (i < 2 ? ATD_SCENARIO_RIG : ATD_SCENARIO_DRIVELINE));
        atd_scenario_destroy(s);
    }
}

static void test_create(atd_ctx *ctx)
{
    atd_scenario *s = atd_scenario_create(ctx, ATD_SCENARIO_RIG);
    ATD_CHECK(s != NULL);
    if (s != NULL) {
        ATD_CHECK(s->kind == ATD_SCENARIO_RIG && s->path[0] == '\0');
        ATD_CHECK_CLOSE(s->duration_s, 10.0, 0, 0);
        ATD_CHECK_CLOSE(s->output_interval_s, 0.01, 0, 0);
        ATD_CHECK_CLOSE(atd_profile_eval(&s->rig.pump_torque_Nm, 3.0), 100.0, 0, 0);
        ATD_CHECK_CLOSE(s->rig.turbine_load_Nm, -100.0, 0, 0);
        ATD_CHECK(s->rig.turbine_brake == 1);
        ATD_CHECK(s->rig.lockup_trigger == ATD_LOCKUP_NEVER);
        ATD_CHECK(s->rig.start == ATD_RIG_START_STALL);
        ATD_CHECK_CLOSE(s->lockup.apply_pressure_Pa, 6.0e5, 0, 0);
        atd_scenario_destroy(s);
    }
    s = atd_scenario_create(ctx, ATD_SCENARIO_DRIVELINE);
    ATD_CHECK(s != NULL);
    if (s != NULL) {
        ATD_CHECK(s->kind == ATD_SCENARIO_DRIVELINE);
        ATD_CHECK_CLOSE(atd_profile_eval(&s->driveline.throttle_deg, 3.0), 0.0, 0, 0);
        ATD_CHECK_CLOSE(atd_profile_eval(&s->driveline.brake_Nm, 3.0), 0.0, 0, 0);
        ATD_CHECK(atd_profile_eval(&s->driveline.selector, 3.0) == ATD_SELECTOR_DRIVE);
        ATD_CHECK(s->driveline.lockup_enabled == 1);
        ATD_CHECK_CLOSE(s->gearbox.final_drive_ratio, 3.64, 0, 0);
        atd_scenario_destroy(s);
    }
    ATD_CHECK(atd_scenario_create(ctx, (atd_scenario_kind)7) == NULL);
    ATD_CHECK_STATUS(atd_ctx_status(ctx), ATD_ERR_INVALID);
    atd_scenario_destroy(NULL);
}

/* ---------------------------------------------------------------------------------------- */

/* A scenario built in code breaks one rule: atd_scenario_validate refuses it with status and
 * a message naming the key, and so do atd_assembly_create and atd_run_scenario. */
typedef struct code_case {
    const char *name;
    void (*spoil)(atd_scenario *s);
    const char *needle[3];
    atd_scenario_kind kind;
    int status;
} code_case;

static void spoil_load(atd_scenario *s)
{
    s->rig.turbine_load_Nm = 5.0;
}
static void spoil_events(atd_scenario *s)
{
    s->solver.max_events_per_instant = 0;
}
static void spoil_max_events(atd_scenario *s)
{
    s->solver.max_events = -1;
}
static void spoil_interval(atd_scenario *s)
{
    s->output_interval_s = 20.0;
}
static void spoil_rows(atd_scenario *s)
{
    s->output_interval_s = 1e-9;
}
static void spoil_resolution(atd_scenario *s)
{
    s->t_start_s = 1.0e6;
    s->duration_s = 1.0;
    s->output_interval_s = 1e-7;
}
static void spoil_duration(atd_scenario *s)
{
    s->duration_s = NAN;
}
static void spoil_density(atd_scenario *s)
{
    s->converter.density_kg_m3 = 0.0;
}
static void spoil_shifts(atd_scenario *s)
{
    s->gearbox.upshift_speed_m_s[2] = s->gearbox.upshift_speed_m_s[0];
}
static void spoil_faces(atd_scenario *s)
{
    s->lockup.faces = 0;
}
static void spoil_lockup_time(atd_scenario *s)
{
    s->rig.lockup_trigger = ATD_LOCKUP_AT_TIME;
    s->rig.lockup_time_s = 20.0;
}
static void spoil_speed_ratio(atd_scenario *s)
{
    s->rig.lockup_trigger = ATD_LOCKUP_AT_SPEED_RATIO; /* the ratio keeps its default 0 */
}
static void spoil_command(atd_scenario *s)
{
    s->rig.lockup_trigger = ATD_LOCKUP_BY_COMMAND; /* without a command profile */
}
static void spoil_trigger(atd_scenario *s)
{
    s->rig.lockup_trigger = (atd_lockup_trigger)9;
}
static void spoil_times(atd_scenario *s)
{
    static double t[] = {1.0, 0.5};
    static double v[] = {100.0, 120.0};
    atd_profile_free(&s->rig.pump_torque_Nm);
    s->rig.pump_torque_Nm = (atd_profile){2, t, v}; /* the test restores it before destroying */
}
static void spoil_no_points(atd_scenario *s)
{
    atd_profile_free(&s->rig.pump_torque_Nm);
}
static void spoil_stall(atd_scenario *s)
{
    atd_profile_set_constant(&s->rig.pump_torque_Nm, 0.0);
}
static void spoil_start(atd_scenario *s)
{
    s->rig.start = (atd_rig_start)5;
}
static void spoil_initial(atd_scenario *s)
{
    s->rig.start = ATD_RIG_START_STATE;
    s->rig.initial_pump_speed_rad_s = 3000.0; /* 28648 rpm */
}
static void spoil_name(atd_scenario *s)
{
    snprintf(s->name, sizeof s->name, "a/b");
}
static void spoil_kind(atd_scenario *s)
{
    s->kind = (atd_scenario_kind)7;
}
static void spoil_throttle(atd_scenario *s)
{
    atd_profile_set_constant(&s->driveline.throttle_deg, 120.0);
}
static void spoil_brake(atd_scenario *s)
{
    atd_profile_set_constant(&s->driveline.brake_Nm, -5.0);
}
static void spoil_selector(atd_scenario *s)
{
    atd_profile_set_constant(&s->driveline.selector, 0.5);
}
static void spoil_rolling(atd_scenario *s)
{
    s->driveline.start = ATD_DRIVELINE_START_ROLLING_NEUTRAL; /* selector still in Drive */
}
static void spoil_enabled(atd_scenario *s)
{
    s->driveline.lockup_enabled = 2;
}
static void spoil_speed(atd_scenario *s)
{
    s->driveline.initial_speed_m_s = 100.0; /* 360 km/h */
}

static const code_case code_cases[] = {
    {"load", spoil_load,
     {"rig.turbine_load_Nm = 5", "out of range", "allowed [-10000, 0] N m"},
     ATD_SCENARIO_RIG, ATD_ERR_RANGE},
    {"events", spoil_events,
     {"solver.max_events_per_instant = 0", "allowed [1, 1000000]"},
     ATD_SCENARIO_RIG, ATD_ERR_RANGE},
    {"max_events", spoil_max_events,
     {"solver.max_events = -1", "allowed [0, 2000000000]"}, ATD_SCENARIO_DRIVELINE, ATD_ERR_RANGE},
    {"interval", spoil_interval,
     {"output_interval_s = 20", "allowed (0, 10] s (at most duration_s)"},
     ATD_SCENARIO_RIG, ATD_ERR_RANGE},
    {"rows", spoil_rows,
     {"output_interval_s = 1e-09", "at most 1e+08 rows"}, ATD_SCENARIO_RIG, ATD_ERR_RANGE},
    {"resolution", spoil_resolution,
     {"output_interval_s = 1e-07", "time resolution 1e-06 s", "t_start_s = 1000000 s"},
     ATD_SCENARIO_RIG, ATD_ERR_RANGE},
    {"duration_nan", spoil_duration,
     {"duration_s = nan", "not a finite number", "(0, 1e+07] s"},
     ATD_SCENARIO_RIG, ATD_ERR_NONFINITE},
    {"density", spoil_density,
     {"invalid converter parameters: ", "converter.density_kg_m3 = 0", "allowed (0,"},
     ATD_SCENARIO_RIG, ATD_ERR_RANGE},
    {"shifts", spoil_shifts,
     {"invalid gearbox parameters: ", "gearbox.upshift_speeds_kmh", "must ascend"},
     ATD_SCENARIO_DRIVELINE, ATD_ERR_RANGE},
    {"faces", spoil_faces,
     {"invalid lockup parameters: ", "lockup.faces = 0", "[1, 20]"},
     ATD_SCENARIO_DRIVELINE, ATD_ERR_RANGE},
    {"lockup_time", spoil_lockup_time,
     {"rig.lockup.time_s = 20", "allowed [0, 10] s"}, ATD_SCENARIO_RIG, ATD_ERR_RANGE},
    {"speed_ratio", spoil_speed_ratio,
     {"rig.lockup.speed_ratio = 0", "allowed (0, 1]"}, ATD_SCENARIO_RIG, ATD_ERR_RANGE},
    {"command", spoil_command,
     {"rig.lockup.command.time_s has 0 elements", "allowed 1 to 100000"},
     ATD_SCENARIO_RIG, ATD_ERR_RANGE},
    {"trigger", spoil_trigger,
     {"rig.lockup.trigger = 9", "ATD_LOCKUP_AT_TIME"}, ATD_SCENARIO_RIG, ATD_ERR_INVALID},
    {"times", spoil_times,
     {"rig.pump_torque.time_s[1] = 0.5", "must not decrease", "previous time is 1 s"},
     ATD_SCENARIO_RIG, ATD_ERR_RANGE},
    {"no_points", spoil_no_points,
     {"rig.pump_torque.time_s has 0 elements"}, ATD_SCENARIO_RIG, ATD_ERR_RANGE},
    {"stall", spoil_stall,
     {"rig.pump_torque: start = \"stall\" needs a positive pump torque", "it is 0 N m"},
     ATD_SCENARIO_RIG, ATD_ERR_RANGE},
    {"start", spoil_start,
     {"rig.start = 5", "ATD_RIG_START_STALL"}, ATD_SCENARIO_RIG, ATD_ERR_INVALID},
    {"initial", spoil_initial,
     {"rig.initial_pump_speed_rpm = 28647.88", "allowed [-20000, 20000] rpm"},
     ATD_SCENARIO_RIG, ATD_ERR_RANGE},
    {"name", spoil_name,
     {"name = \"a/b\"", "not a valid output file stem"}, ATD_SCENARIO_RIG, ATD_ERR_RANGE},
    {"kind", spoil_kind, {"kind = 7", "ATD_SCENARIO_RIG"}, ATD_SCENARIO_RIG, ATD_ERR_INVALID},
    {"throttle", spoil_throttle,
     {"driveline.throttle.angle_deg[0] = 120", "allowed [0, 90] deg"},
     ATD_SCENARIO_DRIVELINE, ATD_ERR_RANGE},
    {"brake", spoil_brake,
     {"driveline.brake.torque_Nm[0] = -5", "allowed [0, 100000] N m"},
     ATD_SCENARIO_DRIVELINE, ATD_ERR_RANGE},
    {"selector", spoil_selector,
     {"driveline.selector.position[0] = 0.5", "not an allowed value", "1 (\"D\"), 0 (\"N\")"},
     ATD_SCENARIO_DRIVELINE, ATD_ERR_RANGE},
    {"rolling", spoil_rolling,
     {"driveline.selector: start = \"rolling_neutral\" needs the selector in \"N\""},
     ATD_SCENARIO_DRIVELINE, ATD_ERR_RANGE},
    {"enabled", spoil_enabled,
     {"driveline.lockup_enabled = 2", "allowed [0, 1]"}, ATD_SCENARIO_DRIVELINE, ATD_ERR_RANGE},
    {"speed", spoil_speed,
     {"driveline.initial_speed_kmh = 360", "allowed [0, 300] km/h"},
     ATD_SCENARIO_DRIVELINE, ATD_ERR_RANGE},
};

static void test_validate(atd_ctx *ctx)
{
    /* The defaults of both kinds are valid and build. */
    for (int k = 0; k < 2; k++) {
        atd_scenario *s = atd_scenario_create(ctx, k == 0 ? ATD_SCENARIO_RIG
                                                          : ATD_SCENARIO_DRIVELINE);
        ATD_CHECK(s != NULL);
        ATD_CHECK_STATUS(atd_scenario_validate(ctx, s), ATD_OK);
        atd_assembly *a = atd_assembly_create(ctx, s);
        ATD_CHECK(a != NULL);
        atd_assembly_destroy(a);
        atd_scenario_destroy(s);
    }
    ATD_CHECK_STATUS(atd_scenario_validate(ctx, NULL), ATD_ERR_INVALID);

    size_t n = sizeof code_cases / sizeof code_cases[0];
    for (size_t i = 0; i < n; i++) {
        const code_case *c = &code_cases[i];
        atd_scenario *s = atd_scenario_create(ctx, c->kind);
        ATD_CHECK(s != NULL);
        if (s == NULL) {
            continue;
        }
        atd_profile kept = s->rig.pump_torque_Nm;
        int borrowed = c->spoil == spoil_times;
        if (borrowed) {
            s->rig.pump_torque_Nm = (atd_profile){0};
        }
        c->spoil(s);
        for (int pass = 0; pass < 3; pass++) {
            atd_ctx_clear(ctx);
            int rc;
            if (pass == 0) {
                rc = atd_scenario_validate(ctx, s);
            } else if (pass == 1) {
                atd_assembly *a = atd_assembly_create(ctx, s);
                ATD_CHECK(a == NULL);
                atd_assembly_destroy(a);
                rc = atd_ctx_status(ctx);
            } else {
                rc = atd_run_scenario(ctx, s, NULL, NULL, NULL);
            }
            if (rc != c->status) {
                fprintf(stderr, "  code case %s (pass %d): status %s, expected %s: %s\n",
                        c->name, pass, atd_status_name(rc), atd_status_name(c->status),
                        atd_ctx_message(ctx));
            }
            ATD_CHECK_STATUS(rc, c->status);
            if (getenv("ATD_TEST_VERBOSE") != NULL && pass == 1) {
                printf("%-18s %s\n", c->name, atd_ctx_message(ctx));
            }
            for (size_t k = 0; k < 3; k++) {
                check_message(ctx, c->name, c->needle[k]);
            }
            /* Built in code: no file to name. */
            ATD_CHECK(strstr(atd_ctx_message(ctx), ".cfg") == NULL);
        }
        if (borrowed) {
            s->rig.pump_torque_Nm = kept;
        }
        atd_scenario_destroy(s);
    }

    /* A parameter set by its group and file key, through the registry. */
    atd_scenario *g = atd_scenario_create(ctx, ATD_SCENARIO_DRIVELINE);
    const atd_param_table *t = NULL;
    void *gp = g != NULL ? atd_scenario_params(g, "gearbox", &t) : NULL;
    ATD_CHECK(gp == (void *)&g->gearbox && t == atd_gearbox_param_table());
    const atd_param_desc *fd = t != NULL ? atd_param_find(t, "final_drive_ratio") : NULL;
    ATD_CHECK(fd != NULL);
    if (gp != NULL && fd != NULL) {
        double v = 99.0;
        memcpy((unsigned char *)gp + fd->offset, &v, sizeof v);
        ATD_CHECK_STATUS(atd_scenario_validate(ctx, g), ATD_ERR_RANGE);
        check_message(ctx, "by name", "invalid gearbox parameters: gearbox.final_drive_ratio = 99");
    }
    ATD_CHECK(atd_scenario_params(g, "gearbx", &t) == NULL && t == NULL);
    ATD_CHECK(atd_scenario_params(NULL, "gearbox", NULL) == NULL);
    atd_scenario_destroy(g);

    /* atd_scenario_defaults resets a scenario that holds profiles (and frees them). */
    atd_scenario *s = atd_scenario_create(ctx, ATD_SCENARIO_DRIVELINE);
    ATD_CHECK(s != NULL);
    if (s != NULL) {
        s->duration_s = 3.0;
        ATD_CHECK_STATUS(atd_scenario_defaults(ctx, s, ATD_SCENARIO_RIG), ATD_OK);
        ATD_CHECK(s->kind == ATD_SCENARIO_RIG && s->duration_s == 10.0);
        ATD_CHECK(s->driveline.selector.n == 1);
        ATD_CHECK_STATUS(atd_scenario_defaults(ctx, s, (atd_scenario_kind)3), ATD_ERR_INVALID);
        atd_scenario_destroy(s);
    }
}

/* Every key of the scenario's own descriptor tables has its row in docs/file-formats.md (the
 * keys of rig.lockup are described in the row of `lockup`). */
static void test_section_docs(void)
{
    char *doc = atd_test_read_text(ATD_SOURCE_DIR "/docs/file-formats.md");
    ATD_CHECK(doc != NULL);
    if (doc == NULL) {
        return;
    }
    const atd_param_table *tables[] = {atd_scenario_top_table(), atd_scenario_solver_table(),
                                       atd_scenario_rig_table(), atd_scenario_rig_lockup_table(),
                                       atd_scenario_driveline_table()};
    for (size_t t = 0; t < sizeof tables / sizeof tables[0]; t++) {
        for (size_t i = 0; i < tables[t]->count; i++) {
            char row[128];
            snprintf(row, sizeof row, t == 3 ? "`%s`" : "| `%s` |", tables[t]->entries[i].key);
            if (strstr(doc, row) == NULL) {
                fprintf(stderr, "docs/file-formats.md lacks \"%s\" (group %s)\n", row,
                        tables[t]->group);
            }
            ATD_CHECK(strstr(doc, row) != NULL);
        }
    }
    free(doc);
}

/* The repository's parameter files hold exactly the compiled-in defaults. */
static void test_repo_params(atd_ctx *ctx)
{
    char path[1024];
    snprintf(path, sizeof path, "%s/params/lockup_clutch.cfg", ATD_SOURCE_DIR);
    atd_lockup_params def, got;
    atd_lockup_params_default(&def);
    got = (atd_lockup_params){0};
    ATD_CHECK_STATUS(atd_params_load(ctx, path, atd_lockup_param_table(), &got), ATD_OK);
    /* Field by field: the struct has padding after `faces`. */
    ATD_CHECK(got.friction_coeff == def.friction_coeff && got.faces == def.faces &&
              got.mean_radius_m == def.mean_radius_m && got.piston_area_m2 == def.piston_area_m2 &&
              got.apply_pressure_Pa == def.apply_pressure_Pa &&
              got.ramp_time_s == def.ramp_time_s && got.static_factor == def.static_factor &&
              got.engage_delay_s == def.engage_delay_s);
    char summary[128];
    ATD_CHECK_STATUS(atd_check_file(ctx, path, summary, sizeof summary), ATD_OK);
    ATD_CHECK(strcmp(summary, "parameter file: lockup (8 values)") == 0);

    snprintf(path, sizeof path, "%s/params/compact_sedan.cfg", ATD_SOURCE_DIR);
    atd_vehicle_params vdef, vgot;
    atd_vehicle_params_default(&vdef);
    vgot = (atd_vehicle_params){0};
    ATD_CHECK_STATUS(atd_params_load(ctx, path, atd_vehicle_param_table(), &vgot), ATD_OK);
    ATD_CHECK(memcmp(&vdef, &vgot, sizeof vdef) == 0);
    atd_gearbox_params gdef, ggot;
    atd_gearbox_params_default(&gdef);
    ggot = (atd_gearbox_params){0};
    ATD_CHECK_STATUS(atd_params_load(ctx, path, atd_gearbox_param_table(), &ggot), ATD_OK);
    ATD_CHECK(ggot.n_gears == 4 && ggot.n_efficiency == 4 && ggot.n_upshift == 3 &&
              ggot.n_downshift == 3 && ggot.lockup_min_gear == 3);
    for (int i = 0; i < 4; i++) {
        ATD_CHECK_CLOSE(ggot.ratio[i], gdef.ratio[i], 0, 0);
        ATD_CHECK_CLOSE(ggot.efficiency[i], gdef.efficiency[i], 0, 0);
    }
    for (int i = 0; i < 3; i++) {
        ATD_CHECK_CLOSE(ggot.upshift_speed_m_s[i], gdef.upshift_speed_m_s[i], 1e-15, 0);
        ATD_CHECK_CLOSE(ggot.downshift_speed_m_s[i], gdef.downshift_speed_m_s[i], 1e-15, 0);
    }
    ATD_CHECK_CLOSE(ggot.upshift_min_engine_speed_rad_s, gdef.upshift_min_engine_speed_rad_s,
                    1e-15, 0);
    ATD_CHECK_CLOSE(ggot.final_drive_ratio, 3.64, 0, 0);
    ATD_CHECK_STATUS(atd_check_file(ctx, path, summary, sizeof summary), ATD_OK);
    ATD_CHECK(strcmp(summary, "parameter file: vehicle (8 values), gearbox (8 values)") == 0);
    /* A parameter file is no scenario: nothing is kept, and *scenario is set to NULL. */
    atd_scenario *other = atd_scenario_create(ctx, ATD_SCENARIO_DRIVELINE);
    atd_scenario *kept = other;
    ATD_CHECK_STATUS(atd_check_file_keep(ctx, path, summary, sizeof summary, &kept), ATD_OK);
    ATD_CHECK(kept == NULL);

    /* atd_params_load is strict, and names the group it looked for. */
    atd_vehicle_params v = vdef;
    write_text("params/bad_vehicle.cfg", "vehicle = {\n  mass = 1200.0;\n};\n");
    path_in(path, sizeof path, "params/bad_vehicle.cfg");
    ATD_CHECK_STATUS(atd_params_load(ctx, path, atd_vehicle_param_table(), &v),
                     ATD_ERR_UNKNOWN_KEY);
    check_message(ctx, "params_load unknown", path);
    check_message(ctx, "params_load unknown", ":2:");
    check_message(ctx, "params_load unknown", "did you mean 'mass_kg'?");
    ATD_CHECK_STATUS(atd_params_load(ctx, path, atd_lockup_param_table(), &def),
                     ATD_ERR_MISSING);
    check_message(ctx, "params_load group", "no group 'lockup'");
    check_message(ctx, "params_load group", "it holds: vehicle");

    /* A parameter file whose cross-field rule fails under `check`. */
    write_text("params/bad_gearbox.cfg",
               "gearbox = {\n  ratios = [2.8, 1.6, 1.1, 0.8];\n"
               "  downshift_speeds_kmh = [10.0, 35.0, 40.0];\n};\n");
    path_in(path, sizeof path, "params/bad_gearbox.cfg");
    ATD_CHECK_STATUS(atd_check_file(ctx, path, summary, sizeof summary), ATD_ERR_RANGE);
    check_message(ctx, "check gearbox", path);
    kept = other;
    ATD_CHECK_STATUS(atd_check_file_keep(ctx, path, summary, sizeof summary, &kept),
                     ATD_ERR_RANGE);
    ATD_CHECK(kept == NULL);
    atd_scenario_destroy(other);
    check_message(ctx, "check gearbox", ":1:");
    check_message(ctx, "check gearbox", "gearbox.downshift_speeds_kmh");
    check_message(ctx, "check gearbox", "below the matching upshift speed 30 km/h");
    write_text("params/nothing.cfg", "# only a comment\n");
    path_in(path, sizeof path, "params/nothing.cfg");
    ATD_CHECK_STATUS(atd_check_file(ctx, path, summary, sizeof summary), ATD_ERR_MISSING);
    check_message(ctx, "check nothing", "neither a scenario");
    write_text("params/toplevel.cfg", "gearbx = { final_drive_ratio = 3.0; };\n");
    path_in(path, sizeof path, "params/toplevel.cfg");
    ATD_CHECK_STATUS(atd_check_file(ctx, path, summary, sizeof summary), ATD_ERR_UNKNOWN_KEY);
    check_message(ctx, "check toplevel", "did you mean 'gearbox'?");
}

/* ---------------------------------------------------------------------------------------- */

#define RIG_HEAD "kind = \"rig\";\nduration_s = 5.0;\nrig = { pump_torque_Nm = 100.0; };\n"
#define DL_HEAD "kind = \"driveline\";\nduration_s = 5.0;\n"

typedef struct bad_case {
    const char *name;    /* file scen/<name>.cfg; NULL content: the file is not written */
    const char *content;
    int status;
    const char *needle[4]; /* all must appear in the message (besides the file name) */
} bad_case;

static const bad_case bad_cases[] = {
    {"unknown_key", RIG_HEAD "durration_s = 3.0;\n", ATD_ERR_UNKNOWN_KEY,
     {":4:", "'durration_s'", "did you mean 'duration_s'?"}},
    {"unitless_key", RIG_HEAD "converter = {\n  pump_radius = 0.1;\n};\n", ATD_ERR_UNKNOWN_KEY,
     {":5:", "converter.pump_radius", "did you mean 'pump_radius_m'?"}},
    {"unknown_far", RIG_HEAD "colour = \"red\";\n", ATD_ERR_UNKNOWN_KEY,
     {":4:", "'colour'", "allowed keys in (top level): name, description, kind"}},
    {"unknown_rig_key", "kind = \"rig\";\nduration_s = 5.0;\nrig = {\n  pump_torque_nm = 5.0;\n};\n",
     ATD_ERR_UNKNOWN_KEY, {":4:", "rig.pump_torque_nm", "did you mean 'pump_torque_Nm'?"}},
    {"type_string", RIG_HEAD "converter = { density_kg_m3 = \"heavy\"; };\n", ATD_ERR_TYPE,
     {":4:", "converter.density_kg_m3 = \"heavy\"", "expected a number, got a string",
      "allowed (0,"}},
    {"type_duration", "kind = \"rig\";\nduration_s = \"5 s\";\nrig = {};\n", ATD_ERR_TYPE,
     {":2:", "duration_s = \"5 s\"", "expected a number", "allowed (0, 1e+07] s"}},
    {"type_bool", "kind = \"rig\";\nduration_s = 5.0;\nrig = { turbine_brake = 1; };\n",
     ATD_ERR_TYPE, {":3:", "rig.turbine_brake = 1", "expected true or false"}},
    {"type_int", RIG_HEAD "lockup = { faces = 2.5; };\n", ATD_ERR_TYPE,
     {":4:", "lockup.faces = 2.5", "expected an integer", "[1, 20]"}},
    {"type_group", RIG_HEAD "solver = 5;\n", ATD_ERR_TYPE,
     {":4:", "solver = 5", "expected a group"}},
    {"missing_duration", "kind = \"rig\";\nrig = {};\n", ATD_ERR_MISSING,
     {"missing required key 'duration_s'", "allowed (0, 1e+07] s"}},
    {"missing_kind", "duration_s = 5.0;\nrig = {};\n", ATD_ERR_MISSING,
     {"missing required key 'kind'", "\"rig\", \"driveline\""}},
    {"missing_block", "kind = \"driveline\";\nduration_s = 5.0;\n", ATD_ERR_MISSING,
     {"missing required key 'driveline'", "kind = \"driveline\""}},
    {"missing_state", "kind = \"rig\";\nduration_s = 5.0;\nrig = {\n  start = \"state\";\n"
                      "  initial_pump_speed_rpm = 1000.0;\n  initial_turbine_speed_rpm = 0;\n};\n",
     ATD_ERR_MISSING, {":3:", "rig.initial_flow_m3_s", "start = \"state\"", "[-1, 1] m^3/s"}},
    {"negative_inertia", RIG_HEAD "converter = {\n  pump_inertia_kg_m2 = -0.1;\n};\n",
     ATD_ERR_RANGE, {":5:", "converter.pump_inertia_kg_m2 = -0.1", "out of range", "allowed"}},
    {"density_zero", RIG_HEAD "converter = { density_kg_m3 = 0; };\n", ATD_ERR_RANGE,
     {":4:", "converter.density_kg_m3 = 0", "out of range", "allowed (0,"}},
    {"gear_ratio_zero", DL_HEAD "driveline = {};\ngearbox = {\n  ratios = [2.8, 0.0, 1.1, 0.8];\n};\n",
     ATD_ERR_RANGE, {":5:", "gearbox.ratios[1] = 0", "allowed (0, 50]"}},
    {"shift_order", DL_HEAD "driveline = {};\ngearbox = {\n  upshift_speeds_kmh = [15.0, 50.0, 30.0];\n};\n",
     ATD_ERR_RANGE, {":4:", "invalid gearbox parameters", "gearbox.upshift_speeds_kmh",
                     "must ascend"}},
    {"downshift_above", DL_HEAD "driveline = {};\ngearbox = { downshift_speeds_kmh = [10.0, 35.0, 40.0]; };\n",
     ATD_ERR_RANGE, {":4:", "gearbox.downshift_speeds_kmh", "35 km/h",
                     "below the matching upshift speed 30 km/h"}},
    {"throttle_120", DL_HEAD "driveline = {\n  throttle = { time_s = [0.0, 1.0]; angle_deg = [0.0, 120.0]; };\n};\n",
     ATD_ERR_RANGE, {":4:", "driveline.throttle.angle_deg[1] = 120", "allowed [0, 90] deg"}},
    {"selector_x", DL_HEAD "driveline = {\n  selector = { time_s = [0.0]; position = [\"X\"]; };\n};\n",
     ATD_ERR_RANGE, {":4:", "driveline.selector.position[0] = \"X\"",
                     "allowed values \"D\", \"N\", \"R\", \"3\", \"2\", \"1\""}},
    {"times_decrease", "kind = \"rig\";\nduration_s = 5.0;\nrig = {\n  pump_torque = {\n"
                       "    time_s = [0.0, 2.0,\n              1.0];\n"
                       "    torque_Nm = [50.0, 100.0, 80.0];\n  };\n};\n",
     ATD_ERR_RANGE, {":6:", "rig.pump_torque.time_s[2] = 1", "must not decrease", "2 s"}},
    {"length_mismatch", "kind = \"rig\";\nduration_s = 5.0;\nrig = {\n"
                        "  pump_torque = { time_s = [0.0, 2.0]; torque_Nm = [50.0, 100.0, 80.0]; };\n};\n",
     ATD_ERR_RANGE, {":4:", "rig.pump_torque.torque_Nm has 3 elements",
                     "rig.pump_torque.time_s has 2", "same length"}},
    {"triple_step", "kind = \"rig\";\nduration_s = 5.0;\nrig = {\n"
                    "  pump_torque = { time_s = [0.0, 1.0, 1.0, 1.0]; torque_Nm = [50.0, 60.0, 70.0, 80.0]; };\n};\n",
     ATD_ERR_RANGE, {":4:", "rig.pump_torque.time_s[3] = 1", "at most two may share a time"}},
    {"empty_profile", "kind = \"rig\";\nduration_s = 5.0;\nrig = {\n"
                      "  pump_torque = { time_s = []; torque_Nm = []; };\n};\n",
     ATD_ERR_RANGE, {":4:", "rig.pump_torque.time_s has 0 elements", "allowed 1 to 100000"}},
    {"overflow", "kind = \"rig\";\nduration_s = 5.0;\nrig = {\n  turbine_load_Nm = -1e400;\n};\n",
     ATD_ERR_NONFINITE, {":4:", "rig.turbine_load_Nm = -inf", "not a finite number",
                         "[-10000, 0] N m"}},
    {"int_overflow", "kind = \"rig\";\nduration_s = 99999999999;\nrig = {};\n", ATD_ERR_RANGE,
     {":2:", "integer 99999999999 is too large", "99999999999.0"}},
    {"syntax", RIG_HEAD "t_start_s = ;\n", ATD_ERR_PARSE, {":4:", "syntax error"}},
    {"mixed_array", "kind = \"rig\";\nduration_s = 5.0;\nrig = {\n"
                    "  pump_torque = { time_s = [0.0, 2]; torque_Nm = [50.0, 100.0]; };\n};\n",
     ATD_ERR_PARSE, {":4:", "mismatched element type", "write 2.0, not 2"}},
    {"include", RIG_HEAD "@include \"other.cfg\"\n", ATD_ERR_PARSE,
     {":4:", "@include is not supported"}},
    {"missing_ref", RIG_HEAD "parameters = {\n  lockup = \"../params/nope.cfg\";\n};\n",
     ATD_ERR_IO, {":5:", "parameters.lockup", "nope.cfg", "No such file or directory"}},
    {"ref_without_group", RIG_HEAD "parameters = { lockup = \"../params/sedan.cfg\"; };\n",
     ATD_ERR_MISSING, {":4:", "sedan.cfg", "no group 'lockup'", "it holds: vehicle, gearbox"}},
    {"ref_bad_key", RIG_HEAD "parameters = { lockup = \"../params/typo.cfg\"; };\n",
     ATD_ERR_UNKNOWN_KEY, {"typo.cfg:2:", "lockup.apply_pressure_Pa",
                           "did you mean 'apply_pressure_bar'?", ":4: in parameters.lockup"}},
    {"ref_not_string", RIG_HEAD "parameters = { lockup = 3; };\n", ATD_ERR_TYPE,
     {":4:", "parameters.lockup = 3", "expected a string"}},
    {"empty", "", ATD_ERR_MISSING, {"is empty"}},
    {"binary", NULL, ATD_ERR_PARSE, {":2:", "NUL byte", "binary"}},
    {"rig_in_driveline", DL_HEAD "driveline = {};\nrig = { pump_torque_Nm = 5.0; };\n",
     ATD_ERR_INVALID, {":4:", "group 'rig'", "kind = \"driveline\""}},
    {"engine_in_rig", RIG_HEAD "engine = { cylinders = 4; };\n", ATD_ERR_INVALID,
     {":4:", "engine", "rig scenario"}},
    {"both_torques", "kind = \"rig\";\nduration_s = 5.0;\nrig = {\n"
                     "  pump_torque = { time_s = [0.0]; torque_Nm = [50.0]; };\n"
                     "  pump_torque_Nm = 5.0;\n};\n",
     ATD_ERR_INVALID, {":5:", "rig.pump_torque_Nm", "not both"}},
    {"bad_trigger", "kind = \"rig\";\nduration_s = 5.0;\nrig = {\n"
                    "  lockup = { trigger = \"sometimes\"; };\n};\n",
     ATD_ERR_RANGE, {":4:", "rig.lockup.trigger = \"sometimes\"",
                     "\"never\", \"speed_ratio\", \"time\""}},
    {"speed_ratio_range", "kind = \"rig\";\nduration_s = 5.0;\nrig = {\n"
                          "  lockup = { trigger = \"speed_ratio\"; speed_ratio = 1.2; };\n};\n",
     ATD_ERR_RANGE, {":4:", "rig.lockup.speed_ratio = 1.2", "allowed (0, 1]"}},
    {"stall_no_torque", "kind = \"rig\";\nduration_s = 5.0;\nrig = {\n  pump_torque_Nm = 0.0;\n};\n",
     ATD_ERR_RANGE, {":4:", "rig.pump_torque_Nm", "positive pump torque"}},
    {"bad_name", "name = \"fig 04/x\";\n" RIG_HEAD, ATD_ERR_RANGE,
     {":1:", "name = \"fig 04/x\"", "A-Z a-z 0-9 _ . -"}},
    {"interval_long", RIG_HEAD "output_interval_s = 6.0;\n", ATD_ERR_RANGE,
     {":4:", "output_interval_s = 6", "allowed (0, 5] s"}},
    {"too_many_gears", DL_HEAD "driveline = {};\n"
                       "gearbox = { ratios = [11.0, 10.0, 9.0, 8.0, 7.0, 6.0, 5.0, 4.0, 3.0, 2.0, 1.0]; };\n",
     ATD_ERR_RANGE, {":4:", "gearbox.ratios has 11 elements", "allowed 1 to 10"}},
    {"solver_order", RIG_HEAD "solver = { max_order = 6; };\n", ATD_ERR_RANGE,
     {":4:", "solver.max_order = 6", "allowed [1, 5]"}},
    {"rolling_no_speed", DL_HEAD "driveline = {\n  start = \"rolling_neutral\";\n  selector = \"N\";\n};\n",
     ATD_ERR_MISSING, {":3:", "driveline.initial_speed_kmh", "[0, 300] km/h"}},
    {"rolling_in_drive", DL_HEAD "driveline = {\n  start = \"rolling_neutral\";\n"
                         "  initial_speed_kmh = 80.0;\n};\n",
     ATD_ERR_RANGE, {":3:", "driveline.selector", "needs the selector in \"N\""}},
    {"speed_in_idle", DL_HEAD "driveline = { initial_speed_kmh = 80.0; };\n", ATD_ERR_INVALID,
     {":3:", "driveline.initial_speed_kmh", "only used with start = \"rolling_neutral\""}},
    {"int64_overflow", "kind = \"rig\";\nrig = {};\nduration_s = 99999999999999999999L;\n",
     ATD_ERR_RANGE, {":3:", "99999999999999999999", "too large for a 64-bit integer"}},
    {"profile_key", "kind = \"rig\";\nduration_s = 5.0;\nrig = {\n"
                    "  pump_torque = { time = [0.0]; torque_Nm = [50.0]; };\n};\n",
     ATD_ERR_UNKNOWN_KEY, {":4:", "rig.pump_torque.time", "did you mean 'time_s'?"}},
    {"bar_range", RIG_HEAD "lockup = { apply_pressure_bar = 250.0; };\n", ATD_ERR_RANGE,
     {":4:", "lockup.apply_pressure_bar = 250", "(0, 100] bar"}},
    /* Rules of atd_scenario_validate, placed at the line that set the value. */
    {"lockup_time_late", "kind = \"rig\";\nduration_s = 5.0;\nrig = {\n"
                         "  lockup = { trigger = \"time\";\n    time_s = 7.0; };\n};\n",
     ATD_ERR_RANGE, {":5:", "rig.lockup.time_s = 7", "allowed [0, 5] s"}},
    {"selector_ramp", DL_HEAD "driveline = {\n  selector = { time_s = [0.0, 1.0];\n"
                      "    position = [\"D\", \"N\"]; };\n};\n",
     ATD_ERR_RANGE, {":5:", "driveline.selector.position[1] = \"N\"", "must be a step"}},
    {"command_ramp", "kind = \"rig\";\nduration_s = 5.0;\nrig = {\n  lockup = {\n"
                     "    trigger = \"command\";\n"
                     "    command = { time_s = [0.0, 2.0]; state = [\"off\", \"on\"]; };\n  };\n};\n",
     ATD_ERR_RANGE, {":6:", "rig.lockup.command.state[1] = \"on\"", "must be a step"}},
    {"solver_events", RIG_HEAD "solver = {\n  max_events_per_instant = 0;\n};\n", ATD_ERR_RANGE,
     {":5:", "solver.max_events_per_instant = 0", "allowed [1, 1000000]"}},
    {"solver_unknown", RIG_HEAD "solver = { max_event = 5; };\n", ATD_ERR_UNKNOWN_KEY,
     {":4:", "solver.max_event", "did you mean 'max_events'?"}},
    {"solver_long", RIG_HEAD "solver = { max_events = 3000000000L; };\n", ATD_ERR_RANGE,
     {":4:", "solver.max_events = 3000000000", "allowed [0, 2000000000]"}},
};

static void test_bad_inputs(atd_ctx *ctx)
{
    write_text("params/typo.cfg", "lockup = {\n  apply_pressure_Pa = 6.0e5;\n};\n");
    size_t n = sizeof bad_cases / sizeof bad_cases[0];
    ATD_CHECK(n >= 25);
    for (size_t i = 0; i < n; i++) {
        const bad_case *c = &bad_cases[i];
        char rel[128], path[512];
        snprintf(rel, sizeof rel, "scen/%s.cfg", c->name);
        path_in(path, sizeof path, rel);
        if (c->content != NULL) {
            write_text(rel, c->content);
        } else {
            static const char bin[] = "kind = \"rig\";\nduration_s = 5\0.0;\n";
            write_bytes(rel, bin, sizeof bin - 1);
        }
        atd_ctx_clear(ctx);
        atd_scenario *s = atd_scenario_load(ctx, path);
        ATD_CHECK(s == NULL);
        atd_scenario_destroy(s);
        if (atd_ctx_status(ctx) != c->status) {
            fprintf(stderr, "  case %s: status %s, expected %s: %s\n", c->name,
                    atd_status_name(atd_ctx_status(ctx)), atd_status_name(c->status),
                    atd_ctx_message(ctx));
        }
        ATD_CHECK_STATUS(atd_ctx_status(ctx), c->status);
        if (getenv("ATD_TEST_VERBOSE") != NULL) {
            printf("%-18s %s\n", c->name, atd_ctx_message(ctx));
        }
        check_message(ctx, c->name, path);
        for (size_t k = 0; k < 4; k++) {
            check_message(ctx, c->name, c->needle[k]);
        }
        /* `atdrive check` reports the same problem. */
        char summary[64];
        ATD_CHECK_STATUS(atd_check_file(ctx, path, summary, sizeof summary), c->status);
        ATD_CHECK(summary[0] == '\0');
    }

    /* The largest profile allowed, and one point more. */
    for (int extra = 0; extra < 2; extra++) {
        int n_pts = 100000 + extra;
        size_t cap = (size_t)n_pts * 24 + 256;
        char *text = malloc(cap);
        size_t used = (size_t)snprintf(text, cap, "kind = \"rig\";\nduration_s = 5.0;\n"
                                                  "rig = { pump_torque = {\ntime_s = [");
        for (int i = 0; i < n_pts; i++) {
            used += (size_t)snprintf(text + used, cap - used, "%s%.4f", i ? "," : "", i * 1e-4);
        }
        used += (size_t)snprintf(text + used, cap - used, "];\ntorque_Nm = [");
        for (int i = 0; i < n_pts; i++) {
            used += (size_t)snprintf(text + used, cap - used, "%s%d.5", i ? "," : "", 50 + i % 7);
        }
        snprintf(text + used, cap - used, "]; }; };\n");
        write_text("scen/big.cfg", text);
        free(text);
        char big[512];
        path_in(big, sizeof big, "scen/big.cfg");
        atd_scenario *s = atd_scenario_load(ctx, big);
        if (extra == 0) {
            ATD_CHECK(s != NULL && s->rig.pump_torque_Nm.n == 100000);
            if (s != NULL) {
                ATD_CHECK_CLOSE(atd_profile_eval(&s->rig.pump_torque_Nm, 1.00005), 55.0, 1e-12,
                                0);
                ATD_CHECK_CLOSE(atd_profile_next_break(&s->rig.pump_torque_Nm, 9.99985), 9.9999,
                                1e-15, 0);
            }
        } else {
            ATD_CHECK(s == NULL);
            ATD_CHECK_STATUS(atd_ctx_status(ctx), ATD_ERR_RANGE);
            check_message(ctx, "big", ":4:");
            check_message(ctx, "big", "rig.pump_torque.time_s has 100001 elements");
            check_message(ctx, "big", "allowed 1 to 100000");
        }
        atd_scenario_destroy(s);
    }

    /* Problems with the file itself. */
    char path[512];
    path_in(path, sizeof path, "scen/does_not_exist.cfg");
    ATD_CHECK(atd_scenario_load(ctx, path) == NULL);
    ATD_CHECK_STATUS(atd_ctx_status(ctx), ATD_ERR_IO);
    check_message(ctx, "missing file", path);
    check_message(ctx, "missing file", "No such file or directory");

    path_in(path, sizeof path, "scen");
    ATD_CHECK(atd_scenario_load(ctx, path) == NULL);
    ATD_CHECK_STATUS(atd_ctx_status(ctx), ATD_ERR_IO);
    check_message(ctx, "directory", "is a directory");

    /* 17 MiB (sparse): refused before reading. */
    path_in(path, sizeof path, "scen/huge.cfg");
    int fd = open(path, O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ATD_CHECK(fd >= 0 && ftruncate(fd, 17L * 1024 * 1024) == 0);
    if (fd >= 0) {
        close(fd);
    }
    ATD_CHECK(atd_scenario_load(ctx, path) == NULL);
    ATD_CHECK_STATUS(atd_ctx_status(ctx), ATD_ERR_IO);
    check_message(ctx, "huge", path);
    check_message(ctx, "huge", "larger than 16 MiB");
    unlink(path);

    ATD_CHECK(atd_scenario_load(ctx, NULL) == NULL);
    ATD_CHECK_STATUS(atd_ctx_status(ctx), ATD_ERR_INVALID);
    ATD_CHECK(atd_scenario_load(NULL, path) == NULL); /* a NULL ctx is accepted */
}

/* Paths in `parameters` are relative to the scenario's directory, not the working directory,
 * and absolute paths are used as they are. */
static void test_paths(atd_ctx *ctx)
{
    char abs_ref[512], content[1024], path[512];
    path_in(abs_ref, sizeof abs_ref, "params/lockup_test.cfg");
    snprintf(content, sizeof content,
             "kind = \"rig\"; duration_s = 1.0; rig = {};\n"
             "parameters = { lockup = \"%s\"; };\n", abs_ref);
    write_text("scen/deep/abs.cfg", content);
    path_in(path, sizeof path, "scen/deep/abs.cfg");
    atd_scenario *s = atd_scenario_load(ctx, path);
    ATD_CHECK(s != NULL);
    if (s != NULL) {
        ATD_CHECK(s->lockup.faces == 3);
        atd_scenario_destroy(s);
    }
    write_text("scen/deep/rel.cfg", "kind = \"rig\"; duration_s = 1.0; rig = {};\n"
                                    "parameters = { lockup = \"../../params/lockup_test.cfg\"; };\n");
    path_in(path, sizeof path, "scen/deep/rel.cfg");
    s = atd_scenario_load(ctx, path);
    ATD_CHECK(s != NULL);
    if (s != NULL) {
        ATD_CHECK_CLOSE(s->lockup.ramp_time_s, 0.8, 0, 0);
        atd_scenario_destroy(s);
    }
    /* The same reference one level up no longer resolves: the directory counts, not the cwd. */
    write_text("scen/deep/wrong.cfg", "kind = \"rig\"; duration_s = 1.0; rig = {};\n"
                                      "parameters = { lockup = \"../params/lockup_test.cfg\"; };\n");
    path_in(path, sizeof path, "scen/deep/wrong.cfg");
    ATD_CHECK(atd_scenario_load(ctx, path) == NULL);
    ATD_CHECK_STATUS(atd_ctx_status(ctx), ATD_ERR_IO);
    check_message(ctx, "wrong relative", "scen/deep/../params/lockup_test.cfg");
}

/* ---------------------------------------------------------------------------------------- */

static int count_partials(const char *dir_rel)
{
    char dir[512];
    path_in(dir, sizeof dir, dir_rel);
    DIR *d = opendir(dir);
    int n = 0;
    struct dirent *e;
    while (d && (e = readdir(d)) != NULL) {
        n += strstr(e->d_name, ".partial-") != NULL;
    }
    if (d) {
        closedir(d);
    }
    return n;
}

static void test_csv(atd_ctx *ctx)
{
    static const atd_var cols[] = {{"time_s", "s", "time"},
                                   {"speed_ratio", "-", "SR"},
                                   {"flow_m3_s", "m3/s", "Q"}};
    char path[512];
    path_in(path, sizeof path, "out");
    mkdir(path, 0755);
    path_in(path, sizeof path, "out/run.csv");
    atd_csv *csv = atd_csv_open(ctx, path, cols, 3);
    ATD_CHECK(csv != NULL);
    ATD_CHECK(access(path, F_OK) != 0); /* nothing under the final name before commit */
    ATD_CHECK(count_partials("out") == 1);
    double r1[] = {0.0, 0.5, 0.0213};
    double r2[] = {0.001, NAN, INFINITY};
    double r3[] = {2.385, -INFINITY, 1.0 / 3.0};
    ATD_CHECK_STATUS(atd_csv_row(csv, r1), ATD_OK);
    ATD_CHECK_STATUS(atd_csv_row(csv, r2), ATD_OK);
    ATD_CHECK_STATUS(atd_csv_row(csv, r3), ATD_OK);
    ATD_CHECK_STATUS(atd_csv_commit(csv), ATD_OK);
    ATD_CHECK(count_partials("out") == 0);
    FILE *f = fopen(path, "r");
    ATD_CHECK(f != NULL);
    if (f != NULL) {
        char buf[512];
        size_t n = fread(buf, 1, sizeof buf - 1, f);
        buf[n] = '\0';
        fclose(f);
        ATD_CHECK(strcmp(buf, "time_s,speed_ratio,flow_m3_s\n"
                              "0,0.5,0.0213\n"
                              "0.001,nan,inf\n"
                              "2.385,-inf,0.3333333333333333\n") == 0);
    }

    path_in(path, sizeof path, "out/aborted.csv");
    csv = atd_csv_open(ctx, path, cols, 3);
    ATD_CHECK(csv != NULL);
    ATD_CHECK_STATUS(atd_csv_row(csv, r1), ATD_OK);
    atd_csv_abort(csv);
    ATD_CHECK(access(path, F_OK) != 0);
    ATD_CHECK(count_partials("out") == 0);
    atd_csv_abort(NULL);
    ATD_CHECK_STATUS(atd_csv_commit(NULL), ATD_ERR_INVALID);

    path_in(path, sizeof path, "no_such_dir/run.csv");
    ATD_CHECK(atd_csv_open(ctx, path, cols, 3) == NULL);
    ATD_CHECK_STATUS(atd_ctx_status(ctx), ATD_ERR_IO);
    check_message(ctx, "csv dir", path);
    check_message(ctx, "csv dir", "No such file or directory");
    ATD_CHECK(atd_csv_open(ctx, path, cols, 0) == NULL);
    ATD_CHECK_STATUS(atd_ctx_status(ctx), ATD_ERR_INVALID);
}

/* The output columns of both assemblies are found by name; unknown names are not. */
static void test_output_columns(void)
{
    size_t ny = 0;
    const atd_var *v = atd_scenario_outputs(ATD_SCENARIO_DRIVELINE, &ny);
    ATD_CHECK(v != NULL && ny > 10);
    for (size_t i = 0; v != NULL && i < ny; i++) {
        ATD_CHECK(atd_var_find(v, ny, v[i].name) == (int)i);
    }
    ATD_CHECK(atd_var_find(v, ny, "flow_m3_s") >= 0);
    ATD_CHECK(atd_var_find(v, ny, "flow") == -1);
    ATD_CHECK(atd_var_find(v, ny, NULL) == -1);
    ATD_CHECK(atd_var_find(NULL, ny, "flow_m3_s") == -1);
    const atd_var *r = atd_scenario_outputs(ATD_SCENARIO_RIG, &ny);
    ATD_CHECK(atd_var_find(r, ny, "vehicle_speed_m_s") == -1);
    ATD_CHECK(atd_var_find(r, ny, "turbine_speed_rad_s") >= 0);
}

int main(void)
{
    snprintf(tmp_root, sizeof tmp_root, "/tmp/atd_test_scenario_XXXXXX");
    if (mkdtemp(tmp_root) == NULL) {
        perror("mkdtemp");
        return 2;
    }
    char dir[512];
    path_in(dir, sizeof dir, "params");
    mkdir(dir, 0755);
    path_in(dir, sizeof dir, "scen");
    mkdir(dir, 0755);
    path_in(dir, sizeof dir, "scen/deep");
    mkdir(dir, 0755);
    write_text("params/lockup_test.cfg", lockup_file);
    write_text("params/sedan.cfg", sedan_file);

    atd_ctx *ctx = atd_ctx_create();
    test_profiles();
    test_output_columns();
    test_valid_rig(ctx);
    test_valid_driveline(ctx);
    test_rolling_start(ctx);
    test_repo_scenarios(ctx);
    test_create(ctx);
    test_validate(ctx);
    test_section_docs();
    test_repo_params(ctx);
    test_bad_inputs(ctx);
    test_paths(ctx);
    test_csv(ctx);
    atd_ctx_destroy(ctx);

    nftw(tmp_root, remove_entry, 16, FTW_DEPTH | FTW_PHYS);
    ATD_TEST_END();
}
