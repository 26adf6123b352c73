/* The instance layer of atdrive's FMUs (fmu.h): the FMU state, got, set, checked and
 * serialized as one flat block. */
#include "fmu/fmu_internal.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "atdrive/status.h"
#include "atdrive/version.h"
#include "model/fnv.h"

/* ---- FMU state ----------------------------------------------------------------------------
 *
 * An FMU state is one flat block, the same bytes in memory and serialized (fmu.h):
 *   0  "ATDFMUST", uint32 format version, uint32 1 for co-simulation
 *  16  uint64 size of the block
 *  24  uint64 FNV-1a of the bytes from 40 on (a corrupted block is refused)
 *  32  uint64 tag: FNV-1a of the atdrive version and the instance's counts (nx, nu, ng, np,
 *      ny), so that a block of another FMU or another build is refused
 *  40  the instance: its state, time, flags; x, the inputs, the parameters set, the
 *      indicators' reference signs; then the assembly's state (atd_assembly_state_save),
 *      size-prefixed, empty before the model's initialize. */

#define FMU_STATE_VERSION 1u
#define FMU_STATE_HEADER 40u

static const char fmu_state_magic[8] = {'A', 'T', 'D', 'F', 'M', 'U', 'S', 'T'};

static uint64_t state_tag(const atd_fmu *f)
{
    const char *v = atd_version();
    uint64_t h = atd_fnv64(ATD_FNV64_BASIS, v, strlen(v));
    const size_t counts[5] = {f->lay.nx, f->lay.nu, f->lay.ng, f->lay.np, f->lay.ny};
    for (int i = 0; i < 5; i++) {
        h = atd_fnv64_u(h, (uint64_t)counts[i]);
    }
    return h;
}

/* The instance's fields in the block, in this order (put or get by one walk). */
typedef struct cursor {
    unsigned char *p;
    const unsigned char *q;
    size_t at;
} cursor;

static void io(cursor *c, void *v, size_t n)
{
    if (n == 0) {
        return;
    }
    if (c->p != NULL) {
        memcpy(c->p + c->at, v, n);
    } else if (c->q != NULL) {
        memcpy(v, c->q + c->at, n);
    }
    c->at += n;
}

typedef struct fmu_snap {
    int32_t st, initialized, first_update, any_conn, n_unsigned, wake_pending;
    double t, t_floor;
    uint64_t model_len;
} fmu_snap;

/* The walk over the body: snap, then the arrays of the instance (or of a scratch copy). */
static void walk(cursor *c, fmu_snap *s, double *x, double *u, double *pval, unsigned char *conn,
                 unsigned char *pset, int *sref, const atd_fmu_layout *l)
{
    io(c, s, sizeof *s);
    io(c, x, l->nx * sizeof *x);
    io(c, u, l->nu * sizeof *u);
    io(c, pval, l->np * sizeof *pval);
    io(c, conn, l->nu);
    io(c, pset, l->np);
    io(c, sref, l->ng * sizeof *sref);
}

static size_t body_size(const atd_fmu_layout *l)
{
    return sizeof(fmu_snap) + (l->nx + l->nu + l->np) * sizeof(double) + l->nu + l->np +
           l->ng * sizeof(int);
}

atd_fmu_status atd_fmu_state_get(atd_fmu *f, void **state)
{
    if (atd_fmu_allowed(f, ~IN(ST_ERROR), "GetFMUstate") != ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    if (state == NULL) {
        return atd_fmu_fail(f, "GetFMUstate: null FMU state pointer");
    }
    fmu_snap s = {(int32_t)f->st, f->initialized, f->first_update, f->any_conn,
                  (int32_t)f->rs.n_unsigned, f->rs.wake_pending, f->t, f->t_floor, 0};
    s.model_len = f->initialized ? atd_assembly_state_size(f->a) : 0;
    size_t total = FMU_STATE_HEADER + body_size(&f->lay) + (size_t)s.model_len;
    unsigned char *b = realloc(*state, total);
    if (b == NULL) {
        return atd_fmu_fail(f, "GetFMUstate: out of memory (%zu bytes)", total);
    }
    *state = b;
    cursor c = {b + FMU_STATE_HEADER, NULL, 0};
    walk(&c, &s, f->x, f->u, f->pval, f->conn, f->pset, f->sref, &f->lay);
    if (s.model_len > 0 && atd_assembly_state_save(f->a, b + FMU_STATE_HEADER + c.at,
                                                   (size_t)s.model_len) != ATD_OK) {
        return atd_fmu_model_fail(f, "saving the model's state", -1);
    }
    uint32_t version = FMU_STATE_VERSION, cs = (uint32_t)f->cs;
    uint64_t size = total, tag = state_tag(f);
    uint64_t sum = atd_fnv64(ATD_FNV64_BASIS, b + FMU_STATE_HEADER, total - FMU_STATE_HEADER);
    memcpy(b, fmu_state_magic, 8);
    memcpy(b + 8, &version, 4);
    memcpy(b + 12, &cs, 4);
    memcpy(b + 16, &size, 8);
    memcpy(b + 24, &sum, 8);
    memcpy(b + 32, &tag, 8);
    return ATD_FMU_OK;
}

size_t atd_fmu_state_bytes(const void *state)
{
    uint64_t size = 0;
    if (state != NULL && memcmp(state, fmu_state_magic, 8) == 0) {
        memcpy(&size, (const unsigned char *)state + 16, 8);
    }
    return (size_t)size;
}

atd_fmu_status atd_fmu_state_check(atd_fmu *f, const void *state, size_t len,
                                   const char *function)
{
    const unsigned char *b = state;
    if (b == NULL) {
        return atd_fmu_fail(f, "%s: null FMU state", function);
    }
    if (len < FMU_STATE_HEADER || memcmp(b, fmu_state_magic, 8) != 0) {
        return atd_fmu_fail(f,
                            "%s: not a state of an atdrive FMU (%zu bytes, no \"ATDFMUST\" header)",
                            function, len);
    }
    uint32_t version, cs;
    uint64_t size, sum, tag;
    memcpy(&version, b + 8, 4);
    memcpy(&cs, b + 12, 4);
    memcpy(&size, b + 16, 8);
    memcpy(&sum, b + 24, 8);
    memcpy(&tag, b + 32, 8);
    if (version != FMU_STATE_VERSION || tag != state_tag(f)) {
        return atd_fmu_fail(f,
                            "%s: a state of another FMU or another build of it (format %u; this is "
                            "atdrive %s, format %u, with %zu states, %zu inputs, %zu parameters)",
                            function, (unsigned)version, atd_version(), FMU_STATE_VERSION,
                            f->lay.nx, f->lay.nu, f->lay.np);
    }
    if (cs != (uint32_t)f->cs) {
        return atd_fmu_fail(f, "%s: a state of a %s instance; this one is %s", function,
                            cs ? "co-simulation" : "model-exchange",
                            f->cs ? "co-simulation" : "model exchange");
    }
    size_t body = body_size(&f->lay);
    if (size != len || size < FMU_STATE_HEADER + body ||
        atd_fnv64(ATD_FNV64_BASIS, b + FMU_STATE_HEADER, len - FMU_STATE_HEADER) != sum) {
        return atd_fmu_fail(f,
                            "%s: the FMU state is corrupted (%zu bytes, %llu recorded, or its "
                            "checksum does not match)",
                            function, len, (unsigned long long)size);
    }
    fmu_snap s;
    memcpy(&s, b + FMU_STATE_HEADER, sizeof s);
    if (FMU_STATE_HEADER + body + s.model_len != size || s.st < ST_INSTANTIATED ||
        s.st >= ST_ERROR || (s.model_len > 0) != (s.initialized != 0)) {
        return atd_fmu_fail(f, "%s: the FMU state is corrupted (its fields do not agree)",
                            function);
    }
    return ATD_FMU_OK;
}

atd_fmu_status atd_fmu_state_set(atd_fmu *f, const void *state)
{
    if (atd_fmu_state_check(f, state, atd_fmu_state_bytes(state), "SetFMUstate") != ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    const unsigned char *b = state;
    const atd_fmu_layout *l = &f->lay;
    /* read into scratch, build the assembly, and only then change the instance */
    int ok = 1;
    double *x = atd_fmu_alloc_n(l->nx, sizeof *x, &ok), *u = atd_fmu_alloc_n(l->nu, sizeof *u, &ok);
    double *pval = atd_fmu_alloc_n(l->np, sizeof *pval, &ok);
    unsigned char *conn = atd_fmu_alloc_n(l->nu, 1, &ok), *pset = atd_fmu_alloc_n(l->np, 1, &ok);
    int *sref = atd_fmu_alloc_n(l->ng, sizeof *sref, &ok);
    fmu_snap s = {0};
    atd_assembly *a = NULL;
    atd_fmu_status status = ATD_FMU_OK;
    if (!ok) {
        status = atd_fmu_fail(f, "SetFMUstate: out of memory");
    }
    if (status == ATD_FMU_OK) {
        cursor c = {NULL, b + FMU_STATE_HEADER, 0};
        walk(&c, &s, x, u, pval, conn, pset, sref, l);
        size_t n = 0;
        for (size_t k = 0; k < l->np; k++) {
            if (pset[k]) {
                f->pnames[n] = f->pinfo[k].name;
                f->pvals[n] = pval[k];
                n++;
            }
        }
        a = atd_assembly_create(f->ctx, f->scn);
        if (a == NULL || (n > 0 && atd_assembly_set_params(a, n, f->pnames, f->pvals) != ATD_OK) ||
            (s.model_len > 0 &&
             atd_assembly_state_restore(a, b + FMU_STATE_HEADER + c.at, (size_t)s.model_len) !=
                 ATD_OK)) {
            status = atd_fmu_fail(f, "SetFMUstate: %s", atd_ctx_message(f->ctx));
            atd_ctx_clear(f->ctx);
        }
    }
    if (status == ATD_FMU_OK) {
        atd_assembly_destroy(f->a);
        f->a = a;
        a = NULL;
        atd_fmu_wrap_model(f);
        f->st = (fmu_state)s.st;
        f->initialized = s.initialized;
        f->first_update = s.first_update;
        f->any_conn = s.any_conn;
        f->rs.n_unsigned = (size_t)s.n_unsigned;
        f->rs.wake_pending = s.wake_pending;
        f->t = s.t;
        f->t_floor = s.t_floor;
        memcpy(f->x, x, l->nx * sizeof *x);
        memcpy(f->u, u, l->nu * sizeof *u);
        memcpy(f->pval, pval, l->np * sizeof *pval);
        memcpy(f->conn, conn, l->nu);
        memcpy(f->pset, pset, l->np);
        memcpy(f->sref, sref, l->ng * sizeof *sref);
        f->built_dirty = 0;
        /* the fixed-step integrator starts again from the state (its grid from its time) */
        f->fx_restart = 1;
        atd_fmu_invalidate(f);
    }
    atd_assembly_destroy(a);
    free(x);
    free(u);
    free(pval);
    free(conn);
    free(pset);
    free(sref);
    return status;
}

atd_fmu_status atd_fmu_state_free(atd_fmu *f, void **state)
{
    (void)f;
    if (state != NULL) {
        free(*state);
        *state = NULL;
    }
    return ATD_FMU_OK;
}

atd_fmu_status atd_fmu_state_size(atd_fmu *f, const void *state, size_t *size)
{
    if (size == NULL) {
        return atd_fmu_fail(f, "SerializedFMUstateSize: null size argument");
    }
    if (atd_fmu_state_check(f, state, atd_fmu_state_bytes(state), "SerializedFMUstateSize") !=
        ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    *size = atd_fmu_state_bytes(state);
    return ATD_FMU_OK;
}

atd_fmu_status atd_fmu_state_serialize(atd_fmu *f, const void *state, void *buf, size_t size)
{
    if (atd_fmu_state_check(f, state, atd_fmu_state_bytes(state), "SerializeFMUstate") !=
        ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    size_t n = atd_fmu_state_bytes(state);
    if (buf == NULL || size < n) {
        return atd_fmu_fail(f,
                            "SerializeFMUstate: a buffer of %zu bytes; the state takes %zu "
                            "(SerializedFMUstateSize)",
                            buf == NULL ? (size_t)0 : size, n);
    }
    memcpy(buf, state, n);
    return ATD_FMU_OK;
}

atd_fmu_status atd_fmu_state_deserialize(atd_fmu *f, const void *buf, size_t size, void **state)
{
    if (state == NULL) {
        return atd_fmu_fail(f, "DeSerializeFMUstate: null FMU state pointer");
    }
    if (atd_fmu_state_check(f, buf, size, "DeSerializeFMUstate") != ATD_FMU_OK) {
        return ATD_FMU_ERROR;
    }
    unsigned char *b = malloc(size);
    if (b == NULL) {
        return atd_fmu_fail(f, "DeSerializeFMUstate: out of memory (%zu bytes)", size);
    }
    memcpy(b, buf, size);
    *state = b;
    return ATD_FMU_OK;
}
