/* Scenario files (internal header): the helpers of the scenario grammar (scenario_file.c)
 * that the readers of the assemblies' groups (scenario_groups.c) share with it. */
#ifndef ATD_IO_SCENARIO_READ_H
#define ATD_IO_SCENARIO_READ_H

#include <stddef.h>

#include "atdrive/scenario.h"
#include "core/params_internal.h"
#include "io/config.h"
#include "model/scenario_internal.h"

#define ATD_SF_RANGE_LEN 128

/* Every member of g must be a key of t or one of extra[n_extra]. */
int atd_sf_check_section_keys(const atd_cfg *l, const config_setting_t *g,
                              const atd_param_table *t, const char *const *extra, size_t n_extra);
/* The allowed range of t's key in words, into buf[len] ("" for an unknown key). */
const char *atd_sf_range_of(const atd_param_table *t, const char *key, char *buf, size_t len);
/* A group { time_s = [...]; <value key> = [...]; } into out (replaced on success only). */
int atd_sf_read_profile(const atd_cfg *l, const config_setting_t *g, const atd_profile_spec *ps,
                        atd_profile *out);
/* A profile group whose breakpoints or values may be given under one of several keys (each
 * with its unit: a grade over time_s or distance_m, in grade, grade_percent or grade_deg):
 * { <one of x> = [...]; <one of y> = [...]; }, each value times its key's scale. */
#define ATD_SF_PROFILE_KEYS_MAX ((size_t)4)
typedef struct atd_sf_profile_keys {
    const atd_param_desc *x; /* the breakpoint keys */
    size_t n_x;
    const atd_param_desc *y; /* the value keys */
    size_t n_y;
} atd_sf_profile_keys;
/* keys NULL: time_s and ps's value key (or its choices), as atd_sf_read_profile. *which_x and
 * *which_y (may be NULL) get the keys used. */
int atd_sf_read_profile_of(const atd_cfg *l, const config_setting_t *g,
                           const atd_profile_spec *ps, const atd_sf_profile_keys *keys,
                           atd_profile *out, size_t *which_x, size_t *which_y);
/* The profile group of ps in block, or its constant form; neither: out unchanged. */
int atd_sf_read_input(const atd_cfg *l, const config_setting_t *block, const atd_profile_spec *ps,
                      atd_profile *out);
/* Joins the scenario's directory and a referenced path (absolute paths stay as they are). */
int atd_sf_resolve_path(const atd_cfg *l, const config_setting_t *s, const char *ref, char *out,
                        size_t len);

/* The assemblies' groups (scenario_groups.c): the rig's and the driveline's. */
int atd_sf_read_rig(const atd_cfg *l, const config_setting_t *g, atd_scenario *s);
int atd_sf_read_driveline(const atd_cfg *l, const config_setting_t *g, atd_scenario *s);
/* The scenario's own converter group: the parameters of t and the converter model's keys
 * (model, table, lag_s). */
int atd_sf_read_converter(const atd_cfg *l, const config_setting_t *g, const atd_param_table *t,
                          atd_scenario *s);

#endif
