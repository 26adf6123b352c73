/* The context keeps the status and the detailed message of the last error. The functions
 * are defined here, not modelled (see the analyser's model in context.h). */
#define ATD_CONTEXT_IMPLEMENTATION
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "atdrive/context.h"
#include "atdrive/status.h"

#define ATD_MESSAGE_LEN 2048

struct atd_ctx {
    int status;
    char message[ATD_MESSAGE_LEN];
};

atd_ctx *atd_ctx_create(void)
{
    return calloc(1, sizeof(atd_ctx));
}

void atd_ctx_destroy(atd_ctx *ctx)
{
    free(ctx);
}

int atd_ctx_error(atd_ctx *ctx, int status, const char *fmt, ...)
{
    if (ctx == NULL) {
        return status;
    }
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(ctx->message, sizeof ctx->message, fmt, ap);
    va_end(ap);
    ctx->status = status;
    return status;
}

int atd_ctx_prefix(atd_ctx *ctx, const char *fmt, ...)
{
    if (ctx == NULL) {
        return ATD_OK;
    }
    char prefix[ATD_MESSAGE_LEN];
    char old[ATD_MESSAGE_LEN];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(prefix, sizeof prefix, fmt, ap);
    va_end(ap);
    memcpy(old, ctx->message, sizeof old);
    size_t n = strlen(prefix);
    if (n >= sizeof ctx->message) {
        n = sizeof ctx->message - 1;
    }
    memcpy(ctx->message, prefix, n);
    old[sizeof old - 1] = '\0';
    size_t rest = strlen(old);
    if (rest > sizeof ctx->message - 1 - n) {
        rest = sizeof ctx->message - 1 - n;
    }
    memcpy(ctx->message + n, old, rest);
    ctx->message[n + rest] = '\0';
    return ctx->status;
}

int atd_ctx_status(const atd_ctx *ctx)
{
    return ctx ? ctx->status : ATD_OK;
}

const char *atd_ctx_message(const atd_ctx *ctx)
{
    return ctx ? ctx->message : "";
}

void atd_ctx_clear(atd_ctx *ctx)
{
    if (ctx) {
        ctx->status = ATD_OK;
        ctx->message[0] = '\0';
    }
}
