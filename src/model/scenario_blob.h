/* A scenario as one block of bytes (internal header of the model layer; the FMU export writes
 * it into an FMU's resources, the FMU reads it back): every field of atd_scenario exactly as
 * it is in memory, the values of its parameters in SI included, and the points of its time
 * profiles. Reading it back gives the scenario bit for bit, so that an FMU reproduces the
 * run of the scenario it was exported from. The block is tied to the build that wrote it: its
 * header holds the library version and the size of atd_scenario, and a reader of another
 * build refuses it. */
#ifndef ATD_MODEL_SCENARIO_BLOB_H
#define ATD_MODEL_SCENARIO_BLOB_H

#include <stddef.h>

#include "atdrive/context.h"
#include "atdrive/scenario.h"

/* The block of s in *buf (malloc'ed, the caller frees it) of *len bytes. ATD_OK or
 * ATD_ERR_NOMEM. */
int atd_scenario_blob_write(atd_ctx *ctx, const atd_scenario *s, unsigned char **buf,
                            size_t *len);
/* The scenario of a block, validated (atd_scenario_validate); NULL on failure (a block of
 * another build, a truncated one, a scenario that does not validate), with the message on
 * ctx. Free with atd_scenario_destroy. */
atd_scenario *atd_scenario_blob_read(atd_ctx *ctx, const unsigned char *buf, size_t len);

#endif
