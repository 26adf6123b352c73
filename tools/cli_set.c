/* `--set KEY=VALUE` (tools/cli_set.h). */
#include "cli_set.h"

#include <stdio.h>
#include <string.h>

#include "atdrive/assembly.h"
#include "atdrive/io.h"
#include "atdrive/status.h"
#include "cli.h"
#include "cli_output.h"

/* The longest KEY of KEY=VALUE. */
#define KEY_MAX 127

int atd_cli_sets_take(atd_cli_sets *sets, const char *cmd, int argc, char **argv, int *i)
{
    const char *a = argv[*i];
    const char *val = NULL;
    if (strcmp(a, "--set") == 0) {
        if (*i + 1 >= argc) {
            atd_cli_line(stderr, "%s: --set needs KEY=VALUE (vehicle.mass_kg=1600)", cmd);
            return -1;
        }
        val = argv[++*i];
    } else {
        return 0;
    }
    const char *eq = strchr(val, '=');
    if (eq == NULL || eq == val || (size_t)(eq - val) > KEY_MAX) {
        atd_cli_line(stderr, "%s: --set %s: expected KEY=VALUE with a KEY of 1 to %d "
                     "characters (vehicle.mass_kg=1600)", cmd, val, KEY_MAX);
        return -1;
    }
    if (sets->n >= ATD_CLI_SETS_MAX) {
        atd_cli_line(stderr, "%s: --set %s: too many --set options; allowed at most %d", cmd,
                     val, ATD_CLI_SETS_MAX);
        return -1;
    }
    sets->arg[sets->n++] = val;
    return 1;
}

int atd_cli_sets_apply(atd_ctx *ctx, const char *cmd, const atd_cli_sets *sets,
                       const char *only_group, atd_scenario *s)
{
    for (size_t k = 0; k < sets->n; k++) {
        const char *arg = sets->arg[k];
        const char *eq = strchr(arg, '=');
        char key[KEY_MAX + 1];
        size_t klen = (size_t)(eq - arg);
        memcpy(key, arg, klen);
        key[klen] = '\0';
        if (only_group != NULL) {
            size_t glen = strlen(only_group);
            if (strncmp(key, only_group, glen) != 0 || key[glen] != '.') {
                atd_cli_line(stderr, "%s: --set %s: unknown key '%s' here; allowed the %s "
                             "parameters (%s.KEY)", cmd, arg, key, only_group, only_group);
                return ATD_ERR_UNKNOWN_KEY;
            }
        }
        int rc = atd_scenario_set_param_text(ctx, s, key, eq + 1);
        if (rc != ATD_OK) {
            atd_cli_line(stderr, "%s: --set %s: %s", cmd, arg, atd_ctx_message(ctx));
            return rc;
        }
    }
    if (sets->n > 0) {
        int rc = atd_scenario_validate(ctx, s);
        if (rc != ATD_OK) {
            atd_cli_line(stderr, "%s: with --set %s%s: %s", cmd, sets->arg[0],
                         sets->n > 1 ? " (and the other --set values)" : "",
                         atd_ctx_message(ctx));
            return rc;
        }
    }
    return ATD_OK;
}

int atd_cli_sets_apply_converter(atd_ctx *ctx, const char *cmd, const atd_cli_sets *sets,
                                 atd_converter_params *p)
{
    if (sets->n == 0) {
        return ATD_OK;
    }
    atd_scenario *s = atd_scenario_create(ctx, ATD_SCENARIO_RIG);
    if (s == NULL) {
        atd_cli_line(stderr, "%s: %s", cmd, atd_ctx_message(ctx));
        return ATD_ERR_NOMEM;
    }
    s->converter = *p;
    int rc = atd_cli_sets_apply(ctx, cmd, sets, "converter", s);
    if (rc == ATD_OK) {
        *p = s->converter;
    }
    atd_scenario_destroy(s);
    return rc;
}

int atd_cli_converter(atd_ctx *ctx, const char *cmd, const char *params,
                      const atd_cli_sets *sets, atd_converter_params *p, atd_converter *tc)
{
    atd_converter_params_default(p);
    int rc = params != NULL ? atd_params_load(ctx, params, atd_converter_param_table(), p)
                            : ATD_OK;
    if (rc == ATD_OK) {
        rc = atd_cli_sets_apply_converter(ctx, cmd, sets, p);
        if (rc != ATD_OK) {
            return rc; /* its message is printed */
        }
        rc = atd_converter_init(ctx, tc, p);
    }
    if (rc != ATD_OK) {
        atd_cli_report(ctx);
    }
    return rc;
}
