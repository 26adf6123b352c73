/* atdrive benchmark: wall time (median of repeated runs) of every paper scenario and of a
 * 10,000-point converter map, with solver counters. Every time is also given as a ratio to a
 * calibration workload measured in the same process just before (a fixed floating-point loop),
 * so numbers from a shared or different machine compare as ratios.
 *
 * usage: atdrive-bench [--repeat N] [--csv FILE] [--scenarios DIR] */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/utsname.h>
#include <time.h>

#include "atdrive/assembly.h"
#include "atdrive/converter.h"
#include "atdrive/scenario.h"
#include "atdrive/status.h"

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double median(double *v, int n)
{
    qsort(v, (size_t)n, sizeof *v, cmp_double);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/* Calibration: 10^7 dependent multiply-adds and a square root every 64 (about 10-30 ms). */
static double calibration_s(void)
{
    volatile double sink;
    double t0 = now_s();
    double a = 1.0000001, x = 0.5;
    for (long i = 0; i < 10000000L; i++) {
        x = x * a + 1e-9;
        if ((i & 63) == 0) {
            x = sqrt(x);
        }
    }
    sink = x;
    (void)sink;
    return now_s() - t0;
}

static const char *const scenarios[] = {"fig04_rig_lockup", "fig04_rig_open",
                                        "fig07_accel_lockup", "fig07_accel_no_lockup",
                                        "fig11_engine_braking", "fig11_neutral_coast"};

int main(int argc, char **argv)
{
    int repeat = 21;
    const char *csv_path = "bench_results.csv";
    const char *dir = ATD_SOURCE_DIR "/scenarios";
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--repeat") == 0 && i + 1 < argc) {
            repeat = atoi(argv[++i]);
        } else if (strcmp(argv[i], "--csv") == 0 && i + 1 < argc) {
            csv_path = argv[++i];
        } else if (strcmp(argv[i], "--scenarios") == 0 && i + 1 < argc) {
            dir = argv[++i];
        } else {
            fprintf(stderr, "usage: atdrive-bench [--repeat N] [--csv FILE] [--scenarios DIR]\n");
            return 2;
        }
    }
    if (repeat < 1 || repeat > 10000) {
        fprintf(stderr, "atdrive-bench: --repeat must be 1..10000\n");
        return 2;
    }
    struct utsname u;
    uname(&u);
    double cal[5];
    for (int i = 0; i < 5; i++) {
        cal[i] = calibration_s();
    }
    double cal_s = median(cal, 5);
    printf("machine: %s %s %s; calibration loop %.3f ms (median of 5)\n", u.sysname, u.release,
           u.machine, cal_s * 1e3);
    FILE *csv = fopen(csv_path, "w");
    if (csv == NULL) {
        perror(csv_path);
        return 1;
    }
    fprintf(csv, "case,simulated_s,wall_median_s,wall_per_simulated_s,ratio_to_calibration,"
                 "steps,rhs_evals,jac_evals,state_events,time_events,rows\n");
    printf("%-24s %9s %11s %13s %9s %7s %7s %6s %6s %6s\n", "case", "sim [s]", "wall [ms]",
           "ms per sim s", "x calib", "steps", "rhs", "jac", "events", "t-evts");
    atd_ctx *ctx = atd_ctx_create();
    double *times = malloc(sizeof(double) * (size_t)repeat);
    int status = 0;
    for (size_t k = 0; k < sizeof scenarios / sizeof scenarios[0] && times; k++) {
        char path[2048];
        snprintf(path, sizeof path, "%s/%s.cfg", dir, scenarios[k]);
        atd_scenario *s = atd_scenario_load(ctx, path);
        if (s == NULL) {
            fprintf(stderr, "atdrive-bench: %s\n", atd_ctx_message(ctx));
            status = 1;
            continue;
        }
        atd_run_result r;
        for (int i = 0; i < repeat; i++) {
            double t0 = now_s();
            int rc = atd_run_scenario(ctx, s, NULL, NULL, &r);
            times[i] = now_s() - t0;
            if (rc != ATD_OK) {
                fprintf(stderr, "atdrive-bench: %s: %s\n", scenarios[k], atd_ctx_message(ctx));
                status = 1;
                break;
            }
        }
        double med = median(times, repeat);
        printf("%-24s %9.1f %11.3f %13.4f %9.3f %7ld %7ld %6ld %6ld %6ld\n", scenarios[k],
               s->duration_s, med * 1e3, med * 1e3 / s->duration_s, med / cal_s, r.stats.steps,
               r.stats.rhs_evals, r.stats.jac_evals, r.stats.state_events, r.stats.time_events);
        fprintf(csv, "%s,%g,%.9g,%.9g,%.6g,%ld,%ld,%ld,%ld,%ld,%ld\n", scenarios[k],
                s->duration_s, med, med / s->duration_s, med / cal_s, r.stats.steps,
                r.stats.rhs_evals, r.stats.jac_evals, r.stats.state_events, r.stats.time_events,
                r.stats.rows);
        atd_scenario_destroy(s);
    }
    /* Converter map: 10,000 steady points from SR 0 to 2. */
    atd_tc_params p;
    atd_tc_params_default(&p);
    atd_tc tc;
    if (times && atd_tc_init(ctx, &tc, &p) == ATD_OK) {
        const int npts = 10000;
        double checksum = 0.0;
        for (int i = 0; i < repeat; i++) {
            double t0 = now_s();
            for (int j = 0; j < npts; j++) {
                atd_tc_steady_point pt;
                double wp = 209.43951023931953;
                atd_tc_steady(&tc, wp, wp * 2.0 * j / (npts - 1), &pt);
                checksum += pt.flow_m3_s;
            }
            times[i] = now_s() - t0;
        }
        double med = median(times, repeat);
        printf("%-24s %9s %11.3f %13s %9.3f   %.3g points/s (checksum %.6g)\n", "map_10000", "-",
               med * 1e3, "-", med / cal_s, npts / med, checksum);
        fprintf(csv, "map_10000,0,%.9g,,%.6g,,,,,,\n", med, med / cal_s);
    }
    free(times);
    fclose(csv);
    atd_ctx_destroy(ctx);
    printf("results: %s\n", csv_path);
    return status;
}
