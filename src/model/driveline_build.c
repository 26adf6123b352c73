/* The automatic driveline's construction: its tables (states, outputs, inputs), the object
 * built from a scenario with its derived constants and nominal magnitudes, and its
 * destruction. The dynamics, events and initial state are driveline.c. */
#include <stdlib.h>
#include <string.h>

#include "atdrive/status.h"
#include "model/driveline_internal.h"

static const char *const dl_state_names[DL_NX] = {
    "engine_speed_rad_s", "turbine_speed_rad_s", "stator_speed_rad_s", "flow_m3_s",
    "wheel_speed_rad_s", "distance_m", "manifold_pressure_Pa", "film_mass_kg",
    "fuel_lag_kg_s", "isc_integrator", "fuel_used_kg", "engine_work_J", "fluid_loss_J",
    "slip_loss_J", "gearbox_loss_J", "road_loss_J", "brake_work_J"};

/* The outputs of every driveline, then those of one with a driver. */
static const atd_var dl_outputs[DL_NY_MAX] = {
#define DL_VAR_(id, name, unit, desc) {name, unit, desc},
    DL_OUTPUTS(DL_VAR_)
    DL_DRIVER_OUTPUTS(DL_VAR_)
#undef DL_VAR_
};

const atd_var atd_dl_inputs[DL_NU] = {
    {"throttle_deg", "deg", "throttle plate angle"},
    {"brake_Nm", "N m", "service brake torque at the wheels"},
    {"selector", "-", "selector lever, 1 drive, 0 neutral (a host sets these two)"},
};
const atd_input_info atd_dl_input_info[DL_NU] = {
    {0.0, 90.0, 0},
    {0.0, 1.0e5, 0},
    {ATD_SELECTOR_NEUTRAL, ATD_SELECTOR_DRIVE, 1},
};

static void dl_destroy(void *impl)
{
    driveline *d = impl;
    if (d) {
        atd_profile_free(&d->s.driveline.throttle_deg);
        atd_profile_free(&d->s.driveline.brake_Nm);
        atd_profile_free(&d->s.driveline.selector);
        atd_profile_free(&d->s.driveline.speed_trace_m_s);
        atd_profile_free(&d->s.driveline.grade);
        free(d);
    }
}

const atd_var *atd_driveline_outputs(size_t *ny)
{
    *ny = DL_NY;
    return dl_outputs;
}

const atd_var *atd_driveline_outputs_of(const atd_scenario *s, size_t *ny)
{
    *ny = s->driveline.speed_trace_m_s.n > 0 ? (size_t)DL_NY_MAX : (size_t)DL_NY;
    return dl_outputs;
}

const atd_var *atd_driveline_inputs(size_t *nu)
{
    *nu = DL_NU;
    return atd_dl_inputs;
}

int atd_driveline_build(atd_ctx *ctx, const atd_scenario *s, atd_assembly *a)
{
    driveline *d = calloc(1, sizeof *d);
    if (d == NULL) {
        return atd_ctx_error(ctx, ATD_ERR_NOMEM, "driveline: out of memory");
    }
    d->ctx = ctx;
    d->s = *s;
    d->s.rig = (atd_rig_def){0};
    d->s.driveline.throttle_deg = d->s.driveline.brake_Nm = d->s.driveline.selector =
        d->s.driveline.speed_trace_m_s = d->s.driveline.grade = (atd_profile){0};
    int rc = atd_profile_copy(&d->s.driveline.throttle_deg, &s->driveline.throttle_deg);
    if (rc == ATD_OK) {
        rc = atd_profile_copy(&d->s.driveline.brake_Nm, &s->driveline.brake_Nm);
    }
    if (rc == ATD_OK) {
        rc = atd_profile_copy(&d->s.driveline.selector, &s->driveline.selector);
    }
    if (rc == ATD_OK) {
        rc = atd_profile_copy(&d->s.driveline.speed_trace_m_s, &s->driveline.speed_trace_m_s);
    }
    if (rc == ATD_OK) {
        rc = atd_profile_copy(&d->s.driveline.grade, &s->driveline.grade);
    }
    if (rc == ATD_OK) {
        rc = atd_converter_init(ctx, &d->tc, &s->converter);
    }
    if (rc == ATD_OK) {
        rc = atd_engine_init_map(ctx, &d->eng, &s->engine, &d->s.engine_map);
    }
    if (rc != ATD_OK) {
        dl_destroy(d);
        return rc;
    }
    const atd_vehicle_params *vp = &s->vehicle;
    double wheel_inertia = vp->mass_kg * vp->tyre_radius_m * vp->tyre_radius_m +
                           vp->wheel_inertia_kg_m2;
    atd_mech_init(&d->mech, &d->tc, s->engine.crank_inertia_kg_m2, 5, wheel_inertia);
    /* Nominal magnitudes for the absolute tolerances (atol times these; model.md section 9).
     * The flow's is the size of the part-load and reverse flows (0.005-0.025 m^3/s in the
     * paper's coasting runs), not of the full-load flow. The energies' makes each term of the
     * energy balance accurate to about 1e-5 J per step: with 1e3 J a vehicle braked to a stop
     * put some 0.1 J into the residual, a few 1e-6 of a small run's energy, at 10 % fewer
     * steps. The wheel's is small because the vehicle's
     * inertia is large: an error dw in the wheel speed is an error (m r^2 + J_w) w dw in the
     * kinetic energy, 0.6 J per step with a nominal of 50 rad/s at 90 km/h, and the energy
     * audit of a long run with many events added those up; with 1 rad/s it is about 0.01 J,
     * the size of the relative tolerance's share. */
    const double nominal[DL_NX] = {
        100.0, 100.0, 100.0, 0.01, 1.0, 100.0,    /* speeds, flow, wheel, distance */
        5.0e4, 1.0e-4, 1.0e-3, 1.0, 1.0e-2,       /* engine: p_m, film, lag, u_i, fuel */
        10.0, 10.0, 10.0, 10.0, 10.0, 10.0        /* energies */
    };
    memcpy(d->x_nominal, nominal, sizeof nominal);
    for (int i = 0; i < DL_NX; i++) {
        d->state_names[i] = dl_state_names[i];
    }
    if (d->eng.map != NULL) {
        /* The engine from maps keeps its lagged torque where the fuel lag is. */
        d->x_nominal[DX_ENG + ATD_ENG_X_FUEL_LAG] = 10.0;
        d->state_names[DX_ENG + ATD_ENG_X_FUEL_LAG] = "engine_torque_lag_Nm";
    }
    /* The driver's and the grade's states only when there is a driver or a grade: a
     * driveline without them integrates exactly the states it always had. */
    d->nx = DL_NX;
    d->has_driver = s->driveline.speed_trace_m_s.n > 0;
    d->has_grade = s->driveline.grade.n > 0;
    d->ix_driver = d->ix_grade = -1;
    if (d->has_driver) {
        d->ix_driver = (int)d->nx++;
        d->x_nominal[d->ix_driver] = 1000.0;
        d->state_names[d->ix_driver] = "driver_integral_N";
    }
    if (d->has_grade) {
        d->ix_grade = (int)d->nx++;
        d->x_nominal[d->ix_grade] = 10.0;
        d->state_names[d->ix_grade] = "potential_energy_J";
    }
    /* The accessory and oil-pump work states only when one of the losses is not zero. */
    d->has_losses =
        s->engine.accessory_torque_Nm != 0.0 || s->engine.accessory_electrical_power_W != 0.0 ||
        s->gearbox.oil_pump_torque_Nm != 0.0 || s->gearbox.oil_pump_speed_coeff != 0.0 ||
        (s->gearbox.oil_pump_pressure_coeff != 0.0 && s->gearbox.line_pressure_Pa != 0.0);
    d->ix_accessory = d->ix_oil_pump = -1;
    if (d->has_losses) {
        d->ix_accessory = (int)d->nx++;
        d->x_nominal[d->ix_accessory] = 1000.0;
        d->state_names[d->ix_accessory] = "accessory_work_J";
        d->ix_oil_pump = (int)d->nx++;
        d->x_nominal[d->ix_oil_pump] = 1000.0;
        d->state_names[d->ix_oil_pump] = "oil_pump_loss_J";
    }
    /* The table converter: no flow and no stator of its own (mech.h); with a lag, its two
     * torques are states. */
    d->table = s->converter_model.kind == ATD_CONVERTER_TABLE;
    d->mech.no_fluid = d->table;
    d->has_lag = d->table && s->converter_model.lag_s > 0.0;
    d->ix_lag = -1;
    if (d->has_lag) {
        d->ix_lag = (int)d->nx;
        d->nx += 2;
        d->x_nominal[d->ix_lag] = d->x_nominal[d->ix_lag + 1] = 100.0;
        d->state_names[d->ix_lag] = "converter_pump_torque_Nm";
        d->state_names[d->ix_lag + 1] = "converter_turbine_torque_Nm";
    }
    a->impl = d;
    a->destroy = dl_destroy;
    a->state_size = atd_driveline_state_size;
    a->state_save = atd_driveline_state_save;
    a->state_restore = atd_driveline_state_restore;
    a->host = &d->host;
    a->scenario = &d->s;
    static const char *const own_names[DL_NG - DG_POWER_FLOW] = {
        "gearbox power direction (driving or coasting)",
        "vehicle at rest (comes to rest, or its holding torque exceeds the hold forwards)",
        "held vehicle's holding torque exceeds the hold backwards",
        "upshift speed", "upshift minimum engine speed", "downshift speed",
        "kickdown throttle", "kickdown speed", "lock-up schedule speed",
        "lock-up tip-out or tip-in throttle", "selector gear limit downshift speed"};
    for (int i = 0; i < DL_NG; i++) {
        d->indicator_names[i] = i < DG_ENG              ? atd_cpl_indicator_names[i]
                                : i < DG_POWER_FLOW     ? atd_engine_indicator_name(
                                                          (size_t)(i - DG_ENG))
                                                        : own_names[i - DG_POWER_FLOW];
    }
    size_t ny = 0;
    (void)atd_driveline_outputs_of(s, &ny);
    a->model = (atd_model){.self = d, .ops = &atd_dl_ops, .nx = d->nx, .ng = DL_NG, .ny = ny,
                           .nu = DL_NU, .state_names = d->state_names,
                           .indicator_names = d->indicator_names, .x_nominal = d->x_nominal,
                           .output_vars = dl_outputs, .input_vars = atd_dl_inputs,
                           .input_info = atd_dl_input_info, .ctx = ctx,
                           .update_covers_time_events = 1};
    return ATD_OK;
}
