/* The scenario description: what to simulate (rig or driveline), its inputs as time
 * profiles, the component parameters, solver settings and output interval. A scenario is
 * built in code (atd_scenario_create, then set fields) or read from a file (atd_scenario_load
 * in atdrive/io.h, format in docs/file-formats.md); either way atd_scenario_validate applies
 * one set of rules, and atd_assembly_create refuses a scenario that breaks them.
 *
 * Components: the parameter groups converter, lockup, engine, gearbox, vehicle and driver are
 * registered in one table in src/model/scenario.c (group name, descriptor table, place in
 * atd_scenario, defaults, validator, whether a rig uses it). A new component adds its
 * parameter struct here, one row there, and its descriptor table in its own source file; the
 * file reader, `atdrive check` and atd_scenario_validate then know it. */
#ifndef ATDRIVE_SCENARIO_H
#define ATDRIVE_SCENARIO_H

#include "atdrive/export.h"

#include <stddef.h>

#include "atdrive/context.h"
#include "atdrive/converter.h"
#include "atdrive/converter_table.h"
#include "atdrive/driveline_components.h"
#include "atdrive/driver.h"
#include "atdrive/engine.h"
#include "atdrive/params.h"
#include "atdrive/profile.h"
#include "atdrive/solver.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum atd_scenario_kind {
    ATD_SCENARIO_RIG = 0,       /**< converter on a dynamometer test rig (paper Fig. 3) */
    ATD_SCENARIO_DRIVELINE = 1  /**< engine, converter, gearbox and vehicle (paper Fig. 6) */
} atd_scenario_kind;

typedef enum atd_rig_start {
    ATD_RIG_START_STALL = 0, /**< steady stall at the initial pump torque: turbine and stator
                                  held, speeds and flow from the steady equations */
    ATD_RIG_START_STATE = 1  /**< the speeds and flow given in the file */
} atd_rig_start;

typedef enum atd_lockup_trigger {
    ATD_LOCKUP_NEVER = 0,       /**< clutch never commanded */
    ATD_LOCKUP_AT_SPEED_RATIO = 1, /**< commanded when SR first reaches speed_ratio */
    ATD_LOCKUP_AT_TIME = 2,     /**< commanded at time_s */
    ATD_LOCKUP_BY_COMMAND = 3   /**< commanded and released by the lockup_command profile */
} atd_lockup_trigger;

/** Lock-up command profile values (ATD_LOCKUP_BY_COMMAND). */
#define ATD_LOCKUP_RELEASED 0.0
#define ATD_LOCKUP_COMMANDED 1.0

/** Dynamometer rig: pump-side torque source, turbine-side absorbing dynamometer. */
typedef struct atd_rig_def {
    atd_profile pump_torque_Nm;    /**< torque on the pump shaft [N m] */
    double turbine_load_Nm;        /**< dynamometer torque on the turbine while turning
                                        [N m], <= 0 */
    int turbine_brake;             /**< 1: the dynamometer holds the turbine at standstill
                                        while the converter torque is below |load| */
    atd_lockup_trigger lockup_trigger;
    double lockup_speed_ratio;     /**< SR that commands the clutch [-] */
    double lockup_time_s;          /**< time that commands the clutch [s] */
    atd_profile lockup_command;    /**< ATD_LOCKUP_BY_COMMAND: ATD_LOCKUP_COMMANDED from a
                                        breakpoint on, ATD_LOCKUP_RELEASED otherwise (steps);
                                        every new command restarts the capacity ramp */
    atd_rig_start start;
    double initial_pump_speed_rad_s;    /**< START_STATE only */
    double initial_turbine_speed_rad_s; /**< START_STATE only */
    double initial_flow_m3_s;           /**< START_STATE only */
} atd_rig_def;

typedef enum atd_driveline_start {
    ATD_DRIVELINE_START_IDLE_DRIVE = 0,     /**< steady idle in Drive, gear 1, vehicle held
                                                 until t0, converter at stall */
    ATD_DRIVELINE_START_ROLLING_NEUTRAL = 1 /**< vehicle rolling at initial_speed_m_s in
                                                 neutral, engine at steady idle, turbine at
                                                 the engine speed (no circulation) */
} atd_driveline_start;

/** Selector positions (profile values). */
#define ATD_SELECTOR_NEUTRAL 0.0
#define ATD_SELECTOR_DRIVE 1.0
#define ATD_SELECTOR_REVERSE (-1.0)
/** Selector "n" (n = 1, 2, 3): drive, holding at most gear n (engine braking on a descent). */
#define ATD_SELECTOR_LIMIT(n) (10.0 + (double)(n))

/** Driveline inputs. */
typedef struct atd_driveline_def {
    atd_profile throttle_deg;   /**< throttle plate angle, stored in degrees [deg] 0..90 */
    atd_profile brake_Nm;       /**< service brake torque at the wheels [N m], >= 0 */
    atd_profile selector;       /**< ATD_SELECTOR_DRIVE / _NEUTRAL / _REVERSE /
                                     _LIMIT(n) (steps) */
    int lockup_enabled;         /**< 1: lock-up clutch used in its gears */
    atd_driveline_start start;
    double initial_speed_m_s;   /**< ROLLING_NEUTRAL only: vehicle speed at t0 [m/s] */
    /** Speed trace the driver follows [m/s] (a drive cycle, atd_cycle_apply). Empty (no
     *  points, the default): no driver, the throttle and brake profiles are the inputs. With
     *  points the driver (atd_scenario.driver) sets throttle and brake, and the throttle and
     *  brake profiles and host inputs are not used. */
    atd_profile speed_trace_m_s;
    /** Road grade, rise over run [-] (tan of the road angle; |grade| <= 0.3), over time
     *  (grade_over_distance 0: its breakpoints are time events) or over the distance
     *  travelled [m] (1: distances strictly increasing). Empty (the default): a level road,
     *  and the model is the one without grade, bit for bit. */
    atd_profile grade;
    int grade_over_distance;
} atd_driveline_def;

#define ATD_NAME_LEN 128
#define ATD_PATH_LEN 1024
#define ATD_COLUMNS_LEN 4096

/* Limits of a scenario (atd_scenario_validate). */
#define ATD_SCENARIO_TIME_MAX_S 1.0e7        /**< |times| of a scenario [s] */
#define ATD_SCENARIO_PROFILE_MAX_POINTS 100000 /**< points of one profile */
#define ATD_SCENARIO_OUTPUT_MAX_ROWS 1.0e8   /**< duration_s / output_interval_s */
/** Instants closer than this fraction of the time (at least 1e-12 s) are one instant for the
 *  solver (ATD_CV_SAME_INSTANT_REL in src/solver): the output interval must exceed it. */
#define ATD_SCENARIO_TIME_RESOLUTION_REL 1e-12

typedef struct atd_scenario {
    char name[ATD_NAME_LEN];       /**< scenario name: output file stem */
    char path[ATD_PATH_LEN];       /**< file it was loaded from ("" when built in code) */
    atd_scenario_kind kind;
    double t_start_s;              /**< start time [s]; default 0 */
    double duration_s;             /**< simulated time [s], > 0 */
    double output_interval_s;      /**< output row interval [s], > 0 */
    char columns[ATD_COLUMNS_LEN]; /**< output columns written, comma-separated ("" all;
                                        the `columns` key, docs/file-formats.md) */
    atd_solver_opts solver;
    atd_converter_params converter;
    /** The converter model (converter.model in files): the dynamic one with the parameters
     *  above (default), or a table with an optional lag (driveline or rig; the table model
     *  takes the pump and turbine inertias from converter). */
    atd_converter_model converter_model;
    atd_lockup_params lockup;
    atd_engine_params engine;
    /** The engine model (mean-value by default) and, for the engine from maps, its tables
     *  (engine.model = "map", docs/file-formats.md); driveline kind only. */
    atd_engine_map engine_map;
    atd_gearbox_params gearbox;
    atd_vehicle_params vehicle;
    atd_driver_params driver;      /**< used when driveline.speed_trace_m_s has points */
    atd_rig_def rig;
    atd_driveline_def driveline;
} atd_scenario;

/** A scenario with every default and constant profiles (for building in code): pump torque
 *  100 N m, throttle 0 deg, brake 0 N m, selector in Drive. NULL on failure (message on
 *  ctx). */
ATD_API atd_scenario *atd_scenario_create(atd_ctx *ctx, atd_scenario_kind kind);
/** Frees a scenario and its profiles; NULL is accepted. */
ATD_API void atd_scenario_destroy(atd_scenario *s);
/** A copy of src with profiles of its own (for a variant to change without touching src).
 *  NULL on failure (message on ctx). Free with atd_scenario_destroy. */
ATD_API atd_scenario *atd_scenario_copy(atd_ctx *ctx, const atd_scenario *src);
/** Sets every field of s to its default for kind. s is zeroed memory or a scenario (its
 *  profiles are freed first). ATD_OK, or ATD_ERR_INVALID / ATD_ERR_NOMEM. */
ATD_API int atd_scenario_defaults(atd_ctx *ctx, atd_scenario *s, atd_scenario_kind kind);

/** The parameters of component group `group` ("converter", "lockup", "engine", "gearbox",
 *  "vehicle", "driver") inside s, and in *table (may be NULL) their descriptor table: the
 *  way to set a parameter by its file key. NULL for an unknown group. */
ATD_API void *atd_scenario_params(atd_scenario *s, const char *group,
                                  const atd_param_table **table);

/** Checks a scenario against every rule of the description: the name (an output file stem),
 *  the times (start, duration, an output interval within the duration, above the solver's time
 *  resolution and giving at most ATD_SCENARIO_OUTPUT_MAX_ROWS rows), the solver settings, the
 *  parameters of each component the kind uses (ranges and its validator's cross-field rules),
 *  the profiles (1 to ATD_SCENARIO_PROFILE_MAX_POINTS points; the speed trace and the grade
 *  may be empty, times that do not decrease with
 *  at most two at one instant, values in range, named states that change only in steps), the
 *  rig's or driveline's own values and the rules of its start (a stall start needs a positive
 *  pump torque, a rolling start the selector in neutral, a lock-up time within the run).
 *  ATD_OK, or the status with a message naming the key ("rig.lockup.time_s = 7: ..."); for a
 *  scenario read from a file, atd_scenario_load reports the same rules with file and line. */
ATD_API int atd_scenario_validate(atd_ctx *ctx, const atd_scenario *s);

#ifdef __cplusplus
}
#endif
#endif
