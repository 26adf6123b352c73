/* Checking input files without running them (`atdrive check`). Scenario and parameter file
 * formats: docs/file-formats.md. */
#ifndef ATDRIVE_IO_H
#define ATDRIVE_IO_H

#include "atdrive/export.h"

#include <stddef.h>

#include "atdrive/context.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Validates a scenario file (recognised by its top-level `kind`) completely, including the
 *  parameter files it references, or a parameter file (top-level groups among converter,
 *  lockup, engine, vehicle, gearbox; each group checked value by value and by its component's
 *  validator). On success writes a one-line summary into summary[len] (may be NULL when len
 *  is 0), e.g. "scenario fig04_rig_lockup (rig), 5 s" or "parameter file: converter (20
 *  values)", and returns ATD_OK; otherwise returns the status with the message on ctx. */
ATD_API int atd_check_file(atd_ctx *ctx, const char *path, char *summary, size_t len);

#ifdef __cplusplus
}
#endif
#endif
