/* The instance layer's internals (private to src/fmu): the instance, its states, and the
 * helpers that its files share. fmu.c holds the messages, the instance's model around the
 * assembly's and the life cycle (create, reset, initialization, terminate); fmu_values.c the
 * values by value reference (parameters, inputs, outputs); fmu_step.c model exchange and the
 * co-simulation step; fmu_state.c the FMU state (get, set, serialize). fmu.h is the interface
 * of fmi2.c and fmi3.c. */
#ifndef ATD_FMU_INTERNAL_H
#define ATD_FMU_INTERNAL_H

#include <stddef.h>

#include "fmu/fmu.h"
#include "solver/root_locate.h"

/* The states of an instance (FMI 2.0 section 3.2.3, FMI 3.0 section 3.1 and 4.1). */
typedef enum fmu_state {
    ST_INSTANTIATED = 0,
    ST_INIT,
    ST_EVENT,      /* model exchange: event mode */
    ST_CONTINUOUS, /* model exchange: continuous-time mode */
    ST_STEP,       /* co-simulation: step mode */
    ST_TERMINATED,
    ST_ERROR
} fmu_state;

/* Their names in messages, by fmu_state. */
extern const char *const atd_fmu_st_names[];

#define IN(s) (1u << (s))

struct atd_fmu {
    char name[128];
    atd_fmu_log_fn log;
    void *log_user;
    int logging_on;
    int cs;
    atd_ctx *ctx;
    atd_scenario *scn;
    atd_assembly *a;
    atd_model wrap;     /* the instance's model around the assembly's */
    atd_model_ops ops;  /* its callbacks */
    atd_fmu_layout lay;
    fmu_state st;
    double t0, t, t_floor;
    double *x, *dx, *g, *y, *u;
    double *pval;               /* parameter values set by the importer */
    unsigned char *pset;        /* 1: pval[k] set */
    atd_param_info *pinfo;      /* np */
    const char **pnames;        /* np, scratch for atd_assembly_set_params */
    double *pvals;              /* np, scratch */
    unsigned char *conn;        /* 1: input k set by the importer */
    const atd_profile **uprof;  /* the scenario's profile of input k, or NULL */
    int any_conn;
    int *roots;
    int *sref;
    atd_root_search rs;
    int built_dirty;     /* parameters set since the assembly was built */
    int initialized;     /* the model's initialize has run */
    int first_update;    /* the initial event iteration is still to come */
    int dx_valid, g_valid, y_valid;
    atd_solver_opts opts;
    /* Co-simulation with the fixed-step mode: one integrator for the run, restarted only
     * where a discrete input changed or a step left its grid. */
    atd_fixed *fx;
    double fx_t0;    /* the time of its last start: its grid is fx_t0 + k*step_s */
    int fx_restart;  /* 1: start it again at the next step */
};

/* ---- messages (fmu.c) ------------------------------------------------------------------ */

/* A message through the instance's log; one of status OK only when logging is on. */
void atd_fmu_say(atd_fmu *f, atd_fmu_status status, const char *category, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));
/* An error: the message, and the status returned to the importer. */
atd_fmu_status atd_fmu_fail(atd_fmu *f, const char *fmt, ...)
    __attribute__((format(printf, 2, 3)));
/* A failure of the model or the solver (message on the ctx): the instance is in error. */
atd_fmu_status atd_fmu_model_fail(atd_fmu *f, const char *what, int rc);
/* ATD_FMU_OK when the instance is in one of the states of mask, otherwise an error naming
 * the function and the state. */
atd_fmu_status atd_fmu_allowed(atd_fmu *f, unsigned mask, const char *function);

/* ---- the instance's model (fmu.c) ------------------------------------------------------- */

const atd_model *atd_fmu_inner(const atd_fmu *f);
double atd_fmu_next_time_event(void *self, double t);
void atd_fmu_describe_mode(void *self, char *buf, size_t len);
/* The instance's model from the assembly's: its sizes and names, its callbacks. */
void atd_fmu_wrap_model(atd_fmu *f);
/* The derivatives, indicators and outputs are to be evaluated again. */
void atd_fmu_invalidate(atd_fmu *f);
/* A fresh assembly from the scenario with every parameter the importer set. */
atd_fmu_status atd_fmu_build(atd_fmu *f);
/* calloc of n elements (one when n is 0); *ok set to 0 when out of memory. */
void *atd_fmu_alloc_n(size_t n, size_t size, int *ok);
/* The initial state at t0 from the parameters and inputs set so far. */
atd_fmu_status atd_fmu_ensure_initialized(atd_fmu *f);

/* ---- values (fmu_values.c) -------------------------------------------------------------- */

atd_fmu_status atd_fmu_eval_derivatives(atd_fmu *f);
atd_fmu_status atd_fmu_eval_indicators(atd_fmu *f);

#endif
