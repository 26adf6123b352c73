/* The discrete state of an assembly as a flat block (atdrive/assembly.h): a header, then the
 * kind's state (model/kind.h: the host state, the modes, the event memory).
 *
 * Header, in the machine's byte order (the block is for this build on this machine: an FMU
 * state, a rollback):
 *   0  "ATDSTATE" (8 bytes)
 *   8  uint32 format version (ATD_STATE_VERSION)
 *  12  uint32 scenario kind
 *  16  uint64 size of the kind's state
 *  24  uint64 nx, the number of continuous states of the assembly that saved it
 *  32  uint64 build tag: FNV-1a of the atdrive version and the sizes of the saved structs,
 *      so that another build's block, whose layout may differ, is refused
 *  40  uint64 FNV-1a of the kind's state, so that a corrupted block is refused
 *  48  the kind's state */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "atdrive/status.h"
#include "atdrive/version.h"
#include "model/assembly_internal.h"
#include "model/fnv.h"

#define ATD_STATE_VERSION 1u
#define HEADER 48u

static const char magic[8] = {'A', 'T', 'D', 'S', 'T', 'A', 'T', 'E'};

static uint64_t build_tag(const atd_assembly *a)
{
    const char *v = atd_version();
    uint64_t h = atd_fnv64(ATD_FNV64_BASIS, v, strlen(v));
    h = atd_fnv64_u(h, (uint64_t)a->state_size);
    return atd_fnv64_u(h, (uint64_t)sizeof(atd_host_state));
}

size_t atd_assembly_state_size(const atd_assembly *a)
{
    return HEADER + a->state_size;
}

int atd_assembly_state_save(const atd_assembly *a, void *buf, size_t len)
{
    if (buf == NULL || len < atd_assembly_state_size(a)) {
        return atd_ctx_error(a->model.ctx, ATD_ERR_RANGE,
                             "atd_assembly_state_save: a buffer of %zu bytes; the state takes %zu",
                             buf == NULL ? (size_t)0 : len, atd_assembly_state_size(a));
    }
    unsigned char *b = buf;
    memset(b, 0, HEADER);
    int rc = a->state_save(a->impl, b + HEADER);
    if (rc != 0) {
        return rc;
    }
    uint32_t version = ATD_STATE_VERSION, kind = (uint32_t)a->kind;
    uint64_t size = a->state_size, nx = a->model.nx, tag = build_tag(a);
    uint64_t sum = atd_fnv64(ATD_FNV64_BASIS, b + HEADER, a->state_size);
    memcpy(b, magic, sizeof magic);
    memcpy(b + 8, &version, 4);
    memcpy(b + 12, &kind, 4);
    memcpy(b + 16, &size, 8);
    memcpy(b + 24, &nx, 8);
    memcpy(b + 32, &tag, 8);
    memcpy(b + 40, &sum, 8);
    return ATD_OK;
}

int atd_assembly_state_restore(atd_assembly *a, const void *buf, size_t len)
{
    atd_ctx *ctx = a->model.ctx;
    const unsigned char *b = buf;
    if (buf == NULL || len < HEADER || memcmp(b, magic, sizeof magic) != 0) {
        return atd_ctx_error(ctx, ATD_ERR_INVALID,
                             "atd_assembly_state_restore: not an assembly state (%zu bytes, "
                             "no \"ATDSTATE\" header)", buf == NULL ? (size_t)0 : len);
    }
    uint32_t version, kind;
    uint64_t size, nx, tag, sum;
    memcpy(&version, b + 8, 4);
    memcpy(&kind, b + 12, 4);
    memcpy(&size, b + 16, 8);
    memcpy(&nx, b + 24, 8);
    memcpy(&tag, b + 32, 8);
    memcpy(&sum, b + 40, 8);
    if (version != ATD_STATE_VERSION || tag != build_tag(a)) {
        return atd_ctx_error(ctx, ATD_ERR_INVALID,
                             "atd_assembly_state_restore: a state of another atdrive build "
                             "(format %u; this is atdrive %s, format %u)", (unsigned)version,
                             atd_version(), ATD_STATE_VERSION);
    }
    if (kind != (uint32_t)a->kind || size != a->state_size || nx != a->model.nx) {
        return atd_ctx_error(ctx, ATD_ERR_INVALID,
                             "atd_assembly_state_restore: a state of another model (%s with %llu "
                             "states; this is a %s with %zu)",
                             kind == ATD_SCENARIO_RIG ? "a rig" : "a driveline",
                             (unsigned long long)nx,
                             a->kind == ATD_SCENARIO_RIG ? "rig" : "driveline", a->model.nx);
    }
    if (len != HEADER + size || atd_fnv64(ATD_FNV64_BASIS, b + HEADER, (size_t)size) != sum) {
        return atd_ctx_error(ctx, ATD_ERR_INVALID,
                             "atd_assembly_state_restore: the state is corrupted (%zu bytes, "
                             "%llu expected, or its checksum does not match)", len,
                             (unsigned long long)(HEADER + size));
    }
    /* On a failure (a mode out of its range) the state before is put back. */
    unsigned char *before = malloc(a->state_size);
    if (before == NULL) {
        return atd_ctx_error(ctx, ATD_ERR_NOMEM, "out of memory");
    }
    a->state_save(a->impl, before);
    int rc = a->state_restore(a->impl, b + HEADER);
    if (rc != 0) {
        char msg[512];
        snprintf(msg, sizeof msg, "%s", atd_ctx_message(ctx));
        atd_ctx_clear(ctx);
        a->state_restore(a->impl, before);
        atd_ctx_clear(ctx);
        rc = atd_ctx_error(ctx, ATD_ERR_INVALID, "atd_assembly_state_restore: %s", msg);
    }
    free(before);
    return rc;
}
