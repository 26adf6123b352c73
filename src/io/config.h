/* The strict libconfig reader under the scenario and parameter files (not installed): reading
 * a file (refused when missing, unreadable, too large, empty, binary; pre-scanned for integer
 * literals libconfig would wrap and for @include), typed values, allowed keys with "did you
 * mean", values read through descriptor tables. Every message names the file, the line and
 * the full key path ("rig.pump_torque.time_s[2]"). */
#ifndef ATD_IO_CONFIG_H
#define ATD_IO_CONFIG_H

#include <libconfig.h>
#include <stddef.h>

#include "atdrive/context.h"
#include "atdrive/params.h"

#if defined(__GNUC__)
#define ATD_CFG_PRINTF(f, a) __attribute__((format(printf, f, a)))
#else
#define ATD_CFG_PRINTF(f, a)
#endif

#define ATD_CFG_KEY_LEN 256
#define ATD_CFG_VAL_LEN 96
#define ATD_CFG_MSG_LEN 1536
#define ATD_CFG_PATH_LEN 4096

/* The file being read. on_value (may be NULL) hears of every value read through a table, with
 * its line, so that a caller can record where each value came from. */
typedef struct atd_cfg {
    atd_ctx *ctx;
    const char *path;
    void (*on_value)(void *user, const atd_param_table *t, const atd_param_desc *d,
                     unsigned line);
    void *user;
} atd_cfg;

/* Reads, checks and parses the file at path into cfg (initialised here; the caller destroys
 * it only on success). */
int atd_cfg_read(atd_ctx *ctx, const char *path, config_t *cfg);
/* The same checks and parse for the text buf[n] held in memory; path names it in the
 * messages. */
int atd_cfg_parse(atd_ctx *ctx, const char *path, const char *buf, size_t n, config_t *cfg);

/* ---- messages ---------------------------------------------------------------------------- */

unsigned atd_cfg_line(const config_setting_t *s);
/* Records "file:line: message" (or "file: message" for s NULL or without a line). */
int atd_cfg_fail(const atd_cfg *l, const config_setting_t *s, int status, const char *fmt, ...)
    ATD_CFG_PRINTF(4, 5);
#if defined(__clang_analyzer__) && !defined(ATD_CFG_IMPLEMENTATION)
/* The static analyser does not follow variadic functions: the value is the status (config.c,
 * which defines the function, sets the same model after its definition). */
#define atd_cfg_fail(l, s, status, ...) (atd_cfg_fail((l), (s), (status), __VA_ARGS__), (status))
#endif

typedef struct atd_cfg_key {
    char s[ATD_CFG_KEY_LEN];
} atd_cfg_key;
typedef struct atd_cfg_val {
    char s[ATD_CFG_VAL_LEN];
} atd_cfg_val;

/* Full key path from the root ("rig.pump_torque.time_s[2]"; "(top level)" for the root). */
atd_cfg_key atd_cfg_key_path(const config_setting_t *s);
/* The value as written (near enough), for messages. */
atd_cfg_val atd_cfg_value_text(const config_setting_t *s);
/* "a real number", "a group { ... }", ... */
const char *atd_cfg_type_name(int type);

/* ---- keys -------------------------------------------------------------------------------- */

/* A set of allowed keys: n strings at base + i*stride + offset (a name list, or the
 * descriptors of a table). */
typedef struct atd_keyset {
    const void *base;
    size_t n, stride, offset;
} atd_keyset;

atd_keyset atd_cfg_names(const char *const *names, size_t n);
atd_keyset atd_cfg_table_keys(const atd_param_table *t);
int atd_cfg_has_key(const atd_keyset *ks, const char *key);
/* Refuses member s, which is not in ks: "did you mean" the nearest key, or the allowed ones. */
int atd_cfg_unknown_key(const atd_cfg *l, const config_setting_t *s, const atd_keyset *ks);
/* Every member of group must be in ks. */
int atd_cfg_check_keys(const atd_cfg *l, const config_setting_t *group, const atd_keyset *ks);
/* Member name of group (NULL when group is NULL or has none). */
config_setting_t *atd_cfg_member(const config_setting_t *group, const char *name);

/* ---- typed values ------------------------------------------------------------------------ */

/* A number (integers accepted), finite and inside d's range; *file_value in file units. */
int atd_cfg_read_real(const atd_cfg *l, const config_setting_t *s, const atd_param_desc *d,
                      double *file_value);
int atd_cfg_read_bool(const atd_cfg *l, const config_setting_t *s, int *out);
/* A string; what describes it in the message ("a parameter file path"). */
int atd_cfg_read_string(const atd_cfg *l, const config_setting_t *s, const char *what,
                        const char **out);
/* A string that must be one of names[n]; *idx receives its index. */
int atd_cfg_read_choice(const atd_cfg *l, const config_setting_t *s, const char *const *names,
                        size_t n, size_t *idx);
int atd_cfg_expect_group(const atd_cfg *l, const config_setting_t *s, const char *shape);
/* A group of the given shape whose members all have one of the n names in keys. */
int atd_cfg_open_group(const atd_cfg *l, const config_setting_t *g, const char *shape,
                       const char *const *keys, size_t n);
int atd_cfg_expect_array(const atd_cfg *l, const config_setting_t *s, const char *what);
/* "missing required key 'group.key' (what)", at the group's line. */
int atd_cfg_missing(const atd_cfg *l, const config_setting_t *group, const char *key,
                    const char *what);
/* "key: why" (a key given where it does not apply). */
int atd_cfg_not_here(const atd_cfg *l, const config_setting_t *s, const char *why);

/* ---- values through descriptor tables ---------------------------------------------------- */

/* Reads setting s as entry d of table t into the struct base (file units -> SI by d's
 * scale), checking its type and range. */
int atd_cfg_read_param(const atd_cfg *l, const config_setting_t *s, const atd_param_table *t,
                       const atd_param_desc *d, void *base);
/* Reads every member of group, each of which must be an entry of t. */
int atd_cfg_read_group(const atd_cfg *l, const config_setting_t *group,
                       const atd_param_table *t, void *base);
/* Reads the member of group with the key of entry `key` of t, when group has it. */
int atd_cfg_read_key(const atd_cfg *l, const config_setting_t *group, const atd_param_table *t,
                     const char *key, void *base);

#endif
