/* Parameter files (format in docs/file-formats.md): the top level holds only component groups
 * (the registry of src/model/scenario.c), each group only the keys of its component's
 * descriptor table. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "atdrive/io.h"
#include "atdrive/status.h"
#include "io/config.h"
#include "io/engine_map_file.h"
#include "io/params_file.h"
#include "model/scenario_internal.h"

atd_keyset atd_param_file_groups(void)
{
    size_t n = 0;
    const atd_component *c = atd_components(&n);
    return (atd_keyset){c, n, sizeof *c, offsetof(atd_component, group)};
}

/* A parameter file's top level holds only component groups. */
static int check_top(const atd_cfg *l, const config_setting_t *root)
{
    atd_keyset ks = atd_param_file_groups();
    int rc = atd_cfg_check_keys(l, root, &ks);
    int n = config_setting_length(root);
    for (int i = 0; i < n && rc == ATD_OK; i++) {
        rc = atd_cfg_expect_group(l, config_setting_get_elem(root, (unsigned)i),
                                  "{ key = value; ... }");
    }
    return rc;
}

/* "converter, lockup" : the groups a parameter file holds, for messages. */
static void list_groups(const config_setting_t *root, char *buf, size_t len)
{
    size_t used = 0;
    int n = config_setting_length(root);
    buf[0] = '\0';
    for (int i = 0; i < n && used < len; i++) {
        int w = snprintf(buf + used, len - used, "%s%s", i ? ", " : "",
                         config_setting_name(config_setting_get_elem(root, (unsigned)i)));
        used += w > 0 ? (size_t)w : 0;
    }
    if (n == 0) {
        snprintf(buf, len, "no groups");
    }
}

typedef void (*value_hook)(void *user, const atd_param_table *t, const atd_param_desc *d,
                           unsigned line);

static int param_file_read(atd_ctx *ctx, const char *path, const atd_param_table *t,
                           void *params, atd_engine_map *map, unsigned *group_line,
                           value_hook on_value, void *user);

int atd_param_file_read(atd_ctx *ctx, const char *path, const atd_param_table *t, void *params,
                        unsigned *group_line,
                        void (*on_value)(void *user, const atd_param_table *t,
                                         const atd_param_desc *d, unsigned line),
                        void *user)
{
    return param_file_read(ctx, path, t, params, NULL, group_line, on_value, user);
}

int atd_param_file_read_engine(atd_ctx *ctx, const char *path, const atd_param_table *t,
                               void *params, atd_engine_map *map, unsigned *group_line,
                               void (*on_value)(void *user, const atd_param_table *t,
                                                const atd_param_desc *d, unsigned line),
                               void *user)
{
    if (map == NULL) {
        return atd_ctx_error(ctx, ATD_ERR_INVALID, "atd_param_file_read_engine: no map");
    }
    return param_file_read(ctx, path, t, params, map, group_line, on_value, user);
}

static int param_file_read(atd_ctx *ctx, const char *path, const atd_param_table *t,
                           void *params, atd_engine_map *map, unsigned *group_line,
                           value_hook on_value, void *user)
{
    config_t cfg;
    int rc = atd_cfg_read(ctx, path, &cfg);
    if (rc != ATD_OK) {
        return rc;
    }
    atd_cfg l = {ctx, path, on_value, user};
    const config_setting_t *root = config_root_setting(&cfg);
    rc = check_top(&l, root);
    const config_setting_t *group = atd_cfg_member(root, t->group);
    if (rc == ATD_OK && group == NULL) {
        char have[256];
        list_groups(root, have, sizeof have);
        rc = atd_cfg_fail(&l, NULL, ATD_ERR_MISSING, "no group '%s' in this file (it holds: %s)",
                          t->group, have);
    }
    if (rc == ATD_OK) {
        rc = map != NULL ? atd_engine_group_read(&l, group, t, params, map)
                         : atd_cfg_read_group(&l, group, t, params);
        if (group_line) {
            *group_line = atd_cfg_line(group);
        }
    }
    config_destroy(&cfg);
    return rc;
}

int atd_params_load(atd_ctx *ctx, const char *path, const atd_param_table *table, void *params)
{
    if (table == NULL || params == NULL) {
        return atd_ctx_error(ctx, ATD_ERR_INVALID, "atd_params_load: no table or parameters");
    }
    return atd_param_file_read(ctx, path, table, params, NULL, NULL, NULL);
}

int atd_param_file_check(atd_ctx *ctx, const char *path, const config_setting_t *root,
                         char *summary, size_t len)
{
    atd_cfg l = {ctx, path, NULL, NULL};
    int rc = check_top(&l, root);
    if (rc != ATD_OK) {
        return rc;
    }
    int n = config_setting_length(root);
    if (n == 0) {
        return atd_cfg_fail(&l, NULL, ATD_ERR_MISSING,
                            "neither a scenario (no 'kind') nor a parameter file (no group among "
                            "converter, lockup, engine, gearbox, vehicle, driver)");
    }
    atd_scenario *scratch = calloc(1, sizeof *scratch);
    if (scratch == NULL) {
        return atd_ctx_error(ctx, ATD_ERR_NOMEM, "out of memory checking '%s'", path);
    }
    char text_buf[512];
    size_t used = (size_t)snprintf(text_buf, sizeof text_buf, "parameter file:");
    for (int i = 0; i < n && rc == ATD_OK; i++) {
        const config_setting_t *g = config_setting_get_elem(root, (unsigned)i);
        const atd_component *c = atd_component_find(config_setting_name(g));
        void *params = atd_component_params(scratch, c);
        c->set_defaults(params);
        atd_engine_map_default(&scratch->engine_map);
        rc = strcmp(c->group, "engine") == 0
                 ? atd_engine_group_read(&l, g, c->table(), params, &scratch->engine_map)
                 : atd_cfg_read_group(&l, g, c->table(), params);
        if (rc == ATD_OK && (rc = c->validate(ctx, params)) != ATD_OK) {
            atd_ctx_prefix(ctx, "%s:%u: invalid %s parameters: ", path, atd_cfg_line(g),
                           c->group);
        }
        if (rc == ATD_OK && used < sizeof text_buf) {
            int w = snprintf(text_buf + used, sizeof text_buf - used, "%s %s (%d value%s)",
                             i ? "," : "", c->group, config_setting_length(g),
                             config_setting_length(g) == 1 ? "" : "s");
            used += w > 0 ? (size_t)w : 0;
        }
    }
    free(scratch);
    if (rc == ATD_OK && summary != NULL && len > 0) {
        snprintf(summary, len, "%s", text_buf);
    }
    return rc;
}

int atd_params_load_all(atd_ctx *ctx, const char *path, atd_scenario *s)
{
    if (s == NULL) {
        return atd_ctx_error(ctx, ATD_ERR_INVALID, "atd_params_load_all: no scenario");
    }
    config_t cfg;
    int rc = atd_cfg_read(ctx, path, &cfg);
    if (rc != ATD_OK) {
        return rc;
    }
    atd_cfg l = {ctx, path, NULL, NULL};
    const config_setting_t *root = config_root_setting(&cfg);
    rc = check_top(&l, root);
    int n = config_setting_length(root);
    if (rc == ATD_OK && n == 0) {
        rc = atd_cfg_fail(&l, NULL, ATD_ERR_MISSING, "no parameter group (converter, lockup, "
                          "engine, gearbox, vehicle, driver)");
    }
    /* Read into a copy, so that a failure leaves s as it was. */
    atd_scenario *copy = rc == ATD_OK ? malloc(sizeof *copy) : NULL;
    if (rc == ATD_OK && copy == NULL) {
        rc = atd_ctx_error(ctx, ATD_ERR_NOMEM, "out of memory reading '%s'", path);
    }
    if (copy != NULL) {
        *copy = *s;
    }
    for (int i = 0; i < n && rc == ATD_OK; i++) {
        const config_setting_t *g = config_setting_get_elem(root, (unsigned)i);
        const atd_component *c = atd_component_find(config_setting_name(g));
        void *params = atd_component_params(copy, c);
        rc = strcmp(c->group, "engine") == 0
                 ? atd_engine_group_read(&l, g, c->table(), params, &copy->engine_map)
                 : atd_cfg_read_group(&l, g, c->table(), params);
        if (rc == ATD_OK && (rc = c->validate(ctx, params)) != ATD_OK) {
            atd_ctx_prefix(ctx, "%s:%u: invalid %s parameters: ", path, atd_cfg_line(g),
                           c->group);
        }
    }
    if (rc == ATD_OK) {
        /* Only the component groups differ: the profiles are shared, not copied. */
        *s = *copy;
    }
    free(copy);
    config_destroy(&cfg);
    return rc;
}
