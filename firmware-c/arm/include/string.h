/* The two C library functions the template and cantools' generated code use, for a freestanding
 * build (Debian's gcc-arm-none-eabi comes without a C library). A board with its C library (TI's
 * RTS, newlib) drops this directory from the include path and arm/libc_min.c from the build. */
#ifndef REGEN_FREESTANDING_STRING_H
#define REGEN_FREESTANDING_STRING_H
#include <stddef.h>
void *memset(void *s, int c, size_t n);
void *memcpy(void *dst, const void *src, size_t n);
#endif
