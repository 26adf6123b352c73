/* Bordered (KKT) mechanics shared by the rig and the driveline: see mech.h for the
 * formulation. Everything here works on fixed-size arrays: no allocation. */
#include <math.h>
#include <string.h>

#include "model/mech.h"

static int small_solve(int k, double a[ATD_KKT_MAX][ATD_KKT_MAX], int nrhs,
                       double rhs[ATD_KKT_MAX][ATD_KKT_MAX]);

void atd_mech_init(atd_mech *m, const atd_converter *tc, double extra_pump_inertia_kg_m2, int n,
                   double wheel_inertia_kg_m2)
{
    memset(m, 0, sizeof *m);
    m->n = n;
    for (int i = 0; i < 4; i++) {
        for (int j = 0; j < 4; j++) {
            m->mass[i][j] = tc->mass[i][j];
        }
    }
    m->mass[ATD_V_P][ATD_V_P] += extra_pump_inertia_kg_m2;
    if (n == 5) {
        m->mass[ATD_V_W][ATD_V_W] = wheel_inertia_kg_m2;
    }
    m->flow = ATD_FLOW_FORWARD;
    m->lock = ATD_LOCK_OPEN;
    m->lock_dir = 1;
    m->slip_unresolved = 0;
    m->stator_unresolved = 0;
    m->gear_ratio = 1.0;
    m->gear_eff = 1.0;
    m->gear_eff_drive = 1.0;
    /* M^-1, column by column (M is symmetric positive definite). */
    double a[ATD_KKT_MAX][ATD_KKT_MAX], e[ATD_KKT_MAX][ATD_KKT_MAX];
    for (int i = 0; i < n; i++) {
        for (int j = 0; j < n; j++) {
            a[i][j] = m->mass[i][j];
            e[i][j] = i == j;
        }
    }
    if (small_solve(n, a, n, e) == 0) {
        for (int i = 0; i < n; i++) {
            for (int j = 0; j < n; j++) {
                m->minv[i][j] = e[i][j];
            }
        }
    } else {
        m->minv_failed = 1;
    }
}

void atd_mech_constraint(const atd_mech *m, atd_con k, double g[ATD_V_MAX],
                         double b[ATD_V_MAX])
{
    memset(g, 0, sizeof(double) * ATD_V_MAX);
    memset(b, 0, sizeof(double) * ATD_V_MAX);
    switch (k) {
    case ATD_CON_STATOR:
        g[ATD_V_S] = b[ATD_V_S] = 1.0;
        break;
    case ATD_CON_FLOW:
        g[ATD_V_Q] = b[ATD_V_Q] = 1.0;
        break;
    case ATD_CON_LOCK:
        g[ATD_V_P] = b[ATD_V_P] = 1.0;
        g[ATD_V_T] = b[ATD_V_T] = -1.0;
        break;
    case ATD_CON_TURBINE:
        g[ATD_V_T] = b[ATD_V_T] = 1.0;
        break;
    case ATD_CON_GEAR:
        /* The reaction is the gearbox input torque T_gb: -T_gb on the turbine, and
         * G*eta*T_gb (driving) or G*T_gb/eta (coasting) on the wheel. */
        g[ATD_V_T] = 1.0;
        g[ATD_V_W] = -m->gear_ratio;
        b[ATD_V_T] = -1.0;
        b[ATD_V_W] = m->gear_ratio * m->gear_eff;
        break;
    case ATD_CON_WHEEL:
        g[ATD_V_W] = b[ATD_V_W] = 1.0;
        break;
    default:
        break;
    }
}

/* Solves a x = rhs for nrhs right-hand sides at once (x overwrites rhs) by Gaussian
 * elimination with partial pivoting; a (k x k, k <= ATD_KKT_MAX) is overwritten. Each row is
 * first scaled to a largest entry of 1, so that the test below does not depend on the units
 * of a row (a light stator beside a heavy vehicle); a pivot at or below 1e-13 then means
 * dependent rows: -1. */
static int small_solve(int k, double a[ATD_KKT_MAX][ATD_KKT_MAX], int nrhs,
                       double rhs[ATD_KKT_MAX][ATD_KKT_MAX])
{
    if (k < 1 || k > ATD_KKT_MAX) {
        return -1;
    }
    for (int r = 0; r < k; r++) {
        double rmax = 0.0;
        for (int c = 0; c < k; c++) {
            rmax = fmax(rmax, fabs(a[r][c]));
        }
        if (!(rmax > 0.0)) {
            return -1;
        }
        double inv = 1.0 / rmax;
        for (int c = 0; c < k; c++) {
            a[r][c] *= inv;
        }
        for (int j = 0; j < nrhs; j++) {
            rhs[r][j] *= inv;
        }
    }
    const double tiny = 1e-13;
    for (int c = 0; c < k; c++) {
        int p = c;
        for (int r = c + 1; r < k; r++) {
            if (fabs(a[r][c]) > fabs(a[p][c])) {
                p = r;
            }
        }
        if (!(fabs(a[p][c]) > tiny)) {
            return -1;
        }
        if (p != c) {
            for (int j = c; j < k; j++) {
                double t = a[c][j];
                a[c][j] = a[p][j];
                a[p][j] = t;
            }
            for (int j = 0; j < nrhs; j++) {
                double t = rhs[c][j];
                rhs[c][j] = rhs[p][j];
                rhs[p][j] = t;
            }
        }
        for (int r = c + 1; r < k; r++) {
            double f = a[r][c] / a[c][c];
            for (int j = c + 1; j < k; j++) {
                a[r][j] -= f * a[c][j];
            }
            for (int j = 0; j < nrhs; j++) {
                rhs[r][j] -= f * rhs[c][j];
            }
        }
    }
    for (int r = k - 1; r >= 0; r--) {
        for (int j = 0; j < nrhs; j++) {
            double v = rhs[r][j];
            for (int c = r + 1; c < k; c++) {
                v -= a[r][c] * rhs[c][j];
            }
            rhs[r][j] = v / a[r][r];
        }
    }
    return 0;
}

/* The rows g_k of the active constraints, in the fixed order of atd_con, with their reaction
 * columns b_k (either may be NULL); returns how many. */
static int active_rows(const atd_mech *m, double g[ATD_CON_COUNT][ATD_V_MAX],
                       double b[ATD_CON_COUNT][ATD_V_MAX], int *kind)
{
    int k = 0;
    for (int c = 0; c < ATD_CON_COUNT; c++) {
        if (m->active[c]) {
            double gc[ATD_V_MAX], bc[ATD_V_MAX];
            atd_mech_constraint(m, (atd_con)c, gc, bc);
            memcpy(g[k], gc, sizeof gc);
            if (b != NULL) {
                memcpy(b[k], bc, sizeof bc);
            }
            if (kind != NULL) {
                kind[k] = c;
            }
            k++;
        }
    }
    return k;
}

/* For the k constraint rows g and columns c: y_j = M^-1 c_j and the Schur complement
 * s = G M^-1 C (s[a][j] = g_a . y_j). */
static void schur(const atd_mech *m, int k, double g[ATD_CON_COUNT][ATD_V_MAX],
                  double c[ATD_CON_COUNT][ATD_V_MAX], double y[ATD_CON_COUNT][ATD_V_MAX],
                  double s[ATD_KKT_MAX][ATD_KKT_MAX])
{
    int n = m->n;
    for (int j = 0; j < k; j++) {
        for (int i = 0; i < n; i++) {
            double v = 0.0;
            for (int l = 0; l < n; l++) {
                v += m->minv[i][l] * c[j][l];
            }
            y[j][i] = v;
        }
    }
    for (int a = 0; a < k; a++) {
        for (int j = 0; j < k; j++) {
            double v = 0.0;
            for (int i = 0; i < n; i++) {
                v += g[a][i] * y[j][i];
            }
            s[a][j] = v;
        }
    }
}

/* Factors the bordered system of m's modes into m->sol, m->con_of_row and m->nk. */
static int factor_modes(atd_mech *m)
{
    /* M dv - B lambda = F, G dv = 0 by the Schur complement on the constant M^-1: with
     * Y = M^-1 B and S = G Y, lambda = L F with S L = -G M^-1, and dv = (M^-1 + Y L) F.
     * Only S (one row and column per active constraint) is factored at a mode change. */
    int n = m->n;
    double g[ATD_CON_COUNT][ATD_V_MAX], b[ATD_CON_COUNT][ATD_V_MAX];
    int k = active_rows(m, g, b, m->con_of_row);
    m->nk = n + k;
    double y[ATD_CON_COUNT][ATD_V_MAX]; /* y_j = M^-1 b_j */
    double sm[ATD_KKT_MAX][ATD_KKT_MAX], lm[ATD_KKT_MAX][ATD_KKT_MAX];
    schur(m, k, g, b, y, sm);
    for (int a = 0; a < k; a++) {
        for (int l = 0; l < n; l++) {
            double v = 0.0;
            for (int i = 0; i < n; i++) {
                v += g[a][i] * m->minv[i][l];
            }
            lm[a][l] = -v;
        }
    }
    if (k > 0 && small_solve(k, sm, n, lm) != 0) {
        return -1;
    }
    for (int i = 0; i < n; i++) {
        for (int l = 0; l < n; l++) {
            double v = m->minv[i][l];
            for (int j = 0; j < k; j++) {
                v += y[j][i] * lm[j][l];
            }
            m->sol[i][l] = v;
        }
    }
    for (int a = 0; a < k; a++) {
        for (int l = 0; l < n; l++) {
            m->sol[n + a][l] = lm[a][l];
        }
    }
    return 0;
}

/* The bordered row of the gear constraint in the current factorisation, or -1. */
static int gear_row(const atd_mech *m)
{
    for (int j = 0; j < m->nk - m->n; j++) {
        if (m->con_of_row[j] == ATD_CON_GEAR) {
            return m->n + j;
        }
    }
    return -1;
}

void atd_mech_copy_modes(atd_mech *to, const atd_mech *from)
{
    memcpy(to->active, from->active, sizeof to->active);
    to->flow = from->flow;
    to->lock = from->lock;
    to->lock_dir = from->lock_dir;
    to->stator_unresolved = from->stator_unresolved;
    to->slip_unresolved = from->slip_unresolved;
    to->gear_ratio = from->gear_ratio;
    to->gear_eff = from->gear_eff;
    to->gear_eff_drive = from->gear_eff_drive;
}

int atd_mech_modes_check(const atd_mech *m)
{
    for (int k = 0; k < ATD_CON_COUNT; k++) {
        if (m->active[k] != 0 && m->active[k] != 1) {
            return -1;
        }
    }
    int flags_ok = (m->stator_unresolved == 0 || m->stator_unresolved == 1) &&
                   (m->slip_unresolved == 0 || m->slip_unresolved == 1);
    int enums_ok = (int)m->flow >= (int)ATD_FLOW_REVERSE && (int)m->flow <= (int)ATD_FLOW_FORWARD &&
                   (int)m->lock >= (int)ATD_LOCK_OPEN && (int)m->lock <= (int)ATD_LOCK_LOCKED &&
                   m->lock_dir >= -1 && m->lock_dir <= 1;
    int gear_ok = isfinite(m->gear_ratio) && isfinite(m->gear_eff) && m->gear_eff > 0.0 &&
                  isfinite(m->gear_eff_drive) && m->gear_eff_drive > 0.0;
    return flags_ok && enums_ok && gear_ok ? 0 : -1;
}

int atd_mech_factor(atd_mech *m)
{
    if (m->minv_failed || factor_modes(m) != 0) {
        return -1;
    }
    memset(m->gear_drive_row, 0, sizeof m->gear_drive_row);
    int row = gear_row(m);
    if (row < 0) {
        return 0;
    }
    if (m->gear_eff == m->gear_eff_drive) {
        memcpy(m->gear_drive_row, m->sol[row], sizeof m->gear_drive_row);
        return 0;
    }
    /* Coasting: the same modes factored once more with the driving efficiency, for the
     * direction rule (an event-time cost). */
    atd_mech drive = *m;
    drive.gear_eff = m->gear_eff_drive;
    if (factor_modes(&drive) != 0) {
        return -1;
    }
    memcpy(m->gear_drive_row, drive.sol[row], sizeof m->gear_drive_row);
    return 0;
}

/* Row i of the solution for the right-hand side [F; 0]. */
static double sol_row(const atd_mech *m, int i, const double *F)
{
    double s = 0.0;
    for (int j = 0; j < m->n; j++) {
        s += m->sol[i][j] * F[j];
    }
    return s;
}

double atd_mech_gear_drive_reaction(const atd_mech *m, const double *F)
{
    /* The sum in the order of sol_row, so that it equals the driving reaction bit for bit. */
    double s = 0.0;
    for (int j = 0; j < m->n; j++) {
        s += m->gear_drive_row[j] * F[j];
    }
    return s;
}

void atd_mech_solve(const atd_mech *m, const double *F, double *dv, double *lambda)
{
    for (int i = 0; i < m->n; i++) {
        dv[i] = sol_row(m, i, F);
    }
    for (int k = 0; k < ATD_CON_COUNT; k++) {
        lambda[k] = 0.0;
    }
    for (int j = 0; j < m->nk - m->n; j++) {
        lambda[m->con_of_row[j]] = sol_row(m, m->n + j, F);
    }
}

/* Whether the lock-up constraint makes the pump (rather than the turbine) dependent: when
 * the turbine is already tied to the wheel or to the dynamometer. */
static int lock_drives_pump(const atd_mech *m)
{
    return m->active[ATD_CON_GEAR] || m->active[ATD_CON_TURBINE];
}

int atd_mech_dependent(const atd_mech *m, int i)
{
    switch (i) {
    case ATD_V_S:
        return m->active[ATD_CON_STATOR];
    case ATD_V_Q:
        return m->active[ATD_CON_FLOW];
    case ATD_V_W:
        return m->active[ATD_CON_WHEEL];
    case ATD_V_T:
        return m->active[ATD_CON_GEAR] || m->active[ATD_CON_TURBINE] ||
               (m->active[ATD_CON_LOCK] && !lock_drives_pump(m));
    case ATD_V_P:
        return m->active[ATD_CON_LOCK] && lock_drives_pump(m);
    default:
        return 0;
    }
}

void atd_mech_physical(const atd_mech *m, const double *x, double *v)
{
    for (int i = 0; i < m->n; i++) {
        v[i] = x[i];
    }
    if (m->active[ATD_CON_STATOR]) {
        v[ATD_V_S] = 0.0;
    }
    if (m->active[ATD_CON_FLOW]) {
        v[ATD_V_Q] = 0.0;
    }
    if (m->n == 5 && m->active[ATD_CON_WHEEL]) {
        v[ATD_V_W] = 0.0;
    }
    if (m->active[ATD_CON_GEAR]) {
        v[ATD_V_T] = m->gear_ratio * v[ATD_V_W];
    }
    if (m->active[ATD_CON_TURBINE]) {
        v[ATD_V_T] = 0.0;
    }
    if (m->active[ATD_CON_LOCK]) {
        if (lock_drives_pump(m)) {
            v[ATD_V_P] = v[ATD_V_T];
        } else {
            v[ATD_V_T] = v[ATD_V_P];
        }
    }
}

void atd_mech_store(const atd_mech *m, const double *v, double *x)
{
    for (int i = 0; i < m->n; i++) {
        x[i] = v[i];
    }
}

double atd_mech_kinetic_energy(const atd_mech *m, const double *v)
{
    /* 1/2 v.(M v): the rows of M v do not depend on one another, so they are summed side by
     * side instead of as one chain of n^2 additions (this runs at every event and every
     * output row). */
    double e = 0.0;
    for (int i = 0; i < m->n; i++) {
        double mv = 0.0;
        for (int j = 0; j < m->n; j++) {
            mv += m->mass[i][j] * v[j];
        }
        e += v[i] * mv;
    }
    return 0.5 * e;
}

int atd_mech_engage(atd_mech *m, atd_con k, double *v, int zero_i, double *loss_J)
{
    double before[ATD_V_MAX];
    memcpy(before, v, sizeof before);
    m->active[k] = 1;
    if (atd_mech_factor(m) != 0) {
        return -1;
    }
    if (atd_mech_project(m, v, NULL) != 0) {
        return -1;
    }
    if (zero_i >= 0) {
        v[zero_i] = 0.0;
    }
    /* The loss of the whole change, the zeroing included, as the energy of the velocity
     * jump, 1/2 dv^T M dv: for an M-orthogonal projection onto G v = 0 it equals the drop of
     * 1/2 v^T M v, and unlike that difference of two large numbers it cannot come out
     * negative by round-off, so an engagement never books a gain. */
    double dv[ATD_V_MAX] = {0};
    for (int i = 0; i < m->n; i++) {
        dv[i] = v[i] - before[i];
    }
    *loss_J += atd_mech_kinetic_energy(m, dv);
    return 0;
}

int atd_mech_project(const atd_mech *m, double *v, double *loss_J)
{
    /* An impulse of ideal constraints acts along their rows: M (v+ - v) = G^T mu, G v+ = 0,
     * the M-orthogonal projection v+ = v - M^-1 G^T (G M^-1 G^T)^-1 G v, which cannot add
     * kinetic energy. The gear's efficiency belongs to the torque it passes in steady
     * operation, not to an impact (with it the reaction columns differ from the rows, and a
     * projection along them could gain energy when coasting, where the wheel sees 1/eta). */
    int n = m->n;
    double g[ATD_CON_COUNT][ATD_V_MAX];
    if (loss_J != NULL) {
        *loss_J = 0.0;
    }
    int k = active_rows(m, g, NULL, NULL);
    if (k <= 0) {
        return 0;
    }
    double y[ATD_CON_COUNT][ATD_V_MAX]; /* y_j = M^-1 g_j */
    double sm[ATD_KKT_MAX][ATD_KKT_MAX], mu[ATD_KKT_MAX][ATD_KKT_MAX];
    schur(m, k, g, g, y, sm);
    for (int a = 0; a < k; a++) {
        double gv = 0.0;
        for (int i = 0; i < n; i++) {
            gv += g[a][i] * v[i];
        }
        mu[a][0] = gv;
    }
    if (small_solve(k, sm, 1, mu) != 0) {
        return -1; /* dependent constraints */
    }
    double before = loss_J != NULL ? atd_mech_kinetic_energy(m, v) : 0.0;
    for (int j = 0; j < k; j++) {
        for (int i = 0; i < n; i++) {
            v[i] -= y[j][i] * mu[j][0];
        }
    }
    if (loss_J != NULL) {
        *loss_J = before - atd_mech_kinetic_energy(m, v);
    }
    return 0;
}
