/* Automatic driveline (paper Fig. 6): mean-value engine whose crank is the converter pump
 * shaft, the converter with its lock-up clutch, a stepped gearbox with final drive and shift
 * schedule, and the vehicle (model.md sections 2-4).
 *
 * Mechanical coordinates v = [w_e, w_t, w_s, Q, w_w] with the bordered formulation of mech.h:
 *   M = converter matrix + J_e on the pump shaft + (m r^2 + J_w) on the wheel coordinate
 *   F = [T_e - tau_p - T_c,  -tau_t + T_c,  -tau_s,  H - Delta p_L,
 *        -dir*(r m g C_rr + T_brake) - r F_aero]          (wheel row while moving)
 *   in gear: w_t = G w_w, G = GR_i * FD; the reaction T_gb (gearbox input torque) acts -T_gb
 *   on the turbine and G*eta*T_gb (driving, T_gb >= 0) or G*T_gb/eta (coasting) on the wheel.
 *   F_aero = 1/2 rho_air C_d A v|v|, v = r w_w. At standstill rolling resistance and brake
 *   hold the wheel (a constraint) while the holding torque fits r m g C_rr + T_brake.
 * Engine states follow engine.h; energy accumulators: engine work, fluid, slip, gearbox,
 * road (rolling + aerodynamic) and brake losses. Shifts reset the turbine speed to G_new w_w
 * (wheel and engine speeds continuous); the kinetic-energy jump is booked as shift energy.
 * Energy audit: E_engine = Delta KE + fluid + slip + gearbox + shift + road + brake + events.
 * This file: the inputs, the evaluation, derivatives, Jacobian and event indicators, the start;
 * the time events, the event update and its rules are in driveline_events.c, the audit and outputs in driveline_outputs.c, the
 * build in driveline_build.c, the memo in driveline_memo.c. */
#include <float.h>
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "atdrive/status.h"
#include "model/driveline_internal.h"
#include "model/rules.h"

/* The inputs at t: the host's, or the profiles'. */
static double throttle_input(const driveline *d, double t)
{
    return d->host.host_inputs ? d->host.u[DU_THROTTLE]
                               : atd_profile_eval(&d->s.driveline.throttle_deg, t);
}

static double brake_input(const driveline *d, double t)
{
    return d->host.host_inputs ? d->host.u[DU_BRAKE]
                               : atd_profile_eval(&d->s.driveline.brake_Nm, t);
}

static double overall_ratio(const driveline *d, int gear)
{
    return d->s.gearbox.ratio[gear - 1] * d->s.gearbox.final_drive_ratio;
}

static double gear_eff(const driveline *d)
{
    double eta = d->s.gearbox.efficiency[d->gear - 1];
    return d->power_dir >= 0 ? eta : 1.0 / eta;
}

/* The mechanics' ratio and efficiencies of the current gear and power direction; in reverse
 * the ratio is negative (the wheels turn backwards with the turbine forwards). */
void dl_set_gear_constants(driveline *d)
{
    const atd_gearbox_params *gb = &d->s.gearbox;
    if (d->reverse) {
        d->mech.gear_ratio = -gb->reverse_ratio * gb->final_drive_ratio;
        d->mech.gear_eff_drive = gb->reverse_efficiency;
        d->mech.gear_eff = d->power_dir >= 0 ? gb->reverse_efficiency
                                             : 1.0 / gb->reverse_efficiency;
        return;
    }
    d->mech.gear_ratio = overall_ratio(d, d->gear);
    d->mech.gear_eff = gear_eff(d);
    d->mech.gear_eff_drive = d->s.gearbox.efficiency[d->gear - 1];
}

/* Sets the mechanics' gear data from the discrete state and refactors. */
int dl_apply_gear(driveline *d)
{
    d->mech.active[ATD_CON_GEAR] = d->drive;
    dl_set_gear_constants(d);
    return atd_mech_factor(&d->mech);
}

/* The discrete state: the host state, em .. flags, the mechanics' modes (from an atd_mech:
 * its mass matrix is the object's own). */
#define DL_DISCRETE_AT offsetof(driveline, em)
#define DL_DISCRETE_LEN (offsetof(driveline, memo) - offsetof(driveline, em))
const size_t atd_driveline_state_size = sizeof(atd_host_state) + DL_DISCRETE_LEN +
                                        sizeof(atd_mech);

int atd_driveline_state_save(const void *impl, unsigned char *buf)
{
    const driveline *d = impl;
    memcpy(buf, &d->host, sizeof d->host);
    buf += sizeof d->host;
    memcpy(buf, (const unsigned char *)d + DL_DISCRETE_AT, DL_DISCRETE_LEN);
    buf += DL_DISCRETE_LEN;
    memcpy(buf, &d->mech, sizeof d->mech);
    return 0;
}

int atd_driveline_state_restore(void *impl, const unsigned char *buf)
{
    driveline *d = impl;
    atd_host_state host;
    atd_mech m;
    driveline *tmp = malloc(sizeof *tmp);
    if (tmp == NULL) {
        return atd_ctx_error(d->ctx, ATD_ERR_NOMEM, "out of memory");
    }
    memcpy(&host, buf, sizeof host);
    buf += sizeof host;
    memcpy((unsigned char *)tmp + DL_DISCRETE_AT, buf, DL_DISCRETE_LEN);
    buf += DL_DISCRETE_LEN;
    memcpy(&m, buf, sizeof m);
    int n_gears = d->s.gearbox.n_gears;
    int bad = atd_mech_modes_check(&m) != 0 || tmp->gear < 1 || tmp->gear > n_gears ||
              tmp->max_gear < 0 || tmp->max_gear > n_gears || (tmp->drive != 0 && tmp->drive != 1) ||
              (tmp->reverse != 0 && tmp->reverse != 1) ||
              tmp->power_dir < -1 || tmp->power_dir > 1 || tmp->wheel_dir < -1 ||
              tmp->wheel_dir > 1 || (int)tmp->em.isc < (int)ATD_ISC_FROZEN ||
              (int)tmp->em.isc > (int)ATD_ISC_DASHPOT;
    if (!bad) {
        d->host = host;
        memcpy((unsigned char *)d + DL_DISCRETE_AT, (const unsigned char *)tmp + DL_DISCRETE_AT,
               DL_DISCRETE_LEN);
    }
    free(tmp);
    if (bad) {
        return atd_ctx_error(d->ctx, ATD_ERR_INVALID, "driveline state: a mode out of its range");
    }
    d->flags.change = NULL; /* a pointer of the process that saved it */
    atd_mech_copy_modes(&d->mech, &m);
    dl_memo_clear(d);
    /* the gear's efficiencies from the values now set (a tunable parameter) */
    if (dl_apply_gear(d) != 0) {
        return atd_ctx_error(d->ctx, ATD_ERR_MODEL,
                             "driveline state: the mechanics of its modes are singular");
    }
    return 0;
}

/* Gravity along the road on the grade, m g sin(atan(grade)) = m g grade / sqrt(1 + grade^2)
 * [N] (positive uphill: it acts backwards), and the grade itself, at t or at the distance. */
static void gravity_at(const driveline *d, double t, dl_aux aux, dl_eval *e)
{
    const atd_vehicle_params *vp = &d->s.vehicle;
    const atd_driveline_def *dd = &d->s.driveline;
    double g = atd_profile_eval(&dd->grade, dd->grade_over_distance ? aux.distance_m : t);
    e->grade = g;
    e->gravity_N = vp->mass_kg * vp->gravity_m_s2 * g / sqrt(1.0 + g * g);
}

/* Throttle and brake at (t, v): the driver's with a speed trace (docs/model-driver.md), else
 * the host's or the profiles'; and the gravity on the grade. */
static void dl_evaluate_inputs(const driveline *d, double t, const double *v, dl_aux aux,
                               dl_eval *e)
{
    e->grade = e->gravity_N = 0.0;
    e->lag_Nm[0] = aux.lag_Nm[0];
    e->lag_Nm[1] = aux.lag_Nm[1];
    if (d->has_grade) {
        gravity_at(d, t, aux, e);
    }
    if (!d->has_driver) {
        e->throttle_deg = throttle_input(d, t);
        e->brake_cmd_Nm = brake_input(d, t);
        e->v_ref_m_s = e->demand_N = e->dintegral_N_s = 0.0;
        return;
    }
    const atd_vehicle_params *vp = &d->s.vehicle;
    const atd_profile *trace = &d->s.driveline.speed_trace_m_s;
    /* The trace's mean over a centred window: the same speed on a straight piece of the trace,
     * its kinks (a point every second) rounded off over the window, so that the demand has a
     * continuous rate and the solver need not resolve a corner every second. */
    double w = 0.5 * d->s.driver.smoothing_s;
    double tau = d->s.driver.preview_s;
    double v_ref = atd_profile_mean(trace, t - w, t + w);
    double v_ahead = atd_profile_mean(trace, t + tau - w, t + tau + w);
    double aero = 0.5 * vp->air_density_kg_m3 * vp->drag_coeff * vp->frontal_area_m2 * v_ref *
                  v_ref;
    /* The grade the trace meets: at the vehicle's place (or time), the force it needs. */
    double roll = vp->mass_kg * vp->gravity_m_s2 * vp->rolling_resistance_coeff;
    atd_driver_out o;
    atd_driver_eval(&d->s.driver, v_ref, v_ahead, vp->tyre_radius_m * v[ATD_V_W], aux.integral_N,
                    aero + e->gravity_N, roll, vp->mass_kg, vp->tyre_radius_m, &o);
    e->throttle_deg = o.throttle_deg;
    e->brake_cmd_Nm = o.brake_Nm;
    e->v_ref_m_s = v_ref;
    e->demand_N = o.demand_N;
    e->dintegral_N_s = o.dintegral_N_s;
}

/* Road-load pieces at wheel speed ww while moving, with the brake input brake_in_Nm. */
static void road_load(const driveline *d, double brake_in_Nm, double ww, double *roll_Nm,
                      double *aero_Nm, double *brake_Nm)
{
    const atd_vehicle_params *vp = &d->s.vehicle;
    double r = vp->tyre_radius_m;
    double v = r * ww;
    if (d->mech.active[ATD_CON_WHEEL]) {
        *roll_Nm = *aero_Nm = *brake_Nm = 0.0;
        return;
    }
    double dir = (double)d->wheel_dir;
    *roll_Nm = dir * r * vp->mass_kg * vp->gravity_m_s2 * vp->rolling_resistance_coeff;
    *aero_Nm = r * 0.5 * vp->air_density_kg_m3 * vp->drag_coeff * vp->frontal_area_m2 * v * fabs(v);
    *brake_Nm = dir * brake_in_Nm;
}

/* The engine part of an evaluation: it depends on t, the crank speed, the engine states and
 * the throttle of e (dl_evaluate_inputs) only. */
static void dl_evaluate_engine(const driveline *d, const double *v, const double *x_eng,
                               dl_eval *e)
{
    atd_engine_derivatives(&d->eng, &d->em, e->throttle_deg, v[ATD_V_P], x_eng, e->deng, &e->eo);
}

/* The table converter's forces on the pump and turbine rows (model.md section 1b), with the
 * kinetic clutch torque of e: the steady torques of the table at the speeds, or with a lag
 * the lagged torques of e (its states), whose rates go to e->dlag_Nm_s. The flow and stator
 * rows carry nothing (both are held by their constraints). The fluid quantities of e take
 * the converter's torques (tau_p the pump torque into the converter, tau_t minus the torque
 * delivered to the turbine) and its loss T_p w_p - T_t w_t, so that outputs and audit read
 * them as the dynamic model's. */
static void table_forces(const driveline *d, const double *v, dl_eval *e)
{
    double pump_Nm, turbine_Nm;
    atd_converter_table_eval(&d->s.converter_model.table, v[ATD_V_P], v[ATD_V_T], &pump_Nm,
                             &turbine_Nm);
    if (d->has_lag) {
        double tau = d->s.converter_model.lag_s;
        e->dlag_Nm_s[0] = (pump_Nm - e->lag_Nm[0]) / tau;
        e->dlag_Nm_s[1] = (turbine_Nm - e->lag_Nm[1]) / tau;
        pump_Nm = e->lag_Nm[0];
        turbine_Nm = e->lag_Nm[1];
    }
    e->fl = (atd_converter_fluid){.tau_p_Nm = pump_Nm, .tau_t_Nm = -turbine_Nm,
                                  .loss_power_W = pump_Nm * v[ATD_V_P] - turbine_Nm * v[ATD_V_T]};
    e->F[ATD_V_P] = -pump_Nm - e->clutch_kin_Nm;
    e->F[ATD_V_T] = turbine_Nm + e->clutch_kin_Nm;
    e->F[ATD_V_S] = 0.0;
    e->F[ATD_V_Q] = 0.0;
}

/* The mechanical part: converter, clutch and road forces at physical v with the engine
 * torque of e, and the bordered solve. */
static void dl_evaluate_mech(const driveline *d, double t, const double *v, dl_eval *e)
{
    memcpy(e->v, v, sizeof e->v);
    e->capacity_Nm = dl_capacity(d, t);
    e->clutch_kin_Nm = atd_cpl_clutch_torque(&d->mech, e->capacity_Nm);
    if (d->table) {
        table_forces(d, v, e);
    } else {
        atd_cpl_forces(&d->tc, &d->mech, v, e->clutch_kin_Nm, e->F, &e->fl);
    }
    e->F[ATD_V_P] += e->eo.torque_Nm;
    e->accessory_Nm = e->oil_pump_Nm = 0.0;
    if (d->has_losses) {
        e->accessory_Nm = atd_engine_accessory_torque(&d->s.engine, v[ATD_V_P]);
        e->oil_pump_Nm = atd_gearbox_oil_pump_torque(&d->s.gearbox, v[ATD_V_P]);
        e->F[ATD_V_P] -= e->accessory_Nm + e->oil_pump_Nm;
    }
    road_load(d, e->brake_cmd_Nm, v[ATD_V_W], &e->roll_Nm, &e->aero_Nm, &e->brake_Nm);
    e->F[ATD_V_W] = -(e->roll_Nm + e->aero_Nm + e->brake_Nm);
    if (d->has_grade) {
        /* Gravity acts whether the vehicle moves or is held (then on the hold's reaction). */
        e->F[ATD_V_W] -= d->s.vehicle.tyre_radius_m * e->gravity_N;
    }
    atd_mech_solve(&d->mech, e->F, e->dv, e->lambda);
}

/* Everything at (t, x) in the current modes; x_eng are the engine states, aux the others. */
static void dl_evaluate(const driveline *d, double t, const double *v, const double *x_eng,
                        dl_aux aux, dl_eval *e)
{
    dl_evaluate_inputs(d, t, v, aux, e);
    dl_evaluate_engine(d, v, x_eng, e);
    dl_evaluate_mech(d, t, v, e);
}

/* The same from the state vector x (physical coordinates in e->v). */
static void dl_evaluate_state(const driveline *d, double t, const double *x, dl_eval *e)
{
    double v[ATD_V_MAX];
    atd_mech_physical(&d->mech, x, v);
    dl_evaluate(d, t, v, x + DX_ENG, aux_of(d, x), e);
}

/* The evaluation at (t, x) in the current modes, from the memo when it holds that point. */
static const dl_eval *dl_evaluate_memo(driveline *d, double t, const double *x)
{
    dl_memo *m = dl_memo_find(d, t, x);
    if (m == NULL) {
        m = dl_memo_take(d);
        dl_evaluate_state(d, t, x, &m->e);
        m->t = t;
        memcpy(m->x, x, sizeof m->x);
        m->aux = aux_of(d, x);
        m->valid = 1;
    }
    return &m->e;
}

/* dl_evaluate_inputs and dl_evaluate_memo for the model's other files (driveline_internal.h);
 * the right-hand side here calls the static ones. */
void dl_inputs_at(const driveline *d, double t, const double *v, dl_aux aux, dl_eval *e)
{
    dl_evaluate_inputs(d, t, v, aux, e);
}

const dl_eval *dl_evaluation_at(driveline *d, double t, const double *x)
{
    return dl_evaluate_memo(d, t, x);
}

int dl_solve(void *self, double t, const double *v, double *dv, double *lambda)
{
    dl_solve_ctx *c = self;
    const driveline *d = c->d;
    if (c->whole_valid) {
        c->whole_valid = 0;
        if (c->t_eng == t && dl_same_bits(c->e.v, v, ATD_V_MAX)) {
            c->solved = 1;
            memcpy(dv, c->e.dv, sizeof c->e.dv);
            memcpy(lambda, c->e.lambda, sizeof c->e.lambda);
            return 0;
        }
    }
    /* The iteration repeats the solve after every mode change; the engine part (two thirds
     * of an evaluation) depends on t, the crank speed, the throttle, the engine states and
     * the engine modes only, and most changes leave those alone. */
    dl_evaluate_inputs(d, t, v, c->aux, &c->e);
    if (!(c->engine_valid && c->t_eng == t && c->wp_eng == v[ATD_V_P] &&
          c->throttle_eng == c->e.throttle_deg &&
          dl_same_bits(c->x_eng_at, c->x_eng, ATD_ENG_NX) &&
          memcmp(&c->em, &d->em, sizeof c->em) == 0)) {
        dl_evaluate_engine(d, v, c->x_eng, &c->e);
        c->engine_valid = 1;
        c->t_eng = t;
        c->wp_eng = v[ATD_V_P];
        c->throttle_eng = c->e.throttle_deg;
        memcpy(c->x_eng_at, c->x_eng, sizeof c->x_eng_at);
        c->em = d->em;
    }
    dl_evaluate_mech(d, t, v, &c->e);
    c->solved = 1;
    memcpy(dv, c->e.dv, sizeof c->e.dv);
    memcpy(lambda, c->e.lambda, sizeof c->e.lambda);
    return 0;
}

/* dx/dt from an evaluation e at physical v. */
static void dl_assemble(const driveline *d, const dl_eval *e, double *dxdt)
{
    const double *v = e->v;
    for (int i = 0; i < 5; i++) {
        dxdt[i] = atd_mech_dependent(&d->mech, i) ? 0.0 : e->dv[i];
    }
    dxdt[DX_DIST] = d->s.vehicle.tyre_radius_m * v[ATD_V_W];
    memcpy(dxdt + DX_ENG, e->deng, sizeof e->deng);
    dxdt[DX_E_ENGINE] = e->eo.torque_Nm * v[ATD_V_P];
    dxdt[DX_E_FLUID] = e->fl.loss_power_W;
    dxdt[DX_E_SLIP] = e->clutch_kin_Nm * (v[ATD_V_P] - v[ATD_V_T]);
    dxdt[DX_E_GEAR] = d->mech.active[ATD_CON_GEAR]
                          ? e->lambda[ATD_CON_GEAR] * v[ATD_V_T] * (1.0 - d->mech.gear_eff)
                          : 0.0;
    dxdt[DX_E_ROAD] = (e->roll_Nm + e->aero_Nm) * v[ATD_V_W];
    dxdt[DX_E_BRAKE] = e->brake_Nm * v[ATD_V_W];
    if (d->has_driver) {
        dxdt[d->ix_driver] = e->dintegral_N_s;
    }
    if (d->has_grade) {
        dxdt[d->ix_grade] = e->gravity_N * d->s.vehicle.tyre_radius_m * v[ATD_V_W];
    }
    if (d->has_losses) {
        dxdt[d->ix_accessory] = e->accessory_Nm * v[ATD_V_P];
        dxdt[d->ix_oil_pump] = e->oil_pump_Nm * v[ATD_V_P];
    }
    if (d->has_lag) {
        dxdt[d->ix_lag] = e->dlag_Nm_s[0];
        dxdt[d->ix_lag + 1] = e->dlag_Nm_s[1];
    }
}

static int dl_derivatives(void *self, double t, const double *x, double *dxdt)
{
    driveline *d = self;
    dl_assemble(d, dl_evaluate_memo(d, t, x), dxdt);
    return 0;
}

/* Column j of the row-major nx x nx Jacobian: (f1 - f0)/h. */
static void dl_jac_column(double *jac, size_t nx, size_t j, const double *f1, const double *f0,
                          double h)
{
    for (size_t i = 0; i < nx; i++) {
        jac[i * nx + j] = (f1[i] - f0[i]) / h;
    }
}

/* Jacobian by forward differences that recompute only what a perturbed state changes
 * (increments sqrt(eps) * max(|x_j|, nominal_j)). The engine, the expensive part, depends
 * on the crank speed, the throttle and its own states only: a perturbed turbine, stator,
 * flow or wheel speed reuses its outputs and repeats just the converter forces and the
 * bordered solve, and a perturbed engine state repeats the engine and the solve. With a
 * driver the throttle depends on the wheel speed and the driver's integrator too, so these
 * repeat the whole evaluation; with a grade over distance so does the distance. Dependent
 * coordinates (whose entry the model ignores), the fuel counter and the energy accumulators
 * feed no derivative: their columns are exactly zero, as is the distance's on a road whose
 * grade does not depend on it. The result equals plain difference quotients of
 * dl_derivatives with these increments. */
static int dl_jacobian(void *self, double t, const double *x, const double *dxdt, double *jac)
{
    driveline *d = self;
    (void)dxdt;
    size_t nx = d->nx;
    memset(jac, 0, sizeof(double) * nx * nx);
    double v0[ATD_V_MAX], f0[DL_NX_MAX], f1[DL_NX_MAX];
    dl_eval e0, e;
    dl_aux aux0 = aux_of(d, x);
    atd_mech_physical(&d->mech, x, v0);
    dl_evaluate(d, t, v0, x + DX_ENG, aux0, &e0);
    dl_assemble(d, &e0, f0);
    const double srur = sqrt(DBL_EPSILON);
    for (int j = 0; j < 5; j++) {
        if (atd_mech_dependent(&d->mech, j)) {
            continue;
        }
        double xm[ATD_V_MAX], v[ATD_V_MAX];
        memcpy(xm, x, sizeof xm);
        double h = srur * fmax(fabs(x[j]), d->x_nominal[j]);
        xm[j] += h;
        atd_mech_physical(&d->mech, xm, v);
        e = e0;
        if (j == ATD_V_P || (j == ATD_V_W && d->has_driver)) {
            dl_evaluate_inputs(d, t, v, aux0, &e);
            dl_evaluate_engine(d, v, x + DX_ENG, &e);
        }
        dl_evaluate_mech(d, t, v, &e);
        dl_assemble(d, &e, f1);
        dl_jac_column(jac, nx, (size_t)j, f1, f0, h);
    }
    for (int k = 0; k < ATD_ENG_NX; k++) {
        if (k == ATD_ENG_X_FUEL_USED) {
            continue;
        }
        double xe[ATD_ENG_NX];
        memcpy(xe, x + DX_ENG, sizeof xe);
        double h = srur * fmax(fabs(xe[k]), d->x_nominal[DX_ENG + k]);
        xe[k] += h;
        e = e0;
        dl_evaluate_engine(d, v0, xe, &e);
        dl_evaluate_mech(d, t, v0, &e);
        dl_assemble(d, &e, f1);
        dl_jac_column(jac, nx, (size_t)DX_ENG + (size_t)k, f1, f0, h);
    }
    /* The distance (grade over distance) and the driver's integrator. */
    for (int k = 0; k < 2; k++) {
        int j = k == 0 ? DX_DIST : d->ix_driver;
        if (k == 0 ? !(d->has_grade && d->s.driveline.grade_over_distance) : !d->has_driver) {
            continue;
        }
        dl_aux aux = aux0;
        double *xj = k == 0 ? &aux.distance_m : &aux.integral_N;
        double h = srur * fmax(fabs(*xj), d->x_nominal[j]);
        *xj += h;
        dl_evaluate(d, t, v0, x + DX_ENG, aux, &e);
        dl_assemble(d, &e, f1);
        dl_jac_column(jac, nx, (size_t)j, f1, f0, h);
    }
    /* The table converter's lagged torques act on the mechanics only. */
    for (int k = 0; k < 2 && d->has_lag; k++) {
        int j = d->ix_lag + k;
        double h = srur * fmax(fabs(x[j]), d->x_nominal[j]);
        e = e0;
        e.lag_Nm[k] += h;
        dl_evaluate_mech(d, t, v0, &e);
        dl_assemble(d, &e, f1);
        dl_jac_column(jac, nx, (size_t)j, f1, f0, h);
    }
    return 0;
}

/* Lock-up allowed in the present gear: enabled, in drive, from lockup_min_gear on. */
/* ---- Events: the indicators (the event update is in driveline_events.c) ---------- */

/* The shift and lock-up schedule's indicators (model.md section 4), each the distance to the
 * boundary of the rule of rules.h that would change the present mode, falling through zero
 * where the rule turns true; 1 where no such rule applies. */
static void dl_schedule_indicators(const driveline *d, double w_w, double w_p, double th,
                                   double *g)
{
    const atd_gearbox_params *gb = &d->s.gearbox;
    double r = d->s.vehicle.tyre_radius_m;
    double speed = r * w_w;
    int n = d->reverse ? 1 : d->max_gear, low = d->reverse ? d->gear : 1;
    g[DG_UP_SPEED] =
        d->gear < n ? atd_gearbox_shift_speed(gb, ATD_LINE_UP, d->gear, th) - speed : 1.0;
    g[DG_UP_ENGINE] = d->gear < n ? gb->upshift_min_engine_speed_rad_s - w_p : 1.0;
    g[DG_DOWN_SPEED] = d->gear > low
                           ? speed - atd_gearbox_shift_speed(gb, ATD_LINE_DOWN, d->gear - 1, th)
                           : 1.0;
    g[DG_LIMIT_SPEED] = !d->reverse && d->gear > d->max_gear
                            ? speed - r * atd_gearbox_limit_wheel_speed(gb, d->gear - 1)
                            : 1.0;
    g[DG_KICKDOWN_THROTTLE] = g[DG_KICKDOWN_SPEED] = 1.0;
    if (d->gear > low && gb->kickdown_max_engine_speed_rad_s > 0.0) {
        g[DG_KICKDOWN_THROTTLE] = gb->kickdown_throttle_deg - th;
        g[DG_KICKDOWN_SPEED] = speed - r * atd_gearbox_kickdown_wheel_speed(gb, d->gear - 1);
    }
    g[DG_LOCK_SPEED] = g[DG_LOCK_THROTTLE] = 1.0;
    if (dl_lockup_allowed(d) && gb->n_lockup_throttle > 0) {
        g[DG_LOCK_SPEED] =
            d->commanded ? speed - atd_gearbox_lockup_speed(gb, ATD_LINE_DOWN, d->gear, th)
                         : atd_gearbox_lockup_speed(gb, ATD_LINE_UP, d->gear, th) - speed;
    }
    if (dl_lockup_allowed(d) && gb->lockup_release_on_tipout) {
        g[DG_LOCK_THROTTLE] = d->commanded ? th - gb->lockup_tipout_throttle_deg
                                           : gb->lockup_tipin_throttle_deg - th;
    }
}

static int dl_indicators(void *self, double t, const double *x, double *g)
{
    driveline *d = self;
    const dl_eval *e = dl_evaluate_memo(d, t, x);
    const double *v = e->v;
    atd_cpl_indicators(&d->tc, &d->mech, v, e->dv, e->lambda,
                       e->capacity_Nm * d->s.lockup.static_factor, g);
    atd_engine_indicators_from(&d->eng, &d->em, e->throttle_deg, v[ATD_V_P], x + DX_ENG,
                               &e->eo, g + DG_ENG);
    g[DG_POWER_FLOW] = d->mech.active[ATD_CON_GEAR]
                           ? (double)d->power_dir * atd_mech_gear_drive_reaction(&d->mech, e->F)
                           : 1.0;
    if (d->mech.active[ATD_CON_WHEEL]) {
        double hc = dl_hold_capacity(d, e->brake_cmd_Nm);
        g[DG_WHEEL_A] = hc - e->lambda[ATD_CON_WHEEL];
        g[DG_WHEEL_B] = hc + e->lambda[ATD_CON_WHEEL];
    } else {
        g[DG_WHEEL_A] = atd_cpl_moving_indicator((double)d->wheel_dir * v[ATD_V_W]);
        g[DG_WHEEL_B] = 1.0;
    }
    dl_schedule_indicators(d, v[ATD_V_W], v[ATD_V_P], e->throttle_deg, g);
    return 0;
}

static int dl_initialize(void *self, double t0, double *x);

/* Host inputs: checked, then kept; a change drops the memo (it holds evaluations with the
 * old inputs). The selector acts at the next event update (dl_input_rules). */
static int dl_set_inputs(void *self, double t, const double *u)
{
    driveline *d = self;
    int rc = atd_inputs_check(d->ctx, "driveline", atd_dl_inputs, atd_dl_input_info, DL_NU, t, u);
    if (rc != ATD_OK) {
        return rc;
    }
    if (!d->host.host_inputs || !dl_same_bits(d->host.u, u, DL_NU)) {
        memcpy(d->host.u, u, DL_NU * sizeof *u);
        d->host.host_inputs = 1;
        dl_memo_clear(d);
    }
    return ATD_OK;
}

const atd_model_ops atd_dl_ops = {
    .initialize = dl_initialize,
    .set_inputs = dl_set_inputs,
    .derivatives = dl_derivatives,
    .event_indicators = dl_indicators,
    .event_update = dl_event_update,
    .next_time_event = dl_next_time_event,
    .outputs = dl_outputs_fn,
    .energy_audit = dl_audit,
    .describe_mode = dl_describe,
    .jacobian = dl_jacobian,
};

/* The initial state and modes at t0 (dl_initialize). */
static int dl_start(driveline *d, double t0, double *x)
{
    dl_memo_clear(d);
    memset(x, 0, sizeof(double) * d->nx);
    atd_mech *m = &d->mech;
    for (int k = 0; k < ATD_CON_COUNT; k++) {
        m->active[k] = 0;
    }
    m->lock = ATD_LOCK_OPEN;
    m->flow = ATD_FLOW_FORWARD;
    d->commanded = 0;
    d->gear = 1;
    d->drive = 1;
    d->reverse = 0;
    d->max_gear = d->s.gearbox.n_gears;
    d->selector_pos = ATD_SELECTOR_DRIVE;
    d->power_dir = 1;
    d->wheel_dir = 1;
    d->shift_loss_J = d->event_loss_J = 0.0;
    d->flags = (atd_cpl_flags){0};
    d->t_last_event = NAN;
    d->t_gear = t0;
    double w_idle = d->s.engine.idle_speed_rad_s;
    /* The accessories and the oil pump load the idling engine at both starts. */
    double idle_losses_Nm = 0.0;
    if (d->has_losses) {
        idle_losses_Nm = atd_engine_accessory_torque(&d->s.engine, w_idle) +
                         atd_gearbox_oil_pump_torque(&d->s.gearbox, w_idle);
    }
    if (d->s.driveline.start == ATD_DRIVELINE_START_ROLLING_NEUTRAL) {
        /* Rolling in neutral: the engine idles unloaded, the free turbine turns with the pump
         * (no circulation: the flow is stuck in the zero-flow band at SR = 1), the stator is
         * at rest, the vehicle rolls at the given speed. atd_scenario_validate has checked that
         * the selector profile is in neutral then; a host may have set the inputs itself. */
        if (dl_selector_input(d, t0) >= 0.5) {
            return atd_ctx_error(d->ctx, ATD_ERR_INVALID,
                                 "driveline: start \"rolling_neutral\" needs the selector in N "
                                 "at the start time %.6g s", t0);
        }
        int rc = atd_engine_idle_steady(d->ctx, &d->eng, idle_losses_Nm, x + DX_ENG, &d->em);
        if (rc != ATD_OK) {
            atd_ctx_prefix(d->ctx, "driveline: steady idle in neutral: ");
            return rc;
        }
        d->drive = 0;
        x[ATD_V_P] = x[ATD_V_T] = w_idle;
        x[ATD_V_W] = d->s.driveline.initial_speed_m_s / d->s.vehicle.tyre_radius_m;
        m->active[ATD_CON_STATOR] = 1;
        m->active[ATD_CON_FLOW] = 1;
        m->active[ATD_CON_WHEEL] = x[ATD_V_W] == 0.0;
    } else {
        /* Steady idle in Drive: vehicle held, turbine at rest through the gear, stator held,
         * the converter at stall at the idle speed; the engine delivers the stall pump
         * torque. */
        atd_converter_steady_point pt = {0};
        int rc = ATD_OK;
        if (d->table) {
            double turbine_Nm;
            atd_converter_table_eval(&d->s.converter_model.table, w_idle, 0.0,
                                     &pt.pump_torque_Nm, &turbine_Nm);
        } else {
            rc = atd_converter_steady(&d->tc, w_idle, 0.0, &pt);
        }
        if (rc != ATD_OK) {
            return atd_ctx_error(d->ctx, ATD_ERR_NO_STEADY_STATE,
                                 "driveline: no converter stall state at the idle speed %.6g rpm",
                                 w_idle * 30.0 / 3.14159265358979323846);
        }
        rc = atd_engine_idle_steady(d->ctx, &d->eng, pt.pump_torque_Nm + idle_losses_Nm,
                                    x + DX_ENG, &d->em);
        if (rc != ATD_OK) {
            atd_ctx_prefix(d->ctx, "driveline: steady idle in Drive: ");
            return rc;
        }
        x[ATD_V_P] = w_idle;
        x[ATD_V_Q] = pt.flow_m3_s;
        m->active[ATD_CON_STATOR] = 1;
        m->active[ATD_CON_WHEEL] = 1;
    }
    if (d->table) {
        /* No flow and no stator of its own, held for good; with a lag, its torques start at
         * the table's steady values. */
        x[ATD_V_Q] = 0.0;
        m->active[ATD_CON_STATOR] = 1;
        m->active[ATD_CON_FLOW] = 1;
    }
    if (dl_apply_gear(d) != 0) {
        return atd_ctx_error(d->ctx, ATD_ERR_MODEL, "driveline: singular initial equations");
    }
    double v[ATD_V_MAX];
    atd_mech_physical(m, x, v);
    if (d->has_lag) {
        atd_converter_table_eval(&d->s.converter_model.table, v[ATD_V_P], v[ATD_V_T],
                                 &x[d->ix_lag], &x[d->ix_lag + 1]);
    }
    d->kinetic0_J = atd_mech_kinetic_energy(m, v);
    return ATD_OK;
}

static int dl_initialize(void *self, double t0, double *x)
{
    driveline *d = self;
    int rc = dl_start(d, t0, x);
    if (rc == ATD_OK) {
        d->host.initialized = 1;
    }
    return rc;
}
