/* Table torque converter: the steady characteristic (speed ratio, torque ratio, pump torque
 * coefficient) with an optional first-order lag on the torques, the model of Simscape
 * Driveline's Torque Converter block and of VECTO's .vtcc characteristic, as an alternative to
 * the dynamic converter of atdrive/converter.h. It has no torus flow and no stator: the pump
 * and turbine torques are functions of the two shaft speeds (and, with the lag, two states).
 * Equations: docs/model.md section 1b; the table file: docs/file-formats.md section 8c.
 *
 * Conventions as in atdrive/converter.h: speeds and torques positive in the engine's direction
 * of rotation; pump_Nm is the torque the pump shaft puts into the converter, turbine_Nm the
 * torque the converter delivers to the turbine (both > 0 in drive, < 0 in coast). The
 * component is pure: no I/O, no allocation. */
#ifndef ATDRIVE_CONVERTER_TABLE_H
#define ATDRIVE_CONVERTER_TABLE_H

#include "atdrive/export.h"

#include <stddef.h>

#include "atdrive/context.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Which converter model a driveline uses. */
typedef enum atd_converter_model_kind {
    ATD_CONVERTER_DYNAMIC = 0, /**< the dynamic physical model (atdrive/converter.h), default */
    ATD_CONVERTER_TABLE = 1    /**< the steady table with an optional lag (this header) */
} atd_converter_model_kind;

/** Rows a converter table holds at most. */
#define ATD_CONVERTER_TABLE_MAX_ROWS 1024
/** Largest lag time constant [s]. */
#define ATD_CONVERTER_TABLE_MAX_LAG_S 10.0
/** Length of the table file's path kept with the model. */
#define ATD_CONVERTER_TABLE_PATH_LEN 1024

/** The steady characteristic over the speed ratio: linear between the rows, constant beyond
 *  the first and the last (the end rows' values). */
typedef struct atd_converter_table {
    size_t n;                                          /**< rows, 2..MAX_ROWS */
    double speed_ratio[ATD_CONVERTER_TABLE_MAX_ROWS];  /**< SR = w_t/w_p [-], strictly
                                                            increasing, covering 0 to 1 */
    double torque_ratio[ATD_CONVERTER_TABLE_MAX_ROWS]; /**< TR = turbine/pump torque [-],
                                                            >= 0 */
    double torque_coeff[ATD_CONVERTER_TABLE_MAX_ROWS]; /**< K* = T_p/w_p^2 [N m s^2/rad^2],
                                                            signed: > 0 drive, < 0 coast, 0
                                                            where no torque is transmitted */
} atd_converter_table;

/** The converter model of a scenario (atd_scenario.converter_model). Default: dynamic. */
typedef struct atd_converter_model {
    atd_converter_model_kind kind;
    double lag_s;              /**< TABLE: first-order lag time constant of both torques
                                    [s], 0 (none, the default) to MAX_LAG_S */
    char table_path[ATD_CONVERTER_TABLE_PATH_LEN]; /**< TABLE: the file the table was read
                                                        from ("" when built in code) */
    atd_converter_table table; /**< TABLE: the characteristic */
} atd_converter_model;

/** Checks a table: 2..MAX_ROWS rows, every value finite, speed ratios strictly increasing
 *  within [-1, 10] and covering [0, 1], torque ratios >= 0, and a loss K* (1 - SR*TR) >= 0
 *  everywhere: at every row (SR*TR <= 1 where the pump torque is > 0, >= 1 where it is < 0),
 *  between the rows (exactly: at the roots of K* and of 1 - SR*TR on each segment), and beyond
 *  the last row (no pump torque > 0 there with a torque ratio > 0). The message names
 *  the row (1-based) and the value; *bad_row (may be NULL) gets that row, 0 when the fault is
 *  the table's as a whole (its size, its range). ATD_OK or ATD_ERR_RANGE. */
ATD_API int atd_converter_table_check(atd_ctx *ctx, const atd_converter_table *t,
                                      size_t *bad_row);

/** Steady torques at pump speed w_p and turbine speed w_t: with SR = w_t/w_p,
 *  pump_Nm = K*(SR) w_p |w_p| and turbine_Nm = TR(SR) pump_Nm, K* and TR linear in SR
 *  between the rows and constant beyond the ends; both 0 at w_p = 0. */
ATD_API void atd_converter_table_eval(const atd_converter_table *t, double w_p, double w_t,
                                      double *pump_Nm, double *turbine_Nm);

#ifdef __cplusplus
}
#endif
#endif
