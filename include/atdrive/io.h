/* The file layer: reading scenario and parameter files, and checking input files without
 * running them (`atdrive check`). Every function here is strict: unknown keys (with a "did you
 * mean"), wrong types, values out of range and broken scenario rules are refused with a
 * message naming the file, the line, the key, the value and what is allowed. Formats:
 * docs/file-formats.md. The scenario description itself is atdrive/scenario.h. */
#ifndef ATDRIVE_IO_H
#define ATDRIVE_IO_H

#include "atdrive/export.h"

#include <stddef.h>

#include "atdrive/context.h"
#include "atdrive/cycle.h"
#include "atdrive/params.h"
#include "atdrive/scenario.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Loads a scenario file, applies atd_scenario_validate's rules (reported with file and
 *  line), then tries its start as a run would (the assembly, its initial state, finite
 *  derivatives and Jacobian at t_start_s), so that a scenario this returns can start. NULL on
 *  failure, with the message on ctx (file, line, key, value, allowed range; for a start that
 *  fails, the parameter whose default would let it start). Free with atd_scenario_destroy. */
ATD_API atd_scenario *atd_scenario_load(atd_ctx *ctx, const char *path);

/** The same for a scenario given as text in the file format (len bytes, not necessarily
 *  NUL-terminated; a binding's scenario built from a dictionary): the same reader, rules and
 *  messages, with `name` standing for the file's path in them ("<dict>:12: ...") and as the
 *  base of relative parameter-file references (a name without a '/' resolves them against
 *  the working directory). The scenario's path is "". */
ATD_API atd_scenario *atd_scenario_load_text(atd_ctx *ctx, const char *name, const char *text,
                                             size_t len);

/** Loads the group `table->group` of a parameter file into params (which must hold defaults
 *  already: keys absent from the file keep them). Each value is checked against its
 *  descriptor; the component's cross-field rules are its validator's. */
ATD_API int atd_params_load(atd_ctx *ctx, const char *path, const atd_param_table *table,
                            void *params);

/** Loads every component group a parameter file holds into the groups of s (over what s
 *  holds: keys absent from the file keep their values), each checked value by value and by
 *  its component's validator. On failure s is unchanged. */
ATD_API int atd_params_load_all(atd_ctx *ctx, const char *path, atd_scenario *s);

/** Loads a cycle file (docs/file-formats.md section 9): CSV with the unit of each column in
 *  its header, FASTSim's cycle CSV, or speeds one second apart without a header, their unit
 *  at the end of the file's name (nedc_kmh.txt); and its phases from NAME.phases.csv beside
 *  it, when there is one. Refused with the file, line, column, value and allowed range: times
 *  that do not increase, gaps (an empty value, or more than ATD_CYCLE_MAX_GAP_S between
 *  points), negative speeds, a column without its unit, a grade beyond 30 %. NULL on failure
 *  (message on ctx). Free with atd_cycle_destroy. */
ATD_API atd_cycle *atd_cycle_load(atd_ctx *ctx, const char *path);

/** Reads a converter table file (docs/file-formats.md section 8c: CSV with the unit of each
 *  column in its header, as `atdrive map` and `atdrive map --export csv` write it, or a
 *  measured characteristic) into *t, checked as atd_converter_table_check does. Every problem
 *  is refused with the file, the line, the column and the value; *t is then unchanged. */
ATD_API int atd_converter_table_load(atd_ctx *ctx, const char *path, atd_converter_table *t);

/** Validates a cycle file (a name ending in .csv or .txt: atd_cycle_load, summary "cycle udds:
 *  1370 points, 1369 s, 11.992 km, 2 phases"), a scenario file (recognised by its top-level
 *  `kind`) completely, including the
 *  parameter files it references, or a parameter file (top-level groups among converter,
 *  lockup, engine, vehicle, gearbox, driver; each group checked value by value and by its
 *  component's validator). On success writes a one-line summary into summary[len] (may be NULL when len
 *  is 0), e.g. "scenario fig04_rig_lockup (rig), 5 s" or "parameter file: converter (20
 *  values)", and returns ATD_OK; otherwise returns the status with the message on ctx. */
ATD_API int atd_check_file(atd_ctx *ctx, const char *path, char *summary, size_t len);
/** atd_check_file, and when the file is a scenario that passes, the scenario it checked: into
 *  *scenario (the caller destroys it with atd_scenario_destroy), so that a caller that goes on
 *  with it does not read and check the file twice. *scenario is NULL for a cycle or parameter
 *  file and on failure. scenario may be NULL: then the same as atd_check_file. */
ATD_API int atd_check_file_keep(atd_ctx *ctx, const char *path, char *summary, size_t len,
                                atd_scenario **scenario);

#ifdef __cplusplus
}
#endif
#endif
