/* Converter-level hybrid logic shared by the rig and the driveline (internal header): the
 * fluid forces, the event indicators and the mode rules of the torus flow (FORWARD / STUCK /
 * REVERSE, model.md section 1), the stator one-way clutch and the lock-up clutch
 * (OPEN / SLIPPING / LOCKED, model.md section 2), on top of the bordered mechanics of mech.h.
 *
 * Every indicator is positive while its mode persists and falls through zero when the mode
 * must switch, so the assembly only has to pass on which of them fired. */
#ifndef ATD_COUPLING_H
#define ATD_COUPLING_H

#include "atdrive/model.h"
#include "model/mech.h"

enum {
    ATD_CPL_G_FLOW_A = 0, /* FORWARD: Q; REVERSE: -Q; STUCK: L0 - F+ */
    ATD_CPL_G_FLOW_B = 1, /* STUCK: L0 + F-; otherwise constant */
    ATD_CPL_G_STATOR = 2, /* HELD: holding torque; FREE: w_s; STUCK flow: constant */
    ATD_CPL_G_LOCK_A = 3, /* SLIPPING: dir*(w_p - w_t); LOCKED: T_static - T_c */
    ATD_CPL_G_LOCK_B = 4, /* LOCKED: T_static + T_c; otherwise constant */
    ATD_CPL_NG = 5
};

/* The assembly's solver for the current modes: fills dv[n] and lambda[ATD_CON_COUNT] at
 * time t and physical coordinates v. Returns 0 or a negative status. */
typedef int (*atd_cpl_solve_fn)(void *self, double t, const double *v, double *dv,
                                double *lambda);

/* Per-event bookkeeping: which zero-crossing indicators fired (consumed by the rules). */
typedef struct atd_cpl_flags {
    int flow_zero;      /* the flow reached 0 */
    int stator_zero;    /* the free stator came back to 0 */
    int slip_zero;      /* the slip speed reached 0 */
    int stuck_from;     /* direction the flow just came from (0: none) */
} atd_cpl_flags;

/* Fluid part of the forces F[0..3] (pump, turbine, stator, flow rows) at physical v for the
 * current modes, with the kinetic clutch torque T_c on the pump (-) and turbine (+). */
void atd_cpl_forces(const atd_tc *tc, const atd_mech *m, const double *v, double clutch_Nm,
                    double *F, atd_tc_fluid *fluid);
/* Kinetic clutch torque of the current mode: dir*capacity while SLIPPING, else 0. */
double atd_cpl_clutch_torque(const atd_mech *m, double capacity_Nm);
/* Clutch torque from pump to turbine in every mode: the kinetic torque or, when LOCKED,
 * the constraint reaction. */
double atd_cpl_clutch_transmitted(const atd_mech *m, const double *lambda, double capacity_Nm);
/* Indicators g[ATD_CPL_NG]. */
void atd_cpl_indicators(const atd_tc *tc, const atd_mech *m, const double *v,
                        const double *lambda, double static_capacity_Nm, double *g);
/* Marks the flags for the indicators that fired (roots may be NULL). */
void atd_cpl_flags_from_roots(const atd_mech *m, const int *roots, atd_cpl_flags *f);
/* One pass of the converter rules at an event instant. commanded: lock-up clutch commanded.
 * May change modes (refactoring m) and v; adds kinetic energy lost in velocity projections
 * to *event_loss_J. Returns 1 if anything changed, 0 if not, < 0 on a singular system. */
int atd_cpl_rules(const atd_tc *tc, atd_mech *m, double t, double *v, int commanded,
                  double capacity_Nm, double static_capacity_Nm, atd_cpl_flags *f,
                  atd_cpl_solve_fn solve, void *self, double *event_loss_J);

/* Converter-assembly quantities of an output row (model.md section 8). */
typedef struct atd_cpl_out {
    double clutch_Nm;    /* lock-up clutch torque from pump to turbine */
    double pump_Nm;      /* T_pump = tau_p + rho S_p dQ/dt + T_c */
    double turbine_Nm;   /* T_turb = -tau_t - rho S_t dQ/dt + T_c */
    double speed_ratio;  /* w_t/w_p (NAN at w_p = 0) */
    double torque_ratio; /* T_turb/T_pump (NAN at T_pump = 0) */
} atd_cpl_out;

/* Output quantities from the physical coordinates v, their derivatives dv, the reactions and
 * the fluid torques of the same evaluation. */
void atd_cpl_outputs(const atd_tc *tc, const atd_mech *m, const double *v, const double *dv,
                     const double *lambda, const atd_tc_fluid *fluid, double capacity_Nm,
                     atd_cpl_out *out);
/* Closes an energy audit whose terms are filled: residual = input - sum(terms). */
void atd_cpl_audit_finish(atd_energy_audit *audit);

#endif
