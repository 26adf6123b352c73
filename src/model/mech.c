/* Bordered (KKT) mechanics shared by the rig and the driveline: see mech.h for the
 * formulation. Everything here works on fixed-size arrays: no allocation. */
#include <math.h>
#include <string.h>

#include "model/mech.h"

void atd_mech_init(atd_mech *m, const atd_tc *tc, double extra_pump_inertia_kg_m2, int n,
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
    m->gear_ratio = 1.0;
    m->gear_eff = 1.0;
}

/* Constraint row g_k and reaction column b_k of kind k. */
static void con_vectors(const atd_mech *m, int k, double g[ATD_V_MAX], double b[ATD_V_MAX])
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

int atd_mech_factor(atd_mech *m)
{
    int n = m->n;
    int nk = n;
    double (*a)[ATD_KKT_MAX] = m->lu;
    memset(m->lu, 0, sizeof m->lu);
    for (int i = 0; i < n; i++) {
        for (int j = 0; j < n; j++) {
            a[i][j] = m->mass[i][j];
        }
    }
    for (int k = 0; k < ATD_CON_COUNT; k++) {
        if (!m->active[k]) {
            continue;
        }
        double g[ATD_V_MAX], b[ATD_V_MAX];
        con_vectors(m, k, g, b);
        for (int i = 0; i < n; i++) {
            a[i][nk] = -b[i]; /* M dv - B lambda = F */
            a[nk][i] = g[i];
        }
        m->con_of_row[nk - n] = k;
        nk++;
    }
    m->nk = nk;
    /* LU with partial pivoting, in place. */
    for (int c = 0; c < nk; c++) {
        int p = c;
        for (int r = c + 1; r < nk; r++) {
            if (fabs(a[r][c]) > fabs(a[p][c])) {
                p = r;
            }
        }
        m->piv[c] = p;
        if (a[p][c] == 0.0) {
            return -1;
        }
        if (p != c) {
            for (int j = 0; j < nk; j++) {
                double t = a[c][j];
                a[c][j] = a[p][j];
                a[p][j] = t;
            }
        }
        for (int r = c + 1; r < nk; r++) {
            double f = a[r][c] / a[c][c];
            a[r][c] = f;
            for (int j = c + 1; j < nk; j++) {
                a[r][j] -= f * a[c][j];
            }
        }
    }
    /* The solution operator: the n right-hand sides e_j at once, each with the operations
     * lu_solve would do, so that the loop overhead and the pivot rows are shared. */
    double (*e)[ATD_V_MAX] = m->sol;
    memset(m->sol, 0, sizeof m->sol);
    for (int j = 0; j < n; j++) {
        e[j][j] = 1.0;
    }
    for (int c = 0; c < nk; c++) {
        int p = m->piv[c];
        if (p != c) {
            for (int j = 0; j < n; j++) {
                double t = e[c][j];
                e[c][j] = e[p][j];
                e[p][j] = t;
            }
        }
    }
    for (int r = 1; r < nk; r++) {
        for (int k = 0; k < r; k++) {
            for (int j = 0; j < n; j++) {
                e[r][j] -= a[r][k] * e[k][j];
            }
        }
    }
    for (int r = nk - 1; r >= 0; r--) {
        for (int k = r + 1; k < nk; k++) {
            for (int j = 0; j < n; j++) {
                e[r][j] -= a[r][k] * e[k][j];
            }
        }
        for (int j = 0; j < n; j++) {
            e[r][j] /= a[r][r];
        }
    }
    return 0;
}

static void lu_solve(const atd_mech *m, double *rhs)
{
    int nk = m->nk;
    const double (*a)[ATD_KKT_MAX] = m->lu;
    for (int c = 0; c < nk; c++) {
        int p = m->piv[c];
        if (p != c) {
            double t = rhs[c];
            rhs[c] = rhs[p];
            rhs[p] = t;
        }
    }
    for (int r = 1; r < nk; r++) {
        double s = rhs[r];
        for (int j = 0; j < r; j++) {
            s -= a[r][j] * rhs[j];
        }
        rhs[r] = s;
    }
    for (int r = nk - 1; r >= 0; r--) {
        double s = rhs[r];
        for (int j = r + 1; j < nk; j++) {
            s -= a[r][j] * rhs[j];
        }
        rhs[r] = s / a[r][r];
    }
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
    double e = 0.0;
    for (int i = 0; i < m->n; i++) {
        for (int j = 0; j < m->n; j++) {
            e += v[i] * m->mass[i][j] * v[j];
        }
    }
    return 0.5 * e;
}

double atd_mech_project(const atd_mech *m, double *v)
{
    double before = atd_mech_kinetic_energy(m, v);
    double rhs[ATD_KKT_MAX] = {0};
    for (int j = 0; j < m->nk - m->n; j++) {
        double g[ATD_V_MAX], b[ATD_V_MAX];
        con_vectors(m, m->con_of_row[j], g, b);
        double gv = 0.0;
        for (int i = 0; i < m->n; i++) {
            gv += g[i] * v[i];
        }
        rhs[m->n + j] = -gv;
    }
    lu_solve(m, rhs);
    for (int i = 0; i < m->n; i++) {
        v[i] += rhs[i];
    }
    return before - atd_mech_kinetic_energy(m, v);
}
