/* Parameter descriptors: one table per component names every parameter as it appears in a
 * parameter or scenario file, with its unit, the conversion to SI, its allowed range and a
 * description. The same table drives file loading, validation, `atdrive check`, the
 * documentation of file formats and, later, the FMU's parameter list.
 *
 * A key in a file ends with its unit (`pump_exit_angle_deg`, `density_kg_m3`); a
 * dimensionless one has no suffix. The value read from the file is multiplied by `scale` to
 * obtain the SI value stored in the struct. Ranges are checked in file units. */
#ifndef ATDRIVE_PARAMS_H
#define ATDRIVE_PARAMS_H

#include "atdrive/export.h"

#include <stddef.h>

#include "atdrive/context.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum atd_param_kind {
    ATD_PARAM_REAL = 0,   /**< double */
    ATD_PARAM_INT = 1,    /**< int */
    ATD_PARAM_BOOL = 2,   /**< int, 0 or 1; written `true`/`false` in files */
    ATD_PARAM_REAL_ARRAY = 3, /**< double[max_count]; the int at count_offset receives the length */
    ATD_PARAM_LONG = 4    /**< long (counts beyond an int's range, e.g. solver limits) */
} atd_param_kind;

typedef struct atd_param_desc {
    const char *key;         /**< key in files; ends with its unit suffix */
    atd_param_kind kind;     /**< storage type */
    size_t offset;           /**< offsetof(struct, field) */
    double scale;            /**< file unit -> SI factor (1 for SI and dimensionless) */
    double min, max;         /**< allowed range, file units (inclusive unless *_open) */
    int min_open, max_open;  /**< 1: the bound itself is not allowed */
    size_t max_count;        /**< REAL_ARRAY: capacity; min_count..max_count elements */
    size_t min_count;        /**< REAL_ARRAY: fewest elements allowed */
    size_t count_offset;     /**< REAL_ARRAY: offsetof the int that receives the length */
    const char *unit;        /**< unit in files, for messages and docs ("m", "deg", "-") */
    const char *description; /**< one line: quantity, sign convention, source */
} atd_param_desc;

/** A component's table: descriptors plus the struct size they describe. */
typedef struct atd_param_table {
    const char *group;             /**< group name in files ("converter", "engine", ...) */
    const atd_param_desc *entries; /**< descriptors */
    size_t count;                  /**< number of descriptors */
} atd_param_table;

/** Checks every entry of a table against its range and finiteness (file units). The message
 *  names the group, key, value and allowed range. */
ATD_API int atd_params_check(atd_ctx *ctx, const atd_param_table *table, const void *params);

/** The value of entry d in the struct params (the one its table describes) as the files
 *  write it, without the unit: "1e-300", "2.8, 1.6" (an array), "true", "4"; reals in file
 *  units to `digits` significant digits. Writes at most len bytes, NUL-terminated. */
ATD_API void atd_param_value_text(const atd_param_desc *d, const void *params, int digits,
                                  char *buf, size_t len);

#ifdef __cplusplus
}
#endif
#endif
