/* The scenario description: defaults, the component registry, the descriptor tables of the
 * scenario's own keys and profiles, and atd_scenario_validate, the one set of scenario rules
 * that a scenario built in code and one read from a file both pass (atd_assembly_create and
 * atd_scenario_load apply it).
 *
 * Where a rule lives: a range of one value is an entry of a descriptor table (the components'
 * own tables, or the tables below for the solver, rig and driveline keys); the file reader
 * checks each value against its entry as it reads it (so that the message has the line of
 * the value), and atd_scenario_validate checks the whole struct against the same entries.
 * What relates several values (a component's cross-field rules, an output interval within the
 * duration, the order of profile times, the rules of a start) is checked here only. */
#include <ctype.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "atdrive/cycle.h"
#include "atdrive/status.h"
#include "core/params_internal.h"
#include "model/scenario_internal.h"
#include "solver/options.h"

#if defined(__GNUC__)
#define ATD_PRINTF(f, a) __attribute__((format(printf, f, a)))
#else
#define ATD_PRINTF(f, a)
#endif

#define KEY_LEN 256
#define WHERE_LEN 1200
#define MSG_LEN 1024

/* ------------------------------------------------------------------------------------------
 * The component registry: to add a component, add its parameter struct to atd_scenario and
 * a row here; the reader, `atdrive check` and atd_scenario_validate follow the table. */

static void tc_defaults(void *p)
{
    atd_converter_params_default(p);
}
static void lockup_defaults(void *p)
{
    atd_lockup_params_default(p);
}
static void engine_defaults(void *p)
{
    atd_engine_params_default(p);
}
static void gearbox_defaults(void *p)
{
    atd_gearbox_params_default(p);
}
static void vehicle_defaults(void *p)
{
    atd_vehicle_params_default(p);
}
static void driver_defaults(void *p)
{
    atd_driver_params_default(p);
}
/* The converter and engine validate while precomputing their derived constants. */
static int tc_validate(atd_ctx *ctx, const void *p)
{
    atd_converter scratch;
    return atd_converter_init(ctx, &scratch, p);
}
static int lockup_validate(atd_ctx *ctx, const void *p)
{
    return atd_lockup_params_validate(ctx, p);
}
static int engine_validate(atd_ctx *ctx, const void *p)
{
    atd_engine scratch;
    return atd_engine_init(ctx, &scratch, p);
}
static int gearbox_validate(atd_ctx *ctx, const void *p)
{
    return atd_gearbox_params_validate(ctx, p);
}
static int vehicle_validate(atd_ctx *ctx, const void *p)
{
    return atd_vehicle_params_validate(ctx, p);
}
static int driver_validate(atd_ctx *ctx, const void *p)
{
    return atd_driver_params_validate(ctx, p);
}

static const atd_component components[] = {
    {"converter", atd_converter_param_table, offsetof(atd_scenario, converter), tc_defaults,
     tc_validate, 1},
    {"lockup", atd_lockup_param_table, offsetof(atd_scenario, lockup), lockup_defaults,
     lockup_validate, 1},
    {"engine", atd_engine_param_table, offsetof(atd_scenario, engine), engine_defaults,
     engine_validate, 0},
    {"gearbox", atd_gearbox_param_table, offsetof(atd_scenario, gearbox), gearbox_defaults,
     gearbox_validate, 0},
    {"vehicle", atd_vehicle_param_table, offsetof(atd_scenario, vehicle), vehicle_defaults,
     vehicle_validate, 0},
    {"driver", atd_driver_param_table, offsetof(atd_scenario, driver), driver_defaults,
     driver_validate, 0},
};
#define N_COMPONENTS (sizeof components / sizeof components[0])

const atd_component *atd_components(size_t *n)
{
    *n = N_COMPONENTS;
    return components;
}

const atd_component *atd_component_find(const char *group)
{
    for (size_t i = 0; i < N_COMPONENTS; i++) {
        if (strcmp(components[i].group, group) == 0) {
            return &components[i];
        }
    }
    return NULL;
}

void *atd_component_params(atd_scenario *s, const atd_component *c)
{
    return (unsigned char *)s + c->offset;
}

const void *atd_component_params_const(const atd_scenario *s, const atd_component *c)
{
    return (const unsigned char *)s + c->offset;
}

void *atd_scenario_params(atd_scenario *s, const char *group, const atd_param_table **table)
{
    const atd_component *c = s != NULL && group != NULL ? atd_component_find(group) : NULL;
    if (table != NULL) {
        *table = c != NULL ? c->table() : NULL;
    }
    return c != NULL ? atd_component_params(s, c) : NULL;
}

/* ------------------------------------------------------------------------------------------
 * The scenario's own keys */

static const atd_param_desc top_entries[] = {
    ATD_REAL(atd_scenario, t_start_s, "t_start_s", 1.0, -ATD_SCENARIO_TIME_MAX_S,
             ATD_SCENARIO_TIME_MAX_S, 0, 0, "s", "start time"),
    ATD_REAL(atd_scenario, duration_s, "duration_s", 1.0, 0.0, ATD_SCENARIO_TIME_MAX_S, 1, 0,
             "s", "simulated time"),
    ATD_REAL(atd_scenario, output_interval_s, "output_interval_s", 1.0, 0.0,
             ATD_SCENARIO_TIME_MAX_S, 1, 0, "s",
             "interval of the output rows; at most duration_s"),
};
static const atd_param_table top_table = {"", top_entries,
                                          sizeof top_entries / sizeof top_entries[0]};

static const atd_param_desc rig_entries[] = {
    ATD_REAL(atd_rig_def, turbine_load_Nm, "turbine_load_Nm", 1.0, -1.0e4, 0.0, 0, 0, "N m",
             "dynamometer torque on the turbine while it turns (a load: <= 0)"),
    ATD_BOOL(atd_rig_def, turbine_brake, "turbine_brake",
             "the dynamometer holds the turbine at rest while the converter torque is below "
             "|load|"),
    ATD_REAL(atd_rig_def, initial_pump_speed_rad_s, "initial_pump_speed_rpm", ATD_RPM, -2.0e4,
             2.0e4, 0, 0, "rpm", "start = \"state\": pump speed"),
    ATD_REAL(atd_rig_def, initial_turbine_speed_rad_s, "initial_turbine_speed_rpm", ATD_RPM,
             -2.0e4, 2.0e4, 0, 0, "rpm", "start = \"state\": turbine speed"),
    ATD_REAL(atd_rig_def, initial_flow_m3_s, "initial_flow_m3_s", 1.0, -1.0, 1.0, 0, 0, "m^3/s",
             "start = \"state\": torus flow"),
};
static const atd_param_table rig_table = {"rig", rig_entries,
                                          sizeof rig_entries / sizeof rig_entries[0]};

static const atd_param_desc rig_lockup_entries[] = {
    ATD_REAL(atd_rig_def, lockup_speed_ratio, "speed_ratio", 1.0, 0.0, 1.0, 1, 0, "-",
             "trigger = \"speed_ratio\": the speed ratio that commands the clutch"),
    ATD_REAL(atd_rig_def, lockup_time_s, "time_s", 1.0, -ATD_SCENARIO_TIME_MAX_S,
             ATD_SCENARIO_TIME_MAX_S, 0, 0, "s",
             "trigger = \"time\": the time that commands the clutch, within the run"),
};
static const atd_param_table rig_lockup_table = {
    "rig.lockup", rig_lockup_entries, sizeof rig_lockup_entries / sizeof rig_lockup_entries[0]};

static const atd_param_desc driveline_entries[] = {
    ATD_BOOL(atd_driveline_def, lockup_enabled, "lockup_enabled",
             "the lock-up clutch is used in its gears"),
    ATD_REAL(atd_driveline_def, initial_speed_m_s, "initial_speed_kmh", ATD_KMH, 0.0, 300.0, 0,
             0, "km/h", "start = \"rolling_neutral\": vehicle speed at t_start_s"),
};
static const atd_param_table driveline_table = {
    "driveline", driveline_entries, sizeof driveline_entries / sizeof driveline_entries[0]};

const atd_param_table *atd_scenario_top_table(void)
{
    return &top_table;
}
const atd_param_table *atd_scenario_solver_table(void)
{
    return atd_solver_opts_table();
}
const atd_param_table *atd_scenario_rig_table(void)
{
    return &rig_table;
}
const atd_param_table *atd_scenario_rig_lockup_table(void)
{
    return &rig_lockup_table;
}
const atd_param_table *atd_scenario_driveline_table(void)
{
    return &driveline_table;
}

/* ------------------------------------------------------------------------------------------
 * Keys whose values are names */

static const char *const rig_starts[] = {"stall", "state"};
static const int rig_start_values[] = {ATD_RIG_START_STALL, ATD_RIG_START_STATE};
static const char *const lockup_triggers[] = {"never", "speed_ratio", "time", "command"};
static const int lockup_trigger_values[] = {ATD_LOCKUP_NEVER, ATD_LOCKUP_AT_SPEED_RATIO,
                                            ATD_LOCKUP_AT_TIME, ATD_LOCKUP_BY_COMMAND};
static const char *const driveline_starts[] = {"idle_drive", "rolling_neutral"};
static const int driveline_start_values[] = {ATD_DRIVELINE_START_IDLE_DRIVE,
                                             ATD_DRIVELINE_START_ROLLING_NEUTRAL};

static const atd_choice_key choice_keys[] = {
    {"rig.start", ATD_SCENARIO_RIG, offsetof(atd_scenario, rig.start), rig_starts,
     rig_start_values, 2},
    {"rig.lockup.trigger", ATD_SCENARIO_RIG, offsetof(atd_scenario, rig.lockup_trigger),
     lockup_triggers, lockup_trigger_values, 4},
    {"driveline.start", ATD_SCENARIO_DRIVELINE, offsetof(atd_scenario, driveline.start),
     driveline_starts, driveline_start_values, 2},
};

const atd_choice_key *atd_scenario_choice_keys(size_t *n)
{
    *n = sizeof choice_keys / sizeof choice_keys[0];
    return choice_keys;
}

const atd_choice_key *atd_scenario_choice_key(const char *path)
{
    for (size_t i = 0; i < sizeof choice_keys / sizeof choice_keys[0]; i++) {
        if (strcmp(choice_keys[i].path, path) == 0) {
            return &choice_keys[i];
        }
    }
    return NULL;
}

/* ------------------------------------------------------------------------------------------
 * Profiles */

static const char *const selector_names[] = {"D", "N", "R", "3", "2", "1"};
static const double selector_values[] = {ATD_SELECTOR_DRIVE,    ATD_SELECTOR_NEUTRAL,
                                         ATD_SELECTOR_REVERSE,  ATD_SELECTOR_LIMIT(3),
                                         ATD_SELECTOR_LIMIT(2), ATD_SELECTOR_LIMIT(1)};
static const char *const lockup_command_names[] = {"on", "off"};
static const double lockup_command_values[] = {ATD_LOCKUP_COMMANDED, ATD_LOCKUP_RELEASED};

#define PROFILE_VALUE(key_, lo, hi, unit_)                                                   \
    {.key = (key_), .kind = ATD_PARAM_REAL, .scale = 1.0, .min = (lo), .max = (hi),         \
     .unit = (unit_)}

static const atd_profile_spec profile_specs[ATD_PROF_COUNT] = {
    [ATD_PROF_PUMP_TORQUE] = {"rig.pump_torque", "rig.pump_torque_Nm",
                              PROFILE_VALUE("torque_Nm", -1.0e4, 1.0e4, "N m"), NULL, NULL, 0,
                              NULL, offsetof(atd_scenario, rig.pump_torque_Nm)},
    [ATD_PROF_LOCKUP_COMMAND] = {"rig.lockup.command", NULL,
                                 PROFILE_VALUE("state", 0.0, 1.0, "-"), lockup_command_names,
                                 lockup_command_values, 2, "\"on\"/\"off\" strings",
                                 offsetof(atd_scenario, rig.lockup_command)},
    [ATD_PROF_THROTTLE] = {"driveline.throttle", "driveline.throttle_deg",
                           PROFILE_VALUE("angle_deg", 0.0, 90.0, "deg"), NULL, NULL, 0, NULL,
                           offsetof(atd_scenario, driveline.throttle_deg)},
    [ATD_PROF_BRAKE] = {"driveline.brake", "driveline.brake_Nm",
                        PROFILE_VALUE("torque_Nm", 0.0, 1.0e5, "N m"), NULL, NULL, 0, NULL,
                        offsetof(atd_scenario, driveline.brake_Nm)},
    [ATD_PROF_SELECTOR] = {"driveline.selector", NULL,
                           PROFILE_VALUE("position", -1.0, 13.0, "-"), selector_names,
                           selector_values, 6, "\"D\"/\"N\"/\"R\"/\"3\"/\"2\"/\"1\" strings",
                           offsetof(atd_scenario, driveline.selector)},
    [ATD_PROF_SPEED_TRACE] = {"driveline.speed_trace", NULL,
                              {.key = "speed_kmh", .kind = ATD_PARAM_REAL, .scale = ATD_KMH,
                               .min = 0.0, .max = 500.0, .unit = "km/h"},
                              NULL, NULL, 0, NULL,
                              offsetof(atd_scenario, driveline.speed_trace_m_s)},
    [ATD_PROF_GRADE] = {"driveline.grade", NULL,
                        PROFILE_VALUE("grade", -ATD_CYCLE_MAX_GRADE, ATD_CYCLE_MAX_GRADE, "-"),
                        NULL, NULL, 0, NULL, offsetof(atd_scenario, driveline.grade)},
};

static const atd_param_desc time_desc = PROFILE_VALUE("time_s", -ATD_SCENARIO_TIME_MAX_S,
                                                      ATD_SCENARIO_TIME_MAX_S, "s");

const atd_profile_spec *atd_profile_spec_of(atd_profile_id id)
{
    return id < ATD_PROF_COUNT ? &profile_specs[id] : NULL;
}

const atd_param_desc *atd_profile_time_desc(void)
{
    return &time_desc;
}

/* ------------------------------------------------------------------------------------------
 * Create, defaults, destroy */

static void free_profiles(atd_scenario *s)
{
    for (int i = 0; i < ATD_PROF_COUNT; i++) {
        atd_profile *p = (atd_profile *)((unsigned char *)s + profile_specs[i].offset);
        atd_profile_free(p);
    }
}

int atd_scenario_defaults(atd_ctx *ctx, atd_scenario *s, atd_scenario_kind kind)
{
    if (s == NULL || (kind != ATD_SCENARIO_RIG && kind != ATD_SCENARIO_DRIVELINE)) {
        return atd_ctx_error(ctx, ATD_ERR_INVALID,
                             "atd_scenario_defaults: no scenario, or unknown kind %d", (int)kind);
    }
    free_profiles(s);
    s->kind = kind;
    snprintf(s->name, sizeof s->name, "%s", kind == ATD_SCENARIO_RIG ? "rig" : "driveline");
    s->path[0] = '\0';
    s->t_start_s = 0.0;
    s->duration_s = 10.0;
    s->output_interval_s = 0.01;
    atd_solver_opts_default(&s->solver);
    for (size_t i = 0; i < N_COMPONENTS; i++) {
        components[i].set_defaults(atd_component_params(s, &components[i]));
    }
    atd_engine_map_default(&s->engine_map);
    s->rig.turbine_load_Nm = -100.0;
    s->rig.turbine_brake = 1;
    s->rig.lockup_trigger = ATD_LOCKUP_NEVER;
    s->rig.lockup_speed_ratio = 0.0;
    s->rig.lockup_time_s = 0.0;
    s->rig.start = ATD_RIG_START_STALL;
    s->rig.initial_pump_speed_rad_s = 0.0;
    s->rig.initial_turbine_speed_rad_s = 0.0;
    s->rig.initial_flow_m3_s = 0.0;
    s->driveline.lockup_enabled = 1;
    s->driveline.start = ATD_DRIVELINE_START_IDLE_DRIVE;
    s->driveline.initial_speed_m_s = 0.0;
    s->driveline.grade_over_distance = 0;
    s->converter_model.kind = ATD_CONVERTER_DYNAMIC;
    s->converter_model.lag_s = 0.0;
    s->converter_model.table_path[0] = '\0';
    s->converter_model.table.n = 0;
    if (atd_profile_set_constant(&s->rig.pump_torque_Nm, 100.0) != ATD_OK ||
        atd_profile_set_constant(&s->driveline.throttle_deg, 0.0) != ATD_OK ||
        atd_profile_set_constant(&s->driveline.brake_Nm, 0.0) != ATD_OK ||
        atd_profile_set_constant(&s->driveline.selector, ATD_SELECTOR_DRIVE) != ATD_OK) {
        return atd_ctx_error(ctx, ATD_ERR_NOMEM, "out of memory creating a scenario");
    }
    return ATD_OK;
}

void atd_scenario_destroy(atd_scenario *s)
{
    if (s == NULL) {
        return;
    }
    free_profiles(s);
    free(s);
}

atd_scenario *atd_scenario_create(atd_ctx *ctx, atd_scenario_kind kind)
{
    if (kind != ATD_SCENARIO_RIG && kind != ATD_SCENARIO_DRIVELINE) {
        atd_ctx_error(ctx, ATD_ERR_INVALID, "atd_scenario_create: unknown kind %d", (int)kind);
        return NULL;
    }
    atd_scenario *s = calloc(1, sizeof *s);
    if (s == NULL) {
        atd_ctx_error(ctx, ATD_ERR_NOMEM, "out of memory creating a scenario");
        return NULL;
    }
    if (atd_scenario_defaults(ctx, s, kind) != ATD_OK) {
        atd_scenario_destroy(s);
        return NULL;
    }
    return s;
}

atd_scenario *atd_scenario_copy(atd_ctx *ctx, const atd_scenario *src)
{
    if (src == NULL) {
        atd_ctx_error(ctx, ATD_ERR_INVALID, "atd_scenario_copy: no scenario");
        return NULL;
    }
    atd_scenario *s = malloc(sizeof *s);
    if (s == NULL) {
        atd_ctx_error(ctx, ATD_ERR_NOMEM, "out of memory copying a scenario");
        return NULL;
    }
    memcpy(s, src, sizeof *s);
    /* The profiles are the scenario's only memory of its own: each gets its own points. */
    int rc = ATD_OK;
    for (int i = 0; i < ATD_PROF_COUNT; i++) {
        size_t off = profile_specs[i].offset;
        atd_profile *p = (atd_profile *)((unsigned char *)s + off);
        const atd_profile *q = (const atd_profile *)((const unsigned char *)src + off);
        *p = (atd_profile){0, NULL, NULL};
        if (rc == ATD_OK && q->n > 0 && atd_profile_copy(p, q) != ATD_OK) {
            rc = ATD_ERR_NOMEM;
        }
    }
    if (rc != ATD_OK) {
        atd_scenario_destroy(s);
        atd_ctx_error(ctx, ATD_ERR_NOMEM, "out of memory copying a scenario");
        return NULL;
    }
    return s;
}

int atd_scenario_name_valid(const char *name)
{
    size_t n = strlen(name);
    if (n == 0 || n >= ATD_NAME_LEN || strcmp(name, ".") == 0 || strcmp(name, "..") == 0) {
        return 0;
    }
    for (const char *c = name; *c; c++) {
        if (!isalnum((unsigned char)*c) && *c != '_' && *c != '.' && *c != '-') {
            return 0;
        }
    }
    return 1;
}

/* ------------------------------------------------------------------------------------------
 * Validation */

typedef struct vctx {
    atd_ctx *ctx;
    const atd_scenario_locator *loc;
} vctx;

/* The place of key (or, when only alt is in the file, of alt) into where[len], and the key
 * as it is spelled there into spelled[len]. */
static void place(const vctx *v, const char *key, const char *alt, char *where, size_t len,
                  char *spelled, size_t spelled_len)
{
    where[0] = '\0';
    snprintf(spelled, spelled_len, "%s", key);
    if (v->loc == NULL || v->loc->locate == NULL) {
        return;
    }
    const char *found = v->loc->locate(v->loc->user, key, where, len);
    if (found != NULL) {
        snprintf(spelled, spelled_len, "%s", found);
        return;
    }
    if (alt != NULL) {
        char alt_where[WHERE_LEN];
        found = v->loc->locate(v->loc->user, alt, alt_where, sizeof alt_where);
        if (found != NULL) {
            snprintf(where, len, "%s", alt_where);
            snprintf(spelled, spelled_len, "%s", found);
        }
    }
}

/* Records "<where><key><text>" for a rule about key (alt: the key's other spelling, or the
 * key that set its bound when the file does not hold key). */
static int fail(const vctx *v, int status, const char *key, const char *alt, const char *fmt,
                ...) ATD_PRINTF(5, 6);
static int fail(const vctx *v, int status, const char *key, const char *alt, const char *fmt,
                ...)
{
    char where[WHERE_LEN], spelled[KEY_LEN], msg[MSG_LEN];
    place(v, key, alt, where, sizeof where, spelled, sizeof spelled);
    va_list ap;
    va_start(ap, fmt);
    /* clang-tidy 14's analyser loses the va_start on some paths through the callers' loops
     * and reports the list as uninitialised; it is started the line above. */
    vsnprintf(msg, sizeof msg, fmt, ap); /* NOLINT(clang-analyzer-valist.Uninitialized) */
    va_end(ap);
    return atd_ctx_error(v->ctx, status, "%s%s%s", where, spelled, msg);
}
#if defined(__clang_analyzer__)
/* The static analyser does not follow variadic functions: fail's value is its status. */
#define fail(v, status, ...) (fail((v), (status), __VA_ARGS__), (status))
#endif

/* Entry d of table t in the struct base, placed by its key path. */
static int check_entry(const vctx *v, const atd_param_table *t, const atd_param_desc *d,
                       const void *base)
{
    char path[KEY_LEN], where[WHERE_LEN], spelled[KEY_LEN];
    snprintf(path, sizeof path, "%s%s%s", t->group, t->group[0] != '\0' ? "." : "", d->key);
    place(v, path, NULL, where, sizeof where, spelled, sizeof spelled);
    return atd_param_check_entry(v->ctx, t, d, base, where);
}

static int check_key(const vctx *v, const atd_param_table *t, const char *key, const void *base)
{
    const atd_param_desc *d = atd_param_find(t, key);
    return d != NULL ? check_entry(v, t, d, base)
                     : atd_ctx_error(v->ctx, ATD_ERR_INVALID, "no descriptor of %s.%s", t->group,
                                     key);
}

static int check_table(const vctx *v, const atd_param_table *t, const void *base)
{
    for (size_t i = 0; i < t->count; i++) {
        int rc = check_entry(v, t, &t->entries[i], base);
        if (rc != ATD_OK) {
            return rc;
        }
    }
    return ATD_OK;
}

static int check_name(const vctx *v, const atd_scenario *s)
{
    if (memchr(s->name, '\0', sizeof s->name) == NULL) {
        return fail(v, ATD_ERR_RANGE, "name", NULL,
                    ": not terminated within %d characters; allowed " ATD_SCENARIO_NAME_RULE,
                    ATD_NAME_LEN);
    }
    if (!atd_scenario_name_valid(s->name)) {
        return fail(v, ATD_ERR_RANGE, "name", NULL,
                    " = \"%.60s%s\": not a valid output file stem; allowed " ATD_SCENARIO_NAME_RULE,
                    s->name, strlen(s->name) > 60 ? "..." : "");
    }
    return ATD_OK;
}

/* Start, duration and output interval. */
static int check_times(const vctx *v, const atd_scenario *s)
{
    int rc = check_table(v, &top_table, s);
    if (rc != ATD_OK) {
        return rc;
    }
    double dt = s->output_interval_s, dur = s->duration_s;
    if (!(dt <= dur)) {
        return fail(v, ATD_ERR_RANGE, "output_interval_s", NULL,
                    " = %.9g: out of range; allowed (0, %.6g] s (at most duration_s)", dt, dur);
    }
    /* A slip of the exponent (1e-9 for 1e-3) would otherwise start a run that writes
     * terabytes. */
    if (dur / dt > ATD_SCENARIO_OUTPUT_MAX_ROWS) {
        return fail(v, ATD_ERR_RANGE, "output_interval_s", NULL,
                    " = %.9g: %.3g output rows over duration_s = %.9g s; allowed at most %.0e "
                    "rows, i.e. output_interval_s >= %.9g s",
                    dt, dur / dt, dur, ATD_SCENARIO_OUTPUT_MAX_ROWS,
                    dur / ATD_SCENARIO_OUTPUT_MAX_ROWS);
    }
    /* The solver takes instants closer than the resolution for one, and refuses an output
     * interval that does not exceed it. */
    double t_far = fmax(fabs(s->t_start_s), fabs(s->t_start_s + dur));
    double resolution = ATD_SCENARIO_TIME_RESOLUTION_REL * fmax(1.0, t_far);
    if (!(dt > resolution)) {
        return fail(v, ATD_ERR_RANGE, "output_interval_s", "duration_s",
                    " = %.9g: the output interval is not above the time resolution %.3g s of "
                    "a run that reaches t = %.9g s (t_start_s = %.9g s, duration_s = %.9g s); "
                    "allowed > %.3g s",
                    dt, resolution, t_far, s->t_start_s, dur, resolution);
    }
    return ATD_OK;
}

static int check_components(const vctx *v, const atd_scenario *s)
{
    for (size_t i = 0; i < N_COMPONENTS; i++) {
        const atd_component *c = &components[i];
        if (s->kind == ATD_SCENARIO_RIG && !c->in_rig) {
            continue;
        }
        int rc = c->validate(v->ctx, atd_component_params_const(s, c));
        if (rc != ATD_OK) {
            char where[WHERE_LEN], spelled[KEY_LEN];
            place(v, c->group, NULL, where, sizeof where, spelled, sizeof spelled);
            atd_ctx_prefix(v->ctx, "%sinvalid %s parameters: ", where, c->group);
            return rc;
        }
    }
    if (s->kind != ATD_SCENARIO_RIG) {
        int rc = atd_engine_map_validate(v->ctx, &s->engine_map);
        if (rc != ATD_OK) {
            char where[WHERE_LEN], spelled[KEY_LEN];
            place(v, "engine", NULL, where, sizeof where, spelled, sizeof spelled);
            atd_ctx_prefix(v->ctx, "%sinvalid engine maps: ", where);
            return rc;
        }
    }
    return ATD_OK;
}

/* The converter model (converter.model, .table, .lag_s): the dynamic one, or a table
 * (atd_converter_table_check) with a lag in range (and on a rig started from a given state,
 * no initial flow). */
static int check_converter_model(const vctx *v, const atd_scenario *s)
{
    const atd_converter_model *cm = &s->converter_model;
    if (cm->kind == ATD_CONVERTER_DYNAMIC) {
        return ATD_OK;
    }
    if (cm->kind != ATD_CONVERTER_TABLE) {
        return fail(v, ATD_ERR_INVALID, "converter.model", "converter",
                    " = %d: not a converter model; allowed ATD_CONVERTER_DYNAMIC (\"dynamic\") "
                    "or ATD_CONVERTER_TABLE (\"table\")", (int)cm->kind);
    }
    if (s->kind == ATD_SCENARIO_RIG && s->rig.start == ATD_RIG_START_STATE &&
        s->rig.initial_flow_m3_s != 0.0) {
        return fail(v, ATD_ERR_INVALID, "rig.initial_flow_m3_s", "rig",
                    " = %.9g: the table converter (converter.model = \"table\") has no torus "
                    "flow; give 0", s->rig.initial_flow_m3_s);
    }
    if (!(cm->lag_s >= 0.0 && cm->lag_s <= ATD_CONVERTER_TABLE_MAX_LAG_S)) {
        return fail(v, ATD_ERR_RANGE, "converter.lag_s", "converter",
                    " = %.9g s: allowed [0, %g] s (0: no lag)", cm->lag_s,
                    ATD_CONVERTER_TABLE_MAX_LAG_S);
    }
    int rc = atd_converter_table_check(v->ctx, &cm->table, NULL);
    if (rc != ATD_OK) {
        char where[WHERE_LEN], spelled[KEY_LEN];
        place(v, "converter.table", "converter", where, sizeof where, spelled, sizeof spelled);
        atd_ctx_prefix(v->ctx, "%s%s%s%s%s: ", where, spelled, cm->table_path[0] ? " = \"" : "",
                       cm->table_path, cm->table_path[0] ? "\"" : "");
    }
    return rc;
}

/* The name a choice profile gives value, or NULL. */
static const char *choice_name(const atd_profile_spec *ps, double value)
{
    for (size_t k = 0; k < ps->n_choices; k++) {
        if (ps->choice_values[k] == value) {
            return ps->choices[k];
        }
    }
    return NULL;
}

static int check_profile(const vctx *v, const atd_scenario *s, atd_profile_id id)
{
    const atd_profile_spec *ps = &profile_specs[id];
    const atd_profile *p = (const atd_profile *)((const unsigned char *)s + ps->offset);
    char key[KEY_LEN], where[WHERE_LEN], spelled[KEY_LEN];
    snprintf(key, sizeof key, "%s.time_s", ps->path);
    if (p->n < 1 || p->n > ATD_SCENARIO_PROFILE_MAX_POINTS) {
        return fail(v, ATD_ERR_RANGE, key, ps->scalar_path, " has %zu elements; allowed 1 to %d",
                    p->n, ATD_SCENARIO_PROFILE_MAX_POINTS);
    }
    if (p->t_s == NULL || p->value == NULL) {
        return fail(v, ATD_ERR_INVALID, ps->path, ps->scalar_path,
                    ": %zu points but no arrays of times and values", p->n);
    }
    for (size_t i = 0; i < p->n; i++) {
        double t = p->t_s[i];
        snprintf(key, sizeof key, "%s.time_s[%zu]", ps->path, i);
        atd_param_desc named = time_desc;
        char elem[64];
        snprintf(elem, sizeof elem, "time_s[%zu]", i);
        named.key = elem;
        place(v, key, ps->scalar_path, where, sizeof where, spelled, sizeof spelled);
        int rc = atd_param_check_value(v->ctx, ps->path, &named, t, where);
        if (rc != ATD_OK) {
            return rc;
        }
        if (i > 0 && t < p->t_s[i - 1]) {
            return fail(v, ATD_ERR_RANGE, key, ps->scalar_path,
                        " = %.9g: times must not decrease; the previous time is %.9g s", t,
                        p->t_s[i - 1]);
        }
        if (i > 1 && t == p->t_s[i - 1] && t == p->t_s[i - 2]) {
            return fail(v, ATD_ERR_RANGE, key, ps->scalar_path,
                        " = %.9g: a third breakpoint at the same time; at most two may share a "
                        "time (a step)", t);
        }
    }
    for (size_t i = 0; i < p->n; i++) {
        double x = p->value[i];
        snprintf(key, sizeof key, "%s.%s[%zu]", ps->path, ps->value.key, i);
        if (ps->choices == NULL) {
            atd_param_desc named = ps->value;
            char elem[64];
            snprintf(elem, sizeof elem, "%s[%zu]", ps->value.key, i);
            named.key = elem;
            place(v, key, ps->scalar_path, where, sizeof where, spelled, sizeof spelled);
            int rc = atd_param_check_value(v->ctx, ps->path, &named, x / ps->value.scale, where);
            if (rc != ATD_OK) {
                return rc;
            }
            continue;
        }
        const char *name = choice_name(ps, x);
        if (name == NULL) {
            char allowed[128];
            size_t used = 0;
            allowed[0] = '\0';
            for (size_t k = 0; k < ps->n_choices && used < sizeof allowed; k++) {
                int w = snprintf(allowed + used, sizeof allowed - used, "%s%g (\"%s\")",
                                 k ? ", " : "", ps->choice_values[k], ps->choices[k]);
                used += w > 0 ? (size_t)w : 0;
            }
            return fail(v, ATD_ERR_RANGE, key, ps->scalar_path,
                        " = %.9g: not an allowed value; allowed values %s", x, allowed);
        }
        /* Interpolating between two named states would make up a state in between, so a
         * named profile may change its value only in a step. */
        if (i > 0 && x != p->value[i - 1] && p->t_s[i] != p->t_s[i - 1]) {
            return fail(v, ATD_ERR_RANGE, key, ps->scalar_path,
                        " = \"%s\": the value changes between %.9g s and %.9g s; a change of %s "
                        "must be a step (two points at the same time)",
                        name, p->t_s[i - 1], p->t_s[i], ps->choice_text);
        }
    }
    return ATD_OK;
}

static int check_rig(const vctx *v, const atd_scenario *s)
{
    const atd_rig_def *rig = &s->rig;
    int rc = check_table(v, &rig_table, rig);
    if (rc == ATD_OK && rig->start != ATD_RIG_START_STALL && rig->start != ATD_RIG_START_STATE) {
        rc = fail(v, ATD_ERR_INVALID, "rig.start", NULL,
                  " = %d: not a start; allowed ATD_RIG_START_STALL (\"stall\") or "
                  "ATD_RIG_START_STATE (\"state\")", (int)rig->start);
    }
    if (rc != ATD_OK) {
        return rc;
    }
    switch (rig->lockup_trigger) {
    case ATD_LOCKUP_NEVER:
        break;
    case ATD_LOCKUP_AT_SPEED_RATIO:
        rc = check_key(v, &rig_lockup_table, "speed_ratio", rig);
        break;
    case ATD_LOCKUP_AT_TIME: {
        double t0 = s->t_start_s, t1 = s->t_start_s + s->duration_s;
        rc = check_key(v, &rig_lockup_table, "time_s", rig);
        if (rc == ATD_OK && !(rig->lockup_time_s >= t0 && rig->lockup_time_s <= t1)) {
            rc = fail(v, ATD_ERR_RANGE, "rig.lockup.time_s", NULL,
                      " = %.9g: out of range; allowed [%.6g, %.6g] s (from t_start_s to the "
                      "end of the run)", rig->lockup_time_s, t0, t1);
        }
        break;
    }
    case ATD_LOCKUP_BY_COMMAND:
        rc = check_profile(v, s, ATD_PROF_LOCKUP_COMMAND);
        break;
    default:
        rc = fail(v, ATD_ERR_INVALID, "rig.lockup.trigger", NULL,
                  " = %d: not a trigger; allowed ATD_LOCKUP_NEVER, ATD_LOCKUP_AT_SPEED_RATIO, "
                  "ATD_LOCKUP_AT_TIME, ATD_LOCKUP_BY_COMMAND (\"never\", \"speed_ratio\", "
                  "\"time\", \"command\")", (int)rig->lockup_trigger);
    }
    if (rc == ATD_OK) {
        rc = check_profile(v, s, ATD_PROF_PUMP_TORQUE);
    }
    if (rc == ATD_OK && rig->start == ATD_RIG_START_STALL) {
        double t0 = atd_profile_eval(&rig->pump_torque_Nm, s->t_start_s);
        if (!(t0 > 0.0)) {
            rc = fail(v, ATD_ERR_RANGE, "rig.pump_torque", "rig.pump_torque_Nm",
                      ": start = \"stall\" needs a positive pump torque at t_start_s = %g s; "
                      "it is %.9g N m there; allowed > 0 N m", s->t_start_s, t0);
        }
    }
    return rc;
}

/* Kickdown into gear i is allowed up to the vehicle speed at which gear i's turbine speed is
 * the kickdown limit; the upshift line back, i -> i + 1, must be above that speed at every
 * throttle from the kickdown angle on (the hysteresis that keeps a kickdown from being undone
 * at once). The lines are linear between their points: the kickdown angle and the points
 * beyond it are every throttle. */
static int check_kickdown(const vctx *v, const atd_scenario *s)
{
    const atd_gearbox_params *gb = &s->gearbox;
    if (gb->kickdown_max_engine_speed_rad_s <= 0.0) {
        return ATD_OK;
    }
    for (int i = 1; i < gb->n_gears; i++) {
        double kd = s->vehicle.tyre_radius_m * atd_gearbox_kickdown_wheel_speed(gb, i);
        for (int k = -1; k < gb->n_shift_throttle; k++) {
            double th = k < 0 ? gb->kickdown_throttle_deg : gb->shift_throttle_deg[k];
            if (th < gb->kickdown_throttle_deg) {
                continue;
            }
            double up = atd_gearbox_shift_speed(gb, ATD_LINE_UP, i, th);
            if (!(kd < up)) {
                return fail(v, ATD_ERR_RANGE, "gearbox.kickdown_max_engine_speed_rpm", NULL,
                            " = %.6g rpm: a kickdown into gear %d reaches %.6g km/h, not below "
                            "the %d->%d upshift speed %.6g km/h at %.6g deg (a kickdown would "
                            "be undone at once); lower the limit or raise the upshift line",
                            gb->kickdown_max_engine_speed_rad_s / ATD_RPM, i, kd / ATD_KMH, i,
                            i + 1, up / ATD_KMH, th);
            }
        }
    }
    return ATD_OK;
}

static int check_driveline(const vctx *v, const atd_scenario *s)
{
    const atd_driveline_def *d = &s->driveline;
    int rc = check_table(v, &driveline_table, d);
    if (rc == ATD_OK && d->start != ATD_DRIVELINE_START_IDLE_DRIVE &&
        d->start != ATD_DRIVELINE_START_ROLLING_NEUTRAL) {
        rc = fail(v, ATD_ERR_INVALID, "driveline.start", NULL,
                  " = %d: not a start; allowed ATD_DRIVELINE_START_IDLE_DRIVE (\"idle_drive\") "
                  "or ATD_DRIVELINE_START_ROLLING_NEUTRAL (\"rolling_neutral\")", (int)d->start);
    }
    static const atd_profile_id profiles[] = {ATD_PROF_THROTTLE, ATD_PROF_BRAKE,
                                              ATD_PROF_SELECTOR};
    for (size_t i = 0; i < sizeof profiles / sizeof profiles[0] && rc == ATD_OK; i++) {
        rc = check_profile(v, s, profiles[i]);
    }
    /* The speed trace and the grade are optional: empty, the driveline runs without a driver
     * and on a level road. */
    if (rc == ATD_OK && d->speed_trace_m_s.n > 0) {
        rc = check_profile(v, s, ATD_PROF_SPEED_TRACE);
    }
    if (rc == ATD_OK && d->grade.n > 0 && d->grade_over_distance) {
        /* Over distance no breakpoint is a time event, so a step would be a jump of the
         * gravity force that no solver locates. Checked before the rules of a profile's
         * breakpoints, which would name them times. */
        for (size_t i = 0; i < d->grade.n && rc == ATD_OK; i++) {
            double x = d->grade.t_s[i];
            if (x < 0.0 || (i > 0 && !(x > d->grade.t_s[i - 1]))) {
                char key[KEY_LEN];
                snprintf(key, sizeof key, "driveline.grade.distance_m[%zu]", i);
                rc = fail(v, ATD_ERR_RANGE, key, NULL,
                          " = %.9g: distances of a grade over distance must be >= 0 and "
                          "increase (no steps); the previous one is %.9g m",
                          x, i > 0 ? d->grade.t_s[i - 1] : 0.0);
            }
        }
    }
    if (rc == ATD_OK && d->grade.n > 0) {
        rc = check_profile(v, s, ATD_PROF_GRADE);
    }
    for (size_t i = 0; i < d->selector.n && rc == ATD_OK; i++) {
        size_t k = 0;
        while (k < sizeof selector_values / sizeof selector_values[0] &&
               d->selector.value[i] != selector_values[k]) {
            k++;
        }
        if (k == sizeof selector_values / sizeof selector_values[0]) {
            char key[KEY_LEN];
            snprintf(key, sizeof key, "driveline.selector.position[%zu]", i);
            rc = fail(v, ATD_ERR_RANGE, key, NULL,
                      " = %.9g: not a selector position; allowed ATD_SELECTOR_DRIVE (\"D\"), "
                      "_NEUTRAL (\"N\"), _REVERSE (\"R\") and _LIMIT(3), (2), (1) (\"3\", "
                      "\"2\", \"1\")",
                      d->selector.value[i]);
        }
    }
    if (rc == ATD_OK) {
        rc = check_kickdown(v, s);
    }
    if (rc == ATD_OK && d->start == ATD_DRIVELINE_START_ROLLING_NEUTRAL &&
        atd_profile_eval(&d->selector, s->t_start_s) != ATD_SELECTOR_NEUTRAL) {
        rc = fail(v, ATD_ERR_RANGE, "driveline.selector", NULL,
                  ": start = \"rolling_neutral\" needs the selector in \"N\" at t_start_s = %g "
                  "s; it is \"D\" there", s->t_start_s);
    }
    return rc;
}

int atd_scenario_validate_at(atd_ctx *ctx, const atd_scenario *s,
                             const atd_scenario_locator *loc)
{
    if (s == NULL) {
        return atd_ctx_error(ctx, ATD_ERR_INVALID, "atd_scenario_validate: no scenario");
    }
    vctx v = {ctx, loc};
    if (s->kind != ATD_SCENARIO_RIG && s->kind != ATD_SCENARIO_DRIVELINE) {
        return fail(&v, ATD_ERR_INVALID, "kind", NULL,
                    " = %d: not a kind; allowed ATD_SCENARIO_RIG (\"rig\") or "
                    "ATD_SCENARIO_DRIVELINE (\"driveline\")", (int)s->kind);
    }
    int rc = check_name(&v, s);
    if (rc == ATD_OK) {
        rc = check_times(&v, s);
    }
    if (rc == ATD_OK) {
        rc = check_table(&v, atd_solver_opts_table(), &s->solver);
    }
    if (rc == ATD_OK) {
        rc = check_components(&v, s);
    }
    if (rc == ATD_OK) {
        rc = check_converter_model(&v, s);
    }
    if (rc == ATD_OK) {
        rc = s->kind == ATD_SCENARIO_RIG ? check_rig(&v, s) : check_driveline(&v, s);
    }
    return rc;
}

int atd_scenario_validate(atd_ctx *ctx, const atd_scenario *s)
{
    return atd_scenario_validate_at(ctx, s, NULL);
}
