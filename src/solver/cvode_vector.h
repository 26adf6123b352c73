/* Serial N_Vector arithmetic compiled with the library (internal header; the CVODE driver
 * is its only user). See cvode_vector.c for why. */
#ifndef ATD_CVODE_VECTOR_H
#define ATD_CVODE_VECTOR_H

#include <nvector/nvector_serial.h>

/* Replaces the arithmetic operations of the serial vector v by the ones of cvode_vector.c
 * (its data layout, constructors and array access stay those of NVECTOR_SERIAL, and clones
 * inherit the operations). Returns 0, or -1 if v is not a serial vector. */
int atd_cv_vector_use_fast_ops(N_Vector v);

#endif
