/* The strict libconfig reader (config.h): files, messages, keys, typed values and values read
 * through descriptor tables.
 *
 * Every file goes through atd_cfg_read: refused when missing, unreadable, a directory, larger
 * than 16 MiB, empty or containing NUL bytes, then pre-scanned for what libconfig 1.5 gets
 * silently wrong (integer literals beyond 32/64 bits wrap; @include would read files that
 * bypass these checks), then parsed. Reading is strict: every key is checked against the
 * keys allowed where it appears (unknown ones get a "did you mean" from the nearest valid key
 * by edit distance), every value against its type and range. */
#define _POSIX_C_SOURCE 200809L
#define ATD_CFG_IMPLEMENTATION

#include <ctype.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "atdrive/status.h"
#include "core/names.h"
#include "core/params_internal.h"
#include "io/config.h"
#include "io/infile.h"

/* Limits of the format (documented in docs/file-formats.md). */
#define FILE_MAX_BYTES ((size_t)16 * 1024 * 1024)

/* ------------------------------------------------------------------------------------------
 * Messages */

unsigned atd_cfg_line(const config_setting_t *s)
{
    return s ? (unsigned)config_setting_source_line(s) : 0u;
}

/* Records "file:line: message" (or "file: message" without a line). */
int atd_cfg_fail(const atd_cfg *l, const config_setting_t *s, int status, const char *fmt, ...)
{
    char msg[ATD_CFG_MSG_LEN];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    unsigned line = atd_cfg_line(s);
    if (line > 0) {
        return atd_ctx_error(l->ctx, status, "%s:%u: %s", l->path, line, msg);
    }
    return atd_ctx_error(l->ctx, status, "%s: %s", l->path, msg);
}
#if defined(__clang_analyzer__)
#define atd_cfg_fail(l, s, status, ...) (atd_cfg_fail((l), (s), (status), __VA_ARGS__), (status))
#endif

/* Full key path from the root: "rig.pump_torque.time_s[2]". */
static void key_path_into(const config_setting_t *s, char *buf, size_t len)
{
    if (s == NULL || config_setting_parent(s) == NULL) {
        buf[0] = '\0';
        return;
    }
    key_path_into(config_setting_parent(s), buf, len);
    size_t n = strlen(buf);
    if (n + 1 >= len) {
        return;
    }
    const char *name = config_setting_name(s);
    if (name != NULL) {
        snprintf(buf + n, len - n, "%s%s", n > 0 ? "." : "", name);
    } else {
        snprintf(buf + n, len - n, "[%d]", config_setting_index(s));
    }
}

atd_cfg_key atd_cfg_key_path(const config_setting_t *s)
{
    atd_cfg_key t = {{0}};
    key_path_into(s, t.s, sizeof t.s);
    if (t.s[0] == '\0') {
        snprintf(t.s, sizeof t.s, "(top level)");
    }
    return t;
}

const char *atd_cfg_type_name(int type)
{
    switch (type) {
    case CONFIG_TYPE_GROUP:
        return "a group { ... }";
    case CONFIG_TYPE_INT:
    case CONFIG_TYPE_INT64:
        return "an integer";
    case CONFIG_TYPE_FLOAT:
        return "a real number";
    case CONFIG_TYPE_STRING:
        return "a string";
    case CONFIG_TYPE_BOOL:
        return "a boolean";
    case CONFIG_TYPE_ARRAY:
        return "an array [ ... ]";
    case CONFIG_TYPE_LIST:
        return "a list ( ... )";
    default:
        return "nothing";
    }
}

/* The value as written (near enough) for messages. */
atd_cfg_val atd_cfg_value_text(const config_setting_t *s)
{
    atd_cfg_val v;
    switch (config_setting_type(s)) {
    case CONFIG_TYPE_INT:
        snprintf(v.s, sizeof v.s, "%d", config_setting_get_int(s));
        break;
    case CONFIG_TYPE_INT64:
        snprintf(v.s, sizeof v.s, "%lld", config_setting_get_int64(s));
        break;
    case CONFIG_TYPE_FLOAT:
        snprintf(v.s, sizeof v.s, "%.9g", config_setting_get_float(s));
        break;
    case CONFIG_TYPE_BOOL:
        snprintf(v.s, sizeof v.s, "%s", config_setting_get_bool(s) ? "true" : "false");
        break;
    case CONFIG_TYPE_STRING: {
        const char *str = config_setting_get_string(s);
        size_t n = strlen(str);
        snprintf(v.s, sizeof v.s, "\"%.60s%s\"", str, n > 60 ? "..." : "");
        break;
    }
    case CONFIG_TYPE_GROUP:
        snprintf(v.s, sizeof v.s, "{ ... }");
        break;
    case CONFIG_TYPE_ARRAY:
        snprintf(v.s, sizeof v.s, "[ ... ]");
        break;
    case CONFIG_TYPE_LIST:
        snprintf(v.s, sizeof v.s, "( ... )");
        break;
    default:
        snprintf(v.s, sizeof v.s, "?");
    }
    return v;
}

/* ------------------------------------------------------------------------------------------
 * Keys: the allowed set at one place in the file, and suggestions for unknown ones. */

/* A set of allowed keys: n strings at base + i*stride + offset. Lets the same code walk a
 * plain name list and the descriptor array of a parameter table. */
static const char *key_at(const atd_keyset *ks, size_t i)
{
    const char *p = (const char *)ks->base + i * ks->stride + ks->offset;
    const char *k;
    memcpy(&k, p, sizeof k);
    return k;
}

atd_keyset atd_cfg_names(const char *const *names, size_t n)
{
    return (atd_keyset){names, n, sizeof *names, 0};
}

atd_keyset atd_cfg_table_keys(const atd_param_table *t)
{
    return (atd_keyset){t->entries, t->count, sizeof *t->entries, offsetof(atd_param_desc, key)};
}

int atd_cfg_has_key(const atd_keyset *ks, const char *key)
{
    for (size_t i = 0; i < ks->n; i++) {
        if (strcmp(key_at(ks, i), key) == 0) {
            return 1;
        }
    }
    return 0;
}

/* The valid key the user most likely meant, or NULL. A key that lacks only its unit suffix
 * ("pump_radius" for "pump_radius_m") wins; otherwise the nearest key by edit distance, when
 * it is near enough to be a plausible typo. */
static const char *suggest_key(const atd_keyset *ks, const char *key)
{
    size_t klen = strlen(key);
    const char *best = NULL;
    for (size_t i = 0; i < ks->n; i++) {
        const char *cand = key_at(ks, i);
        if (strncmp(cand, key, klen) == 0 && cand[klen] == '_' &&
            (best == NULL || strlen(cand) < strlen(best))) {
            best = cand;
        }
    }
    if (best != NULL) {
        return best;
    }
    size_t best_d = SIZE_MAX;
    for (size_t i = 0; i < ks->n; i++) {
        const char *cand = key_at(ks, i);
        size_t d = atd_edit_distance(key, cand);
        size_t limit = strlen(cand) / 3 > 2 ? strlen(cand) / 3 : 2;
        if (d <= limit && d < best_d) {
            best_d = d;
            best = cand;
        }
    }
    return best;
}

/* "a, b, c" into buf (truncated with "..." when long). */
static void join_keys(const atd_keyset *ks, char *buf, size_t len)
{
    size_t n = 0;
    buf[0] = '\0';
    for (size_t i = 0; i < ks->n; i++) {
        int w = snprintf(buf + n, len - n, "%s%s", i ? ", " : "", key_at(ks, i));
        if (w < 0 || (size_t)w >= len - n) {
            if (len > 4) {
                memcpy(buf + len - 4, "...", 4);
            }
            return;
        }
        n += (size_t)w;
    }
}

int atd_cfg_unknown_key(const atd_cfg *l, const config_setting_t *s, const atd_keyset *ks)
{
    atd_cfg_key key = atd_cfg_key_path(s);
    const char *hint = suggest_key(ks, config_setting_name(s));
    if (hint != NULL) {
        return atd_cfg_fail(l, s, ATD_ERR_UNKNOWN_KEY, "unknown key '%s'; did you mean '%s'?",
                            key.s, hint);
    }
    char list[800];
    join_keys(ks, list, sizeof list);
    atd_cfg_key where = atd_cfg_key_path(config_setting_parent(s));
    return atd_cfg_fail(l, s, ATD_ERR_UNKNOWN_KEY, "unknown key '%s'; allowed keys in %s: %s",
                        key.s, where.s, list);
}

/* Every member of group must be in ks. */
int atd_cfg_check_keys(const atd_cfg *l, const config_setting_t *group, const atd_keyset *ks)
{
    int n = config_setting_length(group);
    for (int i = 0; i < n; i++) {
        const config_setting_t *m = config_setting_get_elem(group, (unsigned)i);
        if (!atd_cfg_has_key(ks, config_setting_name(m))) {
            return atd_cfg_unknown_key(l, m, ks);
        }
    }
    return ATD_OK;
}

config_setting_t *atd_cfg_member(const config_setting_t *group, const char *name)
{
    return group ? config_setting_get_member(group, name) : NULL;
}

/* ------------------------------------------------------------------------------------------
 * Typed values */

static int number_of(const config_setting_t *s, double *v)
{
    switch (config_setting_type(s)) {
    case CONFIG_TYPE_INT:
        *v = (double)config_setting_get_int(s);
        return 1;
    case CONFIG_TYPE_INT64:
        *v = (double)config_setting_get_int64(s);
        return 1;
    case CONFIG_TYPE_FLOAT:
        *v = config_setting_get_float(s);
        return 1;
    default:
        return 0;
    }
}

/* "file:line: " of s, for the messages of atd_param_check_value. */
static void where_of(const atd_cfg *l, const config_setting_t *s, char *buf, size_t len)
{
    unsigned line = atd_cfg_line(s);
    if (line > 0) {
        snprintf(buf, len, "%s:%u: ", l->path, line);
    } else {
        snprintf(buf, len, "%s: ", l->path);
    }
}

int atd_cfg_read_real(const atd_cfg *l, const config_setting_t *s, const atd_param_desc *d,
                      double *file_value)
{
    char range[128];
    double v = 0.0;
    if (!number_of(s, &v)) {
        return atd_cfg_fail(l, s, ATD_ERR_TYPE, "%s = %s: expected a number, got %s; allowed %s",
                            atd_cfg_key_path(s).s, atd_cfg_value_text(s).s,
                            atd_cfg_type_name(config_setting_type(s)),
                            atd_param_range_text(d, range, sizeof range));
    }
    if (!isfinite(v)) {
        return atd_cfg_fail(l, s, ATD_ERR_NONFINITE,
                            "%s = %g: not a finite number (the literal overflows a double); "
                            "allowed %s", atd_cfg_key_path(s).s, v,
                            atd_param_range_text(d, range, sizeof range));
    }
    /* The range rule is the descriptor's, named by the full key path. */
    char where[ATD_CFG_PATH_LEN + 32];
    where_of(l, s, where, sizeof where);
    atd_cfg_key key = atd_cfg_key_path(s);
    atd_param_desc named = *d;
    named.key = key.s;
    int rc = atd_param_check_value(l->ctx, "", &named, v, where);
    if (rc == ATD_OK) {
        *file_value = v;
    }
    return rc;
}

/* An integer literal (no decimal point) inside d's range and lo..hi (the storage type). */
static int read_integer(const atd_cfg *l, const config_setting_t *s, const atd_param_desc *d,
                        long long lo, long long hi, long long *out)
{
    char range[128];
    long long v;
    int type = config_setting_type(s);
    if (type == CONFIG_TYPE_INT) {
        v = config_setting_get_int(s);
    } else if (type == CONFIG_TYPE_INT64) {
        v = config_setting_get_int64(s);
    } else {
        return atd_cfg_fail(l, s, ATD_ERR_TYPE,
                            "%s = %s: expected an integer (no decimal point), got %s; allowed %s",
                            atd_cfg_key_path(s).s, atd_cfg_value_text(s).s, atd_cfg_type_name(type),
                            atd_param_range_text(d, range, sizeof range));
    }
    char where[ATD_CFG_PATH_LEN + 32];
    where_of(l, s, where, sizeof where);
    atd_cfg_key key = atd_cfg_key_path(s);
    atd_param_desc named = *d;
    named.key = key.s;
    int rc = atd_param_check_value(l->ctx, "", &named, (double)v, where);
    if (rc == ATD_OK && (v < lo || v > hi)) {
        rc = atd_cfg_fail(l, s, ATD_ERR_RANGE, "%s = %lld: out of range of its type [%lld, %lld]",
                          key.s, v, lo, hi);
    }
    if (rc == ATD_OK) {
        *out = v;
    }
    return rc;
}

int atd_cfg_read_bool(const atd_cfg *l, const config_setting_t *s, int *out)
{
    if (config_setting_type(s) != CONFIG_TYPE_BOOL) {
        return atd_cfg_fail(l, s, ATD_ERR_TYPE, "%s = %s: expected true or false, got %s",
                            atd_cfg_key_path(s).s, atd_cfg_value_text(s).s,
                            atd_cfg_type_name(config_setting_type(s)));
    }
    *out = config_setting_get_bool(s) ? 1 : 0;
    return ATD_OK;
}

int atd_cfg_read_string(const atd_cfg *l, const config_setting_t *s, const char *what,
                        const char **out)
{
    if (config_setting_type(s) != CONFIG_TYPE_STRING) {
        return atd_cfg_fail(l, s, ATD_ERR_TYPE, "%s = %s: expected a string (%s), got %s",
                            atd_cfg_key_path(s).s, atd_cfg_value_text(s).s, what,
                            atd_cfg_type_name(config_setting_type(s)));
    }
    *out = config_setting_get_string(s);
    return ATD_OK;
}

/* A string that must be one of names[n]; *idx receives its index. */
int atd_cfg_read_choice(const atd_cfg *l, const config_setting_t *s, const char *const *names,
                        size_t n, size_t *idx)
{
    char allowed[256];
    size_t used = 0;
    allowed[0] = '\0';
    for (size_t i = 0; i < n && used < sizeof allowed; i++) {
        int w = snprintf(allowed + used, sizeof allowed - used, "%s\"%s\"", i ? ", " : "",
                         names[i]);
        used += w > 0 ? (size_t)w : 0;
    }
    if (config_setting_type(s) != CONFIG_TYPE_STRING) {
        return atd_cfg_fail(l, s, ATD_ERR_TYPE,
                            "%s = %s: expected a string, got %s; allowed values %s",
                            atd_cfg_key_path(s).s, atd_cfg_value_text(s).s,
                            atd_cfg_type_name(config_setting_type(s)), allowed);
    }
    const char *v = config_setting_get_string(s);
    for (size_t i = 0; i < n; i++) {
        if (strcmp(v, names[i]) == 0) {
            *idx = i;
            return ATD_OK;
        }
    }
    return atd_cfg_fail(l, s, ATD_ERR_RANGE, "%s = %s: not an allowed value; allowed values %s",
                        atd_cfg_key_path(s).s, atd_cfg_value_text(s).s, allowed);
}

int atd_cfg_expect_group(const atd_cfg *l, const config_setting_t *s, const char *shape)
{
    if (config_setting_type(s) != CONFIG_TYPE_GROUP) {
        return atd_cfg_fail(l, s, ATD_ERR_TYPE, "%s = %s: expected a group %s, got %s",
                            atd_cfg_key_path(s).s, atd_cfg_value_text(s).s, shape,
                            atd_cfg_type_name(config_setting_type(s)));
    }
    return ATD_OK;
}

/* A group of the given shape whose members all have one of the n names in keys. */
int atd_cfg_open_group(const atd_cfg *l, const config_setting_t *g, const char *shape,
                       const char *const *keys, size_t n)
{
    int rc = atd_cfg_expect_group(l, g, shape);
    if (rc == ATD_OK) {
        atd_keyset ks = atd_cfg_names(keys, n);
        rc = atd_cfg_check_keys(l, g, &ks);
    }
    return rc;
}

int atd_cfg_expect_array(const atd_cfg *l, const config_setting_t *s, const char *what)
{
    int type = config_setting_type(s);
    if (type != CONFIG_TYPE_ARRAY && type != CONFIG_TYPE_LIST) {
        return atd_cfg_fail(l, s, ATD_ERR_TYPE, "%s = %s: expected an array [ ... ] of %s, got %s",
                            atd_cfg_key_path(s).s, atd_cfg_value_text(s).s, what,
                            atd_cfg_type_name(type));
    }
    return ATD_OK;
}

int atd_cfg_missing(const atd_cfg *l, const config_setting_t *group, const char *key,
                    const char *what)
{
    atd_cfg_key where = atd_cfg_key_path(group);
    if (config_setting_parent(group) == NULL) {
        return atd_cfg_fail(l, NULL, ATD_ERR_MISSING, "missing required key '%s' (%s)", key, what);
    }
    return atd_cfg_fail(l, group, ATD_ERR_MISSING, "missing required key '%s.%s' (%s)", where.s,
                        key, what);
}

int atd_cfg_not_here(const atd_cfg *l, const config_setting_t *s, const char *why)
{
    return atd_cfg_fail(l, s, ATD_ERR_INVALID, "%s: %s", atd_cfg_key_path(s).s, why);
}

/* ------------------------------------------------------------------------------------------
 * Reading files */

static int is_ident_char(char c)
{
    return isalnum((unsigned char)c) || c == '_' || c == '-' || c == '*';
}

/* 1 when the decimal digit string d[n] (no sign, leading zeros allowed) exceeds limit. */
static int digits_exceed(const char *d, size_t n, const char *limit)
{
    while (n > 1 && *d == '0') {
        d++;
        n--;
    }
    size_t nl = strlen(limit);
    return n != nl ? n > nl : memcmp(d, limit, n) > 0;
}

/* The message for a hex literal t[start..start+len) beyond what its type holds; its digits
 * without leading zeros are t[k..end). The value is shown as written and as a decimal, which
 * is what to write for a real number. */
static int hex_too_big(atd_ctx *ctx, const char *path, unsigned line, const char *lit,
                       size_t len, size_t k, size_t end, const char *t, size_t nl)
{
    double value = 0.0;
    for (size_t j = k; j < end; j++) {
        char d = t[j];
        int v = d >= '0' && d <= '9' ? d - '0' : (d | 0x20) - 'a' + 10;
        value = value * 16.0 + (double)v;
    }
    /* A real needs its decimal point: 4294967295 alone would be an integer again. */
    char real[64];
    snprintf(real, sizeof real, value < 1e17 ? "%.0f.0" : "%.17g", value);
    const char *limit = nl ? "0x7FFFFFFFFFFFFFFFL" : "0x7FFFFFFF";
    if (nl) {
        return atd_ctx_error(ctx, ATD_ERR_RANGE,
                             "%s:%u: integer %.*s is too large for a 64-bit integer (at most "
                             "%s; libconfig would silently wrap it to a negative number); write "
                             "%s for a real number", path, line, (int)len, lit, limit, real);
    }
    return atd_ctx_error(ctx, ATD_ERR_RANGE,
                         "%s:%u: integer %.*s is too large for a 32-bit integer (at most %s; "
                         "libconfig would silently wrap it to a negative number); write %s for "
                         "a real number or %.*sL for a 64-bit integer", path, line, (int)len,
                         lit, limit, real, (int)len, lit);
}

/* One pass over the text with libconfig's lexical rules for strings, comments, names and
 * numbers. libconfig 1.5 converts integer literals with atoi/strtoull and silently wraps those
 * that do not fit 32 bits (64 with the L suffix): 99999999999 would arrive as 1215752191. It
 * also follows @include to files that would bypass the size and content checks. Both are
 * refused here, with the line. */
static int prescan(atd_ctx *ctx, const char *path, const char *t, size_t n)
{
    unsigned line = 1;
    size_t i = 0;
    while (i < n) {
        char c = t[i];
        if (c == '\n') {
            line++;
            i++;
        } else if (c == '"') {
            for (i++; i < n && t[i] != '"'; i++) {
                if (t[i] == '\\' && i + 1 < n) {
                    i++;
                }
                if (t[i] == '\n') {
                    line++;
                }
            }
            i++;
        } else if (c == '#' || (c == '/' && i + 1 < n && t[i + 1] == '/')) {
            while (i < n && t[i] != '\n') {
                i++;
            }
        } else if (c == '/' && i + 1 < n && t[i + 1] == '*') {
            for (i += 2; i < n && !(t[i] == '*' && i + 1 < n && t[i + 1] == '/'); i++) {
                if (t[i] == '\n') {
                    line++;
                }
            }
            i += 2;
        } else if (c == '@') {
            if (n - i >= 8 && memcmp(t + i, "@include", 8) == 0) {
                return atd_ctx_error(ctx, ATD_ERR_PARSE,
                                     "%s:%u: @include is not supported; reference parameter "
                                     "files in the 'parameters' group instead", path, line);
            }
            i++;
        } else if (isalpha((unsigned char)c) || c == '*') {
            while (i < n && is_ident_char(t[i])) {
                i++;
            }
        } else if (isdigit((unsigned char)c)) {
            size_t start = i;
            int hex = c == '0' && i + 1 < n && (t[i + 1] == 'x' || t[i + 1] == 'X');
            for (i++; i < n; i++) {
                char d = t[i];
                int exp_sign = !hex && (d == '+' || d == '-') && (t[i - 1] == 'e' || t[i - 1] == 'E');
                if (!(isalnum((unsigned char)d) || d == '.' || exp_sign)) {
                    break;
                }
            }
            size_t end = i;
            size_t nl = 0;
            while (end > start && t[end - 1] == 'L' && nl < 2) {
                end--;
                nl++;
            }
            int negative = start > 0 && t[start - 1] == '-';
            int too_big = 0;
            if (hex) {
                /* libconfig reads hex with strtoul/strtoull into a signed int or long long:
                 * 0xFFFFFFFF becomes -1, so beyond 0x7FFFFFFF (0x7FFFFFFFFFFFFFFF with L) a
                 * hex literal wraps. */
                size_t k = start + 2;
                int all_hex = end > k;
                for (size_t j = k; j < end; j++) {
                    all_hex = all_hex && isxdigit((unsigned char)t[j]);
                }
                while (k < end && t[k] == '0') {
                    k++;
                }
                size_t digits = end - k, max_digits = nl ? 16u : 8u;
                too_big = all_hex && (digits > max_digits ||
                                      (digits == max_digits && t[k] > '7'));
                if (too_big) {
                    return hex_too_big(ctx, path, line, t + start, i - start, k, end, t, nl);
                }
            } else {
                int all_digits = 1;
                for (size_t j = start; j < end; j++) {
                    all_digits = all_digits && isdigit((unsigned char)t[j]);
                }
                const char *limit = nl ? (negative ? "9223372036854775808" : "9223372036854775807")
                                       : (negative ? "2147483648" : "2147483647");
                too_big = all_digits && digits_exceed(t + start, end - start, limit);
            }
            if (too_big) {
                int len = (int)(i - start);
                const char *sign = negative ? "-" : "";
                int digits = (int)(end - start);
                if (nl) {
                    return atd_ctx_error(ctx, ATD_ERR_RANGE,
                                         "%s:%u: integer %s%.*s is too large for a 64-bit "
                                         "integer; write %s%.*s.0 for a real number", path, line,
                                         sign, len, t + start, sign, digits, t + start);
                }
                return atd_ctx_error(ctx, ATD_ERR_RANGE,
                                     "%s:%u: integer %s%.*s is too large for a 32-bit integer "
                                     "(libconfig would silently wrap it); write %s%.*s.0 for a "
                                     "real number or %s%.*sL for a 64-bit integer", path, line,
                                     sign, len, t + start, sign, digits, t + start, sign, digits,
                                     t + start);
            }
        } else {
            i++;
        }
    }
    return ATD_OK;
}

/* Checks and parses the text buf[n] (read from path, or given in memory and named path in
 * the messages) into cfg (initialised here; the caller destroys it only on success). */
int atd_cfg_parse(atd_ctx *ctx, const char *path, const char *buf, size_t n, config_t *cfg)
{
    int rc = ATD_OK;
    const char *nul = memchr(buf, '\0', n);
    if (n == 0) {
        rc = atd_ctx_error(ctx, ATD_ERR_MISSING, "'%s' is empty: nothing to read", path);
    } else if (nul != NULL) {
        unsigned line = 1;
        for (const char *c = buf; c < nul; c++) {
            line += *c == '\n';
        }
        rc = atd_ctx_error(ctx, ATD_ERR_PARSE,
                           "%s:%u: contains a NUL byte (offset %zu): a binary file, not a text "
                           "configuration file; refused", path, line, (size_t)(nul - buf));
    } else if (n > FILE_MAX_BYTES) {
        rc = atd_ctx_error(ctx, ATD_ERR_INVALID, "'%s' holds %zu bytes; at most %zu allowed",
                           path, n, FILE_MAX_BYTES);
    } else {
        rc = prescan(ctx, path, buf, n);
    }
    if (rc != ATD_OK) {
        return rc;
    }
    /* libconfig reads a NUL-terminated string. */
    char *text = malloc(n + 1);
    if (text == NULL) {
        return atd_ctx_error(ctx, ATD_ERR_NOMEM, "out of memory reading '%s'", path);
    }
    memcpy(text, buf, n);
    text[n] = '\0';
    config_init(cfg);
    if (config_read_string(cfg, text) != CONFIG_TRUE) {
        const char *what = config_error_text(cfg) ? config_error_text(cfg) : "syntax error";
        const char *hint = strstr(what, "mismatched element type") != NULL
                               ? " (all elements of an array [ ... ] need one type: write 2.0, "
                                 "not 2, among real numbers)"
                               : "";
        rc = atd_ctx_error(ctx, ATD_ERR_PARSE, "%s:%d: %s%s", path, config_error_line(cfg), what,
                           hint);
        config_destroy(cfg);
    }
    free(text);
    return rc;
}

/* Reads, checks and parses a file into cfg (initialised here; the caller destroys it only on
 * success). */
int atd_cfg_read(atd_ctx *ctx, const char *path, config_t *cfg)
{
    if (path == NULL || path[0] == '\0') {
        return atd_ctx_error(ctx, ATD_ERR_INVALID, "no file name given");
    }
    char *buf = NULL;
    size_t n = 0;
    int rc = atd_in_read_all(ctx, path, FILE_MAX_BYTES, &buf, &n);
    if (rc != ATD_OK) {
        return rc;
    }
    rc = atd_cfg_parse(ctx, path, buf, n, cfg);
    free(buf);
    return rc;
}


/* ------------------------------------------------------------------------------------------
 * Values through descriptor tables */

int atd_cfg_read_param(const atd_cfg *l, const config_setting_t *s, const atd_param_table *t,
                       const atd_param_desc *d, void *base_)
{
    unsigned char *base = base_;
    int rc = ATD_OK;
    switch (d->kind) {
    case ATD_PARAM_REAL: {
        double v = 0.0;
        rc = atd_cfg_read_real(l, s, d, &v);
        if (rc == ATD_OK) {
            v *= d->scale;
            memcpy(base + d->offset, &v, sizeof v);
        }
        break;
    }
    case ATD_PARAM_INT: {
        long long v = 0;
        rc = read_integer(l, s, d, INT_MIN, INT_MAX, &v);
        if (rc == ATD_OK) {
            int iv = (int)v;
            memcpy(base + d->offset, &iv, sizeof iv);
        }
        break;
    }
    case ATD_PARAM_LONG: {
        long long v = 0;
        rc = read_integer(l, s, d, LONG_MIN, LONG_MAX, &v);
        if (rc == ATD_OK) {
            long lv = (long)v;
            memcpy(base + d->offset, &lv, sizeof lv);
        }
        break;
    }
    case ATD_PARAM_BOOL: {
        int v = 0;
        rc = atd_cfg_read_bool(l, s, &v);
        if (rc == ATD_OK) {
            memcpy(base + d->offset, &v, sizeof v);
        }
        break;
    }
    case ATD_PARAM_REAL_ARRAY: {
        rc = atd_cfg_expect_array(l, s, "numbers");
        if (rc != ATD_OK) {
            return rc;
        }
        int len = config_setting_length(s);
        if ((size_t)len < d->min_count || (size_t)len > d->max_count) {
            return atd_cfg_fail(l, s, ATD_ERR_RANGE, "%s has %d elements; allowed %zu to %zu",
                                atd_cfg_key_path(s).s, len, d->min_count, d->max_count);
        }
        for (int k = 0; k < len && rc == ATD_OK; k++) {
            const config_setting_t *e = config_setting_get_elem(s, (unsigned)k);
            double v = 0.0;
            rc = atd_cfg_read_real(l, e, d, &v);
            if (rc == ATD_OK) {
                v *= d->scale;
                memcpy(base + d->offset + (size_t)k * sizeof v, &v, sizeof v);
            }
        }
        if (rc == ATD_OK) {
            memcpy(base + d->count_offset, &len, sizeof len);
        }
        break;
    }
    default:
        rc = atd_cfg_fail(l, s, ATD_ERR_INVALID, "%s: unknown parameter kind in the table",
                          atd_cfg_key_path(s).s);
    }
    if (rc == ATD_OK && l->on_value != NULL) {
        l->on_value(l->user, t, d, atd_cfg_line(s));
    }
    return rc;
}

int atd_cfg_read_group(const atd_cfg *l, const config_setting_t *group, const atd_param_table *t,
                       void *base)
{
    atd_keyset ks = atd_cfg_table_keys(t);
    int count = config_setting_length(group);
    for (int i = 0; i < count; i++) {
        const config_setting_t *m = config_setting_get_elem(group, (unsigned)i);
        const atd_param_desc *d = atd_param_find(t, config_setting_name(m));
        int rc = d == NULL ? atd_cfg_unknown_key(l, m, &ks) : atd_cfg_read_param(l, m, t, d, base);
        if (rc != ATD_OK) {
            return rc;
        }
    }
    return ATD_OK;
}

int atd_cfg_read_key(const atd_cfg *l, const config_setting_t *group, const atd_param_table *t,
                     const char *key, void *base)
{
    const atd_param_desc *d = atd_param_find(t, key);
    if (d == NULL) {
        return atd_ctx_error(l->ctx, ATD_ERR_INVALID, "no descriptor of %s.%s", t->group, key);
    }
    const config_setting_t *m = atd_cfg_member(group, key);
    return m != NULL ? atd_cfg_read_param(l, m, t, d, base) : ATD_OK;
}
