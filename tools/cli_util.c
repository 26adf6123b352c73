#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "cli.h"
#include "cli_output.h"

volatile sig_atomic_t atd_cli_interrupted = 0;
volatile sig_atomic_t atd_cli_signal = 0;

/* The signals that stop a run: the interactive and job-control ones and those a supervisor
 * sends. Their default action would end the process at once and leave its temporary files. */
static const int stop_signals[] = {SIGINT, SIGTERM, SIGHUP, SIGQUIT, SIGUSR1, SIGUSR2};
static const char *const stop_names[] = {"SIGINT",  "SIGTERM", "SIGHUP",
                                         "SIGQUIT", "SIGUSR1", "SIGUSR2"};

static void on_signal(int sig)
{
    if (!atd_cli_interrupted) {
        atd_cli_signal = sig;
    }
    atd_cli_interrupted = 1;
}

void atd_cli_install_signal_handlers(void)
{
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    for (size_t i = 0; i < sizeof stop_signals / sizeof stop_signals[0]; i++) {
        sigaction(stop_signals[i], &sa, NULL);
    }
    struct sigaction ign;
    memset(&ign, 0, sizeof ign);
    ign.sa_handler = SIG_IGN;
    sigemptyset(&ign.sa_mask);
    sigaction(SIGPIPE, &ign, NULL);
    sigaction(SIGXFSZ, &ign, NULL);
}

int atd_cli_signal_status(void)
{
    return 128 + (atd_cli_signal > 0 ? (int)atd_cli_signal : SIGINT);
}

const char *atd_cli_signal_name(void)
{
    for (size_t i = 0; i < sizeof stop_signals / sizeof stop_signals[0]; i++) {
        if (stop_signals[i] == atd_cli_signal) {
            return stop_names[i];
        }
    }
    return "a signal";
}

int atd_cli_number(const char *opt, const char *text, double lo, double hi, double *out)
{
    if (text == NULL) {
        fprintf(stderr, "atdrive: option %s needs a value in [%g, %g]\n", opt, lo, hi);
        return -1;
    }
    char *end = NULL;
    errno = 0;
    double v = strtod(text, &end);
    if (end == text || *end != '\0') {
        atd_cli_line(stderr, "atdrive: option %s: '%s' is not a number; allowed [%g, %g]", opt,
                     text, lo, hi);
        return -1;
    }
    if (errno == ERANGE || !isfinite(v)) {
        atd_cli_line(stderr, "atdrive: option %s: '%s' is not a finite number; allowed [%g, %g]",
                     opt, text, lo, hi);
        return -1;
    }
    if (v < lo || v > hi) {
        atd_cli_line(stderr, "atdrive: option %s = %s is out of range; allowed [%g, %g]", opt,
                     text, lo, hi);
        return -1;
    }
    *out = v;
    return 0;
}

int atd_cli_every(const char *cmd, const char *text, long *every)
{
    double v = 0.0;
    if (atd_cli_number("--every", text, 1.0, 1e9, &v) != 0) {
        return -1;
    }
    if (v != (double)(long)v) {
        atd_cli_line(stderr, "atdrive %s: --every %s: expected a whole number of sample rows; "
                     "allowed [1, 1e+09]", cmd, text);
        return -1;
    }
    *every = (long)v;
    return 0;
}

int atd_cli_interval(const char *cmd, const char *text, double *interval_s)
{
    double v = 0.0;
    if (atd_cli_number("--interval", text, 0.0, 1e7, &v) != 0) {
        return -1;
    }
    if (!(v > 0.0)) {
        atd_cli_line(stderr, "atdrive %s: --interval %s: allowed (0, duration_s] s", cmd, text);
        return -1;
    }
    *interval_s = v;
    return 0;
}

void atd_cli_report(const atd_ctx *ctx)
{
    /* Messages carry names, paths and values read from files: printed escaped, so that no
     * file can drive the terminal. */
    atd_cli_line(stderr, "atdrive: %s", atd_ctx_message(ctx));
}

int atd_cli_mkdirs(const char *dir)
{
    char path[4096];
    size_t n = strlen(dir);
    if (n == 0 || n >= sizeof path) {
        atd_cli_line(stderr, "atdrive: output directory '%.200s%s': invalid path (%zu bytes; "
                     "allowed 1 to %zu)", dir, n > 200 ? "..." : "", n, sizeof path - 1);
        return -1;
    }
    memcpy(path, dir, n + 1);
    for (size_t i = 1; i <= n; i++) {
        if (path[i] == '/' || path[i] == '\0') {
            char c = path[i];
            path[i] = '\0';
            if (mkdir(path, 0777) != 0 && errno != EEXIST) {
                atd_cli_line(stderr, "atdrive: cannot create output directory '%s': %s",
                             path, strerror(errno));
                return -1;
            }
            path[i] = c;
        }
    }
    struct stat st;
    if (stat(dir, &st) != 0 || !S_ISDIR(st.st_mode)) {
        atd_cli_line(stderr, "atdrive: output path '%s' is not a directory", dir);
        return -1;
    }
    return 0;
}
