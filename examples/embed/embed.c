/* Runs a scenario through the library and prints the final vehicle speed and the energy
 * residual: the smallest complete use of the public API. usage: embed SCENARIO.cfg */
#include <stdio.h>
#include <string.h>

#include <atdrive/atdrive.h>

int main(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: embed SCENARIO.cfg\n");
        return 2;
    }
    atd_ctx *ctx = atd_ctx_create();
    atd_scenario *s = ctx ? atd_scenario_load(ctx, argv[1]) : NULL;
    atd_run_result r;
    int rc = s ? atd_run_scenario(ctx, s, NULL, NULL, &r) : ATD_ERR_INVALID;
    if (rc != ATD_OK) {
        fprintf(stderr, "embed: %s\n", ctx ? atd_ctx_message(ctx) : "out of memory");
    } else {
        size_t ny;
        const atd_var *vars = atd_scenario_outputs(s->kind, &ny);
        for (size_t i = 0; i < ny && i < 64; i++) {
            if (strcmp(vars[i].name, "speed_ratio") == 0 ||
                strcmp(vars[i].name, "vehicle_speed_kmh") == 0) {
                printf("%s = %.6g\n", vars[i].name, r.final_row[i]);
            }
        }
        printf("energy residual %.3g J of %.6g J\n", r.audit.residual_J, r.audit.input_J);
    }
    atd_scenario_destroy(s);
    atd_ctx_destroy(ctx);
    return rc == ATD_OK ? 0 : 1;
}
