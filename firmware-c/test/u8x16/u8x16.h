/*
 * Forced first into every translation unit of the u8x16 builds (gcc -include): uint8_t and int8_t
 * become 16-bit types, as C2000Ware's driverlib inc/hw_types.h makes them on a C28x, where no type
 * is narrower than 16 bits. The host's <stdint.h> is read with both names renamed, so its own
 * typedefs do not clash, and later includes of it are no-ops.
 *
 * What this proxy shows and what it cannot:
 * - it shows every place that relies on a uint8_t cast or store truncating to 8 bits (the CRC,
 *   counters, payload octets, wraparound), and with AddressSanitizer every loop or copy that
 *   takes a byte count (sizeof of a uint8_t buffer) for an element count;
 * - it cannot show what depends on CHAR_BIT itself: here char is still 8 bits and sizeof counts
 *   8-bit bytes, where on a C28x sizeof(uint8_t) is 1 and a char is 16 bits. Code that uses
 *   `char` for a quantity, or a literal byte count in memset/memcpy of a uint8_t buffer (right on
 *   a C28x, half the buffer here), is judged wrongly; the core has neither (the Makefile's
 *   check-no-char rule holds the first), and cantools' generated memsets are given C28x meaning
 *   by u8x16_cantools.h.
 */
#ifndef REGEN_U8X16_H
#define REGEN_U8X16_H
#define uint8_t regen_host_uint8_t
#define int8_t regen_host_int8_t
#include <stdint.h>
#undef uint8_t
#undef int8_t
typedef uint16_t uint8_t;
typedef int16_t int8_t;
#define REGEN_U8X16 1
#endif
