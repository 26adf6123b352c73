/* Helpers shared by the parameter tables, validation and file loading (not installed). */
#ifndef ATD_PARAMS_INTERNAL_H
#define ATD_PARAMS_INTERNAL_H

#include <math.h>
#include <stddef.h>

#include "atdrive/context.h"
#include "atdrive/params.h"

/* Unit conversions from file units to SI, in one place. */
#define ATD_PI 3.14159265358979323846
#define ATD_DEG (ATD_PI / 180.0)          /* deg -> rad */
#define ATD_RPM (ATD_PI / 30.0)           /* rpm -> rad/s */
#define ATD_KMH (1.0 / 3.6)               /* km/h -> m/s */
#define ATD_BAR 1.0e5                     /* bar -> Pa */

/* Descriptor initialisers: a real scalar with closed / open bounds. */
#define ATD_REAL(type, field, key_, scale_, lo, hi, lo_open, hi_open, unit_, desc_)          \
    {.key = (key_), .kind = ATD_PARAM_REAL, .offset = offsetof(type, field),               \
     .scale = (scale_), .min = (lo), .max = (hi), .min_open = (lo_open),                   \
     .max_open = (hi_open), .unit = (unit_), .description = (desc_)}
#define ATD_INT(type, field, key_, lo, hi, unit_, desc_)                                     \
    {.key = (key_), .kind = ATD_PARAM_INT, .offset = offsetof(type, field), .scale = 1.0,  \
     .min = (lo), .max = (hi), .unit = (unit_), .description = (desc_)}
#define ATD_LONG(type, field, key_, lo, hi, unit_, desc_)                                    \
    {.key = (key_), .kind = ATD_PARAM_LONG, .offset = offsetof(type, field), .scale = 1.0, \
     .min = (lo), .max = (hi), .unit = (unit_), .description = (desc_)}
#define ATD_BOOL(type, field, key_, desc_)                                                   \
    {.key = (key_), .kind = ATD_PARAM_BOOL, .offset = offsetof(type, field), .scale = 1.0, \
     .min = 0, .max = 1, .unit = "-", .description = (desc_)}
#define ATD_ARRAY(type, field, count_field, key_, scale_, lo, hi, lo_open, hi_open, nmin, nmax, \
                  unit_, desc_)                                                             \
    {.key = (key_), .kind = ATD_PARAM_REAL_ARRAY, .offset = offsetof(type, field),         \
     .scale = (scale_), .min = (lo), .max = (hi), .min_open = (lo_open),                   \
     .max_open = (hi_open), .max_count = (nmax), .min_count = (nmin),                      \
     .count_offset = offsetof(type, count_field), .unit = (unit_), .description = (desc_)}

/* "[0, 90] deg", "(0, 1]": the allowed range of d in file units, into buf[len]; returns buf. */
const char *atd_param_range_text(const atd_param_desc *d, char *buf, size_t len);
/* Checks one value (file units) against a descriptor; `where` prefixes the message. A group
 * "" names top-level keys (the key alone). */
int atd_param_check_value(atd_ctx *ctx, const char *group, const atd_param_desc *d,
                          double file_value, const char *where);
/* Checks entry d of table in the struct params (an array: its length, then each element);
 * `where` prefixes the message. */
int atd_param_check_entry(atd_ctx *ctx, const atd_param_table *table, const atd_param_desc *d,
                          const void *params, const char *where);
/* Descriptor with this key, or NULL. */
const atd_param_desc *atd_param_find(const atd_param_table *table, const char *key);
/* Copies parameter d (a value, or an array and its length) from the struct src to dst. */
void atd_param_copy(const atd_param_desc *d, unsigned char *dst, const unsigned char *src);

#endif
