/* Assemblies built from a scenario: the converter dynamometer rig and the automatic
 * driveline. Each exposes the solver-independent model interface of atdrive/model.h, so any
 * integrator (CVODE through atd_simulate, a fixed-step method, an FMU wrapper) can drive it.
 * All state lives in the assembly object; several can run side by side in one process. */
#ifndef ATDRIVE_ASSEMBLY_H
#define ATDRIVE_ASSEMBLY_H

#include "atdrive/export.h"

#include "atdrive/model.h"
#include "atdrive/params.h"
#include "atdrive/scenario.h"
#include "atdrive/solver.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct atd_assembly atd_assembly;

/** Builds the assembly the scenario describes (rig or driveline) after atd_scenario_validate.
 *  The scenario is copied; it need not outlive the assembly. NULL on failure (message on
 *  ctx). The ctx must outlive the assembly: model callbacks report through it. */
ATD_API atd_assembly *atd_assembly_create(atd_ctx *ctx, const atd_scenario *scenario);
ATD_API void atd_assembly_destroy(atd_assembly *a);
/** The model interface of the assembly (owned by it; the same pointer for the assembly's
 *  life). A host drives the assembly through its ops alone: ops->initialize(self,
 *  scenario->t_start_s, x) computes the initial state, ops->set_inputs feeds the inputs
 *  (atdrive/model.h). Setting a parameter replaces model->self: read it after the last
 *  atd_assembly_set_param. */
ATD_API const atd_model *atd_assembly_model(const atd_assembly *a);

/* ---- parameters by name ------------------------------------------------------------------
 *
 * The parameters of an assembly are the entries of the parameter tables (atdrive/params.h)
 * of the components it is built of: a rig has converter and lockup, a driveline converter,
 * lockup, engine, gearbox, vehicle and driver (used with a speed trace). A parameter is named "group.key" as in the files
 * ("engine.displacement_m3", "converter.pump_exit_angle_deg"); an element of an array
 * parameter "group.key[k]", k from 0 ("gearbox.ratios[1]"). Values are in the unit the key
 * ends with, the unit of the files (info.unit; info.scale converts to SI), so that a value
 * set here gives the same run, bit for bit, as the same value in a scenario file. Integers
 * and booleans travel as doubles (an integral value; 0 or 1).
 *
 * The enumeration: index 0 .. atd_assembly_param_count(a) - 1, in the order of the groups
 * above, of each table's entries and of array elements (as many as the array holds; the
 * lengths cannot be changed here). The index of a name is the same for every assembly of a
 * scenario kind with the same array lengths: it can serve as an FMU value reference.
 *
 * Parameters are set before initialize, as FMI fixes them at the end of initialization. A
 * few are tunable (info.tunable): they can also be set after initialize, between two calls
 * of the model at an instant the host treats as a discontinuity (an FMU's event mode or
 * communication point): the ECU's thresholds and gains, the shift and lock-up schedule, the
 * lock-up capacity and its ramp, the driver's gains, the vehicle's mass and road load, the
 * loss coefficients. What defines the states or relates them (inertias, geometry, gear
 * ratios, the tyre radius, the start options, the number of states) is fixed; the list and
 * its reasons are in docs/fmu.md. A set of any other parameter after initialize is refused
 * (ATD_ERR_INVALID). A set is checked against the table's range, then the assembly is
 * rebuilt with every check atd_assembly_create makes (component validation, cross-field
 * rules); on any failure nothing changes. Host inputs already set are kept, and after
 * initialize so is the discrete state (the modes, the event memory): the continuous state x
 * stays valid, and the host restarts its integrator there and makes an event update with no
 * roots (model.h: as at the start) before it integrates on, as the model's equations
 * changed. */

/** Description of one parameter of an assembly. */
typedef struct atd_param_info {
    char name[96];           /**< "group.key" or "group.key[k]" */
    const char *unit;        /**< the unit of the value, the key's suffix ("m3", "deg", "-") */
    const char *description; /**< one line, from the table */
    atd_param_kind kind;     /**< ATD_PARAM_REAL (also an array element), _INT or _BOOL */
    double min, max;         /**< allowed range in unit */
    int min_open, max_open;  /**< 1: the bound itself is not allowed */
    double scale;            /**< unit -> SI factor of the value */
    int tunable;             /**< 1: can be set after initialize (see above) */
} atd_param_info;

/** Number of parameters of the assembly. */
ATD_API size_t atd_assembly_param_count(const atd_assembly *a);
/** Description of parameter index; ATD_ERR_RANGE for an index past the count. */
ATD_API int atd_assembly_param_info(const atd_assembly *a, size_t index, atd_param_info *info);
/** Index of the parameter called name; an unknown name fails with ATD_ERR_UNKNOWN_KEY and a
 *  message with the nearest name ("did you mean"). */
ATD_API int atd_assembly_param_index(const atd_assembly *a, const char *name, size_t *index);
/** Value of a parameter (by index or by name), in its unit. */
ATD_API int atd_assembly_get_param_at(const atd_assembly *a, size_t index, double *value);
ATD_API int atd_assembly_get_param(const atd_assembly *a, const char *name, double *value);
/** Sets a parameter (by index or by name), in its unit; see above. Out of range fails with
 *  ATD_ERR_RANGE naming the range. */
ATD_API int atd_assembly_set_param_at(atd_assembly *a, size_t index, double value);
ATD_API int atd_assembly_set_param(atd_assembly *a, const char *name, double value);
/** Sets n parameters at once, checked and applied together (values that must agree, such
 *  as the gear ratios, which must stay descending, change in one step). */
ATD_API int atd_assembly_set_params(atd_assembly *a, size_t n, const char *const *names,
                                    const double *values);
/* ---- the discrete state ------------------------------------------------------------------
 *
 * What an assembly keeps between two calls of its model besides its parameters: the host
 * state (inputs set, initialized), the modes (gear, selector, lock-up clutch, stator, flow
 * direction, fuel cut, rev limiter, idle control, power direction, vehicle held), the event
 * memory (when the lock-up was commanded and the gear entered, the last event instant, the
 * energy lost at events). With the continuous state x and the time it is the whole state of
 * a run: restored into an assembly of the same scenario, the run goes on from it as from the
 * instant it was saved, bit for bit (the host's integrator starts there). A flat block:
 * a versioned header (the format, the kind, the number of states, a tag of the atdrive build
 * whose struct layouts it holds, a checksum) and the state, atd_assembly_state_size bytes,
 * the same for every state of an assembly. It holds no pointers: it can be written to a file
 * and read back by the same build in another process. */

/** Size in bytes of the assembly's state block. */
ATD_API size_t atd_assembly_state_size(const atd_assembly *a);
/** Saves the state into buf (len >= atd_assembly_state_size; ATD_ERR_RANGE otherwise). */
ATD_API int atd_assembly_state_save(const atd_assembly *a, void *buf, size_t len);
/** Restores a state saved from an assembly of the same scenario (its tunable parameters may
 *  differ: what depends on them is derived again). A block that is not a state, of another
 *  build, of another kind or number of states, corrupted (its checksum) or holding a mode out
 *  of its range fails with ATD_ERR_INVALID and a message saying which; nothing changes then. */
ATD_API int atd_assembly_state_restore(atd_assembly *a, const void *buf, size_t len);

/** The same names and units on a scenario, before an assembly is built from it (a batch
 *  variant, atdrive/batch.h): a set is checked against the table's range; the component's
 *  own rules are checked when the assembly is created. A scenario also has its own scalar
 *  keys, named as in the files: the top level ("duration_s", "output_interval_s",
 *  "t_start_s"), "solver.<key>", and for its kind "rig.<key>", "rig.lockup.<key>" or
 *  "driveline.<key>" ("driveline.lockup_enabled", a boolean: 0 or 1). The profiles are not
 *  parameters (they are set in the files or in code). */
ATD_API int atd_scenario_get_param(atd_ctx *ctx, const atd_scenario *s, const char *name,
                                   double *value);
ATD_API int atd_scenario_set_param(atd_ctx *ctx, atd_scenario *s, const char *name,
                                   double value);
/** Sets a scenario's parameter from its value written as in the files (`atdrive --set
 *  KEY=VALUE`): a number for a real, an integer for an integer key (ATD_ERR_TYPE for "1.5"),
 *  true or false for a boolean (not 1 or 0), and for the keys whose values are names
 *  ("rig.start", "rig.lockup.trigger", "driveline.start") and for "name" the name. The
 *  messages are the files' ("vehicle.mass_kg = -5: out of range; allowed (0, 1e+05] kg",
 *  ATD_ERR_NONFINITE for "inf"), without a file and line. On failure s is unchanged. The
 *  rules between values are atd_scenario_validate's. */
ATD_API int atd_scenario_set_param_text(atd_ctx *ctx, atd_scenario *s, const char *name,
                                        const char *text);

/** Whether scenario s can start as a run would start it: atd_scenario_validate, then the
 *  assembly built and its initial state, derivatives and Jacobian at t_start_s computed and
 *  finite (what `atdrive check` tries for a file). ATD_OK, or the status with the message. */
ATD_API int atd_scenario_try_start(atd_ctx *ctx, const atd_scenario *s);

/** Summary of a run. */
typedef struct atd_run_result {
    atd_solver_stats stats;    /**< solver counters */
    atd_energy_audit audit;    /**< energy audit at the end */
    double t_end_s;            /**< time reached [s] */
    double wall_s;             /**< wall-clock time of the integration [s] */
    double final_row[64];      /**< last output row (first min(ny, 64) outputs) */
    size_t ny;                 /**< number of outputs */
} atd_run_result;

/** Runs a scenario: creates the assembly, initializes it at the scenario's start time,
 *  integrates over the scenario's duration with its solver settings (inputs from the
 *  scenario's profiles), feeds each row to `row` (may be NULL) and fills result (may be
 *  NULL). Without a row callback the outputs are evaluated only once, for
 *  result->final_row at the end (so result->stats.rows is 0, and a failed run leaves no
 *  final row). */
ATD_API int atd_run_scenario(atd_ctx *ctx, const atd_scenario *scenario, atd_row_fn row, void *user,
                     atd_run_result *result);
/** Output variables of the assembly kind of a scenario (for writing headers before a run). */
ATD_API const atd_var *atd_scenario_outputs(atd_scenario_kind kind, size_t *ny);
/** Output variables of the assembly a scenario builds: those of its kind, and for a
 *  driveline with a driver (driveline.speed_trace_m_s) the driver's after them. */
ATD_API const atd_var *atd_scenario_outputs_of(const atd_scenario *s, size_t *ny);
/** Input variables of the assembly kind of a scenario (atd_model.input_vars). */
ATD_API const atd_var *atd_scenario_inputs(atd_scenario_kind kind, size_t *nu);

#ifdef __cplusplus
}
#endif
#endif
