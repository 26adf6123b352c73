/* Status codes. One list generates the enum and the messages (atd_status_string). Every
 * library function that can fail returns one of these; 0 is success, errors are negative.
 * The detailed message (file, line, key, value, allowed range) is kept on the atd_ctx. */
#ifndef ATDRIVE_STATUS_H
#define ATDRIVE_STATUS_H

#include "atdrive/export.h"

#ifdef __cplusplus
extern "C" {
#endif

#define ATD_STATUS_LIST(X)                                                        \
    X(ATD_OK, 0, "success")                                                        \
    X(ATD_ERR_NOMEM, -1, "out of memory")                                          \
    X(ATD_ERR_IO, -2, "file cannot be read or written")                            \
    X(ATD_ERR_PARSE, -3, "syntax error in input file")                             \
    X(ATD_ERR_UNKNOWN_KEY, -4, "unknown key")                                      \
    X(ATD_ERR_TYPE, -5, "value has the wrong type")                                \
    X(ATD_ERR_MISSING, -6, "required value is missing")                            \
    X(ATD_ERR_RANGE, -7, "value out of the allowed range")                         \
    X(ATD_ERR_NONFINITE, -8, "value is not a finite number")                       \
    X(ATD_ERR_INVALID, -9, "invalid argument")                                     \
    X(ATD_ERR_SOLVER, -10, "the ODE solver failed")                                \
    X(ATD_ERR_NO_STEADY_STATE, -11, "no steady state found")                       \
    X(ATD_ERR_MODEL, -12, "model evaluation failed")                               \
    X(ATD_ERR_USAGE, -13, "bad command-line usage")                                \
    X(ATD_ERR_INTERRUPTED, -14, "run interrupted")                                 \
    X(ATD_ERR_EVENTS, -15, "too many events at one instant (chattering)")

typedef enum atd_status {
#define ATD_STATUS_ENUM_(name, value, text) name = (value),
    ATD_STATUS_LIST(ATD_STATUS_ENUM_)
#undef ATD_STATUS_ENUM_
} atd_status;

/** Short text for a status code ("value out of the allowed range"); never NULL. */
ATD_API const char *atd_status_string(int status);
/** Name of a status code ("ATD_ERR_RANGE"); never NULL. */
ATD_API const char *atd_status_name(int status);

#ifdef __cplusplus
}
#endif
#endif
