/* atdrive benchmark: one command for the performance figures of docs/performance.md.
 *
 *   atdrive-bench [--repeat N] [--fixed-runs N] [--batch N] [--csv FILE] [--scenarios DIR]
 *                 [--cli ATDRIVE] [--cli-base ATDRIVE] [--process-only]
 *
 * It measures, in this order and in one process:
 *  1. the machine and a calibration workload (a fixed floating-point loop): every time is
 *     also given as a ratio to it, so that numbers from a loaded or different machine
 *     compare;
 *  2. the cost of one evaluation of the full driveline's derivatives, indicators, outputs and
 *     Jacobian in isolation (median over states along fig11_engine_braking);
 *  3. every paper scenario with CVODE at its default tolerances: wall time (median of N runs)
 *     with all output rows, with the final row only, and with SUNDIALS' stock kernels (the
 *     reference path, interleaved with the tuned runs so that both see the same load), the
 *     solver counters, the wall time per RHS evaluation and the share of the wall time that
 *     the model evaluations account for (counts times isolated costs);
 *  3b. the drive cycles UDDS and WLTC class 3b (cycles/) with the driver model, CVODE at its
 *     default tolerances, every output row (10 Hz and the event rows) evaluated and
 *     discarded: wall time (median of N runs) and its ratio to the cost per simulated second
 *     of the paper's four driveline scenarios, run interleaved with them;
 *  3c. the same cycles in the quasi-static backward mode (atdrive/backward.h, at the trace's
 *     own steps and at 0.1 s), interleaved with the forward runs of 3b: wall time of a run
 *     (median of N), of building the steady maps once, and the forward run's over it;
 *  4. the fixed-step mode at h = 1 ms on the driveline scenarios: median and worst cost per
 *     step (the worst both in one run and as the worst over steps of the per-step minimum
 *     over the runs, which removes preemption by other processes, and for the steps with
 *     events also their median over the runs);
 *  5. a batch of variants of fig11_engine_braking on one thread and on two;
 *  6. the converter map: 10,000 steady points; 6b. `atdrive fit` of the GM 4L60E characteristic
 *     (data/converters, 29 points, 12 free parameters, 8 starts): wall time per fit;
 *  7. the output path: the shortest double formatter (src/writers/fmtdouble.c) against
 *     glibc's snprintf "%.17g" and "%.10g" on the values of a fig11_engine_braking run and
 *     on random doubles (ns of processor time per value, interleaved rounds, medians), and
 *     the whole CSV (wall time) of
 *     that run written by the CSV writer against the former writer (fprintf "%.10g" into a
 *     64 KiB stdio buffer, fsync, rename), in the working directory;
 *  8. the whole process as a user runs it: `atdrive run fig11_engine_braking.cfg --out DIR`
 *     started as a child process (fork, exec, wait: start-up, reading the scenario, the run,
 *     the CSV file and its fsync), interleaved with the same run in this process with every
 *     row evaluated and discarded, the same command with `--columns time_s` (the process
 *     without the cost of a wide CSV) and `atdrive --version` (start-up alone) beside them:
 *     medians of wall and processor time, and their ratios to the in-process run; with
 *     --cli-base, another atdrive's run (a build of an earlier commit) in the same rounds,
 *     and the ratio of the two pair by pair. --process-only measures section 8 alone,
 *     --cycles-only sections 3b and 3c.
 * Results go to a table on stdout and to a CSV (one line per case and metric). */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <spawn.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/utsname.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "atdrive/assembly.h"
#include "atdrive/backward.h"
#include "atdrive/batch.h"
#include "atdrive/converter.h"
#include "atdrive/cycle.h"
#include "atdrive/io.h"
#include "atdrive/scenario.h"
#include "atdrive/solver.h"
#include "atdrive/status.h"
#include "bench_util.h"
#include "converter_fit.h"
#include "writers/csv.h"
#include "writers/fmtdouble.h"

#define MAX_REPEAT 1000
#define FIXED_STEP_S 1e-3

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

typedef struct bench {
    FILE *csv;
    double cal_s;
    int repeat;
    int fixed_runs;
    long batch;
    const char *dir;
    const char *cli; /* the atdrive executable of section 8 */
    const char *cli_base; /* another one to pair with it, or NULL */
    atd_ctx *ctx;
} bench;

static void record(const bench *b, const char *what, const char *metric, double value,
                   const char *unit)
{
    fprintf(b->csv, "%s,%s,%.9g,%s\n", what, metric, value, unit);
}

/* One line describing the machine: kernel, CPU model, online CPUs, load average. */
static void describe_machine(char *buf, size_t len)
{
    struct utsname u;
    char model[256] = "unknown CPU", load[64] = "?";
    if (uname(&u) != 0) {
        snprintf(u.sysname, sizeof u.sysname, "?");
        u.release[0] = u.machine[0] = '\0';
    }
    FILE *f = fopen("/proc/cpuinfo", "r");
    char line[512];
    while (f != NULL && fgets(line, sizeof line, f) != NULL) {
        if (strncmp(line, "model name", 10) == 0 && strchr(line, ':') != NULL) {
            snprintf(model, sizeof model, "%s", strchr(line, ':') + 2);
            model[strcspn(model, "\n")] = '\0';
            break;
        }
    }
    if (f != NULL) {
        fclose(f);
    }
    f = fopen("/proc/loadavg", "r");
    if (f != NULL && fgets(load, sizeof load, f) != NULL) {
        load[strcspn(load, " ")] = '\0';
    }
    if (f != NULL) {
        fclose(f);
    }
    snprintf(buf, len, "%s %s %s, %s, %ld CPUs online, load average %s", u.sysname, u.release,
             u.machine, model, sysconf(_SC_NPROCESSORS_ONLN), load);
}

static atd_scenario *load(const bench *b, const char *name)
{
    char path[2048];
    snprintf(path, sizeof path, "%s/%s.cfg", b->dir, name);
    atd_scenario *s = atd_scenario_load(b->ctx, path);
    if (s == NULL) {
        fprintf(stderr, "atdrive-bench: %s\n", atd_ctx_message(b->ctx));
    }
    return s;
}

static int discard_row(void *user, double t, const double *y, size_t ny, atd_row_kind kind)
{
    (void)user;
    (void)t;
    (void)y;
    (void)ny;
    (void)kind;
    return 0;
}

/* ---- 2. model evaluations in isolation ---------------------------------------------------- */

typedef struct eval_costs {
    double rhs_s, g_s, y_s, jac_s, dq_jac_s; /* per call [s] */
} eval_costs;

/* Median cost of one call of each model function of the full driveline, over states along
 * fig11_engine_braking (gears 1-4, fuel cut, reverse flow). The difference-quotient
 * Jacobian is the one a solver forms without the model's: nx derivative calls. */
static int measure_evals(const bench *b, eval_costs *c)
{
    atd_scenario *s = load(b, "fig11_engine_braking");
    atd_assembly *a = s != NULL ? atd_assembly_create(b->ctx, s) : NULL;
    if (a == NULL) {
        atd_scenario_destroy(s);
        return -1;
    }
    const atd_model *m = atd_assembly_model(a);
    size_t n = m->nx;
    double *x = calloc(n * (n + 4) + m->ng + m->ny, sizeof *x);
    if (x == NULL || m->ops->initialize(m->self, s->t_start_s, x) != ATD_OK) {
        free(x);
        atd_assembly_destroy(a);
        atd_scenario_destroy(s);
        return -1;
    }
    double *f = x + n, *xp = x + 2 * n, *f1 = x + 3 * n, *jac = x + 4 * n;
    double *g = jac + n * n, *y = g + m->ng;
    static const double stops[] = {3.0, 8.0, 14.0, 21.0, 25.0, 33.0, 42.0, 49.0};
    enum { N_STOPS = sizeof stops / sizeof stops[0], CALLS = 20000, JAC_CALLS = 2000 };
    double r_rhs[N_STOPS], r_g[N_STOPS], r_y[N_STOPS], r_jac[N_STOPS], r_dq[N_STOPS];
    double t = 0.0, sink = 0.0;
    for (size_t k = 0; k < N_STOPS; k++) {
        atd_simulate(b->ctx, m, t, stops[k], 1.0, x, &s->solver, NULL, NULL, NULL);
        t = stops[k];
        /* Every call at a time of its own (a few units of round-off apart): the driveline
         * keeps its last evaluation for a second call at the same (t, x), and the compiler
         * and the CPU must not reuse a result either. */
        double t0 = now_s();
        for (int i = 0; i < CALLS; i++) {
            m->ops->derivatives(m->self, t + (double)i * 1e-13, x, f);
            sink += f[0];
        }
        r_rhs[k] = (now_s() - t0) / CALLS;
        t0 = now_s();
        for (int i = 0; i < CALLS; i++) {
            m->ops->event_indicators(m->self, t + (double)i * 1e-13, x, g);
            sink += g[0];
        }
        r_g[k] = (now_s() - t0) / CALLS;
        t0 = now_s();
        for (int i = 0; i < CALLS; i++) {
            m->ops->outputs(m->self, t + (double)i * 1e-13, x, y);
            sink += y[1];
        }
        r_y[k] = (now_s() - t0) / CALLS;
        m->ops->derivatives(m->self, t, x, f);
        t0 = now_s();
        for (int i = 0; i < JAC_CALLS; i++) {
            m->ops->jacobian(m->self, t, x, f, jac);
            sink += jac[0];
        }
        r_jac[k] = (now_s() - t0) / JAC_CALLS;
        t0 = now_s();
        for (int i = 0; i < JAC_CALLS; i++) {
            for (size_t j = 0; j < n; j++) {
                memcpy(xp, x, n * sizeof *xp);
                xp[j] += 1e-7 * fmax(fabs(x[j]), m->x_nominal[j]);
                m->ops->derivatives(m->self, t, xp, f1);
                sink += f1[j];
            }
        }
        r_dq[k] = (now_s() - t0) / JAC_CALLS;
    }
    c->rhs_s = median(r_rhs, N_STOPS);
    c->g_s = median(r_g, N_STOPS);
    c->y_s = median(r_y, N_STOPS);
    c->jac_s = median(r_jac, N_STOPS);
    c->dq_jac_s = median(r_dq, N_STOPS);
    if (sink == 12345.678) {
        printf("(unlikely)\n");
    }
    free(x);
    atd_assembly_destroy(a);
    atd_scenario_destroy(s);
    return 0;
}

/* ---- 3. variable-step runs ---------------------------------------------------------------- */

static const char *const scenarios[] = {"fig04_rig_lockup", "fig04_rig_open",
                                        "fig07_accel_lockup", "fig07_accel_no_lockup",
                                        "fig11_engine_braking", "fig11_neutral_coast"};
#define N_SCENARIOS (sizeof scenarios / sizeof scenarios[0])

/* Wall time of one complete scenario run (assembly, initial state, integration, rows). */
static double timed_run(const bench *b, const atd_scenario *s, int rows, atd_run_result *r,
                        int *status)
{
    double t0 = now_s();
    int rc = atd_run_scenario(b->ctx, s, rows ? discard_row : NULL, NULL, r);
    double w = now_s() - t0;
    if (rc != ATD_OK) {
        fprintf(stderr, "atdrive-bench: %s: %s\n", s->name, atd_ctx_message(b->ctx));
        *status = 1;
    }
    return w;
}

static int run_scenarios(const bench *b, const eval_costs *c)
{
    atd_solver_opts def;
    atd_solver_opts_default(&def);
    printf("\nVariable step (CVODE, default settings rtol = %g, atol = %g x nominal, BDF order "
           "<= %d), median of %d runs;\n'stock' = SUNDIALS' own vector operations, dense LU, "
           "difference-quotient Jacobian and root finding,\nrun interleaved with the tuned "
           "path:\n", def.rtol, def.atol, def.max_order, b->repeat);
    printf("%-22s %5s %8s %8s %8s %7s %7s %7s %5s %5s %5s %4s %5s %6s %6s\n", "case", "sim s",
           "wall ms", "final", "stock", "speedup", "x calib", "x real", "steps", "rhs", "jac",
           "evts", "rows", "us/rhs", "model");
    double *w_rows = malloc(3 * sizeof(double) * (size_t)b->repeat);
    if (w_rows == NULL) {
        return 1;
    }
    double *w_final = w_rows + b->repeat, *w_stock = w_rows + 2 * (size_t)b->repeat;
    int status = 0;
    for (size_t k = 0; k < N_SCENARIOS; k++) {
        atd_scenario *s = load(b, scenarios[k]);
        if (s == NULL) {
            status = 1;
            continue;
        }
        atd_scenario stock = *s;
        stock.solver.kernels = ATD_CVODE_STOCK;
        atd_run_result r = {0}, rf = {0}, rs = {0};
        for (int i = 0; i < b->repeat; i++) {
            w_rows[i] = timed_run(b, s, 1, &r, &status);
            w_final[i] = timed_run(b, s, 0, &rf, &status);
            w_stock[i] = timed_run(b, &stock, 1, &rs, &status);
        }
        double med = median(w_rows, (size_t)b->repeat);
        double med_f = median(w_final, (size_t)b->repeat);
        double med_s = median(w_stock, (size_t)b->repeat);
        const atd_solver_stats *st = &r.stats;
        long events = st->state_events + st->time_events;
        /* The model's share: its evaluations at their isolated driveline costs (the rig's
         * are cheaper, so there it is an upper bound). */
        double model_s = (double)st->rhs_evals * c->rhs_s + (double)st->root_evals * c->g_s +
                         (double)st->rows * c->y_s + (double)st->jac_evals * c->jac_s;
        int driveline = s->kind == ATD_SCENARIO_DRIVELINE;
        printf("%-22s %5.0f %8.3f %8.3f %8.3f %6.2fx %7.3f %7.0f %5ld %5ld %5ld %4ld %5ld %6.3f "
               "%5.0f%%%s\n", scenarios[k], s->duration_s, med * 1e3, med_f * 1e3, med_s * 1e3,
               med_s / med, med / b->cal_s, s->duration_s / med, st->steps, st->rhs_evals,
               st->jac_evals, events, st->rows, med / (double)st->rhs_evals * 1e6,
               100.0 * model_s / med, driveline ? "" : " (<)");
        record(b, scenarios[k], "simulated", s->duration_s, "s");
        record(b, scenarios[k], "wall_median", med, "s");
        record(b, scenarios[k], "wall_median_final_row_only", med_f, "s");
        record(b, scenarios[k], "wall_median_stock_kernels", med_s, "s");
        record(b, scenarios[k], "speedup_vs_stock_kernels", med_s / med, "-");
        record(b, scenarios[k], "ratio_to_calibration", med / b->cal_s, "-");
        record(b, scenarios[k], "real_time_factor", s->duration_s / med, "-");
        record(b, scenarios[k], "steps", (double)st->steps, "-");
        record(b, scenarios[k], "rhs_evals", (double)st->rhs_evals, "-");
        record(b, scenarios[k], "jac_evals", (double)st->jac_evals, "-");
        record(b, scenarios[k], "root_evals", (double)st->root_evals, "-");
        record(b, scenarios[k], "newton_iters", (double)st->nonlin_iters, "-");
        record(b, scenarios[k], "lin_setups", (double)st->lin_setups, "-");
        record(b, scenarios[k], "state_events", (double)st->state_events, "-");
        record(b, scenarios[k], "time_events", (double)st->time_events, "-");
        record(b, scenarios[k], "rows", (double)st->rows, "-");
        record(b, scenarios[k], "wall_per_rhs", med / (double)st->rhs_evals, "s");
        record(b, scenarios[k], "model_evaluation_share", model_s / med, "-");
        record(b, scenarios[k], "steps_stock_kernels", (double)rs.stats.steps, "-");
        record(b, scenarios[k], "rhs_evals_stock_kernels", (double)rs.stats.rhs_evals, "-");
        atd_scenario_destroy(s);
    }
    printf("  wall ms: whole run with every output row; final: final row only; x real: "
           "simulated / wall time;\n  us/rhs: wall time per RHS evaluation; model: share of "
           "the wall time in model evaluations\n  (counts x isolated costs; (<): rig, "
           "priced at driveline costs, an upper bound).\n");
    free(w_rows);
    return status;
}

/* ---- 3b. drive cycles ----------------------------------------------------------------- */

/* A cycle's scenario: the paper's car, the driver's defaults, rows every 0.1 s. */
static atd_scenario *cycle_scenario(const bench *b, const char *file, atd_cycle **cy)
{
    char path[1200];
    snprintf(path, sizeof path, "%s/%s", ATD_SOURCE_DIR "/cycles", file);
    *cy = atd_cycle_load(b->ctx, path);
    atd_scenario *s = *cy != NULL ? atd_scenario_create(b->ctx, ATD_SCENARIO_DRIVELINE) : NULL;
    if (s == NULL || atd_cycle_apply(b->ctx, *cy, s) != ATD_OK) {
        fprintf(stderr, "atdrive-bench: %s: %s\n", file, atd_ctx_message(b->ctx));
        atd_scenario_destroy(s);
        atd_cycle_destroy(*cy);
        *cy = NULL;
        return NULL;
    }
    s->output_interval_s = 0.1;
    return s;
}

static int run_cycles(const bench *b)
{
    static const char *const files[] = {"udds.csv", "wltc_3b.csv"};
    enum { N_CYCLES = 2, N_PAPER = 4 };
    static const char *const paper[N_PAPER] = {"fig07_accel_lockup", "fig07_accel_no_lockup",
                                               "fig11_engine_braking", "fig11_neutral_coast"};
    atd_scenario *cs[N_CYCLES] = {0}, *ps[N_PAPER] = {0};
    atd_cycle *cy[N_CYCLES] = {0};
    size_t rep = (size_t)b->repeat;
    double *w = malloc(sizeof(double) * rep * (N_CYCLES + 1));
    int status = w == NULL;
    for (int k = 0; k < N_CYCLES && status == 0; k++) {
        cs[k] = cycle_scenario(b, files[k], &cy[k]);
        status |= cs[k] == NULL;
    }
    double paper_sim = 0.0;
    for (int k = 0; k < N_PAPER && status == 0; k++) {
        ps[k] = load(b, paper[k]);
        status |= ps[k] == NULL;
        paper_sim += ps[k] != NULL ? ps[k]->duration_s : 0.0;
    }
    atd_run_result r[N_CYCLES], rp;
    /* 3c: the backward mode's maps, and its runs at the trace's steps and at 0.1 s. */
    atd_backward_map *bm[N_CYCLES] = {0};
    double map_s[N_CYCLES] = {0};
    double *bw = malloc(sizeof(double) * rep * 2 * N_CYCLES);
    atd_backward_result *br = malloc(sizeof *br);
    status |= bw == NULL || br == NULL;
    for (int k = 0; k < N_CYCLES && status == 0; k++) {
        double t0 = now_s();
        bm[k] = atd_backward_map_create(b->ctx, cs[k]);
        map_s[k] = now_s() - t0;
        if (bm[k] == NULL) {
            fprintf(stderr, "atdrive-bench: backward map: %s\n", atd_ctx_message(b->ctx));
            status = 1;
        }
    }
    for (int i = 0; i < b->repeat && status == 0; i++) {
        for (int k = 0; k < N_CYCLES; k++) {
            w[(size_t)k * rep + (size_t)i] = timed_run(b, cs[k], 1, &r[k], &status);
            for (int j = 0; j < 2 && status == 0; j++) {
                double t0 = now_s();
                status |= atd_backward_run(b->ctx, bm[k], cy[k], cs[k], j ? 0.1 : 0.0, NULL,
                                           NULL, br) != ATD_OK;
                bw[((size_t)k * 2 + (size_t)j) * rep + (size_t)i] = now_s() - t0;
            }
        }
        double sum = 0.0;
        for (int k = 0; k < N_PAPER; k++) {
            sum += timed_run(b, ps[k], 1, &rp, &status);
        }
        w[N_CYCLES * rep + (size_t)i] = sum;
    }
    if (status == 0) {
        double paper_med = median(w + N_CYCLES * rep, rep);
        double paper_per_s = paper_med / paper_sim;
        printf("\nDrive cycles with the driver model (CVODE, default settings, every row: 10 Hz "
               "and events),\nmedian of %d runs, interleaved with the paper's four driveline "
               "scenarios (%.0f s simulated,\n%.3f ms, %.1f us per simulated second):\n",
               b->repeat, paper_sim, paper_med * 1e3, paper_per_s * 1e6);
        printf("%-10s %7s %8s %8s %7s %7s %6s %6s %6s %9s\n", "cycle", "sim s", "wall ms",
               "x real", "steps", "rhs", "jac", "evts", "rows", "x paper/s");
        for (int k = 0; k < N_CYCLES; k++) {
            double med = median(w + (size_t)k * rep, rep);
            const atd_solver_stats *st = &r[k].stats;
            double sim = cs[k]->duration_s;
            double ratio = (med / sim) / paper_per_s;
            printf("%-10s %7.0f %8.3f %8.0f %7ld %7ld %6ld %6ld %6ld %8.2fx\n", cy[k]->name, sim,
                   med * 1e3, sim / med, st->steps, st->rhs_evals, st->jac_evals,
                   st->state_events + st->time_events, st->rows, ratio);
            record(b, cy[k]->name, "simulated", sim, "s");
            record(b, cy[k]->name, "wall_median", med, "s");
            record(b, cy[k]->name, "real_time_factor", sim / med, "-");
            record(b, cy[k]->name, "steps", (double)st->steps, "-");
            record(b, cy[k]->name, "rhs_evals", (double)st->rhs_evals, "-");
            record(b, cy[k]->name, "state_events", (double)st->state_events, "-");
            record(b, cy[k]->name, "rows", (double)st->rows, "-");
            record(b, cy[k]->name, "cost_per_simulated_s_over_paper", ratio, "-");
        }
        record(b, "paper_driveline", "wall_median", paper_med, "s");
        record(b, "paper_driveline", "wall_per_simulated_s", paper_per_s, "s");
        printf("  x paper/s: wall time per simulated second over the paper scenarios' (same "
               "runs, interleaved).\n");
        printf("\nThe same cycles backward (quasi-static, atdrive/backward.h), median of %d runs "
               "interleaved\nwith the forward runs above; the steady maps built once per "
               "parameter set:\n", b->repeat);
        printf("%-10s %9s %10s %10s %12s %12s\n", "cycle", "map ms", "trace ms", "0.1 s ms",
               "fwd/trace", "fwd/0.1 s");
        for (int k = 0; k < N_CYCLES; k++) {
            double fwd = median(w + (size_t)k * rep, rep);
            double b1 = median(bw + (size_t)k * 2 * rep, rep);
            double b2 = median(bw + ((size_t)k * 2 + 1) * rep, rep);
            printf("%-10s %9.3f %10.4f %10.4f %11.0fx %11.0fx\n", cy[k]->name, map_s[k] * 1e3,
                   b1 * 1e3, b2 * 1e3, fwd / b1, fwd / b2);
            char name[ATD_NAME_LEN + 16];
            snprintf(name, sizeof name, "%s_backward", cy[k]->name);
            record(b, name, "map_build", map_s[k], "s");
            record(b, name, "wall_median_trace_steps", b1, "s");
            record(b, name, "wall_median_0.1s_steps", b2, "s");
            record(b, name, "forward_over_backward", fwd / b1, "-");
        }
    }
    for (int k = 0; k < N_CYCLES; k++) {
        atd_backward_map_destroy(bm[k]);
    }
    free(bw);
    free(br);
    for (int k = 0; k < N_CYCLES; k++) {
        atd_scenario_destroy(cs[k]);
        atd_cycle_destroy(cy[k]);
    }
    for (int k = 0; k < N_PAPER; k++) {
        atd_scenario_destroy(ps[k]);
    }
    free(w);
    return status;
}

/* ---- 4. fixed step ------------------------------------------------------------------------ */

enum { FIXED_MAX_RUNS = 1000, FIXED_MAX_EVENT_STEPS = 256 };

/* Timings of one event policy in run_fixed. */
typedef struct fixed_case {
    atd_fixed_events events;
    const char *label;
    int flush;          /* other data through the caches before every run (fixed_flush) */
    atd_fixed *f;
    double *best;       /* per step: the minimum over the runs */
    double worst_raw;
    double *run_med;    /* per run: its median step */
    long event_steps;
    /* The steps with events (the first FIXED_MAX_EVENT_STEPS of them) and their cost in
     * every run: ev_cost[j * runs + rep]. */
    size_t ev_step[FIXED_MAX_EVENT_STEPS];
    int n_ev;
    double *ev_cost;
} fixed_case;

/* Other work between runs: 4 MiB written, twice a core's own caches (L1 and L2) on the
 * development machine, so that a run meets the code and data of each kind of event, when it
 * first needs them, where a real-time program that does other things between events would
 * find them. */
#define FIXED_FLUSH_BYTES (4u << 20)

static void fixed_flush(void)
{
    static unsigned char buf[FIXED_FLUSH_BYTES];
    static unsigned char round;
    memset(buf, ++round, sizeof buf);
    __asm__ volatile("" : : "r"(buf) : "memory"); /* the stores are not dead */
}

/* A run's median step from a histogram of 1 ns bins (up to 16 us; dearer steps are above
 * any median), so that a run leaves nothing more in the caches than its steps did. */
#define FIXED_HIST_BINS 16384

/* The initial state of a's model at the scenario's start time into x. */
static int initial_state(atd_assembly *a, const atd_scenario *s, double *x)
{
    const atd_model *m = atd_assembly_model(a);
    return m->ops->initialize(m->self, s->t_start_s, x);
}

/* One timed run of fc: every step of a whole run. hist: FIXED_HIST_BINS counters. */
static int fixed_run(atd_assembly *a, const atd_scenario *s, fixed_case *fc, size_t n_steps,
                     int rep, int runs, double *x0, unsigned *hist)
{
    if (fc->flush) {
        fixed_flush();
    }
    memset(hist, 0, FIXED_HIST_BINS * sizeof *hist);
    initial_state(a, s, x0);
    int status = atd_fixed_start(fc->f, s->t_start_s, s->t_start_s + s->duration_s,
                                 s->output_interval_s, x0, discard_row, NULL) != ATD_OK;
    long events_before = 0;
    int j = 0; /* next event step (known from run 0 on) */
    for (size_t i = 0; !status && i < n_steps; i++) {
        double t0 = now_s();
        status = atd_fixed_step(fc->f) != ATD_OK;
        double dt = now_s() - t0;
        fc->best[i] = fmin(fc->best[i], dt);
        fc->worst_raw = fmax(fc->worst_raw, dt);
        double bin = floor(dt * 1e9);
        hist[bin < FIXED_HIST_BINS - 1 ? (size_t)bin : FIXED_HIST_BINS - 1]++;
        if (rep == 0) {
            atd_solver_stats st;
            atd_fixed_get_stats(fc->f, &st);
            long ev = st.state_events + st.time_events;
            if (ev != events_before && fc->n_ev < FIXED_MAX_EVENT_STEPS) {
                fc->ev_step[fc->n_ev++] = i;
            }
            fc->event_steps += ev != events_before;
            events_before = ev;
        }
        if (j < fc->n_ev && fc->ev_step[j] == i) {
            fc->ev_cost[(size_t)j * (size_t)runs + (size_t)rep] = dt;
            j++;
        }
    }
    size_t below = 0, b = 0;
    while (b < FIXED_HIST_BINS - 1 && below + hist[b] < (n_steps + 1) / 2) {
        below += hist[b++];
    }
    fc->run_med[rep] = ((double)b + 0.5) * 1e-9;
    return status;
}

static void fixed_report(const bench *b, const char *name, fixed_case *fc, size_t n_steps,
                         int reps, double t0, double *sorted)
{
    size_t i_worst = 0;
    for (size_t i = 1; i < n_steps; i++) {
        i_worst = fc->best[i] > fc->best[i_worst] ? i : i_worst;
    }
    /* The event step that is dearest in a typical run: the largest median over the runs. */
    double ev_typical = 0.0;
    for (int j = 0; j < fc->n_ev; j++) {
        ev_typical = fmax(ev_typical, median(fc->ev_cost + (size_t)j * (size_t)reps,
                                             (size_t)reps));
    }
    double med = median(fc->run_med, (size_t)reps);
    memcpy(sorted, fc->best, n_steps * sizeof *sorted);
    double med_best = median(sorted, n_steps);
    double worst_best = sorted[n_steps - 1];
    double p999 = sorted[(size_t)(0.999 * (double)(n_steps - 1))];
    printf("%-22s %-8s %7.3f %7.3f %7.3f %7.3f %6.2f %8.0f %7ld\n", name, fc->label,
           med * 1e6, med_best * 1e6, p999 * 1e6, worst_best * 1e6, worst_best / med_best,
           FIXED_STEP_S / med, fc->event_steps);
    printf("%-30s (worst: the step to t = %.3f s; the dearest event step, median over the "
           "runs: %.3f us;\n%-31s worst single step of all runs, with preemption: %.1f us)\n", "",
           t0 + (double)(i_worst + 1) * FIXED_STEP_S, ev_typical * 1e6, "",
           fc->worst_raw * 1e6);
    char what[128];
    snprintf(what, sizeof what, "%s_events_%s", name, fc->label);
    record(b, what, "fixed_step", FIXED_STEP_S, "s");
    record(b, what, "fixed_step_cost_median", med, "s");
    record(b, what, "fixed_step_cost_median_of_minima", med_best, "s");
    record(b, what, "fixed_step_cost_p99_9_of_minima", p999, "s");
    record(b, what, "fixed_step_cost_worst_of_minima", worst_best, "s");
    record(b, what, "fixed_step_worst_over_median", worst_best / med_best, "-");
    record(b, what, "fixed_step_cost_worst_raw", fc->worst_raw, "s");
    record(b, what, "fixed_step_worst_end_time", t0 + (double)(i_worst + 1) * FIXED_STEP_S, "s");
    record(b, what, "fixed_step_event_cost_worst_median_over_runs", ev_typical, "s");
    record(b, what, "fixed_step_real_time_factor", FIXED_STEP_S / med, "-");
    record(b, what, "fixed_steps_with_events", (double)fc->event_steps, "-");
}

/* Runs of the warm measurement (their minima vary little). */
#define FIXED_WARM_RUNS 21

/* The grid policy's steps right after the same step of an identical run (its leader, on
 * its own assembly, one step ahead in lockstep): what a step costs with its code and the
 * branch history already in place, against the cold cost that fixed_run measures. The
 * per-step minima over the runs go to best. Returns the status. */
static int fixed_warm(atd_scenario *s, atd_assembly *lead_a, atd_fixed *lead,
                      atd_assembly *a, atd_fixed *f, size_t n_steps, int runs, double *x0,
                      double *best)
{
    int status = 0;
    for (size_t i = 0; i < n_steps; i++) {
        best[i] = INFINITY;
    }
    for (int rep = 0; !status && rep < runs; rep++) {
        double t1 = s->t_start_s + s->duration_s;
        initial_state(lead_a, s, x0);
        status = atd_fixed_start(lead, s->t_start_s, t1, s->output_interval_s, x0, discard_row,
                                 NULL) != ATD_OK;
        initial_state(a, s, x0);
        status = status || atd_fixed_start(f, s->t_start_s, t1, s->output_interval_s, x0,
                                           discard_row, NULL) != ATD_OK;
        for (size_t i = 0; !status && i < n_steps; i++) {
            status = atd_fixed_step(lead) != ATD_OK;
            double t0 = now_s();
            status = status || atd_fixed_step(f) != ATD_OK;
            best[i] = fmin(best[i], now_s() - t0);
        }
    }
    return status;
}

/* Runs of the resident case (back to back, little varying). */
#define FIXED_RESIDENT_RUNS 51

/* Per-step cost of the fixed-step mode on one scenario, with state events located and at
 * the grid: the runs of the two alternate, so that both see the same load, each after other
 * data has gone through the caches (fixed_flush), and each step's minimum over the runs sheds
 * preemption and the machine's slower spells. Then the grid policy resident (its runs back to
 * back, nothing between them) and warm (fixed_warm). */
static int run_fixed(const bench *b, const char *name)
{
    atd_scenario *s = load(b, name);
    atd_assembly *a = s != NULL ? atd_assembly_create(b->ctx, s) : NULL;
    if (a == NULL) {
        atd_scenario_destroy(s);
        return 1;
    }
    const atd_model *m = atd_assembly_model(a);
    size_t n_steps = (size_t)ceil(s->duration_s / FIXED_STEP_S - 1e-9);
    /* Enough runs for the per-step minima to settle (a run is 30-50 ms): a step with an event
     * pays for caches that the steps before it have taken over, by an amount that varies
     * from run to run with what else the machine runs. */
    int reps = b->fixed_runs;
    int reps_resident = reps < FIXED_RESIDENT_RUNS ? reps : FIXED_RESIDENT_RUNS;
    enum { N_CASES = 3 };
    fixed_case fc[N_CASES] = {
        {.events = ATD_FIXED_EVENTS_LOCATED, .label = "located", .flush = 1},
        {.events = ATD_FIXED_EVENTS_GRID, .label = "grid", .flush = 1},
        {.events = ATD_FIXED_EVENTS_GRID, .label = "resident", .flush = 0}};
    double *mem = malloc(sizeof(double) * n_steps * (N_CASES + 2));
    double *per_run =
        malloc(sizeof(double) * (size_t)reps * N_CASES * (1 + FIXED_MAX_EVENT_STEPS));
    unsigned *hist = malloc(FIXED_HIST_BINS * sizeof *hist);
    double *x0 = calloc(m->nx, sizeof *x0);
    int status = mem == NULL || per_run == NULL || hist == NULL || x0 == NULL;
    double *warm = status ? NULL : mem + N_CASES * n_steps;
    double *sorted = status ? NULL : warm + n_steps;
    for (int c = 0; c < N_CASES && !status; c++) {
        atd_solver_opts o;
        atd_solver_opts_default(&o);
        o.fixed.step_s = FIXED_STEP_S;
        o.fixed.events = fc[c].events;
        fc[c].f = atd_fixed_create(b->ctx, m, &o);
        fc[c].best = mem + (size_t)c * n_steps;
        fc[c].run_med = per_run + (size_t)c * (size_t)reps * (1 + FIXED_MAX_EVENT_STEPS);
        fc[c].ev_cost = fc[c].run_med + reps;
        for (size_t i = 0; i < n_steps; i++) {
            fc[c].best[i] = INFINITY;
        }
        status = fc[c].f == NULL;
    }
    for (int rep = 0; !status && rep < reps; rep++) {
        for (int c = 0; c < 2 && !status; c++) {
            status = fixed_run(a, s, &fc[c], n_steps, rep, reps, x0, hist);
        }
    }
    for (int rep = 0; !status && rep < reps_resident; rep++) {
        status = fixed_run(a, s, &fc[2], n_steps, rep, reps_resident, x0, hist);
    }
    /* The warm grid steps, on a second assembly that leads and the resident case's
     * integrator (its runs are over) that follows. */
    atd_assembly *lead_a = status ? NULL : atd_assembly_create(b->ctx, s);
    atd_solver_opts og;
    atd_solver_opts_default(&og);
    og.fixed.step_s = FIXED_STEP_S;
    og.fixed.events = ATD_FIXED_EVENTS_GRID;
    atd_fixed *lead = lead_a != NULL ? atd_fixed_create(b->ctx, atd_assembly_model(lead_a), &og)
                                     : NULL;
    status = status || lead == NULL ||
             fixed_warm(s, lead_a, lead, a, fc[2].f, n_steps, reps < FIXED_WARM_RUNS ? reps :
                        FIXED_WARM_RUNS, x0, warm);
    if (status) {
        fprintf(stderr, "atdrive-bench: fixed step %s: %s\n", name, atd_ctx_message(b->ctx));
    } else {
        for (int c = 0; c < N_CASES; c++) {
            fixed_report(b, name, &fc[c], n_steps, c == 2 ? reps_resident : reps, s->t_start_s,
                         sorted);
        }
        size_t i_worst = 0;
        for (size_t i = 1; i < n_steps; i++) {
            i_worst = warm[i] > warm[i_worst] ? i : i_worst;
        }
        double w_worst = warm[i_worst];
        memcpy(sorted, warm, n_steps * sizeof *sorted);
        double w_med = median(sorted, n_steps);
        printf("%-22s %-8s %7s %7.3f %7s %7.3f %6.2f   (warm: each step right after the same "
               "step of a twin run;\n%-31s worst: the step to t = %.3f s; this step resident, "
               "as above: %.3f us)\n", name, "warm", "", w_med * 1e6, "", w_worst * 1e6,
               w_worst / w_med, "", s->t_start_s + (double)(i_worst + 1) * FIXED_STEP_S,
               fc[2].best[i_worst] * 1e6);
        char what[128];
        snprintf(what, sizeof what, "%s_events_grid_warm", name);
        record(b, what, "fixed_step_cost_median_of_minima", w_med, "s");
        record(b, what, "fixed_step_cost_worst_of_minima", w_worst, "s");
        record(b, what, "fixed_step_worst_over_median", w_worst / w_med, "-");
        record(b, what, "fixed_step_worst_end_time",
               s->t_start_s + (double)(i_worst + 1) * FIXED_STEP_S, "s");
        record(b, what, "fixed_step_worst_step_resident", fc[2].best[i_worst], "s");
    }
    atd_fixed_destroy(lead);
    atd_assembly_destroy(lead_a);
    free(mem);
    free(per_run);
    free(hist);
    free(x0);
    for (int c = 0; c < N_CASES; c++) {
        atd_fixed_destroy(fc[c].f);
    }
    atd_assembly_destroy(a);
    atd_scenario_destroy(s);
    return status;
}

/* ---- 5. batch ------------------------------------------------------------------------------ */

/* Variant i of the batch: vehicle mass from 90 % to 110 % of the base, in a pattern that
 * is deterministic and spreads over the whole range. */
static int batch_variant(void *user, size_t i, atd_scenario *s)
{
    const long *n = user;
    double u = (double)((i * 7919) % (size_t)*n) / (double)(*n > 1 ? *n - 1 : 1);
    s->vehicle.mass_kg *= 0.9 + 0.2 * u;
    s->vehicle.drag_coeff *= 1.05 - 0.1 * u;
    return ATD_OK;
}

/* Processor time of this process [s] (all its threads). */
static double cpu_s(void)
{
    struct rusage u;
    getrusage(RUSAGE_SELF, &u);
    return (double)(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
           1e-6 * (double)(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

/* Rounds of the batch comparison: one thread and two threads alternate, so that both see the
 * same load on a shared machine; the medians are compared. */
#define BATCH_ROUNDS 3

static int run_batch(const bench *b)
{
    atd_scenario *s = load(b, "fig11_engine_braking");
    atd_batch_result *res = malloc(sizeof *res * (size_t)b->batch);
    if (s == NULL || res == NULL) {
        free(res);
        atd_scenario_destroy(s);
        return 1;
    }
    long n = b->batch;
    size_t ny, c_speed = 0;
    const atd_var *vars = atd_scenario_outputs(s->kind, &ny);
    while (c_speed + 1 < ny && c_speed + 1 < 64 &&
           strcmp(vars[c_speed].name, "vehicle_speed_m_s") != 0) {
        c_speed++;
    }
    double w1[BATCH_ROUNDS], w2[BATCH_ROUNDS], cores[BATCH_ROUNDS], sum[2] = {0.0, 0.0};
    int status = 0;
    for (int round = 0; round < BATCH_ROUNDS && !status; round++) {
        for (int threads = 1; threads <= 2 && !status; threads++) {
            double t0 = now_s(), c0 = cpu_s();
            status = atd_run_batch(b->ctx, s, (size_t)n, batch_variant, &n, threads, res) !=
                     ATD_OK;
            double w = now_s() - t0;
            /* Processor time over wall time: 2 when both cores worked for the batch, less
             * when other processes held one (then the speed-up says more about the machine
             * than about the code). */
            if (threads == 1) {
                w1[round] = w;
            } else {
                w2[round] = w;
                cores[round] = (cpu_s() - c0) / w;
            }
            /* The final vehicle speeds of all variants, summed in index order. */
            double total = 0.0;
            for (long i = 0; !status && i < n; i++) {
                total += res[i].run.final_row[c_speed];
            }
            if (round == 0) {
                sum[threads - 1] = total;
            } else if (total != sum[threads - 1]) {
                status = 1;
            }
        }
    }
    if (status) {
        fprintf(stderr, "atdrive-bench: batch: %s\n", atd_ctx_message(b->ctx));
    } else {
        double m1 = median(w1, BATCH_ROUNDS), m2 = median(w2, BATCH_ROUNDS);
        double mc = median(cores, BATCH_ROUNDS);
        printf("%ld variants of fig11_engine_braking (final row only), median of %d rounds: 1 "
               "thread %.3f s (%.3f ms per run), 2 threads %.3f s: speed-up %.2fx%s;\n  "
               "processor time / wall time with 2 threads %.2f (2.00: both cores were free); "
               "same results on 1 and 2 threads: %s\n", n, BATCH_ROUNDS, m1,
               m1 / (double)n * 1e3, m2, m1 / m2,
               atd_batch_parallel() ? "" : " (built without OpenMP)", mc,
               sum[0] == sum[1] ? "yes" : "NO");
        record(b, "batch_fig11", "variants", (double)n, "-");
        record(b, "batch_fig11", "wall_1_thread", m1, "s");
        record(b, "batch_fig11", "wall_2_threads", m2, "s");
        record(b, "batch_fig11", "speedup_2_threads", m1 / m2, "-");
        record(b, "batch_fig11", "cores_used_2_threads", mc, "-");
    }
    free(res);
    atd_scenario_destroy(s);
    return status || sum[0] != sum[1];
}

/* ---- 6. converter map ---------------------------------------------------------------------- */

static int run_map(const bench *b, double *times)
{
    atd_converter_params p;
    atd_converter_params_default(&p);
    atd_converter tc;
    if (atd_converter_init(b->ctx, &tc, &p) != ATD_OK) {
        return 1;
    }
    const int npts = 10000;
    double checksum = 0.0;
    for (int i = 0; i < b->repeat; i++) {
        double t0 = now_s();
        for (int j = 0; j < npts; j++) {
            atd_converter_steady_point pt;
            double wp = 209.43951023931953;
            atd_converter_steady(&tc, wp, wp * 2.0 * j / (npts - 1), &pt);
            checksum += pt.flow_m3_s;
        }
        times[i] = now_s() - t0;
    }
    double med = median(times, (size_t)b->repeat);
    printf("\nconverter map, 10,000 steady points: %.3f ms (median), %.3g points/s, %.3f x "
           "calib (checksum %.6g)\n", med * 1e3, npts / med, med / b->cal_s, checksum);
    record(b, "map_10000", "wall_median", med, "s");
    record(b, "map_10000", "points_per_s", npts / med, "1/s");
    record(b, "map_10000", "ratio_to_calibration", med / b->cal_s, "-");
    return 0;
}

/* ---- 6b. converter fit ------------------------------------------------------------------------ */

static int run_fit(const bench *b, double *times)
{
    static atd_fit_data d;
    static atd_fit_result r;
    if (atd_fit_read_csv(b->ctx, ATD_SOURCE_DIR "/data/converters/gm_4l60e_drive.csv", NAN, &d) !=
        ATD_OK) {
        fprintf(stderr, "bench: %s\n", atd_ctx_message(b->ctx));
        return 1;
    }
    atd_converter_params p;
    atd_converter_params_default(&p);
    int free_mask[ATD_FIT_NPARAM];
    for (size_t i = 0; i < ATD_FIT_NPARAM; i++) {
        free_mask[i] = 1;
    }
    for (int i = 0; i < b->repeat; i++) {
        double t0 = now_s();
        if (atd_fit_run(b->ctx, &p, free_mask, &d, 500, &r) != ATD_OK) {
            fprintf(stderr, "bench: %s\n", atd_ctx_message(b->ctx));
            return 1;
        }
        times[i] = now_s() - t0;
    }
    double med = median(times, (size_t)b->repeat);
    printf("\nconverter fit, GM 4L60E (29 points, 12 parameters, 8 starts, %zu iterations): "
           "%.3f ms (median), rms TR %.4g, K %.3g %%\n", r.iterations, med * 1e3, r.rms_tr,
           100.0 * r.rms_k_rel);
    record(b, "fit_4l60e", "wall_median", med, "s");
    record(b, "fit_4l60e", "ratio_to_calibration", med / b->cal_s, "-");
    return 0;
}

/* ---- 7. output: number formatting and the CSV writer ---------------------------------------- */

/* Rows of a run collected in memory (row callback). */
typedef struct row_store {
    double *v;
    size_t n, cap, ny;
} row_store;

static int store_row(void *user, double t, const double *y, size_t ny, atd_row_kind kind)
{
    (void)t;
    (void)kind;
    row_store *r = user;
    if (r->n + ny > r->cap) {
        size_t cap = r->cap ? 2 * r->cap : 65536;
        while (cap < r->n + ny) {
            cap *= 2;
        }
        double *v = realloc(r->v, cap * sizeof *v);
        if (v == NULL) {
            return ATD_ERR_NOMEM;
        }
        r->v = v;
        r->cap = cap;
    }
    memcpy(r->v + r->n, y, ny * sizeof *y);
    r->n += ny;
    r->ny = ny;
    return 0;
}

enum { FMT_SHORTEST, FMT_G17, FMT_G10, FMT_KINDS };

/* Processor time of this thread [s]: a pass of formatting is too short to suffer from the
 * scheduler, but on a shared machine it may be preempted; this does not count that. */
static double thread_cpu_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* Processor time of formatting v[n] once in the given way [s]; *sink collects the lengths. */
static double format_pass(const double *v, size_t n, int kind, size_t *sink)
{
    char buf[64];
    size_t total = 0;
    double t0 = thread_cpu_s();
    for (size_t i = 0; i < n; i++) {
        if (kind == FMT_SHORTEST) {
            total += atd_fmt_double(v[i], buf);
        } else {
            int len = kind == FMT_G17 ? snprintf(buf, sizeof buf, "%.17g", v[i])
                                      : snprintf(buf, sizeof buf, "%.10g", v[i]);
            total += len > 0 ? (size_t)len : 0;
        }
    }
    double w = thread_cpu_s() - t0;
    *sink += total;
    return w;
}

/* ns per value of the three ways over v[n], median of rounds interleaved; per[FMT_KINDS]. */
static void format_costs(const double *v, size_t n, int rounds, double *per, size_t *sink)
{
    double w[FMT_KINDS][MAX_REPEAT];
    for (int r = 0; r < rounds; r++) {
        for (int k = 0; k < FMT_KINDS; k++) {
            w[k][r] = format_pass(v, n, k, sink);
        }
    }
    for (int k = 0; k < FMT_KINDS; k++) {
        per[k] = median(w[k], (size_t)rounds) / (double)n * 1e9;
    }
}

/* The CSV writer before the shortest formatter: fprintf "%.10g" per value into a 64 KiB stdio
 * buffer, then fflush, fsync, close and rename, as src/writers/csv.c did. 0 or -1. */
static int legacy_csv(const char *path, const atd_var *cols, const row_store *rows,
                      double *commit_s)
{
    char tmp[4096];
    snprintf(tmp, sizeof tmp, "%s.partial-legacy", path);
    int fd = open(tmp, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
    FILE *f = fd >= 0 ? fdopen(fd, "w") : NULL;
    if (f == NULL) {
        if (fd >= 0) {
            close(fd);
        }
        return -1;
    }
    (void)setvbuf(f, NULL, _IOFBF, (size_t)64 * 1024);
    int bad = 0;
    for (size_t i = 0; i < rows->ny; i++) {
        bad |= fprintf(f, "%s%s", i > 0 ? "," : "", cols[i].name) < 0;
    }
    bad |= fputc('\n', f) == EOF;
    for (size_t r = 0; r + rows->ny <= rows->n && !bad; r += rows->ny) {
        for (size_t i = 0; i < rows->ny && !bad; i++) {
            double v = rows->v[r + i];
            const char *sep = i > 0 ? "," : "";
            int rc = isnan(v)   ? fprintf(f, "%snan", sep)
                     : isinf(v) ? fprintf(f, "%s%s", sep, v > 0 ? "inf" : "-inf")
                                : fprintf(f, "%s%.10g", sep, v);
            bad |= rc < 0;
        }
        bad |= fputc('\n', f) == EOF;
    }
    double t0 = now_s();
    bad |= fflush(f) != 0 || fsync(fileno(f)) != 0;
    bad |= fclose(f) != 0;
    bad |= rename(tmp, path) != 0;
    *commit_s = now_s() - t0;
    if (bad) {
        unlink(tmp);
    }
    return bad ? -1 : 0;
}

static int write_csv(atd_ctx *ctx, const char *path, const atd_var *cols,
                     const row_store *rows, double *commit_s)
{
    atd_csv *csv = atd_csv_open(ctx, path, cols, rows->ny);
    if (csv == NULL) {
        return -1;
    }
    for (size_t r = 0; r + rows->ny <= rows->n; r += rows->ny) {
        if (atd_csv_row(csv, rows->v + r) != ATD_OK) {
            atd_csv_abort(csv);
            return -1;
        }
    }
    double t0 = now_s();
    int rc = atd_csv_commit(csv);
    *commit_s = now_s() - t0;
    return rc == ATD_OK ? 0 : -1;
}

static uint64_t bench_splitmix64(uint64_t *s)
{
    uint64_t z = (*s += UINT64_C(0x9E3779B97F4A7C15));
    z = (z ^ (z >> 30)) * UINT64_C(0xBF58476D1CE4E5B9);
    z = (z ^ (z >> 27)) * UINT64_C(0x94D049BB133111EB);
    return z ^ (z >> 31);
}

#define OUTPUT_ROUNDS_MAX 7

static int run_output(const bench *b)
{
    atd_scenario *s = load(b, "fig11_engine_braking");
    row_store rows = {0};
    atd_run_result res;
    if (s == NULL || atd_run_scenario(b->ctx, s, store_row, &rows, &res) != ATD_OK) {
        fprintf(stderr, "atdrive-bench: output: %s\n", atd_ctx_message(b->ctx));
        free(rows.v);
        atd_scenario_destroy(s);
        return 1;
    }
    size_t ny;
    const atd_var *cols = atd_scenario_outputs(s->kind, &ny);
    int rounds = b->repeat < OUTPUT_ROUNDS_MAX ? b->repeat : OUTPUT_ROUNDS_MAX;
    size_t sink = 0;
    /* Random finite doubles: uniform bit patterns (every exponent equally likely). */
    enum { N_RANDOM = 100000 };
    double *rnd = malloc(N_RANDOM * sizeof *rnd);
    if (rnd == NULL) {
        free(rows.v);
        atd_scenario_destroy(s);
        return 1;
    }
    uint64_t seed = 1;
    for (size_t i = 0; i < N_RANDOM;) {
        uint64_t bits = bench_splitmix64(&seed);
        double v;
        memcpy(&v, &bits, sizeof v);
        if (isfinite(v)) {
            rnd[i++] = v;
        }
    }
    double run_ns[FMT_KINDS], rnd_ns[FMT_KINDS];
    format_costs(rows.v, rows.n, rounds, run_ns, &sink);
    format_costs(rnd, N_RANDOM, rounds, rnd_ns, &sink);
    free(rnd);

    /* The whole CSV of the run, old writer and new, interleaved. */
    static const char path[] = "bench_output_fig11.csv";
    double w_old[OUTPUT_ROUNDS_MAX], w_new[OUTPUT_ROUNDS_MAX], c_old[OUTPUT_ROUNDS_MAX],
        c_new[OUTPUT_ROUNDS_MAX];
    int status = 0;
    long bytes_old = 0, bytes_new = 0;
    for (int r = 0; r < rounds && !status; r++) {
        double t0 = now_s();
        status |= legacy_csv(path, cols, &rows, &c_old[r]);
        w_old[r] = now_s() - t0;
        struct stat st;
        bytes_old = stat(path, &st) == 0 ? (long)st.st_size : -1;
        t0 = now_s();
        status |= write_csv(b->ctx, path, cols, &rows, &c_new[r]);
        w_new[r] = now_s() - t0;
        bytes_new = stat(path, &st) == 0 ? (long)st.st_size : -1;
    }
    unlink(path);
    if (status) {
        fprintf(stderr, "atdrive-bench: output: writing %s failed\n", path);
    } else {
        size_t nrows = rows.n / ny;
        double mo = median(w_old, (size_t)rounds), mn = median(w_new, (size_t)rounds);
        double mco = median(c_old, (size_t)rounds), mcn = median(c_new, (size_t)rounds);
        printf("\nOutput path, median of %d interleaved rounds:\n  number formatting, ns of "
               "processor time per value: shortest round trip / %%.17g / %%.10g\n    fig11_engine_braking's %zu "
               "values: %.1f / %.1f / %.1f  (%.1fx and %.1fx faster)\n    %d random finite "
               "doubles: %.1f / %.1f / %.1f  (%.1fx and %.1fx faster)\n  whole CSV of "
               "fig11_engine_braking (%zu rows x %zu columns, fsync and rename included):\n"
               "    %%.10g through stdio (before) %.2f ms, %ld bytes; shortest, 256 KiB blocks "
               "%.2f ms, %ld bytes: %.1fx\n    of which the last write, fsync, close and "
               "rename: %.2f ms before, %.2f ms after\n", rounds, rows.n, run_ns[FMT_SHORTEST],
               run_ns[FMT_G17], run_ns[FMT_G10], run_ns[FMT_G17] / run_ns[FMT_SHORTEST],
               run_ns[FMT_G10] / run_ns[FMT_SHORTEST], (int)N_RANDOM, rnd_ns[FMT_SHORTEST],
               rnd_ns[FMT_G17], rnd_ns[FMT_G10], rnd_ns[FMT_G17] / rnd_ns[FMT_SHORTEST],
               rnd_ns[FMT_G10] / rnd_ns[FMT_SHORTEST], nrows, ny, mo * 1e3, bytes_old,
               mn * 1e3, bytes_new, mo / mn, mco * 1e3, mcn * 1e3);
        record(b, "format_fig11_values", "shortest_per_value", run_ns[FMT_SHORTEST] * 1e-9, "s");
        record(b, "format_fig11_values", "printf_g17_per_value", run_ns[FMT_G17] * 1e-9, "s");
        record(b, "format_fig11_values", "printf_g10_per_value", run_ns[FMT_G10] * 1e-9, "s");
        record(b, "format_fig11_values", "speedup_vs_g17", run_ns[FMT_G17] / run_ns[FMT_SHORTEST],
               "-");
        record(b, "format_random", "shortest_per_value", rnd_ns[FMT_SHORTEST] * 1e-9, "s");
        record(b, "format_random", "printf_g17_per_value", rnd_ns[FMT_G17] * 1e-9, "s");
        record(b, "format_random", "printf_g10_per_value", rnd_ns[FMT_G10] * 1e-9, "s");
        record(b, "format_random", "speedup_vs_g17", rnd_ns[FMT_G17] / rnd_ns[FMT_SHORTEST], "-");
        record(b, "csv_fig11", "wall_median_printf_g10_stdio", mo, "s");
        record(b, "csv_fig11", "wall_median_shortest_blocks", mn, "s");
        record(b, "csv_fig11", "speedup", mo / mn, "-");
        record(b, "csv_fig11", "commit_printf_g10_stdio", mco, "s");
        record(b, "csv_fig11", "commit_shortest_blocks", mcn, "s");
        record(b, "csv_fig11", "bytes_printf_g10", (double)bytes_old, "B");
        record(b, "csv_fig11", "bytes_shortest", (double)bytes_new, "B");
    }
    if (sink == 42) {
        printf("(unlikely)\n");
    }
    free(rows.v);
    atd_scenario_destroy(s);
    return status;
}

/* ---- 8. the whole process ------------------------------------------------------------------ */

/* The environment handed to the child (POSIX: declared by the program). */
extern char **environ;

/* Processor time (user + system) of the children waited for so far [s]. */
static double children_cpu_s(void)
{
    struct rusage ru;
    if (getrusage(RUSAGE_CHILDREN, &ru) != 0) {
        return NAN;
    }
    return (double)ru.ru_utime.tv_sec + 1e-6 * (double)ru.ru_utime.tv_usec +
           (double)ru.ru_stime.tv_sec + 1e-6 * (double)ru.ru_stime.tv_usec;
}

/* Runs argv (output to /dev/null) and waits: wall and processor time of the child. 0, or -1
 * when it could not be started or did not exit with status 0. posix_spawn (a vfork in
 * glibc), so that the time is the child's, not the copy of this process's page tables. */
static int child_run(char *const *argv, double *wall_s, double *cpu_s_out)
{
    posix_spawn_file_actions_t fa;
    if (posix_spawn_file_actions_init(&fa) != 0) {
        return -1;
    }
    posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO, "/dev/null", O_WRONLY, 0);
    posix_spawn_file_actions_adddup2(&fa, STDOUT_FILENO, STDERR_FILENO);
    double c0 = children_cpu_s(), t0 = now_s();
    pid_t pid;
    int rc = posix_spawn(&pid, argv[0], &fa, NULL, argv, environ);
    posix_spawn_file_actions_destroy(&fa);
    if (rc != 0) {
        return -1;
    }
    int st = 0;
    while (waitpid(pid, &st, 0) < 0) {
        if (errno != EINTR) {
            return -1;
        }
    }
    *wall_s = now_s() - t0;
    *cpu_s_out = children_cpu_s() - c0;
    return WIFEXITED(st) && WEXITSTATUS(st) == 0 ? 0 : -1;
}

/* Processor time of this process, every thread (user + system) [s]. */
static double self_cpu_s(void)
{
    struct rusage ru;
    if (getrusage(RUSAGE_SELF, &ru) != 0) {
        return NAN;
    }
    return (double)ru.ru_utime.tv_sec + 1e-6 * (double)ru.ru_utime.tv_usec +
           (double)ru.ru_stime.tv_sec + 1e-6 * (double)ru.ru_stime.tv_usec;
}

static int csv_sink_row(void *user, double t, const double *y, size_t ny, atd_row_kind kind)
{
    (void)t;
    (void)ny;
    (void)kind;
    return atd_csv_row(user, y) == ATD_OK ? 0 : 1;
}

/* The run in this process with its CSV written as `atdrive run` writes it (every output,
 * open to commit), its formatting on the writer's thread (background 1) or in the run's
 * (0): wall and processor time of the process. 0, or -1 on failure. */
static int run_with_csv(const bench *b, const atd_scenario *s, int background, double *wall_s,
                        double *cpu_s)
{
    size_t ny = 0;
    const atd_var *vars = atd_scenario_outputs(s->kind, &ny);
    double c0 = self_cpu_s(), t0 = now_s();
    atd_csv *csv = atd_csv_open(b->ctx, "bench_process_inproc.csv", vars, ny);
    if (csv == NULL) {
        return -1;
    }
    atd_csv_set_thread(csv, background ? ATD_CSV_THREAD_ALWAYS : ATD_CSV_THREAD_NEVER);
    atd_run_result r;
    if (atd_run_scenario(b->ctx, s, csv_sink_row, csv, &r) != ATD_OK) {
        atd_csv_abort(csv);
        return -1;
    }
    int rc = atd_csv_commit(csv) == ATD_OK ? 0 : -1;
    *wall_s = now_s() - t0;
    *cpu_s = self_cpu_s() - c0;
    return rc;
}

static int run_process(const bench *b, const double *times)
{
    atd_scenario *s = load(b, "fig11_engine_braking");
    if (s == NULL) {
        return 1;
    }
    /* posix_spawn takes the arguments as char *const[]: writable copies. */
    char cli[1024], base[1024], cfg[1200], out[] = "bench_process_out",
         out_base[] = "bench_process_out_base", run[] = "run", opt_out[] = "--out",
         quiet[] = "--quiet", version[] = "--version", opt_cols[] = "--columns",
         one_col[] = "time_s";
    snprintf(cli, sizeof cli, "%s", b->cli);
    snprintf(base, sizeof base, "%s", b->cli_base != NULL ? b->cli_base : "");
    snprintf(cfg, sizeof cfg, "%s/fig11_engine_braking.cfg", b->dir);
    char *run_argv[] = {cli, run, cfg, opt_out, out, quiet, NULL};
    char *nocsv_argv[] = {cli, run, cfg, opt_out, out, quiet, opt_cols, one_col, NULL};
    char *version_argv[] = {cli, version, NULL};
    char *base_argv[] = {base, run, cfg, opt_out, out_base, quiet, NULL};
    int n = b->repeat;
    enum { W_RUN, C_RUN, W_VER, C_VER, W_IN, W_ONE, C_ONE, W_BASE, C_BASE, R_WALL, R_CPU,
           W_BG, C_BG, W_FG, C_FG, NV };
    double *v = malloc(sizeof(double) * NV * (size_t)n);
    if (v == NULL) {
        atd_scenario_destroy(s);
        return 1;
    }
#define AT(q, k) v[(size_t)(q) * (size_t)n + (size_t)(k)]
    int status = 0;
    for (int k = 0; k < n && status == 0; k++) {
        atd_run_result r;
        AT(W_IN, k) = timed_run(b, s, 1, &r, &status);
        /* This atdrive and the base in turn, each first every other round (each writes and
         * fsyncs 3 MB, which the next command may feel); then the rest. */
        int first = k % 2;
        if (status == 0 && b->cli_base != NULL && first &&
            child_run(base_argv, &AT(W_BASE, k), &AT(C_BASE, k)) != 0) {
            status = 1;
        }
        if (status == 0 && child_run(run_argv, &AT(W_RUN, k), &AT(C_RUN, k)) != 0) {
            status = 1;
        }
        if (status == 0 && b->cli_base != NULL && !first &&
            child_run(base_argv, &AT(W_BASE, k), &AT(C_BASE, k)) != 0) {
            status = 1;
        }
        if (status == 0 && (child_run(nocsv_argv, &AT(W_ONE, k), &AT(C_ONE, k)) != 0 ||
                            child_run(version_argv, &AT(W_VER, k), &AT(C_VER, k)) != 0)) {
            status = 1;
        }
        if (status != 0) {
            fprintf(stderr, "atdrive-bench: '%s run %s --out %s --quiet' (or with --columns "
                    "time_s), '%s --version' or the base '%s' failed\n", b->cli, cfg, out,
                    b->cli, base);
        }
        /* The two writers in this process in turn, each first every other round. */
        if (status == 0 &&
            (run_with_csv(b, s, first, &AT(first ? W_BG : W_FG, k),
                          &AT(first ? C_BG : C_FG, k)) != 0 ||
             run_with_csv(b, s, !first, &AT(first ? W_FG : W_BG, k),
                          &AT(first ? C_FG : C_BG, k)) != 0)) {
            fprintf(stderr, "atdrive-bench: the run with its CSV in this process failed: %s\n",
                    atd_ctx_message(b->ctx));
            status = 1;
        }
        if (b->cli_base != NULL && status == 0) {
            AT(R_WALL, k) = AT(W_RUN, k) / AT(W_BASE, k);
            AT(R_CPU, k) = AT(C_RUN, k) / AT(C_BASE, k);
        }
    }
    if (status == 0) {
        double med[NV];
        for (int q = 0; q < NV; q++) {
            med[q] = median(&AT(q, 0), (size_t)n);
        }
        double in = med[W_IN];
        printf("\nThe whole process, %s (medians of %d, interleaved):\n"
               "  in this process, every row evaluated and discarded: %8.3f ms wall\n"
               "  atdrive run ... --out DIR (CSV):                     %8.3f ms wall %8.3f ms "
               "processor = %.2fx / %.2fx the in-process run\n"
               "  the same with --columns time_s (CSV of one column):  %8.3f ms wall %8.3f ms "
               "processor\n"
               "  atdrive --version (start-up alone):                  %8.3f ms wall %8.3f ms "
               "processor\n", b->cli, n, in * 1e3, med[W_RUN] * 1e3, med[C_RUN] * 1e3,
               med[W_RUN] / in, med[C_RUN] / in, med[W_ONE] * 1e3, med[C_ONE] * 1e3,
               med[W_VER] * 1e3, med[C_VER] * 1e3);
        printf("  in this process, the run and its CSV (open to commit), formatted\n"
               "    on the writer's thread:                            %8.3f ms wall %8.3f ms "
               "processor\n"
               "    by the run's thread:                               %8.3f ms wall %8.3f ms "
               "processor\n", med[W_BG] * 1e3, med[C_BG] * 1e3, med[W_FG] * 1e3,
               med[C_FG] * 1e3);
        record(b, "process_fig11", "in_process_csv_thread_wall", med[W_BG], "s");
        record(b, "process_fig11", "in_process_csv_thread_cpu", med[C_BG], "s");
        record(b, "process_fig11", "in_process_csv_caller_wall", med[W_FG], "s");
        record(b, "process_fig11", "in_process_csv_caller_cpu", med[C_FG], "s");
        record(b, "process_fig11", "in_process_all_rows_wall", in, "s");
        record(b, "process_fig11", "cli_run_csv_wall", med[W_RUN], "s");
        record(b, "process_fig11", "cli_run_csv_cpu", med[C_RUN], "s");
        record(b, "process_fig11", "cli_run_csv_wall_ratio", med[W_RUN] / in, "-");
        record(b, "process_fig11", "cli_run_csv_cpu_ratio", med[C_RUN] / in, "-");
        record(b, "process_fig11", "cli_run_one_column_wall", med[W_ONE], "s");
        record(b, "process_fig11", "cli_run_one_column_cpu", med[C_ONE], "s");
        record(b, "process_fig11", "cli_version_wall", med[W_VER], "s");
        record(b, "process_fig11", "cli_version_cpu", med[C_VER], "s");
        if (b->cli_base != NULL) {
            printf("  base %s run ... --out DIR (CSV):   %8.3f ms wall %8.3f ms processor; this "
                   "one / base, pair by pair: %.3f wall, %.3f processor\n", b->cli_base,
                   med[W_BASE] * 1e3, med[C_BASE] * 1e3, med[R_WALL], med[R_CPU]);
            record(b, "process_fig11", "base_run_csv_wall", med[W_BASE], "s");
            record(b, "process_fig11", "base_run_csv_cpu", med[C_BASE], "s");
            record(b, "process_fig11", "run_csv_wall_ratio_to_base", med[R_WALL], "-");
            record(b, "process_fig11", "run_csv_cpu_ratio_to_base", med[R_CPU], "-");
        }
    }
#undef AT
    (void)times;
    free(v);
    atd_scenario_destroy(s);
    return status;
}

int main(int argc, char **argv)
{
    bench b = {.repeat = 21, .fixed_runs = 101, .batch = 1000,
               .dir = ATD_SOURCE_DIR "/scenarios", .cli = ATD_CLI};
    const char *csv_path = "bench_results.csv";
    int process_only = 0, cycles_only = 0;
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--repeat") == 0 && i + 1 < argc) {
            b.repeat = (int)strtol(argv[++i], NULL, 10);
        } else if (strcmp(argv[i], "--fixed-runs") == 0 && i + 1 < argc) {
            b.fixed_runs = (int)strtol(argv[++i], NULL, 10);
        } else if (strcmp(argv[i], "--batch") == 0 && i + 1 < argc) {
            b.batch = strtol(argv[++i], NULL, 10);
        } else if (strcmp(argv[i], "--csv") == 0 && i + 1 < argc) {
            csv_path = argv[++i];
        } else if (strcmp(argv[i], "--scenarios") == 0 && i + 1 < argc) {
            b.dir = argv[++i];
        } else if (strcmp(argv[i], "--cli") == 0 && i + 1 < argc) {
            b.cli = argv[++i];
        } else if (strcmp(argv[i], "--cli-base") == 0 && i + 1 < argc) {
            b.cli_base = argv[++i];
        } else if (strcmp(argv[i], "--process-only") == 0) {
            process_only = 1;
        } else if (strcmp(argv[i], "--cycles-only") == 0) {
            cycles_only = 1;
        } else {
            fprintf(stderr, "usage: atdrive-bench [--repeat N] [--fixed-runs N] [--batch N] "
                            "[--csv FILE] [--scenarios DIR] [--cli ATDRIVE]\n"
                            "                     [--cli-base ATDRIVE] [--process-only | "
                            "--cycles-only]\n");
            return 2;
        }
    }
    if (b.repeat < 1 || b.repeat > MAX_REPEAT || b.fixed_runs < 1 ||
        b.fixed_runs > FIXED_MAX_RUNS || b.batch < 1 || b.batch > 1000000) {
        fprintf(stderr, "atdrive-bench: --repeat must be 1..%d, --fixed-runs 1..%d and --batch "
                "1..1000000\n", MAX_REPEAT, (int)FIXED_MAX_RUNS);
        return 2;
    }
    char machine[512];
    describe_machine(machine, sizeof machine);
    double cal[5];
    for (int i = 0; i < 5; i++) {
        cal[i] = calibration_s();
    }
    b.cal_s = median(cal, 5);
    printf("machine: %s\ncalibration loop %.3f ms (median of 5)\n", machine, b.cal_s * 1e3);
    b.csv = fopen(csv_path, "w");
    b.ctx = atd_ctx_create();
    double *times = malloc(sizeof(double) * (size_t)b.repeat);
    if (b.csv == NULL || b.ctx == NULL || times == NULL) {
        perror(csv_path);
        return 1;
    }
    fprintf(b.csv, "case,metric,value,unit\n");
    fprintf(b.csv, "machine,\"%s\",,\n", machine);
    record(&b, "calibration", "wall_median", b.cal_s, "s");

    if (process_only || cycles_only) {
        int st = process_only ? run_process(&b, times) : run_cycles(&b);
        free(times);
        fclose(b.csv);
        atd_ctx_destroy(b.ctx);
        printf("results: %s\n", csv_path);
        return st;
    }
    eval_costs c;
    int status = measure_evals(&b, &c);
    if (status == 0) {
        printf("\nfull driveline (17 states), one evaluation in isolation (median over 8 states "
               "of fig11):\n  derivatives %.1f ns, indicators %.1f ns, outputs %.1f ns, "
               "Jacobian %.2f us (difference quotients: %.2f us, %.1fx)\n", c.rhs_s * 1e9,
               c.g_s * 1e9, c.y_s * 1e9, c.jac_s * 1e6, c.dq_jac_s * 1e6,
               c.dq_jac_s / c.jac_s);
        record(&b, "driveline_eval", "derivatives", c.rhs_s, "s");
        record(&b, "driveline_eval", "event_indicators", c.g_s, "s");
        record(&b, "driveline_eval", "outputs", c.y_s, "s");
        record(&b, "driveline_eval", "jacobian_model", c.jac_s, "s");
        record(&b, "driveline_eval", "jacobian_difference_quotients", c.dq_jac_s, "s");
        status = run_scenarios(&b, &c);
        status |= run_cycles(&b);
    }
    printf("\nFixed step h = %g ms (RK4, rows every output interval), cost per step in us, %d "
           "runs (resident: %d):\n%-22s %-8s %7s %7s %7s %7s %6s %8s %7s\n",
           FIXED_STEP_S * 1e3, b.fixed_runs,
           b.fixed_runs < FIXED_RESIDENT_RUNS ? b.fixed_runs : FIXED_RESIDENT_RUNS,
           "case", "events",
           "median", "med min", "p99.9", "worst", "w/med", "x real", "evt stp");
    static const char *const fixed_cases[] = {"fig07_accel_lockup", "fig11_engine_braking",
                                              "fig11_neutral_coast"};
    for (size_t i = 0; i < sizeof fixed_cases / sizeof fixed_cases[0]; i++) {
        status |= run_fixed(&b, fixed_cases[i]);
    }
    printf("  median: median step of a run (median of the runs); med min, p99.9, worst: of the "
           "per-step minimum\n  over the runs; w/med = worst / med min; x real = h / median; "
           "evt stp: steps with events;\n  events: located inside the step or handled at the "
           "grid point (atd_fixed_opts.events); located and grid\n  runs come after 4 MiB of "
           "other data through the caches, resident runs (grid) back to back.\n\n");
    status |= run_batch(&b);
    status |= run_map(&b, times);
    status |= run_fit(&b, times);
    status |= run_output(&b);
    status |= run_process(&b, times);
    free(times);
    fclose(b.csv);
    atd_ctx_destroy(b.ctx);
    printf("results: %s\n", csv_path);
    return status;
}
