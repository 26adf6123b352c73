/* The context: the one handle that carries the detailed error message of the last failure.
 * The library never prints and never exits; it returns a status and leaves the message here.
 * A context is not thread-safe; use one per thread. */
#ifndef ATDRIVE_CONTEXT_H
#define ATDRIVE_CONTEXT_H

#include "atdrive/export.h"

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct atd_ctx atd_ctx;

/** New context, or NULL when out of memory. */
ATD_API atd_ctx *atd_ctx_create(void);
/** Frees a context; NULL is accepted. */
ATD_API void atd_ctx_destroy(atd_ctx *ctx);

/** Records an error: status and a printf-style message. Returns status, so that callers can
 *  write `return atd_ctx_error(ctx, ATD_ERR_RANGE, "...", ...);`. A NULL ctx is accepted. */
ATD_API int atd_ctx_error(atd_ctx *ctx, int status, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;
#if defined(__clang_analyzer__) && !defined(ATD_CONTEXT_IMPLEMENTATION)
/* For the static analyser, which cannot see into another file: the call's value is its status
 * argument (as the definition guarantees), so that `return atd_ctx_error(...)` is known to be
 * an error on the paths it analyses. Ordinary compilation never sees this. */
#define atd_ctx_error(ctx, status, ...) (atd_ctx_error((ctx), (status), __VA_ARGS__), (status))
#endif
/** Prepends context ("while loading X: ") to the current message. Returns the status kept. */
ATD_API int atd_ctx_prefix(atd_ctx *ctx, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;
/** Status of the last recorded error (ATD_OK when none). */
ATD_API int atd_ctx_status(const atd_ctx *ctx);
/** Message of the last recorded error ("" when none); valid until the next error or clear. */
ATD_API const char *atd_ctx_message(const atd_ctx *ctx);
/** Forgets the last error. */
ATD_API void atd_ctx_clear(atd_ctx *ctx);

#ifdef __cplusplus
}
#endif
#endif
