/*
 * Forced into cantools' generated regen.c in the u8x16 builds, after u8x16.h. cantools clears a
 * payload with memset(&dst_p[0], 0, LENGTH): on a C28x sizeof(uint8_t) is 1, so that clears
 * LENGTH 16-bit elements; on the host proxy it would clear LENGTH bytes, half of them. This gives
 * a memset of a uint8_t pointer its C28x meaning (a count of elements) and leaves every other
 * memset (cantools' memset(msg_p, 0, sizeof(struct ...))) alone.
 */
#ifndef REGEN_U8X16_CANTOOLS_H
#define REGEN_U8X16_CANTOOLS_H
#include <string.h>
static inline void *regen_u8x16_memset_elements(uint8_t *p, int c, size_t n)
{
    size_t i;
    for (i = 0; i < n; i++) {
        p[i] = (uint8_t)c;
    }
    return p;
}
#define memset(p, c, n) _Generic((p), uint8_t *: regen_u8x16_memset_elements, default: memset)((p), (c), (n))
#endif
