/* Converter dynamometer rig (paper Fig. 3): a torque source on the pump shaft, an absorbing
 * dynamometer on the turbine shaft, the converter (model.md section 1) and the lock-up clutch
 * (section 2) between them.
 *
 * States x = [w_p, w_t, w_s, Q, E_in, E_dyno, E_fluid, E_slip]:
 *   M d[w_p w_t w_s Q]/dt = F + B lambda   (bordered mechanics, mech.h)
 *   F = [T_src(t) - tau_p - T_c,  T_dyno - tau_t + T_c,  -tau_s,  H - Delta p_L]
 *   dE_in/dt = T_src*w_p         work of the pump-side source
 *   dE_dyno/dt = -T_dyno*w_t     work absorbed by the dynamometer
 *   dE_fluid/dt = Q*Delta p_L    converter fluid loss
 *   dE_slip/dt = T_c*(w_p - w_t) lock-up clutch slip loss
 * Energy audit: E_in = Delta(1/2 v^T M v) + E_fluid + E_slip + E_dyno + event losses.
 *
 * The dynamometer applies the load torque L <= 0 while the turbine turns forward (-L while
 * it turns backward: it absorbs). With turbine_brake it holds the turbine at standstill: the
 * hold is a constraint whose reaction must stay within [L, -L]; beyond, the turbine breaks
 * away; it is held again when it comes back to 0.
 *
 * With the table converter (converter_model TABLE, model.md section 1b) the stator and the flow
 * are held for good (mech.h no_fluid) and the converter's forces on the pump and turbine rows
 * are the table's torques; with a lag these are two more states after RIG_NX, the lagged pump
 * and turbine torques. */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "atdrive/status.h"
#include "model/kind.h"
#include "model/coupling.h"
#include "model/rules.h"

enum { RX_E_IN = 4, RX_E_DYNO = 5, RX_E_FLUID = 6, RX_E_SLIP = 7, RIG_NX = 8, RX_LAG = 8,
       RIG_NX_MAX = 10 };
enum { RG_BRAKE_A = ATD_CPL_NG, RG_BRAKE_B, RG_TRIGGER, RIG_NG };

enum {
    RY_TIME, RY_WP, RY_WT, RY_WS, RY_Q, RY_TP, RY_TT, RY_TS, RY_TC, RY_SR, RY_TR, RY_EFF,
    RY_SHAFT_EFF, RY_STATOR_HELD, RY_FLOW_MODE, RY_LOCKUP_STATE, RY_SRC, RY_DYNO, RY_CAP,
    RY_TURBINE_HELD, RY_E_IN, RY_E_KIN, RY_E_FLUID, RY_E_SLIP, RY_E_DYNO, RY_RESIDUAL, RIG_NY
};

static const atd_var rig_outputs[RIG_NY] = {
    {"time_s", "s", "simulation time"},
    {"pump_speed_rad_s", "rad/s", "pump speed w_p"},
    {"turbine_speed_rad_s", "rad/s", "turbine speed w_t"},
    {"stator_speed_rad_s", "rad/s", "stator speed w_s"},
    {"flow_m3_s", "m3/s", "torus flow Q (> 0 forward)"},
    {"pump_torque_Nm", "N m", "converter torque on the pump side tau_p + rho S_p dQ/dt + T_c"},
    {"turbine_torque_Nm", "N m", "converter torque delivered to the turbine -tau_t - rho S_t dQ/dt + T_c"},
    {"stator_torque_Nm", "N m", "stator holding torque of the one-way clutch"},
    {"lockup_torque_Nm", "N m", "lock-up clutch torque from pump to turbine"},
    {"speed_ratio", "-", "SR = w_t/w_p"},
    {"torque_ratio", "-", "TR = turbine torque / pump torque (converter internal)"},
    {"efficiency", "-", "SR*TR (converter internal)"},
    {"shaft_efficiency", "-", "-T_dyno*w_t/(T_src*w_p) from the rig torques"},
    {"stator_held", "-", "1 held by the one-way clutch, 0 free"},
    {"flow_mode", "-", "1 forward, 0 stuck, -1 reverse"},
    {"lockup_state", "-", "0 open, 1 slipping, 2 locked"},
    {"source_torque_Nm", "N m", "pump-side dynamometer torque T_src"},
    {"dyno_torque_Nm", "N m", "turbine-side dynamometer torque T_dyno (reaction when held)"},
    {"lockup_capacity_Nm", "N m", "lock-up clutch kinetic capacity"},
    {"turbine_held", "-", "1 while the dynamometer holds the turbine"},
    {"input_work_J", "J", "work of the pump-side source since the start"},
    {"kinetic_energy_change_J", "J", "change of kinetic energy of rotors and torus fluid"},
    {"fluid_loss_J", "J", "converter fluid loss"},
    {"slip_loss_J", "J", "lock-up clutch slip loss (incl. engagement)"},
    {"dyno_work_J", "J", "work absorbed by the turbine-side dynamometer"},
    {"energy_residual_J", "J", "input work minus all terms"},
};

/* Inputs: the scenario's profiles rig.pump_torque and rig.lockup.command by default. */
enum { RU_PUMP_TORQUE, RU_LOCKUP_COMMAND, RIG_NU };

static const atd_var rig_inputs[RIG_NU] = {
    {"pump_torque_Nm", "N m", "torque of the pump-side source T_src"},
    {"lockup_command", "-",
     "lock-up command, 1 commanded, 0 released; read with the lock-up trigger \"command\""},
};
static const atd_input_info rig_input_info[RIG_NU] = {
    {-1.0e4, 1.0e4, 0},
    {ATD_LOCKUP_RELEASED, ATD_LOCKUP_COMMANDED, 1},
};

_Static_assert(RIG_NU <= ATD_MAX_INPUTS, "the rig's inputs fit atd_host_state");

static const char *const rig_state_names[RIG_NX_MAX] = {
    "pump_speed_rad_s", "turbine_speed_rad_s", "stator_speed_rad_s", "flow_m3_s",
    "input_work_J", "dyno_work_J", "fluid_loss_J", "slip_loss_J",
    "converter_pump_torque_Nm", "converter_turbine_torque_Nm"};

typedef struct rig {
    atd_ctx *ctx;
    atd_scenario s; /* copy; profiles deep-copied */
    atd_host_state host; /* inputs from the host, initialized */
    atd_converter tc;
    atd_mech mech;
    double x_nominal[RIG_NX_MAX];
    int table;             /* the table converter */
    int has_lag;           /* with a lag: its two torque states RX_LAG, RX_LAG + 1 */
    double lag_Nm[2];      /* those states at the point being evaluated (set from x by each
                            * entry point; constant within an event update) */
    double dlag_Nm_s[2];   /* their rates, from the last evaluation */
    /* Discrete state. */
    int turbine_dir;       /* +1 / -1 direction while turning */
    int commanded;         /* lock-up clutch commanded */
    double t_command;      /* when it was commanded [s] */
    double event_loss_J;   /* kinetic energy lost in velocity projections at events */
    double kinetic0_J;     /* kinetic energy at the start */
    double t_last_event;   /* for the per-instant flags */
    atd_cpl_flags flags;
    const char *indicator_names[RIG_NG]; /* the coupling's and the rig's */
    /* The last evaluation, for the solver's next call at the same point (the indicators at an
     * output time, then that row's outputs). Off inside an event update, whose passes change
     * the modes at one point. */
    int memo_valid, in_update;
    double memo_t, memo_v[ATD_V_Q + 1], memo_dv[ATD_V_MAX], memo_lambda[ATD_CON_COUNT];
    double memo_lag[2], memo_dlag[2];
    atd_converter_fluid memo_fl;
} rig;

/* The pump-side source torque at t: the host's, or the profile's. */
static double source_torque(const rig *r, double t)
{
    return r->host.host_inputs ? r->host.u[RU_PUMP_TORQUE]
                               : atd_profile_eval(&r->s.rig.pump_torque_Nm, t);
}

/* The lock-up command at t (trigger "command"): the host's, or the profile's. */
static double lockup_command(const rig *r, double t)
{
    return r->host.host_inputs ? r->host.u[RU_LOCKUP_COMMAND]
                               : atd_profile_eval(&r->s.rig.lockup_command, t);
}

static double rig_capacity(const rig *r, double t)
{
    return r->commanded ? atd_lockup_capacity(&r->s.lockup, t - r->t_command) : 0.0;
}

/* Dynamometer torque on the turbine while turning. */
static double dyno_torque(const rig *r)
{
    if (r->mech.active[ATD_CON_TURBINE]) {
        return 0.0; /* the reaction carries it */
    }
    double load = r->s.rig.turbine_load_Nm;
    return r->s.rig.turbine_brake ? load * (double)r->turbine_dir : load;
}

/* The table converter's forces (as the driveline's, driveline.c): the table's torques at the
 * speeds, or the lagged ones with their rates into dlag; the clutch's besides. */
static void rig_table_forces(const rig *r, const double *v, double clutch_Nm, double *F,
                             atd_converter_fluid *fl, double *dlag)
{
    double pump_Nm, turbine_Nm;
    atd_converter_table_eval(&r->s.converter_model.table, v[ATD_V_P], v[ATD_V_T], &pump_Nm,
                             &turbine_Nm);
    dlag[0] = dlag[1] = 0.0;
    if (r->has_lag) {
        double tau = r->s.converter_model.lag_s;
        dlag[0] = (pump_Nm - r->lag_Nm[0]) / tau;
        dlag[1] = (turbine_Nm - r->lag_Nm[1]) / tau;
        pump_Nm = r->lag_Nm[0];
        turbine_Nm = r->lag_Nm[1];
    }
    *fl = (atd_converter_fluid){.tau_p_Nm = pump_Nm, .tau_t_Nm = -turbine_Nm,
                                .loss_power_W = pump_Nm * v[ATD_V_P] - turbine_Nm * v[ATD_V_T]};
    F[ATD_V_P] = -pump_Nm - clutch_Nm;
    F[ATD_V_T] = turbine_Nm + clutch_Nm;
    F[ATD_V_S] = 0.0;
    F[ATD_V_Q] = 0.0;
}

static void rig_forces(const rig *r, double t, const double *v, double *F, atd_converter_fluid *fl,
                       double *dlag)
{
    double cap = rig_capacity(r, t);
    if (r->table) {
        rig_table_forces(r, v, atd_cpl_clutch_torque(&r->mech, cap), F, fl, dlag);
    } else {
        atd_cpl_forces(&r->tc, &r->mech, v, atd_cpl_clutch_torque(&r->mech, cap), F, fl);
    }
    F[ATD_V_P] += source_torque(r, t);
    F[ATD_V_T] += dyno_torque(r);
}

static int memo_holds(const rig *r, double t, const double *v)
{
    if (!r->memo_valid || r->in_update || t != r->memo_t) {
        return 0;
    }
    for (int i = 0; i <= ATD_V_Q; i++) {
        if (v[i] != r->memo_v[i]) {
            return 0;
        }
    }
    return !r->has_lag || (r->lag_Nm[0] == r->memo_lag[0] && r->lag_Nm[1] == r->memo_lag[1]);
}

/* The lag states of x as the point's (the table converter with a lag). */
static void rig_take_lag(rig *r, const double *x)
{
    if (r->has_lag) {
        r->lag_Nm[0] = x[RX_LAG];
        r->lag_Nm[1] = x[RX_LAG + 1];
    }
}

/* Accelerations dv and reactions lambda at physical v, and the fluid terms (fl may be NULL). */
static void rig_eval(rig *r, double t, const double *v, double *dv, double *lambda,
                     atd_converter_fluid *fl)
{
    if (!memo_holds(r, t, v)) {
        double F[ATD_V_MAX];
        rig_forces(r, t, v, F, &r->memo_fl, r->memo_dlag);
        atd_mech_solve(&r->mech, F, r->memo_dv, r->memo_lambda);
        r->memo_t = t;
        memcpy(r->memo_v, v, sizeof r->memo_v);
        memcpy(r->memo_lag, r->lag_Nm, sizeof r->memo_lag);
        r->memo_valid = !r->in_update;
    }
    memcpy(dv, r->memo_dv, sizeof r->memo_dv);
    memcpy(lambda, r->memo_lambda, sizeof r->memo_lambda);
    if (fl != NULL) {
        *fl = r->memo_fl;
    }
    memcpy(r->dlag_Nm_s, r->memo_dlag, sizeof r->dlag_Nm_s);
}

static int rig_solve(void *self, double t, const double *v, double *dv, double *lambda)
{
    rig_eval(self, t, v, dv, lambda, NULL);
    return 0;
}

static int rig_derivatives(void *self, double t, const double *x, double *dxdt)
{
    rig *r = self;
    double v[ATD_V_MAX], dv[ATD_V_MAX], lambda[ATD_CON_COUNT];
    atd_converter_fluid fl;
    atd_mech_physical(&r->mech, x, v);
    rig_take_lag(r, x);
    rig_eval(r, t, v, dv, lambda, &fl);
    for (int i = 0; i < 4; i++) {
        dxdt[i] = atd_mech_dependent(&r->mech, i) ? 0.0 : dv[i];
    }
    double src = source_torque(r, t);
    double cap = rig_capacity(r, t);
    dxdt[RX_E_IN] = src * v[ATD_V_P];
    dxdt[RX_E_DYNO] = -dyno_torque(r) * v[ATD_V_T];
    dxdt[RX_E_FLUID] = fl.loss_power_W;
    dxdt[RX_E_SLIP] = atd_cpl_clutch_torque(&r->mech, cap) * (v[ATD_V_P] - v[ATD_V_T]);
    if (r->has_lag) {
        dxdt[RX_LAG] = r->dlag_Nm_s[0];
        dxdt[RX_LAG + 1] = r->dlag_Nm_s[1];
    }
    return 0;
}

static int rig_indicators(void *self, double t, const double *x, double *g)
{
    rig *r = self;
    double v[ATD_V_MAX], dv[ATD_V_MAX], lambda[ATD_CON_COUNT];
    atd_mech_physical(&r->mech, x, v);
    rig_take_lag(r, x);
    rig_solve(r, t, v, dv, lambda);
    double cap = rig_capacity(r, t);
    atd_cpl_indicators(&r->tc, &r->mech, v, dv, lambda, cap * r->s.lockup.static_factor, g);
    double load = r->s.rig.turbine_load_Nm;
    if (!r->s.rig.turbine_brake) {
        g[RG_BRAKE_A] = g[RG_BRAKE_B] = 1.0;
    } else if (r->mech.active[ATD_CON_TURBINE]) {
        /* Held while the reaction stays within the dynamometer's capacity [L, -L]. */
        g[RG_BRAKE_A] = lambda[ATD_CON_TURBINE] - load;
        g[RG_BRAKE_B] = -load - lambda[ATD_CON_TURBINE];
    } else {
        g[RG_BRAKE_A] = atd_cpl_moving_indicator((double)r->turbine_dir * v[ATD_V_T]);
        g[RG_BRAKE_B] = 1.0;
    }
    if (r->s.rig.lockup_trigger == ATD_LOCKUP_AT_SPEED_RATIO && !r->commanded) {
        g[RG_TRIGGER] = r->s.rig.lockup_speed_ratio * v[ATD_V_P] - v[ATD_V_T];
    } else {
        g[RG_TRIGGER] = 1.0;
    }
    return 0;
}

static double rig_next_time_event(void *self, double t)
{
    rig *r = self;
    /* The profiles' breakpoints while they are the inputs; the host times its own. */
    int profiles = !r->host.host_inputs;
    double te = profiles ? atd_profile_next_break(&r->s.rig.pump_torque_Nm, t) : INFINITY;
    if (r->s.rig.lockup_trigger == ATD_LOCKUP_AT_TIME && !r->commanded &&
        r->s.rig.lockup_time_s > t) {
        te = fmin(te, r->s.rig.lockup_time_s);
    }
    if (r->s.rig.lockup_trigger == ATD_LOCKUP_BY_COMMAND && profiles) {
        te = fmin(te, atd_profile_next_break(&r->s.rig.lockup_command, t));
    }
    if (r->commanded) {
        double ramp_end = r->t_command + r->s.lockup.ramp_time_s;
        if (ramp_end > t) {
            te = fmin(te, ramp_end);
        }
    }
    return te;
}

/* The rig's own rules (turbine dynamometer, lock-up command), one pass. */
static int rig_own_rules(rig *r, double t, double *v, int brake_zero)
{
    double dv[ATD_V_MAX], lambda[ATD_CON_COUNT];
    rig_solve(r, t, v, dv, lambda);
    /* Lock-up command. A command profile engages and releases; the other triggers engage
     * once. */
    if (r->s.rig.lockup_trigger == ATD_LOCKUP_BY_COMMAND) {
        int want = lockup_command(r, t) == ATD_LOCKUP_COMMANDED;
        if (want != r->commanded) {
            r->commanded = want;
            r->t_command = t;
            r->flags.change = want ? "the lock-up clutch is commanded"
                                   : "the lock-up command is withdrawn";
            return 1;
        }
    } else if (!r->commanded) {
        int due = 0;
        if (r->s.rig.lockup_trigger == ATD_LOCKUP_AT_TIME) {
            due = t >= r->s.rig.lockup_time_s;
        } else if (r->s.rig.lockup_trigger == ATD_LOCKUP_AT_SPEED_RATIO) {
            due = v[ATD_V_P] > 0.0 && v[ATD_V_T] >= r->s.rig.lockup_speed_ratio * v[ATD_V_P];
        }
        if (due) {
            r->commanded = 1;
            r->t_command = t;
            r->flags.change = "the lock-up clutch is commanded";
            return 1;
        }
    }
    if (!r->s.rig.turbine_brake) {
        return 0;
    }
    double load = r->s.rig.turbine_load_Nm;
    if (r->mech.active[ATD_CON_TURBINE]) {
        /* The dynamometer holds the turbine while the holding torque fits its load. */
        double hold = lambda[ATD_CON_TURBINE];
        if (atd_rule_hold_releases(hold, -load)) {
            r->turbine_dir = atd_rule_release_direction(hold);
            r->flags.change = "the dynamometer releases the turbine";
            r->mech.active[ATD_CON_TURBINE] = 0;
            return atd_mech_factor(&r->mech) != 0 ? -1 : 1;
        }
    } else if (atd_rule_hold_engages(brake_zero, r->turbine_dir, v[ATD_V_T], dv[ATD_V_T])) {
        if (atd_mech_engage(&r->mech, ATD_CON_TURBINE, v, ATD_V_T, &r->event_loss_J) != 0) {
            return -1;
        }
        r->flags.change = "the dynamometer holds the turbine at rest";
        return 1;
    }
    return 0;
}

static void rig_describe(void *self, char *buf, size_t len)
{
    rig *r = self;
    static const char *const lock_names[] = {"open", "slipping", "locked"};
    snprintf(buf, len, "stator %s, flow %s, turbine %s, lock-up %s%s",
             r->table                         ? "none (table converter)"
             : r->mech.active[ATD_CON_STATOR] ? "held"
                                              : "free",
             r->table ? "none" : r->mech.active[ATD_CON_FLOW] ? "stuck"
             : r->mech.flow == ATD_FLOW_FORWARD ? "forward" : "reverse",
             r->mech.active[ATD_CON_TURBINE] ? "held" : "turning", lock_names[r->mech.lock],
             r->commanded ? " (commanded)" : "");
}

/* Passes of the rules allowed at one event instant, and how many changes a message lists. */
#define RIG_MAX_PASSES 64
#define RIG_RECENT_CHANGES 6

static int rig_update_passes(rig *r, double t, double *x, double *v, int brake_zero);

static int rig_event_update(void *self, double t, double *x, const int *roots)
{
    rig *r = self;
    double v[ATD_V_MAX];
    atd_mech_physical(&r->mech, x, v);
    if (t != r->t_last_event) {
        r->flags.stuck_from = 0;
        r->t_last_event = t;
    }
    atd_cpl_flags_from_roots(&r->mech, roots, &r->flags);
    int brake_zero = roots != NULL && roots[RG_BRAKE_A] && !r->mech.active[ATD_CON_TURBINE];
    rig_take_lag(r, x);
    r->memo_valid = 0;
    r->in_update = 1;
    int rc = rig_update_passes(r, t, x, v, brake_zero);
    r->in_update = 0;
    return rc;
}

static int rig_update_passes(rig *r, double t, double *x, double *v, int brake_zero)
{
    const char *recent[RIG_RECENT_CHANGES] = {0};
    int n_changes = 0;
    for (int iter = 0; iter < RIG_MAX_PASSES; iter++) {
        r->flags.change = NULL;
        double cap = rig_capacity(r, t);
        int c = atd_cpl_rules(&r->tc, &r->mech, t, v, r->commanded, cap,
                              cap * r->s.lockup.static_factor, &r->flags, rig_solve, r,
                              &r->event_loss_J);
        if (c == 0) {
            c = rig_own_rules(r, t, v, brake_zero);
            brake_zero = 0;
        }
        if (c < 0) {
            return atd_ctx_error(r->ctx, ATD_ERR_MODEL,
                                 "rig: singular mode equations at t = %.9g s", t);
        }
        if (c == 0) {
            atd_mech_store(&r->mech, v, x);
            return ATD_OK;
        }
        recent[n_changes++ % RIG_RECENT_CHANGES] =
            r->flags.change != NULL ? r->flags.change : "an unnamed change";
    }
    char mode[256];
    rig_describe(r, mode, sizeof mode);
    return atd_unsettled_error(r->ctx, "rig", t, RIG_MAX_PASSES, recent, n_changes,
                               RIG_RECENT_CHANGES, mode);
}

static int rig_audit(void *self, double t, const double *x, atd_energy_audit *a)
{
    rig *r = self;
    (void)t;
    double v[ATD_V_MAX];
    atd_mech_physical(&r->mech, x, v);
    double dke = atd_mech_kinetic_energy(&r->mech, v) - r->kinetic0_J;
    a->input_J = x[RX_E_IN];
    a->n_terms = 5;
    a->terms[0] = (atd_audit_term){"kinetic_energy_change_J", dke};
    a->terms[1] = (atd_audit_term){"fluid_loss_J", x[RX_E_FLUID]};
    a->terms[2] = (atd_audit_term){"slip_loss_J", x[RX_E_SLIP]};
    a->terms[3] = (atd_audit_term){"dyno_work_J", x[RX_E_DYNO]};
    a->terms[4] = (atd_audit_term){"event_loss_J", r->event_loss_J};
    atd_cpl_audit_finish(a);
    return 0;
}

static int rig_outputs_fn(void *self, double t, const double *x, double *y)
{
    rig *r = self;
    double v[ATD_V_MAX], dv[ATD_V_MAX], lambda[ATD_CON_COUNT];
    atd_converter_fluid fl;
    atd_mech_physical(&r->mech, x, v);
    rig_take_lag(r, x);
    rig_eval(r, t, v, dv, lambda, &fl);
    double cap = rig_capacity(r, t);
    atd_cpl_out co;
    atd_cpl_outputs(&r->tc, &r->mech, v, dv, lambda, &fl, cap, &co);
    double src = source_torque(r, t);
    double dyno = r->mech.active[ATD_CON_TURBINE] ? lambda[ATD_CON_TURBINE] : dyno_torque(r);
    double in_power = src * v[ATD_V_P];
    atd_energy_audit a;
    rig_audit(r, t, x, &a);
    y[RY_TIME] = t;
    y[RY_WP] = v[ATD_V_P];
    y[RY_WT] = v[ATD_V_T];
    y[RY_WS] = v[ATD_V_S];
    y[RY_Q] = v[ATD_V_Q];
    y[RY_TP] = co.pump_Nm;
    y[RY_TT] = co.turbine_Nm;
    y[RY_TS] = r->mech.active[ATD_CON_STATOR] ? lambda[ATD_CON_STATOR] : 0.0;
    y[RY_TC] = co.clutch_Nm;
    y[RY_SR] = co.speed_ratio;
    y[RY_TR] = co.torque_ratio;
    y[RY_EFF] = co.speed_ratio * co.torque_ratio;
    y[RY_SHAFT_EFF] = in_power != 0.0 ? -dyno * v[ATD_V_T] / in_power : NAN;
    y[RY_STATOR_HELD] = r->mech.active[ATD_CON_STATOR];
    /* The table converter has no flow: its flow mode is the direction of its pump torque. */
    y[RY_FLOW_MODE] = r->table ? (fl.tau_p_Nm > 0.0 ? 1.0 : fl.tau_p_Nm < 0.0 ? -1.0 : 0.0)
                      : r->mech.active[ATD_CON_FLOW] ? 0.0
                                                     : (double)r->mech.flow;
    y[RY_LOCKUP_STATE] = (double)r->mech.lock;
    y[RY_SRC] = src;
    y[RY_DYNO] = dyno;
    y[RY_CAP] = cap;
    y[RY_TURBINE_HELD] = r->mech.active[ATD_CON_TURBINE];
    y[RY_E_IN] = a.input_J;
    y[RY_E_KIN] = a.terms[0].value_J;
    y[RY_E_FLUID] = a.terms[1].value_J;
    y[RY_E_SLIP] = a.terms[2].value_J + a.terms[4].value_J;
    y[RY_E_DYNO] = a.terms[3].value_J;
    y[RY_RESIDUAL] = a.residual_J;
    return 0;
}

static int rig_initialize(void *self, double t0, double *x);

/* Host inputs: checked, then kept; a change drops the memo (it holds the old inputs'
 * evaluation). The lock-up command acts at the next event update (rig_own_rules). */
static int rig_set_inputs(void *self, double t, const double *u)
{
    rig *r = self;
    int rc = atd_inputs_check(r->ctx, "rig", rig_inputs, rig_input_info, RIG_NU, t, u);
    if (rc != ATD_OK) {
        return rc;
    }
    int same = r->host.host_inputs;
    for (int i = 0; i < RIG_NU && same; i++) {
        uint64_t a, b;
        memcpy(&a, &r->host.u[i], sizeof a);
        memcpy(&b, &u[i], sizeof b);
        same = a == b; /* bit for bit: the memo holds evaluations of exactly these */
    }
    if (!same) {
        memcpy(r->host.u, u, RIG_NU * sizeof *u);
        r->host.host_inputs = 1;
        r->memo_valid = 0;
    }
    return ATD_OK;
}

static const atd_model_ops rig_ops = {
    .initialize = rig_initialize,
    .set_inputs = rig_set_inputs,
    .derivatives = rig_derivatives,
    .event_indicators = rig_indicators,
    .event_update = rig_event_update,
    .next_time_event = rig_next_time_event,
    .outputs = rig_outputs_fn,
    .energy_audit = rig_audit,
    .describe_mode = rig_describe,
};

/* The initial state and modes at t0 (rig_initialize). */
static int rig_start(rig *r, double t0, double *x)
{
    memset(x, 0, sizeof(double) * (r->has_lag ? RIG_NX_MAX : RIG_NX));
    atd_mech *m = &r->mech;
    for (int k = 0; k < ATD_CON_COUNT; k++) {
        m->active[k] = 0;
    }
    m->lock = ATD_LOCK_OPEN;
    m->flow = ATD_FLOW_FORWARD;
    r->commanded = 0;
    r->turbine_dir = 1;
    r->event_loss_J = 0.0;
    r->flags = (atd_cpl_flags){0};
    r->t_last_event = NAN;
    r->memo_valid = 0;
    r->in_update = 0;
    if (r->s.rig.start == ATD_RIG_START_STALL) {
        double tp = source_torque(r, t0);
        double wp, q = 0.0;
        int rc = ATD_OK;
        if (r->table) {
            /* T_p = K*(0) w_p^2 at stall. */
            double c0 = r->s.converter_model.table.torque_coeff[0];
            rc = tp > 0.0 && c0 > 0.0 && r->s.converter_model.table.speed_ratio[0] == 0.0
                     ? ATD_OK
                     : ATD_ERR_NO_STEADY_STATE;
            wp = rc == ATD_OK ? sqrt(tp / c0) : 0.0;
        } else {
            rc = atd_converter_stall_state(&r->tc, tp, &wp, &q);
        }
        if (rc != ATD_OK) {
            return atd_ctx_error(r->ctx, rc,
                                 "rig: no steady stall state at pump torque %.6g N m (the start "
                                 "\"stall\" needs a positive pump torque)", tp);
        }
        x[ATD_V_P] = wp;
        x[ATD_V_Q] = q;
        m->active[ATD_CON_STATOR] = 1;
        m->active[ATD_CON_TURBINE] = r->s.rig.turbine_brake;
    } else {
        x[ATD_V_P] = r->s.rig.initial_pump_speed_rad_s;
        x[ATD_V_T] = r->s.rig.initial_turbine_speed_rad_s;
        x[ATD_V_Q] = r->s.rig.initial_flow_m3_s;
        m->active[ATD_CON_STATOR] = 1;
        if (x[ATD_V_Q] < 0.0) {
            m->flow = ATD_FLOW_REVERSE;
        } else if (x[ATD_V_Q] == 0.0) {
            m->active[ATD_CON_FLOW] = 1;
        }
        if (r->s.rig.turbine_brake && x[ATD_V_T] == 0.0) {
            m->active[ATD_CON_TURBINE] = 1;
        }
    }
    if (r->table) {
        /* No flow and no stator of its own, held for good; with a lag, its torques start at
         * the table's steady values. */
        x[ATD_V_Q] = 0.0;
        m->flow = ATD_FLOW_FORWARD;
        m->active[ATD_CON_STATOR] = 1;
        m->active[ATD_CON_FLOW] = 1;
    }
    if (atd_mech_factor(m) != 0) {
        return atd_ctx_error(r->ctx, ATD_ERR_MODEL, "rig: singular initial mode equations");
    }
    double v[ATD_V_MAX];
    atd_mech_physical(m, x, v);
    if (r->has_lag) {
        atd_converter_table_eval(&r->s.converter_model.table, v[ATD_V_P], v[ATD_V_T],
                                 &x[RX_LAG], &x[RX_LAG + 1]);
    }
    r->kinetic0_J = atd_mech_kinetic_energy(m, v);
    return ATD_OK;
}

static int rig_initialize(void *self, double t0, double *x)
{
    rig *r = self;
    int rc = rig_start(r, t0, x);
    if (rc == ATD_OK) {
        r->host.initialized = 1;
    }
    return rc;
}

static void rig_destroy(void *impl)
{
    rig *r = impl;
    if (r) {
        atd_profile_free(&r->s.rig.pump_torque_Nm);
        atd_profile_free(&r->s.rig.lockup_command);
        free(r);
    }
}

const atd_var *atd_rig_outputs(size_t *ny)
{
    *ny = RIG_NY;
    return rig_outputs;
}

/* The discrete state: the host state, turbine_dir .. flags, the lagged torques, the
 * mechanics' modes (from an atd_mech: its mass matrix is the object's own). */
#define RIG_DISCRETE_AT offsetof(rig, turbine_dir)
#define RIG_DISCRETE_LEN (offsetof(rig, indicator_names) - offsetof(rig, turbine_dir))
const size_t atd_rig_state_size = sizeof(atd_host_state) + RIG_DISCRETE_LEN +
                                  4 * sizeof(double) + sizeof(atd_mech);

int atd_rig_state_save(const void *impl, unsigned char *buf)
{
    const rig *r = impl;
    memcpy(buf, &r->host, sizeof r->host);
    buf += sizeof r->host;
    memcpy(buf, (const unsigned char *)r + RIG_DISCRETE_AT, RIG_DISCRETE_LEN);
    buf += RIG_DISCRETE_LEN;
    memcpy(buf, r->lag_Nm, sizeof r->lag_Nm);
    buf += sizeof r->lag_Nm;
    memcpy(buf, r->dlag_Nm_s, sizeof r->dlag_Nm_s);
    buf += sizeof r->dlag_Nm_s;
    memcpy(buf, &r->mech, sizeof r->mech);
    return 0;
}

int atd_rig_state_restore(void *impl, const unsigned char *buf)
{
    rig *r = impl;
    atd_host_state host;
    rig tmp;
    atd_mech m;
    memcpy(&host, buf, sizeof host);
    buf += sizeof host;
    memcpy((unsigned char *)&tmp + RIG_DISCRETE_AT, buf, RIG_DISCRETE_LEN);
    buf += RIG_DISCRETE_LEN;
    double lag[2], dlag[2];
    memcpy(lag, buf, sizeof lag);
    buf += sizeof lag;
    memcpy(dlag, buf, sizeof dlag);
    buf += sizeof dlag;
    memcpy(&m, buf, sizeof m);
    if (atd_mech_modes_check(&m) != 0 || tmp.turbine_dir < -1 || tmp.turbine_dir > 1) {
        return atd_ctx_error(r->ctx, ATD_ERR_INVALID, "rig state: a mode out of its range");
    }
    r->host = host;
    memcpy((unsigned char *)r + RIG_DISCRETE_AT, (const unsigned char *)&tmp + RIG_DISCRETE_AT,
           RIG_DISCRETE_LEN);
    r->flags.change = NULL; /* a pointer of the process that saved it */
    memcpy(r->lag_Nm, lag, sizeof lag);
    memcpy(r->dlag_Nm_s, dlag, sizeof dlag);
    atd_mech_copy_modes(&r->mech, &m);
    r->memo_valid = 0;
    r->in_update = 0;
    if (atd_mech_factor(&r->mech) != 0) {
        return atd_ctx_error(r->ctx, ATD_ERR_MODEL,
                             "rig state: the mechanics of its modes are singular");
    }
    return 0;
}

const atd_var *atd_rig_inputs(size_t *nu)
{
    *nu = RIG_NU;
    return rig_inputs;
}

int atd_rig_build(atd_ctx *ctx, const atd_scenario *s, atd_assembly *a)
{
    rig *r = calloc(1, sizeof *r);
    if (r == NULL) {
        return atd_ctx_error(ctx, ATD_ERR_NOMEM, "rig: out of memory");
    }
    r->ctx = ctx;
    r->s = *s;
    r->s.rig.pump_torque_Nm = (atd_profile){0};
    r->s.rig.lockup_command = (atd_profile){0};
    r->s.driveline = (atd_driveline_def){0};
    int rc = atd_profile_copy(&r->s.rig.pump_torque_Nm, &s->rig.pump_torque_Nm);
    if (rc == ATD_OK) {
        rc = atd_profile_copy(&r->s.rig.lockup_command, &s->rig.lockup_command);
    }
    if (rc == ATD_OK) {
        rc = atd_converter_init(ctx, &r->tc, &s->converter);
    }
    if (rc != ATD_OK) {
        rig_destroy(r);
        return rc;
    }
    atd_mech_init(&r->mech, &r->tc, 0.0, 4, 0.0);
    /* Nominal magnitudes for the absolute tolerances (atol times these; model.md section 9):
     * speeds 100 rad/s; flow 0.01 m^3/s, the size of the part-load and reverse flows; energies
     * 1e3 J, so that the energy balance closes to about 1e-3 J per term. */
    const double nominal[RIG_NX_MAX] = {100.0, 100.0, 100.0, 0.01, 1.0e3,
                                        1.0e3, 1.0e3, 1.0e3, 100.0, 100.0};
    memcpy(r->x_nominal, nominal, sizeof nominal);
    r->table = s->converter_model.kind == ATD_CONVERTER_TABLE;
    r->mech.no_fluid = r->table;
    r->has_lag = r->table && s->converter_model.lag_s > 0.0;
    a->impl = r;
    a->destroy = rig_destroy;
    a->state_size = atd_rig_state_size;
    a->state_save = atd_rig_state_save;
    a->state_restore = atd_rig_state_restore;
    a->host = &r->host;
    a->scenario = &r->s;
    static const char *const own_names[RIG_NG - RG_BRAKE_A] = {
        "turbine dynamometer (the turbine stops, or the held turbine's torque exceeds the load)",
        "held turbine's torque exceeds the load backwards", "lock-up trigger speed ratio"};
    for (int i = 0; i < RIG_NG; i++) {
        r->indicator_names[i] = i < RG_BRAKE_A ? atd_cpl_indicator_names[i]
                                               : own_names[i - RG_BRAKE_A];
    }
    a->model = (atd_model){.self = r, .ops = &rig_ops,
                           .nx = r->has_lag ? (size_t)RIG_NX_MAX : (size_t)RIG_NX, .ng = RIG_NG,
                           .ny = RIG_NY, .nu = RIG_NU, .state_names = rig_state_names,
                           .indicator_names = r->indicator_names,
                           .x_nominal = r->x_nominal, .output_vars = rig_outputs,
                           .input_vars = rig_inputs, .input_info = rig_input_info,
                           .ctx = ctx,
                           .update_covers_time_events = 1};
    return ATD_OK;
}
