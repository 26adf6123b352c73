/* The scenario as one block of bytes: see scenario_blob.h.
 *
 * Layout: the 8 bytes "ATDSCN1\0", the library version as a NUL-terminated string of at
 * most 32 bytes, sizeof(atd_scenario) as a uint64, the bytes of the struct, then for each of
 * the profiles of the scenario's profile table (scenario_internal.h) its point count as a uint64 and its times and values as
 * doubles. The pointers in the struct's bytes (the profiles' points, the solver's cancel
 * flag) mean nothing to a reader: it replaces them. */
#include "model/scenario_blob.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "atdrive/status.h"
#include "atdrive/version.h"
#include "model/scenario_internal.h"

#define BLOB_MAGIC "ATDSCN1"
#define BLOB_VERSION_LEN 32
#define BLOB_PROFILES ATD_PROF_COUNT

/* Every profile of a scenario, in the order of the scenario's profile table. */
static void profiles(atd_scenario *s, atd_profile *p[BLOB_PROFILES])
{
    for (int k = 0; k < ATD_PROF_COUNT; k++) {
        p[k] = (atd_profile *)((unsigned char *)s + atd_profile_spec_of((atd_profile_id)k)->offset);
    }
}

static void profiles_const(const atd_scenario *s, const atd_profile *p[BLOB_PROFILES])
{
    for (int k = 0; k < ATD_PROF_COUNT; k++) {
        p[k] = (const atd_profile *)((const unsigned char *)s +
                                     atd_profile_spec_of((atd_profile_id)k)->offset);
    }
}

static size_t header_len(void)
{
    return sizeof BLOB_MAGIC + BLOB_VERSION_LEN + sizeof(uint64_t);
}

int atd_scenario_blob_write(atd_ctx *ctx, const atd_scenario *s, unsigned char **buf,
                            size_t *len)
{
    const atd_profile *p[BLOB_PROFILES];
    profiles_const(s, p);
    size_t n = header_len() + sizeof *s;
    for (size_t k = 0; k < BLOB_PROFILES; k++) {
        n += sizeof(uint64_t) + 2 * p[k]->n * sizeof(double);
    }
    unsigned char *b = calloc(1, n);
    if (b == NULL) {
        return atd_ctx_error(ctx, ATD_ERR_NOMEM, "scenario block: out of memory (%zu bytes)", n);
    }
    size_t at = 0;
    memcpy(b, BLOB_MAGIC, sizeof BLOB_MAGIC);
    at += sizeof BLOB_MAGIC;
    strncpy((char *)b + at, atd_version(), BLOB_VERSION_LEN - 1);
    at += BLOB_VERSION_LEN;
    uint64_t size = sizeof *s;
    memcpy(b + at, &size, sizeof size);
    at += sizeof size;
    memcpy(b + at, s, sizeof *s);
    at += sizeof *s;
    for (size_t k = 0; k < BLOB_PROFILES; k++) {
        uint64_t count = p[k]->n;
        memcpy(b + at, &count, sizeof count);
        at += sizeof count;
        if (count > 0) {
            memcpy(b + at, p[k]->t_s, p[k]->n * sizeof(double));
            at += p[k]->n * sizeof(double);
            memcpy(b + at, p[k]->value, p[k]->n * sizeof(double));
            at += p[k]->n * sizeof(double);
        }
    }
    *buf = b;
    *len = at;
    return ATD_OK;
}

atd_scenario *atd_scenario_blob_read(atd_ctx *ctx, const unsigned char *buf, size_t len)
{
    char version[BLOB_VERSION_LEN];
    uint64_t size = 0;
    if (buf == NULL || len < header_len() || memcmp(buf, BLOB_MAGIC, sizeof BLOB_MAGIC) != 0) {
        atd_ctx_error(ctx, ATD_ERR_PARSE, "scenario block: not a scenario block of atdrive");
        return NULL;
    }
    memcpy(version, buf + sizeof BLOB_MAGIC, sizeof version);
    version[BLOB_VERSION_LEN - 1] = '\0';
    memcpy(&size, buf + sizeof BLOB_MAGIC + BLOB_VERSION_LEN, sizeof size);
    if (strcmp(version, atd_version()) != 0 || size != sizeof(atd_scenario)) {
        atd_ctx_error(ctx, ATD_ERR_PARSE,
                      "scenario block: written by atdrive %s (scenario of %llu bytes), read by "
                      "atdrive %s (%zu bytes): export the FMU again with this version",
                      version, (unsigned long long)size, atd_version(), sizeof(atd_scenario));
        return NULL;
    }
    size_t at = header_len();
    if (len - at < sizeof(atd_scenario)) {
        atd_ctx_error(ctx, ATD_ERR_PARSE, "scenario block: truncated (%zu bytes)", len);
        return NULL;
    }
    atd_scenario *s = malloc(sizeof *s);
    if (s == NULL) {
        atd_ctx_error(ctx, ATD_ERR_NOMEM, "scenario block: out of memory");
        return NULL;
    }
    memcpy(s, buf + at, sizeof *s);
    at += sizeof *s;
    s->solver.cancel = NULL;
    atd_profile *p[BLOB_PROFILES];
    profiles(s, p);
    for (size_t k = 0; k < BLOB_PROFILES; k++) {
        p[k]->n = 0;
        p[k]->t_s = NULL;
        p[k]->value = NULL;
    }
    for (size_t k = 0; k < BLOB_PROFILES; k++) {
        uint64_t count = 0;
        if (len - at < sizeof count) {
            break;
        }
        memcpy(&count, buf + at, sizeof count);
        at += sizeof count;
        if (count > ATD_SCENARIO_PROFILE_MAX_POINTS ||
            (len - at) / (2 * sizeof(double)) < count) {
            break;
        }
        if (count > 0) {
            p[k]->t_s = malloc((size_t)count * sizeof(double));
            p[k]->value = malloc((size_t)count * sizeof(double));
            if (p[k]->t_s == NULL || p[k]->value == NULL) {
                atd_scenario_destroy(s);
                atd_ctx_error(ctx, ATD_ERR_NOMEM, "scenario block: out of memory");
                return NULL;
            }
            p[k]->n = (size_t)count;
            memcpy(p[k]->t_s, buf + at, p[k]->n * sizeof(double));
            at += p[k]->n * sizeof(double);
            memcpy(p[k]->value, buf + at, p[k]->n * sizeof(double));
            at += p[k]->n * sizeof(double);
        }
        if (k == BLOB_PROFILES - 1 && at == len) {
            if (atd_scenario_validate(ctx, s) != ATD_OK) {
                atd_scenario_destroy(s);
                return NULL;
            }
            return s;
        }
    }
    atd_scenario_destroy(s);
    atd_ctx_error(ctx, ATD_ERR_PARSE, "scenario block: truncated or with bytes left over (%zu bytes)",
                  len);
    return NULL;
}
