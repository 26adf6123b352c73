/* Mean-value spark-ignition engine with its ECU (docs/model.md section 3,
 * docs/model-engine.md; derivations in docs/model-engine.md sections 2-4).
 *
 * Model: Hendricks & Sorenson, "Mean Value Modelling of Spark Ignition Engines", SAE 900616
 * (1990), with the throttle constants of Hendricks et al., SAE 960037 (1996); volumetric and
 * pumping terms in the form of MVEMLib (Eriksson/Oeberg, Linkoeping); deceleration fuel cut-off
 * with rpm hysteresis as in rusefi dfco.cpp. The 2.0 L numbers are ours (docs/model-engine.md).
 * Units: SI throughout; Hendricks' regressions take n in krpm and p in bar, converted here.
 *
 * States x: p_m, m_ff, mdot_lag, u_i, m_fuel. Inputs: throttle angle alpha [deg], crank speed w.
 *
 * Throttle and idle bypass (Hendricks):
 *   p_r      = p_m / p_a
 *   beta1    = 1 - a1 cos(alpha) + a2 cos^2(alpha)
 *   beta2    = 1 for p_r < p_c;  sqrt(p_r^p1 - p_r^p2) / p_n for p_c <= p_r <= p_l;
 *              beta2(p_l) (1 - p_r)/(1 - p_l) for p_l < p_r < 1;  0 for p_r >= 1
 *   m_at1    = C_d (pi D_th^2 / 4) Psi_max / sqrt(R),  Psi_max = sqrt(k) (2/(k+1))^((k+1)/(2(k-1)))
 *   mdot_at  = (m_at1 p_a / sqrt(T_a) beta1 + mdot_leak) beta2
 *   mdot_isc = u mdot_isc_max beta2
 * Isothermal manifold:
 *   dp_m/dt  = R T_m / V_m (mdot_at + mdot_isc - mdot_ap)
 * Speed-density port flow (n in krpm):
 *   mdot_ideal = (e0 + e1 n + e2 n^2) p_m V_d w / (4 pi R T_m)
 *   p_ex       = p_a + k_ex mdot_ideal^2
 *   eta_v      = max(0, (e0 + e1 n + e2 n^2) (r_c - (p_ex/p_m)^(1/k_r)) / (r_c - 1))
 *   mdot_ap    = eta_v p_m V_d w / (4 pi R T_m)
 * Wall wetting (p in bar, n in krpm; clamped to the fitted range):
 *   X        = clamp(-0.277 p - 0.055 n + 0.68, 0, X_max)
 *   tau_f    = s_f clamp(1.35 (-0.672 n + 1.68)(p - 0.825)^2 + (-0.06 n + 0.15) + 0.56, tmin, tmax)
 *   mdot_fi  = max(0, (mdot_ap / (lambda_ref L_th) - m_ff / tau_f) / (1 - X))   (0 in fuel cut)
 *   dm_ff/dt = X mdot_fi - m_ff / tau_f
 *   mdot_f   = (1 - X) mdot_fi + m_ff / tau_f
 * Injection-to-torque delay as a first-order lag (model.md section 3):
 *   tau_d    = (2 pi / w)(1 + 1/n_cyl)             (= (60/n_rpm)(1 + 1/n_cyl))
 *   dmdot_lag/dt = (mdot_f - mdot_lag) / tau_d
 * Torque:
 *   lambda   = mdot_ap / (L_th mdot_lag)
 *   eta_i    = k_eta eta_n(n) eta_p(p_m) eta_lambda(min(lambda, lambda_cap))    (eta_th = 1, MBT)
 *   eta_n    = 0.558 (1 - 0.392 n^-0.36),  eta_p = 0.9301 + 0.2154 p - 0.1657 p^2,
 *   eta_lambda = -1.299 + 3.599 lambda - 1.332 lambda^2
 *   T_i      = H_u eta_i mdot_b / w             (0 in the misfire mode, lambda > lambda_misfire)
 *   mdot_b   = mdot_lag phi(lambda): the fuel that burns. phi = 1 up to lambda_cap, falls
 *              linearly to 0 at lambda_misfire (partial burning and misfire, Heywood,
 *              Internal Combustion Engine Fundamentals, 1988, section 9.4):
 *              mdot_b = min(mdot_lag, (lambda_misfire mdot_lag - mdot_ap/L_th)
 *                                     / (lambda_misfire - lambda_cap))
 *              so that the torque is continuous at the misfire limit
 *   T_loss   = (FMEP(n) + p_ex - p_m) V_d / (4 pi),   FMEP = f0 + f1 n + f2 n^2 [bar]
 *   T_e      = T_i - T_loss
 * ECU: idle-speed PI with back-calculation anti-windup (e = w_idle - w):
 *   u_unsat  = u_i + k_p e,  u = clamp(u_unsat, 0, 1),  du_i/dt = k_i e + (u - u_unsat)/T_aw
 *   throttle open: u = clamp(u_i), du_i/dt = 0;  fuel cut: u_i := u_dashpot at its start, held.
 *   fuel cut on when the throttle is closed and w >= w_cut_on; off when w <= w_cut_off or the
 *   throttle opens.
 *   rev limiter: fuel cut when w >= w_rev_limit, whatever the throttle; fuel again when
 *   w <= w_rev_resume (a hysteresis band as in production ECUs).
 *   dm_fuel/dt = mdot_fi
 */
#include <float.h>
#include <math.h>
#include <stddef.h>

#include "atdrive/driveline_components.h"
#include "atdrive/engine.h"
#include "atdrive/status.h"
#include "core/params_internal.h"

/* Hendricks' regressions take speed in krpm and pressure in bar. */
#define KRPM (1000.0 * ATD_RPM)

/* max and min of two numbers. The right-hand side calls them about a dozen times; the
 * library's fmax and fmin are calls (they must treat NaN specially), these compile to one
 * instruction. They differ from fmax and fmin only for NaN, which here can only come from a
 * non-finite solver trial state; it then reaches the derivatives either way, and the solvers
 * reject a non-finite derivative. */
static inline double max2(double a, double b)
{
    return a > b ? a : b;
}

static inline double min2(double a, double b)
{
    return a < b ? a : b;
}

/* An SI value in the unit of its file key, for messages. */
static double file_value(const atd_param_desc *d, double si)
{
    return si / d->scale;
}

static int order_error(atd_ctx *ctx, const char *low_key, double low_si, const char *high_key,
                       double high_si, const char *why)
{
    const atd_param_desc *lo = atd_param_find(atd_engine_param_table(), low_key);
    const atd_param_desc *hi = atd_param_find(atd_engine_param_table(), high_key);
    return atd_ctx_error(ctx, ATD_ERR_RANGE,
                         "engine.%s = %.9g %s must be below engine.%s = %.9g %s: %s", low_key,
                         file_value(lo, low_si), lo->unit, high_key, file_value(hi, high_si),
                         hi->unit, why);
}

/* beta1(alpha) = 1 - a1 c + a2 c^2 with c = cos(alpha); over 0..90 deg c runs over [0, 1]. */
static double beta1_of_cos(const atd_engine_params *p, double c)
{
    return 1.0 - p->beta1_a1 * c + p->beta1_a2 * c * c;
}

static int check_cross(atd_ctx *ctx, const atd_engine_params *p)
{
    if (!(p->closed_throttle_hysteresis_deg < p->closed_throttle_deg)) {
        return atd_ctx_error(ctx, ATD_ERR_RANGE,
                             "engine.closed_throttle_hysteresis_deg = %g: not below "
                             "engine.closed_throttle_deg = %g; allowed [0, closed_throttle_deg) "
                             "deg (the throttle must close above 0 deg)",
                             p->closed_throttle_hysteresis_deg, p->closed_throttle_deg);
    }
    if (!(p->fuel_cut_off_rad_s < p->fuel_cut_on_rad_s)) {
        return order_error(ctx, "fuel_cut_off_rpm", p->fuel_cut_off_rad_s, "fuel_cut_on_rpm",
                           p->fuel_cut_on_rad_s, "the fuel cut needs a hysteresis band");
    }
    if (!(p->idle_speed_rad_s < p->fuel_cut_off_rad_s)) {
        return order_error(ctx, "idle_speed_rpm", p->idle_speed_rad_s, "fuel_cut_off_rpm",
                           p->fuel_cut_off_rad_s,
                           "fuel must resume before the engine falls to idle");
    }
    if (!(p->rev_resume_rad_s < p->rev_limit_rad_s)) {
        return order_error(ctx, "rev_resume_rpm", p->rev_resume_rad_s, "rev_limit_rpm",
                           p->rev_limit_rad_s, "the rev limiter needs a hysteresis band");
    }
    if (!(p->fuel_cut_on_rad_s < p->rev_resume_rad_s)) {
        return order_error(ctx, "fuel_cut_on_rpm", p->fuel_cut_on_rad_s, "rev_resume_rpm",
                           p->rev_resume_rad_s,
                           "the rev limiter acts above the speeds of the deceleration cut");
    }
    if (!(p->lambda_efficiency_cap < p->lambda_misfire)) {
        return order_error(ctx, "lambda_efficiency_cap", p->lambda_efficiency_cap,
                           "lambda_misfire", p->lambda_misfire,
                           "the efficiency is held only in the firing range");
    }
    if (!(p->lambda_ref < p->lambda_misfire)) {
        return order_error(ctx, "lambda_ref", p->lambda_ref, "lambda_misfire", p->lambda_misfire,
                           "the engine would never fire at its target mixture");
    }
    if (!(p->beta2_pc < p->beta2_pl)) {
        return order_error(ctx, "beta2_pc", p->beta2_pc, "beta2_pl", p->beta2_pl,
                           "the linear end of beta2 lies above the choked range");
    }
    if (!(p->beta2_p1 < p->beta2_p2)) {
        return order_error(ctx, "beta2_p1", p->beta2_p1, "beta2_p2", p->beta2_p2,
                           "otherwise p_r^p1 - p_r^p2 is negative below p_r = 1");
    }
    if (!(p->film_tau_min_s <= p->film_tau_max_s)) {
        return atd_ctx_error(ctx, ATD_ERR_RANGE,
                             "engine.film_tau_min_s = %.9g s must not exceed "
                             "engine.film_tau_max_s = %.9g s",
                             p->film_tau_min_s, p->film_tau_max_s);
    }
    /* beta1 is a quadratic in c = cos(alpha); its minimum over c in [0, 1] is at an end or at
     * the vertex. A negative value would make air flow out through a nearly closed plate. */
    double bmin = fmin(beta1_of_cos(p, 0.0), beta1_of_cos(p, 1.0));
    if (p->beta1_a2 > 0.0) {
        double c_vertex = p->beta1_a1 / (2.0 * p->beta1_a2);
        if (c_vertex > 0.0 && c_vertex < 1.0) {
            bmin = fmin(bmin, beta1_of_cos(p, c_vertex));
        }
    }
    if (bmin < 0.0) {
        return atd_ctx_error(ctx, ATD_ERR_RANGE,
                             "engine.beta1_a1 = %.9g and engine.beta1_a2 = %.9g make "
                             "beta1 = 1 - a1 cos + a2 cos^2 negative (%.6g) between 0 and 90 deg",
                             p->beta1_a1, p->beta1_a2, bmin);
    }
    return ATD_OK;
}

/* Hendricks' root law for the flow through a restriction, p_c <= p_r < 1. Both powers from
 * one logarithm: two exponentials cost less than two general powers, and this runs in every
 * right-hand side. */
static double beta2_root(const atd_engine_params *p, double p_r)
{
    double l = log(p_r);
    return sqrt(exp(p->beta2_p1 * l) - exp(p->beta2_p2 * l)) / p->beta2_pn;
}


int atd_engine_init(atd_ctx *ctx, atd_engine *eng, const atd_engine_params *p)
{
    if (eng == NULL || p == NULL) {
        return atd_ctx_error(ctx, ATD_ERR_INVALID, "atd_engine_init: NULL argument");
    }
    int rc = atd_params_check(ctx, atd_engine_param_table(), p);
    if (rc != ATD_OK) {
        return rc;
    }
    rc = check_cross(ctx, p);
    if (rc != ATD_OK) {
        return rc;
    }
    eng->p = *p;
    double k = p->heat_capacity_ratio;
    double psi_max = sqrt(k) * pow(2.0 / (k + 1.0), (k + 1.0) / (2.0 * (k - 1.0)));
    double area = 0.25 * ATD_PI * p->throttle_diameter_m * p->throttle_diameter_m;
    eng->m_at1 = p->throttle_discharge_coeff * area * psi_max / sqrt(p->gas_constant_J_kgK);
    eng->open_flow_kg_s = eng->m_at1 * p->ambient_pressure_Pa / sqrt(p->ambient_temperature_K);
    eng->beta2_slope = p->beta2_pl < 1.0 ? beta2_root(p, p->beta2_pl) / (1.0 - p->beta2_pl) : 0.0;
    eng->map = NULL;
    return ATD_OK;
}

int atd_engine_init_map(atd_ctx *ctx, atd_engine *eng, const atd_engine_params *p,
                        const atd_engine_map *map)
{
    int rc = atd_engine_init(ctx, eng, p);
    if (rc == ATD_OK && map != NULL && map->model != ATD_ENGINE_MEAN_VALUE) {
        rc = atd_engine_map_validate(ctx, map);
        eng->map = rc == ATD_OK ? map : NULL;
    }
    return rc;
}

/* ---- Air path ------------------------------------------------------------------------- */

static double beta1(const atd_engine_params *p, double alpha_deg)
{
    return beta1_of_cos(p, cos(alpha_deg * ATD_DEG));
}

/* Flow through a restriction with downstream/upstream pressure ratio p_r. The root law's slope
 * grows without bound as p_r -> 1 (the flow goes as the root of the pressure drop), and with it
 * the manifold's rate at a wide-open throttle: from p_l on, beta2 is the straight line to 0 at
 * p_r = 1 (docs/model-engine.md, "Throttle near p_r = 1"). At and above p_r = 1 the flow would
 * reverse, which a naturally aspirated manifold never needs: it is 0 there. */
static double beta2(const atd_engine *eng, double p_r)
{
    const atd_engine_params *p = &eng->p;
    if (p_r < p->beta2_pc) {
        return 1.0;
    }
    if (p_r >= 1.0) {
        return 0.0;
    }
    if (p_r > p->beta2_pl) {
        return eng->beta2_slope * (1.0 - p_r);
    }
    return beta2_root(p, p_r);
}

static double throttle_flow(const atd_engine *eng, double alpha_deg, double b2)
{
    const atd_engine_params *p = &eng->p;
    return (eng->open_flow_kg_s * beta1(p, alpha_deg) + p->leak_flow_kg_s) * b2;
}

typedef struct port_flow {
    double mdot_kg_s; /* air into the cylinders */
    double eta_v;     /* volumetric efficiency */
    double p_ex_Pa;   /* exhaust pressure */
} port_flow;

/* A stopped or reversing crank pumps no air, so the speed enters as max(w, 0). */
static port_flow port_air(const atd_engine_params *p, double w, double p_m)
{
    port_flow f;
    double n = w * (1.0 / KRPM);
    double eta_speed = p->vol_eff_e0 + (p->vol_eff_e1 + p->vol_eff_e2 * n) * n;
    double swept = p->displacement_m3 * max2(w, 0.0) * (1.0 / (4.0 * ATD_PI));
    double rho_m = p_m / (p->gas_constant_J_kgK * p->manifold_temperature_K);
    double ideal = eta_speed * rho_m * swept;
    f.p_ex_Pa = p->ambient_pressure_Pa + p->exhaust_backpressure_coeff * ideal * ideal;
    if (p_m <= 0.0) {
        f.eta_v = 0.0;
    } else {
        /* (p_ex/p_m)^(1/k_r) as exp(log(.)/k_r): the same to a few units of round-off,
         * cheaper than pow. */
        double residual = (p->compression_ratio -
                           exp(log(f.p_ex_Pa / p_m) / p->residual_exponent)) /
                          (p->compression_ratio - 1.0);
        /* Below about 0.05 bar the residual gas would fill the whole cylinder: no fresh air. */
        f.eta_v = max2(0.0, eta_speed * residual);
    }
    f.mdot_kg_s = f.eta_v * rho_m * swept;
    return f;
}

/* ---- Fuel path ------------------------------------------------------------------------ */

typedef struct film_coeffs {
    double fraction; /* X */
    double tau_s;    /* tau_f */
} film_coeffs;

/* Hendricks' regressions (p in bar, n in krpm), clamped because tau_f turns negative at high
 * speed and low pressure, outside the range they were fitted on. */
static film_coeffs film(const atd_engine_params *p, double w, double p_m)
{
    film_coeffs c;
    double n = w * (1.0 / KRPM);
    double pb = p_m * (1.0 / ATD_BAR);
    c.fraction = min2(max2(-0.277 * pb - 0.055 * n + 0.68, 0.0), p->film_fraction_max);
    double dp = pb - 0.825;
    double tau = 1.35 * (-0.672 * n + 1.68) * dp * dp + (-0.06 * n + 0.15) + 0.56;
    c.tau_s = p->film_tau_scale * min2(max2(tau, p->film_tau_min_s), p->film_tau_max_s);
    return c;
}

/* One crank revolution plus one firing interval (Hendricks' induction-to-power delay). */
static double torque_delay(const atd_engine_params *p, double w)
{
    return 2.0 * ATD_PI / max2(w, p->min_speed_rad_s) * (1.0 + 1.0 / (double)p->cylinders);
}

/* Injector command: the film-compensating inverse of the wall-wetting model, so that the
 * cylinders get mdot_ap/(lambda_ref L_th) with exact film knowledge (evaporation = the film's
 * m_ff/tau_f); an injector cannot suck fuel back, hence the clip at 0. */
static double injection(const atd_engine_params *p, int fuel_cut, double mdot_ap,
                        double evaporation, film_coeffs fc)
{
    if (fuel_cut) { /* deceleration cut-off or rev limiter */
        return 0.0;
    }
    double demand = mdot_ap / (p->lambda_ref * p->stoich_afr) - evaporation;
    return max2(0.0, demand / (1.0 - fc.fraction));
}

/* ---- Torque --------------------------------------------------------------------------- */

/* Hendricks' efficiency factors (n in krpm, p in bar). eta_n turns negative below about
 * 75 rpm and eta_lambda below lambda 0.43, far outside their fits: efficiency is kept >= 0. */
static double indicated_efficiency(const atd_engine_params *p, double w, double p_m,
                                   double lambda)
{
    double n = max2(w, p->min_speed_rad_s) * (1.0 / KRPM);
    double pb = p_m * (1.0 / ATD_BAR);
    double lam = min2(lambda, p->lambda_efficiency_cap);
    double eta_n = 0.558 * (1.0 - 0.392 * exp(-0.36 * log(n))); /* n^-0.36, cheaper than pow */
    double eta_p = 0.9301 + 0.2154 * pb - 0.1657 * pb * pb;
    double eta_l = -1.299 + 3.599 * lam - 1.332 * lam * lam;
    return max2(0.0, p->efficiency_scale * eta_n * eta_p * eta_l);
}

static double fmep_Pa(const atd_engine_params *p, double w)
{
    double n = w * (1.0 / KRPM);
    return (p->fmep_f0_bar + (p->fmep_f1_bar + p->fmep_f2_bar * n) * n) * ATD_BAR;
}

/* The part of the lagged fuel flow that burns [kg/s]: all of it up to lambda_cap, then a
 * share falling linearly with lambda to none at lambda_misfire. Written without lambda, it is
 * smooth in both flows (mdot_lag lambda = mdot_ap/L_th) and finite at mdot_lag = 0. Past the
 * misfire limit the expression turns negative; the misfire mode (T_i = 0) applies there.
 *
 * The torque is therefore continuous where the misfire mode switches. With an abrupt cut to
 * zero at lambda_misfire, the engine speed, and with it the air flow and lambda, change
 * direction across the limit when lambda turns round near it (a tip-in from idle to about
 * 20 deg): firing drives lambda up into the misfire mode, misfiring drives it back down, and
 * the mode logic has no consistent state at the limit. With a continuous torque both modes
 * give the same vector field at the limit, and the trajectory crosses it or touches it. */
static double burned_fuel(const atd_engine_params *p, double mdot_ap, double mdot_lag)
{
    double fade = (p->lambda_misfire * mdot_lag - mdot_ap / p->stoich_afr) /
                  (p->lambda_misfire - p->lambda_efficiency_cap);
    return min2(mdot_lag, fade);
}

/* lambda_misfire - lambda multiplied by L_th mdot_lag / flow scale: the same sign, but smooth
 * and finite when the lagged fuel flow is zero (fuel cut). The idle valve capacity scales it
 * to order one near idle. */
static double misfire_indicator(const atd_engine_params *p, double mdot_ap, double mdot_lag)
{
    return (p->lambda_misfire * p->stoich_afr * mdot_lag - mdot_ap) / p->isc_max_flow_kg_s;
}

/* ---- Idle-speed control --------------------------------------------------------------- */

static double isc_unsat(const atd_engine_params *p, double w, double u_i)
{
    return u_i + p->isc_kp_per_rad_s * (p->idle_speed_rad_s - w);
}

/* Valve position in each mode. In LINEAR the unclamped law is used, so that the right-hand
 * side stays smooth up to the located saturation events. */
static double isc_valve(const atd_engine_params *p, atd_isc_mode mode, double w, double u_i)
{
    switch (mode) {
    case ATD_ISC_LINEAR:
        return isc_unsat(p, w, u_i);
    case ATD_ISC_SAT_LOW:
        return 0.0;
    case ATD_ISC_SAT_HIGH:
        return 1.0;
    case ATD_ISC_DASHPOT:
        return p->dashpot_valve;
    case ATD_ISC_FROZEN:
    default:
        return min2(max2(u_i, 0.0), 1.0);
    }
}

static double isc_integrator_rate(const atd_engine_params *p, atd_isc_mode mode, double w,
                                  double u_i, double valve)
{
    if (mode == ATD_ISC_FROZEN || mode == ATD_ISC_DASHPOT) {
        return 0.0;
    }
    double e = p->idle_speed_rad_s - w;
    return p->isc_ki_per_rad * e + (valve - isc_unsat(p, w, u_i)) / p->isc_antiwindup_time_s;
}

static int isc_pi_active(atd_isc_mode mode)
{
    return mode == ATD_ISC_LINEAR || mode == ATD_ISC_SAT_LOW || mode == ATD_ISC_SAT_HIGH;
}

/* ---- Accessory load ------------------------------------------------------------------- */

/* The electrical power's torque P/w, made continuous through w = 0 as P w/(w^2 + w_min^2):
 * within 1e-4 of P/w above 100 w_min, no mode switch. */
double atd_engine_accessory_torque(const atd_engine_params *p, double w_rad_s)
{
    double t = p->accessory_torque_Nm;
    if (p->accessory_electrical_power_W != 0.0) {
        double w_min = p->min_speed_rad_s;
        t += p->accessory_electrical_power_W / p->alternator_efficiency * w_rad_s /
             (w_rad_s * w_rad_s + w_min * w_min);
    }
    return t;
}

/* ---- Right-hand side ------------------------------------------------------------------ */

/* ---- The engine from maps ------------------------------------------------------------ *
 * States: the lagged brake torque T (in the slot of the fuel lag), the idle integrator and
 * the fuel used; the manifold and film slots are held at 0. The demand is the throttle map's
 * torque plus what the idle valve adds, within motoring and full load; in a fuel cut (or the
 * rev limiter's) the motoring torque:
 *   T_dem = clamp(T_thr(alpha, w) + u T_isc, T_mot(w), T_fl(w)),  T_dem = T_mot(w) in a cut
 *   dT/dt = (T_dem - T) / tau
 * The injector follows the demand at once (as the mean-value engine's injection follows the
 * air), the torque lags behind it: fuel = FC(w, T_dem), 0 in a cut. */
static double map_demand(const atd_engine *eng, const atd_engine_modes *m, double alpha_deg,
                         double w_rad_s, double valve)
{
    const atd_engine_map *mp = eng->map;
    double mot = atd_engine_map_motoring(mp, w_rad_s);
    if (m->fuel_cut || m->rev_cut) {
        return mot;
    }
    double t = atd_engine_table_eval(&mp->throttle, w_rad_s, alpha_deg) +
               valve * mp->idle_torque_range_Nm;
    return max2(mot, min2(t, atd_engine_map_full_load(mp, w_rad_s)));
}

static void map_derivatives(const atd_engine *eng, const atd_engine_modes *m, double alpha_deg,
                            double w_rad_s, const double *x, double *dxdt, atd_engine_out *out)
{
    const atd_engine_params *p = &eng->p;
    double u_i = x[ATD_ENG_X_ISC_INTEGRATOR];
    double valve = isc_valve(p, m->isc, w_rad_s, u_i);
    double demand = map_demand(eng, m, alpha_deg, w_rad_s, valve);
    int cut = m->fuel_cut || m->rev_cut;
    double fuel = cut ? 0.0 : max2(0.0, atd_engine_table_eval(&eng->map->fuel, w_rad_s, demand));
    double torque = x[ATD_ENG_X_FUEL_LAG];
    if (dxdt != NULL) {
        dxdt[ATD_ENG_X_MANIFOLD_PRESSURE] = 0.0;
        dxdt[ATD_ENG_X_FILM_MASS] = 0.0;
        dxdt[ATD_ENG_X_FUEL_LAG] = (demand - torque) / eng->map->torque_lag_s;
        dxdt[ATD_ENG_X_ISC_INTEGRATOR] = isc_integrator_rate(p, m->isc, w_rad_s, u_i, valve);
        dxdt[ATD_ENG_X_FUEL_USED] = fuel;
    }
    if (out != NULL) {
        double mot = atd_engine_map_motoring(eng->map, w_rad_s);
        out->torque_Nm = torque;
        out->indicated_torque_Nm = torque - mot;
        out->loss_torque_Nm = -mot;
        out->throttle_flow_kg_s = 0.0;
        out->isc_flow_kg_s = 0.0;
        out->port_flow_kg_s = 0.0;
        out->injected_fuel_kg_s = fuel;
        out->cylinder_fuel_kg_s = fuel;
        out->lambda = cut ? (double)INFINITY : p->lambda_ref;
        out->isc_valve = valve;
        out->vol_efficiency = 0.0;
        out->exhaust_pressure_Pa = p->ambient_pressure_Pa;
    }
}

void atd_engine_derivatives(const atd_engine *eng, const atd_engine_modes *m, double alpha_deg,
                            double w_rad_s, const double *x, double *dxdt, atd_engine_out *out)
{
    if (eng->map != NULL) {
        map_derivatives(eng, m, alpha_deg, w_rad_s, x, dxdt, out);
        return;
    }
    const atd_engine_params *p = &eng->p;
    double p_m = x[ATD_ENG_X_MANIFOLD_PRESSURE];
    double m_ff = x[ATD_ENG_X_FILM_MASS];
    double lag = x[ATD_ENG_X_FUEL_LAG];
    double u_i = x[ATD_ENG_X_ISC_INTEGRATOR];

    double b2 = beta2(eng, p_m / p->ambient_pressure_Pa);
    double valve = isc_valve(p, m->isc, w_rad_s, u_i);
    double mdot_at = throttle_flow(eng, alpha_deg, b2);
    double mdot_isc = valve * p->isc_max_flow_kg_s * b2;
    port_flow pf = port_air(p, w_rad_s, p_m);

    film_coeffs fc = film(p, w_rad_s, p_m);
    double evaporation = m_ff / fc.tau_s;
    double mdot_fi = injection(p, m->fuel_cut || m->rev_cut, pf.mdot_kg_s, evaporation, fc);
    double mdot_f = (1.0 - fc.fraction) * mdot_fi + evaporation;

    double lambda = lag > 0.0 ? pf.mdot_kg_s / (p->stoich_afr * lag) : (double)INFINITY;
    double t_ind = 0.0;
    if (!m->misfire && lag > 0.0) {
        double eta_i = indicated_efficiency(p, w_rad_s, p_m, lambda);
        t_ind = p->fuel_lhv_J_kg * eta_i * burned_fuel(p, pf.mdot_kg_s, lag) /
                max2(w_rad_s, p->min_speed_rad_s);
    }
    double t_loss = (fmep_Pa(p, w_rad_s) + pf.p_ex_Pa - p_m) * p->displacement_m3 *
                    (1.0 / (4.0 * ATD_PI));

    if (dxdt != NULL) {
        dxdt[ATD_ENG_X_MANIFOLD_PRESSURE] = p->gas_constant_J_kgK * p->manifold_temperature_K /
                                            p->manifold_volume_m3 *
                                            (mdot_at + mdot_isc - pf.mdot_kg_s);
        dxdt[ATD_ENG_X_FILM_MASS] = fc.fraction * mdot_fi - evaporation;
        dxdt[ATD_ENG_X_FUEL_LAG] = (mdot_f - lag) / torque_delay(p, w_rad_s);
        dxdt[ATD_ENG_X_ISC_INTEGRATOR] = isc_integrator_rate(p, m->isc, w_rad_s, u_i, valve);
        dxdt[ATD_ENG_X_FUEL_USED] = mdot_fi;
    }
    if (out != NULL) {
        out->torque_Nm = t_ind - t_loss;
        out->indicated_torque_Nm = t_ind;
        out->loss_torque_Nm = t_loss;
        out->throttle_flow_kg_s = mdot_at;
        out->isc_flow_kg_s = mdot_isc;
        out->port_flow_kg_s = pf.mdot_kg_s;
        out->injected_fuel_kg_s = mdot_fi;
        out->cylinder_fuel_kg_s = mdot_f;
        out->lambda = lambda;
        out->isc_valve = valve;
        out->vol_efficiency = pf.eta_v;
        out->exhaust_pressure_Pa = pf.p_ex_Pa;
    }
}

/* ---- Events and modes ----------------------------------------------------------------- */

const char *atd_engine_describe_change(const atd_engine_modes *before,
                                       const atd_engine_modes *after)
{
    if (before->throttle_closed != after->throttle_closed) {
        return after->throttle_closed ? "the throttle closes" : "the throttle opens";
    }
    if (before->fuel_cut != after->fuel_cut) {
        return after->fuel_cut ? "the deceleration fuel cut-off starts"
                               : "the deceleration fuel cut-off ends";
    }
    if (before->rev_cut != after->rev_cut) {
        return after->rev_cut ? "the rev limiter cuts the fuel"
                              : "the rev limiter resumes the fuel";
    }
    if (before->misfire != after->misfire) {
        return after->misfire ? "the engine passes its lean-misfire limit"
                              : "the engine fires again (below the lean-misfire limit)";
    }
    if (before->isc != after->isc) {
        return "the idle-speed control changes mode";
    }
    return "the idle controller's integrator is preset (dash-pot)";
}

const char *atd_engine_indicator_name(size_t i)
{
    static const char *const names[ATD_ENG_NG] = {
        "throttle closes or opens (closed-throttle threshold)",
        "deceleration fuel cut-off starts", "deceleration fuel cut-off ends",
        "idle valve closes fully (lower limit of the idle controller)",
        "idle valve opens fully (upper limit of the idle controller)",
        "engine lean-misfire limit", "rev limiter cuts or resumes the fuel"};
    return i < ATD_ENG_NG ? names[i] : "unknown engine indicator";
}

/* Returned by indicators that do not apply in the current modes: fixed sign, never a root. */
#define INACTIVE_INDICATOR 1.0

void atd_engine_indicators(const atd_engine *eng, const atd_engine_modes *m, double alpha_deg,
                           double w_rad_s, const double *x, double *g)
{
    atd_engine_out out;
    out.port_flow_kg_s =
        eng->map != NULL ? 0.0
                         : port_air(&eng->p, w_rad_s, x[ATD_ENG_X_MANIFOLD_PRESSURE]).mdot_kg_s;
    atd_engine_indicators_from(eng, m, alpha_deg, w_rad_s, x, &out, g);
}

void atd_engine_indicators_from(const atd_engine *eng, const atd_engine_modes *m,
                                double alpha_deg, double w_rad_s, const double *x,
                                const atd_engine_out *out, double *g)
{
    const atd_engine_params *p = &eng->p;
    /* Closed, the throttle opens at closed_throttle_deg; open, it closes again below the
     * hysteresis band. */
    g[ATD_ENG_G_THROTTLE] = alpha_deg - (m->throttle_closed
                                             ? p->closed_throttle_deg
                                             : p->closed_throttle_deg -
                                                   p->closed_throttle_hysteresis_deg);
    g[ATD_ENG_G_CUT_ON] = (m->throttle_closed && !m->fuel_cut)
                              ? w_rad_s - p->fuel_cut_on_rad_s
                              : INACTIVE_INDICATOR;
    g[ATD_ENG_G_CUT_OFF] = m->fuel_cut ? w_rad_s - p->fuel_cut_off_rad_s : INACTIVE_INDICATOR;
    if (isc_pi_active(m->isc)) {
        double u = isc_unsat(p, w_rad_s, x[ATD_ENG_X_ISC_INTEGRATOR]);
        g[ATD_ENG_G_ISC_LOW] = u;
        g[ATD_ENG_G_ISC_HIGH] = u - 1.0;
    } else {
        g[ATD_ENG_G_ISC_LOW] = INACTIVE_INDICATOR;
        g[ATD_ENG_G_ISC_HIGH] = INACTIVE_INDICATOR;
    }
    /* The map engine has no mixture: it never misfires. */
    g[ATD_ENG_G_MISFIRE] = eng->map != NULL
                               ? INACTIVE_INDICATOR
                               : misfire_indicator(p, out->port_flow_kg_s, x[ATD_ENG_X_FUEL_LAG]);
    g[ATD_ENG_G_REV_LIMIT] = m->rev_cut ? w_rad_s - p->rev_resume_rad_s
                                        : p->rev_limit_rad_s - w_rad_s;
}

/* The comparisons include the boundary (>=, <=) on the side the mode moves to, so that a state
 * exactly on a switching surface, as a root finder returns it, takes the new mode. */
int atd_engine_update_modes(const atd_engine *eng, atd_engine_modes *m, double alpha_deg,
                            double w_rad_s, double *x)
{
    const atd_engine_params *p = &eng->p;
    atd_engine_modes old = *m;
    int changed = 0;

    /* The closed-throttle switch has a hysteresis band below closed_throttle_deg: a closed
     * throttle opens at closed_throttle_deg, an open one closes below closed_throttle_deg
     * minus the band. Without it a driver that holds the throttle at the threshold (the
     * driver model, a closed loop) makes the fuel cut switch back and forth there: the
     * injection, and so the torque's rate, jumps with the mode. */
    m->throttle_closed = old.throttle_closed
                             ? alpha_deg < p->closed_throttle_deg
                             : alpha_deg < p->closed_throttle_deg - p->closed_throttle_hysteresis_deg;

    if (!m->throttle_closed) {
        m->fuel_cut = 0;
    } else if (m->fuel_cut) {
        m->fuel_cut = !(w_rad_s <= p->fuel_cut_off_rad_s);
    } else if (w_rad_s >= p->fuel_cut_on_rad_s) {
        m->fuel_cut = 1;
        /* Pre-load the integrator with the dash-pot position: the idle controller then
         * resumes from an open valve and the speed does not undershoot when fuel returns. */
        x[ATD_ENG_X_ISC_INTEGRATOR] = p->dashpot_valve;
        changed = 1;
    }

    /* The rev limiter: on at the limit, off at the resume speed (>= and <= for the side the
     * mode moves to, like the other rules). */
    m->rev_cut = m->rev_cut ? !(w_rad_s <= p->rev_resume_rad_s) : w_rad_s >= p->rev_limit_rad_s;

    if (!m->throttle_closed) {
        m->isc = ATD_ISC_FROZEN;
    } else if (m->fuel_cut) {
        m->isc = ATD_ISC_DASHPOT;
    } else {
        double u = isc_unsat(p, w_rad_s, x[ATD_ENG_X_ISC_INTEGRATOR]);
        if (u < 0.0) {
            m->isc = ATD_ISC_SAT_LOW;
        } else if (u > 1.0) {
            m->isc = ATD_ISC_SAT_HIGH;
        } else {
            m->isc = ATD_ISC_LINEAR;
        }
    }

    if (eng->map != NULL) {
        m->misfire = 0;
    } else {
        port_flow pf = port_air(p, w_rad_s, x[ATD_ENG_X_MANIFOLD_PRESSURE]);
        m->misfire = misfire_indicator(p, pf.mdot_kg_s, x[ATD_ENG_X_FUEL_LAG]) < 0.0;
    }

    if (m->throttle_closed != old.throttle_closed || m->fuel_cut != old.fuel_cut ||
        m->isc != old.isc || m->misfire != old.misfire || m->rev_cut != old.rev_cut) {
        changed = 1;
    }
    return changed;
}

/* ---- Steady states -------------------------------------------------------------------- */

/* Bracketing to the last representable bracket: parameter free, and the steady states come
 * out exact to round-off, which the callers' zero-derivative checks rely on. Needs f(lo) and
 * f(hi) of opposite sign (or zero). While the bracket is wider than about a thousand units of
 * round-off the trial point is the regula falsi one (Illinois variant: the value at an end
 * kept twice in a row is halved, so that both ends move); the rest is bisection. For a
 * function that changes sign once the end is the same pair of neighbouring doubles as with
 * bisection alone, in about a third of the evaluations (the idle steady state nests two
 * such solves, about 2900 engine evaluations with bisection alone). */
typedef double (*scalar_fn)(const void *data, double v);

#define BRACKET_SECANT_ULPS 1024.0

static double bisect(scalar_fn f, const void *data, double lo, double hi, double f_lo)
{
    double f_hi = f(data, hi);
    int kept = 0; /* which end the last step kept: -1 lo, +1 hi, 0 none yet */
    for (;;) {
        double mid = 0.5 * (lo + hi);
        if (hi - lo > BRACKET_SECANT_ULPS * DBL_EPSILON * fmax(fabs(lo), fabs(hi)) &&
            f_hi != f_lo) {
            double m = lo - f_lo * (hi - lo) / (f_hi - f_lo);
            if (m > lo && m < hi) {
                mid = m;
            }
        }
        if (!(mid > lo && mid < hi)) {
            return 0.5 * (lo + hi);
        }
        double f_mid = f(data, mid);
        if (f_mid == 0.0) {
            return mid;
        }
        if ((f_mid > 0.0) == (f_lo > 0.0)) {
            lo = mid;
            f_lo = f_mid;
            if (kept == 1) {
                f_hi *= 0.5;
            }
            kept = 1;
        } else {
            hi = mid;
            f_hi = f_mid;
            if (kept == -1) {
                f_lo *= 0.5;
            }
            kept = -1;
        }
    }
}

typedef struct operating_point {
    const atd_engine *eng;
    double alpha_deg;
    double w_rad_s;
    double valve;
} operating_point;

/* Manifold mass balance: inflow through plate and bypass minus port flow. */
static double manifold_residual(const void *data, double p_m)
{
    const operating_point *op = data;
    const atd_engine_params *p = &op->eng->p;
    double b2 = beta2(op->eng, p_m / p->ambient_pressure_Pa);
    double inflow = throttle_flow(op->eng, op->alpha_deg, b2) +
                    op->valve * p->isc_max_flow_kg_s * b2;
    return inflow - port_air(p, op->w_rad_s, p_m).mdot_kg_s;
}

/* Inflow decreases and port flow increases with p_m; at p_m = 0 nothing leaves, at p_m = p_a
 * nothing enters, so [0, p_a] brackets the balance whenever the crank turns. */
static double manifold_pressure(const operating_point *op)
{
    double f0 = manifold_residual(op, 0.0);
    if (f0 <= 0.0) {
        return 0.0;
    }
    return bisect(manifold_residual, op, 0.0, op->eng->p.ambient_pressure_Pa, f0);
}

/* Film and lag at equilibrium: the injector then delivers mdot_ap/(lambda_ref L_th), a share X
 * of it keeps the film at X tau_f mdot_fi, and the lagged flow equals the cylinder flow. During
 * a fuel cut the film has evaporated and no fuel flows. */
static void steady_state(const operating_point *op, int fuel_cut, double *x,
                         atd_engine_modes *m)
{
    const atd_engine_params *p = &op->eng->p;
    double p_m = manifold_pressure(op);
    double mdot_fi = 0.0;
    film_coeffs fc = film(p, op->w_rad_s, p_m);
    if (!fuel_cut) {
        mdot_fi = port_air(p, op->w_rad_s, p_m).mdot_kg_s / (p->lambda_ref * p->stoich_afr);
    }
    x[ATD_ENG_X_MANIFOLD_PRESSURE] = p_m;
    x[ATD_ENG_X_FILM_MASS] = fc.fraction * fc.tau_s * mdot_fi;
    x[ATD_ENG_X_FUEL_LAG] = mdot_fi;
    x[ATD_ENG_X_ISC_INTEGRATOR] = op->valve;
    x[ATD_ENG_X_FUEL_USED] = 0.0;
    /* FROZEN holds the valve at clamp(u_i) = valve and the integrator still. */
    m->throttle_closed = op->alpha_deg < p->closed_throttle_deg;
    m->fuel_cut = fuel_cut;
    m->isc = ATD_ISC_FROZEN;
    m->misfire = misfire_indicator(p, port_air(p, op->w_rad_s, p_m).mdot_kg_s,
                                   x[ATD_ENG_X_FUEL_LAG]) < 0.0;
    m->rev_cut = 0;
}

/* The map engine's steady state: the torque at its demand, u_i = valve (FROZEN). */
static void map_steady_state(const operating_point *op, int fuel_cut, double *x,
                             atd_engine_modes *m)
{
    const atd_engine_params *p = &op->eng->p;
    m->throttle_closed = op->alpha_deg < p->closed_throttle_deg;
    m->fuel_cut = fuel_cut;
    m->isc = ATD_ISC_FROZEN;
    m->misfire = 0;
    m->rev_cut = 0;
    x[ATD_ENG_X_MANIFOLD_PRESSURE] = 0.0;
    x[ATD_ENG_X_FILM_MASS] = 0.0;
    x[ATD_ENG_X_FUEL_LAG] = map_demand(op->eng, m, op->alpha_deg, op->w_rad_s, op->valve);
    x[ATD_ENG_X_ISC_INTEGRATOR] = op->valve;
    x[ATD_ENG_X_FUEL_USED] = 0.0;
}

static int check_speed(atd_ctx *ctx, const atd_engine *eng, double w_rad_s, const char *fn)
{
    if (!isfinite(w_rad_s) || !(w_rad_s >= eng->p.min_speed_rad_s)) {
        return atd_ctx_error(ctx, ATD_ERR_INVALID,
                             "%s: crank speed %.6g rad/s must be finite and at least "
                             "engine.min_speed_rad_s = %.6g rad/s",
                             fn, w_rad_s, eng->p.min_speed_rad_s);
    }
    return ATD_OK;
}

int atd_engine_steady_at_speed(atd_ctx *ctx, const atd_engine *eng, double alpha_deg,
                               double w_rad_s, int fuel_cut, double valve, double *x,
                               atd_engine_out *out)
{
    int rc = check_speed(ctx, eng, w_rad_s, "atd_engine_steady_at_speed");
    if (rc != ATD_OK) {
        return rc;
    }
    if (!isfinite(alpha_deg) || !(valve >= 0.0 && valve <= 1.0)) {
        return atd_ctx_error(ctx, ATD_ERR_INVALID,
                             "atd_engine_steady_at_speed: throttle %.6g deg must be finite and "
                             "idle valve %.6g must lie in [0, 1]",
                             alpha_deg, valve);
    }
    operating_point op = {eng, alpha_deg, w_rad_s, valve};
    atd_engine_modes m;
    if (eng->map != NULL) {
        map_steady_state(&op, fuel_cut != 0, x, &m);
    } else {
        steady_state(&op, fuel_cut != 0, x, &m);
    }
    if (out != NULL) {
        atd_engine_derivatives(eng, &m, alpha_deg, w_rad_s, x, NULL, out);
    }
    return ATD_OK;
}

/* Brake torque at idle speed, closed throttle, fuelled steady state with the valve at u. */
static double idle_torque(const void *data, double u)
{
    const operating_point *base = data;
    operating_point op = *base;
    op.valve = u;
    double x[ATD_ENG_NX];
    atd_engine_modes m;
    atd_engine_out out;
    steady_state(&op, 0, x, &m);
    atd_engine_derivatives(op.eng, &m, op.alpha_deg, op.w_rad_s, x, NULL, &out);
    return out.torque_Nm;
}

typedef struct idle_target {
    operating_point op;
    double load_Nm;
} idle_target;

static double idle_residual(const void *data, double u)
{
    const idle_target *t = data;
    return idle_torque(&t->op, u) - t->load_Nm;
}

/* The map engine at idle: the demand is linear in the valve where it lies between motoring
 * and full load, so the valve that holds the load is found directly. */
static int map_idle_steady(atd_ctx *ctx, idle_target *t, double *x, atd_engine_modes *m)
{
    const atd_engine *eng = t->op.eng;
    const atd_engine_params *p = &eng->p;
    atd_engine_modes fired = {1, 0, ATD_ISC_FROZEN, 0, 0};
    double w = p->idle_speed_rad_s;
    double closed = map_demand(eng, &fired, 0.0, w, 0.0);
    double open = map_demand(eng, &fired, 0.0, w, 1.0);
    if (t->load_Nm < closed || t->load_Nm > open) {
        return atd_ctx_error(ctx, ATD_ERR_NO_STEADY_STATE,
                             "engine idle at %.6g rpm: a load of %.6g N m is outside what the "
                             "idle valve can hold (%.6g N m closed to %.6g N m fully open)",
                             w / ATD_RPM, t->load_Nm, closed, open);
    }
    double base = atd_engine_table_eval(&eng->map->throttle, w, 0.0);
    t->op.valve = min2(max2((t->load_Nm - base) / eng->map->idle_torque_range_Nm, 0.0), 1.0);
    map_steady_state(&t->op, 0, x, m);
    atd_engine_update_modes(eng, m, 0.0, w, x);
    return ATD_OK;
}

int atd_engine_idle_steady(atd_ctx *ctx, const atd_engine *eng, double load_Nm, double *x,
                           atd_engine_modes *m)
{
    const atd_engine_params *p = &eng->p;
    if (!isfinite(load_Nm)) {
        return atd_ctx_error(ctx, ATD_ERR_INVALID, "atd_engine_idle_steady: load %g N m is not "
                             "a finite number", load_Nm);
    }
    idle_target t = {{eng, 0.0, p->idle_speed_rad_s, 0.0}, load_Nm};
    if (eng->map != NULL) {
        return map_idle_steady(ctx, &t, x, m);
    }
    double r_closed = idle_residual(&t, 0.0);
    double r_open = idle_residual(&t, 1.0);
    if (r_closed > 0.0 || r_open < 0.0) {
        return atd_ctx_error(ctx, ATD_ERR_NO_STEADY_STATE,
                             "engine idle at %.6g rpm: a load of %.6g N m is outside what the "
                             "idle valve can hold (%.6g N m closed to %.6g N m fully open)",
                             p->idle_speed_rad_s / ATD_RPM, load_Nm, r_closed + load_Nm,
                             r_open + load_Nm);
    }
    double u = bisect(idle_residual, &t, 0.0, 1.0, r_closed);
    t.op.valve = u;
    steady_state(&t.op, 0, x, m);
    /* At e = 0 the PI law gives valve = u_i = u: the linear mode holds the same equilibrium. */
    atd_engine_update_modes(eng, m, 0.0, p->idle_speed_rad_s, x);
    return ATD_OK;
}
