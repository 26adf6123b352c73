/* Drive cycles: a speed trace over time (with an optional road grade and the cycle's phases)
 * that a driver model follows, and the measures of how well a run followed it: the time
 * outside the EPA tolerance band and the SAE J2951 drive-quality metrics. Part of the model
 * layer; the file reader is atd_cycle_load (atdrive/io.h), the format docs/file-formats.md
 * section 9, the driver docs/model-driver.md.
 *
 * The trace is interpolated linearly between its points and held outside them: the schedules
 * are published as points 1 s apart, SAE J2951 (2014) brings the schedule to its 10 Hz grid
 * by linear interpolation, and the tolerance band of 40 CFR 1066.425(b) is taken on the trace
 * so drawn. */
#ifndef ATDRIVE_CYCLE_H
#define ATDRIVE_CYCLE_H

#include "atdrive/export.h"

#include <stddef.h>

#include "atdrive/assembly.h"
#include "atdrive/context.h"
#include "atdrive/driveline_components.h"
#include "atdrive/scenario.h"

#ifdef __cplusplus
extern "C" {
#endif

#define ATD_CYCLE_MAX_PHASES 16
#define ATD_CYCLE_PHASE_NAME_LEN 32
/* Limits of a cycle (atd_cycle_load, atd_cycle_validate). */
#define ATD_CYCLE_MAX_POINTS 1000000      /**< points of one trace */
#define ATD_CYCLE_MAX_SPEED_M_S (500.0 / 3.6) /**< 500 km/h */
#define ATD_CYCLE_MAX_GAP_S 60.0          /**< longest interval between two points [s] */
#define ATD_CYCLE_MAX_GRADE 0.30          /**< |grade| as rise over run: 30 % (16.7 deg) */
#define ATD_CYCLE_MAX_TIME_S 1.0e6        /**< times within [0, this] s */

/** A named part of a cycle, [start_s, end_s] (WLTC low, medium, ...; UDDS's two phases). */
typedef struct atd_cycle_phase {
    char name[ATD_CYCLE_PHASE_NAME_LEN]; /**< "low", "transient", ... */
    double start_s, end_s;               /**< [s], start < end, within the trace */
} atd_cycle_phase;

/** A speed trace: n >= 2 points with increasing times. */
typedef struct atd_cycle {
    char name[ATD_NAME_LEN];  /**< cycle name (the file's stem): output file stem */
    size_t n;                 /**< points */
    double *t_s;              /**< times [s], increasing, gaps at most ATD_CYCLE_MAX_GAP_S */
    double *v_m_s;            /**< speeds [m/s], >= 0 */
    double *grade;            /**< road grade, rise over run [-] (NULL: level road) */
    size_t n_phases;          /**< 0: the whole trace is one phase */
    atd_cycle_phase phase[ATD_CYCLE_MAX_PHASES];
} atd_cycle;

/** Frees a cycle's arrays and the cycle (from atd_cycle_load or atd_cycle_create); NULL is
 *  accepted. */
ATD_API void atd_cycle_destroy(atd_cycle *c);
/** A cycle of n points with uninitialised times and speeds, no grade (allocates; NULL and
 *  the message on ctx when out of memory). */
ATD_API atd_cycle *atd_cycle_create(atd_ctx *ctx, const char *name, size_t n, int with_grade);
/** Checks a cycle built in code against the rules the reader applies: points, times,
 *  speeds, gaps, grades, phases. ATD_OK, or ATD_ERR_RANGE with the index, value and range. */
ATD_API int atd_cycle_validate(atd_ctx *ctx, const atd_cycle *c);
/** Speed of the trace at t [m/s]: linear between points, held outside them. */
ATD_API double atd_cycle_speed(const atd_cycle *c, double t);
/** Distance of the trace from its start to t [m] (the exact integral of the linear trace). */
ATD_API double atd_cycle_distance(const atd_cycle *c, double t);
/** Duration of the trace, last time minus first [s]. */
ATD_API double atd_cycle_duration(const atd_cycle *c);

/** Makes s (a driveline scenario) drive the cycle: the speed trace and the grade over time
 *  become its driveline.speed_trace and driveline.grade profiles, its start time the first
 *  point, its duration the trace's. The driver (atd_scenario.driver) then sets throttle and
 *  brake. ATD_OK, or ATD_ERR_NOMEM / ATD_ERR_INVALID. */
ATD_API int atd_cycle_apply(atd_ctx *ctx, const atd_cycle *c, atd_scenario *s);

/** A coasting strategy as a selector profile: neutral ("N") over every interval of the trace
 *  in which the driver lifts off, i.e. the trace needs a negative torque at the wheels (it
 *  decelerates faster than the road load alone would slow the car: the wheel torque of the
 *  backward mode, atdrive/backward.h, with s's vehicle and grade), from a trace speed of at
 *  least min_speed_m_s; Drive ("D") elsewhere; each change a step at the trace's point. In
 *  neutral the engine idles and the driver brakes as the trace needs, where in Drive the
 *  engine brakes with the fuel cut. Replaces *out (freed first) on success. ATD_OK,
 *  ATD_ERR_RANGE for a speed out of [0, 100] m/s, ATD_ERR_NOMEM, or the backward mode's
 *  errors. */
ATD_API int atd_cycle_coast_selector(atd_ctx *ctx, const atd_cycle *c, const atd_scenario *s,
                                     double min_speed_m_s, atd_profile *out);

/** How a run followed a trace over [t0_s, t1_s] (a phase or the whole cycle). */
typedef struct atd_trace_quality {
    double duration_s;        /**< t1 - t0 [s] */
    /** Time the vehicle's speed lay outside the EPA tolerance band [s]: above 2 mph plus the
     *  highest point of the trace within 1 s, or below the lowest point within 1 s less
     *  2 mph (40 CFR 1066.425(b)(1)-(2)); sampled at 10 Hz. */
    double time_outside_s;
    double max_outside_m_s;   /**< largest distance of the speed beyond the band [m/s] */
    /* SAE J2951 (2014), computed as the recommended practice defines them on its 10 Hz grid
     * with its filter (two passes of a centred 5-point mean), speeds <= 0.03 m/s zeroed,
     * road load F0 + F1 v + F2 v^2 from the vehicle and an equivalent mass 1.015 m. d: the
     * drive (the run), t: the target (the trace). */
    double target_distance_m, driven_distance_m;
    double target_energy_J, driven_energy_J; /**< cycle energy CE: work of the positive
                                                  road-load plus inertia force */
    double er_pct;    /**< energy rating (CE_d - CE_t)/CE_t [%] */
    double dr_pct;    /**< distance rating (D_d - D_t)/D_t [%] */
    double eer_pct;   /**< energy economy rating (1 - (DR + 1)/(ER + 1)) [%] */
    double ascr_pct;  /**< absolute speed change rating (ASC_d - ASC_t)/ASC_t [%] */
    double iwr_pct;   /**< inertial work rating (IW_d - IW_t)/IW_t [%] */
    double rmsse_m_s; /**< root mean squared speed error [m/s] */
} atd_trace_quality;

/** The quality of a run's speed v_m_s[i] at times t_s[i] (n >= 2, times not decreasing; the
 *  run's rows, two rows at an event instant allowed) against cycle c over [t0_s, t1_s],
 *  with the road load of vehicle vp. ATD_OK, or ATD_ERR_INVALID / ATD_ERR_NOMEM. */
ATD_API int atd_trace_quality_compute(atd_ctx *ctx, const atd_cycle *c,
                                      const atd_vehicle_params *vp, const double *t_s,
                                      const double *v_m_s, size_t n, double t0_s, double t1_s,
                                      atd_trace_quality *q);

/* ---- running a cycle ------------------------------------------------------------------ */

/** Carbon mass fraction of the fuel used for CO2 [-]: 0.866, gasoline's (86.6 % carbon,
 *  13.4 % hydrogen by mass, a typical composition of gasoline without oxygenates). With the
 *  engine's density 0.745 kg/L (the middle of EN 228's 720-775 kg/m^3 at 15 degC) it gives
 *  2.364 kg CO2 per litre, 8.95 kg per US gallon, 0.7 % above the 8,887 g per gallon that
 *  EPA takes for gasoline (EPA-420-F-18-008). */
#define ATD_CYCLE_CARBON_FRACTION 0.866
/** CO2 per kg of carbon burnt, 44.0095 / 12.011 [-]. */
#define ATD_CYCLE_CO2_PER_C (44.0095 / 12.011)

/** Results over one span of a cycle (the whole cycle, or a phase). */
typedef struct atd_cycle_span {
    char name[ATD_CYCLE_PHASE_NAME_LEN]; /**< "cycle", or the phase's name */
    double start_s, end_s;               /**< [s] */
    double distance_m;                   /**< driven [m] */
    double fuel_kg;                      /**< injected [kg] */
    double fuel_L;                       /**< at the engine's fuel density [L] */
    double l_per_100km;                  /**< [L/100 km] */
    double mpg_us;                       /**< miles per US gallon */
    double km_per_L;                     /**< [km/L] */
    double co2_g_km;                     /**< [g/km], ATD_CYCLE_CARBON_FRACTION */
    atd_trace_quality quality;           /**< how the trace was followed */
} atd_cycle_span;

/** The results of a cycle run (atd_cycle_run). */
typedef struct atd_cycle_result {
    atd_run_result run;                  /**< the run's counters, audit and last row */
    size_t n_spans;                      /**< 1 + the cycle's phases */
    atd_cycle_span span[1 + ATD_CYCLE_MAX_PHASES]; /**< [0]: the whole cycle */
    int n_gears;                         /**< gears of the gearbox */
    double time_in_gear_s[ATD_MAX_GEARS + 1]; /**< [0]: neutral, [g]: gear g [s] */
    double time_locked_s;                /**< lock-up clutch locked [s] */
    double time_slipping_s;              /**< lock-up clutch slipping [s] */
    long shifts;                         /**< changes between two gears (not to or from N) */
    long lockups;                        /**< times the lock-up clutch locked */
    double fuel_density_kg_L;            /**< used for the volumes [kg/L] */
    size_t rows;                         /**< output rows of the run */
    double time_fuel_cut_s;              /**< the engine's deceleration fuel cut on [s] */
} atd_cycle_result;

/** Runs scenario s (a driveline scenario to which c was applied, atd_cycle_apply) and
 *  computes the results per span from its rows (which are also fed to row, may be NULL).
 *  ATD_OK, or the run's failure (out->run as far as it got). */
ATD_API int atd_cycle_run(atd_ctx *ctx, const atd_cycle *c, const atd_scenario *s,
                          atd_row_fn row, void *user, atd_cycle_result *out);

#ifdef __cplusplus
}
#endif
#endif
