/* The driveline's memo of its last two evaluations (driveline_internal.h): the solvers ask
 * for the derivatives, the indicators and the outputs at the same point, and an event update
 * ends on the evaluation the solver asks for next; an evaluation is reused only for exactly
 * the arguments it was made with. */
#include <stdint.h>
#include <string.h>

#include "model/driveline_internal.h"

/* Whether n doubles are the same bit for bit: an evaluation is reused only for exactly the
 * arguments it was made with. */
int dl_same_bits(const double *a, const double *b, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        uint64_t ua, ub;
        memcpy(&ua, &a[i], sizeof ua);
        memcpy(&ub, &b[i], sizeof ub);
        if (ua != ub) {
            return 0;
        }
    }
    return 1;
}

/* The memo slot that holds (t, x), or NULL. */
dl_memo *dl_memo_find(driveline *d, double t, const double *x)
{
    dl_aux aux = aux_of(d, x);
    for (int k = 0; k < 2; k++) {
        dl_memo *m = &d->memo[k];
        if (m->valid && m->t == t && dl_same_bits(m->x, x, DX_E_ENGINE) &&
            dl_same_bits(&m->aux.integral_N, &aux.integral_N, 1) &&
            dl_same_bits(m->aux.lag_Nm, aux.lag_Nm, 2)) {
            return m;
        }
    }
    return NULL;
}

/* The slot a new evaluation goes to: the one not used last. */
dl_memo *dl_memo_take(driveline *d)
{
    dl_memo *m = &d->memo[d->memo_next];
    d->memo_next ^= 1;
    return m;
}

void dl_memo_clear(driveline *d)
{
    d->memo[0].valid = d->memo[1].valid = 0;
}

/* After an event update: the final pass's evaluation e becomes the memo for (t, x) when it
 * is the evaluation of that state, i.e. when x maps back to the speeds e was evaluated at
 * (the solvers' first call after an event asks for exactly this point). */
void dl_memo_seed(driveline *d, double t, const double *x, const dl_eval *e)
{
    double v[ATD_V_MAX];
    atd_mech_physical(&d->mech, x, v);
    if (dl_same_bits(v, e->v, ATD_V_MAX)) {
        dl_memo *m = dl_memo_take(d);
        m->e = *e;
        m->t = t;
        memcpy(m->x, x, sizeof m->x);
        m->aux = aux_of(d, x);
        m->valid = 1;
    }
}
