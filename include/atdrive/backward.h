/* The quasi-static backward-facing cycle mode (as FASTSim, ADVISOR and VECTO work): from a
 * speed trace, the force and torque at the wheels, the gear from the shift schedule, the
 * lock-up state from the lock-up rule, the converter's operating point from its steady
 * characteristic and the engine's fuel from its steady state; no driver and no time
 * integration. Part of the model layer; the equations and where it differs from the forward
 * run are in docs/cycle.md.
 *
 * The steady characteristics are tabulated once per parameter set (atd_backward_map_create:
 * the converter over the speed ratio, the engine's torque and fuel over speed and throttle);
 * a run then costs table look-ups per step. */
#ifndef ATDRIVE_BACKWARD_H
#define ATDRIVE_BACKWARD_H

#include "atdrive/export.h"

#include <stddef.h>

#include "atdrive/context.h"
#include "atdrive/cycle.h"
#include "atdrive/scenario.h"

#ifdef __cplusplus
extern "C" {
#endif

/** The tabulated steady characteristics of one parameter set (opaque). */
typedef struct atd_backward_map atd_backward_map;

/** Tabulates the steady characteristics of the converter and the engine of scenario s (a
 *  driveline scenario, validated). NULL and the message on ctx when out of memory or when a
 *  steady state cannot be found. */
ATD_API atd_backward_map *atd_backward_map_create(atd_ctx *ctx, const atd_scenario *s);
/** Frees a map; NULL is accepted. */
ATD_API void atd_backward_map_destroy(atd_backward_map *m);
/** Engine fuel rate [kg/s] at crank speed w_rad_s and brake torque torque_Nm from the map,
 *  fired (no fuel cut), the torque clamped to the fired range at that speed; the full-load
 *  and motoring torques at that speed into *full_Nm and *motoring_Nm (either may be NULL). */
ATD_API double atd_backward_fuel_rate(const atd_backward_map *m, double w_rad_s,
                                      double torque_Nm, double *full_Nm, double *motoring_Nm);
/** The map's speed range [rad/s]. */
ATD_API void atd_backward_speed_range(const atd_backward_map *m, double *lo_rad_s,
                                      double *hi_rad_s);

/** One step of a backward run, for figures and checks (values at the step's middle). */
typedef struct atd_backward_row {
    double t0_s, t1_s;          /**< the step [s] */
    double speed_m_s;           /**< the trace's mean speed over the step [m/s] */
    double wheel_torque_Nm;     /**< demanded at the wheels, mean power / wheel speed [N m] */
    int gear;                   /**< 1..n */
    int lockup;                 /**< 0 open, 1 commanded (ramp; the converter works), 2 locked */
    int fuel_cut;               /**< 1 while the fuel is cut */
    double engine_speed_rad_s;  /**< crank (pump) speed [rad/s] */
    double engine_torque_Nm;    /**< brake torque the engine gives [N m] */
    double fuel_rate_kg_s;      /**< [kg/s] */
    double fuel_kg;             /**< fuel since the start, at the step's end [kg] */
    double brake_J;             /**< service-brake work in the step [J] */
} atd_backward_row;

/** Called after each step; non-zero stops the run with ATD_ERR_INTERRUPTED. */
typedef int (*atd_backward_row_fn)(void *user, const atd_backward_row *row);

/** The energy of a backward run [J], each >= 0 but the kinetic and potential changes and
 *  the residual. */
typedef struct atd_backward_energy {
    double wheel_J;           /**< net work at the wheels: the sum of the next four */
    double kinetic_J;         /**< vehicle and wheels, end minus start */
    double rolling_J;         /**< rolling resistance */
    double aero_J;            /**< aerodynamic drag */
    double potential_J;       /**< against gravity on the grade */
    double engine_J;          /**< crank work of the engine, fired and motored */
    double gearbox_J;         /**< gearbox loss */
    double converter_J;       /**< fluid loss of the open converter */
    double brake_J;           /**< service brake: what the driveline cannot absorb */
    double shaft_kinetic_J;   /**< work into the crank, pump and turbine inertias (their
                                   accelerations as difference quotients of the steps) */
    double residual_J;        /**< engine - (wheel + gearbox + converter + brake + shafts +
                                   accessories + oil pump):
                                   the work the engine could not give beyond full load */
    double accessory_J;       /**< the accessories on the crank (engine.accessory_*) */
    double oil_pump_J;        /**< the transmission's oil pump (gearbox.oil_pump_*) */
} atd_backward_energy;

/** The results of a backward run. The spans' trace-following measures are zero: the
 *  backward mode follows the trace by construction. */
typedef struct atd_backward_result {
    size_t n_spans;                              /**< 1 + the cycle's phases */
    atd_cycle_span span[1 + ATD_CYCLE_MAX_PHASES]; /**< [0]: the whole cycle */
    int n_gears;
    double time_in_gear_s[ATD_MAX_GEARS + 1];    /**< [0]: neutral (always 0), [g]: gear g */
    double time_locked_s;                        /**< lock-up clutch locked [s] */
    double time_slipping_s;                      /**< commanded, ramping, or over capacity [s] */
    double time_fuel_cut_s;                      /**< [s] */
    double time_full_load_s;                     /**< demand beyond full load, clamped [s] */
    long shifts, lockups;
    double fuel_density_kg_L;                    /**< [kg/L] */
    atd_backward_energy energy;
    size_t steps;
} atd_backward_result;

/** Runs cycle c backward with the parameters of s (the same scenario as a forward run of c:
 *  vehicle, gearbox, lock-up, engine, converter; lock-up used when
 *  s->driveline.lockup_enabled) and map m (built from s). step_s > 0 divides each interval of
 *  the trace into steps of at most step_s; 0 takes the trace's own intervals. row (may be
 *  NULL) sees every step. ATD_OK, ATD_ERR_INVALID (no cycle, a step out of range) or
 *  ATD_ERR_INTERRUPTED. */
ATD_API int atd_backward_run(atd_ctx *ctx, const atd_backward_map *m, const atd_cycle *c,
                             const atd_scenario *s, double step_s, atd_backward_row_fn row,
                             void *user, atd_backward_result *out);

#ifdef __cplusplus
}
#endif
#endif
