/* Lock-up clutch, gearbox and vehicle parameters: defaults, tables, validation, clutch capacity.
 *
 * Lock-up clutch capacity (wet friction clutch between pump and turbine, model.md section 2):
 *   T_cap_full = mu * N * r_m * A_piston * dp                     (328 N m with the defaults)
 *   T_cap(t)   = T_cap_full * clamp(t_since_command / t_ramp, 0, 1)
 * Gearbox (paper eqs. 1-2, Table 2) and vehicle (paper Table 3): see driveline.c for their
 * equations in the assembly. */
#include <math.h>

#include "atdrive/driveline_components.h"
#include "atdrive/status.h"
#include "core/params_internal.h"

void atd_lockup_params_default(atd_lockup_params *p)
{
    p->friction_coeff = 0.12;
    p->faces = 2;
    p->mean_radius_m = 0.110;
    p->piston_area_m2 = 0.0207;
    p->apply_pressure_Pa = 6.0 * ATD_BAR;
    p->ramp_time_s = 0.5;
    p->static_factor = 1.0;
    p->engage_delay_s = 0.5;
}

static const atd_param_desc lockup_entries[] = {
    ATD_REAL(atd_lockup_params, friction_coeff, "friction_coeff", 1.0, 0.0, 1.0, 1, 0, "-",
             "kinetic friction coefficient of the facing in ATF (our choice, docs/model.md section 2)"),
    ATD_INT(atd_lockup_params, faces, "faces", 1, 20, "-", "number of friction faces"),
    ATD_REAL(atd_lockup_params, mean_radius_m, "mean_radius_m", 1.0, 0.0, 1.0, 1, 0, "m",
             "mean friction radius (r_o + r_i)/2"),
    ATD_REAL(atd_lockup_params, piston_area_m2, "piston_area_m2", 1.0, 0.0, 1.0, 1, 0, "m^2",
             "apply piston area"),
    ATD_REAL(atd_lockup_params, apply_pressure_Pa, "apply_pressure_bar", ATD_BAR, 0.0, 100.0, 1,
             0, "bar", "full apply pressure difference"),
    ATD_REAL(atd_lockup_params, ramp_time_s, "ramp_time_s", 1.0, 0.0, 60.0, 0, 0, "s",
             "linear capacity ramp from 0 to full after the command (0: step)"),
    ATD_REAL(atd_lockup_params, static_factor, "static_factor", 1.0, 1.0, 3.0, 0, 0, "-",
             "static / kinetic capacity ratio"),
    ATD_REAL(atd_lockup_params, engage_delay_s, "engage_delay_s", 1.0, 0.0, 60.0, 0, 0, "s",
             "driveline: delay of the lock-up command after entering a lock-up gear"),
};
static const atd_param_table lockup_table = {"lockup", lockup_entries,
                                             sizeof lockup_entries / sizeof lockup_entries[0]};

const atd_param_table *atd_lockup_param_table(void)
{
    return &lockup_table;
}

int atd_lockup_params_validate(atd_ctx *ctx, const atd_lockup_params *p)
{
    return atd_params_check(ctx, &lockup_table, p);
}

double atd_lockup_full_capacity(const atd_lockup_params *p)
{
    return p->friction_coeff * (double)p->faces * p->mean_radius_m * p->piston_area_m2 *
           p->apply_pressure_Pa;
}

double atd_lockup_capacity(const atd_lockup_params *p, double t_since_command_s)
{
    if (t_since_command_s < 0.0) {
        return 0.0;
    }
    double full = atd_lockup_full_capacity(p);
    if (p->ramp_time_s <= 0.0 || t_since_command_s >= p->ramp_time_s) {
        return full;
    }
    return full * t_since_command_s / p->ramp_time_s;
}

void atd_gearbox_params_default(atd_gearbox_params *p)
{
    static const double ratio[] = {2.8, 1.6, 1.1, 0.8};
    static const double eff[] = {0.94, 0.94, 1.0, 0.98};
    static const double up_kmh[] = {15.0, 30.0, 50.0};
    static const double down_kmh[] = {10.0, 22.0, 40.0};
    *p = (atd_gearbox_params){0};
    p->n_gears = p->n_efficiency = 4;
    p->n_upshift = p->n_downshift = 3;
    for (int i = 0; i < 4; i++) {
        p->ratio[i] = ratio[i];
        p->efficiency[i] = eff[i];
    }
    for (int i = 0; i < 3; i++) {
        p->upshift_speed_m_s[i] = up_kmh[i] * ATD_KMH;
        p->downshift_speed_m_s[i] = down_kmh[i] * ATD_KMH;
    }
    p->upshift_min_engine_speed_rad_s = 1000.0 * ATD_RPM;
    p->min_time_in_gear_s = 0.0;
    p->final_drive_ratio = 3.64;
    p->lockup_min_gear = 3;
}

static const atd_param_desc gearbox_entries[] = {
    ATD_ARRAY(atd_gearbox_params, ratio, n_gears, "ratios", 1.0, 0.0, 50.0, 1, 0, 1,
              ATD_MAX_GEARS, "-", "gear ratios GR_i = w_in/w_out, first gear first (paper Table 2)"),
    ATD_ARRAY(atd_gearbox_params, efficiency, n_efficiency, "efficiencies", 1.0, 0.0, 1.0, 1, 0,
              1, ATD_MAX_GEARS, "-", "gear efficiencies Eff_i (paper Table 2)"),
    ATD_ARRAY(atd_gearbox_params, upshift_speed_m_s, n_upshift, "upshift_speeds_kmh", ATD_KMH,
              0.0, 1000.0, 1, 0, 0, ATD_MAX_GEARS, "km/h",
              "upshift i -> i+1 when the vehicle speed reaches this (paper Table 2)"),
    ATD_ARRAY(atd_gearbox_params, downshift_speed_m_s, n_downshift, "downshift_speeds_kmh",
              ATD_KMH, 0.0, 1000.0, 0, 0, 0, ATD_MAX_GEARS, "km/h",
              "downshift i+1 -> i when the vehicle speed falls to this (ours)"),
    ATD_REAL(atd_gearbox_params, upshift_min_engine_speed_rad_s, "upshift_min_engine_speed_rpm",
             ATD_RPM, 0.0, 20000.0, 0, 0, "rpm", "upshifts only above this engine speed (paper)"),
    ATD_REAL(atd_gearbox_params, min_time_in_gear_s, "min_time_in_gear_s", 1.0, 0.0, 60.0, 0, 0,
             "s", "shortest time between two shifts"),
    ATD_REAL(atd_gearbox_params, final_drive_ratio, "final_drive_ratio", 1.0, 0.0, 50.0, 1, 0, "-",
             "final drive ratio (paper Table 3)"),
    ATD_INT(atd_gearbox_params, lockup_min_gear, "lockup_min_gear", 1, ATD_MAX_GEARS, "-",
            "lowest gear in which the lock-up clutch is applied (paper: gears 3 and 4)"),
};
static const atd_param_table gearbox_table = {"gearbox", gearbox_entries,
                                              sizeof gearbox_entries / sizeof gearbox_entries[0]};

const atd_param_table *atd_gearbox_param_table(void)
{
    return &gearbox_table;
}

int atd_gearbox_params_validate(atd_ctx *ctx, const atd_gearbox_params *p)
{
    int rc = atd_params_check(ctx, &gearbox_table, p);
    if (rc != ATD_OK) {
        return rc;
    }
    int n = p->n_gears;
    if (p->n_efficiency != n) {
        return atd_ctx_error(ctx, ATD_ERR_RANGE,
                             "gearbox.efficiencies has %d elements; it needs one per gear (%d)",
                             p->n_efficiency, n);
    }
    if (p->n_upshift != n - 1 || p->n_downshift != n - 1) {
        return atd_ctx_error(ctx, ATD_ERR_RANGE,
                             "gearbox.upshift_speeds_kmh and downshift_speeds_kmh have %d and %d "
                             "elements; each needs one per gear change (%d)",
                             p->n_upshift, p->n_downshift, n - 1);
    }
    for (int i = 1; i < n; i++) {
        if (!(p->ratio[i] < p->ratio[i - 1])) {
            return atd_ctx_error(ctx, ATD_ERR_RANGE,
                                 "gearbox.ratios: gear %d ratio %.6g is not below gear %d ratio "
                                 "%.6g; ratios must descend", i + 1, p->ratio[i], i,
                                 p->ratio[i - 1]);
        }
    }
    for (int i = 0; i < n - 1; i++) {
        if (i > 0 && !(p->upshift_speed_m_s[i] > p->upshift_speed_m_s[i - 1])) {
            return atd_ctx_error(ctx, ATD_ERR_RANGE,
                                 "gearbox.upshift_speeds_kmh: element %d (%.6g km/h) is not above "
                                 "element %d (%.6g km/h); shift speeds must ascend", i + 1,
                                 p->upshift_speed_m_s[i] / ATD_KMH, i,
                                 p->upshift_speed_m_s[i - 1] / ATD_KMH);
        }
        if (i > 0 && !(p->downshift_speed_m_s[i] > p->downshift_speed_m_s[i - 1])) {
            return atd_ctx_error(ctx, ATD_ERR_RANGE,
                                 "gearbox.downshift_speeds_kmh: element %d (%.6g km/h) is not "
                                 "above element %d (%.6g km/h); shift speeds must ascend", i + 1,
                                 p->downshift_speed_m_s[i] / ATD_KMH, i,
                                 p->downshift_speed_m_s[i - 1] / ATD_KMH);
        }
        if (!(p->downshift_speed_m_s[i] < p->upshift_speed_m_s[i])) {
            return atd_ctx_error(ctx, ATD_ERR_RANGE,
                                 "gearbox.downshift_speeds_kmh: element %d (%.6g km/h) must be "
                                 "below the matching upshift speed %.6g km/h (hysteresis)", i + 1,
                                 p->downshift_speed_m_s[i] / ATD_KMH,
                                 p->upshift_speed_m_s[i] / ATD_KMH);
        }
    }
    if (p->lockup_min_gear > n) {
        return atd_ctx_error(ctx, ATD_ERR_RANGE,
                             "gearbox.lockup_min_gear = %d: the gearbox has only %d gears",
                             p->lockup_min_gear, n);
    }
    return ATD_OK;
}

void atd_vehicle_params_default(atd_vehicle_params *p)
{
    p->mass_kg = 1417.0;
    p->rolling_resistance_coeff = 0.012;
    p->drag_coeff = 0.35;
    p->frontal_area_m2 = 2.58;
    p->tyre_radius_m = 0.3;
    p->wheel_inertia_kg_m2 = 1.5;
    p->air_density_kg_m3 = 1.2;
    p->gravity_m_s2 = 9.81;
}

static const atd_param_desc vehicle_entries[] = {
    ATD_REAL(atd_vehicle_params, mass_kg, "mass_kg", 1.0, 0.0, 1.0e6, 1, 0, "kg",
             "vehicle mass (paper Table 3)"),
    ATD_REAL(atd_vehicle_params, rolling_resistance_coeff, "rolling_resistance_coeff", 1.0, 0.0,
             1.0, 0, 0, "-", "rolling resistance coefficient C_rr (paper Table 3)"),
    ATD_REAL(atd_vehicle_params, drag_coeff, "drag_coeff", 1.0, 0.0, 5.0, 0, 0, "-",
             "aerodynamic drag coefficient C_d (paper Table 3)"),
    ATD_REAL(atd_vehicle_params, frontal_area_m2, "frontal_area_m2", 1.0, 0.0, 100.0, 0, 0, "m^2",
             "frontal area (paper Table 3)"),
    ATD_REAL(atd_vehicle_params, tyre_radius_m, "tyre_radius_m", 1.0, 0.0, 5.0, 1, 0, "m",
             "tyre rolling radius (paper Table 3)"),
    ATD_REAL(atd_vehicle_params, wheel_inertia_kg_m2, "wheel_inertia_kg_m2", 1.0, 0.0, 1.0e4, 0, 0,
             "kg m^2", "inertia of wheels and axles (paper Table 3)"),
    ATD_REAL(atd_vehicle_params, air_density_kg_m3, "air_density_kg_m3", 1.0, 0.0, 10.0, 0, 0,
             "kg/m^3", "air density (ours)"),
    ATD_REAL(atd_vehicle_params, gravity_m_s2, "gravity_m_s2", 1.0, 0.0, 100.0, 1, 0, "m/s^2",
             "gravitational acceleration (ours)"),
};
static const atd_param_table vehicle_table = {"vehicle", vehicle_entries,
                                              sizeof vehicle_entries / sizeof vehicle_entries[0]};

const atd_param_table *atd_vehicle_param_table(void)
{
    return &vehicle_table;
}

int atd_vehicle_params_validate(atd_ctx *ctx, const atd_vehicle_params *p)
{
    return atd_params_check(ctx, &vehicle_table, p);
}
