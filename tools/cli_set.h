/* `--set KEY=VALUE` of the commands that read a scenario (run, check, cycle, map, stand,
 * sweep): one parser and one way to apply the values, atd_scenario_set_param_text, so that a
 * value set on the command line is checked as the same value in a file is, with the files'
 * messages. */
#ifndef ATD_CLI_SET_H
#define ATD_CLI_SET_H

#include <stddef.h>

#include "atdrive/context.h"
#include "atdrive/scenario.h"

/* The most --set options one command takes. */
#define ATD_CLI_SETS_MAX 64

typedef struct atd_cli_sets {
    const char *arg[ATD_CLI_SETS_MAX]; /* "KEY=VALUE" as given (argv strings) */
    size_t n;
} atd_cli_sets;

/* When argv[*i] is --set (with its value in argv[*i + 1]), records it
 * and advances *i past it: returns 1; 0 when argv[*i] is another argument; -1 after a usage
 * message (no value, no '=', an empty key, too many). `cmd` names the command in messages
 * ("atdrive run"). */
int atd_cli_sets_take(atd_cli_sets *sets, const char *cmd, int argc, char **argv, int *i);

/* Applies the values in order to s, then checks s with atd_scenario_validate (the rules
 * between values). On failure prints "CMD: --set KEY=VALUE: <message>" (the key, the value
 * and the allowed range, as for a file) and returns the status; s may then hold some of the
 * values. `only_group` (may be NULL) restricts the keys to one group ("converter" for map and
 * stand). */
int atd_cli_sets_apply(atd_ctx *ctx, const char *cmd, const atd_cli_sets *sets,
                       const char *only_group, atd_scenario *s);

/* The same on converter parameters p (map, stand): only converter.KEY, checked as on a
 * scenario (the converter's ranges and its own rules); p is changed only on success. */
int atd_cli_sets_apply_converter(atd_ctx *ctx, const char *cmd, const atd_cli_sets *sets,
                                 atd_converter_params *p);

/* The converter of map and stand: the built-in set, the converter group of the parameter file
 * `params` (may be NULL) over it, then the --set values; checked and initialised into *tc, *p
 * keeping the parameters. ATD_OK, or the status after its message is printed. */
int atd_cli_converter(atd_ctx *ctx, const char *cmd, const char *params,
                      const atd_cli_sets *sets, atd_converter_params *p, atd_converter *tc);

/* The help line of the option, for the usages. */
#define ATD_CLI_SET_HELP                                                                     \
    "  --set KEY=VALUE      override a parameter as in the file (repeatable): vehicle.mass_kg=1600,\n" \
    "                       converter.stator_exit_angle_deg=62, driveline.lockup_enabled=false\n"

#endif
