/* The engine from maps in files (internal header): the engine group's reader, shared by the
 * scenario reader and the parameter files. */
#ifndef ATD_IO_ENGINE_MAP_FILE_H
#define ATD_IO_ENGINE_MAP_FILE_H

#include "atdrive/engine.h"
#include "io/config.h"

/* Reads the engine group g: the keys of t into p, and model, full_load, fuel_map,
 * throttle_map, torque_lag_s and idle_torque_range_Nm into m (the files resolved against
 * l->path and loaded; with model = "map" the three files are required and the map is
 * validated). */
int atd_engine_group_read(const atd_cfg *l, const config_setting_t *g, const atd_param_table *t,
                          atd_engine_params *p, atd_engine_map *m);

#endif
