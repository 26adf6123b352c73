/* The automatic driveline's state and layout (internal header), shared by its dynamics and
 * events (driveline.c) and its construction (driveline_build.c): the state, indicator and
 * output indices, the evaluation and its memo, the driveline object. */
#ifndef ATD_MODEL_DRIVELINE_INTERNAL_H
#define ATD_MODEL_DRIVELINE_INTERNAL_H

#include "model/coupling.h"
#include "model/kind.h"

enum {
    DX_DIST = 5,
    DX_ENG = 6,
    DX_E_ENGINE = DX_ENG + ATD_ENG_NX,
    DX_E_FLUID,
    DX_E_SLIP,
    DX_E_GEAR,
    DX_E_ROAD,
    DX_E_BRAKE,
    DL_NX
};

enum {
    DG_ENG = ATD_CPL_NG,
    DG_POWER_FLOW = DG_ENG + ATD_ENG_NG,
    DG_WHEEL_A,
    DG_WHEEL_B,
    DG_UP_SPEED,
    DG_UP_ENGINE,
    DG_DOWN_SPEED,
    DG_KICKDOWN_THROTTLE,
    DG_KICKDOWN_SPEED,
    DG_LOCK_SPEED,
    DG_LOCK_THROTTLE,
    DG_LIMIT_SPEED,
    DL_NG
};

#define DL_OUTPUTS(X)                                                                      \
    X(TIME, "time_s", "s", "simulation time")                                              \
    X(THROTTLE, "throttle_deg", "deg", "throttle plate angle")                             \
    X(WE, "engine_speed_rad_s", "rad/s", "engine (and pump) speed")                        \
    X(NE, "engine_speed_rpm", "rpm", "engine speed")                                       \
    X(TE, "engine_torque_Nm", "N m", "engine brake torque at the crank")                   \
    X(PM, "manifold_pressure_Pa", "Pa", "intake manifold pressure")                        \
    X(FUEL_RATE, "fuel_rate_kg_s", "kg/s", "injected fuel flow")                           \
    X(FUEL_USED, "fuel_used_kg", "kg", "injected fuel since the start")                    \
    X(LAMBDA, "lambda", "-", "air/fuel equivalence ratio in the cylinders")                \
    X(FUEL_CUT, "fuel_cut", "-", "1 deceleration fuel cut-off, 2 rev limiter, 0 fuelled")   \
    X(ISC, "idle_valve", "-", "idle bypass valve position")                                \
    X(AIR, "air_flow_kg_s", "kg/s", "air flow into the cylinders")                         \
    X(POWER, "engine_power_W", "W", "engine brake power")                                  \
    X(WT, "turbine_speed_rad_s", "rad/s", "turbine speed")                                 \
    X(WS, "stator_speed_rad_s", "rad/s", "stator speed")                                   \
    X(Q, "flow_m3_s", "m3/s", "torus flow (> 0 forward)")                                  \
    X(TP, "pump_torque_Nm", "N m", "converter torque on the pump side incl. lock-up")      \
    X(TT, "turbine_torque_Nm", "N m", "converter torque delivered to the turbine")         \
    X(SR, "speed_ratio", "-", "turbine/pump speed")                                        \
    X(TR, "torque_ratio", "-", "turbine/pump torque (converter internal)")                 \
    X(EFF, "efficiency", "-", "SR*TR")                                                     \
    X(STATOR_HELD, "stator_held", "-", "1 held by the one-way clutch")                     \
    X(FLOW_MODE, "flow_mode", "-", "1 forward, 0 stuck, -1 reverse")                       \
    X(LOCKUP, "lockup_state", "-", "0 open, 1 slipping, 2 locked")                         \
    X(TC, "lockup_torque_Nm", "N m", "lock-up clutch torque from pump to turbine")         \
    X(GEAR, "gear", "-", "engaged gear, 0 in neutral")                                     \
    X(SELECTOR, "selector", "-", "1 drive, 0 neutral")                                     \
    X(TGB, "gearbox_input_torque_Nm", "N m", "torque from the turbine into the gearbox")   \
    X(V, "vehicle_speed_m_s", "m/s", "forward velocity")                                   \
    X(VKMH, "vehicle_speed_kmh", "km/h", "forward velocity")                               \
    X(ACC, "acceleration_m_s2", "m/s^2", "forward acceleration dv/dt from the model")      \
    X(DIST, "distance_m", "m", "distance travelled")                                       \
    X(E_ENG, "engine_work_J", "J", "engine brake work since the start")                    \
    X(E_KIN, "kinetic_energy_change_J", "J", "kinetic energy change of all inertias")      \
    X(E_FLUID, "fluid_loss_J", "J", "converter fluid loss")                                \
    X(E_SLIP, "slip_loss_J", "J", "lock-up clutch slip loss")                              \
    X(E_GEAR, "gearbox_loss_J", "J", "gearbox loss")                                       \
    X(E_SHIFT, "shift_loss_J", "J", "kinetic energy lost in gear engagements (shifts, N-D)") \
    X(E_ROAD, "road_loss_J", "J", "rolling and aerodynamic loss")                          \
    X(E_BRAKE, "brake_work_J", "J", "service brake work")                                  \
    X(RESIDUAL, "energy_residual_J", "J", "engine work minus all terms")

/* The states a driveline has beyond DL_NX, appended in this order when present: the
 * driver's integrator (with a speed trace), the work against gravity (with a grade), the
 * accessory and oil-pump work (with those losses) and the lagged pump and turbine torques
 * (the table converter with a lag). A
 * driveline without them has exactly the states, and the results bit for bit, of one
 * without the driver and grade. */
#define DL_NX_MAX (DL_NX + 6)

/* The outputs a driveline with a driver has after DL_OUTPUTS. */
#define DL_DRIVER_OUTPUTS(X)                                                               \
    X(VREF, "reference_speed_kmh", "km/h", "speed of the trace the driver follows")       \
    X(BRAKE, "brake_Nm", "N m", "service brake torque at the wheels")                      \
    X(DEMAND, "driver_demand_N", "N", "driver's demand force before the pedal limits")     \
    X(INTEGRAL, "driver_integral_N", "N", "driver's integrator state")                     \
    X(GRADE, "grade", "-", "road grade, rise over run")                                    \
    X(E_POT, "potential_energy_J", "J", "work against gravity on the grade since the start")

enum {
#define DL_ENUM_(id, name, unit, desc) DY_##id,
    DL_OUTPUTS(DL_ENUM_)
    DL_DRIVER_OUTPUTS(DL_ENUM_)
#undef DL_ENUM_
        DL_NY_MAX
};
#define DL_NY DY_VREF

/* Inputs: the scenario's profiles driveline.throttle, .brake and .selector by default. The
 * throttle is in degrees, as in the files, the engine's throttle map and the output
 * throttle_deg. */
enum { DU_THROTTLE, DU_BRAKE, DU_SELECTOR, DL_NU };

_Static_assert(DL_NU <= ATD_MAX_INPUTS, "the driveline's inputs fit atd_host_state");

typedef struct dl_eval {
    double v[ATD_V_MAX], F[ATD_V_MAX], dv[ATD_V_MAX], lambda[ATD_CON_COUNT];
    atd_converter_fluid fl;
    atd_engine_out eo;
    double deng[ATD_ENG_NX];
    double throttle_deg, capacity_Nm, clutch_kin_Nm, roll_Nm, aero_Nm, brake_Nm;
    double brake_cmd_Nm;      /* the brake input: the profile's, the host's or the driver's */
    double v_ref_m_s;         /* the trace's speed (with a driver) */
    double demand_N;          /* the driver's demand force */
    double dintegral_N_s;     /* the driver's integrator rate */
    double grade;             /* road grade [-] */
    double gravity_N;         /* m g sin(atan(grade)), along the road, backwards uphill */
    double accessory_Nm;      /* accessory load on the crank */
    double oil_pump_Nm;       /* transmission oil-pump drag on the pump side */
    double lag_Nm[2];         /* table converter with a lag: the lagged pump and turbine
                               * torques (its states) */
    double dlag_Nm_s[2];      /* their rates */
} dl_eval;

/* The states other than the mechanics and the engine that an evaluation depends on. */
typedef struct dl_aux {
    double distance_m;
    double integral_N;
    double lag_Nm[2]; /* the table converter's lagged torques (0 without the lag) */
} dl_aux;

/* The evaluations at the last two (t, x) that derivatives, indicators or outputs were asked
 * for. The fixed-step mode asks for the derivatives and the indicators at the end of every
 * step, and after an event both solvers ask for outputs, derivatives and indicators at the
 * same point: each such group costs one evaluation. CVODE's driver checks the indicators at
 * each output time inside a step, then at the step's end, and then asks for the outputs at
 * the output times: the second slot keeps a sample's evaluation for its row. An evaluation
 * depends on t, on the states before DX_E_ENGINE (the accumulators after them feed nothing)
 * and on the modes; the event update and the initial state, which change the modes, clear
 * the memo. */
typedef struct dl_memo {
    int valid;
    double t;
    double x[DX_E_ENGINE];
    dl_aux aux;
    dl_eval e;
} dl_memo;

typedef struct driveline {
    atd_ctx *ctx;
    atd_scenario s;
    atd_host_state host; /* inputs from the host, initialized */
    atd_converter tc;
    atd_engine eng;
    atd_mech mech;
    size_t nx;              /* DL_NX plus the driver's and the grade's states */
    int has_driver;         /* a speed trace: the driver sets throttle and brake */
    int has_grade;          /* a grade profile */
    int ix_driver, ix_grade; /* their state indices (-1: none) */
    int has_losses;         /* accessory load or oil-pump drag not zero: their two work states */
    int ix_accessory, ix_oil_pump; /* their state indices (-1: none) */
    int table;              /* the table converter (converter_model.kind TABLE) */
    int has_lag;            /* the table converter with a lag: its two torque states */
    int ix_lag;             /* the first of them (-1: none) */
    double x_nominal[DL_NX_MAX];
    const char *state_names[DL_NX_MAX];
    /* Discrete state. */
    atd_engine_modes em;
    int gear;               /* 1..n: selected gear (kept in neutral for re-engagement) */
    int drive;              /* selector in drive (or reverse): a gear engaged */
    int reverse;            /* the reverse gear engaged (with drive) */
    int max_gear;           /* the selector's gear limit (n_gears in D) */
    double selector_pos;    /* the selector position the modes follow */
    int power_dir;          /* +1 driving (eta), -1 coasting (1/eta) */
    int wheel_dir;          /* +1 / -1 direction while moving */
    int commanded;          /* lock-up clutch commanded */
    double t_command;       /* [s] */
    double t_gear;          /* when the current gear was entered [s] */
    double shift_loss_J;    /* kinetic energy lost in gear engagements */
    double event_loss_J;    /* kinetic energy lost in velocity projections */
    double kinetic0_J;
    double t_last_event;
    atd_cpl_flags flags;
    dl_memo memo[2];
    int memo_next; /* the slot the next new evaluation goes to (the older one) */
    const char *indicator_names[DL_NG]; /* the coupling's, the engine's and the driveline's */
} driveline;

/* The model's operations (driveline.c), its tables (driveline_build.c). */
extern const atd_model_ops atd_dl_ops;
extern const atd_var atd_dl_inputs[DL_NU];
extern const atd_input_info atd_dl_input_info[DL_NU];

/* The states beyond the mechanics and the engine that an evaluation reads. */
static inline dl_aux aux_of(const driveline *d, const double *x)
{
    return (dl_aux){x[DX_DIST],
                    d->has_driver ? x[d->ix_driver] : 0.0,
                    {d->has_lag ? x[d->ix_lag] : 0.0, d->has_lag ? x[d->ix_lag + 1] : 0.0}};
}

/* Whether the lock-up clutch may close: enabled, in a forward gear from its lowest on. */
static inline int dl_lockup_allowed(const driveline *d)
{
    return d->s.driveline.lockup_enabled && d->drive && !d->reverse &&
           d->gear >= d->s.gearbox.lockup_min_gear;
}

/* The selector input at t: the host's, or the profile's. */
static inline double dl_selector_input(const driveline *d, double t)
{
    return d->host.host_inputs ? d->host.u[DU_SELECTOR]
                               : atd_profile_eval(&d->s.driveline.selector, t);
}

/* The lock-up clutch's capacity at t [N m] (0 unless commanded). */
static inline double dl_capacity(const driveline *d, double t)
{
    return d->commanded ? atd_lockup_capacity(&d->s.lockup, t - d->t_command) : 0.0;
}

/* What rolling resistance and the brake brake_Nm can hold the vehicle at rest with [N m]. */
static inline double dl_hold_capacity(const driveline *d, double brake_Nm)
{
    const atd_vehicle_params *vp = &d->s.vehicle;
    return vp->tyre_radius_m * vp->mass_kg * vp->gravity_m_s2 * vp->rolling_resistance_coeff +
           brake_Nm;
}

/* The event iteration's solves: the engine states it uses and its last evaluation e.
 * solved: e was evaluated in the current pass of the iteration, at the speeds and modes the
 * converter rules left when they changed nothing. The engine part is kept with the time,
 * crank speed, engine states and modes it was evaluated at. */
typedef struct dl_solve_ctx {
    driveline *d;
    const double *x_eng;
    dl_aux aux;
    int solved;
    /* e is the whole evaluation at the speeds e.v in the current modes: the solver's own,
     * taken over at the start of the update. It serves the first solve only, and only in
     * the first pass, before any rule has changed a mode. */
    int whole_valid;
    int engine_valid;
    double t_eng, wp_eng, throttle_eng, x_eng_at[ATD_ENG_NX];
    atd_engine_modes em;
    dl_eval e;
} dl_solve_ctx;

/* Shared by the model's files: the gear's constants and refactoring, the inputs and the
 * evaluation at (t, x) through the memo, the event iteration's solve (driveline.c); the
 * time events and the event update (driveline_events.c); the audit and outputs
 * (driveline_outputs.c). */
void dl_set_gear_constants(driveline *d);
int dl_apply_gear(driveline *d);
void dl_inputs_at(const driveline *d, double t, const double *v, dl_aux aux, dl_eval *e);
const dl_eval *dl_evaluation_at(driveline *d, double t, const double *x);
int dl_solve(void *self, double t, const double *v, double *dv, double *lambda);
double dl_next_time_event(void *self, double t);
int dl_input_rules(driveline *d, double t, double *v, double th);
void dl_describe(void *self, char *buf, size_t len);
int dl_event_update(void *self, double t, double *x, const int *roots);
int dl_audit(void *self, double t, const double *x, atd_energy_audit *a);
int dl_outputs_fn(void *self, double t, const double *x, double *y);

/* The memo of the last two evaluations (driveline_memo.c): the slot that holds (t, x) or
 * NULL; the slot a new evaluation goes to; both emptied; after an event update, the final
 * pass's evaluation e kept for (t, x) when x maps back to the speeds e was made at. */
/* Whether n doubles are the same bit for bit. */
int dl_same_bits(const double *a, const double *b, size_t n);
dl_memo *dl_memo_find(driveline *d, double t, const double *x);
dl_memo *dl_memo_take(driveline *d);
void dl_memo_clear(driveline *d);
void dl_memo_seed(driveline *d, double t, const double *x, const dl_eval *e);

#endif
