/* The quasi-static backward-facing cycle mode (atdrive/backward.h; equations in
 * docs/cycle.md).
 *
 * Per step [t0, t1] of the trace (linear speed v0 -> v1 between its points, so a constant
 * acceleration), from the wheels to the crank:
 *   wheel work W = 1/2 m_eq (v1^2 - v0^2) + m g C_rr d + 1/2 rho C_d A h (v0^3 + v0^2 v1 +
 *                  v0 v1^2 + v1^3)/4 + m g sin(atan(grade)) d,  d = h (v0 + v1)/2
 *     (each term the exact integral over the step; m_eq = m + J_w/r^2), wheel torque
 *     T_w = (W/h) / w_w at the mean wheel speed w_w = (v0 + v1)/(2 r);
 *   gear from the shift schedule at the mean speed, lock-up from the lock-up rule;
 *   turbine w_t = G w_w, load T_t = T_w/(G eta) driving, T_w eta/G coasting, + J_t dw_t/dt;
 *   converter: locked w_p = w_t, T_p = T_t; open, the steady characteristic solved for the
 *     pump speed that carries T_t at w_t (torques scale with w_p^2 at a given speed ratio),
 *     the pump at least at idle;
 *   engine T_e = T_p + (J_e + J_p) dw_p/dt; fuel from the engine's steady state at (w_e, T_e),
 *     cut below the fired range above the fuel-cut speed, the brake taking what neither the
 *     engine nor the driveline absorbs. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "atdrive/backward.h"
#include "atdrive/converter.h"
#include "atdrive/engine.h"
#include "atdrive/status.h"

#define RPM (3.14159265358979323846 / 30.0)

/* Converter table over the speed ratio SR = w_t/w_p. */
#define CV_N 600
#define CV_DSR 0.005
/* Engine table: speeds, and per speed the fired operating points sorted by torque. */
#define EN_NW 66
#define EN_W0 (500.0 * RPM)
#define EN_DW (100.0 * RPM)
#define EN_NVALVE 6
#define EN_NALPHA 32
#define EN_NC (EN_NVALVE + EN_NALPHA)

struct atd_backward_map {
    /* phi[k] = T_t/w_t^2 and cp[k] = T_p/w_p^2 at SR = (k + 1) CV_DSR, phi not increasing. */
    double phi[CV_N], cp[CV_N];
    int nc[EN_NW];
    double torque[EN_NW][EN_NC], fuel[EN_NW][EN_NC];
    double alpha[EN_NW][EN_NC]; /* the throttle angle of each point (0 on the idle valve) */
    double motoring[EN_NW];
    double idle_fuel_kg_s; /* at idle with the converter at stall (the car held in gear) */
    double stall_cp;       /* T_p/w_p^2 at SR = 0 */
};

/* The converter's torques at SR (k + 1) CV_DSR, per pump speed squared. */
static int cv_point(atd_ctx *ctx, const atd_converter *tc, double sr, double *ct, double *cp)
{
    const double wp = 200.0;
    atd_converter_steady_point pt;
    int rc = atd_converter_steady(tc, wp, sr * wp, &pt);
    if (rc != ATD_OK) {
        return atd_ctx_error(ctx, rc, "backward mode: no steady converter point at speed "
                             "ratio %.4g", sr);
    }
    *ct = -pt.turbine_torque_Nm / (wp * wp);
    *cp = pt.pump_torque_Nm / (wp * wp);
    return ATD_OK;
}

static void sort_points(double *tq, double *fu, double *al, int n)
{
    for (int i = 1; i < n; i++) {
        double t = tq[i], f = fu[i], a = al[i];
        int j = i - 1;
        while (j >= 0 && tq[j] > t) {
            tq[j + 1] = tq[j];
            fu[j + 1] = fu[j];
            al[j + 1] = al[j];
            j--;
        }
        tq[j + 1] = t;
        fu[j + 1] = f;
        al[j + 1] = a;
    }
}

static int engine_tables(atd_ctx *ctx, atd_backward_map *m, const atd_engine *eng,
                         double valve_open)
{
    double x[ATD_ENG_NX];
    atd_engine_out o;
    for (int i = 0; i < EN_NW; i++) {
        double w = EN_W0 + EN_DW * i;
        double tq[EN_NC], fu[EN_NC], al[EN_NC];
        int n = 0;
        for (int j = 0; j < EN_NVALVE; j++) {
            double valve = (double)j / (EN_NVALVE - 1);
            if (atd_engine_steady_at_speed(ctx, eng, 0.0, w, 0, valve, x, &o) != ATD_OK) {
                return atd_ctx_status(ctx);
            }
            tq[n] = o.torque_Nm;
            al[n] = 0.0;
            fu[n++] = o.injected_fuel_kg_s;
        }
        for (int j = 0; j < EN_NALPHA; j++) {
            double f = (double)j / (EN_NALPHA - 1);
            double alpha = eng->p.closed_throttle_deg + (90.0 - eng->p.closed_throttle_deg) * f * f;
            if (atd_engine_steady_at_speed(ctx, eng, alpha, w, 0, valve_open, x, &o) != ATD_OK) {
                return atd_ctx_status(ctx);
            }
            tq[n] = o.torque_Nm;
            al[n] = alpha;
            fu[n++] = o.injected_fuel_kg_s;
        }
        sort_points(tq, fu, al, n);
        int k = 0;
        for (int j = 0; j < n; j++) {
            if (k == 0 || tq[j] > m->torque[i][k - 1]) {
                m->torque[i][k] = tq[j];
                m->alpha[i][k] = al[j];
                m->fuel[i][k++] = fu[j];
            }
        }
        m->nc[i] = k;
        if (atd_engine_steady_at_speed(ctx, eng, 0.0, w, 1, eng->p.dashpot_valve, x, &o) !=
            ATD_OK) {
            return atd_ctx_status(ctx);
        }
        m->motoring[i] = o.torque_Nm;
    }
    return ATD_OK;
}

/* The crank's load beside the converter's pump at w (rad/s), as in the forward model: the
 * accessories (atd_engine_accessory_torque) and the transmission's oil pump on the pump side
 * (atd_gearbox_oil_pump_torque); zero by default. */
static double losses_Nm(const atd_scenario *s, double w)
{
    return atd_engine_accessory_torque(&s->engine, w) +
           atd_gearbox_oil_pump_torque(&s->gearbox, w);
}

atd_backward_map *atd_backward_map_create(atd_ctx *ctx, const atd_scenario *s)
{
    if (s == NULL || s->kind != ATD_SCENARIO_DRIVELINE) {
        atd_ctx_error(ctx, ATD_ERR_INVALID, "atd_backward_map_create: not a driveline scenario");
        return NULL;
    }
    atd_backward_map *m = calloc(1, sizeof *m);
    if (m == NULL) {
        atd_ctx_error(ctx, ATD_ERR_NOMEM, "out of memory for the backward map");
        return NULL;
    }
    atd_converter tc;
    atd_engine eng;
    int rc = atd_converter_init(ctx, &tc, &s->converter);
    if (rc == ATD_OK) {
        rc = atd_engine_init_map(ctx, &eng, &s->engine, &s->engine_map);
    }
    double ct0 = 0.0;
    if (rc == ATD_OK) {
        rc = cv_point(ctx, &tc, 0.0, &ct0, &m->stall_cp);
    }
    for (int k = 0; k < CV_N && rc == ATD_OK; k++) {
        double sr = (k + 1) * CV_DSR, ct = 0.0;
        rc = cv_point(ctx, &tc, sr, &ct, &m->cp[k]);
        m->phi[k] = ct / (sr * sr);
        if (rc == ATD_OK && k > 0 && m->phi[k] > m->phi[k - 1]) {
            /* The load a turbine speed carries falls as the pump slows; a characteristic
             * where it does not has no unique pump speed. */
            rc = atd_ctx_error(ctx, ATD_ERR_NO_STEADY_STATE, "backward mode: the converter's "
                               "turbine torque per turbine speed squared rises with the speed "
                               "ratio at %.4g: no unique pump speed", sr);
        }
    }
    double x[ATD_ENG_NX];
    atd_engine_modes md;
    double idle = s->engine.idle_speed_rad_s;
    if (rc == ATD_OK) {
        /* Held at idle in gear: the converter at stall, the accessories and the oil pump. */
        rc = atd_engine_idle_steady(ctx, &eng, m->stall_cp * idle * idle + losses_Nm(s, idle), x,
                                    &md);
    }
    double valve_open = rc == ATD_OK ? x[ATD_ENG_X_ISC_INTEGRATOR] : 0.0;
    if (rc == ATD_OK) {
        atd_engine_out o;
        atd_engine_derivatives(&eng, &md, 0.0, idle, x, NULL, &o);
        m->idle_fuel_kg_s = o.injected_fuel_kg_s;
        rc = engine_tables(ctx, m, &eng, valve_open);
    }
    if (rc != ATD_OK) {
        free(m);
        return NULL;
    }
    return m;
}

void atd_backward_map_destroy(atd_backward_map *m)
{
    free(m);
}

void atd_backward_speed_range(const atd_backward_map *m, double *lo_rad_s, double *hi_rad_s)
{
    (void)m;
    *lo_rad_s = EN_W0;
    *hi_rad_s = EN_W0 + EN_DW * (EN_NW - 1);
}

/* Column i's value of the table y (fuel or throttle) at torque t, clamped to the column. */
static double column_value(const atd_backward_map *m, const double (*y)[EN_NC], int i, double t)
{
    const double *tq = m->torque[i], *fu = y[i];
    int n = m->nc[i];
    if (t <= tq[0]) {
        return fu[0];
    }
    if (t >= tq[n - 1]) {
        return fu[n - 1];
    }
    int lo = 0, hi = n - 1;
    while (hi - lo > 1) {
        int mid = (lo + hi) / 2;
        if (tq[mid] <= t) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    return fu[lo] + (t - tq[lo]) / (tq[hi] - tq[lo]) * (fu[hi] - fu[lo]);
}

/* Speed node and weight of w. */
static int speed_node(double w, double *f)
{
    double u = (w - EN_W0) / EN_DW;
    if (!(u > 0.0)) {
        *f = 0.0;
        return 0;
    }
    if (u >= EN_NW - 1) {
        *f = 1.0;
        return EN_NW - 2;
    }
    int i = (int)u;
    *f = u - i;
    return i;
}

/* Lowest fired, full-load and motoring torques at w. */
static void torque_range(const atd_backward_map *m, double w, double *lo, double *hi,
                         double *mot)
{
    double f;
    int i = speed_node(w, &f);
    *lo = (1 - f) * m->torque[i][0] + f * m->torque[i + 1][0];
    *hi = (1 - f) * m->torque[i][m->nc[i] - 1] + f * m->torque[i + 1][m->nc[i + 1] - 1];
    *mot = (1 - f) * m->motoring[i] + f * m->motoring[i + 1];
}

double atd_backward_fuel_rate(const atd_backward_map *m, double w_rad_s, double torque_Nm,
                              double *full_Nm, double *motoring_Nm)
{
    double f, lo, hi, mot;
    int i = speed_node(w_rad_s, &f);
    torque_range(m, w_rad_s, &lo, &hi, &mot);
    if (full_Nm != NULL) {
        *full_Nm = hi;
    }
    if (motoring_Nm != NULL) {
        *motoring_Nm = mot;
    }
    double t = fmin(fmax(torque_Nm, lo), hi);
    return (1 - f) * column_value(m, m->fuel, i, t) + f * column_value(m, m->fuel, i + 1, t);
}

/* The throttle angle [deg] at which the engine gives torque_Nm at w_rad_s in steady state
 * (0 on the idle valve, below the closed-throttle angle), clamped to the fired range. */
static double throttle_at(const atd_backward_map *m, double w_rad_s, double torque_Nm)
{
    double f, lo, hi, mot;
    int i = speed_node(w_rad_s, &f);
    torque_range(m, w_rad_s, &lo, &hi, &mot);
    double t = fmin(fmax(torque_Nm, lo), hi);
    return (1 - f) * column_value(m, m->alpha, i, t) + f * column_value(m, m->alpha, i + 1, t);
}

/* The converter's speed ratio at which turbine speed w_t (> 0) carries load t_load, clamped
 * to the table; *cp its pump torque per pump speed squared. */
static double cv_solve(const atd_backward_map *m, double y, double *cp)
{
    if (y >= m->phi[0]) {
        *cp = m->cp[0];
        return CV_DSR;
    }
    if (y <= m->phi[CV_N - 1]) {
        *cp = m->cp[CV_N - 1];
        return CV_N * CV_DSR;
    }
    int lo = 0, hi = CV_N - 1; /* phi[lo] > y >= phi[hi] */
    while (hi - lo > 1) {
        int mid = (lo + hi) / 2;
        if (m->phi[mid] > y) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    double d = m->phi[lo] - m->phi[hi];
    double f = d > 0.0 ? (m->phi[lo] - y) / d : 0.0;
    *cp = m->cp[lo] + f * (m->cp[hi] - m->cp[lo]);
    return (lo + 1 + f) * CV_DSR;
}

/* Turbine load at SR sr per turbine speed squared, and pump torque per pump speed squared. */
static double cv_at(const atd_backward_map *m, double sr, double *cp)
{
    double u = sr / CV_DSR - 1.0;
    if (u <= 0.0) {
        /* Between stall and the first node: linear in SR for cp; phi by its node. */
        double f = fmax(u + 1.0, 0.0);
        *cp = m->stall_cp + f * (m->cp[0] - m->stall_cp);
        return m->phi[0];
    }
    if (u >= CV_N - 1) {
        *cp = m->cp[CV_N - 1];
        return m->phi[CV_N - 1];
    }
    int k = (int)u;
    double f = u - k;
    *cp = m->cp[k] + f * (m->cp[k + 1] - m->cp[k]);
    return m->phi[k] + f * (m->phi[k + 1] - m->phi[k]);
}

typedef struct bw_state {
    int gear, fuel_cut, locked_before;
    double t_gear, w_p_prev, t_prev, fuel_kg;
    double throttle_deg; /* the steady throttle of the step before (the shift maps' input) */
} bw_state;

static void span_add(atd_backward_result *out, double t0, double t1, double fuel, double dist)
{
    for (size_t k = 0; k < out->n_spans; k++) {
        atd_cycle_span *sp = &out->span[k];
        double a = fmax(t0, sp->start_s), b = fmin(t1, sp->end_s);
        if (b > a) {
            double f = b - a == t1 - t0 ? 1.0 : (b - a) / (t1 - t0);
            sp->fuel_kg += f * fuel;
            sp->distance_m += f * dist;
        }
    }
}

static void span_finish(atd_cycle_span *sp, double density)
{
    sp->fuel_L = sp->fuel_kg / density;
    double km = sp->distance_m / 1000.0;
    sp->l_per_100km = km > 0.0 ? 100.0 * sp->fuel_L / km : 0.0;
    sp->mpg_us = sp->fuel_L > 0.0 ? (sp->distance_m / 1609.344) / (sp->fuel_L / 3.785411784)
                                  : 0.0;
    sp->km_per_L = sp->fuel_L > 0.0 ? km / sp->fuel_L : 0.0;
    sp->co2_g_km = km > 0.0 ? 1000.0 * sp->fuel_kg * ATD_CYCLE_CARBON_FRACTION *
                                  ATD_CYCLE_CO2_PER_C / km
                            : 0.0;
}

/* One step from (t0, v0) to (t1, v1) with grade gr. */
static void step(const atd_backward_map *m, const atd_scenario *s, bw_state *st, double t0,
                 double t1, double v0, double v1, double gr, atd_backward_result *out,
                 atd_backward_row *row)
{
    const atd_vehicle_params *vp = &s->vehicle;
    const atd_gearbox_params *gb = &s->gearbox;
    const atd_engine_params *ep = &s->engine;
    atd_backward_energy *en = &out->energy;
    double h = t1 - t0, r = vp->tyre_radius_m, mg = vp->mass_kg * vp->gravity_m_s2;
    double m_eq = vp->mass_kg + vp->wheel_inertia_kg_m2 / (r * r);
    double d = 0.5 * h * (v0 + v1), vm = 0.5 * (v0 + v1), acc = (v1 - v0) / h;
    double w_kin = 0.5 * m_eq * (v1 * v1 - v0 * v0);
    double w_roll = mg * vp->rolling_resistance_coeff * d;
    double w_aero = 0.5 * vp->air_density_kg_m3 * vp->drag_coeff * vp->frontal_area_m2 * h *
                    (v0 * v0 * v0 + v0 * v0 * v1 + v0 * v1 * v1 + v1 * v1 * v1) / 4.0;
    double w_pot = mg * gr / sqrt(1.0 + gr * gr) * d;
    double w_wheel = w_kin + w_roll + w_aero + w_pot;
    en->kinetic_J += w_kin;
    en->rolling_J += w_roll;
    en->aero_J += w_aero;
    en->potential_J += w_pot;
    en->wheel_J += w_wheel;
    double tm = 0.5 * (t0 + t1);
    /* Gear: the forward run's schedule (atd_gearbox_schedule_step, its shift maps included)
     * at the mean speed, the engine speed and the steady throttle of the step before, one
     * shift at a time until it stays. */
    for (int k = 0; k < gb->n_gears && tm - st->t_gear >= gb->min_time_in_gear_s; k++) {
        int g = atd_gearbox_schedule_step(gb, r, st->gear, vm, st->throttle_deg, st->w_p_prev,
                                          gb->n_gears, NULL);
        if (g == st->gear) {
            break;
        }
        out->shifts++;
        st->gear = g;
        st->t_gear = t0;
    }
    double G = gb->ratio[st->gear - 1] * gb->final_drive_ratio;
    double eta = gb->efficiency[st->gear - 1];
    double w_w = vm / r, w_t = G * w_w;
    double wheel_Nm = vm > 0.0 ? w_wheel / h / w_w : 0.0;
    /* Lock-up: commanded at the delay after entering a lock-up gear (the forward rule),
     * locked once the capacity ramp has run. */
    int commanded = s->driveline.lockup_enabled && st->gear >= gb->lockup_min_gear &&
                    tm >= st->t_gear + s->lockup.engage_delay_s;
    int locked = commanded && tm >= st->t_gear + s->lockup.engage_delay_s +
                                        s->lockup.ramp_time_s;
    double t_gb = wheel_Nm >= 0.0 ? wheel_Nm / (G * eta) : wheel_Nm * eta / G;
    double j_t = s->converter.turbine_inertia_kg_m2;
    double t_load = t_gb + j_t * G * acc / r;
    double idle = ep->idle_speed_rad_s;
    double w_p, t_p, brake_J = 0.0;
    if (locked && fabs(t_load) > atd_lockup_full_capacity(&s->lockup) * s->lockup.static_factor) {
        locked = 0; /* beyond the clutch's capacity: it slips, the converter carries */
    }
    if (vm <= 0.0) {
        w_p = idle;
        t_p = m->stall_cp * idle * idle;
        w_t = 0.0;
        en->converter_J += t_p * w_p * h; /* the turbine stalled: all of it into the fluid */
    } else if (locked) {
        w_p = w_t;
        t_p = t_load;
    } else {
        double cp;
        double sr = cv_solve(m, t_load / (w_t * w_t), &cp);
        w_p = w_t / sr;
        if (w_p < idle) {
            /* The engine idles: the converter carries more than the load (creep), the brake
             * takes the surplus. */
            w_p = idle;
            double phi = cv_at(m, w_t / idle, &cp);
            double surplus = phi * w_t * w_t - t_load;
            if (surplus > 0.0) {
                brake_J += surplus * w_t * h;
                t_load += surplus;
            }
        }
        t_p = cp * w_p * w_p;
        en->converter_J += (t_p * w_p - t_load * w_t) * h;
    }
    double dwp = isfinite(st->t_prev) ? (w_p - st->w_p_prev) / (tm - st->t_prev) : 0.0;
    double j_e = ep->crank_inertia_kg_m2 + s->converter.pump_inertia_kg_m2;
    double t_acc = atd_engine_accessory_torque(ep, w_p);
    double t_oil = atd_gearbox_oil_pump_torque(gb, w_p);
    double t_e = t_p + j_e * dwp + (t_acc + t_oil);
    en->accessory_J += t_acc * w_p * h;
    en->oil_pump_J += t_oil * w_p * h;
    en->shaft_kinetic_J += (j_e * dwp * w_p + j_t * G * acc / r * w_t) * h;
    en->gearbox_J += fabs(t_gb * w_t - wheel_Nm * w_w) * h;
    double lo, hi, mot;
    torque_range(m, w_p, &lo, &hi, &mot);
    double fuel_rate;
    int cut = 0;
    if (vm <= 0.0) {
        fuel_rate = m->idle_fuel_kg_s;
    } else {
        if (t_e > hi) {
            out->time_full_load_s += h;
            t_e = hi;
        }
        int may_cut = w_p > ep->fuel_cut_on_rad_s ||
                      (st->fuel_cut && w_p > ep->fuel_cut_off_rad_s);
        if (t_e < lo && may_cut) {
            cut = 1;
            fuel_rate = 0.0;
            if (t_e < mot) {
                brake_J += (mot - t_e) * w_p * h;
                t_e = mot;
            }
        } else {
            if (t_e < lo) {
                brake_J += (lo - t_e) * w_p * h;
                t_e = lo;
            }
            fuel_rate = atd_backward_fuel_rate(m, w_p, t_e, NULL, NULL);
        }
    }
    st->fuel_cut = cut;
    st->throttle_deg = vm > 0.0 && !cut ? throttle_at(m, w_p, t_e) : 0.0;
    out->time_fuel_cut_s += cut ? h : 0.0;
    en->engine_J += t_e * w_p * h;
    en->brake_J += brake_J;
    double fuel = fuel_rate * h;
    st->fuel_kg += fuel;
    out->time_in_gear_s[st->gear] += h;
    out->time_locked_s += locked ? h : 0.0;
    out->time_slipping_s += commanded && !locked ? h : 0.0;
    out->lockups += locked && !st->locked_before;
    st->locked_before = locked;
    span_add(out, t0, t1, fuel, d);
    st->w_p_prev = w_p;
    st->t_prev = tm;
    *row = (atd_backward_row){t0, t1, vm, wheel_Nm, st->gear, locked ? 2 : commanded,
                              cut, w_p, t_e, fuel_rate, st->fuel_kg, brake_J};
}

int atd_backward_run(atd_ctx *ctx, const atd_backward_map *m, const atd_cycle *c,
                     const atd_scenario *s, double step_s, atd_backward_row_fn row, void *user,
                     atd_backward_result *out)
{
    memset(out, 0, sizeof *out);
    if (m == NULL || c == NULL || s == NULL || c->n < 2) {
        return atd_ctx_error(ctx, ATD_ERR_INVALID, "atd_backward_run: no map, cycle or "
                             "scenario");
    }
    if (!(step_s >= 0.0 && step_s <= ATD_CYCLE_MAX_GAP_S)) {
        return atd_ctx_error(ctx, ATD_ERR_INVALID, "atd_backward_run: step %g s: allowed 0 "
                             "(the trace's intervals) or up to %g s", step_s,
                             ATD_CYCLE_MAX_GAP_S);
    }
    out->n_gears = s->gearbox.n_gears;
    out->fuel_density_kg_L = s->engine.fuel_density_kg_L;
    out->n_spans = 1 + c->n_phases;
    strcpy(out->span[0].name, "cycle");
    out->span[0].start_s = c->t_s[0];
    out->span[0].end_s = c->t_s[c->n - 1];
    for (size_t k = 0; k < c->n_phases; k++) {
        atd_cycle_span *p = &out->span[1 + k];
        memcpy(p->name, c->phase[k].name, sizeof p->name);
        p->start_s = c->phase[k].start_s;
        p->end_s = c->phase[k].end_s;
    }
    bw_state st = {.gear = 1, .t_gear = c->t_s[0], .w_p_prev = s->engine.idle_speed_rad_s,
                   .t_prev = -INFINITY};
    for (size_t i = 0; i + 1 < c->n; i++) {
        double ta = c->t_s[i], tb = c->t_s[i + 1], va = c->v_m_s[i], vb = c->v_m_s[i + 1];
        double ga = c->grade != NULL ? c->grade[i] : 0.0;
        double gbv = c->grade != NULL ? c->grade[i + 1] : 0.0;
        size_t n = step_s > 0.0 ? (size_t)ceil((tb - ta) / step_s - 1e-9) : 1;
        n = n > 0 ? n : 1;
        for (size_t k = 0; k < n; k++) {
            double f0 = (double)k / (double)n, f1 = (double)(k + 1) / (double)n;
            double t0 = k == 0 ? ta : ta + f0 * (tb - ta);
            double t1 = k + 1 == n ? tb : ta + f1 * (tb - ta);
            double v0 = k == 0 ? va : va + f0 * (vb - va);
            double v1 = k + 1 == n ? vb : va + f1 * (vb - va);
            double fm = 0.5 * (f0 + f1);
            atd_backward_row rw;
            step(m, s, &st, t0, t1, v0, v1, ga + fm * (gbv - ga), out, &rw);
            out->steps++;
            if (row != NULL && row(user, &rw) != 0) {
                return atd_ctx_error(ctx, ATD_ERR_INTERRUPTED, "backward run of %s stopped at "
                                     "%g s", c->name, t1);
            }
        }
    }
    atd_backward_energy *e = &out->energy;
    e->residual_J = e->engine_J - (e->wheel_J + e->gearbox_J + e->converter_J + e->brake_J +
                                   e->shaft_kinetic_J + e->accessory_J + e->oil_pump_J);
    for (size_t k = 0; k < out->n_spans; k++) {
        span_finish(&out->span[k], out->fuel_density_kg_L);
    }
    return ATD_OK;
}
