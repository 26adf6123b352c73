/* Mean-value spark-ignition engine (Hendricks & Sorenson, SAE 900616), 2.0 L default set, with
 * its ECU: film-compensating injection at lambda_ref, PI idle-speed control with
 * back-calculation anti-windup, deceleration fuel cut-off and a rev limiter. Physics:
 * docs/model.md section 3.
 *
 * The crank speed w is not an engine state here: it belongs to the assembly (the crank and the
 * converter pump are one shaft). The component is pure: no I/O, no allocation. Mode switches
 * (throttle closed, fuel cut, rev limiter, idle-valve saturation, misfire limit) are discrete
 * modes whose
 * switching surfaces are returned as event indicators; the assembly locates their roots and
 * calls atd_engine_update_modes at the event instant. */
#ifndef ATDRIVE_ENGINE_H
#define ATDRIVE_ENGINE_H

#include "atdrive/export.h"

#include "atdrive/context.h"
#include "atdrive/params.h"

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

/** Engine continuous states, in this order inside the assembly's state vector. */
enum {
    ATD_ENG_X_MANIFOLD_PRESSURE = 0, /**< p_m [Pa] */
    ATD_ENG_X_FILM_MASS = 1,         /**< fuel film mass m_ff [kg] */
    ATD_ENG_X_FUEL_LAG = 2,          /**< fuel flow after the injection-to-torque lag [kg/s] */
    ATD_ENG_X_ISC_INTEGRATOR = 3,    /**< idle-speed-control integrator u_i [-] */
    ATD_ENG_X_FUEL_USED = 4,         /**< injected fuel mass since the start [kg] */
    ATD_ENG_NX = 5
};

/** Engine event indicators (sign changes mark mode switches). */
enum {
    ATD_ENG_G_THROTTLE = 0,  /**< alpha - closed_throttle_deg (closed), alpha -
                                  (closed_throttle_deg - hysteresis) (open) [deg] */
    ATD_ENG_G_CUT_ON = 1,    /**< w - fuel_cut_on_rad_s [rad/s]; throttle closed, no cut */
    ATD_ENG_G_CUT_OFF = 2,   /**< w - fuel_cut_off_rad_s [rad/s]; during a cut */
    ATD_ENG_G_ISC_LOW = 3,   /**< u_unsat - 0 [-]; idle PI active */
    ATD_ENG_G_ISC_HIGH = 4,  /**< u_unsat - 1 [-]; idle PI active */
    ATD_ENG_G_MISFIRE = 5,   /**< sign of lambda_misfire - lambda, computed as
                                  (lambda_misfire L_th mdot_lag - mdot_ap) / isc_max_flow
                                  [-] so that it is finite without fuel */
    ATD_ENG_G_REV_LIMIT = 6, /**< rev_limit_rad_s - w while fuelled, w - rev_resume_rad_s
                                  while the limiter cuts the fuel [rad/s] */
    ATD_ENG_NG = 7
};

/** Idle-speed-control mode. */
typedef enum atd_isc_mode {
    ATD_ISC_FROZEN = 0,   /**< throttle open: valve = clamp(u_i), u_i held */
    ATD_ISC_LINEAR = 1,   /**< PI active, valve = u_unsat in (0, 1) */
    ATD_ISC_SAT_LOW = 2,  /**< PI active, valve = 0, back-calculation on */
    ATD_ISC_SAT_HIGH = 3, /**< PI active, valve = 1, back-calculation on */
    ATD_ISC_DASHPOT = 4   /**< fuel cut: valve and u_i held at dashpot_valve */
} atd_isc_mode;

/** Discrete state of engine and ECU. */
typedef struct atd_engine_modes {
    int throttle_closed; /**< 1 while alpha < closed_throttle_deg (from open: below it
                              minus closed_throttle_hysteresis_deg) */
    int fuel_cut;        /**< 1 while deceleration fuel cut-off is active */
    atd_isc_mode isc;    /**< idle-speed-control mode */
    int misfire;         /**< 1 while lambda > lambda_misfire (no indicated torque) */
    int rev_cut;         /**< 1 while the rev limiter cuts the fuel */
} atd_engine_modes;

/** Engine and ECU parameters (SI inside; files use the units in the key names). Defaults are
 *  the 2.0 L set of docs/model.md section 3 (built on Hendricks' dimensionless constants). */
typedef struct atd_engine_params {
    double ambient_pressure_Pa;        /**< p_a [Pa]; default 101325 */
    double ambient_temperature_K;      /**< T_a [K]; default 298 */
    double manifold_temperature_K;     /**< T_m [K] (isothermal manifold); default 300 */
    double gas_constant_J_kgK;         /**< R [J/(kg K)]; default 287 */
    double heat_capacity_ratio;        /**< k [-]; default 1.4 */
    double displacement_m3;            /**< V_d [m^3]; default 2.0e-3 */
    int cylinders;                     /**< n_cyl [-]; default 4 */
    double compression_ratio;          /**< r_c [-]; default 10 */
    double manifold_volume_m3;         /**< V_m [m^3]; default 3.0e-3 */
    double throttle_diameter_m;        /**< D_th [m]; default 0.058 */
    double throttle_discharge_coeff;   /**< C_d [-]; default 0.80 */
    double beta1_a1, beta1_a2;         /**< Hendricks beta1 constants [-]; 1.4073, 0.4087 */
    double beta2_p1, beta2_p2;         /**< Hendricks beta2 exponents [-]; 0.4404, 2.3143 */
    double beta2_pn, beta2_pc;         /**< beta2 normaliser and choke ratio [-]; 0.7404, 0.4125 */
    double beta2_pl;                   /**< beta2 is linear from here to 0 at p_r = 1 [-]; 0.98
                                            (1: Hendricks' root law up to p_r = 1) */
    double leak_flow_kg_s;             /**< closed-plate leak mdot_at0 [kg/s]; default 1.0e-3 */
    double isc_max_flow_kg_s;          /**< idle bypass valve capacity [kg/s]; default 5.0e-3 */
    double vol_eff_e0, vol_eff_e1, vol_eff_e2; /**< eta_v speed polynomial, n in krpm;
                                                    0.82, 0.075, -0.0094 */
    double residual_exponent;          /**< k_r [-]; default 1.35 */
    double exhaust_backpressure_coeff; /**< k_ex [Pa/(kg/s)^2]; default 2.0e6 */
    double stoich_afr;                 /**< L_th [-]; default 14.7 */
    double lambda_ref;                 /**< ECU target lambda [-]; default 1 */
    double fuel_lhv_J_kg;              /**< H_u [J/kg]; default 43.0e6 */
    double fuel_density_kg_L;          /**< [kg/L]; default 0.745 */
    double efficiency_scale;           /**< k_eta [-]; default 1.04 */
    double lambda_efficiency_cap;      /**< eta_lambda held above this lambda [-]; 1.35 */
    double lambda_misfire;             /**< no indicated torque above [-]; 1.6 */
    double fmep_f0_bar, fmep_f1_bar, fmep_f2_bar; /**< FMEP = f0 + f1 n + f2 n^2, n krpm;
                                                       0.70, 0.10, 0.035 */
    double film_tau_scale;             /**< factor on Hendricks' tau_f regression [-]; 1 */
    double film_fraction_max;          /**< upper clamp of the film fraction X [-]; 0.9 */
    double film_tau_min_s;             /**< lower clamp of the tau_f regression [s]; 0.05 */
    double film_tau_max_s;             /**< upper clamp of the tau_f regression [s]; 1.5 */
    double crank_inertia_kg_m2;        /**< J_e without the pump [kg m^2]; default 0.42 */
    double idle_speed_rad_s;           /**< idle target [rad/s]; default 750 rpm */
    double isc_kp_per_rad_s;           /**< PI gain [1/(rad/s)]; default 0.0020 /rpm */
    double isc_ki_per_rad;             /**< PI gain [1/rad]; default 0.0040 /(rpm s) */
    double isc_antiwindup_time_s;      /**< T_aw [s]; default 0.1 */
    double dashpot_valve;              /**< valve during fuel cut [-]; default 0.40 */
    double closed_throttle_deg;        /**< throttle counts as closed below [deg]; 1 */
    double closed_throttle_hysteresis_deg; /**< an open throttle closes again only below
                                                closed_throttle_deg minus this [deg]; 0.5 */
    double fuel_cut_on_rad_s;          /**< fuel cut starts above [rad/s]; 1500 rpm */
    double fuel_cut_off_rad_s;         /**< fuel resumes below [rad/s]; 1200 rpm */
    double rev_limit_rad_s;            /**< rev limiter cuts the fuel above [rad/s]; 6500 rpm */
    double rev_resume_rad_s;           /**< and lets it flow again below [rad/s]; 6300 rpm */
    double min_speed_rad_s;            /**< guard in divisions by speed [rad/s]; 1 */
    double accessory_torque_Nm;        /**< T_a, mechanical accessories on the crank [N m]; 0 */
    double accessory_electrical_power_W; /**< P_el, alternator electrical output [W]; 0 */
    double alternator_efficiency;      /**< eta_alt, electrical out / mechanical in [-]; 0.6 */
} atd_engine_params;

/** Which engine model a scenario runs (docs/model-engine.md, "engine from maps"). */
typedef enum atd_engine_model {
    ATD_ENGINE_MEAN_VALUE = 0, /**< the mean-value engine above (default, the paper's) */
    ATD_ENGINE_MAP = 1         /**< steady maps with a first-order torque lag */
} atd_engine_model;

#define ATD_EMAP_PATH_LEN 1024 /**< file names of the maps */
#define ATD_EMAP_SPEEDS_MAX 128 /**< speeds of a curve or of a map */
#define ATD_EMAP_POINTS_MAX 4096 /**< points of a map */

/** A map z(speed, y) given per speed: n_speeds speeds, increasing, each with the points
 *  row_start[i] .. row_start[i+1]-1 of y increasing (at least two). Linear in y within a row,
 *  then linear in speed between the rows; held at the ends (no extrapolation). */
typedef struct atd_engine_table {
    size_t n_speeds;
    double speed_rad_s[ATD_EMAP_SPEEDS_MAX];
    size_t row_start[ATD_EMAP_SPEEDS_MAX + 1];
    double y[ATD_EMAP_POINTS_MAX]; /**< torque [N m] (fuel map) or throttle [deg] */
    double z[ATD_EMAP_POINTS_MAX]; /**< fuel [kg/s] (fuel map) or torque [N m] */
} atd_engine_table;

/** The engine from maps: its tables (SI) and its own parameters. The ECU logic (closed
 *  throttle with hysteresis, fuel cut, rev limiter, idle PI) and the crank inertia are the
 *  mean-value engine's parameters (atd_engine_params), shared by both models. */
typedef struct atd_engine_map {
    atd_engine_model model;                    /**< ATD_ENGINE_MEAN_VALUE: the rest unused */
    char full_load_file[ATD_EMAP_PATH_LEN];    /**< .vfld as given (messages) */
    char fuel_map_file[ATD_EMAP_PATH_LEN];     /**< .vmap as given */
    char throttle_map_file[ATD_EMAP_PATH_LEN]; /**< throttle map as given */
    size_t n_full_load;                        /**< points of the full-load curve, >= 2 */
    double fl_speed_rad_s[ATD_EMAP_SPEEDS_MAX];
    double fl_torque_Nm[ATD_EMAP_SPEEDS_MAX];  /**< full-load torque [N m] */
    double fl_motoring_Nm[ATD_EMAP_SPEEDS_MAX]; /**< motoring (drag) torque [N m], <= full load */
    atd_engine_table throttle;                 /**< brake torque [N m] (speed, throttle deg) */
    atd_engine_table fuel;                     /**< fuel rate [kg/s] (speed, torque N m) */
    double torque_lag_s;                       /**< first-order torque lag tau [s]; 0.1 */
    double idle_torque_range_Nm;               /**< torque the idle valve adds fully open [N m] */
} atd_engine_map;

/** Parameters plus derived constants (throttle flow constant m_at1 ...). */
typedef struct atd_engine {
    atd_engine_params p;
    double m_at1;      /**< throttle flow constant [kg K^0.5/(s Pa)] */
    double open_flow_kg_s; /**< choked flow of the fully open plate, m_at1 p_a / sqrt(T_a) */
    double beta2_slope;    /**< -d beta2/d p_r on its linear end, beta2(p_l)/(1 - p_l) (0: none) */
    const atd_engine_map *map; /**< NULL: the mean-value engine; else the engine from maps
                                    (not owned: it must outlive the engine) */
} atd_engine;

/** Everything the engine computes at one instant (outputs and audit). */
typedef struct atd_engine_out {
    double torque_Nm;             /**< brake torque at the crank [N m] */
    double indicated_torque_Nm;   /**< indicated torque [N m] */
    double loss_torque_Nm;        /**< (FMEP + PMEP) V_d/(4 pi) [N m] */
    double throttle_flow_kg_s;    /**< through the plate incl. leak [kg/s] */
    double isc_flow_kg_s;         /**< through the idle bypass valve [kg/s] */
    double port_flow_kg_s;        /**< into the cylinders [kg/s] */
    double injected_fuel_kg_s;    /**< injector command [kg/s] */
    double cylinder_fuel_kg_s;    /**< fuel entering the cylinders (vapour + film) [kg/s] */
    double lambda;                /**< air/fuel equivalence ratio [-] (INFINITY without fuel) */
    double isc_valve;             /**< valve position [-] in [0, 1] (in the LINEAR mode it is
                                       u_unsat, which can pass a bound by the event-location
                                       tolerance before the switch is handled) */
    double vol_efficiency;        /**< eta_v [-] */
    double exhaust_pressure_Pa;   /**< p_ex [Pa] */
} atd_engine_out;

/** Defaults of the map engine's own values: model mean-value, no tables,
 *  torque lag 0.1 s, idle torque range 60 N m (about the mean-value engine's 63 N m). */
ATD_API void atd_engine_map_default(atd_engine_map *m);
/** The descriptor table of the map engine's own numbers (group "engine": torque_lag_s,
 *  idle_torque_range_Nm). */
ATD_API const atd_param_table *atd_engine_map_param_table(void);
/** Checks a map engine's tables against the full-load curve (speeds increasing, values
 *  finite, motoring <= full load, fuel >= 0, the fuel map covering motoring to full load at
 *  every speed of the full-load range) and its numbers; ATD_OK for a mean-value model. */
ATD_API int atd_engine_map_validate(atd_ctx *ctx, const atd_engine_map *m);
/** atd_engine_init with a map: map NULL or of model ATD_ENGINE_MEAN_VALUE gives the
 *  mean-value engine, else the engine from maps (map must outlive eng). The map engine uses
 *  the same state vector: x[ATD_ENG_X_FUEL_LAG] holds its lagged brake torque [N m],
 *  x[ATD_ENG_X_MANIFOLD_PRESSURE] and x[ATD_ENG_X_FILM_MASS] are held at 0. */
ATD_API int atd_engine_init_map(atd_ctx *ctx, atd_engine *eng, const atd_engine_params *p,
                                const atd_engine_map *map);
/** The steady maps of the mean-value engine eng (no map) at n_speeds speeds evenly from
 *  speed_min_rpm to speed_max_rpm (2 to ATD_EMAP_SPEEDS_MAX): full load (90 deg, idle valve closed),
 *  motoring (closed throttle in the fuel cut, valve at the dash-pot), the throttle map at
 *  fixed throttle nodes (valve closed) and the fuel map on the throttle map's torques (plus
 *  the motoring torque), and idle_torque_range_Nm from the valve's torque at idle speed
 *  (docs/model-engine.md, engine from maps). The map is then validated. */
ATD_API int atd_engine_map_from_engine(atd_ctx *ctx, const atd_engine *eng,
                                       double speed_min_rpm, double speed_max_rpm,
                                       size_t n_speeds, atd_engine_map *m);
/** Full-load and motoring torque of a map engine at speed w [N m] (ends held). */
ATD_API double atd_engine_map_full_load(const atd_engine_map *m, double w_rad_s);
ATD_API double atd_engine_map_motoring(const atd_engine_map *m, double w_rad_s);
/** z(w, y) of a table (atd_engine_table's interpolation). */
ATD_API double atd_engine_table_eval(const atd_engine_table *t, double w_rad_s, double y);

ATD_API void atd_engine_params_default(atd_engine_params *p);
ATD_API const atd_param_table *atd_engine_param_table(void);
ATD_API int atd_engine_init(atd_ctx *ctx, atd_engine *eng, const atd_engine_params *p);

/** Derivatives of the engine states x[ATD_ENG_NX] at throttle angle alpha_deg (0..90 deg, the
 *  range of Hendricks' beta1 fit) and crank speed w_rad_s in the given modes; dxdt and out
 *  (either may be NULL) receive the derivatives and every output. */
ATD_API void atd_engine_derivatives(const atd_engine *eng, const atd_engine_modes *m, double alpha_deg,
                            double w_rad_s, const double *x, double *dxdt, atd_engine_out *out);
/** The name in words of engine indicator i < ATD_ENG_NG ("engine lean-misfire limit"), for
 *  messages; "unknown engine indicator" otherwise. */
ATD_API const char *atd_engine_indicator_name(size_t i);
/** What changed from the modes before to after (one atd_engine_update_modes), in words; the
 *  first change found when several did. */
ATD_API const char *atd_engine_describe_change(const atd_engine_modes *before,
                                               const atd_engine_modes *after);
/** Event indicators g[ATD_ENG_NG]; those that do not apply in the current modes return a
 *  constant of fixed sign so that they never trigger. */
ATD_API void atd_engine_indicators(const atd_engine *eng, const atd_engine_modes *m, double alpha_deg,
                           double w_rad_s, const double *x, double *g);
/** The same, given the outputs `out` of atd_engine_derivatives at the same arguments: an
 *  assembly that has just evaluated the engine saves evaluating its port flow again. */
ATD_API void atd_engine_indicators_from(const atd_engine *eng, const atd_engine_modes *m,
                                        double alpha_deg, double w_rad_s, const double *x,
                                        const atd_engine_out *out, double *g);
/** Sets the modes consistent with the state at an event instant (or at the start) and applies
 *  the resets that go with them (u_i := dashpot at a fuel-cut start). Returns 1 when a mode
 *  changed or x was reset, 0 otherwise; a second call with nothing changed returns 0. */
ATD_API int atd_engine_update_modes(const atd_engine *eng, atd_engine_modes *m, double alpha_deg,
                            double w_rad_s, double *x);
/** Steady idle with the throttle closed: engine at idle_speed_rad_s delivering load_Nm to the
 *  pump; solves the valve position, manifold pressure, film and lag states (u_i = valve, fuel
 *  used 0) and returns the consistent modes (idle PI linear). ATD_ERR_NO_STEADY_STATE when
 *  the valve range [0, 1] cannot hold load_Nm. */
ATD_API int atd_engine_idle_steady(atd_ctx *ctx, const atd_engine *eng, double load_Nm, double *x,
                           atd_engine_modes *m);
/** Accessory load torque on the crank at speed w [N m] (model-engine.md, accessory load):
 *  T_a + P_el/eta_alt * w/(w^2 + w_min^2), with w_min = min_speed_rad_s. Not part of the
 *  engine's brake torque (atd_engine_out.torque_Nm): the driveline takes it off the crank.
 *  Exactly 0 with the default parameters. */
ATD_API double atd_engine_accessory_torque(const atd_engine_params *p, double w_rad_s);

/** Steady state at a fixed crank speed (dynamometer, w_rad_s >= min_speed_rad_s) and throttle
 *  angle, with the given fuel cut flag and the valve held at `valve` in [0, 1]: fills x
 *  (u_i = valve, fuel used 0; the valve is held in the FROZEN mode) and out (may be NULL). */
ATD_API int atd_engine_steady_at_speed(atd_ctx *ctx, const atd_engine *eng, double alpha_deg,
                               double w_rad_s, int fuel_cut, double valve, double *x,
                               atd_engine_out *out);

#ifdef __cplusplus
}
#endif
#endif
