/* The assembly's internals beyond what a kind needs (internal header): the build by kind,
 * and the start check of `atdrive check`. How a kind plugs in is model/kind.h. */
#ifndef ATD_ASSEMBLY_INTERNAL_H
#define ATD_ASSEMBLY_INTERNAL_H

#include "atdrive/assembly.h"
#include "model/kind.h"

/* The kind's build for s into a (which it fills; a->kind is set from s). */
int atd_assembly_build(atd_ctx *ctx, const atd_scenario *s, atd_assembly *a);

/* What a run refuses before its first step, tried on a throwaway assembly of s (which must
 * have passed atd_scenario_validate: it is not checked again): the assembly's own checks, an initial state that cannot be computed or is not finite, derivatives or a
 * Jacobian that are not finite at the start. ATD_OK when s can start; otherwise the model's
 * message is on ctx. `atdrive check` applies it, so that check and run refuse the same. */
int atd_assembly_try_start(atd_ctx *ctx, const atd_scenario *s);

/* The names of the tunable parameters ("group.key"; an array's key covers its elements),
 * *n of them (assembly_params.c, with the reasons). */
const char *const *atd_assembly_tunable_names(size_t *n);

#endif
