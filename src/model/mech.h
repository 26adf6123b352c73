/* The mechanical core shared by the rig and the driveline assemblies (internal header).
 *
 * Coordinates v = [w_p, w_t, w_s, Q] (rig) or [w_p, w_t, w_s, Q, w_w] (driveline), with a
 * constant mass matrix M (the converter's 4x4 matrix, extra inertia on the pump shaft, the
 * vehicle reflected to the wheel). Every closed clutch, held element or engaged gear is a
 * velocity constraint g_k . v = 0 with a reaction lambda_k entering the equations through a
 * column b_k:
 *
 *     M dv/dt = F + sum_k b_k lambda_k,      g_k . dv/dt = 0  for every active k.
 *
 * The small bordered (KKT) system is factored once per mode (at events) and solved in every
 * right-hand side (model.md section 5), through its Schur complement on the constant M^-1:
 * only G M^-1 B, one row and column per active constraint, is factored. For every constraint
 * but the gear, b_k = g_k; the gear reaction reaches the wheel scaled by the power-flow
 * efficiency, so that block is not symmetric and is factored with partial pivoting.
 *
 * Constrained coordinates are dependent: the state vector keeps an entry for them, frozen
 * (zero derivative), and their physical value is derived from the mode: a held stator is
 * exactly 0, a locked turbine is exactly the pump speed, a turbine in gear is exactly G*w_w.
 * That makes "speed ratio exactly 1 while locked" hold to the bit. */
#ifndef ATD_MECH_H
#define ATD_MECH_H

#include "atdrive/converter.h"

enum { ATD_V_P = 0, ATD_V_T = 1, ATD_V_S = 2, ATD_V_Q = 3, ATD_V_W = 4, ATD_V_MAX = 5 };

/* Constraint kinds, in a fixed order. */
typedef enum atd_con {
    ATD_CON_STATOR = 0,  /* one-way clutch holds the stator: w_s = 0 */
    ATD_CON_FLOW = 1,    /* torus flow stuck: Q = 0 */
    ATD_CON_LOCK = 2,    /* lock-up clutch locked: w_p - w_t = 0 */
    ATD_CON_TURBINE = 3, /* rig dynamometer holds the turbine: w_t = 0 */
    ATD_CON_GEAR = 4,    /* gear engaged: w_t - G w_w = 0 */
    ATD_CON_WHEEL = 5,   /* vehicle held at standstill: w_w = 0 */
    ATD_CON_COUNT = 6
} atd_con;

/* Lock-up clutch mode. */
typedef enum atd_lock_mode {
    ATD_LOCK_OPEN = 0,     /* no torque */
    ATD_LOCK_SLIPPING = 1, /* kinetic torque T_cap*dir */
    ATD_LOCK_LOCKED = 2    /* w_p = w_t, torque is the constraint reaction */
} atd_lock_mode;

#define ATD_KKT_MAX (ATD_V_MAX + ATD_CON_COUNT)

typedef struct atd_mech {
    int n;                          /* coordinates: 4 or 5 */
    double mass[ATD_V_MAX][ATD_V_MAX];
    /* Modes. */
    int active[ATD_CON_COUNT];      /* 1 when the constraint is active */
    atd_flow_mode flow;             /* direction when the flow is not stuck */
    atd_lock_mode lock;
    int lock_dir;                   /* slip direction sign(w_p - w_t) while SLIPPING */
    int stator_unresolved;          /* stator FREE: its return to rest was refused in this
                                     * phase (it was pushed forwards there): its speed is
                                     * round-off since and is offset by the allowance
                                     * (coupling.h) */
    int slip_unresolved;            /* SLIPPING: an arrival of the slip at zero was refused in
                                     * this phase (the clutch torque drove the slip away from
                                     * zero there); the slip's sign is round-off since, and its
                                     * acceleration is watched (coupling.h, g[LOCK_B]) */
    int no_fluid;                   /* the table converter (converter_table.h): no torus flow
                                     * and no stator of its own; the flow is stuck and the
                                     * stator held for good, and their rules and indicators
                                     * are off (coupling.h) */
    double gear_ratio;              /* overall ratio G = GR_i * FD while in gear */
    double gear_eff;                /* eta (driving) or 1/eta (coasting) while in gear */
    double gear_eff_drive;          /* eta of the engaged gear (the driving value) */
    double minv[ATD_V_MAX][ATD_V_MAX]; /* M^-1, formed once by atd_mech_init */
    int minv_failed;                /* M was singular (atd_mech_factor then fails) */
    /* Factorisation of the bordered system for the current modes. */
    int nk;                         /* n + number of active constraints */
    int con_of_row[ATD_CON_COUNT];  /* constraint kind of bordered row n + j */
    /* The right-hand side of every solve is [F; 0], so its solution is a fixed linear map of
     * F: column j of sol is the solution for F = e_j. A right-hand side then costs one small
     * matrix-vector product instead of two triangular solves. */
    double sol[ATD_KKT_MAX][ATD_V_MAX];
    /* While in gear: the row of the solution that gives the gearbox reaction as it would be
     * with the driving efficiency gear_eff_drive, whatever gear_eff is (the same as the gear's
     * row of sol while driving). Its sign does not depend on the efficiency (see
     * atd_mech_gear_drive_reaction), so the power-flow rule can be decided on it the same way
     * in both directions. */
    double gear_drive_row[ATD_V_MAX];
} atd_mech;

/* Copies the modes of from (the active constraints, flow direction, lock-up mode and its
 * slip direction, the refused-return marks, the gear's ratio and efficiencies) into to, which
 * keeps its own mass matrix; call atd_mech_factor afterwards. For an assembly rebuilt with
 * other parameter values in the middle of a run (atd_assembly_set_param). */
void atd_mech_copy_modes(atd_mech *to, const atd_mech *from);
/* 0 when the modes of m are in their ranges (flags 0 or 1, the enumerations' values, a
 * finite positive gear efficiency), else -1: for a saved state read back. */
int atd_mech_modes_check(const atd_mech *m);
/* Sets up M from the converter, an extra inertia on the pump shaft and (n == 5) the wheel
 * inertia (vehicle mass reflected). All modes cleared; call atd_mech_factor afterwards. */
void atd_mech_init(atd_mech *m, const atd_converter *tc, double extra_pump_inertia_kg_m2, int n,
                   double wheel_inertia_kg_m2);
/* The row g_k of constraint k (g_k . v = 0) and the column b_k its reaction acts through
 * (the table of mech.h's head; b_k = g_k but for the gear, whose reaction reaches the wheel
 * scaled by gear_eff). */
void atd_mech_constraint(const atd_mech *m, atd_con k, double g[ATD_V_MAX],
                         double b[ATD_V_MAX]);
/* Factors the bordered system of the current modes. Returns 0, or -1 if it is singular. */
int atd_mech_factor(atd_mech *m);
/* Physical coordinates v from the state entries x[0..n-1] (dependent ones derived). */
void atd_mech_physical(const atd_mech *m, const double *x, double *v);
/* Writes the physical values of all coordinates back into x (before a mode change, so that
 * a coordinate that becomes free starts from its true value, and frozen ones stay exact). */
void atd_mech_store(const atd_mech *m, const double *v, double *x);
/* Solves M dv = F + B lambda, G dv = 0. dv[n]; lambda[ATD_CON_COUNT] (0 for inactive). */
void atd_mech_solve(const atd_mech *m, const double *F, double *dv, double *lambda);
/* The gearbox reaction T_gb for the forces F as it would be with the driving efficiency
 * (gear_eff = gear_eff_drive), in either power direction; 0 out of gear. Bit for bit the
 * reaction atd_mech_solve gives while driving. With the other constraints fixed, T_gb solves
 * (c_t + G^2 e c_w) T_gb = r, where c_t, c_w >= 0 are the turbine-side and wheel-side
 * compliances and r does not depend on the efficiency e: the sign of T_gb is the same for
 * e = eta and e = 1/eta, and this value decides the direction without depending on the
 * mode it is evaluated in. */
double atd_mech_gear_drive_reaction(const atd_mech *m, const double *F);
/* Kinetic energy 1/2 v^T M v [J]. */
double atd_mech_kinetic_energy(const atd_mech *m, const double *v);
/* 1 when coordinate i is dependent (frozen in the state) in the current modes. */
int atd_mech_dependent(const atd_mech *m, int i);
/* Projects v onto the active constraints preserving the generalized momentum of the free
 * motion (a plastic impact: M (v+ - v) = G^T mu, G v+ = 0, with the constraint rows as the
 * impulse directions: the gear's efficiency does not apply to an impact). *loss_J gets the
 * kinetic energy lost [J], >= 0 up to round-off (loss_J may be NULL). Solves its own system
 * G M^-1 G^T (an event-time operation), independent of atd_mech_factor. Returns 0, or -1
 * (v unchanged) when the active constraints are dependent. */
int atd_mech_project(const atd_mech *m, double *v, double *loss_J);
/* Engages constraint k at an event: activates it, refactors, projects v onto the active
 * constraints (atd_mech_project) and then sets coordinate zero_i, which the constraint holds
 * at rest, to exactly 0 (zero_i < 0: none). An engagement found a little late, with that
 * coordinate already past zero, is thus an impact, not a jump of one speed: the energy it
 * takes, added to *loss_J, is >= 0 up to round-off. Returns 0, or -1 if the constraints are
 * dependent (v unchanged, *loss_J too). */
int atd_mech_engage(atd_mech *m, atd_con k, double *v, int zero_i, double *loss_J);

#endif
