/* Symbol visibility: the shared library exports exactly the functions marked ATD_API; every
 * other symbol is hidden. */
#ifndef ATDRIVE_EXPORT_H
#define ATDRIVE_EXPORT_H

#if defined(ATD_BUILDING_LIBRARY) && defined(__GNUC__)
#define ATD_API __attribute__((visibility("default")))
#else
#define ATD_API
#endif

#endif
