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
