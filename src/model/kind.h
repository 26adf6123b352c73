/* How an assembly kind (rig.c, driveline.c) plugs into atd_assembly (internal header): the
 * object it fills, the host state it keeps, its build, outputs and inputs, and the check of
 * a host's inputs (model/inputs.c) that every kind's set_inputs makes. */
#ifndef ATD_MODEL_KIND_H
#define ATD_MODEL_KIND_H

#include "atdrive/assembly.h"

/* Most inputs an assembly kind has. */
#define ATD_MAX_INPUTS 4

/* What the host has done to a kind's object: kept in the object (its derivatives read the
 * inputs), reached by the assembly through atd_assembly.host. */
typedef struct atd_host_state {
    int host_inputs;          /* 1 from the first set_inputs on: inputs come from u */
    int initialized;          /* 1 from the first initialize on: parameters are fixed */
    double u[ATD_MAX_INPUTS]; /* the host's inputs, units of the kind's input_vars */
} atd_host_state;

struct atd_assembly {
    atd_model model;                        /* filled by the kind's build function */
    atd_scenario_kind kind;
    void *impl;                             /* the kind's own object */
    void (*destroy)(void *impl);
    /* The discrete state of the kind's object (everything it keeps between two calls but
     * its parameters and what it derives from them: the host state, the modes, the event
     * memory) as state_size bytes. Saved into buf; or restored from buf into an object of
     * the same kind and structure (built from the same scenario, the tunable parameters
     * aside), which then re-derives what depends on the parameters (the gear's efficiencies)
     * and refactors its mechanics: 0, or -1 with a message on ctx (a mode out of its range,
     * a singular system). */
    size_t state_size;
    int (*state_save)(const void *impl, unsigned char *buf);
    int (*state_restore)(void *impl, const unsigned char *buf);
    atd_host_state *host;                   /* in impl */
    const atd_scenario *scenario;           /* the kind's copy of the scenario, in impl */
};

/* Build functions of the assembly kinds: fill a (model, impl, destroy, host, scenario). */
/* The kinds' discrete state (atd_assembly.state_*). */
extern const size_t atd_rig_state_size, atd_driveline_state_size;
int atd_rig_state_save(const void *impl, unsigned char *buf);
int atd_rig_state_restore(void *impl, const unsigned char *buf);
int atd_driveline_state_save(const void *impl, unsigned char *buf);
int atd_driveline_state_restore(void *impl, const unsigned char *buf);
int atd_rig_build(atd_ctx *ctx, const atd_scenario *s, atd_assembly *a);
int atd_driveline_build(atd_ctx *ctx, const atd_scenario *s, atd_assembly *a);
const atd_var *atd_rig_outputs(size_t *ny);
const atd_var *atd_driveline_outputs(size_t *ny);
const atd_var *atd_driveline_outputs_of(const atd_scenario *s, size_t *ny);
const atd_var *atd_rig_inputs(size_t *nu);
const atd_var *atd_driveline_inputs(size_t *nu);

/* Checks u[n] against the inputs' ranges (a discrete one: exactly min or max); the message
 * names who, the input, the value, t and what is allowed. */
int atd_inputs_check(atd_ctx *ctx, const char *who, const atd_var *vars,
                     const atd_input_info *info, size_t n, double t, const double *u);

#endif
