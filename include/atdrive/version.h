/* atdrive version. ABI policy: the major version changes when a public struct layout or
 * function signature changes; minor versions only add. Until 1.0 every minor version may
 * break the ABI. */
#ifndef ATDRIVE_VERSION_H
#define ATDRIVE_VERSION_H

#include "atdrive/export.h"

#define ATD_VERSION_MAJOR 0
#define ATD_VERSION_MINOR 1
#define ATD_VERSION_PATCH 0
#define ATD_VERSION_STRING "0.1.0"

#ifdef __cplusplus
extern "C" {
#endif

/** Version of the library actually linked, "MAJOR.MINOR.PATCH". */
ATD_API const char *atd_version(void);

#ifdef __cplusplus
}
#endif
#endif
