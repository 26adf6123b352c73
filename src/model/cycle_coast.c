/* Coasting in neutral over a cycle (atd_cycle_coast_selector): the selector profile of a
 * driver who shifts to N whenever the trace needs a negative wheel torque. The wheel torque
 * is the backward mode's (the trace's mean power over each interval, over the wheel speed),
 * so that the road load and the inertia are reckoned by one piece of code. */
#include <stdlib.h>

#include "atdrive/backward.h"
#include "atdrive/cycle.h"
#include "atdrive/status.h"

typedef struct coast {
    atd_profile p;
    double min_speed_m_s, now;
} coast;

/* Appends the step to `want` at t (or, at the profile's first time, changes its value). */
static void set_at(coast *k, double t, double want)
{
    if (want == k->now) {
        return;
    }
    if (t == k->p.t_s[0]) {
        k->p.value[0] = want;
    } else {
        k->p.t_s[k->p.n] = t;
        k->p.value[k->p.n++] = k->now;
        k->p.t_s[k->p.n] = t;
        k->p.value[k->p.n++] = want;
    }
    k->now = want;
}

static int on_step(void *user, const atd_backward_row *r)
{
    coast *k = user;
    int lift_off = r->wheel_torque_Nm < 0.0 && r->speed_m_s >= k->min_speed_m_s;
    set_at(k, r->t0_s, lift_off ? ATD_SELECTOR_NEUTRAL : ATD_SELECTOR_DRIVE);
    return 0;
}

int atd_cycle_coast_selector(atd_ctx *ctx, const atd_cycle *c, const atd_scenario *s,
                             double min_speed_m_s, atd_profile *out)
{
    if (!(min_speed_m_s >= 0.0 && min_speed_m_s <= 100.0)) {
        return atd_ctx_error(ctx, ATD_ERR_RANGE, "coasting in neutral from %g m/s: allowed "
                             "[0, 100] m/s", min_speed_m_s);
    }
    int rc = atd_cycle_validate(ctx, c);
    if (rc != ATD_OK) {
        return rc;
    }
    /* The trace's own intervals are the steps: one change at most at each point, and the
     * first point. */
    size_t cap = 1 + 2 * c->n;
    coast k = {{0, malloc(cap * sizeof(double)), malloc(cap * sizeof(double))},
               min_speed_m_s, ATD_SELECTOR_DRIVE};
    atd_backward_map *m = NULL;
    if (k.p.t_s == NULL || k.p.value == NULL) {
        rc = atd_ctx_error(ctx, ATD_ERR_NOMEM, "out of memory for the coasting selector of "
                           "cycle %s", c->name);
    } else if ((m = atd_backward_map_create(ctx, s)) == NULL) {
        rc = atd_ctx_status(ctx);
    }
    if (rc == ATD_OK) {
        k.p.t_s[0] = c->t_s[0];
        k.p.value[0] = ATD_SELECTOR_DRIVE;
        k.p.n = 1;
        atd_backward_result *res = malloc(sizeof *res);
        rc = res != NULL ? atd_backward_run(ctx, m, c, s, 0.0, on_step, &k, res)
                         : atd_ctx_error(ctx, ATD_ERR_NOMEM, "out of memory");
        free(res);
    }
    atd_backward_map_destroy(m);
    if (rc != ATD_OK) {
        atd_profile_free(&k.p);
        return rc;
    }
    atd_profile_free(out);
    *out = k.p;
    return ATD_OK;
}
