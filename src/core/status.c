/* Status code names and messages, generated from ATD_STATUS_LIST. */
#include "atdrive/status.h"

const char *atd_status_string(int status)
{
    switch (status) {
#define ATD_STATUS_TEXT_(name, value, text) \
    case value:                             \
        return text;
        ATD_STATUS_LIST(ATD_STATUS_TEXT_)
#undef ATD_STATUS_TEXT_
    default:
        return "unknown status";
    }
}

const char *atd_status_name(int status)
{
    switch (status) {
#define ATD_STATUS_NAME_(name, value, text) \
    case value:                             \
        return #name;
        ATD_STATUS_LIST(ATD_STATUS_NAME_)
#undef ATD_STATUS_NAME_
    default:
        return "ATD_UNKNOWN";
    }
}
