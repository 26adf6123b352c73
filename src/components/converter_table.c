/* Table torque converter (docs/model.md section 1b): the steady characteristic as a table
 * over the speed ratio, the model of Simscape Driveline's Torque Converter block (MathWorks,
 * Simscape Driveline reference, "Torque Converter") and of VECTO's torque converter
 * characteristic (.vtcc, VECTO user manual):
 *
 *   SR = w_t / w_p
 *   T_p = K*(SR) * w_p * |w_p|            pump torque into the converter
 *   T_t = TR(SR) * T_p                    torque delivered to the turbine
 *   P_loss = T_p w_p - T_t w_t = T_p w_p (1 - SR TR)     (>= 0 at every row, checked)
 *
 * K* = T_p/w_p^2 (Simscape's "ratio of impeller torque to square of speed", VECTO's input
 * torque at the reference speed over that speed squared) is signed: positive in drive,
 * negative in coast (the turbine drives the pump, SR > 1), zero where no torque is
 * transmitted (the dynamic model's dead band near SR = 1), so it is defined everywhere,
 * where the capacity factor K = w_p/sqrt|T_p| is infinite at zero torque. K* and TR are
 * linear in SR between the rows (VECTO interpolates its columns linearly, Simscape's block
 * by default too) and constant beyond the ends (Simscape's "nearest" extrapolation), so the
 * torques are continuous in the speeds and equal the table exactly at its rows. A first-order
 * lag on both torques, when the scenario asks for one, lives in the assembly (two states). */
#include <math.h>

#include "atdrive/converter_table.h"
#include "atdrive/status.h"

/* The loss P/w_p^2 = K*(1 - SR TR) at the weight f of the segment from row i to row i + 1. */
static double segment_loss(const atd_converter_table *t, size_t i, double f)
{
    double sr = t->speed_ratio[i] + f * (t->speed_ratio[i + 1] - t->speed_ratio[i]);
    double c = t->torque_coeff[i] + f * (t->torque_coeff[i + 1] - t->torque_coeff[i]);
    double tr = t->torque_ratio[i] + f * (t->torque_ratio[i + 1] - t->torque_ratio[i]);
    return c * (1.0 - sr * tr);
}

/* Whether the loss is >= 0 all along the segment from row i to row i + 1, where both rows
 * have a loss >= 0. K* is linear in the weight f and 1 - SR TR quadratic, so the loss changes
 * sign only at their roots: it is tested between each two of them. A loss below zero by
 * round-off (1e-12 of the torque coefficient) is none. */
static int segment_passive(const atd_converter_table *t, size_t i)
{
    double s0 = t->speed_ratio[i], ds = t->speed_ratio[i + 1] - s0;
    double r0 = t->torque_ratio[i], dr = t->torque_ratio[i + 1] - r0;
    double c0 = t->torque_coeff[i], c1 = t->torque_coeff[i + 1];
    double f[6] = {0.0, 1.0};
    size_t n = 2;
    if (c0 != c1) {
        f[n++] = c0 / (c0 - c1);
    }
    /* 1 - SR TR = a f^2 + b f + c. */
    double a = -ds * dr, b = -(s0 * dr + ds * r0), c = 1.0 - s0 * r0;
    if (a != 0.0) {
        double disc = b * b - 4.0 * a * c;
        if (disc >= 0.0) {
            f[n++] = (-b - sqrt(disc)) / (2.0 * a);
            f[n++] = (-b + sqrt(disc)) / (2.0 * a);
        }
    } else if (b != 0.0) {
        f[n++] = -c / b;
    }
    /* Sorted, inside [0, 1]. */
    for (size_t k = 0; k < n; k++) {
        f[k] = fmin(1.0, fmax(0.0, f[k]));
        for (size_t j = k; j > 0 && f[j] < f[j - 1]; j--) {
            double x = f[j];
            f[j] = f[j - 1];
            f[j - 1] = x;
        }
    }
    double scale = fmax(fabs(c0), fabs(c1));
    for (size_t k = 0; k + 1 < n; k++) {
        if (f[k + 1] > f[k] && segment_loss(t, i, 0.5 * (f[k] + f[k + 1])) < -1e-12 * scale) {
            return 0;
        }
    }
    return 1;
}

int atd_converter_table_check(atd_ctx *ctx, const atd_converter_table *t, size_t *bad_row)
{
    if (bad_row != NULL) {
        *bad_row = 0;
    }
    if (t->n < 2 || t->n > ATD_CONVERTER_TABLE_MAX_ROWS) {
        return atd_ctx_error(ctx, ATD_ERR_RANGE,
                             "converter table: %zu rows; allowed 2 to %d", t->n,
                             ATD_CONVERTER_TABLE_MAX_ROWS);
    }
    for (size_t i = 0; i < t->n; i++) {
        double sr = t->speed_ratio[i], tr = t->torque_ratio[i], c = t->torque_coeff[i];
        size_t row = i + 1;
        if (bad_row != NULL) {
            *bad_row = row;
        }
        if (!isfinite(sr) || !isfinite(tr) || !isfinite(c)) {
            return atd_ctx_error(ctx, ATD_ERR_RANGE,
                                 "converter table row %zu: a value is not finite (SR %g, TR %g, "
                                 "K* %g N m s^2/rad^2)", row, sr, tr, c);
        }
        if (sr < -1.0 || sr > 10.0) {
            return atd_ctx_error(ctx, ATD_ERR_RANGE,
                                 "converter table row %zu: speed ratio %.9g; allowed [-1, 10]",
                                 row, sr);
        }
        if (i > 0 && !(sr > t->speed_ratio[i - 1])) {
            return atd_ctx_error(ctx, ATD_ERR_RANGE,
                                 "converter table row %zu: speed ratio %.9g %s the row before "
                                 "(%.9g); the speed ratios must increase strictly",
                                 row, sr, sr == t->speed_ratio[i - 1] ? "repeats" : "is below",
                                 t->speed_ratio[i - 1]);
        }
        if (tr < 0.0 || tr > 10.0) {
            return atd_ctx_error(ctx, ATD_ERR_RANGE,
                                 "converter table row %zu (SR %.9g): torque ratio %.9g; allowed "
                                 "[0, 10]", row, sr, tr);
        }
        /* The loss T_p w_p (1 - SR TR) must not be negative: a row that breaks it makes
         * the converter a source of energy. */
        if ((c > 0.0 && sr * tr > 1.0) || (c < 0.0 && sr * tr < 1.0)) {
            return atd_ctx_error(ctx, ATD_ERR_RANGE,
                                 "converter table row %zu (SR %.9g): SR*TR = %.9g with the pump "
                                 "torque %s: the converter would deliver more power than it "
                                 "takes; allowed SR*TR <= 1 in drive (pump torque > 0), >= 1 in "
                                 "coast (pump torque < 0)",
                                 row, sr, sr * tr, c > 0.0 ? "> 0 (drive)" : "< 0 (coast)");
        }
    }
    for (size_t i = 0; i + 1 < t->n; i++) {
        if (!segment_passive(t, i)) {
            if (bad_row != NULL) {
                *bad_row = i + 2;
            }
            return atd_ctx_error(ctx, ATD_ERR_RANGE,
                                 "converter table rows %zu to %zu (SR %.9g to %.9g): between "
                                 "them the interpolated pump torque and SR*TR make the converter "
                                 "deliver more power than it takes (K* (1 - SR*TR) < 0); add a "
                                 "row between them, or give the rows torques and torque ratios "
                                 "that pass the coupling point together",
                                 i + 1, i + 2, t->speed_ratio[i], t->speed_ratio[i + 1]);
        }
    }
    /* Beyond the last row the table holds that row's K* and TR: a pump torque > 0 there would
     * meet SR*TR > 1 once SR exceeds 1/TR. (Below the first row, at SR <= 0, 1 - SR*TR only
     * grows, and the first row's loss is >= 0.) */
    size_t last = t->n - 1;
    if (t->torque_coeff[last] > 0.0 && t->torque_ratio[last] > 0.0) {
        if (bad_row != NULL) {
            *bad_row = t->n;
        }
        return atd_ctx_error(ctx, ATD_ERR_RANGE,
                             "converter table row %zu (SR %.9g, the last): the pump torque is "
                             "> 0 there, and the table keeps the last row's values beyond it, "
                             "where SR*TR exceeds 1 and the converter would deliver more power "
                             "than it takes; add coast rows (SR > 1, pump torque < 0, as "
                             "`atdrive map --sr-max 2` writes them) or end the table with a "
                             "row that transmits no torque", t->n, t->speed_ratio[last]);
    }
    if (bad_row != NULL) {
        *bad_row = 0;
    }
    if (t->speed_ratio[0] > 0.0 || t->speed_ratio[t->n - 1] < 1.0) {
        return atd_ctx_error(ctx, ATD_ERR_RANGE,
                             "converter table: speed ratios %.9g to %.9g; the table must cover "
                             "0 (stall) to 1 (drive); rows above 1 (coast) are optional",
                             t->speed_ratio[0], t->speed_ratio[t->n - 1]);
    }
    return ATD_OK;
}

void atd_converter_table_eval(const atd_converter_table *t, double w_p, double w_t,
                              double *pump_Nm, double *turbine_Nm)
{
    if (w_p == 0.0) {
        *pump_Nm = *turbine_Nm = 0.0;
        return;
    }
    double sr = w_t / w_p;
    size_t n = t->n;
    double c, tr;
    if (!(sr > t->speed_ratio[0])) {
        c = t->torque_coeff[0];
        tr = t->torque_ratio[0];
    } else if (sr >= t->speed_ratio[n - 1]) {
        c = t->torque_coeff[n - 1];
        tr = t->torque_ratio[n - 1];
    } else {
        /* The segment [lo, lo + 1] holding sr: speed_ratio[lo] < sr <= speed_ratio[lo + 1]
         * (sr at a row is the end of its segment, where the weight is exactly 1). */
        size_t lo = 0, hi = n - 1;
        while (hi - lo > 1) {
            size_t mid = lo + (hi - lo) / 2;
            if (t->speed_ratio[mid] < sr) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        double s0 = t->speed_ratio[lo], s1 = t->speed_ratio[hi];
        if (sr == s1) {
            c = t->torque_coeff[hi];
            tr = t->torque_ratio[hi];
        } else {
            double f = (sr - s0) / (s1 - s0);
            c = t->torque_coeff[lo] + f * (t->torque_coeff[hi] - t->torque_coeff[lo]);
            tr = t->torque_ratio[lo] + f * (t->torque_ratio[hi] - t->torque_ratio[lo]);
        }
    }
    *pump_Nm = c * w_p * fabs(w_p);
    *turbine_Nm = tr * *pump_Nm;
}
