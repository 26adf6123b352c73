/* The scenario description's registry and rules, shared by atd_scenario_validate and the file
 * reader (src/io) so that each range lives once (not installed).
 *
 * Messages. atd_scenario_validate names keys by their path in the file format
 * ("rig.lockup.time_s", "solver.max_order", "converter"). The reader passes a locator that
 * turns such a path into the place that set it ("scenario.cfg:12: ") and the key as spelled
 * there, so that a file's scenario is refused with file and line by the same rules as one
 * built in code. */
#ifndef ATD_SCENARIO_INTERNAL_H
#define ATD_SCENARIO_INTERNAL_H

#include <stddef.h>

#include "atdrive/params.h"
#include "atdrive/scenario.h"

/* A component's parameter group in atd_scenario. */
typedef struct atd_component {
    const char *group;                       /* group name in files and messages */
    const atd_param_table *(*table)(void);   /* its descriptors */
    size_t offset;                           /* offsetof(atd_scenario, <its params>) */
    void (*set_defaults)(void *params);
    int (*validate)(atd_ctx *ctx, const void *params); /* ranges and cross-field rules */
    int in_rig;                              /* used by rig scenarios (a driveline uses all) */
} atd_component;

/* The registry: n components in file order. */
const atd_component *atd_components(size_t *n);
/* The component of a group name, or NULL. */
const atd_component *atd_component_find(const char *group);
void *atd_component_params(atd_scenario *s, const atd_component *c);
const void *atd_component_params_const(const atd_scenario *s, const atd_component *c);

/* Descriptor tables of the scalar keys of a scenario, by section: the top level (group "":
 * t_start_s, duration_s, output_interval_s; the interval's bound by the duration is a rule of
 * atd_scenario_validate), solver (over atd_solver_opts: the solver's own table,
 * src/solver/options.c), rig and rig.lockup (over atd_rig_def), driveline (over
 * atd_driveline_def). */
const atd_param_table *atd_scenario_top_table(void);
const atd_param_table *atd_scenario_solver_table(void);
const atd_param_table *atd_scenario_rig_table(void);
const atd_param_table *atd_scenario_rig_lockup_table(void);
const atd_param_table *atd_scenario_driveline_table(void);

/* The scenario's keys whose values are names ("start", "trigger"): the names as the files
 * write them, in the order the reader relies on, and the value each stands for, stored as an
 * int (the enum) at offset in atd_scenario. One table for the file reader and for setting a
 * key by its text (atd_scenario_set_param_text). */
typedef struct atd_choice_key {
    const char *path; /* "rig.lockup.trigger" */
    atd_scenario_kind kind;
    size_t offset;
    const char *const *names;
    const int *values;
    size_t n;
} atd_choice_key;

/* The n name-valued keys. */
const atd_choice_key *atd_scenario_choice_keys(size_t *n);
/* The name-valued key at path, or NULL. */
const atd_choice_key *atd_scenario_choice_key(const char *path);

/* The profiles of a scenario. */
typedef enum atd_profile_id {
    ATD_PROF_PUMP_TORQUE = 0,
    ATD_PROF_LOCKUP_COMMAND,
    ATD_PROF_THROTTLE,
    ATD_PROF_BRAKE,
    ATD_PROF_SELECTOR,
    ATD_PROF_SPEED_TRACE,
    ATD_PROF_GRADE,
    ATD_PROF_COUNT
} atd_profile_id;

typedef struct atd_profile_spec {
    const char *path;        /* key path of the profile group: "rig.pump_torque" */
    const char *scalar_path; /* its constant form ("rig.pump_torque_Nm"), or NULL */
    atd_param_desc value;    /* the values: key (the value array's key, "torque_Nm"), range,
                                unit and scale */
    /* Values written as names: n_choices names and the value each stands for (NULL for
     * numeric profiles); such a profile changes its value only in steps. */
    const char *const *choices;
    const double *choice_values;
    size_t n_choices;
    const char *choice_text; /* "\"D\"/\"N\" strings", for messages */
    size_t offset;           /* offsetof(atd_scenario, <the profile>) */
} atd_profile_spec;

const atd_profile_spec *atd_profile_spec_of(atd_profile_id id);
/* The descriptor of the breakpoint times (key "time_s"). */
const atd_param_desc *atd_profile_time_desc(void);

/* 1 when name is a valid output file stem (ATD_SCENARIO_NAME_RULE). */
int atd_scenario_name_valid(const char *name);
#define ATD_SCENARIO_NAME_RULE "1 to 127 characters of A-Z a-z 0-9 _ . - (not \".\" or \"..\")"

/* Where a key of the scenario was set. locate writes into where[len] the place that set key
 * ("file.cfg:12: "; for a key the file does not hold, the place of its nearest enclosing
 * group; "" when unknown) and returns the key as spelled there, or NULL when the file does
 * not hold it. */
typedef struct atd_scenario_locator {
    const char *(*locate)(void *user, const char *key, char *where, size_t len);
    void *user;
} atd_scenario_locator;

/* atd_scenario_validate with messages placed by loc (NULL: none). */
int atd_scenario_validate_at(atd_ctx *ctx, const atd_scenario *s,
                             const atd_scenario_locator *loc);

#endif
