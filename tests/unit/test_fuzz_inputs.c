/* Regression test for the fuzzers' findings: every input recorded in tests/fuzz/<harness>/ is
 * loaded as the harness would load it (checked as a file, loaded as a scenario, as a
 * parameter file of each component and as a converter table). It must give a status, and a failure must come with a
 * message naming the file. In the sanitizer build a crash, a leak of ours or undefined
 * behaviour fails the test. */
#define _XOPEN_SOURCE 700

#include <dirent.h>
#include <stdio.h>
#include <string.h>

#include "atdrive/converter.h"
#include "atdrive/driveline_components.h"
#include "atdrive/engine.h"
#include "atdrive/io.h"
#include "atdrive/scenario.h"
#include "atdrive/status.h"
#include "test_util.h"

static void check_failure_names_file(atd_ctx *ctx, int status, const char *path)
{
    if (status != ATD_OK) {
        ATD_CHECK(strstr(atd_ctx_message(ctx), path) != NULL);
    }
}

static void load_every_way(atd_ctx *ctx, const char *path)
{
    char summary[256];
    int rc = atd_check_file(ctx, path, summary, sizeof summary);
    check_failure_names_file(ctx, rc, path);
    atd_scenario *s = atd_scenario_load(ctx, path);
    check_failure_names_file(ctx, s != NULL ? ATD_OK : atd_ctx_status(ctx), path);
    atd_scenario_destroy(s);
    atd_converter_params tc;
    atd_converter_params_default(&tc);
    check_failure_names_file(ctx, atd_params_load(ctx, path, atd_converter_param_table(), &tc),
                             path);
    atd_engine_params eng;
    atd_engine_params_default(&eng);
    check_failure_names_file(ctx, atd_params_load(ctx, path, atd_engine_param_table(), &eng),
                             path);
    atd_gearbox_params gb;
    atd_gearbox_params_default(&gb);
    check_failure_names_file(ctx, atd_params_load(ctx, path, atd_gearbox_param_table(), &gb),
                             path);
    static atd_converter_table table;
    check_failure_names_file(ctx, atd_converter_table_load(ctx, path, &table), path);
}

int main(void)
{
    static const char *const harnesses[] = {"fuzz_scenario", "fuzz_params", "fuzz_cli"};
    atd_ctx *ctx = atd_ctx_create();
    if (ctx == NULL) {
        return 1;
    }
    int n = 0;
    for (size_t h = 0; h < sizeof harnesses / sizeof harnesses[0]; h++) {
        char dir[1024];
        snprintf(dir, sizeof dir, "%s/tests/fuzz/%s", ATD_SOURCE_DIR, harnesses[h]);
        DIR *d = opendir(dir);
        struct dirent *e;
        while (d != NULL && (e = readdir(d)) != NULL) {
            if (e->d_name[0] == '.') {
                continue;
            }
            char path[2048];
            snprintf(path, sizeof path, "%s/%s", dir, e->d_name);
            load_every_way(ctx, path);
            n++;
        }
        if (d != NULL) {
            closedir(d);
        }
    }
    printf("%d recorded fuzzer inputs loaded\n", n);
    ATD_CHECK(n >= 2);
    atd_ctx_destroy(ctx);
    ATD_TEST_END();
}
