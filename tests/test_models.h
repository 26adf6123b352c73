/* Small hybrid models for the event tests of both solvers (test_solver.c for CVODE,
 * test_fixed_step.c for the fixed-step mode), so that both check the same behaviour. */
#ifndef ATD_TEST_MODELS_H
#define ATD_TEST_MODELS_H

#include <stdio.h>

#include "atdrive/model.h"

/* ---- a relay that switches at the same instant without end ---------------------------- */

typedef struct relay {
    int up; /* x' = +1 when up, -1 when down */
} relay;

static inline int relay_derivatives(void *self, double t, const double *x, double *dxdt)
{
    const relay *r = self;
    (void)t;
    (void)x;
    dxdt[0] = r->up ? 1.0 : -1.0;
    return 0;
}

static inline int relay_indicators(void *self, double t, const double *x, double *g)
{
    (void)self;
    (void)t;
    g[0] = x[0] - 1.0;
    return 0;
}

/* Switches on the side it is about to leave: above 1 it drives down, below 1 up. On the
 * surface x = 1 the two modes push towards each other (a sliding mode the model does not
 * resolve), so every update causes the next crossing. */
static inline int relay_update(void *self, double t, double *x, const int *roots, int *changed)
{
    relay *r = self;
    (void)t;
    *changed = 0;
    if (roots != NULL && roots[0] != 0) {
        r->up = !r->up;
        /* Leave the state a hair on the far side, as an imprecise root would. */
        x[0] = r->up ? 1.0 - 1e-15 : 1.0 + 1e-15;
        *changed = 1;
    }
    return 0;
}

static inline void relay_mode(void *self, char *buf, size_t len)
{
    const relay *r = self;
    snprintf(buf, len, "relay %s", r->up ? "up" : "down");
}

static inline const atd_model_ops *relay_ops(void)
{
    static const atd_model_ops ops = {
        .derivatives = relay_derivatives,
        .event_indicators = relay_indicators,
        .event_update = relay_update,
        .describe_mode = relay_mode,
    };
    return &ops;
}

/* ---- an indicator that starts at zero and comes back within the first step ------------ */

/* g = t (w - t): exactly zero at t = 0, positive, back through zero at t = w. A solver that
 * takes its first step beyond w must see that the indicator left zero upwards (both look a
 * tenth of the first step in, CVODE's rule) and report the return as a downward crossing;
 * a return before that tenth stays unseen on either. The state is constant, so a forced
 * first step passes the error test as it is. */
typedef struct zero_start {
    double w_s;
    int n_events, dir;
    double t_event;
} zero_start;

static inline int zero_start_derivatives(void *self, double t, const double *x, double *dxdt)
{
    (void)self;
    (void)t;
    (void)x;
    dxdt[0] = 0.0;
    return 0;
}

static inline int zero_start_indicators(void *self, double t, const double *x, double *g)
{
    const zero_start *z = self;
    (void)x;
    g[0] = t * (z->w_s - t);
    return 0;
}

static inline int zero_start_update(void *self, double t, double *x, const int *roots,
                                    int *changed)
{
    zero_start *z = self;
    (void)x;
    *changed = 0;
    if (roots != NULL && roots[0] != 0) {
        z->n_events++;
        z->dir = roots[0];
        z->t_event = t;
    }
    return 0;
}

static inline const atd_model_ops *zero_start_ops(void)
{
    static const atd_model_ops ops = {
        .derivatives = zero_start_derivatives,
        .event_indicators = zero_start_indicators,
        .event_update = zero_start_update,
    };
    return &ops;
}

#endif
