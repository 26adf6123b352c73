#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "cli.h"

volatile sig_atomic_t atd_cli_interrupted = 0;

static void on_signal(int sig)
{
    (void)sig;
    atd_cli_interrupted = 1;
}

void atd_cli_install_signal_handlers(void)
{
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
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
        fprintf(stderr, "atdrive: option %s: '%s' is not a number; allowed [%g, %g]\n", opt, text,
                lo, hi);
        return -1;
    }
    if (errno == ERANGE || !isfinite(v)) {
        fprintf(stderr, "atdrive: option %s: '%s' is not a finite number; allowed [%g, %g]\n",
                opt, text, lo, hi);
        return -1;
    }
    if (v < lo || v > hi) {
        fprintf(stderr, "atdrive: option %s = %s is out of range; allowed [%g, %g]\n", opt, text,
                lo, hi);
        return -1;
    }
    *out = v;
    return 0;
}

void atd_cli_report(const atd_ctx *ctx)
{
    fprintf(stderr, "atdrive: %s\n", atd_ctx_message(ctx));
}

int atd_cli_mkdirs(const char *dir)
{
    char path[4096];
    size_t n = strlen(dir);
    if (n == 0 || n >= sizeof path) {
        fprintf(stderr, "atdrive: output directory '%s': invalid path\n", dir);
        return -1;
    }
    memcpy(path, dir, n + 1);
    for (size_t i = 1; i <= n; i++) {
        if (path[i] == '/' || path[i] == '\0') {
            char c = path[i];
            path[i] = '\0';
            if (mkdir(path, 0777) != 0 && errno != EEXIST) {
                fprintf(stderr, "atdrive: cannot create output directory '%s': %s\n", path,
                        strerror(errno));
                return -1;
            }
            path[i] = c;
        }
    }
    struct stat st;
    if (stat(dir, &st) != 0 || !S_ISDIR(st.st_mode)) {
        fprintf(stderr, "atdrive: output path '%s' is not a directory\n", dir);
        return -1;
    }
    return 0;
}
