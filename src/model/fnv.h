/* FNV-1a, 64 bits (internal header; the offset basis and prime of the published parameters):
 * the checksum and build tag of the flat state blocks, the assembly's (assembly_state.c) and
 * the FMU's (src/fmu/fmu_state.c). */
#ifndef ATD_FNV_H
#define ATD_FNV_H

#include <stddef.h>
#include <stdint.h>

#define ATD_FNV64_BASIS 14695981039346656037ULL
#define ATD_FNV64_PRIME 1099511628211ULL

/* h continued over the n bytes at p (start with ATD_FNV64_BASIS). */
static inline uint64_t atd_fnv64(uint64_t h, const void *p, size_t n)
{
    const unsigned char *b = p;
    for (size_t i = 0; i < n; i++) {
        h ^= b[i];
        h *= ATD_FNV64_PRIME;
    }
    return h;
}

/* h continued over the 8 bytes of v, least significant first. */
static inline uint64_t atd_fnv64_u(uint64_t h, uint64_t v)
{
    for (int i = 0; i < 8; i++) {
        h ^= (v >> (8 * i)) & 0xffu;
        h *= ATD_FNV64_PRIME;
    }
    return h;
}

#endif
