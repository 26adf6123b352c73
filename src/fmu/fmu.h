/* The instance layer of atdrive's FMUs (src/fmu): one exported scenario's assembly behind the
 * states, calls and rules of FMI model exchange and co-simulation, shared by the FMI 2.0
 * (fmi2.c) and FMI 3.0 (fmi3.c) entry points. Everything lives in the instance: several run
 * side by side in one process. docs/fmu.md describes what an FMU exports.
 *
 * Value references: one contiguous numbering, the same for both FMI versions, which the
 * exporter (tools/cmd_fmu.c) writes into modelDescription.xml from atd_fmu_layout_of below:
 *   0                      time (the independent variable)
 *   y0  .. y0 + ny - 1     the outputs, the columns of the CSV (atd_model.output_vars)
 *   u0  .. u0 + nu - 1     the inputs (atd_model.input_vars), "input.<name>"
 *   x0  .. x0 + nx - 1     the continuous states, "state.<name>"
 *   dx0 .. dx0 + nx - 1    their derivatives, "der(state.<name>)"
 *   g0  .. g0 + ng - 1     the event indicators (FMI 3 lists them in its ModelStructure)
 *   p0  .. p0 + np - 1     the parameters by name (atd_assembly_param_info, index order) */
#ifndef ATD_FMU_H
#define ATD_FMU_H

#include <stddef.h>

#include "atdrive/assembly.h"

/* Statuses, numbered as fmi2Status and fmi3Status. */
typedef enum atd_fmu_status {
    ATD_FMU_OK = 0,
    ATD_FMU_WARNING = 1,
    ATD_FMU_DISCARD = 2,
    ATD_FMU_ERROR = 3,
    ATD_FMU_FATAL = 4
} atd_fmu_status;

/* The value-reference blocks of an assembly (see the top of this file). */
typedef struct atd_fmu_layout {
    size_t ny, nu, nx, ng, np;
    unsigned y0, u0, x0, dx0, g0, p0, count;
} atd_fmu_layout;

static inline atd_fmu_layout atd_fmu_layout_of(const atd_model *m, size_t np)
{
    atd_fmu_layout l;
    l.ny = m->ny;
    l.nu = m->nu;
    l.nx = m->nx;
    l.ng = m->ng;
    l.np = np;
    l.y0 = 1;
    l.u0 = l.y0 + (unsigned)l.ny;
    l.x0 = l.u0 + (unsigned)l.nu;
    l.dx0 = l.x0 + (unsigned)l.nx;
    l.g0 = l.dx0 + (unsigned)l.nx;
    l.p0 = l.g0 + (unsigned)l.ng;
    l.count = l.p0 + (unsigned)np;
    return l;
}

/* The file in an FMU's resources folder that holds the scenario (model/scenario_blob.h). */
#define ATD_FMU_SCENARIO_FILE "scenario.atdblob"

/* Receives each message of an instance: status, category ("logStatusError", ...), text. */
typedef void (*atd_fmu_log_fn)(void *user, atd_fmu_status status, const char *category,
                               const char *message);

typedef struct atd_fmu atd_fmu;

/* An instance of the scenario in resource_dir (a folder path, with or without the trailing
 * slash): cs 1 for co-simulation, 0 for model exchange. NULL on failure, after a message
 * through log. */
atd_fmu *atd_fmu_create(const char *instance_name, const char *resource_dir, int cs,
                        atd_fmu_log_fn log, void *log_user, int logging_on);
void atd_fmu_destroy(atd_fmu *f);
void atd_fmu_set_logging(atd_fmu *f, int on);
/* Back to the state after create: parameters and inputs at their start values. */
atd_fmu_status atd_fmu_reset(atd_fmu *f);

/* t_start NAN: the scenario's start time. */
atd_fmu_status atd_fmu_enter_init(atd_fmu *f, double t_start, int stop_defined, double t_stop);
atd_fmu_status atd_fmu_exit_init(atd_fmu *f);
atd_fmu_status atd_fmu_terminate(atd_fmu *f);

/* Values by value reference; kind 'r' real, 'i' integer, 'b' boolean (as doubles). */
atd_fmu_status atd_fmu_get(atd_fmu *f, char kind, const unsigned *vr, size_t n, double *v);
atd_fmu_status atd_fmu_set(atd_fmu *f, char kind, const unsigned *vr, size_t n, const double *v);

/* Model exchange. */
atd_fmu_status atd_fmu_enter_event_mode(atd_fmu *f);
/* One event update; *next_time is the next time event (INFINITY: none). */
atd_fmu_status atd_fmu_update_discrete(atd_fmu *f, int *states_changed, double *next_time);
atd_fmu_status atd_fmu_enter_continuous_mode(atd_fmu *f);
atd_fmu_status atd_fmu_completed_step(atd_fmu *f, int *enter_event_mode);
atd_fmu_status atd_fmu_set_time(atd_fmu *f, double t);
atd_fmu_status atd_fmu_set_states(atd_fmu *f, const double *x, size_t nx);
atd_fmu_status atd_fmu_get_states(atd_fmu *f, double *x, size_t nx);
atd_fmu_status atd_fmu_get_derivatives(atd_fmu *f, double *dx, size_t nx);
atd_fmu_status atd_fmu_get_indicators(atd_fmu *f, double *g, size_t ng);
atd_fmu_status atd_fmu_get_nominals(atd_fmu *f, double *x, size_t nx);
size_t atd_fmu_nx(const atd_fmu *f);
size_t atd_fmu_ng(const atd_fmu *f);

/* Co-simulation: integrate from t (the current time) over h. */
atd_fmu_status atd_fmu_do_step(atd_fmu *f, double t, double h);
double atd_fmu_time(const atd_fmu *f);

/* FMU state (docs/fmu.md): the instance's whole state, the assembly's discrete state
 * (atd_assembly_state_save) with it, as one flat block that is also its serialized form.
 * Get allocates it into *state (or reuses the block *state points to); Set restores it,
 * checked first (a block of another FMU, another build, another interface, or corrupted is
 * refused with a message, and nothing changes); bytes is its size (0 for what is not such a
 * block); check checks a block of len bytes, function naming the call. Free frees *state
 * and sets it to NULL; size, serialize and deserialize are FMI's SerializedFMUstateSize,
 * SerializeFMUstate and DeSerializeFMUstate (a new block). */
atd_fmu_status atd_fmu_state_get(atd_fmu *f, void **state);
atd_fmu_status atd_fmu_state_set(atd_fmu *f, const void *state);
size_t atd_fmu_state_bytes(const void *state);
atd_fmu_status atd_fmu_state_check(atd_fmu *f, const void *state, size_t len,
                                   const char *function);
atd_fmu_status atd_fmu_state_free(atd_fmu *f, void **state);
atd_fmu_status atd_fmu_state_size(atd_fmu *f, const void *state, size_t *size);
atd_fmu_status atd_fmu_state_serialize(atd_fmu *f, const void *state, void *buf, size_t size);
atd_fmu_status atd_fmu_state_deserialize(atd_fmu *f, const void *buf, size_t size, void **state);

/* ATD_FMU_OK in the state after create (or reset), else an error naming function. */
atd_fmu_status atd_fmu_check_instantiated(atd_fmu *f, const char *function);
/* A call the FMU does not support: an error status with a message naming it. */
atd_fmu_status atd_fmu_unsupported(atd_fmu *f, const char *function);

#endif
