/* Parameter files: top-level groups named after components (converter, lockup, engine,
 * gearbox, vehicle), each read through its component's descriptor table (not installed). */
#ifndef ATD_IO_PARAMS_FILE_H
#define ATD_IO_PARAMS_FILE_H

#include <libconfig.h>
#include <stddef.h>

#include "atdrive/context.h"
#include "atdrive/engine.h"
#include "atdrive/params.h"
#include "io/config.h"

/* Reads group t->group of the parameter file at path into params (which holds defaults: keys
 * absent from the file keep them), each value checked against its descriptor. *group_line
 * receives the line of the group (group_line may be NULL); on_value (may be NULL) hears of
 * every value read, as in atd_cfg. */
int atd_param_file_read(atd_ctx *ctx, const char *path, const atd_param_table *t, void *params,
                        unsigned *group_line,
                        void (*on_value)(void *user, const atd_param_table *t,
                                         const atd_param_desc *d, unsigned line),
                        void *user);
/* The same for the engine group, with the keys of the engine from maps into map
 * (atd_engine_group_read). */
int atd_param_file_read_engine(atd_ctx *ctx, const char *path, const atd_param_table *t,
                               void *params, atd_engine_map *map, unsigned *group_line,
                               void (*on_value)(void *user, const atd_param_table *t,
                                                const atd_param_desc *d, unsigned line),
                               void *user);

/* `atdrive check` of a parsed parameter file: every group read and validated by its
 * component; summary as atd_check_file's. */
int atd_param_file_check(atd_ctx *ctx, const char *path, const config_setting_t *root,
                         char *summary, size_t len);

/* The names a parameter file's top level may hold: the component groups of the registry. */
atd_keyset atd_param_file_groups(void);

#endif
