/* Atomic .mat writer on libmatio: Mat_CreateVer(MAT_FT_MAT5) on a mkstemp name beside the
 * final file, one struct variable per run (fields compressed with zlib), Mat_Close, rename.
 * libmatio opens the file by name, so the temporary file is created (exclusively, by
 * mkstemp) and closed before libmatio truncates and rewrites it. */
#define _POSIX_C_SOURCE 200809L

#include <ctype.h>
#include <errno.h>
#include <matio.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "atdrive/status.h"
#include "atdrive/version.h"
#include "io/matfile.h"

#define MAT_SUFFIX ".partial-XXXXXX"
/* Struct variables one file holds (one per run; the paper has six). */
#define MAT_MAX_VARS 64

struct atd_mat {
    atd_ctx *ctx;
    mat_t *mat;
    char *final_path;
    char *tmp_path;
    size_t nvars;
    char vars[MAT_MAX_VARS][ATD_MAT_NAME_MAX + 1];
};

int atd_mat_identifier(const char *name, char *out, size_t len)
{
    if (name == NULL || name[0] == '\0' || out == NULL || len < ATD_MAT_NAME_MAX + 1) {
        return ATD_ERR_INVALID;
    }
    size_t k = 0;
    if (!isalpha((unsigned char)name[0])) {
        out[k++] = 'x';
        out[k++] = '_';
    }
    for (const char *c = name; *c && k < ATD_MAT_NAME_MAX; c++) {
        unsigned char u = (unsigned char)*c;
        /* u < 0x80 here, so it fits a char whatever its signedness. */
        /* NOLINTNEXTLINE(bugprone-narrowing-conversions) */
        out[k++] = (isalnum(u) && u < 0x80) || u == '_' ? (char)u : '_';
    }
    out[k] = '\0';
    return ATD_OK;
}

static void mat_free(atd_mat *m)
{
    free(m->final_path);
    free(m->tmp_path);
    free(m);
}

atd_mat *atd_mat_open(atd_ctx *ctx, const char *final_path)
{
    if (final_path == NULL || final_path[0] == '\0') {
        atd_ctx_error(ctx, ATD_ERR_INVALID, "atd_mat_open: needs an output path");
        return NULL;
    }
    atd_mat *m = calloc(1, sizeof *m);
    size_t len = strlen(final_path);
    if (m != NULL) {
        m->final_path = malloc(len + 1);
        m->tmp_path = malloc(len + sizeof MAT_SUFFIX);
    }
    if (m == NULL || m->final_path == NULL || m->tmp_path == NULL) {
        if (m != NULL) {
            mat_free(m);
        }
        atd_ctx_error(ctx, ATD_ERR_NOMEM, "out of memory opening '%s'", final_path);
        return NULL;
    }
    m->ctx = ctx;
    memcpy(m->final_path, final_path, len + 1);
    /* The suffix copied next brings the terminating NUL. */
    memcpy(m->tmp_path, final_path, len); /* NOLINT(bugprone-not-null-terminated-result) */
    memcpy(m->tmp_path + len, MAT_SUFFIX, sizeof MAT_SUFFIX);
    int fd = mkstemp(m->tmp_path);
    if (fd < 0) {
        atd_ctx_error(ctx, ATD_ERR_IO, "cannot create output file '%s' (temporary '%s'): %s",
                      final_path, m->tmp_path, strerror(errno));
        mat_free(m);
        return NULL;
    }
    /* Results are ordinary files, readable by everyone like the CSV files. */
    (void)fchmod(fd, S_IRUSR | S_IWUSR | S_IRGRP | S_IROTH);
    close(fd);
    char header[116];
    snprintf(header, sizeof header, "MATLAB 5.0 MAT-file, written by atdrive %s",
             atd_version());
    m->mat = Mat_CreateVer(m->tmp_path, header, MAT_FT_MAT5);
    if (m->mat == NULL) {
        atd_ctx_error(ctx, ATD_ERR_IO, "libmatio cannot create '%s' (temporary '%s')",
                      final_path, m->tmp_path);
        unlink(m->tmp_path);
        mat_free(m);
        return NULL;
    }
    return m;
}

/* Builds the struct variable; on failure the message is on ctx and NULL is returned. */
static matvar_t *build_struct(atd_mat *m, const char *var, size_t nfields,
                              const char *const *field_names, double *const *columns,
                              size_t nrows)
{
    char(*fields)[ATD_MAT_NAME_MAX + 1] = malloc(nfields * sizeof *fields);
    const char **field_ptrs = malloc(nfields * sizeof *field_ptrs);
    matvar_t *st = NULL;
    int rc = ATD_OK;
    if (fields == NULL || field_ptrs == NULL) {
        rc = atd_ctx_error(m->ctx, ATD_ERR_NOMEM, "out of memory writing '%s'", m->final_path);
    }
    for (size_t i = 0; i < nfields && rc == ATD_OK; i++) {
        if (atd_mat_identifier(field_names[i], fields[i], sizeof fields[i]) != ATD_OK ||
            columns[i] == NULL) {
            rc = atd_ctx_error(m->ctx, ATD_ERR_INVALID,
                               "'%s': field %zu of struct %s has no name or no data",
                               m->final_path, i + 1, var);
            break;
        }
        field_ptrs[i] = fields[i];
        for (size_t j = 0; j < i; j++) {
            if (strcmp(fields[j], fields[i]) == 0) {
                rc = atd_ctx_error(m->ctx, ATD_ERR_INVALID,
                                   "'%s': columns '%s' and '%s' of struct %s both become the "
                                   "MATLAB field name %s",
                                   m->final_path, field_names[j], field_names[i], var,
                                   fields[i]);
                break;
            }
        }
    }
    size_t one[2] = {1, 1};
    if (rc == ATD_OK) {
        st = Mat_VarCreateStruct(var, 2, one, field_ptrs, (unsigned)nfields);
        if (st == NULL) {
            rc = atd_ctx_error(m->ctx, ATD_ERR_NOMEM, "libmatio cannot create struct %s in '%s'",
                               var, m->final_path);
        }
    }
    for (size_t i = 0; i < nfields && rc == ATD_OK; i++) {
        size_t dims[2] = {nrows, 1};
        /* The column is only read: MAT_F_DONT_COPY_DATA keeps libmatio from copying it and
         * from freeing it with the struct. */
        matvar_t *f = Mat_VarCreate(NULL, MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dims, columns[i],
                                    MAT_F_DONT_COPY_DATA);
        if (f == NULL) {
            rc = atd_ctx_error(m->ctx, ATD_ERR_NOMEM, "libmatio cannot create field %s in '%s'",
                               fields[i], m->final_path);
            break;
        }
        /* Field i of a fresh struct is empty, so no previous field is returned to free. */
        (void)Mat_VarSetStructFieldByIndex(st, i, 0, f);
    }
    if (rc != ATD_OK && st != NULL) {
        Mat_VarFree(st);
        st = NULL;
    }
    free(fields);
    free(field_ptrs);
    return st;
}

int atd_mat_add_struct(atd_mat *m, const char *name, size_t nfields,
                       const char *const *field_names, double *const *columns, size_t nrows)
{
    if (m == NULL) {
        return ATD_ERR_INVALID;
    }
    char var[ATD_MAT_NAME_MAX + 1];
    if (atd_mat_identifier(name, var, sizeof var) != ATD_OK || nfields == 0 ||
        field_names == NULL || columns == NULL) {
        return atd_ctx_error(m->ctx, ATD_ERR_INVALID,
                             "'%s': a struct needs a name and at least one field",
                             m->final_path);
    }
    for (size_t i = 0; i < m->nvars; i++) {
        if (strcmp(m->vars[i], var) == 0) {
            return atd_ctx_error(m->ctx, ATD_ERR_INVALID,
                                 "'%s': a second variable named %s (from '%s')", m->final_path,
                                 var, name);
        }
    }
    if (m->nvars == MAT_MAX_VARS) {
        return atd_ctx_error(m->ctx, ATD_ERR_INVALID, "'%s': more than %d variables",
                             m->final_path, MAT_MAX_VARS);
    }
    matvar_t *st = build_struct(m, var, nfields, field_names, columns, nrows);
    if (st == NULL) {
        return atd_ctx_status(m->ctx);
    }
    int err = Mat_VarWrite(m->mat, st, MAT_COMPRESSION_ZLIB);
    Mat_VarFree(st);
    if (err != 0) {
        return atd_ctx_error(m->ctx, ATD_ERR_IO, "libmatio cannot write struct %s to '%s'",
                             var, m->tmp_path);
    }
    memcpy(m->vars[m->nvars++], var, sizeof var);
    return ATD_OK;
}

int atd_mat_commit(atd_mat *m)
{
    if (m == NULL) {
        return ATD_ERR_INVALID;
    }
    int rc = ATD_OK;
    if (Mat_Close(m->mat) != 0) {
        rc = atd_ctx_error(m->ctx, ATD_ERR_IO, "libmatio cannot close '%s'", m->tmp_path);
    } else if (rename(m->tmp_path, m->final_path) != 0) {
        rc = atd_ctx_error(m->ctx, ATD_ERR_IO, "cannot rename '%s' to '%s': %s", m->tmp_path,
                           m->final_path, strerror(errno));
    }
    if (rc != ATD_OK) {
        unlink(m->tmp_path);
    }
    mat_free(m);
    return rc;
}

void atd_mat_abort(atd_mat *m)
{
    if (m == NULL) {
        return;
    }
    Mat_Close(m->mat);
    unlink(m->tmp_path);
    mat_free(m);
}
