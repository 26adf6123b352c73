#include "atdrive/version.h"

const char *atd_version(void)
{
    return ATD_VERSION_STRING;
}
