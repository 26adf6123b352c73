/* Serial N_Vector arithmetic compiled with the library, for the CVODE driver (cvode.c).
 *
 * Why: the SUNDIALS 6.4.1 libraries of Debian 12 are built without compiler optimisation
 * (their code keeps every variable on the stack). CVODE spends most of a step in vector
 * operations on the state vector (prediction from the Nordsieck history, Newton updates,
 * weighted norms, error weights, interpolated output), so with 17 states those dominated the
 * run time. The vectors here are ordinary NVECTOR_SERIAL vectors (layout, constructors and
 * array access unchanged); only the operations CVODE calls on its BDF, Newton, direct-solver
 * and root-finding paths are replaced by the loops below, which the compiler optimises. Each
 * has the semantics of its NVECTOR_SERIAL counterpart, including aliasing of the output with
 * an input (every loop reads the inputs of an entry before it writes that entry). Operations
 * not listed keep SUNDIALS' implementation. Together with this file, cvode.c is the only
 * place that includes SUNDIALS headers. */
#include <math.h>

#include "solver/cvode_vector.h"

static void v_linearsum(sunrealtype a, N_Vector x, sunrealtype b, N_Vector y, N_Vector z)
{
    sunindextype n = NV_LENGTH_S(z);
    const sunrealtype *xd = NV_DATA_S(x), *yd = NV_DATA_S(y);
    sunrealtype *zd = NV_DATA_S(z);
    for (sunindextype i = 0; i < n; i++) {
        zd[i] = a * xd[i] + b * yd[i];
    }
}

static void v_const(sunrealtype c, N_Vector z)
{
    sunindextype n = NV_LENGTH_S(z);
    sunrealtype *zd = NV_DATA_S(z);
    for (sunindextype i = 0; i < n; i++) {
        zd[i] = c;
    }
}

static void v_prod(N_Vector x, N_Vector y, N_Vector z)
{
    sunindextype n = NV_LENGTH_S(z);
    const sunrealtype *xd = NV_DATA_S(x), *yd = NV_DATA_S(y);
    sunrealtype *zd = NV_DATA_S(z);
    for (sunindextype i = 0; i < n; i++) {
        zd[i] = xd[i] * yd[i];
    }
}

static void v_div(N_Vector x, N_Vector y, N_Vector z)
{
    sunindextype n = NV_LENGTH_S(z);
    const sunrealtype *xd = NV_DATA_S(x), *yd = NV_DATA_S(y);
    sunrealtype *zd = NV_DATA_S(z);
    for (sunindextype i = 0; i < n; i++) {
        zd[i] = xd[i] / yd[i];
    }
}

static void v_scale(sunrealtype c, N_Vector x, N_Vector z)
{
    sunindextype n = NV_LENGTH_S(z);
    const sunrealtype *xd = NV_DATA_S(x);
    sunrealtype *zd = NV_DATA_S(z);
    for (sunindextype i = 0; i < n; i++) {
        zd[i] = c * xd[i];
    }
}

static void v_abs(N_Vector x, N_Vector z)
{
    sunindextype n = NV_LENGTH_S(z);
    const sunrealtype *xd = NV_DATA_S(x);
    sunrealtype *zd = NV_DATA_S(z);
    for (sunindextype i = 0; i < n; i++) {
        zd[i] = fabs(xd[i]);
    }
}

static void v_inv(N_Vector x, N_Vector z)
{
    sunindextype n = NV_LENGTH_S(z);
    const sunrealtype *xd = NV_DATA_S(x);
    sunrealtype *zd = NV_DATA_S(z);
    for (sunindextype i = 0; i < n; i++) {
        zd[i] = 1.0 / xd[i];
    }
}

static void v_addconst(N_Vector x, sunrealtype b, N_Vector z)
{
    sunindextype n = NV_LENGTH_S(z);
    const sunrealtype *xd = NV_DATA_S(x);
    sunrealtype *zd = NV_DATA_S(z);
    for (sunindextype i = 0; i < n; i++) {
        zd[i] = xd[i] + b;
    }
}

static sunrealtype v_maxnorm(N_Vector x)
{
    sunindextype n = NV_LENGTH_S(x);
    const sunrealtype *xd = NV_DATA_S(x);
    sunrealtype m = 0.0;
    for (sunindextype i = 0; i < n; i++) {
        m = fmax(m, fabs(xd[i]));
    }
    return m;
}

/* Four partial sums, so that the additions do not wait for each other (CVODE takes several
 * norms per step). */
static sunrealtype v_wrmsnorm(N_Vector x, N_Vector w)
{
    sunindextype n = NV_LENGTH_S(x);
    const sunrealtype *xd = NV_DATA_S(x), *wd = NV_DATA_S(w);
    sunrealtype s[4] = {0.0, 0.0, 0.0, 0.0};
    sunindextype i = 0;
    for (; i + 4 <= n; i += 4) {
        for (int k = 0; k < 4; k++) {
            sunrealtype p = xd[i + k] * wd[i + k];
            s[k] += p * p;
        }
    }
    for (; i < n; i++) {
        sunrealtype p = xd[i] * wd[i];
        s[0] += p * p;
    }
    return sqrt(((s[0] + s[1]) + (s[2] + s[3])) / (sunrealtype)n);
}

static sunrealtype v_min(N_Vector x)
{
    sunindextype n = NV_LENGTH_S(x);
    const sunrealtype *xd = NV_DATA_S(x);
    sunrealtype m = xd[0];
    for (sunindextype i = 1; i < n; i++) {
        m = fmin(m, xd[i]);
    }
    return m;
}

/* Vectors combined per pass of v_linearcombination: a BDF history has at most 6. */
#define V_COMBINE_CHUNK 8

/* z = sum_k c[k] X[k]: the interpolated output. The data pointers are gathered first, so the
 * inner loop runs over registers; z may be X[0] (as in NVECTOR_SERIAL). */
/* The signature is SUNDIALS' N_VLinearCombination, which takes c non-const. */
/* cppcheck-suppress constParameter */
/* NOLINTNEXTLINE(readability-non-const-parameter) */
static int v_linearcombination(int nvec, sunrealtype *c, N_Vector *X, N_Vector z)
{
    if (nvec < 1) {
        return -1;
    }
    sunindextype n = NV_LENGTH_S(z);
    sunrealtype *zd = NV_DATA_S(z);
    for (int k0 = 0; k0 < nvec; k0 += V_COMBINE_CHUNK) {
        int m = nvec - k0 < V_COMBINE_CHUNK ? nvec - k0 : V_COMBINE_CHUNK;
        const sunrealtype *xd[V_COMBINE_CHUNK];
        for (int k = 0; k < m; k++) {
            xd[k] = NV_DATA_S(X[k0 + k]);
        }
        for (sunindextype i = 0; i < n; i++) {
            sunrealtype s = k0 == 0 ? 0.0 : zd[i];
            for (int k = 0; k < m; k++) {
                s += c[k0 + k] * xd[k][i];
            }
            zd[i] = s;
        }
    }
    return 0;
}

/* Z[k] = a[k] x + Y[k]: the Nordsieck history update after a step. */
/* The signature is SUNDIALS' N_VScaleAddMulti, which takes a non-const. */
/* cppcheck-suppress constParameter */
/* NOLINTNEXTLINE(readability-non-const-parameter) */
static int v_scaleaddmulti(int nvec, sunrealtype *a, N_Vector x, N_Vector *Y, N_Vector *Z)
{
    if (nvec < 1) {
        return -1;
    }
    sunindextype n = NV_LENGTH_S(x);
    const sunrealtype *xd = NV_DATA_S(x);
    for (int k = 0; k < nvec; k++) {
        const sunrealtype *yd = NV_DATA_S(Y[k]);
        sunrealtype *zd = NV_DATA_S(Z[k]);
        for (sunindextype i = 0; i < n; i++) {
            zd[i] = a[k] * xd[i] + yd[i];
        }
    }
    return 0;
}

/* Z[k] = c[k] X[k]: rescaling the history when the step size changes. */
static int v_scalevectorarray(int nvec, sunrealtype *c, N_Vector *X, N_Vector *Z)
{
    if (nvec < 1) {
        return -1;
    }
    for (int k = 0; k < nvec; k++) {
        v_scale(c[k], X[k], Z[k]);
    }
    return 0;
}

int atd_cv_vector_use_fast_ops(N_Vector v)
{
    if (v == NULL || N_VGetVectorID(v) != SUNDIALS_NVEC_SERIAL) {
        return -1;
    }
    N_Vector_Ops o = v->ops;
    o->nvlinearsum = v_linearsum;
    o->nvconst = v_const;
    o->nvprod = v_prod;
    o->nvdiv = v_div;
    o->nvscale = v_scale;
    o->nvabs = v_abs;
    o->nvinv = v_inv;
    o->nvaddconst = v_addconst;
    o->nvmaxnorm = v_maxnorm;
    o->nvwrmsnorm = v_wrmsnorm;
    o->nvmin = v_min;
    o->nvlinearcombination = v_linearcombination;
    o->nvscaleaddmulti = v_scaleaddmulti;
    o->nvscalevectorarray = v_scalevectorarray;
    return 0;
}
