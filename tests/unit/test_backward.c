/* The quasi-static backward-facing cycle mode (atdrive/backward.h, docs/cycle.md): its wheel
 * work equals the road-load, grade and inertia work computed independently from the trace,
 * to round-off; its energy balance closes where the engine never reaches full load; its fuel
 * is the sum of its rows; a run repeated is identical; the converter's steady torques scale with
 * the pump speed squared (what its table rests on); and on every shipped (hot) cycle its
 * fuel agrees with the forward run's within the stated tolerance, the difference lying
 * between zero and the forward driver's cycle-energy deficit (its energy rating), with the
 * losses of a real car too; and the coasting selector built on its wheel torque. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "atdrive/atdrive.h"
#include "atdrive/backward.h"
#include "test_util.h"

#define CYCLES ATD_SOURCE_DIR "/cycles/"

/* Forward and backward fuel agree within this share on every shipped cycle (docs/cycle.md
 * section 3: the forward driver drives up to 3.5 % less cycle energy than the trace,
 * rounding its corners, and the converter's transients and the driver's error add a few
 * tenths of a per cent). */
#define FUEL_TOLERANCE 0.03

static atd_scenario *scenario(atd_ctx *ctx, const atd_cycle *c)
{
    atd_scenario *s = atd_scenario_create(ctx, ATD_SCENARIO_DRIVELINE);
    if (s != NULL && (atd_cycle_apply(ctx, c, s) != ATD_OK ||
                      atd_scenario_validate(ctx, s) != ATD_OK)) {
        fprintf(stderr, "%s: %s\n", c->name, atd_ctx_message(ctx));
        atd_scenario_destroy(s);
        return NULL;
    }
    if (s != NULL) {
        s->output_interval_s = 0.1;
    }
    return s;
}

/* Work at the wheels from the trace, term by term, by formulas of our own: the kinetic
 * energy's change; rolling resistance times the trace's distance; the drag's integral by
 * Simpson's rule per interval (exact for the cubic of a linear speed); gravity times the
 * distance on a constant grade. */
static double trace_work(const atd_cycle *c, const atd_vehicle_params *vp, double grade)
{
    double r = vp->tyre_radius_m, mg = vp->mass_kg * vp->gravity_m_s2;
    double m_eq = vp->mass_kg + vp->wheel_inertia_kg_m2 / (r * r);
    double v0 = c->v_m_s[0], v1 = c->v_m_s[c->n - 1];
    double kin = 0.5 * m_eq * (v1 * v1 - v0 * v0);
    double dist = atd_cycle_distance(c, c->t_s[c->n - 1]);
    double aero = 0.0;
    for (size_t i = 0; i + 1 < c->n; i++) {
        double a = c->v_m_s[i], b = c->v_m_s[i + 1], m = 0.5 * (a + b);
        aero += (c->t_s[i + 1] - c->t_s[i]) / 6.0 * (a * a * a + 4.0 * m * m * m + b * b * b);
    }
    aero *= 0.5 * vp->air_density_kg_m3 * vp->drag_coeff * vp->frontal_area_m2;
    return kin + mg * vp->rolling_resistance_coeff * dist + aero +
           mg * sin(atan(grade)) * dist;
}

typedef struct sum_rows {
    double fuel_kg, brake_J, t_end;
    size_t n;
    int bad;
} sum_rows;

static int add_row(void *user, const atd_backward_row *w)
{
    sum_rows *s = user;
    s->fuel_kg += w->fuel_rate_kg_s * (w->t1_s - w->t0_s);
    s->brake_J += w->brake_J;
    s->bad |= w->t0_s != s->t_end && s->n > 0;
    s->bad |= w->gear < 1 || !(w->engine_speed_rad_s > 0.0) || fabs(w->fuel_kg - s->fuel_kg) >
                                                                 1e-12 * s->fuel_kg + 1e-18;
    s->t_end = w->t1_s;
    s->n++;
    return 0;
}

static void test_cycle(atd_ctx *ctx, const char *file)
{
    atd_cycle *c = atd_cycle_load(ctx, file);
    ATD_CHECK(c != NULL);
    atd_scenario *s = c != NULL ? scenario(ctx, c) : NULL;
    ATD_CHECK(s != NULL);
    atd_backward_map *m = s != NULL ? atd_backward_map_create(ctx, s) : NULL;
    ATD_CHECK(m != NULL);
    atd_backward_result *b = calloc(2, sizeof *b);
    atd_cycle_result *f = calloc(1, sizeof *f);
    if (m == NULL || b == NULL || f == NULL) {
        goto done;
    }
    sum_rows rows = {0};
    ATD_CHECK_STATUS(atd_backward_run(ctx, m, c, s, 0.0, add_row, &rows, &b[0]), ATD_OK);
    ATD_CHECK_STATUS(atd_backward_run(ctx, m, c, s, 0.0, NULL, NULL, &b[1]), ATD_OK);
    /* Repeated: identical, bit for bit (the rows' callback changes nothing). */
    ATD_CHECK(b[0].span[0].fuel_kg == b[1].span[0].fuel_kg);
    ATD_CHECK(b[0].energy.engine_J == b[1].energy.engine_J);
    ATD_CHECK(b[0].energy.brake_J == b[1].energy.brake_J);
    ATD_CHECK(b[0].time_locked_s == b[1].time_locked_s && b[0].shifts == b[1].shifts);
    for (size_t k = 0; k < b[0].n_spans; k++) {
        ATD_CHECK(b[0].span[k].fuel_kg == b[1].span[k].fuel_kg);
    }
    ATD_CHECK(!rows.bad);
    ATD_CHECK(rows.n == b[0].steps && rows.n == c->n - 1);
    ATD_CHECK_CLOSE(rows.fuel_kg, b[0].span[0].fuel_kg, 1e-12, 0.0);
    ATD_CHECK_CLOSE(rows.brake_J, b[0].energy.brake_J, 1e-12, 0.0);
    const atd_backward_energy *e = &b[0].energy;
    /* The wheel work is the trace's, to round-off. */
    double w = trace_work(c, &s->vehicle, 0.0);
    ATD_CHECK_CLOSE(e->wheel_J, w, 1e-12, 1e-6);
    ATD_CHECK_CLOSE(e->kinetic_J, 0.0, 0.0, 1e-6); /* every shipped cycle ends at rest */
    /* The distance is the trace's; the times in gear add up to the duration. */
    ATD_CHECK_CLOSE(b[0].span[0].distance_m, atd_cycle_distance(c, c->t_s[c->n - 1]), 1e-12,
                    0.0);
    double tg = 0.0;
    for (int g = 0; g <= b[0].n_gears; g++) {
        tg += b[0].time_in_gear_s[g];
    }
    ATD_CHECK_CLOSE(tg, atd_cycle_duration(c), 1e-12, 0.0);
    /* Phases add up to the cycle. */
    if (b[0].n_spans > 1) {
        double pf = 0.0;
        for (size_t k = 1; k < b[0].n_spans; k++) {
            pf += b[0].span[k].fuel_kg;
        }
        ATD_CHECK_CLOSE(pf, b[0].span[0].fuel_kg, 1e-9, 0.0);
    }
    /* The energy balance closes, but for the work the engine could not give at full load. */
    if (b[0].time_full_load_s == 0.0) {
        ATD_CHECK_CLOSE(e->residual_J, 0.0, 0.0, 1e-9 * e->engine_J);
    } else {
        ATD_CHECK(e->residual_J < 0.0);
    }
    /* Finer steps over the same linear trace: the same wheel work, fuel within 1 %. */
    ATD_CHECK_STATUS(atd_backward_run(ctx, m, c, s, 0.1, NULL, NULL, &b[1]), ATD_OK);
    ATD_CHECK(b[1].steps >= 10 * (c->n - 1));
    ATD_CHECK_CLOSE(b[1].energy.wheel_J, w, 1e-12, 1e-6);
    ATD_CHECK_CLOSE(b[1].span[0].fuel_kg, b[0].span[0].fuel_kg, 0.01, 0.0);
    /* Forward against backward. */
    int rc = atd_cycle_run(ctx, c, s, NULL, NULL, f);
    ATD_CHECK_STATUS(rc, ATD_OK);
    if (rc == ATD_OK) {
        double ff = f->span[0].fuel_kg, bf = b[0].span[0].fuel_kg;
        double d = bf / ff - 1.0, er = f->span[0].quality.er_pct / 100.0;
        printf("%-8s forward %.4f kg (%.3f L/100 km), backward %.4f kg (%.3f L/100 km): "
               "%+.2f %%; forward ER %+.2f %%; locked %.0f / %.0f s\n", c->name, ff,
               f->span[0].l_per_100km, bf, b[0].span[0].l_per_100km, 100.0 * d, 100.0 * er,
               f->time_locked_s, b[0].time_locked_s);
        ATD_CHECK(fabs(d) <= FUEL_TOLERANCE);
        /* The backward run drives the whole cycle energy, the forward (1 + ER) of it: the
         * difference lies between zero and that deficit, within the converter's and the
         * shifts' half a per cent. */
        ATD_CHECK(d >= -0.005 && d <= -er + 0.005);
        /* The same schedule gives the same time in each gear within 5 % of the cycle, but on
         * NEDC, whose cruises at 15 and 50 km/h lie exactly on the upshift speeds 1-2 and 3-4:
         * the trace is there and shifts up, the forward car a few hundredths of a km/h below
         * it stays. */
        for (int g = 1; g <= b[0].n_gears && strcmp(c->name, "nedc") != 0; g++) {
            ATD_CHECK_CLOSE(b[0].time_in_gear_s[g], f->time_in_gear_s[g], 0.0,
                            0.05 * atd_cycle_duration(c));
        }
    }
done:
    free(b);
    free(f);
    atd_backward_map_destroy(m);
    atd_scenario_destroy(s);
    atd_cycle_destroy(c);
}

/* A climb on a constant grade: the potential energy is m g sin(atan(grade)) times the
 * distance, exactly; bad arguments get a message. */
static void test_grade_and_errors(atd_ctx *ctx)
{
    atd_cycle *c = atd_cycle_create(ctx, "climb", 5, 1);
    ATD_CHECK(c != NULL);
    if (c == NULL) {
        return;
    }
    static const double t[] = {0, 5, 20, 30, 40}, v[] = {0, 0, 15, 15, 0};
    for (size_t i = 0; i < 5; i++) {
        c->t_s[i] = t[i];
        c->v_m_s[i] = v[i];
        c->grade[i] = 0.05;
    }
    ATD_CHECK_STATUS(atd_cycle_validate(ctx, c), ATD_OK);
    atd_scenario *s = scenario(ctx, c);
    atd_backward_map *m = s != NULL ? atd_backward_map_create(ctx, s) : NULL;
    atd_backward_result *b = calloc(1, sizeof *b);
    if (m != NULL && b != NULL) {
        ATD_CHECK_STATUS(atd_backward_run(ctx, m, c, s, 0.25, NULL, NULL, b), ATD_OK);
        double dist = atd_cycle_distance(c, 40.0);
        double mg = s->vehicle.mass_kg * s->vehicle.gravity_m_s2;
        ATD_CHECK_CLOSE(b->energy.potential_J, mg * sin(atan(0.05)) * dist, 1e-12, 0.0);
        ATD_CHECK_CLOSE(b->energy.wheel_J, trace_work(c, &s->vehicle, 0.05), 1e-12, 1e-6);
        ATD_CHECK(b->span[0].fuel_kg > 0.0);
        ATD_CHECK_STATUS(atd_backward_run(ctx, m, c, s, -1.0, NULL, NULL, b), ATD_ERR_INVALID);
        ATD_CHECK(strstr(atd_ctx_message(ctx), "step -1 s") != NULL);
        ATD_CHECK_STATUS(atd_backward_run(ctx, m, NULL, s, 0.0, NULL, NULL, b), ATD_ERR_INVALID);
    }
    ATD_CHECK(m != NULL);
    /* The fuel map: zero below nothing, rising with torque at a speed. */
    if (m != NULL) {
        double full = 0.0, mot = 0.0;
        double f1 = atd_backward_fuel_rate(m, 2000.0 * 3.14159265358979 / 30.0, 50.0, &full, &mot);
        double f2 = atd_backward_fuel_rate(m, 2000.0 * 3.14159265358979 / 30.0, 100.0, NULL, NULL);
        ATD_CHECK(f1 > 0.0 && f2 > f1 && full > 100.0 && mot < 0.0);
    }
    ATD_CHECK(atd_backward_map_create(ctx, NULL) == NULL);
    free(b);
    atd_backward_map_destroy(m);
    atd_scenario_destroy(s);
    atd_cycle_destroy(c);
}

typedef struct loss_rows {
    const atd_scenario *s;
    double accessory_J, oil_pump_J;
} loss_rows;

/* The losses of each step from its engine speed, recomputed from the rows. */
static int add_losses(void *user, const atd_backward_row *w)
{
    loss_rows *l = user;
    double h = w->t1_s - w->t0_s, wp = w->engine_speed_rad_s;
    l->accessory_J += atd_engine_accessory_torque(&l->s->engine, wp) * wp * h;
    l->oil_pump_J += atd_gearbox_oil_pump_torque(&l->s->gearbox, wp) * wp * h;
    return 0;
}

/* The losses a real car has (params/real_car_losses.cfg: accessories and the oil pump) in
 * the backward mode as in the forward run: the fuel they cost agrees between the modes within
 * a tenth of the cost (UDDS: +10.7 % forward, +10.7 % backward), the two modes' fuel within
 * the tolerance, the energies are the rows' own and the balance still closes. */
static void test_losses(atd_ctx *ctx, const char *file)
{
    atd_cycle *c = atd_cycle_load(ctx, file);
    atd_scenario *s = c != NULL ? scenario(ctx, c) : NULL;
    atd_scenario *l = c != NULL ? scenario(ctx, c) : NULL;
    ATD_CHECK(s != NULL && l != NULL);
    atd_backward_result *b = calloc(2, sizeof *b);
    atd_cycle_result *f = calloc(2, sizeof *f);
    atd_backward_map *ms = NULL, *ml = NULL;
    if (s == NULL || l == NULL || b == NULL || f == NULL) {
        goto done;
    }
    ATD_CHECK_STATUS(atd_params_load_all(ctx, ATD_SOURCE_DIR "/params/real_car_losses.cfg", l),
                     ATD_OK);
    ATD_CHECK_STATUS(atd_scenario_validate(ctx, l), ATD_OK);
    ATD_CHECK(l->engine.accessory_electrical_power_W > 0.0 && l->gearbox.oil_pump_torque_Nm > 0.0);
    ms = atd_backward_map_create(ctx, s);
    ml = atd_backward_map_create(ctx, l);
    ATD_CHECK(ms != NULL && ml != NULL);
    if (ms == NULL || ml == NULL) {
        goto done;
    }
    loss_rows lr = {l, 0.0, 0.0};
    ATD_CHECK_STATUS(atd_backward_run(ctx, ms, c, s, 0.0, NULL, NULL, &b[0]), ATD_OK);
    ATD_CHECK_STATUS(atd_backward_run(ctx, ml, c, l, 0.0, add_losses, &lr, &b[1]), ATD_OK);
    ATD_CHECK(b[0].energy.accessory_J == 0.0 && b[0].energy.oil_pump_J == 0.0);
    ATD_CHECK(b[1].energy.accessory_J > 1e5 && b[1].energy.oil_pump_J > 1e5);
    ATD_CHECK_CLOSE(b[1].energy.accessory_J, lr.accessory_J, 1e-12, 0.0);
    ATD_CHECK_CLOSE(b[1].energy.oil_pump_J, lr.oil_pump_J, 1e-12, 0.0);
    if (b[1].time_full_load_s == 0.0) {
        ATD_CHECK_CLOSE(b[1].energy.residual_J, 0.0, 0.0, 1e-9 * b[1].energy.engine_J);
    }
    ATD_CHECK_STATUS(atd_cycle_run(ctx, c, s, NULL, NULL, &f[0]), ATD_OK);
    ATD_CHECK_STATUS(atd_cycle_run(ctx, c, l, NULL, NULL, &f[1]), ATD_OK);
    double fwd = f[1].span[0].fuel_kg / f[0].span[0].fuel_kg - 1.0;
    double bwd = b[1].span[0].fuel_kg / b[0].span[0].fuel_kg - 1.0;
    printf("%-8s with the losses: forward %+.2f %%, backward %+.2f %% fuel; backward against "
           "forward %+.2f %%\n", c->name, 100.0 * fwd, 100.0 * bwd,
           100.0 * (b[1].span[0].fuel_kg / f[1].span[0].fuel_kg - 1.0));
    ATD_CHECK(fwd > 0.02 && bwd > 0.02);
    ATD_CHECK_CLOSE(bwd, fwd, 0.1, 0.0);
    ATD_CHECK(fabs(b[1].span[0].fuel_kg / f[1].span[0].fuel_kg - 1.0) <= FUEL_TOLERANCE);
done:
    free(b);
    free(f);
    atd_backward_map_destroy(ms);
    atd_backward_map_destroy(ml);
    atd_scenario_destroy(s);
    atd_scenario_destroy(l);
    atd_cycle_destroy(c);
}

/* Coasting in neutral (atd_cycle_coast_selector): N exactly over the intervals in which the
 * trace needs a negative wheel torque from the minimum speed on: a deceleration of 0.05 m/s²
 * at 20 m/s is slower than the rolling resistance alone (0.118 m/s²) and stays in D; one of
 * 2.25 m/s² goes to N; one of 1.17 m/s² below the minimum speed stays in D. The run follows
 * the trace as well as in Drive (0.7 s outside the EPA band at the corners of this trace)
 * and spends the N interval in neutral. */
static void test_coast_selector(atd_ctx *ctx)
{
    static const double t[] = {0, 15, 40, 50, 70, 78, 90, 100, 103, 115};
    static const double v[] = {0, 20, 20, 19.5, 19.5, 1.5, 1.5, 4.0, 0.5, 0.5};
    size_t n = sizeof t / sizeof t[0];
    atd_cycle *c = atd_cycle_create(ctx, "coast", n, 0);
    ATD_CHECK(c != NULL);
    if (c == NULL) {
        return;
    }
    for (size_t i = 0; i < n; i++) {
        c->t_s[i] = t[i];
        c->v_m_s[i] = v[i];
    }
    atd_scenario *s = scenario(ctx, c);
    atd_profile p = {0, NULL, NULL};
    if (s != NULL) {
        ATD_CHECK_STATUS(atd_cycle_coast_selector(ctx, c, s, 5.0, &p), ATD_OK);
        /* D from 0; N over [70, 78] (19.5 to 1.5 m/s in 8 s, from a mean of 10.5 m/s); the
         * stop at 100 s (4 to 0.5 m/s in 3 s) lies below 5 m/s: D. */
        static const double pt[] = {0, 70, 70, 78, 78};
        static const double pv[] = {ATD_SELECTOR_DRIVE, ATD_SELECTOR_DRIVE, ATD_SELECTOR_NEUTRAL,
                                    ATD_SELECTOR_NEUTRAL, ATD_SELECTOR_DRIVE};
        ATD_CHECK(p.n == 5);
        for (size_t i = 0; i < 5 && i < p.n; i++) {
            ATD_CHECK(p.t_s[i] == pt[i] && p.value[i] == pv[i]);
        }
        /* From 0 m/s the last stop goes to N too. */
        ATD_CHECK_STATUS(atd_cycle_coast_selector(ctx, c, s, 0.0, &p), ATD_OK);
        ATD_CHECK(p.n == 9 && p.t_s[5] == 100.0 && p.value[6] == ATD_SELECTOR_NEUTRAL &&
                  p.t_s[7] == 103.0 && p.value[8] == ATD_SELECTOR_DRIVE);
        /* The scenario with it is valid and runs (the driver brakes in N), and a bad speed
         * gets its range. */
        atd_profile_free(&s->driveline.selector);
        ATD_CHECK_STATUS(atd_cycle_coast_selector(ctx, c, s, 5.0, &s->driveline.selector),
                         ATD_OK);
        ATD_CHECK_STATUS(atd_scenario_validate(ctx, s), ATD_OK);
        atd_cycle_result *r = calloc(1, sizeof *r);
        if (r != NULL) {
            ATD_CHECK_STATUS(atd_cycle_run(ctx, c, s, NULL, NULL, r), ATD_OK);
            ATD_CHECK_CLOSE(r->time_in_gear_s[0], 8.0, 0.0, 1e-9);
            ATD_CHECK(r->span[0].quality.time_outside_s <= 1.0); /* 0.7 s, as in Drive */
            free(r);
        }
        ATD_CHECK_STATUS(atd_cycle_coast_selector(ctx, c, s, -1.0, &p), ATD_ERR_RANGE);
        ATD_CHECK(strstr(atd_ctx_message(ctx), "allowed [0, 100] m/s") != NULL);
    }
    atd_profile_free(&p);
    atd_scenario_destroy(s);
    atd_cycle_destroy(c);
}

/* What the converter table rests on: at a given speed ratio the steady torques scale with
 * the pump speed squared. */
static void test_similarity(atd_ctx *ctx)
{
    atd_converter_params p;
    atd_converter_params_default(&p);
    atd_converter tc;
    ATD_CHECK_STATUS(atd_converter_init(ctx, &tc, &p), ATD_OK);
    static const double sr[] = {0.0, 0.2, 0.5, 0.8, 0.95, 1.05, 1.5, 2.5};
    for (size_t i = 0; i < sizeof sr / sizeof sr[0]; i++) {
        atd_converter_steady_point a, b;
        ATD_CHECK_STATUS(atd_converter_steady(&tc, 100.0, sr[i] * 100.0, &a), ATD_OK);
        ATD_CHECK_STATUS(atd_converter_steady(&tc, 450.0, sr[i] * 450.0, &b), ATD_OK);
        double k = 4.5 * 4.5;
        ATD_CHECK_CLOSE(b.pump_torque_Nm, k * a.pump_torque_Nm, 1e-9, 1e-9);
        ATD_CHECK_CLOSE(b.turbine_torque_Nm, k * a.turbine_torque_Nm, 1e-9, 1e-9);
    }
}

int main(void)
{
    atd_ctx *ctx = atd_ctx_create();
    test_similarity(ctx);
    static const char *const files[] = {CYCLES "udds.csv", CYCLES "hwfet.csv", CYCLES "us06.csv",
                                        CYCLES "wltc_3b.csv", CYCLES "nedc_kmh.txt"};
    for (size_t k = 0; k < sizeof files / sizeof files[0]; k++) {
        test_cycle(ctx, files[k]);
    }
    test_grade_and_errors(ctx);
    test_coast_selector(ctx);
    test_losses(ctx, CYCLES "udds.csv");
    test_losses(ctx, CYCLES "hwfet.csv");
    atd_ctx_destroy(ctx);
    ATD_TEST_END();
}
