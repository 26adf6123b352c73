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

int atd_sf_read_driveline(const atd_cfg *l, const config_setting_t *g, atd_scenario *s)
{
    static const char *const grammar[] = {"start", "throttle", "throttle_deg", "brake",
                                          "brake_Nm", "selector", "cycle"};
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
