/* The automatic driveline's events (driveline.c has the model): the indicators of the
 * converter, the engine and the shift schedule, the time events, and the event update, the
 * rules of the selector, the shift schedule, the lock-up clutch and the vehicle at rest
 * iterated until no mode changes (model.md section 4). */
#include <float.h>
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "atdrive/status.h"
#include "model/driveline_internal.h"
#include "model/rules.h"

double dl_next_time_event(void *self, double t)
{
    driveline *d = self;
    const atd_driveline_def *dd = &d->s.driveline;
    double te = INFINITY;
    if (!d->host.host_inputs) {
        /* The profiles' breakpoints while they are the inputs; the host times its own. With
         * a driver the throttle and brake profiles are not used. */
        if (!d->has_driver) {
            te = atd_profile_next_break(&dd->throttle_deg, t);
            te = fmin(te, atd_profile_next_break(&dd->brake_Nm, t));
        }
        te = fmin(te, atd_profile_next_break(&dd->selector, t));
    }
    if (d->has_grade && !dd->grade_over_distance) {
        /* A step of the grade over time is a jump of the gravity force; its kinks need no
         * event. */
        te = fmin(te, atd_profile_next_step(&dd->grade, t));
    }
    double lock_due = d->t_gear + d->s.lockup.engage_delay_s;
    if (!d->commanded && dl_lockup_allowed(d) && lock_due > t) {
        te = fmin(te, lock_due);
    }
    if (d->commanded && d->t_command + d->s.lockup.ramp_time_s > t) {
        te = fmin(te, d->t_command + d->s.lockup.ramp_time_s);
    }
    double dwell_end = d->t_gear + d->s.gearbox.min_time_in_gear_s;
    if (d->s.gearbox.min_time_in_gear_s > 0.0 && dwell_end > t) {
        te = fmin(te, dwell_end);
    }
    return te;
}

/* Changes the ratio, engages a gear from neutral or goes to neutral. The lock-up clutch is
 * released first. Engaging a ratio is a plastic impact through the new gear constraint
 * (atd_mech_engage): the shift clutches bring turbine and output to the new ratio at once,
 * keeping the generalized momentum of the motions the constraints leave free, so the turbine's
 * angular momentum goes to (an upshift) or comes from (a downshift, an engagement from neutral)
 * the vehicle, and the kinetic energy this takes, >= 0, is booked as shift energy. (Resetting
 * the turbine speed alone, with the wheel speed unchanged, would not conserve momentum and
 * would create energy whenever the turbine has to speed up.) The engine is not part of the
 * impact: with the lock-up released it is coupled to the turbine only through the fluid. */
static int change_gear(driveline *d, double t, double *v, int gear, int drive)
{
    if (d->mech.lock != ATD_LOCK_OPEN) {
        d->mech.lock = ATD_LOCK_OPEN;
        d->mech.active[ATD_CON_LOCK] = 0;
    }
    d->commanded = 0;
    d->gear = gear;
    d->drive = drive;
    d->t_gear = t;
    if (!drive) {
        return dl_apply_gear(d) != 0 ? -1 : 1;
    }
    dl_set_gear_constants(d);
    if (atd_mech_engage(&d->mech, ATD_CON_GEAR, v, -1, &d->shift_loss_J) != 0) {
        return -1;
    }
    /* The turbine exactly at G w_w (and every other dependent speed exact). */
    atd_mech_physical(&d->mech, v, v);
    return 1;
}

/* Gear for vehicle speed `speed` and throttle `th` when engaging from neutral: the highest
 * whose upshift line has been passed. */
static int gear_for_speed(const driveline *d, double speed, double th)
{
    int g = 1;
    while (g < d->s.gearbox.n_gears &&
           speed >= atd_gearbox_shift_speed(&d->s.gearbox, ATD_LINE_UP, g, th)) {
        g++;
    }
    return g;
}

/* The lock-up command the schedule wants at speed and throttle th (model.md section 4): the
 * paper's, in every gear from lockup_min_gear on engage_delay_s after entering it, and with a
 * lock-up schedule and release on tip-out their lines, each with its hysteresis. */
static int want_lockup(const driveline *d, double t, double speed, double th)
{
    const atd_gearbox_params *gb = &d->s.gearbox;
    if (!dl_lockup_allowed(d)) {
        return 0;
    }
    if (!d->commanded) {
        return t >= d->t_gear + d->s.lockup.engage_delay_s &&
               (gb->n_lockup_throttle == 0 ||
                atd_rule_lockup_engages(speed,
                                        atd_gearbox_lockup_speed(gb, ATD_LINE_UP, d->gear, th))) &&
               (!gb->lockup_release_on_tipout ||
                atd_rule_tipin(th, gb->lockup_tipin_throttle_deg));
    }
    return !(gb->n_lockup_throttle > 0 &&
             atd_rule_lockup_releases(speed,
                                      atd_gearbox_lockup_speed(gb, ATD_LINE_DOWN, d->gear, th))) &&
           !(gb->lockup_release_on_tipout && atd_rule_tipout(th, gb->lockup_tipout_throttle_deg));
}

/* The driveline's own rules, one pass, in the order of model.md section 7: selector, shift
 * schedule, lock-up command; then (after the converter rules) gearbox power flow, wheel hold
 * and engine modes. th: the throttle at (t, v). */
int dl_input_rules(driveline *d, double t, double *v, double th)
{
    /* The selector: "D" 1, "N" 0, "R" -1, "n" 10 + n (drive, at most gear n). */
    double pos = dl_selector_input(d, t);
    int want_drive = pos >= 0.5 || pos <= -0.5;
    int want_reverse = pos <= -0.5;
    const atd_gearbox_params *gb = &d->s.gearbox;
    d->max_gear = pos >= 10.5 && pos - 10.0 < (double)gb->n_gears ? (int)(pos - 10.0 + 0.5)
                                                                   : gb->n_gears;
    d->selector_pos = pos;
    double speed = d->s.vehicle.tyre_radius_m * v[ATD_V_W];
    if (want_drive != d->drive || want_reverse != d->reverse) {
        d->flags.change = !want_drive     ? "the selector goes to neutral"
                          : want_reverse ? "the selector engages reverse"
                                         : "the selector engages drive";
        int to = d->gear;
        if (want_drive && !want_reverse) {
            /* The schedule's gear, at most the selector's limit, but no lower than the
             * limit's over-rev protection allows. */
            int sched = gear_for_speed(d, speed, th);
            to = sched < d->max_gear ? sched : d->max_gear;
            while (to < sched &&
                   speed > d->s.vehicle.tyre_radius_m * atd_gearbox_limit_wheel_speed(gb, to)) {
                to++;
            }
        } else if (want_reverse) {
            to = 1;
        }
        d->reverse = want_reverse;
        return change_gear(d, t, v, to, want_drive);
    }
    if (d->drive && !d->reverse && t - d->t_gear >= gb->min_time_in_gear_s) {
        int kickdown = 0;
        int to = atd_gearbox_schedule_step(gb, d->s.vehicle.tyre_radius_m, d->gear, speed, th,
                                           v[ATD_V_P], d->max_gear, &kickdown);
        if (to != d->gear) {
            d->flags.change = to > d->gear          ? "an upshift"
                              : kickdown            ? "a kickdown"
                              : d->gear > d->max_gear ? "a downshift to the selector's gear limit"
                                                    : "a downshift";
            return change_gear(d, t, v, to, 1);
        }
    }
    int want_lock = want_lockup(d, t, speed, th);
    if (want_lock && !d->commanded) {
        d->commanded = 1;
        d->t_command = t;
        d->flags.change = "the lock-up clutch is commanded";
        return 1;
    }
    if (!want_lock && d->commanded) {
        d->commanded = 0;
        d->flags.change = "the lock-up command is withdrawn";
        return 1;
    }
    return 0;
}

/* The rules after the converter's, on the evaluation e at (t, v) in the current modes (its
 * inputs are those at t). */
static int dl_late_rules(driveline *d, double *v, double *x_eng, int wheel_zero,
                         const dl_eval *e)
{
    if (d->mech.active[ATD_CON_GEAR]) {
        /* Driving while the gearbox reaction with the driving efficiency is >= 0, coasting
         * while it is < 0: the same quantity, with the same sign whatever the direction it is
         * evaluated in, decides both ways, so the rule cannot flip back and forth at
         * T_gb = 0 (evaluated in each direction's own equations, round-off gave the two
         * directions opposite signs there). */
        int want = atd_rule_power_direction(atd_mech_gear_drive_reaction(&d->mech, e->F));
        if (want != d->power_dir) {
            d->power_dir = want;
            d->flags.change = want > 0 ? "the gearbox power flow turns to driving"
                                       : "the gearbox power flow turns to coasting";
            return dl_apply_gear(d) != 0 ? -1 : 1;
        }
    }
    if (d->mech.active[ATD_CON_WHEEL]) {
        double hold = e->lambda[ATD_CON_WHEEL];
        if (atd_rule_hold_releases(hold, dl_hold_capacity(d, e->brake_cmd_Nm))) {
            d->wheel_dir = atd_rule_release_direction(hold);
            d->mech.active[ATD_CON_WHEEL] = 0;
            d->flags.change = "the vehicle is released from standstill";
            return atd_mech_factor(&d->mech) != 0 ? -1 : 1;
        }
    } else if (atd_rule_hold_engages(wheel_zero, d->wheel_dir, v[ATD_V_W], e->dv[ATD_V_W])) {
        if (atd_mech_engage(&d->mech, ATD_CON_WHEEL, v, ATD_V_W, &d->event_loss_J) != 0) {
            return -1;
        }
        d->flags.change = "the vehicle comes to rest and is held";
        return 1; /* the next pass puts the dependent speeds into their exact form */
    }
    atd_engine_modes before = d->em;
    int c = atd_engine_update_modes(&d->eng, &d->em, e->throttle_deg, v[ATD_V_P], x_eng);
    if (c > 0) {
        d->flags.change = atd_engine_describe_change(&before, &d->em);
    }
    return c;
}

void dl_describe(void *self, char *buf, size_t len)
{
    driveline *d = self;
    static const char *const lock_names[] = {"open", "slipping", "locked"};
    snprintf(buf, len,
             "%s gear %d (%s), stator %s, flow %s, lock-up %s, vehicle %s, fuel cut %d, "
             "rev limiter %d, idle control mode %d",
             !d->drive ? "neutral" : d->reverse ? "reverse" : "drive", d->gear, d->power_dir > 0 ? "driving" : "coasting",
             d->table ? "none (table converter)" : d->mech.active[ATD_CON_STATOR] ? "held" : "free",
             d->table ? "none" : d->mech.active[ATD_CON_FLOW] ? "stuck"
             : d->mech.flow == ATD_FLOW_FORWARD ? "forward" : "reverse",
             lock_names[d->mech.lock], d->mech.active[ATD_CON_WHEEL] ? "held" : "moving",
             d->em.fuel_cut, d->em.rev_cut, (int)d->em.isc);
}

/* Passes of the rules allowed at one event instant, and how many changes a message lists. */
#define DL_MAX_PASSES 100
#define DL_RECENT_CHANGES 6

int dl_event_update(void *self, double t, double *x, const int *roots)
{
    driveline *d = self;
    double v[ATD_V_MAX];
    atd_mech_physical(&d->mech, x, v);
    if (t != d->t_last_event) {
        d->flags.stuck_from = 0;
        d->t_last_event = t;
    }
    atd_cpl_flags_from_roots(&d->mech, roots, &d->flags);
    int wheel_zero = roots != NULL && roots[DG_WHEEL_A] && !d->mech.active[ATD_CON_WHEEL];
    dl_solve_ctx sc = {.d = d, .x_eng = x + DX_ENG, .aux = aux_of(d, x)};
    const dl_memo *mm = dl_memo_find(d, t, x);
    if (mm != NULL) {
        /* The solver's last evaluation was at this point in the modes the update starts
         * from (the indicators that found the event, or the row before it): it serves the
         * first solve whole, and its engine part the later ones while that still holds. */
        sc.e = mm->e;
        sc.whole_valid = 1;
        sc.engine_valid = 1;
        sc.t_eng = t;
        sc.wp_eng = mm->e.v[ATD_V_P];
        sc.throttle_eng = mm->e.throttle_deg;
        memcpy(sc.x_eng_at, x + DX_ENG, sizeof sc.x_eng_at);
        sc.em = d->em;
    }
    dl_memo_clear(d);
    /* The last changes, for the message when the rules do not settle. */
    const char *recent[DL_RECENT_CHANGES] = {0};
    int n_changes = 0;
    for (int iter = 0; iter < DL_MAX_PASSES; iter++) {
        d->flags.change = NULL;
        /* The speeds as the state vector will hold them: dependent coordinates exact (a
         * projection leaves them right to round-off only). */
        atd_mech_physical(&d->mech, v, v);
        sc.solved = 0;
        dl_eval ein;
        dl_inputs_at(d, t, v, sc.aux, &ein);
        int c = dl_input_rules(d, t, v, ein.throttle_deg);
        if (c == 0) {
            double cap = dl_capacity(d, t);
            c = atd_cpl_rules(&d->tc, &d->mech, t, v, d->commanded, cap,
                              cap * d->s.lockup.static_factor, &d->flags, dl_solve, &sc,
                              &d->event_loss_J);
        }
        sc.whole_valid = 0;
        if (c == 0) {
            /* The converter rules changed nothing, so their solve (they begin with one) holds
             * for the modes and speeds as they are. */
            c = sc.solved ? dl_late_rules(d, v, x + DX_ENG, wheel_zero, &sc.e) : -2;
            wheel_zero = 0;
        }
        if (c == -2) {
            return atd_ctx_error(d->ctx, ATD_ERR_MODEL,
                                 "driveline: converter rules returned without a solve");
        }
        if (c < 0) {
            return atd_ctx_error(d->ctx, ATD_ERR_MODEL,
                                 "driveline: singular mode equations at t = %.9g s", t);
        }
        if (c == 0) {
            atd_mech_store(&d->mech, v, x);
            dl_memo_seed(d, t, x, &sc.e);
            return ATD_OK;
        }
        recent[n_changes++ % DL_RECENT_CHANGES] =
            d->flags.change != NULL ? d->flags.change : "an unnamed change";
    }
    char mode[256];
    dl_describe(d, mode, sizeof mode);
    return atd_unsettled_error(d->ctx, "driveline", t, DL_MAX_PASSES, recent, n_changes,
                               DL_RECENT_CHANGES, mode);
}
