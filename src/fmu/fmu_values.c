/* The instance layer of atdrive's FMUs (fmu.h): the values by value reference, what Get reads
 * (outputs, states, derivatives, indicators, parameters) and what Set changes (parameters,
 * inputs). */
#include "fmu/fmu_internal.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "atdrive/status.h"

/* ---- values ------------------------------------------------------------------------------ */

static atd_fmu_status eval_outputs(atd_fmu *f)
{
    if (!f->y_valid) {
        int rc = f->wrap.ops->outputs(f, f->t, f->x, f->y);
        if (rc != 0) {
            return atd_fmu_model_fail(f, "the outputs", rc);
        }
        f->y_valid = 1;
    }
    return ATD_FMU_OK;
}

atd_fmu_status atd_fmu_eval_derivatives(atd_fmu *f)
{
    if (!f->dx_valid) {
        int rc = f->wrap.ops->derivatives(f, f->t, f->x, f->dx);
        if (rc < 0) {
            return atd_fmu_model_fail(f, "the derivatives", rc);
        }
        if (rc > 0) {
            atd_fmu_say(f, ATD_FMU_DISCARD, "logStatusDiscard",
                        "the derivatives at t = %.17g s cannot be evaluated at this state: %s",
                        f->t, atd_ctx_message(f->ctx));
            atd_ctx_clear(f->ctx);
            return ATD_FMU_DISCARD;
        }
        f->dx_valid = 1;
    }
    return ATD_FMU_OK;
}

atd_fmu_status atd_fmu_eval_indicators(atd_fmu *f)
{
    if (!f->g_valid && f->lay.ng > 0) {
        int rc = f->wrap.ops->event_indicators(f, f->t, f->x, f->g);
        if (rc != 0) {
            return atd_fmu_model_fail(f, "the event indicators", rc);
        }
    }
    f->g_valid = 1;
    return ATD_FMU_OK;
}

/* The kind of the variable vr: 'r', 'i', 'b', or 0 for none. */
static char kind_of(const atd_fmu *f, unsigned vr)
{
    if (vr < f->lay.p0) {
        return 'r';
    }
    if (vr >= f->lay.count) {
        return 0;
    }
    atd_param_kind k = f->pinfo[vr - f->lay.p0].kind;
    if (k == ATD_PARAM_BOOL) {
        return 'b';
    }
    return k == ATD_PARAM_INT || k == ATD_PARAM_LONG ? 'i' : 'r';
}

static const char *kind_word(char kind)
{
    return kind == 'r' ? "real" : kind == 'i' ? "integer" : "boolean";
}

static atd_fmu_status check_refs(atd_fmu *f, char kind, const unsigned *vr, size_t n,
                                 const void *v, const char *what)
{
    if (n > 0 && (vr == NULL || v == NULL)) {
        return atd_fmu_fail(f, "%s: null value reference or value array for %zu values", what, n);
    }
    for (size_t i = 0; i < n; i++) {
        char k = kind_of(f, vr[i]);
        if (k == 0) {
            return atd_fmu_fail(f, "%s: unknown value reference %u (this FMU has 0 to %u)", what,
                                vr[i], f->lay.count - 1);
        }
        if (k != kind) {
            return atd_fmu_fail(f, "%s: value reference %u is a %s variable, not a %s one", what,
                                vr[i], kind_word(k), kind_word(kind));
        }
    }
    return ATD_FMU_OK;
}

static int in_block(unsigned vr, unsigned lo, size_t n, size_t *index)
{
    if (vr >= lo && vr < lo + n) {
        *index = vr - lo;
        return 1;
    }
    return 0;
}

atd_fmu_status atd_fmu_get(atd_fmu *f, char kind, const unsigned *vr, size_t n, double *v)
{
    if (atd_fmu_allowed(f, ~(IN(ST_INSTANTIATED)), "Get") != ATD_FMU_OK ||
        check_refs(f, kind, vr, n, v, "Get") != ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    if (f->st == ST_INIT && atd_fmu_ensure_initialized(f) != ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    atd_fmu_status status = ATD_FMU_OK;
    for (size_t i = 0; i < n && status == ATD_FMU_OK; i++) {
        size_t k = 0;
        if (vr[i] == 0) {
            v[i] = f->t;
        } else if (in_block(vr[i], f->lay.y0, f->lay.ny, &k)) {
            status = eval_outputs(f);
            v[i] = f->y[k];
        } else if (in_block(vr[i], f->lay.u0, f->lay.nu, &k)) {
            v[i] =
                f->conn[k] || f->uprof[k] == NULL ? f->u[k] : atd_profile_eval(f->uprof[k], f->t);
        } else if (in_block(vr[i], f->lay.x0, f->lay.nx, &k)) {
            v[i] = f->x[k];
        } else if (in_block(vr[i], f->lay.dx0, f->lay.nx, &k)) {
            status = atd_fmu_eval_derivatives(f);
            v[i] = f->dx[k];
        } else if (in_block(vr[i], f->lay.g0, f->lay.ng, &k)) {
            status = atd_fmu_eval_indicators(f);
            v[i] = f->g[k];
        } else if (in_block(vr[i], f->lay.p0, f->lay.np, &k)) {
            if (f->pset[k]) {
                v[i] = f->pval[k];
            } else if (atd_assembly_get_param_at(f->a, k, &v[i]) != ATD_OK) {
                status = atd_fmu_model_fail(f, "reading a parameter", -1);
            }
        }
    }
    return status;
}

static atd_fmu_status set_param(atd_fmu *f, size_t k, double value)
{
    const atd_param_info *p = &f->pinfo[k];
    int before = (IN(f->st) & (IN(ST_INSTANTIATED) | IN(ST_INIT))) != 0;
    if (!before && !p->tunable) {
        return atd_fmu_fail(f,
                            "parameter %s is fixed: it can be set before ExitInitializationMode "
                            "only (now in %s)",
                            p->name, atd_fmu_st_names[f->st]);
    }
    if (!before && f->st != ST_EVENT && f->st != ST_STEP) {
        return atd_fmu_fail(f,
                            "parameter %s is tunable: it can change in event mode (model "
                            "exchange) or between communication steps (co-simulation), not in %s",
                            p->name, atd_fmu_st_names[f->st]);
    }
    int open_lo = p->min_open ? value <= p->min : value < p->min;
    int open_hi = p->max_open ? value >= p->max : value > p->max;
    if (!isfinite(value) || open_lo || open_hi) {
        return atd_fmu_fail(f, "parameter %s = %.17g: out of range; allowed %s%.17g, %.17g%s %s",
                            p->name, value, p->min_open ? "(" : "[", p->min, p->max,
                            p->max_open ? ")" : "]", p->unit);
    }
    if (p->kind != ATD_PARAM_REAL && value != floor(value)) {
        return atd_fmu_fail(f, "parameter %s = %.17g: must be %s", p->name, value,
                            p->kind == ATD_PARAM_BOOL ? "false or true" : "an integer");
    }
    double current = 0.0;
    if (f->pset[k]) {
        current = f->pval[k];
    } else if (atd_assembly_get_param_at(f->a, k, &current) != ATD_OK) {
        return atd_fmu_model_fail(f, "reading a parameter", -1);
    }
    /* Setting a parameter to the value it has (the start value of modelDescription.xml, say)
     * changes nothing, so that the run stays the scenario's bit for bit. */
    if (value == current) {
        return ATD_FMU_OK;
    }
    if (!before) {
        /* A tunable parameter during the run: the assembly rebuilt with it, its modes kept;
         * a discontinuity of the equations, so the next step or event update starts as a run
         * does (the initial event iteration, the integrator started again). */
        const char *name = p->name;
        if (atd_assembly_set_params(f->a, 1, &name, &value) != ATD_OK) {
            atd_fmu_status s = atd_fmu_fail(f, "parameter %s = %.17g at t = %.17g s: %s", p->name,
                                            value, f->t, atd_ctx_message(f->ctx));
            atd_ctx_clear(f->ctx);
            return s;
        }
        atd_fmu_wrap_model(f);
        atd_fmu_invalidate(f);
        f->fx_restart = 1;
        if (!f->cs) {
            f->first_update = 1;
        }
    } else {
        f->built_dirty = 1;
    }
    f->pval[k] = value;
    f->pset[k] = 1;
    return ATD_FMU_OK;
}

static atd_fmu_status set_input(atd_fmu *f, size_t k, double value)
{
    const atd_model *m = atd_fmu_inner(f);
    const atd_var *var = &m->input_vars[k];
    const atd_input_info *info = &m->input_info[k];
    if (f->st == ST_TERMINATED || f->st == ST_ERROR) {
        return atd_fmu_fail(f, "input %s cannot be set in %s", var->name, atd_fmu_st_names[f->st]);
    }
    if (info->discrete && f->st == ST_CONTINUOUS) {
        return atd_fmu_fail(f,
                            "input %s is discrete: it can change in event mode only (FMI model "
                            "exchange), not in continuous-time mode",
                            var->name);
    }
    if (!isfinite(value) || value < info->min || value > info->max ||
        (info->discrete && value != info->min && value != info->max)) {
        return atd_fmu_fail(f, "input %s = %.17g at t = %.17g s: allowed %s %.17g%s%.17g%s %s",
                            var->name, value, f->t, info->discrete ? "the values" : "[", info->min,
                            info->discrete ? " and " : ", ", info->max, info->discrete ? "" : "]",
                            var->unit);
    }
    if (!f->conn[k] || (info->discrete && f->u[k] != value)) {
        /* A discrete input's change acts through the initial update of a new segment; an
         * input connected for the first time changes where the inputs and their time events
         * come from. */
        f->fx_restart = 1;
    }
    f->u[k] = value;
    f->conn[k] = 1;
    f->any_conn = 1;
    atd_fmu_invalidate(f);
    return ATD_FMU_OK;
}

atd_fmu_status atd_fmu_set(atd_fmu *f, char kind, const unsigned *vr, size_t n, const double *v)
{
    if (check_refs(f, kind, vr, n, v, "Set") != ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    for (size_t i = 0; i < n; i++) {
        size_t k = 0;
        atd_fmu_status s = ATD_FMU_OK;
        if (in_block(vr[i], f->lay.u0, f->lay.nu, &k)) {
            s = set_input(f, k, v[i]);
        } else if (in_block(vr[i], f->lay.p0, f->lay.np, &k)) {
            s = set_param(f, k, v[i]);
        } else {
            s = atd_fmu_fail(f,
                             "Set: value reference %u is not an input or a parameter (it is "
                             "calculated by the FMU)",
                             vr[i]);
        }
        if (s != ATD_FMU_OK) {
            return s;
        }
    }
    return ATD_FMU_OK;
}
