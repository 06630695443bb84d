/*
 * The core's portable types: where uint8_t comes from, and the real type of the codec path.
 *
 * - uint8_t is "one octet of a CAN payload", whatever its width. On a C28x (TMS320 / C2000)
 *   CHAR_BIT is 16: no type is narrower than 16 bits, TI's stdint.h has no uint8_t, and C2000Ware
 *   typedefs it as uint16_t in driverlib's inc/hw_types.h. The core never relies on uint8_t
 *   truncating: every 8-bit quantity (CRC, counters, payload bytes) is masked with & 0xFF where it
 *   could exceed 255, and counts of octets are element counts, never sizeof of a byte buffer.
 *   `make test-u8x16` builds the core and its tests on the host with a 16-bit uint8_t
 *   (firmware-c/test/u8x16/stdint.h) to hold it to that.
 * - regen_real_t is the type the signal codec computes in: double by default (cantools' default,
 *   exact for every raw range of regen.dbc), float with -DREGEN_FLOAT=1 (cantools --use-float and
 *   the template's float encoder), for targets whose FPU is single precision only -- a C28x with
 *   FPU32 under EABI, where double is 64 bits in software, or a Cortex-M4F. README.md says what
 *   each path costs.
 */
#ifndef REGEN_TYPES_H
#define REGEN_TYPES_H

#include <stddef.h>
#include <stdint.h>

#if defined(__TMS320C28XX__) && !defined(REGEN_UINT8_PROVIDED)
/* TI's C28x compiler: C2000Ware's typedef uint16_t uint8_t (and int8_t). A board without
 * C2000Ware defines REGEN_UINT8_PROVIDED and its own typedefs before including the core. */
#include "inc/hw_types.h"
#endif

#if defined(REGEN_FLOAT) && REGEN_FLOAT
typedef float regen_real_t;
typedef int32_t regen_raw_t;
#define REGEN_REAL(x) ((float)(x))
#else
typedef double regen_real_t;
typedef int64_t regen_raw_t;
#define REGEN_REAL(x) ((double)(x))
#endif

/* The low octet of x as a uint8_t, whatever uint8_t's width. */
#define REGEN_OCTET(x) ((uint8_t)((unsigned)(x) & 0xFFu))

#endif
