/* Scenario files: the groups of the two assemblies, `rig` (with its lock-up trigger and start
 * keys) and `driveline` (with its cycle), read on the strict libconfig reader with the helpers
 * of the scenario grammar (scenario_file.c, io/scenario_read.h). Format: docs/file-formats.md. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "atdrive/cycle.h"
#include "atdrive/io.h"
#include "atdrive/status.h"
#include "io/scenario_read.h"

static int read_lockup_trigger(const atd_cfg *l, const config_setting_t *g,
                               const atd_scenario *s, atd_rig_def *rig)
{
    static const char *const keys[] = {"trigger", "speed_ratio", "time_s", "command"};
    /* The names in the order never, speed_ratio, time, command (k below). */
    const atd_choice_key *triggers = atd_scenario_choice_key("rig.lockup.trigger");
    const atd_param_table *t = atd_scenario_rig_lockup_table();
    int rc = atd_cfg_open_group(
        l, g, "{ trigger = \"never\" | \"speed_ratio\" | \"time\" | \"command\"; ... }", keys, 4);
    if (rc != ATD_OK) {
        return rc;
    }
    const config_setting_t *trig = atd_cfg_member(g, "trigger");
    const config_setting_t *srs = atd_cfg_member(g, "speed_ratio");
    const config_setting_t *ts = atd_cfg_member(g, "time_s");
    const config_setting_t *cmd = atd_cfg_member(g, "command");
    if (trig == NULL) {
        return atd_cfg_missing(l, g, "trigger",
                               "allowed values \"never\", \"speed_ratio\", \"time\", \"command\"");
    }
    size_t k = 0;
    if ((rc = atd_cfg_read_choice(l, trig, triggers->names, triggers->n, &k)) != ATD_OK) {
        return rc;
    }
    rig->lockup_trigger = (atd_lockup_trigger)triggers->values[k];
    if (k != 1 && srs != NULL) {
        return atd_cfg_not_here(l, srs, "only used with trigger = \"speed_ratio\"");
    }
    if (k != 2 && ts != NULL) {
        return atd_cfg_not_here(l, ts, "only used with trigger = \"time\"");
    }
    if (k != 3 && cmd != NULL) {
        return atd_cfg_not_here(l, cmd, "only used with trigger = \"command\"");
    }
    char what[192], range[ATD_SF_RANGE_LEN];
    if (k == 1 && srs == NULL) {
        snprintf(what, sizeof what, "required with trigger = \"speed_ratio\"; allowed %s",
                 atd_sf_range_of(t, "speed_ratio", range, sizeof range));
        return atd_cfg_missing(l, g, "speed_ratio", what);
    }
    if (k == 2 && ts == NULL) {
        snprintf(what, sizeof what, "required with trigger = \"time\"; allowed [%.6g, %.6g] s",
                 s->t_start_s, s->t_start_s + s->duration_s);
        return atd_cfg_missing(l, g, "time_s", what);
    }
    if (k == 3 && cmd == NULL) {
        return atd_cfg_missing(l, g, "command",
                               "required with trigger = \"command\": a profile { time_s = [ ... "
                               "]; state = [\"off\", \"on\", ... ]; }");
    }
    if (k == 3) {
        return atd_sf_read_profile(l, cmd, atd_profile_spec_of(ATD_PROF_LOCKUP_COMMAND),
                            &rig->lockup_command);
    }
    rc = atd_cfg_read_key(l, g, t, "speed_ratio", rig);
    return rc == ATD_OK ? atd_cfg_read_key(l, g, t, "time_s", rig) : rc;
}

/* The keys that only a start of the given name uses: each must be given with it and not
 * without it. */
static int read_start_keys(const atd_cfg *l, const config_setting_t *g, const atd_param_table *t,
                           const char *const *keys, size_t n, int with, const char *start_text,
                           const char *not_here_text, void *base)
{
    int rc = ATD_OK;
    for (size_t i = 0; i < n && rc == ATD_OK; i++) {
        const config_setting_t *m = atd_cfg_member(g, keys[i]);
        if (!with && m != NULL) {
            rc = atd_cfg_not_here(l, m, not_here_text);
        } else if (with && m == NULL) {
            char what[192], range[ATD_SF_RANGE_LEN];
            snprintf(what, sizeof what, "required with %s; allowed %s", start_text,
                     atd_sf_range_of(t, keys[i], range, sizeof range));
            rc = atd_cfg_missing(l, g, keys[i], what);
        } else if (m != NULL) {
            rc = atd_cfg_read_key(l, g, t, keys[i], base);
        }
    }
    return rc;
}

int atd_sf_read_rig(const atd_cfg *l, const config_setting_t *g, atd_scenario *s)
{
    static const char *const grammar[] = {"start", "pump_torque", "pump_torque_Nm", "lockup"};
    const atd_choice_key *starts = atd_scenario_choice_key("rig.start");
    static const char *const initial[] = {"initial_pump_speed_rpm", "initial_turbine_speed_rpm",
                                          "initial_flow_m3_s"};
    const atd_param_table *t = atd_scenario_rig_table();
    atd_rig_def *rig = &s->rig;
    int rc = atd_cfg_expect_group(l, g, "{ start = ...; pump_torque = ...; ... }");
    if (rc == ATD_OK) {
        rc = atd_sf_check_section_keys(l, g, t, grammar, sizeof grammar / sizeof grammar[0]);
    }
    const config_setting_t *m;
    if (rc == ATD_OK && (m = atd_cfg_member(g, "start"))) {
        size_t k = 0;
        if ((rc = atd_cfg_read_choice(l, m, starts->names, starts->n, &k)) == ATD_OK) {
            rig->start = (atd_rig_start)starts->values[k];
        }
    }
    if (rc == ATD_OK) {
        rc = atd_sf_read_input(l, g, atd_profile_spec_of(ATD_PROF_PUMP_TORQUE), &rig->pump_torque_Nm);
    }
    if (rc == ATD_OK) {
        rc = atd_cfg_read_key(l, g, t, "turbine_load_Nm", rig);
    }
    if (rc == ATD_OK) {
        rc = atd_cfg_read_key(l, g, t, "turbine_brake", rig);
    }
    if (rc == ATD_OK && (m = atd_cfg_member(g, "lockup"))) {
        rc = read_lockup_trigger(l, m, s, rig);
    }
    if (rc == ATD_OK) {
        rc = read_start_keys(l, g, t, initial, 3, rig->start == ATD_RIG_START_STATE,
                             "start = \"state\"",
                             "only used with start = \"state\" (start = \"stall\" computes the "
                             "initial speeds and flow)", rig);
    }
    return rc;
}

/* driveline.cycle = "FILE": the cycle file (relative to the scenario's folder) becomes the
 * speed trace the driver follows and the grade; without duration_s in the file the run is
 * the whole cycle, from its first point. The throttle and brake come from the driver, so
 * their profiles may not be given. */
static int read_cycle(const atd_cfg *l, const config_setting_t *g, const config_setting_t *m,
                      atd_scenario *s)
{
    static const char *const driver_set[] = {"throttle", "throttle_deg", "brake", "brake_Nm"};
    for (size_t i = 0; i < sizeof driver_set / sizeof driver_set[0]; i++) {
        const config_setting_t *p = atd_cfg_member(g, driver_set[i]);
        if (p != NULL) {
            return atd_cfg_fail(l, p, ATD_ERR_INVALID, "%s: not used with driveline.cycle (the "
                                "driver model sets throttle and brake); remove one of them",
                                atd_cfg_key_path(p).s);
        }
    }
    const char *ref;
    int rc = atd_cfg_read_string(l, m, "a cycle file (docs/file-formats.md section 9)", &ref);
    char path[ATD_CFG_PATH_LEN];
    if (rc == ATD_OK) {
        rc = atd_sf_resolve_path(l, m, ref, path, sizeof path);
    }
    if (rc != ATD_OK) {
        return rc;
    }
    atd_cycle *c = atd_cycle_load(l->ctx, path);
    if (c == NULL) {
        atd_ctx_prefix(l->ctx, "%s:%u: in driveline.cycle = \"%s\": ", l->path, atd_cfg_line(m),
                       ref);
        return atd_ctx_status(l->ctx);
    }
    const config_setting_t *root = config_setting_parent(g); /* driveline is top-level */
    int own_times = atd_cfg_member(root, "duration_s") != NULL;
    double t0 = s->t_start_s, dur = s->duration_s;
    rc = atd_cycle_apply(l->ctx, c, s);
    if (rc == ATD_OK && own_times) {
        s->t_start_s = t0;
        s->duration_s = dur;
    } else if (rc == ATD_OK && atd_cfg_member(root, "output_interval_s") == NULL &&
               s->output_interval_s > s->duration_s) {
        s->output_interval_s = s->duration_s;
    }
    if (rc != ATD_OK) {
        atd_ctx_prefix(l->ctx, "%s:%u: driveline.cycle: ", l->path, atd_cfg_line(m));
    }
    atd_cycle_destroy(c);
    return rc;
}

/* driveline.grade = { time_s | distance_m | distance_km = [...]; grade | grade_percent |
 * grade_deg = [...]; }: the road grade over time or over the distance driven, as rise over
 * run, in percent or as the road's angle (docs/file-formats.md section 4). With a cycle whose
 * file gives a grade, refused: one source of the grade. */
static int read_grade(const atd_cfg *l, const config_setting_t *g, atd_scenario *s,
                      int cycle_has_grade)
{
    static const atd_param_desc x[] = {
        {.key = "time_s", .kind = ATD_PARAM_REAL, .scale = 1.0, .min = -ATD_SCENARIO_TIME_MAX_S,
         .max = ATD_SCENARIO_TIME_MAX_S, .unit = "s"},
        {.key = "distance_m", .kind = ATD_PARAM_REAL, .scale = 1.0, .min = 0.0, .max = 1e7,
         .unit = "m"},
        {.key = "distance_km", .kind = ATD_PARAM_REAL, .scale = 1000.0, .min = 0.0, .max = 1e4,
         .unit = "km"}};
    /* atan(0.3) = 16.699 deg: the bounds of the three forms are one grade. */
    static const atd_param_desc y[] = {
        {.key = "grade", .kind = ATD_PARAM_REAL, .scale = 1.0, .min = -ATD_CYCLE_MAX_GRADE,
         .max = ATD_CYCLE_MAX_GRADE, .unit = "-"},
        {.key = "grade_percent", .kind = ATD_PARAM_REAL, .scale = 0.01,
         .min = -100.0 * ATD_CYCLE_MAX_GRADE, .max = 100.0 * ATD_CYCLE_MAX_GRADE, .unit = "%"},
        {.key = "grade_deg", .kind = ATD_PARAM_REAL, .scale = ATD_DEG, .min = -16.69,
         .max = 16.69, .unit = "deg"}};
    if (cycle_has_grade) {
        return atd_cfg_fail(l, g, ATD_ERR_INVALID, "%s: the cycle file of driveline.cycle "
                            "gives the grade already; remove one of them",
                            atd_cfg_key_path(g).s);
    }
    const atd_sf_profile_keys keys = {x, 3, y, 3};
    atd_driveline_def *d = &s->driveline;
    size_t ix = 0, iy = 0;
    int rc = atd_sf_read_profile_of(l, g, atd_profile_spec_of(ATD_PROF_GRADE), &keys, &d->grade,
                                    &ix, &iy);
    if (rc == ATD_OK) {
        d->grade_over_distance = ix > 0;
        for (size_t i = 0; iy == 2 && i < d->grade.n; i++) {
            d->grade.value[i] = tan(d->grade.value[i]);
        }
    }
    return rc;
}

int atd_sf_read_driveline(const atd_cfg *l, const config_setting_t *g, atd_scenario *s)
{
    static const char *const grammar[] = {"start", "throttle", "throttle_deg", "brake",
                                          "brake_Nm", "selector", "cycle", "grade"};
    const atd_choice_key *starts = atd_scenario_choice_key("driveline.start");
    static const char *const rolling[] = {"initial_speed_kmh"};
    const atd_param_table *t = atd_scenario_driveline_table();
    atd_driveline_def *d = &s->driveline;
    int rc = atd_cfg_expect_group(l, g, "{ start = ...; throttle = ...; ... }");
    if (rc == ATD_OK) {
        rc = atd_sf_check_section_keys(l, g, t, grammar, sizeof grammar / sizeof grammar[0]);
    }
    const config_setting_t *m;
    if (rc == ATD_OK && (m = atd_cfg_member(g, "start"))) {
        size_t k = 0;
        if ((rc = atd_cfg_read_choice(l, m, starts->names, starts->n, &k)) == ATD_OK) {
            d->start = (atd_driveline_start)starts->values[k];
        }
    }
    if (rc == ATD_OK) {
        rc = read_start_keys(l, g, t, rolling, 1, d->start == ATD_DRIVELINE_START_ROLLING_NEUTRAL,
                             "start = \"rolling_neutral\"",
                             "only used with start = \"rolling_neutral\"", d);
    }
    if (rc == ATD_OK && (m = atd_cfg_member(g, "cycle")) != NULL) {
        rc = read_cycle(l, g, m, s);
    }
    if (rc == ATD_OK && (m = atd_cfg_member(g, "grade")) != NULL) {
        rc = read_grade(l, m, s, atd_cfg_member(g, "cycle") != NULL && d->grade.n > 0);
    }
    if (rc == ATD_OK) {
        rc = atd_sf_read_input(l, g, atd_profile_spec_of(ATD_PROF_THROTTLE), &d->throttle_deg);
    }
    if (rc == ATD_OK) {
        rc = atd_sf_read_input(l, g, atd_profile_spec_of(ATD_PROF_BRAKE), &d->brake_Nm);
    }
    if (rc == ATD_OK) {
        rc = atd_sf_read_input(l, g, atd_profile_spec_of(ATD_PROF_SELECTOR), &d->selector);
    }
    if (rc == ATD_OK) {
        rc = atd_cfg_read_key(l, g, t, "lockup_enabled", d);
    }
    return rc;
}

/* The scenario's converter group: its parameters (the converter's table) and the converter
 * model's keys, model = "dynamic" | "table", table = "FILE" (a converter table file,
 * docs/file-formats.md section 8c, relative to the scenario's folder) and lag_s, the last two
 * with model = "table" only. */
int atd_sf_read_converter(const atd_cfg *l, const config_setting_t *g, const atd_param_table *t,
                          atd_scenario *s)
{
    static const char *const model_keys[] = {"model", "table", "lag_s"};
    static const char *const models[] = {"dynamic", "table"};
    atd_converter_model *cm = &s->converter_model;
    int rc = atd_sf_check_section_keys(l, g, t, model_keys, 3);
    int count = config_setting_length(g);
    for (int i = 0; i < count && rc == ATD_OK; i++) {
        const config_setting_t *m = config_setting_get_elem(g, (unsigned)i);
        const atd_param_desc *d = atd_param_find(t, config_setting_name(m));
        if (d != NULL) {
            rc = atd_cfg_read_param(l, m, t, d, &s->converter);
        }
    }
    const config_setting_t *model = atd_cfg_member(g, "model");
    const config_setting_t *table = atd_cfg_member(g, "table");
    const config_setting_t *lag = atd_cfg_member(g, "lag_s");
    size_t k = 0;
    if (rc == ATD_OK && model != NULL) {
        rc = atd_cfg_read_choice(l, model, models, 2, &k);
    }
    if (rc != ATD_OK) {
        return rc;
    }
    if (k == 0) {
        const config_setting_t *extra = table != NULL ? table : lag;
        return extra == NULL ? ATD_OK
                             : atd_cfg_not_here(l, extra, "only used with converter.model = "
                                                          "\"table\"");
    }
    if (table == NULL) {
        return atd_cfg_missing(l, g, "table",
                               "required with model = \"table\": a converter table file "
                               "(docs/file-formats.md section 8c), e.g. the output of "
                               "`atdrive map --export csv`");
    }
    if (lag != NULL) {
        static const atd_param_desc lag_desc = {
            "lag_s", ATD_PARAM_REAL, 0, 1.0, 0.0, ATD_CONVERTER_TABLE_MAX_LAG_S, 0, 0, 0, 0, 0,
            "s", "first-order lag of the table converter's torques"};
        double v = 0.0;
        if ((rc = atd_cfg_read_real(l, lag, &lag_desc, &v)) != ATD_OK) {
            return rc;
        }
        cm->lag_s = v;
    }
    const char *ref;
    char path[ATD_CFG_PATH_LEN];
    rc = atd_cfg_read_string(l, table, "a converter table file (docs/file-formats.md section 8c)",
                             &ref);
    if (rc == ATD_OK && ref[0] == '\0') {
        rc = atd_cfg_fail(l, table, ATD_ERR_RANGE, "%s = \"\": empty path; give a converter "
                          "table file", atd_cfg_key_path(table).s);
    }
    if (rc == ATD_OK) {
        rc = atd_sf_resolve_path(l, table, ref, path, sizeof path);
    }
    if (rc == ATD_OK && strlen(path) >= sizeof cm->table_path) {
        rc = atd_cfg_fail(l, table, ATD_ERR_RANGE, "%s: the path is longer than %zu characters",
                          atd_cfg_key_path(table).s, sizeof cm->table_path - 1);
    }
    if (rc != ATD_OK) {
        return rc;
    }
    rc = atd_converter_table_load(l->ctx, path, &cm->table);
    if (rc != ATD_OK) {
        atd_ctx_prefix(l->ctx, "%s:%u: in %s = \"%s\": ", l->path, atd_cfg_line(table),
                       atd_cfg_key_path(table).s, ref);
        return rc;
    }
    cm->kind = ATD_CONVERTER_TABLE;
    snprintf(cm->table_path, sizeof cm->table_path, "%s", path);
    return ATD_OK;
}
