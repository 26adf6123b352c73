/* The mean-value engine's parameters: their defaults (the engine of the paper) and their
 * table (file keys, units, ranges, descriptions: docs/file-formats.md). The model and the
 * checks across parameters are in engine.c. */
#include <stddef.h>

#include "atdrive/driveline_components.h"
#include "atdrive/engine.h"
#include "core/params_internal.h"

void atd_engine_params_default(atd_engine_params *p)
{
    p->ambient_pressure_Pa = 101325.0;
    p->ambient_temperature_K = 298.0;
    p->manifold_temperature_K = 300.0;
    p->gas_constant_J_kgK = 287.0;
    p->heat_capacity_ratio = 1.4;
    p->displacement_m3 = 2.0e-3;
    p->cylinders = 4;
    p->compression_ratio = 10.0;
    p->manifold_volume_m3 = 3.0e-3;
    p->throttle_diameter_m = 0.058;
    p->throttle_discharge_coeff = 0.80;
    p->beta1_a1 = 1.4073;
    p->beta1_a2 = 0.4087;
    p->beta2_p1 = 0.4404;
    p->beta2_p2 = 2.3143;
    p->beta2_pn = 0.7404;
    p->beta2_pc = 0.4125;
    p->beta2_pl = 0.98;
    p->leak_flow_kg_s = 1.0e-3;
    p->isc_max_flow_kg_s = 5.0e-3;
    p->vol_eff_e0 = 0.82;
    p->vol_eff_e1 = 0.075;
    p->vol_eff_e2 = -0.0094;
    p->residual_exponent = 1.35;
    p->exhaust_backpressure_coeff = 2.0e6;
    p->stoich_afr = 14.7;
    p->lambda_ref = 1.0;
    p->fuel_lhv_J_kg = 43.0e6;
    p->fuel_density_kg_L = 0.745;
    p->efficiency_scale = 1.04;
    p->lambda_efficiency_cap = 1.35;
    p->lambda_misfire = 1.6;
    p->fmep_f0_bar = 0.70;
    p->fmep_f1_bar = 0.10;
    p->fmep_f2_bar = 0.035;
    p->film_tau_scale = 1.0;
    p->film_fraction_max = 0.9;
    p->film_tau_min_s = 0.05;
    p->film_tau_max_s = 1.5;
    p->crank_inertia_kg_m2 = 0.42;
    p->idle_speed_rad_s = 750.0 * ATD_RPM;
    p->isc_kp_per_rad_s = 0.0020 / ATD_RPM;
    p->isc_ki_per_rad = 0.0040 / ATD_RPM;
    p->isc_antiwindup_time_s = 0.1;
    p->dashpot_valve = 0.40;
    p->closed_throttle_deg = 1.0;
    p->closed_throttle_hysteresis_deg = 0.5;
    p->fuel_cut_on_rad_s = 1500.0 * ATD_RPM;
    p->fuel_cut_off_rad_s = 1200.0 * ATD_RPM;
    p->rev_limit_rad_s = 6500.0 * ATD_RPM;
    p->rev_resume_rad_s = 6300.0 * ATD_RPM;
    p->min_speed_rad_s = 1.0;
    p->accessory_torque_Nm = 0.0;
    p->accessory_electrical_power_W = 0.0;
    p->alternator_efficiency = 0.6;
}

#define ENG_REAL(field, key, scale, lo, hi, lo_open, hi_open, unit, desc) \
    ATD_REAL(atd_engine_params, field, key, scale, lo, hi, lo_open, hi_open, unit, desc)

static const atd_param_desc engine_entries[] = {
    ENG_REAL(ambient_pressure_Pa, "ambient_pressure_bar", ATD_BAR, 0.3, 1.2, 0, 0, "bar",
             "ambient pressure p_a upstream of the throttle (standard atmosphere)"),
    ENG_REAL(ambient_temperature_K, "ambient_temperature_K", 1.0, 200.0, 350.0, 0, 0, "K",
             "ambient temperature T_a upstream of the throttle (standard ambient)"),
    ENG_REAL(manifold_temperature_K, "manifold_temperature_K", 1.0, 200.0, 400.0, 0, 0, "K",
             "intake manifold temperature T_m, constant (isothermal manifold, SAE 900616)"),
    ENG_REAL(gas_constant_J_kgK, "gas_constant_J_kgK", 1.0, 200.0, 400.0, 0, 0, "J/(kg K)",
             "specific gas constant R of the intake air"),
    ENG_REAL(heat_capacity_ratio, "heat_capacity_ratio", 1.0, 1.0, 1.7, 1, 0, "-",
             "ratio of specific heats k of air, sets the choked flow function Psi_max"),
    ENG_REAL(displacement_m3, "displacement_L", 1.0e-3, 0.0, 20.0, 1, 0, "L",
             "total swept volume V_d (2.0 L class engine, docs/model-engine.md, ours)"),
    ATD_INT(atd_engine_params, cylinders, "cylinders", 1, 16, "-",
            "number of cylinders n_cyl, sets the injection-to-torque delay (table 3.3)"),
    ENG_REAL(compression_ratio, "compression_ratio", 1.0, 1.0, 25.0, 1, 0, "-",
             "compression ratio r_c in the residual-gas factor of eta_v (MVEMLib form)"),
    ENG_REAL(manifold_volume_m3, "manifold_volume_L", 1.0e-3, 0.0, 50.0, 1, 0, "L",
             "intake manifold volume V_m, plenum plus runners, 1.5 V_d (table 3.3, ours)"),
    ENG_REAL(throttle_diameter_m, "throttle_diameter_mm", 1.0e-3, 0.0, 200.0, 1, 0, "mm",
             "throttle bore D_th (typical 2 L throttle body, table 3.3, ours)"),
    ENG_REAL(throttle_discharge_coeff, "throttle_discharge_coeff", 1.0, 0.0, 1.0, 1, 0, "-",
             "throttle discharge coefficient C_d in m_at1 = C_d A_th Psi_max / sqrt(R)"),
    ENG_REAL(beta1_a1, "beta1_a1", 1.0, 0.0, 3.0, 0, 0, "-",
             "throttle angle function beta1 = 1 - a1 cos + a2 cos^2 (Hendricks, SAE 960037)"),
    ENG_REAL(beta1_a2, "beta1_a2", 1.0, -1.0, 3.0, 0, 0, "-",
             "throttle angle function beta1, quadratic coefficient (Hendricks, SAE 960037)"),
    ENG_REAL(beta2_p1, "beta2_p1", 1.0, 0.0, 5.0, 1, 0, "-",
             "pressure function beta2 = sqrt(p_r^p1 - p_r^p2)/p_n, first exponent "
             "(Hendricks & Sorenson, SAE 900616)"),
    ENG_REAL(beta2_p2, "beta2_p2", 1.0, 0.0, 5.0, 1, 0, "-",
             "pressure function beta2, second exponent (Hendricks & Sorenson, SAE 900616)"),
    ENG_REAL(beta2_pn, "beta2_pn", 1.0, 0.0, 2.0, 1, 0, "-",
             "pressure function beta2 normaliser, beta2(p_c) = 1 (SAE 900616)"),
    ENG_REAL(beta2_pc, "beta2_pc", 1.0, 0.0, 1.0, 1, 1, "-",
             "pressure ratio below which the throttle flow is choked (fit of SAE 900616)"),
    ENG_REAL(beta2_pl, "beta2_pl", 1.0, 0.9, 1.0, 0, 0, "-",
             "pressure ratio from which beta2 falls linearly to 0 at p_r = 1, bounding the "
             "manifold's fastest rate (1: the root law to the end; docs/model-engine.md)"),
    ENG_REAL(leak_flow_kg_s, "leak_flow_g_s", 1.0e-3, 0.0, 100.0, 0, 0, "g/s",
             "closed-plate leak mdot_at0 added to the throttle flow (table 3.3, ours)"),
    ENG_REAL(isc_max_flow_kg_s, "isc_max_flow_g_s", 1.0e-3, 0.0, 100.0, 1, 0, "g/s",
             "idle bypass valve flow when fully open and choked (table 3.3, ours)"),
    ENG_REAL(vol_eff_e0, "vol_eff_e0", 1.0, 0.0, 1.5, 1, 0, "-",
             "volumetric efficiency speed polynomial, constant term (table 3.3, ours)"),
    ENG_REAL(vol_eff_e1, "vol_eff_e1_per_krpm", 1.0, -1.0, 1.0, 0, 0, "1/krpm",
             "volumetric efficiency speed polynomial, linear term (table 3.3, ours)"),
    ENG_REAL(vol_eff_e2, "vol_eff_e2_per_krpm2", 1.0, -1.0, 1.0, 0, 0, "1/krpm^2",
             "volumetric efficiency speed polynomial, quadratic term (table 3.3, ours)"),
    ENG_REAL(residual_exponent, "residual_exponent", 1.0, 1.0, 2.0, 0, 0, "-",
             "exponent k_r of the residual-gas factor of eta_v (MVEMLib form)"),
    ENG_REAL(exhaust_backpressure_coeff, "exhaust_backpressure_coeff_Pa_s2_kg2", 1.0, 0.0,
             1.0e9, 0, 0, "Pa/(kg/s)^2",
             "exhaust back-pressure p_ex = p_a + k_ex mdot^2 (+0.23 bar at 106 g/s, ours)"),
    ENG_REAL(stoich_afr, "stoich_afr", 1.0, 1.0, 30.0, 0, 0, "-",
             "stoichiometric air/fuel mass ratio L_th (gasoline)"),
    ENG_REAL(lambda_ref, "lambda_ref", 1.0, 0.5, 1.5, 0, 0, "-",
             "air/fuel equivalence ratio the injection control aims at"),
    ENG_REAL(fuel_lhv_J_kg, "fuel_lhv_MJ_kg", 1.0e6, 10.0, 150.0, 0, 0, "MJ/kg",
             "lower heating value H_u of the fuel (gasoline, SAE 900616)"),
    ENG_REAL(fuel_density_kg_L, "fuel_density_kg_L", 1.0, 0.3, 1.2, 0, 0, "kg/L",
             "fuel density, converts fuel mass to litres (gasoline)"),
    ENG_REAL(efficiency_scale, "efficiency_scale", 1.0, 0.0, 2.0, 1, 0, "-",
             "factor k_eta on the indicated efficiency of SAE 900616 (1.04: modern 2 L, ours)"),
    ENG_REAL(lambda_efficiency_cap, "lambda_efficiency_cap", 1.0, 0.8, 2.0, 0, 0, "-",
             "eta_lambda is held at its value here for leaner mixtures; partial burning starts"),
    ENG_REAL(lambda_misfire, "lambda_misfire", 1.0, 1.0, 3.0, 0, 0, "-",
             "lean misfire limit: the burning share of the fuel falls to 0 here from the cap"),
    ENG_REAL(fmep_f0_bar, "fmep_f0_bar", 1.0, 0.0, 5.0, 0, 0, "bar",
             "friction mean effective pressure FMEP = f0 + f1 n + f2 n^2, constant (ours)"),
    ENG_REAL(fmep_f1_bar, "fmep_f1_bar_per_krpm", 1.0, -1.0, 2.0, 0, 0, "bar/krpm",
             "FMEP linear speed term, n in krpm (table 3.3, ours)"),
    ENG_REAL(fmep_f2_bar, "fmep_f2_bar_per_krpm2", 1.0, -0.5, 0.5, 0, 0, "bar/krpm^2",
             "FMEP quadratic speed term, n in krpm (table 3.3, ours)"),
    ENG_REAL(film_tau_scale, "film_tau_scale", 1.0, 0.0, 10.0, 1, 0, "-",
             "factor on the fuel film time constant of SAE 900616 (about 0.3 for modern PFI)"),
    ENG_REAL(film_fraction_max, "film_fraction_max", 1.0, 0.0, 1.0, 0, 1, "-",
             "upper clamp of the film fraction regression X of SAE 900616"),
    ENG_REAL(film_tau_min_s, "film_tau_min_s", 1.0, 0.0, 10.0, 1, 0, "s",
             "lower clamp of the film time constant regression of SAE 900616"),
    ENG_REAL(film_tau_max_s, "film_tau_max_s", 1.0, 0.0, 10.0, 1, 0, "s",
             "upper clamp of the film time constant regression of SAE 900616"),
    ENG_REAL(crank_inertia_kg_m2, "crank_inertia_kg_m2", 1.0, 0.0, 10.0, 1, 0, "kg m^2",
             "crank, flywheel and flexplate inertia without the converter pump (model.md 3)"),
    ENG_REAL(idle_speed_rad_s, "idle_speed_rpm", ATD_RPM, 0.0, 5000.0, 1, 0, "rpm",
             "idle speed target of the idle-speed controller (model.md 3)"),
    ENG_REAL(isc_kp_per_rad_s, "isc_kp_per_rpm", 1.0 / ATD_RPM, 0.0, 1.0, 0, 0, "1/rpm",
             "idle-speed PI proportional gain, valve per rpm of error (model.md 3)"),
    ENG_REAL(isc_ki_per_rad, "isc_ki_per_rpm_s", 1.0 / ATD_RPM, 0.0, 1.0, 0, 0, "1/(rpm s)",
             "idle-speed PI integral gain, valve per rpm second of error (model.md 3)"),
    ENG_REAL(isc_antiwindup_time_s, "isc_antiwindup_time_s", 1.0, 0.0, 100.0, 1, 0, "s",
             "back-calculation anti-windup time constant T_aw of the idle PI (model.md 3)"),
    ENG_REAL(dashpot_valve, "dashpot_valve", 1.0, 0.0, 1.0, 0, 0, "-",
             "idle valve position held during the fuel cut (dash-pot, ours)"),
    ENG_REAL(closed_throttle_deg, "closed_throttle_deg", 1.0, 0.0, 90.0, 1, 1, "deg",
             "the throttle counts as closed below this plate angle (model.md 3)"),
    ENG_REAL(closed_throttle_hysteresis_deg, "closed_throttle_hysteresis_deg", 1.0, 0.0, 90.0, 0,
             1, "deg",
             "an open throttle counts as closed again only below closed_throttle_deg minus this "
             "(ours; model-engine.md, ECU logic)"),
    ENG_REAL(fuel_cut_on_rad_s, "fuel_cut_on_rpm", ATD_RPM, 0.0, 20000.0, 1, 0, "rpm",
             "fuel cut starts above this speed with the throttle closed (rusefi dfco.cpp)"),
    ENG_REAL(fuel_cut_off_rad_s, "fuel_cut_off_rpm", ATD_RPM, 0.0, 20000.0, 1, 0, "rpm",
             "fuel resumes below this speed (rusefi dfco.cpp hysteresis, model.md 3)"),
    ENG_REAL(rev_limit_rad_s, "rev_limit_rpm", ATD_RPM, 0.0, 20000.0, 1, 0, "rpm",
             "rev limiter: the fuel is cut above this speed, whatever the throttle (ours)"),
    ENG_REAL(rev_resume_rad_s, "rev_resume_rpm", ATD_RPM, 0.0, 20000.0, 1, 0, "rpm",
             "rev limiter: the fuel flows again below this speed (hysteresis band, ours)"),
    ENG_REAL(min_speed_rad_s, "min_speed_rad_s", 1.0, 0.0, 100.0, 1, 0, "rad/s",
             "numerical guard: divisions by crank speed use at least this speed"),
    ENG_REAL(accessory_torque_Nm, "accessory_torque_Nm", 1.0, 0.0, 200.0, 0, 0, "N m",
             "constant torque of the mechanically driven accessories on the crank (power "
             "steering pump, A/C compressor, water pump; 0: the paper's engine; "
             "model-engine.md, accessory load)"),
    ENG_REAL(accessory_electrical_power_W, "accessory_electrical_power_W", 1.0, 0.0, 20000.0,
             0, 0, "W",
             "electrical output of the alternator to the vehicle's consumers (0: the paper's "
             "engine; model-engine.md, accessory load)"),
    ENG_REAL(alternator_efficiency, "alternator_efficiency", 1.0, 0.0, 1.0, 1, 0, "-",
             "alternator efficiency, electrical output over mechanical input (model-engine.md, "
             "accessory load)"),
};
static const atd_param_table engine_table = {"engine", engine_entries,
                                             sizeof engine_entries / sizeof engine_entries[0]};

const atd_param_table *atd_engine_param_table(void)
{
    return &engine_table;
}
