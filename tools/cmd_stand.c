/* atdrive stand: a virtual converter test stand in the manner of SAE J643. The steady part
 * reads the characteristic from the steady equations (atd_converter_steady) over drive and
 * coast at several pump speeds or input torques: stall values, coupling point, peak
 * efficiency, the zero-flow dead band, and how far K and TR stay the same across pump speeds.
 * The transient part runs the dynamic model on the library's rig assembly (turbine held at
 * stall by the dynamometer): the response of turbine torque, flow and pump speed to a pump
 * torque step and to a tip-out, with the 63 % time and a fitted first-order time constant,
 * which a steady table cannot give. docs/converter-workbench.md. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "atdrive/assembly.h"
#include "atdrive/converter.h"
#include "atdrive/io.h"
#include "atdrive/scenario.h"
#include "atdrive/status.h"
#include "cli.h"
#include "cli_set.h"
#include "cli_output.h"
#include "converter_stand.h"

#define STAND_MAX_LIST 8

static void stand_usage(FILE *f)
{
    fprintf(f,
            "usage: atdrive stand [--params FILE] [--pump-speeds-rpm N,N,...]\n"
            "                     [--pump-torques-Nm T,T,...] [--sr-max B] [--sr-step C]\n"
            "                     [--step-Nm FROM,TO] [--tipout-Nm FROM,TO] [--no-transient]\n"
            "                     [--set converter.KEY=VALUE]...\n\n"
            "Virtual converter test stand (SAE J643 style). Steady: the characteristic over\n"
            "drive (SR 0 to the free-wheel region) and coast (SR > 1) at each pump speed\n"
            "(default 1000,2000,3000 rpm) and each input torque (default 50,100,200 N m):\n"
            "stall TR0 and K0, stall speed per input torque, coupling point, peak efficiency\n"
            "and its SR, the dead band, and the spread of K and TR across pump speeds.\n"
            "Transient: the dynamic model on the rig with the turbine held (stall), a pump\n"
            "torque step (default 50,100 N m) and a tip-out (default 100,10 N m) at t = 0.1 s:\n"
            "turbine torque, flow and pump speed, each with its 63 %% time and a fitted\n"
            "first-order time constant. Defaults: Honda CR-V converter, SR 0 to 2 in steps\n"
            "of 0.001. Report on standard output; docs/converter-workbench.md.\n"
            "--set converter.KEY=VALUE sets a converter parameter over the defaults or the\n"
            "--params file (repeatable), checked as in a file.\n");
}

/* A comma-separated list of up to STAND_MAX_LIST numbers in [lo, hi]; -1 after a message. */
static int parse_list(const char *opt, const char *text, double lo, double hi, double *v,
                      size_t *n, size_t want)
{
    char buf[512];
    if (text == NULL || strlen(text) >= sizeof buf) {
        atd_cli_line(stderr, "atdrive stand: %s needs a comma-separated list", opt);
        return -1;
    }
    memcpy(buf, text, strlen(text) + 1);
    *n = 0;
    for (char *tok = buf; tok != NULL;) {
        char *comma = strchr(tok, ',');
        if (comma != NULL) {
            *comma = '\0';
        }
        if (*n == STAND_MAX_LIST) {
            atd_cli_line(stderr, "atdrive stand: %s: at most %d values", opt, STAND_MAX_LIST);
            return -1;
        }
        if (atd_cli_number(opt, tok, lo, hi, &v[*n]) != 0) {
            return -1;
        }
        (*n)++;
        tok = comma != NULL ? comma + 1 : NULL;
    }
    if (*n == 0 || (want && *n != want)) {
        atd_cli_line(stderr, "atdrive stand: %s: %s", opt,
                     want ? "give exactly two values FROM,TO" : "give at least one value");
        return -1;
    }
    return 0;
}

static void print_response(const char *what, const char *unit, const atd_stand_fit *f)
{
    printf("    %-14s %.6g -> %.6g %s; 63 %% time %.4g s; first-order tau %.4g s "
           "(rms misfit %.2g %% of the step)\n",
           what, f->y0, f->y_end, unit, f->t63_s, f->tau_s, 100.0 * f->rms_rel);
}

static int run_transient(atd_ctx *ctx, const atd_converter_params *p, const char *label,
                         double from, double to)
{
    atd_stand_transient tr;
    int rc = atd_stand_transient_run(ctx, p, from, to, &tr);
    if (rc != ATD_OK) {
        return rc;
    }
    printf("  %s: pump torque %g -> %g N m at t = %g s (turbine held by the dynamometer)\n",
           label, from, to, tr.t_step_s);
    print_response("turbine torque", "N m", &tr.turbine_torque);
    print_response("flow", "m3/s", &tr.flow);
    print_response("pump speed", "rad/s", &tr.pump_speed);
    return ATD_OK;
}

int atd_cmd_stand(int argc, char **argv)
{
    const char *params = NULL;
    double speeds[STAND_MAX_LIST] = {1000.0, 2000.0, 3000.0};
    double torques[STAND_MAX_LIST] = {50.0, 100.0, 200.0};
    double step[STAND_MAX_LIST] = {50.0, 100.0}, tipout[STAND_MAX_LIST] = {100.0, 10.0};
    size_t nspeeds = 3, ntorques = 3, nstep = 2, ntip = 2;
    double sr_max = 2.0, sr_step = 0.001;
    int transient = 1;
    atd_cli_sets sets = {.n = 0};
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        const char *val = i + 1 < argc ? argv[i + 1] : NULL;
        int bad = 0;
        if (strcmp(a, "--help") == 0) {
            stand_usage(stdout);
            return ATD_EXIT_OK;
        } else if (strcmp(a, "--no-transient") == 0) {
            transient = 0;
            continue;
        } else if (strcmp(a, "--set") == 0) {
            int j = i;
            bad = atd_cli_sets_take(&sets, "atdrive stand", argc, argv, &j) < 0;
        } else if (strcmp(a, "--params") == 0 && val) {
            params = val;
        } else if (strcmp(a, "--pump-speeds-rpm") == 0) {
            bad = parse_list(a, val, 1.0, 1.0e5, speeds, &nspeeds, 0);
        } else if (strcmp(a, "--pump-torques-Nm") == 0) {
            bad = parse_list(a, val, 1e-3, 1.0e5, torques, &ntorques, 0);
        } else if (strcmp(a, "--step-Nm") == 0) {
            bad = parse_list(a, val, 1e-3, 1.0e4, step, &nstep, 2);
        } else if (strcmp(a, "--tipout-Nm") == 0) {
            bad = parse_list(a, val, 1e-3, 1.0e4, tipout, &ntip, 2);
        } else if (strcmp(a, "--sr-max") == 0) {
            bad = atd_cli_number(a, val, 1.0, 100.0, &sr_max);
        } else if (strcmp(a, "--sr-step") == 0) {
            bad = atd_cli_number(a, val, 1.0e-5, 0.1, &sr_step);
        } else {
            atd_cli_line(stderr, "atdrive stand: unknown or incomplete option '%s'", a);
            stand_usage(stderr);
            return ATD_EXIT_USAGE;
        }
        if (bad) {
            return ATD_EXIT_USAGE;
        }
        i++;
    }
    atd_ctx *ctx = atd_ctx_create();
    if (ctx == NULL) {
        return ATD_EXIT_FAIL;
    }
    atd_converter_params p;
    atd_converter tc;
    if (atd_cli_converter(ctx, "atdrive stand", params, &sets, &p, &tc) != ATD_OK) {
        atd_ctx_destroy(ctx);
        return ATD_EXIT_FAIL;
    }
    atd_stand_steady st;
    int rc = atd_stand_steady_run(ctx, &tc, speeds, nspeeds, sr_max, sr_step, &st);
    if (rc == ATD_OK) {
        printf("converter test stand: %s\n", params ? params : "built-in Honda CR-V set");
        printf("steady (atd_converter_steady; SR 0 to %g in steps of %g; pump speeds", sr_max,
               sr_step);
        for (size_t i = 0; i < nspeeds; i++) {
            printf("%s%g", i ? ", " : " ", speeds[i]);
        }
        printf(" rpm)\n");
        printf("  stall: TR0 %.6g, K0 %.6g rad/s/sqrt(N m) = %.6g rpm/sqrt(N m)\n", st.tr0,
               st.k0_rad, st.k0_rad * 30.0 / 3.14159265358979323846);
        for (size_t i = 0; i < ntorques; i++) {
            printf("  stall at %g N m input torque: pump speed %.6g rpm, turbine torque %.6g "
                   "N m\n", torques[i], st.k0_rad * sqrt(torques[i]) * 30.0 /
                   3.14159265358979323846, st.tr0 * torques[i]);
        }
        printf("  peak efficiency (converter range): %.6g at SR %.5g\n", st.eta_max,
               st.sr_eta_max);
        printf("  coupling point (stator starts to free-wheel, TR = 1 above): SR %.6g\n",
               st.sr_coupling);
        printf("  forward flow up to SR %.6g; zero-flow dead band to SR %.6g; coast (reverse "
               "flow, pump torque < 0) above\n", st.sr_forward_end, st.sr_reverse_start);
        printf("  coast at SR %g: TR %.6g, K %.6g rad/s/sqrt(N m), efficiency %.6g\n", sr_max,
               st.coast_tr, st.coast_k_rad, st.coast_eff);
        printf("  K invariance across pump speeds: largest relative spread of K %.3g, of TR "
               "%.3g (%zu speed ratios with a defined K)\n", st.k_spread, st.tr_spread,
               st.n_defined);
        double spread = 0.0;
        rc = atd_stand_torque_invariance(ctx, &tc, torques, ntorques, sr_step, &spread);
        if (rc == ATD_OK) {
            printf("  at input torques");
            for (size_t i = 0; i < ntorques; i++) {
                printf("%s%g", i ? ", " : " ", torques[i]);
            }
            printf(" N m (pump speed K(SR) sqrt(T)): largest relative error of the pump "
                   "torque %.3g\n", spread);
        }
    }
    if (rc == ATD_OK && transient) {
        printf("transient (dynamic model on the rig assembly, CVODE; time constants from the "
               "63 %% time and a least-squares first-order fit):\n");
        rc = run_transient(ctx, &p, "step", step[0], step[1]);
        if (rc == ATD_OK) {
            rc = run_transient(ctx, &p, "tip-out", tipout[0], tipout[1]);
        }
    }
    if (rc == ATD_OK && fflush(stdout) != 0) {
        rc = atd_ctx_error(ctx, ATD_ERR_IO, "stand: cannot write the report to standard "
                           "output");
    }
    if (rc != ATD_OK) {
        atd_cli_report(ctx);
    }
    atd_ctx_destroy(ctx);
    return rc == ATD_OK ? ATD_EXIT_OK : ATD_EXIT_FAIL;
}
