/* The scenario from text (atd_scenario_load_text: what the Python binding's
 * Scenario.from_dict reads), the scenario copy (atd_scenario_copy), and the cancel flag of a
 * scenario run and of a batch (atd_solver_opts.cancel, the binding's Ctrl-C):
 * - a file's text read from memory gives the scenario the file gives: the same run, bit for
 *   bit; its errors are the file's messages with the name in place of the path;
 * - a copy has profiles of its own: changing or freeing one leaves the other intact;
 * - a set cancel flag stops a run and every variant of a batch with ATD_ERR_INTERRUPTED,
 *   and a cleared one changes nothing. */
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "atdrive/atdrive.h"
#include "test_util.h"

#define FIG04 ATD_SOURCE_DIR "/scenarios/fig04_rig_lockup.cfg"

static char *read_text(const char *path, size_t *n)
{
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        return NULL;
    }
    char *buf = malloc(65536);
    *n = buf ? fread(buf, 1, 65536, f) : 0;
    fclose(f);
    return buf;
}

typedef struct last_rows {
    double y[64];
    size_t ny;
    long rows;
} last_rows;

static int keep_last(void *user, double t, const double *y, size_t ny, atd_row_kind kind)
{
    (void)t;
    (void)kind;
    last_rows *l = user;
    l->ny = ny < 64 ? ny : 64;
    memcpy(l->y, y, l->ny * sizeof *y);
    l->rows++;
    return ATD_OK;
}

static void test_text_equals_file(atd_ctx *ctx)
{
    size_t n = 0;
    char *text = read_text(FIG04, &n);
    ATD_CHECK(text != NULL && n > 100);
    if (text == NULL) {
        return;
    }
    atd_scenario *a = atd_scenario_load(ctx, FIG04);
    /* Named as the file: the parameter files resolve against the same folder. */
    atd_scenario *b = atd_scenario_load_text(ctx, ATD_SOURCE_DIR "/scenarios/<text>", text, n);
    ATD_CHECK(a != NULL && b != NULL);
    if (a != NULL && b != NULL) {
        ATD_CHECK(strcmp(b->path, "") == 0 && strcmp(a->name, b->name) == 0);
        last_rows la = {{0}, 0, 0}, lb = {{0}, 0, 0};
        ATD_CHECK_STATUS(atd_run_scenario(ctx, a, keep_last, &la, NULL), ATD_OK);
        ATD_CHECK_STATUS(atd_run_scenario(ctx, b, keep_last, &lb, NULL), ATD_OK);
        ATD_CHECK(la.rows == lb.rows && la.rows > 5000 && la.ny == lb.ny);
        ATD_CHECK(memcmp(la.y, lb.y, la.ny * sizeof la.y[0]) == 0);
    }
    atd_scenario_destroy(a);
    atd_scenario_destroy(b);

    /* An error: the file's message with the name for the path, line and range included. */
    char *bad = malloc(n + 1);
    memcpy(bad, text, n);
    char *d = strstr(bad, "duration_s = 5.0");
    ATD_CHECK(d != NULL);
    if (d != NULL) {
        memcpy(d, "duration_s =-5.0", 16);
        atd_scenario *c = atd_scenario_load_text(ctx, "<dict>", bad, n);
        ATD_CHECK(c == NULL);
        ATD_CHECK_STATUS(atd_ctx_status(ctx), ATD_ERR_RANGE);
        ATD_CHECK(strcmp(atd_ctx_message(ctx),
                         "<dict>:9: duration_s = -5: out of range; allowed (0, 1e+07] s") == 0);
        if (strcmp(atd_ctx_message(ctx), "<dict>:9: duration_s = -5: out of range; allowed "
                                         "(0, 1e+07] s") != 0) {
            fprintf(stderr, "message: %s\n", atd_ctx_message(ctx));
        }
        atd_scenario_destroy(c);
    }
    free(bad);
    /* Not NUL-terminated: only len bytes are read (here the first line, a comment). */
    atd_scenario *e = atd_scenario_load_text(ctx, "<dict>", "kind = \"rig\";", 4);
    ATD_CHECK(e == NULL && atd_ctx_status(ctx) == ATD_ERR_PARSE);
    e = atd_scenario_load_text(ctx, "<dict>", "", 0);
    ATD_CHECK(e == NULL && atd_ctx_status(ctx) == ATD_ERR_MISSING);
    e = atd_scenario_load_text(ctx, "<dict>", "a\0b", 3);
    ATD_CHECK(e == NULL && atd_ctx_status(ctx) == ATD_ERR_PARSE &&
              atd_test_contains(atd_ctx_message(ctx), "NUL byte"));
    ATD_CHECK(atd_scenario_load_text(ctx, NULL, "x", 1) == NULL &&
              atd_ctx_status(ctx) == ATD_ERR_INVALID);
    free(text);
}

static void test_copy(atd_ctx *ctx)
{
    atd_scenario *a = atd_scenario_load(ctx, FIG04);
    ATD_CHECK(a != NULL);
    if (a == NULL) {
        return;
    }
    atd_scenario *b = atd_scenario_copy(ctx, a);
    ATD_CHECK(b != NULL);
    if (b == NULL) {
        atd_scenario_destroy(a);
        return;
    }
    ATD_CHECK(b->rig.pump_torque_Nm.n == a->rig.pump_torque_Nm.n);
    ATD_CHECK(b->rig.pump_torque_Nm.value != a->rig.pump_torque_Nm.value);
    ATD_CHECK(memcmp(b->rig.pump_torque_Nm.value, a->rig.pump_torque_Nm.value,
                     a->rig.pump_torque_Nm.n * sizeof(double)) == 0);
    double v0 = a->rig.pump_torque_Nm.value[1];
    b->rig.pump_torque_Nm.value[1] = 80.0;
    ATD_CHECK(a->rig.pump_torque_Nm.value[1] == v0);
    ATD_CHECK_STATUS(atd_scenario_set_param(ctx, b, "converter.density_kg_m3", 850.0),
                     ATD_OK);
    double rho = 0.0;
    ATD_CHECK_STATUS(atd_scenario_get_param(ctx, a, "converter.density_kg_m3", &rho),
                     ATD_OK);
    ATD_CHECK(rho != 850.0);
    /* Freed in either order without touching the other. */
    atd_scenario_destroy(a);
    ATD_CHECK_STATUS(atd_run_scenario(ctx, b, NULL, NULL, NULL), ATD_OK);
    atd_scenario_destroy(b);
    ATD_CHECK(atd_scenario_copy(ctx, NULL) == NULL && atd_ctx_status(ctx) == ATD_ERR_INVALID);
}

static void test_cancel(atd_ctx *ctx)
{
    atd_scenario *s = atd_scenario_load(ctx, FIG04);
    ATD_CHECK(s != NULL);
    if (s == NULL) {
        return;
    }
    volatile sig_atomic_t flag = 1;
    s->solver.cancel = &flag;
    last_rows l = {{0}, 0, 0};
    ATD_CHECK_STATUS(atd_run_scenario(ctx, s, keep_last, &l, NULL), ATD_ERR_INTERRUPTED);
    ATD_CHECK(atd_test_contains(atd_ctx_message(ctx), "interrupted"));
    s->solver.method = ATD_SOLVER_FIXED_STEP;
    ATD_CHECK_STATUS(atd_run_scenario(ctx, s, keep_last, &l, NULL), ATD_ERR_INTERRUPTED);
    s->solver.method = ATD_SOLVER_CVODE;
    atd_batch_result res[3];
    ATD_CHECK_STATUS(atd_run_batch(ctx, s, 3, NULL, NULL, 0, res), ATD_ERR_INTERRUPTED);
    for (int i = 0; i < 3; i++) {
        ATD_CHECK_STATUS(res[i].status, ATD_ERR_INTERRUPTED);
    }
    /* Cleared: the run as without a flag, bit for bit. */
    flag = 0;
    last_rows a = {{0}, 0, 0}, b = {{0}, 0, 0};
    ATD_CHECK_STATUS(atd_run_scenario(ctx, s, keep_last, &a, NULL), ATD_OK);
    s->solver.cancel = NULL;
    ATD_CHECK_STATUS(atd_run_scenario(ctx, s, keep_last, &b, NULL), ATD_OK);
    ATD_CHECK(a.rows == b.rows && memcmp(a.y, b.y, a.ny * sizeof a.y[0]) == 0);
    atd_scenario_destroy(s);
}

int main(void)
{
    atd_ctx *ctx = atd_ctx_create();
    test_text_equals_file(ctx);
    test_copy(ctx);
    test_cancel(ctx);
    atd_ctx_destroy(ctx);
    ATD_TEST_END();
}
