/* Converter-level hybrid logic: see coupling.h.
 *
 * Flow modes (model.md section 1). With the flow stuck (Q == 0 constrained) the reaction of
 * the flow constraint is lambda_Q = rho*sum(S_i dw_i/dt), so the driving pressures are
 * F+ = H(0+) - lambda_Q and F- = H(0-) - lambda_Q. The flow starts forward when F+ > L0 and
 * in reverse when F- < -L0, L0 being the zero-flow shock-loss pressure. When a moving flow
 * reaches Q = 0 it is first stuck; the rules then decide at the same instant whether it
 * continues into the other direction, sticks, or (never the way it came) restarts.
 *
 * Stator one-way clutch: HELD while its holding torque (the reaction lambda_s) is >= 0;
 * FREE otherwise; held again when the free stator comes back to 0 decelerating. Stator
 * events are suspended while the flow is stuck (no fluid torque acts on it).
 *
 * Lock-up clutch: OPEN until commanded; SLIPPING with T_c = T_cap*dir, dir = sgn(w_p - w_t);
 * LOCKED when the slip reaches 0 and the reaction |T_c| fits the static capacity, otherwise
 * the slip continues the other way; LOCKED -> SLIPPING when |T_c| exceeds it. A slip that
 * the solver shows at zero while the clutch torque drives it away from zero has not arrived
 * (rules.h); from then on in that phase its acceleration is an indicator too, so that the
 * phase ends when the clutch can stop the slip, whatever side of zero its round-off lies. */
#include <float.h>
#include <math.h>
#include <stdio.h>

#include "atdrive/status.h"
#include "model/coupling.h"
#include "model/rules.h"

const char *const atd_cpl_indicator_names[ATD_CPL_NG] = {
    "torus flow at zero (a moving flow reaches zero, or a stuck flow starts forwards)",
    "stuck torus flow starts in reverse",
    "stator one-way clutch (the held stator is pushed forwards, or the free one stops)",
    "lock-up clutch (the slip reaches zero, or the locked torque exceeds the capacity)",
    "locked lock-up clutch's torque exceeds its capacity backwards"};

void atd_cpl_forces(const atd_converter *tc, const atd_mech *m, const double *v, double clutch_Nm,
                    double *F, atd_converter_fluid *fluid)
{
    atd_converter_fluid fl = {0};
    if (!m->active[ATD_CON_FLOW]) {
        atd_converter_eval(tc, v, v[ATD_V_Q], m->flow, &fl);
    } else {
        fl.head_Pa = 0.0;
    }
    F[ATD_V_P] = -fl.tau_p_Nm - clutch_Nm;
    F[ATD_V_T] = -fl.tau_t_Nm + clutch_Nm;
    F[ATD_V_S] = -fl.tau_s_Nm;
    F[ATD_V_Q] = m->active[ATD_CON_FLOW] ? 0.0 : fl.head_Pa - fl.loss_Pa;
    if (fluid) {
        *fluid = fl;
    }
}

double atd_cpl_clutch_torque(const atd_mech *m, double capacity_Nm)
{
    return m->lock == ATD_LOCK_SLIPPING ? (double)m->lock_dir * capacity_Nm : 0.0;
}

double atd_cpl_clutch_transmitted(const atd_mech *m, const double *lambda, double capacity_Nm)
{
    if (m->lock == ATD_LOCK_LOCKED) {
        /* The lock constraint's reaction acts +lambda on the pump and -lambda on the
         * turbine; the clutch torque from pump to turbine is its negative. */
        return -lambda[ATD_CON_LOCK];
    }
    return atd_cpl_clutch_torque(m, capacity_Nm);
}

/* Units of round-off of the head terms that a driving pressure must exceed L0 by. */
#define ATD_CPL_HEAD_ROUNDOFF 64.0

/* Driving pressures F+ and F- and the threshold L0 while the flow is stuck. The threshold
 * includes the round-off of F+-: the heads are sums of terms of order rho R^2 w^2 that cancel
 * when the rows turn together (a locked converter with a free stator), and there F+- and L0
 * are round-off themselves. Without the margin their random signs restarted the flow at
 * every event, forwards and backwards, without end. The margin (about 1e-8 Pa at 2000 rpm)
 * is far below any physical pressure. */
static void stuck_pressures(const atd_converter *tc, const double *v, const double *lambda,
                            double *fplus, double *fminus, double *l0)
{
    const atd_converter_params *p = &tc->p;
    double w = fmax(fabs(v[ATD_V_P]), fmax(fabs(v[ATD_V_T]), fabs(v[ATD_V_S])));
    double r2 = p->pump_radius_m * p->pump_radius_m + p->turbine_radius_m * p->turbine_radius_m +
                p->stator_radius_m * p->stator_radius_m;
    double scale = 2.0 * p->density_kg_m3 * r2 * w * w + fabs(lambda[ATD_CON_FLOW]);
    *fplus = atd_converter_zero_flow_head(tc, v, ATD_FLOW_FORWARD) - lambda[ATD_CON_FLOW];
    *fminus = atd_converter_zero_flow_head(tc, v, ATD_FLOW_REVERSE) - lambda[ATD_CON_FLOW];
    *l0 = atd_converter_zero_flow_loss(tc, v) + ATD_CPL_HEAD_ROUNDOFF * DBL_EPSILON * scale;
}

void atd_cpl_indicators(const atd_converter *tc, const atd_mech *m, const double *v,
                        const double *dv, const double *lambda, double static_capacity_Nm,
                        double *g)
{
    int stuck = m->active[ATD_CON_FLOW];
    if (m->no_fluid) {
        g[ATD_CPL_G_FLOW_A] = g[ATD_CPL_G_FLOW_B] = g[ATD_CPL_G_STATOR] = 1.0;
    } else if (stuck) {
        double fp, fm, l0;
        stuck_pressures(tc, v, lambda, &fp, &fm, &l0);
        g[ATD_CPL_G_FLOW_A] = l0 - fp;
        g[ATD_CPL_G_FLOW_B] = l0 + fm;
        g[ATD_CPL_G_STATOR] = 1.0;
    } else {
        g[ATD_CPL_G_FLOW_A] = atd_cpl_moving_indicator((double)m->flow * v[ATD_V_Q]);
        g[ATD_CPL_G_FLOW_B] = 1.0;
        g[ATD_CPL_G_STATOR] = m->active[ATD_CON_STATOR] ? lambda[ATD_CON_STATOR]
                              : m->stator_unresolved
                                  ? v[ATD_V_S] + atd_cpl_slip_allowance(v) + DBL_MIN
                                  : atd_cpl_moving_indicator(v[ATD_V_S]);
    }
    switch (m->lock) {
    case ATD_LOCK_SLIPPING:
        g[ATD_CPL_G_LOCK_A] = (double)m->lock_dir * (v[ATD_V_P] - v[ATD_V_T]) +
                              atd_cpl_slip_allowance(v) + DBL_MIN;
        g[ATD_CPL_G_LOCK_B] =
            m->slip_unresolved ? (double)m->lock_dir * (dv[ATD_V_P] - dv[ATD_V_T]) : 1.0;
        break;
    case ATD_LOCK_LOCKED: {
        double tc_Nm = -lambda[ATD_CON_LOCK];
        g[ATD_CPL_G_LOCK_A] = static_capacity_Nm - tc_Nm;
        g[ATD_CPL_G_LOCK_B] = static_capacity_Nm + tc_Nm;
        break;
    }
    default:
        g[ATD_CPL_G_LOCK_A] = 1.0;
        g[ATD_CPL_G_LOCK_B] = 1.0;
        break;
    }
}

void atd_cpl_flags_from_roots(const atd_mech *m, const int *roots, atd_cpl_flags *f)
{
    if (roots == NULL) {
        return;
    }
    /* A moving flow reaches zero when its indicator (the flow times the mode's sign) falls
     * through zero. A rise is not an arrival: a flow restarted from rest starts at exactly
     * zero, the solver ignores an indicator that is zero at a restart, and when round-off
     * makes the flow dip the wrong way first, its return is reported as an upward crossing.
     * Taking that for an arrival stopped and restarted the flow without end at a locked
     * converter, where the driving pressures are themselves round-off. */
    if (roots[ATD_CPL_G_FLOW_A] < 0 && !m->active[ATD_CON_FLOW]) {
        f->flow_zero = 1;
    }
    if (roots[ATD_CPL_G_STATOR] && !m->active[ATD_CON_STATOR] && !m->active[ATD_CON_FLOW]) {
        f->stator_zero = 1;
    }
    if (roots[ATD_CPL_G_LOCK_A] && m->lock == ATD_LOCK_SLIPPING) {
        f->slip_zero = 1;
    }
}

static int deactivate(atd_mech *m, atd_con k)
{
    m->active[k] = 0;
    return atd_mech_factor(m) != 0 ? -1 : 0;
}


int atd_cpl_rules(const atd_converter *tc, atd_mech *m, double t, double *v, int commanded,
                  double capacity_Nm, double static_capacity_Nm, atd_cpl_flags *f,
                  atd_cpl_solve_fn solve, void *self, double *event_loss_J)
{
    double dv[ATD_V_MAX], lambda[ATD_CON_COUNT];
    int rc = solve(self, t, v, dv, lambda);
    if (rc < 0) {
        return rc;
    }

    /* Torus flow (none in the table converter, nor a stator: its rules are the lock-up
     * clutch's only). */
    if (!m->no_fluid && !m->active[ATD_CON_FLOW]) {
        if (atd_rule_flow_arrives(f->flow_zero ? -1 : 0, m->flow, v[ATD_V_Q])) {
            f->flow_zero = 0;
            f->stuck_from = m->flow;
            f->change = "the torus flow reaches zero and sticks";
            return atd_mech_engage(m, ATD_CON_FLOW, v, ATD_V_Q, event_loss_J) < 0 ? -1 : 1;
        }
    } else if (!m->no_fluid) {
        double fp, fm, l0;
        stuck_pressures(tc, v, lambda, &fp, &fm, &l0);
        atd_flow_mode next = atd_rule_flow_start(fp, fm, l0, f->stuck_from);
        if (next != ATD_FLOW_STUCK) {
            m->flow = next;
            f->stuck_from = 0;
            f->change = next == ATD_FLOW_FORWARD ? "the torus flow starts forwards"
                                                 : "the torus flow starts in reverse";
            return deactivate(m, ATD_CON_FLOW) < 0 ? -1 : 1;
        }
    }

    /* Stator one-way clutch (suspended while the flow is stuck). */
    if (!m->active[ATD_CON_FLOW] && !m->no_fluid) {
        if (m->active[ATD_CON_STATOR]) {
            if (atd_rule_stator_releases(lambda[ATD_CON_STATOR])) {
                f->change = "the stator one-way clutch releases";
                m->stator_unresolved = 0;
                return deactivate(m, ATD_CON_STATOR) < 0 ? -1 : 1;
            }
        } else {
            int at_rest = atd_rule_stator_at_rest(
                f->stator_zero, v[ATD_V_S],
                m->stator_unresolved ? atd_cpl_slip_allowance(v) : 0.0);
            f->stator_zero = 0;
            if (atd_rule_stator_engages(at_rest, dv[ATD_V_S])) {
                f->change = "the stator one-way clutch holds the stator";
                m->stator_unresolved = 0;
                return atd_mech_engage(m, ATD_CON_STATOR, v, ATD_V_S, event_loss_J) < 0 ? -1
                                                                                        : 1;
            }
            if (at_rest) {
                /* Pushed forwards at rest: round-off, no return; from now on in this free
                 * phase its speed counts as at rest within the round-off allowance. */
                m->stator_unresolved = 1;
            }
        }
        f->stator_zero = 0;
    }

    /* Lock-up clutch. */
    if (!commanded) {
        if (m->lock != ATD_LOCK_OPEN) {
            int was_locked = m->lock == ATD_LOCK_LOCKED;
            m->lock = ATD_LOCK_OPEN;
            m->slip_unresolved = 0;
            f->change = "the lock-up clutch opens (released)";
            if (was_locked) {
                return deactivate(m, ATD_CON_LOCK) < 0 ? -1 : 1;
            }
            return 1;
        }
        return 0;
    }
    double slip = v[ATD_V_P] - v[ATD_V_T];
    switch (m->lock) {
    case ATD_LOCK_OPEN:
        m->lock = ATD_LOCK_SLIPPING;
        m->lock_dir = slip >= 0.0 ? 1 : -1;
        m->slip_unresolved = 0;
        f->slip_zero = slip == 0.0;
        f->change = "the lock-up clutch is applied and slips";
        return 1;
    case ATD_LOCK_SLIPPING: {
        int at_zero =
            atd_rule_slip_at_zero(f->slip_zero, m->lock_dir, slip, atd_cpl_slip_allowance(v));
        f->slip_zero = 0;
        if (at_zero && !atd_rule_slip_arrives(at_zero, m->lock_dir, dv[ATD_V_P] - dv[ATD_V_T])) {
            /* Round-off, not an arrival: the phase goes on, its end now also watched by the
             * slip's acceleration. Not a change of the equations: the pass goes on. */
            m->slip_unresolved = 1;
            return 0;
        }
        if (at_zero) {
            if (atd_mech_engage(m, ATD_CON_LOCK, v, -1, event_loss_J) < 0) {
                return -1;
            }
            /* The merged speeds exactly equal, so that a clutch that cannot hold starts to
             * slip the other way from a slip of exactly zero. */
            atd_mech_physical(m, v, v);
            m->lock = ATD_LOCK_LOCKED;
            m->slip_unresolved = 0;
            f->change = "the lock-up clutch locks";
            rc = solve(self, t, v, dv, lambda);
            if (rc < 0) {
                return rc;
            }
            double tc_Nm = -lambda[ATD_CON_LOCK];
            if (!atd_rule_clutch_holds(tc_Nm, static_capacity_Nm)) {
                /* The clutch cannot hold: it keeps slipping, in the direction the required
                 * torque drives the slip. */
                m->lock = ATD_LOCK_SLIPPING;
                m->lock_dir = atd_rule_slip_direction(tc_Nm);
                f->change = "the lock-up clutch cannot hold at zero slip and slips the other way";
                if (deactivate(m, ATD_CON_LOCK) < 0) {
                    return -1;
                }
            }
            return 1;
        }
        return 0;
    }
    case ATD_LOCK_LOCKED: {
        double tc_Nm = -lambda[ATD_CON_LOCK];
        if (!atd_rule_clutch_holds(tc_Nm, static_capacity_Nm)) {
            m->lock = ATD_LOCK_SLIPPING;
            m->lock_dir = atd_rule_slip_direction(tc_Nm);
            f->change = "the locked lock-up clutch breaks away";
            return deactivate(m, ATD_CON_LOCK) < 0 ? -1 : 1;
        }
        return 0;
    }
    }
    (void)capacity_Nm;
    return 0;
}

void atd_cpl_outputs(const atd_converter *tc, const atd_mech *m, const double *v, const double *dv,
                     const double *lambda, const atd_converter_fluid *fluid, double capacity_Nm,
                     atd_cpl_out *out)
{
    double rho = tc->p.density_kg_m3;
    out->clutch_Nm = atd_cpl_clutch_transmitted(m, lambda, capacity_Nm);
    out->pump_Nm = fluid->tau_p_Nm + rho * tc->p.pump_design_const_m2 * dv[ATD_V_Q] +
                   out->clutch_Nm;
    out->turbine_Nm = -fluid->tau_t_Nm - rho * tc->p.turbine_design_const_m2 * dv[ATD_V_Q] +
                      out->clutch_Nm;
    out->speed_ratio = v[ATD_V_P] != 0.0 ? v[ATD_V_T] / v[ATD_V_P] : NAN;
    out->torque_ratio = out->pump_Nm != 0.0 ? out->turbine_Nm / out->pump_Nm : NAN;
}

void atd_cpl_audit_finish(atd_energy_audit *audit)
{
    double sum = 0.0;
    for (size_t i = 0; i < audit->n_terms; i++) {
        sum += audit->terms[i].value_J;
    }
    audit->residual_J = audit->input_J - sum;
}

void atd_describe_changes(const char *const *recent, int n, int cap, char *buf, size_t len)
{
    size_t used = 0;
    buf[0] = '\0';
    int first = n > cap ? n - cap : 0;
    for (int k = first; k < n && used < len; k++) {
        int w = snprintf(buf + used, len - used, "%s%s", k > first ? "; " : "",
                         recent[k % cap]);
        if (w < 0) {
            break;
        }
        used += (size_t)w;
    }
}

int atd_unsettled_error(atd_ctx *ctx, const char *who, double t, int passes,
                        const char *const *recent, int n, int cap, const char *mode)
{
    char changes[1024];
    atd_describe_changes(recent, n, cap, changes, sizeof changes);
    return atd_ctx_error(ctx, ATD_ERR_EVENTS,
                         "%s: the mode logic did not settle at t = %.9g s: after %d passes its "
                         "rules still change the modes (the last changes: %s); mode: %s. This "
                         "is a defect of the model's mode rules: the scenario file reproduces "
                         "it; until it is fixed, other solver settings (solver.rtol, "
                         "--fixed-step) may pass the instant",
                         who, t, passes, changes, mode);
}
